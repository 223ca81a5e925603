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
    let mut sink = SmtpSink::from_url(&url, None, mail(), None, 10.0).unwrap();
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
    let e = SmtpSink::from_url("smtp://user:secret@127.0.0.1:25", None, mail(), None, 10.0).err().unwrap();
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
        let mut sink = SmtpSink::from_url(&url, None, mail(), Some(&pem), 10.0).unwrap();
        let outbox = Outbox::open(&work.path().join(format!("outbox-{mode}")), RetryPolicy::default()).unwrap();
        let a = alert(5000.0);
        outbox.enqueue(&a, Some(&image()), 5000.0).unwrap();
        let r = outbox.flush(&mut sink, 5000.0).unwrap();
        assert_eq!(r.delivered, vec![a.id.clone()], "{mode}: {r:?}");
        assert_eq!(std::fs::read(&received(&mail_dir)[0].1).unwrap(), image(), "{mode}");
        // Without the CA the server's certificate is refused, and the alert is kept.
        let mut untrusted = SmtpSink::from_url(&url, None, mail(), None, 10.0).unwrap();
        if scheme == "smtps" {
            outbox.enqueue(&alert(9000.0), None, 9000.0).unwrap();
            let r = outbox.flush(&mut untrusted, 9000.0).unwrap();
            assert_eq!(r.failed.len(), 1, "{mode}: an untrusted certificate must not be accepted: {r:?}");
        }
    }
}

/// A server that accepts connections and never says a word (a hung SMTP server).
fn silent_server() -> (std::net::TcpListener, u16) {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    (listener, port)
}

#[test]
fn regression_a_silent_server_neither_blocks_the_caller_nor_delays_other_alerts() {
    use omobot_alert::{Courier, CourierConfig, CourierEvent, SinkSpec, Store, default_sink_factory};
    use std::time::{Duration, Instant};

    let mail_dir = tempfile::tempdir().unwrap();
    let work = tempfile::tempdir().unwrap();
    let port = free_port();
    let Some(_server) = start(port, mail_dir.path()) else { return };
    let (_silent, silent_port) = silent_server();
    let mut config = CourierConfig::new(&work.path().join("outbox"));
    config.fallback_dir = Some(work.path().join("fallback"));
    config.poll_s = 0.05;
    let courier = Courier::start(config, default_sink_factory()).unwrap();
    let route = |port: u16| SinkSpec {
        smtp_url: Some(format!("smtp://127.0.0.1:{port}")),
        timeout_s: 1.0,
        ..SinkSpec::eml(vec!["a@example.org".into()], &work.path().join("eml"))
    };
    let t = Instant::now();
    let mut hung = Alert::new(AlertKind::RoomUnreachable { landmark: "C".into() }, 1000.0);
    hung.id = "hung".into();
    let mut fall = alert(1001.0);
    fall.image_name = None;
    let jpeg = image();
    assert!(matches!(courier.raise(&hung, None, &route(silent_port)).unwrap().store, Store::Outbox(_)));
    courier.raise(&fall, Some(&jpeg), &route(port)).unwrap();
    assert!(t.elapsed() < Duration::from_millis(500), "raising waited {:?}", t.elapsed());
    // The fall reaches the working server while the hung one is still being waited for.
    let deadline = Instant::now() + Duration::from_secs(5);
    while received(mail_dir.path()).is_empty() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let got = received(mail_dir.path());
    assert_eq!(got.len(), 1, "the fall was not delivered beside the hung server");
    // The MIME type follows the bytes: a JPEG is image/jpeg, named .jpg.
    assert_eq!(got[0].0["content_types"][0], "image/jpeg", "{:?}", got[0].0);
    assert_eq!(got[0].0["attachments"][0], "frame.jpg");
    assert_eq!(std::fs::read(&got[0].1).unwrap(), jpeg);
    // The hung server times out with a plain message and the alert stays in the outbox.
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut failed = None;
    while failed.is_none() && Instant::now() < deadline {
        failed = courier.events().into_iter().find_map(|e| match e {
            CourierEvent::Failed { id, why, .. } if id == "hung" => Some(why),
            _ => None,
        });
        std::thread::sleep(Duration::from_millis(20));
    }
    let why = failed.expect("the hung delivery never ended");
    assert!(why.contains("timed out after 1 s") && !why.contains("os error 11"), "{why}");
    let report = courier.shutdown(Duration::from_secs(3));
    assert_eq!(report.kept.iter().map(|(_, id)| id.as_str()).collect::<Vec<_>>(), vec!["hung"], "{report:?}");
    assert!(report.unsaved.is_empty());
}

#[test]
fn regression_flush_needs_no_recipients_again_each_entry_keeps_its_own() {
    use omobot_alert::{SinkSpec, default_sink_factory, flush_routed};

    let mail_dir = tempfile::tempdir().unwrap();
    let work = tempfile::tempdir().unwrap();
    let port = free_port();
    let outbox = Outbox::open(work.path(), RetryPolicy::default()).unwrap();
    let route = |to: &str| SinkSpec {
        smtp_url: Some(format!("smtp://127.0.0.1:{port}")),
        timeout_s: 2.0,
        ..SinkSpec::eml(vec![to.into()], &work.path().join("eml"))
    };
    // Queued while the server is down, for two different responders.
    let first = alert(1000.0);
    let mut second = Alert::new(AlertKind::PersonNotFound, 1001.0);
    second.id = "second".into();
    outbox.enqueue_routed(&first, None, Some(&route("first@example.org")), 1000.0).unwrap();
    outbox.enqueue_routed(&second, None, Some(&route("second@example.org")), 1001.0).unwrap();
    let r = flush_routed(&outbox, None, &default_sink_factory(), true, 4).unwrap();
    assert_eq!(r.failed.len(), 2);
    let Some(_server) = start(port, mail_dir.path()) else { return };
    // The flush names no recipients: each alert goes to the responders it was raised for.
    let r = flush_routed(&outbox, None, &default_sink_factory(), true, 4).unwrap();
    assert_eq!(r.delivered.len(), 2, "{r:?}");
    let mut tos: Vec<String> = received(mail_dir.path()).iter().map(|(v, _)| v["rcpt_tos"][0].as_str().unwrap().to_string()).collect();
    tos.sort();
    assert_eq!(tos, vec!["first@example.org".to_string(), "second@example.org".to_string()]);
}
