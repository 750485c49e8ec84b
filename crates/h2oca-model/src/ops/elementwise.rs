//! Element-wise maps of f32 buffers on every thread, compiled for the vector units the CPU
//! has (found at run time). The closures given must be `#[inline(always)]`: a closure the
//! compiler leaves out of line is compiled for plain x86-64, scalar, with `mul_add` a libm
//! call (a GELU backward four times slower than burn's); and the loops zip their slices, since an
//! index the compiler cannot prove in bounds keeps a loop scalar.
//!
//! burn's CPU backend runs a custom element-wise closure as one scalar loop on one thread; the
//! workspace is built for plain x86-64, so a loop here vectorises only with SSE2 unless it is
//! compiled again for AVX-512 or AVX2 and chosen when the CPU has them.

use rayon::prelude::*;

/// Elements per task: large enough to hide the scheduling, small enough to share out.
const CHUNK: usize = 1 << 14;

/// `f` of every element of `src`, in a new buffer.
pub(super) fn map<F>(src: &[f32], f: F) -> Vec<f32>
where
    F: Fn(f32) -> f32 + Sync,
{
    let mut out = Vec::with_capacity(src.len());
    out.spare_capacity_mut()[..src.len()]
        .par_chunks_mut(CHUNK)
        .zip(src.par_chunks(CHUNK))
        .for_each(|(dst, src)| {
            vectorised(
                #[inline(always)]
                || {
                    for (slot, &x) in dst.iter_mut().zip(src) {
                        slot.write(f(x));
                    }
                },
            )
        });
    // SAFETY: every one of the first `src.len()` slots was written just above.
    unsafe { out.set_len(src.len()) };
    out
}

/// `f(a, b)` of every pair of elements of two buffers of one length, in a new buffer.
pub(super) fn zip_map<F>(a: &[f32], b: &[f32], f: F) -> Vec<f32>
where
    F: Fn(f32, f32) -> f32 + Sync,
{
    assert_eq!(a.len(), b.len(), "zip_map of buffers of two lengths");
    let mut out = Vec::with_capacity(a.len());
    out.spare_capacity_mut()[..a.len()]
        .par_chunks_mut(CHUNK)
        .zip(a.par_chunks(CHUNK).zip(b.par_chunks(CHUNK)))
        .for_each(|(dst, (a, b))| {
            vectorised(
                #[inline(always)]
                || {
                    for (slot, (&x, &y)) in dst.iter_mut().zip(a.iter().zip(b)) {
                        slot.write(f(x, y));
                    }
                },
            )
        });
    // SAFETY: every one of the first `a.len()` slots was written just above.
    unsafe { out.set_len(a.len()) };
    out
}

/// `f(value, bias)` of every element of a row-major matrix whose rows are `bias.len()` long,
/// in place, on this thread.
pub(super) fn map_rows_in_place<F>(values: &mut [f32], bias: &[f32], f: F)
where
    F: Fn(f32, f32) -> f32,
{
    vectorised(
        #[inline(always)]
        || {
            for row in values.chunks_mut(bias.len().max(1)) {
                for (v, b) in row.iter_mut().zip(bias) {
                    *v = f(*v, *b);
                }
            }
        },
    )
}

pub(super) use h2oca_geometry::lanes::vectorised;

/// `e^x` for f32 by range reduction and a polynomial, with no branch or call, so that it
/// vectorises (libm's `expf` is a call per element): within 2 ulp over the finite range, 0
/// below -87.3, infinity above 88.7.
#[inline(always)]
pub(super) fn exp(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    let x = x.clamp(-87.5, 88.8);
    // x = n ln 2 + r, |r| <= ln 2 / 2.
    let n = (x * std::f32::consts::LOG2_E).round_ties_even();
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // e^r by its Taylor series to r^7 (the remainder is below 2e-9 relative).
    let mut p: f32 = 1.0 / 5040.0;
    for c in [
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p.mul_add(r, c);
    }
    // 2^n in two factors, so that n = 128 (x near 88.7) and n = -126 stay representable.
    let half = (n * 0.5).floor();
    let scale = |k: f32| f32::from_bits((((k as i32) + 127).clamp(0, 255) as u32) << 23);
    let y = p * scale(half) * scale(n - half);
    if x <= -87.5 { 0.0 } else { y }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_give_the_scalar_values_in_order() {
        let src: Vec<f32> = (0..100_003).map(|i| i as f32 * 0.01 - 300.0).collect();
        let squares = map(&src, |x| x * x);
        assert_eq!(squares.len(), src.len());
        assert!(squares.iter().zip(&src).all(|(y, x)| *y == x * x));
        let sums = zip_map(&src, &squares, |a, b| a + b);
        assert!(
            sums.iter()
                .enumerate()
                .all(|(i, s)| *s == src[i] + squares[i])
        );
        assert!(map(&[], |x| x).is_empty());
    }

    #[test]
    fn exp_is_within_2_ulp_of_libm() {
        let mut worst = 0.0f64;
        for i in -87_000..=88_000 {
            let x = i as f32 * 1e-3;
            let exact = f64::from(x).exp();
            worst = worst.max((f64::from(exp(x)) - exact).abs() / exact);
        }
        assert!(worst < 2.5e-7, "relative error {worst}");
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-100.0), 0.0);
        assert_eq!(exp(f32::NEG_INFINITY), 0.0);
        assert!(exp(100.0).is_infinite());
    }
}
