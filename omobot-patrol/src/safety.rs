//! The LiDAR safety stop: the commanded motion is refused when a return lies inside the robot's
//! body plus a stop margin in the direction it is about to move (or anywhere inside the body).
//!
//! With a [`Footprint`] (the Omobot robot's default) the body is that polygon: the motion is
//! refused when a return would come inside the (padded) footprint as it moves `stop_margin_m`
//! along the commanded direction and turns with it (a square's corners sweep its circumscribed
//! circle, so turning in place is checked too), unless the motion takes the body away from it.
//! Without one the body is the disc of `body_radius_m`, and turning in place is always allowed.
//!
//! While the robot drives onto its dock ([`check_docking`], the final approach), the dock itself
//! is a return right where it must go: returns within `dock_collision_threshold_m` of the dock's
//! expected position (`dock_ahead_m` ahead of the docked pose, placed from the robot's pose
//! estimate) are not obstacles, as Nav2's docking server ignores the dock within its
//! `dock_collision_threshold`; everything else (a person, a wall, a chair in the way) still stops
//! the robot.

use omobot_core::LaserScan;
use omobot_drive::{BodyTwist, Pose2, RobotConfig};

use crate::dock_body::DockBody;
use crate::footprint::Footprint;

/// The default dock region's margin beyond the Omobot dock's box: the pose estimate's error at
/// the dock (a few centimetres of position, a degree of heading over the metre to the dock) and
/// the LiDAR's noise (σ = 1 cm), metres.
const DOCK_REGION_MARGIN_M: f64 = 0.07;

/// Poses checked along the stop margin's sweep.
const SWEEP_STEPS: usize = 4;

/// Safety settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// The robot's body (`None`: the disc of `body_radius_m`).
    pub footprint: Option<Footprint>,
    /// Margin kept around the footprint's polygon, metres.
    pub footprint_padding_m: f64,
    /// Robot body radius (disc mode), metres (omobot.yaml: 0.274).
    pub body_radius_m: f64,
    /// Extra distance ahead of the motion that must be clear, metres.
    pub stop_margin_m: f64,
    /// Half-width of the cone around the direction of motion that is checked, radians.
    pub cone_half_angle_rad: f64,
    /// LiDAR position in the robot frame (x forward, y left), metres.
    pub lidar_offset_m: (f64, f64),
    /// During the final dock approach ([`check_docking`]), returns within this distance of the
    /// dock's expected position are the dock, not obstacles, metres (0: none are ignored).
    pub dock_collision_threshold_m: f64,
    /// The dock's expected position (the centre of what the LiDAR sees of it): this far ahead
    /// of the docked pose along the docked heading, metres.
    pub dock_ahead_m: f64,
}

impl SafetyConfig {
    /// The default margins around a robot's body: its footprint ([`Footprint::omobot`]) padded
    /// by 1 cm, a 4 cm stop margin.
    pub fn for_robot(robot: &RobotConfig) -> Self {
        Self {
            footprint: Some(Footprint::omobot()),
            footprint_padding_m: 0.01,
            body_radius_m: robot.body_radius_m,
            stop_margin_m: 0.04,
            // Everything the motion gets closer to (bearing within 90° of it): a 60° cone let the
            // body graze a person lying beside the path (soak seed 1, round 287).
            cone_half_angle_rad: 88f64.to_radians(),
            lidar_offset_m: (0.108, 0.0),
            // The Omobot dock's box ([`DockBody::omobot`]): its centre 0.269 m ahead of the docked
            // pose, every point of it within 0.13 m of that, plus 7 cm for the pose estimate and
            // the LiDAR's noise: 0.20 m. The region reaches back to 0.07 m ahead of the docked
            // pose (the space the robot's own front takes in its last 8 cm of travel) and 0.20 m
            // to either side of the docking axis; a return anywhere else still stops the robot.
            dock_collision_threshold_m: DockBody::omobot().half_diagonal_m() + DOCK_REGION_MARGIN_M,
            dock_ahead_m: DockBody::omobot().centre_ahead_m(),
        }
    }
}

