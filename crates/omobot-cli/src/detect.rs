//! `omobot detect`: persons, keypoints and fall verdicts for a list of images.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use omobot_core::{
    LaserScan, OMOBOT_CAMERA_HFOV_RAD, PinholeCamera, ViewSample, ViewpointConfig, VirtualPitch, range_bounds_in_fov,
    sample_views_for_image,
};
use omobot_vision::{
    BackendChoice, DecodeParams, DetectConfig, FallClassifier, FallMlp, FallRules, PoseEstimator, Verdict, ViewSearch, annotate, load_rgb,
    save_png,
};
use serde::Serialize;

use crate::model_path::resolve_model;

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum Pov {
    /// The frame as the robot's low camera saw it.
    Robot,
    /// The frame warped to sampled human-height viewpoints; the most confident view wins.
    Human,
}

impl Pov {
    /// Lower-case name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Robot => "robot",
            Self::Human => "human",
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum Search {
    /// Every view at full size.
    Exhaustive,
    /// Rank the views at --rank-size, run the best at full size.
    Ranked,
}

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
    /// Number of plane distances tried.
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
    search: Search,
    /// Ranking input size for --search ranked.
    #[arg(long, default_value_t = 320)]
    rank_size: u32,
    /// Minimum person score to report.
    #[arg(long, default_value_t = 0.25)]
    score: f32,
    /// NMS IoU threshold.
    #[arg(long, default_value_t = 0.7)]
    iou: f32,
    /// Minimum person score for a fall verdict.
    #[arg(long, default_value_t = 0.5)]
    verdict_score: f32,
    /// Minimum keypoint score for the fall rules.
    #[arg(long, default_value_t = 0.5)]
    keypoint_score: f32,
    /// Fall classifier: the paper's rules, or the MLP (--mlp, default models/fall-mlp.json).
    #[arg(long, value_enum, default_value = "rules")]
    classifier: crate::eval_falls::ClassifierArg,
    /// MLP weights for --classifier mlp.
    #[arg(long)]
    mlp: Option<PathBuf>,
    /// Print one JSON object per image.
    #[arg(long)]
    json: bool,
    /// Write annotated PNGs into this folder.
    #[arg(long)]
    annotate: Option<PathBuf>,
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

fn range_from(args: &DetectArgs) -> anyhow::Result<(f64, f64)> {
    if let Some(r) = &args.range_m {
        return Ok((r[0], r[1]));
    }
    if let Some(path) = &args.scan {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading scan {}", path.display()))?;
        let scan: LaserScan = serde_json::from_str(&text).with_context(|| format!("parsing scan {}", path.display()))?;
        let hfov = args.camera.as_ref().map_or(Ok(OMOBOT_CAMERA_HFOV_RAD), |p| load_camera(p).map(|c| c.hfov_rad()))?;
        let b = range_bounds_in_fov(&scan, args.camera_yaw_deg.to_radians(), hfov)
            .with_context(|| format!("scan {} has no valid return inside the camera's field of view", path.display()))?;
        return Ok((b.min_m, b.max_m));
    }
    Ok((1.0, 4.0))
}

fn load_camera(path: &Path) -> anyhow::Result<PinholeCamera> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading camera {}", path.display()))?;
    PinholeCamera::from_ros_yaml(&text).with_context(|| format!("camera {}", path.display()))
}

/// Views for one image size: the calibrated camera rescaled to it, or the robot camera's field of view.
fn views_for(
    args: &DetectArgs,
    camera: Option<&PinholeCamera>,
    width: u32,
    height: u32,
    range: (f64, f64),
) -> anyhow::Result<Vec<ViewSample>> {
    let config = ViewpointConfig {
        robot_camera_height_m: args.robot_height_m,
        virtual_camera_height_m: args.human_height_m,
        virtual_pitch: match args.pitch_deg {
            Some(d) => VirtualPitch::Fixed { pitch_rad: d.to_radians() },
            None => VirtualPitch::LookAtPlaneCentre,
        },
    };
    Ok(sample_views_for_image(camera, width, height, &config, range.0, range.1, args.samples)?)
}

