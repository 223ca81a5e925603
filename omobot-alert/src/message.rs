//! Turning an alert into an email: a subject and body in plain words and the image attached.

use std::time::{Duration, SystemTime, UNIX_EPOCH};

use lettre::Message;
use lettre::message::header::ContentType;
use lettre::message::{Attachment, Mailbox, MultiPart, SinglePart};

use crate::alert::Alert;

/// The time as an RFC 7231 date (`Sun, 13 Dec 2026 09:30:00 GMT`).
pub fn format_time(time_unix_s: f64) -> String {
    let t = UNIX_EPOCH + Duration::from_secs_f64(time_unix_s.max(0.0));
    httpdate::fmt_http_date(t)
}

/// The subject line.
pub fn subject(alert: &Alert) -> String {
    let place = alert.position.as_ref().and_then(|p| p.place.as_deref()).map(|p| format!(" near {p}")).unwrap_or_default();
    format!("[omobot] {}{place} at {}", alert.kind.headline(), format_time(alert.time_unix_s))
}

/// The plain-text body.
pub fn body(alert: &Alert) -> String {
    let mut s = format!("{}.\n\nWhen: {}\n", alert.kind.headline(), format_time(alert.time_unix_s));
    match &alert.position {
        Some(p) => {
            let place = p.place.as_deref().map(|n| format!("{n}, ")).unwrap_or_default();
            s += &format!("Where: {place}x = {:.2} m, y = {:.2} m on the robot's map\n", p.x_m, p.y_m);
        }
        None => s += "Where: unknown\n",
    }
    if !alert.persons.is_empty() {
        s += "\nPersons seen:\n";
        for (i, p) in alert.persons.iter().enumerate() {
            let v = match p.fallen {
                Some(true) => "FALLEN",
                Some(false) => "not fallen",
                None => "unsure",
            };
            s += &format!("  {}. {v} (confidence {:.0} %)\n", i + 1, p.score * 100.0);
        }
    }
    if alert.image_name.is_some() {
        s += "\nThe robot's picture is attached.\n";
    }
    s += "\nPlease check on them. This message was sent by the omobot home robot.\n";
    s
}

/// Builds the email; `image` is attached as PNG under the alert's image name.
pub fn build(alert: &Alert, from: &Mailbox, to: &[Mailbox], image: Option<&[u8]>) -> Result<Message, lettre::error::Error> {
    let mut builder = Message::builder()
        .from(from.clone())
        .subject(subject(alert))
        .date(UNIX_EPOCH + Duration::from_secs_f64(alert.time_unix_s.max(0.0)));
    for m in to {
        builder = builder.to(m.clone());
    }
    let text = SinglePart::plain(body(alert));
    match image {
        Some(bytes) => {
            let name = alert.image_name.clone().unwrap_or_else(|| "frame.png".into());
            let png = ContentType::parse("image/png").unwrap_or(ContentType::TEXT_PLAIN);
            builder.multipart(MultiPart::mixed().singlepart(text).singlepart(Attachment::new(name).body(bytes.to_vec(), png)))
        }
        None => builder.singlepart(text),
    }
}

/// Seconds since the Unix epoch now.
pub fn now_unix_s() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::alert::{AlertKind, PersonVerdict, RobotPosition};

    #[test]
    fn subject_and_body_say_what_where_when() {
        let mut a = Alert::new(AlertKind::Fall, 1_796_000_000.0);
        a.position = Some(RobotPosition { x_m: 2.5, y_m: -1.9, theta_rad: 0.0, place: Some("landmark B".into()) });
        a.persons = vec![PersonVerdict { score: 0.91, fallen: Some(true) }];
        a.image_name = Some("frame.png".into());
        let s = subject(&a);
        assert!(s.contains("A fall was detected") && s.contains("near landmark B") && s.contains("GMT"), "{s}");
        let b = body(&a);
        assert!(b.contains("x = 2.50 m") && b.contains("FALLEN (confidence 91 %)") && b.contains("attached"), "{b}");
    }
}
