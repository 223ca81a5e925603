//! Where a person the camera sees is on the map: the bearing of their box centre through the
//! camera's intrinsics (the camera looks along the robot's x axis), the LiDAR range along that
//! bearing, and the robot's pose `T_map_robot`.

use omobot_alert::PersonPosition;
use omobot_core::{BoxXyxy, LaserScan, PinholeCamera, camera_for_image, range_along};
use omobot_drive::Pose2;

/// The narrowest and widest half-window of LiDAR rays looked at around the bearing, radians.
const HALF_WINDOW_RAD: (f64, f64) = (1.0_f64.to_radians(), 5.0_f64.to_radians());

/// The bearing of image column `u` from the camera's axis (counter-clockwise, radians).
///
/// ```
/// use omobot_core::PinholeCamera;
/// let cam = PinholeCamera::new(500.0, 500.0, 320.0, 240.0, 640, 480).unwrap();
/// approx::assert_abs_diff_eq!(omobot_patrol::bearing_of_column(&cam, 320.0), 0.0);
/// // Left of the centre is counter-clockwise (positive).
/// approx::assert_abs_diff_eq!(omobot_patrol::bearing_of_column(&cam, 0.0), (320.0f64 / 500.0).atan());
/// ```
pub fn bearing_of_column(camera: &PinholeCamera, u_px: f64) -> f64 {
    (camera.cx - u_px).atan2(camera.fx)
}

/// The map position of the person whose box is `bbox` in a `width`×`height` frame of the camera
/// `calibration` (its field of view when `None`: the Omobot camera's), seen from `t_map_robot` with
/// `scan` taken by a LiDAR at `lidar_offset_m` in the robot frame. `None` without a LiDAR return
/// along the bearing.
pub fn person_position(
    t_map_robot: &Pose2,
    bbox: &BoxXyxy,
    (width, height): (u32, u32),
    calibration: Option<&PinholeCamera>,
    scan: &LaserScan,
    lidar_offset_m: (f64, f64),
) -> Option<PersonPosition> {
    let camera = camera_for_image(calibration, width, height).ok()?;
    let centre_u = f64::from(bbox.x1 + bbox.x2) / 2.0;
    let bearing_rad = bearing_of_column(&camera, centre_u);
    let half_box_rad = (bearing_of_column(&camera, f64::from(bbox.x1)) - bearing_of_column(&camera, f64::from(bbox.x2))).abs() / 2.0;
    let window = (half_box_rad / 2.0).clamp(HALF_WINDOW_RAD.0, HALF_WINDOW_RAD.1);
    let range_m = range_along(scan, bearing_rad, window)?;
    let (lx, ly) = (lidar_offset_m.0 + range_m * bearing_rad.cos(), lidar_offset_m.1 + range_m * bearing_rad.sin());
    let (s, c) = t_map_robot.theta_rad.sin_cos();
    let (x_m, y_m) = (t_map_robot.x_m + c * lx - s * ly, t_map_robot.y_m + s * lx + c * ly);
    Some(PersonPosition { x_m, y_m, range_m: lx.hypot(ly), bearing_rad: ly.atan2(lx) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_person_ahead_left_is_placed_by_bearing_and_range() {
        let cam = PinholeCamera::new(500.0, 500.0, 320.0, 240.0, 640, 480).unwrap();
        // A box centred 100 px left of the centre: bearing atan(100/500) ≈ 0.197 rad.
        let bbox = BoxXyxy { x1: 170.0, y1: 100.0, x2: 270.0, y2: 400.0 };
        let b = (100.0f64 / 500.0).atan();
        let n = 720;
        let inc = std::f64::consts::TAU / n as f64;
        let ranges: Vec<f64> = (0..n)
            .map(|i| {
                let a = -std::f64::consts::PI + inc * i as f64;
                if (a - b).abs() < 0.05 { 2.0 } else { 6.0 }
            })
            .collect();
        let scan = LaserScan {
            angle_min_rad: -std::f64::consts::PI,
            angle_increment_rad: inc,
            ranges_m: ranges,
            range_min_m: 0.05,
            range_max_m: 12.0,
        };
        let robot = Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2);
        let p = person_position(&robot, &bbox, (640, 480), Some(&cam), &scan, (0.0, 0.0)).unwrap();
        approx::assert_abs_diff_eq!(p.range_m, 2.0, epsilon = 1e-9);
        approx::assert_abs_diff_eq!(p.bearing_rad, b, epsilon = 1e-9);
        // Facing +y, a bearing to the left is towards −x.
        approx::assert_abs_diff_eq!(p.x_m, 1.0 - 2.0 * b.sin(), epsilon = 1e-9);
        approx::assert_abs_diff_eq!(p.y_m, 1.0 + 2.0 * b.cos(), epsilon = 1e-9);
        let empty = LaserScan { ranges_m: vec![f64::NAN; n], ..scan };
        assert!(person_position(&robot, &bbox, (640, 480), Some(&cam), &empty, (0.0, 0.0)).is_none());
    }
}
