//! Pose results for a list of images with one model and one view policy, on every core: computed
//! once per model × viewpoint and judged by every classifier (evaluation), or matched to labelled
//! boxes (MLP training). Each worker owns a single-threaded [`FallDetector`].

use std::path::{Path, PathBuf};

use omobot_vision::{
    BackendChoice, DetectConfig, FallDetector, FramePoses, RotationFallback, RuntimeOptions, SearchKind, ViewCriterion, ViewPolicy,
    VisionError, load_rgb,
};

use crate::parallel::{ParallelError, parallel_map};
use crate::progress::Progress;

/// How one pose run is made.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseRunSpec {
    /// The pose model file.
    pub model: PathBuf,
    /// Inference backend.
    pub backend: BackendChoice,
    /// Decoder thresholds and input size (`threads` is set to 1 per worker).
    pub detect: DetectConfig,
    /// Robot view or the human-view search.
    pub policy: ViewPolicy,
    /// Search frames without a confident person turned by ±90° too.
    pub rotation: Option<RotationFallback>,
    /// A second model that only ranks the views of a ranked search
    /// ([`omobot_vision::FallDetectorBuilder::rank_model`]).
    pub rank_model: Option<PathBuf>,
}

impl PoseRunSpec {
    /// The model's name in reports: its file stem.
    pub fn model_name(&self) -> String {
        model_name(&self.model)
    }

    /// The viewpoint's name in reports: `robot`, `human` (ranked search) or `human-exhaustive`.
    pub fn pov_label(&self) -> String {
        policy_label(&self.policy)
    }
}

/// A model's name in reports: the file stem.
pub fn model_name(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| path.display().to_string())
}

/// A view policy's name in reports: `robot`, `human` (ranked search) or `human-exhaustive`, with
/// `-aimN` when N aim heights are searched too and `-keypoints` when views are ranked by keypoints.
pub fn policy_label(policy: &ViewPolicy) -> String {
    match policy {
        ViewPolicy::Robot => "robot".into(),
        ViewPolicy::Human(h) => {
            let mut label = String::from(if SearchKind::from(h.search) == SearchKind::Exhaustive { "human-exhaustive" } else { "human" });
            if h.aim.count > 1 {
                label.push_str(&format!("-aim{}", h.aim.count));
            }
            if h.criterion != ViewCriterion::BestScore {
                label.push_str(&format!("-{}", h.criterion.name()));
            }
            label
        }
    }
}

/// One image's pose result.
#[derive(Debug, Clone, PartialEq)]
pub struct ImagePose {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Persons (in the image's pixels) and the chosen view.
    pub poses: FramePoses,
}

impl ImagePose {
    /// The best person score (0 without persons).
    pub fn best_score(&self) -> f32 {
        self.poses.best_score()
    }
}

/// The detector of one worker.
pub fn worker_detector(spec: &PoseRunSpec) -> Result<FallDetector, VisionError> {
    let builder = FallDetector::builder()
        .model(&spec.model)
        .backend(spec.backend)
        .detect_config(DetectConfig { runtime: RuntimeOptions { threads: 1, ..spec.detect.runtime }, ..spec.detect })
        .view(spec.policy)
        .rotation_fallback(spec.rotation);
    match &spec.rank_model {
        Some(path) => builder.rank_model(path),
        None => builder,
    }
    .build()
}

fn pose_one(detector: &mut FallDetector, path: &Path) -> Result<ImagePose, VisionError> {
    let image = load_rgb(path)?;
    let poses = detector.poses(&image, None)?;
    Ok(ImagePose { width: image.width(), height: image.height(), poses })
}

/// Runs `spec` over `images` with `workers` threads. A failing image gives its error in its slot;
/// a model that cannot be loaded is an error of the whole run.
pub fn run_poses(
    spec: &PoseRunSpec,
    images: &[PathBuf],
    workers: usize,
    progress: &dyn Progress,
) -> Result<Vec<Result<ImagePose, VisionError>>, ParallelError<VisionError>> {
    parallel_map(images.len(), workers, progress, || worker_detector(spec), |det, i| pose_one(det, &images[i]))
}
