//! What a watch reports, one JSON line each (`{"event": "fall", ...}`).

use serde::Serialize;

use crate::capture::CaptureCounts;

/// A tracked person in one frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackSeen {
    /// Track id.
    pub track_id: u64,
    /// Box `[x1, y1, x2, y2]`, pixels.
    pub bbox: [f32; 4],
    /// Person score.
    pub score: f32,
    /// The verdict: fallen, not fallen, or not judged (`null`).
    pub fallen: Option<bool>,
}

/// Frame rate, latency and drops so far.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WatchStats {
    /// Frames processed.
    pub frames: u64,
    /// Capture counts (read, dropped, reopened).
    #[serde(flatten)]
    pub capture: CaptureCounts,
    /// Frames processed per wall-clock second since the first frame.
    pub fps: f64,
    /// Mean time from a frame's capture to the end of its processing, milliseconds.
    pub latency_ms_mean: f64,
    /// Longest such time, milliseconds.
    pub latency_ms_max: f64,
    /// Live tracks now.
    pub tracks: usize,
}

/// Why a watch ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The source ended (a file's or a folder's end).
    EndOfStream,
    /// The frame limit was reached.
    MaxFrames,
    /// The caller asked to stop.
    Stopped,
}

/// One event of a watch.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum WatchEvent {
    /// The source opened (again after failures when `attempt` > 0).
    Opened {
        /// The source.
        source: String,
        /// Reopen attempt that succeeded (0 for the first open).
        attempt: u32,
    },
    /// The source failed; a reopen follows.
    Reconnecting {
        /// Attempt number, from 1.
        attempt: u32,
        /// Wait before it, seconds.
        delay_s: f64,
        /// The failure.
        error: String,
    },
    /// No frame for a stall period.
    Stalled {
        /// Seconds since the last frame.
        waited_s: f64,
        /// Stall periods in a row.
        stalls: u32,
    },
    /// A person was first tracked.
    TrackStarted {
        /// Track id.
        track_id: u64,
        /// Frame index.
        frame: u64,
        /// Frame time, seconds.
        time_s: f64,
    },
    /// A track was dropped (not seen for too many frames).
    TrackLost {
        /// Track id.
        track_id: u64,
        /// Frame index.
        frame: u64,
        /// Frame time, seconds.
        time_s: f64,
    },
    /// One processed frame (only with [`crate::WatchConfig::frame_events`]).
    Frame {
        /// Frame index.
        frame: u64,
        /// Frame time, seconds.
        time_s: f64,
        /// From capture to the end of processing, milliseconds.
        latency_ms: f64,
        /// The tracked persons seen in it.
        tracks: Vec<TrackSeen>,
    },
    /// A confirmed fall.
    Fall {
        /// The fallen person's track.
        track_id: u64,
        /// Frame index.
        frame: u64,
        /// Frame time, seconds.
        time_s: f64,
        /// Judged fallen without interruption since, seconds.
        fallen_since_s: f64,
        /// Fallen frames among those counted.
        fallen_frames: usize,
        /// Judged frames counted.
        judged_frames: usize,
        /// The person's box, pixels.
        bbox: [f32; 4],
        /// The alert's id, when an alert was raised.
        alert_id: Option<String>,
        /// What became of the alert (queued where), or why it could not be raised.
        alert: Option<Result<String, String>>,
        /// The annotated frame saved, when frames are saved.
        image: Option<String>,
    },
    /// Periodic and final statistics.
    Stats(WatchStats),
    /// The watch ended.
    Ended {
        /// Why.
        reason: EndReason,
    },
}
