//! H2O-CA (reference `original-h2oca.md` §3.1-3.2): two independent encoder-decoder
//! transformers. Rotation: SMPL pose offsets (encoder) to object rotation offsets (decoder);
//! translation: joint offsets to object translation offsets. The object's last `masked`
//! decoder tokens are zeroed after the positional encoding is added, so they carry nothing.
//! Field names follow the original's `CombinedTrans` state-dict keys.

use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::encoding::{DecoderMask, PositionalEncoding};
use crate::ops;
use crate::transformer::{EncoderLayer, Transformer, TransformerSizes};
use h2oca_data::anchors::{ANCHOR_INPUTS, ANCHORS};

/// The object tokens of the masked frames (their content is never seen).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MaskedTokens {
    /// Zero, positional encoding included (the original's): the four are alike, so a masked
    /// row cannot tell which frame's human motion is its own.
    Zero,
    /// The positional encoding alone: each masked row knows its frame.
    #[default]
    Position,
}

/// `H2ocaConfig::one_hand_share` by default: chosen on the built-in dataset's validation
/// split over five seeds (bench/RECURSIVE.md).
pub const ONE_HAND_SHARE: f32 = 0.5;

/// `H2ocaConfig::gate_horizon_weight` by default: the best of 0.25, 0.5, 1 and 2 on the built-in
/// dataset's validation split over five seeds (bench/RECURSIVE.md).
pub const GATE_HORIZON_WEIGHT: f32 = 0.25;

/// Frames back the tracker's hindsight looks for the frame a change of anchor happened in.
pub const HINDSIGHT: usize = 8;

/// `H2ocaConfig::grasp_lag` by default: the frame before the first of the gate's
/// confirming frames (`h2oca_track::GATE_FRAMES`, 3). Measured on the built-in dataset's
/// validation split over five seeds against 3 and the closest approach (bench/RECURSIVE.md).
pub const GRASP_LAG: usize = 4;

/// `H2ocaConfig::put_down` by default. The gate was first chosen with 0.85, before the grasp
/// was made in hindsight (bench/RECURSIVE.md): with it, a carry dropped in the middle costs more
/// than a release caught late. Measured on the built-in dataset's validation split over five
/// seeds against 0.75 to 0.99.
pub const PUT_DOWN: f64 = 0.95;

/// `H2ocaConfig::release_dip` by default: at every missed release measured with one network
/// the gate's motion had dipped below it first. Chosen with a separate network that read the
/// person alone, on the built-in dataset's validation split over five seeds with 0.2, 0.3 and
/// 0.5 (bench/RECURSIVE.md).
pub const GATE_DIP: f64 = 0.3;

