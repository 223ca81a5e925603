//! The bad-input suite of issue #13: the hostile cases 1–10, each run against the real `omobot`
//! binary, with fixtures written by `scripts/make_bad_inputs.py` (no copied photos: the corrupt
//! JPEG is derived from the committed `assets/images/bus.jpg` at run time). Each test asserts the
//! exit status and that stderr names the problem; the alert cases also check that nothing is lost —
//! the alert ends delivered to a real SMTP server (aiosmtpd) or kept in the outbox.
//!
//! Case 3 (the fall alert's position, heading and verdicts) needs the real room and real fall
//! photos; it is `real_room_with_a_fallen_person_raises_a_fall_alert` in `patrol_cli.rs`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

#[path = "../../omobot-alert/tests/support/mod.rs"]
mod support;

#[path = "../../tests/common/mod.rs"]
mod common;

fn omobot() -> Command {
    Command::new(env!("CARGO_BIN_EXE_omobot"))
}

/// The fixtures: `scripts/make_bad_inputs.py` run once per test process into a fresh folder.
fn fixtures() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bad_inputs_fixtures");
        if dir.exists() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
        let out = Command::new("python3")
            .arg(common::root().join("scripts/make_bad_inputs.py"))
            .arg(&dir)
            .output()
            .expect("python3 runs scripts/make_bad_inputs.py");
        assert!(out.status.success(), "make_bad_inputs.py: {}", String::from_utf8_lossy(&out.stderr));
        let manifest: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
        for f in manifest["files"].as_array().unwrap() {
            assert!(dir.join(f.as_str().unwrap()).symlink_metadata().is_ok(), "fixture {f} missing");
        }
        dir
    })
}

fn fixture(name: &str) -> PathBuf {
    fixtures().join(name)
}