impl Default for SafetyConfig {
    /// The Omobot robot's body ([`RobotConfig::default`]) and dock ([`DockBody::omobot`]).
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
/// NaN or out-of-range returns are ignored. With a footprint, a return blocks when the padded
/// polygon, moved `stop_margin_m` along the command (and turned with it), would hold it and
/// hold it deeper than now; without one, turning in place is always allowed (the body is round).
pub fn check(scan: &LaserScan, twist: &BodyTwist, config: &SafetyConfig) -> SafetyVerdict {
    check_ignoring(scan, twist, config, None)
}

/// [`check`] while driving onto the dock at `t_map_dock` (the docked pose), the robot at
/// `t_map_robot` (its pose estimate): returns within `config.dock_collision_threshold_m` of the
/// dock's expected position (`config.dock_ahead_m` ahead of the docked pose) are ignored.
pub fn check_docking(scan: &LaserScan, twist: &BodyTwist, config: &SafetyConfig, t_map_robot: &Pose2, t_map_dock: &Pose2) -> SafetyVerdict {
    let radius_m = config.dock_collision_threshold_m;
    if !(radius_m.is_finite() && radius_m > 0.0) {
        return check(scan, twist, config);
    }
    // The dock's position on the map, then in the robot frame.
    let centre_m = t_map_robot.to_local(t_map_dock.to_world((config.dock_ahead_m, 0.0)));
    check_ignoring(scan, twist, config, Some(Ignored { centre_m, radius_m }))
}

/// A disc of the robot frame whose returns are not obstacles.
#[derive(Clone, Copy)]
struct Ignored {
    centre_m: (f64, f64),
    radius_m: f64,
}

fn check_ignoring(scan: &LaserScan, twist: &BodyTwist, config: &SafetyConfig, ignored: Option<Ignored>) -> SafetyVerdict {
    match &config.footprint {
        Some(f) => check_footprint(scan, twist, f, config, ignored),
        None => check_disc(scan, twist, config, ignored),
    }
}

/// The returns of a scan in the robot frame (finite, in range, outside the `ignored` disc).
fn returns(scan: &LaserScan, lidar_offset_m: (f64, f64), ignored: Option<Ignored>) -> impl Iterator<Item = (f64, f64)> + '_ {
    scan.ranges_m
        .iter()
        .enumerate()
        .filter(|(_, r)| r.is_finite() && **r >= scan.range_min_m && **r <= scan.range_max_m)
        .map(move |(k, &r)| {
            let a = scan.angle_min_rad + k as f64 * scan.angle_increment_rad;
            (lidar_offset_m.0 + r * a.cos(), lidar_offset_m.1 + r * a.sin())
        })
        .filter(move |&(x, y)| ignored.is_none_or(|i| (x - i.centre_m.0).hypot(y - i.centre_m.1) > i.radius_m))
}

fn check_footprint(
    scan: &LaserScan,
    twist: &BodyTwist,
    footprint: &Footprint,
    config: &SafetyConfig,
    ignored: Option<Ignored>,
) -> SafetyVerdict {
    let speed = twist.vx_m_s.hypot(twist.vy_m_s);
    let margin = config.stop_margin_m.max(0.0);
    if (speed < 1e-6 && twist.wz_rad_s.abs() < 1e-6) || margin <= 0.0 {
        return SafetyVerdict::Clear;
    }
    // The sweep: `margin` along the motion, the turn over the same time (at most the turn that
    // moves the farthest corner by `margin`).
    let (tx, ty) = if speed >= 1e-6 { (twist.vx_m_s / speed * margin, twist.vy_m_s / speed * margin) } else { (0.0, 0.0) };
    let max_turn = margin / footprint.circumscribed_radius_m();
    let turn = if speed >= 1e-6 { (twist.wz_rad_s * margin / speed).clamp(-max_turn, max_turn) } else { max_turn.copysign(twist.wz_rad_s) };
    let poses: Vec<(f64, f64, f64, f64)> = (1..=SWEEP_STEPS)
        .map(|k| {
            let s = k as f64 / SWEEP_STEPS as f64;
            let (sn, cs) = (turn * s).sin_cos();
            (tx * s, ty * s, sn, cs)
        })
        .collect();
    let pad = config.footprint_padding_m;
    let mut worst: Option<(f64, f64)> = None;
    for (x, y) in returns(scan, config.lidar_offset_m, ignored) {
        let d = x.hypot(y);
        if d > footprint.circumscribed_radius_m() + pad + margin || worst.is_some_and(|w| d >= w.0) {
            continue;
        }
        let now = footprint.signed_distance_m((x, y)) - pad;
        let hit = poses.iter().any(|&(px, py, sn, cs)| {
            let (dx, dy) = (x - px, y - py);
            let later = footprint.signed_distance_m((cs * dx + sn * dy, -sn * dx + cs * dy)) - pad;
            later < 0.0 && later < now - 1e-9
        });
        if hit {
            worst = Some((d, y.atan2(x)));
        }
    }
    match worst {
        Some((range_m, bearing_rad)) => SafetyVerdict::Blocked { range_m, bearing_rad },
        None => SafetyVerdict::Clear,
    }
}

