//! Detected persons: boxes, COCO-17 keypoints and the skeleton used for drawing.

use serde::{Deserialize, Serialize};

/// Number of COCO keypoints.
pub const NUM_KEYPOINTS: usize = 17;

/// Keypoint names in COCO-17 order.
pub const COCO_KEYPOINT_NAMES: [&str; NUM_KEYPOINTS] = [
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
];

/// Indices of the keypoints the fall rules use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum KeypointIndex {
    /// Left shoulder.
    LeftShoulder = 5,
    /// Right shoulder.
    RightShoulder = 6,
    /// Left hip.
    LeftHip = 11,
    /// Right hip.
    RightHip = 12,
    /// Left ankle.
    LeftAnkle = 15,
    /// Right ankle.
    RightAnkle = 16,
}

/// Limb pairs (COCO-17 indices) drawn as the skeleton, as in Ultralytics' plotting.
pub const SKELETON: [(usize, usize); 19] = [
    (15, 13),
    (13, 11),
    (16, 14),
    (14, 12),
    (11, 12),
    (5, 11),
    (6, 12),
    (5, 6),
    (5, 7),
    (6, 8),
    (7, 9),
    (8, 10),
    (1, 2),
    (0, 1),
    (0, 2),
    (1, 3),
    (2, 4),
    (3, 5),
    (4, 6),
];

/// An axis-aligned box in pixels, corners (x1, y1) top-left and (x2, y2) bottom-right.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct BoxXyxy {
    /// Left edge.
    pub x1: f32,
    /// Top edge.
    pub y1: f32,
    /// Right edge.
    pub x2: f32,
    /// Bottom edge.
    pub y2: f32,
}

impl BoxXyxy {
    /// The four corners: top-left, top-right, bottom-left, bottom-right.
    pub fn corners(&self) -> [(f32, f32); 4] {
        [(self.x1, self.y1), (self.x2, self.y1), (self.x1, self.y2), (self.x2, self.y2)]
    }

    /// The smallest box holding every point (`None` without points): where a box's corners go
    /// under a warp, as an axis-aligned box.
    ///
    /// ```
    /// use omobot_core::BoxXyxy;
    /// let b = BoxXyxy::enclosing([(3.0, 1.0), (0.0, 4.0), (2.0, 2.0)]).unwrap();
    /// assert_eq!((b.x1, b.y1, b.x2, b.y2), (0.0, 1.0, 3.0, 4.0));
    /// assert!(BoxXyxy::enclosing([]).is_none());
    /// ```
    pub fn enclosing(points: impl IntoIterator<Item = (f32, f32)>) -> Option<Self> {
        points.into_iter().fold(None, |acc: Option<Self>, (x, y)| {
            Some(match acc {
                None => Self { x1: x, y1: y, x2: x, y2: y },
                Some(b) => Self { x1: b.x1.min(x), y1: b.y1.min(y), x2: b.x2.max(x), y2: b.y2.max(y) },
            })
        })
    }

    /// Width, pixels (0 for an inverted box).
    pub fn width(&self) -> f32 {
        (self.x2 - self.x1).max(0.0)
    }

    /// Height, pixels (0 for an inverted box).
    pub fn height(&self) -> f32 {
        (self.y2 - self.y1).max(0.0)
    }

    /// Area, square pixels.
    pub fn area(&self) -> f32 {
        self.width() * self.height()
    }

    /// Intersection over union with another box (0 when both are empty).
    ///
    /// ```
    /// use omobot_core::BoxXyxy;
    /// let a = BoxXyxy { x1: 0.0, y1: 0.0, x2: 2.0, y2: 2.0 };
    /// let b = BoxXyxy { x1: 1.0, y1: 0.0, x2: 3.0, y2: 2.0 };
    /// assert!((a.iou(&b) - 1.0 / 3.0).abs() < 1e-6);
    /// ```
    pub fn iou(&self, other: &Self) -> f32 {
        let iw = (self.x2.min(other.x2) - self.x1.max(other.x1)).max(0.0);
        let ih = (self.y2.min(other.y2) - self.y1.max(other.y1)).max(0.0);
        let inter = iw * ih;
        let union = self.area() + other.area() - inter;
        if union > 0.0 { inter / union } else { 0.0 }
    }

    /// As `[x1, y1, x2, y2]`.
    pub fn to_array(&self) -> [f32; 4] {
        [self.x1, self.y1, self.x2, self.y2]
    }
}

/// One keypoint: position in pixels and the model's visibility score in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Keypoint {
    /// u, pixels.
    pub x: f32,
    /// v, pixels.
    pub y: f32,
    /// Visibility score.
    pub score: f32,
}

/// A detected person.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Person {
    /// Bounding box, pixels.
    pub bbox: BoxXyxy,
    /// Detection score in [0, 1].
    pub score: f32,
    /// The 17 COCO keypoints.
    pub keypoints: [Keypoint; NUM_KEYPOINTS],
}

