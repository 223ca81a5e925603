//! `omobot patrol`: patrol rounds on the built-in simulator (default: the built-in home) or on the
//! robot's boards, with the real pose model deciding from the camera's frames; writes a JSON log
//! per round, a map PNG with the trajectory, the decisive frames, and alerts through the outbox.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use omobot_alert::message::now_unix_s;
use omobot_alert::{Outbox, RetryPolicy};
use omobot_core::PinholeCamera;
use omobot_drive::{MecanumGeometry, Pose2, RobotConfig, WheelMotorModels};
use omobot_patrol::{
    FallDetector, FollowerConfig, HardwareBackend, HardwareConfig, ImageBank, Landmarks, MissionConfig, OccupancyGrid, Patrol,
    RobotBackend, RoundReport, SafetyConfig, SimBackend, SimConfig, Viewpoint, World, alerts_for, people_from_json,
};
use omobot_vision::{BackendChoice, DetectConfig, FallClassifier, FallMlp, FallRules, PoseEstimator, ViewSearch};
use plotters::prelude::*;
use serde::Deserialize;

use crate::detect::Pov;
use crate::eval_falls::ClassifierArg;
use crate::model_path::{find_in_checkout, resolve_mlp, resolve_model};
use crate::plot::{finish, init_fonts, plot_err};

#[derive(Args)]
pub struct PatrolArgs {
    /// ROS map_server YAML of the world (default: the built-in home).
    #[arg(long)]
    map: Option<PathBuf>,
    /// Landmarks file (the robot's landmarks.json shape); needed with --map.
    #[arg(long)]
    landmarks: Option<PathBuf>,
    /// People file: [{"name", "x", "y", "state": "upright" | "fallen"}].
    #[arg(long)]
    people: Option<PathBuf>,
    /// Photos the simulated camera returns (a labelled dataset or a folder; default: assets/images).
    #[arg(long)]
    images: Option<PathBuf>,
    /// Run configuration (TOML): backend, robot and camera YAML, serial ports, alerts.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Landmarks to visit, comma-separated (default: the file's patrol order).
    #[arg(long, value_delimiter = ',')]
    order: Vec<String>,
    /// Completed rounds to run (rounds aborted for the battery are resumed and do not count).
    #[arg(long, default_value_t = 1)]
    rounds: usize,
    /// Start a round every N minutes (simulated time on the simulator); without it rounds run back to back.
    #[arg(long, conflicts_with = "now")]
    every_min: Option<f64>,
    /// Start at once (the default).
    #[arg(long)]
    now: bool,
    /// Seed of the simulator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Battery state of charge at the start, 0..1.
    #[arg(long, default_value_t = 0.9)]
    start_soc: f64,
    /// Viewpoint of the fall detector.
    #[arg(long, value_enum, default_value = "human")]
    pov: Pov,
    /// Fall classifier.
    #[arg(long, value_enum, default_value = "rules")]
    classifier: ClassifierArg,
    /// MLP weights for --classifier mlp.
    #[arg(long)]
    mlp: Option<PathBuf>,
    /// Pose model (.onnx).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Inference backend.
    #[arg(long, default_value = "auto")]
    backend: BackendChoice,
    /// Responder address for alerts (repeat for several).
    #[arg(long = "alert-to")]
    alert_to: Vec<String>,
    /// SMTP server for alerts (default: .eml files in OUT/alerts).
    #[arg(long)]
    smtp_url: Option<String>,
    /// Output folder.
    #[arg(long, default_value = "out/patrol")]
    out: PathBuf,
}

