//! A trajectory scored against the ground truth, frame by frame and as a whole, on the object's
//! template simplified to the thesis's 1500 vertices.

use h2oca_data::Trajectory;
use h2oca_data::motion_stats::percentile;
use h2oca_data::template::Template;
use h2oca_data::view::Track;
use h2oca_geometry::{RigidTransform, Vec3};
use serde::{Deserialize, Serialize};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::joint_procrustes::joint_errors_cm;
use crate::metrics;
use crate::rhobin::{self, FrameVertices, HumanMeshes};
use crate::simplify::simplify_to;

/// Vertices the template is simplified to (thesis §4.2).
pub const VERTEX_BUDGET: usize = 1500;
/// The largest threshold of the AUCs, in metres (BOP's and YCB-Video's 10 cm).
pub const AUC_MAX_M: f64 = 0.1;
/// The largest threshold of the wide ADD AUC, in metres (thesis Table A.2: 0 to 0.5 m).
pub const AUC_WIDE_MAX_M: f64 = 0.5;
/// The long Procrustes window of thesis Table 4.3, in seconds.
pub const PROCRUSTES_WINDOW_S: f64 = 10.0;
/// BEHAVE's frame rate (the 30 fps release).
pub const FPS: f64 = 30.0;

/// The errors of one frame (metres, degrees).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameErrors {
    pub add: f64,
    pub add_s: f64,
    pub chamfer: f64,
    pub centre: f64,
    pub v2v: f64,
    pub translation: f64,
    pub rotation_deg: f64,
}

/// A trajectory's scores over the frames that count (the predicted ones). The keys are those of
/// `h2oca metrics --json`; AUCs in percent, `cd_cm` as thesis eq. 4.2, the original's variants
/// beside them.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Scores {
    pub frames: usize,
    pub add_auc: f64,
    pub adds_auc: f64,
    /// ADD's and ADD-S's AUCs over 0-50 cm (thesis Table A.2's caption).
    pub add_auc_50cm: f64,
    pub adds_auc_50cm: f64,
    pub add_mean_m: f64,
    pub adds_mean_m: f64,
    pub cd_cm: f64,
    pub ec_m: f64,
    pub v2v_m: f64,
    pub trans_err_cm: f64,
    pub rot_err_deg: f64,
    /// The original's VOC-style AUCs.
    pub add_auc_voc: f64,
    pub adds_auc_voc: f64,
    /// The original's Chamfer distance (half of eq. 4.2), in cm.
    pub cd_original_cm: f64,
    /// The drift: mean ADD (m) over the frames within a quarter second of 1 s, 3 s and 10 s
    /// after the first predicted frame (NaN where the video is shorter; averages over videos
    /// skip those).
    pub add_1s_m: f64,
    pub add_3s_m: f64,
    pub add_10s_m: f64,
    /// RHOBIN's object vertex error, in mm (see [`crate::rhobin`]); NaN where the human's
    /// vertices were not given.
    pub rhobin_v2v_mm: f64,
    /// RHOBIN's acceleration error of the object's translation, in mm per frame squared.
    pub rhobin_acc_mm: f64,
    /// Thesis Table 4.3: the human's and the object's Chamfer distances (cm) after one
    /// similarity fitted on both per frame (w = 1) and per 10 s (see
    /// [`crate::joint_procrustes`]); NaN where the human's vertices were not given.
    pub joint_w1_human_cm: f64,
    pub joint_w1_object_cm: f64,
    pub joint_w10s_human_cm: f64,
    pub joint_w10s_object_cm: f64,
}

/// The times after the first predicted frame that [`Scores`]'s drift is read at, seconds.
pub const DRIFT_AT_S: [f64; 3] = [1.0, 3.0, 10.0];
/// Metrics averaged over videos (all but `frames`).
const AVERAGED: usize = 23;
/// The last of them, whose averages skip the videos that have no value (the drift, and the
/// errors that need the human's vertices).
const WHERE_GIVEN: usize = DRIFT_AT_S.len() + 5;

