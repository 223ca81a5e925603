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
    // A later send to someone else with the server up does not take the waiting alert along.
    let other = omobot()
        .args(["alert", "send", "--kind", "person-not-found", "--to", "b@example.org", "--smtp-url", &url])
        .arg("--outbox")
        .arg(&outbox)
        .output()
        .unwrap();
    assert!(other.status.success(), "{}", String::from_utf8_lossy(&other.stderr));
    // The flush needs no --to: the waiting alert keeps its own responders.
    let flush = omobot().args(["alert", "flush", "--force"]).arg("--outbox").arg(&outbox).output().unwrap();
    assert!(flush.status.success(), "{}", String::from_utf8_lossy(&flush.stderr));
    let record =
        |n: u32| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(mail.join(format!("{n}.json"))).unwrap()).unwrap() };
    assert_eq!(record(1)["rcpt_tos"], serde_json::json!(["b@example.org"]));
    assert_eq!(record(2)["rcpt_tos"], serde_json::json!(["a@example.org"]));
    assert!(record(2)["subject"].as_str().unwrap().contains("A fall was detected"));
    assert!(!mail.join("3.json").exists());
}

#[test]
fn regression_bad_routes_are_refused_before_anything_is_queued() {
    let dir = tempfile::tempdir().unwrap();
    let outbox = dir.path().join("outbox");
    let cases: [(&[&str], &str); 4] = [
        (&["--to", "not an address"], "not an address"),
        (&["--to", "a@example.org", "--smtp-url", "smtp://127.0.0.1:2525?tsl=required"], "unknown key `tsl`"),
        (&["--to", "a@example.org", "--smtp-url", "smtp://127.0.0.1:2525?password=hunter2"], "credentials"),
        (&["--to", "a@example.org", "--smtp-url", "smtp://me:hunter2@127.0.0.1:2525"], "credentials"),
    ];
    for (args, says) in cases {
        let out = omobot().args(["alert", "send"]).args(args).arg("--outbox").arg(&outbox).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("hunter2"), "{err}");
        let queued = std::fs::read_dir(&outbox).map(|d| d.flatten().filter(|e| e.path().extension().is_some_and(|x| x == "json")).count());
        assert_eq!(queued.unwrap_or(0), 0, "{args:?} queued an alert");
    }
}
