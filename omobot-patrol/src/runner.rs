//! Running patrols end to end: the TOML run configuration ([`RunnerConfig`]: backend, the robot's
//! and camera's files, serial ports, alert recipients), the world files ([`WorldFiles`]), the fall
//! detector, the simulator or hardware backend, and [`PatrolRunner`], which owns the patrol and
//! the alert [`Courier`] and runs scheduled rounds: the fall alert is raised the moment the views
//! confirm it (sent beside the mission, never waited on), the round's other alerts when it ends,
//! and each round's JSON log is written.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use std::sync::{Arc, Mutex};

use omobot_alert::{
    Alert, Courier, CourierAlerts, CourierConfig, CourierError, CourierEvent, CourierHandle, Raised, ShutdownReport, SinkError,
    SinkFactory, SinkSpec, default_sink_factory,
};
use omobot_core::{CameraError, LaserScan, PinholeCamera};
use omobot_drive::{BodyTwist, ConfigError, Pose2, RobotConfig};
use omobot_vision::{BackendChoice, ClassifierKind, FallDetector, Pov, ViewPolicy, VisionError};
use serde::Deserialize;

use crate::alerts::{AlertRaiser, alerts_for};
use crate::backend::{BackendError, Frame, RobotBackend};
use crate::config::MissionConfig;
use crate::hardware::{HardwareBackend, HardwareConfig};
use crate::images::ImageBank;
use crate::landmarks::{LandmarkError, Landmarks, people_from_json};
use crate::map::{MapError, OccupancyGrid};
use crate::mission::{MissionError, Patrol};
use crate::report::{RoundOutcome, RoundReport};
use crate::sim::{SimBackend, SimConfig};
use crate::world::World;

