//! Where the object is relative to the body, and what moves it.
//!
//! An object at rest stays where it is; a held one moves rigidly with the hand (or both
//! hands) holding it; a worn one with the chest. Every frame gets an [`Anchor`]: the motion
//! model that explains the object's step from the frame before best, computed from the poses
//! alone, so any dataset has them (BEHAVE's contact labels are not needed). A network that
//! picks the anchor and lets the body carry the object cannot drift while the object rests, and
//! drifts only with the hand while it is held.
//!
//! The network also reads where the object is in each anchor's frame ([`anchor_inputs`]):
//! with frame-to-frame offsets alone a drifted object looks exactly like a correct one.

use h2oca_body::skeleton::SMPL_PARENTS;
use h2oca_geometry::{Mat3, RigidTransform, Vec3, rotation};
use serde::{Deserialize, Serialize};

use crate::view::JOINTS;

/// The body frames objects move with: the left wrist, the right wrist and the chest
/// (SMPL's joints 20, 21 and 9).
pub const ANCHOR_JOINTS: [usize; 3] = [20, 21, 9];
/// Values per frame of [`anchor_inputs`]: the object's centre in each anchor joint's frame.
pub const ANCHOR_INPUTS: usize = 3 * ANCHOR_JOINTS.len();
/// How many [`Anchor`]s there are.
pub const ANCHORS: usize = 6;

/// What moves the object from one frame to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[repr(u8)]
pub enum Anchor {
    /// Nothing: it rests.
    #[default]
    Still = 0,
    /// Rigid with the left wrist.
    LeftHand = 1,
    /// Rigid with the right wrist.
    RightHand = 2,
    /// Rigid with both wrists (their two motions averaged, about the point between them).
    BothHands = 3,
    /// Rigid with the chest (worn on the back).
    Chest = 4,
    /// None of the body's frames: the network's own offsets (a kicked or thrown object).
    Free = 5,
}

impl Anchor {
    pub const ALL: [Anchor; ANCHORS] = [
        Self::Still,
        Self::LeftHand,
        Self::RightHand,
        Self::BothHands,
        Self::Chest,
        Self::Free,
    ];

    /// The anchor numbered `k` (as [`Anchor::index`]); `Free` beyond the last.
    pub fn from_index(k: usize) -> Self {
        Self::ALL.get(k).copied().unwrap_or(Self::Free)
    }

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Still => "still",
            Self::LeftHand => "left hand",
            Self::RightHand => "right hand",
            Self::BothHands => "both hands",
            Self::Chest => "chest",
            Self::Free => "free",
        }
    }
}

/// The pelvis's rotation in a frame's pose (its root triple).
pub fn root_rotation(pose: &[f64; 72]) -> Mat3 {
    rotation::exp(&Vec3::new(pose[0], pose[1], pose[2]))
}

/// The anchor joints' frames (world or camera, as the pose's root and the joints are): each
/// joint's global rotation, by composing SMPL's local rotations down the kinematic tree, and
/// its position.
pub fn body_frames(pose: &[f64; 72], joints: &[Vec3; JOINTS]) -> [RigidTransform; 3] {
    let mut global = [Mat3::identity(); JOINTS];
    for j in 0..JOINTS {
        let local = rotation::exp(&Vec3::new(pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]));
        global[j] = match SMPL_PARENTS[j] {
            Some(p) => global[p] * local,
            None => local,
        };
    }
    ANCHOR_JOINTS.map(|j| RigidTransform::new(global[j], joints[j]))
}

/// Each of `frames` (consecutive frames' body frames) averaged with those within `radius`
/// frames of it that `frames` holds: rotations by their mean in the tangent space at the
/// frame's own, positions by their mean. Centred, so a steady motion is not delayed; a fit's
/// frame-to-frame jitter, which a carried object would otherwise copy, is averaged down.
pub fn smoothed(frames: &[[RigidTransform; 3]], radius: usize) -> Vec<[RigidTransform; 3]> {
    (0..frames.len())
        .map(|t| {
            let from = t.saturating_sub(radius);
            mean(&frames[from..(t + radius + 1).min(frames.len())], t - from)
        })
        .collect()
}

