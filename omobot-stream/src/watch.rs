//! The watch loop, one call: capture → detect → track → confirm over time → events and alerts.
//! Each frame's persons are tracked ([`Tracker`]); a track judged fallen long enough
//! ([`FallConfirmer`]) is a fall: an event, the annotated frame, and an alert raised through the
//! sink (into the alert outbox, see [`crate::Outputs`]).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ab_glyph::{FontRef, PxScale};
use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_rect_mut, draw_text_mut, text_size};
use imageproc::rect::Rect;
use omobot_alert::{Alert, AlertKind, PersonVerdict};
use omobot_vision::{ConfirmedFall, FallConfirmConfig, FallConfirmer, FallDetector, FrameDetection, Tracker, TrackerConfig, png_bytes};

use crate::capture::{Capture, CaptureConfig, CaptureItem, CaptureNotice, Frame};
use crate::error::{StreamError, WatchError};
use crate::events::{EndReason, TrackSeen, WatchEvent, WatchStats};
use crate::source::{Opener, SourceSpec};

/// Settings of a watch.
#[derive(Debug, Clone)]
pub struct WatchConfig {
    /// Capture: newest frame or every frame, stalls, reopening.
    pub capture: CaptureConfig,
    /// Frame rate an image folder is timed (and, in newest-frame mode, paced) at.
    pub folder_fps: f64,
    /// Person tracking.
    pub tracker: TrackerConfig,
    /// Fall confirmation over time.
    pub confirm: FallConfirmConfig,
    /// Stop after this many processed frames.
    pub max_frames: Option<u64>,
    /// Report every processed frame ([`WatchEvent::Frame`]).
    pub frame_events: bool,
    /// Report statistics this often, seconds of wall clock (and always at the end).
    pub stats_every_s: f64,
    /// Set to stop the watch at the next frame (e.g. from a signal handler).
    pub stop: Option<Arc<AtomicBool>>,
}

impl Default for WatchConfig {
    fn default() -> Self {
        Self {
            capture: CaptureConfig::default(),
            folder_fps: 10.0,
            tracker: TrackerConfig::default(),
            confirm: FallConfirmConfig::default(),
            max_frames: None,
            frame_events: false,
            stats_every_s: 10.0,
            stop: None,
        }
    }
}

/// Where a watch's results go.
pub trait WatchSink {
    /// Takes one event (e.g. writes it as a JSON line).
    fn event(&mut self, event: &WatchEvent) -> Result<(), WatchError>;

    /// Whether annotated frames are wanted for every frame (a video, saved frames); a fall's
    /// frame is always annotated.
    fn wants_annotated(&self) -> bool {
        false
    }

    /// Takes the annotated picture of `frame` (`fall`: a fall was confirmed in it); returns where
    /// it was saved, if it was.
    fn annotated(&mut self, frame: &Frame, image: &RgbImage, fall: bool) -> Result<Option<String>, WatchError> {
        let _ = (frame, image, fall);
        Ok(None)
    }

    /// Raises a fall alert with its PNG picture; `None` when this sink raises no alerts, else
    /// what became of it (queued where) or why it could not be raised.
    fn raise(&mut self, alert: &Alert, png: &[u8]) -> Option<Result<String, String>> {
        let _ = (alert, png);
        None
    }
}

/// What a watch did.
#[derive(Debug, Clone, PartialEq)]
pub struct WatchSummary {
    /// Why it ended.
    pub end: EndReason,
    /// The confirmed falls, in order.
    pub falls: Vec<ConfirmedFall>,
    /// Tracks started.
    pub tracks_started: u64,
    /// The final statistics.
    pub stats: WatchStats,
}

/// Running statistics.
struct Meter {
    first: Option<Instant>,
    frames: u64,
    latency_sum_s: f64,
    latency_max_s: f64,
    last_report: Instant,
}

impl Meter {
    fn add(&mut self, captured_at: Instant) -> f64 {
        let now = Instant::now();
        self.first.get_or_insert(now);
        self.frames += 1;
        let latency_s = now.saturating_duration_since(captured_at).as_secs_f64();
        self.latency_sum_s += latency_s;
        self.latency_max_s = self.latency_max_s.max(latency_s);
        latency_s
    }

