//! Where alerts go: an SMTP server (STARTTLS or implicit TLS, or plain on loopback for tests),
//! a folder of `.eml` files, or any writer (stdout for debugging).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use lettre::message::Mailbox;
use lettre::transport::smtp::authentication::Credentials;
use lettre::transport::smtp::client::{Certificate, Tls, TlsParameters};
use lettre::{FileTransport, SmtpTransport, Transport};
use serde::{Deserialize, Serialize};

use crate::alert::Alert;
use crate::message;
use crate::smtp_url::{SmtpSecurity, SmtpUrl, SmtpUrlError};

/// Errors of a sink. Messages never contain credentials.
#[derive(Debug, thiserror::Error)]
pub enum SinkError {
    /// No responder address was given.
    #[error("no responders given")]
    NoResponders,
    /// An address does not parse.
    #[error("address `{address}`")]
    Address {
        /// The address as given.
        address: String,
        /// Why it does not parse.
        #[source]
        source: lettre::address::AddressError,
    },
    /// The SMTP URL is refused (unknown keys, credentials, bad host or port).
    #[error(transparent)]
    Url(#[from] SmtpUrlError),
    /// The SMTP transport could not be built from the URL.
    #[error("SMTP URL `{url}`")]
    SmtpUrl {
        /// The URL, scheme, host and port only.
        url: String,
        /// Why.
        #[source]
        source: lettre::transport::smtp::Error,
    },
    /// The extra CA certificate is not valid PEM.
    #[error("CA certificate")]
    Certificate(#[source] lettre::transport::smtp::Error),
    /// The TLS parameters could not be built.
    #[error("TLS setup")]
    Tls(#[source] lettre::transport::smtp::Error),
    /// A file the sink needs (credentials, CA certificate) could not be read.
    #[error("cannot read {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: omobot_core::FileError,
    },
    /// The credentials file does not hold a user and a password.
    #[error("credentials file {}: expected the user on line 1 and the password on line 2", path.display())]
    CredentialsFormat {
        /// The file.
        path: PathBuf,
    },
    /// The `.eml` folder could not be created.
    #[error("cannot create {}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The email could not be built (bad address, …).
    #[error("building the email")]
    Message(#[from] lettre::error::Error),
    /// The server did not answer within the timeout; the alert stays in the outbox.
    #[error("delivery via {sink} timed out after {after_s:.0} s (no answer from the server)")]
    Timeout {
        /// The sink.
        sink: String,
        /// The timeout, seconds.
        after_s: f64,
    },
    /// The timeout is not a positive number of seconds of at most an hour.
    #[error("the SMTP timeout must be in (0, 3600] s, not {0}")]
    TimeoutValue(f64),
    /// Delivery failed; the alert stays in the outbox.
    #[error("delivery via {sink} failed")]
    Delivery {
        /// The sink.
        sink: String,
        /// What failed.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// Sender and responders.
#[derive(Debug, Clone)]
pub struct MailSettings {
    /// The From address.
    pub from: Mailbox,
    /// The responders.
    pub to: Vec<Mailbox>,
}

impl MailSettings {
    /// Parses addresses such as `Robot <robot@example.org>`.
    pub fn parse(from: &str, to: &[String]) -> Result<Self, SinkError> {
        let parse = |s: &str| s.parse::<Mailbox>().map_err(|source| SinkError::Address { address: s.to_string(), source });
        if to.is_empty() {
            return Err(SinkError::NoResponders);
        }
        Ok(Self { from: parse(from)?, to: to.iter().map(|t| parse(t)).collect::<Result<_, _>>()? })
    }
}

/// Anything that delivers alerts.
pub trait AlertSink {
    /// Delivers one alert with its image; `Ok` only once the receiver accepted it.
    fn deliver(&mut self, alert: &Alert, image: Option<&[u8]>) -> Result<(), SinkError>;
    /// A name for messages (never with credentials).
    fn name(&self) -> String;
}

/// Credentials from environment variables (`user_var`, `password_var`) or, failing that, a file
/// holding the user on its first line and the password on its second. `None` when neither is set.
pub fn credentials_from(user_var: &str, password_var: &str, file: Option<&Path>) -> Result<Option<Credentials>, SinkError> {
    if let (Ok(u), Ok(p)) = (std::env::var(user_var), std::env::var(password_var)) {
        return Ok(Some(Credentials::new(u, p)));
    }
    let Some(path) = file else { return Ok(None) };
    let text =
        omobot_core::read_bounded_text(path, MAX_SIDE_FILE_BYTES).map_err(|source| SinkError::Read { path: path.to_path_buf(), source })?;
    let mut lines = text.lines();
    match (lines.next(), lines.next()) {
        (Some(u), Some(p)) if !u.trim().is_empty() => {
            Ok(Some(Credentials::new(u.trim().to_string(), p.trim_end_matches(['\r', '\n']).to_string())))
        }
        _ => Err(SinkError::CredentialsFormat { path: path.to_path_buf() }),
    }
}

/// The largest credentials or CA certificate file read, bytes.
const MAX_SIDE_FILE_BYTES: u64 = 1 << 20;

/// The default connect and send timeout of SMTP deliveries, seconds.
pub const DEFAULT_SMTP_TIMEOUT_S: f64 = 10.0;

/// SMTP through lettre.
pub struct SmtpSink {
    transport: SmtpTransport,
    mail: MailSettings,
    label: String,
    timeout_s: f64,
}

/// Whether an SMTP error is a timeout (a socket read timeout shows as `WouldBlock` on Linux).
fn is_timeout(e: &lettre::transport::smtp::Error) -> bool {
    let mut cause: Option<&(dyn std::error::Error + 'static)> = std::error::Error::source(e);
    while let Some(c) = cause {
        if let Some(io) = c.downcast_ref::<std::io::Error>() {
            return matches!(io.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock);
        }
        cause = c.source();
    }
    e.is_timeout()
}

impl SmtpSink {
    /// From a URL checked by [`SmtpUrl::parse`]: `smtp://host:port` (plain; STARTTLS with
    /// `?tls=required` or `?tls=opportunistic`), `smtps://host:465` (implicit TLS). Credentials go
    /// in `credentials`, never in the URL. `extra_root_pem` adds a trusted CA (PEM) to the
    /// system's, for a server with a private CA; with it, plain `smtp://` URLs require STARTTLS.
    /// Connecting and each exchange with the server time out after `timeout_s`.
    pub fn from_url(
        url: &str,
        credentials: Option<Credentials>,
        mail: MailSettings,
        extra_root_pem: Option<&[u8]>,
        timeout_s: f64,
    ) -> Result<Self, SinkError> {
        let checked = SmtpUrl::parse(url)?;
        if !(timeout_s.is_finite() && timeout_s > 0.0 && timeout_s <= 3600.0) {
            return Err(SinkError::TimeoutValue(timeout_s));
        }
        let label = checked.to_string();
        let mut builder = SmtpTransport::from_url(checked.as_str())
            .map_err(|source| SinkError::SmtpUrl { url: label.clone(), source })?
            .timeout(Some(Duration::from_secs_f64(timeout_s)));
        if let Some(pem) = extra_root_pem {
            let cert = Certificate::from_pem(pem).map_err(SinkError::Certificate)?;
            let params =
                TlsParameters::builder(checked.host().to_string()).add_root_certificate(cert).build_rustls().map_err(SinkError::Tls)?;
            builder = builder.tls(if checked.security() == SmtpSecurity::Wrapper { Tls::Wrapper(params) } else { Tls::Required(params) });
        }
        if let Some(c) = credentials {
            builder = builder.credentials(c);
        }
        Ok(Self { transport: builder.build(), mail, label, timeout_s })
    }
}

impl AlertSink for SmtpSink {
    fn deliver(&mut self, alert: &Alert, image: Option<&[u8]>) -> Result<(), SinkError> {
        let msg = message::build(alert, &self.mail.from, &self.mail.to, image)?;
        self.transport.send(&msg).map(|_| ()).map_err(|e| {
            if is_timeout(&e) {
                SinkError::Timeout { sink: self.label.clone(), after_s: self.timeout_s }
            } else {
                SinkError::Delivery { sink: self.label.clone(), source: Box::new(e) }
            }
        })
    }

    fn name(&self) -> String {
        self.label.clone()
    }
}

/// A folder of `.eml` files (one per alert, named by lettre).
pub struct EmlDirSink {
    dir: PathBuf,
    mail: MailSettings,
}

impl EmlDirSink {
    /// Writes into `dir`, creating it.
    pub fn new(dir: &Path, mail: MailSettings) -> Result<Self, SinkError> {
        std::fs::create_dir_all(dir).map_err(|source| SinkError::Folder { path: dir.to_path_buf(), source })?;
        Ok(Self { dir: dir.to_path_buf(), mail })
    }
}

impl AlertSink for EmlDirSink {
    fn deliver(&mut self, alert: &Alert, image: Option<&[u8]>) -> Result<(), SinkError> {
        let msg = message::build(alert, &self.mail.from, &self.mail.to, image)?;
        FileTransport::new(&self.dir).send(&msg).map(|_| ()).map_err(|e| SinkError::Delivery { sink: self.name(), source: Box::new(e) })
    }

    fn name(&self) -> String {
        format!("eml folder {}", self.dir.display())
    }
}

/// Writes each alert's email to a writer (stdout for debugging).
pub struct WriterSink<W: Write> {
    writer: W,
    mail: MailSettings,
}

impl<W: Write> WriterSink<W> {
    /// A sink writing to `writer`.
    pub fn new(writer: W, mail: MailSettings) -> Self {
        Self { writer, mail }
    }
}

impl<W: Write> AlertSink for WriterSink<W> {
    fn deliver(&mut self, alert: &Alert, image: Option<&[u8]>) -> Result<(), SinkError> {
        let msg = message::build(alert, &self.mail.from, &self.mail.to, image)?;
        self.writer
            .write_all(&msg.formatted())
            .and_then(|_| self.writer.flush())
            .map_err(|e| SinkError::Delivery { sink: self.name(), source: Box::new(e) })
    }

    fn name(&self) -> String {
        "writer".into()
    }
}

/// The default sender.
pub const DEFAULT_FROM: &str = "omobot <omobot@localhost>";
/// Environment variable holding the SMTP user.
pub const SMTP_USER_ENV: &str = "OMOBOT_SMTP_USER";
/// Environment variable holding the SMTP password.
pub const SMTP_PASSWORD_ENV: &str = "OMOBOT_SMTP_PASSWORD";

/// Where alerts go, as a command line or a run configuration names it; the outbox keeps it with
/// each entry, so a retry goes where the alert was meant to go (credentials are not kept: they
/// come from the environment or the credentials file at each try).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SinkSpec {
    /// The From address.
    pub from: String,
    /// The responders.
    pub to: Vec<String>,
    /// SMTP server URL (see [`SmtpSink::from_url`]); credentials from [`SMTP_USER_ENV`] and
    /// [`SMTP_PASSWORD_ENV`] or `credentials_file`.
    pub smtp_url: Option<String>,
    /// File with the SMTP user on line 1 and the password on line 2.
    pub credentials_file: Option<PathBuf>,
    /// Extra CA certificate (PEM) to trust for the SMTP server's TLS.
    pub ca_file: Option<PathBuf>,
    /// Without an SMTP URL: write the emails to stdout instead of files.
    pub stdout: bool,
    /// Without an SMTP URL (and not `stdout`): the folder of `.eml` files.
    pub eml_dir: PathBuf,
    /// Connect and send timeout of SMTP deliveries, seconds.
    #[serde(default = "default_timeout_s")]
    pub timeout_s: f64,
}

fn default_timeout_s() -> f64 {
    DEFAULT_SMTP_TIMEOUT_S
}

impl SinkSpec {
    /// `.eml` files in `eml_dir` from [`DEFAULT_FROM`] to `to`.
    pub fn eml(to: Vec<String>, eml_dir: &Path) -> Self {
        Self {
            from: DEFAULT_FROM.to_string(),
            to,
            smtp_url: None,
            credentials_file: None,
            ca_file: None,
            stdout: false,
            eml_dir: eml_dir.to_path_buf(),
            timeout_s: DEFAULT_SMTP_TIMEOUT_S,
        }
    }

    /// Checks everything that can be checked without sending: the addresses, the SMTP URL, the
    /// timeout, the credentials and CA files (by building the sink). Call it before queuing.
    pub fn validate(&self) -> Result<(), SinkError> {
        sink_for(self).map(drop)
    }
}

/// The sink a spec names: SMTP when a URL is given, else stdout when asked, else `.eml` files.
pub fn sink_for(spec: &SinkSpec) -> Result<Box<dyn AlertSink + Send>, SinkError> {
    let mail = MailSettings::parse(&spec.from, &spec.to)?;
    Ok(match (&spec.smtp_url, spec.stdout) {
        (Some(url), _) => {
            let creds = credentials_from(SMTP_USER_ENV, SMTP_PASSWORD_ENV, spec.credentials_file.as_deref())?;
            let ca = spec
                .ca_file
                .as_ref()
                .map(|p| omobot_core::read_bounded(p, MAX_SIDE_FILE_BYTES).map_err(|source| SinkError::Read { path: p.clone(), source }))
                .transpose()?;
            Box::new(SmtpSink::from_url(url, creds, mail, ca.as_deref(), spec.timeout_s)?)
        }
        (None, true) => Box::new(WriterSink::new(std::io::stdout(), mail)),
        (None, false) => Box::new(EmlDirSink::new(&spec.eml_dir, mail)?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_picks_the_sink_and_errors_keep_their_cause() {
        let dir = tempfile::tempdir().unwrap();
        let spec = SinkSpec::eml(vec!["a@example.org".into()], &dir.path().join("eml"));
        assert!(sink_for(&spec).unwrap().name().contains("eml folder"));
        assert!(dir.path().join("eml").is_dir());
        let smtp = SinkSpec { smtp_url: Some("smtp://127.0.0.1:2525".into()), ..spec.clone() };
        assert_eq!(sink_for(&smtp).unwrap().name(), "smtp://127.0.0.1:2525");
        let bad = SinkSpec { to: vec!["not an address".into()], ..spec.clone() };
        let err = sink_for(&bad).err().unwrap();
        assert!(matches!(err, SinkError::Address { .. }));
        assert!(std::error::Error::source(&err).is_some());
        assert!(matches!(sink_for(&SinkSpec { to: vec![], ..spec.clone() }), Err(SinkError::NoResponders)));
        let ca = SinkSpec { ca_file: Some(dir.path().join("missing.pem")), ..smtp };
        assert!(matches!(sink_for(&ca), Err(SinkError::Read { .. })));
    }
}
