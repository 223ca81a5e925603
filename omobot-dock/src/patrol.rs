//! The ArUco final approach inside the patrol: [`MarkerApproach`] is an
//! [`omobot_patrol::DockApproach`] (each camera frame of the robot through the [`MarkerDetector`],
//! the [`DockController`] answering with the next command through the mission's
//! [`omobot_patrol::DockPlant`]), and [`MarkerScene`] an [`omobot_patrol::SceneCamera`] that draws
//! the dock's marker into the simulator's camera frames from the true pose ([`MarkerRenderer`]),
//! so the real detector runs during a simulated patrol's docking. [`marker_dock_factory`] builds
//! both for a [`omobot_patrol::PatrolRunner`] run.

use std::sync::Arc;

use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Point3};
use omobot_core::PinholeCamera;
use omobot_drive::{BodyTwist, MecanumGeometry, Pose2, WheelMotorModels};
use omobot_patrol::{
    ApproachEnd, ApproachError, ApproachOutcome, DockApproach, DockApproachFactory, DockPlant, SceneCamera, SceneError, SimBackend,
};

use crate::config::{CameraMount, DockMarker, planar_isometry};
use crate::controller::{DockController, DockControllerConfig, DockOutcome};
use crate::marker::{DetectorSettings, MarkerDetector};
use crate::render::{MarkerRenderer, Nuisance, background_for, scaled_to_width};
use crate::tracker::MarkerTracker;

/// Tuning of the patrol's final approach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerApproachConfig {
    /// The dock's marker.
    pub marker: DockMarker,
    /// The camera on the robot (its forward offset must be the mission's camera position).
    pub mount: CameraMount,
    /// The final-approach controller (its `t_marker_dock` is replaced by the marker's).
    pub controller: DockControllerConfig,
    /// The detector's tuning.
    pub detector: DetectorSettings,
    /// Frames read (and commands sent) per second, Hz.
    pub frame_rate_hz: f64,
    /// The navigator stops this far in front of the dock, metres.
    pub start_distance_m: f64,
    /// The base's geometry (for the wheel speeds of a command).
    pub geometry: MecanumGeometry,
    /// The slowest wheel speed the motors turn at reliably, rad/s: a command whose fastest wheel
    /// is slower is driven at this speed for part of the frame instead (the same average), since
    /// the motors' dead band would swallow it (0: no such pulsing).
    pub min_wheel_speed_rad_s: f64,
}

impl Default for MarkerApproachConfig {
    /// The default marker, mount and controller, OpenCV's thresholding, 10 Hz, from 0.6 m; the
    /// Omobot's geometry and the dead band of its published motor fits.
    fn default() -> Self {
        Self {
            marker: DockMarker::default(),
            mount: CameraMount::default(),
            controller: DockControllerConfig::default(),
            detector: DetectorSettings::default(),
            frame_rate_hz: 10.0,
            start_distance_m: 0.6,
            geometry: MecanumGeometry::default(),
            min_wheel_speed_rad_s: min_wheel_speed_rad_s(&WheelMotorModels::omobot_published()),
        }
    }
}

/// The slowest wheel speed every motor reaches at the edge of its dead band (both directions),
/// plus 5 %, rad/s: slower commands do not turn the wheels (the Omobot's fits: about 1.3 rad/s,
/// 5 cm/s at the rim).
pub fn min_wheel_speed_rad_s(models: &WheelMotorModels) -> f64 {
    let edge = |m: &omobot_drive::MotorModel| {
        let (p, n) = (m.speed_for_pwm(m.dead_band_pwm), m.speed_for_pwm(-m.dead_band_pwm));
        p.abs().max(n.abs())
    };
    1.05 * models.wheels.iter().map(edge).filter(|v| v.is_finite()).fold(0.0, f64::max)
}

/// Drives a command for one frame: as it is, or, when its fastest wheel is below the motors'
/// smallest speed, at that speed for the share of the frame's control periods that gives the
/// same average (the fractions carried from frame to frame in `carry`).
fn drive_frame(
    plant: &mut dyn DockPlant,
    command: &BodyTwist,
    frame_dt_s: f64,
    config: &MarkerApproachConfig,
    carry: &mut f64,
) -> Result<(), ApproachError> {
    let peak = config.geometry.inverse(command).to_array().iter().fold(0.0_f64, |m, w| m.max(w.abs()));
    if peak <= 0.0 || !peak.is_finite() || peak >= config.min_wheel_speed_rad_s {
        *carry = 0.0;
        plant.drive(command, frame_dt_s)?;
        return Ok(());
    }
    let period_s = plant.control_period_s().max(1e-3);
    let periods = (frame_dt_s / period_s).round().max(1.0);
    let scale = config.min_wheel_speed_rad_s / peak;
    *carry += periods / scale;
    let on = carry.floor().min(periods);
    *carry = (*carry - on).clamp(0.0, 1.0);
    if on > 0.0 {
        let boosted = BodyTwist { vx_m_s: command.vx_m_s * scale, vy_m_s: command.vy_m_s * scale, wz_rad_s: command.wz_rad_s * scale };
        plant.drive(&boosted, on * period_s)?;
    }
    if periods - on > 0.0 {
        plant.drive(&BodyTwist::default(), (periods - on) * period_s)?;
    }
    Ok(())
}

