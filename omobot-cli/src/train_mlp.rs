//! `omobot train-mlp`: trains the 34-20-20-2 fall MLP on persons detected by the (frozen) pose
//! model and matched to a dataset's labelled boxes, split by group (`omobot_eval::train_fall_mlp`),
//! and saves it as JSON.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use omobot_eval::{FallTrainingPlan, TrainConfig, train_fall_mlp, worker_count};
use omobot_vision::{Pov, ViewPolicy, locate_model};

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
}

pub fn run(args: TrainMlpArgs) -> anyhow::Result<ExitCode> {
    let dataset = args.data.open()?;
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
        train: TrainConfig {
            seed: args.seed,
            learning_rate: args.learning_rate,
            max_epochs: args.max_epochs,
            patience: args.patience,
            ..TrainConfig::default()
        },
        workers: worker_count::<std::io::Error>(args.pose.jobs)?,
    };
    let t = train_fall_mlp(&dataset, &plan, &BarProgress::default())?;
    for f in &t.failures {
        eprintln!("error: {} ({}): {}", f.image, f.model, f.message);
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
    let (im, ir) = (&t.val_images_mlp, &t.val_images_rules);
    if im.n > 0 {
        println!(
            "validation images, robot view: MLP accuracy {:.3} F1 {:.3}; rules accuracy {:.3} F1 {:.3} (n = {})",
            im.accuracy, im.f1, ir.accuracy, ir.f1, im.n
        );
    }
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    t.mlp.save(&args.out)?;
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}
