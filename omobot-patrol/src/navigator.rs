//! Navigation to a goal, the way Nav2's navigator does it: plan (A* on the inflated map plus the
//! obstacles the LiDAR found during the round), follow (pursuit under the LiDAR safety stop), and
//! recover (the [`Recovery`] ladder) with a bounded number of attempts and a stuck timeout, so a
//! goal that cannot be reached is a typed [`NavOutcome`], never a hang. With the robot's
//! footprint, a goal it turns at is moved to the nearest spot where the footprint can turn a
//! full circle, and a command whose turn the safety stop refuses is driven without the turn.

use omobot_drive::{BodyTwist, Pose2};

use crate::backend::{BackendError, RobotBackend};
use crate::config::{CostmapConfig, MissionConfig, NavigatorConfig};
use crate::costmap::Costmap;
use crate::follower::{FollowCommand, FollowerConfig, PathFollower};
use crate::map::{Cell, OccupancyGrid};
use crate::planner::{PlanError, PlannerConfig, plan, turning_spot};
use crate::recovery::Recovery;
use crate::robot::Robot;
use crate::round_log::RoundLog;
use crate::safety::{SafetyConfig, SafetyVerdict, check};

/// Why a goal could not be reached.
#[derive(Debug, thiserror::Error)]
pub(crate) enum Unreachable {
    /// The planner found no path (or the goal is in an obstacle, or the start still is after
    /// backing off).
    #[error(transparent)]
    NoPath(PlanError),
    /// Following failed after every recovery.
    #[error("gave up after {recoveries} recoveries (blocked, stuck or off the path)")]
    GaveUp {
        /// Recoveries tried.
        recoveries: usize,
    },
}

/// How a navigation ended.
#[derive(Debug)]
pub(crate) enum NavOutcome {
    /// At the goal (and facing its heading when asked).
    Arrived,
    /// The goal could not be reached.
    Unreachable(Unreachable),
    /// The battery went low on the way (only when watching it).
    BatteryLow,
}

/// The round's planning layers: the robot's map, the obstacles the LiDAR added to it, and the
/// costmap of both.
struct ObstacleLayer {
    map: OccupancyGrid,
    /// The costmap of `map` alone (what a reset returns to).
    base: Costmap,
    dynamic: OccupancyGrid,
    costmap: Costmap,
    bands: CostmapConfig,
    /// Whether `dynamic` holds cells the map does not.
    learned: bool,
}

impl ObstacleLayer {
    fn rebuild(&mut self) {
        self.costmap = Costmap::from_config(&self.dynamic, &self.bands);
    }
}

/// Plans, follows and recovers.
pub(crate) struct Navigator {
    layer: ObstacleLayer,
    config: NavigatorConfig,
    planner: PlannerConfig,
    follower: FollowerConfig,
    safety: SafetyConfig,
}

impl Navigator {
    /// A navigator on `map`, whose costmap (`Costmap::from_config` of `config.costmap`)
    /// `map_costmap` is.
    pub(crate) fn new(map: OccupancyGrid, map_costmap: Costmap, config: &MissionConfig) -> Self {
        let base = map_costmap;
        Self {
            layer: ObstacleLayer { dynamic: map.clone(), map, costmap: base.clone(), base, bands: config.costmap, learned: false },
            config: config.navigator,
            planner: config.planner,
            follower: config.follower,
            safety: config.safety,
        }
    }

    /// The robot's map.
    pub(crate) fn map(&self) -> &OccupancyGrid {
        &self.layer.map
    }

    /// Forgets the obstacles learnt in the last round.
    pub(crate) fn reset(&mut self) {
        self.layer.dynamic = self.layer.map.clone();
        self.layer.costmap = self.layer.base.clone();
        self.layer.learned = false;
    }

