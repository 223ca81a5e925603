//! Labelled fall datasets in three layouts: class folders, YOLO (`images/` + `labels/`) and a CSV
//! manifest; the layout is detected from what is on disk or named by the caller.
//!
//! - **Folders**: `<root>/fall/**` and `<root>/not-fall/**` (JPEG or PNG) (also `not_fall`, `notfall`, `no-fall`).
//!   A sub-folder directly under a class folder names the sample's group (a recording sequence).
//! - **YOLO**: `<root>/images/**` with `<root>/labels/**/<stem>.txt` (`class cx cy w h`, normalised),
//!   or the same one folder down (the Kaggle set's `fall_dataset/`). The image label comes from a
//!   `image_labels.csv` / `labels.csv` beside the folders when present (its `image`, `label` or
//!   `filename_label`, and `group` or `source_group` columns), else from the file name (`fall…` /
//!   `not fallen…`, `not-fall…`, `nofall…`), else from the boxes (any box of a fall class).
//! - **CSV**: a `.csv` file with an `image` (or `path`) column, a `label` (or `filename_label`)
//!   column, and optional `group` (or `source_group`) and `label_file` (YOLO boxes) columns. Paths
//!   are relative to the CSV's folder.
//!
//! Problems (a malformed row or label line, a missing file) are collected in
//! [`Dataset::problems`] with their place; the rest of the dataset still loads.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use omobot_core::BoxXyxy;
use serde::{Deserialize, Serialize};

/// Errors that stop a dataset from loading at all.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The root does not exist or cannot be listed.
    #[error("cannot read dataset {path}: {reason}")]
    Unreadable {
        /// The path given.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// No known layout was recognised.
    #[error("{0}: not a recognised dataset (expected fall/ + not-fall/ folders, images/ + labels/ (YOLO), or a .csv manifest)")]
    UnknownLayout(PathBuf),
    /// The CSV manifest lacks a needed column.
    #[error("{path}: CSV manifest needs a `{column}` column")]
    MissingColumn {
        /// The CSV file.
        path: PathBuf,
        /// The column's name(s).
        column: &'static str,
    },
    /// The dataset has no images.
    #[error("{0}: no images found")]
    Empty(PathBuf),
}

/// The three layouts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum DatasetFormat {
    /// `fall/` and `not-fall/` folders.
    Folders,
    /// `images/` + `labels/` with YOLO boxes.
    Yolo,
    /// A CSV manifest.
    Csv,
}

/// Which YOLO box classes are falls, and the class names (the Kaggle set: 0 fall, 1 walking, 2 sitting).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClassMap {
    /// Class names by id.
    pub names: Vec<String>,
    /// Ids of the classes that mean "fallen".
    pub fall_classes: Vec<u32>,
}

impl Default for ClassMap {
    fn default() -> Self {
        Self { names: vec!["fall".into(), "walking".into(), "sitting".into()], fall_classes: vec![0] }
    }
}

impl ClassMap {
    /// Whether a class id means "fallen".
    pub fn is_fall(&self, class_id: u32) -> bool {
        self.fall_classes.contains(&class_id)
    }
}

/// One labelled person box, normalised to the image (YOLO's `cx cy w h` in 0..1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LabelledBox {
    /// YOLO class id.
    pub class_id: u32,
    /// Centre x / image width.
    pub cx: f32,
    /// Centre y / image height.
    pub cy: f32,
    /// Width / image width.
    pub w: f32,
    /// Height / image height.
    pub h: f32,
}

impl LabelledBox {
    /// The box in pixels of a `width`×`height` image.
    ///
    /// ```
    /// use omobot_eval::LabelledBox;
    /// let b = LabelledBox { class_id: 0, cx: 0.5, cy: 0.5, w: 0.5, h: 0.25 }.to_pixels(200, 100);
    /// assert_eq!((b.x1, b.y1, b.x2, b.y2), (50.0, 37.5, 150.0, 62.5));
    /// ```
    pub fn to_pixels(&self, width: u32, height: u32) -> BoxXyxy {
        let (w, h) = (width as f32, height as f32);
        BoxXyxy {
            x1: (self.cx - self.w / 2.0) * w,
            y1: (self.cy - self.h / 2.0) * h,
            x2: (self.cx + self.w / 2.0) * w,
            y2: (self.cy + self.h / 2.0) * h,
        }
    }
}

