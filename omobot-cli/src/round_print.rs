//! Printing what a patrol round raised and what the courier did with it: shared by `omobot
//! patrol` and the `omobot-robot` service binary.

use omobot_alert::{Alert, CourierEvent, Raised};

/// One line per alert a round raised: queued (with its id) or merged, degraded (loudly), or
/// not raised and why.
pub fn print_alerts(alerts: &[(Alert, Result<Raised, String>)]) {
    for (alert, raised) in alerts {
        match raised {
            Ok(raised) if raised.is_degraded() => eprintln!("  ALERT {}: {raised}", alert.kind.headline()),
            Ok(raised) => println!("  alert {}: {}: {raised}", alert.id, alert.kind.headline()),
            Err(why) => eprintln!("  ALERT NOT RAISED: {}: {why}", alert.kind.headline()),
        }
    }
}

/// One line per courier event: delivered, failed (kept for a retry) or an unreadable outbox file.
pub fn print_deliveries(events: &[CourierEvent]) {
    for e in events {
        match e {
            CourierEvent::Delivered { id, via } => println!("  alert {id} delivered via {via}"),
            CourierEvent::Failed { id, why, .. } => eprintln!("  alert {id} not delivered yet: {why} (kept, retried)"),
            CourierEvent::Unreadable { path } => eprintln!("  unreadable outbox file {} (left in place)", path.display()),
        }
    }
}
