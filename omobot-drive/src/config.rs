//! The robot's physical configuration, read from the robot's `omobot.yaml`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::kinematics::MecanumGeometry;
use crate::motor_model::WheelMotorModels;

/// Errors reading a robot configuration.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read: missing, not a regular file, larger than
    /// [`omobot_core::MAX_CONFIG_FILE_BYTES`] or not UTF-8 text.
    #[error("cannot read {path}")]
    Io {
        /// File.
        path: PathBuf,
        /// What failed.
        #[source]
        source: omobot_core::FileError,
    },
    /// Not YAML, or a required key is missing or mistyped.
    #[error("robot config YAML")]
    Yaml(#[from] serde_norway::Error),
    /// A motor calibration key (`ap`, `bp`, `an`, `bn`) does not hold one value per wheel.
    #[error("robot config: `{key}` must have 4 values (FL, FR, RL, RR), found {found}")]
    MotorCalibrationSize {
        /// The key.
        key: &'static str,
        /// Values found.
        found: usize,
    },
    /// Some but not all of the motor calibration keys are given.
    #[error("robot config: the motor calibration needs all of `ap`, `bp`, `an`, `bn`; `{missing}` is missing")]
    MotorCalibrationIncomplete {
        /// A key that is missing.
        missing: &'static str,
    },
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
    /// The per-wheel motor calibration `ω = b + a/u` (`omobot.yaml`'s `bp`/`ap` for positive PWM,
    /// `bn`/`an` for negative); `None` when the file has none of those keys.
    pub motors: Option<WheelMotorModels>,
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
    #[serde(default)]
    ap: Option<Vec<f64>>,
    #[serde(default)]
    bp: Option<Vec<f64>>,
    #[serde(default)]
    an: Option<Vec<f64>>,
    #[serde(default)]
    bn: Option<Vec<f64>>,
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

/// Four finite per-wheel values of a calibration key.
fn wheel_values(key: &'static str, values: &[f64]) -> Result<[f64; 4], ConfigError> {
    let four: [f64; 4] = values.try_into().map_err(|_| ConfigError::MotorCalibrationSize { key, found: values.len() })?;
    match four.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(ConfigError::Invalid { key, value, why: "must be finite" }),
        None => Ok(four),
    }
}

/// The speed-form motor models of `ap bp an bn` (`ω = b + a/u`), `None` when all four are absent.
fn motor_models(raw: &RawConfig) -> Result<Option<WheelMotorModels>, ConfigError> {
    let keys = [("ap", &raw.ap), ("bp", &raw.bp), ("an", &raw.an), ("bn", &raw.bn)];
    if keys.iter().all(|(_, v)| v.is_none()) {
        return Ok(None);
    }
    let [ap, bp, an, bn] = keys.map(|(key, v)| match v {
        Some(values) => wheel_values(key, values),
        None => Err(ConfigError::MotorCalibrationIncomplete { missing: key }),
    });
    Ok(Some(WheelMotorModels::from_speed_coefficients(bp?, ap?, bn?, an?)))
}

impl RobotConfig {
    /// Parses the robot's `omobot.yaml` (keys `wheel_radius`, `wheel_center_x`, `wheel_center_y`,
    /// `robot_circular_body_radius`, `robot_collision_clearance`, `robot_max_speed_*`, `max_pwm`,
    /// serial settings, `lidar_*`, and the motor calibration `ap bp an bn`).
    ///
    /// ```
    /// use omobot_drive::RobotConfig;
    /// let text = "wheel_radius: .0395\nwheel_center_x: .0825\nwheel_center_y: .1185\n\
    ///             robot_circular_body_radius: .274\nrobot_collision_clearance: .066\n\
    ///             robot_max_speed_x: .14\nrobot_max_speed_y: .14\nrobot_max_speed_w: .7\n\
    ///             ap: [-160, -146, -176, -149]\nbp: [4.4, 4.2, 4.4, 4.3]\n\
    ///             an: [-163, -170, -159, -160]\nbn: [-4.4, -4.5, -4.2, -4.5]\n";
    /// let config = RobotConfig::from_omobot_yaml(text).unwrap();
    /// let motors = config.motors.unwrap();
    /// // ω = bp + ap/u for the front-left wheel at full positive PWM.
    /// assert!((motors.wheels[0].speed_for_pwm(255.0) - (4.4 - 160.0 / 255.0)).abs() < 1e-12);
    /// ```
    pub fn from_omobot_yaml(text: &str) -> Result<Self, ConfigError> {
        let raw: RawConfig = serde_norway::from_str(text)?;
        let motors = motor_models(&raw)?;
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
            motors,
        })
    }

    /// Reads and parses an `omobot.yaml` file ([`Self::from_omobot_yaml`]), a regular file of at
    /// most [`omobot_core::MAX_CONFIG_FILE_BYTES`].
    pub fn read(path: &Path) -> Result<Self, ConfigError> {
        let text = omobot_core::read_bounded_text(path, omobot_core::MAX_CONFIG_FILE_BYTES)
            .map_err(|source| ConfigError::Io { path: path.to_path_buf(), source })?;
        Self::from_omobot_yaml(&text)
    }
}

