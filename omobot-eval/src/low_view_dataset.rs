//! Writes a low-viewpoint copy of a labelled [`Dataset`] (the geometry is [`render_low_view`]'s
//! and [`map_box`]'s): every image re-rendered as the robot's 0.15 m camera would see its person plane, its
//! boxes mapped, its fall / not-fall label and group kept, in one of the three layouts, with
//! `params.csv` (each image's drawn geometry and box counts) and a `README.md` saying what these
//! synthetic views miss.
//!
//! Layouts written (all readable by [`Dataset::open`]):
//! - YOLO: `images/…/NAME.jpg`, `labels/…/NAME.txt`, `image_labels.csv` (`image,label,source_group`).
//! - Folders: `fall/[GROUP/]NAME.jpg`, `not-fall/[GROUP/]NAME.jpg`; a group name's characters other
//!   than ASCII letters, digits, space, `.`, `_` and `-` are percent-escaped (`single:4.jpg` →
//!   `single%3A4.jpg`), so the grouping is kept even where the names must change.
//! - CSV: `img/…/NAME.jpg`, `boxes/…/NAME.txt`, `manifest.csv` (`image,label,group,label_file`).
//!
//! [`write_low_view_dataset`] does it all on a worker pool; [`LowViewWriter`] gives the steps
//! (plan, write each image independently, finish) to a caller with its own scheduling. The draws
//! depend only on the seed and each image's name, so the output does not depend on either.

use std::collections::HashMap;
use std::convert::Infallible;
use std::fmt::Write as _;
use std::io::BufWriter;
use std::path::{Component, Path, PathBuf};

use image::RgbImage;
use image::codecs::jpeg::JpegEncoder;
use omobot_core::CameraError;
use omobot_vision::VisionError;

use crate::dataset::{Dataset, DatasetFormat, LabelledBox, Sample};
use crate::low_view::{
    BoxOutcome, CameraSizeMismatch, LowViewConfig, LowViewConfigError, LowViewGeometry, LowViewIntrinsics, map_box, render_low_view,
};
use crate::parallel::{ParallelError, parallel_map, worker_count};
use crate::progress::Progress;
use crate::report::{ReportError, write_csv};

/// The largest image the generator takes, pixels (width × height; 40 MP, e.g. 7700 × 5200). The
/// image decoder itself also refuses to allocate more than 512 MiB.
pub const MAX_LOW_VIEW_PIXELS: u64 = 40_000_000;

/// JPEG quality of the written images.
pub const LOW_VIEW_JPEG_QUALITY: u8 = 95;

