//! An object trajectory in one camera's frame: what a tracker predicts for a [`Track`] and what
//! the evaluation scores against its ground truth.
//!
//! [`Track`]: crate::view::Track

use h2oca_geometry::{RigidTransform, Vec3};

/// The object's pose in every frame of one sequence seen from one camera.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub sequence: String,
    pub camera: usize,
    pub frame_times: Vec<String>,
    /// Rotation vectors (principal branch).
    pub rotation: Vec<Vec3>,
    pub translation: Vec<Vec3>,
    /// Whether each frame is the tracker's (else the given ground truth); only these are
    /// scored.
    pub predicted: Vec<bool>,
}

impl Trajectory {
    pub fn len(&self) -> usize {
        self.frame_times.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frame_times.is_empty()
    }

    /// Frame `t`'s pose.
    pub fn pose(&self, t: usize) -> RigidTransform {
        RigidTransform::from_axis_angle(&self.rotation[t], &self.translation[t])
    }

    /// The frames the tracker predicted.
    pub fn predicted_frames(&self) -> usize {
        self.predicted.iter().filter(|&&p| p).count()
    }
}
