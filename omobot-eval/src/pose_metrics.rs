//! Keypoint and box metrics against COCO ground truth: object keypoint similarity (OKS) with the
//! standard COCO sigmas, pose F1 from OKS matching, and box AP at IoU 0.5 (COCO's 101-point
//! interpolation).
//!
//! Ignored ground truth: crowd regions, and for the keypoint metrics persons without labelled
//! keypoints. A prediction that matches no regular person but overlaps an ignored one (box IoU ≥
//! 0.5) is neither a true nor a false positive, as in COCO's evaluation.

pub use omobot_core::COCO_SIGMAS;
use omobot_core::{Person, oks_term};
use serde::{Deserialize, Serialize};

use crate::coco::GtPerson;

/// OKS of a prediction with a ground-truth person (pycocotools' formula, labelled keypoints only):
/// mean over labelled i of exp(−dᵢ² / (2·s²·(2σᵢ)²)), s² the annotation's area. 0 when the person
/// has no labelled keypoint.
///
/// ```
/// use approx::assert_relative_eq;
/// use omobot_core::{BoxXyxy, Keypoint, Person};
/// use omobot_eval::{COCO_SIGMAS, GtKeypoint, GtPerson, oks};
/// let mut gk = [GtKeypoint::default(); 17];
/// gk[0] = GtKeypoint { x: 10.0, y: 10.0, v: 2 };
/// let gt = GtPerson { id: 1, bbox: BoxXyxy::default(), area: 100.0, iscrowd: false, keypoints: gk };
/// let mut pk = [Keypoint::default(); 17];
/// pk[0] = Keypoint { x: 13.0, y: 14.0, score: 1.0 }; // 5 px off
/// let p = Person { bbox: BoxXyxy::default(), score: 1.0, keypoints: pk };
/// let k = 2.0 * COCO_SIGMAS[0];
/// assert_relative_eq!(oks(&p, &gt), (-25.0 / (2.0 * 100.0 * k * k)).exp(), epsilon = 1e-12);
/// ```
pub fn oks(prediction: &Person, gt: &GtPerson) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for ((g, p), sigma) in gt.keypoints.iter().zip(&prediction.keypoints).zip(&COCO_SIGMAS) {
        if g.v == 0 {
            continue;
        }
        let d2 = (f64::from(p.x) - g.x).powi(2) + (f64::from(p.y) - g.y).powi(2);
        sum += oks_term(d2, gt.area, *sigma);
        n += 1;
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// Matched and unmatched counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MatchCounts {
    /// Predictions matched to a person.
    pub tp: usize,
    /// Predictions matched to nobody.
    pub fp: usize,
    /// Persons no prediction matched.
    pub fn_: usize,
}

impl MatchCounts {
    /// Adds another image's counts.
    pub fn add(&mut self, other: Self) {
        self.tp += other.tp;
        self.fp += other.fp;
        self.fn_ += other.fn_;
    }

    /// F1 = 2·TP / (2·TP + FP + FN); 0 when all counts are 0.
    pub fn f1(&self) -> f64 {
        let d = 2 * self.tp + self.fp + self.fn_;
        if d == 0 { 0.0 } else { (2 * self.tp) as f64 / d as f64 }
    }
}

fn keypoint_ignored(g: &GtPerson) -> bool {
    g.iscrowd || g.labelled_keypoints() == 0
}

/// Pose matching in one image: predictions with score ≥ `score_threshold`, highest score first,
/// each take the still-unmatched regular person with the highest OKS if that OKS ≥ `min_oks`.
pub fn match_poses(predictions: &[Person], gts: &[GtPerson], score_threshold: f32, min_oks: f64) -> MatchCounts {
    let mut preds: Vec<&Person> = predictions.iter().filter(|p| p.score >= score_threshold).collect();
    preds.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut taken = vec![false; gts.len()];
    let mut counts = MatchCounts::default();
    for p in preds {
        let best = gts
            .iter()
            .enumerate()
            .filter(|(j, g)| !taken[*j] && !keypoint_ignored(g))
            .map(|(j, g)| (j, oks(p, g)))
            .filter(|(_, o)| *o >= min_oks)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((j, _)) => {
                taken[j] = true;
                counts.tp += 1;
            }
            None if gts.iter().any(|g| keypoint_ignored(g) && p.bbox.iou(&g.bbox) >= 0.5) => {}
            None => counts.fp += 1,
        }
    }
    counts.fn_ = gts.iter().enumerate().filter(|(j, g)| !taken[*j] && !keypoint_ignored(g)).count();
    counts
}

/// One image's predictions and ground truth, for [`box_ap50`].
pub struct ImageDetections<'a> {
    /// The model's persons.
    pub predictions: &'a [Person],
    /// The annotated persons.
    pub ground_truth: &'a [GtPerson],
}

