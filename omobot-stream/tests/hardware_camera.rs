//! The hardware backend's camera through OpenCV: a video made here with OpenCV's `VideoWriter`
//! from the committed photos (MJPG in .avi) is read by [`omobot_stream::CaptureCamera`] plugged
//! into [`omobot_patrol::HardwareBackend`] (its serial boards replaced by in-memory streams): the
//! backend's `capture` hands over the video's frames, newest first, each once.

#![cfg(feature = "opencv")]
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod support;

use std::io::Cursor;
use std::time::{Duration, Instant};

use image::{RgbImage, imageops};
use omobot_drive::RobotConfig;
use omobot_patrol::{HardwareBackend, HardwareConfig, HardwareSection, RobotBackend};
use omobot_stream::{CaptureCamera, SourceSpec, VideoFile, robot_camera};
use support::{root, temp_dir};

const W: u32 = 320;
const H: u32 = 240;

fn photo(name: &str) -> RgbImage {
    let p = image::open(root().join("assets/images").join(name)).unwrap().to_rgb8();
    imageops::resize(&p, W, H, imageops::FilterType::Triangle)
}

/// Mean absolute difference of two same-sized pictures, per channel value.
fn mean_diff(a: &RgbImage, b: &RgbImage) -> f64 {
    let total: u64 = a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| u64::from(x.abs_diff(*y))).sum();
    total as f64 / a.as_raw().len() as f64
}

fn backend() -> HardwareBackend {
    let section = HardwareSection { volts_per_count: Some(0.0125), ..HardwareSection::default() };
    let config = HardwareConfig::for_robot(&RobotConfig::default(), &section).unwrap();
    assert_eq!(config.lidar_port.0, "/dev/ttyUSB0");
    let quiet = || Box::new(Cursor::new(Vec::new())) as Box<dyn omobot_patrol::Port>;
    HardwareBackend::with_ports(config, quiet(), quiet(), quiet())
}

#[test]
fn the_hardware_backend_reads_a_video_file_through_the_opencv_capture() {
    let dir = temp_dir("hardware_camera");
    let clip = dir.join("camera.avi");
    let (bus, zidane) = (photo("bus.jpg"), photo("zidane.jpg"));
    let mut video = VideoFile::create(&clip, 10.0).unwrap();
    for i in 0..20 {
        video.write(if i < 10 { &bus } else { &zidane }).unwrap();
    }
    video.finish().unwrap();

    let mut robot = backend();
    assert!(robot.capture().unwrap().is_none(), "no camera configured: no frame");
    let camera = CaptureCamera::open(SourceSpec::File(clip.clone())).unwrap();
    let mut robot = robot.with_camera(Box::new(camera));
    let mut frames = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        if let Some(frame) = robot.capture().unwrap() {
            frames.push(frame.image);
        }
        // The mission polls the camera between control steps.
        std::thread::sleep(Duration::from_millis(30));
        if frames.len() >= 2 && mean_diff(frames.last().unwrap(), &zidane) < 12.0 {
            break;
        }
    }
    assert!(frames.len() >= 2, "only {} frames", frames.len());
    for f in &frames {
        assert_eq!(f.dimensions(), (W, H));
    }
    // The video's frames in order: bus.jpg first, zidane.jpg at the end (MJPG is lossy).
    assert!(mean_diff(&frames[0], &bus) < 12.0, "first frame differs from bus.jpg by {}", mean_diff(&frames[0], &bus));
    assert!(mean_diff(frames.last().unwrap(), &zidane) < 12.0);
    assert!(mean_diff(&frames[0], &zidane) > 30.0, "the two photos are told apart");
    // Each frame is handed over once: after the file's end nothing new comes.
    std::thread::sleep(Duration::from_millis(300));
    let mut late = 0;
    while robot.capture().unwrap().is_some() {
        late += 1;
    }
    assert!(late <= 1, "{late} frames after the end");
    assert!(robot.capture().unwrap().is_none());

    // A robot configuration naming the video (as `[hardware] camera_dir` may) opens the same capture.
    let mut named = backend().with_camera(robot_camera(clip.to_str().unwrap()).unwrap());
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut got = None;
    while got.is_none() && Instant::now() < deadline {
        got = named.capture().unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(got.unwrap().image.dimensions(), (W, H));
}