/// Every size and choice of the network. The defaults are the original's sizes and choices but
/// for two fixes and the additions that make it track ([`Self::original`] is the original
/// exactly): masked tokens that keep their position, heads that predict the change from
/// constant velocity; anchor inputs, a gate, hindsight for the gate's late changes, and how
/// the tracker reads the gate (body anchors only, a smoothed carry, one hand over both, the
/// nearer hand, the gate over its windows, a grasp by both hands made before its
/// confirmation, a grasp looked for since the object came to rest). On the built-in dataset the original's network never beats constant
/// velocity; with both fixes it does in the next-n modes, and with the gate it tracks
/// recursively (bench/RECURSIVE.md's ablation says by how much).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct H2ocaConfig {
    pub d_model: usize,
    pub heads: usize,
    pub encoder_layers: usize,
    pub decoder_layers: usize,
    pub feed_forward: usize,
    pub dropout: f64,
    /// Frames per window.
    pub window: usize,
    /// Trailing frames the decoder does not see.
    pub masked: usize,
    pub pose_dim: usize,
    pub joint_dim: usize,
    pub positional_encoding: PositionalEncoding,
    pub decoder_mask: DecoderMask,
    /// What the decoder's masked tokens carry.
    pub masked_tokens: MaskedTokens,
    /// Heads predict the change from the last visible object offset (the constant-velocity
    /// guess) instead of the offset itself. Off in the original.
    pub residual: bool,
    /// The decoder also reads where the object is in the wrists' and the chest's frames
    /// (`h2oca_data::anchors::anchor_inputs`), added to its object tokens. Off in the original.
    pub anchor_inputs: bool,
    /// A head that picks what moves the object in each masked frame
    /// (`h2oca_data::anchors::Anchor`: nothing, a wrist, both, the chest, or the regression
    /// heads' offsets), which the tracker then applies. Off in the original.
    pub gate: bool,
    /// With a gate: a second gate head that reads the encoders' output alone, that is the
    /// person's motion and nothing of the object. The tracker's own object, fed back as the
    /// decoder's context, moves with the hands after a missed release, and the full gate reads
    /// that as a carry; this head cannot be fooled so, and the tracker puts the object down on
    /// its word (`h2oca_track::gated::Gate`). Off in the original, and where a config.toml
    /// or a weights file does not name it: what was trained before it has no such head.
    #[serde(default)]
    pub body_gate: bool,
    /// This and the fields after it say how the tracker reads the gate, and training reads
    /// none of them: a run's config.toml may change them after training
    /// ([`Self::tracking_of`]).
    ///
    /// With a gate: the tracker looks back for the frame a grasp or a release it confirms late
    /// happened in, and moves the object from there (`h2oca_track::gated::hindsight`). Off in
    /// the original.
    pub hindsight: bool,
    /// With a gate: the frames it gives to `Free` move the object by the regression heads'
    /// offsets. Off, the tracker takes the likeliest anchor that carries the object instead:
    /// offsets fed back drift, a body part does not (bench/RECURSIVE.md measures it).
    pub free_motion: bool,
    /// With a gate: the body frames that carry the object are averaged over this many frames
    /// each side, within the window (`h2oca_data::anchors::smoothed`), so that the object
    /// does not copy the fitted wrist's jitter; 0 moves it with each frame's own.
    pub carry_smoothing: usize,
    /// With a gate: when it gives both hands as what carries the object, but one hand alone
    /// at least this share of both hands' probability, that hand carries it. An object held
    /// in one hand and moved by both drifts with the other hand's motion, while one held in
    /// both moves with either; so a doubt is settled for the one hand. 1 keeps the gate's
    /// pick.
    pub one_hand_share: f32,
    /// With a gate: when it gives both hands as what carries the object, but one wrist is
    /// much further from the object's centre than the other (`h2oca_track::UNEVEN_HANDS_M`),
    /// the nearer hand carries it alone. Two hands that hold one rigid object are about as far
    /// from its centre, while the free hand of a one-hand carry is anywhere.
    pub uneven_hands: bool,
    /// With a gate: how much the gate's outputs for a frame from the windows before the one
    /// it is first masked in weigh, against that window's 1, when the tracker decides the
    /// frame from their mean. Each frame is then decided from four windows' reading of the same
    /// person's motion rather than one's, all read before the frame is decided. 0 decides
    /// from the one window, as the original had none.
    pub gate_horizon_weight: f32,
    /// With hindsight: a grasp by both hands that the gate confirms late is made this many
    /// frames before the frame it is confirmed in, the wrists' frames averaged from then to
    /// the frame before (`h2oca_track::gated::hindsight`); at most [`HINDSIGHT`]. 0 makes it
    /// in the frame the point between the wrists came closest to the resting object, as a
    /// one-hand grasp is made at the hand's closest approach: but two hands come at a box
    /// from either side, so their midpoint nears its centre frames before they hold it.
    pub grasp_lag: usize,
    /// With hindsight: a grasp the gate confirms at a hand's closest approach (by one hand,
    /// or by both with `grasp_lag` 0) looks for it over every frame since the object came to
    /// rest, not only the last [`HINDSIGHT`] (`h2oca_track::gated::hindsight`). A large object
    /// dragged by one hand far from its centre can leave the gate in doubt for a second or
    /// more; the object is then taken up from where the hand took it, not from where it was
    /// left behind.
    pub grasp_since_rest: bool,
    /// With a gate: a moving object is put down when the gate gives rest at least this
    /// probability over its confirming frames (`h2oca_track::GATE_FRAMES`). A carry dropped in
    /// the middle leaves the object behind in the air, and the hand is soon too far for
    /// hindsight to take it up where it was; a release caught late drags the object with the
    /// hand until the gate is sure.
    pub put_down: f64,
    /// With a body gate: a carried object is put down when the body gate gives rest in
    /// `h2oca_track::GATE_FRAMES` frames in a row, each within [`HINDSIGHT`] frames of one in
    /// which the gate's motion was below this (`h2oca_track::gated::Gate`); 1 lets the body
    /// gate put it down alone. After a missed release the gate reads the object the tracker
    /// moves with the hands as carried, and its motion stays above a low dip while the hand
    /// walks off with it; but a single network's body gate, read alone, also puts down
    /// objects a person holds still, and one held through a regressor's jitter is let go of
    /// and taken up again with the jitter frozen in.
    pub release_dip: f64,
}

