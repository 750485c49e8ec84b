//! Tracking with a gate: in each predicted frame the network picks what moves the object
//! ([`Anchor`]) and the object moves so: not at all, rigidly with a wrist, both wrists or the
//! chest, or by the regression heads' offsets (`Free`). A resting object then stays exactly
//! where it is, and a held one keeps its place in the hand, so errors do not pile up frame
//! by frame the way integrated offsets do.
//!
//! The windows' object context is the tracker's own poses, so every input the network reads
//! (offsets and anchor inputs alike) is recomputed from them at every step.

use std::collections::VecDeque;

use h2oca_data::anchors::{self, ANCHORS, Anchor};
use h2oca_data::coords::{self, CoordinateSystem, HumanRows, Motion};
use h2oca_data::view::Track;
use h2oca_data::windows::{WindowSet, WindowSpec};
use h2oca_geometry::{RigidTransform, Vec3, rotation};
use h2oca_model::H2ocaConfig;

use crate::{Mode, Tracker, Trajectory, values};

/// One chain of windows being rolled out: the track, the first window's start, and the
/// object's poses from that start on (the given ones, then the tracker's).
struct Lane {
    track: usize,
    start: usize,
    windows: usize,
    /// Whether the chain's last window ends its segment (its tail frames are predicted too).
    ends_segment: bool,
    poses: Vec<RigidTransform>,
    /// The poses' rotation vectors, each continuing the one before.
    rotations: Vec<Vec3>,
    gate: Gate,
    horizons: Horizons,
}

/// Frames in a row the gate must pick a new anchor in before the tracker takes it: a single
/// frame's pick is often a flicker, and a tracker that starts carrying a resting object, or
/// lets go of a held one, stays wrong. With hindsight on, the frames a real grasp or release
/// is late by are made up in [`hindsight`].
pub const GATE_FRAMES: usize = 3;

/// The gate's decisions along one chain: the anchor in use, the new pick waiting for
/// confirmation with the frames it has been picked in, where each carrying point came
/// nearest the resting object before the frames [`hindsight`] looks back over, and for a
/// body gate the frames since the gate's motion last dipped ([`GATE_DIP`]) and the frames in
/// a row the body gate has given rest in since.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Gate {
    pub(crate) current: Anchor,
    pending: Option<(Anchor, usize)>,
    pub(crate) rest: Rest,
    since_dip: usize,
    body_rest: usize,
}

/// The gate's motion below which, by default, it has dipped for the body gate to put a
/// carried object down ([`BODY_REST`], `H2ocaConfig::release_dip`).
pub use h2oca_model::h2oca::GATE_DIP;
/// The body gate's motion below which it gives rest (see [`GATE_DIP`]): with a separate
/// network that read the person alone, 0.2 % of the built-in validation split's frames in
/// which the object moves fell below it with clean input, 1.5 % with a regressor's; 0.05 and
/// 0.2 both lose 1.5-2.8 points with the head (bench/RECURSIVE.md).
pub const BODY_REST: f32 = 0.1;
/// With a body gate a resting object is taken up only when the body gate's motion is at
/// least this: the fed-back object cannot make the body move.
pub const BODY_TAKE_UP: f32 = 0.2;

impl Gate {
    pub(crate) fn new(current: Anchor) -> Self {
        Self {
            current,
            pending: None,
            rest: Rest::default(),
            since_dip: usize::MAX,
            body_rest: 0,
        }
    }

    /// The anchor for the next frame, from the network's logits for it (and its body gate's,
    /// `body`, when it has one), picked as `picking` says with the object's `reach` from the
    /// hands.
    pub(crate) fn decide(
        &mut self,
        logits: &[f32],
        body: Option<&[f32]>,
        picking: Picking,
        reach: Reach,
    ) -> Anchor {
        if let Some(body) = body
            && let Some(anchor) = self.decide_by_body(logits, body, picking.release_dip)
        {
            return anchor;
        }
        let pick = pick(logits, self.current, picking, reach);
        if pick == self.current {
            self.pending = None;
            return pick;
        }
        let count = match self.pending {
            Some((a, n)) if a == pick => n + 1,
            _ => 1,
        };
        if count >= GATE_FRAMES {
            self.current = pick;
            self.pending = None;
        } else {
            self.pending = Some((pick, count));
        }
        self.current
    }

    /// What the body gate decides on its own: a release after the gate's motion dipped below
    /// `release_dip` ([`GATE_DIP`]), or that a resting object stays ([`BODY_TAKE_UP`]); `None`
    /// leaves the frame to the gate.
    fn decide_by_body(&mut self, logits: &[f32], body: &[f32], release_dip: f64) -> Option<Anchor> {
        let motion = |l: &[f32]| 1.0 - probabilities(l)[Anchor::Still.index()];
        self.since_dip = if f64::from(motion(logits)) < release_dip {
            0
        } else {
            self.since_dip.saturating_add(1)
        };
        let body_motion = motion(body);
        let carried = !matches!(self.current, Anchor::Still | Anchor::Free);
        if carried && body_motion < BODY_REST && self.since_dip <= HINDSIGHT {
            self.body_rest += 1;
        } else {
            self.body_rest = 0;
        }
        let rests = if carried {
            self.body_rest >= GATE_FRAMES
        } else {
            self.current == Anchor::Still && body_motion < BODY_TAKE_UP
        };
        rests.then(|| {
            self.body_rest = 0;
            self.current = Anchor::Still;
            self.pending = None;
            Anchor::Still
        })
    }
}

/// How the gate's probabilities become the anchor picked, as the network's settings say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Picking {
    /// `Free` may be picked (`H2ocaConfig::free_motion`).
    pub(crate) free_motion: bool,
    /// One hand is picked over both from this share of both hands' probability on
    /// (`H2ocaConfig::one_hand_share`).
    pub(crate) one_hand_share: f32,
    /// The nearer hand is picked over both when the other wrist is [`UNEVEN_HANDS_M`]
    /// further from the object (`H2ocaConfig::uneven_hands`).
    pub(crate) uneven_hands: bool,
    /// A moving object is put down from this probability of rest on
    /// (`H2ocaConfig::put_down`).
    pub(crate) put_down: f64,
    /// The gate's motion it must have dipped below for the body gate to put a carried object
    /// down (`H2ocaConfig::release_dip`, [`GATE_DIP`]).
    pub(crate) release_dip: f64,
}

