//! Seeded simulator runs of the patrol with the real pose model: an upright person is an OK
//! round without alerts; a fallen person (real fall photos) gives one fall outcome with the frame
//! that decided it; a blocked doorway makes the rooms behind it unreachable, named; a low battery
//! docks, charges and resumes; and 100 seeded rounds in the real experiment room never collide.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::path::PathBuf;

use omobot_alert::AlertKind;
use omobot_drive::Pose2;
use omobot_eval::{ClassMap, Dataset};
use omobot_patrol::{
    ImageBank, Landmarks, MissionConfig, OccupancyGrid, Patrol, PersonSpec, PersonState, RoundOutcome, SimBackend, SimConfig, World,
    alerts_for,
};
use omobot_vision::{BackendChoice, ClassifierKind, FallDetector, HumanView, ViewPolicy};

#[path = "../../tests/common/mod.rs"]
mod common;

fn detector() -> FallDetector {
    let model = common::root().join("models/yolo11n-pose-dynamic.onnx");
    FallDetector::builder()
        .model(model)
        .backend(BackendChoice::Auto)
        .classifier(ClassifierKind::Rules)
        .view(ViewPolicy::Human(HumanView::default()))
        .build()
        .unwrap()
}

fn dock(world: &World) -> Pose2 {
    world.landmarks.dock.unwrap().pose()
}

fn patrol(world: World, images: ImageBank, seed: u64, soc: f64, frames: Option<PathBuf>, with_detector: bool) -> Patrol<SimBackend> {
    let start = dock(&world);
    let map = world.map.clone();
    let landmarks = world.landmarks.clone();
    let sim = SimBackend::new(world, images, SimConfig::omobot(seed, start, soc).unwrap()).unwrap();
    let config = MissionConfig { frames_dir: frames, ..MissionConfig::default() };
    let patrol = Patrol::new(sim, map, landmarks, config, start);
    if with_detector { patrol.with_perception(detector()) } else { patrol }
}

/// The built-in world's photos: bus.jpg (zidane.jpg's close-up has a box wider than tall, which
/// the paper's rule counts as a fall).
fn builtin_images() -> ImageBank {
    ImageBank { upright: vec![common::root().join("assets/images/bus.jpg")], fallen: Vec::new() }
}

#[test]
fn upright_person_is_an_ok_round_without_alerts() {
    let world = World::builtin_home();
    let order = world.landmarks.order();
    let mut p = patrol(world, builtin_images(), 1, 0.9, None, true);
    let report = p.run_round(&order).unwrap();
    assert!(matches!(report.outcome, RoundOutcome::PersonOk { .. }), "{:?}\n{:?}", report.outcome, report.events);
    assert!(alerts_for(&report, 0.0).is_empty());
    assert_eq!(p.backend().collisions, 0);
    assert!(!report.frames.is_empty());
    // Back on the dock.
    let end = p.backend().true_pose();
    let d = dock(p.backend().world());
    assert!((end.x_m - d.x_m).hypot(end.y_m - d.y_m) < 0.3, "{end:?}");
    eprintln!("OK round: {:.0} s simulated, {:.1} m", report.ended_s - report.started_s, report.distance_m);
}

#[test]
fn fallen_person_gives_one_fall_outcome_with_the_deciding_frame() {
    let Some(data) = common::data_dir() else {
        common::require(false, "the shared data folder (fall photos)");
        return;
    };
    let dataset = Dataset::open(&data.join("falls/kaggle"), None, ClassMap::default()).unwrap();
    let images = ImageBank::from_labelled(dataset.samples.into_iter().map(|s| (s.path, s.fallen)));
    assert!(images.fallen.len() > 200 && images.upright.len() > 150);
    let mut world = World::builtin_home();
    world.people = vec![PersonSpec { name: "resident".into(), x: 3.2, y: 1.2, state: PersonState::Fallen }];
    let order = world.landmarks.order();
    let frames = tempfile::tempdir().unwrap();
    let mut p = patrol(world, images, 3, 0.9, Some(frames.path().to_path_buf()), true);
    let report = p.run_round(&order).unwrap();
    let RoundOutcome::PersonFallen { landmark, frame, source } = &report.outcome else {
        panic!("expected a fall, got {:?}\n{:?}", report.outcome, report.events);
    };
    assert_eq!(landmark, "living");
    let frame = frame.as_ref().expect("the deciding frame");
    assert!(frame.is_file());
    assert!(source.as_ref().unwrap().to_string_lossy().contains("fall"));
    let alerts = alerts_for(&report, 0.0);
    assert_eq!(alerts.len(), 1);
    assert_eq!(alerts[0].kind, AlertKind::Fall);
    assert_eq!(alerts[0].image_name.as_deref(), frame.file_name().and_then(|n| n.to_str()));
    // At least two frames judged fallen before it was raised.
    assert!(report.frames.iter().filter(|f| f.fallen == Some(true)).count() >= 2);
    assert_eq!(p.backend().collisions, 0);
}

