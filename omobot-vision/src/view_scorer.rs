//! The learned view scorer: a logistic model that reads what the pose model found in one sampled
//! human view (how sure it is of the box and the keypoints, how well the view agrees with the
//! others, where the view sits in the sampled range) and gives the probability that the fall
//! verdict in that view is right. `omobot train-view-scorer` fits it on the training groups'
//! low-view copies; [`crate::ViewCriterion::Learned`] ranks views by it.

use std::path::Path;
use std::sync::Arc;

use omobot_core::{Person, ViewSample, read_bounded_text, write_whole};
use serde::{Deserialize, Serialize};

use crate::detector::person_in_view;
use crate::error::{Cause, VisionError};
use crate::locate::locate_view_scorer;
use crate::scores::best_score;

/// Format tag of a view-scorer file.
pub const VIEW_SCORER_FORMAT: &str = "omobot-view-scorer/1";

/// The features the scorer reads, in order.
pub const VIEW_FEATURES: [&str; VIEW_FEATURE_COUNT] = [
    "best_score",
    "best_keypoint_mean",
    "best_keypoints_sure",
    "second_score",
    "agreement",
    "score_below_best_view",
    "distance_in_range",
    "pitch_rad",
    "log_aspect_in_view",
];

/// Number of view features.
pub const VIEW_FEATURE_COUNT: usize = 9;

/// Index of the best person's score in [`VIEW_FEATURES`].
pub(crate) const FEATURE_BEST_SCORE: usize = 0;
/// Index of the best person's mean keypoint confidence in [`VIEW_FEATURES`].
pub(crate) const FEATURE_KEYPOINT_MEAN: usize = 1;
/// Index of the agreement with the other views in [`VIEW_FEATURES`].
pub(crate) const FEATURE_AGREEMENT: usize = 4;

/// Keypoints at least this sure count in the agreement and the "sure" share.
pub const SURE_KEYPOINT_SCORE: f32 = 0.5;

/// Largest view-scorer file read, bytes.
pub const MAX_VIEW_SCORER_BYTES: u64 = 1 << 20;

/// The scorer compiled into the library (`models/view-scorer.json`).
pub const EMBEDDED_VIEW_SCORER_JSON: &str = include_str!("../../models/view-scorer.json");

/// A logistic view scorer: P(verdict right) = σ(w · (f − mean) / std + bias).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewScorer {
    /// [`VIEW_SCORER_FORMAT`].
    pub format: String,
    /// The feature names, [`VIEW_FEATURES`].
    pub features: Vec<String>,
    /// Per-feature mean of the training features.
    pub feature_mean: Vec<f32>,
    /// Per-feature standard deviation of the training features.
    pub feature_std: Vec<f32>,
    /// One weight per standardised feature.
    pub weights: Vec<f32>,
    /// The bias.
    pub bias: f32,
    /// How it was made (data, split, metrics); not used for scoring.
    #[serde(default)]
    pub training: serde_json::Value,
}

impl ViewScorer {
    /// Parses and checks a scorer file's text.
    pub fn from_json(text: &str) -> Result<Self, VisionError> {
        let scorer: Self = serde_json::from_str(text).map_err(VisionError::ViewScorerJson)?;
        scorer.validate()?;
        Ok(scorer)
    }

    /// Reads a scorer file (a regular file of at most [`MAX_VIEW_SCORER_BYTES`]).
    pub fn load(path: &Path) -> Result<Self, VisionError> {
        let file_error = |source: Cause| VisionError::ViewScorerFile { path: path.to_path_buf(), source };
        let text = read_bounded_text(path, MAX_VIEW_SCORER_BYTES).map_err(|e| file_error(Arc::new(e)))?;
        Self::from_json(&text).map_err(|e| file_error(Arc::new(e)))
    }

    /// Writes the scorer file (pretty JSON, whole or not at all).
    pub fn save(&self, path: &Path) -> Result<(), VisionError> {
        let text = serde_json::to_string_pretty(self).map_err(VisionError::ViewScorerJson)? + "\n";
        write_whole(path, text.as_bytes()).map_err(|e| VisionError::ViewScorerFile { path: path.to_path_buf(), source: Arc::new(e) })
    }

