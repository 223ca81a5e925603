//! Training of the fall MLP ([`omobot_vision::FallMlp`], two hidden layers of 20 as in the paper,
//! on any input set of [`MlpInputs`]): full-batch Adam on the softmax cross-entropy with an L2
//! penalty, He-initialised from a seed, with early stopping on the validation loss (the weights of
//! the best validation epoch are kept). Augmentation works on the detected persons before their
//! features are taken: a left↔right mirror, copies with keypoints dropped, turned in the image
//! plane and re-viewed from other cameras (`augment`). The numerics are
//! `ndarray` matrix products; the whole run is deterministic for a seed.

mod augment;

use ndarray::{Array1, Array2, Axis};
use omobot_core::Person;
use omobot_vision::{DenseLayer, FallMlp, MLP_ARCHITECTURE, MLP_FORMAT, MlpInputs};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::standardise::Standardiser;

/// Errors from training.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TrainError {
    /// The training or validation set is empty or has only one class.
    #[error("training data: {0}")]
    Data(String),
    /// A hyper-parameter is out of range.
    #[error("training parameter: {0}")]
    Parameter(String),
}

/// One labelled person: a detection and its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingExample {
    /// The detected person (box and keypoints, in its image's pixels).
    pub person: Person,
    /// The person has fallen.
    pub fallen: bool,
    /// Width and height of the image the person was seen in, pixels (needed to re-view it from
    /// another camera; `None`: never re-viewed).
    pub image_size_px: Option<(u32, u32)>,
}

/// Hyper-parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Seed of the weight initialisation.
    pub seed: u64,
    /// Adam step size.
    pub learning_rate: f64,
    /// Upper bound on epochs (full passes).
    pub max_epochs: usize,
    /// Stop after this many epochs without a better validation loss.
    pub patience: usize,
    /// L2 penalty on the weights (not the biases).
    pub weight_decay: f64,
    /// Add each training example mirrored left↔right (x negated, left and right keypoints swapped).
    pub mirror: bool,
    /// Extra copies of each training example (and its mirror) with keypoints dropped at random.
    pub dropout_copies: usize,
    /// Chance that a keypoint is dropped (its score set to 0) in those copies.
    pub dropout_probability: f64,
    /// Extra copies of each training example (and its mirror) turned about the box centre by a
    /// uniform angle within ±`max_rotation_rad` (a camera's roll).
    pub rotation_copies: usize,
    /// Largest turn of those copies, radians.
    pub max_rotation_rad: f64,
    /// Extra copies of each training example (and its mirror) seen from a random other camera:
    /// height, distance, pitch and the person's heading on the floor (the re-view of `mlp_train/augment.rs`).
    pub camera_copies: usize,
    /// Horizontal field of view assumed for the photos when re-viewing, radians.
    pub camera_hfov_rad: f64,
    /// What the network reads.
    pub inputs: MlpInputs,
    /// Keypoint score threshold stored with the model (the rules classifier's, 0.5).
    pub keypoint_score_threshold: f32,
    /// Person score threshold stored with the model (0.5).
    pub verdict_score_threshold: f32,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            seed: 42,
            learning_rate: 0.003,
            max_epochs: 4000,
            patience: 300,
            weight_decay: 1e-4,
            mirror: true,
            dropout_copies: 2,
            dropout_probability: 0.15,
            rotation_copies: 0,
            max_rotation_rad: 0.5,
            camera_copies: 0,
            camera_hfov_rad: 1.0352,
            inputs: MlpInputs::BoxKeypoints,
            keypoint_score_threshold: 0.5,
            verdict_score_threshold: 0.5,
        }
    }
}

/// What happened during training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Epoch (1-based) whose weights were kept.
    pub best_epoch: usize,
    /// Epochs run before stopping.
    pub epochs_run: usize,
    /// Training loss at the best epoch.
    pub train_loss: f64,
    /// Validation loss at the best epoch.
    pub val_loss: f64,
    /// (train loss, validation loss) per epoch.
    pub history: Vec<(f64, f64)>,
}

struct Net {
    w: Vec<Array2<f64>>,
    b: Vec<Array1<f64>>,
}

struct Cache {
    a: Vec<Array2<f64>>, // inputs to each layer (a[0] = X)
    z: Vec<Array2<f64>>, // pre-activations
}

