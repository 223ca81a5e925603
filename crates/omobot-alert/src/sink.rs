//! Where alerts go: an SMTP server (STARTTLS or implicit TLS, or plain on loopback for tests),
//! a folder of `.eml` files, or any writer (stdout for debugging).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use lettre::message::Mailbox;
use lettre::transport::smtp::authentication::Credentials;
use lettre::transport::smtp::client::{Certificate, Tls, TlsParameters};
use lettre::{FileTransport, SmtpTransport, Transport};

use crate::alert::Alert;
use crate::message;

/// Errors of a sink. Messages never contain credentials.
#[derive(Debug, thiserror::Error)]
pub enum SinkError {
    /// The sink's configuration is wrong.
    #[error("alert sink configuration: {0}")]
    Config(String),
    /// The email could not be built (bad address, …).
    #[error("building the email: {0}")]
    Message(String),
    /// Delivery failed; the alert stays in the outbox.
    #[error("delivery via {sink} failed: {reason}")]
    Delivery {
        /// The sink.
        sink: String,
        /// What failed.
        reason: String,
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
        let parse = |s: &str| s.parse::<Mailbox>().map_err(|e| SinkError::Config(format!("address `{s}`: {e}")));
        if to.is_empty() {
            return Err(SinkError::Config("no responders given".into()));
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
    let text = std::fs::read_to_string(path).map_err(|e| SinkError::Config(format!("credentials file {}: {e}", path.display())))?;
    let mut lines = text.lines();
    match (lines.next(), lines.next()) {
        (Some(u), Some(p)) if !u.trim().is_empty() => {
            Ok(Some(Credentials::new(u.trim().to_string(), p.trim_end_matches(['\r', '\n']).to_string())))
        }
        _ => Err(SinkError::Config(format!("credentials file {}: expected the user on line 1 and the password on line 2", path.display()))),
    }
}

/// SMTP through lettre.
pub struct SmtpSink {
    transport: SmtpTransport,
    mail: MailSettings,
    label: String,
}

impl SmtpSink {
    /// From a URL: `smtp://host:port` (plain; STARTTLS with `?tls=required` or `?tls=opportunistic`),
    /// `smtps://host:465` (implicit TLS). Credentials go in `credentials`, never in the URL.
    /// `extra_root_pem` adds a trusted CA (PEM) to the system's, for a server with a private CA;
    /// with it, plain `smtp://` URLs require STARTTLS.
    pub fn from_url(
        url: &str,
        credentials: Option<Credentials>,
        mail: MailSettings,
        extra_root_pem: Option<&[u8]>,
    ) -> Result<Self, SinkError> {
        if url.contains('@') {
            return Err(SinkError::Config("put SMTP credentials in environment variables or a credentials file, not in the URL".into()));
        }
        let mut builder = SmtpTransport::from_url(url)
            .map_err(|e| SinkError::Config(format!("SMTP URL `{url}`: {e}")))?
            .timeout(Some(Duration::from_secs(15)));
        if let Some(pem) = extra_root_pem {
            let host = url.split("://").nth(1).unwrap_or("").split([':', '/', '?']).next().unwrap_or("").to_string();
            let cert = Certificate::from_pem(pem).map_err(|e| SinkError::Config(format!("CA certificate: {e}")))?;
            let params = TlsParameters::builder(host)
                .add_root_certificate(cert)
                .build_rustls()
                .map_err(|e| SinkError::Config(format!("TLS: {e}")))?;
            builder = builder.tls(if url.starts_with("smtps://") { Tls::Wrapper(params) } else { Tls::Required(params) });
        }
        if let Some(c) = credentials {
            builder = builder.credentials(c);
        }
        Ok(Self { transport: builder.build(), mail, label: url.to_string() })
    }
}

impl AlertSink for SmtpSink {
    fn deliver(&mut self, alert: &Alert, image: Option<&[u8]>) -> Result<(), SinkError> {
        let msg = message::build(alert, &self.mail.from, &self.mail.to, image).map_err(|e| SinkError::Message(e.to_string()))?;
        self.transport.send(&msg).map(|_| ()).map_err(|e| SinkError::Delivery { sink: self.label.clone(), reason: e.to_string() })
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
        std::fs::create_dir_all(dir).map_err(|e| SinkError::Config(format!("{}: {e}", dir.display())))?;
        Ok(Self { dir: dir.to_path_buf(), mail })
    }
}

impl AlertSink for EmlDirSink {
    fn deliver(&mut self, alert: &Alert, image: Option<&[u8]>) -> Result<(), SinkError> {
        let msg = message::build(alert, &self.mail.from, &self.mail.to, image).map_err(|e| SinkError::Message(e.to_string()))?;
        FileTransport::new(&self.dir).send(&msg).map(|_| ()).map_err(|e| SinkError::Delivery { sink: self.name(), reason: e.to_string() })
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
        let msg = message::build(alert, &self.mail.from, &self.mail.to, image).map_err(|e| SinkError::Message(e.to_string()))?;
        self.writer
            .write_all(&msg.formatted())
            .and_then(|_| self.writer.flush())
            .map_err(|e| SinkError::Delivery { sink: self.name(), reason: e.to_string() })
    }

    fn name(&self) -> String {
        "writer".into()
    }
}
