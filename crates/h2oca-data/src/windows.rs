//! Sliding windows over tracks: the model's inputs `[B, 12, 72]` pose, `[B, 12, 72]` joints,
//! `[B, 12, 3]` object rotation and `[B, 12, 3]` object translation, f32, row-major.
//!
//! Every start `s` with `s + width <= segment length` is used, stride 1 by default, so no
//! window is lost at the end (the original skipped the last one). Windows never cross a gap
//! in the frames. In the offset systems the first row of every window is zero, as in the
//! original: the window starts from nothing it knows of.

use serde::{Deserialize, Serialize};

use crate::coords::{CoordinateSystem, Features};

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
    /// Index of the track in the list given to [`build`].
    pub track: usize,
    /// The window's first frame in the track.
    pub start: usize,
}

/// A batch of windows.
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
    pub fn len(&self) -> usize {
        self.origin.len()
    }

    pub fn is_empty(&self) -> bool {
        self.origin.is_empty()
    }
}

/// Builds every window of every track (each track's features computed once, then sliced).
pub fn build(tracks: &[Features], system: CoordinateSystem, spec: WindowSpec) -> Windows {
    let count: usize = tracks
        .iter()
        .flat_map(|f| f.segments.iter().map(|s| spec.starts(s.len()).count()))
        .sum();
    let w = spec.width;
    let mut out = Windows {
        width: w,
        pose: Vec::with_capacity(count * w * 72),
        joints: Vec::with_capacity(count * w * 72),
        object_rotation: Vec::with_capacity(count * w * 3),
        object_translation: Vec::with_capacity(count * w * 3),
        origin: Vec::with_capacity(count),
    };
    let zero_first = system != CoordinateSystem::Absolute;
    for (ti, f) in tracks.iter().enumerate() {
        for seg in &f.segments {
            for start in spec.starts(seg.len()).map(|s| seg.start + s) {
                for t in start..start + w {
                    let keep = !(zero_first && t == start);
                    let cast = |x: &f64| if keep { *x as f32 } else { 0.0 };
                    out.pose.extend(f.pose[t].iter().map(cast));
                    out.joints.extend(f.joints[t].iter().map(cast));
                    out.object_rotation
                        .extend(f.object_rotation[t].iter().map(cast));
                    out.object_translation
                        .extend(f.object_translation[t].iter().map(cast));
                }
                out.origin.push(WindowOrigin { track: ti, start });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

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
