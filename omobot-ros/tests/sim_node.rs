//! The simulator as a ROS robot, against Debian's ROS 1: `roscore` on 127.0.0.1, `rostopic echo
//! -n 1 /scan` decodes the simulator's LaserScan, a rospy node receives the latched `/map`,
//! `/odom` and `/tf`, and python3-rosbag reads the bag the node recorded with the right types and
//! message counts.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use omobot_drive::Pose2;
use omobot_patrol::{ImageBank, SimBackend, SimConfig, World};
use omobot_ros::msgs::sensor_msgs;
use omobot_ros::{BagReader, SimNode, SimNodeConfig};

/// The ranges of `rostopic echo`'s YAML (`ranges: [a, b, nan, …]`).
fn echoed_ranges(yaml: &str) -> Vec<f64> {
    let line = yaml.lines().find(|l| l.starts_with("ranges: [")).expect("a ranges line");
    let inner = line.trim_start_matches("ranges: [").trim_end_matches(']');
    inner.split(',').map(|v| v.trim().parse::<f64>().unwrap_or(f64::NAN)).collect()
}

#[test]
fn ros_tools_see_the_simulated_robot_and_read_its_bag() {
    if !common::ros_tools() {
        return;
    }
    let core = common::RosCore::start();
    let dir = tempfile::tempdir().unwrap();
    let bag_path = dir.path().join("round.bag");
    let world = World::builtin_home();
    let start = world.landmarks.dock.or(world.landmarks.home).map_or(Pose2::default(), |q| q.pose());
    let map = world.map.clone();
    let photo = common::root().join("assets/images/bus.jpg");
    let images = ImageBank { upright: vec![photo.clone()], fallen: vec![photo] };
    let backend = SimBackend::new(world, images, SimConfig::omobot(1, start, 0.9).unwrap()).unwrap();
    let config = SimNodeConfig { bag: Some(bag_path.clone()), start, rate_hz: 10.0, ..SimNodeConfig::new(&core.uri) };
    let mut node = SimNode::new(config, backend, map.clone(), None);

    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let handle = rt.spawn(async move {
        let summary = node
            .run(
                async {
                    let _ = stop_rx.await;
                },
                |_| {},
            )
            .await;
        (summary, node)
    });

    let mut echo = core.command("rostopic");
    echo.args(["echo", "-n", "1", "/scan"]);
    let yaml = common::run_bounded(echo, Duration::from_secs(60));
    let mut check = core.command(common::PYTHON);
    check.arg(common::script("check_graph.py")).arg("30");
    let graph: serde_json::Value = serde_json::from_str(common::run_bounded(check, Duration::from_secs(60)).trim()).unwrap();

    stop_tx.send(()).unwrap();
    let (summary, _node) = rt.block_on(handle).unwrap();
    let summary = summary.unwrap();

    // rostopic decoded a LaserScan of the simulator's 450 beams, in the laser frame.
    assert!(yaml.contains("frame_id: \"laser\""), "{yaml}");
    let echoed = echoed_ranges(&yaml);
    assert_eq!(echoed.len(), 450);
    // … with the ranges the simulator produced: one of the recorded scans matches it exactly
    // (to f32 precision).
    let mut reader = BagReader::open(&bag_path).unwrap();
    let mut best = f64::INFINITY;
    while let Some(m) = reader.next_message().unwrap() {
        if m.connection.topic == "/scan" {
            let scan: sensor_msgs::LaserScan = m.decode().unwrap();
            let diff = scan
                .ranges
                .iter()
                .zip(&echoed)
                .map(|(a, b)| if a.is_nan() && b.is_nan() { 0.0 } else { (f64::from(*a) - b).abs() })
                .fold(0.0, f64::max);
            best = best.min(diff);
        }
    }
    assert!(best < 1e-4, "no recorded scan matches the echoed one (max difference {best} m)");
    let finite = echoed.iter().filter(|r| r.is_finite()).count();
    assert!(finite > 200, "only {finite} finite ranges in the home");

    // rospy got the latched map, the odometry and the transforms.
    assert_eq!(graph["map"]["width"], map.width);
    assert_eq!(graph["map"]["height"], map.height);
    assert_eq!(graph["map"]["frame"], "map");
    let occupied = map.cells.iter().filter(|c| **c == omobot_patrol::Cell::Occupied).count();
    assert_eq!(graph["map"]["occupied"], occupied);
    assert_eq!(graph["odom"]["frame"], "odom");
    assert_eq!(graph["odom"]["child"], "base_link");
    let pairs: Vec<(String, String)> =
        graph["tf"].as_array().unwrap().iter().map(|p| (p[0].as_str().unwrap().to_string(), p[1].as_str().unwrap().to_string())).collect();
    for (parent, child) in [("map", "odom"), ("odom", "base_link"), ("base_link", "laser"), ("base_link", "camera")] {
        assert!(pairs.contains(&(parent.to_string(), child.to_string())), "{pairs:?}");
    }

    // python3-rosbag reads omobot's bag: every topic with its type and count.
    let mut read = std::process::Command::new(common::PYTHON);
    read.arg(common::script("bag_summary.py")).arg(&bag_path);
    let bag: serde_json::Value = serde_json::from_str(common::run_bounded(read, Duration::from_secs(120)).trim()).unwrap();
    let expect = [
        ("/map", "nav_msgs/OccupancyGrid", 1),
        ("/scan", "sensor_msgs/LaserScan", summary.scans),
        ("/odom", "nav_msgs/Odometry", summary.steps),
        ("/tf", "tf2_msgs/TFMessage", summary.steps),
        ("/omobot/events", "std_msgs/String", 2),
    ];
    for (topic, type_name, count) in expect {
        assert_eq!(bag[topic]["type"], type_name, "{topic}: {bag}");
        assert_eq!(bag[topic]["count"], count, "{topic}");
        assert_eq!(bag[topic]["decoded"], count, "{topic}");
    }
    if summary.frames > 0 {
        assert_eq!(bag["/camera/image_raw"]["count"], summary.frames);
        assert_eq!(bag["/camera/image_raw"]["encoding"], "rgb8");
    }
    assert!(summary.scans >= 5, "{summary:?}");
    assert_eq!(bag["/scan"]["ranges"].as_array().unwrap().len(), 450);
    assert_eq!(bag["/map"]["width"], map.width);
    assert_eq!(bag["/omobot/events"]["events"], serde_json::json!(["round_start", "round_end"]));
    assert_eq!(summary.bag_messages, reader_count(&bag));
}

/// Messages in the bag, by python3-rosbag's count.
fn reader_count(bag: &serde_json::Value) -> u64 {
    bag.as_object().unwrap().values().map(|t| t["count"].as_u64().unwrap()).sum()
}
