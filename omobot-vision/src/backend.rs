//! Inference backends behind one trait: ONNX Runtime (dynamically loaded) and, with the `tract`
//! feature, the pure-Rust tract-onnx.

use std::path::Path;

use ndarray::{Array3, ArrayView4, Ix3};

use crate::decode::POSE_ROWS;
use crate::error::VisionError;

/// What a model accepts: fixed sizes are `Some`, dynamic axes `None`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputSpec {
    /// Batch size, or `None` when the batch axis is dynamic.
    pub batch: Option<usize>,
    /// Input height, or `None` when dynamic (then any multiple of 32 works).
    pub height: Option<u32>,
    /// Input width, or `None` when dynamic.
    pub width: Option<u32>,
}

/// A YOLO pose network: `[N, 3, H, W]` RGB 0..1 in, `[N, 56, A]` out.
pub trait PoseModel: Send {
    /// The model's input axes.
    fn input_spec(&self) -> InputSpec;
    /// Runs a batch.
    fn run(&mut self, input: ArrayView4<'_, f32>) -> Result<Array3<f32>, VisionError>;
    /// Human-readable backend name (`onnxruntime`, `tract`).
    fn backend_name(&self) -> &'static str;
}

/// Which backend [`load_model`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// ONNX Runtime when its library is found, else tract when compiled in.
    #[default]
    Auto,
    /// ONNX Runtime only.
    OnnxRuntime,
    /// tract only (requires the `tract` feature).
    Tract,
}

impl std::str::FromStr for BackendChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(Self::Auto),
            "ort" | "onnxruntime" => Ok(Self::OnnxRuntime),
            "tract" => Ok(Self::Tract),
            other => Err(format!("unknown backend `{other}` (expected auto, ort or tract)")),
        }
    }
}

/// How ONNX Runtime runs a session (tract ignores it).
///
/// The defaults are what measured best for a robot on a battery (`omobot bench --runtime-variants`
/// compares each against them in one run, latency and CPU time per frame): every graph
/// optimisation, ONNX Runtime's own thread count (one intra-op thread per physical core), and
/// pool threads that spin for work only while a frame runs ([`Spinning::DuringRun`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RuntimeOptions {
    /// Intra-op threads (0 = ONNX Runtime's default: the physical cores).
    pub threads: usize,
    /// When idle pool threads busy-wait for work.
    pub spinning: Spinning,
    /// ONNX Runtime's memory-pattern planning (pre-plans one arena layout per input shape).
    pub memory_pattern: bool,
    /// Graph optimisation level.
    pub optimization: GraphOptimization,
}

impl Default for RuntimeOptions {
    fn default() -> Self {
        Self { threads: 0, spinning: Spinning::DuringRun, memory_pattern: true, optimization: GraphOptimization::All }
    }
}

/// When ONNX Runtime's pool threads busy-wait for work instead of sleeping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Spinning {
    /// Never: a thread that runs out of work sleeps, also between the operators of one frame.
    Off,
    /// Between the operators of a frame, and not a moment after the frame's run returns
    /// (`session.force_spinning_stop`): the latency of spinning without a busy core between frames.
    #[default]
    DuringRun,
    /// ONNX Runtime's own default: threads also keep spinning for a while after every run.
    Always,
}

impl Spinning {
    /// The session config entries for this mode: (`allow_spinning`, `force_spinning_stop`).
    fn config_values(self) -> (&'static str, &'static str) {
        match self {
            Self::Off => ("0", "0"),
            Self::DuringRun => ("1", "1"),
            Self::Always => ("1", "0"),
        }
    }
}

/// ONNX Runtime's graph optimisation levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum GraphOptimization {
    /// No graph rewriting.
    Disable,
    /// Constant folding, redundant-node removal.
    Basic,
    /// Plus fusions (conv + activation, …).
    Extended,
    /// Plus layout optimisations (NCHWc on x86).
    #[default]
    All,
}

/// The largest pose model file loaded, bytes (1 GiB; YOLO11x-pose is about 240 MB).
pub const MAX_MODEL_BYTES: u64 = 1 << 30;