impl Default for RobotConfig {
    /// The Omobot robot's values (its `omobot.yaml`), with the motor calibration
    /// [`WheelMotorModels::omobot_published`].
    ///
    /// This is the single source of the robot's geometry and limits in the workspace: the body
    /// radius (0.274 m), collision clearance (0.066 m), wheel geometry, speed and PWM limits, serial
    /// settings and LiDAR range. Other crates (the costmap, planner, safety stop, simulator) take
    /// them from here (or from a parsed `omobot.yaml`) and must not restate them.
    ///
    /// The published motor models carry no fit statistics (NaN standard errors), so two configs
    /// with `motors: Some(..)` never compare equal with `==`; compare the fields you need.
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
            motors: Some(WheelMotorModels::omobot_published()),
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
        assert_eq!(
            c,
            RobotConfig { motor_serial_port: String::new(), encoder_serial_port: String::new(), motors: None, ..RobotConfig::default() }
        );
    }

    const SHAPE: &str = "wheel_radius: .0395\nwheel_center_x: .0825\nwheel_center_y: .1185\nrobot_circular_body_radius: .274\nrobot_collision_clearance: .066\nrobot_max_speed_x: .14\nrobot_max_speed_y: .14\nrobot_max_speed_w: .7\n";

    #[test]
    fn motor_calibration_maps_ap_bp_an_bn_to_the_speed_form() {
        let text = format!(
            "{SHAPE}ap: [-160, -146, -176, -149]\nbp: [4.4, 4.2, 4.45, 4.3]\nan: [-163, -170, -159, -161]\nbn: [-4.35, -4.5, -4.2, -4.45]\n"
        );
        let m = RobotConfig::from_omobot_yaml(&text).unwrap().motors.unwrap();
        assert_eq!(m.form, crate::ModelForm::Speed);
        let rl = m.wheels[2];
        assert_eq!((rl.positive.b, rl.positive.c, rl.negative.b, rl.negative.c), (4.45, -176.0, -4.2, -159.0));
        // ω = b + a/u on both sides of the dead band.
        assert!((rl.speed_for_pwm(100.0) - (4.45 - 176.0 / 100.0)).abs() < 1e-12);
        assert!((rl.speed_for_pwm(-100.0) - (-4.2 + 159.0 / 100.0)).abs() < 1e-12);
    }

    #[test]
    fn malformed_motor_calibration_is_an_error() {
        let four = "[1, 2, 3, 4]";
        let three = format!("{SHAPE}ap: [1, 2, 3]\nbp: {four}\nan: {four}\nbn: {four}\n");
        assert!(matches!(RobotConfig::from_omobot_yaml(&three), Err(ConfigError::MotorCalibrationSize { key: "ap", found: 3 })));
        let partial = format!("{SHAPE}ap: {four}\nbp: {four}\nan: {four}\n");
        assert!(matches!(RobotConfig::from_omobot_yaml(&partial), Err(ConfigError::MotorCalibrationIncomplete { missing: "bn" })));
        let nan = format!("{SHAPE}ap: {four}\nbp: [1, .nan, 3, 4]\nan: {four}\nbn: {four}\n");
        assert!(matches!(RobotConfig::from_omobot_yaml(&nan), Err(ConfigError::Invalid { key: "bp", .. })));
        let text = format!("{SHAPE}ap: fast\nbp: {four}\nan: {four}\nbn: {four}\n");
        let e = RobotConfig::from_omobot_yaml(&text).unwrap_err();
        assert!(matches!(e, ConfigError::Yaml(_)));
        assert!(std::error::Error::source(&e).is_some());
    }

    #[test]
    fn default_geometry_is_the_robots() {
        let d = RobotConfig::default();
        assert_eq!((d.body_radius_m, d.collision_clearance_m), (0.274, 0.066));
        let published = WheelMotorModels::omobot_published();
        let motors = d.motors.unwrap();
        assert!((0..4).all(|w| motors.wheels[w].positive.c == published.wheels[w].positive.c));
    }

    #[test]
    fn read_names_a_missing_file() {
        let e = RobotConfig::read(Path::new("/nonexistent/omobot.yaml")).unwrap_err();
        assert!(matches!(&e, ConfigError::Io { source: omobot_core::FileError::Io(io), .. } if io.kind() == std::io::ErrorKind::NotFound));
        assert!(e.to_string().contains("/nonexistent/omobot.yaml"));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("omobot.yaml");
        std::fs::write(&path, SHAPE).unwrap();
        assert_eq!(RobotConfig::read(&path).unwrap().geometry, MecanumGeometry::default());
        // Regression (#13): omobot.yaml was read whole, whatever it was (/dev/zero never ends).
        let e = RobotConfig::read(dir.path()).unwrap_err();
        assert!(matches!(&e, ConfigError::Io { source: omobot_core::FileError::NotRegular { .. }, .. }), "{e:?}");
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
