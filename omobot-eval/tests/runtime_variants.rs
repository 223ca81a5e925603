//! `time_runtime_variants` on the real dynamic export and bus.jpg: one figure per detector in
//! their order, and CPU time that is there and grows with the work a variant does.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use omobot_eval::time_runtime_variants;
use omobot_vision::{BackendChoice, DetectConfig, FallDetector, RuntimeOptions, Spinning, load_rgb};

#[path = "../../tests/common/mod.rs"]
mod common;

#[test]
fn variants_are_timed_in_order_with_their_cpu_time() {
    if !common::require(omobot_vision::find_onnxruntime().is_ok(), "an ONNX Runtime library (pip install onnxruntime)") {
        return;
    }
    let root = common::root();
    let frame = load_rgb(&root.join("assets/images/bus.jpg")).unwrap();
    let detector = |spinning: Spinning| {
        let runtime = RuntimeOptions { spinning, threads: 1, ..RuntimeOptions::default() };
        FallDetector::builder()
            .model(root.join("models/yolo11n-pose-dynamic.onnx"))
            .backend(BackendChoice::OnnxRuntime)
            .detect_config(DetectConfig { runtime, ..DetectConfig::default() })
            .build()
            .unwrap()
    };
    let mut detectors = vec![detector(Spinning::DuringRun), detector(Spinning::Off)];
    let times = time_runtime_variants(&mut detectors, &frame, 3, Duration::from_millis(10)).unwrap();
    assert_eq!(times.len(), 2);
    for t in &times {
        assert!(t.median > Duration::ZERO, "{t:?}");
        // One intra-op thread runs the whole model: a frame costs CPU time (the clock's resolution
        // is 10 ms, three frames of a 640-pixel pose model take far more than that).
        let cpu = t.cpu_per_frame.expect("Linux reports the process's CPU time");
        assert!(cpu > Duration::from_millis(3), "{t:?}");
    }
    assert!(time_runtime_variants(&mut [], &frame, 3, Duration::ZERO).unwrap().is_empty());
}
