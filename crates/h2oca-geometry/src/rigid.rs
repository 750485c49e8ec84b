//! Rigid transforms `p -> R p + t` and changes of frame.

use nalgebra::Matrix4;

use crate::rotation::{self, Mat3, Vec3};

/// A rigid transform mapping points `p` to `rotation * p + translation`.
///
/// Read `a_from_b` as "maps coordinates in frame b to frame a"; then
/// `a_from_b.compose(&b_from_c)` is `a_from_c`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidTransform {
    pub rotation: Mat3,
    pub translation: Vec3,
}

impl Default for RigidTransform {
    fn default() -> Self {
        Self::identity()
    }
}

impl RigidTransform {
    pub fn new(rotation: Mat3, translation: Vec3) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    pub fn identity() -> Self {
        Self::new(Mat3::identity(), Vec3::zeros())
    }

    /// From a rotation vector and a translation, the form BEHAVE stores poses in.
    pub fn from_axis_angle(axis_angle: &Vec3, translation: &Vec3) -> Self {
        Self::new(rotation::exp(axis_angle), *translation)
    }

    /// The rotation vector of the rotation part, on the principal branch.
    pub fn axis_angle(&self) -> Vec3 {
        rotation::log(&self.rotation)
    }

    pub fn apply(&self, p: &Vec3) -> Vec3 {
        self.rotation * p + self.translation
    }

    /// Rotates a direction (no translation).
    pub fn apply_vector(&self, v: &Vec3) -> Vec3 {
        self.rotation * v
    }

    /// `self` after `other`: `p -> self(other(p))`.
    pub fn compose(&self, other: &RigidTransform) -> RigidTransform {
        Self::new(
            self.rotation * other.rotation,
            self.rotation * other.translation + self.translation,
        )
    }

    /// The inverse `p -> R^T (p - t)`.
    pub fn inverse(&self) -> RigidTransform {
        let rt = self.rotation.transpose();
        Self::new(rt, -(rt * self.translation))
    }

    /// A pose given in frame A (object to A) re-expressed in frame B, where `a_from_b` maps B's
    /// coordinates to A's. With BEHAVE's `config.json` extrinsic (camera k to world) as
    /// `a_from_b`, this turns a world pose into camera k's.
    pub fn express_in(&self, a_from_b: &RigidTransform) -> RigidTransform {
        a_from_b.inverse().compose(self)
    }

    pub fn to_homogeneous(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.translation);
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    fn sample() -> (RigidTransform, RigidTransform) {
        (
            RigidTransform::from_axis_angle(&Vec3::new(0.3, -0.5, 1.2), &Vec3::new(1.0, 2.0, 3.0)),
            RigidTransform::from_axis_angle(&Vec3::new(-0.7, 0.1, 0.4), &Vec3::new(-0.5, 0.0, 0.8)),
        )
    }

    #[test]
    fn compose_applies_right_then_left() {
        let (a, b) = sample();
        let p = Vec3::new(0.2, -0.3, 0.9);
        assert_abs_diff_eq!(
            a.compose(&b).apply(&p),
            a.apply(&b.apply(&p)),
            epsilon = 1e-14
        );
        assert_abs_diff_eq!(
            a.compose(&b).to_homogeneous(),
            a.to_homogeneous() * b.to_homogeneous(),
            epsilon = 1e-14
        );
    }

    #[test]
    fn inverse_undoes() {
        let (a, _) = sample();
        let p = Vec3::new(0.2, -0.3, 0.9);
        assert_abs_diff_eq!(a.inverse().apply(&a.apply(&p)), p, epsilon = 1e-14);
        assert_abs_diff_eq!(
            a.compose(&a.inverse()).translation,
            Vec3::zeros(),
            epsilon = 1e-14
        );
    }

    #[test]
    fn express_in_camera_frame() {
        // Object pose in the world, camera k to world extrinsic: the object point seen by the
        // camera must be the world point mapped by the inverse extrinsic.
        let (object_in_world, world_from_camera) = sample();
        let object_in_camera = object_in_world.express_in(&world_from_camera);
        let p = Vec3::new(0.1, 0.1, -0.4);
        let world_point = object_in_world.apply(&p);
        assert_abs_diff_eq!(
            object_in_camera.apply(&p),
            world_from_camera.inverse().apply(&world_point),
            epsilon = 1e-14
        );
    }
}