impl Default for H2ocaConfig {
    fn default() -> Self {
        Self {
            d_model: 128,
            heads: 4,
            encoder_layers: 2,
            decoder_layers: 1,
            feed_forward: 2048,
            dropout: 0.05,
            window: 12,
            masked: 4,
            pose_dim: 72,
            joint_dim: 72,
            positional_encoding: PositionalEncoding::Original,
            decoder_mask: DecoderMask::Original,
            masked_tokens: MaskedTokens::Position,
            residual: true,
            anchor_inputs: true,
            gate: true,
            body_gate: true,
            hindsight: true,
            free_motion: false,
            carry_smoothing: 1,
            one_hand_share: ONE_HAND_SHARE,
            uneven_hands: true,
            gate_horizon_weight: GATE_HORIZON_WEIGHT,
            grasp_lag: GRASP_LAG,
            grasp_since_rest: true,
            put_down: PUT_DOWN,
            release_dip: GATE_DIP,
        }
    }
}

/// Frames per window a configuration may have: far above any use (the thesis's is 12), low
/// enough that a forged value cannot make the network's buffers exhaust memory.
pub const MAX_WINDOW: usize = 4096;
/// Layers per transformer stack a configuration may have.
pub const MAX_LAYERS: usize = 256;

/// Why [`H2ocaConfig::validate`] refuses a configuration.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    #[error("{name} must be at least 1")]
    ZeroSize { name: &'static str },
    #[error("{heads} heads do not divide d_model {d_model}")]
    HeadsDoNotDivide { heads: usize, d_model: usize },
    #[error(
        "window {window} with {masked} masked frames (expected 0 < masked < window <= {})",
        MAX_WINDOW
    )]
    Window { window: usize, masked: usize },
    #[error(
        "{encoder} encoder and {decoder} decoder layers (at most {} each)",
        MAX_LAYERS
    )]
    TooManyLayers { encoder: usize, decoder: usize },
    #[error("dropout {dropout} (expected 0 <= dropout < 1)")]
    Dropout { dropout: f64 },
    #[error("one_hand_share {share} (expected 0 <= one_hand_share <= 1)")]
    OneHandShare { share: f32 },
    #[error("gate_horizon_weight {weight} (expected 0 <= gate_horizon_weight <= 1)")]
    GateHorizonWeight { weight: f32 },
    #[error("grasp_lag {lag} (expected at most {HINDSIGHT} frames)")]
    GraspLag { lag: usize },
    #[error("put_down {put_down} (expected 0 <= put_down < 1)")]
    PutDown { put_down: f64 },
    #[error("release_dip {dip} (expected 0 < release_dip <= 1)")]
    ReleaseDip { dip: f64 },
}