/// The simulator's photos for rounds that must end in a confirmed fall: bus.jpg as the upright
/// photo and bus.jpg turned a quarter clockwise as the fallen one (three people lying, each
/// scored ≈ 0.88). The stick figures of `datasets/examples` sit at the pose model's score
/// threshold and flip with the letterbox's padding, so a fall test cannot rest on them.
fn fall_photos() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bad_inputs_photos");
        std::fs::create_dir_all(&dir).unwrap();
        let bus = common::root().join("assets/images/bus.jpg");
        std::fs::copy(&bus, dir.join("bus.jpg")).unwrap();
        image::open(&bus).unwrap().rotate90().save(dir.join("fall-bus.png")).unwrap();
        dir
    })
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Runs `cmd`, killing it (and failing) if it is still running after `limit`: a guard against a
/// run that never ends, not a timing.
fn run_within(cmd: &mut Command, limit: Duration) -> Output {
    let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!("{cmd:?} still running after {limit:?}; stderr: {}", stderr(&out));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// Asserts a refusal: a non-zero exit and every one of `says` in stderr.
fn assert_refused(out: &Output, says: &[&str]) {
    let err = stderr(out);
    assert!(!out.status.success(), "accepted; stdout: {}\nstderr: {err}", stdout(out));
    for s in says {
        assert!(err.contains(s), "stderr does not say {s:?}: {err}");
    }
}

/// The alert entries (not `cooldown.json`) in an outbox folder.
fn entries(outbox: &Path) -> Vec<PathBuf> {
    let Ok(dir) = std::fs::read_dir(outbox) else { return Vec::new() };
    let mut v: Vec<PathBuf> = dir
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json") && p.file_name().is_some_and(|n| n != "cooldown.json"))
        .collect();
    v.sort();
    v
}

/// The messages aiosmtpd saved (`N.json`), in order.
fn mails(dir: &Path) -> Vec<serde_json::Value> {
    (1..)
        .map(|n| dir.join(format!("{n}.json")))
        .take_while(|p| p.is_file())
        .map(|p| serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap())
        .collect()
}

/// `alert send` of `kind` to `to` through `url`, into `outbox`.
fn send(kind: &str, to: &str, url: &str, outbox: &Path) -> Output {
    omobot()
        .args(["alert", "send", "--kind", kind, "--to", to, "--smtp-url", url, "--timeout-s", "5"])
        .arg("--outbox")
        .arg(outbox)
        .output()
        .unwrap()
}

/// Case 1: a fall kept in the outbox (server down), the entry then spoilt by `spoil`, then a new
/// fall with the server up: the new fall is queued and delivered, not "merged into" nothing.
fn new_fall_after_a_spoilt_entry(spoil: impl FnOnce(&Path)) {
    let dir = tempfile::tempdir().unwrap();
    let (mail, outbox) = (dir.path().join("mail"), dir.path().join("outbox"));
    let port = support::free_port();
    let url = format!("smtp://127.0.0.1:{port}");
    let first = send("fall", "a@example.org", &url, &outbox);
    assert_eq!(first.status.code(), Some(1), "server down must fail: {}", stderr(&first));
    let kept = entries(&outbox);
    assert_eq!(kept.len(), 1, "{}", stderr(&first));
    spoil(&kept[0]);
    let Some(_server) = support::start_smtp(port, &mail, &[]) else { return };
    let second = send("fall", "a@example.org", &url, &outbox);
    let err = stderr(&second);
    assert!(second.status.success(), "{err}");
    assert!(!err.contains("merged"), "the new fall was merged into a spoilt entry: {err}");
    assert!(err.contains("queued as") && err.contains("delivered"), "{err}");
    let got = mails(&mail);
    assert_eq!(got.len(), 1, "{err}");
    assert_eq!(got[0]["rcpt_tos"], serde_json::json!(["a@example.org"]));
    assert!(got[0]["subject"].as_str().unwrap().contains("A fall was detected"), "{}", got[0]);
}

#[test]
fn regression_outbox_entry_overwritten_with_garbage_does_not_swallow_the_next_fall() {
    let garbage = std::fs::read(fixture("garbage-entry.json")).unwrap();
    new_fall_after_a_spoilt_entry(|entry| std::fs::write(entry, &garbage).unwrap());
}

#[test]
fn regression_outbox_entry_deleted_does_not_swallow_the_next_fall() {
    new_fall_after_a_spoilt_entry(|entry| std::fs::remove_file(entry).unwrap());
}

/// Case 2: OUT/outbox is a plain file. The patrol goes on, the fall is queued in the fallback
/// folder and delivered (an .eml in OUT/alerts), and stderr says FALLBACK.
#[test]
fn regression_unwritable_outbox_falls_back_and_the_patrol_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    std::fs::copy(fixture("outbox-file"), out_dir.join("outbox")).unwrap();
    let fallback = dir.path().join("fallback");
    let out = omobot()
        .arg("patrol")
        .arg("--people")
        .arg(fixture("people-fallen.json"))
        .arg("--images")
        .arg(fall_photos())
        .args(["--alert-to", "responder@example.org", "--rounds", "1"])
        .arg("--fallback-outbox")
        .arg(&fallback)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    let (text, err) = (stdout(&out), stderr(&out));
    assert!(out.status.success(), "the patrol must go on: {err}");
    assert!(text.contains("round 1: person_fallen"), "{text}");
    assert!(err.contains("FALLBACK") && err.contains(&fallback.display().to_string()), "{err}");
    assert!(out_dir.join("outbox").is_file(), "the file in the outbox's place is left alone");
    let alerts: Vec<PathBuf> = std::fs::read_dir(out_dir.join("alerts")).unwrap().flatten().map(|e| e.path()).collect();
    assert_eq!(alerts.len(), 1, "{alerts:?}; {text}{err}");
    let eml = std::fs::read_to_string(&alerts[0]).unwrap();
    assert!(eml.contains("responder@example.org") && eml.contains("A fall was detected"), "{eml}");
    assert!(!text.contains("Queued(") && !err.contains("Queued("), "{text}{err}");
}

