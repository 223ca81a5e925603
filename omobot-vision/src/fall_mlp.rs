//! The learned fall classifier: a small multilayer perceptron on one of three input sets, with its
//! input normalisation and JSON weights file. The Omobot paper's network is 34-20-20-2 on the
//! box-normalised keypoints ([`MlpInputs::BoxKeypoints`]); the committed default
//! (`models/fall-mlp.json`) takes the posture features of [`crate::posture_features`]
//! ([`MlpInputs::Posture`]), which hold on photos unlike its training set (see the README's results);
//! [`MlpInputs::PostureLimbs`] adds limb lengths, joint angles and region keypoint scores.
//!
//! # Box-normalised inputs
//! For a person with box centre (c_x, c_y) and box size s = max(width, height) (1 px at least), each
//! keypoint k becomes ((x_k − c_x)/s, (y_k − c_y)/s): the features do not depend on the image size
//! or on where the person stands, while the box's aspect survives in the keypoints' spread.
//! A keypoint whose score is below `keypoint_score_threshold` (the rules classifier's threshold,
//! 0.5) is treated as missing, exactly as the rules do not use it: its two features are set to 0
//! (the box centre). The 34 values are then standardised with the training set's per-feature mean
//! and standard deviation stored in the weights file.
//!
//! # Network
//! Hidden ReLU layers (the paper: two of 20 units; at most [`MAX_HIDDEN_LAYERS`] of at most
//! [`MAX_LAYER_WIDTH`]) and a 2-way softmax (index 0 not fallen, 1 fallen). Persons
//! whose detection score is below `verdict_score_threshold` get [`Verdict::NotJudged`], as with
//! [`crate::FallRules`].

use std::path::Path;

use omobot_core::{NUM_KEYPOINTS, Person};
use serde::{Deserialize, Serialize};

use crate::error::VisionError;
use crate::fall::{FallClassifier, Verdict};
use crate::posture::{POSTURE_INPUTS, POSTURE_LIMB_INPUTS, posture_features, posture_limb_features};

/// Number of box-normalised input features: (x, y) of the 17 keypoints.
pub const MLP_INPUTS: usize = 2 * NUM_KEYPOINTS;
/// The paper's layer sizes.
pub const MLP_ARCHITECTURE: [usize; 4] = [MLP_INPUTS, 20, 20, 2];
/// The `format` tag of weights files this version writes.
pub const MLP_FORMAT: &str = "omobot-fall-mlp/2";
/// The older tag this version still reads (box-normalised inputs, any hidden sizes).
pub const MLP_FORMAT_V1: &str = "omobot-fall-mlp/1";
/// The most hidden layers a weights file may have.
pub const MAX_HIDDEN_LAYERS: usize = 4;
/// The most units a hidden layer may have.
pub const MAX_LAYER_WIDTH: usize = 256;

/// What the network reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum MlpInputs {
    /// The paper's: the 17 keypoints relative to the box ([`box_normalised_features`]).
    #[default]
    BoxKeypoints,
    /// Torso-length posture features ([`crate::posture_features`]).
    Posture,
    /// The posture features and the limb features: lengths, joint angles, region scores
    /// ([`crate::posture_limb_features`]).
    PostureLimbs,
}

impl MlpInputs {
    /// Number of features.
    pub fn count(self) -> usize {
        match self {
            Self::BoxKeypoints => MLP_INPUTS,
            Self::Posture => POSTURE_INPUTS,
            Self::PostureLimbs => POSTURE_LIMB_INPUTS,
        }
    }

    /// Lower-case name, as on the command line and in weights files.
    pub fn name(self) -> &'static str {
        match self {
            Self::BoxKeypoints => "box_keypoints",
            Self::Posture => "posture",
            Self::PostureLimbs => "posture_limbs",
        }
    }

    /// The unstandardised features of a person.
    pub fn extract(self, person: &Person, keypoint_score_threshold: f32) -> Vec<f32> {
        match self {
            Self::BoxKeypoints => box_normalised_features(person, keypoint_score_threshold).to_vec(),
            Self::Posture => posture_features(person, keypoint_score_threshold).to_vec(),
            Self::PostureLimbs => posture_limb_features(person, keypoint_score_threshold).to_vec(),
        }
    }
}

/// The committed `models/fall-mlp.json`, compiled in: what an installed binary uses when no weights
/// file is found on disk.
pub const EMBEDDED_MLP_JSON: &str = include_str!("../../models/fall-mlp.json");

