//! `omobot robustness`: the paper's test of YOLO pose under homographic change
//! (`omobot_eval::run_robustness`): pose F1 over score thresholds and box AP50 per pitch θ of a
//! camera orbiting the person plane. Writes a table (stdout, CSV, JSON) and a line plot.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use omobot_eval::{PitchRow, RobustnessPlan, parse_coco, run_robustness, worker_count, write_csv};
use omobot_vision::{BackendChoice, locate_model};
use plotters::prelude::*;

use crate::cli_args::parse_range;
use crate::input_files::read_text;
use crate::plot::{finish, init_fonts, plot_err, write_png};
use crate::progress::BarProgress;

/// The largest annotation file read, bytes (256 MiB).
const MAX_COCO_BYTES: u64 = 256 << 20;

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

pub fn run(args: RobustnessArgs) -> anyhow::Result<ExitCode> {
    let hfov = args.hfov_deg.map_or(omobot_core::OMOBOT_CAMERA_HFOV_RAD, f64::to_radians);
    let text = read_text(&args.coco_json, "COCO annotations", MAX_COCO_BYTES)?;
    let images = parse_coco(&text).with_context(|| format!("parsing {}", args.coco_json.display()))?;
    let model = locate_model(args.model.as_deref())?;
    let plan = RobustnessPlan {
        model: model.clone(),
        backend: args.backend,
        pitches_deg: parse_range(&args.pitch_deg).context("--pitch-deg")?,
        thresholds: parse_range(&args.thresholds).context("--thresholds")?,
        distance_m: args.distance_m,
        hfov_rad: hfov,
        workers: worker_count::<std::io::Error>(args.jobs)?,
    };
    let result = run_robustness(&images, &args.images, &plan, &BarProgress::default())?;
    for (name, e) in &result.failures {
        eprintln!("error: {name}: {e}");
    }
    let (rows, thresholds) = (&result.rows, &plan.thresholds);
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let shown: Vec<usize> = [0.25, 0.5, 0.75].iter().filter_map(|t| thresholds.iter().position(|x| (x - t).abs() < 1e-9)).collect();
    println!(
        "{} image(s), {} annotated person(s), plane at {} m, hfov {:.1}°",
        result.images_ok,
        images.iter().map(|i| i.persons.len()).sum::<usize>(),
        args.distance_m,
        hfov.to_degrees()
    );
    let mut header = format!("{:>8}", "pitch°");
    for &i in &shown {
        header += &format!(" {:>8}", format!("F1@{:.2}", thresholds[i]));
    }
    println!("{header} {:>8} {:>6} {:>8}", "best F1", "at", "AP50");
    for r in rows {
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
        "coco_json": args.coco_json.display().to_string(), "images": result.images_ok, "distance_m": args.distance_m,
        "hfov_deg": hfov.to_degrees(), "model": model.file_name().map(|n| n.to_string_lossy().into_owned()), "rows": rows,
    });
    std::fs::write(args.out.join("robustness.json"), serde_json::to_string_pretty(&json)? + "\n")?;
    plot(rows, &shown, &args.out.join("robustness.png"), args.distance_m)?;
    println!("wrote {}/{{robustness.csv, robustness.json, robustness.png}}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

fn plot(rows: &[PitchRow], shown: &[usize], path: &Path, distance_m: f64) -> anyhow::Result<()> {
    init_fonts();
    write_png(path, (900, 560), |root| {
        root.fill(&WHITE).map_err(plot_err(path))?;
        let max_deg = rows.iter().map(|r| r.pitch_deg).fold(1.0, f64::max);
        let min_deg = rows.iter().map(|r| r.pitch_deg).fold(0.0, f64::min);
        let mut chart = ChartBuilder::on(root)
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
        finish(&mut chart, root, SeriesLabelPosition::LowerLeft, path)
    })
}
