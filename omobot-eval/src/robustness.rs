//! The paper's test of YOLO pose under homographic change, in one call: each COCO image is warped
//! as if the camera orbited the person plane at `distance_m` and pitched down by θ
//! ([`omobot_core::orbit_pitch_homography`]); its ground truth is moved with it; the pose model runs
//! on the warped image. For each θ: pose F1 over score thresholds (OKS ≥ 0.5 matching) and box AP
//! at IoU 0.5 ([`run_robustness`] → [`RobustnessResult`]).

use std::path::{Path, PathBuf};

use omobot_core::{Person, PinholeCamera, orbit_pitch_homography};
use omobot_vision::{BackendChoice, DecodeParams, DetectConfig, PoseEstimator, RuntimeOptions, VisionError, load_rgb};
use serde::Serialize;

use crate::coco::{GtImage, GtPerson};
use crate::evaluate::error_chain;
use crate::parallel::{ParallelError, parallel_map};
use crate::pose_metrics::{ImageDetections, MatchCounts, box_ap50, match_poses};
use crate::progress::Progress;

/// The largest pitch the experiment accepts, degrees (at 90° the plane is seen edge-on).
pub const MAX_PITCH_DEG: f64 = 89.0;

/// Errors that stop the experiment.
#[derive(Debug, thiserror::Error)]
pub enum RobustnessError {
    /// A setting is out of range.
    #[error("robustness: {0}")]
    Invalid(String),
    /// The annotation file names no image.
    #[error("the annotation file has no images")]
    NoImages,
    /// Every image failed.
    #[error("no image could be evaluated (first failure: {first})")]
    AllFailed {
        /// The first image's error.
        first: String,
    },
    /// The workers could not start (the model did not load).
    #[error("pose model")]
    Model(#[source] Box<ParallelError<VisionError>>),
}

/// What to run.
#[derive(Debug, Clone)]
pub struct RobustnessPlan {
    /// The pose model.
    pub model: PathBuf,
    /// Inference backend.
    pub backend: BackendChoice,
    /// Pitch angles, degrees (|θ| < [`MAX_PITCH_DEG`]).
    pub pitches_deg: Vec<f64>,
    /// Score thresholds of the F1 curve.
    pub thresholds: Vec<f64>,
    /// Distance of the person plane the camera orbits, metres.
    pub distance_m: f64,
    /// Horizontal field of view assumed for the photos, radians.
    pub hfov_rad: f64,
    /// Worker threads.
    pub workers: usize,
}

/// One pitch's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PitchRow {
    /// θ, degrees.
    pub pitch_deg: f64,
    /// The score thresholds.
    pub thresholds: Vec<f64>,
    /// Pose F1 at each threshold.
    pub f1: Vec<f64>,
    /// Match counts at each threshold.
    pub counts: Vec<MatchCounts>,
    /// The best F1.
    pub best_f1: f64,
    /// Its threshold.
    pub best_threshold: f64,
    /// Box AP at IoU 0.5.
    pub box_ap50: f64,
}

/// The experiment's result.
#[derive(Debug)]
pub struct RobustnessResult {
    /// One row per pitch.
    pub rows: Vec<PitchRow>,
    /// Images evaluated.
    pub images_ok: usize,
    /// Images that failed: (file name, error).
    pub failures: Vec<(String, String)>,
}

/// Per pitch: predictions and warped ground truth of one image.
type PerPitch = Vec<(Vec<Person>, Vec<GtPerson>)>;

fn process(est: &mut PoseEstimator, gt: &GtImage, dir: &Path, plan: &RobustnessPlan) -> Result<PerPitch, VisionError> {
    let image = load_rgb(&dir.join(&gt.file_name))?;
    let cam = PinholeCamera::from_hfov(plan.hfov_rad, image.width(), image.height())?;
    let mut per_pitch = Vec::new();
    for &deg in &plan.pitches_deg {
        if deg == 0.0 {
            per_pitch.push((est.detect(&image)?, gt.persons.clone()));
            continue;
        }
        let h = orbit_pitch_homography(&cam, deg.to_radians(), plan.distance_m)?;
        let preds = est.detect_warped(&image, &h)?;
        let gts = gt.persons.iter().map(|p| p.warped(&h, image.width(), image.height())).collect();
        per_pitch.push((preds, gts));
    }
    Ok(per_pitch)
}

/// Runs the experiment over the COCO `images` (files in `dir`).
pub fn run_robustness(
    images: &[GtImage],
    dir: &Path,
    plan: &RobustnessPlan,
    progress: &dyn Progress,
) -> Result<RobustnessResult, RobustnessError> {
    if plan.pitches_deg.iter().any(|p| !p.is_finite() || p.abs() >= MAX_PITCH_DEG) {
        return Err(RobustnessError::Invalid(format!("pitch values must be within ±{MAX_PITCH_DEG}°")));
    }
    if !(plan.distance_m.is_finite() && plan.distance_m > 0.0) {
        return Err(RobustnessError::Invalid("the plane distance must be positive".into()));
    }
    if plan.pitches_deg.is_empty() || plan.thresholds.is_empty() {
        return Err(RobustnessError::Invalid("at least one pitch and one score threshold are needed".into()));
    }
    if images.is_empty() {
        return Err(RobustnessError::NoImages);
    }
    // A low decoding threshold, as COCO evaluation uses, so the AP sees the whole ranking.
    let config = DetectConfig {
        decode: DecodeParams { score_threshold: 0.01, ..Default::default() },
        runtime: RuntimeOptions { threads: 1, ..Default::default() },
        ..Default::default()
    };
    progress.begin("robustness", images.len());
    let results = parallel_map(
        images.len(),
        plan.workers,
        progress,
        || PoseEstimator::load(&plan.model, plan.backend, config),
        |est, i| process(est, &images[i], dir, plan),
    )
    .map_err(|e| RobustnessError::Model(Box::new(e)))?;
    progress.end();
    let mut ok = Vec::new();
    let mut failures = Vec::new();
    for (gt, r) in images.iter().zip(results) {
        match r {
            Ok(r) => ok.push(r),
            Err(e) => failures.push((gt.file_name.clone(), error_chain(&e))),
        }
    }
    if ok.is_empty() {
        return Err(RobustnessError::AllFailed { first: failures.first().map(|f| format!("{}: {}", f.0, f.1)).unwrap_or_default() });
    }
    let rows = plan
        .pitches_deg
        .iter()
        .enumerate()
        .map(|(k, &deg)| {
            let counts: Vec<MatchCounts> = plan
                .thresholds
                .iter()
                .map(|&t| {
                    let mut c = MatchCounts::default();
                    for r in &ok {
                        let (p, g) = &r[k];
                        c.add(match_poses(p, g, t as f32, 0.5));
                    }
                    c
                })
                .collect();
            let f1: Vec<f64> = counts.iter().map(MatchCounts::f1).collect();
            let (bi, best) = f1.iter().enumerate().fold((0, 0.0), |acc, (i, &v)| if v > acc.1 { (i, v) } else { acc });
            let dets: Vec<ImageDetections<'_>> =
                ok.iter().map(|r| ImageDetections { predictions: &r[k].0, ground_truth: &r[k].1 }).collect();
            PitchRow {
                pitch_deg: deg,
                thresholds: plan.thresholds.clone(),
                f1,
                counts,
                best_f1: best,
                best_threshold: plan.thresholds.get(bi).copied().unwrap_or(0.0),
                box_ap50: box_ap50(&dets),
            }
        })
        .collect();
    Ok(RobustnessResult { rows, images_ok: ok.len(), failures })
}
