//! The one-call fall detector: a pose model, a fall classifier and a view policy (the robot's own
//! view, or the paper's search over human-height viewpoints with plane distances from a fixed range
//! or from a LiDAR scan), behind [`FallDetector::detect`]. Every caller — `omobot detect`, the
//! evaluation, the benchmark, the patrol — goes through it, so they share one set of defaults.
//!
//! ```no_run
//! use omobot_vision::{ClassifierKind, FallDetector, HumanView, ViewPolicy, load_rgb};
//! let mut detector = FallDetector::builder()
//!     .model("models/yolo11n-pose-dynamic.onnx")
//!     .classifier(ClassifierKind::Rules)
//!     .view(ViewPolicy::Human(HumanView::default()))
//!     .build()?;
//! let frame = load_rgb(std::path::Path::new("assets/images/bus.jpg"))?;
//! let found = detector.detect(&frame, None)?;
//! println!("{} person(s), fallen: {:?}", found.persons.len(), found.verdict());
//! # Ok::<(), omobot_vision::VisionError>(())
//! ```

use std::path::PathBuf;

use image::RgbImage;
use omobot_core::{
    LaserScan, OMOBOT_CAMERA_HFOV_RAD, Person, PinholeCamera, ViewSample, ViewpointConfig, range_bounds_in_fov, sample_views_for_image,
};
use serde::{Deserialize, Serialize};

use crate::backend::BackendChoice;
use crate::error::VisionError;
use crate::estimator::{DetectConfig, PoseEstimator, ViewChoice, ViewSearch};
use crate::fall::{FallClassifier, FallRules, Verdict};
use crate::fall_mlp::{EMBEDDED_MLP_JSON, FallMlp};
use crate::locate::{locate_mlp, locate_model};
use crate::scores::best_score;

/// The most views one frame may be warped to: each view costs a model run (ranked search: a small
/// one), so this bounds the work and memory of one frame.
pub const MAX_VIEWS: usize = 64;

/// The fall classifiers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum ClassifierKind {
    /// The paper's keypoint rules ([`FallRules`]).
    #[default]
    Rules,
    /// The 34-20-20-2 MLP ([`FallMlp`]), from `models/fall-mlp.json` unless a path is given.
    Mlp,
}

impl ClassifierKind {
    /// Lower-case name, as on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rules => "rules",
            Self::Mlp => "mlp",
        }
    }
}

/// The viewpoints, as a plain choice (for command lines and reports).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Pov {
    /// The frame as the robot's low camera saw it.
    #[default]
    Robot,
    /// The frame warped to sampled human-height viewpoints; the most confident view wins.
    Human,
}

impl Pov {
    /// Lower-case name, as on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Robot => "robot",
            Self::Human => "human",
        }
    }
}

/// Where the human viewpoint's person-plane distances come from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HumanView {
    /// Number of plane distances tried (1..=[`MAX_VIEWS`]).
    pub samples: usize,
    /// Range of plane distances when no scan is given, or when the scan has no return inside the
    /// camera's field of view, metres (min, max).
    pub range_m: (f64, f64),
    /// With a scan, returns nearer than this are not taken as the person plane, metres.
    pub min_plane_distance_m: f64,
    /// The camera's yaw in the LiDAR frame, radians (for picking the scan's returns in view).
    pub camera_yaw_rad: f64,
    /// How the sampled views are searched.
    pub search: ViewSearch,
    /// Camera heights and the virtual camera's pitch.
    pub viewpoint: ViewpointConfig,
}

impl Default for HumanView {
    /// The defaults of every command and the patrol: 5 views over 1–4 m (or the scan's range in
    /// view, from 0.3 m), ranked at 320 px, a virtual camera 1.5 m high aimed at the plane's centre.
    fn default() -> Self {
        Self {
            samples: 5,
            range_m: (1.0, 4.0),
            min_plane_distance_m: 0.3,
            camera_yaw_rad: 0.0,
            search: ViewSearch::Ranked { rank_input_size: 320 },
            viewpoint: ViewpointConfig::default(),
        }
    }
}

