//! Planar poses and dead reckoning from body twists (exact for a constant twist over a step).

use omobot_core::wrap_to_pi;
use serde::{Deserialize, Serialize};

use crate::kinematics::BodyTwist;

/// A planar pose `T_world_robot`: position in metres, heading in radians.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// x, metres.
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// Heading (yaw), radians, kept in (−π, π] by [`Pose2::integrate`].
    pub theta_rad: f64,
}

impl Pose2 {
    /// A pose.
    pub fn new(x_m: f64, y_m: f64, theta_rad: f64) -> Self {
        Self { x_m, y_m, theta_rad }
    }

    /// The pose after moving with a constant body twist for `dt_s` seconds: the exact solution
    /// of ẋ = R(θ)·v, θ̇ = ω (a circular arc; a straight segment when ω = 0).
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use omobot_drive::{BodyTwist, Pose2};
    /// // Half a circle of radius 1 m: v = 1 m/s forward, ω = 1 rad/s, for π seconds.
    /// let p = Pose2::default().integrate(&BodyTwist { vx_m_s: 1.0, vy_m_s: 0.0, wz_rad_s: 1.0 }, std::f64::consts::PI);
    /// assert_relative_eq!(p.x_m, 0.0, epsilon = 1e-12);
    /// assert_relative_eq!(p.y_m, 2.0, epsilon = 1e-12);
    /// ```
    pub fn integrate(&self, twist: &BodyTwist, dt_s: f64) -> Self {
        let dth = twist.wz_rad_s * dt_s;
        // Body-frame displacement of the arc: V(dθ)·v·dt, with V = [[s, −c], [c, s]] / dθ terms.
        let (s, c) = if dth.abs() < 1e-9 { (1.0 - dth * dth / 6.0, dth / 2.0) } else { (dth.sin() / dth, (1.0 - dth.cos()) / dth) };
        let (vx, vy) = (twist.vx_m_s * dt_s, twist.vy_m_s * dt_s);
        let dx_body = s * vx - c * vy;
        let dy_body = c * vx + s * vy;
        let (st, ct) = self.theta_rad.sin_cos();
        Self {
            x_m: self.x_m + ct * dx_body - st * dy_body,
            y_m: self.y_m + st * dx_body + ct * dy_body,
            theta_rad: wrap_to_pi(self.theta_rad + dth),
        }
    }

    /// Distance to another pose's position, metres.
    pub fn distance_m(&self, other: &Self) -> f64 {
        (self.x_m - other.x_m).hypot(self.y_m - other.y_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn straight_line_closed_form() {
        let t = BodyTwist { vx_m_s: 0.1, vy_m_s: 0.05, wz_rad_s: 0.0 };
        let mut p = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        for _ in 0..100 {
            p = p.integrate(&t, 0.1);
        }
        // Heading +90°: body x is world +y, body y is world −x.
        assert!((p.x_m - (1.0 - 0.5)).abs() < 1e-9 && (p.y_m - (2.0 + 1.0)).abs() < 1e-9);
    }

    #[test]
    fn pure_rotation_stays_in_place() {
        let t = BodyTwist { vx_m_s: 0.0, vy_m_s: 0.0, wz_rad_s: 0.7 };
        let mut p = Pose2::new(0.3, -0.2, 0.0);
        for _ in 0..10 {
            p = p.integrate(&t, 0.1);
        }
        assert!((p.x_m - 0.3).abs() < 1e-12 && (p.y_m + 0.2).abs() < 1e-12);
        assert!((p.theta_rad - 0.7).abs() < 1e-12);
    }

    proptest! {
        /// Many small steps of a constant twist equal one big step (exactness).
        #[test]
        fn steps_compose(vx in -0.5..0.5f64, vy in -0.5..0.5f64, wz in -2.0..2.0f64, n in 1usize..50) {
            let t = BodyTwist { vx_m_s: vx, vy_m_s: vy, wz_rad_s: wz };
            let one = Pose2::default().integrate(&t, 1.0);
            let mut many = Pose2::default();
            for _ in 0..n {
                many = many.integrate(&t, 1.0 / n as f64);
            }
            prop_assert!(one.distance_m(&many) < 1e-9);
        }
    }
}
