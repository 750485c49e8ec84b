//! The positional encoding and the decoder mask, as the original builds them or as the standard
//! Transformer does (reference `original-h2oca.md` §3.3-3.4).

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use serde::{Deserialize, Serialize};

/// Which positional encoding to add to the embeddings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PositionalEncoding {
    /// The original's: `PE[p, i] = sin(p / 10000^(2i/d))`, `PE[p, i+1] = cos(p / 10000^(2(i+1)/d))`
    /// for even `i`: the exponent doubled, and the cosine one step further.
    #[default]
    Original,
    /// Vaswani et al.: both members of the pair `2k, 2k+1` use `10000^(2k/d)`.
    Standard,
}

impl PositionalEncoding {
    /// [`Self::table`], computed once per (encoding, positions, d) in this process: every
    /// forward pass adds it, and its `sin`, `cos` and `pow` cost a twentieth of a batch-1
    /// inference.
    pub fn shared_table(self, positions: usize, d: usize) -> Arc<[f32]> {
        type Tables = Mutex<HashMap<(PositionalEncoding, usize, usize), Arc<[f32]>>>;
        static TABLES: OnceLock<Tables> = OnceLock::new();
        let mut tables = TABLES
            .get_or_init(Default::default)
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        tables
            .entry((self, positions, d))
            .or_insert_with(|| self.table(positions, d).into())
            .clone()
    }

    /// The `[positions, d]` table, row-major.
    pub fn table(self, positions: usize, d: usize) -> Vec<f32> {
        let mut out = vec![0.0f32; positions * d];
        for p in 0..positions {
            for i in (0..d).step_by(2) {
                let (sin_exp, cos_exp) = match self {
                    Self::Original => (2.0 * i as f64 / d as f64, 2.0 * (i + 1) as f64 / d as f64),
                    Self::Standard => (i as f64 / d as f64, i as f64 / d as f64),
                };
                let pos = p as f64;
                out[p * d + i] = (pos / 10000f64.powf(sin_exp)).sin() as f32;
                if i + 1 < d {
                    out[p * d + i + 1] = (pos / 10000f64.powf(cos_exp)).cos() as f32;
                }
            }
        }
        out
    }
}

/// Which decoder self-attention mask to use (`true` blocks attention).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DecoderMask {
    /// The original's: the first `width - masked` rows see everything; each masked row `r`
    /// sees only the columns before it (its own diagonal blocked).
    #[default]
    Original,
    /// Causal: row `r` sees columns `0..=r`.
    Causal,
}

impl DecoderMask {
    /// The `[width, width]` mask, row-major, `true` where attention is blocked.
    pub fn table(self, width: usize, masked: usize) -> Vec<bool> {
        let first_masked = width - masked.min(width);
        let mut out = vec![false; width * width];
        for r in 0..width {
            for c in 0..width {
                out[r * width + c] = match self {
                    Self::Original => r >= first_masked && c >= r,
                    Self::Causal => c > r,
                };
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shared_table_is_the_table_computed_once() {
        let a = PositionalEncoding::Standard.shared_table(12, 64);
        assert_eq!(&*a, PositionalEncoding::Standard.table(12, 64).as_slice());
        assert!(Arc::ptr_eq(
            &a,
            &PositionalEncoding::Standard.shared_table(12, 64)
        ));
        let other = PositionalEncoding::Original.shared_table(12, 64);
        assert_eq!(
            &*other,
            PositionalEncoding::Original.table(12, 64).as_slice()
        );
        assert_ne!(&*a, &*other);
    }

    #[test]
    fn original_encoding_check_values() {
        let pe = PositionalEncoding::Original.table(12, 128);
        let at = |p: usize, i: usize| pe[p * 128 + i] as f64;
        for (p, i, want) in [
            (1, 0, 0.841471),
            (1, 1, 0.647906),
            (1, 2, 0.681561),
            (1, 3, 0.796458),
            (11, 64, 0.001100),
            (11, 65, 1.0),
        ] {
            assert!(
                (at(p, i) - want).abs() < 5e-6,
                "PE[{p},{i}] = {} not {want}",
                at(p, i)
            );
        }
        let std = PositionalEncoding::Standard.table(12, 128);
        assert!((std[128 + 1] as f64 - 0.540302).abs() < 5e-6);
        assert!((std[128 + 2] as f64 - 0.761720).abs() < 5e-6);
        assert!((std[11 * 128 + 64] as f64 - 0.109778).abs() < 5e-6);
        assert!(
            pe[..128]
                .iter()
                .enumerate()
                .all(|(i, &x)| x == if i % 2 == 0 { 0.0 } else { 1.0 })
        );
    }

    #[test]
    fn original_mask_blocks_the_diagonal_of_the_masked_rows_only() {
        let m = DecoderMask::Original.table(12, 4);
        let visible = |r: usize| (0..12).filter(|&c| !m[r * 12 + c]).collect::<Vec<_>>();
        for r in 0..8 {
            assert_eq!(visible(r), (0..12).collect::<Vec<_>>());
        }
        assert_eq!(visible(8), (0..8).collect::<Vec<_>>());
        assert_eq!(visible(9), (0..9).collect::<Vec<_>>());
        assert_eq!(visible(11), (0..11).collect::<Vec<_>>());
        let c = DecoderMask::Causal.table(12, 4);
        assert!(!c[3 * 12 + 3] && c[3 * 12 + 4]);
    }
}
