//! The fused attention of `ops::attention` in inference on the CPU.
//!
//! The windows are 12 frames long, so each (window, head) pair is a 12 x 32 by 32 x 12
//! product: burn's CPU backend runs a thousand such gemm calls at batch 256, with the heads
//! swapped into place and back, the mask expanded and the softmax in passes, half an
//! attention layer's time (`bench/NOTES.md`). Here one loop per window does it all with the
//! rows in cache.

use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, DType, Dispatch, Flex, backend_extension};
use burn::prelude::*;
use rayon::prelude::*;

use super::elementwise;

/// `q [B, Tq, d]` attends to `k`, `v` `[B, Tk, d]` (`Tk <=` [`KEYS`], f32) with `heads`
/// heads; `mask` `[Tq, Tk]` blocks where true. No gradient, no dropout.
pub(super) fn fused(
    q: Tensor<3>,
    k: Tensor<3>,
    v: Tensor<3>,
    mask: Option<Tensor<2, Bool>>,
    heads: usize,
) -> Tensor<3> {
    let [b, tq, d] = q.dims();
    let tk = k.dims()[1];
    let device = q.device();
    // The mask as a bias added to the scores, so that the kernel takes float tensors.
    let bias = match mask {
        Some(mask) => Tensor::<2>::zeros([tq, tk], &device).mask_fill(mask, f32::NEG_INFINITY),
        None => Tensor::<2>::zeros([tq, tk], &device),
    };
    let split = |x: Tensor<3>, t: usize| x.reshape([b, t, heads, d / heads]).into_dispatch();
    let out = <Dispatch as FusedAttention>::fused_attention(
        split(q, tq),
        split(k, tk),
        split(v, tk),
        bias.into_dispatch(),
    );
    Tensor::<4>::from_dispatch(out).reshape([b, tq, d])
}

