//! The robot's own `omobot.yaml` (third-party data, `OMOBOT_DATA` or `../shared/data`): every key
//! the README names is read, and the motor calibration `ap bp an bn` becomes the speed-form models
//! `ω = b + a/u` that the crate publishes as the Omobot's.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

#[path = "../../tests/common/mod.rs"]
mod common;

use omobot_drive::{MecanumGeometry, ModelForm, RobotConfig, WheelMotorModels};

#[test]
fn the_robots_omobot_yaml() {
    let path = common::data_dir().map(|d| d.join("omobot_js/config/omobot.yaml"));
    let Some(path) = path.filter(|p| p.is_file()) else {
        common::require(false, "omobot_js/config/omobot.yaml in the shared data folder");
        return;
    };
    let c = RobotConfig::read(&path).unwrap();
    let d = RobotConfig::default();
    assert_eq!(c.geometry, MecanumGeometry::default());
    assert_eq!((c.body_radius_m, c.collision_clearance_m), (d.body_radius_m, d.collision_clearance_m));
    assert_eq!((c.max_speed_x_m_s, c.max_speed_y_m_s, c.max_speed_w_rad_s, c.max_pwm), (0.14, 0.14, 0.7, 250));
    assert_eq!((c.motor_serial_port.as_str(), c.motor_baud_rate), ("/dev/arduinoMot", 115_200));
    assert_eq!((c.encoder_serial_port.as_str(), c.encoder_baud_rate), ("/dev/ttyTHS1", 57_600));
    assert_eq!((c.lidar_baud_rate, c.lidar_range_m), (230_400, (0.015, 12.0)));

    let motors = c.motors.expect("omobot.yaml has ap bp an bn");
    assert_eq!(motors.form, ModelForm::Speed);
    let published = WheelMotorModels::omobot_published();
    for (got, want) in motors.wheels.iter().zip(&published.wheels) {
        assert_eq!((got.positive.b, got.positive.c), (want.positive.b, want.positive.c));
        assert_eq!((got.negative.b, got.negative.c), (want.negative.b, want.negative.c));
    }
    // bp[0] = 4.39476, ap[0] = −160.009: the front-left wheel at full PWM.
    assert!((motors.wheels[0].speed_for_pwm(255.0) - (4.39476 - 160.009 / 255.0)).abs() < 1e-12);
    // bn[3] = −4.50658, an[3] = −160.36608: the rear-right wheel at full reverse PWM.
    assert!((motors.wheels[3].speed_for_pwm(-255.0) - (-4.50658 + 160.36608 / 255.0)).abs() < 1e-12);
    // The file's maximum wheel speeds (motor_max_wheel_rpm_pos/neg, ≈ 36 rpm) agree with the fit.
    let rpm = motors.wheels[0].speed_for_pwm(255.0) * 60.0 / std::f64::consts::TAU;
    assert!((rpm - 36.1).abs() < 1.0, "{rpm} rpm");
}
