//! A kinematic mecanum base with realistic, seeded wheel error, for the docking simulator: the
//! commanded body twist goes through the inverse kinematics to wheel speeds, each wheel gets a
//! per-run scale error (calibration mismatch, tyre wear, steady slip), a per-step multiplicative
//! noise (slip), a dead band (small commands do not move the wheel) and a first-order lag, and the
//! body moves by the forward kinematics ([`omobot_drive::MecanumGeometry`]) and exact arc
//! integration ([`Pose2::integrate`]). The ground truth the trials are scored against.

use omobot_drive::{BodyTwist, MecanumGeometry, Pose2, WheelSpeeds};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The wheel error model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipModel {
    /// Standard deviation of each wheel's per-run speed scale error (e.g. 0.03 = 3 %).
    pub scale_sd: f64,
    /// Standard deviation of each wheel's per-step multiplicative speed noise.
    pub noise_sd: f64,
    /// Commanded wheel speeds below this do not turn the wheel, rad/s.
    pub dead_band_rad_s: f64,
    /// Wheel time constant, seconds.
    pub tau_s: f64,
}

impl Default for SlipModel {
    /// 3 % scale error, 3 % step noise, a 0.1 rad/s (4 mm/s at the rim) dead band and the
    /// 0.05 s lag of [`omobot_drive::DriveSim`].
    fn default() -> Self {
        Self { scale_sd: 0.03, noise_sd: 0.03, dead_band_rad_s: 0.1, tau_s: 0.05 }
    }
}

/// The simulated base: its true pose `T_dock_robot` and wheel state.
#[derive(Debug, Clone)]
pub struct SlippyBase {
    geometry: MecanumGeometry,
    model: SlipModel,
    scales: [f64; 4],
    wheels: [f64; 4],
    noise: Normal<f64>,
    rng: ChaCha8Rng,
    /// The true pose.
    pub pose: Pose2,
}

impl SlippyBase {
    /// A base at `pose` with wheel errors drawn from `seed`; `None` if a standard deviation is
    /// negative or not finite.
    pub fn new(geometry: MecanumGeometry, model: SlipModel, pose: Pose2, seed: u64) -> Option<Self> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let scale = Normal::new(1.0, model.scale_sd).ok()?;
        let noise = Normal::new(0.0, model.noise_sd).ok()?;
        let scales = [0; 4].map(|_| scale.sample(&mut rng).max(0.5));
        Some(Self { geometry, model, scales, wheels: [0.0; 4], noise, rng, pose })
    }

    /// The per-run wheel scale errors (FL, FR, RL, RR).
    pub fn wheel_scales(&self) -> [f64; 4] {
        self.scales
    }

    /// Moves for `dt_s` under a body twist command; returns the new true pose.
    pub fn step(&mut self, command: &BodyTwist, dt_s: f64) -> Pose2 {
        let target = self.geometry.inverse(command).to_array();
        let alpha = if self.model.tau_s > 0.0 { 1.0 - (-dt_s / self.model.tau_s).exp() } else { 1.0 };
        let before = self.wheels;
        for ((wheel, target), scale) in self.wheels.iter_mut().zip(target).zip(self.scales) {
            let t = if target.abs() < self.model.dead_band_rad_s { 0.0 } else { target };
            let actual = t * scale * (1.0 + self.noise.sample(&mut self.rng));
            *wheel += alpha * (actual - *wheel);
        }
        let mean = WheelSpeeds::from_array([0, 1, 2, 3].map(|i| 0.5 * (before[i] + self.wheels[i])));
        self.pose = self.pose.integrate(&self.geometry.forward(&mean), dt_s);
        self.pose
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn follows_the_command_with_bounded_error_and_is_seeded() {
        let cmd = BodyTwist { vx_m_s: 0.1, vy_m_s: 0.0, wz_rad_s: 0.0 };
        let run = |seed| {
            let mut b = SlippyBase::new(MecanumGeometry::default(), SlipModel::default(), Pose2::default(), seed).unwrap();
            (0..100).map(|_| b.step(&cmd, 0.01)).last().unwrap()
        };
        let p = run(3);
        assert_eq!(p, run(3));
        assert_ne!(p, run(4));
        // 1 s at 0.1 m/s: about 0.1 m (less the lag), within the scale errors.
        assert!((p.x_m - 0.1).abs() < 0.015, "{p:?}");
    }

    #[test]
    fn dead_band_swallows_tiny_commands() {
        let mut b = SlippyBase::new(MecanumGeometry::default(), SlipModel::default(), Pose2::default(), 1).unwrap();
        let p = b.step(&BodyTwist { vx_m_s: 0.002, vy_m_s: 0.0, wz_rad_s: 0.0 }, 1.0);
        assert_eq!(p, Pose2::default());
        assert!(SlippyBase::new(MecanumGeometry::default(), SlipModel { noise_sd: f64::NAN, ..SlipModel::default() }, p, 1).is_none());
    }
}
