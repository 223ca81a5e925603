//! Posture features of a detected person: how high each body part sits relative to the others and
//! how the body's segments lean, in units of the person's own torso length, so that they do not
//! depend on the image size, the person's distance, which way the person faces (a left↔right
//! mirror changes none of them) or where the box cut the limbs.
//!
//! The box-normalised keypoints of the paper's MLP ([`crate::box_normalised_features`]) describe a
//! pose by where keypoints fall inside the box; on photos unlike the training set (another camera
//! height, a person sitting on the floor after a fall rather than lying flat) that learns the
//! training set's framing. These features keep what the paper's rules look at — shoulders, hips and
//! ankles at about the same height — and add the parts the rules ignore (head, knees, wrists near
//! the floor, segment angles, the box's aspect).
//!
//! # The body points
//! Each body point is the mean of its confident keypoints (score ≥ the threshold): head (nose, eyes,
//! ears), shoulder, hip, knee and ankle (left and right); the lowest confident wrist. The torso
//! length L is the shoulder–hip distance (at least 1 px), or a third of the box's longer side when
//! either point is missing.
//!
//! # The 34 features ([`POSTURE_FEATURES`])
//! - For each pair (a, b) of head, shoulder, hip, knee, ankle with a above b in that list: the
//!   vertical offset (y_b − y_a)/L clamped to ±4 (image y grows downwards, so standing gives
//!   positive values and lying about 0), and a 0/1 flag that both points exist (20 values).
//! - The offset from the lowest wrist down to the ankle, and its flag (2).
//! - The cosine of the angle to the image vertical of the torso (shoulder→hip), thigh (hip→knee),
//!   shin (knee→ankle) and whole body (head or shoulder → ankle or knee), each with its flag (8).
//! - ln(box height / box width); the vertical and horizontal spread of the confident keypoints
//!   over L; the share of the 17 keypoints that are confident (4).
//!
//! A missing value is 0 with its flag 0.
//!
//! # The 25 limb features ([`LIMB_FEATURES`], after the 34 in [`posture_limb_features`])
//! What separates sitting from lying and what a camera's height and pitch change: the lengths
//! (over L, at most 4) of the shoulder line, the hip line, the thigh and the shin (each side's
//! mean) and of head → shoulder; the cosines of the knee angle (hip–knee–ankle) and of the
//! torso-to-thigh angle (shoulder–hip–knee); the sine of the torso's and the thigh's angle to the
//! image vertical (|dx|/length); each with its flag (18); the mean keypoint score (whatever the
//! threshold) of the head, the shoulders, the arms, the hips, the knees and the ankles, and the
//! person's detection score (7).

use omobot_core::{Keypoint, Person};

/// Number of posture features.
pub const POSTURE_INPUTS: usize = 34;

/// The features' names, in order.
pub const POSTURE_FEATURES: [&str; POSTURE_INPUTS] = [
    "dy_head_shoulder",
    "has_head_shoulder",
    "dy_head_hip",
    "has_head_hip",
    "dy_head_knee",
    "has_head_knee",
    "dy_head_ankle",
    "has_head_ankle",
    "dy_shoulder_hip",
    "has_shoulder_hip",
    "dy_shoulder_knee",
    "has_shoulder_knee",
    "dy_shoulder_ankle",
    "has_shoulder_ankle",
    "dy_hip_knee",
    "has_hip_knee",
    "dy_hip_ankle",
    "has_hip_ankle",
    "dy_knee_ankle",
    "has_knee_ankle",
    "dy_wrist_ankle",
    "has_wrist_ankle",
    "cos_torso",
    "has_torso",
    "cos_thigh",
    "has_thigh",
    "cos_shin",
    "has_shin",
    "cos_body",
    "has_body",
    "ln_box_aspect",
    "spread_y",
    "spread_x",
    "visible_share",
];

/// Number of limb features added by [`posture_limb_features`].
pub const LIMB_INPUTS: usize = 25;

/// Number of features of [`posture_limb_features`]: the posture features, then the limb features.
pub const POSTURE_LIMB_INPUTS: usize = POSTURE_INPUTS + LIMB_INPUTS;

