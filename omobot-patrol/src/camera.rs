//! The hardware backend's camera as a pluggable frame source: [`CameraSource`] hands the newest
//! frame a camera has (or nothing new). [`FolderCamera`] (the default) reads the newest JPEG or
//! PNG a capture process writes into a folder; `omobot-stream`'s `CaptureCamera` reads a V4L2
//! device, a video file or an RTSP/HTTP stream through OpenCV. [`CameraSlot`] lets a supervisor
//! swap the source of a backend it only sees through a shared reference.

use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::SystemTime;

use crate::backend::{BackendError, Frame};

/// A camera the hardware backend reads frames from.
pub trait CameraSource: Send {
    /// The newest frame not handed out yet; `None` when the camera has nothing new.
    fn latest_frame(&mut self) -> Result<Option<Frame>, BackendError>;
}

/// The newest image (JPEG or PNG, by modification time) of a folder a capture process writes
/// into; an image is handed out once.
#[derive(Debug, Clone)]
pub struct FolderCamera {
    dir: PathBuf,
    last_frame: Option<SystemTime>,
}

impl FolderCamera {
    /// Reads the newest image of `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into(), last_frame: None }
    }
}

impl CameraSource for FolderCamera {
    fn latest_frame(&mut self) -> Result<Option<Frame>, BackendError> {
        let dir = &self.dir;
        let newest = std::fs::read_dir(dir)
            .map_err(|source| BackendError::Device { device: dir.display().to_string(), source })?
            .filter_map(|e| e.ok())
            .filter(|e| omobot_vision::is_image_file(&e.path()))
            .filter_map(|e| e.metadata().ok().and_then(|m| m.modified().ok()).map(|t| (t, e.path())))
            .max_by_key(|(t, _)| *t);
        match newest {
            Some((t, path)) if self.last_frame.is_none_or(|l| t > l) => {
                self.last_frame = Some(t);
                let image = omobot_vision::load_rgb(&path).map_err(BackendError::Camera)?;
                Ok(Some(Frame { image, source: Some(path) }))
            }
            _ => Ok(None),
        }
    }
}

/// A shared hold on a backend's camera (clones share it): the backend reads through it, and
/// whoever holds a clone can replace the source (e.g. a service that built the backend from a
/// configuration and then opens the configured device).
#[derive(Clone, Default)]
pub struct CameraSlot(Arc<Mutex<Option<Box<dyn CameraSource>>>>);

impl std::fmt::Debug for CameraSlot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CameraSlot").field("has_source", &self.0.lock().map(|s| s.is_some()).unwrap_or(false)).finish()
    }
}

impl CameraSlot {
    /// A slot holding `source` (`None`: no camera).
    pub fn new(source: Option<Box<dyn CameraSource>>) -> Self {
        Self(Arc::new(Mutex::new(source)))
    }

    /// Replaces the source (`None`: no camera from now on).
    pub fn replace(&self, source: Option<Box<dyn CameraSource>>) {
        *self.0.lock().unwrap_or_else(PoisonError::into_inner) = source;
    }

    /// Whether a source is set.
    pub fn is_set(&self) -> bool {
        self.0.lock().unwrap_or_else(PoisonError::into_inner).is_some()
    }

    /// The source's newest frame (`None` without a source or without a new frame).
    pub fn latest_frame(&self) -> Result<Option<Frame>, BackendError> {
        match self.0.lock().unwrap_or_else(PoisonError::into_inner).as_mut() {
            Some(source) => source.latest_frame(),
            None => Ok(None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_folder_camera_hands_out_the_newest_image_once() {
        let dir = tempfile::tempdir().unwrap();
        let mut camera = FolderCamera::new(dir.path());
        assert!(camera.latest_frame().unwrap().is_none());
        let photo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/images/bus.jpg");
        std::fs::copy(&photo, dir.path().join("a.jpg")).unwrap();
        let frame = camera.latest_frame().unwrap().unwrap();
        assert_eq!(frame.source.as_deref(), Some(dir.path().join("a.jpg").as_path()));
        assert_eq!(frame.image.dimensions(), omobot_vision::load_rgb(&photo).unwrap().dimensions());
        assert!(camera.latest_frame().unwrap().is_none(), "an image is handed out once");
        let missing = FolderCamera::new(dir.path().join("nope")).latest_frame().unwrap_err();
        assert!(missing.to_string().contains("nope"), "{missing}");
    }

    #[test]
    fn a_slot_swaps_its_source_for_every_clone() {
        struct Counting(u32);
        impl CameraSource for Counting {
            fn latest_frame(&mut self) -> Result<Option<Frame>, BackendError> {
                self.0 += 1;
                Ok(Some(Frame { image: image::RgbImage::new(self.0, 1), source: None }))
            }
        }
        let slot = CameraSlot::default();
        assert!(!slot.is_set() && slot.latest_frame().unwrap().is_none());
        let held = slot.clone();
        held.replace(Some(Box::new(Counting(0))));
        assert!(slot.is_set());
        assert_eq!(slot.latest_frame().unwrap().unwrap().image.width(), 1);
        assert_eq!(held.latest_frame().unwrap().unwrap().image.width(), 2);
    }
}
