//! The patrol mission as a ROS robot: [`MissionNode`] runs omobot-patrol's [`Patrol`] rounds
//! (the same mission code, settings and world as `omobot patrol`) on the simulator or the
//! robot's boards, and publishes what the robot senses and decides while the rounds run:
//! `/scan`, `/odom`, `/tf` (`map` → `odom` from the mission's own estimate: odometry plus scan
//! matching, as the patrol localises; the node runs no localisation of its own), the latched
//! `/map`, the camera frames, the annotated frames and the round, fall and alert events. With a
//! bag folder each round is also written as a ROS 1 bag (`round-N.bag`, the map first).
//!
//! Alerts are never only events: each is raised through the same durable outbox and route as
//! `omobot patrol` ([`AlertSection::start`]: `OUT/outbox`, `.eml` files in `OUT/alerts` or an
//! SMTP server) first, then published as an event saying whether the outbox kept it (see
//! [`MissionSummary::raised`]); once the mission thread is done (rounds over, or stopped) the
//! courier is shut down and what is not delivered stays in the outbox ([`MissionSummary::shutdown`]).
//!
//! The mission runs on a blocking thread and drives its backend through a tap that hands every
//! step (with the mission's estimate after it), scan and frame to the publishing task over a
//! bounded channel (a slow graph slows the simulator rather than queueing without bound); a stop
//! (the caller's future, or a publishing failure) ends the running round at its next control
//! step, the motors braked first.

use std::future::Future;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use image::RgbImage;
use omobot_alert::{Alert, CourierAlerts, CourierEvent, Raised, ShutdownReport};
use omobot_core::LaserScan;
use omobot_drive::{BodyTwist, Pose2};
use omobot_patrol::{
    AlertRaiser, AlertSection, BackendError, Frame, Landmarks, MissionConfig, MissionError, OccupancyGrid, Patrol, PatrolRunner,
    Perception, PerceptionError, RobotBackend, RoundControl, RoundReport, Schedule,
};
use omobot_vision::{FallDetector, FrameDetection};
use tokio::sync::mpsc;

use crate::bag::BagWriter;
use crate::convert;
use crate::error::RosError;
use crate::msgs::nav_msgs;
use crate::node::{FallEvent, RobotPublishers, connect, frames, topics};

mod alerts;

/// Items in flight from the mission thread to the publisher.
const CHANNEL: usize = 64;
/// The LD19's turn period (10 Hz), the `scan_time` of the published scans, seconds.
const SCAN_PERIOD_S: f64 = 0.1;
/// After rounds that all ran, how long the alerts still being sent are waited for (as `omobot
/// patrol` waits) before the courier is shut down.
const ALERT_WAIT: Duration = Duration::from_secs(30);
/// The longest [`MissionNodeConfig::alert_grace_s`], seconds.
const MAX_ALERT_GRACE_S: f64 = 600.0;

/// Settings of a [`MissionNode`].
#[derive(Debug, Clone)]
pub struct MissionNodeConfig {
    /// The master (`http://127.0.0.1:11311`).
    pub master_uri: String,
    /// Node name (`/omobot`).
    pub node_name: String,
    /// Completed rounds to run (rounds aborted for the battery are resumed and do not count;
    /// at most four times this many are tried).
    pub rounds: usize,
    /// Start a round every this many backend seconds (none: back to back).
    pub every_s: Option<f64>,
    /// Landmarks to visit (empty: the landmarks' patrol order).
    pub order: Vec<String>,
    /// Write each round as `DIR/round-N.bag`.
    pub bag_dir: Option<PathBuf>,
    /// Pace the backend to this many backend seconds per wall-clock second (none: as fast as
    /// it runs; the hardware runs in real time whatever this says).
    pub pace: Option<f64>,
    /// Camera position in the body frame (x forward), metres.
    pub camera_offset_m: f64,
    /// Alert recipients and SMTP server (none: `.eml` files in `OUT/alerts`): the run
    /// configuration's `[alerts]`, the command line's in their place ([`AlertSection::overridden`]).
    pub alerts: AlertSection,
    /// Output folder: `outbox/` keeps every alert until it is delivered, `alerts/` takes the
    /// `.eml` files (as `omobot patrol --out`).
    pub out_dir: PathBuf,
    /// The second outbox folder, used when `OUT/outbox` cannot be written (default:
    /// [`omobot_alert::default_fallback_dir`]).
    pub fallback_outbox: Option<PathBuf>,
    /// At the end, how long deliveries still running get before the courier is shut down (what is
    /// not delivered stays in the outbox), seconds, 0..=600.
    pub alert_grace_s: f64,
}

