//! Navigation, simulation and the patrol mission of the Omobot robot.
//!
//! - Maps: [`OccupancyGrid`] (ROS `map_server` PGM + YAML), [`Costmap`] (distance field,
//!   inflation by robot radius + clearance), [`Landmarks`] (the robot's `landmarks.json`).
//! - Motion: [`plan`] (A* + line-of-sight smoothing), [`PathFollower`] (holonomic pursuit within
//!   the speed limits), [`safety::check`] (LiDAR stop), [`ScanMatcher`] (odometry + scan matching).
//! - Backends behind [`RobotBackend`]: [`SimBackend`] (default; seeded, faster than real time)
//!   and [`HardwareBackend`] (the serial boards).
//! - [`Patrol`]: rounds over the landmarks with fall detection, confirmation, docking, and typed
//!   [`RoundOutcome`]s; [`alerts_for`] turns those that need a human into alerts.

pub mod alerts;
pub mod backend;
pub mod battery;
pub mod costmap;
pub mod follower;
pub mod hardware;
pub mod images;
pub mod landmarks;
pub mod localize;
pub mod map;
pub mod mission;
pub mod perception;
pub mod planner;
pub mod safety;
pub mod sim;
pub mod world;

pub use alerts::alerts_for;
pub use backend::{BackendError, Frame, RobotBackend};
pub use battery::{Battery, BatteryConfig};
pub use costmap::Costmap;
pub use follower::{FollowCommand, FollowerConfig, PathFollower, wrap_angle};
pub use hardware::{HardwareBackend, HardwareConfig};
pub use images::ImageBank;
pub use landmarks::{BatteryThresholds, LandmarkError, Landmarks, PersonSpec, PersonState, QuatPose, people_from_json};
pub use localize::{MatcherConfig, ScanMatcher};
pub use map::{Cell, MapError, MapYaml, OccupancyGrid};
pub use mission::{FrameRecord, MissionConfig, MissionError, Patrol, RoundOutcome, RoundReport, Visit};
pub use perception::{FallDetector, FrameReading, Viewpoint};
pub use planner::{PlanError, PlannerConfig, plan};
pub use safety::{SafetyConfig, SafetyVerdict};
pub use sim::{SimBackend, SimConfig};
pub use world::World;
