//! The capture thread: reads a [`FrameSource`] beside the caller and hands over the newest frame
//! only ([`FrameMode::Newest`]: stale frames are dropped and counted) or every frame
//! ([`FrameMode::Every`]: the reader waits for the caller, for offline runs). It stamps each frame,
//! reopens a live source that fails with exponential backoff (bounded attempts), and reports a
//! stall when no frame comes for [`CaptureConfig::stall_s`].

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use image::RgbImage;

use crate::error::StreamError;
use crate::source::{FrameSource, Opener, SourceRead};

/// How frames are handed over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameMode {
    /// Only the newest frame waits; an older one not taken yet is dropped (live watching). A
    /// file or folder is paced at its frame rate, as if it were live.
    #[default]
    Newest,
    /// Every frame is handed over; the reader waits (offline analysis of a file or folder).
    Every,
}

/// Reopening a live source that failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReconnectPolicy {
    /// Wait before the first reopen, seconds.
    pub first_delay_s: f64,
    /// Longest wait between reopens, seconds (each wait doubles up to it).
    pub max_delay_s: f64,
    /// Reopen attempts in a row before giving up.
    pub max_attempts: u32,
}

impl Default for ReconnectPolicy {
    fn default() -> Self {
        Self { first_delay_s: 0.5, max_delay_s: 8.0, max_attempts: 8 }
    }
}

impl ReconnectPolicy {
    /// The wait before reopen attempt `attempt` (1-based), seconds.
    pub fn delay_s(&self, attempt: u32) -> f64 {
        omobot_core::doubling_delay_s(self.first_delay_s, self.max_delay_s, attempt)
    }
}

/// Capture settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaptureConfig {
    /// Newest frame only, or every frame.
    pub mode: FrameMode,
    /// No frame for this long is a stall, seconds.
    pub stall_s: f64,
    /// Stalls in a row before the capture fails.
    pub max_stalls: u32,
    /// Reopening a failed live source.
    pub reconnect: ReconnectPolicy,
    /// Whether failures are worth reopening for (a camera or stream; see
    /// [`crate::SourceSpec::reconnects`]).
    pub reconnects: bool,
    /// Pause of a source with nothing new (a live folder), seconds.
    pub poll_s: f64,
}

impl Default for CaptureConfig {
    fn default() -> Self {
        Self { mode: FrameMode::Newest, stall_s: 5.0, max_stalls: 3, reconnect: ReconnectPolicy::default(), reconnects: true, poll_s: 0.02 }
    }
}

impl CaptureConfig {
    /// Checks the times are positive and finite and the counts non-zero.
    pub fn validate(&self) -> Result<(), StreamError> {
        let pos = |t: f64| t.is_finite() && t > 0.0;
        let r = &self.reconnect;
        if !(pos(self.stall_s) && pos(self.poll_s) && pos(r.first_delay_s) && pos(r.max_delay_s)) {
            return Err(StreamError::InvalidConfig("capture times must be positive".into()));
        }
        if self.max_stalls == 0 || r.max_attempts == 0 {
            return Err(StreamError::InvalidConfig("max stalls and reconnect attempts must be at least 1".into()));
        }
        Ok(())
    }
}

/// One captured frame.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The picture.
    pub image: RgbImage,
    /// Index among the frames the capture read (dropped ones included), from 0.
    pub index: u64,
    /// The frame's time, seconds: the media's for a file or folder, else since the capture began.
    pub time_s: f64,
    /// When the frame was read.
    pub captured_at: Instant,
}

/// What happened to the source, in order.
#[derive(Debug, Clone, PartialEq)]
pub enum CaptureNotice {
    /// The source opened (again after a failure when `attempt` > 0).
    Opened {
        /// Reopen attempt that succeeded (0 for the first open).
        attempt: u32,
    },
    /// A reopen is due after a failure.
    Reconnecting {
        /// Attempt number, from 1.
        attempt: u32,
        /// Wait before it, seconds.
        delay_s: f64,
        /// The failure, with its causes.
        error: String,
    },
}