impl H2ocaConfig {
    /// Refuses what no network can be built from, before one is: zero sizes, heads that do not
    /// divide `d_model`, masked frames outside the window, windows or stacks beyond
    /// [`MAX_WINDOW`] and [`MAX_LAYERS`], a dropout, a one-hand share, a gate horizon weight,
    /// a put-down probability or a release dip out of its range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let sizes = [
            ("d_model", self.d_model),
            ("heads", self.heads),
            ("feed_forward", self.feed_forward),
            ("pose_dim", self.pose_dim),
            ("joint_dim", self.joint_dim),
            ("encoder_layers", self.encoder_layers),
        ];
        if let Some(&(name, _)) = sizes.iter().find(|(_, v)| *v == 0) {
            return Err(ConfigError::ZeroSize { name });
        }
        if !self.d_model.is_multiple_of(self.heads) {
            return Err(ConfigError::HeadsDoNotDivide {
                heads: self.heads,
                d_model: self.d_model,
            });
        }
        if self.window > MAX_WINDOW || self.masked == 0 || self.masked >= self.window {
            return Err(ConfigError::Window {
                window: self.window,
                masked: self.masked,
            });
        }
        if self.encoder_layers.max(self.decoder_layers) > MAX_LAYERS {
            return Err(ConfigError::TooManyLayers {
                encoder: self.encoder_layers,
                decoder: self.decoder_layers,
            });
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(ConfigError::Dropout {
                dropout: self.dropout,
            });
        }
        if !(0.0..=1.0).contains(&self.one_hand_share) {
            return Err(ConfigError::OneHandShare {
                share: self.one_hand_share,
            });
        }
        if !(0.0..=1.0).contains(&self.gate_horizon_weight) {
            return Err(ConfigError::GateHorizonWeight {
                weight: self.gate_horizon_weight,
            });
        }
        if self.grasp_lag > HINDSIGHT {
            return Err(ConfigError::GraspLag {
                lag: self.grasp_lag,
            });
        }
        // From 1 on, nothing would ever be put down.
        if !(0.0..1.0).contains(&self.put_down) {
            return Err(ConfigError::PutDown {
                put_down: self.put_down,
            });
        }
        // At 0 the gate's motion never dips, and the body gate never puts anything down.
        if !(self.release_dip > 0.0 && self.release_dip <= 1.0) {
            return Err(ConfigError::ReleaseDip {
                dip: self.release_dip,
            });
        }
        Ok(())
    }

    /// At least this many parameters in `architecture`'s network (the two branches' attention
    /// and feed-forward projections alone), computed without building it: a file that declares
    /// this configuration and holds fewer numbers is refused before anything is allocated.
    /// Saturates rather than overflows, whatever the sizes.
    pub fn min_parameters(&self, architecture: Architecture) -> u128 {
        let (d, ff) = (self.d_model as u128, self.feed_forward as u128);
        let layers = match architecture {
            Architecture::H2oca => self.encoder_layers as u128 + self.decoder_layers as u128,
            // One encoder layer per branch, whatever the layer counts say.
            Architecture::EncoderOnly => 1,
        };
        let per_layer = d
            .saturating_mul(d)
            .saturating_mul(4)
            .saturating_add(d.saturating_mul(ff).saturating_mul(2));
        per_layer.saturating_mul(layers).saturating_mul(2)
    }

    /// This configuration with `settings`' choices of how the tracker reads the gate (the
    /// fields from `hindsight` on, which training does not read): a run's config.toml can
    /// change them after training, and its weights keep the rest.
    pub fn tracking_of(&self, settings: &H2ocaConfig) -> Self {
        Self {
            hindsight: settings.hindsight,
            free_motion: settings.free_motion,
            carry_smoothing: settings.carry_smoothing,
            one_hand_share: settings.one_hand_share,
            uneven_hands: settings.uneven_hands,
            gate_horizon_weight: settings.gate_horizon_weight,
            grasp_lag: settings.grasp_lag,
            grasp_since_rest: settings.grasp_since_rest,
            put_down: settings.put_down,
            release_dip: settings.release_dip,
            ..self.clone()
        }
    }

    /// Floating-point operations of one window's forward pass through the H2O-CA network:
    /// twice the multiply-adds of its matrix products (embeddings, attention, feed-forward,
    /// heads), every row computed as the original does. A training step costs about three times
    /// this (forward, and the gradients of inputs and weights).
    pub fn forward_flops(&self) -> f64 {
        let (t, d, ff) = (
            self.window as f64,
            self.d_model as f64,
            self.feed_forward as f64,
        );
        let attention = 4.0 * t * d * d + 2.0 * t * t * d;
        let feed_forward = 2.0 * t * d * ff;
        let encoder = attention + feed_forward;
        let decoder = 2.0 * attention + feed_forward;
        let transformer =
            self.encoder_layers as f64 * encoder + self.decoder_layers as f64 * decoder;
        let embeddings = t * d * (self.pose_dim + self.joint_dim + 3 + 3) as f64;
        let heads = 2.0 * t * d * 3.0;
        2.0 * (2.0 * transformer + embeddings + heads)
    }

    /// The original's network exactly (what its PyTorch state dicts hold).
    pub fn original() -> Self {
        Self {
            masked_tokens: MaskedTokens::Zero,
            residual: false,
            anchor_inputs: false,
            gate: false,
            body_gate: false,
            hindsight: false,
            carry_smoothing: 0,
            one_hand_share: 1.0,
            uneven_hands: false,
            gate_horizon_weight: 0.0,
            grasp_lag: 0,
            grasp_since_rest: false,
            ..Self::default()
        }
    }

    fn sizes(&self) -> TransformerSizes {
        TransformerSizes {
            d_model: self.d_model,
            heads: self.heads,
            encoder_layers: self.encoder_layers,
            decoder_layers: self.decoder_layers,
            feed_forward: self.feed_forward,
            dropout: self.dropout,
        }
    }

    /// The encoder-only baseline (§3.6): per branch one encoder layer (no final norm, no
    /// mask) over the masked object embeddings; no human input. The human embeddings exist,
    /// unused, as in the original (so its 1,206,534 parameters count them).
    pub fn init_encoder_only(&self, device: &Device) -> EncoderOnly {
        let [
            mlp_smpl_pose,
            mlp_smpl_joints,
            mlp_obj_pose,
            mlp_obj_trans,
            mlp_output_pose,
            mlp_output_trans,
        ] = self.linears(device);
        EncoderOnly {
            mlp_smpl_pose,
            mlp_smpl_joints,
            mlp_obj_pose,
            mlp_obj_trans,
            mlp_output_pose,
            mlp_output_trans,
            transformer_model_pose: EncoderLayer::new(&self.sizes(), device),
            transformer_model_trans: EncoderLayer::new(&self.sizes(), device),
            config: self.clone(),
        }
    }

    /// The embeddings (human pose, joints, object rotation, translation) and the two heads.
    fn linears(&self, device: &Device) -> [Linear; 6] {
        let embed = |i: usize| LinearConfig::new(i, self.d_model).init(device);
        let head = || LinearConfig::new(self.d_model, 3).init(device);
        [
            embed(self.pose_dim),
            embed(self.joint_dim),
            embed(3),
            embed(3),
            head(),
            head(),
        ]
    }

    /// The object tokens: embeddings `[B, window, d]` with the positional encoding, the
    /// masked frames' content removed as [`Self::masked_tokens`] says.
    fn object_tokens(&self, embedded: Tensor<3>) -> Tensor<3> {
        let (pe, keep) = self.encoding_and_keep(&embedded.device());
        match self.masked_tokens {
            MaskedTokens::Zero => (embedded + pe) * keep,
            MaskedTokens::Position => embedded * keep + pe,
        }
    }

    /// The positional encoding `[1, window, d]` and the decoder-token keep mask `[1, window, 1]`.
    fn encoding_and_keep(&self, device: &Device) -> (Tensor<3>, Tensor<3>) {
        let pe = Tensor::<1>::from_floats(
            &*self
                .positional_encoding
                .shared_table(self.window, self.d_model),
            device,
        )
        .reshape([1, self.window, self.d_model]);
        let visible = self.visible();
        let keep: Vec<f32> = (0..self.window)
            .map(|t| if t < visible { 1.0 } else { 0.0 })
            .collect();
        let keep = Tensor::<1>::from_floats(keep.as_slice(), device).reshape([1, self.window, 1]);
        (pe, keep)
    }

    /// Frames of object context before the masked ones.
    pub fn visible(&self) -> usize {
        self.window - self.masked.min(self.window)
    }

    /// The heads' outputs, for the masked rows alone, as offsets of the whole window: with
    /// [`Self::residual`] plus the last visible row of the (normalised) object context; the
    /// visible rows zero. Nothing reads a prediction of a frame it was given, so the last
    /// layer computes none (a third of its work).
    fn prediction(
        &self,
        rotation: Tensor<3>,
        translation: Tensor<3>,
        context: [&Tensor<3>; 2],
    ) -> Prediction {
        let visible = self.visible();
        let whole = |x: Tensor<3>, context: &Tensor<3>| {
            let [b, rows, c] = x.dims();
            let x = if self.residual {
                let last =
                    context
                        .clone()
                        .slice(s![.., visible.saturating_sub(1)..visible.max(1), ..]);
                x + last.expand([b, rows, c])
            } else {
                x
            };
            if visible == 0 {
                return x;
            }
            let device = x.device();
            Tensor::cat(vec![Tensor::zeros([b, visible, c], &device), x], 1)
        };
        Prediction {
            rotation: whole(rotation, context[0]),
            translation: whole(translation, context[1]),
            gate: None,
            body_gate: None,
        }
    }

    pub fn init(&self, device: &Device) -> H2oca {
        let [
            mlp_smpl_pose,
            mlp_smpl_joints,
            mlp_obj_pose,
            mlp_obj_trans,
            mlp_output_pose,
            mlp_output_trans,
        ] = self.linears(device);
        H2oca {
            mlp_smpl_pose,
            mlp_smpl_joints,
            mlp_obj_pose,
            mlp_obj_trans,
            mlp_output_pose,
            mlp_output_trans,
            mlp_obj_anchor: self
                .anchor_inputs
                .then(|| LinearConfig::new(ANCHOR_INPUTS, self.d_model).init(device)),
            mlp_output_gate: self
                .gate
                .then(|| LinearConfig::new(self.d_model, ANCHORS).init(device)),
            mlp_output_body_gate: (self.gate && self.body_gate)
                .then(|| LinearConfig::new(self.d_model, ANCHORS).init(device)),
            transformer_model_pose: Transformer::new(&self.sizes(), device),
            transformer_model_trans: Transformer::new(&self.sizes(), device),
            config: self.clone(),
        }
    }
}

