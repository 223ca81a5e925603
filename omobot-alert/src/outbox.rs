//! The durable outbox: each alert is written atomically (temporary file, fsync, rename) before
//! any send is tried, and removed only after a sink accepted it; failed sends are retried with
//! exponential backoff across outages and restarts. A cooldown per alert kind (and landmark)
//! merges repeats of one event, but a new kind of alert is never held back.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::alert::Alert;
use crate::sink::AlertSink;

/// Errors of the outbox itself (not of delivery, which is retried).
#[derive(Debug, thiserror::Error)]
pub enum OutboxError {
    /// A file operation failed.
    #[error("outbox {}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What failed.
        #[source]
        source: std::io::Error,
    },
    /// An entry could not be serialised.
    #[error("outbox {}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// What failed.
        #[source]
        source: serde_json::Error,
    },
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> OutboxError + '_ {
    move |source| OutboxError::Io { path: path.to_path_buf(), source }
}

fn json_err(path: &Path) -> impl Fn(serde_json::Error) -> OutboxError + '_ {
    move |source| OutboxError::Json { path: path.to_path_buf(), source }
}

/// An error and its causes in one line (`a: b: c`), as the outbox records a failed delivery.
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text += &format!(": {c}");
        cause = c.source();
    }
    text
}

/// Retry timing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RetryPolicy {
    /// Delay after the first failure, seconds.
    pub first_delay_s: f64,
    /// Longest delay, seconds.
    pub max_delay_s: f64,
    /// Repeats of one cooldown key within this many seconds are merged into the first alert.
    pub cooldown_s: f64,
}

impl Default for RetryPolicy {
    fn default() -> Self {
        Self { first_delay_s: 30.0, max_delay_s: 3600.0, cooldown_s: 600.0 }
    }
}

impl RetryPolicy {
    /// Delay before attempt `attempts + 1` after `attempts` failures.
    pub fn delay_s(&self, attempts: u32) -> f64 {
        (self.first_delay_s * 2f64.powi(attempts.saturating_sub(1).min(30) as i32)).min(self.max_delay_s)
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Entry {
    alert: Alert,
    has_image: bool,
    attempts: u32,
    next_attempt_unix_s: f64,
    last_error: Option<String>,
}

/// The result of [`Outbox::enqueue`].
#[derive(Debug, Clone, PartialEq)]
pub enum Enqueued {
    /// Written to the outbox.
    Queued(String),
    /// A repeat of an alert raised within the cooldown (its id); nothing new is sent.
    Suppressed(String),
}

impl std::fmt::Display for Enqueued {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Queued(id) => write!(f, "queued as {id}"),
            Self::Suppressed(id) => write!(f, "merged into {id} (same kind within the cooldown)"),
        }
    }
}

/// What a flush did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FlushReport {
    /// Ids delivered and removed.
    pub delivered: Vec<String>,
    /// Ids that failed this time (kept, retried later).
    pub failed: Vec<(String, String)>,
    /// Ids not yet due.
    pub deferred: Vec<String>,
    /// Outbox files that could not be read (kept on disk for a human).
    pub unreadable: Vec<PathBuf>,
}

/// An outbox folder.
#[derive(Debug, Clone)]
pub struct Outbox {
    dir: PathBuf,
    policy: RetryPolicy,
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutboxError> {
    let tmp = path.with_extension("tmp");
    let mut f = std::fs::File::create(&tmp).map_err(io_err(&tmp))?;
    f.write_all(bytes).map_err(io_err(&tmp))?;
    f.sync_all().map_err(io_err(&tmp))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(io_err(path))?;
    if let Some(parent) = path.parent()
        && let Ok(d) = std::fs::File::open(parent)
    {
        let _ = d.sync_all();
    }
    Ok(())
}

impl Outbox {
    /// Opens (creating) an outbox folder.
    pub fn open(dir: &Path, policy: RetryPolicy) -> Result<Self, OutboxError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        Ok(Self { dir: dir.to_path_buf(), policy })
    }

    fn entry_path(&self, id: &str) -> PathBuf {
        self.dir.join(format!("{id}.json"))
    }

    fn image_path(&self, id: &str) -> PathBuf {
        self.dir.join(format!("{id}.png"))
    }

