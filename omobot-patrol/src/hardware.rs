//! The robot's boards behind [`RobotBackend`]: the motor board (ASCII PWM lines), the encoder
//! board (ASCII wheel-speed/voltage lines) and the LD19 LiDAR (binary packets), on the serial
//! ports and baud rates of `omobot.yaml`, through the codecs of `omobot-drive`. Camera frames
//! come from a pluggable [`CameraSource`]: by default the folder a capture process writes into
//! (the newest JPEG or PNG, [`FolderCamera`], so any camera stack can feed the mission), or any
//! other source given with [`HardwareBackend::with_camera`] or put into its [`CameraSlot`]
//! (`omobot-stream`'s OpenCV capture of a V4L2 device, a video file or an RTSP stream).
//!
//! LD19 angles are clockwise from the sensor's front; they are turned into counter-clockwise
//! robot-frame angles, and each full turn becomes one [`LaserScan`] of `beams` bins.

use std::io::{Read, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use omobot_core::LaserScan;
use omobot_drive::protocol::{encoder::EncoderDecoder, ld19::Ld19Decoder, motor};
use omobot_drive::{BodyTwist, MecanumGeometry, PwmCommand, RobotConfig, SysIdController, WheelController, WheelMotorModels};

use crate::backend::{BackendError, Frame, RobotBackend};
use crate::camera::{CameraSlot, CameraSource, FolderCamera};
use crate::runner::{HardwareSection, RunnerError};

/// Ports and conversion factors.
#[derive(Debug, Clone, PartialEq)]
pub struct HardwareConfig {
    /// Motor board port and baud rate (omobot.yaml: /dev/arduinoMot, 115200).
    pub motor_port: (String, u32),
    /// Encoder board port and baud rate (/dev/ttyTHS1, 57600).
    pub encoder_port: (String, u32),
    /// LD19 port and baud rate (230400).
    pub lidar_port: (String, u32),
    /// Folder the camera frames appear in (the default camera, a [`FolderCamera`]; see
    /// [`HardwareBackend::with_camera`] for other sources).
    pub camera_dir: Option<PathBuf>,
    /// Volts per raw ADC count of the encoder board's voltage field.
    pub volts_per_count: f64,
    /// Base geometry.
    pub geometry: MecanumGeometry,
    /// Motor models for the PWM controller.
    pub motors: WheelMotorModels,
    /// Bins per LiDAR turn.
    pub beams: usize,
}

impl HardwareConfig {
    /// The configuration of the robot `robot` (its `omobot.yaml`: ports, baud rates, geometry,
    /// motor models) with the run configuration's `[hardware]` section's overrides (ports, the
    /// LD19's port, default `/dev/ttyUSB0`, the camera folder, the required ADC scale).
    pub fn for_robot(robot: &RobotConfig, section: &HardwareSection) -> Result<Self, RunnerError> {
        let (r, h) = (robot, section);
        Ok(Self {
            motor_port: (h.motor_port.clone().unwrap_or(r.motor_serial_port.clone()), h.motor_baud.unwrap_or(r.motor_baud_rate)),
            encoder_port: (h.encoder_port.clone().unwrap_or(r.encoder_serial_port.clone()), h.encoder_baud.unwrap_or(r.encoder_baud_rate)),
            lidar_port: (h.lidar_port.clone().unwrap_or("/dev/ttyUSB0".into()), h.lidar_baud.unwrap_or(r.lidar_baud_rate)),
            camera_dir: h.camera_dir.clone(),
            volts_per_count: h.volts_per_count.ok_or(RunnerError::MissingVoltsPerCount)?,
            geometry: r.geometry,
            motors: r.motors.unwrap_or_else(WheelMotorModels::omobot_published),
            beams: 450,
        })
    }
}

/// A byte stream the backend talks to (a serial port, or anything else that reads and writes).
pub trait Port: Read + Write + Send {}
impl<T: Read + Write + Send> Port for T {}

/// The real robot.
pub struct HardwareBackend {
    config: HardwareConfig,
    motor: Box<dyn Port>,
    encoder: Box<dyn Port>,
    lidar: Box<dyn Port>,
    encoder_decoder: EncoderDecoder,
    lidar_decoder: Ld19Decoder,
    controller: SysIdController,
    odom: BodyTwist,
    voltage_v: f64,
    turn: Vec<(f64, f64)>,
    last_angle: Option<f64>,
    scan: Option<LaserScan>,
    started: Instant,
    camera: CameraSlot,
    /// Lines and packets that failed to decode (counted, skipped).
    pub decode_errors: usize,
}

impl std::fmt::Debug for HardwareBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HardwareBackend")
            .field("config", &self.config)
            .field("camera", &self.camera)
            .field("decode_errors", &self.decode_errors)
            .finish_non_exhaustive()
    }
}

/// Everything a port has now (reads until it times out or would block).
fn read_available(port: &mut dyn Port, device: &str) -> Result<Vec<u8>, BackendError> {
    let mut out = Vec::new();
    let mut buf = [0u8; 512];
    loop {
        match port.read(&mut buf) {
            Ok(0) => return Ok(out),
            Ok(n) => out.extend_from_slice(&buf[..n]),
            Err(e) if matches!(e.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock) => return Ok(out),
            Err(source) => return Err(BackendError::Device { device: device.to_string(), source }),
        }
    }
}

