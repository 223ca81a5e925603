//! The omobot ROS 1 nodes: [`DetectorNode`] (the fall detector on another robot's camera and
//! LiDAR topics) and [`SimNode`] (the simulator or the robot's boards published as a ROS robot:
//! `/scan`, `/odom`, `/tf`, latched `/map`, camera frames, fall events; optionally driven by
//! `/cmd_vel`).

use std::future::Future;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use image::RgbImage;
use omobot_core::LaserScan;
use omobot_drive::{BodyTwist, Pose2};
use omobot_patrol::{OccupancyGrid, RobotBackend};
use omobot_vision::{FallDetector, FrameDetection};
use roslibrust::ros1::{NodeHandle, Publisher};
use serde::{Deserialize, Serialize};
use tokio::sync::watch;

use crate::bag::BagWriter;
use crate::convert;
use crate::error::RosError;
use crate::latest::Latest;
use crate::msgs::{geometry_msgs, nav_msgs, sensor_msgs, std_msgs, tf2_msgs};

/// The topics omobot publishes and subscribes to by default.
pub mod topics {
    /// LiDAR scans (`sensor_msgs/LaserScan`, frame [`super::frames::LASER`]).
    pub const SCAN: &str = "/scan";
    /// Wheel odometry (`nav_msgs/Odometry`, `odom` → `base_link`).
    pub const ODOM: &str = "/odom";
    /// Transforms (`tf2_msgs/TFMessage`): `map` → `odom` → `base_link` → `laser`, `camera`.
    pub const TF: &str = "/tf";
    /// The map (`nav_msgs/OccupancyGrid`, latched, frame `map`).
    pub const MAP: &str = "/map";
    /// Velocity commands (`geometry_msgs/Twist`, body frame).
    pub const CMD_VEL: &str = "/cmd_vel";
    /// The robot's camera frames (`sensor_msgs/Image`, rgb8, frame `camera`).
    pub const CAMERA: &str = "/camera/image_raw";
    /// The camera frames with the detector's boxes, keypoints and verdicts (`sensor_msgs/Image`).
    pub const ANNOTATED: &str = "/omobot/image_annotated";
    /// Fall and round events (`std_msgs/String` holding one JSON [`super::FallEvent`]).
    pub const EVENTS: &str = "/omobot/events";
}

/// The TF frames omobot uses.
pub mod frames {
    /// The map frame.
    pub const MAP: &str = "map";
    /// The odometry frame.
    pub const ODOM: &str = "odom";
    /// The robot's body frame (x forward, y left, z up; on the floor).
    pub const BASE: &str = "base_link";
    /// The LiDAR frame.
    pub const LASER: &str = "laser";
    /// The camera frame (x forward, as the body; the camera 0.15 m above the floor).
    pub const CAMERA: &str = "camera";
}

/// Queue length of every publisher and subscriber.
const QUEUE: usize = 4;
/// Height of the LiDAR above the floor, metres.
const LASER_HEIGHT_M: f64 = 0.12;
/// Height of the camera above the floor, metres (the paper's 0.15 m).
const CAMERA_HEIGHT_M: f64 = 0.15;

/// One event on [`topics::EVENTS`] (as JSON in a `std_msgs/String`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FallEvent {
    /// `fall` (a person judged fallen), `clear` (persons, none fallen), `empty` (no person
    /// judged), `round_start` or `round_end`.
    pub event: String,
    /// Stamp of the frame (or of the round event), seconds since the epoch.
    pub t_s: f64,
    /// Frame of the picture (the camera's `frame_id`).
    pub frame_id: String,
    /// Persons detected.
    pub persons: usize,
    /// Persons judged fallen.
    pub fallen: usize,
    /// Best person score.
    pub best_score: f32,
    /// Robot pose when known (x, y metres, yaw radians): `T_map_base` of the mission node's
    /// localisation, `T_odom_base` of the simulator node.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<[f64; 3]>,
    /// The patrol round (mission node).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub round: Option<usize>,
    /// More about the event: a round's outcome (`round_end`), an alert (`fall_alert`, `alert`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detail: Option<serde_json::Value>,
}

impl FallEvent {
    /// The event of one detection.
    pub fn of_detection(detection: &FrameDetection, frame_id: &str, t_s: f64) -> Self {
        let event = match detection.verdict() {
            Some(true) => "fall",
            Some(false) => "clear",
            None => "empty",
        };
        Self {
            event: event.to_string(),
            t_s,
            frame_id: frame_id.to_string(),
            persons: detection.persons.len(),
            fallen: detection.fallen_count(),
            best_score: detection.best_score(),
            pose: None,
            round: None,
            detail: None,
        }
    }

