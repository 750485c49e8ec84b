//! A post-norm encoder-decoder Transformer laid out as PyTorch's `nn.Transformer` (reference
//! `original-h2oca.md` §3.5): packed Q/K/V in-projection, exact GELU, LayerNorm eps 1e-5, a final
//! norm after each stack, dropout on residual branches, the feed-forward and attention weights.
//! Parameter names follow PyTorch's state-dict keys.

use burn::module::{Module, Param};
use burn::nn::{
    Dropout, DropoutConfig, Gelu, Initializer, LayerNorm, LayerNormConfig, Linear, LinearConfig,
};
use burn::prelude::*;

use crate::ops;

/// Sizes of one Transformer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransformerSizes {
    pub d_model: usize,
    pub heads: usize,
    pub encoder_layers: usize,
    pub decoder_layers: usize,
    pub feed_forward: usize,
    pub dropout: f64,
}

/// Multi-head attention with PyTorch's packed projection (`in_proj_weight` `[3d, d]`).
#[derive(Module, Debug)]
pub struct MultiHeadAttention {
    pub in_proj_weight: Param<Tensor<2>>,
    pub in_proj_bias: Param<Tensor<1>>,
    pub out_proj: Linear,
    pub dropout: Dropout,
    pub heads: usize,
}

impl MultiHeadAttention {
    pub fn new(d: usize, heads: usize, dropout: f64, device: &Device) -> Self {
        assert!(
            d.is_multiple_of(heads),
            "d_model {d} is not a multiple of {heads} heads"
        );
        let xavier = Initializer::XavierUniform { gain: 1.0 };
        Self {
            // PyTorch draws the packed weight as one [3d, d] matrix: fan_in d, fan_out 3d.
            in_proj_weight: xavier.init_with([3 * d, d], Some(d), Some(3 * d), device),
            in_proj_bias: Initializer::Zeros.init([3 * d], device),
            out_proj: LinearConfig::new(d, d)
                .with_initializer(Initializer::XavierUniform { gain: 1.0 })
                .init(device)
                .zero_bias(),
            dropout: DropoutConfig::new(dropout).init(),
            heads,
        }
    }

    /// `query` `[B, Tq, d]` attends to `memory` `[B, Tk, d]`; `mask` `[Tq, Tk]` blocks where true.
    pub fn forward(
        &self,
        query: Tensor<3>,
        memory: Tensor<3>,
        mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        let d = query.dims()[2];
        let w = self.in_proj_weight.val();
        let bias = self.in_proj_bias.val();
        let project = |x: Tensor<3>, k: usize| {
            let wk = w.clone().slice(s![k * d..(k + 1) * d, ..]).transpose();
            let bk = bias.clone().slice(s![k * d..(k + 1) * d]);
            ops::affine(x, wk, Some(bk))
        };
        let (q, k, v) = (
            project(query, 0),
            project(memory.clone(), 1),
            project(memory, 2),
        );
        let out = ops::attention(q, k, v, mask, self.heads, &self.dropout);
        ops::linear(&self.out_proj, out)
    }
}

/// Zeroing a linear layer's bias (PyTorch's attention projections start with zero biases).
trait ZeroBias {
    fn zero_bias(self) -> Self;
}

impl ZeroBias for Linear {
    fn zero_bias(mut self) -> Self {
        if let Some(b) = &self.bias {
            let shape = b.val().dims();
            self.bias = Some(Initializer::Zeros.init(shape, &b.val().device()));
        }
        self
    }
}

/// Rows `from..` of `x` `[B, T, d]` and of the mask's query rows `[T, Tk]`.
fn rows_from(
    x: &Tensor<3>,
    mask: Option<Tensor<2, Bool>>,
    from: usize,
) -> (Tensor<3>, Option<Tensor<2, Bool>>) {
    if from == 0 {
        return (x.clone(), mask);
    }
    (
        x.clone().slice(s![.., from.., ..]),
        mask.map(|m| m.slice(s![from.., ..])),
    )
}