/// Errors of a run (setup or a round).
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    /// A file could not be read.
    #[error("reading {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A file or folder could not be written.
    #[error("writing {}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The run configuration does not parse.
    #[error("config {}", path.display())]
    Config {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: toml::de::Error,
    },
    /// The robot's `omobot.yaml` is invalid.
    #[error("robot config {}", path.display())]
    Robot {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: ConfigError,
    },
    /// The camera's calibration is invalid.
    #[error("camera {}", path.display())]
    Camera {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: CameraError,
    },
    /// The map is invalid.
    #[error("map {}", path.display())]
    Map {
        /// The map YAML.
        path: PathBuf,
        /// Why.
        #[source]
        source: MapError,
    },
    /// The landmarks file is invalid.
    #[error("landmarks {}", path.display())]
    Landmarks {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: LandmarkError,
    },
    /// The people file is invalid.
    #[error("people {}", path.display())]
    People {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: LandmarkError,
    },
    /// A map was given without its landmarks.
    #[error("a map needs a landmarks file")]
    MapWithoutLandmarks,
    /// The hardware backend needs the robot's `omobot.yaml`.
    #[error("backend = \"hardware\" needs robot_yaml (ports, baud rates, geometry) in the config")]
    HardwareWithoutRobot,
    /// The hardware backend needs the encoder board's ADC scale.
    #[error("[hardware] volts_per_count (the encoder board's ADC scale) is required")]
    MissingVoltsPerCount,
    /// A run option is out of range.
    #[error("{0}")]
    InvalidOption(&'static str),
    /// The fall detector could not be built.
    #[error("fall detector")]
    Detector(#[source] VisionError),
    /// The backend failed (setup).
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// A round failed.
    #[error(transparent)]
    Mission(#[from] MissionError),
    /// The alert sender could not be started.
    #[error("alerts")]
    Courier(#[from] CourierError),
    /// The alert route is invalid (addresses, SMTP URL, credentials).
    #[error("alert route")]
    Sink(#[from] SinkError),
    /// A round log could not be serialised.
    #[error("round log")]
    Json(#[from] serde_json::Error),
}

/// Which robot the runner drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum BackendKind {
    /// The built-in simulator.
    #[default]
    Sim,
    /// The robot's boards on their serial ports.
    Hardware,
}

/// `[hardware]`: ports and the encoder board's ADC scale (ports default to `robot_yaml`'s).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HardwareSection {
    /// Motor board port.
    pub motor_port: Option<String>,
    /// Motor board baud rate.
    pub motor_baud: Option<u32>,
    /// Encoder board port.
    pub encoder_port: Option<String>,
    /// Encoder board baud rate.
    pub encoder_baud: Option<u32>,
    /// LD19 port (default `/dev/ttyUSB0`).
    pub lidar_port: Option<String>,
    /// LD19 baud rate.
    pub lidar_baud: Option<u32>,
    /// The camera: a folder a capture process writes frames into, or (with OpenCV) a device,
    /// video file or stream URL. The key may also be spelled `camera`.
    #[serde(alias = "camera")]
    pub camera_dir: Option<PathBuf>,
    /// Volts per raw ADC count of the encoder board's voltage field (required on hardware).
    pub volts_per_count: Option<f64>,
}

/// `[alerts]`: recipients and the SMTP server.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AlertSection {
    /// Responder addresses.
    #[serde(default)]
    pub to: Vec<String>,
    /// SMTP server URL (default: `.eml` files in `OUT/alerts`).
    pub smtp_url: Option<String>,
}

impl AlertSection {
    /// These recipients and server with a run's own in their place: `to` when it names anyone,
    /// `smtp_url` when given (the command line over the configuration file).
    pub fn overridden(&self, to: &[String], smtp_url: Option<&str>) -> Self {
        Self {
            to: if to.is_empty() { self.to.clone() } else { to.to_vec() },
            smtp_url: smtp_url.map(str::to_string).or_else(|| self.smtp_url.clone()),
        }
    }

    /// Starts a run's alerts, as `omobot patrol`, `omobot-robot` and the ROS mission node raise
    /// them: the route to these recipients (`responder@localhost` when none) through the SMTP
    /// server (none: `.eml` files in `OUT/alerts`), checked, and the [`Courier`] that keeps every
    /// alert in `OUT/outbox` (when that cannot be written, in `fallback_outbox`, default
    /// [`omobot_alert::default_fallback_dir`]) until it is delivered, sending through
    /// `sink_factory` (default [`omobot_alert::sink_for`]). Shut the courier down
    /// ([`Courier::shutdown`]) to learn what is kept.
    pub fn start(
        &self,
        out_dir: &Path,
        fallback_outbox: Option<&Path>,
        sink_factory: Option<SinkFactory>,
    ) -> Result<(Courier, SinkSpec), RunnerError> {
        let mut to = self.to.clone();
        if to.is_empty() {
            to.push("responder@localhost".into());
        }
        let mut route = SinkSpec::eml(to, &out_dir.join("alerts"));
        route.smtp_url = self.smtp_url.clone();
        route.validate()?;
        let mut courier_config = CourierConfig::new(&out_dir.join("outbox"));
        if let Some(dir) = fallback_outbox {
            courier_config.fallback_dir = Some(dir.to_path_buf());
        }
        courier_config.default_route = Some(route.clone());
        let courier = Courier::start(courier_config, sink_factory.unwrap_or_else(default_sink_factory))?;
        Ok((courier, route))
    }
}

/// The TOML run configuration (`config/omobot.example.toml`); every key is optional.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunnerConfig {
    /// `"sim"` (default) or `"hardware"`.
    #[serde(default)]
    pub backend: BackendKind,
    /// The robot's `omobot.yaml` (geometry, speed limits, radius, ports, motor calibration).
    pub robot_yaml: Option<PathBuf>,
    /// The camera's ROS `camera_info` YAML.
    pub camera_yaml: Option<PathBuf>,
    /// Serial ports.
    #[serde(default)]
    pub hardware: HardwareSection,
    /// Alert recipients.
    #[serde(default)]
    pub alerts: AlertSection,
    /// `[service]`: the robot service's schedule, socket and run settings (`omobot-robot`).
    #[serde(default)]
    pub service: crate::service::ServiceConfig,
}

/// A run's small input file (configuration TOML, camera YAML, landmarks, people): a regular file
/// of at most [`omobot_core::MAX_CONFIG_FILE_BYTES`], read through [`omobot_core::read_bounded_text`].
fn read(path: &Path) -> Result<String, RunnerError> {
    omobot_core::read_bounded_text(path, omobot_core::MAX_CONFIG_FILE_BYTES)
        .map_err(|e| RunnerError::Read { path: path.to_path_buf(), source: e.into() })
}

impl RunnerConfig {
    /// Reads a run configuration file.
    pub fn load(path: &Path) -> Result<Self, RunnerError> {
        toml::from_str(&read(path)?).map_err(|source| RunnerError::Config { path: path.to_path_buf(), source })
    }

    /// The robot configuration of `robot_yaml`, if set.
    pub fn robot(&self) -> Result<Option<RobotConfig>, RunnerError> {
        let Some(p) = &self.robot_yaml else { return Ok(None) };
        RobotConfig::read(p).map(Some).map_err(|source| RunnerError::Robot { path: p.clone(), source })
    }

    /// The camera calibration of `camera_yaml`, if set.
    pub fn camera(&self) -> Result<Option<PinholeCamera>, RunnerError> {
        let Some(p) = &self.camera_yaml else { return Ok(None) };
        PinholeCamera::from_ros_yaml(&read(p)?).map(Some).map_err(|source| RunnerError::Camera { path: p.clone(), source })
    }
}

/// The files that make a world; with none, the built-in home.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WorldFiles {
    /// ROS `map_server` YAML (needs `landmarks`).
    pub map: Option<PathBuf>,
    /// Landmarks file (the robot's `landmarks.json` shape); replaces the built-in home's.
    pub landmarks: Option<PathBuf>,
    /// People file: `[{"name", "x", "y", "state": "upright" | "fallen"}]`.
    pub people: Option<PathBuf>,
}

