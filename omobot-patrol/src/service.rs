//! The robot service (`omobot-robot`), the long-running process the robot starts at boot:
//! [`RobotService`] owns a [`PatrolRunner`] and runs rounds on a schedule (every N minutes of
//! wall-clock time, `[service]` of the run configuration: [`ServiceConfig`]) and on request (the
//! paper's wearable or loud-noise trigger, through the service's local socket — a line protocol:
//! `status`, `round`, `stop` — or a [`ServiceHandle`]); between rounds the robot stands (charging
//! on its dock). A status snapshot ([`ServiceStatus`]) is readable at any time. A stop request
//! (the flag a signal handler sets, or `stop` on the socket) ends the running round within one
//! control step with the motors braked to a standstill first ([`RoundControl`]), then the alert
//! courier shuts down keeping every undelivered alert in its outbox, and the socket file goes.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use omobot_alert::{CourierEvent, CourierHandle, ShutdownReport};
use omobot_drive::BodyTwist;
use serde::{Deserialize, Serialize};

use crate::images::ImageBank;
use crate::mission::MissionError;
use crate::round_control::{RoundControl, RoundPhase, is_still};
use crate::runner::{DetectorOptions, PatrolRunner, RoundSummary, RunnerConfig, RunnerError, RunnerOptions};
use crate::service_socket::SocketServer;
use crate::world::World;

/// The longest command line the socket reads, bytes (its newline included).
pub const MAX_COMMAND_BYTES: usize = 256;
/// The shortest and longest round period, seconds (one second; one week).
const PERIOD_BOUNDS_S: (f64, f64) = (1.0, 7.0 * 24.0 * 3600.0);
/// The fastest a simulated robot may be paced, simulated seconds per wall-clock second.
const MAX_SIM_SPEED: f64 = 1000.0;
/// The longest the courier may be given to finish its deliveries at a stop, seconds.
const MAX_SHUTDOWN_GRACE_S: f64 = 600.0;
/// Between rounds the robot stands in slices of this much wall-clock time, seconds; triggers and
/// stop requests are seen between slices.
const IDLE_SLICE_S: f64 = 0.1;
/// Delivery events are collected between rounds at most this often, seconds.
const DELIVERY_POLL_S: f64 = 1.0;

