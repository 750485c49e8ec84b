//! Trilateration (thesis §3.3.4): a position from anchors and their distances to it.
//!
//! Both solvers minimise the range residual cost `S(P) = sum_i (|P - A_i| - d_i)^2`:
//! - [`least_squares`]: Levenberg-Marquardt from the closed-form linearised estimate, the
//!   estimate of thesis Fig 3.4;
//! - [`sphere_intersections`]: Newton-Raphson (`P <- P - J^+ R`, the pseudo-inverse since there
//!   are more spheres than unknowns) from many starts, every distinct local minimum it reaches
//!   ranked by its residual cost, as in thesis Figs 3.5-3.6. Ranking uses the cost alone: the
//!   true position is never consulted.

use nalgebra::{DMatrix, DVector, Matrix3};

use crate::GeometryError;
use crate::rotation::Vec3;

/// Iteration limits shared by both solvers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    /// Iterations per start (the thesis runs Newton-Raphson for 100).
    pub max_iterations: usize,
    /// Converged when a step moves less than `tolerance * (1 + |P|)`.
    pub tolerance: f64,
    /// Minima closer than this are one minimum (units of the anchors).
    pub merge_distance: f64,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tolerance: 1e-12,
            merge_distance: 1e-6,
        }
    }
}

/// A solver's answer from one start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub position: Vec3,
    /// `S(P)`, the sum of squared range residuals.
    pub cost: f64,
    pub iterations: usize,
    pub converged: bool,
}

/// A distinct local minimum found by [`sphere_intersections`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalMinimum {
    pub position: Vec3,
    pub cost: f64,
    /// How many starts ended here.
    pub hits: usize,
}

const WHAT: &str = "trilateration";

/// `S(P)`, the gradient half `J^T r` and the Gauss-Newton matrix `J^T J` at `p`.
fn normal_equations(anchors: &[Vec3], distances: &[f64], p: &Vec3) -> (f64, Vec3, Matrix3<f64>) {
    let mut cost = 0.0;
    let mut jtr = Vec3::zeros();
    let mut jtj = Matrix3::zeros();
    for (a, d) in anchors.iter().zip(distances) {
        let diff = p - a;
        let range = diff.norm();
        let r = range - d;
        cost += r * r;
        if range > 0.0 {
            let j = diff / range;
            jtr += j * r;
            jtj += j * j.transpose();
        }
    }
    (cost, jtr, jtj)
}

fn cost(anchors: &[Vec3], distances: &[f64], p: &Vec3) -> f64 {
    anchors
        .iter()
        .zip(distances)
        .map(|(a, d)| ((p - a).norm() - d).powi(2))
        .sum()
}

fn validate(anchors: &[Vec3], distances: &[f64], needed: usize) -> Result<(), GeometryError> {
    if anchors.len() != distances.len() {
        return Err(GeometryError::LengthMismatch {
            what: WHAT,
            left: anchors.len(),
            right: distances.len(),
        });
    }
    if anchors.len() < needed {
        return Err(GeometryError::TooFewPoints {
            what: WHAT,
            needed,
            got: anchors.len(),
        });
    }
    let finite = anchors.iter().all(|a| a.iter().all(|x| x.is_finite()))
        && distances.iter().all(|d| d.is_finite());
    if finite {
        Ok(())
    } else {
        Err(GeometryError::NonFinite { what: WHAT })
    }
}

/// The closed-form linearised estimate: subtracting the mean sphere equation from each
/// `|P|^2 - 2 A_i.P + |A_i|^2 = d_i^2` leaves a linear system in `P`, solved by least squares.
/// Needs four anchors that are not coplanar.
pub fn linear_estimate(anchors: &[Vec3], distances: &[f64]) -> Result<Vec3, GeometryError> {
    validate(anchors, distances, 4)?;
    let n = anchors.len();
    let mean_a: Vec3 = anchors.iter().sum::<Vec3>() / n as f64;
    let mean_a2 = anchors.iter().map(|a| a.norm_squared()).sum::<f64>() / n as f64;
    let mean_d2 = distances.iter().map(|d| d * d).sum::<f64>() / n as f64;
    let mut m = DMatrix::zeros(n, 3);
    let mut b = DVector::zeros(n);
    for (i, (a, d)) in anchors.iter().zip(distances).enumerate() {
        let row = (a - mean_a) * 2.0;
        m.set_row(i, &row.transpose());
        b[i] = (a.norm_squared() - mean_a2) - (d * d - mean_d2);
    }
    let svd = m.svd(true, true);
    let largest = svd.singular_values.max();
    if svd.singular_values.min() <= 1e-10 * largest {
        return Err(GeometryError::Degenerate {
            what: WHAT,
            why: "the anchors are coplanar".into(),
        });
    }
    let x = svd
        .solve(&b, 0.0)
        .map_err(|why| GeometryError::Degenerate {
            what: WHAT,
            why: why.into(),
        })?;
    Ok(Vec3::new(x[0], x[1], x[2]))
}