fn softmax_rows(z: &Array2<f64>) -> Array2<f64> {
    let mut p = z.clone();
    for mut row in p.axis_iter_mut(Axis(0)) {
        let m = row.fold(f64::MIN, |a, &b| a.max(b));
        row.mapv_inplace(|v| (v - m).exp());
        let s = row.sum();
        row.mapv_inplace(|v| v / s);
    }
    p
}

impl Net {
    fn init(seed: u64, n_inputs: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut w = Vec::new();
        let mut b = Vec::new();
        let mut sizes = MLP_ARCHITECTURE;
        sizes[0] = n_inputs;
        for pair in sizes.windows(2) {
            let (n_in, n_out) = (pair[0], pair[1]);
            let std = (2.0 / n_in as f64).sqrt();
            w.push(Array2::from_shape_fn((n_out, n_in), |_| std * rng.sample::<f64, _>(StandardNormal)));
            b.push(Array1::zeros(n_out));
        }
        Self { w, b }
    }

    fn forward(&self, x: &Array2<f64>) -> (Array2<f64>, Cache) {
        let mut a = vec![x.clone()];
        let mut z = Vec::new();
        let last = self.w.len() - 1;
        for (i, (w, b)) in self.w.iter().zip(&self.b).enumerate() {
            let zi = a[i].dot(&w.t()) + b;
            let ai = if i < last { zi.mapv(|v| v.max(0.0)) } else { zi.clone() };
            z.push(zi);
            a.push(ai);
        }
        let logits = a.pop().unwrap_or_else(|| Array2::zeros((x.nrows(), 2)));
        (softmax_rows(&logits), Cache { a, z })
    }

    fn loss(&self, x: &Array2<f64>, y: &Array2<f64>) -> f64 {
        let (p, _) = self.forward(x);
        cross_entropy(&p, y)
    }
}

fn cross_entropy(p: &Array2<f64>, y: &Array2<f64>) -> f64 {
    let n = p.nrows().max(1) as f64;
    -(p.mapv(|v| v.max(1e-12).ln()) * y).sum() / n
}

struct Adam {
    m_w: Vec<Array2<f64>>,
    v_w: Vec<Array2<f64>>,
    m_b: Vec<Array1<f64>>,
    v_b: Vec<Array1<f64>>,
    t: i32,
}

impl Adam {
    fn new(net: &Net) -> Self {
        Self {
            m_w: net.w.iter().map(|w| Array2::zeros(w.raw_dim())).collect(),
            v_w: net.w.iter().map(|w| Array2::zeros(w.raw_dim())).collect(),
            m_b: net.b.iter().map(|b| Array1::zeros(b.raw_dim())).collect(),
            v_b: net.b.iter().map(|b| Array1::zeros(b.raw_dim())).collect(),
            t: 0,
        }
    }

    fn step(&mut self, net: &mut Net, gw: &[Array2<f64>], gb: &[Array1<f64>], lr: f64) {
        const B1: f64 = 0.9;
        const B2: f64 = 0.999;
        const EPS: f64 = 1e-8;
        self.t += 1;
        let c1 = 1.0 - B1.powi(self.t);
        let c2 = 1.0 - B2.powi(self.t);
        for i in 0..net.w.len() {
            self.m_w[i] = &self.m_w[i] * B1 + &gw[i] * (1.0 - B1);
            self.v_w[i] = &self.v_w[i] * B2 + &gw[i].mapv(|g| g * g) * (1.0 - B2);
            let upd = ndarray::Zip::from(&self.m_w[i]).and(&self.v_w[i]).map_collect(|m, v| lr * (m / c1) / ((v / c2).sqrt() + EPS));
            net.w[i] -= &upd;
            self.m_b[i] = &self.m_b[i] * B1 + &gb[i] * (1.0 - B1);
            self.v_b[i] = &self.v_b[i] * B2 + &gb[i].mapv(|g| g * g) * (1.0 - B2);
            let upd = ndarray::Zip::from(&self.m_b[i]).and(&self.v_b[i]).map_collect(|m, v| lr * (m / c1) / ((v / c2).sqrt() + EPS));
            net.b[i] -= &upd;
        }
    }
}