/// The network's output: object rotation and translation offsets for every frame
/// (`[B, window, 3]`; the last `masked` are the predictions), and with a gate its logits over
/// the anchors for the masked frames (`[B, masked, ANCHORS]`), and with a body gate its
/// logits alike.
pub struct Prediction {
    pub rotation: Tensor<3>,
    pub translation: Tensor<3>,
    pub gate: Option<Tensor<3>>,
    pub body_gate: Option<Tensor<3>>,
}

#[derive(Module, Debug)]
pub struct H2oca {
    pub mlp_smpl_pose: Linear,
    pub mlp_smpl_joints: Linear,
    pub mlp_obj_pose: Linear,
    pub mlp_obj_trans: Linear,
    pub mlp_output_pose: Linear,
    pub mlp_output_trans: Linear,
    /// The anchor inputs' embedding (with `anchor_inputs`).
    pub mlp_obj_anchor: Option<Linear>,
    /// The gate's head (with `gate`).
    pub mlp_output_gate: Option<Linear>,
    /// The body gate's head, on the encoders' output (with `gate` and `body_gate`).
    pub mlp_output_body_gate: Option<Linear>,
    pub transformer_model_pose: Transformer,
    pub transformer_model_trans: Transformer,
    #[module(skip)]
    pub config: H2ocaConfig,
}

