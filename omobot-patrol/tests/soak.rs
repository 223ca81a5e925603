//! The fault-injected soak, short version for CI: seeded rounds in the real experiment room
//! (map_201) with a person who moves, gets up and falls, real fall photos and the real pose model,
//! LiDAR dropouts and garbage, encoder line noise, a silent motor board, a blank camera, battery
//! sag, and a mail server that is sometimes down or silent. Every round ends docked or alerted,
//! nothing collides, and every alert raised is delivered or kept. The full 1000 rounds are
//! `omobot soak --rounds 1000`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use omobot_eval::{ClassMap, Dataset};
use omobot_patrol::{
    DetectorOptions, ImageBank, Landmarks, OccupancyGrid, PersonSpec, PersonState, RunnerConfig, RunnerOptions, SoakConfig, World, run_soak,
};

#[path = "../../tests/common/mod.rs"]
mod common;

#[test]
fn seeded_rounds_with_faults_end_docked_or_alerted_and_lose_no_alert() {
    let Some(data) = common::data_dir() else {
        common::require(false, "the shared data folder (omobot_js, falls/kaggle)");
        return;
    };
    let room = data.join("omobot_js");
    let map = OccupancyGrid::load(&room.join("maps/map_201.yaml")).unwrap();
    let landmarks = Landmarks::from_json(&std::fs::read_to_string(room.join("landmarks.json")).unwrap()).unwrap();
    let people = vec![PersonSpec { name: "resident".into(), x: 4.4, y: -0.6, state: PersonState::Fallen }];
    let world = World::new(map, landmarks, people);
    let dataset = Dataset::open(&data.join("falls/kaggle"), None, ClassMap::default()).unwrap();
    let images = ImageBank::from_labelled(dataset.samples.into_iter().map(|s| (s.path, s.fallen)));
    let out = tempfile::tempdir().unwrap();
    let mut options = RunnerOptions::new(world, images, out.path());
    options.fallback_outbox = Some(out.path().join("fallback"));
    options.detector =
        Some(DetectorOptions { model: Some(common::root().join("models/yolo11n-pose-dynamic.onnx")), ..DetectorOptions::default() });
    let config = RunnerConfig {
        robot_yaml: Some(room.join("config/omobot.yaml")),
        camera_yaml: Some(room.join("config/camera_0.yaml")),
        ..RunnerConfig::default()
    };
    let rounds = std::env::var("OMOBOT_SOAK_ROUNDS").ok().and_then(|v| v.parse().ok()).unwrap_or(12);
    let mut soak = SoakConfig::new(rounds, 7, options);
    // Denser faults than the full soak's, so a short run meets every kind.
    soak.faults.motor_silent_per_min = 1.0;
    soak.faults.camera_blank_per_min = 1.0;
    soak.faults.battery_sag_per_min = 1.0;
    soak.faults.person_moves_per_min = 2.0;
    soak.smtp_down_p = 0.2;
    soak.smtp_silent_p = 0.1;
    let report = run_soak(&config, soak, |n, s| {
        eprintln!("round {n}: {} ({} alert(s))", s.report.outcome.name(), s.alerts.len());
        if std::env::var_os("OMOBOT_SOAK_EVENTS").is_some() {
            for (t, e) in &s.report.events {
                eprintln!("  {t:>7.1} s  {e}");
            }
        }
    })
    .unwrap();
    eprintln!("{}", serde_json::to_string_pretty(&report).unwrap());
    assert!(report.passed(), "{report:?}");
    assert!(report.alerts_raised > 0);
    assert_eq!(report.alerts_raised, report.delivered + report.kept);
    assert!(report.faults.total() > 0 && report.faults.lidar_dropouts > 0, "{:?}", report.faults);
    assert!(report.smtp_down + report.smtp_silent > 0, "the mail faults never came up: {report:?}");
}
