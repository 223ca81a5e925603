//! Fuzzing of the detector's inputs (issue #13): image bytes (`decode_rgb`, what `load_rgb` and
//! the patrol's camera frames go through) and the LiDAR scan JSON (`LaserScan` via serde_json, then
//! `range_bounds_in_fov`, which bounds the human view's distances). Each gets arbitrary input and
//! mutations of a valid one — no panic, every error has a message — and its round trip.
//!
//! Images stay small (64 × 48 samples, inputs up to 64 KiB) so that each case is cheap.
//! Cases per property: `PROPTEST_CASES` (default small); `scripts/fuzz.sh MINUTES` runs long.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

#[path = "../../tests/common/mod.rs"]
mod common;
#[path = "../../tests/common/fuzz.rs"]
mod fuzz;

use std::sync::OnceLock;

use image::{ImageFormat, RgbImage};
use omobot_core::{LaserScan, range_bounds_in_fov};
use omobot_vision::{MAX_IMAGE_PIXELS, decode_rgb};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

const DEFAULT_CASES: u32 = 256;

// ---------------------------------------------------------------- image bytes

fn encode(img: &image::DynamicImage, format: ImageFormat) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, format).unwrap();
    out.into_inner()
}

/// 64 × 48 samples: a photo (the committed `bus.jpg`, shrunk) as JPEG and PNG, a synthetic
/// gradient as JPEG, and a grey PNG.
fn image_samples() -> &'static [Vec<u8>] {
    static SAMPLES: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    SAMPLES.get_or_init(|| {
        let bus = omobot_vision::load_rgb(&common::root().join("assets/images/bus.jpg")).unwrap();
        let photo = image::DynamicImage::ImageRgb8(image::imageops::resize(&bus, 64, 48, image::imageops::FilterType::Triangle));
        let gradient = image::DynamicImage::ImageRgb8(RgbImage::from_fn(64, 48, |x, y| {
            image::Rgb([(x * 4) as u8, (y * 5) as u8, ((x ^ y) * 8) as u8])
        }));
        let grey = image::DynamicImage::ImageLuma8(photo.to_luma8());
        vec![
            encode(&photo, ImageFormat::Jpeg),
            encode(&photo, ImageFormat::Png),
            encode(&gradient, ImageFormat::Jpeg),
            encode(&grey, ImageFormat::Png),
        ]
    })
}

fn check_decode(bytes: &[u8]) -> Result<Option<RgbImage>, TestCaseError> {
    let img = fuzz::parse("decode_rgb", || decode_rgb(bytes))?;
    if let Some(img) = &img {
        let (w, h) = img.dimensions();
        prop_assert!(w > 0 && h > 0 && u64::from(w) * u64::from(h) <= MAX_IMAGE_PIXELS, "{}x{}", w, h);
        prop_assert_eq!(img.as_raw().len(), w as usize * h as usize * 3);
    }
    Ok(img)
}

proptest! {
    #![proptest_config(fuzz::config(DEFAULT_CASES))]

    #[test]
    fn image_arbitrary(bytes in prop_oneof![
        fuzz::bytes(4096),
        // Arbitrary data behind a JPEG or PNG signature, so that the decoders themselves are reached.
        (any::<bool>(), fuzz::bytes(4096)).prop_map(|(jpeg, data)| {
            let magic: &[u8] = if jpeg { b"\xff\xd8\xff" } else { b"\x89PNG\r\n\x1a\n" };
            [magic, &data].concat()
        }),
    ]) {
        check_decode(&bytes)?;
    }

    #[test]
    fn image_mutated(bytes in fuzz::mutated(image_samples().to_vec())) {
        check_decode(&bytes)?;
    }

    /// PNG is lossless: any small image comes back pixel for pixel; a JPEG keeps its size.
    #[test]
    fn image_round_trip(
        (w, h, pixels) in (1u32..64, 1u32..48).prop_flat_map(|(w, h)| (Just(w), Just(h), proptest::collection::vec(any::<u8>(), (w * h * 3) as usize))),
    ) {
        let img = RgbImage::from_raw(w, h, pixels).unwrap();
        let dynamic = image::DynamicImage::ImageRgb8(img.clone());
        prop_assert_eq!(check_decode(&encode(&dynamic, ImageFormat::Png))?, Some(img));
        let jpeg = check_decode(&encode(&dynamic, ImageFormat::Jpeg))?;
        prop_assert_eq!(jpeg.map(|j| j.dimensions()), Some((w, h)));
    }
}

