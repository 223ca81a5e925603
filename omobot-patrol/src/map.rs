//! Occupancy grids in ROS `map_server` form: a PGM image plus a YAML file (resolution, origin,
//! occupied/free thresholds, negate), read and written.
//!
//! Frames: the grid's cell (i, j) has i along the map's x axis and j along its y axis, cell (0, 0)
//! at `origin` (the map frame pose of the lower-left pixel's corner; its yaw is not supported
//! other than 0, as in most maps). The image's first row is the top of the map (largest y).
//! A pixel value p (0..=maxval) becomes occupancy probability (maxval − p)/maxval, or p/maxval with
//! `negate: 1`; above `occupied_thresh` the cell is occupied, below `free_thresh` free, else unknown.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The largest map image (PGM) read, bytes (64 MiB: an 8-bit map of 8000 × 8000 cells, 400 m a
/// side at 5 cm). The map YAML is bounded by [`omobot_core::MAX_CONFIG_FILE_BYTES`].
pub const MAX_MAP_IMAGE_BYTES: u64 = 64 << 20;

/// Errors from reading or writing maps.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// A file could not be written.
    #[error("{}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: std::io::Error,
    },
    /// A file could not be read: missing, not a regular file (a FIFO, `/dev/zero`) or over its
    /// bound.
    #[error("reading {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: omobot_core::FileError,
    },
    /// The YAML is malformed or has a bad value.
    #[error("map YAML {}", path.display())]
    Yaml {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        #[source]
        source: MapYamlError,
    },
    /// The PGM is malformed.
    #[error("PGM image: {0}")]
    Pgm(String),
    /// The map image does not parse.
    #[error("map image {}", path.display())]
    Image {
        /// The image file.
        path: PathBuf,
        /// What is wrong with it.
        #[source]
        source: Box<MapError>,
    },
}

/// What is wrong with a map YAML.
#[derive(Debug, thiserror::Error)]
pub enum MapYamlError {
    /// Not YAML of the `map_server` shape.
    #[error("not a map_server YAML")]
    Parse(#[from] serde_norway::Error),
    /// A value is out of range.
    #[error("{0}")]
    Invalid(String),
}

/// One cell's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Cell {
    /// Known free.
    Free,
    /// Known occupied.
    Occupied,
    /// Not observed.
    Unknown,
}

/// The `map_server` YAML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapYaml {
    /// Image file, relative to the YAML's folder (or absolute).
    pub image: String,
    /// Metres per cell.
    pub resolution: f64,
    /// [x, y, yaw] of the lower-left corner in the map frame.
    pub origin: Vec<f64>,
    /// 1 inverts the image's meaning.
    #[serde(default)]
    pub negate: u8,
    /// Occupancy probability above which a cell is occupied.
    pub occupied_thresh: f64,
    /// Occupancy probability below which a cell is free.
    pub free_thresh: f64,
}

/// A 2-D occupancy grid.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Metres per cell.
    pub resolution_m: f64,
    /// Map-frame position of cell (0, 0)'s outer corner, metres.
    pub origin_m: (f64, f64),
    /// Row-major from j = 0 (the bottom row), `width × height`.
    pub cells: Vec<Cell>,
}

