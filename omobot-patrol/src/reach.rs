//! The external check of the robot's body model against the real robot: the poses it actually
//! occupied while mapping its room (`base_footprint_points.json`), how many of them the body
//! model says are collision-free at their recorded yaw, and how many the planner can reach from
//! the dock; plus whether every landmark can be planned to. [`reach_report`] runs it on the
//! Omobot data folder for the footprint of its move_base parameters and for the 0.274 m disc of
//! its `omobot.yaml`.

use std::path::{Path, PathBuf};

use omobot_drive::RobotConfig;

use crate::config::CostmapConfig;
use crate::costmap::Costmap;
use crate::footprint::{Footprint, FootprintError};
use crate::landmarks::{LandmarkError, Landmarks};
use crate::map::{MapError, OccupancyGrid};
use crate::planner::{PlanError, PlannerConfig, plan, reachable_from, turning_spot};

/// Why the check could not run.
#[derive(Debug, thiserror::Error)]
pub enum ReachError {
    /// A file could not be read.
    #[error("cannot read {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: omobot_core::FileError,
    },
    /// The map could not be loaded.
    #[error(transparent)]
    Map(#[from] MapError),
    /// The landmarks file is invalid.
    #[error(transparent)]
    Landmarks(#[from] LandmarkError),
    /// The robot's `omobot.yaml` is invalid.
    #[error(transparent)]
    Robot(#[from] omobot_drive::ConfigError),
    /// The costmap parameters' footprint is invalid.
    #[error(transparent)]
    Footprint(#[from] FootprintError),
    /// The recorded poses are not JSON of the expected shape.
    #[error("recorded poses: {0}")]
    Poses(String),
    /// The recorded poses are not JSON.
    #[error("recorded poses are not JSON")]
    PosesJson(#[source] serde_json::Error),
    /// The landmarks have neither a dock nor a home.
    #[error("the landmarks have neither a dock nor a home to plan from")]
    NoDock,
    /// The dock is not traversable.
    #[error("the dock is not a start the planner accepts")]
    Dock(#[source] PlanError),
}

/// A pose the real robot occupied (`base_footprint` in the map frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedPose {
    /// x, metres (map frame).
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// Yaw from the recorded quaternion, radians (`None`: none recorded).
    pub yaw_rad: Option<f64>,
    /// Unix time of the record, seconds (`None`: none recorded).
    pub time_s: Option<f64>,
}

/// Reads `base_footprint_points.json`: an object of records `{"time", "Translation": [x, y, z],
/// "Rotation": [[qx, qy, qz, qw]]}` (the rotation may also be one flat quaternion, or absent),
/// in the order of their numeric keys.
pub fn parse_recorded_poses(json: &str) -> Result<Vec<RecordedPose>, ReachError> {
    let value: serde_json::Value = serde_json::from_str(json).map_err(ReachError::PosesJson)?;
    let records = value.as_object().ok_or_else(|| ReachError::Poses("not an object of records".into()))?;
    let mut keyed: Vec<(u64, RecordedPose)> = Vec::with_capacity(records.len());
    for (key, r) in records {
        let bad = |what: &str| ReachError::Poses(format!("record `{key}`: {what}"));
        let t = r.get("Translation").and_then(|t| t.as_array()).ok_or_else(|| bad("no Translation list"))?;
        let coord = |k: usize| t.get(k).and_then(serde_json::Value::as_f64).filter(|v| v.is_finite());
        let (x_m, y_m) = coord(0).zip(coord(1)).ok_or_else(|| bad("Translation has no finite x, y"))?;
        let quat = r.get("Rotation").and_then(|q| q.as_array()).map(|q| match q.first() {
            Some(serde_json::Value::Array(inner)) => inner.clone(),
            _ => q.clone(),
        });
        let yaw_rad = match quat {
            None => None,
            Some(q) => {
                let c: Vec<f64> = q.iter().filter_map(serde_json::Value::as_f64).collect();
                if c.len() != 4 || c.iter().any(|v| !v.is_finite()) || c[2].hypot(c[3]) < 1e-9 {
                    return Err(bad("Rotation is not a finite quaternion [qx, qy, qz, qw]"));
                }
                Some(crate::landmarks::planar_yaw_rad(c[2], c[3]))
            }
        };
        let time_s = r.get("time").and_then(serde_json::Value::as_f64);
        keyed.push((key.parse().unwrap_or(u64::MAX), RecordedPose { x_m, y_m, yaw_rad, time_s }));
    }
    keyed.sort_by_key(|k| k.0);
    Ok(keyed.into_iter().map(|k| k.1).collect())
}

/// What one body model makes of the recorded poses and the landmarks.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PoseReach {
    /// The body model: `footprint` or `disc`.
    pub model: String,
    /// Poses checked.
    pub poses: usize,
    /// Poses with a recorded yaw.
    pub with_yaw: usize,
    /// Poses with a recorded yaw where the body at that yaw touches no obstacle cell.
    pub collision_free: usize,
    /// Poses whose own cell is traversable (the body fits it at some yaw).
    pub traversable: usize,
    /// Poses whose own cell the planner reaches from the dock.
    pub reachable: usize,
    /// Poses the planner reaches from the dock once it snaps the goal to the nearest traversable
    /// cell within its snap radius, as it does for any goal.
    pub reachable_snapped: usize,
    /// Each landmark, and whether a path from the dock to it was planned (to the spot the
    /// navigator would stop at).
    pub landmarks: Vec<(String, bool)>,
}

impl PoseReach {
    fn fraction(n: usize, of: usize) -> f64 {
        if of == 0 { f64::NAN } else { n as f64 / of as f64 }
    }

    /// Collision-free poses among those with a yaw, 0..1 (NaN without any).
    pub fn collision_free_fraction(&self) -> f64 {
        Self::fraction(self.collision_free, self.with_yaw)
    }

    /// Poses whose own cell is reachable, 0..1.
    pub fn reachable_fraction(&self) -> f64 {
        Self::fraction(self.reachable, self.poses)
    }

    /// Poses reachable with the planner's goal snapping, 0..1.
    pub fn reachable_snapped_fraction(&self) -> f64 {
        Self::fraction(self.reachable_snapped, self.poses)
    }

    /// Whether every landmark could be planned to.
    pub fn all_landmarks_reachable(&self) -> bool {
        self.landmarks.iter().all(|l| l.1)
    }
}

/// Checks recorded poses and the landmarks against the costmap `config` builds of `map`, with
/// the planner starting from the landmarks' dock (or home). Reachability is A*'s (the flood of
/// [`reachable_from`], which succeeds exactly where [`plan`] does).
pub fn pose_reach(
    map: &OccupancyGrid,
    config: &CostmapConfig,
    planner: &PlannerConfig,
    landmarks: &Landmarks,
    poses: &[RecordedPose],
) -> Result<PoseReach, ReachError> {
    let dock = landmarks.dock.or(landmarks.home).ok_or(ReachError::NoDock)?;
    let c = Costmap::from_config(map, config);
    let reach = reachable_from(&c, (dock.x, dock.y), planner).map_err(ReachError::Dock)?;
    let cell = |x: f64, y: f64| map.cell_of(x, y);
    let reached = |i: usize, j: usize| reach[j * c.width + i];
    let mut out = PoseReach {
        model: if config.footprint.is_some() { "footprint".into() } else { "disc".into() },
        poses: poses.len(),
        with_yaw: 0,
        collision_free: 0,
        traversable: 0,
        reachable: 0,
        reachable_snapped: 0,
        landmarks: Vec::new(),
    };
    let snap_r = (planner.snap_radius_m / c.resolution_m).ceil() as i64;
    for p in poses {
        if let Some(yaw) = p.yaw_rad {
            out.with_yaw += 1;
            if c.pose_keeps(p.x_m, p.y_m, yaw, 0.0) {
                out.collision_free += 1;
            }
        }
        let Some((i, j)) = cell(p.x_m, p.y_m) else { continue };
        if c.traversable(i, j) {
            out.traversable += 1;
            if reached(i, j) {
                out.reachable += 1;
                out.reachable_snapped += 1;
            }
            continue;
        }
        // The planner's snap: the nearest traversable cell within its radius.
        let mut best: Option<((usize, usize), f64)> = None;
        for dj in -snap_r..=snap_r {
            for di in -snap_r..=snap_r {
                let (ni, nj) = (i as i64 + di, j as i64 + dj);
                if ni < 0 || nj < 0 || ni as usize >= c.width || nj as usize >= c.height || !c.traversable(ni as usize, nj as usize) {
                    continue;
                }
                let q = c.centre(ni as usize, nj as usize);
                let d = (q.0 - p.x_m).hypot(q.1 - p.y_m);
                if d <= planner.snap_radius_m && best.is_none_or(|b| d < b.1) {
                    best = Some(((ni as usize, nj as usize), d));
                }
            }
        }
        if best.is_some_and(|((ni, nj), _)| reached(ni, nj)) {
            out.reachable_snapped += 1;
        }
    }
    for (name, q) in &landmarks.landmarks {
        let goal =
            if c.footprint().is_some() { turning_spot(&c, (q.x, q.y), planner.snap_radius_m).unwrap_or((q.x, q.y)) } else { (q.x, q.y) };
        out.landmarks.push((name.clone(), plan(&c, (dock.x, dock.y), goal, planner).is_ok()));
    }
    Ok(out)
}

/// The check on the Omobot data folder (`omobot_js`): `maps/map_201.yaml`, `landmarks.json`,
/// `data/base_footprint_points.json`, the footprint of `config/nav_param/costmap_common_params.yaml`
/// and the disc of `config/omobot.yaml`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ReachReport {
    /// The footprint read from the move_base parameters.
    pub footprint_vertices: Vec<(f64, f64)>,
    /// Its inscribed and circumscribed radii, metres.
    pub footprint_radii_m: (f64, f64),
    /// The disc's radius (`robot_circular_body_radius`), metres.
    pub disc_radius_m: f64,
    /// With the footprint (the planner's default for the robot).
    pub footprint: PoseReach,
    /// With the disc (the planner before the footprint).
    pub disc: PoseReach,
}

/// The most bytes read of the recorded poses (1629 poses are about 0.2 MB).
pub const MAX_RECORDED_POSES_BYTES: u64 = 64 << 20;

fn read(path: &Path, max_bytes: u64) -> Result<String, ReachError> {
    omobot_core::read_bounded_text(path, max_bytes).map_err(|source| ReachError::Read { path: path.to_path_buf(), source })
}

/// Runs [`pose_reach`] on the Omobot data folder `omobot_js` for the robot's footprint and for
/// its disc, with the default planner.
pub fn reach_report(omobot_js: &Path) -> Result<ReachReport, ReachError> {
    let map = OccupancyGrid::load(&omobot_js.join("maps/map_201.yaml"))?;
    let landmarks = Landmarks::from_json(&read(&omobot_js.join("landmarks.json"), omobot_core::MAX_CONFIG_FILE_BYTES)?)?;
    let poses = parse_recorded_poses(&read(&omobot_js.join("data/base_footprint_points.json"), MAX_RECORDED_POSES_BYTES)?)?;
    let footprint = Footprint::from_costmap_yaml(&read(
        &omobot_js.join("config/nav_param/costmap_common_params.yaml"),
        omobot_core::MAX_CONFIG_FILE_BYTES,
    )?)?;
    let robot = RobotConfig::read(&omobot_js.join("config/omobot.yaml"))?;
    let planner = PlannerConfig::default();
    let with_footprint = CostmapConfig { footprint: Some(footprint), ..CostmapConfig::for_robot(&robot) };
    Ok(ReachReport {
        footprint_vertices: footprint.vertices().to_vec(),
        footprint_radii_m: (footprint.inscribed_radius_m(), footprint.circumscribed_radius_m()),
        disc_radius_m: robot.body_radius_m,
        footprint: pose_reach(&map, &with_footprint, &planner, &landmarks, &poses)?,
        disc: pose_reach(&map, &CostmapConfig::for_robot_disc(&robot), &planner, &landmarks, &poses)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::landmarks::QuatPose;
    use crate::map::Cell;

    #[test]
    fn reads_the_records_in_key_order_with_their_yaw() {
        let json = r#"{"10": {"time": 5, "Translation": [1.0, 2.0, 0.0], "Rotation": [[0.0, 0.0, 0.7071068, 0.7071068]]},
                       "2": {"time": 4, "Translation": [0.5, 0.25, 0.0], "Rotation": [0.0, 0.0, 0.0, 1.0]},
                       "3": {"Translation": [0.0, 0.0, 0.0]}}"#;
        let p = parse_recorded_poses(json).unwrap();
        assert_eq!(p.len(), 3);
        assert_eq!((p[0].x_m, p[0].y_m, p[0].yaw_rad, p[0].time_s), (0.5, 0.25, Some(0.0), Some(4.0)));
        assert!(p[1].yaw_rad.is_none());
        assert!((p[2].yaw_rad.unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
        assert!(matches!(parse_recorded_poses("[1, 2]"), Err(ReachError::Poses(_))));
        assert!(matches!(parse_recorded_poses(r#"{"0": {"Translation": [1]}}"#), Err(ReachError::Poses(_))));
        assert!(matches!(parse_recorded_poses("{"), Err(ReachError::PosesJson(_))));
    }

    #[test]
    fn a_corridor_the_square_fits_but_the_disc_does_not() {
        // A 0.40 m wide corridor (walls' cell centres 0.45 m apart) from a room to a landmark.
        let mut g = OccupancyGrid::new(80, 40, 0.05, (0.0, 0.0));
        g.fill_rect(0.0, 0.0, 4.0, 2.0, Cell::Occupied);
        g.fill_rect(0.1, 0.1, 1.9, 1.9, Cell::Free);
        g.fill_rect(1.9, 0.8, 3.9, 1.2, Cell::Free);
        g.fill_rect(3.0, 0.1, 3.9, 1.9, Cell::Free);
        let q = |x: f64, y: f64| QuatPose { x, y, qz: 0.0, qw: 1.0 };
        let landmarks = Landmarks {
            landmarks: [("far".to_string(), q(3.45, 1.0))].into_iter().collect(),
            home: None,
            dock: Some(q(1.0, 1.0)),
            patrol_order: Vec::new(),
            battery: None,
        };
        let poses: Vec<RecordedPose> = [(1.0, 1.0), (2.5, 1.0), (3.4, 1.5)]
            .iter()
            .map(|&(x_m, y_m)| RecordedPose { x_m, y_m, yaw_rad: Some(0.0), time_s: None })
            .collect();
        let robot = RobotConfig::default();
        let planner = PlannerConfig::default();
        let square = pose_reach(&g, &CostmapConfig::for_robot(&robot), &planner, &landmarks, &poses).unwrap();
        let disc = pose_reach(&g, &CostmapConfig::for_robot_disc(&robot), &planner, &landmarks, &poses).unwrap();
        assert_eq!((square.reachable, square.collision_free), (3, 3), "{square:?}");
        assert!(square.all_landmarks_reachable());
        assert_eq!(disc.reachable, 1, "{disc:?}");
        assert!(!disc.all_landmarks_reachable());
        assert!((square.reachable_fraction() - 1.0).abs() < 1e-12);
    }
}