    /// An event without a frame (`round_start`, `round_end`, `fall_alert`, `alert`).
    pub fn round(event: &str, t_s: f64) -> Self {
        Self {
            event: event.to_string(),
            t_s,
            frame_id: String::new(),
            persons: 0,
            fallen: 0,
            best_score: 0.0,
            pose: None,
            round: None,
            detail: None,
        }
    }

    /// The `std_msgs/String` of the event.
    pub fn to_msg(&self) -> Result<std_msgs::String, RosError> {
        Ok(std_msgs::String { data: serde_json::to_string(self).map_err(RosError::Json)? })
    }
}

/// Connects to the master.
pub(crate) async fn connect(master_uri: &str, name: &str) -> Result<NodeHandle, RosError> {
    NodeHandle::new(master_uri, name).await.map_err(|e| RosError::ros(format!("connecting to {master_uri} as {name}"), e))
}

/// Advertises a topic.
pub(crate) async fn advertise<T: roslibrust::RosMessageType>(
    nh: &NodeHandle,
    topic: &str,
    latching: bool,
) -> Result<Publisher<T>, RosError> {
    nh.advertise::<T>(topic, QUEUE, latching).await.map_err(|e| RosError::ros(format!("advertising {topic}"), e))
}

/// Publishes a message.
pub(crate) async fn publish<T: roslibrust::RosMessageType>(publisher: &Publisher<T>, topic: &str, msg: &T) -> Result<(), RosError> {
    publisher.publish(msg).await.map_err(|e| RosError::ros(format!("publishing on {topic}"), e))
}

/// A camera message as it arrived (decoded only once it is the one the detector judges).
enum RawFrame {
    Image(sensor_msgs::Image),
    Compressed(sensor_msgs::CompressedImage),
    Failed(RosError),
}

/// A decoded camera frame.
struct Received {
    image: RgbImage,
    frame_id: String,
    t_s: f64,
}

impl RawFrame {
    /// Decodes the frame (its pixels moved out of a packed rgb8 message, not copied).
    fn decode(self) -> Result<Received, RosError> {
        match self {
            Self::Image(mut m) => {
                let frame_id = std::mem::take(&mut m.header.frame_id);
                let t_s = convert::seconds_of(&m.header.stamp);
                Ok(Received { image: convert::image_into_rgb(m)?, frame_id, t_s })
            }
            Self::Compressed(m) => {
                let image = convert::compressed_to_rgb(&m)?;
                Ok(Received { image, t_s: convert::seconds_of(&m.header.stamp), frame_id: m.header.frame_id })
            }
            Self::Failed(e) => Err(e),
        }
    }
}

/// Subscribes to `topic` and keeps its newest message in `latest` (the detector takes and
/// decodes only that one; those it had no time for are dropped undecoded).
async fn forward_images(nh: &NodeHandle, topic: &str, compressed: bool, latest: Arc<Latest<RawFrame>>) -> Result<(), RosError> {
    let what = |e| RosError::ros(format!("subscribing to {topic}"), e);
    if compressed {
        let mut sub = nh.subscribe::<sensor_msgs::CompressedImage>(topic, QUEUE).await.map_err(what)?;
        tokio::spawn(async move {
            while let Some(msg) = sub.next().await {
                latest.put(match msg {
                    Ok(m) => RawFrame::Compressed(m),
                    Err(e) => RawFrame::Failed(RosError::ros("receiving a CompressedImage", e)),
                });
            }
        });
    } else {
        let mut sub = nh.subscribe::<sensor_msgs::Image>(topic, QUEUE).await.map_err(what)?;
        tokio::spawn(async move {
            while let Some(msg) = sub.next().await {
                latest.put(match msg {
                    Ok(m) => RawFrame::Image(m),
                    Err(e) => RawFrame::Failed(RosError::ros("receiving an Image", e)),
                });
            }
        });
    }
    Ok(())
}