/// PyTorch's feed-forward: `linear2(dropout(gelu(linear1(x))))`, Xavier weights.
fn feed_forward(d: usize, ff: usize, device: &Device) -> (Linear, Linear) {
    let xavier = Initializer::XavierUniform { gain: 1.0 };
    // Biases keep PyTorch's default U(+-1/sqrt(fan_in)), which is KaimingUniform(1/sqrt(3)).
    let default_bias = LinearConfig::new(d, ff).initializer;
    let with = |i, o| {
        let mut l = LinearConfig::new(i, o)
            .with_initializer(xavier.clone())
            .init(device);
        l.bias = Some(default_bias.init_with([o], Some(i), Some(o), device));
        l
    };
    (with(d, ff), with(ff, d))
}

#[derive(Module, Debug)]
pub struct EncoderLayer {
    pub self_attn: MultiHeadAttention,
    pub linear1: Linear,
    pub linear2: Linear,
    pub norm1: LayerNorm,
    pub norm2: LayerNorm,
    pub dropout: Dropout,
    /// PyTorch's layer has its activation as a member; it is not called (the feed-forward
    /// applies the crate's own exact GELU).
    pub gelu: Gelu,
}

impl EncoderLayer {
    pub fn new(s: &TransformerSizes, device: &Device) -> Self {
        let (linear1, linear2) = feed_forward(s.d_model, s.feed_forward, device);
        Self {
            self_attn: MultiHeadAttention::new(s.d_model, s.heads, s.dropout, device),
            linear1,
            linear2,
            norm1: LayerNormConfig::new(s.d_model).init(device),
            norm2: LayerNormConfig::new(s.d_model).init(device),
            dropout: DropoutConfig::new(s.dropout).init(),
            gelu: Gelu::new(),
        }
    }

    pub fn forward(&self, x: Tensor<3>, mask: Option<Tensor<2, Bool>>) -> Tensor<3> {
        self.forward_from(x, mask, 0)
    }

    /// Rows `from..` of [`Self::forward`]: the queries, norms and feed-forward of those rows
    /// alone (the keys and values still come from every row).
    pub fn forward_from(
        &self,
        x: Tensor<3>,
        mask: Option<Tensor<2, Bool>>,
        from: usize,
    ) -> Tensor<3> {
        let (rows, mask) = rows_from(&x, mask, from);
        let a = self.self_attn.forward(rows.clone(), x, mask);
        let x = self.norm1.forward(rows + ops::dropout(&self.dropout, a));
        let f = ops::feed_forward(&self.linear1, &self.linear2, &self.dropout, x.clone());
        self.norm2.forward(x + ops::dropout(&self.dropout, f))
    }
}

#[derive(Module, Debug)]
pub struct DecoderLayer {
    pub self_attn: MultiHeadAttention,
    pub multihead_attn: MultiHeadAttention,
    pub linear1: Linear,
    pub linear2: Linear,
    pub norm1: LayerNorm,
    pub norm2: LayerNorm,
    pub norm3: LayerNorm,
    pub dropout: Dropout,
    /// PyTorch's layer has its activation as a member; it is not called (the feed-forward
    /// applies the crate's own exact GELU).
    pub gelu: Gelu,
}

impl DecoderLayer {
    pub fn new(s: &TransformerSizes, device: &Device) -> Self {
        let (linear1, linear2) = feed_forward(s.d_model, s.feed_forward, device);
        Self {
            self_attn: MultiHeadAttention::new(s.d_model, s.heads, s.dropout, device),
            multihead_attn: MultiHeadAttention::new(s.d_model, s.heads, s.dropout, device),
            linear1,
            linear2,
            norm1: LayerNormConfig::new(s.d_model).init(device),
            norm2: LayerNormConfig::new(s.d_model).init(device),
            norm3: LayerNormConfig::new(s.d_model).init(device),
            dropout: DropoutConfig::new(s.dropout).init(),
            gelu: Gelu::new(),
        }
    }

