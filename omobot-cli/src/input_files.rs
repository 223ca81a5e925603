//! Input files shared by several commands (LiDAR scans, camera calibrations, annotation files),
//! read through `omobot_core::read_bounded_text`: regular files only, with a size bound that the
//! error states.

use std::path::Path;

use anyhow::Context;
use omobot_core::{LaserScan, MAX_CONFIG_FILE_BYTES, PinholeCamera, read_bounded_text};

/// A whole text file of at most `max_bytes`; `what` names it in the error.
pub fn read_text(path: &Path, what: &str, max_bytes: u64) -> anyhow::Result<String> {
    read_bounded_text(path, max_bytes).with_context(|| format!("reading {what} {}", path.display()))
}

/// A scan or camera file: at most `omobot_core::MAX_CONFIG_FILE_BYTES` (4 MiB).
fn read_small(path: &Path, what: &str) -> anyhow::Result<String> {
    read_text(path, what, MAX_CONFIG_FILE_BYTES)
}

/// A JSON `LaserScan`.
pub fn load_scan(path: &Path) -> anyhow::Result<LaserScan> {
    serde_json::from_str(&read_small(path, "scan")?).with_context(|| format!("parsing scan {}", path.display()))
}

/// A ROS `camera_info` YAML calibration.
pub fn load_camera(path: &Path) -> anyhow::Result<PinholeCamera> {
    PinholeCamera::from_ros_yaml(&read_small(path, "camera")?).with_context(|| format!("camera {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn side_files_are_bounded_regular_files() {
        let dir = tempfile::tempdir().unwrap();
        let e = format!("{:#}", load_scan(dir.path()).unwrap_err());
        assert!(e.contains("reading scan") && e.contains("not a regular file (it is a directory)"), "{e}");
        let big = dir.path().join("camera.yaml");
        std::fs::File::create(&big).unwrap().set_len(MAX_CONFIG_FILE_BYTES + 1).unwrap();
        let e = format!("{:#}", load_camera(&big).unwrap_err());
        assert!(e.contains("reading camera") && e.contains("the bound is 4194304 bytes (4 MiB)"), "{e}");
    }
}
