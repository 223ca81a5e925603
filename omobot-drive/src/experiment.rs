//! The paper's circle experiment: the seeded wheel simulator ([`DriveSim`]), its wheels following
//! the motor curves of a log, is driven open loop around a circle by a controller with system
//! identification (the log's fitted inverse motor models) or by the linear baseline, and the
//! driven path is compared with the circle.
//!
//! The circle has its centre at (0, r) in the world frame and starts at the origin with the robot
//! heading along +x; it is driven counter-clockwise. Every configuration value is checked before
//! anything runs, and the number of simulation steps is bounded by [`MAX_CIRCLE_STEPS`], so a
//! hostile argument cannot make a run take forever.

use serde::{Deserialize, Serialize};

use crate::controller::{LinearController, SysIdController, WheelController};
use crate::kinematics::{BodyTwist, MecanumGeometry};
use crate::motor_log::MotorLog;
use crate::motor_model::{FitError, MAX_PWM, ModelForm, WheelMotorModels};
use crate::odometry::Pose2;
use crate::sim::DriveSim;

/// Most simulation steps one run may take (laps · 2πr / speed / dt). At the default 10 ms step
/// this is almost three hours of driving, and each run keeps one path point per step.
pub const MAX_CIRCLE_STEPS: usize = 1_000_000;

/// Largest circle radius, metres.
pub const MAX_CIRCLE_RADIUS_M: f64 = 100.0;
/// Largest tangential speed, m/s.
pub const MAX_CIRCLE_SPEED_M_S: f64 = 10.0;
/// Largest number of laps.
pub const MAX_CIRCLE_LAPS: f64 = 1000.0;
/// Largest time step, seconds.
pub const MAX_CIRCLE_DT_S: f64 = 1.0;
/// Largest multiplicative wheel-speed noise (standard deviation).
pub const MAX_CIRCLE_NOISE: f64 = 1.0;

/// How the circle is driven. With the `clap` feature it is a `clap::ValueEnum` (`translate`, `turn`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum CircleMode {
    /// Translate around the circle with a fixed heading (every wheel's speed varies over the lap).
    Translate,
    /// Drive forward while turning (a constant twist).
    Turn,
}

/// The controller of one run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CircleController {
    /// With system identification: the log's fitted per-wheel inverse models ([`SysIdController`]).
    Sysid,
    /// The paper's baseline: one linear map from the log's ranges of PWM and speed ([`LinearController`]).
    Linear,
}

impl CircleController {
    /// The name printed and serialised for the controller (`sysid`, `linear`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Sysid => "sysid",
            Self::Linear => "linear",
        }
    }
}

/// The configuration of a circle experiment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CircleExperiment {
    /// Circle radius r, metres, in (0, [`MAX_CIRCLE_RADIUS_M`]].
    pub radius_m: f64,
    /// Tangential speed, m/s, in (0, [`MAX_CIRCLE_SPEED_M_S`]].
    pub speed_m_s: f64,
    /// Number of laps, in (0, [`MAX_CIRCLE_LAPS`]].
    pub laps: f64,
    /// How the circle is driven.
    pub mode: CircleMode,
    /// Model form fitted for the identified controller.
    pub model_form: ModelForm,
    /// Multiplicative wheel-speed noise of the simulator (standard deviation), in [0, [`MAX_CIRCLE_NOISE`]].
    pub noise_frac: f64,
    /// Seed of the simulator's noise.
    pub seed: u64,
    /// Simulation time step, seconds, in (0, [`MAX_CIRCLE_DT_S`]].
    pub dt_s: f64,
    /// Geometry of the simulated base and of the controllers' inverse kinematics.
    pub geometry: MecanumGeometry,
}

impl Default for CircleExperiment {
    /// The paper's experiment: r = 0.65 m at 0.1 m/s, one lap translating, speed-form models,
    /// 2 % noise, seed 1, 10 ms steps, the Omobot's geometry.
    fn default() -> Self {
        Self {
            radius_m: 0.65,
            speed_m_s: 0.1,
            laps: 1.0,
            mode: CircleMode::Translate,
            model_form: ModelForm::Speed,
            noise_frac: 0.02,
            seed: 1,
            dt_s: 0.01,
            geometry: MecanumGeometry::default(),
        }
    }
}

