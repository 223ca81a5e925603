//! Watching image folders with the real pose model (no OpenCV needed): upright then fallen
//! photos give exactly one confirmed fall after the minimum time, raised into the alert outbox;
//! a followed folder that stops producing stalls; a folder that vanishes is reopened with
//! doubling waits, read on when it comes back, and given up on when it does not; a missing
//! camera fails with a clear error after bounded retries.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod support;

use std::cell::Cell;
use std::rc::Rc;

use omobot_alert::{Courier, CourierConfig, SinkSpec, default_sink_factory};
use omobot_stream::{
    CaptureConfig, CourierAlerts, EndReason, FrameMode, Outputs, ReconnectPolicy, SaveFrames, SourceSpec, StreamError, WatchConfig,
    WatchError, WatchEvent, watch,
};
use omobot_vision::FallConfirmConfig;
use support::{Kept, detector, empty, fallen, temp_dir, upright, write_folder};

fn every_frame() -> WatchConfig {
    WatchConfig {
        capture: CaptureConfig { mode: FrameMode::Every, ..CaptureConfig::default() },
        folder_fps: 4.0,
        confirm: FallConfirmConfig { min_fallen_s: Some(1.0), k_of_m: None, track_cooldown_s: 300.0, global_cooldown_s: 60.0 },
        frame_events: true,
        ..WatchConfig::default()
    }
}

#[test]
fn upright_then_fallen_photos_give_one_fall_after_the_minimum_time_into_the_outbox() {
    let dir = temp_dir("watch_folder_fall");
    let frames: Vec<_> = (0..4).map(|_| upright()).chain((0..8).map(|_| fallen())).collect();
    write_folder(&dir.join("frames"), &frames);
    let courier = Courier::start(CourierConfig::new(&dir.join("outbox")), default_sink_factory()).unwrap();
    let route = SinkSpec::eml(vec!["responder@example.org".into()], &dir.join("alerts"));
    let mut json = Vec::new();
    let mut sink = Kept::new();
    sink.outputs = Outputs {
        json: Some(&mut json),
        alerts: Some(CourierAlerts { courier: courier.handle(), route }),
        frames_dir: Some(dir.join("saved")),
        save_frames: SaveFrames::Falls,
        ..Outputs::default()
    };
    let source = SourceSpec::Folder { dir: dir.join("frames"), follow: false };
    let summary = watch(&source, &mut detector(), &every_frame(), &mut sink).unwrap();

    assert_eq!(summary.end, EndReason::EndOfStream);
    assert_eq!(summary.stats.frames, 12);
    assert_eq!((summary.stats.capture.read, summary.stats.capture.dropped), (12, 0), "every frame, none dropped");
    let falls = sink.falls();
    assert_eq!(falls.len(), 1, "one fall (three people lying, one event): {falls:?}");
    let WatchEvent::Fall { time_s, fallen_since_s, alert, image, .. } = falls[0] else { unreachable!() };
    assert!(*fallen_since_s >= 1.0, "not before the fallen photos (from 1.0 s): {fallen_since_s}");
    assert!(time_s - fallen_since_s >= 1.0 && *time_s <= 3.0, "confirmed once fallen for 1 s: {time_s} since {fallen_since_s}");
    let said = alert.as_ref().unwrap().as_ref().unwrap();
    assert!(said.starts_with("queued as"), "{said}");
    assert!(std::path::Path::new(image.as_ref().unwrap()).is_file(), "the fall's annotated frame is saved");
    let queued = std::fs::read_dir(dir.join("outbox")).unwrap().count();
    assert!(queued >= 1, "the alert is in the outbox");

    // The JSON lines say the same: one fall, the upright start, the end.
    drop(sink);
    let lines: Vec<serde_json::Value> = String::from_utf8(json).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let kinds: Vec<&str> = lines.iter().map(|l| l["event"].as_str().unwrap()).collect();
    assert_eq!(kinds.iter().filter(|k| **k == "fall").count(), 1);
    assert_eq!(kinds.first(), Some(&"opened"));
    assert_eq!(kinds.last(), Some(&"ended"));
    let upright_frames: Vec<&serde_json::Value> =
        lines.iter().filter(|l| l["event"] == "frame" && l["time_s"].as_f64().unwrap() < 1.0).collect();
    assert_eq!(upright_frames.len(), 4);
    for f in upright_frames {
        assert!(f["tracks"].as_array().unwrap().iter().all(|t| t["fallen"] != true), "no one fallen while upright: {f}");
    }
    courier.shutdown(std::time::Duration::from_secs(5));
}

