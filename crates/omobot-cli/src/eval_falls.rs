//! `omobot eval-falls`: every variant of pose model × viewpoint × classifier on a labelled dataset,
//! scored the same way, with `report.md`, `results.json`, a per-image CSV and a bar chart.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use omobot_eval::{
    ClassMap, Dataset, DatasetFormat, DatasetSummary, EvalReport, GroupSplit, ImageError, Part, Selection, VariantResult, write_csv,
};
use omobot_vision::{BackendChoice, DecodeParams, DetectConfig, FallClassifier, FallMlp, FallRules, Verdict, ViewSearch};
use plotters::prelude::*;

use crate::detect::{Pov, Search};
use crate::model_path::{resolve_mlp, resolve_model};
use crate::plot::{finish, init_fonts, plot_err};
use crate::pose_runs::{ImagePose, PoseSettings, run_poses};
use crate::workers::{progress_bar, worker_count};

/// The dataset layouts, for `--format`.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum FormatArg {
    /// `fall/` and `not-fall/` folders.
    Folders,
    /// `images/` + `labels/` (YOLO boxes).
    Yolo,
    /// A CSV manifest.
    Csv,
}

impl From<FormatArg> for DatasetFormat {
    fn from(f: FormatArg) -> Self {
        match f {
            FormatArg::Folders => Self::Folders,
            FormatArg::Yolo => Self::Yolo,
            FormatArg::Csv => Self::Csv,
        }
    }
}

/// The fall classifiers.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum ClassifierArg {
    /// The paper's keypoint rules.
    Rules,
    /// The 34-20-20-2 MLP (`--mlp`, default models/fall-mlp.json).
    Mlp,
}

impl ClassifierArg {
    fn name(self) -> &'static str {
        match self {
            Self::Rules => "rules",
            Self::Mlp => "mlp",
        }
    }
}

/// Which images to use.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum SplitArg {
    /// Every image.
    All,
    /// The training groups of the group split.
    Train,
    /// The validation groups.
    Val,
    /// The held-out test groups (what `train-mlp` never sees).
    Test,
}

/// Dataset options shared with `train-mlp`.
#[derive(Args, Clone)]
pub struct DatasetArgs {
    /// Dataset: a folder (fall/ + not-fall/, or images/ + labels/) or a CSV manifest.
    pub dataset: PathBuf,
    /// Dataset layout (default: detected).
    #[arg(long, value_enum)]
    pub format: Option<FormatArg>,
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
    pub fn open(&self) -> anyhow::Result<Dataset> {
        let classes = ClassMap { fall_classes: self.fall_classes.clone(), ..ClassMap::default() };
        Dataset::open(&self.dataset, self.format.map(Into::into), classes).with_context(|| format!("opening {}", self.dataset.display()))
    }

    pub fn split(&self) -> anyhow::Result<GroupSplit> {
        let ok = |f: f64| (0.0..=1.0).contains(&f);
        if !ok(self.test_fraction) || !ok(self.val_fraction) || self.test_fraction + self.val_fraction >= 1.0 {
            bail!("--test-fraction and --val-fraction must be in [0, 1] with a sum below 1");
        }
        Ok(GroupSplit { seed: self.split_seed, test_fraction: self.test_fraction, val_fraction: self.val_fraction })
    }
}

/// Pose options shared with `train-mlp`.
#[derive(Args, Clone)]
pub struct PoseArgs {
    /// Inference backend.
    #[arg(long, default_value = "auto")]
    pub backend: BackendChoice,
    /// Worker threads (0 = every core); each runs its own single-threaded model.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Person-plane distance range for the human viewpoint, metres (the photos have no LiDAR scan).
    #[arg(long, num_args = 2, value_names = ["MIN", "MAX"], default_values_t = [1.0, 4.0])]
    pub range_m: Vec<f64>,
    /// Number of plane distances tried for the human viewpoint.
    #[arg(long, default_value_t = 5)]
    pub samples: usize,
    /// View search for the human viewpoint.
    #[arg(long, value_enum, default_value = "ranked")]
    pub search: Search,
    /// Ranking input size for --search ranked.
    #[arg(long, default_value_t = 320)]
    pub rank_size: u32,
    /// Minimum person score to keep a detection.
    #[arg(long, default_value_t = 0.25)]
    pub score: f32,
}

