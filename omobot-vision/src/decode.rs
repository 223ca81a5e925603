//! Decoding a YOLO pose head (`[56, A]` per image: cx, cy, w, h, score, 17 × (x, y, score)) into
//! persons, with Ultralytics' confidence filter and class-agnostic non-maximum suppression.

use ndarray::ArrayView2;
use omobot_core::{BoxXyxy, Keypoint, NUM_KEYPOINTS, Person};

/// Rows of a pose head: 4 box values, 1 score, 17 × 3 keypoint values.
pub const POSE_ROWS: usize = 5 + 3 * NUM_KEYPOINTS;

/// Thresholds of the decoder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecodeParams {
    /// Minimum person score (Ultralytics `conf`, default 0.25).
    pub score_threshold: f32,
    /// IoU above which a lower-scored box is suppressed (Ultralytics `iou`, default 0.7).
    pub iou_threshold: f32,
    /// Most persons kept per image (Ultralytics `max_det`, default 300).
    pub max_detections: usize,
}

impl Default for DecodeParams {
    fn default() -> Self {
        Self { score_threshold: 0.25, iou_threshold: 0.7, max_detections: 300 }
    }
}

/// Most candidates passed to NMS, as Ultralytics' `max_nms`.
const MAX_NMS: usize = 30_000;

/// Decodes one image's head output (`[56, A]`) into persons in model-input pixels, sorted by score.
/// Non-finite values are skipped, never propagated.
pub fn decode_predictions(output: ArrayView2<'_, f32>, params: &DecodeParams) -> Vec<Person> {
    if output.nrows() < POSE_ROWS {
        return Vec::new();
    }
    let mut candidates: Vec<Person> = Vec::new();
    for a in 0..output.ncols() {
        let score = output[(4, a)];
        if !(score.is_finite() && score > params.score_threshold) {
            continue;
        }
        let (cx, cy, w, h) = (output[(0, a)], output[(1, a)], output[(2, a)], output[(3, a)]);
        if !(cx.is_finite() && cy.is_finite() && w.is_finite() && h.is_finite()) {
            continue;
        }
        let mut keypoints = [Keypoint::default(); NUM_KEYPOINTS];
        for (k, kp) in keypoints.iter_mut().enumerate() {
            let base = 5 + 3 * k;
            let (x, y, s) = (output[(base, a)], output[(base + 1, a)], output[(base + 2, a)]);
            if x.is_finite() && y.is_finite() && s.is_finite() {
                *kp = Keypoint { x, y, score: s };
            }
        }
        let bbox = BoxXyxy { x1: cx - w / 2.0, y1: cy - h / 2.0, x2: cx + w / 2.0, y2: cy + h / 2.0 };
        candidates.push(Person { bbox, score, keypoints });
    }
    candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
    candidates.truncate(MAX_NMS);
    nms(candidates, params.iou_threshold, params.max_detections)
}

/// Greedy class-agnostic NMS over persons sorted by descending score: a box is dropped when its
/// IoU with a kept box exceeds `iou_threshold` (as `torchvision.ops.nms`).
///
/// ```
/// use omobot_core::{BoxXyxy, Keypoint, Person};
/// use omobot_vision::nms;
/// let p = |x: f32, s: f32| Person { bbox: BoxXyxy { x1: x, y1: 0.0, x2: x + 10.0, y2: 10.0 }, score: s, keypoints: [Keypoint::default(); 17] };
/// let kept = nms(vec![p(0.0, 0.9), p(1.0, 0.8), p(50.0, 0.7)], 0.7, 300);
/// assert_eq!(kept.len(), 2);
/// ```
pub fn nms(sorted: Vec<Person>, iou_threshold: f32, max_detections: usize) -> Vec<Person> {
    let mut kept: Vec<Person> = Vec::new();
    for cand in sorted {
        if kept.len() >= max_detections {
            break;
        }
        if kept.iter().all(|k| k.bbox.iou(&cand.bbox) <= iou_threshold) {
            kept.push(cand);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    fn head(anchors: &[(f32, f32, f32, f32, f32)]) -> Array2<f32> {
        let mut out = Array2::zeros((POSE_ROWS, anchors.len()));
        for (i, &(cx, cy, w, h, s)) in anchors.iter().enumerate() {
            out[(0, i)] = cx;
            out[(1, i)] = cy;
            out[(2, i)] = w;
            out[(3, i)] = h;
            out[(4, i)] = s;
            for k in 0..NUM_KEYPOINTS {
                out[(5 + 3 * k, i)] = cx + k as f32;
                out[(6 + 3 * k, i)] = cy;
                out[(7 + 3 * k, i)] = 0.9;
            }
        }
        out
    }

    #[test]
    fn filters_sorts_and_suppresses() {
        let out = head(&[
            (100.0, 100.0, 50.0, 100.0, 0.5),
            (102.0, 100.0, 50.0, 100.0, 0.9),
            (300.0, 100.0, 50.0, 100.0, 0.2),
            (400.0, 100.0, 50.0, 100.0, 0.3),
        ]);
        let persons = decode_predictions(out.view(), &DecodeParams::default());
        assert_eq!(persons.len(), 2);
        assert_eq!(persons[0].score, 0.9);
        assert_eq!(persons[0].bbox.x1, 77.0);
        assert_eq!(persons[1].score, 0.3);
        assert_eq!(persons[0].keypoints[3].x, 105.0);
    }

    #[test]
    fn non_finite_values_are_skipped() {
        let mut out = head(&[(100.0, 100.0, 50.0, 100.0, 0.9), (200.0, 100.0, 50.0, 100.0, 0.8)]);
        out[(0, 0)] = f32::NAN;
        out[(4, 1)] = f32::INFINITY;
        assert!(decode_predictions(out.view(), &DecodeParams::default()).is_empty());
        let short = Array2::<f32>::zeros((10, 5));
        assert!(decode_predictions(short.view(), &DecodeParams::default()).is_empty());
    }

    #[test]
    fn max_detections_caps_the_output() {
        let anchors: Vec<_> = (0..10).map(|i| (i as f32 * 100.0, 50.0, 20.0, 20.0, 0.5 + i as f32 * 0.01)).collect();
        let params = DecodeParams { max_detections: 3, ..Default::default() };
        assert_eq!(decode_predictions(head(&anchors).view(), &params).len(), 3);
    }
}