fn open(port: &(String, u32)) -> Result<Box<dyn Port>, BackendError> {
    let p = serialport::new(&port.0, port.1)
        .timeout(Duration::from_millis(5))
        .open()
        .map_err(|source| BackendError::Serial { port: port.0.clone(), source })?;
    Ok(Box::new(p))
}

impl HardwareBackend {
    /// Opens the three serial ports; the camera is the folder `camera_dir`, if set.
    pub fn open(config: HardwareConfig) -> Result<Self, BackendError> {
        let (m, e, l) = (open(&config.motor_port)?, open(&config.encoder_port)?, open(&config.lidar_port)?);
        Ok(Self::with_ports(config, m, e, l))
    }

    /// Uses already opened streams (a test harness or another transport); the camera is the
    /// folder `camera_dir`, if set.
    pub fn with_ports(config: HardwareConfig, motor: Box<dyn Port>, encoder: Box<dyn Port>, lidar: Box<dyn Port>) -> Self {
        let camera = CameraSlot::new(config.camera_dir.as_ref().map(|d| Box::new(FolderCamera::new(d)) as Box<dyn CameraSource>));
        Self {
            camera,
            controller: SysIdController { models: config.motors, max_pwm: 255.0 },
            config,
            motor,
            encoder,
            lidar,
            encoder_decoder: EncoderDecoder::default(),
            lidar_decoder: Ld19Decoder::default(),
            odom: BodyTwist::default(),
            voltage_v: f64::NAN,
            turn: Vec::new(),
            last_angle: None,
            scan: None,
            started: Instant::now(),
            decode_errors: 0,
        }
    }

    /// Reads camera frames from `source` instead of the configured folder.
    pub fn with_camera(self, source: Box<dyn CameraSource>) -> Self {
        self.camera.replace(Some(source));
        self
    }

    /// The backend's camera (clones share it): replacing its source changes what
    /// [`RobotBackend::capture`] reads from the next frame on.
    pub fn camera_slot(&self) -> CameraSlot {
        self.camera.clone()
    }

    fn pump(&mut self) -> Result<(), BackendError> {
        for r in self.encoder_decoder.push(&read_available(self.encoder.as_mut(), &self.config.encoder_port.0)?) {
            match r {
                Ok(s) => {
                    self.odom = self.config.geometry.forward(&s.wheel_speeds(self.config.geometry.wheel_radius_m));
                    self.voltage_v = s.voltage_raw * self.config.volts_per_count;
                }
                Err(_) => self.decode_errors += 1,
            }
        }
        for r in self.lidar_decoder.push(&read_available(self.lidar.as_mut(), &self.config.lidar_port.0)?) {
            match r {
                Ok(packet) => {
                    for (a, p) in packet.angles_rad().iter().zip(&packet.points) {
                        self.add_point(*a, f64::from(p.distance_mm) / 1000.0);
                    }
                }
                Err(_) => self.decode_errors += 1,
            }
        }
        Ok(())
    }

    fn add_point(&mut self, cw_angle_rad: f64, range_m: f64) {
        if self.last_angle.is_some_and(|last| cw_angle_rad + 1.0 < last) {
            self.finish_turn();
        }
        self.last_angle = Some(cw_angle_rad);
        self.turn.push((omobot_core::wrap_to_pi(-cw_angle_rad), range_m));
    }

    fn finish_turn(&mut self) {
        let n = self.config.beams.max(8);
        let inc = std::f64::consts::TAU / n as f64;
        let mut ranges = vec![f64::INFINITY; n];
        for &(a, r) in &self.turn {
            if r <= 0.0 {
                continue;
            }
            let k = (((a + std::f64::consts::PI) / inc).floor() as usize).min(n - 1);
            ranges[k] = ranges[k].min(r);
        }
        self.turn.clear();
        self.scan = Some(LaserScan {
            angle_min_rad: -std::f64::consts::PI,
            angle_increment_rad: inc,
            ranges_m: ranges,
            range_min_m: 0.02,
            range_max_m: 12.0,
        });
    }
}

impl RobotBackend for HardwareBackend {
    fn step(&mut self, twist: &BodyTwist, dt_s: f64) -> Result<BodyTwist, BackendError> {
        let cmd: PwmCommand = self.controller.command(&self.config.geometry, twist);
        self.motor
            .write_all(motor::encode(&cmd).as_bytes())
            .and_then(|()| self.motor.flush())
            .map_err(|source| BackendError::Device { device: self.config.motor_port.0.clone(), source })?;
        let until = Instant::now() + Duration::from_secs_f64(dt_s.max(0.0));
        loop {
            self.pump()?;
            if Instant::now() >= until {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        Ok(self.odom)
    }

    fn scan(&mut self) -> Result<Option<LaserScan>, BackendError> {
        self.pump()?;
        Ok(self.scan.take())
    }

    fn battery_voltage_v(&mut self) -> Result<f64, BackendError> {
        self.pump()?;
        Ok(self.voltage_v)
    }

    fn capture(&mut self) -> Result<Option<Frame>, BackendError> {
        self.camera.latest_frame()
    }

    fn on_dock(&self) -> bool {
        false
    }

    fn time_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}