/// The mean of `frames` (a non-empty run of body frames): rotations by their mean in the
/// tangent space at `frames[about]`'s, positions by their mean.
pub fn mean(frames: &[[RigidTransform; 3]], about: usize) -> [RigidTransform; 3] {
    let n = frames.len() as f64;
    std::array::from_fn(|k| {
        let centre = &frames[about][k];
        let turn: Vec3 = frames
            .iter()
            .map(|f| rotation::log(&(centre.rotation.transpose() * f[k].rotation)))
            .sum();
        let position: Vec3 = frames.iter().map(|f| f[k].translation).sum();
        RigidTransform::new(centre.rotation * rotation::exp(&(turn / n)), position / n)
    })
}

/// The object's pose after one step of `anchor`'s motion, from `object` in the frame whose
/// body frames were `before` to the frame whose are `now`. `Free` is left where it is (its
/// motion is the network's to give).
pub fn follow(
    anchor: Anchor,
    before: &[RigidTransform; 3],
    now: &[RigidTransform; 3],
    object: &RigidTransform,
) -> RigidTransform {
    let carried = |k: usize| now[k].compose(&before[k].inverse()).compose(object);
    match anchor {
        Anchor::Still | Anchor::Free => *object,
        Anchor::LeftHand => carried(0),
        Anchor::RightHand => carried(1),
        Anchor::Chest => carried(2),
        Anchor::BothHands => {
            // Both wrists' turns, halfway between, about the point between the wrists: an
            // object held in both hands has its centre near that point, so the fits' jitter of
            // the wrists' rotations moves it little.
            let turn = |k: usize| now[k].rotation * before[k].rotation.transpose();
            let (l, r) = (turn(0), turn(1));
            let half = rotation::exp(&(rotation::log(&(r * l.transpose())) * 0.5)) * l;
            let mid = |f: &[RigidTransform; 3]| (f[0].translation + f[1].translation) * 0.5;
            RigidTransform::new(
                half * object.rotation,
                mid(now) + half * (object.translation - mid(before)),
            )
        }
    }
}

/// Frames each side of a frame that its label reads: BEHAVE's fits (and the built-in
/// dataset's) jitter by millimetres and degrees from frame to frame, the hands by more than the
/// object moves in one frame, so one step alone cannot tell what carries the object.
pub const LABEL_SPAN: usize = 5;
/// A span whose centre moves less than this on average counts as at rest.
const STILL_M: f64 = 2e-3;
/// Anchors within this share of the best error (plus [`NOISE_M`]) explain the span as well
/// as it does: the first of them in [`PREFERENCE`] is taken, so that the fits' jitter does
/// not flip the label between frames that all carry the object alike.
const TIE: f64 = 0.25;
const NOISE_M: f64 = 2e-3;
/// The order ties are broken in: at rest, then both hands, one hand, the chest.
const PREFERENCE: [Anchor; 5] = [
    Anchor::Still,
    Anchor::BothHands,
    Anchor::RightHand,
    Anchor::LeftHand,
    Anchor::Chest,
];
/// A span that no body frame explains within this, nor within 80 % of its own motion, is free.
const FREE_M: f64 = 5e-2;

/// The mean distance between the object's centre in `span` and where `anchor` would have
/// carried it from the span's first frame.
fn span_error(
    anchor: Anchor,
    frames: &[[RigidTransform; 3]],
    objects: &[RigidTransform],
    span: std::ops::Range<usize>,
) -> f64 {
    let first = span.start;
    let n = span.len().max(1) as f64;
    span.map(|s| {
        // Rigid motions compose: one step from the first frame straight to `s`.
        let carried = follow(anchor, &frames[first], &frames[s], &objects[first]);
        (carried.translation - objects[s].translation).norm()
    })
    .sum::<f64>()
        / n
}

