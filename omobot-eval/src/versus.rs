//! omobot against Ultralytics on the same images and model file, timed alternately in one run.
//!
//! Ultralytics runs in a Python child process (`scripts/ultralytics_worker.py`, its predictor
//! timed inside Python around `YOLO.predict(path)`); omobot runs in this process, timed around
//! [`load_rgb`] + [`FallDetector::detect`] (what `omobot detect` does per image). For every image
//! and iteration the contenders run one after the other, so that machine noise hits all of them;
//! the report holds per-image medians.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use omobot_vision::{FallDetector, VisionError, load_rgb};
use serde::{Deserialize, Serialize};

use crate::progress::Progress;

/// The most images one comparison times.
pub const MAX_VERSUS_IMAGES: usize = 10_000;
/// The most timed iterations per image.
pub const MAX_VERSUS_ITERATIONS: usize = 1_000;
/// The longest answer line read from the worker, bytes.
const MAX_ANSWER_BYTES: usize = 1 << 20;

/// Why a comparison could not run.
#[derive(Debug, thiserror::Error)]
pub enum VersusError {
    /// The Python worker could not be started.
    #[error("cannot start the Ultralytics worker `{python} {script}`")]
    Spawn {
        /// The interpreter.
        python: PathBuf,
        /// The worker script.
        script: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The worker stopped answering or answered something unreadable.
    #[error("the Ultralytics worker {0}")]
    Worker(String),
    /// Talking to the worker failed.
    #[error("the Ultralytics worker's pipe failed")]
    Pipe(#[source] std::io::Error),
    /// omobot failed on an image (the comparison needs every contender on every image).
    #[error("omobot ({contender}) failed on {image}")]
    Omobot {
        /// The contender's name.
        contender: String,
        /// The image.
        image: PathBuf,
        /// Why.
        #[source]
        source: Box<VisionError>,
    },
    /// A bound or an empty input.
    #[error("{0}")]
    Invalid(String),
}

/// What Ultralytics answered for one image.
#[derive(Debug, Clone, PartialEq, Deserialize)]
struct Answer {
    ms: Option<f64>,
    inference_ms: Option<f64>,
    persons: Option<usize>,
    error: Option<String>,
}

/// One timed Ultralytics prediction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UltralyticsRun {
    /// `YOLO.predict(path)` end to end.
    pub total: Duration,
    /// The predictor's own timing of the model call (ONNX Runtime's run and its tensor
    /// conversions), when the worker reported it.
    pub inference: Option<Duration>,
    /// Persons found.
    pub persons: usize,
}

/// The Ultralytics predictor in a child process.
pub struct UltralyticsWorker {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    /// The versions the worker reported (`ultralytics x.y.z, onnxruntime x.y.z`).
    pub versions: String,
}

impl UltralyticsWorker {
    /// Starts `python script model` and waits for its ready line.
    pub fn spawn(python: &Path, script: &Path, model: &Path) -> Result<Self, VersusError> {
        let mut child = Command::new(python)
            .arg(script)
            .arg(model)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|source| VersusError::Spawn { python: python.to_path_buf(), script: script.to_path_buf(), source })?;
        let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
            let _ = child.kill();
            return Err(VersusError::Worker("has no stdin/stdout".into()));
        };
        let mut worker = Self { child, stdin, stdout: BufReader::new(stdout), versions: String::new() };
        let ready: serde_json::Value = worker.read_line()?;
        if ready.get("ready").and_then(serde_json::Value::as_bool) != Some(true) {
            return Err(VersusError::Worker(format!("did not start: {ready}")));
        }
        let field = |k: &str| ready.get(k).and_then(serde_json::Value::as_str).unwrap_or("?").to_string();
        worker.versions = format!("ultralytics {}, onnxruntime {}", field("ultralytics"), field("onnxruntime"));
        Ok(worker)
    }

    fn read_line<T: serde::de::DeserializeOwned>(&mut self) -> Result<T, VersusError> {
        let mut line = String::new();
        let n = std::io::Read::take(&mut self.stdout, MAX_ANSWER_BYTES as u64).read_line(&mut line).map_err(VersusError::Pipe)?;
        if n == 0 {
            return Err(VersusError::Worker("exited (is ultralytics installed for that python?)".into()));
        }
        serde_json::from_str(line.trim()).map_err(|e| VersusError::Worker(format!("answered `{}`: {e}", line.trim())))
    }

    /// Ultralytics' predict time on `image`, its model call's share and the persons it found.
    pub fn predict(&mut self, image: &Path) -> Result<UltralyticsRun, VersusError> {
        let request = serde_json::json!({ "image": image.to_string_lossy() });
        writeln!(self.stdin, "{request}").and_then(|()| self.stdin.flush()).map_err(VersusError::Pipe)?;
        let answer: Answer = self.read_line()?;
        match answer {
            Answer { ms: Some(ms), inference_ms, persons, .. } if ms.is_finite() && ms >= 0.0 => Ok(UltralyticsRun {
                total: Duration::from_secs_f64(ms / 1e3),
                inference: inference_ms.filter(|m| m.is_finite() && (0.0..=ms).contains(m)).map(|m| Duration::from_secs_f64(m / 1e3)),
                persons: persons.unwrap_or(0),
            }),
            Answer { error: Some(e), .. } => Err(VersusError::Worker(format!("failed on {}: {e}", image.display()))),
            other => Err(VersusError::Worker(format!("answered {other:?}"))),
        }
    }
}