/// The TOML run configuration.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RunConfig {
    /// "sim" (default) or "hardware".
    #[serde(default)]
    backend: Option<String>,
    /// The robot's omobot.yaml (geometry, speed limits, ports).
    robot_yaml: Option<PathBuf>,
    /// The camera's ROS camera_info YAML.
    camera_yaml: Option<PathBuf>,
    #[serde(default)]
    hardware: HardwareSection,
    #[serde(default)]
    alerts: AlertSection,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct HardwareSection {
    motor_port: Option<String>,
    motor_baud: Option<u32>,
    encoder_port: Option<String>,
    encoder_baud: Option<u32>,
    lidar_port: Option<String>,
    lidar_baud: Option<u32>,
    camera_dir: Option<PathBuf>,
    volts_per_count: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct AlertSection {
    #[serde(default)]
    to: Vec<String>,
    smtp_url: Option<String>,
}

fn read(path: &Path) -> anyhow::Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))
}

fn load_world(args: &PatrolArgs) -> anyhow::Result<World> {
    let mut world = match &args.map {
        Some(map_path) => {
            let map = OccupancyGrid::load(map_path).with_context(|| format!("map {}", map_path.display()))?;
            let Some(lpath) = &args.landmarks else { bail!("--map needs --landmarks") };
            let landmarks = Landmarks::from_json(&read(lpath)?).with_context(|| format!("landmarks {}", lpath.display()))?;
            World::new(map, landmarks, Vec::new())
        }
        None => {
            let mut w = World::builtin_home();
            if let Some(lpath) = &args.landmarks {
                w.landmarks = Landmarks::from_json(&read(lpath)?).with_context(|| format!("landmarks {}", lpath.display()))?;
            }
            w
        }
    };
    if let Some(p) = &args.people {
        world.people = people_from_json(&read(p)?).with_context(|| format!("people {}", p.display()))?;
    }
    Ok(world)
}

fn detector(args: &PatrolArgs, camera: Option<PinholeCamera>) -> anyhow::Result<FallDetector> {
    let model = resolve_model(args.model.as_deref())?;
    let estimator =
        PoseEstimator::load(&model, args.backend, DetectConfig::default()).with_context(|| format!("loading {}", model.display()))?;
    let classifier: Box<dyn FallClassifier + Send> = match args.classifier {
        ClassifierArg::Rules => Box::new(FallRules::default()),
        ClassifierArg::Mlp => Box::new(FallMlp::load(&resolve_mlp(args.mlp.as_deref())?)?),
    };
    Ok(FallDetector {
        estimator,
        classifier,
        viewpoint: if args.pov == Pov::Human { Viewpoint::Human } else { Viewpoint::Robot },
        camera,
        samples: 5,
        fallback_range_m: (1.0, 4.0),
        search: ViewSearch::Ranked { rank_input_size: 320 },
    })
}

