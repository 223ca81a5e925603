//! Frame sources: what `omobot watch SOURCE` names (a V4L2 camera, a video file, an RTSP/HTTP
//! stream, an image folder), parsed into a [`SourceSpec`], and the [`FrameSource`] trait the
//! capture thread reads.

use std::fmt;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use image::RgbImage;

use crate::error::StreamError;
use crate::folder::{FolderCursor, FolderSource};

/// Where frames come from.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceSpec {
    /// A camera by index (`/dev/videoN` or `N`), through OpenCV's V4L2 backend.
    Device(u32),
    /// A video file, through OpenCV.
    File(PathBuf),
    /// A network stream (`rtsp://`, `http://`, `https://`), through OpenCV (FFmpeg).
    Url(String),
    /// A folder of images, read in name order (no OpenCV needed).
    Folder {
        /// The folder.
        dir: PathBuf,
        /// Keep watching the folder for new images after the last one (a live folder) instead
        /// of ending.
        follow: bool,
    },
}

impl SourceSpec {
    /// Parses `text`: `/dev/videoN` or a bare number is a camera, `rtsp://`, `http://`,
    /// `https://` a stream, an existing folder an image folder (followed when `follow_folder`),
    /// anything else a video file.
    pub fn parse(text: &str, follow_folder: bool) -> Self {
        let lower = text.to_ascii_lowercase();
        if let Some(n) = text.strip_prefix("/dev/video").and_then(|n| n.parse().ok()) {
            Self::Device(n)
        } else if let Ok(n) = text.parse() {
            Self::Device(n)
        } else if ["rtsp://", "rtsps://", "http://", "https://"].iter().any(|p| lower.starts_with(p)) {
            Self::Url(text.to_string())
        } else if std::path::Path::new(text).is_dir() {
            Self::Folder { dir: PathBuf::from(text), follow: follow_folder }
        } else {
            Self::File(PathBuf::from(text))
        }
    }

    /// Whether a failure to open or read this source is worth retrying (a camera being
    /// plugged back, a stream coming back, a live folder recreated); a missing file is not.
    pub fn reconnects(&self) -> bool {
        match self {
            Self::Device(_) | Self::Url(_) => true,
            Self::Folder { follow, .. } => *follow,
            Self::File(_) => false,
        }
    }

    /// What opens (and, after a failure, reopens) the source; `folder_fps` sets an image
    /// folder's frame times (frame k at k / fps). A reopened folder goes on after its last image.
    pub fn opener(&self, folder_fps: f64) -> Opener {
        let spec = self.clone();
        let cursor = Arc::new(Mutex::new(FolderCursor::default()));
        Box::new(move || -> Result<Box<dyn FrameSource>, StreamError> {
            match &spec {
                Self::Folder { dir, follow } => Ok(Box::new(FolderSource::resume(dir, *follow, folder_fps, Arc::clone(&cursor))?)),
                #[cfg(feature = "opencv")]
                _ => Ok(Box::new(crate::opencv_io::CvSource::open(&spec)?)),
                #[cfg(not(feature = "opencv"))]
                _ => Err(StreamError::NoOpenCv { source_name: spec.to_string() }),
            }
        })
    }
}

/// Opens a source: called once to start and again after each failure of a source that
/// [reconnects](SourceSpec::reconnects).
pub type Opener = Box<dyn FnMut() -> Result<Box<dyn FrameSource>, StreamError> + Send>;

impl fmt::Display for SourceSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Device(n) => write!(f, "/dev/video{n}"),
            Self::File(p) => write!(f, "{}", p.display()),
            Self::Url(u) => write!(f, "{u}"),
            Self::Folder { dir, .. } => write!(f, "{}", dir.display()),
        }
    }
}

/// One frame as a source reads it.
#[derive(Debug, Clone)]
pub struct SourceFrame {
    /// The picture.
    pub image: RgbImage,
    /// The frame's time in the media (a file's or folder's position), seconds; `None` for live
    /// sources, which are timed by when they were read.
    pub media_time_s: Option<f64>,
}

/// What one read gave.
#[derive(Debug)]
pub enum SourceRead {
    /// A frame.
    Frame(SourceFrame),
    /// No frame yet (a live folder without a new image): try again shortly.
    Pending,
    /// The source ended (the end of a file or of a folder that is not followed).
    End,
}

/// A source of frames, read by the capture thread.
pub trait FrameSource: Send {
    /// Reads the next frame. A live source that stops working returns an error (the capture
    /// then reopens it); a file returns [`SourceRead::End`] at its end.
    fn read(&mut self) -> Result<SourceRead, StreamError>;

    /// Frames per second the source says it runs at, when it says.
    fn fps(&self) -> Option<f64>;
}

/// Checks a frame's size against the vision pipeline's bounds.
pub(crate) fn check_frame_size(width: u32, height: u32) -> Result<(), StreamError> {
    if width == 0 || height == 0 || u64::from(width) * u64::from(height) > omobot_vision::MAX_IMAGE_PIXELS {
        return Err(StreamError::FrameSize { width, height });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_are_told_apart_by_their_names() {
        assert_eq!(SourceSpec::parse("/dev/video2", false), SourceSpec::Device(2));
        assert_eq!(SourceSpec::parse("0", false), SourceSpec::Device(0));
        assert_eq!(SourceSpec::parse("RTSP://cam/live", false), SourceSpec::Url("RTSP://cam/live".into()));
        assert_eq!(SourceSpec::parse("http://x/y.mjpg", false), SourceSpec::Url("http://x/y.mjpg".into()));
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().to_str().unwrap();
        assert_eq!(SourceSpec::parse(d, true), SourceSpec::Folder { dir: dir.path().into(), follow: true });
        assert_eq!(SourceSpec::parse("clip.avi", false), SourceSpec::File("clip.avi".into()));
        assert!(SourceSpec::Device(0).reconnects() && !SourceSpec::File("a".into()).reconnects());
        assert_eq!(SourceSpec::Device(3).to_string(), "/dev/video3");
    }
}