/// What moved the object to each frame of one gap-free run (`frames` and `objects` its body
/// frames and object poses; the first frame is `Still`, having no frame before it): the anchor
/// that carries the object best through the frames around it.
pub fn labels(frames: &[[RigidTransform; 3]], objects: &[RigidTransform]) -> Vec<Anchor> {
    let n = objects.len();
    (0..n)
        .map(|t| {
            if t == 0 {
                return Anchor::Still;
            }
            let span = t.saturating_sub(LABEL_SPAN + 1)..(t + LABEL_SPAN + 1).min(n);
            let error = |a: Anchor| span_error(a, frames, objects, span.clone());
            let errors = PREFERENCE.map(error);
            let still = errors[0];
            if still < STILL_M {
                return Anchor::Still;
            }
            let best = errors.iter().copied().fold(f64::INFINITY, f64::min);
            if best > FREE_M && best > 0.8 * still {
                return Anchor::Free;
            }
            let within = best * (1.0 + TIE) + NOISE_M;
            PREFERENCE
                .into_iter()
                .zip(errors)
                .find(|&(_, e)| e <= within)
                .map_or(Anchor::Free, |(a, _)| a)
        })
        .collect()
}

/// Whether the object moves in the last of `objects` (the poses of one gap-free run): its
/// centre moved at least [`STILL_M`] on average through the frames that frame's label reads.
/// [`labels`] breaks a tie with rest towards `Still`, so such a frame may be labelled `Still`
/// while no body frame explains its motion better than rest does.
pub fn moves_at_end(objects: &[RigidTransform]) -> bool {
    let span = &objects[objects.len().saturating_sub(LABEL_SPAN + 2)..];
    let Some(first) = span.first() else {
        return false;
    };
    let moved: f64 = span
        .iter()
        .map(|o| (o.translation - first.translation).norm())
        .sum();
    moved / span.len() as f64 >= STILL_M
}

/// The object's path as a tracker whose every decision comes `lag` frames late would make it
/// (`frames`, `objects` and `labels` of one gap-free run): at each frame it moves as the label
/// `lag` frames before says, from its own pose, a free frame by the ground truth's step then.
pub fn lagged(
    frames: &[[RigidTransform; 3]],
    objects: &[RigidTransform],
    labels: &[Anchor],
    lag: usize,
) -> Vec<RigidTransform> {
    let mut out = Vec::with_capacity(objects.len());
    for t in 0..objects.len() {
        let pose = match t.checked_sub(lag) {
            _ if t == 0 => objects[0],
            Some(s) if s > 0 => {
                let before = out[t - 1];
                match labels[s] {
                    Anchor::Free => objects[s]
                        .compose(&objects[s - 1].inverse())
                        .compose(&before),
                    a => follow(a, &frames[t - 1], &frames[t], &before),
                }
            }
            _ => out[t - 1],
        };
        out.push(pose);
    }
    out
}

