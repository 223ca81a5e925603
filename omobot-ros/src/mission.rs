//! The patrol mission as a ROS robot: [`MissionNode`] runs omobot-patrol's [`Patrol`] rounds
//! (the same mission code, settings and world as `omobot patrol`) on the simulator or the
//! robot's boards, and publishes what the robot senses and decides while the rounds run:
//! `/scan`, `/odom`, `/tf` (`map` → `odom` from odometry plus scan matching), the latched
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
//! step, scan and frame to the publishing task over a bounded channel (a slow graph slows the
//! simulator rather than queueing without bound); a stop (the caller's future, or a publishing
//! failure) ends the running round at its next control step, the motors braked first.

use std::future::Future;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use image::RgbImage;
use omobot_alert::{Alert, CourierEvent, Raised, ShutdownReport};
use omobot_core::LaserScan;
use omobot_drive::{BodyTwist, Pose2};
use omobot_patrol::{
    AlertRaiser, AlertSection, BackendError, Frame, Landmarks, MatcherConfig, MissionConfig, MissionError, OccupancyGrid, Patrol,
    Perception, PerceptionError, RobotBackend, RoundControl, RoundOutcome, RoundReport,
};
use omobot_vision::{FallDetector, FrameDetection};
use tokio::sync::mpsc;

use crate::bag::BagWriter;
use crate::convert;
use crate::error::RosError;
use crate::localise::Localiser;
use crate::msgs::nav_msgs;
use crate::node::{FallEvent, RobotPublishers, connect, frames, publish, publish_and_record, tf_message, topics};

mod alerts;

use alerts::CourierAlerts;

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
    /// The last pose estimate `T_map_base` of the publisher's localisation.
    pub pose: Pose2,
}

/// What the mission thread hands to the publisher.
enum Item {
    RoundStart { round: usize, t_s: f64 },
    State { t_s: f64, odom: Pose2, measured: BodyTwist },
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

/// Hands items to the publisher; a publisher that is gone stops the mission.
#[derive(Clone)]
struct Handoff {
    tx: mpsc::Sender<Item>,
    control: RoundControl,
}

impl Handoff {
    fn send(&self, item: Item) {
        if self.tx.blocking_send(item).is_err() {
            self.control.request_stop();
        }
    }
}

/// The mission's backend, every step, scan and frame also handed to the publisher.
struct Tap<B> {
    inner: B,
    out: Handoff,
    clock: Clock,
    odom: Pose2,
}

impl<B: RobotBackend> RobotBackend for Tap<B> {
    fn step(&mut self, twist: &BodyTwist, dt_s: f64) -> Result<BodyTwist, BackendError> {
        let measured = self.inner.step(twist, dt_s)?;
        self.odom = self.odom.integrate(&measured, dt_s);
        let t_s = self.inner.time_s();
        self.clock.set(t_s);
        self.out.send(Item::State { t_s, odom: self.odom, measured });
        Ok(measured)
    }

