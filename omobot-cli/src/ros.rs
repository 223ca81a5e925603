//! `omobot ros`: omobot as a ROS 1 node (native TCPROS through roslibrust; no ROS installation
//! needed). `omobot ros detector` judges another robot's camera topic (and optional LaserScan,
//! which gives the human view its range) and publishes fall events and annotated frames;
//! `omobot ros sim` runs the patrol rounds on the simulator as `omobot patrol` does and `omobot
//! ros robot` on the robot's boards, publishing `/scan`, `/odom`, `/tf`, latched `/map`, camera
//! and annotated frames and the round, fall and alert events, each round written as a bag with
//! `--bag-dir`; with `--drive-from-cmd-vel` either follows `/cmd_vel` instead of patrolling.
//! Their alerts go through the outbox as `omobot patrol`'s (`--out`, `--alert-to`, `--smtp-url`,
//! `--fallback-outbox`) before each is published; at the end they print what was delivered and
//! kept, and exit with status 2 when an alert could be saved nowhere (as `omobot-robot`).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use omobot_patrol::{DetectorOptions, HardwareBackend, RobotBackend, RunnerConfig, World};
use omobot_ros::{
    DetectorNode, DetectorNodeConfig, FallEvent, MissionNode, MissionNodeConfig, MissionSummary, RobotSetup, SimNode, SimNodeConfig, topics,
};
use omobot_vision::{FallDetector, Pov};

use crate::cli_args::{AlertArgs, ModelArgs, PoseArgs};
use crate::round_print::{print_alerts, print_deliveries, print_shutdown};
use crate::sim_world::SimWorldArgs;

#[derive(Subcommand)]
pub enum RosCommand {
    /// Run the fall detector on a camera topic; publish events and annotated frames.
    Detector(DetectorArgs),
    /// The patrol rounds on the simulator as a ROS robot (or driven by /cmd_vel).
    Sim(SimArgs),
    /// The patrol rounds on the robot's boards as a ROS robot (or driven by /cmd_vel).
    Robot(RobotArgs),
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
    /// Pose model (.onnx); default: models/yolo11n-pose-dynamic.onnx of this checkout.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Fall classifier.
    #[arg(long, value_enum, default_value = "mlp")]
    classifier: omobot_vision::ClassifierKind,
    /// MLP weights for --classifier mlp (default: models/fall-mlp.json).
    #[arg(long)]
    mlp: Option<PathBuf>,
    /// Viewpoint: the robot's own, or the paper's human-height search (its plane distance from
    /// the subscribed LaserScan where one is, else --range-m).
    #[arg(long, value_enum, default_value = "robot")]
    pov: Pov,
    #[command(flatten)]
    pose: PoseArgs,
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

impl DetectorArgs {
    /// The detector of these arguments: one view policy (one --search, one --view-criterion).
    fn detector(&self) -> anyhow::Result<FallDetector> {
        if self.pose.jobs > 1 {
            bail!("--jobs does not apply to the node (it runs one model on the newest frame)");
        }
        let mut policies = self.pose.policies(self.pov)?;
        if policies.len() != 1 {
            bail!("the node runs one view: give one --search and one --view-criterion");
        }
        let mut builder = FallDetector::builder()
            .backend(self.pose.backend)
            .classifier(self.classifier)
            .detect_config(self.pose.detect_config()?)
            .rotation_fallback(self.pose.rotation()?)
            .view(policies.remove(0));
        if let Some(m) = &self.model {
            builder = builder.model(m);
        }
        if let Some(m) = &self.mlp {
            builder = builder.mlp_path(m);
        }
        builder.build().context("loading the fall detector")
    }
}

/// What a robot node does, on the simulator or the boards.
#[derive(Args)]
pub struct RobotNodeArgs {
    #[command(flatten)]
    master: MasterArgs,
    #[command(flatten)]
    alerts: AlertArgs,
    /// Output folder: OUT/outbox keeps every alert until it is delivered, OUT/alerts the .eml files.
    #[arg(long, default_value = "out/ros")]
    out: PathBuf,
    #[command(flatten)]
    world: SimWorldArgs,
    #[command(flatten)]
    model: ModelArgs,
    /// Viewpoint of the fall detector (as `omobot patrol`).
    #[arg(long, value_enum, default_value = "human")]
    pov: Pov,
    /// Do not judge the camera's frames (rounds then never see anyone).
    #[arg(long)]
    no_detect: bool,
    /// Landmarks to visit, comma-separated (default: the landmarks' patrol order).
    #[arg(long, value_delimiter = ',')]
    order: Vec<String>,
    /// Completed rounds to run (rounds aborted for the battery are resumed and do not count).
    #[arg(long, default_value_t = 1)]
    rounds: usize,
    /// Start a round every N minutes (backend time); without it rounds run back to back.
    #[arg(long)]
    every_min: Option<f64>,
    /// Write each round as DIR/round-N.bag (the topics published during the round).
    #[arg(long)]
    bag_dir: Option<PathBuf>,
    /// Follow geometry_msgs/Twist on /cmd_vel instead of patrolling (teleop, move_base).
    #[arg(long)]
    drive_from_cmd_vel: bool,
    /// With --drive-from-cmd-vel: control and publishing rate, hertz.
    #[arg(long, default_value_t = 10.0, requires = "drive_from_cmd_vel")]
    rate_hz: f64,
    /// With --drive-from-cmd-vel: stop after this much backend time, seconds.
    #[arg(long, requires = "drive_from_cmd_vel")]
    duration_s: Option<f64>,
    /// With --drive-from-cmd-vel: record every published message into this bag.
    #[arg(long, requires = "drive_from_cmd_vel")]
    bag: Option<PathBuf>,
    /// Node name.
    #[arg(long, default_value = "/omobot")]
    name: String,
}

#[derive(Args)]
pub struct SimArgs {
    #[command(flatten)]
    node: RobotNodeArgs,
    /// Seed of the simulator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Battery state of charge at the start, 0..1.
    #[arg(long, default_value_t = 0.9)]
    start_soc: f64,
    /// Simulated seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0, conflicts_with = "fast")]
    speed: f64,
    /// Run the simulator as fast as it goes (stamps then run ahead of the wall clock).
    #[arg(long)]
    fast: bool,
}

#[derive(Args)]
pub struct RobotArgs {
    #[command(flatten)]
    node: RobotNodeArgs,
}

fn print_event(event: &FallEvent) {
    match serde_json::to_string(event) {
        Ok(line) => println!("{line}"),
        Err(e) => eprintln!("event: {e}"),
    }
}

/// The async runtime of the nodes.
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
        RosCommand::Robot(args) => run_robot(args),
    }
}

