//! Frame-to-frame offsets (thesis §3.3.2), cross-offsets (§3.3.3) and their integration.
//!
//! Offsets here run between consecutive frames: `T` values give `T - 1` offsets, and
//! integrating from the first value gives the `T` values back. (A model window that wants a
//! zero first row, as the original's, prepends it.)
//!
//! Rotations have two offset conventions, [`RotationOffset`]:
//! - `Componentwise`: the original's difference of axis-angle vectors, `a_t - a_{t-1}`. It
//!   telescopes back exactly, but it is not a rotation increment and it jumps by about `2 pi`
//!   where the axis-angle wraps near pi.
//! - `Geodesic`: the world-frame increment `log(R_t R_{t-1}^T)`, integrated as
//!   `R_t = exp(d_t) R_{t-1}`; small for small motions whatever the branch.

use crate::GeometryError;
use crate::rotation::{self, Mat3, Vec3};

/// Differences of consecutive values, `x_t - x_{t-1}` for `t = 1..T`.
pub fn differences(values: &[Vec3]) -> Vec<Vec3> {
    values.windows(2).map(|w| w[1] - w[0]).collect()
}

/// The running sum that inverts [`differences`]: `first`, then `x_t = x_{t-1} + d_t`.
pub fn integrate_differences(first: &Vec3, offsets: &[Vec3]) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(offsets.len() + 1);
    let mut x = *first;
    out.push(x);
    for d in offsets {
        x += d;
        out.push(x);
    }
    out
}

/// Geodesic increments `log(R_t R_{t-1}^T)` of a sequence of rotations.
pub fn geodesic_increments(rotations: &[Mat3]) -> Vec<Vec3> {
    rotations
        .windows(2)
        .map(|w| rotation::log(&(w[1] * w[0].transpose())))
        .collect()
}

/// Inverts [`geodesic_increments`]: `first`, then `R_t = exp(d_t) R_{t-1}`.
pub fn integrate_geodesic(first: &Mat3, increments: &[Vec3]) -> Vec<Mat3> {
    let mut out = Vec::with_capacity(increments.len() + 1);
    let mut r = *first;
    out.push(r);
    for d in increments {
        r = rotation::exp(d) * r;
        out.push(r);
    }
    out
}

/// How rotation offsets are taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RotationOffset {
    /// The original's component-wise difference of axis-angle vectors.
    #[default]
    Componentwise,
    /// The geodesic world-frame increment `log(R_t R_{t-1}^T)`.
    Geodesic,
}

impl RotationOffset {
    /// Offsets between consecutive rotations given as rotation vectors.
    pub fn offsets(self, axis_angles: &[Vec3]) -> Vec<Vec3> {
        match self {
            Self::Componentwise => differences(axis_angles),
            Self::Geodesic => {
                let rotations: Vec<Mat3> = axis_angles.iter().map(rotation::exp).collect();
                geodesic_increments(&rotations)
            }
        }
    }

    /// The offset from rotation vector `previous` to `next` (one step of [`Self::offsets`]).
    pub fn step(self, previous: &Vec3, next: &Vec3) -> Vec3 {
        match self {
            Self::Componentwise => next - previous,
            Self::Geodesic => {
                rotation::log(&(rotation::exp(next) * rotation::exp(previous).transpose()))
            }
        }
    }

    /// Integrates offsets from `first` back to rotation vectors. Component-wise integration
    /// returns the running sum itself (so it reproduces the input's branch); geodesic
    /// integration returns principal-branch vectors of the same rotations.
    pub fn integrate(self, first: &Vec3, offsets: &[Vec3]) -> Vec<Vec3> {
        match self {
            Self::Componentwise => integrate_differences(first, offsets),
            Self::Geodesic => integrate_geodesic(&rotation::exp(first), offsets)
                .iter()
                .map(rotation::log)
                .collect(),
        }
    }

