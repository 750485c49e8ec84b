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

/// Offsets along a sequence, restarting at zero at every segment start: row `t` is
/// `step(row t-1, row t)`.
fn offsets_by_segment<T: Copy>(
    values: &[T],
    segments: &[std::ops::Range<usize>],
    zero: T,
    step: impl Fn(&T, &T) -> T,
) -> Vec<T> {
    let mut out = vec![zero; values.len()];
    for seg in segments {
        for t in seg.start + 1..seg.end {
            out[t] = step(&values[t - 1], &values[t]);
        }
    }
    out
}

fn triple(row: &[f64; 72], j: usize) -> Vec3 {
    Vec3::new(row[3 * j], row[3 * j + 1], row[3 * j + 2])
}

fn joint_triples(rows: &[[f64; 72]], j: usize) -> Vec<Vec3> {
    rows.iter().map(|r| triple(r, j)).collect()
}

/// Row offsets of 24 triples: rotations by `rot`, or plain differences when `rot` is `None`.
fn row_offsets(
    rows: &[[f64; 72]],
    segments: &[std::ops::Range<usize>],
    rot: Option<RotationOffset>,
) -> Vec<[f64; 72]> {
    offsets_by_segment(rows, segments, [0.0; 72], |prev, next| {
        let mut out = [0.0; 72];
        match rot {
            None | Some(RotationOffset::Componentwise) => {
                for ((o, a), b) in out.iter_mut().zip(next).zip(prev) {
                    *o = a - b;
                }
            }
            Some(r) => {
                for j in 0..JOINTS {
                    let d = r.step(&triple(prev, j), &triple(next, j));
                    out[3 * j..3 * j + 3].copy_from_slice(d.as_slice());
                }
            }
        }
        out
    })
}

/// The rows of `track` in `encoding`.
pub fn features(track: &Track, encoding: Encoding) -> Features {
    let rot: RotationOffset = encoding.rotation.into();
    let joints: Vec<[f64; 72]> = track
        .joints
        .iter()
        .map(|js| {
            let mut row = [0.0; 72];
            for (k, p) in js.iter().enumerate() {
                row[3 * k..3 * k + 3].copy_from_slice(p.as_slice());
            }
            row
        })
        .collect();
    let object_rotation = track.object_axis_angles();
    let object_translation = track.object_translations();
    let segments = track.segments.clone();
    if encoding.system == CoordinateSystem::Absolute {
        return Features {
            pose: track.pose.clone(),
            joints,
            object_rotation,
            object_translation,
            segments,
        };
    }
    let zero = Vec3::zeros();
    let pose = row_offsets(&track.pose, &segments, Some(rot));
    let joints = row_offsets(&joints, &segments, None);
    let mut obj_rot = offsets_by_segment(&object_rotation, &segments, zero, |a, b| rot.step(a, b));
    let mut obj_trans = offsets_by_segment(&object_translation, &segments, zero, |a, b| b - a);
    if encoding.system == CoordinateSystem::CrossOffsets {
        let root = joint_triples(&pose, 0);
        let pelvis = joint_triples(&joints, 0);
        obj_rot = rot.cross(&obj_rot, &root).expect("same length");
        obj_trans = offsets::cross_translation(&obj_trans, &pelvis).expect("same length");
    }
    Features {
        pose,
        joints,
        object_rotation: obj_rot,
        object_translation: obj_trans,
        segments,
    }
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
