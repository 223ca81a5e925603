//! The final-approach controller of the mecanum base: from the dock marker's pose in the robot
//! frame (or nothing, when the marker is not seen) and the time, a body velocity command.
//!
//! Pure: no camera, no OpenCV. The caller composes `T_robot_marker` from the detector's
//! `T_camera_marker` and the camera mount, and calls [`DockController::step`] once per frame.
//!
//! # Phases
//! - [`DockPhase::Search`]: no marker yet (or lost far away): turn in place, towards the side it
//!   was last seen on, at most [`DockControllerConfig::search_max_rad`] in total.
//! - [`DockPhase::Align`]: turn to face the marker and strafe to cut the lateral offset from the
//!   dock's axis, without closing in.
//! - [`DockPhase::Approach`]: close the distance while keeping the alignment; forward motion is
//!   scaled down while the lateral offset is outside a cone around the dock's axis.
//! - [`DockPhase::Final`]: slow, heading from the marker's own orientation, stop at the docked
//!   pose within tolerance, held for a few frames → [`DockOutcome::Docked`].
//! - [`DockPhase::BackOff`]: when the marker is lost close in, or the error is more than the last
//!   centimetres can fix, back off along the dock's axis (blind, by commanded distance, when the
//!   marker is not seen) to a standoff and retry; at most [`DockControllerConfig::max_retries`].
//!
//! Every run is bounded: total time, number of steps, search angle, time in the final phase,
//! retries. Errors are computed in the goal frame (the docked pose seen from the robot,
//! `T_robot_dock = T_robot_marker · T_marker_dock`): `to_go_m` along the dock's axis,
//! `lateral_m` across it, `heading_rad` the turn still to make.

use nalgebra::Isometry3;
use omobot_core::wrap_to_pi;
use omobot_drive::{BodyTwist, RobotConfig};

/// The base's speed limits the controller stays within.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DockLimits {
    /// Forward/backward speed limit, m/s.
    pub max_vx_m_s: f64,
    /// Sideways speed limit, m/s.
    pub max_vy_m_s: f64,
    /// Yaw-rate limit, rad/s.
    pub max_wz_rad_s: f64,
}

impl DockLimits {
    /// The robot's own limits (`omobot.yaml`'s `robot_max_speed_*`).
    pub fn for_robot(robot: &RobotConfig) -> Self {
        Self { max_vx_m_s: robot.max_speed_x_m_s, max_vy_m_s: robot.max_speed_y_m_s, max_wz_rad_s: robot.max_speed_w_rad_s }
    }
}

impl Default for DockLimits {
    fn default() -> Self {
        Self::for_robot(&RobotConfig::default())
    }
}

/// Tuning of the final approach. Speeds above the robot's [`DockLimits`] are clipped to them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DockControllerConfig {
    /// The base's limits.
    pub limits: DockLimits,
    /// The docked pose in the marker frame (`DockMarker::t_marker_dock`).
    pub t_marker_dock: Isometry3<f64>,
    /// Turn rate while searching, rad/s.
    pub search_speed_rad_s: f64,
    /// Search gives up after turning this much without seeing the marker, radians.
    pub search_max_rad: f64,
    /// Align → approach once the marker's bearing is within this, radians.
    pub align_bearing_rad: f64,
    /// Top speed of the approach, m/s.
    pub approach_speed_m_s: f64,
    /// Top speed of the final phase (and its strafing), m/s.
    pub final_speed_m_s: f64,
    /// Smallest translation speed commanded while an error is outside tolerance (beats the
    /// wheels' dead band), m/s.
    pub min_speed_m_s: f64,
    /// Smallest turn rate commanded while the heading is outside tolerance, rad/s.
    pub min_turn_rad_s: f64,
    /// Position gain, 1/s.
    pub position_gain_1_s: f64,
    /// Heading gain, 1/s.
    pub heading_gain_1_s: f64,
    /// Forward motion stops while `|lateral| > cone_slope·to_go + cone_base_m`.
    pub cone_slope: f64,
    /// See `cone_slope`, metres.
    pub cone_base_m: f64,
    /// The final phase starts this far (along the axis) before the docked pose, metres.
    pub final_start_m: f64,
    /// In the final phase, a lateral offset beyond this backs off, metres.
    pub final_max_lateral_m: f64,
    /// In the final phase, a heading error beyond this backs off, radians.
    pub final_max_heading_rad: f64,
    /// Docked when every position error is within this, metres …
    pub docked_tolerance_m: f64,
    /// … and the heading error within this, radians …
    pub docked_tolerance_rad: f64,
    /// … for this many consecutive frames.
    pub settle_frames: u32,
    /// The final phase backs off after this long, seconds.
    pub final_timeout_s: f64,
    /// A marker unseen this long counts as lost, seconds (single missed frames are held through).
    pub lost_after_s: f64,
    /// Lost closer than this (to go) → back off; farther → search, metres.
    pub lost_close_m: f64,
    /// Back off until this far (to go) from the docked pose, metres.
    pub standoff_m: f64,
    /// Backing-off speed, m/s.
    pub back_off_speed_m_s: f64,
    /// Retries (back-offs) before giving up.
    pub max_retries: u32,
    /// The whole approach gives up after this long, seconds.
    pub max_time_s: f64,
    /// … or after this many steps.
    pub max_steps: u64,
    /// Longer gaps between steps are integrated as this, seconds.
    pub max_dt_s: f64,
    /// Close in (the final phase and its entry), the lateral offset and heading are the median of
    /// the last this many frames' estimates: a small marker's orientation from one frame is noisy
    /// (±5° at 0.3 m in 480×270 frames) and the lateral offset inherits it through the lever arm.
    pub median_frames: usize,
    /// An error beyond the final phase's bounds backs off only after this many consecutive frames.
    pub abort_frames: u32,
}

