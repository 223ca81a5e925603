//! `omobot bench`: per-stage times of the pose pipeline, the whole pipeline against bare model
//! inference in the same run, the K-view search (exhaustive vs ranked) against one view, and how
//! often the cheap ranking picks the same view as the exhaustive search on a folder of images.
//!
//! The pipeline and the view searches are timed through `omobot_vision::FallDetector` (what
//! `omobot detect` and the patrol run, classifier included); the stages below it through the
//! detector's own estimator. Runs alternate between the measured variant and its baseline so that
//! machine noise hits both; medians are reported.
//!
//! `--runtime-variants` times ONNX Runtime settings and the letterbox shape against the defaults;
//! `--vs-ultralytics PYTHON` times Ultralytics' predictor against `omobot detect` on the same
//! images and model file (`omobot_eval::compare_with_ultralytics`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::{Args, ValueEnum};
use omobot_eval::{
    Contender, MAX_FRAME_GAP, UltralyticsWorker, VersusTiming, compare_with_ultralytics, median_duration, time_runtime_variants,
};
use omobot_vision::{
    BackendChoice, DetectConfig, FallDetector, FallDetectorBuilder, GraphOptimization, HumanView, LetterboxMode, RotationFallback,
    RuntimeOptions, Spinning, ViewPolicy, ViewSearch, load_rgb,
};

use crate::cli_args::RuntimeArgs;
use crate::progress::BarProgress;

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
    /// Also time the ranked search with this model ranking the views (e.g.
    /// models/yolo11n-pose-int8.onnx; the chosen view runs on --model); --agreement then
    /// compares that search with the exhaustive one.
    #[arg(long)]
    rank_model: Option<PathBuf>,
    /// Person-plane range, metres.
    #[arg(long, num_args = 2, default_values_t = [1.0, 4.0])]
    range_m: Vec<f64>,
    /// Folder of images (searched recursively) on which to compare ranked and exhaustive view choices.
    #[arg(long)]
    agreement: Option<PathBuf>,
    /// At most this many images for the agreement count and --vs-ultralytics folders (0 = all).
    #[arg(long, default_value_t = 0)]
    limit: usize,
    /// Also time ONNX Runtime settings (spinning, memory pattern, optimisation level) and the
    /// square letterbox against the defaults, alternately, and the CPU time each takes per frame
    /// when frames come --frame-gap-ms apart.
    #[arg(long)]
    runtime_variants: bool,
    /// Idle milliseconds between frames for --runtime-variants' CPU time per frame (a robot's
    /// camera gives a frame every 100–200 ms; at most 10 000).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(0..=MAX_FRAME_GAP.as_millis() as u64))]
    frame_gap_ms: u64,
    /// Time Ultralytics' predictor (run by this Python, which needs `ultralytics` installed)
    /// against `omobot detect` on --images, alternately, instead of the stage timings.
    #[arg(long, value_name = "PYTHON")]
    vs_ultralytics: Option<PathBuf>,
    /// The Ultralytics worker script.
    #[arg(long, default_value = "scripts/ultralytics_worker.py")]
    worker_script: PathBuf,
    /// Images or folders (searched recursively, --limit each) for --vs-ultralytics; default: --image.
    #[arg(long, num_args = 1..)]
    images: Vec<PathBuf>,
    /// Further omobot models timed beside --model for --vs-ultralytics (e.g. the int8 export).
    #[arg(long, value_delimiter = ',')]
    also: Vec<PathBuf>,
    /// Untimed runs per image and contender before the timed ones (--vs-ultralytics).
    #[arg(long, default_value_t = 2)]
    warmup: usize,
    /// Idle milliseconds before each timed run (--vs-ultralytics), so that the previous
    /// contender's spinning threads are not timed against the next one.
    #[arg(long, default_value_t = 100)]
    pause_ms: u64,
    #[command(flatten)]
    runtime: RuntimeArgs,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// A detector of `model` with `policy` (rules classifier) and `config`.
fn detector_with(model: &std::path::Path, args: &BenchArgs, policy: ViewPolicy, config: DetectConfig) -> anyhow::Result<FallDetector> {
    Ok(builder_with(model, args, policy, config).build()?)
}

