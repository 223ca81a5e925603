//! `omobot detect` end to end: JSON schema, annotated output, human-viewpoint search, and a batch
//! with broken files that are reported while the rest is still processed.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn omobot() -> Command {
    Command::new(env!("CARGO_BIN_EXE_omobot"))
}

fn json_lines(stdout: &[u8]) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn json_output_has_the_documented_shape() {
    let out = omobot().arg("detect").arg(root().join("assets/images/bus.jpg")).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let lines = json_lines(&out.stdout);
    assert_eq!(lines.len(), 1);
    let v = &lines[0];
    assert_eq!(v["width"], 810);
    assert_eq!(v["height"], 1080);
    assert!(v["view"].is_null());
    let persons = v["persons"].as_array().unwrap();
    assert_eq!(persons.len(), 4);
    for p in persons {
        assert_eq!(p["box_xyxy"].as_array().unwrap().len(), 4);
        let kps = p["keypoints"].as_array().unwrap();
        assert_eq!(kps.len(), 17);
        assert!(kps.iter().all(|k| k.as_array().unwrap().len() == 3));
        let score = p["score"].as_f64().unwrap();
        // Standing people are never judged fallen; the 0.44 person is below the verdict score.
        if score >= 0.5 {
            assert_eq!(p["fallen"], false);
        } else {
            assert!(p["fallen"].is_null());
        }
    }
}

#[test]
fn human_viewpoint_reports_the_chosen_view_in_source_pixels() {
    let out = omobot()
        .args(["detect", "--pov", "human", "--range-m", "1.5", "4", "--samples", "5", "--json"])
        .arg(root().join("assets/images/zidane.jpg"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v = &json_lines(&out.stdout)[0];
    let view = &v["view"];
    let d = view["distance_m"].as_f64().unwrap();
    assert!((1.5..=4.0).contains(&d));
    assert_eq!(view["homography"].as_array().unwrap().len(), 3);
    assert_eq!(view["view_scores"].as_array().unwrap().len(), 5);
    let persons = v["persons"].as_array().unwrap();
    assert!(!persons.is_empty());
    for p in persons {
        let b: Vec<f64> = p["box_xyxy"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        assert!(b[0] >= 0.0 && b[2] <= 1280.0 && b[1] >= 0.0 && b[3] <= 720.0 && b[0] < b[2] && b[1] < b[3], "{b:?}");
    }
}

#[test]
fn broken_files_are_reported_and_the_batch_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let good = root().join("assets/images/zidane.jpg");
    let bytes = std::fs::read(&good).unwrap();
    let truncated = dir.path().join("truncated.jpg");
    std::fs::write(&truncated, &bytes[..bytes.len() / 3]).unwrap();
    let empty = dir.path().join("empty.jpg");
    std::fs::write(&empty, b"").unwrap();
    let text = dir.path().join("notes.png");
    std::fs::write(&text, b"this is not a picture").unwrap();
    let mut corrupt = bytes.clone();
    for b in corrupt.iter_mut().skip(600).take(4000) {
        *b = 0xFF;
    }
    let corrupt_path = dir.path().join("corrupt.jpg");
    std::fs::write(&corrupt_path, &corrupt).unwrap();
    let missing = dir.path().join("missing.jpg");
    let ann = dir.path().join("ann");

    let out = omobot()
        .arg("detect")
        .args([&truncated, &empty, &good, &text, &missing])
        .arg("--json")
        .arg("--annotate")
        .arg(&ann)
        .output()
        .unwrap();
    assert!(!out.status.success(), "a failed image must make the exit status non-zero");
    let stderr = String::from_utf8_lossy(&out.stderr);
    for p in [&truncated, &empty, &text, &missing] {
        assert!(stderr.contains(&p.display().to_string()), "{} not reported in: {stderr}", p.display());
    }
    assert!(stderr.contains("4 of 5 images failed"), "{stderr}");
    let lines = json_lines(&out.stdout);
    assert_eq!(lines.len(), 1, "the good image is still processed");
    assert_eq!(lines[0]["persons"].as_array().unwrap().len(), 2);
    let png = image::open(ann.join("zidane.png")).unwrap();
    assert_eq!((png.width(), png.height()), (1280, 720));

    // A JPEG with garbage in its entropy-coded data either decodes (JPEG is forgiving) or is
    // reported; it never crashes the run.
    let out = omobot().arg("detect").arg(&corrupt_path).output().unwrap();
    assert!(out.status.code().is_some());
}

#[test]
fn bad_arguments_are_clear_errors() {
    let out =
        omobot().args(["detect", "--pov", "human", "--range-m", "3", "1"]).arg(root().join("assets/images/bus.jpg")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("range"));
    let out = omobot().args(["detect", "--model", "/nonexistent/model.onnx"]).arg(root().join("assets/images/bus.jpg")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/model.onnx"));
}