/// Case 4: each waiting entry keeps its own recipients, so `flush` needs no `--to`; an invalid
/// `--to` is refused before anything is queued.
#[test]
fn regression_flush_without_to_delivers_each_entry_to_its_own_recipients() {
    let dir = tempfile::tempdir().unwrap();
    let (mail, outbox) = (dir.path().join("mail"), dir.path().join("outbox"));
    let port = support::free_port();
    let url = format!("smtp://127.0.0.1:{port}");
    for (kind, to) in [("fall", "a@example.org"), ("person-not-found", "b@example.org")] {
        let out = send(kind, to, &url, &outbox);
        assert_eq!(out.status.code(), Some(1), "server down must fail: {}", stderr(&out));
    }
    assert_eq!(entries(&outbox).len(), 2);
    let Some(_server) = support::start_smtp(port, &mail, &[]) else { return };
    let flush = omobot().args(["alert", "flush", "--force"]).arg("--outbox").arg(&outbox).output().unwrap();
    assert!(flush.status.success(), "{}", stderr(&flush));
    let mut got: Vec<(String, serde_json::Value)> =
        mails(&mail).into_iter().map(|m| (m["subject"].as_str().unwrap().to_string(), m["rcpt_tos"].clone())).collect();
    got.sort_by(|a, b| a.0.cmp(&b.0));
    assert_eq!(got.len(), 2, "{got:?}");
    assert!(got[0].0.contains("A fall was detected") && got[0].1 == serde_json::json!(["a@example.org"]), "{got:?}");
    assert!(got[1].0.contains("not found") && got[1].1 == serde_json::json!(["b@example.org"]), "{got:?}");
    assert!(entries(&outbox).is_empty(), "delivered entries stay in the outbox: {:?}", entries(&outbox));

    let fresh = dir.path().join("fresh");
    let bad = omobot().args(["alert", "send", "--to", "not an address", "--smtp-url", &url]).arg("--outbox").arg(&fresh).output().unwrap();
    assert_refused(&bad, &["not an address"]);
    assert!(entries(&fresh).is_empty(), "an invalid --to queued an alert");
    assert_eq!(mails(&mail).len(), 2, "an invalid --to sent something");
}

/// Case 5: a server that accepts the connection and never answers: the send gives up after
/// `--timeout-s`, says "timed out", and keeps the alert.
#[test]
fn regression_silent_smtp_server_times_out_and_keeps_the_alert() {
    let dir = tempfile::tempdir().unwrap();
    let outbox = dir.path().join("outbox");
    // Bound and listening (the kernel completes the handshake) but never accepted or answered.
    let silent = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("smtp://127.0.0.1:{}", silent.local_addr().unwrap().port());
    let start = Instant::now();
    let out = run_within(
        omobot().args(["alert", "send", "--to", "a@example.org", "--smtp-url", &url, "--timeout-s", "1"]).arg("--outbox").arg(&outbox),
        Duration::from_secs(30),
    );
    let took = start.elapsed();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("timed out") && err.contains("kept in"), "{err}");
    assert!(!err.contains("os error 11"), "{err}");
    assert!(took < Duration::from_secs(5), "a 1 s timeout took {took:?}");
    assert_eq!(entries(&outbox).len(), 1, "the alert is kept");
    drop(silent);
}

