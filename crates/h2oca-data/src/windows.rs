//! Sliding windows over tracks: the model's inputs `[B, 12, 72]` pose, `[B, 12, 72]` joints,
//! `[B, 12, 3]` object rotation and `[B, 12, 3]` object translation, `[B, 12, 9]` anchor
//! inputs, f32, row-major, and `[B, 12]` anchors (what moved the object to each frame).
//!
//! Every start `s` with `s + width <= segment length` is used, stride 1 by default, so no
//! window is lost at the end (the original skipped the last one). Windows never cross a gap
//! in the frames. In the offset systems the first row of every window is zero, as in the
//! original: the window starts from nothing it knows of.
//!
//! A [`WindowSet`] keeps each frame's row once and cuts windows out of them on demand
//! ([`WindowSet::batch`]), so stride-1 windows cost no more memory than the frames; the rows
//! a camera only rotates (joints, object translation) or leaves alone (the pose below the root)
//! are stored once per sequence, in the world, and moved into each camera as a batch is cut.

use serde::{Deserialize, Serialize};

use std::ops::Range;

use h2oca_geometry::{RigidTransform, Vec3};

use crate::anchors::{ANCHOR_INPUTS, Anchor};
use crate::calib::Camera;
use crate::coords::{self, CoordinateSystem, Encoding, Features, Motion, SharedRow, ViewRow};
use crate::view::{Track, WorldMotion};

/// Window geometry: `width` frames, of which the last `masked` are to be predicted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct WindowSpec {
    pub width: usize,
    pub masked: usize,
    pub stride: usize,
}

impl Default for WindowSpec {
    fn default() -> Self {
        Self {
            width: 12,
            masked: 4,
            stride: 1,
        }
    }
}

impl WindowSpec {
    /// Starts of the windows that fit in a run of `len` frames.
    pub fn starts(&self, len: usize) -> impl Iterator<Item = usize> + use<> {
        let last = len.checked_sub(self.width);
        (0..=last.unwrap_or(0))
            .step_by(self.stride.max(1))
            .filter(move |_| last.is_some())
    }
}

/// Where a window comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct WindowOrigin {
    /// Index of the track, in the order they were pushed.
    pub track: usize,
    /// The window's first frame in the track.
    pub start: usize,
}

/// A batch of windows as model inputs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Windows {
    pub width: usize,
    pub pose: Vec<f32>,
    pub joints: Vec<f32>,
    pub object_rotation: Vec<f32>,
    pub object_translation: Vec<f32>,
    pub anchor_inputs: Vec<f32>,
    /// [`Anchor::index`] of each frame.
    pub anchors: Vec<u8>,
    pub origin: Vec<WindowOrigin>,
}

impl Windows {
    fn columns_mut(&mut self) -> [&mut Vec<f32>; 5] {
        [
            &mut self.pose,
            &mut self.joints,
            &mut self.object_rotation,
            &mut self.object_translation,
            &mut self.anchor_inputs,
        ]
    }

    pub fn len(&self) -> usize {
        self.origin.len()
    }

    pub fn is_empty(&self) -> bool {
        self.origin.is_empty()
    }

    /// Adds `other`'s windows (of the same width) after these.
    pub fn append(&mut self, other: &Windows) {
        assert_eq!(self.width, other.width, "windows of another width");
        self.pose.extend_from_slice(&other.pose);
        self.joints.extend_from_slice(&other.joints);
        self.object_rotation
            .extend_from_slice(&other.object_rotation);
        self.object_translation
            .extend_from_slice(&other.object_translation);
        self.anchor_inputs.extend_from_slice(&other.anchor_inputs);
        self.anchors.extend_from_slice(&other.anchors);
        self.origin.extend_from_slice(&other.origin);
    }
}

/// The rows of one sequence's frames that its cameras share (see [`SharedRow`]), f32.
#[derive(Debug, Clone, Default)]
struct Shared {
    pose: Vec<f32>,
    joints: Vec<f32>,
    object_translation: Vec<f32>,
    anchor_inputs: Vec<f32>,
    anchors: Vec<u8>,
    /// Whether each row starts a segment (zero in the offset systems).
    segment_start: Vec<bool>,
}

