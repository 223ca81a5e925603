//! The patrol mission as a ROS robot, against Debian's ROS 1: one round of the built-in home on
//! the fast-forwarded simulator (the same mission, settings and world as `omobot patrol`, the
//! real pose model judging the camera's frames) publishes its round events to a rospy
//! subscriber on `roscore` at 127.0.0.1, and python3-rosbag reads the round's bag with every
//! topic, its type and a count matching what the node published; `omobot replay`'s reader
//! localises on the recorded scans against the recorded map. Alerts are never only events: a
//! round with a fallen person (real fall photos) keeps its fall alert in the outbox and delivers
//! it as an `.eml` with the decisive frame before rospy hears the event that says so, and a round
//! that finds nobody delivers its alert to a real SMTP server (aiosmtpd).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

mod common;
#[path = "../../omobot-alert/tests/support/mod.rs"]
mod smtp;

use std::io::{BufRead, BufReader, Lines};
use std::process::{Child, ChildStdout, Stdio};
use std::time::Duration;

use omobot_alert::{AlertKind, CourierEvent, Store};
use omobot_drive::Pose2;
use omobot_eval::{ClassMap, Dataset};
use omobot_patrol::{AlertSection, DetectorOptions, ImageBank, PersonSpec, PersonState, RunnerConfig, World};
use omobot_ros::{BagReader, FallEvent, MissionNode, MissionNodeConfig, MissionSummary, RobotSetup, replay_bag};
use omobot_vision::{ClassifierKind, Pov};

/// A rospy subscriber on the events, ready (subscribed) when this returns; it prints the events
/// it got as one JSON list once a round ends.
fn listen(core: &common::RosCore) -> (Child, Lines<BufReader<ChildStdout>>) {
    let mut listener = core
        .command(common::PYTHON)
        .arg(common::script("collect_events.py"))
        .arg("600")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(listener.stdout.take().unwrap()).lines();
    assert_eq!(lines.next().unwrap().unwrap(), "ready");
    std::thread::sleep(Duration::from_millis(500));
    (listener, lines)
}

/// Runs `node` to its end; the summary, the events it published, and those rospy heard.
fn run_heard<B: omobot_patrol::RobotBackend + Send + 'static>(
    core: &common::RosCore,
    node: MissionNode<B>,
) -> (MissionSummary, Vec<FallEvent>, Vec<serde_json::Value>) {
    let (mut listener, mut lines) = listen(core);
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let mut seen = Vec::new();
    let summary = rt.block_on(node.run(std::future::pending::<()>(), |e| seen.push(e.clone()))).unwrap();
    let heard: serde_json::Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
    let _ = listener.wait();
    (summary, seen, heard.as_array().unwrap().clone())
}