/// Parses a binary (P5) or ASCII (P2) PGM: (width, height, maxval, values, top row first).
pub fn parse_pgm(bytes: &[u8]) -> Result<(usize, usize, u16, Vec<u16>), MapError> {
    let bad = |m: &str| MapError::Pgm(m.to_string());
    let mut pos = 0usize;
    let mut token = |bytes: &[u8]| -> Option<String> {
        loop {
            while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
                pos += 1;
            }
            if pos < bytes.len() && bytes[pos] == b'#' {
                while pos < bytes.len() && bytes[pos] != b'\n' {
                    pos += 1;
                }
                continue;
            }
            break;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        (pos > start).then(|| String::from_utf8_lossy(&bytes[start..pos]).into_owned())
    };
    let magic = token(bytes).ok_or_else(|| bad("empty file"))?;
    if magic != "P5" && magic != "P2" {
        return Err(bad("not a PGM (expected P5 or P2)"));
    }
    let mut num = |what: &str| -> Result<usize, MapError> {
        token(bytes).and_then(|t| t.parse::<usize>().ok()).ok_or_else(|| MapError::Pgm(format!("bad {what}")))
    };
    let (w, h, maxval) = (num("width")?, num("height")?, num("maxval")?);
    if w == 0 || h == 0 || w > 20_000 || h > 20_000 || maxval == 0 || maxval > 65535 {
        return Err(bad("width, height or maxval out of range"));
    }
    let n = w * h;
    let values: Vec<u16> = if magic == "P5" {
        pos += 1; // the single whitespace after maxval
        let bpp = if maxval > 255 { 2 } else { 1 };
        let data = bytes.get(pos..pos + n * bpp).ok_or_else(|| bad("pixel data is truncated"))?;
        if bpp == 1 {
            data.iter().map(|&b| u16::from(b)).collect()
        } else {
            data.chunks_exact(2).map(|c| u16::from_be_bytes([c[0], c[1]])).collect()
        }
    } else {
        (0..n).map(|_| num("pixel").map(|v| v.min(65535) as u16)).collect::<Result<_, _>>()?
    };
    if values.iter().any(|&v| usize::from(v) > maxval) {
        return Err(bad("a pixel exceeds maxval"));
    }
    Ok((w, h, maxval as u16, values))
}

impl OccupancyGrid {
    /// An all-free grid.
    pub fn new(width: usize, height: usize, resolution_m: f64, origin_m: (f64, f64)) -> Self {
        Self { width, height, resolution_m, origin_m, cells: vec![Cell::Free; width * height] }
    }

    /// Builds a grid from the YAML's settings and a PGM's bytes.
    pub fn from_ros(yaml: &MapYaml, pgm: &[u8]) -> Result<Self, MapError> {
        let (w, h, maxval, values) = parse_pgm(pgm)?;
        let mut grid = Self::new(w, h, yaml.resolution, (yaml.origin[0], yaml.origin[1]));
        for (k, &v) in values.iter().enumerate() {
            let (col, row) = (k % w, k / w);
            let p = f64::from(v) / f64::from(maxval);
            let occ = if yaml.negate != 0 { p } else { 1.0 - p };
            let cell = if occ > yaml.occupied_thresh {
                Cell::Occupied
            } else if occ < yaml.free_thresh {
                Cell::Free
            } else {
                Cell::Unknown
            };
            grid.cells[(h - 1 - row) * w + col] = cell;
        }
        Ok(grid)
    }

    /// Reads a `map_server` YAML (at most [`omobot_core::MAX_CONFIG_FILE_BYTES`]) and its image
    /// (at most [`MAX_MAP_IMAGE_BYTES`]); both must be regular files. An absolute image path that
    /// does not exist (maps copied from another machine) falls back to the same file name beside
    /// the YAML.
    pub fn load(yaml_path: &Path) -> Result<Self, MapError> {
        let read = |path: &Path, source: omobot_core::FileError| MapError::Read { path: path.to_path_buf(), source };
        let text = omobot_core::read_bounded_text(yaml_path, omobot_core::MAX_CONFIG_FILE_BYTES).map_err(|e| read(yaml_path, e))?;
        let yaml = parse_map_yaml(&text).map_err(|source| MapError::Yaml { path: yaml_path.to_path_buf(), source })?;
        let dir = yaml_path.parent().unwrap_or(Path::new("."));
        let given = Path::new(&yaml.image);
        let mut image = if given.is_absolute() { given.to_path_buf() } else { dir.join(given) };
        if !image.exists()
            && let Some(name) = given.file_name()
        {
            image = dir.join(name);
        }
        let bytes = omobot_core::read_bounded(&image, MAX_MAP_IMAGE_BYTES).map_err(|e| read(&image, e))?;
        Self::from_ros(&yaml, &bytes).map_err(|e| MapError::Image { path: image, source: Box::new(e) })
    }

