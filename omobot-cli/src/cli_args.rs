//! Command-line argument groups shared by several commands (datasets, pose runs, value lists),
//! mapped onto the libraries' types. Choice enums come from the libraries (`clap` features).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;
use omobot_eval::{ClassMap, Dataset, DatasetFormat, GroupSplit, PoseRunSpec};
use omobot_vision::{
    AimSearch, BackendChoice, ClassifierKind, DecodeParams, DetectConfig, FallDetector, HumanView, LetterboxMode, MAX_VIEWS, Pov,
    RotationFallback, RuntimeOptions, SearchKind, Spinning, ViewCriterion, ViewPolicy, ViewSearch,
};

/// How the pose model is fed and run (`detect`, `bench`, `eval-falls`, `train-mlp`).
#[derive(Args, Clone, Copy)]
pub struct RuntimeArgs {
    /// Input shape on a dynamic-shape model: `rect` (the smallest stride-32 rectangle, as
    /// Ultralytics' predictor) or `square` (always 640×640).
    #[arg(long, value_enum, default_value = "rect")]
    pub letterbox: LetterboxMode,
    /// ONNX Runtime intra-op threads (0 = one per physical core; `eval-falls` runs one per worker).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// When ONNX Runtime's idle threads busy-wait for work: `during-run` (between the operators of
    /// a frame, never after it), `off`, or `always` (ONNX Runtime's default: also for a while after
    /// every frame, a busy core between frames).
    #[arg(long, value_enum, default_value = "during-run")]
    pub spinning: Spinning,
}

impl RuntimeArgs {
    /// `config` with these settings.
    pub fn apply(&self, config: DetectConfig) -> DetectConfig {
        let runtime = RuntimeOptions { threads: self.threads, spinning: self.spinning, ..config.runtime };
        DetectConfig { letterbox: self.letterbox, runtime, ..config }
    }
}

/// Dataset options (`eval-falls`, `train-mlp`).
#[derive(Args, Clone)]
pub struct DatasetArgs {
    /// Dataset: a folder (fall/ + not-fall/, or images/ + labels/) or a CSV manifest.
    pub dataset: PathBuf,
    /// Dataset layout (default: detected).
    #[arg(long, value_enum)]
    pub format: Option<DatasetFormat>,
    /// YOLO class ids that mean "fallen" (the Kaggle set: 0 fall, 1 walking, 2 sitting).
    #[arg(long, value_delimiter = ',', default_value = "0")]
    pub fall_classes: Vec<u32>,
    /// Seed of the group split.
    #[arg(long, default_value_t = 42)]
    pub split_seed: u64,
    /// Share of images in the held-out test groups.
    #[arg(long, default_value_t = 0.3)]
    pub test_fraction: f64,
    /// Share of images in the validation groups.
    #[arg(long, default_value_t = 0.2)]
    pub val_fraction: f64,
}

impl DatasetArgs {
    /// Opens the dataset.
    pub fn open(&self) -> anyhow::Result<Dataset> {
        self.open_at(&self.dataset, self.format)
    }

    /// Opens another dataset with the same fall classes (e.g. a re-rendered copy of this one);
    /// every problem found (unreadable files, bad rows, unknown class ids, conflicting labels) is
    /// printed on stderr.
    pub fn open_at(&self, path: &Path, format: Option<DatasetFormat>) -> anyhow::Result<Dataset> {
        let classes = ClassMap { fall_classes: self.fall_classes.clone(), ..ClassMap::default() };
        let dataset = Dataset::open(path, format, classes).with_context(|| format!("opening {}", path.display()))?;
        for p in &dataset.problems {
            eprintln!("warning: {}: {}", p.place, p.message);
        }
        Ok(dataset)
    }

    /// The group split.
    pub fn split(&self) -> anyhow::Result<GroupSplit> {
        let ok = |f: f64| (0.0..=1.0).contains(&f);
        if !ok(self.test_fraction) || !ok(self.val_fraction) || self.test_fraction + self.val_fraction >= 1.0 {
            bail!("--test-fraction and --val-fraction must be in [0, 1] with a sum below 1");
        }
        Ok(GroupSplit { seed: self.split_seed, test_fraction: self.test_fraction, val_fraction: self.val_fraction })
    }
}

