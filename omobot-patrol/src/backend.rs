//! The one interface the mission drives, implemented by the simulator ([`crate::sim::SimBackend`])
//! and by the robot's boards ([`crate::hardware::HardwareBackend`]).

use std::path::PathBuf;

use image::RgbImage;
use omobot_core::LaserScan;
use omobot_drive::{BodyTwist, Pose2};

/// Errors of a backend.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// A serial port or device failed.
    #[error("{device}")]
    Device {
        /// Port or device.
        device: String,
        /// What went wrong.
        #[source]
        source: std::io::Error,
    },
    /// A serial port could not be opened.
    #[error("cannot open serial port {port}")]
    Serial {
        /// The port.
        port: String,
        /// What went wrong.
        #[source]
        source: serialport::Error,
    },
    /// A camera frame could not be read.
    #[error("camera frame")]
    Camera(#[source] omobot_vision::VisionError),
    /// The simulated camera's intrinsics are invalid.
    #[error("simulated camera")]
    CameraModel(#[source] omobot_core::CameraError),
    /// A noise level of the simulator is invalid.
    #[error("simulator noise")]
    Noise(#[source] rand_distr::NormalError),
    /// The simulator's wheel noise is invalid.
    #[error("simulator: bad wheel noise")]
    WheelNoise,
    /// A person of the world has no photo of their kind.
    #[error("person {person} is {state:?} but the image folder has no photo of that kind")]
    NoPhoto {
        /// The person.
        person: String,
        /// Their state.
        state: crate::landmarks::PersonState,
    },
}

/// One camera frame.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The picture.
    pub image: RgbImage,
    /// Where it came from (a file for the simulator's photos).
    pub source: Option<PathBuf>,
}

/// A robot the mission can drive: a simulated one or the real boards.
pub trait RobotBackend {
    /// Commands a body twist (robot frame) for `dt_s` and returns the motion the wheel encoders
    /// measured over that time (the odometry twist).
    fn step(&mut self, twist: &BodyTwist, dt_s: f64) -> Result<BodyTwist, BackendError>;
    /// The latest full LiDAR turn, if one is available (LiDAR frame aligned with the robot's).
    fn scan(&mut self) -> Result<Option<LaserScan>, BackendError>;
    /// The battery's voltage, volts.
    fn battery_voltage_v(&mut self) -> Result<f64, BackendError>;
    /// A camera frame (`None` when the camera has nothing new or sees nothing of interest).
    fn capture(&mut self) -> Result<Option<Frame>, BackendError>;
    /// Whether the robot sits on its charging dock.
    fn on_dock(&self) -> bool;
    /// Seconds since the backend started (simulated or wall time).
    fn time_s(&self) -> f64;
    /// The mission's pose estimate `T_map_robot` after a control step (odometry, then scan
    /// matching when due); backends may ignore it.
    fn localised(&mut self, _t_map_robot: &Pose2) {}
}
