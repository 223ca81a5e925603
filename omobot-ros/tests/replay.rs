//! `omobot replay` on a bag written by python3-rosbag: the localisation corrects the pose against
//! the bag's map with its scans, and the fall detector judges its Image and CompressedImage frames.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use omobot_drive::Pose2;
use omobot_vision::FallDetector;

#[test]
fn a_bag_written_by_rosbag_is_replayed() {
    if !common::rosbag_python() {
        return;
    }
    let mut detector = FallDetector::builder().build().unwrap();
    let photo = common::fall_photo(&mut detector);
    let image = omobot_vision::load_rgb(&photo).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let raw = tmp.path().join("photo.rgb");
    std::fs::write(&raw, image.as_raw()).unwrap();
    let bag = tmp.path().join("python.bag");
    let scans = 12;
    let mut write = std::process::Command::new(common::PYTHON);
    write
        .arg(common::script("write_bag.py"))
        .arg(&bag)
        .arg(&raw)
        .args([image.width().to_string(), image.height().to_string()])
        .arg(&photo)
        .arg(scans.to_string());
    common::run_bounded(write, Duration::from_secs(120));

    // Start 0.1 m and 0.05 rad off the true pose (2, 2, 0): the scans pull the estimate back.
    let start = Pose2::new(2.08, 1.93, 0.05);
    let mut events = Vec::new();
    let summary = omobot_ros::replay_bag(&bag, start, Some(&mut detector), |e| events.push(e.clone())).unwrap();
    assert!(summary.had_map);
    assert_eq!(summary.scans, scans);
    assert_eq!(summary.odometry, scans);
    assert_eq!(summary.frames, 2);
    assert_eq!(summary.messages, 1 + 3 * scans + 2);
    assert_eq!(summary.falls, 2, "{events:?}");
    assert!(events.iter().all(|e| e.event == "fall" && e.frame_id == "camera"));
    assert!(summary.localised >= scans / 2, "{summary:?}");
    let err_m = (summary.pose.x_m - 2.0).hypot(summary.pose.y_m - 2.0);
    assert!(err_m < 0.04, "pose {:?} is {err_m} m from the truth", summary.pose);
    assert!(summary.pose.theta_rad.abs() < 0.03, "{:?}", summary.pose);
}
