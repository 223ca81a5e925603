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
            s += &format!(
                "Where: {place}robot at x = {:.2} m, y = {:.2} m on the robot's map, heading {:.0}°\n",
                p.x_m,
                p.y_m,
                p.theta_rad.to_degrees()
            );
        }
        None => s += "Where: unknown\n",
    }
    if let Some(p) = &alert.person_position {
        s += &format!(
            "The person: about x = {:.2} m, y = {:.2} m ({:.1} m from the robot, {:.0}° {})\n",
            p.x_m,
            p.y_m,
            p.range_m,
            p.bearing_rad.to_degrees().abs(),
            if p.bearing_rad >= 0.0 { "to its left" } else { "to its right" }
        );
    }
    if alert.repeats > 0 {
        let last = alert.last_seen_unix_s.map(|t| format!(", last at {}", format_time(t))).unwrap_or_default();
        s += &format!("Seen again {} time(s) since{last}.\n", alert.repeats);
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

/// The MIME type of image bytes, from their signature: `image/png`, `image/jpeg`, else
/// `application/octet-stream`.
///
/// ```
/// assert_eq!(omobot_alert::image_mime(b"\xFF\xD8\xFF\xE0rest"), "image/jpeg");
/// assert_eq!(omobot_alert::image_mime(b"\x89PNG\r\n\x1a\n"), "image/png");
/// assert_eq!(omobot_alert::image_mime(b"GIF89a"), "application/octet-stream");
/// ```
pub fn image_mime(bytes: &[u8]) -> &'static str {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        "image/png"
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        "image/jpeg"
    } else {
        "application/octet-stream"
    }
}

/// Builds the email; `image` is attached under the alert's image name with the MIME type its bytes
/// show ([`image_mime`]).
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
            let mime = image_mime(bytes);
            let default_name = match mime {
                "image/png" => "frame.png",
                "image/jpeg" => "frame.jpg",
                _ => "frame.bin",
            };
            let name = alert.image_name.clone().unwrap_or_else(|| default_name.into());
            let content_type = ContentType::parse(mime).unwrap_or(ContentType::TEXT_PLAIN);
            builder.multipart(MultiPart::mixed().singlepart(text).singlepart(Attachment::new(name).body(bytes.to_vec(), content_type)))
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

    #[test]
    fn regression_a_jpeg_attachment_is_not_labelled_png() {
        let jpeg = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/images/zidane.jpg")).unwrap();
        let a = Alert::new(AlertKind::Fall, 1_796_000_000.0);
        let from: Mailbox = "r <r@example.org>".parse().unwrap();
        let m = build(&a, &from, std::slice::from_ref(&from), Some(&jpeg)).unwrap();
        let text = String::from_utf8_lossy(&m.formatted()).into_owned();
        assert!(text.contains("Content-Type: image/jpeg") && !text.contains("image/png"), "{}", &text[..600.min(text.len())]);
        assert!(text.contains("frame.jpg"));
    }

    #[test]
    fn the_body_says_where_the_person_is_and_how_often_seen() {
        let mut a = Alert::new(AlertKind::Fall, 1_796_000_000.0);
        a.position = Some(RobotPosition { x_m: 1.0, y_m: 2.0, theta_rad: std::f64::consts::FRAC_PI_2, place: Some("kitchen".into()) });
        a.person_position = Some(crate::PersonPosition { x_m: 1.1, y_m: 3.5, range_m: 1.5, bearing_rad: -0.1 });
        a.repeats = 2;
        a.last_seen_unix_s = Some(1_796_000_060.0);
        let b = body(&a);
        assert!(b.contains("heading 90°") && b.contains("y = 3.50 m (1.5 m from the robot, 6° to its right)"), "{b}");
        assert!(b.contains("Seen again 2 time(s) since, last at"), "{b}");
    }
}
