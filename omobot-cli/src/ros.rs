//! `omobot ros`: omobot as a ROS 1 node (native TCPROS through roslibrust; no ROS installation
//! needed). `omobot ros detector` judges another robot's camera topic (and optional LaserScan)
//! and publishes fall events and annotated frames; `omobot ros sim` publishes the simulator as a
//! ROS robot (`/scan`, `/odom`, `/tf`, latched `/map`, camera frames, events), optionally driven
//! by `/cmd_vel` and recorded into a bag.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Subcommand};
use omobot_patrol::{SimBackend, SimConfig};
use omobot_ros::{DetectorNode, DetectorNodeConfig, FallEvent, SimNode, SimNodeConfig, topics};

use crate::cli_args::ModelArgs;
use crate::sim_world::SimWorldArgs;

#[derive(Subcommand)]
pub enum RosCommand {
    /// Run the fall detector on a camera topic; publish events and annotated frames.
    Detector(DetectorArgs),
    /// Publish the simulator as a ROS robot.
    Sim(SimArgs),
}

/// Where the master is.
#[derive(Args)]
pub struct MasterArgs {
    /// ROS master URI (default: $ROS_MASTER_URI, else http://127.0.0.1:11311).
    #[arg(long)]
    master_uri: Option<String>,
}

impl MasterArgs {
    fn uri(&self) -> String {
        self.master_uri.clone().or_else(|| std::env::var("ROS_MASTER_URI").ok()).unwrap_or_else(|| "http://127.0.0.1:11311".to_string())
    }
}

#[derive(Args)]
pub struct DetectorArgs {
    #[command(flatten)]
    master: MasterArgs,
    #[command(flatten)]
    model: ModelArgs,
    /// Camera topic.
    #[arg(long, default_value = topics::CAMERA)]
    image_topic: String,
    /// The camera topic carries sensor_msgs/CompressedImage (JPEG or PNG).
    #[arg(long)]
    compressed: bool,
    /// LaserScan topic (gives the person-plane range of the human view).
    #[arg(long)]
    scan_topic: Option<String>,
    /// Events topic (std_msgs/String, JSON).
    #[arg(long, default_value = topics::EVENTS)]
    events_topic: String,
    /// Annotated frames topic (sensor_msgs/Image).
    #[arg(long, default_value = topics::ANNOTATED)]
    annotated_topic: String,
    /// Node name.
    #[arg(long, default_value = "/omobot_detector")]
    name: String,
    /// Stop after this many frames.
    #[arg(long)]
    max_frames: Option<u64>,
}

#[derive(Args)]
pub struct SimArgs {
    #[command(flatten)]
    master: MasterArgs,
    #[command(flatten)]
    world: SimWorldArgs,
    /// Judge the simulated camera's frames and publish fall events.
    #[arg(long)]
    detect: bool,
    #[command(flatten)]
    model: ModelArgs,
    /// Follow geometry_msgs/Twist on /cmd_vel (else the robot stands still).
    #[arg(long)]
    cmd_vel: bool,
    /// Publishing rate, hertz.
    #[arg(long, default_value_t = 10.0)]
    rate_hz: f64,
    /// Stop after this much simulated time, seconds.
    #[arg(long)]
    duration_s: Option<f64>,
    /// Record every published message into this ROS bag.
    #[arg(long)]
    bag: Option<PathBuf>,
    /// Seed of the simulator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Node name.
    #[arg(long, default_value = "/omobot")]
    name: String,
}

fn print_event(event: &FallEvent) {
    match serde_json::to_string(event) {
        Ok(line) => println!("{line}"),
        Err(e) => eprintln!("event: {e}"),
    }
}

/// A runtime and a stop future completing on Ctrl-C.
fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().context("starting the async runtime")
}

async fn ctrl_c() {
    if tokio::signal::ctrl_c().await.is_err() {
        std::future::pending::<()>().await;
    }
}

pub fn run(cmd: RosCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        RosCommand::Detector(args) => run_detector(args),
        RosCommand::Sim(args) => run_sim(args),
    }
}

fn run_detector(args: DetectorArgs) -> anyhow::Result<ExitCode> {
    let detector = args.model.detector()?;
    let config = DetectorNodeConfig {
        master_uri: args.master.uri(),
        node_name: args.name,
        image_topic: args.image_topic,
        compressed: args.compressed,
        scan_topic: args.scan_topic,
        events_topic: args.events_topic,
        annotated_topic: args.annotated_topic,
        max_frames: args.max_frames,
    };
    let mut node = DetectorNode::new(config, detector);
    let frames = runtime()?.block_on(node.run(ctrl_c(), print_event, |e| eprintln!("skipped a frame: {e:#}")))?;
    eprintln!("{frames} frames judged");
    Ok(ExitCode::SUCCESS)
}

fn run_sim(args: SimArgs) -> anyhow::Result<ExitCode> {
    let (_config, world, images) = args.world.load()?;
    let start = world.landmarks.dock.or(world.landmarks.home).map_or_else(|| omobot_drive::Pose2::new(0.0, 0.0, 0.0), |q| q.pose());
    let map = world.map.clone();
    let backend = SimBackend::new(world, images, SimConfig::omobot(args.seed, start, 0.9)?)?;
    let detector = if args.detect { Some(args.model.detector()?) } else { None };
    let config = SimNodeConfig {
        node_name: args.name,
        rate_hz: args.rate_hz,
        cmd_vel: args.cmd_vel,
        duration_s: args.duration_s,
        bag: args.bag,
        start,
        ..SimNodeConfig::new(&args.master.uri())
    };
    let mut node = SimNode::new(config, backend, map, detector);
    let summary = runtime()?.block_on(node.run(ctrl_c(), print_event))?;
    eprintln!(
        "{} steps, {} scans, {} frames ({} judged fallen), {} messages in the bag",
        summary.steps, summary.scans, summary.frames, summary.falls, summary.bag_messages
    );
    Ok(ExitCode::SUCCESS)
}
