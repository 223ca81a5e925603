//! The patrol docks on the marker: a simulated round in the built-in home with the ArUco final
//! approach plugged into the mission and the marker drawn into the simulator's camera from the
//! true pose; the navigator stops at the standoff, the real detector finds the marker in the
//! simulator's frames and the controller drives the robot onto the dock, within 2 cm and 3° of
//! the true docked pose by the simulator's ground truth. The dock is a physical box
//! ([`omobot_patrol::DockBody::omobot`]): the LiDAR sees it, the safety stop lets the robot
//! drive onto it, and the simulated body never hits it.
#![cfg(feature = "opencv")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

mod common_dock;

use omobot_core::wrap_to_pi;
use omobot_dock::{MarkerApproach, MarkerApproachConfig, MarkerScene, MarkerSceneConfig};
use omobot_patrol::{DockBody, ImageBank, MissionConfig, Patrol, RoundReport, SimBackend, SimConfig, World};

/// The `marker in N of M frames` of the round's docking event.
fn frames_seen(report: &RoundReport) -> Option<(usize, usize)> {
    let (_, e) = report.events.iter().find(|(_, e)| e.starts_with("final approach docked"))?;
    let rest = e.split("marker in ").nth(1)?;
    let mut words = rest.split_whitespace();
    let seen = words.next()?.parse().ok()?;
    let total = words.nth(1)?.trim_end_matches(',').parse().ok()?;
    Some((seen, total))
}

fn docking_round(seed: u64, soc: f64, landmark: &str) -> (RoundReport, Patrol<SimBackend>) {
    let world = World::builtin_home();
    let dock = world.landmarks.dock.unwrap().pose();
    let (map, landmarks) = (world.map.clone(), world.landmarks.clone());
    let images = ImageBank { upright: vec![common_dock::common::root().join("assets/images/bus.jpg")], fallen: vec![] };
    let sim = SimBackend::new(world, images, SimConfig::omobot(seed, dock, soc).unwrap()).unwrap();
    let scene = MarkerScene::new(MarkerSceneConfig { seed, ..MarkerSceneConfig::default() }, sim.camera(), dock).unwrap();
    // The dock is a box the LiDAR sees and the body can hit, as `omobot patrol` simulates it
    // with a final approach.
    let sim = sim.with_scene(Box::new(scene)).with_dock_body(Some(DockBody::omobot()));
    let mut patrol = Patrol::new(sim, map, landmarks, MissionConfig::default(), dock)
        .with_dock_approach(Box::new(MarkerApproach::new(MarkerApproachConfig::default())));
    let report = patrol.run_round(&[landmark.to_string()]).unwrap();
    (report, patrol)
}

fn assert_docked(report: &RoundReport, patrol: &Patrol<SimBackend>) {
    let dock = patrol.landmarks().dock.unwrap().pose();
    let end = patrol.backend().true_pose();
    let (error_m, error_rad) = ((end.x_m - dock.x_m).hypot(end.y_m - dock.y_m), wrap_to_pi(end.theta_rad - dock.theta_rad).abs());
    eprintln!("true error {:.1} mm {:.2}°; events: {:?}", error_m * 1e3, error_rad.to_degrees(), report.events);
    assert_eq!(report.stranded, None);
    assert!(patrol.backend().on_dock_now());
    assert!(error_m <= 0.02 && error_rad <= 3f64.to_radians(), "true error {error_m} m {error_rad} rad");
    // The navigator stopped at the standoff and the detector saw the marker in the frames.
    assert!(report.events.iter().any(|(_, e)| e.starts_with("at the standoff 0.60 m in front of the dock")));
    let (seen, total) = frames_seen(report).expect("a final-approach docking event");
    assert!(seen > 20 && seen * 10 >= total * 8, "marker in {seen} of {total} frames");
    // Onto the dock's box without touching it.
    assert_eq!(patrol.backend().dock_body(), Some(&DockBody::omobot()));
    assert_eq!(patrol.backend().collisions, 0, "{:?}", patrol.backend().collision_log);
}

#[test]
fn a_patrol_round_ends_docked_on_the_marker() {
    let (report, patrol) = docking_round(3, 0.9, "living");
    assert!(matches!(report.outcome, omobot_patrol::RoundOutcome::PersonNotFound), "{:?}", report.outcome);
    assert_docked(&report, &patrol);
}

#[test]
fn a_low_battery_docks_on_the_marker_and_charges() {
    let (report, patrol) = docking_round(4, 0.303, "kitchen");
    assert_eq!(report.outcome, omobot_patrol::RoundOutcome::AbortedForBattery, "{:?}", report.events);
    assert_docked(&report, &patrol);
    assert!(report.charged_s > 60.0, "{report:?}");
}

#[test]
fn seeded_rounds_all_end_docked() {
    for seed in 5..10 {
        let (report, patrol) = docking_round(seed, 0.9, "living");
        assert_docked(&report, &patrol);
    }
}