/// The builder of [`detector_with`].
fn builder_with(model: &std::path::Path, args: &BenchArgs, policy: ViewPolicy, config: DetectConfig) -> FallDetectorBuilder {
    FallDetector::builder().model(model).backend(args.backend).view(policy).detect_config(config)
}

/// A detector of `model` with `policy` (rules classifier) and the command line's runtime settings.
fn detector(model: &std::path::Path, args: &BenchArgs, policy: ViewPolicy) -> anyhow::Result<FallDetector> {
    detector_with(model, args, policy, args.runtime.apply(DetectConfig::default()))
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let model = omobot_vision::locate_model(args.model.as_deref())?;
    if let Some(python) = &args.vs_ultralytics {
        return versus(&args, &model, python);
    }
    let human = |search| -> anyhow::Result<ViewPolicy> {
        let view = HumanView { samples: args.samples, range_m: (args.range_m[0], args.range_m[1]), search, ..HumanView::default() };
        view.validate()?;
        Ok(ViewPolicy::Human(view))
    };
    let mut one = detector(&model, &args, ViewPolicy::Robot)?;
    let mut exhaustive = detector(&model, &args, human(ViewSearch::Exhaustive)?)?;
    let ranked_policy = human(ViewSearch::Ranked { rank_input_size: args.rank_size })?;
    let mut ranked = detector(&model, &args, ranked_policy)?;
    let mut ranked_by = match &args.rank_model {
        Some(r) => Some(
            builder_with(&model, &args, ranked_policy, args.runtime.apply(DetectConfig::default()))
                .rank_model(r)
                .build()
                .with_context(|| format!("ranking model {}", r.display()))?,
        ),
        None => None,
    };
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
    if let Some(d) = ranked_by.as_mut() {
        d.detect(&img, None)?;
    }

    let est = one.estimator_mut();
    let geom1 = est.geometry(img.width(), img.height(), est.config().input_size);
    let (batch1, _) = est.prepare(&img, &[None], geom1);
    let (mut pre, mut warp, mut infer, mut post, mut bare, mut whole) = (vec![], vec![], vec![], vec![], vec![], vec![]);
    let (mut k_exh, mut k_rank, mut k_rank_by) = (vec![], vec![], vec![]);
    for _ in 0..n {
        let est = one.estimator_mut();
        let t = Instant::now();
        let _ = est.infer(batch1.view())?;
        bare.push(t.elapsed());

        let t = Instant::now();
        let (b, _) = est.prepare(&img, &[None], geom1);
        pre.push(t.elapsed());
        let t = Instant::now();
        let _ = est.prepare(&img, &homs[..1], geom1);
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
        if let Some(d) = ranked_by.as_mut() {
            let t = Instant::now();
            std::hint::black_box(d.detect(&img, None)?);
            k_rank_by.push(t.elapsed());
        }
    }
    let (bare, whole) = (median_duration(bare), median_duration(whole));
    println!("stage                          ms");
    println!("image decode (excluded)   {:>8.2}", ms(decode_image));
    println!("letterbox                 {:>8.2}", ms(median_duration(pre)));
    println!("warp+letterbox (1 view)   {:>8.2}", ms(median_duration(warp)));
    println!("inference                 {:>8.2}", ms(median_duration(infer)));
    println!("decode+NMS                {:>8.2}", ms(median_duration(post)));
    println!("bare inference (baseline) {:>8.2}", ms(bare));
    println!("pipeline, 1 view          {:>8.2}   ratio to bare inference {:.3}", ms(whole), ms(whole) / ms(bare));
    let (k_exh, k_rank) = (median_duration(k_exh), median_duration(k_rank));
    println!("K={} exhaustive (batched)  {:>8.2}   ratio to 1-view pipeline {:.2}", args.samples, ms(k_exh), ms(k_exh) / ms(whole));
    println!(
        "K={} ranked at {}         {:>8.2}   ratio to 1-view pipeline {:.2}",
        args.samples,
        args.rank_size,
        ms(k_rank),
        ms(k_rank) / ms(whole)
    );
    if let Some(r) = &args.rank_model {
        let k = median_duration(k_rank_by);
        println!(
            "K={} ranked at {} by {}  {:>8.2}   ratio to 1-view pipeline {:.2}",
            args.samples,
            args.rank_size,
            r.display(),
            ms(k),
            ms(k) / ms(whole)
        );
    }

    if args.runtime_variants {
        runtime_variants(&args, &model, &img)?;
    }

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
            let cheap = match ranked_by.as_mut() {
                Some(d) => d.detect(&im, None)?,
                None => ranked.detect(&im, None)?,
            };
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
            "agreement of ranked ({}{}) and exhaustive view choice on {compared} images with a person ({no_person} without, {failed} unreadable):",
            args.rank_size,
            args.rank_model.as_ref().map(|r| format!(", ranked by {}", r.display())).unwrap_or_default()
        );
        println!("  same view            {same:>5}  ({:.1} %)", pct(same));
        println!("  same or adjacent     {near:>5}  ({:.1} %)", pct(near));
        println!("  same fall verdict    {verdict_same:>5}  ({:.1} %)", pct(verdict_same));
        println!("  mean best-score ratio ranked/exhaustive {:.4}", score_ratio_sum / compared.max(1) as f64);
    }
    Ok(ExitCode::SUCCESS)
}

