//! Training the fall MLP from a labelled dataset in one call: the frozen pose model runs over the
//! train and validation groups (every view policy asked for: the human views act as augmentation),
//! detections are matched to the labelled boxes, the MLP is trained with early stopping on the
//! validation groups, and the result carries its own record of how it was made. The test groups
//! are never touched.
//!
//! Extra datasets — copies of the same photos re-rendered, such as the low-view copies of
//! [`crate::write_low_view_dataset`] — add training pairs without leaking: each of their images
//! takes the part (train / validation / test) of its group in the main dataset's split, and images
//! whose group the main dataset does not have are left out.

use omobot_vision::{FallClassifier, FallMlp, FallRules, Verdict, ViewPolicy, VisionError};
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
    /// Minimum person score for a detection to become a training pair (may be below the verdict
    /// score stored with the model: weak detections still teach the pose).
    pub pair_score: f32,
    /// Optimiser and augmentation.
    pub train: TrainConfig,
    /// Worker threads.
    pub workers: usize,
}

/// One dataset's validation images in the robot view.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValImages {
    /// The dataset's root.
    pub root: String,
    /// Judged by the trained MLP.
    pub mlp: Metrics,
    /// Judged by the paper's rules.
    pub rules: Metrics,
}

/// What one extra dataset gave.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ExtraUse {
    /// The dataset's root.
    pub root: String,
    /// Images used (train and validation groups).
    pub images: usize,
    /// Images left out: their group is not in the main dataset.
    pub unmatched_groups: usize,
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
    /// Validation images in the robot view, main dataset first, then each extra: the MLP against
    /// the paper's rules (empty when the robot view was not among the views).
    pub val_images: Vec<ValImages>,
    /// What each extra dataset gave.
    pub extra: Vec<ExtraUse>,
}

struct Pair {
    example: TrainingExample,
    part: Part,
}

fn count(set: &[TrainingExample]) -> PairCounts {
    PairCounts { pairs: set.len(), fallen: set.iter().filter(|e| e.fallen).count() }
}

