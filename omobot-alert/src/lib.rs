//! Alerts that reach the responders: what happened (fall, person not found, room unreachable,
//! robot fault), where and when, the persons' verdicts and the annotated picture; delivered by
//! email through SMTP, as `.eml` files, or to a writer, through a durable on-disk outbox that
//! writes every alert before any send is tried, retries with backoff, and keeps a per-kind
//! cooldown so one fallen person does not send an email per frame.

mod alert;
mod message;
mod outbox;
mod sink;

pub use alert::{Alert, AlertKind, PersonVerdict, RobotPosition};
pub use message::{body, build as build_email, format_time, now_unix_s, subject};
pub use outbox::{Enqueued, FlushReport, Outbox, OutboxError, RetryPolicy};
pub use sink::{
    AlertSink, DEFAULT_FROM, EmlDirSink, MailSettings, SMTP_PASSWORD_ENV, SMTP_USER_ENV, SinkError, SinkSpec, SmtpSink, WriterSink,
    credentials_from, sink_for,
};
