//! Detects persons in one image and prints each one's verdict under the paper's rules.
//!
//! `cargo run --release --example detect_one -- assets/images/bus.jpg`
#![allow(clippy::print_stdout)]

use omobot::vision::{BackendChoice, DetectConfig, FallRules, PoseEstimator, load_rgb};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or_else(|| "assets/images/bus.jpg".into());
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/yolo11n-pose-dynamic.onnx");
    let mut estimator = PoseEstimator::load(&model, BackendChoice::Auto, DetectConfig::default())?;
    let image = load_rgb(std::path::Path::new(&path))?;
    let rules = FallRules::default();
    for person in estimator.detect(&image)? {
        let d = rules.decide(&person);
        println!(
            "score {:.3} box {:?} verdict {:?} (left {:?}, right {:?})",
            person.score,
            person.bbox.to_array(),
            d.verdict,
            d.left,
            d.right
        );
    }
    Ok(())
}