impl Picking {
    pub(crate) fn of(config: &H2ocaConfig) -> Self {
        Self {
            free_motion: config.free_motion,
            one_hand_share: config.one_hand_share,
            uneven_hands: config.uneven_hands,
            put_down: config.put_down,
            release_dip: config.release_dip,
        }
    }
}

/// The gate's probabilities for the frames ahead of the last decided one, summed over the
/// windows that predicted them (`H2ocaConfig::gate_horizon_weight`): a window's first masked
/// frame weighs 1, its later ones `weight` each.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Horizon {
    weight: f32,
    /// The weighted sums of probabilities and of weights, the next frame to decide first.
    ahead: VecDeque<([f32; ANCHORS], f32)>,
}

impl Horizon {
    pub(crate) fn new(weight: f32) -> Self {
        Self {
            weight,
            ahead: VecDeque::new(),
        }
    }

    /// Adds a window's gate logits (`ANCHORS` a masked frame), its first masked frame being
    /// the next frame to decide.
    pub(crate) fn add(&mut self, logits: &[f32]) {
        if self.weight == 0.0 {
            return;
        }
        for (m, frame) in logits.chunks_exact(ANCHORS).enumerate() {
            if self.ahead.len() == m {
                self.ahead.push_back(([0.0; ANCHORS], 0.0));
            }
            let weight = if m == 0 { 1.0 } else { self.weight };
            let (sums, total) = &mut self.ahead[m];
            for (sum, p) in sums.iter_mut().zip(probabilities(frame)) {
                *sum += weight * p;
            }
            *total += weight;
        }
    }

    /// The logits the `m`-th frame ahead is decided from: the log of its mean probabilities,
    /// or the window's own (`window`, all its masked frames') with a weight of 0.
    pub(crate) fn logits(&self, m: usize, window: &[f32]) -> Vec<f32> {
        match self.ahead.get(m) {
            Some((sums, total)) => sums
                .iter()
                .map(|s| (s / total).max(f32::MIN_POSITIVE).ln())
                .collect(),
            None => own(m, window),
        }
    }

    /// Drops the next frame, decided.
    pub(crate) fn advance(&mut self) {
        self.ahead.pop_front();
    }

    /// Forgets every frame ahead (the object's path was given anew).
    pub(crate) fn clear(&mut self) {
        self.ahead.clear();
    }
}

/// The `m`-th masked frame's logits of a window's (`ANCHORS` a frame).
pub(crate) fn own(m: usize, window: &[f32]) -> Vec<f32> {
    window[m * ANCHORS..(m + 1) * ANCHORS].to_vec()
}

/// The gate's [`Horizon`] and the body gate's, kept in step (the body gate's unused without
/// one).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Horizons {
    gate: Horizon,
    body: Horizon,
}

impl Horizons {
    pub(crate) fn new(weight: f32) -> Self {
        Self {
            gate: Horizon::new(weight),
            body: Horizon::new(weight),
        }
    }

    /// Adds a window's gate logits and its body gate's ([`Horizon::add`]).
    pub(crate) fn add(&mut self, gate: &[f32], body: Option<&[f32]>) {
        self.gate.add(gate);
        if let Some(body) = body {
            self.body.add(body);
        }
    }

    /// The gate's and the body gate's logits for the `m`-th frame ahead ([`Horizon::logits`]).
    pub(crate) fn logits(
        &self,
        m: usize,
        gate: &[f32],
        body: Option<&[f32]>,
    ) -> (Vec<f32>, Option<Vec<f32>>) {
        (
            self.gate.logits(m, gate),
            body.map(|b| self.body.logits(m, b)),
        )
    }

    /// Drops the next frame, decided.
    pub(crate) fn advance(&mut self) {
        self.gate.advance();
        self.body.advance();
    }

    /// Forgets every frame ahead.
    pub(crate) fn clear(&mut self) {
        self.gate.clear();
        self.body.clear();
    }
}

/// The softmax of one frame's logits.
fn probabilities(logits: &[f32]) -> Vec<f32> {
    let top = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let e: Vec<f32> = logits.iter().map(|l| (l - top).exp()).collect();
    let z: f32 = e.iter().sum();
    e.into_iter().map(|v| v / z).collect()
}

/// How far the object's centre is from each wrist, in metres: two hands that hold one rigid
/// object are about as far from its centre, the free hand of a one-hand carry is anywhere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Reach {
    left: f64,
    right: f64,
}

impl Reach {
    /// The reach of the object at `object` from the wrists of `body` (a frame's body frames).
    pub(crate) fn of(object: &RigidTransform, body: &[RigidTransform; 3]) -> Self {
        Self {
            left: (object.translation - body[0].translation).norm(),
            right: (object.translation - body[1].translation).norm(),
        }
    }

    /// The nearer hand, when the other wrist is more than [`UNEVEN_HANDS_M`] further from the
    /// object.
    fn nearer_hand(self) -> Option<Anchor> {
        let hand = if self.left < self.right {
            Anchor::LeftHand
        } else {
            Anchor::RightHand
        };
        ((self.left - self.right).abs() > UNEVEN_HANDS_M).then_some(hand)
    }
}

/// What a predicted frame needs besides the gate: the track, the body frames of its window
/// (smoothed as `H2ocaConfig::carry_smoothing` says, within the window, as the stream can),
/// the frame and its place in the window (the frames before it, which hindsight may look back
/// over), and the network's own row for `Free`.
struct Step<'a> {
    track: &'a Track,
    frames: Vec<[RigidTransform; 3]>,
    t: usize,
    position: usize,
    rotation_row: Vec3,
    translation_row: Vec3,
}

