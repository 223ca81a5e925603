//! Per-wheel motor models: the hyperbola fitted by linear least squares in a transformed variable.
//!
//! Two forms of the same family:
//! - [`ModelForm::Paper`], the paper's `u = b/ω + c` (u the PWM, ω the wheel speed in rad/s):
//!   least squares in x = 1/ω, error measured in PWM;
//! - [`ModelForm::Speed`], the robot code's `ω = b + c/u`: least squares in x = 1/u, error in rad/s.
//!
//! Each wheel gets one fit per direction. Samples used for a direction: PWM of that sign with
//! |u| ≥ the dead band (50: the motor board brakes below it) and a speed of the same sign (a
//! stalled wheel has no finite 1/ω). Commands saturate at |u| = 255.

use serde::{Deserialize, Serialize};

use crate::motor_log::MotorLog;

/// PWM magnitude below which the motor board brakes.
pub const DEAD_BAND_PWM: f64 = 50.0;
/// Largest PWM magnitude.
pub const MAX_PWM: f64 = 255.0;

/// Which hyperbola form is fitted. With the `clap` feature it is a `clap::ValueEnum`
/// (`paper`, `speed`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum ModelForm {
    /// u = b/ω + c (the paper; error in PWM).
    Paper,
    /// ω = b + c/u (the robot's code; error in rad/s).
    Speed,
}

/// Direction of rotation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Positive PWM.
    Positive,
    /// Negative PWM.
    Negative,
}

/// Wheel names in log order.
pub const WHEEL_NAMES: [&str; 4] = ["FL", "FR", "RL", "RR"];

/// Errors of a fit.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FitError {
    /// Too few usable samples.
    #[error("{source_name}: wheel {wheel} {direction:?}: {n} usable samples (need at least 3 with |PWM| >= 50 and a moving wheel)")]
    TooFewSamples {
        /// Log name.
        source_name: String,
        /// Wheel name.
        wheel: &'static str,
        /// Direction.
        direction: Direction,
        /// Samples found.
        n: usize,
    },
    /// The samples do not determine the fit (all x equal).
    #[error("{source_name}: wheel {wheel} {direction:?}: samples do not determine the fit (all at one value)")]
    Degenerate {
        /// Log name.
        source_name: String,
        /// Wheel name.
        wheel: &'static str,
        /// Direction.
        direction: Direction,
    },
}

/// One fitted hyperbola with its statistics (as `scipy.optimize.curve_fit` reports them:
/// standard errors from σ²(XᵀX)⁻¹ with σ² = RSS/(n − 2)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HyperbolaFit {
    /// The form.
    pub form: ModelForm,
    /// b.
    pub b: f64,
    /// c.
    pub c: f64,
    /// Standard error of b.
    pub b_std_err: f64,
    /// Standard error of c.
    pub c_std_err: f64,
    /// Root-mean-square residual (PWM for the paper form, rad/s for the speed form).
    pub rms_residual: f64,
    /// Coefficient of determination.
    pub r_squared: f64,
    /// Samples used.
    pub n: usize,
}

