//! The marker detector on frames the renderer draws through the robot's calibration: the pose is
//! recovered against the ground truth it was rendered with; no marker, another id, several
//! markers and frames of the wrong size are handled.
#![cfg(feature = "opencv")]
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common_dock;

use image::RgbImage;
use nalgebra::Isometry3;
use omobot_core::PinholeCamera;
use omobot_dock::{
    CameraMount, DetectError, DetectorSettings, DockMarker, GoalError, MarkerDetector, MarkerRenderer, Nuisance, RenderError,
    background_for,
};
use omobot_drive::Pose2;

fn frame_camera() -> Option<PinholeCamera> {
    Some(common_dock::camera_0()?.scaled_to(480, 270).unwrap())
}

/// `T_camera_marker` for the robot at (x, y, θ) in the dock frame.
fn t_camera_marker(marker: &DockMarker, x_m: f64, y_m: f64, theta_rad: f64) -> Isometry3<f64> {
    CameraMount::default().t_camera_marker(&Pose2::new(x_m, y_m, theta_rad), &marker.t_dock_marker)
}

fn renderer(camera: &PinholeCamera, marker: DockMarker, nuisance: Nuisance) -> MarkerRenderer {
    let background = background_for(&common_dock::bus(), camera.width, camera.height);
    MarkerRenderer::new(marker, camera.clone(), &background, nuisance, 7).unwrap()
}

#[test]
fn pose_is_recovered_from_rendered_frames() {
    let Some(camera) = frame_camera() else { return };
    let marker = DockMarker::default();
    let detector = MarkerDetector::new(marker, camera.clone(), DetectorSettings::default()).unwrap();
    let mut r = renderer(&camera, marker, Nuisance::default());
    // (pose, position tolerance in metres): near, middle, far and oblique.
    for ((x, y, th), tol_m) in
        [((0.0, 0.0, 0.0), 0.003), ((-0.3, 0.05, 0.1), 0.006), ((-0.8, -0.3, 0.2), 0.03), ((-1.06, 1.06, -0.6), 0.12)]
    {
        let truth = t_camera_marker(&marker, x, y, th);
        // Five frames with fresh nuisance each: found in most, and right whenever found.
        let mut found = 0;
        for _ in 0..5 {
            let frame = r.render(&truth).unwrap();
            let Some(d) = detector.detect(&frame).unwrap() else { continue };
            found += 1;
            assert_eq!(d.id, 0);
            let err_m = (d.t_camera_marker.translation.vector - truth.translation.vector).norm();
            assert!(err_m < tol_m, "at ({x}, {y}, {th}): {err_m} m");
            if x > -0.5 {
                // Close in, the heading the controller takes from one frame is within the 3° docking bound (the
                // full 3-D orientation of a near fronto-parallel square is not: its pitch is
                // ill-conditioned, and the controller does not use it).
                let t_robot_camera = CameraMount::default().t_robot_camera();
                let heading =
                    |t: &Isometry3<f64>| GoalError::from_marker(&(t_robot_camera * t), &marker.t_marker_dock()).unwrap().heading_rad;
                let err_rad = (heading(&d.t_camera_marker) - heading(&truth)).abs();
                assert!(err_rad < 3f64.to_radians(), "at ({x}, {y}, {th}): {err_rad} rad");
            }
            assert!(d.reprojection_error_px < 1.0);
            assert!(d.area_px2() > 100.0);
        }
        assert!(found >= 3, "at ({x}, {y}, {th}): found in {found} of 5 frames");
    }
}

#[test]
fn no_marker_and_other_ids_are_not_the_dock() {
    let Some(camera) = frame_camera() else { return };
    let dock = DockMarker::default();
    let detector = MarkerDetector::new(dock, camera.clone(), DetectorSettings::default()).unwrap();
    // The bare background.
    let background = background_for(&common_dock::bus(), camera.width, camera.height);
    assert!(detector.detect(&background).unwrap().is_none());
    // Behind the camera: nothing drawn, nothing found.
    let mut r = renderer(&camera, dock, Nuisance::none());
    let behind = r.render(&t_camera_marker(&dock, 1.0, 0.0, 0.0)).unwrap();
    assert!(detector.detect(&behind).unwrap().is_none());
    // Id 3 where the dock's id 0 would be.
    let other = DockMarker { id: 3, ..dock };
    let frame = renderer(&camera, other, Nuisance::none()).render(&t_camera_marker(&other, -0.4, 0.0, 0.0)).unwrap();
    assert!(detector.detect(&frame).unwrap().is_none());
    let for_three = MarkerDetector::new(other, camera, DetectorSettings::default()).unwrap();
    assert_eq!(for_three.detect(&frame).unwrap().map(|d| d.id), Some(3));
}

