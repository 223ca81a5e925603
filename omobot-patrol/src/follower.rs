//! Path following for the holonomic mecanum base: steer toward a look-ahead point on the path in
//! the robot frame (x and y at once, no turning needed to translate), turn toward the direction of
//! travel, slow down near the goal, and respect the speed limits of `omobot.yaml`.

use omobot_core::wrap_to_pi;
use omobot_drive::{BodyTwist, Pose2, RobotConfig};

/// Limits and gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerConfig {
    /// Largest |vx|, m/s (omobot.yaml: 0.14).
    pub max_vx_m_s: f64,
    /// Largest |vy|, m/s (0.14).
    pub max_vy_m_s: f64,
    /// Largest |ω|, rad/s (0.7).
    pub max_wz_rad_s: f64,
    /// Look-ahead distance along the path, metres.
    pub lookahead_m: f64,
    /// Goal reached within this distance, metres.
    pub goal_tolerance_m: f64,
    /// Heading gain, 1/s.
    pub heading_gain: f64,
}

impl FollowerConfig {
    /// The default gains within a robot's speed limits.
    pub fn for_robot(robot: &RobotConfig) -> Self {
        Self {
            max_vx_m_s: robot.max_speed_x_m_s,
            max_vy_m_s: robot.max_speed_y_m_s,
            max_wz_rad_s: robot.max_speed_w_rad_s,
            lookahead_m: 0.35,
            goal_tolerance_m: 0.08,
            heading_gain: 1.2,
        }
    }
}

impl Default for FollowerConfig {
    /// The Omobot robot's limits ([`RobotConfig::default`]).
    fn default() -> Self {
        Self::for_robot(&RobotConfig::default())
    }
}

/// Follows one path.
#[derive(Debug, Clone)]
pub struct PathFollower {
    path: Vec<(f64, f64)>,
    /// Index of the segment being followed.
    segment: usize,
    config: FollowerConfig,
}

/// What the follower asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FollowCommand {
    /// Drive with this twist (robot frame).
    Drive(BodyTwist),
    /// The goal is reached.
    Arrived,
}

fn closest_on_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> ((f64, f64), f64) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 { (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / l2).clamp(0.0, 1.0) } else { 0.0 };
    let q = (a.0 + t * dx, a.1 + t * dy);
    (q, (p.0 - q.0).hypot(p.1 - q.1))
}

impl PathFollower {
    /// A follower for a path of map-frame points.
    pub fn new(path: Vec<(f64, f64)>, config: FollowerConfig) -> Self {
        Self { path, segment: 0, config }
    }

    /// The path.
    pub fn path(&self) -> &[(f64, f64)] {
        &self.path
    }

    /// Distance from the pose to the path's end, metres.
    pub fn distance_to_goal_m(&self, pose: &Pose2) -> f64 {
        self.path.last().map_or(0.0, |g| (g.0 - pose.x_m).hypot(g.1 - pose.y_m))
    }

    /// Distance from the pose to the nearest point of the path ahead, metres.
    pub fn cross_track_m(&self, pose: &Pose2) -> f64 {
        let p = (pose.x_m, pose.y_m);
        self.path.windows(2).skip(self.segment).map(|w| closest_on_segment(p, w[0], w[1]).1).fold(f64::INFINITY, f64::min)
    }