/// Box average precision at IoU 0.5 over a set of images (COCO's 101-point interpolated AP;
/// crowd regions ignored). 0 when there is no regular ground truth.
///
/// ```
/// use approx::assert_relative_eq;
/// use omobot_core::{BoxXyxy, Keypoint, Person};
/// use omobot_eval::{GtKeypoint, GtPerson, ImageDetections, box_ap50};
/// let b = |x: f32| BoxXyxy { x1: x, y1: 0.0, x2: x + 10.0, y2: 10.0 };
/// let gt = |x: f32| GtPerson { id: 0, bbox: b(x), area: 100.0, iscrowd: false, keypoints: [GtKeypoint::default(); 17] };
/// let p = |x: f32, s: f32| Person { bbox: b(x), score: s, keypoints: [Keypoint::default(); 17] };
/// // Ranked: hit, miss, hit → precision envelope 1 up to recall ½, then ⅔.
/// let preds = [p(0.0, 0.9), p(50.0, 0.8), p(100.0, 0.7)];
/// let gts = [gt(0.0), gt(100.0)];
/// let ap = box_ap50(&[ImageDetections { predictions: &preds, ground_truth: &gts }]);
/// assert_relative_eq!(ap, (51.0 + 50.0 * 2.0 / 3.0) / 101.0, epsilon = 1e-12);
/// ```
pub fn box_ap50(images: &[ImageDetections<'_>]) -> f64 {
    let n_gt: usize = images.iter().map(|i| i.ground_truth.iter().filter(|g| !g.iscrowd).count()).sum();
    if n_gt == 0 {
        return 0.0;
    }
    // (score, image index, prediction index)
    let mut all: Vec<(f32, usize, usize)> =
        images.iter().enumerate().flat_map(|(i, im)| im.predictions.iter().enumerate().map(move |(k, p)| (p.score, i, k))).collect();
    all.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut taken: Vec<Vec<bool>> = images.iter().map(|i| vec![false; i.ground_truth.len()]).collect();
    let (mut tp, mut fp) = (0usize, 0usize);
    let mut curve: Vec<(f64, f64)> = Vec::new(); // (recall, precision)
    for (_, i, k) in all {
        let p = &images[i].predictions[k];
        let gts = images[i].ground_truth;
        let best = gts
            .iter()
            .enumerate()
            .filter(|(j, g)| !taken[i][*j] && !g.iscrowd)
            .map(|(j, g)| (j, p.bbox.iou(&g.bbox)))
            .filter(|(_, v)| *v >= 0.5)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((j, _)) => {
                taken[i][j] = true;
                tp += 1;
            }
            None if gts.iter().any(|g| g.iscrowd && p.bbox.iou(&g.bbox) >= 0.5) => continue,
            None => fp += 1,
        }
        curve.push((tp as f64 / n_gt as f64, tp as f64 / (tp + fp) as f64));
    }
    // Precision envelope, then 101 recall points.
    for i in (0..curve.len().saturating_sub(1)).rev() {
        curve[i].1 = curve[i].1.max(curve[i + 1].1);
    }
    let mut sum = 0.0;
    for r in 0..=100 {
        let r = r as f64 / 100.0;
        if let Some(&(_, prec)) = curve.iter().find(|(rec, _)| *rec >= r - 1e-12) {
            sum += prec;
        }
    }
    sum / 101.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coco::GtKeypoint;
    use omobot_core::{BoxXyxy, Keypoint, NUM_KEYPOINTS};

    fn gt_at(x: f64, area: f64) -> GtPerson {
        let mut k = [GtKeypoint::default(); NUM_KEYPOINTS];
        for (i, g) in k.iter_mut().enumerate() {
            *g = GtKeypoint { x: x + i as f64, y: 50.0 + 3.0 * i as f64, v: 2 };
        }
        GtPerson { id: 0, bbox: BoxXyxy { x1: x as f32, y1: 40.0, x2: x as f32 + 30.0, y2: 110.0 }, area, iscrowd: false, keypoints: k }
    }

    fn pred_like(g: &GtPerson, dx: f32, score: f32) -> Person {
        let mut k = [Keypoint::default(); NUM_KEYPOINTS];
        for (p, q) in k.iter_mut().zip(&g.keypoints) {
            *p = Keypoint { x: q.x as f32 + dx, y: q.y as f32, score: 0.9 };
        }
        Person { bbox: g.bbox, score, keypoints: k }
    }

    #[test]
    fn perfect_pose_has_oks_one_and_hand_computed_f1() {
        let g = gt_at(0.0, 2000.0);
        assert!((oks(&pred_like(&g, 0.0, 0.9), &g) - 1.0).abs() < 1e-12);
        let far = gt_at(500.0, 2000.0);
        let gts = [g.clone(), far];
        // One good prediction, one bad (far from everything), one below threshold.
        let preds = [pred_like(&g, 1.0, 0.9), pred_like(&g, 300.0, 0.8), pred_like(&g, 0.0, 0.1)];
        let c = match_poses(&preds, &gts, 0.5, 0.5);
        assert_eq!(c, MatchCounts { tp: 1, fp: 1, fn_: 1 });
        assert!((c.f1() - 0.5).abs() < 1e-12);
        // A duplicate of the matched prediction cannot match the same person twice.
        let dup = [pred_like(&g, 0.0, 0.9), pred_like(&g, 0.0, 0.85)];
        assert_eq!(match_poses(&dup, &gts[..1], 0.0, 0.5), MatchCounts { tp: 1, fp: 1, fn_: 0 });
    }

    #[test]
    fn crowd_regions_are_ignored() {
        let mut crowd = gt_at(0.0, 2000.0);
        crowd.iscrowd = true;
        let p = pred_like(&crowd, 0.0, 0.9);
        assert_eq!(match_poses(std::slice::from_ref(&p), std::slice::from_ref(&crowd), 0.0, 0.5), MatchCounts::default());
        let ap = box_ap50(&[ImageDetections { predictions: std::slice::from_ref(&p), ground_truth: std::slice::from_ref(&crowd) }]);
        assert_eq!(ap, 0.0);
    }

    #[test]
    fn perfect_detections_have_ap_one() {
        let gts = [gt_at(0.0, 2000.0), gt_at(100.0, 2000.0)];
        let preds = [pred_like(&gts[0], 0.0, 0.9), pred_like(&gts[1], 0.0, 0.3)];
        assert!((box_ap50(&[ImageDetections { predictions: &preds, ground_truth: &gts }]) - 1.0).abs() < 1e-12);
    }
}
