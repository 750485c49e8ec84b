//! Training (reference `original-h2oca.md` §4): teacher-forced windows in shuffled
//! mini-batches (the default); the original's recursive rolling, where the model's own detached
//! predictions become the next window's object context, reset at every sequence and camera;
//! chains of 12 windows with the gradient flowing through the fed-back predictions; and the
//! thesis's two stages (teacher-forced, then chains). AdamW with PyTorch's epsilon, or Adam.
//!
//! Every epoch draws its shuffle and its dropout from `(seed, epoch)` alone, so a run resumed
//! from an epoch's checkpoint repeats the uninterrupted run exactly.

use burn::optim::{AdamConfig, AdamWConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use h2oca_data::anchors::{ANCHOR_INPUTS, ANCHORS};
use h2oca_data::normalise::{Moments, Normaliser};
use h2oca_data::windows::{WindowSet, Windows};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::loss::{LossConfig, LossFrames, RotationLoss};
use crate::schedule::{Schedule, ScheduleState};
use crate::{Architecture, H2ocaConfig, Network, Prediction};

/// How windows are fed to the network during training.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// (a) Each window's own ground-truth object context, shuffled mini-batches.
    #[default]
    TeacherForced,
    /// (b) The original's rolling: each window's context holds the model's detached
    /// predictions for the frames before it; one step per window position, reset at every
    /// (sequence, camera) and gap.
    Recursive,
    /// (c) Blocks of `chain_length` consecutive windows, predictions fed back without
    /// detaching, one step per block (the loss summed over the block and divided by its length).
    Chain,
    /// The thesis's schedule: teacher-forced epochs, then chains from `chain_from_epoch` on.
    TwoStage,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OptimizerKind {
    /// Decoupled weight decay (Loshchilov and Hutter), the original's choice.
    #[default]
    #[serde(rename = "adamw")]
    AdamW,
    /// Adam with L2 weight decay added to the gradient (PyTorch's `Adam(weight_decay=...)`).
    Adam,
}

/// The original's four training files, as presets of the settings they differ in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// `H2O_CA.py`: the full network, 6D loss over the 4 masked frames.
    #[default]
    H2oca,
    /// `H2O_CA_next_frame_loss.py`: the loss on frame 8 only, lambdas 1.
    NextFrame,
    /// `H2O_CA_chain.py`: chains of 12 windows, axis-angle rotation loss, lambdas 1.
    Chain,
    /// `H2O_CA_encoder_only.py`: no human input.
    Encoder,
}

impl Variant {
    /// Sets the fields this variant fixes.
    pub fn apply(self, config: &mut TrainConfig) {
        config.architecture = Architecture::H2oca;
        match self {
            Self::H2oca => {}
            Self::NextFrame => {
                config.loss.frames = LossFrames::NextFrame;
                config.loss.rotation_weight = 1.0;
                config.loss.translation_weight = 1.0;
            }
            Self::Chain => {
                config.strategy = Strategy::Chain;
                config.loss.rotation = RotationLoss::AxisAngle;
                config.loss.rotation_weight = 1.0;
                config.loss.translation_weight = 1.0;
            }
            Self::Encoder => config.architecture = Architecture::EncoderOnly,
        }
    }
}