/// The committed `models/fall-mlp-paper.json` (the paper's 34-20-20-2 on box keypoints), compiled in.
pub const EMBEDDED_PAPER_MLP_JSON: &str = include_str!("../../models/fall-mlp-paper.json");

/// One fully connected layer: `out = weights · in + bias`, `weights` is `outputs × inputs`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DenseLayer {
    /// Row `o` holds the weights of output `o`.
    pub weights: Vec<Vec<f32>>,
    /// One bias per output.
    pub bias: Vec<f32>,
}

impl DenseLayer {
    fn apply(&self, input: &[f32], relu: bool) -> Vec<f32> {
        self.weights
            .iter()
            .zip(&self.bias)
            .map(|(row, b)| {
                let z = row.iter().zip(input).map(|(w, x)| w * x).sum::<f32>() + b;
                if relu { z.max(0.0) } else { z }
            })
            .collect()
    }
}

/// The trained classifier: normalisation, layers and a free-form record of how it was trained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FallMlp {
    /// [`MLP_FORMAT`] (or the older [`MLP_FORMAT_V1`]).
    pub format: String,
    /// What the network reads (files without the field: the paper's box-normalised keypoints).
    #[serde(default)]
    pub inputs: MlpInputs,
    /// Minimum keypoint score for a keypoint to be used (others are set to the box centre).
    pub keypoint_score_threshold: f32,
    /// Minimum person score for a verdict (on a person wholly in the frame; see
    /// `cut_verdict_score_threshold` for persons the frame's edge cuts).
    pub verdict_score_threshold: f32,
    /// Minimum person score for a verdict on a person the frame's edge cuts
    /// ([`Person::is_cut_by_frame`]), who shows too little of the body to be judged from the
    /// posture when the detection is unsure; the stricter of this and `verdict_score_threshold`
    /// applies (`None`, files without it: the whole-person score).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cut_verdict_score_threshold: Option<f32>,
    /// Per-feature mean of the training features (before standardisation).
    pub feature_mean: Vec<f32>,
    /// Per-feature standard deviation of the training features (before standardisation).
    pub feature_std: Vec<f32>,
    /// The layers, inputs → hidden … → 2 (the paper: 34→20, 20→20, 20→2).
    pub layers: Vec<DenseLayer>,
    /// How the weights were made (data, split, seed, metrics); not used for inference.
    #[serde(default)]
    pub training: serde_json::Value,
}

/// The box-normalised features of a person, before standardisation (see the module docs).
///
/// ```
/// use omobot_core::{BoxXyxy, Keypoint, Person};
/// use omobot_vision::box_normalised_features;
/// let mut kp = [Keypoint { x: 0.0, y: 0.0, score: 0.1 }; 17];
/// kp[0] = Keypoint { x: 150.0, y: 100.0, score: 0.9 };
/// let p = Person { bbox: BoxXyxy { x1: 100.0, y1: 100.0, x2: 200.0, y2: 300.0 }, score: 0.9, keypoints: kp };
/// let f = box_normalised_features(&p, 0.5);
/// assert_eq!(f.len(), 34);
/// assert!((f[0] - 0.0).abs() < 1e-6 && (f[1] + 0.5).abs() < 1e-6); // nose at the top centre
/// assert_eq!(f[2], 0.0); // a low-score keypoint is the box centre
/// ```
pub fn box_normalised_features(person: &Person, keypoint_score_threshold: f32) -> [f32; MLP_INPUTS] {
    let b = person.bbox;
    let (cx, cy) = (0.5 * (b.x1 + b.x2), 0.5 * (b.y1 + b.y2));
    let s = b.width().max(b.height()).max(1.0);
    let mut out = [0.0f32; MLP_INPUTS];
    for (i, k) in person.keypoints.iter().enumerate() {
        let usable = k.score >= keypoint_score_threshold && k.x.is_finite() && k.y.is_finite();
        if usable {
            out[2 * i] = (k.x - cx) / s;
            out[2 * i + 1] = (k.y - cy) / s;
        }
    }
    out
}

fn softmax2(logits: &[f32]) -> [f32; 2] {
    let m = logits[0].max(logits[1]);
    let e0 = (logits[0] - m).exp();
    let e1 = (logits[1] - m).exp();
    [e0 / (e0 + e1), e1 / (e0 + e1)]
}