#[test]
fn one_patrol_round_is_published_and_written_as_a_bag() {
    if !common::ros_tools() {
        return;
    }
    let core = common::RosCore::start();
    let dir = tempfile::tempdir().unwrap();
    let world = World::builtin_home();
    let setup = RobotSetup::new(&RunnerConfig::default(), &world).unwrap();
    let photo = common::root().join("assets/images/bus.jpg");
    let images = ImageBank { upright: vec![photo], fallen: Vec::new() };
    let backend = setup.sim_backend(world.clone(), images, 1, 0.9).unwrap();
    let detector = DetectorOptions {
        model: Some(common::root().join("models/yolo11n-pose-dynamic.onnx")),
        pov: Pov::Robot,
        ..DetectorOptions::default()
    }
    .build(setup.camera.clone())
    .unwrap();
    let bag_dir = dir.path().join("bags");
    let config = MissionNodeConfig {
        bag_dir: Some(bag_dir.clone()),
        pace: None,
        out_dir: dir.path().join("out"),
        fallback_outbox: Some(dir.path().join("fallback")),
        ..MissionNodeConfig::new(&core.uri)
    };
    let node =
        MissionNode::new(config, backend, world.map.clone(), world.landmarks.clone(), setup.mission.clone(), setup.start, Some(detector));

    // A rospy subscriber on the events, ready before the node starts.
    let (summary, seen, heard) = run_heard(&core, node);

    // The mission ran one whole round, as `omobot patrol` does.
    assert_eq!((summary.completed, summary.stopped, summary.reports.len()), (1, false, 1));
    let report = &summary.reports[0];
    assert!(summary.steps > 100 && summary.scans > 10, "{summary:?}");
    assert!(summary.frames > 0 && summary.judged > 0, "the camera's frames were judged: {summary:?}");
    let names: Vec<&str> = seen.iter().map(|e| e.event.as_str()).collect();
    assert_eq!(names.first(), Some(&"round_start"));
    assert_eq!(names.last(), Some(&"round_end"));
    let end = seen.last().unwrap();
    assert_eq!(end.round, Some(1));
    assert_eq!(end.detail.as_ref().unwrap()["outcome"], report.outcome.name());

    // Whatever the round raised went through the outbox and was delivered as .eml files.
    assert_eq!(summary.raised.len() as u64, summary.alerts, "{:?}", summary.raised);
    assert!(summary.raised.iter().all(|(_, r)| r.as_ref().is_ok_and(|r| !r.is_degraded())), "{:?}", summary.raised);
    assert!(summary.shutdown.unsaved.is_empty() && summary.shutdown.kept.is_empty(), "{:?}", summary.shutdown);
    let emails = std::fs::read_dir(dir.path().join("out/alerts")).map_or(0, Iterator::count);
    assert_eq!(emails as u64, summary.alerts);

    // rospy heard the round end with its outcome (the round start may come before it connects).
    let heard_end = heard.iter().find(|e| e["event"] == "round_end").expect("rospy got the round_end event");
    assert_eq!(heard_end["detail"]["outcome"], report.outcome.name());
    assert_eq!(heard_end["round"], 1);

    // python3-rosbag reads the round's bag: every topic, its type, the counts published.
    assert_eq!(summary.bags.len(), 1);
    let bag_path = &summary.bags[0].path;
    assert_eq!(bag_path, &bag_dir.join("round-1.bag"));
    let mut read = std::process::Command::new(common::PYTHON);
    read.arg(common::script("bag_summary.py")).arg(bag_path);
    let bag: serde_json::Value = serde_json::from_str(common::run_bounded(read, Duration::from_secs(300)).trim()).unwrap();
    let expect = [
        ("/map", "nav_msgs/OccupancyGrid", 1),
        ("/scan", "sensor_msgs/LaserScan", summary.scans),
        ("/odom", "nav_msgs/Odometry", summary.steps),
        ("/tf", "tf2_msgs/TFMessage", summary.steps),
        ("/camera/image_raw", "sensor_msgs/Image", summary.frames),
        ("/omobot/image_annotated", "sensor_msgs/Image", summary.judged),
        ("/omobot/events", "std_msgs/String", seen.len() as u64),
    ];
    for (topic, type_name, count) in expect {
        assert!(count > 0, "{topic}");
        assert_eq!(bag[topic]["type"], type_name, "{topic}: {bag}");
        assert_eq!(bag[topic]["count"], count, "{topic}");
        assert_eq!(bag[topic]["decoded"], count, "{topic}");
    }
    assert_eq!(bag["/map"]["width"], world.map.width);
    assert_eq!(bag["/scan"]["ranges"].as_array().unwrap().len(), 450);
    assert_eq!(bag["/camera/image_raw"]["encoding"], "rgb8");
    let events = bag["/omobot/events"]["events"].as_array().unwrap();
    assert_eq!(events.first().unwrap(), "round_start");
    assert_eq!(events.last().unwrap(), "round_end");
    assert_eq!(summary.bags[0].messages, bag.as_object().unwrap().values().map(|t| t["count"].as_u64().unwrap()).sum::<u64>());

    // The replay reader localises on the round's scans against the bag's map, from the dock.
    let replayed = replay_bag(bag_path, setup.start, None, |_| {}).unwrap();
    assert!(replayed.had_map);
    assert_eq!(replayed.scans, summary.scans);
    assert!(replayed.localised > 0, "{replayed:?}");
    let (end_x, end_y) = (replayed.pose.x_m - summary.pose.x_m, replayed.pose.y_m - summary.pose.y_m);
    assert!(end_x.hypot(end_y) < 0.5, "replay ends at {:?}, the node at {:?}", replayed.pose, summary.pose);

    // What the node publishes is the mission's own estimate (no second localisation): each judged
    // frame's event carries the pose the round logged for that frame, and `/tf` `map` → `odom`
    // chained with `/odom` gives it too, up to the quaternions' rounding.
    let judged: Vec<&FallEvent> = seen.iter().filter(|e| e.frame_id == omobot_ros::frames::CAMERA).collect();
    assert_eq!((judged.len(), report.frames.len()), (summary.judged as usize, summary.judged as usize));
    for (event, frame) in judged.iter().zip(&report.frames) {
        assert_eq!(event.pose, Some([frame.pose.0, frame.pose.1, frame.pose.2]), "{frame:?}");
    }
    let published = published_poses_at_judged_frames(bag_path);
    assert_eq!(published.len(), judged.len());
    for (p, event) in published.iter().zip(&judged) {
        let e = event.pose.unwrap();
        let d_theta = omobot_core::wrap_to_pi(p.theta_rad - e[2]).abs();
        assert!((p.x_m - e[0]).hypot(p.y_m - e[1]) < 1e-6 && d_theta < 1e-6, "/tf says {p:?}, the mission {e:?}");
    }
}