    fn cooldown_path(&self) -> PathBuf {
        self.dir.join("cooldown.json")
    }

    fn cooldown(&self) -> BTreeMap<String, (f64, String)> {
        std::fs::read(self.cooldown_path()).ok().and_then(|b| serde_json::from_slice(&b).ok()).unwrap_or_default()
    }

    /// Writes an alert (and its image) to the outbox, unless an alert with the same cooldown key
    /// was queued less than the cooldown ago.
    pub fn enqueue(&self, alert: &Alert, image: Option<&[u8]>, now_unix_s: f64) -> Result<Enqueued, OutboxError> {
        let key = alert.kind.cooldown_key();
        let mut cooldown = self.cooldown();
        if let Some((t, id)) = cooldown.get(&key)
            && now_unix_s - t < self.policy.cooldown_s
        {
            return Ok(Enqueued::Suppressed(id.clone()));
        }
        if let Some(img) = image {
            write_atomic(&self.image_path(&alert.id), img)?;
        }
        let entry =
            Entry { alert: alert.clone(), has_image: image.is_some(), attempts: 0, next_attempt_unix_s: now_unix_s, last_error: None };
        let json = serde_json::to_vec_pretty(&entry).map_err(json_err(&self.entry_path(&alert.id)))?;
        write_atomic(&self.entry_path(&alert.id), &json)?;
        cooldown.insert(key, (now_unix_s, alert.id.clone()));
        let cj = serde_json::to_vec(&cooldown).map_err(json_err(&self.cooldown_path()))?;
        write_atomic(&self.cooldown_path(), &cj)?;
        Ok(Enqueued::Queued(alert.id.clone()))
    }

    /// Ids of the alerts waiting, oldest first.
    pub fn pending(&self) -> Result<Vec<String>, OutboxError> {
        let mut ids: Vec<String> = std::fs::read_dir(&self.dir)
            .map_err(io_err(&self.dir))?
            .flatten()
            .filter_map(|e| {
                let name = e.file_name().into_string().ok()?;
                let id = name.strip_suffix(".json")?;
                (id != "cooldown").then(|| id.to_string())
            })
            .collect();
        ids.sort();
        Ok(ids)
    }

    /// Tries every due alert once with `sink`.
    pub fn flush(&self, sink: &mut dyn AlertSink, now_unix_s: f64) -> Result<FlushReport, OutboxError> {
        self.flush_inner(sink, now_unix_s, false)
    }

    /// Tries every waiting alert once, due or not (a manual retry after fixing an outage).
    pub fn flush_all(&self, sink: &mut dyn AlertSink, now_unix_s: f64) -> Result<FlushReport, OutboxError> {
        self.flush_inner(sink, now_unix_s, true)
    }

