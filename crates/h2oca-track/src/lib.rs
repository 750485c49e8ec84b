//! The tracker (see `DESIGN.md` §2): object poses for every frame of a camera's view of a
//! sequence, from the person's motion and the object's ground truth in the first frames; the
//! baselines, the streaming tracker and its WebSocket server, and a load test of the server.
//!
//! The network predicts the object's row (in the coordinate system it was trained in) for the
//! first masked frame of each window: the window starting at `s` predicts frame `s + 8`, from
//! the human rows of frames `s..s+12` and the object rows of frames `s..s+8`. The first 8
//! frames of every gap-free segment are the given ground truth (hot initialisation, marked as
//! not predicted). The modes decide where the object context comes from:
//! - `next-N`: every N predicted frames the context and the absolute pose are reset to the
//!   ground truth of the frames before the one being predicted (N = 1 is the non-recursive
//!   next-frame evaluation, N = 4 next-4); in between, the model's own predictions feed back.
//!   The original reset to the target frame's own ground truth, one frame late (its bug B4).
//! - `recursive`: never reset.
//!
//! The last window of a segment also gives its last 3 frames (its masked positions 9-11), so
//! every frame has a pose. Predicted rows are integrated back into absolute poses the way the
//! coordinate system defines them (offsets summed or composed, cross-offsets uncrossed first).

pub mod baselines;
mod gated;
pub mod load;
pub mod neighbour;
pub mod server;
pub mod stream;

use std::fmt;
use std::str::FromStr;

pub use gated::{GATE_DIP, GATE_FRAMES, PUT_DOWN, TAKE_UP, UNEVEN_HANDS_M};
pub use h2oca_data::Trajectory;
use h2oca_data::coords::{self, CoordinateSystem, Encoding, Features, HumanRows};
use h2oca_data::view::Track;
use h2oca_data::windows::{WindowSet, WindowSpec, Windows};
use h2oca_geometry::Vec3;
use h2oca_model::Network;
use h2oca_model::burn::prelude::*;
use h2oca_model::train::{Batch, roll};
use h2oca_model::weights::Inputs;

/// Where the object context comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Reset to the ground truth every N predicted frames.
    Next(usize),
    /// Never reset.
    Recursive,
}

impl FromStr for Mode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "recursive" {
            return Ok(Self::Recursive);
        }
        match s.strip_prefix("next-").map(str::parse::<usize>) {
            Some(Ok(n)) if n >= 1 => Ok(Self::Next(n)),
            _ => Err(format!(
                "unknown mode `{s}`: expected next-N (N >= 1, such as next-1 or next-4) or recursive"
            )),
        }
    }
}

impl Mode {
    /// Windows per chain (the run between two resets) in a run of `windows` windows.
    pub fn chain_length(self, windows: usize) -> usize {
        match self {
            Self::Next(n) => n,
            Self::Recursive => windows.max(1),
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Next(n) => write!(f, "next-{n}"),
            Self::Recursive => write!(f, "recursive"),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    #[error(
        "the network's windows ({window} frames, {masked} masked) cannot track: it must see at \
         least one frame and predict at least one"
    )]
    Window { window: usize, masked: usize },
    #[error(
        "ensemble member {member} differs from the first network in {what}: an ensemble's \
         networks must be trained with the same settings but the seed"
    )]
    Member { member: usize, what: &'static str },
}

/// A trained network and how its inputs are made.
pub struct Tracker {
    network: Network,
    inputs: Inputs,
    /// Networks trained alike with other seeds (an ensemble, `RunConfig::ensemble` in the
    /// pipeline), each with its inputs' preparation; see [`Tracker::predict`].
    members: Vec<(Network, Inputs)>,
    /// Windows per forward pass.
    pub batch_size: usize,
}

/// The network's output for a batch of windows: `[B, W, 3]` rotation and translation rows, in
/// the encoding's units (the masked frames'; the visible frames' rows are zero), and with a
/// gate its logits `[B, masked, ANCHORS]`, and with a body gate its logits alike.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Rows {
    pub rotation: Vec<f32>,
    pub translation: Vec<f32>,
    pub gate: Option<Vec<f32>>,
    pub body_gate: Option<Vec<f32>>,
}

