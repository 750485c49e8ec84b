//! Training losses (reference `original-h2oca.md` §4.3): rotation error through the 6D
//! representation of Rodrigues' matrix in the original's flattening, or the geodesic angle, or
//! plain axis-angle MSE (the chain variant's); translation MSE; weights lambda1 and lambda2; over
//! the next frame only or the next four.

use burn::prelude::*;
use serde::{Deserialize, Serialize};

use crate::Prediction;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RotationLoss {
    /// MSE of the 6D representations `(R00, R01, R10, R11, R20, R21)` of `R(offset)`.
    #[default]
    SixD,
    /// Mean geodesic angle between `R(predicted)` and `R(target)` (radians).
    Geodesic,
    /// MSE of the axis-angle offsets themselves.
    AxisAngle,
}

/// Which predicted frames the loss reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LossFrames {
    /// Every masked frame (8-11 of 12): the original's default.
    #[default]
    Masked,
    /// The first masked frame only (8): the next-frame variant.
    NextFrame,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LossConfig {
    pub rotation: RotationLoss,
    pub frames: LossFrames,
    /// lambda1, the rotation term's weight.
    pub rotation_weight: f64,
    /// lambda2, the translation term's weight.
    pub translation_weight: f64,
    /// The gate's cross-entropy weight (networks with a gate).
    pub gate_weight: f64,
    /// How much more a frame whose anchor differs from the last visible frame's counts in the
    /// gate's loss: grasps and releases are rare, and a tracker that misses one stays wrong.
    pub gate_change_weight: f64,
}

impl Default for LossConfig {
    fn default() -> Self {
        Self {
            rotation: RotationLoss::SixD,
            frames: LossFrames::Masked,
            rotation_weight: 1.0,
            translation_weight: 1.0,
            gate_weight: 1.0,
            gate_change_weight: 10.0,
        }
    }
}

/// The loss and its terms (scalars, `[1]`).
pub struct Losses {
    pub total: Tensor<1>,
    pub rotation: Tensor<1>,
    pub translation: Tensor<1>,
    /// The gate's cross-entropy (networks with a gate, given the anchors).
    pub gate: Option<Tensor<1>>,
    /// The body gate's, alike (networks with one); it weighs `gate_weight` as the gate does.
    pub body_gate: Option<Tensor<1>>,
}

/// Rotation matrices `[N, 3, 3]` of rotation vectors `[N, 3]`:
/// `R = I + sin(t) K + (1 - cos(t)) K^2` with `K` the cross-product matrix of the unit axis
/// (the axis of a zero vector is taken as zero, which gives `I`).
pub fn rodrigues(v: Tensor<2>) -> Tensor<3> {
    let [n, _] = v.dims();
    let device = v.device();
    let theta = v.clone().powf_scalar(2.0).sum_dim(1).sqrt(); // [N, 1]
    let k = v / theta.clone().clamp_min(1e-12);
    let (x, y, z) = (
        k.clone().slice(s![.., 0..1]),
        k.clone().slice(s![.., 1..2]),
        k.slice(s![.., 2..3]),
    );
    let zero = Tensor::<2>::zeros([n, 1], &device);
    // Rows of K, each [N, 3], stacked into [N, 3, 3].
    let rows = [
        Tensor::cat(vec![zero.clone(), -z.clone(), y.clone()], 1),
        Tensor::cat(vec![z, zero.clone(), -x.clone()], 1),
        Tensor::cat(vec![-y, x, zero], 1),
    ];
    let kmat: Tensor<3> = Tensor::stack(rows.to_vec(), 1);
    let eye = Tensor::<2>::eye(3, &device)
        .unsqueeze::<3>()
        .expand([n, 3, 3]);
    let s = theta.clone().sin().reshape([n, 1, 1]);
    let c = (Tensor::ones_like(&theta) - theta.cos()).reshape([n, 1, 1]);
    eye + kmat.clone() * s + kmat.clone().matmul(kmat) * c
}

