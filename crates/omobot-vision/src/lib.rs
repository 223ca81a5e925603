//! Vision for omobot: image loading, the Ultralytics-identical letterbox (fused with the optional
//! robot→human viewpoint warp), YOLO pose inference through ONNX Runtime or tract, decoding and NMS,
//! the paper's keypoint fall rules, and annotated output images.
//!
//! The usual entry point is [`PoseEstimator`]: load a model with [`PoseEstimator::load`], then call
//! [`PoseEstimator::detect`] (robot viewpoint) or [`PoseEstimator::detect_views`] (the paper's search
//! over sampled human-height viewpoints).

pub mod annotate;
pub mod backend;
pub mod decode;
pub mod error;
pub mod estimator;
pub mod fall;
pub mod fall_mlp;
pub mod image_io;
pub mod preprocess;
pub mod runtime;

pub use annotate::{annotate, save_png};
pub use backend::{BackendChoice, InputSpec, PoseModel, load_model};
pub use decode::{DecodeParams, decode_predictions, nms};
pub use error::VisionError;
pub use estimator::{DetectConfig, PoseEstimator, ViewChoice, ViewDetection, ViewSearch};
pub use fall::{FallClassifier, FallDecision, FallRules, SideCheck, Verdict};
pub use fall_mlp::{DenseLayer, FallMlp, MLP_ARCHITECTURE, MLP_FORMAT, MLP_INPUTS, box_normalised_features};
pub use image_io::{image_files, is_image_file, load_rgb};
pub use preprocess::{LetterboxGeometry, PAD_VALUE, fill_input};
