//! Sliding windows over tracks: the model's inputs `[B, 12, 72]` pose, `[B, 12, 72]` joints,
//! `[B, 12, 3]` object rotation and `[B, 12, 3]` object translation, f32, row-major.
//!
//! Every start `s` with `s + width <= segment length` is used, stride 1 by default, so no
//! window is lost at the end (the original skipped the last one). Windows never cross a gap
//! in the frames. In the offset systems the first row of every window is zero, as in the
//! original: the window starts from nothing it knows of.
//!
//! A [`WindowSet`] keeps each frame's row once and cuts windows out of them on demand
//! ([`WindowSet::batch`]), so stride-1 windows cost no more memory than the frames.

use serde::{Deserialize, Serialize};

use std::ops::Range;

use crate::coords::{self, CoordinateSystem, Encoding, Features, FrameRow};
use crate::view::Track;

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
    pub origin: Vec<WindowOrigin>,
}

impl Windows {
    fn columns_mut(&mut self) -> [&mut Vec<f32>; 4] {
        [
            &mut self.pose,
            &mut self.joints,
            &mut self.object_rotation,
            &mut self.object_translation,
        ]
    }

    pub fn len(&self) -> usize {
        self.origin.len()
    }

    pub fn is_empty(&self) -> bool {
        self.origin.is_empty()
    }
}

/// The f32 rows of the frames of some tracks, stored together.
#[derive(Debug, Clone, Default)]
struct Rows {
    pose: Vec<f32>,
    joints: Vec<f32>,
    object_rotation: Vec<f32>,
    object_translation: Vec<f32>,
    /// Whether each row starts a segment (zero in the offset systems).
    segment_start: Vec<bool>,
}

impl Rows {
    fn len(&self) -> usize {
        self.segment_start.len()
    }

    /// The four row arrays with their widths, in [`Windows::columns_mut`]'s order.
    fn columns(&self) -> [(&[f32], usize); 4] {
        [
            (&self.pose, 72),
            (&self.joints, 72),
            (&self.object_rotation, 3),
            (&self.object_translation, 3),
        ]
    }
}

/// A window: where it comes from, and its first row (chunk, row in the chunk).
#[derive(Debug, Clone, Copy)]
struct Slot {
    origin: WindowOrigin,
    chunk: usize,
    row: usize,
}

/// The rows of every frame of some tracks, and the windows they hold. Sets join without
/// copying their rows: each keeps its own chunk.
#[derive(Debug, Clone)]
pub struct WindowSet {
    spec: WindowSpec,
    zero_first: bool,
    tracks: usize,
    chunks: Vec<Rows>,
    windows: Vec<Slot>,
}

impl PartialEq for WindowSet {
    /// The same windows with the same contents, however the rows are chunked.
    fn eq(&self, other: &Self) -> bool {
        self.spec == other.spec
            && self.zero_first == other.zero_first
            && self.tracks == other.tracks
            && self.len() == other.len()
            && self.all() == other.all()
            && self.informative_rows() == other.informative_rows()
    }
}

