//! The pose pipeline: letterbox (optionally fused with a viewpoint warp) → model → decode + NMS →
//! coordinates in the input image's pixels; and the paper's search over sampled viewpoints.

use std::path::Path;

use image::RgbImage;
use nalgebra::Point2;
use ndarray::{Array3, Array4, ArrayView4, Axis};
use omobot_core::{BoxXyxy, Homography, Keypoint, Person, ViewSample};
use serde::{Deserialize, Serialize};

use crate::backend::{BackendChoice, InputSpec, PoseModel, RuntimeOptions, load_model};
use crate::decode::{DecodeParams, decode_predictions};
use crate::error::VisionError;
use crate::preprocess::{LetterboxGeometry, fill_input_on};
use crate::scores::{ViewCriterion, best_score, best_view};
use crate::view_scorer::ViewScorer;

/// Settings of the pipeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectConfig {
    /// Decoder thresholds.
    pub decode: DecodeParams,
    /// Square input size used when the model's height/width are dynamic (Ultralytics' `imgsz`, 640).
    pub input_size: u32,
    /// How ONNX Runtime runs the model (threads, spinning, optimisation).
    pub runtime: RuntimeOptions,
    /// The input's shape on a model with dynamic height and width.
    pub letterbox: LetterboxMode,
}

impl Default for DetectConfig {
    fn default() -> Self {
        Self { decode: DecodeParams::default(), input_size: 640, runtime: RuntimeOptions::default(), letterbox: LetterboxMode::default() }
    }
}

/// The stride every YOLO input side is a multiple of (its coarsest feature map is 1/32 of the input).
pub const INPUT_STRIDE: u32 = 32;

/// The input's shape on a model with dynamic height and width (a fixed-size model takes its own).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum LetterboxMode {
    /// The smallest stride-32 rectangle holding the image scaled to the input size, as Ultralytics'
    /// predictor does (`LetterBox(auto=True)`): 480×640 for a 3:4 photo, 384×640 for 16:9.
    #[default]
    Rect,
    /// Always the square `input_size`×`input_size` (Ultralytics' `auto=False`).
    Square,
}

/// How [`PoseEstimator::detect_views`] searches the sampled views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "mode")]
pub enum ViewSearch {
    /// Every view at full input size (K model runs' worth of work, batched when possible).
    Exhaustive,
    /// Rank every view at a reduced square input size, then run only the best at full size.
    /// Needs a model with dynamic height/width; with a fixed-size model it is [`ViewSearch::Exhaustive`].
    Ranked {
        /// Input size for ranking, a multiple of 32 (e.g. 320).
        rank_input_size: u32,
    },
}

/// The view searches, as a plain choice (for command lines); [`ViewSearch::new`] adds the size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum SearchKind {
    /// Every view at full size.
    Exhaustive,
    /// Rank the views at a reduced size, run the best at full size.
    #[default]
    Ranked,
}

impl From<ViewSearch> for SearchKind {
    fn from(search: ViewSearch) -> Self {
        match search {
            ViewSearch::Exhaustive => Self::Exhaustive,
            ViewSearch::Ranked { .. } => Self::Ranked,
        }
    }
}

impl ViewSearch {
    /// The search of `kind`, ranking at `rank_input_size` (a multiple of 32) when ranked.
    pub fn new(kind: SearchKind, rank_input_size: u32) -> Self {
        match kind {
            SearchKind::Exhaustive => Self::Exhaustive,
            SearchKind::Ranked => Self::Ranked { rank_input_size },
        }
    }
}

/// Which view won, and why.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ViewChoice {
    /// Index into the views given.
    pub index: usize,
    /// The view's plane distance, metres.
    pub distance_m: f64,
    /// The view's virtual-camera pitch, radians.
    pub pitch_rad: f64,
    /// Robot pixels → virtual pixels.
    pub homography: Homography,
    /// Best person score in that view.
    pub best_score: f32,
}

/// The result of a viewpoint search; persons are in the input image's pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewDetection {
    /// Persons of the chosen view, mapped back with H⁻¹.
    pub persons: Vec<Person>,
    /// The chosen view, `None` when no view had a person.
    pub chosen: Option<ViewChoice>,
    /// Best person score of each view at the size it was ranked (0 for none).
    pub view_scores: Vec<f32>,
}

/// A loaded pose model with its pipeline settings, and optionally a second, cheaper model (e.g.
/// the int8 export of the same network) that only ranks the views of a ranked search.
pub struct PoseEstimator {
    model: Box<dyn PoseModel>,
    rank_model: Option<Box<dyn PoseModel>>,
    config: DetectConfig,
}