/// Settings of a [`DetectorNode`].
#[derive(Debug, Clone)]
pub struct DetectorNodeConfig {
    /// The master (`http://127.0.0.1:11311`).
    pub master_uri: String,
    /// Node name (`/omobot_detector`).
    pub node_name: String,
    /// Camera topic.
    pub image_topic: String,
    /// The camera topic carries `sensor_msgs/CompressedImage` (else `sensor_msgs/Image`).
    pub compressed: bool,
    /// LaserScan topic giving the person-plane range for the human view (none: no scan).
    pub scan_topic: Option<String>,
    /// Events topic.
    pub events_topic: String,
    /// Annotated image topic.
    pub annotated_topic: String,
    /// Stop after this many frames (none: run until stopped).
    pub max_frames: Option<u64>,
}

impl DetectorNodeConfig {
    /// The defaults on `master_uri`: camera [`topics::CAMERA`], no scan, events and annotated
    /// frames on [`topics::EVENTS`] and [`topics::ANNOTATED`].
    pub fn new(master_uri: &str) -> Self {
        Self {
            master_uri: master_uri.to_string(),
            node_name: "/omobot_detector".to_string(),
            image_topic: topics::CAMERA.to_string(),
            compressed: false,
            scan_topic: None,
            events_topic: topics::EVENTS.to_string(),
            annotated_topic: topics::ANNOTATED.to_string(),
            max_frames: None,
        }
    }
}

/// The fall detector as a ROS node: camera frames (and scans) in, fall events and annotated
/// frames out.
#[derive(Debug)]
pub struct DetectorNode {
    config: DetectorNodeConfig,
    detector: FallDetector,
}

impl DetectorNode {
    /// A node running `detector`.
    pub fn new(config: DetectorNodeConfig, detector: FallDetector) -> Self {
        Self { config, detector }
    }

    /// Runs until `stop` completes or `max_frames` frames were judged; calls `on_event` with every
    /// event it publishes and returns the number of frames judged. Frames that fail to decode are
    /// skipped (and reported to `on_error`).
    pub async fn run(
        &mut self,
        stop: impl Future<Output = ()>,
        mut on_event: impl FnMut(&FallEvent),
        mut on_error: impl FnMut(&RosError),
    ) -> Result<u64, RosError> {
        let c = self.config.clone();
        let nh = connect(&c.master_uri, &c.node_name).await?;
        let events = advertise::<std_msgs::String>(&nh, &c.events_topic, false).await?;
        let annotated = advertise::<sensor_msgs::Image>(&nh, &c.annotated_topic, false).await?;
        let latest = Arc::new(Latest::new());
        forward_images(&nh, &c.image_topic, c.compressed, Arc::clone(&latest)).await?;
        let (scan_tx, scan_rx) = watch::channel::<Option<Arc<LaserScan>>>(None);
        if let Some(topic) = &c.scan_topic {
            let mut sub = nh
                .subscribe::<sensor_msgs::LaserScan>(topic, QUEUE)
                .await
                .map_err(|e| RosError::ros(format!("subscribing to {topic}"), e))?;
            tokio::spawn(async move {
                while let Some(Ok(msg)) = sub.next().await {
                    if let Ok(scan) = convert::scan_from_ros(&msg) {
                        let _ = scan_tx.send(Some(Arc::new(scan)));
                    }
                }
            });
        }
        tokio::pin!(stop);
        let mut frames = 0u64;
        loop {
            if c.max_frames.is_some_and(|m| frames >= m) {
                break;
            }
            let raw = tokio::select! {
                () = &mut stop => break,
                raw = latest.take() => raw,
            };
            let received = match tokio::task::block_in_place(|| raw.decode()) {
                Ok(r) => r,
                Err(e) => {
                    on_error(&e);
                    continue;
                }
            };
            let scan = scan_rx.borrow().clone();
            let detector = &mut self.detector;
            let detection = tokio::task::block_in_place(|| detector.detect(&received.image, scan.as_deref())).map_err(RosError::Vision)?;
            frames += 1;
            let event = FallEvent::of_detection(&detection, &received.frame_id, received.t_s);
            publish(&events, &c.events_topic, &event.to_msg()?).await?;
            on_event(&event);
            let picture = omobot_vision::annotate(&received.image, &detection.persons, &detection.verdicts);
            publish(&annotated, &c.annotated_topic, &convert::rgb_into_image(picture, &received.frame_id, received.t_s)).await?;
        }
        Ok(frames)
    }
}

