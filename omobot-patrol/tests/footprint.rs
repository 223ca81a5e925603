//! The robot's real footprint (issue #14, point 3) on the real experiment room (map_201): the
//! 0.30 m square of its move_base parameters reaches every landmark, D included, which the
//! 0.274 m disc could not; the poses the real robot occupied while mapping the room are mostly
//! collision-free with the square and reachable by the planner from the dock; and a simulated
//! round through D does not collide.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::path::PathBuf;

use omobot_drive::RobotConfig;
use omobot_patrol::{
    Costmap, CostmapConfig, Footprint, ImageBank, Landmarks, MissionConfig, OccupancyGrid, Patrol, PlanError, PlannerConfig, RoundOutcome,
    SimBackend, SimConfig, World, parse_recorded_poses, plan, reach_report, reachable_from, segment_clear, turning_spot,
};

#[path = "../../tests/common/mod.rs"]
mod common;

fn room() -> Option<PathBuf> {
    let Some(data) = common::data_dir() else {
        common::require(false, "the shared data folder (omobot_js)");
        return None;
    };
    Some(data.join("omobot_js"))
}

fn load(room: &std::path::Path) -> (OccupancyGrid, Landmarks) {
    let map = OccupancyGrid::load(&room.join("maps/map_201.yaml")).unwrap();
    let landmarks = Landmarks::from_json(&std::fs::read_to_string(room.join("landmarks.json")).unwrap()).unwrap();
    (map, landmarks)
}

#[test]
fn the_move_base_footprint_is_the_robots_default() {
    let Some(room) = room() else { return };
    let text = std::fs::read_to_string(room.join("config/nav_param/costmap_common_params.yaml")).unwrap();
    let f = Footprint::from_costmap_yaml(&text).unwrap();
    assert_eq!(f, Footprint::omobot());
    assert_eq!(MissionConfig::default().costmap.footprint, Some(f));
    assert!((f.inscribed_radius_m() - 0.15).abs() < 1e-12 && (f.circumscribed_radius_m() - 0.2121).abs() < 1e-4);
}

#[test]
fn regression_the_0_274_m_disc_made_landmark_d_unreachable() {
    let Some(room) = room() else { return };
    let (map, landmarks) = load(&room);
    let dock = landmarks.dock.unwrap();
    let planner = PlannerConfig::default();
    let robot = RobotConfig::default();
    // Before: the 0.274 m disc finds no way to D.
    let disc = Costmap::from_config(&map, &CostmapConfig::for_robot_disc(&robot));
    let d = landmarks.landmarks["D"];
    assert_eq!(plan(&disc, (dock.x, dock.y), (d.x, d.y), &planner), Err(PlanError::Unreachable));
    // With the square every landmark is planned to, at a spot where the square can turn (the
    // search turns a full circle), and the path keeps the footprint free facing along it.
    let square = Costmap::from_config(&map, &MissionConfig::default().costmap);
    for (name, q) in &landmarks.landmarks {
        let goal = turning_spot(&square, (q.x, q.y), planner.snap_radius_m).unwrap_or_else(|| panic!("{name}: nowhere to turn"));
        assert!((goal.0 - q.x).hypot(goal.1 - q.y) <= planner.snap_radius_m + 1e-9);
        let path = plan(&square, (dock.x, dock.y), goal, &planner).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(square.can_turn_at(goal.0, goal.1), "{name}");
        let heading_free = path.windows(2).filter(|w| segment_clear(&square, w[0], w[1])).count();
        assert_eq!(heading_free, path.len() - 1, "{name}: segments free facing along them");
        eprintln!("{name}: {} waypoints, {:.1} m", path.len(), omobot_patrol::path_length_m(&path));
    }
}

#[test]
fn base_footprint_points_are_reachable_from_the_dock() {
    let Some(room) = room() else { return };
    let report = reach_report(&room).unwrap();
    let (f, d) = (&report.footprint, &report.disc);
    eprintln!("{}", serde_json::to_string_pretty(&report).unwrap());
    assert_eq!(f.poses, 1629);
    assert_eq!(f.with_yaw, 1629);
    // The goal of the issue: at least 80 % of the poses the robot occupied are reachable.
    assert!(f.reachable_fraction() >= 0.8, "{:.3}", f.reachable_fraction());
    assert!(f.collision_free_fraction() >= 0.8, "{:.3}", f.collision_free_fraction());
    assert!(f.all_landmarks_reachable(), "{:?}", f.landmarks);
    // The disc left about 30 % inside its lethal radius and D out of reach.
    assert!(d.reachable_fraction() < 0.7 && d.collision_free_fraction() < 0.7, "{d:?}");
    assert!(d.landmarks.iter().any(|(n, ok)| n == "D" && !ok));
    assert!(f.reachable_snapped >= f.reachable && f.reachable >= d.reachable);
}

#[test]
fn the_flood_of_reachable_cells_agrees_with_the_planner() {
    let Some(room) = room() else { return };
    let (map, landmarks) = load(&room);
    let dock = landmarks.dock.unwrap();
    let planner = PlannerConfig::default();
    let c = Costmap::from_config(&map, &MissionConfig::default().costmap);
    let reach = reachable_from(&c, (dock.x, dock.y), &planner).unwrap();
    let poses = parse_recorded_poses(&std::fs::read_to_string(room.join("data/base_footprint_points.json")).unwrap()).unwrap();
    let mut checked = (0, 0);
    for p in poses.iter().step_by(40) {
        let Some((i, j)) = map.cell_of(p.x_m, p.y_m) else { continue };
        if !c.traversable(i, j) {
            continue;
        }
        let planned = plan(&c, (dock.x, dock.y), (p.x_m, p.y_m), &planner);
        assert_eq!(planned.is_ok(), reach[j * c.width + i], "({:.2}, {:.2}): {planned:?}", p.x_m, p.y_m);
        checked.0 += 1;
        checked.1 += usize::from(planned.is_ok());
    }
    assert!(checked.0 >= 30 && checked.1 >= 30, "{checked:?}");
}

#[test]
fn a_simulated_round_through_d_arrives_without_a_collision() {
    let Some(room) = room() else { return };
    let (map, landmarks) = load(&room);
    let start = landmarks.dock.unwrap().pose();
    let world = World::new(map.clone(), landmarks.clone(), Vec::new());
    let images = ImageBank { upright: vec![common::root().join("assets/images/bus.jpg")], fallen: Vec::new() };
    let sim = SimBackend::new(world, images, SimConfig::omobot(21, start, 0.9).unwrap()).unwrap();
    let mut patrol = Patrol::new(sim, map, landmarks, MissionConfig::default(), start);
    let report = patrol.run_round(&["C".to_string(), "D".to_string()]).unwrap();
    assert_eq!(report.outcome, RoundOutcome::PersonNotFound, "{:?}", report.events);
    assert!(report.unreachable.is_empty(), "{:?}", report.unreachable);
    assert!(report.visits.iter().any(|v| v.landmark == "D" && v.reached), "{:?}", report.visits);
    assert_eq!(patrol.backend().collisions, 0, "{:?}", patrol.backend().collision_log);
    let end = patrol.backend().true_pose();
    let dock = patrol.landmarks().dock.unwrap();
    assert!((end.x_m - dock.x).hypot(end.y_m - dock.y) < 0.3, "{end:?}");
}