/// What [`Capture::next_item`] gives.
#[derive(Debug)]
pub enum CaptureItem {
    /// A frame.
    Frame(Frame),
    /// Something happened to the source.
    Notice(CaptureNotice),
    /// No frame for a stall period.
    Stalled {
        /// Seconds since the last frame (or the start).
        waited_s: f64,
        /// Stall periods in a row.
        stalls: u32,
    },
    /// The source ended.
    Ended,
    /// The capture failed for good.
    Failed(StreamError),
}

/// Counts of a capture.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct CaptureCounts {
    /// Frames read from the source.
    pub read: u64,
    /// Frames dropped unseen (a newer one came first).
    pub dropped: u64,
    /// Successful reopens.
    pub reopened: u64,
}

/// The most notices kept before the oldest are dropped.
const MAX_NOTICES: usize = 64;

#[derive(Default)]
struct Slot {
    frame: Option<Frame>,
    notices: VecDeque<CaptureNotice>,
    done: Option<Result<(), StreamError>>,
    counts: CaptureCounts,
}

struct Shared {
    slot: Mutex<Slot>,
    changed: Condvar,
    stop: AtomicBool,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Slot> {
        self.slot.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn notice(&self, n: CaptureNotice) {
        let mut s = self.lock();
        if s.notices.len() >= MAX_NOTICES {
            s.notices.pop_front();
        }
        s.notices.push_back(n);
        self.changed.notify_all();
    }

    /// Sleeps up to `s` seconds; `false` when asked to stop.
    fn sleep(&self, s: f64) -> bool {
        let until = Instant::now() + Duration::from_secs_f64(s.max(0.0));
        let mut slot = self.lock();
        while !self.stop.load(Ordering::SeqCst) {
            let now = Instant::now();
            if now >= until {
                return true;
            }
            slot = self.changed.wait_timeout(slot, until - now).unwrap_or_else(PoisonError::into_inner).0;
        }
        false
    }
}

/// A source read beside the caller.
pub struct Capture {
    shared: Arc<Shared>,
    config: CaptureConfig,
    thread: Option<JoinHandle<()>>,
    last_frame_at: Instant,
    stalls: u32,
    source_name: String,
    finished: bool,
}

impl Capture {
    /// Starts reading the source `opener` opens (named `source_name` in errors).
    pub fn start(opener: Opener, source_name: &str, config: CaptureConfig) -> Result<Self, StreamError> {
        config.validate()?;
        let shared = Arc::new(Shared { slot: Mutex::new(Slot::default()), changed: Condvar::new(), stop: AtomicBool::new(false) });
        let worker = Arc::clone(&shared);
        let name = source_name.to_string();
        let thread = std::thread::Builder::new()
            .name("omobot-capture".into())
            .spawn(move || {
                let result = run(&worker, opener, &name, &config);
                let mut s = worker.lock();
                s.done = Some(result);
                worker.changed.notify_all();
            })
            .map_err(StreamError::Thread)?;
        Ok(Self {
            shared,
            config,
            thread: Some(thread),
            last_frame_at: Instant::now(),
            stalls: 0,
            source_name: source_name.to_string(),
            finished: false,
        })
    }

    /// The next frame, notice, stall or end: waits up to [`CaptureConfig::stall_s`]. After
    /// [`CaptureConfig::max_stalls`] stalls in a row it fails with [`StreamError::Stalled`].
    pub fn next_item(&mut self) -> CaptureItem {
        if self.finished {
            return CaptureItem::Ended;
        }
        let stall = Duration::from_secs_f64(self.config.stall_s);
        let mut slot = self.shared.lock();
        let deadline = Instant::now() + stall;
        loop {
            if let Some(n) = slot.notices.pop_front() {
                self.last_frame_at = Instant::now();
                return CaptureItem::Notice(n);
            }
            if let Some(frame) = slot.frame.take() {
                self.shared.changed.notify_all();
                self.last_frame_at = Instant::now();
                self.stalls = 0;
                return CaptureItem::Frame(frame);
            }
            if let Some(done) = slot.done.take() {
                self.finished = true;
                return match done {
                    Ok(()) => CaptureItem::Ended,
                    Err(e) => CaptureItem::Failed(e),
                };
            }
            let now = Instant::now();
            if now >= deadline {
                self.stalls += 1;
                let waited_s = self.last_frame_at.elapsed().as_secs_f64();
                if self.stalls >= self.config.max_stalls {
                    self.finished = true;
                    self.shared.stop.store(true, Ordering::SeqCst);
                    self.shared.changed.notify_all();
                    return CaptureItem::Failed(StreamError::Stalled {
                        source_name: self.source_name.clone(),
                        waited_s,
                        stalls: self.stalls,
                    });
                }
                return CaptureItem::Stalled { waited_s, stalls: self.stalls };
            }
            slot = self.shared.changed.wait_timeout(slot, deadline - now).unwrap_or_else(PoisonError::into_inner).0;
        }
    }

