//! Fuzzing of omobot-patrol's file parsers (issue #13): the map image (`parse_pgm`, and the grid
//! `OccupancyGrid::from_ros` builds from it), the map YAML (`parse_map_yaml`), the landmarks file
//! (`Landmarks::from_json`) and the people file (`people_from_json`). Each gets arbitrary input and
//! mutations of a valid one — no panic, every error has a message — and its round trip.
//!
//! Cases per property: `PROPTEST_CASES` (default small); `scripts/fuzz.sh MINUTES` runs long.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

#[path = "../../tests/common/mod.rs"]
mod common;
#[path = "../../tests/common/fuzz.rs"]
mod fuzz;

use std::collections::BTreeMap;

use omobot_patrol::{
    BatteryThresholds, Landmarks, MapYaml, OccupancyGrid, PersonSpec, PersonState, QuatPose, parse_map_yaml, parse_pgm, people_from_json,
};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

const DEFAULT_CASES: u32 = 256;

// ---------------------------------------------------------------- map image (PGM)

/// A 40 × 30 map with a wall border, a room divider and unknown space, as P5 with a comment.
fn sample_p5() -> Vec<u8> {
    let (w, h) = (40, 30);
    let mut b = format!("P5\n# CREATOR: map_saver.cpp 0.050 m/pix\n{w} {h}\n255\n").into_bytes();
    for row in 0..h {
        for col in 0..w {
            b.push(match (row, col) {
                (0, _) | (_, 0) => 0,
                _ if row == h - 1 || col == w - 1 || (col == 20 && row != 15) => 0,
                _ if col > 32 => 205,
                _ => 254,
            });
        }
    }
    b
}

/// The same shape in ASCII (P2), and a 16-bit P5.
fn pgm_samples() -> Vec<Vec<u8>> {
    let p2 = b"P2\n# ascii\n6 3\n255\n0 0 0 0 0 0\n0 254 205 254 254 0\n0 0 0 0 0 0\n".to_vec();
    let mut p5_16 = b"P5 3 2 65535\n".to_vec();
    for v in [0u16, 65535, 1000, 40000, 65534, 7] {
        p5_16.extend_from_slice(&v.to_be_bytes());
    }
    vec![sample_p5(), p2, p5_16]
}

fn map_yaml() -> MapYaml {
    MapYaml {
        image: "map.pgm".into(),
        resolution: 0.05,
        origin: vec![-3.8, -8.1, 0.0],
        negate: 0,
        occupied_thresh: 0.65,
        free_thresh: 0.196,
    }
}

/// `parse_pgm` and `OccupancyGrid::from_ros` on the same bytes: no panic, consistent sizes.
/// What `parse_pgm` returns: width, height, maxval, pixel values.
type Pgm = (usize, usize, u16, Vec<u16>);

fn check_pgm(bytes: &[u8], yaml: &MapYaml) -> Result<Option<Pgm>, TestCaseError> {
    let parsed = fuzz::parse("parse_pgm", || parse_pgm(bytes))?;
    if let Some((w, h, maxval, values)) = &parsed {
        prop_assert!(*w > 0 && *h > 0 && *maxval > 0 && values.len() == w * h);
        prop_assert!(values.iter().all(|v| v <= maxval));
    }
    let grid = fuzz::parse("OccupancyGrid::from_ros", || OccupancyGrid::from_ros(yaml, bytes))?;
    prop_assert_eq!(grid.is_some(), parsed.is_some());
    if let (Some(g), Some((w, h, ..))) = (&grid, &parsed) {
        prop_assert!(g.width == *w && g.height == *h && g.cells.len() == w * h);
    }
    Ok(parsed)
}

proptest! {
    #![proptest_config(fuzz::config(DEFAULT_CASES))]

    #[test]
    fn map_pgm_arbitrary(bytes in prop_oneof![
        fuzz::bytes(4096),
        // A plausible header in front of arbitrary data.
        ("P[25]", 0u32..70, 0u32..70, 0u32..70_000, fuzz::bytes(4096))
            .prop_map(|(m, w, h, max, data)| [format!("{m}\n{w} {h}\n{max}\n").into_bytes(), data].concat()),
    ]) {
        check_pgm(&bytes, &map_yaml())?;
    }

    #[test]
    fn map_pgm_mutated(bytes in fuzz::mutated(pgm_samples()), negate in 0u8..2) {
        check_pgm(&bytes, &MapYaml { negate, ..map_yaml() })?;
    }

    /// Pixels written as P5 (8- or 16-bit) or P2 read back exactly, top row first.
    #[test]
    fn map_pgm_round_trip(
        (w, h, maxval, values) in (1usize..48, 1usize..48, prop_oneof![1u16..=255, 256u16..=65535])
            .prop_flat_map(|(w, h, max)| (Just(w), Just(h), Just(max), proptest::collection::vec(0..=max, w * h))),
        ascii in any::<bool>(),
    ) {
        let mut b = format!("{}\n# fuzz\n{w} {h}\n{maxval}\n", if ascii { "P2" } else { "P5" }).into_bytes();
        for v in &values {
            if ascii {
                b.extend_from_slice(format!("{v} ").as_bytes());
            } else if maxval > 255 {
                b.extend_from_slice(&v.to_be_bytes());
            } else {
                b.push(*v as u8);
            }
        }
        let got = check_pgm(&b, &map_yaml())?;
        prop_assert_eq!(got, Some((w, h, maxval, values)));
    }
}

