//! Input normalisation: per-channel mean and standard deviation from the training windows,
//! saved with a run; or the original's fixed shift (`x - 0.01` on joint and object
//! translation offsets, reference `original-h2oca.md` §2.10).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::windows::{WindowSet, Windows};
use crate::{DataError, Result};

/// The original's shift of joint and object-translation offsets.
pub const ORIGINAL_SHIFT: f64 = 0.01;

/// Mean and standard deviation of each channel of one tensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Moments {
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
}

impl Moments {
    /// Over every row of a `[rows, channels]` buffer; a channel that never varies gets std 1
    /// so that normalising leaves it centred and finite.
    pub fn of(data: &[f32], channels: usize) -> Self {
        let rows = data.len() / channels;
        let mut mean = vec![0.0; channels];
        for row in data.chunks_exact(channels) {
            for (m, &x) in mean.iter_mut().zip(row) {
                *m += f64::from(x);
            }
        }
        mean.iter_mut().for_each(|m| *m /= rows.max(1) as f64);
        let mut var = vec![0.0; channels];
        for row in data.chunks_exact(channels) {
            for ((v, &x), m) in var.iter_mut().zip(row).zip(&mean) {
                *v += (f64::from(x) - m).powi(2);
            }
        }
        let std = var
            .iter()
            .map(|v| (v / rows.max(1) as f64).sqrt())
            .map(|s| if s > 1e-12 { s } else { 1.0 })
            .collect();
        Self { mean, std }
    }

    /// The constant shift: mean `shift`, std 1.
    pub fn shift(channels: usize, shift: f64) -> Self {
        Self {
            mean: vec![shift; channels],
            std: vec![1.0; channels],
        }
    }

    fn apply(&self, data: &mut [f32]) {
        let c = self.mean.len();
        for row in data.chunks_exact_mut(c) {
            for ((x, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *x = ((f64::from(*x) - m) / s) as f32;
            }
        }
    }

    fn invert(&self, data: &mut [f32]) {
        let c = self.mean.len();
        for row in data.chunks_exact_mut(c) {
            for ((x, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *x = (f64::from(*x) * s + m) as f32;
            }
        }
    }
}

/// Normalisation of the four window tensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normaliser {
    pub pose: Moments,
    pub joints: Moments,
    pub object_rotation: Moments,
    pub object_translation: Moments,
}

impl Normaliser {
    /// Statistics of the training split's windows: over every frame row they are cut from,
    /// each counted once (the zero first rows of the offset systems left out).
    pub fn fit(train: &WindowSet) -> Self {
        let rows = train.informative_rows();
        Self {
            pose: Moments::of(&rows.pose, 72),
            joints: Moments::of(&rows.joints, 72),
            object_rotation: Moments::of(&rows.object_rotation, 3),
            object_translation: Moments::of(&rows.object_translation, 3),
        }
    }

    /// No normalisation: every channel as it is.
    pub fn identity() -> Self {
        Self {
            pose: Moments::shift(72, 0.0),
            joints: Moments::shift(72, 0.0),
            object_rotation: Moments::shift(3, 0.0),
            object_translation: Moments::shift(3, 0.0),
        }
    }

    /// The original's: subtract 0.01 from joints and object translation, nothing else.
    pub fn original() -> Self {
        Self {
            pose: Moments::shift(72, 0.0),
            joints: Moments::shift(72, ORIGINAL_SHIFT),
            object_rotation: Moments::shift(3, 0.0),
            object_translation: Moments::shift(3, ORIGINAL_SHIFT),
        }
    }

    pub fn apply(&self, w: &mut Windows) {
        self.pose.apply(&mut w.pose);
        self.joints.apply(&mut w.joints);
        self.object_rotation.apply(&mut w.object_rotation);
        self.object_translation.apply(&mut w.object_translation);
    }

    /// Maps normalised object rows (`[rows, 3]`) back to their own units.
    pub fn invert_object(&self, rotation: &mut [f32], translation: &mut [f32]) {
        self.object_rotation.invert(rotation);
        self.object_translation.invert(translation);
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).expect("serialisable");
        h2oca_io::write_text(path, &text)?;
        Ok(())
    }

    pub fn load(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).map_err(|e| DataError::dataset(path, e.to_string()))?;
        let n: Self = serde_json::from_str(&text)
            .map_err(|e| DataError::field(path, "normalisation", format!("malformed: {e}")))?;
        for (name, m, c) in [
            ("pose", &n.pose, 72),
            ("joints", &n.joints, 72),
            ("object_rotation", &n.object_rotation, 3),
            ("object_translation", &n.object_translation, 3),
        ] {
            let ok = m.mean.len() == c
                && m.std.len() == c
                && m.mean.iter().chain(&m.std).all(|x| x.is_finite())
                && m.std.iter().all(|&s| s > 0.0);
            if !ok {
                return Err(DataError::field(
                    path,
                    name,
                    format!("expected {c} finite means and {c} positive standard deviations"),
                ));
            }
        }
        Ok(n)
    }
}
