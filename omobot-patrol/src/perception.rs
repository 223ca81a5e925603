//! What the mission needs from vision: a [`Perception`] reads one camera frame (with the LiDAR
//! scan taken with it) into a [`FrameDetection`] — persons, one verdict each. The pose model and
//! classifier behind it ([`omobot_vision::FallDetector`]) implement it; tests script it.

use image::RgbImage;
use omobot_core::LaserScan;
use omobot_vision::{FallDetector, FrameDetection, VisionError};

/// Errors of a perception.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionError {
    /// The pose model or the classifier failed.
    #[error("fall detection failed")]
    Vision(#[from] VisionError),
    /// Another perception failed.
    #[error("perception failed")]
    Other(#[source] Box<dyn std::error::Error + Send + Sync>),
}

/// Reads camera frames.
pub trait Perception {
    /// The persons in `image` and a verdict for each; `scan` is the LiDAR scan taken with it.
    fn perceive(&mut self, image: &RgbImage, scan: Option<&LaserScan>) -> Result<FrameDetection, PerceptionError>;
}

impl Perception for FallDetector {
    fn perceive(&mut self, image: &RgbImage, scan: Option<&LaserScan>) -> Result<FrameDetection, PerceptionError> {
        Ok(self.detect(image, scan)?)
    }
}
