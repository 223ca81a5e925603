//! The mission node's alerts, raised as `omobot patrol` raises them: each goes into omobot-alert's
//! durable outbox first (an [`omobot_alert::CourierAlerts`] on the route and courier of
//! [`omobot_patrol::AlertSection::start`]), and only then is it published as an event, whose
//! `detail` is the alert with what the outbox did: `kept` (stored in a folder until delivered),
//! `store` (`outbox`, `fallback` or `memory`), `outbox_id` (the entry it is kept as: its own id, or
//! the waiting alert it was merged into) and `raised` (in words), or `not_raised` (why it could not
//! be stored). When the rounds are over the courier is shut down ([`finish`]): what is not
//! delivered by then stays in the outbox.

use std::time::Duration;

use omobot_alert::{Alert, Courier, CourierEvent, Enqueued, Raised, ShutdownReport, Store};

use crate::error::RosError;

/// An alert event's `detail`: the alert's JSON with what the outbox did with it.
pub(crate) fn detail(alert: &Alert, raised: &Result<Raised, String>) -> Result<serde_json::Value, RosError> {
    let mut value = serde_json::to_value(alert).map_err(RosError::Json)?;
    let Some(fields) = value.as_object_mut() else {
        return Err(RosError::invalid("alert event", "an alert is not a JSON object"));
    };
    match raised {
        Ok(raised) => {
            let store = match raised.store {
                Store::Outbox(_) => "outbox",
                Store::Fallback { .. } => "fallback",
                Store::Memory { .. } => "memory",
            };
            let (Enqueued::Queued(id) | Enqueued::Suppressed(id)) = &raised.enqueued;
            fields.insert("kept".into(), (store != "memory").into());
            fields.insert("store".into(), store.into());
            fields.insert("outbox_id".into(), id.clone().into());
            fields.insert("raised".into(), raised.to_string().into());
        }
        Err(why) => {
            fields.insert("kept".into(), false.into());
            fields.insert("not_raised".into(), why.clone().into());
        }
    }
    Ok(value)
}

/// Ends `courier` once no alert will be raised any more: after rounds that all ran, the alerts
/// being sent get up to `wait` first; deliveries still running then get `grace`, and what is not
/// delivered stays in the outbox. The deliveries that ended during the run, and the shutdown's
/// report (kept, in flight, unsaved).
pub(crate) fn finish(courier: Courier, wait: Option<Duration>, grace: Duration) -> (Vec<CourierEvent>, ShutdownReport) {
    if let Some(wait) = wait {
        courier.wait_idle(wait);
    }
    let deliveries = courier.events();
    (deliveries, courier.shutdown(grace))
}

#[cfg(test)]
mod tests {
    use omobot_alert::{AlertKind, CourierAlerts};
    use omobot_patrol::AlertSection;

    use super::*;

    #[test]
    fn an_alert_is_kept_in_the_outbox_before_its_event_says_so_and_left_there_at_the_end() {
        let dir = tempfile::tempdir().unwrap();
        // An SMTP server nobody listens on: nothing is delivered, everything is kept.
        let section = AlertSection { to: vec!["responder@example.org".into()], smtp_url: Some("smtp://127.0.0.1:1".into()) };
        let (courier, route) = section.start(dir.path(), Some(&dir.path().join("fallback")), None).unwrap();
        let alerts = CourierAlerts::new(courier.handle(), route);
        let alert = Alert::new(AlertKind::PersonNotFound, 1.0e9);
        let raised = alerts.raise(&alert, None);
        let outbox = dir.path().join("outbox");
        assert!(std::fs::read_dir(&outbox).unwrap().count() > 0, "stored at once");
        let d = detail(&alert, &raised).unwrap();
        assert_eq!((d["kept"].as_bool(), d["store"].as_str()), (Some(true), Some("outbox")), "{d}");
        assert_eq!(d["id"], alert.id.as_str());
        assert_eq!(d["outbox_id"], alert.id.as_str());
        assert!(d["raised"].as_str().unwrap().starts_with("queued as"), "{d}");
        let (_, left) = finish(courier, None, Duration::from_millis(100));
        assert!(left.unsaved.is_empty(), "{left:?}");
        assert!(left.kept.iter().any(|(d, id)| d == &outbox && id == &alert.id), "{left:?}");
        // An alert that could not be stored says so.
        let failed = detail(&alert, &Err("no folder".into())).unwrap();
        assert_eq!((failed["kept"].as_bool(), failed["not_raised"].as_str()), (Some(false), Some("no folder")));
    }
}
