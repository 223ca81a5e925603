//! `omobot alert send` / `flush`: an .eml file with the picture by default, and through a real
//! SMTP server (aiosmtpd on 127.0.0.1) an alert that waits in the outbox while the server is down.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::path::Path;
use std::process::Command;

fn omobot() -> Command {
    Command::new(env!("CARGO_BIN_EXE_omobot"))
}

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

#[path = "../../omobot-alert/tests/support/mod.rs"]
mod support;

#[test]
fn eml_sink_writes_the_message_with_the_picture() {
    let dir = tempfile::tempdir().unwrap();
    let (eml, outbox) = (dir.path().join("eml"), dir.path().join("outbox"));
    let out = omobot()
        .args(["alert", "send", "--to", "a@example.org", "--to", "b@example.org", "--kind", "room-unreachable", "--landmark", "C"])
        .arg("--image")
        .arg(root().join("assets/images/bus.jpg"))
        .arg("--eml-dir")
        .arg(&eml)
        .arg("--outbox")
        .arg(&outbox)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let files: Vec<_> = std::fs::read_dir(&eml).unwrap().flatten().collect();
    assert_eq!(files.len(), 1);
    let text = std::fs::read_to_string(files[0].path()).unwrap();
    assert!(text.contains("could not reach C") && text.contains("bus.jpg") && text.contains("b@example.org"));
    assert!(std::fs::read_dir(&outbox).unwrap().flatten().all(|e| e.file_name() == "cooldown.json"));
}

#[test]
fn smtp_outage_keeps_the_alert_until_flush() {
    let dir = tempfile::tempdir().unwrap();
    let (mail, outbox) = (dir.path().join("mail"), dir.path().join("outbox"));
    let port = support::free_port();
    let url = format!("smtp://127.0.0.1:{port}");
    let send = omobot().args(["alert", "send", "--to", "a@example.org", "--smtp-url", &url]).arg("--outbox").arg(&outbox).output().unwrap();
    assert_eq!(send.status.code(), Some(1), "server down must fail: {}", String::from_utf8_lossy(&send.stderr));
    assert!(String::from_utf8_lossy(&send.stderr).contains("kept in"));
    let Some(_server) = support::start_smtp(port, &mail, &[]) else { return };
    let flush = omobot()
        .args(["alert", "flush", "--force", "--to", "a@example.org", "--smtp-url", &url])
        .arg("--outbox")
        .arg(&outbox)
        .output()
        .unwrap();
    assert!(flush.status.success(), "{}", String::from_utf8_lossy(&flush.stderr));
    let record: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(mail.join("1.json")).unwrap()).unwrap();
    assert_eq!(record["rcpt_tos"], serde_json::json!(["a@example.org"]));
    assert!(record["subject"].as_str().unwrap().contains("A fall was detected"));
}