pub fn run(args: PatrolArgs) -> anyhow::Result<ExitCode> {
    if !(0.0..=1.0).contains(&args.start_soc) || args.rounds == 0 {
        bail!("--start-soc must be in [0, 1] and --rounds at least 1");
    }
    if args.every_min.is_some_and(|m| !(m.is_finite() && m > 0.0)) {
        bail!("--every-min must be positive");
    }
    let run_config: RunConfig = match &args.config {
        Some(p) => toml::from_str(&read(p)?).with_context(|| format!("config {}", p.display()))?,
        None => RunConfig::default(),
    };
    let robot = run_config
        .robot_yaml
        .as_ref()
        .map(|p| read(p).and_then(|t| RobotConfig::from_omobot_yaml(&t).with_context(|| format!("robot config {}", p.display()))))
        .transpose()?;
    let camera = run_config
        .camera_yaml
        .as_ref()
        .map(|p| read(p).and_then(|t| PinholeCamera::from_ros_yaml(&t).with_context(|| format!("camera {}", p.display()))))
        .transpose()?;
    let world = load_world(&args)?;
    let order = if args.order.is_empty() { world.landmarks.order() } else { args.order.clone() };
    let geometry = robot.as_ref().map_or_else(MecanumGeometry::default, |r| r.geometry);
    let mut mission = MissionConfig::default();
    if let Some(r) = &robot {
        mission.lethal_m = r.body_radius_m + 0.001;
        mission.inflation_m = r.body_radius_m + r.collision_clearance_m;
        mission.safety = SafetyConfig { body_radius_m: r.body_radius_m, ..SafetyConfig::default() };
        mission.follower = FollowerConfig {
            max_vx_m_s: r.max_speed_x_m_s,
            max_vy_m_s: r.max_speed_y_m_s,
            max_wz_rad_s: r.max_speed_w_rad_s,
            ..FollowerConfig::default()
        };
    }
    if let Some(b) = world.landmarks.battery {
        mission.battery = b;
    }
    std::fs::create_dir_all(args.out.join("frames")).with_context(|| format!("creating {}", args.out.display()))?;
    mission.frames_dir = Some(args.out.join("frames"));
    let start = world.landmarks.dock.or(world.landmarks.home).map(|q| q.pose()).unwrap_or_else(|| Pose2::new(0.0, 0.0, 0.0));
    let det = detector(&args, camera.clone())?;
    let map = world.map.clone();
    let landmarks = world.landmarks.clone();
    let alert_to = if args.alert_to.is_empty() { run_config.alerts.to.clone() } else { args.alert_to.clone() };
    let smtp_url = args.smtp_url.clone().or(run_config.alerts.smtp_url.clone());
    match run_config.backend.as_deref().unwrap_or("sim") {
        "sim" => {
            // Without --images: bus.jpg of assets/images (zidane.jpg's close-up has a box wider than
            // tall, which the paper's rule counts as a fall, so it is not an "upright" photo).
            let images = match &args.images {
                Some(dir) => ImageBank::from_path(dir).with_context(|| format!("images {}", dir.display()))?,
                None => ImageBank {
                    upright: vec![
                        find_in_checkout("assets/images/bus.jpg")
                            .context("no --images given and assets/images/bus.jpg not found; pass --images DIR")?,
                    ],
                    fallen: Vec::new(),
                },
            };
            let sim_camera = match &camera {
                Some(c) => c.clone(),
                None => PinholeCamera::from_hfov(omobot_core::OMOBOT_CAMERA_HFOV_RAD, 1280, 720)?,
            };
            let mut sim_config = SimConfig::omobot(args.seed, start, args.start_soc)?;
            sim_config.geometry = geometry;
            sim_config.body_radius_m = mission.safety.body_radius_m;
            sim_config.camera = sim_camera;
            if let Some(r) = &robot {
                sim_config.lidar_range_m = r.lidar_range_m;
            }
            let sim = SimBackend::new(world, images, sim_config)?;
            let patrol = Patrol::new(sim, map, landmarks, Some(det), mission, start);
            rounds(&args, patrol, &order, &alert_to, smtp_url.as_deref(), |p: &Patrol<SimBackend>| {
                let b = p.backend();
                SimTruth {
                    trajectory: b.trajectory.iter().map(|t| (t.1, t.2)).collect(),
                    collisions: b.collisions,
                    world: Some(b.world().clone()),
                }
            })
        }
        "hardware" => {
            let r = robot.as_ref().context("backend = \"hardware\" needs robot_yaml (ports, baud rates, geometry) in the config")?;
            let h = &run_config.hardware;
            let cfg = HardwareConfig {
                motor_port: (h.motor_port.clone().unwrap_or(r.motor_serial_port.clone()), h.motor_baud.unwrap_or(r.motor_baud_rate)),
                encoder_port: (
                    h.encoder_port.clone().unwrap_or(r.encoder_serial_port.clone()),
                    h.encoder_baud.unwrap_or(r.encoder_baud_rate),
                ),
                lidar_port: (h.lidar_port.clone().unwrap_or("/dev/ttyUSB0".into()), h.lidar_baud.unwrap_or(r.lidar_baud_rate)),
                camera_dir: h.camera_dir.clone(),
                volts_per_count: h.volts_per_count.context("[hardware] volts_per_count (the encoder board's ADC scale) is required")?,
                geometry,
                motors: WheelMotorModels::omobot_published(),
                beams: 450,
            };
            let hw = HardwareBackend::open(cfg)?;
            let patrol = Patrol::new(hw, map, landmarks, Some(det), mission, start);
            rounds(&args, patrol, &order, &alert_to, smtp_url.as_deref(), |_| SimTruth::default())
        }
        other => bail!("backend `{other}` is not sim or hardware"),
    }
}