/// `a ∘ b` for planar poses.
fn compose(a: &Pose2, b: &Pose2) -> Pose2 {
    let (s, c) = a.theta_rad.sin_cos();
    Pose2::new(a.x_m + c * b.x_m - s * b.y_m, a.y_m + s * b.x_m + c * b.y_m, a.theta_rad + b.theta_rad)
}

/// `T_map_base` as the bag's `/tf` (`map` → `odom`) and `/odom` give it when each judged frame's
/// event was published.
fn published_poses_at_judged_frames(bag: &std::path::Path) -> Vec<Pose2> {
    use omobot_ros::msgs::{nav_msgs, std_msgs, tf2_msgs};
    use roslibrust::RosMessageType;

    let planar = |t: &omobot_ros::msgs::geometry_msgs::Transform| {
        Pose2::new(t.translation.x, t.translation.y, omobot_ros::quaternion_yaw(&t.rotation))
    };
    let mut reader = BagReader::open(bag).unwrap();
    let (mut map_odom, mut odom) = (None, None);
    let mut poses = Vec::new();
    while let Some(message) = reader.next_message().unwrap() {
        let type_name = message.connection.type_name.as_str();
        if type_name == tf2_msgs::TFMessage::DESCRIPTION.ros_type_name {
            let tf = message.decode::<tf2_msgs::TFMessage>().unwrap();
            let t = tf
                .transforms
                .iter()
                .find(|t| t.header.frame_id == omobot_ros::frames::MAP && t.child_frame_id == omobot_ros::frames::ODOM)
                .expect("map → odom");
            map_odom = Some(planar(&t.transform));
        } else if type_name == nav_msgs::Odometry::DESCRIPTION.ros_type_name {
            let p = message.decode::<nav_msgs::Odometry>().unwrap().pose.pose;
            odom = Some(Pose2::new(p.position.x, p.position.y, omobot_ros::quaternion_yaw(&p.orientation)));
        } else if type_name == std_msgs::String::DESCRIPTION.ros_type_name {
            let event: FallEvent = serde_json::from_str(&message.decode::<std_msgs::String>().unwrap().data).unwrap();
            if event.frame_id == omobot_ros::frames::CAMERA {
                poses.push(compose(&map_odom.unwrap(), &odom.unwrap()));
            }
        }
    }
    poses
}