/// Errors of a circle experiment.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// A configuration value is out of its range (or not finite).
    #[error("circle experiment: `{key}` = {value} is invalid (must be {range})")]
    Invalid {
        /// The configuration field.
        key: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range.
        range: &'static str,
    },
    /// The run would take too many simulation steps.
    #[error("circle experiment: {steps:.0} simulation steps (laps · 2πr / speed / dt); at most {max} are allowed")]
    TooManySteps {
        /// Steps the configuration asks for.
        steps: f64,
        /// The bound, [`MAX_CIRCLE_STEPS`].
        max: usize,
    },
    /// The log cannot drive the simulated wheels.
    #[error("the log must have at least two PWM values per wheel")]
    TooFewCurvePoints,
    /// The log's speeds have no spread, so the linear baseline is undefined.
    #[error("the log has no spread of wheel speeds")]
    NoSpeedSpread,
    /// The motor models could not be fitted to the log.
    #[error(transparent)]
    Fit(#[from] FitError),
}

/// How far a driven path is from the circle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CircleErrors {
    /// Root-mean-square distance of the path's points from the circle, metres.
    pub rms_deviation_m: f64,
    /// Largest distance of a path point from the circle, metres.
    pub max_deviation_m: f64,
    /// Distance between the final position and where the robot should be at the end, metres.
    pub final_position_error_m: f64,
}

/// One controller's run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CircleRun {
    /// The controller.
    pub controller: CircleController,
    /// How far the path is from the circle.
    pub errors: CircleErrors,
    /// The driven positions (x, y) in the world frame, metres, from the start (one per step plus the start).
    pub path_m: Vec<(f64, f64)>,
}

fn check(key: &'static str, value: f64, ok: bool, range: &'static str) -> Result<(), ExperimentError> {
    if ok { Ok(()) } else { Err(ExperimentError::Invalid { key, value, range }) }
}

fn in_open_closed(key: &'static str, value: f64, max: f64, range: &'static str) -> Result<(), ExperimentError> {
    check(key, value, value > 0.0 && value <= max, range)
}

impl CircleExperiment {
    /// Checks every value and returns the number of simulation steps of a run.
    ///
    /// ```
    /// use omobot_drive::{CircleExperiment, ExperimentError};
    /// assert_eq!(CircleExperiment::default().steps().unwrap(), 4085);
    /// let endless = CircleExperiment { dt_s: 1e-9, ..CircleExperiment::default() };
    /// assert!(matches!(endless.steps(), Err(ExperimentError::TooManySteps { .. })));
    /// ```
    pub fn steps(&self) -> Result<usize, ExperimentError> {
        in_open_closed("radius_m", self.radius_m, MAX_CIRCLE_RADIUS_M, "finite, > 0 and ≤ 100 m")?;
        in_open_closed("speed_m_s", self.speed_m_s, MAX_CIRCLE_SPEED_M_S, "finite, > 0 and ≤ 10 m/s")?;
        in_open_closed("laps", self.laps, MAX_CIRCLE_LAPS, "finite, > 0 and ≤ 1000")?;
        in_open_closed("dt_s", self.dt_s, MAX_CIRCLE_DT_S, "finite, > 0 and ≤ 1 s")?;
        check("noise_frac", self.noise_frac, (0.0..=MAX_CIRCLE_NOISE).contains(&self.noise_frac), "finite, ≥ 0 and ≤ 1")?;
        let g = &self.geometry;
        for (key, value) in [
            ("geometry.wheel_radius_m", g.wheel_radius_m),
            ("geometry.half_length_m", g.half_length_m),
            ("geometry.half_width_m", g.half_width_m),
        ] {
            check(key, value, value.is_finite() && value > 0.0, "finite and > 0")?;
        }
        let steps = (self.duration_s() / self.dt_s).ceil();
        // Every value is finite and positive here, so `steps` is positive (or +∞, never NaN).
        if steps > MAX_CIRCLE_STEPS as f64 {
            return Err(ExperimentError::TooManySteps { steps, max: MAX_CIRCLE_STEPS });
        }
        Ok(steps as usize)
    }

    /// Time to drive the laps at the tangential speed, seconds.
    pub fn duration_s(&self) -> f64 {
        self.laps * std::f64::consts::TAU * self.radius_m / self.speed_m_s
    }