    /// Reads the scorer now: the file `given` (which must exist), else `$OMOBOT_VIEW_SCORER`, else
    /// `view-scorer.json` in the [`crate::model_dirs`], else (nothing given and none found) the
    /// compiled-in copy, [`EMBEDDED_VIEW_SCORER_JSON`]. Whoever builds the search loads it once
    /// and keeps it.
    ///
    /// ```
    /// use omobot_vision::ViewScorer;
    /// assert!(ViewScorer::load_default(None).is_ok()); // a file in the checkout, or the compiled-in copy
    /// assert!(ViewScorer::load_default(Some(std::path::Path::new("/nonexistent/v.json"))).is_err());
    /// ```
    pub fn load_default(given: Option<&Path>) -> Result<Self, VisionError> {
        match locate_view_scorer(given) {
            Ok(path) => Self::load(&path),
            // No file on disk and none asked for by path: the compiled-in copy.
            Err(VisionError::ModelNotFound { .. }) if given.is_none() => Self::from_json(EMBEDDED_VIEW_SCORER_JSON),
            Err(e) => Err(e),
        }
    }

    fn validate(&self) -> Result<(), VisionError> {
        if self.format != VIEW_SCORER_FORMAT {
            return Err(VisionError::InvalidViewScorer(format!("format `{}`, expected `{VIEW_SCORER_FORMAT}`", self.format)));
        }
        if self.features != VIEW_FEATURES {
            return Err(VisionError::InvalidViewScorer(format!("features {:?}, expected {VIEW_FEATURES:?}", self.features)));
        }
        let n = VIEW_FEATURE_COUNT;
        if self.feature_mean.len() != n || self.feature_std.len() != n || self.weights.len() != n {
            return Err(VisionError::InvalidViewScorer(format!("mean, std and weights must each have {n} values")));
        }
        let finite = self.feature_mean.iter().chain(&self.weights).chain(std::iter::once(&self.bias)).all(|v| v.is_finite());
        if !finite || self.feature_std.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(VisionError::InvalidViewScorer("non-finite values or a standard deviation ≤ 0".into()));
        }
        Ok(())
    }

    /// The probability that the verdict in a view with these features is right.
    pub fn probability(&self, features: &[f32; VIEW_FEATURE_COUNT]) -> f32 {
        let z: f32 = features
            .iter()
            .zip(&self.feature_mean)
            .zip(&self.feature_std)
            .zip(&self.weights)
            .map(|(((f, m), s), w)| w * (f - m) / s)
            .sum::<f32>()
            + self.bias;
        let p = 1.0 / (1.0 + (-z).exp());
        if p.is_finite() { p } else { 0.0 }
    }

    /// Every view's rank value: its probability, 0 for a view without persons.
    pub fn rank(&self, per_view: &[Vec<Person>], views: &[ViewSample]) -> Vec<f32> {
        self.rank_features(&view_features(per_view, views))
    }

    /// [`ViewScorer::rank`] from the views' [`view_features`] (`None`: no person, rank 0).
    pub fn rank_features(&self, features: &[Option<[f32; VIEW_FEATURE_COUNT]>]) -> Vec<f32> {
        features.iter().map(|f| f.as_ref().map_or(0.0, |f| self.probability(f))).collect()
    }
}

/// The highest-scored person of a list.
pub(crate) fn best_person(persons: &[Person]) -> Option<&Person> {
    persons.iter().max_by(|a, b| a.score.total_cmp(&b.score))
}

/// Mean pose similarity of each view's best person with the other views' best persons (in the
/// frame's pixels, where every view's persons are mapped back); 1 when no other view has a person,
/// `None` for a view without persons.
pub fn view_agreement(per_view: &[Vec<Person>]) -> Vec<Option<f32>> {
    let bests: Vec<Option<&Person>> = per_view.iter().map(|p| best_person(p)).collect();
    bests
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let b = (*b)?;
            let others: Vec<f64> = bests
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .filter_map(|(_, o)| o.map(|o| b.pose_similarity(o, SURE_KEYPOINT_SCORE)))
                .collect();
            Some(if others.is_empty() { 1.0 } else { (others.iter().sum::<f64>() / others.len() as f64) as f32 })
        })
        .collect()
}