fn clip_point(x: f32, y: f32, w: f32, h: f32) -> (f32, f32) {
    (x.clamp(0.0, w), y.clamp(0.0, h))
}

impl PoseEstimator {
    /// Loads a model file with a backend.
    pub fn load(path: &Path, backend: BackendChoice, config: DetectConfig) -> Result<Self, VisionError> {
        let model = load_model(path, backend, &config.runtime)?;
        Self::new(model, config)
    }

    /// Wraps an already loaded model.
    pub fn new(model: Box<dyn PoseModel>, config: DetectConfig) -> Result<Self, VisionError> {
        if config.input_size == 0 || !config.input_size.is_multiple_of(32) {
            return Err(VisionError::InvalidParameter(format!("input size {} is not a positive multiple of 32", config.input_size)));
        }
        Ok(Self { model, rank_model: None, config })
    }

    /// Ranks the views of a [`ViewSearch::Ranked`] search with `model` (both models must take a
    /// dynamic height and width): the view is chosen from `model`'s persons at the ranking size, and
    /// the chosen view is still run at full size by the main model, which gives every person
    /// returned. An int8 export of the same network ranks for about two thirds of the cost.
    pub fn with_rank_model(mut self, model: Box<dyn PoseModel>) -> Result<Self, VisionError> {
        let spec = model.input_spec();
        if spec.width.is_some() || spec.height.is_some() || !self.dynamic_size() {
            return Err(VisionError::UnsupportedModel(
                "a ranking model needs the main model and itself to take a dynamic height and width".into(),
            ));
        }
        self.rank_model = Some(model);
        Ok(self)
    }

    /// Whether a separate model ranks the views ([`PoseEstimator::with_rank_model`]).
    pub fn has_rank_model(&self) -> bool {
        self.rank_model.is_some()
    }

