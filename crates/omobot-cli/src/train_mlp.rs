//! `omobot train-mlp`: trains the 34-20-20-2 fall MLP on persons detected by the (frozen) pose
//! model and matched to a dataset's labelled boxes, split by group, and saves it as JSON.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;
use omobot_eval::{Confusion, Part, TrainConfig, TrainingExample, match_persons_to_boxes, train_mlp};
use omobot_vision::{FallClassifier, FallRules, Verdict, box_normalised_features};
use serde_json::json;

use crate::detect::Pov;
use crate::eval_falls::{DatasetArgs, PoseArgs};
use crate::model_path::resolve_model;
use crate::pose_runs::{ImagePose, run_poses};
use crate::workers::{progress_bar, worker_count};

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

struct Pair {
    example: TrainingExample,
    image: usize,
}

pub fn run(args: TrainMlpArgs) -> anyhow::Result<ExitCode> {
    let dataset = args.data.open()?;
    let split = args.data.split()?;
    let parts = split.assign(&dataset.samples);
    let used: Vec<usize> = (0..dataset.samples.len()).filter(|&i| parts[i] != Part::Test && dataset.samples[i].boxes.is_some()).collect();
    if used.is_empty() {
        bail!("no training or validation image has labelled boxes (the MLP needs a YOLO layout or a CSV with label_file)");
    }
    let model = resolve_model(args.model.as_deref())?;
    let settings = args.pose.settings()?;
    let rules = FallRules::default();
    let config = TrainConfig {
        seed: args.seed,
        learning_rate: args.learning_rate,
        max_epochs: args.max_epochs,
        patience: args.patience,
        ..TrainConfig::default()
    };
    let paths: Vec<PathBuf> = used.iter().map(|&i| dataset.samples[i].path.clone()).collect();
    let workers = worker_count(args.pose.jobs);
    let mut pairs: Vec<Pair> = Vec::new();
    let mut robot_poses: Option<Vec<Result<ImagePose, String>>> = None;
    let mut failed = 0usize;
    for &pov in &args.pov {
        let bar = progress_bar(paths.len(), &format!("poses {}", pov.name()));
        let results = run_poses(&model, pov, &settings, &paths, workers, &bar)?;
        bar.finish_and_clear();
        for (k, r) in results.iter().enumerate() {
            let sample = &dataset.samples[used[k]];
            let pose = match r {
                Ok(p) => p,
                Err(e) => {
                    failed += 1;
                    eprintln!("error: {}: {e}", sample.name);
                    continue;
                }
            };
            let boxes = sample.boxes.as_deref().unwrap_or_default();
            let px: Vec<_> = boxes.iter().map(|b| b.to_pixels(pose.width, pose.height)).collect();
            let judged: Vec<_> = pose.persons.iter().filter(|p| p.score >= config.verdict_score_threshold).cloned().collect();
            for m in match_persons_to_boxes(&judged, &px, args.min_iou) {
                // A lying person in a "not fallen" image (on a bed or sofa) is a hard negative.
                let fallen = dataset.classes.is_fall(boxes[m.box_index].class_id) && sample.fallen;
                let features = box_normalised_features(&m.person, config.keypoint_score_threshold);
                pairs.push(Pair { example: TrainingExample { features, fallen }, image: k });
            }
        }
        if pov == Pov::Robot {
            robot_poses = Some(results);
        }
    }
    let side = |p: &Pair| parts[used[p.image]];
    let train: Vec<TrainingExample> = pairs.iter().filter(|p| side(p) == Part::Train).map(|p| p.example).collect();
    let val: Vec<TrainingExample> = pairs.iter().filter(|p| side(p) == Part::Val).map(|p| p.example).collect();
    let count = |set: &[TrainingExample]| (set.len(), set.iter().filter(|e| e.fallen).count());
    let ((nt, ft), (nv, fv)) = (count(&train), count(&val));
    println!("training pairs: {nt} ({ft} fallen), validation pairs: {nv} ({fv} fallen); {failed} image run(s) failed");
    let (mut mlp, report) = train_mlp(&train, &val, &config).context("training the MLP")?;
    // Validation metrics: per person, and per image (robot viewpoint) against the rules.
    let mut person_conf = Confusion::default();
    for e in &val {
        person_conf.add(e.fallen, mlp.probabilities(&mlp.standardise(e.features))[1] > 0.5);
    }
    let (mut image_mlp, mut image_rules) = (Confusion::default(), Confusion::default());
    if let Some(results) = &robot_poses {
        for (k, r) in results.iter().enumerate() {
            let i = used[k];
            if parts[i] != Part::Val {
                continue;
            }
            if let Ok(pose) = r {
                let truth = dataset.samples[i].fallen;
                image_mlp.add(truth, pose.persons.iter().any(|p| mlp.classify(p) == Verdict::Fallen));
                image_rules.add(truth, pose.persons.iter().any(|p| rules.classify(p) == Verdict::Fallen));
            }
        }
    }
    let pm = person_conf.metrics();
    let (im, ir) = (image_mlp.metrics(), image_rules.metrics());
    println!(
        "stopped after {} epochs; best epoch {} (train loss {:.4}, validation loss {:.4})",
        report.epochs_run, report.best_epoch, report.train_loss, report.val_loss
    );
    println!(
        "validation persons: accuracy {:.3}, precision {:.3}, recall {:.3}, F1 {:.3} (n = {})",
        pm.accuracy, pm.precision, pm.recall, pm.f1, pm.n
    );
    if im.n > 0 {
        println!(
            "validation images, robot view: MLP accuracy {:.3} F1 {:.3}; rules accuracy {:.3} F1 {:.3} (n = {})",
            im.accuracy, im.f1, ir.accuracy, ir.f1, im.n
        );
    }
    mlp.training = json!({
        "dataset": args.data.dataset.display().to_string(),
        "pose_model": model.file_name().map(|n| n.to_string_lossy().into_owned()),
        "viewpoints": args.pov.iter().map(|p| p.name()).collect::<Vec<_>>(),
        "labels": "detections matched to labelled boxes (IoU >= min_iou); fallen = box class is a fall class and the image is labelled fall",
        "min_iou": args.min_iou,
        "split": { "by": "group (source_group)", "seed": split.seed, "test_fraction": split.test_fraction, "val_fraction": split.val_fraction,
                   "note": "trained on the train groups, early-stopped on the validation groups; the test groups were not used" },
        "augmentation": { "mirror": config.mirror, "dropout_copies": config.dropout_copies, "dropout_probability": config.dropout_probability },
        "optimiser": { "kind": "full-batch Adam", "learning_rate": config.learning_rate, "weight_decay": config.weight_decay,
                       "max_epochs": config.max_epochs, "patience": config.patience, "seed": config.seed },
        "pairs": { "train": nt, "train_fallen": ft, "val": nv, "val_fallen": fv },
        "result": { "epochs_run": report.epochs_run, "best_epoch": report.best_epoch, "train_loss": report.train_loss, "val_loss": report.val_loss,
                    "val_person_metrics": pm, "val_image_metrics_robot_view": im },
    });
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    mlp.save(&args.out)?;
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}