impl Scores {
    /// The metrics by name, in the order of the per-video table's columns.
    pub fn columns(&self) -> [(&'static str, f64); AVERAGED + 1] {
        [
            ("frames", self.frames as f64),
            ("adds_auc", self.adds_auc),
            ("add_auc", self.add_auc),
            ("add_auc_50cm", self.add_auc_50cm),
            ("adds_auc_50cm", self.adds_auc_50cm),
            ("cd_cm", self.cd_cm),
            ("add_mean_m", self.add_mean_m),
            ("adds_mean_m", self.adds_mean_m),
            ("ec_m", self.ec_m),
            ("v2v_m", self.v2v_m),
            ("trans_err_cm", self.trans_err_cm),
            ("rot_err_deg", self.rot_err_deg),
            ("add_auc_voc", self.add_auc_voc),
            ("adds_auc_voc", self.adds_auc_voc),
            ("cd_original_cm", self.cd_original_cm),
            ("add_1s_m", self.add_1s_m),
            ("add_3s_m", self.add_3s_m),
            ("add_10s_m", self.add_10s_m),
            ("rhobin_acc_mm", self.rhobin_acc_mm),
            ("rhobin_v2v_mm", self.rhobin_v2v_mm),
            ("joint_w1_human_cm", self.joint_w1_human_cm),
            ("joint_w1_object_cm", self.joint_w1_object_cm),
            ("joint_w10s_human_cm", self.joint_w10s_human_cm),
            ("joint_w10s_object_cm", self.joint_w10s_object_cm),
        ]
    }

    /// The mean of each metric over `scores` (`frames` summed), summed in the order given;
    /// the drift's over the videos long enough to have it.
    pub fn mean<'a>(scores: impl IntoIterator<Item = &'a Scores>) -> Scores {
        let mut n = [0usize; AVERAGED];
        let mut total = Scores::default();
        for s in scores {
            total.frames += s.frames;
            for (k, (sum, value)) in total
                .averaged_mut()
                .into_iter()
                .zip(s.averaged())
                .enumerate()
            {
                if k < AVERAGED - WHERE_GIVEN || value.is_finite() {
                    *sum += value;
                    n[k] += 1;
                }
            }
        }
        for (sum, n) in total.averaged_mut().into_iter().zip(n) {
            *sum = if n == 0 { f64::NAN } else { *sum / n as f64 };
        }
        total
    }

    /// The 95 % bootstrap interval of the mean of each metric over `scores` (one per video),
    /// resampling whole clusters: `cluster[i]` names video `i`'s cluster (its recording, whose
    /// cameras see one motion and so are not independent samples); distinct clusters give the
    /// plain bootstrap over videos. The interval is the 2.5th and 97.5th percentiles of the means
    /// of [`BOOTSTRAP_RESAMPLES`] resamples of the clusters with replacement, from a fixed seed,
    /// as `(low, high)` (`frames` is the total in both). It is NaN for a metric with a value that
    /// is not finite, and for every metric when there are fewer than two clusters (no spread to
    /// resample). With few clusters the percentile interval covers less than 95 %.
    pub fn ci95<C: Eq>(scores: &[Scores], cluster: &[C]) -> (Scores, Scores) {
        assert_eq!(scores.len(), cluster.len(), "one cluster per score");
        let mut groups: Vec<Vec<&Scores>> = Vec::new();
        let mut names: Vec<&C> = Vec::new();
        for (s, c) in scores.iter().zip(cluster) {
            match names.iter().position(|n| *n == c) {
                Some(k) => groups[k].push(s),
                None => {
                    names.push(c);
                    groups.push(vec![s]);
                }
            }
        }
        let n = groups.len();
        let total = Scores::mean(scores);
        let (mut low, mut high) = (total.clone(), total);
        if n < 2 {
            for v in low.averaged_mut().into_iter().chain(high.averaged_mut()) {
                *v = f64::NAN;
            }
            return (low, high);
        }
        let finite: Vec<bool> = (0..AVERAGED)
            .map(|k| scores.iter().all(|s| s.averaged()[k].is_finite()))
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
        let means: Vec<[f64; AVERAGED]> = (0..BOOTSTRAP_RESAMPLES)
            .map(|_| {
                let picked: Vec<&Scores> = (0..n)
                    .flat_map(|_| groups[rng.random_range(0..n)].iter().copied())
                    .collect();
                Scores::mean(picked).averaged()
            })
            .collect();
        for k in 0..AVERAGED {
            let mut values: Vec<f64> = means.iter().map(|m| m[k]).collect();
            values.sort_by(f64::total_cmp);
            let q = |q| {
                if finite[k] {
                    percentile(&values, q)
                } else {
                    f64::NAN
                }
            };
            *low.averaged_mut()[k] = q(0.025);
            *high.averaged_mut()[k] = q(0.975);
        }
        (low, high)
    }

