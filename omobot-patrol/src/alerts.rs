//! Alerts from a round: the fall alert, raised through an [`AlertRaiser`] the moment the views
//! confirm a fall (with the robot's pose and heading then, the person's map position, the nearest
//! landmark, every person's verdict and the decisive frame), and the round's other outcomes that
//! need a human, turned into alerts when the round ends ([`alerts_for`]).

use omobot_alert::{Alert, AlertKind, RobotPosition};

use crate::landmarks::Landmarks;
use crate::observe::Observation;
use crate::report::{RoundOutcome, RoundReport};

/// Raises alerts the moment the mission decides them (e.g. into an [`omobot_alert::Courier`]).
/// It must not wait on a mail server: the robot is driving.
pub trait AlertRaiser {
    /// Raises `alert` with its image; says in words what happened (queued, merged, kept where),
    /// or why it could not be raised (the alert is then raised again when the round ends).
    fn raise(&mut self, alert: &Alert, image: Option<&[u8]>) -> Result<String, String>;
}

/// The landmark nearest to (x, y), metres.
fn nearest_landmark(landmarks: &Landmarks, x_m: f64, y_m: f64) -> Option<String> {
    landmarks
        .landmarks
        .iter()
        .map(|(name, q)| (name, (q.x - x_m).hypot(q.y - y_m)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(name, _)| name.clone())
}

/// The alert for a fall confirmed in round `round` while searching `landmark`, from the decisive
/// observation `seen`.
pub(crate) fn fall_alert(round: usize, landmark: &str, seen: &Observation, landmarks: &Landmarks, time_unix_s: f64) -> Alert {
    let (x_m, y_m, theta_rad) = seen.record.pose;
    let (px, py) = seen.person_position.map_or((x_m, y_m), |p| (p.x_m, p.y_m));
    let place = nearest_landmark(landmarks, px, py).unwrap_or_else(|| landmark.to_string());
    let mut alert = Alert::new(AlertKind::Fall, time_unix_s);
    alert.id = format!("{}-r{round}-fall", alert.id);
    alert.position = Some(RobotPosition { x_m, y_m, theta_rad, place: Some(place) });
    alert.person_position = seen.person_position;
    alert.persons = seen.persons.clone();
    alert.image_name = Some(
        seen.record
            .annotated
            .as_ref()
            .and_then(|f| f.file_name())
            .map_or_else(|| "frame.png".to_string(), |n| n.to_string_lossy().into_owned()),
    );
    alert
}

/// The alerts a round raises when it ends: the fall alert if it could not be raised when the fall
/// was confirmed, "person not found", a robot fault, a robot stranded away from its dock, and one
/// per unreachable landmark. `time_unix_s` stamps them.
pub fn alerts_for(report: &RoundReport, time_unix_s: f64) -> Vec<Alert> {
    let mut out = Vec::new();
    if let Some(fall) = &report.fall_alert
        && report.fall_alert_raised.is_none()
    {
        out.push(fall.clone());
    }
    // These are about the round as a whole: no robot position is given (the robot is back at its
    // dock by now, which is not where anything happened); a room alert names its landmark.
    let mut add = |kind: AlertKind| {
        let mut a = Alert::new(kind, time_unix_s);
        a.id = format!("{}-r{}-{}", a.id, report.round, out.len());
        out.push(a);
    };
    match &report.outcome {
        RoundOutcome::PersonNotFound => add(AlertKind::PersonNotFound),
        RoundOutcome::LandmarkUnreachable { landmark } => add(AlertKind::RoomUnreachable { landmark: landmark.clone() }),
        RoundOutcome::RobotFault { message } => add(AlertKind::RobotFault { message: message.clone() }),
        RoundOutcome::PersonFallen { .. } | RoundOutcome::PersonOk { .. } | RoundOutcome::AbortedForBattery => {}
    }
    if let Some(why) = &report.stranded {
        add(AlertKind::RobotFault { message: why.clone() });
    }
    for l in &report.unreachable {
        if !matches!(&report.outcome, RoundOutcome::LandmarkUnreachable { landmark } if landmark == l) {
            add(AlertKind::RoomUnreachable { landmark: l.clone() });
        }
    }
    out
}
