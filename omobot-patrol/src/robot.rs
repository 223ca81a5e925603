//! The robot as the mission drives it: the backend, the pose estimate (wheel odometry corrected
//! by scan matching against the map), the latest LiDAR scan and the filtered battery voltage; one
//! control tick, and the short motions built on it (stand still, turn in place, nudge).

use omobot_core::{LaserScan, wrap_to_pi};
use omobot_drive::{BodyTwist, Pose2};

use crate::backend::{BackendError, Frame, RobotBackend};
use crate::config::{ControlConfig, MissionConfig, MotionConfig};
use crate::costmap::Costmap;
use crate::follower::turn_toward;
use crate::localize::{MatcherConfig, ScanMatcher};
use crate::round_log::RoundLog;
use crate::safety::{SafetyConfig, SafetyVerdict, check};

/// Backend, estimate and sensors.
pub(crate) struct Robot<B> {
    backend: B,
    pose: Pose2,
    last_scan: Option<LaserScan>,
    next_scan_s: f64,
    next_localize_s: f64,
    voltage_v: f64,
    matcher: ScanMatcher,
    /// The map's distance field (no obstacles learnt in the round): what scans are matched to.
    map_field: Costmap,
    control: ControlConfig,
    motion: MotionConfig,
    safety: SafetyConfig,
    max_wz_rad_s: f64,
}

impl<B: RobotBackend> Robot<B> {
    /// A robot known to start at `start` (`T_map_robot`), localising against `map_field`.
    pub(crate) fn new(backend: B, start: Pose2, map_field: Costmap, config: &MissionConfig) -> Self {
        let matcher = ScanMatcher::new(MatcherConfig { lidar_offset_m: config.safety.lidar_offset_m, ..MatcherConfig::default() });
        Self {
            backend,
            pose: start,
            last_scan: None,
            next_scan_s: 0.0,
            next_localize_s: 0.0,
            voltage_v: f64::NAN,
            matcher,
            map_field,
            control: config.control,
            motion: config.motion,
            safety: config.safety,
            max_wz_rad_s: config.follower.max_wz_rad_s,
        }
    }

    pub(crate) fn backend(&self) -> &B {
        &self.backend
    }

    pub(crate) fn pose(&self) -> Pose2 {
        self.pose
    }

    pub(crate) fn last_scan(&self) -> Option<&LaserScan> {
        self.last_scan.as_ref()
    }

    /// The filtered battery voltage (NaN before the first reading), volts.
    pub(crate) fn voltage_v(&self) -> f64 {
        self.voltage_v
    }

    pub(crate) fn time_s(&self) -> f64 {
        self.backend.time_s()
    }

    pub(crate) fn map_field(&self) -> &Costmap {
        &self.map_field
    }

    /// Whether the filtered voltage is known and below `threshold_v`.
    pub(crate) fn battery_below(&self, threshold_v: f64) -> bool {
        self.voltage_v.is_finite() && self.voltage_v < threshold_v
    }

    /// A camera frame, if the camera has one.
    pub(crate) fn capture(&mut self) -> Result<Option<Frame>, BackendError> {
        self.backend.capture()
    }

    /// One control period: command, odometry, LiDAR, localisation, battery.
    pub(crate) fn tick(&mut self, twist: &BodyTwist, log: &mut RoundLog) -> Result<(), BackendError> {
        let before = self.pose;
        let dt_s = self.control.dt_s;
        let odom = self.backend.step(twist, dt_s)?;
        self.pose = self.pose.integrate(&odom, dt_s);
        let t = self.backend.time_s();
        if t >= self.next_scan_s {
            self.next_scan_s = t + self.control.scan_period_s;
            if let Some(s) = self.backend.scan()? {
                self.last_scan = Some(s);
            }
        }
        if t >= self.next_localize_s {
            self.next_localize_s = t + self.control.localize_period_s;
            if let Some(s) = &self.last_scan
                && let Some(p) = self.matcher.correct(&self.map_field, s, &self.pose)
            {
                self.pose = p;
            }
            let v = self.backend.battery_voltage_v()?;
            let w = self.control.voltage_filter_weight;
            self.voltage_v = if self.voltage_v.is_finite() && v.is_finite() { (1.0 - w) * self.voltage_v + w * v } else { v };
        }
        log.moved(t, &before, &self.pose);
        Ok(())
    }

    /// Stands still for `seconds` (charging when docked).
    pub(crate) fn settle(&mut self, seconds: f64, log: &mut RoundLog) -> Result<(), BackendError> {
        let steps = (seconds / self.control.dt_s).ceil() as usize;
        for _ in 0..steps {
            self.tick(&BodyTwist::default(), log)?;
        }
        Ok(())
    }

    /// Turns in place to a heading (bounded time), then settles.
    pub(crate) fn turn_to(&mut self, theta_rad: f64, log: &mut RoundLog) -> Result<(), BackendError> {
        let limit = self.backend.time_s() + self.motion.turn_timeout_s;
        while self.backend.time_s() < limit {
            match turn_toward(&self.pose, theta_rad, self.max_wz_rad_s, self.motion.turn_tolerance_rad) {
                Some(t) => self.tick(&t, log)?,
                None => break,
            }
        }
        self.settle(self.motion.settle_s, log)
    }

    /// Drives a short straight move in the robot frame while the safety stop allows it; `false`
    /// when the safety stop cut it short.
    pub(crate) fn nudge(&mut self, dx_m: f64, dy_m: f64, log: &mut RoundLog) -> Result<bool, BackendError> {
        let d = dx_m.hypot(dy_m);
        if d < 1e-6 {
            return Ok(true);
        }
        let speed = self.motion.nudge_speed_m_s;
        let twist = BodyTwist { vx_m_s: speed * dx_m / d, vy_m_s: speed * dy_m / d, wz_rad_s: 0.0 };
        let start = self.pose;
        let limit = self.backend.time_s() + d / speed * self.motion.nudge_timeout_factor + self.motion.nudge_timeout_extra_s;
        while self.pose.distance_m(&start) < d && self.backend.time_s() < limit {
            if let Some(s) = &self.last_scan
                && check(s, &twist, &self.safety) != SafetyVerdict::Clear
            {
                self.settle(self.motion.settle_s, log)?;
                return Ok(false);
            }
            self.tick(&twist, log)?;
        }
        self.settle(self.motion.settle_s, log)?;
        Ok(true)
    }

    /// The direction (robot frame) away from the nearest scan return (backwards without a scan).
    pub(crate) fn escape_direction(&self) -> f64 {
        let Some(s) = &self.last_scan else { return std::f64::consts::PI };
        let mut best = (f64::INFINITY, 0.0);
        for (k, &r) in s.ranges_m.iter().enumerate() {
            if r.is_finite() && r >= s.range_min_m && r < best.0 {
                best = (r, s.angle_min_rad + k as f64 * s.angle_increment_rad);
            }
        }
        wrap_to_pi(best.1 + std::f64::consts::PI)
    }
}
