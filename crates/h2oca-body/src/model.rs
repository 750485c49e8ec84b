//! The SMPL-family forward model.

use std::borrow::Cow;

use h2oca_geometry::RigidTransform;
use h2oca_geometry::lanes::{self, vectorised};
use h2oca_geometry::rotation::{self, Mat3, Vec3};
use nalgebra::{DMatrix, DVector};

use crate::BodyError;
use crate::skeleton::pose_for_model;

/// At most this many shape coefficients are used, as BEHAVE's fits do.
pub const MAX_BETAS: usize = 10;

/// A body model: a rest mesh, its linear shape and pose blend shapes, a joint regressor, a
/// kinematic tree and skinning weights.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyModel {
    /// Where the model came from (`builtin` or a file path), for messages.
    pub source: String,
    pub joint_names: Vec<String>,
    /// Parent of each joint; parents come before their children, the root has `None`.
    pub parents: Vec<Option<usize>>,
    pub v_template: Vec<Vec3>,
    /// `(3V, B)`, row `3v + axis`, `B <= 10`.
    pub shapedirs: DMatrix<f64>,
    /// `(3V, 9(J-1))`, row `3v + axis`; `None` when the model has no pose blend shapes.
    pub posedirs: Option<DMatrix<f64>>,
    /// Sparse rows of the `(J, V)` regressor: `(vertex, weight)` pairs.
    pub j_regressor: Vec<Vec<(usize, f64)>>,
    /// Sparse rows of the `(V, J)` skinning weights: `(joint, weight)` pairs.
    pub weights: Vec<Vec<(usize, f64)>>,
    pub faces: Vec<[u32; 3]>,
}

/// The rest-pose body of one shape.
#[derive(Debug, Clone, PartialEq)]
pub struct Shaped {
    pub betas: Vec<f64>,
    pub vertices: Vec<Vec3>,
    /// Rest joints `J(beta)`; `joints[0]` is the `J0` of BEHAVE's pelvis convention.
    pub joints: Vec<Vec3>,
}

/// A posed body: vertices and joints in the model's world, `trans` included.
#[derive(Debug, Clone, PartialEq)]
pub struct Posed {
    pub vertices: Vec<Vec3>,
    pub joints: Vec<Vec3>,
    /// The world transform `G_j` of each joint's frame (rest-relative, `trans` included):
    /// a point attached rigidly to joint `j` at rest position `p` moves to
    /// `G_j (p - J_j)`.
    pub transforms: Vec<RigidTransform>,
}

impl BodyModel {
    pub fn num_joints(&self) -> usize {
        self.parents.len()
    }

    pub fn num_vertices(&self) -> usize {
        self.v_template.len()
    }

    pub fn num_betas(&self) -> usize {
        self.shapedirs.ncols()
    }

    /// The rest body of shape `betas` (at most [`MAX_BETAS`]; missing ones are zero, and
    /// any beyond the model's own count must be zero).
    pub fn shape(&self, betas: &[f64]) -> Result<Shaped, BodyError> {
        if betas.len() > MAX_BETAS.max(self.num_betas()) {
            return Err(BodyError::Length {
                what: "betas",
                expected: format!("at most {MAX_BETAS}"),
                got: betas.len(),
            });
        }
        if betas.iter().any(|b| !b.is_finite()) {
            return Err(BodyError::NonFinite { what: "betas" });
        }
        let used = self.num_betas().min(betas.len());
        if betas[used..].iter().any(|&b| b != 0.0) {
            return Err(BodyError::Length {
                what: "betas (non-zero coefficients)",
                expected: format!("at most {} for {}", self.num_betas(), self.source),
                got: betas.len(),
            });
        }
        let mut coefficients = DVector::zeros(self.num_betas());
        coefficients
            .rows_mut(0, used)
            .copy_from_slice(&betas[..used]);
        let offsets = &self.shapedirs * coefficients;
        let vertices: Vec<Vec3> = self
            .v_template
            .iter()
            .enumerate()
            .map(|(v, p)| p + offsets.fixed_rows::<3>(3 * v))
            .collect();
        let joints = self.regress_joints(&vertices);
        Ok(Shaped {
            betas: betas.to_vec(),
            vertices,
            joints,
        })
    }

    /// `J = J_regressor . vertices`.
    pub fn regress_joints(&self, vertices: &[Vec3]) -> Vec<Vec3> {
        self.j_regressor
            .iter()
            .map(|row| row.iter().map(|&(v, w)| vertices[v] * w).sum())
            .collect()
    }