impl FallMlp {
    /// Checks the format tag, that the layers chain from the inputs' count to 2 within
    /// [`MAX_HIDDEN_LAYERS`] × [`MAX_LAYER_WIDTH`], and that every number is finite.
    pub fn validate(&self) -> Result<(), VisionError> {
        let bad = |m: String| Err(VisionError::InvalidClassifier(m));
        if self.format != MLP_FORMAT && !(self.format == MLP_FORMAT_V1 && self.inputs == MlpInputs::BoxKeypoints) {
            return bad(format!("format is `{}`, expected `{MLP_FORMAT}` (or `{MLP_FORMAT_V1}` with box keypoints)", self.format));
        }
        let n_inputs = self.inputs.count();
        if self.feature_mean.len() != n_inputs || self.feature_std.len() != n_inputs {
            return bad(format!("feature_mean and feature_std must have {n_inputs} values ({} inputs)", self.inputs.name()));
        }
        if self.feature_std.iter().any(|s| !(s.is_finite() && *s > 0.0)) || self.feature_mean.iter().any(|m| !m.is_finite()) {
            return bad("feature_mean must be finite and feature_std finite and positive".into());
        }
        if let Some(t) = self.cut_verdict_score_threshold
            && !(0.0..=1.0).contains(&t)
        {
            return bad(format!("cut verdict score {t} is not in [0, 1]"));
        }
        if self.layers.is_empty() || self.layers.len() > MAX_HIDDEN_LAYERS + 1 {
            return bad(format!("{} layers; 1..={} expected", self.layers.len(), MAX_HIDDEN_LAYERS + 1));
        }
        let mut n_in = n_inputs;
        for (i, layer) in self.layers.iter().enumerate() {
            let n_out = layer.bias.len();
            let last = i + 1 == self.layers.len();
            if (last && n_out != 2) || n_out == 0 || n_out > MAX_LAYER_WIDTH {
                return bad(format!("layer {i} has {n_out} outputs; hidden layers 1..={MAX_LAYER_WIDTH}, the last 2"));
            }
            if layer.weights.len() != n_out || layer.weights.iter().any(|r| r.len() != n_in) {
                return bad(format!("layer {i} must be {n_out}×{n_in} with {n_out} biases"));
            }
            if layer.weights.iter().flatten().chain(&layer.bias).any(|v| !v.is_finite()) {
                return bad(format!("layer {i} has a non-finite weight"));
            }
            n_in = n_out;
        }
        for t in [self.keypoint_score_threshold, self.verdict_score_threshold] {
            if !(0.0..=1.0).contains(&t) {
                return bad(format!("threshold {t} is not in [0, 1]"));
            }
        }
        Ok(())
    }

    /// The layer sizes, inputs first (the paper's: `[34, 20, 20, 2]`).
    pub fn architecture(&self) -> Vec<usize> {
        std::iter::once(self.inputs.count()).chain(self.layers.iter().map(|l| l.bias.len())).collect()
    }

    /// Parses and validates a weights file's text.
    pub fn from_json(text: &str) -> Result<Self, VisionError> {
        let mlp: Self = serde_json::from_str(text)?;
        mlp.validate()?;
        Ok(mlp)
    }

    /// Reads and validates a weights file (a regular file of at most
    /// [`omobot_core::MAX_CONFIG_FILE_BYTES`]).
    pub fn load(path: &Path) -> Result<Self, VisionError> {
        let text = omobot_core::read_bounded_text(path, omobot_core::MAX_CONFIG_FILE_BYTES)
            .map_err(|source| VisionError::ClassifierRead { path: path.to_path_buf(), source })?;
        Self::from_json(&text)
    }

    /// Writes the weights file (pretty JSON).
    pub fn save(&self, path: &Path) -> Result<(), VisionError> {
        let text = serde_json::to_string_pretty(self)?;
        omobot_core::write_whole(path, (text + "\n").as_bytes())
            .map_err(|source| VisionError::ClassifierFile { path: path.to_path_buf(), source })
    }

    /// Standardises features ([`MlpInputs::extract`]) with the training set's mean and deviation.
    pub fn standardise(&self, mut features: Vec<f32>) -> Vec<f32> {
        for ((v, m), s) in features.iter_mut().zip(&self.feature_mean).zip(&self.feature_std) {
            *v = (*v - m) / s;
        }
        features
    }

    /// The standardised network input for a person.
    pub fn features(&self, person: &Person) -> Vec<f32> {
        self.standardise(self.inputs.extract(person, self.keypoint_score_threshold))
    }

    /// Class probabilities `[not fallen, fallen]` for a standardised input.
    pub fn probabilities(&self, features: &[f32]) -> [f32; 2] {
        let mut a = features.to_vec();
        let last = self.layers.len().saturating_sub(1);
        for (i, layer) in self.layers.iter().enumerate() {
            a = layer.apply(&a, i < last);
        }
        if a.len() == 2 { softmax2(&a) } else { [1.0, 0.0] }
    }

