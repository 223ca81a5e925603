//! The drive of the Omobot robot: mecanum kinematics and odometry, per-wheel motor models fitted
//! by least squares from logged PWM/speed data, the PWM controller (with and without system
//! identification), a seeded wheel-level simulator, and the serial protocols of the robot's boards.
//!
//! # Frames and wheel order
//! Robot frame `base_link`: x forward, y left, z up; ωz counter-clockwise. Wheels are ordered
//! FL, FR, RL, RR (the robot's logs call them 1–4). Wheel speeds are rad/s, positive when the wheel
//! rolls the robot forward.

pub mod config;
pub mod controller;
pub mod kinematics;
pub mod motor_log;
pub mod motor_model;
pub mod odometry;
pub mod protocol;
pub mod sim;

pub use config::{ConfigError, RobotConfig};
pub use controller::{LinearController, PwmCommand, SysIdController, WheelController};
pub use kinematics::{BodyTwist, MecanumGeometry, WheelSpeeds};
pub use motor_log::{LogError, MotorLog, MotorSample};
pub use motor_model::{Direction, FitError, HyperbolaFit, ModelForm, MotorModel, WheelMotorModels};
pub use odometry::Pose2;