impl Tracker {
    /// [`Tracker::track`] for a network with a gate.
    pub(crate) fn track_gated(&self, tracks: &[Track], mode: Mode) -> Vec<Trajectory> {
        let c = self.network.config();
        let (width, visible) = (c.window, self.visible());
        let spec = WindowSpec {
            width,
            masked: c.masked,
            stride: 1,
        };
        let encoding = self.inputs.encoding;
        let frames: Vec<Vec<[RigidTransform; 3]>> =
            tracks.iter().map(|t| t.motion().body_frames()).collect();
        let mut out: Vec<Trajectory> = tracks.iter().map(given).collect();
        let mut lanes = self.lanes(tracks, spec, mode);
        for group in lanes.chunks_mut(self.batch_size.max(1)) {
            group.sort_by_key(|l| std::cmp::Reverse(l.windows));
            for k in 0..group[0].windows {
                let active = group.iter().take_while(|l| l.windows > k).count();
                let features: Vec<coords::Features> = group[..active]
                    .iter()
                    .map(|lane| {
                        let track = &tracks[lane.track];
                        let s = lane.start + k;
                        // Lane index `k + i` is the window's frame `i`; the frames not yet
                        // predicted hold the newest pose (the network does not read them).
                        let held = |i: usize| (k + i).min(lane.poses.len() - 1);
                        let object: Vec<RigidTransform> =
                            (0..width).map(|i| lane.poses[held(i)]).collect();
                        let rotations: Vec<Vec3> =
                            (0..width).map(|i| lane.rotations[held(i)]).collect();
                        let whole = 0..width;
                        coords::motion_features_with(
                            Motion {
                                pose: &track.pose[s..s + width],
                                joints: &track.joints[s..s + width],
                                object: &object,
                                segments: std::slice::from_ref(&whole),
                                labels: None,
                            },
                            &rotations,
                            encoding,
                        )
                    })
                    .collect();
                let windows = WindowSet::build(&features, encoding.system, spec).all();
                let (p, _) = self.predict(&windows, None);
                let gate = values(p.gate.expect("a network with a gate"));
                let body_gate = p.body_gate.map(values);
                let (pr, pt) = (values(p.rotation), values(p.translation));
                for (lane_index, lane) in group[..active].iter_mut().enumerate() {
                    let window_gate =
                        &gate[lane_index * c.masked * ANCHORS..][..c.masked * ANCHORS];
                    let window_body = body_gate
                        .as_ref()
                        .map(|b| &b[lane_index * c.masked * ANCHORS..][..c.masked * ANCHORS]);
                    lane.horizons.add(window_gate, window_body);
                    let last_window = k + 1 == lane.windows;
                    let last = if last_window && lane.ends_segment {
                        width
                    } else {
                        visible + 1
                    };
                    for pos in visible..last {
                        let (logits, body) =
                            lane.horizons
                                .logits(pos - visible, window_gate, window_body);
                        let at = (lane_index * width + pos) * 3;
                        let row =
                            |v: &[f32]| Vec3::new(v[at] as f64, v[at + 1] as f64, v[at + 2] as f64);
                        let t = lane.start + k + pos;
                        let window = &frames[lane.track][t - pos..t - pos + width];
                        let step = Step {
                            track: &tracks[lane.track],
                            frames: anchors::smoothed(window, c.carry_smoothing),
                            t,
                            position: pos,
                            rotation_row: row(&pr),
                            translation_row: row(&pt),
                        };
                        let previous = lane.gate.current;
                        let reach = Reach::of(
                            lane.poses.last().expect("a lane starts from given poses"),
                            &step.frames[pos],
                        );
                        let anchor =
                            lane.gate
                                .decide(&logits, body.as_deref(), Picking::of(c), reach);
                        let (pose, rotation) = self.advance(lane, previous, anchor, &step);
                        let trajectory = &mut out[lane.track];
                        trajectory.rotation[t] = rotation;
                        trajectory.translation[t] = pose.translation;
                        trajectory.predicted[t] = true;
                    }
                    lane.horizons.advance();
                }
            }
        }
        out
    }

    /// The chains of windows the mode walks, each starting from the ground truth.
    fn lanes(&self, tracks: &[Track], spec: WindowSpec, mode: Mode) -> Vec<Lane> {
        let visible = self.visible();
        let mut lanes = Vec::new();
        for (index, track) in tracks.iter().enumerate() {
            for segment in &track.segments {
                let count = spec.starts(segment.len()).count();
                let chunk = mode.chain_length(count);
                let mut first = 0;
                while first < count {
                    let windows = chunk.min(count - first);
                    let starting = if first == 0 {
                        hot_start_anchor
                    } else {
                        given_anchor
                    };
                    let start = segment.start + first;
                    let poses: Vec<RigidTransform> =
                        track.object_pose[start..start + visible].to_vec();
                    let mut rotations: Vec<Vec3> = Vec::with_capacity(poses.len());
                    for p in &poses {
                        let r = p.axis_angle();
                        rotations.push(match rotations.last() {
                            Some(before) => rotation::nearest_equivalent(&r, before),
                            None => r,
                        });
                    }
                    lanes.push(Lane {
                        track: index,
                        start,
                        windows,
                        ends_segment: first + windows == count,
                        horizons: self.horizons(),
                        gate: Gate::new(starting(
                            &track.pose[start..start + visible],
                            &track.joints[start..start + visible],
                            &poses,
                        )),
                        poses,
                        rotations,
                    });
                    first += windows;
                }
            }
        }
        lanes
    }

    /// Moves `lane`'s object on to frame `step.t` as `anchor` says; the new pose and its
    /// rotation vector.
    fn advance(
        &self,
        lane: &mut Lane,
        previous: Anchor,
        anchor: Anchor,
        step: &Step<'_>,
    ) -> (RigidTransform, Vec3) {
        let (t, pos) = (step.t, step.position);
        let before = *lane.poses.last().expect("a lane starts from given poses");
        let before_rotation = *lane.rotations.last().expect("as many as poses");
        let n = HINDSIGHT.min(pos);
        let config = self.network.config();
        let earliest = lane.poses.len() - n;
        let looked_back = config.hindsight.then(|| {
            hindsight(
                previous,
                anchor,
                &step.frames[pos - n..=pos],
                &lane.poses[earliest..],
                config.grasp_lag,
                config.grasp_since_rest.then_some(&lane.gate.rest),
            )
        });
        if let Some(&second) = lane.poses.get(earliest + 1) {
            lane.gate.rest.remember(&second, &step.frames[pos - n + 1]);
        }
        let (pose, rotation) = moved(
            anchor,
            looked_back.flatten(),
            [&step.frames[pos - 1], &step.frames[pos]],
            (&before, &before_rotation),
            || {
                let encoding = self.inputs.encoding;
                if encoding.system == CoordinateSystem::Absolute {
                    RigidTransform::from_axis_angle(&step.rotation_row, &step.translation_row)
                } else {
                    // The human rows of frames t - 1 and t, for cross-offsets.
                    let pair = 0..2;
                    let f = coords::motion_features(
                        Motion {
                            pose: &step.track.pose[t - 1..=t],
                            joints: &step.track.joints[t - 1..=t],
                            object: &step.track.object_pose[t - 1..=t],
                            segments: std::slice::from_ref(&pair),
                            labels: None,
                        },
                        encoding,
                    );
                    let (r, tr) = coords::integrate_object(
                        encoding,
                        (before_rotation, before.translation),
                        &[Vec3::zeros(), step.rotation_row],
                        &[Vec3::zeros(), step.translation_row],
                        Some(HumanRows {
                            pose: &f.pose,
                            joints: &f.joints,
                        }),
                    );
                    RigidTransform::from_axis_angle(&r[1], &tr[1])
                }
            },
        );
        lane.poses.push(pose);
        lane.rotations.push(rotation);
        (pose, rotation)
    }
}

