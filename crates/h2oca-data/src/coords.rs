//! Coordinate systems (thesis §3.3): absolute values, frame-to-frame offsets, and
//! cross-offsets (the object's offsets relative to the human's).
//!
//! [`Features`] holds one row per frame of a track. In the offset systems row `t` is the change
//! from frame `t - 1`, and the first row of every segment is zero (there is nothing before it),
//! which is also the original's first window row. [`integrate_object`] turns object rows back
//! into absolute poses, exactly.

use h2oca_geometry::offsets::{self, RotationOffset};
use std::ops::Range;

use h2oca_geometry::{RigidTransform, Vec3, rotation};
use serde::{Deserialize, Serialize};

use crate::anchors::{self, ANCHOR_INPUTS, Anchor};
use crate::view::{JOINTS, Track};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CoordinateSystem {
    /// Every frame as it is (thesis §3.3.1).
    Absolute,
    /// Frame-to-frame offsets, human and object (§3.3.2; the thesis's and the original's).
    #[default]
    Offsets,
    /// Human offsets; object offsets minus the human's (root rotation, pelvis translation)
    /// (§3.3.3).
    CrossOffsets,
}

/// How a track becomes model inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Encoding {
    pub system: CoordinateSystem,
    /// How rotation offsets are taken (human joints and object alike).
    pub rotation: RotationOffsetKind,
}

/// Serialisable twin of [`RotationOffset`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RotationOffsetKind {
    #[default]
    Componentwise,
    Geodesic,
}

impl From<RotationOffsetKind> for RotationOffset {
    fn from(k: RotationOffsetKind) -> Self {
        match k {
            RotationOffsetKind::Componentwise => RotationOffset::Componentwise,
            RotationOffsetKind::Geodesic => RotationOffset::Geodesic,
        }
    }
}

/// Per-frame rows of one track in one coordinate system.
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    /// SMPL pose, 24 axis-angle triples.
    pub pose: Vec<[f64; 72]>,
    /// The 24 joints' positions.
    pub joints: Vec<[f64; 72]>,
    pub object_rotation: Vec<Vec3>,
    pub object_translation: Vec<Vec3>,
    /// The object's centre in the anchor joints' frames ([`anchors::anchor_inputs`]).
    pub anchor_inputs: Vec<[f64; ANCHOR_INPUTS]>,
    /// What moved the object to each frame from the one before (`Still` at a segment's start).
    pub anchors: Vec<Anchor>,
    /// The track's gap-free runs of frames.
    pub segments: Vec<std::ops::Range<usize>>,
}

impl Features {
    pub fn len(&self) -> usize {
        self.pose.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pose.is_empty()
    }
}

fn triple(row: &[f64; 72], j: usize) -> Vec3 {
    Vec3::new(row[3 * j], row[3 * j + 1], row[3 * j + 2])
}

fn joint_triples(rows: &[[f64; 72]], j: usize) -> Vec<Vec3> {
    rows.iter().map(|r| triple(r, j)).collect()
}

/// What rows are computed from: a track's frames in some frame of reference (a camera's, or
/// the world's for the rows every camera shares).
#[derive(Debug, Clone, Copy)]
pub struct Motion<'a> {
    /// SMPL's 72-value pose per frame.
    pub pose: &'a [[f64; 72]],
    pub joints: &'a [[Vec3; JOINTS]],
    pub object: &'a [RigidTransform],
    /// The gap-free runs of frames.
    pub segments: &'a [Range<usize>],
    /// The gate's labels where `object` is a tracker's path: what moved the true object (read
    /// from the clean poses), which is what the tracker should have done. `None`: read from
    /// `object` ([`labels`]).
    pub labels: Option<&'a [Anchor]>,
}

impl Motion<'_> {
    pub fn len(&self) -> usize {
        self.pose.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pose.is_empty()
    }

    /// Each frame's anchor joints' frames (`anchors::body_frames`).
    pub fn body_frames(&self) -> Vec<[RigidTransform; 3]> {
        self.pose
            .iter()
            .zip(self.joints)
            .map(|(p, j)| anchors::body_frames(p, j))
            .collect()
    }

    /// Whether each frame has a predecessor in its segment (the offset rows of the others are
    /// zero).
    fn has_previous(&self) -> Vec<bool> {
        has_previous(self.len(), self.segments)
    }
}

fn has_previous(n: usize, segments: &[Range<usize>]) -> Vec<bool> {
    let mut has = vec![false; n];
    for seg in segments {
        has[(seg.start + 1).min(seg.end)..seg.end].fill(true);
    }
    has
}

