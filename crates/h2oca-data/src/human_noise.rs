//! Human parameters as an avatar regressor gives them: white jitter on every frame, a bias that
//! drifts slowly, and now and then a frame that is badly wrong.

use std::f64::consts::TAU;

use h2oca_geometry::{Vec3, rotation};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::sequence::Sequence;

/// How far the human parameters stray (centimetres of translation, degrees of every joint's
/// rotation). The bias drifts as a sinusoid of [`BIAS_PERIOD_FRAMES`] with a random phase,
/// axis and direction per sequence.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct HumanNoise {
    pub jitter_cm: f64,
    pub jitter_deg: f64,
    pub bias_cm: f64,
    pub bias_deg: f64,
    /// The fraction of frames that are badly wrong (a regressor's failures: a limb flipped, the
    /// body misplaced in depth), each by `bad_cm` more translation and `bad_deg` more rotation.
    #[serde(default)]
    pub bad_frames: f64,
    #[serde(default)]
    pub bad_cm: f64,
    #[serde(default)]
    pub bad_deg: f64,
}

/// The bias's period: 3 s at 30 fps.
pub const BIAS_PERIOD_FRAMES: f64 = 90.0;

impl HumanNoise {
    /// An avatar regressor's error on BEHAVE, calibrated to TRACE's mean Chamfer distance of
    /// 3.67 cm (thesis eq. 4.2) over BEHAVE's test split (thesis Table A.1): on the real
    /// sample's motion the built-in body posed with it lies 3.73 cm from the body posed without
    /// it (`tests/human_noise.rs` in h2oca-eval). A smooth drifting bias (2 cm, 0.75 degrees
    /// per joint), a little jitter (0.8 cm, 0.75 degrees), and one frame in a hundred lost
    /// (10 cm, 15 degrees more).
    pub fn regressor() -> Self {
        Self {
            jitter_cm: 0.8,
            jitter_deg: 0.75,
            bias_cm: 2.0,
            bias_deg: 0.75,
            bad_frames: 0.01,
            bad_cm: 10.0,
            bad_deg: 15.0,
        }
    }

    /// Applies the noise to every frame of `seq` (its stored poses, SMPL or SMPL-H, and its
    /// translations); `seed` and the sequence's name choose the draws, so the same seed gives
    /// the same noisy sequence.
    pub fn apply_to(&self, seq: &mut Sequence, seed: u64) {
        // Composing a zero rotation still rounds: no noise leaves the poses as they are.
        if *self == Self::default() {
            return;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ name_hash(&seq.name));
        let drift = Drift::new(*self, &mut rng);
        for t in 0..seq.len() {
            let (pose, trans) = seq.human_mut(t);
            drift.apply(t, pose, trans, &mut rng);
        }
    }
}

/// FNV-1a of a name: stable across runs, platforms and Rust versions, unlike std's hasher (a
/// per-sequence seed, a sequence's camera).
pub(crate) fn name_hash(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// A standard normal draw (Box-Muller).
pub(crate) fn normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
}

pub(crate) fn normal3(rng: &mut impl Rng) -> Vec3 {
    Vec3::new(normal(rng), normal(rng), normal(rng))
}

/// One sequence's noise: its bias's phase, axis and direction.
pub(crate) struct Drift {
    noise: HumanNoise,
    phase: f64,
    axis: Vec3,
    direction: Vec3,
}

impl Drift {
    pub(crate) fn new(noise: HumanNoise, rng: &mut impl Rng) -> Self {
        let phase = rng.random_range(0.0..TAU);
        let axis = normal3(rng).normalize();
        let direction = normal3(rng).normalize();
        Self {
            noise,
            phase,
            axis,
            direction,
        }
    }

    /// Frame `t`'s pose (axis-angle triples) and translation, made noisy in place. Without bad
    /// frames it draws exactly what it always drew (a dataset made with a seed keeps its bytes).
    pub(crate) fn apply(&self, t: usize, pose: &mut [f64], trans: &mut Vec3, rng: &mut impl Rng) {
        let slow = (TAU * t as f64 / BIAS_PERIOD_FRAMES + self.phase).sin();
        let n = &self.noise;
        *trans += self.direction * (n.bias_cm / 100.0 * slow);
        *trans += normal3(rng) * (n.jitter_cm / 100.0);
        let bad = n.bad_frames > 0.0 && rng.random::<f64>() < n.bad_frames;
        if bad {
            *trans += normal3(rng) * (n.bad_cm / 100.0);
        }
        for j in 0..pose.len() / 3 {
            let mut error = normal3(rng) * n.jitter_deg.to_radians()
                + self.axis * (n.bias_deg.to_radians() * slow);
            if bad {
                error += normal3(rng) * n.bad_deg.to_radians();
            }
            let a = Vec3::new(pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]);
            let noisy = rotation::compose(&error, &a);
            pose[3 * j..3 * j + 3].copy_from_slice(noisy.as_slice());
        }
    }
}
