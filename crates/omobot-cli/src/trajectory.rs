//! `omobot trajectory`: the paper's circle experiment on a simulated base whose wheels follow the
//! motor curves logged on the real robot, driven open loop with and without system identification.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use omobot_drive::sim::DriveSim;
use omobot_drive::{
    BodyTwist, LinearController, MecanumGeometry, MotorLog, Pose2, RobotConfig, SysIdController, WheelController, WheelMotorModels,
};
use plotters::prelude::*;
use serde::Serialize;

use crate::data_path::data_file;
use crate::fit_motors::Form;
use crate::plot::{init_fonts, plot_err};

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum Which {
    /// With system identification.
    Sysid,
    /// The linear baseline.
    Linear,
    /// Both, side by side.
    Both,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Translate around the circle with a fixed heading (every wheel's speed varies over the lap).
    Translate,
    /// Drive forward while turning (a constant twist).
    Turn,
}

#[derive(Args)]
pub struct TrajectoryArgs {
    /// Circle radius, metres.
    #[arg(long, default_value_t = 0.65)]
    circle_radius_m: f64,
    /// Tangential speed, m/s.
    #[arg(long, default_value_t = 0.1)]
    speed_m_s: f64,
    /// Number of laps.
    #[arg(long, default_value_t = 1.0)]
    laps: f64,
    /// Controller(s) to run.
    #[arg(long, value_enum, default_value = "both")]
    controller: Which,
    /// How the circle is driven.
    #[arg(long, value_enum, default_value = "translate")]
    mode: Mode,
    /// Motor log giving both the simulated wheels' curves and the fits (default: the robot's pwmX_vs_W.csv in the data folder).
    #[arg(long)]
    log: Option<PathBuf>,
    /// Robot configuration (the robot's omobot.yaml) for the wheel geometry; default: the Omobot's values.
    #[arg(long)]
    robot_config: Option<PathBuf>,
    /// Model form of the identified controller.
    #[arg(long, value_enum, default_value = "speed")]
    model: Form,
    /// Multiplicative wheel-speed noise (standard deviation).
    #[arg(long, default_value_t = 0.02)]
    noise: f64,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Time step, seconds.
    #[arg(long, default_value_t = 0.01)]
    dt_s: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// PNG with the desired circle and the driven paths.
    #[arg(long)]
    plot: Option<PathBuf>,
}

#[derive(Serialize)]
struct RunResult {
    controller: &'static str,
    rms_deviation_m: f64,
    max_deviation_m: f64,
    final_position_error_m: f64,
    #[serde(skip)]
    path: Vec<(f64, f64)>,
}

/// The open-loop body command at time t for a circle centred at (0, R) starting at the origin.
fn command_at(mode: Mode, radius_m: f64, speed_m_s: f64, t_s: f64) -> BodyTwist {
    let omega = speed_m_s / radius_m;
    match mode {
        Mode::Translate => {
            let phase = omega * t_s;
            BodyTwist { vx_m_s: speed_m_s * phase.cos(), vy_m_s: speed_m_s * phase.sin(), wz_rad_s: 0.0 }
        }
        Mode::Turn => BodyTwist { vx_m_s: speed_m_s, vy_m_s: 0.0, wz_rad_s: omega },
    }
}

fn simulate(
    args: &TrajectoryArgs,
    log: &MotorLog,
    geometry: MecanumGeometry,
    name: &'static str,
    controller: &dyn WheelController,
) -> anyhow::Result<RunResult> {
    let mut sim = DriveSim::new(geometry, log, args.noise, args.seed).context("the log must have at least two PWM values per wheel")?;
    let duration_s = args.laps * std::f64::consts::TAU * args.circle_radius_m / args.speed_m_s;
    let steps = (duration_s / args.dt_s).ceil() as usize;
    let centre = (0.0, args.circle_radius_m);
    let mut path = vec![(0.0, 0.0)];
    let (mut sum_sq, mut max_dev) = (0.0, 0.0f64);
    let mut pose = Pose2::default();
    for k in 0..steps {
        let t = k as f64 * args.dt_s;
        let cmd = controller.command(&geometry, &command_at(args.mode, args.circle_radius_m, args.speed_m_s, t));
        pose = sim.step(&cmd, args.dt_s);
        let dev = ((pose.x_m - centre.0).hypot(pose.y_m - centre.1) - args.circle_radius_m).abs();
        sum_sq += dev * dev;
        max_dev = max_dev.max(dev);
        path.push((pose.x_m, pose.y_m));
    }
    // Where the robot should be at the end.
    let phase = args.speed_m_s / args.circle_radius_m * steps as f64 * args.dt_s;
    let want = (args.circle_radius_m * phase.sin(), args.circle_radius_m * (1.0 - phase.cos()));
    Ok(RunResult {
        controller: name,
        rms_deviation_m: (sum_sq / steps.max(1) as f64).sqrt(),
        max_deviation_m: max_dev,
        final_position_error_m: (pose.x_m - want.0).hypot(pose.y_m - want.1),
        path,
    })
}

fn plot(args: &TrajectoryArgs, runs: &[RunResult], path: &std::path::Path) -> anyhow::Result<()> {
    init_fonts();
    let r = args.circle_radius_m;
    let extent = runs.iter().flat_map(|run| run.path.iter()).fold(r * 1.3, |m, (x, y)| m.max(x.abs()).max((y - r).abs()));
    let root = BitMapBackend::new(path, (900, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err(path))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("circle r = {r} m, {} m/s, open loop", args.speed_m_s), ("sans-serif", 24))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(-extent..extent, (r - extent)..(r + extent))
        .map_err(plot_err(path))?;
    chart.configure_mesh().x_desc("x (m)").y_desc("y (m)").draw().map_err(plot_err(path))?;
    let circle = (0..=360).map(|d| {
        let a = f64::from(d).to_radians();
        (r * a.sin(), r - r * a.cos())
    });
    chart
        .draw_series(LineSeries::new(circle, BLACK.stroke_width(2)))
        .map_err(plot_err(path))?
        .label("desired")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    for (run, colour) in runs.iter().zip([RED, BLUE]) {
        chart
            .draw_series(LineSeries::new(run.path.iter().copied(), colour.stroke_width(2)))
            .map_err(plot_err(path))?
            .label(format!("{} (RMS {:.3} m)", run.controller, run.rms_deviation_m))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour));
    }
    chart.configure_series_labels().background_style(WHITE).border_style(BLACK).draw().map_err(plot_err(path))?;
    root.present().map_err(plot_err(path))?;
    Ok(())
}