    /// Writes `NAME.pgm` and `NAME.yaml` into `dir` (occupied 0, free 254, unknown 205, thresholds 0.65 / 0.196).
    pub fn save(&self, dir: &Path, name: &str) -> Result<PathBuf, MapError> {
        let io = |path: &Path, source: std::io::Error| MapError::Io { path: path.to_path_buf(), source };
        let mut pgm = format!("P5\n# omobot\n{} {}\n255\n", self.width, self.height).into_bytes();
        for row in 0..self.height {
            let j = self.height - 1 - row;
            for i in 0..self.width {
                pgm.push(match self.cells[j * self.width + i] {
                    Cell::Occupied => 0,
                    Cell::Free => 254,
                    Cell::Unknown => 205,
                });
            }
        }
        let pgm_path = dir.join(format!("{name}.pgm"));
        std::fs::write(&pgm_path, pgm).map_err(|e| io(&pgm_path, e))?;
        let yaml = MapYaml {
            image: format!("{name}.pgm"),
            resolution: self.resolution_m,
            origin: vec![self.origin_m.0, self.origin_m.1, 0.0],
            negate: 0,
            occupied_thresh: 0.65,
            free_thresh: 0.196,
        };
        let text = serde_norway::to_string(&yaml)
            .map_err(|e| MapError::Yaml { path: dir.join(format!("{name}.yaml")), source: MapYamlError::Parse(e) })?;
        let yaml_path = dir.join(format!("{name}.yaml"));
        std::fs::write(&yaml_path, text).map_err(|e| io(&yaml_path, e))?;
        Ok(yaml_path)
    }

    /// The cell holding a map-frame point, if inside the grid.
    pub fn cell_of(&self, x_m: f64, y_m: f64) -> Option<(usize, usize)> {
        let i = ((x_m - self.origin_m.0) / self.resolution_m).floor();
        let j = ((y_m - self.origin_m.1) / self.resolution_m).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.width && (j as usize) < self.height).then_some((i as usize, j as usize))
    }

    /// The map-frame centre of a cell.
    pub fn centre_of(&self, i: usize, j: usize) -> (f64, f64) {
        (self.origin_m.0 + (i as f64 + 0.5) * self.resolution_m, self.origin_m.1 + (j as f64 + 0.5) * self.resolution_m)
    }

    /// The state of a cell (outside the grid: unknown).
    pub fn get(&self, i: usize, j: usize) -> Cell {
        if i < self.width && j < self.height { self.cells[j * self.width + i] } else { Cell::Unknown }
    }

    /// Sets a cell (ignored outside the grid).
    pub fn set(&mut self, i: usize, j: usize, cell: Cell) {
        if i < self.width && j < self.height {
            self.cells[j * self.width + i] = cell;
        }
    }

    /// Whether the map-frame point is in an occupied cell (outside the grid counts as occupied).
    pub fn occupied_at(&self, x_m: f64, y_m: f64) -> bool {
        self.cell_of(x_m, y_m).is_none_or(|(i, j)| self.get(i, j) == Cell::Occupied)
    }

    /// Marks every cell whose centre is within the axis-aligned rectangle as `cell`.
    pub fn fill_rect(&mut self, x0_m: f64, y0_m: f64, x1_m: f64, y1_m: f64, cell: Cell) {
        for j in 0..self.height {
            for i in 0..self.width {
                let (x, y) = self.centre_of(i, j);
                if x >= x0_m.min(x1_m) && x <= x0_m.max(x1_m) && y >= y0_m.min(y1_m) && y <= y0_m.max(y1_m) {
                    self.cells[j * self.width + i] = cell;
                }
            }
        }
    }

    /// The map's extent: (x_min, y_min, x_max, y_max), metres.
    pub fn bounds_m(&self) -> (f64, f64, f64, f64) {
        let (x0, y0) = self.origin_m;
        (x0, y0, x0 + self.width as f64 * self.resolution_m, y0 + self.height as f64 * self.resolution_m)
    }
}

