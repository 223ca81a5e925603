//! The paper's fall evaluation in one call: every pose model × view policy is run once over the
//! selected images ([`run_poses`]), every classifier judges each run, and each variant is scored
//! against the image labels with a per-group breakdown ([`evaluate`] → [`Evaluation`]).

use std::collections::BTreeMap;
use std::path::Path;

use omobot_vision::{FallClassifier, Verdict, VisionError};

use crate::dataset::{Dataset, Sample};
use crate::misses::{Miss, VariantMisses, miss_reason};
use crate::parallel::ParallelError;
use crate::poses::{ImagePose, PoseRunSpec, run_poses};
use crate::progress::Progress;
use crate::report::{DatasetSummary, EvalReport, ImageError, ReportError, VariantResult, write_csv};
use crate::split::Selection;

/// Errors that stop an evaluation (a failing image is not one: it is reported and skipped).
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The selection has no images.
    #[error("the split selects no images")]
    EmptySelection,
    /// Nothing to evaluate.
    #[error("no {0} to evaluate")]
    NothingToRun(&'static str),
    /// A pose run could not start (the model did not load) or its workers failed.
    #[error("pose run {model} / {pov}")]
    PoseRun {
        /// The model's name.
        model: String,
        /// The viewpoint's name.
        pov: String,
        /// What failed.
        #[source]
        source: Box<ParallelError<VisionError>>,
    },
}

/// A classifier with its name in reports.
pub struct NamedClassifier {
    /// `rules`, `mlp`, … (unique within one evaluation).
    pub name: String,
    /// The classifier.
    pub classifier: Box<dyn FallClassifier + Send + Sync>,
}

/// What to evaluate.
pub struct EvalPlan {
    /// One pose run per model × view policy.
    pub runs: Vec<PoseRunSpec>,
    /// Every classifier judges every run.
    pub classifiers: Vec<NamedClassifier>,
    /// Worker threads (each with its own single-threaded model).
    pub workers: usize,
    /// How the pose results were made, in words, for the report.
    pub settings: BTreeMap<String, String>,
}

/// One pose run's results, image by image (in the selection's order).
#[derive(Debug)]
pub struct PoseRun {
    /// The model's name.
    pub model: String,
    /// The viewpoint's name.
    pub pov: String,
    /// Per image: its persons, or why it failed.
    pub results: Vec<Result<ImagePose, VisionError>>,
    /// Wall time of the run, seconds.
    pub elapsed_s: f64,
}

/// The predictions of one variant, image by image (`None`: the image failed).
#[derive(Debug, Clone, PartialEq)]
pub struct VerdictColumn {
    /// `model/pov/classifier`.
    pub name: String,
    /// Per image: a fallen person was found.
    pub predicted: Vec<Option<bool>>,
}

/// Everything an evaluation found.
#[derive(Debug)]
pub struct Evaluation {
    /// Metrics per variant, errors and dataset problems.
    pub report: EvalReport,
    /// The selected samples, in order.
    pub samples: Vec<Sample>,
    /// The pose runs.
    pub runs: Vec<PoseRun>,
    /// One column per variant.
    pub verdicts: Vec<VerdictColumn>,
    /// The dataset's classes (which box classes are falls).
    pub classes: crate::dataset::ClassMap,
}

