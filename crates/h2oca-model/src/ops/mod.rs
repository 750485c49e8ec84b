//! The network's operations, one entry each: the layers call these and never look at the
//! device. Each entry picks this crate's CPU kernel (burn's flex backend) or burn's generic
//! operations. burn's internals (flex tensors, the dispatch device, backend extensions) are
//! used in this module alone.

mod attention;
mod dropout;
mod elementwise;
mod feed_forward;
mod gelu;
mod matmul;

use burn::backend::flex::{FlexTensor, Layout};
use burn::backend::{DType, DispatchDevice};
use burn::nn::{Dropout, Linear};
use burn::prelude::*;
use burn::tensor::activation::softmax;
use burn::tensor::{Bytes, Shape};

/// A linear layer's forward pass through [`affine`].
pub(crate) fn linear(layer: &Linear, x: Tensor<3>) -> Tensor<3> {
    affine(x, layer.weight.val(), layer.bias.as_ref().map(|b| b.val()))
}

/// `x [B, T, in] · weight [in, out] + bias`: on the CPU the product by gemm straight into a
/// new buffer, with its own backward pass; elsewhere burn's `linear`.
pub(crate) fn affine(x: Tensor<3>, weight: Tensor<2>, bias: Option<Tensor<1>>) -> Tensor<3> {
    if !is_cpu(&x.device()) {
        return burn::tensor::module::linear(x, weight, bias);
    }
    matmul::linear(x, weight, bias)
}

/// Scaled dot-product attention over the heads, `softmax(q kᵀ / √dh + mask) v`: `q [B, Tq,
/// d]` attends to `k`, `v` `[B, Tk, d]` with `heads` heads of `d / heads` channels; `mask`
/// `[Tq, Tk]` blocks where true; dropout on the attention weights. In inference on the CPU
/// (f32, at most 16 keys) one fused loop per window; otherwise burn's operations.
pub(crate) fn attention(
    q: Tensor<3>,
    k: Tensor<3>,
    v: Tensor<3>,
    mask: Option<Tensor<2, Bool>>,
    heads: usize,
    dropout: &Dropout,
) -> Tensor<3> {
    let [b, tq, d] = q.dims();
    let tk = k.dims()[1];
    let device = q.device();
    if !device.is_autodiff() && q.dtype() == DType::F32 && tk <= attention::KEYS && is_cpu(&device)
    {
        return attention::fused(q, k, v, mask, heads);
    }
    let split = |x: Tensor<3>, t: usize| x.reshape([b, t, heads, d / heads]).swap_dims(1, 2);
    let (q, k, v) = (split(q, tq), split(k, tk), split(v, tk));
    let mut scores = q.matmul(k.swap_dims(2, 3)) * (1.0 / ((d / heads) as f64).sqrt());
    if let Some(mask) = mask {
        let mask: Tensor<4, Bool> = mask.unsqueeze::<4>().expand([b, heads, tq, tk]);
        scores = scores.mask_fill(mask, f32::NEG_INFINITY);
    }
    let weights = self::dropout(dropout, softmax(scores, 3));
    weights.matmul(v).swap_dims(1, 2).reshape([b, tq, d])
}

/// The transformer layers' feed-forward, `linear2(dropout(gelu(linear1(x))))` of `x [B, T,
/// d]`: fused in inference on the CPU (both layers with biases), layer by layer otherwise.
pub(crate) fn feed_forward(
    linear1: &Linear,
    linear2: &Linear,
    dropout: &Dropout,
    x: Tensor<3>,
) -> Tensor<3> {
    let device = x.device();
    let fusable = !device.is_autodiff()
        && is_cpu(&device)
        && linear1.bias.is_some()
        && linear2.bias.is_some();
    if !fusable {
        let hidden = gelu(linear(linear1, x));
        return linear(linear2, self::dropout(dropout, hidden));
    }
    feed_forward::fused(linear1, linear2, x)
}

/// The exact GELU, `x Φ(x)`: this crate's vectorised one (with its own backward pass) on the
/// CPU, burn's elsewhere.
pub(crate) fn gelu<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    if is_cpu(&x.device()) {
        gelu::fast(x)
    } else {
        burn::tensor::activation::gelu(x)
    }
}

/// `dropout`'s forward: as `Dropout::forward` (nothing in eval mode, off an autodiff device
/// or at probability 0), with a faster mask drawn from one seed of the device's generator.
pub(crate) fn dropout<const D: usize>(dropout: &Dropout, input: Tensor<D>) -> Tensor<D> {
    if !dropout.training.is_enabled() || !input.device().is_autodiff() || dropout.prob == 0.0 {
        return input;
    }
    let device = input.device();
    let shape = input.shape();
    let mask = dropout::mask(
        shape.num_elements(),
        1.0 - dropout.prob,
        dropout::seed(&device),
    );
    input * Tensor::<D>::from_data(TensorData::new(mask, shape), &device)
}

/// Whether `device` is the CPU backend (autodiff or not), where this module's kernels run.
fn is_cpu(device: &Device) -> bool {
    matches!(
        device.as_dispatch().clone().inner(),
        DispatchDevice::Flex(_)
    )
}

/// A contiguous f32 tensor of the CPU backend holding `values`.
fn cpu_tensor(values: Vec<f32>, shape: Shape) -> FlexTensor {
    FlexTensor::new(
        Bytes::from_elems(values),
        Layout::contiguous(shape),
        DType::F32,
    )
}
