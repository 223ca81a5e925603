//! The omobot workspace in one crate: re-exports of the library crates, for examples, benchmarks
//! and users who want a single dependency.
//!
//! - [`core`]: cameras, the viewpoint homography, LiDAR range bounds, person types.
//! - [`vision`]: pose estimation, viewpoint search, fall rules, annotation.
//! - [`eval`]: datasets, splits, the fall evaluation, MLP training, COCO metrics, reports.
//! - [`drive`]: mecanum kinematics, motor models, control, odometry, board protocols.
//! - [`patrol`]: maps, planning, the simulator and hardware backends, the patrol mission and runner.
//! - [`alert`]: email alerts through a durable outbox.

pub use omobot_alert as alert;
pub use omobot_core as core;
pub use omobot_drive as drive;
pub use omobot_eval as eval;
pub use omobot_patrol as patrol;
pub use omobot_vision as vision;