#[backend_extension(Flex)]
pub trait FusedAttention: Backend {
    /// `q [B, Tq, H, dh]`, `k`, `v` `[B, Tk, H, dh]`, `bias [Tq, Tk]` added to the scores:
    /// the attention output `[B, Tq, H, dh]`, no gradient.
    fn fused_attention(
        q: FloatTensor<Self>,
        k: FloatTensor<Self>,
        v: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

impl FusedAttention for Flex {
    fn fused_attention(
        q: FloatTensor<Self>,
        k: FloatTensor<Self>,
        v: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let [q, k, v, bias] = [q, k, v, bias].map(|t| {
            assert_eq!(t.dtype(), DType::F32, "fused attention takes f32");
            t.to_contiguous()
        });
        let dims = |t: &FlexTensor| t.layout().shape().to_vec();
        let (qd, kd) = (dims(&q), dims(&k));
        let [b, tq, h, dh] = qd[..] else {
            panic!("attention queries of shape {qd:?}")
        };
        let tk = kd[1];
        assert_eq!(kd, [b, tk, h, dh], "attention keys");
        assert_eq!(dims(&v), kd, "attention values");
        assert_eq!(dims(&bias), [tq, tk], "attention mask");
        let out = attention(
            (
                q.as_slice::<f32>().expect("contiguous"),
                k.as_slice().expect("contiguous"),
                v.as_slice().expect("contiguous"),
            ),
            bias.as_slice().expect("contiguous"),
            [b, tq, tk, h, dh],
        );
        super::cpu_tensor(out, qd.into())
    }
}

/// The most keys the fused kernel takes: a query's scores fill one 16-float vector.
pub(super) const KEYS: usize = 16;

/// The attention of row-major `[B, T, H, dh]` buffers (`Tk <= KEYS`), a window per task.
fn attention(
    (q, k, v): (&[f32], &[f32], &[f32]),
    bias: &[f32],
    [b, tq, tk, h, dh]: [usize; 5],
) -> Vec<f32> {
    assert!(tk <= KEYS, "{tk} keys for the fused attention");
    let d = h * dh;
    let scale = 1.0 / (dh as f32).sqrt();
    // The mask's rows padded with blocked keys.
    let bias: Vec<[f32; KEYS]> = (0..tq)
        .map(|i| {
            std::array::from_fn(|j| {
                if j < tk {
                    bias[i * tk + j]
                } else {
                    f32::NEG_INFINITY
                }
            })
        })
        .collect();
    let mut out = vec![0.0f32; b * tq * d];
    if out.is_empty() {
        return out;
    }
    out.par_chunks_mut(tq * d).enumerate().for_each(|(w, out)| {
        let (q, k, v) = (&q[w * tq * d..], &k[w * tk * d..], &v[w * tk * d..]);
        // Per head the keys transposed, `[dh][KEYS]` (zero past `tk`), so that a query's
        // scores are `dh` multiply-adds of one vector; then the weights; then the values'
        // weighted sum.
        let mut keys = vec![[0.0f32; KEYS]; dh];
        elementwise::vectorised(
            #[inline(always)]
            || {
                for head in 0..h {
                    let c0 = head * dh;
                    for (j, key) in k.chunks(d).take(tk).enumerate() {
                        for (row, &x) in keys.iter_mut().zip(&key[c0..c0 + dh]) {
                            row[j] = x;
                        }
                    }
                    for (i, bias) in bias.iter().enumerate() {
                        let mut s = [0.0f32; KEYS];
                        for (&qc, row) in q[i * d + c0..][..dh].iter().zip(&keys) {
                            for l in 0..KEYS {
                                s[l] = qc.mul_add(row[l], s[l]);
                            }
                        }
                        for l in 0..KEYS {
                            s[l] = s[l] * scale + bias[l];
                        }
                        let max = reduce(s, f32::max);
                        for x in s.iter_mut() {
                            *x = elementwise::exp(*x - max);
                        }
                        let inv = 1.0 / reduce(s, |a, b| a + b);
                        let oi = &mut out[i * d + c0..][..dh];
                        for (value, &pj) in v.chunks(d).zip(&s).take(tk) {
                            let weight = pj * inv;
                            for (o, &x) in oi.iter_mut().zip(&value[c0..c0 + dh]) {
                                *o = weight.mul_add(x, *o);
                            }
                        }
                    }
                }
            },
        );
    });
    out
}

/// `x[0] op x[1] op ...` by halves (four vector steps rather than fifteen dependent ones).
#[inline(always)]
fn reduce(mut x: [f32; KEYS], op: impl Fn(f32, f32) -> f32) -> f32 {
    let mut half = KEYS / 2;
    while half > 0 {
        for l in 0..half {
            x[l] = op(x[l], x[l + half]);
        }
        half /= 2;
    }
    x[0]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ops;
    use burn::nn::DropoutConfig;

    fn values(n: usize, k: f32) -> Vec<f32> {
        (0..n).map(|i| 1.5 * (i as f32 * k).sin()).collect()
    }

    #[test]
    fn the_fused_attention_equals_burns_operations() {
        // On an autodiff device `ops::attention` takes burn's operations (no dropout at 0).
        let dropout = DropoutConfig::new(0.0).init();
        let (plain, autodiff) = (Device::flex(), Device::flex().autodiff());
        // 36 channels: two heads of 18 (a vector of 16 and a tail each).
        let x = |t: usize, k: f32, device: &Device| {
            Tensor::<1>::from_floats(values(5 * t * 36, k).as_slice(), device).reshape([5, t, 36])
        };
        let table: Vec<bool> = (0..48).map(|i| i % 12 >= 8 + i / 12).collect();
        let mask = |device: &Device| {
            Tensor::<2, Bool>::from_data(TensorData::new(table.clone(), [4, 12]), device)
        };
        for masked in [false, true] {
            let run = |device: &Device| {
                let (q, k, v) = (x(4, 0.37, device), x(12, 0.11, device), x(12, 0.23, device));
                let out = ops::attention(q, k, v, masked.then(|| mask(device)), 2, &dropout);
                out.into_data().try_to_vec::<f32>().unwrap()
            };
            let (fused, reference) = (run(&plain), run(&autodiff));
            assert_eq!(fused.len(), 5 * 4 * 36);
            let gap = fused
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f32::max);
            assert!(gap < 1e-5, "masked {masked}: {gap}");
        }
    }
}
