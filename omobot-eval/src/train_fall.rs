//! Training the fall MLP from a labelled dataset in one call: the frozen pose model runs over the
//! train and validation groups (every view policy asked for: the human views act as augmentation),
//! detections are matched to the labelled boxes, the MLP is trained with early stopping on the
//! validation groups, and the result carries its own record of how it was made. The test groups
//! are never touched.

use omobot_vision::{FallClassifier, FallMlp, FallRules, Verdict, ViewPolicy, VisionError, box_normalised_features};
use serde::Serialize;
use serde_json::json;

use crate::dataset::Dataset;
use crate::evaluate::error_chain;
use crate::matching::match_persons_to_boxes;
use crate::metrics::{Confusion, Metrics};
use crate::mlp_train::{TrainConfig, TrainError, TrainReport, TrainingExample, train_mlp};
use crate::parallel::ParallelError;
use crate::poses::{ImagePose, PoseRunSpec, policy_label, run_poses};
use crate::progress::Progress;
use crate::report::ImageError;
use crate::split::{GroupSplit, Part};

/// Errors that stop the training.
#[derive(Debug, thiserror::Error)]
pub enum FallTrainingError {
    /// No training or validation image has labelled boxes.
    #[error("no training or validation image has labelled boxes (the MLP needs a YOLO layout or a CSV with label_file)")]
    NoBoxes,
    /// No view policy was given.
    #[error("no viewpoint to take training pairs from")]
    NoViews,
    /// A pose run could not start.
    #[error("pose run {pov}")]
    PoseRun {
        /// The viewpoint's name.
        pov: String,
        /// What failed.
        #[source]
        source: Box<ParallelError<VisionError>>,
    },
    /// The optimiser failed.
    #[error("training the MLP")]
    Train(#[from] TrainError),
}

/// What to train on and how.
#[derive(Debug, Clone)]
pub struct FallTrainingPlan {
    /// The frozen pose model; `policy` is replaced by each of `views`.
    pub pose: PoseRunSpec,
    /// The viewpoints whose detections become training pairs.
    pub views: Vec<ViewPolicy>,
    /// The group split (train → fit, validation → early stopping; test unused).
    pub split: GroupSplit,
    /// Minimum IoU between a detection and a labelled box.
    pub min_iou: f32,
    /// Optimiser and augmentation.
    pub train: TrainConfig,
    /// Worker threads.
    pub workers: usize,
}

/// Number of pairs, and how many of them are falls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct PairCounts {
    /// Pairs.
    pub pairs: usize,
    /// Fallen pairs.
    pub fallen: usize,
}

/// A trained MLP and how it did on the validation groups.
#[derive(Debug)]
pub struct FallTraining {
    /// The MLP, its `training` field filled with this record.
    pub mlp: FallMlp,
    /// The optimiser's report.
    pub report: TrainReport,
    /// Training pairs.
    pub train: PairCounts,
    /// Validation pairs.
    pub val: PairCounts,
    /// Images whose pose run failed.
    pub failures: Vec<ImageError>,
    /// Validation persons.
    pub val_persons: Metrics,
    /// Validation images in the robot view, MLP (n = 0 when the robot view was not among the views).
    pub val_images_mlp: Metrics,
    /// The same images judged by the paper's rules.
    pub val_images_rules: Metrics,
}

struct Pair {
    example: TrainingExample,
    image: usize,
}

fn count(set: &[TrainingExample]) -> PairCounts {
    PairCounts { pairs: set.len(), fallen: set.iter().filter(|e| e.fallen).count() }
}

