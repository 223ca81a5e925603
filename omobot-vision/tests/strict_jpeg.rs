//! The strict JPEG decoder against real photos: every JPEG of the committed assets and of the
//! shared data (when present) decodes, to the very pixels of the lenient decoder `image` runs. A
//! photo the strict mode refused would silently leave the evaluation.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

#[path = "../../tests/common/mod.rs"]
mod common;

fn jpegs_under(dir: &Path) -> Vec<PathBuf> {
    omobot_vision::image_files(dir)
        .unwrap()
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("jpg") || e.eq_ignore_ascii_case("jpeg")))
        .collect()
}

fn check_all(paths: &[PathBuf]) {
    for path in paths {
        let bytes = std::fs::read(path).unwrap();
        let strict = omobot_vision::decode_rgb(&bytes).unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
        let lenient = image::load_from_memory(&bytes).unwrap().to_rgb8();
        assert!(strict == lenient, "{}: the strict decoder's pixels differ", path.display());
    }
}

#[test]
fn committed_photos_decode_strictly_as_before() {
    let paths = jpegs_under(&common::root().join("assets/images"));
    assert!(paths.len() >= 2);
    check_all(&paths);
}

#[test]
fn shared_data_photos_decode_strictly_as_before() {
    let Some(data) = common::data_dir() else {
        common::require(false, "the shared data (OMOBOT_DATA or ../shared/data)");
        return;
    };
    let paths = jpegs_under(&data);
    assert!(!paths.is_empty(), "no JPEG under {}", data.display());
    check_all(&paths);
}