/// One image with its label.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// The image file.
    pub path: PathBuf,
    /// Its name relative to the dataset root (stable across machines; used in reports).
    pub name: String,
    /// Image-level truth: a fallen person is in the image.
    pub fallen: bool,
    /// Recording sequence or source, for leak-free splits.
    pub group: Option<String>,
    /// Labelled person boxes, when the layout has them.
    pub boxes: Option<Vec<LabelledBox>>,
}

impl Sample {
    /// The group, or the image's own name when it has none (a group of one).
    pub fn group_key(&self) -> &str {
        self.group.as_deref().unwrap_or(&self.name)
    }
}

/// Something wrong with one file or line; the dataset loaded without it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DatasetProblem {
    /// File (and `:line` when known).
    pub place: String,
    /// What is wrong.
    pub message: String,
}

/// A loaded dataset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dataset {
    /// The path it was loaded from.
    pub root: PathBuf,
    /// Its layout.
    pub format: DatasetFormat,
    /// The box classes.
    pub classes: ClassMap,
    /// The images, sorted by name.
    pub samples: Vec<Sample>,
    /// What could not be used.
    pub problems: Vec<DatasetProblem>,
}

const NOT_FALL_DIRS: [&str; 5] = ["not-fall", "not_fall", "notfall", "no-fall", "not fall"];

fn unreadable(path: &Path, e: impl std::fmt::Display) -> DatasetError {
    DatasetError::Unreadable { path: path.to_path_buf(), reason: e.to_string() }
}

/// All decodable image files under `dir`, recursively, sorted.
fn images_under(dir: &Path) -> Result<Vec<PathBuf>, DatasetError> {
    omobot_vision::image_files(dir).map_err(|e| unreadable(dir, e))
}

fn relative_name(path: &Path, root: &Path) -> String {
    path.strip_prefix(root).unwrap_or(path).to_string_lossy().replace('\\', "/")
}

/// Parses an image-level label word: `fall`, `fallen`, `1`, `true` or `not-fall`, `not fallen`,
/// `not_fall`, `nofall`, `no-fall`, `0`, `false`, `not-fallen` (case-insensitive).
///
/// ```
/// use omobot_eval::parse_label;
/// assert_eq!(parse_label("Not Fallen"), Some(false));
/// assert_eq!(parse_label("fall"), Some(true));
/// assert_eq!(parse_label("maybe"), None);
/// ```
pub fn parse_label(text: &str) -> Option<bool> {
    let t = text.trim().to_ascii_lowercase().replace(['_', '-'], " ");
    match t.as_str() {
        "fall" | "fallen" | "1" | "true" | "yes" => Some(true),
        "not fall" | "not fallen" | "nofall" | "no fall" | "0" | "false" | "no" => Some(false),
        _ => None,
    }
}

/// The label a file name implies: `not fallen…`, `not-fall…`, `nofall…` → not fallen; `fall…` → fallen.
///
/// ```
/// use omobot_eval::label_from_file_name;
/// assert_eq!(label_from_file_name("not fallen012.jpg"), Some(false));
/// assert_eq!(label_from_file_name("fall001.jpg"), Some(true));
/// assert_eq!(label_from_file_name("walk.jpg"), None);
/// ```
pub fn label_from_file_name(name: &str) -> Option<bool> {
    let n = name.to_ascii_lowercase().replace(['_', '-', ' '], "");
    if n.starts_with("notfall") || n.starts_with("nofall") {
        Some(false)
    } else if n.starts_with("fall") {
        Some(true)
    } else {
        None
    }
}