pub fn run(args: DetectArgs) -> anyhow::Result<ExitCode> {
    let model = resolve_model(args.model.as_deref())?;
    let config = DetectConfig {
        decode: DecodeParams { score_threshold: args.score, iou_threshold: args.iou, ..Default::default() },
        ..Default::default()
    };
    if !(0.0..=1.0).contains(&args.score) || !(0.0..=1.0).contains(&args.iou) {
        bail!("--score and --iou must be in [0, 1]");
    }
    let mut estimator = PoseEstimator::load(&model, args.backend, config).with_context(|| format!("loading {}", model.display()))?;
    let rules = FallRules { keypoint_score_threshold: args.keypoint_score, verdict_score_threshold: args.verdict_score };
    let classifier: Box<dyn FallClassifier> = match args.classifier {
        crate::eval_falls::ClassifierArg::Rules => Box::new(rules),
        crate::eval_falls::ClassifierArg::Mlp => {
            let path = crate::model_path::resolve_mlp(args.mlp.as_deref())?;
            let mut mlp = FallMlp::load(&path)?;
            mlp.keypoint_score_threshold = args.keypoint_score;
            mlp.verdict_score_threshold = args.verdict_score;
            Box::new(mlp)
        }
    };
    let camera = args.camera.as_deref().map(load_camera).transpose()?;
    let range = if args.pov == Pov::Human { range_from(&args)? } else { (0.0, 0.0) };
    if args.pov == Pov::Human && !(range.0.is_finite() && range.1.is_finite() && range.0 > 0.0 && range.0 <= range.1) {
        bail!("person-plane range [{}, {}] m must satisfy 0 < MIN <= MAX", range.0, range.1);
    }
    if args.samples == 0 {
        bail!("--samples must be at least 1");
    }
    let search = match args.search {
        Search::Exhaustive => ViewSearch::Exhaustive,
        Search::Ranked => ViewSearch::Ranked { rank_input_size: args.rank_size },
    };
    let bar = ProgressBar::new(args.images.len() as u64);
    bar.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} {msg}").unwrap_or_else(|_| ProgressStyle::default_bar()));
    if args.images.len() < 2 {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let mut failures = 0usize;
    for path in &args.images {
        bar.set_message(path.display().to_string());
        if let Err(e) = process(&args, &mut estimator, classifier.as_ref(), camera.as_ref(), range, search, path, &bar) {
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

#[allow(clippy::too_many_arguments)]
fn process(
    args: &DetectArgs,
    estimator: &mut PoseEstimator,
    classifier: &dyn FallClassifier,
    camera: Option<&PinholeCamera>,
    range: (f64, f64),
    search: ViewSearch,
    path: &Path,
    bar: &ProgressBar,
) -> anyhow::Result<()> {
    let image = load_rgb(path)?;
    let (persons, view) = match args.pov {
        Pov::Robot => (estimator.detect(&image)?, None),
        Pov::Human => {
            let views = views_for(args, camera, image.width(), image.height(), range)?;
            let det = estimator.detect_views(&image, &views, search)?;
            let view = det.chosen.map(|c| JsonView {
                distance_m: c.distance_m,
                pitch_rad: c.pitch_rad,
                homography: c.homography.to_row_major(),
                best_score: c.best_score,
                view_scores: det.view_scores.clone(),
            });
            (det.persons, view)
        }
    };
    let verdicts: Vec<Verdict> = persons.iter().map(|p| classifier.classify(p)).collect();
    if let Some(dir) = &args.annotate {
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("image");
        let out = dir.join(format!("{stem}.png"));
        save_png(&annotate(&image, &persons, &verdicts), &out)?;
    }
    let name = path.display().to_string();
    if args.json {
        let record = JsonImage {
            image: &name,
            width: image.width(),
            height: image.height(),
            persons: persons
                .iter()
                .zip(&verdicts)
                .map(|(p, v)| JsonPerson {
                    box_xyxy: p.bbox.to_array(),
                    score: p.score,
                    keypoints: p.keypoints.iter().map(|k| [k.x, k.y, k.score]).collect(),
                    fallen: v.fallen(),
                    verdict: *v,
                })
                .collect(),
            view,
        };
        let line = serde_json::to_string(&record)?;
        bar.suspend(|| println!("{line}"));
    } else {
        let fallen = verdicts.iter().filter(|v| **v == Verdict::Fallen).count();
        let items: Vec<String> = persons
            .iter()
            .zip(&verdicts)
            .map(|(p, v)| {
                let tag = match v {
                    Verdict::Fallen => "FALL",
                    Verdict::NotFallen => "ok",
                    Verdict::NotJudged => "?",
                };
                format!("{tag} {:.3}", p.score)
            })
            .collect();
        let view_note = view.map(|v| format!(" [view d={:.2} m]", v.distance_m)).unwrap_or_default();
        let line = format!("{name}: {} person(s), {fallen} fallen{view_note}: {}", persons.len(), items.join(", "));
        bar.suspend(|| println!("{line}"));
    }
    Ok(())
}
