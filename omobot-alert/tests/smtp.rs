//! Alerts against a real SMTP server (aiosmtpd, started here on 127.0.0.1): every responder gets
//! the message with a byte-identical image; with the server down the alert stays in the outbox and
//! is delivered once it is back; a crash between writing and sending loses nothing.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use omobot_alert::{Alert, AlertKind, MailSettings, Outbox, PersonVerdict, RetryPolicy, RobotPosition, SmtpSink};

mod support;

use support::{free_port, in_ci, start_smtp};

fn start(port: u16, dir: &Path) -> Option<support::SmtpServer> {
    start_smtp(port, dir, &[])
}

fn received(dir: &Path) -> Vec<(serde_json::Value, PathBuf)> {
    let mut out = Vec::new();
    for n in 1.. {
        let p = dir.join(format!("{n}.json"));
        let Ok(text) = std::fs::read_to_string(&p) else { break };
        out.push((serde_json::from_str(&text).unwrap(), dir.join(format!("{n}.att0"))));
    }
    out
}

fn alert(t: f64) -> Alert {
    let mut a = Alert::new(AlertKind::Fall, t);
    a.position = Some(RobotPosition { x_m: 2.6, y_m: -1.9, theta_rad: 3.1, place: Some("landmark B".into()) });
    a.persons = vec![PersonVerdict { score: 0.9, fallen: Some(true) }];
    a.image_name = Some("frame.png".into());
    a
}

fn mail() -> MailSettings {
    MailSettings::parse("omobot <robot@home.example>", &["a@example.org".into(), "Second <b@example.org>".into()]).unwrap()
}

fn image() -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/images/zidane.jpg")).unwrap()
}

#[test]
fn every_responder_gets_the_image_and_outages_lose_nothing() {
    let mail_dir = tempfile::tempdir().unwrap();
    let outbox_dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let Some(server) = start(port, mail_dir.path()) else { return };
    let url = format!("smtp://127.0.0.1:{port}");
    let img = image();
    let outbox = Outbox::open(outbox_dir.path(), RetryPolicy::default()).unwrap();

    // 1. Delivered to every responder, attachment byte-identical.
    let a = alert(1000.0);
    outbox.enqueue(&a, Some(&img), 1000.0).unwrap();
    let mut sink = SmtpSink::from_url(&url, None, mail(), None).unwrap();
    let r = outbox.flush(&mut sink, 1000.0).unwrap();
    assert_eq!(r.delivered, vec![a.id.clone()], "{r:?}");
    let got = received(mail_dir.path());
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].0["rcpt_tos"], serde_json::json!(["a@example.org", "b@example.org"]));
    assert!(got[0].0["subject"].as_str().unwrap().contains("A fall was detected near landmark B"));
    assert_eq!(std::fs::read(&got[0].1).unwrap(), img);

    // 2. Server down: the alert stays queued.
    drop(server);
    let b = Alert::new(AlertKind::RoomUnreachable { landmark: "C".into() }, 2000.0);
    outbox.enqueue(&b, None, 2000.0).unwrap();
    let r = outbox.flush(&mut sink, 2000.0).unwrap();
    assert_eq!(r.failed.len(), 1, "{r:?}");
    assert_eq!(outbox.pending().unwrap(), vec![b.id.clone()]);

    // 3. A crash between writing and sending: written, never sent, process gone.
    let c = Alert::new(AlertKind::PersonNotFound, 2001.0);
    outbox.enqueue(&c, None, 2001.0).unwrap();
    drop(outbox);

    // 4. Server back, robot restarted: both are delivered once the backoff has passed.
    let Some(_server) = start(port, mail_dir.path()) else { return };
    let outbox = Outbox::open(outbox_dir.path(), RetryPolicy::default()).unwrap();
    let r = outbox.flush(&mut sink, 2100.0).unwrap();
    assert_eq!(r.delivered.len(), 2, "{r:?}");
    assert!(outbox.pending().unwrap().is_empty());
    let subjects: Vec<String> = received(mail_dir.path()).iter().map(|(v, _)| v["subject"].as_str().unwrap().to_string()).collect();
    assert!(subjects.iter().any(|s| s.contains("could not reach C")), "{subjects:?}");
    assert!(subjects.iter().any(|s| s.contains("not found")), "{subjects:?}");
}