    /// The probability that a person has fallen (whatever its detection score).
    pub fn fall_probability(&self, person: &Person) -> f32 {
        self.probabilities(&self.features(person))[1]
    }
}

impl FallMlp {
    /// The minimum person score for a verdict on a cut person: the stricter of the two scores.
    pub fn cut_verdict_score(&self) -> f32 {
        self.cut_verdict_score_threshold.unwrap_or(self.verdict_score_threshold).max(self.verdict_score_threshold)
    }
}

impl FallClassifier for FallMlp {
    fn classify(&self, person: &Person) -> Verdict {
        if person.score.is_nan() || person.score < self.verdict_score_threshold {
            return Verdict::NotJudged;
        }
        if self.fall_probability(person) > 0.5 { Verdict::Fallen } else { Verdict::NotFallen }
    }

    fn classify_framed(&self, person: &Person, cut_by_frame: bool) -> Verdict {
        if cut_by_frame && (person.score.is_nan() || person.score < self.cut_verdict_score()) {
            return Verdict::NotJudged;
        }
        self.classify(person)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use omobot_core::{BoxXyxy, Keypoint};

    fn tiny() -> FallMlp {
        // Output "fallen" logit = feature 0 (standardised), everything else zero: a hand-built net.
        let mut l1 = DenseLayer { weights: vec![vec![0.0; 34]; 20], bias: vec![0.0; 20] };
        l1.weights[0][0] = 1.0;
        let mut l2 = DenseLayer { weights: vec![vec![0.0; 20]; 20], bias: vec![0.0; 20] };
        l2.weights[0][0] = 1.0;
        let mut l3 = DenseLayer { weights: vec![vec![0.0; 20]; 2], bias: vec![0.0; 2] };
        l3.weights[1][0] = 10.0;
        l3.bias[1] = -1.0;
        FallMlp {
            format: MLP_FORMAT.into(),
            inputs: MlpInputs::BoxKeypoints,
            keypoint_score_threshold: 0.5,
            verdict_score_threshold: 0.5,
            cut_verdict_score_threshold: None,
            feature_mean: vec![0.0; 34],
            feature_std: vec![1.0; 34],
            layers: vec![l1, l2, l3],
            training: serde_json::Value::Null,
        }
    }

    fn person(nose_x: f32, score: f32) -> Person {
        let mut kp = [Keypoint::default(); 17];
        kp[0] = Keypoint { x: nose_x, y: 50.0, score: 0.9 };
        Person { bbox: BoxXyxy { x1: 0.0, y1: 0.0, x2: 100.0, y2: 100.0 }, score, keypoints: kp }
    }

    #[test]
    fn forward_pass_matches_hand_computation() {
        let m = tiny();
        // nose at x = 100 → feature (100 − 50)/100 = 0.5 → logits [0, 10·0.5 − 1 = 4].
        let p = m.fall_probability(&person(100.0, 0.9));
        let expected = 1.0 / (1.0 + (-4.0f32).exp());
        assert!((p - expected).abs() < 1e-6);
        assert_eq!(m.classify(&person(100.0, 0.9)), Verdict::Fallen);
        assert_eq!(m.classify(&person(0.0, 0.9)), Verdict::NotFallen);
        assert_eq!(m.classify(&person(100.0, 0.3)), Verdict::NotJudged);
        assert_eq!(m.classify(&person(100.0, f32::NAN)), Verdict::NotJudged);
    }

    #[test]
    fn cut_persons_need_the_cut_verdict_score() {
        let mut m = tiny();
        m.verdict_score_threshold = 0.3;
        m.cut_verdict_score_threshold = Some(0.6);
        let p = person(100.0, 0.45);
        assert_eq!(m.classify(&p), Verdict::Fallen);
        assert_eq!(m.classify_framed(&p, false), Verdict::Fallen);
        assert_eq!(m.classify_framed(&p, true), Verdict::NotJudged);
        assert_eq!(m.classify_framed(&person(100.0, 0.7), true), Verdict::Fallen);
        assert_eq!(m.classify_framed(&person(0.0, 0.7), true), Verdict::NotFallen);
        // Never laxer than the whole-person score.
        m.cut_verdict_score_threshold = Some(0.1);
        assert_eq!(m.cut_verdict_score(), 0.3);
        m.cut_verdict_score_threshold = Some(1.5);
        assert!(m.validate().is_err());
        // Files without the field: the whole-person score; with it: read.
        m.cut_verdict_score_threshold = None;
        let text = serde_json::to_string(&m).unwrap();
        assert!(!text.contains("cut_verdict_score_threshold"), "{text}");
        let old = FallMlp::from_json(&text).unwrap();
        assert_eq!(old.cut_verdict_score(), 0.3);
        assert_eq!(old.classify_framed(&p, true), Verdict::Fallen);
        let with = text.replacen('{', "{\"cut_verdict_score_threshold\":0.6,", 1);
        assert_eq!(FallMlp::from_json(&with).unwrap().cut_verdict_score_threshold, Some(0.6));
        let bad = text.replacen('{', "{\"cut_verdict_score_threshold\":2.0,", 1);
        assert!(FallMlp::from_json(&bad).is_err());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.json");
        let m = FallMlp { cut_verdict_score_threshold: Some(0.7), ..tiny() };
        m.save(&path).unwrap();
        assert_eq!(FallMlp::load(&path).unwrap(), m);
    }

    #[test]
    fn json_round_trip_and_validation() {
        let m = tiny();
        let text = serde_json::to_string(&m).unwrap();
        assert_eq!(FallMlp::from_json(&text).unwrap(), m);
        let mut bad = m.clone();
        bad.layers[1].weights.pop();
        assert!(matches!(bad.validate(), Err(VisionError::InvalidClassifier(_))));
        let mut nan = m.clone();
        nan.feature_std[3] = 0.0;
        assert!(nan.validate().is_err());
        assert!(FallMlp::from_json("{\"format\": 3}").is_err());
        assert!(FallMlp::from_json("not json").is_err());
        // A v1 file (no `inputs`) reads as box keypoints; v1 cannot claim other inputs.
        let v1 = text.replace(MLP_FORMAT, MLP_FORMAT_V1).replace("\"inputs\":\"box_keypoints\",", "");
        assert_eq!(FallMlp::from_json(&v1).unwrap().inputs, MlpInputs::BoxKeypoints);
        let mut posture = m.clone();
        posture.inputs = MlpInputs::Posture;
        assert!(posture.validate().is_ok(), "34 posture inputs fit the same layers");
        posture.format = MLP_FORMAT_V1.into();
        assert!(posture.validate().is_err());
        // Posture + limb inputs need a first layer of that width.
        let mut limbs = m.clone();
        limbs.inputs = MlpInputs::PostureLimbs;
        assert!(limbs.validate().is_err(), "34-wide first layer for 59 inputs");
        limbs.feature_mean = vec![0.0; POSTURE_LIMB_INPUTS];
        limbs.feature_std = vec![1.0; POSTURE_LIMB_INPUTS];
        limbs.layers[0].weights = vec![vec![0.0; POSTURE_LIMB_INPUTS]; 20];
        assert!(limbs.validate().is_ok());
        let text = serde_json::to_string(&limbs).unwrap();
        assert!(text.contains("\"inputs\":\"posture_limbs\""));
        assert_eq!(FallMlp::from_json(&text).unwrap(), limbs);
        assert_eq!(limbs.architecture(), vec![POSTURE_LIMB_INPUTS, 20, 20, 2]);
        let mut wide = m.clone();
        wide.layers[0] = DenseLayer { weights: vec![vec![0.0; 34]; MAX_LAYER_WIDTH + 1], bias: vec![0.0; MAX_LAYER_WIDTH + 1] };
        assert!(wide.validate().is_err());
        assert_eq!(m.architecture(), MLP_ARCHITECTURE.to_vec());
    }

    proptest::proptest! {
        #[test]
        fn weights_parser_never_panics(s in "\\PC{0,300}") {
            let _ = FallMlp::from_json(&s);
        }

        #[test]
        fn classify_never_panics_on_odd_persons(x in proptest::num::f32::ANY, score in proptest::num::f32::ANY) {
            let mut p = person(x, score);
            p.bbox.x2 = x;
            let _ = tiny().classify(&p);
        }
    }

    #[test]
    fn features_ignore_position_and_scale() {
        let mut a = person(80.0, 0.9);
        let f1 = box_normalised_features(&a, 0.5);
        // Move and double the person: same features.
        a.bbox = BoxXyxy { x1: 300.0, y1: 100.0, x2: 500.0, y2: 300.0 };
        a.keypoints[0] = Keypoint { x: 300.0 + 160.0, y: 200.0, score: 0.9 };
        let f2 = box_normalised_features(&a, 0.5);
        for (x, y) in f1.iter().zip(&f2) {
            assert!((x - y).abs() < 1e-6);
        }
    }
}
