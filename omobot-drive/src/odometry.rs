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

    /// `self ∘ other`: with `self` = `T_a_b` and `other` = `T_b_c`, the pose `T_a_c`.
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use omobot_drive::Pose2;
    /// let t_map_odom = Pose2::new(1.0, 0.0, std::f64::consts::FRAC_PI_2);
    /// let t_odom_base = Pose2::new(2.0, 0.0, 0.0);
    /// let t_map_base = t_map_odom.compose(&t_odom_base);
    /// assert_relative_eq!(t_map_base.x_m, 1.0, epsilon = 1e-12);
    /// assert_relative_eq!(t_map_base.y_m, 2.0, epsilon = 1e-12);
    /// // `between` undoes it.
    /// let back = t_map_odom.between(&t_map_base);
    /// assert_relative_eq!(back.x_m, 2.0, epsilon = 1e-12);
    /// assert_relative_eq!(t_map_base.compose(&t_map_base.inverse()).x_m, 0.0, epsilon = 1e-12);
    /// ```
    pub fn compose(&self, other: &Self) -> Self {
        let (x_m, y_m) = self.to_world((other.x_m, other.y_m));
        Self { x_m, y_m, theta_rad: wrap_to_pi(self.theta_rad + other.theta_rad) }
    }

    /// `self⁻¹ ∘ other`: `other` seen from `self` (both in one frame).
    pub fn between(&self, other: &Self) -> Self {
        let (x_m, y_m) = self.to_local((other.x_m, other.y_m));
        Self { x_m, y_m, theta_rad: wrap_to_pi(other.theta_rad - self.theta_rad) }
    }

    /// `self⁻¹`: with `self` = `T_a_b`, the pose `T_b_a`.
    pub fn inverse(&self) -> Self {
        self.between(&Self::default())
    }

    /// A point of this pose's frame (x forward, y left), in the frame the pose is given in, metres.
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use omobot_drive::Pose2;
    /// let t_map_robot = Pose2::new(1.0, 1.0, std::f64::consts::PI);
    /// let (x, y) = t_map_robot.to_world((0.5, 0.0)); // half a metre ahead of the robot
    /// assert_relative_eq!(x, 0.5, epsilon = 1e-12);
    /// assert_relative_eq!(y, 1.0, epsilon = 1e-12);
    /// let (lx, ly) = t_map_robot.to_local((x, y));
    /// assert_relative_eq!(lx, 0.5, epsilon = 1e-12);
    /// assert_relative_eq!(ly, 0.0, epsilon = 1e-12);
    /// ```
    pub fn to_world(&self, (x, y): (f64, f64)) -> (f64, f64) {
        let (s, c) = self.theta_rad.sin_cos();
        (self.x_m + c * x - s * y, self.y_m + s * x + c * y)
    }

    /// A point of the frame the pose is given in, in this pose's frame (x forward, y left), metres.
    pub fn to_local(&self, (x, y): (f64, f64)) -> (f64, f64) {
        let (s, c) = self.theta_rad.sin_cos();
        let (dx, dy) = (x - self.x_m, y - self.y_m);
        (c * dx + s * dy, -s * dx + c * dy)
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
