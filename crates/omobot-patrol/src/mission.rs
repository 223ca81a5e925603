//! The patrol mission: visit the landmarks in order, turn in place at each to look for the
//! person, confirm what is seen from a second viewpoint, and end the round with a typed outcome;
//! dock when the battery is low and charge until it is high again.
//!
//! Navigation inside a round: A* on the inflated map (plus obstacles the LiDAR found during the
//! round), path following, the LiDAR safety stop, and a bounded recovery ladder (replan with the
//! new obstacles, rotate, back up) with a stuck timeout; a goal that cannot be reached is an
//! outcome, never a hang. The pose estimate is wheel odometry corrected by scan matching.

use std::path::PathBuf;

use omobot_core::LaserScan;
use omobot_drive::{BodyTwist, Pose2};
use serde::{Deserialize, Serialize};

use crate::backend::{BackendError, Frame, RobotBackend};
use crate::costmap::Costmap;
use crate::follower::{FollowCommand, FollowerConfig, PathFollower, turn_toward, wrap_angle};
use crate::landmarks::{BatteryThresholds, Landmarks};
use crate::localize::{MatcherConfig, ScanMatcher};
use crate::map::{Cell, OccupancyGrid};
use crate::perception::FallDetector;
use crate::planner::{PlanError, PlannerConfig, plan};
use crate::safety::{SafetyConfig, SafetyVerdict, check};

/// Errors that end a mission (not outcomes: those are [`RoundOutcome`]).
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    /// The backend failed.
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// The pose model failed.
    #[error("fall detection: {0}")]
    Vision(#[from] omobot_vision::VisionError),
    /// A landmark in the order is unknown, or no dock/home is set.
    #[error("mission: {0}")]
    Config(String),
    /// Writing a frame failed.
    #[error("cannot write frame {0}")]
    Frame(String),
}

/// Mission settings.
#[derive(Debug, Clone)]
pub struct MissionConfig {
    /// Control period, seconds.
    pub dt_s: f64,
    /// LiDAR period, seconds.
    pub scan_period_s: f64,
    /// Scan-matching period, seconds.
    pub localize_period_s: f64,
    /// Lethal distance from obstacles: the robot radius (0.274 m) plus 1 mm, metres.
    pub lethal_m: f64,
    /// Robot radius + clearance, the costly band, metres (0.274 + 0.066).
    pub inflation_m: f64,
    /// Path cost fall-off beyond the inflation, metres.
    pub falloff_m: f64,
    /// Path following.
    pub follower: FollowerConfig,
    /// Safety stop.
    pub safety: SafetyConfig,
    /// Planner.
    pub planner: PlannerConfig,
    /// Blocked this long → recovery, seconds.
    pub blocked_timeout_s: f64,
    /// No progress this long → recovery, seconds.
    pub stuck_timeout_s: f64,
    /// Recovery attempts per goal before it is unreachable.
    pub max_recoveries: usize,
    /// Heading step while searching, radians.
    pub search_step_rad: f64,
    /// Sideways offset of the second viewpoint, metres.
    pub second_view_offset_m: f64,
    /// Battery thresholds.
    pub battery: BatteryThresholds,
    /// Give up charging after this long, seconds.
    pub max_charge_s: f64,
    /// Where decisive frames are written (annotated PNG), if anywhere.
    pub frames_dir: Option<PathBuf>,
}

impl Default for MissionConfig {
    fn default() -> Self {
        Self {
            dt_s: 0.05,
            scan_period_s: 0.2,
            localize_period_s: 0.5,
            lethal_m: 0.274 + 0.001,
            inflation_m: 0.274 + 0.066,
            falloff_m: 0.35,
            follower: FollowerConfig::default(),
            safety: SafetyConfig::default(),
            planner: PlannerConfig::default(),
            blocked_timeout_s: 3.0,
            stuck_timeout_s: 45.0,
            max_recoveries: 3,
            search_step_rad: 0.6,
            second_view_offset_m: 0.3,
            battery: BatteryThresholds::default(),
            max_charge_s: 4.0 * 3600.0,
            frames_dir: None,
        }
    }
}