/// A detection's corners are searched around in this many frames after it.
const TRACK_WINDOW_FRAMES: usize = 4;

/// The ArUco final approach as the patrol runs it (see the module docs).
pub struct MarkerApproach {
    config: MarkerApproachConfig,
    /// The detector for the current frame size.
    detector: Option<MarkerDetector>,
}

impl MarkerApproach {
    /// An approach tuned by `config`. The detector is made for the first frame's size, from the
    /// mission's camera calibration (rescaled) or, without one, the Omobot camera's nominal field
    /// of view at 1280×720 (the simulator's camera).
    pub fn new(config: MarkerApproachConfig) -> Self {
        Self { config, detector: None }
    }

    /// The detector for `width`×`height` frames.
    fn detector_for(&mut self, width: u32, height: u32, calibration: Option<&PinholeCamera>) -> Result<&MarkerDetector, ApproachError> {
        let fits = |d: &MarkerDetector| (d.camera().width, d.camera().height) == (width, height);
        if !self.detector.as_ref().is_some_and(fits) {
            let failed = |what| move |e: omobot_core::CameraError| ApproachError::Failed { what, source: Box::new(e) };
            let nominal = match calibration {
                Some(c) => c.clone(),
                None => PinholeCamera::from_hfov(omobot_core::OMOBOT_CAMERA_HFOV_RAD, 1280, 720).map_err(failed("nominal camera"))?,
            };
            let camera = nominal.scaled_to(width, height).map_err(failed("camera rescaled to the frame"))?;
            let detector = MarkerDetector::new(self.config.marker, camera, self.config.detector)
                .map_err(|e| ApproachError::Failed { what: "marker detector", source: Box::new(e) })?;
            self.detector = Some(detector);
        }
        self.detector.as_ref().ok_or(ApproachError::Failed { what: "marker detector", source: "not built".into() })
    }
}

impl DockApproach for MarkerApproach {
    fn start_distance_m(&self) -> f64 {
        self.config.start_distance_m
    }

    fn approach(&mut self, plant: &mut dyn DockPlant) -> Result<ApproachOutcome, ApproachError> {
        let c = self.config;
        let mut controller = DockController::new(c.controller.with_marker(&c.marker));
        let t_robot_camera = c.mount.t_robot_camera();
        let frame_dt_s = 1.0 / c.frame_rate_hz.clamp(0.5, 100.0);
        let mut tracker = MarkerTracker::new(TRACK_WINDOW_FRAMES);
        let mut carry = 0.0;
        let outcome = loop {
            let seen = match plant.capture()? {
                Some(frame) => {
                    let (w, h) = frame.image.dimensions();
                    let detector = self.detector_for(w, h, plant.camera())?;
                    tracker
                        .track(detector, &frame.image)
                        .map_err(|e| ApproachError::Failed { what: "marker detection", source: Box::new(e) })?
                }
                None => {
                    tracker.skip();
                    None
                }
            };
            let t_robot_marker = seen.map(|d| t_robot_camera * d.t_camera_marker);
            let step = controller.step(t_robot_marker.as_ref(), plant.time_s());
            if let Some(outcome) = step.outcome {
                break outcome;
            }
            drive_frame(plant, &step.command, frame_dt_s, &c, &mut carry)?;
        };
        // Stop the wheels.
        plant.drive(&BodyTwist::default(), frame_dt_s)?;
        let (end, retries) = match outcome {
            DockOutcome::Docked { error_m, error_rad, retries } => (ApproachEnd::Docked { error_m, error_rad }, retries),
            DockOutcome::GaveUp(why) => (ApproachEnd::GaveUp { reason: why.to_string() }, controller.retries()),
        };
        Ok(ApproachOutcome { end, retries, frames: tracker.frames(), frames_seen: tracker.frames_seen() })
    }
}

