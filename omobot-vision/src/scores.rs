//! The one best-score helper: the highest person score of a detection list.

use omobot_core::Person;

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
