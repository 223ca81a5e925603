//! The hold a supervisor (the robot service, [`crate::RobotService`]) keeps on a running patrol:
//! a stop request checked at every control step and camera frame, so a round ends within one
//! step — the motors braked to a standstill first —, the mission's phase and the last battery
//! reading for a status readout while a round runs, and the pacing of a simulated robot to
//! wall-clock time. The mission drives its backend through [`Controlled`], which does all three.

use std::sync::atomic::{AtomicBool, AtomicU8, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use omobot_core::LaserScan;
use omobot_drive::{BodyTwist, Pose2};

use crate::backend::{BackendError, Frame, RobotBackend};

/// At most this many zero-twist steps to bring the wheels to a standstill on a stop.
const MAX_BRAKE_STEPS: usize = 40;
/// Wheels measured slower than this (body speed, m/s; yaw rate, rad/s) are standing still.
const STILL_M_S: f64 = 0.005;
/// A paced simulator that fell this far behind wall-clock time catches up no more, seconds.
const MAX_PACE_LAG_S: f64 = 1.0;

/// What the mission is doing, for a status readout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RoundPhase {
    /// No round runs.
    Idle,
    /// A round runs: driving to the landmarks, searching, confirming.
    Patrolling,
    /// A round runs and the robot is on its way back to the dock (or docking to charge).
    Docking,
}

impl RoundPhase {
    fn from_u8(v: u8) -> Self {
        match v {
            1 => Self::Patrolling,
            2 => Self::Docking,
            _ => Self::Idle,
        }
    }

    fn to_u8(self) -> u8 {
        match self {
            Self::Idle => 0,
            Self::Patrolling => 1,
            Self::Docking => 2,
        }
    }
}

#[derive(Debug)]
struct Shared {
    stop: Arc<AtomicBool>,
    phase: AtomicU8,
    /// The last battery reading's bits (`f64`; NaN before the first).
    battery_v_bits: AtomicU64,
    on_dock: AtomicBool,
    /// The last twist sent to the motors and the last odometry the wheels measured.
    motion: Mutex<(BodyTwist, BodyTwist)>,
}

/// Shared between a running patrol and its supervisor (clones share one state): the stop
/// request, the mission's phase, the last battery reading, whether the robot is on its dock,
/// and the last motor command and wheel odometry.
#[derive(Debug, Clone)]
pub struct RoundControl {
    shared: Arc<Shared>,
}

impl Default for RoundControl {
    fn default() -> Self {
        Self::new()
    }
}

impl RoundControl {
    /// A control with its own stop flag.
    pub fn new() -> Self {
        Self::with_stop_flag(Arc::new(AtomicBool::new(false)))
    }

    /// A control whose stop request is `stop` (e.g. the flag a signal handler sets).
    pub fn with_stop_flag(stop: Arc<AtomicBool>) -> Self {
        Self {
            shared: Arc::new(Shared {
                stop,
                phase: AtomicU8::new(RoundPhase::Idle.to_u8()),
                battery_v_bits: AtomicU64::new(f64::NAN.to_bits()),
                on_dock: AtomicBool::new(false),
                motion: Mutex::new((BodyTwist::default(), BodyTwist::default())),
            }),
        }
    }

    /// The stop flag (setting it is a stop request; for `signal_hook::flag::register`).
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.shared.stop)
    }

    /// Asks the patrol to stop: the running round (or wait) ends at its next control step.
    pub fn request_stop(&self) {
        self.shared.stop.store(true, Ordering::SeqCst);
    }

    /// Whether a stop was requested.
    pub fn stop_requested(&self) -> bool {
        self.shared.stop.load(Ordering::SeqCst)
    }

    /// What the mission is doing.
    pub fn phase(&self) -> RoundPhase {
        RoundPhase::from_u8(self.shared.phase.load(Ordering::SeqCst))
    }

    pub(crate) fn set_phase(&self, phase: RoundPhase) {
        self.shared.phase.store(phase.to_u8(), Ordering::SeqCst);
    }

    /// The last battery voltage the robot read (unfiltered), volts; `None` before the first.
    pub fn battery_v(&self) -> Option<f64> {
        Some(f64::from_bits(self.shared.battery_v_bits.load(Ordering::SeqCst))).filter(|v| v.is_finite())
    }

    /// Whether the robot sat on its dock at its last control step.
    pub fn on_dock(&self) -> bool {
        self.shared.on_dock.load(Ordering::SeqCst)
    }

    /// The last twist sent to the motors (robot frame).
    pub fn last_command(&self) -> BodyTwist {
        self.motion().0
    }

    /// The motion the wheel encoders measured at the last control step (robot frame).
    pub fn last_odometry(&self) -> BodyTwist {
        self.motion().1
    }

    fn motion(&self) -> (BodyTwist, BodyTwist) {
        *self.shared.motion.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn record(&self, command: BodyTwist, odometry: BodyTwist) {
        *self.shared.motion.lock().unwrap_or_else(PoisonError::into_inner) = (command, odometry);
    }
}