impl H2oca {
    /// Inputs `[B, window, pose_dim]`, `[B, window, joint_dim]`, `[B, window, 3]` twice
    /// (no anchor inputs: see [`Self::forward_anchored`]).
    pub fn forward(
        &self,
        pose: Tensor<3>,
        joints: Tensor<3>,
        object_rotation: Tensor<3>,
        object_translation: Tensor<3>,
    ) -> Prediction {
        self.forward_anchored(pose, joints, object_rotation, object_translation, None)
    }

    /// [`Self::forward`] with the anchor inputs `[B, window, ANCHOR_INPUTS]` (read when the
    /// network has `anchor_inputs`; without them its object tokens have no anchor term).
    pub fn forward_anchored(
        &self,
        pose: Tensor<3>,
        joints: Tensor<3>,
        object_rotation: Tensor<3>,
        object_translation: Tensor<3>,
        anchor_inputs: Option<Tensor<3>>,
    ) -> Prediction {
        let c = &self.config;
        let device = pose.device();
        let (pe, _) = c.encoding_and_keep(&device);
        let mask = Tensor::<1, Bool>::from_bool(
            TensorData::new(
                c.decoder_mask.table(c.window, c.masked),
                [c.window * c.window],
            ),
            &device,
        )
        .reshape([c.window, c.window]);

        let context = [&object_rotation, &object_translation];
        let src_pose = ops::linear(&self.mlp_smpl_pose, pose) + pe.clone();
        let src_joints = ops::linear(&self.mlp_smpl_joints, joints) + pe;
        let anchor = match (&self.mlp_obj_anchor, anchor_inputs) {
            (Some(embed), Some(x)) => Some(ops::linear(embed, x)),
            _ => None,
        };
        let with_anchor = |x: Tensor<3>| match &anchor {
            Some(a) => x + a.clone(),
            None => x,
        };
        let tgt_rot = c.object_tokens(with_anchor(ops::linear(
            &self.mlp_obj_pose,
            object_rotation.clone(),
        )));
        let tgt_trans = c.object_tokens(with_anchor(ops::linear(
            &self.mlp_obj_trans,
            object_translation.clone(),
        )));
        let from = c.visible();
        let (rot, memory_pose) = self.transformer_model_pose.forward_with_memory(
            src_pose,
            tgt_rot,
            Some(mask.clone()),
            from,
        );
        let (trans, memory_joints) = self.transformer_model_trans.forward_with_memory(
            src_joints,
            tgt_trans,
            Some(mask),
            from,
        );
        // The gate reads both branches; the body gate both encoders' rows of the masked frames.
        let gate = self
            .mlp_output_gate
            .as_ref()
            .map(|head| ops::linear(head, rot.clone() + trans.clone()));
        let body_gate = self.mlp_output_body_gate.as_ref().map(|head| {
            let masked = (memory_pose + memory_joints).slice(s![.., from.., ..]);
            ops::linear(head, masked)
        });
        Prediction {
            gate,
            body_gate,
            ..c.prediction(
                ops::linear(&self.mlp_output_pose, rot),
                ops::linear(&self.mlp_output_trans, trans),
                context,
            )
        }
    }
}

