//! `omobot alert send` and `omobot alert flush`: test an alert configuration, and retry the outbox.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use clap::{Args, Subcommand, ValueEnum};
use omobot_alert::{
    Alert, AlertKind, Courier, CourierConfig, CourierEvent, DEFAULT_FROM, DEFAULT_SMTP_TIMEOUT_S, FlushReport, Outbox, RetryPolicy,
    SinkSpec, default_sink_factory, flush_routed, now_unix_s,
};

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
pub struct RouteArgs {
    /// Responder address (repeat for several).
    #[arg(long = "to")]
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
    /// Connect and send timeout of the SMTP server, seconds.
    #[arg(long, default_value_t = DEFAULT_SMTP_TIMEOUT_S)]
    timeout_s: f64,
}

impl RouteArgs {
    fn spec(&self) -> SinkSpec {
        SinkSpec {
            from: self.from.clone(),
            to: self.to.clone(),
            smtp_url: self.smtp_url.clone(),
            credentials_file: self.credentials_file.clone(),
            ca_file: self.ca_file.clone(),
            stdout: self.stdout,
            eml_dir: self.eml_dir.clone().unwrap_or_else(|| PathBuf::from("out/alerts")),
            timeout_s: self.timeout_s,
        }
    }
}

#[derive(Args)]
pub struct OutboxArgs {
    /// Outbox folder.
    #[arg(long, default_value = "out/outbox")]
    outbox: PathBuf,
    /// Deliveries at once.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u16).range(1..=16))]
    parallel: u16,
}

#[derive(Args)]
pub struct FlushArgs {
    #[command(flatten)]
    outbox: OutboxArgs,
    /// Try every waiting alert now, even those whose retry is not due yet.
    #[arg(long)]
    force: bool,
    /// Responders for entries queued without any (by an older version); every other entry goes
    /// where it was queued for. With --to, the other route options apply to those entries too.
    #[command(flatten)]
    route: RouteArgs,
}

#[derive(Args)]
pub struct SendArgs {
    #[command(flatten)]
    route: RouteArgs,
    #[command(flatten)]
    outbox: OutboxArgs,
    /// Repeats of one kind of alert within this many seconds, while the first still waits, are merged.
    #[arg(long, default_value_t = 600.0)]
    cooldown_s: f64,
    /// A second outbox folder, used when --outbox cannot be written.
    #[arg(long)]
    fallback_outbox: Option<PathBuf>,
    /// What happened.
    #[arg(long, value_enum, default_value = "fall")]
    kind: Kind,
    /// Landmark for --kind room-unreachable.
    #[arg(long, default_value = "unknown")]
    landmark: String,
    /// Text for --kind robot-fault.
    #[arg(long, default_value = "test alert")]
    message: String,
    /// Image to attach (PNG or JPEG; labelled by its bytes).
    #[arg(long)]
    image: Option<PathBuf>,
}

fn print_report(report: &FlushReport, outbox: &Path) -> ExitCode {
    for id in &report.delivered {
        eprintln!("delivered {id}");
    }
    for (id, why) in &report.failed {
        eprintln!("not delivered {id}: {why} (kept in {}, retried later)", outbox.display());
    }
    for id in &report.deferred {
        eprintln!("waiting {id} (next retry not due yet)");
    }
    for p in &report.unreadable {
        eprintln!("unreadable outbox file {} (left in place)", p.display());
    }
    if report.failed.is_empty() && report.unreadable.is_empty() { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}

pub fn run(cmd: AlertCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        AlertCommand::Send(args) => {
            let route = args.route.spec();
            if route.to.is_empty() {
                bail!("give at least one responder with --to");
            }
            let kind = match args.kind {
                Kind::Fall => AlertKind::Fall,
                Kind::PersonNotFound => AlertKind::PersonNotFound,
                Kind::RoomUnreachable => AlertKind::RoomUnreachable { landmark: args.landmark.clone() },
                Kind::RobotFault => AlertKind::RobotFault { message: args.message.clone() },
            };
            let mut alert = Alert::new(kind, now_unix_s());
            let image = match &args.image {
                Some(p) => {
                    alert.image_name = p.file_name().map(|n| n.to_string_lossy().into_owned());
                    let bytes = omobot_core::read_bounded(p, omobot_alert::MAX_ALERT_IMAGE_BYTES as u64)
                        .with_context(|| format!("image {}", p.display()))?;
                    Some(bytes)
                }
                None => None,
            };
            let mut config = CourierConfig::new(&args.outbox.outbox);
            config.policy = RetryPolicy { cooldown_s: args.cooldown_s, ..Default::default() };
            config.max_parallel = usize::from(args.outbox.parallel);
            if let Some(dir) = &args.fallback_outbox {
                config.fallback_dir = Some(dir.clone());
            }
            let courier = Courier::start(config, default_sink_factory())?;
            let raised = courier.raise(&alert, image.as_deref(), &route)?;
            eprintln!("{raised}");
            let done = courier.wait_idle(Duration::from_secs_f64(route.timeout_s * 2.0 + 5.0));
            let mut events = courier.events();
            let left = courier.shutdown(Duration::from_secs(1));
            events.extend(left.events.iter().cloned());
            let mut failed = false;
            for event in events {
                match event {
                    CourierEvent::Delivered { id, via } => eprintln!("delivered {id} via {via}"),
                    CourierEvent::Failed { id, why, .. } => {
                        failed = true;
                        eprintln!("not delivered {id}: {why} (kept in {}, retried later)", args.outbox.outbox.display());
                    }
                    CourierEvent::Unreadable { path } => eprintln!("unreadable outbox file {} (left in place)", path.display()),
                }
            }
            for alert in &left.unsaved {
                eprintln!("LOST: alert {} could be neither delivered nor written to any folder", alert.id);
            }
            Ok(if done && !failed && left.unsaved.is_empty() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
        }
        AlertCommand::Flush(args) => {
            let default_route = if args.route.to.is_empty() { None } else { Some(args.route.spec()) };
            if let Some(r) = &default_route {
                r.validate()?;
            }
            let outbox = Outbox::open(&args.outbox.outbox, RetryPolicy::default())?;
            let report =
                flush_routed(&outbox, default_route.as_ref(), &default_sink_factory(), args.force, usize::from(args.outbox.parallel))?;
            Ok(print_report(&report, &args.outbox.outbox))
        }
    }
}
