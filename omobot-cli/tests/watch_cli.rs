//! `omobot watch` end to end on image folders made from the real photos (bus.jpg upright, then
//! turned a quarter: people lying): one fall event among the JSON lines, the alert in the
//! outbox, the final statistics; a missing camera is a clear error after its retries.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_folder_of_upright_then_fallen_photos_prints_one_fall_and_queues_its_alert() {
    let dir = temp_dir("watch_cli_fall");
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let bus = image::open(root().join("assets/images/bus.jpg")).unwrap().resize(480, 480, image::imageops::FilterType::Triangle);
    let lying = bus.rotate90();
    for i in 0..3 {
        bus.save(frames.join(format!("f{i:02}.png"))).unwrap();
    }
    for i in 3..9 {
        lying.save(frames.join(format!("f{i:02}.png"))).unwrap();
    }
    let out = Command::new(env!("CARGO_BIN_EXE_omobot"))
        .arg("watch")
        .arg(&frames)
        .args(["--every-frame", "--folder-fps", "4", "--min-fallen-s", "1", "--alert-to", "responder@example.org", "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let falls: Vec<&serde_json::Value> = lines.iter().filter(|l| l["event"] == "fall").collect();
    assert_eq!(falls.len(), 1, "{lines:?}");
    assert!(falls[0]["alert"]["Ok"].as_str().unwrap().starts_with("queued as"), "{}", falls[0]);
    let stats = lines.iter().rev().find(|l| l["event"] == "stats").unwrap();
    assert_eq!((stats["frames"].as_u64(), stats["read"].as_u64(), stats["dropped"].as_u64()), (Some(9), Some(9), Some(0)));
    assert_eq!(lines.last().unwrap()["reason"], "end_of_stream");
    assert!(stderr.contains("9 frames") && stderr.contains("1 falls"), "{stderr}");
    let eml = std::fs::read_dir(dir.join("out/alerts")).map(|d| d.count()).unwrap_or(0);
    let queued = std::fs::read_dir(dir.join("out/outbox")).map(|d| d.count()).unwrap_or(0);
    assert!(eml + queued >= 1, "the alert was queued or already delivered as .eml");
}

#[test]
fn a_missing_camera_is_a_clear_error_after_its_retries() {
    let n = (90..200).find(|n| !Path::new(&format!("/dev/video{n}")).exists()).unwrap();
    let dir = temp_dir("watch_cli_camera");
    let out = Command::new(env!("CARGO_BIN_EXE_omobot"))
        .args(["watch", &format!("/dev/video{n}"), "--reconnect-attempts", "2", "--no-alerts", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(&format!("gave up on /dev/video{n} after 2 reopen attempts")), "{stderr}");
    let reconnects = String::from_utf8_lossy(&out.stdout).lines().filter(|l| l.contains("\"reconnecting\"")).count();
    assert_eq!(reconnects, 2);
}
