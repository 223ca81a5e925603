//! `omobot trajectory`: the paper's circle experiment ([`omobot_drive::CircleExperiment`]) on a
//! simulated base whose wheels follow the motor curves logged on the real robot, driven open loop
//! with and without system identification. This module maps the arguments, prints and plots.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, ValueEnum};
use omobot_drive::{
    CircleController, CircleErrors, CircleExperiment, CircleMode, CircleRun, MecanumGeometry, ModelForm, MotorLog, RobotConfig,
};
use plotters::prelude::*;
use serde::Serialize;

use crate::data_path::data_file;
use crate::plot::{finish, init_fonts, plot_err, write_png};

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum Which {
    /// With system identification.
    Sysid,
    /// The linear baseline.
    Linear,
    /// Both, side by side.
    Both,
}

impl Which {
    fn controllers(self) -> &'static [CircleController] {
        match self {
            Self::Sysid => &[CircleController::Sysid],
            Self::Linear => &[CircleController::Linear],
            Self::Both => &[CircleController::Sysid, CircleController::Linear],
        }
    }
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
    mode: CircleMode,
    /// Motor log giving both the simulated wheels' curves and the fits (default: the robot's pwmX_vs_W.csv in the data folder).
    #[arg(long)]
    log: Option<PathBuf>,
    /// Robot configuration (the robot's omobot.yaml) for the wheel geometry; default: the Omobot's values.
    #[arg(long)]
    robot_config: Option<PathBuf>,
    /// Model form of the identified controller.
    #[arg(long, value_enum, default_value = "speed")]
    model: ModelForm,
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

/// One run as printed in the JSON (the path only goes to the plot).
#[derive(Serialize)]
struct RunJson<'a> {
    controller: &'static str,
    #[serde(flatten)]
    errors: &'a CircleErrors,
}

fn plot(exp: &CircleExperiment, runs: &[CircleRun], path: &std::path::Path) -> anyhow::Result<()> {
    init_fonts();
    let r = exp.radius_m;
    let extent = runs.iter().flat_map(|run| run.path_m.iter()).fold(r * 1.3, |m, (x, y)| m.max(x.abs()).max((y - r).abs()));
    write_png(path, (900, 900), |root| {
        root.fill(&WHITE).map_err(plot_err(path))?;
        let mut chart = ChartBuilder::on(root)
            .caption(format!("circle r = {r} m, {} m/s, open loop", exp.speed_m_s), ("sans-serif", 24))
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
                .draw_series(LineSeries::new(run.path_m.iter().copied(), colour.stroke_width(2)))
                .map_err(plot_err(path))?
                .label(format!("{} (RMS {:.3} m)", run.controller.name(), run.errors.rms_deviation_m))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour));
        }
        finish(&mut chart, root, SeriesLabelPosition::MiddleRight, path)
    })
}

pub fn run(args: TrajectoryArgs) -> anyhow::Result<ExitCode> {
    let geometry = match &args.robot_config {
        Some(p) => RobotConfig::read(p).with_context(|| format!("robot config {}", p.display()))?.geometry,
        None => MecanumGeometry::default(),
    };
    let exp = CircleExperiment {
        radius_m: args.circle_radius_m,
        speed_m_s: args.speed_m_s,
        laps: args.laps,
        mode: args.mode,
        model_form: args.model,
        noise_frac: args.noise,
        seed: args.seed,
        dt_s: args.dt_s,
        geometry,
    };
    exp.steps()?;
    let log_path = match &args.log {
        Some(p) => p.clone(),
        None => data_file("omobot_js/extra/pwmX_vs_W.csv")
            .context("no --log given and omobot_js/extra/pwmX_vs_W.csv not found under $OMOBOT_DATA or ../shared/data")?,
    };
    let log = MotorLog::read(&log_path)?;
    let runs = args.controller.controllers().iter().map(|&c| exp.run(&log, c)).collect::<Result<Vec<_>, _>>()?;
    if args.json {
        let runs: Vec<RunJson> = runs.iter().map(|r| RunJson { controller: r.controller.name(), errors: &r.errors }).collect();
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
            let e = &r.errors;
            println!("{:<10}{:>18.4}{:>18.4}{:>22.4}", r.controller.name(), e.rms_deviation_m, e.max_deviation_m, e.final_position_error_m);
        }
    }
    if let Some(p) = &args.plot {
        plot(&exp, &runs, p)?;
    }
    Ok(ExitCode::SUCCESS)
}