    /// The newest frame if one is waiting, without blocking (a robot camera polled now and then).
    pub fn try_latest(&self) -> Option<Frame> {
        let frame = self.shared.lock().frame.take();
        self.shared.changed.notify_all();
        frame
    }

    /// The newest frame if one is waiting, without blocking, or how the capture ended: its
    /// failure (after its reopens) once, then `Ok(None)`; `Ok(None)` after a source that ended.
    /// The notices waiting are dropped (a polled camera reports frames and its end only).
    pub fn poll_latest(&mut self) -> Result<Option<Frame>, StreamError> {
        let mut slot = self.shared.lock();
        if let Some(frame) = slot.frame.take() {
            self.shared.changed.notify_all();
            return Ok(Some(frame));
        }
        slot.notices.clear();
        match slot.done.take() {
            Some(done) => {
                self.finished = true;
                done.map(|()| None)
            }
            None => Ok(None),
        }
    }

    /// Whether the capture ended (its source ended or it failed for good).
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// Frames read, dropped, reopens so far.
    pub fn counts(&self) -> CaptureCounts {
        self.shared.lock().counts
    }

    /// Asks the reader to stop and waits up to `grace` for it (a camera read that hangs is left
    /// to end on its own).
    pub fn stop(mut self, grace: Duration) -> CaptureCounts {
        self.halt(grace);
        self.counts()
    }

    fn halt(&mut self, grace: Duration) {
        self.shared.stop.store(true, Ordering::SeqCst);
        self.shared.changed.notify_all();
        if let Some(t) = self.thread.take() {
            let until = Instant::now() + grace;
            while !t.is_finished() && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(5));
            }
            if t.is_finished() {
                let _ = t.join();
            }
        }
    }
}

impl Drop for Capture {
    fn drop(&mut self) {
        self.halt(Duration::from_secs(1));
    }
}

/// Publishes a frame: replaces (and counts as dropped) a frame not taken yet, or in
/// [`FrameMode::Every`] waits until it is taken. `false` when asked to stop.
fn publish(shared: &Shared, frame: Frame, mode: FrameMode) -> bool {
    let mut s = shared.lock();
    if mode == FrameMode::Every {
        while s.frame.is_some() {
            if shared.stop.load(Ordering::SeqCst) {
                return false;
            }
            s = shared.changed.wait_timeout(s, Duration::from_millis(50)).unwrap_or_else(PoisonError::into_inner).0;
        }
    }
    if s.frame.replace(frame).is_some() {
        s.counts.dropped += 1;
    }
    s.counts.read += 1;
    shared.changed.notify_all();
    !shared.stop.load(Ordering::SeqCst)
}

/// The reader: open, read until the end or a failure, reopen with backoff.
fn run(shared: &Shared, mut opener: Opener, name: &str, config: &CaptureConfig) -> Result<(), StreamError> {
    let started = Instant::now();
    let mut index = 0u64;
    let mut attempt = 0u32;
    let mut first_media: Option<(f64, Instant)> = None;
    loop {
        if shared.stop.load(Ordering::SeqCst) {
            return Ok(());
        }
        let failure = match opener() {
            Ok(mut source) => {
                shared.notice(CaptureNotice::Opened { attempt });
                if attempt > 0 {
                    shared.lock().counts.reopened += 1;
                }
                match read_all(shared, source.as_mut(), config, started, &mut index, &mut attempt, &mut first_media) {
                    Ok(()) => return Ok(()),
                    Err(e) => e,
                }
            }
            Err(e) => e,
        };
        if !config.reconnects {
            return Err(failure);
        }
        attempt += 1;
        if attempt > config.reconnect.max_attempts {
            return Err(StreamError::GaveUp { source_name: name.to_string(), attempts: attempt - 1, last: Box::new(failure) });
        }
        let delay_s = config.reconnect.delay_s(attempt);
        shared.notice(CaptureNotice::Reconnecting { attempt, delay_s, error: omobot_alert::error_chain(&failure) });
        if !shared.sleep(delay_s) {
            return Ok(());
        }
    }
}

