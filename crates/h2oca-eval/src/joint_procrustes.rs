//! Thesis Table 4.3's errors, CHORE's and VisTracker's protocol: the human's and the object's
//! vertices of a window of frames are aligned to the truth by one similarity fitted on all of
//! them together, then each frame scores the Chamfer distance (thesis eq. 4.2, in cm) of the
//! aligned human to the true one and of the aligned object to the true one. A window of one
//! frame (`w = 1`) forgives any error the human and the object share; a window of 10 s forgives
//! only what stays put for 10 s, so that the object's drift relative to the scene shows.
//!
//! The frames are those RHOBIN scores (every [`crate::rhobin::STRIDE`]th), cut into windows
//! from the first as RHOBIN cuts them (the papers slide theirs). The human's Chamfer distance is
//! taken on every [`HUMAN_STRIDE`]th vertex: about as many points as the object's template has.

use h2oca_geometry::{GeometryError, Vec3};

use crate::metrics;
use crate::rhobin::{FrameVertices, for_each_aligned};

/// Every how many of the human's vertices its Chamfer distance is taken on (SMPL's 6890 give
/// 1378, near the object's 1500).
pub const HUMAN_STRIDE: usize = 5;

/// One frame's errors after its window's alignment, in cm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointErrors {
    pub human_cm: f64,
    pub object_cm: f64,
}

/// The errors of each frame (in `frames`' order, which must be by frame) after the joint
/// similarity of its window of `window` frames.
pub fn joint_errors_cm(
    frames: &[FrameVertices<'_>],
    window: usize,
) -> Result<Vec<JointErrors>, GeometryError> {
    let mut out = Vec::with_capacity(frames.len());
    for_each_aligned(frames, window, |f, similarity| {
        let aligned = |points: &[Vec3], stride: usize| -> Vec<Vec3> {
            points
                .iter()
                .step_by(stride)
                .map(|x| similarity.apply(x))
                .collect()
        };
        let human_truth: Vec<Vec3> = f
            .human_truth
            .iter()
            .step_by(HUMAN_STRIDE)
            .copied()
            .collect();
        out.push(JointErrors {
            human_cm: 100.0
                * metrics::chamfer(&aligned(f.human_predicted, HUMAN_STRIDE), &human_truth),
            object_cm: 100.0 * metrics::chamfer(&aligned(f.object_predicted, 1), f.object_truth),
        });
    })?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(n: usize, offset: Vec3) -> Vec<Vec3> {
        (0..n)
            .map(|i| {
                Vec3::new(
                    (i % 7) as f64 * 0.1,
                    (i % 3) as f64 * 0.2,
                    (i % 5) as f64 * 0.15,
                ) + offset
            })
            .collect()
    }

    fn frame<'a>(
        frame: usize,
        human: (&'a [Vec3], &'a [Vec3]),
        object: (&'a [Vec3], &'a [Vec3]),
    ) -> FrameVertices<'a> {
        FrameVertices {
            frame,
            human_predicted: human.0,
            human_truth: human.1,
            object_predicted: object.0,
            object_truth: object.1,
        }
    }

    #[test]
    fn a_shared_shift_is_forgiven_and_an_object_drifting_alone_is_not() {
        let human = cloud(60, Vec3::zeros());
        let object = cloud(20, Vec3::new(1.0, 0.0, 0.0));
        let shift = Vec3::new(0.0, 0.1, 0.0);
        let moved = |p: &[Vec3]| -> Vec<Vec3> { p.iter().map(|x| x + shift).collect() };
        // The whole scene shifted: one similarity removes it, per frame and per window.
        let (h, o) = (moved(&human), moved(&object));
        let frames = [
            frame(0, (&h, &human), (&o, &object)),
            frame(10, (&h, &human), (&o, &object)),
        ];
        for window in [1, 300] {
            for e in joint_errors_cm(&frames, window).unwrap() {
                assert!(e.human_cm < 1e-9 && e.object_cm < 1e-9, "{e:?}");
            }
        }
        // The object alone shifted in one frame of two: the joint alignment, held by the
        // human's 60 points, cannot remove it; it leaves the human nearly where it was.
        let frames = [
            frame(0, (&human, &human), (&object, &object)),
            frame(10, (&human, &human), (&o, &object)),
        ];
        let errors = joint_errors_cm(&frames, 300).unwrap();
        assert!(errors[0].object_cm < errors[1].object_cm);
        assert!(errors[1].object_cm > 5.0, "{errors:?}");
        assert!(errors[1].human_cm < errors[1].object_cm, "{errors:?}");
        // Windows of one frame fit each frame apart: the untouched frame scores nothing.
        let single = joint_errors_cm(&frames, 1).unwrap();
        assert!(single[0].object_cm < 1e-9 && single[0].human_cm < 1e-9);
        assert!(single[1].object_cm > 1.0);
    }
}
