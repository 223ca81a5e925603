//! The LiDAR safety stop: the commanded motion is refused when a return lies inside the robot's
//! body plus a stop margin in the direction it is about to move (or anywhere inside the body).

use omobot_core::LaserScan;
use omobot_drive::{BodyTwist, RobotConfig};

/// Safety settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// Robot body radius, metres (omobot.yaml: 0.274).
    pub body_radius_m: f64,
    /// Extra distance ahead of the motion that must be clear, metres.
    pub stop_margin_m: f64,
    /// Half-width of the cone around the direction of motion that is checked, radians.
    pub cone_half_angle_rad: f64,
    /// LiDAR position in the robot frame (x forward, y left), metres.
    pub lidar_offset_m: (f64, f64),
}

impl SafetyConfig {
    /// The default margins around a robot's body.
    pub fn for_robot(robot: &RobotConfig) -> Self {
        Self {
            body_radius_m: robot.body_radius_m,
            stop_margin_m: 0.04,
            // Everything the motion gets closer to (bearing within 90° of it): a 60° cone let the
            // body graze a person lying beside the path (soak seed 1, round 287).
            cone_half_angle_rad: 88f64.to_radians(),
            lidar_offset_m: (0.108, 0.0),
        }
    }
}

impl Default for SafetyConfig {
    /// The Omobot robot's body ([`RobotConfig::default`]).
    fn default() -> Self {
        Self::for_robot(&RobotConfig::default())
    }
}

/// The verdict on a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SafetyVerdict {
    /// The command may run.
    Clear,
    /// Blocked: the nearest offending return's range from the robot centre and bearing (robot frame).
    Blocked {
        /// Distance from the robot's centre, metres.
        range_m: f64,
        /// Bearing in the robot frame, radians.
        bearing_rad: f64,
    },
}

/// Checks a command against a scan (returns in the LiDAR frame, which is aligned with the robot).
/// Turning in place is always allowed (the body is round); NaN or out-of-range returns are ignored.
pub fn check(scan: &LaserScan, twist: &BodyTwist, config: &SafetyConfig) -> SafetyVerdict {
    let speed = twist.vx_m_s.hypot(twist.vy_m_s);
    if speed < 1e-6 {
        return SafetyVerdict::Clear;
    }
    let heading = twist.vy_m_s.atan2(twist.vx_m_s);
    let mut worst: Option<(f64, f64)> = None;
    for (k, &r) in scan.ranges_m.iter().enumerate() {
        if !(r.is_finite() && r >= scan.range_min_m && r <= scan.range_max_m) {
            continue;
        }
        let a = scan.angle_min_rad + k as f64 * scan.angle_increment_rad;
        let (x, y) = (config.lidar_offset_m.0 + r * a.cos(), config.lidar_offset_m.1 + r * a.sin());
        let d = x.hypot(y);
        let bearing = y.atan2(x);
        let off = omobot_core::wrap_to_pi(bearing - heading).abs();
        let limit = config.body_radius_m + config.stop_margin_m;
        if d < limit && off <= config.cone_half_angle_rad && worst.is_none_or(|w| d < w.0) {
            worst = Some((d, bearing));
        }
    }
    match worst {
        Some((range_m, bearing_rad)) => SafetyVerdict::Blocked { range_m, bearing_rad },
        None => SafetyVerdict::Clear,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan_with(angle: f64, range: f64) -> LaserScan {
        let n = 360;
        let inc = std::f64::consts::TAU / n as f64;
        let mut ranges = vec![f64::INFINITY; n];
        let k = (((angle + std::f64::consts::PI) / inc).round() as usize) % n;
        ranges[k] = range;
        LaserScan { angle_min_rad: -std::f64::consts::PI, angle_increment_rad: inc, ranges_m: ranges, range_min_m: 0.02, range_max_m: 12.0 }
    }

    #[test]
    fn regression_a_return_beside_the_motion_blocks_it_when_the_motion_closes_on_it() {
        // LiDAR at the centre, so bearings are the robot's.
        let config = SafetyConfig { lidar_offset_m: (0.0, 0.0), ..SafetyConfig::default() };
        // A person lying 0.30 m to the front-left (75°): moving forward would graze them.
        let s = scan_with(75f64.to_radians(), 0.30);
        let fwd = BodyTwist { vx_m_s: 0.14, vy_m_s: 0.0, wz_rad_s: 0.0 };
        assert!(matches!(check(&s, &fwd, &config), SafetyVerdict::Blocked { .. }));
        // Moving away from it, or past it once it is behind the robot's side, is allowed.
        let right = BodyTwist { vx_m_s: 0.0, vy_m_s: -0.14, wz_rad_s: 0.0 };
        assert_eq!(check(&s, &right, &config), SafetyVerdict::Clear);
        let behind = scan_with(100f64.to_radians(), 0.30);
        assert_eq!(check(&behind, &fwd, &config), SafetyVerdict::Clear);
    }

    #[test]
    fn blocks_only_motion_toward_a_near_return() {
        let s = scan_with(0.0, 0.15); // 0.258 m ahead of the centre
        let fwd = BodyTwist { vx_m_s: 0.1, vy_m_s: 0.0, wz_rad_s: 0.0 };
        assert!(matches!(check(&s, &fwd, &SafetyConfig::default()), SafetyVerdict::Blocked { .. }));
        let back = BodyTwist { vx_m_s: -0.1, ..fwd };
        assert_eq!(check(&s, &back, &SafetyConfig::default()), SafetyVerdict::Clear);
        let turn = BodyTwist { vx_m_s: 0.0, vy_m_s: 0.0, wz_rad_s: 0.5 };
        assert_eq!(check(&s, &turn, &SafetyConfig::default()), SafetyVerdict::Clear);
        let far = scan_with(0.0, 1.0);
        assert_eq!(check(&far, &fwd, &SafetyConfig::default()), SafetyVerdict::Clear);
        let mut nan = scan_with(0.0, 0.15);
        nan.ranges_m.iter_mut().for_each(|r| *r = f64::NAN);
        assert_eq!(check(&nan, &fwd, &SafetyConfig::default()), SafetyVerdict::Clear);
    }
}
