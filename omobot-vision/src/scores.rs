//! The one best-score helper (the highest person score of a detection list) and the criteria by
//! which the view search ranks views.

use omobot_core::{Person, ViewSample};
use serde::{Deserialize, Serialize};

use crate::error::VisionError;
use crate::view_scorer::{
    FEATURE_AGREEMENT, FEATURE_BEST_SCORE, FEATURE_KEYPOINT_MEAN, VIEW_FEATURE_COUNT, ViewScorer, best_person, view_agreement,
};

/// The highest detection score among `persons` (0 without persons).
///
/// ```
/// use omobot_core::{BoxXyxy, Keypoint, Person};
/// let p = |score| Person { bbox: BoxXyxy::default(), score, keypoints: [Keypoint::default(); 17] };
/// assert_eq!(omobot_vision::best_score(&[p(0.3), p(0.8)]), 0.8);
/// assert_eq!(omobot_vision::best_score(&[]), 0.0);
/// ```
pub fn best_score(persons: &[Person]) -> f32 {
    persons.iter().map(|p| p.score).fold(0.0, f32::max)
}

/// The view a search keeps: the first with the highest rank value, `None` when no view has a
/// rank above 0 (no person in any view).
///
/// ```
/// assert_eq!(omobot_vision::best_view(&[0.2, 0.7, 0.7, 0.1]), Some(1));
/// assert_eq!(omobot_vision::best_view(&[0.0, 0.0]), None);
/// ```
pub fn best_view(ranks: &[f32]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, &r) in ranks.iter().enumerate() {
        if r > 0.0 && best.is_none_or(|b| r > ranks[b]) {
            best = Some(i);
        }
    }
    best
}

/// How the human-view search ranks its views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum ViewCriterion {
    /// The paper's: the highest person score of the view.
    #[default]
    BestScore,
    /// The best person's score times its mean keypoint confidence: prefers the view in which the
    /// pose, not only the box, is clear.
    Keypoints,
    /// The best person's score times how well its pose agrees with the other views' best persons
    /// (mean keypoint similarity in the frame's pixels): prefers the view the others confirm.
    Agreement,
    /// The learned view scorer (a [`ViewScorer`] the search is given, by default
    /// [`ViewScorer::load_default`]'s): the probability, from the view's scores, agreement and
    /// geometry, that the verdict in that view is right.
    Learned,
}

impl ViewCriterion {
    /// The rank value of one view's persons for the criteria that read one view alone (best score,
    /// keypoints); 0 without persons. [`ViewCriterion::rank`] ranks all views for every criterion.
    ///
    /// ```
    /// use omobot_core::{BoxXyxy, Keypoint, Person};
    /// use omobot_vision::ViewCriterion;
    /// let p = |score, kp| Person { bbox: BoxXyxy::default(), score, keypoints: [Keypoint { x: 0.0, y: 0.0, score: kp }; 17] };
    /// let (sharp, blurred) = ([p(0.7, 0.9)], [p(0.8, 0.4)]);
    /// assert!(ViewCriterion::BestScore.score(&blurred) > ViewCriterion::BestScore.score(&sharp));
    /// assert!(ViewCriterion::Keypoints.score(&sharp) > ViewCriterion::Keypoints.score(&blurred));
    /// ```
    pub fn score(self, persons: &[Person]) -> f32 {
        match self {
            Self::BestScore | Self::Agreement | Self::Learned => best_score(persons),
            Self::Keypoints => best_person(persons)
                .map(|p| p.score * p.keypoints.iter().map(|k| k.score).sum::<f32>() / p.keypoints.len() as f32)
                .filter(|v| v.is_finite())
                .unwrap_or(0.0),
        }
    }

    /// Every view's rank value (0 for a view without persons); `per_view[i]` are the persons
    /// found in `views[i]`, in the frame's pixels; [`ViewCriterion::Learned`] ranks with
    /// `learned`. Fails only for the learned criterion without a scorer.
    pub fn rank(self, per_view: &[Vec<Person>], views: &[ViewSample], learned: Option<&ViewScorer>) -> Result<Vec<f32>, VisionError> {
        Ok(match self {
            Self::BestScore | Self::Keypoints => per_view.iter().map(|p| self.score(p)).collect(),
            // Only the score and the agreement count here: not every view feature (this runs on
            // every search), the same values as `rank_features` takes from them.
            Self::Agreement => {
                let finite = |v: f32| if v.is_finite() { v } else { 0.0 };
                per_view
                    .iter()
                    .zip(view_agreement(per_view))
                    .map(|(persons, agree)| best_person(persons).map_or(0.0, |b| finite(b.score) * finite(agree.unwrap_or(0.0))))
                    .collect()
            }
            Self::Learned => match learned {
                Some(scorer) => scorer.rank(per_view, views),
                None => return Err(VisionError::InvalidParameter("the learned view criterion needs a view scorer".into())),
            },
        })
    }

    /// Every view's rank value from the views' [`crate::view_features`] (`None`: no person, rank 0);
    /// [`ViewCriterion::Learned`] reads them with `learned` (0 for every view without one).
    pub fn rank_features(self, features: &[Option<[f32; VIEW_FEATURE_COUNT]>], learned: Option<&ViewScorer>) -> Vec<f32> {
        if let (Self::Learned, Some(scorer)) = (self, learned) {
            return scorer.rank_features(features);
        }
        features
            .iter()
            .map(|f| match (self, f) {
                (_, None) | (Self::Learned, Some(_)) => 0.0,
                (Self::BestScore, Some(f)) => f[FEATURE_BEST_SCORE],
                (Self::Keypoints, Some(f)) => f[FEATURE_BEST_SCORE] * f[FEATURE_KEYPOINT_MEAN],
                (Self::Agreement, Some(f)) => f[FEATURE_BEST_SCORE] * f[FEATURE_AGREEMENT],
            })
            .collect()
    }

    /// Lower-case name, as in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::BestScore => "best-score",
            Self::Keypoints => "keypoints",
            Self::Agreement => "agreement",
            Self::Learned => "learned",
        }
    }
}