/// What the simulator's camera sees of the dock.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerSceneConfig {
    /// The dock's marker.
    pub marker: DockMarker,
    /// The camera's height above the floor, metres (its position and heading come from the
    /// simulator).
    pub camera_height_m: f64,
    /// Frames are drawn at this width (the height in proportion; the simulator's camera model
    /// rescaled), pixels.
    pub render_width: u32,
    /// The marker is drawn only this close, metres.
    pub max_range_m: f64,
    /// The image nuisance.
    pub nuisance: Nuisance,
    /// Seed of the nuisance.
    pub seed: u64,
}

impl Default for MarkerSceneConfig {
    /// The default marker and mount height, 480 px wide frames, within 2 m (the approach starts
    /// 0.6 m in front of the dock, under 1 m from the marker), the default nuisance.
    fn default() -> Self {
        Self {
            marker: DockMarker::default(),
            camera_height_m: CameraMount::default().height_m,
            render_width: 480,
            max_range_m: 2.0,
            nuisance: Nuisance::default(),
            seed: 14,
        }
    }
}

/// The dock's wall as the camera sees it with nothing else in view: a plain wall above the
/// horizon (the camera is level), the floor below it, a soft gradient on each.
pub fn wall_background(width: u32, height: u32) -> RgbImage {
    let horizon = f64::from(height) / 2.0;
    RgbImage::from_fn(width, height, |u, v| {
        let (x, y) = (f64::from(u) / f64::from(width.max(1)), f64::from(v));
        let shade = |base: f64, k: f64| (base + k * (x - 0.5)).clamp(0.0, 255.0) as u8;
        if y < horizon {
            let g = shade(196.0 - 20.0 * (horizon - y) / horizon, 14.0);
            Rgb([g, g.saturating_sub(6), g.saturating_sub(16)])
        } else {
            let g = shade(120.0 + 30.0 * (y - horizon) / horizon, -10.0);
            Rgb([g, g.saturating_sub(14), g.saturating_sub(30)])
        }
    })
}

/// Draws the dock's marker into the simulator's frames (see the module docs).
pub struct MarkerScene {
    config: MarkerSceneConfig,
    /// The frames' camera model.
    camera: PinholeCamera,
    /// The marker's true pose on the map, `T_map_marker` (the map's 3-D frame, z up).
    t_map_marker: Isometry3<f64>,
    /// Made at the first frame drawn.
    renderer: Option<MarkerRenderer>,
}

impl MarkerScene {
    /// The marker of a dock at `t_map_dock` (true pose on the map) in frames of `camera` (the
    /// simulator's; rescaled to the render width).
    pub fn new(config: MarkerSceneConfig, camera: &PinholeCamera, t_map_dock: Pose2) -> Result<Self, omobot_core::CameraError> {
        let camera = scaled_to_width(camera, config.render_width.max(16))?;
        let t_map_marker = planar_isometry(&t_map_dock) * config.marker.t_dock_marker;
        Ok(Self { config, camera, t_map_marker, renderer: None })
    }

    /// The frames' camera model.
    pub fn camera(&self) -> &PinholeCamera {
        &self.camera
    }

    /// The marker as the camera at `t_map_camera` (planar) sees it, `T_camera_marker`.
    pub fn t_camera_marker(&self, t_map_camera: &Pose2) -> Isometry3<f64> {
        let at_camera = CameraMount { forward_m: 0.0, left_m: 0.0, height_m: self.config.camera_height_m };
        at_camera.t_camera_marker(t_map_camera, &self.t_map_marker)
    }

    /// Whether the marker's sheet faces the camera within range and falls (at least partly) in
    /// the frame.
    fn in_view(&self, t_camera_marker: &Isometry3<f64>) -> bool {
        let centre = t_camera_marker.translation.vector;
        let normal = t_camera_marker.rotation * nalgebra::Vector3::z();
        if centre.norm() > self.config.max_range_m || normal.dot(&centre) >= 0.0 {
            return false;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for c in self.config.marker.sheet_corners_marker() {
            let p = t_camera_marker * Point3::from(c);
            if p.z < 0.05 {
                return false;
            }
            let (u, v) = (self.camera.fx * p.x / p.z + self.camera.cx, self.camera.fy * p.y / p.z + self.camera.cy);
            lo = [lo[0].min(u), lo[1].min(v)];
            hi = [hi[0].max(u), hi[1].max(v)];
        }
        hi[0] > 0.0 && hi[1] > 0.0 && lo[0] < f64::from(self.camera.width) && lo[1] < f64::from(self.camera.height)
    }
}

impl SceneCamera for MarkerScene {
    fn anchor_m(&self) -> (f64, f64) {
        (self.t_map_marker.translation.x, self.t_map_marker.translation.y)
    }

