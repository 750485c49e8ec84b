//! The nearest-neighbour baseline, in the spirit of Object pop-up: for each window, the
//! training window whose human motion is closest (squared L2 over every frame's normalised pose
//! and joint rows) lends its object rows, which are integrated as the network's would be, with
//! the same given frames and resets. It sees no object context, so it shows what the human
//! motion alone says about the object.

use h2oca_data::coords::{self, Features};
use h2oca_data::view::Track;
use h2oca_data::windows::{WindowSet, WindowSpec, Windows};
use h2oca_model::burn::prelude::*;
use h2oca_model::weights::Inputs;

use crate::baselines::chain_starts;
use crate::{Mode, PredictedRow, Trajectory, integrate_all};

/// Queries per distance matrix (bounds its memory).
const CHUNK: usize = 256;

pub struct NearestNeighbour {
    train: WindowSet,
    inputs: Inputs,
    /// Training descriptors, transposed: `[D, N]`, and their squared norms `[1, N]`.
    descriptors_t: Tensor<2>,
    norms: Tensor<2>,
    device: Device,
}

/// Each window's human rows, normalised and flattened: `[B, width * (pose + joints)]`.
fn descriptors(windows: &Windows, inputs: &Inputs, device: &Device) -> Tensor<2> {
    let mut human = Windows {
        width: windows.width,
        pose: windows.pose.clone(),
        joints: windows.joints.clone(),
        ..Windows::default()
    };
    inputs.normaliser.apply(&mut human);
    let (b, w) = (windows.len(), windows.width);
    let pose = Tensor::<1>::from_floats(human.pose.as_slice(), device).reshape([b, w * 72]);
    let joints = Tensor::<1>::from_floats(human.joints.as_slice(), device).reshape([b, w * 72]);
    Tensor::cat(vec![pose, joints], 1)
}

impl NearestNeighbour {
    /// Indexes the windows of `train` (in the encoding and normalisation of `inputs`).
    pub fn new(train: WindowSet, inputs: Inputs, device: &Device) -> Self {
        let d = descriptors(&train.all(), &inputs, device);
        let norms = d.clone().powf_scalar(2.0).sum_dim(1).transpose();
        Self {
            descriptors_t: d.transpose(),
            norms,
            train,
            inputs,
            device: device.clone(),
        }
    }

    /// The training window nearest to each of `windows`.
    fn nearest(&self, windows: &Windows) -> Vec<usize> {
        let q = descriptors(windows, &self.inputs, &self.device);
        // |q - n|^2 = |q|^2 + |n|^2 - 2 q.n; |q|^2 does not change the argmin.
        let scores = self.norms.clone() - q.matmul(self.descriptors_t.clone()) * 2.0;
        scores
            .argmin(1)
            .into_data()
            .iter::<i64>()
            .map(|i| i as usize)
            .collect()
    }

    /// The training window nearest to each window of `tracks`, `visible` frames given and
    /// `masked` predicted per window, as the network's tracker cuts them. The search reads
    /// the human alone, so one serves every mode ([`NearestNeighbour::track`]).
    pub fn neighbours(&self, tracks: &[Track], visible: usize, masked: usize) -> Neighbours {
        let encoding = self.inputs.encoding;
        let spec = WindowSpec {
            width: visible + masked,
            masked,
            stride: 1,
        };
        let features: Vec<Features> = tracks
            .iter()
            .map(|t| coords::features(t, encoding))
            .collect();
        let set = WindowSet::build(&features, encoding.system, spec);
        let ids: Vec<usize> = (0..set.len()).collect();
        let mut nearest = Vec::with_capacity(set.len());
        for chunk in ids.chunks(CHUNK) {
            nearest.extend(self.nearest(&set.batch(chunk)));
        }
        Neighbours {
            spec,
            features,
            set,
            nearest,
        }
    }

    /// The trajectories of `tracks` in `mode`, each window's object rows lent by its
    /// neighbour (`found`, of these tracks) and integrated with the mode's resets.
    pub fn track(&self, tracks: &[Track], found: &Neighbours, mode: Mode) -> Vec<Trajectory> {
        let Neighbours {
            spec,
            features,
            set,
            nearest,
        } = found;
        let (visible, masked) = (spec.width - spec.masked, spec.masked);
        let run_ends: std::collections::HashSet<usize> =
            set.runs().iter().map(|r| r.end - 1).collect();
        let mut rows: Vec<Vec<Option<PredictedRow>>> =
            tracks.iter().map(|t| vec![None; t.len()]).collect();
        let starts: Vec<Vec<Option<usize>>> = tracks
            .iter()
            .map(|t| chain_starts(t, visible, masked, mode))
            .collect();
        for (w, &n) in nearest.iter().enumerate() {
            let origin = set.origin(w);
            let lent = self.train.batch(&[n]);
            let last = if run_ends.contains(&w) {
                spec.width
            } else {
                visible + 1
            };
            for pos in visible..last {
                let frame = origin.start + pos;
                let at = pos * 3;
                let v = |x: &[f32]| {
                    h2oca_geometry::Vec3::new(x[at] as f64, x[at + 1] as f64, x[at + 2] as f64)
                };
                rows[origin.track][frame] = Some(PredictedRow {
                    rotation: v(&lent.object_rotation),
                    translation: v(&lent.object_translation),
                    from_truth: starts[origin.track][frame] == Some(frame),
                });
            }
        }
        integrate_all(self.inputs.encoding, tracks, features, &rows)
    }
}

/// What [`NearestNeighbour::neighbours`] found for a set of tracks: their windows and each
/// one's nearest training window.
pub struct Neighbours {
    spec: WindowSpec,
    features: Vec<Features>,
    set: WindowSet,
    nearest: Vec<usize>,
}
