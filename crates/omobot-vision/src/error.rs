//! The error type of the vision crate.

use std::path::PathBuf;

/// Everything that can go wrong in loading images and models or running inference.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    /// An image file could not be read from disk.
    #[error("cannot read image {path}: {source}")]
    ImageRead {
        /// File that failed.
        path: PathBuf,
        /// Underlying I/O error.
        source: std::io::Error,
    },
    /// An image file could be read but not decoded (corrupt, truncated, empty or not an image).
    #[error("cannot decode image {path}: {reason}")]
    ImageDecode {
        /// File that failed.
        path: PathBuf,
        /// What the decoder said.
        reason: String,
    },
    /// An output image could not be written.
    #[error("cannot write image {path}: {reason}")]
    ImageWrite {
        /// File that failed.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// No ONNX Runtime shared library was found.
    #[error(
        "no ONNX Runtime library found (looked in: {searched}). Install one with `pip install onnxruntime` \
         (its wheel ships libonnxruntime.so), or point ORT_DYLIB_PATH at a libonnxruntime.so, or build with \
         the pure-Rust backend (`--features tract`)"
    )]
    RuntimeNotFound {
        /// Places that were searched.
        searched: String,
    },
    /// The ONNX Runtime library was found but could not be loaded or initialised.
    #[error("ONNX Runtime at {path}: {reason}")]
    RuntimeLoad {
        /// Library path.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// The requested backend is not compiled in.
    #[error("backend `{0}` is not available in this build (enable the cargo feature `{0}`)")]
    BackendUnavailable(&'static str),
    /// The model file could not be loaded.
    #[error("cannot load model {path}: {reason}")]
    ModelLoad {
        /// Model path.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// The model is not a YOLO pose model this crate understands.
    #[error("unsupported model: {0}")]
    UnsupportedModel(String),
    /// Inference failed.
    #[error("inference failed: {0}")]
    Inference(String),
    /// A parameter is out of range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// A classifier weights file is missing, malformed or has the wrong shape.
    #[error("fall classifier: {0}")]
    InvalidClassifier(String),
}