    /// The poses of `frames` frames in this model's layout, all finite: `poses` holds the
    /// frames' poses one after another, each `3 J` values or, converted, the 72 or 156 of
    /// SMPL or SMPL-H ([`pose_for_model`]).
    fn frame_poses<'a>(
        &self,
        poses: &'a [f64],
        frames: usize,
    ) -> Result<Cow<'a, [f64]>, BodyError> {
        let n = self.num_joints();
        let poses = match frames {
            1 => pose_for_model(poses, n)?,
            _ if poses.len() == 3 * n * frames => Cow::Borrowed(poses),
            _ if frames > 0 && !poses.is_empty() && poses.len().is_multiple_of(frames) => {
                let mut own = Vec::with_capacity(3 * n * frames);
                for pose in poses.chunks_exact(poses.len() / frames) {
                    own.extend_from_slice(&pose_for_model(pose, n)?);
                }
                Cow::Owned(own)
            }
            _ => {
                return Err(BodyError::Length {
                    what: "poses",
                    expected: (3 * n * frames).to_string(),
                    got: poses.len(),
                });
            }
        };
        // Folded without an early exit, so that the check vectorises.
        if !poses.iter().fold(true, |ok, x| ok & x.is_finite()) {
            return Err(BodyError::NonFinite { what: "pose" });
        }
        Ok(poses)
    }

    /// Per-joint rotations of one frame's pose (as [`Self::frame_poses`] takes it).
    fn rotations(&self, pose: &[f64]) -> Result<Vec<Mat3>, BodyError> {
        Ok(local_rotations(&self.frame_poses(pose, 1)?))
    }

    /// Forward kinematics: the world transform of every joint frame, `G_0 = [R_0 | J_0 + trans]`,
    /// `G_j = G_parent [R_j | J_j - J_parent]`.
    fn kinematics(
        &self,
        rest_joints: &[Vec3],
        rotations: &[Mat3],
        trans: &Vec3,
    ) -> Vec<RigidTransform> {
        let mut frames: Vec<RigidTransform> = Vec::with_capacity(self.num_joints());
        for (j, parent) in self.parents.iter().enumerate() {
            let frame = match parent {
                None => RigidTransform::new(rotations[j], rest_joints[j] + trans),
                Some(p) => frames[*p].compose(&RigidTransform::new(
                    rotations[j],
                    rest_joints[j] - rest_joints[*p],
                )),
            };
            frames.push(frame);
        }
        frames
    }

    /// The world frame `G_j` of every joint (no skinning): position and orientation. `pose` is
    /// one frame's, as [`Self::posed_joints_many`] takes it.
    pub fn joint_frames(
        &self,
        shaped: &Shaped,
        pose: &[f64],
        trans: &Vec3,
    ) -> Result<Vec<RigidTransform>, BodyError> {
        let rotations = self.rotations(pose)?;
        Ok(self.kinematics(&shaped.joints, &rotations, trans))
    }

    /// The posed joints of one frame: [`Self::posed_joints_many`] of that frame, by the scalar
    /// kinematics (faster for one frame than a block of lanes).
    pub fn posed_joints(
        &self,
        shaped: &Shaped,
        pose: &[f64],
        trans: &Vec3,
    ) -> Result<Vec<Vec3>, BodyError> {
        let mut joints = Vec::with_capacity(self.num_joints());
        self.posed_joints_by(
            Kinematics::Scalar,
            shaped,
            pose,
            std::slice::from_ref(trans),
            &mut joints,
        )?;
        Ok(joints)
    }

    /// The posed joints alone (no skinning) of frames of one shape, appended to `joints` (`J`
    /// a frame): `poses` holds each frame's pose one after another (`3 J` values in the
    /// model's layout, or 72 or 156 converted as [`pose_for_model`] does), `trans` one
    /// translation a frame. Frames are posed [`LANES`] at a time, one a vector lane.
    pub fn posed_joints_many(
        &self,
        shaped: &Shaped,
        poses: &[f64],
        trans: &[Vec3],
        joints: &mut Vec<Vec3>,
    ) -> Result<(), BodyError> {
        self.posed_joints_by(Kinematics::Lanes, shaped, poses, trans, joints)
    }

    /// Forward kinematics of the posed joints, both paths behind one input check.
    fn posed_joints_by(
        &self,
        kinematics: Kinematics,
        shaped: &Shaped,
        poses: &[f64],
        trans: &[Vec3],
        joints: &mut Vec<Vec3>,
    ) -> Result<(), BodyError> {
        let n = self.num_joints();
        let poses = self.frame_poses(poses, trans.len())?;
        joints.reserve(n * trans.len());
        match kinematics {
            Kinematics::Scalar => {
                for (pose, trans) in poses.chunks_exact((3 * n).max(1)).zip(trans) {
                    let rotations = local_rotations(pose);
                    let frames = self.kinematics(&shaped.joints, &rotations, trans);
                    joints.extend(frames.iter().map(|g| g.translation));
                }
            }
            Kinematics::Lanes => self.posed_joints_lanes(shaped, &poses, trans, joints),
        }
        Ok(())
    }

    /// [`Kinematics::Lanes`] of checked poses in the model's layout.
    fn posed_joints_lanes(
        &self,
        shaped: &Shaped,
        poses: &[f64],
        trans: &[Vec3],
        joints: &mut Vec<Vec3>,
    ) {
        let n = self.num_joints();
        // A joint's own rotation moves only its children: the leaves' (hands, feet, head)
        // are not computed.
        let mut moves = vec![false; n];
        for &p in self.parents.iter().flatten() {
            moves[p] = true;
        }
        let rest = &shaped.joints;
        let bones: Vec<Vec3> = (0..n)
            .map(|j| self.parents[j].map_or(rest[j], |p| rest[j] - rest[p]))
            .collect();
        let mut lanes = FrameLanes::new(n);
        vectorised(
            #[inline(always)]
            || {
                for (poses, trans) in poses.chunks(3 * n * LANES).zip(trans.chunks(LANES)) {
                    lanes.pose(&self.parents, &moves, &bones, poses, trans);
                    lanes.append(trans.len(), joints);
                }
            },
        );
    }

    /// Poses a shaped body: pose blend, forward kinematics, linear blend skinning, `+ trans`.
    pub fn pose(&self, shaped: &Shaped, pose: &[f64], trans: &Vec3) -> Result<Posed, BodyError> {
        if trans.iter().any(|x| !x.is_finite()) {
            return Err(BodyError::NonFinite { what: "trans" });
        }
        let rotations = self.rotations(pose)?;
        let frames = self.kinematics(&shaped.joints, &rotations, trans);

        let mut rest = shaped.vertices.clone();
        if let Some(posedirs) = &self.posedirs {
            // Pose feature: (R_j - I) of every non-root joint, row-major.
            let feature = DVector::from_iterator(
                posedirs.ncols(),
                rotations[1..].iter().flat_map(|r| {
                    (0..9).map(move |k| r[(k / 3, k % 3)] - f64::from(u8::from(k / 3 == k % 3)))
                }),
            );
            let offsets = posedirs * feature;
            for (v, p) in rest.iter_mut().enumerate() {
                *p += offsets.fixed_rows::<3>(3 * v);
            }
        }

        // Skinning transforms: G_j with the rest joint taken out, A_j p = G_j (p - J_j).
        let skinning: Vec<RigidTransform> = frames
            .iter()
            .zip(&shaped.joints)
            .map(|(g, j)| RigidTransform::new(g.rotation, g.translation - g.rotation * j))
            .collect();
        let vertices = rest
            .iter()
            .zip(&self.weights)
            .map(|(p, row)| {
                let (mut r, mut t) = (Mat3::zeros(), Vec3::zeros());
                for &(j, w) in row {
                    r += skinning[j].rotation * w;
                    t += skinning[j].translation * w;
                }
                r * p + t
            })
            .collect();
        Ok(Posed {
            vertices,
            joints: frames.iter().map(|g| g.translation).collect(),
            transforms: frames,
        })
    }

    /// Shape then pose in one call.
    pub fn forward(&self, betas: &[f64], pose: &[f64], trans: &Vec3) -> Result<Posed, BodyError> {
        self.pose(&self.shape(betas)?, pose, trans)
    }

    /// The zero pose of this model's layout.
    pub fn rest_pose(&self) -> Vec<f64> {
        vec![0.0; 3 * self.num_joints()]
    }

    /// Indices of `joint` and every joint below it in the tree.
    pub fn descendants(&self, joint: usize) -> Vec<usize> {
        let mut inside = vec![false; self.num_joints()];
        inside[joint] = true;
        for (j, p) in self.parents.iter().enumerate() {
            if let Some(p) = p
                && inside[*p]
            {
                inside[j] = true;
            }
        }
        (0..self.num_joints()).filter(|&j| inside[j]).collect()
    }

    /// The index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names.iter().position(|n| n == name)
    }
}

