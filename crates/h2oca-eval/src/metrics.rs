//! Pose metrics on object templates (thesis §4.2), distances in metres. Each function scores
//! one frame (or one set of per-frame errors); the template is posed as `R(r) p + t`.
//!
//! Where the original computed a metric differently, the thesis's definition is used and the
//! original's is given beside it (`chamfer_original`, `auc_voc`), for comparison with its
//! reported numbers.

use h2oca_geometry::{RigidTransform, Vec3, rotation};
use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// The points `R(rotation) p + translation`.
pub fn posed(points: &[Vec3], rotation: &Vec3, translation: &Vec3) -> Vec<Vec3> {
    posed_by(
        points,
        &RigidTransform::from_axis_angle(rotation, translation),
    )
}

/// The points moved by `pose`.
pub fn posed_by(points: &[Vec3], pose: &RigidTransform) -> Vec<Vec3> {
    points.iter().map(|p| pose.apply(p)).collect()
}

fn mean(values: impl ExactSizeIterator<Item = f64>) -> f64 {
    let n = values.len();
    values.sum::<f64>() / n.max(1) as f64
}

/// ADD (thesis eq. 4.3): the mean distance between corresponding points,
/// `(1/N) sum_i |p̂_i - p_i|`.
pub fn add(predicted: &[Vec3], truth: &[Vec3]) -> f64 {
    assert_eq!(
        predicted.len(),
        truth.len(),
        "ADD needs corresponding points"
    );
    mean(predicted.iter().zip(truth).map(|(p, g)| (p - g).norm()))
}

/// A point set that answers nearest-point queries (a k-d tree).
pub struct PointSet {
    tree: ImmutableKdTree<f64, 3>,
}

impl PointSet {
    pub fn new(points: &[Vec3]) -> Self {
        let raw: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        Self {
            tree: ImmutableKdTree::new_from_slice(&raw),
        }
    }

    /// The distance from `q` to the nearest point of the set.
    pub fn distance(&self, q: &Vec3) -> f64 {
        self.tree
            .nearest_one::<SquaredEuclidean>(&[q.x, q.y, q.z])
            .distance
            .sqrt()
    }

    /// The mean over `queries` of their distance to the set.
    pub fn mean_distance(&self, queries: &[Vec3]) -> f64 {
        mean(queries.iter().map(|q| self.distance(q)))
    }
}

/// ADD-S (as BundleSDF and the original): the mean over ground-truth points of the distance to
/// the nearest predicted point, `(1/N) sum_{g in G} min_{p in P} |g - p|`; blind to symmetries.
pub fn add_s(predicted: &[Vec3], truth: &[Vec3]) -> f64 {
    PointSet::new(predicted).mean_distance(truth)
}

/// Chamfer distance as thesis eq. 4.2 writes it: the sum of the two directional mean
/// nearest-point distances, `mean_{g} min_p |g - p| + mean_{p} min_g |p - g|`.
pub fn chamfer(predicted: &[Vec3], truth: &[Vec3]) -> f64 {
    PointSet::new(predicted).mean_distance(truth) + PointSet::new(truth).mean_distance(predicted)
}

/// ADD-S and the Chamfer distance of one template posed twice, from one k-d tree of the
/// template built once. Both distances stay the same when the two posed sets move together,
/// so the truth's pose is undone: the truth becomes the template itself, and the prediction
/// the template moved by `d = truth⁻¹ ∘ predicted`. Then
/// `min_p |g - p| = min_y |d⁻¹ x - y|` for the truth point `g` of template point `x`, and
/// `min_g |p - g| = min_x |d y - x|` for the predicted point `p` of `y`. Per frame that is two
/// queries a point, where [`add_s`] and [`chamfer`] build three trees and query three times:
/// the evaluation spent most of its time there.
pub struct TemplateDistances {
    points: Vec<Vec3>,
    set: PointSet,
}

impl TemplateDistances {
    pub fn new(points: &[Vec3]) -> Self {
        Self {
            points: points.to_vec(),
            set: PointSet::new(points),
        }
    }

    /// `(ADD-S, Chamfer)` of the template posed by `predicted` against it posed by `truth`:
    /// [`add_s`] and [`chamfer`] of the two posed point sets.
    pub fn add_s_and_chamfer(
        &self,
        predicted: &RigidTransform,
        truth: &RigidTransform,
    ) -> (f64, f64) {
        let d = truth.inverse().compose(predicted);
        let d_inverse = d.inverse();
        let to_prediction = mean(
            self.points
                .iter()
                .map(|x| self.set.distance(&d_inverse.apply(x))),
        );
        let to_truth = mean(self.points.iter().map(|y| self.set.distance(&d.apply(y))));
        (to_prediction, to_prediction + to_truth)
    }
}