impl Drop for UltralyticsWorker {
    fn drop(&mut self) {
        let _ = writeln!(self.stdin, "{{\"quit\": true}}").and_then(|()| self.stdin.flush());
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if matches!(self.child.try_wait(), Ok(Some(_))) {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// One omobot contender: a name and its detector.
pub struct Contender {
    /// Name in the report (e.g. the model file's stem).
    pub name: String,
    /// The detector, as `omobot detect` builds it.
    pub detector: FallDetector,
}

/// One image's medians.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImageTimes {
    /// The image.
    pub image: PathBuf,
    /// Ultralytics' median, milliseconds.
    pub ultralytics_ms: f64,
    /// The median of Ultralytics' model call alone (its ONNX Runtime run), milliseconds, when
    /// the worker reported it.
    pub ultralytics_inference_ms: Option<f64>,
    /// Each contender's median, milliseconds (in the contenders' order).
    pub omobot_ms: Vec<f64>,
    /// Persons Ultralytics found.
    pub ultralytics_persons: usize,
    /// Persons each contender found.
    pub omobot_persons: Vec<usize>,
}

/// The whole comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VersusReport {
    /// The worker's versions.
    pub versions: String,
    /// The contenders' names.
    pub contenders: Vec<String>,
    /// Per image.
    pub images: Vec<ImageTimes>,
}

/// The median of timed runs (the upper one of an even count; zero when there are none).
pub fn median_duration(runs: Vec<Duration>) -> Duration {
    upper_median(runs, Ord::cmp).unwrap_or_default()
}

fn median_ms(runs: Vec<Duration>) -> f64 {
    median_duration(runs).as_secs_f64() * 1e3
}

/// The median of the finite `values` (0 when none).
fn median(values: impl IntoIterator<Item = f64>) -> f64 {
    upper_median(values.into_iter().filter(|x| x.is_finite()).collect(), f64::total_cmp).unwrap_or(0.0)
}

/// The middle value in `order` (the upper one of an even count; `None` when empty): the one
/// median of this module, for durations and ratios alike.
fn upper_median<T: Copy>(mut values: Vec<T>, order: impl FnMut(&T, &T) -> std::cmp::Ordering) -> Option<T> {
    values.sort_by(order);
    values.get(values.len() / 2).copied()
}

impl VersusReport {
    /// The median over the images `which` selects of contender `contender`'s time over Ultralytics'.
    pub fn median_ratio(&self, contender: usize, which: impl Fn(&ImageTimes) -> bool) -> f64 {
        median(self.images.iter().filter(|t| which(t)).filter_map(|t| Some(t.omobot_ms.get(contender)? / t.ultralytics_ms)))
    }

    /// The median over the images of Ultralytics' model call over its whole prediction: what a
    /// contender running the same ONNX Runtime session on the same input would take, as a ratio,
    /// if it spent nothing outside the model (`None` when the worker reported no model times).
    pub fn median_inference_share(&self) -> Option<f64> {
        let shares: Vec<f64> = self.images.iter().filter_map(|t| Some(t.ultralytics_inference_ms? / t.ultralytics_ms)).collect();
        (!shares.is_empty()).then(|| median(shares))
    }
}

/// How [`compare_with_ultralytics`] times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VersusTiming {
    /// Untimed runs per image and contender first.
    pub warmup: usize,
    /// Timed runs per image and contender.
    pub iterations: usize,
    /// Idle time before each run, so that one contender's idle threads (ONNX Runtime's pool
    /// spins for a while after a run unless told not to, as in Ultralytics) have stopped before
    /// the next contender starts.
    pub pause: Duration,
}

