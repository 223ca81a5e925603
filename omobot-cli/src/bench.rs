//! `omobot bench`: per-stage times of the pose pipeline, the whole pipeline against bare model
//! inference in the same run, the K-view search (exhaustive vs ranked) against one view, and how
//! often the cheap ranking picks the same view as the exhaustive search on a folder of images.
//!
//! The pipeline and the view searches are timed through `omobot_vision::FallDetector` (what
//! `omobot detect` and the patrol run, classifier included); the stages below it through the
//! detector's own estimator. Runs alternate between the measured variant and its baseline so that
//! machine noise hits both; medians are reported.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Args;
use omobot_vision::{BackendChoice, FallDetector, HumanView, ViewPolicy, ViewSearch, load_rgb};

#[derive(Args)]
pub struct BenchArgs {
    /// Image timed for the stages.
    #[arg(long, default_value = "assets/images/bus.jpg")]
    image: PathBuf,
    /// Pose model; default: models/yolo11n-pose-dynamic.onnx.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Inference backend.
    #[arg(long, default_value = "auto")]
    backend: BackendChoice,
    /// Timed repetitions per variant.
    #[arg(long, default_value_t = 20)]
    iterations: usize,
    /// Number of views for the search.
    #[arg(long, default_value_t = 5)]
    samples: usize,
    /// Ranking input size.
    #[arg(long, default_value_t = 320)]
    rank_size: u32,
    /// Person-plane range, metres.
    #[arg(long, num_args = 2, default_values_t = [1.0, 4.0])]
    range_m: Vec<f64>,
    /// Folder of images (searched recursively) on which to compare ranked and exhaustive view choices.
    #[arg(long)]
    agreement: Option<PathBuf>,
    /// At most this many images for the agreement count (0 = all).
    #[arg(long, default_value_t = 0)]
    limit: usize,
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v.get(v.len() / 2).copied().unwrap_or_default()
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// A detector of `model` with `policy` (rules classifier).
fn detector(model: &std::path::Path, args: &BenchArgs, policy: ViewPolicy) -> anyhow::Result<FallDetector> {
    Ok(FallDetector::builder().model(model).backend(args.backend).view(policy).build()?)
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let model = omobot_vision::locate_model(args.model.as_deref())?;
    let human = |search| -> anyhow::Result<ViewPolicy> {
        let view = HumanView { samples: args.samples, range_m: (args.range_m[0], args.range_m[1]), search, ..HumanView::default() };
        view.validate()?;
        Ok(ViewPolicy::Human(view))
    };
    let mut one = detector(&model, &args, ViewPolicy::Robot)?;
    let mut exhaustive = detector(&model, &args, human(ViewSearch::Exhaustive)?)?;
    let mut ranked = detector(&model, &args, human(ViewSearch::Ranked { rank_input_size: args.rank_size })?)?;
    let n = args.iterations.max(1);
    println!("model {} on {} ({} iterations, medians)", model.display(), one.backend_name(), n);

    let t = Instant::now();
    let img = load_rgb(&args.image).with_context(|| format!("bench image {}", args.image.display()))?;
    let decode_image = t.elapsed();
    let views = exhaustive.views_for(&img, None)?;
    let homs: Vec<_> = views.iter().map(|v| Some(&v.homography)).collect();

    // Warm-up: first runs allocate and (tract) optimise plans.
    one.detect(&img, None)?;
    exhaustive.detect(&img, None)?;
    ranked.detect(&img, None)?;

    let (w, h) = one.estimator_mut().input_size();
    let (batch1, geom1) = one.estimator_mut().prepare(&img, &[None], w, h);
    let (mut pre, mut warp, mut infer, mut post, mut bare, mut whole) = (vec![], vec![], vec![], vec![], vec![], vec![]);
    let (mut k_exh, mut k_rank) = (vec![], vec![]);
    for _ in 0..n {
        let est = one.estimator_mut();
        let t = Instant::now();
        let _ = est.infer(batch1.view())?;
        bare.push(t.elapsed());

        let t = Instant::now();
        let (b, _) = est.prepare(&img, &[None], w, h);
        pre.push(t.elapsed());
        let t = Instant::now();
        let _ = est.prepare(&img, &homs[..1], w, h);
        warp.push(t.elapsed());
        let t = Instant::now();
        let out = est.infer(b.view())?;
        infer.push(t.elapsed());
        let t = Instant::now();
        let _ = est.postprocess(&out, &geom1, &[None]);
        post.push(t.elapsed());

        let t = Instant::now();
        std::hint::black_box(one.detect(&img, None)?);
        whole.push(t.elapsed());
        let t = Instant::now();
        std::hint::black_box(exhaustive.detect(&img, None)?);
        k_exh.push(t.elapsed());
        let t = Instant::now();
        std::hint::black_box(ranked.detect(&img, None)?);
        k_rank.push(t.elapsed());
    }
    let (bare, whole) = (median(bare), median(whole));
    println!("stage                          ms");
    println!("image decode (excluded)   {:>8.2}", ms(decode_image));
    println!("letterbox                 {:>8.2}", ms(median(pre)));
    println!("warp+letterbox (1 view)   {:>8.2}", ms(median(warp)));
    println!("inference                 {:>8.2}", ms(median(infer)));
    println!("decode+NMS                {:>8.2}", ms(median(post)));
    println!("bare inference (baseline) {:>8.2}", ms(bare));
    println!("pipeline, 1 view          {:>8.2}   ratio to bare inference {:.3}", ms(whole), ms(whole) / ms(bare));
    let (k_exh, k_rank) = (median(k_exh), median(k_rank));
    println!("K={} exhaustive (batched)  {:>8.2}   ratio to 1-view pipeline {:.2}", args.samples, ms(k_exh), ms(k_exh) / ms(whole));
    println!(
        "K={} ranked at {}         {:>8.2}   ratio to 1-view pipeline {:.2}",
        args.samples,
        args.rank_size,
        ms(k_rank),
        ms(k_rank) / ms(whole)
    );

    if let Some(dir) = &args.agreement {
        let mut files = omobot_vision::image_files(dir).with_context(|| format!("listing {}", dir.display()))?;
        if args.limit > 0 {
            files.truncate(args.limit);
        }
        let bar = crate::progress::progress_bar(files.len(), "agreement");
        let (mut same, mut near, mut compared, mut verdict_same, mut no_person, mut failed) =
            (0usize, 0usize, 0usize, 0usize, 0usize, 0usize);
        let mut score_ratio_sum = 0.0f64;
        for f in &files {
            bar.inc(1);
            let Ok(im) = load_rgb(f) else {
                failed += 1;
                continue;
            };
            let full = exhaustive.detect(&im, None)?;
            let cheap = ranked.detect(&im, None)?;
            let Some(a) = full.view else {
                no_person += 1;
                continue;
            };
            compared += 1;
            if let Some(b) = cheap.view {
                same += usize::from(a.index == b.index);
                near += usize::from(a.index.abs_diff(b.index) <= 1);
                score_ratio_sum += f64::from(b.best_score / a.best_score);
            }
            verdict_same += usize::from((full.verdict() == Some(true)) == (cheap.verdict() == Some(true)));
        }
        bar.finish_and_clear();
        let pct = |k: usize| 100.0 * k as f64 / compared.max(1) as f64;
        println!(
            "agreement of ranked ({}) and exhaustive view choice on {compared} images with a person ({no_person} without, {failed} unreadable):",
            args.rank_size
        );
        println!("  same view            {same:>5}  ({:.1} %)", pct(same));
        println!("  same or adjacent     {near:>5}  ({:.1} %)", pct(near));
        println!("  same fall verdict    {verdict_same:>5}  ({:.1} %)", pct(verdict_same));
        println!("  mean best-score ratio ranked/exhaustive {:.4}", score_ratio_sum / compared.max(1) as f64);
    }
    Ok(ExitCode::SUCCESS)
}
