//! Pairs detected persons with labelled boxes (greedy by IoU, one-to-one), to label detections
//! for classifier training.

use omobot_core::{BoxXyxy, Person, greedy_matches};

/// One detected person matched to a labelled box.
#[derive(Debug, Clone, PartialEq)]
pub struct MatchedPerson {
    /// The detection.
    pub person: Person,
    /// Its index in the persons given.
    pub person_index: usize,
    /// Index of the labelled box it matched.
    pub box_index: usize,
    /// Their IoU.
    pub iou: f32,
}

/// Matches detections to boxes one-to-one: all pairs with IoU ≥ `min_iou` are taken greedily,
/// highest IoU first (ties by detection order). Unmatched detections and boxes are dropped.
///
/// ```
/// use omobot_core::{BoxXyxy, Keypoint, Person};
/// use omobot_eval::match_persons_to_boxes;
/// let p = |x: f32| Person { bbox: BoxXyxy { x1: x, y1: 0.0, x2: x + 10.0, y2: 10.0 }, score: 0.9, keypoints: [Keypoint::default(); 17] };
/// let boxes = [BoxXyxy { x1: 1.0, y1: 0.0, x2: 11.0, y2: 10.0 }, BoxXyxy { x1: 50.0, y1: 0.0, x2: 60.0, y2: 10.0 }];
/// let m = match_persons_to_boxes(&[p(0.0), p(100.0)], &boxes, 0.5);
/// assert_eq!(m.len(), 1);
/// assert_eq!(m[0].box_index, 0);
/// ```
pub fn match_persons_to_boxes(persons: &[Person], boxes: &[BoxXyxy], min_iou: f32) -> Vec<MatchedPerson> {
    let mut pairs: Vec<(f32, usize, usize)> = Vec::new();
    for (i, p) in persons.iter().enumerate() {
        for (j, b) in boxes.iter().enumerate() {
            let iou = p.bbox.iou(b);
            if iou >= min_iou {
                pairs.push((iou, i, j));
            }
        }
    }
    let mut out: Vec<MatchedPerson> = greedy_matches(pairs)
        .into_iter()
        .map(|(i, j)| MatchedPerson { person: persons[i].clone(), person_index: i, box_index: j, iou: persons[i].bbox.iou(&boxes[j]) })
        .collect();
    out.sort_by_key(|m| m.box_index);
    out
}
