//! A seeded wheel-level simulator of the base: each wheel follows its *measured* PWM → speed
//! curve (piecewise-linear through the logged points, not the fitted hyperbola), with a
//! first-order lag, the board's brake rule and seeded multiplicative noise; the body moves by
//! forward kinematics and exact arc integration.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::controller::PwmCommand;
use crate::kinematics::{MecanumGeometry, WheelSpeeds};
use crate::motor_log::MotorLog;
use crate::motor_model::DEAD_BAND_PWM;
use crate::odometry::Pose2;

/// A wheel's measured steady-state curve: sorted (PWM, mean speed) points.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredCurve {
    points: Vec<(f64, f64)>,
}

impl MeasuredCurve {
    /// The curve of wheel `w` (0–3) in a log; samples at one PWM are averaged. `None` for fewer than 2 PWM values.
    pub fn from_log(log: &MotorLog, w: usize) -> Option<Self> {
        let mut pts: Vec<(f64, f64)> = log.samples.iter().filter_map(|s| Some((*s.pwm.get(w)?, *s.speed_rad_s.get(w)?))).collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut merged: Vec<(f64, f64, usize)> = Vec::new();
        for (u, v) in pts {
            match merged.last_mut() {
                Some(last) if last.0 == u => {
                    last.1 += v;
                    last.2 += 1;
                }
                _ => merged.push((u, v, 1)),
            }
        }
        let points: Vec<(f64, f64)> = merged.into_iter().map(|(u, s, n)| (u, s / n as f64)).collect();
        (points.len() >= 2).then_some(Self { points })
    }

    /// The curve of a motor model, sampled every 5 PWM over ±255 (dead band and saturation included).
    pub fn from_model(model: &crate::MotorModel) -> Self {
        let points = (-51..=51).map(|k| f64::from(k * 5)).map(|u| (u, model.speed_for_pwm(u))).collect();
        Self { points }
    }

    /// Steady speed for a PWM: 0 inside the dead band, linear between logged points, clamped at the ends.
    pub fn speed_for_pwm(&self, pwm: f64) -> f64 {
        if !pwm.is_finite() || pwm.abs() < DEAD_BAND_PWM {
            return 0.0;
        }
        let pts = &self.points;
        let first = pts[0];
        let last = pts[pts.len() - 1];
        if pwm <= first.0 {
            return first.1;
        }
        if pwm >= last.0 {
            return last.1;
        }
        let i = pts.partition_point(|p| p.0 <= pwm).max(1);
        let (a, b) = (pts[i - 1], pts[i]);
        let t = (pwm - a.0) / (b.0 - a.0);
        a.1 + t * (b.1 - a.1)
    }
}

/// The simulated base.
#[derive(Debug, Clone)]
pub struct DriveSim {
    /// Geometry used for forward kinematics.
    pub geometry: MecanumGeometry,
    curves: [MeasuredCurve; 4],
    /// Current wheel speeds, rad/s.
    pub wheels: WheelSpeeds,
    /// Pose `T_world_robot`.
    pub pose: Pose2,
    /// Wheel time constant, seconds.
    pub tau_s: f64,
    noise: Normal<f64>,
    rng: ChaCha8Rng,
}

impl DriveSim {
    /// A simulator whose wheels follow the curves of `log`, with multiplicative speed noise of
    /// standard deviation `noise_frac` (e.g. 0.02) drawn from a generator seeded with `seed`.
    pub fn new(geometry: MecanumGeometry, log: &MotorLog, noise_frac: f64, seed: u64) -> Option<Self> {
        let curves = [0, 1, 2, 3].map(|w| MeasuredCurve::from_log(log, w));
        let [Some(a), Some(b), Some(c), Some(d)] = curves else { return None };
        let noise = Normal::new(0.0, noise_frac.abs()).ok()?;
        Some(Self {
            geometry,
            curves: [a, b, c, d],
            wheels: WheelSpeeds::default(),
            pose: Pose2::default(),
            tau_s: 0.05,
            noise,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// A simulator whose wheels follow given curves (e.g. [`MeasuredCurve::from_model`]).
    pub fn from_curves(geometry: MecanumGeometry, curves: [MeasuredCurve; 4], noise_frac: f64, seed: u64) -> Option<Self> {
        let noise = Normal::new(0.0, noise_frac.abs()).ok()?;
        Some(Self {
            geometry,
            curves,
            wheels: WheelSpeeds::default(),
            pose: Pose2::default(),
            tau_s: 0.05,
            noise,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// Advances by `dt_s` under a PWM command; returns the new pose.
    pub fn step(&mut self, command: &PwmCommand, dt_s: f64) -> Pose2 {
        let brake = command.is_brake();
        let mut w = self.wheels.to_array();
        let alpha = if self.tau_s > 0.0 { 1.0 - (-dt_s / self.tau_s).exp() } else { 1.0 };
        for (i, wi) in w.iter_mut().enumerate() {
            let target = if brake {
                0.0
            } else {
                self.curves[i].speed_for_pwm(f64::from(command.pwm[i])) * (1.0 + self.noise.sample(&mut self.rng))
            };
            *wi += alpha * (target - *wi);
        }
        let before = self.wheels.to_array();
        self.wheels = WheelSpeeds::from_array(w);
        // Integrate with the mean wheel speed over the step.
        let mean = WheelSpeeds::from_array([0, 1, 2, 3].map(|i| 0.5 * (before[i] + w[i])));
        self.pose = self.pose.integrate(&self.geometry.forward(&mean), dt_s);
        self.pose
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor_log::MotorSample;

    fn log() -> MotorLog {
        let samples = (-51..=51)
            .filter(|k: &i32| k.abs() >= 10)
            .map(|k| {
                let u = f64::from(k * 5);
                MotorSample { pwm: [u; 4], speed_rad_s: [u / 60.0, u / 62.0, u / 58.0, u / 61.0] }
            })
            .collect();
        MotorLog { source: "lin.csv".into(), samples }
    }

    #[test]
    fn curve_interpolates_and_brakes() {
        let c = MeasuredCurve::from_log(&log(), 0).unwrap();
        assert!((c.speed_for_pwm(100.0) - 100.0 / 60.0).abs() < 1e-12);
        assert!((c.speed_for_pwm(102.5) - 102.5 / 60.0).abs() < 1e-12);
        assert_eq!(c.speed_for_pwm(40.0), 0.0);
        assert!((c.speed_for_pwm(400.0) - 255.0 / 60.0).abs() < 1e-12);
    }

    #[test]
    fn same_seed_same_path() {
        let cmd = PwmCommand { pwm: [120, 100, 120, 100] };
        let run = |seed| {
            let mut s = DriveSim::new(MecanumGeometry::default(), &log(), 0.02, seed).unwrap();
            (0..200).map(|_| s.step(&cmd, 0.01)).last().unwrap()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }
}
