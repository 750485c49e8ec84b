//! Scripted interactions (thesis §1.1) in a gravity-aligned scene: the person's pose and the
//! object's pose in every frame, and who touches the object.
//!
//! While an object is held, its pose is set first and the arms are solved by IK so that each
//! wrist sits on its grasp point with a fixed grip orientation: the object is then rigid
//! relative to the wrists. Objects carried on the back or in one hand follow that joint's
//! frame. Otherwise the object rests upright on the floor, or slides on it while pushed.

use std::f64::consts::{PI, TAU};

use h2oca_geometry::{Mat3, RigidTransform, Vec3, rotation};
use rand::Rng;

use super::motion::{Body, CHEST, PELVIS, Pose, Side, rot_x, rot_y, rot_z};
use super::objects::{Handling, ObjectTemplate};

/// What the person does with the object: the action word of BEHAVE's sequence names (none
/// for free handling), and so which chain of actions a sequence is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Interaction {
    /// Free handling, named after the object alone: pick it up, look it over, carry it, turn
    /// it, put it down, again.
    #[serde(rename = "free")]
    Free,
    #[serde(rename = "lift")]
    LiftAndPutDown,
    #[serde(rename = "hug")]
    Hug,
    #[serde(rename = "move")]
    CarryWalking,
    #[serde(rename = "push")]
    PushPull,
    #[serde(rename = "hand")]
    HoldOneHand,
    #[serde(rename = "twohand")]
    TwoHands,
    #[serde(rename = "back")]
    CarryOnBack,
    #[serde(rename = "sit")]
    SitOn,
    #[serde(rename = "sitstand")]
    SitStand,
    #[serde(rename = "lean")]
    LeanOn,
    /// A ball pushed and rolled with the foot (BEHAVE's `play`).
    #[serde(rename = "play", alias = "kick")]
    Play,
    /// Typing on a keyboard held in the hands.
    #[serde(rename = "typing")]
    Typing,
    /// Laying a suitcase or toolbox down on its back to open it, and standing it up again.
    #[serde(rename = "open")]
    Open,
    /// Laying a suitcase down on the ground and standing it up again.
    #[serde(rename = "ground")]
    Ground,
}

impl Interaction {
    pub const ALL: [Interaction; 15] = [
        Interaction::Free,
        Interaction::LiftAndPutDown,
        Interaction::Hug,
        Interaction::CarryWalking,
        Interaction::PushPull,
        Interaction::HoldOneHand,
        Interaction::TwoHands,
        Interaction::CarryOnBack,
        Interaction::SitOn,
        Interaction::SitStand,
        Interaction::LeanOn,
        Interaction::Play,
        Interaction::Typing,
        Interaction::Open,
        Interaction::Ground,
    ];

    /// The action word of the sequence name, in BEHAVE's style (`free` has none in names).
    pub fn action(self) -> &'static str {
        match self {
            Interaction::Free => "free",
            Interaction::LiftAndPutDown => "lift",
            Interaction::Hug => "hug",
            Interaction::CarryWalking => "move",
            Interaction::PushPull => "push",
            Interaction::HoldOneHand => "hand",
            Interaction::TwoHands => "twohand",
            Interaction::CarryOnBack => "back",
            Interaction::SitOn => "sit",
            Interaction::SitStand => "sitstand",
            Interaction::LeanOn => "lean",
            Interaction::Play => "play",
            Interaction::Typing => "typing",
            Interaction::Open => "open",
            Interaction::Ground => "ground",
        }
    }

    pub fn from_action(action: &str) -> Option<Self> {
        let action = if action == "kick" { "play" } else { action };
        Self::ALL.into_iter().find(|i| i.action() == action)
    }

    /// The name suffix of a sequence: `_<action>`, or nothing for free handling.
    pub fn name_suffix(self) -> String {
        match self {
            Interaction::Free => String::new(),
            other => format!("_{}", other.action()),
        }
    }

    /// The actions a sequence of this interaction chains for object `t` (empty when the
    /// object does not take it).
    pub fn actions(self, t: &ObjectTemplate) -> Vec<Action> {
        use Action::*;
        let ball = matches!(t.name, "basketball" | "yogaball");
        let small = t.handling == Handling::OneHand;
        // BEHAVE's people also sit on the yoga ball and the square table.
        let seat = t.handling == Handling::Seat || matches!(t.name, "yogaball" | "tablesquare");
        match self {
            Interaction::Free => {
                let mut out = match t.handling {
                    // Carried most, as BEHAVE's people do.
                    Handling::TwoHands => vec![Handle, Handle, Turn, Carry],
                    Handling::OneHand => vec![OneHand, Carry],
                    Handling::Seat => vec![Handle, Lift, Push, Sit],
                    Handling::Support => vec![Handle, Lift, Push, Lean],
                    Handling::Back => vec![Handle, Carry],
                };
                if ball {
                    out.push(Kick);
                }
                out
            }
            Interaction::LiftAndPutDown if small => vec![OneHand],
            Interaction::LiftAndPutDown => vec![Lift, Turn],
            Interaction::Hug if matches!(t.handling, Handling::TwoHands | Handling::Back) => {
                vec![Hug]
            }
            Interaction::CarryWalking if small => vec![Carry],
            Interaction::CarryWalking => vec![Carry, Push],
            Interaction::PushPull if !small => vec![Push],
            Interaction::HoldOneHand if t.handling != Handling::Support => vec![OneHand],
            Interaction::TwoHands if !small => vec![Carry, Lift],
            Interaction::CarryOnBack if t.handling == Handling::Back => {
                vec![PutOn, BackWalk, BackWalk, BackWalk, TakeOff]
            }
            // Pulled into place, sat on, pushed back.
            Interaction::SitOn if seat => vec![Sit, Sit, Push],
            Interaction::SitStand if seat => vec![SitBriefly],
            Interaction::LeanOn if t.handling == Handling::Support => vec![Lean],
            Interaction::Play if ball => vec![Kick],
            Interaction::Typing if t.name == "keyboard" => vec![Type],
            Interaction::Open if matches!(t.name, "suitcase" | "toolbox") => {
                vec![LayDown, Open, Raise]
            }
            Interaction::Ground if t.name == "suitcase" => vec![LayDown, Raise, Handle],
            _ => Vec::new(),
        }
    }

    /// Whether object `t` takes this interaction.
    pub fn takes(self, t: &ObjectTemplate) -> bool {
        !self.actions(t).is_empty()
    }
}

/// One scripted action of a sequence's chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Lift from the floor, hold, put back down.
    Lift,
    /// Lift, turn it about the vertical while held, put it down turned.
    Turn,
    /// Lift and hug it close to the chest.
    Hug,
    /// Pick up, walk a curved path with it, put it down.
    Carry,
    /// Pick up, look it over, walk a few steps with it, look it over again, put it down.
    Handle,
    /// Push along the floor, pull part of the way back.
    Push,
    /// Pick up with one hand, move it about, put it back.
    OneHand,
    /// Walk with the object on the back.
    BackWalk,
    /// Put a backpack on from the floor, or take it off and set it down.
    PutOn,
    TakeOff,
    /// Pick it up and type on it, held in the hands.
    Type,
    /// Pick it up, turn it onto its back in the hands and lay it down so.
    LayDown,
    /// Bend over it lying on its back with both hands on its lid.
    Open,
    /// Pick it up from its back, stand it upright again and set it down.
    Raise,
    /// Walk to the seat, sit, get up, step away.
    Sit,
    /// The same with a short sit.
    SitBriefly,
    /// Lean on it with both hands.
    Lean,
    /// Roll a ball forward with the foot.
    Kick,
}

