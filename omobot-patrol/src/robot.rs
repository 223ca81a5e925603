//! The robot as the mission drives it: the backend, the pose estimate (wheel odometry corrected
//! by scan matching against the map), the latest LiDAR scan and the filtered battery voltage; one
//! control tick, and the short motions built on it (stand still, turn in place, nudge).

use omobot_core::{LaserScan, scan_is_plausible, wrap_to_pi};
use omobot_drive::{BodyTwist, Pose2};

use crate::backend::{BackendError, Frame, RobotBackend};
use crate::config::{ControlConfig, MissionConfig, MotionConfig};
use crate::costmap::Costmap;
use crate::follower::turn_toward;
use crate::localize::{MatcherConfig, ScanMatcher};
use crate::round_log::RoundLog;
use crate::safety::{SafetyConfig, SafetyVerdict, check, check_docking};

/// A turn whose neighbouring returns jump by more than this (median) is corrupted data, metres.
const MAX_MEDIAN_JUMP_M: f64 = 0.5;

/// Backend, estimate and sensors.
pub(crate) struct Robot<B> {
    backend: B,
    pose: Pose2,
    last_scan: Option<LaserScan>,
    last_scan_s: f64,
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
            last_scan_s: f64::NEG_INFINITY,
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

    /// The backend, mutably (the simulator's ground truth, e.g. a rescue).
    pub(crate) fn backend_mut(&mut self) -> &mut B {
        &mut self.backend
    }

    /// Sets the pose estimate (the robot was put somewhere known, e.g. back on its dock).
    pub(crate) fn set_pose(&mut self, pose: Pose2) {
        self.pose = pose;
    }

    pub(crate) fn backend(&self) -> &B {
        &self.backend
    }

    pub(crate) fn pose(&self) -> Pose2 {
        self.pose
    }