#[test]
fn several_markers_the_dock_is_picked_and_the_nearest_first() {
    let Some(camera) = frame_camera() else { return };
    let dock = DockMarker::default();
    // Id 5 on the left of the wall, the dock's id 0 further right, and a far copy of id 0.
    let left = DockMarker { id: 5, t_dock_marker: DockMarker::on_wall(0.358, 0.15, 0.15), ..dock };
    let far_copy = DockMarker { t_dock_marker: DockMarker::on_wall(1.5, -0.5, 0.15), ..dock };
    let pose = (-0.6, 0.0, 0.0);
    let mut frame = background_for(&common_dock::bus(), camera.width, camera.height);
    for m in [left, far_copy, dock] {
        let mut r = MarkerRenderer::new(m, camera.clone(), &frame, Nuisance::none(), 1).unwrap();
        frame = r.render(&t_camera_marker(&m, pose.0, pose.1, pose.2)).unwrap();
    }
    let detector = MarkerDetector::new(dock, camera, DetectorSettings::default()).unwrap();
    let all = detector.detect_all(&frame).unwrap();
    assert_eq!(all.len(), 2, "both id-0 markers, not id 5");
    let truth = t_camera_marker(&dock, pose.0, pose.1, pose.2);
    let nearest = detector.detect(&frame).unwrap().unwrap();
    assert!((nearest.t_camera_marker.translation.vector - truth.translation.vector).norm() < 0.02);
    assert!(all[0].area_px2() > all[1].area_px2());
}

#[test]
fn wrong_size_and_empty_frames_are_typed_errors() {
    let Some(camera) = frame_camera() else { return };
    let detector = MarkerDetector::new(DockMarker::default(), camera.clone(), DetectorSettings::default()).unwrap();
    let e = detector.detect(&RgbImage::new(640, 360)).unwrap_err();
    assert!(matches!(e, DetectError::FrameSize { width: 640, height: 360, expected_width: 480, expected_height: 270 }), "{e}");
    assert!(matches!(detector.detect(&RgbImage::new(0, 0)), Err(DetectError::EmptyFrame)));
    // A bad configuration is refused before any frame.
    let bad = DockMarker { id: 99, ..DockMarker::default() };
    assert!(matches!(MarkerDetector::new(bad, camera.clone(), DetectorSettings::default()), Err(DetectError::Config(_))));
    let small = RgbImage::new(10, 10);
    assert!(matches!(
        MarkerRenderer::new(DockMarker::default(), camera, &small, Nuisance::none(), 1),
        Err(RenderError::BackgroundSize { width: 10, .. })
    ));
}

#[test]
fn detection_near_the_last_corners_finds_what_the_whole_frame_does_and_falls_back() {
    let Some(camera) = frame_camera() else { return };
    let marker = DockMarker::default();
    let detector = MarkerDetector::new(marker, camera.clone(), DetectorSettings::default()).unwrap();
    let mut r = renderer(&camera, marker, Nuisance::default());
    for (x, y, th) in [(-0.1, 0.0, 0.0), (-0.6, 0.2, 0.3), (-1.2, -0.4, -0.2)] {
        let frame = r.render(&t_camera_marker(&marker, x, y, th)).unwrap();
        let Some(full) = detector.detect(&frame).unwrap() else { continue };
        // Around its own corners: the same marker, corners within a pixel.
        let near = detector.detect_near(&frame, Some(&full.corners_px)).unwrap().unwrap();
        for (a, b) in near.corners_px.iter().zip(full.corners_px.iter()) {
            assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 1.0, "at ({x}, {y}, {th}): {a:?} vs {b:?}");
        }
        // Around corners where the marker is not (it moved out of the region): the whole frame.
        let elsewhere = [[5.0, 5.0], [25.0, 5.0], [25.0, 25.0], [5.0, 25.0]];
        let fallback = detector.detect_near(&frame, Some(&elsewhere)).unwrap().unwrap();
        assert_eq!(fallback.corners_px, full.corners_px);
        assert!(detector.detect_near(&frame, None).unwrap().is_some());
    }
}
