//! `omobot robustness`: the paper's test of YOLO pose under homographic change. Each COCO image is
//! warped as if the camera orbited the person plane at `--distance-m` and pitched down by θ
//! ([`omobot_core::orbit_pitch_homography`]); its ground truth is moved with it; the pose model
//! runs on the warped image. For each θ: pose F1 over score thresholds (OKS ≥ 0.5 matching) and box
//! AP at IoU 0.5. Writes a table (stdout, CSV, JSON) and a line plot.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;
use omobot_core::{PinholeCamera, orbit_pitch_homography};
use omobot_eval::{GtImage, GtPerson, ImageDetections, MatchCounts, box_ap50, match_poses, parse_coco, write_csv};
use omobot_vision::{BackendChoice, DecodeParams, DetectConfig, PoseEstimator, load_rgb};
use plotters::prelude::*;
use serde::Serialize;

use crate::model_path::resolve_model;
use crate::plot::{finish, init_fonts, plot_err};
use crate::workers::{parallel_map, progress_bar, worker_count};

#[derive(Args)]
pub struct RobustnessArgs {
    /// COCO keypoint annotation file.
    coco_json: PathBuf,
    /// Folder holding the images it names.
    images: PathBuf,
    /// Pitch angles, degrees: START:STOP:STEP (STOP included) or a comma list.
    #[arg(long, default_value = "0:55:5")]
    pitch_deg: String,
    /// Distance of the person plane the camera orbits, metres.
    #[arg(long, default_value_t = 3.0)]
    distance_m: f64,
    /// Horizontal field of view assumed for the photos, degrees (default: the Omobot camera's).
    #[arg(long)]
    hfov_deg: Option<f64>,
    /// Score thresholds for the F1 curve: START:STOP:STEP.
    #[arg(long, default_value = "0.05:0.95:0.05")]
    thresholds: String,
    /// Pose model (.onnx); default: models/yolo11n-pose-dynamic.onnx.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Inference backend.
    #[arg(long, default_value = "auto")]
    backend: BackendChoice,
    /// Worker threads (0 = every core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Output folder.
    #[arg(long, default_value = "out/robustness")]
    out: PathBuf,
}

/// Parses `START:STOP:STEP` (inclusive, within a small tolerance) or `a,b,c`.
pub fn parse_range(text: &str) -> anyhow::Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(':').collect();
    let num = |s: &str| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()).with_context(|| format!("`{s}` is not a number"));
    if parts.len() == 3 {
        let (a, b, s) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
        if s <= 0.0 || b < a {
            bail!("range `{text}` needs START <= STOP and STEP > 0");
        }
        let n = ((b - a) / s + 1e-9).floor() as usize;
        if n > 10_000 {
            bail!("range `{text}` has too many values");
        }
        // Rounded to 1e-9 so that 0.05·3 prints as 0.15.
        return Ok((0..=n).map(|i| ((a + s * i as f64) * 1e9).round() / 1e9).collect());
    }
    text.split(',').map(num).collect()
}

#[derive(Serialize, Clone)]
struct PitchRow {
    pitch_deg: f64,
    thresholds: Vec<f64>,
    f1: Vec<f64>,
    counts: Vec<MatchCounts>,
    best_f1: f64,
    best_threshold: f64,
    box_ap50: f64,
}

struct ImageResult {
    /// Per pitch: predictions and warped ground truth.
    per_pitch: Vec<(Vec<omobot_core::Person>, Vec<GtPerson>)>,
}

fn process(
    est: &mut PoseEstimator,
    gt: &GtImage,
    dir: &Path,
    pitches: &[f64],
    args: &RobustnessArgs,
    hfov: f64,
) -> anyhow::Result<ImageResult> {
    let image = load_rgb(&dir.join(&gt.file_name))?;
    let cam = PinholeCamera::from_hfov(hfov, image.width(), image.height())?;
    let mut per_pitch = Vec::new();
    for &deg in pitches {
        if deg == 0.0 {
            per_pitch.push((est.detect(&image)?, gt.persons.clone()));
            continue;
        }
        let h = orbit_pitch_homography(&cam, deg.to_radians(), args.distance_m)?;
        let preds = est.detect_warped(&image, &h)?;
        let gts = gt.persons.iter().map(|p| p.warped(&h, image.width(), image.height())).collect();
        per_pitch.push((preds, gts));
    }
    Ok(ImageResult { per_pitch })
}