impl HyperbolaFit {
    /// Fits the form to (PWM, speed) pairs, all of one direction and outside the dead band.
    /// Returns `None` when fewer than 3 pairs are given or they are degenerate.
    pub fn fit(form: ModelForm, pwm: &[f64], speed_rad_s: &[f64]) -> Option<Self> {
        let n = pwm.len().min(speed_rad_s.len());
        if n < 3 {
            return None;
        }
        let (x, y): (Vec<f64>, Vec<f64>) = match form {
            ModelForm::Paper => (speed_rad_s[..n].iter().map(|w| 1.0 / w).collect(), pwm[..n].to_vec()),
            ModelForm::Speed => (pwm[..n].iter().map(|u| 1.0 / u).collect(), speed_rad_s[..n].to_vec()),
        };
        // y = p0·x + p1 (paper: b·x + c) or y = p0 + p1·x (speed: b + c·x); solve y = α·x + β.
        // With one regressor the least-squares solution is the centred one, α = Sxy / Sxx and
        // β = ȳ − α·x̄; centring first keeps it as well conditioned as a QR of [x, 1].
        let mean_x = x.iter().sum::<f64>() / n as f64;
        let mean_y = y.iter().sum::<f64>() / n as f64;
        let sxx: f64 = x.iter().map(|v| (v - mean_x).powi(2)).sum();
        if !(sxx.is_finite() && sxx > 1e-15 * (1.0 + mean_x * mean_x)) {
            return None;
        }
        let sxy: f64 = x.iter().zip(&y).map(|(xi, yi)| (xi - mean_x) * (yi - mean_y)).sum();
        let alpha = sxy / sxx;
        let beta = mean_y - alpha * mean_x;
        let rss: f64 = x.iter().zip(&y).map(|(xi, yi)| (yi - alpha * xi - beta).powi(2)).sum();
        let tss: f64 = y.iter().map(|v| (v - mean_y).powi(2)).sum();
        let sigma2 = if n > 2 { rss / (n - 2) as f64 } else { f64::NAN };
        // (XᵀX)⁻¹ for X = [x, 1]: [[n, −Σx], [−Σx, Σx²]] / (n·Σx² − (Σx)²) = … / (n·Sxx).
        let sum_x2: f64 = x.iter().map(|v| v * v).sum();
        let det = n as f64 * sxx;
        let var_alpha = sigma2 * n as f64 / det;
        let var_beta = sigma2 * sum_x2 / det;
        let (b, c, b_se, c_se) = match form {
            ModelForm::Paper => (alpha, beta, var_alpha.sqrt(), var_beta.sqrt()),
            ModelForm::Speed => (beta, alpha, var_beta.sqrt(), var_alpha.sqrt()),
        };
        let fit = Self {
            form,
            b,
            c,
            b_std_err: b_se,
            c_std_err: c_se,
            rms_residual: (rss / n as f64).sqrt(),
            r_squared: if tss > 0.0 { 1.0 - rss / tss } else { f64::NAN },
            n,
        };
        (fit.b.is_finite() && fit.c.is_finite()).then_some(fit)
    }

    /// Wheel speed for a PWM, rad/s (no dead band or saturation; see [`MotorModel`]).
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use omobot_drive::{HyperbolaFit, ModelForm};
    /// let pwm = [60.0, 100.0, 150.0, 200.0, 255.0];
    /// let speed: Vec<f64> = pwm.iter().map(|u| 4.4 - 160.0 / u).collect();
    /// let fit = HyperbolaFit::fit(ModelForm::Speed, &pwm, &speed).unwrap();
    /// assert_relative_eq!(fit.b, 4.4, epsilon = 1e-9);
    /// assert_relative_eq!(fit.c, -160.0, epsilon = 1e-6);
    /// assert_relative_eq!(fit.speed_for_pwm(120.0), 4.4 - 160.0 / 120.0, epsilon = 1e-9);
    /// assert_relative_eq!(fit.pwm_for_speed(3.0), 160.0 / 1.4, epsilon = 1e-6);
    /// ```
    pub fn speed_for_pwm(&self, pwm: f64) -> f64 {
        match self.form {
            ModelForm::Paper => self.b / (pwm - self.c),
            ModelForm::Speed => self.b + self.c / pwm,
        }
    }

    /// PWM for a wheel speed (the inverse of [`Self::speed_for_pwm`]).
    pub fn pwm_for_speed(&self, speed_rad_s: f64) -> f64 {
        match self.form {
            ModelForm::Paper => self.b / speed_rad_s + self.c,
            ModelForm::Speed => self.c / (speed_rad_s - self.b),
        }
    }
}

/// One wheel's motor: a fit per direction plus the dead band and saturation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MotorModel {
    /// Fit for positive PWM.
    pub positive: HyperbolaFit,
    /// Fit for negative PWM.
    pub negative: HyperbolaFit,
    /// |PWM| below which the wheel does not turn.
    pub dead_band_pwm: f64,
    /// Largest |PWM|.
    pub max_pwm: f64,
}

impl MotorModel {
    fn fit_for(&self, sign: f64) -> &HyperbolaFit {
        if sign >= 0.0 { &self.positive } else { &self.negative }
    }

    /// Steady wheel speed for a PWM command, rad/s: 0 inside the dead band, saturated beyond max.
    pub fn speed_for_pwm(&self, pwm: f64) -> f64 {
        if !pwm.is_finite() || pwm.abs() < self.dead_band_pwm {
            return 0.0;
        }
        let u = pwm.clamp(-self.max_pwm, self.max_pwm);
        self.fit_for(u).speed_for_pwm(u)
    }