    fn scan(&mut self) -> Result<Option<LaserScan>, BackendError> {
        let scan = self.inner.scan()?;
        if let Some(s) = &scan {
            self.out.send(Item::Scan { t_s: self.inner.time_s(), scan: s.clone() });
        }
        Ok(scan)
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
        if c.rounds == 0 {
            return Err(RosError::invalid("rounds", "at least one round is needed"));
        }
        if c.every_s.is_some_and(|s| !(s.is_finite() && s > 0.0)) || c.pace.is_some_and(|p| !(p.is_finite() && p > 0.0)) {
            return Err(RosError::invalid("schedule", "the round interval and the pace must be positive"));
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
        let out = RobotPublishers::advertise(&nh).await?;
        let mut localiser =
            Localiser::new(self.start, MatcherConfig { lidar_offset_m: self.mission.safety.lidar_offset_m, ..MatcherConfig::default() });
        localiser.set_map(&self.map, &self.mission.costmap);
        let t0_s = omobot_alert::now_unix_s();
        let began_s = self.backend.time_s();
        let map_msg = convert::grid_to_ros(&self.map, frames::MAP, t0_s);
        publish(&out.map, topics::MAP, &map_msg).await?;

        let lidar_offset_m = self.mission.safety.lidar_offset_m;
        let control = RoundControl::new();
        let (tx, rx) = mpsc::channel(CHANNEL);
        let handoff = Handoff { tx, control: control.clone() };
        let clock = Clock::default();
        let tap = Tap { inner: self.backend, out: handoff.clone(), clock: clock.clone(), odom: Pose2::default() };
        let raiser = EventAlerts { alerts: courier_alerts.clone(), out: handoff.clone(), clock: clock.clone() };
        let mut patrol = Patrol::new(tap, self.map, self.landmarks, self.mission, self.start).with_alert_raiser(raiser);
        if let Some(detector) = self.detector {
            patrol = patrol.with_perception(TapPerception { detector, out: handoff.clone(), clock });
        }
        patrol.set_control(control.clone());
        patrol.set_pace(c.pace);
        let rounds = c.rounds;
        let every_s = c.every_s;
        let mission = tokio::task::spawn_blocking(move || run_rounds(&mut patrol, &order, rounds, every_s, &handoff, &courier_alerts));

        let mut publisher = Publishing {
            c: &c,
            out: &out,
            localiser,
            lidar_offset_m,
            map_msg,
            t0_s,
            began_s,
            bag: None,
            bag_round: None,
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
        summary.pose = publisher.localiser.pose();
        summary.deliveries = deliveries;
        summary.shutdown = shutdown;
        Ok(summary)
    }
}

/// The rounds on the mission thread: `rounds` completed ones (at most four times as many
/// tried), each announced to the publisher, each round's closing alerts stored in the outbox
/// before the publisher hears of them; `(completed, stopped)`.
fn run_rounds<B: RobotBackend>(
    patrol: &mut Patrol<B>,
    order: &[String],
    rounds: usize,
    every_s: Option<f64>,
    out: &Handoff,
    alerts: &CourierAlerts,
) -> Result<(usize, bool), RosError> {
    let mut completed = 0;
    let mut attempts = 0;
    while completed < rounds && attempts < rounds * 4 {
        attempts += 1;
        out.send(Item::RoundStart { round: attempts, t_s: patrol.backend().time_s() });
        let report = match patrol.run_round(order) {
            Ok(report) => report,
            Err(MissionError::Stopped { .. }) => return Ok((completed, true)),
            Err(e) => return Err(RosError::Mission(e)),
        };
        if report.outcome != RoundOutcome::AbortedForBattery {
            completed += 1;
        }
        let elapsed_s = report.ended_s - report.started_s;
        let raised = alerts.raise_round(&report);
        out.send(Item::RoundEnd { report: Box::new(report), alerts: raised });
        if completed < rounds
            && let Some(every_s) = every_s
        {
            match patrol.wait((every_s - elapsed_s).max(0.0)) {
                Ok(()) | Err(MissionError::Backend(_)) => {}
                Err(MissionError::Stopped { .. }) => return Ok((completed, true)),
                Err(e) => return Err(RosError::Mission(e)),
            }
        }
    }
    Ok((completed, false))
}

/// The publishing side of a run.
struct Publishing<'a> {
    c: &'a MissionNodeConfig,
    out: &'a RobotPublishers,
    localiser: Localiser,
    lidar_offset_m: (f64, f64),
    map_msg: nav_msgs::OccupancyGrid,
    t0_s: f64,
    began_s: f64,
    /// The open round's bag.
    bag: Option<BagWriter>,
    /// Its round and file.
    bag_round: Option<(usize, PathBuf)>,
    summary: MissionSummary,
}

impl Publishing<'_> {
    /// Wall-clock stamp of backend time `t_s`.
    fn stamp(&self, t_s: f64) -> f64 {
        self.t0_s + (t_s - self.began_s)
    }

    /// The pose estimate as an event's `pose`.
    fn pose(&self) -> Option<[f64; 3]> {
        let p = self.localiser.pose();
        Some([p.x_m, p.y_m, p.theta_rad])
    }

