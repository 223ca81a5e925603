//! What a round reports: its typed outcome, the landmark visits, the frames read, events, the
//! estimated trajectory, battery and distance.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// How a round ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum RoundOutcome {
    /// The person was found and judged not fallen.
    PersonOk {
        /// Where.
        landmark: String,
    },
    /// The person was found fallen, confirmed by at least two views.
    PersonFallen {
        /// Where.
        landmark: String,
        /// The annotated frame that decided it.
        frame: Option<PathBuf>,
        /// The photo the camera returned (simulator) for that frame.
        source: Option<PathBuf>,
    },
    /// Every landmark was visited and the person was not seen.
    PersonNotFound,
    /// The person was not seen, and this landmark could not be reached.
    LandmarkUnreachable {
        /// The first landmark that could not be reached.
        landmark: String,
    },
    /// The battery ran low; the robot docked and charged.
    AbortedForBattery,
    /// A board or sensor failed mid-round (e.g. the motor board stopped answering).
    RobotFault {
        /// What failed, with its causes.
        message: String,
    },
}

impl RoundOutcome {
    /// The outcome's name as the round log writes it (`person_ok`, `person_fallen`, …).
    pub fn name(&self) -> &'static str {
        match self {
            Self::PersonOk { .. } => "person_ok",
            Self::PersonFallen { .. } => "person_fallen",
            Self::PersonNotFound => "person_not_found",
            Self::LandmarkUnreachable { .. } => "landmark_unreachable",
            Self::AbortedForBattery => "aborted_for_battery",
            Self::RobotFault { .. } => "robot_fault",
        }
    }

    /// Whether a human should be told.
    pub fn needs_human(&self) -> bool {
        matches!(self, Self::PersonFallen { .. } | Self::PersonNotFound | Self::LandmarkUnreachable { .. } | Self::RobotFault { .. })
    }
}

/// A camera frame the detector read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// Time, seconds.
    pub t_s: f64,
    /// Landmark being searched.
    pub landmark: String,
    /// Estimated pose `T_map_robot` (x, y, θ).
    pub pose: (f64, f64, f64),
    /// Photo file (simulator).
    pub source: Option<PathBuf>,
    /// Persons found.
    pub persons: usize,
    /// Frame verdict: fallen, not fallen, or none judged.
    pub fallen: Option<bool>,
    /// Best person score.
    pub best_score: f32,
    /// Annotated copy, if written.
    pub annotated: Option<PathBuf>,
}

/// One landmark visit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Visit {
    /// The landmark.
    pub landmark: String,
    /// Reached it.
    pub reached: bool,
    /// Why not.
    pub reason: Option<String>,
    /// Time of arrival or giving up, seconds.
    pub t_s: f64,
}

/// Everything about one round.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoundReport {
    /// Round number (from 1).
    pub round: usize,
    /// How it ended.
    pub outcome: RoundOutcome,
    /// Start time, seconds.
    pub started_s: f64,
    /// End time (back at the dock or home), seconds.
    pub ended_s: f64,
    /// Visits in order.
    pub visits: Vec<Visit>,
    /// Landmarks that could not be reached.
    pub unreachable: Vec<String>,
    /// Frames read.
    pub frames: Vec<FrameRecord>,
    /// Notable events: (t, text).
    pub events: Vec<(f64, String)>,
    /// Estimated trajectory (t, x, y), every 0.5 s.
    pub trajectory: Vec<(f64, f64, f64)>,
    /// Battery voltage at the start and end, volts.
    pub battery_v: (f64, f64),
    /// Seconds spent charging.
    pub charged_s: f64,
    /// Distance driven (estimate), metres.
    pub distance_m: f64,
    /// The annotated frame that decided a fall, as PNG bytes (in memory, for the alert; not logged).
    #[serde(skip)]
    pub decisive_png: Option<Vec<u8>>,
    /// The fall alert, built when the views confirmed the fall.
    #[serde(default)]
    pub fall_alert: Option<omobot_alert::Alert>,
    /// What the alert raiser said when the fall alert was raised at once (`None`: not raised yet;
    /// [`crate::alerts_for`] then includes it with the round's other alerts).
    #[serde(default)]
    pub fall_alert_raised: Option<String>,
    /// Why the robot could not get back to its dock at the end of the round, if it could not.
    #[serde(default)]
    pub stranded: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_the_logged_tags() {
        let all = [
            RoundOutcome::PersonOk { landmark: "a".into() },
            RoundOutcome::PersonFallen { landmark: "a".into(), frame: None, source: None },
            RoundOutcome::PersonNotFound,
            RoundOutcome::LandmarkUnreachable { landmark: "a".into() },
            RoundOutcome::AbortedForBattery,
            RoundOutcome::RobotFault { message: "x".into() },
        ];
        for o in all {
            assert_eq!(serde_json::to_value(&o).unwrap()["outcome"], o.name());
        }
    }
}
