//! Helpers of the watch tests: the real pose model, frames made from the real photos
//! (`assets/images/bus.jpg` upright, the same photo turned a quarter as the fallen one — three
//! people lying — and `zidane.jpg` with two people), and a sink that keeps the events.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::new_without_default)]

use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage, imageops};
use omobot_stream::{Frame, Outputs, WatchError, WatchEvent, WatchSink};
use omobot_vision::{BackendChoice, FallDetector};

#[path = "../../../tests/common/mod.rs"]
mod common;

pub use common::root;

/// Width and height of the test frames.
pub const FRAME_W: u32 = 480;
/// Height of the test frames.
pub const FRAME_H: u32 = 480;

/// The fall detector with the workspace's default classifier and view, on the real model.
pub fn detector() -> FallDetector {
    FallDetector::builder().model(root().join("models/yolo11n-pose-dynamic.onnx")).backend(BackendChoice::Auto).build().unwrap()
}

/// `photo` scaled to fit a grey FRAME_W × FRAME_H frame, centred.
pub fn framed(photo: &RgbImage) -> RgbImage {
    let scale = (FRAME_W as f32 / photo.width() as f32).min(FRAME_H as f32 / photo.height() as f32);
    let (w, h) = ((photo.width() as f32 * scale).round() as u32, (photo.height() as f32 * scale).round() as u32);
    let small = imageops::resize(photo, w, h, imageops::FilterType::Triangle);
    let mut out = RgbImage::from_pixel(FRAME_W, FRAME_H, Rgb([114, 114, 114]));
    imageops::overlay(&mut out, &small, i64::from((FRAME_W - w) / 2), i64::from((FRAME_H - h) / 2));
    out
}

fn photo(name: &str) -> RgbImage {
    image::open(root().join("assets/images").join(name)).unwrap().to_rgb8()
}

/// bus.jpg, upright people.
pub fn upright() -> RgbImage {
    framed(&photo("bus.jpg"))
}

/// bus.jpg turned a quarter clockwise: the people lying.
pub fn fallen() -> RgbImage {
    framed(&imageops::rotate90(&photo("bus.jpg")))
}

/// zidane.jpg: two people.
pub fn two_people() -> RgbImage {
    framed(&photo("zidane.jpg"))
}

/// A frame without anyone.
pub fn empty() -> RgbImage {
    RgbImage::from_pixel(FRAME_W, FRAME_H, Rgb([114, 114, 114]))
}

/// Writes `frames` as `dir/frame-NNN.png`.
pub fn write_folder(dir: &Path, frames: &[RgbImage]) {
    std::fs::create_dir_all(dir).unwrap();
    for (i, f) in frames.iter().enumerate() {
        f.save(dir.join(format!("frame-{i:03}.png"))).unwrap();
    }
}

/// What a [`Kept`] sink calls on each event.
pub type OnEvent<'a> = Box<dyn FnMut(&WatchEvent) + 'a>;

/// A sink that keeps every event (and passes them on to an [`Outputs`]).
pub struct Kept<'a> {
    /// The events so far.
    pub events: Vec<WatchEvent>,
    /// Where else they go.
    pub outputs: Outputs<'a>,
    /// Called on each event with the events so far (to act on the source mid-watch).
    pub on_event: Option<OnEvent<'a>>,
}

impl<'a> Kept<'a> {
    /// Keeps events, no other output.
    pub fn new() -> Self {
        Self { events: Vec::new(), outputs: Outputs::default(), on_event: None }
    }

    /// The fall events.
    pub fn falls(&self) -> Vec<&WatchEvent> {
        self.events.iter().filter(|e| matches!(e, WatchEvent::Fall { .. })).collect()
    }

    /// Ids of the tracks started, in order.
    pub fn started(&self) -> Vec<u64> {
        self.events.iter().filter_map(|e| if let WatchEvent::TrackStarted { track_id, .. } = e { Some(*track_id) } else { None }).collect()
    }

    /// Ids of the tracks lost, in order.
    pub fn lost(&self) -> Vec<u64> {
        self.events.iter().filter_map(|e| if let WatchEvent::TrackLost { track_id, .. } = e { Some(*track_id) } else { None }).collect()
    }

    /// The track ids seen in each frame (needs frame events).
    pub fn ids_per_frame(&self) -> Vec<Vec<u64>> {
        self.events
            .iter()
            .filter_map(|e| match e {
                WatchEvent::Frame { tracks, .. } => {
                    let mut ids: Vec<u64> = tracks.iter().map(|t| t.track_id).collect();
                    ids.sort_unstable();
                    Some(ids)
                }
                _ => None,
            })
            .collect()
    }
}

impl WatchSink for Kept<'_> {
    fn event(&mut self, event: &WatchEvent) -> Result<(), WatchError> {
        self.outputs.event(event)?;
        if let Some(f) = self.on_event.as_mut() {
            f(event);
        }
        self.events.push(event.clone());
        Ok(())
    }

    fn wants_annotated(&self) -> bool {
        self.outputs.wants_annotated()
    }

    fn annotated(&mut self, frame: &Frame, image: &RgbImage, fall: bool) -> Result<Option<String>, WatchError> {
        self.outputs.annotated(frame, image, fall)
    }

    fn raise(&mut self, alert: &omobot_alert::Alert, png: &[u8]) -> Option<Result<String, String>> {
        self.outputs.raise(alert, png)
    }
}

/// A temporary folder under the target dir.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
