//! Watching videos through OpenCV with the real pose model. The videos are made here, with
//! OpenCV's `VideoWriter` (MJPG in .avi), from the real photos: upright people then the same
//! people lying give exactly one confirmed fall after the minimum time and an annotated video of
//! every frame; two people who leave the picture and come back keep their two track ids through
//! a short absence and get new ones after a long one; a video that ends ends the watch cleanly.

#![cfg(feature = "opencv")]
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod support;

use std::path::Path;

use image::RgbImage;
use omobot_stream::{
    CaptureConfig, CvSource, EndReason, FrameMode, FrameSource, Outputs, SourceRead, SourceSpec, VideoFile, WatchConfig, WatchEvent, watch,
};
use omobot_vision::{FallConfirmConfig, TrackerConfig};
use support::{Kept, detector, empty, fallen, temp_dir, two_people, upright};

/// Writes `frames` as an MJPG .avi at `fps`.
fn make_video(path: &Path, frames: &[RgbImage], fps: f64) {
    let mut video = VideoFile::create(path, fps).unwrap();
    for f in frames {
        video.write(f).unwrap();
    }
    video.finish().unwrap();
}

/// Frames in a video, read back through OpenCV.
fn count_frames(path: &Path) -> usize {
    let mut source = CvSource::open(&SourceSpec::File(path.to_path_buf())).unwrap();
    let mut n = 0;
    while let SourceRead::Frame(f) = source.read().unwrap() {
        assert_eq!(f.image.dimensions(), (support::FRAME_W, support::FRAME_H));
        n += 1;
    }
    n
}

fn every_frame(min_fallen_s: f64) -> WatchConfig {
    WatchConfig {
        capture: CaptureConfig { mode: FrameMode::Every, ..CaptureConfig::default() },
        confirm: FallConfirmConfig { min_fallen_s: Some(min_fallen_s), k_of_m: None, track_cooldown_s: 300.0, global_cooldown_s: 60.0 },
        frame_events: true,
        ..WatchConfig::default()
    }
}

#[test]
fn a_fall_in_a_video_is_confirmed_once_after_the_minimum_time_and_the_annotated_video_has_every_frame() {
    let dir = temp_dir("watch_video_fall");
    let clip = dir.join("fall.avi");
    let frames: Vec<_> = (0..5).map(|_| upright()).chain((0..10).map(|_| fallen())).collect();
    make_video(&clip, &frames, 5.0);
    assert_eq!(count_frames(&clip), 15);

    let annotated = dir.join("annotated.avi");
    let mut sink = Kept::new();
    sink.outputs = Outputs { video: Some(Box::new(VideoFile::create(&annotated, 5.0).unwrap())), ..Outputs::default() };
    let summary = watch(&SourceSpec::File(clip), &mut detector(), &every_frame(1.0), &mut sink).unwrap();
    drop(sink.outputs.video.take());

    assert_eq!(summary.end, EndReason::EndOfStream, "the file's end ends the watch");
    assert_eq!(summary.stats.frames, 15);
    assert_eq!(summary.stats.capture.dropped, 0);
    assert_eq!(summary.falls.len(), 1, "{:?}", summary.falls);
    let fall = summary.falls[0];
    assert!(fall.fallen_since_s >= 1.0, "the fall frames start at 1.0 s (frame 5 at 5 fps): {}", fall.fallen_since_s);
    assert!(fall.time_s - fall.fallen_since_s >= 1.0 - 1e-9, "{fall:?}");
    assert!(fall.time_s <= 2.4, "confirmed as soon as fallen for 1 s: {fall:?}");
    assert!(matches!(sink.events.last(), Some(WatchEvent::Ended { reason: EndReason::EndOfStream })));
    assert_eq!(count_frames(&annotated), 15, "the annotated video has every frame");
}

#[test]
fn two_people_keep_their_ids_through_a_short_absence_and_get_new_ones_after_a_long_one() {
    let dir = temp_dir("watch_video_return");
    let clip = dir.join("return.avi");
    let frames: Vec<_> = (0..3).map(|_| two_people()).chain((0..3).map(|_| empty())).chain((0..3).map(|_| two_people())).collect();
    make_video(&clip, &frames, 5.0);

    let short = WatchConfig { tracker: TrackerConfig { max_missed_frames: 5, ..TrackerConfig::default() }, ..every_frame(2.0) };
    let mut sink = Kept::new();
    watch(&SourceSpec::File(clip.clone()), &mut detector(), &short, &mut sink).unwrap();
    let ids = sink.ids_per_frame();
    assert_eq!(ids.len(), 9);
    assert_eq!(ids[0].len(), 2, "two people, two tracks: {ids:?}");
    assert_eq!(ids[0], ids[1]);
    assert!(ids[3..6].iter().all(Vec::is_empty), "{ids:?}");
    assert_eq!(ids[6], ids[0], "back within 5 frames: the same ids");
    let mut started = sink.started();
    started.sort_unstable();
    assert_eq!(started, ids[0]);
    assert!(sink.lost().is_empty());

    let long = WatchConfig { tracker: TrackerConfig { max_missed_frames: 1, ..TrackerConfig::default() }, ..every_frame(2.0) };
    let mut sink = Kept::new();
    watch(&SourceSpec::File(clip), &mut detector(), &long, &mut sink).unwrap();
    let ids = sink.ids_per_frame();
    assert_eq!(ids[0].len(), 2);
    assert_eq!(ids[6].len(), 2);
    assert!(ids[6].iter().all(|id| !ids[0].contains(id)), "gone for 3 frames > 1: new ids {ids:?}");
    let mut lost = sink.lost();
    lost.sort_unstable();
    assert_eq!(lost, ids[0], "the first two tracks were dropped");
    assert_eq!(sink.started().len(), 4);
    assert!(sink.falls().is_empty(), "no one fell");
}
