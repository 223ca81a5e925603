//! Finding and loading the ONNX Runtime shared library (`ort` with `load-dynamic`).
//!
//! Search order: the `ORT_DYLIB_PATH` environment variable; the `onnxruntime` Python package seen
//! by `python3` (its wheel ships `onnxruntime/capi/libonnxruntime.so.<version>`); then the usual
//! library folders and `LD_LIBRARY_PATH`.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::error::VisionError;

/// File names tried in library folders.
const LIB_NAMES: [&str; 3] = ["libonnxruntime.so", "libonnxruntime.dylib", "onnxruntime.dll"];
const LIB_DIRS: [&str; 5] =
    ["/usr/local/lib", "/usr/lib", "/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/opt/onnxruntime/lib"];

/// Looks for `libonnxruntime` in a folder: the plain name first, then versioned names
/// (`libonnxruntime.so.1.32.0`), newest last-sorted.
fn find_in_dir(dir: &Path) -> Option<PathBuf> {
    for name in LIB_NAMES {
        let p = dir.join(name);
        if p.is_file() {
            return Some(p);
        }
    }
    let mut versioned: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("libonnxruntime.so.")))
        .collect();
    versioned.sort();
    versioned.pop()
}

fn python_package_dir() -> Option<PathBuf> {
    let out = std::process::Command::new("python3")
        .args(["-c", "import os, onnxruntime; print(os.path.dirname(onnxruntime.__file__))"])
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let dir = String::from_utf8(out.stdout).ok()?;
    Some(PathBuf::from(dir.trim()).join("capi"))
}

/// Finds an ONNX Runtime library, or says where it looked.
pub fn find_onnxruntime() -> Result<PathBuf, VisionError> {
    let mut searched = Vec::new();
    if let Some(p) = std::env::var_os("ORT_DYLIB_PATH") {
        let p = PathBuf::from(p);
        if p.is_file() {
            return Ok(p);
        }
        searched.push(format!("ORT_DYLIB_PATH={} (not a file)", p.display()));
    } else {
        searched.push("ORT_DYLIB_PATH (unset)".into());
    }
    match python_package_dir() {
        Some(dir) => {
            if let Some(p) = find_in_dir(&dir) {
                return Ok(p);
            }
            searched.push(dir.display().to_string());
        }
        None => searched.push("python3 -c 'import onnxruntime' (no such package)".into()),
    }
    let mut dirs: Vec<PathBuf> = std::env::var_os("LD_LIBRARY_PATH").map(|v| std::env::split_paths(&v).collect()).unwrap_or_default();
    dirs.extend(LIB_DIRS.iter().map(PathBuf::from));
    for dir in dirs {
        if let Some(p) = find_in_dir(&dir) {
            return Ok(p);
        }
        searched.push(dir.display().to_string());
    }
    Err(VisionError::RuntimeNotFound { searched: searched.join(", ") })
}

enum Failure {
    NotFound(String),
    Load(PathBuf, crate::error::Cause),
}

static ENVIRONMENT: OnceLock<Result<(PathBuf, ort::environment::Environment), Failure>> = OnceLock::new();

/// The process-wide ONNX Runtime environment, loading the library on first use. ONNX Runtime can
/// be loaded only once per process, so later calls return the same environment (or failure).
pub fn environment() -> Result<&'static ort::environment::Environment, VisionError> {
    let entry = ENVIRONMENT.get_or_init(|| {
        let path = match find_onnxruntime() {
            Ok(p) => p,
            Err(VisionError::RuntimeNotFound { searched }) => return Err(Failure::NotFound(searched)),
            Err(e) => return Err(Failure::NotFound(e.to_string())),
        };
        let builder = match ort::init_from(&path) {
            Ok(b) => b,
            Err(e) => return Err(Failure::Load(path, std::sync::Arc::new(e))),
        };
        match builder.with_name("omobot").build() {
            Ok(env) => Ok((path, env)),
            Err(e) => Err(Failure::Load(path, std::sync::Arc::new(e))),
        }
    });
    match entry {
        Ok((_, env)) => Ok(env),
        Err(Failure::NotFound(searched)) => Err(VisionError::RuntimeNotFound { searched: searched.clone() }),
        Err(Failure::Load(path, cause)) => Err(VisionError::RuntimeLoad { path: path.clone(), source: cause.clone() }),
    }
}

/// Path of the loaded ONNX Runtime library, once [`environment`] succeeded.
pub fn loaded_library() -> Option<&'static Path> {
    match ENVIRONMENT.get() {
        Some(Ok((p, _))) => Some(p.as_path()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_versioned_library_names() {
        let dir = std::env::temp_dir().join(format!("omobot-ort-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert!(find_in_dir(&dir).is_none());
        std::fs::write(dir.join("libonnxruntime.so.1.32.0"), b"").unwrap();
        assert_eq!(find_in_dir(&dir).unwrap().file_name().unwrap(), "libonnxruntime.so.1.32.0");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
