//! LiDAR scans and the range bounds of the points the camera can see, which bound the person-plane
//! distances tried by the viewpoint sampler.

use serde::{Deserialize, Serialize};

/// A planar LiDAR scan in the sensor frame (x forward, y left; angles counter-clockwise from x),
/// in the manner of `sensor_msgs/LaserScan`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    /// Angle of the first ray, radians.
    pub angle_min_rad: f64,
    /// Angle between consecutive rays, radians.
    pub angle_increment_rad: f64,
    /// Measured ranges, metres; NaN, infinite or out-of-limit values mean "no return".
    pub ranges_m: Vec<f64>,
    /// Smallest valid range, metres.
    pub range_min_m: f64,
    /// Largest valid range, metres.
    pub range_max_m: f64,
}

/// Nearest and farthest valid return inside a field of view.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RangeBounds {
    /// Nearest range, metres.
    pub min_m: f64,
    /// Farthest range, metres.
    pub max_m: f64,
    /// Number of valid returns inside the field of view.
    pub count: usize,
}

/// The min and max range of the scan's valid points within ±`hfov_rad`/2 of `camera_yaw_rad`
/// (the camera's mounting yaw in the LiDAR frame). `None` when no valid point is in view.
///
/// ```
/// use omobot_core::{LaserScan, range_bounds_in_fov};
/// let scan = LaserScan {
///     angle_min_rad: -std::f64::consts::PI,
///     angle_increment_rad: std::f64::consts::FRAC_PI_2,
///     ranges_m: vec![9.0, 2.0, 3.0, 4.0], // behind, right, ahead, left
///     range_min_m: 0.02,
///     range_max_m: 12.0,
/// };
/// let b = range_bounds_in_fov(&scan, 0.0, 1.0).unwrap();
/// assert_eq!((b.min_m, b.max_m, b.count), (3.0, 3.0, 1));
/// ```
pub fn range_bounds_in_fov(scan: &LaserScan, camera_yaw_rad: f64, hfov_rad: f64) -> Option<RangeBounds> {
    if !(camera_yaw_rad.is_finite() && hfov_rad.is_finite() && scan.angle_min_rad.is_finite() && scan.angle_increment_rad.is_finite()) {
        return None;
    }
    let half = hfov_rad.abs() / 2.0;
    let mut bounds: Option<RangeBounds> = None;
    for (i, &r) in scan.ranges_m.iter().enumerate() {
        if !(r.is_finite() && r >= scan.range_min_m && r <= scan.range_max_m) {
            continue;
        }
        let angle = scan.angle_min_rad + scan.angle_increment_rad * i as f64;
        if crate::angle::wrap_to_pi(angle - camera_yaw_rad).abs() > half {
            continue;
        }
        bounds = Some(match bounds {
            None => RangeBounds { min_m: r, max_m: r, count: 1 },
            Some(b) => RangeBounds { min_m: b.min_m.min(r), max_m: b.max_m.max(r), count: b.count + 1 },
        });
    }
    bounds
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn ignores_nan_and_out_of_limit_returns() {
        let scan = LaserScan {
            angle_min_rad: -0.2,
            angle_increment_rad: 0.1,
            ranges_m: vec![f64::NAN, 0.001, 2.5, f64::INFINITY, 40.0],
            range_min_m: 0.02,
            range_max_m: 12.0,
        };
        let b = range_bounds_in_fov(&scan, 0.0, 1.0).unwrap();
        assert_eq!((b.min_m, b.max_m, b.count), (2.5, 2.5, 1));
        let empty = LaserScan { ranges_m: vec![f64::NAN; 5], ..scan };
        assert!(range_bounds_in_fov(&empty, 0.0, 1.0).is_none());
    }

    #[test]
    fn field_of_view_wraps_around_pi() {
        // Camera looking backwards (yaw = π): rays at ±179° are in view.
        let scan = LaserScan {
            angle_min_rad: -std::f64::consts::PI + 0.01,
            angle_increment_rad: std::f64::consts::PI * 2.0 - 0.02,
            ranges_m: vec![1.0, 2.0],
            range_min_m: 0.0,
            range_max_m: 12.0,
        };
        let b = range_bounds_in_fov(&scan, std::f64::consts::PI, 0.1).unwrap();
        assert_eq!((b.min_m, b.max_m, b.count), (1.0, 2.0, 2));
    }

    proptest! {
        #[test]
        fn bounds_contain_only_valid_points(ranges in proptest::collection::vec(proptest::num::f64::ANY, 0..100), yaw in -7.0..7.0f64) {
            let scan = LaserScan { angle_min_rad: -std::f64::consts::PI, angle_increment_rad: 0.0628, ranges_m: ranges, range_min_m: 0.02, range_max_m: 12.0 };
            if let Some(b) = range_bounds_in_fov(&scan, yaw, 1.2) {
                prop_assert!(b.min_m >= 0.02 && b.max_m <= 12.0 && b.min_m <= b.max_m && b.count > 0);
            }
        }
    }
}
