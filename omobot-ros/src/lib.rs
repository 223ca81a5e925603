//! omobot on a ROS 1 graph: a native TCPROS node (pure-Rust roslibrust, no ROS installation
//! needed to build), the conversions between ROS messages and omobot's types, and ROS bag 2.0
//! files (written and read back). [`MissionNode`] runs the patrol mission (simulator or
//! hardware) as a ROS robot and writes each round as a bag; [`SimNode`] publishes a backend
//! standing still or driven by `/cmd_vel`; [`DetectorNode`] judges another robot's camera.
//!
//! Topics, frames and message types are listed in the workspace README ("ROS 1").

pub mod bag;
pub mod convert;
pub mod error;
pub mod latest;
pub mod localise;
pub mod mission;
pub mod msgs;
pub mod node;
pub mod replay;
pub mod setup;

pub use bag::{BagMessage, BagReader, BagWriter, Connection, MAX_BAG_BYTES, MAX_BAG_RECORDS, MAX_RECORD_BYTES};
pub use convert::{
    MAX_GRID_CELLS, MAX_IMAGE_PIXELS, MAX_SCAN_RAYS, compressed_to_rgb, grid_from_ros, grid_to_ros, image_into_rgb, image_to_rgb, odometry,
    quaternion_yaw, rgb_into_image, rgb_to_image, scan_from_ros, scan_to_ros, seconds_of, stamp_of, transform, twist_from_ros,
    yaw_quaternion,
};
pub use error::{RosError, WireError};
pub use latest::Latest;
pub use localise::Localiser;
pub use mission::{MissionNode, MissionNodeConfig, MissionSummary, RoundBag};
pub use node::{DetectorNode, DetectorNodeConfig, FallEvent, SimNode, SimNodeConfig, SimSummary, frames, topics};
pub use replay::{ReplaySummary, replay_bag};
pub use setup::RobotSetup;
