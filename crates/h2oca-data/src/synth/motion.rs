//! Posing the built-in body in a gravity-aligned scene (y up, floor at y = 0): joint rotations
//! set directly, walking gait, bending, sitting, feet kept on the floor, and two-bone IK that
//! puts a wrist exactly on a target with a target orientation.

use std::f64::consts::FRAC_PI_2;

use h2oca_body::{BodyModel, Shaped};
use h2oca_geometry::{Mat3, RigidTransform, Vec3, rotation};

pub const PELVIS: usize = 0;
pub const LEFT_HIP: usize = 1;
pub const RIGHT_HIP: usize = 2;
pub const SPINE: [usize; 3] = [3, 6, 9];
pub const LEFT_KNEE: usize = 4;
pub const RIGHT_KNEE: usize = 5;
pub const LEFT_ANKLE: usize = 7;
pub const RIGHT_ANKLE: usize = 8;
pub const CHEST: usize = 9;
pub const NECK: usize = 12;
pub const LEFT_SHOULDER: usize = 16;
pub const RIGHT_SHOULDER: usize = 17;
pub const LEFT_ELBOW: usize = 18;
pub const RIGHT_ELBOW: usize = 19;
pub const LEFT_WRIST: usize = 20;
pub const RIGHT_WRIST: usize = 21;

/// Which arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    pub fn shoulder(self) -> usize {
        match self {
            Side::Left => LEFT_SHOULDER,
            Side::Right => RIGHT_SHOULDER,
        }
    }
    pub fn elbow(self) -> usize {
        self.shoulder() + 2
    }
    pub fn wrist(self) -> usize {
        self.shoulder() + 4
    }
    /// +1 for the left (the body's +x), -1 for the right.
    pub fn sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

pub fn rot_x(a: f64) -> Mat3 {
    rotation::exp(&Vec3::new(a, 0.0, 0.0))
}
pub fn rot_y(a: f64) -> Mat3 {
    rotation::exp(&Vec3::new(0.0, a, 0.0))
}
pub fn rot_z(a: f64) -> Mat3 {
    rotation::exp(&Vec3::new(0.0, 0.0, a))
}

/// The rotation taking unit direction `a` to `b` by the shortest arc.
pub fn align(a: &Vec3, b: &Vec3) -> Mat3 {
    let (a, b) = (a.normalize(), b.normalize());
    let axis = a.cross(&b);
    let s = axis.norm();
    let c = a.dot(&b);
    if s < 1e-12 {
        if c > 0.0 {
            return Mat3::identity();
        }
        // Opposite: half a turn about any axis orthogonal to a.
        let ortho = if a.x.abs() < 0.9 {
            Vec3::x()
        } else {
            Vec3::y()
        };
        return rotation::exp(&(a.cross(&ortho).normalize() * std::f64::consts::PI));
    }
    rotation::exp(&(axis / s * s.atan2(c)))
}

/// One shaped body, with what posing it in a scene needs.
pub struct Body<'a> {
    pub model: &'a BodyModel,
    pub shaped: Shaped,
    /// Rest points on the soles, each with the joint it moves with.
    soles: Vec<(usize, Vec3)>,
    /// Upper arm and forearm lengths.
    pub arm: (f64, f64),
}

impl<'a> Body<'a> {
    pub fn new(model: &'a BodyModel, betas: &[f64; 10]) -> Self {
        let shaped = model.shape(betas).expect("ten finite betas");
        let mut soles = Vec::new();
        for joint in [LEFT_ANKLE, RIGHT_ANKLE, 10, 11] {
            // The lowest rest vertices mostly skinned to this joint.
            let mut mine: Vec<&Vec3> = shaped
                .vertices
                .iter()
                .zip(&model.weights)
                .filter(|(_, w)| w.iter().any(|&(j, x)| j == joint && x > 0.5))
                .map(|(v, _)| v)
                .collect();
            mine.sort_by(|a, b| a.y.total_cmp(&b.y));
            soles.extend(mine.into_iter().take(4).map(|v| (joint, *v)));
        }
        let j = &shaped.joints;
        let arm = (
            (j[LEFT_ELBOW] - j[LEFT_SHOULDER]).norm(),
            (j[LEFT_WRIST] - j[LEFT_ELBOW]).norm(),
        );
        Self {
            model,
            shaped,
            soles,
            arm,
        }
    }

