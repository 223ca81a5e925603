//! The drive of the Omobot robot: mecanum kinematics and odometry, per-wheel motor models fitted
//! by least squares from logged PWM/speed data, the PWM controller (with and without system
//! identification), a seeded wheel-level simulator, the paper's circle experiment on it, and the
//! serial protocols of the robot's boards.
//!
//! # Frames and wheel order
//! Robot frame `base_link`: x forward, y left, z up; ωz counter-clockwise. Wheels are ordered
//! FL, FR, RL, RR (the robot's logs call them 1–4). Wheel speeds are rad/s, positive when the wheel
//! rolls the robot forward.
//!
//! # Features
//! - `clap`: derives `clap::ValueEnum` on [`ModelForm`] and [`CircleMode`], so a command line can
//!   take them as arguments directly.

mod config;
mod controller;
mod experiment;
mod kinematics;
mod motor_log;
mod motor_model;
mod odometry;
pub mod protocol;
pub mod sim;

pub use config::{ConfigError, RobotConfig};
pub use controller::{LinearController, PwmCommand, SysIdController, WheelController};
pub use experiment::{
    CircleController, CircleErrors, CircleExperiment, CircleMode, CircleRun, ExperimentError, MAX_CIRCLE_DT_S, MAX_CIRCLE_LAPS,
    MAX_CIRCLE_NOISE, MAX_CIRCLE_RADIUS_M, MAX_CIRCLE_SPEED_M_S, MAX_CIRCLE_STEPS,
};
pub use kinematics::{BodyTwist, MecanumGeometry, WheelSpeeds};
pub use motor_log::{LineFault, LogError, MAX_MOTOR_LOG_BYTES, MotorLog, MotorSample};
pub use motor_model::{DEAD_BAND_PWM, Direction, FitError, HyperbolaFit, MAX_PWM, ModelForm, MotorModel, WHEEL_NAMES, WheelMotorModels};
pub use odometry::Pose2;
pub use sim::{DriveSim, MeasuredCurve};
