//! Fuzzing of the camera calibration parser (issue #13): `PinholeCamera::from_ros_yaml` on
//! arbitrary text and on mutations of a ROS `camera_info` YAML — no panic, every error has a
//! message, a parsed camera is usable — and its round trip.
//!
//! Cases per property: `PROPTEST_CASES` (default small); `scripts/fuzz.sh MINUTES` runs long.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

#[path = "../../tests/common/mod.rs"]
mod common;
#[path = "../../tests/common/fuzz.rs"]
mod fuzz;

use omobot_core::PinholeCamera;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

const DEFAULT_CASES: u32 = 256;

/// A `camera_calibration` output of the ROS shape (values of a 1280 × 720 webcam).
const CAMERA_YAML: &str = "image_width: 1280
image_height: 720
camera_name: \"camera_0\"
camera_matrix:
  rows: 3
  cols: 3
  data: [1120.5, 0.000000, 640.25,      0.000000, 1130.75, 420.5,      0.000000, 0.000000, 1.000000]
distortion_model: \"plumb_bob\"
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.07, 0.12, 0.02, 0.0002, 0.000000]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [1120.0, 0.000000, 640.0, 0.000000,      0.000000, 1127.0, 430.0, 0.000000,       0.00000, 0.00000, 1.00000,  0.00000]
";

/// Minimal form: only the keys the parser needs, in flow style.
const CAMERA_FLOW: &str = "{image_width: 640, image_height: 480, camera_matrix: {data: [500, 0, 319.5, 0, 500, 239.5, 0, 0, 1]}}\n";

fn camera_samples() -> Vec<String> {
    let mut samples = vec![CAMERA_YAML.to_owned(), CAMERA_FLOW.to_owned()];
    for name in ["camera_0.yaml", "camera_1.yaml"] {
        if let Some(text) = common::data_dir().and_then(|d| std::fs::read_to_string(d.join("omobot_js/config").join(name)).ok()) {
            samples.push(text);
        }
    }
    samples
}

/// Parses; a camera that parses has finite, positive intrinsics and can be rescaled and used.
fn check_camera(text: &str) -> Result<Option<PinholeCamera>, TestCaseError> {
    let cam = fuzz::parse("PinholeCamera::from_ros_yaml", || PinholeCamera::from_ros_yaml(text))?;
    if let Some(c) = &cam {
        prop_assert!([c.fx, c.fy, c.cx, c.cy].iter().all(|v| v.is_finite()) && c.fx > 0.0 && c.fy > 0.0, "{:?}", c);
        prop_assert!(c.width > 0 && c.height > 0 && c.distortion.coefficients.iter().all(|v| v.is_finite()));
        let hfov = fuzz::no_panic("PinholeCamera::hfov_rad", || c.hfov_rad())?;
        // [0, π], not (0, π): extreme focal lengths (1e-300, 1e308) are accepted and give the ends.
        prop_assert!((0.0..=std::f64::consts::PI).contains(&hfov), "hfov {} of {:?}", hfov, c);
        fuzz::parse("PinholeCamera::scaled_to", || c.scaled_to(640, 480))?;
        let k = c.k();
        prop_assert!(k.iter().all(|v| v.is_finite()));
    }
    Ok(cam)
}

proptest! {
    #![proptest_config(fuzz::config(DEFAULT_CASES))]

    #[test]
    fn camera_yaml_arbitrary(s in fuzz::text(&[CAMERA_YAML, CAMERA_FLOW], 300)) {
        check_camera(&s)?;
    }

    #[test]
    fn camera_yaml_mutated(s in fuzz::mutated_text(camera_samples())) {
        check_camera(&s)?;
    }

    /// Intrinsics written into a `camera_info` YAML are read back exactly.
    #[test]
    fn camera_yaml_round_trip(
        width in 1u32..=20_000,
        height in 1u32..=20_000,
        f in (1.0e-3f64..1.0e5, 1.0e-3f64..1.0e5),
        c in (-1.0e4f64..1.0e5, -1.0e4f64..1.0e5),
        distortion in proptest::collection::vec(-10.0f64..10.0, 0..9),
        model in "[a-z_]{0,20}",
    ) {
        let data = [f.0, 0.0, c.0, 0.0, f.1, c.1, 0.0, 0.0, 1.0].map(|v| v.to_string()).join(", ");
        let coefficients = distortion.iter().map(f64::to_string).collect::<Vec<_>>().join(", ");
        let text = format!(
            "image_width: {width}\nimage_height: {height}\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [{data}]\n\
             distortion_model: \"{model}\"\ndistortion_coefficients:\n  rows: 1\n  cols: {}\n  data: [{coefficients}]\n",
            distortion.len()
        );
        let cam = fuzz::no_panic("PinholeCamera::from_ros_yaml", || PinholeCamera::from_ros_yaml(&text))?;
        prop_assert!(cam.is_ok(), "valid camera refused: {:?}\n{}", cam.as_ref().err(), text);
        let cam = cam.unwrap();
        prop_assert_eq!((cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height), (f.0, f.1, c.0, c.1, width, height));
        prop_assert_eq!((cam.distortion.model.as_str(), &cam.distortion.coefficients), (model.as_str(), &distortion));
    }
}