    fn flush_inner(&self, sink: &mut dyn AlertSink, now_unix_s: f64, force: bool) -> Result<FlushReport, OutboxError> {
        let mut report = FlushReport::default();
        for id in self.pending()? {
            let path = self.entry_path(&id);
            let Some(mut entry) = std::fs::read(&path).ok().and_then(|b| serde_json::from_slice::<Entry>(&b).ok()) else {
                report.unreadable.push(path);
                continue;
            };
            if !force && entry.next_attempt_unix_s > now_unix_s {
                report.deferred.push(id);
                continue;
            }
            let image = if entry.has_image { std::fs::read(self.image_path(&id)).ok() } else { None };
            if entry.has_image && image.is_none() {
                report.unreadable.push(self.image_path(&id));
            }
            match sink.deliver(&entry.alert, image.as_deref()) {
                Ok(()) => {
                    std::fs::remove_file(&path).map_err(io_err(&path))?;
                    let _ = std::fs::remove_file(self.image_path(&id));
                    report.delivered.push(id);
                }
                Err(e) => {
                    entry.attempts += 1;
                    entry.next_attempt_unix_s = now_unix_s + self.policy.delay_s(entry.attempts);
                    let why = error_chain(&e);
                    entry.last_error = Some(why.clone());
                    let json = serde_json::to_vec_pretty(&entry).map_err(json_err(&path))?;
                    write_atomic(&path, &json)?;
                    report.failed.push((id, why));
                }
            }
        }
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::alert::AlertKind;
    use crate::sink::SinkError;

    struct Flaky {
        up: bool,
        got: Vec<(String, Option<Vec<u8>>)>,
    }

    impl AlertSink for Flaky {
        fn deliver(&mut self, alert: &Alert, image: Option<&[u8]>) -> Result<(), SinkError> {
            if !self.up {
                let refused = std::io::Error::new(std::io::ErrorKind::ConnectionRefused, "connection refused");
                return Err(SinkError::Delivery { sink: "flaky".into(), source: Box::new(refused) });
            }
            self.got.push((alert.id.clone(), image.map(<[u8]>::to_vec)));
            Ok(())
        }
        fn name(&self) -> String {
            "flaky".into()
        }
    }

    #[test]
    fn retries_with_backoff_and_survives_restart() {
        let dir = tempfile::tempdir().unwrap();
        let ob = Outbox::open(dir.path(), RetryPolicy::default()).unwrap();
        let a = Alert::new(AlertKind::Fall, 1000.0);
        assert_eq!(ob.enqueue(&a, Some(b"png-bytes"), 1000.0).unwrap(), Enqueued::Queued(a.id.clone()));
        let mut sink = Flaky { up: false, got: vec![] };
        let failed = ob.flush(&mut sink, 1000.0).unwrap().failed;
        assert_eq!(failed.len(), 1);
        // The cause is kept in the report.
        assert!(failed[0].1.contains("via flaky") && failed[0].1.contains("connection refused"), "{failed:?}");
        // Not due before the backoff has passed.
        assert_eq!(ob.flush(&mut sink, 1010.0).unwrap().deferred, vec![a.id.clone()]);
        // A restart: a new Outbox on the same folder still has it.
        let ob2 = Outbox::open(dir.path(), RetryPolicy::default()).unwrap();
        sink.up = true;
        let r = ob2.flush(&mut sink, 1031.0).unwrap();
        assert_eq!(r.delivered, vec![a.id.clone()]);
        assert_eq!(sink.got, vec![(a.id.clone(), Some(b"png-bytes".to_vec()))]);
        assert!(ob2.pending().unwrap().is_empty());
    }

    #[test]
    fn cooldown_merges_repeats_but_not_new_kinds() {
        let dir = tempfile::tempdir().unwrap();
        let ob = Outbox::open(dir.path(), RetryPolicy::default()).unwrap();
        let first = Alert::new(AlertKind::Fall, 100.0);
        ob.enqueue(&first, None, 100.0).unwrap();
        assert_eq!(ob.enqueue(&Alert::new(AlertKind::Fall, 101.0), None, 101.0).unwrap(), Enqueued::Suppressed(first.id.clone()));
        let other = Alert::new(AlertKind::RoomUnreachable { landmark: "C".into() }, 102.0);
        assert!(matches!(ob.enqueue(&other, None, 102.0).unwrap(), Enqueued::Queued(_)));
        assert!(matches!(ob.enqueue(&Alert::new(AlertKind::Fall, 800.0), None, 800.0).unwrap(), Enqueued::Queued(_)));
        assert_eq!(ob.pending().unwrap().len(), 3);
        assert_eq!(Enqueued::Suppressed("x".into()).to_string(), "merged into x (same kind within the cooldown)");
        assert_eq!(Enqueued::Queued("x".into()).to_string(), "queued as x");
    }

    #[test]
    fn corrupt_entries_are_reported_and_kept() {
        let dir = tempfile::tempdir().unwrap();
        let ob = Outbox::open(dir.path(), RetryPolicy::default()).unwrap();
        std::fs::write(dir.path().join("0001-x.json"), b"{not json").unwrap();
        let mut sink = Flaky { up: true, got: vec![] };
        let r = ob.flush(&mut sink, 0.0).unwrap();
        assert_eq!(r.unreadable.len(), 1);
        assert!(dir.path().join("0001-x.json").exists());
    }

    #[test]
    fn backoff_doubles_up_to_the_cap() {
        let p = RetryPolicy::default();
        assert_eq!((p.delay_s(1), p.delay_s(2), p.delay_s(3)), (30.0, 60.0, 120.0));
        assert_eq!(p.delay_s(40), 3600.0);
    }
}
