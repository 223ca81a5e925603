//! The errors of capture and watching, each keeping its cause.

use std::path::PathBuf;

/// A capture, source or output failure.
#[derive(Debug, thiserror::Error)]
pub enum StreamError {
    /// The source could not be opened (missing device or file, unreachable URL).
    #[error("cannot open {source_name}")]
    Open {
        /// The source, as given.
        source_name: String,
        /// Why (the OpenCV or file error; none when OpenCV only says it did not open).
        #[source]
        cause: Option<Box<dyn std::error::Error + Send + Sync>>,
    },
    /// A source that had produced frames stopped (a camera unplugged, a stream cut).
    #[error("lost {source_name}")]
    Lost {
        /// The source, as given.
        source_name: String,
        /// Why, when known.
        #[source]
        cause: Option<Box<dyn std::error::Error + Send + Sync>>,
    },
    /// The source kept failing: every reopen attempt failed.
    #[error("gave up on {source_name} after {attempts} reopen attempts")]
    GaveUp {
        /// The source, as given.
        source_name: String,
        /// Reopen attempts made.
        attempts: u32,
        /// The last failure.
        #[source]
        last: Box<StreamError>,
    },
    /// No frame arrived for too long.
    #[error("no frame from {source_name} for {waited_s:.1} s ({stalls} stalls in a row)")]
    Stalled {
        /// The source, as given.
        source_name: String,
        /// Seconds waited since the last frame.
        waited_s: f64,
        /// Stall periods in a row.
        stalls: u32,
    },
    /// A folder could not be listed or one of its images read.
    #[error("reading {}", path.display())]
    Folder {
        /// The folder or image.
        path: PathBuf,
        /// Why.
        #[source]
        cause: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A frame has a size the pipeline refuses (0 or over [`omobot_vision::MAX_IMAGE_PIXELS`]).
    #[error("frame of {width}×{height} pixels")]
    FrameSize {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// This source needs OpenCV, which this build leaves out.
    #[error("{source_name} needs OpenCV: rebuild with the cargo feature `opencv`")]
    NoOpenCv {
        /// The source, as given.
        source_name: String,
    },
    /// An OpenCV call failed.
    #[cfg(feature = "opencv")]
    #[error("OpenCV")]
    OpenCv(#[from] opencv::Error),
    /// A video could not be written.
    #[error("cannot write video {}", path.display())]
    VideoWrite {
        /// The video file.
        path: PathBuf,
        /// Why, when known.
        #[source]
        cause: Option<Box<dyn std::error::Error + Send + Sync>>,
    },
    /// The capture thread could not be started.
    #[error("cannot start the capture thread")]
    Thread(#[source] std::io::Error),
    /// A setting is out of range.
    #[error("invalid setting: {0}")]
    InvalidConfig(String),
}

/// A failure of [`crate::watch`].
#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    /// The source failed for good.
    #[error("source")]
    Stream(#[from] StreamError),
    /// The detector or a vision setting failed.
    #[error("vision")]
    Vision(#[from] omobot_vision::VisionError),
    /// An output (events, frames, video) could not be written.
    #[error("cannot write {what}")]
    Output {
        /// Which output.
        what: String,
        /// Why.
        #[source]
        cause: Box<dyn std::error::Error + Send + Sync>,
    },
}