/// Every training setting. The defaults are what the original's `H2O_CA.py` runs in practice
/// (AdamW at a constant 1e-4, weight decay 1e-4, 20 teacher-forced epochs), with batches of 64
/// windows (the original's one step per window is bug B10); the thesis's two-stage recipe
/// with a cyclic rate is `strategy`, `chain_from_epoch` and `schedule`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    pub architecture: Architecture,
    pub model: H2ocaConfig,
    pub loss: LossConfig,
    pub strategy: Strategy,
    /// Windows per chain (strategy chain and the second stage).
    pub chain_length: usize,
    /// The first epoch (0-based) of the two-stage schedule's chain stage.
    pub chain_from_epoch: usize,
    pub optimizer: OptimizerKind,
    pub schedule: Schedule,
    pub epochs: usize,
    /// Windows per step (teacher-forced), or parallel rollouts (recursive, chain).
    pub batch_size: usize,
    /// The peak learning rate.
    pub learning_rate: f64,
    pub weight_decay: f64,
    pub beta_1: f64,
    pub beta_2: f64,
    /// PyTorch's Adam/AdamW default (burn's own is 1e-5).
    pub epsilon: f64,
    /// Noise (standard deviation, metres) on the anchor inputs of teacher-forced windows: a
    /// tracker's own object drifts from the truth, and its gate must read such inputs too.
    pub anchor_noise_m: f64,
    /// Lags, in frames, of the late copies of every training sequence: each copy's object takes
    /// the path a tracker whose every decision comes that late makes it take
    /// (`h2oca_data::anchors::lagged`), so that the network learns to take up an object it has
    /// let fall behind the hand, and to put down one it carried on past the release. Each lag
    /// is at least 1; `h2oca ablate`'s thesis setups train without copies.
    pub lagged_copies: Vec<usize>,
    /// The late copies' person carries a regressor's error
    /// (`h2oca_data::human_noise::HumanNoise::regressor`, seeded by `seed`), their gate labels
    /// those of the clean person: the body gate (`H2ocaConfig::body_gate`) reads the person
    /// alone, and must not take a fit's jitter for a motion or its drift for a rest. The
    /// sequences themselves stay clean. Off where a config.toml does not name it: what was
    /// trained before it had none.
    #[serde(default)]
    pub noisy_late_copies: bool,
    /// From this epoch (0-based) on, each epoch also trains on a rollout copy of the training
    /// split: the object where the network of the epoch before puts it, tracking recursively,
    /// with the labels of the true path (`h2oca_data::view::WorldMotion::rollout`). The gate
    /// then learns to correct the states its own decisions lead to (a grasp it missed, a
    /// release it has not seen), not only the true ones. `None`: no rollouts.
    pub rollouts_from_epoch: Option<usize>,
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            architecture: Architecture::H2oca,
            model: H2ocaConfig::default(),
            loss: LossConfig::default(),
            strategy: Strategy::TeacherForced,
            chain_length: 12,
            chain_from_epoch: 10,
            optimizer: OptimizerKind::AdamW,
            schedule: Schedule::Constant,
            epochs: 20,
            batch_size: 64,
            learning_rate: 1e-4,
            weight_decay: 1e-4,
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-8,
            anchor_noise_m: 0.02,
            lagged_copies: vec![3],
            noisy_late_copies: true,
            rollouts_from_epoch: None,
            seed: 0,
        }
    }
}

impl TrainConfig {
    /// The strategy epoch `epoch` (0-based) follows.
    pub fn strategy_at(&self, epoch: usize) -> Strategy {
        match self.strategy {
            Strategy::TwoStage if epoch < self.chain_from_epoch => Strategy::TeacherForced,
            Strategy::TwoStage => Strategy::Chain,
            s => s,
        }
    }

    fn optimizer(&self) -> ModuleOptimizer {
        let (b1, b2, eps, wd) = (
            self.beta_1 as f32,
            self.beta_2 as f32,
            self.epsilon as f32,
            self.weight_decay as f32,
        );
        match self.optimizer {
            OptimizerKind::AdamW => AdamWConfig::new()
                .with_beta_1(b1)
                .with_beta_2(b2)
                .with_epsilon(eps)
                .with_weight_decay(wd)
                .init(),
            OptimizerKind::Adam => AdamConfig::new()
                .with_beta_1(b1)
                .with_beta_2(b2)
                .with_epsilon(eps)
                .with_weight_decay(Some(burn::optim::decay::WeightDecayConfig::new(wd)))
                .init(),
        }
    }
}

/// Per-channel moments of the object offsets as `[1, 1, 3]` tensors.
struct ObjectScale {
    std: Tensor<3>,
    mean: Tensor<3>,
}

impl ObjectScale {
    fn new(m: Option<&Moments>, device: &Device) -> Self {
        let (std, mean): (Vec<f32>, Vec<f32>) = match m {
            Some(m) => (
                m.std.iter().map(|&x| x as f32).collect(),
                m.mean.iter().map(|&x| x as f32).collect(),
            ),
            None => (vec![1.0; 3], vec![0.0; 3]),
        };
        Self {
            std: tensor(&std, [1, 1, 3], device),
            mean: tensor(&mean, [1, 1, 3], device),
        }
    }

    fn normalise(&self, x: Tensor<3>) -> Tensor<3> {
        (x - self.mean.clone()) / self.std.clone()
    }

    fn denormalise(&self, x: Tensor<3>) -> Tensor<3> {
        x * self.std.clone() + self.mean.clone()
    }
}

fn tensor(values: &[f32], dims: [usize; 3], device: &Device) -> Tensor<3> {
    Tensor::<1>::from_floats(values, device).reshape(dims)
}

