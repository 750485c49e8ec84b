//! Streaming: one object followed frame by frame as the person's pose arrives (a body suit or an
//! avatar regressor in AR), with constant work and memory per frame.
//!
//! A stream starts from the object's pose in the network's `visible` (8) first frames. Frames
//! up to `c - 1` are *committed* (given, observed, or predicted with a full window); the
//! network's window is always the last `visible` committed frames and the `masked` (4) after
//! them. When the person's pose has arrived for all four, frame `c` (the first masked one, the
//! best informed) is committed and the newest frame's pose is the last masked position's; before
//! that (the first frames after a start or an observation), the frames not yet seen are held
//! at the newest one. So every frame's answer costs one window, and a stream holds one window
//! of frames whatever its length.
//!
//! [`Tracker`] is the whole thing for one stream; a server that batches many streams through
//! one network uses [`Stream`] with [`Stream::prepare`] and [`Stream::complete`].
//!
//! ```no_run
//! # fn run(model: &h2oca_track::stream::Model, template: h2oca_data::template::Template,
//! #        start: Vec<h2oca_track::stream::StartFrame>,
//! #        frames: Vec<h2oca_track::stream::HumanFrame>) -> Result<(), h2oca_track::stream::StreamError> {
//! use h2oca_track::stream::Tracker;
//! let mut tracker = Tracker::new(model, template, &start)?;
//! for frame in &frames {
//!     let pose = tracker.push(frame)?;
//!     println!("{:?} {:?}", pose.rotation, pose.translation);
//! }
//! # Ok(()) }
//! ```
//! A runnable example: `cargo run --release -p h2oca-track --example streaming`.

use std::collections::VecDeque;

use h2oca_body::{BodyError, BodyModel, Shaped};
use h2oca_data::DataError;
use h2oca_data::coords::{self, CoordinateSystem, Encoding, HumanRows, Motion, RotationOffsetKind};
use h2oca_data::template::Template;
use h2oca_data::view::{JOINTS, smpl_joints};
use h2oca_data::windows::{WindowSet, WindowSpec, Windows};
use h2oca_geometry::{RigidTransform, Vec3, rotation};

use crate::Tracker as Network;
use crate::{Rows, gated};
use h2oca_data::anchors;

/// One frame of the person: SMPL's 72 pose values, 10 shape coefficients and translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumanFrame {
    pub pose: [f64; 72],
    pub betas: [f64; 10],
    pub trans: Vec3,
}

/// The object's pose: a rotation vector and the translation of its template's vertex mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectPose {
    pub rotation: Vec3,
    pub translation: Vec3,
}

impl ObjectPose {
    pub fn transform(&self) -> RigidTransform {
        RigidTransform::from_axis_angle(&self.rotation, &self.translation)
    }

    /// The same pose with its rotation vector on the principal branch (angle at most pi).
    pub fn principal(&self) -> Self {
        Self {
            rotation: rotation::principal(&self.rotation),
            translation: self.translation,
        }
    }
}

/// One of the frames a stream starts from: the person and the object both known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartFrame {
    pub human: HumanFrame,
    pub object: ObjectPose,
}