// ---------------------------------------------------------------- map YAML

const MAP_YAMLS: &[&str] = &[
    "image: /home/robot/maps/map_201.pgm\nresolution: 0.050000\norigin: [-3.808950, -8.136159, 0.000000]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n\n",
    "image: lab.pgm\nresolution: 0.1\norigin: [0, 0, 0]\noccupied_thresh: 0.9\nfree_thresh: 0.1\n",
];

fn check_map_yaml(text: &str) -> Result<Option<MapYaml>, TestCaseError> {
    let y = fuzz::parse("parse_map_yaml", || parse_map_yaml(text))?;
    if let Some(y) = &y {
        prop_assert!(y.resolution.is_finite() && y.resolution > 0.0 && y.origin.len() >= 2);
        prop_assert!(0.0 <= y.free_thresh && y.free_thresh <= y.occupied_thresh && y.occupied_thresh <= 1.0);
        // A parsed YAML with a valid image builds a grid.
        let grid = fuzz::parse("OccupancyGrid::from_ros", || OccupancyGrid::from_ros(y, &sample_p5()))?;
        prop_assert!(grid.is_some_and(|g| g.origin_m.0.is_finite() && g.origin_m.1.is_finite()));
    }
    Ok(y)
}

proptest! {
    #![proptest_config(fuzz::config(DEFAULT_CASES))]

    #[test]
    fn map_yaml_arbitrary(s in fuzz::text(MAP_YAMLS, 200)) {
        check_map_yaml(&s)?;
    }

    #[test]
    fn map_yaml_mutated(s in fuzz::mutated_text(MAP_YAMLS.iter().map(|s| (*s).to_owned()).collect())) {
        check_map_yaml(&s)?;
    }

    /// A `MapYaml` written by serde (as `OccupancyGrid::save` does) parses back to itself.
    #[test]
    fn map_yaml_round_trip(
        image in "[a-zA-Z0-9_ ./-]{1,40}",
        resolution in 1.0e-4f64..10.0,
        origin in proptest::collection::vec(-1.0e4f64..1.0e4, 2..4),
        negate in 0u8..2,
        thresholds in (0.0f64..=1.0, 0.0f64..=1.0),
    ) {
        let (free_thresh, occupied_thresh) = if thresholds.0 <= thresholds.1 { thresholds } else { (thresholds.1, thresholds.0) };
        let yaml = MapYaml { image, resolution, origin, negate, occupied_thresh, free_thresh };
        let text = serde_norway::to_string(&yaml).unwrap();
        prop_assert_eq!(check_map_yaml(&text)?, Some(yaml));
    }
}

// ---------------------------------------------------------------- landmarks and people JSON

const LANDMARKS: &str = r#"{
  "frame": "map",
  "landmarks": {
    "A": {"x": 0.0,   "y": 0.0,    "qz": 0.0,    "qw": 1.0},
    "B": {"x": 2.596, "y": -1.943, "qz": 1.0,    "qw": 0.0},
    "C": {"x": -1.226,"y": -4.323, "qz": -0.707, "qw": 0.707},
    "kitchen": {"x": 5.9, "y": -0.355}
  },
  "home": {"x": 0.0, "y": 0.0},
  "dock": {"x": 0.02, "y": 0.5, "qz": 0.708, "qw": 0.708},
  "patrol_order": ["A", "B", "C", "kitchen", "A"],
  "battery_voltage_thresholds_v": {"go_dock_below": 11.3, "resume_above": 11.4}
}
"#;

const PEOPLE: &str = r#"[
  {"name": "standing in the kitchen", "x": 5.5, "y": -0.5, "state": "upright"},
  {"name": "fallen at E", "x": 2.4, "y": -6.1, "state": "fallen"}
]
"#;

fn landmark_samples() -> Vec<String> {
    let mut samples = vec![LANDMARKS.to_owned()];
    if let Some(text) = common::data_dir().and_then(|d| std::fs::read_to_string(d.join("omobot_js/landmarks.json")).ok()) {
        samples.push(text);
    }
    samples
}

fn check_landmarks(text: &str) -> Result<Option<Landmarks>, TestCaseError> {
    let l = fuzz::parse("Landmarks::from_json", || Landmarks::from_json(text))?;
    if let Some(l) = &l {
        prop_assert!(!l.landmarks.is_empty());
        let order = fuzz::no_panic("Landmarks::order", || l.order())?;
        prop_assert!(order.iter().all(|n| l.landmarks.contains_key(n)));
        for p in l.landmarks.values().chain(l.home.iter()).chain(l.dock.iter()) {
            let pose = fuzz::no_panic("QuatPose::pose", || p.pose())?;
            prop_assert!(pose.x_m.is_finite() && pose.y_m.is_finite() && pose.theta_rad.is_finite(), "{:?} → {:?}", p, pose);
        }
    }
    Ok(l)
}