/// How a round ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum RoundOutcome {
    /// The person was found and judged not fallen.
    PersonOk {
        /// Where.
        landmark: String,
    },
    /// The person was found fallen, confirmed by at least two views.
    PersonFallen {
        /// Where.
        landmark: String,
        /// The annotated frame that decided it.
        frame: Option<PathBuf>,
        /// The photo the camera returned (simulator) for that frame.
        source: Option<PathBuf>,
    },
    /// Every landmark was visited and the person was not seen.
    PersonNotFound,
    /// The person was not seen, and this landmark could not be reached.
    LandmarkUnreachable {
        /// The first landmark that could not be reached.
        landmark: String,
    },
    /// The battery ran low; the robot docked and charged.
    AbortedForBattery,
}

impl RoundOutcome {
    /// Whether a human should be told.
    pub fn needs_human(&self) -> bool {
        matches!(self, Self::PersonFallen { .. } | Self::PersonNotFound | Self::LandmarkUnreachable { .. })
    }
}

/// A camera frame the detector read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// Time, seconds.
    pub t_s: f64,
    /// Landmark being searched.
    pub landmark: String,
    /// Estimated pose `T_map_robot` (x, y, θ).
    pub pose: (f64, f64, f64),
    /// Photo file (simulator).
    pub source: Option<PathBuf>,
    /// Persons found.
    pub persons: usize,
    /// Frame verdict: fallen, not fallen, or none judged.
    pub fallen: Option<bool>,
    /// Best person score.
    pub best_score: f32,
    /// Annotated copy, if written.
    pub annotated: Option<PathBuf>,
}

/// One landmark visit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Visit {
    /// The landmark.
    pub landmark: String,
    /// Reached it.
    pub reached: bool,
    /// Why not.
    pub reason: Option<String>,
    /// Time of arrival or giving up, seconds.
    pub t_s: f64,
}

/// Everything about one round.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoundReport {
    /// Round number (from 1).
    pub round: usize,
    /// How it ended.
    pub outcome: RoundOutcome,
    /// Start time, seconds.
    pub started_s: f64,
    /// End time (back at the dock or home), seconds.
    pub ended_s: f64,
    /// Visits in order.
    pub visits: Vec<Visit>,
    /// Landmarks that could not be reached.
    pub unreachable: Vec<String>,
    /// Frames read.
    pub frames: Vec<FrameRecord>,
    /// Notable events: (t, text).
    pub events: Vec<(f64, String)>,
    /// Estimated trajectory (t, x, y), every 0.5 s.
    pub trajectory: Vec<(f64, f64, f64)>,
    /// Battery voltage at the start and end, volts.
    pub battery_v: (f64, f64),
    /// Seconds spent charging.
    pub charged_s: f64,
    /// Distance driven (estimate), metres.
    pub distance_m: f64,
}

enum Nav {
    Arrived,
    Unreachable(String),
    BatteryLow,
}

/// A found person: votes so far and the decisive frame.
struct Sighting {
    fallen_votes: usize,
    upright_votes: usize,
    last_fallen: Option<(Option<PathBuf>, Option<PathBuf>)>,
}

/// The patrol: a backend, the map, the landmarks and the fall detector.
pub struct Patrol<B: RobotBackend> {
    backend: B,
    map: OccupancyGrid,
    static_costmap: Costmap,
    costmap: Costmap,
    dynamic: OccupancyGrid,
    landmarks: Landmarks,
    detector: Option<FallDetector>,
    config: MissionConfig,
    matcher: ScanMatcher,
    pose: Pose2,
    last_scan: Option<LaserScan>,
    next_scan_s: f64,
    next_localize_s: f64,
    voltage_v: f64,
    rounds: usize,
    report: Option<RoundReport>,
}

