//! `omobot patrol`: patrol rounds on the built-in simulator (default: the built-in home) or on the
//! robot's boards, with the real pose model deciding from the camera's frames; writes a JSON log
//! per round, a map PNG with the trajectory, the decisive frames, and alerts through the outbox.
//! The run itself is [`omobot_patrol::PatrolRunner`]; this maps the arguments, prints and plots.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use clap::Args;
use omobot_patrol::{DetectorOptions, Landmarks, Patrol, PatrolRunner, RobotBackend, RoundReport, RunnerOptions, Schedule, World};
use omobot_vision::{BackendChoice, ClassifierKind, Pov};
use plotters::prelude::*;

use crate::cli_args::AlertArgs;
use crate::plot::{finish, init_fonts, plot_err, write_png};
use crate::round_print::{print_deliveries, print_round, print_shutdown};
use crate::sim_world::SimWorldArgs;

#[derive(Args)]
pub struct PatrolArgs {
    #[command(flatten)]
    world: SimWorldArgs,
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
    #[arg(long, value_enum, default_value = "mlp")]
    classifier: ClassifierKind,
    /// MLP weights for --classifier mlp.
    #[arg(long)]
    mlp: Option<PathBuf>,
    /// Pose model (.onnx).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Inference backend.
    #[arg(long, default_value = "auto")]
    backend: BackendChoice,
    #[command(flatten)]
    alerts: AlertArgs,
    /// Finish docking with the ArUco final approach on the dock's marker (the simulator draws the
    /// marker into its camera frames; the real detector and controller dock the robot).
    #[cfg(feature = "opencv")]
    #[arg(long)]
    dock_marker: bool,
    /// Output folder.
    #[arg(long, default_value = "out/patrol")]
    out: PathBuf,
}

/// The final approach `--dock-marker` asks for.
#[cfg(feature = "opencv")]
fn dock_approach(args: &PatrolArgs) -> Option<omobot_patrol::DockApproachFactory> {
    args.dock_marker.then(|| omobot_dock::marker_dock_factory(omobot_dock::MarkerApproachConfig::default(), Default::default()))
}

/// Without OpenCV there is no final approach: the patrol docks by driving to the dock pose.
#[cfg(not(feature = "opencv"))]
fn dock_approach(_: &PatrolArgs) -> Option<omobot_patrol::DockApproachFactory> {
    None
}

pub fn run(args: PatrolArgs) -> anyhow::Result<ExitCode> {
    let schedule = Schedule::new(args.rounds, args.every_min.map(|m| m * 60.0))?;
    let (config, world, images) = args.world.load()?;
    let detector = DetectorOptions {
        model: args.model.clone(),
        backend: args.backend,
        classifier: args.classifier,
        mlp: args.mlp.clone(),
        pov: args.pov,
    };
    let options = RunnerOptions {
        order: args.order.clone(),
        detector: Some(detector),
        seed: args.seed,
        start_soc: args.start_soc,
        alert_to: args.alerts.alert_to.clone(),
        smtp_url: args.alerts.smtp_url.clone(),
        fallback_outbox: args.alerts.fallback_outbox.clone(),
        dock_approach: dock_approach(&args),
        ..RunnerOptions::new(world, images, &args.out)
    };
    let mut runner = PatrolRunner::new(&config, options)?;
    let run = runner.run(&schedule, |s| print_round(s, true))?;
    let truth = SimTruth::of(&runner);
    let png = args.out.join("patrol.png");
    plot(runner.patrol(), &run.reports, &truth, &png)?;
    // Give the alerts still being sent a moment, then say what is kept for later.
    runner.wait_for_alerts(Duration::from_secs(30));
    print_deliveries(&runner.deliveries());
    let left = runner.finish(Duration::from_secs(5));
    print_shutdown(&left);
    println!(
        "{} round(s) in {:.0} s simulated, {:.1} s wall; {} collision(s); wrote {}/round-*.json and {}",
        run.completed,
        run.reports.last().map_or(0.0, |r| r.ended_s) - run.reports.first().map_or(0.0, |r| r.started_s),
        run.wall_s,
        truth.collisions,
        args.out.display(),
        png.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// What only the simulator knows: the true path, collisions and the world.
#[derive(Default)]
struct SimTruth {
    trajectory: Vec<(f64, f64)>,
    collisions: usize,
    world: Option<World>,
}

impl SimTruth {
    fn of(runner: &PatrolRunner) -> Self {
        runner.sim().map_or_else(Self::default, |b| Self {
            trajectory: b.trajectory.iter().map(|t| (t.1, t.2)).collect(),
            collisions: b.collisions,
            world: Some(b.world().clone()),
        })
    }
}

fn plot<B: RobotBackend>(patrol: &Patrol<B>, reports: &[RoundReport], truth: &SimTruth, path: &Path) -> anyhow::Result<()> {
    init_fonts();
    let map = patrol.map();
    let (x0, y0, x1, y1) = map.bounds_m();
    let scale = 900.0 / (x1 - x0).max(y1 - y0);
    let size = (((x1 - x0) * scale) as u32 + 80, ((y1 - y0) * scale) as u32 + 80);
    write_png(path, size, |root| {
        root.fill(&WHITE).map_err(plot_err(path))?;
        let mut chart = ChartBuilder::on(root)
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
                        .filter(|&(i, j)| {
                            w.truth.get(i, j) == omobot_patrol::Cell::Occupied && map.get(i, j) != omobot_patrol::Cell::Occupied
                        })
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
        finish(&mut chart, root, SeriesLabelPosition::UpperRight, path)
    })
}

fn patrol_landmarks(l: &Landmarks) -> Vec<(String, f64, f64)> {
    let mut out: Vec<(String, f64, f64)> = l.landmarks.iter().map(|(n, p)| (n.clone(), p.x, p.y)).collect();
    if let Some(d) = l.dock {
        out.push(("dock".into(), d.x, d.y));
    }
    out
}