/// Parses and checks a `map_server` YAML.
pub fn parse_map_yaml(text: &str) -> Result<MapYaml, MapYamlError> {
    let yaml: MapYaml = serde_norway::from_str(text)?;
    if !(yaml.resolution.is_finite() && yaml.resolution > 0.0) {
        return Err(MapYamlError::Invalid(format!("resolution {} must be positive", yaml.resolution)));
    }
    if yaml.origin.len() < 2 || yaml.origin.iter().any(|v| !v.is_finite()) {
        return Err(MapYamlError::Invalid("origin must be [x, y, yaw] with finite numbers".into()));
    }
    if !(0.0..=1.0).contains(&yaml.free_thresh) || !(0.0..=1.0).contains(&yaml.occupied_thresh) || yaml.free_thresh > yaml.occupied_thresh {
        return Err(MapYamlError::Invalid("thresholds must satisfy 0 <= free_thresh <= occupied_thresh <= 1".into()));
    }
    Ok(yaml)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn round_trip_through_ros_files() {
        let mut g = OccupancyGrid::new(7, 5, 0.1, (-0.3, 1.0));
        g.set(0, 0, Cell::Occupied);
        g.set(6, 4, Cell::Unknown);
        let dir = tempfile::tempdir().unwrap();
        let yaml = g.save(dir.path(), "m").unwrap();
        let back = OccupancyGrid::load(&yaml).unwrap();
        assert_eq!(back, g);
        // Bottom-left cell is (0, 0): the last row of the image.
        assert_eq!(back.cell_of(-0.25, 1.05), Some((0, 0)));
        assert!(back.occupied_at(-0.25, 1.05));
        assert!(back.occupied_at(-5.0, 0.0));
    }

    #[test]
    fn negate_and_thresholds() {
        let yaml = MapYaml {
            image: "x".into(),
            resolution: 1.0,
            origin: vec![0.0, 0.0, 0.0],
            negate: 0,
            occupied_thresh: 0.65,
            free_thresh: 0.196,
        };
        let g = OccupancyGrid::from_ros(&yaml, b"P2 3 1 255 0 205 254").unwrap();
        assert_eq!(g.cells, vec![Cell::Occupied, Cell::Unknown, Cell::Free]);
        let neg = MapYaml { negate: 1, ..yaml };
        let g = OccupancyGrid::from_ros(&neg, b"P2 3 1 255 0 205 254").unwrap();
        assert_eq!(g.cells, vec![Cell::Free, Cell::Occupied, Cell::Occupied]);
    }

    #[test]
    fn map_files_are_bounded_regular_files() {
        // Regression (#13): a map YAML whose `image:` was /dev/zero was read until the process
        // was killed for memory (24 GB).
        let dir = tempfile::tempdir().unwrap();
        let yaml = dir.path().join("m.yaml");
        let text = |image: &str| format!("image: {image}\nresolution: 0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n");
        std::fs::write(&yaml, text("/dev/zero")).unwrap();
        let e = OccupancyGrid::load(&yaml).unwrap_err();
        assert!(
            matches!(&e, MapError::Read { path, source: omobot_core::FileError::NotRegular { .. } } if path == Path::new("/dev/zero")),
            "{e:?}"
        );
        // A folder as the image, and an image over the bound.
        std::fs::write(&yaml, text(".")).unwrap();
        assert!(matches!(OccupancyGrid::load(&yaml), Err(MapError::Read { source: omobot_core::FileError::NotRegular { .. }, .. })));
        let big = dir.path().join("big.pgm");
        std::fs::File::create(&big).unwrap().set_len(MAX_MAP_IMAGE_BYTES + 1).unwrap();
        std::fs::write(&yaml, text("big.pgm")).unwrap();
        let e = OccupancyGrid::load(&yaml).unwrap_err();
        assert!(matches!(&e, MapError::Read { source: omobot_core::FileError::TooLarge { .. }, .. }), "{e:?}");
        assert!(std::error::Error::source(&e).unwrap().to_string().contains("64 MiB"));
        // The YAML itself: a FIFO-like special file or a folder is refused the same way.
        assert!(matches!(OccupancyGrid::load(dir.path()), Err(MapError::Read { .. })));
    }

    #[test]
    fn bad_files_are_errors() {
        assert!(parse_pgm(b"P6 1 1 255 x").is_err());
        assert!(parse_pgm(b"P5\n4 4\n255\n\x00\x00").is_err());
        assert!(parse_pgm(b"P2 2 1 255 3 300").is_err());
        assert!(parse_map_yaml("image: a.pgm\nresolution: -1\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n").is_err());
        assert!(parse_map_yaml("image: a.pgm\nresolution: 0.05\norigin: [0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n").is_err());
        assert!(parse_map_yaml("{{").is_err());
    }

    proptest! {
        #[test]
        fn pgm_parser_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            let _ = parse_pgm(&bytes);
            let mut with_header = b"P5 4 3 255\n".to_vec();
            with_header.extend(&bytes);
            let _ = parse_pgm(&with_header);
        }

        #[test]
        fn yaml_parser_never_panics(s in "\\PC{0,200}") {
            let _ = parse_map_yaml(&s);
        }
    }
}