impl<B: RobotBackend> Patrol<B> {
    /// A patrol starting at `start` (`T_map_robot`, known: the robot starts on its dock or home).
    pub fn new(
        backend: B,
        map: OccupancyGrid,
        landmarks: Landmarks,
        detector: Option<FallDetector>,
        config: MissionConfig,
        start: Pose2,
    ) -> Self {
        let costmap = Costmap::new(&map, config.lethal_m, config.inflation_m, config.falloff_m);
        let matcher = ScanMatcher::new(MatcherConfig { lidar_offset_m: config.safety.lidar_offset_m, ..MatcherConfig::default() });
        Self {
            backend,
            dynamic: map.clone(),
            static_costmap: costmap.clone(),
            costmap,
            map,
            landmarks,
            detector,
            config,
            matcher,
            pose: start,
            last_scan: None,
            next_scan_s: 0.0,
            next_localize_s: 0.0,
            voltage_v: f64::NAN,
            rounds: 0,
            report: None,
        }
    }

    /// The backend (for the simulator's ground truth).
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// The robot's pose estimate `T_map_robot`.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// The landmarks.
    pub fn landmarks(&self) -> &Landmarks {
        &self.landmarks
    }

    /// The robot's map.
    pub fn map(&self) -> &OccupancyGrid {
        &self.map
    }

    fn event(&mut self, text: String) {
        let t = self.backend.time_s();
        if let Some(r) = self.report.as_mut() {
            r.events.push((t, text));
        }
    }

    /// One control period: command, odometry, LiDAR, localisation, battery.
    fn tick(&mut self, twist: &BodyTwist) -> Result<(), MissionError> {
        let before = self.pose;
        let odom = self.backend.step(twist, self.config.dt_s)?;
        self.pose = self.pose.integrate(&odom, self.config.dt_s);
        let t = self.backend.time_s();
        if t >= self.next_scan_s {
            self.next_scan_s = t + self.config.scan_period_s;
            if let Some(s) = self.backend.scan()? {
                self.last_scan = Some(s);
            }
        }
        if t >= self.next_localize_s {
            self.next_localize_s = t + self.config.localize_period_s;
            if let Some(s) = &self.last_scan
                && let Some(p) = self.matcher.correct(&self.static_costmap, s, &self.pose)
            {
                self.pose = p;
            }
            let v = self.backend.battery_voltage_v()?;
            self.voltage_v = if self.voltage_v.is_finite() && v.is_finite() { 0.8 * self.voltage_v + 0.2 * v } else { v };
        }
        if let Some(r) = self.report.as_mut() {
            r.distance_m += before.distance_m(&self.pose);
            if r.trajectory.last().is_none_or(|l| t - l.0 >= 0.5) {
                r.trajectory.push((t, self.pose.x_m, self.pose.y_m));
            }
        }
        Ok(())
    }

    fn battery_low(&self) -> bool {
        self.voltage_v.is_finite() && self.voltage_v < self.config.battery.go_dock_below
    }

    /// Adds the scan's nearby returns that the map does not explain to the round's obstacle layer.
    fn learn_obstacles(&mut self) {
        let Some(scan) = self.last_scan.clone() else { return };
        let (s, c) = self.pose.theta_rad.sin_cos();
        let (ox, oy) = self.config.safety.lidar_offset_m;
        let mut added = 0;
        for (k, &r) in scan.ranges_m.iter().enumerate() {
            if !(r.is_finite() && r >= scan.range_min_m && r < 1.5) {
                continue;
            }
            let a = scan.angle_min_rad + k as f64 * scan.angle_increment_rad;
            let (x, y) = (ox + r * a.cos(), oy + r * a.sin());
            let (mx, my) = (self.pose.x_m + c * x - s * y, self.pose.y_m + s * x + c * y);
            if self.static_costmap.distance_at(mx, my) > 0.1
                && let Some((i, j)) = self.dynamic.cell_of(mx, my)
                && self.dynamic.get(i, j) != Cell::Occupied
            {
                self.dynamic.set(i, j, Cell::Occupied);
                added += 1;
            }
        }
        if added > 0 {
            self.costmap = Costmap::new(&self.dynamic, self.config.lethal_m, self.config.inflation_m, self.config.falloff_m);
            self.event(format!("{added} obstacle cells from the LiDAR added to the map"));
        }
    }