fn landmarks(path: &Path) -> Result<Landmarks, RunnerError> {
    Landmarks::from_json(&read(path)?).map_err(|source| RunnerError::Landmarks { path: path.to_path_buf(), source })
}

impl WorldFiles {
    /// Loads the world: the map with its landmarks, or the built-in home (with the landmarks
    /// given, if any); then the people, if given, each checked to stand on free floor of the
    /// world ([`World::check_people`]: not outside the map, in a wall or in unknown space).
    pub fn load(&self) -> Result<World, RunnerError> {
        let mut world = match &self.map {
            Some(map_path) => {
                let map = OccupancyGrid::load(map_path).map_err(|source| RunnerError::Map { path: map_path.clone(), source })?;
                let Some(lpath) = &self.landmarks else { return Err(RunnerError::MapWithoutLandmarks) };
                World::new(map, landmarks(lpath)?, Vec::new())
            }
            None => {
                let mut w = World::builtin_home();
                if let Some(lpath) = &self.landmarks {
                    w.landmarks = landmarks(lpath)?;
                }
                w
            }
        };
        if let Some(p) = &self.people {
            world.people = people_from_json(&read(p)?).map_err(|source| RunnerError::People { path: p.clone(), source })?;
            // Nobody outside the map, in a wall or in unknown space.
            world.check_people().map_err(|source| RunnerError::People { path: p.clone(), source })?;
        }
        Ok(world)
    }
}

/// The fall detector's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectorOptions {
    /// Pose model (default: [`omobot_vision::locate_model`]'s).
    pub model: Option<PathBuf>,
    /// Inference backend.
    pub backend: BackendChoice,
    /// Fall classifier.
    pub classifier: ClassifierKind,
    /// MLP weights for [`ClassifierKind::Mlp`].
    pub mlp: Option<PathBuf>,
    /// Viewpoint (human: the paper's defaults, [`omobot_vision::HumanView::default`]).
    pub pov: Pov,
}

impl Default for DetectorOptions {
    fn default() -> Self {
        Self { model: None, backend: BackendChoice::Auto, classifier: ClassifierKind::Mlp, mlp: None, pov: Pov::Human }
    }
}

impl DetectorOptions {
    /// Builds the detector for frames of `camera` (default: the Omobot camera's field of view).
    pub fn build(&self, camera: Option<PinholeCamera>) -> Result<FallDetector, VisionError> {
        let policy = match self.pov {
            Pov::Robot => ViewPolicy::Robot,
            Pov::Human => ViewPolicy::Human(omobot_vision::HumanView::default()),
        };
        let mut builder = FallDetector::builder().backend(self.backend).classifier(self.classifier).view(policy).camera(camera);
        if let Some(m) = &self.model {
            builder = builder.model(m.clone());
        }
        if let Some(m) = &self.mlp {
            builder = builder.mlp_path(m.clone());
        }
        builder.build()
    }
}

/// What a run does, besides its configuration file.
#[derive(Clone)]
pub struct RunnerOptions {
    /// The world (the simulator's; on hardware, its map and landmarks).
    pub world: World,
    /// Landmarks to visit (empty: the landmarks' patrol order).
    pub order: Vec<String>,
    /// Photos the simulated camera returns.
    pub images: ImageBank,
    /// The fall detector (`None`: rounds never see anyone).
    pub detector: Option<DetectorOptions>,
    /// Seed of the simulator.
    pub seed: u64,
    /// Battery state of charge at the start (simulator), 0..1.
    pub start_soc: f64,
    /// Responders (empty: the configuration's, else `responder@localhost`).
    pub alert_to: Vec<String>,
    /// SMTP server (default: the configuration's, else `.eml` files in `OUT/alerts`).
    pub smtp_url: Option<String>,
    /// The second outbox folder, used when `OUT/outbox` cannot be written (default:
    /// [`omobot_alert::default_fallback_dir`]).
    pub fallback_outbox: Option<PathBuf>,
    /// Builds the alert sinks (default: [`omobot_alert::sink_for`]).
    pub sink_factory: Option<SinkFactory>,
    /// Faults the simulator injects (none by default; see [`crate::FaultRates`]).
    pub sim_faults: crate::FaultRates,
    /// Finishes docking with this final approach (e.g. `omobot_dock::marker_dock_factory`; `None`: drive to the dock pose).
    pub dock_approach: Option<crate::DockApproachFactory>,
    /// Output folder: `round-N.json`, `frames/`, `outbox/`, `alerts/`.
    pub out_dir: PathBuf,
}

impl std::fmt::Debug for RunnerOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunnerOptions").field("order", &self.order).field("seed", &self.seed).field("out_dir", &self.out_dir).finish()
    }
}

