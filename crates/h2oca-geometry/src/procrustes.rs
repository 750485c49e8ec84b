//! Similarity alignment of corresponding point sets (Umeyama 1991), with or without scale.

use nalgebra::Matrix3;

use crate::GeometryError;
use crate::rotation::{Mat3, Vec3};

/// `p -> scale * rotation * p + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    pub scale: f64,
    pub rotation: Mat3,
    pub translation: Vec3,
}

impl Similarity {
    pub fn apply(&self, p: &Vec3) -> Vec3 {
        self.rotation * p * self.scale + self.translation
    }
}

/// The similarity (or, with `with_scale` false, the rigid motion) that minimises
/// `sum_i |dst_i - (s R src_i + t)|^2`, by Umeyama's closed form: the SVD of the cross-covariance,
/// with the sign correction that keeps `det R = 1`.
pub fn align(src: &[Vec3], dst: &[Vec3], with_scale: bool) -> Result<Similarity, GeometryError> {
    align_window(&[(src, dst)], with_scale)
}

/// One similarity for a window of frames: every frame's correspondences are pooled, so the
/// alignment cannot absorb per-frame errors (thesis Table 4.3 aligns over windows of `w` frames).
pub fn align_window(
    frames: &[(&[Vec3], &[Vec3])],
    with_scale: bool,
) -> Result<Similarity, GeometryError> {
    const WHAT: &str = "Procrustes alignment";
    let mut n = 0usize;
    let (mut mean_src, mut mean_dst) = (Vec3::zeros(), Vec3::zeros());
    for (src, dst) in frames {
        if src.len() != dst.len() {
            return Err(GeometryError::LengthMismatch {
                what: WHAT,
                left: src.len(),
                right: dst.len(),
            });
        }
        n += src.len();
        mean_src += src.iter().sum::<Vec3>();
        mean_dst += dst.iter().sum::<Vec3>();
    }
    if n < 3 {
        return Err(GeometryError::TooFewPoints {
            what: WHAT,
            needed: 3,
            got: n,
        });
    }
    let inv_n = 1.0 / n as f64;
    mean_src *= inv_n;
    mean_dst *= inv_n;

    let mut cov = Matrix3::zeros();
    let mut var_src = 0.0;
    for (src, dst) in frames {
        for (s, d) in src.iter().zip(dst.iter()) {
            let (sc, dc) = (s - mean_src, d - mean_dst);
            cov += dc * sc.transpose();
            var_src += sc.norm_squared();
        }
    }
    if !(cov.iter().all(|x| x.is_finite()) && var_src.is_finite()) {
        return Err(GeometryError::NonFinite { what: WHAT });
    }
    if var_src <= f64::EPSILON * n as f64 {
        return Err(GeometryError::Degenerate {
            what: WHAT,
            why: "the source points all coincide".into(),
        });
    }
    cov *= inv_n;
    var_src *= inv_n;

    let svd = cov.svd(true, true);
    let (u, v_t) = (svd.u.expect("requested U"), svd.v_t.expect("requested V^T"));
    let mut signs = Vec3::new(1.0, 1.0, 1.0);
    if (u.determinant() * v_t.determinant()) < 0.0 {
        // Flip the axis of the smallest singular value (nalgebra does not sort them).
        let k = svd.singular_values.imin();
        signs[k] = -1.0;
    }
    let rotation = u * Mat3::from_diagonal(&signs) * v_t;
    let scale = if with_scale {
        svd.singular_values.dot(&signs) / var_src
    } else {
        1.0
    };
    let translation = mean_dst - rotation * mean_src * scale;
    Ok(Similarity {
        scale,
        rotation,
        translation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation;
    use approx::assert_abs_diff_eq;

    fn cloud() -> Vec<Vec3> {
        (0..20)
            .map(|i| {
                let f = i as f64;
                Vec3::new((f * 0.37).sin(), (f * 1.3).cos() * 0.5, f * 0.05 - 0.4)
            })
            .collect()
    }

    #[test]
    fn recovers_a_known_similarity() {
        let truth = Similarity {
            scale: 1.7,
            rotation: rotation::exp(&Vec3::new(0.4, -1.9, 0.8)),
            translation: Vec3::new(0.3, -2.0, 5.0),
        };
        let src = cloud();
        let dst: Vec<Vec3> = src.iter().map(|p| truth.apply(p)).collect();
        let fit = align(&src, &dst, true).unwrap();
        assert_abs_diff_eq!(fit.scale, truth.scale, epsilon = 1e-12);
        assert_abs_diff_eq!(fit.rotation, truth.rotation, epsilon = 1e-12);
        assert_abs_diff_eq!(fit.translation, truth.translation, epsilon = 1e-12);

        let rigid = align(&src, &dst, false).unwrap();
        assert_eq!(rigid.scale, 1.0);
        assert_abs_diff_eq!(rigid.rotation, truth.rotation, epsilon = 1e-12);
    }

    #[test]
    fn never_returns_a_reflection() {
        let src = cloud();
        let dst: Vec<Vec3> = src.iter().map(|p| Vec3::new(-p.x, p.y, p.z)).collect();
        let fit = align(&src, &dst, true).unwrap();
        assert!(rotation::is_rotation(&fit.rotation, 1e-12));
    }

    #[test]
    fn window_pools_frames() {
        let truth = Similarity {
            scale: 0.9,
            rotation: rotation::exp(&Vec3::new(0.0, 0.5, 0.0)),
            translation: Vec3::new(1.0, 0.0, 0.0),
        };
        let src = cloud();
        let dst: Vec<Vec3> = src.iter().map(|p| truth.apply(p)).collect();
        let frames = [(&src[..10], &dst[..10]), (&src[10..], &dst[10..])];
        let fit = align_window(&frames, true).unwrap();
        assert_abs_diff_eq!(fit.rotation, truth.rotation, epsilon = 1e-12);
        assert_abs_diff_eq!(fit.scale, truth.scale, epsilon = 1e-12);
    }

    #[test]
    fn rejects_bad_input() {
        let p = cloud();
        assert!(matches!(
            align(&p[..2], &p[..2], true),
            Err(GeometryError::TooFewPoints { .. })
        ));
        assert!(matches!(
            align(&p[..5], &p[..4], true),
            Err(GeometryError::LengthMismatch { .. })
        ));
        let same = vec![Vec3::new(1.0, 1.0, 1.0); 5];
        assert!(matches!(
            align(&same, &p[..5], true),
            Err(GeometryError::Degenerate { .. })
        ));
    }
}
