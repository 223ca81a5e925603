//! Evaluation for omobot: the paper's fall-detection experiments, reproducible on any labelled
//! folder of images.
//!
//! - [`Dataset`]: class folders, YOLO boxes or a CSV manifest, detected from what is on disk.
//! - [`GroupSplit`]: seeded train / validation / test splits by recording sequence.
//! - [`Confusion`] / [`Metrics`]: accuracy, precision, recall, F1.
//! - [`train_mlp`]: the 34-20-20-2 fall MLP, with early stopping.
//! - [`parse_coco`], [`oks`], [`match_poses`], [`box_ap50`]: the pitch-robustness experiment's metrics.
//! - [`EvalReport`]: `results.json`, `report.md` and CSV output.

pub mod coco;
pub mod dataset;
pub mod matching;
pub mod metrics;
pub mod mlp_train;
pub mod pose_metrics;
pub mod report;
pub mod split;

pub use coco::{CocoError, GtImage, GtKeypoint, GtPerson, parse_coco};
pub use dataset::{
    ClassMap, Dataset, DatasetError, DatasetFormat, DatasetProblem, LabelledBox, Sample, detect_format, label_from_file_name, parse_label,
    parse_yolo_labels,
};
pub use matching::{MatchedPerson, match_persons_to_boxes};
pub use metrics::{Confusion, Metrics};
pub use mlp_train::{TrainConfig, TrainError, TrainReport, TrainingExample, mirrored, train_mlp};
pub use pose_metrics::{COCO_SIGMAS, ImageDetections, MatchCounts, box_ap50, match_poses, oks};
pub use report::{DatasetSummary, EvalReport, GroupMetrics, ImageError, ReportError, VariantResult, write_csv};
pub use split::{GroupSplit, Part, Selection};
