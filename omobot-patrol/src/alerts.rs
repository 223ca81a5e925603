//! Round outcomes that need a human, as alerts for `omobot-alert`'s outbox.

use omobot_alert::{Alert, AlertKind, RobotPosition};

use crate::report::{RoundOutcome, RoundReport};

/// The alerts a round raises: its outcome when it needs a human (fall, not found, unreachable),
/// plus one per other unreachable landmark. `time_unix_s` stamps them.
pub fn alerts_for(report: &RoundReport, time_unix_s: f64) -> Vec<Alert> {
    let last = report.trajectory.last().copied();
    let position = |place: Option<String>| last.map(|(_, x, y)| RobotPosition { x_m: x, y_m: y, theta_rad: 0.0, place });
    let mut out = Vec::new();
    let mut add = |kind: AlertKind, place: Option<String>, image: Option<String>| {
        let mut a = Alert::new(kind, time_unix_s);
        a.id = format!("{}-r{}-{}", a.id, report.round, out.len());
        a.position = position(place);
        a.image_name = image;
        out.push(a);
    };
    match &report.outcome {
        RoundOutcome::PersonFallen { landmark, frame, .. } => add(
            AlertKind::Fall,
            Some(landmark.clone()),
            frame.as_ref().and_then(|f| f.file_name()).map(|n| n.to_string_lossy().into_owned()),
        ),
        RoundOutcome::PersonNotFound => add(AlertKind::PersonNotFound, None, None),
        RoundOutcome::LandmarkUnreachable { landmark } => {
            add(AlertKind::RoomUnreachable { landmark: landmark.clone() }, Some(landmark.clone()), None)
        }
        RoundOutcome::PersonOk { .. } | RoundOutcome::AbortedForBattery => {}
    }
    for l in &report.unreachable {
        if !matches!(&report.outcome, RoundOutcome::LandmarkUnreachable { landmark } if landmark == l) {
            add(AlertKind::RoomUnreachable { landmark: l.clone() }, Some(l.clone()), None);
        }
    }
    out
}