    /// Pelvis height above the floor when standing straight.
    pub fn standing_pelvis_height(&self) -> f64 {
        let j0 = self.shaped.joints[PELVIS];
        j0.y - self
            .soles
            .iter()
            .map(|(_, v)| v.y)
            .fold(f64::INFINITY, f64::min)
    }
}

/// A pose under construction: each joint's local rotation, and the pelvis position.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    pub local: [Mat3; 24],
    pub pelvis: Vec3,
}

impl Pose {
    /// Standing straight at `pelvis`, facing `heading` (radians about y; 0 faces +z).
    pub fn standing(pelvis: Vec3, heading: f64) -> Self {
        let mut local = [Mat3::identity(); 24];
        local[PELVIS] = rot_y(heading);
        // Arms relaxed down along the body rather than in the T-pose.
        local[LEFT_SHOULDER] = rot_z(-1.25);
        local[RIGHT_SHOULDER] = rot_z(1.25);
        Self { local, pelvis }
    }

    /// Standing straight with the pelvis over `xz` (on the floor plane), facing `heading`,
    /// the soles on the floor.
    pub fn grounded(body: &Body, xz: Vec3, heading: f64) -> Self {
        let mut pose = Self::standing(Vec3::new(xz.x, 1.0, xz.z), heading);
        pose.ground(body);
        pose
    }

    /// World frames of every joint (forward kinematics on the shaped rest joints).
    pub fn frames(&self, body: &Body) -> Vec<RigidTransform> {
        let joints = &body.shaped.joints;
        let mut frames: Vec<RigidTransform> = Vec::with_capacity(24);
        for (j, parent) in body.model.parents.iter().enumerate() {
            frames.push(match parent {
                None => RigidTransform::new(self.local[j], self.pelvis),
                Some(p) => {
                    frames[*p].compose(&RigidTransform::new(self.local[j], joints[j] - joints[*p]))
                }
            });
        }
        frames
    }

    /// The SMPL parameters of this pose: 72 axis-angle values and `trans` (pelvis = J0 + trans).
    pub fn params(&self, body: &Body) -> (Vec<f64>, Vec3) {
        let pose = self
            .local
            .iter()
            .flat_map(|r| rotation::log(r).iter().copied().collect::<Vec<_>>())
            .collect();
        (pose, self.pelvis - body.shaped.joints[PELVIS])
    }

    /// Walking gait at phase `phase` (radians; one stride per turn) with amplitude `amp` in
    /// [0, 1] (0 is standing).
    pub fn walk(&mut self, phase: f64, amp: f64) {
        let (s, c) = phase.sin_cos();
        let swing = 0.45 * amp;
        self.local[LEFT_HIP] = rot_x(-swing * s) * self.local[LEFT_HIP];
        self.local[RIGHT_HIP] = rot_x(swing * s) * self.local[RIGHT_HIP];
        // The knee bends while its leg swings forward.
        self.local[LEFT_KNEE] = rot_x(0.6 * amp * (0.5 + 0.5 * c).powi(2)) * self.local[LEFT_KNEE];
        self.local[RIGHT_KNEE] =
            rot_x(0.6 * amp * (0.5 - 0.5 * c).powi(2)) * self.local[RIGHT_KNEE];
        // Arms swing against the legs.
        self.local[LEFT_SHOULDER] = rot_x(0.3 * amp * s) * self.local[LEFT_SHOULDER];
        self.local[RIGHT_SHOULDER] = rot_x(-0.3 * amp * s) * self.local[RIGHT_SHOULDER];
        self.local[CHEST] = rot_y(0.08 * amp * s) * self.local[CHEST];
    }

