//! Baselines, scored the same way as the network: the same given frames, the same predicted
//! frames, and the same resets (a `next-N` chain starts again from the ground truth of the frame
//! before it).
//! - `hold`: the last known pose, held.
//! - `constant-velocity`: the last known frame-to-frame motion (translation and rotation),
//!   repeated.
//! - `rigid-attachment`: the object moves rigidly with the body joint nearest to it at the last
//!   known frame (its rotation and position, from forward kinematics of the camera-frame
//!   parameters).

use std::fmt;
use std::str::FromStr;

use h2oca_body::BodyModel;
use h2oca_body::skeleton::{SMPLH_TO_SMPL, pose_for_model};
use h2oca_data::view::Track;
use h2oca_geometry::{RigidTransform, rotation};

use crate::{Mode, Trajectory};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Baseline {
    Hold,
    ConstantVelocity,
    RigidAttachment,
}

impl Baseline {
    pub const ALL: [Baseline; 3] = [Self::Hold, Self::ConstantVelocity, Self::RigidAttachment];

    pub fn name(self) -> &'static str {
        match self {
            Self::Hold => "hold",
            Self::ConstantVelocity => "constant-velocity",
            Self::RigidAttachment => "rigid-attachment",
        }
    }
}

impl fmt::Display for Baseline {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Baseline {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|b| b.name()).collect();
                format!(
                    "unknown baseline `{s}`: expected one of {}",
                    names.join(", ")
                )
            })
    }
}

/// For every frame of `track`, the first frame of the chain it is predicted in (`None` for the
/// given frames): the frames the tracker predicts, chained as it chains them. A segment of `L`
/// frames predicts frames `visible..L` (its last window gives the last `masked - 1`).
pub fn chain_starts(
    track: &Track,
    visible: usize,
    masked: usize,
    mode: Mode,
) -> Vec<Option<usize>> {
    let mut out = vec![None; track.len()];
    let width = visible + masked;
    for seg in &track.segments {
        if seg.len() < width {
            continue;
        }
        let last_target = seg.len() - width + visible;
        for k in visible..seg.len() {
            let target = k.min(last_target) - visible;
            let first = match mode {
                Mode::Next(n) => target / n * n,
                Mode::Recursive => 0,
            };
            out[seg.start + k] = Some(seg.start + visible + first);
        }
    }
    out
}

/// Camera-frame joint frames of every frame (the 24 SMPL joints).
fn joint_frames(
    track: &Track,
    body: &BodyModel,
) -> Result<Vec<Vec<RigidTransform>>, h2oca_body::BodyError> {
    let map: Option<[usize; 24]> = (body.num_joints() == 52).then_some(SMPLH_TO_SMPL);
    let mut shaped: Option<h2oca_body::Shaped> = None;
    let mut out = Vec::with_capacity(track.len());
    for t in 0..track.len() {
        if shaped
            .as_ref()
            .is_none_or(|s| s.betas != track.betas[t][..])
        {
            shaped = Some(body.shape(&track.betas[t])?);
        }
        let pose = pose_for_model(&track.pose[t], body.num_joints())?;
        let frames =
            body.joint_frames(shaped.as_ref().expect("just set"), &pose, &track.trans[t])?;
        out.push((0..24).map(|j| frames[map.map_or(j, |m| m[j])]).collect());
    }
    Ok(out)
}

/// The baseline's trajectory of `track` in `mode`, `visible` frames given per segment and
/// `masked` per window (the network's window), `body` for the rigid attachment.
pub fn track(
    baseline: Baseline,
    track: &Track,
    mode: Mode,
    visible: usize,
    masked: usize,
    body: &BodyModel,
) -> Result<Trajectory, h2oca_body::BodyError> {
    let truth = &track.object_pose;
    let starts = chain_starts(track, visible, masked, mode);
    let frames = match baseline {
        Baseline::RigidAttachment => Some(joint_frames(track, body)?),
        _ => None,
    };
    let mut poses = truth.clone();
    for (t, start) in starts.iter().enumerate() {
        let Some(f0) = *start else { continue };
        let known = &truth[f0 - 1];
        poses[t] = match baseline {
            Baseline::Hold => *known,
            Baseline::ConstantVelocity => {
                // One frame's motion, `known = step * before`, applied (t - f0 + 1) times.
                let step = known.compose(&truth[f0 - 2].inverse());
                let k = (t + 1 - f0) as f64;
                // The centre moves on the line, the rotation on the same axis at the same rate.
                let velocity = known.translation - truth[f0 - 2].translation;
                RigidTransform {
                    rotation: rotation::exp(&(rotation::log(&step.rotation) * k)) * known.rotation,
                    translation: known.translation + velocity * k,
                }
            }
            Baseline::RigidAttachment => {
                let frames = frames.as_ref().expect("computed for this baseline");
                let nearest = (0..24)
                    .min_by(|&a, &b| {
                        let d =
                            |j: usize| (frames[f0 - 1][j].translation - known.translation).norm();
                        d(a).total_cmp(&d(b))
                    })
                    .expect("24 joints");
                let motion = frames[t][nearest].compose(&frames[f0 - 1][nearest].inverse());
                motion.compose(known)
            }
        };
    }
    Ok(Trajectory {
        sequence: track.sequence.clone(),
        camera: track.camera,
        frame_times: track.frame_times.clone(),
        rotation: poses.iter().map(RigidTransform::axis_angle).collect(),
        translation: poses.iter().map(|p| p.translation).collect(),
        predicted: starts.iter().map(Option::is_some).collect(),
    })
}
