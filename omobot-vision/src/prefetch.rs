//! Decoding the next images on another thread while the model runs on the current one.
//!
//! [`Prefetch`] walks a list of image paths on a background thread, reading and decoding each
//! (as [`load_rgb`]) at most `depth` images ahead of the consumer, and hands them over in order.
//! Memory is bounded by `depth` decoded images (each at most [`crate::MAX_IMAGE_PIXELS`]); a file
//! that cannot be read or decoded arrives as its error in its place, and the walk goes on.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use image::RgbImage;

use crate::error::VisionError;
use crate::image_io::load_rgb;

/// The most images decoded ahead of the consumer.
pub const MAX_PREFETCH_DEPTH: usize = 8;

/// One image of a [`Prefetch`]: its path and the decoded image or why it could not be read.
pub type Prefetched = (PathBuf, Result<RgbImage, VisionError>);

/// Images decoded ahead on a background thread, yielded in the order of the paths given.
///
/// ```no_run
/// use omobot_vision::Prefetch;
/// let paths = vec!["a.jpg".into(), "b.jpg".into()];
/// for (path, image) in Prefetch::new(paths, 2) {
///     match image {
///         Ok(img) => println!("{}: {}×{}", path.display(), img.width(), img.height()),
///         Err(e) => eprintln!("{}: {e}", path.display()),
///     }
/// }
/// ```
pub struct Prefetch {
    receiver: Option<Receiver<Prefetched>>,
    worker: Option<JoinHandle<()>>,
    /// Paths decoded on the consumer's thread when no worker thread could be started.
    inline: std::vec::IntoIter<PathBuf>,
}

impl Prefetch {
    /// Starts decoding `paths` on a background thread, at most `depth` images ahead (clamped to
    /// 1..=[`MAX_PREFETCH_DEPTH`]). If the thread cannot be started, images are decoded on the
    /// consumer's thread as they are asked for (same order, same errors).
    pub fn new(paths: Vec<PathBuf>, depth: usize) -> Self {
        let (sender, receiver) = sync_channel(depth.clamp(1, MAX_PREFETCH_DEPTH));
        // The paths go to the worker only once it runs, so a refused thread leaves them here.
        let (hand_over, paths_in) = std::sync::mpsc::channel::<Vec<PathBuf>>();
        let spawned = std::thread::Builder::new().name("omobot-prefetch".into()).spawn(move || {
            if let Ok(paths) = paths_in.recv() {
                decode_into(paths, &sender);
            }
        });
        let Ok(worker) = spawned else {
            return Self { receiver: None, worker: None, inline: paths.into_iter() };
        };
        match hand_over.send(paths) {
            Ok(()) => Self { receiver: Some(receiver), worker: Some(worker), inline: Vec::new().into_iter() },
            Err(std::sync::mpsc::SendError(paths)) => Self { receiver: None, worker: Some(worker), inline: paths.into_iter() },
        }
    }
}

fn decode_into(paths: Vec<PathBuf>, sender: &SyncSender<Prefetched>) {
    for path in paths {
        let image = load_rgb(&path);
        // The consumer dropped the iterator: stop decoding.
        if sender.send((path, image)).is_err() {
            return;
        }
    }
}

impl Iterator for Prefetch {
    type Item = Prefetched;

    fn next(&mut self) -> Option<Prefetched> {
        match &self.receiver {
            Some(receiver) => receiver.recv().ok(),
            None => self.inline.next().map(|path| {
                let image = load_rgb(&path);
                (path, image)
            }),
        }
    }
}

impl Drop for Prefetch {
    fn drop(&mut self) {
        // Dropping the receiver makes the worker's next send fail, so it stops within one image.
        self.receiver = None;
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_png(dir: &std::path::Path, name: &str, w: u32, h: u32) -> PathBuf {
        let path = dir.join(name);
        RgbImage::from_pixel(w, h, image::Rgb([10, 20, 30])).save(&path).unwrap();
        path
    }

    #[test]
    fn images_arrive_in_order_with_bad_files_in_their_place() {
        let dir = tempfile::tempdir().unwrap();
        let a = write_png(dir.path(), "a.png", 4, 3);
        let bad = dir.path().join("bad.png");
        std::fs::write(&bad, b"not an image").unwrap();
        let missing = dir.path().join("missing.png");
        let b = write_png(dir.path(), "b.png", 2, 5);
        let got: Vec<Prefetched> = Prefetch::new(vec![a.clone(), bad.clone(), missing.clone(), b.clone()], 1).collect();
        let names: Vec<&PathBuf> = got.iter().map(|(p, _)| p).collect();
        assert_eq!(names, vec![&a, &bad, &missing, &b]);
        assert_eq!(got[0].1.as_ref().map(|i| i.dimensions()).ok(), Some((4, 3)));
        assert!(got[1].1.is_err());
        assert!(got[2].1.is_err());
        assert_eq!(got[3].1.as_ref().map(|i| i.dimensions()).ok(), Some((2, 5)));
    }

    #[test]
    fn dropping_early_stops_the_worker() {
        let dir = tempfile::tempdir().unwrap();
        let paths: Vec<PathBuf> = (0..20).map(|i| write_png(dir.path(), &format!("{i}.png"), 3, 3)).collect();
        let mut prefetch = Prefetch::new(paths, 2);
        assert!(prefetch.next().is_some_and(|(_, r)| r.is_ok()));
        // Joins the worker: this returns only because the worker stops on the closed channel.
        drop(prefetch);
    }
}
