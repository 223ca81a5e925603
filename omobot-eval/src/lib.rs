//! Evaluation for omobot: the paper's fall-detection experiments, reproducible on any labelled
//! folder of images.
//!
//! - [`Dataset`]: class folders, YOLO boxes or a CSV manifest, detected from what is on disk.
//! - [`GroupSplit`]: seeded train / validation / test splits by recording sequence.
//! - [`Confusion`] / [`Metrics`]: accuracy, precision, recall, F1.
//! - [`train_mlp`]: the 34-20-20-2 fall MLP, with early stopping; [`Standardiser`]: its and the
//!   view scorer's feature standardisation.
//! - [`parse_coco`], [`oks`], [`match_poses`], [`box_ap50`]: the pitch-robustness experiment's metrics.
//! - [`evaluate`]: every pose model × view policy × classifier on a dataset's selection, on every
//!   core ([`parallel_map`], [`Progress`]), into an [`Evaluation`] that writes its report files.
//! - [`write_low_view_dataset`]: synthetic copies of a dataset as seen from the robot's 0.15 m camera.
//! - [`EvalReport`]: `results.json`, `report.md` and CSV output.
//! - [`compare_with_ultralytics`]: omobot and Ultralytics timed alternately on the same images.

mod coco;
mod cpu_time;
mod dataset;
mod evaluate;
mod low_view;
mod low_view_dataset;
mod matching;
mod metrics;
mod misses;
mod mlp_train;
mod parallel;
mod pose_metrics;
mod poses;
mod progress;
mod report;
mod robustness;
mod runtime_variants;
mod split;
mod standardise;
mod train_fall;
mod versus;
mod view_choice;

pub use coco::{CocoError, GtImage, GtKeypoint, GtPerson, parse_coco};
pub use cpu_time::process_cpu_time;
pub use dataset::{
    ClassMap, Dataset, DatasetError, DatasetFormat, DatasetProblem, LabelledBox, Sample, detect_format, label_from_file_name, parse_label,
    parse_yolo_labels,
};
pub use evaluate::{EvalError, EvalPlan, Evaluation, NamedClassifier, PoseRun, VerdictColumn, error_chain, evaluate};
pub use low_view::{
    BoxOutcome, CameraSizeMismatch, LowViewConfig, LowViewConfigError, LowViewGeometry, LowViewIntrinsics, ROBOT_CAMERA_HEIGHT_M, map_box,
    render_low_view,
};
pub use low_view_dataset::{
    LOW_VIEW_JPEG_QUALITY, LowViewError, LowViewOptions, LowViewRecord, LowViewSummary, LowViewWriter, MAX_LOW_VIEW_PIXELS,
    write_low_view_dataset,
};
pub use matching::{MatchedPerson, match_persons_to_boxes};
pub use metrics::{Confusion, Metrics};
pub use misses::{MISS_MATCH_IOU, Miss, MissReason, VariantMisses, miss_reason};
pub use mlp_train::{TrainConfig, TrainError, TrainReport, TrainingExample, mirrored, train_mlp};
pub use parallel::{MAX_WORKERS, ParallelError, parallel_map, worker_count};
pub use pose_metrics::{COCO_SIGMAS, ImageDetections, MatchCounts, box_ap50, match_poses, oks};
pub use poses::{ImagePose, PoseRunSpec, model_name, policy_label, run_poses, worker_detector};
pub use progress::{NoProgress, Progress};
pub use report::{DatasetSummary, EvalReport, GroupMetrics, ImageError, ReportError, VariantResult, write_csv};
pub use robustness::{MAX_PITCH_DEG, PitchRow, RobustnessError, RobustnessPlan, RobustnessResult, run_robustness};
pub use runtime_variants::{MAX_FRAME_GAP, MAX_VARIANT_FRAMES, VariantTime, time_runtime_variants};
pub use split::{GroupSplit, Part, Selection, Subset};
pub use standardise::{MIN_FEATURE_STD, Standardiser};
pub use train_fall::{ExtraUse, FallTraining, FallTrainingError, FallTrainingPlan, PairCounts, ValImages, train_fall_mlp};
pub use versus::{
    Contender, ImageTimes, MAX_VERSUS_IMAGES, MAX_VERSUS_ITERATIONS, UltralyticsRun, UltralyticsWorker, VersusError, VersusReport,
    VersusTiming, compare_with_ultralytics, median_duration,
};
pub use view_choice::{
    ChoiceAccuracy, ImageViews, STUDIED_CRITERIA, ScorerFit, choice_accuracy, fit_view_scorer, study_views, write_study,
};