/// The encoder-only baseline: object offsets alone, no human input.
#[derive(Module, Debug)]
pub struct EncoderOnly {
    pub mlp_smpl_pose: Linear,
    pub mlp_smpl_joints: Linear,
    pub mlp_obj_pose: Linear,
    pub mlp_obj_trans: Linear,
    pub mlp_output_pose: Linear,
    pub mlp_output_trans: Linear,
    pub transformer_model_pose: EncoderLayer,
    pub transformer_model_trans: EncoderLayer,
    #[module(skip)]
    pub config: H2ocaConfig,
}

impl EncoderOnly {
    /// Object offsets `[B, window, 3]` twice (their last `masked` frames are not seen).
    pub fn forward(&self, object_rotation: Tensor<3>, object_translation: Tensor<3>) -> Prediction {
        let c = &self.config;
        let rot = c.object_tokens(ops::linear(&self.mlp_obj_pose, object_rotation.clone()));
        let trans = c.object_tokens(ops::linear(&self.mlp_obj_trans, object_translation.clone()));
        let from = c.visible();
        c.prediction(
            ops::linear(
                &self.mlp_output_pose,
                self.transformer_model_pose.forward_from(rot, None, from),
            ),
            ops::linear(
                &self.mlp_output_trans,
                self.transformer_model_trans.forward_from(trans, None, from),
            ),
            [&object_rotation, &object_translation],
        )
    }
}

/// Which network: the full H2O-CA or the encoder-only baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Architecture {
    #[default]
    H2oca,
    EncoderOnly,
}

impl Architecture {
    pub fn name(self) -> &'static str {
        match self {
            Self::H2oca => "h2oca",
            Self::EncoderOnly => "encoder-only",
        }
    }
}

/// Either network, behind one forward pass (the encoder-only one ignores the human input).
/// (A process holds one or two, so the variants' size difference does not matter.)
#[allow(clippy::large_enum_variant)]
#[derive(Module, Debug)]
pub enum Network {
    H2oca(H2oca),
    EncoderOnly(EncoderOnly),
}

impl Network {
    pub fn new(architecture: Architecture, config: &H2ocaConfig, device: &Device) -> Self {
        match architecture {
            Architecture::H2oca => Self::H2oca(config.init(device)),
            Architecture::EncoderOnly => Self::EncoderOnly(config.init_encoder_only(device)),
        }
    }

    pub fn architecture(&self) -> Architecture {
        match self {
            Self::H2oca(_) => Architecture::H2oca,
            Self::EncoderOnly(_) => Architecture::EncoderOnly,
        }
    }

    pub fn config(&self) -> &H2ocaConfig {
        match self {
            Self::H2oca(m) => &m.config,
            Self::EncoderOnly(m) => &m.config,
        }
    }

    /// This network read by the tracker as `settings` say ([`H2ocaConfig::tracking_of`]); its
    /// weights and its own sizes and choices unchanged.
    pub fn tracked_as(mut self, settings: &H2ocaConfig) -> Self {
        let config = match &mut self {
            Self::H2oca(m) => &mut m.config,
            Self::EncoderOnly(m) => &mut m.config,
        };
        *config = config.tracking_of(settings);
        self
    }

    pub fn device(&self) -> Device {
        match self {
            Self::H2oca(m) => m.mlp_obj_pose.weight.val().device(),
            Self::EncoderOnly(m) => m.mlp_obj_pose.weight.val().device(),
        }
    }

    pub fn forward(
        &self,
        pose: Tensor<3>,
        joints: Tensor<3>,
        object_rotation: Tensor<3>,
        object_translation: Tensor<3>,
    ) -> Prediction {
        self.forward_anchored(pose, joints, object_rotation, object_translation, None)
    }

