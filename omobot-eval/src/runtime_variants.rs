//! Detectors that differ only in how they run (ONNX Runtime settings, input shape) timed on one
//! frame as a camera would deliver it: a gap before every frame, latency alternating between the
//! variants so that machine noise hits all of them, and the CPU time each costs per frame
//! measured one variant at a time (the process's CPU clock counts every thread, so alternating
//! would charge one variant's spinning pool to the next).

use std::time::{Duration, Instant};

use image::RgbImage;
use omobot_vision::{FallDetector, VisionError};

use crate::cpu_time::process_cpu_time;
use crate::versus::median_duration;

/// The longest gap between frames.
pub const MAX_FRAME_GAP: Duration = Duration::from_secs(10);
/// The most timed frames per variant.
pub const MAX_VARIANT_FRAMES: usize = 1_000;
/// Idle time before each variant's CPU block, so that the previous variant's pool is asleep.
const SETTLE: Duration = Duration::from_millis(500);

/// One variant's figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VariantTime {
    /// Median latency of one frame (the detector's whole pipeline).
    pub median: Duration,
    /// CPU time of the whole process per frame, the gap included (`None` where the process's CPU
    /// time cannot be read).
    pub cpu_per_frame: Option<Duration>,
}

/// Times every detector on `frame`, `frames` frames each (at least 1, at most
/// [`MAX_VARIANT_FRAMES`]) with `gap` (at most [`MAX_FRAME_GAP`]) before each one, after one
/// untimed warm-up frame. The results are in the detectors' order.
pub fn time_runtime_variants(
    detectors: &mut [FallDetector],
    frame: &RgbImage,
    frames: usize,
    gap: Duration,
) -> Result<Vec<VariantTime>, VisionError> {
    let frames = frames.clamp(1, MAX_VARIANT_FRAMES);
    let gap = gap.min(MAX_FRAME_GAP);
    for d in detectors.iter_mut() {
        d.detect(frame, None)?;
    }
    let mut latencies: Vec<Vec<Duration>> = vec![Vec::with_capacity(frames); detectors.len()];
    for _ in 0..frames {
        for (d, t) in detectors.iter_mut().zip(&mut latencies) {
            std::thread::sleep(gap);
            let t0 = Instant::now();
            std::hint::black_box(d.detect(frame, None)?);
            t.push(t0.elapsed());
        }
    }
    let mut out = Vec::with_capacity(detectors.len());
    for (d, t) in detectors.iter_mut().zip(latencies) {
        std::thread::sleep(SETTLE);
        let before = process_cpu_time();
        for _ in 0..frames {
            std::thread::sleep(gap);
            std::hint::black_box(d.detect(frame, None)?);
        }
        let cpu_per_frame = before.zip(process_cpu_time()).map(|(b, a)| a.saturating_sub(b) / frames as u32);
        out.push(VariantTime { median: median_duration(t), cpu_per_frame });
    }
    Ok(out)
}