/// Errors of the robot service.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// A `[service]` setting is out of range.
    #[error("[service] {0}")]
    InvalidConfig(&'static str),
    /// The patrol could not be set up.
    #[error("setting up the patrol")]
    Setup(#[source] Box<RunnerError>),
    /// The socket could not be made or served.
    #[error("socket {}", path.display())]
    Socket {
        /// The socket's path.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Another service answers on the socket.
    #[error("socket {} is in use: another robot service is running", path.display())]
    AlreadyRunning {
        /// The socket's path.
        path: PathBuf,
    },
    /// Something that is not a socket is in the socket's place (left alone).
    #[error("{} exists and is not a socket (not removed)", path.display())]
    SocketPathTaken {
        /// The path.
        path: PathBuf,
    },
    /// A round (or the wait between rounds) failed; the service stopped the motors, shut the
    /// courier down and removed its socket.
    #[error("round {round} failed")]
    RoundFailed {
        /// The round (the last one, for the wait after it).
        round: usize,
        /// Why.
        #[source]
        source: Box<RunnerError>,
        /// What the stop left.
        report: Box<ServiceReport>,
    },
}

/// `[service]` of the run configuration: the robot service's schedule, socket and run settings.
/// Every key is optional.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServiceConfig {
    /// A round every this many minutes (default 30; not with `every_s`).
    pub every_min: Option<f64>,
    /// A round every this many seconds (not with `every_min`).
    pub every_s: Option<f64>,
    /// Whether the first round starts when the service starts (default), or one period later.
    pub round_at_start: bool,
    /// The socket's path (default `OUT/robot.sock`).
    pub socket: Option<PathBuf>,
    /// Output folder: `round-N.json`, `frames/`, `outbox/`, `alerts/` (default `out/robot`).
    pub out_dir: PathBuf,
    /// Landmarks to visit (default: the landmarks' patrol order).
    pub order: Vec<String>,
    /// Whether frames are read by the fall detector (default); without, rounds see no one.
    pub detector: bool,
    /// Pose model (default: `omobot_vision::locate_model`'s).
    pub model: Option<PathBuf>,
    /// MLP weights (default: the compiled-in posture MLP).
    pub mlp: Option<PathBuf>,
    /// Simulator only: simulated seconds per wall-clock second (default 1, as the real robot).
    pub sim_speed: f64,
    /// Simulator only: its seed.
    pub sim_seed: u64,
    /// Simulator only: the battery's state of charge at the start, 0..1.
    pub sim_start_soc: f64,
    /// At a stop, how long running deliveries may take before they are left in the outbox, seconds.
    pub shutdown_grace_s: f64,
}

impl Default for ServiceConfig {
    fn default() -> Self {
        Self {
            every_min: None,
            every_s: None,
            round_at_start: true,
            socket: None,
            out_dir: PathBuf::from("out/robot"),
            order: Vec::new(),
            detector: true,
            model: None,
            mlp: None,
            sim_speed: 1.0,
            sim_seed: 1,
            sim_start_soc: 0.9,
            shutdown_grace_s: 5.0,
        }
    }
}

impl ServiceConfig {
    /// The round period (`every_s`, `every_min`, else 30 minutes), within one second and one week.
    pub fn period(&self) -> Result<Duration, ServiceError> {
        let period_s = match (self.every_s, self.every_min) {
            (Some(_), Some(_)) => return Err(ServiceError::InvalidConfig("give every_s or every_min, not both")),
            (Some(s), None) => s,
            (None, Some(m)) => m * 60.0,
            (None, None) => 30.0 * 60.0,
        };
        if !(PERIOD_BOUNDS_S.0..=PERIOD_BOUNDS_S.1).contains(&period_s) {
            return Err(ServiceError::InvalidConfig("the round period must be between 1 s and 7 days"));
        }
        Ok(Duration::from_secs_f64(period_s))
    }

    /// The socket's path.
    pub fn socket_path(&self) -> PathBuf {
        self.socket.clone().unwrap_or_else(|| self.out_dir.join("robot.sock"))
    }

    /// Checks every setting's range.
    pub fn validate(&self) -> Result<(), ServiceError> {
        self.period()?;
        if !(self.sim_speed.is_finite() && self.sim_speed > 0.0 && self.sim_speed <= MAX_SIM_SPEED) {
            return Err(ServiceError::InvalidConfig("sim_speed must be in (0, 1000]"));
        }
        if !(0.0..=1.0).contains(&self.sim_start_soc) {
            return Err(ServiceError::InvalidConfig("sim_start_soc must be in [0, 1]"));
        }
        if !(0.0..=MAX_SHUTDOWN_GRACE_S).contains(&self.shutdown_grace_s) {
            return Err(ServiceError::InvalidConfig("shutdown_grace_s must be in [0, 600]"));
        }
        Ok(())
    }

    /// The runner's options for `world` (the simulator's photos `images`).
    pub fn runner_options(&self, world: World, images: ImageBank) -> RunnerOptions {
        let detector =
            self.detector.then(|| DetectorOptions { model: self.model.clone(), mlp: self.mlp.clone(), ..DetectorOptions::default() });
        RunnerOptions {
            order: self.order.clone(),
            detector,
            seed: self.sim_seed,
            start_soc: self.sim_start_soc,
            ..RunnerOptions::new(world, images, &self.out_dir)
        }
    }
}

/// Why a round started.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Trigger {
    /// Its time on the schedule came.
    Schedule,
    /// It was asked for (`round` on the socket, [`ServiceHandle::request_round`]).
    Request,
}

/// What the service is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ServiceState {
    /// Between rounds (standing, charging when docked).
    Idle,
    /// A round runs.
    InRound,
    /// A round runs and the robot is on its way back to the dock, or docking to charge.
    Docking,
    /// A stop was requested: the motors are stopped, the courier is finishing.
    Stopping,
}

/// The last round that finished.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LastRound {
    /// Its number.
    pub round: usize,
    /// Its outcome's name ([`crate::RoundOutcome::name`]).
    pub outcome: &'static str,
    /// Why it started.
    pub trigger: Trigger,
    /// When it ended, seconds since the epoch.
    pub ended_unix_s: f64,
    /// How long it took (backend time), seconds.
    pub duration_s: f64,
}