/// Runs `plan` on the `selection` of `dataset`; `progress` sees one stage per pose run.
pub fn evaluate(dataset: &Dataset, selection: &Selection, plan: &EvalPlan, progress: &dyn Progress) -> Result<Evaluation, EvalError> {
    if plan.runs.is_empty() {
        return Err(EvalError::NothingToRun("pose runs"));
    }
    if plan.classifiers.is_empty() {
        return Err(EvalError::NothingToRun("classifiers"));
    }
    let samples: Vec<Sample> = selection.indices(&dataset.samples).into_iter().map(|i| dataset.samples[i].clone()).collect();
    if samples.is_empty() {
        return Err(EvalError::EmptySelection);
    }
    let paths: Vec<_> = samples.iter().map(|s| s.path.clone()).collect();
    let mut runs = Vec::with_capacity(plan.runs.len());
    for spec in &plan.runs {
        let (model, pov) = (spec.model_name(), spec.pov_label());
        progress.begin(&format!("{model} {pov}"), paths.len());
        let started = std::time::Instant::now();
        let results = run_poses(spec, &paths, plan.workers, progress).map_err(|e| EvalError::PoseRun {
            model: model.clone(),
            pov: pov.clone(),
            source: Box::new(e),
        })?;
        progress.end();
        runs.push(PoseRun { model, pov, results, elapsed_s: started.elapsed().as_secs_f64() });
    }
    let truth: Vec<bool> = samples.iter().map(|s| s.fallen).collect();
    let groups: Vec<&str> = samples.iter().map(Sample::group_key).collect();
    let group_arg = dataset.has_groups().then_some(groups.as_slice());
    let mut variants = Vec::new();
    let mut verdicts = Vec::new();
    let mut misses = Vec::new();
    for run in &runs {
        // The persons as the classifiers see them, mapped into the chosen view once per run.
        // With whether the frame's edge cuts each (a classifier may be stricter with those).
        let judged: Vec<Option<(Vec<_>, Vec<bool>)>> = run
            .results
            .iter()
            .map(|r| {
                r.as_ref().ok().map(|pose| {
                    let persons = pose.poses.judged_persons();
                    let cut = pose.poses.cut_by_frame(&persons);
                    (persons, cut)
                })
            })
            .collect();
        for c in &plan.classifiers {
            let predicted: Vec<Option<bool>> = judged
                .iter()
                .map(|j| {
                    j.as_ref().map(|(persons, cut)| {
                        persons.iter().zip(cut).any(|(p, &c_cut)| c.classifier.classify_framed(p, c_cut) == Verdict::Fallen)
                    })
                })
                .collect();
            variants.push(VariantResult::score(&run.model, &run.pov, &c.name, &truth, group_arg, &predicted));
            let found = samples.iter().zip(&run.results).zip(&predicted).filter_map(|((s, r), p)| match (r, p) {
                (Ok(pose), Some(false)) if s.fallen => Some(Miss {
                    image: s.name.clone(),
                    reason: miss_reason(s, pose.width, pose.height, &pose.poses.persons, &dataset.classes, c.classifier.as_ref()),
                    persons: pose.poses.persons.len(),
                    best_score: pose.best_score(),
                }),
                _ => None,
            });
            misses.push(VariantMisses { variant: format!("{} / {} / {}", run.model, run.pov, c.name), misses: found.collect() });
            verdicts.push(VerdictColumn { name: format!("{}/{}/{}", run.model, run.pov, c.name), predicted });
        }
    }
    let mut errors = Vec::new();
    for run in &runs {
        for (s, r) in samples.iter().zip(&run.results) {
            if let Err(e) = r {
                errors.push(ImageError { image: s.name.clone(), model: format!("{} / {}", run.model, run.pov), message: error_chain(e) });
            }
        }
    }
    let mut distinct_groups = groups.clone();
    distinct_groups.sort_unstable();
    distinct_groups.dedup();
    let report = EvalReport {
        dataset: DatasetSummary {
            root: dataset.root.display().to_string(),
            format: format!("{:?}", dataset.format).to_lowercase(),
            images_total: dataset.samples.len(),
            images_selected: samples.len(),
            falls_selected: truth.iter().filter(|t| **t).count(),
            groups_selected: distinct_groups.len(),
            split: selection.describe(),
        },
        settings: plan.settings.clone(),
        variants,
        misses,
        errors,
        problems: dataset.problems.clone(),
    };
    Ok(Evaluation { report, samples, runs, verdicts, classes: dataset.classes.clone() })
}

/// An error and its causes, as one line (`outer: inner: …`).
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let next = c.to_string();
        if !text.contains(&next) {
            text.push_str(": ");
            text.push_str(&next);
        }
        cause = c.source();
    }
    text
}

impl Evaluation {
    /// The pose runs in which no image could be evaluated (a model that is not a pose model, a
    /// dataset of unreadable files): a caller should treat these as a failure.
    pub fn failed_runs(&self) -> Vec<&PoseRun> {
        self.runs.iter().filter(|r| !r.results.is_empty() && r.results.iter().all(Result::is_err)).collect()
    }