    fn settle(&mut self, seconds: f64) -> Result<(), MissionError> {
        let steps = (seconds / self.config.dt_s).ceil() as usize;
        for _ in 0..steps {
            self.tick(&BodyTwist::default())?;
        }
        Ok(())
    }

    /// Turns in place to a heading (bounded time).
    fn turn_to(&mut self, theta_rad: f64) -> Result<(), MissionError> {
        let limit = self.backend.time_s() + 20.0;
        while self.backend.time_s() < limit {
            match turn_toward(&self.pose, theta_rad, self.config.follower.max_wz_rad_s, 0.06) {
                Some(t) => self.tick(&t)?,
                None => break,
            }
        }
        self.settle(0.2)
    }

    /// Drives a short straight move in the robot frame if the safety stop allows it.
    fn nudge(&mut self, dx_m: f64, dy_m: f64) -> Result<bool, MissionError> {
        let d = dx_m.hypot(dy_m);
        if d < 1e-6 {
            return Ok(true);
        }
        let speed = 0.08;
        let twist = BodyTwist { vx_m_s: speed * dx_m / d, vy_m_s: speed * dy_m / d, wz_rad_s: 0.0 };
        let start = self.pose;
        let limit = self.backend.time_s() + d / speed * 2.5 + 2.0;
        while self.pose.distance_m(&start) < d && self.backend.time_s() < limit {
            if let Some(s) = &self.last_scan
                && check(s, &twist, &self.config.safety) != SafetyVerdict::Clear
            {
                self.settle(0.2)?;
                return Ok(false);
            }
            self.tick(&twist)?;
        }
        self.settle(0.2)?;
        Ok(true)
    }