    pub fn forward(
        &self,
        y: Tensor<3>,
        memory: Tensor<3>,
        mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        self.forward_from(y, memory, mask, 0)
    }

    /// Rows `from..` of [`Self::forward`], as [`EncoderLayer::forward_from`].
    pub fn forward_from(
        &self,
        y: Tensor<3>,
        memory: Tensor<3>,
        mask: Option<Tensor<2, Bool>>,
        from: usize,
    ) -> Tensor<3> {
        let (rows, mask) = rows_from(&y, mask, from);
        let a = self.self_attn.forward(rows.clone(), y, mask);
        let y = self.norm1.forward(rows + ops::dropout(&self.dropout, a));
        let c = self.multihead_attn.forward(y.clone(), memory, None);
        let y = self.norm2.forward(y + ops::dropout(&self.dropout, c));
        let f = ops::feed_forward(&self.linear1, &self.linear2, &self.dropout, y.clone());
        self.norm3.forward(y + ops::dropout(&self.dropout, f))
    }
}

#[derive(Module, Debug)]
pub struct Encoder {
    pub layers: Vec<EncoderLayer>,
    pub norm: LayerNorm,
}

#[derive(Module, Debug)]
pub struct Decoder {
    pub layers: Vec<DecoderLayer>,
    pub norm: LayerNorm,
}

/// `nn.Transformer`: encoder stack (final norm), decoder stack (final norm).
#[derive(Module, Debug)]
pub struct Transformer {
    pub encoder: Encoder,
    pub decoder: Decoder,
}

impl Transformer {
    pub fn new(s: &TransformerSizes, device: &Device) -> Self {
        Self {
            encoder: Encoder {
                layers: (0..s.encoder_layers)
                    .map(|_| EncoderLayer::new(s, device))
                    .collect(),
                norm: LayerNormConfig::new(s.d_model).init(device),
            },
            decoder: Decoder {
                layers: (0..s.decoder_layers)
                    .map(|_| DecoderLayer::new(s, device))
                    .collect(),
                norm: LayerNormConfig::new(s.d_model).init(device),
            },
        }
    }

    /// `src` `[B, Ts, d]` (no mask), `tgt` `[B, Tt, d]` with `tgt_mask` `[Tt, Tt]`.
    pub fn forward(
        &self,
        src: Tensor<3>,
        tgt: Tensor<3>,
        tgt_mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        self.forward_from(src, tgt, tgt_mask, 0)
    }

    /// Rows `from..` of [`Self::forward`]'s output: the last decoder layer computes only those.
    pub fn forward_from(
        &self,
        src: Tensor<3>,
        tgt: Tensor<3>,
        tgt_mask: Option<Tensor<2, Bool>>,
        from: usize,
    ) -> Tensor<3> {
        self.forward_with_memory(src, tgt, tgt_mask, from).0
    }

    /// [`Self::forward_from`] and the encoder's output `[B, Ts, d]` (what the decoder reads of
    /// `src`).
    pub fn forward_with_memory(
        &self,
        src: Tensor<3>,
        tgt: Tensor<3>,
        tgt_mask: Option<Tensor<2, Bool>>,
        from: usize,
    ) -> (Tensor<3>, Tensor<3>) {
        let mut memory = src;
        for layer in &self.encoder.layers {
            memory = layer.forward(memory, None);
        }
        let memory = self.encoder.norm.forward(memory);
        let mut y = tgt;
        let last = self.decoder.layers.len().saturating_sub(1);
        for (i, layer) in self.decoder.layers.iter().enumerate() {
            let keep = if i == last { from } else { 0 };
            y = layer.forward_from(y, memory.clone(), tgt_mask.clone(), keep);
        }
        if self.decoder.layers.is_empty() {
            y = y.slice(s![.., from.., ..]);
        }
        (self.decoder.norm.forward(y), memory)
    }
}
