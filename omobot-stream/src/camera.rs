//! The robot's camera for the hardware backend ([`omobot_patrol::CameraSource`]): a
//! [`CaptureCamera`] reads a V4L2 device, a video file or an RTSP/HTTP stream through the
//! capture thread (newest frame only, reopened with backoff; OpenCV sources need the `opencv`
//! feature), and [`robot_camera`] opens what a robot configuration names: an existing folder is
//! read as before ([`omobot_patrol::FolderCamera`], the newest image a capture process wrote),
//! anything else through a [`CaptureCamera`].

use std::path::Path;

use omobot_patrol::{BackendError, CameraSource, FolderCamera, HardwareBackend};

use crate::capture::{Capture, CaptureConfig, FrameMode};
use crate::error::StreamError;
use crate::source::SourceSpec;

/// A capture thread on a camera, file or stream, polled for its newest frame.
pub struct CaptureCamera {
    spec: SourceSpec,
    config: CaptureConfig,
    capture: Capture,
}

impl std::fmt::Debug for CaptureCamera {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CaptureCamera").field("spec", &self.spec).field("counts", &self.capture.counts()).finish()
    }
}

impl CaptureCamera {
    /// Starts reading `spec` (newest frame only; a camera or stream is reopened with the
    /// default backoff). A device or file that does not exist is refused here, naming it.
    pub fn open(spec: SourceSpec) -> Result<Self, StreamError> {
        let missing = |what: &str| StreamError::Open {
            source_name: spec.to_string(),
            cause: Some(Box::new(std::io::Error::new(std::io::ErrorKind::NotFound, format!("no such {what}")))),
        };
        match &spec {
            SourceSpec::Device(_) if !Path::new(&spec.to_string()).exists() => return Err(missing("device")),
            SourceSpec::File(p) if !p.is_file() => return Err(missing("file")),
            _ => {}
        }
        let config = CaptureConfig { mode: FrameMode::Newest, reconnects: spec.reconnects(), ..CaptureConfig::default() };
        let capture = Capture::start(spec.opener(FOLDER_FPS), &spec.to_string(), config)?;
        Ok(Self { spec, config, capture })
    }

    /// What is read.
    pub fn spec(&self) -> &SourceSpec {
        &self.spec
    }
}

/// Frame rate given to an image folder read through the capture (a live folder is read as its
/// images come; the rate only spaces a folder's existing images).
const FOLDER_FPS: f64 = 10.0;

impl CaptureCamera {
    /// Starts a fresh capture on the same source (the capture itself backs off between opens).
    fn restart(&mut self) -> Result<(), BackendError> {
        self.capture = Capture::start(self.spec.opener(FOLDER_FPS), &self.spec.to_string(), self.config)
            .map_err(|e| BackendError::Device { device: self.spec.to_string(), source: std::io::Error::other(e) })?;
        Ok(())
    }
}

impl CameraSource for CaptureCamera {
    fn latest_frame(&mut self) -> Result<Option<omobot_patrol::Frame>, BackendError> {
        match self.capture.poll_latest() {
            Ok(Some(frame)) => Ok(Some(omobot_patrol::Frame { image: frame.image, source: None })),
            Ok(None) if self.capture.is_finished() && self.spec.reconnects() => {
                // A live source that ended: start reading it again.
                self.restart()?;
                Ok(None)
            }
            Ok(None) => Ok(None),
            Err(e) => {
                let error = BackendError::Device { device: self.spec.to_string(), source: std::io::Error::other(e) };
                if self.spec.reconnects() {
                    // Reported once; the next frame is looked for on a fresh capture.
                    self.restart()?;
                }
                Err(error)
            }
        }
    }
}

/// The camera a robot configuration names (`[hardware] camera_dir`): an existing folder is read
/// for its newest image ([`FolderCamera`]); `/dev/videoN`, a video file or an `rtsp://`,
/// `http://` URL through a [`CaptureCamera`] (OpenCV; without the `opencv` feature the first
/// frame fails with [`StreamError::NoOpenCv`]).
pub fn robot_camera(text: &str) -> Result<Box<dyn CameraSource>, StreamError> {
    match SourceSpec::parse(text, true) {
        SourceSpec::Folder { dir, .. } => Ok(Box::new(FolderCamera::new(dir))),
        spec => Ok(Box::new(CaptureCamera::open(spec)?)),
    }
}

/// Whether `text` names a folder (the hardware backend's default camera reads it already).
pub fn is_camera_folder(text: &str) -> bool {
    matches!(SourceSpec::parse(text, true), SourceSpec::Folder { .. })
}

/// Plugs the camera a robot configuration names (`[hardware] camera_dir`) into a hardware
/// backend: nothing to do without one or for a folder (the backend reads a folder itself); a
/// device, file or URL is opened through a [`CaptureCamera`] and put into the backend's
/// [`omobot_patrol::CameraSlot`]. Returns whether a capture was plugged in. The one place the
/// robot service and the ROS node open the robot's camera.
pub fn plug_robot_camera(backend: &HardwareBackend, camera: Option<&Path>) -> Result<bool, StreamError> {
    let Some(text) = camera.map(|p| p.to_string_lossy()) else { return Ok(false) };
    match SourceSpec::parse(&text, true) {
        SourceSpec::Folder { .. } => Ok(false),
        spec => {
            backend.camera_slot().replace(Some(Box::new(CaptureCamera::open(spec)?)));
            Ok(true)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_device_or_file_is_refused_by_name() {
        let e = CaptureCamera::open(SourceSpec::Device(97)).unwrap_err();
        assert!(omobot_alert::error_chain(&e).contains("/dev/video97"), "{e}");
        let e = robot_camera("/nonexistent/clip.avi").err().unwrap();
        assert!(omobot_alert::error_chain(&e).contains("/nonexistent/clip.avi"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        assert!(is_camera_folder(dir.path().to_str().unwrap()));
        let mut folder = robot_camera(dir.path().to_str().unwrap()).unwrap();
        assert!(folder.latest_frame().unwrap().is_none());
    }
}
