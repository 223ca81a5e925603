//! The last metres onto the dock: once the navigator has brought the robot to a standoff in front
//! of its dock, a [`DockApproach`] (e.g. `omobot-dock`'s ArUco final approach) drives it onto the
//! dock from the camera's frames. The mission offers it the robot as a [`DockPlant`]: drive a
//! body twist for a while (through the backend, under the LiDAR safety stop and the round's stop
//! request), the time, the newest camera frame and the camera's calibration. The safety stop
//! ignores the dock itself there (returns within [`crate::SafetyConfig::dock_collision_threshold_m`]
//! of where the dock is expected, placed from the pose estimate): anything else in the way still
//! holds the robot.
//!
//! This crate has no approach of its own (and no OpenCV): without one the mission docks by
//! driving to the dock pose, as it always did.

use std::sync::Arc;

use omobot_core::PinholeCamera;
use omobot_drive::{BodyTwist, Pose2};

use crate::backend::{BackendError, Frame, RobotBackend};
use crate::dock_body::DockBody;
use crate::robot::Robot;
use crate::round_log::RoundLog;
use crate::sim::SimBackend;

/// What the robot offers a final approach.
pub trait DockPlant {
    /// The backend's clock, seconds.
    fn time_s(&self) -> f64;
    /// The mission's control period (the smallest step [`DockPlant::drive`] takes), seconds.
    fn control_period_s(&self) -> f64;
    /// Commands `twist` (robot frame) for `dt_s` (whole control periods, at least one); returns
    /// the control periods the LiDAR safety stop held the robot still instead (0: all driven);
    /// the dock's own returns do not hold it.
    /// A stop request or a failing board is an error.
    fn drive(&mut self, twist: &BodyTwist, dt_s: f64) -> Result<usize, BackendError>;
    /// The newest camera frame (`None`: the camera has none).
    fn capture(&mut self) -> Result<Option<Frame>, BackendError>;
    /// The camera's calibration, when the mission has one (else the camera's nominal model).
    fn camera(&self) -> Option<&PinholeCamera>;
}

/// How a final approach ended.
#[derive(Debug, Clone, PartialEq)]
pub enum ApproachEnd {
    /// On the dock; the errors as the approach last estimated them.
    Docked {
        /// Estimated position error, metres.
        error_m: f64,
        /// Estimated heading error (absolute), radians.
        error_rad: f64,
    },
    /// The approach gave up: the robot is not on its dock.
    GaveUp {
        /// Why.
        reason: String,
    },
}

/// A final approach's end and what it took.
#[derive(Debug, Clone, PartialEq)]
pub struct ApproachOutcome {
    /// Docked or gave up.
    pub end: ApproachEnd,
    /// Back-offs and retries.
    pub retries: u32,
    /// Camera frames read.
    pub frames: usize,
    /// Frames the dock's marker was found in.
    pub frames_seen: usize,
}

impl ApproachOutcome {
    /// Whether the robot ended on its dock.
    pub fn docked(&self) -> bool {
        matches!(self.end, ApproachEnd::Docked { .. })
    }
}

/// Errors of a final approach (not outcomes: a give-up is an [`ApproachOutcome`]).
#[derive(Debug, thiserror::Error)]
pub enum ApproachError {
    /// The robot failed (or a stop was requested).
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// The approach's own machinery failed (e.g. the marker detector).
    #[error("dock approach: {what}")]
    Failed {
        /// What was being done.
        what: &'static str,
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// A final approach onto the dock from a standoff in front of it.
pub trait DockApproach: Send {
    /// How far in front of the dock the approach starts, metres: the navigator stops at the dock
    /// pose backed off this far along the docked heading, facing the dock.
    fn start_distance_m(&self) -> f64;
    /// Drives the robot onto its dock through `plant`, bounded in time; stops the wheels at the end.
    fn approach(&mut self, plant: &mut dyn DockPlant) -> Result<ApproachOutcome, ApproachError>;
}

/// Builds a run's final approach ([`crate::RunnerOptions::dock_approach`]); on the simulator it is
/// given the simulator first, to plug in the scene its camera sees ([`SimBackend::set_scene`]).
pub type DockApproachFactory = Arc<dyn Fn(Option<&mut SimBackend>) -> Box<dyn DockApproach> + Send + Sync>;

/// The mission's robot as a [`DockPlant`].
pub(crate) struct RobotPlant<'a, B> {
    pub(crate) robot: &'a mut Robot<B>,
    pub(crate) log: &'a mut RoundLog,
    pub(crate) camera: Option<&'a PinholeCamera>,
    /// The dock driven onto, `T_map_dock` (the docked pose).
    pub(crate) dock: Pose2,
}

impl<B: RobotBackend> DockPlant for RobotPlant<'_, B> {
    fn time_s(&self) -> f64 {
        self.robot.time_s()
    }

    fn control_period_s(&self) -> f64 {
        self.robot.dt_s()
    }

    fn drive(&mut self, twist: &BodyTwist, dt_s: f64) -> Result<usize, BackendError> {
        let periods = (dt_s / self.robot.dt_s()).round().max(1.0) as usize;
        let still = twist.vx_m_s == 0.0 && twist.vy_m_s == 0.0 && twist.wz_rad_s == 0.0;
        let mut held = 0;
        for _ in 0..periods {
            let clear = still || self.robot.may_drive_docking(twist, &self.dock);
            if clear {
                self.robot.tick(twist, self.log)?;
            } else {
                held += 1;
                self.robot.tick(&BodyTwist::default(), self.log)?;
            }
        }
        Ok(held)
    }

    fn capture(&mut self) -> Result<Option<Frame>, BackendError> {
        self.robot.capture()
    }

    fn camera(&self) -> Option<&PinholeCamera> {
        self.camera
    }
}

impl crate::runner::RunnerBackend {
    /// Readies a simulated run for a final approach and hands its simulator to a
    /// [`DockApproachFactory`] (`None` on the hardware): the run docks with a final approach, so
    /// its dock becomes a physical object the LiDAR sees (the Omobot dock's box,
    /// [`DockBody::omobot`], unless one was set already; the factory may replace it).
    pub(crate) fn sim_for_dock_approach(&mut self) -> Option<&mut SimBackend> {
        match self {
            Self::Sim(s) => {
                if s.dock_body().is_none() {
                    s.set_dock_body(Some(DockBody::omobot()));
                }
                Some(s.as_mut())
            }
            Self::Hardware(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::images::ImageBank;
    use crate::runner::RunnerBackend;
    use crate::sim::SimConfig;
    use crate::world::World;

    fn backend() -> RunnerBackend {
        let world = World { people: Vec::new(), ..World::builtin_home() };
        let dock = world.landmarks.dock.unwrap().pose();
        let sim = SimBackend::new(world, ImageBank { upright: vec![], fallen: vec![] }, SimConfig::omobot(1, dock, 0.9).unwrap()).unwrap();
        assert_eq!(sim.dock_body(), None, "no dock body by default");
        RunnerBackend::Sim(Box::new(sim))
    }

    #[test]
    fn a_simulated_run_that_docks_with_a_final_approach_has_the_dock_as_an_object() {
        let mut run = backend();
        assert_eq!(run.sim_for_dock_approach().unwrap().dock_body(), Some(&DockBody::omobot()));
        // One set before (e.g. by the approach's factory) is kept.
        let mut run = backend();
        let small = DockBody::new(0.2, 0.3, 0.1).unwrap();
        run.sim_for_dock_approach().unwrap().set_dock_body(Some(small));
        assert_eq!(run.sim_for_dock_approach().unwrap().dock_body(), Some(&small));
    }
}
