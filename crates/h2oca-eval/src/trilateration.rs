//! The trilateration study (thesis §3.3.4): how noise in the anchor distances moves a
//! trilaterated position (Fig 3.4), how often the true position is among the best-ranked sphere
//! intersections (Figs 3.5 and 3.6), and what an avatar regressor's joint error does when the
//! anchors are a real body's 24 joints.
//!
//! Every trial draws from a generator of its own (seed, figure, noise level), so the numbers do
//! not depend on the thread count. Solutions are ranked by their residual cost, never by their
//! distance to the truth (the original's oracle, B30).

use h2oca_geometry::Vec3;
use h2oca_geometry::trilateration::{SolverOptions, least_squares, sphere_intersections};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::Serialize;

use crate::EvalError;

/// The study's settings; the defaults are the thesis's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyConfig {
    pub seed: u64,
    /// Side of the cube the anchors (and Newton-Raphson's starts) are drawn in; the target sits
    /// at its centre.
    pub cube: f64,
    /// Noise levels per curve, from 0 to the curve's maximum (numpy's `linspace`).
    pub steps: usize,
    /// Largest distance-noise sigma of Figs 3.4-3.6 (units of the cube).
    pub sigma_max: f64,
    /// Trials per noise level.
    pub trials: usize,
    pub fig3_4_anchors: usize,
    pub fig3_5_anchors: usize,
    /// Newton-Raphson starts per trial of Figs 3.5-3.6.
    pub starts: usize,
    /// The true position counts as found within this distance.
    pub threshold: f64,
    /// Largest joint error of the real-anchor variant, metres (RMS 3D displacement).
    pub joint_sigma_max_m: f64,
}

impl Default for StudyConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            cube: 50.0,
            steps: 100,
            sigma_max: 5.0,
            trials: 100,
            fig3_4_anchors: 24,
            fig3_5_anchors: 10,
            starts: 20,
            threshold: 0.01,
            joint_sigma_max_m: 0.10,
        }
    }
}

/// `steps` values evenly spaced from 0 to `max`, both ends included.
pub fn sigmas(steps: usize, max: f64) -> Vec<f64> {
    match steps {
        0 => Vec::new(),
        1 => vec![0.0],
        n => (0..n).map(|i| max * i as f64 / (n - 1) as f64).collect(),
    }
}

/// A least-squares line through points, and how much of their variance it explains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinearFit {
    pub slope: f64,
    pub intercept: f64,
    pub r2: f64,
}

pub fn linear_fit(points: &[(f64, f64)]) -> LinearFit {
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxx: f64 = points.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let syy: f64 = points.iter().map(|(_, y)| (y - my).powi(2)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let r2 = if sxx > 0.0 && syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    LinearFit {
        slope,
        intercept: my - slope * mx,
        r2,
    }
}

/// The curve's value at `x`, linearly interpolated (clamped to its ends).
pub fn value_at(points: &[(f64, f64)], x: f64) -> Option<f64> {
    let first = points.first()?;
    if x <= first.0 {
        return Some(first.1);
    }
    for w in points.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        if x <= x1 {
            return Some(y0 + (y1 - y0) * (x - x0) / (x1 - x0).max(f64::MIN_POSITIVE));
        }
    }
    points.last().map(|p| p.1)
}

/// The generator of one figure's noise level (`step`), or of its setup (`None`).
fn generator(seed: u64, figure: u64, step: Option<usize>) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((figure << 32) | step.map_or(0xffff_ffff, |s| s as u64));
    rng
}

fn uniform_points(rng: &mut ChaCha8Rng, n: usize, side: f64) -> Vec<Vec3> {
    (0..n)
        .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * side)
        .collect()
}

fn normal(sigma: f64) -> Normal<f64> {
    Normal::new(0.0, sigma.max(0.0)).expect("a finite, non-negative sigma")
}

fn distances(anchors: &[Vec3], target: &Vec3) -> Vec<f64> {
    anchors.iter().map(|a| (a - target).norm()).collect()
}

