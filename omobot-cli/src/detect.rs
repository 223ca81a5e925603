//! `omobot detect`: persons, keypoints and fall verdicts for a list of images, through
//! `omobot_vision::FallDetector`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;
use indicatif::ProgressBar;
use omobot_core::{LaserScan, ViewpointConfig, VirtualPitch};
use omobot_vision::{
    AimSearch, BackendChoice, ClassifierKind, DecodeParams, DetectConfig, FallClassifier, FallDetector, FallRules, FrameDetection,
    HumanView, Pov, Prefetch, RotationFallback, SearchKind, Verdict, ViewCriterion, ViewPolicy, ViewSearch, annotate, load_fall_mlp,
    save_png,
};
use serde::Serialize;

use crate::cli_args::RuntimeArgs;
use crate::input_files::{load_camera, load_scan};
use crate::progress::progress_bar;

#[derive(Args)]
pub struct DetectArgs {
    /// Images to process (JPEG or PNG).
    #[arg(required = true)]
    images: Vec<PathBuf>,
    /// Pose model (.onnx); default: models/yolo11n-pose-dynamic.onnx of this checkout.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Inference backend.
    #[arg(long, default_value = "auto")]
    backend: BackendChoice,
    /// Viewpoint: the robot's own, or the paper's human-height search.
    #[arg(long, value_enum, default_value = "robot")]
    pov: Pov,
    /// Person-plane distance range for --pov human, metres.
    #[arg(long, num_args = 2, value_names = ["MIN", "MAX"])]
    range_m: Option<Vec<f64>>,
    /// LiDAR scan (JSON LaserScan: angle_min_rad, angle_increment_rad, ranges_m, range_min_m, range_max_m)
    /// giving the range for --pov human.
    #[arg(long, conflicts_with = "range_m")]
    scan: Option<PathBuf>,
    /// Camera yaw in the LiDAR frame, degrees (with --scan).
    #[arg(long, default_value_t = 0.0)]
    camera_yaw_deg: f64,
    /// Number of plane distances tried (at most 64).
    #[arg(long, default_value_t = 5)]
    samples: usize,
    /// Robot camera calibration (ROS camera_info YAML); rescaled to each image's size.
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Height of the robot's camera, metres.
    #[arg(long, default_value_t = 0.15)]
    robot_height_m: f64,
    /// Height of the virtual human-eye camera, metres.
    #[arg(long, default_value_t = 1.5)]
    human_height_m: f64,
    /// Fixed downward pitch of the virtual camera, degrees (default: aim at the person plane's centre).
    #[arg(long)]
    pitch_deg: Option<f64>,
    /// View search for --pov human.
    #[arg(long, value_enum, default_value = "ranked")]
    search: SearchKind,
    /// Ranking input size for --search ranked.
    #[arg(long, default_value_t = 320)]
    rank_size: u32,
    /// A second model that only ranks the views of --search ranked (e.g.
    /// models/yolo11n-pose-int8.onnx); the chosen view still runs on --model.
    #[arg(long)]
    rank_model: Option<PathBuf>,
    /// How --pov human ranks its views.
    #[arg(long, value_enum, default_value = "best-score")]
    view_criterion: ViewCriterion,
    /// Aim heights of the virtual camera tried with each plane distance for --pov human (1 = aim
    /// as --pitch-deg says; more multiplies the views, at most 64 in all).
    #[arg(long, default_value_t = 1)]
    aim_heights: usize,
    /// Range of the aim heights above the floor, metres.
    #[arg(long, num_args = 2, value_names = ["MIN", "MAX"], default_values_t = [0.15, 0.9])]
    aim_range_m: Vec<f64>,
    /// Minimum person score to report.
    #[arg(long, default_value_t = 0.25)]
    score: f32,
    /// NMS IoU threshold.
    #[arg(long, default_value_t = 0.7)]
    iou: f32,
    /// Minimum person score for a fall verdict (default: the classifier's own: 0.5 for the rules,
    /// the value stored with an MLP).
    #[arg(long)]
    verdict_score: Option<f32>,
    /// Minimum person score for a fall verdict on a person the frame's edge cuts (MLP kinds;
    /// default: the value stored with the MLP, else its whole-person score; never below it).
    #[arg(long)]
    cut_verdict_score: Option<f32>,
    /// Also search the frame turned by ±90° when no person scores this much upright.
    #[arg(long, value_name = "SCORE", default_value_t = 0.5)]
    rotate_below: f32,
    /// Never search turned frames.
    #[arg(long)]
    no_rotation: bool,
    /// Minimum keypoint score for a keypoint to count (default: the classifier's own, 0.5).
    #[arg(long)]
    keypoint_score: Option<f32>,
    /// Fall classifier: the paper's rules, the posture MLP (--mlp, default models/fall-mlp.json),
    /// or the paper's box-keypoint MLP (models/fall-mlp-paper.json).
    #[arg(long, value_enum, default_value = "mlp")]
    classifier: ClassifierKind,
    /// MLP weights for --classifier mlp.
    #[arg(long)]
    mlp: Option<PathBuf>,
    /// Print one JSON object per image.
    #[arg(long)]
    json: bool,
    /// Write annotated PNGs into this folder.
    #[arg(long)]
    annotate: Option<PathBuf>,
    #[command(flatten)]
    runtime: RuntimeArgs,
}