/// The [`VIEW_FEATURES`] of every view (`None` for a view without persons). `per_view[i]` are the
/// persons found in `views[i]`, in the frame's pixels.
pub fn view_features(per_view: &[Vec<Person>], views: &[ViewSample]) -> Vec<Option<[f32; VIEW_FEATURE_COUNT]>> {
    let agreement = view_agreement(per_view);
    let top = per_view.iter().map(|p| best_score(p)).fold(0.0, f32::max);
    let (near, far) = views.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v.distance_m), hi.max(v.distance_m)));
    per_view
        .iter()
        .zip(views)
        .zip(&agreement)
        .map(|((persons, view), agree)| {
            let best = best_person(persons)?;
            let kp = &best.keypoints;
            let kp_mean = kp.iter().map(|k| k.score).sum::<f32>() / kp.len() as f32;
            let sure = kp.iter().filter(|k| k.score >= SURE_KEYPOINT_SCORE).count() as f32 / kp.len() as f32;
            let second = persons.iter().map(|p| p.score).filter(|s| *s < best.score).fold(0.0, f32::max);
            let in_range = if far > near { ((view.distance_m - near) / (far - near)) as f32 } else { 0.5 };
            let seen = person_in_view(best, &view.homography).bbox;
            let aspect = (seen.width().max(1.0) / seen.height().max(1.0)).ln();
            let f = [best.score, kp_mean, sure, second, agree.unwrap_or(0.0), best.score - top, in_range, view.pitch_rad as f32, aspect];
            Some(f.map(|v| if v.is_finite() { v } else { 0.0 }))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use omobot_core::{BoxXyxy, Homography, Keypoint};

    fn person(score: f32, dx: f32) -> Person {
        Person {
            bbox: BoxXyxy { x1: dx, y1: 0.0, x2: 40.0 + dx, y2: 100.0 },
            score,
            keypoints: std::array::from_fn(|i| Keypoint { x: 20.0 + dx, y: 5.0 * i as f32, score: 0.9 }),
        }
    }

    fn view(distance_m: f64) -> ViewSample {
        ViewSample { distance_m, pitch_rad: 0.2, homography: Homography::identity() }
    }

    #[test]
    fn the_embedded_scorer_reads_and_ranks_only_views_with_persons() {
        let scorer = ViewScorer::from_json(EMBEDDED_VIEW_SCORER_JSON).unwrap();
        let ranks = scorer.rank(&[vec![person(0.8, 0.0)], vec![]], &[view(1.0), view(2.0)]);
        assert!(ranks[0] > 0.0 && ranks[0] < 1.0, "{ranks:?}");
        assert_eq!(ranks[1], 0.0);
    }

    #[test]
    fn the_view_that_disagrees_with_the_others_agrees_least() {
        let per_view = vec![vec![person(0.8, 0.0)], vec![person(0.7, 1.0)], vec![person(0.9, 30.0)], vec![]];
        let a = view_agreement(&per_view);
        assert!(a[0].unwrap() > a[2].unwrap() && a[1].unwrap() > a[2].unwrap(), "{a:?}");
        assert_eq!(a[3], None);
        assert_eq!(view_agreement(&[vec![person(0.5, 0.0)]]), vec![Some(1.0)]);
    }

    #[test]
    fn features_are_finite_and_in_the_documented_order() {
        let f = view_features(&[vec![person(0.8, 0.0), person(0.3, 50.0)], vec![person(0.6, 0.0)]], &[view(1.0), view(3.0)]);
        let f0 = f[0].unwrap();
        assert_eq!((f0[0], f0[3], f0[5], f0[6]), (0.8, 0.3, 0.0, 0.0));
        let f1 = f[1].unwrap();
        assert!((f1[5] + 0.2).abs() < 1e-6 && f1[6] == 1.0, "{f1:?}");
        assert!(f.iter().flatten().all(|v| v.iter().all(|x| x.is_finite())));
    }

    #[test]
    fn a_scorer_file_asked_for_is_read_and_a_missing_one_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v.json");
        let mut s = ViewScorer::from_json(EMBEDDED_VIEW_SCORER_JSON).unwrap();
        s.bias = -3.5;
        s.save(&path).unwrap();
        assert_eq!(ViewScorer::load_default(Some(&path)).unwrap(), s);
        let missing = ViewScorer::load_default(Some(&dir.path().join("none.json"))).unwrap_err();
        assert!(matches!(missing, VisionError::ModelNotFound { .. }), "no fallback to the compiled-in copy: {missing}");
    }

    #[test]
    fn files_of_another_shape_are_refused() {
        let mut s = ViewScorer::from_json(EMBEDDED_VIEW_SCORER_JSON).unwrap();
        s.weights.pop();
        let text = serde_json::to_string(&s).unwrap();
        assert!(ViewScorer::from_json(&text).unwrap_err().to_string().contains("9 values"));
        assert!(ViewScorer::from_json("{}").is_err());
    }
}