fn check_disc(scan: &LaserScan, twist: &BodyTwist, config: &SafetyConfig, ignored: Option<Ignored>) -> SafetyVerdict {
    let speed = twist.vx_m_s.hypot(twist.vy_m_s);
    if speed < 1e-6 {
        return SafetyVerdict::Clear;
    }
    let heading = twist.vy_m_s.atan2(twist.vx_m_s);
    let mut worst: Option<(f64, f64)> = None;
    for (x, y) in returns(scan, config.lidar_offset_m, ignored) {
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
        scan_of(&[(angle, range)])
    }

    /// A scan with returns at (bearing, range) and nothing else.
    fn scan_of(returns: &[(f64, f64)]) -> LaserScan {
        let n = 360;
        let inc = std::f64::consts::TAU / n as f64;
        let mut ranges = vec![f64::INFINITY; n];
        for &(angle, range) in returns {
            let k = (((angle + std::f64::consts::PI) / inc).round() as usize) % n;
            ranges[k] = range;
        }
        LaserScan { angle_min_rad: -std::f64::consts::PI, angle_increment_rad: inc, ranges_m: ranges, range_min_m: 0.02, range_max_m: 12.0 }
    }

    #[test]
    fn driving_onto_the_dock_ignores_the_dock_and_nothing_else() {
        use std::f64::consts::PI;
        // The footprint body, LiDAR at the centre; the dock by a wall facing −x (the built-in home's).
        let config = SafetyConfig { lidar_offset_m: (0.0, 0.0), ..SafetyConfig::default() };
        assert!((config.dock_ahead_m - 0.269).abs() < 1e-12);
        assert!((config.dock_collision_threshold_m - 0.1995).abs() < 1e-3, "{}", config.dock_collision_threshold_m);
        let dock = Pose2::new(0.6, 0.6, PI);
        let fwd = BodyTwist { vx_m_s: 0.03, vy_m_s: 0.0, wz_rad_s: 0.0 };
        // 3 cm before the docked pose: the dock's contacts 0.19 m ahead (4 cm from the front side)
        // and the corners of its box, 0.19 m ahead and 7 cm to each side.
        let robot = Pose2::new(0.63, 0.6, PI);
        let contacts = scan_of(&[(0.0, 0.19), (0.07f64.atan2(0.19), 0.07f64.hypot(0.19)), (-0.07f64.atan2(0.19), 0.07f64.hypot(0.19))]);
        assert!(matches!(check(&contacts, &fwd, &config), SafetyVerdict::Blocked { .. }), "the plain stop holds the robot");
        assert_eq!(check_docking(&contacts, &fwd, &config, &robot, &dock), SafetyVerdict::Clear);
        // The same with the estimate 4 cm and 2° off.
        let off = Pose2::new(0.67, 0.64, PI + 2f64.to_radians());
        assert_eq!(check_docking(&contacts, &fwd, &config, &off, &dock), SafetyVerdict::Clear);
        // No region (threshold 0), or the dock elsewhere on the map: the contacts stop it.
        let plain = SafetyConfig { dock_collision_threshold_m: 0.0, ..config };
        assert!(matches!(check_docking(&contacts, &fwd, &plain, &robot, &dock), SafetyVerdict::Blocked { .. }));
        let elsewhere = Pose2::new(3.0, 0.6, PI);
        assert!(matches!(check_docking(&contacts, &fwd, &config, &robot, &elsewhere), SafetyVerdict::Blocked { .. }));
        // A foot beside the robot's path, in the same scan as the dock: it still stops the robot.
        let foot = scan_of(&[(0.0, 0.19), (1.0, 0.2)]);
        let left = BodyTwist { vx_m_s: 0.02, vy_m_s: 0.02, wz_rad_s: 0.0 };
        let verdict = check_docking(&foot, &left, &config, &robot, &dock);
        assert!(matches!(verdict, SafetyVerdict::Blocked { bearing_rad, .. } if (bearing_rad - 1.0).abs() < 0.01), "{verdict:?}");
        // 0.4 m before the dock, a chair leg 0.18 m ahead (0.49 m from the dock's position) stops it.
        let far = Pose2::new(1.0, 0.6, PI);
        let chair = scan_with(0.0, 0.18);
        let verdict = check_docking(&chair, &fwd, &config, &far, &dock);
        assert!(matches!(verdict, SafetyVerdict::Blocked { range_m, .. } if (range_m - 0.18).abs() < 1e-9), "{verdict:?}");
        // Just outside the region (0.21 m from the dock's position, in front of the contacts): blocks.
        let near = Pose2::new(0.6 + 0.18 + 0.21 - 0.269, 0.6, PI);
        let in_front = scan_with(0.0, 0.18);
        assert!(matches!(check_docking(&in_front, &fwd, &config, &near, &dock), SafetyVerdict::Blocked { .. }));
        // The disc body too.
        let disc = SafetyConfig { footprint: None, ..config };
        let far_contacts = scan_with(0.0, 0.29);
        assert!(matches!(check(&far_contacts, &fwd, &disc), SafetyVerdict::Blocked { .. }));
        assert_eq!(check_docking(&far_contacts, &fwd, &disc, &Pose2::new(0.73, 0.6, PI), &dock), SafetyVerdict::Clear);
        assert!(matches!(check_docking(&chair, &fwd, &disc, &far, &dock), SafetyVerdict::Blocked { .. }));
    }

    #[test]
    fn regression_a_return_beside_the_motion_blocks_it_when_the_motion_closes_on_it() {
        // The disc body; LiDAR at the centre, so bearings are the robot's.
        let config = SafetyConfig { lidar_offset_m: (0.0, 0.0), footprint: None, ..SafetyConfig::default() };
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
        let disc = SafetyConfig { footprint: None, ..SafetyConfig::default() };
        let s = scan_with(0.0, 0.15); // 0.258 m ahead of the centre
        let fwd = BodyTwist { vx_m_s: 0.1, vy_m_s: 0.0, wz_rad_s: 0.0 };
        assert!(matches!(check(&s, &fwd, &disc), SafetyVerdict::Blocked { .. }));
        let back = BodyTwist { vx_m_s: -0.1, ..fwd };
        assert_eq!(check(&s, &back, &disc), SafetyVerdict::Clear);
        let turn = BodyTwist { vx_m_s: 0.0, vy_m_s: 0.0, wz_rad_s: 0.5 };
        assert_eq!(check(&s, &turn, &disc), SafetyVerdict::Clear);
        let far = scan_with(0.0, 1.0);
        assert_eq!(check(&far, &fwd, &disc), SafetyVerdict::Clear);
        let mut nan = scan_with(0.0, 0.15);
        nan.ranges_m.iter_mut().for_each(|r| *r = f64::NAN);
        assert_eq!(check(&nan, &fwd, &disc), SafetyVerdict::Clear);
    }

    #[test]
    fn the_square_blocks_what_it_would_touch_and_lets_it_pass_beside() {
        // The footprint body (0.30 m square, 1 cm padding, 4 cm stop margin); LiDAR at the centre.
        let config = SafetyConfig { lidar_offset_m: (0.0, 0.0), ..SafetyConfig::default() };
        let fwd = BodyTwist { vx_m_s: 0.1, vy_m_s: 0.0, wz_rad_s: 0.0 };
        let left = BodyTwist { vx_m_s: 0.0, vy_m_s: 0.1, wz_rad_s: 0.0 };
        let turn = BodyTwist { vx_m_s: 0.0, vy_m_s: 0.0, wz_rad_s: 0.5 };
        // 0.18 m ahead: 3 cm from the front side, inside the stop margin.
        let ahead = scan_with(0.0, 0.18);
        assert!(matches!(check(&ahead, &fwd, &config), SafetyVerdict::Blocked { .. }));
        assert_eq!(check(&ahead, &left, &config), SafetyVerdict::Clear);
        // 0.258 m ahead (where the 0.274 m disc stopped): the square has room.
        assert_eq!(check(&scan_with(0.0, 0.258), &fwd, &config), SafetyVerdict::Clear);
        // 2 cm beside the left side: driving along it is fine, toward it is not.
        let beside = scan_with(0.17f64.atan2(0.05), 0.17f64.hypot(0.05));
        assert_eq!(check(&beside, &fwd, &config), SafetyVerdict::Clear);
        assert!(matches!(check(&beside, &left, &config), SafetyVerdict::Blocked { .. }));
        // Turning left in place: a return 34° right of the nose, 0.2 m out, is hit by the
        // front-right corner (0.212 m out); one beyond the circumscribed circle is not.
        let by_corner = scan_with(-0.6, 0.2);
        assert!(matches!(check(&by_corner, &turn, &config), SafetyVerdict::Blocked { .. }));
        assert_eq!(check(&scan_with(0.6, 0.30), &turn, &config), SafetyVerdict::Clear);
        // Leaving a return that is already inside the padding is allowed.
        let touching = scan_with(0.0, 0.155);
        assert_eq!(check(&touching, &BodyTwist { vx_m_s: -0.1, ..fwd }, &config), SafetyVerdict::Clear);
        assert!(matches!(check(&touching, &fwd, &config), SafetyVerdict::Blocked { .. }));
    }
}