/// The object's pose one frame on: `looked_back` when [`hindsight`] found one, else moved as
/// `anchor` says from `before` (a pose and its rotation vector) by the body frames of the two
/// frames, or `free`'s pose for `Free`; and the new pose's rotation vector, continuing the one
/// before.
pub(crate) fn moved(
    anchor: Anchor,
    looked_back: Option<RigidTransform>,
    frames: [&[RigidTransform; 3]; 2],
    before: (&RigidTransform, &Vec3),
    free: impl FnOnce() -> RigidTransform,
) -> (RigidTransform, Vec3) {
    let pose = match (looked_back, anchor) {
        (Some(pose), _) => pose,
        (None, Anchor::Free) => free(),
        (None, a) => anchors::follow(a, frames[0], frames[1], before.0),
    };
    let rotation = rotation::nearest_equivalent(&pose.axis_angle(), before.1);
    (pose, rotation)
}

/// Frames back a change of anchor looks for the frame it happened in.
pub use h2oca_model::h2oca::HINDSIGHT;

/// The point of the body that carries the object as `anchor` does, in one frame's body frames
/// (`None` for `Still` and `Free`).
fn carrying_point(anchor: Anchor, frames: &[RigidTransform; 3]) -> Option<Vec3> {
    match anchor {
        Anchor::LeftHand => Some(frames[0].translation),
        Anchor::RightHand => Some(frames[1].translation),
        Anchor::BothHands => Some((frames[0].translation + frames[1].translation) * 0.5),
        Anchor::Chest => Some(frames[2].translation),
        Anchor::Still | Anchor::Free => None,
    }
}

/// Where each carrying point came nearest a resting object, over the frames it has rested in
/// that [`hindsight`] no longer looks back over (`H2ocaConfig::grasp_since_rest`): a large
/// object dragged by one hand far from its centre can leave the gate in doubt for a second
/// or more, and is then still taken up from where the hand took it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Rest {
    /// The resting pose the frames below saw.
    pose: Option<RigidTransform>,
    /// Per anchor ([`Anchor::index`]): the least distance of its carrying point from the
    /// object's centre, and that frame's body frames.
    nearest: [Option<(f64, [RigidTransform; 3])>; ANCHORS],
}

impl Rest {
    /// Takes in a frame about to leave the look-back, the second of it (the first's body
    /// frames are smoothed from one side alone): the object's pose and the body frames then. A
    /// pose other than the one remembered starts the memory anew (a carried object's changes
    /// every frame).
    pub(crate) fn remember(&mut self, pose: &RigidTransform, frames: &[RigidTransform; 3]) {
        if self.pose != Some(*pose) {
            *self = Self {
                pose: Some(*pose),
                ..Self::default()
            };
        }
        for anchor in Anchor::ALL {
            let Some(point) = carrying_point(anchor, frames) else {
                continue;
            };
            let d = (point - pose.translation).norm();
            let slot = &mut self.nearest[anchor.index()];
            if slot.is_none_or(|(best, _)| d < best) {
                *slot = Some((d, *frames));
            }
        }
    }

    /// The nearest frame remembered for `anchor` while the object rested at `pose`.
    fn nearest(&self, anchor: Anchor, pose: &RigidTransform) -> Option<(f64, [RigidTransform; 3])> {
        if self.pose != Some(*pose) {
            return None;
        }
        self.nearest[anchor.index()]
    }
}

/// Where the object is now had the gate's change from `previous` to `anchor` been made in the
/// frame it most likely happened in, a decision being confirmed some frames after the grasp or
/// the release (`frames`: the body frames of the last frames, now's last; `poses`: the
/// object's in all of them but now). A grasp happens where the carrying point came closest to
/// the resting object; by both hands, `grasp_lag` frames back, the wrists' frames averaged
/// from there to the frame before now (`H2ocaConfig::grasp_lag`, 0 the closest approach
/// too). A release happens where the carried object moved least. `None` for other changes.
/// The frames looked back over may reach past the gate's last change: a release soon after a
/// grasp then puts the object back where it rested, which undoes a false grasp. A closest
/// approach is also looked for in `rest`, the frames before those the object rested in.
pub(crate) fn hindsight(
    previous: Anchor,
    anchor: Anchor,
    frames: &[[RigidTransform; 3]],
    poses: &[RigidTransform],
    grasp_lag: usize,
    rest: Option<&Rest>,
) -> Option<RigidTransform> {
    let carries = |a: Anchor| !matches!(a, Anchor::Still | Anchor::Free);
    let now = frames.last()?;
    let best = |score: &dyn Fn(usize) -> f64, from: usize| {
        (from..poses.len()).min_by(|&a, &b| score(a).total_cmp(&score(b)))
    };
    if previous == Anchor::Still && carries(anchor) {
        if grasp_lag == 0 || anchor != Anchor::BothHands {
            let distance = |i: usize| {
                carrying_point(anchor, &frames[i])
                    .map_or(0.0, |p| (p - poses[i].translation).norm())
            };
            let s = best(&distance, 0)?;
            let resting = poses.last()?;
            if let Some((d, nearest)) = rest.and_then(|r| r.nearest(anchor, resting))
                && d < distance(s)
            {
                return Some(anchors::follow(anchor, &nearest, now, resting));
            }
            return Some(anchors::follow(anchor, &frames[s], now, &poses[s]));
        }
        let s = poses.len().saturating_sub(grasp_lag);
        let grasped = poses.get(s)?;
        let held = anchors::mean(&frames[s..poses.len()], 0);
        Some(anchors::follow(anchor, &held, now, grasped))
    } else if carries(previous) && anchor == Anchor::Still {
        let s = best(
            &|i| (poses[i].translation - poses[i - 1].translation).norm(),
            1,
        )?;
        Some(poses[s])
    } else {
        None
    }
}