/// A snapshot of the service, as `status` on the socket answers it (one JSON object).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ServiceStatus {
    /// What the service is doing.
    pub state: ServiceState,
    /// The round running, if any.
    pub round: Option<usize>,
    /// The last battery voltage read, volts.
    pub battery_v: Option<f64>,
    /// Whether the robot sits on its dock.
    pub on_dock: bool,
    /// Rounds finished (any outcome) since the service started.
    pub rounds_done: usize,
    /// The last round that finished.
    pub last_round: Option<LastRound>,
    /// Alerts waiting in the outbox folders (`None`: a folder could not be read).
    pub pending_alerts: Option<usize>,
    /// Seconds until the next scheduled round (`None` while a round runs or at a stop).
    pub next_round_in_s: Option<f64>,
    /// Seconds since the service started.
    pub uptime_s: f64,
}

/// The answer to a round request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RoundRequest {
    /// A round starts at the service's next look (within a fraction of a second).
    Queued,
    /// A round runs already.
    Running {
        /// Its number.
        round: usize,
    },
    /// The service is stopping.
    Stopping,
}

/// What the service did, for its caller to print.
#[derive(Debug)]
pub enum ServiceEvent<'a> {
    /// The socket is ready.
    Listening {
        /// Its path.
        socket: &'a Path,
    },
    /// A round started.
    RoundStarted {
        /// Its number.
        round: usize,
        /// Why.
        trigger: Trigger,
    },
    /// A round finished.
    RoundFinished {
        /// The round, its alerts and deliveries.
        summary: &'a RoundSummary,
        /// Why it started.
        trigger: Trigger,
    },
    /// A stop request ended a round unfinished (the motors stopped, no round log written).
    RoundStopped {
        /// Its number.
        round: usize,
    },
    /// Deliveries that ended between rounds.
    Deliveries(&'a [CourierEvent]),
    /// A stop was requested; the motors are being stopped and the courier shut down.
    Stopping,
}

/// What a stopped service left.
#[derive(Debug)]
pub struct ServiceReport {
    /// Rounds finished.
    pub rounds_done: usize,
    /// The round a stop request ended unfinished.
    pub interrupted_round: Option<usize>,
    /// The last twist sent to the motors.
    pub last_command: BodyTwist,
    /// The wheel odometry at the last control step.
    pub last_odometry: BodyTwist,
    /// Whether the wheels measured a standstill at the end.
    pub wheels_still: bool,
    /// Why the final braking failed (a board that does not answer), if it did.
    pub brake_error: Option<RunnerError>,
    /// The courier's shutdown: alerts kept in the outbox, any that could not be saved.
    pub shutdown: ShutdownReport,
    /// Seconds the service ran.
    pub uptime_s: f64,
}

struct Core {
    state: ServiceState,
    round: Option<usize>,
    rounds_done: usize,
    last_round: Option<LastRound>,
    next_round_at: Option<Instant>,
}

struct Shared {
    core: Mutex<Core>,
    round_requested: AtomicBool,
    control: RoundControl,
    courier: CourierHandle,
    started: Instant,
}

impl Shared {
    fn core(&self) -> MutexGuard<'_, Core> {
        self.core.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// Reads and steers a running service from other threads (clones share it).
#[derive(Clone)]
pub struct ServiceHandle {
    shared: Arc<Shared>,
}

impl std::fmt::Debug for ServiceHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ServiceHandle").field("status", &self.status()).finish()
    }
}

impl ServiceHandle {
    /// The service's state now.
    pub fn status(&self) -> ServiceStatus {
        let s = &self.shared;
        let core = s.core();
        let state = match core.state {
            ServiceState::InRound if s.control.phase() == RoundPhase::Docking => ServiceState::Docking,
            state => state,
        };
        let next_round_in_s = match state {
            ServiceState::Idle => core.next_round_at.map(|t| t.saturating_duration_since(Instant::now()).as_secs_f64()),
            _ => None,
        };
        ServiceStatus {
            state,
            round: core.round,
            battery_v: s.control.battery_v(),
            on_dock: s.control.on_dock(),
            rounds_done: core.rounds_done,
            last_round: core.last_round.clone(),
            pending_alerts: s.courier.pending_count(),
            next_round_in_s,
            uptime_s: s.started.elapsed().as_secs_f64(),
        }
    }

    /// Asks for a round now (the wearable's or the noise trigger); one runs already, or soon.
    pub fn request_round(&self) -> RoundRequest {
        let core = self.shared.core();
        if core.state == ServiceState::Stopping || self.shared.control.stop_requested() {
            return RoundRequest::Stopping;
        }
        if let Some(round) = core.round {
            return RoundRequest::Running { round };
        }
        self.shared.round_requested.store(true, Ordering::SeqCst);
        RoundRequest::Queued
    }

    /// Asks the service to stop (as SIGTERM does).
    pub fn request_stop(&self) {
        self.shared.control.request_stop();
    }
}