/// Errors of the low-view writer: for the whole run, or for one image.
#[derive(Debug, thiserror::Error)]
pub enum LowViewError {
    /// The configuration is invalid.
    #[error("low-view configuration")]
    Config(#[from] LowViewConfigError),
    /// No camera could be built for an image size.
    #[error("no camera for a {width}x{height} image")]
    Camera {
        /// Image width, pixels.
        width: u32,
        /// Image height, pixels.
        height: u32,
        /// Why.
        #[source]
        source: CameraError,
    },
    /// The camera does not match the image.
    #[error("camera and image sizes differ")]
    CameraSize(#[from] CameraSizeMismatch),
    /// An image is larger than [`MAX_LOW_VIEW_PIXELS`].
    #[error(
        "{}: {width}x{height} = {} px is more than the low-view generator's bound of {} px",
        path.display(), u64::from(*width) * u64::from(*height), MAX_LOW_VIEW_PIXELS
    )]
    TooLarge {
        /// The image file.
        path: PathBuf,
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// An image could not be loaded.
    #[error(transparent)]
    Load(#[from] VisionError),
    /// A file or folder could not be written.
    #[error("cannot write {}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: std::io::Error,
    },
    /// An image could not be encoded.
    #[error("cannot encode {}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: image::ImageError,
    },
    /// A CSV file could not be written.
    #[error("cannot write a CSV file")]
    Csv(#[from] ReportError),
    /// The output folder already holds files.
    #[error("{}: output folder is not empty (low-view writes into a new or empty folder)", .0.display())]
    OutNotEmpty(PathBuf),
    /// The output folder is inside the dataset.
    #[error("{} is inside the dataset {}: write the copy elsewhere", out.display(), dataset.display())]
    OutInsideDataset {
        /// The output folder.
        out: PathBuf,
        /// The dataset's folder.
        dataset: PathBuf,
    },
    /// The YOLO layout was asked for a dataset without boxes.
    #[error("the YOLO layout needs boxes and {} has none (a {format:?} dataset); write the folders or csv layout", root.display())]
    NoBoxes {
        /// The dataset.
        root: PathBuf,
        /// Its layout.
        format: DatasetFormat,
    },
    /// The worker pool failed.
    #[error("low-view workers")]
    Workers(#[from] ParallelError<Infallible>),
    /// Two images would be written to the same file.
    #[error("{image}: its output {output} is already taken by {other}")]
    NameClash {
        /// The image that was not written.
        image: String,
        /// The output path both map to.
        output: String,
        /// The image that got it.
        other: String,
    },
}

/// How to write the copy.
#[derive(Debug, Clone, PartialEq)]
pub struct LowViewOptions {
    /// The geometry's distributions and the box thresholds.
    pub config: LowViewConfig,
    /// The intrinsics of both cameras.
    pub intrinsics: LowViewIntrinsics,
    /// Seed of the per-image draws.
    pub seed: u64,
    /// Output layout.
    pub layout: DatasetFormat,
}

/// One written image.
#[derive(Debug, Clone, PartialEq)]
pub struct LowViewRecord {
    /// The input image's name in its dataset.
    pub source: String,
    /// The written image, relative to the output folder.
    pub image: String,
    /// The written YOLO label file, relative to the output folder, if the image has boxes.
    pub label_file: Option<String>,
    /// Image-level truth (unchanged).
    pub fallen: bool,
    /// Group (unchanged).
    pub group: Option<String>,
    /// The drawn geometry.
    pub geometry: LowViewGeometry,
    /// Horizontal field of view of the camera used, radians.
    pub hfov_rad: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Boxes of the input image (`None`: the input has no boxes).
    pub boxes_in: Option<usize>,
    /// Boxes kept in the robot's frame.
    pub boxes_out: Option<usize>,
    /// Fall-class boxes of the input image.
    pub fall_boxes_in: Option<usize>,
    /// Fall-class boxes kept.
    pub fall_boxes_out: Option<usize>,
}

/// Totals of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LowViewSummary {
    /// Images written.
    pub images_written: usize,
    /// Images that failed.
    pub images_failed: usize,
    /// Boxes of the written images' inputs.
    pub boxes_in: usize,
    /// Boxes kept.
    pub boxes_out: usize,
    /// Written images that had boxes and lost all of them.
    pub images_losing_all_boxes: usize,
    /// Written fall images that had fall-class boxes and lost all of them (the label is kept).
    pub fall_images_losing_all_fall_boxes: usize,
}

/// One image's planned output.
#[derive(Debug, Clone)]
struct Planned {
    sample: Sample,
    image: Result<(String, Option<String>), (String, String)>,
    geometry: LowViewGeometry,
}

/// Writes a dataset's low-view copy into an empty folder, one image at a time or in parallel.
#[derive(Debug)]
pub struct LowViewWriter {
    out_dir: PathBuf,
    options: LowViewOptions,
    dataset_root: PathBuf,
    input_format: DatasetFormat,
    fall_classes: Vec<u32>,
    planned: Vec<Planned>,
}

fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> LowViewError + '_ {
    move |source| LowViewError::Write { path: path.to_path_buf(), source }
}

