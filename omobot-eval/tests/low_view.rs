//! The low-view generator: its geometry against 3-D points projected by hand and against the
//! viewpoint correction's homography (`omobot_core::viewpoint_homography`), its rendering, its
//! boxes, the reproducibility of a copy from its seed, and copies of the committed examples
//! (`datasets/examples/`) that `Dataset::open` reads back with the same labels and groups.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use nalgebra::{Point2, Vector3};
use omobot_core::{PinholeCamera, ViewpointConfig, VirtualPitch, viewpoint_homography};
use omobot_eval::{
    BoxOutcome, ClassMap, Dataset, DatasetFormat, LabelledBox, LowViewConfig, LowViewError, LowViewGeometry, LowViewIntrinsics,
    LowViewOptions, NoProgress, map_box, render_low_view, write_low_view_dataset,
};

#[path = "../../tests/common/mod.rs"]
mod common;

fn examples() -> PathBuf {
    common::root().join("datasets/examples")
}

const CAMERA_0: &str = "image_width: 1280\nimage_height: 720\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [1124.770453, 0.0, 637.511967, 0.0, 1134.598550, 419.839258, 0.0, 0.0, 1.0]\n";

/// Cameras of several shapes: landscape and portrait from the default field of view, and the
/// robot's calibration (off-centre principal point, fx ≠ fy) rescaled.
fn cameras() -> Vec<PinholeCamera> {
    let calib = PinholeCamera::from_ros_yaml(CAMERA_0).unwrap();
    vec![
        PinholeCamera::from_hfov(omobot_core::OMOBOT_CAMERA_HFOV_RAD, 640, 480).unwrap(),
        PinholeCamera::from_hfov(omobot_core::OMOBOT_CAMERA_HFOV_RAD, 483, 645).unwrap(),
        calib.scaled_to(960, 448).unwrap(),
    ]
}

/// Geometries at the corners of the default ranges and some drawn ones.
fn geometries() -> Vec<LowViewGeometry> {
    let mut out = Vec::new();
    for h in [1.2, 1.8] {
        for a in [0.3, 1.0] {
            for d in [1.5, 4.0] {
                out.push(LowViewGeometry { camera_height_m: h, aim_height_m: a, plane_distance_m: d, robot_camera_height_m: 0.15 });
            }
        }
    }
    let cfg = LowViewConfig::default();
    out.extend((0..8).map(|i| cfg.draw(42, &format!("images/train/img{i}.jpg")).unwrap()));
    out
}

/// The photo camera's axes in the level frame (x right, y down, z forward), written out from the
/// pitch: right = x, down = (0, cos θ, −sin θ), forward = (0, sin θ, cos θ).
fn photo_axes(g: &LowViewGeometry) -> [Vector3<f64>; 3] {
    let theta = (g.camera_height_m - g.aim_height_m).atan2(g.plane_distance_m);
    [Vector3::x(), Vector3::new(0.0, theta.cos(), -theta.sin()), Vector3::new(0.0, theta.sin(), theta.cos())]
}

/// A level-frame point projected by hand into the photo camera (at height h, pitched θ).
fn photo_pixel_by_hand(cam: &PinholeCamera, g: &LowViewGeometry, p: &Vector3<f64>) -> Point2<f64> {
    let [right, down, forward] = photo_axes(g);
    let rel = p - Vector3::new(0.0, -g.camera_height_m, 0.0);
    let z = rel.dot(&forward);
    assert!(z > 0.0, "test point behind the photo camera");
    Point2::new(cam.cx + cam.fx * rel.dot(&right) / z, cam.cy + cam.fy * rel.dot(&down) / z)
}

/// A level-frame point projected by hand into the level robot camera at 0.15 m.
fn robot_pixel_by_hand(cam: &PinholeCamera, g: &LowViewGeometry, p: &Vector3<f64>) -> Point2<f64> {
    let y = p.y + g.robot_camera_height_m;
    Point2::new(cam.cx + cam.fx * p.x / p.z, cam.cy + cam.fy * y / p.z)
}