/// Pose options (`eval-falls`, `train-mlp`).
#[derive(Args, Clone)]
pub struct PoseArgs {
    /// Inference backend.
    #[arg(long, default_value = "auto")]
    pub backend: BackendChoice,
    /// Worker threads (0 = every core, at most 64); each runs its own single-threaded model.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Person-plane distance range for the human viewpoint, metres (the photos have no LiDAR scan).
    #[arg(long, num_args = 2, value_names = ["MIN", "MAX"], default_values_t = [1.0, 4.0])]
    pub range_m: Vec<f64>,
    /// Number of plane distances tried for the human viewpoint.
    #[arg(long, default_value_t = 5)]
    pub samples: usize,
    /// View search for the human viewpoint (comma-separated to evaluate several).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "ranked")]
    pub search: Vec<SearchKind>,
    /// Ranking input size for --search ranked.
    #[arg(long, default_value_t = 320)]
    pub rank_size: u32,
    /// A second model that only ranks the views of --search ranked (e.g.
    /// models/yolo11n-pose-int8.onnx); the chosen view still runs on the main model.
    #[arg(long)]
    pub rank_model: Option<PathBuf>,
    /// Aim heights of the virtual camera tried with each plane distance (1 = aim at the robot
    /// camera's axis, as the paper; more multiplies the views).
    #[arg(long, default_value_t = 1)]
    pub aim_heights: usize,
    /// How the view search ranks views (comma-separated to evaluate several).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "best-score")]
    pub view_criterion: Vec<ViewCriterion>,
    /// Range of the aim heights above the floor, metres.
    #[arg(long, num_args = 2, value_names = ["MIN", "MAX"], default_values_t = [0.15, 0.9])]
    pub aim_range_m: Vec<f64>,
    /// Minimum person score to keep a detection.
    #[arg(long, default_value_t = 0.25)]
    pub score: f32,
    /// Also search each frame turned by ±90° when no person scores this much upright (lying
    /// people the pose model misses).
    #[arg(long, value_name = "SCORE", default_value_t = 0.5)]
    pub rotate_below: f32,
    /// Never search turned frames.
    #[arg(long)]
    pub no_rotation: bool,
    #[command(flatten)]
    pub runtime: RuntimeArgs,
}

impl PoseArgs {
    /// The human view of one search and criterion, checked.
    pub fn human_view(&self, search: SearchKind, criterion: ViewCriterion) -> anyhow::Result<HumanView> {
        let view = HumanView {
            samples: self.samples,
            range_m: (self.range_m[0], self.range_m[1]),
            search: ViewSearch::new(search, self.rank_size),
            aim: AimSearch { count: self.aim_heights, min_m: self.aim_range_m[0], max_m: self.aim_range_m[1] },
            criterion,
            ..HumanView::default()
        };
        view.validate().context("--range-m / --samples / --aim-heights / --aim-range-m")?;
        Ok(view)
    }

    /// The view policies of a viewpoint: the robot's own, or one human view per `--search`.
    pub fn policies(&self, pov: Pov) -> anyhow::Result<Vec<ViewPolicy>> {
        match pov {
            Pov::Robot => Ok(vec![ViewPolicy::Robot]),
            Pov::Human => {
                let mut out = Vec::new();
                for s in dedup(&self.search) {
                    for c in dedup(&self.view_criterion) {
                        out.push(ViewPolicy::Human(self.human_view(s, c)?));
                    }
                }
                Ok(out)
            }
        }
    }

    /// Decoder thresholds.
    pub fn detect_config(&self) -> anyhow::Result<DetectConfig> {
        if !(0.0..=1.0).contains(&self.score) {
            bail!("--score must be in [0, 1]");
        }
        let config = DetectConfig { decode: DecodeParams { score_threshold: self.score, ..Default::default() }, ..Default::default() };
        Ok(self.runtime.apply(config))
    }

    /// A pose run of `model` with `policy`.
    pub fn spec(&self, model: &Path, policy: ViewPolicy) -> anyhow::Result<PoseRunSpec> {
        let rotation = self.rotation()?;
        Ok(PoseRunSpec {
            model: model.to_path_buf(),
            backend: self.backend,
            detect: self.detect_config()?,
            policy,
            rotation,
            rank_model: self.rank_model.clone(),
        })
    }

    /// The ±90° rotation fallback (`None` with --no-rotation), checked.
    pub fn rotation(&self) -> anyhow::Result<Option<RotationFallback>> {
        if !(0.0..=1.0).contains(&self.rotate_below) {
            bail!("--rotate-below must be in [0, 1]");
        }
        Ok((!self.no_rotation).then_some(RotationFallback { below_score: self.rotate_below }))
    }