impl MissionNodeConfig {
    /// One round on `master_uri`, in real time, no bags, the Omobot's camera offset; alerts as
    /// `.eml` files to `responder@localhost`, the outbox in `out/ros`, 5 s of grace at the end.
    pub fn new(master_uri: &str) -> Self {
        Self {
            master_uri: master_uri.to_string(),
            node_name: "/omobot".to_string(),
            rounds: 1,
            every_s: None,
            order: Vec::new(),
            bag_dir: None,
            pace: Some(1.0),
            camera_offset_m: 0.108,
            alerts: AlertSection::default(),
            out_dir: PathBuf::from("out/ros"),
            fallback_outbox: None,
            alert_grace_s: 5.0,
        }
    }
}

/// A round's bag.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundBag {
    /// The round.
    pub round: usize,
    /// The bag file.
    pub path: PathBuf,
    /// Messages in it.
    pub messages: u64,
}

/// What a [`MissionNode`] run did and published.
#[derive(Debug, Default)]
pub struct MissionSummary {
    /// Every round's report, in order.
    pub reports: Vec<RoundReport>,
    /// Rounds completed (not aborted for the battery).
    pub completed: usize,
    /// Whether a stop ended the run before its rounds were done.
    pub stopped: bool,
    /// Control steps published (`/odom`, `/tf`).
    pub steps: u64,
    /// Scans published.
    pub scans: u64,
    /// Camera frames published.
    pub frames: u64,
    /// Frames judged (annotated frames published).
    pub judged: u64,
    /// Frames judged fallen.
    pub falls: u64,
    /// Alerts published.
    pub alerts: u64,
    /// Every alert raised, in order, and what the outbox did with it before its event was
    /// published: queued or merged, kept where; or why it could not be stored.
    pub raised: Vec<(Alert, Result<Raised, String>)>,
    /// Deliveries that ended during the run (delivered, or failed and kept for a retry).
    pub deliveries: Vec<CourierEvent>,
    /// What the courier left when it was shut down after the rounds: alerts kept in the outbox
    /// (sent by the next run or `omobot alert flush`), deliveries cut short (kept too), and any
    /// alert that could be saved nowhere.
    pub shutdown: ShutdownReport,
    /// The rounds' bags.
    pub bags: Vec<RoundBag>,
    /// The mission's pose estimate `T_map_base` as last published (the start before any step).
    pub pose: Pose2,
}

/// What the mission thread hands to the publisher. `State` is a control step: odometry
/// `T_odom_base` moving at `measured`, and the mission's estimate `T_map_base` after it
/// (`map_odom`: `T_map_odom`, the two chained).
enum Item {
    RoundStart { round: usize, t_s: f64 },
    State { t_s: f64, odom: Pose2, measured: BodyTwist, estimate: Pose2, map_odom: Pose2 },
    Scan { t_s: f64, scan: LaserScan },
    Frame { t_s: f64, image: RgbImage },
    Judged { t_s: f64, event: FallEvent, annotated: RgbImage },
    FallAlert { t_s: f64, alert: Box<(Alert, Result<Raised, String>)> },
    RoundEnd { report: Box<RoundReport>, alerts: Vec<(Alert, Result<Raised, String>)> },
}

/// The backend's time (f64 bits), shared by the tap and the perception.
#[derive(Clone, Default)]
struct Clock(Arc<AtomicU64>);

impl Clock {
    fn set(&self, t_s: f64) {
        self.0.store(t_s.to_bits(), Ordering::Relaxed);
    }
    fn get(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Relaxed))
    }
}

/// Hands items to the publisher; a publisher that is gone stops the mission. A control step's
/// items are held until the mission reports its estimate after the step ([`Handoff::release`]),
/// or until anything else is handed over (a step the mission did not localise after: a brake,
/// a failed tick), so the publisher gets every item in the order it happened.
#[derive(Clone)]
struct Handoff {
    tx: mpsc::Sender<Item>,
    control: RoundControl,
    /// The open step's items: its [`Item::State`] first, then its scan.
    held: Arc<Mutex<Vec<Item>>>,
}

impl Handoff {
    fn new(tx: mpsc::Sender<Item>, control: RoundControl) -> Self {
        Self { tx, control, held: Arc::default() }
    }