pub fn run(args: TrajectoryArgs) -> anyhow::Result<ExitCode> {
    if !(args.circle_radius_m > 0.0 && args.speed_m_s > 0.0 && args.laps > 0.0 && args.dt_s > 0.0 && args.noise >= 0.0) {
        bail!("radius, speed, laps and dt must be positive, noise non-negative");
    }
    let log_path = match &args.log {
        Some(p) => p.clone(),
        None => data_file("omobot_js/extra/pwmX_vs_W.csv")
            .context("no --log given and omobot_js/extra/pwmX_vs_W.csv not found under $OMOBOT_DATA or ../shared/data")?,
    };
    let log = MotorLog::read(&log_path)?;
    let geometry = match &args.robot_config {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            RobotConfig::from_omobot_yaml(&text).with_context(|| format!("robot config {}", p.display()))?.geometry
        }
        None => MecanumGeometry::default(),
    };
    let models = WheelMotorModels::fit(&log, args.model.into())?;
    let sysid = SysIdController { models, max_pwm: 255.0 };
    let linear = LinearController::from_log(&log, 255.0).context("the log has no spread of wheel speeds")?;
    let mut runs = Vec::new();
    if args.controller != Which::Linear {
        runs.push(simulate(&args, &log, geometry, "sysid", &sysid)?);
    }
    if args.controller != Which::Sysid {
        runs.push(simulate(&args, &log, geometry, "linear", &linear)?);
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string(
                &serde_json::json!({"log": log_path.display().to_string(), "mode": args.mode, "radius_m": args.circle_radius_m, "speed_m_s": args.speed_m_s, "seed": args.seed, "runs": runs})
            )?
        );
    } else {
        println!(
            "circle r = {} m at {} m/s ({:?} laps, seed {}), wheels from {}",
            args.circle_radius_m,
            args.speed_m_s,
            args.laps,
            args.seed,
            log_path.display()
        );
        println!("{:<10}{:>18}{:>18}{:>22}", "controller", "RMS deviation m", "max deviation m", "final position err m");
        for r in &runs {
            println!("{:<10}{:>18.4}{:>18.4}{:>22.4}", r.controller, r.rms_deviation_m, r.max_deviation_m, r.final_position_error_m);
        }
    }
    if let Some(p) = &args.plot {
        plot(&args, &runs, p)?;
    }
    Ok(ExitCode::SUCCESS)
}