/// Loads a pose model with the chosen backend; `runtime` sets how ONNX Runtime runs it.
///
/// The model file must be a regular file of at most [`MAX_MODEL_BYTES`], and its declared output
/// must be a pose model's `[N, 56, anchors]`: a detection, classification or segmentation model
/// is refused here, before any image is run.
pub fn load_model(path: &Path, choice: BackendChoice, runtime: &RuntimeOptions) -> Result<Box<dyn PoseModel>, VisionError> {
    if !path.exists() {
        return Err(VisionError::ModelNotFound { name: path.display().to_string(), searched: vec![path.to_path_buf()] });
    }
    omobot_core::regular_file_size(path, MAX_MODEL_BYTES).map_err(|source| VisionError::ModelFile { path: path.to_path_buf(), source })?;
    match choice {
        BackendChoice::OnnxRuntime => Ok(Box::new(ort_backend::OrtPoseModel::load(path, runtime)?)),
        BackendChoice::Tract => load_tract(path),
        BackendChoice::Auto => match ort_backend::OrtPoseModel::load(path, runtime) {
            Ok(m) => Ok(Box::new(m)),
            Err(VisionError::RuntimeNotFound { searched }) => {
                if cfg!(feature = "tract") {
                    load_tract(path)
                } else {
                    Err(VisionError::RuntimeNotFound { searched })
                }
            }
            Err(e) => Err(e),
        },
    }
}

#[cfg(feature = "tract")]
fn load_tract(path: &Path) -> Result<Box<dyn PoseModel>, VisionError> {
    Ok(Box::new(tract_backend::TractPoseModel::load(path)?))
}

#[cfg(not(feature = "tract"))]
fn load_tract(_path: &Path) -> Result<Box<dyn PoseModel>, VisionError> {
    Err(VisionError::BackendUnavailable("tract"))
}

/// Checks a model's declared output shape (`None`: a dynamic or unknown axis; `None` for the whole
/// shape: not declared): a rank-3 tensor with [`POSE_ROWS`] rows.
fn check_declared_output(shape: Option<&[Option<usize>]>) -> Result<(), VisionError> {
    let Some(shape) = shape else { return Ok(()) };
    let rows_ok = shape.get(1).is_some_and(|r| r.is_none_or(|r| r == POSE_ROWS));
    if shape.len() != 3 || !rows_ok {
        let dims: Vec<String> = shape.iter().map(|d| d.map_or_else(|| "?".to_string(), |d| d.to_string())).collect();
        return Err(VisionError::UnsupportedModel(format!(
            "its output is [{}], not [N, {POSE_ROWS}, anchors]: not a 17-keypoint YOLO pose model (a detection, \
             classification or segmentation model cannot be used)",
            dims.join(", ")
        )));
    }
    Ok(())
}

fn check_output(out: &Array3<f32>, batch: usize) -> Result<(), VisionError> {
    let s = out.shape();
    if s[0] != batch || s[1] != POSE_ROWS {
        return Err(VisionError::UnsupportedModel(format!(
            "output shape {s:?} is not [{batch}, {POSE_ROWS}, anchors]: not a 17-keypoint YOLO pose model"
        )));
    }
    Ok(())
}

mod ort_backend {
    use super::*;
    use ort::session::Session;
    use ort::session::builder::GraphOptimizationLevel;
    use ort::value::{TensorRef, ValueType};

    /// ONNX Runtime session of a pose model.
    pub struct OrtPoseModel {
        session: Session,
        spec: InputSpec,
        input_name: String,
    }

    fn dim(d: i64) -> Option<u32> {
        u32::try_from(d).ok().filter(|&v| v > 0)
    }