impl HumanView {
    /// Checks the settings: 1..=[`MAX_VIEWS`] samples, 0 < min ≤ max finite range.
    pub fn validate(&self) -> Result<(), VisionError> {
        if self.samples == 0 || self.samples > MAX_VIEWS {
            return Err(VisionError::InvalidParameter(format!("{} views per frame requested; the bound is 1..={MAX_VIEWS}", self.samples)));
        }
        let (lo, hi) = self.range_m;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
            return Err(VisionError::InvalidParameter(format!("person-plane range [{lo}, {hi}] m must satisfy 0 < MIN <= MAX")));
        }
        if !(self.min_plane_distance_m.is_finite() && self.min_plane_distance_m >= 0.0 && self.camera_yaw_rad.is_finite()) {
            return Err(VisionError::InvalidParameter("min plane distance and camera yaw must be finite (distance ≥ 0)".into()));
        }
        Ok(())
    }

    /// The plane distances the scan gives: its valid returns inside the camera's field of view
    /// (from `min_plane_distance_m`); `None` when it has none there.
    pub fn scan_range(&self, scan: &LaserScan, hfov_rad: f64) -> Option<(f64, f64)> {
        let near = self.min_plane_distance_m;
        range_bounds_in_fov(scan, self.camera_yaw_rad, hfov_rad)
            .map(|b| (b.min_m.max(near), b.max_m.max(b.min_m.max(near))))
            .filter(|(lo, _)| *lo > 0.0)
    }

    /// The plane distances to try for a frame: [`HumanView::scan_range`] when a scan is given and
    /// has returns in view, else `range_m`.
    pub fn range_for(&self, scan: Option<&LaserScan>, hfov_rad: f64) -> (f64, f64) {
        scan.and_then(|s| self.scan_range(s, hfov_rad)).unwrap_or(self.range_m)
    }
}

/// Which viewpoint the detector judges.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "pov")]
pub enum ViewPolicy {
    /// The frame as the robot's low camera saw it.
    Robot,
    /// The paper's warp to sampled human-height viewpoints.
    Human(HumanView),
}

impl ViewPolicy {
    /// The policy's plain viewpoint.
    pub fn pov(&self) -> Pov {
        match self {
            Self::Robot => Pov::Robot,
            Self::Human(_) => Pov::Human,
        }
    }
}

/// The persons of one frame before any classifier: what [`FallDetector::poses`] returns, so that
/// several classifiers can judge one pose pass (as the evaluation does).
#[derive(Debug, Clone, PartialEq)]
pub struct FramePoses {
    /// Persons, in the frame's pixels.
    pub persons: Vec<Person>,
    /// The chosen view (human policy; `None` for the robot view or when no view had a person).
    pub view: Option<ViewChoice>,
    /// Best person score of each view at the size it was ranked (empty for the robot view).
    pub view_scores: Vec<f32>,
    /// Plane distances tried, metres (human policy).
    pub range_m: Option<(f64, f64)>,
}

impl FramePoses {
    /// The best person score (0 without persons).
    pub fn best_score(&self) -> f32 {
        best_score(&self.persons)
    }

    /// Judges every person with `classifier`.
    pub fn judge(self, classifier: &dyn FallClassifier) -> FrameDetection {
        let verdicts = self.persons.iter().map(|p| classifier.classify(p)).collect();
        FrameDetection { persons: self.persons, verdicts, view: self.view, view_scores: self.view_scores, range_m: self.range_m }
    }
}

/// The detector's reading of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameDetection {
    /// Persons, in the frame's pixels.
    pub persons: Vec<Person>,
    /// One verdict per person.
    pub verdicts: Vec<Verdict>,
    /// The chosen view (human policy; `None` for the robot view or when no view had a person).
    pub view: Option<ViewChoice>,
    /// Best person score of each view at the size it was ranked (empty for the robot view).
    pub view_scores: Vec<f32>,
    /// Plane distances tried, metres (human policy).
    pub range_m: Option<(f64, f64)>,
}

impl FrameDetection {
    /// The verdict of the frame: fallen if any person is judged fallen, not fallen if some person
    /// is judged and none fallen, `None` when no person was judged.
    pub fn verdict(&self) -> Option<bool> {
        if self.verdicts.contains(&Verdict::Fallen) {
            Some(true)
        } else if self.verdicts.contains(&Verdict::NotFallen) {
            Some(false)
        } else {
            None
        }
    }

    /// The best person score (0 without persons).
    pub fn best_score(&self) -> f32 {
        best_score(&self.persons)
    }

    /// Number of persons judged fallen.
    pub fn fallen_count(&self) -> usize {
        self.verdicts.iter().filter(|v| **v == Verdict::Fallen).count()
    }
}

/// A pose model, a fall classifier and a view policy: image (+ scan) in, verdicts out.
pub struct FallDetector {
    estimator: PoseEstimator,
    classifier: Box<dyn FallClassifier + Send + Sync>,
    policy: ViewPolicy,
    camera: Option<PinholeCamera>,
}

impl std::fmt::Debug for FallDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FallDetector")
            .field("backend", &self.estimator.backend_name())
            .field("policy", &self.policy)
            .field("camera", &self.camera)
            .finish_non_exhaustive()
    }
}