/// What moved the object in the last of the given frames (their poses and the person's).
pub(crate) fn given_anchor(
    pose: &[[f64; 72]],
    joints: &[[Vec3; h2oca_data::view::JOINTS]],
    objects: &[RigidTransform],
) -> Anchor {
    let frames: Vec<_> = pose
        .iter()
        .zip(joints)
        .map(|(p, j)| anchors::body_frames(p, j))
        .collect();
    *anchors::labels(&frames, objects)
        .last()
        .expect("at least one given frame")
}

/// The anchor a hot start sets out with: [`given_anchor`], except that an object moving with
/// no body frame explaining it better than rest (which its label calls `Still`) starts `Free`,
/// carried by the network until the gate names what carries it. A recording may start in the
/// middle of a carry; started `Still`, the object would be taken up [`GATE_FRAMES`] frames
/// later, from where [`hindsight`] guesses the hands took it. At a next-n reset the label
/// stands: there, holding such an object for n frames scores better (bench/RECURSIVE.md).
pub(crate) fn hot_start_anchor(
    pose: &[[f64; 72]],
    joints: &[[Vec3; h2oca_data::view::JOINTS]],
    objects: &[RigidTransform],
) -> Anchor {
    match given_anchor(pose, joints, objects) {
        Anchor::Still if anchors::moves_at_end(objects) => Anchor::Free,
        label => label,
    }
}

/// A resting object is taken up when the gate gives motion of any kind at least this
/// probability, and a moving one put down when it gives rest more than
/// `H2ocaConfig::put_down` ([`PUT_DOWN`] by default): a missed grasp leaves the object behind
/// for good, while a wrong one is cut short by the next frames. Chosen with [`GATE_FRAMES`] on
/// the built-in dataset's validation split, with the network trained on late copies and
/// [`hindsight`] on (recursive ADD AUC 42.7 % at 0.2, 0.85 and 2 frames; 52.8 % at these and
/// 3).
pub const TAKE_UP: f32 = 0.3;
pub use h2oca_model::h2oca::PUT_DOWN;

/// Metres one wrist may be further from the object's centre than the other while both carry
/// it (`H2ocaConfig::uneven_hands`). On the built-in dataset 95 % of the frames labelled both
/// hands are within 6 cm, and half of those labelled one hand beyond 40 cm; chosen on its
/// validation split over five seeds (0.15 to 0.45 all gain; bench/RECURSIVE.md).
pub const UNEVEN_HANDS_M: f64 = 0.2;

/// The anchor the logits pick, the object's motion being `current`'s (see [`TAKE_UP`]), by
/// the most likely anchor that moves it when it moves (`Free` among them when `picking`
/// allows it); one hand rather than both when the other is too far from the object by its
/// `reach` ([`Reach::nearer_hand`]) or the one is nearly as likely ([`one_hand`]).
fn pick(logits: &[f32], current: Anchor, picking: Picking, reach: Reach) -> Anchor {
    let p = probabilities(logits);
    let still = p[0];
    let mut movers = logits.to_vec();
    movers[Anchor::Still.index()] = f32::NEG_INFINITY;
    if !picking.free_motion {
        movers[Anchor::Free.index()] = f32::NEG_INFINITY;
    }
    let moving = match argmax(&movers) {
        Anchor::BothHands => picking
            .uneven_hands
            .then(|| reach.nearer_hand())
            .flatten()
            .or_else(|| one_hand(&p, picking.one_hand_share))
            .unwrap_or(Anchor::BothHands),
        other => other,
    };
    let rests = if current == Anchor::Still {
        1.0 - still < TAKE_UP
    } else {
        f64::from(still) > picking.put_down
    };
    if rests { Anchor::Still } else { moving }
}

/// The likelier hand, when it has at least `share` (below 1) of both hands' probability
/// (`p`, the anchors' probabilities): an object held in one hand and carried by both drifts
/// with the other hand, one held in both is carried by either.
fn one_hand(p: &[f32], share: f32) -> Option<Anchor> {
    let (left, right) = (p[Anchor::LeftHand.index()], p[Anchor::RightHand.index()]);
    let (hand, likelihood) = if left > right {
        (Anchor::LeftHand, left)
    } else {
        (Anchor::RightHand, right)
    };
    (share < 1.0 && likelihood >= share * p[Anchor::BothHands.index()]).then_some(hand)
}

/// The anchor with the highest logit.
fn argmax(logits: &[f32]) -> Anchor {
    let best = logits
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(k, _)| k);
    Anchor::from_index(best)
}

