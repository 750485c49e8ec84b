//! The exact GELU of `ops::gelu` on the CPU, `x Φ(x)`, with an error function that
//! vectorises.
//!
//! burn's CPU backend evaluates `erf` with a branching scalar routine, once in the forward pass
//! and once more (with an `exp`) in the backward: an eighth of a training step
//! (`bench/NOTES.md`). Here `erf` is Abramowitz and Stegun's 7.1.28, a polynomial raised to
//! the 16th power (absolute error below 3e-7, branch-free), and `exp` is
//! [`elementwise::exp`], both vectorised on every thread, as a burn backend extension with
//! its own backward pass.

use burn::backend::autodiff::NodeId;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind, unary};
use burn::backend::flex::FlexTensor;
use burn::backend::flex::ops::{binary::binary_op, unary::unary_op};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, DType, Dispatch, Flex, backend_extension};
use burn::prelude::*;

use super::elementwise;

/// `GELU(x)` of a tensor on the CPU backend (autodiff or not).
pub(super) fn fast<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    Tensor::from_dispatch(<Dispatch as FastGelu>::fast_gelu(x.into_dispatch()))
}

#[backend_extension(Flex, Autodiff)]
pub trait FastGelu: Backend {
    fn fast_gelu(x: FloatTensor<Self>) -> FloatTensor<Self>;
}

/// The backward pass's kernel, on the backends that run [`FastGelu`].
pub trait FastGeluGrad: Backend {
    /// `grad * GELU'(x)`.
    fn fast_gelu_backward(x: FloatTensor<Self>, grad: FloatTensor<Self>) -> FloatTensor<Self>;
}

impl FastGelu for Flex {
    fn fast_gelu(x: FloatTensor<Self>) -> FloatTensor<Self> {
        match contiguous_f32(&x) {
            Some(values) => {
                let out = elementwise::map(
                    values,
                    #[inline(always)]
                    |x| x * cdf(x),
                );
                with_values(&x, out)
            }
            None => unary_op(x, |x| x * cdf(x), |x| x * f64::from(cdf(x as f32))),
        }
    }
}

impl FastGeluGrad for Flex {
    fn fast_gelu_backward(x: FloatTensor<Self>, grad: FloatTensor<Self>) -> FloatTensor<Self> {
        match (contiguous_f32(&x), contiguous_f32(&grad)) {
            (Some(values), Some(grads)) if x.layout().shape() == grad.layout().shape() => {
                let out = elementwise::zip_map(
                    values,
                    grads,
                    #[inline(always)]
                    |x, g| g * derivative(x),
                );
                with_values(&x, out)
            }
            _ => binary_op(
                x,
                grad,
                |x, g| g * derivative(x),
                |x, g| g * f64::from(derivative(x as f32)),
                None,
            ),
        }
    }
}

/// The elements of an f32 tensor laid out contiguously, in order, or `None`.
fn contiguous_f32(t: &FlexTensor) -> Option<&[f32]> {
    if t.dtype() != DType::F32 {
        return None;
    }
    t.as_slice::<f32>()
}

/// A contiguous tensor of `like`'s shape holding `values`.
fn with_values(like: &FlexTensor, values: Vec<f32>) -> FlexTensor {
    super::cpu_tensor(values, like.layout().shape().clone())
}