/// Adds zero-mean noise of standard deviation `sigma` (uniform, so bounded) to `values`.
fn jitter(values: &mut [f32], sigma: f64, rng: &mut ChaCha8Rng) {
    if sigma <= 0.0 {
        return;
    }
    let half_width = (sigma * 3f64.sqrt()) as f32;
    for v in values {
        *v += (rand::Rng::random::<f32>(rng) * 2.0 - 1.0) * half_width;
    }
}

/// One row of `ANCHORS` per anchor index.
fn one_hot(anchors: &[u8]) -> Vec<f32> {
    let mut out = vec![0.0; anchors.len() * ANCHORS];
    for (row, &a) in out.chunks_exact_mut(ANCHORS).zip(anchors) {
        row[usize::from(a).min(ANCHORS - 1)] = 1.0;
    }
    out
}

/// One batch on a device: the human inputs normalised, the object offsets raw. The network
/// works in normalised units on both sides: its object context is normalised on the way in and
/// its outputs mapped back to offsets on the way out, so its heads need not produce millimetres.
pub struct Batch {
    rotation_scale: ObjectScale,
    translation_scale: ObjectScale,
    pub pose: Tensor<3>,
    pub joints: Tensor<3>,
    pub target_rotation: Tensor<3>,
    pub target_translation: Tensor<3>,
    /// Where the object is in the anchor joints' frames `[B, W, ANCHOR_INPUTS]`.
    pub anchor_inputs: Tensor<3>,
    /// What moved the object to each frame, one-hot `[B, W, ANCHORS]`.
    pub target_anchors: Tensor<3>,
}

impl Batch {
    pub fn new(raw: &Windows, normaliser: Option<&Normaliser>, device: &Device) -> Self {
        let (b, w) = (raw.len(), raw.width);
        let mut human = Windows {
            width: w,
            pose: raw.pose.clone(),
            joints: raw.joints.clone(),
            ..Windows::default()
        };
        if let Some(n) = normaliser {
            n.apply(&mut human);
        }
        Self {
            rotation_scale: ObjectScale::new(normaliser.map(|n| &n.object_rotation), device),
            translation_scale: ObjectScale::new(normaliser.map(|n| &n.object_translation), device),
            pose: tensor(&human.pose, [b, w, 72], device),
            joints: tensor(&human.joints, [b, w, 72], device),
            target_rotation: tensor(&raw.object_rotation, [b, w, 3], device),
            target_translation: tensor(&raw.object_translation, [b, w, 3], device),
            anchor_inputs: tensor(&raw.anchor_inputs, [b, w, ANCHOR_INPUTS], device),
            target_anchors: tensor(&one_hot(&raw.anchors), [b, w, ANCHORS], device),
        }
    }

    /// The loss of `prediction` against this batch's targets.
    pub fn loss(&self, config: &TrainConfig, prediction: &Prediction) -> crate::loss::Losses {
        config.loss.loss_with_anchors(
            prediction,
            self.target_rotation.clone(),
            self.target_translation.clone(),
            Some(self.target_anchors.clone()),
            config.model.masked,
        )
    }

    /// The network's prediction, in offsets, from raw object context offsets `[B, W, 3]`.
    pub fn predict(
        &self,
        model: &Network,
        rotation: Tensor<3>,
        translation: Tensor<3>,
    ) -> Prediction {
        self.predict_anchored(model, rotation, translation, self.anchor_inputs.clone())
    }

    /// [`Self::predict`] with the anchor inputs given (a rollout's own, not the truth's).
    pub fn predict_anchored(
        &self,
        model: &Network,
        rotation: Tensor<3>,
        translation: Tensor<3>,
        anchor_inputs: Tensor<3>,
    ) -> Prediction {
        let out = model.forward_anchored(
            self.pose.clone(),
            self.joints.clone(),
            self.rotation_scale.normalise(rotation),
            self.translation_scale.normalise(translation),
            Some(anchor_inputs),
        );
        Prediction {
            rotation: self.rotation_scale.denormalise(out.rotation),
            translation: self.translation_scale.denormalise(out.translation),
            gate: out.gate,
            body_gate: out.body_gate,
        }
    }

