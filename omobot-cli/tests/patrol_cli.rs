//! `omobot patrol` end to end: the built-in world with no arguments (round log, map PNG), a run
//! configuration file, clear errors for bad input files, and the real experiment room with a
//! fallen person and real fall photos (an alert with the deciding frame lands in OUT/alerts).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::process::Command;

#[path = "../../tests/common/mod.rs"]
mod common;

fn omobot() -> Command {
    Command::new(env!("CARGO_BIN_EXE_omobot"))
}

#[test]
fn builtin_world_one_round() {
    let dir = tempfile::tempdir().unwrap();
    let out = omobot().arg("patrol").arg("--out").arg(dir.path()).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("round 1: person_ok"), "{stdout}");
    assert!(stdout.contains("0 collision(s)"), "{stdout}");
    let log: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("round-1.json")).unwrap()).unwrap();
    assert_eq!(log["outcome"]["outcome"], "person_ok");
    assert!(!log["trajectory"].as_array().unwrap().is_empty());
    assert_eq!(&std::fs::read(dir.path().join("patrol.png")).unwrap()[..4], b"\x89PNG");
    // No alert for an OK round.
    assert!(std::fs::read_dir(dir.path().join("alerts")).map(|d| d.count()).unwrap_or(0) == 0);
}

#[test]
fn config_file_and_bad_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("run.toml");
    std::fs::write(&cfg, "backend = \"sim\"\n[alerts]\nto = [\"a@example.org\"]\n").unwrap();
    let out = omobot()
        .arg("patrol")
        .arg("--config")
        .arg(&cfg)
        .args(["--order", "kitchen"])
        .arg("--out")
        .arg(dir.path().join("o"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // The example configuration parses.
    let example = common::root().join("config/omobot.example.toml");
    let out = omobot()
        .arg("patrol")
        .arg("--config")
        .arg(&example)
        .args(["--order", "kitchen"])
        .arg("--out")
        .arg(dir.path().join("e"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    std::fs::write(&cfg, "backend = \"warp\"\n").unwrap();
    let out = omobot().arg("patrol").arg("--config").arg(&cfg).arg("--out").arg(dir.path().join("o")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("warp"));
    let bad = dir.path().join("landmarks.json");
    std::fs::write(&bad, "{\"landmarks\": {\"A\": {\"x\": 1e999, \"y\": 0}}}").unwrap();
    let out = omobot().arg("patrol").arg("--landmarks").arg(&bad).arg("--out").arg(dir.path().join("o")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("landmarks"), "{}", String::from_utf8_lossy(&out.stderr));
    let map = dir.path().join("m.yaml");
    std::fs::write(&map, "image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
    let out =
        omobot().arg("patrol").arg("--map").arg(&map).arg("--landmarks").arg(&bad).arg("--out").arg(dir.path().join("o")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.pgm"), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn real_room_with_a_fallen_person_raises_a_fall_alert() {
    let Some(data) = common::data_dir() else {
        common::require(false, "the shared data folder (omobot_js, falls/kaggle)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let people = dir.path().join("people.json");
    std::fs::write(&people, r#"[{"name": "resident", "x": 4.4, "y": -0.6, "state": "fallen"}]"#).unwrap();
    let cfg = dir.path().join("run.toml");
    std::fs::write(
        &cfg,
        format!(
            "robot_yaml = \"{}\"\ncamera_yaml = \"{}\"\n",
            data.join("omobot_js/config/omobot.yaml").display(),
            data.join("omobot_js/config/camera_0.yaml").display()
        ),
    )
    .unwrap();
    let out = omobot()
        .arg("patrol")
        .arg("--map")
        .arg(data.join("omobot_js/maps/map_201.yaml"))
        .arg("--landmarks")
        .arg(data.join("omobot_js/landmarks.json"))
        .arg("--people")
        .arg(&people)
        .arg("--images")
        .arg(data.join("falls/kaggle"))
        .arg("--config")
        .arg(&cfg)
        .args(["--alert-to", "responder@example.org", "--out"])
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    eprintln!("{stdout}");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("round 1: person_fallen"), "{stdout}");
    let alerts: Vec<_> = std::fs::read_dir(dir.path().join("out/alerts")).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(alerts.len(), 1, "{alerts:?}");
    let eml = std::fs::read_to_string(&alerts[0]).unwrap();
    assert!(eml.contains("responder@example.org") && eml.contains("image/png"), "{eml}");
    // Regression: the alert left when the fall was confirmed, from where it was seen — not from the
    // dock after the drive back, with heading 0 and no verdicts.
    let log: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/round-1.json")).unwrap()).unwrap();
    let fall = &log["fall_alert"];
    let (x, y) = (fall["position"]["x_m"].as_f64().unwrap(), fall["position"]["y_m"].as_f64().unwrap());
    eprintln!("fall alert: {fall}");
    let decisive = log["frames"].as_array().unwrap().iter().rev().find(|f| f["fallen"] == true).unwrap();
    assert_eq!((decisive["pose"][0].as_f64().unwrap(), decisive["pose"][1].as_f64().unwrap()), (x, y), "{fall}");
    assert_eq!(decisive["pose"][2].as_f64(), fall["position"]["theta_rad"].as_f64());
    assert!(log["fall_alert_raised"].as_str().unwrap().contains("queued"), "{log}");
    assert!(fall["persons"].as_array().unwrap().iter().any(|p| p["fallen"] == true), "{fall}");
    let raised_at =
        log["events"].as_array().unwrap().iter().find(|e| e[1].as_str().unwrap().starts_with("fall alert")).unwrap()[0].as_f64().unwrap();
    assert!(log["ended_s"].as_f64().unwrap() - raised_at > 2.0, "raised at {raised_at} s, after the drive back");
}
