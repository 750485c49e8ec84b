//! Property tests of the rotation maps, the offsets and their integration.

use h2oca_geometry::offsets::{self, RotationOffset};
use h2oca_geometry::rotation::{self, Mat3, Vec3};
use proptest::prelude::*;
use std::f64::consts::PI;

/// A unit axis from two angles, covering the whole sphere.
fn axis() -> impl Strategy<Value = Vec3> {
    (-1.0f64..=1.0, 0.0f64..std::f64::consts::TAU).prop_map(|(z, phi)| {
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    })
}

/// Angles over [0, pi], with extra weight on the hard ends near 0 and near pi.
fn angle() -> impl Strategy<Value = f64> {
    prop_oneof![
        0.0f64..=PI,
        (0.0f64..1e-6),
        (0.0f64..1e-6).prop_map(|e| PI - e),
        Just(0.0),
        (-12.0f64..-3.0).prop_map(|e| 10f64.powf(e)),
        (-12.0f64..-3.0).prop_map(|e| PI - 10f64.powf(e)),
    ]
}

fn rotation_vector() -> impl Strategy<Value = Vec3> {
    (axis(), angle()).prop_map(|(u, t)| u * t)
}

/// The two vectors name the same rotation: equal, or antipodal at angle pi.
fn same_rotation_vector(a: &Vec3, b: &Vec3, tol: f64) -> bool {
    (a - b).norm() <= tol || ((a + b).norm() <= tol && (a.norm() - PI).abs() <= 1e-6)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn exp_gives_a_rotation(aa in rotation_vector()) {
        prop_assert!(rotation::is_rotation(&rotation::exp(&aa), 1e-14));
    }

    #[test]
    fn axis_angle_matrix_round_trip(aa in rotation_vector()) {
        let back = rotation::log(&rotation::exp(&aa));
        prop_assert!(back.norm() <= PI + 1e-15);
        prop_assert!(same_rotation_vector(&back, &aa, 1e-12), "{aa:?} -> {back:?}");
    }

    #[test]
    fn matrix_axis_angle_round_trip(aa in rotation_vector()) {
        let r = rotation::exp(&aa);
        let back = rotation::exp(&rotation::log(&r));
        prop_assert!((back - r).abs().max() <= 1e-12);
    }

    #[test]
    fn quaternion_round_trips(aa in rotation_vector()) {
        let q = rotation::axis_angle_to_quaternion(&aa);
        prop_assert!((q.norm() - 1.0).abs() <= 1e-15);
        let back = rotation::quaternion_to_axis_angle(&q);
        prop_assert!(same_rotation_vector(&back, &aa, 1e-12), "{aa:?} -> {back:?}");
        let r = rotation::exp(&aa);
        prop_assert!((rotation::quaternion_to_matrix(&q) - r).abs().max() <= 1e-14);
        let q2 = rotation::matrix_to_quaternion(&r);
        prop_assert!(q2.w >= 0.0);
        prop_assert!((rotation::quaternion_to_matrix(&q2) - r).abs().max() <= 1e-14);
    }

    #[test]
    fn sixd_round_trips(aa in rotation_vector()) {
        let r = rotation::exp(&aa);
        let back = rotation::matrix_from_6d(&rotation::matrix_to_6d(&r)).unwrap();
        prop_assert!((back - r).abs().max() <= 1e-14);
        prop_assert!(rotation::is_rotation(&back, 1e-14));
    }

    #[test]
    fn sixd_of_any_pair_is_a_rotation(d in prop::array::uniform6(-3.0f64..3.0)) {
        if let Ok(r) = rotation::matrix_from_6d(&d) {
            prop_assert!(rotation::is_rotation(&r, 1e-12));
        }
    }

    #[test]
    fn principal_keeps_the_rotation(u in axis(), t in 0.0f64..40.0) {
        let aa = u * t;
        let p = rotation::principal(&aa);
        prop_assert!(p.norm() <= PI + 1e-12);
        prop_assert!((rotation::exp(&p) - rotation::exp(&aa)).abs().max() <= 1e-12);
    }

    #[test]
    fn nearest_equivalent_finds_the_continuous_branch(
        u in axis(), t in 0.05f64..3.0, k in -3i32..=3, nudge in rotation_vector(),
    ) {
        // A vector some whole turns away, and a reference near it: that branch comes back.
        let far = u * (t + f64::from(k) * std::f64::consts::TAU);
        let reference = far + nudge * 0.01;
        let near = rotation::nearest_equivalent(&(u * t), &reference);
        prop_assert!((near - far).norm() <= 1e-9, "{near:?} vs {far:?}");
        prop_assert!((rotation::exp(&near) - rotation::exp(&(u * t))).abs().max() <= 1e-12);
    }

    #[test]
    fn slerp_stays_on_the_geodesic(a in rotation_vector(), b in rotation_vector(), t in 0.0f64..=1.0) {
        let (ra, rb) = (rotation::exp(&a), rotation::exp(&b));
        let total = rotation::angle_between(&ra, &rb);
        prop_assume!(total < PI - 1e-6);
        let mid = rotation::slerp(&ra, &rb, t);
        prop_assert!(rotation::is_rotation(&mid, 1e-13));
        prop_assert!((rotation::angle_between(&ra, &mid) - t * total).abs() <= 1e-9);
        prop_assert!((rotation::angle_between(&mid, &rb) - (1.0 - t) * total).abs() <= 1e-9);
    }

    #[test]
    fn offsets_integrate_back(seq in prop::collection::vec(rotation_vector(), 2..40),
                              trans in prop::collection::vec(prop::array::uniform3(-3.0f64..3.0), 2..40)) {
        let trans: Vec<Vec3> = trans.iter().map(|t| Vec3::from(*t)).collect();
        let back = offsets::integrate_differences(&trans[0], &offsets::differences(&trans));
        prop_assert_eq!(back.len(), trans.len());
        for (x, y) in back.iter().zip(&trans) {
            prop_assert!((x - y).norm() <= 1e-12);
        }
        for kind in [RotationOffset::Componentwise, RotationOffset::Geodesic] {
            let d = kind.offsets(&seq);
            prop_assert_eq!(d.len(), seq.len() - 1);
            let back = kind.integrate(&seq[0], &d);
            for (x, y) in back.iter().zip(&seq) {
                let (rx, ry): (Mat3, Mat3) = (rotation::exp(x), rotation::exp(y));
                prop_assert!((rx - ry).abs().max() <= 1e-12, "{kind:?}");
            }
        }
    }

    #[test]
    fn cross_offsets_invert(obj in prop::collection::vec(rotation_vector(), 1..20),
                            hum in prop::collection::vec(rotation_vector(), 1..20)) {
        let n = obj.len().min(hum.len());
        // Frame-to-frame increments are small in practice; keep them clear of pi.
        let obj: Vec<Vec3> = obj[..n].iter().map(|v| v * 0.5).collect();
        let hum: Vec<Vec3> = hum[..n].iter().map(|v| v * 0.5).collect();
        for kind in [RotationOffset::Componentwise, RotationOffset::Geodesic] {
            let c = kind.cross(&obj, &hum).unwrap();
            let back = kind.uncross(&c, &hum).unwrap();
            for (x, y) in back.iter().zip(&obj) {
                prop_assert!((x - y).norm() <= 1e-12, "{kind:?}");
            }
        }
    }
}