    /// The settings in words, for reports.
    pub fn describe(&self) -> BTreeMap<String, String> {
        let searches: Vec<String> = dedup(&self.search).iter().map(|s| format!("{s:?}").to_lowercase()).collect();
        BTreeMap::from([
            ("human-view range".into(), format!("{}–{} m", self.range_m[0], self.range_m[1])),
            ("views".into(), format!("{} distance(s) × {} aim height(s) (at most {MAX_VIEWS})", self.samples, self.aim_heights.max(1))),
            ("aim heights".into(), format!("{}–{} m", self.aim_range_m[0], self.aim_range_m[1])),
            (
                "search".into(),
                match &self.rank_model {
                    Some(m) => format!("{} (rank size {}, ranked by {})", searches.join(", "), self.rank_size, m.display()),
                    None => format!("{} (rank size {})", searches.join(", "), self.rank_size),
                },
            ),
            ("person score".into(), self.score.to_string()),
            ("rotation fallback".into(), if self.no_rotation { "off".into() } else { format!("±90° below score {}", self.rotate_below) }),
        ])
    }
}

/// The items in first-seen order, without repeats.
pub fn dedup<T: PartialEq + Copy>(items: &[T]) -> Vec<T> {
    let mut out: Vec<T> = Vec::new();
    for &i in items {
        if !out.contains(&i) {
            out.push(i);
        }
    }
    out
}

/// The most values a `START:STOP:STEP` range may expand to.
pub const MAX_RANGE_VALUES: usize = 10_000;

/// Parses `START:STOP:STEP` (inclusive, within a small tolerance) or `a,b,c`.
pub fn parse_range(text: &str) -> anyhow::Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(':').collect();
    let num = |s: &str| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()).with_context(|| format!("`{s}` is not a number"));
    if parts.len() == 3 {
        let (a, b, s) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
        if s <= 0.0 || b < a {
            bail!("range `{text}` needs START <= STOP and STEP > 0");
        }
        let n = ((b - a) / s + 1e-9).floor();
        if n >= MAX_RANGE_VALUES as f64 {
            bail!("range `{text}` has more than {MAX_RANGE_VALUES} values");
        }
        // Rounded to 1e-9 so that 0.05·3 prints as 0.15.
        return Ok((0..=n as usize).map(|i| ((a + s * i as f64) * 1e9).round() / 1e9).collect());
    }
    let values: Vec<f64> = text.split(',').map(num).collect::<anyhow::Result<_>>()?;
    if values.len() > MAX_RANGE_VALUES {
        bail!("list `{text}` has more than {MAX_RANGE_VALUES} values");
    }
    Ok(values)
}

/// Where a run's alerts go besides its output folder (`omobot patrol`, `omobot ros sim|robot`):
/// responders, SMTP server and the second folder of the outbox.
#[derive(Args, Clone, Debug, Default)]
pub struct AlertArgs {
    /// Responder address for alerts (repeat for several; default: the configuration's [alerts] to,
    /// else responder@localhost).
    #[arg(long = "alert-to")]
    pub alert_to: Vec<String>,
    /// SMTP server for alerts (default: the configuration's, else .eml files in OUT/alerts).
    #[arg(long)]
    pub smtp_url: Option<String>,
    /// Second alert folder, used when OUT/outbox cannot be written (default: ~/.local/state/omobot/outbox).
    #[arg(long)]
    pub fallback_outbox: Option<PathBuf>,
}

#[cfg(test)]
mod tests {
    use super::parse_range;

    #[test]
    fn ranges_parse_inclusively() {
        assert_eq!(parse_range("0:55:5").unwrap().len(), 12);
        assert_eq!(parse_range("0.05:0.95:0.05").unwrap().len(), 19);
        assert_eq!(parse_range("10,20").unwrap(), vec![10.0, 20.0]);
        assert!(parse_range("5:0:1").is_err());
        assert!(parse_range("0:1:0").is_err());
        assert!(parse_range("a").is_err());
        assert!(parse_range("0:1e12:1").unwrap_err().to_string().contains("10000"));
    }
}

/// The fall detector of a live command (`watch`, `ros`): model, backend and classifier, the
/// robot's own view (the detector builder's defaults otherwise).
#[derive(Args, Clone)]
pub struct ModelArgs {
    /// Pose model (.onnx); default: models/yolo11n-pose-dynamic.onnx of this checkout.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Inference backend.
    #[arg(long, default_value = "auto")]
    pub backend: BackendChoice,
    /// Fall classifier.
    #[arg(long, value_enum, default_value = "mlp")]
    pub classifier: ClassifierKind,
    /// MLP weights for --classifier mlp (default: models/fall-mlp.json).
    #[arg(long)]
    pub mlp: Option<PathBuf>,
}

impl ModelArgs {
    /// The detector these arguments name.
    pub fn detector(&self) -> anyhow::Result<FallDetector> {
        let mut builder = FallDetector::builder().backend(self.backend).classifier(self.classifier);
        if let Some(m) = &self.model {
            builder = builder.model(m);
        }
        if let Some(m) = &self.mlp {
            builder = builder.mlp_path(m);
        }
        builder.build().context("loading the fall detector")
    }
}
