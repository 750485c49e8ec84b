//! A sequence seen from one camera (reference `behave-format.md` §4.3).
//!
//! Points and object poses move by the world-to-camera transform `p_k = A p_w + b`. SMPL
//! parameters need more care: the root rotation turns the body about the rest pelvis
//! `J0(beta)`, not about `trans`, so moving a body by `(A, b)` gives
//! `R_root' = A R_root` and `trans' = A (J0 + trans) + b - J0`.

use std::borrow::Cow;
use std::ops::Range;

use h2oca_body::BodyModel;
use h2oca_body::skeleton::{SMPLH_TO_SMPL, pose_for_model, smplh_pose_to_smpl};
use h2oca_geometry::rotation::{self, Quat};
use h2oca_geometry::{RigidTransform, Vec3};

use crate::calib::Camera;
use crate::coords::Motion;
use crate::sequence::{Gender, Sequence};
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
    /// The subject's, whose body model posed the joints.
    pub gender: Gender,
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

    /// The frames the rows are computed from.
    pub fn motion(&self) -> Motion<'_> {
        Motion {
            pose: &self.pose,
            joints: &self.joints,
            object: &self.object_pose,
            segments: &self.segments,
            labels: None,
        }
    }
}

/// Expresses `seq` in `camera`, with `body` for `J0` and the joints (an SMPL-H model takes
/// the 156-value poses as they are; a 24-joint model, such as the built-in one, their SMPL
/// selection).
pub fn view(seq: &Sequence, camera: &Camera, body: &BodyModel) -> Result<Track> {
    Ok(views(seq, std::slice::from_ref(camera), body)?.remove(0))
}

/// Where SMPL's 24 joints are among `body`'s: all of a 24-joint model's, SMPL-H's selection
/// of 52.
pub fn smpl_joints(body: &BodyModel) -> Result<[usize; JOINTS]> {
    match body.num_joints() {
        24 => Ok(std::array::from_fn(|k| k)),
        52 => Ok(SMPLH_TO_SMPL),
        n => Err(DataError::dataset(
            &body.source,
            format!("a body model of {n} joints cannot give SMPL's 24 (expected 24 or 52)"),
        )),
    }
}

/// A sequence posed once in the world, from which each camera's [`Track`] is a rigid move
/// (forward kinematics of the camera-frame parameters gives the same joints: the `J0`
/// correction makes the two agree exactly).
pub struct WorldMotion<'a> {
    seq: &'a Sequence,
    /// The 72-value poses, root in the world.
    pose72: Vec<[f64; 72]>,
    /// The root's and the object's rotations as quaternions: a camera's are one product away.
    roots: Vec<Quat>,
    object_rotations: Vec<Quat>,
    /// The rest pelvis of each frame's shape.
    j0: Vec<Vec3>,
    /// SMPL's joints, frame after frame.
    joints: Vec<Vec3>,
    object: Vec<RigidTransform>,
    /// The gate's labels when `object` is a tracker's path ([`WorldMotion::rollout`]).
    labels: Option<Vec<crate::anchors::Anchor>>,
}