    fn render(&mut self, t_map_camera: &Pose2, behind: Option<&RgbImage>) -> Result<Option<RgbImage>, SceneError> {
        let t_camera_marker = self.t_camera_marker(t_map_camera);
        if !self.in_view(&t_camera_marker) {
            return Ok(None);
        }
        let (w, h) = (self.camera.width, self.camera.height);
        if self.renderer.is_none() {
            let wall = wall_background(w, h);
            self.renderer =
                Some(MarkerRenderer::new(self.config.marker, self.camera.clone(), &wall, self.config.nuisance, self.config.seed)?);
        }
        let Some(renderer) = self.renderer.as_mut() else { return Ok(None) };
        let frame = match behind {
            Some(photo) => renderer.render_over(&background_for(photo, w, h), &t_camera_marker)?,
            None => renderer.render(&t_camera_marker)?,
        };
        Ok(Some(frame))
    }
}

/// The final approach for a [`omobot_patrol::PatrolRunner`] run
/// ([`omobot_patrol::RunnerOptions::dock_approach`]): on the simulator it also plugs a
/// [`MarkerScene`] of `scene` at the world's true dock into the simulator's camera (if the scene
/// cannot be made for the simulator's camera, none is plugged in and the approach will not see
/// the marker: it gives up, as on a robot whose dock has no marker).
pub fn marker_dock_factory(approach: MarkerApproachConfig, scene: MarkerSceneConfig) -> DockApproachFactory {
    Arc::new(move |sim: Option<&mut SimBackend>| {
        if let Some(sim) = sim
            && let Some(dock) = sim.world().landmarks.dock.map(|d| d.pose())
            && let Ok(s) = MarkerScene::new(scene.clone(), sim.camera(), dock)
        {
            sim.set_scene(Box::new(s));
        }
        Box::new(MarkerApproach::new(approach)) as Box<dyn DockApproach>
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use omobot_patrol::{BackendError, Frame};

    /// Records what is driven, period by period.
    struct Recorder {
        driven: Vec<BodyTwist>,
    }

    impl DockPlant for Recorder {
        fn time_s(&self) -> f64 {
            0.05 * self.driven.len() as f64
        }
        fn control_period_s(&self) -> f64 {
            0.05
        }
        fn drive(&mut self, twist: &BodyTwist, dt_s: f64) -> Result<usize, BackendError> {
            for _ in 0..(dt_s / 0.05).round().max(1.0) as usize {
                self.driven.push(*twist);
            }
            Ok(0)
        }
        fn capture(&mut self) -> Result<Option<Frame>, BackendError> {
            Ok(None)
        }
        fn camera(&self) -> Option<&PinholeCamera> {
            None
        }
    }

    #[test]
    fn commands_below_the_motors_dead_band_are_pulsed_at_the_same_average() {
        let config = MarkerApproachConfig::default();
        assert!((1.2..1.5).contains(&config.min_wheel_speed_rad_s), "{}", config.min_wheel_speed_rad_s);
        let mut plant = Recorder { driven: vec![] };
        let mut carry = 0.0;
        // 8 mm/s forward: 0.2 rad/s at the wheels, far below the dead band.
        let slow = BodyTwist { vx_m_s: 0.008, vy_m_s: 0.0, wz_rad_s: 0.0 };
        for _ in 0..50 {
            drive_frame(&mut plant, &slow, 0.1, &config, &mut carry).unwrap();
        }
        assert_eq!(plant.driven.len(), 100, "every frame is two control periods");
        let moving: Vec<&BodyTwist> = plant.driven.iter().filter(|t| t.vx_m_s > 0.0).collect();
        assert!(!moving.is_empty() && moving.len() < 30);
        for t in &moving {
            let peak = config.geometry.inverse(t).to_array().iter().fold(0.0_f64, |m, w| m.max(w.abs()));
            assert!((peak - config.min_wheel_speed_rad_s).abs() < 1e-9, "driven at the motors' smallest speed");
        }
        let distance_m: f64 = plant.driven.iter().map(|t| t.vx_m_s * 0.05).sum();
        assert!((distance_m - 0.008 * 5.0).abs() < 0.003, "{distance_m} m in 5 s");
        // A command the motors can follow is driven as it is.
        let mut plant = Recorder { driven: vec![] };
        let fast = BodyTwist { vx_m_s: 0.08, vy_m_s: 0.0, wz_rad_s: 0.1 };
        drive_frame(&mut plant, &fast, 0.1, &config, &mut carry).unwrap();
        assert_eq!(plant.driven, [fast, fast]);
    }
}
