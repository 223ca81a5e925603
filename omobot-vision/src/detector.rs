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
    BoxXyxy, Homography, LaserScan, OMOBOT_CAMERA_HFOV_RAD, Person, PinholeCamera, ViewSample, ViewpointConfig, VirtualPitch,
    range_bounds_in_fov, sample_views_for_image,
};
use serde::{Deserialize, Serialize};

use crate::backend::{BackendChoice, load_model};
use crate::error::VisionError;
use crate::estimator::{DetectConfig, PoseEstimator, ViewChoice, ViewSearch};
use crate::fall::{FallClassifier, FallRules, Verdict};
use crate::fall_mlp::{EMBEDDED_MLP_JSON, EMBEDDED_PAPER_MLP_JSON, FallMlp};
use crate::locate::{locate_mlp, locate_model};
use crate::rotation::{QuarterTurn, RotationFallback, merge_rotated, rotate_frame, unrotate_person};
use crate::scores::{ViewCriterion, best_score};
use crate::view_scorer::ViewScorer;

/// The most views one frame may be warped to (plane distances × aim heights): each view costs a
/// model run (ranked search: a small one), so this bounds the work and memory of one frame.
pub use omobot_core::MAX_VIEWS;

/// The fall classifiers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum ClassifierKind {
    /// The paper's keypoint rules ([`FallRules`]).
    Rules,
    /// The default: the learned classifier ([`FallMlp`] on posture features), from `models/fall-mlp.json`
    /// unless a path is given.
    #[default]
    Mlp,
    /// The paper's 34-20-20-2 MLP on box-normalised keypoints, from `models/fall-mlp-paper.json`
    /// unless a path is given.
    PaperMlp,
}

impl ClassifierKind {
    /// Lower-case name, as on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rules => "rules",
            Self::Mlp => "mlp",
            Self::PaperMlp => "paper-mlp",
        }
    }

    /// The classifier: the rules, or the MLP from `mlp_path` (see [`load_fall_mlp`]).
    pub fn load(self, mlp_path: Option<&std::path::Path>) -> Result<Box<dyn FallClassifier + Send + Sync>, VisionError> {
        match self {
            Self::Rules => Ok(Box::new(FallRules::default())),
            Self::Mlp | Self::PaperMlp => Ok(Box::new(load_fall_mlp(self, mlp_path)?)),
        }
    }
}

/// The weights of an MLP kind (with both verdict scores): `path` when given, else the committed
/// file found by [`locate_mlp`] / [`crate::locate_paper_mlp`], else the compiled-in copy. The
/// rules kind has no weights: it is read as [`ClassifierKind::Mlp`].
pub fn load_fall_mlp(kind: ClassifierKind, path: Option<&std::path::Path>) -> Result<FallMlp, VisionError> {
    let (found, embedded) = match kind {
        ClassifierKind::PaperMlp => (crate::locate::locate_paper_mlp(path), EMBEDDED_PAPER_MLP_JSON),
        ClassifierKind::Rules | ClassifierKind::Mlp => (locate_mlp(path), EMBEDDED_MLP_JSON),
    };
    match found {
        Ok(p) => FallMlp::load(&p),
        // No weights on disk and none asked for by path: the compiled-in copy.
        Err(VisionError::ModelNotFound { .. }) if path.is_none() => FallMlp::from_json(embedded),
        Err(e) => Err(e),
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
    /// Aim heights searched as well (each plane distance is tried at each), replacing the
    /// viewpoint's pitch when more than one.
    #[serde(default)]
    pub aim: AimSearch,
    /// How the views are ranked.
    #[serde(default)]
    pub criterion: ViewCriterion,
}

/// The virtual camera's aim heights searched with each plane distance: `count` heights spread
/// evenly over [`min_m`, `max_m`] above the floor ([`VirtualPitch::LookAtHeight`]). One height
/// (the default) means no aim search: the viewpoint's own pitch is used.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AimSearch {
    /// Number of aim heights (1 = no aim search).
    pub count: usize,
    /// Lowest aim height, metres above the floor.
    pub min_m: f64,
    /// Highest aim height, metres above the floor.
    pub max_m: f64,
}

impl Default for AimSearch {
    /// No aim search; when enabled, 0.15–0.9 m (from the robot camera's height to a standing
    /// person's hips).
    fn default() -> Self {
        Self { count: 1, min_m: 0.15, max_m: 0.9 }
    }
}

impl AimSearch {
    /// The aim heights, metres (empty when there is no aim search).
    pub fn heights_m(&self) -> Vec<f64> {
        match self.count {
            0 | 1 => Vec::new(),
            n => (0..n).map(|i| self.min_m + (self.max_m - self.min_m) * i as f64 / (n - 1) as f64).collect(),
        }
    }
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
            aim: AimSearch::default(),
            criterion: ViewCriterion::BestScore,
        }
    }
}