impl Default for DockControllerConfig {
    fn default() -> Self {
        Self {
            limits: DockLimits::default(),
            t_marker_dock: crate::DockMarker::default().t_marker_dock(),
            search_speed_rad_s: 0.4,
            search_max_rad: 2.0 * std::f64::consts::PI + 0.3,
            align_bearing_rad: 0.12,
            approach_speed_m_s: 0.10,
            final_speed_m_s: 0.03,
            min_speed_m_s: 0.006,
            min_turn_rad_s: 0.03,
            position_gain_1_s: 0.8,
            heading_gain_1_s: 1.2,
            cone_slope: 0.4,
            cone_base_m: 0.02,
            final_start_m: 0.12,
            final_max_lateral_m: 0.035,
            final_max_heading_rad: 0.15,
            docked_tolerance_m: 0.006,
            docked_tolerance_rad: 0.017,
            settle_frames: 3,
            final_timeout_s: 25.0,
            lost_after_s: 0.5,
            lost_close_m: 0.35,
            standoff_m: 0.45,
            back_off_speed_m_s: 0.08,
            max_retries: 3,
            max_time_s: 150.0,
            max_steps: 20_000,
            max_dt_s: 0.5,
            median_frames: 5,
            abort_frames: 3,
        }
    }
}

impl DockControllerConfig {
    /// This tuning for the docked pose of `marker` (its `t_marker_dock`).
    pub fn with_marker(self, marker: &crate::DockMarker) -> Self {
        Self { t_marker_dock: marker.t_marker_dock(), ..self }
    }
}

/// The phase the controller is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DockPhase {
    /// Turning in place to find the marker.
    Search,
    /// Facing the marker and cutting the lateral offset.
    Align,
    /// Closing in.
    Approach,
    /// The last centimetres.
    Final,
    /// Backing off to the standoff before a retry.
    BackOff,
    /// Finished (see the outcome).
    Done,
}

/// Why the approach gave up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DockFailure {
    /// The search turned its whole bound without seeing the marker.
    #[error("the dock marker was not seen")]
    MarkerNotSeen,
    /// Every retry ended in another back-off.
    #[error("too many retries")]
    TooManyRetries,
    /// The approach ran out of time.
    #[error("docking timed out")]
    Timeout,
    /// The approach ran out of steps.
    #[error("docking ran out of steps")]
    StepLimit,
    /// The time given was not finite or went backwards.
    #[error("invalid time")]
    InvalidTime,
}

/// How a final approach ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DockOutcome {
    /// At the docked pose; errors as the controller last estimated them.
    Docked {
        /// Estimated position error, metres.
        error_m: f64,
        /// Estimated heading error, radians (absolute).
        error_rad: f64,
        /// Back-offs needed.
        retries: u32,
    },
    /// Gave up.
    GaveUp(DockFailure),
}

/// The errors to the docked pose, as seen from the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalError {
    /// Distance still to drive along the dock's axis (negative: overshot), metres.
    pub to_go_m: f64,
    /// The robot's offset to the left of the dock's axis, metres.
    pub lateral_m: f64,
    /// The turn (counter-clockwise) still to make to the docked heading, radians.
    pub heading_rad: f64,
    /// The marker's bearing in the robot frame (counter-clockwise from ahead), radians.
    pub bearing_rad: f64,
}

