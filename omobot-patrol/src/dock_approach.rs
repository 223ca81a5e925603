//! The last metres onto the dock: once the navigator has brought the robot to a standoff in front
//! of its dock, a [`DockApproach`] (e.g. `omobot-dock`'s ArUco final approach) drives it onto the
//! dock from the camera's frames. The mission offers it the robot as a [`DockPlant`]: drive a
//! body twist for a while (through the backend, under the LiDAR safety stop and the round's stop
//! request), the time, the newest camera frame and the camera's calibration.
//!
//! This crate has no approach of its own (and no OpenCV): without one the mission docks by
//! driving to the dock pose, as it always did.

use std::sync::Arc;

use omobot_core::PinholeCamera;
use omobot_drive::BodyTwist;

use crate::backend::{BackendError, Frame, RobotBackend};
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
    /// the control periods the LiDAR safety stop held the robot still instead (0: all driven).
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
            let clear = still || self.robot.may_drive(twist);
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
    /// The simulator, when the run is simulated (for a [`DockApproachFactory`]).
    pub(crate) fn sim_mut(&mut self) -> Option<&mut SimBackend> {
        match self {
            Self::Sim(s) => Some(s.as_mut()),
            Self::Hardware(_) => None,
        }
    }
}
