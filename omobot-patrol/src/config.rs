//! Every tuning number of the mission, grouped by the part that uses it, with units in the names.
//! The robot's geometry and speed limits come from [`omobot_drive::RobotConfig`] (its
//! `omobot.yaml`); [`MissionConfig::default`] is [`MissionConfig::for_robot`] of the Omobot robot.

use std::path::PathBuf;

use omobot_drive::RobotConfig;

use crate::follower::FollowerConfig;
use crate::footprint::Footprint;
use crate::landmarks::BatteryThresholds;
use crate::planner::PlannerConfig;
use crate::safety::SafetyConfig;

/// The control loop: periods of the tick, the LiDAR and the localisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlConfig {
    /// Control period, seconds.
    pub dt_s: f64,
    /// LiDAR period, seconds.
    pub scan_period_s: f64,
    /// Scan-matching (and battery reading) period, seconds.
    pub localize_period_s: f64,
    /// Weight of a new battery reading in the voltage's exponential filter, 0..1.
    pub voltage_filter_weight: f64,
    /// The round's estimated trajectory is sampled this often, seconds.
    pub trajectory_period_s: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self { dt_s: 0.05, scan_period_s: 0.2, localize_period_s: 0.5, voltage_filter_weight: 0.2, trajectory_period_s: 0.5 }
    }
}

/// Short moves: turning in place and straight nudges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionConfig {
    /// Heading error at which a turn in place is done, radians.
    pub turn_tolerance_rad: f64,
    /// Longest turn in place, seconds.
    pub turn_timeout_s: f64,
    /// Speed of a straight nudge, m/s.
    pub nudge_speed_m_s: f64,
    /// A nudge gives up after this many times its nominal duration …
    pub nudge_timeout_factor: f64,
    /// … plus this, seconds.
    pub nudge_timeout_extra_s: f64,
    /// Standing still after a turn or a nudge, seconds.
    pub settle_s: f64,
}

impl Default for MotionConfig {
    fn default() -> Self {
        Self {
            turn_tolerance_rad: 0.06,
            turn_timeout_s: 20.0,
            nudge_speed_m_s: 0.08,
            nudge_timeout_factor: 2.5,
            nudge_timeout_extra_s: 2.0,
            settle_s: 0.2,
        }
    }
}

/// The planning costmap's bands (see [`crate::Costmap`]): the robot's footprint polygon
/// (costmap_2d's inscribed/circumscribed split, a hard padding and a soft clearance), or, with
/// `footprint: None`, the disc of the body radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostmapConfig {
    /// Disc mode: lethal distance from obstacles, the robot radius plus 1 mm, metres.
    pub lethal_m: f64,
    /// Disc mode: robot radius + clearance, the costly band, metres.
    pub inflation_m: f64,
    /// Path cost fall-off beyond the inflation, metres.
    pub falloff_m: f64,
    /// The footprint planned with (`None`: the disc of `lethal_m`).
    pub footprint: Option<Footprint>,
    /// Footprint mode: hard margin kept around the polygon (costmap_2d's `footprint_padding`), metres.
    pub footprint_padding_m: f64,
    /// Footprint mode: the soft clearance around the polygon (omobot.yaml's
    /// `robot_collision_clearance`), metres.
    pub clearance_m: f64,
}

impl CostmapConfig {
    /// The bands of the Omobot robot: its move_base footprint ([`Footprint::omobot`], 0.30 m
    /// square) with a 1 cm padding and the robot's collision clearance as the soft band; the disc
    /// fields keep [`CostmapConfig::for_robot_disc`]'s values.
    pub fn for_robot(robot: &RobotConfig) -> Self {
        Self { footprint: Some(Footprint::omobot()), ..Self::for_robot_disc(robot) }
    }

    /// The disc bands of a robot: lethal at its body radius (+1 mm), costly to radius + clearance.
    pub fn for_robot_disc(robot: &RobotConfig) -> Self {
        Self {
            lethal_m: robot.body_radius_m + 0.001,
            inflation_m: robot.body_radius_m + robot.collision_clearance_m,
            falloff_m: 0.35,
            footprint: None,
            footprint_padding_m: 0.01,
            clearance_m: robot.collision_clearance_m,
        }
    }
}

impl Default for CostmapConfig {
    fn default() -> Self {
        Self::for_robot(&RobotConfig::default())
    }
}

/// The navigator: when to recover, how far each recovery moves, and what the LiDAR adds to the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavigatorConfig {
    /// Blocked this long → recovery, seconds.
    pub blocked_timeout_s: f64,
    /// No progress this long → recovery, seconds.
    pub stuck_timeout_s: f64,
    /// Getting this much closer to the goal counts as progress, metres.
    pub progress_m: f64,
    /// Farther than this from the path → recovery, metres.
    pub off_path_m: f64,
    /// Recovery attempts per goal before it is unreachable.
    pub max_recoveries: usize,
    /// Distance moved away from the wall when the start is in collision, metres.
    pub back_off_m: f64,
    /// Turn of the rotate recovery, radians.
    pub rotate_rad: f64,
    /// Distance of the back-up recovery, metres.
    pub back_up_m: f64,
    /// Scan returns nearer than this may become obstacles of the round, metres.
    pub obstacle_range_m: f64,
    /// … when they are at least this far from the map's obstacles, metres.
    pub obstacle_map_distance_m: f64,
}

