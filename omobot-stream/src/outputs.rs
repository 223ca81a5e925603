//! The usual [`WatchSink`]: events as JSON lines, fall alerts into an [`omobot_alert::Courier`]'s
//! outbox (as the patrol raises them: stored durably, sent beside the watch), the annotated
//! video, and saved frames (every frame or the falls' frames only).

use std::io::Write;
use std::path::PathBuf;

use image::RgbImage;
use omobot_alert::Alert;

use crate::capture::Frame;
use crate::error::{StreamError, WatchError};
use crate::events::WatchEvent;
use crate::watch::WatchSink;

/// Where a fall alert goes: a running courier and the route it is sent on (omobot-alert's, as the
/// patrol raises its alerts).
pub use omobot_alert::CourierAlerts;

/// Takes the annotated frames one by one (the annotated video).
pub trait FrameWriter {
    /// Appends a frame.
    fn write(&mut self, image: &RgbImage) -> Result<(), StreamError>;
}

#[cfg(feature = "opencv")]
impl FrameWriter for crate::opencv_io::VideoFile {
    fn write(&mut self, image: &RgbImage) -> Result<(), StreamError> {
        crate::opencv_io::VideoFile::write(self, image)
    }
}

/// Which annotated frames are saved as PNG files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SaveFrames {
    /// None.
    #[default]
    None,
    /// The frames a fall was confirmed in.
    Falls,
    /// Every frame.
    All,
}

/// Events as JSON lines, alerts, video and frames.
#[derive(Default)]
pub struct Outputs<'a> {
    /// JSON lines of events.
    pub json: Option<&'a mut dyn Write>,
    /// Fall alerts.
    pub alerts: Option<CourierAlerts>,
    /// The annotated video.
    pub video: Option<Box<dyn FrameWriter + 'a>>,
    /// Folder the saved frames go to (`frame-000123.png`).
    pub frames_dir: Option<PathBuf>,
    /// Which frames are saved.
    pub save_frames: SaveFrames,
}

fn output_err(what: &str, cause: impl std::error::Error + Send + Sync + 'static) -> WatchError {
    WatchError::Output { what: what.to_string(), cause: Box::new(cause) }
}

impl WatchSink for Outputs<'_> {
    fn event(&mut self, event: &WatchEvent) -> Result<(), WatchError> {
        if let Some(out) = self.json.as_mut() {
            let line = serde_json::to_string(event).map_err(|e| output_err("an event", e))?;
            writeln!(out, "{line}").and_then(|()| out.flush()).map_err(|e| output_err("the events", e))?;
        }
        Ok(())
    }

    fn wants_annotated(&self) -> bool {
        self.video.is_some() || (self.frames_dir.is_some() && self.save_frames == SaveFrames::All)
    }

    fn annotated(&mut self, frame: &Frame, image: &RgbImage, fall: bool) -> Result<Option<String>, WatchError> {
        if let Some(video) = self.video.as_mut() {
            video.write(image)?;
        }
        let save = match self.save_frames {
            SaveFrames::None => false,
            SaveFrames::Falls => fall,
            SaveFrames::All => true,
        };
        match &self.frames_dir {
            Some(dir) if save => {
                let path = dir.join(frame_png_name(frame.index));
                omobot_vision::save_png(image, &path)?;
                Ok(Some(path.display().to_string()))
            }
            _ => Ok(None),
        }
    }

    fn raise(&mut self, alert: &Alert, png: &[u8]) -> Option<Result<String, String>> {
        let a = self.alerts.as_ref()?;
        Some(a.raise(alert, Some(png)).map(|r| r.to_string()))
    }
}

/// The file name of frame `index`'s picture: the saved frame and the alert's attachment share it,
/// so a responder's picture can be found among the saved frames.
pub(crate) fn frame_png_name(index: u64) -> String {
    format!("frame-{index:06}.png")
}