impl PoseArgs {
    pub fn settings(&self) -> anyhow::Result<PoseSettings> {
        let (lo, hi) = (self.range_m[0], self.range_m[1]);
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) || self.samples == 0 || !(0.0..=1.0).contains(&self.score) {
            bail!("--range-m must satisfy 0 < MIN <= MAX, --samples >= 1, --score in [0, 1]");
        }
        Ok(PoseSettings {
            backend: self.backend,
            detect: DetectConfig { decode: DecodeParams { score_threshold: self.score, ..Default::default() }, ..Default::default() },
            range_m: (lo, hi),
            samples: self.samples,
            search: match self.search {
                Search::Exhaustive => ViewSearch::Exhaustive,
                Search::Ranked => ViewSearch::Ranked { rank_input_size: self.rank_size },
            },
            viewpoint: Default::default(),
        })
    }

    pub fn describe(&self) -> BTreeMap<String, String> {
        BTreeMap::from([
            ("human-view range".into(), format!("{}–{} m", self.range_m[0], self.range_m[1])),
            ("views".into(), self.samples.to_string()),
            ("search".into(), format!("{:?} (rank size {})", self.search, self.rank_size).to_lowercase()),
            ("person score".into(), self.score.to_string()),
        ])
    }
}

#[derive(Args)]
pub struct EvalFallsArgs {
    #[command(flatten)]
    data: DatasetArgs,
    #[command(flatten)]
    pose: PoseArgs,
    /// Pose models (.onnx), comma-separated; default: models/yolo11n-pose-dynamic.onnx.
    #[arg(long, value_delimiter = ',')]
    models: Vec<PathBuf>,
    /// Viewpoints, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "robot,human")]
    pov: Vec<Pov>,
    /// Classifiers, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "rules,mlp")]
    classifier: Vec<ClassifierArg>,
    /// MLP weights for --classifier mlp (default: models/fall-mlp.json).
    #[arg(long)]
    mlp: Option<PathBuf>,
    /// Which images: all, or one part of the group split.
    #[arg(long, value_enum, default_value = "all")]
    split: SplitArg,
    /// Output folder.
    #[arg(long, default_value = "out/eval-falls")]
    out: PathBuf,
}

fn model_name(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| path.display().to_string())
}

pub fn selection(split: SplitArg, group_split: GroupSplit) -> Selection {
    let part = match split {
        SplitArg::All => return Selection::All,
        SplitArg::Train => Part::Train,
        SplitArg::Val => Part::Val,
        SplitArg::Test => Part::Test,
    };
    Selection::Part { split: group_split, part }
}

fn split_words(split: SplitArg, g: &GroupSplit) -> String {
    match split {
        SplitArg::All => "all images".into(),
        other => format!(
            "{} part of the group split (seed {}, test {:.0} %, validation {:.0} %)",
            format!("{other:?}").to_lowercase(),
            g.seed,
            100.0 * g.test_fraction,
            100.0 * g.val_fraction
        ),
    }
}

/// One pose run: a model at a viewpoint over the selected images.
struct PoseRun {
    model: String,
    pov: Pov,
    results: Vec<Result<ImagePose, String>>,
}