    /// Cross-offsets (thesis §3.3.3): the object's offset relative to the human's. Component-wise
    /// it is the difference `dO - dH`; geodesic it is the increment `log(exp(dO) exp(dH)^T)`
    /// left once the human's increment is taken out.
    pub fn cross(self, object: &[Vec3], human: &[Vec3]) -> Result<Vec<Vec3>, GeometryError> {
        check_lengths("cross-offsets", object, human)?;
        Ok(object
            .iter()
            .zip(human)
            .map(|(o, h)| self.cross_one(o, h))
            .collect())
    }

    /// One frame of [`Self::cross`].
    pub fn cross_one(self, object: &Vec3, human: &Vec3) -> Vec3 {
        match self {
            Self::Componentwise => object - human,
            Self::Geodesic => {
                rotation::log(&(rotation::exp(object) * rotation::exp(human).transpose()))
            }
        }
    }

    /// Inverts [`Self::cross`]: the object's own offsets from cross-offsets and the human's.
    pub fn uncross(self, cross: &[Vec3], human: &[Vec3]) -> Result<Vec<Vec3>, GeometryError> {
        check_lengths("cross-offsets", cross, human)?;
        Ok(cross
            .iter()
            .zip(human)
            .map(|(c, h)| match self {
                Self::Componentwise => c + h,
                Self::Geodesic => rotation::log(&(rotation::exp(c) * rotation::exp(h))),
            })
            .collect())
    }
}

/// Translation cross-offsets `dO_t - dH_t` (thesis §3.3.3, `DDO_t = dO_t - dH_t`).
pub fn cross_translation(object: &[Vec3], human: &[Vec3]) -> Result<Vec<Vec3>, GeometryError> {
    RotationOffset::Componentwise.cross(object, human)
}

/// Inverts [`cross_translation`]: `dO_t = DDO_t + dH_t`.
pub fn uncross_translation(cross: &[Vec3], human: &[Vec3]) -> Result<Vec<Vec3>, GeometryError> {
    RotationOffset::Componentwise.uncross(cross, human)
}

fn check_lengths(what: &'static str, a: &[Vec3], b: &[Vec3]) -> Result<(), GeometryError> {
    if a.len() == b.len() {
        Ok(())
    } else {
        Err(GeometryError::LengthMismatch {
            what,
            left: a.len(),
            right: b.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn differences_of_a_line() {
        let xs: Vec<Vec3> = (0..4)
            .map(|i| Vec3::new(i as f64, 2.0 * i as f64, 0.5))
            .collect();
        let d = differences(&xs);
        assert_eq!(d.len(), 3);
        assert!(d.iter().all(|v| *v == Vec3::new(1.0, 2.0, 0.0)));
        assert_eq!(integrate_differences(&xs[0], &d), xs);
    }

    #[test]
    fn componentwise_jumps_at_the_branch_cut_geodesic_does_not() {
        // A steady 0.1 rad/frame spin about z that crosses pi: the stored vectors wrap.
        let z = Vec3::new(0.0, 0.0, 1.0);
        let aa: Vec<Vec3> = (0..6)
            .map(|i| rotation::principal(&(z * (2.9 + 0.1 * i as f64))))
            .collect();
        let comp = RotationOffset::Componentwise.offsets(&aa);
        let geo = RotationOffset::Geodesic.offsets(&aa);
        assert!(comp.iter().any(|d| d.norm() > 6.0));
        for d in &geo {
            assert_abs_diff_eq!(*d, z * 0.1, epsilon = 1e-12);
        }
    }

    #[test]
    fn cross_offsets_match_the_thesis_formula() {
        let obj = vec![Vec3::new(0.1, 0.2, 0.3), Vec3::new(-0.1, 0.0, 0.05)];
        let hum = vec![Vec3::new(0.05, 0.1, 0.0), Vec3::new(0.0, 0.0, 0.05)];
        let c = cross_translation(&obj, &hum).unwrap();
        assert_abs_diff_eq!(c[0], Vec3::new(0.05, 0.1, 0.3), epsilon = 1e-15);
        assert_abs_diff_eq!(c[1], Vec3::new(-0.1, 0.0, 0.0), epsilon = 1e-15);
        assert!(cross_translation(&obj, &hum[..1]).is_err());
    }
}