    fn take_held(&self) -> Vec<Item> {
        std::mem::take(&mut *self.held.lock().unwrap_or_else(PoisonError::into_inner))
    }

    fn push(&self, item: Item) {
        if self.tx.blocking_send(item).is_err() {
            self.control.request_stop();
        }
    }

    /// Hands over the held items, then `item`.
    fn send(&self, item: Item) {
        self.flush();
        self.push(item);
    }

    /// Hands over the held items (the open step's, as they are).
    fn flush(&self) {
        for item in self.take_held() {
            self.push(item);
        }
    }

    /// Opens a control step with its `state`: the held items of the last are handed over first.
    fn open_step(&self, state: Item) {
        self.flush();
        self.held.lock().unwrap_or_else(PoisonError::into_inner).push(state);
    }

    /// `item` belongs to the open step (its scan): held with it, or handed over if none is open.
    fn attach(&self, item: Item) {
        let mut held = self.held.lock().unwrap_or_else(PoisonError::into_inner);
        if held.is_empty() {
            drop(held);
            self.push(item);
        } else {
            held.push(item);
        }
    }

    /// The mission's estimate `T_map_base` after the open step (`map_odom`: `T_map_odom` for it):
    /// the step's items are handed over with it.
    fn release(&self, t_map_base: Pose2, t_map_odom: Pose2) {
        let mut held = self.take_held();
        if let Some(Item::State { estimate, map_odom, .. }) = held.first_mut() {
            *estimate = t_map_base;
            *map_odom = t_map_odom;
        }
        for item in held {
            self.push(item);
        }
    }
}

/// The mission's backend, every step (with the mission's estimate after it), scan and frame also
/// handed to the publisher.
struct Tap<B> {
    inner: B,
    out: Handoff,
    clock: Clock,
    /// Wheel odometry `T_odom_base` (the identity at the start).
    odom: Pose2,
    /// `T_map_odom` of the mission's last estimate (the start pose before any).
    map_odom: Pose2,
}

impl<B> Tap<B> {
    /// A tap on `inner` for a mission that starts at `start` (`T_map_base`).
    fn new(inner: B, out: Handoff, clock: Clock, start: Pose2) -> Self {
        Self { inner, out, clock, odom: Pose2::default(), map_odom: start }
    }
}

impl<B: RobotBackend> RobotBackend for Tap<B> {
    fn step(&mut self, twist: &BodyTwist, dt_s: f64) -> Result<BodyTwist, BackendError> {
        self.out.flush();
        let measured = self.inner.step(twist, dt_s)?;
        self.odom = self.odom.integrate(&measured, dt_s);
        let t_s = self.inner.time_s();
        self.clock.set(t_s);
        // Until the mission reports its estimate after the step: odometry from the last one.
        let estimate = self.map_odom.compose(&self.odom);
        self.out.open_step(Item::State { t_s, odom: self.odom, measured, estimate, map_odom: self.map_odom });
        Ok(measured)
    }

    fn scan(&mut self) -> Result<Option<LaserScan>, BackendError> {
        let scan = self.inner.scan()?;
        if let Some(s) = &scan {
            self.out.attach(Item::Scan { t_s: self.inner.time_s(), scan: s.clone() });
        }
        Ok(scan)
    }

    fn localised(&mut self, t_map_robot: &Pose2) {
        self.inner.localised(t_map_robot);
        // `T_map_odom = T_map_base ∘ T_odom_base⁻¹`.
        self.map_odom = t_map_robot.compose(&self.odom.inverse());
        self.out.release(*t_map_robot, self.map_odom);
    }

    fn battery_voltage_v(&mut self) -> Result<f64, BackendError> {
        self.inner.battery_voltage_v()
    }

    fn capture(&mut self) -> Result<Option<Frame>, BackendError> {
        let frame = self.inner.capture()?;
        if let Some(f) = &frame {
            let t_s = self.inner.time_s();
            self.clock.set(t_s);
            // The one copy: the mission keeps its frame, the message takes this one's pixels.
            self.out.send(Item::Frame { t_s, image: f.image.clone() });
        }
        Ok(frame)
    }

    fn on_dock(&self) -> bool {
        self.inner.on_dock()
    }

    fn time_s(&self) -> f64 {
        self.inner.time_s()
    }
}

/// The fall detector, each judged frame's event and annotated picture handed to the publisher.
struct TapPerception {
    detector: FallDetector,
    out: Handoff,
    clock: Clock,
}

