//! The SMPL-family forward model.

use h2oca_geometry::RigidTransform;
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

/// Buffers that [`BodyModel::posed_joints_into`] reuses from frame to frame.
#[derive(Debug, Clone, Default)]
pub struct JointBuffers {
    /// Each joint's rotation in the world; `None` for leaves (they move nothing).
    rotations: Vec<Option<Mat3>>,
    /// The posed joints of the last frame.
    pub positions: Vec<Vec3>,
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

    /// Per-joint rotations of a pose in this model's layout (72 or 156 values are converted
    /// between SMPL and SMPL-H).
    fn rotations(&self, pose: &[f64]) -> Result<Vec<Mat3>, BodyError> {
        let pose = pose_for_model(pose, self.num_joints())?;
        if pose.iter().any(|x| !x.is_finite()) {
            return Err(BodyError::NonFinite { what: "pose" });
        }
        Ok(pose
            .chunks_exact(3)
            .map(|a| rotation::exp(&Vec3::new(a[0], a[1], a[2])))
            .collect())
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

    /// The world frame `G_j` of every joint (no skinning): position and orientation.
    pub fn joint_frames(
        &self,
        shaped: &Shaped,
        pose: &[f64],
        trans: &Vec3,
    ) -> Result<Vec<RigidTransform>, BodyError> {
        let rotations = self.rotations(pose)?;
        Ok(self.kinematics(&shaped.joints, &rotations, trans))
    }

    /// The posed joints alone (no skinning): what trackers need per frame.
    pub fn posed_joints(
        &self,
        shaped: &Shaped,
        pose: &[f64],
        trans: &Vec3,
    ) -> Result<Vec<Vec3>, BodyError> {
        let mut buffers = JointBuffers::default();
        self.posed_joints_into(shaped, pose, trans, &mut buffers)?;
        Ok(buffers.positions)
    }

    /// [`Self::posed_joints`] into `buffers.positions`, for callers that pose many frames
    /// (nothing is allocated once the buffers have grown).
    pub fn posed_joints_into(
        &self,
        shaped: &Shaped,
        pose: &[f64],
        trans: &Vec3,
        buffers: &mut JointBuffers,
    ) -> Result<(), BodyError> {
        // As `kinematics`, positions only: a joint's own rotation moves only its children, so
        // the leaves' (hands, feet, head) are not computed.
        let pose = pose_for_model(pose, self.num_joints())?;
        if pose.iter().any(|x| !x.is_finite()) {
            return Err(BodyError::NonFinite { what: "pose" });
        }
        let JointBuffers {
            rotations,
            positions,
        } = buffers;
        // The parents' local rotations first: independent of each other, so their sines and
        // divisions overlap, where the chain below waits on each parent.
        rotations.clear();
        rotations.resize(self.num_joints(), None);
        for &p in self.parents.iter().flatten() {
            rotations[p].get_or_insert_with(|| {
                rotation::exp(&Vec3::new(pose[3 * p], pose[3 * p + 1], pose[3 * p + 2]))
            });
        }
        let rest = &shaped.joints;
        positions.clear();
        for (j, parent) in self.parents.iter().enumerate() {
            let position = match *parent {
                None => rest[j] + trans,
                Some(p) => {
                    let above = rotations[p].expect("a parent's rotation");
                    if let Some(local) = &mut rotations[j] {
                        *local = above * *local;
                    }
                    above * (rest[j] - rest[p]) + positions[p]
                }
            };
            positions.push(position);
        }
        Ok(())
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
            if let Some(p) = p {
                if inside[*p] {
                    inside[j] = true;
                }
            }
        }
        (0..self.num_joints()).filter(|&j| inside[j]).collect()
    }

    /// The index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names.iter().position(|n| n == name)
    }
}