impl FallDetector {
    /// A builder with the defaults: the default model (see [`locate_model`]), automatic backend,
    /// the paper's rules, the robot's own view.
    pub fn builder() -> FallDetectorBuilder {
        FallDetectorBuilder::default()
    }

    /// Detects persons and judges each one.
    pub fn detect(&mut self, image: &RgbImage, scan: Option<&LaserScan>) -> Result<FrameDetection, VisionError> {
        let poses = self.poses(image, scan)?;
        Ok(poses.judge(self.classifier.as_ref()))
    }

    /// Detects persons without judging them (for several classifiers over one pose pass).
    pub fn poses(&mut self, image: &RgbImage, scan: Option<&LaserScan>) -> Result<FramePoses, VisionError> {
        match self.policy {
            ViewPolicy::Robot => {
                Ok(FramePoses { persons: self.estimator.detect(image)?, view: None, view_scores: Vec::new(), range_m: None })
            }
            ViewPolicy::Human(human) => {
                let range = human.range_for(scan, self.hfov_rad());
                let views = self.sample_views(image, &human, range)?;
                let found = self.estimator.detect_views(image, &views, human.search)?;
                Ok(FramePoses { persons: found.persons, view: found.chosen, view_scores: found.view_scores, range_m: Some(range) })
            }
        }
    }

    /// The views the human policy warps a frame of this size to (empty for the robot view).
    pub fn views_for(&self, image: &RgbImage, scan: Option<&LaserScan>) -> Result<Vec<ViewSample>, VisionError> {
        let ViewPolicy::Human(human) = &self.policy else { return Ok(Vec::new()) };
        self.sample_views(image, human, human.range_for(scan, self.hfov_rad()))
    }

    fn sample_views(&self, image: &RgbImage, human: &HumanView, (lo, hi): (f64, f64)) -> Result<Vec<ViewSample>, VisionError> {
        Ok(sample_views_for_image(self.camera.as_ref(), image.width(), image.height(), &human.viewpoint, lo, hi, human.samples)?)
    }

    /// The plane distances a scan gives the human policy (`None`: the robot view, or no return in
    /// the camera's field of view, so the fixed range would be used).
    pub fn scan_range_m(&self, scan: &LaserScan) -> Option<(f64, f64)> {
        let ViewPolicy::Human(human) = &self.policy else { return None };
        human.scan_range(scan, self.hfov_rad())
    }

    /// The robot camera's horizontal field of view: the calibration's, else the Omobot camera's.
    pub fn hfov_rad(&self) -> f64 {
        self.camera.as_ref().map_or(OMOBOT_CAMERA_HFOV_RAD, PinholeCamera::hfov_rad)
    }

    /// Judges one person with the detector's classifier.
    pub fn classify(&self, person: &Person) -> Verdict {
        self.classifier.classify(person)
    }

    /// The view policy.
    pub fn policy(&self) -> &ViewPolicy {
        &self.policy
    }

    /// The pose estimator (for benchmarks and experiments below the facade).
    pub fn estimator_mut(&mut self) -> &mut PoseEstimator {
        &mut self.estimator
    }

    /// The backend in use (`onnxruntime`, `tract`).
    pub fn backend_name(&self) -> &'static str {
        self.estimator.backend_name()
    }
}

/// Builds a [`FallDetector`]; every setting has the default of [`FallDetector::builder`].
#[derive(Default)]
pub struct FallDetectorBuilder {
    model: Option<PathBuf>,
    estimator: Option<PoseEstimator>,
    backend: BackendChoice,
    config: DetectConfig,
    kind: ClassifierKind,
    mlp_path: Option<PathBuf>,
    classifier: Option<Box<dyn FallClassifier + Send + Sync>>,
    policy: Option<ViewPolicy>,
    camera: Option<PinholeCamera>,
}

impl FallDetectorBuilder {
    /// The pose model file (default: [`locate_model`]'s).
    pub fn model(mut self, path: impl Into<PathBuf>) -> Self {
        self.model = Some(path.into());
        self
    }

    /// An already loaded pose estimator (replaces `model`, `backend` and `detect_config`).
    pub fn estimator(mut self, estimator: PoseEstimator) -> Self {
        self.estimator = Some(estimator);
        self
    }

    /// The inference backend.
    pub fn backend(mut self, backend: BackendChoice) -> Self {
        self.backend = backend;
        self
    }

    /// Decoder thresholds, input size and threads.
    pub fn detect_config(mut self, config: DetectConfig) -> Self {
        self.config = config;
        self
    }