    /// The PWM that gives a wheel speed. Speeds beyond what the motor reaches saturate at ±max;
    /// speeds slower than the dead band edge's round to 0 or to the edge, whichever is nearer.
    pub fn pwm_for_speed(&self, speed_rad_s: f64) -> f64 {
        if !speed_rad_s.is_finite() || speed_rad_s == 0.0 {
            return 0.0;
        }
        let sign = speed_rad_s.signum();
        let fit = self.fit_for(sign);
        let max_speed = fit.speed_for_pwm(sign * self.max_pwm);
        if speed_rad_s.abs() >= max_speed.abs() {
            return sign * self.max_pwm;
        }
        let edge_speed = fit.speed_for_pwm(sign * self.dead_band_pwm);
        if speed_rad_s.abs() < edge_speed.abs() {
            return if speed_rad_s.abs() < edge_speed.abs() / 2.0 { 0.0 } else { sign * self.dead_band_pwm };
        }
        let u = fit.pwm_for_speed(speed_rad_s);
        if !u.is_finite() || u.signum() != sign {
            return sign * self.max_pwm;
        }
        u.clamp(-self.max_pwm, self.max_pwm)
    }
}

/// Motor models of the four wheels (FL, FR, RL, RR).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WheelMotorModels {
    /// The form fitted.
    pub form: ModelForm,
    /// Per wheel.
    pub wheels: [MotorModel; 4],
}

impl WheelMotorModels {
    /// Speed-form models `ω = b + c/u` from per-wheel coefficients (FL, FR, RL, RR) for each
    /// direction, with the standard dead band and saturation.
    pub fn from_speed_coefficients(b_pos: [f64; 4], c_pos: [f64; 4], b_neg: [f64; 4], c_neg: [f64; 4]) -> Self {
        let fit = |b: f64, c: f64| HyperbolaFit {
            form: ModelForm::Speed,
            b,
            c,
            b_std_err: f64::NAN,
            c_std_err: f64::NAN,
            rms_residual: f64::NAN,
            r_squared: f64::NAN,
            n: 0,
        };
        let wheels = [0, 1, 2, 3].map(|w| MotorModel {
            positive: fit(b_pos[w], c_pos[w]),
            negative: fit(b_neg[w], c_neg[w]),
            dead_band_pwm: DEAD_BAND_PWM,
            max_pwm: MAX_PWM,
        });
        Self { form: ModelForm::Speed, wheels }
    }

    /// The calibration the Omobot robot ships in its `omobot.yaml` (`bp`/`ap` for positive PWM,
    /// `bn`/`an` for negative, `ω = b + a/u`): the motors of the simulator when no log is given.
    ///
    /// ```
    /// use omobot_drive::WheelMotorModels;
    /// let m = WheelMotorModels::omobot_published();
    /// let full = m.wheels[0].speed_for_pwm(255.0);
    /// assert!(full > 3.5 && full < 4.0); // ≈ 36 rpm
    /// assert_eq!(m.wheels[0].speed_for_pwm(20.0), 0.0); // dead band
    /// ```
    pub fn omobot_published() -> Self {
        Self::from_speed_coefficients(
            [4.39476, 4.21889, 4.44955, 4.29408],
            [-160.009, -146.00019, -176.47135, -149.16155],
            [-4.35132, -4.51622, -4.20662, -4.50658],
            [-162.88575, -170.41074, -159.15366, -160.36608],
        )
    }