    /// The backend in use.
    pub fn backend_name(&self) -> &'static str {
        self.model.backend_name()
    }

    /// The model's input axes.
    pub fn input_spec(&self) -> InputSpec {
        self.model.input_spec()
    }

    /// The pipeline settings.
    pub fn config(&self) -> &DetectConfig {
        &self.config
    }

    /// The full-size model input (width, height): the model's own when fixed, else `input_size`
    /// square (with [`LetterboxMode::Rect`] the largest input; see [`PoseEstimator::geometry`]).
    pub fn input_size(&self) -> (u32, u32) {
        let spec = self.model.input_spec();
        (spec.width.unwrap_or(self.config.input_size), spec.height.unwrap_or(self.config.input_size))
    }

    /// Where an image of `width`×`height` lands in the model input at `size` (the full input size,
    /// or the ranking size): the model's fixed input when it has one, else the rect or square
    /// letterbox of [`DetectConfig::letterbox`].
    pub fn geometry(&self, width: u32, height: u32, size: u32) -> LetterboxGeometry {
        let spec = self.model.input_spec();
        match (spec.width, spec.height, self.config.letterbox) {
            (None, None, LetterboxMode::Rect) => LetterboxGeometry::rect(width, height, size, INPUT_STRIDE),
            (w, h, _) => LetterboxGeometry::new(width, height, w.unwrap_or(size), h.unwrap_or(size)),
        }
    }

    fn dynamic_size(&self) -> bool {
        let spec = self.model.input_spec();
        spec.width.is_none() && spec.height.is_none()
    }

    /// Builds a model input batch: one slot per view (`None` = the robot's own view), each the
    /// image letterboxed (and warped) as `geometry` says (from [`PoseEstimator::geometry`]; every
    /// view has the image's size, so the slots share one shape), each slot on at most
    /// [`RuntimeOptions::threads`] threads. Returns the batch and the geometry.
    pub fn prepare(
        &self,
        image: &RgbImage,
        views: &[Option<&Homography>],
        geometry: LetterboxGeometry,
    ) -> (Array4<f32>, LetterboxGeometry) {
        let (width, height) = (geometry.input_width, geometry.input_height);
        let mut batch = Array4::<f32>::zeros((views.len(), 3, height as usize, width as usize));
        for (mut slot, view) in batch.axis_iter_mut(Axis(0)).zip(views) {
            if let Some(buf) = slot.as_slice_mut() {
                fill_input_on(image, *view, &geometry, buf, self.config.runtime.threads);
            }
        }
        (batch, geometry)
    }

    /// Runs the model on a batch, splitting it into single images when the model's batch is fixed at 1.
    pub fn infer(&mut self, batch: ArrayView4<'_, f32>) -> Result<Array3<f32>, VisionError> {
        infer_on(self.model.as_mut(), batch)
    }

    /// Decodes a batch output and maps each slot's persons into the source image's pixels
    /// (undoing the letterbox, then H⁻¹ for warped slots; clipped to the image).
    pub fn postprocess(&self, output: &Array3<f32>, geometry: &LetterboxGeometry, views: &[Option<&Homography>]) -> Vec<Vec<Person>> {
        output
            .axis_iter(Axis(0))
            .zip(views)
            .map(|(head, view)| decode_predictions(head, &self.config.decode).into_iter().map(|p| to_source(&p, geometry, *view)).collect())
            .collect()
    }

    /// Detects persons in the robot's own view (no warp), in the image's pixels.
    pub fn detect(&mut self, image: &RgbImage) -> Result<Vec<Person>, VisionError> {
        Ok(self.run_views(image, &[None], self.config.input_size)?.pop().unwrap_or_default())
    }

    /// Detects persons in the image warped by `view` (source pixels → virtual pixels, the virtual
    /// image having the source's size), in the warped image's pixels: what the model sees when the
    /// camera is moved as `view` says. Used by the pitch-robustness experiment.
    pub fn detect_warped(&mut self, image: &RgbImage, view: &Homography) -> Result<Vec<Person>, VisionError> {
        let geometry = self.geometry(image.width(), image.height(), self.config.input_size);
        let (batch, geom) = self.prepare(image, &[Some(view)], geometry);
        let out = self.infer(batch.view())?;
        Ok(self.postprocess(&out, &geom, &[None]).pop().unwrap_or_default())
    }

    fn run_views(&mut self, image: &RgbImage, views: &[Option<&Homography>], size: u32) -> Result<Vec<Vec<Person>>, VisionError> {
        self.run_views_on(image, views, size, false)
    }

    /// The persons of each view at input size `size`, from the ranking model when `ranking` and
    /// there is one, else from the main model.
    fn run_views_on(
        &mut self,
        image: &RgbImage,
        views: &[Option<&Homography>],
        size: u32,
        ranking: bool,
    ) -> Result<Vec<Vec<Person>>, VisionError> {
        let geometry = self.geometry(image.width(), image.height(), size);
        let (batch, geom) = self.prepare(image, views, geometry);
        let model = match (ranking, self.rank_model.as_mut()) {
            (true, Some(m)) => m.as_mut(),
            _ => self.model.as_mut(),
        };
        let out = infer_on(model, batch.view())?;
        Ok(self.postprocess(&out, &geom, views))
    }

    /// The paper's human-viewpoint search: warp the frame with each sampled homography, run the
    /// model, keep the view whose best person score is highest, and return its persons mapped
    /// back into the input image's pixels.
    pub fn detect_views(&mut self, image: &RgbImage, views: &[ViewSample], search: ViewSearch) -> Result<ViewDetection, VisionError> {
        self.detect_views_by(image, views, search, ViewCriterion::BestScore, None)
    }

    /// [`PoseEstimator::detect_views`], ranking the views by `criterion` ([`ViewCriterion::Learned`]
    /// with `learned`, see [`ViewCriterion::rank`]).
    pub fn detect_views_by(
        &mut self,
        image: &RgbImage,
        views: &[ViewSample],
        search: ViewSearch,
        criterion: ViewCriterion,
        learned: Option<&ViewScorer>,
    ) -> Result<ViewDetection, VisionError> {
        if views.is_empty() {
            return Err(VisionError::InvalidParameter("no views to search".into()));
        }
        let homs: Vec<Option<&Homography>> = views.iter().map(|v| Some(&v.homography)).collect();
        let (w, h) = self.input_size();
        let full = self.config.input_size;
        let ranked = match search {
            ViewSearch::Ranked { rank_input_size } if self.dynamic_size() && rank_input_size < w.min(h) => {
                if rank_input_size == 0 || !rank_input_size.is_multiple_of(32) {
                    return Err(VisionError::InvalidParameter(format!(
                        "rank input size {rank_input_size} is not a positive multiple of 32"
                    )));
                }
                Some(rank_input_size)
            }
            _ => None,
        };
        let (view_scores, persons_of_best, best) = match ranked {
            None => {
                let per_view = self.run_views(image, &homs, full)?;
                let scores = criterion.rank(&per_view, views, learned)?;
                let best = best_view(&scores);
                let persons = best.map(|i| per_view[i].clone()).unwrap_or_default();
                (scores, persons, best)
            }
            Some(size) => {
                let per_view = self.run_views_on(image, &homs, size, true)?;
                let scores = criterion.rank(&per_view, views, learned)?;
                // Nothing at the reduced size: look at the middle view at full size.
                let pick = best_view(&scores).unwrap_or(views.len() / 2);
                let full = self.run_views(image, &[homs[pick]], full)?.pop().unwrap_or_default();
                let best = if full.is_empty() { None } else { Some(pick) };
                (scores, full, best)
            }
        };
        let chosen = best.map(|i| ViewChoice {
            index: i,
            distance_m: views[i].distance_m,
            pitch_rad: views[i].pitch_rad,
            homography: views[i].homography,
            best_score: best_score(&persons_of_best),
        });
        Ok(ViewDetection { persons: if chosen.is_some() { persons_of_best } else { Vec::new() }, chosen, view_scores })
    }
}