impl HumanView {
    /// Checks the settings: 1..=[`MAX_VIEWS`] views (plane distances × aim heights), 0 < min ≤ max
    /// finite ranges.
    pub fn validate(&self) -> Result<(), VisionError> {
        let views = self.samples.saturating_mul(self.aim.count.max(1));
        if self.samples == 0 || views > MAX_VIEWS {
            return Err(VisionError::InvalidParameter(format!(
                "{views} views per frame requested (plane distances × aim heights); the bound is 1..={MAX_VIEWS} views"
            )));
        }
        let a = &self.aim;
        if a.count > 1 && !(a.min_m.is_finite() && a.max_m.is_finite() && a.min_m >= 0.0 && a.min_m <= a.max_m) {
            return Err(VisionError::InvalidParameter(format!("aim heights [{}, {}] m must satisfy 0 <= MIN <= MAX", a.min_m, a.max_m)));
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
    /// The frame was also searched turned by ±90° (see [`RotationFallback`]).
    pub rotated: bool,
    /// The frame's size, pixels (width, height); a human view has the frame's size too.
    pub frame_size_px: (u32, u32),
}

impl FramePoses {
    /// The best person score (0 without persons).
    pub fn best_score(&self) -> f32 {
        best_score(&self.persons)
    }

    /// The persons as the classifier sees them: in the chosen human view's pixels (the pose as a
    /// camera at human height would see it, which is what the view search is for), else in the
    /// frame's pixels. Same order as `persons`.
    pub fn judged_persons(&self) -> Vec<Person> {
        match &self.view {
            Some(v) => self.persons.iter().map(|p| person_in_view(p, &v.homography)).collect(),
            None => self.persons.clone(),
        }
    }

    /// Whether the frame's edge cuts each person ([`Person::is_cut_by_frame`]): in the frame's
    /// pixels, or, in a human view, in the view's (same size) either. Same order as `persons`.
    pub fn cut_by_frame(&self, judged: &[Person]) -> Vec<bool> {
        let (w, h) = self.frame_size_px;
        self.persons
            .iter()
            .zip(judged)
            .map(|(p, seen)| p.is_cut_by_frame(w, h) || (self.view.is_some() && seen.is_cut_by_frame(w, h)))
            .collect()
    }

    /// Judges every person with `classifier` (in the chosen view, see [`FramePoses::judged_persons`];
    /// persons the frame's edge cuts through [`FallClassifier::classify_framed`]).
    pub fn judge(self, classifier: &dyn FallClassifier) -> FrameDetection {
        let judged = self.judged_persons();
        let cut = self.cut_by_frame(&judged);
        let verdicts = judged.iter().zip(cut).map(|(p, c)| classifier.classify_framed(p, c)).collect();
        FrameDetection {
            persons: self.persons,
            verdicts,
            view: self.view,
            view_scores: self.view_scores,
            range_m: self.range_m,
            rotated: self.rotated,
        }
    }
}

/// A person in frame pixels mapped into a view by its homography (frame → view pixels): keypoints
/// mapped, the box the axis-aligned box of its mapped corners. Points the homography sends to
/// infinity keep their frame position with score 0.
///
/// ```
/// use omobot_core::{BoxXyxy, Homography, Keypoint, Person};
/// use omobot_vision::person_in_view;
/// let double = Homography::new(nalgebra::Matrix3::new(2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0)).unwrap();
/// let p = Person { bbox: BoxXyxy { x1: 1.0, y1: 2.0, x2: 3.0, y2: 4.0 }, score: 0.9, keypoints: [Keypoint { x: 1.0, y: 1.0, score: 0.8 }; 17] };
/// let q = person_in_view(&p, &double);
/// assert_eq!((q.bbox.x1, q.bbox.y2, q.keypoints[0].x), (2.0, 8.0, 2.0));
/// ```
pub fn person_in_view(person: &Person, homography: &Homography) -> Person {
    let map = |x: f32, y: f32| {
        homography
            .apply(&nalgebra::Point2::new(f64::from(x), f64::from(y)))
            .map(|q| (q.x as f32, q.y as f32))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
    };
    let mut out = person.clone();
    for k in &mut out.keypoints {
        match map(k.x, k.y) {
            Some((x, y)) => (k.x, k.y) = (x, y),
            None => k.score = 0.0,
        }
    }
    let corners: Option<Vec<(f32, f32)>> = person.bbox.corners().into_iter().map(|(x, y)| map(x, y)).collect();
    if let Some(b) = corners.and_then(BoxXyxy::enclosing) {
        out.bbox = b;
    }
    out
}

/// The detector's reading of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameDetection {
    /// Persons, in the frame's pixels.
    pub persons: Vec<Person>,
    /// One verdict per person (judged in the chosen view, see [`FramePoses::judged_persons`]).
    pub verdicts: Vec<Verdict>,
    /// The chosen view (human policy; `None` for the robot view or when no view had a person).
    pub view: Option<ViewChoice>,
    /// Best person score of each view at the size it was ranked (empty for the robot view).
    pub view_scores: Vec<f32>,
    /// Plane distances tried, metres (human policy).
    pub range_m: Option<(f64, f64)>,
    /// The frame was also searched turned by ±90° (see [`RotationFallback`]).
    pub rotated: bool,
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
    rotation: Option<RotationFallback>,
    /// The learned view criterion's scorer, loaded once by the builder (only for that criterion).
    view_scorer: Option<ViewScorer>,
}

impl std::fmt::Debug for FallDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FallDetector")
            .field("backend", &self.estimator.backend_name())
            .field("policy", &self.policy)
            .field("camera", &self.camera)
            .field("rotation", &self.rotation)
            .finish_non_exhaustive()
    }
}

