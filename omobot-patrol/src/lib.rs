//! Navigation, simulation and the patrol mission of the Omobot robot.
//!
//! - Maps: [`OccupancyGrid`] (ROS `map_server` PGM + YAML), [`Costmap`] (distance field,
//!   inflation by robot radius + clearance), [`Landmarks`] (the robot's `landmarks.json`).
//! - Motion: [`plan`] (A* + line-of-sight smoothing), [`PathFollower`] (holonomic pursuit within
//!   the speed limits), [`check_safety`] (LiDAR stop; [`check_safety_docking`] onto the dock,
//!   whose [`DockBody`] the simulator can place), [`ScanMatcher`] (odometry + scan matching).
//! - Backends behind [`RobotBackend`]: [`SimBackend`] (default; seeded, faster than real time)
//!   and [`HardwareBackend`] (the serial boards).
//! - [`Patrol`]: rounds over the landmarks — a navigator (plan → follow → recovery ladder), the
//!   search, confirmation and docking behaviours, a [`Perception`] that reads the frames — ending
//!   in typed [`RoundOutcome`]s; [`alerts_for`] turns those that need a human into alerts.
//!   Every tuning number is in [`MissionConfig`].
//! - [`PatrolRunner`]: a whole run from a [`RunnerConfig`] (TOML) — world, detector, backend,
//!   scheduled rounds, round logs and the alert outbox.
//! - [`RobotService`]: the long-running robot service (`omobot-robot`) — rounds on a schedule and
//!   on triggers through a local socket, a status readout while running, a stop that brakes the
//!   motors first ([`RoundControl`]) and leaves the outbox consistent.

mod alerts;
mod backend;
mod battery;
mod camera;
mod config;
mod confirm;
mod costmap;
mod dock;
mod dock_approach;
mod dock_body;
mod follower;
mod footprint;
mod hardware;
mod images;
mod landmarks;
mod localize;
mod map;
mod mission;
mod navigator;
mod observe;
mod perception;
mod planner;
mod reach;
mod recovery;
mod report;
mod robot;
mod round_control;
mod round_log;
mod runner;
mod safety;
mod search;
mod service;
mod service_socket;
mod sighting;
mod sim;
mod sim_faults;
mod soak;
mod world;

pub use alerts::{AlertRaiser, alerts_for};
pub use backend::{BackendError, Frame, RobotBackend};
pub use battery::{Battery, BatteryConfig};
pub use camera::{CameraSlot, CameraSource, FolderCamera};
pub use config::{ConfirmConfig, ControlConfig, CostmapConfig, DockConfig, MissionConfig, MotionConfig, NavigatorConfig, SearchConfig};
pub use costmap::{CLEARANCE_BAND_COST, Costmap, FOOTPRINT_YAW_STEP_RAD};
pub use dock_approach::{ApproachEnd, ApproachError, ApproachOutcome, DockApproach, DockApproachFactory, DockPlant};
pub use dock_body::{DockBody, DockBodyError};
pub use follower::{FollowCommand, FollowerConfig, PathFollower, turn_toward};
pub use footprint::{Footprint, FootprintError, MAX_FOOTPRINT_VERTICES, OMOBOT_FOOTPRINT_SIDE_M};
pub use hardware::{HardwareBackend, HardwareConfig, Port};
pub use images::ImageBank;
pub use landmarks::{BatteryThresholds, LandmarkError, Landmarks, PersonSpec, PersonState, QuatPose, people_from_json};
pub use localize::{MatcherConfig, ScanMatcher};
pub use map::{Cell, MAX_MAP_IMAGE_BYTES, MapError, MapYaml, MapYamlError, OccupancyGrid, parse_map_yaml, parse_pgm};
pub use mission::{MissionError, Patrol};
pub use perception::{Perception, PerceptionError};
pub use planner::{PlanError, PlannerConfig, path_length_m, plan, reachable_from, segment_clear, turning_spot};
pub use reach::{
    MAX_RECORDED_POSES_BYTES, PoseReach, ReachError, ReachReport, RecordedPose, parse_recorded_poses, pose_reach, reach_report,
};
pub use report::{FrameRecord, RoundOutcome, RoundReport, Visit};
pub use round_control::{RoundControl, RoundPhase};
pub use runner::{
    AlertSection, BackendKind, DetectorOptions, HardwareSection, PatrolRunner, RoundSummary, RunSummary, RunnerBackend, RunnerConfig,
    RunnerError, RunnerOptions, Schedule, WorldFiles,
};
pub use safety::{SafetyConfig, SafetyVerdict, check as check_safety, check_docking as check_safety_docking};
pub use service::{
    LastRound, MAX_COMMAND_BYTES, RobotService, RoundRequest, ServiceConfig, ServiceError, ServiceEvent, ServiceHandle, ServiceReport,
    ServiceState, ServiceStatus, Trigger,
};
pub use sighting::{bearing_of_column, person_position};
pub use sim::{Collision, SceneCamera, SceneError, SimBackend, SimConfig};
pub use sim_faults::{FaultCounts, FaultRates};
pub use soak::{MAX_SOAK_ROUNDS, SoakConfig, SoakReport, run_soak};
pub use world::{FALLEN_RADIUS_M, UPRIGHT_RADIUS_M, World};