impl WindowSet {
    pub fn new(system: CoordinateSystem, spec: WindowSpec) -> Self {
        Self {
            spec,
            zero_first: system != CoordinateSystem::Absolute,
            tracks: 0,
            chunks: Vec::new(),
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
        self.push_rows(f.len(), &f.segments, |sink| {
            for t in 0..f.len() {
                sink(&FrameRow {
                    pose: f.pose[t],
                    joints: f.joints[t],
                    object_rotation: f.object_rotation[t],
                    object_translation: f.object_translation[t],
                });
            }
        });
    }

    /// Adds one track's rows in `encoding` (whose system must be the set's) and its windows,
    /// as `push(&features(track, encoding))` without the f64 copy of the track in between.
    pub fn push_track(&mut self, track: &Track, encoding: Encoding) {
        debug_assert_eq!(
            self.zero_first,
            encoding.system != CoordinateSystem::Absolute
        );
        self.push_rows(track.len(), &track.segments, |sink| {
            coords::for_each_row(track, encoding, sink);
        });
    }

    /// Adds `n` rows, which `rows` hands to its sink in order, and the windows of `segments`.
    fn push_rows(
        &mut self,
        n: usize,
        segments: &[Range<usize>],
        rows: impl FnOnce(&mut dyn FnMut(&FrameRow)),
    ) {
        if self.chunks.is_empty() {
            self.chunks.push(Rows::default());
        }
        let chunk = self.chunks.len() - 1;
        let store = &mut self.chunks[chunk];
        let base = store.len();
        store.pose.reserve(n * 72);
        store.joints.reserve(n * 72);
        store.object_rotation.reserve(n * 3);
        store.object_translation.reserve(n * 3);
        rows(&mut |row| {
            extend_f32(&mut store.pose, &row.pose);
            extend_f32(&mut store.joints, &row.joints);
            extend_f32(&mut store.object_rotation, row.object_rotation.as_slice());
            extend_f32(
                &mut store.object_translation,
                row.object_translation.as_slice(),
            );
        });
        assert_eq!(store.pose.len(), (base + n) * 72, "one row per frame");
        let mut starts = vec![false; n];
        for seg in segments {
            starts[seg.start] = true;
            for s in self.spec.starts(seg.len()) {
                let start = seg.start + s;
                self.windows.push(Slot {
                    origin: WindowOrigin {
                        track: self.tracks,
                        start,
                    },
                    chunk,
                    row: base + start,
                });
            }
        }
        store.segment_start.extend(starts);
        self.tracks += 1;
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
            self.spec == other.spec && self.zero_first == other.zero_first,
            "window sets of different kinds"
        );
        let (chunks, tracks) = (self.chunks.len(), self.tracks);
        self.chunks.extend(other.chunks);
        self.windows.extend(other.windows.into_iter().map(|w| Slot {
            origin: WindowOrigin {
                track: w.origin.track + tracks,
                start: w.origin.start,
            },
            chunk: w.chunk + chunks,
            row: w.row,
        }));
        self.tracks += other.tracks;
    }

    pub fn len(&self) -> usize {
        self.windows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.windows.is_empty()
    }

    /// How many tracks the set was built from.
    pub fn tracks(&self) -> usize {
        self.tracks
    }

    /// How many frame rows it holds.
    pub fn frames(&self) -> usize {
        self.chunks.iter().map(Rows::len).sum()
    }

    pub fn spec(&self) -> WindowSpec {
        self.spec
    }

    /// Whether each window's first row is zero (the offset systems: no previous frame).
    pub fn zero_first(&self) -> bool {
        self.zero_first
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
                    && b.chunk == a.chunk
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
            origin: Vec::with_capacity(indices.len()),
        };
        for &i in indices {
            let Slot { origin, chunk, row } = self.windows[i];
            let rows = &self.chunks[chunk];
            for (dst, (src, c)) in out.columns_mut().into_iter().zip(rows.columns()) {
                if self.zero_first {
                    dst.extend(std::iter::repeat_n(0.0, c));
                    dst.extend_from_slice(&src[(row + 1) * c..(row + w) * c]);
                } else {
                    dst.extend_from_slice(&src[row * c..(row + w) * c]);
                }
            }
            out.origin.push(origin);
        }
        out
    }

    /// Every window, in order.
    pub fn all(&self) -> Windows {
        self.batch(&(0..self.len()).collect::<Vec<_>>())
    }

    /// The stored rows that carry information: all of them in absolute coordinates; in the
    /// offset systems all but each segment's first (always zero). For normalisation statistics.
    pub fn informative_rows(&self) -> Windows {
        let mut out = Windows {
            width: 1,
            ..Windows::default()
        };
        for rows in &self.chunks {
            for r in 0..rows.len() {
                if self.zero_first && rows.segment_start[r] {
                    continue;
                }
                for (dst, (src, c)) in out.columns_mut().into_iter().zip(rows.columns()) {
                    dst.extend_from_slice(&src[r * c..(r + 1) * c]);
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