impl FallDetector {
    /// A builder with the defaults: the default model (see [`locate_model`]), automatic backend,
    /// the posture MLP, the robot's own view, the ±90° rotation fallback below score 0.5.
    pub fn builder() -> FallDetectorBuilder {
        FallDetectorBuilder { rotation: Some(RotationFallback::default()), ..FallDetectorBuilder::default() }
    }

    /// Detects persons and judges each one.
    pub fn detect(&mut self, image: &RgbImage, scan: Option<&LaserScan>) -> Result<FrameDetection, VisionError> {
        let poses = self.poses(image, scan)?;
        Ok(poses.judge(self.classifier.as_ref()))
    }

    /// Detects persons without judging them (for several classifiers over one pose pass).
    pub fn poses(&mut self, image: &RgbImage, scan: Option<&LaserScan>) -> Result<FramePoses, VisionError> {
        let mut poses = self.view_poses(image, scan)?;
        if let Some(fallback) = self.rotation
            && poses.best_score() < fallback.below_score
        {
            let mut turned = Vec::new();
            for turn in [QuarterTurn::Clockwise, QuarterTurn::CounterClockwise] {
                let found = self.estimator.detect(&rotate_frame(image, turn))?;
                turned.extend(found.iter().map(|p| unrotate_person(p, turn, image.width(), image.height())));
            }
            let decode = self.estimator.config().decode;
            let upright = std::mem::take(&mut poses.persons);
            poses.persons = merge_rotated(upright, turned, decode.iou_threshold, decode.max_detections);
            poses.rotated = true;
        }
        Ok(poses)
    }

    fn view_poses(&mut self, image: &RgbImage, scan: Option<&LaserScan>) -> Result<FramePoses, VisionError> {
        match self.policy {
            ViewPolicy::Robot => Ok(FramePoses {
                persons: self.estimator.detect(image)?,
                view: None,
                view_scores: Vec::new(),
                range_m: None,
                rotated: false,
                frame_size_px: image.dimensions(),
            }),
            ViewPolicy::Human(human) => {
                let range = human.range_for(scan, self.hfov_rad());
                let views = self.sample_views(image, &human, range)?;
                let found = self.estimator.detect_views_by(image, &views, human.search, human.criterion, self.view_scorer.as_ref())?;
                Ok(FramePoses {
                    persons: found.persons,
                    view: found.chosen,
                    view_scores: found.view_scores,
                    range_m: Some(range),
                    rotated: false,
                    frame_size_px: image.dimensions(),
                })
            }
        }
    }

    /// The views the human policy warps a frame of this size to (empty for the robot view).
    pub fn views_for(&self, image: &RgbImage, scan: Option<&LaserScan>) -> Result<Vec<ViewSample>, VisionError> {
        let ViewPolicy::Human(human) = &self.policy else { return Ok(Vec::new()) };
        self.sample_views(image, human, human.range_for(scan, self.hfov_rad()))
    }

