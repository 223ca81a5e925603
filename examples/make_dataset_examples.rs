//! Writes the tiny example datasets of `datasets/examples/` (run from the checkout root:
//! `cargo run --example make_dataset_examples`). The images are drawn here, stick figures on a
//! plain background, so nothing third-party is copied: upright figures for "not fall", lying ones
//! for "fall". They document the three layouts `omobot eval-falls` reads and feed its tests.

use std::fs;
use std::path::Path;

use image::{Rgb, RgbImage};

/// Draws a thick line by stamping discs along it.
fn line(img: &mut RgbImage, (x0, y0): (f32, f32), (x1, y1): (f32, f32), colour: Rgb<u8>) {
    let steps = ((x1 - x0).hypot(y1 - y0) * 2.0).ceil().max(1.0) as usize;
    for i in 0..=steps {
        let t = i as f32 / steps as f32;
        let (cx, cy) = (x0 + (x1 - x0) * t, y0 + (y1 - y0) * t);
        for dy in -2i32..=2 {
            for dx in -2i32..=2 {
                let (x, y) = (cx as i32 + dx, cy as i32 + dy);
                if dx * dx + dy * dy <= 4 && x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
                    img.put_pixel(x as u32, y as u32, colour);
                }
            }
        }
    }
}

/// A stick figure at (x, y) = head centre, `lying` along x or upright along y; returns its YOLO box.
fn figure(img: &mut RgbImage, x: f32, y: f32, lying: bool) -> [f32; 4] {
    let c = Rgb([40, 40, 60]);
    let (w, h) = (img.width() as f32, img.height() as f32);
    // Points in "body" coordinates: u along the body (head → feet), v across.
    let map = |u: f32, v: f32| if lying { (x + u, y + v) } else { (x + v, y + u) };
    let bones = [
        ((0.0, 0.0), (8.0, 0.0)),
        ((8.0, 0.0), (30.0, 0.0)),
        ((10.0, 0.0), (20.0, -8.0)),
        ((10.0, 0.0), (20.0, 8.0)),
        ((30.0, 0.0), (46.0, -6.0)),
        ((30.0, 0.0), (46.0, 6.0)),
    ];
    for (a, b) in bones {
        line(img, map(a.0, a.1), map(b.0, b.1), c);
    }
    let (x0, y0) = map(-4.0, -9.0);
    let (x1, y1) = map(48.0, 9.0);
    let (bx0, bx1, by0, by1) = (x0.min(x1), x0.max(x1), y0.min(y1), y0.max(y1));
    [(bx0 + bx1) / 2.0 / w, (by0 + by1) / 2.0 / h, (bx1 - bx0) / w, (by1 - by0) / h]
}

fn picture(lying: bool, shift: f32) -> (RgbImage, [f32; 4]) {
    let mut img = RgbImage::from_pixel(96, 72, Rgb([225, 220, 205]));
    let b = if lying { figure(&mut img, 20.0 + shift, 50.0, true) } else { figure(&mut img, 40.0 + shift, 12.0, false) };
    (img, b)
}

fn save(img: &RgbImage, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(d) = path.parent() {
        fs::create_dir_all(d)?;
    }
    img.save(path)?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new("datasets/examples");
    // Folders: a sub-folder of a class folder is a group (recording sequence).
    for (i, (class, lying)) in [("fall", true), ("fall", true), ("not-fall", false), ("not-fall", false)].iter().enumerate() {
        let (img, _) = picture(*lying, i as f32 * 4.0);
        save(&img, &root.join(format!("folders/{class}/seq{}/{class}{i}.png", i % 2)))?;
    }
    // YOLO: images/ + labels/, the label from the file name (class 0 = fall, 1 = walking).
    for (i, lying) in [true, false, true, false].iter().enumerate() {
        let (img, b) = picture(*lying, i as f32 * 3.0);
        let stem = if *lying { format!("fall{i:03}") } else { format!("not fallen{i:03}") };
        save(&img, &root.join(format!("yolo/images/{stem}.png")))?;
        let class = if *lying { 0 } else { 1 };
        fs::create_dir_all(root.join("yolo/labels"))?;
        fs::write(root.join(format!("yolo/labels/{stem}.txt")), format!("{class} {:.6} {:.6} {:.6} {:.6}\n", b[0], b[1], b[2], b[3]))?;
    }
    // CSV manifest: image, label, group, and optional YOLO boxes.
    let mut csv = String::from("image,label,group,label_file\n");
    for (i, lying) in [true, false, false].iter().enumerate() {
        let (img, b) = picture(*lying, i as f32 * 5.0);
        save(&img, &root.join(format!("csv/img/{i}.png")))?;
        fs::create_dir_all(root.join("csv/boxes"))?;
        let class = if *lying { 0 } else { 2 };
        fs::write(root.join(format!("csv/boxes/{i}.txt")), format!("{class} {:.6} {:.6} {:.6} {:.6}\n", b[0], b[1], b[2], b[3]))?;
        csv += &format!("img/{i}.png,{},cam{},boxes/{i}.txt\n", if *lying { "fall" } else { "not-fall" }, i % 2);
    }
    fs::write(root.join("csv/manifest.csv"), csv)?;
    Ok(())
}