fn run_detector(args: DetectorArgs) -> anyhow::Result<ExitCode> {
    let detector = args.detector()?;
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

/// A robot node's loaded inputs.
struct Loaded {
    config: RunnerConfig,
    world: World,
    images: omobot_patrol::ImageBank,
    setup: RobotSetup,
    detector: Option<FallDetector>,
}

impl RobotNodeArgs {
    fn load(&self) -> anyhow::Result<Loaded> {
        let (config, world, images) = self.world.load()?;
        let setup = RobotSetup::new(&config, &world)?;
        let detector = if self.no_detect || self.drive_from_cmd_vel {
            None
        } else {
            let options = DetectorOptions {
                model: self.model.model.clone(),
                backend: self.model.backend,
                classifier: self.model.classifier,
                mlp: self.model.mlp.clone(),
                pov: self.pov,
            };
            Some(options.build(setup.camera.clone()).context("loading the fall detector")?)
        };
        Ok(Loaded { config, world, images, setup, detector })
    }

    /// Runs the node on `backend`: the patrol rounds, or `/cmd_vel` driving.
    fn run<B: RobotBackend + Send + 'static>(self, loaded: Loaded, backend: B, pace: Option<f64>) -> anyhow::Result<ExitCode> {
        let Loaded { config: run_config, world, setup, detector, .. } = loaded;
        let uri = self.master.uri();
        if self.drive_from_cmd_vel {
            let config = SimNodeConfig {
                node_name: self.name,
                rate_hz: self.rate_hz,
                cmd_vel: true,
                duration_s: self.duration_s,
                bag: self.bag,
                start: setup.start,
                laser_offset_m: setup.mission.safety.lidar_offset_m,
                ..SimNodeConfig::new(&uri)
            };
            let mut node = SimNode::new(config, backend, world.map, None);
            let summary = runtime()?.block_on(node.run(ctrl_c(), print_event))?;
            eprintln!(
                "{} steps, {} scans, {} frames, {} messages in the bag",
                summary.steps, summary.scans, summary.frames, summary.bag_messages
            );
            return Ok(ExitCode::SUCCESS);
        }
        let config = MissionNodeConfig {
            node_name: self.name,
            rounds: self.rounds,
            every_s: self.every_min.map(|m| m * 60.0),
            order: self.order,
            bag_dir: self.bag_dir,
            pace,
            alerts: run_config.alerts.overridden(&self.alerts.alert_to, self.alerts.smtp_url.as_deref()),
            out_dir: self.out,
            fallback_outbox: self.alerts.fallback_outbox,
            ..MissionNodeConfig::new(&uri)
        };
        let node = MissionNode::new(config, backend, world.map, world.landmarks, setup.mission, setup.start, detector);
        let summary = runtime()?.block_on(node.run(ctrl_c(), print_event))?;
        print_summary(&summary);
        print_left(&summary);
        // As the robot service: an alert that could be saved nowhere is a failed run.
        Ok(if summary.shutdown.unsaved.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(2) })
    }
}