/// The limb features' names, in order (they follow [`POSTURE_FEATURES`]).
pub const LIMB_FEATURES: [&str; LIMB_INPUTS] = [
    "len_shoulders",
    "has_shoulders",
    "len_hips",
    "has_hips",
    "len_thigh",
    "has_thigh_len",
    "len_shin",
    "has_shin_len",
    "len_head_shoulder",
    "has_head_shoulder_len",
    "cos_knee",
    "has_knee",
    "cos_torso_thigh",
    "has_torso_thigh",
    "sin_torso",
    "has_sin_torso",
    "sin_thigh",
    "has_sin_thigh",
    "score_head",
    "score_shoulders",
    "score_arms",
    "score_hips",
    "score_knees",
    "score_ankles",
    "person_score",
];

/// Largest length kept, torso lengths.
const MAX_LENGTH: f32 = 4.0;

/// Largest |offset| kept, torso lengths.
const MAX_OFFSET: f32 = 4.0;

type Point = (f32, f32);

fn confident(k: &Keypoint, threshold: f32) -> bool {
    k.score >= threshold && k.x.is_finite() && k.y.is_finite()
}

fn mean_of(person: &Person, indices: &[usize], threshold: f32) -> Option<Point> {
    let (n, sx, sy) = indices
        .iter()
        .map(|&i| &person.keypoints[i])
        .filter(|k| confident(k, threshold))
        .fold((0usize, 0.0f32, 0.0f32), |(n, sx, sy), k| (n + 1, sx + k.x, sy + k.y));
    (n > 0).then(|| (sx / n as f32, sy / n as f32))
}

fn vertical_cos(from: Option<Point>, to: Option<Point>) -> Option<f32> {
    let ((x1, y1), (x2, y2)) = (from?, to?);
    let n = (x2 - x1).hypot(y2 - y1);
    (n > 0.0).then(|| (y2 - y1) / n)
}

/// The torso length L of the module docs: shoulder–hip, else a third of the box's longer side, at
/// least 1 px.
fn torso_length(shoulder: Option<Point>, hip: Option<Point>, w: f32, h: f32) -> f32 {
    let torso = match (shoulder, hip) {
        (Some(s), Some(p)) => (s.0 - p.0).hypot(s.1 - p.1),
        _ => 0.0,
    };
    let l = if torso.is_finite() && torso >= 1.0 { torso } else { w.max(h) / 3.0 };
    if l.is_finite() && l >= 1.0 { l } else { 1.0 }
}

/// The cosine of the angle at `at` between the segments to `a` and to `c`.
fn angle_cos(a: Option<Point>, at: Option<Point>, c: Option<Point>) -> Option<f32> {
    let ((ax, ay), (ox, oy), (cx, cy)) = (a?, at?, c?);
    let (u, v) = ((ax - ox, ay - oy), (cx - ox, cy - oy));
    let n = u.0.hypot(u.1) * v.0.hypot(v.1);
    (n > 0.0).then(|| ((u.0 * v.0 + u.1 * v.1) / n).clamp(-1.0, 1.0))
}

/// The sine of the angle of `from` → `to` to the image vertical (|dx| / length).
fn vertical_sin(from: Option<Point>, to: Option<Point>) -> Option<f32> {
    let ((x1, y1), (x2, y2)) = (from?, to?);
    let n = (x2 - x1).hypot(y2 - y1);
    (n > 0.0).then(|| (x2 - x1).abs() / n)
}