impl Default for NavigatorConfig {
    fn default() -> Self {
        Self {
            blocked_timeout_s: 3.0,
            stuck_timeout_s: 45.0,
            progress_m: 0.1,
            off_path_m: 0.6,
            max_recoveries: 3,
            back_off_m: 0.15,
            rotate_rad: std::f64::consts::FRAC_PI_2,
            back_up_m: 0.2,
            obstacle_range_m: 1.5,
            obstacle_map_distance_m: 0.1,
        }
    }
}

/// Looking for the person at a landmark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchConfig {
    /// Heading step while turning a full circle, radians.
    pub step_rad: f64,
}

impl Default for SearchConfig {
    fn default() -> Self {
        Self { step_rad: 0.6 }
    }
}

/// Confirming a sighting from more viewpoints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConfirmConfig {
    /// Sideways offset of the second viewpoint, metres.
    pub second_view_offset_m: f64,
    /// Agreeing views that decide (a fall is raised only when this many views say so).
    pub votes_needed: usize,
}

impl Default for ConfirmConfig {
    fn default() -> Self {
        Self { second_view_offset_m: 0.3, votes_needed: 2 }
    }
}

/// Docking and charging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DockConfig {
    /// Battery thresholds.
    pub battery: BatteryThresholds,
    /// Give up charging after this long, seconds.
    pub max_charge_s: f64,
    /// The voltage is checked this often while charging, seconds.
    pub charge_check_s: f64,
}

impl Default for DockConfig {
    fn default() -> Self {
        Self { battery: BatteryThresholds::default(), max_charge_s: 4.0 * 3600.0, charge_check_s: 5.0 }
    }
}

/// Mission settings.
#[derive(Debug, Clone)]
pub struct MissionConfig {
    /// The control loop.
    pub control: ControlConfig,
    /// Turns and nudges.
    pub motion: MotionConfig,
    /// Costmap bands.
    pub costmap: CostmapConfig,
    /// Path following.
    pub follower: FollowerConfig,
    /// Safety stop.
    pub safety: SafetyConfig,
    /// Planner.
    pub planner: PlannerConfig,
    /// Navigation and recovery.
    pub navigator: NavigatorConfig,
    /// Search at a landmark.
    pub search: SearchConfig,
    /// Confirmation of a sighting.
    pub confirm: ConfirmConfig,
    /// Docking and charging.
    pub dock: DockConfig,
    /// Standing still before a round starts, seconds.
    pub round_start_settle_s: f64,
    /// Where frames with persons are written (annotated PNG), if anywhere.
    pub frames_dir: Option<PathBuf>,
    /// The camera's calibration, for placing seen persons on the map (`None`: the Omobot camera's
    /// field of view).
    pub camera: Option<omobot_core::PinholeCamera>,
}

impl MissionConfig {
    /// The defaults with a robot's body radius, clearance and speed limits.
    pub fn for_robot(robot: &RobotConfig) -> Self {
        Self {
            control: ControlConfig::default(),
            motion: MotionConfig::default(),
            costmap: CostmapConfig::for_robot(robot),
            follower: FollowerConfig::for_robot(robot),
            safety: SafetyConfig::for_robot(robot),
            planner: PlannerConfig::default(),
            navigator: NavigatorConfig::default(),
            search: SearchConfig::default(),
            confirm: ConfirmConfig::default(),
            dock: DockConfig::default(),
            round_start_settle_s: 0.3,
            frames_dir: None,
            camera: None,
        }
    }
}

impl MissionConfig {
    /// [`MissionConfig::for_robot`] with the robot's body as the disc of its body radius (the
    /// costmap's disc bands, the disc safety stop) instead of its footprint.
    pub fn for_robot_disc(robot: &RobotConfig) -> Self {
        let mut m = Self::for_robot(robot);
        m.costmap = CostmapConfig::for_robot_disc(robot);
        m.safety.footprint = None;
        m
    }
}

impl Default for MissionConfig {
    fn default() -> Self {
        Self::for_robot(&RobotConfig::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_come_from_the_robot_config() {
        let robot = RobotConfig::default();
        let m = MissionConfig::default();
        assert_eq!(m.costmap.lethal_m, robot.body_radius_m + 0.001);
        assert_eq!(m.costmap.inflation_m, robot.body_radius_m + robot.collision_clearance_m);
        assert_eq!(m.safety.body_radius_m, robot.body_radius_m);
        assert_eq!(m.follower.max_wz_rad_s, robot.max_speed_w_rad_s);
        let small = RobotConfig { body_radius_m: 0.2, max_speed_x_m_s: 0.1, ..robot };
        let m = MissionConfig::for_robot(&small);
        assert_eq!((m.safety.body_radius_m, m.follower.max_vx_m_s), (0.2, 0.1));
    }

    #[test]
    fn the_robot_plans_with_its_footprint_and_the_disc_on_request() {
        let robot = RobotConfig::default();
        let m = MissionConfig::default();
        assert_eq!(m.costmap.footprint, Some(Footprint::omobot()));
        assert_eq!(m.safety.footprint, Some(Footprint::omobot()));
        assert_eq!(m.costmap.clearance_m, robot.collision_clearance_m);
        let disc = MissionConfig::for_robot_disc(&robot);
        assert_eq!((disc.costmap.footprint, disc.safety.footprint), (None, None));
        assert_eq!(disc.costmap.lethal_m, m.costmap.lethal_m);
    }
}
