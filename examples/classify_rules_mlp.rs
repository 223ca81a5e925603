//! The two fall classifiers on the same persons: the paper's keypoint rules and the committed
//! 34-20-20-2 MLP (compiled in, so no file is needed). The persons are the reference detections of
//! `tests/fixtures/reference_detections.json`, so no pose model is needed either.
//!
//! `cargo run --example classify_rules_mlp`
#![allow(clippy::print_stdout)]

use omobot::core::{BoxXyxy, Keypoint, NUM_KEYPOINTS, Person};
use omobot::vision::{EMBEDDED_MLP_JSON, FallClassifier, FallMlp, FallRules};

#[derive(serde::Deserialize)]
struct Fixture {
    images: Vec<FixtureImage>,
}

#[derive(serde::Deserialize)]
struct FixtureImage {
    image: String,
    persons: Vec<FixturePerson>,
}

#[derive(serde::Deserialize)]
struct FixturePerson {
    box_xyxy: [f32; 4],
    score: f32,
    keypoints: Vec<[f32; 3]>,
}

fn person(p: &FixturePerson) -> Person {
    let mut keypoints = [Keypoint::default(); NUM_KEYPOINTS];
    for (k, [x, y, score]) in keypoints.iter_mut().zip(&p.keypoints) {
        *k = Keypoint { x: *x, y: *y, score: *score };
    }
    let [x1, y1, x2, y2] = p.box_xyxy;
    Person { bbox: BoxXyxy { x1, y1, x2, y2 }, score: p.score, keypoints }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string("tests/fixtures/reference_detections.json")?;
    let fixture: Fixture = serde_json::from_str(&text)?;
    let rules = FallRules::default();
    let mlp = FallMlp::from_json(EMBEDDED_MLP_JSON)?;
    for image in &fixture.images {
        for p in image.persons.iter().map(person) {
            println!(
                "{} person {:.3}: rules {:?}, MLP {:?} (p(fall) = {:.2})",
                image.image,
                p.score,
                rules.classify(&p),
                mlp.classify(&p),
                mlp.fall_probability(&p)
            );
        }
    }
    Ok(())
}