    /// [`Self::forward`] with the anchor inputs (see [`H2oca::forward_anchored`]; the
    /// encoder-only network reads neither them nor the human input).
    pub fn forward_anchored(
        &self,
        pose: Tensor<3>,
        joints: Tensor<3>,
        object_rotation: Tensor<3>,
        object_translation: Tensor<3>,
        anchor_inputs: Option<Tensor<3>>,
    ) -> Prediction {
        match self {
            Self::H2oca(m) => m.forward_anchored(
                pose,
                joints,
                object_rotation,
                object_translation,
                anchor_inputs,
            ),
            Self::EncoderOnly(m) => m.forward(object_rotation, object_translation),
        }
    }

    /// Whether the network has a gate (the tracker then moves the object as it picks).
    pub fn has_gate(&self) -> bool {
        matches!(self, Self::H2oca(m) if m.mlp_output_gate.is_some())
    }

    /// Whether the network has a body gate (`H2ocaConfig::body_gate`).
    pub fn has_body_gate(&self) -> bool {
        matches!(self, Self::H2oca(m) if m.mlp_output_body_gate.is_some())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals_name_what_is_wrong() {
        let with = |f: fn(&mut H2ocaConfig)| {
            let mut c = H2ocaConfig::default();
            f(&mut c);
            c.validate().unwrap_err().to_string()
        };
        assert_eq!(H2ocaConfig::default().validate(), Ok(()));
        assert_eq!(with(|c| c.pose_dim = 0), "pose_dim must be at least 1");
        assert_eq!(with(|c| c.heads = 3), "3 heads do not divide d_model 128");
        assert_eq!(
            with(|c| c.masked = 12),
            "window 12 with 12 masked frames (expected 0 < masked < window <= 4096)"
        );
        assert_eq!(
            with(|c| c.decoder_layers = 300),
            "2 encoder and 300 decoder layers (at most 256 each)"
        );
        assert_eq!(
            with(|c| c.dropout = 1.5),
            "dropout 1.5 (expected 0 <= dropout < 1)"
        );
        assert_eq!(
            with(|c| c.one_hand_share = f32::NAN),
            "one_hand_share NaN (expected 0 <= one_hand_share <= 1)"
        );
        assert_eq!(
            with(|c| c.one_hand_share = 1.5),
            "one_hand_share 1.5 (expected 0 <= one_hand_share <= 1)"
        );
        assert_eq!(
            with(|c| c.gate_horizon_weight = -0.5),
            "gate_horizon_weight -0.5 (expected 0 <= gate_horizon_weight <= 1)"
        );
        assert_eq!(
            with(|c| c.grasp_lag = 9),
            "grasp_lag 9 (expected at most 8 frames)"
        );
        assert_eq!(
            with(|c| c.put_down = 1.0),
            "put_down 1 (expected 0 <= put_down < 1)"
        );
        assert_eq!(
            with(|c| c.release_dip = 0.0),
            "release_dip 0 (expected 0 < release_dip <= 1)"
        );
        assert_eq!(
            with(|c| c.release_dip = f64::NAN),
            "release_dip NaN (expected 0 < release_dip <= 1)"
        );
        let longest = H2ocaConfig {
            grasp_lag: HINDSIGHT,
            ..H2ocaConfig::default()
        };
        assert_eq!(longest.validate(), Ok(()));
        let alone = H2ocaConfig {
            release_dip: 1.0,
            ..H2ocaConfig::default()
        };
        assert_eq!(alone.validate(), Ok(()));
    }

    #[test]
    fn masked_tokens_are_zero_or_their_position_alone() {
        let device = Device::flex();
        let config = H2ocaConfig {
            d_model: 8,
            ..H2ocaConfig::original()
        };
        let embedded = Tensor::<3>::ones([1, 12, 8], &device) * 3.0;
        let (pe, _) = config.encoding_and_keep(&device);
        let rows = |t: Tensor<3>| t.into_data().try_to_vec::<f32>().unwrap();
        let zero = rows(config.object_tokens(embedded.clone()));
        let position = rows(
            H2ocaConfig {
                masked_tokens: MaskedTokens::Position,
                ..config.clone()
            }
            .object_tokens(embedded),
        );
        let pe = rows(pe);
        for (i, ((z, p), e)) in zero.iter().zip(&position).zip(&pe).enumerate() {
            if i / 8 < 8 {
                // Visible frames: content and position, either way.
                assert_eq!((*z, *p), (3.0 + e, 3.0 + e), "element {i}");
            } else {
                assert_eq!((*z, *p), (0.0, *e), "element {i}");
            }
        }
    }
}
