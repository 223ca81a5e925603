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
mod fall_confirm;
mod fall_mlp;
mod image_io;
mod locate;
mod posture;
mod prefetch;
mod preprocess;
mod rotation;
mod runtime;
mod scores;
mod track;
mod view_scorer;

pub use annotate::{FONT_BYTES, annotate, png_bytes, save_png};
pub use backend::{BackendChoice, GraphOptimization, InputSpec, MAX_MODEL_BYTES, PoseModel, RuntimeOptions, Spinning, load_model};
pub use decode::{DecodeParams, decode_predictions, nms};
pub use detector::{
    AimSearch, ClassifierKind, FallDetector, FallDetectorBuilder, FrameDetection, FramePoses, HumanView, MAX_VIEWS, Pov, ViewPolicy,
    load_fall_mlp, person_in_view,
};
pub use error::{Cause, DecodeError, VisionError};
pub use estimator::{DetectConfig, INPUT_STRIDE, LetterboxMode, PoseEstimator, SearchKind, ViewChoice, ViewDetection, ViewSearch};
pub use fall::{FallClassifier, FallDecision, FallRules, SideCheck, Verdict};
pub use fall_confirm::{ConfirmedFall, FallConfirmConfig, FallConfirmer, MAX_CONFIRM_WINDOW};
pub use fall_mlp::{
    DenseLayer, EMBEDDED_MLP_JSON, EMBEDDED_PAPER_MLP_JSON, FallMlp, MAX_HIDDEN_LAYERS, MAX_LAYER_WIDTH, MLP_ARCHITECTURE, MLP_FORMAT,
    MLP_FORMAT_V1, MLP_INPUTS, MlpInputs, box_normalised_features,
};
pub use image_io::{MAX_IMAGE_BYTES, MAX_IMAGE_PIXELS, decode_rgb, image_files, is_image_file, load_rgb, read_image_file};
pub use locate::{
    DEFAULT_MLP, DEFAULT_MODEL, DEFAULT_VIEW_SCORER, MLP_ENV, MODEL_DIR_ENV, MODEL_ENV, PAPER_MLP, VIEW_SCORER_ENV, locate_mlp,
    locate_model, locate_paper_mlp, locate_view_scorer, model_dirs,
};
pub use posture::{
    LIMB_FEATURES, LIMB_INPUTS, POSTURE_FEATURES, POSTURE_INPUTS, POSTURE_LIMB_INPUTS, posture_features, posture_limb_features,
};
pub use prefetch::{MAX_PREFETCH_DEPTH, Prefetch, Prefetched};
pub use preprocess::{LetterboxGeometry, PAD_VALUE, fill_input, warp_image};
pub use rotation::{QuarterTurn, RotationFallback, merge_rotated, rotate_frame, unrotate_person, unrotate_point};
pub use runtime::{find_onnxruntime, loaded_library};
pub use scores::{ViewCriterion, best_score, best_view};
pub use track::{MAX_TRACKS, Track, TrackUpdate, Tracker, TrackerConfig};
pub use view_scorer::{
    EMBEDDED_VIEW_SCORER_JSON, MAX_VIEW_SCORER_BYTES, SURE_KEYPOINT_SCORE, VIEW_FEATURE_COUNT, VIEW_FEATURES, VIEW_SCORER_FORMAT,
    ViewScorer, view_agreement, view_features,
};