pub fn run(args: RobustnessArgs) -> anyhow::Result<ExitCode> {
    let pitches = parse_range(&args.pitch_deg).context("--pitch-deg")?;
    if pitches.iter().any(|p| p.abs() >= 89.0) {
        bail!("--pitch-deg values must be within ±89°");
    }
    let thresholds = parse_range(&args.thresholds).context("--thresholds")?;
    if !(args.distance_m.is_finite() && args.distance_m > 0.0) {
        bail!("--distance-m must be positive");
    }
    let hfov = args.hfov_deg.map_or(omobot_core::OMOBOT_CAMERA_HFOV_RAD, f64::to_radians);
    let text = std::fs::read_to_string(&args.coco_json).with_context(|| format!("reading {}", args.coco_json.display()))?;
    let images = parse_coco(&text).with_context(|| format!("parsing {}", args.coco_json.display()))?;
    if images.is_empty() {
        bail!("{} has no images", args.coco_json.display());
    }
    let model = resolve_model(args.model.as_deref())?;
    // A low decoding threshold, as COCO evaluation uses, so the AP sees the whole ranking.
    let config = DetectConfig { decode: DecodeParams { score_threshold: 0.01, ..Default::default() }, threads: 1, ..Default::default() };
    let bar = progress_bar(images.len(), "robustness");
    let results = parallel_map(
        images.len(),
        worker_count(args.jobs),
        &bar,
        || PoseEstimator::load(&model, args.backend, config).with_context(|| format!("loading {}", model.display())),
        |est, i| process(est, &images[i], &args.images, &pitches, &args, hfov),
    )?;
    bar.finish_and_clear();
    let mut ok = Vec::new();
    for (gt, r) in images.iter().zip(results) {
        match r {
            Ok(r) => ok.push(r),
            Err(e) => eprintln!("error: {}: {e:#}", gt.file_name),
        }
    }
    if ok.is_empty() {
        bail!("no image could be evaluated");
    }
    let mut rows = Vec::new();
    for (k, &deg) in pitches.iter().enumerate() {
        let counts: Vec<MatchCounts> = thresholds
            .iter()
            .map(|&t| {
                let mut c = MatchCounts::default();
                for r in &ok {
                    let (p, g) = &r.per_pitch[k];
                    c.add(match_poses(p, g, t as f32, 0.5));
                }
                c
            })
            .collect();
        let f1: Vec<f64> = counts.iter().map(MatchCounts::f1).collect();
        let (bi, best) = f1.iter().enumerate().fold((0, 0.0), |acc, (i, &v)| if v > acc.1 { (i, v) } else { acc });
        let dets: Vec<ImageDetections<'_>> =
            ok.iter().map(|r| ImageDetections { predictions: &r.per_pitch[k].0, ground_truth: &r.per_pitch[k].1 }).collect();
        rows.push(PitchRow {
            pitch_deg: deg,
            thresholds: thresholds.clone(),
            f1,
            counts,
            best_f1: best,
            best_threshold: thresholds.get(bi).copied().unwrap_or(0.0),
            box_ap50: box_ap50(&dets),
        });
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let shown: Vec<usize> = [0.25, 0.5, 0.75].iter().filter_map(|t| thresholds.iter().position(|x| (x - t).abs() < 1e-9)).collect();
    println!(
        "{} image(s), {} annotated person(s), plane at {} m, hfov {:.1}°",
        ok.len(),
        images.iter().map(|i| i.persons.len()).sum::<usize>(),
        args.distance_m,
        hfov.to_degrees()
    );
    let mut header = format!("{:>8}", "pitch°");
    for &i in &shown {
        header += &format!(" {:>8}", format!("F1@{:.2}", thresholds[i]));
    }
    println!("{header} {:>8} {:>6} {:>8}", "best F1", "at", "AP50");
    for r in &rows {
        let mut line = format!("{:>8.1}", r.pitch_deg);
        for &i in &shown {
            line += &format!(" {:>8.3}", r.f1[i]);
        }
        println!("{line} {:>8.3} {:>6.2} {:>8.3}", r.best_f1, r.best_threshold, r.box_ap50);
    }
    let mut csv_header = vec!["pitch_deg".to_string()];
    csv_header.extend(thresholds.iter().map(|t| format!("f1@{t:.3}")));
    csv_header.extend(["best_f1".into(), "best_threshold".into(), "box_ap50".into()]);
    let csv_rows: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut v = vec![format!("{}", r.pitch_deg)];
            v.extend(r.f1.iter().map(|f| format!("{f:.4}")));
            v.extend([format!("{:.4}", r.best_f1), format!("{:.3}", r.best_threshold), format!("{:.4}", r.box_ap50)]);
            v
        })
        .collect();
    write_csv(&args.out.join("robustness.csv"), &csv_header, &csv_rows)?;
    let json = serde_json::json!({
        "coco_json": args.coco_json.display().to_string(), "images": ok.len(), "distance_m": args.distance_m,
        "hfov_deg": hfov.to_degrees(), "model": model.file_name().map(|n| n.to_string_lossy().into_owned()), "rows": rows,
    });
    std::fs::write(args.out.join("robustness.json"), serde_json::to_string_pretty(&json)? + "\n")?;
    plot(&rows, &shown, &args.out.join("robustness.png"), args.distance_m)?;
    println!("wrote {}/{{robustness.csv, robustness.json, robustness.png}}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

fn plot(rows: &[PitchRow], shown: &[usize], path: &Path, distance_m: f64) -> anyhow::Result<()> {
    init_fonts();
    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err(path))?;
    let max_deg = rows.iter().map(|r| r.pitch_deg).fold(1.0, f64::max);
    let min_deg = rows.iter().map(|r| r.pitch_deg).fold(0.0, f64::min);
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("pose under a camera pitched down by θ (plane at {distance_m} m)"), ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(min_deg..max_deg, 0.0..1.02f64)
        .map_err(plot_err(path))?;
    chart.configure_mesh().x_desc("pitch θ (degrees)").y_desc("score").draw().map_err(plot_err(path))?;
    let colours = [RGBColor(31, 119, 180), RGBColor(44, 160, 44), RGBColor(148, 103, 189)];
    for (k, &i) in shown.iter().enumerate() {
        let c = colours[k % colours.len()];
        let t = rows.first().map_or(0.0, |r| r.thresholds[i]);
        chart
            .draw_series(LineSeries::new(rows.iter().map(|r| (r.pitch_deg, r.f1[i])), c.stroke_width(2)))
            .map_err(plot_err(path))?
            .label(format!("pose F1 (OKS ≥ 0.5), score ≥ {t:.2}"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .draw_series(LineSeries::new(rows.iter().map(|r| (r.pitch_deg, r.box_ap50)), RED.stroke_width(3)))
        .map_err(plot_err(path))?
        .label("box AP50")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED.stroke_width(3)));
    finish(&mut chart, &root, SeriesLabelPosition::LowerLeft, path)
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
    }
}