/// How the posed joints are computed: frame by frame, or [`LANES`] frames at a time.
#[derive(Clone, Copy)]
enum Kinematics {
    Scalar,
    Lanes,
}

/// The local rotation of every joint of one frame's checked pose.
fn local_rotations(pose: &[f64]) -> Vec<Mat3> {
    pose.chunks_exact(3)
        .map(|a| rotation::exp(&Vec3::new(a[0], a[1], a[2])))
        .collect()
}

/// Frames posed together by [`BodyModel::posed_joints_many`], one a vector lane.
pub const LANES: usize = 8;

type Lanes = [f64; LANES];

/// The working arrays of [`LANES`] frames, joint by joint, each value a row of lanes.
struct FrameLanes {
    /// The frames' axis-angle triples, joint by joint.
    axis_angles: Vec<[Lanes; 3]>,
    /// Each moving joint's rotation, row-major: local, then in the world.
    rotations: Vec<[Lanes; 9]>,
    positions: Vec<[Lanes; 3]>,
}

impl FrameLanes {
    fn new(joints: usize) -> Self {
        Self {
            axis_angles: vec![[[0.0; LANES]; 3]; joints],
            rotations: vec![[[0.0; LANES]; 9]; joints],
            positions: vec![[[0.0; LANES]; 3]; joints],
        }
    }

