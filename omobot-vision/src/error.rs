//! The error types of the vision crate. Causes are kept (`source()`), never flattened to text.

use std::path::PathBuf;
use std::sync::Arc;

/// A cause from a dependency whose error type is not part of this crate's API (ONNX Runtime,
/// tract, the image codecs); shared so a cached failure can be returned more than once.
pub type Cause = Arc<dyn std::error::Error + Send + Sync + 'static>;

/// Why an in-memory image could not be decoded.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// No bytes.
    #[error("the file is empty")]
    Empty,
    /// More bytes than [`crate::MAX_IMAGE_BYTES`].
    #[error("the image has {bytes} bytes; the bound is {max} bytes ({} MiB)", max >> 20)]
    TooLarge {
        /// Its size.
        bytes: usize,
        /// The bound.
        max: usize,
    },
    /// Not JPEG or PNG (or another format the decoder knows).
    #[error("not a recognised image format")]
    UnknownFormat,
    /// A JPEG without its end-of-image marker.
    #[error("truncated JPEG (no end-of-image marker)")]
    TruncatedJpeg,
    /// A zero-width or zero-height image.
    #[error("image has zero size")]
    ZeroSize,
    /// More pixels than [`crate::MAX_IMAGE_PIXELS`] (from the header, before decoding).
    #[error("the image is {width} × {height} pixels; the bound is {max} pixels ({} Mpx)", max / 1_000_000)]
    TooManyPixels {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// The bound, pixels.
        max: u64,
    },
    /// The JPEG's markers or entropy-coded data are damaged (the strict decoder's refusal).
    #[error("corrupt JPEG data")]
    CorruptJpeg(#[source] Cause),
    /// The codec refused the data (a corrupt PNG, or its buffers over the allocation bound).
    #[error("the decoder failed")]
    Codec(#[from] image::ImageError),
}

/// Everything that can go wrong in loading images and models or running inference.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    /// An image file could not be read from disk (missing, not a regular file, or over
    /// [`crate::MAX_IMAGE_BYTES`]).
    #[error("cannot read image {}", path.display())]
    ImageRead {
        /// File that failed.
        path: PathBuf,
        /// Why.
        #[source]
        source: omobot_core::FileError,
    },
    /// An image file could be read but not decoded (corrupt, truncated, empty or not an image).
    #[error("cannot decode image {}", path.display())]
    ImageDecode {
        /// File that failed.
        path: PathBuf,
        /// What the decoder said.
        #[source]
        source: DecodeError,
    },
    /// An output image could not be written.
    #[error("cannot write image {}", path.display())]
    ImageWrite {
        /// File that failed.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: Cause,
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
    #[error("ONNX Runtime at {}", path.display())]
    RuntimeLoad {
        /// Library path.
        path: PathBuf,
        /// What failed.
        #[source]
        source: Cause,
    },
    /// The requested backend is not compiled in.
    #[error("backend `{0}` is not available in this build (enable the cargo feature `{0}`)")]
    BackendUnavailable(&'static str),
    /// The model file could not be loaded.
    #[error("cannot load model {}", path.display())]
    ModelLoad {
        /// Model path.
        path: PathBuf,
        /// What failed.
        #[source]
        source: Cause,
    },
    /// A model file is not a regular file or is larger than [`crate::MAX_MODEL_BYTES`].
    #[error("cannot load model {}", path.display())]
    ModelFile {
        /// Model path.
        path: PathBuf,
        /// Why.
        #[source]
        source: omobot_core::FileError,
    },
    /// A model file was not found where it was looked for.
    #[error(
        "{name} not found; looked at: {}. Pass its path (--model / --mlp), or set OMOBOT_MODEL (pose model), \
         OMOBOT_MLP (fall MLP) or OMOBOT_MODEL_DIR (a folder with both)",
        searched.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    )]
    ModelNotFound {
        /// The file name looked for.
        name: String,
        /// Every path tried, in order.
        searched: Vec<PathBuf>,
    },
    /// The model is not a YOLO pose model this crate understands.
    #[error("unsupported model: {0}")]
    UnsupportedModel(String),
    /// Inference failed.
    #[error("inference failed")]
    Inference(#[source] Cause),
    /// A parameter is out of range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// A camera model is invalid.
    #[error(transparent)]
    Camera(#[from] omobot_core::CameraError),
    /// The viewpoint geometry is invalid.
    #[error(transparent)]
    Viewpoint(#[from] omobot_core::ViewpointError),
    /// A classifier weights file has the wrong shape or values.
    #[error("fall classifier: {0}")]
    InvalidClassifier(String),
    /// A classifier weights file could not be read (missing, not a regular file, too large).
    #[error("reading fall classifier file {}", path.display())]
    ClassifierRead {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: omobot_core::FileError,
    },
    /// A classifier weights file could not be written.
    #[error("fall classifier file {}", path.display())]
    ClassifierFile {
        /// The file.
        path: PathBuf,
        /// What failed.
        #[source]
        source: std::io::Error,
    },
    /// A classifier weights file is not valid JSON of the expected shape.
    #[error("fall classifier weights")]
    ClassifierJson(#[from] serde_json::Error),
    /// A view-scorer file has the wrong shape or values.
    #[error("view scorer: {0}")]
    InvalidViewScorer(String),
    /// A view-scorer file is not JSON of the expected shape.
    #[error("view scorer: not a view-scorer file")]
    ViewScorerJson(#[source] serde_json::Error),
    /// A view-scorer file could not be read (missing, not a regular file, too large) or written.
    #[error("view scorer file {}", path.display())]
    ViewScorerFile {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: Cause,
    },
}

impl VisionError {
    /// An inference failure from any dependency's error.
    pub fn inference(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self::Inference(Arc::new(e))
    }
}
