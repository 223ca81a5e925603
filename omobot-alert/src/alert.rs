//! The alert record.

use serde::{Deserialize, Serialize};

/// What happened.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum AlertKind {
    /// The watched person was found fallen.
    Fall,
    /// A patrol round ended without finding the person.
    PersonNotFound,
    /// A room could not be reached.
    RoomUnreachable {
        /// The landmark that could not be reached.
        landmark: String,
    },
    /// The robot itself needs attention.
    RobotFault {
        /// What is wrong.
        message: String,
    },
}

impl AlertKind {
    /// The cooldown key: alerts with the same key within the cooldown are one event.
    pub fn cooldown_key(&self) -> String {
        match self {
            Self::Fall => "fall".into(),
            Self::PersonNotFound => "person_not_found".into(),
            Self::RoomUnreachable { landmark } => format!("room_unreachable:{landmark}"),
            Self::RobotFault { message } => format!("robot_fault:{message}"),
        }
    }

    /// A short headline in plain words.
    pub fn headline(&self) -> String {
        match self {
            Self::Fall => "A fall was detected".into(),
            Self::PersonNotFound => "The person was not found".into(),
            Self::RoomUnreachable { landmark } => format!("The robot could not reach {landmark}"),
            Self::RobotFault { message } => format!("The robot needs attention: {message}"),
        }
    }
}

/// Where the robot was (map frame).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotPosition {
    /// x, metres.
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// Heading, radians.
    pub theta_rad: f64,
    /// A name for the place (landmark or room), if known.
    pub place: Option<String>,
}

/// Where the person was estimated to be (map frame): the bearing of their box centre from the
/// camera and the LiDAR range along it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PersonPosition {
    /// x, metres.
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// Range from the robot, metres.
    pub range_m: f64,
    /// Bearing from the robot's heading (counter-clockwise), radians.
    pub bearing_rad: f64,
}

/// One person's verdict in the decisive frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PersonVerdict {
    /// Detection score.
    pub score: f32,
    /// Fallen, not fallen, or not judged (`None`).
    pub fallen: Option<bool>,
}

/// An alert.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Alert {
    /// Unique id (also the outbox file name).
    pub id: String,
    /// What happened.
    pub kind: AlertKind,
    /// When, seconds since the Unix epoch (UTC).
    pub time_unix_s: f64,
    /// Where the robot was.
    pub position: Option<RobotPosition>,
    /// Where the person was (the fallen one, for a fall), if it could be estimated.
    #[serde(default)]
    pub person_position: Option<PersonPosition>,
    /// The persons' verdicts.
    pub persons: Vec<PersonVerdict>,
    /// File name to give the attached image (e.g. `frame.png`).
    pub image_name: Option<String>,
    /// Repeats of the same event merged into this alert while it waited (see the outbox's cooldown).
    #[serde(default)]
    pub repeats: u32,
    /// When the last repeat was seen, seconds since the Unix epoch.
    #[serde(default)]
    pub last_seen_unix_s: Option<f64>,
}

impl Alert {
    /// A new alert with an id made from its time and kind (unique within a process per millisecond
    /// and kind; callers that raise several alerts of one kind in one millisecond pass their own id).
    pub fn new(kind: AlertKind, time_unix_s: f64) -> Self {
        let ms = (time_unix_s.max(0.0) * 1000.0) as u64;
        let key: String = kind.cooldown_key().chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '-' }).take(40).collect();
        Self {
            id: format!("{ms:013}-{key}"),
            kind,
            time_unix_s,
            position: None,
            person_position: None,
            persons: Vec::new(),
            image_name: None,
            repeats: 0,
            last_seen_unix_s: None,
        }
    }
}