#[test]
fn a_followed_folder_that_stops_producing_stalls_then_fails() {
    let dir = temp_dir("watch_folder_stall");
    write_folder(&dir, &[upright(), upright()]);
    let config = WatchConfig {
        capture: CaptureConfig { mode: FrameMode::Every, stall_s: 0.3, max_stalls: 2, ..CaptureConfig::default() },
        ..every_frame()
    };
    let mut sink = Kept::new();
    let err = watch(&SourceSpec::Folder { dir: dir.clone(), follow: true }, &mut detector(), &config, &mut sink).unwrap_err();
    match &err {
        WatchError::Stream(StreamError::Stalled { stalls: 2, source_name, .. }) => assert_eq!(source_name, &dir.display().to_string()),
        other => panic!("{other:?}"),
    }
    let stalls: Vec<u32> =
        sink.events.iter().filter_map(|e| if let WatchEvent::Stalled { stalls, .. } = e { Some(*stalls) } else { None }).collect();
    assert_eq!(stalls, vec![1], "one stall event, then the failure");
    assert_eq!(sink.ids_per_frame().len(), 2, "both images were watched first");
    assert!(matches!(sink.events.last(), Some(WatchEvent::Stats(s)) if s.frames == 2));
}

#[test]
fn a_vanished_folder_is_reopened_when_it_comes_back_and_given_up_on_when_it_does_not() {
    let dir = temp_dir("watch_folder_vanish");
    let live = dir.join("live");
    write_folder(&live, &[upright(), upright()]);
    let config = WatchConfig {
        capture: CaptureConfig {
            mode: FrameMode::Every,
            stall_s: 5.0,
            reconnect: ReconnectPolicy { first_delay_s: 0.1, max_delay_s: 0.4, max_attempts: 4 },
            ..CaptureConfig::default()
        },
        ..every_frame()
    };
    let frames_seen = Rc::new(Cell::new(0));
    let mut sink = Kept::new();
    let (seen, folder) = (Rc::clone(&frames_seen), live.clone());
    sink.on_event = Some(Box::new(move |e| match e {
        // The camera goes away after its second frame…
        WatchEvent::Frame { .. } => {
            seen.set(seen.get() + 1);
            if seen.get() == 2 || seen.get() == 3 {
                std::fs::remove_dir_all(&folder).unwrap();
            }
        }
        // …comes back during the second reopen wait with one more image, then goes for good.
        WatchEvent::Reconnecting { attempt: 2, .. } if seen.get() == 2 => {
            std::fs::create_dir_all(&folder).unwrap();
            empty().save(folder.join("frame-100.png")).unwrap();
        }
        _ => {}
    }));
    let err = watch(&SourceSpec::Folder { dir: live.clone(), follow: true }, &mut detector(), &config, &mut sink).unwrap_err();
    assert_eq!(frames_seen.get(), 3, "two frames, then the one after the reopen");
    let reconnects: Vec<(u32, f64)> = sink
        .events
        .iter()
        .filter_map(|e| if let WatchEvent::Reconnecting { attempt, delay_s, .. } = e { Some((*attempt, *delay_s)) } else { None })
        .collect();
    assert_eq!(reconnects, vec![(1, 0.1), (2, 0.2), (1, 0.1), (2, 0.2), (3, 0.4), (4, 0.4)]);
    let opened: Vec<u32> =
        sink.events.iter().filter_map(|e| if let WatchEvent::Opened { attempt, .. } = e { Some(*attempt) } else { None }).collect();
    assert_eq!(opened, vec![0, 2]);
    match err {
        WatchError::Stream(StreamError::GaveUp { attempts: 4, last, .. }) => {
            assert!(matches!(*last, StreamError::Open { .. }), "{last:?}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_missing_camera_fails_clearly_after_bounded_retries_and_a_missing_file_at_once() {
    let n = (90..200).find(|n| !std::path::Path::new(&format!("/dev/video{n}")).exists()).unwrap();
    let config = WatchConfig {
        capture: CaptureConfig {
            reconnect: ReconnectPolicy { first_delay_s: 0.01, max_delay_s: 0.02, max_attempts: 3 },
            ..CaptureConfig::default()
        },
        ..every_frame()
    };
    let mut sink = Kept::new();
    let err = watch(&SourceSpec::parse(&format!("/dev/video{n}"), false), &mut detector(), &config, &mut sink).unwrap_err();
    let chain = omobot_alert::error_chain(&err);
    assert!(chain.contains(&format!("/dev/video{n}")), "{chain}");
    match err {
        WatchError::Stream(StreamError::GaveUp { attempts: 3, .. }) => {}
        other => panic!("{other:?}"),
    }
    let tries = sink.events.iter().filter(|e| matches!(e, WatchEvent::Reconnecting { .. })).count();
    assert_eq!(tries, 3);

    let mut sink = Kept::new();
    let missing = std::env::temp_dir().join("omobot-no-such-video.avi");
    let err = watch(&SourceSpec::File(missing), &mut detector(), &config, &mut sink).unwrap_err();
    assert!(matches!(err, WatchError::Stream(StreamError::Open { .. } | StreamError::NoOpenCv { .. })), "{err:?}");
    assert!(!sink.events.iter().any(|e| matches!(e, WatchEvent::Reconnecting { .. })), "a file is not retried");
}
