//! `omobot alert send` and `omobot alert flush`: test an alert configuration, and retry the outbox.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Subcommand, ValueEnum};
use omobot_alert::{Alert, AlertKind, AlertSink, DEFAULT_FROM, Outbox, RetryPolicy, SinkSpec, now_unix_s, sink_for};

#[derive(Subcommand)]
pub enum AlertCommand {
    /// Queue one alert and try to deliver it (and anything else waiting).
    Send(SendArgs),
    /// Retry the alerts waiting in the outbox.
    Flush(FlushArgs),
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Kind {
    /// A fall.
    Fall,
    /// The person was not found.
    PersonNotFound,
    /// A room could not be reached (--landmark).
    RoomUnreachable,
    /// The robot needs attention (--message).
    RobotFault,
}

#[derive(Args)]
pub struct SinkArgs {
    /// Responder address (repeat for several).
    #[arg(long = "to", required = true)]
    to: Vec<String>,
    /// Sender address.
    #[arg(long, default_value = DEFAULT_FROM)]
    from: String,
    /// SMTP server: smtp://host:port (plain; add ?tls=required for STARTTLS) or smtps://host:465 (implicit TLS).
    /// Credentials come from OMOBOT_SMTP_USER / OMOBOT_SMTP_PASSWORD or --credentials-file, never the URL.
    #[arg(long)]
    smtp_url: Option<String>,
    /// File with the SMTP user on line 1 and the password on line 2.
    #[arg(long)]
    credentials_file: Option<PathBuf>,
    /// Extra CA certificate (PEM) to trust for the SMTP server's TLS; with it smtp:// requires STARTTLS.
    #[arg(long)]
    ca_file: Option<PathBuf>,
    /// Write .eml files here instead of sending (the default sink, into out/alerts).
    #[arg(long, conflicts_with = "smtp_url")]
    eml_dir: Option<PathBuf>,
    /// Print the email to stdout instead of sending.
    #[arg(long, conflicts_with_all = ["smtp_url", "eml_dir"])]
    stdout: bool,
    /// Outbox folder.
    #[arg(long, default_value = "out/outbox")]
    outbox: PathBuf,
    /// Repeats of one kind of alert within this many seconds are merged.
    #[arg(long, default_value_t = 600.0)]
    cooldown_s: f64,
}

#[derive(Args)]
pub struct FlushArgs {
    #[command(flatten)]
    sink: SinkArgs,
    /// Try every waiting alert now, even those whose retry is not due yet.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
pub struct SendArgs {
    #[command(flatten)]
    sink: SinkArgs,
    /// What happened.
    #[arg(long, value_enum, default_value = "fall")]
    kind: Kind,
    /// Landmark for --kind room-unreachable.
    #[arg(long, default_value = "unknown")]
    landmark: String,
    /// Text for --kind robot-fault.
    #[arg(long, default_value = "test alert")]
    message: String,
    /// Image to attach (PNG or JPEG bytes, attached as given).
    #[arg(long)]
    image: Option<PathBuf>,
}

fn sink(args: &SinkArgs) -> anyhow::Result<Box<dyn AlertSink + Send>> {
    Ok(sink_for(&SinkSpec {
        from: args.from.clone(),
        to: args.to.clone(),
        smtp_url: args.smtp_url.clone(),
        credentials_file: args.credentials_file.clone(),
        ca_file: args.ca_file.clone(),
        stdout: args.stdout,
        eml_dir: args.eml_dir.clone().unwrap_or_else(|| PathBuf::from("out/alerts")),
    })?)
}

fn flush(args: &SinkArgs, outbox: &Outbox, force: bool) -> anyhow::Result<ExitCode> {
    let mut s = sink(args)?;
    let report = if force { outbox.flush_all(s.as_mut(), now_unix_s())? } else { outbox.flush(s.as_mut(), now_unix_s())? };
    for id in &report.delivered {
        eprintln!("delivered {id} via {}", s.name());
    }
    for (id, why) in &report.failed {
        eprintln!("not delivered {id}: {why} (kept in {}, retried later)", args.outbox.display());
    }
    for id in &report.deferred {
        eprintln!("waiting {id} (next retry not due yet)");
    }
    for p in &report.unreadable {
        eprintln!("unreadable outbox file {} (left in place)", p.display());
    }
    Ok(if report.failed.is_empty() && report.unreadable.is_empty() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

pub fn run(cmd: AlertCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        AlertCommand::Send(args) => {
            let policy = RetryPolicy { cooldown_s: args.sink.cooldown_s, ..Default::default() };
            let outbox = Outbox::open(&args.sink.outbox, policy)?;
            let kind = match args.kind {
                Kind::Fall => AlertKind::Fall,
                Kind::PersonNotFound => AlertKind::PersonNotFound,
                Kind::RoomUnreachable => AlertKind::RoomUnreachable { landmark: args.landmark.clone() },
                Kind::RobotFault => AlertKind::RobotFault { message: args.message.clone() },
            };
            let now = now_unix_s();
            let mut alert = Alert::new(kind, now);
            let image = match &args.image {
                Some(p) => {
                    alert.image_name = p.file_name().map(|n| n.to_string_lossy().into_owned());
                    Some(std::fs::read(p).with_context(|| format!("reading image {}", p.display()))?)
                }
                None => None,
            };
            eprintln!("{}", outbox.enqueue(&alert, image.as_deref(), now)?);
            flush(&args.sink, &outbox, false)
        }
        AlertCommand::Flush(args) => {
            let policy = RetryPolicy { cooldown_s: args.sink.cooldown_s, ..Default::default() };
            flush(&args.sink, &Outbox::open(&args.sink.outbox, policy)?, args.force)
        }
    }
}
