//! The world a simulating command (`patrol`, `soak`) runs in: the map, landmarks, people and run
//! configuration given, and the photos the simulated camera returns (a labelled dataset, a folder
//! labelled by file name, or the checkout's bus.jpg).

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;
use omobot_eval::{ClassMap, Dataset, DatasetError, label_from_file_name};
use omobot_patrol::{BackendKind, ImageBank, RunnerConfig, World, WorldFiles};

/// The world's files (`patrol`, `soak`).
#[derive(Args)]
pub struct SimWorldArgs {
    /// ROS map_server YAML of the world (default: the built-in home).
    #[arg(long)]
    map: Option<PathBuf>,
    /// Landmarks file (the robot's landmarks.json shape); needed with --map.
    #[arg(long)]
    landmarks: Option<PathBuf>,
    /// People file: [{"name", "x", "y", "state": "upright" | "fallen"}].
    #[arg(long)]
    people: Option<PathBuf>,
    /// Photos the simulated camera returns (a labelled dataset or a folder; default: assets/images).
    #[arg(long)]
    images: Option<PathBuf>,
    /// Run configuration (TOML): backend, robot and camera YAML, serial ports, alerts.
    #[arg(long)]
    config: Option<PathBuf>,
}

impl SimWorldArgs {
    /// The run configuration, the world and the simulator's photos (none on hardware without --images).
    pub fn load(&self) -> anyhow::Result<(RunnerConfig, World, ImageBank)> {
        let config = match &self.config {
            Some(p) => RunnerConfig::load(p)?,
            None => RunnerConfig::default(),
        };
        let world = WorldFiles { map: self.map.clone(), landmarks: self.landmarks.clone(), people: self.people.clone() }.load()?;
        let images = match &self.images {
            Some(dir) => image_bank(dir).with_context(|| format!("images {}", dir.display()))?,
            None if config.backend == BackendKind::Sim => default_images()?,
            None => ImageBank::default(),
        };
        Ok((config, world, images))
    }
}

/// The simulator's photos: a labelled dataset, or a plain folder labelled by file name (`fall…`
/// is fallen, anything else upright).
fn image_bank(path: &Path) -> anyhow::Result<ImageBank> {
    match Dataset::open(path, None, ClassMap::default()) {
        Ok(ds) => Ok(ImageBank::from_labelled(ds.samples.into_iter().map(|s| (s.path, s.fallen)))),
        Err(DatasetError::UnknownLayout(_)) => {
            let files = omobot_vision::image_files(path).with_context(|| format!("reading {}", path.display()))?;
            let bank = ImageBank::from_labelled(files.into_iter().map(|f| {
                let fallen = f.file_name().and_then(|n| n.to_str()).and_then(label_from_file_name) == Some(true);
                (f, fallen)
            }));
            if bank.is_empty() {
                bail!("{} has no photos (JPEG or PNG)", path.display());
            }
            Ok(bank)
        }
        Err(e) => Err(e.into()),
    }
}

/// Without --images: bus.jpg of the checkout's assets/images, found beside the models folder
/// (zidane.jpg's close-up has a box wider than tall, which the paper's rule counts as a fall, so
/// it is not an "upright" photo).
fn default_images() -> anyhow::Result<ImageBank> {
    let photo = omobot_vision::model_dirs()
        .iter()
        .filter_map(|d| d.parent().map(|p| p.join("assets/images/bus.jpg")))
        .find(|p| p.is_file())
        .context("no --images given and assets/images/bus.jpg not found; pass --images DIR")?;
    Ok(ImageBank { upright: vec![photo], fallen: Vec::new() })
}
