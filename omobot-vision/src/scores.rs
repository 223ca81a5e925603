//! The one best-score helper (the highest person score of a detection list) and the criteria by
//! which the view search ranks views.

use omobot_core::{Person, ViewSample};
use serde::{Deserialize, Serialize};

use crate::error::VisionError;
use crate::view_scorer::{ViewScorer, best_person, view_agreement};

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
    /// The learned view scorer ([`ViewScorer::default_scorer`]): the probability, from the view's
    /// scores, agreement and geometry, that the verdict in that view is right.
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
    /// found in `views[i]`, in the frame's pixels. Fails only when the learned scorer cannot be
    /// loaded.
    pub fn rank(self, per_view: &[Vec<Person>], views: &[ViewSample]) -> Result<Vec<f32>, VisionError> {
        Ok(match self {
            Self::BestScore | Self::Keypoints => per_view.iter().map(|p| self.score(p)).collect(),
            Self::Agreement => {
                per_view.iter().zip(view_agreement(per_view)).map(|(p, agree)| best_score(p) * agree.unwrap_or(0.0)).collect()
            }
            Self::Learned => ViewScorer::default_scorer()?.rank(per_view, views),
        })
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