/// Parses a YOLO label file; bad lines become problems (`place` = `file:line`).
pub fn parse_yolo_labels(text: &str, place: &str) -> (Vec<LabelledBox>, Vec<DatasetProblem>) {
    let mut boxes = Vec::new();
    let mut problems = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        let parsed = (|| {
            if fields.len() < 5 {
                return Err(format!("expected `class cx cy w h`, found {} fields", fields.len()));
            }
            let class_id: u32 = fields[0].parse().map_err(|_| format!("class `{}` is not a non-negative integer", fields[0]))?;
            let mut v = [0.0f32; 4];
            for (slot, f) in v.iter_mut().zip(&fields[1..5]) {
                *slot = f.parse().map_err(|_| format!("`{f}` is not a number"))?;
                if !(slot.is_finite() && (-0.01..=1.01).contains(slot)) {
                    return Err(format!("`{f}` is not a normalised coordinate in [0, 1]"));
                }
            }
            if v[2] <= 0.0 || v[3] <= 0.0 {
                return Err("box has no area".into());
            }
            Ok(LabelledBox { class_id, cx: v[0], cy: v[1], w: v[2], h: v[3] })
        })();
        match parsed {
            Ok(b) => boxes.push(b),
            Err(message) => problems.push(DatasetProblem { place: format!("{place}:{}", i + 1), message }),
        }
    }
    (boxes, problems)
}

/// A CSV's rows keyed by column name.
struct CsvTable {
    headers: Vec<String>,
    rows: Vec<(usize, Vec<String>)>,
}

impl CsvTable {
    fn read(path: &Path, problems: &mut Vec<DatasetProblem>) -> Result<Self, DatasetError> {
        let mut reader = csv::ReaderBuilder::new().flexible(true).from_path(path).map_err(|e| unreadable(path, e))?;
        let headers = reader.headers().map_err(|e| unreadable(path, e))?.iter().map(|h| h.trim().to_ascii_lowercase()).collect();
        let mut rows = Vec::new();
        for (i, rec) in reader.records().enumerate() {
            match rec {
                Ok(r) => rows.push((i + 2, r.iter().map(str::to_string).collect())),
                Err(e) => problems.push(DatasetProblem { place: format!("{}:{}", path.display(), i + 2), message: e.to_string() }),
            }
        }
        Ok(Self { headers, rows })
    }

    fn column(&self, names: &[&str]) -> Option<usize> {
        names.iter().find_map(|n| self.headers.iter().position(|h| h == n))
    }
}

struct CsvColumns {
    image: usize,
    label: usize,
    group: Option<usize>,
    label_file: Option<usize>,
}

fn csv_columns(table: &CsvTable, path: &Path) -> Result<CsvColumns, DatasetError> {
    let image =
        table.column(&["image", "path", "file"]).ok_or(DatasetError::MissingColumn { path: path.to_path_buf(), column: "image" })?;
    let label =
        table.column(&["label", "filename_label"]).ok_or(DatasetError::MissingColumn { path: path.to_path_buf(), column: "label" })?;
    Ok(CsvColumns { image, label, group: table.column(&["group", "source_group"]), label_file: table.column(&["label_file"]) })
}

impl Dataset {
    /// Loads a dataset, detecting its layout unless `format` names it.
    pub fn open(path: &Path, format: Option<DatasetFormat>, classes: ClassMap) -> Result<Self, DatasetError> {
        if !path.exists() {
            return Err(unreadable(path, "no such file or folder"));
        }
        let format = match format {
            Some(f) => f,
            None => detect_format(path).ok_or_else(|| DatasetError::UnknownLayout(path.to_path_buf()))?,
        };
        let mut ds = match format {
            DatasetFormat::Folders => load_folders(path, classes)?,
            DatasetFormat::Yolo => load_yolo(path, classes)?,
            DatasetFormat::Csv => load_csv(path, classes)?,
        };
        if ds.samples.is_empty() {
            return Err(DatasetError::Empty(path.to_path_buf()));
        }
        ds.samples.sort_by(|a, b| a.name.cmp(&b.name));
        Ok(ds)
    }

