//! Studying and learning the view criterion: every sampled human view of every image is run (at
//! the ranking size for the features, at full size for the verdict), each view's verdict is
//! compared with the truth, and each criterion is scored by how often the view it picks gives the
//! right verdict. The learned scorer ([`ViewScorer`]) is a logistic regression fitted to "this
//! view's verdict is right" on the training groups and selected on the validation groups.

use std::path::Path;

use omobot_vision::{
    FallClassifier, FallDetector, VIEW_FEATURE_COUNT, VIEW_FEATURES, VIEW_SCORER_FORMAT, Verdict, ViewCriterion, ViewScorer, VisionError,
    best_view, load_rgb, person_in_view, view_features,
};
use serde::Serialize;

use crate::dataset::Sample;
use crate::parallel::{ParallelError, parallel_map};
use crate::poses::{PoseRunSpec, worker_detector};
use crate::progress::Progress;
use crate::standardise::Standardiser;

/// The criteria compared in a view-choice study.
pub const STUDIED_CRITERIA: [ViewCriterion; 4] =
    [ViewCriterion::BestScore, ViewCriterion::Keypoints, ViewCriterion::Agreement, ViewCriterion::Learned];

/// Every view of one image: its features (at the ranking size) and whether its verdict (at full
/// size) is right.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImageViews {
    /// The image's name in its dataset.
    pub image: String,
    /// Truth: a fallen person is in the image.
    pub fallen: bool,
    /// Per view: the features, `None` when the view had no person at the ranking size.
    pub features: Vec<Option<[f32; VIEW_FEATURE_COUNT]>>,
    /// Per view: the full-size verdict is right (no person judged counts as "not fallen").
    pub right: Vec<bool>,
}

/// Runs every view of every sample: `spec`'s policy must be the human view (its views, plane
/// range and aim heights are the ones searched), `rank_size` the ranking input size, `classifier`
/// the classifier whose verdicts are judged. A failing image gives its error in its slot.
pub fn study_views(
    spec: &PoseRunSpec,
    rank_size: u32,
    classifier: &(dyn FallClassifier + Send + Sync),
    samples: &[&Sample],
    workers: usize,
    progress: &dyn Progress,
) -> Result<Vec<Result<ImageViews, VisionError>>, ParallelError<VisionError>> {
    parallel_map(samples.len(), workers, progress, || worker_detector(spec), |det, i| image_views(det, rank_size, classifier, samples[i]))
}

fn image_views(
    detector: &mut FallDetector,
    rank_size: u32,
    classifier: &(dyn FallClassifier + Send + Sync),
    sample: &Sample,
) -> Result<ImageViews, VisionError> {
    let image = load_rgb(&sample.path)?;
    let (width_px, height_px) = image.dimensions();
    let views = detector.views_for(&image, None)?;
    if views.is_empty() {
        return Err(VisionError::InvalidParameter("the view study needs the human view policy".into()));
    }
    let full_size = detector.estimator_mut().config().input_size;
    let at_rank = detector.estimator_mut().detect_each_view(&image, &views, rank_size)?;
    let at_full = detector.estimator_mut().detect_each_view(&image, &views, full_size)?;
    let features = view_features(&at_rank, &views);
    let right = at_full
        .iter()
        .zip(&views)
        .map(|(persons, view)| {
            let fallen = persons.iter().any(|p| {
                // Judged as the detector judges: in the view's pixels, stricter with a person cut by the frame.
                let seen = person_in_view(p, &view.homography);
                let cut = p.is_cut_by_frame(width_px, height_px) || seen.is_cut_by_frame(width_px, height_px);
                classifier.classify_framed(&seen, cut) == Verdict::Fallen
            });
            fallen == sample.fallen
        })
        .collect();
    Ok(ImageViews { image: sample.name.clone(), fallen: sample.fallen, features, right })
}

/// How often each criterion's chosen view gives the right verdict, over images with a person in
/// some view.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChoiceAccuracy {
    /// The criterion's name.
    pub criterion: String,
    /// Images whose chosen view's verdict is right.
    pub right: usize,
    /// Images with a person in some view.
    pub images: usize,
}

impl ChoiceAccuracy {
    /// `right / images` (0 without images).
    pub fn accuracy(&self) -> f64 {
        if self.images == 0 { 0.0 } else { self.right as f64 / self.images as f64 }
    }
}

/// The choice accuracy of the three fixed criteria and of `scorer`, plus the oracle (some view is
/// right) and a majority vote of the views for scale.
pub fn choice_accuracy(images: &[ImageViews], scorer: &ViewScorer) -> Vec<ChoiceAccuracy> {
    let mut out: Vec<ChoiceAccuracy> = STUDIED_CRITERIA
        .iter()
        .map(|c| ChoiceAccuracy { criterion: c.name().into(), right: 0, images: 0 })
        .chain(["oracle (some view right)", "majority of views"].map(|n| ChoiceAccuracy { criterion: n.into(), right: 0, images: 0 }))
        .collect();
    for im in images {
        if im.features.iter().all(Option::is_none) {
            continue;
        }
        let picks = STUDIED_CRITERIA.map(|c| best_view(&c.rank_features(&im.features, Some(scorer))));
        for (slot, pick) in out.iter_mut().zip(picks) {
            slot.images += 1;
            slot.right += usize::from(pick.is_some_and(|i| im.right[i]));
        }
        let seen: Vec<bool> = im.features.iter().zip(&im.right).filter(|(f, _)| f.is_some()).map(|(_, r)| *r).collect();
        out[4].images += 1;
        out[4].right += usize::from(seen.iter().any(|r| *r));
        out[5].images += 1;
        out[5].right += usize::from(2 * seen.iter().filter(|r| **r).count() > seen.len());
    }
    out
}

