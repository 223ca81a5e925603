//! The fall detector as a ROS node, against Debian's ROS 1: a rospy publisher sends a real fall
//! photo (Kaggle fall dataset of the shared data) as `sensor_msgs/Image` or
//! `sensor_msgs/CompressedImage`, and the fall event comes back on `/omobot/events`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use omobot_ros::{DetectorNode, DetectorNodeConfig, FallEvent};
use omobot_vision::FallDetector;

/// Runs the detector node on `topic` while `pub_image.py` publishes; returns the event rospy
/// received and the events the node reported.
fn round_trip(compressed: bool) -> (serde_json::Value, Vec<FallEvent>) {
    let mut detector = FallDetector::builder().build().unwrap();
    let photo = common::fall_photo(&mut detector);
    let core = common::RosCore::start();
    let dir = tempfile::tempdir().unwrap();
    let topic = if compressed { "/other_robot/camera/image_raw/compressed" } else { "/other_robot/camera/image_raw" };
    let config = DetectorNodeConfig { image_topic: topic.to_string(), compressed, ..DetectorNodeConfig::new(&core.uri) };
    let mut node = DetectorNode::new(config, detector);
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    // Stopped once rospy got its event (stopping after the first frame could drop the event
    // before rospy's connection took it).
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let handle = rt.spawn(async move {
        let mut events = Vec::new();
        let stop = async {
            let _ = stop_rx.await;
        };
        let frames = node.run(stop, |e| events.push(e.clone()), |e| panic!("{e}")).await;
        (frames, events)
    });
    let mut publisher = core.command(common::PYTHON);
    publisher.arg(common::script("pub_image.py"));
    if compressed {
        publisher.args(["compressed"]).arg(&photo).args([topic, "150"]);
    } else {
        let image = omobot_vision::load_rgb(&photo).unwrap();
        let raw = dir.path().join("photo.rgb");
        std::fs::write(&raw, image.as_raw()).unwrap();
        publisher.arg("raw").arg(&raw).args([image.width().to_string(), image.height().to_string(), topic.to_string(), "150".to_string()]);
    }
    let received = common::run_bounded(publisher, Duration::from_secs(180));
    stop_tx.send(()).unwrap();
    let (frames, events) = rt.block_on(async { tokio::time::timeout(Duration::from_secs(60), handle).await }).unwrap().unwrap();
    assert!(frames.unwrap() >= 1);
    (serde_json::from_str(received.trim()).unwrap(), events)
}

#[test]
fn a_fall_photo_sent_as_image_comes_back_as_a_fall_event() {
    if !common::ros_tools() {
        return;
    }
    let (event, events) = round_trip(false);
    assert_eq!(event["event"], "fall", "{event}");
    assert!(event["fallen"].as_u64().unwrap() >= 1);
    assert_eq!(event["frame_id"], "test_camera");
    assert!(events.iter().all(|e| e.event == "fall"), "{events:?}");
}

#[test]
fn a_fall_photo_sent_as_compressed_image_comes_back_as_a_fall_event() {
    if !common::ros_tools() {
        return;
    }
    let (event, _) = round_trip(true);
    assert_eq!(event["event"], "fall", "{event}");
    assert!(event["persons"].as_u64().unwrap() >= 1);
}