/// The rows of one frame that a rigid change of frame moves linearly, or not at all: the pose
/// (whose root triple a camera replaces, see [`ViewRow`]), the joints, the object's
/// translation and its anchor rows. In a camera `(A, b)` the joints and translation rows are
/// `A x` (`A x + b` in absolute coordinates), and the anchor rows do not change, so one
/// sequence's shared rows serve all of its cameras.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SharedRow {
    pub pose: [f64; 72],
    pub joints: [f64; 72],
    pub object_translation: Vec3,
    pub anchor_inputs: [f64; ANCHOR_INPUTS],
    pub anchor: Anchor,
}

impl Default for SharedRow {
    fn default() -> Self {
        Self {
            pose: [0.0; 72],
            joints: [0.0; 72],
            object_translation: Vec3::zeros(),
            anchor_inputs: [0.0; ANCHOR_INPUTS],
            anchor: Anchor::Still,
        }
    }
}

/// The rows of one frame that each camera has its own of: the root's rotation and the object's.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ViewRow {
    pub root: Vec3,
    pub object_rotation: Vec3,
}

/// The anchor labels of every frame of `motion` (`anchors::labels` of each segment).
pub fn labels(motion: Motion<'_>) -> Vec<Anchor> {
    segment_labels(&motion.body_frames(), motion.object, motion.segments)
}

fn segment_labels(
    frames: &[[RigidTransform; 3]],
    object: &[RigidTransform],
    segments: &[Range<usize>],
) -> Vec<Anchor> {
    let mut labels = vec![Anchor::Still; object.len()];
    for seg in segments {
        labels[seg.clone()]
            .copy_from_slice(&anchors::labels(&frames[seg.clone()], &object[seg.clone()]));
    }
    labels
}

/// Calls `f` with the shared rows of `motion` in `encoding`, frame by frame, in one reused
/// buffer: each frame's offsets need only its predecessor, so nothing of the track's size is
/// built (the window loader writes the rows straight into its f32 storage).
pub fn for_each_shared_row(motion: Motion<'_>, encoding: Encoding, mut f: impl FnMut(&SharedRow)) {
    let rot: RotationOffset = encoding.rotation.into();
    let has_previous = motion.has_previous();
    let mut row = SharedRow::default();
    let frames = motion.body_frames();
    let labels = match motion.labels {
        Some(given) => given.to_vec(),
        None => segment_labels(&frames, motion.object, motion.segments),
    };
    for (t, pose) in motion.pose.iter().enumerate() {
        let anchor_inputs =
            anchors::anchor_inputs(&anchors::root_rotation(pose), &frames[t], &motion.object[t]);
        let anchor = labels[t];
        if encoding.system == CoordinateSystem::Absolute {
            row.pose = *pose;
            for (k, p) in motion.joints[t].iter().enumerate() {
                row.joints[3 * k..3 * k + 3].copy_from_slice(p.as_slice());
            }
            row.object_translation = motion.object[t].translation;
        } else if !has_previous[t] {
            row = SharedRow::default();
        } else {
            let previous = &motion.pose[t - 1];
            match rot {
                RotationOffset::Componentwise => {
                    for ((o, a), b) in row.pose.iter_mut().zip(pose).zip(previous) {
                        *o = a - b;
                    }
                }
                r => {
                    for j in 0..JOINTS {
                        let d = r.step(&triple(previous, j), &triple(pose, j));
                        row.pose[3 * j..3 * j + 3].copy_from_slice(d.as_slice());
                    }
                }
            }
            let (now, before) = (&motion.joints[t], &motion.joints[t - 1]);
            for (k, (a, b)) in now.iter().zip(before).enumerate() {
                row.joints[3 * k..3 * k + 3].copy_from_slice((a - b).as_slice());
            }
            row.object_translation =
                motion.object[t].translation - motion.object[t - 1].translation;
            if encoding.system == CoordinateSystem::CrossOffsets {
                // Relative to the pelvis's displacement.
                row.object_translation = RotationOffset::Componentwise
                    .cross_one(&row.object_translation, &triple(&row.joints, 0));
            }
        }
        row.anchor_inputs = anchor_inputs;
        row.anchor = anchor;
        f(&row);
    }
}

