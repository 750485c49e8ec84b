//! The tracking metrics of the RHOBIN challenge on BEHAVE (CVPR 2024 and 2025 workshops, the
//! official `challenges/cvprw24/evaluate_tracking.py`), so that our numbers line up with the
//! BEHAVE tracking literature:
//! - object v2v: every 10th frame is scored; the frames are cut into windows of 300 from the
//!   first; in each window one similarity (scale, rotation, translation) is fitted on the
//!   human's and the object's vertices of all its scored frames together, and each scored frame
//!   gives the mean distance of its aligned object vertices to the truth, in millimetres;
//! - acceleration error: the second difference of the object's translation, its distance to the
//!   truth's per frame, in millimetres per frame squared (no alignment, every frame).
//!
//! Here the trackers predict only the object: the human is the one they were given (the truth
//! for clean input, the avatar regressor's for regressor input), the object's points are the
//! scoring template's (1500 vertices), and only predicted frames count. Like every other
//! column these are means per video (RHOBIN pools the frames of all videos for the vertex
//! error: the same for videos of one length).

use h2oca_geometry::procrustes::{Similarity, align_window};
use h2oca_geometry::{GeometryError, Vec3};

use crate::metrics;

/// Every how many frames the vertex error is scored.
pub const STRIDE: usize = 10;
/// Frames per alignment window.
pub const WINDOW: usize = 300;

/// The vertices of one scored frame: the human's (as the tracker was given it, and the truth)
/// and the object's (predicted and true).
#[derive(Debug, Clone, Copy)]
pub struct FrameVertices<'a> {
    pub frame: usize,
    pub human_predicted: &'a [Vec3],
    pub human_truth: &'a [Vec3],
    pub object_predicted: &'a [Vec3],
    pub object_truth: &'a [Vec3],
}

/// The human's vertices at every [`STRIDE`]th frame of a video (`frames`): as the tracker was
/// given it, and the truth.
#[derive(Debug, Clone, Default)]
pub struct HumanMeshes {
    pub frames: Vec<usize>,
    pub predicted: Vec<Vec<Vec3>>,
    pub truth: Vec<Vec<Vec3>>,
}

impl HumanMeshes {
    /// The human's vertices at every [`STRIDE`]th of `frames` frames, `pose(t, which)` posing
    /// frame `t` as given (`which` false) or true.
    pub fn new<E>(
        frames: usize,
        mut pose: impl FnMut(usize, bool) -> Result<Vec<Vec3>, E>,
    ) -> Result<Self, E> {
        let mut meshes = Self::default();
        for t in (0..frames).step_by(STRIDE) {
            meshes.frames.push(t);
            meshes.predicted.push(pose(t, false)?);
            meshes.truth.push(pose(t, true)?);
        }
        Ok(meshes)
    }
}