    fn stats(&self, capture: &Capture, tracks: usize) -> WatchStats {
        let elapsed_s = self.first.map_or(0.0, |t| t.elapsed().as_secs_f64());
        WatchStats {
            frames: self.frames,
            capture: capture.counts(),
            fps: if elapsed_s > 0.0 { self.frames.saturating_sub(1) as f64 / elapsed_s } else { 0.0 },
            latency_ms_mean: if self.frames > 0 { 1000.0 * self.latency_sum_s / self.frames as f64 } else { 0.0 },
            latency_ms_max: 1000.0 * self.latency_max_s,
            tracks,
        }
    }
}

/// Watches `source` for falls: every frame (the newest one in [`crate::FrameMode::Newest`]) is
/// run through `detector`, its persons tracked and their falls confirmed over time; events,
/// annotated frames and alerts go to `sink`. Ends at the source's end, after
/// [`WatchConfig::max_frames`], when [`WatchConfig::stop`] is set, or with an error when the
/// source fails for good (after its reopen attempts, or stalls).
pub fn watch(
    source: &SourceSpec,
    detector: &mut FallDetector,
    config: &WatchConfig,
    sink: &mut dyn WatchSink,
) -> Result<WatchSummary, WatchError> {
    let capture = CaptureConfig { reconnects: source.reconnects(), ..config.capture };
    let config = WatchConfig { capture, ..config.clone() };
    watch_opened(source.opener(config.folder_fps), &source.to_string(), detector, &config, sink)
}

/// [`watch`] on the source `opener` opens (named `source_name`), with
/// [`CaptureConfig::reconnects`] as given.
pub fn watch_opened(
    opener: Opener,
    source_name: &str,
    detector: &mut FallDetector,
    config: &WatchConfig,
    sink: &mut dyn WatchSink,
) -> Result<WatchSummary, WatchError> {
    if !(config.stats_every_s.is_finite() && config.stats_every_s > 0.0) {
        return Err(StreamError::InvalidConfig("stats_every_s must be positive".into()).into());
    }
    let stats_every = Duration::from_secs_f64(config.stats_every_s);
    let mut tracker = Tracker::new(config.tracker)?;
    let mut confirmer = FallConfirmer::new(config.confirm)?;
    let mut capture = Capture::start(opener, source_name, config.capture)?;
    let mut meter = Meter { first: None, frames: 0, latency_sum_s: 0.0, latency_max_s: 0.0, last_report: Instant::now() };
    let mut falls = Vec::new();
    let mut tracks_started = 0u64;
    let end = loop {
        if config.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst)) {
            break EndReason::Stopped;
        }
        if config.max_frames.is_some_and(|m| meter.frames >= m) {
            break EndReason::MaxFrames;
        }
        let frame = match capture.next_item() {
            CaptureItem::Frame(f) => f,
            CaptureItem::Notice(CaptureNotice::Opened { attempt }) => {
                sink.event(&WatchEvent::Opened { source: source_name.to_string(), attempt })?;
                continue;
            }
            CaptureItem::Notice(CaptureNotice::Reconnecting { attempt, delay_s, error }) => {
                sink.event(&WatchEvent::Reconnecting { attempt, delay_s, error })?;
                continue;
            }
            CaptureItem::Stalled { waited_s, stalls } => {
                sink.event(&WatchEvent::Stalled { waited_s, stalls })?;
                continue;
            }
            CaptureItem::Ended => break EndReason::EndOfStream,
            CaptureItem::Failed(e) => {
                sink.event(&WatchEvent::Stats(meter.stats(&capture, tracker.tracks().len())))?;
                return Err(e.into());
            }
        };
        let detection = detector.detect(&frame.image, None)?;
        let boxes: Vec<_> = detection.persons.iter().map(|p| (p.bbox, p.score)).collect();
        let update = tracker.update(&boxes);
        let event_at = |track_id| (track_id, frame.index, frame.time_s);
        for &id in &update.started {
            tracks_started += 1;
            let (track_id, frame, time_s) = event_at(id);
            sink.event(&WatchEvent::TrackStarted { track_id, frame, time_s })?;
        }
        for &id in &update.dropped {
            confirmer.forget(id);
            let (track_id, frame, time_s) = event_at(id);
            sink.event(&WatchEvent::TrackLost { track_id, frame, time_s })?;
        }
        let seen: Vec<(u64, Option<bool>)> =
            update.assigned.iter().zip(&detection.verdicts).filter_map(|(id, v)| id.map(|id| (id, v.fallen()))).collect();
        let confirmed = confirmer.update(frame.time_s, &seen);
        let annotated = (sink.wants_annotated() || !confirmed.is_empty()).then(|| draw(&frame.image, &detection, &update.assigned));
        let saved = match &annotated {
            Some(img) => sink.annotated(&frame, img, !confirmed.is_empty())?,
            None => None,
        };
        // The picture is drawn whenever a fall is confirmed; encoded once for all of them.
        let picture = match (&annotated, confirmed.is_empty()) {
            (Some(img), false) => Some(png_bytes(img).map_err(|e| format!("encoding the picture: {e}"))),
            _ => None,
        };
        for fall in &confirmed {
            let index = update.assigned.iter().position(|id| *id == Some(fall.track_id));
            let bbox = index.map_or([0.0; 4], |i| detection.persons[i].bbox.to_array());
            let alert = fall_alert(fall, &frame, &detection);
            let (alert_id, alert) = match &picture {
                Some(Ok(png)) => match sink.raise(&alert, png) {
                    Some(outcome) => (Some(alert.id.clone()), Some(outcome)),
                    None => (None, None),
                },
                Some(Err(why)) => (Some(alert.id.clone()), Some(Err(why.clone()))),
                None => (None, None),
            };
            sink.event(&WatchEvent::Fall {
                track_id: fall.track_id,
                frame: frame.index,
                time_s: frame.time_s,
                fallen_since_s: fall.fallen_since_s,
                fallen_frames: fall.fallen_frames,
                judged_frames: fall.judged_frames,
                bbox,
                alert_id,
                alert,
                image: saved.clone(),
            })?;
        }
        falls.extend(confirmed);
        let latency_s = meter.add(frame.captured_at);
        if config.frame_events {
            let tracks = update
                .assigned
                .iter()
                .enumerate()
                .filter_map(|(i, id)| {
                    id.map(|track_id| TrackSeen {
                        track_id,
                        bbox: detection.persons[i].bbox.to_array(),
                        score: detection.persons[i].score,
                        fallen: detection.verdicts.get(i).and_then(|v| v.fallen()),
                    })
                })
                .collect();
            sink.event(&WatchEvent::Frame { frame: frame.index, time_s: frame.time_s, latency_ms: 1000.0 * latency_s, tracks })?;
        }
        if meter.last_report.elapsed() >= stats_every {
            meter.last_report = Instant::now();
            sink.event(&WatchEvent::Stats(meter.stats(&capture, tracker.tracks().len())))?;
        }
    };
    let stats = meter.stats(&capture, tracker.tracks().len());
    sink.event(&WatchEvent::Stats(stats))?;
    sink.event(&WatchEvent::Ended { reason: end })?;
    capture.stop(Duration::from_secs(1));
    Ok(WatchSummary { end, falls, tracks_started, stats })
}