impl Rows {
    /// Window `k`'s rows, of a batch of windows `width` frames wide with `masked` predicted.
    pub fn window(&self, k: usize, width: usize, masked: usize) -> Rows {
        let cut = |all: &[f32], per: usize| all[k * per..(k + 1) * per].to_vec();
        let gate = |g: &Option<Vec<f32>>| {
            g.as_ref()
                .map(|g| cut(g, masked * h2oca_data::anchors::ANCHORS))
        };
        Rows {
            rotation: cut(&self.rotation, width * 3),
            translation: cut(&self.translation, width * 3),
            gate: gate(&self.gate),
            body_gate: gate(&self.body_gate),
        }
    }
}

/// What the network said for one frame: its object row, and whether the frame starts a chain
/// (its absolute pose integrates from the ground truth of the frame before).
#[derive(Debug, Clone, Copy)]
struct PredictedRow {
    rotation: Vec3,
    translation: Vec3,
    from_truth: bool,
}

impl Tracker {
    pub fn new(network: Network, inputs: Inputs) -> Result<Self, TrackError> {
        let c = network.config();
        if c.masked == 0 || c.masked >= c.window {
            return Err(TrackError::Window {
                window: c.window,
                masked: c.masked,
            });
        }
        Ok(Self {
            network,
            inputs,
            members: Vec::new(),
            batch_size: 256,
        })
    }

    /// This tracker with `members` beside its network: networks of the same settings trained
    /// with other seeds, whose predictions are averaged with its own ([`Tracker::predict`]).
    pub fn with_members(mut self, members: Vec<(Network, Inputs)>) -> Result<Self, TrackError> {
        for (k, (network, inputs)) in members.iter().enumerate() {
            let member = k + 1;
            if network.architecture() != self.network.architecture() {
                return Err(TrackError::Member {
                    member,
                    what: "architecture",
                });
            }
            if network.config() != self.network.config() {
                return Err(TrackError::Member {
                    member,
                    what: "the network's settings",
                });
            }
            if inputs.encoding != self.inputs.encoding {
                return Err(TrackError::Member {
                    member,
                    what: "the coordinate system",
                });
            }
        }
        self.members = members;
        Ok(self)
    }

    /// Networks whose predictions are averaged: 1, or an ensemble's size.
    pub fn networks(&self) -> usize {
        1 + self.members.len()
    }

    /// The prediction for `windows` with the object rows `context` (the windows' own when
    /// `None`), and that context. An ensemble's is the mean of its members' rows and of their
    /// gates' log-probabilities: a product of experts, so that an anchor is picked only when
    /// the members agree on it, and one member's confident mistake is outvoted.
    fn predict(
        &self,
        windows: &Windows,
        context: Option<(Tensor<3>, Tensor<3>)>,
    ) -> (h2oca_model::Prediction, (Tensor<3>, Tensor<3>)) {
        let device = self.network.device();
        let batch = Batch::new(windows, Some(&self.inputs.normaliser), &device);
        let (rotation, translation) = batch.context(context);
        let first = batch.predict(&self.network, rotation.clone(), translation.clone());
        if self.members.is_empty() {
            return (first, (rotation, translation));
        }
        let log_p = |g: Tensor<3>| h2oca_model::burn::tensor::activation::log_softmax(g, 2);
        let mut sum = h2oca_model::Prediction {
            gate: first.gate.map(log_p),
            body_gate: first.body_gate.map(log_p),
            ..first
        };
        for (network, inputs) in &self.members {
            let batch = Batch::new(windows, Some(&inputs.normaliser), &device);
            let p = batch.predict(network, rotation.clone(), translation.clone());
            sum.rotation = sum.rotation + p.rotation;
            sum.translation = sum.translation + p.translation;
            sum.gate = sum.gate.zip(p.gate).map(|(a, b)| a + log_p(b));
            sum.body_gate = sum.body_gate.zip(p.body_gate).map(|(a, b)| a + log_p(b));
        }
        let n = self.networks() as f32;
        let mean = h2oca_model::Prediction {
            rotation: sum.rotation / n,
            translation: sum.translation / n,
            gate: sum.gate.map(|g| g / n),
            body_gate: sum.body_gate.map(|g| g / n),
        };
        (mean, (rotation, translation))
    }