#[derive(Serialize)]
struct JsonPerson {
    box_xyxy: [f32; 4],
    score: f32,
    keypoints: Vec<[f32; 3]>,
    fallen: Option<bool>,
    verdict: Verdict,
}

#[derive(Serialize)]
struct JsonView {
    distance_m: f64,
    pitch_rad: f64,
    homography: [[f64; 3]; 3],
    best_score: f32,
    view_scores: Vec<f32>,
}

#[derive(Serialize)]
struct JsonImage<'a> {
    image: &'a str,
    width: u32,
    height: u32,
    persons: Vec<JsonPerson>,
    view: Option<JsonView>,
}

/// The view policy the arguments ask for.
fn policy(args: &DetectArgs) -> anyhow::Result<ViewPolicy> {
    if args.pov == Pov::Robot {
        return Ok(ViewPolicy::Robot);
    }
    let range_m = match &args.range_m {
        Some(r) => (r[0], r[1]),
        None => HumanView::default().range_m,
    };
    let view = HumanView {
        samples: args.samples,
        range_m,
        camera_yaw_rad: args.camera_yaw_deg.to_radians(),
        search: ViewSearch::new(args.search, args.rank_size),
        criterion: args.view_criterion,
        aim: AimSearch { count: args.aim_heights, min_m: args.aim_range_m[0], max_m: args.aim_range_m[1] },
        viewpoint: ViewpointConfig {
            robot_camera_height_m: args.robot_height_m,
            virtual_camera_height_m: args.human_height_m,
            virtual_pitch: match args.pitch_deg {
                Some(d) => VirtualPitch::Fixed { pitch_rad: d.to_radians() },
                None => VirtualPitch::LookAtPlaneCentre,
            },
        },
        ..HumanView::default()
    };
    view.validate().context("--range-m / --samples / --aim-heights / --aim-range-m")?;
    Ok(ViewPolicy::Human(view))
}