    /// The open-loop body command at time `t_s`.
    ///
    /// ```
    /// use omobot_drive::{CircleExperiment, CircleMode};
    /// let turn = CircleExperiment { mode: CircleMode::Turn, ..CircleExperiment::default() };
    /// let twist = turn.command_at(3.0);
    /// assert_eq!((twist.vx_m_s, twist.vy_m_s), (0.1, 0.0));
    /// assert!((twist.wz_rad_s - 0.1 / 0.65).abs() < 1e-12);
    /// ```
    pub fn command_at(&self, t_s: f64) -> BodyTwist {
        let omega = self.speed_m_s / self.radius_m;
        match self.mode {
            CircleMode::Translate => {
                let phase = omega * t_s;
                BodyTwist { vx_m_s: self.speed_m_s * phase.cos(), vy_m_s: self.speed_m_s * phase.sin(), wz_rad_s: 0.0 }
            }
            CircleMode::Turn => BodyTwist { vx_m_s: self.speed_m_s, vy_m_s: 0.0, wz_rad_s: omega },
        }
    }

    /// Where the robot should be at time `t_s`: (x, y) in the world frame, metres.
    pub fn desired_position_m(&self, t_s: f64) -> (f64, f64) {
        let phase = self.speed_m_s / self.radius_m * t_s;
        (self.radius_m * phase.sin(), self.radius_m * (1.0 - phase.cos()))
    }

    /// Runs one controller built from `log` (the identified models are fitted to it with
    /// [`Self::model_form`]; the baseline takes its slope from it) on a simulator whose wheels
    /// follow the same log. Same configuration and log, same result.
    pub fn run(&self, log: &MotorLog, controller: CircleController) -> Result<CircleRun, ExperimentError> {
        let steps = self.steps()?;
        let errors_and_path = match controller {
            CircleController::Sysid => {
                let models = WheelMotorModels::fit(log, self.model_form)?;
                self.simulate(log, steps, &SysIdController { models, max_pwm: MAX_PWM })?
            }
            CircleController::Linear => {
                let linear = LinearController::from_log(log, MAX_PWM).ok_or(ExperimentError::NoSpeedSpread)?;
                self.simulate(log, steps, &linear)?
            }
        };
        let (errors, path_m) = errors_and_path;
        Ok(CircleRun { controller, errors, path_m })
    }