impl Shared {
    fn len(&self) -> usize {
        self.segment_start.len()
    }

    #[inline]
    fn push_row(&mut self, row: &SharedRow) {
        extend_f32(&mut self.pose, &row.pose);
        extend_f32(&mut self.joints, &row.joints);
        extend_f32(
            &mut self.object_translation,
            row.object_translation.as_slice(),
        );
        extend_f32(&mut self.anchor_inputs, &row.anchor_inputs);
        self.anchors.push(row.anchor as u8);
    }
}

/// One track: a sequence's shared rows seen through a rigid change of frame, with its own root
/// and object rotation rows.
#[derive(Debug, Clone)]
struct View {
    shared: usize,
    /// The change of frame, row-major: `x -> A x + b` on joint and translation rows (`b` is
    /// zero but in absolute coordinates).
    rotation: [f64; 9],
    shift: [f64; 3],
    root: Vec<f32>,
    object_rotation: Vec<f32>,
}

impl View {
    fn len(&self) -> usize {
        self.root.len() / 3
    }

    #[inline]
    fn push_row(&mut self, row: &ViewRow) {
        extend_f32(&mut self.root, row.root.as_slice());
        extend_f32(&mut self.object_rotation, row.object_rotation.as_slice());
    }

    /// Writes rows `rows` of this view, as model inputs, to the ends of `out`'s four tensors.
    fn extend(&self, shared: &Shared, rows: Range<usize>, out: &mut Windows) {
        for r in rows {
            let pose = &shared.pose[r * 72..(r + 1) * 72];
            out.pose.extend_from_slice(&self.root[r * 3..(r + 1) * 3]);
            out.pose.extend_from_slice(&pose[3..]);
            for p in shared.joints[r * 72..(r + 1) * 72].chunks_exact(3) {
                out.joints.extend(self.moved(p));
            }
            out.object_rotation
                .extend_from_slice(&self.object_rotation[r * 3..(r + 1) * 3]);
            out.object_translation
                .extend(self.moved(&shared.object_translation[r * 3..(r + 1) * 3]));
            out.anchor_inputs.extend_from_slice(
                &shared.anchor_inputs[r * ANCHOR_INPUTS..(r + 1) * ANCHOR_INPUTS],
            );
            out.anchors.push(shared.anchors[r]);
        }
    }

    fn moved(&self, p: &[f32]) -> [f32; 3] {
        let (a, [x, y, z]) = (&self.rotation, [p[0], p[1], p[2]].map(f64::from));
        std::array::from_fn(|i| {
            (a[3 * i] * x + a[3 * i + 1] * y + a[3 * i + 2] * z + self.shift[i]) as f32
        })
    }
}

/// A window: where it comes from, its view and its first row.
#[derive(Debug, Clone, Copy)]
struct Slot {
    origin: WindowOrigin,
    view: usize,
    row: usize,
}

/// The rows of every frame of some tracks, and the windows they hold. A sequence's cameras
/// share the rows no camera changes, so a set holds little more than one camera's worth of
/// rows per sequence; sets join without copying their rows.
#[derive(Debug, Clone)]
pub struct WindowSet {
    spec: WindowSpec,
    encoding_system: CoordinateSystem,
    shared: Vec<Shared>,
    views: Vec<View>,
    windows: Vec<Slot>,
}

impl PartialEq for WindowSet {
    /// The same windows with the same contents, however the rows are stored.
    fn eq(&self, other: &Self) -> bool {
        self.spec == other.spec
            && self.encoding_system == other.encoding_system
            && self.tracks() == other.tracks()
            && self.len() == other.len()
            && self.all() == other.all()
            && self.informative_rows() == other.informative_rows()
    }
}

impl WindowSet {
    pub fn new(system: CoordinateSystem, spec: WindowSpec) -> Self {
        Self {
            spec,
            encoding_system: system,
            shared: Vec::new(),
            views: Vec::new(),
            windows: Vec::new(),
        }
    }

    /// Builds the set of `tracks` in one go.
    pub fn build(tracks: &[Features], system: CoordinateSystem, spec: WindowSpec) -> Self {
        let mut set = Self::new(system, spec);
        for f in tracks {
            set.push(f);
        }
        set
    }