/// Case 6: SMTP URLs with an unknown key or credentials are refused and the secret never echoed;
/// a JPEG attachment arrives labelled image/jpeg.
#[test]
fn regression_bad_smtp_urls_are_refused_and_a_jpeg_arrives_as_image_jpeg() {
    let dir = tempfile::tempdir().unwrap();
    let outbox = dir.path().join("outbox");
    let cases = [
        ("smtp://127.0.0.1:2525?tsl=required", "tsl"),
        ("smtp://127.0.0.1:2525?password=hunter2", "credentials"),
        ("smtp://me:hunter2@127.0.0.1:2525", "credentials"),
    ];
    for (url, says) in cases {
        let out =
            omobot().args(["alert", "send", "--to", "a@example.org", "--smtp-url", url]).arg("--outbox").arg(&outbox).output().unwrap();
        assert_refused(&out, &[says]);
        let all = format!("{}{}", stdout(&out), stderr(&out));
        assert!(!all.contains("hunter2"), "{url}: the secret is echoed: {all}");
        assert!(entries(&outbox).is_empty(), "{url} queued an alert");
    }

    let mail = dir.path().join("mail");
    let port = support::free_port();
    let Some(_server) = support::start_smtp(port, &mail, &[]) else { return };
    let out = omobot()
        .args(["alert", "send", "--to", "a@example.org", "--smtp-url", &format!("smtp://127.0.0.1:{port}")])
        .arg("--image")
        .arg(common::root().join("assets/images/bus.jpg"))
        .arg("--outbox")
        .arg(&outbox)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let got = mails(&mail);
    assert_eq!(got.len(), 1);
    assert_eq!(got[0]["content_types"], serde_json::json!(["image/jpeg"]), "{}", got[0]);
    let sent = std::fs::read(mail.join("1.att0")).unwrap();
    assert_eq!(sent, std::fs::read(common::root().join("assets/images/bus.jpg")).unwrap());
}

/// Case 7: `detect --pov human --samples 10000` is refused with the view bound, at once.
#[test]
fn regression_detect_with_ten_thousand_views_is_refused_with_the_bound() {
    for search in ["ranked", "exhaustive"] {
        let out = run_within(
            omobot()
                .args(["detect", "--pov", "human", "--samples", "10000", "--search", search])
                .arg(common::root().join("assets/images/bus.jpg")),
            Duration::from_secs(30),
        );
        assert_refused(&out, &["10000 views", "64"]);
    }
}

/// Case 7: a map whose `image:` is /dev/zero is refused as a non-regular file, never read.
#[test]
fn regression_map_image_dev_zero_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_within(
        omobot()
            .arg("patrol")
            .arg("--map")
            .arg(fixture("zero-map.yaml"))
            .arg("--landmarks")
            .arg(fixture("landmarks.json"))
            .arg("--out")
            .arg(dir.path()),
        Duration::from_secs(30),
    );
    assert_refused(&out, &["/dev/zero", "not a regular file"]);
}

/// Case 7: every oversized input (map YAML, map image, people JSON, motor CSV, dataset CSV) and a
/// FIFO are refused, the error naming the file and stating the bound.
#[test]
fn regression_oversized_and_non_regular_inputs_are_refused_with_their_bound() {
    let dir = tempfile::tempdir().unwrap();
    let patrol = |args: &[(&str, PathBuf)]| {
        let mut cmd = omobot();
        cmd.arg("patrol");
        for (flag, path) in args {
            cmd.arg(flag).arg(path);
        }
        cmd.arg("--out").arg(dir.path());
        cmd
    };
    let landmarks = ("--landmarks", fixture("landmarks.json"));
    let cases: Vec<(Command, Vec<String>)> = vec![
        (
            patrol(&[("--map", fixture("huge-map.yaml")), landmarks.clone()]),
            vec!["huge-map.yaml".into(), "the bound is 4194304 bytes (4 MiB)".into()],
        ),
        (
            patrol(&[("--map", fixture("big-pgm-map.yaml")), landmarks.clone()]),
            vec!["huge-map.pgm".into(), "the bound is 67108864 bytes (64 MiB)".into()],
        ),
        (
            patrol(&[("--people", fixture("huge-people.json"))]),
            vec!["huge-people.json".into(), "the bound is 4194304 bytes (4 MiB)".into()],
        ),
        (patrol(&[("--people", fixture("fifo.json"))]), vec!["fifo.json".into(), "not a regular file (it is a FIFO)".into()]),
        (
            {
                let mut c = omobot();
                c.arg("fit-motors").arg(fixture("huge-log.csv"));
                c
            },
            vec!["huge-log.csv".into(), "the bound is 16777216 bytes (16 MiB)".into()],
        ),
        (
            {
                let mut c = omobot();
                c.arg("eval-falls").arg(fixture("huge-dataset")).arg("--out").arg(dir.path().join("eval"));
                c
            },
            vec!["manifest.csv".into(), "the bound is 67108864 bytes (64 MiB)".into()],
        ),
        (
            {
                let mut c = omobot();
                c.args(["detect", "--pov", "human", "--scan"]).arg(fixture("fifo.json")).arg(common::root().join("assets/images/bus.jpg"));
                c
            },
            vec!["fifo.json".into(), "not a regular file (it is a FIFO)".into()],
        ),
    ];
    for (mut cmd, says) in cases {
        let out = run_within(&mut cmd, Duration::from_secs(30));
        assert_refused(&out, &says.iter().map(String::as_str).collect::<Vec<_>>());
    }
}