    /// Sets the legs from world-frame angles about the body's side axis, given the pelvis's
    /// forward pitch: thighs `thigh` forward of vertical, shins `shin` back from the knee,
    /// feet flat.
    fn legs(&mut self, pitch: f64, thigh: f64, shin: f64) {
        for (hip, knee, ankle) in [
            (LEFT_HIP, LEFT_KNEE, LEFT_ANKLE),
            (RIGHT_HIP, RIGHT_KNEE, RIGHT_ANKLE),
        ] {
            self.local[hip] = rot_x(-thigh - pitch) * self.local[hip];
            self.local[knee] = rot_x(thigh + shin) * self.local[knee];
            self.local[ankle] = rot_x(-shin) * self.local[ankle];
        }
    }

    /// Bending down to reach low: amount 0 (upright) to 1 (deep squat, the trunk leaning
    /// forward from the hips and the back rounded).
    pub fn bend(&mut self, amount: f64) {
        let a = amount.clamp(0.0, 1.0);
        let pitch = 1.0 * a;
        self.local[PELVIS] *= rot_x(pitch);
        for j in SPINE {
            self.local[j] = rot_x(0.2 * a) * self.local[j];
        }
        self.local[NECK] = rot_x(-0.6 * a) * self.local[NECK];
        self.legs(pitch, 1.75 * a, 0.8 * a);
    }

    /// Sitting down: amount 0 (standing) to 1 (thighs level, shins upright).
    pub fn sit(&mut self, amount: f64) {
        let a = amount.clamp(0.0, 1.0);
        let pitch = 0.1 * a;
        self.local[PELVIS] *= rot_x(pitch);
        self.legs(pitch, FRAC_PI_2 * a, 0.0);
    }

    /// Moves the pelvis up or down so that the lowest sole point touches the floor.
    pub fn ground(&mut self, body: &Body) {
        let frames = self.frames(body);
        let joints = &body.shaped.joints;
        let lowest = body
            .soles
            .iter()
            .map(|(j, v)| frames[*j].apply(&(v - joints[*j])).y)
            .fold(f64::INFINITY, f64::min);
        self.pelvis.y -= lowest;
    }

    /// Two-bone IK for an arm: turns the shoulder and elbow of `side` so that its wrist lands
    /// on `target`, bending the elbow towards `pole`, and turns the wrist to world orientation
    /// `hand`. Returns how far the target was beyond reach (0 when reached exactly).
    pub fn reach(
        &mut self,
        body: &Body,
        side: Side,
        target: &Vec3,
        hand: &Mat3,
        pole: &Vec3,
    ) -> f64 {
        self.two_bone(
            body,
            [side.shoulder(), side.elbow(), side.wrist()],
            target,
            hand,
            pole,
        )
    }

    /// Two-bone IK for a leg: hip and knee turned so that the ankle lands on `target` (knee
    /// towards `pole`), the ankle turned to world orientation `foot`.
    pub fn step_to(
        &mut self,
        body: &Body,
        side: Side,
        target: &Vec3,
        foot: &Mat3,
        pole: &Vec3,
    ) -> f64 {
        let hip = match side {
            Side::Left => LEFT_HIP,
            Side::Right => RIGHT_HIP,
        };
        self.two_bone(body, [hip, hip + 3, hip + 6], target, foot, pole)
    }