    /// Adds one track's rows and windows.
    pub fn push(&mut self, f: &Features) {
        self.push_shared(f.len(), &f.segments, |store| {
            for t in 0..f.len() {
                store.push_row(&SharedRow {
                    pose: f.pose[t],
                    joints: f.joints[t],
                    object_translation: f.object_translation[t],
                    anchor_inputs: f.anchor_inputs[t],
                    anchor: f.anchors[t],
                });
            }
        });
        self.push_view(&RigidTransform::identity(), &f.segments, |view| {
            for t in 0..f.len() {
                view.push_row(&ViewRow {
                    root: Vec3::new(f.pose[t][0], f.pose[t][1], f.pose[t][2]),
                    object_rotation: f.object_rotation[t],
                });
            }
        });
    }

    /// Adds one track's rows in `encoding` (whose system must be the set's) and its windows,
    /// as `push(&features(track, encoding))` without the f64 copy of the track in between.
    pub fn push_track(&mut self, track: &Track, encoding: Encoding) {
        self.push_shared_rows(track.motion(), encoding);
        let roots: Vec<Vec3> = track
            .pose
            .iter()
            .map(|p| Vec3::new(p[0], p[1], p[2]))
            .collect();
        let objects = track.object_axis_angles();
        self.push_view(&RigidTransform::identity(), &track.segments, |view| {
            coords::for_each_view_row(&roots, &objects, &track.segments, encoding, |row| {
                view.push_row(row)
            });
        });
    }

    /// Adds the tracks of `motion` seen from each of `cameras`, in that order, as
    /// `push_track(&motion.in_camera(c), encoding)` for each, with the rows that no camera
    /// changes computed and stored once.
    pub fn push_cameras(
        &mut self,
        motion: &WorldMotion<'_>,
        cameras: &[Camera],
        encoding: Encoding,
    ) {
        let world = motion.motion();
        self.push_shared_rows(world, encoding);
        for camera in cameras {
            let (camera_from_world, roots, objects) = motion.camera_rotations(camera);
            self.push_view(&camera_from_world, world.segments, |view| {
                coords::for_each_view_row(&roots, &objects, world.segments, encoding, |row| {
                    view.push_row(row)
                });
            });
        }
    }

    fn push_shared_rows(&mut self, motion: Motion<'_>, encoding: Encoding) {
        assert_eq!(
            self.encoding_system, encoding.system,
            "rows of another system"
        );
        self.push_shared(motion.len(), motion.segments, |store| {
            coords::for_each_shared_row(motion, encoding, |row| store.push_row(row));
        });
    }

    /// Adds `n` shared rows, which `rows` pushes to the store in order.
    fn push_shared(&mut self, n: usize, segments: &[Range<usize>], rows: impl FnOnce(&mut Shared)) {
        let mut store = Shared {
            pose: Vec::with_capacity(n * 72),
            joints: Vec::with_capacity(n * 72),
            object_translation: Vec::with_capacity(n * 3),
            anchor_inputs: Vec::with_capacity(n * ANCHOR_INPUTS),
            anchors: Vec::with_capacity(n),
            segment_start: vec![false; n],
        };
        rows(&mut store);
        assert_eq!(store.pose.len(), n * 72, "one row per frame");
        for seg in segments {
            store.segment_start[seg.start] = true;
        }
        self.shared.push(store);
    }

    /// Adds a track over the last shared rows, seen through `frame_from_rows`, with the view
    /// rows that `rows` pushes to it in order, and the windows of `segments`.
    fn push_view(
        &mut self,
        frame_from_rows: &RigidTransform,
        segments: &[Range<usize>],
        rows: impl FnOnce(&mut View),
    ) {
        let shared = self.shared.len() - 1;
        let n = self.shared[shared].len();
        let a = frame_from_rows.rotation;
        let absolute = self.encoding_system == CoordinateSystem::Absolute;
        let mut view = View {
            shared,
            rotation: std::array::from_fn(|k| a[(k / 3, k % 3)]),
            shift: if absolute {
                frame_from_rows.translation.into()
            } else {
                [0.0; 3]
            },
            root: Vec::with_capacity(n * 3),
            object_rotation: Vec::with_capacity(n * 3),
        };
        rows(&mut view);
        assert_eq!(view.len(), n, "one view row per frame");
        let index = self.views.len();
        for seg in segments {
            for s in self.spec.starts(seg.len()) {
                let start = seg.start + s;
                self.windows.push(Slot {
                    origin: WindowOrigin {
                        track: index,
                        start,
                    },
                    view: index,
                    row: start,
                });
            }
        }
        self.views.push(view);
    }

