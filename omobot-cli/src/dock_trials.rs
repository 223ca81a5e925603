//! `omobot dock-trials`: seeded ArUco docking approaches in the simulator (issue #14): each frame
//! rendered through the camera model, detected by OpenCV's ArUco module and posed by `solvePnP`,
//! the final-approach controller driving a base with wheel error. Prints the summary and plots the
//! paths.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use omobot_core::{MAX_CONFIG_FILE_BYTES, PinholeCamera, read_bounded_text};
use omobot_dock::{DockFailure, DockOutcome, DockSimConfig, MAX_TRIALS, MAX_WORKERS, TrialReport, percentile, run_trials_with};
use plotters::prelude::*;

use crate::data_path::data_file;
use crate::plot::{finish, init_fonts, plot_err, write_png};

/// The committed photo behind the marker.
const BACKGROUND: &[u8] = include_bytes!("../../assets/images/bus.jpg");

/// Arguments of `omobot dock-trials`.
#[derive(Args)]
pub struct DockTrialsArgs {
    /// Approaches to run (at most 100000).
    #[arg(long, default_value_t = 100)]
    count: usize,
    /// Seed of the start poses, wheel errors and image nuisance.
    #[arg(long, default_value_t = 14)]
    seed: u64,
    /// The camera's ROS camera_info YAML (default: the data's omobot_js/config/camera_0.yaml).
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Worker threads (1–16).
    #[arg(long, default_value_t = 2)]
    workers: usize,
    /// Write the true paths as a PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
}

pub fn run(args: DockTrialsArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(args.count <= MAX_TRIALS, "--count must be at most {MAX_TRIALS}");
    anyhow::ensure!((1..=MAX_WORKERS).contains(&args.workers), "--workers must be in 1..={MAX_WORKERS}");
    let path = match args.camera {
        Some(p) => p,
        None => data_file("omobot_js/config/camera_0.yaml")
            .context("no camera calibration: pass --camera or set OMOBOT_DATA to the folder holding omobot_js/config/camera_0.yaml")?,
    };
    let text = read_bounded_text(&path, MAX_CONFIG_FILE_BYTES).with_context(|| format!("reading {}", path.display()))?;
    let camera = PinholeCamera::from_ros_yaml(&text).with_context(|| format!("camera calibration {}", path.display()))?;
    let background = image::load_from_memory(BACKGROUND).context("decoding the background photo")?.to_rgb8();
    let config = DockSimConfig { workers: args.workers, ..DockSimConfig::new(camera, background) };
    let frame = config.frame_camera()?;
    println!(
        "{} approaches, seed {}, camera {} rendered at {}x{}, {} Hz; start within {} m, ±{:.0}° bearing and heading",
        args.count,
        args.seed,
        path.display(),
        frame.width,
        frame.height,
        config.frame_rate_hz,
        config.start.max_distance_m,
        config.start.max_bearing_rad.to_degrees()
    );
    let mut done = 0;
    let report = run_trials_with(&config, args.count, args.seed, |i, t| {
        done += 1;
        println!(
            "[{done}/{}] trial {i}: start ({:+.2}, {:+.2}) m {:+.0}° → {}, {:.1} mm {:.2}° in {:.0} s",
            args.count,
            t.start.x_m,
            t.start.y_m,
            t.start.theta_rad.to_degrees(),
            outcome_name(&t.outcome),
            t.position_error_m * 1e3,
            t.heading_error_rad.to_degrees(),
            t.time_s
        );
    })?;
    print_summary(&report);
    if let Some(p) = &args.plot {
        plot(&report, p)?;
        println!("paths written to {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn outcome_name(o: &DockOutcome) -> String {
    match o {
        DockOutcome::Docked { retries, .. } => format!("docked ({retries} retries)"),
        DockOutcome::GaveUp(f) => format!("gave up: {f}"),
    }
}

fn print_summary(report: &TrialReport) {
    let pos = report.docked_position_errors_m();
    let head = report.docked_heading_errors_rad();
    let q = |v: &[f64], p: f64, s: f64| percentile(v, p).map_or("-".to_owned(), |x| format!("{:.2}", x * s));
    println!(
        "success: {}/{} = {:.1} % (docked within {:.0} mm and {:.1}° of the true docked pose)",
        report.successes(),
        report.trials.len(),
        100.0 * report.success_rate(),
        report.success_position_m * 1e3,
        report.success_heading_rad.to_degrees()
    );
    println!(
        "position error of the {} docked (mm): median {}, 95th {}, max {}",
        pos.len(),
        q(&pos, 0.5, 1e3),
        q(&pos, 0.95, 1e3),
        q(&pos, 1.0, 1e3)
    );
    let deg = 1f64.to_degrees();
    println!("heading error (°): median {}, 95th {}, max {}", q(&head, 0.5, deg), q(&head, 0.95, deg), q(&head, 1.0, deg));
    let retries = report.docked_retries();
    println!(
        "retries: {} in all, {} approaches needed one or more",
        retries.iter().sum::<u32>(),
        retries.iter().filter(|r| **r > 0).count()
    );
    let failures =
        [DockFailure::MarkerNotSeen, DockFailure::TooManyRetries, DockFailure::Timeout, DockFailure::StepLimit, DockFailure::InvalidTime];
    let gave_up: Vec<String> =
        failures.iter().map(|f| (f, report.gave_up(*f))).filter(|(_, n)| *n > 0).map(|(f, n)| format!("{f}: {n}")).collect();
    println!("gave up: {}", if gave_up.is_empty() { "none".to_owned() } else { gave_up.join(", ") });
}

fn plot(report: &TrialReport, path: &std::path::Path) -> anyhow::Result<()> {
    init_fonts();
    write_png(path, (900, 900), |root| {
        root.fill(&WHITE).map_err(plot_err(path))?;
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!("{} docking approaches (dock frame), {:.0} % docked", report.trials.len(), 100.0 * report.success_rate()),
                ("sans-serif", 24),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-1.6..0.5, -1.05..1.05)
            .map_err(plot_err(path))?;
        chart.configure_mesh().x_desc("x towards the wall (m)").y_desc("y (m)").draw().map_err(plot_err(path))?;
        for (i, t) in report.trials.iter().enumerate() {
            let colour = if report.is_success(t) { BLUE.mix(0.5) } else { RED.mix(0.9) };
            let series = chart
                .draw_series(LineSeries::new(t.path.iter().map(|p| (p.x_m, p.y_m)), colour.stroke_width(1)))
                .map_err(plot_err(path))?;
            if i == 0 {
                series.label("true path").legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE));
            }
        }
        chart
            .draw_series(report.trials.iter().map(|t| Circle::new((t.start.x_m, t.start.y_m), 3, BLACK.filled())))
            .map_err(plot_err(path))?
            .label("start")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLACK.filled()));
        chart
            .draw_series([Rectangle::new([(0.35, -0.07), (0.37, 0.07)], BLACK.filled())])
            .map_err(plot_err(path))?
            .label("marker")
            .legend(|(x, y)| Rectangle::new([(x, y - 4), (x + 20, y + 4)], BLACK.filled()));
        finish(&mut chart, root, SeriesLabelPosition::UpperLeft, path)
    })
}
