//! Vision for omobot: image loading, the Ultralytics-identical letterbox (fused with the optional
//! robot→human viewpoint warp), YOLO pose inference through ONNX Runtime or tract, decoding and NMS,
//! the paper's keypoint fall rules, and annotated output images.
//!
//! The entry point is [`FallDetector`]: pose model + fall classifier + view policy, one call per
//! frame ([`FallDetector::detect`]). Below it, [`PoseEstimator`] runs the model on the robot's view
//! ([`PoseEstimator::detect`]) or searches sampled human-height views ([`PoseEstimator::detect_views`]).

mod annotate;
mod backend;
mod decode;
mod detector;
mod error;
mod estimator;
mod fall;
mod fall_mlp;
mod image_io;
mod locate;
mod preprocess;
mod runtime;
mod scores;

pub use annotate::{FONT_BYTES, annotate, save_png};
pub use backend::{BackendChoice, InputSpec, PoseModel, load_model};
pub use decode::{DecodeParams, decode_predictions, nms};
pub use detector::{ClassifierKind, FallDetector, FallDetectorBuilder, FrameDetection, FramePoses, HumanView, MAX_VIEWS, Pov, ViewPolicy};
pub use error::{Cause, DecodeError, VisionError};
pub use estimator::{DetectConfig, PoseEstimator, SearchKind, ViewChoice, ViewDetection, ViewSearch};
pub use fall::{FallClassifier, FallDecision, FallRules, SideCheck, Verdict};
pub use fall_mlp::{DenseLayer, EMBEDDED_MLP_JSON, FallMlp, MLP_ARCHITECTURE, MLP_FORMAT, MLP_INPUTS, box_normalised_features};
pub use image_io::{MAX_IMAGE_BYTES, MAX_IMAGE_PIXELS, decode_rgb, image_files, is_image_file, load_rgb};
pub use locate::{DEFAULT_MLP, DEFAULT_MODEL, MLP_ENV, MODEL_DIR_ENV, MODEL_ENV, locate_mlp, locate_model, model_dirs};
pub use preprocess::{LetterboxGeometry, PAD_VALUE, fill_input, warp_image};
pub use runtime::{find_onnxruntime, loaded_library};
pub use scores::best_score;