    /// Joins sets in order (as [`Self::append`] one after the other).
    pub fn concat(system: CoordinateSystem, spec: WindowSpec, parts: Vec<WindowSet>) -> Self {
        let mut out = Self::new(system, spec);
        out.windows
            .reserve_exact(parts.iter().map(|p| p.len()).sum());
        for part in parts {
            out.append(part);
        }
        out
    }

    /// Moves `other`'s tracks and windows to the end of this set (same spec and system); its
    /// rows are moved, not copied.
    pub fn append(&mut self, other: WindowSet) {
        assert!(
            self.spec == other.spec && self.encoding_system == other.encoding_system,
            "window sets of different kinds"
        );
        let (shared, views) = (self.shared.len(), self.views.len());
        self.shared.extend(other.shared);
        self.views.extend(other.views.into_iter().map(|v| View {
            shared: v.shared + shared,
            ..v
        }));
        self.windows.extend(other.windows.into_iter().map(|w| Slot {
            origin: WindowOrigin {
                track: w.origin.track + views,
                start: w.origin.start,
            },
            view: w.view + views,
            row: w.row,
        }));
    }

    /// The set's first `n` windows, with only the rows they read: a sample that keeps the
    /// tracks' chains whole (to time a training on).
    pub fn first(&self, n: usize) -> WindowSet {
        let windows = self.windows[..n.min(self.windows.len())].to_vec();
        let views = windows.iter().map(|w| w.view + 1).max().unwrap_or(0);
        let shared = self.views[..views]
            .iter()
            .map(|v| v.shared + 1)
            .max()
            .unwrap_or(0);
        WindowSet {
            spec: self.spec,
            encoding_system: self.encoding_system,
            shared: self.shared[..shared].to_vec(),
            views: self.views[..views].to_vec(),
            windows,
        }
    }

    pub fn len(&self) -> usize {
        self.windows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.windows.is_empty()
    }

    /// How many tracks the set was built from.
    pub fn tracks(&self) -> usize {
        self.views.len()
    }

    /// How many frames its tracks hold (each camera's counted).
    pub fn frames(&self) -> usize {
        self.views.iter().map(View::len).sum()
    }

    pub fn spec(&self) -> WindowSpec {
        self.spec
    }

    /// Whether each window's first row is zero (the offset systems: no previous frame).
    pub fn zero_first(&self) -> bool {
        self.encoding_system != CoordinateSystem::Absolute
    }

    /// The maximal runs of windows that follow one another frame by frame (same track and
    /// segment, starts one apart): the chains a recursive rollout walks. With a stride above 1
    /// every window is a run of its own.
    pub fn runs(&self) -> Vec<std::ops::Range<usize>> {
        let mut runs = Vec::new();
        let mut first = 0;
        for i in 1..=self.windows.len() {
            let follows = i < self.windows.len() && {
                let (a, b) = (self.windows[i - 1], self.windows[i]);
                a.origin.track == b.origin.track
                    && b.origin.start == a.origin.start + 1
                    && b.view == a.view
                    && b.row == a.row + 1
            };
            if !follows {
                runs.push(first..i);
                first = i;
            }
        }
        runs.retain(|r| !r.is_empty());
        runs
    }

    pub fn origin(&self, window: usize) -> WindowOrigin {
        self.windows[window].origin
    }

