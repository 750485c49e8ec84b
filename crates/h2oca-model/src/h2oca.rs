//! H2O-CA (reference `original-h2oca.md` §3.1-3.2): two independent encoder-decoder
//! transformers. Rotation: SMPL pose offsets (encoder) to object rotation offsets (decoder);
//! translation: joint offsets to object translation offsets. The object's last `masked`
//! decoder tokens are zeroed after the positional encoding is added, so they carry nothing.
//! Field names follow the original's `CombinedTrans` state-dict keys.

use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use serde::{Deserialize, Serialize};

use crate::encoding::{DecoderMask, PositionalEncoding};
use crate::transformer::{EncoderLayer, Transformer, TransformerSizes};

/// Every size and choice of the network; the defaults are the original's.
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
        }
    }
}

impl H2ocaConfig {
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

    /// The positional encoding `[1, window, d]` and the decoder-token keep mask `[1, window, 1]`.
    fn encoding_and_keep(&self, device: &Device) -> (Tensor<3>, Tensor<3>) {
        let pe = Tensor::<1>::from_floats(
            self.positional_encoding
                .table(self.window, self.d_model)
                .as_slice(),
            device,
        )
        .reshape([1, self.window, self.d_model]);
        let visible = self.window - self.masked.min(self.window);
        let keep: Vec<f32> = (0..self.window)
            .map(|t| if t < visible { 1.0 } else { 0.0 })
            .collect();
        let keep = Tensor::<1>::from_floats(keep.as_slice(), device).reshape([1, self.window, 1]);
        (pe, keep)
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
            transformer_model_pose: Transformer::new(&self.sizes(), device),
            transformer_model_trans: Transformer::new(&self.sizes(), device),
            config: self.clone(),
        }
    }
}

/// The network's output: object rotation and translation offsets for every frame
/// (`[B, window, 3]`; the last `masked` are the predictions).
pub struct Prediction {
    pub rotation: Tensor<3>,
    pub translation: Tensor<3>,
}

#[derive(Module, Debug)]
pub struct H2oca {
    pub mlp_smpl_pose: Linear,
    pub mlp_smpl_joints: Linear,
    pub mlp_obj_pose: Linear,
    pub mlp_obj_trans: Linear,
    pub mlp_output_pose: Linear,
    pub mlp_output_trans: Linear,
    pub transformer_model_pose: Transformer,
    pub transformer_model_trans: Transformer,
    #[module(skip)]
    pub config: H2ocaConfig,
}

impl H2oca {
    /// Inputs `[B, window, pose_dim]`, `[B, window, joint_dim]`, `[B, window, 3]` twice.
    pub fn forward(
        &self,
        pose: Tensor<3>,
        joints: Tensor<3>,
        object_rotation: Tensor<3>,
        object_translation: Tensor<3>,
    ) -> Prediction {
        let c = &self.config;
        let device = pose.device();
        let (pe, keep) = c.encoding_and_keep(&device);
        let mask = Tensor::<1, Bool>::from_bool(
            TensorData::new(
                c.decoder_mask.table(c.window, c.masked),
                [c.window * c.window],
            ),
            &device,
        )
        .reshape([c.window, c.window]);

        let src_pose = self.mlp_smpl_pose.forward(pose) + pe.clone();
        let src_joints = self.mlp_smpl_joints.forward(joints) + pe.clone();
        let tgt_rot = (self.mlp_obj_pose.forward(object_rotation) + pe.clone()) * keep.clone();
        let tgt_trans = (self.mlp_obj_trans.forward(object_translation) + pe) * keep;
        let rot = self
            .transformer_model_pose
            .forward(src_pose, tgt_rot, Some(mask.clone()));
        let trans = self
            .transformer_model_trans
            .forward(src_joints, tgt_trans, Some(mask));
        Prediction {
            rotation: self.mlp_output_pose.forward(rot),
            translation: self.mlp_output_trans.forward(trans),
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
        let (pe, keep) = self.config.encoding_and_keep(&object_rotation.device());
        let rot = (self.mlp_obj_pose.forward(object_rotation) + pe.clone()) * keep.clone();
        let trans = (self.mlp_obj_trans.forward(object_translation) + pe) * keep;
        Prediction {
            rotation: self
                .mlp_output_pose
                .forward(self.transformer_model_pose.forward(rot, None)),
            translation: self
                .mlp_output_trans
                .forward(self.transformer_model_trans.forward(trans, None)),
        }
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
        match self {
            Self::H2oca(m) => m.forward(pose, joints, object_rotation, object_translation),
            Self::EncoderOnly(m) => m.forward(object_rotation, object_translation),
        }
    }
}