    /// Which classifier (rules by default).
    pub fn classifier(mut self, kind: ClassifierKind) -> Self {
        self.kind = kind;
        self
    }

    /// The MLP weights for [`ClassifierKind::Mlp`] (default: [`locate_mlp`]'s).
    pub fn mlp_path(mut self, path: impl Into<PathBuf>) -> Self {
        self.mlp_path = Some(path.into());
        self
    }

    /// Any classifier (replaces `classifier` and `mlp_path`), e.g. rules with other thresholds.
    pub fn custom_classifier(mut self, classifier: Box<dyn FallClassifier + Send + Sync>) -> Self {
        self.classifier = Some(classifier);
        self
    }

    /// The view policy (robot view by default).
    pub fn view(mut self, policy: ViewPolicy) -> Self {
        self.policy = Some(policy);
        self
    }

    /// The robot camera's calibration, rescaled to each frame (default: the Omobot camera's field
    /// of view with the principal point at the centre).
    pub fn camera(mut self, camera: Option<PinholeCamera>) -> Self {
        self.camera = camera;
        self
    }

    /// Loads the model and classifier and checks the settings.
    pub fn build(self) -> Result<FallDetector, VisionError> {
        let policy = self.policy.unwrap_or(ViewPolicy::Robot);
        if let ViewPolicy::Human(h) = &policy {
            h.validate()?;
        }
        let classifier: Box<dyn FallClassifier + Send + Sync> = match (self.classifier, self.kind) {
            (Some(c), _) => c,
            (None, ClassifierKind::Rules) => Box::new(FallRules::default()),
            (None, ClassifierKind::Mlp) => match locate_mlp(self.mlp_path.as_deref()) {
                Ok(path) => Box::new(FallMlp::load(&path)?),
                // No weights on disk and none asked for by path: the compiled-in copy.
                Err(VisionError::ModelNotFound { .. }) if self.mlp_path.is_none() => Box::new(FallMlp::from_json(EMBEDDED_MLP_JSON)?),
                Err(e) => return Err(e),
            },
        };
        let estimator = match self.estimator {
            Some(e) => e,
            None => PoseEstimator::load(&locate_model(self.model.as_deref())?, self.backend, self.config)?,
        };
        Ok(FallDetector { estimator, classifier, policy, camera: self.camera })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn too_many_views_are_refused_with_the_bound() {
        let h = HumanView { samples: 10_000, ..HumanView::default() };
        let e = h.validate().unwrap_err().to_string();
        assert!(e.contains("10000") && e.contains(&MAX_VIEWS.to_string()), "{e}");
        assert!(HumanView { samples: 0, ..HumanView::default() }.validate().is_err());
        assert!(HumanView { range_m: (2.0, 1.0), ..HumanView::default() }.validate().is_err());
        assert!(HumanView::default().validate().is_ok());
    }

    #[test]
    fn range_comes_from_the_scan_in_view_else_the_fixed_range() {
        let h = HumanView::default();
        let scan = LaserScan {
            angle_min_rad: -std::f64::consts::PI,
            angle_increment_rad: std::f64::consts::FRAC_PI_2,
            ranges_m: vec![9.0, 2.0, 2.5, 4.0],
            range_min_m: 0.02,
            range_max_m: 12.0,
        };
        assert_eq!(h.range_for(Some(&scan), 1.0), (2.5, 2.5));
        assert_eq!(h.range_for(None, 1.0), (1.0, 4.0));
        // A return nearer than the minimum plane distance is lifted to it.
        let near = LaserScan { ranges_m: vec![9.0, 2.0, 0.1, 4.0], ..scan.clone() };
        assert_eq!(h.range_for(Some(&near), 1.0), (0.3, 0.3));
        // Nothing in view: the fixed range.
        let none = LaserScan { ranges_m: vec![9.0, 2.0, f64::NAN, 4.0], ..scan };
        assert_eq!(h.range_for(Some(&none), 1.0), (1.0, 4.0));
    }

    #[test]
    fn frame_verdict_is_fallen_if_any_person_fell() {
        let p = Person { bbox: omobot_core::BoxXyxy::default(), score: 0.9, keypoints: [omobot_core::Keypoint::default(); 17] };
        let d = FrameDetection {
            persons: vec![p.clone(), p],
            verdicts: vec![Verdict::NotFallen, Verdict::Fallen],
            view: None,
            view_scores: Vec::new(),
            range_m: None,
        };
        assert_eq!(d.verdict(), Some(true));
        assert_eq!(d.fallen_count(), 1);
        let none = FrameDetection { verdicts: vec![Verdict::NotJudged, Verdict::NotJudged], ..d.clone() };
        assert_eq!(none.verdict(), None);
    }
}
