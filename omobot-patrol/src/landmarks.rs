//! Landmarks, dock and patrol order in the shape of the Omobot robot's `landmarks.json`, and the
//! people file of a simulated world.

use std::collections::BTreeMap;

use omobot_drive::Pose2;
use serde::{Deserialize, Serialize};

/// A pose as the robot's files write it: position and the z/w of a yaw-only quaternion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QuatPose {
    /// x, metres (map frame).
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Quaternion z.
    #[serde(default)]
    pub qz: f64,
    /// Quaternion w.
    #[serde(default = "one")]
    pub qw: f64,
}

fn one() -> f64 {
    1.0
}

/// The yaw of a rotation about z given as a quaternion's (qz, qw): 2·atan2(qz, qw), radians.
pub(crate) fn planar_yaw_rad(qz: f64, qw: f64) -> f64 {
    2.0 * qz.atan2(qw)
}

impl QuatPose {
    /// As a planar pose (yaw = 2·atan2(qz, qw)).
    pub fn pose(&self) -> Pose2 {
        Pose2::new(self.x, self.y, planar_yaw_rad(self.qz, self.qw))
    }

    /// From a planar pose.
    pub fn from_pose(p: &Pose2) -> Self {
        Self { x: p.x_m, y: p.y_m, qz: (p.theta_rad / 2.0).sin(), qw: (p.theta_rad / 2.0).cos() }
    }
}

/// Battery thresholds of the robot's code.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BatteryThresholds {
    /// Go to the dock below this voltage (11.3 V).
    pub go_dock_below: f64,
    /// Resume patrolling above this voltage (11.4 V).
    pub resume_above: f64,
}

impl Default for BatteryThresholds {
    fn default() -> Self {
        Self { go_dock_below: 11.3, resume_above: 11.4 }
    }
}

/// The landmarks file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Landmarks {
    /// Named places to visit (map frame).
    pub landmarks: BTreeMap<String, QuatPose>,
    /// Where rounds start and end when there is no dock.
    #[serde(default)]
    pub home: Option<QuatPose>,
    /// The charging dock.
    #[serde(default)]
    pub dock: Option<QuatPose>,
    /// Visiting order (names may repeat); default: all landmarks by name.
    #[serde(default)]
    pub patrol_order: Vec<String>,
    /// Battery thresholds.
    #[serde(default, rename = "battery_voltage_thresholds_v")]
    pub battery: Option<BatteryThresholds>,
}

/// Errors in a landmarks or people file.
#[derive(Debug, thiserror::Error)]
pub enum LandmarkError {
    /// Malformed landmarks JSON.
    #[error("landmarks JSON")]
    Json(#[from] serde_json::Error),
    /// A value is out of range or a name is unknown.
    #[error("landmarks: {0}")]
    Invalid(String),
    /// Malformed people JSON.
    #[error("people JSON")]
    PeopleJson(#[source] serde_json::Error),
    /// A person's values are invalid (a non-finite position).
    #[error("{0}")]
    InvalidPerson(String),
    /// A person placed where nobody can be: outside the map, in a wall or in unknown space.
    #[error("person {name} at ({x_m:.2}, {y_m:.2}) m is {reason}")]
    PersonMisplaced {
        /// The person's name.
        name: String,
        /// The position given, x, metres (map frame).
        x_m: f64,
        /// y, metres.
        y_m: f64,
        /// Where it is: outside the map (with its extent), in an occupied cell, in unknown space.
        reason: String,
    },
}

impl Landmarks {
    /// Parses and checks a landmarks file.
    pub fn from_json(text: &str) -> Result<Self, LandmarkError> {
        let l: Self = serde_json::from_str(text)?;
        let finite = |p: &QuatPose| p.x.is_finite() && p.y.is_finite() && p.qz.is_finite() && p.qw.is_finite() && p.qz.hypot(p.qw) > 1e-6;
        for (name, p) in &l.landmarks {
            if !finite(p) {
                return Err(LandmarkError::Invalid(format!("landmark {name} has a non-finite or zero quaternion pose")));
            }
        }
        for p in [l.home, l.dock].iter().flatten() {
            if !finite(p) {
                return Err(LandmarkError::Invalid("home or dock pose is not finite".into()));
            }
        }
        if let Some(name) = l.patrol_order.iter().find(|n| !l.landmarks.contains_key(*n)) {
            return Err(LandmarkError::Invalid(format!("patrol order names unknown landmark `{name}`")));
        }
        if let Some(b) = l.battery
            && !(b.go_dock_below.is_finite() && b.resume_above.is_finite() && b.go_dock_below <= b.resume_above)
        {
            return Err(LandmarkError::Invalid("battery thresholds need go_dock_below <= resume_above".into()));
        }
        if l.landmarks.is_empty() {
            return Err(LandmarkError::Invalid("no landmarks".into()));
        }
        Ok(l)
    }

    /// The order to visit: the file's patrol order, else every landmark by name.
    pub fn order(&self) -> Vec<String> {
        if self.patrol_order.is_empty() { self.landmarks.keys().cloned().collect() } else { self.patrol_order.clone() }
    }
}

/// A person's state in a simulated world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PersonState {
    /// Standing, walking or sitting.
    Upright,
    /// Lying on the floor.
    Fallen,
}

/// A person placed in a simulated world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PersonSpec {
    /// Name, for logs.
    pub name: String,
    /// x, metres (map frame).
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Upright or fallen.
    pub state: PersonState,
}