#[test]
fn blocked_doorway_makes_the_rooms_behind_it_unreachable() {
    let mut world = World::builtin_home();
    // A box in the living room's door that the map does not show.
    world.block(4.3, 2.0, 4.8, 3.0);
    let order = world.landmarks.order();
    let mut p = patrol(world, builtin_images(), 2, 0.9, None, true);
    let report = p.run_round(&order).unwrap();
    assert_eq!(report.outcome, RoundOutcome::LandmarkUnreachable { landmark: "bedroom".into() }, "{:?}", report.events);
    assert!(report.unreachable.contains(&"kitchen".to_string()));
    let alerts = alerts_for(&report, 0.0);
    assert!(alerts.iter().any(|a| a.kind == AlertKind::RoomUnreachable { landmark: "bedroom".into() }));
    assert!(alerts.iter().any(|a| a.kind == AlertKind::RoomUnreachable { landmark: "kitchen".into() }));
    assert_eq!(p.backend().collisions, 0);
    // It came back to the dock rather than hanging at the door.
    let end = p.backend().true_pose();
    let d = dock(p.backend().world());
    assert!((end.x_m - d.x_m).hypot(end.y_m - d.y_m) < 0.3, "{end:?}");
}

#[test]
fn low_battery_docks_charges_and_resumes() {
    let world = World::builtin_home();
    let order = world.landmarks.order();
    let mut p = patrol(world, builtin_images(), 4, 0.303, None, true);
    let first = p.run_round(&order).unwrap();
    assert_eq!(first.outcome, RoundOutcome::AbortedForBattery, "{:?}", first.events);
    assert!(first.charged_s > 60.0, "charged {} s", first.charged_s);
    assert!(p.backend().battery().voltage_v() > 11.4);
    assert!(p.backend().on_dock_now());
    assert!(alerts_for(&first, 0.0).is_empty());
    let second = p.run_round(&order).unwrap();
    assert!(matches!(second.outcome, RoundOutcome::PersonOk { .. }), "{:?}", second.events);
}

