//! The pose pipeline against reference detections on the two committed photos: the same number of
//! persons, scores within 0.01 and boxes within 2 px, for ONNX Runtime and tract, for the static and
//! the dynamic export.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use omobot::vision::{BackendChoice, DetectConfig, PoseEstimator, load_rgb};
use serde::Deserialize;

#[derive(Deserialize)]
struct RefPerson {
    box_xyxy: [f32; 4],
    score: f32,
}

#[derive(Deserialize)]
struct RefImage {
    image: String,
    persons: Vec<RefPerson>,
}

#[derive(Deserialize)]
struct Reference {
    images: Vec<RefImage>,
}

/// Scores Ultralytics printed for these photos (models/MANIFEST of the shared folder).
const ULTRALYTICS_SCORES: [(&str, &[f32]); 2] = [("bus.jpg", &[0.882, 0.881, 0.880, 0.448]), ("zidane.jpg", &[0.895, 0.847])];

fn check(backend: BackendChoice, model: &str) {
    let root = common::root();
    let reference: Reference =
        serde_json::from_str(&std::fs::read_to_string(root.join("tests/fixtures/reference_detections.json")).unwrap()).unwrap();
    let mut est = PoseEstimator::load(&root.join("models").join(model), backend, DetectConfig::default()).unwrap();
    for r in &reference.images {
        let img = load_rgb(&root.join("assets/images").join(&r.image)).unwrap();
        let got = est.detect(&img).unwrap();
        assert_eq!(got.len(), r.persons.len(), "{}: person count", r.image);
        let printed = ULTRALYTICS_SCORES.iter().find(|(n, _)| *n == r.image).unwrap().1;
        for ((g, want), printed) in got.iter().zip(&r.persons).zip(printed) {
            assert!((g.score - want.score).abs() <= 0.01, "{}: score {} vs {}", r.image, g.score, want.score);
            assert!((g.score - printed).abs() <= 0.01, "{}: score {} vs Ultralytics {}", r.image, g.score, printed);
            for (a, b) in g.bbox.to_array().iter().zip(&want.box_xyxy) {
                assert!((a - b).abs() <= 2.0, "{}: box {:?} vs {:?}", r.image, g.bbox, want.box_xyxy);
            }
        }
    }
}

fn ort_available() -> bool {
    common::require(omobot::vision::find_onnxruntime().is_ok(), "an ONNX Runtime library (pip install onnxruntime)")
}

#[test]
fn onnxruntime_static_model_matches_reference() {
    if ort_available() {
        check(BackendChoice::OnnxRuntime, "yolo11n-pose.onnx");
    }
}

#[test]
fn onnxruntime_dynamic_model_matches_reference() {
    if ort_available() {
        check(BackendChoice::OnnxRuntime, "yolo11n-pose-dynamic.onnx");
    }
}

#[cfg(feature = "tract")]
#[test]
fn tract_static_model_matches_reference() {
    check(BackendChoice::Tract, "yolo11n-pose.onnx");
}

#[cfg(feature = "tract")]
#[test]
fn tract_dynamic_model_matches_reference() {
    check(BackendChoice::Tract, "yolo11n-pose-dynamic.onnx");
}