    /// Turns joints `root` and `middle` of a chain `[root, middle, end]` so that `end` lands on
    /// `target`, bending towards `pole`, and sets `end`'s world orientation to `end_rotation`.
    fn two_bone(
        &mut self,
        body: &Body,
        [s, e, w]: [usize; 3],
        target: &Vec3,
        end_rotation: &Mat3,
        pole: &Vec3,
    ) -> f64 {
        let joints = &body.shaped.joints;
        let (a, b) = (
            (joints[e] - joints[s]).norm(),
            (joints[w] - joints[e]).norm(),
        );
        self.local[s] = Mat3::identity();
        self.local[e] = Mat3::identity();
        let frames = self.frames(body);
        let root = frames[s].translation;
        let to_target = target - root;
        let d_raw = to_target.norm();
        let d = d_raw.clamp((a - b).abs() + 1e-6, a + b - 1e-6);
        let u = to_target / d_raw.max(1e-12);
        let cos_alpha = ((a * a + d * d - b * b) / (2.0 * a * d)).clamp(-1.0, 1.0);
        let pole_dir = pole - u * pole.dot(&u);
        let w_dir = if pole_dir.norm() > 1e-9 {
            pole_dir.normalize()
        } else {
            u.cross(&Vec3::y()).normalize()
        };
        let middle = root + (u * cos_alpha + w_dir * (1.0 - cos_alpha * cos_alpha).sqrt()) * a;
        let end = root + u * d;

        let parent_rot = frames[s].rotation;
        let upper_rest = parent_rot * (joints[e] - joints[s]);
        let root_world = align(&upper_rest, &(middle - root)) * parent_rot;
        self.local[s] = parent_rot.transpose() * root_world;
        let lower_rest = root_world * (joints[w] - joints[e]);
        let middle_world = align(&lower_rest, &(end - middle)) * root_world;
        self.local[e] = root_world.transpose() * middle_world;
        self.local[w] = middle_world.transpose() * end_rotation;
        (d_raw - d).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use h2oca_body::builtin;

    #[test]
    fn frames_match_the_model_forward_kinematics() {
        let model = builtin::model();
        let body = Body::new(&model, &[0.5, -0.3, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let mut pose = Pose::standing(Vec3::new(0.3, 1.0, -0.2), 0.7);
        pose.walk(1.1, 1.0);
        pose.bend(0.4);
        let (params, trans) = pose.params(&body);
        let joints = model.posed_joints(&body.shaped, &params, &trans).unwrap();
        for (f, j) in pose.frames(&body).iter().zip(&joints) {
            assert!((f.translation - j).norm() < 1e-12);
        }
    }

    #[test]
    fn standing_feet_touch_the_floor() {
        let model = builtin::model();
        let body = Body::new(&model, &[0.0; 10]);
        let mut pose = Pose::standing(Vec3::new(0.0, 5.0, 0.0), 0.0);
        pose.ground(&body);
        assert!((pose.pelvis.y - body.standing_pelvis_height()).abs() < 1e-12);
        assert!((0.9..1.1).contains(&pose.pelvis.y), "{}", pose.pelvis.y);
        let (params, trans) = pose.params(&body);
        let mesh = model.pose(&body.shaped, &params, &trans).unwrap();
        let lowest = mesh
            .vertices
            .iter()
            .map(|v| v.y)
            .fold(f64::INFINITY, f64::min);
        assert!(lowest.abs() < 0.01, "{lowest}");
    }

    #[test]
    fn reach_puts_the_wrist_on_the_target_with_the_hand_orientation() {
        let model = builtin::model();
        let body = Body::new(&model, &[0.0; 10]);
        let mut pose = Pose::standing(Vec3::new(0.0, 1.0, 0.0), 0.4);
        pose.bend(0.3);
        let frames = pose.frames(&body);
        let chest = frames[CHEST].translation;
        let hand = rotation::exp(&Vec3::new(0.3, -1.0, 0.2));
        for (side, offset) in [
            (Side::Left, Vec3::new(0.2, -0.15, 0.25)),
            (Side::Right, Vec3::new(-0.2, -0.1, 0.35)),
        ] {
            let target = chest + offset;
            let miss = pose.reach(&body, side, &target, &hand, &Vec3::new(0.0, -1.0, -0.5));
            assert_eq!(miss, 0.0);
            let f = pose.frames(&body);
            assert!((f[side.wrist()].translation - target).norm() < 1e-12);
            assert!((f[side.wrist()].rotation - hand).abs().max() < 1e-12);
        }
        // Out of reach: the miss is reported.
        let far = chest + Vec3::new(2.0, 0.0, 0.0);
        assert!(pose.reach(&body, Side::Left, &far, &hand, &-Vec3::y()) > 1.0);
    }
}