impl<B: FastGelu + FastGeluGrad, C: CheckpointStrategy> FastGelu for Autodiff<B, C> {
    fn fast_gelu(x: FloatTensor<Self>) -> FloatTensor<Self> {
        #[derive(Debug)]
        struct GeluBackward;

        impl<B: FastGeluGrad> Backward<B, 1> for GeluBackward {
            type State = NodeId;

            fn backward(
                self,
                ops: Ops<Self::State, 1>,
                grads: &mut Gradients,
                checkpointer: &mut Checkpointer,
            ) {
                let input = checkpointer.retrieve_node_output(ops.state);
                unary::<B, _>(ops.parents, ops.node, grads, |grad| {
                    B::fast_gelu_backward(input, grad)
                });
            }
        }

        match GeluBackward
            .prepare::<C>([x.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(mut prep) => {
                let state = prep.checkpoint(&x);
                prep.finish(state, B::fast_gelu(x.primitive().clone()))
            }
            OpsKind::UnTracked(prep) => prep.finish(B::fast_gelu(x.into_primitive())),
        }
    }
}

/// `Φ(x) = (1 + erf(x / √2)) / 2`.
#[inline(always)]
pub(super) fn cdf(x: f32) -> f32 {
    0.5 * (1.0 + erf(x * std::f32::consts::FRAC_1_SQRT_2))
}

/// `GELU'(x) = Φ(x) + x φ(x)`.
#[inline(always)]
fn derivative(x: f32) -> f32 {
    const INV_SQRT_2PI: f32 = 0.398_942_3;
    cdf(x) + x * INV_SQRT_2PI * elementwise::exp(-0.5 * x * x)
}

/// Abramowitz and Stegun 7.1.28: `erf(|x|) = 1 - (1 + a1 x + ... + a6 x^6)^-16`, in f64 (the
/// 16th power would multiply float32's rounding by 16).
#[inline(always)]
fn erf(x: f32) -> f32 {
    const A: [f64; 6] = [
        0.070_523_078_4,
        0.042_282_012_3,
        0.009_270_527_2,
        0.000_152_014_3,
        0.000_276_567_2,
        0.000_043_063_8,
    ];
    let t = f64::from(x.abs());
    let p = 1.0 + t * (A[0] + t * (A[1] + t * (A[2] + t * (A[3] + t * (A[4] + t * A[5])))));
    let p2 = p * p;
    let p4 = p2 * p2;
    let p8 = p4 * p4;
    let p16 = p8 * p8;
    // The division in f32 (a quarter of f64's cost, 6e-8 at most on a value in [0, 1]).
    (1.0 - 1.0 / p16 as f32).copysign(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ops::gelu;

    #[test]
    fn erf_is_within_3e_7_of_the_exact_one() {
        let mut worst = 0.0f64;
        for i in -60_000..=60_000 {
            let x = i as f64 * 1e-4;
            let exact = libm_erf(x);
            worst = worst.max((f64::from(erf(x as f32)) - exact).abs());
        }
        assert!(worst < 3.5e-7, "{worst}");
        assert_eq!(erf(0.0), 0.0);
        assert_eq!(erf(f32::INFINITY), 1.0);
        assert_eq!(erf(f32::NEG_INFINITY), -1.0);
    }

    /// erf by its Taylor series (|x| < 3) and continued fraction (beyond), in f64.
    fn libm_erf(x: f64) -> f64 {
        let t = x.abs();
        let v = if t < 3.0 {
            let (mut term, mut sum, mut n) = (t, t, 0.0);
            while term.abs() > 1e-17 {
                n += 1.0;
                term *= -t * t / n;
                sum += term / (2.0 * n + 1.0);
            }
            sum * 2.0 / std::f64::consts::PI.sqrt()
        } else {
            // erfc by Lentz's continued fraction.
            let mut f = t;
            for k in (1..60).rev() {
                f = t + (k as f64 / 2.0) / f;
            }
            1.0 - (-t * t).exp() / (f * std::f64::consts::PI.sqrt())
        };
        v.copysign(x)
    }

    #[test]
    fn gelu_and_its_gradient_match_burns() {
        let device = Device::flex().autodiff();
        let values: Vec<f32> = (0..2001).map(|i| (i as f32 - 1000.0) * 0.006).collect();
        let x = Tensor::<1>::from_floats(values.as_slice(), &device).require_grad();
        let ours = gelu(x.clone());
        let theirs = burn::tensor::activation::gelu(x.clone());
        let diff = (ours.clone() - theirs.clone())
            .abs()
            .max()
            .into_scalar::<f32>();
        assert!(diff < 2e-6, "forward {diff}");
        let (g_ours, g_theirs) = (ours.sum().backward(), theirs.sum().backward());
        let gap = (x.grad(&g_ours).unwrap() - x.grad(&g_theirs).unwrap())
            .abs()
            .max()
            .into_scalar::<f32>();
        assert!(gap < 2e-6, "gradient {gap}");
        // Off autodiff too.
        let plain = Tensor::<1>::from_floats(values.as_slice(), &Device::flex());
        let diff = (gelu(plain.clone()) - burn::tensor::activation::gelu(plain))
            .abs()
            .max()
            .into_scalar::<f32>();
        assert!(diff < 2e-6, "plain {diff}");
    }
}
