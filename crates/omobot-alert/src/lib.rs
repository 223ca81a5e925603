//! Alerts that reach the responders: what happened (fall, person not found, room unreachable,
//! robot fault), where and when, the persons' verdicts and the annotated picture; delivered by
//! email through SMTP, as `.eml` files, or to a writer, through a durable on-disk outbox that
//! writes every alert before any send is tried, retries with backoff, and keeps a per-kind
//! cooldown so one fallen person does not send an email per frame.

pub mod alert;
pub mod message;
pub mod outbox;
pub mod sink;

pub use alert::{Alert, AlertKind, PersonVerdict, RobotPosition};
pub use outbox::{Enqueued, FlushReport, Outbox, OutboxError, RetryPolicy};
pub use sink::{AlertSink, EmlDirSink, MailSettings, SinkError, SmtpSink, WriterSink, credentials_from};
