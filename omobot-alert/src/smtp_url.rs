//! Checking an SMTP server URL before anything is queued: `smtp://host[:port][/ehlo-name][?tls=…]`
//! or `smtps://host[:port]`. Unknown query keys are refused (a typo such as `?tsl=required` must not
//! silently send in plaintext), credentials in the URL are refused, and the URL is only ever shown
//! as its scheme, host and port.

/// Why an SMTP URL is refused. Messages show at most the scheme, host, port and query key names,
/// never a query value or user information.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SmtpUrlError {
    /// Not `smtp://` or `smtps://`.
    #[error("the SMTP URL must start with smtp:// or smtps://")]
    Scheme,
    /// No host.
    #[error("the SMTP URL has no host")]
    NoHost,
    /// The port is not a number in 1..=65535.
    #[error("the SMTP URL's port is not a number in 1..=65535")]
    Port,
    /// User information or a password key in the URL.
    #[error("put SMTP credentials in environment variables or a credentials file, not in the URL")]
    Credentials,
    /// A query key this program does not know.
    #[error("unknown key `{key}` in the SMTP URL's query (known: tls)")]
    UnknownKey {
        /// The key as given.
        key: String,
    },
    /// A query key given twice.
    #[error("key `{key}` given twice in the SMTP URL's query")]
    DuplicateKey {
        /// The key.
        key: String,
    },
    /// `tls=` with a value other than `required` or `opportunistic`, or `tls` on `smtps://`.
    #[error("tls must be `required` or `opportunistic` on smtp:// (smtps:// is always TLS)")]
    TlsValue,
}

/// How the connection is secured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SmtpSecurity {
    /// Plain text (`smtp://` without `tls`).
    Plain,
    /// STARTTLS if the server offers it.
    Opportunistic,
    /// STARTTLS, refusing to send without it.
    Required,
    /// Implicit TLS (`smtps://`).
    Wrapper,
}

/// A checked SMTP URL.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SmtpUrl {
    url: String,
    host: String,
    port: Option<u16>,
    security: SmtpSecurity,
}

const CREDENTIAL_KEYS: [&str; 6] = ["user", "username", "password", "pass", "passwd", "auth"];

impl SmtpUrl {
    /// Checks `url`.
    ///
    /// ```
    /// use omobot_alert::{SmtpSecurity, SmtpUrl, SmtpUrlError};
    /// let u = SmtpUrl::parse("smtp://mail.example.org:587?tls=required").unwrap();
    /// assert_eq!((u.host(), u.port(), u.security()), ("mail.example.org", Some(587), SmtpSecurity::Required));
    /// assert_eq!(u.to_string(), "smtp://mail.example.org:587");
    /// assert!(matches!(SmtpUrl::parse("smtp://h?tsl=required"), Err(SmtpUrlError::UnknownKey { .. })));
    /// assert_eq!(SmtpUrl::parse("smtp://h?password=x"), Err(SmtpUrlError::Credentials));
    /// ```
    pub fn parse(url: &str) -> Result<Self, SmtpUrlError> {
        let (scheme, rest) = url.split_once("://").ok_or(SmtpUrlError::Scheme)?;
        let wrapper = match scheme.to_ascii_lowercase().as_str() {
            "smtp" => false,
            "smtps" => true,
            _ => return Err(SmtpUrlError::Scheme),
        };
        let (before_query, query) = rest.split_once('?').map_or((rest, None), |(a, q)| (a, Some(q)));
        let authority = before_query.split_once('/').map_or(before_query, |(a, _)| a);
        if authority.contains('@') {
            return Err(SmtpUrlError::Credentials);
        }
        let (host, port) = split_host_port(authority)?;
        if host.is_empty() {
            return Err(SmtpUrlError::NoHost);
        }
        let mut security = if wrapper { SmtpSecurity::Wrapper } else { SmtpSecurity::Plain };
        let mut seen: Vec<String> = Vec::new();
        for pair in query.unwrap_or("").split('&').filter(|p| !p.is_empty()) {
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            let key = key.to_ascii_lowercase();
            if CREDENTIAL_KEYS.contains(&key.as_str()) {
                return Err(SmtpUrlError::Credentials);
            }
            if key != "tls" {
                return Err(SmtpUrlError::UnknownKey { key: key.chars().take(40).collect() });
            }
            if seen.contains(&key) {
                return Err(SmtpUrlError::DuplicateKey { key });
            }
            seen.push(key);
            security = match (wrapper, value) {
                (false, "required") => SmtpSecurity::Required,
                (false, "opportunistic") => SmtpSecurity::Opportunistic,
                _ => return Err(SmtpUrlError::TlsValue),
            };
        }
        Ok(Self { url: url.to_string(), host: host.to_string(), port, security })
    }

