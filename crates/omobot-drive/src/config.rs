//! The robot's physical configuration, read from the robot's `omobot.yaml`.

use serde::{Deserialize, Serialize};

use crate::kinematics::MecanumGeometry;

/// Errors reading a robot configuration.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// Not YAML, or a required key is missing or mistyped.
    #[error("robot config: {0}")]
    Yaml(String),
    /// A value is not finite or not positive where it must be.
    #[error("robot config: `{key}` = {value} is invalid ({why})")]
    Invalid {
        /// The key.
        key: &'static str,
        /// Its value.
        value: f64,
        /// What is wrong.
        why: &'static str,
    },
}

/// Geometry, limits and serial settings of the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotConfig {
    /// Mecanum geometry.
    pub geometry: MecanumGeometry,
    /// Radius of the robot's circular body, metres.
    pub body_radius_m: f64,
    /// Extra clearance kept from obstacles, metres.
    pub collision_clearance_m: f64,
    /// Speed limit along x, m/s.
    pub max_speed_x_m_s: f64,
    /// Speed limit along y, m/s.
    pub max_speed_y_m_s: f64,
    /// Yaw-rate limit, rad/s.
    pub max_speed_w_rad_s: f64,
    /// Largest PWM command the robot's code sends.
    pub max_pwm: i32,
    /// Motor board serial port.
    pub motor_serial_port: String,
    /// Motor board baud rate.
    pub motor_baud_rate: u32,
    /// Encoder board serial port.
    pub encoder_serial_port: String,
    /// Encoder board baud rate.
    pub encoder_baud_rate: u32,
    /// LiDAR baud rate.
    pub lidar_baud_rate: u32,
    /// LiDAR range limits, metres.
    pub lidar_range_m: (f64, f64),
}

#[derive(Deserialize)]
struct RawConfig {
    wheel_radius: f64,
    wheel_center_x: f64,
    wheel_center_y: f64,
    robot_circular_body_radius: f64,
    robot_collision_clearance: f64,
    robot_max_speed_x: f64,
    robot_max_speed_y: f64,
    robot_max_speed_w: f64,
    #[serde(default = "default_max_pwm")]
    max_pwm: i32,
    #[serde(default)]
    motor_serial_port: String,
    #[serde(default = "default_motor_baud")]
    motor_baud_rate: u32,
    #[serde(default)]
    encoder_serial_port: String,
    #[serde(default = "default_encoder_baud")]
    encoder_baud_rate: u32,
    #[serde(default = "default_lidar_baud")]
    lidar_baud_rate: u32,
    #[serde(default = "default_lidar_min")]
    lidar_detection_range_min: f64,
    #[serde(default = "default_lidar_max")]
    lidar_detection_range_max: f64,
}

fn default_max_pwm() -> i32 {
    255
}
fn default_motor_baud() -> u32 {
    115_200
}
fn default_encoder_baud() -> u32 {
    57_600
}
fn default_lidar_baud() -> u32 {
    230_400
}
fn default_lidar_min() -> f64 {
    0.015
}
fn default_lidar_max() -> f64 {
    12.0
}

fn positive(key: &'static str, value: f64) -> Result<f64, ConfigError> {
    if value.is_finite() && value > 0.0 { Ok(value) } else { Err(ConfigError::Invalid { key, value, why: "must be finite and > 0" }) }
}

impl RobotConfig {
    /// Parses the robot's `omobot.yaml` (keys `wheel_radius`, `wheel_center_x`, `wheel_center_y`,
    /// `robot_circular_body_radius`, `robot_collision_clearance`, `robot_max_speed_*`, serial settings).
    pub fn from_omobot_yaml(text: &str) -> Result<Self, ConfigError> {
        let raw: RawConfig = serde_norway::from_str(text).map_err(|e| ConfigError::Yaml(e.to_string()))?;
        let geometry = MecanumGeometry {
            wheel_radius_m: positive("wheel_radius", raw.wheel_radius)?,
            half_length_m: positive("wheel_center_x", raw.wheel_center_x)?,
            half_width_m: positive("wheel_center_y", raw.wheel_center_y)?,
        };
        if !(1..=255).contains(&raw.max_pwm) {
            return Err(ConfigError::Invalid { key: "max_pwm", value: f64::from(raw.max_pwm), why: "must be in 1..=255" });
        }
        Ok(Self {
            geometry,
            body_radius_m: positive("robot_circular_body_radius", raw.robot_circular_body_radius)?,
            collision_clearance_m: positive("robot_collision_clearance", raw.robot_collision_clearance)?,
            max_speed_x_m_s: positive("robot_max_speed_x", raw.robot_max_speed_x)?,
            max_speed_y_m_s: positive("robot_max_speed_y", raw.robot_max_speed_y)?,
            max_speed_w_rad_s: positive("robot_max_speed_w", raw.robot_max_speed_w)?,
            max_pwm: raw.max_pwm,
            motor_serial_port: raw.motor_serial_port,
            motor_baud_rate: raw.motor_baud_rate,
            encoder_serial_port: raw.encoder_serial_port,
            encoder_baud_rate: raw.encoder_baud_rate,
            lidar_baud_rate: raw.lidar_baud_rate,
            lidar_range_m: (
                positive("lidar_detection_range_min", raw.lidar_detection_range_min)?,
                positive("lidar_detection_range_max", raw.lidar_detection_range_max)?,
            ),
        })
    }
}

impl Default for RobotConfig {
    /// The Omobot robot's values (its `omobot.yaml`).
    fn default() -> Self {
        Self {
            geometry: MecanumGeometry::default(),
            body_radius_m: 0.274,
            collision_clearance_m: 0.066,
            max_speed_x_m_s: 0.14,
            max_speed_y_m_s: 0.14,
            max_speed_w_rad_s: 0.7,
            max_pwm: 250,
            motor_serial_port: "/dev/arduinoMot".into(),
            motor_baud_rate: 115_200,
            encoder_serial_port: "/dev/ttyTHS1".into(),
            encoder_baud_rate: 57_600,
            lidar_baud_rate: 230_400,
            lidar_range_m: (0.015, 12.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_robot_config_shape() {
        let text = "wheel_radius: .0395\nwheel_center_x: .0825\nwheel_center_y: .1185\nrobot_circular_body_radius: .274\nrobot_collision_clearance: .066\nrobot_max_speed_x: .14\nrobot_max_speed_y: .14\nrobot_max_speed_w: .7\nmax_pwm: 250\nmotor_baud_rate: 115200\n";
        let c = RobotConfig::from_omobot_yaml(text).unwrap();
        assert_eq!(c.geometry.wheel_radius_m, 0.0395);
        assert_eq!(c.max_pwm, 250);
        assert_eq!(c, RobotConfig { motor_serial_port: String::new(), encoder_serial_port: String::new(), ..RobotConfig::default() });
    }

    #[test]
    fn rejects_bad_values() {
        assert!(RobotConfig::from_omobot_yaml("wheel_radius: [").is_err());
        let neg = "wheel_radius: -1\nwheel_center_x: .0825\nwheel_center_y: .1185\nrobot_circular_body_radius: .274\nrobot_collision_clearance: .066\nrobot_max_speed_x: .14\nrobot_max_speed_y: .14\nrobot_max_speed_w: .7\n";
        assert!(matches!(RobotConfig::from_omobot_yaml(neg), Err(ConfigError::Invalid { key: "wheel_radius", .. })));
    }

    proptest::proptest! {
        #[test]
        fn never_panics(s in "\\PC{0,300}") {
            let _ = RobotConfig::from_omobot_yaml(&s);
        }
    }
}