/// Trains the fall MLP on the train groups of `dataset`, early-stopped on the validation groups.
pub fn train_fall_mlp(dataset: &Dataset, plan: &FallTrainingPlan, progress: &dyn Progress) -> Result<FallTraining, FallTrainingError> {
    if plan.views.is_empty() {
        return Err(FallTrainingError::NoViews);
    }
    let parts = plan.split.assign(&dataset.samples);
    let used: Vec<usize> = (0..dataset.samples.len()).filter(|&i| parts[i] != Part::Test && dataset.samples[i].boxes.is_some()).collect();
    if used.is_empty() {
        return Err(FallTrainingError::NoBoxes);
    }
    let config = &plan.train;
    let paths: Vec<_> = used.iter().map(|&i| dataset.samples[i].path.clone()).collect();
    let mut pairs: Vec<Pair> = Vec::new();
    let mut robot_poses: Option<Vec<Result<ImagePose, VisionError>>> = None;
    let mut failures = Vec::new();
    for &view in &plan.views {
        let pov = policy_label(&view);
        let spec = PoseRunSpec { policy: view, ..plan.pose.clone() };
        progress.begin(&format!("poses {pov}"), paths.len());
        let results = run_poses(&spec, &paths, plan.workers, progress)
            .map_err(|e| FallTrainingError::PoseRun { pov: pov.clone(), source: Box::new(e) })?;
        progress.end();
        for (k, r) in results.iter().enumerate() {
            let sample = &dataset.samples[used[k]];
            let pose = match r {
                Ok(p) => p,
                Err(e) => {
                    failures.push(ImageError { image: sample.name.clone(), model: pov.clone(), message: error_chain(e) });
                    continue;
                }
            };
            let boxes = sample.boxes.as_deref().unwrap_or_default();
            let px: Vec<_> = boxes.iter().map(|b| b.to_pixels(pose.width, pose.height)).collect();
            let judged: Vec<_> = pose.poses.persons.iter().filter(|p| p.score >= config.verdict_score_threshold).cloned().collect();
            for m in match_persons_to_boxes(&judged, &px, plan.min_iou) {
                // A lying person in a "not fallen" image (on a bed or sofa) is a hard negative.
                let fallen = dataset.classes.is_fall(boxes[m.box_index].class_id) && sample.fallen;
                let features = box_normalised_features(&m.person, config.keypoint_score_threshold);
                pairs.push(Pair { example: TrainingExample { features, fallen }, image: k });
            }
        }
        if view == ViewPolicy::Robot {
            robot_poses = Some(results);
        }
    }
    let side = |p: &Pair| parts[used[p.image]];
    let train: Vec<TrainingExample> = pairs.iter().filter(|p| side(p) == Part::Train).map(|p| p.example).collect();
    let val: Vec<TrainingExample> = pairs.iter().filter(|p| side(p) == Part::Val).map(|p| p.example).collect();
    let (mut mlp, report) = train_mlp(&train, &val, config)?;
    let mut person_conf = Confusion::default();
    for e in &val {
        person_conf.add(e.fallen, mlp.probabilities(&mlp.standardise(e.features))[1] > 0.5);
    }
    let (mut image_mlp, mut image_rules) = (Confusion::default(), Confusion::default());
    let rules = FallRules::default();
    for (k, r) in robot_poses.iter().flatten().enumerate() {
        let i = used[k];
        if parts[i] != Part::Val {
            continue;
        }
        if let Ok(pose) = r {
            let truth = dataset.samples[i].fallen;
            image_mlp.add(truth, pose.poses.persons.iter().any(|p| mlp.classify(p) == Verdict::Fallen));
            image_rules.add(truth, pose.poses.persons.iter().any(|p| rules.classify(p) == Verdict::Fallen));
        }
    }
    let (train_n, val_n) = (count(&train), count(&val));
    let val_persons = person_conf.metrics();
    let val_images_mlp = image_mlp.metrics();
    let split = &plan.split;
    mlp.training = json!({
        "dataset": dataset.root.display().to_string(),
        "pose_model": plan.pose.model.file_name().map(|n| n.to_string_lossy().into_owned()),
        "viewpoints": plan.views.iter().map(policy_label).collect::<Vec<_>>(),
        "labels": "detections matched to labelled boxes (IoU >= min_iou); fallen = box class is a fall class and the image is labelled fall",
        "min_iou": plan.min_iou,
        "split": { "by": "group (source_group)", "seed": split.seed, "test_fraction": split.test_fraction, "val_fraction": split.val_fraction,
                   "note": "trained on the train groups, early-stopped on the validation groups; the test groups were not used" },
        "augmentation": { "mirror": config.mirror, "dropout_copies": config.dropout_copies, "dropout_probability": config.dropout_probability },
        "optimiser": { "kind": "full-batch Adam", "learning_rate": config.learning_rate, "weight_decay": config.weight_decay,
                       "max_epochs": config.max_epochs, "patience": config.patience, "seed": config.seed },
        "pairs": { "train": train_n.pairs, "train_fallen": train_n.fallen, "val": val_n.pairs, "val_fallen": val_n.fallen },
        "result": { "epochs_run": report.epochs_run, "best_epoch": report.best_epoch, "train_loss": report.train_loss, "val_loss": report.val_loss,
                    "val_person_metrics": val_persons, "val_image_metrics_robot_view": val_images_mlp },
    });
    Ok(FallTraining {
        mlp,
        report,
        train: train_n,
        val: val_n,
        failures,
        val_persons,
        val_images_mlp,
        val_images_rules: image_rules.metrics(),
    })
}
