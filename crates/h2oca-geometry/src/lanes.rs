//! Arithmetic over lanes of independent values (many frames at once): the vector unit chosen
//! at run time, and a sine and cosine without branches or calls, so that loops of them
//! vectorise (libm's `sin_cos` is a call per value).

/// Runs `body` compiled for the widest vector unit this CPU has (AVX-512, else AVX2 with FMA,
/// else the build's baseline). `body`, and what it calls that should vectorise, must be
/// `#[inline(always)]`: a function not inlined is compiled for the baseline.
#[inline(always)]
pub fn vectorised<R, B: FnOnce() -> R>(body: B) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512vl")
        {
            // SAFETY: the CPU has the features the function is compiled for.
            return unsafe { with_avx512(body) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA.
            return unsafe { with_avx2(body) };
        }
    }
    body()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
unsafe fn with_avx512<R, B: FnOnce() -> R>(body: B) -> R {
    body()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn with_avx2<R, B: FnOnce() -> R>(body: B) -> R {
    body()
}

/// Beyond this `|x|` the three-part reduction below is no longer exact: [`sin_cos`] hands such
/// values to libm.
pub const SIN_COS_REDUCED_UP_TO: f64 = 1.0e5;

/// `(sin x, cos x)` within 2 ulp of the true values for `|x| <=` [`SIN_COS_REDUCED_UP_TO`]
/// (rotation angles are far inside), by libm beyond it and for non-finite `x`. For one value;
/// [`sin_cos_lanes`] is the form that vectorises.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= SIN_COS_REDUCED_UP_TO {
        sin_cos_reduced(x)
    } else {
        x.sin_cos()
    }
}

/// [`sin_cos`] of every lane: a loop with no branch or call, then libm for any lane out of
/// the reduction's range.
#[inline(always)]
pub fn sin_cos_lanes<const N: usize>(x: &[f64; N]) -> ([f64; N], [f64; N]) {
    let (mut sin, mut cos) = ([0.0; N], [0.0; N]);
    for l in 0..N {
        (sin[l], cos[l]) = sin_cos_reduced(x[l]);
    }
    if !x.iter().all(|v| v.abs() <= SIN_COS_REDUCED_UP_TO) {
        for l in 0..N {
            (sin[l], cos[l]) = sin_cos(x[l]);
        }
    }
    (sin, cos)
}

/// `x = q π/2 + r` with `|r| <= π/4` (π/2 in three parts, each product with `q` exact), then
/// the Taylor series of sine to `r^15` and of cosine to `r^16`: their first dropped terms are
/// below `(π/4)^17 / 17! < 5e-17`, under half an ulp of the results they are dropped from.
/// Only for `|x| <=` [`SIN_COS_REDUCED_UP_TO`].
#[inline(always)]
fn sin_cos_reduced(x: f64) -> (f64, f64) {
    // π/2 = P1 + P2 + P3 within 1e-37; P1 and P2 have 33 significant bits (their last 20
    // are zero), so q P1 and q P2 are exact for |q| < 2^20.
    const P1: f64 = f64::from_bits(0x3ff9_21fb_5440_0000);
    const P2: f64 = f64::from_bits(0x3dd0_b461_1a60_0000);
    const P3: f64 = f64::from_bits(0x3ba3_198a_2e03_7073);
    let q = (x * std::f64::consts::FRAC_2_PI).round_ties_even();
    let r = ((x - q * P1) - q * P2) - q * P3;
    let z = r * r;
    // Horner in z; the coefficients are (-1)^k / (2k+1)! and (-1)^k / (2k)!.
    let s = r + r * z * poly(z, &SIN);
    let c = 1.0 - 0.5 * z + z * z * poly(z, &COS);
    // The quadrant q mod 4, kept in floating point (an f64 -> i64 conversion does not
    // vectorise without AVX-512).
    let m = q - 4.0 * (q * 0.25).floor();
    let odd = m == 1.0 || m == 3.0;
    let (s, c) = if odd { (c, s) } else { (s, c) };
    let sin = if m >= 2.0 { -s } else { s };
    let cos = if m == 1.0 || m == 2.0 { -c } else { c };
    (sin, cos)
}

/// `(sin r - r) / r^3` as a polynomial in `r^2`.
const SIN: [f64; 7] = [
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
];

/// `(cos r - 1 + r^2/2) / r^4` as a polynomial in `r^2`.
const COS: [f64; 7] = [
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
];

/// `sum_k c_k z^k` by Horner's rule.
#[inline(always)]
pub fn poly<const K: usize>(z: f64, coefficients: &[f64; K]) -> f64 {
    coefficients.iter().rev().fold(0.0, |acc, &k| acc * z + k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn ulps(a: f64, b: f64) -> f64 {
        // In units of the larger value's ulp, with 1e-300 for values at zero.
        (a - b).abs() / (a.abs().max(b.abs()) * f64::EPSILON).max(1e-300)
    }

    #[test]
    fn sine_and_cosine_match_libm() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut worst: f64 = 0.0;
        let mut samples: Vec<f64> = (0..200_000)
            .map(|_| rng.random_range(-10.0..10.0))
            .collect();
        let far = SIN_COS_REDUCED_UP_TO;
        samples.extend((0..20_000).map(|_| rng.random_range(-far..far)));
        samples.extend((-64..=64).map(|k| f64::from(k) * std::f64::consts::FRAC_PI_4));
        samples.extend([0.0, -0.0, 1e-300, 1e-9, 3.0e-8, far, -far]);
        for x in samples {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            // Near a zero of sine or cosine an ulp of the result is tiny: measure the error
            // against an ulp of 1 there, as for any correctly reduced argument.
            let err = |a: f64, b: f64| ulps(a, b).min((a - b).abs() / f64::EPSILON);
            worst = worst.max(err(s, ls)).max(err(c, lc));
        }
        assert!(worst <= 2.0, "worst error {worst} ulp");
    }

    #[test]
    fn far_and_non_finite_arguments_go_to_libm() {
        for x in [1e6, -3e7, 1e300, f64::INFINITY, f64::NAN] {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            assert!(
                s.to_bits() == ls.to_bits() && c.to_bits() == lc.to_bits(),
                "{x}"
            );
        }
    }

    #[test]
    fn lanes_agree_with_one_value_at_a_time() {
        let x = [0.0, 0.5, -2.0, 3.5, 1e7, f64::NAN, 7.0, -0.25];
        let (s, c) = vectorised(|| sin_cos_lanes(&x));
        for l in 0..x.len() {
            let one = sin_cos(x[l]);
            assert_eq!(
                (s[l].to_bits(), c[l].to_bits()),
                (one.0.to_bits(), one.1.to_bits())
            );
        }
    }

    #[test]
    fn vectorised_runs_the_body_once_and_returns_its_value() {
        let mut runs = 0;
        let v = vectorised(|| {
            runs += 1;
            (0..8).map(|k| sin_cos(f64::from(k)).0).sum::<f64>()
        });
        assert_eq!(runs, 1);
        let expected: f64 = (0..8).map(|k| f64::from(k).sin()).sum();
        assert!((v - expected).abs() < 1e-14);
    }
}
