//! The Omobot paper's keypoint fall rules.
//!
//! For one side of the body (left or right shoulder, hip and ankle; image y grows downwards),
//! with l = ‖shoulder − hip‖:
//!
//! F_side = (y_sh > y_foot − l) ∧ (y_hip > y_foot − l/2) ∧ (y_sh > y_hip − l/2)
//!
//! and a person is fallen when F_left ∨ F_right ∨ (box height < box width). Standing, the shoulder
//! is about 3·l above the ankle, so the first term fails; lying, shoulders, hips and ankles are at
//! about the same height and every term holds.
//!
//! Differences from the robot's published `fallDetector.py`, on purpose: l is computed per side
//! (the script reuses the left side's l for the right side), and keypoints are checked for
//! confidence (the script uses them whatever their score).
//!
//! # Low-score keypoints
//! A side is judged only when its shoulder, hip and ankle all have a score ≥
//! `keypoint_score_threshold` (default 0.5); otherwise that side is [`SideCheck::Unknown`] and
//! does not vote. With both sides unknown the box-aspect test alone decides. Persons whose
//! detection score is below `verdict_score_threshold` (default 0.5, as the robot's script's
//! `conf > 0.50`) are reported but get [`Verdict::NotJudged`].

use omobot_core::{Keypoint, KeypointIndex, Person};
use serde::{Deserialize, Serialize};

/// The outcome for one person.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The person is judged to have fallen.
    Fallen,
    /// The person is judged not fallen (standing, walking, sitting…).
    NotFallen,
    /// The detection is too uncertain to judge.
    NotJudged,
}

impl Verdict {
    /// `Some(true)` for fallen, `Some(false)` for not fallen, `None` when not judged.
    pub fn fallen(self) -> Option<bool> {
        match self {
            Self::Fallen => Some(true),
            Self::NotFallen => Some(false),
            Self::NotJudged => None,
        }
    }
}

/// Anything that decides fall / not fall for a detected person.
pub trait FallClassifier {
    /// The verdict for one person, taken as wholly in the frame.
    fn classify(&self, person: &Person) -> Verdict;

    /// The verdict for one person whom the frame's edge may cut ([`Person::is_cut_by_frame`]):
    /// a classifier may be stricter with cut persons, who show only part of the body (the
    /// learned classifier asks them a higher detection score, [`crate::FallMlp::cut_verdict_score_threshold`]).
    /// By default the same as [`FallClassifier::classify`].
    fn classify_framed(&self, person: &Person, cut_by_frame: bool) -> Verdict {
        let _ = cut_by_frame;
        self.classify(person)
    }
}

/// The result of one side's rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SideCheck {
    /// All three conditions hold.
    Fallen,
    /// At least one condition fails.
    Upright,
    /// A needed keypoint's score is below the threshold.
    Unknown,
}

/// The verdict with the evidence behind it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FallDecision {
    /// The verdict.
    pub verdict: Verdict,
    /// Left side's rule.
    pub left: SideCheck,
    /// Right side's rule.
    pub right: SideCheck,
    /// Box height < box width.
    pub wider_than_tall: bool,
}

/// The paper's rule classifier with its thresholds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FallRules {
    /// Minimum keypoint score for a keypoint to be used.
    pub keypoint_score_threshold: f32,
    /// Minimum person score for a verdict.
    pub verdict_score_threshold: f32,
}

impl Default for FallRules {
    fn default() -> Self {
        Self { keypoint_score_threshold: 0.5, verdict_score_threshold: 0.5 }
    }
}

impl FallRules {
    fn side(&self, sh: Keypoint, hip: Keypoint, foot: Keypoint) -> SideCheck {
        let t = self.keypoint_score_threshold;
        if !(sh.score >= t && hip.score >= t && foot.score >= t) {
            return SideCheck::Unknown;
        }
        let l = ((sh.x - hip.x).powi(2) + (sh.y - hip.y).powi(2)).sqrt();
        let fallen = sh.y > foot.y - l && hip.y > foot.y - l / 2.0 && sh.y > hip.y - l / 2.0;
        if fallen { SideCheck::Fallen } else { SideCheck::Upright }
    }