#[test]
fn hundred_seeded_rounds_in_the_real_room_without_a_collision() {
    let Some(data) = common::data_dir() else {
        common::require(false, "the shared data folder (omobot_js maps)");
        return;
    };
    let room = data.join("omobot_js");
    let map = OccupancyGrid::load(&room.join("maps/map_201.yaml")).unwrap();
    let landmarks = Landmarks::from_json(&std::fs::read_to_string(room.join("landmarks.json")).unwrap()).unwrap();
    let order = landmarks.order();
    let results: Vec<(u64, usize, f64, String)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..2u64)
            .map(|half| {
                let (map, landmarks, order) = (map.clone(), landmarks.clone(), order.clone());
                s.spawn(move || {
                    (0..50u64)
                        .map(|k| {
                            let seed = 100 + 2 * k + half;
                            let world = World::new(map.clone(), landmarks.clone(), Vec::new());
                            let mut p = patrol(world, builtin_images(), seed, 0.9, None, false);
                            let r = p.run_round(&order).unwrap();
                            let outcome = serde_json::to_value(&r.outcome).unwrap()["outcome"].as_str().unwrap().to_string();
                            (seed, p.backend().collisions, r.ended_s - r.started_s, outcome)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(results.len(), 100);
    let collided: Vec<_> = results.iter().filter(|r| r.1 > 0).collect();
    assert!(collided.is_empty(), "collisions: {collided:?}");
    let mean_s = results.iter().map(|r| r.2).sum::<f64>() / 100.0;
    eprintln!(
        "100 rounds, mean {mean_s:.0} s simulated; outcomes: {:?}",
        results.iter().map(|r| r.3.as_str()).collect::<std::collections::BTreeSet<_>>()
    );
    // Every landmark, D included, is reachable with the robot's 0.30 m square footprint (the
    // 0.274 m disc made D unreachable): an empty room ends every round with the person not found.
    let other: Vec<_> = results.iter().filter(|r| r.3 != "person_not_found").collect();
    assert!(other.is_empty(), "rounds that did not search every landmark: {other:?}");
}

#[test]
fn hardware_backend_speaks_the_boards_protocols() {
    use std::io::{Read, Write};
    use std::os::unix::net::UnixStream;

    use omobot_drive::protocol::ld19::{Ld19Packet, Ld19Point};
    use omobot_drive::{BodyTwist, MecanumGeometry, WheelMotorModels};
    use omobot_patrol::{HardwareBackend, HardwareConfig, RobotBackend};

    let pair = || {
        let (a, b) = UnixStream::pair().unwrap();
        a.set_read_timeout(Some(std::time::Duration::from_millis(2))).unwrap();
        (a, b)
    };
    let (motor, mut motor_board) = pair();
    let (encoder, mut encoder_board) = pair();
    let (lidar, mut lidar_board) = pair();
    let config = HardwareConfig {
        motor_port: ("motor".into(), 115_200),
        encoder_port: ("encoder".into(), 57_600),
        lidar_port: ("lidar".into(), 230_400),
        camera_dir: None,
        volts_per_count: 0.0125,
        geometry: MecanumGeometry::default(),
        motors: WheelMotorModels::omobot_published(),
        beams: 450,
    };
    let mut hw = HardwareBackend::with_ports(config, Box::new(motor), Box::new(encoder), Box::new(lidar));
    // The encoder board reports 100 mm/s on every wheel (straight ahead) and 920 ADC counts; garbage first.
    encoder_board.write_all(b"\xff\xfegarbage\n100,100,100,100,920,1500\n").unwrap();
    // Two LD19 turns: packets sweeping 0..360° (clockwise), every point at 2 m.
    for turn in 0..2 {
        for k in 0..30u16 {
            let start = k * 1200;
            let packet = Ld19Packet {
                speed_deg_s: 3600,
                start_angle_cdeg: start,
                points: [Ld19Point { distance_mm: 2000, intensity: 200 }; 12],
                end_angle_cdeg: (start + 1100) % 36000,
                timestamp_ms: turn * 100 + k,
            };
            lidar_board.write_all(&packet.encode()).unwrap();
        }
    }
    let odom = hw.step(&BodyTwist { vx_m_s: 0.1, vy_m_s: 0.0, wz_rad_s: 0.0 }, 0.05).unwrap();
    assert!((odom.vx_m_s - 0.1).abs() < 1e-6 && odom.vy_m_s.abs() < 1e-6, "{odom:?}");
    assert!((hw.battery_voltage_v().unwrap() - 11.5).abs() < 1e-9);
    assert_eq!(hw.decode_errors, 1);
    let scan = hw.scan().unwrap().expect("a full turn");
    let valid: Vec<f64> = scan.ranges_m.iter().copied().filter(|r| r.is_finite()).collect();
    assert!(valid.len() > 300 && valid.iter().all(|r| (r - 2.0).abs() < 1e-9));
    // The motor board got one command line with four PWM values, forward on every wheel.
    motor_board.set_read_timeout(Some(std::time::Duration::from_millis(50))).unwrap();
    let mut buf = [0u8; 64];
    let n = motor_board.read(&mut buf).unwrap();
    let line = String::from_utf8_lossy(&buf[..n]).to_string();
    let pwm: Vec<i32> = line.trim().split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(pwm.len(), 4);
    assert!(pwm.iter().all(|u| *u > 50), "{line}");
}
