//! The durable outbox: each alert is written atomically (temporary file, fsync, rename) before
//! any send is tried, and removed only after a sink accepted it; failed sends are retried with
//! exponential backoff across outages and restarts. A cooldown per alert kind (and landmark)
//! merges repeats of one event, but a new kind of alert is never held back.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};

use crate::alert::Alert;
use crate::sink::{AlertSink, SinkSpec};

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
    /// A bound was reached.
    #[error("{what}: at most {limit}")]
    Limit {
        /// What is bounded.
        what: &'static str,
        /// The bound.
        limit: String,
    },
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> OutboxError + '_ {
    move |source| OutboxError::Io { path: path.to_path_buf(), source }
}

fn json_err(path: &Path) -> impl Fn(serde_json::Error) -> OutboxError + '_ {
    move |source| OutboxError::Json { path: path.to_path_buf(), source }
}

/// An error and its causes in one line (`a: b: c`), as the outbox records a failed delivery.
pub fn error_chain(e: &dyn std::error::Error) -> String {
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
        omobot_core::doubling_delay_s(self.first_delay_s, self.max_delay_s, attempts)
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Entry {
    alert: Alert,
    has_image: bool,
    /// The image's file name in the outbox folder (entries written before it was kept: `ID.png`).
    #[serde(default)]
    image_file: Option<String>,
    /// Where the alert goes; `None` for entries queued without one (delivered with the sink given).
    #[serde(default)]
    route: Option<SinkSpec>,
    attempts: u32,
    next_attempt_unix_s: f64,
    last_error: Option<String>,
}

/// The result of [`Outbox::enqueue`].
#[derive(Debug, Clone, PartialEq)]
pub enum Enqueued {
    /// Written to the outbox.
    Queued(String),
    /// A repeat of an alert still waiting in the outbox, raised within the cooldown (its id): the
    /// waiting entry counts the repeat; nothing new is sent.
    Suppressed(String),
}

impl std::fmt::Display for Enqueued {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Queued(id) => write!(f, "queued as {id}"),
            Self::Suppressed(id) => write!(f, "merged into {id} (same kind within the cooldown, still waiting)"),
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

/// An alert due for delivery, read from the outbox.
#[derive(Debug, Clone)]
pub struct Pending {
    /// Its id.
    pub id: String,
    /// The alert.
    pub alert: Alert,
    /// Its image, if it has one and the file could be read.
    pub image: Option<Vec<u8>>,
    /// Where it goes, as queued.
    pub route: Option<SinkSpec>,
    /// Failed attempts so far.
    pub attempts: u32,
}

/// The alerts [`Outbox::due`] found.
#[derive(Debug, Clone, Default)]
pub struct DueAlerts {
    /// Due now.
    pub due: Vec<Pending>,
    /// Waiting for their next retry.
    pub deferred: Vec<String>,
    /// Entry or image files that could not be read (left in place).
    pub unreadable: Vec<PathBuf>,
}

/// The most entries one outbox folder may hold; [`Outbox::enqueue`] refuses more.
pub const MAX_OUTBOX_ENTRIES: usize = 10_000;
/// The largest image an alert may carry, bytes.
pub const MAX_ALERT_IMAGE_BYTES: usize = 32 << 20;
/// The largest entry file read back, bytes.
const MAX_ENTRY_BYTES: u64 = 1 << 20;

/// An outbox folder. Clones share one lock, so threads of one process can queue, deliver and
/// record results at once without losing an update.
#[derive(Debug, Clone)]
pub struct Outbox {
    dir: PathBuf,
    policy: RetryPolicy,
    lock: Arc<Mutex<()>>,
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutboxError> {
    omobot_core::write_whole(path, bytes).map_err(io_err(path))
}

fn read_small(path: &Path) -> Option<Vec<u8>> {
    omobot_core::read_bounded(path, MAX_ENTRY_BYTES).ok()
}

impl Outbox {
    /// Opens (creating) an outbox folder.
    pub fn open(dir: &Path, policy: RetryPolicy) -> Result<Self, OutboxError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        Ok(Self { dir: dir.to_path_buf(), policy, lock: Arc::new(Mutex::new(())) })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The retry policy.
    pub fn policy(&self) -> &RetryPolicy {
        &self.policy
    }

    fn guard(&self) -> std::sync::MutexGuard<'_, ()> {
        self.lock.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn entry_path(&self, id: &str) -> PathBuf {
        self.dir.join(format!("{id}.json"))
    }

    fn image_path(&self, id: &str, entry: &Entry) -> PathBuf {
        self.dir.join(entry.image_file.clone().unwrap_or_else(|| format!("{id}.png")))
    }

    fn cooldown_path(&self) -> PathBuf {
        self.dir.join("cooldown.json")
    }

    fn cooldown(&self) -> BTreeMap<String, (f64, String)> {
        read_small(&self.cooldown_path()).and_then(|b| serde_json::from_slice(&b).ok()).unwrap_or_default()
    }

    fn read_entry(&self, id: &str) -> Option<Entry> {
        read_small(&self.entry_path(id)).and_then(|b| serde_json::from_slice::<Entry>(&b).ok())
    }

    fn write_entry(&self, id: &str, entry: &Entry) -> Result<(), OutboxError> {
        let path = self.entry_path(id);
        let json = serde_json::to_vec_pretty(entry).map_err(json_err(&path))?;
        write_atomic(&path, &json)
    }

    /// Writes an alert (and its image) to the outbox without a route (delivered with the sink the
    /// flush is given); see [`Outbox::enqueue_routed`].
    pub fn enqueue(&self, alert: &Alert, image: Option<&[u8]>, now_unix_s: f64) -> Result<Enqueued, OutboxError> {
        self.enqueue_routed(alert, image, None, now_unix_s)
    }

    /// Writes an alert, its image and where it goes to the outbox — unless an alert with the same
    /// cooldown key was queued less than the cooldown ago and is still waiting, readable, in the
    /// outbox: then that entry counts the repeat ([`Alert::repeats`]) and nothing new is written.
    /// A repeat whose first alert was delivered, deleted or damaged is queued as a new alert.
    pub fn enqueue_routed(
        &self,
        alert: &Alert,
        image: Option<&[u8]>,
        route: Option<&SinkSpec>,
        now_unix_s: f64,
    ) -> Result<Enqueued, OutboxError> {
        let _guard = self.guard();
        let key = alert.kind.cooldown_key();
        let mut cooldown = self.cooldown();
        if let Some((t, id)) = cooldown.get(&key)
            && now_unix_s - t < self.policy.cooldown_s
            && let Some(mut waiting) = self.read_entry(id)
        {
            waiting.alert.repeats = waiting.alert.repeats.saturating_add(1);
            waiting.alert.last_seen_unix_s = Some(alert.time_unix_s);
            self.write_entry(id, &waiting)?;
            return Ok(Enqueued::Suppressed(id.clone()));
        }
        if image.is_some_and(|i| i.len() > MAX_ALERT_IMAGE_BYTES) {
            return Err(OutboxError::Limit { what: "alert image", limit: format!("{} MiB", MAX_ALERT_IMAGE_BYTES >> 20) });
        }
        if self.pending()?.len() >= MAX_OUTBOX_ENTRIES {
            return Err(OutboxError::Limit { what: "outbox", limit: format!("{MAX_OUTBOX_ENTRIES} waiting alerts") });
        }
        let image_file = image.map(|bytes| {
            let ext = match crate::message::image_mime(bytes) {
                "image/png" => "png",
                "image/jpeg" => "jpg",
                _ => "bin",
            };
            format!("{}.{ext}", alert.id)
        });
        if let (Some(bytes), Some(name)) = (image, &image_file) {
            write_atomic(&self.dir.join(name), bytes)?;
        }
        let entry = Entry {
            alert: alert.clone(),
            has_image: image.is_some(),
            image_file,
            route: route.cloned(),
            attempts: 0,
            next_attempt_unix_s: now_unix_s,
            last_error: None,
        };
        self.write_entry(&alert.id, &entry)?;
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

    /// The waiting alerts due at `now_unix_s` (all of them with `force`), with their images.
    pub fn due(&self, now_unix_s: f64, force: bool) -> Result<DueAlerts, OutboxError> {
        self.due_except(now_unix_s, force, &|_| false)
    }

    /// [`Outbox::due`] without the entries `skip` names (e.g. deliveries already running), whose
    /// images are then not read.
    pub fn due_except(&self, now_unix_s: f64, force: bool, skip: &dyn Fn(&str) -> bool) -> Result<DueAlerts, OutboxError> {
        let mut out = DueAlerts::default();
        for id in self.pending()? {
            if skip(&id) {
                continue;
            }
            let Some(entry) = self.read_entry(&id) else {
                out.unreadable.push(self.entry_path(&id));
                continue;
            };
            if !force && entry.next_attempt_unix_s > now_unix_s {
                out.deferred.push(id);
                continue;
            }
            let image = if entry.has_image {
                let path = self.image_path(&id, &entry);
                let bytes = std::fs::read(&path).ok();
                if bytes.is_none() {
                    out.unreadable.push(path);
                }
                bytes
            } else {
                None
            };
            out.due.push(Pending { id, alert: entry.alert, image, route: entry.route, attempts: entry.attempts });
        }
        Ok(out)
    }

    /// Whether any readable entry not named by `skip` is due at `now_unix_s` (reads no image).
    pub fn any_due(&self, now_unix_s: f64, skip: &dyn Fn(&str) -> bool) -> bool {
        self.pending()
            .is_ok_and(|ids| ids.iter().any(|id| !skip(id) && self.read_entry(id).is_some_and(|e| e.next_attempt_unix_s <= now_unix_s)))
    }

    /// Records a delivery: removes the entry and its image.
    pub fn mark_delivered(&self, id: &str) -> Result<(), OutboxError> {
        let _guard = self.guard();
        let path = self.entry_path(id);
        let entry = self.read_entry(id);
        match std::fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => return Err(OutboxError::Io { path, source }),
        }
        if let Some(entry) = entry {
            let _ = std::fs::remove_file(self.image_path(id, &entry));
        }
        Ok(())
    }

    /// Records a failed attempt: the entry's next try is after the backoff. Returns when that is
    /// (seconds since the epoch), or `None` when the entry is no longer readable.
    pub fn mark_failed(&self, id: &str, why: &str, now_unix_s: f64) -> Result<Option<f64>, OutboxError> {
        let _guard = self.guard();
        let Some(mut entry) = self.read_entry(id) else { return Ok(None) };
        entry.attempts = entry.attempts.saturating_add(1);
        entry.next_attempt_unix_s = now_unix_s + self.policy.delay_s(entry.attempts);
        entry.last_error = Some(why.to_string());
        self.write_entry(id, &entry)?;
        Ok(Some(entry.next_attempt_unix_s))
    }

    /// Tries every due alert once with `sink` (whatever route an entry holds).
    pub fn flush(&self, sink: &mut dyn AlertSink, now_unix_s: f64) -> Result<FlushReport, OutboxError> {
        self.flush_inner(sink, now_unix_s, false)
    }

    /// Tries every waiting alert once, due or not (a manual retry after fixing an outage).
    pub fn flush_all(&self, sink: &mut dyn AlertSink, now_unix_s: f64) -> Result<FlushReport, OutboxError> {
        self.flush_inner(sink, now_unix_s, true)
    }

    fn flush_inner(&self, sink: &mut dyn AlertSink, now_unix_s: f64, force: bool) -> Result<FlushReport, OutboxError> {
        let found = self.due(now_unix_s, force)?;
        let mut report = FlushReport { deferred: found.deferred, unreadable: found.unreadable, ..FlushReport::default() };
        for p in found.due {
            match sink.deliver(&p.alert, p.image.as_deref()) {
                Ok(()) => {
                    self.mark_delivered(&p.id)?;
                    report.delivered.push(p.id);
                }
                Err(e) => {
                    let why = error_chain(&e);
                    self.mark_failed(&p.id, &why, now_unix_s)?;
                    report.failed.push((p.id, why));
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
        assert_eq!(Enqueued::Suppressed("x".into()).to_string(), "merged into x (same kind within the cooldown, still waiting)");
        assert_eq!(Enqueued::Queued("x".into()).to_string(), "queued as x");
    }

    #[test]
    fn regression_a_repeat_is_not_merged_into_a_deleted_or_damaged_entry() {
        let dir = tempfile::tempdir().unwrap();
        let ob = Outbox::open(dir.path(), RetryPolicy::default()).unwrap();
        let first = Alert::new(AlertKind::Fall, 100.0);
        ob.enqueue(&first, None, 100.0).unwrap();
        // A repeat while it waits is counted on the waiting entry.
        assert_eq!(ob.enqueue(&Alert::new(AlertKind::Fall, 110.0), None, 110.0).unwrap(), Enqueued::Suppressed(first.id.clone()));
        let due = ob.due(110.0, true).unwrap().due;
        assert_eq!((due[0].alert.repeats, due[0].alert.last_seen_unix_s), (1, Some(110.0)));
        // The entry is overwritten with garbage: the next fall is a new alert, not merged into nothing.
        std::fs::write(dir.path().join(format!("{}.json", first.id)), b"garbage").unwrap();
        let second = Alert::new(AlertKind::Fall, 120.0);
        assert_eq!(ob.enqueue(&second, None, 120.0).unwrap(), Enqueued::Queued(second.id.clone()));
        // Deleted (or delivered): the next fall is queued too.
        std::fs::remove_file(dir.path().join(format!("{}.json", second.id))).unwrap();
        let third = Alert::new(AlertKind::Fall, 130.0);
        assert_eq!(ob.enqueue(&third, None, 130.0).unwrap(), Enqueued::Queued(third.id.clone()));
        let mut sink = Flaky { up: true, got: vec![] };
        ob.flush(&mut sink, 130.0).unwrap();
        let fourth = Alert::new(AlertKind::Fall, 140.0);
        assert_eq!(ob.enqueue(&fourth, None, 140.0).unwrap(), Enqueued::Queued(fourth.id.clone()));
    }

    #[test]
    fn an_entry_keeps_its_route_and_the_image_its_type() {
        let dir = tempfile::tempdir().unwrap();
        let ob = Outbox::open(dir.path(), RetryPolicy::default()).unwrap();
        let route = SinkSpec::eml(vec!["a@example.org".into()], &dir.path().join("eml"));
        let a = Alert::new(AlertKind::Fall, 100.0);
        ob.enqueue_routed(&a, Some(&[0xFF, 0xD8, 0xFF, 0xE0]), Some(&route), 100.0).unwrap();
        assert!(dir.path().join(format!("{}.jpg", a.id)).is_file());
        let again = Outbox::open(dir.path(), RetryPolicy::default()).unwrap();
        let due = again.due(100.0, false).unwrap().due;
        assert_eq!(due[0].route.as_ref(), Some(&route));
        assert_eq!(due[0].image.as_deref(), Some(&[0xFF, 0xD8, 0xFF, 0xE0][..]));
        again.mark_delivered(&a.id).unwrap();
        assert!(std::fs::read_dir(dir.path()).unwrap().flatten().all(|e| !e.file_name().to_string_lossy().starts_with(&a.id)));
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
