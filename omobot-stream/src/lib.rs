//! Fall watching on a live source for omobot (`omobot watch SOURCE`): a V4L2 camera, a video
//! file or an RTSP/HTTP stream through OpenCV's `VideoCapture` (cargo feature `opencv`), or an
//! image folder (always). A capture thread keeps only the newest frame (counting the dropped
//! ones), stamps frames, reports stalls and reopens a failed camera with exponential backoff;
//! [`watch`] runs each frame through the fall detector, tracks persons across frames
//! ([`omobot_vision::Tracker`]), confirms a fall over time ([`omobot_vision::FallConfirmer`]) and
//! reports JSON-line events, statistics (fps, latency, drops), the annotated video or frames, and
//! fall alerts through the alert outbox ([`Outputs`]). The same capture is the hardware
//! backend's camera ([`CaptureCamera`], an [`omobot_patrol::CameraSource`]).

mod camera;
mod capture;
mod error;
mod events;
mod folder;
#[cfg(feature = "opencv")]
mod opencv_io;
mod outputs;
mod source;
mod watch;

pub use camera::{CaptureCamera, is_camera_folder, plug_robot_camera, robot_camera};
pub use capture::{Capture, CaptureConfig, CaptureCounts, CaptureItem, CaptureNotice, Frame, FrameMode, ReconnectPolicy};
pub use error::{StreamError, WatchError};
pub use events::{EndReason, TrackSeen, WatchEvent, WatchStats};
pub use folder::{FolderCursor, FolderSource};
#[cfg(feature = "opencv")]
pub use opencv_io::{CvSource, VideoFile, bgr_to_rgb, rgb_to_bgr};
pub use outputs::{CourierAlerts, FrameWriter, Outputs, SaveFrames};
pub use source::{FrameSource, Opener, SourceFrame, SourceRead, SourceSpec};
pub use watch::{WatchConfig, WatchSink, WatchSummary, watch, watch_opened};