/// A trajectory of the ground truth, no frame predicted yet.
fn given(track: &Track) -> Trajectory {
    Trajectory {
        sequence: track.sequence.clone(),
        camera: track.camera,
        frame_times: track.frame_times.clone(),
        rotation: track.object_axis_angles(),
        translation: track.object_translations(),
        predicted: vec![false; track.len()],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use h2oca_geometry::Mat3;

    /// Body frames with the wrists at `left` and `right` and the chest above them.
    fn body(left: Vec3, right: Vec3) -> [RigidTransform; 3] {
        [
            RigidTransform::new(Mat3::identity(), left),
            RigidTransform::new(Mat3::identity(), right),
            RigidTransform::new(Mat3::identity(), Vec3::new(0.0, 1.4, 0.0)),
        ]
    }

    fn picking(free_motion: bool, one_hand_share: f32) -> Picking {
        Picking {
            free_motion,
            one_hand_share,
            uneven_hands: false,
            put_down: PUT_DOWN,
            release_dip: GATE_DIP,
        }
    }

    /// An object as far from both wrists.
    const EVEN: Reach = Reach {
        left: 0.3,
        right: 0.3,
    };

    #[test]
    fn free_frames_go_to_the_likeliest_body_anchor_unless_free_motion() {
        let (free, bodies) = (picking(true, 1.0), picking(false, 1.0));
        // Logits in Anchor order: still, left, right, both, chest, free; free is the top.
        let logits = [0.0, 1.0, 2.0, 0.5, 0.0, 3.0];
        assert_eq!(pick(&logits, Anchor::RightHand, free, EVEN), Anchor::Free);
        assert_eq!(
            pick(&logits, Anchor::RightHand, bodies, EVEN),
            Anchor::RightHand
        );
        assert_eq!(
            pick(&logits, Anchor::LeftHand, bodies, EVEN),
            Anchor::RightHand
        );
        // Rest is decided before: a likely still wins over every mover.
        let resting = [9.0, 1.0, 2.0, 0.5, 0.0, 3.0];
        assert_eq!(
            pick(&resting, Anchor::LeftHand, bodies, EVEN),
            Anchor::Still
        );
        // The gate confirms a change over its frames whichever way it is picked.
        let mut gate = Gate::new(Anchor::LeftHand);
        for _ in 1..GATE_FRAMES {
            assert_eq!(gate.decide(&logits, None, bodies, EVEN), Anchor::LeftHand);
        }
        assert_eq!(gate.decide(&logits, None, bodies, EVEN), Anchor::RightHand);
    }

    /// Logits (in Anchor order) with rest at probability `rest` and the rest of the mass on
    /// the right hand.
    fn resting(rest: f32) -> [f32; ANCHORS] {
        let mut logits = [f32::NEG_INFINITY; ANCHORS];
        logits[Anchor::Still.index()] = rest.ln();
        logits[Anchor::RightHand.index()] = (1.0 - rest).ln();
        logits
    }

    #[test]
    fn the_body_gate_releases_after_the_gate_dips_and_confirms_take_ups() {
        let bodies = picking(false, 1.0);
        // The gate sure of the carry; the body gate says rest.
        let (carry, body_rest) = (resting(0.05), resting(0.95));
        let mut gate = Gate::new(Anchor::RightHand);
        for _ in 0..2 * GATE_FRAMES {
            let anchor = gate.decide(&carry, Some(&body_rest), bodies, EVEN);
            assert_eq!(anchor, Anchor::RightHand, "no dip, no release");
        }
        // The gate's motion dips below GATE_DIP once, then reads a carry again (the
        // object fed back moves with the hand): the body's rest releases it.
        let dip = resting(1.0 - GATE_DIP as f32 + 0.05);
        assert_eq!(
            gate.decide(&dip, Some(&body_rest), bodies, EVEN),
            Anchor::RightHand
        );
        for _ in 1..GATE_FRAMES - 1 {
            let anchor = gate.decide(&carry, Some(&body_rest), bodies, EVEN);
            assert_eq!(anchor, Anchor::RightHand);
        }
        assert_eq!(
            gate.decide(&carry, Some(&body_rest), bodies, EVEN),
            Anchor::Still
        );
        // A resting object stays put while the body is still, whatever the gate says ...
        let barely = resting(1.0 - BODY_TAKE_UP + 0.05);
        for _ in 0..2 * GATE_FRAMES {
            assert_eq!(
                gate.decide(&carry, Some(&barely), bodies, EVEN),
                Anchor::Still
            );
        }
        // ... and the gate takes it up over its frames once the body moves.
        let body_moves = resting(0.1);
        for _ in 1..GATE_FRAMES {
            let anchor = gate.decide(&carry, Some(&body_moves), bodies, EVEN);
            assert_eq!(anchor, Anchor::Still);
        }
        assert_eq!(
            gate.decide(&carry, Some(&body_moves), bodies, EVEN),
            Anchor::RightHand
        );
        // A dip longer ago than HINDSIGHT frames releases nothing.
        let mut late = Gate::new(Anchor::RightHand);
        let body_moves = resting(0.0);
        late.decide(&dip, Some(&body_moves), bodies, EVEN);
        for _ in 0..HINDSIGHT {
            late.decide(&carry, Some(&body_moves), bodies, EVEN);
        }
        for _ in 0..2 * GATE_FRAMES {
            let anchor = late.decide(&carry, Some(&body_rest), bodies, EVEN);
            assert_eq!(anchor, Anchor::RightHand);
        }
    }

    #[test]
    fn a_higher_release_dip_lets_the_body_gate_release_a_doubtful_carry() {
        // The gate half sure of the carry (motion 0.5) while the body rests.
        let (doubt, body_rest) = (resting(0.5), resting(0.95));
        let release = |release_dip: f64| {
            let picking = Picking {
                release_dip,
                ..picking(false, 1.0)
            };
            let mut gate = Gate::new(Anchor::RightHand);
            (0..GATE_FRAMES)
                .map(|_| gate.decide(&doubt, Some(&body_rest), picking, EVEN))
                .collect::<Vec<_>>()
        };
        let mut released = vec![Anchor::RightHand; GATE_FRAMES - 1];
        released.push(Anchor::Still);
        assert_eq!(release(0.7), released);
        assert_eq!(release(1.0), released);
        assert_eq!(release(GATE_DIP), vec![Anchor::RightHand; GATE_FRAMES]);
    }

    #[test]
    fn a_hand_nearly_as_likely_as_both_carries_the_object_alone() {
        // Both hands first; the right hand at e^-0.5 = 61 % of it, the left at 14 %.
        let logits = [0.0, 1.0, 2.5, 3.0, 0.0, 0.0];
        assert_eq!(
            pick(&logits, Anchor::BothHands, picking(false, 0.5), EVEN),
            Anchor::RightHand
        );
        assert_eq!(
            pick(&logits, Anchor::BothHands, picking(false, 0.7), EVEN),
            Anchor::BothHands
        );
        // A share of 1 keeps the gate's pick, even where a hand ties with both.
        let tied = [0.0, 3.0, 1.0, 3.0, 0.0, 0.0];
        assert_eq!(
            pick(&tied, Anchor::Still, picking(false, 0.9), EVEN),
            Anchor::LeftHand
        );
        assert_eq!(
            pick(&tied, Anchor::Still, picking(false, 1.0), EVEN),
            Anchor::BothHands
        );
        // Only both hands give way: a hand picked outright stays picked.
        let right = [0.0, 0.0, 3.0, 2.9, 0.0, 0.0];
        assert_eq!(
            pick(&right, Anchor::BothHands, picking(false, 1.0), EVEN),
            Anchor::RightHand
        );
    }

    #[test]
    fn both_hands_give_way_to_the_nearer_when_the_other_is_far_from_the_object() {
        let logits = [0.0, 0.0, 0.0, 3.0, 0.0, 0.0];
        let (on, off) = (
            Picking {
                uneven_hands: true,
                ..picking(false, 1.0)
            },
            picking(false, 1.0),
        );
        // The right wrist 30 cm further from the object than the left.
        let body = body(Vec3::new(0.1, 1.0, 0.0), Vec3::new(0.4, 1.0, 0.0));
        let object = RigidTransform::new(Mat3::identity(), Vec3::new(0.0, 1.0, 0.0));
        let reach = Reach::of(&object, &body);
        assert!((reach.left - 0.1).abs() < 1e-12 && (reach.right - 0.4).abs() < 1e-12);
        assert_eq!(pick(&logits, Anchor::Still, on, reach), Anchor::LeftHand);
        assert_eq!(pick(&logits, Anchor::Still, off, reach), Anchor::BothHands);
        // Within the limit both hands stay; the other way round, the right hand.
        let near = |left: f64, right: f64| Reach { left, right };
        let within = near(0.1, 0.1 + UNEVEN_HANDS_M * 0.9);
        assert_eq!(pick(&logits, Anchor::Still, on, within), Anchor::BothHands);
        let mirrored = near(0.1 + UNEVEN_HANDS_M * 1.1, 0.1);
        assert_eq!(
            pick(&logits, Anchor::Still, on, mirrored),
            Anchor::RightHand
        );
        // A hand picked outright stays picked, even the further one.
        let left = [0.0, 3.0, 0.0, 2.0, 0.0, 0.0];
        assert_eq!(pick(&left, Anchor::Still, on, mirrored), Anchor::LeftHand);
        // The change is confirmed over the gate's frames.
        let mut gate = Gate::new(Anchor::BothHands);
        for _ in 1..GATE_FRAMES {
            assert_eq!(gate.decide(&logits, None, on, reach), Anchor::BothHands);
        }
        assert_eq!(gate.decide(&logits, None, on, reach), Anchor::LeftHand);
    }

    #[test]
    fn a_frame_is_decided_from_the_mean_of_the_windows_that_predicted_it() {
        // Two masked frames a window; the first window says still for both, the second says
        // the left hand for its first (the first window's second).
        let still = [10.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let left = [0.0, 10.0, 0.0, 0.0, 0.0, 0.0];
        let window = |a: &[f32], b: &[f32]| [a, b].concat();
        let mean_of = |horizon: &Horizon, m: usize, w: &[f32]| -> Vec<f32> {
            probabilities(&horizon.logits(m, w))
        };
        let mut horizon = Horizon::new(0.5);
        let first = window(&still, &still);
        horizon.add(&first);
        assert!((mean_of(&horizon, 0, &first)[0] - 1.0).abs() < 1e-3);
        horizon.advance();
        let second = window(&left, &left);
        horizon.add(&second);
        // Its own 1 against the first window's 0.5: two thirds left, a third still.
        let p = mean_of(&horizon, 0, &second);
        assert!(
            (p[1] - 2.0 / 3.0).abs() < 1e-3 && (p[0] - 1.0 / 3.0).abs() < 1e-3,
            "{p:?}"
        );
        // The frame after it has been seen by the second window alone.
        assert!((mean_of(&horizon, 1, &second)[1] - 1.0).abs() < 1e-3);
        // A weight of 0 decides from the window's own logits, unchanged.
        let mut own = Horizon::new(0.0);
        own.add(&first);
        own.advance();
        own.add(&second);
        assert_eq!(own.logits(0, &second), left.to_vec());
        assert_eq!(own.logits(1, &second), left.to_vec());
        // Cleared, nothing is held.
        horizon.clear();
        assert_eq!(horizon.logits(0, &first), still.to_vec());
    }

    #[test]
    fn a_hot_start_whose_object_moves_with_nothing_carrying_it_sets_out_free() {
        let body = h2oca_body::builtin::model();
        let shaped = body.shape(&[0.0; 10]).unwrap();
        let pose = [0.0; 72];
        let joint_frames = body
            .joint_frames(&shaped, &pose, &Vec3::new(0.0, 0.0, 2.5))
            .unwrap();
        let joints: [Vec3; h2oca_data::view::JOINTS] =
            std::array::from_fn(|j| joint_frames[j].translation);
        let (poses, joints) = (vec![pose; 8], vec![joints; 8]);
        // The person stands still while the object slides 3 mm a frame: resting explains
        // the motion as well as any hand, so the label is `Still`.
        let sliding: Vec<RigidTransform> = (0..8)
            .map(|t| RigidTransform::new(Mat3::identity(), Vec3::new(0.003 * t as f64, 0.8, 2.2)))
            .collect();
        assert_eq!(given_anchor(&poses, &joints, &sliding), Anchor::Still);
        assert_eq!(hot_start_anchor(&poses, &joints, &sliding), Anchor::Free);
        let resting = vec![sliding[0]; 8];
        assert_eq!(hot_start_anchor(&poses, &joints, &resting), Anchor::Still);
    }

    #[test]
    fn a_late_grasp_starts_where_the_hand_reached_the_object() {
        let rest = RigidTransform::new(Mat3::identity(), Vec3::new(0.5, 0.8, 0.0));
        // The right wrist comes down to the object by frame 3, then lifts it 2 cm a frame.
        let heights = [1.2, 1.0, 0.9, 0.85, 0.87, 0.89, 0.91];
        let frames: Vec<_> = heights
            .iter()
            .map(|&y| body(Vec3::new(-0.5, 1.0, 0.0), Vec3::new(0.5, y, 0.0)))
            .collect();
        let poses = vec![rest; heights.len() - 1];
        let taken = hindsight(Anchor::Still, Anchor::RightHand, &frames, &poses, 0, None).unwrap();
        let expected = anchors::follow(Anchor::RightHand, &frames[3], &frames[6], &rest);
        assert!((taken.translation - expected.translation).norm() < 1e-12);
        assert!((taken.translation.y - 0.86).abs() < 1e-12, "{taken:?}");
    }

    #[test]
    fn a_grasp_confirmed_long_after_the_hand_took_the_object_starts_there() {
        let rest = RigidTransform::new(Mat3::identity(), Vec3::new(0.5, 0.8, 0.0));
        let wrist = |x: f64| body(Vec3::new(-0.5, 1.0, 0.0), Vec3::new(x, 0.85, 0.0));
        // Before the look-back the right wrist reached the object (7 cm off), while the gate
        // doubted; in it, the hand is already dragging on, 30 to 44 cm off the left-behind
        // object.
        let mut memory = Rest::default();
        for x in [0.8, 0.62, 0.55, 0.6] {
            memory.remember(&rest, &wrist(x));
        }
        let frames: Vec<_> = (0..8).map(|k| wrist(0.8 + 0.02 * k as f64)).collect();
        let poses = vec![rest; frames.len() - 1];
        let taken = |memory| {
            hindsight(Anchor::Still, Anchor::RightHand, &frames, &poses, 4, memory).unwrap()
        };
        // Carried from the frame it was reached in, the object is where the hand has taken it
        // since: 0.5 + (0.94 - 0.55).
        let since_rest = taken(Some(&memory));
        assert!(
            (since_rest.translation.x - 0.89).abs() < 1e-12,
            "{since_rest:?}"
        );
        // Within the look-back alone it starts 30 cm behind the hand.
        let look_back = taken(None);
        let expected = anchors::follow(Anchor::RightHand, &frames[0], &frames[7], &rest);
        assert_eq!(look_back, expected);
        // A memory of another resting pose is not read, nor one farther than the look-back.
        let mut elsewhere = Rest::default();
        let moved = RigidTransform::new(Mat3::identity(), Vec3::new(0.6, 0.8, 0.0));
        elsewhere.remember(&moved, &wrist(0.6));
        assert_eq!(taken(Some(&elsewhere)), expected);
        let mut far = Rest::default();
        far.remember(&rest, &wrist(1.0));
        assert_eq!(taken(Some(&far)), expected);
        // A new resting pose starts the memory anew.
        let mut renewed = memory;
        renewed.remember(&moved, &wrist(1.5));
        assert_eq!(renewed.nearest(Anchor::RightHand, &rest), None);
        assert!(renewed.nearest(Anchor::RightHand, &moved).is_some());
    }

    #[test]
    fn a_grasp_by_both_hands_starts_from_the_wrists_averaged_since_its_lag() {
        let rest = RigidTransform::new(Mat3::identity(), Vec3::new(0.0, 0.8, 0.0));
        // Both wrists close in on the box from either side, their midpoint on its centre all
        // along, turning to its faces as they come; they hold it from frame 3 and lift it
        // 2 cm a frame.
        let reach = [0.6, 0.4, 0.3, 0.2, 0.2, 0.2, 0.2];
        let turn = [0.6, 0.4, 0.2, 0.0, 0.0, 0.0, 0.0];
        let heights = [0.8, 0.8, 0.8, 0.8, 0.82, 0.84, 0.86];
        let frames: Vec<_> = (0..reach.len())
            .map(|t| {
                let wrist = |x: f64| {
                    let r = rotation::exp(&Vec3::new(0.0, turn[t], 0.0));
                    RigidTransform::new(r, Vec3::new(x, heights[t], 0.0))
                };
                let chest = RigidTransform::new(Mat3::identity(), Vec3::new(0.0, 1.4, 0.0));
                [wrist(-reach[t]), wrist(reach[t]), chest]
            })
            .collect();
        let poses = vec![rest; frames.len() - 1];
        let taken =
            |anchor, lag| hindsight(Anchor::Still, anchor, &frames, &poses, lag, None).unwrap();
        let tilt = |pose: RigidTransform| rotation::log(&pose.rotation).norm();
        // The closest approach is the first frame, on the box's centre before the hands held
        // it: the wrists' turn since then turns the box with them.
        assert!((tilt(taken(Anchor::BothHands, 0)) - 0.6).abs() < 1e-9);
        // Grasped 3 frames back, by the wrists' mean over those frames: the box keeps its
        // orientation, and rises by their lift since their mean height (0.82).
        let lagged = taken(Anchor::BothHands, 3);
        assert!(tilt(lagged) < 1e-9, "{lagged:?}");
        assert!((lagged.translation.y - 0.84).abs() < 1e-12);
        // One frame back, the frame before now alone.
        let last = taken(Anchor::BothHands, 1).translation.y;
        assert!((last - 0.82).abs() < 1e-12, "{last}");
        // A lag past the frames looked back over starts from the first of them.
        assert_eq!(taken(Anchor::BothHands, 8), taken(Anchor::BothHands, 6));
        // One hand is taken at its closest approach whatever the lag.
        assert_eq!(taken(Anchor::RightHand, 3), taken(Anchor::RightHand, 0));
    }

    #[test]
    fn a_late_release_puts_the_object_where_it_moved_least() {
        let frames = vec![body(Vec3::zeros(), Vec3::zeros()); 6];
        let at = |y: f64| RigidTransform::new(Mat3::identity(), Vec3::new(0.0, y, 0.0));
        // Lowered, set down at frame 3 (the smallest step), then carried on up by the hand.
        let poses = [at(1.0), at(0.9), at(0.85), at(0.84), at(0.9)];
        let put = hindsight(Anchor::BothHands, Anchor::Still, &frames, &poses, 4, None).unwrap();
        assert_eq!(put.translation, poses[3].translation);
        // A change from one hand to the other, or to free, moves the object as it is.
        for (from, to) in [
            (Anchor::LeftHand, Anchor::RightHand),
            (Anchor::BothHands, Anchor::Free),
            (Anchor::Free, Anchor::Still),
            (Anchor::Still, Anchor::Free),
        ] {
            assert!(
                hindsight(from, to, &frames, &poses, 4, None).is_none(),
                "{from:?}"
            );
        }
    }
}
