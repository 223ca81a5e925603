//! Drawing detections: boxes coloured by verdict, the COCO skeleton, and FALL / OK labels.

use std::path::Path;

use ab_glyph::{FontRef, PxScale};
use image::{Rgb, RgbImage};
use imageproc::drawing::{
    draw_filled_circle_mut, draw_filled_rect_mut, draw_hollow_rect_mut, draw_line_segment_mut, draw_text_mut, text_size,
};
use imageproc::rect::Rect;
use omobot_core::{Person, SKELETON};

use crate::error::VisionError;
use crate::fall::Verdict;

/// The label font (DejaVu Sans Bold), for other crates that draw text too.
pub static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans-Bold.ttf");

const RED: Rgb<u8> = Rgb([230, 30, 30]);
const GREEN: Rgb<u8> = Rgb([30, 190, 60]);
const GREY: Rgb<u8> = Rgb([160, 160, 160]);
const LIMB: Rgb<u8> = Rgb([255, 170, 0]);
const JOINT: Rgb<u8> = Rgb([40, 120, 255]);
const WHITE: Rgb<u8> = Rgb([255, 255, 255]);

/// Keypoints below this score are not drawn.
const DRAW_KEYPOINT_SCORE: f32 = 0.5;

fn colour(v: Verdict) -> Rgb<u8> {
    match v {
        Verdict::Fallen => RED,
        Verdict::NotFallen => GREEN,
        Verdict::NotJudged => GREY,
    }
}

fn label(v: Verdict, score: f32) -> String {
    match v {
        Verdict::Fallen => format!("FALL {score:.2}"),
        Verdict::NotFallen => format!("OK {score:.2}"),
        Verdict::NotJudged => format!("? {score:.2}"),
    }
}

fn thick_line(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), thickness: i32, colour: Rgb<u8>) {
    let half = thickness / 2;
    for d in -half..=half {
        let d = d as f32;
        draw_line_segment_mut(img, (a.0 + d, a.1), (b.0 + d, b.1), colour);
        draw_line_segment_mut(img, (a.0, a.1 + d), (b.0, b.1 + d), colour);
    }
}

/// Returns a copy of `image` with each person drawn: its box in red (fallen), green (not fallen)
/// or grey (not judged), the skeleton of confident keypoints, and a `FALL 0.88` / `OK 0.88` label.
/// `verdicts[i]` belongs to `persons[i]`; missing verdicts draw as not judged.
pub fn annotate(image: &RgbImage, persons: &[Person], verdicts: &[Verdict]) -> RgbImage {
    let mut out = image.clone();
    let (w, h) = out.dimensions();
    if w == 0 || h == 0 {
        return out;
    }
    let unit = (w.max(h) as f32 / 640.0).max(1.0);
    let thickness = (2.0 * unit).round() as i32;
    let font = FontRef::try_from_slice(FONT_BYTES).ok();
    let scale = PxScale::from(14.0 * unit);
    for (i, p) in persons.iter().enumerate() {
        let v = verdicts.get(i).copied().unwrap_or(Verdict::NotJudged);
        let c = colour(v);
        for &(a, b) in SKELETON.iter() {
            let (ka, kb) = (p.keypoints[a], p.keypoints[b]);
            if ka.score >= DRAW_KEYPOINT_SCORE && kb.score >= DRAW_KEYPOINT_SCORE {
                thick_line(&mut out, (ka.x, ka.y), (kb.x, kb.y), thickness, LIMB);
            }
        }
        for kp in p.keypoints.iter().filter(|k| k.score >= DRAW_KEYPOINT_SCORE) {
            draw_filled_circle_mut(&mut out, (kp.x as i32, kp.y as i32), (2.5 * unit) as i32, JOINT);
        }
        let x1 = p.bbox.x1.floor() as i32;
        let y1 = p.bbox.y1.floor() as i32;
        let bw = p.bbox.width().round().max(1.0) as u32;
        let bh = p.bbox.height().round().max(1.0) as u32;
        for t in 0..thickness.max(1) {
            let tw = bw.saturating_sub(2 * t as u32).max(1);
            let th = bh.saturating_sub(2 * t as u32).max(1);
            draw_hollow_rect_mut(&mut out, Rect::at(x1 + t, y1 + t).of_size(tw, th), c);
        }
        if let Some(font) = &font {
            let text = label(v, p.score);
            let (tw, th) = text_size(scale, font, &text);
            let pad = (3.0 * unit) as i32;
            let ty = if y1 - th as i32 - 2 * pad >= 0 { y1 - th as i32 - 2 * pad } else { y1 };
            draw_filled_rect_mut(&mut out, Rect::at(x1, ty).of_size(tw + 2 * pad as u32, th + 2 * pad as u32), c);
            draw_text_mut(&mut out, WHITE, x1 + pad, ty + pad, scale, font, &text);
        }
    }
    out
}

/// An image encoded as PNG in memory (an alert's picture, a published frame).
pub fn png_bytes(image: &RgbImage) -> Result<Vec<u8>, image::ImageError> {
    let mut png = Vec::new();
    image.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    Ok(png)
}

/// Writes an image as PNG, creating parent folders; the file appears whole or not at all.
pub fn save_png(image: &RgbImage, path: &Path) -> Result<(), VisionError> {
    let err = |source: crate::error::Cause| VisionError::ImageWrite { path: path.to_path_buf(), source };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| err(std::sync::Arc::new(e)))?;
    }
    let png = png_bytes(image).map_err(|e| err(std::sync::Arc::new(e)))?;
    omobot_core::write_whole(path, &png).map_err(|e| err(std::sync::Arc::new(e)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use omobot_core::{BoxXyxy, Keypoint};

    #[test]
    fn draws_red_box_for_a_fall_and_green_for_ok() {
        let img = RgbImage::from_pixel(200, 200, Rgb([0, 0, 0]));
        let kp = [Keypoint::default(); 17];
        let fallen = Person { bbox: BoxXyxy { x1: 10.0, y1: 50.0, x2: 90.0, y2: 90.0 }, score: 0.9, keypoints: kp };
        let ok = Person { bbox: BoxXyxy { x1: 120.0, y1: 60.0, x2: 180.0, y2: 190.0 }, score: 0.8, keypoints: kp };
        let out = annotate(&img, &[fallen, ok], &[Verdict::Fallen, Verdict::NotFallen]);
        assert_eq!(*out.get_pixel(10, 70), RED);
        assert_eq!(*out.get_pixel(120, 150), GREEN);
        // The label above the fallen box is drawn (white text on red).
        let label_pixels = (10..80).flat_map(|x| (30..50).map(move |y| (x, y))).filter(|&(x, y)| *out.get_pixel(x, y) == WHITE).count();
        assert!(label_pixels > 10);
    }

    #[test]
    fn font_parses() {
        assert!(FontRef::try_from_slice(FONT_BYTES).is_ok());
    }
}