/// Calls `score` on each frame (in `frames`' order, which must be by frame) with the
/// similarity of its window of `window` frames, fitted on the human's and the object's
/// vertices of all the window's frames together.
pub fn for_each_aligned(
    frames: &[FrameVertices<'_>],
    window: usize,
    mut score: impl FnMut(&FrameVertices<'_>, &Similarity),
) -> Result<(), GeometryError> {
    let window = window.max(1);
    for group in frames.chunk_by(|a, b| a.frame / window == b.frame / window) {
        let pairs: Vec<(&[Vec3], &[Vec3])> = group
            .iter()
            .flat_map(|f| {
                [
                    (f.human_predicted, f.human_truth),
                    (f.object_predicted, f.object_truth),
                ]
            })
            .collect();
        let similarity = align_window(&pairs, true)?;
        for f in group {
            score(f, &similarity);
        }
    }
    Ok(())
}

/// The object's vertex error of each frame (in `frames`' order, which must be by frame), in
/// millimetres, after the window's joint similarity.
pub fn object_v2v_mm(frames: &[FrameVertices<'_>]) -> Result<Vec<f64>, GeometryError> {
    let mut out = Vec::with_capacity(frames.len());
    for_each_aligned(frames, WINDOW, |f, similarity| {
        let aligned: Vec<Vec3> = f
            .object_predicted
            .iter()
            .map(|x| similarity.apply(x))
            .collect();
        out.push(1000.0 * metrics::v2v(&aligned, f.object_truth));
    })?;
    Ok(out)
}

/// The mean acceleration error of the object's translation over the frames that count (each
/// the middle of a second difference), in millimetres per frame squared; NaN where none does.
pub fn acceleration_error_mm(predicted: &[Vec3], truth: &[Vec3], counted: &[bool]) -> f64 {
    let second = |x: &[Vec3], t: usize| x[t - 1] - 2.0 * x[t] + x[t + 1];
    let errors: Vec<f64> = (1..counted.len().saturating_sub(1))
        .filter(|&t| counted[t])
        .map(|t| 1000.0 * (second(truth, t) - second(predicted, t)).norm())
        .collect();
    if errors.is_empty() {
        f64::NAN
    } else {
        errors.iter().sum::<f64>() / errors.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use h2oca_geometry::Mat3;

    fn cloud(offset: f64) -> Vec<Vec3> {
        (0..8)
            .map(|i| {
                Vec3::new(
                    i as f64 * 0.1 + offset,
                    (i % 3) as f64 * 0.2,
                    (i % 2) as f64,
                )
            })
            .collect()
    }

    #[test]
    fn a_scene_moved_as_a_whole_scores_nothing_and_an_object_moved_alone_does() {
        let human = cloud(0.0);
        let object = cloud(2.0);
        // The whole prediction turned, scaled and shifted: one similarity removes it.
        let turn = Mat3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let moved = |p: &[Vec3]| -> Vec<Vec3> {
            p.iter()
                .map(|x| 1.5 * (turn * x) + Vec3::new(1.0, 2.0, 3.0))
                .collect()
        };
        let (human_moved, object_moved) = (moved(&human), moved(&object));
        let frame = |t, object_predicted| FrameVertices {
            frame: t,
            human_predicted: &human_moved,
            human_truth: &human,
            object_predicted,
            object_truth: &object,
        };
        let errors = object_v2v_mm(&[frame(0, &object_moved), frame(10, &object_moved)]).unwrap();
        assert!(errors.iter().all(|e| *e < 1e-9), "{errors:?}");
        // The object 5 cm off in one frame of a window of many, the human right: the
        // alignment, held by the human, keeps nearly all of it.
        let shifted: Vec<Vec3> = object_moved
            .iter()
            .map(|x| x + 1.5 * (turn * Vec3::new(0.05, 0.0, 0.0)))
            .collect();
        let frames: Vec<FrameVertices> = (0..10)
            .map(|k| frame(10 * k, if k == 3 { &shifted } else { &object_moved }))
            .collect();
        let errors = object_v2v_mm(&frames).unwrap();
        assert!(errors[3] > 40.0 && errors[3] < 50.0, "{errors:?}");
    }

    #[test]
    fn every_tenth_frame_is_posed_and_windows_are_300_frames_from_the_first() {
        let meshes = HumanMeshes::new(620, |t, truth| {
            Ok::<_, ()>(vec![Vec3::new(t as f64, f64::from(u8::from(truth)), 0.0)])
        })
        .unwrap();
        assert_eq!(meshes.frames.len(), 62);
        assert_eq!(meshes.frames[..3], [0, 10, 20]);
        assert_eq!(meshes.truth[2][0], Vec3::new(20.0, 1.0, 0.0));
        // Frames 0-290 share a window, 300 starts the next: a shift in the second window
        // alone is not aligned away by the first's fit.
        let (still, off) = (cloud(0.0), cloud(0.5));
        let frames: Vec<FrameVertices> = [0, 290, 300]
            .iter()
            .map(|&t| FrameVertices {
                frame: t,
                human_predicted: &still,
                human_truth: &still,
                object_predicted: if t == 300 { &off } else { &still },
                object_truth: &still,
            })
            .collect();
        let errors = object_v2v_mm(&frames).unwrap();
        assert!(errors[0] < 1e-9 && errors[1] < 1e-9, "{errors:?}");
        // Alone in its window, the shifted frame is half aligned (human still, object off).
        assert!(errors[2] > 100.0, "{errors:?}");
    }

    #[test]
    fn acceleration_is_the_second_difference_in_mm_per_frame_squared() {
        // Truth at rest; the prediction accelerates by 1 mm per frame squared along x.
        let n = 6;
        let truth = vec![Vec3::zeros(); n];
        let predicted: Vec<Vec3> = (0..n)
            .map(|t| Vec3::new(0.0005 * (t * t) as f64, 0.0, 0.0))
            .collect();
        let counted = vec![true; n];
        assert!((acceleration_error_mm(&predicted, &truth, &counted) - 1.0).abs() < 1e-12);
        // A constant velocity has no acceleration error.
        let gliding: Vec<Vec3> = (0..n)
            .map(|t| Vec3::new(0.01 * t as f64, 0.0, 0.0))
            .collect();
        assert!(acceleration_error_mm(&gliding, &truth, &counted) < 1e-12);
        assert!(acceleration_error_mm(&gliding, &truth, &[false; 6]).is_nan());
    }
}