    /// The verdict and its evidence.
    ///
    /// ```
    /// use omobot_core::{BoxXyxy, Keypoint, Person};
    /// use omobot_vision::{FallRules, Verdict};
    /// let mut kp = [Keypoint { x: 0.0, y: 0.0, score: 0.0 }; 17];
    /// // Lying along x: shoulders, hips and ankles at the same height.
    /// for (i, x) in [(5, 10.0), (6, 10.0), (11, 60.0), (12, 60.0), (15, 140.0), (16, 140.0)] {
    ///     kp[i] = Keypoint { x, y: 200.0, score: 0.9 };
    /// }
    /// let p = Person { bbox: BoxXyxy { x1: 0.0, y1: 150.0, x2: 150.0, y2: 230.0 }, score: 0.9, keypoints: kp };
    /// assert_eq!(FallRules::default().decide(&p).verdict, Verdict::Fallen);
    /// ```
    pub fn decide(&self, person: &Person) -> FallDecision {
        use KeypointIndex::*;
        let left = self.side(person.keypoint(LeftShoulder), person.keypoint(LeftHip), person.keypoint(LeftAnkle));
        let right = self.side(person.keypoint(RightShoulder), person.keypoint(RightHip), person.keypoint(RightAnkle));
        let wider_than_tall = person.bbox.height() < person.bbox.width();
        let verdict = if person.score.is_nan() || person.score < self.verdict_score_threshold {
            Verdict::NotJudged
        } else if left == SideCheck::Fallen || right == SideCheck::Fallen || wider_than_tall {
            Verdict::Fallen
        } else {
            Verdict::NotFallen
        };
        FallDecision { verdict, left, right, wider_than_tall }
    }
}

impl FallClassifier for FallRules {
    fn classify(&self, person: &Person) -> Verdict {
        self.decide(person).verdict
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use omobot_core::BoxXyxy;

    /// Builds a person from (shoulder, hip, ankle) y values for both sides and a box.
    fn person(sh: (f32, f32), hip: (f32, f32), ankle: (f32, f32), bbox: (f32, f32), score: f32) -> Person {
        let mut kp = [Keypoint { x: 100.0, y: 100.0, score: 0.9 }; 17];
        kp[5] = Keypoint { x: sh.0, y: sh.1, score: 0.9 };
        kp[6] = Keypoint { x: sh.0 + 30.0, y: sh.1, score: 0.9 };
        kp[11] = Keypoint { x: hip.0, y: hip.1, score: 0.9 };
        kp[12] = Keypoint { x: hip.0 + 30.0, y: hip.1, score: 0.9 };
        kp[15] = Keypoint { x: ankle.0, y: ankle.1, score: 0.9 };
        kp[16] = Keypoint { x: ankle.0 + 30.0, y: ankle.1, score: 0.9 };
        Person { bbox: BoxXyxy { x1: 0.0, y1: 0.0, x2: bbox.0, y2: bbox.1 }, score, keypoints: kp }
    }

    #[test]
    fn standing_is_not_fallen() {
        let p = person((100.0, 100.0), (100.0, 200.0), (100.0, 400.0), (80.0, 420.0), 0.9);
        let d = FallRules::default().decide(&p);
        assert_eq!(d.verdict, Verdict::NotFallen);
        assert_eq!((d.left, d.right), (SideCheck::Upright, SideCheck::Upright));
    }

    #[test]
    fn lying_is_fallen() {
        let p = person((50.0, 300.0), (150.0, 305.0), (300.0, 310.0), (320.0, 90.0), 0.9);
        let d = FallRules::default().decide(&p);
        assert_eq!(d.verdict, Verdict::Fallen);
        assert_eq!(d.left, SideCheck::Fallen);
    }

    #[test]
    fn sitting_upright_is_not_fallen() {
        // Seated, seen from the side: hips lower than shoulders by l, knees forward, ankles l/2 below hips.
        let p = person((100.0, 100.0), (110.0, 200.0), (200.0, 260.0), (150.0, 200.0), 0.9);
        assert_eq!(FallRules::default().decide(&p).verdict, Verdict::NotFallen);
    }

    #[test]
    fn wide_box_alone_is_fallen() {
        let mut p = person((100.0, 100.0), (100.0, 200.0), (100.0, 400.0), (500.0, 420.0), 0.9);
        for kp in &mut p.keypoints {
            kp.score = 0.1;
        }
        let d = FallRules::default().decide(&p);
        assert_eq!(d.verdict, Verdict::Fallen);
        assert!(d.wider_than_tall);
        assert_eq!((d.left, d.right), (SideCheck::Unknown, SideCheck::Unknown));
    }

    #[test]
    fn missing_keypoints_do_not_vote() {
        // Lying keypoints but every ankle is invisible and the box is tall: no evidence of a fall.
        let mut p = person((50.0, 300.0), (150.0, 305.0), (300.0, 310.0), (100.0, 300.0), 0.9);
        p.keypoints[15].score = 0.2;
        p.keypoints[16].score = 0.2;
        let d = FallRules::default().decide(&p);
        assert_eq!((d.left, d.right), (SideCheck::Unknown, SideCheck::Unknown));
        assert_eq!(d.verdict, Verdict::NotFallen);
        // One side visible is enough.
        p.keypoints[16].score = 0.8;
        assert_eq!(FallRules::default().decide(&p).verdict, Verdict::Fallen);
    }

    #[test]
    fn low_score_person_is_not_judged() {
        let p = person((50.0, 300.0), (150.0, 305.0), (300.0, 310.0), (320.0, 90.0), 0.3);
        assert_eq!(FallRules::default().classify(&p), Verdict::NotJudged);
        let mut nan = p.clone();
        nan.score = f32::NAN;
        assert_eq!(FallRules::default().classify(&nan), Verdict::NotJudged);
    }
}