/// The plane point a photo pixel sees, by hand: its ray from the photo centre meets z = d.
fn plane_point_of_photo_pixel(cam: &PinholeCamera, g: &LowViewGeometry, u: &Point2<f64>) -> Vector3<f64> {
    let [right, down, forward] = photo_axes(g);
    let dir = right * ((u.x - cam.cx) / cam.fx) + down * ((u.y - cam.cy) / cam.fy) + forward;
    let t = g.plane_distance_m / dir.z;
    Vector3::new(0.0, -g.camera_height_m, 0.0) + dir * t
}

fn plane_points(g: &LowViewGeometry) -> Vec<Vector3<f64>> {
    let d = g.plane_distance_m;
    let mut out = Vec::new();
    for x in [-0.8, -0.2, 0.0, 0.5, 1.1] {
        for height in [0.0, 0.15, 0.4, g.aim_height_m, 1.3, 1.7] {
            out.push(Vector3::new(x, -height, d));
        }
    }
    out
}

#[test]
fn low_view_generator_matches_hand_projected_plane_points() {
    for cam in cameras() {
        for g in geometries() {
            for p in plane_points(&g) {
                let u_r = robot_pixel_by_hand(&cam, &g, &p);
                let u_h = photo_pixel_by_hand(&cam, &g, &p);
                let got_h = g.robot_to_photo(&cam, &u_r).unwrap();
                let got_r = g.photo_to_robot(&cam, &u_h).unwrap();
                assert!((got_h - u_h).norm() < 1e-6, "robot→photo {got_h} vs hand {u_h} for {p:?}, {g:?}");
                assert!((got_r - u_r).norm() < 1e-6, "photo→robot {got_r} vs hand {u_r} for {p:?}, {g:?}");
                // And the plane points themselves.
                assert!((g.robot_pixel_to_plane(&cam, &u_r) - p).norm() < 1e-9);
                assert!((g.photo_pixel_to_plane(&cam, &u_h).unwrap() - p).norm() < 1e-9);
            }
            // The aim point is the photo's principal point.
            let aim = Vector3::new(0.0, -g.aim_height_m, g.plane_distance_m);
            let c = g.project_to_photo(&cam, &aim).unwrap();
            assert!((c - Point2::new(cam.cx, cam.cy)).norm() < 1e-9);
        }
    }
}

#[test]
fn low_view_generator_agrees_with_the_viewpoint_correction_homography() {
    // The correction's virtual camera, set to the generator's photo camera: height h above the
    // floor (directly above the robot's camera), pitched down by atan2(h − a, d), plane at d.
    for cam in cameras() {
        for g in geometries() {
            let config = ViewpointConfig {
                robot_camera_height_m: g.robot_camera_height_m,
                virtual_camera_height_m: g.camera_height_m,
                virtual_pitch: VirtualPitch::Fixed { pitch_rad: g.pitch_rad() },
            };
            let h = viewpoint_homography(&cam, &cam, &config, g.plane_distance_m).unwrap().homography;
            let mut worst: f64 = 0.0;
            for i in 0..=8 {
                for j in 0..=8 {
                    let u_r = Point2::new(f64::from(cam.width - 1) * f64::from(i) / 8.0, f64::from(cam.height - 1) * f64::from(j) / 8.0);
                    let ours = g.robot_to_photo(&cam, &u_r).unwrap();
                    let theirs = h.apply(&u_r).unwrap();
                    worst = worst.max((ours - theirs).norm());
                    let back = g.photo_to_robot(&cam, &ours).unwrap();
                    let theirs_back = h.inverse().apply(&ours).unwrap();
                    worst = worst.max((back - theirs_back).norm());
                }
            }
            assert!(worst < 1e-6, "generator and viewpoint_homography differ by {worst} px for {g:?}, camera {cam:?}");
        }
    }
}

/// A photo whose red channel is linear in x and green linear in y: bilinear sampling reproduces
/// a linear function, so a rendered pixel tells where in the photo it was sampled.
fn gradient_photo(w: u32, h: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        Rgb([(f64::from(x) * 255.0 / f64::from(w - 1)).round() as u8, (f64::from(y) * 255.0 / f64::from(h - 1)).round() as u8, 30])
    })
}