/// The original code's Chamfer distance: half of [`chamfer`] (the mean of the two directions).
pub fn chamfer_original(predicted: &[Vec3], truth: &[Vec3]) -> f64 {
    chamfer(predicted, truth) / 2.0
}

/// Centre error `E_c` (thesis eq. 4.4): the distance between the centroids of the two point sets.
pub fn centre_error(predicted: &[Vec3], truth: &[Vec3]) -> f64 {
    let centroid = |v: &[Vec3]| v.iter().sum::<Vec3>() / v.len().max(1) as f64;
    (centroid(predicted) - centroid(truth)).norm()
}

/// Vertex-to-vertex error: thesis eq. 4.4's Frobenius norm `|T - T̂|_F` divided by `sqrt(N)`,
/// the root mean square vertex distance, so that it does not grow with the vertex count.
pub fn v2v(predicted: &[Vec3], truth: &[Vec3]) -> f64 {
    assert_eq!(
        predicted.len(),
        truth.len(),
        "v2v needs corresponding points"
    );
    mean(
        predicted
            .iter()
            .zip(truth)
            .map(|(p, g)| (p - g).norm_squared()),
    )
    .sqrt()
}

/// The translation error `|t̂ - t|`.
pub fn translation_error(predicted: &Vec3, truth: &Vec3) -> f64 {
    (predicted - truth).norm()
}

/// The rotation error in degrees: the angle of `R(r̂)^T R(r)`.
pub fn rotation_error_deg(predicted: &Vec3, truth: &Vec3) -> f64 {
    rotation::angle_between(&rotation::exp(predicted), &rotation::exp(truth)).to_degrees()
}

/// Area under the recall curve (thesis eq. 4.1) over thresholds `[0, max]`, in percent:
/// `100/max * integral_0^max recall(tau) dtau` with `recall(tau) = #{e_i <= tau} / n`, which is
/// exactly `100/n * sum_i max(0, 1 - e_i/max)`. One error of `max/2` scores 50.
pub fn auc(errors: &[f64], max: f64) -> f64 {
    if errors.is_empty() {
        return f64::NAN;
    }
    100.0 * mean(errors.iter().map(|&e| (1.0 - e / max).max(0.0)))
}

