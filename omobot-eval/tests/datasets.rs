//! The three dataset layouts on the committed examples of `datasets/examples/` (made by
//! `examples/make_dataset_examples.rs`), broken files and rows that are reported while the rest
//! loads, and the Kaggle set's known quirks when the shared data is present.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use omobot_eval::{ClassMap, Dataset, DatasetError, DatasetFormat, GroupSplit, Part, detect_format};
use proptest::prelude::*;

#[path = "../../tests/common/mod.rs"]
mod common;

fn examples() -> PathBuf {
    common::root().join("datasets/examples")
}

#[test]
fn folders_layout_labels_and_groups() {
    let root = examples().join("folders");
    assert_eq!(detect_format(&root), Some(DatasetFormat::Folders));
    let ds = Dataset::open(&root, None, ClassMap::default()).unwrap();
    assert_eq!(ds.samples.len(), 4);
    assert_eq!(ds.samples.iter().filter(|s| s.fallen).count(), 2);
    assert_eq!(ds.samples[0].name, "fall/seq0/fall0.png");
    assert_eq!(ds.samples[0].group.as_deref(), Some("seq0"));
    assert!(ds.problems.is_empty());
}

#[test]
fn yolo_layout_labels_from_file_names_and_boxes() {
    let root = examples().join("yolo");
    assert_eq!(detect_format(&root), Some(DatasetFormat::Yolo));
    let ds = Dataset::open(&root, None, ClassMap::default()).unwrap();
    assert_eq!(ds.samples.len(), 4);
    let not_fallen = ds.samples.iter().find(|s| s.name == "images/not fallen001.png").unwrap();
    assert!(!not_fallen.fallen);
    let boxes = not_fallen.boxes.as_ref().unwrap();
    assert_eq!(boxes.len(), 1);
    assert_eq!(boxes[0].class_id, 1);
    assert!(ds.samples.iter().filter(|s| s.fallen).all(|s| s.boxes.as_ref().unwrap()[0].class_id == 0));
}

#[test]
fn csv_manifest_with_groups_and_boxes() {
    let file = examples().join("csv/manifest.csv");
    assert_eq!(detect_format(&file), Some(DatasetFormat::Csv));
    assert_eq!(detect_format(&examples().join("csv")), Some(DatasetFormat::Csv));
    let ds = Dataset::open(&file, None, ClassMap::default()).unwrap();
    assert_eq!(ds.samples.len(), 3);
    assert_eq!(ds.samples[0].group.as_deref(), Some("cam0"));
    assert!(ds.samples[0].fallen && !ds.samples[1].fallen);
    assert_eq!(ds.samples[2].boxes.as_ref().unwrap()[0].class_id, 2);
    assert!(ds.samples.iter().all(|s| s.path.is_file()));
}

#[test]
fn broken_rows_and_label_lines_are_reported_and_the_rest_loads() {
    let dir = tempfile::tempdir().unwrap();
    common::copy_dir(&examples().join("csv"), dir.path());
    let manifest = dir.path().join("manifest.csv");
    let mut text = std::fs::read_to_string(&manifest).unwrap();
    text += "img/3.png,perhaps,cam1,\n\"unterminated,fall\n";
    std::fs::write(&manifest, text).unwrap();
    std::fs::write(dir.path().join("boxes/1.txt"), "1 0.5 0.5 0.2 0.4\ngarbage line\n").unwrap();
    let ds = Dataset::open(&manifest, None, ClassMap::default()).unwrap();
    assert_eq!(ds.samples.len(), 3, "{:?}", ds.problems);
    assert!(ds.problems.iter().any(|p| p.message.contains("perhaps")), "{:?}", ds.problems);
    assert!(ds.problems.iter().any(|p| p.place.ends_with("1.txt:2")), "{:?}", ds.problems);

    let yolo = tempfile::tempdir().unwrap();
    common::copy_dir(&examples().join("yolo"), yolo.path());
    std::fs::remove_file(yolo.path().join("labels/fall000.txt")).unwrap();
    let ds = Dataset::open(yolo.path(), None, ClassMap::default()).unwrap();
    assert_eq!(ds.samples.len(), 4);
    assert!(ds.samples.iter().find(|s| s.name == "images/fall000.png").unwrap().boxes.is_none());
    assert_eq!(ds.problems.len(), 1);
}

#[test]
fn unknown_or_empty_layouts_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    assert!(matches!(Dataset::open(dir.path(), None, ClassMap::default()), Err(DatasetError::UnknownLayout(_))));
    std::fs::create_dir_all(dir.path().join("fall")).unwrap();
    std::fs::create_dir_all(dir.path().join("not-fall")).unwrap();
    assert!(matches!(Dataset::open(dir.path(), None, ClassMap::default()), Err(DatasetError::Empty(_))));
    let csv = dir.path().join("m.csv");
    std::fs::write(&csv, "file_name,truth\na.png,fall\n").unwrap();
    assert!(matches!(Dataset::open(&csv, None, ClassMap::default()), Err(DatasetError::MissingColumn { .. })));
    assert!(Dataset::open(&dir.path().join("missing"), None, ClassMap::default()).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
    #[test]
    fn csv_manifests_of_any_content_never_panic(body in proptest::collection::vec(any::<u8>(), 0..400)) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.csv");
        let mut bytes = b"image,label,group,label_file\n".to_vec();
        bytes.extend(body);
        std::fs::write(&path, bytes).unwrap();
        let _ = Dataset::open(&path, None, ClassMap::default());
    }
}

#[test]
fn kaggle_set_labels_groups_and_a_leak_free_split() {
    let Some(data) = common::data_dir() else {
        common::require(false, "the shared data folder (OMOBOT_DATA or ../shared/data)");
        return;
    };
    let root = data.join("falls/kaggle");
    let ds = Dataset::open(&root, None, ClassMap::default()).unwrap();
    assert_eq!(ds.format, DatasetFormat::Yolo);
    assert_eq!(ds.samples.len(), 485);
    assert_eq!(ds.samples.iter().filter(|s| s.fallen).count(), 278);
    assert!(ds.samples.iter().all(|s| s.group.is_some() && s.boxes.is_some()));
    assert!(ds.problems.is_empty(), "{:?}", ds.problems);
    // The same set read as a CSV manifest agrees.
    let csv = Dataset::open(&root.join("image_labels.csv"), None, ClassMap::default()).unwrap();
    assert_eq!(csv.samples.len(), 485);
    assert_eq!(csv.samples.iter().filter(|s| s.fallen).count(), 278);
    let parts = GroupSplit::default().assign(&ds.samples);
    for part in [Part::Train, Part::Val, Part::Test] {
        assert!(parts.contains(&part));
    }
    for (a, pa) in ds.samples.iter().zip(&parts) {
        for (b, pb) in ds.samples.iter().zip(&parts) {
            if a.group == b.group {
                assert_eq!(pa, pb, "group {:?} straddles the split", a.group);
            }
        }
    }
}