/// The posture features followed by the limb features of `person` (see the module docs):
/// [`POSTURE_LIMB_INPUTS`] values, keypoints below `keypoint_score_threshold` missing.
///
/// ```
/// use omobot_core::{BoxXyxy, Keypoint, Person};
/// use omobot_vision::{LIMB_FEATURES, POSTURE_INPUTS, posture_limb_features};
/// let mut kp = [Keypoint { x: 0.0, y: 0.0, score: 0.0 }; 17];
/// // Sitting on the floor: torso upright, thigh forward along the floor, shin hanging down.
/// for (i, x, y) in [(5, 50.0, 100.0), (11, 50.0, 200.0), (13, 150.0, 200.0), (15, 150.0, 300.0)] {
///     kp[i] = Keypoint { x, y, score: 0.9 };
/// }
/// let p = Person { bbox: BoxXyxy { x1: 40.0, y1: 90.0, x2: 160.0, y2: 310.0 }, score: 0.8, keypoints: kp };
/// let f = posture_limb_features(&p, 0.5);
/// let at = |name: &str| f[POSTURE_INPUTS + LIMB_FEATURES.iter().position(|n| *n == name).unwrap()];
/// assert!(at("cos_torso_thigh").abs() < 1e-6); // a right angle at the hip
/// assert!(at("cos_knee").abs() < 1e-6); // and at the knee
/// assert!((at("len_thigh") - 1.0).abs() < 1e-6); // as long as the torso
/// assert!((at("person_score") - 0.8).abs() < 1e-6);
/// ```
pub fn posture_limb_features(person: &Person, keypoint_score_threshold: f32) -> [f32; POSTURE_LIMB_INPUTS] {
    let t = keypoint_score_threshold;
    let mut out = [0.0f32; POSTURE_LIMB_INPUTS];
    out[..POSTURE_INPUTS].copy_from_slice(&posture_features(person, t));
    let b = person.bbox;
    let (w, h) = (b.width().max(1.0), b.height().max(1.0));
    let one = |i: usize| mean_of(person, &[i], t);
    let head = mean_of(person, &[0, 1, 2, 3, 4], t);
    let shoulder = mean_of(person, &[5, 6], t);
    let hip = mean_of(person, &[11, 12], t);
    let knee = mean_of(person, &[13, 14], t);
    let ankle = mean_of(person, &[15, 16], t);
    let l = torso_length(shoulder, hip, w, h);
    let length = |a: Option<Point>, c: Option<Point>| {
        let ((x1, y1), (x2, y2)) = (a?, c?);
        Some(((x2 - x1).hypot(y2 - y1) / l).min(MAX_LENGTH))
    };
    let mean_length = |pairs: [(usize, usize); 2]| {
        let v: Vec<f32> = pairs.iter().filter_map(|&(a, c)| length(one(a), one(c))).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f32>() / v.len() as f32)
    };
    let mut k = POSTURE_INPUTS;
    let mut push = |value: Option<f32>| {
        if let Some(v) = value.filter(|v| v.is_finite()) {
            out[k] = v;
            out[k + 1] = 1.0;
        }
        k += 2;
    };
    push(length(one(5), one(6)));
    push(length(one(11), one(12)));
    push(mean_length([(11, 13), (12, 14)]));
    push(mean_length([(13, 15), (14, 16)]));
    push(length(head, shoulder));
    push(angle_cos(hip, knee, ankle));
    push(angle_cos(shoulder, hip, knee));
    push(vertical_sin(shoulder, hip));
    push(vertical_sin(hip, knee));
    let region = |indices: &[usize]| {
        let s = indices.iter().map(|&i| person.keypoints[i].score).filter(|s| s.is_finite()).sum::<f32>() / indices.len() as f32;
        s.clamp(0.0, 1.0)
    };
    let scores = [
        region(&[0, 1, 2, 3, 4]),
        region(&[5, 6]),
        region(&[7, 8, 9, 10]),
        region(&[11, 12]),
        region(&[13, 14]),
        region(&[15, 16]),
        if person.score.is_finite() { person.score.clamp(0.0, 1.0) } else { 0.0 },
    ];
    out[POSTURE_INPUTS + 18..].copy_from_slice(&scores);
    out
}