pub fn run(args: EvalFallsArgs) -> anyhow::Result<ExitCode> {
    let dataset = args.data.open()?;
    let group_split = args.data.split()?;
    let indices = selection(args.split, group_split).indices(&dataset.samples);
    if indices.is_empty() {
        bail!("the split selects no images");
    }
    let samples: Vec<_> = indices.iter().map(|&i| &dataset.samples[i]).collect();
    let paths: Vec<PathBuf> = samples.iter().map(|s| s.path.clone()).collect();
    let models: Vec<PathBuf> = if args.models.is_empty() { vec![resolve_model(None)?] } else { args.models.clone() };
    let settings = args.pose.settings()?;
    let mut classifiers: Vec<(ClassifierArg, Box<dyn FallClassifier + Sync>)> = Vec::new();
    let mut mlp_path = None;
    for c in dedup(&args.classifier) {
        match c {
            ClassifierArg::Rules => classifiers.push((c, Box::new(FallRules::default()))),
            ClassifierArg::Mlp => {
                let path = resolve_mlp(args.mlp.as_deref())?;
                classifiers.push((c, Box::new(FallMlp::load(&path)?)));
                mlp_path = Some(path);
            }
        }
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let workers = worker_count(args.pose.jobs);
    eprintln!(
        "{}: {} images ({} selected), {} model(s) × {} viewpoint(s) × {} classifier(s), {workers} worker(s)",
        args.data.dataset.display(),
        dataset.samples.len(),
        samples.len(),
        models.len(),
        args.pov.len(),
        classifiers.len()
    );
    let mut runs = Vec::new();
    for model in &models {
        for &pov in &dedup(&args.pov) {
            let bar = progress_bar(paths.len(), &format!("{} {}", model_name(model), pov.name()));
            let started = Instant::now();
            let results = run_poses(model, pov, &settings, &paths, workers, &bar)?;
            bar.finish_and_clear();
            let ok = results.iter().filter(|r| r.is_ok()).count();
            eprintln!(
                "  {} / {}: {ok} of {} images in {:.1} s",
                model_name(model),
                pov.name(),
                results.len(),
                started.elapsed().as_secs_f64()
            );
            runs.push(PoseRun { model: model_name(model), pov, results });
        }
    }
    let truth: Vec<bool> = samples.iter().map(|s| s.fallen).collect();
    let groups: Vec<&str> = samples.iter().map(|s| s.group_key()).collect();
    let group_arg = dataset.has_groups().then_some(groups.as_slice());
    let mut variants = Vec::new();
    let mut verdict_columns: Vec<(String, Vec<Option<bool>>)> = Vec::new();
    for run in &runs {
        for (c, clf) in &classifiers {
            let predicted: Vec<Option<bool>> = run
                .results
                .iter()
                .map(|r| r.as_ref().ok().map(|pose| pose.persons.iter().any(|p| clf.classify(p) == Verdict::Fallen)))
                .collect();
            variants.push(VariantResult::score(&run.model, run.pov.name(), c.name(), &truth, group_arg, &predicted));
            verdict_columns.push((format!("{}/{}/{}", run.model, run.pov.name(), c.name()), predicted));
        }
    }
    let mut errors = Vec::new();
    for run in &runs {
        for (s, r) in samples.iter().zip(&run.results) {
            if let Err(e) = r {
                errors.push(ImageError { image: s.name.clone(), model: format!("{} / {}", run.model, run.pov.name()), message: e.clone() });
            }
        }
    }
    let mut distinct_groups: Vec<&str> = groups.clone();
    distinct_groups.sort_unstable();
    distinct_groups.dedup();
    let mut settings_words = args.pose.describe();
    if let Some(p) = &mlp_path {
        settings_words.insert("mlp".into(), model_name(p));
    }
    let report = EvalReport {
        dataset: DatasetSummary {
            root: args.data.dataset.display().to_string(),
            format: format!("{:?}", dataset.format).to_lowercase(),
            images_total: dataset.samples.len(),
            images_selected: samples.len(),
            falls_selected: truth.iter().filter(|t| **t).count(),
            groups_selected: distinct_groups.len(),
            split: split_words(args.split, &group_split),
        },
        settings: settings_words,
        variants,
        errors,
        problems: dataset.problems.clone(),
    };
    let figure = "accuracy.png";
    plot_accuracy(&report, &args.out.join(figure))?;
    report.write(&args.out, Some(figure))?;
    write_images_csv(&args.out.join("images.csv"), &samples, &runs, &verdict_columns)?;
    print_summary(&report);
    println!("wrote {}/{{report.md, results.json, images.csv, {figure}}}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

fn dedup<T: PartialEq + Copy>(items: &[T]) -> Vec<T> {
    let mut out: Vec<T> = Vec::new();
    for &i in items {
        if !out.contains(&i) {
            out.push(i);
        }
    }
    out
}

fn print_summary(report: &EvalReport) {
    println!("{:<32} {:>6} {:>9} {:>9} {:>9} {:>9}", "variant", "n", "accuracy", "precision", "recall", "F1");
    for v in &report.variants {
        let m = &v.metrics;
        println!("{:<32} {:>6} {:>9.3} {:>9.3} {:>9.3} {:>9.3}", v.label(), m.n, m.accuracy, m.precision, m.recall, m.f1);
    }
    if !report.errors.is_empty() {
        println!("{} image run(s) failed; see report.md", report.errors.len());
    }
}

fn write_images_csv(
    path: &Path,
    samples: &[&omobot_eval::Sample],
    runs: &[PoseRun],
    verdicts: &[(String, Vec<Option<bool>>)],
) -> anyhow::Result<()> {
    let mut header: Vec<String> = vec!["image".into(), "group".into(), "truth".into()];
    header.extend(verdicts.iter().map(|(name, _)| name.clone()));
    for run in runs {
        header.push(format!("{}/{}/persons", run.model, run.pov.name()));
        header.push(format!("{}/{}/best_score", run.model, run.pov.name()));
    }
    let word = |v: Option<bool>| match v {
        Some(true) => "fall".to_string(),
        Some(false) => "not_fall".to_string(),
        None => "error".to_string(),
    };
    let rows: Vec<Vec<String>> = samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut row = vec![s.name.clone(), s.group.clone().unwrap_or_default(), word(Some(s.fallen))];
            row.extend(verdicts.iter().map(|(_, v)| word(v[i])));
            for run in runs {
                match &run.results[i] {
                    Ok(p) => {
                        row.push(p.persons.len().to_string());
                        row.push(format!("{:.4}", p.best_score()));
                    }
                    Err(_) => row.extend(["".to_string(), "".to_string()]),
                }
            }
            row
        })
        .collect();
    Ok(write_csv(path, &header, &rows)?)
}

/// The paper's figure: accuracy per model, one bar per viewpoint × classifier.
fn plot_accuracy(report: &EvalReport, path: &Path) -> anyhow::Result<()> {
    init_fonts();
    let mut models: Vec<&str> = Vec::new();
    let mut kinds: Vec<(String, String)> = Vec::new();
    for v in &report.variants {
        if !models.contains(&v.model.as_str()) {
            models.push(&v.model);
        }
        let k = (v.pov.clone(), v.classifier.clone());
        if !kinds.contains(&k) {
            kinds.push(k);
        }
    }
    let width = (300 + 160 * models.len() * kinds.len().max(1)).clamp(700, 2400) as u32;
    let root = BitMapBackend::new(path, (width, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err(path))?;
    let n = models.len() as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("fall detection accuracy, {} images", report.dataset.images_selected), ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..n, 0.0..1.05f64)
        .map_err(plot_err(path))?;
    let labels: Vec<String> = models.iter().map(|m| m.to_string()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(models.len().max(1) * 2 + 1)
        .x_label_formatter(&|x| {
            let i = x.floor() as usize;
            if (x - x.floor() - 0.5).abs() < 0.26 && i < labels.len() { labels[i].clone() } else { String::new() }
        })
        .y_desc("accuracy")
        .draw()
        .map_err(plot_err(path))?;
    let palette = [RGBColor(31, 119, 180), RGBColor(174, 199, 232), RGBColor(214, 39, 40), RGBColor(255, 152, 150)];
    let slot = 0.8 / kinds.len().max(1) as f64;
    for (k, (pov, clf)) in kinds.iter().enumerate() {
        let colour = palette[k % palette.len()];
        let bars: Vec<(f64, f64)> = report
            .variants
            .iter()
            .filter(|v| &v.pov == pov && &v.classifier == clf)
            .filter_map(|v| models.iter().position(|m| *m == v.model).map(|i| (i as f64 + 0.1 + slot * k as f64, v.metrics.accuracy)))
            .collect();
        chart
            .draw_series(bars.iter().map(|&(x, a)| Rectangle::new([(x, 0.0), (x + slot * 0.92, a)], colour.filled())))
            .map_err(plot_err(path))?
            .label(format!("{pov} view, {clf}"))
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.filled()));
        chart
            .draw_series(bars.iter().map(|&(x, a)| {
                Text::new(format!("{:.0}", 100.0 * a), (x + slot * 0.2, (a + 0.035).min(1.04)), ("sans-serif", 14).into_font())
            }))
            .map_err(plot_err(path))?;
    }
    finish(&mut chart, &root, SeriesLabelPosition::LowerRight, path)
}
