//! Alerts that reach the responders: what happened (fall, person not found, room unreachable,
//! robot fault), where and when, the persons' verdicts and the annotated picture; delivered by
//! email through SMTP, as `.eml` files, or to a writer, through a durable on-disk outbox that
//! writes every alert (with its recipients) before any send is tried, retries with backoff, and
//! merges repeats of an event that still waits so one fallen person does not send an email per
//! frame. [`Courier`] sends beside the caller: raising an alert only writes local files.

mod alert;
mod courier;
mod live;
mod message;
mod outbox;
mod sink;
mod smtp_url;

pub use alert::{Alert, AlertKind, PersonPosition, PersonVerdict, RobotPosition};
pub use courier::{
    Courier, CourierConfig, CourierError, CourierEvent, CourierHandle, MAX_MEMORY_ALERTS, MAX_PARALLEL_DELIVERIES, Raised, ShutdownReport,
    SinkFactory, Store, default_fallback_dir, default_sink_factory, deliver_pending, flush_routed,
};
pub use live::CourierAlerts;
pub use message::{body, build as build_email, format_time, image_mime, now_unix_s, subject};
pub use outbox::{
    DueAlerts, Enqueued, FlushReport, MAX_ALERT_IMAGE_BYTES, MAX_OUTBOX_ENTRIES, Outbox, OutboxError, Pending, RetryPolicy, error_chain,
};
pub use sink::{
    AlertSink, DEFAULT_FROM, DEFAULT_SMTP_TIMEOUT_S, EmlDirSink, MailSettings, SMTP_PASSWORD_ENV, SMTP_USER_ENV, SinkError, SinkSpec,
    SmtpSink, WriterSink, credentials_from, sink_for,
};
pub use smtp_url::{SmtpSecurity, SmtpUrl, SmtpUrlError};
