//! `omobot train-mlp`: trains the fall MLP (posture or the paper's box-keypoint inputs, two hidden
//! layers of 20) on persons detected by the (frozen) pose model and matched to a dataset's labelled
//! boxes, split by group, with optional re-rendered copies of the same photos as extra training
//! data (`omobot_eval::train_fall_mlp`), and saves it as JSON.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use omobot_eval::Dataset;
use omobot_eval::{FallTrainingPlan, TrainConfig, train_fall_mlp, worker_count};
use omobot_vision::{MlpInputs, Pov, ViewPolicy, locate_model};

use crate::cli_args::{DatasetArgs, PoseArgs, dedup};
use crate::progress::BarProgress;

#[derive(Args)]
pub struct TrainMlpArgs {
    #[command(flatten)]
    data: DatasetArgs,
    #[command(flatten)]
    pose: PoseArgs,
    /// Pose model (.onnx), frozen; default: models/yolo11n-pose-dynamic.onnx.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Viewpoints whose detections become training pairs (both: the human views act as augmentation).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "robot,human")]
    pov: Vec<Pov>,
    /// Where to write the weights.
    #[arg(long)]
    out: PathBuf,
    /// Seed of the weight initialisation.
    #[arg(long, default_value_t = 42)]
    seed: u64,
    /// Adam step size.
    #[arg(long, default_value_t = 0.003)]
    learning_rate: f64,
    /// Maximum epochs.
    #[arg(long, default_value_t = 4000)]
    max_epochs: usize,
    /// Early-stopping patience, epochs.
    #[arg(long, default_value_t = 300)]
    patience: usize,
    /// Minimum IoU between a detection and a labelled box.
    #[arg(long, default_value_t = 0.5)]
    min_iou: f32,
    /// What the network reads: posture features or the paper's box-normalised keypoints.
    #[arg(long, value_enum, default_value = "posture")]
    inputs: MlpInputs,
    /// Re-rendered copies of the same photos (e.g. `omobot low-view` output) as extra training
    /// data; each image takes its group's part of the main dataset's split (comma-separated).
    #[arg(long, value_delimiter = ',')]
    extra: Vec<PathBuf>,
    /// L2 penalty on the weights.
    #[arg(long, default_value_t = 1e-3)]
    weight_decay: f64,
    /// Copies of each training person with keypoints dropped at random.
    #[arg(long, default_value_t = 2)]
    dropout_copies: usize,
    /// Copies of each training person turned in the image plane (a camera's roll).
    #[arg(long, default_value_t = 0)]
    rotation_copies: usize,
    /// Largest turn of those copies, degrees.
    #[arg(long, default_value_t = 28.6)]
    max_rotation_deg: f64,
    /// Copies of each training person re-viewed from a random other camera (height, distance,
    /// pitch; a fallen person's heading on the floor): lying bodies along a downward camera's line
    /// of sight.
    #[arg(long, default_value_t = 0)]
    camera_copies: usize,
    /// Minimum person score for a verdict, stored with the model.
    #[arg(long, default_value_t = 0.5)]
    verdict_score: f32,
    /// Minimum person score for a verdict on a person the frame's edge cuts, stored with the
    /// model (default: none stored, the same as --verdict-score).
    #[arg(long)]
    cut_verdict_score: Option<f32>,
    /// Minimum person score for a detection to become a training pair.
    #[arg(long, default_value_t = 0.3)]
    pair_score: f32,
}

pub fn run(args: TrainMlpArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        args.max_rotation_deg.is_finite() && (0.0..=180.0).contains(&args.max_rotation_deg),
        "--max-rotation-deg must be in [0, 180], got {}",
        args.max_rotation_deg
    );
    for t in [args.verdict_score, args.pair_score].into_iter().chain(args.cut_verdict_score) {
        anyhow::ensure!((0.0..=1.0).contains(&t), "--verdict-score, --cut-verdict-score and --pair-score must be in [0, 1], got {t}");
    }
    let dataset = args.data.open()?;
    let extra: Vec<Dataset> = args.extra.iter().map(|p| args.data.open_at(p, None)).collect::<anyhow::Result<_>>()?;
    let model = locate_model(args.model.as_deref())?;
    let mut views = Vec::new();
    for pov in dedup(&args.pov) {
        views.extend(args.pose.policies(pov)?);
    }
    let plan = FallTrainingPlan {
        pose: args.pose.spec(&model, ViewPolicy::Robot)?,
        views,
        split: args.data.split()?,
        min_iou: args.min_iou,
        pair_score: args.pair_score,
        train: TrainConfig {
            seed: args.seed,
            learning_rate: args.learning_rate,
            max_epochs: args.max_epochs,
            patience: args.patience,
            weight_decay: args.weight_decay,
            dropout_copies: args.dropout_copies,
            rotation_copies: args.rotation_copies,
            max_rotation_rad: args.max_rotation_deg.to_radians(),
            camera_copies: args.camera_copies,
            inputs: args.inputs,
            verdict_score_threshold: args.verdict_score,
            ..TrainConfig::default()
        },
        workers: worker_count::<std::io::Error>(args.pose.jobs)?,
    };
    let t = train_fall_mlp(&dataset, &extra, &plan, &BarProgress::default())?;
    for f in &t.failures {
        eprintln!("error: {} ({}): {}", f.image, f.model, f.message);
    }
    for e in &t.extra {
        println!("extra {}: {} image(s) used, {} left out (group not in the main dataset)", e.root, e.images, e.unmatched_groups);
    }
    println!(
        "training pairs: {} ({} fallen), validation pairs: {} ({} fallen); {} image run(s) failed",
        t.train.pairs,
        t.train.fallen,
        t.val.pairs,
        t.val.fallen,
        t.failures.len()
    );
    let r = &t.report;
    println!(
        "stopped after {} epochs; best epoch {} (train loss {:.4}, validation loss {:.4})",
        r.epochs_run, r.best_epoch, r.train_loss, r.val_loss
    );
    let pm = &t.val_persons;
    println!(
        "validation persons: accuracy {:.3}, precision {:.3}, recall {:.3}, F1 {:.3} (n = {})",
        pm.accuracy, pm.precision, pm.recall, pm.f1, pm.n
    );
    for v in &t.val_images {
        println!(
            "validation images, robot view, {}: MLP accuracy {:.3} F1 {:.3}; rules accuracy {:.3} F1 {:.3} (n = {})",
            v.root, v.mlp.accuracy, v.mlp.f1, v.rules.accuracy, v.rules.f1, v.mlp.n
        );
    }
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut mlp = t.mlp;
    mlp.cut_verdict_score_threshold = args.cut_verdict_score;
    mlp.save(&args.out)?;
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}
