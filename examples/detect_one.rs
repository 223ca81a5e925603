//! Detects persons in one image with the one-call fall detector and prints each one's verdict
//! (the default model is found the way the `omobot` binary finds it).
//!
//! `cargo run --release --example detect_one -- assets/images/bus.jpg`
#![allow(clippy::print_stdout)]

use omobot::vision::{FallDetector, HumanView, ViewPolicy, load_rgb};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or_else(|| "assets/images/bus.jpg".into());
    let mut detector = FallDetector::builder().view(ViewPolicy::Human(HumanView::default())).build()?;
    let image = load_rgb(std::path::Path::new(&path))?;
    let found = detector.detect(&image, None)?;
    for (person, verdict) in found.persons.iter().zip(&found.verdicts) {
        println!("score {:.3} box {:?} verdict {verdict:?}", person.score, person.bbox.to_array());
    }
    if let Some(view) = found.view {
        println!("chosen view: plane at {:.2} m, pitch {:.1}°", view.distance_m, view.pitch_rad.to_degrees());
    }
    Ok(())
}