// ---------------------------------------------------------------- LiDAR scan JSON

/// A 360-beam LD19-like scan: a room with a doorway, no returns (0 and 40 m) in places.
fn scan_json() -> String {
    let ranges: Vec<String> = (0..360)
        .map(|i| match i {
            0..=9 => "0.0".to_owned(),
            80..=95 => "40.0".to_owned(),
            _ => format!("{:.3}", 2.0 + f64::from(i % 90) * 0.013),
        })
        .collect();
    format!(
        "{{\"angle_min_rad\": -3.141592653589793, \"angle_increment_rad\": 0.017453292519943295, \"ranges_m\": [{}], \"range_min_m\": 0.02, \"range_max_m\": 12.0}}\n",
        ranges.join(", ")
    )
}

const SMALL_SCAN: &str = r#"{"angle_min_rad": -0.5, "angle_increment_rad": 0.25, "ranges_m": [1.5, 2.0, 0.01, 13, 3.25], "range_min_m": 0.02, "range_max_m": 12}"#;

fn check_scan(text: &str, views: &[(f64, f64)]) -> Result<Option<LaserScan>, TestCaseError> {
    let scan = fuzz::parse("serde_json::from_str::<LaserScan>", || serde_json::from_str::<LaserScan>(text))?;
    if let Some(scan) = &scan {
        for &(yaw, hfov) in views {
            let b = fuzz::no_panic("range_bounds_in_fov", || range_bounds_in_fov(scan, yaw, hfov))?;
            if let Some(b) = b {
                prop_assert!(b.count > 0 && b.count <= scan.ranges_m.len(), "{:?}", b);
                prop_assert!(b.min_m.is_finite() && b.max_m.is_finite() && b.min_m <= b.max_m, "{:?}", b);
                prop_assert!(b.min_m >= scan.range_min_m && b.max_m <= scan.range_max_m, "{:?} outside the scan's limits", b);
            }
        }
    }
    Ok(scan)
}

/// Camera yaw and field of view: the robot's, then arbitrary (NaN, infinities and huge included).
fn views() -> impl Strategy<Value = Vec<(f64, f64)>> {
    proptest::collection::vec((any::<f64>(), any::<f64>()), 0..3).prop_map(|mut v| {
        v.insert(0, (0.0, omobot_core::OMOBOT_CAMERA_HFOV_RAD));
        v
    })
}

proptest! {
    #![proptest_config(fuzz::config(DEFAULT_CASES))]

    #[test]
    fn scan_json_arbitrary(s in fuzz::text(&[SMALL_SCAN], 300), views in views()) {
        check_scan(&s, &views)?;
    }

    #[test]
    fn scan_json_mutated(s in fuzz::mutated_text(vec![scan_json(), SMALL_SCAN.to_owned()]), views in views()) {
        check_scan(&s, &views)?;
    }

    /// A scan written as JSON reads back, to 1 ulp (serde_json's default float parsing).
    #[test]
    fn scan_json_round_trip(
        angle_min_rad in -7.0f64..7.0,
        angle_increment_rad in -1.0f64..1.0,
        ranges_m in proptest::collection::vec(0.0f64..50.0, 0..400),
        limits in (0.0f64..1.0, 1.0f64..40.0),
        views in views(),
    ) {
        let scan = LaserScan { angle_min_rad, angle_increment_rad, ranges_m, range_min_m: limits.0, range_max_m: limits.1 };
        let text = serde_json::to_string(&scan).unwrap();
        let back = check_scan(&text, &views)?;
        prop_assert!(back.is_some(), "valid scan refused: {:?}", serde_json::from_str::<LaserScan>(&text).err());
        let back = back.unwrap();
        let numbers = |s: &LaserScan| [s.angle_min_rad, s.angle_increment_rad, s.range_min_m, s.range_max_m].into_iter().chain(s.ranges_m.iter().copied()).collect::<Vec<_>>();
        let (a, b) = (numbers(&scan), numbers(&back));
        prop_assert!(
            fuzz::close(&a, &b),
            "{:?} != {:?}", scan, back
        );
    }
}
