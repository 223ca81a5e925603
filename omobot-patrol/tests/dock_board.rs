//! The dock as the LiDAR sees it: with the dock's box in the simulator ([`DockBody::omobot`]) a
//! final approach drives onto it under the safety stop. The plain stop holds the robot in front
//! of the dock's contacts; the stop of the final approach ignores the dock's own returns and
//! docks; an obstacle between the standoff and the dock still stops the robot; and a whole round
//! that leaves the dock past its box and comes back docks without a collision.
//!
//! The approach here is open loop (drive straight ahead for the standoff distance): what is
//! under test is the mission's safety stop, not the approach; `omobot-dock`'s marker approach
//! runs the same way in its `patrol_dock` tests.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use omobot_drive::{BodyTwist, Pose2};
use omobot_patrol::{
    ApproachEnd, ApproachError, ApproachOutcome, DockApproach, DockBody, DockPlant, ImageBank, MissionConfig, Patrol, RoundReport,
    SimBackend, SimConfig, World,
};

/// How far in front of the dock the approach starts, metres.
const STANDOFF_M: f64 = 0.6;
/// The approach stops this much short of the nominal dock pose (open loop: the wheels' noise
/// must not push it into the contacts, 1 cm in front of the docked robot), metres.
const SHORT_M: f64 = 0.015;
/// Forward speed of the approach, m/s.
const SPEED_M_S: f64 = 0.08;

/// Drives straight ahead `STANDOFF_M − SHORT_M` (by time, at `SPEED_M_S`), waiting out the
/// control periods the safety stop holds it, for at most 20 s; counts the held periods in `held`.
struct Straight {
    held: Arc<AtomicUsize>,
}

impl DockApproach for Straight {
    fn start_distance_m(&self) -> f64 {
        STANDOFF_M
    }

    fn approach(&mut self, plant: &mut dyn DockPlant) -> Result<ApproachOutcome, ApproachError> {
        let dt = plant.control_period_s();
        let fwd = BodyTwist { vx_m_s: SPEED_M_S, vy_m_s: 0.0, wz_rad_s: 0.0 };
        let needed = ((STANDOFF_M - SHORT_M) / SPEED_M_S / dt).round() as usize;
        let (t0, mut driven) = (plant.time_s(), 0);
        while driven < needed && plant.time_s() - t0 < 20.0 {
            let held = plant.drive(&fwd, dt)?;
            self.held.fetch_add(held, Ordering::SeqCst);
            driven += 1 - held;
        }
        plant.drive(&BodyTwist::default(), 0.5)?;
        let end = if driven == needed {
            ApproachEnd::Docked { error_m: SHORT_M, error_rad: 0.0 }
        } else {
            ApproachEnd::GaveUp { reason: format!("held by the safety stop {:.2} m short", (needed - driven) as f64 * dt * SPEED_M_S) }
        };
        Ok(ApproachOutcome { end, retries: 0, frames: 0, frames_seen: 0 })
    }
}