/// Times Ultralytics and every contender on each image, `timing.warmup` untimed then
/// `timing.iterations` timed runs each, alternating. Progress counts images.
pub fn compare_with_ultralytics(
    worker: &mut UltralyticsWorker,
    contenders: &mut [Contender],
    images: &[PathBuf],
    timing: VersusTiming,
    progress: &dyn Progress,
) -> Result<VersusReport, VersusError> {
    let VersusTiming { warmup, iterations, pause } = timing;
    if pause > Duration::from_secs(10) {
        return Err(VersusError::Invalid("the pause between runs is at most 10 s".into()));
    }
    if images.is_empty() || images.len() > MAX_VERSUS_IMAGES {
        return Err(VersusError::Invalid(format!("{} images; 1..={MAX_VERSUS_IMAGES} can be compared", images.len())));
    }
    if iterations == 0 || iterations > MAX_VERSUS_ITERATIONS || warmup > MAX_VERSUS_ITERATIONS {
        return Err(VersusError::Invalid(format!("iterations must be 1..={MAX_VERSUS_ITERATIONS} (warm-up ≤ the same)")));
    }
    progress.begin("versus", images.len());
    let mut out = Vec::with_capacity(images.len());
    for image in images {
        let mut ultra = Vec::with_capacity(iterations);
        let mut ultra_inference = Vec::with_capacity(iterations);
        let mut ours: Vec<Vec<Duration>> = vec![Vec::with_capacity(iterations); contenders.len()];
        let (mut ultra_persons, mut our_persons) = (0usize, vec![0usize; contenders.len()]);
        for round in 0..warmup + iterations {
            std::thread::sleep(pause);
            let run = worker.predict(image)?;
            ultra_persons = run.persons;
            if round >= warmup {
                ultra.push(run.total);
                ultra_inference.extend(run.inference);
            }
            for (i, c) in contenders.iter_mut().enumerate() {
                std::thread::sleep(pause);
                let fail = |source| VersusError::Omobot { contender: c.name.clone(), image: image.clone(), source: Box::new(source) };
                let t0 = Instant::now();
                let frame = load_rgb(image).map_err(fail)?;
                let found = c.detector.detect(&frame, None).map_err(fail)?;
                let dt = t0.elapsed();
                our_persons[i] = found.persons.len();
                if round >= warmup {
                    ours[i].push(dt);
                }
            }
        }
        out.push(ImageTimes {
            image: image.clone(),
            ultralytics_ms: median_ms(ultra),
            ultralytics_inference_ms: (!ultra_inference.is_empty()).then(|| median_ms(ultra_inference)),
            omobot_ms: ours.into_iter().map(median_ms).collect(),
            ultralytics_persons: ultra_persons,
            omobot_persons: our_persons,
        });
        progress.advance();
    }
    progress.end();
    Ok(VersusReport { versions: worker.versions.clone(), contenders: contenders.iter().map(|c| c.name.clone()).collect(), images: out })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts_and_nan() {
        assert_eq!(median([3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median([4.0, 1.0, 3.0, 2.0]), 3.0);
        assert_eq!(median([f64::NAN, 1.0]), 1.0);
        assert_eq!(median(std::iter::empty()), 0.0);
    }

    #[test]
    fn inference_share_is_the_median_of_the_reported_images() {
        let times = |total: f64, inference: Option<f64>| ImageTimes {
            image: PathBuf::from("x.jpg"),
            ultralytics_ms: total,
            ultralytics_inference_ms: inference,
            omobot_ms: vec![total],
            ultralytics_persons: 0,
            omobot_persons: vec![0],
        };
        let report = |images| VersusReport { versions: String::new(), contenders: vec!["m".into()], images };
        assert_eq!(report(vec![times(10.0, None)]).median_inference_share(), None);
        let r = report(vec![times(10.0, Some(8.0)), times(20.0, Some(10.0)), times(40.0, None), times(50.0, Some(45.0))]);
        assert_eq!(r.median_inference_share(), Some(0.8));
    }

    #[test]
    fn a_worker_that_is_not_there_is_a_clear_error() {
        let e = UltralyticsWorker::spawn(Path::new("/nonexistent/python3"), Path::new("w.py"), Path::new("m.onnx")).err();
        assert!(matches!(e, Some(VersusError::Spawn { .. })), "{e:?}");
    }

    #[test]
    fn a_worker_that_exits_at_once_is_a_clear_error() {
        // `true` exits without a ready line.
        let e = UltralyticsWorker::spawn(Path::new("true"), Path::new("x"), Path::new("y")).err();
        assert!(matches!(&e, Some(VersusError::Worker(m)) if m.contains("exited")), "{e:?}");
    }
}