impl Action {
    /// How the object is when it begins, and when it ends.
    pub fn placement(self) -> (Placement, Placement) {
        use Placement::*;
        match self {
            Action::BackWalk => (Worn, Worn),
            Action::PutOn => (Upright, Worn),
            Action::TakeOff => (Worn, Upright),
            Action::LayDown => (Upright, Lying),
            Action::Open => (Lying, Lying),
            Action::Raise => (Lying, Upright),
            _ => (Upright, Upright),
        }
    }

    /// The range of its duration in seconds.
    pub fn seconds(self) -> (f64, f64) {
        match self {
            Action::Lift | Action::Hug | Action::Turn => (9.0, 12.0),
            Action::Carry => (10.0, 14.0),
            Action::Handle => (14.0, 18.0),
            Action::Push => (5.0, 7.0),
            Action::OneHand => (6.0, 8.0),
            Action::BackWalk => (6.0, 9.0),
            Action::PutOn | Action::TakeOff => (5.0, 7.0),
            Action::Type => (10.0, 14.0),
            Action::LayDown | Action::Raise => (8.0, 10.0),
            Action::Open => (5.0, 8.0),
            Action::Sit => (7.0, 9.0),
            Action::SitBriefly => (5.5, 6.5),
            Action::Lean => (4.0, 5.0),
            Action::Kick => (3.0, 4.0),
        }
    }
}

/// How an object is between actions: standing upright on the floor, lying on its back, or
/// worn on the back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    Upright,
    Lying,
    Worn,
}

/// Who touches the object in a frame (saved as `contact` in `annotations.npz`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Contact {
    None = 0,
    LeftHand = 1,
    RightHand = 2,
    BothHands = 3,
    Back = 4,
    Seat = 5,
    Lean = 6,
    RightFoot = 7,
}

/// One generated frame, in the scene.
#[derive(Debug, Clone)]
pub struct Frame {
    pub pose: Pose,
    /// The centred template's pose.
    pub object: RigidTransform,
    pub contact: Contact,
}

impl Frame {
    /// A frame whose object is touched by `contact` while `held`.
    fn new(pose: Pose, object: RigidTransform, held: bool, contact: Contact) -> Self {
        let contact = if held { contact } else { Contact::None };
        Self {
            pose,
            object,
            contact,
        }
    }
}

/// The fraction of a walk of `total` seconds done after `t`: speeding up evenly for
/// `speed_up` seconds, walking steadily, slowing down as long at the end.
pub(super) fn cruise(t: f64, total: f64, speed_up: f64) -> f64 {
    if total <= 2.0 * speed_up {
        return smooth(t / total);
    }
    let v = 1.0 / (total - speed_up);
    if t < speed_up {
        v * t * t / (2.0 * speed_up)
    } else if t < total - speed_up {
        v * (speed_up / 2.0 + t - speed_up)
    } else {
        1.0 - v * (total - t) * (total - t) / (2.0 * speed_up)
    }
}