pub fn run(args: DetectArgs) -> anyhow::Result<ExitCode> {
    if !(0.0..=1.0).contains(&args.score) || !(0.0..=1.0).contains(&args.iou) {
        bail!("--score and --iou must be in [0, 1]");
    }
    let config = args.runtime.apply(DetectConfig {
        decode: DecodeParams { score_threshold: args.score, iou_threshold: args.iou, ..Default::default() },
        ..Default::default()
    });
    for t in [args.verdict_score, args.cut_verdict_score, args.keypoint_score].into_iter().flatten() {
        anyhow::ensure!((0.0..=1.0).contains(&t), "score thresholds must be in [0, 1], got {t}");
    }
    let classifier: Box<dyn FallClassifier + Send + Sync> = match args.classifier {
        ClassifierKind::Rules => {
            let d = FallRules::default();
            Box::new(FallRules {
                keypoint_score_threshold: args.keypoint_score.unwrap_or(d.keypoint_score_threshold),
                verdict_score_threshold: args.verdict_score.unwrap_or(d.verdict_score_threshold),
            })
        }
        kind => {
            let mut mlp = load_fall_mlp(kind, args.mlp.as_deref())?;
            // The cut-person score as the file has it (before --verdict-score changes the other).
            mlp.cut_verdict_score_threshold = Some(args.cut_verdict_score.unwrap_or(mlp.cut_verdict_score()));
            mlp.keypoint_score_threshold = args.keypoint_score.unwrap_or(mlp.keypoint_score_threshold);
            mlp.verdict_score_threshold = args.verdict_score.unwrap_or(mlp.verdict_score_threshold);
            Box::new(mlp)
        }
    };
    let camera = args.camera.as_deref().map(load_camera).transpose()?;
    let scan = args.scan.as_deref().map(load_scan).transpose()?;
    let policy = policy(&args)?;
    let human = matches!(policy, ViewPolicy::Human(_));
    let mut builder = FallDetector::builder()
        .backend(args.backend)
        .detect_config(config)
        .custom_classifier(classifier)
        .view(policy)
        .camera(camera)
        .rotation_fallback((!args.no_rotation).then_some(RotationFallback { below_score: args.rotate_below }));
    if let Some(m) = &args.model {
        builder = builder.model(m);
    }
    if let Some(m) = &args.rank_model {
        builder = builder.rank_model(m);
    }
    let mut detector = builder.build().context("loading the fall detector")?;
    if let (Some(s), Some(path), true) = (&scan, &args.scan, human)
        && detector.scan_range_m(s).is_none()
    {
        bail!("scan {} has no valid return inside the camera's field of view", path.display());
    }
    let bar = progress_bar(args.images.len(), "detect");
    let mut failures = 0usize;
    // The next image is read and decoded on another thread while the model runs on this one.
    for (path, image) in Prefetch::new(args.images.clone(), 2) {
        bar.set_message(path.display().to_string());
        if let Err(e) =
            image.map_err(anyhow::Error::from).and_then(|image| process(&args, &mut detector, scan.as_ref(), &path, &image, &bar))
        {
            failures += 1;
            bar.suspend(|| eprintln!("error: {}: {e:#}", path.display()));
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if failures > 0 {
        eprintln!("{failures} of {} images failed", args.images.len());
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}

fn process(
    args: &DetectArgs,
    detector: &mut FallDetector,
    scan: Option<&LaserScan>,
    path: &Path,
    image: &image::RgbImage,
    bar: &ProgressBar,
) -> anyhow::Result<()> {
    let found = detector.detect(image, scan)?;
    if let Some(dir) = &args.annotate {
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("image");
        save_png(&annotate(image, &found.persons, &found.verdicts), &dir.join(format!("{stem}.png")))?;
    }
    let name = path.display().to_string();
    let line = if args.json { serde_json::to_string(&json_record(&name, image, &found))? } else { text_line(&name, &found) };
    bar.suspend(|| println!("{line}"));
    Ok(())
}

fn json_record<'a>(name: &'a str, image: &image::RgbImage, found: &FrameDetection) -> JsonImage<'a> {
    JsonImage {
        image: name,
        width: image.width(),
        height: image.height(),
        persons: found
            .persons
            .iter()
            .zip(&found.verdicts)
            .map(|(p, v)| JsonPerson {
                box_xyxy: p.bbox.to_array(),
                score: p.score,
                keypoints: p.keypoints.iter().map(|k| [k.x, k.y, k.score]).collect(),
                fallen: v.fallen(),
                verdict: *v,
            })
            .collect(),
        view: found.view.map(|c| JsonView {
            distance_m: c.distance_m,
            pitch_rad: c.pitch_rad,
            homography: c.homography.to_row_major(),
            best_score: c.best_score,
            view_scores: found.view_scores.clone(),
        }),
    }
}

fn text_line(name: &str, found: &FrameDetection) -> String {
    let items: Vec<String> = found
        .persons
        .iter()
        .zip(&found.verdicts)
        .map(|(p, v)| {
            let tag = match v {
                Verdict::Fallen => "FALL",
                Verdict::NotFallen => "ok",
                Verdict::NotJudged => "?",
            };
            format!("{tag} {:.3}", p.score)
        })
        .collect();
    let view_note = found.view.map(|v| format!(" [view d={:.2} m]", v.distance_m)).unwrap_or_default();
    format!("{name}: {} person(s), {} fallen{view_note}: {}", found.persons.len(), found.fallen_count(), items.join(", "))
}