    impl OrtPoseModel {
        pub fn load(path: &Path, runtime: &RuntimeOptions) -> Result<Self, VisionError> {
            let env = crate::runtime::environment()?;
            let err = |e: ort::Error| VisionError::ModelLoad { path: path.to_path_buf(), source: std::sync::Arc::new(e) };
            let level = match runtime.optimization {
                GraphOptimization::Disable => GraphOptimizationLevel::Disable,
                GraphOptimization::Basic => GraphOptimizationLevel::Level1,
                GraphOptimization::Extended => GraphOptimizationLevel::Level2,
                GraphOptimization::All => GraphOptimizationLevel::All,
            };
            let (spin, stop_after_run) = runtime.spinning.config_values();
            let mut builder = Session::builder(env).map_err(err)?;
            builder = builder.with_optimization_level(level).map_err(|e| err(e.into()))?;
            builder = builder.with_memory_pattern(runtime.memory_pattern).map_err(|e| err(e.into()))?;
            builder = builder.with_config_entry("session.intra_op.allow_spinning", spin).map_err(|e| err(e.into()))?;
            builder = builder.with_config_entry("session.inter_op.allow_spinning", spin).map_err(|e| err(e.into()))?;
            builder = builder.with_config_entry("session.force_spinning_stop", stop_after_run).map_err(|e| err(e.into()))?;
            if runtime.threads > 0 {
                builder = builder.with_intra_threads(runtime.threads).map_err(|e| err(e.into()))?;
            }
            let session = builder.commit_from_file(path).map_err(err)?;
            let input = session.inputs().first().ok_or_else(|| VisionError::UnsupportedModel("model has no input".into()))?;
            let spec = match input.dtype() {
                ValueType::Tensor { shape, .. } if shape.len() == 4 && (shape[1] == 3 || shape[1] < 0) => {
                    InputSpec { batch: usize::try_from(shape[0]).ok().filter(|&b| b > 0), height: dim(shape[2]), width: dim(shape[3]) }
                }
                other => return Err(VisionError::UnsupportedModel(format!("input is {other}, expected a [N, 3, H, W] tensor"))),
            };
            let output = session.outputs().first().ok_or_else(|| VisionError::UnsupportedModel("model has no output".into()))?;
            let declared: Option<Vec<Option<usize>>> = match output.dtype() {
                ValueType::Tensor { shape, .. } => Some(shape.iter().map(|&d| usize::try_from(d).ok()).collect()),
                _ => Some(Vec::new()),
            };
            check_declared_output(declared.as_deref())?;
            let input_name = input.name().to_string();
            Ok(Self { session, spec, input_name })
        }
    }

    impl PoseModel for OrtPoseModel {
        fn input_spec(&self) -> InputSpec {
            self.spec
        }

        fn run(&mut self, input: ArrayView4<'_, f32>) -> Result<Array3<f32>, VisionError> {
            let batch = input.shape()[0];
            let tensor = TensorRef::from_array_view(input).map_err(VisionError::inference)?;
            let outputs = self.session.run(ort::inputs![self.input_name.as_str() => tensor]).map_err(VisionError::inference)?;
            let first = outputs.values().next().ok_or_else(|| VisionError::UnsupportedModel("the model produced no output".into()))?;
            let view = first.try_extract_array::<f32>().map_err(VisionError::inference)?;
            let out = view
                .into_dimensionality::<Ix3>()
                .map_err(|_| VisionError::UnsupportedModel("output is not a 3-D tensor".into()))?
                .to_owned();
            check_output(&out, batch)?;
            Ok(out)
        }

        fn backend_name(&self) -> &'static str {
            "onnxruntime"
        }
    }
}

#[cfg(feature = "tract")]
mod tract_backend {
    use super::*;
    use std::sync::Arc;
    use tract_onnx::prelude::*;
    use tract_onnx::tract_hir::infer::Factoid;

    type Plan = Arc<TypedRunnableModel>;

    /// Optimised plans kept at once: rect inputs and view batches give a few shapes per
    /// orientation; beyond this the least recently used plan is dropped (and re-made if needed).
    const MAX_PLANS: usize = 16;

    /// tract model: the parsed graph plus an optimised plan for each of the last input shapes used.
    pub struct TractPoseModel {
        model: InferenceModel,
        spec: InputSpec,
        /// Plans by input shape, most recently used last.
        plans: Vec<([usize; 4], Plan)>,
        path: std::path::PathBuf,
    }