fn check_people(text: &str) -> Result<Option<Vec<PersonSpec>>, TestCaseError> {
    let people = fuzz::parse("people_from_json", || people_from_json(text))?;
    if let Some(people) = &people {
        prop_assert!(people.iter().all(|p| p.x.is_finite() && p.y.is_finite()));
    }
    Ok(people)
}

fn quat_pose() -> impl Strategy<Value = QuatPose> {
    (-1.0e3f64..1.0e3, -1.0e3f64..1.0e3, -std::f64::consts::PI..std::f64::consts::PI).prop_map(|(x, y, yaw)| QuatPose {
        x,
        y,
        qz: (yaw / 2.0).sin(),
        qw: (yaw / 2.0).cos(),
    })
}

fn landmarks_strategy() -> impl Strategy<Value = Landmarks> {
    (
        proptest::collection::btree_map("\\PC{1,12}", quat_pose(), 1..8),
        proptest::option::of(quat_pose()),
        proptest::option::of(quat_pose()),
        proptest::collection::vec(any::<proptest::sample::Index>(), 0..10),
        proptest::option::of((5.0f64..12.0, 0.0f64..2.0)),
    )
        .prop_map(|(landmarks, home, dock, order, battery): (BTreeMap<String, QuatPose>, _, _, Vec<proptest::sample::Index>, _)| {
            let names: Vec<String> = landmarks.keys().cloned().collect();
            Landmarks {
                patrol_order: order.iter().map(|i| names[i.index(names.len())].clone()).collect(),
                landmarks,
                home,
                dock,
                battery: battery.map(|(low, gap)| BatteryThresholds { go_dock_below: low, resume_above: low + gap }),
            }
        })
}

/// Everything but the numbers of a landmarks file, and its numbers in order.
/// A landmarks file's names, which optional parts it has, and its patrol order.
type LandmarkShape<'a> = (Vec<&'a String>, bool, bool, bool, &'a Vec<String>);

fn split_landmarks(l: &Landmarks) -> (LandmarkShape<'_>, Vec<f64>) {
    let poses = l.landmarks.values().chain(l.home.iter()).chain(l.dock.iter());
    let mut numbers: Vec<f64> = poses.flat_map(|p| [p.x, p.y, p.qz, p.qw]).collect();
    numbers.extend(l.battery.iter().flat_map(|b| [b.go_dock_below, b.resume_above]));
    ((l.landmarks.keys().collect(), l.home.is_some(), l.dock.is_some(), l.battery.is_some(), &l.patrol_order), numbers)
}

proptest! {
    #![proptest_config(fuzz::config(DEFAULT_CASES))]

    #[test]
    fn landmarks_arbitrary(s in fuzz::text(&[LANDMARKS], 300)) {
        check_landmarks(&s)?;
    }

    #[test]
    fn landmarks_mutated(s in fuzz::mutated_text(landmark_samples())) {
        check_landmarks(&s)?;
    }

    /// Landmarks written as JSON parse back to themselves.
    #[test]
    fn landmarks_round_trip(l in landmarks_strategy()) {
        let text = serde_json::to_string_pretty(&l).unwrap();
        let back = check_landmarks(&text)?;
        prop_assert!(back.is_some(), "valid landmarks refused: {:?}", Landmarks::from_json(&text).err());
        let (want, got) = (split_landmarks(&l), split_landmarks(back.as_ref().unwrap()));
        prop_assert_eq!(&got.0, &want.0);
        prop_assert!(fuzz::close(&got.1, &want.1), "{:?} != {:?}", got.1, want.1);
    }

    #[test]
    fn people_arbitrary(s in fuzz::text(&[PEOPLE], 200)) {
        check_people(&s)?;
    }

    #[test]
    fn people_mutated(s in fuzz::mutated_text(vec![PEOPLE.to_owned()])) {
        check_people(&s)?;
    }

    /// People written as JSON parse back to themselves.
    #[test]
    fn people_round_trip(people in proptest::collection::vec(
        ("\\PC{0,20}", -1.0e3f64..1.0e3, -1.0e3f64..1.0e3, any::<bool>()).prop_map(|(name, x, y, fallen)| PersonSpec {
            name, x, y, state: if fallen { PersonState::Fallen } else { PersonState::Upright },
        }),
        0..8,
    )) {
        let text = serde_json::to_string(&people).unwrap();
        let back = check_people(&text)?.unwrap_or_default();
        let shape = |p: &[PersonSpec]| p.iter().map(|p| (p.name.clone(), p.state)).collect::<Vec<_>>();
        let numbers = |p: &[PersonSpec]| p.iter().flat_map(|p| [p.x, p.y]).collect::<Vec<_>>();
        prop_assert_eq!(shape(&back), shape(&people));
        prop_assert!(fuzz::close(&numbers(&back), &numbers(&people)), "{:?} != {:?}", back, people);
    }
}