    /// Plans and drives to a goal position (then turns to its heading when `face` is set).
    fn go_to(&mut self, goal: Pose2, face: bool, watch_battery: bool) -> Result<Nav, MissionError> {
        let mut recoveries = 0usize;
        'replan: loop {
            let path = match plan(&self.costmap, (self.pose.x_m, self.pose.y_m), (goal.x_m, goal.y_m), &self.config.planner) {
                Ok(p) => p,
                Err(e @ (PlanError::Unreachable | PlanError::BadGoal { .. })) => return Ok(Nav::Unreachable(e.to_string())),
                Err(e @ PlanError::BadStart { .. }) => {
                    if recoveries >= self.config.max_recoveries {
                        return Ok(Nav::Unreachable(e.to_string()));
                    }
                    recoveries += 1;
                    self.event(format!("{e}; backing off the wall"));
                    let nearest = self.escape_direction();
                    self.nudge(0.15 * nearest.cos(), 0.15 * nearest.sin())?;
                    continue 'replan;
                }
            };
            let mut follower = PathFollower::new(path, self.config.follower);
            let mut blocked_since: Option<f64> = None;
            let mut best_dist = follower.distance_to_goal_m(&self.pose);
            let mut progress_t = self.backend.time_s();
            loop {
                if watch_battery && self.battery_low() {
                    return Ok(Nav::BatteryLow);
                }
                let t = self.backend.time_s();
                let cmd = follower.command(&self.pose);
                let twist = match cmd {
                    FollowCommand::Arrived => break 'replan,
                    FollowCommand::Drive(tw) => tw,
                };
                let verdict = self.last_scan.as_ref().map_or(SafetyVerdict::Clear, |s| check(s, &twist, &self.config.safety));
                let safe = match verdict {
                    SafetyVerdict::Clear => {
                        blocked_since = None;
                        twist
                    }
                    SafetyVerdict::Blocked { .. } => {
                        blocked_since.get_or_insert(t);
                        // Keep turning toward the path; do not translate.
                        BodyTwist { vx_m_s: 0.0, vy_m_s: 0.0, wz_rad_s: 0.0 }
                    }
                };
                self.tick(&safe)?;
                let dist = follower.distance_to_goal_m(&self.pose);
                if dist < best_dist - 0.1 {
                    best_dist = dist;
                    progress_t = t;
                }
                let blocked_long = blocked_since.is_some_and(|b| t - b > self.config.blocked_timeout_s);
                let stuck = t - progress_t > self.config.stuck_timeout_s;
                let off_path = follower.cross_track_m(&self.pose) > 0.6;
                if blocked_long || stuck || off_path {
                    if recoveries >= self.config.max_recoveries {
                        return Ok(Nav::Unreachable(format!("gave up after {recoveries} recoveries (blocked, stuck or off the path)")));
                    }
                    recoveries += 1;
                    self.recover(recoveries, &verdict)?;
                    continue 'replan;
                }
            }
        }
        if face {
            self.turn_to(goal.theta_rad)?;
        }
        Ok(Nav::Arrived)
    }

    /// The direction (robot frame) away from the nearest scan return.
    fn escape_direction(&self) -> f64 {
        let Some(s) = &self.last_scan else { return std::f64::consts::PI };
        let mut best = (f64::INFINITY, 0.0);
        for (k, &r) in s.ranges_m.iter().enumerate() {
            if r.is_finite() && r >= s.range_min_m && r < best.0 {
                best = (r, s.angle_min_rad + k as f64 * s.angle_increment_rad);
            }
        }
        wrap_angle(best.1 + std::f64::consts::PI)
    }

    /// The recovery ladder: 1 replan with what the LiDAR sees, 2 rotate, 3 back up.
    fn recover(&mut self, level: usize, verdict: &SafetyVerdict) -> Result<(), MissionError> {
        self.learn_obstacles();
        match level {
            1 => self.event("recovery 1: replan around new obstacles".into()),
            2 => {
                self.event("recovery 2: rotate in place".into());
                let target = self.pose.theta_rad + std::f64::consts::FRAC_PI_2;
                self.turn_to(target)?;
                self.learn_obstacles();
            }
            _ => {
                self.event("recovery 3: back up".into());
                let away = match verdict {
                    SafetyVerdict::Blocked { bearing_rad, .. } => wrap_angle(bearing_rad + std::f64::consts::PI),
                    SafetyVerdict::Clear => self.escape_direction(),
                };
                self.nudge(0.2 * away.cos(), 0.2 * away.sin())?;
                self.learn_obstacles();
            }
        }
        Ok(())
    }

    fn read_frame(&mut self, frame: &Frame, landmark: &str) -> Result<Option<FrameRecord>, MissionError> {
        let Some(det) = self.detector.as_mut() else { return Ok(None) };
        let reading = det.read(&frame.image, self.last_scan.as_ref())?;
        let t = self.backend.time_s();
        let annotated = match &self.config.frames_dir {
            Some(dir) if !reading.persons.is_empty() => {
                let path = dir.join(format!("r{}-{landmark}-{:07.1}s.png", self.rounds, t));
                omobot_vision::save_png(&omobot_vision::annotate(&frame.image, &reading.persons, &reading.verdicts), &path)
                    .map_err(|e| MissionError::Frame(e.to_string()))?;
                Some(path)
            }
            _ => None,
        };
        let record = FrameRecord {
            t_s: t,
            landmark: landmark.to_string(),
            pose: (self.pose.x_m, self.pose.y_m, self.pose.theta_rad),
            source: frame.source.clone(),
            persons: reading.persons.len(),
            fallen: reading.verdict(),
            best_score: reading.persons.iter().map(|p| p.score).fold(0.0, f32::max),
            annotated,
        };
        if let Some(r) = self.report.as_mut() {
            r.frames.push(record.clone());
        }
        Ok(Some(record))
    }

    /// Looks for the person at the current landmark: one frame per heading step over a full turn.
    fn search(&mut self, landmark: &str) -> Result<Option<bool>, MissionError> {
        let steps = (std::f64::consts::TAU / self.config.search_step_rad).ceil() as usize;
        let start_heading = self.pose.theta_rad;
        for k in 0..steps {
            if k > 0 {
                self.turn_to(start_heading + k as f64 * self.config.search_step_rad)?;
            }
            let Some(frame) = self.backend.capture()? else { continue };
            let Some(rec) = self.read_frame(&frame, landmark)? else { continue };
            if let Some(fallen) = rec.fallen {
                self.event(format!("person seen at {landmark}, first view says {}", if fallen { "fallen" } else { "not fallen" }));
                return self.confirm(landmark, fallen, rec).map(Some);
            }
        }
        Ok(None)
    }

    /// Confirms a sighting: views from ±`second_view_offset_m` sideways, then repeated frames, until
    /// two views agree (a fall is raised only when two views say so).
    fn confirm(&mut self, landmark: &str, first: bool, rec: FrameRecord) -> Result<bool, MissionError> {
        let mut s = Sighting { fallen_votes: 0, upright_votes: 0, last_fallen: None };
        let vote = |s: &mut Sighting, fallen: bool, rec: &FrameRecord| {
            if fallen {
                s.fallen_votes += 1;
                s.last_fallen = Some((rec.annotated.clone(), rec.source.clone()));
            } else {
                s.upright_votes += 1;
            }
        };
        vote(&mut s, first, &rec);
        let off = self.config.second_view_offset_m;
        let moves = [(0.0, -off), (0.0, 2.0 * off), (0.0, -off), (0.0, 0.0), (0.0, 0.0)];
        for (dx, dy) in moves {
            if s.fallen_votes >= 2 || s.upright_votes >= 2 {
                break;
            }
            self.nudge(dx, dy)?;
            if let Some(frame) = self.backend.capture()?
                && let Some(rec) = self.read_frame(&frame, landmark)?
                && let Some(f) = rec.fallen
            {
                vote(&mut s, f, &rec);
            }
        }
        let fallen = s.fallen_votes >= 2;
        self.event(format!(
            "{landmark}: {} fallen / {} upright views → {}",
            s.fallen_votes,
            s.upright_votes,
            if fallen { "FALL" } else { "ok" }
        ));
        if fallen && let Some(r) = self.report.as_mut() {
            let (frame, source) = s.last_fallen.clone().unwrap_or((None, None));
            r.outcome = RoundOutcome::PersonFallen { landmark: landmark.to_string(), frame, source };
        }
        Ok(fallen)
    }

    fn dock_pose(&self) -> Option<Pose2> {
        self.landmarks.dock.or(self.landmarks.home).map(|q| q.pose())
    }

    /// Drives to the dock and charges until the voltage is above the resume threshold.
    fn dock_and_charge(&mut self) -> Result<(), MissionError> {
        let Some(dock) = self.dock_pose() else {
            return Err(MissionError::Config("the battery is low and no dock or home is set".into()));
        };
        match self.go_to(dock, true, false)? {
            Nav::Arrived => {}
            Nav::Unreachable(why) => {
                self.event(format!("dock unreachable: {why}"));
                return Ok(());
            }
            Nav::BatteryLow => {}
        }
        let start = self.backend.time_s();
        self.event(format!("docked at {:.2} V; charging", self.voltage_v));
        while self.backend.time_s() - start < self.config.max_charge_s {
            self.settle(5.0)?;
            if self.voltage_v > self.config.battery.resume_above {
                break;
            }
        }
        let charged = self.backend.time_s() - start;
        self.event(format!("charged for {charged:.0} s to {:.2} V", self.voltage_v));
        if let Some(r) = self.report.as_mut() {
            r.charged_s += charged;
        }
        Ok(())
    }

    /// Runs one round over `order` (landmark names), ending at the dock (or home).
    pub fn run_round(&mut self, order: &[String]) -> Result<RoundReport, MissionError> {
        if let Some(bad) = order.iter().find(|n| !self.landmarks.landmarks.contains_key(*n)) {
            return Err(MissionError::Config(format!("unknown landmark `{bad}`")));
        }
        self.rounds += 1;
        self.dynamic = self.map.clone();
        self.costmap = self.static_costmap.clone();
        self.settle(0.3)?;
        let t0 = self.backend.time_s();
        self.report = Some(RoundReport {
            round: self.rounds,
            outcome: RoundOutcome::PersonNotFound,
            started_s: t0,
            ended_s: t0,
            visits: Vec::new(),
            unreachable: Vec::new(),
            frames: Vec::new(),
            events: Vec::new(),
            trajectory: Vec::new(),
            battery_v: (self.voltage_v, self.voltage_v),
            charged_s: 0.0,
            distance_m: 0.0,
        });
        let mut found: Option<(String, bool)> = None;
        let mut aborted = false;
        for name in order {
            if self.battery_low() {
                aborted = true;
                break;
            }
            let goal = self.landmarks.landmarks[name].pose();
            let nav = self.go_to(goal, true, true)?;
            let t = self.backend.time_s();
            match nav {
                Nav::Arrived => {
                    self.push_visit(name, true, None, t);
                    if let Some(fallen) = self.search(name)? {
                        found = Some((name.clone(), fallen));
                        break;
                    }
                }
                Nav::Unreachable(why) => {
                    self.event(format!("{name} unreachable: {why}"));
                    self.push_visit(name, false, Some(why), t);
                    if let Some(r) = self.report.as_mut()
                        && !r.unreachable.contains(name)
                    {
                        r.unreachable.push(name.clone());
                    }
                }
                Nav::BatteryLow => {
                    aborted = true;
                    break;
                }
            }
        }
        if aborted {
            self.event(format!("battery {:.2} V below {:.2} V: going to the dock", self.voltage_v, self.config.battery.go_dock_below));
            self.dock_and_charge()?;
        } else if let Some(home) = self.dock_pose() {
            match self.go_to(home, true, false)? {
                Nav::Unreachable(why) => self.event(format!("could not return to the dock: {why}")),
                Nav::Arrived | Nav::BatteryLow => {}
            }
        }
        let end_v = self.voltage_v;
        let t_end = self.backend.time_s();
        let mut report = self.report.take().ok_or_else(|| MissionError::Config("no round in progress".into()))?;
        report.outcome = if aborted {
            RoundOutcome::AbortedForBattery
        } else {
            match found {
                Some((landmark, false)) => RoundOutcome::PersonOk { landmark },
                Some((_, true)) => report.outcome.clone(),
                None => match report.unreachable.first() {
                    Some(l) => RoundOutcome::LandmarkUnreachable { landmark: l.clone() },
                    None => RoundOutcome::PersonNotFound,
                },
            }
        };
        report.ended_s = t_end;
        report.battery_v.1 = end_v;
        Ok(report)
    }

    fn push_visit(&mut self, name: &str, reached: bool, reason: Option<String>, t: f64) {
        if let Some(r) = self.report.as_mut() {
            r.visits.push(Visit { landmark: name.to_string(), reached, reason, t_s: t });
        }
    }

    /// Waits (standing still; charging when docked) for `seconds`, e.g. between scheduled rounds.
    pub fn wait(&mut self, seconds: f64) -> Result<(), MissionError> {
        self.settle(seconds)
    }
}
