//! The patrol mission: visit the landmarks in order ([`crate::navigator`]), look for the person at
//! each ([`crate::search`]), confirm what is seen from more viewpoints ([`crate::confirm`]), and
//! end the round with a typed [`RoundOutcome`]; dock when the battery is low and charge until it
//! is high again ([`crate::dock`]). The mission only sequences these and writes the round log.
//! A [`RoundControl`] (optional) stops a round within one control step, the motors braked first.

use omobot_drive::Pose2;

use crate::alerts::{AlertRaiser, fall_alert};
use crate::backend::{BackendError, RobotBackend};
use crate::config::MissionConfig;
use crate::confirm::confirm;
use crate::costmap::Costmap;
use crate::dock::{Docking, dock_and_charge, return_to_dock};
use crate::dock_approach::DockApproach;
use crate::landmarks::Landmarks;
use crate::map::OccupancyGrid;
use crate::navigator::{NavOutcome, Navigator};
use crate::observe::{CameraRig, Observer};
use crate::perception::{Perception, PerceptionError};
use crate::report::{RoundOutcome, RoundReport};
use crate::robot::Robot;
use crate::round_control::{Controlled, RoundControl, RoundPhase};
use crate::round_log::RoundLog;
use crate::search::search;
use omobot_vision::png_bytes;