fn gradients(net: &Net, x: &Array2<f64>, y: &Array2<f64>, weight_decay: f64) -> (f64, Vec<Array2<f64>>, Vec<Array1<f64>>) {
    let (p, cache) = net.forward(x);
    let loss = cross_entropy(&p, y);
    let n = x.nrows().max(1) as f64;
    let layers = net.w.len();
    let mut gw = vec![Array2::zeros((0, 0)); layers];
    let mut gb = vec![Array1::zeros(0); layers];
    let mut dz = (&p - y) / n;
    for i in (0..layers).rev() {
        gw[i] = dz.t().dot(&cache.a[i]) + &net.w[i] * weight_decay;
        gb[i] = dz.sum_axis(Axis(0));
        if i > 0 {
            let da = dz.dot(&net.w[i]);
            dz = da * cache.z[i - 1].mapv(|v| if v > 0.0 { 1.0 } else { 0.0 });
        }
    }
    (loss, gw, gb)
}

/// COCO keypoint pairs swapped by a left↔right mirror.
const MIRROR_PAIRS: [(usize, usize); 8] = [(1, 2), (3, 4), (5, 6), (7, 8), (9, 10), (11, 12), (13, 14), (15, 16)];

/// The person seen in a mirror about x = 0: x negated (box and keypoints), left and right keypoints
/// swapped.
///
/// ```
/// use omobot_core::{BoxXyxy, Keypoint, Person};
/// use omobot_eval::mirrored;
/// let mut kp = [Keypoint::default(); 17];
/// kp[5] = Keypoint { x: 30.0, y: 10.0, score: 0.9 }; // left shoulder
/// let p = Person { bbox: BoxXyxy { x1: 10.0, y1: 0.0, x2: 50.0, y2: 80.0 }, score: 0.9, keypoints: kp };
/// let m = mirrored(&p);
/// assert_eq!(m.keypoints[6].x, -30.0); // now the right shoulder, mirrored
/// assert_eq!((m.bbox.x1, m.bbox.x2), (-50.0, -10.0));
/// ```
pub fn mirrored(person: &Person) -> Person {
    let mut p = person.clone();
    p.bbox.x1 = -person.bbox.x2;
    p.bbox.x2 = -person.bbox.x1;
    for k in &mut p.keypoints {
        k.x = -k.x;
    }
    for (a, b) in MIRROR_PAIRS {
        p.keypoints.swap(a, b);
    }
    p
}

/// The training persons with the configured augmentation (mirror, keypoint dropout), seeded.
fn augmented(train: &[TrainingExample], config: &TrainConfig) -> Vec<TrainingExample> {
    let mut base: Vec<TrainingExample> = train.to_vec();
    if config.mirror {
        base.extend(train.iter().map(|e| TrainingExample { person: mirrored(&e.person), ..e.clone() }));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x5eed_d809);
    let mut out = base.clone();
    for _ in 0..config.dropout_copies {
        for e in &base {
            let mut person = e.person.clone();
            for k in &mut person.keypoints {
                if rng.random_bool(config.dropout_probability.clamp(0.0, 1.0)) {
                    k.score = 0.0;
                }
            }
            out.push(TrainingExample { person, ..e.clone() });
        }
    }
    // Own stream: models trained without these copies stay as they were.
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x0a11_9e0d);
    let max_turn = config.max_rotation_rad.abs();
    for e in &base {
        for _ in 0..config.rotation_copies {
            let angle = if max_turn > 0.0 { rng.random_range(-max_turn..=max_turn) } else { 0.0 };
            out.push(TrainingExample { person: augment::rotated(&e.person, angle), ..e.clone() });
        }
    }
    for e in &base {
        let Some(size) = e.image_size_px else { continue };
        for _ in 0..config.camera_copies {
            if let Some(person) = augment::reviewed(&e.person, size, e.fallen, config.camera_hfov_rad, &mut rng) {
                out.push(TrainingExample { person, ..e.clone() });
            }
        }
    }
    out
}

/// Features and labels of a set, unstandardised.
fn features_of(examples: &[TrainingExample], config: &TrainConfig) -> Vec<(Vec<f32>, bool)> {
    examples.iter().map(|e| (config.inputs.extract(&e.person, config.keypoint_score_threshold), e.fallen)).collect()
}

