//! Wheel-speed → PWM controllers: with system identification (the fitted per-wheel inverse) and
//! the paper's baseline without it (one linear map from the ranges of speed and PWM).

use serde::{Deserialize, Serialize};

use crate::kinematics::{BodyTwist, MecanumGeometry, WheelSpeeds};
use crate::motor_log::MotorLog;
use crate::motor_model::{DEAD_BAND_PWM, MAX_PWM, WheelMotorModels};

/// PWM per wheel (FL, FR, RL, RR), integers in −255…255 as the motor board takes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct PwmCommand {
    /// PWM per wheel.
    pub pwm: [i32; 4],
}

impl PwmCommand {
    /// Rounds and clamps four PWM values.
    pub fn from_f64(values: [f64; 4], max_pwm: f64) -> Self {
        let m = max_pwm.clamp(0.0, MAX_PWM);
        Self { pwm: values.map(|v| if v.is_finite() { v.clamp(-m, m).round() as i32 } else { 0 }) }
    }

    /// True when the motor board will brake: every |PWM| below the dead band.
    pub fn is_brake(&self) -> bool {
        self.pwm.iter().all(|p| f64::from(p.abs()) < DEAD_BAND_PWM)
    }
}

/// Anything that turns wanted wheel speeds into PWM commands.
pub trait WheelController {
    /// The PWM for wanted wheel speeds.
    fn pwm_for(&self, wheels: &WheelSpeeds) -> PwmCommand;

    /// Body twist → wheel speeds (inverse kinematics) → PWM.
    fn command(&self, geometry: &MecanumGeometry, twist: &BodyTwist) -> PwmCommand {
        self.pwm_for(&geometry.inverse(twist))
    }
}

/// Controller with system identification: each wheel's fitted inverse motor model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SysIdController {
    /// The fitted models.
    pub models: WheelMotorModels,
    /// PWM limit.
    pub max_pwm: f64,
}

impl WheelController for SysIdController {
    fn pwm_for(&self, wheels: &WheelSpeeds) -> PwmCommand {
        let w = wheels.to_array();
        let mut u = [0.0; 4];
        for (i, ui) in u.iter_mut().enumerate() {
            *ui = self.models.wheels[i].pwm_for_speed(w[i]);
        }
        PwmCommand::from_f64(u, self.max_pwm)
    }
}

/// The baseline without identification: u = slope·ω for every wheel, the slope being the range
/// of PWM over the range of measured wheel speeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearController {
    /// PWM per rad/s.
    pub slope_pwm_per_rad_s: f64,
    /// PWM limit.
    pub max_pwm: f64,
}

impl LinearController {
    /// The slope from a log: (max PWM − min PWM) / (max speed − min speed) over all wheels.
    /// `None` when the log has no spread of speeds.
    pub fn from_log(log: &MotorLog, max_pwm: f64) -> Option<Self> {
        let mut pwm = (f64::INFINITY, f64::NEG_INFINITY);
        let mut speed = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &log.samples {
            for w in 0..4 {
                pwm = (pwm.0.min(s.pwm[w]), pwm.1.max(s.pwm[w]));
                speed = (speed.0.min(s.speed_rad_s[w]), speed.1.max(s.speed_rad_s[w]));
            }
        }
        let slope = (pwm.1 - pwm.0) / (speed.1 - speed.0);
        (slope.is_finite() && slope > 0.0).then_some(Self { slope_pwm_per_rad_s: slope, max_pwm })
    }
}

impl WheelController for LinearController {
    fn pwm_for(&self, wheels: &WheelSpeeds) -> PwmCommand {
        PwmCommand::from_f64(wheels.to_array().map(|w| w * self.slope_pwm_per_rad_s), self.max_pwm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor_log::MotorSample;

    #[test]
    fn pwm_commands_clamp_and_brake() {
        let c = PwmCommand::from_f64([300.0, -300.0, f64::NAN, 49.6], 255.0);
        assert_eq!(c.pwm, [255, -255, 0, 50]);
        assert!(!c.is_brake());
        assert!(PwmCommand::from_f64([49.0, -30.0, 0.0, 10.0], 255.0).is_brake());
    }

    #[test]
    fn linear_slope_from_ranges() {
        let log = MotorLog {
            source: "x".into(),
            samples: vec![
                MotorSample { pwm: [-255.0; 4], speed_rad_s: [-3.8, -3.9, -3.7, -3.8] },
                MotorSample { pwm: [255.0; 4], speed_rad_s: [3.8, 3.7, 4.1, 3.9] },
            ],
        };
        let c = LinearController::from_log(&log, 255.0).unwrap();
        assert!((c.slope_pwm_per_rad_s - 510.0 / 8.0).abs() < 1e-12);
        assert_eq!(c.pwm_for(&WheelSpeeds::from_array([1.0, -1.0, 10.0, 0.0])).pwm, [64, -64, 255, 0]);
    }
}