impl PoseEstimator {
    /// The persons of every view at input size `size` (a multiple of 32 on a dynamic model; a
    /// fixed-size model takes its own), mapped back into the frame's pixels: what a view search
    /// ranks, for training and studying view criteria.
    pub fn detect_each_view(&mut self, image: &RgbImage, views: &[ViewSample], size: u32) -> Result<Vec<Vec<Person>>, VisionError> {
        if views.len() > omobot_core::MAX_VIEWS || size == 0 || !size.is_multiple_of(INPUT_STRIDE) {
            return Err(VisionError::InvalidParameter(format!(
                "{} views at input size {size}: at most {} views, the size a positive multiple of {INPUT_STRIDE}",
                views.len(),
                omobot_core::MAX_VIEWS
            )));
        }
        let homs: Vec<Option<&Homography>> = views.iter().map(|v| Some(&v.homography)).collect();
        self.run_views(image, &homs, size)
    }
}

/// Runs `model` on a batch, splitting it into single images when its batch is fixed at 1.
fn infer_on(model: &mut dyn PoseModel, batch: ArrayView4<'_, f32>) -> Result<Array3<f32>, VisionError> {
    let n = batch.shape()[0];
    match model.input_spec().batch {
        Some(b) if b != n => {
            if b != 1 {
                return Err(VisionError::UnsupportedModel(format!("model has a fixed batch of {b}")));
            }
            let parts = (0..n).map(|i| model.run(batch.slice(ndarray::s![i..i + 1, .., .., ..]))).collect::<Result<Vec<_>, _>>()?;
            let views: Vec<_> = parts.iter().map(|p| p.view()).collect();
            ndarray::concatenate(Axis(0), &views).map_err(VisionError::inference)
        }
        _ => model.run(batch),
    }
}

/// Maps a person from model-input pixels to source pixels: undo the letterbox (into the virtual
/// view's pixels when warped, clipped to that view), then apply H⁻¹; boxes become the axis-aligned
/// box of the four mapped corners.
fn to_source(p: &Person, geom: &LetterboxGeometry, view: Option<&Homography>) -> Person {
    // The virtual view has the source image's size, so that size clips both.
    let (vw, vh) = (geom.src_width as f32, geom.src_height as f32);
    let (w, h) = (vw, vh);
    let unbox = |x: f32, y: f32| {
        let (x, y) = geom.input_to_source(x, y);
        clip_point(x, y, vw, vh)
    };
    let inv = view.map(|hm| hm.inverse());
    let back = |(x, y): (f32, f32)| -> Option<(f32, f32)> {
        match &inv {
            None => Some((x, y)),
            Some(hi) => hi.apply(&Point2::new(f64::from(x), f64::from(y))).map(|q| (q.x as f32, q.y as f32)),
        }
    };
    let (x1, y1) = unbox(p.bbox.x1, p.bbox.y1);
    let (x2, y2) = unbox(p.bbox.x2, p.bbox.y2);
    let mapped: Option<Vec<(f32, f32)>> = BoxXyxy { x1, y1, x2, y2 }.corners().into_iter().map(back).collect();
    let bbox = match mapped.and_then(BoxXyxy::enclosing) {
        Some(b) => {
            let (bx1, by1) = clip_point(b.x1, b.y1, w, h);
            let (bx2, by2) = clip_point(b.x2, b.y2, w, h);
            BoxXyxy { x1: bx1, y1: by1, x2: bx2, y2: by2 }
        }
        None => BoxXyxy::default(),
    };
    let mut keypoints = [Keypoint::default(); omobot_core::NUM_KEYPOINTS];
    for (out, kp) in keypoints.iter_mut().zip(&p.keypoints) {
        if let Some((x, y)) = back(unbox(kp.x, kp.y)) {
            let (x, y) = clip_point(x, y, w, h);
            *out = Keypoint { x, y, score: kp.score };
        }
    }
    Person { bbox, score: p.score, keypoints }
}