#[derive(Debug, thiserror::Error)]
pub enum StreamError {
    #[error("a stream starts from {expected} frames with the object's pose, not {got}")]
    StartFrames { expected: usize, got: usize },
    #[error("{what} holds a NaN or infinite value")]
    NonFinite { what: &'static str },
    #[error("the previous frame's prediction has not been completed")]
    Pending,
    #[error("no frame is waiting for a prediction")]
    NothingPending,
    #[error("the prediction has {got} values, expected {expected} (one window's rows)")]
    Prediction { expected: usize, got: usize },
    #[error(transparent)]
    Body(#[from] BodyError),
    #[error(transparent)]
    Data(#[from] DataError),
}

/// What a stream needs besides its own state: the network and the body model for the joints.
pub struct Model {
    pub network: Network,
    pub body: BodyModel,
}

impl Model {
    pub fn new(network: Network, body: BodyModel) -> Self {
        Self { network, body }
    }

    /// The network's rows for `windows` (see [`Network::predict_windows`]).
    pub fn predict(&self, windows: &Windows) -> Rows {
        self.network.predict_windows(windows)
    }

    /// Masked (predicted) frames per window.
    pub fn masked(&self) -> usize {
        self.network.masked()
    }

    fn shape(&self) -> Shape {
        Shape {
            visible: self.network.visible(),
            masked: self.network.masked(),
            encoding: self.network.inputs().encoding,
            gate: self.network.has_gate(),
            body_gate: self.network.has_body_gate(),
            hindsight: self.network.has_hindsight(),
            grasp_lag: self.network.grasp_lag(),
            grasp_since_rest: self.network.grasp_since_rest(),
            picking: self.network.picking(),
            carry_smoothing: self.network.carry_smoothing(),
        }
    }
}

/// The network's window and coordinate system.
#[derive(Debug, Clone, Copy)]
struct Shape {
    visible: usize,
    masked: usize,
    encoding: Encoding,
    /// The network picks what moves the object (see [`crate::gated`]).
    gate: bool,
    /// It has a body gate as well (`H2ocaConfig::body_gate`).
    body_gate: bool,
    /// Its late changes are made from the frame they happened in ([`gated::hindsight`]).
    hindsight: bool,
    /// Frames back a grasp it confirms is made (`H2ocaConfig::grasp_lag`).
    grasp_lag: usize,
    /// A grasp at a closest approach is looked for since the object came to rest
    /// (`H2ocaConfig::grasp_since_rest`).
    grasp_since_rest: bool,
    /// How its probabilities become the anchor picked.
    picking: gated::Picking,
    /// The carrying body frames' smoothing (`H2ocaConfig::carry_smoothing`).
    carry_smoothing: usize,
}

impl Shape {
    fn width(&self) -> usize {
        self.visible + self.masked
    }
}

/// The person's rows (pose, joints) of a window.
type HumanRowsOwned = (Vec<[f64; 72]>, Vec<[f64; 72]>);

/// A person's frame as the network reads it.
#[derive(Debug, Clone, Copy)]
struct Posed {
    pose: [f64; 72],
    joints: [Vec3; JOINTS],
}

/// One stream's state: at most one window of frames.
pub struct Stream {
    shape: Shape,
    /// The last frames of the person, from the first of the window's visible frames on.
    human: VecDeque<Posed>,
    /// The object in the last `visible` committed frames, its rotation vectors continuous
    /// (component-wise offsets of vectors that jump a turn would be nonsense).
    committed: VecDeque<ObjectPose>,
    /// Frames the person's pose has arrived for beyond the last committed one.
    ahead: usize,
    /// Frames received since the start, the start's included (the newest frame's index + 1).
    frames: u64,
    shaped: Option<Shaped>,
    /// The last pose known rather than predicted (the start's last frame, or the last
    /// observation), and its frame.
    anchor: (u64, ObjectPose),
    /// The gate's decisions as of the last committed frame (networks with a gate).
    gate: gated::Gate,
    /// The gate's outputs for the frames after the last committed one, from the windows that
    /// committed the frames before (as the offline tracker's windows they are).
    horizons: gated::Horizons,
    /// The person's rows of the window awaiting its prediction.
    pending: Option<HumanRowsOwned>,
}

impl Stream {
    /// A stream starting from `start` (as many frames as the network sees, 8).
    pub fn new(model: &Model, start: &[StartFrame]) -> Result<Self, StreamError> {
        let shape = model.shape();
        if start.len() != shape.visible {
            return Err(StreamError::StartFrames {
                expected: shape.visible,
                got: start.len(),
            });
        }
        let mut stream = Self {
            shape,
            human: VecDeque::with_capacity(shape.width()),
            committed: VecDeque::with_capacity(shape.visible),
            ahead: 0,
            frames: 0,
            shaped: None,
            anchor: (shape.visible as u64 - 1, start[shape.visible - 1].object),
            gate: gated::Gate::new(anchors::Anchor::Still),
            horizons: model.network.horizons(),
            pending: None,
        };
        for f in start {
            check_object(&f.object)?;
            let posed = stream.pose(model, &f.human)?;
            stream.human.push_back(posed);
            let rotation = match stream.committed.back() {
                Some(before) => near(&f.object.rotation, &before.rotation),
                None => taken(&f.object.rotation),
            };
            stream.committed.push_back(ObjectPose {
                rotation,
                translation: f.object.translation,
            });
            stream.frames += 1;
        }
        stream.anchor.1 = *stream.committed.back().expect("a start frame");
        stream.gate = stream.given_gate();
        Ok(stream)
    }

    /// The index of the newest frame (the start's first is 0).
    pub fn frame(&self) -> u64 {
        self.frames - 1
    }

    /// The newest committed frame (given, observed, or predicted with its whole window) and
    /// the object's pose in it.
    pub fn committed(&self) -> (u64, ObjectPose) {
        let newest = self.frames - 1 - self.ahead as u64;
        (
            newest,
            self.committed.back().expect("never empty").principal(),
        )
    }

    /// The frames held: at most one window, however long the stream.
    pub fn held(&self) -> usize {
        self.human.len().max(self.committed.len())
    }

    /// Takes the person's newest frame and returns the network's input window for it (one
    /// window); [`Self::complete`] takes the network's rows for that window.
    pub fn prepare(&mut self, model: &Model, frame: &HumanFrame) -> Result<Windows, StreamError> {
        if self.pending.is_some() {
            return Err(StreamError::Pending);
        }
        let posed = self.pose(model, frame)?;
        self.human.push_back(posed);
        self.ahead += 1;
        self.frames += 1;
        let (windows, features) = self.window();
        self.pending = Some((features.pose, features.joints));
        Ok(windows)
    }

    /// The newest frame's object pose from the network's rows for the prepared window
    /// (`[1, W, 3]` rotation and translation rows, and the gate's logits if it has one).
    pub fn complete(&mut self, rows: &Rows) -> Result<ObjectPose, StreamError> {
        let Some(human) = self.pending.take() else {
            return Err(StreamError::NothingPending);
        };
        let (rotation, translation) = (&rows.rotation[..], &rows.translation[..]);
        let gate = self.shape.gate.then(|| rows.gate.as_deref().unwrap_or(&[]));
        let body_gate = self
            .shape
            .body_gate
            .then(|| rows.body_gate.as_deref().unwrap_or(&[]));
        let gate_rows = |what: &'static str, g: Option<&[f32]>| match g {
            Some(g) => check_rows(what, self.shape.masked * anchors::ANCHORS, g),
            None => Ok(()),
        };
        let checked = check_prediction(self.shape.width() * 3, rotation, translation)
            .and_then(|()| gate_rows("the network's gate", gate))
            .and_then(|()| gate_rows("the network's body gate", body_gate));
        if let Err(error) = checked {
            // The frame is dropped: the stream is as it was before `prepare`.
            self.human.pop_back();
            self.ahead -= 1;
            self.frames -= 1;
            return Err(error);
        }
        let (visible, masked) = (self.shape.visible, self.shape.masked);
        let row = |rows: &[f32], p: usize| {
            Vec3::new(
                rows[3 * p].into(),
                rows[3 * p + 1].into(),
                rows[3 * p + 2].into(),
            )
        };
        let newest = visible + self.ahead - 1;
        let rotation_rows: Vec<Vec3> = (visible..=newest).map(|p| row(rotation, p)).collect();
        let translation_rows: Vec<Vec3> = (visible..=newest).map(|p| row(translation, p)).collect();
        let commits = self.ahead == masked;
        let (integrated, gate_after) = match gate {
            Some(gate) => {
                // The windows that commit a frame are the offline tracker's; a window before
                // the first of them is one no frame is decided from.
                let horizons = commits.then(|| {
                    let mut h = self.horizons.clone();
                    h.add(gate, body_gate);
                    h
                });
                let followed = self.follow(
                    &human,
                    (gate, body_gate),
                    horizons.as_ref(),
                    &rotation_rows,
                    &translation_rows,
                );
                if let Some(mut h) = horizons {
                    h.advance();
                    self.horizons = h;
                }
                followed
            }
            None => (
                self.integrate(
                    &human,
                    *self.committed.back().expect("never empty"),
                    &rotation_rows,
                    &translation_rows,
                ),
                self.gate,
            ),
        };
        if commits {
            self.gate = gate_after;
            // Every masked frame's person is known: the first is committed.
            self.committed.pop_front();
            self.committed.push_back(integrated[0]);
            self.human.pop_front();
            self.ahead -= 1;
        }
        Ok(integrated.last().expect("at least one frame").principal())
    }

    /// The object seen at the newest frame by another sensor. The tracker's own poses are
    /// dropped: the frames it sees become the constant-velocity path through the last two known
    /// poses (this observation and the one before it, or the start's last frame), so that what
    /// drifted, position and velocity alike, does not carry on.
    pub fn observe(&mut self, object: &ObjectPose) -> Result<(), StreamError> {
        check_object(object)?;
        if self.pending.is_some() {
            return Err(StreamError::Pending);
        }
        let newest = self.frame();
        let (at, known) = self.anchor;
        let span = newest.saturating_sub(at).max(1) as f64;
        // The path is straight in the coordinates the network reads rotations in: rotation
        // vectors (component-wise offsets), or the rotation group (geodesic offsets).
        let seen = rotation::nearest_equivalent(&object.rotation, &known.rotation);
        let from = rotation::exp(&known.rotation);
        let turn = rotation::log(&(from.transpose() * rotation::exp(&seen)));
        let geodesic = self.shape.encoding.rotation == RotationOffsetKind::Geodesic;
        let visible = self.shape.visible;
        let mut previous = known.rotation;
        self.committed.clear();
        for k in 0..visible {
            let frame = newest as f64 - (visible - 1 - k) as f64;
            let s = (frame - at as f64) / span;
            let r = if geodesic {
                rotation::log(&(from * rotation::exp(&(turn * s))))
            } else {
                known.rotation + (seen - known.rotation) * s
            };
            previous = rotation::nearest_equivalent(&r, &previous);
            self.committed.push_back(ObjectPose {
                rotation: previous,
                translation: known.translation + (object.translation - known.translation) * s,
            });
        }
        // The newest is the observation itself, not its round trip through the path.
        let last = self.committed.back_mut().expect("never empty");
        *last = ObjectPose {
            rotation: rotation::nearest_equivalent(&object.rotation, &last.rotation),
            translation: object.translation,
        };
        self.anchor = (newest, *last);
        for _ in 0..self.ahead {
            self.human.pop_front();
        }
        self.ahead = 0;
        self.gate = self.given_gate();
        self.horizons.clear();
        Ok(())
    }

    /// Starts again from `start`, as [`Self::new`].
    pub fn reset(&mut self, model: &Model, start: &[StartFrame]) -> Result<(), StreamError> {
        *self = Self::new(model, start)?;
        Ok(())
    }

    fn pose(&mut self, model: &Model, frame: &HumanFrame) -> Result<Posed, StreamError> {
        if frame.pose.iter().any(|x| !x.is_finite()) {
            return Err(StreamError::NonFinite { what: "pose" });
        }
        if frame.betas.iter().any(|x| !x.is_finite()) {
            return Err(StreamError::NonFinite { what: "betas" });
        }
        if frame.trans.iter().any(|x| !x.is_finite()) {
            return Err(StreamError::NonFinite { what: "trans" });
        }
        if self
            .shaped
            .as_ref()
            .is_none_or(|s| s.betas != frame.betas[..])
        {
            self.shaped = Some(model.body.shape(&frame.betas)?);
        }
        let shaped = self.shaped.as_ref().expect("just set");
        let pose = continuous(&frame.pose, self.human.back().map(|p| &p.pose));
        let all = model.body.posed_joints(shaped, &pose, &frame.trans)?;
        Ok(Posed {
            pose,
            joints: smpl_joints(&model.body)?.map(|k| all[k]),
        })
    }

    /// The window: the last `visible` committed frames and the `masked` after them, the person's
    /// frames not yet seen held at the newest, the object's masked frames at the last committed
    /// (the network does not read them).
    fn window(&self) -> (Windows, coords::Features) {
        let width = self.shape.width();
        let newest = *self.human.back().expect("never empty");
        let last = *self.committed.back().expect("never empty");
        let human: Vec<Posed> = self
            .human
            .iter()
            .copied()
            .chain(std::iter::repeat(newest))
            .take(width)
            .collect();
        let held: Vec<ObjectPose> = self
            .committed
            .iter()
            .copied()
            .chain(std::iter::repeat(last))
            .take(width)
            .collect();
        let object: Vec<RigidTransform> = held.iter().map(ObjectPose::transform).collect();
        let rotations: Vec<Vec3> = held.iter().map(|p| p.rotation).collect();
        let pose: Vec<[f64; 72]> = human.iter().map(|h| h.pose).collect();
        let joints: Vec<[Vec3; JOINTS]> = human.iter().map(|h| h.joints).collect();
        let whole = 0..width;
        let segments = std::slice::from_ref(&whole);
        let motion = Motion {
            pose: &pose,
            joints: &joints,
            object: &object,
            segments,
            labels: None,
        };
        let encoding = self.shape.encoding;
        let spec = WindowSpec {
            width,
            masked: self.shape.masked,
            stride: 1,
        };
        let features = coords::motion_features_with(motion, &rotations, encoding);
        let windows =
            WindowSet::build(std::slice::from_ref(&features), encoding.system, spec).all();
        (windows, features)
    }

    /// The gate as the given frames (the start's, or an observation's path) leave it.
    fn given_gate(&self) -> gated::Gate {
        // The committed frames' people: those before the frames ahead.
        let seen = self.human.len() - self.ahead;
        let n = self.committed.len().min(seen);
        let people = self.human.iter().take(seen).skip(seen - n);
        let pose: Vec<[f64; 72]> = people.clone().map(|h| h.pose).collect();
        let joints: Vec<[Vec3; JOINTS]> = people.map(|h| h.joints).collect();
        let objects: Vec<RigidTransform> = self
            .committed
            .iter()
            .skip(self.committed.len() - n)
            .map(ObjectPose::transform)
            .collect();
        gated::Gate::new(gated::hot_start_anchor(&pose, &joints, &objects))
    }

    /// Absolute poses of the masked frames `visible..visible + rows.len()` moved as the gate's
    /// logits `gate` pick, with its body gate's when it has one (averaged over the windows
    /// before as `horizons` holds them, for a window that commits a frame; `Free` frames by
    /// their rows), from the last committed
    /// pose, a late change made from the frame it happened in (with hindsight); and the gate's
    /// state after the first of them.
    fn follow(
        &self,
        human: &HumanRowsOwned,
        (gate, body_gate): (&[f32], Option<&[f32]>),
        horizons: Option<&gated::Horizons>,
        rotation: &[Vec3],
        translation: &[Vec3],
    ) -> (Vec<ObjectPose>, gated::Gate) {
        let v = self.shape.visible;
        let mut state = self.gate;
        let mut after_first = state;
        // The window's body frames, smoothed within it as the offline tracker smooths them.
        let window: Vec<[RigidTransform; 3]> = self
            .human
            .iter()
            .take(self.shape.width())
            .map(|h| anchors::body_frames(&h.pose, &h.joints))
            .collect();
        let body_frames = anchors::smoothed(&window, self.shape.carry_smoothing);
        let frames = |p: usize| body_frames[p];
        let mut last = *self.committed.back().expect("never empty");
        let mut out = Vec::with_capacity(rotation.len());
        for k in 0..rotation.len() {
            let previous = state.current;
            let (logits, body) = match horizons {
                Some(h) => h.logits(k, gate, body_gate),
                None => (gated::own(k, gate), body_gate.map(|b| gated::own(k, b))),
            };
            let (human_before, human_now) = (frames(v + k - 1), frames(v + k));
            let reach = gated::Reach::of(&last.transform(), &human_now);
            let anchor = state.decide(&logits, body.as_deref(), self.shape.picking, reach);
            let history: Vec<RigidTransform> = self
                .committed
                .iter()
                .chain(&out)
                .map(ObjectPose::transform)
                .collect();
            let n = gated::HINDSIGHT.min(history.len());
            let earliest = history.len() - n;
            let looked_back = (self.shape.hindsight && previous != anchor).then(|| {
                let body: Vec<[RigidTransform; 3]> = (v + k - n..=v + k).map(frames).collect();
                gated::hindsight(
                    previous,
                    anchor,
                    &body,
                    &history[earliest..],
                    self.shape.grasp_lag,
                    self.shape.grasp_since_rest.then_some(&state.rest),
                )
            });
            if let Some(second) = history.get(earliest + 1) {
                state.rest.remember(second, &frames(v + k - n + 1));
            }
            if k == 0 {
                after_first = state;
            }
            let (pose, r) = gated::moved(
                anchor,
                looked_back.flatten(),
                [&human_before, &human_now],
                (&last.transform(), &last.rotation),
                || {
                    // The frame's own row, integrated from the pose before it.
                    let one = ObjectPose {
                        rotation: last.rotation,
                        translation: last.translation,
                    };
                    let rows = (
                        human.0[v + k - 1..=v + k].to_vec(),
                        human.1[v + k - 1..=v + k].to_vec(),
                    );
                    let p =
                        self.integrate_rows(&rows, 1, one, &rotation[k..=k], &translation[k..=k]);
                    p[0].transform()
                },
            );
            last = ObjectPose {
                rotation: r,
                translation: pose.translation,
            };
            out.push(last);
        }
        (out, after_first)
    }

    /// Absolute poses of the masked frames `visible..visible + rows.len()` from their rows,
    /// integrated from `last`, the pose before the first of them.
    fn integrate(
        &self,
        human: &HumanRowsOwned,
        last: ObjectPose,
        rotation: &[Vec3],
        translation: &[Vec3],
    ) -> Vec<ObjectPose> {
        self.integrate_rows(human, self.shape.visible, last, rotation, translation)
    }

    /// Absolute poses from rows whose first is the frame at `first` of `human`'s rows.
    fn integrate_rows(
        &self,
        human: &HumanRowsOwned,
        first: usize,
        last: ObjectPose,
        rotation: &[Vec3],
        translation: &[Vec3],
    ) -> Vec<ObjectPose> {
        let encoding = self.shape.encoding;
        if encoding.system == CoordinateSystem::Absolute {
            return rotation
                .iter()
                .zip(translation)
                .map(|(r, t)| ObjectPose {
                    rotation: *r,
                    translation: *t,
                })
                .collect();
        }
        let v = first;
        // Cross-offsets need the person's rows of the same frames (and the one before).
        let n = rotation.len();
        let with_zero = |rows: &[Vec3]| {
            std::iter::once(Vec3::zeros())
                .chain(rows.iter().copied())
                .collect::<Vec<_>>()
        };
        let (r, t) = coords::integrate_object(
            encoding,
            (last.rotation, last.translation),
            &with_zero(rotation),
            &with_zero(translation),
            Some(HumanRows {
                pose: &human.0[v - 1..=v + n - 1],
                joints: &human.1[v - 1..=v + n - 1],
            }),
        );
        r[1..]
            .iter()
            .zip(&t[1..])
            .map(|(r, t)| ObjectPose {
                rotation: *r,
                translation: *t,
            })
            .collect()
    }
}

/// A window's rows from the network: `expected` values each, all finite.
fn check_prediction(
    expected: usize,
    rotation: &[f32],
    translation: &[f32],
) -> Result<(), StreamError> {
    check_rows("the network's prediction", expected, rotation)?;
    check_rows("the network's prediction", expected, translation)
}

/// Rows from the network (`what`): `expected` values, all finite.
fn check_rows(what: &'static str, expected: usize, rows: &[f32]) -> Result<(), StreamError> {
    if rows.len() != expected {
        return Err(StreamError::Prediction {
            expected,
            got: rows.len(),
        });
    }
    if rows.iter().any(|x| !x.is_finite()) {
        return Err(StreamError::NonFinite { what });
    }
    Ok(())
}

/// The angle up to which a stream's first rotation vector is taken as it is: two turns.
const TAKEN_AS_IS_RAD: f64 = 4.0 * std::f64::consts::PI;

/// A stream's first rotation vector: as it is up to [`TAKEN_AS_IS_RAD`] (so that a stream
/// reads its frames as the offline tracker does), else on the principal branch.
fn taken(aa: &Vec3) -> Vec3 {
    if aa.norm() <= TAKEN_AS_IS_RAD {
        *aa
    } else {
        rotation::principal(aa)
    }
}

/// `aa`, or the equivalent rotation vector nearest to `reference` when that is another one
/// (`aa` itself, bit for bit, when it is already the nearest).
fn near(aa: &Vec3, reference: &Vec3) -> Vec3 {
    let nearest = rotation::nearest_equivalent(aa, reference);
    if (nearest - aa).norm() < 1e-9 {
        *aa
    } else {
        nearest
    }
}

/// `pose`'s 24 rotation vectors, each the equivalent nearest to `previous`'s (a stream's first
/// frame: [`taken`]). The network reads component-wise offsets between frames, which a whole
/// turn, or a client's angles wrapped at pi, would turn into jumps; any finite rotation
/// vector, however long, is a rotation.
fn continuous(pose: &[f64; 72], previous: Option<&[f64; 72]>) -> [f64; 72] {
    let mut out = *pose;
    for j in 0..24 {
        let aa = Vec3::new(pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]);
        let kept = match previous {
            Some(p) => near(&aa, &Vec3::new(p[3 * j], p[3 * j + 1], p[3 * j + 2])),
            None => taken(&aa),
        };
        out[3 * j..3 * j + 3].copy_from_slice(kept.as_slice());
    }
    out
}

fn check_object(object: &ObjectPose) -> Result<(), StreamError> {
    if object
        .rotation
        .iter()
        .chain(object.translation.iter())
        .all(|x| x.is_finite())
    {
        Ok(())
    } else {
        Err(StreamError::NonFinite {
            what: "the object's pose",
        })
    }
}

/// One object followed through one stream of the person's frames.
pub struct Tracker<'m> {
    model: &'m Model,
    template: Template,
    stream: Stream,
}