/// The robot service: a patrol runner on a schedule, a socket and a stop flag.
pub struct RobotService {
    runner: PatrolRunner,
    shared: Arc<Shared>,
    period: Duration,
    round_at_start: bool,
    grace: Duration,
    socket_path: PathBuf,
    /// Backend seconds of one idle slice.
    idle_slice_s: f64,
}

impl std::fmt::Debug for RobotService {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotService").field("period", &self.period).field("socket", &self.socket_path).finish()
    }
}

impl RobotService {
    /// Sets up the service of run configuration `config` (its `[service]` section) on `world`,
    /// the simulator's camera showing `images`.
    pub fn start(config: &RunnerConfig, world: World, images: ImageBank) -> Result<Self, ServiceError> {
        config.service.validate()?;
        let runner =
            PatrolRunner::new(config, config.service.runner_options(world, images)).map_err(|e| ServiceError::Setup(Box::new(e)))?;
        Self::new(runner, &config.service)
    }

    /// The service of `runner` with the schedule and socket of `config` (its run settings were
    /// the runner's already). A simulated robot is paced to `config.sim_speed`.
    pub fn new(mut runner: PatrolRunner, config: &ServiceConfig) -> Result<Self, ServiceError> {
        config.validate()?;
        let control = RoundControl::new();
        runner.set_round_control(control.clone());
        let speed = runner.sim().is_some().then_some(config.sim_speed);
        runner.set_pace(speed);
        let shared = Arc::new(Shared {
            core: Mutex::new(Core { state: ServiceState::Idle, round: None, rounds_done: 0, last_round: None, next_round_at: None }),
            round_requested: AtomicBool::new(false),
            control,
            courier: runner.courier_handle(),
            started: Instant::now(),
        });
        Ok(Self {
            runner,
            shared,
            period: config.period()?,
            round_at_start: config.round_at_start,
            grace: Duration::from_secs_f64(config.shutdown_grace_s),
            socket_path: config.socket_path(),
            idle_slice_s: IDLE_SLICE_S * speed.unwrap_or(1.0),
        })
    }