    /// Whether any sample has a group.
    pub fn has_groups(&self) -> bool {
        self.samples.iter().any(|s| s.group.is_some())
    }
}

fn not_fall_dir(root: &Path) -> Option<PathBuf> {
    NOT_FALL_DIRS.iter().map(|n| root.join(n)).find(|p| p.is_dir())
}

/// The folder holding `images/` and `labels/`: `root` itself or one of its sub-folders.
fn yolo_root(root: &Path) -> Option<PathBuf> {
    let has = |p: &Path| p.join("images").is_dir() && p.join("labels").is_dir();
    if has(root) {
        return Some(root.to_path_buf());
    }
    let mut subs: Vec<PathBuf> =
        std::fs::read_dir(root).ok()?.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_dir() && has(p)).collect();
    subs.sort();
    subs.into_iter().next()
}

/// The layout of what is at `path`, if it is one of the three.
pub fn detect_format(path: &Path) -> Option<DatasetFormat> {
    if path.is_file() {
        return path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")).then_some(DatasetFormat::Csv);
    }
    if path.join("fall").is_dir() && not_fall_dir(path).is_some() {
        return Some(DatasetFormat::Folders);
    }
    if yolo_root(path).is_some() {
        return Some(DatasetFormat::Yolo);
    }
    ["manifest.csv", "image_labels.csv", "labels.csv"].iter().any(|n| path.join(n).is_file()).then_some(DatasetFormat::Csv)
}

/// Reads a YOLO label file; its bad lines, or its absence, become problems.
fn read_boxes(path: &Path, problems: &mut Vec<DatasetProblem>) -> Option<Vec<LabelledBox>> {
    match std::fs::read_to_string(path) {
        Ok(text) => {
            let (b, p) = parse_yolo_labels(&text, &path.display().to_string());
            problems.extend(p);
            Some(b)
        }
        Err(e) => {
            problems.push(DatasetProblem { place: path.display().to_string(), message: format!("cannot read label file: {e}") });
            None
        }
    }
}

fn load_folders(root: &Path, classes: ClassMap) -> Result<Dataset, DatasetError> {
    let mut samples = Vec::new();
    let not_fall = not_fall_dir(root).ok_or_else(|| DatasetError::UnknownLayout(root.to_path_buf()))?;
    for (dir, fallen) in [(root.join("fall"), true), (not_fall, false)] {
        for path in images_under(&dir)? {
            let inner = path.strip_prefix(&dir).unwrap_or(&path);
            let group = (inner.components().count() > 1)
                .then(|| inner.components().next().map(|c| c.as_os_str().to_string_lossy().into_owned()))
                .flatten();
            samples.push(Sample { name: relative_name(&path, root), path, fallen, group, boxes: None });
        }
    }
    Ok(Dataset { root: root.to_path_buf(), format: DatasetFormat::Folders, classes, samples, problems: Vec::new() })
}

