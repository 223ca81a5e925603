//! What the docking tests share: the robot's calibration (`camera_0.yaml` in the shared data
//! folder, read at run time) and the committed background photo.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

#[path = "../../tests/common/mod.rs"]
pub mod common;

use image::RgbImage;
use omobot_core::PinholeCamera;

/// The robot's camera calibration, or `None` (skipping outside CI) without the shared data.
pub fn camera_0() -> Option<PinholeCamera> {
    let path = common::data_dir().map(|d| d.join("omobot_js/config/camera_0.yaml")).filter(|p| p.is_file());
    if !common::require(path.is_some(), "camera_0.yaml in the shared data folder (OMOBOT_DATA or ../shared/data)") {
        return None;
    }
    let text = omobot_core::read_bounded_text(&path?, omobot_core::MAX_CONFIG_FILE_BYTES).unwrap();
    Some(PinholeCamera::from_ros_yaml(&text).unwrap())
}

/// The committed photo behind the marker.
pub fn bus() -> RgbImage {
    image::open(common::root().join("assets/images/bus.jpg")).unwrap().to_rgb8()
}