    fn sample_views(&self, image: &RgbImage, human: &HumanView, (lo, hi): (f64, f64)) -> Result<Vec<ViewSample>, VisionError> {
        let sample = |viewpoint: &ViewpointConfig| {
            sample_views_for_image(self.camera.as_ref(), image.width(), image.height(), viewpoint, lo, hi, human.samples)
        };
        let aims = human.aim.heights_m();
        if aims.is_empty() {
            return Ok(sample(&human.viewpoint)?);
        }
        let mut views = Vec::with_capacity(aims.len() * human.samples);
        for aim_height_m in aims {
            views.extend(sample(&ViewpointConfig { virtual_pitch: VirtualPitch::LookAtHeight { aim_height_m }, ..human.viewpoint })?);
        }
        Ok(views)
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
    rank_model: Option<PathBuf>,
    estimator: Option<PoseEstimator>,
    backend: BackendChoice,
    config: DetectConfig,
    kind: ClassifierKind,
    mlp_path: Option<PathBuf>,
    classifier: Option<Box<dyn FallClassifier + Send + Sync>>,
    policy: Option<ViewPolicy>,
    camera: Option<PinholeCamera>,
    rotation: Option<RotationFallback>,
    view_scorer: Option<ViewScorer>,
}

impl FallDetectorBuilder {
    /// The pose model file (default: [`locate_model`]'s).
    pub fn model(mut self, path: impl Into<PathBuf>) -> Self {
        self.model = Some(path.into());
        self
    }