    /// The metrics that are averaged over videos (all but `frames`).
    fn averaged(&self) -> [f64; AVERAGED] {
        self.clone().averaged_mut().map(|v| *v)
    }

    fn averaged_mut(&mut self) -> [&mut f64; AVERAGED] {
        [
            &mut self.add_auc,
            &mut self.add_auc_50cm,
            &mut self.adds_auc_50cm,
            &mut self.adds_auc,
            &mut self.add_mean_m,
            &mut self.adds_mean_m,
            &mut self.cd_cm,
            &mut self.ec_m,
            &mut self.v2v_m,
            &mut self.trans_err_cm,
            &mut self.rot_err_deg,
            &mut self.add_auc_voc,
            &mut self.adds_auc_voc,
            &mut self.cd_original_cm,
            &mut self.rhobin_acc_mm,
            &mut self.add_1s_m,
            &mut self.add_3s_m,
            &mut self.add_10s_m,
            &mut self.rhobin_v2v_mm,
            &mut self.joint_w1_human_cm,
            &mut self.joint_w1_object_cm,
            &mut self.joint_w10s_human_cm,
            &mut self.joint_w10s_object_cm,
        ]
    }
}

/// Resamples of a bootstrap interval.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;
const BOOTSTRAP_SEED: u64 = 0x5eed;

/// An object's poses per frame: rotation vectors and translations.
#[derive(Debug, Clone, Copy)]
pub struct Poses<'a> {
    pub rotation: &'a [Vec3],
    pub translation: &'a [Vec3],
}

impl Poses<'_> {
    /// Frame `t`'s pose.
    fn at(&self, t: usize) -> RigidTransform {
        RigidTransform::from_axis_angle(&self.rotation[t], &self.translation[t])
    }
}

