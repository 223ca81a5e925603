//! Printing what a patrol round raised and what the courier did with it: shared by `omobot
//! patrol`, `omobot ros` and the `omobot-robot` service binary.

use omobot_alert::{Alert, CourierEvent, Raised, ShutdownReport};
use omobot_patrol::RoundSummary;

/// A finished round: its outcome, times, distance, frames and log; the round's events when
/// `with_events`; then what it raised and what the courier delivered.
pub fn print_round(s: &RoundSummary, with_events: bool) {
    let r = &s.report;
    println!(
        "round {}: {} — {:.0} s ({:.0} s charging), {:.1} m, {} frame(s), {:.1} s wall; log {}",
        r.round,
        r.outcome.name(),
        r.ended_s - r.started_s,
        r.charged_s,
        r.distance_m,
        r.frames.len(),
        s.wall_s,
        s.log_path.display()
    );
    if with_events {
        for (t, e) in &r.events {
            println!("  {t:>7.1} s  {e}");
        }
    }
    print_alerts(&s.alerts);
    print_deliveries(&s.deliveries);
}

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

/// What stopping the courier left: its last deliveries, then each alert kept in a folder for
/// the next run, being sent at the stop, or (loudly) saved nowhere.
pub fn print_shutdown(left: &ShutdownReport) {
    print_deliveries(&left.events);
    for (dir, id) in &left.kept {
        println!("alert {id} kept in {} (sent by the next run or `omobot alert flush`)", dir.display());
    }
    for id in &left.in_flight {
        println!("alert {id} was being sent at the stop (kept in the outbox)");
    }
    for alert in &left.unsaved {
        eprintln!("LOST: alert {} ({}) could be neither delivered nor written to any folder", alert.id, alert.kind.headline());
    }
}