/// Whether a measured twist is a standstill.
pub(crate) fn is_still(odometry: &BodyTwist) -> bool {
    odometry.vx_m_s.hypot(odometry.vy_m_s) < STILL_M_S && odometry.wz_rad_s.abs() < STILL_M_S
}

/// Wall-clock pacing of a simulated backend.
#[derive(Debug)]
struct Pacer {
    /// Simulated seconds per wall-clock second.
    speed: f64,
    /// Wall-clock instant and backend time the pacing counts from.
    anchor: Option<(Instant, f64)>,
}

impl Pacer {
    /// Sleeps until the wall clock has caught up with backend time `time_s`.
    fn pace(&mut self, time_s: f64) {
        let (wall0, sim0) = *self.anchor.get_or_insert((Instant::now(), time_s));
        let due_s = (time_s - sim0) / self.speed;
        let elapsed_s = wall0.elapsed().as_secs_f64();
        if due_s > elapsed_s {
            std::thread::sleep(Duration::from_secs_f64((due_s - elapsed_s).min(MAX_PACE_LAG_S)));
        } else if elapsed_s - due_s > MAX_PACE_LAG_S {
            // Far behind (a slow frame): count from now rather than rush to catch up.
            self.anchor = Some((Instant::now(), time_s));
        }
    }
}

/// The mission's backend: the real one, watched by a [`RoundControl`] and paced.
pub(crate) struct Controlled<B> {
    inner: B,
    control: Option<RoundControl>,
    pacer: Option<Pacer>,
    /// The control period of the last step (for braking), seconds.
    last_dt_s: f64,
    /// Braked already for the current stop request.
    braked: bool,
}

/// The error a controlled backend answers once a stop was requested.
fn stop_error() -> BackendError {
    BackendError::Device {
        device: "patrol".into(),
        source: std::io::Error::new(std::io::ErrorKind::Interrupted, "stop requested: the motors were stopped"),
    }
}

impl<B: RobotBackend> Controlled<B> {
    pub(crate) fn new(inner: B) -> Self {
        Self { inner, control: None, pacer: None, last_dt_s: 0.05, braked: false }
    }

    pub(crate) fn inner(&self) -> &B {
        &self.inner
    }

    pub(crate) fn inner_mut(&mut self) -> &mut B {
        &mut self.inner
    }

    pub(crate) fn set_control(&mut self, control: RoundControl) {
        self.control = Some(control);
    }

    /// Paces the backend to `speed` simulated seconds per wall-clock second (`None`: as fast as
    /// it runs).
    pub(crate) fn set_pace(&mut self, speed: Option<f64>) {
        self.pacer = speed.map(|speed| Pacer { speed, anchor: None });
    }

    pub(crate) fn set_phase(&self, phase: RoundPhase) {
        if let Some(c) = &self.control {
            c.set_phase(phase);
        }
    }

    pub(crate) fn stop_requested(&self) -> bool {
        self.control.as_ref().is_some_and(RoundControl::stop_requested)
    }

    /// Commands a zero twist until the wheels stand still (at most [`MAX_BRAKE_STEPS`] control
    /// periods); returns the last odometry.
    pub(crate) fn brake(&mut self) -> Result<BodyTwist, BackendError> {
        let mut odometry = BodyTwist::default();
        for _ in 0..MAX_BRAKE_STEPS {
            odometry = self.inner.step(&BodyTwist::default(), self.last_dt_s)?;
            if let Some(c) = &self.control {
                c.record(BodyTwist::default(), odometry);
            }
            if is_still(&odometry) {
                break;
            }
        }
        Ok(odometry)
    }

    /// `Err` once a stop was requested, after braking the first time.
    fn check_stop(&mut self) -> Result<(), BackendError> {
        if !self.stop_requested() {
            self.braked = false;
            return Ok(());
        }
        if !self.braked {
            self.braked = true;
            self.brake()?;
        }
        Err(stop_error())
    }
}

