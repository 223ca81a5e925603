//! `omobot train-view-scorer`: runs every sampled human view of a dataset's training and
//! validation groups (and of re-rendered copies of it, e.g. `omobot low-view` output), fits the
//! learned view scorer on the training groups (`omobot_eval::fit_view_scorer`), prints how often
//! each view criterion's chosen view gives the right verdict, and saves the scorer as JSON.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use omobot_eval::{
    Dataset, ImageViews, Part, STUDIED_CRITERIA, Sample, ScorerFit, choice_accuracy, fit_view_scorer, study_views, worker_count,
    write_study,
};
use omobot_vision::{ClassifierKind, SearchKind, ViewCriterion, ViewPolicy, locate_model};

use crate::cli_args::{DatasetArgs, PoseArgs};
use crate::progress::BarProgress;

#[derive(Args)]
pub struct TrainViewScorerArgs {
    #[command(flatten)]
    data: DatasetArgs,
    #[command(flatten)]
    pose: PoseArgs,
    /// Pose model (.onnx); default: models/yolo11n-pose-dynamic.onnx.
    #[arg(long)]
    model: Option<PathBuf>,
    /// The classifier whose per-view verdicts are judged.
    #[arg(long, value_enum, default_value = "mlp")]
    classifier: ClassifierKind,
    /// Weights for --classifier mlp (default: models/fall-mlp.json).
    #[arg(long)]
    mlp: Option<PathBuf>,
    /// Re-rendered copies of the same photos (comma-separated); each image takes its group's part
    /// of the main dataset's split.
    #[arg(long, value_delimiter = ',')]
    extra: Vec<PathBuf>,
    /// L2 penalty of the logistic fit.
    #[arg(long, default_value_t = 1e-2)]
    l2: f32,
    /// Where to write the scorer.
    #[arg(long)]
    out: PathBuf,
    /// Also write every image's views (features, ranks, right or not) as JSON lines here.
    #[arg(long)]
    study: Option<PathBuf>,
}

pub fn run(args: TrainViewScorerArgs) -> anyhow::Result<ExitCode> {
    let dataset = args.data.open()?;
    let split = args.data.split()?;
    let model = locate_model(args.model.as_deref())?;
    let human = args.pose.human_view(SearchKind::Ranked, ViewCriterion::BestScore)?;
    let spec = args.pose.spec(&model, ViewPolicy::Human(human))?;
    let classifier = args.classifier.load(args.mlp.as_deref())?;
    let workers = worker_count::<std::io::Error>(args.pose.jobs)?;
    let extra: Vec<Dataset> = args.extra.iter().map(|p| args.data.open_at(p, None)).collect::<anyhow::Result<_>>()?;
    let sets: Vec<&Dataset> = std::iter::once(&dataset).chain(&extra).collect();
    let (mut train, mut val): (Vec<ImageViews>, Vec<(String, Vec<ImageViews>)>) = (Vec::new(), Vec::new());
    for set in &sets {
        // Each image takes its group's part of the main dataset's split (the main set's own included).
        let (root, samples, parts) = (set.root.display().to_string(), &set.samples, split.assign_like(&dataset.samples, &set.samples));
        let used: Vec<(&Sample, Part)> =
            samples.iter().zip(parts).filter_map(|(s, p)| p.filter(|p| *p != Part::Test).map(|p| (s, p))).collect();
        let chosen: Vec<&Sample> = used.iter().map(|(s, _)| *s).collect();
        let progress = BarProgress::default();
        let found = study_views(&spec, args.pose.rank_size, classifier.as_ref(), &chosen, workers, &progress)?;
        let mut set_val = Vec::new();
        for ((sample, part), result) in used.iter().zip(found) {
            match result {
                Ok(views) if *part == Part::Train => train.push(views),
                Ok(views) => set_val.push(views),
                Err(e) => eprintln!("error: {}: {e:#}", sample.path.display()),
            }
        }
        val.push((root, set_val));
    }
    let views_of = |ims: &[ImageViews]| ims.iter().map(|im| im.features.iter().flatten().count()).sum::<usize>();
    println!("training: {} image(s), {} view(s) with a person", train.len(), views_of(&train));
    let record = serde_json::json!({
        "data": sets.iter().map(|set| set.root.display().to_string()).collect::<Vec<_>>(),
        "split": { "seed": split.seed, "test_fraction": split.test_fraction, "val_fraction": split.val_fraction,
                   "note": "fitted on the train groups; the validation groups only report; the test groups unused" },
        "target": format!("the view's full-size verdict by `{}` is right", args.classifier.name()),
        "views": { "samples": human.samples, "range_m": human.range_m, "rank_size": args.pose.rank_size, "aim_heights": human.aim.count },
        "training_images": train.len(),
        "l2": args.l2,
    });
    let fit = ScorerFit { l2: args.l2, ..ScorerFit::default() };
    let scorer = fit_view_scorer(&train, &fit, record).context("no training view had a person, or the fit diverged")?;
    let names: Vec<&str> = STUDIED_CRITERIA.iter().map(|c| c.name()).chain(["oracle", "majority"]).collect();
    println!("share of images whose chosen view's verdict is right:");
    println!("{:<40} {}", "set", names.iter().map(|n| format!("{n:>11}")).collect::<String>());
    let mut rows = vec![("train (all sets)".to_string(), train.as_slice())];
    rows.extend(val.iter().map(|(root, v)| (format!("val {root}"), v.as_slice())));
    for (name, ims) in rows {
        let acc = choice_accuracy(ims, &scorer);
        let n = acc.first().map_or(0, |a| a.images);
        println!("{:<40} {}  (n = {n})", name, acc.iter().map(|a| format!("{:>11.3}", a.accuracy())).collect::<String>());
    }
    println!(
        "weights (standardised features): {}",
        scorer.features.iter().zip(&scorer.weights).map(|(f, w)| format!("{f} {w:+.2}")).collect::<Vec<_>>().join(", ")
    );
    let parent_made = |path: &std::path::Path| -> anyhow::Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        Ok(())
    };
    parent_made(&args.out)?;
    scorer.save(&args.out)?;
    println!("wrote {}", args.out.display());
    if let Some(path) = &args.study {
        parent_made(path)?;
        let all: Vec<ImageViews> = train.iter().cloned().chain(val.iter().flat_map(|(_, v)| v.iter().cloned())).collect();
        write_study(path, &all).with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