/// Runs `trial` `trials` times at every noise level of `levels` (in parallel, one generator per
/// level): each level's results, in order; `progress` ticks once per level.
fn trials_per_level<T: Send>(
    (seed, figure): (u64, u64),
    levels: &[f64],
    trials: usize,
    progress: &(dyn Fn() + Sync),
    trial: impl Fn(&mut ChaCha8Rng, f64) -> Result<T, EvalError> + Sync,
) -> Result<Vec<(f64, Vec<T>)>, EvalError> {
    levels
        .par_iter()
        .enumerate()
        .map(|(step, &sigma)| {
            let mut rng = generator(seed, figure, Some(step));
            let results = (0..trials)
                .map(|_| trial(&mut rng, sigma))
                .collect::<Result<Vec<T>, EvalError>>()?;
            progress();
            Ok((sigma, results))
        })
        .collect()
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len().max(1) as f64
}

fn percent(found: &[bool]) -> f64 {
    100.0 * found.iter().filter(|&&f| f).count() as f64 / found.len().max(1) as f64
}

/// Anchors drawn once in the cube, the target at its centre, and their exact distances.
struct Scene {
    anchors: Vec<Vec3>,
    target: Vec3,
    exact: Vec<f64>,
}

impl Scene {
    fn new(config: &StudyConfig, figure: u64, anchors: usize) -> Self {
        let anchors = uniform_points(
            &mut generator(config.seed, figure, None),
            anchors,
            config.cube,
        );
        let target = Vec3::repeat(config.cube / 2.0);
        let exact = distances(&anchors, &target);
        Self {
            anchors,
            target,
            exact,
        }
    }

    /// The exact distances, each with independent N(0, sigma^2) noise.
    fn noisy_distances(&self, rng: &mut ChaCha8Rng, sigma: f64) -> Vec<f64> {
        let noise = normal(sigma);
        self.exact.iter().map(|d| d + noise.sample(rng)).collect()
    }
}