    /// The object context of a rollout step: the windows' own ground truth at the first step,
    /// else the previous step's rolled context cut to this batch's (shrinking) size.
    pub fn context(&self, previous: Option<(Tensor<3>, Tensor<3>)>) -> (Tensor<3>, Tensor<3>) {
        match previous {
            None => (
                self.target_rotation.clone(),
                self.target_translation.clone(),
            ),
            Some((r, t)) => {
                let b = self.target_rotation.dims()[0];
                (r.slice(s![0..b, .., ..]), t.slice(s![0..b, .., ..]))
            }
        }
    }

    /// The prediction with each window's own ground truth as context (teacher forcing).
    pub fn predict_forced(&self, model: &Network) -> Prediction {
        self.predict(
            model,
            self.target_rotation.clone(),
            self.target_translation.clone(),
        )
    }
}

/// Why training stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrainError {
    #[error(
        "the training loss became {value} in epoch {epoch}, step {step}: training stopped \
         (lower the learning rate, or check the data for extreme offsets)"
    )]
    NonFinite {
        epoch: usize,
        step: usize,
        value: f64,
    },
}

/// Progress through a run, saved with every checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct TrainState {
    /// Epochs completed.
    pub epochs_done: usize,
    /// Optimiser steps taken.
    pub steps: u64,
    pub schedule: ScheduleState,
    pub best_validation: Option<f64>,
    pub best_epoch: Option<usize>,
}

/// A model being trained, its optimiser and its progress.
pub struct Trainer {
    /// Always `Some` between steps (the optimiser takes the model by value).
    model: Option<Network>,
    pub(crate) optimizer: ModuleOptimizer,
    pub config: TrainConfig,
    pub normaliser: Normaliser,
    pub state: TrainState,
    device: Device,
}

/// A seed for one purpose of one epoch, from the run's seed.
fn epoch_seed(seed: u64, epoch: usize, purpose: u64) -> u64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ purpose.rotate_left(32));
    rng.set_word_pos(epoch as u128 * 16);
    rand::Rng::random(&mut rng)
}

impl Trainer {
    /// A fresh trainer: the model initialised from `config.seed` on `device` with autodiff.
    pub fn new(config: TrainConfig, normaliser: Normaliser, device: &Device) -> Self {
        let device = device.clone().autodiff();
        device.seed(config.seed);
        let model = Network::new(config.architecture, &config.model, &device);
        Self::with_model(model, config, normaliser, TrainState::default(), &device)
    }

    pub(crate) fn with_model(
        model: Network,
        config: TrainConfig,
        normaliser: Normaliser,
        state: TrainState,
        device: &Device,
    ) -> Self {
        Self {
            model: Some(model),
            optimizer: config.optimizer(),
            config,
            normaliser,
            state,
            device: device.clone(),
        }
    }

    pub fn model(&self) -> &Network {
        self.model.as_ref().expect("a model between steps")
    }