/// ONNX Runtime settings and the letterbox shape, each against the command line's settings, on
/// the bench image: alternating runs of the 1-view pipeline, medians and ratios.
fn runtime_variants(args: &BenchArgs, model: &std::path::Path, img: &image::RgbImage) -> anyhow::Result<()> {
    let base = args.runtime.apply(DetectConfig::default());
    let with = |runtime: RuntimeOptions| DetectConfig { runtime, ..base };
    let other_shape = match base.letterbox {
        LetterboxMode::Rect => LetterboxMode::Square,
        LetterboxMode::Square => LetterboxMode::Rect,
    };
    let spinning = Spinning::value_variants()
        .iter()
        .copied()
        .filter(|s| *s != base.runtime.spinning)
        .map(|s| (format!("spinning={}", s.to_possible_value().map_or_else(String::new, |v| v.get_name().to_string())), s));
    let mut variants: Vec<(String, DetectConfig)> = vec![("as given".into(), base)];
    variants.extend(spinning.map(|(name, s)| (name, with(RuntimeOptions { spinning: s, ..base.runtime }))));
    variants.extend([
        ("memory_pattern=false".into(), with(RuntimeOptions { memory_pattern: false, ..base.runtime })),
        ("optimization=extended".into(), with(RuntimeOptions { optimization: GraphOptimization::Extended, ..base.runtime })),
        ("optimization=basic".into(), with(RuntimeOptions { optimization: GraphOptimization::Basic, ..base.runtime })),
        ("threads=1".into(), with(RuntimeOptions { threads: 1, ..base.runtime })),
        (format!("letterbox={other_shape:?}").to_lowercase(), DetectConfig { letterbox: other_shape, ..base }),
    ]);
    let mut detectors =
        variants.iter().map(|(_, config)| detector_with(model, args, ViewPolicy::Robot, *config)).collect::<anyhow::Result<Vec<_>>>()?;
    let gap = Duration::from_millis(args.frame_gap_ms);
    let times = time_runtime_variants(&mut detectors, img, args.iterations, gap)?;
    let base_ms = times.first().map_or(1.0, |t| ms(t.median));
    println!("runtime variant (1-view pipeline)         ms   ratio to `as given`   CPU ms per frame, {} ms apart", gap.as_millis());
    for ((name, _), t) in variants.iter().zip(&times) {
        let cpu = t.cpu_per_frame.map_or_else(|| "?".to_string(), |c| format!("{:.1}", ms(c)));
        println!("{name:<36} {:>8.2}   {:>5.3}                {cpu:>8}", ms(t.median), ms(t.median) / base_ms);
    }
    Ok(())
}