impl GoalError {
    /// The errors for a marker pose `T_robot_marker` and the docked pose `T_marker_dock`; `None`
    /// if the pose is not finite.
    pub fn from_marker(t_robot_marker: &Isometry3<f64>, t_marker_dock: &Isometry3<f64>) -> Option<Self> {
        let t_robot_dock = t_robot_marker * t_marker_dock;
        let r = t_robot_dock.rotation.to_rotation_matrix();
        let heading_rad = r[(1, 0)].atan2(r[(0, 0)]);
        let g = t_robot_dock.translation.vector;
        // The robot's position in the dock frame: R(−φ)·(−g).
        let (s, c) = heading_rad.sin_cos();
        let rx = -(c * g.x + s * g.y);
        let ry = -(-s * g.x + c * g.y);
        let m = t_robot_marker.translation.vector;
        let e = Self { to_go_m: -rx, lateral_m: ry, heading_rad, bearing_rad: m.y.atan2(m.x) };
        [e.to_go_m, e.lateral_m, e.heading_rad, e.bearing_rad].iter().all(|v| v.is_finite()).then_some(e)
    }

    /// Planar distance to the docked pose, metres.
    pub fn position_m(&self) -> f64 {
        self.to_go_m.hypot(self.lateral_m)
    }
}

/// One step's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DockStep {
    /// The body velocity to command until the next step.
    pub command: BodyTwist,
    /// The phase after this step.
    pub phase: DockPhase,
    /// Set once the approach has ended (then the command is zero).
    pub outcome: Option<DockOutcome>,
}

/// The final-approach state machine. See the module docs.
#[derive(Debug, Clone)]
pub struct DockController {
    config: DockControllerConfig,
    phase: DockPhase,
    start_s: Option<f64>,
    last_s: f64,
    steps: u64,
    retries: u32,
    searched_rad: f64,
    search_sign: f64,
    last_seen: Option<(f64, GoalError)>,
    phase_start_s: f64,
    settled: u32,
    backed_off_m: f64,
    back_off_goal_m: f64,
    outcome: Option<DockOutcome>,
    /// The last frames' estimates (newest last), for the medians close in.
    recent: std::collections::VecDeque<GoalError>,
    /// Consecutive frames with an error beyond the final phase's bounds.
    beyond: u32,
}

