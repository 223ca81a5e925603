//! The omobot workspace in one crate: re-exports of the library crates, for examples, benchmarks
//! and users who want a single dependency.
//!
//! - [`core`]: cameras, the viewpoint homography, LiDAR range bounds, person types.
//! - [`vision`]: pose estimation, viewpoint search, fall rules, annotation.
//! - [`drive`]: mecanum kinematics, motor models, control, odometry, board protocols.

pub use omobot_core as core;
pub use omobot_drive as drive;
pub use omobot_vision as vision;