/// Settings of a [`SimNode`].
#[derive(Debug, Clone)]
pub struct SimNodeConfig {
    /// The master (`http://127.0.0.1:11311`).
    pub master_uri: String,
    /// Node name (`/omobot`).
    pub node_name: String,
    /// Control and publishing rate, hertz.
    pub rate_hz: f64,
    /// Follow `geometry_msgs/Twist` on [`topics::CMD_VEL`] (else the robot stands still).
    pub cmd_vel: bool,
    /// A command older than this is dropped (the robot stops), seconds.
    pub cmd_timeout_s: f64,
    /// Stop after this much time, seconds (none: until stopped).
    pub duration_s: Option<f64>,
    /// Also record every published message into this bag.
    pub bag: Option<PathBuf>,
    /// LiDAR position in the body frame (x, y), metres.
    pub laser_offset_m: (f64, f64),
    /// Camera position in the body frame (x forward), metres.
    pub camera_offset_m: f64,
    /// Where odometry starts in the map, `T_map_odom` (published as the `map` → `odom`
    /// transform: no localisation runs in this node).
    pub start: Pose2,
}

impl SimNodeConfig {
    /// The defaults on `master_uri`: 10 Hz, no `/cmd_vel`, until stopped, no bag, the Omobot
    /// LiDAR and camera offsets.
    pub fn new(master_uri: &str) -> Self {
        Self {
            master_uri: master_uri.to_string(),
            node_name: "/omobot".to_string(),
            rate_hz: 10.0,
            cmd_vel: false,
            cmd_timeout_s: 0.5,
            duration_s: None,
            bag: None,
            laser_offset_m: (0.108, 0.0),
            camera_offset_m: 0.108,
            start: Pose2::default(),
        }
    }
}

/// What a [`SimNode`] run published.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimSummary {
    /// Control steps taken.
    pub steps: u64,
    /// Scans published.
    pub scans: u64,
    /// Camera frames published.
    pub frames: u64,
    /// Frames judged fallen.
    pub falls: u64,
    /// Messages recorded in the bag.
    pub bag_messages: u64,
    /// Final odometry pose `T_odom_base`.
    pub odom: Pose2,
}

/// A robot backend (the simulator or the boards) as a ROS robot.
pub struct SimNode<B: RobotBackend> {
    config: SimNodeConfig,
    backend: B,
    map: OccupancyGrid,
    detector: Option<FallDetector>,
}

impl<B: RobotBackend> std::fmt::Debug for SimNode<B> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimNode").field("config", &self.config).finish_non_exhaustive()
    }
}

/// What a robot node (the `/cmd_vel` node and the mission node alike) publishes, each step the
/// same way: the latched map, scans, odometry, TF, camera and annotated frames, events; every
/// message also written into the bag being recorded, when one is open. The LiDAR and camera
/// mounts give the body's transforms.
pub(crate) struct RobotPublishers {
    map: Publisher<nav_msgs::OccupancyGrid>,
    scan: Publisher<sensor_msgs::LaserScan>,
    odom: Publisher<nav_msgs::Odometry>,
    tf: Publisher<tf2_msgs::TFMessage>,
    camera: Publisher<sensor_msgs::Image>,
    annotated: Publisher<sensor_msgs::Image>,
    events: Publisher<std_msgs::String>,
    /// The bag being recorded (none: the messages are only published).
    pub(crate) bag: Option<BagWriter>,
    /// LiDAR position in the body frame (x, y), metres.
    laser_offset_m: (f64, f64),
    /// Camera position in the body frame (x forward), metres.
    camera_offset_m: f64,
}

impl RobotPublishers {
    /// Advertises every topic of a robot node on `nh` (the map latched), no bag open; the LiDAR
    /// sits at `laser_offset_m` on the body, the camera `camera_offset_m` ahead.
    pub(crate) async fn advertise(nh: &NodeHandle, laser_offset_m: (f64, f64), camera_offset_m: f64) -> Result<Self, RosError> {
        Ok(Self {
            map: advertise(nh, topics::MAP, true).await?,
            scan: advertise(nh, topics::SCAN, false).await?,
            odom: advertise(nh, topics::ODOM, false).await?,
            tf: advertise(nh, topics::TF, false).await?,
            camera: advertise(nh, topics::CAMERA, false).await?,
            annotated: advertise(nh, topics::ANNOTATED, false).await?,
            events: advertise(nh, topics::EVENTS, false).await?,
            bag: None,
            laser_offset_m,
            camera_offset_m,
        })
    }