impl<B: RobotBackend> RobotBackend for Controlled<B> {
    fn step(&mut self, twist: &BodyTwist, dt_s: f64) -> Result<BodyTwist, BackendError> {
        if dt_s.is_finite() && dt_s > 0.0 {
            self.last_dt_s = dt_s;
        }
        self.check_stop()?;
        let odometry = self.inner.step(twist, dt_s)?;
        if let Some(c) = &self.control {
            c.record(*twist, odometry);
            c.shared.on_dock.store(self.inner.on_dock(), Ordering::SeqCst);
        }
        if let Some(p) = &mut self.pacer {
            p.pace(self.inner.time_s());
        }
        Ok(odometry)
    }

    fn scan(&mut self) -> Result<Option<LaserScan>, BackendError> {
        self.inner.scan()
    }

    fn battery_voltage_v(&mut self) -> Result<f64, BackendError> {
        let v = self.inner.battery_voltage_v()?;
        if let Some(c) = &self.control {
            c.shared.battery_v_bits.store(v.to_bits(), Ordering::SeqCst);
        }
        Ok(v)
    }

    fn capture(&mut self) -> Result<Option<Frame>, BackendError> {
        self.check_stop()?;
        self.inner.capture()
    }

    fn on_dock(&self) -> bool {
        self.inner.on_dock()
    }

    fn time_s(&self) -> f64 {
        self.inner.time_s()
    }

    fn localised(&mut self, t_map_robot: &Pose2) {
        self.inner.localised(t_map_robot);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::images::ImageBank;
    use crate::sim::{SimBackend, SimConfig};
    use crate::world::World;

    fn sim() -> SimBackend {
        let world = World { people: Vec::new(), ..World::builtin_home() };
        let start = world.landmarks.dock.unwrap().pose();
        SimBackend::new(world, ImageBank::from_labelled(Vec::new()), SimConfig::omobot(1, start, 0.9).unwrap()).unwrap()
    }

    #[test]
    fn a_stop_brakes_the_wheels_to_a_standstill_then_refuses_every_step() {
        let control = RoundControl::new();
        let mut b = Controlled::new(sim());
        b.set_control(control.clone());
        let forward = BodyTwist { vx_m_s: 0.2, vy_m_s: 0.0, wz_rad_s: 0.0 };
        for _ in 0..40 {
            b.step(&forward, 0.05).unwrap();
        }
        assert!(!is_still(&control.last_odometry()), "{:?}", control.last_odometry());
        assert_eq!(control.last_command(), forward);
        control.request_stop();
        let t0 = b.time_s();
        let err = b.step(&forward, 0.05).unwrap_err();
        assert!(omobot_alert::error_chain(&err).contains("stop requested"), "{err}");
        // The forward command was never sent again: zero twists until the wheels stood still.
        assert_eq!(control.last_command(), BodyTwist::default());
        assert!(is_still(&control.last_odometry()), "{:?}", control.last_odometry());
        let braked_s = b.time_s() - t0;
        assert!(braked_s > 0.0 && braked_s <= MAX_BRAKE_STEPS as f64 * 0.05 + 1e-9, "{braked_s}");
        // Later steps and frames are refused without moving the robot.
        let (t1, pose) = (b.time_s(), b.inner().true_pose());
        assert!(b.step(&forward, 0.05).is_err() && b.capture().is_err());
        assert_eq!((b.time_s(), b.inner().true_pose()), (t1, pose));
    }

    #[test]
    fn the_battery_and_dock_are_read_through_and_pacing_follows_the_wall_clock() {
        let control = RoundControl::new();
        assert_eq!((control.battery_v(), control.phase()), (None, RoundPhase::Idle));
        let mut b = Controlled::new(sim());
        b.set_control(control.clone());
        b.set_pace(Some(10.0));
        let v = b.battery_voltage_v().unwrap();
        assert_eq!(control.battery_v(), Some(v));
        let wall = Instant::now();
        // 1 s simulated at 10× takes about 0.1 s.
        for _ in 0..20 {
            b.step(&BodyTwist::default(), 0.05).unwrap();
        }
        let took_s = wall.elapsed().as_secs_f64();
        assert!((0.09..1.0).contains(&took_s), "{took_s} s");
        assert!(control.on_dock());
        b.set_phase(RoundPhase::Docking);
        assert_eq!(control.phase(), RoundPhase::Docking);
    }
}