    /// The stop flag: setting it stops the service (for `signal_hook::flag::register`; a signal
    /// handler must do nothing else).
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.shared.control.stop_flag()
    }

    /// A handle to read the status and ask for rounds or a stop from other threads.
    pub fn handle(&self) -> ServiceHandle {
        ServiceHandle { shared: Arc::clone(&self.shared) }
    }

    /// The socket's path.
    pub fn socket_path(&self) -> &Path {
        &self.socket_path
    }

    /// The runner (the simulator's ground truth, the outbox folders).
    pub fn runner(&self) -> &PatrolRunner {
        &self.runner
    }

    /// Runs until a stop request: opens the socket, runs the rounds (scheduled and requested),
    /// calling `on_event` for each thing done; at the stop brakes the motors, shuts the courier
    /// down (deliveries get `shutdown_grace_s`; undelivered alerts stay in the outbox) and
    /// removes the socket. A round that fails otherwise ends the service the same way, as
    /// [`ServiceError::RoundFailed`].
    pub fn run(mut self, mut on_event: impl FnMut(ServiceEvent<'_>)) -> Result<ServiceReport, ServiceError> {
        let server = SocketServer::bind(&self.socket_path, self.handle())?;
        on_event(ServiceEvent::Listening { socket: &self.socket_path });
        let served = self.serve(&mut on_event);
        {
            let mut core = self.shared.core();
            core.state = ServiceState::Stopping;
            core.next_round_at = None;
        }
        on_event(ServiceEvent::Stopping);
        // The motors first, then the courier: undelivered alerts are left in the outbox.
        let brake_error = self.runner.stop_motors().err();
        let control = &self.shared.control;
        let (last_command, last_odometry) = (control.last_command(), control.last_odometry());
        let shutdown = self.runner.finish(self.grace);
        server.close();
        let core = self.shared.core();
        let report = ServiceReport {
            rounds_done: core.rounds_done,
            interrupted_round: served.as_ref().ok().copied().flatten(),
            last_command,
            last_odometry,
            wheels_still: brake_error.is_none() && is_still(&last_odometry),
            brake_error,
            shutdown,
            uptime_s: self.shared.started.elapsed().as_secs_f64(),
        };
        match served {
            Ok(_) => Ok(report),
            Err((round, source)) => Err(ServiceError::RoundFailed { round, source, report: Box::new(report) }),
        }
    }

    /// The loop: rounds when due or asked for, standing in between. `Ok`: stopped (during the
    /// round given); `Err`: a round or wait failed.
    fn serve(&mut self, on_event: &mut impl FnMut(ServiceEvent<'_>)) -> Result<Option<usize>, (usize, Box<RunnerError>)> {
        let mut next_at = Instant::now() + if self.round_at_start { Duration::ZERO } else { self.period };
        let mut polled = Instant::now();
        let mut round = 0;
        loop {
            if self.shared.control.stop_requested() {
                return Ok(None);
            }
            self.shared.core().next_round_at = Some(next_at);
            let trigger = if Instant::now() >= next_at {
                Some(Trigger::Schedule)
            } else {
                self.shared.round_requested.swap(false, Ordering::SeqCst).then_some(Trigger::Request)
            };
            if let Some(trigger) = trigger {
                if trigger == Trigger::Schedule {
                    // The schedule counts from round starts; a requested round does not move it.
                    next_at = Instant::now() + self.period;
                }
                // Known before the round ends, so an idle status always has it.
                self.shared.core().next_round_at = Some(next_at);
                round += 1;
                match self.round(round, trigger, on_event) {
                    Ok(()) => continue,
                    Err(RunnerError::Mission(MissionError::Stopped { round })) => {
                        on_event(ServiceEvent::RoundStopped { round });
                        return Ok(Some(round));
                    }
                    Err(e) => return Err((round, Box::new(e))),
                }
            }
            match self.runner.idle(self.idle_slice_s) {
                Ok(()) => {}
                Err(RunnerError::Mission(MissionError::Stopped { .. })) => return Ok(None),
                Err(e) => return Err((round, Box::new(e))),
            }
            if polled.elapsed().as_secs_f64() >= DELIVERY_POLL_S {
                polled = Instant::now();
                let events = self.runner.deliveries();
                if !events.is_empty() {
                    on_event(ServiceEvent::Deliveries(&events));
                }
            }
        }
    }

    /// Runs round `round`, keeping the status up to date.
    fn round(&mut self, round: usize, trigger: Trigger, on_event: &mut impl FnMut(ServiceEvent<'_>)) -> Result<(), RunnerError> {
        {
            let mut core = self.shared.core();
            core.state = ServiceState::InRound;
            core.round = Some(round);
        }
        // A request made just before is answered by this round.
        self.shared.round_requested.store(false, Ordering::SeqCst);
        on_event(ServiceEvent::RoundStarted { round, trigger });
        let ran = self.runner.run_round();
        let mut core = self.shared.core();
        core.round = None;
        let summary = ran?;
        core.state = ServiceState::Idle;
        core.rounds_done += 1;
        let r = &summary.report;
        core.last_round = Some(LastRound {
            round: r.round,
            outcome: r.outcome.name(),
            trigger,
            ended_unix_s: omobot_alert::now_unix_s(),
            duration_s: r.ended_s - r.started_s,
        });
        drop(core);
        on_event(ServiceEvent::RoundFinished { summary: &summary, trigger });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::landmarks::PersonSpec;

    #[test]
    fn the_service_section_has_defaults_and_bounds() {
        let c: RunnerConfig = toml::from_str("").unwrap();
        assert_eq!(c.service, ServiceConfig::default());
        assert_eq!(c.service.period().unwrap(), Duration::from_secs(1800));
        assert_eq!(c.service.socket_path(), Path::new("out/robot/robot.sock"));
        let c: RunnerConfig = toml::from_str("[service]\nevery_min = 0.5\nsocket = \"/run/omobot/robot.sock\"\n").unwrap();
        assert_eq!(c.service.period().unwrap(), Duration::from_secs(30));
        assert_eq!(c.service.socket_path(), Path::new("/run/omobot/robot.sock"));
        for bad in ["every_s = 0.5", "every_min = 1\nevery_s = 60", "sim_speed = 0", "sim_start_soc = 2", "shutdown_grace_s = -1"] {
            let c: RunnerConfig = toml::from_str(&format!("[service]\n{bad}\n")).unwrap();
            assert!(matches!(c.service.validate(), Err(ServiceError::InvalidConfig(_))), "{bad}");
        }
        assert!(toml::from_str::<RunnerConfig>("[service]\nevery_hours = 1\n").is_err());
    }

    #[test]
    fn the_example_robot_configuration_runs_on_the_simulator_every_30_minutes() {
        let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/robot.example.toml");
        let c = RunnerConfig::load(&example).unwrap();
        assert_eq!(c.backend, crate::BackendKind::Sim);
        c.service.validate().unwrap();
        assert_eq!(c.service.period().unwrap(), Duration::from_secs(1800));
        assert!(c.service.detector && c.service.round_at_start);
        assert_eq!((c.service.sim_speed, c.service.socket_path()), (1.0, PathBuf::from("out/robot/robot.sock")));
    }

    /// A service on the built-in home (kitchen only, nobody there, no detector), 20× real time.
    fn service(dir: &Path, every_s: f64) -> RobotService {
        let world = World { people: Vec::<PersonSpec>::new(), ..World::builtin_home() };
        let config = ServiceConfig {
            every_s: Some(every_s),
            out_dir: dir.to_path_buf(),
            order: vec!["kitchen".into()],
            detector: false,
            // Fast, but a round still lasts seconds of wall time, so a loaded machine cannot let
            // one end between the test's look at the status and its request.
            sim_speed: 20.0,
            ..ServiceConfig::default()
        };
        let mut options = config.runner_options(world, ImageBank::from_labelled(Vec::new()));
        options.fallback_outbox = Some(dir.join("fallback"));
        RobotService::new(PatrolRunner::new(&RunnerConfig::default(), options).unwrap(), &config).unwrap()
    }

    /// Waits (at most 60 s) until `done` says so of the status.
    fn wait_for(handle: &ServiceHandle, done: impl Fn(&ServiceStatus) -> bool) -> ServiceStatus {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let s = handle.status();
            if done(&s) {
                return s;
            }
            assert!(Instant::now() < deadline, "timed out at {s:?}");
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    #[test]
    fn a_stop_during_a_round_stops_the_motors_keeps_the_alert_and_removes_the_socket() {
        let dir = tempfile::tempdir().unwrap();
        let service = service(dir.path(), 3600.0);
        let (handle, socket) = (service.handle(), service.socket_path().to_path_buf());
        let run = std::thread::spawn(move || {
            let mut events = Vec::new();
            // The rounds' events in order (deliveries come whenever the courier is done).
            let report = service.run(|e| match e {
                ServiceEvent::RoundStarted { round, trigger } => events.push(format!("start {round} {trigger:?}")),
                ServiceEvent::RoundFinished { summary, .. } => events.push(format!("done {}", summary.report.round)),
                ServiceEvent::RoundStopped { round } => events.push(format!("stopped {round}")),
                ServiceEvent::Stopping => events.push("stopping".into()),
                ServiceEvent::Listening { .. } | ServiceEvent::Deliveries(_) => {}
            });
            (report, events)
        });
        // The scheduled first round, then a requested one, stopped while it drives.
        let s = wait_for(&handle, |s| s.rounds_done == 1 && s.state == ServiceState::Idle);
        assert!(socket.exists());
        assert_eq!(s.last_round.as_ref().map(|l| (l.round, l.outcome, l.trigger)), Some((1, "person_not_found", Trigger::Schedule)));
        assert!(s.battery_v.is_some_and(|v| v > 10.0) && s.on_dock, "{s:?}");
        assert!(s.next_round_in_s.is_some_and(|t| t > 3000.0), "{s:?}");
        assert_eq!(handle.request_round(), RoundRequest::Queued);
        wait_for(&handle, |s| s.round == Some(2) && !s.on_dock);
        assert_eq!(handle.request_round(), RoundRequest::Running { round: 2 });
        handle.request_stop();
        let (report, events) = run.join().unwrap();
        let report = report.unwrap();
        assert_eq!(events, ["start 1 Schedule", "done 1", "start 2 Request", "stopped 2", "stopping"]);
        assert_eq!((report.rounds_done, report.interrupted_round), (1, Some(2)));
        assert_eq!(report.last_command, BodyTwist::default());
        assert!(report.wheels_still && report.brake_error.is_none(), "{report:?}");
        assert!(!socket.exists());
        assert!(dir.path().join("round-1.json").is_file() && !dir.path().join("round-2.json").exists());
        // Round 1's alert went to the .eml sink; nothing is left waiting or lost.
        assert_eq!(std::fs::read_dir(dir.path().join("alerts")).unwrap().count(), 1);
        assert!(report.shutdown.kept.is_empty() && report.shutdown.unsaved.is_empty(), "{:?}", report.shutdown);
        assert_eq!(handle.request_round(), RoundRequest::Stopping);
    }
}
