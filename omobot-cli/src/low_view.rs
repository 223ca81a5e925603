//! `omobot low-view`: a synthetic copy of a labelled dataset as the robot's level camera 0.15 m
//! above the floor would see each photo's person plane (`omobot_eval::write_low_view_dataset`).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;
use omobot_eval::{
    ClassMap, Dataset, DatasetFormat, LowViewConfig, LowViewIntrinsics, LowViewOptions, error_chain, write_low_view_dataset,
};

use crate::input_files::load_camera;
use crate::progress::BarProgress;

#[derive(Args)]
pub struct LowViewArgs {
    /// Dataset: a folder (fall/ + not-fall/, or images/ + labels/) or a CSV manifest.
    dataset: PathBuf,
    /// Output folder (new or empty; not inside the dataset).
    #[arg(long)]
    out: PathBuf,
    /// Seed of the per-image geometry draws.
    #[arg(long, default_value_t = 42)]
    seed: u64,
    /// Camera calibration (ROS camera_info YAML), rescaled to each image's size, for both cameras.
    #[arg(long, conflicts_with = "hfov_deg")]
    camera: Option<PathBuf>,
    /// Horizontal field of view of both cameras, degrees (default: the Omobot camera's 59.3°).
    #[arg(long)]
    hfov_deg: Option<f64>,
    /// Output layout (default: the input's).
    #[arg(long, value_enum)]
    layout: Option<DatasetFormat>,
    /// Input layout (default: detected).
    #[arg(long, value_enum)]
    format: Option<DatasetFormat>,
    /// YOLO class ids that mean "fallen" (the Kaggle set: 0; nowaylv: 1).
    #[arg(long, value_delimiter = ',', default_value = "0")]
    fall_classes: Vec<u32>,
    /// Worker threads (0 = every core, at most 64); the output does not depend on the count.
    #[arg(long, default_value_t = 0)]
    jobs: usize,
}

pub fn run(args: LowViewArgs) -> anyhow::Result<ExitCode> {
    let intrinsics = match (&args.camera, args.hfov_deg) {
        (Some(path), _) => LowViewIntrinsics::Calibration(load_camera(path)?),
        (None, Some(deg)) => {
            if !(deg.is_finite() && deg > 0.0 && deg < 180.0) {
                bail!("--hfov-deg must be in (0, 180), got {deg}");
            }
            LowViewIntrinsics::Hfov { hfov_rad: deg.to_radians() }
        }
        (None, None) => LowViewIntrinsics::default(),
    };
    let classes = ClassMap { fall_classes: args.fall_classes.clone(), ..ClassMap::default() };
    let dataset = Dataset::open(&args.dataset, args.format, classes).with_context(|| format!("opening {}", args.dataset.display()))?;
    for p in &dataset.problems {
        eprintln!("warning: {}: {}", p.place, p.message);
    }
    let options =
        LowViewOptions { config: LowViewConfig::default(), intrinsics, seed: args.seed, layout: args.layout.unwrap_or(dataset.format) };
    let (summary, results) = write_low_view_dataset(&dataset, &args.out, options, args.jobs, &BarProgress::default())
        .with_context(|| format!("writing the low-view copy of {} into {}", args.dataset.display(), args.out.display()))?;
    for (sample, result) in dataset.samples.iter().zip(&results) {
        if let Err(e) = result {
            eprintln!("error: {}: {}", sample.name, error_chain(e));
        }
    }
    println!(
        "{}: {} images written, {} failed; boxes {} in, {} kept ({} dropped); {} images lost all their boxes, \
         {} fall images lost all their fall boxes (labels kept)",
        args.out.display(),
        summary.images_written,
        summary.images_failed,
        summary.boxes_in,
        summary.boxes_out,
        summary.boxes_in - summary.boxes_out,
        summary.images_losing_all_boxes,
        summary.fall_images_losing_all_fall_boxes,
    );
    println!("parameters: {}", args.out.join("params.csv").display());
    Ok(if summary.images_failed > 0 { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}