    fn simulate(
        &self,
        log: &MotorLog,
        steps: usize,
        controller: &dyn WheelController,
    ) -> Result<(CircleErrors, Vec<(f64, f64)>), ExperimentError> {
        let mut sim = DriveSim::new(self.geometry, log, self.noise_frac, self.seed).ok_or(ExperimentError::TooFewCurvePoints)?;
        let centre = (0.0, self.radius_m);
        let mut path = Vec::with_capacity(steps + 1);
        path.push((0.0, 0.0));
        let (mut sum_sq, mut max_dev) = (0.0, 0.0f64);
        let mut pose = Pose2::default();
        for k in 0..steps {
            let t = k as f64 * self.dt_s;
            let cmd = controller.command(&self.geometry, &self.command_at(t));
            pose = sim.step(&cmd, self.dt_s);
            let dev = ((pose.x_m - centre.0).hypot(pose.y_m - centre.1) - self.radius_m).abs();
            sum_sq += dev * dev;
            max_dev = max_dev.max(dev);
            path.push((pose.x_m, pose.y_m));
        }
        let want = self.desired_position_m(steps as f64 * self.dt_s);
        let errors = CircleErrors {
            rms_deviation_m: (sum_sq / steps.max(1) as f64).sqrt(),
            max_deviation_m: max_dev,
            final_position_error_m: (pose.x_m - want.0).hypot(pose.y_m - want.1),
        };
        Ok((errors, path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor_log::MotorSample;

    fn log() -> MotorLog {
        crate::motor_model::tests::synthetic_log()
    }

    #[test]
    fn sysid_follows_the_circle_better_than_the_baseline() {
        for mode in [CircleMode::Translate, CircleMode::Turn] {
            let exp = CircleExperiment { mode, ..CircleExperiment::default() };
            let sysid = exp.run(&log(), CircleController::Sysid).unwrap();
            let linear = exp.run(&log(), CircleController::Linear).unwrap();
            assert_eq!(sysid.path_m.len(), exp.steps().unwrap() + 1);
            assert!(sysid.errors.rms_deviation_m < 0.02, "{mode:?}: {:?}", sysid.errors);
            assert!(sysid.errors.rms_deviation_m < linear.errors.rms_deviation_m, "{mode:?}");
            assert!(sysid.errors.max_deviation_m >= sysid.errors.rms_deviation_m);
            // Deterministic for a seed.
            assert_eq!(sysid, exp.run(&log(), CircleController::Sysid).unwrap());
        }
    }

    #[test]
    fn noiseless_ideal_run_ends_near_the_start() {
        let exp = CircleExperiment { noise_frac: 0.0, ..CircleExperiment::default() };
        let run = exp.run(&log(), CircleController::Sysid).unwrap();
        let (x, y) = *run.path_m.last().unwrap();
        assert!(x.hypot(y) < 0.05, "ended at ({x}, {y})");
        assert!(run.errors.final_position_error_m < 0.05);
    }

    #[test]
    fn desired_path_is_the_circle() {
        let exp = CircleExperiment::default();
        let quarter_s = exp.duration_s() / 4.0;
        let (x, y) = exp.desired_position_m(quarter_s);
        assert!((x - 0.65).abs() < 1e-12 && (y - 0.65).abs() < 1e-12);
        let start = exp.command_at(0.0);
        assert_eq!((start.vx_m_s, start.vy_m_s, start.wz_rad_s), (0.1, 0.0, 0.0));
    }

    #[test]
    fn hostile_configurations_are_typed_errors() {
        let d = CircleExperiment::default();
        let bad = [
            CircleExperiment { radius_m: f64::NAN, ..d },
            CircleExperiment { radius_m: -1.0, ..d },
            CircleExperiment { radius_m: 1e9, ..d },
            CircleExperiment { speed_m_s: 0.0, ..d },
            CircleExperiment { laps: f64::INFINITY, ..d },
            CircleExperiment { dt_s: 0.0, ..d },
            CircleExperiment { noise_frac: -0.1, ..d },
            CircleExperiment { geometry: MecanumGeometry { wheel_radius_m: 0.0, ..d.geometry }, ..d },
        ];
        for exp in bad {
            assert!(matches!(exp.steps(), Err(ExperimentError::Invalid { .. })), "{exp:?}");
            assert!(matches!(exp.run(&log(), CircleController::Linear), Err(ExperimentError::Invalid { .. })));
        }
        let long = CircleExperiment { laps: 1000.0, radius_m: 100.0, speed_m_s: 0.01, dt_s: 1e-6, ..d };
        let e = long.run(&log(), CircleController::Sysid).unwrap_err();
        assert!(matches!(e, ExperimentError::TooManySteps { max: MAX_CIRCLE_STEPS, .. }));
        assert!(e.to_string().contains("at most 1000000"), "{e}");
    }

    #[test]
    fn logs_that_cannot_drive_are_errors() {
        let flat = MotorLog { source: "flat.csv".into(), samples: vec![MotorSample { pwm: [100.0; 4], speed_rad_s: [1.0; 4] }] };
        let exp = CircleExperiment::default();
        assert!(matches!(exp.run(&flat, CircleController::Linear), Err(ExperimentError::NoSpeedSpread)));
        assert!(matches!(exp.run(&flat, CircleController::Sysid), Err(ExperimentError::Fit(_))));
        // Each wheel logged at one PWM only: a baseline slope exists, the wheel curves do not.
        let pwm = [100.0, 200.0, 100.0, 200.0];
        let one_pwm = MotorLog {
            source: "one_pwm.csv".into(),
            samples: vec![MotorSample { pwm, speed_rad_s: [1.0, 2.0, 1.0, 2.0] }, MotorSample { pwm, speed_rad_s: [1.5, 2.5, 1.5, 2.5] }],
        };
        assert!(matches!(exp.run(&one_pwm, CircleController::Linear), Err(ExperimentError::TooFewCurvePoints)));
    }

    #[test]
    fn controller_names_match_their_serialisation() {
        for c in [CircleController::Sysid, CircleController::Linear] {
            assert_eq!(serde_norway::to_string(&c).unwrap().trim(), c.name());
        }
    }
}
