//! Coordinate systems (thesis §3.3): absolute values, frame-to-frame offsets, and
//! cross-offsets (the object's offsets relative to the human's).
//!
//! [`Features`] holds one row per frame of a track. In the offset systems row `t` is the change
//! from frame `t - 1`, and the first row of every segment is zero (there is nothing before it),
//! which is also the original's first window row. [`integrate_object`] turns object rows back
//! into absolute poses, exactly.

use h2oca_geometry::offsets::{self, RotationOffset};
use h2oca_geometry::{Vec3, rotation};
use serde::{Deserialize, Serialize};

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

/// One frame's rows: the fields of [`Features`] at one index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameRow {
    pub pose: [f64; 72],
    pub joints: [f64; 72],
    pub object_rotation: Vec3,
    pub object_translation: Vec3,
}

impl Default for FrameRow {
    fn default() -> Self {
        Self {
            pose: [0.0; 72],
            joints: [0.0; 72],
            object_rotation: Vec3::zeros(),
            object_translation: Vec3::zeros(),
        }
    }
}

/// Calls `f` with the rows of `track` in `encoding`, frame by frame in order, in one reused
/// buffer: each frame's offsets need only its predecessor, so nothing of the track's size is
/// built (the window loader writes the rows straight into its f32 storage).
pub fn for_each_row(track: &Track, encoding: Encoding, mut f: impl FnMut(&FrameRow)) {
    let rot: RotationOffset = encoding.rotation.into();
    // Frames with a predecessor in their segment; the others' offset rows stay zero.
    let mut has_previous = vec![false; track.len()];
    for seg in &track.segments {
        has_previous[(seg.start + 1).min(seg.end)..seg.end].fill(true);
    }
    let mut row = FrameRow::default();
    let mut previous_rotation = Vec3::zeros();
    for (t, pose) in track.pose.iter().enumerate() {
        let rotation = track.object_pose[t].axis_angle();
        let translation = track.object_pose[t].translation;
        if encoding.system == CoordinateSystem::Absolute {
            row.pose = *pose;
            for (k, p) in track.joints[t].iter().enumerate() {
                row.joints[3 * k..3 * k + 3].copy_from_slice(p.as_slice());
            }
            row.object_rotation = rotation;
            row.object_translation = translation;
        } else if !has_previous[t] {
            row = FrameRow::default();
        } else {
            let previous = &track.pose[t - 1];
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
            for (k, (a, b)) in track.joints[t].iter().zip(&track.joints[t - 1]).enumerate() {
                row.joints[3 * k..3 * k + 3].copy_from_slice((a - b).as_slice());
            }
            row.object_rotation = rot.step(&previous_rotation, &rotation);
            row.object_translation = translation - track.object_pose[t - 1].translation;
            if encoding.system == CoordinateSystem::CrossOffsets {
                // Relative to the root's rotation offset and the pelvis's displacement.
                row.object_rotation = rot.cross_one(&row.object_rotation, &triple(&row.pose, 0));
                row.object_translation = RotationOffset::Componentwise
                    .cross_one(&row.object_translation, &triple(&row.joints, 0));
            }
        }
        previous_rotation = rotation;
        f(&row);
    }
}

/// The rows of `track` in `encoding`.
pub fn features(track: &Track, encoding: Encoding) -> Features {
    let n = track.len();
    let mut out = Features {
        pose: Vec::with_capacity(n),
        joints: Vec::with_capacity(n),
        object_rotation: Vec::with_capacity(n),
        object_translation: Vec::with_capacity(n),
        segments: track.segments.clone(),
    };
    for_each_row(track, encoding, |row| {
        out.pose.push(row.pose);
        out.joints.push(row.joints);
        out.object_rotation.push(row.object_rotation);
        out.object_translation.push(row.object_translation);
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