impl RunnerOptions {
    /// A run of `world` with the simulator's defaults (seed 1, 90 % charge), no detector.
    pub fn new(world: World, images: ImageBank, out_dir: &Path) -> Self {
        Self {
            world,
            order: Vec::new(),
            images,
            detector: None,
            seed: 1,
            start_soc: 0.9,
            alert_to: Vec::new(),
            smtp_url: None,
            fallback_outbox: None,
            sink_factory: None,
            sim_faults: crate::FaultRates::NONE,
            dock_approach: None,
            out_dir: out_dir.to_path_buf(),
        }
    }
}

/// When rounds run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    rounds: usize,
    every_s: Option<f64>,
}

impl Schedule {
    /// `rounds` completed rounds (rounds aborted for the battery are resumed and do not count),
    /// one starting every `every_s` (backend time), or back to back.
    pub fn new(rounds: usize, every_s: Option<f64>) -> Result<Self, RunnerError> {
        if rounds == 0 {
            return Err(RunnerError::InvalidOption("at least one round is needed"));
        }
        if every_s.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
            return Err(RunnerError::InvalidOption("the round interval must be positive"));
        }
        Ok(Self { rounds, every_s })
    }

    /// Runs `patrol`'s rounds over `order` on this schedule (the one loop of [`PatrolRunner::run`]
    /// and the ROS mission node): until `rounds` rounds completed (a round aborted for the battery
    /// is resumed and does not count), at most four times as many tried. `on_start` is called
    /// before each round with its attempt (from 1) and the patrol, `on_end` once it ended with what
    /// `on_start` returned and the round's report. Between rounds, with an interval, the robot
    /// stands still (charging when docked) for what is left of it since the round started; a
    /// backend that does not answer meanwhile is not an error (the next round reports it as a
    /// robot fault). Returns the rounds completed, and the error that ended the schedule early if
    /// one did: a round's or a wait's ([`MissionError::Stopped`] on a stop request), or `on_end`'s.
    pub fn run_patrol<B, S, E>(
        &self,
        patrol: &mut Patrol<B>,
        order: &[String],
        mut on_start: impl FnMut(usize, &Patrol<B>) -> S,
        mut on_end: impl FnMut(S, RoundReport) -> Result<(), E>,
    ) -> (usize, Result<(), E>)
    where
        B: RobotBackend,
        E: From<MissionError>,
    {
        let mut completed = 0usize;
        let mut attempts = 0usize;
        while completed < self.rounds && attempts < self.rounds * 4 {
            attempts += 1;
            let started = on_start(attempts, &*patrol);
            let report = match patrol.run_round(order) {
                Ok(report) => report,
                Err(e) => return (completed, Err(e.into())),
            };
            if report.outcome != RoundOutcome::AbortedForBattery {
                completed += 1;
            }
            let elapsed_s = report.ended_s - report.started_s;
            if let Err(e) = on_end(started, report) {
                return (completed, Err(e));
            }
            if completed < self.rounds
                && let Some(every_s) = self.every_s
                && let Err(e) = stand_by(patrol, (every_s - elapsed_s).max(0.0))
            {
                return (completed, Err(e.into()));
            }
        }
        (completed, Ok(()))
    }
}

