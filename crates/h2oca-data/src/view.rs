//! A sequence seen from one camera (reference `behave-format.md` §4.3).
//!
//! Points and object poses move by the world-to-camera transform `p_k = A p_w + b`. SMPL
//! parameters need more care: the root rotation turns the body about the rest pelvis
//! `J0(beta)`, not about `trans`, so moving a body by `(A, b)` gives
//! `R_root' = A R_root` and `trans' = A (J0 + trans) + b - J0`.

use std::ops::Range;

use h2oca_body::BodyModel;
use h2oca_body::skeleton::{SMPLH_TO_SMPL, pose_for_model, smplh_pose_to_smpl};
use h2oca_geometry::{RigidTransform, Vec3, rotation};

use crate::calib::Camera;
use crate::sequence::Sequence;
use crate::{DataError, Result};

pub const JOINTS: usize = 24;

/// A body's root and translation moved by a rigid change of frame `frame_from_world`
/// (`J0` is the rest pelvis of the body's shape).
pub fn move_human(
    root: &Vec3,
    trans: &Vec3,
    j0: &Vec3,
    frame_from_world: &RigidTransform,
) -> (Vec3, Vec3) {
    let r = frame_from_world.rotation * rotation::exp(root);
    let t = frame_from_world.apply(&(j0 + trans)) - j0;
    (rotation::log(&r), t)
}

/// One sequence seen from one camera: what the model and the tracker consume.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub sequence: String,
    pub object: String,
    pub camera: usize,
    pub frame_times: Vec<String>,
    /// Runs of frames without a gap (windows stay inside one).
    pub segments: Vec<Range<usize>>,
    /// SMPL's 72-value pose per frame (SMPL-H poses selected down), root in the camera frame.
    pub pose: Vec<[f64; 72]>,
    /// SMPL translation in the camera frame (pelvis at `J0 + trans`).
    pub trans: Vec<Vec3>,
    pub betas: Vec<[f64; 10]>,
    /// SMPL's 24 joints in the camera frame, by forward kinematics of the camera-frame
    /// parameters.
    pub joints: Vec<[Vec3; JOINTS]>,
    /// The object's pose in the camera frame (template centred by its vertex mean).
    pub object_pose: Vec<RigidTransform>,
}

impl Track {
    pub fn len(&self) -> usize {
        self.frame_times.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frame_times.is_empty()
    }

    /// The object's rotation vectors (principal branch) and translations.
    pub fn object_axis_angles(&self) -> Vec<Vec3> {
        self.object_pose
            .iter()
            .map(RigidTransform::axis_angle)
            .collect()
    }

    pub fn object_translations(&self) -> Vec<Vec3> {
        self.object_pose.iter().map(|p| p.translation).collect()
    }
}

/// Expresses `seq` in `camera`, with `body` for `J0` and the joints (an SMPL-H model takes
/// the 156-value poses as they are; a 24-joint model, such as the built-in one, their SMPL
/// selection).
pub fn view(seq: &Sequence, camera: &Camera, body: &BodyModel) -> Result<Track> {
    let joints_24 = match body.num_joints() {
        24 => None,
        52 => Some(SMPLH_TO_SMPL),
        n => {
            return Err(DataError::dataset(
                &body.source,
                format!("a body model of {n} joints cannot give SMPL's 24 (expected 24 or 52)"),
            ));
        }
    };
    let camera_from_world = camera.world_from_camera.inverse();
    let n = seq.len();
    let mut track = Track {
        sequence: seq.name.clone(),
        object: seq.object.clone(),
        camera: camera.index,
        frame_times: seq.frame_times.clone(),
        segments: seq.segments.clone(),
        pose: Vec::with_capacity(n),
        trans: Vec::with_capacity(n),
        betas: seq.betas.clone(),
        joints: Vec::with_capacity(n),
        object_pose: Vec::with_capacity(n),
    };
    let mut shaped = None;
    let mut pose_buf = Vec::new();
    for t in 0..n {
        let betas = &seq.betas[t];
        if shaped
            .as_ref()
            .is_none_or(|s: &h2oca_body::Shaped| s.betas != betas[..])
        {
            shaped = Some(body.shape(betas)?);
        }
        let shaped = shaped.as_ref().expect("just set");
        let j0 = shaped.joints[0];

        let stored = seq.pose(t);
        let root = Vec3::new(stored[0], stored[1], stored[2]);
        let (root_k, trans_k) = move_human(&root, &seq.trans[t], &j0, &camera_from_world);
        pose_buf.clear();
        pose_buf.extend_from_slice(stored);
        pose_buf[..3].copy_from_slice(root_k.as_slice());

        let model_pose = pose_for_model(&pose_buf, body.num_joints())?;
        let all = body.posed_joints(shaped, &model_pose, &trans_k)?;
        let mut joints = [Vec3::zeros(); JOINTS];
        for (k, slot) in joints.iter_mut().enumerate() {
            *slot = all[joints_24.map_or(k, |map| map[k])];
        }
        let pose72 = if pose_buf.len() == 156 {
            smplh_pose_to_smpl(&pose_buf)?
        } else {
            pose_buf.clone()
        };
        track.pose.push(pose72.try_into().expect("72 values"));
        track.trans.push(trans_k);
        track.joints.push(joints);
        let object_world =
            RigidTransform::from_axis_angle(&seq.object_angles[t], &seq.object_trans[t]);
        track
            .object_pose
            .push(camera_from_world.compose(&object_world));
    }
    Ok(track)
}