/// Percent-escapes a group name for use as one folder name (injective).
fn escape_folder_name(name: &str) -> String {
    let mut out = String::new();
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || b" ._-".contains(&b) {
            out.push(char::from(b));
        } else {
            let _ = write!(out, "%{b:02X}");
        }
    }
    match out.as_str() {
        "." => "%2E".into(),
        ".." => "%2E%2E".into(),
        _ => out,
    }
}

/// The sample's path below what the layout itself names (`images/`, the class and group folders),
/// keeping only plain components (no `..`, no root).
fn inner_path(sample: &Sample, format: DatasetFormat) -> Vec<String> {
    let mut parts: Vec<String> = Path::new(&sample.name)
        .components()
        .filter_map(|c| match c {
            Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
            _ => None,
        })
        .collect();
    let strip = match format {
        DatasetFormat::Yolo => usize::from(parts.first().is_some_and(|p| p == "images")),
        DatasetFormat::Folders => 1 + usize::from(parts.len() > 2 && sample.group.as_deref() == parts.get(1).map(String::as_str)),
        DatasetFormat::Csv => 0,
    };
    if parts.len() > strip {
        parts.drain(..strip);
    }
    parts
}

/// `NAME.jpg` for `NAME.ext`, or `NAME.ext.jpg` for the second try after a clash.
fn jpeg_name(file: &str, keep_extension: bool) -> String {
    let path = Path::new(file);
    if keep_extension || path.extension().is_none() {
        format!("{file}.jpg")
    } else {
        format!("{}.jpg", path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
    }
}

/// The image and label paths (relative to the output folder) of a sample in `layout`.
fn output_paths(sample: &Sample, inner: &[String], layout: DatasetFormat, keep_extension: bool) -> (String, Option<String>) {
    let (dirs, file) = match inner.split_last() {
        Some((file, dirs)) => (dirs.to_vec(), file.clone()),
        None => (Vec::new(), "image".to_string()),
    };
    let jpeg = jpeg_name(&file, keep_extension);
    let label_of = |image_under: &str, labels_dir: &str| {
        let txt = Path::new(image_under).with_extension("txt").to_string_lossy().replace('\\', "/");
        format!("{labels_dir}/{txt}")
    };
    let under: String = dirs.iter().map(|d| format!("{d}/")).collect::<String>() + &jpeg;
    match layout {
        DatasetFormat::Yolo => (format!("images/{under}"), sample.boxes.as_ref().map(|_| label_of(&under, "labels"))),
        DatasetFormat::Csv => (format!("img/{under}"), sample.boxes.as_ref().map(|_| label_of(&under, "boxes"))),
        DatasetFormat::Folders => {
            let class = if sample.fallen { "fall" } else { "not-fall" };
            let flat = dirs.iter().map(|d| format!("{d}__")).collect::<String>() + &jpeg;
            match &sample.group {
                Some(g) => (format!("{class}/{}/{flat}", escape_folder_name(g)), None),
                None => (format!("{class}/{flat}"), None),
            }
        }
    }
}

/// The absolute, symlink-free form of a path that may not exist yet: its deepest existing
/// ancestor canonicalised, with the rest appended.
fn resolve(path: &Path) -> Option<PathBuf> {
    let absolute = if path.is_absolute() { path.to_path_buf() } else { std::env::current_dir().ok()?.join(path) };
    let existing = absolute.ancestors().find(|a| a.exists())?;
    let rest = absolute.strip_prefix(existing).ok()?;
    Some(existing.canonicalize().ok()?.join(rest))
}

fn dataset_dir(ds: &Dataset) -> PathBuf {
    if ds.root.is_file() { ds.root.parent().map(Path::to_path_buf).unwrap_or_default() } else { ds.root.clone() }
}

fn yolo_line(b: &LabelledBox) -> String {
    format!("{} {:.6} {:.6} {:.6} {:.6}\n", b.class_id, b.cx, b.cy, b.w, b.h)
}

impl LowViewWriter {
    /// Plans the copy of `dataset` into `out_dir` (created if missing; it must be empty and not
    /// inside the dataset), drawing every image's geometry.
    pub fn new(dataset: &Dataset, out_dir: &Path, options: LowViewOptions) -> Result<Self, LowViewError> {
        options.config.validate()?;
        if options.layout == DatasetFormat::Yolo && dataset.samples.iter().all(|s| s.boxes.is_none()) {
            return Err(LowViewError::NoBoxes { root: dataset.root.clone(), format: dataset.format });
        }
        let dataset_root = dataset_dir(dataset);
        if let (Some(out), Ok(root)) = (resolve(out_dir), dataset_root.canonicalize())
            && out.starts_with(&root)
        {
            return Err(LowViewError::OutInsideDataset { out: out_dir.to_path_buf(), dataset: dataset_root });
        }
        std::fs::create_dir_all(out_dir).map_err(write_err(out_dir))?;
        if std::fs::read_dir(out_dir).map_err(write_err(out_dir))?.next().is_some() {
            return Err(LowViewError::OutNotEmpty(out_dir.to_path_buf()));
        }
        let mut taken: HashMap<String, String> = HashMap::new();
        let mut planned = Vec::with_capacity(dataset.samples.len());
        for sample in &dataset.samples {
            let inner = inner_path(sample, dataset.format);
            let first = output_paths(sample, &inner, options.layout, false);
            let image = if !taken.contains_key(&first.0) {
                Ok(first)
            } else {
                let second = output_paths(sample, &inner, options.layout, true);
                if taken.contains_key(&second.0) {
                    let other = taken[&first.0].clone();
                    Err((first.0, other))
                } else {
                    Ok(second)
                }
            };
            if let Ok((img, _)) = &image {
                taken.insert(img.clone(), sample.name.clone());
            }
            let geometry = options.config.draw(options.seed, &sample.name)?;
            planned.push(Planned { sample: sample.clone(), image, geometry });
        }
        Ok(Self {
            out_dir: out_dir.to_path_buf(),
            options,
            dataset_root,
            input_format: dataset.format,
            fall_classes: dataset.classes.fall_classes.clone(),
            planned,
        })
    }

    /// The number of images planned.
    pub fn len(&self) -> usize {
        self.planned.len()
    }

    /// Whether there is nothing to write.
    pub fn is_empty(&self) -> bool {
        self.planned.is_empty()
    }

    /// Loads, re-renders and writes image `index` (and its label file).
    ///
    /// # Panics
    /// If `index >= self.len()`.
    pub fn write_image(&self, index: usize) -> Result<LowViewRecord, LowViewError> {
        let plan = &self.planned[index];
        let sample = &plan.sample;
        let (image_rel, label_rel) =
            plan.image.clone().map_err(|(output, other)| LowViewError::NameClash { image: sample.name.clone(), output, other })?;
        let too_large = |width: u32, height: u32| u64::from(width) * u64::from(height) > MAX_LOW_VIEW_PIXELS;
        // Read once (bounded, regular files only), the size checked on the header before decoding.
        let path = &sample.path;
        let bytes = omobot_vision::read_image_file(path)?;
        if let Ok((width, height)) = image::ImageReader::new(std::io::Cursor::new(bytes.as_slice()))
            .with_guessed_format()
            .map_err(image::ImageError::from)
            .and_then(|r| r.into_dimensions())
            && too_large(width, height)
        {
            return Err(LowViewError::TooLarge { path: sample.path.clone(), width, height });
        }
        let photo = omobot_vision::decode_rgb(&bytes).map_err(|source| VisionError::ImageDecode { path: path.clone(), source })?;
        let (width, height) = photo.dimensions();
        if too_large(width, height) {
            return Err(LowViewError::TooLarge { path: sample.path.clone(), width, height });
        }
        let camera = self.options.intrinsics.camera_for(width, height).map_err(|source| LowViewError::Camera { width, height, source })?;
        let rendered = render_low_view(&photo, &camera, &plan.geometry)?;
        let mapped: Option<Vec<LabelledBox>> = sample.boxes.as_ref().map(|boxes| {
            boxes
                .iter()
                .filter_map(|b| match map_box(b, &camera, &plan.geometry, &self.options.config) {
                    BoxOutcome::Kept(m) => Some(m),
                    BoxOutcome::OffPlane | BoxOutcome::OutOfFrame { .. } => None,
                })
                .collect()
        });
        let image_path = self.out_dir.join(&image_rel);
        write_jpeg(&rendered, &image_path)?;
        if let (Some(rel), Some(boxes)) = (&label_rel, &mapped) {
            let path = self.out_dir.join(rel);
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir).map_err(write_err(dir))?;
            }
            std::fs::write(&path, boxes.iter().map(yolo_line).collect::<String>()).map_err(write_err(&path))?;
        }
        let count_fall = |b: &[LabelledBox]| b.iter().filter(|b| self.fall_classes.contains(&b.class_id)).count();
        Ok(LowViewRecord {
            source: sample.name.clone(),
            image: image_rel,
            label_file: label_rel.filter(|_| mapped.is_some()),
            fallen: sample.fallen,
            group: sample.group.clone(),
            geometry: plan.geometry,
            hfov_rad: camera.hfov_rad(),
            width,
            height,
            boxes_in: sample.boxes.as_ref().map(Vec::len),
            boxes_out: mapped.as_ref().map(Vec::len),
            fall_boxes_in: sample.boxes.as_deref().map(count_fall),
            fall_boxes_out: mapped.as_deref().map(count_fall),
        })
    }

    /// Writes the manifest of the layout, `params.csv` and `README.md` for the images that were
    /// written (`results` in image order, as [`LowViewWriter::write_image`] returned them).
    pub fn finish(&self, results: &[Result<LowViewRecord, LowViewError>]) -> Result<LowViewSummary, LowViewError> {
        let records: Vec<&LowViewRecord> = results.iter().filter_map(|r| r.as_ref().ok()).collect();
        let label = |fallen: bool| if fallen { "fall" } else { "not-fall" }.to_string();
        let opt = |v: Option<usize>| v.map(|v| v.to_string()).unwrap_or_default();
        // The YOLO layout's `image_labels.csv` and the CSV layout's manifest differ only in names.
        let manifest = match self.options.layout {
            DatasetFormat::Yolo => Some(("image_labels.csv", "source_group")),
            DatasetFormat::Csv => Some(("manifest.csv", "group")),
            DatasetFormat::Folders => None,
        };
        if let Some((file, group_column)) = manifest {
            let header = ["image", "label", group_column, "label_file"].map(String::from);
            let rows: Vec<Vec<String>> = records
                .iter()
                .map(|r| {
                    vec![r.image.clone(), label(r.fallen), r.group.clone().unwrap_or_default(), r.label_file.clone().unwrap_or_default()]
                })
                .collect();
            write_csv(&self.out_dir.join(file), &header, &rows)?;
        }
        let header = [
            "image",
            "camera_height_m",
            "aim_height_m",
            "plane_distance_m",
            "pitch_rad",
            "hfov_rad",
            "boxes_in",
            "boxes_out",
            "fall_boxes_in",
            "fall_boxes_out",
            "source",
            "label",
            "group",
            "width",
            "height",
        ]
        .map(String::from);
        let rows: Vec<Vec<String>> = records
            .iter()
            .map(|r| {
                let g = &r.geometry;
                vec![
                    r.image.clone(),
                    g.camera_height_m.to_string(),
                    g.aim_height_m.to_string(),
                    g.plane_distance_m.to_string(),
                    g.pitch_rad().to_string(),
                    r.hfov_rad.to_string(),
                    opt(r.boxes_in),
                    opt(r.boxes_out),
                    opt(r.fall_boxes_in),
                    opt(r.fall_boxes_out),
                    r.source.clone(),
                    label(r.fallen),
                    r.group.clone().unwrap_or_default(),
                    r.width.to_string(),
                    r.height.to_string(),
                ]
            })
            .collect();
        write_csv(&self.out_dir.join("params.csv"), &header, &rows)?;
        let summary = LowViewSummary {
            images_written: records.len(),
            images_failed: results.len() - records.len(),
            boxes_in: records.iter().filter_map(|r| r.boxes_in).sum(),
            boxes_out: records.iter().filter_map(|r| r.boxes_out).sum(),
            images_losing_all_boxes: records.iter().filter(|r| r.boxes_in.unwrap_or(0) > 0 && r.boxes_out == Some(0)).count(),
            fall_images_losing_all_fall_boxes: records
                .iter()
                .filter(|r| r.fallen && r.fall_boxes_in.unwrap_or(0) > 0 && r.fall_boxes_out == Some(0))
                .count(),
        };
        let readme = self.out_dir.join("README.md");
        std::fs::write(&readme, self.readme(&summary)).map_err(write_err(&readme))?;
        Ok(summary)
    }

    fn readme(&self, s: &LowViewSummary) -> String {
        let c = &self.options.config;
        let intrinsics = match &self.options.intrinsics {
            LowViewIntrinsics::Hfov { hfov_rad } => {
                format!(
                    "horizontal field of view {:.2}° ({hfov_rad} rad), square pixels, principal point at the centre",
                    hfov_rad.to_degrees()
                )
            }
            LowViewIntrinsics::Calibration(cam) => format!(
                "a calibration (fx {}, fy {}, cx {}, cy {} at {}x{} px) rescaled to each image's size; lens distortion not applied",
                cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height
            ),
        };
        let layout = format!("{:?}", self.options.layout).to_lowercase();
        let input = format!("{:?}", self.input_format).to_lowercase();
        format!(
            "# Synthetic low-viewpoint copy\n\n\
             **These images are synthetic.** Each is a photo of `{root}` ({input} layout) re-rendered by `omobot low-view` as if \
             seen by the robot's level camera {robot} m above the floor. The photo is taken to come from a camera at human height, \
             pitched down at a point of a vertical person plane, and is warped through that plane. Seed {seed}; per image \
             (drawn from a ChaCha8 stream keyed by the seed and the image's name, see `params.csv`): camera height \
             {h0}–{h1} m, aim height {a0}–{a1} m, plane distance {d0}–{d1} m, pitch = atan2(height − aim, distance). \
             Intrinsics (both cameras): {intrinsics}.\n\n\
             Layout: {layout}. Labels (fall / not-fall) and groups are the input's. Grey (114, as Ultralytics' letterbox pads) is \
             where the robot would see beyond the photo. JPEG quality {q}.\n\n\
             ## What these views miss\n\n\
             A plane warp moves every pixel as if the whole scene lay on the person plane. A real camera 0.15 m above the floor \
             sees the floor at a grazing angle, furniture and the person's own limbs occluding each other, the body's depth (a \
             lying person is not a vertical plane) and room the photo never showed. None of that is here: use these copies to \
             test the viewpoint's perspective and framing, not as robot images.\n\n\
             ## Counts\n\n\
             - images written: {written}, failed: {failed}\n\
             - boxes in: {bin}, kept: {bout} (a mapped box is dropped when under {frac:.0}% of its area, or under {side} px \
               a side, is inside the robot's frame, or its outline misses the plane)\n\
             - images that lost all their boxes: {lost}\n\
             - fall images that lost all their fall-class boxes (their label is still `fall`): {lost_fall}\n",
            root = self.dataset_root.display(),
            robot = c.robot_camera_height_m,
            seed = self.options.seed,
            h0 = c.camera_height_m.0,
            h1 = c.camera_height_m.1,
            a0 = c.aim_height_m.0,
            a1 = c.aim_height_m.1,
            d0 = c.plane_distance_m.0,
            d1 = c.plane_distance_m.1,
            q = LOW_VIEW_JPEG_QUALITY,
            written = s.images_written,
            failed = s.images_failed,
            bin = s.boxes_in,
            bout = s.boxes_out,
            frac = 100.0 * c.min_visible_fraction,
            side = c.min_box_side_px,
            lost = s.images_losing_all_boxes,
            lost_fall = s.fall_images_losing_all_fall_boxes,
        )
    }
}