    /// How the network's inputs are made.
    pub fn inputs(&self) -> &Inputs {
        &self.inputs
    }

    pub fn architecture(&self) -> h2oca_model::Architecture {
        self.network.architecture()
    }

    /// Whether the network picks what moves the object (see [`Anchor`](h2oca_data::anchors::Anchor)).
    pub fn has_gate(&self) -> bool {
        self.network.has_gate()
    }

    /// Whether the gate's late changes are made from the frame they happened in (see
    /// [`gated::hindsight`]).
    pub fn has_hindsight(&self) -> bool {
        self.has_gate() && self.network.config().hindsight
    }

    /// Frames back a grasp the gate confirms is made (see `H2ocaConfig::grasp_lag`).
    pub fn grasp_lag(&self) -> usize {
        self.network.config().grasp_lag
    }

    /// Whether a grasp at a closest approach is looked for since the object came to rest (see
    /// `H2ocaConfig::grasp_since_rest`).
    pub fn grasp_since_rest(&self) -> bool {
        self.network.config().grasp_since_rest
    }

    /// The gate's motion it must have dipped below for the body gate to put a carried object
    /// down (see `H2ocaConfig::release_dip`).
    pub fn release_dip(&self) -> f64 {
        self.network.config().release_dip
    }

    /// How the gate's probabilities become the anchor picked (`H2ocaConfig::free_motion`,
    /// `one_hand_share`, `uneven_hands`, `put_down` and `release_dip`).
    pub(crate) fn picking(&self) -> gated::Picking {
        gated::Picking::of(self.network.config())
    }

    /// Frames each side the carrying body frames are averaged over (see
    /// `H2ocaConfig::carry_smoothing`).
    pub fn carry_smoothing(&self) -> usize {
        self.network.config().carry_smoothing
    }

    /// The decisions' averaging over the windows that predicted a frame (see
    /// `H2ocaConfig::gate_horizon_weight`), as it starts.
    pub(crate) fn horizons(&self) -> gated::Horizons {
        gated::Horizons::new(self.network.config().gate_horizon_weight)
    }

    /// Whether the network has a body gate (`H2ocaConfig::body_gate`).
    pub fn has_body_gate(&self) -> bool {
        self.network.has_body_gate()
    }

    /// Masked (predicted) frames per window.
    pub fn masked(&self) -> usize {
        self.network.config().masked
    }

    /// Frames of ground truth before the first prediction of a segment.
    pub fn visible(&self) -> usize {
        let c = self.network.config();
        c.window - c.masked
    }

    /// The network's object rows for `windows`, each with its own object rows as context.
    pub fn predict_windows(&self, windows: &Windows) -> Rows {
        let (p, _) = self.predict(windows, None);
        Rows {
            rotation: values(p.rotation),
            translation: values(p.translation),
            gate: p.gate.map(values),
            body_gate: p.body_gate.map(values),
        }
    }

    /// The trajectories of `tracks` in `mode`, all tracks batched together.
    pub fn track(&self, tracks: &[Track], mode: Mode) -> Vec<Trajectory> {
        if self.network.has_gate() {
            return self.track_gated(tracks, mode);
        }
        let c = self.network.config();
        let spec = WindowSpec {
            width: c.window,
            masked: c.masked,
            stride: 1,
        };
        let encoding = self.inputs.encoding;
        let features: Vec<Features> = tracks
            .iter()
            .map(|t| coords::features(t, encoding))
            .collect();
        let set = WindowSet::build(&features, encoding.system, spec);
        let mut rows: Vec<Vec<Option<PredictedRow>>> =
            tracks.iter().map(|t| vec![None; t.len()]).collect();
        self.predict_rows(&set, mode, &mut rows);
        integrate_all(encoding, tracks, &features, &rows)
    }

