//! What the robot concludes from one camera frame: persons (the paper's human-viewpoint search
//! over the plane distances the LiDAR sees in the camera's field of view, or the robot's own
//! view) and a fall verdict per person from the configured classifier.

use omobot_core::{LaserScan, OMOBOT_CAMERA_HFOV_RAD, Person, PinholeCamera, ViewpointConfig, range_bounds_in_fov, sample_views_for_image};
use omobot_vision::{FallClassifier, PoseEstimator, Verdict, ViewSearch, VisionError};

/// Which viewpoint the detector uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Viewpoint {
    /// The frame as the low camera saw it.
    Robot,
    /// The paper's warp to sampled human-height viewpoints.
    Human,
}

/// The pose model and classifier with their settings.
pub struct FallDetector {
    /// The pose model.
    pub estimator: PoseEstimator,
    /// The fall classifier.
    pub classifier: Box<dyn FallClassifier + Send>,
    /// Robot or human viewpoint.
    pub viewpoint: Viewpoint,
    /// Robot camera calibration (rescaled to each frame), if known.
    pub camera: Option<PinholeCamera>,
    /// Views sampled for the human viewpoint.
    pub samples: usize,
    /// Range used when the scan has no return in the camera's field of view, metres.
    pub fallback_range_m: (f64, f64),
    /// The view search.
    pub search: ViewSearch,
}

/// The detector's reading of one frame.
#[derive(Debug, Clone)]
pub struct FrameReading {
    /// Persons, in the frame's pixels.
    pub persons: Vec<Person>,
    /// One verdict per person.
    pub verdicts: Vec<Verdict>,
    /// Plane distances tried, metres.
    pub range_m: Option<(f64, f64)>,
}

impl FrameReading {
    /// The verdict of the frame: fallen if any person is judged fallen, not fallen if some person
    /// is judged and none fallen, `None` when no person was judged.
    pub fn verdict(&self) -> Option<bool> {
        if self.verdicts.contains(&Verdict::Fallen) {
            Some(true)
        } else if self.verdicts.contains(&Verdict::NotFallen) {
            Some(false)
        } else {
            None
        }
    }
}

impl FallDetector {
    /// Reads a frame with the scan taken with it.
    pub fn read(&mut self, image: &image::RgbImage, scan: Option<&LaserScan>) -> Result<FrameReading, VisionError> {
        let (persons, range_m) = match self.viewpoint {
            Viewpoint::Robot => (self.estimator.detect(image)?, None),
            Viewpoint::Human => {
                let hfov = self.camera.as_ref().map_or(OMOBOT_CAMERA_HFOV_RAD, PinholeCamera::hfov_rad);
                let range = scan
                    .and_then(|s| range_bounds_in_fov(s, 0.0, hfov))
                    .map(|b| (b.min_m.max(0.3), b.max_m.max(b.min_m.max(0.3))))
                    .unwrap_or(self.fallback_range_m);
                let views = sample_views_for_image(
                    self.camera.as_ref(),
                    image.width(),
                    image.height(),
                    &ViewpointConfig::default(),
                    range.0,
                    range.1,
                    self.samples,
                )
                .map_err(|e| VisionError::InvalidParameter(e.to_string()))?;
                (self.estimator.detect_views(image, &views, self.search)?.persons, Some(range))
            }
        };
        let verdicts = persons.iter().map(|p| self.classifier.classify(p)).collect();
        Ok(FrameReading { persons, verdicts, range_m })
    }
}