fn load_yolo(root: &Path, classes: ClassMap) -> Result<Dataset, DatasetError> {
    let yroot = yolo_root(root).ok_or_else(|| DatasetError::UnknownLayout(root.to_path_buf()))?;
    let mut problems = Vec::new();
    // Optional labels CSV beside the folders (or at the root given).
    let mut csv_rows: HashMap<String, (Option<bool>, Option<String>)> = HashMap::new();
    let csv_path = [root, yroot.as_path()].iter().flat_map(|d| ["image_labels.csv", "labels.csv"].map(|n| d.join(n))).find(|p| p.is_file());
    if let Some(csv_path) = &csv_path {
        let table = CsvTable::read(csv_path, &mut problems)?;
        let cols = csv_columns(&table, csv_path)?;
        let base = csv_path.parent().unwrap_or(root);
        for (line, row) in &table.rows {
            let Some(image) = row.get(cols.image) else {
                problems.push(DatasetProblem { place: format!("{}:{line}", csv_path.display()), message: "row has no image field".into() });
                continue;
            };
            let label = row.get(cols.label).and_then(|l| parse_label(l));
            let group = cols.group.and_then(|g| row.get(g)).filter(|g| !g.trim().is_empty()).cloned();
            let key = relative_name(&base.join(image), &yroot);
            csv_rows.insert(key, (label, group));
        }
    }
    let images_dir = yroot.join("images");
    let mut samples = Vec::new();
    for path in images_under(&images_dir)? {
        let inner = path.strip_prefix(&images_dir).unwrap_or(&path).with_extension("txt");
        let label_path = yroot.join("labels").join(inner);
        let boxes = read_boxes(&label_path, &mut problems);
        let name = relative_name(&path, &yroot);
        let (csv_label, group) = csv_rows.get(&name).cloned().unwrap_or((None, None));
        let file_name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let fallen = csv_label
            .or_else(|| label_from_file_name(&file_name))
            .or_else(|| boxes.as_ref().map(|b| b.iter().any(|b| classes.is_fall(b.class_id))));
        let Some(fallen) = fallen else {
            problems
                .push(DatasetProblem { place: path.display().to_string(), message: "no label (no CSV row, file name or boxes)".into() });
            continue;
        };
        samples.push(Sample { path, name, fallen, group, boxes });
    }
    Ok(Dataset { root: root.to_path_buf(), format: DatasetFormat::Yolo, classes, samples, problems })
}

fn load_csv(path: &Path, classes: ClassMap) -> Result<Dataset, DatasetError> {
    let csv_path = if path.is_dir() {
        ["manifest.csv", "image_labels.csv", "labels.csv"]
            .iter()
            .map(|n| path.join(n))
            .find(|p| p.is_file())
            .ok_or_else(|| DatasetError::UnknownLayout(path.to_path_buf()))?
    } else {
        path.to_path_buf()
    };
    let base = csv_path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut problems = Vec::new();
    let table = CsvTable::read(&csv_path, &mut problems)?;
    let cols = csv_columns(&table, &csv_path)?;
    let mut samples = Vec::new();
    for (line, row) in &table.rows {
        let place = format!("{}:{line}", csv_path.display());
        let (Some(image), Some(label)) = (row.get(cols.image), row.get(cols.label)) else {
            problems.push(DatasetProblem { place, message: "row is missing the image or label field".into() });
            continue;
        };
        let Some(fallen) = parse_label(label) else {
            problems.push(DatasetProblem { place, message: format!("label `{label}` is not fall / not-fall") });
            continue;
        };
        let image_path = base.join(image.trim());
        let boxes = cols
            .label_file
            .and_then(|c| row.get(c))
            .filter(|f| !f.trim().is_empty())
            .and_then(|f| read_boxes(&base.join(f.trim()), &mut problems));
        let group = cols.group.and_then(|g| row.get(g)).filter(|g| !g.trim().is_empty()).cloned();
        samples.push(Sample { name: image.trim().replace('\\', "/"), path: image_path, fallen, group, boxes });
    }
    Ok(Dataset { root: csv_path, format: DatasetFormat::Csv, classes, samples, problems })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn yolo_lines_are_checked() {
        let (b, p) =
            parse_yolo_labels("0 0.5 0.5 0.2 0.4\n1 0.5\nx 0.1 0.1 0.1 0.1\n2 NaN 0.5 0.1 0.1\n\n1 0.1 0.2 0.3 0.4 0.99\n", "f.txt");
        assert_eq!(b.len(), 2);
        assert_eq!(p.len(), 3);
        assert_eq!(p[0].place, "f.txt:2");
    }

    proptest! {
        #[test]
        fn yolo_parser_never_panics(s in "\\PC{0,200}") {
            let (b, p) = parse_yolo_labels(&s, "x");
            prop_assert!(b.len() + p.len() <= s.lines().count());
        }

        #[test]
        fn label_parsers_never_panic(s in "\\PC{0,40}") {
            let _ = parse_label(&s);
            let _ = label_from_file_name(&s);
        }
    }
}