    /// Forward kinematics of up to [`LANES`] frames (`trans.len()`; unused lanes pose zeros).
    #[inline(always)]
    fn pose(
        &mut self,
        parents: &[Option<usize>],
        moves: &[bool],
        bones: &[Vec3],
        poses: &[f64],
        trans: &[Vec3],
    ) {
        let n = parents.len();
        let stride = 3 * n;
        // A short last block is padded with zeros, so that every block is the same loop.
        let padded;
        let block = if poses.len() == stride * LANES {
            poses
        } else {
            let mut full = vec![0.0; stride * LANES];
            full[..poses.len()].copy_from_slice(poses);
            padded = full;
            &padded[..]
        };
        for (j, aa) in self.axis_angles.iter_mut().enumerate() {
            for (axis, lanes) in aa.iter_mut().enumerate() {
                for (l, value) in lanes.iter_mut().enumerate() {
                    *value = block[l * stride + 3 * j + axis];
                }
            }
        }
        // The local rotations first: independent of each other, they overlap, where the
        // chain below waits on each parent.
        for j in (0..n).filter(|&j| moves[j]) {
            exp_lanes(&self.axis_angles[j], &mut self.rotations[j]);
        }
        for j in 0..n {
            let bone = bones[j];
            let Some(p) = parents[j] else {
                for axis in 0..3 {
                    for l in 0..LANES {
                        self.positions[j][axis][l] =
                            bone[axis] + trans.get(l).map_or(0.0, |t| t[axis]);
                    }
                }
                continue;
            };
            // Parents come first: p < j.
            let (done, rest) = self.positions.split_at_mut(j);
            let (base, position) = (&done[p], &mut rest[0]);
            let (done, rest) = self.rotations.split_at_mut(j);
            let (above, rotation) = (&done[p], &mut rest[0]);
            for row in 0..3 {
                for l in 0..LANES {
                    position[row][l] = above[3 * row][l] * bone.x
                        + above[3 * row + 1][l] * bone.y
                        + above[3 * row + 2][l] * bone.z
                        + base[row][l];
                }
            }
            if moves[j] {
                let local = *rotation;
                for row in 0..3 {
                    for col in 0..3 {
                        for l in 0..LANES {
                            rotation[3 * row + col][l] = above[3 * row][l] * local[col][l]
                                + above[3 * row + 1][l] * local[3 + col][l]
                                + above[3 * row + 2][l] * local[6 + col][l];
                        }
                    }
                }
            }
        }
    }

    /// Appends the first `frames` lanes' joints, frame by frame.
    #[inline(always)]
    fn append(&self, frames: usize, joints: &mut Vec<Vec3>) {
        for l in 0..frames {
            joints.extend(
                self.positions
                    .iter()
                    .map(|p| Vec3::new(p[0][l], p[1][l], p[2][l])),
            );
        }
    }
}

/// [`rotation::exp`] of every lane into `r` (its formula, with [`lanes::sin_cos_lanes`]).
#[inline(always)]
fn exp_lanes([x, y, z]: &[Lanes; 3], r: &mut [Lanes; 9]) {
    let mut theta2 = [0.0; LANES];
    let mut theta = [0.0; LANES];
    for l in 0..LANES {
        theta2[l] = x[l] * x[l] + y[l] * y[l] + z[l] * z[l];
        theta[l] = theta2[l].sqrt();
    }
    let (sin, cos) = lanes::sin_cos_lanes(&theta);
    for l in 0..LANES {
        let (a, b) = rotation::rodrigues_coefficients(theta2[l], 1.0 / theta[l], sin[l], cos[l]);
        let m = rotation::rodrigues(x[l], y[l], z[l], a, b);
        for (k, value) in m.into_iter().enumerate() {
            r[k][l] = value;
        }
    }
}
