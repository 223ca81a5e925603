//! Finding the default pose model without flags.

use std::path::{Path, PathBuf};

/// Default model file name, inside a `models/` folder.
pub const DEFAULT_MODEL: &str = "yolo11n-pose-dynamic.onnx";

/// Candidate `models/` folders: the current folder and its ancestors, the executable's ancestors
/// (`target/release/omobot` → the checkout), and the source checkout this binary was built from.
fn model_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        dirs.extend(cwd.ancestors().map(|a| a.join("models")));
    }
    if let Ok(exe) = std::env::current_exe() {
        dirs.extend(exe.ancestors().skip(1).map(|a| a.join("models")));
    }
    dirs.push(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models"));
    dirs
}

/// The model to use: the one given, or the first `models/yolo11n-pose-dynamic.onnx` found.
pub fn resolve_model(given: Option<&Path>) -> anyhow::Result<PathBuf> {
    if let Some(p) = given {
        return Ok(p.to_path_buf());
    }
    for dir in model_dirs() {
        let p = dir.join(DEFAULT_MODEL);
        if p.is_file() {
            return Ok(p);
        }
    }
    anyhow::bail!("no model given and models/{DEFAULT_MODEL} not found near the current folder or the executable; pass --model PATH")
}
