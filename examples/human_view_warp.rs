//! The paper's correction on one photo: the robot camera's frame warped to a virtual camera 1.5 m
//! high, for five person-plane distances, written as PNGs (no model needed).
//!
//! `cargo run --example human_view_warp -- [IMAGE] [OUT_DIR]` (defaults: assets/images/bus.jpg, out/human-view)
#![allow(clippy::print_stdout)]

use std::path::PathBuf;

use omobot::core::{ViewpointConfig, sample_views_for_image};
use omobot::vision::{load_rgb, save_png, warp_image};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let image = PathBuf::from(args.next().unwrap_or_else(|| "assets/images/bus.jpg".into()));
    let out = PathBuf::from(args.next().unwrap_or_else(|| "out/human-view".into()));
    let photo = load_rgb(&image)?;
    // No calibration given: the Omobot camera's field of view, principal point at the centre.
    let views = sample_views_for_image(None, photo.width(), photo.height(), &ViewpointConfig::default(), 1.0, 4.0, 5)?;
    for (k, view) in views.iter().enumerate() {
        let path = out.join(format!("view-{k}-{:.2}m.png", view.distance_m));
        save_png(&warp_image(&photo, &view.homography), &path)?;
        println!("plane at {:.2} m, virtual pitch {:.1}° → {}", view.distance_m, view.pitch_rad.to_degrees(), path.display());
    }
    Ok(())
}
