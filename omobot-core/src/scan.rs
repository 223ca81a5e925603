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
    /// Measured ranges, metres; NaN, infinite or out-of-limit values mean "no return". JSON has no
    /// NaN: it is written as `null`, and `null` is read back as NaN.
    #[serde(deserialize_with = "ranges_with_nulls")]
    pub ranges_m: Vec<f64>,
    /// Smallest valid range, metres.
    pub range_min_m: f64,
    /// Largest valid range, metres.
    pub range_max_m: f64,
}

/// Reads ranges where `null` (how JSON writes NaN) means "no return".
fn ranges_with_nulls<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<Vec<f64>, D::Error> {
    let ranges: Vec<Option<f64>> = Deserialize::deserialize(deserializer)?;
    Ok(ranges.into_iter().map(|r| r.unwrap_or(f64::NAN)).collect())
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

/// The range of the scan along `bearing_rad` (sensor frame, counter-clockwise from x): the median
/// of the valid returns within ±`half_width_rad` of it. `None` when no valid return is there.
///
/// ```
/// use omobot_core::{LaserScan, range_along};
/// let scan = LaserScan {
///     angle_min_rad: -0.2,
///     angle_increment_rad: 0.1,
///     ranges_m: vec![5.0, 2.1, 2.0, 1.9, f64::NAN], // -0.2 … 0.2 rad
///     range_min_m: 0.02,
///     range_max_m: 12.0,
/// };
/// assert_eq!(range_along(&scan, 0.0, 0.15), Some(2.0));
/// assert_eq!(range_along(&scan, 0.2, 0.01), None);
/// ```
pub fn range_along(scan: &LaserScan, bearing_rad: f64, half_width_rad: f64) -> Option<f64> {
    if !(bearing_rad.is_finite() && half_width_rad.is_finite() && scan.angle_min_rad.is_finite() && scan.angle_increment_rad.is_finite()) {
        return None;
    }
    let mut inside: Vec<f64> = scan
        .ranges_m
        .iter()
        .enumerate()
        .filter(|&(i, &r)| {
            let angle = scan.angle_min_rad + scan.angle_increment_rad * i as f64;
            r.is_finite()
                && r >= scan.range_min_m
                && r <= scan.range_max_m
                && crate::angle::wrap_to_pi(angle - bearing_rad).abs() <= half_width_rad.abs()
        })
        .map(|(_, &r)| r)
        .collect();
    if inside.is_empty() {
        return None;
    }
    inside.sort_by(f64::total_cmp);
    Some(inside[inside.len() / 2])
}

/// Whether a scan looks like a real turn of a LiDAR: at least a tenth of its rays have valid
/// returns, and neighbouring valid returns mostly agree (median jump at most `max_median_jump_m`).
/// A corrupted turn — random ranges — fails the second test; a real one, whose neighbours lie
/// on the same surfaces, passes it.
///
/// ```
/// use omobot_core::{LaserScan, scan_is_plausible};
/// let wall = LaserScan { angle_min_rad: -0.5, angle_increment_rad: 0.01, ranges_m: (0..100).map(|i| 2.0 + 0.002 * i as f64).collect(), range_min_m: 0.02, range_max_m: 12.0 };
/// assert!(scan_is_plausible(&wall, 0.3));
/// let noise = LaserScan { ranges_m: (0..100).map(|i| if i % 2 == 0 { 1.0 } else { 9.0 }).collect(), ..wall };
/// assert!(!scan_is_plausible(&noise, 0.3));
/// ```
pub fn scan_is_plausible(scan: &LaserScan, max_median_jump_m: f64) -> bool {
    let valid = |r: f64| r.is_finite() && r >= scan.range_min_m && r <= scan.range_max_m;
    let n_valid = scan.ranges_m.iter().filter(|r| valid(**r)).count();
    if scan.ranges_m.is_empty() || n_valid * 10 < scan.ranges_m.len() {
        return false;
    }
    let mut jumps: Vec<f64> = scan.ranges_m.windows(2).filter(|w| valid(w[0]) && valid(w[1])).map(|w| (w[0] - w[1]).abs()).collect();
    if jumps.is_empty() {
        return false;
    }
    let mid = jumps.len() / 2;
    let (_, median, _) = jumps.select_nth_unstable_by(mid, f64::total_cmp);
    *median <= max_median_jump_m
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn regression_a_scan_with_no_returns_reads_back_from_json() {
        let scan = LaserScan {
            angle_min_rad: -0.1,
            angle_increment_rad: 0.1,
            ranges_m: vec![1.5, f64::NAN, f64::INFINITY],
            range_min_m: 0.02,
            range_max_m: 12.0,
        };
        let json = serde_json::to_string(&scan).unwrap();
        assert!(json.contains("null"), "{json}");
        let back: LaserScan = serde_json::from_str(&json).unwrap();
        assert_eq!(back.ranges_m[0], 1.5);
        assert!(back.ranges_m[1].is_nan() && back.ranges_m[2].is_nan());
    }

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