/// The images of --images (folders listed recursively, at most --limit each; default --image).
fn versus_images(args: &BenchArgs) -> anyhow::Result<Vec<PathBuf>> {
    if args.images.is_empty() {
        return Ok(vec![args.image.clone()]);
    }
    let mut out = Vec::new();
    for p in &args.images {
        if p.is_dir() {
            let mut files = omobot_vision::image_files(p).with_context(|| format!("listing {}", p.display()))?;
            if args.limit > 0 {
                files.truncate(args.limit);
            }
            out.extend(files);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// Ultralytics' predictor against `omobot detect` (as it runs by default: robot view, rotation
/// fallback, the fall MLP) on the same images and model file.
fn versus(args: &BenchArgs, model: &std::path::Path, python: &std::path::Path) -> anyhow::Result<ExitCode> {
    let images = versus_images(args)?;
    let mut worker = UltralyticsWorker::spawn(python, &args.worker_script, model)?;
    let config = args.runtime.apply(DetectConfig::default());
    let mut contenders = Vec::new();
    for m in std::iter::once(model).chain(args.also.iter().map(PathBuf::as_path)) {
        let detector = FallDetector::builder()
            .model(m)
            .backend(args.backend)
            .detect_config(config)
            .rotation_fallback(Some(RotationFallback::default()))
            .build()
            .with_context(|| format!("loading {}", m.display()))?;
        let name = m.file_stem().map_or_else(|| m.display().to_string(), |s| s.to_string_lossy().into_owned());
        contenders.push(Contender { name, detector });
    }
    println!(
        "Ultralytics predictor ({}) vs omobot detect ({}), {} images, {} warm-up + {} timed runs each, alternating, {} ms apart; model {}",
        worker.versions,
        contenders.first().map_or("?", |c| c.detector.backend_name()),
        images.len(),
        args.warmup,
        args.iterations,
        args.pause_ms,
        model.display()
    );
    let timing = VersusTiming { warmup: args.warmup, iterations: args.iterations.max(1), pause: Duration::from_millis(args.pause_ms) };
    let report = compare_with_ultralytics(&mut worker, &mut contenders, &images, timing, &BarProgress::default())?;
    drop(worker);
    let names = report.contenders.join(" / ");
    let few = report.images.len() <= 10;
    if few {
        println!("{:<40} {:>12} {:>24}   ratio", "image", "ultralytics", names);
    }
    let mut person_mismatch = 0usize;
    for t in &report.images {
        person_mismatch += usize::from(t.omobot_persons.first() != Some(&t.ultralytics_persons));
        if few {
            let ours: Vec<String> = t.omobot_ms.iter().map(|m| format!("{m:.2}")).collect();
            let ratios: Vec<String> = t.omobot_ms.iter().map(|m| format!("{:.3}", m / t.ultralytics_ms)).collect();
            let name = t.image.file_name().map_or_else(|| t.image.display().to_string(), |n| n.to_string_lossy().into_owned());
            println!("{name:<40} {:>9.2} ms {:>21} ms   {}", t.ultralytics_ms, ours.join(" / "), ratios.join(" / "));
        }
    }
    let ultra_total: f64 = report.images.iter().map(|t| t.ultralytics_ms).sum();
    for (i, name) in report.contenders.iter().enumerate() {
        let ours_total: f64 = report.images.iter().filter_map(|t| t.omobot_ms.get(i)).sum();
        println!(
            "{name}: median per-image ratio to Ultralytics {:.3}; total {:.1} ms vs {:.1} ms (ratio {:.3}); {:.1} images/s vs {:.1}",
            report.median_ratio(i, |_| true),
            ours_total,
            ultra_total,
            ours_total / ultra_total,
            1e3 * report.images.len() as f64 / ours_total,
            1e3 * report.images.len() as f64 / ultra_total
        );
    }
    if let Some(share) = report.median_inference_share() {
        println!(
            "Ultralytics' own model call (its ONNX Runtime run) is {:.1} % of its time (median per image): the ratio a contender \
             running the same session on the same input would reach if it spent nothing outside the model",
            100.0 * share
        );
    }
    println!("images where omobot ({}) found a different number of persons than Ultralytics: {person_mismatch}", report.contenders[0]);
    Ok(ExitCode::SUCCESS)
}