impl Perception for TapPerception {
    fn perceive(&mut self, image: &RgbImage, scan: Option<&LaserScan>) -> Result<FrameDetection, PerceptionError> {
        let detection = self.detector.detect(image, scan)?;
        let t_s = self.clock.get();
        let event = FallEvent::of_detection(&detection, frames::CAMERA, t_s);
        let annotated = omobot_vision::annotate(image, &detection.persons, &detection.verdicts);
        self.out.send(Item::Judged { t_s, event, annotated });
        Ok(detection)
    }
}

/// Raises the mission's fall alert the moment the views confirm it: into the outbox first (with
/// the decisive frame), then on the events topic, saying whether the outbox took it.
struct EventAlerts {
    alerts: CourierAlerts,
    out: Handoff,
    clock: Clock,
}

impl AlertRaiser for EventAlerts {
    fn raise(&mut self, alert: &Alert, image: Option<&[u8]>) -> Result<String, String> {
        let raised = self.alerts.raise(alert, image);
        // Not stored: the mission raises it again when the round ends.
        let said = raised.as_ref().map(ToString::to_string).map_err(Clone::clone);
        self.out.send(Item::FallAlert { t_s: self.clock.get(), alert: Box::new((alert.clone(), raised)) });
        said
    }
}

/// The patrol mission as a ROS robot.
pub struct MissionNode<B: RobotBackend + Send + 'static> {
    config: MissionNodeConfig,
    backend: B,
    map: OccupancyGrid,
    landmarks: Landmarks,
    mission: MissionConfig,
    start: Pose2,
    detector: Option<FallDetector>,
}

impl<B: RobotBackend + Send + 'static> std::fmt::Debug for MissionNode<B> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MissionNode").field("config", &self.config).field("start", &self.start).finish_non_exhaustive()
    }
}