#[test]
fn a_fall_alert_is_kept_in_the_outbox_and_delivered_before_its_event_is_published() {
    if !common::ros_tools() {
        return;
    }
    let Some(data) = common::workspace::data_dir() else {
        common::workspace::require(false, "the shared data folder (fall photos)");
        return;
    };
    // The built-in home with its resident fallen in the living room, real fall photos (as
    // omobot-patrol's tests/patrol.rs makes a fall round).
    let dataset = Dataset::open(&data.join("falls/kaggle"), None, ClassMap::default()).unwrap();
    let images = ImageBank::from_labelled(dataset.samples.into_iter().map(|s| (s.path, s.fallen)));
    let mut world = World::builtin_home();
    world.people = vec![PersonSpec { name: "resident".into(), x: 3.2, y: 1.2, state: PersonState::Fallen }];
    let setup = RobotSetup::new(&RunnerConfig::default(), &world).unwrap();
    let backend = setup.sim_backend(world.clone(), images, 3, 0.9).unwrap();
    let detector = DetectorOptions {
        model: Some(common::root().join("models/yolo11n-pose-dynamic.onnx")),
        classifier: ClassifierKind::Rules,
        pov: Pov::Human,
        ..DetectorOptions::default()
    }
    .build(setup.camera.clone())
    .unwrap();
    let core = common::RosCore::start();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let config = MissionNodeConfig {
        pace: None,
        alerts: AlertSection { to: vec!["responder@example.org".into()], smtp_url: None },
        out_dir: out.clone(),
        fallback_outbox: Some(dir.path().join("fallback")),
        ..MissionNodeConfig::new(&core.uri)
    };
    let node =
        MissionNode::new(config, backend, world.map.clone(), world.landmarks.clone(), setup.mission.clone(), setup.start, Some(detector));
    let (summary, seen, heard) = run_heard(&core, node);
    let report = &summary.reports[0];
    assert_eq!(report.outcome.name(), "person_fallen", "{:?}", report.events);

    // The fall alert was stored in the outbox the moment it was confirmed, before its event.
    let (alert, raised) = summary.raised.iter().find(|(a, _)| a.kind == AlertKind::Fall).expect("the fall alert was raised");
    let raised = raised.as_ref().unwrap();
    assert!(matches!(&raised.store, Store::Outbox(dir) if dir == &out.join("outbox")), "{raised:?}");
    assert_eq!(report.fall_alert.as_ref().map(|a| a.id.as_str()), Some(alert.id.as_str()));
    assert!(report.fall_alert_raised.as_deref().unwrap().starts_with("queued as"), "{:?}", report.fall_alert_raised);
    // The eml sink delivered it, the decisive frame attached; nothing is left or lost.
    assert!(
        summary
            .deliveries
            .iter()
            .chain(&summary.shutdown.events)
            .any(|e| matches!(e, CourierEvent::Delivered { id, .. } if id == &alert.id))
    );
    let emails: Vec<_> = std::fs::read_dir(out.join("alerts")).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(emails.len(), 1, "{emails:?}");
    let eml = std::fs::read_to_string(&emails[0]).unwrap();
    assert!(eml.contains("responder@example.org") && eml.contains("image/png"), "{eml}");
    assert!(summary.shutdown.unsaved.is_empty() && summary.shutdown.kept.is_empty(), "{:?}", summary.shutdown);

    // And it was published, saying the outbox kept it, under its id.
    let published = seen.iter().find(|e| e.event == "fall_alert").expect("a fall_alert event");
    let detail = published.detail.as_ref().unwrap();
    assert_eq!((detail["id"].as_str(), detail["outbox_id"].as_str()), (Some(alert.id.as_str()), Some(alert.id.as_str())));
    assert_eq!((detail["kept"].as_bool(), detail["store"].as_str()), (Some(true), Some("outbox")), "{detail}");
    let heard_fall = heard.iter().find(|e| e["event"] == "fall_alert").expect("rospy got the fall_alert event");
    assert_eq!(heard_fall["detail"]["id"], alert.id.as_str());
    assert_eq!(heard_fall["detail"]["kept"], true);

    // Regression: no bag folder was given, yet every event (the judged frames', the fall alert's)
    // carries the round, as it is announced, not as the round's bag names it.
    assert!(seen.iter().any(|e| e.event == "fall"), "a frame was judged fallen: {seen:?}");
    let unnumbered: Vec<&FallEvent> = seen.iter().filter(|e| e.round != Some(1)).collect();
    assert!(unnumbered.is_empty(), "events without round 1: {unnumbered:?}");
    assert_eq!(heard_fall["round"], 1);
}