    /// Writes `results.json`, `report.md` (naming `figure` if one was drawn), `images.csv`
    /// (per image: truth, every variant's verdict, persons and best score per run) and
    /// `poses.jsonl` (per image and run: every detected person with its keypoints, the chosen
    /// view and the labelled boxes, for analysis and for training other classifiers) into `dir`.
    pub fn write(&self, dir: &Path, figure: Option<&str>) -> Result<(), ReportError> {
        self.report.write(dir, figure)?;
        self.write_poses(&dir.join("poses.jsonl"))?;
        let mut header: Vec<String> = vec!["image".into(), "group".into(), "truth".into()];
        header.extend(self.verdicts.iter().map(|v| v.name.clone()));
        for run in &self.runs {
            header.push(format!("{}/{}/persons", run.model, run.pov));
            header.push(format!("{}/{}/best_score", run.model, run.pov));
        }
        let word = |v: Option<bool>| match v {
            Some(true) => "fall".to_string(),
            Some(false) => "not_fall".to_string(),
            None => "error".to_string(),
        };
        let rows: Vec<Vec<String>> = self
            .samples
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let mut row = vec![s.name.clone(), s.group.clone().unwrap_or_default(), word(Some(s.fallen))];
                row.extend(self.verdicts.iter().map(|v| word(v.predicted[i])));
                for run in &self.runs {
                    match &run.results[i] {
                        Ok(p) => {
                            row.push(p.poses.persons.len().to_string());
                            row.push(format!("{:.4}", p.best_score()));
                        }
                        Err(_) => row.extend([String::new(), String::new()]),
                    }
                }
                row
            })
            .collect();
        write_csv(&dir.join("images.csv"), &header, &rows)
    }
}

/// One line of `poses.jsonl`.
#[derive(serde::Serialize)]
struct PoseLine<'a> {
    image: &'a str,
    group: &'a str,
    truth_fallen: bool,
    model: &'a str,
    pov: &'a str,
    width: Option<u32>,
    height: Option<u32>,
    /// Labelled boxes in pixels, with their class and whether it is a fall class.
    boxes: Vec<LabelledPixels>,
    persons: &'a [omobot_core::Person],
    view: Option<ViewLine>,
    error: Option<String>,
}

#[derive(serde::Serialize)]
struct LabelledPixels {
    class_id: u32,
    fall: bool,
    xyxy: [f32; 4],
}

#[derive(serde::Serialize)]
struct ViewLine {
    distance_m: f64,
    pitch_rad: f64,
    best_score: f32,
}

impl Evaluation {
    fn write_poses(&self, path: &Path) -> Result<(), ReportError> {
        use std::io::Write;
        let io = |source: std::io::Error| ReportError::Write { path: path.to_path_buf(), source };
        let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
        for run in &self.runs {
            for (s, r) in self.samples.iter().zip(&run.results) {
                let pose = r.as_ref().ok();
                let boxes = match (pose, s.boxes.as_deref()) {
                    (Some(p), Some(b)) => b
                        .iter()
                        .map(|b| LabelledPixels {
                            class_id: b.class_id,
                            fall: self.classes.is_fall(b.class_id),
                            xyxy: b.to_pixels(p.width, p.height).to_array(),
                        })
                        .collect(),
                    _ => Vec::new(),
                };
                let line = PoseLine {
                    image: &s.name,
                    group: s.group_key(),
                    truth_fallen: s.fallen,
                    model: &run.model,
                    pov: &run.pov,
                    width: pose.map(|p| p.width),
                    height: pose.map(|p| p.height),
                    boxes,
                    persons: pose.map_or(&[][..], |p| &p.poses.persons),
                    view: pose.and_then(|p| p.poses.view.as_ref()).map(|v| ViewLine {
                        distance_m: v.distance_m,
                        pitch_rad: v.pitch_rad,
                        best_score: v.best_score,
                    }),
                    error: r.as_ref().err().map(|e| error_chain(e)),
                };
                serde_json::to_writer(&mut out, &line)?;
                out.write_all(b"\n").map_err(io)?;
            }
        }
        out.flush().map_err(io)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("outer")]
    struct Outer(#[source] std::io::Error);

    #[test]
    fn error_chain_keeps_every_cause_once() {
        let e = Outer(std::io::Error::other("disk on fire"));
        assert_eq!(error_chain(&e), "outer: disk on fire");
    }
}
