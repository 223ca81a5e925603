//! Why a fall image was missed: for every variant, each fall image it called "not fall" gets one
//! reason, so a report says whether the pose model or the classifier is to blame.
//!
//! The reasons, checked in this order:
//! 1. [`MissReason::NoPerson`]: the pose model found nobody.
//! 2. [`MissReason::FallenPersonNotDetected`]: the image has labelled boxes, and no detection
//!    matches any of its fall boxes (IoU ≥ [`MISS_MATCH_IOU`]): the fallen person was not found,
//!    although someone else may have been.
//! 3. [`MissReason::BelowScore`]: persons were found but none was confident enough to be judged.
//! 4. [`MissReason::JudgedUpright`]: a person was judged, and judged not fallen.

use omobot_core::Person;
use omobot_vision::{FallClassifier, Verdict};
use serde::{Deserialize, Serialize};

use crate::dataset::{ClassMap, Sample};
use crate::matching::match_persons_to_boxes;

/// The IoU at which a detection counts as the labelled fallen person.
pub const MISS_MATCH_IOU: f32 = 0.5;

/// Why one fall image was called "not fall".
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissReason {
    /// No person was detected.
    NoPerson,
    /// No detection matches a labelled fall box.
    FallenPersonNotDetected,
    /// Persons were detected, none with a score high enough to judge.
    BelowScore,
    /// A person was judged, and judged not fallen.
    JudgedUpright,
}

impl MissReason {
    /// Every reason, in report order.
    pub const ALL: [Self; 4] = [Self::NoPerson, Self::FallenPersonNotDetected, Self::BelowScore, Self::JudgedUpright];

    /// The reason in words.
    pub fn describe(self) -> &'static str {
        match self {
            Self::NoPerson => "no person found",
            Self::FallenPersonNotDetected => "fallen person not detected",
            Self::BelowScore => "person found below the score",
            Self::JudgedUpright => "judged upright",
        }
    }
}

/// One missed fall image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Miss {
    /// Image name.
    pub image: String,
    /// Why it was missed.
    pub reason: MissReason,
    /// Persons detected.
    pub persons: usize,
    /// Best person score (0 without persons).
    pub best_score: f32,
}

/// The misses of one variant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VariantMisses {
    /// `model / pov / classifier`.
    pub variant: String,
    /// Each missed fall image, in the selection's order.
    pub misses: Vec<Miss>,
}

impl VariantMisses {
    /// How many misses have `reason`.
    pub fn count(&self, reason: MissReason) -> usize {
        self.misses.iter().filter(|m| m.reason == reason).count()
    }
}

/// The reason a fall image was missed (call it only for fall images judged "not fall").
///
/// ```
/// use omobot_eval::{ClassMap, MissReason, Sample, miss_reason};
/// use omobot_vision::FallRules;
/// let sample = Sample { path: "a.jpg".into(), name: "a.jpg".into(), fallen: true, group: None, boxes: None };
/// let classes = ClassMap { names: vec![], fall_classes: vec![0] };
/// assert_eq!(miss_reason(&sample, 640, 480, &[], &classes, &FallRules::default()), MissReason::NoPerson);
/// ```
pub fn miss_reason(
    sample: &Sample,
    width: u32,
    height: u32,
    persons: &[Person],
    classes: &ClassMap,
    classifier: &dyn FallClassifier,
) -> MissReason {
    if persons.is_empty() {
        return MissReason::NoPerson;
    }
    if let Some(boxes) = sample.boxes.as_deref() {
        let fall_boxes: Vec<_> = boxes.iter().filter(|b| classes.is_fall(b.class_id)).map(|b| b.to_pixels(width, height)).collect();
        if !fall_boxes.is_empty() && match_persons_to_boxes(persons, &fall_boxes, MISS_MATCH_IOU).is_empty() {
            return MissReason::FallenPersonNotDetected;
        }
    }
    if persons.iter().all(|p| classifier.classify_framed(p, p.is_cut_by_frame(width, height)) == Verdict::NotJudged) {
        MissReason::BelowScore
    } else {
        MissReason::JudgedUpright
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::LabelledBox;
    use omobot_core::{BoxXyxy, Keypoint};
    use omobot_vision::FallRules;

    fn person(x1: f32, score: f32) -> Person {
        Person { bbox: BoxXyxy { x1, y1: 0.0, x2: x1 + 50.0, y2: 100.0 }, score, keypoints: [Keypoint::default(); 17] }
    }

    #[test]
    fn each_reason_is_found() {
        let classes = ClassMap { names: vec![], fall_classes: vec![1] };
        // A fall box over x 0..50 of a 100×100 image (and a standing box elsewhere).
        let boxes = vec![
            LabelledBox { class_id: 1, cx: 0.25, cy: 0.5, w: 0.5, h: 1.0 },
            LabelledBox { class_id: 0, cx: 0.75, cy: 0.5, w: 0.5, h: 1.0 },
        ];
        let sample = Sample { path: "a".into(), name: "a".into(), fallen: true, group: None, boxes: Some(boxes) };
        let rules = FallRules::default();
        let reason = |persons: &[Person]| miss_reason(&sample, 100, 100, persons, &classes, &rules);
        assert_eq!(reason(&[]), MissReason::NoPerson);
        assert_eq!(reason(&[person(50.0, 0.9)]), MissReason::FallenPersonNotDetected);
        assert_eq!(reason(&[person(0.0, 0.3)]), MissReason::BelowScore);
        assert_eq!(reason(&[person(0.0, 0.9)]), MissReason::JudgedUpright);
        // Without boxes the detection cannot be checked against the fallen person.
        let bare = Sample { boxes: None, ..sample.clone() };
        assert_eq!(miss_reason(&bare, 100, 100, &[person(50.0, 0.9)], &classes, &rules), MissReason::JudgedUpright);
    }
}
