//! The dropout mask of `ops::dropout`.
//!
//! burn's `Dropout` draws every element from the device's generator through a Bernoulli
//! sampler (a ChaCha20 stream and a float comparison per element), then multiplies twice: a
//! seventh of a training step (`bench/NOTES.md`). Here each call takes one seed from the
//! device's generator, so `device.seed` still decides every mask, and draws the mask from
//! ChaCha8, 32 bits an element, in chunks of a fixed size with a stream each (the same mask
//! on any number of threads), as one tensor holding `0` or `1 / keep`.

use burn::prelude::*;
use burn::tensor::Distribution;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Elements per generator stream.
const CHUNK: usize = 1 << 16;

/// A seed from the device's generator (two uniform draws' 23 random bits each).
pub(super) fn seed(device: &Device) -> u64 {
    let draws = Tensor::<1>::random([2], Distribution::Default, device)
        .into_data()
        .try_to_vec::<f32>()
        .expect("f32 draws");
    let bits = |x: f32| u64::from(x.to_bits() & 0x7f_ffff);
    bits(draws[0]) << 23 | bits(draws[1])
}

/// `n` values, each `1 / keep` with probability `keep` and `0` otherwise.
pub(super) fn mask(n: usize, keep: f64, seed: u64) -> Vec<f32> {
    let threshold = (keep * 4_294_967_296.0) as u64;
    let kept = (1.0 / keep) as f32;
    let mut out = vec![0.0f32; n];
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(i, chunk)| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(i as u64);
            for x in chunk {
                if u64::from(rng.next_u32()) < threshold {
                    *x = kept;
                }
            }
        });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ops;

    #[test]
    fn masks_keep_the_asked_share_and_scale_it() {
        let m = mask(1_000_000, 0.95, 7);
        let kept = m.iter().filter(|&&x| x != 0.0).count() as f64 / 1e6;
        assert!((kept - 0.95).abs() < 0.002, "{kept}");
        assert!(m.iter().all(|&x| x == 0.0 || x == (1.0 / 0.95) as f32));
        // Mean one: the expected activation is unchanged.
        let mean = m.iter().map(|&x| f64::from(x)).sum::<f64>() / 1e6;
        assert!((mean - 1.0).abs() < 0.003, "{mean}");
    }

    #[test]
    fn masks_depend_on_the_seed_alone() {
        let a = mask(300_000, 0.9, 1);
        let one_thread = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        assert_eq!(a, one_thread.install(|| mask(300_000, 0.9, 1)));
        assert_ne!(a, mask(300_000, 0.9, 2));
        // Chunks draw different streams.
        assert_ne!(a[..CHUNK], a[CHUNK..2 * CHUNK]);
    }

    #[test]
    fn eval_mode_and_plain_devices_pass_through() {
        let device = Device::flex();
        let x = Tensor::<2>::ones([4, 5], &device);
        let d = burn::nn::DropoutConfig::new(0.5).init();
        assert_eq!(
            ops::dropout(&d, x.clone()).into_data(),
            x.clone().into_data()
        );
        let ad = device.autodiff();
        ad.seed(3);
        let y = ops::dropout(&d, Tensor::<2>::ones([40, 50], &ad));
        let values = y.into_data().try_to_vec::<f32>().unwrap();
        assert!(values.iter().all(|&v| v == 0.0 || v == 2.0));
        assert!(values.contains(&0.0) && values.contains(&2.0));
    }
}
