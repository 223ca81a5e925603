//! Follows the dock's marker from frame to frame, as the docking simulator and the patrol's final
//! approach both do: each frame is searched around the corners of the last detection first
//! ([`MarkerDetector::detect_near`]) while that detection is recent enough, otherwise in the
//! whole frame; the frames and the frames the marker was found in are counted.

use image::RgbImage;

use crate::marker::{DetectError, MarkerDetection, MarkerDetector};

/// The marker's track through one approach's frames (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerTracker {
    /// The corners of a detection are searched around in this many frames after its own.
    window_frames: usize,
    /// Frames so far (the index of the next one).
    frames: usize,
    /// Frames the marker was found in.
    frames_seen: usize,
    /// The last detection's frame index and corners, pixels.
    last: Option<(usize, [[f64; 2]; 4])>,
}

impl MarkerTracker {
    /// A track with no frame yet, searching around a detection's corners in the `window_frames`
    /// frames after it (0: always the whole frame).
    pub fn new(window_frames: usize) -> Self {
        Self { window_frames, frames: 0, frames_seen: 0, last: None }
    }

    /// The corners the next frame is searched around first, if a detection is recent enough.
    pub fn search_corners(&self) -> Option<&[[f64; 2]; 4]> {
        self.last.as_ref().filter(|(k, _)| self.frames - k <= self.window_frames).map(|(_, corners)| corners)
    }

    /// The dock's marker in the next frame, through `detector` (the frame must be its camera's
    /// size); the frame is counted, unless detection fails.
    pub fn track(&mut self, detector: &MarkerDetector, frame: &RgbImage) -> Result<Option<MarkerDetection>, DetectError> {
        let seen = detector.detect_near(frame, self.search_corners())?;
        if let Some(d) = &seen {
            self.last = Some((self.frames, d.corners_px));
            self.frames_seen += 1;
        }
        self.frames += 1;
        Ok(seen)
    }

    /// Counts a frame the camera did not deliver (the marker not seen in it).
    pub fn skip(&mut self) {
        self.frames += 1;
    }

    /// Frames so far, delivered or not.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Frames the marker was found in.
    pub fn frames_seen(&self) -> usize {
        self.frames_seen
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CameraMount, DetectorSettings, DockMarker, MarkerRenderer, Nuisance, wall_background};
    use omobot_core::PinholeCamera;
    use omobot_drive::Pose2;

    #[test]
    fn searches_around_a_detection_for_its_window_then_the_whole_frame() {
        let camera = PinholeCamera::from_hfov(omobot_core::OMOBOT_CAMERA_HFOV_RAD, 480, 270).unwrap();
        let marker = DockMarker::default();
        let detector = MarkerDetector::new(marker, camera.clone(), DetectorSettings::default()).unwrap();
        let wall = wall_background(camera.width, camera.height);
        let mut renderer = MarkerRenderer::new(marker, camera, &wall, Nuisance::none(), 1).unwrap();
        let frame = renderer.render(&CameraMount::default().t_camera_marker(&Pose2::new(-0.4, 0.05, 0.1), &marker.t_dock_marker)).unwrap();

        let mut tracker = MarkerTracker::new(2);
        assert_eq!(tracker.search_corners(), None);
        let found = tracker.track(&detector, &frame).unwrap().unwrap();
        assert_eq!((tracker.frames(), tracker.frames_seen()), (1, 1));
        // The first and second frames after the detection are searched around its corners (the
        // first one is not delivered); the third is not.
        assert_eq!(tracker.search_corners(), Some(&found.corners_px));
        tracker.skip();
        assert_eq!(tracker.search_corners(), Some(&found.corners_px));
        // The wall alone, around the corners: nothing there nor in the whole frame.
        assert_eq!(tracker.track(&detector, &wall).unwrap(), None);
        assert_eq!((tracker.frames(), tracker.frames_seen()), (3, 1));
        assert_eq!(tracker.search_corners(), None);
        // Found again in the whole frame, at the same corners.
        let again = tracker.track(&detector, &frame).unwrap().unwrap();
        assert_eq!(again.corners_px, found.corners_px);
        assert_eq!((tracker.frames(), tracker.frames_seen()), (4, 2));
        // Around its own corners the next frame finds it within a pixel.
        let near = tracker.track(&detector, &frame).unwrap().unwrap();
        for (a, b) in near.corners_px.iter().zip(found.corners_px.iter()) {
            assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 1.0, "{a:?} vs {b:?}");
        }
        // A frame of the wrong size is an error and not counted.
        assert!(tracker.track(&detector, &RgbImage::new(64, 36)).is_err());
        assert_eq!((tracker.frames(), tracker.frames_seen()), (5, 3));
        // Window 0: always the whole frame.
        let mut whole = MarkerTracker::new(0);
        whole.track(&detector, &frame).unwrap().unwrap();
        assert_eq!(whole.search_corners(), None);
    }
}