pub(super) fn smooth(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Progress through phase `[a, b]` of a script at time `u`, smoothed.
pub(super) fn phase(u: f64, a: f64, b: f64) -> f64 {
    smooth((u - a) / (b - a))
}

pub(super) fn forward(heading: f64) -> Vec3 {
    Vec3::new(heading.sin(), 0.0, heading.cos())
}

fn left(heading: f64) -> Vec3 {
    Vec3::new(heading.cos(), 0.0, -heading.sin())
}

/// The object standing upright on the floor at `xz` with its front turned by `yaw`.
pub(super) fn on_floor(t: &ObjectTemplate, xz: Vec3, yaw: f64) -> RigidTransform {
    RigidTransform::new(rot_y(yaw), Vec3::new(xz.x, t.bottom(), xz.z))
}

/// Grip orientations in the object's frame: two hands on the sides (palms inwards, fingers
/// forward), or on the near face (palms forwards, fingers up), per side.
fn side_grip(side: Side) -> Mat3 {
    let (x, y, z) = (Vec3::x(), Vec3::y(), Vec3::z());
    match side {
        Side::Left => Mat3::from_columns(&[z, x, y]),
        Side::Right => Mat3::from_columns(&[-z, -x, y]),
    }
}

fn face_grip(side: Side) -> Mat3 {
    let (x, y, z) = (Vec3::x(), Vec3::y(), Vec3::z());
    match side {
        Side::Left => Mat3::from_columns(&[y, -z, -x]),
        Side::Right => Mat3::from_columns(&[-y, -z, x]),
    }
}

/// Where the hands hold an object: grasp points and grip orientations in its frame.
#[derive(Debug, Clone, Copy)]
struct Grip {
    points: [Vec3; 2],
    rotations: [Mat3; 2],
    /// The box centre, from which each grasp point is outwards.
    centre: Vec3,
}

/// How far the wrist joint's centre lies from the surface a palm is on.
const PALM: f64 = 0.03;

impl Grip {
    fn sides(t: &ObjectTemplate) -> Self {
        let c = t.box_centre;
        // The wrist joint sits a palm's thickness off the surface.
        let hx = t.half_extent.x + PALM;
        Self {
            points: [c + Vec3::new(hx, 0.0, 0.0), c - Vec3::new(hx, 0.0, 0.0)],
            rotations: [side_grip(Side::Left), side_grip(Side::Right)],
            centre: c,
        }
    }

    fn near_face(t: &ObjectTemplate) -> Self {
        let c = t.box_centre;
        let h = t.half_extent;
        Self {
            points: [
                c + Vec3::new(0.6 * h.x, 0.8 * h.y, -h.z - PALM),
                c + Vec3::new(-0.6 * h.x, 0.8 * h.y, -h.z - PALM),
            ],
            rotations: [face_grip(Side::Left), face_grip(Side::Right)],
            centre: c,
        }
    }

    fn top(t: &ObjectTemplate, spread: f64) -> Self {
        let c = t.box_centre;
        let h = t.half_extent;
        let palm_down = |side: Side| rot_y(-side.sign() * PI / 2.0);
        Self {
            points: [
                c + Vec3::new(spread * h.x, h.y + PALM, -0.7 * h.z),
                c + Vec3::new(-spread * h.x, h.y + PALM, -0.7 * h.z),
            ],
            rotations: [palm_down(Side::Left), palm_down(Side::Right)],
            centre: c,
        }
    }

    /// The world wrist targets when the object is at `object`.
    fn targets(&self, object: &RigidTransform) -> [(Vec3, Mat3); 2] {
        [0, 1].map(|k| {
            (
                object.apply(&self.points[k]),
                object.rotation * self.rotations[k],
            )
        })
    }
}

const SIDES: [Side; 2] = [Side::Left, Side::Right];

fn elbow_pole(heading: f64, side: Side) -> Vec3 {
    -Vec3::y() + left(heading) * (0.6 * side.sign()) - forward(heading) * 0.3
}

fn shoulder_mid(frames: &[RigidTransform]) -> Vec3 {
    (frames[Side::Left.shoulder()].translation + frames[Side::Right.shoulder()].translation) / 2.0
}

/// The wrist positions of a relaxed pose (where reaching starts and releasing ends).
fn relaxed_wrists(pose: &Pose, body: &Body) -> [Vec3; 2] {
    let frames = pose.frames(body);
    SIDES.map(|s| frames[s.wrist()].translation)
}

/// Puts both hands on `grip` of `object`, blended by `reach` from the relaxed wrist positions
/// (0) to the grasp points (1). Returns the largest miss.
fn hands_on(
    pose: &mut Pose,
    body: &Body,
    heading: f64,
    grip: &Grip,
    object: &RigidTransform,
    reach: f64,
) -> f64 {
    let relaxed_frames = pose.frames(body);
    let relaxed = SIDES.map(|s| relaxed_frames[s.wrist()].translation);
    let targets = grip.targets(object);
    let mut miss: f64 = 0.0;
    for (k, side) in SIDES.iter().enumerate() {
        let (p, r) = targets[k];
        // Come at the grasp point from outside the object, not through it.
        let outwards = object.rotation * (grip.points[k] - grip.centre).normalize();
        let outside = p + outwards * 0.12;
        let target = if reach < 0.7 {
            relaxed[k] + (outside - relaxed[k]) * (reach / 0.7)
        } else {
            outside + (p - outside) * ((reach - 0.7) / 0.3)
        };
        let hand = if reach >= 1.0 {
            r
        } else {
            rotation::slerp(&relaxed_frames[side.wrist()].rotation, &r, reach)
        };
        miss = miss.max(pose.reach(body, *side, &target, &hand, &elbow_pole(heading, *side)));
    }
    miss
}

/// How far in front of the shoulders an object can be held by `grip`, found by moving the
/// object towards the body until both grasp points are within 95 % of the arm's reach.
fn reachable(
    pose: &Pose,
    body: &Body,
    grip: &Grip,
    mut object: RigidTransform,
    heading: f64,
) -> RigidTransform {
    let limit = 0.95 * (body.arm.0 + body.arm.1);
    let frames = pose.frames(body);
    for _ in 0..200 {
        let worst = SIDES
            .iter()
            .enumerate()
            .map(|(k, s)| (object.apply(&grip.points[k]) - frames[s.shoulder()].translation).norm())
            .fold(0.0, f64::max);
        if worst <= limit {
            break;
        }
        object.translation -= forward(heading) * 0.01;
    }
    object
}

/// Moves a held object towards the shoulders until both grasp points are within 97 % of the
/// arm's reach (along the floor only when `level`), so that the IK always lands the wrists on
/// them. An object already within reach is left where it is.
fn fit_in_reach(
    pose: &Pose,
    body: &Body,
    grip: &Grip,
    mut object: RigidTransform,
    level: bool,
) -> RigidTransform {
    let limit = 0.97 * (body.arm.0 + body.arm.1);
    let frames = pose.frames(body);
    let shoulders = SIDES.map(|s| frames[s.shoulder()].translation);
    for _ in 0..50 {
        let gaps = [0, 1].map(|k| object.apply(&grip.points[k]) - shoulders[k]);
        let excess = gaps
            .iter()
            .map(|g| g.norm() - limit)
            .fold(f64::NEG_INFINITY, f64::max);
        if excess <= 0.0 {
            break;
        }
        let mut towards = -(gaps[0] + gaps[1]);
        if level {
            towards.y = 0.0;
        }
        object.translation += towards.normalize() * (excess + 1e-3);
    }
    object
}

/// The lowest bend at which `point` is within reach of the `side` hand.
fn bend_for_hand(body: &Body, stand: &Pose, side: Side, point: &Vec3) -> f64 {
    let limit = 0.95 * (body.arm.0 + body.arm.1);
    (0..=50)
        .map(|k| k as f64 / 50.0)
        .find(|&b| {
            let mut p = stand.clone();
            p.bend(b);
            p.ground(body);
            (point - p.frames(body)[side.shoulder()].translation).norm() <= limit
        })
        .unwrap_or(1.0)
}

/// The lowest bend at which both grasp points of `object` are within reach.
fn bend_to_reach(body: &Body, stand: &Pose, grip: &Grip, object: &RigidTransform) -> Option<f64> {
    let limit = 0.95 * (body.arm.0 + body.arm.1);
    (0..=50).map(|k| k as f64 / 50.0).find(|&b| {
        let mut p = stand.clone();
        p.bend(b);
        p.ground(body);
        let frames = p.frames(body);
        SIDES.iter().enumerate().all(|(k, s)| {
            (object.apply(&grip.points[k]) - frames[s.shoulder()].translation).norm() <= limit
        })
    })
}

/// How a held object is moved from where it is held: raised, shifted to the person's left,
/// tilted about its x axis and turned about the vertical (metres and radians).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Offset {
    up: f64,
    side: f64,
    tilt: f64,
    spin: f64,
}

impl Offset {
    fn plus(self, other: Offset) -> Offset {
        Offset {
            up: self.up + other.up,
            side: self.side + other.side,
            tilt: self.tilt + other.tilt,
            spin: self.spin + other.spin,
        }
    }

    fn lerp(self, other: Offset, f: f64) -> Offset {
        let mix = |a: f64, b: f64| a + (b - a) * f;
        Offset {
            up: mix(self.up, other.up),
            side: mix(self.side, other.side),
            tilt: mix(self.tilt, other.tilt),
            spin: mix(self.spin, other.spin),
        }
    }
}

/// The poses a held object is moved through in turn, pausing at each, as people look an
/// object over: from where it is held, through each key, back.
#[derive(Debug, Clone, Copy)]
struct Moves([Offset; 7]);

impl Moves {
    /// Keys for `object`: a long object is moved less, so that its ends keep to a hand's
    /// pace and within the arms' reach.
    fn draw(object: &ObjectTemplate, rng: &mut impl Rng) -> Self {
        let scale = (0.3 / object.half_extent.max()).min(1.0);
        Self(std::array::from_fn(|_| Offset {
            up: scale * rng.random_range(-0.15..0.3),
            side: scale * rng.random_range(-0.2..0.2),
            tilt: scale * rng.random_range(-0.7..0.7),
            spin: scale * rng.random_range(-0.8..0.8),
        }))
    }

    /// The offset at `s` (0 to 1) of the way through the moves, each key scaled by `scale`.
    fn at(&self, s: f64, scale: f64) -> Offset {
        let segments = self.0.len() + 1;
        let x = s.clamp(0.0, 1.0) * segments as f64;
        let i = (x.floor() as usize).min(segments - 1);
        let key = |j: usize| {
            if j == 0 || j == segments {
                Offset::default()
            } else {
                self.0[j - 1].lerp(Offset::default(), 1.0 - scale)
            }
        };
        key(i).lerp(key(i + 1), smooth(x - i as f64))
    }
}

/// The random choices of one action and the scripts that use them.
pub struct Script<'a> {
    body: &'a Body<'a>,
    object: &'a ObjectTemplate,
    heading: f64,
    /// The pelvis's start on the floor plane.
    start: Vec3,
    /// Heading change over a walk (radians).
    pub turn: f64,
    /// Length of a walk (metres).
    pub distance: f64,
    /// Amplitude of small movements while holding.
    pub sway: f64,
    /// How far a turned object turns about the vertical while held (radians).
    pub spin: f64,
    /// How a held object is moved about in the hands.
    moves: Moves,
    /// The object's pose where it rests at the start (scripts that move it from rest).
    rest: RigidTransform,
    /// How deep to bend to reach the object where it is picked up and put down (found once).
    depth: [std::cell::OnceCell<f64>; 2],
    /// How deep to bend over a pushed object (found once).
    lean: std::cell::OnceCell<f64>,
}