    impl TractPoseModel {
        pub fn load(path: &Path) -> Result<Self, VisionError> {
            let err = |e: TractError| VisionError::ModelLoad {
                path: path.to_path_buf(),
                source: std::sync::Arc::from(Box::<dyn std::error::Error + Send + Sync>::from(e)),
            };
            let model = tract_onnx::onnx().with_ignore_value_info(true).model_for_path(path).map_err(err)?;
            // The declared input shape survives `with_ignore_value_info` (it drops only the
            // intermediate values' facts), so one parse serves both.
            let fact = model.input_fact(0).map_err(err)?;
            let dims: Vec<Option<usize>> = match fact.shape.dims().map(|d| d.concretize()).collect::<Option<Vec<_>>>() {
                Some(d) => d.iter().map(|d| d.as_i64().and_then(|v| usize::try_from(v).ok()).filter(|&v| v > 0)).collect(),
                None => vec![None; 4],
            };
            if dims.len() != 4 {
                return Err(VisionError::UnsupportedModel(format!("input has rank {}, expected [N, 3, H, W]", dims.len())));
            }
            let spec = InputSpec {
                batch: dims[0],
                height: dims[2].and_then(|v| u32::try_from(v).ok()),
                width: dims[3].and_then(|v| u32::try_from(v).ok()),
            };
            // The output shape: as declared, else (`with_ignore_value_info` drops it) as type
            // analysis gives it for a small input of the accepted shape.
            let out = model.output_fact(0).map_err(err)?;
            let as_usize = |d: &TDim| d.as_i64().and_then(|v| usize::try_from(v).ok());
            let declared: Vec<Option<usize>> = if out.shape.is_open() {
                let probe = [spec.batch.unwrap_or(1), 3, spec.height.map_or(64, |h| h as usize), spec.width.map_or(64, |w| w as usize)];
                let typed = model.clone().with_input_fact(0, f32::fact(probe).into()).and_then(|m| m.into_typed()).map_err(err)?;
                typed.output_fact(0).map_err(err)?.shape.iter().map(&as_usize).collect()
            } else {
                out.shape.dims().map(|d| d.concretize().and_then(|d| as_usize(&d))).collect()
            };
            check_declared_output(Some(&declared))?;
            Ok(Self { model, spec, plans: Vec::new(), path: path.to_path_buf() })
        }

        fn plan(&mut self, shape: [usize; 4]) -> Result<Plan, VisionError> {
            if let Some(i) = self.plans.iter().position(|(s, _)| *s == shape) {
                let entry = self.plans.remove(i);
                let plan = entry.1.clone();
                self.plans.push(entry);
                return Ok(plan);
            }
            let err = |e: TractError| VisionError::ModelLoad {
                path: self.path.clone(),
                source: std::sync::Arc::from(Box::<dyn std::error::Error + Send + Sync>::from(e)),
            };
            let plan = self
                .model
                .clone()
                .with_input_fact(0, f32::fact(shape).into())
                .and_then(|m| m.into_optimized())
                .and_then(|m| m.into_runnable())
                .map_err(err)?;
            if self.plans.len() >= MAX_PLANS {
                self.plans.remove(0);
            }
            self.plans.push((shape, plan.clone()));
            Ok(plan)
        }
    }

    impl PoseModel for TractPoseModel {
        fn input_spec(&self) -> InputSpec {
            self.spec
        }

        fn run(&mut self, input: ArrayView4<'_, f32>) -> Result<Array3<f32>, VisionError> {
            let s = input.shape();
            let shape = [s[0], s[1], s[2], s[3]];
            let plan = self.plan(shape)?;
            let tensor: Tensor = input.to_owned().into();
            let result = plan
                .run(tvec!(tensor.into()))
                .map_err(|e| VisionError::Inference(std::sync::Arc::from(Box::<dyn std::error::Error + Send + Sync>::from(e))))?;
            let first = result.first().ok_or_else(|| VisionError::UnsupportedModel("the model produced no output".into()))?;
            let view = first
                .to_plain_array_view::<f32>()
                .map_err(|e| VisionError::Inference(std::sync::Arc::from(Box::<dyn std::error::Error + Send + Sync>::from(e))))?;
            let out = view
                .into_dimensionality::<Ix3>()
                .map_err(|_| VisionError::UnsupportedModel("output is not a 3-D tensor".into()))?
                .to_owned();
            check_output(&out, shape[0])?;
            Ok(out)
        }

        fn backend_name(&self) -> &'static str {
            "tract"
        }
    }
}