    /// Fits every wheel and direction of a log.
    pub fn fit(log: &MotorLog, form: ModelForm) -> Result<Self, FitError> {
        let source_name = log.source.display().to_string();
        let mut models = Vec::with_capacity(4);
        for (w, wheel) in WHEEL_NAMES.iter().enumerate() {
            let mut fits = Vec::with_capacity(2);
            for direction in [Direction::Positive, Direction::Negative] {
                let sign = if direction == Direction::Positive { 1.0 } else { -1.0 };
                let (pwm, speed): (Vec<f64>, Vec<f64>) = log
                    .samples
                    .iter()
                    .map(|s| (s.pwm[w], s.speed_rad_s[w]))
                    .filter(|(u, v)| u * sign >= DEAD_BAND_PWM && v * sign > 1e-6)
                    .unzip();
                let n = pwm.len();
                if n < 3 {
                    return Err(FitError::TooFewSamples { source_name, wheel, direction, n });
                }
                let fit = HyperbolaFit::fit(form, &pwm, &speed).ok_or_else(|| FitError::Degenerate {
                    source_name: source_name.clone(),
                    wheel,
                    direction,
                })?;
                fits.push(fit);
            }
            models.push(MotorModel { positive: fits[0], negative: fits[1], dead_band_pwm: DEAD_BAND_PWM, max_pwm: MAX_PWM });
        }
        Ok(Self { form, wheels: [models[0], models[1], models[2], models[3]] })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::motor_log::MotorSample;
    use std::path::PathBuf;

    /// A log of exact hyperbolas ω = ±(4.4 + 0.05·w) − (160 + 5·w)/u for wheel w, every 5 PWM
    /// outside the dead band in both directions, plus one braked sample (also used by other modules' tests).
    pub(crate) fn synthetic_log() -> MotorLog {
        let mut samples = Vec::new();
        for u in (50..=255).step_by(5) {
            for sign in [1.0, -1.0] {
                let u = sign * u as f64;
                let speed = [0, 1, 2, 3].map(|w| sign * (4.4 + 0.05 * w as f64) - (160.0 + 5.0 * w as f64) / u);
                samples.push(MotorSample { pwm: [u; 4], speed_rad_s: speed });
            }
        }
        samples.push(MotorSample { pwm: [20.0; 4], speed_rad_s: [0.0; 4] });
        MotorLog { source: PathBuf::from("synthetic.csv"), samples }
    }

    #[test]
    fn recovers_exact_hyperbolas() {
        let m = WheelMotorModels::fit(&synthetic_log(), ModelForm::Speed).unwrap();
        let rl = m.wheels[2];
        assert!((rl.positive.b - 4.5).abs() < 1e-9 && (rl.positive.c + 170.0).abs() < 1e-6);
        assert!((rl.negative.b + 4.5).abs() < 1e-9 && (rl.negative.c + 170.0).abs() < 1e-6);
        assert!(rl.positive.r_squared > 0.999_999);
    }

    #[test]
    fn paper_form_recovers_its_own_curve() {
        // u = b/ω + c with b = 120 PWM·rad/s, c = 20 PWM.
        let speed = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5];
        let pwm: Vec<f64> = speed.iter().map(|w| 120.0 / w + 20.0).collect();
        let fit = HyperbolaFit::fit(ModelForm::Paper, &pwm, &speed).unwrap();
        assert!((fit.b - 120.0).abs() < 1e-9 && (fit.c - 20.0).abs() < 1e-9);
        assert!(fit.rms_residual < 1e-9 && fit.b_std_err < 1e-6);
        assert!((fit.pwm_for_speed(2.0) - 80.0).abs() < 1e-9 && (fit.speed_for_pwm(80.0) - 2.0).abs() < 1e-9);
    }

    #[test]
    fn inverse_round_trips_and_respects_limits() {
        let m = WheelMotorModels::fit(&synthetic_log(), ModelForm::Speed).unwrap().wheels[0];
        for u in [60.0, 120.0, 200.0, -80.0, -250.0] {
            let w = m.speed_for_pwm(u);
            assert!((m.pwm_for_speed(w) - u).abs() < 1e-6, "u = {u}");
        }
        assert_eq!(m.pwm_for_speed(100.0), 255.0);
        assert_eq!(m.pwm_for_speed(-100.0), -255.0);
        assert_eq!(m.pwm_for_speed(0.0), 0.0);
        assert_eq!(m.pwm_for_speed(f64::NAN), 0.0);
        assert_eq!(m.speed_for_pwm(30.0), 0.0);
        let edge = m.speed_for_pwm(50.0);
        assert_eq!(m.pwm_for_speed(edge * 0.9), 50.0);
        assert_eq!(m.pwm_for_speed(edge * 0.1), 0.0);
    }

    #[test]
    fn degenerate_logs_are_errors() {
        let zero = MotorLog { source: "pwmX_vs_W_2.csv".into(), samples: vec![MotorSample { pwm: [0.0; 4], speed_rad_s: [0.0; 4] }] };
        let e = WheelMotorModels::fit(&zero, ModelForm::Paper).unwrap_err();
        assert!(e.to_string().contains("pwmX_vs_W_2.csv") && e.to_string().contains("FL"));
        let mut one_dir = synthetic_log();
        one_dir.samples.retain(|s| s.pwm[0] > 0.0);
        assert!(matches!(
            WheelMotorModels::fit(&one_dir, ModelForm::Speed),
            Err(FitError::TooFewSamples { direction: Direction::Negative, .. })
        ));
        let same = [100.0; 5];
        assert!(HyperbolaFit::fit(ModelForm::Speed, &same, &[1.0, 1.1, 1.2, 1.3, 1.4]).is_none());
    }
}
