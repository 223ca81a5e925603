//! Models that are not YOLO pose models are refused when they load, with the shape they declare:
//! tiny ONNX graphs written byte by byte here (no model file is committed for this).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use omobot_vision::{BackendChoice, RuntimeOptions, VisionError, load_model};

#[path = "../../tests/common/mod.rs"]
mod common;

/// Protocol-buffer fields, enough for an ONNX `ModelProto`.
fn varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn int_field(field: u64, v: u64) -> Vec<u8> {
    let mut out = Vec::new();
    varint(field << 3, &mut out);
    varint(v, &mut out);
    out
}

fn bytes_field(field: u64, bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    varint((field << 3) | 2, &mut out);
    varint(bytes.len() as u64, &mut out);
    out.extend_from_slice(bytes);
    out
}

/// `ValueInfoProto` of a float tensor.
fn value_info(name: &str, dims: &[u64]) -> Vec<u8> {
    let shape: Vec<u8> = dims.iter().flat_map(|&d| bytes_field(1, &int_field(1, d))).collect();
    let tensor = [int_field(1, 1), bytes_field(2, &shape)].concat();
    [bytes_field(1, name.as_bytes()), bytes_field(2, &bytes_field(1, &tensor))].concat()
}

/// A one-node model (opset 11) from `x` of `input` dims to `y` of `output` dims; `squeeze_axis`
/// makes the node a Squeeze of that axis, else an Identity.
fn onnx_model(input: &[u64], output: &[u64], squeeze_axis: Option<u64>) -> Vec<u8> {
    let mut node = [bytes_field(1, b"x"), bytes_field(2, b"y")].concat();
    match squeeze_axis {
        Some(axis) => {
            node.extend(bytes_field(4, b"Squeeze"));
            let attr = [bytes_field(1, b"axes"), int_field(8, axis), int_field(20, 7)].concat();
            node.extend(bytes_field(5, &attr));
        }
        None => node.extend(bytes_field(4, b"Identity")),
    }
    let graph =
        [bytes_field(1, &node), bytes_field(2, b"g"), bytes_field(11, &value_info("x", input)), bytes_field(12, &value_info("y", output))]
            .concat();
    [int_field(1, 7), bytes_field(7, &graph), bytes_field(8, &int_field(2, 11))].concat()
}

fn refused(choice: BackendChoice, bytes: &[u8], expect: &str) -> bool {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("not-pose.onnx");
    std::fs::write(&path, bytes).unwrap();
    match load_model(&path, choice, &RuntimeOptions { threads: 1, ..Default::default() }) {
        Err(VisionError::RuntimeNotFound { .. }) => common::require(false, "ONNX Runtime (ORT_DYLIB_PATH)"),
        Err(VisionError::UnsupportedModel(m)) => {
            assert!(m.contains(expect) && m.contains("not a 17-keypoint YOLO pose model"), "{m}");
            true
        }
        Err(e) => panic!("expected the output shape to be refused, got {e:?}"),
        Ok(_) => panic!("a model with output [{expect}] was loaded as a pose model"),
    }
}

#[test]
fn non_pose_models_are_refused_at_load() {
    // Regression (#13): `eval-falls --models` with a non-pose model ran every image, scored a
    // table of zeros and exited 0.
    let three_rows = onnx_model(&[1, 3, 1, 32], &[1, 3, 32], Some(2));
    if !refused(BackendChoice::OnnxRuntime, &three_rows, "1, 3, 32") {
        return;
    }
    let image_out = onnx_model(&[1, 3, 32, 32], &[1, 3, 32, 32], None);
    refused(BackendChoice::OnnxRuntime, &image_out, "1, 3, 32, 32");
}

#[cfg(feature = "tract")]
#[test]
fn non_pose_models_are_refused_at_load_by_tract() {
    refused(BackendChoice::Tract, &onnx_model(&[1, 3, 1, 32], &[1, 3, 32], Some(2)), "1, 3, 32");
    refused(BackendChoice::Tract, &onnx_model(&[1, 3, 32, 32], &[1, 3, 32, 32], None), "1, 3, 32, 32");
}

#[test]
fn model_files_must_be_regular_files() {
    let dir = tempfile::tempdir().unwrap();
    let e = load_model(dir.path(), BackendChoice::Auto, &RuntimeOptions::default()).err().expect("a folder is not a model");
    assert!(matches!(e, VisionError::ModelFile { source: omobot_core::FileError::NotRegular { .. }, .. }), "{e:?}");
}