/// Scores `predicted` against `truth` on the template `points` (centred, simplified), over the
/// frames where `counted` is true; `fps` sets the long Procrustes window; `human`, the human's
/// vertices every [`rhobin::STRIDE`] frames, RHOBIN's vertex error (on those that count). Also returns each frame's
/// errors (`None` for frames that do not count).
pub fn score(
    points: &[Vec3],
    truth: Poses<'_>,
    predicted: Poses<'_>,
    counted: &[bool],
    fps: f64,
    human: Option<&HumanMeshes>,
) -> (Scores, Vec<Option<FrameErrors>>) {
    let n = counted.len();
    let mut per_frame = vec![None; n];
    let template = metrics::TemplateDistances::new(points);
    for t in (0..n).filter(|&t| counted[t]) {
        let (truth_pose, predicted_pose) = (truth.at(t), predicted.at(t));
        let g = metrics::posed_by(points, &truth_pose);
        let p = metrics::posed_by(points, &predicted_pose);
        let (add_s, chamfer) = template.add_s_and_chamfer(&predicted_pose, &truth_pose);
        per_frame[t] = Some(FrameErrors {
            add: metrics::add(&p, &g),
            add_s,
            chamfer,
            centre: metrics::centre_error(&p, &g),
            v2v: metrics::v2v(&p, &g),
            translation: metrics::translation_error(
                &predicted.translation[t],
                &truth.translation[t],
            ),
            rotation_deg: metrics::rotation_error_deg(&predicted.rotation[t], &truth.rotation[t]),
        });
    }
    let errors: Vec<FrameErrors> = per_frame.iter().flatten().copied().collect();
    let column = |f: fn(&FrameErrors) -> f64| -> Vec<f64> { errors.iter().map(f).collect() };
    let (add, add_s) = (column(|e| e.add), column(|e| e.add_s));
    // The drift: ADD around fixed times after the first predicted frame.
    let first = counted.iter().position(|&c| c);
    let drift = |after_s: f64| {
        let Some(first) = first else { return f64::NAN };
        let centre = first as f64 + after_s * fps;
        let near: Vec<f64> = per_frame
            .iter()
            .enumerate()
            .filter(|(t, _)| (*t as f64 - centre).abs() <= 0.25 * fps)
            .filter_map(|(_, e)| e.map(|e| e.add))
            .collect();
        mean(&near)
    };
    let [add_1s_m, add_3s_m, add_10s_m] = DRIFT_AT_S.map(drift);
    let with_human = human.map(|h| human_scores(points, h, truth, predicted, counted, fps));
    let [
        rhobin_v2v_mm,
        joint_w1_human_cm,
        joint_w1_object_cm,
        joint_w10s_human_cm,
        joint_w10s_object_cm,
    ] = with_human.unwrap_or([f64::NAN; 5]);
    let scores = Scores {
        frames: errors.len(),
        add_auc: metrics::auc(&add, AUC_MAX_M),
        add_auc_50cm: metrics::auc(&add, AUC_WIDE_MAX_M),
        adds_auc: metrics::auc(&add_s, AUC_MAX_M),
        adds_auc_50cm: metrics::auc(&add_s, AUC_WIDE_MAX_M),
        add_mean_m: mean(&add),
        adds_mean_m: mean(&add_s),
        cd_cm: 100.0 * mean(&column(|e| e.chamfer)),
        ec_m: mean(&column(|e| e.centre)),
        v2v_m: mean(&column(|e| e.v2v)),
        trans_err_cm: 100.0 * mean(&column(|e| e.translation)),
        rot_err_deg: mean(&column(|e| e.rotation_deg)),
        add_auc_voc: metrics::auc_voc(&add, AUC_MAX_M),
        adds_auc_voc: metrics::auc_voc(&add_s, AUC_MAX_M),
        cd_original_cm: 50.0 * mean(&column(|e| e.chamfer)),
        add_1s_m,
        add_3s_m,
        add_10s_m,
        rhobin_v2v_mm,
        rhobin_acc_mm: rhobin::acceleration_error_mm(
            predicted.translation,
            truth.translation,
            counted,
        ),
        joint_w1_human_cm,
        joint_w1_object_cm,
        joint_w10s_human_cm,
        joint_w10s_object_cm,
    };
    (scores, per_frame)
}

/// The mean of `v`; NaN when it is empty.
fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// The errors that need the human's vertices, on the frames of `human` that count: RHOBIN's
/// object v2v (mm), then Table 4.3's human and object errors per frame and per 10 s (cm), each
/// a mean over those frames (NaN when none counts or an alignment fails).
fn human_scores(
    points: &[Vec3],
    human: &HumanMeshes,
    truth: Poses<'_>,
    predicted: Poses<'_>,
    counted: &[bool],
    fps: f64,
) -> [f64; 5] {
    let object = |t: usize, poses: &Poses<'_>| {
        metrics::posed(points, &poses.rotation[t], &poses.translation[t])
    };
    let scored: Vec<usize> = (0..human.frames.len())
        .filter(|&k| counted.get(human.frames[k]) == Some(&true))
        .collect();
    let objects: Vec<(Vec<Vec3>, Vec<Vec3>)> = scored
        .iter()
        .map(|&k| {
            (
                object(human.frames[k], &predicted),
                object(human.frames[k], &truth),
            )
        })
        .collect();
    let frames: Vec<FrameVertices> = scored
        .iter()
        .zip(&objects)
        .map(|(&k, (op, ot))| FrameVertices {
            frame: human.frames[k],
            human_predicted: &human.predicted[k],
            human_truth: &human.truth[k],
            object_predicted: op,
            object_truth: ot,
        })
        .collect();
    let v2v = rhobin::object_v2v_mm(&frames).map_or(f64::NAN, |e| mean(&e));
    let joint = |window: usize| {
        joint_errors_cm(&frames, window).map_or([f64::NAN; 2], |e| {
            let human: Vec<f64> = e.iter().map(|e| e.human_cm).collect();
            let object: Vec<f64> = e.iter().map(|e| e.object_cm).collect();
            [mean(&human), mean(&object)]
        })
    };
    let long_window = (PROCRUSTES_WINDOW_S * fps).round().max(1.0) as usize;
    let ([w1_human, w1_object], [w10_human, w10_object]) = (joint(1), joint(long_window));
    [v2v, w1_human, w1_object, w10_human, w10_object]
}