    pub(crate) fn last_scan(&self) -> Option<&LaserScan> {
        // A scan older than three periods (a LiDAR dropout) no longer says what is around.
        let fresh = self.backend.time_s() - self.last_scan_s <= 3.0 * self.control.scan_period_s + 1e-9;
        self.last_scan.as_ref().filter(|_| fresh)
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
        let dt_s = self.control.dt_s;
        let odom = self.backend.step(twist, dt_s)?;
        // The path length the wheels measured (a body-frame arc: |v|·dt), not the estimate's move.
        let travelled_m = odom.vx_m_s.hypot(odom.vy_m_s) * dt_s;
        self.pose = self.pose.integrate(&odom, dt_s);
        let t = self.backend.time_s();
        if t >= self.next_scan_s {
            self.next_scan_s = t + self.control.scan_period_s;
            if let Some(s) = self.backend.scan()? {
                if scan_is_plausible(&s, MAX_MEDIAN_JUMP_M) {
                    self.last_scan = Some(s);
                    self.last_scan_s = t;
                } else {
                    log.event(t, "LiDAR turn rejected: its ranges are not those of a real turn (corrupted data)".to_string());
                }
            }
        }
        if t >= self.next_localize_s {
            self.next_localize_s = t + self.control.localize_period_s;
            if let Some(s) = self.last_scan()
                && let Some(p) = self.matcher.correct(&self.map_field, s, &self.pose)
            {
                self.pose = p;
            }
            let v = self.backend.battery_voltage_v()?;
            let w = self.control.voltage_filter_weight;
            self.voltage_v = if self.voltage_v.is_finite() && v.is_finite() { (1.0 - w) * self.voltage_v + w * v } else { v };
        }
        self.backend.localised(&self.pose);
        log.moved(t, travelled_m, &self.pose);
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

    /// Turns in place to a heading (bounded time), then settles. With a footprint body the
    /// safety stop checks the turn (a square's corners sweep its circumscribed circle): a turn it
    /// refuses ends here, and without a fresh scan the robot waits instead of turning blind.
    pub(crate) fn turn_to(&mut self, theta_rad: f64, log: &mut RoundLog) -> Result<(), BackendError> {
        let limit = self.backend.time_s() + self.motion.turn_timeout_s;
        while self.backend.time_s() < limit {
            let Some(t) = turn_toward(&self.pose, theta_rad, self.max_wz_rad_s, self.motion.turn_tolerance_rad) else { break };
            if self.safety.footprint.is_some() {
                match self.last_scan().map(|s| check(s, &t, &self.safety)) {
                    None => {
                        self.tick(&BodyTwist::default(), log)?;
                        continue;
                    }
                    Some(SafetyVerdict::Blocked { range_m, bearing_rad }) => {
                        log.event(
                            self.time_s(),
                            format!(
                                "turn stopped: the footprint would hit a return {range_m:.2} m away at {:.0}°",
                                bearing_rad.to_degrees()
                            ),
                        );
                        break;
                    }
                    Some(SafetyVerdict::Clear) => {}
                }
            }
            self.tick(&t, log)?;
        }
        self.settle(self.motion.settle_s, log)
    }

    /// Whether the robot may drive `twist` now: its last scan shows the way clear. Without a
    /// fresh scan (a LiDAR dropout) the robot does not move blind.
    pub(crate) fn may_drive(&self, twist: &BodyTwist) -> bool {
        self.last_scan().is_some_and(|s| check(s, twist, &self.safety) == SafetyVerdict::Clear)
    }

    /// [`Robot::may_drive`] while driving onto the dock at `dock` (`T_map_dock`, the docked
    /// pose): the returns of the dock itself, placed from the pose estimate, do not stop it
    /// ([`check_docking`]).
    pub(crate) fn may_drive_docking(&self, twist: &BodyTwist, dock: &Pose2) -> bool {
        self.last_scan().is_some_and(|s| check_docking(s, twist, &self.safety, &self.pose, dock) == SafetyVerdict::Clear)
    }

    /// The control period, seconds.
    pub(crate) fn dt_s(&self) -> f64 {
        self.control.dt_s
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
            if !self.may_drive(&twist) {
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
        let Some(s) = self.last_scan() else { return std::f64::consts::PI };
        let mut best = (f64::INFINITY, 0.0);
        for (k, &r) in s.ranges_m.iter().enumerate() {
            if r.is_finite() && r >= s.range_min_m && r < best.0 {
                best = (r, s.angle_min_rad + k as f64 * s.angle_increment_rad);
            }
        }
        wrap_to_pi(best.1 + std::f64::consts::PI)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::images::ImageBank;
    use crate::report::RoundOutcome;
    use crate::sim::{SimBackend, SimConfig};
    use crate::world::World;

    /// The simulator, recording the estimates the mission reports after its control steps.
    struct Recording {
        sim: SimBackend,
        estimates: Vec<Pose2>,
    }

    impl RobotBackend for Recording {
        fn step(&mut self, twist: &BodyTwist, dt_s: f64) -> Result<BodyTwist, BackendError> {
            self.sim.step(twist, dt_s)
        }
        fn scan(&mut self) -> Result<Option<LaserScan>, BackendError> {
            self.sim.scan()
        }
        fn battery_voltage_v(&mut self) -> Result<f64, BackendError> {
            self.sim.battery_voltage_v()
        }
        fn capture(&mut self) -> Result<Option<Frame>, BackendError> {
            self.sim.capture()
        }
        fn on_dock(&self) -> bool {
            self.sim.on_dock()
        }
        fn time_s(&self) -> f64 {
            self.sim.time_s()
        }
        fn localised(&mut self, t_map_robot: &Pose2) {
            self.estimates.push(*t_map_robot);
        }
    }

    #[test]
    fn every_tick_reports_the_estimate_through_the_round_control() {
        let world = World { people: Vec::new(), ..World::builtin_home() };
        let config = MissionConfig::default();
        let start = world.landmarks.dock.unwrap().pose();
        let sim = SimBackend::new(world.clone(), ImageBank::from_labelled(Vec::new()), SimConfig::omobot(2, start, 0.9).unwrap()).unwrap();
        let field = Costmap::new(&world.map, config.costmap.lethal_m, config.costmap.inflation_m, config.costmap.falloff_m);
        // 10 cm off: scan matching corrects the estimate, so it is not the odometry alone.
        let off = Pose2::new(start.x_m + 0.1, start.y_m, start.theta_rad);
        let backend = crate::round_control::Controlled::new(Recording { sim, estimates: Vec::new() });
        let mut robot = Robot::new(backend, off, field, &config);
        let mut log = RoundLog::new(1, 0.0, f64::NAN, 1.0);
        let mut expected = Vec::new();
        for _ in 0..100 {
            robot.tick(&BodyTwist::default(), &mut log).unwrap();
            expected.push(robot.pose());
        }
        assert_eq!(robot.backend().inner().estimates, expected);
        assert!(expected.last().unwrap().distance_m(&off) > 0.02, "corrected: {:?}", expected.last());
    }

    #[test]
    fn distance_is_the_odometry_not_the_localisation_corrections() {
        // Regression (#13): `patrol --start-soc 0` reported 58 m driven while the robot stood
        // charging: the distance summed the estimate's moves, scan-matching corrections included.
        let world = World { people: Vec::new(), ..World::builtin_home() };
        let config = MissionConfig::default();
        let start = world.landmarks.dock.unwrap().pose();
        let backend =
            SimBackend::new(world.clone(), ImageBank::from_labelled(Vec::new()), SimConfig::omobot(3, start, 0.0).unwrap()).unwrap();
        let field = Costmap::new(&world.map, config.costmap.lethal_m, config.costmap.inflation_m, config.costmap.falloff_m);
        // Start the estimate 10 cm off, so scan matching has something to correct.
        let mut robot = Robot::new(backend, Pose2::new(start.x_m + 0.1, start.y_m, start.theta_rad), field, &config);
        let mut log = RoundLog::new(1, 0.0, f64::NAN, 1.0);
        let (mut estimate_moves_m, mut last) = (0.0, robot.pose());
        for _ in 0..(600.0 / config.control.dt_s) as usize {
            robot.tick(&BodyTwist::default(), &mut log).unwrap();
            estimate_moves_m += last.distance_m(&robot.pose());
            last = robot.pose();
        }
        let report = log.finish(RoundOutcome::PersonNotFound, robot.time_s(), f64::NAN, None);
        assert!(estimate_moves_m > 0.05, "the estimate was corrected ({estimate_moves_m} m)");
        assert!(report.distance_m < 0.01, "standing still for 10 min drove {} m", report.distance_m);
        // Driving does count: 2 s at 0.1 m/s forward is about 0.2 m of odometry.
        let mut log = RoundLog::new(2, robot.time_s(), f64::NAN, 1.0);
        for _ in 0..(2.0 / config.control.dt_s) as usize {
            robot.tick(&BodyTwist { vx_m_s: 0.1, vy_m_s: 0.0, wz_rad_s: 0.0 }, &mut log).unwrap();
        }
        let driven = log.finish(RoundOutcome::PersonNotFound, robot.time_s(), f64::NAN, None).distance_m;
        assert!((0.1..0.3).contains(&driven), "{driven} m");
    }
}