impl<B: RobotBackend + Send + 'static> MissionNode<B> {
    /// A node running the patrol over `landmarks` on `backend` with `mission`'s settings, from
    /// `start` (`T_map_robot`: the dock or home); with a detector the camera frames are judged
    /// (as `omobot patrol` does), without one rounds never see anyone.
    pub fn new(
        config: MissionNodeConfig,
        backend: B,
        map: OccupancyGrid,
        landmarks: Landmarks,
        mission: MissionConfig,
        start: Pose2,
        detector: Option<FallDetector>,
    ) -> Self {
        Self { config, backend, map, landmarks, mission, start, detector }
    }

    /// Runs the rounds until they are done or `stop` completes (the running round then ends at
    /// its next control step, unfinished); calls `on_event` with every event published. Every
    /// alert is stored in the outbox before its event is published; the courier is shut down
    /// when the mission thread is done, after a stop too, leaving what is not delivered in the
    /// outbox. An error that ends the run with alerts saved nowhere names them.
    pub async fn run(self, stop: impl Future<Output = ()>, mut on_event: impl FnMut(&FallEvent)) -> Result<MissionSummary, RosError> {
        let c = self.config.clone();
        let schedule = Schedule::new(c.rounds, c.every_s).map_err(|e| RosError::Schedule(Box::new(e)))?;
        if c.pace.is_some_and(|p| !(p.is_finite() && p > 0.0)) {
            return Err(RosError::invalid("pace", "the pace must be positive"));
        }
        if !(0.0..=MAX_ALERT_GRACE_S).contains(&c.alert_grace_s) {
            return Err(RosError::invalid("alert grace", format!("{} s (0 to {MAX_ALERT_GRACE_S} s)", c.alert_grace_s)));
        }
        if let Some(dir) = &c.bag_dir {
            std::fs::create_dir_all(dir).map_err(|source| RosError::Io { path: dir.clone(), source })?;
        }
        let order = if c.order.is_empty() { self.landmarks.order() } else { c.order.clone() };
        if let Some(bad) = order.iter().find(|n| !self.landmarks.landmarks.contains_key(*n)) {
            return Err(RosError::Mission(MissionError::UnknownLandmark(bad.clone())));
        }
        // The alerts' route and outbox, as `omobot patrol`'s; a bad address or URL fails here.
        let (courier, route) = c.alerts.start(&c.out_dir, c.fallback_outbox.as_deref(), None).map_err(RosError::setup)?;
        let courier_alerts = CourierAlerts::new(courier.handle(), route);
        let nh = connect(&c.master_uri, &c.node_name).await?;
        let mut out = RobotPublishers::advertise(&nh, self.mission.safety.lidar_offset_m, c.camera_offset_m).await?;
        let t0_s = omobot_alert::now_unix_s();
        let began_s = self.backend.time_s();
        let map_msg = convert::grid_to_ros(&self.map, frames::MAP, t0_s);
        out.map(&map_msg, t0_s).await?;

        let control = RoundControl::new();
        let (tx, rx) = mpsc::channel(CHANNEL);
        let handoff = Handoff::new(tx, control.clone());
        let clock = Clock::default();
        let tap = Tap::new(self.backend, handoff.clone(), clock.clone(), self.start);
        let raiser = EventAlerts { alerts: courier_alerts.clone(), out: handoff.clone(), clock: clock.clone() };
        let mut patrol = Patrol::new(tap, self.map, self.landmarks, self.mission, self.start).with_alert_raiser(raiser);
        if let Some(detector) = self.detector {
            patrol = patrol.with_perception(TapPerception { detector, out: handoff.clone(), clock });
        }
        patrol.set_control(control.clone());
        patrol.set_pace(c.pace);
        let mission = tokio::task::spawn_blocking(move || run_rounds(&mut patrol, &order, &schedule, &handoff, &courier_alerts));

        let mut publisher = Publishing {
            c: &c,
            out,
            estimate: self.start,
            map_msg,
            t0_s,
            began_s,
            bag_file: None,
            rounds: RoundEvents::default(),
            summary: MissionSummary::default(),
        };
        let published = {
            let run = publisher.run(rx, &mut on_event);
            tokio::pin!(run);
            tokio::pin!(stop);
            let mut stopping = false;
            loop {
                tokio::select! {
                    result = &mut run => break result,
                    () = &mut stop, if !stopping => {
                        stopping = true;
                        control.request_stop();
                    }
                }
            }
        };
        if published.is_err() {
            control.request_stop();
        }
        let ran = match mission.await {
            Ok(ran) => published.and(ran),
            Err(e) => Err(RosError::ros("the mission thread", e)),
        };
        // No alert is raised any more: the courier is shut down, what is left kept in the outbox.
        let wait = matches!(ran, Ok((_, false))).then_some(ALERT_WAIT);
        let grace = Duration::from_secs_f64(c.alert_grace_s);
        let (deliveries, shutdown) = tokio::task::spawn_blocking(move || alerts::finish(courier, wait, grace))
            .await
            .map_err(|e| RosError::ros("shutting the alert courier down", e))?;
        let (completed, stopped) = match ran {
            Ok(ran) => ran,
            Err(e) if shutdown.unsaved.is_empty() => return Err(e),
            Err(e) => {
                let ids: Vec<&str> = shutdown.unsaved.iter().map(|a| a.id.as_str()).collect();
                let what = format!("the mission node ended on an error; alert(s) {} could be saved nowhere", ids.join(", "));
                return Err(RosError::ros(what, e));
            }
        };
        let mut summary = publisher.summary;
        summary.completed = completed;
        summary.stopped = stopped;
        summary.pose = publisher.estimate;
        summary.deliveries = deliveries;
        summary.shutdown = shutdown;
        Ok(summary)
    }
}

/// The rounds on the mission thread, on `schedule` ([`Schedule::run_patrol`]): each announced to
/// the publisher, each round's closing alerts stored in the outbox before the publisher hears of
/// them; `(completed, stopped)`.
fn run_rounds<B: RobotBackend>(
    patrol: &mut Patrol<B>,
    order: &[String],
    schedule: &Schedule,
    out: &Handoff,
    alerts: &CourierAlerts,
) -> Result<(usize, bool), RosError> {
    let (completed, ended) = schedule.run_patrol(
        patrol,
        order,
        |round, patrol| out.send(Item::RoundStart { round, t_s: patrol.backend().time_s() }),
        |(), report| {
            let raised = PatrolRunner::raise_round_alerts(alerts, &report);
            out.send(Item::RoundEnd { report: Box::new(report), alerts: raised });
            Ok::<_, RosError>(())
        },
    );
    // A step the mission did not localise after (the brake of a stopped round) is published too.
    out.flush();
    match ended {
        Ok(()) => Ok((completed, false)),
        Err(RosError::Mission(MissionError::Stopped { .. })) => Ok((completed, true)),
        Err(e) => Err(e),
    }
}

