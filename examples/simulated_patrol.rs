//! One simulated patrol round of the built-in home: the robot leaves its dock, visits the living
//! room, bedroom and kitchen, looks for the resident, and returns. With the pose model in
//! `models/` (and ONNX Runtime or the `tract` feature) the real fall detector reads the frames;
//! without it the robot patrols blind and reports the person as not found.
//!
//! `cargo run --release --example simulated_patrol`
#![allow(clippy::print_stdout)]

use std::path::Path;

use omobot::patrol::{ImageBank, MissionConfig, Patrol, SimBackend, SimConfig, World};
use omobot::vision::FallDetector;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let world = World::builtin_home();
    let start = world.landmarks.dock.map(|q| q.pose()).ok_or("the built-in home has a dock")?;
    let (map, landmarks, order) = (world.map.clone(), world.landmarks.clone(), world.landmarks.order());
    let photos = ImageBank { upright: vec![Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/images/bus.jpg")], fallen: Vec::new() };
    let sim = SimBackend::new(world, photos, SimConfig::omobot(7, start, 0.9)?)?;
    let mut patrol = Patrol::new(sim, map, landmarks, MissionConfig::default(), start);
    // The library's default detector: the robot's own view, the posture MLP, the rotation fallback.
    // (`omobot patrol` searches the human view; with this seed that search judges the half-visible
    // man at bus.jpg's right edge fallen at a 2.3 m plane, a false alarm left open in the notes.)
    match FallDetector::builder().build() {
        Ok(detector) => patrol = patrol.with_perception(detector),
        Err(e) => println!("no fall detector ({e}); patrolling blind"),
    }
    let report = patrol.run_round(&order)?;
    for (t, event) in &report.events {
        println!("{t:>7.1} s  {event}");
    }
    println!(
        "outcome: {} after {:.0} s simulated, {:.1} m driven, {} frame(s) read, {} collision(s)",
        report.outcome.name(),
        report.ended_s - report.started_s,
        report.distance_m,
        report.frames.len(),
        patrol.backend().collisions
    );
    Ok(())
}
