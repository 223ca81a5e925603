//! ArUco docking of the Omobot robot (issue #14, point 2): the dock carries an ArUco marker; the
//! robot detects it with OpenCV's `aruco` module, estimates its pose with `solvePnP` and the
//! camera's calibration, and a final-approach controller drives the mecanum base onto the docked
//! pose (align, approach, final, back off and retry, or give up with a typed outcome).
//!
//! - [`DockController`] (always built, pure): the final-approach state machine.
//! - [`DockMarker`], [`CameraMount`]: which marker, where it hangs, where the camera sits. The
//!   paper does not say which dictionary, id or size its dock used: the defaults are our choice.
//!   [`planar_isometry`]: a planar pose as the 3-D transform it stands for.
//! - Feature `opencv`: [`MarkerDetector`] (RGB frame → the dock marker's corners and
//!   `T_camera_marker`), [`MarkerTracker`] (the marker from frame to frame, searched around its
//!   last corners first), [`MarkerRenderer`] (the marker drawn into a camera frame through the
//!   camera model over a background photo), the docking simulator [`run_trials`], and the
//!   patrol's final approach: [`MarkerApproach`] (an `omobot_patrol::DockApproach`) and
//!   [`MarkerScene`] (the marker in the patrol simulator's camera), made by
//!   [`marker_dock_factory`].

mod base_sim;
mod config;
mod controller;
#[cfg(feature = "opencv")]
mod cv;
#[cfg(feature = "opencv")]
mod marker;
#[cfg(feature = "opencv")]
mod patrol;
#[cfg(feature = "opencv")]
mod render;
mod report;
#[cfg(feature = "opencv")]
mod sim;
#[cfg(feature = "opencv")]
mod tracker;

pub use base_sim::{SlipModel, SlippyBase};
pub use config::{ArucoDictionary, CameraMount, DockConfigError, DockMarker, planar_isometry};
pub use controller::{DockController, DockControllerConfig, DockFailure, DockLimits, DockOutcome, DockPhase, DockStep, GoalError};
#[cfg(feature = "opencv")]
pub use marker::{DetectError, DetectorSettings, MarkerDetection, MarkerDetector};
#[cfg(feature = "opencv")]
pub use patrol::{
    MarkerApproach, MarkerApproachConfig, MarkerScene, MarkerSceneConfig, marker_dock_factory, min_wheel_speed_rad_s, wall_background,
};
#[cfg(feature = "opencv")]
pub use render::{MarkerRenderer, Nuisance, RenderError, background_for};
pub use report::{TrialReport, TrialResult, percentile};
#[cfg(feature = "opencv")]
pub use sim::{DockSim, DockSimConfig, MAX_TRIALS, MAX_WORKERS, SimError, StartPoses, run_trials, run_trials_with};
#[cfg(feature = "opencv")]
pub use tracker::MarkerTracker;
