//! The docking simulator: the true robot pose is integrated from the commanded body velocity
//! through a base with seeded wheel error ([`SlippyBase`]); at the camera rate the marker is
//! rendered into the frame the camera sees from its mount ([`MarkerRenderer`]), the real detector
//! finds it ([`MarkerTracker`]: around the last corners first, then in the whole frame), and the
//! controller ([`DockController`]) answers with the next
//! command. Trials are scored against the ground truth, not the detector's estimate.
//!
//! # Start poses
//! Drawn from one seeded generator, trial by trial: the distance `r` from the docked pose is
//! uniform in area over `[min_distance_m, max_distance_m]` (`r = sqrt(U(r_min², r_max²))`), the
//! bearing `β` off the dock's axis (seen from the docked pose, towards the robot) uniform in
//! `±max_bearing_rad`, and the heading error (robot heading minus docked heading) uniform in
//! `±max_heading_rad`; the position in the dock frame is `(−r·cos β, r·sin β)`.

use image::RgbImage;
use omobot_core::PinholeCamera;
use omobot_drive::{MecanumGeometry, Pose2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::base_sim::{SlipModel, SlippyBase};
use crate::config::{CameraMount, DockMarker};
use crate::controller::{DockController, DockControllerConfig, DockOutcome};
use crate::marker::{DetectError, DetectorSettings, MarkerDetector};
use crate::render::{MarkerRenderer, Nuisance, RenderError, background_for, scaled_to_width};
use crate::report::{TrialReport, TrialResult};
use crate::tracker::MarkerTracker;

/// Most trials in one batch.
pub const MAX_TRIALS: usize = 100_000;

/// A detection's corners are searched around in this many frames after it.
const TRACK_WINDOW_FRAMES: usize = 2;

/// Most worker threads.
pub const MAX_WORKERS: usize = 16;

/// Errors of the simulator.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The detector failed.
    #[error("marker detector")]
    Detect(#[from] DetectError),
    /// The renderer failed.
    #[error("marker renderer")]
    Render(#[from] RenderError),
    /// The camera could not be rescaled to the render size.
    #[error("camera model")]
    Camera(#[from] omobot_core::CameraError),
    /// A setting is out of range.
    #[error("docking simulator: {0}")]
    InvalidConfig(String),
}

/// Where trials start (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartPoses {
    /// Nearest start, metres from the docked pose.
    pub min_distance_m: f64,
    /// Farthest start, metres.
    pub max_distance_m: f64,
    /// Largest bearing off the dock's axis, radians.
    pub max_bearing_rad: f64,
    /// Largest heading error, radians.
    pub max_heading_rad: f64,
}

impl Default for StartPoses {
    /// Within 1.5 m (from 0.3 m) and ±45° of bearing and heading (issue #14).
    fn default() -> Self {
        let q = std::f64::consts::FRAC_PI_4;
        Self { min_distance_m: 0.3, max_distance_m: 1.5, max_bearing_rad: q, max_heading_rad: q }
    }
}

impl StartPoses {
    /// One start pose `T_dock_robot`.
    pub fn draw(&self, rng: &mut impl Rng) -> Pose2 {
        let (a, b) = (self.min_distance_m.powi(2), self.max_distance_m.powi(2));
        let r = if a < b { rng.random_range(a..b).sqrt() } else { self.max_distance_m };
        let sym = |rng: &mut dyn rand::RngCore, m: f64| if m > 0.0 { rng.random_range(-m..=m) } else { 0.0 };
        let bearing = sym(rng, self.max_bearing_rad);
        let heading = sym(rng, self.max_heading_rad);
        Pose2::new(-r * bearing.cos(), r * bearing.sin(), heading)
    }
}

/// Everything a trial needs.
#[derive(Debug, Clone)]
pub struct DockSimConfig {
    /// The dock's marker.
    pub marker: DockMarker,
    /// The camera on the robot.
    pub mount: CameraMount,
    /// The camera's calibration (any size; frames are rendered at `render_width`).
    pub camera: PinholeCamera,
    /// Frames are rendered (and detected) at this width, the height in proportion; the
    /// calibration is rescaled to it.
    pub render_width: u32,
    /// The photo behind the marker (resized and cropped to the frame).
    pub background: RgbImage,
    /// The final-approach controller (its `t_marker_dock` is replaced by the marker's).
    pub controller: DockControllerConfig,
    /// The base's geometry.
    pub geometry: MecanumGeometry,
    /// The base's wheel error.
    pub slip: SlipModel,
    /// The image nuisance.
    pub nuisance: Nuisance,
    /// The detector's tuning ([`DetectorSettings::fast`]).
    pub detector: DetectorSettings,
    /// Camera (and control) rate, Hz.
    pub frame_rate_hz: f64,
    /// Integration step of the base, seconds.
    pub physics_dt_s: f64,
    /// Trials run on this many threads at once (each with its own renderer and detector; the
    /// results do not depend on it).
    pub workers: usize,
    /// Start poses.
    pub start: StartPoses,
    /// Success: true final position error at most this, metres (0.02) …
    pub success_position_m: f64,
    /// … and heading error at most this, radians (3°).
    pub success_heading_rad: f64,
}

impl DockSimConfig {
    /// The defaults for a camera calibration and a background photo: frames at 480 px wide
    /// (480×270 for the robot's 1280×720 camera: three eighths, for speed), 10 Hz, one worker, the default marker, mount, controller, wheel error and nuisance.
    pub fn new(camera: PinholeCamera, background: RgbImage) -> Self {
        Self {
            marker: DockMarker::default(),
            mount: CameraMount::default(),
            camera,
            render_width: 480,
            background,
            controller: DockControllerConfig::default(),
            geometry: MecanumGeometry::default(),
            slip: SlipModel::default(),
            nuisance: Nuisance::default(),
            detector: DetectorSettings::fast(),
            frame_rate_hz: 10.0,
            physics_dt_s: 0.02,
            workers: 1,
            start: StartPoses::default(),
            success_position_m: 0.02,
            success_heading_rad: 3f64.to_radians(),
        }
    }

    /// The camera model of the rendered frames.
    pub fn frame_camera(&self) -> Result<PinholeCamera, SimError> {
        Ok(scaled_to_width(&self.camera, self.render_width)?)
    }

    fn validate(&self) -> Result<(), SimError> {
        let bad = |what: &str| Err(SimError::InvalidConfig(what.to_owned()));
        if !(self.frame_rate_hz.is_finite() && (0.5..=200.0).contains(&self.frame_rate_hz)) {
            return bad("frame_rate_hz must be in 0.5..=200");
        }
        if !(self.physics_dt_s.is_finite() && self.physics_dt_s > 0.0 && self.physics_dt_s <= 1.0 / self.frame_rate_hz) {
            return bad("physics_dt_s must be positive and at most one frame");
        }
        if !(1..=MAX_WORKERS).contains(&self.workers) {
            return bad("workers must be in 1..=16");
        }
        if !(16..=4096).contains(&self.render_width) {
            return bad("render_width must be in 16..=4096");
        }
        Ok(())
    }
}

/// A reusable simulator: the detector, the frame camera and the background, built once.
pub struct DockSim {
    config: DockSimConfig,
    renderer: MarkerRenderer,
    detector: MarkerDetector,
}

impl DockSim {
    /// Builds the detector and the background for `config`.
    pub fn new(config: DockSimConfig) -> Result<Self, SimError> {
        config.validate()?;
        let frame_camera = config.frame_camera()?;
        let background = background_for(&config.background, frame_camera.width, frame_camera.height);
        let detector = MarkerDetector::new(config.marker, frame_camera.clone(), config.detector)?;
        let renderer = MarkerRenderer::new(config.marker, frame_camera, &background, config.nuisance, 0)?;
        Ok(Self { config, renderer, detector })
    }

    /// The configuration.
    pub fn config(&self) -> &DockSimConfig {
        &self.config
    }

    /// One approach from `start`, with wheel error and image nuisance drawn from `seed`.
    pub fn run_trial(&mut self, start: Pose2, seed: u64) -> Result<TrialResult, SimError> {
        self.renderer.reseed(seed);
        let c = &self.config;
        let mut base = SlippyBase::new(c.geometry, c.slip, start, seed ^ 0x5eed_ba5e)
            .ok_or_else(|| SimError::InvalidConfig("wheel error standard deviations must be finite and ≥ 0".into()))?;
        let mut controller = DockController::new(c.controller.with_marker(&c.marker));
        let t_robot_camera = c.mount.t_robot_camera();
        let frame_dt_s = 1.0 / c.frame_rate_hz;
        let substeps = (frame_dt_s / c.physics_dt_s).ceil().max(1.0) as usize;
        let dt_s = frame_dt_s / substeps as f64;
        let max_frames = usize::try_from(c.controller.max_steps).unwrap_or(usize::MAX).saturating_add(1);
        let mut time_s = 0.0;
        let mut path = vec![start];
        let mut tracker = MarkerTracker::new(TRACK_WINDOW_FRAMES);
        let outcome = loop {
            let frame = self.renderer.render(&c.mount.t_camera_marker(&base.pose, &c.marker.t_dock_marker))?;
            let seen = tracker.track(&self.detector, &frame)?;
            let t_robot_marker = seen.map(|d| t_robot_camera * d.t_camera_marker);
            let step = controller.step(t_robot_marker.as_ref(), time_s);
            if let Some(outcome) = step.outcome {
                break outcome;
            }
            if tracker.frames() >= max_frames {
                break DockOutcome::GaveUp(crate::DockFailure::StepLimit);
            }
            for _ in 0..substeps {
                base.step(&step.command, dt_s);
            }
            time_s += frame_dt_s;
            path.push(base.pose);
        };
        let end = base.pose;
        Ok(TrialResult {
            start,
            outcome,
            end,
            position_error_m: end.x_m.hypot(end.y_m),
            heading_error_rad: end.theta_rad.abs(),
            time_s,
            frames_seen: tracker.frames_seen(),
            frames: tracker.frames(),
            path,
        })
    }
}

/// The seed of trial `i` of a batch seeded with `seed`.
fn trial_seed(seed: u64, i: usize) -> u64 {
    seed.wrapping_add((i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// `count` approaches from start poses drawn with `seed` (see the module docs), each through the
/// renderer, the real detector and the controller; `on_trial` sees each result as it ends (in
/// order of ending with several workers). The report is in trial order and the same for any
/// number of workers.
pub fn run_trials_with(
    config: &DockSimConfig,
    count: usize,
    seed: u64,
    mut on_trial: impl FnMut(usize, &TrialResult) + Send,
) -> Result<TrialReport, SimError> {
    if count > MAX_TRIALS {
        return Err(SimError::InvalidConfig(format!("at most {MAX_TRIALS} trials, not {count}")));
    }
    config.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let starts: Vec<Pose2> = (0..count).map(|_| config.start.draw(&mut rng)).collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new((vec![None; count], &mut on_trial));
    let work = || -> Result<(), SimError> {
        let mut sim = DockSim::new(config.clone())?;
        loop {
            let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let Some(start) = starts.get(i) else { return Ok(()) };
            let result = sim.run_trial(*start, trial_seed(seed, i))?;
            let mut guard = results.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            (guard.1)(i, &result);
            guard.0[i] = Some(result);
        }
    };
    let outcomes: Vec<Result<(), SimError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..config.workers.min(count.max(1))).map(|_| s.spawn(work)).collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|_| Err(SimError::InvalidConfig("a trial worker panicked".into())))).collect()
    });
    outcomes.into_iter().collect::<Result<Vec<()>, SimError>>()?;
    let (slots, _) = results.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
    let trials = slots.into_iter().flatten().collect();
    Ok(TrialReport { trials, success_position_m: config.success_position_m, success_heading_rad: config.success_heading_rad })
}

/// [`run_trials_with`] without a progress callback.
pub fn run_trials(config: &DockSimConfig, count: usize, seed: u64) -> Result<TrialReport, SimError> {
    run_trials_with(config, count, seed, |_, _| {})
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn start_poses_stay_in_their_bounds() {
        let s = StartPoses::default();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..1000 {
            let p = s.draw(&mut rng);
            let r = p.x_m.hypot(p.y_m);
            assert!((0.3..=1.5).contains(&r), "{p:?}");
            assert!(p.y_m.atan2(-p.x_m).abs() <= s.max_bearing_rad + 1e-12);
            assert!(p.theta_rad.abs() <= s.max_heading_rad);
        }
    }
}