    /// Publishes an event at wall time `t_s` (and writes it into the bag).
    async fn event(&mut self, event: &FallEvent, t_s: f64, on_event: &mut impl FnMut(&FallEvent)) -> Result<(), RosError> {
        publish_and_record(&mut self.bag, &self.out.events, topics::EVENTS, t_s, &event.to_msg()?).await?;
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
        if let (Some(bag), Some((round, path))) = (self.bag.take(), self.bag_round.take()) {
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
                    self.bag = Some(bag);
                    self.bag_round = Some((round, path));
                }
                let mut event = FallEvent::round("round_start", t_s);
                event.round = Some(round);
                event.pose = self.pose();
                self.event(&event, t_s, on_event).await?;
            }
            Item::State { t_s, odom, measured } => {
                let t_s = self.stamp(t_s);
                self.localiser.odometry(&odom);
                let msg = convert::odometry(&odom, &measured, frames::ODOM, frames::BASE, t_s);
                publish_and_record(&mut self.bag, &self.out.odom, topics::ODOM, t_s, &msg).await?;
                let tf = tf_message(&self.localiser.map_to_odom(), &odom, self.lidar_offset_m, self.c.camera_offset_m, t_s);
                publish_and_record(&mut self.bag, &self.out.tf, topics::TF, t_s, &tf).await?;
                self.summary.steps += 1;
            }
            Item::Scan { t_s, scan } => {
                let t_s = self.stamp(t_s);
                self.localiser.scan(&scan);
                let msg = convert::scan_to_ros(&scan, frames::LASER, t_s, SCAN_PERIOD_S);
                publish_and_record(&mut self.bag, &self.out.scan, topics::SCAN, t_s, &msg).await?;
                self.summary.scans += 1;
            }
            Item::Frame { t_s, image } => {
                let t_s = self.stamp(t_s);
                let msg = convert::rgb_into_image(image, frames::CAMERA, t_s);
                publish_and_record(&mut self.bag, &self.out.camera, topics::CAMERA, t_s, &msg).await?;
                self.summary.frames += 1;
            }
            Item::Judged { t_s, mut event, annotated } => {
                let t_s = self.stamp(t_s);
                event.t_s = t_s;
                event.pose = self.pose();
                event.round = self.bag_round.as_ref().map(|(r, _)| *r).or(event.round);
                self.summary.judged += 1;
                if event.event == "fall" {
                    self.summary.falls += 1;
                }
                self.event(&event, t_s, on_event).await?;
                let msg = convert::rgb_into_image(annotated, frames::CAMERA, t_s);
                publish_and_record(&mut self.bag, &self.out.annotated, topics::ANNOTATED, t_s, &msg).await?;
            }
            Item::FallAlert { t_s, alert } => {
                let t_s = self.stamp(t_s);
                let (alert, raised) = *alert;
                let mut event = FallEvent::round("fall_alert", t_s);
                event.pose = self.pose();
                event.round = self.bag_round.as_ref().map(|(r, _)| *r);
                event.detail = Some(alerts::detail(&alert, &raised)?);
                self.summary.alerts += 1;
                self.summary.raised.push((alert, raised));
                self.event(&event, t_s, on_event).await?;
            }
            Item::RoundEnd { report, alerts: closing } => {
                let t_s = self.stamp(report.ended_s);
                // The round's alerts that were not raised at once (every alert needing a human),
                // already in the outbox.
                for (alert, raised) in closing {
                    let mut event = FallEvent::round("alert", t_s);
                    event.round = Some(report.round);
                    event.detail = Some(alerts::detail(&alert, &raised)?);
                    self.summary.alerts += 1;
                    self.summary.raised.push((alert, raised));
                    self.event(&event, t_s, on_event).await?;
                }
                let mut event = FallEvent::round("round_end", t_s);
                event.round = Some(report.round);
                event.pose = self.pose();
                event.detail = Some(serde_json::json!({
                    "outcome": report.outcome.name(),
                    "needs_human": report.outcome.needs_human(),
                    "distance_m": report.distance_m,
                    "duration_s": report.ended_s - report.started_s,
                }));
                self.event(&event, t_s, on_event).await?;
                self.close_bag()?;
                self.summary.reports.push(*report);
            }
        }
        Ok(())
    }
}