    /// Adds the scan's nearby returns that the map does not explain to the round's obstacle layer.
    fn learn_obstacles<B: RobotBackend>(&mut self, robot: &Robot<B>, log: &mut RoundLog) {
        let Some(scan) = robot.last_scan() else { return };
        let pose = robot.pose();
        let (s, c) = pose.theta_rad.sin_cos();
        let (ox, oy) = self.safety.lidar_offset_m;
        let mut added = 0;
        for (k, &r) in scan.ranges_m.iter().enumerate() {
            if !(r.is_finite() && r >= scan.range_min_m && r < self.config.obstacle_range_m) {
                continue;
            }
            let a = scan.angle_min_rad + k as f64 * scan.angle_increment_rad;
            let (x, y) = (ox + r * a.cos(), oy + r * a.sin());
            let (mx, my) = (pose.x_m + c * x - s * y, pose.y_m + s * x + c * y);
            if robot.map_field().distance_at(mx, my) > self.config.obstacle_map_distance_m
                && let Some((i, j)) = self.layer.dynamic.cell_of(mx, my)
                && self.layer.dynamic.get(i, j) != Cell::Occupied
            {
                self.layer.dynamic.set(i, j, Cell::Occupied);
                added += 1;
            }
        }
        if added > 0 {
            self.layer.learned = true;
            self.layer.rebuild();
            log.event(robot.time_s(), format!("{added} obstacle cells from the LiDAR added to the map"));
        }
    }

