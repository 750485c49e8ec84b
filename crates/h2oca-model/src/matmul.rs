//! The linear layers' matrix products on the CPU backend.
//!
//! burn's CPU backend gives every product a zeroed byte buffer and then copies it into an
//! aligned one (its `FlexTensor::empty` makes a `Vec<u8>`, which `Bytes::from_bytes_vec`
//! re-allocates for alignment): a sixth of a training step went to that `memset` and `memcpy`
//! (`bench/NOTES.md`). Here the product is written by the same `gemm` kernels straight into a
//! fresh `Vec<f32>`, as a burn backend extension with its own backward pass (two more such
//! products); other devices and dtypes keep burn's.

use burn::backend::autodiff::NodeId;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind, binary};
use burn::backend::flex::{FlexTensor, Layout};
use burn::backend::ops::FloatTensorOps;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, DType, Dispatch, DispatchDevice, Flex, backend_extension};
use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::Bytes;

/// Products of at least this many multiply-adds use every thread (as burn's CPU backend).
const PARALLEL_THRESHOLD: usize = 192 * 192 * 192;

/// `x [B, T, in] · weight [in, out] + bias`, the product through [`FastMatmul`] on the CPU.
pub fn linear(x: Tensor<3>, weight: Tensor<2>, bias: Option<Tensor<1>>) -> Tensor<3> {
    if !matches!(
        x.device().as_dispatch().clone().inner(),
        DispatchDevice::Flex(_)
    ) {
        return burn::tensor::module::linear(x, weight, bias);
    }
    let [b, t, i] = x.dims();
    let o = weight.dims()[1];
    let product = Tensor::<2>::from_dispatch(<Dispatch as FastMatmul>::fast_matmul(
        x.reshape([b * t, i]).into_dispatch(),
        weight.into_dispatch(),
    ));
    let y = match bias {
        Some(bias) => product + bias.unsqueeze::<2>(),
        None => product,
    };
    y.reshape([b, t, o])
}

/// A linear layer's forward pass through [`linear`].
pub fn forward(layer: &Linear, x: Tensor<3>) -> Tensor<3> {
    linear(x, layer.weight.val(), layer.bias.as_ref().map(|b| b.val()))
}

#[backend_extension(Flex, Autodiff)]
pub trait FastMatmul: Backend {
    /// `lhs [M, K] · rhs [K, N]`, both two-dimensional.
    fn fast_matmul(lhs: FloatTensor<Self>, rhs: FloatTensor<Self>) -> FloatTensor<Self>;
}

impl FastMatmul for Flex {
    fn fast_matmul(lhs: FloatTensor<Self>, rhs: FloatTensor<Self>) -> FloatTensor<Self> {
        product(&lhs, &rhs).unwrap_or_else(|| Flex::float_matmul(lhs, rhs))
    }
}

/// The strides of a 2-D tensor with no negative one, or `None`.
fn strides(t: &FlexTensor) -> Option<(isize, isize)> {
    match *t.layout().strides() {
        [rows, cols] if rows >= 0 && cols >= 0 => Some((rows, cols)),
        _ => None,
    }
}

/// The product of two f32 matrices by `gemm` into a new buffer; `None` for what it does not
/// take (other dtypes, other ranks, negative strides), left to burn.
fn product(lhs: &FlexTensor, rhs: &FlexTensor) -> Option<FlexTensor> {
    if lhs.dtype() != DType::F32 || rhs.dtype() != DType::F32 {
        return None;
    }
    let ((lrs, lcs), (rrs, rcs)) = (strides(lhs)?, strides(rhs)?);
    let (m, k) = (lhs.layout().shape()[0], lhs.layout().shape()[1]);
    let (k2, n) = (rhs.layout().shape()[0], rhs.layout().shape()[1]);
    assert_eq!(k, k2, "inner sizes of a matrix product");
    let (a, b) = (lhs.storage::<f32>(), rhs.storage::<f32>());
    let (a, b) = (
        &a[lhs.layout().start_offset()..],
        &b[rhs.layout().start_offset()..],
    );
    // Every element of a view lies inside its storage.
    let last = |rows: usize, cols: usize, rs: isize, cs: isize| {
        (rows.saturating_sub(1) as isize * rs + cols.saturating_sub(1) as isize * cs) as usize
    };
    if m * k > 0 && last(m, k, lrs, lcs) >= a.len() || k * n > 0 && last(k, n, rrs, rcs) >= b.len()
    {
        return None;
    }
    let out: Vec<f32> = if k == 0 {
        vec![0.0; m * n]
    } else {
        let parallelism = if m.saturating_mul(n).saturating_mul(k) >= PARALLEL_THRESHOLD {
            gemm::Parallelism::Rayon(0)
        } else {
            gemm::Parallelism::None
        };
        let mut out = Vec::with_capacity(m * n);
        // SAFETY: the views' every element is inside `a` and `b` (checked above); `out` has
        // room for the m x n row-major result, which gemm writes whole without reading it
        // (`read_dst` false), before its length is set.
        unsafe {
            gemm::gemm(
                m,
                n,
                k,
                out.as_mut_ptr(),
                1,
                n as isize,
                false,
                a.as_ptr(),
                lcs,
                lrs,
                b.as_ptr(),
                rcs,
                rrs,
                0.0f32,
                1.0f32,
                false,
                false,
                false,
                parallelism,
            );
            out.set_len(m * n);
        }
        out
    };
    Some(FlexTensor::new(
        Bytes::from_elems(out),
        Layout::contiguous(burn::tensor::Shape::from(vec![m, n])),
        DType::F32,
    ))
}

