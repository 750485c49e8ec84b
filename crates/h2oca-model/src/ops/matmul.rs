//! The linear layers' matrix products on the CPU backend (`ops::affine`).
//!
//! burn's CPU backend gives every product a zeroed byte buffer and then copies it into an
//! aligned one (its `FlexTensor::empty` makes a `Vec<u8>`, which `Bytes::from_bytes_vec`
//! re-allocates for alignment): a sixth of a training step went to that `memset` and `memcpy`
//! (`bench/NOTES.md`). Here the product is written by the same `gemm` kernels straight into a
//! fresh `Vec<f32>`, as a burn backend extension with its own backward pass (two more such
//! products); other dtypes keep burn's.

use burn::backend::autodiff::NodeId;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind, binary};
use burn::backend::flex::FlexTensor;
use burn::backend::ops::FloatTensorOps;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, DType, Dispatch, Flex, backend_extension};
use burn::prelude::*;

/// Products of at least this many multiply-adds use every thread (as burn's CPU backend).
const PARALLEL_THRESHOLD: usize = 192 * 192 * 192;

/// `x [B, T, in] · weight [in, out] + bias` on the CPU backend, the product through
/// [`FastMatmul`].
pub(super) fn linear(x: Tensor<3>, weight: Tensor<2>, bias: Option<Tensor<1>>) -> Tensor<3> {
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

/// An f32 matrix inside a tensor's storage: its rows, columns and strides (none negative),
/// every element checked to lie inside `data`.
#[derive(Clone, Copy)]
pub(super) struct Matrix<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    row_stride: isize,
    col_stride: isize,
}

impl<'a> Matrix<'a> {
    /// The matrix of a two-dimensional f32 tensor; `None` for other dtypes and ranks and for
    /// negative strides.
    pub(super) fn of(t: &'a FlexTensor) -> Option<Self> {
        if t.dtype() != DType::F32 {
            return None;
        }
        let (&[rows, cols], &[row_stride, col_stride]) =
            (t.layout().shape().as_slice(), t.layout().strides())
        else {
            return None;
        };
        Self::new(
            &t.storage::<f32>()[t.layout().start_offset()..],
            rows,
            cols,
            row_stride,
            col_stride,
        )
    }

    /// A row-major `rows x cols` matrix of a contiguous buffer.
    pub(super) fn row_major(data: &'a [f32], rows: usize, cols: usize) -> Option<Self> {
        Self::new(data, rows, cols, cols as isize, 1)
    }

    fn new(
        data: &'a [f32],
        rows: usize,
        cols: usize,
        row_stride: isize,
        col_stride: isize,
    ) -> Option<Self> {
        if row_stride < 0 || col_stride < 0 {
            return None;
        }
        let last = (rows.saturating_sub(1) as isize * row_stride
            + cols.saturating_sub(1) as isize * col_stride) as usize;
        (rows * cols == 0 || last < data.len()).then_some(Self {
            data,
            rows,
            cols,
            row_stride,
            col_stride,
        })
    }

    pub(super) fn rows(&self) -> usize {
        self.rows
    }

    pub(super) fn cols(&self) -> usize {
        self.cols
    }

    /// Rows `start..start + len` (within the matrix).
    pub(super) fn rows_range(&self, start: usize, len: usize) -> Self {
        assert!(
            start + len <= self.rows,
            "rows {start}..{} of {}",
            start + len,
            self.rows
        );
        let offset = if len == 0 {
            0
        } else {
            start * self.row_stride as usize
        };
        Self {
            data: &self.data[offset..],
            rows: len,
            ..*self
        }
    }
}

/// `dst = a · b` (`accumulate` false) or `dst += a · b`, `dst` a row-major `a.rows x b.cols`
/// buffer, by gemm, on every thread when `parallel` and the product is large enough.
pub(super) fn multiply(dst: &mut [f32], accumulate: bool, a: Matrix, b: Matrix, parallel: bool) {
    assert_eq!(dst.len(), a.rows * b.cols, "the size of a matrix product");
    // SAFETY: `dst` is the m x n row-major result; every element of `a` and `b` lies inside
    // its data (checked by `Matrix::new`).
    unsafe { multiply_raw(dst.as_mut_ptr(), accumulate, a, b, parallel) }
}

/// [`multiply`] into a raw `a.rows x b.cols` row-major buffer, which is read only when
/// `accumulate` (so it may be uninitialised otherwise).
///
/// # Safety
/// `dst` must be valid for writes (and reads when `accumulate`) of `a.rows * b.cols` floats.
unsafe fn multiply_raw(dst: *mut f32, accumulate: bool, a: Matrix, b: Matrix, parallel: bool) {
    assert_eq!(a.cols, b.rows, "inner sizes of a matrix product");
    let (m, k, n) = (a.rows, a.cols, b.cols);
    if m * n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            // SAFETY: as the caller promises.
            unsafe { std::ptr::write_bytes(dst, 0, m * n) };
        }
        return;
    }
    let parallelism = if parallel && m.saturating_mul(n).saturating_mul(k) >= PARALLEL_THRESHOLD {
        gemm::Parallelism::Rayon(0)
    } else {
        gemm::Parallelism::None
    };
    // SAFETY: as the caller promises for `dst`; `a` and `b` are checked views.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst,
            1,
            n as isize,
            accumulate,
            a.data.as_ptr(),
            a.col_stride,
            a.row_stride,
            b.data.as_ptr(),
            b.col_stride,
            b.row_stride,
            1.0f32,
            1.0f32,
            false,
            false,
            false,
            parallelism,
        );
    }
}

/// The product of two f32 matrices by `gemm` into a new buffer; `None` for what it does not
/// take (other dtypes, other ranks, negative strides), left to burn.
fn product(lhs: &FlexTensor, rhs: &FlexTensor) -> Option<FlexTensor> {
    let (a, b) = (Matrix::of(lhs)?, Matrix::of(rhs)?);
    let (m, n) = (a.rows, b.cols);
    let mut out = Vec::with_capacity(m * n);
    // SAFETY: `out` has room for the m x n product, which gemm writes whole without reading
    // it, before its length is set.
    unsafe {
        multiply_raw(out.as_mut_ptr(), false, a, b, true);
        out.set_len(m * n);
    }
    Some(super::cpu_tensor(out, [m, n].into()))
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
    use crate::ops;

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
        let ours = ops::affine(x.clone(), w.clone(), Some(b.clone()));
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