    /// The host.
    pub fn host(&self) -> &str {
        &self.host
    }

    /// The port, when given.
    pub fn port(&self) -> Option<u16> {
        self.port
    }

    /// How the connection is secured.
    pub fn security(&self) -> SmtpSecurity {
        self.security
    }

    /// The URL as given (holds no credentials: they are refused).
    pub fn as_str(&self) -> &str {
        &self.url
    }
}

/// Shows `scheme://host[:port]` only.
impl std::fmt::Display for SmtpUrl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let scheme = if self.security == SmtpSecurity::Wrapper { "smtps" } else { "smtp" };
        match self.port {
            Some(p) => write!(f, "{scheme}://{}:{p}", self.host),
            None => write!(f, "{scheme}://{}", self.host),
        }
    }
}

fn split_host_port(authority: &str) -> Result<(&str, Option<u16>), SmtpUrlError> {
    let parse_port = |p: &str| p.parse::<u16>().ok().filter(|&p| p > 0).ok_or(SmtpUrlError::Port);
    if let Some(v6) = authority.strip_prefix('[') {
        let (host, rest) = v6.split_once(']').ok_or(SmtpUrlError::NoHost)?;
        return match rest.strip_prefix(':') {
            Some(p) => Ok((host, Some(parse_port(p)?))),
            None if rest.is_empty() => Ok((host, None)),
            None => Err(SmtpUrlError::Port),
        };
    }
    match authority.rsplit_once(':') {
        Some((host, p)) => Ok((host, Some(parse_port(p)?))),
        None => Ok((authority, None)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_tls_typo_is_refused_not_sent_in_plaintext() {
        assert_eq!(SmtpUrl::parse("smtp://127.0.0.1:2525?tsl=required"), Err(SmtpUrlError::UnknownKey { key: "tsl".into() }));
        assert_eq!(SmtpUrl::parse("smtp://h?tls=require"), Err(SmtpUrlError::TlsValue));
        assert_eq!(SmtpUrl::parse("smtps://h?tls=required"), Err(SmtpUrlError::TlsValue));
        assert!(matches!(SmtpUrl::parse("smtp://h?tls=required&tls=required"), Err(SmtpUrlError::DuplicateKey { .. })));
    }

    #[test]
    fn regression_credentials_in_the_url_are_refused_and_never_shown() {
        for url in ["smtp://u:secret@h:25", "smtp://h:25?password=secret", "smtp://h?tls=required&user=me", "smtps://me@h"] {
            let e = SmtpUrl::parse(url).unwrap_err();
            assert_eq!(e, SmtpUrlError::Credentials, "{url}");
            assert!(!e.to_string().contains("secret"));
        }
        let e = SmtpUrl::parse("smtp://h?token=secret").unwrap_err();
        assert!(!e.to_string().contains("secret"), "{e}");
    }

    #[test]
    fn hosts_ports_and_display() {
        let u = SmtpUrl::parse("smtps://[::1]:465").unwrap();
        assert_eq!((u.host(), u.port(), u.security()), ("::1", Some(465), SmtpSecurity::Wrapper));
        let u = SmtpUrl::parse("SMTP://mail.example.org/robot.home?tls=opportunistic").unwrap();
        assert_eq!((u.to_string().as_str(), u.security()), ("smtp://mail.example.org", SmtpSecurity::Opportunistic));
        assert_eq!(SmtpUrl::parse("http://h"), Err(SmtpUrlError::Scheme));
        assert_eq!(SmtpUrl::parse("smtp://:25"), Err(SmtpUrlError::NoHost));
        assert_eq!(SmtpUrl::parse("smtp://h:0"), Err(SmtpUrlError::Port));
        assert_eq!(SmtpUrl::parse("smtp://h:99999"), Err(SmtpUrlError::Port));
    }
}