/// The alerts of a run: each as it was raised, what the courier delivered, and what the stop left
/// in the outbox (or could save nowhere).
fn print_left(summary: &MissionSummary) {
    print_alerts(&summary.raised);
    print_deliveries(&summary.deliveries);
    print_shutdown(&summary.shutdown);
}

fn print_summary(summary: &MissionSummary) {
    for r in &summary.reports {
        eprintln!("round {}: {} in {:.0} s, {:.1} m", r.round, r.outcome.name(), r.ended_s - r.started_s, r.distance_m);
    }
    for bag in &summary.bags {
        eprintln!("round {} bag: {} ({} messages)", bag.round, bag.path.display(), bag.messages);
    }
    let stopped = if summary.stopped { " (stopped)" } else { "" };
    eprintln!(
        "{} round(s) completed{stopped}; published {} steps, {} scans, {} frames ({} judged, {} fallen), {} alerts",
        summary.completed, summary.steps, summary.scans, summary.frames, summary.judged, summary.falls, summary.alerts
    );
}

fn run_sim(args: SimArgs) -> anyhow::Result<ExitCode> {
    if !(args.speed.is_finite() && args.speed > 0.0) {
        bail!("--speed must be positive");
    }
    let loaded = args.node.load()?;
    let backend = loaded.setup.sim_backend(loaded.world.clone(), loaded.images.clone(), args.seed, args.start_soc)?;
    let pace = (!args.fast).then_some(args.speed);
    args.node.run(loaded, backend, pace)
}

/// The robot's boards of the run configuration, its camera opened as `[hardware] camera_dir`
/// names it (a folder, a V4L2 device, a video file or a stream URL).
fn hardware(loaded: &Loaded) -> anyhow::Result<HardwareBackend> {
    let backend = loaded.setup.hardware_backend(&loaded.config).context("opening the robot's boards (omobot ros robot)")?;
    open_camera(backend, &loaded.config)
}

/// Plugs the camera `[hardware] camera_dir` names into `backend` ([`omobot_stream::plug_robot_camera`]).
pub fn open_camera(backend: HardwareBackend, config: &RunnerConfig) -> anyhow::Result<HardwareBackend> {
    let camera = config.hardware.camera_dir.as_deref();
    omobot_stream::plug_robot_camera(&backend, camera).context("opening the robot's camera ([hardware] camera_dir)")?;
    Ok(backend)
}

