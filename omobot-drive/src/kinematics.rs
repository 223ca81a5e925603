//! Mecanum inverse and forward kinematics, as in the Omobot paper.
//!
//! With wheel radius r and R = half length + half width (wheel-centre offsets `wheel_center_x` +
//! `wheel_center_y`):
//!
//! ```text
//! r·ω_FL = vx + vy − R·ωz      r·ω_FR = vx − vy + R·ωz
//! r·ω_RL = vx − vy − R·ωz      r·ω_RR = vx + vy + R·ωz
//! ```
//!
//! x forward, y left, ωz counter-clockwise: on the Omobot's roller arrangement, FL and RR rolling
//! forward with FR and RL rolling backward moves the robot left (the paper's equations and the
//! robot's own conversion script agree). Forward kinematics is the least-squares inverse of this
//! 4×3 map, which for this matrix is exactly (r/4)·Jᵀ.

use serde::{Deserialize, Serialize};

/// A planar body velocity in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BodyTwist {
    /// Forward speed, m/s.
    pub vx_m_s: f64,
    /// Leftward speed, m/s.
    pub vy_m_s: f64,
    /// Yaw rate, rad/s (counter-clockwise).
    pub wz_rad_s: f64,
}

/// Angular speeds of the four wheels, rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WheelSpeeds {
    /// Front left.
    pub fl_rad_s: f64,
    /// Front right.
    pub fr_rad_s: f64,
    /// Rear left.
    pub rl_rad_s: f64,
    /// Rear right.
    pub rr_rad_s: f64,
}

impl WheelSpeeds {
    /// As an array in FL, FR, RL, RR order.
    pub fn to_array(&self) -> [f64; 4] {
        [self.fl_rad_s, self.fr_rad_s, self.rl_rad_s, self.rr_rad_s]
    }

    /// From an array in FL, FR, RL, RR order.
    pub fn from_array(a: [f64; 4]) -> Self {
        Self { fl_rad_s: a[0], fr_rad_s: a[1], rl_rad_s: a[2], rr_rad_s: a[3] }
    }
}

/// Mecanum base geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MecanumGeometry {
    /// Wheel radius r, metres.
    pub wheel_radius_m: f64,
    /// Distance from the centre to the wheel axles along x, metres.
    pub half_length_m: f64,
    /// Distance from the centre to the wheels along y, metres.
    pub half_width_m: f64,
}

impl Default for MecanumGeometry {
    /// The Omobot robot (`omobot.yaml`: r = 0.0395 m, 0.0825 m, 0.1185 m).
    fn default() -> Self {
        Self { wheel_radius_m: 0.0395, half_length_m: 0.0825, half_width_m: 0.1185 }
    }
}

impl MecanumGeometry {
    /// R = half length + half width, metres.
    pub fn lever_m(&self) -> f64 {
        self.half_length_m + self.half_width_m
    }

    /// The 4×3 map J with r·ω = J·(vx, vy, ωz), rows FL, FR, RL, RR.
    pub fn jacobian(&self) -> [[f64; 3]; 4] {
        let l = self.lever_m();
        [[1.0, 1.0, -l], [1.0, -1.0, l], [1.0, -1.0, -l], [1.0, 1.0, l]]
    }

    /// Inverse kinematics: wheel speeds for a body twist.
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use omobot_drive::{BodyTwist, MecanumGeometry};
    /// let g = MecanumGeometry::default();
    /// let w = g.inverse(&BodyTwist { vx_m_s: 0.1, vy_m_s: 0.0, wz_rad_s: 0.0 });
    /// assert_relative_eq!(w.fl_rad_s, 0.1 / 0.0395, epsilon = 1e-12);
    /// assert_relative_eq!(w.fl_rad_s, w.rr_rad_s, epsilon = 1e-12);
    /// ```
    pub fn inverse(&self, twist: &BodyTwist) -> WheelSpeeds {
        let j = self.jacobian();
        let v = [twist.vx_m_s, twist.vy_m_s, twist.wz_rad_s];
        let w = j.map(|row| (row[0] * v[0] + row[1] * v[1] + row[2] * v[2]) / self.wheel_radius_m);
        WheelSpeeds::from_array(w)
    }

