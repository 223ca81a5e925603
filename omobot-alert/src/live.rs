//! Alerts raised while a robot runs (the patrol's fall alert, a round's closing alerts, the watch's
//! falls): [`CourierAlerts`] stores each in a running [`Courier`](crate::Courier)'s durable outbox,
//! to one route, and says what became of it in words a log or an event can carry.

use crate::Alert;
use crate::courier::{CourierHandle, Raised};
use crate::outbox::error_chain;
use crate::sink::SinkSpec;

/// Where a run's alerts go: a running courier and the route they are sent on.
#[derive(Clone)]
pub struct CourierAlerts {
    /// The courier's handle.
    pub courier: CourierHandle,
    /// Recipients and server.
    pub route: SinkSpec,
}

impl CourierAlerts {
    /// Alerts into `courier`, to `route`.
    pub fn new(courier: CourierHandle, route: SinkSpec) -> Self {
        Self { courier, route }
    }

    /// Stores `alert` (and its image) in the outbox to be sent beside the caller: where it is
    /// kept (queued, or merged into the same event still waiting), or why it could not be stored
    /// (the error with its causes, [`error_chain`]).
    pub fn raise(&self, alert: &Alert, image: Option<&[u8]>) -> Result<Raised, String> {
        self.courier.raise(alert, image, &self.route).map_err(|e| error_chain(&e))
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;
    use crate::{AlertKind, Courier, CourierConfig, Store, default_sink_factory};

    #[test]
    fn an_alert_is_stored_in_the_outbox_and_a_bad_route_says_why_in_words() {
        let dir = tempfile::tempdir().unwrap();
        let outbox = dir.path().join("outbox");
        let mut config = CourierConfig::new(&outbox);
        config.fallback_dir = Some(dir.path().join("fallback"));
        let courier = Courier::start(config, default_sink_factory()).unwrap();
        let route = SinkSpec::eml(vec!["responder@example.org".into()], &dir.path().join("alerts"));
        let alerts = CourierAlerts::new(courier.handle(), route);
        let alert = Alert::new(AlertKind::PersonNotFound, 1.0e9);
        let raised = alerts.raise(&alert, None).unwrap();
        assert_eq!(raised.store, Store::Outbox(outbox));
        let bad = CourierAlerts::new(courier.handle(), SinkSpec::eml(vec!["not an address".into()], &dir.path().join("alerts")));
        let why = bad.raise(&alert, None).unwrap_err();
        assert!(why.starts_with("alert route") && why.contains("not an address"), "{why}");
        assert!(courier.wait_idle(Duration::from_secs(10)));
        assert!(courier.shutdown(Duration::from_secs(1)).kept.is_empty());
    }
}
