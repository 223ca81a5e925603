//! Finding the model files without flags, also for an installed binary that has no source tree:
//! the path given, then an environment variable, then `models/` folders beside the executable, in
//! the current folder and its ancestors, and in the data folders of the system. When nothing is
//! found the error lists every place that was looked at.

use std::path::{Path, PathBuf};

use crate::error::VisionError;

/// File name of the default pose model inside a `models/` folder.
pub const DEFAULT_MODEL: &str = "yolo11n-pose-dynamic.onnx";

/// File name of the default fall-MLP weights inside a `models/` folder.
pub const DEFAULT_MLP: &str = "fall-mlp.json";

/// The file name of the paper's 34-20-20-2 box-keypoint MLP, trained the same way.
pub const PAPER_MLP: &str = "fall-mlp-paper.json";

/// File name of the learned view scorer inside a `models/` folder.
pub const DEFAULT_VIEW_SCORER: &str = "view-scorer.json";

/// Environment variable naming the view-scorer file.
pub const VIEW_SCORER_ENV: &str = "OMOBOT_VIEW_SCORER";

/// Environment variable naming the pose model file.
pub const MODEL_ENV: &str = "OMOBOT_MODEL";

/// Environment variable naming the fall-MLP weights file.
pub const MLP_ENV: &str = "OMOBOT_MLP";

/// Environment variable naming a folder holding both model files.
pub const MODEL_DIR_ENV: &str = "OMOBOT_MODEL_DIR";

/// The `models/` folders searched, in order: `$OMOBOT_MODEL_DIR`; beside the executable
/// (`bin/models`, `bin/../share/omobot/models`) and in its ancestors (so `target/release/omobot`
/// finds the checkout's `models/`); the current folder and its ancestors; `$XDG_DATA_HOME/omobot/models`
/// (or `~/.local/share/omobot/models`), `/usr/local/share/omobot/models`, `/usr/share/omobot/models`.
pub fn model_dirs() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::env::var_os(MODEL_DIR_ENV).map(PathBuf::from).into_iter().collect();
    if let Ok(exe) = std::env::current_exe() {
        if let Some(bin) = exe.parent() {
            dirs.push(bin.join("../share/omobot/models"));
        }
        dirs.extend(exe.ancestors().skip(1).map(|a| a.join("models")));
    }
    if let Ok(cwd) = std::env::current_dir() {
        dirs.extend(cwd.ancestors().map(|a| a.join("models")));
    }
    match std::env::var_os("XDG_DATA_HOME") {
        Some(d) => dirs.push(PathBuf::from(d).join("omobot/models")),
        None => dirs.extend(std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share/omobot/models"))),
    }
    dirs.push(PathBuf::from("/usr/local/share/omobot/models"));
    dirs.push(PathBuf::from("/usr/share/omobot/models"));
    let mut seen = Vec::new();
    dirs.retain(|d| {
        let fresh = !seen.contains(d);
        seen.push(d.clone());
        fresh
    });
    dirs
}

fn locate(given: Option<&Path>, env: Option<&str>, name: &str) -> Result<PathBuf, VisionError> {
    if let Some(p) = given {
        return if p.is_file() {
            Ok(p.to_path_buf())
        } else {
            Err(VisionError::ModelNotFound { name: name.into(), searched: vec![p.into()] })
        };
    }
    let mut searched = Vec::new();
    if let Some(p) = env.and_then(std::env::var_os).map(PathBuf::from) {
        if p.is_file() {
            return Ok(p);
        }
        searched.push(p);
    }
    for dir in model_dirs() {
        let p = dir.join(name);
        if p.is_file() {
            return Ok(p);
        }
        searched.push(p);
    }
    Err(VisionError::ModelNotFound { name: name.into(), searched })
}

/// The pose model: the path given (which must exist), else `$OMOBOT_MODEL`, else the first
/// [`DEFAULT_MODEL`] in [`model_dirs`].
pub fn locate_model(given: Option<&Path>) -> Result<PathBuf, VisionError> {
    locate(given, Some(MODEL_ENV), DEFAULT_MODEL)
}

/// The fall-MLP weights: the path given (which must exist), else `$OMOBOT_MLP`, else the first
/// [`DEFAULT_MLP`] in [`model_dirs`]. (The builder falls back to the copy compiled into the
/// library, [`crate::EMBEDDED_MLP_JSON`], when none is found.)
pub fn locate_mlp(given: Option<&Path>) -> Result<PathBuf, VisionError> {
    locate(given, Some(MLP_ENV), DEFAULT_MLP)
}

/// The paper's box-keypoint MLP: `given`, else [`PAPER_MLP`] in the [`model_dirs`] (no variable).
pub fn locate_paper_mlp(given: Option<&Path>) -> Result<PathBuf, VisionError> {
    locate(given, None, PAPER_MLP)
}

/// The learned view scorer: `given`, else `$OMOBOT_VIEW_SCORER`, else the first
/// [`DEFAULT_VIEW_SCORER`] in [`model_dirs`] (the caller falls back to the compiled-in copy).
pub fn locate_view_scorer(given: Option<&Path>) -> Result<PathBuf, VisionError> {
    locate(given, Some(VIEW_SCORER_ENV), DEFAULT_VIEW_SCORER)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_given_path_is_an_error_naming_it() {
        let e = locate_model(Some(Path::new("/nonexistent/m.onnx"))).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/m.onnx"), "{e}");
    }

    #[test]
    fn not_found_lists_every_place_looked_at() {
        let e = locate(None, Some("OMOBOT_TEST_UNSET_VARIABLE"), "no-such-model-file.onnx").unwrap_err();
        let text = e.to_string();
        assert!(text.contains("/usr/share/omobot/models/no-such-model-file.onnx"), "{text}");
        assert!(text.contains("OMOBOT_MODEL"), "the error should name the variable: {text}");
    }

    #[test]
    fn the_checkout_models_are_found_from_the_test_binary() {
        // target/debug/deps/<test> has the checkout's models/ among its ancestors.
        assert!(locate_mlp(None).is_ok());
    }
}