/// What only the simulator knows: the true path, collisions and the world.
#[derive(Default)]
struct SimTruth {
    trajectory: Vec<(f64, f64)>,
    collisions: usize,
    world: Option<World>,
}

fn rounds<B: RobotBackend>(
    args: &PatrolArgs,
    mut patrol: Patrol<B>,
    order: &[String],
    alert_to: &[String],
    smtp_url: Option<&str>,
    truth: impl Fn(&Patrol<B>) -> SimTruth,
) -> anyhow::Result<ExitCode> {
    let outbox = Outbox::open(&args.out.join("outbox"), RetryPolicy::default())?;
    let to = if alert_to.is_empty() { vec!["responder@localhost".to_string()] } else { alert_to.to_vec() };
    let mut sink = crate::alert_cmd::build_sink("omobot <omobot@localhost>", &to, smtp_url, &args.out.join("alerts"))?;
    let wall = Instant::now();
    let mut completed = 0usize;
    let mut reports: Vec<RoundReport> = Vec::new();
    let mut attempts = 0usize;
    while completed < args.rounds && attempts < args.rounds * 4 {
        attempts += 1;
        let round_wall = Instant::now();
        let report = patrol.run_round(order)?;
        let sim_s = report.ended_s - report.started_s;
        println!(
            "round {}: {} — {:.0} s simulated ({:.0} s charging), {:.1} m, {} frame(s), {:.1} s wall",
            report.round,
            serde_json::to_value(&report.outcome)?["outcome"].as_str().unwrap_or("?"),
            sim_s,
            report.charged_s,
            report.distance_m,
            report.frames.len(),
            round_wall.elapsed().as_secs_f64()
        );
        for (t, e) in &report.events {
            println!("  {t:>7.1} s  {e}");
        }
        let log = args.out.join(format!("round-{}.json", report.round));
        std::fs::write(&log, serde_json::to_string_pretty(&report)? + "\n").with_context(|| format!("writing {}", log.display()))?;
        for alert in alerts_for(&report, now_unix_s()) {
            let image = match &report.outcome {
                omobot_patrol::RoundOutcome::PersonFallen { frame: Some(f), .. } if matches!(alert.kind, omobot_alert::AlertKind::Fall) => {
                    Some(std::fs::read(f).with_context(|| format!("reading {}", f.display()))?)
                }
                _ => None,
            };
            let queued = outbox.enqueue(&alert, image.as_deref(), now_unix_s())?;
            println!("  alert: {} ({queued:?})", alert.kind.headline());
        }
        let flushed = outbox.flush(sink.as_mut(), now_unix_s())?;
        for (id, why) in &flushed.failed {
            eprintln!("  alert {id} not delivered yet: {why} (kept in the outbox)");
        }
        if !matches!(report.outcome, omobot_patrol::RoundOutcome::AbortedForBattery) {
            completed += 1;
        }
        reports.push(report);
        if completed < args.rounds
            && let Some(m) = args.every_min
        {
            let elapsed = reports.last().map_or(0.0, |r| r.ended_s - r.started_s);
            patrol.wait((m * 60.0 - elapsed).max(0.0))?;
        }
    }
    let t = truth(&patrol);
    let png = args.out.join("patrol.png");
    plot(&patrol, &reports, &t, &png)?;
    println!(
        "{completed} round(s) in {:.0} s simulated, {:.1} s wall; {} collision(s); wrote {}/round-*.json and {}",
        reports.last().map_or(0.0, |r| r.ended_s) - reports.first().map_or(0.0, |r| r.started_s),
        wall.elapsed().as_secs_f64(),
        t.collisions,
        args.out.display(),
        png.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn plot<B: RobotBackend>(patrol: &Patrol<B>, reports: &[RoundReport], truth: &SimTruth, path: &Path) -> anyhow::Result<()> {
    init_fonts();
    let map = patrol.map();
    let (x0, y0, x1, y1) = map.bounds_m();
    let scale = 900.0 / (x1 - x0).max(y1 - y0);
    let size = (((x1 - x0) * scale) as u32 + 80, ((y1 - y0) * scale) as u32 + 80);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err(path))?;
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err(path))?;
    chart.configure_mesh().disable_mesh().x_desc("x (m)").y_desc("y (m)").draw().map_err(plot_err(path))?;
    let r = map.resolution_m;
    let grey = RGBColor(60, 60, 60);
    let unknown = RGBColor(200, 200, 200);
    chart
        .draw_series((0..map.height).flat_map(|j| (0..map.width).map(move |i| (i, j))).filter_map(|(i, j)| {
            let (cx, cy) = map.centre_of(i, j);
            let colour = match map.get(i, j) {
                omobot_patrol::Cell::Occupied => grey,
                omobot_patrol::Cell::Unknown => unknown,
                omobot_patrol::Cell::Free => return None,
            };
            Some(Rectangle::new([(cx - r / 2.0, cy - r / 2.0), (cx + r / 2.0, cy + r / 2.0)], colour.filled()))
        }))
        .map_err(plot_err(path))?;
    if let Some(w) = &truth.world {
        // What the map does not show (a blocked doorway).
        chart
            .draw_series(
                (0..w.truth.height)
                    .flat_map(|j| (0..w.truth.width).map(move |i| (i, j)))
                    .filter(|&(i, j)| w.truth.get(i, j) == omobot_patrol::Cell::Occupied && map.get(i, j) != omobot_patrol::Cell::Occupied)
                    .map(|(i, j)| {
                        let (cx, cy) = w.truth.centre_of(i, j);
                        Rectangle::new([(cx - r / 2.0, cy - r / 2.0), (cx + r / 2.0, cy + r / 2.0)], RGBColor(150, 60, 0).filled())
                    }),
            )
            .map_err(plot_err(path))?;
        for p in &w.people {
            let colour = if p.state == omobot_patrol::PersonState::Fallen { RED } else { GREEN };
            chart
                .draw_series(p.circles().into_iter().map(|(x, y, _)| Circle::new((x, y), 6, colour.filled())))
                .map_err(plot_err(path))?
                .label(format!("{} ({:?})", p.name, p.state).to_lowercase())
                .legend(move |(x, y)| Circle::new((x + 8, y), 5, colour.filled()));
        }
    }
    if !truth.trajectory.is_empty() {
        chart
            .draw_series(LineSeries::new(truth.trajectory.iter().copied(), BLUE.stroke_width(2)))
            .map_err(plot_err(path))?
            .label("true path")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLUE.stroke_width(2)));
    }
    let est: Vec<(f64, f64)> = reports.iter().flat_map(|r| r.trajectory.iter().map(|t| (t.1, t.2))).collect();
    chart
        .draw_series(LineSeries::new(est, RGBColor(255, 140, 0).stroke_width(1)))
        .map_err(plot_err(path))?
        .label("estimated path")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RGBColor(255, 140, 0)));
    let lm = patrol_landmarks(patrol.landmarks());
    chart
        .draw_series(lm.iter().map(|(name, x, y)| {
            EmptyElement::at((*x, *y))
                + Cross::new((0, 0), 6, BLACK.stroke_width(2))
                + Text::new(name.clone(), (6, -14), ("sans-serif", 15))
        }))
        .map_err(plot_err(path))?;
    finish(&mut chart, &root, SeriesLabelPosition::UpperRight, path)
}

fn patrol_landmarks(l: &Landmarks) -> Vec<(String, f64, f64)> {
    let mut out: Vec<(String, f64, f64)> = l.landmarks.iter().map(|(n, p)| (n.clone(), p.x, p.y)).collect();
    if let Some(d) = l.dock {
        out.push(("dock".into(), d.x, d.y));
    }
    out
}