/// Case 7: circle experiments that would never end are refused at once, with the bound.
#[test]
fn regression_endless_trajectories_are_refused_quickly() {
    let cases: [(&[&str], &str); 3] =
        [(&["--circle-radius-m", "1e9"], "100 m"), (&["--laps", "1e9"], "1000"), (&["--dt-s", "1e-9"], "at most 1000000")];
    for (args, bound) in cases {
        let out = run_within(omobot().arg("trajectory").args(args), Duration::from_secs(30));
        assert_refused(&out, &[bound]);
    }
}

/// Case 7: `--jobs` is bounded.
#[test]
fn regression_jobs_is_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_within(
        omobot()
            .arg("eval-falls")
            .arg(common::root().join("datasets/examples/folders"))
            .args(["--jobs", "100000", "--out"])
            .arg(dir.path()),
        Duration::from_secs(30),
    );
    assert_refused(&out, &["100000 worker threads", "1..=64"]);
}

/// Case 8: a JPEG with corrupt entropy-coded data is an error naming the file (not a grey frame
/// scored as 0 persons); the good image of the batch is still processed; the exit code says so.
#[test]
fn regression_corrupt_jpeg_is_an_error_and_the_batch_goes_on() {
    let corrupt = fixture("corrupt.jpg");
    let good = common::root().join("assets/images/bus.jpg");
    let out = omobot().arg("detect").arg(&corrupt).arg(&good).arg("--json").output().unwrap();
    assert_refused(&out, &[&corrupt.display().to_string(), "corrupt JPEG data", "1 of 2 images failed"]);
    let lines: Vec<serde_json::Value> = stdout(&out).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 1, "the good image is still processed: {}", stdout(&out));
    assert_eq!(lines[0]["persons"].as_array().unwrap().len(), 4);
}

/// Case 9: a YOLO class id outside the named classes and two conflicting CSV rows for one image
/// are reported (stderr, results.json, report.md) and left out, not silently counted.
#[test]
fn regression_eval_falls_reports_unknown_class_ids_and_conflicting_rows() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("eval");
    let out = omobot()
        .arg("eval-falls")
        .arg(fixture("yolo-dataset"))
        .args(["--pov", "robot", "--classifier", "rules", "--jobs", "1", "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("walk001.txt") && err.contains("box of class 7 is outside the named classes"), "{err}");
    assert!(err.contains("image_labels.csv:5") && err.contains("conflicts with line 4"), "{err}");
    let results: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out_dir.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["problems"].as_array().unwrap().len(), 2, "{}", results["problems"]);
    assert_eq!(results["dataset"]["images_total"], 2, "the conflicting image is left out");
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(report.contains("class 7") && report.contains("conflicts with line 4"), "{report}");
}