/// Settings of the logistic fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScorerFit {
    /// L2 penalty on the weights.
    pub l2: f32,
    /// Gradient steps (full batch).
    pub steps: usize,
    /// Step size.
    pub learning_rate: f32,
}

impl Default for ScorerFit {
    fn default() -> Self {
        Self { l2: 1e-2, steps: 3000, learning_rate: 0.2 }
    }
}

/// Fits the logistic scorer on every view with a person of `train` (target: the view's verdict
/// is right), features standardised ([`Standardiser::fit_f32`]); `training` is stored in the file as
/// its record.
pub fn fit_view_scorer(train: &[ImageViews], fit: &ScorerFit, training: serde_json::Value) -> Option<ViewScorer> {
    let rows: Vec<(&[f32; VIEW_FEATURE_COUNT], f32)> = train
        .iter()
        .flat_map(|im| im.features.iter().zip(&im.right).filter_map(|(f, r)| f.as_ref().map(|f| (f, if *r { 1.0 } else { 0.0 }))))
        .collect();
    let standardiser = Standardiser::fit_f32(rows.iter().map(|(f, _)| f.as_slice()), VIEW_FEATURE_COUNT)?;
    let n = rows.len() as f32;
    let x: Vec<[f32; VIEW_FEATURE_COUNT]> = rows.iter().map(|(f, _)| std::array::from_fn(|k| standardiser.value(k, f[k]))).collect();
    let (mut w, mut b) = ([0.0f32; VIEW_FEATURE_COUNT], 0.0f32);
    for _ in 0..fit.steps {
        let (mut gw, mut gb) = ([0.0f32; VIEW_FEATURE_COUNT], 0.0f32);
        for (xi, (_, y)) in x.iter().zip(&rows) {
            let z: f32 = xi.iter().zip(&w).map(|(a, c)| a * c).sum::<f32>() + b;
            let err = 1.0 / (1.0 + (-z).exp()) - y;
            for (g, a) in gw.iter_mut().zip(xi) {
                *g += err * a / n;
            }
            gb += err / n;
        }
        for (wk, g) in w.iter_mut().zip(&gw) {
            *wk -= fit.learning_rate * (g + fit.l2 * *wk);
        }
        b -= fit.learning_rate * gb;
    }
    let scorer = ViewScorer {
        format: VIEW_SCORER_FORMAT.into(),
        features: VIEW_FEATURES.iter().map(|s| (*s).to_string()).collect(),
        feature_mean: standardiser.mean().to_vec(),
        feature_std: standardiser.std().to_vec(),
        weights: w.to_vec(),
        bias: b,
        training,
    };
    scorer.weights.iter().chain(std::iter::once(&scorer.bias)).all(|v| v.is_finite()).then_some(scorer)
}

/// Writes a study's per-image views as JSON lines (for plots and probes).
pub fn write_study(path: &Path, images: &[ImageViews]) -> std::io::Result<()> {
    let mut text = String::new();
    for im in images {
        text.push_str(&serde_json::to_string(im).map_err(std::io::Error::other)?);
        text.push('\n');
    }
    omobot_core::write_whole(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn views(rows: &[(f32, bool)]) -> ImageViews {
        ImageViews {
            image: "a.jpg".into(),
            fallen: true,
            features: rows.iter().map(|(s, _)| Some(std::array::from_fn(|k| if k == 0 { *s } else { 0.1 }))).collect(),
            right: rows.iter().map(|(_, r)| *r).collect(),
        }
    }

    #[test]
    fn the_fit_learns_which_feature_marks_a_right_view() {
        // Views scored high are right, views scored low are wrong: the weight on the score is positive.
        let data: Vec<ImageViews> = (0..20).map(|i| views(&[(0.9 - 0.01 * i as f32, true), (0.2 + 0.01 * i as f32, false)])).collect();
        let s = fit_view_scorer(&data, &ScorerFit::default(), serde_json::Value::Null).unwrap();
        assert!(s.weights[0] > 0.5, "{:?}", s.weights);
        let acc = choice_accuracy(&data, &s);
        assert_eq!((acc[3].right, acc[3].images), (20, 20));
        assert_eq!(acc[4].right, 20, "the oracle");
        assert_eq!(acc[5].right, 0, "one right of two is no majority");
    }

    #[test]
    fn images_without_a_person_in_any_view_are_not_counted() {
        let mut im = views(&[(0.5, true)]);
        im.features = vec![None];
        let s = fit_view_scorer(&[views(&[(0.5, true), (0.4, false)])], &ScorerFit::default(), serde_json::Value::Null).unwrap();
        assert!(choice_accuracy(&[im], &s).iter().all(|a| a.images == 0));
        assert!(fit_view_scorer(&[], &ScorerFit::default(), serde_json::Value::Null).is_none());
    }
}
