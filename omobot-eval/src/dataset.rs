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

use std::collections::{HashMap, HashSet};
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
    /// A manifest could not be read (missing, not a regular file, over [`MAX_MANIFEST_BYTES`],
    /// not UTF-8).
    #[error("cannot read dataset manifest {}", path.display())]
    Read {
        /// The manifest.
        path: PathBuf,
        /// Why.
        #[source]
        source: omobot_core::FileError,
    },
}

/// The largest CSV manifest (`image_labels.csv`, `labels.csv`, a `.csv` dataset) read, bytes (64 MiB).
pub const MAX_MANIFEST_BYTES: u64 = 64 << 20;

/// The largest YOLO label file read, bytes (1 MiB: some 25 000 boxes).
pub const MAX_LABEL_FILE_BYTES: u64 = 1 << 20;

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

    /// Whether a class id is one of the named classes (or a fall class).
    ///
    /// ```
    /// use omobot_eval::ClassMap;
    /// let classes = ClassMap::default(); // 0 fall, 1 walking, 2 sitting
    /// assert!(classes.is_known(2) && !classes.is_known(7));
    /// ```
    pub fn is_known(&self, class_id: u32) -> bool {
        usize::try_from(class_id).is_ok_and(|i| i < self.names.len()) || self.is_fall(class_id)
    }

    /// The names by id, for messages: `0 fall, 1 walking, 2 sitting`.
    fn describe(&self) -> String {
        self.names.iter().enumerate().map(|(i, n)| format!("{i} {n}")).collect::<Vec<_>>().join(", ")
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
        let text = omobot_core::read_bounded(path, MAX_MANIFEST_BYTES)
            .map_err(|source| DatasetError::Read { path: path.to_path_buf(), source })?;
        let mut reader = csv::ReaderBuilder::new().flexible(true).from_reader(text.as_slice());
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

/// Reads a YOLO label file (at most [`MAX_LABEL_FILE_BYTES`]); its bad lines, boxes of classes
/// outside `classes`, or its absence, become problems (such boxes are left out).
fn read_boxes(path: &Path, classes: &ClassMap, problems: &mut Vec<DatasetProblem>) -> Option<Vec<LabelledBox>> {
    match omobot_core::read_bounded_text(path, MAX_LABEL_FILE_BYTES) {
        Ok(text) => {
            let place = path.display().to_string();
            let (b, p) = parse_yolo_labels(&text, &place);
            problems.extend(p);
            let (known, unknown): (Vec<LabelledBox>, Vec<LabelledBox>) = b.into_iter().partition(|b| classes.is_known(b.class_id));
            for b in unknown {
                problems.push(DatasetProblem {
                    place: place.clone(),
                    message: format!("box of class {} is outside the named classes ({}); left out", b.class_id, classes.describe()),
                });
            }
            Some(known)
        }
        Err(e) => {
            problems.push(DatasetProblem {
                place: path.display().to_string(),
                message: format!("cannot read label file: {}", crate::evaluate::error_chain(&e)),
            });
            None
        }
    }
}

/// One manifest row's label for an image, with its line, for finding conflicting rows.
struct ManifestLabel {
    line: usize,
    fallen: Option<bool>,
}

/// Keeps the first row of each image; a later row of the same image with another label makes the
/// image's label a conflict (`None` in the result, and a problem), a later row with the same label
/// is a duplicate (a problem; it is not counted twice).
fn first_rows_without_conflicts<K: std::hash::Hash + Eq>(
    rows: impl IntoIterator<Item = (K, ManifestLabel)>,
    csv_path: &Path,
    problems: &mut Vec<DatasetProblem>,
) -> HashMap<K, Option<usize>> {
    let mut first: HashMap<K, ManifestLabel> = HashMap::new();
    let mut conflicted: HashSet<K> = HashSet::new();
    for (key, row) in rows {
        let place = format!("{}:{}", csv_path.display(), row.line);
        match first.get(&key) {
            None => {
                first.insert(key, row);
            }
            Some(earlier) if earlier.fallen == row.fallen => {
                problems
                    .push(DatasetProblem { place, message: format!("duplicate of line {} (same image and label); ignored", earlier.line) });
            }
            Some(earlier) => {
                let word = |f: Option<bool>| match f {
                    Some(true) => "fall",
                    Some(false) => "not-fall",
                    None => "no label",
                };
                problems.push(DatasetProblem {
                    place,
                    message: format!(
                        "conflicts with line {}: the same image labelled {} there and {} here; the image is left out",
                        earlier.line,
                        word(earlier.fallen),
                        word(row.fallen)
                    ),
                });
                conflicted.insert(key);
            }
        }
    }
    first
        .into_iter()
        .map(|(k, row)| {
            let line = (!conflicted.contains(&k)).then_some(row.line);
            (k, line)
        })
        .collect()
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
    // Images whose rows disagree on the label: left out of the dataset.
    let mut conflicting: Vec<String> = Vec::new();
    let csv_path = [root, yroot.as_path()].iter().flat_map(|d| ["image_labels.csv", "labels.csv"].map(|n| d.join(n))).find(|p| p.is_file());
    if let Some(csv_path) = &csv_path {
        let table = CsvTable::read(csv_path, &mut problems)?;
        let cols = csv_columns(&table, csv_path)?;
        let base = csv_path.parent().unwrap_or(root);
        let mut parsed: Vec<(String, usize, Option<bool>, Option<String>)> = Vec::new();
        for (line, row) in &table.rows {
            let Some(image) = row.get(cols.image) else {
                problems.push(DatasetProblem { place: format!("{}:{line}", csv_path.display()), message: "row has no image field".into() });
                continue;
            };
            let label = row.get(cols.label).and_then(|l| parse_label(l));
            let group = cols.group.and_then(|g| row.get(g)).filter(|g| !g.trim().is_empty()).cloned();
            parsed.push((relative_name(&base.join(image), &yroot), *line, label, group));
        }
        let kept = first_rows_without_conflicts(
            parsed.iter().map(|(key, line, fallen, _)| (key.clone(), ManifestLabel { line: *line, fallen: *fallen })),
            csv_path,
            &mut problems,
        );
        for (key, line, label, group) in parsed {
            match kept.get(&key) {
                Some(Some(first)) if *first == line => {
                    csv_rows.insert(key, (label, group));
                }
                Some(None) if !conflicting.contains(&key) => conflicting.push(key),
                _ => {}
            }
        }
    }
    let images_dir = yroot.join("images");
    let mut samples = Vec::new();
    for path in images_under(&images_dir)? {
        let inner = path.strip_prefix(&images_dir).unwrap_or(&path).with_extension("txt");
        let label_path = yroot.join("labels").join(inner);
        let name = relative_name(&path, &yroot);
        if conflicting.contains(&name) {
            continue;
        }
        let boxes = read_boxes(&label_path, &classes, &mut problems);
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
    let mut labelled = Vec::new();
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
        labelled.push((*line, row, image.trim().to_string(), fallen));
    }
    let kept = first_rows_without_conflicts(
        labelled.iter().map(|(line, _, image, fallen)| (image.replace('\\', "/"), ManifestLabel { line: *line, fallen: Some(*fallen) })),
        &csv_path,
        &mut problems,
    );
    let mut samples = Vec::new();
    for (line, row, image, fallen) in labelled {
        let name = image.replace('\\', "/");
        if kept.get(&name) != Some(&Some(line)) {
            continue;
        }
        let image_path = base.join(&image);
        let boxes = cols
            .label_file
            .and_then(|c| row.get(c))
            .filter(|f| !f.trim().is_empty())
            .and_then(|f| read_boxes(&base.join(f.trim()), &classes, &mut problems));
        let group = cols.group.and_then(|g| row.get(g)).filter(|g| !g.trim().is_empty()).cloned();
        samples.push(Sample { name, path: image_path, fallen, group, boxes });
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

    fn touch(path: &Path, text: &str) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }

    #[test]
    fn unknown_class_ids_are_reported_not_counted() {
        // Regression (#13): a box of class 7 (no such class) was counted like any other.
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        touch(&root.join("images/a.png"), "");
        touch(&root.join("labels/a.txt"), "7 0.5 0.5 0.2 0.4\n1 0.5 0.5 0.2 0.4\n");
        let ds = Dataset::open(root, Some(DatasetFormat::Yolo), ClassMap::default()).unwrap();
        assert_eq!(ds.samples[0].boxes.as_ref().unwrap().len(), 1, "the class-7 box is left out");
        assert_eq!(ds.problems.len(), 1, "{:?}", ds.problems);
        assert!(ds.problems[0].message.contains("class 7") && ds.problems[0].message.contains("0 fall, 1 walking, 2 sitting"));
        // A class named only as a fall class (--fall-classes 3) is known.
        let three = ClassMap { fall_classes: vec![0, 3], ..ClassMap::default() };
        assert!(three.is_known(3) && !three.is_known(4));
    }

    #[test]
    fn conflicting_manifest_rows_leave_the_image_out() {
        // Regression (#13): two rows giving one image different labels both passed (the last won).
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        for name in ["a", "b", "c"] {
            touch(&root.join(format!("images/{name}.png")), "");
            touch(&root.join(format!("labels/{name}.txt")), "");
        }
        touch(
            &root.join("image_labels.csv"),
            "image,label\nimages/a.png,fall\nimages/b.png,fall\nimages/a.png,not-fall\nimages/b.png,fall\nimages/c.png,not-fall\n",
        );
        let ds = Dataset::open(root, Some(DatasetFormat::Yolo), ClassMap::default()).unwrap();
        let names: Vec<&str> = ds.samples.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["images/b.png", "images/c.png"], "{:?}", ds.problems);
        assert!(ds.problems.iter().any(|p| p.place.ends_with("image_labels.csv:4") && p.message.contains("conflicts with line 2")));
        assert!(ds.problems.iter().any(|p| p.place.ends_with("image_labels.csv:5") && p.message.contains("duplicate of line 3")));
        // The same in a CSV dataset: a conflict leaves the image out, a duplicate is counted once.
        let csv = root.join("manifest.csv");
        touch(&csv, "image,label\nimages/a.png,fall\nimages/a.png,no\nimages/b.png,yes\nimages/b.png,fall\n");
        let ds = Dataset::open(&csv, None, ClassMap::default()).unwrap();
        assert_eq!(ds.samples.len(), 1);
        assert_eq!(ds.samples[0].name, "images/b.png");
        assert_eq!(ds.problems.len(), 2, "{:?}", ds.problems);
    }

    #[test]
    fn manifests_and_label_files_are_read_with_a_bound() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("big.csv");
        std::fs::File::create(&csv).unwrap().set_len(MAX_MANIFEST_BYTES + 1).unwrap();
        let e = Dataset::open(&csv, Some(DatasetFormat::Csv), ClassMap::default()).unwrap_err();
        assert!(matches!(&e, DatasetError::Read { source: omobot_core::FileError::TooLarge { .. }, .. }), "{e:?}");
        assert!(crate::evaluate::error_chain(&e).contains("64 MiB"), "{e}");
        let root = dir.path().join("yolo");
        touch(&root.join("images/fall1.png"), "");
        std::fs::create_dir_all(root.join("labels/fall1.txt")).unwrap();
        let ds = Dataset::open(&root, Some(DatasetFormat::Yolo), ClassMap::default()).unwrap();
        assert!(ds.problems[0].message.contains("not a regular file"), "{:?}", ds.problems);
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
