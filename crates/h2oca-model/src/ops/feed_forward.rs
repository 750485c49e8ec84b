//! The fused feed-forward of `ops::feed_forward` in inference on the CPU.
//!
//! The hidden activations (`[B T, 2048]`, 25 MB at batch 256) are never whole: each task takes
//! a block of rows, multiplies it by the first weight into a buffer that stays in its core's
//! cache, adds the bias and applies GELU there, and multiplies the result by the second weight
//! straight into the output rows, which hold the second bias. Unfused, the hidden matrix went
//! to memory and back three times (product, bias, GELU) (`bench/NOTES.md`).

use burn::backend::flex::FlexTensor;
use burn::backend::ops::FloatTensorOps;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, DType, Dispatch, Flex, backend_extension};
use burn::nn::Linear;
use burn::prelude::*;
use rayon::prelude::*;

use super::elementwise;
use super::gelu::{self, FastGelu};
use super::matmul::{self, Matrix};

/// The hidden buffer of a block is at most this many floats (1 MiB, half a core's L2).
const HIDDEN_FLOATS: usize = 1 << 18;

/// `linear2(gelu(linear1(x)))` of `x [B, T, d]`, both layers with biases; no gradient.
pub(super) fn fused(linear1: &Linear, linear2: &Linear, x: Tensor<3>) -> Tensor<3> {
    let [b, t, d] = x.dims();
    let bias = |l: &Linear| l.bias.as_ref().map(|b| b.val().into_dispatch());
    let out = <Dispatch as FusedFeedForward>::fused_feed_forward(
        x.reshape([b * t, d]).into_dispatch(),
        linear1.weight.val().into_dispatch(),
        bias(linear1).expect("a fused feed-forward's layers have biases"),
        linear2.weight.val().into_dispatch(),
        bias(linear2).expect("a fused feed-forward's layers have biases"),
    );
    let o = linear2.weight.dims()[1];
    Tensor::<2>::from_dispatch(out).reshape([b, t, o])
}

#[backend_extension(Flex)]
pub trait FusedFeedForward: Backend {
    /// `gelu(x [N, d] · w1 [d, h] + b1) · w2 [h, o] + b2`, no gradient.
    fn fused_feed_forward(
        x: FloatTensor<Self>,
        w1: FloatTensor<Self>,
        b1: FloatTensor<Self>,
        w2: FloatTensor<Self>,
        b2: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

impl FusedFeedForward for Flex {
    fn fused_feed_forward(
        x: FloatTensor<Self>,
        w1: FloatTensor<Self>,
        b1: FloatTensor<Self>,
        w2: FloatTensor<Self>,
        b2: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let fused = (|| {
            let (xm, w1m, w2m) = (Matrix::of(&x)?, Matrix::of(&w1)?, Matrix::of(&w2)?);
            feed_forward(xm, w1m, vector(&b1)?, w2m, vector(&b2)?)
        })();
        // What the fused kernel does not take (other dtypes), layer by layer.
        fused.unwrap_or_else(|| {
            let affine = |x, w, b: FlexTensor| {
                let shape = burn::tensor::Shape::new([1, b.layout().num_elements()]);
                Flex::float_add(Flex::float_matmul(x, w), Flex::float_reshape(b, shape))
            };
            affine(<Flex as FastGelu>::fast_gelu(affine(x, w1, b1)), w2, b2)
        })
    }
}

/// A one-dimensional contiguous f32 tensor's elements.
fn vector(t: &FlexTensor) -> Option<&[f32]> {
    (t.dtype() == DType::F32 && t.layout().shape().len() == 1)
        .then(|| t.as_slice::<f32>())
        .flatten()
}

/// The fused kernel on checked views; `None` when the sizes do not chain.
fn feed_forward(x: Matrix, w1: Matrix, b1: &[f32], w2: Matrix, b2: &[f32]) -> Option<FlexTensor> {
    let (n, hidden, o) = (x.rows(), b1.len(), b2.len());
    if x.cols() != w1.rows() || w1.cols() != hidden || w2.rows() != hidden || w2.cols() != o {
        return None;
    }
    let block = (HIDDEN_FLOATS / hidden.max(1)).clamp(16, 1024);
    let mut out = vec![0.0f32; n * o];
    out.par_chunks_mut((block * o).max(1))
        .enumerate()
        .for_each_init(Vec::new, |h: &mut Vec<f32>, (i, y)| {
            let rows = y.len() / o.max(1);
            h.resize(rows * hidden, 0.0);
            matmul::multiply(h, false, x.rows_range(i * block, rows), w1, false);
            elementwise::map_rows_in_place(
                h,
                b1,
                #[inline(always)]
                |v, b| {
                    let v = v + b;
                    v * gelu::cdf(v)
                },
            );
            for row in y.chunks_mut(o) {
                row.copy_from_slice(b2);
            }
            let h = Matrix::row_major(h, rows, hidden).expect("a whole buffer");
            matmul::multiply(y, true, h, w2, false);
        });
    Some(super::cpu_tensor(out, [n, o].into()))
}

#[cfg(test)]
mod tests {
    use crate::ops;
    use burn::nn::{DropoutConfig, LinearConfig};
    use burn::prelude::*;
    use burn::tensor::Distribution;

    #[test]
    fn the_fused_feed_forward_equals_the_layers_one_by_one() {
        let device = Device::flex();
        device.seed(7);
        let linear1 = LinearConfig::new(16, 300).init(&device);
        let linear2 = LinearConfig::new(300, 24).init(&device);
        let dropout = DropoutConfig::new(0.1).init();
        // 873 rows a block (2^18 / 300): two whole blocks and a shorter one.
        let x = Tensor::<3>::random([2, 1000, 16], Distribution::Normal(0.0, 2.0), &device);
        let fused = ops::feed_forward(&linear1, &linear2, &dropout, x.clone());
        let layers = ops::linear(&linear2, ops::gelu(ops::linear(&linear1, x)));
        assert_eq!(fused.dims(), [2, 1000, 24]);
        let gap = (fused - layers.clone()).abs().max().into_scalar::<f32>();
        let scale = layers.abs().max().into_scalar::<f32>();
        assert!(
            scale > 1.0 && gap < 1e-5 * scale,
            "gap {gap} at scale {scale}"
        );
    }

    #[test]
    fn an_empty_batch_gives_an_empty_output() {
        let device = Device::flex();
        let linear1 = LinearConfig::new(4, 8).init(&device);
        let linear2 = LinearConfig::new(8, 4).init(&device);
        let dropout = DropoutConfig::new(0.0).init();
        let x = Tensor::<3>::zeros([0, 12, 4], &device);
        assert_eq!(
            ops::feed_forward(&linear1, &linear2, &dropout, x).dims(),
            [0, 12, 4]
        );
    }
}