/// COCO's per-keypoint OKS sigmas (nose … right ankle).
pub const COCO_SIGMAS: [f64; NUM_KEYPOINTS] =
    [0.026, 0.025, 0.025, 0.035, 0.035, 0.079, 0.079, 0.072, 0.072, 0.062, 0.062, 0.107, 0.107, 0.087, 0.087, 0.089, 0.089];

/// One keypoint's term of the object keypoint similarity (pycocotools' formula):
/// exp(−d² / (2·s²·(2σ)²)), `d2_px2` the squared distance, `area_px2` the scale s².
///
/// ```
/// use approx::assert_relative_eq;
/// assert_relative_eq!(omobot_core::oks_term(0.0, 100.0, 0.05), 1.0);
/// let k = 2.0 * 0.05_f64;
/// assert_relative_eq!(omobot_core::oks_term(25.0, 100.0, 0.05), (-25.0 / (2.0 * 100.0 * k * k)).exp(), epsilon = 1e-12);
/// ```
pub fn oks_term(d2_px2: f64, area_px2: f64, sigma: f64) -> f64 {
    let var = (2.0 * sigma).powi(2);
    (-d2_px2 / var / (area_px2 + f64::EPSILON) / 2.0).exp()
}

impl Person {
    /// The keypoint at a named index.
    pub fn keypoint(&self, index: KeypointIndex) -> Keypoint {
        self.keypoints[index as usize]
    }

    /// Whether the frame's edge cuts the person: its box lies within a margin of any border of a
    /// `width_px` × `height_px` frame (the frame the box is expressed in). The margin is 1 % of
    /// the frame's width (left and right) or height (top and bottom), at least 2 px. A cut person
    /// shows only part of the body, too little to judge the posture from with low confidence.
    /// A box with a non-finite coordinate counts as cut.
    ///
    /// ```
    /// use omobot_core::{BoxXyxy, Keypoint, Person};
    /// let at = |x1: f32, x2: f32| Person {
    ///     bbox: BoxXyxy { x1, y1: 100.0, x2, y2: 500.0 },
    ///     score: 0.5,
    ///     keypoints: [Keypoint::default(); 17],
    /// };
    /// assert!(!at(100.0, 300.0).is_cut_by_frame(810, 1080));
    /// assert!(at(0.0, 68.0).is_cut_by_frame(810, 1080)); // touches the left edge
    /// assert!(at(7.0, 68.0).is_cut_by_frame(810, 1080)); // within 1 % (8.1 px) of it
    /// assert!(at(700.0, 805.0).is_cut_by_frame(810, 1080)); // the right edge
    /// assert!(!at(700.0, 801.0).is_cut_by_frame(810, 1080));
    /// ```
    pub fn is_cut_by_frame(&self, width_px: u32, height_px: u32) -> bool {
        let (w, h) = (width_px as f32, height_px as f32);
        let (mx, my) = ((0.01 * w).max(2.0), (0.01 * h).max(2.0));
        let b = self.bbox;
        let inside = b.x1 > mx && b.y1 > my && b.x2 < w - mx && b.y2 < h - my;
        !inside
    }

    /// How alike two detected poses of one person are, in [0, 1]: the object keypoint similarity
    /// (COCO's sigmas, the scale the mean of the two boxes' areas) over the keypoints both
    /// detections are at least `min_keypoint_score` sure of; 0 when they share none.
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use omobot_core::{BoxXyxy, Keypoint, Person};
    /// let at = |dx: f32| Person {
    ///     bbox: BoxXyxy { x1: 0.0, y1: 0.0, x2: 50.0, y2: 100.0 },
    ///     score: 0.9,
    ///     keypoints: std::array::from_fn(|i| Keypoint { x: 10.0 + dx, y: 5.0 * i as f32, score: 0.9 }),
    /// };
    /// assert_relative_eq!(at(0.0).pose_similarity(&at(0.0), 0.3), 1.0);
    /// assert!(at(0.0).pose_similarity(&at(5.0), 0.3) < at(0.0).pose_similarity(&at(1.0), 0.3));
    /// ```
    pub fn pose_similarity(&self, other: &Person, min_keypoint_score: f32) -> f64 {
        let area_px2 = 0.5 * (f64::from(self.bbox.area()) + f64::from(other.bbox.area()));
        let (mut sum, mut n) = (0.0, 0usize);
        for ((a, b), sigma) in self.keypoints.iter().zip(&other.keypoints).zip(&COCO_SIGMAS) {
            if a.score < min_keypoint_score || b.score < min_keypoint_score {
                continue;
            }
            let d2 = f64::from(a.x - b.x).powi(2) + f64::from(a.y - b.y).powi(2);
            sum += oks_term(d2, area_px2, *sigma);
            n += 1;
        }
        let s = if n == 0 { 0.0 } else { sum / n as f64 };
        if s.is_finite() { s } else { 0.0 }
    }
}