/// Case 9: a model that is no pose model fails the run (not a table of zeros and exit 0).
#[test]
fn regression_eval_falls_with_a_non_pose_model_fails() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_within(
        omobot()
            .arg("eval-falls")
            .arg(common::root().join("datasets/examples/folders"))
            .arg("--models")
            .arg(fixture("identity.onnx"))
            .args(["--pov", "robot", "--classifier", "rules", "--jobs", "1", "--out"])
            .arg(dir.path()),
        Duration::from_secs(60),
    );
    assert_refused(&out, &["identity", "not a 17-keypoint YOLO pose model"]);
    assert!(!stdout(&out).contains("images evaluated"), "{}", stdout(&out));
}

/// Case 10: a round that starts at an empty battery charges on the dock; charging is no driving.
#[test]
fn regression_start_soc_zero_reports_no_distance_while_charging() {
    let dir = tempfile::tempdir().unwrap();
    let out = omobot().args(["patrol", "--start-soc", "0", "--rounds", "1", "--out"]).arg(dir.path()).output().unwrap();
    let text = stdout(&out);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(text.contains("round 1: aborted_for_battery"), "{text}");
    for n in 1.. {
        let Ok(log) = std::fs::read_to_string(dir.path().join(format!("round-{n}.json"))) else { break };
        let log: serde_json::Value = serde_json::from_str(&log).unwrap();
        let (distance_m, charged_s) = (log["distance_m"].as_f64().unwrap(), log["charged_s"].as_f64().unwrap());
        if log["outcome"]["outcome"] == "aborted_for_battery" {
            assert!(distance_m < 3.0, "round {n}: {distance_m} m driven on the way to a dock 0.3 m away, charging {charged_s} s");
        }
        // A full round of the built-in home is some 12 m; tens of metres mean the charging counted.
        assert!(distance_m < 25.0, "round {n}: {distance_m} m");
    }
    assert!(!text.contains("Queued(") && !stderr(&out).contains("Queued("), "{text}");
}

/// Case 10: people outside the map, inside a wall, or in a file with a syntax error are refused
/// with an error naming the people file (not "landmarks").
#[test]
fn regression_misplaced_people_and_bad_people_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cases =
        [("people-outside.json", "outside the map"), ("people-in-wall.json", "inside a wall"), ("people-syntax.json", "line 1 column")];
    for (file, says) in cases {
        let out = omobot().arg("patrol").arg("--people").arg(fixture(file)).arg("--out").arg(dir.path()).output().unwrap();
        assert_refused(&out, &[&format!("people {}", fixture(file).display()), says]);
        assert!(!stderr(&out).contains("landmarks"), "{}", stderr(&out));
    }
}

/// Case 10: patrol output names the alert's state in words, never a Rust debug `Queued("…")`.
#[test]
fn regression_patrol_never_prints_debug_queued() {
    let dir = tempfile::tempdir().unwrap();
    let out = omobot()
        .arg("patrol")
        .arg("--people")
        .arg(fixture("people-fallen.json"))
        .arg("--images")
        .arg(fall_photos())
        .args(["--alert-to", "responder@example.org", "--rounds", "1", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let (text, err) = (stdout(&out), stderr(&out));
    assert!(out.status.success(), "{err}");
    assert!(text.contains("fall alert") && text.contains("queued as"), "{text}");
    assert!(!text.contains("Queued(") && !err.contains("Queued("), "{text}{err}");
}

/// Case 10: `fit-motors --plot` with two logs writes one plot per log, neither over the other.
#[test]
fn regression_fit_motors_plot_with_two_logs_writes_two_plots() {
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("fit.png");
    let out =
        omobot().arg("fit-motors").arg(fixture("logs/pwm_a.csv")).arg(fixture("logs/pwm_b.csv")).arg("--plot").arg(&plot).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let (a, b) = (dir.path().join("fit-pwm_a.png"), dir.path().join("fit-pwm_b.png"));
    for p in [&a, &b] {
        assert_eq!(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))[..4], b"\x89PNG");
    }
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "the two plots are the same picture");
}