#[test]
fn low_view_rendered_pixels_come_from_the_hand_projected_photo_pixels() {
    let cam = PinholeCamera::from_hfov(omobot_core::OMOBOT_CAMERA_HFOV_RAD, 256, 192).unwrap();
    let photo = gradient_photo(256, 192);
    // The photo covers the plane from about 1.67 m down to 0.05 m below the floor; the robot sees
    // 0.79 m down to 0.49 m below the floor: its lower part lies beyond the photo.
    let d = 1.5;
    let g = LowViewGeometry { camera_height_m: 1.8, aim_height_m: 1.0, plane_distance_m: d, robot_camera_height_m: 0.15 };
    let out = render_low_view(&photo, &cam, &g).unwrap();
    assert_eq!(out.dimensions(), photo.dimensions());
    let (mut inside, mut grey) = (0, 0);
    for v in (0..192).step_by(7) {
        for u in (0..256).step_by(9) {
            // Red = x · 255 / 255 = x, green = y · 255 / 191.
            let u_r = Point2::new(f64::from(u), f64::from(v));
            let p = g.robot_pixel_to_plane(&cam, &u_r);
            // The plane point by hand: the robot's level ray reaches z = d at these coordinates.
            let by_hand = Vector3::new((u_r.x - cam.cx) / cam.fx * d, -0.15 + (u_r.y - cam.cy) / cam.fy * d, d);
            assert!((p - by_hand).norm() < 1e-12);
            let q = photo_pixel_by_hand(&cam, &g, &by_hand);
            let px = out.get_pixel(u, v).0;
            if q.x >= 0.0 && q.y >= 0.0 && q.x <= 255.0 && q.y <= 191.0 {
                inside += 1;
                assert!((f64::from(px[0]) - q.x).abs() <= 1.5, "red {} vs x {} at ({u}, {v})", px[0], q.x);
                assert!((f64::from(px[1]) - q.y * 255.0 / 191.0).abs() <= 1.5, "green {} vs y {} at ({u}, {v})", px[1], q.y);
                assert_eq!(px[2], 30);
            } else if q.x < -1.0 || q.y < -1.0 || q.x > 256.0 || q.y > 192.0 {
                grey += 1;
                assert_eq!(px, [114, 114, 114], "outside the photo must be the letterbox grey at ({u}, {v})");
            }
        }
    }
    // This geometry shows both: the photo's lower part, and grey above where the photo ends.
    assert!(inside > 50 && grey > 50, "inside {inside}, grey {grey}");
    assert!(render_low_view(&photo, &PinholeCamera::from_hfov(1.0, 100, 100).unwrap(), &g).is_err());
}

#[test]
fn low_view_boxes_map_to_the_hull_of_their_hand_projected_corners() {
    let cam = PinholeCamera::from_hfov(omobot_core::OMOBOT_CAMERA_HFOV_RAD, 640, 480).unwrap();
    let g = LowViewGeometry { camera_height_m: 1.7, aim_height_m: 0.5, plane_distance_m: 3.5, robot_camera_height_m: 0.15 };
    let cfg = LowViewConfig::default();
    let b = LabelledBox { class_id: 2, cx: 0.45, cy: 0.6, w: 0.3, h: 0.2 };
    // Corners in pixel-centre coordinates (YOLO boxes measure from the outer edge).
    let (x1, x2) = (f64::from(b.cx - b.w / 2.0) * 640.0 - 0.5, f64::from(b.cx + b.w / 2.0) * 640.0 - 0.5);
    let (y1, y2) = (f64::from(b.cy - b.h / 2.0) * 480.0 - 0.5, f64::from(b.cy + b.h / 2.0) * 480.0 - 0.5);
    let corners: Vec<Point2<f64>> = [(x1, y1), (x2, y1), (x1, y2), (x2, y2)]
        .iter()
        .map(|&(x, y)| robot_pixel_by_hand(&cam, &g, &plane_point_of_photo_pixel(&cam, &g, &Point2::new(x, y))))
        .collect();
    let lo_x = corners.iter().map(|c| c.x).fold(f64::INFINITY, f64::min) + 0.5;
    let hi_x = corners.iter().map(|c| c.x).fold(f64::NEG_INFINITY, f64::max) + 0.5;
    let lo_y = corners.iter().map(|c| c.y).fold(f64::INFINITY, f64::min) + 0.5;
    let hi_y = corners.iter().map(|c| c.y).fold(f64::NEG_INFINITY, f64::max) + 0.5;
    assert!(lo_x > 0.0 && lo_y > 0.0 && hi_x < 640.0 && hi_y < 480.0, "test box should land fully in frame");
    let BoxOutcome::Kept(m) = map_box(&b, &cam, &g, &cfg) else { panic!("box dropped") };
    assert_eq!(m.class_id, 2);
    let px = m.to_pixels(640, 480);
    for (got, want) in [(px.x1, lo_x), (px.x2, hi_x), (px.y1, lo_y), (px.y2, hi_y)] {
        assert!((f64::from(got) - want).abs() < 1e-2, "box edge {got} vs hand {want}");
    }
    // A box high on the photo is far above the robot's frame: dropped.
    let high = LabelledBox { class_id: 1, cx: 0.5, cy: 0.08, w: 0.2, h: 0.1 };
    assert!(matches!(map_box(&high, &cam, &g, &cfg), BoxOutcome::OutOfFrame { .. }));
}