/// Calls `f` with the view rows, frame by frame, of a track whose root rotations are `roots`
/// and whose object rotations are `objects` (rotation vectors in the view's frame).
pub fn for_each_view_row(
    roots: &[Vec3],
    objects: &[Vec3],
    segments: &[Range<usize>],
    encoding: Encoding,
    mut f: impl FnMut(&ViewRow),
) {
    let rot: RotationOffset = encoding.rotation.into();
    let has_previous = has_previous(roots.len(), segments);
    for (t, (root, object)) in roots.iter().zip(objects).enumerate() {
        let row = if encoding.system == CoordinateSystem::Absolute {
            ViewRow {
                root: *root,
                object_rotation: *object,
            }
        } else if !has_previous[t] {
            ViewRow::default()
        } else {
            let root = rot.step(&roots[t - 1], root);
            let mut object_rotation = rot.step(&objects[t - 1], object);
            if encoding.system == CoordinateSystem::CrossOffsets {
                // Relative to the root's rotation offset.
                object_rotation = rot.cross_one(&object_rotation, &root);
            }
            ViewRow {
                root,
                object_rotation,
            }
        };
        f(&row);
    }
}

/// The rows of `track` in `encoding`.
pub fn features(track: &Track, encoding: Encoding) -> Features {
    motion_features(track.motion(), encoding)
}

/// The rows of `motion` in `encoding`.
pub fn motion_features(motion: Motion<'_>, encoding: Encoding) -> Features {
    let objects: Vec<Vec3> = motion
        .object
        .iter()
        .map(RigidTransform::axis_angle)
        .collect();
    motion_features_with(motion, &objects, encoding)
}

/// [`motion_features`] with the object's rotation vectors given (one per frame, on whatever
/// branch they continue on) rather than the principal ones of `motion.object`.
pub fn motion_features_with(motion: Motion<'_>, objects: &[Vec3], encoding: Encoding) -> Features {
    let n = motion.len();
    let mut out = Features {
        pose: Vec::with_capacity(n),
        joints: Vec::with_capacity(n),
        object_rotation: Vec::with_capacity(n),
        object_translation: Vec::with_capacity(n),
        anchor_inputs: Vec::with_capacity(n),
        anchors: Vec::with_capacity(n),
        segments: motion.segments.to_vec(),
    };
    for_each_shared_row(motion, encoding, |row| {
        out.pose.push(row.pose);
        out.joints.push(row.joints);
        out.object_translation.push(row.object_translation);
        out.anchor_inputs.push(row.anchor_inputs);
        out.anchors.push(row.anchor);
    });
    let roots: Vec<Vec3> = motion.pose.iter().map(|p| triple(p, 0)).collect();
    let mut t = 0;
    for_each_view_row(&roots, objects, motion.segments, encoding, |row| {
        out.pose[t][..3].copy_from_slice(row.root.as_slice());
        out.object_rotation.push(row.object_rotation);
        t += 1;
    });
    out
}

/// The human rows of the frames being integrated (cross-offsets need the root and the pelvis).
#[derive(Debug, Clone, Copy)]
pub struct HumanRows<'a> {
    pub pose: &'a [[f64; 72]],
    pub joints: &'a [[f64; 72]],
}

/// Turns object rows (one segment, in `encoding`) back into absolute rotation vectors and
/// translations, from the absolute pose of the segment's first frame. Cross-offsets need the
/// human rows of the same frames (`pose` for the root, `joints` for the pelvis).
pub fn integrate_object(
    encoding: Encoding,
    first: (Vec3, Vec3),
    rotation_rows: &[Vec3],
    translation_rows: &[Vec3],
    human: Option<HumanRows<'_>>,
) -> (Vec<Vec3>, Vec<Vec3>) {
    let rot: RotationOffset = encoding.rotation.into();
    match encoding.system {
        CoordinateSystem::Absolute => (rotation_rows.to_vec(), translation_rows.to_vec()),
        CoordinateSystem::Offsets | CoordinateSystem::CrossOffsets => {
            let (mut dr, mut dt) = (rotation_rows[1..].to_vec(), translation_rows[1..].to_vec());
            if encoding.system == CoordinateSystem::CrossOffsets {
                let HumanRows { pose, joints } = human.expect("cross-offsets need the human rows");
                dr = rot
                    .uncross(&dr, &joint_triples(&pose[1..], 0))
                    .expect("same length");
                dt = offsets::uncross_translation(&dt, &joint_triples(&joints[1..], 0))
                    .expect("same length");
            }
            let r = rot.integrate(&first.0, &dr);
            let t = offsets::integrate_differences(&first.1, &dt);
            (r, t)
        }
    }
}

/// The angle between two rotation vectors' rotations (for checks).
pub fn rotation_gap(a: &Vec3, b: &Vec3) -> f64 {
    rotation::angle_between(&rotation::exp(a), &rotation::exp(b))
}