/// The original's VOC-style AUC (PoseCNN's `VOCap`), in percent: accuracy taken at the right
/// end of each interval between sorted errors, so it overstates the area (one error of `max/2`
/// scores 100). Kept to compare with the original's reported numbers.
pub fn auc_voc(errors: &[f64], max: f64) -> f64 {
    if errors.is_empty() {
        return f64::NAN;
    }
    let mut sorted: Vec<f64> = errors.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len() as f64;
    let kept: Vec<(f64, f64)> = sorted
        .iter()
        .enumerate()
        .filter(|(_, e)| **e < max)
        .map(|(i, &e)| (e, (i + 1) as f64 / n))
        .collect();
    let mut rec = vec![0.0];
    let mut pre = vec![0.0];
    for &(e, a) in &kept {
        rec.push(e);
        pre.push(a);
    }
    rec.push(max);
    pre.push(kept.last().map_or(0.0, |k| k.1));
    // The running maximum, left to right, as the original takes it.
    for i in 1..pre.len() {
        pre[i] = pre[i].max(pre[i - 1]);
    }
    let area: f64 = (1..rec.len())
        .filter(|&i| rec[i] != rec[i - 1])
        .map(|i| (rec[i] - rec[i - 1]) * pre[i])
        .sum();
    100.0 * area / max
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    fn square() -> Vec<Vec3> {
        vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ]
    }

    #[test]
    fn add_and_add_s_on_a_shifted_square() {
        let g = square();
        let p: Vec<Vec3> = g.iter().map(|x| x + Vec3::new(0.1, 0.0, 0.0)).collect();
        assert!(close(add(&p, &g), 0.1));
        // Nearest predicted point of each truth point: 0.1 away for all four.
        assert!(close(add_s(&p, &g), 0.1));
        assert!(close(chamfer(&p, &g), 0.2));
        assert!(close(chamfer_original(&p, &g), 0.1));
        assert!(close(centre_error(&p, &g), 0.1));
        assert!(close(v2v(&p, &g), 0.1));
    }

    #[test]
    fn add_s_ignores_a_symmetry_that_add_sees() {
        // The square turned a quarter turn about its centre: the same set, every point moved.
        let g = square();
        let centre = Vec3::new(0.5, 0.5, 0.0);
        let quarter = posed(
            &g.iter().map(|x| x - centre).collect::<Vec<_>>(),
            &Vec3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
            &centre,
        );
        assert!(close(add_s(&quarter, &g), 0.0));
        assert!(close(chamfer(&quarter, &g), 0.0));
        assert!(close(add(&quarter, &g), 1.0), "{}", add(&quarter, &g));
        assert!(close(
            rotation_error_deg(&Vec3::new(0.0, 0.0, 0.3), &Vec3::zeros()),
            0.3f64.to_degrees()
        ));
    }

    #[test]
    fn template_distances_equal_those_of_the_posed_sets() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut v = || Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
        // An elongated cloud, so that every turn changes both distances.
        let points: Vec<Vec3> = (0..300)
            .map(|_| v().component_mul(&Vec3::new(0.6, 0.2, 0.1)))
            .collect();
        let template = TemplateDistances::new(&points);
        for _ in 0..20 {
            let (r_p, t_p, r_g, t_g) = (2.0 * v(), v(), 2.0 * v(), v());
            let predicted = RigidTransform::from_axis_angle(&r_p, &t_p);
            let truth = RigidTransform::from_axis_angle(&r_g, &t_g);
            let (p, g) = (posed(&points, &r_p, &t_p), posed(&points, &r_g, &t_g));
            let (a, c) = template.add_s_and_chamfer(&predicted, &truth);
            assert!((a - add_s(&p, &g)).abs() < 1e-12, "{a} {}", add_s(&p, &g));
            assert!(
                (c - chamfer(&p, &g)).abs() < 1e-12,
                "{c} {}",
                chamfer(&p, &g)
            );
            assert!(c > a && a > 0.0);
        }
        let same = RigidTransform::from_axis_angle(&v(), &v());
        let (a, c) = template.add_s_and_chamfer(&same, &same);
        assert!(a < 1e-12 && c < 1e-12, "{a} {c}");
    }

    #[test]
    fn chamfer_counts_both_directions() {
        // Truth has an extra point 1 m away from everything predicted.
        let p = vec![Vec3::zeros()];
        let g = vec![Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0)];
        assert!(close(add_s(&p, &g), 0.5));
        assert!(close(chamfer(&p, &g), 0.5 + 0.0));
        assert!(close(chamfer(&g, &p), 0.5));
        // v2v is the root mean square: sqrt((0 + 4) / 2) for errors 0 and 2.
        let a = vec![Vec3::zeros(), Vec3::new(2.0, 0.0, 0.0)];
        let b = vec![Vec3::zeros(), Vec3::zeros()];
        assert!(close(v2v(&a, &b), 2f64.sqrt()));
        assert!(close(add(&a, &b), 1.0));
    }

    #[test]
    fn auc_is_the_area_under_the_recall_curve() {
        assert!(close(auc(&[0.0, 0.0], 0.1), 100.0));
        assert!(close(auc(&[0.05], 0.1), 50.0));
        assert!(close(auc(&[0.2, 0.3], 0.1), 0.0));
        // (1 - 0.2) and (1 - 0.6) over two frames.
        assert!(close(auc(&[0.02, 0.06], 0.1), 60.0));
        assert!(auc(&[], 0.1).is_nan());
    }

    #[test]
    fn voc_auc_reproduces_the_originals_reference_values() {
        // original-h2oca.md §6: all-zero -> 1.0, [0.01, 0.01] -> 0.95, [0.02, 0.04, 0.2, 0.3] -> 0.45;
        // one error of 0.05 -> 100 % (the true area is 50 %); three errors of 0.05 -> 66.7 %.
        assert!(close(auc_voc(&[0.0, 0.0, 0.0], 0.1), 100.0));
        assert!(close(auc_voc(&[0.01, 0.01], 0.1), 95.0));
        assert!(close(auc_voc(&[0.02, 0.04, 0.2, 0.3], 0.1), 45.0));
        assert!(close(auc_voc(&[0.05], 0.1), 100.0));
        assert!((auc_voc(&[0.05, 0.05, 0.05], 0.1) - 200.0 / 3.0).abs() < 1e-6);
    }
}