/// Where the object's centre is from each anchor joint, in the pelvis's frame (`root`, the
/// pose's root rotation): the wrists' own rotations jitter by degrees in fits, the pelvis's
/// much less.
pub fn anchor_inputs(
    root: &Mat3,
    frames: &[RigidTransform; 3],
    object: &RigidTransform,
) -> [f64; ANCHOR_INPUTS] {
    let mut out = [0.0; ANCHOR_INPUTS];
    for (k, f) in frames.iter().enumerate() {
        let local = root.transpose() * (object.translation - f.translation);
        out[3 * k..3 * k + 3].copy_from_slice(local.as_slice());
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn smoothing_keeps_a_steady_motion_and_averages_jitter_down() {
        // A steady screw motion: the same turn and shift every frame.
        let step = RigidTransform::new(
            rotation::exp(&Vec3::new(0.02, -0.05, 0.03)),
            Vec3::new(0.01, 0.0, -0.02),
        );
        let mut steady = vec![[RigidTransform::identity(); 3]];
        for t in 1..9 {
            let last: [RigidTransform; 3] = steady[t - 1];
            steady.push(last.map(|f| f.compose(&step)));
        }
        let smooth = smoothed(&steady, 1);
        for t in 1..8 {
            for k in 0..3 {
                let (a, b) = (&smooth[t][k], &steady[t][k]);
                assert!(
                    rotation::angle_between(&a.rotation, &b.rotation) < 1e-3,
                    "frame {t}"
                );
                assert!((a.translation - b.translation).norm() < 1e-3, "frame {t}");
            }
        }
        // A still frame jittered +e, -e alternately: radius 1 leaves a third of it inside,
        // and the ends average the two frames they hold.
        let e = Vec3::new(0.0, 0.01, 0.0);
        let jittered: Vec<[RigidTransform; 3]> = (0..6)
            .map(|t| {
                let sign = if t % 2 == 0 { 1.0 } else { -1.0 };
                let f = RigidTransform::new(rotation::exp(&(e * sign)), e * sign);
                [f; 3]
            })
            .collect();
        let smooth = smoothed(&jittered, 1);
        for (t, f) in smooth.iter().enumerate().take(5).skip(1) {
            assert!((f[0].translation.norm() - e.norm() / 3.0).abs() < 1e-12);
            let angle = rotation::angle_between(&f[1].rotation, &Mat3::identity());
            assert!((angle - e.norm() / 3.0).abs() < 1e-6, "frame {t}: {angle}");
        }
        assert!(smooth[0][2].translation.norm() < 1e-12);
        assert!(smooth[5][2].translation.norm() < 1e-12);
        // Radius 0 is the frames themselves.
        assert_eq!(smoothed(&jittered, 0), jittered);
    }

    use super::*;

    fn frames(shift: f64, turn: f64) -> [RigidTransform; 3] {
        let r = rotation::exp(&Vec3::new(0.0, turn, 0.0));
        [
            RigidTransform::new(r, Vec3::new(0.3 + shift, 1.0, 0.0)),
            RigidTransform::new(r, Vec3::new(-0.3 + shift, 1.0, 0.0)),
            RigidTransform::new(Mat3::identity(), Vec3::new(0.0, 1.4, 0.0)),
        ]
    }

    /// The labels of a run in which the body moves as `frames_at` says and the object as
    /// `object_at`.
    fn run_labels(
        n: usize,
        frames_at: impl Fn(usize) -> [RigidTransform; 3],
        object_at: impl Fn(&[[RigidTransform; 3]], usize) -> RigidTransform,
    ) -> Vec<Anchor> {
        let frames: Vec<_> = (0..n).map(frames_at).collect();
        let objects: Vec<_> = (0..n).map(|t| object_at(&frames, t)).collect();
        labels(&frames, &objects)
    }

    #[test]
    fn labels_name_the_frame_that_carries_the_object() {
        let object =
            RigidTransform::from_axis_angle(&Vec3::new(0.1, 0.2, 0.3), &Vec3::new(0.0, 1.0, 0.3));
        let moving = |t: usize| frames(0.02 * t as f64, 0.05 * t as f64);
        let still = run_labels(20, moving, |_, _| object);
        assert!(still.iter().all(|&a| a == Anchor::Still), "{still:?}");
        for a in [Anchor::LeftHand, Anchor::RightHand, Anchor::BothHands] {
            let got = run_labels(20, moving, |f, t| follow(a, &f[0], &f[t], &object));
            assert_eq!(got[0], Anchor::Still);
            assert!(got[1..].iter().all(|&g| g == a), "{a:?}: {got:?}");
        }
        // With a common shift both wrists agree, and both hands win the tie.
        let shifted = |t: usize| frames(0.02 * t as f64, 0.0);
        let got = run_labels(20, shifted, |f, t| {
            follow(Anchor::LeftHand, &f[0], &f[t], &object)
        });
        assert!(got[1..].iter().all(|&g| g == Anchor::BothHands), "{got:?}");
        // Flying off the other way, it is carried by nothing.
        let thrown = run_labels(20, shifted, |_, t| {
            RigidTransform::new(
                object.rotation,
                object.translation - Vec3::x() * 0.05 * t as f64,
            )
        });
        assert!(thrown[1..].iter().all(|&g| g == Anchor::Free), "{thrown:?}");
        // Picked up at frame 10: at rest before, in the left hand after, give or take the
        // span the labels read.
        let picked = run_labels(30, moving, |f, t| {
            follow(Anchor::LeftHand, &f[10], &f[t.max(10)], &object)
        });
        assert!(
            picked[..9].iter().all(|&g| g == Anchor::Still),
            "{picked:?}"
        );
        assert!(
            picked[16..].iter().all(|&g| g == Anchor::LeftHand),
            "{picked:?}"
        );
        assert_eq!(Anchor::from_index(Anchor::Chest.index()), Anchor::Chest);
    }

    #[test]
    fn an_object_moves_at_the_end_when_its_centre_creeps_beyond_the_jitter() {
        let at = |x: f64| RigidTransform::new(Mat3::identity(), Vec3::new(x, 0.8, 2.0));
        // Resting through a fit's jitter of a millimetre, then creeping 3 mm a frame in the
        // last span only.
        let jittered: Vec<_> = (0..20).map(|t| at(0.001 * (t % 2) as f64)).collect();
        assert!(!moves_at_end(&jittered));
        let mut creeping = jittered.clone();
        creeping.extend((1..=7).map(|t| at(0.003 * t as f64)));
        assert!(moves_at_end(&creeping));
        assert!(!moves_at_end(&creeping[..20]));
        assert!(!moves_at_end(&[]) && !moves_at_end(&creeping[..1]));
    }

    #[test]
    fn a_late_copy_rests_lag_frames_longer_then_keeps_its_place_in_the_hand() {
        let object =
            RigidTransform::from_axis_angle(&Vec3::new(0.1, 0.2, 0.3), &Vec3::new(0.3, 1.0, 0.1));
        let f: Vec<_> = (0..30)
            .map(|t| frames(0.02 * t as f64, 0.05 * t as f64))
            .collect();
        // At rest until frame 10, then in the left hand.
        let truth: Vec<_> = (0..30)
            .map(|t| follow(Anchor::LeftHand, &f[10], &f[t.max(10)], &object))
            .collect();
        let labels: Vec<_> = (0..30)
            .map(|t| {
                if t > 10 {
                    Anchor::LeftHand
                } else {
                    Anchor::Still
                }
            })
            .collect();
        let close = |a: &RigidTransform, b: &RigidTransform| {
            (a.translation - b.translation).norm() < 1e-12
                && (a.rotation - b.rotation).norm() < 1e-12
        };
        // On time, the copy is the truth.
        let on_time = lagged(&f, &truth, &labels, 0);
        assert!(on_time.iter().zip(&truth).all(|(a, b)| close(a, b)));
        // Three frames late, it rests until frame 13, then moves rigidly with the wrist.
        let late = lagged(&f, &truth, &labels, 3);
        assert!(late[..=13].iter().all(|p| close(p, &object)));
        let in_hand = |t: usize| f[t][0].inverse().compose(&late[t]);
        for t in 14..30 {
            assert!(close(&in_hand(t), &in_hand(13)), "frame {t}");
        }
        assert!((late[29].translation - truth[29].translation).norm() > 0.05);
    }

    #[test]
    fn body_frames_are_the_body_models_joint_frames() {
        let body = h2oca_body::builtin::model();
        let shaped = body
            .shape(&[0.5, -0.3, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            .unwrap();
        let pose: [f64; 72] = std::array::from_fn(|k| 0.3 * ((k as f64) * 1.7).sin());
        let trans = Vec3::new(0.2, -0.1, 2.5);
        let expected = body.joint_frames(&shaped, &pose, &trans).unwrap();
        let joints: [Vec3; JOINTS] = std::array::from_fn(|j| expected[j].translation);
        let got = body_frames(&pose, &joints);
        for (k, &j) in ANCHOR_JOINTS.iter().enumerate() {
            assert!(
                (got[k].rotation - expected[j].rotation).norm() < 1e-12,
                "joint {j}"
            );
            assert_eq!(got[k].translation, expected[j].translation);
        }
    }

    #[test]
    fn a_carried_object_keeps_its_place_in_the_hand() {
        let object =
            RigidTransform::from_axis_angle(&Vec3::new(0.4, 0.0, 0.1), &Vec3::new(0.3, 0.9, 0.2));
        let (before, now) = (frames(0.0, 0.0), frames(0.1, 0.7));
        let moved = follow(Anchor::LeftHand, &before, &now, &object);
        let left =
            |f: &[RigidTransform; 3], o: &RigidTransform| f[0].inverse().apply(&o.translation);
        assert!((left(&before, &object) - left(&now, &moved)).norm() < 1e-12);
        // In the pelvis's frame (here the identity) the object is where it is from each joint.
        let inputs = anchor_inputs(&Mat3::identity(), &now, &moved);
        for k in 0..3 {
            let from = moved.translation - now[k].translation;
            assert_eq!(&inputs[3 * k..3 * k + 3], from.as_slice());
        }
    }
}