/// Fig 3.4: per distance-noise sigma, the mean distance from the target of the least-squares
/// position over `trials` noisy distance sets (`fig3_4_anchors` anchors drawn once).
pub fn localisation_error(
    config: &StudyConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<(f64, f64)>, EvalError> {
    let scene = Scene::new(config, 1, config.fig3_4_anchors);
    let levels = trials_per_level(
        (config.seed, 1),
        &sigmas(config.steps, config.sigma_max),
        config.trials,
        progress,
        |rng, sigma| {
            let noisy = scene.noisy_distances(rng, sigma);
            let estimate = least_squares(&scene.anchors, &noisy, &SolverOptions::default())?;
            Ok((estimate.position - scene.target).norm())
        },
    )?;
    Ok(levels.iter().map(|(s, e)| (*s, mean(e))).collect())
}

/// Figs 3.5 and 3.6: per distance-noise sigma and per `k` of `ks`, the percentage of trials in
/// which a sphere intersection within `threshold` of the target is among the `k` lowest-cost
/// local minima Newton-Raphson reaches from `starts` random starts (`fig3_5_anchors` anchors
/// drawn once). One curve per `k`, from the same trials.
pub fn true_position_in_top(
    config: &StudyConfig,
    ks: &[usize],
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<Vec<(f64, f64)>>, EvalError> {
    let scene = Scene::new(config, 2, config.fig3_5_anchors);
    // Each trial gives the rank of the best minimum near the target (`None`: none is).
    let levels = trials_per_level(
        (config.seed, 2),
        &sigmas(config.steps, config.sigma_max),
        config.trials,
        progress,
        |rng, sigma| {
            let noisy = scene.noisy_distances(rng, sigma);
            let starts = uniform_points(rng, config.starts, config.cube);
            let minima =
                sphere_intersections(&scene.anchors, &noisy, &starts, &SolverOptions::default())?;
            Ok(minima
                .iter()
                .position(|m| (m.position - scene.target).norm() <= config.threshold))
        },
    )?;
    Ok(ks
        .iter()
        .map(|&k| {
            levels
                .iter()
                .map(|(s, ranks)| {
                    let found: Vec<bool> = ranks.iter().map(|r| r.is_some_and(|r| r < k)).collect();
                    (*s, percent(&found))
                })
                .collect()
        })
        .collect())
}

/// The real-anchor variant: a body's joints as anchors and the object's centre as the target.
/// Per joint error sigma (metres, the RMS 3D displacement: sigma / sqrt 3 per axis), the mean
/// distance from the target of the least-squares position found from the misplaced joints and
/// the true distances.
pub fn joint_error(
    config: &StudyConfig,
    joints: &[Vec3],
    object_centre: &Vec3,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<(f64, f64)>, EvalError> {
    let exact = distances(joints, object_centre);
    let levels = trials_per_level(
        (config.seed, 3),
        &sigmas(config.steps, config.joint_sigma_max_m),
        config.trials,
        progress,
        |rng, sigma| {
            let noise = normal(sigma / 3f64.sqrt());
            let moved: Vec<Vec3> = joints
                .iter()
                .map(|j| j + Vec3::from_fn(|_, _| noise.sample(rng)))
                .collect();
            let estimate = least_squares(&moved, &exact, &SolverOptions::default())?;
            Ok((estimate.position - object_centre).norm())
        },
    )?;
    Ok(levels.iter().map(|(s, e)| (*s, mean(e))).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> StudyConfig {
        StudyConfig {
            steps: 6,
            trials: 8,
            starts: 6,
            ..StudyConfig::default()
        }
    }

    #[test]
    fn sigmas_span_zero_to_the_maximum() {
        assert_eq!(sigmas(5, 2.0), vec![0.0, 0.5, 1.0, 1.5, 2.0]);
        assert_eq!(sigmas(1, 2.0), vec![0.0]);
        assert!(sigmas(0, 2.0).is_empty());
    }

    #[test]
    fn a_line_fits_itself_and_interpolates() {
        let line: Vec<(f64, f64)> = (0..5).map(|i| (i as f64, 2.0 * i as f64 + 1.0)).collect();
        let fit = linear_fit(&line);
        assert!((fit.slope - 2.0).abs() < 1e-12 && (fit.intercept - 1.0).abs() < 1e-12);
        assert!((fit.r2 - 1.0).abs() < 1e-12);
        // Noisy points explain less.
        let noisy = [(0.0, 0.0), (1.0, 2.0), (2.0, 1.0), (3.0, 3.0)];
        let f = linear_fit(&noisy);
        assert!(f.r2 > 0.0 && f.r2 < 1.0, "{f:?}");
        assert_eq!(value_at(&line, 2.5), Some(6.0));
        assert_eq!(value_at(&line, -1.0), Some(1.0));
        assert_eq!(value_at(&line, 9.0), Some(9.0));
        assert_eq!(value_at(&[], 1.0), None);
    }

    #[test]
    fn exact_distances_locate_the_target_and_noise_moves_it() {
        let config = small();
        let curve = localisation_error(&config, &|| {}).unwrap();
        assert_eq!(curve.len(), 6);
        assert!(curve[0].1 < 1e-9, "{curve:?}");
        assert!(curve[5].1 > curve[1].1 && curve[1].1 > 0.0, "{curve:?}");
        let top = true_position_in_top(&config, &[1, 3, 10], &|| {}).unwrap();
        assert_eq!(top[1][0], (0.0, 100.0));
        // A larger top can only hold the true position more often.
        for ((one, three), ten) in top[0].iter().zip(&top[1]).zip(&top[2]) {
            assert!(one.1 <= three.1 && three.1 <= ten.1);
        }
        // At a sigma of 1 (100 thresholds) the best minimum is never within 0.01.
        assert!(top[2][5].1 < 10.0, "{top:?}");
    }

    #[test]
    fn the_same_seed_gives_the_same_numbers_on_any_thread_count() {
        let config = small();
        let run = || {
            (
                localisation_error(&config, &|| {}).unwrap(),
                true_position_in_top(&config, &[3], &|| {}).unwrap(),
            )
        };
        let many = run();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(run);
        assert_eq!(many, one);
        let other = localisation_error(
            &StudyConfig {
                seed: 1,
                ..config.clone()
            },
            &|| {},
        )
        .unwrap();
        assert_ne!(other, many.0);
    }

    #[test]
    fn joint_error_is_zero_without_noise_and_grows_with_it() {
        // A body-sized spread of joints and a target within reach.
        let mut rng = generator(5, 9, None);
        let joints: Vec<Vec3> = uniform_points(&mut rng, 24, 1.0)
            .into_iter()
            .map(|p| p - Vec3::repeat(0.5))
            .collect();
        let centre = Vec3::new(0.1, 0.3, 0.4);
        let curve = joint_error(&small(), &joints, &centre, &|| {}).unwrap();
        assert!(curve[0].1 < 1e-9, "{curve:?}");
        assert!((curve[5].0 - 0.10).abs() < 1e-12);
        assert!(curve[5].1 > curve[1].1 && curve[1].1 > 0.0, "{curve:?}");
    }
}