    /// Plans and drives to a goal position (then turns to its heading when `face` is set); with
    /// `battery_floor_v`, gives up as soon as the filtered voltage drops below it.
    pub(crate) fn go_to<B: RobotBackend>(
        &mut self,
        robot: &mut Robot<B>,
        log: &mut RoundLog,
        goal: Pose2,
        face: bool,
        battery_floor_v: Option<f64>,
    ) -> Result<NavOutcome, BackendError> {
        let mut recoveries = 0usize;
        let mut cleared = false;
        let mut goal = goal;
        if face
            && self.layer.costmap.footprint().is_some()
            && let Some(spot) = turning_spot(&self.layer.base, (goal.x_m, goal.y_m), self.planner.snap_radius_m)
            && spot != (goal.x_m, goal.y_m)
        {
            log.event(
                robot.time_s(),
                format!(
                    "goal ({:.2}, {:.2}) moved {:.2} m to ({:.2}, {:.2}), where the footprint can turn",
                    goal.x_m,
                    goal.y_m,
                    (spot.0 - goal.x_m).hypot(spot.1 - goal.y_m),
                    spot.0,
                    spot.1
                ),
            );
            (goal.x_m, goal.y_m) = spot;
        }
        'replan: loop {
            let pose = robot.pose();
            let path = match plan(&self.layer.costmap, (pose.x_m, pose.y_m), (goal.x_m, goal.y_m), &self.planner) {
                Ok(p) => p,
                Err(PlanError::Unreachable) if !cleared && self.layer.learned => {
                    // Nav2's "clear costmap" recovery: obstacles learnt earlier (a person who has
                    // since moved, a corrupted turn) may be what closes the way; forget them once.
                    cleared = true;
                    self.reset();
                    log.event(robot.time_s(), "no path with the obstacles learnt this round: cleared them, replanning".to_string());
                    continue 'replan;
                }
                Err(e @ (PlanError::Unreachable | PlanError::BadGoal { .. })) => {
                    return Ok(NavOutcome::Unreachable(Unreachable::NoPath(e)));
                }
                Err(e @ PlanError::BadStart { .. }) => {
                    if recoveries >= self.config.max_recoveries {
                        return Ok(NavOutcome::Unreachable(Unreachable::NoPath(e)));
                    }
                    recoveries += 1;
                    log.event(robot.time_s(), format!("{e}; backing off the wall"));
                    let away = robot.escape_direction();
                    robot.nudge(self.config.back_off_m * away.cos(), self.config.back_off_m * away.sin(), log)?;
                    continue 'replan;
                }
            };
            let mut follower = PathFollower::new(path, self.follower);
            let mut blocked_since: Option<f64> = None;
            let mut best_dist = follower.distance_to_goal_m(&robot.pose());
            let mut progress_t = robot.time_s();
            loop {
                if battery_floor_v.is_some_and(|v| robot.battery_below(v)) {
                    return Ok(NavOutcome::BatteryLow);
                }
                let t = robot.time_s();
                let twist = match follower.command(&robot.pose()) {
                    FollowCommand::Arrived => break 'replan,
                    FollowCommand::Drive(tw) => tw,
                };
                // No fresh scan (a LiDAR dropout): stand still as if blocked until it is back.
                let mut twist = twist;
                let mut verdict =
                    robot.last_scan().map_or(SafetyVerdict::Blocked { range_m: 0.0, bearing_rad: 0.0 }, |s| check(s, &twist, &self.safety));
                // A turn the footprint's corners cannot make here: translate without it.
                if verdict != SafetyVerdict::Clear
                    && twist.wz_rad_s != 0.0
                    && let Some(s) = robot.last_scan()
                {
                    let straight = BodyTwist { wz_rad_s: 0.0, ..twist };
                    if check(s, &straight, &self.safety) == SafetyVerdict::Clear {
                        (twist, verdict) = (straight, SafetyVerdict::Clear);
                    }
                }
                let safe = match verdict {
                    SafetyVerdict::Clear => {
                        blocked_since = None;
                        twist
                    }
                    SafetyVerdict::Blocked { .. } => {
                        blocked_since.get_or_insert(t);
                        // Do not translate into the obstacle.
                        BodyTwist { vx_m_s: 0.0, vy_m_s: 0.0, wz_rad_s: 0.0 }
                    }
                };
                robot.tick(&safe, log)?;
                let dist = follower.distance_to_goal_m(&robot.pose());
                if dist < best_dist - self.config.progress_m {
                    best_dist = dist;
                    progress_t = t;
                }
                let blocked_long = blocked_since.is_some_and(|b| t - b > self.config.blocked_timeout_s);
                let stuck = t - progress_t > self.config.stuck_timeout_s;
                let off_path = follower.cross_track_m(&robot.pose()) > self.config.off_path_m;
                if blocked_long || stuck || off_path {
                    if recoveries >= self.config.max_recoveries {
                        return Ok(NavOutcome::Unreachable(Unreachable::GaveUp { recoveries }));
                    }
                    recoveries += 1;
                    self.recover(robot, log, Recovery::for_attempt(recoveries), &verdict)?;
                    continue 'replan;
                }
            }
        }
        if face {
            robot.turn_to(goal.theta_rad, log)?;
        }
        Ok(NavOutcome::Arrived)
    }

    /// Runs one rung of the recovery ladder.
    fn recover<B: RobotBackend>(
        &mut self,
        robot: &mut Robot<B>,
        log: &mut RoundLog,
        recovery: Recovery,
        verdict: &SafetyVerdict,
    ) -> Result<(), BackendError> {
        self.learn_obstacles(robot, log);
        log.event(robot.time_s(), recovery.describe().to_string());
        match recovery {
            Recovery::Replan => {}
            Recovery::Rotate => {
                let target = robot.pose().theta_rad + self.config.rotate_rad;
                robot.turn_to(target, log)?;
                self.learn_obstacles(robot, log);
            }
            Recovery::BackUp => {
                let away = match verdict {
                    SafetyVerdict::Blocked { bearing_rad, .. } => omobot_core::wrap_to_pi(bearing_rad + std::f64::consts::PI),
                    SafetyVerdict::Clear => robot.escape_direction(),
                };
                robot.nudge(self.config.back_up_m * away.cos(), self.config.back_up_m * away.sin(), log)?;
                self.learn_obstacles(robot, log);
            }
        }
        Ok(())
    }
}