#[test]
fn credentials_never_go_in_the_url() {
    let e = SmtpSink::from_url("smtp://user:secret@127.0.0.1:25", None, mail(), None).err().unwrap();
    assert!(!e.to_string().contains("secret"));
}

/// A private CA and a server certificate for 127.0.0.1 signed by it (openssl). Returns
/// (CA certificate, server certificate, server key).
fn private_ca(dir: &Path) -> Option<(PathBuf, PathBuf, PathBuf)> {
    let (ca, ca_key, cert, key, csr, ext) =
        (dir.join("ca.pem"), dir.join("ca.key"), dir.join("cert.pem"), dir.join("key.pem"), dir.join("leaf.csr"), dir.join("ext.cnf"));
    std::fs::write(&ext, "subjectAltName=IP:127.0.0.1\nbasicConstraints=CA:FALSE\nextendedKeyUsage=serverAuth\n").unwrap();
    let run = |args: &[&str], paths: &[&Path]| {
        Command::new("openssl").args(args).args(paths).stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success())
    };
    let ok = run(
        &[
            "req",
            "-x509",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-days",
            "1",
            "-subj",
            "/CN=omobot test CA",
            "-addext",
            "basicConstraints=critical,CA:TRUE",
            "-addext",
            "keyUsage=critical,keyCertSign",
            "-keyout",
        ],
        &[&ca_key, Path::new("-out"), &ca],
    ) && run(&["req", "-newkey", "rsa:2048", "-nodes", "-subj", "/CN=127.0.0.1", "-keyout"], &[&key, Path::new("-out"), &csr])
        && run(
            &["x509", "-req", "-days", "1", "-set_serial", "2", "-in"],
            &[&csr, Path::new("-CA"), &ca, Path::new("-CAkey"), &ca_key, Path::new("-extfile"), &ext, Path::new("-out"), &cert],
        );
    if !ok {
        assert!(!in_ci(), "openssl is required under CI");
        eprintln!("note: skipping, openssl could not make certificates");
        return None;
    }
    Some((ca, cert, key))
}

#[test]
fn starttls_and_implicit_tls_deliver() {
    let work = tempfile::tempdir().unwrap();
    let Some((ca, cert, key)) = private_ca(work.path()) else { return };
    let pem = std::fs::read(&ca).unwrap();
    for (mode, scheme) in [("starttls", "smtp"), ("implicit", "smtps")] {
        let mail_dir = work.path().join(mode);
        let port = free_port();
        let Some(_server) = start_smtp(port, &mail_dir, &[&cert, &key, Path::new(mode)]) else { return };
        let url = format!("{scheme}://127.0.0.1:{port}");
        let mut sink = SmtpSink::from_url(&url, None, mail(), Some(&pem)).unwrap();
        let outbox = Outbox::open(&work.path().join(format!("outbox-{mode}")), RetryPolicy::default()).unwrap();
        let a = alert(5000.0);
        outbox.enqueue(&a, Some(&image()), 5000.0).unwrap();
        let r = outbox.flush(&mut sink, 5000.0).unwrap();
        assert_eq!(r.delivered, vec![a.id.clone()], "{mode}: {r:?}");
        assert_eq!(std::fs::read(&received(&mail_dir)[0].1).unwrap(), image(), "{mode}");
        // Without the CA the server's certificate is refused, and the alert is kept.
        let mut untrusted = SmtpSink::from_url(&url, None, mail(), None).unwrap();
        if scheme == "smtps" {
            outbox.enqueue(&alert(9000.0), None, 9000.0).unwrap();
            let r = outbox.flush(&mut untrusted, 9000.0).unwrap();
            assert_eq!(r.failed.len(), 1, "{mode}: an untrusted certificate must not be accepted: {r:?}");
        }
    }
}