    /// Publishes `msg` on `topic` and writes it into the bag, if one is open (the one way the
    /// nodes send).
    async fn send<T: roslibrust::RosMessageType>(
        bag: &mut Option<BagWriter>,
        publisher: &Publisher<T>,
        topic: &str,
        t_s: f64,
        msg: &T,
    ) -> Result<(), RosError> {
        publish(publisher, topic, msg).await?;
        if let Some(bag) = bag {
            bag.write(topic, t_s, msg)?;
        }
        Ok(())
    }

    /// The map (latched).
    pub(crate) async fn map(&mut self, msg: &nav_msgs::OccupancyGrid, t_s: f64) -> Result<(), RosError> {
        Self::send(&mut self.bag, &self.map, topics::MAP, t_s, msg).await
    }

    /// One control step: the odometry `odom` (`T_odom_base`, moving at `measured`) and the
    /// transforms `map` → `odom` (`map_odom`) → `base_link` → `laser`, `camera`.
    pub(crate) async fn state(&mut self, map_odom: &Pose2, odom: &Pose2, measured: &BodyTwist, t_s: f64) -> Result<(), RosError> {
        let msg = convert::odometry(odom, measured, frames::ODOM, frames::BASE, t_s);
        Self::send(&mut self.bag, &self.odom, topics::ODOM, t_s, &msg).await?;
        let tf = tf_message(map_odom, odom, self.laser_offset_m, self.camera_offset_m, t_s);
        Self::send(&mut self.bag, &self.tf, topics::TF, t_s, &tf).await
    }

    /// A LiDAR turn (`scan_time_s`: the turn's period).
    pub(crate) async fn scan(&mut self, scan: &LaserScan, t_s: f64, scan_time_s: f64) -> Result<(), RosError> {
        let msg = convert::scan_to_ros(scan, frames::LASER, t_s, scan_time_s);
        Self::send(&mut self.bag, &self.scan, topics::SCAN, t_s, &msg).await
    }

    /// A camera frame (its pixels move into the message).
    pub(crate) async fn camera(&mut self, image: RgbImage, t_s: f64) -> Result<(), RosError> {
        let msg = convert::rgb_into_image(image, frames::CAMERA, t_s);
        Self::send(&mut self.bag, &self.camera, topics::CAMERA, t_s, &msg).await
    }

    /// An event.
    pub(crate) async fn event(&mut self, event: &FallEvent, t_s: f64) -> Result<(), RosError> {
        Self::send(&mut self.bag, &self.events, topics::EVENTS, t_s, &event.to_msg()?).await
    }

    /// A judged camera frame: its event, then the frame annotated with the detector's boxes,
    /// keypoints and verdicts (its pixels move into the message).
    pub(crate) async fn judged(&mut self, event: &FallEvent, annotated: RgbImage, t_s: f64) -> Result<(), RosError> {
        self.event(event, t_s).await?;
        let msg = convert::rgb_into_image(annotated, frames::CAMERA, t_s);
        Self::send(&mut self.bag, &self.annotated, topics::ANNOTATED, t_s, &msg).await
    }
}

impl<B: RobotBackend> SimNode<B> {
    /// A node publishing `backend` with `map` (latched on `/map`); with a detector, camera frames
    /// are judged and fall events published.
    pub fn new(config: SimNodeConfig, backend: B, map: OccupancyGrid, detector: Option<FallDetector>) -> Self {
        Self { config, backend, map, detector }
    }