/// The posture features of `person` (see the module docs); keypoints below `keypoint_score_threshold`
/// are missing.
///
/// ```
/// use approx::assert_relative_eq;
/// use omobot_core::{BoxXyxy, Keypoint, Person};
/// use omobot_vision::{POSTURE_FEATURES, posture_features};
/// let mut kp = [Keypoint { x: 0.0, y: 0.0, score: 0.0 }; 17];
/// // Standing: shoulders at y = 100, hips 100 px lower, ankles 200 px below the hips.
/// for (i, y) in [(5, 100.0), (6, 100.0), (11, 200.0), (12, 200.0), (15, 400.0), (16, 400.0)] {
///     kp[i] = Keypoint { x: 50.0, y, score: 0.9 };
/// }
/// let p = Person { bbox: BoxXyxy { x1: 0.0, y1: 80.0, x2: 100.0, y2: 410.0 }, score: 0.9, keypoints: kp };
/// let f = posture_features(&p, 0.5);
/// let at = |name: &str| f[POSTURE_FEATURES.iter().position(|n| *n == name).unwrap()];
/// assert_relative_eq!(at("dy_hip_ankle"), 2.0); // two torso lengths from hip down to ankle
/// assert_relative_eq!(at("cos_torso"), 1.0); // the torso is vertical
/// assert_eq!(at("has_head_hip"), 0.0); // no head keypoint
/// ```
pub fn posture_features(person: &Person, keypoint_score_threshold: f32) -> [f32; POSTURE_INPUTS] {
    let t = keypoint_score_threshold;
    let b = person.bbox;
    let (w, h) = (b.width().max(1.0), b.height().max(1.0));
    let head = mean_of(person, &[0, 1, 2, 3, 4], t);
    let shoulder = mean_of(person, &[5, 6], t);
    let hip = mean_of(person, &[11, 12], t);
    let knee = mean_of(person, &[13, 14], t);
    let ankle = mean_of(person, &[15, 16], t);
    let wrist = [9usize, 10]
        .iter()
        .filter_map(|&i| mean_of(person, &[i], t))
        .max_by(|a, c| a.1.partial_cmp(&c.1).unwrap_or(std::cmp::Ordering::Equal));
    let l = torso_length(shoulder, hip, w, h);
    let mut out = [0.0f32; POSTURE_INPUTS];
    let mut k = 0;
    let mut push = |value: Option<f32>| {
        if let Some(v) = value.filter(|v| v.is_finite()) {
            out[k] = v;
            out[k + 1] = 1.0;
        }
        k += 2;
    };
    let offset = |a: Option<Point>, c: Option<Point>| Some(((c?.1 - a?.1) / l).clamp(-MAX_OFFSET, MAX_OFFSET));
    let parts = [head, shoulder, hip, knee, ankle];
    for i in 0..parts.len() {
        for j in i + 1..parts.len() {
            push(offset(parts[i], parts[j]));
        }
    }
    push(offset(wrist, ankle));
    push(vertical_cos(shoulder, hip));
    push(vertical_cos(hip, knee));
    push(vertical_cos(knee, ankle));
    push(vertical_cos(head.or(shoulder), ankle.or(knee)));
    let visible: Vec<&Keypoint> = person.keypoints.iter().filter(|p| confident(p, t)).collect();
    let spread = |f: fn(&Keypoint) -> f32| {
        let (lo, hi) = visible.iter().map(|p| f(p)).fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        if visible.is_empty() { 0.0 } else { ((hi - lo) / l).min(4.0 * MAX_OFFSET) }
    };
    let aspect = (h / w).ln();
    out[30] = if aspect.is_finite() { aspect } else { 0.0 };
    out[31] = spread(|p| p.y);
    out[32] = spread(|p| p.x);
    out[33] = visible.len() as f32 / person.keypoints.len() as f32;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The COCO keypoint a keypoint becomes in the mirror image: left and right swap, the nose stays.
    fn mirrored_keypoint(i: usize) -> usize {
        if i == 0 {
            0
        } else if i % 2 == 1 {
            i + 1
        } else {
            i - 1
        }
    }
    use omobot_core::BoxXyxy;

    fn person(points: &[(usize, f32, f32)], bbox: BoxXyxy) -> Person {
        let mut kp = [Keypoint::default(); 17];
        for &(i, x, y) in points {
            kp[i] = Keypoint { x, y, score: 0.9 };
        }
        Person { bbox, score: 0.9, keypoints: kp }
    }

    fn at(f: &[f32; POSTURE_INPUTS], name: &str) -> f32 {
        f[POSTURE_FEATURES.iter().position(|n| *n == name).expect("feature name")]
    }

    #[test]
    fn lying_and_standing_differ_where_expected() {
        let standing = person(
            &[
                (0, 50.0, 60.0),
                (5, 40.0, 100.0),
                (6, 60.0, 100.0),
                (11, 45.0, 200.0),
                (12, 55.0, 200.0),
                (15, 45.0, 400.0),
                (16, 55.0, 400.0),
            ],
            BoxXyxy { x1: 0.0, y1: 50.0, x2: 100.0, y2: 410.0 },
        );
        let lying = person(
            &[
                (0, 10.0, 300.0),
                (5, 50.0, 295.0),
                (6, 50.0, 305.0),
                (11, 150.0, 295.0),
                (12, 150.0, 305.0),
                (15, 350.0, 300.0),
                (16, 350.0, 300.0),
            ],
            BoxXyxy { x1: 0.0, y1: 280.0, x2: 360.0, y2: 320.0 },
        );
        let (s, l) = (posture_features(&standing, 0.5), posture_features(&lying, 0.5));
        assert!((at(&s, "dy_shoulder_ankle") - 3.0).abs() < 1e-5);
        assert!(at(&l, "dy_shoulder_ankle").abs() < 1e-5);
        assert!(at(&s, "cos_body") > 0.99 && at(&l, "cos_body").abs() < 0.1);
        assert!(at(&s, "ln_box_aspect") > 1.0 && at(&l, "ln_box_aspect") < -1.0);
        assert_eq!(at(&s, "visible_share"), 7.0 / 17.0);
    }

    #[test]
    fn a_mirror_and_a_scale_change_nothing() {
        let pts = [
            (0, 50.0, 60.0),
            (5, 30.0, 100.0),
            (6, 70.0, 110.0),
            (9, 20.0, 210.0),
            (11, 40.0, 200.0),
            (13, 90.0, 260.0),
            (16, 60.0, 380.0),
        ];
        let a = person(&pts, BoxXyxy { x1: 0.0, y1: 50.0, x2: 100.0, y2: 400.0 });
        // Mirrored about x = 50, left and right swapped, and everything doubled.
        let mirrored: Vec<_> = pts.iter().map(|&(i, x, y)| (mirrored_keypoint(i), 2.0 * (100.0 - x), 2.0 * y)).collect();
        let b = person(&mirrored, BoxXyxy { x1: 0.0, y1: 100.0, x2: 200.0, y2: 800.0 });
        for (x, y) in posture_features(&a, 0.5).iter().zip(&posture_features(&b, 0.5)) {
            assert!((x - y).abs() < 1e-5, "{x} vs {y}");
        }
    }

    #[test]
    fn limb_features_tell_sitting_from_lying_and_ignore_a_mirror() {
        let limb =
            |f: &[f32; POSTURE_LIMB_INPUTS], name: &str| f[POSTURE_INPUTS + LIMB_FEATURES.iter().position(|n| *n == name).expect("name")];
        // Lying flat along x: straight knee and hip (cos −1), torso horizontal (sin 1).
        let lying = person(
            &[(5, 50.0, 300.0), (11, 150.0, 300.0), (13, 250.0, 300.0), (15, 350.0, 300.0)],
            BoxXyxy { x1: 40.0, y1: 280.0, x2: 360.0, y2: 320.0 },
        );
        let f = posture_limb_features(&lying, 0.5);
        assert!((limb(&f, "cos_knee") + 1.0).abs() < 1e-6 && (limb(&f, "cos_torso_thigh") + 1.0).abs() < 1e-6);
        assert!((limb(&f, "sin_torso") - 1.0).abs() < 1e-6);
        assert_eq!(limb(&f, "has_shoulders"), 0.0, "one shoulder only");
        assert!((limb(&f, "score_hips") - 0.45).abs() < 1e-6, "one hip of two at 0.9");
        assert_eq!(&f[..POSTURE_INPUTS], &posture_features(&lying, 0.5)[..]);
        // The mirror changes nothing here either.
        let pts = [
            (0, 50.0, 60.0),
            (5, 30.0, 100.0),
            (6, 70.0, 110.0),
            (11, 40.0, 200.0),
            (12, 62.0, 205.0),
            (13, 90.0, 260.0),
            (16, 60.0, 380.0),
        ];
        let a = person(&pts, BoxXyxy { x1: 0.0, y1: 50.0, x2: 100.0, y2: 400.0 });
        let mirrored: Vec<_> = pts.iter().map(|&(i, x, y)| (mirrored_keypoint(i), 100.0 - x, y)).collect();
        let b = person(&mirrored, BoxXyxy { x1: 0.0, y1: 50.0, x2: 100.0, y2: 400.0 });
        for (x, y) in posture_limb_features(&a, 0.5).iter().zip(&posture_limb_features(&b, 0.5)) {
            assert!((x - y).abs() < 1e-5, "{x} vs {y}");
        }
    }

    proptest::proptest! {
        #[test]
        fn limb_features_are_always_finite(x in proptest::num::f32::ANY, y in proptest::num::f32::ANY, s in proptest::num::f32::ANY) {
            let mut p = person(&[(5, x, y), (11, y, x), (13, x, x), (15, y, y)], BoxXyxy { x1: x, y1: y, x2: y, y2: x });
            p.score = s;
            p.keypoints[2].score = s;
            proptest::prop_assert!(posture_limb_features(&p, 0.5).iter().all(|v| v.is_finite()));
        }

        #[test]
        fn features_are_always_finite(x in proptest::num::f32::ANY, y in proptest::num::f32::ANY, w in proptest::num::f32::ANY) {
            let p = person(&[(5, x, y), (11, y, x), (15, w, w)], BoxXyxy { x1: x, y1: y, x2: w, y2: w });
            proptest::prop_assert!(posture_features(&p, 0.5).iter().all(|v| v.is_finite()));
        }
    }
}