    /// The model for inference: no dropout, no gradients.
    pub fn network(&self) -> Network {
        self.model().valid()
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The learning rate of the next step.
    pub fn learning_rate(&self) -> f64 {
        self.config.schedule.lr(
            self.config.learning_rate,
            self.state.epochs_done,
            self.state.steps,
            &self.state.schedule,
        )
    }

    /// One pass over `train` with the epoch's strategy; the mean training loss per step.
    /// `on_step(windows, loss)` follows progress. A non-finite loss stops before its step,
    /// leaving the model as it was.
    pub fn epoch(
        &mut self,
        train: &WindowSet,
        mut on_step: impl FnMut(usize, f64),
    ) -> Result<f64, TrainError> {
        let epoch = self.state.epochs_done;
        self.device.seed(epoch_seed(self.config.seed, epoch, 1));
        let mut rng = ChaCha8Rng::seed_from_u64(epoch_seed(self.config.seed, epoch, 2));
        let (total, steps) = match self.config.strategy_at(epoch) {
            Strategy::TeacherForced => self.teacher_forced(train, &mut rng, &mut on_step)?,
            Strategy::Recursive => self.rollout(train, usize::MAX, true, &mut rng, &mut on_step)?,
            Strategy::Chain | Strategy::TwoStage => {
                let block = self.config.chain_length.max(1);
                self.rollout(train, block, false, &mut rng, &mut on_step)?
            }
        };
        self.state.epochs_done += 1;
        Ok(total / steps.max(1) as f64)
    }

    /// Records the epoch's validation loss: the plateau schedule and the best epoch (an epoch
    /// on rollouts is always kept). Returns whether it is the best so far.
    pub fn end_epoch(&mut self, validation: f64) -> bool {
        self.config.schedule.end_epoch(
            self.config.learning_rate,
            validation,
            &mut self.state.schedule,
        );
        // An epoch on rollouts is kept whatever its loss on the validation windows: they are
        // the true paths, not the states the rollouts teach the gate to get out of.
        let on_rollouts = self
            .config
            .rollouts_from_epoch
            .is_some_and(|from| self.state.epochs_done > from);
        let best = on_rollouts || self.state.best_validation.is_none_or(|b| validation < b);
        if best {
            self.state.best_validation = Some(validation);
            self.state.best_epoch = Some(self.state.epochs_done.saturating_sub(1));
        }
        best
    }

    /// The loss of one step, checked finite, then the step itself.
    fn step(&mut self, model: Network, loss: Tensor<1>) -> Result<f64, TrainError> {
        let value = f64::from(loss.clone().into_scalar::<f32>());
        if !value.is_finite() {
            self.model = Some(model);
            return Err(TrainError::NonFinite {
                epoch: self.state.epochs_done,
                step: self.state.steps as usize,
                value,
            });
        }
        let lr = self.learning_rate();
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        self.model = Some(self.optimizer.step(lr, model, grads));
        self.state.steps += 1;
        Ok(value)
    }

    /// One teacher-forced optimiser step on `windows`; its loss.
    pub fn train_step(&mut self, windows: &Windows) -> Result<f64, TrainError> {
        let batch = Batch::new(windows, Some(&self.normaliser), &self.device);
        let model = self.model.take().expect("a model between steps");
        let losses = batch.loss(&self.config, &batch.predict_forced(&model));
        self.step(model, losses.total)
    }

    fn teacher_forced(
        &mut self,
        train: &WindowSet,
        rng: &mut ChaCha8Rng,
        on_step: &mut impl FnMut(usize, f64),
    ) -> Result<(f64, usize), TrainError> {
        let mut order: Vec<usize> = (0..train.len()).collect();
        order.shuffle(rng);
        let (mut total, mut steps) = (0.0, 0);
        for chunk in order.chunks(self.config.batch_size.max(1)) {
            let mut windows = train.batch(chunk);
            if self.config.model.anchor_inputs {
                jitter(&mut windows.anchor_inputs, self.config.anchor_noise_m, rng);
            }
            let value = self.train_step(&windows)?;
            total += value;
            steps += 1;
            on_step(chunk.len(), value);
        }
        Ok((total, steps))
    }

    /// Rollouts over runs of consecutive windows cut into blocks of `block`, `batch_size`
    /// blocks side by side. Each block starts from its first window's ground truth; after each
    /// window the context rolls one frame and takes the prediction of the first masked frame.
    /// `detach`: one step per window position on detached context (recursive); otherwise one
    /// step per block with the gradient through the whole chain.
    fn rollout(
        &mut self,
        train: &WindowSet,
        block: usize,
        detach: bool,
        rng: &mut ChaCha8Rng,
        on_step: &mut impl FnMut(usize, f64),
    ) -> Result<(f64, usize), TrainError> {
        let mut lanes: Vec<Vec<usize>> = train
            .runs()
            .into_iter()
            .flat_map(|run| {
                let run: Vec<usize> = run.collect();
                run.chunks(block).map(<[usize]>::to_vec).collect::<Vec<_>>()
            })
            .collect();
        lanes.shuffle(rng);
        let visible = self.config.model.window - self.config.model.masked;
        let zero_first = train.zero_first();
        let (mut total, mut steps) = (0.0, 0);
        for group in lanes.chunks_mut(self.config.batch_size.max(1)) {
            // Longest first, so the lanes still going are always a prefix.
            group.sort_by_key(|lane| std::cmp::Reverse(lane.len()));
            let mut context: Option<(Tensor<3>, Tensor<3>)> = None;
            let mut chain_loss: Option<Tensor<1>> = None;
            let mut chain_windows = 0;
            let mut model = self.model.take().expect("a model between steps");
            for k in 0..group[0].len() {
                let active = group.iter().take_while(|lane| lane.len() > k).count();
                let indices: Vec<usize> = group[..active].iter().map(|lane| lane[k]).collect();
                let batch =
                    Batch::new(&train.batch(&indices), Some(&self.normaliser), &self.device);
                let (rot, trans) = batch.context(context.take());
                let prediction = batch.predict(&model, rot.clone(), trans.clone());
                let losses = batch.loss(&self.config, &prediction);
                let (pr, pt) = if detach {
                    (
                        prediction.rotation.detach(),
                        prediction.translation.detach(),
                    )
                } else {
                    (prediction.rotation, prediction.translation)
                };
                context = Some((
                    roll(rot.detach_if(detach), pr, visible, zero_first),
                    roll(trans.detach_if(detach), pt, visible, zero_first),
                ));
                if detach {
                    let value = self.step(model, losses.total)?;
                    model = self.model.take().expect("a model between steps");
                    // The stepped model's predictions continue the rollout.
                    total += value;
                    steps += 1;
                    on_step(active, value);
                } else {
                    chain_loss = Some(match chain_loss {
                        None => losses.total,
                        Some(l) => l + losses.total,
                    });
                    chain_windows += active;
                }
            }
            if let Some(loss) = chain_loss {
                let loss = loss / group[0].len() as f64;
                let value = self.step(model, loss)?;
                total += value;
                steps += 1;
                on_step(chain_windows, value);
            } else {
                self.model = Some(model);
            }
        }
        Ok((total, steps))
    }

    /// The mean loss over `set` in eval mode (teacher-forced, no dropout, no gradients).
    pub fn evaluate(&self, set: &WindowSet) -> f64 {
        evaluate(&self.network(), set, &self.normaliser, &self.config)
    }
}

trait DetachIf {
    fn detach_if(self, detach: bool) -> Self;
}

impl DetachIf for Tensor<3> {
    fn detach_if(self, detach: bool) -> Self {
        if detach { self.detach() } else { self }
    }
}

/// The next window's object context: one frame on, the prediction of the first masked frame
/// appended, the masked frames zero (the network does not read them) and, in the offset
/// systems, the first frame zero as in every window.
pub fn roll(
    context: Tensor<3>,
    prediction: Tensor<3>,
    visible: usize,
    zero_first: bool,
) -> Tensor<3> {
    let [b, w, c] = context.dims();
    let device = context.device();
    let mut parts = Vec::with_capacity(4);
    let from = if zero_first {
        parts.push(Tensor::zeros([b, 1, c], &device));
        2
    } else {
        1
    };
    if visible > from {
        parts.push(context.slice(s![.., from..visible, ..]));
    }
    parts.push(prediction.slice(s![.., visible..visible + 1, ..]));
    if w > visible {
        parts.push(Tensor::zeros([b, w - visible, c], &device));
    }
    Tensor::cat(parts, 1)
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
        let losses = batch.loss(config, &predict(&batch));
        total += f64::from(losses.total.into_scalar::<f32>()) * chunk.len() as f64;
        count += chunk.len();
    }
    total / count.max(1) as f64
}