/// The template's points the metrics are computed on: centred by its vertex mean and
/// simplified to [`VERTEX_BUDGET`] vertices.
pub fn scoring_points(template: &Template) -> Vec<Vec3> {
    simplify_to(&template.centred(), &template.mesh.faces, VERTEX_BUDGET).0
}

/// Scores `trajectory`'s predicted frames against `track`'s ground truth on `points` (at
/// BEHAVE's frame rate), with `human` for RHOBIN's vertex error (see [`score`]), as a whole
/// and frame by frame (`None` for the frames that do not count).
pub fn score_trajectory(
    points: &[Vec3],
    track: &Track,
    trajectory: &Trajectory,
    human: Option<&HumanMeshes>,
) -> (Scores, Vec<Option<FrameErrors>>) {
    with_poses(track, trajectory, |truth, predicted, counted| {
        score(points, truth, predicted, counted, FPS, human)
    })
}

/// `f` of `track`'s true poses, `trajectory`'s and the frames it predicted.
fn with_poses<R>(
    track: &Track,
    trajectory: &Trajectory,
    f: impl FnOnce(Poses<'_>, Poses<'_>, &[bool]) -> R,
) -> R {
    let (true_r, true_t) = (track.object_axis_angles(), track.object_translations());
    f(
        Poses {
            rotation: &true_r,
            translation: &true_t,
        },
        Poses {
            rotation: &trajectory.rotation,
            translation: &trajectory.translation,
        },
        &trajectory.predicted,
    )
}

/// [`score`]'s ADD AUC alone, without the nearest-point queries of the other metrics: what
/// choosing among networks reads.
pub fn add_auc(points: &[Vec3], truth: Poses<'_>, predicted: Poses<'_>, counted: &[bool]) -> f64 {
    let add: Vec<f64> = (0..counted.len())
        .filter(|&t| counted[t])
        .map(|t| {
            metrics::add(
                &metrics::posed_by(points, &predicted.at(t)),
                &metrics::posed_by(points, &truth.at(t)),
            )
        })
        .collect();
    metrics::auc(&add, AUC_MAX_M)
}

