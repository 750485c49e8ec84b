//! Training with teacher-forced windows in shuffled mini-batches (strategy (a), the default):
//! each window's object offsets are the ground truth, its last `masked` frames hidden from the
//! decoder and predicted. AdamW with PyTorch's epsilon.

use burn::optim::{AdamWConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use h2oca_data::normalise::Normaliser;
use h2oca_data::windows::{WindowSet, Windows};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::loss::LossConfig;
use crate::{H2oca, H2ocaConfig, Prediction};

/// Every training setting; the defaults are the thesis's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    pub model: H2ocaConfig,
    pub loss: LossConfig,
    pub epochs: usize,
    pub batch_size: usize,
    pub learning_rate: f64,
    pub weight_decay: f64,
    pub beta_1: f64,
    pub beta_2: f64,
    /// PyTorch's AdamW default (burn's own is 1e-5).
    pub epsilon: f64,
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            model: H2ocaConfig::default(),
            loss: LossConfig::default(),
            epochs: 20,
            batch_size: 64,
            learning_rate: 1e-4,
            weight_decay: 1e-4,
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-8,
            seed: 0,
        }
    }
}

/// One batch on a device: inputs (normalised) and targets (raw offsets). The network works
/// in normalised units on both sides: its outputs are mapped back to offsets with the object
/// channels' statistics before the loss, so its heads need not produce millimetres.
pub struct Batch {
    output_scale: [Tensor<3>; 2],
    output_shift: [Tensor<3>; 2],
    pub pose: Tensor<3>,
    pub joints: Tensor<3>,
    pub object_rotation: Tensor<3>,
    pub object_translation: Tensor<3>,
    pub target_rotation: Tensor<3>,
    pub target_translation: Tensor<3>,
}

fn tensor(values: &[f32], dims: [usize; 3], device: &Device) -> Tensor<3> {
    Tensor::<1>::from_floats(values, device).reshape(dims)
}

impl Batch {
    /// The model's inputs from raw windows: normalised by `normaliser` when given; the targets
    /// stay in their own units.
    pub fn new(raw: &Windows, normaliser: Option<&Normaliser>, device: &Device) -> Self {
        let (b, w) = (raw.len(), raw.width);
        let mut inputs = raw.clone();
        let moments = |m: Option<&h2oca_data::normalise::Moments>| {
            let (std, mean): (Vec<f32>, Vec<f32>) = match m {
                Some(m) => (
                    m.std.iter().map(|&x| x as f32).collect(),
                    m.mean.iter().map(|&x| x as f32).collect(),
                ),
                None => (vec![1.0; 3], vec![0.0; 3]),
            };
            (
                tensor(&std, [1, 1, 3], device),
                tensor(&mean, [1, 1, 3], device),
            )
        };
        let (rs, rm) = moments(normaliser.map(|n| &n.object_rotation));
        let (ts, tm) = moments(normaliser.map(|n| &n.object_translation));
        if let Some(n) = normaliser {
            n.apply(&mut inputs);
        }
        Self {
            output_scale: [rs, ts],
            output_shift: [rm, tm],
            pose: tensor(&inputs.pose, [b, w, 72], device),
            joints: tensor(&inputs.joints, [b, w, 72], device),
            object_rotation: tensor(&inputs.object_rotation, [b, w, 3], device),
            object_translation: tensor(&inputs.object_translation, [b, w, 3], device),
            target_rotation: tensor(&raw.object_rotation, [b, w, 3], device),
            target_translation: tensor(&raw.object_translation, [b, w, 3], device),
        }
    }

    /// The network's prediction, in offsets.
    fn predict(&self, model: &H2oca) -> Prediction {
        let out = model.forward(
            self.pose.clone(),
            self.joints.clone(),
            self.object_rotation.clone(),
            self.object_translation.clone(),
        );
        let [rs, ts] = self.output_scale.clone();
        let [rm, tm] = self.output_shift.clone();
        Prediction {
            rotation: out.rotation * rs + rm,
            translation: out.translation * ts + tm,
        }
    }
}