    /// The backend (after a run: its final state).
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// Runs until `stop` completes or `duration_s` passed; calls `on_event` with every event.
    pub async fn run(&mut self, stop: impl Future<Output = ()>, mut on_event: impl FnMut(&FallEvent)) -> Result<SimSummary, RosError> {
        let c = self.config.clone();
        if !(c.rate_hz.is_finite() && c.rate_hz > 0.0 && c.rate_hz <= 1000.0) {
            return Err(RosError::invalid("rate", format!("{} Hz (0 to 1000)", c.rate_hz)));
        }
        let nh = connect(&c.master_uri, &c.node_name).await?;
        let mut out = RobotPublishers::advertise(&nh, c.laser_offset_m, c.camera_offset_m).await?;
        out.bag = c.bag.as_deref().map(BagWriter::create).transpose()?;
        let (cmd_tx, cmd_rx) = watch::channel::<Option<(BodyTwist, tokio::time::Instant)>>(None);
        if c.cmd_vel {
            let mut sub = nh
                .subscribe::<geometry_msgs::Twist>(topics::CMD_VEL, QUEUE)
                .await
                .map_err(|e| RosError::ros(format!("subscribing to {}", topics::CMD_VEL), e))?;
            tokio::spawn(async move {
                while let Some(Ok(msg)) = sub.next().await {
                    let _ = cmd_tx.send(Some((convert::twist_from_ros(&msg), tokio::time::Instant::now())));
                }
            });
        }
        let t0_s = omobot_alert::now_unix_s();
        let map_msg = convert::grid_to_ros(&self.map, frames::MAP, t0_s);
        out.map(&map_msg, t0_s).await?;
        let start = FallEvent::round("round_start", t0_s);
        out.event(&start, t0_s).await?;
        on_event(&start);

        let dt_s = 1.0 / c.rate_hz;
        let mut tick = tokio::time::interval(Duration::from_secs_f64(dt_s));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        tokio::pin!(stop);
        let mut summary = SimSummary::default();
        let mut odom = Pose2::default();
        let began = self.backend.time_s();
        loop {
            tokio::select! {
                () = &mut stop => break,
                _ = tick.tick() => {},
            }
            if c.duration_s.is_some_and(|d| self.backend.time_s() - began >= d) {
                break;
            }
            let twist = match *cmd_rx.borrow() {
                Some((twist, at)) if at.elapsed().as_secs_f64() <= c.cmd_timeout_s => twist,
                _ => BodyTwist::default(),
            };
            let measured = self.backend.step(&twist, dt_s).map_err(RosError::Backend)?;
            odom = odom.integrate(&measured, dt_s);
            summary.steps += 1;
            let t_s = t0_s + (self.backend.time_s() - began);
            // No localisation runs here: `map` → `odom` is the start.
            out.state(&c.start, &odom, &measured, t_s).await?;
            if let Some(scan) = self.backend.scan().map_err(RosError::Backend)? {
                out.scan(&scan, t_s, dt_s).await?;
                summary.scans += 1;
                if let Some(frame) = self.backend.capture().map_err(RosError::Backend)? {
                    summary.frames += 1;
                    let judged = match self.detector.as_mut() {
                        Some(detector) => {
                            let detection =
                                tokio::task::block_in_place(|| detector.detect(&frame.image, Some(&scan))).map_err(RosError::Vision)?;
                            let picture = omobot_vision::annotate(&frame.image, &detection.persons, &detection.verdicts);
                            Some((detection, picture))
                        }
                        None => None,
                    };
                    out.camera(frame.image, t_s).await?;
                    if let Some((detection, picture)) = judged {
                        let mut event = FallEvent::of_detection(&detection, frames::CAMERA, t_s);
                        event.pose = Some([odom.x_m, odom.y_m, odom.theta_rad]);
                        if detection.verdict() == Some(true) {
                            summary.falls += 1;
                        }
                        out.judged(&event, picture, t_s).await?;
                        on_event(&event);
                    }
                }
            }
        }
        let t_end = t0_s + (self.backend.time_s() - began);
        let end = FallEvent::round("round_end", t_end);
        out.event(&end, t_end).await?;
        on_event(&end);
        summary.odom = odom;
        if let Some(bag) = out.bag.take() {
            summary.bag_messages = bag.finish()?;
        }
        Ok(summary)
    }
}

/// The transforms `map` → `odom` (`map_odom`), `odom` → `base_link` (`odom`), `base_link` →
/// `laser` (at `laser_offset_m`, 0.12 m up) and `camera` (`camera_offset_m` ahead, 0.15 m up).
fn tf_message(map_odom: &Pose2, odom: &Pose2, laser_offset_m: (f64, f64), camera_offset_m: f64, t_s: f64) -> tf2_msgs::TFMessage {
    tf2_msgs::TFMessage {
        transforms: vec![
            convert::transform(frames::MAP, frames::ODOM, map_odom, 0.0, t_s),
            convert::transform(frames::ODOM, frames::BASE, odom, 0.0, t_s),
            convert::transform(frames::BASE, frames::LASER, &Pose2::new(laser_offset_m.0, laser_offset_m.1, 0.0), LASER_HEIGHT_M, t_s),
            convert::transform(frames::BASE, frames::CAMERA, &Pose2::new(camera_offset_m, 0.0, 0.0), CAMERA_HEIGHT_M, t_s),
        ],
    }
}