/// Stands `patrol`'s robot still (charging when docked) for `seconds` of backend time. A backend
/// that does not answer meanwhile is not an error here (the next round reports it as a robot
/// fault); a stop request ends it as [`MissionError::Stopped`].
fn stand_by<B: RobotBackend>(patrol: &mut Patrol<B>, seconds: f64) -> Result<(), MissionError> {
    let until_s = patrol.backend().time_s() + seconds;
    // Each failed step takes the backend's time (a board's timeout); bounded so a backend whose
    // failures take none cannot spin here.
    for _ in 0..100_000 {
        let left_s = until_s - patrol.backend().time_s();
        if left_s <= 0.0 {
            break;
        }
        match patrol.wait(left_s) {
            Ok(()) => break,
            Err(MissionError::Backend(_)) => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// The backend a runner drives.
pub enum RunnerBackend {
    /// The simulator.
    Sim(Box<SimBackend>),
    /// The robot's boards.
    Hardware(Box<HardwareBackend>),
}

impl RunnerBackend {
    fn inner(&mut self) -> &mut dyn RobotBackend {
        match self {
            Self::Sim(b) => b.as_mut(),
            Self::Hardware(b) => b.as_mut(),
        }
    }

    fn inner_ref(&self) -> &dyn RobotBackend {
        match self {
            Self::Sim(b) => b.as_ref(),
            Self::Hardware(b) => b.as_ref(),
        }
    }
}

impl RobotBackend for RunnerBackend {
    fn step(&mut self, twist: &BodyTwist, dt_s: f64) -> Result<BodyTwist, BackendError> {
        self.inner().step(twist, dt_s)
    }
    fn scan(&mut self) -> Result<Option<LaserScan>, BackendError> {
        self.inner().scan()
    }
    fn battery_voltage_v(&mut self) -> Result<f64, BackendError> {
        self.inner().battery_voltage_v()
    }
    fn capture(&mut self) -> Result<Option<Frame>, BackendError> {
        self.inner().capture()
    }
    fn on_dock(&self) -> bool {
        self.inner_ref().on_dock()
    }
    fn time_s(&self) -> f64 {
        self.inner_ref().time_s()
    }
    fn localised(&mut self, t_map_robot: &Pose2) {
        self.inner().localised(t_map_robot);
    }
}

/// One round as the runner ran it.
#[derive(Debug)]
pub struct RoundSummary {
    /// The round.
    pub report: RoundReport,
    /// Its JSON log.
    pub log_path: PathBuf,
    /// The alerts it raised and what became of each (queued or merged, kept where), or why it
    /// could not be raised.
    pub alerts: Vec<(Alert, Result<Raised, String>)>,
    /// Deliveries that ended since the last round (delivered, failed and kept for a retry).
    pub deliveries: Vec<CourierEvent>,
    /// Wall-clock time of the round, seconds.
    pub wall_s: f64,
}

/// A finished run.
#[derive(Debug)]
pub struct RunSummary {
    /// Rounds completed (not aborted for the battery).
    pub completed: usize,
    /// Every round's report, in order.
    pub reports: Vec<RoundReport>,
    /// Wall-clock time of the run, seconds.
    pub wall_s: f64,
}

/// The patrol and its alert sender.
pub struct PatrolRunner {
    patrol: Patrol<RunnerBackend>,
    order: Vec<String>,
    courier: Courier,
    books: RoundBooks,
}

/// What the mission raised during the round, for its summary.
type RaisedLive = Arc<Mutex<Vec<(Alert, Result<Raised, String>)>>>;

/// Raises the mission's alerts into the courier, to the run's responders.
struct LiveAlerts {
    alerts: CourierAlerts,
    raised: RaisedLive,
}

impl AlertRaiser for LiveAlerts {
    fn raise(&mut self, alert: &Alert, image: Option<&[u8]>) -> Result<String, String> {
        let result = self.alerts.raise(alert, image);
        let said = result.as_ref().map(ToString::to_string).map_err(Clone::clone);
        self.raised.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push((alert.clone(), result));
        said
    }
}

/// What closes a round: the alerts it raised (at once, and when it ended) and its log.
struct RoundBooks {
    alerts: CourierAlerts,
    raised_live: RaisedLive,
    out_dir: PathBuf,
}

impl RoundBooks {
    /// The summary of a round that ran from `wall` (wall clock) to `report`: the alerts the mission
    /// raised during it, those it raises now it ended ([`PatrolRunner::raise_round_alerts`]), its
    /// log written to `OUT/round-N.json`, the deliveries that ended meanwhile.
    fn close(&self, report: RoundReport, wall: Instant) -> Result<RoundSummary, RunnerError> {
        let mut alerts: Vec<_> = self.raised_live.lock().unwrap_or_else(std::sync::PoisonError::into_inner).drain(..).collect();
        alerts.extend(PatrolRunner::raise_round_alerts(&self.alerts, &report));
        let log_path = self.out_dir.join(format!("round-{}.json", report.round));
        std::fs::write(&log_path, serde_json::to_string_pretty(&report)? + "\n")
            .map_err(|source| RunnerError::Write { path: log_path.clone(), source })?;
        let deliveries = self.alerts.courier.events();
        Ok(RoundSummary { report, log_path, alerts, deliveries, wall_s: wall.elapsed().as_secs_f64() })
    }
}

fn create_dir(path: &Path) -> Result<(), RunnerError> {
    std::fs::create_dir_all(path).map_err(|source| RunnerError::Write { path: path.to_path_buf(), source })
}

impl PatrolRunner {
    /// Sets up a run: the robot and camera files, the detector, the backend, the outbox and sink.
    pub fn new(config: &RunnerConfig, options: RunnerOptions) -> Result<Self, RunnerError> {
        if !(0.0..=1.0).contains(&options.start_soc) {
            return Err(RunnerError::InvalidOption("the start state of charge must be in [0, 1]"));
        }
        let robot = config.robot()?;
        let camera = config.camera()?;
        let world = options.world;
        let order = if options.order.is_empty() { world.landmarks.order() } else { options.order };
        let mut mission = robot.as_ref().map_or_else(MissionConfig::default, MissionConfig::for_robot);
        if let Some(b) = world.landmarks.battery {
            mission.dock.battery = b;
        }
        let frames = options.out_dir.join("frames");
        create_dir(&frames)?;
        mission.frames_dir = Some(frames);
        mission.camera = camera.clone();
        let start = world.landmarks.dock.or(world.landmarks.home).map_or_else(|| Pose2::new(0.0, 0.0, 0.0), |q| q.pose());
        let detector = options.detector.as_ref().map(|d| d.build(camera.clone())).transpose().map_err(RunnerError::Detector)?;
        let (map, landmarks) = (world.map.clone(), world.landmarks.clone());
        let backend = match config.backend {
            BackendKind::Sim => {
                let mut sim =
                    SimConfig::for_robot(options.seed, start, options.start_soc, robot.as_ref(), camera.as_ref(), &mission.safety)?;
                options.sim_faults.validate().map_err(RunnerError::InvalidOption)?;
                sim.faults = options.sim_faults;
                RunnerBackend::Sim(Box::new(SimBackend::new(world, options.images, sim)?))
            }
            BackendKind::Hardware => {
                let r = robot.as_ref().ok_or(RunnerError::HardwareWithoutRobot)?;
                let hw = HardwareConfig::for_robot(r, &config.hardware)?;
                RunnerBackend::Hardware(Box::new(HardwareBackend::open(hw)?))
            }
        };
        let alerts = config.alerts.overridden(&options.alert_to, options.smtp_url.as_deref());
        let (courier, route) = alerts.start(&options.out_dir, options.fallback_outbox.as_deref(), options.sink_factory)?;
        let alerts = CourierAlerts::new(courier.handle(), route);
        let raised_live = RaisedLive::default();
        let live = LiveAlerts { alerts: alerts.clone(), raised: Arc::clone(&raised_live) };
        let mut patrol = Patrol::new(backend, map, landmarks, mission, start).with_alert_raiser(live);
        if let Some(d) = detector {
            patrol = patrol.with_perception(d);
        }
        if let Some(build) = &options.dock_approach {
            let approach = build(patrol.backend_mut().sim_for_dock_approach());
            patrol = patrol.with_dock_approach(approach);
        }
        Ok(Self { patrol, order, courier, books: RoundBooks { alerts, raised_live, out_dir: options.out_dir } })
    }

    /// Watches the rounds and waits with `control` ([`Patrol::set_control`]): a stop request
    /// ends them at the next control step, the motors braked first.
    pub fn set_round_control(&mut self, control: crate::RoundControl) {
        self.patrol.set_control(control);
    }

    /// Paces the backend to `speed` backend seconds per wall-clock second ([`Patrol::set_pace`]).
    pub fn set_pace(&mut self, speed: Option<f64>) {
        self.patrol.set_pace(speed);
    }

    /// Brakes the wheels to a standstill ([`Patrol::stop_motors`]); the last wheel odometry.
    pub fn stop_motors(&mut self) -> Result<BodyTwist, RunnerError> {
        Ok(self.patrol.stop_motors()?)
    }

    /// A handle on the runner's alert courier (to count the alerts still waiting, say).
    pub fn courier_handle(&self) -> CourierHandle {
        self.courier.handle()
    }

    /// The output folder (`round-N.json`, `frames/`, `outbox/`, `alerts/`).
    pub fn out_dir(&self) -> &Path {
        &self.books.out_dir
    }

    /// The patrol.
    pub fn patrol(&self) -> &Patrol<RunnerBackend> {
        &self.patrol
    }

    /// The simulator, when the run is simulated (its ground truth).
    pub fn sim(&self) -> Option<&SimBackend> {
        match self.patrol.backend() {
            RunnerBackend::Sim(s) => Some(s),
            RunnerBackend::Hardware(_) => None,
        }
    }

    /// Raises the alerts a finished round raises when it ends ([`alerts_for`]: the fall alert if
    /// it could not be raised when it was confirmed, with the decisive frame; a person not found,
    /// a robot fault, a stranded robot, unreachable rooms) through `alerts` (into its courier, to
    /// its route); each with what became of it (queued or merged, kept where) or why it could not
    /// be raised. Shared by [`PatrolRunner::run_round`] and the ROS mission node.
    pub fn raise_round_alerts(alerts: &CourierAlerts, report: &RoundReport) -> Vec<(Alert, Result<Raised, String>)> {
        alerts_for(report, omobot_alert::now_unix_s())
            .into_iter()
            .map(|alert| {
                let image = if Some(&alert) == report.fall_alert.as_ref() { report.decisive_png.as_deref() } else { None };
                let raised = alerts.raise(&alert, image);
                (alert, raised)
            })
            .collect()
    }

    /// Runs one round (its fall alert raised the moment it was confirmed), raises the round's
    /// other alerts and writes its log. Alerts are sent beside the patrol; a failed send is kept
    /// and retried, and never ends the run.
    pub fn run_round(&mut self) -> Result<RoundSummary, RunnerError> {
        let wall = Instant::now();
        let report = self.patrol.run_round(&self.order)?;
        self.books.close(report, wall)
    }

    /// A responder carried a stranded simulated robot back to its dock: the simulator's robot and
    /// the pose estimate are put there. `false` on hardware (someone really has to) or without a dock.
    pub fn carry_to_dock(&mut self) -> bool {
        let RunnerBackend::Sim(_) = self.patrol.backend() else { return false };
        let Some(dock) = self.patrol.carried_to_dock() else { return false };
        if let RunnerBackend::Sim(sim) = self.patrol.backend_mut() {
            sim.place(dock);
        }
        true
    }

    /// Stands still (charging when docked) for `seconds` between rounds. A backend that does not
    /// answer meanwhile is not an error here: the next round reports it as a robot fault. A stop
    /// request ([`PatrolRunner::set_round_control`]) ends it as [`MissionError::Stopped`].
    pub fn idle(&mut self, seconds: f64) -> Result<(), RunnerError> {
        stand_by(&mut self.patrol, seconds).map_err(RunnerError::from)
    }

    /// Waits up to `timeout` for the alerts being sent; `true` when none is running or due.
    pub fn wait_for_alerts(&self, timeout: Duration) -> bool {
        self.courier.wait_idle(timeout)
    }

    /// Deliveries that ended since the last look.
    pub fn deliveries(&self) -> Vec<CourierEvent> {
        self.courier.events()
    }

    /// Ends the run: waits up to `grace` for running deliveries and reports the alerts kept for
    /// a later run (or `omobot alert flush`) and any that could not be saved.
    pub fn finish(self, grace: Duration) -> ShutdownReport {
        self.courier.shutdown(grace)
    }

    /// Runs rounds on `schedule` ([`Schedule::run_patrol`]), each as [`PatrolRunner::run_round`]
    /// runs it, calling `on_round` after each; a run stops after four times the rounds asked for
    /// even if battery aborts kept them from completing.
    pub fn run(&mut self, schedule: &Schedule, mut on_round: impl FnMut(&RoundSummary)) -> Result<RunSummary, RunnerError> {
        let wall = Instant::now();
        let mut reports: Vec<RoundReport> = Vec::new();
        let books = &self.books;
        let (completed, ended) = schedule.run_patrol(
            &mut self.patrol,
            &self.order,
            |_, _| Instant::now(),
            |started, report| {
                let summary = books.close(report, started)?;
                on_round(&summary);
                reports.push(summary.report);
                Ok::<_, RunnerError>(())
            },
        );
        ended?;
        Ok(RunSummary { completed, reports, wall_s: wall.elapsed().as_secs_f64() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_example_configuration_parses_and_unknown_keys_do_not() {
        let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/omobot.example.toml");
        let c = RunnerConfig::load(&example).unwrap();
        assert_eq!(c.backend, BackendKind::Sim);
        assert_eq!(c.hardware.volts_per_count, Some(0.0125));
        assert_eq!(c.alerts.to, vec!["responder@example.org".to_string()]);
        let bad: Result<RunnerConfig, _> = toml::from_str("backend = \"warp\"\n");
        assert!(bad.unwrap_err().to_string().contains("warp"));
        assert!(toml::from_str::<RunnerConfig>("[hardware]\nspeed = 1\n").is_err());
        assert_eq!(toml::from_str::<RunnerConfig>("").unwrap(), RunnerConfig::default());
    }

    #[test]
    fn world_files_need_landmarks_with_a_map_and_keep_the_cause() {
        let dir = tempfile::tempdir().unwrap();
        let yaml = World::builtin_home().map.save(dir.path(), "home").unwrap();
        let files = WorldFiles { map: Some(yaml.clone()), ..WorldFiles::default() };
        assert!(matches!(files.load(), Err(RunnerError::MapWithoutLandmarks)));
        let bad = dir.path().join("l.json");
        std::fs::write(&bad, "{").unwrap();
        let err = WorldFiles { map: Some(yaml), landmarks: Some(bad), people: None }.load().unwrap_err();
        assert!(matches!(err, RunnerError::Landmarks { .. }));
        assert!(std::error::Error::source(&err).is_some());
        assert_eq!(WorldFiles::default().load().unwrap().landmarks.order().len(), 3);
    }

    #[test]
    fn a_runs_alerts_go_to_its_own_recipients_and_server_else_the_configurations_through_the_outbox() {
        let file = AlertSection { to: vec!["file@example.org".into()], smtp_url: Some("smtp://mail.example.org:25".into()) };
        assert_eq!(file.overridden(&[], None), file);
        let run = file.overridden(&["cli@example.org".into()], Some("smtp://127.0.0.1:2525"));
        assert_eq!(
            (run.to.as_slice(), run.smtp_url.as_deref()),
            (["cli@example.org".to_string()].as_slice(), Some("smtp://127.0.0.1:2525"))
        );
        let dir = tempfile::tempdir().unwrap();
        let (courier, route) = AlertSection::default().start(dir.path(), Some(&dir.path().join("fallback")), None).unwrap();
        assert_eq!((route.to.as_slice(), route.smtp_url.as_deref()), (["responder@localhost".to_string()].as_slice(), None));
        assert_eq!(route.eml_dir, dir.path().join("alerts"));
        let alert = Alert::new(omobot_alert::AlertKind::PersonNotFound, 1.0e9);
        let raised = courier.raise(&alert, None, &route).unwrap();
        assert_eq!(raised.store, omobot_alert::Store::Outbox(dir.path().join("outbox")));
        assert!(courier.wait_idle(Duration::from_secs(10)));
        assert_eq!(std::fs::read_dir(dir.path().join("alerts")).unwrap().count(), 1);
        assert!(courier.shutdown(Duration::from_secs(1)).kept.is_empty());
        let nobody = AlertSection { to: vec!["not an address".into()], smtp_url: None };
        assert!(matches!(nobody.start(dir.path(), None, None), Err(RunnerError::Sink(_))));
    }

    /// A runner on the built-in home, kitchen only, no detector, writing into `dir`.
    fn kitchen_runner(dir: &Path) -> PatrolRunner {
        let photo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/images/bus.jpg");
        let images = ImageBank { upright: vec![photo], fallen: Vec::new() };
        let mut options = RunnerOptions::new(World::builtin_home(), images, dir);
        options.order = vec!["kitchen".into()];
        options.fallback_outbox = Some(dir.join("fallback"));
        PatrolRunner::new(&RunnerConfig::default(), options).unwrap()
    }

    #[test]
    fn a_simulated_run_without_a_detector_writes_logs_and_an_alert() {
        let dir = tempfile::tempdir().unwrap();
        let mut runner = kitchen_runner(dir.path());
        let mut seen = 0;
        let run = runner.run(&Schedule::new(1, None).unwrap(), |_| seen += 1).unwrap();
        assert_eq!((run.completed, seen), (1, 1));
        // Nobody can be seen without a detector: "person not found" goes to the outbox and the sink.
        assert_eq!(run.reports[0].outcome, RoundOutcome::PersonNotFound);
        assert!(dir.path().join("round-1.json").is_file());
        assert!(runner.wait_for_alerts(Duration::from_secs(10)));
        let emails = std::fs::read_dir(dir.path().join("alerts")).unwrap().count();
        assert_eq!(emails, 1);
        assert_eq!(runner.sim().unwrap().collisions, 0);
        let left = runner.finish(Duration::from_secs(1));
        assert!(left.kept.is_empty() && left.unsaved.is_empty(), "{left:?}");
    }

    #[test]
    fn a_schedule_announces_each_round_waits_out_its_interval_and_ends_on_a_callbacks_error() {
        let dir = tempfile::tempdir().unwrap();
        let mut runner = kitchen_runner(dir.path());
        let schedule = Schedule::new(2, Some(600.0)).unwrap();
        let mut starts = Vec::new();
        let mut ends = Vec::new();
        let (completed, ended) = schedule.run_patrol(
            &mut runner.patrol,
            &runner.order,
            |attempt, patrol| starts.push((attempt, patrol.backend().time_s())),
            |(), report| {
                ends.push((report.round, report.started_s, report.ended_s));
                Ok::<_, RunnerError>(())
            },
        );
        assert!(ended.is_ok() && completed == 2, "{ended:?}");
        assert_eq!(starts.iter().map(|s| s.0).collect::<Vec<_>>(), [1, 2]);
        assert_eq!(ends.iter().map(|e| e.0).collect::<Vec<_>>(), [1, 2]);
        // The second round starts once the interval since the first one's start is over.
        assert!(ends[0].2 - ends[0].1 < 600.0, "{ends:?}");
        assert!(starts[1].1 - starts[0].1 >= 600.0 - 0.1, "{starts:?}");

        // An error of the round's callback ends the schedule at once, the round counted.
        let mut tried = 0;
        let (completed, ended) =
            schedule.run_patrol(&mut runner.patrol, &runner.order, |_, _| tried += 1, |(), _| Err(RunnerError::InvalidOption("stop here")));
        assert!(matches!(ended, Err(RunnerError::InvalidOption("stop here"))) && (completed, tried) == (1, 1));
        assert!(runner.finish(Duration::from_secs(1)).unsaved.is_empty());
    }

    #[test]
    fn regression_an_unwritable_outbox_neither_ends_the_patrol_nor_loses_the_alert() {
        let dir = tempfile::tempdir().unwrap();
        // OUT/outbox is a file: no outbox can be made there.
        std::fs::write(dir.path().join("outbox"), b"in the way").unwrap();
        let mut runner = kitchen_runner(dir.path());
        let summary = runner.run_round().unwrap();
        let said = summary.alerts[0].1.as_ref().unwrap().to_string();
        assert!(said.contains("FALLBACK") && said.contains("outbox"), "{said}");
        assert!(runner.wait_for_alerts(Duration::from_secs(10)));
        assert_eq!(std::fs::read_dir(dir.path().join("alerts")).unwrap().count(), 1);
        assert!(runner.finish(Duration::from_secs(1)).kept.is_empty());
        assert!(Schedule::new(0, None).is_err() && Schedule::new(1, Some(-1.0)).is_err());
    }
}
