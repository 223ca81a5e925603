//! COCO person-keypoint ground truth: parsing the annotation JSON, and moving it through a
//! homography along with the image it belongs to.

use std::collections::BTreeMap;

use nalgebra::Point2;
use omobot_core::{BoxXyxy, Homography, NUM_KEYPOINTS};
use serde::Deserialize;

/// Errors from reading COCO annotations.
#[derive(Debug, thiserror::Error)]
pub enum CocoError {
    /// The JSON is malformed or lacks a needed field.
    #[error("COCO JSON: {0}")]
    Json(String),
    /// An annotation is inconsistent (wrong keypoint count, non-finite numbers, unknown image).
    #[error("COCO annotation {id}: {reason}")]
    Annotation {
        /// The annotation id.
        id: u64,
        /// What is wrong.
        reason: String,
    },
}

#[derive(Deserialize)]
struct RawImage {
    id: u64,
    file_name: String,
    width: u32,
    height: u32,
}

#[derive(Deserialize)]
struct RawAnnotation {
    id: u64,
    image_id: u64,
    #[serde(default)]
    category_id: u64,
    bbox: Vec<f64>,
    #[serde(default)]
    area: f64,
    #[serde(default)]
    iscrowd: u8,
    #[serde(default)]
    keypoints: Vec<f64>,
}

#[derive(Deserialize)]
struct RawFile {
    images: Vec<RawImage>,
    annotations: Vec<RawAnnotation>,
}

/// One ground-truth keypoint: position and COCO visibility flag (0 not labelled, 1 occluded, 2 visible).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GtKeypoint {
    /// x, pixels.
    pub x: f64,
    /// y, pixels.
    pub y: f64,
    /// Visibility flag.
    pub v: u8,
}

/// One annotated person.
#[derive(Debug, Clone, PartialEq)]
pub struct GtPerson {
    /// Annotation id.
    pub id: u64,
    /// Box, pixels.
    pub bbox: BoxXyxy,
    /// Segment area, square pixels (the OKS scale s²).
    pub area: f64,
    /// A crowd region (ignored by the metrics).
    pub iscrowd: bool,
    /// The 17 keypoints (all flags 0 when the annotation has none).
    pub keypoints: [GtKeypoint; NUM_KEYPOINTS],
}

impl GtPerson {
    /// Number of labelled keypoints (v > 0).
    pub fn labelled_keypoints(&self) -> usize {
        self.keypoints.iter().filter(|k| k.v > 0).count()
    }

    /// The person as seen after `h`, in an image of `width`×`height`: keypoints mapped (a keypoint
    /// leaving the image becomes unlabelled), the box the axis-aligned hull of the mapped corners
    /// clipped to the image, and the area scaled by the box's area ratio.
    pub fn warped(&self, h: &Homography, width: u32, height: u32) -> Self {
        let (w, hh) = (f64::from(width), f64::from(height));
        let mut keypoints = [GtKeypoint::default(); NUM_KEYPOINTS];
        for (out, k) in keypoints.iter_mut().zip(&self.keypoints) {
            if k.v == 0 {
                continue;
            }
            if let Some(p) = h.apply(&Point2::new(k.x, k.y))
                && (0.0..w).contains(&p.x)
                && (0.0..hh).contains(&p.y)
            {
                *out = GtKeypoint { x: p.x, y: p.y, v: k.v };
            }
        }
        let b = self.bbox;
        let corners = [(b.x1, b.y1), (b.x2, b.y1), (b.x1, b.y2), (b.x2, b.y2)];
        let mapped: Vec<Point2<f64>> = corners.iter().filter_map(|&(x, y)| h.apply(&Point2::new(f64::from(x), f64::from(y)))).collect();
        let bbox = if mapped.len() == 4 {
            let fold = |f: fn(f64, f64) -> f64, init: f64, sel: fn(&Point2<f64>) -> f64| mapped.iter().map(sel).fold(init, f);
            BoxXyxy {
                x1: fold(f64::min, f64::MAX, |p| p.x).clamp(0.0, w) as f32,
                y1: fold(f64::min, f64::MAX, |p| p.y).clamp(0.0, hh) as f32,
                x2: fold(f64::max, f64::MIN, |p| p.x).clamp(0.0, w) as f32,
                y2: fold(f64::max, f64::MIN, |p| p.y).clamp(0.0, hh) as f32,
            }
        } else {
            BoxXyxy::default()
        };
        let ratio = if b.area() > 0.0 { f64::from(bbox.area()) / f64::from(b.area()) } else { 0.0 };
        Self { id: self.id, bbox, area: self.area * ratio, iscrowd: self.iscrowd, keypoints }
    }
}