    /// Runs every chain of windows (runs of consecutive windows cut by the mode's resets),
    /// `batch_size` side by side, and records each predicted frame's row.
    fn predict_rows(&self, set: &WindowSet, mode: Mode, rows: &mut [Vec<Option<PredictedRow>>]) {
        let visible = self.visible();
        let width = self.network.config().window;
        let runs = set.runs();
        // Which windows end their run (their tail positions give the segment's last frames).
        let run_ends: std::collections::HashSet<usize> = runs.iter().map(|r| r.end - 1).collect();
        let mut chains: Vec<Vec<usize>> = runs
            .into_iter()
            .flat_map(|run| {
                let run: Vec<usize> = run.collect();
                run.chunks(mode.chain_length(run.len()))
                    .map(<[usize]>::to_vec)
                    .collect::<Vec<_>>()
            })
            .collect();
        for group in chains.chunks_mut(self.batch_size.max(1)) {
            group.sort_by_key(|c| std::cmp::Reverse(c.len()));
            let mut context: Option<(Tensor<3>, Tensor<3>)> = None;
            for k in 0..group[0].len() {
                let active = group.iter().take_while(|c| c.len() > k).count();
                let indices: Vec<usize> = group[..active].iter().map(|c| c[k]).collect();
                let (p, (rot, trans)) = self.predict(&set.batch(&indices), context.take());
                let pr = values(p.rotation.clone());
                let pt = values(p.translation.clone());
                for (lane, &w) in indices.iter().enumerate() {
                    let origin = set.origin(w);
                    let track_rows = &mut rows[origin.track];
                    let last = if run_ends.contains(&w) {
                        width
                    } else {
                        visible + 1
                    };
                    for pos in visible..last {
                        let at = (lane * width + pos) * 3;
                        track_rows[origin.start + pos] = Some(PredictedRow {
                            rotation: Vec3::new(
                                pr[at] as f64,
                                pr[at + 1] as f64,
                                pr[at + 2] as f64,
                            ),
                            translation: Vec3::new(
                                pt[at] as f64,
                                pt[at + 1] as f64,
                                pt[at + 2] as f64,
                            ),
                            from_truth: k == 0 && pos == visible,
                        });
                    }
                }
                let zero_first = set.zero_first();
                context = Some((
                    roll(rot, p.rotation, visible, zero_first),
                    roll(trans, p.translation, visible, zero_first),
                ));
            }
        }
    }
}

/// [`integrate`] for every track.
fn integrate_all(
    encoding: Encoding,
    tracks: &[Track],
    features: &[Features],
    rows: &[Vec<Option<PredictedRow>>],
) -> Vec<Trajectory> {
    tracks
        .iter()
        .zip(features)
        .zip(rows)
        .map(|((track, f), rows)| integrate(encoding, track, f, rows))
        .collect()
}

/// Absolute poses of one track from its predicted rows (in `encoding`); ground truth where
/// there are none.
fn integrate(
    encoding: Encoding,
    track: &Track,
    f: &Features,
    rows: &[Option<PredictedRow>],
) -> Trajectory {
    let truth_r = track.object_axis_angles();
    let truth_t = track.object_translations();
    let (mut rotation, mut translation) = (truth_r.clone(), truth_t.clone());
    let mut predicted = vec![false; track.len()];
    for t in 0..track.len() {
        let Some(row) = rows[t] else { continue };
        predicted[t] = true;
        if encoding.system == CoordinateSystem::Absolute {
            rotation[t] = row.rotation;
            translation[t] = row.translation;
            continue;
        }
        let base = if row.from_truth {
            (truth_r[t - 1], truth_t[t - 1])
        } else {
            (rotation[t - 1], translation[t - 1])
        };
        let human = HumanRows {
            pose: &f.pose[t - 1..=t],
            joints: &f.joints[t - 1..=t],
        };
        let (r, tr) = coords::integrate_object(
            encoding,
            base,
            &[Vec3::zeros(), row.rotation],
            &[Vec3::zeros(), row.translation],
            Some(human),
        );
        rotation[t] = r[1];
        translation[t] = tr[1];
    }
    Trajectory {
        sequence: track.sequence.clone(),
        camera: track.camera,
        frame_times: track.frame_times.clone(),
        rotation,
        translation,
        predicted,
    }
}

fn values(t: Tensor<3>) -> Vec<f32> {
    t.into_data()
        .try_to_vec::<f32>()
        .expect("the network's outputs are f32")
}