fn matrices(examples: &[(Vec<f32>, bool)], standardiser: &Standardiser) -> (Array2<f64>, Array2<f64>) {
    let x = Array2::from_shape_fn((examples.len(), standardiser.len()), |(r, c)| standardiser.value(c, examples[r].0[c]));
    let y = Array2::from_shape_fn((examples.len(), 2), |(r, c)| if (c == 1) == examples[r].1 { 1.0 } else { 0.0 });
    (x, y)
}

fn check_data(name: &str, examples: &[(Vec<f32>, bool)]) -> Result<(), TrainError> {
    if examples.is_empty() {
        return Err(TrainError::Data(format!("the {name} set is empty")));
    }
    if examples.iter().any(|e| e.0.iter().any(|f| !f.is_finite())) {
        return Err(TrainError::Data(format!("the {name} set has a non-finite feature")));
    }
    Ok(())
}

/// Trains the MLP on `train`, stopping early on the loss over `val`.
pub fn train_mlp(train: &[TrainingExample], val: &[TrainingExample], config: &TrainConfig) -> Result<(FallMlp, TrainReport), TrainError> {
    if train.is_empty() || val.is_empty() {
        return Err(TrainError::Data(format!("the {} set is empty", if train.is_empty() { "training" } else { "validation" })));
    }
    let positives = train.iter().filter(|e| e.fallen).count();
    if positives == 0 || positives == train.len() {
        return Err(TrainError::Data("the training set has only one class".into()));
    }
    if !(config.learning_rate.is_finite() && config.learning_rate > 0.0) || config.max_epochs == 0 || !config.weight_decay.is_finite() {
        return Err(TrainError::Parameter("learning rate must be > 0, max epochs ≥ 1, weight decay finite".into()));
    }
    let train = features_of(&augmented(train, config), config);
    let val = features_of(val, config);
    check_data("training", &train)?;
    check_data("validation", &val)?;
    let n_inputs = config.inputs.count();
    let standardiser = Standardiser::fit(train.iter().map(|e| e.0.as_slice()), n_inputs)
        .ok_or_else(|| TrainError::Data(format!("the training features are not {n_inputs} values each")))?;
    let (xt, yt) = matrices(&train, &standardiser);
    let (xv, yv) = matrices(&val, &standardiser);
    let mut net = Net::init(config.seed, n_inputs);
    let mut adam = Adam::new(&net);
    let mut best = (f64::INFINITY, 0usize, 0.0f64, net.w.clone(), net.b.clone());
    let mut history = Vec::new();
    for epoch in 1..=config.max_epochs {
        let (train_loss, gw, gb) = gradients(&net, &xt, &yt, config.weight_decay);
        adam.step(&mut net, &gw, &gb, config.learning_rate);
        let val_loss = net.loss(&xv, &yv);
        history.push((train_loss, val_loss));
        if val_loss < best.0 {
            best = (val_loss, epoch, train_loss, net.w.clone(), net.b.clone());
        } else if epoch - best.1 >= config.patience {
            break;
        }
    }
    let (val_loss, best_epoch, train_loss, w, b) = best;
    let layers = w
        .iter()
        .zip(&b)
        .map(|(w, b)| DenseLayer {
            weights: w.outer_iter().map(|r| r.iter().map(|&v| v as f32).collect()).collect(),
            bias: b.iter().map(|&v| v as f32).collect(),
        })
        .collect();
    let mlp = FallMlp {
        format: MLP_FORMAT.into(),
        inputs: config.inputs,
        keypoint_score_threshold: config.keypoint_score_threshold,
        verdict_score_threshold: config.verdict_score_threshold,
        cut_verdict_score_threshold: None,
        feature_mean: standardiser.mean_f32(),
        feature_std: standardiser.std_f32(),
        layers,
        training: serde_json::Value::Null,
    };
    let epochs_run = history.len();
    Ok((mlp, TrainReport { best_epoch, epochs_run, train_loss, val_loss, history }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use omobot_core::{BoxXyxy, Keypoint};

    fn example(rng: &mut ChaCha8Rng, fallen: bool) -> TrainingExample {
        let noise = rand_distr::Normal::new(0.0, 3.0).unwrap();
        let mut kp = [Keypoint::default(); 17];
        for (i, k) in kp.iter_mut().enumerate() {
            // Fallen: keypoints spread along x; upright: along y.
            let along = 100.0 * i as f64 / 17.0;
            let (x, y) = if fallen { (along, 50.0) } else { (50.0, along) };
            let mut n = || rand_distr::Distribution::sample(&noise, rng);
            *k = Keypoint { x: (x + n()) as f32, y: (y + n()) as f32, score: 0.9 };
        }
        TrainingExample {
            person: Person { bbox: BoxXyxy { x1: 0.0, y1: 0.0, x2: 100.0, y2: 100.0 }, score: 0.9, keypoints: kp },
            fallen,
            image_size_px: Some((200, 200)),
        }
    }

    fn set(seed: u64, n: usize) -> Vec<TrainingExample> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|i| example(&mut rng, i.is_multiple_of(2))).collect()
    }

    #[test]
    fn learns_a_separable_problem_deterministically() {
        for inputs in [MlpInputs::BoxKeypoints, MlpInputs::Posture, MlpInputs::PostureLimbs] {
            let cfg = TrainConfig { max_epochs: 300, patience: 50, inputs, ..Default::default() };
            let (mlp, report) = train_mlp(&set(1, 200), &set(2, 60), &cfg).unwrap();
            assert!(mlp.validate().is_ok());
            assert_eq!(mlp.inputs, inputs);
            assert!(report.val_loss < 0.1, "{inputs:?}: val loss {}", report.val_loss);
            let (again, report2) = train_mlp(&set(1, 200), &set(2, 60), &cfg).unwrap();
            assert_eq!(mlp, again);
            assert_eq!(report, report2);
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let cfg = TrainConfig::default();
        let data = features_of(&set(3, 20), &cfg);
        let standardiser = Standardiser::fit(data.iter().map(|e| e.0.as_slice()), cfg.inputs.count()).unwrap();
        let (x, y) = matrices(&data, &standardiser);
        let mut net = Net::init(7, cfg.inputs.count());
        let (_, gw, _) = gradients(&net, &x, &y, 0.0);
        for (layer, r, c) in [(0usize, 3usize, 5usize), (1, 2, 7), (2, 1, 4)] {
            let h = 1e-6;
            net.w[layer][[r, c]] += h;
            let up = net.loss(&x, &y);
            net.w[layer][[r, c]] -= 2.0 * h;
            let down = net.loss(&x, &y);
            net.w[layer][[r, c]] += h;
            let numeric = (up - down) / (2.0 * h);
            assert!((numeric - gw[layer][[r, c]]).abs() < 1e-6, "layer {layer}: {numeric} vs {}", gw[layer][[r, c]]);
        }
    }

    #[test]
    fn geometric_copies_are_added_and_seeded() {
        let cfg = TrainConfig { mirror: true, dropout_copies: 1, rotation_copies: 2, camera_copies: 3, ..Default::default() };
        let train = set(5, 10);
        let out = augmented(&train, &cfg);
        // 20 with mirrors, 20 dropout copies, 40 turned, up to 60 re-viewed.
        assert!(out.len() > 80 + 40 && out.len() <= 140, "{} copies", out.len());
        assert_eq!(out, augmented(&train, &cfg));
        // Without the new copies nothing changes (same stream for the dropout copies).
        let plain = TrainConfig { rotation_copies: 0, camera_copies: 0, ..cfg };
        assert_eq!(&out[..40], &augmented(&train, &plain)[..]);
        // No image size: no re-views.
        let unsized_: Vec<_> = train.iter().map(|e| TrainingExample { image_size_px: None, ..e.clone() }).collect();
        assert_eq!(augmented(&unsized_, &cfg).len(), 80);
        // Labels travel with their copies: the turned block holds two copies of each base example in order.
        for (i, e) in out[40..80].iter().enumerate() {
            assert_eq!(e.fallen, out[i / 2].fallen);
        }
    }

    #[test]
    fn mirror_twice_is_the_identity() {
        let e = set(4, 1).remove(0);
        assert_eq!(mirrored(&mirrored(&e.person)), e.person);
    }

    #[test]
    fn refuses_bad_data() {
        assert!(matches!(train_mlp(&[], &set(1, 4), &TrainConfig::default()), Err(TrainError::Data(_))));
        let one_class: Vec<_> = set(1, 10).into_iter().filter(|e| e.fallen).collect();
        assert!(train_mlp(&one_class, &set(2, 4), &TrainConfig::default()).is_err());
    }
}
