//! An image folder as a frame source (no OpenCV needed): the images in name order, frame k at
//! k / fps seconds; a followed folder is listed again for newer names after its last image (a
//! live folder a camera process writes into; write each image under a temporary name and rename
//! it into place). A cursor shared with the capture's reopen resumes after the last image read.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};

use crate::error::StreamError;
use crate::source::{FrameSource, SourceFrame, SourceRead, check_frame_size};

/// Where a folder source is: the last image it tried and how many frames it gave.
#[derive(Debug, Clone, Default)]
pub struct FolderCursor {
    /// The last image tried (read or refused).
    pub last: Option<PathBuf>,
    /// Frames given so far.
    pub frames: u64,
}

/// A folder of images read in name order.
#[derive(Debug)]
pub struct FolderSource {
    dir: PathBuf,
    follow: bool,
    fps: f64,
    queue: std::collections::VecDeque<PathBuf>,
    cursor: Arc<Mutex<FolderCursor>>,
}

/// The most images one listing queues (the rest are listed after these are read).
const MAX_QUEUED: usize = 4096;

impl FolderSource {
    /// Opens `dir` from its first image; `fps` times its frames (must be positive).
    pub fn open(dir: &Path, follow: bool, fps: f64) -> Result<Self, StreamError> {
        Self::resume(dir, follow, fps, Arc::new(Mutex::new(FolderCursor::default())))
    }

    /// Opens `dir` after the cursor's last image, updating `cursor` as images are read.
    pub fn resume(dir: &Path, follow: bool, fps: f64, cursor: Arc<Mutex<FolderCursor>>) -> Result<Self, StreamError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(StreamError::InvalidConfig(format!("folder fps must be positive, not {fps}")));
        }
        let mut source = Self { dir: dir.to_path_buf(), follow, fps, queue: Default::default(), cursor };
        source.list().map_err(|e| match e {
            StreamError::Folder { cause, .. } => StreamError::Open { source_name: dir.display().to_string(), cause: Some(cause) },
            other => other,
        })?;
        Ok(source)
    }

    /// Queues the images named after the cursor's last one.
    fn list(&mut self) -> Result<(), StreamError> {
        let files =
            omobot_vision::image_files(&self.dir).map_err(|e| StreamError::Folder { path: self.dir.clone(), cause: Box::new(e) })?;
        let last = self.cursor.lock().unwrap_or_else(PoisonError::into_inner).last.clone();
        self.queue = files.into_iter().filter(|p| last.as_ref().is_none_or(|l| p > l)).take(MAX_QUEUED).collect();
        Ok(())
    }
}

impl FrameSource for FolderSource {
    fn read(&mut self) -> Result<SourceRead, StreamError> {
        if self.queue.is_empty() {
            if !self.follow {
                return Ok(SourceRead::End);
            }
            if !self.dir.is_dir() {
                return Err(StreamError::Lost { source_name: self.dir.display().to_string(), cause: None });
            }
            self.list()?;
            if self.queue.is_empty() {
                return Ok(SourceRead::Pending);
            }
        }
        let Some(path) = self.queue.pop_front() else { return Ok(SourceRead::Pending) };
        let frames = {
            let mut c = self.cursor.lock().unwrap_or_else(PoisonError::into_inner);
            c.last = Some(path.clone());
            c.frames
        };
        let image = omobot_vision::load_rgb(&path).map_err(|e| StreamError::Folder { path: path.clone(), cause: Box::new(e) })?;
        check_frame_size(image.width(), image.height())?;
        self.cursor.lock().unwrap_or_else(PoisonError::into_inner).frames = frames + 1;
        Ok(SourceRead::Frame(SourceFrame { image, media_time_s: Some(frames as f64 / self.fps) }))
    }

    fn fps(&self) -> Option<f64> {
        Some(self.fps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, shade: u8) {
        image::RgbImage::from_pixel(8, 6, image::Rgb([shade; 3])).save(dir.join(name)).unwrap();
    }

    fn shade(read: SourceRead) -> (u8, f64) {
        match read {
            SourceRead::Frame(f) => (f.image.get_pixel(0, 0)[0], f.media_time_s.unwrap()),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn images_come_in_name_order_then_the_folder_ends_or_waits() {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "b.png", 20);
        write(dir.path(), "a.png", 10);
        let mut s = FolderSource::open(dir.path(), false, 4.0).unwrap();
        assert_eq!(shade(s.read().unwrap()), (10, 0.0));
        assert_eq!(shade(s.read().unwrap()), (20, 0.25));
        assert!(matches!(s.read().unwrap(), SourceRead::End));

        let mut live = FolderSource::open(dir.path(), true, 4.0).unwrap();
        live.read().unwrap();
        live.read().unwrap();
        assert!(matches!(live.read().unwrap(), SourceRead::Pending));
        write(dir.path(), "c.png", 30);
        assert_eq!(shade(live.read().unwrap()), (30, 0.5));
    }

    #[test]
    fn a_vanished_folder_is_lost_and_a_resumed_one_goes_on_after_its_last_image() {
        let dir = tempfile::tempdir().unwrap();
        let live = dir.path().join("live");
        std::fs::create_dir(&live).unwrap();
        write(&live, "a.png", 10);
        let cursor = Arc::new(Mutex::new(FolderCursor::default()));
        let mut s = FolderSource::resume(&live, true, 1.0, Arc::clone(&cursor)).unwrap();
        s.read().unwrap();
        std::fs::remove_dir_all(&live).unwrap();
        assert!(matches!(s.read(), Err(StreamError::Lost { .. })));
        assert!(matches!(FolderSource::resume(&live, true, 1.0, Arc::clone(&cursor)), Err(StreamError::Open { .. })));
        std::fs::create_dir(&live).unwrap();
        write(&live, "a.png", 10);
        write(&live, "b.png", 20);
        let mut s = FolderSource::resume(&live, true, 1.0, cursor).unwrap();
        assert_eq!(shade(s.read().unwrap()), (20, 1.0));
        assert!(FolderSource::open(&live, false, 0.0).is_err());
    }
}