impl DockController {
    /// A controller at the start of an approach.
    pub fn new(config: DockControllerConfig) -> Self {
        Self {
            config,
            phase: DockPhase::Search,
            start_s: None,
            last_s: 0.0,
            steps: 0,
            retries: 0,
            searched_rad: 0.0,
            search_sign: 1.0,
            last_seen: None,
            phase_start_s: 0.0,
            settled: 0,
            backed_off_m: 0.0,
            back_off_goal_m: 0.0,
            outcome: None,
            recent: std::collections::VecDeque::new(),
            beyond: 0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &DockControllerConfig {
        &self.config
    }

    /// The current phase.
    pub fn phase(&self) -> DockPhase {
        self.phase
    }

    /// Back-offs so far.
    pub fn retries(&self) -> u32 {
        self.retries
    }

    /// The outcome, once the approach has ended.
    pub fn outcome(&self) -> Option<DockOutcome> {
        self.outcome
    }

    /// One control step at `time_s` with the marker's pose in the robot frame, if seen.
    pub fn step(&mut self, t_robot_marker: Option<&Isometry3<f64>>, time_s: f64) -> DockStep {
        if self.outcome.is_some() {
            return self.done_step();
        }
        let start = *self.start_s.get_or_insert(time_s);
        if !time_s.is_finite() || time_s < self.last_s && self.steps > 0 {
            return self.finish(DockOutcome::GaveUp(DockFailure::InvalidTime));
        }
        let dt_s = if self.steps == 0 { 0.0 } else { (time_s - self.last_s).min(self.config.max_dt_s) };
        if self.steps == 0 {
            self.phase_start_s = time_s;
        }
        self.last_s = time_s;
        self.steps += 1;
        if time_s - start > self.config.max_time_s {
            return self.finish(DockOutcome::GaveUp(DockFailure::Timeout));
        }
        if self.steps > self.config.max_steps {
            return self.finish(DockOutcome::GaveUp(DockFailure::StepLimit));
        }
        let seen = t_robot_marker.and_then(|t| GoalError::from_marker(t, &self.config.t_marker_dock));
        if let Some(e) = seen {
            self.recent.push_back(e);
            while self.recent.len() > self.config.median_frames.max(1) {
                self.recent.pop_front();
            }
            self.last_seen = Some((time_s, e));
            if e.bearing_rad.abs() > 1e-3 {
                self.search_sign = e.bearing_rad.signum();
            }
        }
        let command = match self.phase {
            DockPhase::Search => self.search(seen, dt_s, time_s),
            DockPhase::Align | DockPhase::Approach | DockPhase::Final => self.track(seen, time_s),
            DockPhase::BackOff => self.back_off(seen, dt_s, time_s),
            DockPhase::Done => BodyTwist::default(),
        };
        if let Some(outcome) = self.outcome {
            return DockStep { command: BodyTwist::default(), phase: DockPhase::Done, outcome: Some(outcome) };
        }
        DockStep { command: self.clip(command), phase: self.phase, outcome: None }
    }

    fn done_step(&self) -> DockStep {
        DockStep { command: BodyTwist::default(), phase: DockPhase::Done, outcome: self.outcome }
    }

    fn finish(&mut self, outcome: DockOutcome) -> DockStep {
        self.outcome = Some(outcome);
        self.phase = DockPhase::Done;
        self.done_step()
    }

    fn enter(&mut self, phase: DockPhase, time_s: f64) {
        if phase != self.phase {
            if phase != DockPhase::Final {
                // The estimates before a back-off, search or turn say nothing of the next frames.
                self.recent.clear();
            }
            self.phase = phase;
            self.phase_start_s = time_s;
            self.settled = 0;
            self.beyond = 0;
        }
    }

    fn search(&mut self, seen: Option<GoalError>, dt_s: f64, time_s: f64) -> BodyTwist {
        if let Some(e) = seen {
            self.searched_rad = 0.0;
            self.enter(DockPhase::Align, time_s);
            return self.track(Some(e), time_s);
        }
        self.searched_rad += self.config.search_speed_rad_s.min(self.config.limits.max_wz_rad_s) * dt_s;
        if self.searched_rad >= self.config.search_max_rad {
            self.finish(DockOutcome::GaveUp(DockFailure::MarkerNotSeen));
            return BodyTwist::default();
        }
        BodyTwist { vx_m_s: 0.0, vy_m_s: 0.0, wz_rad_s: self.search_sign * self.config.search_speed_rad_s }
    }

    /// Align, approach and final: the marker is tracked.
    fn track(&mut self, seen: Option<GoalError>, time_s: f64) -> BodyTwist {
        let c = self.config;
        let Some(e) = seen else {
            let Some((seen_s, last)) = self.last_seen else {
                self.enter(DockPhase::Search, time_s);
                return BodyTwist::default();
            };
            if time_s - seen_s < c.lost_after_s {
                return BodyTwist::default();
            }
            if last.to_go_m < c.lost_close_m {
                self.start_back_off(Some(last), time_s);
            } else {
                self.enter(DockPhase::Search, time_s);
            }
            return BodyTwist::default();
        };
        let cone_m = c.cone_slope * e.to_go_m.max(0.0) + c.cone_base_m;
        // Close in, the lateral offset and heading of the last frames' median.
        let close = self.phase == DockPhase::Final || (self.phase == DockPhase::Approach && e.to_go_m < c.final_start_m);
        let e = if close { self.median_error(e) } else { e };
        let beyond = e.lateral_m.abs() > c.final_max_lateral_m || e.heading_rad.abs() > c.final_max_heading_rad;
        self.beyond = if close && beyond { self.beyond + 1 } else { 0 };
        let persistent = self.beyond >= c.abort_frames.max(1);
        // Phase changes.
        match self.phase {
            DockPhase::Align if e.bearing_rad.abs() < c.align_bearing_rad && e.lateral_m.abs() < cone_m => {
                self.enter(DockPhase::Approach, time_s);
            }
            DockPhase::Approach if e.bearing_rad.abs() > 3.0 * c.align_bearing_rad => self.enter(DockPhase::Align, time_s),
            DockPhase::Approach
                if e.to_go_m < c.final_start_m
                    && e.lateral_m.abs() < c.final_max_lateral_m
                    && e.heading_rad.abs() < c.final_max_heading_rad =>
            {
                self.enter(DockPhase::Final, time_s);
            }
            DockPhase::Approach if e.to_go_m < c.final_start_m && persistent => {
                // Too close with an error the final phase cannot fix.
                self.start_back_off(Some(e), time_s);
                return BodyTwist::default();
            }
            DockPhase::Approach if e.to_go_m < c.final_start_m => {
                // Beyond the bounds for a frame or two: correct slowly until it is clear.
                return self.final_step(e);
            }
            DockPhase::Final if persistent || time_s - self.phase_start_s > c.final_timeout_s => {
                self.start_back_off(Some(e), time_s);
                return BodyTwist::default();
            }
            _ => {}
        }
        match self.phase {
            DockPhase::Align => {
                // Turn to face the marker; strafe towards the axis; do not close in.
                let v_lat = -saturate(c.position_gain_1_s * e.lateral_m, c.approach_speed_m_s, 0.0);
                let (vx, vy) = goal_to_robot(e.heading_rad, 0.0, v_lat);
                BodyTwist { vx_m_s: vx, vy_m_s: vy, wz_rad_s: saturate(c.heading_gain_1_s * e.bearing_rad, c.limits.max_wz_rad_s, 0.0) }
            }
            DockPhase::Approach => {
                let v_lat = -saturate(c.position_gain_1_s * e.lateral_m, c.approach_speed_m_s, 0.0);
                let in_cone = (1.0 - e.lateral_m.abs() / cone_m).clamp(0.0, 1.0);
                let v_along = saturate(c.position_gain_1_s * e.to_go_m, c.approach_speed_m_s, c.min_speed_m_s) * in_cone;
                // Heading: keep the marker centred far out, blend to the marker's orientation.
                let w = ((e.to_go_m - c.final_start_m) / 0.3).clamp(0.0, 1.0);
                let target = w * e.bearing_rad + (1.0 - w) * e.heading_rad;
                let (vx, vy) = goal_to_robot(e.heading_rad, v_along, v_lat);
                BodyTwist { vx_m_s: vx, vy_m_s: vy, wz_rad_s: saturate(c.heading_gain_1_s * target, c.limits.max_wz_rad_s, 0.0) }
            }
            _ => self.final_step(e),
        }
    }

    /// `e` with the lateral offset and heading of the median of the recent frames (`e` among them).
    fn median_error(&self, e: GoalError) -> GoalError {
        let median = |f: fn(&GoalError) -> f64| {
            let mut v: Vec<f64> = self.recent.iter().map(f).collect();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied()
        };
        match (median(|g| g.lateral_m), median(|g| g.heading_rad)) {
            (Some(lateral_m), Some(heading_rad)) => GoalError { lateral_m, heading_rad, ..e },
            _ => e,
        }
    }

    fn final_step(&mut self, e: GoalError) -> BodyTwist {
        let c = self.config;
        let within = e.to_go_m.abs() <= c.docked_tolerance_m
            && e.lateral_m.abs() <= c.docked_tolerance_m
            && e.heading_rad.abs() <= c.docked_tolerance_rad;
        if within {
            self.settled += 1;
            if self.settled >= c.settle_frames {
                self.finish(DockOutcome::Docked { error_m: e.position_m(), error_rad: e.heading_rad.abs(), retries: self.retries });
            }
            return BodyTwist::default();
        }
        self.settled = 0;
        let tol = |err: f64, tol: f64, min: f64| if err.abs() <= tol { 0.0 } else { min };
        let v_along =
            saturate(c.position_gain_1_s * e.to_go_m, c.final_speed_m_s, tol(e.to_go_m, c.docked_tolerance_m / 2.0, c.min_speed_m_s));
        let v_lat =
            -saturate(c.position_gain_1_s * e.lateral_m, c.final_speed_m_s, tol(e.lateral_m, c.docked_tolerance_m / 2.0, c.min_speed_m_s));
        let wz = saturate(
            c.heading_gain_1_s * e.heading_rad,
            c.limits.max_wz_rad_s,
            tol(e.heading_rad, c.docked_tolerance_rad / 2.0, c.min_turn_rad_s),
        );
        let (vx, vy) = goal_to_robot(e.heading_rad, v_along, v_lat);
        BodyTwist { vx_m_s: vx, vy_m_s: vy, wz_rad_s: wz }
    }

    fn start_back_off(&mut self, last: Option<GoalError>, time_s: f64) {
        if self.retries >= self.config.max_retries {
            self.finish(DockOutcome::GaveUp(DockFailure::TooManyRetries));
            return;
        }
        self.retries += 1;
        self.backed_off_m = 0.0;
        self.back_off_goal_m = (self.config.standoff_m - last.map_or(0.0, |e| e.to_go_m)).max(0.0);
        self.enter(DockPhase::BackOff, time_s);
    }

    fn back_off(&mut self, seen: Option<GoalError>, dt_s: f64, time_s: f64) -> BodyTwist {
        let c = self.config;
        let speed = c.back_off_speed_m_s.min(c.limits.max_vx_m_s);
        let reached = match seen {
            Some(e) => e.to_go_m >= c.standoff_m,
            None => self.backed_off_m >= self.back_off_goal_m,
        };
        if reached {
            self.enter(if seen.is_some() { DockPhase::Align } else { DockPhase::Search }, time_s);
            return BodyTwist::default();
        }
        self.backed_off_m += speed * dt_s;
        match seen {
            // Straight back along the dock's axis, keeping the marker centred.
            Some(e) => {
                let (vx, vy) = goal_to_robot(e.heading_rad, -speed, 0.0);
                BodyTwist { vx_m_s: vx, vy_m_s: vy, wz_rad_s: saturate(c.heading_gain_1_s * e.bearing_rad, c.limits.max_wz_rad_s, 0.0) }
            }
            None => BodyTwist { vx_m_s: -speed, vy_m_s: 0.0, wz_rad_s: 0.0 },
        }
    }

    /// Scales a command down (keeping its direction) to the robot's limits.
    fn clip(&self, t: BodyTwist) -> BodyTwist {
        let l = self.config.limits;
        let s = [t.vx_m_s.abs() / l.max_vx_m_s, t.vy_m_s.abs() / l.max_vy_m_s, t.wz_rad_s.abs() / l.max_wz_rad_s]
            .into_iter()
            .fold(1.0_f64, f64::max);
        BodyTwist { vx_m_s: t.vx_m_s / s, vy_m_s: t.vy_m_s / s, wz_rad_s: t.wz_rad_s / s }
    }
}

/// `value` limited to ±`max`, and raised to at least `min` in magnitude when non-zero.
fn saturate(value: f64, max: f64, min: f64) -> f64 {
    if value == 0.0 {
        return 0.0;
    }
    value.signum() * value.abs().clamp(min.min(max), max)
}

/// A velocity given along the dock's axis and across it (left), in the robot frame, for a robot
/// that still has to turn `heading_rad` to the docked heading.
fn goal_to_robot(heading_rad: f64, v_along: f64, v_left: f64) -> (f64, f64) {
    let (s, c) = wrap_to_pi(heading_rad).sin_cos();
    (c * v_along - s * v_left, s * v_along + c * v_left)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CameraMount, DockMarker, planar_isometry};
    use omobot_drive::Pose2;

    /// The marker as an ideal camera with the Omobot's field of view would see it, or `None`.
    fn observe(p: &Pose2, marker: &DockMarker) -> Option<Isometry3<f64>> {
        let t_robot_marker = planar_isometry(p).inverse() * marker.t_dock_marker;
        let t_camera_marker = CameraMount::default().t_robot_camera().inverse() * t_robot_marker;
        let m = t_camera_marker.translation.vector;
        let half_fov = omobot_core::OMOBOT_CAMERA_HFOV_RAD / 2.0 - 0.05;
        (m.z > 0.1 && m.x.atan2(m.z).abs() < half_fov).then_some(t_robot_marker)
    }

    /// Runs the controller on a perfect base at 10 Hz; `see` may hide the marker.
    fn run(start: Pose2, config: DockControllerConfig, see: impl Fn(&Pose2, f64) -> bool) -> (DockOutcome, Pose2, Vec<DockPhase>) {
        let marker = DockMarker::default();
        let mut ctl = DockController::new(config);
        let mut pose = start;
        let mut phases = vec![];
        for k in 0..100_000 {
            let t = f64::from(k) * 0.1;
            let obs = observe(&pose, &marker).filter(|_| see(&pose, t));
            let step = ctl.step(obs.as_ref(), t);
            if phases.last() != Some(&step.phase) {
                phases.push(step.phase);
            }
            if let Some(o) = step.outcome {
                return (o, pose, phases);
            }
            let l = config.limits;
            assert!(step.command.vx_m_s.abs() <= l.max_vx_m_s + 1e-12);
            assert!(step.command.vy_m_s.abs() <= l.max_vy_m_s + 1e-12);
            assert!(step.command.wz_rad_s.abs() <= l.max_wz_rad_s + 1e-12);
            pose = pose.integrate(&step.command, 0.1);
        }
        panic!("the controller never ended");
    }

    #[test]
    fn goal_error_is_zero_when_docked_and_signed_off_it() {
        let marker = DockMarker::default();
        let e = GoalError::from_marker(&observe(&Pose2::default(), &marker).unwrap(), &marker.t_marker_dock()).unwrap();
        assert!(e.position_m() < 1e-12 && e.heading_rad.abs() < 1e-12 && e.bearing_rad.abs() < 1e-12);
        // 0.3 m short, 0.05 m left of the axis, turned 0.1 rad left: to go +0.3, lateral +0.05,
        // the turn still to make −0.1.
        let p = Pose2::new(-0.3, 0.05, 0.1);
        let e = GoalError::from_marker(&observe(&p, &marker).unwrap(), &marker.t_marker_dock()).unwrap();
        assert!((e.to_go_m - 0.3).abs() < 1e-12 && (e.lateral_m - 0.05).abs() < 1e-12 && (e.heading_rad + 0.1).abs() < 1e-12);
        assert!(e.bearing_rad < 0.0, "the marker is to the robot's right");
    }

    #[test]
    fn the_docked_pose_comes_from_the_marker() {
        let marker = DockMarker { t_dock_marker: DockMarker::on_wall(0.5, 0.1, 0.2), ..DockMarker::default() };
        let config = DockControllerConfig::default().with_marker(&marker);
        assert_eq!(config.t_marker_dock, marker.t_marker_dock());
        assert_eq!(config.approach_speed_m_s, DockControllerConfig::default().approach_speed_m_s);
    }

    #[test]
    fn docks_from_an_offset_start_through_every_phase() {
        let (outcome, pose, phases) = run(Pose2::new(-1.0, 0.4, -0.6), DockControllerConfig::default(), |_, _| true);
        assert!(matches!(outcome, DockOutcome::Docked { retries: 0, .. }), "{outcome:?} {phases:?}");
        assert!(pose.distance_m(&Pose2::default()) < 0.01 && pose.theta_rad.abs() < 0.02, "{pose:?}");
        assert_eq!(phases[..4], [DockPhase::Align, DockPhase::Approach, DockPhase::Final, DockPhase::Done]);
    }

    #[test]
    fn searches_towards_a_marker_out_of_view() {
        // Facing 80° away from the marker: it is out of the camera's view at the start.
        let (outcome, pose, phases) = run(Pose2::new(-0.8, 0.0, 1.4), DockControllerConfig::default(), |_, _| true);
        assert_eq!(phases[0], DockPhase::Search);
        assert!(matches!(outcome, DockOutcome::Docked { .. }), "{outcome:?}");
        assert!(pose.distance_m(&Pose2::default()) < 0.01);
    }

    #[test]
    fn align_turns_and_strafes_without_closing_in() {
        let marker = DockMarker::default();
        let mut ctl = DockController::new(DockControllerConfig::default());
        // The marker 0.3 rad to the right, the robot 0.2 m left of the axis.
        let p = Pose2::new(-0.8, 0.2, 0.3 - (0.2f64 / 1.158).atan());
        let step = ctl.step(observe(&p, &marker).as_ref(), 0.0);
        assert_eq!(step.phase, DockPhase::Align);
        assert!(step.command.wz_rad_s < 0.0, "turns right to the marker");
        // In the dock frame the motion is to the right and not forward.
        let (s, c) = p.theta_rad.sin_cos();
        let (vx_dock, vy_dock) = (c * step.command.vx_m_s - s * step.command.vy_m_s, s * step.command.vx_m_s + c * step.command.vy_m_s);
        assert!(vy_dock < 0.0 && vx_dock.abs() < 1e-9, "{vx_dock} {vy_dock}");
    }

    #[test]
    fn final_phase_is_slow() {
        let marker = DockMarker::default();
        let config = DockControllerConfig::default();
        let mut ctl = DockController::new(config);
        ctl.phase = DockPhase::Final;
        let step = ctl.step(observe(&Pose2::new(-0.08, 0.0, 0.0), &marker).as_ref(), 0.0);
        assert_eq!(step.phase, DockPhase::Final);
        assert!(step.command.vx_m_s > 0.0 && step.command.vx_m_s <= config.final_speed_m_s + 1e-12);
    }

    #[test]
    fn final_error_beyond_repair_backs_off_and_retries() {
        let marker = DockMarker::default();
        let mut ctl = DockController::new(DockControllerConfig::default());
        ctl.phase = DockPhase::Final;
        let off = observe(&Pose2::new(-0.05, 0.06, 0.0), &marker);
        // Beyond the bounds in `abort_frames` consecutive frames: back off.
        for k in 0..2 {
            let step = ctl.step(off.as_ref(), 0.1 * f64::from(k));
            assert_eq!((step.phase, ctl.retries()), (DockPhase::Final, 0), "frame {k}");
        }
        let step = ctl.step(off.as_ref(), 0.2);
        assert_eq!((step.phase, ctl.retries()), (DockPhase::BackOff, 1));
        let step = ctl.step(off.as_ref(), 0.3);
        assert!(step.command.vx_m_s < 0.0, "backs away from the dock");
    }

    #[test]
    fn regression_one_noisy_frame_close_in_does_not_back_off() {
        // Seed 14, trial 94 (and 29 before the tracking detector): the true pose on the axis, one
        // frame's marker orientation 5° off (its lateral offset with it, through the lever arm)
        // backed off, three times over: the approach gave up 6 cm from the dock.
        let marker = DockMarker::default();
        let mut ctl = DockController::new(DockControllerConfig::default());
        ctl.phase = DockPhase::Final;
        let good = observe(&Pose2::new(-0.08, 0.0, 0.0), &marker);
        // The robot seen 4 cm right and turned 5° (as a mis-oriented marker makes it look).
        let noisy = observe(&Pose2::new(-0.08, 0.04, 0.09), &marker);
        for (k, obs) in [&good, &good, &noisy, &good, &noisy, &good].into_iter().enumerate() {
            let step = ctl.step(obs.as_ref(), 0.1 * k as f64);
            assert_eq!(step.phase, DockPhase::Final, "frame {k}");
            // The median ignores the outliers: no lateral or turning command beyond the minimum.
            assert!(step.command.wz_rad_s.abs() <= 0.03 + 1e-9, "frame {k}: {:?}", step.command);
        }
        assert_eq!(ctl.retries(), 0);
    }

    #[test]
    fn marker_never_seen_gives_up_within_the_search_bound() {
        let config = DockControllerConfig::default();
        let (outcome, _, phases) = run(Pose2::new(-1.0, 0.0, 0.0), config, |_, _| false);
        assert_eq!(outcome, DockOutcome::GaveUp(DockFailure::MarkerNotSeen));
        assert_eq!(phases, [DockPhase::Search, DockPhase::Done]);
        // And within the bound: one search turn at the search speed (+ a step).
        let mut ctl = DockController::new(config);
        let mut t = 0.0;
        while ctl.step(None, t).outcome.is_none() {
            t += 0.1;
        }
        assert!(t <= config.search_max_rad / config.search_speed_rad_s + 0.2, "{t}");
    }

    #[test]
    fn marker_lost_close_in_every_time_gives_up_after_the_retries() {
        let config = DockControllerConfig::default();
        // Hidden whenever the robot is within 0.2 m of the docked pose.
        let (outcome, _, phases) = run(Pose2::new(-0.6, 0.0, 0.0), config, |p, _| p.x_m < -0.2);
        assert_eq!(outcome, DockOutcome::GaveUp(DockFailure::TooManyRetries));
        assert!(phases.contains(&DockPhase::BackOff));
    }

    #[test]
    fn a_marker_lost_once_close_in_is_retried_and_docks() {
        // Hidden for 2 s once the robot gets within 0.2 m, then visible again.
        let (outcome, pose, phases) = run(Pose2::new(-0.6, 0.0, 0.0), DockControllerConfig::default(), |p, t| !(p.x_m > -0.2 && t < 12.0));
        assert!(matches!(outcome, DockOutcome::Docked { retries: 1.., .. }), "{outcome:?} {phases:?}");
        assert!(phases.contains(&DockPhase::BackOff));
        assert!(pose.distance_m(&Pose2::default()) < 0.01);
    }

    #[test]
    fn time_and_step_bounds_end_the_approach() {
        let config = DockControllerConfig { max_time_s: 2.0, ..DockControllerConfig::default() };
        let (outcome, _, _) = run(Pose2::new(-1.2, 0.3, 0.0), config, |_, _| true);
        assert_eq!(outcome, DockOutcome::GaveUp(DockFailure::Timeout));
        let config = DockControllerConfig { max_steps: 5, ..DockControllerConfig::default() };
        let (outcome, _, _) = run(Pose2::new(-1.2, 0.3, 0.0), config, |_, _| true);
        assert_eq!(outcome, DockOutcome::GaveUp(DockFailure::StepLimit));
        let mut ctl = DockController::new(DockControllerConfig::default());
        ctl.step(None, 1.0);
        assert_eq!(ctl.step(None, 0.5).outcome, Some(DockOutcome::GaveUp(DockFailure::InvalidTime)));
        // After the end every step is a stop with the same outcome.
        let step = ctl.step(None, 2.0);
        assert_eq!((step.command, step.phase), (BodyTwist::default(), DockPhase::Done));
    }
}