    /// The command for the current pose `T_map_robot`.
    pub fn command(&mut self, pose: &Pose2) -> FollowCommand {
        let Some(&goal) = self.path.last() else { return FollowCommand::Arrived };
        let p = (pose.x_m, pose.y_m);
        let to_goal = (goal.0 - p.0).hypot(goal.1 - p.1);
        if to_goal < self.config.goal_tolerance_m {
            return FollowCommand::Arrived;
        }
        // Advance the segment index to the closest segment ahead (never back).
        if self.path.len() >= 2 {
            let mut best = (self.segment, f64::INFINITY);
            for k in self.segment..self.path.len() - 1 {
                let (_, d) = closest_on_segment(p, self.path[k], self.path[k + 1]);
                if d < best.1 - 1e-9 {
                    best = (k, d);
                }
            }
            self.segment = best.0;
        }
        // Look-ahead point: walk the path from the closest point.
        let target = self.lookahead_point(p);
        let (dx, dy) = (target.0 - p.0, target.1 - p.1);
        let (s, c) = pose.theta_rad.sin_cos();
        // Map → robot frame.
        let (rx, ry) = (c * dx + s * dy, -s * dx + c * dy);
        let dist = rx.hypot(ry).max(1e-9);
        let speed = self.config.max_vx_m_s.min(0.5 * to_goal + 0.03);
        let (mut vx, mut vy) = (speed * rx / dist, speed * ry / dist);
        // Keep the direction while scaling to the per-axis limits.
        let scale = (vx.abs() / self.config.max_vx_m_s).max(vy.abs() / self.config.max_vy_m_s).max(1.0);
        vx /= scale;
        vy /= scale;
        // Face the direction of travel when far from the goal (the camera looks ahead).
        let heading = dy.atan2(dx);
        let err = wrap_to_pi(heading - pose.theta_rad);
        let wz =
            if to_goal > 0.4 { (self.config.heading_gain * err).clamp(-self.config.max_wz_rad_s, self.config.max_wz_rad_s) } else { 0.0 };
        FollowCommand::Drive(BodyTwist { vx_m_s: vx, vy_m_s: vy, wz_rad_s: wz })
    }

    fn lookahead_point(&self, p: (f64, f64)) -> (f64, f64) {
        if self.path.len() < 2 {
            return self.path.first().copied().unwrap_or(p);
        }
        let (a, b) = (self.path[self.segment], self.path[self.segment + 1]);
        let (q, _) = closest_on_segment(p, a, b);
        let mut left = self.config.lookahead_m;
        let mut from = q;
        for k in self.segment..self.path.len() - 1 {
            let to = self.path[k + 1];
            let seg = (to.0 - from.0).hypot(to.1 - from.1);
            if seg >= left {
                let t = left / seg.max(1e-12);
                return (from.0 + t * (to.0 - from.0), from.1 + t * (to.1 - from.1));
            }
            // Do not cut a sharp corner: aim at the vertex itself.
            if let Some(&next) = self.path.get(k + 2) {
                let turn = wrap_to_pi((next.1 - to.1).atan2(next.0 - to.0) - (to.1 - self.path[k].1).atan2(to.0 - self.path[k].0));
                if turn.abs() > 0.5 {
                    return to;
                }
            }
            left -= seg;
            from = to;
        }
        *self.path.last().unwrap_or(&p)
    }
}

/// A twist that turns in place toward `target_theta_rad` (zero when within `tolerance_rad`).
pub fn turn_toward(pose: &Pose2, target_theta_rad: f64, max_wz_rad_s: f64, tolerance_rad: f64) -> Option<BodyTwist> {
    let err = wrap_to_pi(target_theta_rad - pose.theta_rad);
    (err.abs() > tolerance_rad).then(|| BodyTwist { vx_m_s: 0.0, vy_m_s: 0.0, wz_rad_s: (1.5 * err).clamp(-max_wz_rad_s, max_wz_rad_s) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn follows_a_corner_path_to_the_goal_within_limits() {
        let mut f = PathFollower::new(vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)], FollowerConfig::default());
        let mut pose = Pose2::new(0.0, 0.0, 0.0);
        let mut arrived = false;
        for _ in 0..3000 {
            match f.command(&pose) {
                FollowCommand::Arrived => {
                    arrived = true;
                    break;
                }
                FollowCommand::Drive(t) => {
                    assert!(t.vx_m_s.abs() <= 0.14 + 1e-9 && t.vy_m_s.abs() <= 0.14 + 1e-9 && t.wz_rad_s.abs() <= 0.7 + 1e-9);
                    assert!(f.cross_track_m(&pose) < 0.2);
                    pose = pose.integrate(&t, 0.05);
                }
            }
        }
        assert!(arrived);
        assert!((pose.x_m - 1.0).hypot(pose.y_m - 1.0) < 0.08);
    }

    #[test]
    fn turns_toward_a_heading_only_outside_the_tolerance() {
        assert!(turn_toward(&Pose2::new(0.0, 0.0, 0.0), 0.01, 0.7, 0.05).is_none());
        assert!(turn_toward(&Pose2::new(0.0, 0.0, 0.0), 1.0, 0.7, 0.05).unwrap().wz_rad_s > 0.0);
    }
}