/// Reads `source` until it ends (`Ok`) or fails (`Err`), publishing frames.
fn read_all(
    shared: &Shared,
    source: &mut dyn FrameSource,
    config: &CaptureConfig,
    started: Instant,
    index: &mut u64,
    attempt: &mut u32,
    first_media: &mut Option<(f64, Instant)>,
) -> Result<(), StreamError> {
    loop {
        if shared.stop.load(Ordering::SeqCst) {
            return Ok(());
        }
        match source.read()? {
            SourceRead::End => return Ok(()),
            SourceRead::Pending => {
                if !shared.sleep(config.poll_s) {
                    return Ok(());
                }
            }
            SourceRead::Frame(f) => {
                *attempt = 0;
                let time_s = f.media_time_s.unwrap_or_else(|| started.elapsed().as_secs_f64());
                if config.mode == FrameMode::Newest
                    && let Some(media_s) = f.media_time_s
                {
                    // Pace a file or folder at its own rate, as a live source would come.
                    let (t0, at0) = *first_media.get_or_insert((media_s, Instant::now()));
                    let due = at0 + Duration::from_secs_f64((media_s - t0).max(0.0));
                    let wait = due.saturating_duration_since(Instant::now());
                    if !wait.is_zero() && !shared.sleep(wait.as_secs_f64()) {
                        return Ok(());
                    }
                }
                let frame = Frame { image: f.image, index: *index, time_s, captured_at: Instant::now() };
                *index += 1;
                if !publish(shared, frame, config.mode) {
                    return Ok(());
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::SourceFrame;

    /// Frames of one shade each, then an end, a failure or nothing.
    struct Scripted {
        shades: VecDeque<u8>,
        then: &'static str,
    }

    impl FrameSource for Scripted {
        fn read(&mut self) -> Result<SourceRead, StreamError> {
            match self.shades.pop_front() {
                Some(s) => Ok(SourceRead::Frame(SourceFrame {
                    image: RgbImage::from_pixel(4, 4, image::Rgb([s; 3])),
                    media_time_s: Some(f64::from(s) * 0.01),
                })),
                None if self.then == "end" => Ok(SourceRead::End),
                None if self.then == "fail" => Err(StreamError::Lost { source_name: "scripted".into(), cause: None }),
                None => Ok(SourceRead::Pending),
            }
        }
        fn fps(&self) -> Option<f64> {
            None
        }
    }

    fn opener(n: u8, then: &'static str) -> Opener {
        Box::new(move || Ok::<_, StreamError>(Box::new(Scripted { shades: (0..n).collect(), then }) as Box<dyn FrameSource>))
    }

    fn fast(mode: FrameMode) -> CaptureConfig {
        CaptureConfig {
            mode,
            stall_s: 0.2,
            max_stalls: 2,
            reconnect: ReconnectPolicy { first_delay_s: 0.01, max_delay_s: 0.04, max_attempts: 3 },
            ..CaptureConfig::default()
        }
    }

    fn drain(c: &mut Capture) -> (Vec<u64>, Vec<CaptureNotice>, CaptureItem) {
        let (mut frames, mut notices) = (Vec::new(), Vec::new());
        loop {
            match c.next_item() {
                CaptureItem::Frame(f) => frames.push(f.index),
                CaptureItem::Notice(n) => notices.push(n),
                other => return (frames, notices, other),
            }
        }
    }

    #[test]
    fn every_frame_mode_hands_over_every_frame_then_ends() {
        let mut c = Capture::start(opener(10, "end"), "scripted", fast(FrameMode::Every)).unwrap();
        let (frames, notices, last) = drain(&mut c);
        assert_eq!(frames, (0..10).collect::<Vec<_>>());
        assert_eq!(notices, vec![CaptureNotice::Opened { attempt: 0 }]);
        assert!(matches!(last, CaptureItem::Ended), "{last:?}");
        assert_eq!(c.counts(), CaptureCounts { read: 10, dropped: 0, reopened: 0 });
    }

    #[test]
    fn newest_frame_mode_drops_what_the_caller_did_not_take() {
        let config = CaptureConfig { mode: FrameMode::Newest, ..fast(FrameMode::Newest) };
        let mut c = Capture::start(opener(20, "end"), "scripted", config).unwrap();
        // Take nothing until the reader is done: only the newest frame is left.
        while c.shared.lock().done.is_none() {
            std::thread::sleep(Duration::from_millis(5));
        }
        let (frames, _, last) = drain(&mut c);
        assert_eq!(frames, vec![19]);
        assert!(matches!(last, CaptureItem::Ended));
        assert_eq!(c.counts(), CaptureCounts { read: 20, dropped: 19, reopened: 0 });
    }

    #[test]
    fn a_lost_source_is_reopened_with_doubling_waits_then_given_up() {
        let mut opens = 0;
        let failing: Opener = Box::new(move || {
            opens += 1;
            if opens == 1 {
                Ok(Box::new(Scripted { shades: (0..2).collect(), then: "fail" }) as Box<dyn FrameSource>)
            } else {
                Err(StreamError::Open { source_name: format!("camera open {opens}"), cause: None })
            }
        });
        let mut c = Capture::start(failing, "camera", fast(FrameMode::Every)).unwrap();
        let (frames, notices, last) = drain(&mut c);
        assert_eq!(frames, vec![0, 1]);
        assert_eq!(notices[0], CaptureNotice::Opened { attempt: 0 });
        let delays: Vec<f64> = notices[1..]
            .iter()
            .map(|n| match n {
                CaptureNotice::Reconnecting { delay_s, .. } => *delay_s,
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(delays, vec![0.01, 0.02, 0.04]);
        match last {
            CaptureItem::Failed(StreamError::GaveUp { attempts: 3, last, .. }) => {
                assert!(last.to_string().contains("camera open 4"), "{last}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_source_that_comes_back_is_read_on() {
        let mut opens = 0;
        let flaky: Opener = Box::new(move || {
            opens += 1;
            match opens {
                1 => Ok(Box::new(Scripted { shades: (0..2).collect(), then: "fail" }) as Box<dyn FrameSource>),
                2 => Err(StreamError::Open { source_name: "camera".into(), cause: None }),
                _ => Ok(Box::new(Scripted { shades: (0..3).collect(), then: "end" }) as Box<dyn FrameSource>),
            }
        });
        let mut c = Capture::start(flaky, "camera", fast(FrameMode::Every)).unwrap();
        let (frames, notices, last) = drain(&mut c);
        assert_eq!(frames, vec![0, 1, 2, 3, 4], "indices go on across the reopen");
        assert!(notices.contains(&CaptureNotice::Opened { attempt: 2 }), "{notices:?}");
        assert!(matches!(last, CaptureItem::Ended));
        assert_eq!(c.counts().reopened, 1);
    }

    #[test]
    fn a_source_with_nothing_new_stalls_then_fails() {
        let mut c = Capture::start(opener(1, "pending"), "quiet", fast(FrameMode::Every)).unwrap();
        let (frames, _, first) = drain(&mut c);
        assert_eq!(frames, vec![0]);
        assert!(matches!(first, CaptureItem::Stalled { stalls: 1, .. }), "{first:?}");
        match c.next_item() {
            CaptureItem::Failed(StreamError::Stalled { stalls: 2, waited_s, .. }) => assert!(waited_s > 0.3),
            other => panic!("{other:?}"),
        }
        assert!(ReconnectPolicy::default().delay_s(20) <= ReconnectPolicy::default().max_delay_s);
        assert!(CaptureConfig { max_stalls: 0, ..CaptureConfig::default() }.validate().is_err());
    }
}