/// The mean teacher-forced loss of `model` over every window of `set`.
pub fn evaluate(
    model: &Network,
    set: &WindowSet,
    normaliser: &Normaliser,
    config: &TrainConfig,
) -> f64 {
    mean_loss(set, Some(normaliser), config, &model.device(), |batch| {
        batch.predict_forced(model)
    })
}

/// The loss of predicting zero offsets for every window of `set` (the floor a model must beat).
pub fn zero_offset_loss(set: &WindowSet, config: &TrainConfig, device: &Device) -> f64 {
    mean_loss(set, None, config, device, |batch| {
        let dims = batch.target_rotation.dims();
        Prediction {
            rotation: Tensor::zeros(dims, device),
            translation: Tensor::zeros(dims, device),
            gate: None,
            body_gate: None,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roll_moves_one_frame_and_appends_the_first_prediction() {
        let device = Device::flex();
        let ramp = |k: f32| {
            let v: Vec<f32> = (0..12).flat_map(|t| [t as f32 + k; 3]).collect();
            tensor(&v, [1, 12, 3], &device)
        };
        let frames = |t: Tensor<3>| -> Vec<f32> {
            let v = t.into_data().try_to_vec::<f32>().unwrap();
            v.chunks(3).map(|c| c[0]).collect()
        };
        // Context frames 0..11 hold t, predictions hold 100 + t.
        let rolled = frames(roll(ramp(0.0), ramp(100.0), 8, false));
        assert_eq!(
            rolled,
            vec![1., 2., 3., 4., 5., 6., 7., 108., 0., 0., 0., 0.]
        );
        let offsets = frames(roll(ramp(0.0), ramp(100.0), 8, true));
        assert_eq!(
            offsets,
            vec![0., 2., 3., 4., 5., 6., 7., 108., 0., 0., 0., 0.]
        );
    }
}