#[test]
fn a_round_that_finds_nobody_delivers_its_alert_to_a_real_smtp_server_and_publishes_it() {
    if !common::ros_tools() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mail = dir.path().join("mail");
    std::fs::create_dir_all(&mail).unwrap();
    let port = smtp::free_port();
    let Some(_server) = smtp::start_smtp(port, &mail, &[]) else { return };
    let core = common::RosCore::start();
    let world = World::builtin_home();
    let setup = RobotSetup::new(&RunnerConfig::default(), &world).unwrap();
    let photo = common::root().join("assets/images/bus.jpg");
    let backend = setup.sim_backend(world.clone(), ImageBank { upright: vec![photo], fallen: Vec::new() }, 1, 0.9).unwrap();
    let out = dir.path().join("out");
    let config = MissionNodeConfig {
        pace: None,
        order: vec!["kitchen".into()],
        alerts: AlertSection { to: vec!["responder@example.org".into()], smtp_url: Some(format!("smtp://127.0.0.1:{port}")) },
        out_dir: out.clone(),
        fallback_outbox: Some(dir.path().join("fallback")),
        ..MissionNodeConfig::new(&core.uri)
    };
    // No detector: nobody can be seen, so the round ends "person not found".
    let node = MissionNode::new(config, backend, world.map.clone(), world.landmarks.clone(), setup.mission.clone(), setup.start, None);
    let (summary, seen, heard) = run_heard(&core, node);
    assert_eq!(summary.reports[0].outcome.name(), "person_not_found");
    let [(alert, raised)] = summary.raised.as_slice() else { panic!("{:?}", summary.raised) };
    assert_eq!(alert.kind, AlertKind::PersonNotFound);
    assert!(!raised.as_ref().unwrap().is_degraded());
    let delivered: Vec<_> = summary.deliveries.iter().chain(&summary.shutdown.events).collect();
    assert!(
        delivered.iter().any(|e| matches!(e, CourierEvent::Delivered { id, via } if id == &alert.id && via.contains("smtp"))),
        "{delivered:?}"
    );
    assert!(summary.shutdown.kept.is_empty() && summary.shutdown.unsaved.is_empty(), "{:?}", summary.shutdown);
    let mails: Vec<_> = std::fs::read_dir(&mail).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(mails.len(), 1, "{mails:?}");
    assert!(std::fs::read_to_string(&mails[0]).unwrap().contains("responder@example.org"));
    // The event was published after the outbox took it.
    let event = seen.iter().find(|e| e.event == "alert").expect("an alert event");
    assert_eq!(event.detail.as_ref().unwrap()["id"], alert.id.as_str());
    assert_eq!(event.detail.as_ref().unwrap()["kept"], true);
    assert!(heard.iter().any(|e| e["event"] == "alert" && e["detail"]["id"] == alert.id.as_str()), "{heard:?}");
}

#[test]
fn a_stop_after_a_round_shuts_the_courier_down_with_the_undelivered_alert_kept_in_the_outbox() {
    if !common::ros_tools() {
        return;
    }
    let core = common::RosCore::start();
    let dir = tempfile::tempdir().unwrap();
    let world = World::builtin_home();
    let setup = RobotSetup::new(&RunnerConfig::default(), &world).unwrap();
    let photo = common::root().join("assets/images/bus.jpg");
    let backend = setup.sim_backend(world.clone(), ImageBank { upright: vec![photo], fallen: Vec::new() }, 1, 0.9).unwrap();
    let out = dir.path().join("out");
    let config = MissionNodeConfig {
        pace: None,
        rounds: 2,
        every_s: Some(3600.0),
        order: vec!["kitchen".into()],
        // Nobody listens there: the alert cannot be delivered and must stay in the outbox.
        alerts: AlertSection {
            to: vec!["responder@example.org".into()],
            smtp_url: Some(format!("smtp://127.0.0.1:{}", smtp::free_port())),
        },
        out_dir: out.clone(),
        fallback_outbox: Some(dir.path().join("fallback")),
        alert_grace_s: 1.0,
        ..MissionNodeConfig::new(&core.uri)
    };
    let node = MissionNode::new(config, backend, world.map.clone(), world.landmarks.clone(), setup.mission.clone(), setup.start, None);
    // Ctrl-C once the first round has ended (the robot then waits for the next one).
    let round_over = std::sync::Arc::new(tokio::sync::Notify::new());
    let notify = std::sync::Arc::clone(&round_over);
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let mut seen = Vec::new();
    let on_event = |e: &FallEvent| {
        if e.event == "round_end" {
            notify.notify_one();
        }
        seen.push(e.clone());
    };
    let summary = rt.block_on(node.run(round_over.notified(), on_event)).unwrap();
    assert!(summary.stopped && summary.completed == 1, "{summary:?}");
    let [(alert, raised)] = summary.raised.as_slice() else { panic!("{:?}", summary.raised) };
    assert_eq!(alert.kind, AlertKind::PersonNotFound);
    assert!(matches!(&raised.as_ref().unwrap().store, Store::Outbox(d) if d == &out.join("outbox")));
    let event = seen.iter().find(|e| e.event == "alert").expect("the alert event");
    assert_eq!(event.detail.as_ref().unwrap()["kept"], true);
    // The courier was shut down after the stop: the alert is kept, not lost, not delivered.
    assert!(summary.shutdown.unsaved.is_empty(), "{:?}", summary.shutdown);
    assert!(summary.shutdown.kept.iter().any(|(d, id)| d == &out.join("outbox") && id == &alert.id), "{:?}", summary.shutdown);
    assert!(!summary.deliveries.iter().chain(&summary.shutdown.events).any(|e| matches!(e, CourierEvent::Delivered { .. })));
    assert!(std::fs::read_dir(out.join("outbox")).unwrap().any(|e| e.unwrap().file_name().to_string_lossy().contains(&alert.id)));
}