impl<'a> Script<'a> {
    /// An action by a person standing at `start` facing `heading` (see [`Script::stance`]),
    /// the object resting at `rest`, with its random choices drawn from `rng`.
    pub fn new(
        body: &'a Body<'a>,
        object: &'a ObjectTemplate,
        start: Vec3,
        heading: f64,
        rest: RigidTransform,
        rng: &mut impl Rng,
    ) -> Self {
        Self {
            body,
            object,
            heading,
            start,
            turn: rng.random_range(-0.8..0.8),
            distance: rng.random_range(1.0..2.0),
            sway: rng.random_range(0.05..0.15),
            spin: rng.random_range(0.3..0.6) * if rng.random_bool(0.5) { 1.0 } else { -1.0 },
            moves: Moves::draw(object, rng),
            rest,
            depth: Default::default(),
            lean: Default::default(),
        }
    }

    /// Where a person stands, and faces, to begin `action` on an object resting at `rest`
    /// (its yaw `yaw`): the inverse of where each script places the object it starts from.
    pub fn stance(
        body: &Body,
        object: &ObjectTemplate,
        action: Action,
        rest: &RigidTransform,
        heading: f64,
    ) -> (Vec3, f64) {
        let yaw = yaw_of(&rest.rotation);
        let mut at = Vec3::new(rest.translation.x, 0.0, rest.translation.z);
        if action.placement().0 == Placement::Lying {
            // Where it stood before it was laid down.
            at -= forward(yaw) * lying_shift(object);
        }
        let half = object.half_extent.z;
        match action {
            Action::Lift
            | Action::Turn
            | Action::Hug
            | Action::Carry
            | Action::Handle
            | Action::Type
            | Action::LayDown
            | Action::Open
            | Action::Raise => (at - forward(yaw) * (TWO_HANDS_AHEAD + half), yaw),
            Action::Push => {
                let (gap, _) = push_stance(body, object, Vec3::zeros(), yaw);
                (at - forward(yaw) * gap, yaw)
            }
            Action::OneHand => (
                at - forward(yaw) * (ONE_HAND_AHEAD + half) + left(yaw) * 0.2,
                yaw,
            ),
            Action::Lean => (at - forward(yaw) * (LEAN_AHEAD + half), yaw),
            Action::Sit | Action::SitBriefly => {
                let facing = yaw - PI;
                (at - forward(facing) * SEAT_AHEAD, facing)
            }
            // A ball has no front: come at it from the side the person is already on.
            Action::Kick => {
                let ankle = Pose::standing(Vec3::new(0.0, 1.0, 0.0), heading).frames(body)
                    [super::motion::RIGHT_ANKLE]
                    .translation;
                let ankle = Vec3::new(ankle.x, 0.0, ankle.z);
                (
                    at - forward(heading) * (KICK_AHEAD + object.half_extent.z) - ankle,
                    heading,
                )
            }
            // Worn: wherever the person is.
            Action::BackWalk | Action::TakeOff => (Vec3::zeros(), heading),
            // Set down ahead and to the right, turned to face the person.
            Action::PutOn => {
                let facing = yaw - PI;
                (
                    at - forward(facing) * (ONE_HAND_AHEAD + half) + left(facing) * 0.2,
                    facing,
                )
            }
        }
    }

    /// Frame `u` (0 to 1) of `action`.
    pub fn frame(&self, action: Action, u: f64) -> Frame {
        match action {
            Action::Lift
            | Action::Turn
            | Action::Hug
            | Action::Type
            | Action::LayDown
            | Action::Raise => self.lift(u, action),
            Action::Open => self.open(u),
            Action::Carry | Action::Handle => self.carry(u, action),
            Action::Push => self.push_pull(u),
            Action::OneHand => self.one_hand(u),
            Action::BackWalk => self.on_back(u),
            Action::PutOn => self.wear(1.0 - u, true),
            Action::TakeOff => self.wear(u, false),
            Action::Sit => self.sit(u, 0.2),
            Action::SitBriefly => self.sit(u, 0.05),
            Action::Lean => self.lean(u),
            Action::Kick => self.kick(u),
        }
    }
}

/// How far ahead of the pelvis an object picked up with both hands rests (to its near side).
const TWO_HANDS_AHEAD: f64 = 0.25;
/// How far ahead of the pelvis a table to lean on stands (to its near side).
const LEAN_AHEAD: f64 = 0.45;
/// How far a push goes, and how far back the pull after it, in walk lengths.
const PUSH_THERE: f64 = 0.8;
const PULL_BACK: f64 = 0.4;
/// How far ahead of the pelvis a one-hand object rests (to its near side).
const ONE_HAND_AHEAD: f64 = 0.25;
/// How far ahead of where the person starts a seat stands.
const SEAT_AHEAD: f64 = 1.0;
/// How far ahead of the right ankle a ball rests (to its near side).
const KICK_AHEAD: f64 = 0.22;
/// The fraction of a walk with a backpack spent getting up to speed (and stopping), and the
/// fraction of the action spent walking before turning about.
const BACK_SPEED_UP: f64 = 0.12;
const BACK_WALKING: f64 = 0.75;
/// How far a worn backpack swings side to side and away from the back (radians).
const BACK_ROLL: f64 = 0.3;
const BACK_PITCH: f64 = 0.08;

/// How far ahead of the pelvis of a person standing at `start` facing `heading` a pushed
/// object's centre sits, and how deep to bend so that its near face is in easy reach: the
/// farthest gap that some bend reaches.
fn push_stance(body: &Body, object: &ObjectTemplate, start: Vec3, heading: f64) -> (f64, f64) {
    let grip = Grip::near_face(object);
    let stand = Pose::grounded(body, start, heading);
    let half = object.half_extent.z;
    for k in 0..=20 {
        let gap = half + 0.5 - 0.02 * k as f64;
        let placed = on_floor(object, start + forward(heading) * gap, heading);
        // Leave a margin for the gait's sway.
        if let Some(b) = bend_to_reach(body, &stand, &grip, &placed)
            && b < 0.95
        {
            return (gap, (b + 0.05).min(1.0));
        }
    }
    (half + 0.1, 1.0)
}

/// The heading (about y) of an object turned by `r` about the vertical, perhaps after it was
/// tipped about its x axis: the angle that turns +x to `r`'s x axis.
pub fn yaw_of(r: &Mat3) -> f64 {
    (-r[(2, 0)]).atan2(r[(0, 0)])
}

/// How far the centre of an object laid on its back lies beyond where it stood (it falls away
/// from the person, its top ahead).
fn lying_shift(t: &ObjectTemplate) -> f64 {
    (t.half_extent.y - t.half_extent.z).max(0.0)
}

/// `upright` (standing on the floor) laid on its back: tipped a quarter turn about its x axis,
/// top away from the person, its back face on the floor.
fn laid_down(t: &ObjectTemplate, upright: &RigidTransform) -> RigidTransform {
    let yaw = yaw_of(&upright.rotation);
    let rotation = rot_y(yaw) * rot_x(PI / 2.0);
    // Height of the centre: the back face's distance from it.
    let height = t.box_centre.z + t.half_extent.z;
    let xz = upright.translation + forward(yaw) * lying_shift(t);
    RigidTransform::new(rotation, Vec3::new(xz.x, height, xz.z))
}

