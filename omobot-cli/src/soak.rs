//! `omobot soak`: seeded simulated rounds with injected faults (LiDAR dropouts and garbage, encoder
//! line noise, a silent motor board, a blank camera, battery sag, a person who moves, a mail
//! server down or silent) through the real runner, pose model and alert path; prints a line per
//! round and the totals, writes `OUT/soak.json`, and fails unless every round ended docked or
//! alerted, nothing collided and every alert raised was delivered or kept.
//! The soak itself is [`omobot_patrol::run_soak`].

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;
use omobot_patrol::{DetectorOptions, FaultRates, RunnerOptions, SoakConfig, run_soak};
use omobot_vision::{BackendChoice, ClassifierKind, Pov};

use crate::sim_world::SimWorldArgs;

#[derive(Args)]
pub struct SoakArgs {
    /// Rounds to run (at most 100000).
    #[arg(long, default_value_t = 1000)]
    rounds: usize,
    /// Seed of the simulator and of the faults.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The world (the first person moves; a labelled dataset with both kinds of photo lets them fall
    /// and get up); the real room is ../shared/data/omobot_js/maps/map_201.yaml with its landmarks.json.
    #[command(flatten)]
    world: SimWorldArgs,
    /// Override one fault's rate per simulated minute, e.g. `--fault motor_silent=0` (repeat; kinds:
    /// lidar_dropout, lidar_garbage, encoder_noise, motor_silent, camera_blank, battery_sag, person_moves).
    #[arg(long = "fault", value_name = "KIND=PER_MIN")]
    faults: Vec<String>,
    /// Start from no faults at all (then add kinds with --fault).
    #[arg(long)]
    no_faults: bool,
    /// Chance that a delivery finds the mail server down (a closed port).
    #[arg(long, default_value_t = 0.10)]
    smtp_down: f64,
    /// Chance that a delivery finds the mail server silent (accepts, never answers).
    #[arg(long, default_value_t = 0.05)]
    smtp_silent: f64,
    /// Simulated seconds between rounds.
    #[arg(long, default_value_t = 60.0)]
    between_s: f64,
    /// Fall classifier.
    #[arg(long, value_enum, default_value = "mlp")]
    classifier: ClassifierKind,
    /// Viewpoint of the fall detector.
    #[arg(long, value_enum, default_value = "human")]
    pov: Pov,
    /// Pose model (.onnx).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Inference backend.
    #[arg(long, default_value = "auto")]
    backend: BackendChoice,
    /// Output folder (round frames, outbox, .eml alerts, soak.json).
    #[arg(long, default_value = "out/soak")]
    out: PathBuf,
}

pub fn run(args: SoakArgs) -> anyhow::Result<ExitCode> {
    let (config, world, images) = args.world.load()?;
    let mut options = RunnerOptions::new(world, images, &args.out);
    options.detector =
        Some(DetectorOptions { model: args.model.clone(), backend: args.backend, classifier: args.classifier, mlp: None, pov: args.pov });
    options.fallback_outbox = Some(args.out.join("fallback-outbox"));
    let mut soak = SoakConfig::new(args.rounds, args.seed, options);
    if args.no_faults {
        soak.faults = FaultRates::NONE;
    }
    for f in &args.faults {
        let (kind, rate) = f.split_once('=').with_context(|| format!("--fault {f}: expected KIND=PER_MIN"))?;
        let rate: f64 = rate.parse().with_context(|| format!("--fault {f}: the rate is not a number"))?;
        let slot = match kind {
            "lidar_dropout" => &mut soak.faults.lidar_dropout_per_min,
            "lidar_garbage" => &mut soak.faults.lidar_garbage_per_min,
            "encoder_noise" => &mut soak.faults.encoder_noise_per_min,
            "motor_silent" => &mut soak.faults.motor_silent_per_min,
            "camera_blank" => &mut soak.faults.camera_blank_per_min,
            "battery_sag" => &mut soak.faults.battery_sag_per_min,
            "person_moves" => &mut soak.faults.person_moves_per_min,
            other => bail!("--fault {f}: unknown kind `{other}`"),
        };
        *slot = rate;
    }
    soak.smtp_down_p = args.smtp_down;
    soak.smtp_silent_p = args.smtp_silent;
    soak.between_rounds_s = args.between_s;
    let rounds = args.rounds;
    let report = run_soak(&config, soak, |n, s| {
        let alerts = s.alerts.len();
        eprintln!(
            "[{n}/{rounds}] {} ({alerts} alert(s), {:.0} s simulated, {:.1} s wall)",
            s.report.outcome.name(),
            s.report.ended_s - s.report.started_s,
            s.wall_s
        );
    })?;
    let path = args.out.join("soak.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)? + "\n").with_context(|| format!("writing {}", path.display()))?;
    println!(
        "{} rounds ({:.1} h simulated, {:.0} s wall); outcomes {:?}",
        report.rounds,
        report.sim_s / 3600.0,
        report.wall_s,
        report.outcomes
    );
    println!(
        "faults injected: {} ({:?}); mail server down {} / silent {} times",
        report.faults.total(),
        report.faults,
        report.smtp_down,
        report.smtp_silent
    );
    println!(
        "alerts: {} raised (+{} repeats merged) = {} delivered + {} kept; {} lost; {} failed attempts retried; {} refused",
        report.alerts_raised,
        report.alerts_merged,
        report.delivered,
        report.kept,
        report.lost.len(),
        report.failed_attempts,
        report.alerts_refused.len()
    );
    println!("collisions: {}; rounds neither docked nor alerted: {:?}", report.collisions, report.neither_docked_nor_alerted);
    println!("{} — wrote {}", if report.passed() { "PASSED" } else { "FAILED" }, path.display());
    Ok(if report.passed() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}
