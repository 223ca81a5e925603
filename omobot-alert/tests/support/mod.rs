//! A real SMTP server for tests: `scripts/smtp_sink.py` (aiosmtpd) on 127.0.0.1, started and
//! stopped by the test. Shared by this crate's tests and the CLI's (`#[path]`).
#![allow(dead_code, clippy::print_stderr, clippy::unwrap_used)]

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::Path;
use std::process::{Child, Command, Stdio};

/// True under CI (`CI` set), where aiosmtpd and openssl must be present.
pub fn in_ci() -> bool {
    std::env::var_os("CI").is_some_and(|v| !v.is_empty() && v != "false" && v != "0")
}

/// A free port on 127.0.0.1.
pub fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// The running server; killed on drop.
pub struct SmtpServer(Child);

impl Drop for SmtpServer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts the server on `port`, saving messages into `dir`; `tls` is empty or
/// `[cert, key, "starttls"|"implicit"]`. `None` (a failure under CI) when aiosmtpd is missing.
pub fn start_smtp(port: u16, dir: &Path, tls: &[&Path]) -> Option<SmtpServer> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/smtp_sink.py");
    let mut child = Command::new("python3")
        .arg(script)
        .arg(port.to_string())
        .arg(dir)
        .args(tls)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .ok()?;
    let mut line = String::new();
    BufReader::new(child.stdout.take()?).read_line(&mut line).ok()?;
    if line.trim() != "ready" {
        let _ = child.kill();
        assert!(!in_ci(), "aiosmtpd (pip install aiosmtpd) is required under CI");
        eprintln!("note: skipping, aiosmtpd is not available");
        return None;
    }
    Some(SmtpServer(child))
}
