//! Learning-rate schedules (thesis §4.1; reference `original-h2oca.md` §4.6). burn's own
//! schedulers have no cyclic or reduce-on-plateau kind, and a schedule here must be a pure
//! function of (epoch, step, a small saved state) so that a resumed run repeats an
//! uninterrupted one exactly.

use serde::{Deserialize, Serialize};

/// How the learning rate moves; `learning_rate` of the training config is the peak.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Schedule {
    #[default]
    Constant,
    /// PyTorch's `CyclicLR(mode="triangular")`, stepped every optimiser step: up from
    /// `base_lr` to the peak in `half_cycle_steps`, down again, repeat.
    Cyclic {
        #[serde(default = "base_lr")]
        base_lr: f64,
        #[serde(default = "half_cycle_steps")]
        half_cycle_steps: u64,
    },
    /// Cosine annealing per epoch, from the peak to `min_lr` over `period_epochs`.
    Cosine {
        #[serde(default = "base_lr")]
        min_lr: f64,
        #[serde(default = "period_epochs")]
        period_epochs: usize,
    },
    /// PyTorch's `ReduceLROnPlateau` on the validation loss (relative threshold), with the
    /// thesis's settings by default: patience 5, factor 0.01, threshold 0.75.
    Plateau {
        #[serde(default = "factor")]
        factor: f64,
        #[serde(default = "patience")]
        patience: usize,
        #[serde(default = "threshold")]
        threshold: f64,
        #[serde(default)]
        min_lr: f64,
    },
}

fn base_lr() -> f64 {
    1e-7
}
fn half_cycle_steps() -> u64 {
    2000
}
fn period_epochs() -> usize {
    100
}
fn factor() -> f64 {
    0.01
}
fn patience() -> usize {
    5
}
fn threshold() -> f64 {
    0.75
}

/// What a schedule remembers between epochs (only the plateau schedule needs any).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ScheduleState {
    /// The plateau schedule's current rate, once it has reduced it.
    pub reduced_lr: Option<f64>,
    pub best: Option<f64>,
    pub bad_epochs: usize,
}

impl Schedule {
    /// The rate for optimiser step `step` (counted over the whole run) in epoch `epoch`.
    pub fn lr(&self, peak: f64, epoch: usize, step: u64, state: &ScheduleState) -> f64 {
        match *self {
            Self::Constant => peak,
            Self::Cyclic {
                base_lr,
                half_cycle_steps,
            } => {
                let half = half_cycle_steps.max(1) as f64;
                let cycle = (1.0 + step as f64 / (2.0 * half)).floor();
                let x = (step as f64 / half - 2.0 * cycle + 1.0).abs();
                base_lr + (peak - base_lr) * (1.0 - x).max(0.0)
            }
            Self::Cosine {
                min_lr,
                period_epochs,
            } => {
                let e = epoch as f64 / period_epochs.max(1) as f64;
                min_lr + (peak - min_lr) * (1.0 + (std::f64::consts::PI * e).cos()) / 2.0
            }
            Self::Plateau { .. } => state.reduced_lr.unwrap_or(peak),
        }
    }

    /// Takes an epoch's validation loss into account (the plateau schedule's reduction).
    pub fn end_epoch(&self, peak: f64, validation: f64, state: &mut ScheduleState) {
        let Self::Plateau {
            factor,
            patience,
            threshold,
            min_lr,
        } = *self
        else {
            return;
        };
        match state.best {
            Some(best) if validation >= best * (1.0 - threshold) => {
                state.bad_epochs += 1;
                if state.bad_epochs > patience {
                    let lr = state.reduced_lr.unwrap_or(peak);
                    state.reduced_lr = Some((lr * factor).max(min_lr));
                    state.bad_epochs = 0;
                }
            }
            _ => {
                state.best = Some(validation);
                state.bad_epochs = 0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cyclic_is_pytorchs_triangle() {
        let s = Schedule::Cyclic {
            base_lr: 1e-7,
            half_cycle_steps: 10,
        };
        let st = ScheduleState::default();
        let lr = |step| s.lr(1e-4, 0, step, &st);
        assert!((lr(0) - 1e-7).abs() < 1e-15);
        assert!((lr(10) - 1e-4).abs() < 1e-15);
        assert!((lr(5) - (1e-7 + (1e-4 - 1e-7) * 0.5)).abs() < 1e-15);
        assert!((lr(20) - 1e-7).abs() < 1e-15);
        assert!((lr(15) - lr(5)).abs() < 1e-15);
        assert!((lr(30) - 1e-4).abs() < 1e-15);
    }

    #[test]
    fn cosine_falls_from_the_peak_to_the_minimum() {
        let s = Schedule::Cosine {
            min_lr: 1e-6,
            period_epochs: 4,
        };
        let st = ScheduleState::default();
        assert_eq!(s.lr(1e-3, 0, 0, &st), 1e-3);
        assert!((s.lr(1e-3, 2, 0, &st) - (1e-6 + (1e-3 - 1e-6) / 2.0)).abs() < 1e-15);
        assert!((s.lr(1e-3, 4, 0, &st) - 1e-6).abs() < 1e-15);
    }

    #[test]
    fn plateau_reduces_after_patience_epochs_without_improvement() {
        let s = Schedule::Plateau {
            factor: 0.1,
            patience: 2,
            threshold: 0.0,
            min_lr: 0.0,
        };
        let mut st = ScheduleState::default();
        for v in [1.0, 0.5, 0.6, 0.6] {
            s.end_epoch(1e-3, v, &mut st);
            assert_eq!(s.lr(1e-3, 0, 0, &st), 1e-3);
        }
        s.end_epoch(1e-3, 0.7, &mut st);
        assert!((s.lr(1e-3, 0, 0, &st) - 1e-4).abs() < 1e-18);
        s.end_epoch(1e-3, 0.1, &mut st);
        assert_eq!(st.best, Some(0.1));
    }
}