fn write_jpeg(image: &RgbImage, path: &Path) -> Result<(), LowViewError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(write_err(dir))?;
    }
    let file = std::fs::File::create(path).map_err(write_err(path))?;
    let mut writer = BufWriter::new(file);
    image
        .write_with_encoder(JpegEncoder::new_with_quality(&mut writer, LOW_VIEW_JPEG_QUALITY))
        .map_err(|source| LowViewError::Encode { path: path.to_path_buf(), source })?;
    std::io::Write::flush(&mut writer).map_err(write_err(path))
}

/// Writes the whole copy on `workers` threads (0 = every core; the output does not depend on the
/// count), reporting one `progress` step per image: the summary and each image's result, in
/// image order. One bad image does not stop the run.
pub fn write_low_view_dataset(
    dataset: &Dataset,
    out_dir: &Path,
    options: LowViewOptions,
    workers: usize,
    progress: &dyn Progress,
) -> Result<(LowViewSummary, Vec<Result<LowViewRecord, LowViewError>>), LowViewError> {
    let writer = LowViewWriter::new(dataset, out_dir, options)?;
    let workers = worker_count::<Infallible>(workers)?;
    progress.begin("low-view", writer.len());
    let results = parallel_map(writer.len(), workers, progress, || Ok::<(), Infallible>(()), |(), i| writer.write_image(i));
    progress.end();
    let results = results?;
    let summary = writer.finish(&results)?;
    Ok((summary, results))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(name: &str, group: Option<&str>, boxes: bool) -> Sample {
        Sample { path: name.into(), name: name.into(), fallen: true, group: group.map(String::from), boxes: boxes.then(Vec::new) }
    }

    #[test]
    fn folder_names_are_escaped_injectively() {
        assert_eq!(escape_folder_name("seq0"), "seq0");
        assert_eq!(escape_folder_name("single:4.jpg"), "single%3A4.jpg");
        assert_eq!(escape_folder_name("a/b"), "a%2Fb");
        assert_ne!(escape_folder_name("a%3Ab"), escape_folder_name("a:b"));
        assert_eq!(escape_folder_name(".."), "%2E%2E");
    }

    #[test]
    fn output_paths_follow_the_layouts_and_stay_inside() {
        let s = sample("images/train/fall001.png", Some("g:1"), true);
        let inner = inner_path(&s, DatasetFormat::Yolo);
        assert_eq!(inner, vec!["train", "fall001.png"]);
        assert_eq!(
            output_paths(&s, &inner, DatasetFormat::Yolo, false),
            ("images/train/fall001.jpg".into(), Some("labels/train/fall001.txt".into()))
        );
        assert_eq!(
            output_paths(&s, &inner, DatasetFormat::Csv, true),
            ("img/train/fall001.png.jpg".into(), Some("boxes/train/fall001.png.txt".into()))
        );
        assert_eq!(output_paths(&s, &inner, DatasetFormat::Folders, false), ("fall/g%3A1/train__fall001.jpg".into(), None));
        let f = sample("fall/seq0/x.png", Some("seq0"), false);
        assert_eq!(inner_path(&f, DatasetFormat::Folders), vec!["x.png"]);
        let evil = sample("../../etc/x.png", None, false);
        assert_eq!(inner_path(&evil, DatasetFormat::Csv), vec!["etc", "x.png"]);
    }
}
