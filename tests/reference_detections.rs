//! The pose pipeline against reference detections on the two committed photos: the same number of
//! persons, scores within 0.01 and boxes within 2 px, for ONNX Runtime and tract, for the static
//! export (square 640×640 letterbox) and the dynamic one (Ultralytics' rect letterbox: 480×640 for
//! bus.jpg, 640×384 for zidane.jpg), each against its own fixture and Ultralytics' printed scores.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use omobot::vision::{BackendChoice, DetectConfig, PoseEstimator, RuntimeOptions, Spinning, load_rgb};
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

/// Scores Ultralytics 8.4.190's predictor printed for these photos with the static export
/// (models/MANIFEST of the shared folder).
const ULTRALYTICS_SCORES_STATIC: [(&str, &[f32]); 2] = [("bus.jpg", &[0.882, 0.881, 0.880, 0.448]), ("zidane.jpg", &[0.895, 0.847])];

/// Scores the same predictor gives with the dynamic export (rect letterbox; `omobot bench
/// --vs-ultralytics` prints them too).
const ULTRALYTICS_SCORES_DYNAMIC: [(&str, &[f32]); 2] = [("bus.jpg", &[0.887, 0.881, 0.878, 0.458]), ("zidane.jpg", &[0.891, 0.840])];

fn check(backend: BackendChoice, model: &str) {
    let root = common::root();
    let (fixture, printed_scores) = if model.contains("dynamic") {
        ("tests/fixtures/reference_detections_dynamic.json", &ULTRALYTICS_SCORES_DYNAMIC)
    } else {
        ("tests/fixtures/reference_detections.json", &ULTRALYTICS_SCORES_STATIC)
    };
    let reference: Reference = serde_json::from_str(&std::fs::read_to_string(root.join(fixture)).unwrap()).unwrap();
    let mut est = PoseEstimator::load(&root.join("models").join(model), backend, DetectConfig::default()).unwrap();
    for r in &reference.images {
        let img = load_rgb(&root.join("assets/images").join(&r.image)).unwrap();
        let got = est.detect(&img).unwrap();
        assert_eq!(got.len(), r.persons.len(), "{}: person count", r.image);
        let printed = printed_scores.iter().find(|(n, _)| *n == r.image).unwrap().1;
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

/// The dynamic export is fed Ultralytics' rect input, not the 640×640 square.
#[test]
fn the_dynamic_export_gets_the_rect_input() {
    if !ort_available() {
        return;
    }
    let root = common::root();
    let est =
        PoseEstimator::load(&root.join("models/yolo11n-pose-dynamic.onnx"), BackendChoice::OnnxRuntime, DetectConfig::default()).unwrap();
    let g = est.geometry(810, 1080, 640);
    assert_eq!((g.input_width, g.input_height), (480, 640));
    let g = est.geometry(1280, 720, 640);
    assert_eq!((g.input_width, g.input_height), (640, 384));
    let square = PoseEstimator::load(&root.join("models/yolo11n-pose.onnx"), BackendChoice::OnnxRuntime, DetectConfig::default()).unwrap();
    let g = square.geometry(1280, 720, 640);
    assert_eq!((g.input_width, g.input_height), (640, 640));
}

/// Every ONNX Runtime spinning mode loads (its session config entries are accepted) and gives the
/// default mode's detections exactly: spinning changes when threads wait, never what they compute.
#[test]
fn every_spinning_mode_gives_the_same_detections() {
    if !ort_available() {
        return;
    }
    let root = common::root();
    let img = load_rgb(&root.join("assets/images/bus.jpg")).unwrap();
    let model = root.join("models/yolo11n-pose-dynamic.onnx");
    let detect = |spinning: Spinning| {
        let config = DetectConfig { runtime: RuntimeOptions { spinning, ..Default::default() }, ..DetectConfig::default() };
        PoseEstimator::load(&model, BackendChoice::OnnxRuntime, config).unwrap().detect(&img).unwrap()
    };
    assert_eq!(RuntimeOptions::default().spinning, Spinning::DuringRun);
    let reference = detect(Spinning::DuringRun);
    assert_eq!(reference.len(), 4, "bus.jpg has four persons");
    for spinning in [Spinning::Off, Spinning::Always] {
        let got = detect(spinning);
        assert_eq!(got.len(), reference.len(), "{spinning:?}");
        for (g, r) in got.iter().zip(&reference) {
            let boxes_agree = g.bbox.to_array().iter().zip(r.bbox.to_array()).all(|(a, b)| (a - b).abs() < 0.01);
            assert!((g.score - r.score).abs() < 1e-4 && boxes_agree, "{spinning:?}: {g:?} vs {r:?}");
        }
    }
}
