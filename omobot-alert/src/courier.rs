//! Sending beside the mission: [`Courier`] stores each alert durably the moment it is raised (the
//! outbox; if that cannot be written, a second folder; if neither can, memory — said loudly) and
//! delivers from a background thread, each alert on its own thread (at most
//! [`CourierConfig::max_parallel`] at once) with the sink's connect/send timeout, retrying with the
//! outbox's backoff. Raising an alert only writes local files: the robot never waits on SMTP.
//!
//! Every alert ends delivered or kept — on disk, or (when no folder could be written) reported by
//! [`Courier::shutdown`] as unsaved after a last direct try.

use std::collections::{BTreeSet, HashSet, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::alert::Alert;
use crate::message::now_unix_s;
use crate::outbox::{Enqueued, FlushReport, Outbox, OutboxError, Pending, RetryPolicy, error_chain};
use crate::sink::{AlertSink, SinkError, SinkSpec, sink_for};

/// Builds the sink for a route (default: [`sink_for`]; tests and other transports pass their own).
pub type SinkFactory = Arc<dyn Fn(&SinkSpec) -> Result<Box<dyn AlertSink + Send>, SinkError> + Send + Sync>;

/// The default sink factory, [`sink_for`].
pub fn default_sink_factory() -> SinkFactory {
    Arc::new(sink_for)
}

/// The most deliveries a courier runs at once.
pub const MAX_PARALLEL_DELIVERIES: usize = 16;
/// The most alerts kept in memory when no outbox folder can be written.
pub const MAX_MEMORY_ALERTS: usize = 256;
/// The most events kept for [`Courier::events`] (older ones are dropped; the outbox is the record).
const MAX_EVENTS: usize = 1024;

/// Errors of raising an alert or starting a courier.
#[derive(Debug, thiserror::Error)]
pub enum CourierError {
    /// The route is invalid (addresses, SMTP URL, credentials or CA file); nothing was queued.
    #[error("alert route")]
    Route(#[source] SinkError),
    /// A setting is out of range.
    #[error("{0}")]
    Config(&'static str),
    /// No folder could take the alert and memory is full.
    #[error("no outbox folder can be written and {MAX_MEMORY_ALERTS} alerts already wait in memory")]
    MemoryFull(#[source] OutboxError),
    /// An outbox failed.
    #[error(transparent)]
    Outbox(#[from] OutboxError),
}

/// How a courier stores and sends.
#[derive(Debug, Clone)]
pub struct CourierConfig {
    /// The outbox folder.
    pub outbox_dir: PathBuf,
    /// The second durable folder, used when the outbox cannot be written.
    pub fallback_dir: Option<PathBuf>,
    /// Retry timing and cooldown.
    pub policy: RetryPolicy,
    /// Route of entries queued without one (older outboxes; `None`: such entries wait).
    pub default_route: Option<SinkSpec>,
    /// Deliveries at once, 1..=[`MAX_PARALLEL_DELIVERIES`].
    pub max_parallel: usize,
    /// How often the folders are looked at for retries that came due, seconds.
    pub poll_s: f64,
}

impl CourierConfig {
    /// The outbox `outbox_dir`, the fallback [`default_fallback_dir`], the default policy, four
    /// deliveries at once, a look every second.
    pub fn new(outbox_dir: &Path) -> Self {
        Self {
            outbox_dir: outbox_dir.to_path_buf(),
            fallback_dir: Some(default_fallback_dir()),
            policy: RetryPolicy::default(),
            default_route: None,
            max_parallel: 4,
            poll_s: 1.0,
        }
    }
}

/// The second outbox folder when none is configured: `$XDG_STATE_HOME/omobot/outbox`, else
/// `$HOME/.local/state/omobot/outbox`, else `omobot-outbox` in the temporary folder.
pub fn default_fallback_dir() -> PathBuf {
    let env_dir = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    env_dir("XDG_STATE_HOME")
        .or_else(|| env_dir("HOME").map(|h| h.join(".local/state")))
        .map_or_else(|| std::env::temp_dir().join("omobot-outbox"), |d| d.join("omobot/outbox"))
}

/// Where a raised alert was kept.
#[derive(Debug, Clone, PartialEq)]
pub enum Store {
    /// In the outbox.
    Outbox(PathBuf),
    /// The outbox could not be written; in the fallback folder.
    Fallback {
        /// The fallback folder.
        dir: PathBuf,
        /// Why the outbox failed.
        why: String,
    },
    /// No folder could be written: in memory only, sent directly; lost if the process ends first.
    Memory {
        /// Why the folders failed.
        why: String,
    },
}

/// What [`Courier::raise`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct Raised {
    /// Queued, or merged into a waiting alert.
    pub enqueued: Enqueued,
    /// Where it is kept.
    pub store: Store,
}

impl Raised {
    /// Whether it was not kept in the outbox itself (a human should know).
    pub fn is_degraded(&self) -> bool {
        !matches!(self.store, Store::Outbox(_))
    }
}

impl std::fmt::Display for Raised {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.store {
            Store::Outbox(_) => write!(f, "{}", self.enqueued),
            Store::Fallback { dir, why } => {
                write!(f, "{} in the FALLBACK folder {} (the outbox cannot be written: {why})", self.enqueued, dir.display())
            }
            Store::Memory { why } => {
                write!(f, "{} IN MEMORY ONLY, sending directly (no outbox folder can be written: {why})", self.enqueued)
            }
        }
    }
}

/// What happened to a delivery.
#[derive(Debug, Clone, PartialEq)]
pub enum CourierEvent {
    /// Delivered (and removed from its folder).
    Delivered {
        /// The alert.
        id: String,
        /// The sink's name.
        via: String,
    },
    /// Not delivered this time; kept and retried.
    Failed {
        /// The alert.
        id: String,
        /// Why, with its causes.
        why: String,
        /// When it is tried again, seconds since the epoch.
        next_try_unix_s: Option<f64>,
    },
    /// A file in a folder could not be read (left for a human).
    Unreadable {
        /// The file.
        path: PathBuf,
    },
}

/// What was left when a courier stopped.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ShutdownReport {
    /// Alerts waiting in the folders (kept; sent by the next run or `omobot alert flush`).
    pub kept: Vec<(PathBuf, String)>,
    /// Deliveries still running when the grace time ended (their entries are kept).
    pub in_flight: Vec<String>,
    /// Alerts that were only in memory and could be neither delivered nor written anywhere.
    pub unsaved: Vec<Alert>,
    /// The delivery events not yet taken with [`Courier::events`] (those of the grace time too).
    pub events: Vec<CourierEvent>,
}

struct MemoryAlert {
    pending: Pending,
    next_try_unix_s: f64,
}

/// A delivery target: a folder's entry, or an alert in memory.
#[derive(Clone)]
enum Source {
    Folder(Outbox),
    Memory,
}

struct Shared {
    config: CourierConfig,
    factory: SinkFactory,
    outbox: Mutex<Option<Outbox>>,
    fallback: Mutex<Option<Outbox>>,
    memory: Mutex<Vec<MemoryAlert>>,
    in_flight: Mutex<HashSet<String>>,
    idle: Condvar,
    events: Mutex<VecDeque<CourierEvent>>,
    reported: Mutex<BTreeSet<PathBuf>>,
    wake: Mutex<bool>,
    wake_cv: Condvar,
    stop: AtomicBool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Opens `dir` as an outbox when `slot` has none yet.
fn opened(slot: &Mutex<Option<Outbox>>, dir: &Path, policy: RetryPolicy) -> Result<Outbox, OutboxError> {
    let mut s = lock(slot);
    if let Some(o) = s.as_ref() {
        return Ok(o.clone());
    }
    let o = Outbox::open(dir, policy)?;
    *s = Some(o.clone());
    Ok(o)
}

/// Delivers one alert through the sink of its route (`default_route` for entries without one).
/// Returns the sink's name, or why it failed.
pub fn deliver_pending(pending: &Pending, default_route: Option<&SinkSpec>, factory: &SinkFactory) -> Result<String, String> {
    let route = pending
        .route
        .as_ref()
        .or(default_route)
        .ok_or_else(|| "the entry names no responders (queued by an older version): flush it with --to to give them".to_string())?;
    let mut sink = factory(route).map_err(|e| error_chain(&e))?;
    sink.deliver(&pending.alert, pending.image.as_deref()).map(|()| sink.name()).map_err(|e| error_chain(&e))
}

impl Shared {
    fn push_event(&self, event: CourierEvent) {
        let mut q = lock(&self.events);
        if q.len() >= MAX_EVENTS {
            q.pop_front();
        }
        q.push_back(event);
    }

    fn notify(&self) {
        *lock(&self.wake) = true;
        self.wake_cv.notify_all();
    }

    fn folders(&self) -> Vec<Outbox> {
        let mut out = Vec::new();
        if let Ok(o) = opened(&self.outbox, &self.config.outbox_dir, self.config.policy) {
            out.push(o);
        }
        // The fallback folder is only created when an alert needs it.
        if let Some(dir) = &self.config.fallback_dir
            && (lock(&self.fallback).is_some() || dir.is_dir())
            && let Ok(o) = opened(&self.fallback, dir, self.config.policy)
        {
            out.push(o);
        }
        out
    }

    fn store(&self, alert: &Alert, image: Option<&[u8]>, route: &SinkSpec, now: f64) -> Result<Raised, CourierError> {
        let primary = opened(&self.outbox, &self.config.outbox_dir, self.config.policy)
            .and_then(|o| o.enqueue_routed(alert, image, Some(route), now));
        let why = match primary {
            Ok(enqueued) => return Ok(Raised { enqueued, store: Store::Outbox(self.config.outbox_dir.clone()) }),
            Err(e) => error_chain(&e),
        };
        let fallback_err = match &self.config.fallback_dir {
            Some(dir) => {
                match opened(&self.fallback, dir, self.config.policy).and_then(|o| o.enqueue_routed(alert, image, Some(route), now)) {
                    Ok(enqueued) => return Ok(Raised { enqueued, store: Store::Fallback { dir: dir.clone(), why } }),
                    Err(e) => e,
                }
            }
            None => OutboxError::Limit { what: "fallback folder", limit: "none configured".into() },
        };
        let why = format!("{why}; fallback: {}", error_chain(&fallback_err));
        let mut memory = lock(&self.memory);
        if memory.len() >= MAX_MEMORY_ALERTS {
            return Err(CourierError::MemoryFull(fallback_err));
        }
        let pending = Pending {
            id: alert.id.clone(),
            alert: alert.clone(),
            image: image.map(<[u8]>::to_vec),
            route: Some(route.clone()),
            attempts: 0,
        };
        memory.push(MemoryAlert { pending, next_try_unix_s: now });
        Ok(Raised { enqueued: Enqueued::Queued(alert.id.clone()), store: Store::Memory { why } })
    }

    /// Starts deliveries of what is due, up to the parallel limit.
    fn dispatch(self: &Arc<Self>) {
        let now = now_unix_s();
        let mut work: Vec<(Source, Pending)> = Vec::new();
        {
            let memory = lock(&self.memory);
            work.extend(memory.iter().filter(|m| m.next_try_unix_s <= now).map(|m| (Source::Memory, m.pending.clone())));
        }
        let running = lock(&self.in_flight).clone();
        let skip = |id: &str| running.contains(id);
        for folder in self.folders() {
            let Ok(found) = folder.due_except(now, false, &skip) else { continue };
            for path in found.unreadable {
                if lock(&self.reported).insert(path.clone()) {
                    self.push_event(CourierEvent::Unreadable { path });
                }
            }
            work.extend(found.due.into_iter().map(|p| (Source::Folder(folder.clone()), p)));
        }
        for (source, pending) in work {
            {
                let mut in_flight = lock(&self.in_flight);
                if in_flight.len() >= self.config.max_parallel || in_flight.contains(&pending.id) {
                    continue;
                }
                in_flight.insert(pending.id.clone());
            }
            let shared = Arc::clone(self);
            let id = pending.id.clone();
            let spawned = std::thread::Builder::new()
                .name(format!("alert-{}", id.chars().take(20).collect::<String>()))
                .spawn(move || shared.deliver(source, pending));
            if spawned.is_err() {
                lock(&self.in_flight).remove(&id);
            }
        }
    }

    fn deliver(&self, source: Source, pending: Pending) {
        let result = deliver_pending(&pending, self.config.default_route.as_ref(), &self.factory);
        let now = now_unix_s();
        let event = match (result, &source) {
            (Ok(via), Source::Folder(o)) => match o.mark_delivered(&pending.id) {
                Ok(()) => CourierEvent::Delivered { id: pending.id.clone(), via },
                Err(e) => CourierEvent::Failed {
                    id: pending.id.clone(),
                    why: format!("delivered, but {}", error_chain(&e)),
                    next_try_unix_s: None,
                },
            },
            (Ok(via), Source::Memory) => {
                lock(&self.memory).retain(|m| m.pending.id != pending.id);
                CourierEvent::Delivered { id: pending.id.clone(), via }
            }
            (Err(why), Source::Folder(o)) => {
                let next = o.mark_failed(&pending.id, &why, now).ok().flatten();
                CourierEvent::Failed { id: pending.id.clone(), why, next_try_unix_s: next }
            }
            (Err(why), Source::Memory) => {
                let mut memory = lock(&self.memory);
                let mut next = None;
                if let Some(m) = memory.iter_mut().find(|m| m.pending.id == pending.id) {
                    m.pending.attempts = m.pending.attempts.saturating_add(1);
                    m.next_try_unix_s = now + self.config.policy.delay_s(m.pending.attempts);
                    next = Some(m.next_try_unix_s);
                }
                CourierEvent::Failed { id: pending.id.clone(), why, next_try_unix_s: next }
            }
        };
        self.push_event(event);
        lock(&self.in_flight).remove(&pending.id);
        self.idle.notify_all();
        self.notify();
    }

    /// Moves alerts kept in memory into a folder that can be written again.
    fn rehome_memory(&self) {
        let folders = self.folders();
        let now = now_unix_s();
        let in_flight = lock(&self.in_flight).clone();
        lock(&self.memory).retain(|m| {
            if in_flight.contains(&m.pending.id) {
                return true;
            }
            !folders.iter().any(|o| o.enqueue_routed(&m.pending.alert, m.pending.image.as_deref(), m.pending.route.as_ref(), now).is_ok())
        });
    }

    fn run(self: &Arc<Self>) {
        let poll = Duration::from_secs_f64(self.config.poll_s);
        while !self.stop.load(Ordering::SeqCst) {
            self.rehome_memory();
            self.dispatch();
            let mut woken = lock(&self.wake);
            if !*woken {
                woken = self.wake_cv.wait_timeout(woken, poll).unwrap_or_else(PoisonError::into_inner).0;
            }
            *woken = false;
        }
    }
}

/// A cheap handle that raises alerts into a running [`Courier`].
#[derive(Clone)]
pub struct CourierHandle {
    shared: Arc<Shared>,
}

impl CourierHandle {
    /// Alerts waiting to be delivered, in the outbox and the fallback folder; `None` when a
    /// folder cannot be listed.
    pub fn pending_count(&self) -> Option<usize> {
        let mut n = 0;
        for outbox in self.shared.folders() {
            n += outbox.pending().ok()?.len();
        }
        Some(n)
    }

    /// Checks `route` (nothing is queued when it is invalid), stores the alert and its image
    /// durably, and wakes the sender. Only local files are written: this never waits on a server.
    pub fn raise(&self, alert: &Alert, image: Option<&[u8]>, route: &SinkSpec) -> Result<Raised, CourierError> {
        route.validate().map_err(CourierError::Route)?;
        let raised = self.shared.store(alert, image, route, now_unix_s())?;
        self.shared.notify();
        Ok(raised)
    }

    /// The delivery events since the last call, oldest first.
    pub fn events(&self) -> Vec<CourierEvent> {
        lock(&self.shared.events).drain(..).collect()
    }
}

/// Stores alerts and delivers them from a background thread.
pub struct Courier {
    handle: CourierHandle,
    worker: Option<JoinHandle<()>>,
}

impl Courier {
    /// Starts the sender. A folder that cannot be opened now is tried again at each alert.
    pub fn start(config: CourierConfig, factory: SinkFactory) -> Result<Self, CourierError> {
        if !(1..=MAX_PARALLEL_DELIVERIES).contains(&config.max_parallel) {
            return Err(CourierError::Config("max_parallel must be in 1..=16"));
        }
        if !(config.poll_s.is_finite() && config.poll_s > 0.0 && config.poll_s <= 3600.0) {
            return Err(CourierError::Config("poll_s must be in (0, 3600] s"));
        }
        let shared = Arc::new(Shared {
            config,
            factory,
            outbox: Mutex::new(None),
            fallback: Mutex::new(None),
            memory: Mutex::new(Vec::new()),
            in_flight: Mutex::new(HashSet::new()),
            idle: Condvar::new(),
            events: Mutex::new(VecDeque::new()),
            reported: Mutex::new(BTreeSet::new()),
            wake: Mutex::new(false),
            wake_cv: Condvar::new(),
            stop: AtomicBool::new(false),
        });
        let runner = Arc::clone(&shared);
        let worker = std::thread::Builder::new()
            .name("alert-courier".into())
            .spawn(move || runner.run())
            .map_err(|source| OutboxError::Io { path: PathBuf::from("<alert thread>"), source })?;
        Ok(Self { handle: CourierHandle { shared }, worker: Some(worker) })
    }

    /// A handle for raising alerts (e.g. from the mission).
    pub fn handle(&self) -> CourierHandle {
        self.handle.clone()
    }

    /// See [`CourierHandle::raise`].
    pub fn raise(&self, alert: &Alert, image: Option<&[u8]>, route: &SinkSpec) -> Result<Raised, CourierError> {
        self.handle.raise(alert, image, route)
    }

    /// See [`CourierHandle::events`].
    pub fn events(&self) -> Vec<CourierEvent> {
        self.handle.events()
    }

    /// Waits up to `timeout` until no delivery is running and nothing is due now; `true` if so.
    pub fn wait_idle(&self, timeout: Duration) -> bool {
        let shared = &self.handle.shared;
        let deadline = Instant::now() + timeout;
        loop {
            shared.notify();
            let busy = !lock(&shared.in_flight).is_empty();
            let due_now = {
                let now = now_unix_s();
                lock(&shared.memory).iter().any(|m| m.next_try_unix_s <= now) || shared.folders().iter().any(|o| o.any_due(now, &|_| false))
            };
            if !busy && !due_now {
                return true;
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return false;
            }
            let in_flight = lock(&shared.in_flight);
            let _ = shared.idle.wait_timeout(in_flight, left.min(Duration::from_millis(50)));
        }
    }

    /// Stops the sender: waits up to `grace` for running deliveries, tries once more to write the
    /// alerts that are only in memory (and to send them directly), and reports what is left.
    pub fn shutdown(mut self, grace: Duration) -> ShutdownReport {
        let shared = Arc::clone(&self.handle.shared);
        shared.stop.store(true, Ordering::SeqCst);
        shared.notify();
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
        let deadline = Instant::now() + grace;
        loop {
            let in_flight = lock(&shared.in_flight);
            let left = deadline.saturating_duration_since(Instant::now());
            if in_flight.is_empty() || left.is_zero() {
                break;
            }
            let _ = shared.idle.wait_timeout(in_flight, left.min(Duration::from_millis(50)));
        }
        shared.rehome_memory();
        let mut report = ShutdownReport { in_flight: lock(&shared.in_flight).iter().cloned().collect(), ..ShutdownReport::default() };
        report.in_flight.sort();
        let left: Vec<Pending> = lock(&shared.memory).drain(..).map(|m| m.pending).collect();
        for p in left {
            if report.in_flight.contains(&p.id) || deliver_pending(&p, shared.config.default_route.as_ref(), &shared.factory).is_err() {
                report.unsaved.push(p.alert);
            }
        }
        for folder in shared.folders() {
            if let Ok(ids) = folder.pending() {
                report.kept.extend(ids.into_iter().map(|id| (folder.dir().to_path_buf(), id)));
            }
        }
        report.events = lock(&shared.events).drain(..).collect();
        report
    }
}

impl Drop for Courier {
    fn drop(&mut self) {
        self.handle.shared.stop.store(true, Ordering::SeqCst);
        self.handle.shared.notify();
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

/// Delivers every due alert of `outbox` (all with `force`) once, through each entry's own route
/// (`default_route` for entries without one), up to `max_parallel` at once; for `omobot alert
/// flush`, without a background thread.
pub fn flush_routed(
    outbox: &Outbox,
    default_route: Option<&SinkSpec>,
    factory: &SinkFactory,
    force: bool,
    max_parallel: usize,
) -> Result<FlushReport, OutboxError> {
    let found = outbox.due(now_unix_s(), force)?;
    let mut report = FlushReport { deferred: found.deferred, unreadable: found.unreadable, ..FlushReport::default() };
    for chunk in found.due.chunks(max_parallel.clamp(1, MAX_PARALLEL_DELIVERIES)) {
        let results: Vec<(String, Result<String, String>)> = std::thread::scope(|s| {
            let jobs: Vec<_> = chunk.iter().map(|p| (p.id.clone(), s.spawn(move || deliver_pending(p, default_route, factory)))).collect();
            jobs.into_iter().map(|(id, j)| (id, j.join().unwrap_or_else(|_| Err("the delivery thread panicked".into())))).collect()
        });
        for (id, result) in results {
            match result {
                Ok(_) => {
                    outbox.mark_delivered(&id)?;
                    report.delivered.push(id);
                }
                Err(why) => {
                    outbox.mark_failed(&id, &why, now_unix_s())?;
                    report.failed.push((id, why));
                }
            }
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicUsize;

    use super::*;
    use crate::alert::AlertKind;

    /// A sink that takes `delay` per alert and fails while `up` is false.
    struct Slow {
        delay: Duration,
        up: Arc<AtomicBool>,
        got: Arc<AtomicUsize>,
    }

    impl AlertSink for Slow {
        fn deliver(&mut self, _alert: &Alert, _image: Option<&[u8]>) -> Result<(), SinkError> {
            std::thread::sleep(self.delay);
            if !self.up.load(Ordering::SeqCst) {
                let down = std::io::Error::new(std::io::ErrorKind::ConnectionRefused, "server down");
                return Err(SinkError::Delivery { sink: "slow".into(), source: Box::new(down) });
            }
            self.got.fetch_add(1, Ordering::SeqCst);
            Ok(())
        }
        fn name(&self) -> String {
            "slow".into()
        }
    }

    fn factory(delay: Duration, up: &Arc<AtomicBool>, got: &Arc<AtomicUsize>) -> SinkFactory {
        let (up, got) = (Arc::clone(up), Arc::clone(got));
        Arc::new(move |_spec: &SinkSpec| {
            Ok(Box::new(Slow { delay, up: Arc::clone(&up), got: Arc::clone(&got) }) as Box<dyn AlertSink + Send>)
        })
    }

    fn config(dir: &Path) -> CourierConfig {
        CourierConfig {
            fallback_dir: Some(dir.join("fallback")),
            policy: RetryPolicy { first_delay_s: 0.2, max_delay_s: 0.4, cooldown_s: 600.0 },
            poll_s: 0.05,
            ..CourierConfig::new(&dir.join("outbox"))
        }
    }

    fn route(dir: &Path) -> SinkSpec {
        SinkSpec::eml(vec!["a@example.org".into()], &dir.join("eml"))
    }

    fn alert(kind: AlertKind, n: u32) -> Alert {
        let mut a = Alert::new(kind, 1000.0 + f64::from(n));
        a.id = format!("{}-{n}", a.id);
        a
    }

    #[test]
    fn raising_never_waits_on_a_slow_server_and_alerts_go_out_concurrently() {
        let dir = tempfile::tempdir().unwrap();
        let (up, got) = (Arc::new(AtomicBool::new(true)), Arc::new(AtomicUsize::new(0)));
        let courier = Courier::start(config(dir.path()), factory(Duration::from_millis(600), &up, &got)).unwrap();
        let t = Instant::now();
        for n in 0..4 {
            let kind = AlertKind::RoomUnreachable { landmark: format!("room{n}") };
            assert!(matches!(courier.raise(&alert(kind, n), None, &route(dir.path())).unwrap().store, Store::Outbox(_)));
        }
        assert!(t.elapsed() < Duration::from_millis(300), "raise waited {:?}", t.elapsed());
        assert!(courier.wait_idle(Duration::from_secs(10)));
        // Four 0.6 s deliveries at once take well under 4 × 0.6 s.
        assert!(t.elapsed() < Duration::from_millis(2000), "{:?}", t.elapsed());
        assert_eq!(got.load(Ordering::SeqCst), 4);
        let delivered = courier.events().iter().filter(|e| matches!(e, CourierEvent::Delivered { .. })).count();
        assert_eq!(delivered, 4);
        let report = courier.shutdown(Duration::from_secs(1));
        assert!(report.kept.is_empty() && report.unsaved.is_empty(), "{report:?}");
    }

    #[test]
    fn an_invalid_route_queues_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let (up, got) = (Arc::new(AtomicBool::new(true)), Arc::new(AtomicUsize::new(0)));
        let courier = Courier::start(config(dir.path()), factory(Duration::ZERO, &up, &got)).unwrap();
        let bad = SinkSpec { to: vec!["not an address".into()], ..route(dir.path()) };
        assert!(matches!(courier.raise(&alert(AlertKind::Fall, 0), None, &bad), Err(CourierError::Route(_))));
        let report = courier.shutdown(Duration::from_secs(1));
        assert!(report.kept.is_empty());
    }

    #[test]
    fn regression_an_unwritable_outbox_falls_back_and_the_alert_is_still_sent() {
        let dir = tempfile::tempdir().unwrap();
        // The outbox path is a file: nothing can be written under it.
        std::fs::write(dir.path().join("outbox"), b"not a folder").unwrap();
        let (up, got) = (Arc::new(AtomicBool::new(true)), Arc::new(AtomicUsize::new(0)));
        let courier = Courier::start(config(dir.path()), factory(Duration::ZERO, &up, &got)).unwrap();
        let raised = courier.raise(&alert(AlertKind::Fall, 0), Some(b"\x89PNG\r\n\x1a\nxx"), &route(dir.path())).unwrap();
        assert!(raised.is_degraded() && raised.to_string().contains("FALLBACK"), "{raised}");
        assert!(courier.wait_idle(Duration::from_secs(5)));
        assert_eq!(got.load(Ordering::SeqCst), 1);
        // Neither folder writable: kept in memory and sent directly.
        let mut no_fallback = config(dir.path());
        no_fallback.fallback_dir = Some(dir.path().join("outbox/also-not"));
        let courier2 = Courier::start(no_fallback, factory(Duration::ZERO, &up, &got)).unwrap();
        let raised = courier2.raise(&alert(AlertKind::PersonNotFound, 1), None, &route(dir.path())).unwrap();
        assert!(matches!(raised.store, Store::Memory { .. }) && raised.to_string().contains("IN MEMORY ONLY"), "{raised}");
        assert!(courier2.wait_idle(Duration::from_secs(5)));
        assert_eq!(got.load(Ordering::SeqCst), 2);
        assert!(courier2.shutdown(Duration::from_secs(1)).unsaved.is_empty());
        courier.shutdown(Duration::from_secs(1));
    }

    #[test]
    fn a_server_down_keeps_every_alert_and_the_retry_delivers_it() {
        let dir = tempfile::tempdir().unwrap();
        let (up, got) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicUsize::new(0)));
        let courier = Courier::start(config(dir.path()), factory(Duration::ZERO, &up, &got)).unwrap();
        courier.raise(&alert(AlertKind::Fall, 0), None, &route(dir.path())).unwrap();
        std::thread::sleep(Duration::from_millis(150));
        assert!(courier.events().iter().any(|e| matches!(e, CourierEvent::Failed { why, .. } if why.contains("server down"))));
        up.store(true, Ordering::SeqCst);
        std::thread::sleep(Duration::from_millis(500));
        assert!(courier.wait_idle(Duration::from_secs(5)));
        assert_eq!(got.load(Ordering::SeqCst), 1);
        // With the server down at the end, the alert is kept on disk.
        up.store(false, Ordering::SeqCst);
        courier.raise(&alert(AlertKind::PersonNotFound, 1), None, &route(dir.path())).unwrap();
        let report = courier.shutdown(Duration::from_secs(1));
        assert_eq!(report.kept.len(), 1, "{report:?}");
        assert!(report.unsaved.is_empty());
    }
}