impl<B: FastMatmul, C: CheckpointStrategy> FastMatmul for Autodiff<B, C> {
    fn fast_matmul(lhs: FloatTensor<Self>, rhs: FloatTensor<Self>) -> FloatTensor<Self> {
        #[derive(Debug)]
        struct MatmulBackward;

        impl<B: FastMatmul> Backward<B, 2> for MatmulBackward {
            type State = (NodeId, NodeId);

            fn backward(
                self,
                ops: Ops<Self::State, 2>,
                grads: &mut Gradients,
                checkpointer: &mut Checkpointer,
            ) {
                let (lhs, rhs) = ops.state;
                let lhs: FloatTensor<B> = checkpointer.retrieve_node_output(lhs);
                let rhs: FloatTensor<B> = checkpointer.retrieve_node_output(rhs);
                binary::<B, _, _>(
                    ops.parents,
                    ops.node,
                    grads,
                    |grad| B::fast_matmul(grad, B::float_transpose(rhs)),
                    |grad| B::fast_matmul(B::float_transpose(lhs), grad),
                );
            }
        }

        match MatmulBackward
            .prepare::<C>([lhs.node(), rhs.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(mut prep) => {
                let state = (prep.checkpoint(&lhs), prep.checkpoint(&rhs));
                let out = B::fast_matmul(lhs.primitive().clone(), rhs.primitive().clone());
                prep.finish(state, out)
            }
            OpsKind::UnTracked(prep) => {
                prep.finish(B::fast_matmul(lhs.into_primitive(), rhs.into_primitive()))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(rows: usize, cols: usize, k: f32) -> Vec<f32> {
        (0..rows * cols).map(|i| (i as f32 * k).sin()).collect()
    }

    fn max_gap<const D: usize>(a: Tensor<D>, b: Tensor<D>) -> f32 {
        (a - b).abs().max().into_scalar::<f32>()
    }

    #[test]
    fn linear_and_its_gradients_match_burns() {
        let device = Device::flex().autodiff();
        let x = Tensor::<1>::from_floats(values(5 * 7, 33, 0.37).as_slice(), &device)
            .reshape([5, 7, 33])
            .require_grad();
        let w = Tensor::<1>::from_floats(values(33, 300, 0.11).as_slice(), &device)
            .reshape([33, 300])
            .require_grad();
        let b = Tensor::<1>::from_floats(values(1, 300, 0.7).as_slice(), &device).require_grad();
        let ours = linear(x.clone(), w.clone(), Some(b.clone()));
        let theirs = burn::tensor::module::linear(x.clone(), w.clone(), Some(b.clone()));
        assert_eq!(ours.dims(), [5, 7, 300]);
        assert!(max_gap(ours.clone(), theirs.clone()) < 1e-4);
        // Weighted so that every gradient element differs.
        let weights = Tensor::<1>::from_floats(values(5 * 7, 300, 0.03).as_slice(), &device)
            .reshape([5, 7, 300]);
        let g_ours = (ours * weights.clone()).sum().backward();
        let g_theirs = (theirs * weights).sum().backward();
        assert!(max_gap(x.grad(&g_ours).unwrap(), x.grad(&g_theirs).unwrap()) < 1e-4);
        assert!(max_gap(w.grad(&g_ours).unwrap(), w.grad(&g_theirs).unwrap()) < 1e-4);
        assert!(max_gap(b.grad(&g_ours).unwrap(), b.grad(&g_theirs).unwrap()) < 1e-4);
    }

    #[test]
    fn transposed_and_offset_views_multiply_as_burn_does() {
        let device = Device::flex();
        let a = Tensor::<1>::from_floats(values(40, 30, 0.2).as_slice(), &device).reshape([40, 30]);
        let b = Tensor::<1>::from_floats(values(20, 40, 0.3).as_slice(), &device).reshape([20, 40]);
        // a^T [30, 40] (strided), rows 3.. of b^T [37, 20] (offset and strided).
        let (at, bt) = (a.transpose(), b.transpose().slice(s![3.., ..]));
        let at = at.slice(s![.., 3..]);
        let theirs = at.clone().matmul(bt.clone());
        let ours = Tensor::<2>::from_dispatch(<Dispatch as FastMatmul>::fast_matmul(
            at.into_dispatch(),
            bt.into_dispatch(),
        ));
        assert_eq!(ours.dims(), [30, 20]);
        assert!(max_gap(ours, theirs) < 1e-4);
    }
}
