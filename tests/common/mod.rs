//! Helpers shared by the integration tests: where the committed fixtures and the third-party data
//! live, and what to do when an optional resource (ONNX Runtime, ../shared/data) is missing.
//! Also used by the CLI's integration tests (`#[path]`).
#![allow(dead_code, clippy::print_stderr)]

use std::path::PathBuf;

/// The workspace root (the folder holding Cargo.lock above the crate being tested).
pub fn root() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    here.ancestors().find(|a| a.join("Cargo.lock").is_file()).map(PathBuf::from).unwrap_or(here)
}

/// True under CI (`CI` set), where every resource must be present.
pub fn in_ci() -> bool {
    std::env::var_os("CI").is_some_and(|v| !v.is_empty() && v != "false" && v != "0")
}

/// Third-party data folder: `OMOBOT_DATA`, else `../shared/data` beside the checkout.
pub fn data_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("OMOBOT_DATA").map(PathBuf::from).unwrap_or_else(|| root().join("../shared/data"));
    dir.is_dir().then_some(dir)
}

/// Reports a missing optional resource: a failure under CI, a note elsewhere. Returns false so
/// callers can `if !require(...) { return; }`.
pub fn require(available: bool, what: &str) -> bool {
    if !available {
        assert!(!in_ci(), "{what} is required under CI but missing");
        eprintln!("note: skipping, {what} is not available on this machine");
    }
    available
}

/// Copies a folder tree (to make a broken variant of a committed fixture).
pub fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap_or_else(|e| panic!("creating {}: {e}", to.display()));
    for e in std::fs::read_dir(from).unwrap_or_else(|e| panic!("reading {}: {e}", from.display())).flatten() {
        let target = to.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).unwrap_or_else(|e| panic!("copying to {}: {e}", target.display()));
        }
    }
}