    /// A second pose model that only ranks the views of a ranked human-view search (e.g.
    /// `models/yolo11n-pose-int8.onnx`, see [`PoseEstimator::with_rank_model`]); loaded with the
    /// same backend and runtime settings.
    pub fn rank_model(mut self, path: impl Into<PathBuf>) -> Self {
        self.rank_model = Some(path.into());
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

    /// Which classifier (the posture MLP by default).
    pub fn classifier(mut self, kind: ClassifierKind) -> Self {
        self.kind = kind;
        self
    }

    /// The MLP weights for the MLP kinds (default: the committed file, see [`load_fall_mlp`]).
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

    /// Also search the frame turned by ±90° when the chosen view has no confident person (on by
    /// default, below score 0.5; `None` turns it off): finds people lying across the frame that
    /// the pose model misses upright.
    pub fn rotation_fallback(mut self, fallback: Option<RotationFallback>) -> Self {
        self.rotation = fallback;
        self
    }

    /// The scorer of the learned view criterion (default: [`ViewScorer::load_default`]'s, read
    /// by [`FallDetectorBuilder::build`] when the human view ranks by [`ViewCriterion::Learned`]).
    pub fn view_scorer(mut self, scorer: ViewScorer) -> Self {
        self.view_scorer = Some(scorer);
        self
    }

    /// Loads the model, the classifier and (for the learned view criterion) the view scorer, and
    /// checks the settings.
    pub fn build(self) -> Result<FallDetector, VisionError> {
        let policy = self.policy.unwrap_or(ViewPolicy::Robot);
        if let ViewPolicy::Human(h) = &policy {
            h.validate()?;
        }
        let classifier = match self.classifier {
            Some(c) => c,
            None => self.kind.load(self.mlp_path.as_deref())?,
        };
        let estimator = match self.estimator {
            Some(e) => e,
            None => PoseEstimator::load(&locate_model(self.model.as_deref())?, self.backend, self.config)?,
        };
        let estimator = match &self.rank_model {
            Some(path) => estimator.with_rank_model(load_model(path, self.backend, &self.config.runtime)?)?,
            None => estimator,
        };
        if let Some(r) = self.rotation
            && !(0.0..=1.0).contains(&r.below_score)
        {
            return Err(VisionError::InvalidParameter(format!("rotation fallback score {} is not in [0, 1]", r.below_score)));
        }
        let view_scorer = match (&policy, self.view_scorer) {
            (ViewPolicy::Human(h), None) if h.criterion == ViewCriterion::Learned => Some(ViewScorer::load_default(None)?),
            (_, given) => given,
        };
        Ok(FallDetector { estimator, classifier, policy, camera: self.camera, rotation: self.rotation, view_scorer })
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
        // Distances × aim heights count against the bound.
        let aimed = HumanView { samples: 16, aim: AimSearch { count: 5, ..AimSearch::default() }, ..HumanView::default() };
        assert!(aimed.validate().unwrap_err().to_string().contains("80"));
        let three = AimSearch { count: 3, min_m: 0.2, max_m: 1.0 };
        for (got, want) in three.heights_m().iter().zip([0.2, 0.6, 1.0]) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        assert_eq!(three.heights_m().len(), 3);
        assert!(AimSearch::default().heights_m().is_empty());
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

    /// A person lying along x at `x0`, detection score `score`.
    fn lying(x0: f32, score: f32) -> Person {
        let xs = [20.0, 18.0, 18.0, 16.0, 16.0, 40.0, 40.0, 60.0, 60.0, 80.0, 80.0, 100.0, 100.0, 130.0, 130.0, 160.0, 160.0];
        let ys = [300.0, 295.0, 305.0, 292.0, 308.0, 290.0, 310.0, 288.0, 312.0, 288.0, 312.0, 292.0, 308.0, 293.0, 307.0, 294.0, 306.0];
        let keypoints = std::array::from_fn(|i| omobot_core::Keypoint { x: x0 + xs[i], y: ys[i], score: 0.9 });
        Person { bbox: BoxXyxy { x1: x0, y1: 280.0, x2: x0 + 170.0, y2: 320.0 }, score, keypoints }
    }

    fn poses_of(persons: Vec<Person>) -> FramePoses {
        FramePoses { persons, view: None, view_scores: Vec::new(), range_m: None, rotated: false, frame_size_px: (640, 480) }
    }

    #[test]
    fn persons_cut_by_the_frame_need_the_cut_verdict_score() {
        let mut mlp = FallMlp::from_json(EMBEDDED_MLP_JSON).unwrap();
        mlp.verdict_score_threshold = 0.3;
        mlp.cut_verdict_score_threshold = Some(0.5);
        // Cut by the left edge, wholly in the frame, cut by the right edge.
        let poses = poses_of(vec![lying(0.0, 0.45), lying(200.0, 0.45), lying(470.0, 0.45)]);
        assert_eq!(poses.cut_by_frame(&poses.judged_persons()), vec![true, false, true]);
        assert_eq!(poses.clone().judge(&mlp).verdicts, vec![Verdict::NotJudged, Verdict::Fallen, Verdict::NotJudged]);
        // Sure enough of a cut person: judged; one score for both: today's verdicts.
        let sure = poses_of(vec![lying(0.0, 0.6)]);
        assert_eq!(sure.judge(&mlp).verdicts, vec![Verdict::Fallen]);
        mlp.cut_verdict_score_threshold = Some(0.3);
        assert_eq!(poses.judge(&mlp).verdicts, vec![Verdict::Fallen; 3]);
    }

    #[test]
    fn the_default_mlp_asks_more_of_persons_cut_by_the_frame() {
        // The committed settings: 0.4 for whole persons, 0.5 for cut ones (models/README.md).
        let mlp = ClassifierKind::Mlp.load(None).unwrap();
        let poses = poses_of(vec![lying(0.0, 0.45), lying(200.0, 0.45), lying(200.0, 0.35)]);
        let verdicts = poses.judge(mlp.as_ref()).verdicts;
        assert_eq!(verdicts, vec![Verdict::NotJudged, Verdict::Fallen, Verdict::NotJudged]);
        let committed = FallMlp::from_json(EMBEDDED_MLP_JSON).unwrap();
        assert_eq!((committed.verdict_score_threshold, committed.cut_verdict_score()), (0.4, 0.5));
    }

    #[test]
    fn persons_are_judged_in_the_chosen_view() {
        // Regression: the human view's persons were judged in the robot frame's pixels, so the
        // view search changed which persons were found but not the pose the classifier saw.
        let squash = Homography::new(nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.25, 0.0, 0.0, 0.0, 1.0)).unwrap();
        let p = Person {
            bbox: BoxXyxy { x1: 0.0, y1: 0.0, x2: 100.0, y2: 200.0 },
            score: 0.9,
            keypoints: [omobot_core::Keypoint { x: 50.0, y: 100.0, score: 0.9 }; 17],
        };
        let view = ViewChoice { index: 0, distance_m: 2.0, pitch_rad: 0.5, homography: squash, best_score: 0.9 };
        let poses = FramePoses {
            persons: vec![p.clone()],
            view: Some(view),
            view_scores: vec![0.9],
            range_m: Some((1.0, 4.0)),
            rotated: false,
            frame_size_px: (640, 480),
        };
        let seen = poses.judged_persons();
        assert_eq!(seen[0].bbox.y2, 50.0);
        assert_eq!(seen[0].keypoints[3].y, 25.0);
        // Wider than tall in the view: the rules' box test fires there, not in the frame.
        assert_eq!(poses.clone().judge(&FallRules::default()).verdicts, vec![Verdict::Fallen]);
        let robot = FramePoses { view: None, ..poses };
        assert_eq!(robot.judge(&FallRules::default()).verdicts, vec![Verdict::NotFallen]);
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
            rotated: false,
        };
        assert_eq!(d.verdict(), Some(true));
        assert_eq!(d.fallen_count(), 1);
        let none = FrameDetection { verdicts: vec![Verdict::NotJudged, Verdict::NotJudged], ..d.clone() };
        assert_eq!(none.verdict(), None);
    }
}