/// Trains the fall MLP on the train groups of `dataset` (and the same groups of `extra`),
/// early-stopped on the validation groups.
pub fn train_fall_mlp(
    dataset: &Dataset,
    extra: &[Dataset],
    plan: &FallTrainingPlan,
    progress: &dyn Progress,
) -> Result<FallTraining, FallTrainingError> {
    if plan.views.is_empty() {
        return Err(FallTrainingError::NoViews);
    }
    let parts = plan.split.assign(&dataset.samples);
    if !dataset.samples.iter().zip(&parts).any(|(s, p)| *p != Part::Test && s.boxes.is_some()) {
        return Err(FallTrainingError::NoBoxes);
    }
    let config = &plan.train;
    let mut pairs: Vec<Pair> = Vec::new();
    let mut failures = Vec::new();
    let mut extra_use = Vec::new();
    let mut robot_val: Vec<Vec<(bool, Vec<omobot_core::Person>)>> = Vec::new();
    for (d, set) in std::iter::once(dataset).chain(extra).enumerate() {
        let set_parts = plan.split.assign_like(&dataset.samples, &set.samples);
        let part_of = |i: usize| set_parts[i];
        let used: Vec<(usize, Part)> = (0..set.samples.len())
            .filter_map(|i| part_of(i).map(|p| (i, p)))
            .filter(|&(i, p)| p != Part::Test && set.samples[i].boxes.is_some())
            .collect();
        if d > 0 {
            let unmatched = (0..set.samples.len()).filter(|&i| part_of(i).is_none()).count();
            extra_use.push(ExtraUse { root: set.root.display().to_string(), images: used.len(), unmatched_groups: unmatched });
        }
        let paths: Vec<_> = used.iter().map(|&(i, _)| set.samples[i].path.clone()).collect();
        robot_val.push(Vec::new());
        for &view in &plan.views {
            let pov = policy_label(&view);
            let spec = PoseRunSpec { policy: view, ..plan.pose.clone() };
            progress.begin(&format!("poses {pov}{}", if d == 0 { String::new() } else { format!(" (extra {d})") }), paths.len());
            let results = run_poses(&spec, &paths, plan.workers, progress)
                .map_err(|e| FallTrainingError::PoseRun { pov: pov.clone(), source: Box::new(e) })?;
            progress.end();
            for (k, r) in results.into_iter().enumerate() {
                let (i, part) = used[k];
                let sample = &set.samples[i];
                let pose: ImagePose = match r {
                    Ok(p) => p,
                    Err(e) => {
                        failures.push(ImageError { image: sample.name.clone(), model: pov.clone(), message: error_chain(&e) });
                        continue;
                    }
                };
                let boxes = sample.boxes.as_deref().unwrap_or_default();
                let px: Vec<_> = boxes.iter().map(|b| b.to_pixels(pose.width, pose.height)).collect();
                // Matched in frame pixels (the labels'), learned as the classifier will see them.
                let seen = pose.poses.judged_persons();
                let keep: Vec<usize> = (0..seen.len()).filter(|&i| seen[i].score >= plan.pair_score).collect();
                let frame: Vec<_> = keep.iter().map(|&i| pose.poses.persons[i].clone()).collect();
                for m in match_persons_to_boxes(&frame, &px, plan.min_iou) {
                    // A lying person in a "not fallen" image (on a bed or sofa) is a hard negative.
                    let fallen = set.classes.is_fall(boxes[m.box_index].class_id) && sample.fallen;
                    pairs.push(Pair {
                        example: TrainingExample {
                            person: seen[keep[m.person_index]].clone(),
                            fallen,
                            image_size_px: Some((pose.width, pose.height)),
                        },
                        part,
                    });
                }
                if view == ViewPolicy::Robot && part == Part::Val {
                    robot_val[d].push((sample.fallen, seen));
                }
            }
        }
    }
    let train: Vec<TrainingExample> = pairs.iter().filter(|p| p.part == Part::Train).map(|p| p.example.clone()).collect();
    let val: Vec<TrainingExample> = pairs.iter().filter(|p| p.part == Part::Val).map(|p| p.example.clone()).collect();
    let (mut mlp, report) = train_mlp(&train, &val, config)?;
    let mut person_conf = Confusion::default();
    for e in &val {
        person_conf.add(e.fallen, mlp.probabilities(&mlp.features(&e.person))[1] > 0.5);
    }
    let rules = FallRules::default();
    let roots = std::iter::once(dataset).chain(extra).map(|d| d.root.display().to_string());
    let val_images: Vec<ValImages> = roots
        .zip(&robot_val)
        .filter(|(_, images)| !images.is_empty())
        .map(|(root, images)| {
            let (mut by_mlp, mut by_rules) = (Confusion::default(), Confusion::default());
            for (truth, persons) in images {
                by_mlp.add(*truth, persons.iter().any(|p| mlp.classify(p) == Verdict::Fallen));
                by_rules.add(*truth, persons.iter().any(|p| rules.classify(p) == Verdict::Fallen));
            }
            ValImages { root, mlp: by_mlp.metrics(), rules: by_rules.metrics() }
        })
        .collect();
    let (train_n, val_n) = (count(&train), count(&val));
    let val_persons = person_conf.metrics();
    let split = &plan.split;
    mlp.training = json!({
        "dataset": dataset.root.display().to_string(),
        "pose_model": plan.pose.model.file_name().map(|n| n.to_string_lossy().into_owned()),
        "viewpoints": plan.views.iter().map(policy_label).collect::<Vec<_>>(),
        "labels": "detections matched to labelled boxes (IoU >= min_iou); fallen = box class is a fall class and the image is labelled fall",
        "min_iou": plan.min_iou,
        "pair_score": plan.pair_score,
        "verdict_score_threshold": config.verdict_score_threshold,
        "split": { "by": "group (source_group)", "seed": split.seed, "test_fraction": split.test_fraction, "val_fraction": split.val_fraction,
                   "note": "trained on the train groups, early-stopped on the validation groups; the test groups were not used" },
        "inputs": config.inputs.name(),
        "extra_datasets": extra_use,
        "augmentation": { "mirror": config.mirror, "dropout_copies": config.dropout_copies, "dropout_probability": config.dropout_probability,
                          "rotation_copies": config.rotation_copies, "max_rotation_rad": config.max_rotation_rad,
                          "camera_copies": config.camera_copies, "camera_hfov_rad": config.camera_hfov_rad },
        "optimiser": { "kind": "full-batch Adam", "learning_rate": config.learning_rate, "weight_decay": config.weight_decay,
                       "max_epochs": config.max_epochs, "patience": config.patience, "seed": config.seed },
        "pairs": { "train": train_n.pairs, "train_fallen": train_n.fallen, "val": val_n.pairs, "val_fallen": val_n.fallen },
        "result": { "epochs_run": report.epochs_run, "best_epoch": report.best_epoch, "train_loss": report.train_loss, "val_loss": report.val_loss,
                    "val_person_metrics": val_persons, "val_images_robot_view": val_images },
    });
    Ok(FallTraining { mlp, report, train: train_n, val: val_n, failures, val_persons, val_images, extra: extra_use })
}