/// The object lying at `lying` stood upright again where it lay.
fn stood_up(t: &ObjectTemplate, lying: &RigidTransform) -> RigidTransform {
    let yaw = yaw_of(&lying.rotation);
    let xz = lying.translation - forward(yaw) * lying_shift(t);
    on_floor(t, Vec3::new(xz.x, 0.0, xz.z), yaw)
}

impl Script<'_> {
    fn standing(&self, xz: Vec3, heading: f64) -> Pose {
        Pose::grounded(self.body, xz, heading)
    }

    /// The object on the floor `gap` in front of a person at `xz` facing `heading` (its near
    /// side), turned the person's way.
    fn floor_pose(&self, xz: Vec3, heading: f64, gap: f64) -> RigidTransform {
        on_floor(
            self.object,
            xz + forward(heading) * (gap + self.object.half_extent.z),
            heading,
        )
    }

    /// The pose of an object held by `grip` in front of the chest (closer when hugged): its
    /// near side a hand's breadth from the body, as low below the shoulders as the arms allow,
    /// turned by `base` and moved from there by `moves`, or by as much of them as keeps both
    /// hands within reach.
    fn held_pose(
        &self,
        pose: &Pose,
        heading: f64,
        grip: &Grip,
        hug: bool,
        base: Offset,
        moves: Offset,
    ) -> RigidTransform {
        let frames = pose.frames(self.body);
        let mid = shoulder_mid(&frames);
        let t = self.object;
        let out = t.half_extent.z + if hug { 0.1 } else { 0.2 };
        let reach = 0.9 * (self.body.arm.0 + self.body.arm.1);
        let place = |f: f64| {
            let o = base.lerp(base.plus(moves), f);
            // Tilted about the object's x axis: the line between the hands of a side grip.
            let rotation = rot_y(heading + o.spin) * rot_x(o.tilt);
            let lateral = SIDES
                .iter()
                .enumerate()
                .map(|(k, s)| {
                    let g = rotation * (grip.points[k] - t.box_centre);
                    (mid + g - frames[s.shoulder()].translation)
                        .dot(&left(heading))
                        .abs()
                })
                .fold(0.0, f64::max);
            let drop = (reach * reach - lateral * lateral - out * out)
                .max(0.0)
                .sqrt()
                .min(0.35);
            let centre =
                mid + forward(heading) * out - Vec3::y() * (drop - o.up) + left(heading) * o.side;
            RigidTransform::new(rotation, centre - rotation * t.box_centre)
        };
        // Less of the moves the farther they would take a hand out of reach (none beyond
        // 10 cm): a share that changes smoothly with the pose, so that the object does not
        // jump; `reachable` brings in what is still out of reach.
        let limit = 0.95 * (self.body.arm.0 + self.body.arm.1);
        let moved = place(1.0);
        let excess = SIDES
            .iter()
            .enumerate()
            .map(|(k, s)| (moved.apply(&grip.points[k]) - frames[s.shoulder()].translation).norm())
            .fold(0.0, f64::max)
            - limit;
        let share = 1.0 - smooth(excess / 0.1);
        reachable(pose, self.body, grip, place(share), heading)
    }

    /// A held object on its way between rest (`lifted` 0) and held (1): its offset from the
    /// shoulders is interpolated, and the set of offsets both hands reach is convex, so every
    /// step between two reachable ends is reachable too. `grasped` is the pose that took it
    /// from rest.
    fn lifting(
        &self,
        pose: &Pose,
        grasped: &Pose,
        rest: &RigidTransform,
        held: &RigidTransform,
        lifted: f64,
    ) -> RigidTransform {
        let now = shoulder_mid(&pose.frames(self.body));
        let then = shoulder_mid(&grasped.frames(self.body));
        let from = rest.translation - then;
        let to = held.translation - now;
        RigidTransform::new(
            rotation::slerp(&rest.rotation, &held.rotation, lifted),
            now + from + (to - from) * lifted,
        )
    }

    /// The pose that reaches an object at rest: `stand` bent by `depth`.
    fn bent(&self, stand: &Pose, depth: f64) -> Pose {
        let mut p = stand.clone();
        p.bend(depth);
        p.ground(self.body);
        p
    }

    /// The frame of a two-hand interaction: hands on `grip` while `held`, else blended by
    /// `ramp` between relaxed and reaching (0 leaves the arms relaxed).
    #[allow(clippy::too_many_arguments)]
    fn hands_frame(
        &self,
        mut pose: Pose,
        heading: f64,
        grip: &Grip,
        object: RigidTransform,
        held: bool,
        ramp: f64,
        contact: Contact,
    ) -> Frame {
        let reach = if held { 1.0 } else { ramp };
        if reach > 0.0 {
            hands_on(&mut pose, self.body, heading, grip, &object, reach);
        }
        Frame::new(pose, object, held, contact)
    }

    /// Lift from the floor, move it about in the hands, put it back down where it was: held
    /// in front (a lift), turned about the vertical on the way (a turn), hugged, typed on
    /// (moved little, shaken by the keystrokes), or tipped onto its back or up from it.
    fn lift(&self, u: f64, action: Action) -> Frame {
        let grip = Grip::sides(self.object);
        let stand = self.standing(self.start, self.heading);
        let floor = self.rest;
        let hug = action == Action::Hug;
        let spin = if action == Action::Turn {
            self.spin
        } else {
            0.0
        };
        // How far it is tipped when picked up and when put down.
        let tipped = match action {
            Action::LayDown => (0.0, PI / 2.0),
            Action::Raise => (PI / 2.0, 0.0),
            _ => (0.0, 0.0),
        };
        let placed = match action {
            Action::LayDown => laid_down(self.object, &floor),
            Action::Raise => stood_up(self.object, &floor),
            _ => RigidTransform::new(rot_y(spin) * floor.rotation, floor.translation),
        };
        let depth_pick = *self.depth[0]
            .get_or_init(|| bend_to_reach(self.body, &stand, &grip, &floor).unwrap_or(1.0));
        let depth_place = *self.depth[1]
            .get_or_init(|| bend_to_reach(self.body, &stand, &grip, &placed).unwrap_or(1.0));
        // Reach down, lift (a second or so), move it about, lower, stand up.
        let down = depth_pick * (phase(u, 0.02, 0.12) - phase(u, 0.12, 0.25))
            + depth_place * (phase(u, 0.75, 0.88) - phase(u, 0.88, 0.98));
        let pose = self.bent(&stand, down);
        let held = (0.12..0.88).contains(&u);
        let lifted = phase(u, 0.12, 0.25) * (1.0 - phase(u, 0.75, 0.88));
        let handling = (u - 0.25) / 0.5;
        let scale = match action {
            Action::Hug => 0.4,
            Action::Type => 0.2,
            _ => 1.0,
        };
        let mut moves = self.moves.at(handling, scale);
        if action == Action::Type {
            // Keystrokes, a few a second.
            moves.up += 0.004 * (u * 250.0).sin() * phase(u, 0.25, 0.3);
        }
        let base = Offset {
            spin: spin * smooth(handling),
            tilt: tipped.0 + (tipped.1 - tipped.0) * smooth(handling),
            ..Offset::default()
        };
        let second_half = u >= 0.75;
        let (rest, depth) = if second_half {
            (placed, depth_place)
        } else {
            (floor, depth_pick)
        };
        let object = if held {
            let carried = self.held_pose(&pose, self.heading, &grip, hug, base, moves);
            let moving = self.lifting(&pose, &self.bent(&stand, depth), &rest, &carried, lifted);
            fit_in_reach(&pose, self.body, &grip, moving, false)
        } else {
            rest
        };
        self.hands_frame(
            pose,
            self.heading,
            &grip,
            object,
            held,
            phase(u, 0.02, 0.12).min(1.0 - phase(u, 0.88, 0.98)),
            Contact::BothHands,
        )
    }

    /// The turn and length of `action`'s walk (zero for an action that does not walk): a
    /// carry goes farther than an ordinary walk, and a walk with a backpack turns more.
    fn walk_path(&self, action: Action) -> (f64, f64) {
        match action {
            Action::Carry => (2.0 * self.turn, 2.5 * self.distance),
            Action::Handle => (self.turn, 1.5 * self.distance),
            // Round in tight circles, as in a small capture space.
            Action::BackWalk => (
                self.turn.signum() * (4.0 + 3.0 * self.turn.abs()),
                2.5 * self.distance,
            ),
            _ => (0.0, 0.0),
        }
    }

    /// How far a walk with a backpack turns about at its end: half a turn, give or take,
    /// away from the way the walk bent.
    fn about(&self) -> f64 {
        -self.turn.signum() * (PI - 0.5 + self.turn.abs() * 0.6)
    }

    /// How far `action` moves the person over the floor, start to end.
    pub fn travel(&self, action: Action) -> Vec3 {
        match action {
            Action::Carry | Action::Handle | Action::BackWalk => {
                let (turn, distance) = self.walk_path(action);
                path_offset(self.heading, turn, distance, 1.0)
            }
            Action::Push => forward(self.heading) * ((PUSH_THERE - PULL_BACK) * self.distance),
            _ => Vec3::zeros(),
        }
    }

    /// Pick up, walk a curved path carrying it, put it down: a carry walks most of the time,
    /// a handling looks the object over before and after a shorter walk. Along the way it is
    /// turned in the hands.
    fn carry(&self, u: f64, action: Action) -> Frame {
        let grip = Grip::sides(self.object);
        let walking = if action == Action::Carry {
            (0.17, 0.83)
        } else {
            (0.4, 0.6)
        };
        let (turn, distance) = self.walk_path(action);
        // Reach, lift, look it over, walk with it, look it over, lower, stand up.
        let walk = phase(u, walking.0, walking.1);
        let heading = self.heading + turn * walk;
        let travelled = distance * walk;
        let xz = self.start + path_offset(self.heading, turn, distance, walk);
        let end_xz = self.start + path_offset(self.heading, turn, distance, 1.0);
        let pick = self.rest;
        let place = RigidTransform::new(
            rot_y(turn) * pick.rotation,
            self.floor_pose(end_xz, self.heading + turn, TWO_HANDS_AHEAD)
                .translation,
        );
        let stand_pick = self.standing(self.start, self.heading);
        let stand_place = self.standing(end_xz, self.heading + turn);
        let depth_pick = *self.depth[0]
            .get_or_init(|| bend_to_reach(self.body, &stand_pick, &grip, &pick).unwrap_or(1.0));
        let depth_place = *self.depth[1]
            .get_or_init(|| bend_to_reach(self.body, &stand_place, &grip, &place).unwrap_or(1.0));
        let down_pick = phase(u, 0.0, 0.08) - phase(u, 0.08, 0.17);
        let down_place = phase(u, 0.83, 0.92) - phase(u, 0.92, 1.0);
        let mut pose = self.standing(xz, heading);
        pose.walk(travelled / 0.7 * PI, (walk * (1.0 - walk) * 4.0).min(1.0));
        pose.bend(depth_pick * down_pick + depth_place * down_place);
        pose.ground(self.body);
        let held = (0.08..0.92).contains(&u);
        let lifted = phase(u, 0.08, 0.17) * (1.0 - phase(u, 0.83, 0.92));
        let first_half = u < 0.5;
        let rest = if first_half { pick } else { place };
        let object = if held {
            // Moved about less while walking than while standing.
            let stride = (walk * (1.0 - walk) * 4.0).min(1.0);
            // Twice through the moves: a handling holds the object longer than a lift.
            let through = ((u - 0.17) / 0.66).clamp(0.0, 1.0) * 2.0;
            let moves = self.moves.at(through.fract(), 1.0 - 0.6 * stride);
            let base = Offset {
                spin: self.spin * (PI * walk).sin(),
                ..Offset::default()
            };
            let carried = self.held_pose(&pose, heading, &grip, false, base, moves);
            let grasped = if first_half {
                self.bent(&stand_pick, depth_pick)
            } else {
                self.bent(&stand_place, depth_place)
            };
            let moving = self.lifting(&pose, &grasped, &rest, &carried, lifted);
            fit_in_reach(&pose, self.body, &grip, moving, false)
        } else {
            rest
        };
        self.hands_frame(
            pose,
            heading,
            &grip,
            object,
            held,
            phase(u, 0.0, 0.08).min(1.0 - phase(u, 0.92, 1.0)),
            Contact::BothHands,
        )
    }

    /// Push the object along the floor, then pull it back part of the way, bent over it as
    /// far as its height needs.
    fn push_pull(&self, u: f64) -> Frame {
        let grip = Grip::near_face(self.object);
        let lean = *self
            .lean
            .get_or_init(|| push_stance(self.body, self.object, self.start, self.heading).1);
        let there = phase(u, 0.15, 0.5) * self.distance * PUSH_THERE;
        let back = phase(u, 0.55, 0.85) * self.distance * PULL_BACK;
        let shift = forward(self.heading) * (there - back);
        let mut pose = self.standing(self.start + shift, self.heading);
        let stride = (there + back) / 0.6 * PI;
        let moving = (phase(u, 0.15, 0.2) - phase(u, 0.45, 0.5) + phase(u, 0.55, 0.6)
            - phase(u, 0.8, 0.85))
        .max(0.0);
        pose.walk(stride, 0.4 * moving);
        pose.bend(lean * (phase(u, 0.02, 0.15) - phase(u, 0.85, 0.98)));
        pose.ground(self.body);
        // The object keeps its distance in front of the pelvis: it slides with the person.
        let object = RigidTransform::new(self.rest.rotation, self.rest.translation + shift);
        let held = (0.15..0.85).contains(&u);
        let object = if held {
            fit_in_reach(&pose, self.body, &grip, object, true)
        } else {
            object
        };
        self.hands_frame(
            pose,
            self.heading,
            &grip,
            object,
            held,
            phase(u, 0.02, 0.15).min(1.0 - phase(u, 0.85, 0.98)),
            Contact::BothHands,
        )
    }

    /// Pick it up with the right hand, move it about, put it back.
    fn one_hand(&self, u: f64) -> Frame {
        let side = Side::Right;
        let grip = Grip::top(self.object, 0.0);
        let floor = self.rest;
        let stand = self.standing(self.start, self.heading);
        let (grasp_point, grasp_rot) = grip.targets(&floor)[1];
        let depth =
            *self.depth[0].get_or_init(|| bend_for_hand(self.body, &stand, side, &grasp_point));
        let down = phase(u, 0.03, 0.15) - phase(u, 0.15, 0.3) + phase(u, 0.75, 0.87)
            - phase(u, 0.87, 0.97);
        let mut pose = stand;
        pose.bend(depth * down);
        pose.ground(self.body);
        let held = (0.15..0.87).contains(&u);
        let frames = pose.frames(self.body);
        let shoulder = frames[side.shoulder()].translation;
        // The wrist's path: reach down, lift to a hold point, circle, return, let go.
        let hold = shoulder + forward(self.heading) * 0.35 - Vec3::y() * 0.3;
        let angle = 2.0 * TAU * phase(u, 0.3, 0.75);
        let circle = (left(self.heading) * angle.sin() + Vec3::y() * (1.0 - angle.cos()))
            * (1.5 * self.sway);
        let up = phase(u, 0.15, 0.3) * (1.0 - phase(u, 0.75, 0.87));
        let relaxed = relaxed_wrists(&pose, self.body)[1];
        let reach = if held {
            1.0
        } else {
            phase(u, 0.03, 0.15).min(1.0 - phase(u, 0.87, 0.97))
        };
        let target = if held {
            grasp_point + (hold + circle - grasp_point) * up
        } else {
            relaxed + (grasp_point - relaxed) * reach
        };
        let hand = if held {
            rot_y(0.6 * angle.sin()) * grasp_rot
        } else {
            rotation::slerp(&frames[side.wrist()].rotation, &grasp_rot, reach)
        };
        if reach > 0.0 {
            pose.reach(
                self.body,
                side,
                &target,
                &hand,
                &elbow_pole(self.heading, side),
            );
        }
        let object = if held {
            // Rigid with the wrist: the grasp made at the floor pose, carried along.
            let wrist = pose.frames(self.body)[side.wrist()];
            let grasp = RigidTransform::new(grasp_rot, grasp_point);
            wrist.compose(&grasp.inverse().compose(&floor))
        } else {
            floor
        };
        Frame::new(pose, object, held, Contact::RightHand)
    }

    /// Walk with the object on the back at a steady pace along a curved path, then turn
    /// about on the spot, as people do at the end of a room; the backpack swings on its
    /// straps with the gait: side to side once a stride, away from the back and down again
    /// with each step.
    fn on_back(&self, u: f64) -> Frame {
        let w = u / BACK_WALKING;
        let walk = cruise(w.min(1.0), 1.0, BACK_SPEED_UP);
        let pace = (w.min(1.0 - w) / BACK_SPEED_UP).clamp(0.0, 1.0);
        let (turn, distance) = self.walk_path(Action::BackWalk);
        let about = phase(u, BACK_WALKING, 1.0) * self.about();
        let heading = self.heading + turn * walk + about;
        let xz = self.start + path_offset(self.heading, turn, distance, walk);
        let stride = distance * walk / 0.7 * PI;
        let mut pose = self.standing(xz, heading);
        // Small steps while turning about.
        let turning = 0.3 * (PI * phase(u, BACK_WALKING, 1.0)).sin();
        pose.walk(stride + 0.3 * about.abs() * PI, pace.max(turning));
        pose.ground(self.body);
        let sway = pace * (BACK_ROLL * stride.sin());
        let lift = pace * BACK_PITCH * 0.5 * (1.0 - (2.0 * stride).cos());
        let object = self.worn(&pose, sway, lift);
        Frame {
            pose,
            object,
            contact: Contact::Back,
        }
    }

    /// The backpack worn by a person in `pose`: fixed to the chest frame behind the back, its
    /// front (the pocket, the template's +z) facing backwards as BEHAVE's worn backpack does,
    /// but for a swing about the straps' top, `sway` to the side and `lift` away from the back.
    fn worn(&self, pose: &Pose, sway: f64, lift: f64) -> RigidTransform {
        let rest = self.standing(Vec3::zeros(), 0.0);
        let chest_rest = rest.frames(self.body)[CHEST];
        let t = self.object;
        let facing_back = rot_y(PI);
        let behind = RigidTransform::new(
            facing_back,
            chest_rest.translation
                - Vec3::z() * (0.14 + t.half_extent.z)
                - Vec3::y() * 0.12
                - facing_back * t.box_centre,
        );
        let worn = chest_rest.inverse().compose(&behind);
        let straps = worn.apply(&(t.box_centre + Vec3::y() * t.half_extent.y));
        let swing = RigidTransform::new(
            chest_rest.rotation.transpose() * rot_z(sway) * rot_x(-lift) * chest_rest.rotation,
            Vec3::zeros(),
        );
        let about_straps = RigidTransform::new(Mat3::identity(), straps)
            .compose(&swing)
            .compose(&RigidTransform::new(Mat3::identity(), -straps));
        pose.frames(self.body)[CHEST].compose(&about_straps.compose(&worn))
    }

    /// Take the backpack off (`s` from 0, worn, to 1, on the floor) with the right hand: reach
    /// over the shoulder to its top, swing it round the right side to the front, turning it
    /// with the swing, bend and set it down ahead and to the right, let go and stand up.
    /// Put on is the same backwards, from where it rests.
    fn wear(&self, s: f64, on: bool) -> Frame {
        let side = Side::Right;
        let (fwd, side_way) = (forward(self.heading), -left(self.heading));
        let floor = if on {
            self.rest
        } else {
            // Its front facing away, as the swing round the body turned it.
            on_floor(
                self.object,
                self.start + fwd * (ONE_HAND_AHEAD + self.object.half_extent.z) + side_way * 0.2,
                self.heading,
            )
        };
        let stand = self.standing(self.start, self.heading);
        // The wrist on the top handle, in the backpack's frame.
        let grip = Grip::top(self.object, 0.0);
        let handle = RigidTransform::new(grip.rotations[1], grip.points[1]);
        let worn = self.worn(&stand, 0.0, 0.0);
        let on_back = worn.compose(&handle);
        let on_floor = floor.compose(&handle);
        let depth = *self.depth[0]
            .get_or_init(|| bend_for_hand(self.body, &stand, side, &on_floor.translation));
        let mut pose = stand.clone();
        pose.bend(depth * (phase(s, 0.5, 0.8) - phase(s, 0.9, 1.0)));
        pose.ground(self.body);
        let frames = pose.frames(self.body);
        let relaxed = frames[side.wrist()];
        let centre = Vec3::new(
            frames[PELVIS].translation.x,
            0.0,
            frames[PELVIS].translation.z,
        );
        // Around the body: from behind (bearing -pi from the front, towards the left) through
        // the right side (-pi/2) to the front right, a little farther out on the way.
        let polar = |p: Vec3| {
            let d = p - centre;
            let bearing = d.dot(&left(self.heading)).atan2(d.dot(&fwd));
            (Vec3::new(d.x, 0.0, d.z).norm(), bearing, p.y)
        };
        let hold = frames[side.shoulder()].translation + fwd * 0.35 - Vec3::y() * 0.35;
        let (r0, b0, y0) = polar(on_back.translation);
        let (r1, b1, y1) = polar(hold);
        let b0 = if b0 > 0.0 { b0 - TAU } else { b0 };
        let sweep = phase(s, 0.15, 0.5);
        let bearing = b0 + (b1 - b0) * sweep;
        let radius = r0 + (r1 - r0) * sweep + 0.15 * (PI * sweep).sin();
        let swung = centre
            + forward(self.heading + bearing) * radius
            + Vec3::y() * (y0 + (y1 - y0) * sweep);
        let turned = rot_y(bearing - b0) * on_back.rotation;
        let lowered = phase(s, 0.5, 0.9);
        let (target, hand) = if s < 0.15 {
            // Up the right side and over the shoulder, not through the body.
            let r = phase(s, 0.0, 0.15);
            let p = relaxed.translation
                + (on_back.translation - relaxed.translation) * r
                + side_way * (0.25 * (PI * r).sin());
            (p, rotation::slerp(&relaxed.rotation, &on_back.rotation, r))
        } else if s < 0.9 {
            (
                swung + (on_floor.translation - swung) * lowered,
                rotation::slerp(&turned, &on_floor.rotation, lowered),
            )
        } else {
            let r = phase(s, 0.9, 1.0);
            (
                on_floor.translation + (relaxed.translation - on_floor.translation) * r,
                rotation::slerp(&on_floor.rotation, &relaxed.rotation, r),
            )
        };
        pose.reach(
            self.body,
            side,
            &target,
            &hand,
            &elbow_pole(self.heading, side),
        );
        let (object, contact) = if s < 0.15 {
            (self.worn(&pose, 0.0, 0.0), Contact::Back)
        } else if s < 0.9 {
            // Rigid with the wrist.
            let wrist = pose.frames(self.body)[side.wrist()];
            (wrist.compose(&handle.inverse()), Contact::RightHand)
        } else {
            (floor, Contact::None)
        };
        Frame {
            pose,
            object,
            contact,
        }
    }

    /// Walk to a seat, turn, sit down, stay for a fraction `stay` of the time, get up and
    /// walk away.
    fn sit(&self, u: f64, stay: f64) -> Frame {
        let seat_yaw = self.heading + PI;
        let seat_xz = self.start + forward(self.heading) * SEAT_AHEAD;
        let object = self.rest;
        let seat_top = self.object.top() + self.object.bottom();
        let approach = phase(u, 0.0, 0.15);
        let turn = phase(u, 0.15, 0.35);
        let down = phase(u, 0.35, 0.5) - phase(u, 0.5 + stay, 0.65 + stay);
        let away = phase(u, 0.85, 1.0);
        let heading = self.heading + PI * turn;
        let before = seat_xz - forward(self.heading) * 0.45;
        let mut xz =
            self.start + (before - self.start) * approach + forward(seat_yaw) * (0.5 * away);
        // Settle back over the seat while sitting down.
        xz += forward(self.heading) * (0.3 * down);
        let mut pose = self.standing(xz, heading);
        pose.walk(
            (approach * (SEAT_AHEAD - 0.45) + away * 0.5) / 0.7 * PI,
            ((approach * (1.0 - approach)) + away * (1.0 - away)) * 4.0,
        );
        pose.sit(down);
        pose.ground(self.body);
        // Never below the seat: the pelvis comes to rest on it (a bound that holds all along,
        // so that it never jumps).
        pose.pelvis.y = pose.pelvis.y.max(seat_top + 0.08);
        Frame {
            pose,
            object,
            contact: if down > 0.9 {
                Contact::Seat
            } else {
                Contact::None
            },
        }
    }

    /// Walk to a table, lean on it with both hands, step back.
    fn lean(&self, u: f64) -> Frame {
        let table = self.rest;
        let grip = Grip::top(self.object, 0.5);
        let lean = phase(u, 0.15, 0.3) - phase(u, 0.7, 0.85);
        let mut pose = self.standing(self.start, self.heading);
        pose.bend(0.35 * lean);
        pose.ground(self.body);
        let held = (0.3..0.7).contains(&u);
        self.hands_frame(
            pose,
            self.heading,
            &grip,
            table,
            held,
            phase(u, 0.15, 0.3).min(1.0 - phase(u, 0.7, 0.85)),
            Contact::Lean,
        )
    }

    /// Bend over the object lying on its back, both hands on its lid (the face now on top),
    /// working it open and shut: the object stays where it lies.
    fn open(&self, u: f64) -> Frame {
        let lid = Grip::near_face(self.object);
        let stand = self.standing(self.start, self.heading);
        let depth = *self.depth[0]
            .get_or_init(|| bend_to_reach(self.body, &stand, &lid, &self.rest).unwrap_or(1.0));
        let pose = self.bent(
            &stand,
            depth * (phase(u, 0.05, 0.25) - phase(u, 0.75, 0.95)),
        );
        self.hands_frame(
            pose,
            self.heading,
            &lid,
            self.rest,
            (0.25..0.75).contains(&u),
            phase(u, 0.05, 0.25).min(1.0 - phase(u, 0.75, 0.95)),
            Contact::Lean,
        )
    }

    /// Push a ball along the floor with the right foot: swing the foot back, bring it to the
    /// ball, roll the ball forward with it (the ankle moving level, the foot flat, the body
    /// following), step back beside the standing foot.
    fn kick(&self, u: f64) -> Frame {
        let side = Side::Right;
        let (fwd, up) = (forward(self.heading), Vec3::y());
        let roll = self.distance * 0.25;
        let pushing = phase(u, 0.45, 0.6);
        let base = self.start + fwd * (roll * pushing);
        let pose0 = self.standing(base, self.heading);
        let ankle0 = pose0.frames(self.body)[super::motion::RIGHT_ANKLE];
        // The ball rests just ahead of the right foot; the ankle meets it 10 cm ahead of its
        // stance, 2 cm up, and keeps that place relative to the body while pushing.
        let ball_rest = self.rest;
        let contact = ankle0.translation + fwd * 0.1 + up * 0.02;
        let back = ankle0.translation - fwd * 0.2 + up * 0.12;
        let swing_back = phase(u, 0.2, 0.3);
        let to_ball = phase(u, 0.3, 0.45);
        let home = phase(u, 0.6, 0.75);
        let target = if u < 0.3 {
            ankle0.translation + (back - ankle0.translation) * swing_back
        } else if u < 0.45 {
            back + (contact - back) * to_ball
        } else if u < 0.6 {
            contact
        } else {
            contact + (ankle0.translation - contact) * home + up * (0.24 * home * (1.0 - home))
        };
        let mut pose = pose0.clone();
        if (0.2..0.75).contains(&u) {
            pose.step_to(self.body, side, &target, &ankle0.rotation, &fwd);
        }
        let held = (0.45..0.6).contains(&u);
        let object = if held {
            // Rigid with the ankle frame: the ball goes where the foot goes.
            let rest0 = self.standing(self.start, self.heading).frames(self.body)
                [super::motion::RIGHT_ANKLE];
            let start_contact =
                RigidTransform::new(rest0.rotation, rest0.translation + fwd * 0.1 + up * 0.02);
            let ankle = pose.frames(self.body)[super::motion::RIGHT_ANKLE];
            ankle.compose(&start_contact.inverse().compose(&ball_rest))
        } else if u < 0.45 {
            ball_rest
        } else {
            RigidTransform::new(ball_rest.rotation, ball_rest.translation + fwd * roll)
        };
        Frame::new(pose, object, held, Contact::RightFoot)
    }
}

/// Where a walk of `distance` metres that turns by `turn` radians ends up after fraction `s`.
pub(super) fn path_offset(heading: f64, turn: f64, distance: f64, s: f64) -> Vec3 {
    // Midpoint rule over 32 steps: exact enough for a smooth curve.
    let steps = 32;
    (0..steps)
        .map(|k| {
            let f = (k as f64 + 0.5) / steps as f64 * s;
            forward(heading + turn * f) * (distance * s / steps as f64)
        })
        .sum()
}