    /// Forward kinematics: the body twist that best explains four wheel speeds (least squares,
    /// `(JᵀJ)⁻¹Jᵀ·r·ω`, which equals `(r/4)·diag(1, 1, 1/R²)·Jᵀ·ω` for this J).
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use omobot_drive::{BodyTwist, MecanumGeometry};
    /// let g = MecanumGeometry::default();
    /// let t = BodyTwist { vx_m_s: 0.05, vy_m_s: -0.03, wz_rad_s: 0.4 };
    /// let back = g.forward(&g.inverse(&t));
    /// assert_relative_eq!(back.vy_m_s, t.vy_m_s, epsilon = 1e-12);
    /// assert_relative_eq!(back.wz_rad_s, t.wz_rad_s, epsilon = 1e-12);
    /// ```
    pub fn forward(&self, wheels: &WheelSpeeds) -> BodyTwist {
        let j = self.jacobian();
        let w = wheels.to_array();
        let r = self.wheel_radius_m;
        let l = self.lever_m();
        let mut jt_w = [0.0; 3];
        for (row, wi) in j.iter().zip(w) {
            for (acc, jv) in jt_w.iter_mut().zip(row) {
                *acc += jv * wi;
            }
        }
        // JᵀJ = diag(4, 4, 4R²).
        BodyTwist { vx_m_s: r * jt_w[0] / 4.0, vy_m_s: r * jt_w[1] / 4.0, wz_rad_s: r * jt_w[2] / (4.0 * l * l) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// FK(IK(v)) = v for any twist and any positive geometry.
        #[test]
        fn forward_inverts_inverse(vx in -1.0..1.0f64, vy in -1.0..1.0f64, wz in -3.0..3.0f64, r in 0.01..0.2f64, lx in 0.02..0.5f64, ly in 0.02..0.5f64) {
            let g = MecanumGeometry { wheel_radius_m: r, half_length_m: lx, half_width_m: ly };
            let t = BodyTwist { vx_m_s: vx, vy_m_s: vy, wz_rad_s: wz };
            let b = g.forward(&g.inverse(&t));
            prop_assert!((b.vx_m_s - vx).abs() < 1e-9 && (b.vy_m_s - vy).abs() < 1e-9 && (b.wz_rad_s - wz).abs() < 1e-9);
        }

        /// FK is the least-squares solution: its residual is orthogonal to J's columns.
        #[test]
        fn forward_is_least_squares(w in proptest::array::uniform4(-5.0..5.0f64)) {
            let g = MecanumGeometry::default();
            let ws = WheelSpeeds::from_array(w);
            let t = g.forward(&ws);
            let fitted = g.inverse(&t).to_array();
            let j = g.jacobian();
            for c in 0..3 {
                let dot: f64 = j.iter().zip(w.iter().zip(&fitted)).map(|(row, (wi, fi))| row[c] * (wi - fi)).sum();
                prop_assert!(dot.abs() < 1e-9);
            }
        }
    }

    #[test]
    fn signs_follow_the_paper() {
        let g = MecanumGeometry::default();
        let left = g.inverse(&BodyTwist { vx_m_s: 0.0, vy_m_s: 0.1, wz_rad_s: 0.0 });
        assert!(left.fl_rad_s > 0.0 && left.rr_rad_s > 0.0 && left.fr_rad_s < 0.0 && left.rl_rad_s < 0.0);
        let ccw = g.inverse(&BodyTwist { vx_m_s: 0.0, vy_m_s: 0.0, wz_rad_s: 0.5 });
        assert!(ccw.fr_rad_s > 0.0 && ccw.rr_rad_s > 0.0 && ccw.fl_rad_s < 0.0 && ccw.rl_rad_s < 0.0);
    }
}