/// The fall alert of a confirmed fall: every person's verdict in the frame, the frame's picture
/// named as the saved frame is.
fn fall_alert(fall: &ConfirmedFall, frame: &Frame, detection: &FrameDetection) -> Alert {
    let mut alert = Alert::new(AlertKind::Fall, omobot_alert::now_unix_s());
    alert.id = format!("{}-watch-f{}-t{}", alert.id, frame.index, fall.track_id);
    alert.persons =
        detection.persons.iter().zip(&detection.verdicts).map(|(p, v)| PersonVerdict { score: p.score, fallen: v.fallen() }).collect();
    alert.image_name = Some(crate::outputs::frame_png_name(frame.index));
    alert
}

/// The detector's drawing ([`omobot_vision::annotate`]) with each track's id under its box.
fn draw(image: &RgbImage, detection: &FrameDetection, assigned: &[Option<u64>]) -> RgbImage {
    let mut out = omobot_vision::annotate(image, &detection.persons, &detection.verdicts);
    let Ok(font) = FontRef::try_from_slice(omobot_vision::FONT_BYTES) else { return out };
    let unit = (out.width().max(out.height()) as f32 / 640.0).max(1.0);
    let scale = PxScale::from(14.0 * unit);
    for (p, id) in detection.persons.iter().zip(assigned) {
        let Some(id) = id else { continue };
        let text = format!("#{id}");
        let (tw, th) = text_size(scale, &font, &text);
        let x = p.bbox.x1.max(0.0) as i32;
        let y = (p.bbox.y2 as i32 - th as i32 - 6).max(0);
        draw_filled_rect_mut(&mut out, Rect::at(x, y).of_size(tw + 6, th + 6), Rgb([20, 20, 20]));
        draw_text_mut(&mut out, Rgb([255, 255, 255]), x + 3, y + 3, scale, &font, &text);
    }
    out
}