fn options(seed: u64, layout: DatasetFormat) -> LowViewOptions {
    LowViewOptions { config: LowViewConfig::default(), intrinsics: LowViewIntrinsics::default(), seed, layout }
}

/// Every file under `dir`, relative path → bytes.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(dir).unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

#[test]
fn low_view_copy_is_reproducible_from_its_seed() {
    let ds = Dataset::open(&examples().join("yolo"), None, ClassMap::default()).unwrap();
    let run = |seed: u64, workers: usize| {
        let dir = tempfile::tempdir().unwrap();
        let (summary, results) = write_low_view_dataset(&ds, dir.path(), options(seed, DatasetFormat::Yolo), workers, &NoProgress).unwrap();
        assert_eq!(summary.images_written, ds.samples.len());
        assert!(results.iter().all(Result::is_ok));
        (tree(dir.path()), results.into_iter().map(Result::unwrap).collect::<Vec<_>>())
    };
    let (a, rec_a) = run(42, 1);
    let (b, _) = run(42, 2);
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    assert!(a == b, "same seed, different bytes");
    let (c, rec_c) = run(43, 2);
    assert_ne!(a["params.csv"], c["params.csv"]);
    assert!(a.iter().any(|(k, v)| k.ends_with(".jpg") && c[k] != *v), "a different seed changed no image");
    for (ra, rc) in rec_a.iter().zip(&rec_c) {
        assert_ne!(ra.geometry, rc.geometry);
    }
    // The draws depend only on the seed and the image's name, not on the listing order.
    let mut reversed = ds.clone();
    reversed.samples.reverse();
    let dir = tempfile::tempdir().unwrap();
    let (_, rev) = write_low_view_dataset(&reversed, dir.path(), options(42, DatasetFormat::Yolo), 1, &NoProgress).unwrap();
    for r in rev.iter().map(|r| r.as_ref().unwrap()) {
        let same = rec_a.iter().find(|a| a.source == r.source).unwrap();
        assert_eq!(same.geometry, r.geometry);
        assert_eq!(a[&same.image], std::fs::read(dir.path().join(&r.image)).unwrap());
    }
    // params.csv has the documented columns.
    let params = String::from_utf8(a["params.csv"].clone()).unwrap();
    assert!(params.starts_with("image,camera_height_m,aim_height_m,plane_distance_m,pitch_rad,hfov_rad,boxes_in,boxes_out"));
    assert_eq!(params.lines().count(), 1 + ds.samples.len());
}