    /// The windows `indices` as model inputs.
    pub fn batch(&self, indices: &[usize]) -> Windows {
        let w = self.spec.width;
        let mut out = Windows {
            width: w,
            pose: Vec::with_capacity(indices.len() * w * 72),
            joints: Vec::with_capacity(indices.len() * w * 72),
            object_rotation: Vec::with_capacity(indices.len() * w * 3),
            object_translation: Vec::with_capacity(indices.len() * w * 3),
            anchor_inputs: Vec::with_capacity(indices.len() * w * ANCHOR_INPUTS),
            anchors: Vec::with_capacity(indices.len() * w),
            origin: Vec::with_capacity(indices.len()),
        };
        let zero_first = self.zero_first();
        for &i in indices {
            let Slot { origin, view, row } = self.windows[i];
            let view = &self.views[view];
            let shared = &self.shared[view.shared];
            if zero_first {
                for (dst, c) in out
                    .columns_mut()
                    .into_iter()
                    .zip([72, 72, 3, 3, ANCHOR_INPUTS])
                {
                    dst.extend(std::iter::repeat_n(0.0, c));
                }
                out.anchors.push(Anchor::Still as u8);
                view.extend(shared, row + 1..row + w, &mut out);
            } else {
                view.extend(shared, row..row + w, &mut out);
            }
            out.origin.push(origin);
        }
        out
    }

    /// Every window, in order.
    pub fn all(&self) -> Windows {
        self.batch(&(0..self.len()).collect::<Vec<_>>())
    }

    /// Every track's rows that carry information: all of them in absolute coordinates; in the
    /// offset systems all but each segment's first (always zero). For normalisation statistics.
    pub fn informative_rows(&self) -> Windows {
        let mut out = Windows {
            width: 1,
            ..Windows::default()
        };
        let zero_first = self.zero_first();
        for view in &self.views {
            let shared = &self.shared[view.shared];
            for r in 0..shared.len() {
                if !(zero_first && shared.segment_start[r]) {
                    view.extend(shared, r..r + 1, &mut out);
                }
            }
        }
        out
    }
}

fn extend_f32(rows: &mut Vec<f32>, values: &[f64]) {
    rows.extend(values.iter().map(|&x| x as f32));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn appended_sets_equal_one_built_set() {
        use crate::coords::Features;
        use h2oca_geometry::Vec3;
        let track = |n: usize, k: f64| Features {
            pose: (0..n).map(|t| [t as f64 * k; 72]).collect(),
            joints: (0..n).map(|t| [t as f64 + k; 72]).collect(),
            object_rotation: vec![Vec3::new(k, 0.0, 0.0); n],
            object_translation: (0..n).map(|t| Vec3::new(0.0, t as f64, k)).collect(),
            anchor_inputs: (0..n).map(|t| [t as f64 - k; ANCHOR_INPUTS]).collect(),
            anchors: vec![Anchor::Free; n],
            segments: vec![0..n / 2, n / 2..n],
        };
        let (a, b) = (track(30, 1.0), track(40, 2.0));
        let spec = WindowSpec::default();
        let whole = WindowSet::build(&[a.clone(), b.clone()], CoordinateSystem::Offsets, spec);
        let mut parts = WindowSet::build(&[a], CoordinateSystem::Offsets, spec);
        parts.append(WindowSet::build(&[b], CoordinateSystem::Offsets, spec));
        assert_eq!(parts, whole);
        assert_eq!(whole.len(), (15 - 11) * 2 + (20 - 11) * 2);
        assert_eq!((whole.tracks(), whole.frames()), (2, 70));
        // One run per segment: 4, 4, 9 and 9 windows.
        let lens: Vec<usize> = whole.runs().iter().map(|r| r.len()).collect();
        assert_eq!(lens, vec![4, 4, 9, 9]);
        assert_eq!(whole.runs().last().unwrap().end, whole.len());
        // The first windows alone: those of the first track and one of the second, read from
        // their own rows only.
        let sample = whole.first(9);
        assert_eq!((sample.len(), sample.tracks()), (9, 2));
        assert_eq!(sample.all(), whole.batch(&(0..9).collect::<Vec<_>>()));
        assert_eq!(whole.first(8).tracks(), 1);
        assert_eq!(whole.first(1000), whole);
    }

    #[test]
    fn every_start_is_used() {
        let spec = WindowSpec::default();
        assert_eq!(spec.starts(12).collect::<Vec<_>>(), vec![0]);
        assert_eq!(spec.starts(14).collect::<Vec<_>>(), vec![0, 1, 2]);
        assert_eq!(spec.starts(11).count(), 0);
        let strided = WindowSpec { stride: 12, ..spec };
        assert_eq!(strided.starts(36).collect::<Vec<_>>(), vec![0, 12, 24]);
    }
}