/// The events of the mission's rounds: each carries the round the last announcement
/// ([`Item::RoundStart`]) opened, whatever the bag settings; none between rounds.
#[derive(Debug, Default)]
struct RoundEvents {
    round: Option<usize>,
}

impl RoundEvents {
    /// Round `round` starts at `t_s`: its `round_start` event.
    fn start(&mut self, round: usize, t_s: f64, pose: Option<[f64; 3]>) -> FallEvent {
        self.round = Some(round);
        let mut event = FallEvent::round("round_start", t_s);
        event.round = self.round;
        event.pose = pose;
        event
    }

    /// A judged frame's event, stamped `t_s`.
    fn judged(&self, mut event: FallEvent, t_s: f64, pose: Option<[f64; 3]>) -> FallEvent {
        event.t_s = t_s;
        event.pose = pose;
        event.round = self.round;
        event
    }

    /// The `fall_alert` event of a fall alert raised the moment it was confirmed (`raised`: what
    /// the outbox did with it).
    fn fall_alert(&self, alert: &Alert, raised: &Result<Raised, String>, t_s: f64, pose: Option<[f64; 3]>) -> Result<FallEvent, RosError> {
        let mut event = FallEvent::round("fall_alert", t_s);
        event.pose = pose;
        event.round = self.round;
        event.detail = Some(alerts::detail(alert, raised)?);
        Ok(event)
    }

    /// The round of `report` ended at `t_s`: an `alert` event for each of its closing alerts
    /// (already in the outbox), then its `round_end` event; no round is open after it.
    fn end(
        &mut self,
        report: &RoundReport,
        closing: &[(Alert, Result<Raised, String>)],
        t_s: f64,
        pose: Option<[f64; 3]>,
    ) -> Result<Vec<FallEvent>, RosError> {
        self.round = None;
        let mut events = Vec::with_capacity(closing.len() + 1);
        for (alert, raised) in closing {
            let mut event = FallEvent::round("alert", t_s);
            event.round = Some(report.round);
            event.detail = Some(alerts::detail(alert, raised)?);
            events.push(event);
        }
        let mut event = FallEvent::round("round_end", t_s);
        event.round = Some(report.round);
        event.pose = pose;
        event.detail = Some(serde_json::json!({
            "outcome": report.outcome.name(),
            "needs_human": report.outcome.needs_human(),
            "distance_m": report.distance_m,
            "duration_s": report.ended_s - report.started_s,
        }));
        events.push(event);
        Ok(events)
    }
}

/// The publishing side of a run.
struct Publishing<'a> {
    c: &'a MissionNodeConfig,
    /// The publishers, and the open round's bag.
    out: RobotPublishers,
    /// The mission's estimate `T_map_base` after the last step published.
    estimate: Pose2,
    map_msg: nav_msgs::OccupancyGrid,
    t0_s: f64,
    began_s: f64,
    /// The open round's bag: its round and file.
    bag_file: Option<(usize, PathBuf)>,
    /// The round the events belong to.
    rounds: RoundEvents,
    summary: MissionSummary,
}