#[test]
fn low_view_copies_of_the_examples_reopen_with_the_same_labels_and_groups() {
    for input in ["folders", "yolo", "csv"] {
        let ds = Dataset::open(&examples().join(input), None, ClassMap::default()).unwrap();
        let has_boxes = ds.samples.iter().any(|s| s.boxes.is_some());
        for layout in [DatasetFormat::Folders, DatasetFormat::Yolo, DatasetFormat::Csv] {
            let dir = tempfile::tempdir().unwrap();
            let out = dir.path().join("copy");
            let written = write_low_view_dataset(&ds, &out, options(7, layout), 2, &NoProgress);
            if layout == DatasetFormat::Yolo && !has_boxes {
                assert!(matches!(written, Err(LowViewError::NoBoxes { .. })), "{input} → yolo should be refused");
                continue;
            }
            let (summary, results) = written.unwrap();
            assert_eq!(summary.images_written, ds.samples.len(), "{input} → {layout:?}");
            let again = Dataset::open(&out, None, ClassMap::default()).unwrap();
            assert_eq!(again.format, layout, "{input} → {layout:?}");
            assert_eq!(again.samples.len(), ds.samples.len());
            for r in results.iter().map(|r| r.as_ref().unwrap()) {
                let orig = ds.samples.iter().find(|s| s.name == r.source).unwrap();
                let copy = again.samples.iter().find(|s| s.name == r.image).unwrap_or_else(|| panic!("{} not re-read", r.image));
                assert_eq!(copy.fallen, orig.fallen, "{input} → {layout:?}: {}", r.image);
                assert_eq!(copy.group, orig.group, "{input} → {layout:?}: {}", r.image);
                if layout != DatasetFormat::Folders {
                    assert_eq!(copy.boxes.as_ref().map(Vec::len), r.boxes_out);
                }
                let img = omobot_vision::load_rgb(&copy.path).unwrap();
                assert_eq!(img.dimensions(), (r.width, r.height));
            }
            let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
            assert!(readme.contains("synthetic") && readme.contains("What these views miss"));
            assert!(out.join("params.csv").is_file());
        }
    }
}

/// A PNG whose header claims `w`×`h` but whose image data is empty (decoding it would fail; its
/// size can still be read).
fn png_header_only(w: u32, h: u32) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
            }
        }
        !c
    }
    let mut png = vec![0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
    let mut ihdr = Vec::new();
    ihdr.extend(w.to_be_bytes());
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 2, 0, 0, 0]);
    for (kind, data) in [(b"IHDR", ihdr), (b"IDAT", Vec::new()), (b"IEND", Vec::new())] {
        let mut chunk = kind.to_vec();
        chunk.extend(&data);
        png.extend((data.len() as u32).to_be_bytes());
        png.extend(&chunk);
        png.extend(crc32(&chunk).to_be_bytes());
    }
    png
}

#[test]
fn low_view_bad_and_oversized_images_are_reported_and_the_rest_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in");
    common::copy_dir(&examples().join("folders"), &input);
    std::fs::write(input.join("fall/seq0/broken.png"), b"not a png").unwrap();
    std::fs::write(input.join("not-fall/seq1/huge.png"), png_header_only(10_000, 5_000)).unwrap();
    let ds = Dataset::open(&input, None, ClassMap::default()).unwrap();
    assert_eq!(ds.samples.len(), 6);
    let out = dir.path().join("out");
    let (summary, results) = write_low_view_dataset(&ds, &out, options(1, DatasetFormat::Folders), 2, &NoProgress).unwrap();
    assert_eq!((summary.images_written, summary.images_failed), (4, 2));
    let errors: Vec<String> = results.iter().filter_map(|r| r.as_ref().err()).map(|e| e.to_string()).collect();
    assert!(errors.iter().any(|e| e.contains("broken.png")), "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("huge.png") && e.contains("10000x5000") && e.contains("40000000 px")), "{errors:?}");
    assert_eq!(Dataset::open(&out, None, ClassMap::default()).unwrap().samples.len(), 4);
    // The output folder must be new or empty, and not inside the dataset.
    assert!(matches!(
        write_low_view_dataset(&ds, &out, options(1, DatasetFormat::Folders), 1, &NoProgress),
        Err(LowViewError::OutNotEmpty(_))
    ));
    assert!(matches!(
        write_low_view_dataset(&ds, &input.join("low"), options(1, DatasetFormat::Folders), 1, &NoProgress),
        Err(LowViewError::OutInsideDataset { .. })
    ));
}