impl<'a> WorldMotion<'a> {
    /// Poses every frame of `seq` with `body` (an SMPL-H model takes the 156-value poses as
    /// they are; a 24-joint model, such as the built-in one, their SMPL selection).
    pub fn new(seq: &'a Sequence, body: &BodyModel) -> Result<Self> {
        let joints_24 = smpl_joints(body)?;
        let n = seq.len();
        // Built in place, frame by frame (no zeroed array first, no copy after).
        let pose72: Vec<[f64; 72]> = match seq.pose_width {
            72 => (0..n)
                .map(|t| seq.pose(t).try_into().expect("72 values a frame"))
                .collect(),
            156 => (0..n)
                .map(|t| smplh_pose_to_smpl(seq.pose(t)).expect("156 values a frame"))
                .collect(),
            w => {
                return Err(DataError::dataset(
                    &seq.dir,
                    format!("poses of {w} values (expected 72 or 156)"),
                ));
            }
        };
        // A 24-joint model takes the SMPL selection just made; others convert the stored
        // poses.
        let model_poses: Cow<'_, [f64]> = if body.num_joints() == 24 {
            Cow::Borrowed(pose72.as_flattened())
        } else {
            let mut converted = Vec::with_capacity(n * 3 * body.num_joints());
            for t in 0..n {
                converted.extend_from_slice(&pose_for_model(seq.pose(t), body.num_joints())?);
            }
            Cow::Owned(converted)
        };
        // Frames are posed together in runs of one shape (a whole sequence in BEHAVE).
        let width = 3 * body.num_joints();
        let mut posed = Vec::with_capacity(n * body.num_joints());
        let mut j0 = Vec::with_capacity(n);
        let mut start = 0;
        while start < n {
            let betas = &seq.betas[start];
            let end = (start..n).find(|&t| seq.betas[t] != *betas).unwrap_or(n);
            let shaped = body.shape(betas)?;
            body.posed_joints_many(
                &shaped,
                &model_poses[start * width..end * width],
                &seq.trans[start..end],
                &mut posed,
            )?;
            j0.resize(end, shaped.joints[0]);
            start = end;
        }
        // A 24-joint model's joints are SMPL's, as posed; others' are picked.
        let joints = if body.num_joints() == JOINTS {
            posed
        } else {
            posed
                .chunks_exact(body.num_joints())
                .flat_map(|frame| joints_24.map(|k| frame[k]))
                .collect()
        };
        let roots = pose72
            .iter()
            .map(|p| rotation::axis_angle_to_quaternion(&Vec3::new(p[0], p[1], p[2])))
            .collect();
        let object_rotations: Vec<Quat> = seq
            .object_angles
            .iter()
            .map(rotation::axis_angle_to_quaternion)
            .collect();
        let object = object_rotations
            .iter()
            .zip(&seq.object_trans)
            .map(|(q, t)| RigidTransform::new(rotation::quaternion_to_matrix(q), *t))
            .collect();
        Ok(Self {
            seq,
            pose72,
            roots,
            object_rotations,
            j0,
            joints,
            object,
            labels: None,
        })
    }

    /// The same person with the object on another path (one pose per frame, in the world).
    pub fn with_object(&self, object: Vec<RigidTransform>) -> Self {
        assert_eq!(object.len(), self.object.len(), "a pose per frame");
        Self {
            seq: self.seq,
            pose72: self.pose72.clone(),
            roots: self.roots.clone(),
            object_rotations: object
                .iter()
                .map(|p| rotation::matrix_to_quaternion(&p.rotation))
                .collect(),
            j0: self.j0.clone(),
            joints: self.joints.clone(),
            object,
            labels: None,
        }
    }

    /// The same person with the object where a tracker put it (`object`, in the world), and
    /// the gate labels `labels` (those of the true path and the clean poses,
    /// `coords::labels`): a network trained on such copies learns to undo the mistakes its
    /// own decisions make.
    pub fn rollout(
        &self,
        object: Vec<RigidTransform>,
        labels: Vec<crate::anchors::Anchor>,
    ) -> Self {
        assert_eq!(labels.len(), object.len(), "a label per frame");
        Self {
            labels: Some(labels),
            ..self.with_object(object)
        }
    }

    /// The object's path as a tracker whose decisions all come `lag` frames late makes it
    /// (see [`crate::anchors::lagged`]).
    pub fn lagged(&self, lag: usize) -> Self {
        let motion = self.motion();
        let frames = motion.body_frames();
        let mut object = self.object.clone();
        for seg in motion.segments {
            let labels = crate::anchors::labels(&frames[seg.clone()], &self.object[seg.clone()]);
            object[seg.clone()].copy_from_slice(&crate::anchors::lagged(
                &frames[seg.clone()],
                &self.object[seg.clone()],
                &labels,
                lag,
            ));
        }
        self.with_object(object)
    }

    /// The frames in the world.
    pub fn motion(&self) -> Motion<'_> {
        Motion {
            pose: &self.pose72,
            joints: self.joints.as_chunks().0,
            object: &self.object,
            segments: &self.seq.segments,
            labels: self.labels.as_deref(),
        }
    }

    /// What differs between cameras: the change of frame from the world to `camera`, and the
    /// root and object rotation vectors in it (principal branch).
    pub fn camera_rotations(&self, camera: &Camera) -> (RigidTransform, Vec<Vec3>, Vec<Vec3>) {
        let camera_from_world = camera.world_from_camera.inverse();
        let a = rotation::matrix_to_quaternion(&camera_from_world.rotation);
        let roots = rotation::rotated_axis_angles(&a, &self.roots);
        let objects = rotation::rotated_axis_angles(&a, &self.object_rotations);
        (camera_from_world, roots, objects)
    }

    /// The sequence seen from `camera`.
    pub fn in_camera(&self, camera: &Camera) -> Track {
        let seq = self.seq;
        let (camera_from_world, roots, _) = self.camera_rotations(camera);
        let mut pose = self.pose72.clone();
        for (p, root) in pose.iter_mut().zip(&roots) {
            p[..3].copy_from_slice(root.as_slice());
        }
        let trans = seq
            .trans
            .iter()
            .zip(&self.j0)
            .map(|(trans, j0)| moved_translation(trans, j0, &camera_from_world))
            .collect();
        Track {
            sequence: seq.name.clone(),
            object: seq.object.clone(),
            gender: seq.gender,
            camera: camera.index,
            frame_times: seq.frame_times.clone(),
            segments: seq.segments.clone(),
            pose,
            trans,
            betas: seq.betas.clone(),
            joints: self
                .motion()
                .joints
                .iter()
                .map(|j| j.map(|p| camera_from_world.apply(&p)))
                .collect(),
            object_pose: self
                .object
                .iter()
                .map(|o| camera_from_world.compose(o))
                .collect(),
        }
    }
}

/// [`view`] for several cameras at once: the body is posed once per frame in the world.
pub fn views(seq: &Sequence, cameras: &[Camera], body: &BodyModel) -> Result<Vec<Track>> {
    let motion = WorldMotion::new(seq, body)?;
    Ok(cameras.iter().map(|c| motion.in_camera(c)).collect())
}
