//! A sequence seen from one camera (reference `behave-format.md` §4.3).
//!
//! Points and object poses move by the world-to-camera transform `p_k = A p_w + b`. SMPL
//! parameters need more care: the root rotation turns the body about the rest pelvis
//! `J0(beta)`, not about `trans`, so moving a body by `(A, b)` gives
//! `R_root' = A R_root` and `trans' = A (J0 + trans) + b - J0`.

use std::ops::Range;

use h2oca_body::BodyModel;
use h2oca_body::skeleton::{SMPLH_TO_SMPL, pose_for_model, smplh_pose_to_smpl};
use h2oca_geometry::{Mat3, RigidTransform, Vec3, rotation};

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
    (
        rotation::log(&r),
        moved_translation(trans, j0, frame_from_world),
    )
}

/// The SMPL translation part of [`move_human`].
fn moved_translation(trans: &Vec3, j0: &Vec3, frame_from_world: &RigidTransform) -> Vec3 {
    frame_from_world.apply(&(j0 + trans)) - j0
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
    Ok(views(seq, std::slice::from_ref(camera), body)?.remove(0))
}

/// The body of one frame in the world: what every camera's view is made from.
struct WorldFrame {
    root: Mat3,
    j0: Vec3,
    joints: [Vec3; JOINTS],
    object: RigidTransform,
}

/// A sequence posed once in the world, from which each camera's [`Track`] is a rigid move
/// (forward kinematics of the camera-frame parameters gives the same joints: the `J0`
/// correction makes the two agree exactly).
pub struct WorldMotion<'a> {
    seq: &'a Sequence,
    frames: Vec<WorldFrame>,
    pose72: Vec<[f64; 72]>,
}

impl<'a> WorldMotion<'a> {
    /// Poses every frame of `seq` with `body` (an SMPL-H model takes the 156-value poses as
    /// they are; a 24-joint model, such as the built-in one, their SMPL selection).
    pub fn new(seq: &'a Sequence, body: &BodyModel) -> Result<Self> {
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
        let n = seq.len();
        let mut frames = Vec::with_capacity(n);
        let mut pose72 = Vec::with_capacity(n);
        let mut shaped: Option<h2oca_body::Shaped> = None;
        for t in 0..n {
            let betas = &seq.betas[t];
            if shaped.as_ref().is_none_or(|s| s.betas != betas[..]) {
                shaped = Some(body.shape(betas)?);
            }
            let shaped = shaped.as_ref().expect("just set");
            let stored = seq.pose(t);
            let p: [f64; 72] = if stored.len() == 156 {
                smplh_pose_to_smpl(stored)?.try_into().expect("72 values")
            } else {
                stored
                    .try_into()
                    .map_err(|_| DataError::dataset(&seq.dir, "poses must have 72 or 156 values"))?
            };
            // A 24-joint model takes the SMPL selection just made; others convert the stored
            // pose.
            let model_pose = if body.num_joints() == 24 {
                &p[..]
            } else {
                &pose_for_model(stored, body.num_joints())?
            };
            let all = body.posed_joints(shaped, model_pose, &seq.trans[t])?;
            frames.push(WorldFrame {
                root: rotation::exp(&Vec3::new(stored[0], stored[1], stored[2])),
                j0: shaped.joints[0],
                joints: std::array::from_fn(|k| all[joints_24.map_or(k, |map| map[k])]),
                object: RigidTransform::from_axis_angle(
                    &seq.object_angles[t],
                    &seq.object_trans[t],
                ),
            });
            pose72.push(p);
        }
        Ok(Self {
            seq,
            frames,
            pose72,
        })
    }

    /// The sequence seen from `camera`.
    pub fn in_camera(&self, camera: &Camera) -> Track {
        let seq = self.seq;
        let n = self.frames.len();
        let camera_from_world = camera.world_from_camera.inverse();
        let a = camera_from_world.rotation;
        let mut track = Track {
            sequence: seq.name.clone(),
            object: seq.object.clone(),
            camera: camera.index,
            frame_times: seq.frame_times.clone(),
            segments: seq.segments.clone(),
            pose: self.pose72.clone(),
            trans: Vec::with_capacity(n),
            betas: seq.betas.clone(),
            joints: Vec::with_capacity(n),
            object_pose: Vec::with_capacity(n),
        };
        for ((w, pose), trans) in self.frames.iter().zip(&mut track.pose).zip(&seq.trans) {
            // As `move_human`, with the root rotation already a matrix.
            let root = rotation::log(&(a * w.root));
            pose[..3].copy_from_slice(root.as_slice());
            track
                .trans
                .push(moved_translation(trans, &w.j0, &camera_from_world));
            track
                .joints
                .push(w.joints.map(|p| camera_from_world.apply(&p)));
            track.object_pose.push(camera_from_world.compose(&w.object));
        }
        track
    }
}

/// [`view`] for several cameras at once: the body is posed once per frame in the world.
pub fn views(seq: &Sequence, cameras: &[Camera], body: &BodyModel) -> Result<Vec<Track>> {
    let motion = WorldMotion::new(seq, body)?;
    Ok(cameras.iter().map(|c| motion.in_camera(c)).collect())
}