/// Parses a people file: `[{"name", "x", "y", "state": "upright" | "fallen"}]`.
///
/// Where they stand is checked against a world by [`crate::World::check_people`].
pub fn people_from_json(text: &str) -> Result<Vec<PersonSpec>, LandmarkError> {
    let people: Vec<PersonSpec> = serde_json::from_str(text).map_err(LandmarkError::PeopleJson)?;
    if let Some(p) = people.iter().find(|p| !(p.x.is_finite() && p.y.is_finite())) {
        return Err(LandmarkError::InvalidPerson(format!("person {} has a non-finite position", p.name)));
    }
    Ok(people)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn parses_the_robot_shape() {
        let text = r#"{"landmarks": {"A": {"x": 0.0, "y": 0.0, "qz": 0.0, "qw": 1.0}, "B": {"x": 2.0, "y": -1.0, "qz": 1.0, "qw": 0.0}},
            "dock": {"x": 0.02, "y": 0.5, "qz": 0.708, "qw": 0.708}, "patrol_order": ["A", "B", "A"],
            "battery_voltage_thresholds_v": {"go_dock_below": 11.3, "resume_above": 11.4}}"#;
        let l = Landmarks::from_json(text).unwrap();
        assert_eq!(l.order(), vec!["A", "B", "A"]);
        assert!((l.landmarks["B"].pose().theta_rad.abs() - std::f64::consts::PI).abs() < 1e-9);
        assert!((l.dock.unwrap().pose().theta_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-3);
        assert!(Landmarks::from_json(&text.replace("\"A\", \"B\", \"A\"", "\"Z\"")).is_err());
        assert!(Landmarks::from_json("{\"landmarks\": {}}").is_err());
        assert!(people_from_json(r#"[{"name": "p", "x": 1, "y": 2, "state": "fallen"}]"#).unwrap()[0].state == PersonState::Fallen);
        assert!(people_from_json(r#"[{"name": "p", "x": 1, "y": 2, "state": "asleep"}]"#).is_err());
    }

    #[test]
    fn people_errors_name_the_people_file() {
        // Regression (#13): a malformed people file was reported as "landmarks JSON".
        let e = people_from_json(r#"[{"name": "p", "x": 1}]"#).unwrap_err();
        assert!(matches!(e, LandmarkError::PeopleJson(_)));
        assert_eq!(e.to_string(), "people JSON");
        assert!(std::error::Error::source(&e).is_some());
        let e = people_from_json(r#"{"landmarks": {}}"#).unwrap_err();
        assert!(matches!(e, LandmarkError::PeopleJson(_)), "{e:?}");
    }

    proptest! {
        #[test]
        fn parsers_never_panic(s in "\\PC{0,200}") {
            let _ = Landmarks::from_json(&s);
            let _ = people_from_json(&s);
        }
    }
}
