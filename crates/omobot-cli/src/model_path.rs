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

/// Default fall-MLP weights file name, inside a `models/` folder.
pub const DEFAULT_MLP: &str = "fall-mlp.json";

fn find_in_models(name: &str, flag: &str) -> anyhow::Result<PathBuf> {
    model_dirs()
        .into_iter()
        .map(|d| d.join(name))
        .find(|p| p.is_file())
        .ok_or_else(|| anyhow::anyhow!("models/{name} not found near the current folder or the executable; pass {flag} PATH"))
}

/// The model to use: the one given, or the first `models/yolo11n-pose-dynamic.onnx` found.
pub fn resolve_model(given: Option<&Path>) -> anyhow::Result<PathBuf> {
    match given {
        Some(p) => Ok(p.to_path_buf()),
        None => find_in_models(DEFAULT_MODEL, "--model"),
    }
}

/// The fall MLP to use: the one given, or the committed `models/fall-mlp.json`.
pub fn resolve_mlp(given: Option<&Path>) -> anyhow::Result<PathBuf> {
    match given {
        Some(p) => Ok(p.to_path_buf()),
        None => find_in_models(DEFAULT_MLP, "--mlp"),
    }
}

/// A file or folder of this checkout (e.g. `assets/images`): looked up like the models.
pub fn find_in_checkout(relative: &str) -> Option<PathBuf> {
    model_dirs().into_iter().filter_map(|d| d.parent().map(|p| p.join(relative))).find(|p| p.exists())
}
