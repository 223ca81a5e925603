//! The docking behaviour: drive to the dock (or home) and charge until the voltage is above the
//! resume threshold, or just return there at the end of a round. With a final approach
//! ([`DockApproach`], e.g. on the dock's ArUco marker) the navigator stops at a standoff in front
//! of the dock and the approach drives the last metres; a give-up is logged and returned (the
//! robot is not on its dock: a human should know).

use omobot_core::PinholeCamera;
use omobot_drive::{BodyTwist, Pose2};

use crate::backend::RobotBackend;
use crate::config::DockConfig;
use crate::dock_approach::{ApproachEnd, ApproachError, DockApproach, DockPlant, RobotPlant};
use crate::mission::MissionError;
use crate::navigator::{NavOutcome, Navigator};
use crate::robot::Robot;
use crate::round_log::RoundLog;

/// How the robot gets onto its dock: the navigator alone, or a final approach after it.
pub(crate) struct Docking<'a> {
    /// The final approach (`None`: drive to the dock pose).
    pub(crate) approach: Option<&'a mut (dyn DockApproach + 'static)>,
    /// The camera's calibration, for the approach.
    pub(crate) camera: Option<&'a PinholeCamera>,
}

/// The dock pose backed off `distance_m` along its heading (the robot in front of it, facing it).
pub(crate) fn standoff(dock: Pose2, distance_m: f64) -> Pose2 {
    let (x_m, y_m) = dock.to_world((-distance_m, 0.0));
    Pose2::new(x_m, y_m, dock.theta_rad)
}

/// Drives onto `dock`: to the dock pose, or to the standoff and then the final approach. `None`
/// when docked; why not otherwise (already logged), prefixed with `context`.
fn drive_onto_dock<B: RobotBackend>(
    robot: &mut Robot<B>,
    navigator: &mut Navigator,
    log: &mut RoundLog,
    dock: Pose2,
    docking: &mut Docking<'_>,
    context: &str,
) -> Result<Option<String>, MissionError> {
    let goal = docking.approach.as_ref().map_or(dock, |a| standoff(dock, a.start_distance_m()));
    if let NavOutcome::Unreachable(why) = navigator.go_to(robot, log, goal, true, None)? {
        let why = format!("{context}: {why}");
        log.event(robot.time_s(), why.clone());
        return Ok(Some(why));
    }
    let Some(approach) = docking.approach.as_deref_mut() else { return Ok(None) };
    let t0 = robot.time_s();
    log.event(t0, format!("at the standoff {:.2} m in front of the dock: final approach", approach.start_distance_m()));
    let mut plant = RobotPlant { robot, log, camera: docking.camera, dock };
    let outcome = match approach.approach(&mut plant) {
        Ok(o) => o,
        Err(ApproachError::Backend(e)) => return Err(MissionError::Backend(e)),
        Err(e) => {
            // The approach itself failed: stop, and leave the robot for a human.
            plant.drive(&BodyTwist::default(), 0.0)?;
            let why = format!("{context}: {}", omobot_alert::error_chain(&e));
            log.event(robot.time_s(), why.clone());
            return Ok(Some(why));
        }
    };
    let t = robot.time_s();
    let seen = format!("marker in {} of {} frames, {} retries, {:.0} s", outcome.frames_seen, outcome.frames, outcome.retries, t - t0);
    match outcome.end {
        ApproachEnd::Docked { error_m, error_rad } => {
            log.event(
                t,
                format!("final approach docked ({:.1} mm, {:.2}° by its estimate; {seen})", error_m * 1e3, error_rad.to_degrees()),
            );
            // The marker is the better fix of where the robot is now.
            robot.set_pose(dock);
            Ok(None)
        }
        ApproachEnd::GaveUp { reason } => {
            let why = format!("{context}: the final approach gave up ({reason}; {seen})");
            log.event(t, why.clone());
            Ok(Some(why))
        }
    }
}

/// Drives onto `dock` and charges (bounded by `max_charge_s`); an unreachable dock or a final
/// approach that gave up is logged and returned (the robot is stranded: a human should know).
pub(crate) fn dock_and_charge<B: RobotBackend>(
    robot: &mut Robot<B>,
    navigator: &mut Navigator,
    log: &mut RoundLog,
    dock: Option<Pose2>,
    config: &DockConfig,
    docking: &mut Docking<'_>,
) -> Result<Option<String>, MissionError> {
    let Some(dock) = dock else { return Err(MissionError::NoDock) };
    if let Some(why) = drive_onto_dock(robot, navigator, log, dock, docking, "could not reach the dock to charge")? {
        return Ok(Some(why));
    }
    let start = robot.time_s();
    log.event(start, format!("docked at {:.2} V; charging", robot.voltage_v()));
    while robot.time_s() - start < config.max_charge_s {
        robot.settle(config.charge_check_s, log)?;
        if robot.voltage_v() > config.battery.resume_above {
            break;
        }
    }
    let charged = robot.time_s() - start;
    log.event(robot.time_s(), format!("charged for {charged:.0} s to {:.2} V", robot.voltage_v()));
    log.charged(charged);
    Ok(None)
}