/// The least-squares position: Levenberg-Marquardt started from [`linear_estimate`] (or from
/// the anchors' centroid when they are coplanar).
pub fn least_squares(
    anchors: &[Vec3],
    distances: &[f64],
    options: &SolverOptions,
) -> Result<Estimate, GeometryError> {
    validate(anchors, distances, 3)?;
    let start = linear_estimate(anchors, distances)
        .unwrap_or_else(|_| anchors.iter().sum::<Vec3>() / anchors.len() as f64);
    levenberg_marquardt(anchors, distances, &start, options)
}

/// Levenberg-Marquardt on `S(P)` from `start`, with Marquardt's diagonal scaling.
pub fn levenberg_marquardt(
    anchors: &[Vec3],
    distances: &[f64],
    start: &Vec3,
    options: &SolverOptions,
) -> Result<Estimate, GeometryError> {
    validate(anchors, distances, 3)?;
    let mut p = *start;
    let (mut current, mut jtr, mut jtj) = normal_equations(anchors, distances, &p);
    let mut lambda = 1e-3;
    for iteration in 1..=options.max_iterations {
        let mut damped = jtj;
        for k in 0..3 {
            damped[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
        }
        let Some(step) = damped.cholesky().map(|c| c.solve(&-jtr)) else {
            lambda *= 10.0;
            continue;
        };
        let candidate = p + step;
        let candidate_cost = cost(anchors, distances, &candidate);
        if candidate_cost <= current {
            p = candidate;
            (current, jtr, jtj) = normal_equations(anchors, distances, &p);
            lambda = (lambda * 0.3).max(1e-12);
            if step.norm() <= options.tolerance * (1.0 + p.norm()) {
                return Ok(estimate(p, current, iteration, true));
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e12 {
                // No step lowers the cost any more: a minimum to working precision.
                return Ok(estimate(p, current, iteration, true));
            }
        }
    }
    Ok(estimate(p, current, options.max_iterations, false))
}

fn estimate(position: Vec3, cost: f64, iterations: usize, converged: bool) -> Estimate {
    Estimate {
        position,
        cost,
        iterations,
        converged,
    }
}

/// Newton-Raphson from one start: `P <- P - J^+ R` with `R_i = |P - C_i| - r_i`, the step halved
/// while it would raise the cost so that the iteration settles in a local minimum.
pub fn newton_raphson(
    centres: &[Vec3],
    radii: &[f64],
    start: &Vec3,
    options: &SolverOptions,
) -> Result<Estimate, GeometryError> {
    validate(centres, radii, 3)?;
    let mut p = *start;
    for iteration in 1..=options.max_iterations {
        let (current, jtr, jtj) = normal_equations(centres, radii, &p);
        let Some(step) = jtj.try_inverse().map(|inv| -(inv * jtr)) else {
            return Ok(estimate(p, current, iteration, false));
        };
        let mut scale = 1.0;
        let mut moved = false;
        while scale > 1e-10 {
            let candidate = p + step * scale;
            if cost(centres, radii, &candidate) <= current {
                p = candidate;
                moved = true;
                break;
            }
            scale *= 0.5;
        }
        if !moved || (step * scale).norm() <= options.tolerance * (1.0 + p.norm()) {
            return Ok(estimate(p, cost(centres, radii, &p), iteration, true));
        }
    }
    Ok(estimate(
        p,
        cost(centres, radii, &p),
        options.max_iterations,
        false,
    ))
}

/// Newton-Raphson from every start; the converged ends merged into distinct local minima
/// (within `merge_distance`) and ranked by residual cost, lowest first.
pub fn sphere_intersections(
    centres: &[Vec3],
    radii: &[f64],
    starts: &[Vec3],
    options: &SolverOptions,
) -> Result<Vec<LocalMinimum>, GeometryError> {
    validate(centres, radii, 3)?;
    let mut minima: Vec<LocalMinimum> = Vec::new();
    for start in starts {
        let end = newton_raphson(centres, radii, start, options)?;
        if !end.converged {
            continue;
        }
        match minima
            .iter_mut()
            .find(|m| (m.position - end.position).norm() <= options.merge_distance)
        {
            Some(m) => m.hits += 1,
            None => minima.push(LocalMinimum {
                position: end.position,
                cost: end.cost,
                hits: 1,
            }),
        }
    }
    minima.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    Ok(minima)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A normal deviate by Box-Muller (keeps the tests free of a distributions crate).
    fn normal(rng: &mut impl Rng, sigma: f64) -> f64 {
        let u1: f64 = rng.random_range(f64::EPSILON..1.0);
        let u2: f64 = rng.random();
        sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    fn anchors(rng: &mut ChaCha8Rng, n: usize) -> Vec<Vec3> {
        (0..n)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * 50.0)
            .collect()
    }

    fn ranges(anchors: &[Vec3], p: &Vec3) -> Vec<f64> {
        anchors.iter().map(|a| (a - p).norm()).collect()
    }

    #[test]
    fn exact_with_zero_noise() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let a = anchors(&mut rng, 24);
        let truth = Vec3::new(25.0, 25.0, 25.0);
        let d = ranges(&a, &truth);
        assert!((linear_estimate(&a, &d).unwrap() - truth).norm() < 1e-9);
        let fit = least_squares(&a, &d, &SolverOptions::default()).unwrap();
        assert!(fit.converged);
        assert!((fit.position - truth).norm() < 1e-10, "{:?}", fit.position);
        // From a poor start too.
        let far = levenberg_marquardt(
            &a,
            &d,
            &Vec3::new(-40.0, 90.0, 3.0),
            &SolverOptions::default(),
        )
        .unwrap();
        assert!((far.position - truth).norm() < 1e-9);
    }

    #[test]
    fn error_grows_smoothly_with_noise() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let truth = Vec3::new(25.0, 25.0, 25.0);
        let sigmas = [0.0, 0.5, 1.0, 2.0, 4.0];
        let mean_errors: Vec<f64> = sigmas
            .iter()
            .map(|&sigma| {
                (0..200)
                    .map(|_| {
                        let a = anchors(&mut rng, 24);
                        let d: Vec<f64> = ranges(&a, &truth)
                            .iter()
                            .map(|r| r + normal(&mut rng, sigma))
                            .collect();
                        let fit = least_squares(&a, &d, &SolverOptions::default()).unwrap();
                        (fit.position - truth).norm()
                    })
                    .sum::<f64>()
                    / 200.0
            })
            .collect();
        assert!(mean_errors[0] < 1e-9);
        for w in mean_errors.windows(2) {
            assert!(w[1] > w[0], "{mean_errors:?}");
        }
        // Nearly linear: doubling the noise roughly doubles the error.
        for k in 2..sigmas.len() {
            let ratio = mean_errors[k] / mean_errors[k - 1];
            assert!((1.6..2.5).contains(&ratio), "{mean_errors:?}");
        }
    }

    #[test]
    fn newton_raphson_ranks_the_truth_first_without_noise() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let c = anchors(&mut rng, 10);
        let truth = Vec3::new(25.0, 25.0, 25.0);
        let r = ranges(&c, &truth);
        let starts: Vec<Vec3> = (0..50)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * 50.0)
            .collect();
        let minima = sphere_intersections(&c, &r, &starts, &SolverOptions::default()).unwrap();
        assert!(!minima.is_empty());
        assert!((minima[0].position - truth).norm() < 1e-8);
        assert!(minima[0].cost < 1e-16);
        assert!(minima.windows(2).all(|w| w[0].cost <= w[1].cost));
        assert!(minima.iter().map(|m| m.hits).sum::<usize>() <= starts.len());
    }

    #[test]
    fn rejects_mismatched_or_too_few() {
        let a = vec![Vec3::zeros(); 5];
        assert!(matches!(
            least_squares(&a, &[1.0; 4], &SolverOptions::default()),
            Err(GeometryError::LengthMismatch { .. })
        ));
        assert!(matches!(
            linear_estimate(&a[..3], &[1.0; 3]),
            Err(GeometryError::TooFewPoints { .. })
        ));
        assert!(matches!(
            least_squares(
                &a,
                &[1.0, 1.0, f64::NAN, 1.0, 1.0],
                &SolverOptions::default()
            ),
            Err(GeometryError::NonFinite { .. })
        ));
    }
}