/// The original's 6D flattening of `[N, 3, 3]`: the first two columns, row by row, `[N, 6]`.
pub fn six_d(r: Tensor<3>) -> Tensor<2> {
    let [n, _, _] = r.dims();
    r.slice(s![.., .., 0..2]).reshape([n, 6])
}

impl LossConfig {
    /// The loss of `prediction` against target offsets `[B, W, 3]`, over the frames chosen
    /// (`masked` trailing frames of each window).
    pub fn loss(
        &self,
        prediction: &Prediction,
        rotation: Tensor<3>,
        translation: Tensor<3>,
        masked: usize,
    ) -> Losses {
        self.loss_with_anchors(prediction, rotation, translation, None, masked)
    }

    /// [`Self::loss`] plus, for a network with a gate, the cross-entropy of its logits (and of
    /// its body gate's) against `anchors`, one-hot `[B, W, ANCHORS]`, over the same frames,
    /// frames whose anchor changed since the last visible one weighted by `gate_change_weight`.
    pub fn loss_with_anchors(
        &self,
        prediction: &Prediction,
        rotation: Tensor<3>,
        translation: Tensor<3>,
        anchors: Option<Tensor<3>>,
        masked: usize,
    ) -> Losses {
        let [b, w, _] = rotation.dims();
        let first = w - masked.min(w);
        let last = match self.frames {
            LossFrames::Masked => w,
            LossFrames::NextFrame => first + 1,
        };
        let n = b * (last - first);
        let pick = |t: Tensor<3>| t.slice(s![.., first..last, ..]).reshape([n, 3]);
        let (pr, tr) = (pick(prediction.rotation.clone()), pick(rotation));
        let (pt, tt) = (pick(prediction.translation.clone()), pick(translation));
        let rot = match self.rotation {
            RotationLoss::SixD => (six_d(rodrigues(pr)) - six_d(rodrigues(tr)))
                .powf_scalar(2.0)
                .mean(),
            RotationLoss::AxisAngle => (pr - tr).powf_scalar(2.0).mean(),
            RotationLoss::Geodesic => {
                // trace(Rp^T Rt) = sum of the element-wise product.
                let trace = (rodrigues(pr) * rodrigues(tr))
                    .sum_dim(2)
                    .sum_dim(1)
                    .reshape([n]);
                let cos = ((trace - 1.0) * 0.5).clamp(-1.0 + 1e-7, 1.0 - 1e-7);
                cos.acos().mean()
            }
        };
        let trans = (pt - tt).powf_scalar(2.0).mean();
        // The logits cover the masked frames alone; a frame whose anchor changed since the
        // last visible one weighs `gate_change_weight`, any other 1.
        let cross_entropy = |logits: &Tensor<3>, anchors: &Tensor<3>| {
            let k = anchors.dims()[2];
            let frames = last - first;
            let before = anchors
                .clone()
                .slice(s![.., first - 1..first, ..])
                .expand([b, frames, k])
                .reshape([n, k]);
            let picked = anchors
                .clone()
                .slice(s![.., first..last, ..])
                .reshape([n, k]);
            // 1 where the anchor is the one before, 0 where it changed.
            let same = (picked.clone() * before).sum_dim(1);
            let weight = (same.clone().neg() + 1.0) * self.gate_change_weight + same;
            let logits = logits.clone().slice(s![.., 0..frames, ..]).reshape([n, k]);
            let log_p = burn::tensor::activation::log_softmax(logits, 1);
            let per_frame = -(log_p * picked).sum_dim(1);
            (per_frame * weight.clone()).sum() / weight.sum()
        };
        let of = |logits: &Option<Tensor<3>>| {
            logits
                .as_ref()
                .zip(anchors.as_ref())
                .map(|(l, a)| cross_entropy(l, a))
        };
        let (gate, body_gate) = (of(&prediction.gate), of(&prediction.body_gate));
        let mut total =
            rot.clone() * self.rotation_weight + trans.clone() * self.translation_weight;
        for g in gate.iter().chain(&body_gate) {
            total = total + g.clone() * self.gate_weight;
        }
        Losses {
            total,
            rotation: rot,
            translation: trans,
            gate,
            body_gate,
        }
    }
}