fn images() -> ImageBank {
    ImageBank { upright: vec![Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/images/bus.jpg")], fallen: vec![] }
}

/// The built-in home's dock (0.6, 0.6), facing the west wall.
fn dock(world: &World) -> Pose2 {
    world.landmarks.dock.unwrap().pose()
}

/// One round over `order` from `start` with the dock's box in the simulator, the open-loop
/// approach and `config`; the report, the patrol and the periods the safety stop held.
fn round(world: World, start: Pose2, order: &[&str], config: MissionConfig, seed: u64) -> (RoundReport, Patrol<SimBackend>, usize) {
    let (map, landmarks) = (world.map.clone(), world.landmarks.clone());
    let sim =
        SimBackend::new(world, images(), SimConfig::omobot(seed, start, 0.9).unwrap()).unwrap().with_dock_body(Some(DockBody::omobot()));
    let held = Arc::new(AtomicUsize::new(0));
    let mut patrol = Patrol::new(sim, map, landmarks, config, start).with_dock_approach(Box::new(Straight { held: held.clone() }));
    let order: Vec<String> = order.iter().map(|s| s.to_string()).collect();
    let report = patrol.run_round(&order).unwrap();
    let held = held.load(Ordering::SeqCst);
    (report, patrol, held)
}

/// The true distance from the robot to the dock pose, metres.
fn to_dock_m(patrol: &Patrol<SimBackend>) -> f64 {
    let (end, d) = (patrol.backend().true_pose(), patrol.landmarks().dock.unwrap().pose());
    (end.x_m - d.x_m).hypot(end.y_m - d.y_m)
}

/// The world without its person (nothing to look for: the rounds are about the dock).
fn home() -> World {
    World { people: Vec::new(), ..World::builtin_home() }
}

/// The standoff of the built-in home's dock: 0.6 m in front of it, facing it.
fn standoff(world: &World) -> Pose2 {
    let d = dock(world);
    Pose2::new(d.x_m - STANDOFF_M * d.theta_rad.cos(), d.y_m - STANDOFF_M * d.theta_rad.sin(), d.theta_rad)
}

#[test]
fn the_plain_safety_stop_holds_the_robot_in_front_of_the_dock() {
    let world = home();
    let start = standoff(&world);
    // No dock region: the safety stop of every other motion.
    let mut config = MissionConfig::default();
    config.safety.dock_collision_threshold_m = 0.0;
    let (report, patrol, held) = round(world, start, &[], config, 1);
    eprintln!("held {held}; {:.3} m from the dock; {:?}", to_dock_m(&patrol), report.events);
    assert!(held > 100, "held {held} periods");
    let why = report.stranded.as_deref().expect("not docked");
    assert!(why.starts_with("could not return to the dock: the final approach gave up (held by the safety stop"), "{why}");
    // Stopped in front of the contacts (4 cm before the dock pose by the stop's margins).
    assert!(to_dock_m(&patrol) > 0.03, "{:.3} m", to_dock_m(&patrol));
    assert_eq!(patrol.backend().collisions, 0);
}

#[test]
fn the_final_approach_ignores_the_dock_and_docks() {
    for seed in 1..4 {
        let world = home();
        let start = standoff(&world);
        let (report, patrol, held) = round(world, start, &[], MissionConfig::default(), seed);
        eprintln!("seed {seed}: held {held}; {:.3} m from the dock", to_dock_m(&patrol));
        assert_eq!(report.stranded, None, "{:?}", report.events);
        assert!(report.events.iter().any(|(_, e)| e.starts_with("final approach docked")), "{:?}", report.events);
        assert_eq!(held, 0);
        assert!(patrol.backend().on_dock_now());
        assert!(to_dock_m(&patrol) < 0.04, "{:.3} m", to_dock_m(&patrol));
        assert_eq!((patrol.backend().collisions, &patrol.backend().collision_log), (0, &vec![]));
    }
}

#[test]
fn an_obstacle_between_the_standoff_and_the_dock_still_stops_the_robot() {
    // A 10 cm box on the docking axis at x 0.6–0.7 m, between the standoff (x 1.2) and the
    // dock's contacts (x 0.44), 0.27 m from where the dock is expected (the map does not show it).
    let mut world = home();
    world.block(0.6, 0.55, 0.7, 0.65);
    let start = standoff(&world);
    let (report, patrol, held) = round(world, start, &[], MissionConfig::default(), 1);
    eprintln!("held {held}; {:.3} m from the dock; {:?}", to_dock_m(&patrol), report.events);
    assert!(held > 100, "held {held} periods");
    assert!(report.stranded.as_deref().is_some_and(|w| w.contains("held by the safety stop")), "{:?}", report.stranded);
    // Stopped in front of the box, short of it, with nothing hit.
    assert!(to_dock_m(&patrol) > 0.25, "{:.3} m", to_dock_m(&patrol));
    assert!(!patrol.backend().on_dock_now());
    assert_eq!(patrol.backend().collisions, 0);
}

#[test]
fn a_round_leaves_the_dock_past_its_box_and_docks_again() {
    for seed in 1..3 {
        let world = home();
        let start = dock(&world);
        let (report, patrol, held) = round(world, start, &["living"], MissionConfig::default(), seed);
        eprintln!("seed {seed}: held {held}; {:.3} m from the dock; {:?}", to_dock_m(&patrol), report.events);
        assert!(report.visits.iter().any(|v| v.landmark == "living" && v.reached), "{:?}", report.visits);
        assert_eq!(report.stranded, None, "{:?}", report.events);
        assert_eq!(held, 0);
        assert!(patrol.backend().on_dock_now(), "{:.3} m from the dock", to_dock_m(&patrol));
        assert_eq!((patrol.backend().collisions, &patrol.backend().collision_log), (0, &vec![]));
    }
}