impl Publishing<'_> {
    /// Wall-clock stamp of backend time `t_s`.
    fn stamp(&self, t_s: f64) -> f64 {
        self.t0_s + (t_s - self.began_s)
    }

    /// The mission's estimate as an event's `pose`.
    fn pose(&self) -> Option<[f64; 3]> {
        let p = self.estimate;
        Some([p.x_m, p.y_m, p.theta_rad])
    }

    /// Publishes an event at wall time `t_s` (and writes it into the bag).
    async fn event(&mut self, event: &FallEvent, t_s: f64, on_event: &mut impl FnMut(&FallEvent)) -> Result<(), RosError> {
        self.out.event(event, t_s).await?;
        on_event(event);
        Ok(())
    }

    /// Publishes items until the mission thread is done; a round's bag still open (a stopped
    /// round) is closed.
    async fn run(&mut self, mut rx: mpsc::Receiver<Item>, on_event: &mut impl FnMut(&FallEvent)) -> Result<(), RosError> {
        while let Some(item) = rx.recv().await {
            self.item(item, on_event).await?;
        }
        self.close_bag()
    }

    /// Closes the open bag, if any.
    fn close_bag(&mut self) -> Result<(), RosError> {
        if let (Some(bag), Some((round, path))) = (self.out.bag.take(), self.bag_file.take()) {
            let messages = bag.finish()?;
            self.summary.bags.push(RoundBag { round, path, messages });
        }
        Ok(())
    }

    async fn item(&mut self, item: Item, on_event: &mut impl FnMut(&FallEvent)) -> Result<(), RosError> {
        match item {
            Item::RoundStart { round, t_s } => {
                self.close_bag()?;
                let t_s = self.stamp(t_s);
                if let Some(dir) = &self.c.bag_dir {
                    let path = dir.join(format!("round-{round}.bag"));
                    let mut bag = BagWriter::create(&path)?;
                    bag.write_latched(topics::MAP, t_s, &self.map_msg)?;
                    self.out.bag = Some(bag);
                    self.bag_file = Some((round, path));
                }
                let pose = self.pose();
                let event = self.rounds.start(round, t_s, pose);
                self.event(&event, t_s, on_event).await?;
            }
            Item::State { t_s, odom, measured, estimate, map_odom } => {
                let t_s = self.stamp(t_s);
                self.estimate = estimate;
                self.out.state(&map_odom, &odom, &measured, t_s).await?;
                self.summary.steps += 1;
            }
            Item::Scan { t_s, scan } => {
                let t_s = self.stamp(t_s);
                self.out.scan(&scan, t_s, SCAN_PERIOD_S).await?;
                self.summary.scans += 1;
            }
            Item::Frame { t_s, image } => {
                let t_s = self.stamp(t_s);
                self.out.camera(image, t_s).await?;
                self.summary.frames += 1;
            }
            Item::Judged { t_s, event, annotated } => {
                let t_s = self.stamp(t_s);
                let pose = self.pose();
                let event = self.rounds.judged(event, t_s, pose);
                self.summary.judged += 1;
                if event.event == "fall" {
                    self.summary.falls += 1;
                }
                self.out.judged(&event, annotated, t_s).await?;
                on_event(&event);
            }
            Item::FallAlert { t_s, alert } => {
                let t_s = self.stamp(t_s);
                let (alert, raised) = *alert;
                let event = self.rounds.fall_alert(&alert, &raised, t_s, self.pose())?;
                self.summary.alerts += 1;
                self.summary.raised.push((alert, raised));
                self.event(&event, t_s, on_event).await?;
            }
            Item::RoundEnd { report, alerts: closing } => {
                let t_s = self.stamp(report.ended_s);
                // The round's alerts that were not raised at once (every alert needing a human),
                // already in the outbox, then the round's end.
                let events = self.rounds.end(&report, &closing, t_s, self.pose())?;
                self.summary.alerts += closing.len() as u64;
                self.summary.raised.extend(closing);
                for event in &events {
                    self.event(event, t_s, on_event).await?;
                }
                self.close_bag()?;
                self.summary.reports.push(*report);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use omobot_alert::AlertKind;
    use omobot_patrol::{ImageBank, RoundOutcome, SimBackend, SimConfig, World};

    use super::*;

    /// What the publisher got so far, by kind: `S` a state (with its estimate), `L` a scan.
    fn received(rx: &mut mpsc::Receiver<Item>) -> Vec<(char, Option<Pose2>)> {
        std::iter::from_fn(|| rx.try_recv().ok())
            .map(|item| match item {
                Item::State { estimate, .. } => ('S', Some(estimate)),
                Item::Scan { .. } => ('L', None),
                Item::RoundStart { .. } => ('R', None),
                _ => ('?', None),
            })
            .collect()
    }

    /// The publisher gets each step with the mission's estimate after it (its scan after it), and
    /// `map` → `odom` chains with the odometry to that estimate; a step the mission does not
    /// localise after is handed over as soon as anything else is, moved by the odometry.
    #[test]
    fn each_step_is_handed_over_with_the_missions_estimate_after_it() {
        let world = World { people: Vec::new(), ..World::builtin_home() };
        let start = world.landmarks.dock.unwrap().pose();
        let sim = SimBackend::new(world, ImageBank::default(), SimConfig::omobot(1, start, 0.9).unwrap()).unwrap();
        let (tx, mut rx) = mpsc::channel(CHANNEL);
        let out = Handoff::new(tx, RoundControl::new());
        let mut tap = Tap::new(sim, out.clone(), Clock::default(), start);
        let forward = BodyTwist { vx_m_s: 0.2, vy_m_s: 0.0, wz_rad_s: 0.0 };
        tap.step(&forward, 0.05).unwrap();
        assert!(tap.scan().unwrap().is_some());
        // Held until the mission says where it is.
        assert!(received(&mut rx).is_empty());
        let estimate = Pose2::new(start.x_m + 0.03, start.y_m - 0.01, start.theta_rad + 0.02);
        tap.localised(&estimate);
        let mut got = std::iter::from_fn(|| rx.try_recv().ok());
        let Some(Item::State { odom, estimate: e, map_odom, .. }) = got.next() else { panic!("a state first") };
        assert_eq!(e, estimate);
        let chained = map_odom.compose(&odom);
        assert!(
            chained.distance_m(&estimate) < 1e-12 && omobot_core::wrap_to_pi(chained.theta_rad - estimate.theta_rad).abs() < 1e-12,
            "{chained:?}"
        );
        assert!(matches!(got.next(), Some(Item::Scan { .. })));
        assert!(got.next().is_none());

        // A step without an estimate after it (a brake): odometry from the last estimate, handed
        // over before the next item, whoever sends it.
        tap.step(&BodyTwist::default(), 0.05).unwrap();
        assert!(received(&mut rx).is_empty());
        out.send(Item::RoundStart { round: 2, t_s: 1.0 });
        let got = received(&mut rx);
        assert_eq!(got.iter().map(|g| g.0).collect::<String>(), "SR");
        let dead_reckoned = got[0].1.unwrap();
        assert!(dead_reckoned.distance_m(&estimate) > 0.0 && dead_reckoned.distance_m(&estimate) < 0.02, "{dead_reckoned:?}");
        tap.step(&BodyTwist::default(), 0.05).unwrap();
        out.flush();
        assert_eq!(received(&mut rx).len(), 1);
    }

    /// A judged frame's event as the perception hands it over: no round, no pose.
    fn judged_fall() -> FallEvent {
        FallEvent {
            event: "fall".into(),
            persons: 1,
            fallen: 1,
            best_score: 0.9,
            frame_id: frames::CAMERA.into(),
            ..FallEvent::round("", 0.0)
        }
    }

    /// Regression: without `--bag-dir` the fall, fall-alert and frame events carried no round (it
    /// was read from the open round's bag); it comes from the round's announcement.
    #[test]
    fn events_carry_the_round_without_a_bag_dir() {
        let mut rounds = RoundEvents::default();
        let pose = Some([1.0, 2.0, 0.5]);
        let start = rounds.start(2, 10.0, pose);
        assert_eq!((start.event.as_str(), start.round, start.pose), ("round_start", Some(2), pose));
        let judged = rounds.judged(judged_fall(), 11.0, pose);
        assert_eq!((judged.event.as_str(), judged.round, judged.t_s, judged.pose), ("fall", Some(2), 11.0, pose));
        let alert = Alert::new(AlertKind::Fall, 1.0e9);
        let fall = rounds.fall_alert(&alert, &Err("no folder".into()), 12.0, pose).unwrap();
        assert_eq!((fall.event.as_str(), fall.round, fall.pose), ("fall_alert", Some(2), pose));
        assert_eq!(fall.detail.as_ref().unwrap()["kept"], false);

        let report = RoundReport {
            round: 2,
            outcome: RoundOutcome::PersonNotFound,
            started_s: 0.0,
            ended_s: 13.0,
            visits: Vec::new(),
            unreachable: Vec::new(),
            frames: Vec::new(),
            events: Vec::new(),
            trajectory: Vec::new(),
            battery_v: (12.0, 11.9),
            charged_s: 0.0,
            distance_m: 4.0,
            decisive_png: None,
            fall_alert: None,
            fall_alert_raised: None,
            stranded: None,
        };
        let closing = vec![(Alert::new(AlertKind::PersonNotFound, 1.0e9), Err("no folder".to_string()))];
        let end = rounds.end(&report, &closing, 13.0, pose).unwrap();
        let names: Vec<(&str, Option<usize>)> = end.iter().map(|e| (e.event.as_str(), e.round)).collect();
        assert_eq!(names, [("alert", Some(2)), ("round_end", Some(2))]);
        assert_eq!(end[1].detail.as_ref().unwrap()["outcome"], "person_not_found");
        // Between rounds no round is open.
        assert_eq!(rounds.judged(judged_fall(), 14.0, pose).round, None);
        assert_eq!(rounds.start(3, 15.0, None).round, Some(3));
        assert_eq!(rounds.judged(judged_fall(), 16.0, None).round, Some(3));
    }
}
