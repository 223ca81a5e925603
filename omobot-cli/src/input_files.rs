//! Small input files shared by several commands (LiDAR scans, camera calibrations), read with a
//! size bound and refused when they are not regular files.

use std::path::Path;

use anyhow::{Context, bail};
use omobot_core::{LaserScan, PinholeCamera};

/// The most bytes a scan or camera file may have.
pub const MAX_SIDE_FILE_BYTES: u64 = 4 << 20;

fn read_small(path: &Path, what: &str) -> anyhow::Result<String> {
    let meta = std::fs::metadata(path).with_context(|| format!("reading {what} {}", path.display()))?;
    if !meta.is_file() || meta.len() > MAX_SIDE_FILE_BYTES {
        bail!("{what} {} is not a regular file of at most {} MiB", path.display(), MAX_SIDE_FILE_BYTES >> 20);
    }
    std::fs::read_to_string(path).with_context(|| format!("reading {what} {}", path.display()))
}

/// A JSON `LaserScan`.
pub fn load_scan(path: &Path) -> anyhow::Result<LaserScan> {
    serde_json::from_str(&read_small(path, "scan")?).with_context(|| format!("parsing scan {}", path.display()))
}

/// A ROS `camera_info` YAML calibration.
pub fn load_camera(path: &Path) -> anyhow::Result<PinholeCamera> {
    PinholeCamera::from_ros_yaml(&read_small(path, "camera")?).with_context(|| format!("camera {}", path.display()))
}