/// [`add_auc`] of `trajectory`'s predicted frames against `track`'s ground truth.
pub fn trajectory_add_auc(points: &[Vec3], track: &Track, trajectory: &Trajectory) -> f64 {
    with_poses(track, trajectory, |truth, predicted, counted| {
        add_auc(points, truth, predicted, counted)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_add_auc_alone_is_the_scores_add_auc() {
        let points: Vec<Vec3> = (0..30)
            .map(|i| {
                let a = i as f64 * 0.7;
                Vec3::new(0.3 * a.cos(), 0.1 * a.sin(), 0.05 * (i % 5) as f64)
            })
            .collect();
        let n = 40;
        let truth_r: Vec<Vec3> = (0..n)
            .map(|i| Vec3::new(0.0, 0.05 * i as f64, 0.1))
            .collect();
        let truth_t: Vec<Vec3> = (0..n)
            .map(|i| Vec3::new(0.01 * i as f64, 0.0, 2.0))
            .collect();
        // Drifting away, in rotation and in translation, so that the curve is not flat.
        let pred_r: Vec<Vec3> = truth_r
            .iter()
            .enumerate()
            .map(|(i, r)| r + Vec3::new(0.004 * i as f64, 0.0, 0.0))
            .collect();
        let pred_t: Vec<Vec3> = truth_t
            .iter()
            .enumerate()
            .map(|(i, t)| t + Vec3::new(0.0, 0.003 * i as f64, 0.0))
            .collect();
        let counted: Vec<bool> = (0..n).map(|i| i >= 8 && i != 20).collect();
        let (truth, predicted) = (
            Poses {
                rotation: &truth_r,
                translation: &truth_t,
            },
            Poses {
                rotation: &pred_r,
                translation: &pred_t,
            },
        );
        let whole = score(&points, truth, predicted, &counted, 30.0, None).0;
        let alone = add_auc(&points, truth, predicted, &counted);
        assert!(
            whole.add_auc > 5.0 && whole.add_auc < 95.0,
            "{}",
            whole.add_auc
        );
        assert_eq!(alone, whole.add_auc);
    }

    #[test]
    fn a_constant_shift_scores_exactly() {
        let points = vec![
            Vec3::new(0.1, 0.0, 0.0),
            Vec3::new(-0.1, 0.0, 0.0),
            Vec3::new(0.0, 0.1, 0.0),
            Vec3::new(0.0, -0.1, 0.05),
        ];
        let n = 5;
        let r = vec![Vec3::new(0.0, 0.2, 0.0); n];
        let t: Vec<Vec3> = (0..n)
            .map(|i| Vec3::new(0.0, 0.0, 1.0 + i as f64 * 0.01))
            .collect();
        let shifted: Vec<Vec3> = t.iter().map(|x| x + Vec3::new(0.03, 0.04, 0.0)).collect();
        // The first frame is given, not predicted: it does not count.
        let counted = [false, true, true, true, true];
        let (s, per_frame) = score(
            &points,
            Poses {
                rotation: &r,
                translation: &t,
            },
            Poses {
                rotation: &r,
                translation: &shifted,
            },
            &counted,
            30.0,
            None,
        );
        assert_eq!(s.frames, 4);
        assert!(per_frame[0].is_none());
        assert!((s.add_mean_m - 0.05).abs() < 1e-12);
        assert!((s.trans_err_cm - 5.0).abs() < 1e-9);
        assert!((s.ec_m - 0.05).abs() < 1e-12);
        assert!((s.v2v_m - 0.05).abs() < 1e-12);
        assert!((s.add_auc - 50.0).abs() < 1e-9);
        // 5 cm of 50: nine tenths of the wide curve's area.
        assert!((s.add_auc_50cm - 90.0).abs() < 1e-9);
        assert!(s.rot_err_deg.abs() < 1e-9);
        // No human, no Table 4.3 errors.
        assert!(s.joint_w1_object_cm.is_nan() && s.joint_w10s_human_cm.is_nan());
        assert!((s.cd_original_cm * 2.0 - s.cd_cm).abs() < 1e-12);
        // A shift keeps its speed: no acceleration error. No human, no RHOBIN vertex error.
        assert!(s.rhobin_acc_mm.abs() < 1e-9);
        assert!(s.rhobin_v2v_mm.is_nan());
        // With the human right where it is, the joint alignment keeps most of the shift (its
        // 40 points hold it; the object's 4 pull it part of the way).
        let body: Vec<Vec3> = (0..40)
            .map(|i| Vec3::new((i % 5) as f64 * 0.1, (i / 5) as f64 * 0.2, 1.0))
            .collect();
        let human = HumanMeshes::new(n, |_, _| Ok::<_, ()>(body.clone())).unwrap();
        let with_human = |predicted: &[Vec3]| {
            score(
                &points,
                Poses {
                    rotation: &r,
                    translation: &t,
                },
                Poses {
                    rotation: &r,
                    translation: predicted,
                },
                &[true; 5],
                30.0,
                Some(&human),
            )
            .0
        };
        // Frame 0 alone is scored (every 10th frame).
        let v2v = with_human(&shifted).rhobin_v2v_mm;
        assert!(v2v > 30.0 && v2v < 50.0, "{v2v}");
        assert!(with_human(&t).rhobin_v2v_mm < 1e-9);
        // Table 4.3's: a pure shift of the object alone is not forgiven when the human holds
        // the alignment, and the truth scores nothing.
        let shifted_scores = with_human(&shifted);
        assert!(
            shifted_scores.joint_w1_object_cm > 1.0,
            "{shifted_scores:?}"
        );
        assert!(shifted_scores.joint_w10s_object_cm > 1.0);
        let exact = with_human(&t);
        assert!(exact.joint_w1_object_cm < 1e-9 && exact.joint_w10s_human_cm < 1e-9);
    }

    fn with_add_auc(v: f64) -> Scores {
        Scores {
            frames: 10,
            add_auc: v,
            ..Scores::default()
        }
    }

    #[test]
    fn the_bootstrap_interval_holds_the_mean_and_narrows_with_more_videos() {
        let few: Vec<Scores> = [10.0, 20.0, 30.0, 40.0].map(with_add_auc).to_vec();
        let videos = |n: usize| (0..n).collect::<Vec<_>>();
        let (lo, hi) = Scores::ci95(&few, &videos(4));
        let mean = Scores::mean(&few).add_auc;
        assert!(lo.add_auc < mean && mean < hi.add_auc, "{lo:?} {hi:?}");
        assert!(lo.add_auc >= 10.0 && hi.add_auc <= 40.0);
        assert_eq!((lo.frames, hi.frames), (40, 40));
        // The same values sixteen times over: the interval of the mean shrinks (about 4x).
        let many: Vec<Scores> = (0..64)
            .map(|i| with_add_auc(10.0 * (1 + i % 4) as f64))
            .collect();
        let (lo2, hi2) = Scores::ci95(&many, &videos(64));
        assert!(hi2.add_auc - lo2.add_auc < 0.4 * (hi.add_auc - lo.add_auc));
        // Seeded: the same videos give the same interval; one video gives a point.
        assert_eq!(Scores::ci95(&few, &videos(4)), (lo.clone(), hi.clone()));
        // One recording has no spread to resample; a value that is not finite spoils its metric.
        let (a, b) = Scores::ci95(&few[..2], &["a", "a"]);
        assert!(a.add_auc.is_nan() && b.add_auc.is_nan());
        assert!(Scores::ci95(&[], &videos(0)).0.add_auc.is_nan());
        let mut spoilt = few.clone();
        spoilt[1].cd_cm = f64::NAN;
        let (a, b) = Scores::ci95(&spoilt, &videos(4));
        assert!(a.cd_cm.is_nan() && b.cd_cm.is_nan());
        assert_eq!((a.add_auc, b.add_auc), (lo.add_auc, hi.add_auc));
        // Two sequences seen by four cameras each, which agree: resampled as two sequences the
        // interval is wider than that of eight independent videos, and the same as that of the
        // two sequences seen once.
        let eight: Vec<Scores> = [10.0, 10.0, 10.0, 10.0, 40.0, 40.0, 40.0, 40.0]
            .map(with_add_auc)
            .to_vec();
        let (clo, chi) = Scores::ci95(&eight, &["a", "a", "a", "a", "b", "b", "b", "b"]);
        let (ilo, ihi) = Scores::ci95(&eight, &videos(8));
        assert!(chi.add_auc - clo.add_auc > ihi.add_auc - ilo.add_auc);
        let pairs: Vec<Scores> = [10.0, 10.0, 40.0, 40.0].map(with_add_auc).to_vec();
        let (plo, phi) = Scores::ci95(&pairs, &["a", "a", "b", "b"]);
        let (slo, shi) = Scores::ci95(&pairs[1..3], &["a", "b"]);
        assert_eq!((plo.add_auc, phi.add_auc), (slo.add_auc, shi.add_auc));
    }
}