/// A model being trained and its optimiser.
pub struct Trainer {
    /// Always `Some` between steps (the optimiser takes the model by value).
    model: Option<H2oca>,
    optimizer: ModuleOptimizer,
    pub config: TrainConfig,
    pub normaliser: Normaliser,
    rng: ChaCha8Rng,
    device: Device,
}

/// A fresh trainer: the model initialised from `config.seed` on `device` with autodiff.
pub fn trainer(config: TrainConfig, normaliser: Normaliser, device: &Device) -> Trainer {
    let device = device.clone().autodiff();
    device.seed(config.seed);
    let model = config.model.init(&device);
    let optimizer = AdamWConfig::new()
        .with_beta_1(config.beta_1 as f32)
        .with_beta_2(config.beta_2 as f32)
        .with_epsilon(config.epsilon as f32)
        .with_weight_decay(config.weight_decay as f32)
        .init();
    Trainer {
        model: Some(model),
        optimizer,
        rng: ChaCha8Rng::seed_from_u64(config.seed),
        config,
        normaliser,
        device,
    }
}

impl Trainer {
    pub fn model(&self) -> &H2oca {
        self.model.as_ref().expect("a model between steps")
    }

    /// One pass over `train` in shuffled mini-batches; the mean training loss.
    pub fn epoch(&mut self, train: &WindowSet, mut on_batch: impl FnMut(usize, f64)) -> f64 {
        let mut order: Vec<usize> = (0..train.len()).collect();
        order.shuffle(&mut self.rng);
        let mut total = 0.0;
        let mut batches = 0;
        for (k, chunk) in order.chunks(self.config.batch_size.max(1)).enumerate() {
            let batch = Batch::new(&train.batch(chunk), Some(&self.normaliser), &self.device);
            let model = self.model.take().expect("a model between steps");
            let prediction = batch.predict(&model);
            let losses = self.config.loss.loss(
                &prediction,
                batch.target_rotation,
                batch.target_translation,
                self.config.model.masked,
            );
            let value = f64::from(losses.total.clone().into_scalar::<f32>());
            let grads = GradientsParams::from_grads(losses.total.backward(), &model);
            self.model = Some(self.optimizer.step(self.config.learning_rate, model, grads));
            total += value;
            batches += 1;
            on_batch(k, value);
        }
        total / batches.max(1) as f64
    }

    /// The mean loss over `set` in eval mode (no dropout, no gradients).
    pub fn evaluate(&self, set: &WindowSet) -> f64 {
        evaluate(&self.model().valid(), set, &self.normaliser, &self.config)
    }
}

/// The mean loss over every window of `set`, in batches of 256, of the predictions `predict`
/// makes for each batch (inputs normalised by `normaliser` when given).
fn mean_loss(
    set: &WindowSet,
    normaliser: Option<&Normaliser>,
    config: &TrainConfig,
    device: &Device,
    predict: impl Fn(&Batch) -> Prediction,
) -> f64 {
    let indices: Vec<usize> = (0..set.len()).collect();
    let (mut total, mut count) = (0.0, 0usize);
    for chunk in indices.chunks(256) {
        let batch = Batch::new(&set.batch(chunk), normaliser, device);
        let losses = config.loss.loss(
            &predict(&batch),
            batch.target_rotation,
            batch.target_translation,
            config.model.masked,
        );
        total += f64::from(losses.total.into_scalar::<f32>()) * chunk.len() as f64;
        count += chunk.len();
    }
    total / count.max(1) as f64
}

/// The mean loss of `model` over every window of `set`, in batches.
pub fn evaluate(
    model: &H2oca,
    set: &WindowSet,
    normaliser: &Normaliser,
    config: &TrainConfig,
) -> f64 {
    let device = model.mlp_obj_pose.weight.val().device();
    mean_loss(set, Some(normaliser), config, &device, |batch| {
        batch.predict(model)
    })
}

/// The loss of predicting zero offsets for every window of `set` (the floor a model must beat).
pub fn zero_offset_loss(set: &WindowSet, config: &TrainConfig, device: &Device) -> f64 {
    mean_loss(set, None, config, device, |batch| {
        let dims = batch.target_rotation.dims();
        Prediction {
            rotation: Tensor::zeros(dims, device),
            translation: Tensor::zeros(dims, device),
        }
    })
}