/// Errors that end a mission (not outcomes: those are [`RoundOutcome`]).
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    /// The backend failed.
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// The perception failed.
    #[error(transparent)]
    Perception(#[from] PerceptionError),
    /// A landmark in the order is not in the landmarks.
    #[error("unknown landmark `{0}`")]
    UnknownLandmark(String),
    /// The battery is low and there is nowhere to charge.
    #[error("the battery is low and no dock or home is set")]
    NoDock,
    /// Writing an annotated frame failed.
    #[error("cannot write frame {}", path.display())]
    Frame {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        #[source]
        source: omobot_vision::VisionError,
    },
    /// Encoding the decisive frame failed.
    #[error("cannot encode the decisive frame as PNG")]
    Encode(#[source] image::ImageError),
    /// A stop was requested through the [`RoundControl`]: the motors were stopped and the round
    /// (or wait) ended unfinished, without a report.
    #[error("stopped during round {round}")]
    Stopped {
        /// The round that was running (the last one, for a wait between rounds).
        round: usize,
    },
}

/// A fall alert as the mission raised it: the alert, the decisive frame's PNG, and what the raiser
/// said (`None`: not raised yet).
type FallRaised = (omobot_alert::Alert, Option<Vec<u8>>, Option<String>);

/// The patrol: a backend, the map, the landmarks and the perception.
pub struct Patrol<B: RobotBackend> {
    robot: Robot<Controlled<B>>,
    navigator: Navigator,
    observer: Observer,
    landmarks: Landmarks,
    config: MissionConfig,
    rounds: usize,
    raiser: Option<Box<dyn AlertRaiser + Send>>,
    dock_approach: Option<Box<dyn DockApproach>>,
}

impl<B: RobotBackend> Patrol<B> {
    /// A patrol starting at `start` (`T_map_robot`, known: the robot starts on its dock or home),
    /// without a perception (rounds then never see anyone; see [`Patrol::with_perception`]).
    pub fn new(backend: B, map: OccupancyGrid, landmarks: Landmarks, config: MissionConfig, start: Pose2) -> Self {
        // One costmap of the map (the footprint's or the disc's): the navigator plans on it, the
        // robot localises against its distance field.
        let costmap = Costmap::from_config(&map, &config.costmap);
        let navigator = Navigator::new(map, costmap.clone(), &config);
        let robot = Robot::new(Controlled::new(backend), start, costmap, &config);
        let rig = CameraRig { calibration: config.camera.clone(), lidar_offset_m: config.safety.lidar_offset_m };
        let observer = Observer::new(None, config.frames_dir.clone(), rig);
        Self { robot, navigator, observer, landmarks, config, rounds: 0, raiser: None, dock_approach: None }
    }

    /// Raises the fall alert through `raiser` the moment the views confirm a fall, before the robot
    /// drives back (without one, the fall alert is in the round's report, for [`crate::alerts_for`]).
    pub fn with_alert_raiser(mut self, raiser: impl AlertRaiser + Send + 'static) -> Self {
        self.raiser = Some(Box::new(raiser));
        self
    }

    /// Finishes docking with `approach` (e.g. `omobot-dock`'s ArUco final approach): the navigator
    /// stops at a standoff in front of the dock and the approach drives onto it; a give-up is in
    /// the round's log and its report ([`RoundReport::stranded`]). Without one (and without a
    /// dock, only a home) the robot docks by driving to the dock pose.
    pub fn with_dock_approach(mut self, approach: Box<dyn DockApproach>) -> Self {
        self.dock_approach = Some(approach);
        self
    }

    /// Reads camera frames with `perception` (e.g. an [`omobot_vision::FallDetector`]).
    pub fn with_perception(mut self, perception: impl Perception + Send + 'static) -> Self {
        self.observer.set_perception(Box::new(perception));
        self
    }

    /// Reads camera frames with a boxed `perception`.
    pub fn with_boxed_perception(mut self, perception: Box<dyn Perception + Send>) -> Self {
        self.observer.set_perception(perception);
        self
    }

    /// Watches the rounds with `control`: a stop request ends the running round (or wait) at
    /// its next control step, the motors braked to a standstill first, as
    /// [`MissionError::Stopped`]; the control also sees the phase, battery and motor commands.
    pub fn set_control(&mut self, control: RoundControl) {
        self.robot.backend_mut().set_control(control);
    }

    /// Paces the backend to `speed` backend seconds per wall-clock second (a simulator run as
    /// the real robot would; `None`: as fast as it runs). Not checked here: `speed` > 0.
    pub fn set_pace(&mut self, speed: Option<f64>) {
        self.robot.backend_mut().set_pace(speed);
    }

    /// Commands a zero twist until the wheels stand still (a bounded number of control periods),
    /// whatever the stop request; returns the last wheel odometry.
    pub fn stop_motors(&mut self) -> Result<omobot_drive::BodyTwist, MissionError> {
        Ok(self.robot.backend_mut().brake()?)
    }

    /// The backend (for the simulator's ground truth).
    pub fn backend(&self) -> &B {
        self.robot.backend().inner()
    }

    /// The robot was put back on its dock (or home) by a person: the pose estimate is set to it.
    /// Returns that pose (`None` without a dock or home).
    pub fn carried_to_dock(&mut self) -> Option<Pose2> {
        let dock = self.landmarks.dock.or(self.landmarks.home)?.pose();
        self.robot.set_pose(dock);
        Some(dock)
    }

    /// The backend, mutably.
    pub fn backend_mut(&mut self) -> &mut B {
        self.robot.backend_mut().inner_mut()
    }

    /// The robot's pose estimate `T_map_robot`.
    pub fn pose(&self) -> Pose2 {
        self.robot.pose()
    }

    /// The landmarks.
    pub fn landmarks(&self) -> &Landmarks {
        &self.landmarks
    }

    /// The robot's map.
    pub fn map(&self) -> &OccupancyGrid {
        self.navigator.map()
    }

    /// Runs one round over `order` (landmark names), ending at the dock (or home). A backend that
    /// fails mid-round (a board that stops answering) ends the round as
    /// [`RoundOutcome::RobotFault`], which needs a human; the fall alert already raised stays raised.
    ///
    /// With a [`RoundControl`] set ([`Patrol::set_control`]), a stop request ends the round at
    /// its next control step or camera frame: the motors are braked to a standstill and the
    /// round returns [`MissionError::Stopped`] (an alert raised before stays raised).
    pub fn run_round(&mut self, order: &[String]) -> Result<RoundReport, MissionError> {
        if let Some(bad) = order.iter().find(|n| !self.landmarks.landmarks.contains_key(*n)) {
            return Err(MissionError::UnknownLandmark(bad.clone()));
        }
        if self.robot.backend().stop_requested() {
            return Err(MissionError::Stopped { round: self.rounds });
        }
        self.rounds += 1;
        self.robot.backend().set_phase(RoundPhase::Patrolling);
        let played = self.play_round(order);
        self.robot.backend().set_phase(RoundPhase::Idle);
        match played {
            Err(_) if self.robot.backend().stop_requested() => {
                // The motors first (braked already when the stop was seen; again in case the
                // round ended on another error meanwhile), then the round ends unfinished.
                let _ = self.stop_motors();
                Err(MissionError::Stopped { round: self.rounds })
            }
            played => played,
        }
    }

    /// The round as [`Patrol::run_round`] runs it, once the order is checked and counted.
    fn play_round(&mut self, order: &[String]) -> Result<RoundReport, MissionError> {
        self.navigator.reset();
        let mut log = RoundLog::new(self.rounds, self.robot.time_s(), self.robot.voltage_v(), self.config.control.trajectory_period_s);
        let mut fall = None;
        let played = self.wait(self.config.round_start_settle_s).and_then(|()| self.play(order, &mut log, &mut fall));
        let (outcome, stranded) = match played {
            Ok(ended) => ended,
            Err(MissionError::Backend(_)) if self.robot.backend().stop_requested() => {
                return Err(MissionError::Stopped { round: self.rounds });
            }
            Err(MissionError::Backend(e)) => {
                let message = omobot_alert::error_chain(&e);
                log.event(self.robot.time_s(), format!("robot fault, round ended: {message}"));
                (RoundOutcome::RobotFault { message }, None)
            }
            Err(e) => return Err(e),
        };
        let (fall_alert, decisive_png, fall_alert_raised) = fall.map_or((None, None, None), |(a, png, said)| (Some(a), png, said));
        let mut report = log.finish(outcome, self.robot.time_s(), self.robot.voltage_v(), decisive_png);
        report.fall_alert = fall_alert;
        report.fall_alert_raised = fall_alert_raised;
        report.stranded = stranded;
        Ok(report)
    }

    /// The round itself: the landmarks in order, the search and confirmation, the fall alert the
    /// moment a fall is confirmed (into `fall`), the way back to the dock.
    /// Returns the outcome and, when the robot could not get back to its dock, why.
    fn play(
        &mut self,
        order: &[String],
        log: &mut RoundLog,
        fall: &mut Option<FallRaised>,
    ) -> Result<(RoundOutcome, Option<String>), MissionError> {
        let (robot, navigator, observer) = (&mut self.robot, &mut self.navigator, &mut self.observer);
        let go_dock_below_v = self.config.dock.battery.go_dock_below;
        let mut found = None;
        let mut aborted = false;
        for name in order {
            if robot.battery_below(go_dock_below_v) {
                aborted = true;
                break;
            }
            let goal = self.landmarks.landmarks[name].pose();
            let nav = navigator.go_to(robot, log, goal, true, Some(go_dock_below_v))?;
            let t = robot.time_s();
            match nav {
                NavOutcome::Arrived => {
                    log.visit(name, true, None, t);
                    if let Some(first) = search(robot, observer, log, name, &self.config.search)? {
                        let c = confirm(robot, observer, log, name, first, &self.config.confirm)?;
                        if c.fallen
                            && let Some(seen) = &c.decisive
                        {
                            let alert = fall_alert(self.rounds, name, seen, &self.landmarks, omobot_alert::now_unix_s());
                            let png = seen.annotated.as_ref().map(png_bytes).transpose().map_err(MissionError::Encode)?;
                            let raised = self.raiser.as_mut().map(|r| r.raise(&alert, png.as_deref()));
                            let t = robot.time_s();
                            let said = match raised {
                                Some(Ok(text)) => {
                                    log.event(t, format!("fall alert {}: {text}", alert.id));
                                    Some(text)
                                }
                                Some(Err(why)) => {
                                    log.event(t, format!("fall alert {} NOT raised now ({why}); raised with the round's alerts", alert.id));
                                    None
                                }
                                None => None,
                            };
                            *fall = Some((alert, png, said));
                        }
                        found = Some((name.clone(), c));
                        break;
                    }
                }
                NavOutcome::Unreachable(why) => {
                    log.event(t, format!("{name} unreachable: {why}"));
                    log.visit(name, false, Some(why.to_string()), t);
                    log.unreachable(name);
                }
                NavOutcome::BatteryLow => {
                    aborted = true;
                    break;
                }
            }
        }
        let dock = self.landmarks.dock.or(self.landmarks.home).map(|q| q.pose());
        robot.backend().set_phase(RoundPhase::Docking);
        // The final approach needs the dock (its marker); a home is driven to.
        let approach = self.dock_approach.as_deref_mut().filter(|_| self.landmarks.dock.is_some());
        let mut docking = Docking { approach, camera: self.config.camera.as_ref() };
        let stranded = if aborted {
            log.event(robot.time_s(), format!("battery {:.2} V below {go_dock_below_v:.2} V: going to the dock", robot.voltage_v()));
            dock_and_charge(robot, navigator, log, dock, &self.config.dock, &mut docking)?
        } else if let Some(home) = dock {
            return_to_dock(robot, navigator, log, home, &mut docking)?
        } else {
            None
        };
        let outcome = match found {
            _ if aborted => RoundOutcome::AbortedForBattery,
            Some((landmark, c)) if c.fallen => {
                let (frame, source) = c.decisive.map_or((None, None), |seen| (seen.record.annotated, seen.record.source));
                RoundOutcome::PersonFallen { landmark, frame, source }
            }
            Some((landmark, _)) => RoundOutcome::PersonOk { landmark },
            None => match log.first_unreachable() {
                Some(l) => RoundOutcome::LandmarkUnreachable { landmark: l.clone() },
                None => RoundOutcome::PersonNotFound,
            },
        };
        Ok((outcome, stranded))
    }

    /// Waits (standing still; charging when docked) for `seconds`, e.g. between scheduled rounds.
    /// A stop request ([`Patrol::set_control`]) ends the wait as [`MissionError::Stopped`].
    pub fn wait(&mut self, seconds: f64) -> Result<(), MissionError> {
        let mut idle = RoundLog::new(self.rounds, self.robot.time_s(), self.robot.voltage_v(), f64::INFINITY);
        match self.robot.settle(seconds, &mut idle) {
            Err(_) if self.robot.backend().stop_requested() => Err(MissionError::Stopped { round: self.rounds }),
            settled => Ok(settled?),
        }
    }
}

#[cfg(test)]
mod tests {
    use std::collections::VecDeque;
    use std::path::Path;

    use image::RgbImage;
    use omobot_core::{BoxXyxy, Keypoint, LaserScan, NUM_KEYPOINTS, Person};
    use omobot_vision::{FrameDetection, Verdict};

    use super::*;
    use crate::images::ImageBank;
    use crate::sim::{SimBackend, SimConfig};
    use crate::world::World;

    /// A perception that answers each frame with the next scripted verdict (the last repeats).
    struct Scripted {
        verdicts: VecDeque<Verdict>,
    }

    impl Scripted {
        fn new(verdicts: &[Verdict]) -> Self {
            Self { verdicts: verdicts.iter().copied().collect() }
        }
    }

    impl Perception for Scripted {
        fn perceive(&mut self, image: &RgbImage, _scan: Option<&LaserScan>) -> Result<FrameDetection, PerceptionError> {
            let verdict = if self.verdicts.len() > 1 { self.verdicts.pop_front() } else { self.verdicts.front().copied() };
            let Some(verdict) = verdict else {
                return Ok(FrameDetection {
                    persons: vec![],
                    verdicts: vec![],
                    view: None,
                    view_scores: vec![],
                    range_m: None,
                    rotated: false,
                });
            };
            let (w, h) = (image.width() as f32, image.height() as f32);
            let person = Person {
                bbox: BoxXyxy { x1: 0.3 * w, y1: 0.2 * h, x2: 0.6 * w, y2: 0.9 * h },
                score: 0.8,
                keypoints: [Keypoint { x: 0.45 * w, y: 0.5 * h, score: 0.9 }; NUM_KEYPOINTS],
            };
            Ok(FrameDetection {
                persons: vec![person],
                verdicts: vec![verdict],
                view: None,
                view_scores: vec![],
                range_m: None,
                rotated: false,
            })
        }
    }

    fn images() -> ImageBank {
        ImageBank { upright: vec![Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/images/bus.jpg")], fallen: Vec::new() }
    }

    fn patrol(world: World, seed: u64, soc: f64) -> Patrol<SimBackend> {
        let start = world.landmarks.dock.unwrap().pose();
        let (map, landmarks) = (world.map.clone(), world.landmarks.clone());
        let sim = SimBackend::new(world, images(), SimConfig::omobot(seed, start, soc).unwrap()).unwrap();
        Patrol::new(sim, map, landmarks, MissionConfig::default(), start)
    }

    fn kitchen() -> Vec<String> {
        vec!["kitchen".to_string()]
    }

    #[test]
    fn two_fallen_views_make_a_fall_with_the_decisive_frame_in_memory() {
        let mut p = patrol(World::builtin_home(), 1, 0.9).with_perception(Scripted::new(&[Verdict::Fallen]));
        let report = p.run_round(&kitchen()).unwrap();
        assert_eq!(
            report.outcome,
            RoundOutcome::PersonFallen { landmark: "kitchen".into(), frame: None, source: report.frames[0].source.clone() }
        );
        assert!(report.frames.iter().filter(|f| f.fallen == Some(true)).count() >= 2);
        assert!((report.frames[0].best_score - 0.8).abs() < 1e-6);
        assert_eq!(&report.decisive_png.as_deref().unwrap()[..4], b"\x89PNG");
        assert!(report.events.iter().any(|(_, e)| e.contains("2 fallen / 0 upright views → FALL")), "{:?}", report.events);
        assert_eq!(p.backend().collisions, 0);
        // The decisive frame is not written to the round log.
        assert!(!serde_json::to_string(&report).unwrap().contains("decisive"));
    }

    /// Keeps every alert raised, with whether it carried an image.
    struct Recorder(std::sync::Arc<std::sync::Mutex<Vec<(omobot_alert::Alert, bool)>>>);

    impl AlertRaiser for Recorder {
        fn raise(&mut self, alert: &omobot_alert::Alert, image: Option<&[u8]>) -> Result<String, String> {
            self.0.lock().unwrap().push((alert.clone(), image.is_some()));
            Ok("recorded".into())
        }
    }

    #[test]
    fn regression_the_fall_alert_leaves_when_confirmed_from_where_it_was_seen() {
        let raised = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let mut p = patrol(World::builtin_home(), 1, 0.9)
            .with_perception(Scripted::new(&[Verdict::Fallen]))
            .with_alert_raiser(Recorder(raised.clone()));
        let report = p.run_round(&kitchen()).unwrap();
        let raised = raised.lock().unwrap();
        assert_eq!(raised.len(), 1);
        let (alert, with_image) = &raised[0];
        assert!(*with_image);
        assert_eq!(report.fall_alert_raised.as_deref(), Some("recorded"));
        // Raised before the drive back: the event comes before the round's end, and the position
        // is where the decisive frame was taken (by the kitchen), not the dock.
        let at = report.events.iter().position(|(_, e)| e.starts_with("fall alert")).unwrap();
        let (t_alert, _) = report.events[at];
        assert!(report.ended_s - t_alert > 5.0, "raised at {t_alert} s, round ended {} s", report.ended_s);
        let pos = alert.position.as_ref().unwrap();
        let dock = p.landmarks().dock.unwrap();
        assert!((pos.x_m - dock.x).hypot(pos.y_m - dock.y) > 3.0, "{pos:?}");
        let decisive = report.frames.iter().rev().find(|f| f.fallen == Some(true)).unwrap();
        assert_eq!((pos.x_m, pos.y_m, pos.theta_rad), decisive.pose);
        assert_eq!(pos.place.as_deref(), Some("kitchen"));
        assert_eq!(alert.persons, vec![omobot_alert::PersonVerdict { score: 0.8, fallen: Some(true) }]);
        // Raised already: the round's own alerts do not repeat it.
        assert!(crate::alerts_for(&report, 0.0).is_empty());
    }

    #[test]
    fn upright_views_outvote_a_first_fallen_view() {
        let script = [Verdict::Fallen, Verdict::NotFallen, Verdict::NotFallen];
        let mut p = patrol(World::builtin_home(), 2, 0.9).with_perception(Scripted::new(&script));
        let report = p.run_round(&kitchen()).unwrap();
        assert_eq!(report.outcome, RoundOutcome::PersonOk { landmark: "kitchen".into() }, "{:?}", report.events);
        assert!(report.events.iter().any(|(_, e)| e.contains("1 fallen / 2 upright views → ok")), "{:?}", report.events);
        assert!(report.decisive_png.is_none());
        // Back at the dock.
        let (end, dock) = (p.backend().true_pose(), p.landmarks().dock.unwrap());
        assert!((end.x_m - dock.x).hypot(end.y_m - dock.y) < 0.3, "{end:?}");
    }

    #[test]
    fn unjudged_persons_are_not_a_sighting() {
        let mut p = patrol(World::builtin_home(), 3, 0.9).with_perception(Scripted::new(&[Verdict::NotJudged]));
        let report = p.run_round(&kitchen()).unwrap();
        assert_eq!(report.outcome, RoundOutcome::PersonNotFound);
        assert!(!report.frames.is_empty() && report.frames.iter().all(|f| f.fallen.is_none() && f.persons == 1));
        assert_eq!(report.visits.len(), 1);
        assert!(report.visits[0].reached);
    }

    #[test]
    fn a_blocked_door_makes_the_rooms_behind_it_unreachable() {
        let mut world = World::builtin_home();
        world.block(4.3, 2.0, 4.8, 3.0);
        let order = world.landmarks.order();
        let mut p = patrol(world, 2, 0.9).with_perception(Scripted::new(&[Verdict::NotFallen]));
        let report = p.run_round(&order).unwrap();
        assert_eq!(report.outcome, RoundOutcome::LandmarkUnreachable { landmark: "bedroom".into() }, "{:?}", report.events);
        assert_eq!(report.unreachable, vec!["bedroom".to_string(), "kitchen".to_string()]);
        let bedroom = report.visits.iter().find(|v| v.landmark == "bedroom").unwrap();
        assert!(!bedroom.reached && bedroom.reason.is_some());
        assert!(report.events.iter().any(|(_, e)| e.starts_with("recovery")), "{:?}", report.events);
        assert_eq!(p.backend().collisions, 0);
    }

    #[test]
    fn a_low_battery_aborts_the_round_docks_and_charges() {
        let mut p = patrol(World::builtin_home(), 4, 0.303).with_perception(Scripted::new(&[Verdict::NotFallen]));
        let report = p.run_round(&kitchen()).unwrap();
        assert_eq!(report.outcome, RoundOutcome::AbortedForBattery, "{:?}", report.events);
        assert!(report.charged_s > 60.0 && report.battery_v.1 > 11.4, "{report:?}");
        assert!(p.backend().on_dock_now());
    }

    #[test]
    fn an_unknown_landmark_is_an_error_and_no_perception_sees_no_one() {
        let mut p = patrol(World::builtin_home(), 5, 0.9);
        assert!(matches!(p.run_round(&["attic".to_string()]), Err(MissionError::UnknownLandmark(l)) if l == "attic"));
        let report = p.run_round(&kitchen()).unwrap();
        assert_eq!(report.round, 1);
        assert_eq!(report.outcome, RoundOutcome::PersonNotFound);
        assert!(report.frames.is_empty());
    }
}
