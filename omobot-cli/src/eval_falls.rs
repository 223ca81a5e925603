//! `omobot eval-falls`: every variant of pose model × viewpoint × classifier on a labelled dataset
//! (`omobot_eval::evaluate`), with `report.md`, `results.json`, a per-image CSV and a bar chart.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use omobot_eval::{EvalPlan, EvalReport, NamedClassifier, Selection, Subset, evaluate, model_name, worker_count};
use omobot_vision::{ClassifierKind, Pov, locate_model};
use plotters::prelude::*;

use crate::cli_args::{DatasetArgs, PoseArgs, dedup};
use crate::plot::{finish, init_fonts, plot_err, write_png};
use crate::progress::BarProgress;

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
    #[arg(long, value_enum, value_delimiter = ',', default_value = "rules,mlp,paper-mlp")]
    classifier: Vec<ClassifierKind>,
    /// Weights for --classifier mlp, comma-separated to compare several (default:
    /// models/fall-mlp.json; paper-mlp always reads models/fall-mlp-paper.json).
    #[arg(long, value_delimiter = ',')]
    mlp: Vec<PathBuf>,
    /// Which images: all, or one part of the group split.
    #[arg(long, value_enum, default_value = "all")]
    split: Subset,
    /// Output folder.
    #[arg(long, default_value = "out/eval-falls")]
    out: PathBuf,
}

pub fn run(args: EvalFallsArgs) -> anyhow::Result<ExitCode> {
    let dataset = args.data.open()?;
    let selection = Selection::new(args.split, args.data.split()?);
    let models: Vec<PathBuf> = if args.models.is_empty() { vec![locate_model(None)?] } else { args.models.clone() };
    let mut runs = Vec::new();
    for model in &models {
        for &pov in &dedup(&args.pov) {
            for policy in args.pose.policies(pov)? {
                runs.push(args.pose.spec(model, policy)?);
            }
        }
    }
    let mut classifiers = Vec::new();
    let mut settings = args.pose.describe();
    for kind in dedup(&args.classifier) {
        // Several --mlp files are several classifiers over the same pose runs, named by file stem.
        let paths: Vec<Option<&Path>> = if kind == ClassifierKind::Mlp && !args.mlp.is_empty() {
            args.mlp.iter().map(|p| Some(p.as_path())).collect()
        } else {
            vec![None]
        };
        for path in paths {
            let classifier = kind.load(path).with_context(|| format!("loading the {} classifier", kind.name()))?;
            let name = match path {
                Some(p) if args.mlp.len() > 1 => format!("mlp:{}", model_name(p)),
                _ => kind.name().to_string(),
            };
            if let Some(p) = path {
                settings.insert(name.clone(), p.display().to_string());
            }
            classifiers.push(NamedClassifier { name, classifier });
        }
    }
    let workers = worker_count::<std::io::Error>(args.pose.jobs)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    eprintln!(
        "{}: {} images ({} selected), {} pose run(s) × {} classifier(s), {workers} worker(s)",
        args.data.dataset.display(),
        dataset.samples.len(),
        selection.indices(&dataset.samples).len(),
        runs.len(),
        classifiers.len()
    );
    let plan = EvalPlan { runs, classifiers, workers, settings };
    let evaluation = evaluate(&dataset, &selection, &plan, &BarProgress::default())?;
    for run in &evaluation.runs {
        let ok = run.results.iter().filter(|r| r.is_ok()).count();
        let per_s = run.results.len() as f64 / run.elapsed_s.max(1e-9);
        eprintln!("  {} / {}: {ok} of {} images in {:.1} s ({per_s:.1} images/s)", run.model, run.pov, run.results.len(), run.elapsed_s);
    }
    let figure = "accuracy.png";
    plot_accuracy(&evaluation.report, &args.out.join(figure))?;
    evaluation.write(&args.out, Some(figure))?;
    print_summary(&evaluation.report);
    println!("wrote {}/{{report.md, results.json, images.csv, {figure}}}", args.out.display());
    if !evaluation.report.problems.is_empty() {
        eprintln!(
            "warning: {} dataset problem(s) (files, rows or boxes that could not be used; listed above and in report.md)",
            evaluation.report.problems.len()
        );
    }
    let failed = evaluation.failed_runs();
    if !failed.is_empty() {
        for run in failed {
            eprintln!("error: every image failed for {} / {} (is it a YOLO pose model?); see report.md", run.model, run.pov);
        }
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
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
    write_png(path, (width, 560), |root| {
        root.fill(&WHITE).map_err(plot_err(path))?;
        let n = models.len() as f64;
        let mut chart = ChartBuilder::on(root)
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
        finish(&mut chart, root, SeriesLabelPosition::LowerRight, path)
    })
}