impl<'m> Tracker<'m> {
    /// Starts from the object's pose in `start` (the network's `visible` frames, 8).
    pub fn new(
        model: &'m Model,
        template: Template,
        start: &[StartFrame],
    ) -> Result<Self, StreamError> {
        Ok(Self {
            model,
            template,
            stream: Stream::new(model, start)?,
        })
    }

    /// The object's pose in the person's newest frame.
    pub fn push(&mut self, frame: &HumanFrame) -> Result<ObjectPose, StreamError> {
        let windows = self.stream.prepare(self.model, frame)?;
        let rows = self.model.predict(&windows);
        self.stream.complete(&rows)
    }

    /// The object seen again (by another sensor) in the newest frame.
    pub fn observe(&mut self, object: &ObjectPose) -> Result<(), StreamError> {
        self.stream.observe(object)
    }

    /// Starts again from `start`.
    pub fn reset(&mut self, start: &[StartFrame]) -> Result<(), StreamError> {
        self.stream.reset(self.model, start)
    }

    /// The index of the newest frame (the start's first is 0).
    pub fn frame(&self) -> u64 {
        self.stream.frame()
    }

    /// The stream's state (the newest committed frame, the frames held).
    pub fn stream(&self) -> &Stream {
        &self.stream
    }

    /// The template's vertices at `pose`.
    pub fn vertices(&self, pose: &ObjectPose) -> Vec<Vec3> {
        self.template.posed(&pose.transform())
    }

    pub fn template(&self) -> &Template {
        &self.template
    }
}