/// Drives back onto the dock (or home) at the end of a round; failing to is logged and returned,
/// not an error.
pub(crate) fn return_to_dock<B: RobotBackend>(
    robot: &mut Robot<B>,
    navigator: &mut Navigator,
    log: &mut RoundLog,
    dock: Pose2,
    docking: &mut Docking<'_>,
) -> Result<Option<String>, MissionError> {
    drive_onto_dock(robot, navigator, log, dock, docking, "could not return to the dock")
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicUsize, Ordering};

    use super::*;
    use crate::config::MissionConfig;
    use crate::dock_approach::{ApproachOutcome, DockPlant};
    use crate::images::ImageBank;
    use crate::mission::Patrol;
    use crate::report::RoundReport;
    use crate::sim::{SimBackend, SimConfig};
    use crate::world::World;

    /// An approach that reads a few frames standing still, then gives up (a dock whose marker is
    /// not there); counts its calls.
    struct GivesUp(Arc<AtomicUsize>);

    impl DockApproach for GivesUp {
        fn start_distance_m(&self) -> f64 {
            0.6
        }

        fn approach(&mut self, plant: &mut dyn DockPlant) -> Result<ApproachOutcome, ApproachError> {
            self.0.fetch_add(1, Ordering::SeqCst);
            let t0 = plant.time_s();
            for _ in 0..5 {
                assert!(plant.capture()?.is_none(), "no person and no scene: the camera shows nothing");
                assert_eq!(plant.drive(&BodyTwist::default(), 0.1)?, 0);
            }
            assert!((plant.time_s() - t0 - 0.5).abs() < 1e-9, "five frames of 0.1 s");
            Ok(ApproachOutcome { end: ApproachEnd::GaveUp { reason: "marker not seen".into() }, retries: 0, frames: 5, frames_seen: 0 })
        }
    }

    fn round(soc: f64, landmark: &str, approach: Option<Arc<AtomicUsize>>) -> (RoundReport, Patrol<SimBackend>) {
        let world = World { people: Vec::new(), ..World::builtin_home() };
        let start = world.landmarks.dock.unwrap().pose();
        let (map, landmarks) = (world.map.clone(), world.landmarks.clone());
        let images = ImageBank { upright: vec![Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/images/bus.jpg")], fallen: vec![] };
        let sim = SimBackend::new(world, images, SimConfig::omobot(2, start, soc).unwrap()).unwrap();
        let mut patrol = Patrol::new(sim, map, landmarks, MissionConfig::default(), start);
        if let Some(calls) = approach {
            patrol = patrol.with_dock_approach(Box::new(GivesUp(calls)));
        }
        (patrol.run_round(&[landmark.to_string()]).unwrap(), patrol)
    }

    #[test]
    fn standoff_is_in_front_of_the_dock_facing_it() {
        let s = standoff(Pose2::new(0.6, 0.6, std::f64::consts::PI), 0.6);
        assert!((s.x_m - 1.2).abs() < 1e-12 && (s.y_m - 0.6).abs() < 1e-12 && s.theta_rad == std::f64::consts::PI);
    }

    #[test]
    fn a_final_approach_that_gives_up_is_logged_and_reported_and_without_one_nothing_changes() {
        let calls = Arc::new(AtomicUsize::new(0));
        let (report, patrol) = round(0.9, "living", Some(calls.clone()));
        assert_eq!(calls.load(Ordering::SeqCst), 1);
        let why = report.stranded.as_deref().unwrap();
        assert!(
            why.starts_with("could not return to the dock: the final approach gave up (marker not seen; marker in 0 of 5 frames"),
            "{why}"
        );
        assert!(report.events.iter().any(|(_, e)| e.starts_with("at the standoff 0.60 m in front of the dock")), "{:?}", report.events);
        assert!(report.events.iter().any(|(_, e)| e == why));
        // Left at the standoff, not on the dock; a human is told.
        let end = patrol.backend().true_pose();
        assert!((end.x_m - 1.2).hypot(end.y_m - 0.6) < 0.2, "{end:?}");
        assert!(!patrol.backend().on_dock_now());
        let alerts = crate::alerts_for(&report, 0.0);
        assert!(alerts.iter().any(|a| a.kind == omobot_alert::AlertKind::RobotFault { message: why.to_string() }), "{alerts:?}");
        // The same round without an approach drives onto the dock pose, as before.
        let (plain, patrol) = round(0.9, "living", None);
        assert_eq!((plain.stranded.as_deref(), &plain.outcome), (None, &report.outcome));
        assert!(!plain.events.iter().any(|(_, e)| e.contains("standoff") || e.contains("final approach")), "{:?}", plain.events);
        assert!(patrol.backend().on_dock_now());
    }

    #[test]
    fn a_give_up_when_docking_to_charge_does_not_charge() {
        let calls = Arc::new(AtomicUsize::new(0));
        let (report, patrol) = round(0.303, "kitchen", Some(calls.clone()));
        assert_eq!(report.outcome, crate::RoundOutcome::AbortedForBattery, "{:?}", report.events);
        assert_eq!(calls.load(Ordering::SeqCst), 1);
        let why = report.stranded.as_deref().unwrap();
        assert!(why.starts_with("could not reach the dock to charge: the final approach gave up (marker not seen"), "{why}");
        assert_eq!(report.charged_s, 0.0);
        assert!(!patrol.backend().on_dock_now());
    }
}