/// One image with its annotated persons.
#[derive(Debug, Clone, PartialEq)]
pub struct GtImage {
    /// Image id.
    pub id: u64,
    /// File name, relative to the images folder.
    pub file_name: String,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Persons (category 1).
    pub persons: Vec<GtPerson>,
}

/// Parses a COCO keypoint annotation file; only category 1 (person) is kept.
pub fn parse_coco(text: &str) -> Result<Vec<GtImage>, CocoError> {
    let raw: RawFile = serde_json::from_str(text).map_err(|e| CocoError::Json(e.to_string()))?;
    let mut images: BTreeMap<u64, GtImage> = raw
        .images
        .into_iter()
        .map(|i| (i.id, GtImage { id: i.id, file_name: i.file_name, width: i.width, height: i.height, persons: Vec::new() }))
        .collect();
    for a in raw.annotations {
        if a.category_id != 1 {
            continue;
        }
        let bad = |reason: String| CocoError::Annotation { id: a.id, reason };
        if a.bbox.len() != 4 || a.bbox.iter().any(|v| !v.is_finite()) {
            return Err(bad("bbox must be 4 finite numbers [x, y, w, h]".into()));
        }
        if !a.keypoints.is_empty() && a.keypoints.len() != 3 * NUM_KEYPOINTS {
            return Err(bad(format!("{} keypoint values, expected {}", a.keypoints.len(), 3 * NUM_KEYPOINTS)));
        }
        if a.keypoints.iter().any(|v| !v.is_finite()) || !a.area.is_finite() {
            return Err(bad("non-finite keypoint or area".into()));
        }
        let mut keypoints = [GtKeypoint::default(); NUM_KEYPOINTS];
        for (k, c) in keypoints.iter_mut().zip(a.keypoints.chunks_exact(3)) {
            *k = GtKeypoint { x: c[0], y: c[1], v: c[2].clamp(0.0, 2.0) as u8 };
        }
        let bbox =
            BoxXyxy { x1: a.bbox[0] as f32, y1: a.bbox[1] as f32, x2: (a.bbox[0] + a.bbox[2]) as f32, y2: (a.bbox[1] + a.bbox[3]) as f32 };
        let image = images.get_mut(&a.image_id).ok_or_else(|| bad(format!("unknown image id {}", a.image_id)))?;
        let area = if a.area > 0.0 { a.area } else { a.bbox[2] * a.bbox[3] };
        image.persons.push(GtPerson { id: a.id, bbox, area, iscrowd: a.iscrowd != 0, keypoints });
    }
    Ok(images.into_values().collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const ONE: &str = r#"{"images":[{"id":1,"file_name":"a.jpg","width":100,"height":80}],
        "annotations":[{"id":7,"image_id":1,"category_id":1,"bbox":[10,10,20,40],"area":500,"iscrowd":0,
        "keypoints":[15,12,2, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 25,48,1]}]}"#;

    #[test]
    fn parses_and_warps() {
        let imgs = parse_coco(ONE).unwrap();
        assert_eq!(imgs.len(), 1);
        let p = &imgs[0].persons[0];
        assert_eq!(p.labelled_keypoints(), 2);
        assert_eq!(p.bbox, BoxXyxy { x1: 10.0, y1: 10.0, x2: 30.0, y2: 50.0 });
        // A 2× scale doubles coordinates and quadruples the area.
        let h = Homography::new(nalgebra::Matrix3::new(2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0)).unwrap();
        let w = p.warped(&h, 200, 160);
        assert_eq!(w.keypoints[0].x, 30.0);
        assert!((w.area - 2000.0).abs() < 1e-6);
        // Keypoints leaving the image are unlabelled.
        let w = p.warped(&h, 40, 40);
        assert_eq!(w.labelled_keypoints(), 1);
    }

    #[test]
    fn rejects_bad_annotations() {
        assert!(parse_coco("{").is_err());
        let short = ONE.replace("\"keypoints\":[15,12,2,", "\"keypoints\":[");
        assert!(matches!(parse_coco(&short), Err(CocoError::Annotation { id: 7, .. })));
        let unknown = ONE.replace("\"image_id\":1", "\"image_id\":9");
        assert!(parse_coco(&unknown).is_err());
    }

    proptest! {
        #[test]
        fn parser_never_panics(s in "\\PC{0,300}") {
            let _ = parse_coco(&s);
        }
    }
}
