//! Pose results for a list of images with one model and one viewpoint, on every core: shared by
//! `eval-falls` (computed once per model × viewpoint, used by every classifier) and `train-mlp`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use indicatif::ProgressBar;
use omobot_core::{Person, ViewpointConfig, sample_views_for_image};
use omobot_vision::{BackendChoice, DetectConfig, PoseEstimator, ViewSearch, load_rgb};

use crate::detect::Pov;
use crate::workers::parallel_map;

/// How pose results are made.
#[derive(Debug, Clone, Copy)]
pub struct PoseSettings {
    /// Inference backend.
    pub backend: BackendChoice,
    /// Pipeline settings (decoder thresholds, input size); `threads` is set per worker.
    pub detect: DetectConfig,
    /// Person-plane distances for the human viewpoint, metres.
    pub range_m: (f64, f64),
    /// Number of sampled views.
    pub samples: usize,
    /// The view search.
    pub search: ViewSearch,
    /// Camera heights and pitch of the virtual camera.
    pub viewpoint: ViewpointConfig,
}

/// One image's pose result.
#[derive(Debug, Clone)]
pub struct ImagePose {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Persons in the image's pixels.
    pub persons: Vec<Person>,
}

impl ImagePose {
    /// The best person score (0 without persons).
    pub fn best_score(&self) -> f32 {
        self.persons.iter().map(|p| p.score).fold(0.0, f32::max)
    }
}

fn pose_one(estimator: &mut PoseEstimator, path: &Path, pov: Pov, settings: &PoseSettings) -> anyhow::Result<ImagePose> {
    let image = load_rgb(path)?;
    let persons = match pov {
        Pov::Robot => estimator.detect(&image)?,
        Pov::Human => {
            let (lo, hi) = settings.range_m;
            let views = sample_views_for_image(None, image.width(), image.height(), &settings.viewpoint, lo, hi, settings.samples)?;
            estimator.detect_views(&image, &views, settings.search)?.persons
        }
    };
    Ok(ImagePose { width: image.width(), height: image.height(), persons })
}

/// Runs one model at one viewpoint over `images` with `workers` threads (one single-threaded model
/// each). A failing image gives its error message in its slot; loading the model failing is an error.
pub fn run_poses(
    model: &Path,
    pov: Pov,
    settings: &PoseSettings,
    images: &[PathBuf],
    workers: usize,
    bar: &ProgressBar,
) -> anyhow::Result<Vec<Result<ImagePose, String>>> {
    let config = DetectConfig { threads: 1, ..settings.detect };
    parallel_map(
        images.len(),
        workers,
        bar,
        || PoseEstimator::load(model, settings.backend, config).with_context(|| format!("loading {}", model.display())),
        |est, i| pose_one(est, &images[i], pov, settings).map_err(|e| format!("{e:#}")),
    )
}