fn run_robot(args: RobotArgs) -> anyhow::Result<ExitCode> {
    let loaded = args.node.load()?;
    let backend = hardware(&loaded)?;
    args.node.run(loaded, backend, None)
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Parser)]
    struct Cli {
        #[command(subcommand)]
        ros: RosCommand,
    }

    #[test]
    fn the_detector_takes_the_human_view_arguments() {
        let cli = Cli::try_parse_from([
            "omobot",
            "detector",
            "--pov",
            "human",
            "--range-m",
            "0.5",
            "3",
            "--view-criterion",
            "best-score",
            "--search",
            "exhaustive",
            "--scan-topic",
            "/scan",
        ])
        .unwrap();
        let RosCommand::Detector(args) = cli.ros else { panic!("not the detector") };
        let policies = args.pose.policies(args.pov).unwrap();
        let [omobot_vision::ViewPolicy::Human(view)] = policies.as_slice() else { panic!("{policies:?}") };
        assert_eq!(view.range_m, (0.5, 3.0));
        assert_eq!(args.scan_topic.as_deref(), Some("/scan"));
        let two = Cli::try_parse_from(["omobot", "detector", "--pov", "human", "--search", "ranked,exhaustive"]).unwrap();
        let RosCommand::Detector(two) = two.ros else { panic!("not the detector") };
        assert!(two.detector().unwrap_err().to_string().contains("one view"));
    }

    #[test]
    fn the_sim_node_patrols_by_default_and_drives_from_cmd_vel_when_asked() {
        let cli =
            Cli::try_parse_from(["omobot", "sim", "--fast", "--rounds", "2", "--bag-dir", "/tmp/bags", "--order", "kitchen"]).unwrap();
        let RosCommand::Sim(sim) = cli.ros else { panic!("not the sim") };
        assert!(sim.fast && !sim.node.drive_from_cmd_vel);
        assert_eq!((sim.node.rounds, sim.node.order.as_slice()), (2, ["kitchen".to_string()].as_slice()));
        let cli = Cli::try_parse_from(["omobot", "sim", "--drive-from-cmd-vel", "--duration-s", "3", "--bag", "/tmp/run.bag"]).unwrap();
        let RosCommand::Sim(sim) = cli.ros else { panic!("not the sim") };
        assert!(sim.node.drive_from_cmd_vel && sim.node.duration_s == Some(3.0));
        // The /cmd_vel options need the /cmd_vel mode.
        assert!(Cli::try_parse_from(["omobot", "sim", "--duration-s", "3"]).is_err());
        assert!(Cli::try_parse_from(["omobot", "sim", "--fast", "--speed", "2"]).is_err());
    }

    #[test]
    fn the_mission_nodes_take_the_alert_options_of_the_patrol_and_check_them_before_connecting() {
        let cli = Cli::try_parse_from([
            "omobot",
            "sim",
            "--alert-to",
            "a@example.org",
            "--alert-to",
            "b@example.org",
            "--smtp-url",
            "smtp://mail:25",
        ])
        .unwrap();
        let RosCommand::Sim(sim) = cli.ros else { panic!("not the sim") };
        let alerts = &sim.node.alerts;
        assert_eq!(alerts.alert_to, ["a@example.org".to_string(), "b@example.org".to_string()]);
        assert_eq!((alerts.smtp_url.as_deref(), sim.node.out.as_path()), (Some("smtp://mail:25"), std::path::Path::new("out/ros")));
        let cli = Cli::try_parse_from(["omobot", "robot", "--out", "/tmp/robot-out", "--fallback-outbox", "/tmp/second"]).unwrap();
        let RosCommand::Robot(robot) = cli.ros else { panic!("not the robot") };
        assert_eq!(robot.node.out, std::path::Path::new("/tmp/robot-out"));
        assert_eq!(robot.node.alerts.fallback_outbox.as_deref(), Some(std::path::Path::new("/tmp/second")));
        // A responder address that is none fails before any master is looked for (none runs here).
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().to_str().unwrap();
        let cli = Cli::try_parse_from([
            "omobot",
            "sim",
            "--no-detect",
            "--fast",
            "--master-uri",
            "http://127.0.0.1:9",
            "--alert-to",
            "not an address",
            "--out",
            out,
        ])
        .unwrap();
        let text = format!("{:#}", run(cli.ros).unwrap_err());
        assert!(text.contains("alert route") && text.contains("not an address"), "{text}");
    }

    #[test]
    fn the_robot_node_names_the_serial_port_it_cannot_open_and_does_not_panic() {
        let dir = tempfile::tempdir().unwrap();
        let yaml = dir.path().join("omobot.yaml");
        std::fs::write(
            &yaml,
            "wheel_radius: .0395\nwheel_center_x: .0825\nwheel_center_y: .1185\nrobot_circular_body_radius: .2\n\
             robot_collision_clearance: .066\nrobot_max_speed_x: .14\nrobot_max_speed_y: .14\nrobot_max_speed_w: .7\n",
        )
        .unwrap();
        let toml = dir.path().join("robot.toml");
        std::fs::write(
            &toml,
            format!(
                "backend = \"hardware\"\nrobot_yaml = {:?}\n[hardware]\nmotor_port = \"/dev/omobot-test-motor\"\nvolts_per_count = 0.0125\n",
                yaml.display().to_string()
            ),
        )
        .unwrap();
        let cli = Cli::try_parse_from(["omobot", "robot", "--config", toml.to_str().unwrap(), "--no-detect"]).unwrap();
        let err = run(cli.ros).unwrap_err();
        let text = format!("{err:#}");
        assert!(text.contains("/dev/omobot-test-motor"), "{text}");
        // Without the robot's omobot.yaml the error says what is missing.
        std::fs::write(&toml, "backend = \"hardware\"\n").unwrap();
        let cli = Cli::try_parse_from(["omobot", "robot", "--config", toml.to_str().unwrap(), "--no-detect"]).unwrap();
        assert!(format!("{:#}", run(cli.ros).unwrap_err()).contains("robot_yaml"));
    }

    #[test]
    fn a_camera_that_is_not_a_folder_is_opened_through_the_capture_and_named_when_missing() {
        let quiet = || Box::new(std::io::Cursor::new(Vec::new())) as Box<dyn omobot_patrol::Port>;
        let section = omobot_patrol::HardwareSection { volts_per_count: Some(0.01), ..Default::default() };
        let hw = omobot_patrol::HardwareConfig::for_robot(&omobot_drive::RobotConfig::default(), &section).unwrap();
        let backend = HardwareBackend::with_ports(hw, quiet(), quiet(), quiet());
        let mut config = RunnerConfig::default();
        config.hardware.camera_dir = Some("/dev/video93".into());
        let err = open_camera(backend, &config).unwrap_err();
        assert!(format!("{err:#}").contains("/dev/video93"), "{err:#}");
    }
}
