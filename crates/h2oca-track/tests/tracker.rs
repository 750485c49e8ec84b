//! The tracker's indexing and modes, with a network whose predictions are known: zeroed heads
//! and an identity normalisation predict zero offsets, so every predicted frame must hold the
//! pose it integrates from.

use h2oca_data::anchors::{self, ANCHORS, Anchor};
use h2oca_data::coords::{CoordinateSystem, Encoding};
use h2oca_data::normalise::Normaliser;
use h2oca_data::view::Track;
use h2oca_geometry::{RigidTransform, Vec3, rotation};
use h2oca_model::burn::module::Param;
use h2oca_model::burn::prelude::*;
use h2oca_model::weights::Inputs;
use h2oca_model::{Architecture, H2ocaConfig, Network};
use h2oca_track::baselines::{self, Baseline};
use h2oca_track::{GATE_FRAMES, Mode, Tracker};

mod common;

/// Held while a network is drawn: the backend's generator is shared by the tests, which run
/// in parallel, and a seeded network must not interleave its draws with another's.
static GENERATOR: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A network of `config` with random weights, drawn after seeding the generator with `seed`
/// when given: the same network whatever the other tests draw.
fn random_network(config: &H2ocaConfig, seed: Option<u64>) -> Network {
    let _drawing = GENERATOR.lock().unwrap_or_else(|e| e.into_inner());
    let device = Device::flex();
    if let Some(seed) = seed {
        device.seed(seed);
    }
    Network::new(Architecture::H2oca, config, &device)
}

fn tracks() -> Vec<Track> {
    common::synthetic_tracks(2, 40, 3, 0..2).0
}

/// A small network without a gate (its rows are integrated).
fn small() -> H2ocaConfig {
    H2ocaConfig {
        d_model: 16,
        heads: 2,
        feed_forward: 32,
        anchor_inputs: false,
        gate: false,
        ..H2ocaConfig::default()
    }
}

/// A network whose heads say nothing: it predicts zero for every row, or with `residual` the
/// last visible row again.
fn silent_network(residual: bool) -> Network {
    let device = Device::flex();
    let config = H2ocaConfig {
        residual,
        ..small()
    };
    let mut network = random_network(&config, None);
    if let Network::H2oca(h) = &mut network {
        for head in [&mut h.mlp_output_pose, &mut h.mlp_output_trans] {
            head.weight = Param::from_tensor(Tensor::zeros([16, 3], &device));
            head.bias = Some(Param::from_tensor(Tensor::zeros([3], &device)));
        }
    }
    network
}

fn tracker(network: Network, system: CoordinateSystem) -> Tracker {
    let inputs = Inputs {
        encoding: Encoding {
            system,
            ..Encoding::default()
        },
        normaliser: Normaliser::identity(),
    };
    Tracker::new(network, inputs).unwrap()
}

fn same(a: &Vec3, b: &Vec3) -> bool {
    (a - b).norm() < 1e-9
}

#[test]
fn modes_parse_and_print() {
    assert_eq!("next-1".parse::<Mode>(), Ok(Mode::Next(1)));
    assert_eq!("next-4".parse::<Mode>(), Ok(Mode::Next(4)));
    assert_eq!("recursive".parse::<Mode>(), Ok(Mode::Recursive));
    assert_eq!(Mode::Next(7).to_string(), "next-7");
    let err = "next-0".parse::<Mode>().unwrap_err();
    assert!(err.contains("next-N") && err.contains("recursive"), "{err}");
    assert!("sideways".parse::<Mode>().is_err());
}

#[test]
fn zero_offsets_hold_the_pose_each_mode_integrates_from() {
    let tracks = tracks();
    let tracker = tracker(silent_network(false), CoordinateSystem::Offsets);
    let visible = tracker.visible();
    assert_eq!(visible, 8);
    for mode in [Mode::Next(1), Mode::Next(4), Mode::Recursive] {
        let out = tracker.track(&tracks, mode);
        assert_eq!(out.len(), tracks.len());
        for (traj, track) in out.iter().zip(&tracks) {
            let truth_r = track.object_axis_angles();
            let truth_t = track.object_translations();
            assert_eq!(traj.frame_times, track.frame_times);
            for seg in &track.segments {
                for t in seg.clone() {
                    let k = t - seg.start;
                    assert_eq!(traj.predicted[t], k >= visible, "{mode} frame {t}");
                    // The pose a prediction of zero offsets leaves in place: the ground truth of
                    // the frame before the last reset (the last given frame when recursive).
                    let held = match mode {
                        _ if k < visible => t,
                        Mode::Next(n) => {
                            let first = visible + (k - visible) / n * n;
                            // The last 3 frames come from the segment's last window.
                            let last_window_target = seg.len() - 4;
                            let first = if k > last_window_target {
                                visible + (last_window_target - visible) / n * n
                            } else {
                                first
                            };
                            seg.start + first - 1
                        }
                        Mode::Recursive => seg.start + visible - 1,
                    };
                    assert!(
                        same(&traj.translation[t], &truth_t[held])
                            && same(&traj.rotation[t], &truth_r[held]),
                        "{mode} frame {t}: holds frame {held}"
                    );
                }
            }
        }
    }
}

#[test]
fn results_do_not_depend_on_the_batch_size_and_long_resets_are_recursive() {
    let tracks = tracks();
    let network = random_network(&small(), Some(9));
    let mut t = tracker(network, CoordinateSystem::CrossOffsets);
    let recursive = t.track(&tracks, Mode::Recursive);
    t.batch_size = 1;
    let one_by_one = t.track(&tracks, Mode::Recursive);
    let never = t.track(&tracks, Mode::Next(1000));
    let next_1 = t.track(&tracks, Mode::Next(1));
    // Equal to float32 rounding, which other batch shapes round differently and recursive
    // steps of a random network compound: relative to the values, which such a network
    // drives to hundreds (measured: below 8e-7 of 1 + |value|); windows leaking into each
    // other would differ by far more (the modes below differ by hundreds).
    let close = |x: Vec3, y: Vec3| (x - y).norm() < 1e-5 * (1.0 + x.norm());
    for ((a, b), c) in recursive.iter().zip(&one_by_one).zip(&never) {
        for f in 0..a.rotation.len() {
            for (x, y) in [(a, b), (a, c)] {
                assert!(close(x.rotation[f], y.rotation[f]), "frame {f}");
                assert!(close(x.translation[f], y.translation[f]), "frame {f}");
            }
        }
    }
    // A random network drifts when nothing resets it.
    let gap = |x: &[h2oca_track::Trajectory]| -> f64 {
        x.iter()
            .zip(&tracks)
            .map(|(traj, track)| {
                let truth = track.object_translations();
                traj.translation
                    .iter()
                    .zip(&truth)
                    .map(|(p, g)| (p - g).norm())
                    .sum::<f64>()
            })
            .sum()
    };
    assert!(gap(&recursive) > gap(&next_1));
}

#[test]
fn holding_the_pose_is_the_zero_offset_network_in_every_mode() {
    let tracks = tracks();
    let tracker = tracker(silent_network(false), CoordinateSystem::Offsets);
    let body = h2oca_body::builtin::model();
    for mode in [Mode::Next(1), Mode::Next(3), Mode::Recursive] {
        let network = tracker.track(&tracks, mode);
        for (net, track) in network.iter().zip(&tracks) {
            let hold = baselines::track(Baseline::Hold, track, mode, 8, 4, &body).unwrap();
            assert_eq!(hold.predicted, net.predicted, "{mode}");
            for t in 0..track.len() {
                assert!(
                    same(&hold.translation[t], &net.translation[t]),
                    "{mode} frame {t}"
                );
                assert!(
                    same(&hold.rotation[t], &net.rotation[t]),
                    "{mode} frame {t}"
                );
            }
        }
    }
}

#[test]
fn a_residual_network_with_silent_heads_moves_at_constant_velocity() {
    let tracks = tracks();
    let tracker = tracker(silent_network(true), CoordinateSystem::Offsets);
    let body = h2oca_body::builtin::model();
    for mode in [Mode::Next(1), Mode::Next(4)] {
        let network = tracker.track(&tracks, mode);
        for (net, track) in network.iter().zip(&tracks) {
            let cv =
                baselines::track(Baseline::ConstantVelocity, track, mode, 8, 4, &body).unwrap();
            assert_eq!(cv.predicted, net.predicted, "{mode}");
            // The centre moves on the same line (rotations differ: the network repeats the
            // component-wise offset, the baseline the geodesic one). f32 rows: 1e-5 m.
            for t in 0..track.len() {
                let gap = (cv.translation[t] - net.translation[t]).norm();
                assert!(gap < 1e-5, "{mode} frame {t}: {gap:e}");
            }
        }
    }
}

/// `track` with its object moved by `pose(t)` instead.
fn with_object(track: &Track, pose: impl Fn(usize) -> RigidTransform) -> Track {
    let mut t = track.clone();
    t.object_pose = (0..t.len()).map(pose).collect();
    t
}

fn assert_exact(traj: &h2oca_track::Trajectory, track: &Track, what: &str) {
    for (t, p) in track.object_pose.iter().enumerate() {
        assert!(
            (traj.translation[t] - p.translation).norm() < 1e-9,
            "{what}: frame {t} off by {}",
            (traj.translation[t] - p.translation).norm()
        );
        assert!(
            h2oca_data::coords::rotation_gap(&traj.rotation[t], &p.axis_angle()) < 1e-9,
            "{what}: frame {t}"
        );
    }
}

#[test]
fn constant_velocity_continues_a_steady_motion_exactly() {
    let base = &tracks()[0];
    let steady = with_object(base, |t| {
        // A constant angular velocity: R(t) = exp(t w) R(0).
        let k = t as f64;
        let spin = rotation::exp(&(Vec3::new(0.01, 0.02, -0.015) * k));
        RigidTransform::new(
            spin * rotation::exp(&Vec3::new(0.1, -0.2, 0.3)),
            Vec3::new(0.2, 0.1, 2.5) + Vec3::new(0.01, -0.005, 0.002) * k,
        )
    });
    let body = h2oca_body::builtin::model();
    let out = baselines::track(
        Baseline::ConstantVelocity,
        &steady,
        Mode::Recursive,
        8,
        4,
        &body,
    )
    .unwrap();
    assert_exact(&out, &steady, "constant velocity");
    assert_eq!(
        out.predicted.iter().filter(|p| !**p).count(),
        8 * steady.segments.len()
    );
}

#[test]
fn rigid_attachment_follows_the_nearest_joint_exactly() {
    let base = &tracks()[1];
    let body = h2oca_body::builtin::model();
    let wrist = h2oca_body::skeleton::SMPL_JOINT_NAMES
        .iter()
        .position(|&n| n == "right_wrist")
        .unwrap();
    // An object held 1 cm from the right wrist, turning with it.
    let offset =
        RigidTransform::from_axis_angle(&Vec3::new(0.3, 0.0, 0.1), &Vec3::new(0.01, 0.0, 0.0));
    let held = with_object(base, |t| {
        let shaped = body.shape(&base.betas[t]).unwrap();
        let frames = body
            .joint_frames(&shaped, &base.pose[t], &base.trans[t])
            .unwrap();
        let joint = frames[wrist];
        // Place the offset at the joint's own position.
        joint.compose(&RigidTransform {
            rotation: offset.rotation,
            translation: offset.translation,
        })
    });
    let out = baselines::track(
        Baseline::RigidAttachment,
        &held,
        Mode::Recursive,
        8,
        4,
        &body,
    )
    .unwrap();
    assert_exact(&out, &held, "rigid attachment");
    assert!("rigid-attachment".parse::<Baseline>() == Ok(Baseline::RigidAttachment));
    assert!(
        "teleport"
            .parse::<Baseline>()
            .unwrap_err()
            .contains("hold, constant-velocity")
    );
}

#[test]
fn the_nearest_neighbour_of_a_training_window_is_itself() {
    use h2oca_data::windows::{WindowSet, WindowSpec};
    let tracks = tracks();
    let inputs = Inputs {
        encoding: Encoding::default(),
        normaliser: Normaliser::identity(),
    };
    let features: Vec<_> = tracks
        .iter()
        .map(|t| h2oca_data::coords::features(t, inputs.encoding))
        .collect();
    let train = WindowSet::build(&features, inputs.encoding.system, WindowSpec::default());
    let nn = h2oca_track::neighbour::NearestNeighbour::new(train, inputs, &Device::flex());
    // Tracking the training videos themselves lends every window its own object rows: the
    // ground truth comes back (to float32 rounding of the rows).
    let found = nn.neighbours(&tracks, 8, 4);
    for mode in [Mode::Next(1), Mode::Recursive] {
        for (traj, track) in nn.track(&tracks, &found, mode).iter().zip(&tracks) {
            assert_eq!(traj.predicted.iter().filter(|p| !**p).count(), 8);
            for (t, p) in track.object_pose.iter().enumerate() {
                let err = (traj.translation[t] - p.translation).norm();
                assert!(err < 1e-4, "{mode} frame {t}: {err}");
            }
        }
    }
}

/// A gated network whose gate always picks `anchor` (its head's weights zero, its bias
/// favouring `anchor`), carrying with each frame's own body frames.
fn gated_network(anchor: Anchor) -> Network {
    let device = Device::flex();
    let config = H2ocaConfig {
        anchor_inputs: true,
        gate: true,
        carry_smoothing: 0,
        ..small()
    };
    let mut network = random_network(&config, None);
    if let Network::H2oca(h) = &mut network {
        let head = h.mlp_output_gate.as_mut().expect("a gate");
        head.weight = Param::from_tensor(Tensor::zeros([16, ANCHORS], &device));
        let mut bias = [0.0f32; ANCHORS];
        bias[anchor.index()] = 10.0;
        head.bias = Some(Param::from_tensor(Tensor::from_floats(bias, &device)));
    }
    network
}

#[test]
fn a_gate_that_picks_rest_holds_and_one_that_picks_a_hand_carries() {
    let tracks = tracks();
    let still = tracker(gated_network(Anchor::Still), CoordinateSystem::Offsets);
    let body = h2oca_body::builtin::model();
    for (a, track) in still.track(&tracks, Mode::Recursive).iter().zip(&tracks) {
        let b = baselines::track(Baseline::Hold, track, Mode::Recursive, 8, 4, &body).unwrap();
        assert_eq!(a.predicted, b.predicted);
        for t in 0..a.rotation.len() {
            assert!(same(&a.translation[t], &b.translation[t]), "frame {t}");
            assert!(
                rotation::angle_between(
                    &rotation::exp(&a.rotation[t]),
                    &rotation::exp(&b.rotation[t])
                ) < 1e-9
            );
        }
    }
    // Carried by the right wrist, the object keeps its pose in the wrist's frame from the last
    // given frame on.
    let carried = tracker(gated_network(Anchor::RightHand), CoordinateSystem::Offsets);
    for (track, trajectory) in tracks.iter().zip(carried.track(&tracks, Mode::Recursive)) {
        let in_wrist = |t: usize| {
            let wrist = anchors::body_frames(&track.pose[t], &track.joints[t])[1];
            let object = RigidTransform::from_axis_angle(
                &trajectory.rotation[t],
                &trajectory.translation[t],
            );
            wrist.inverse().compose(&object)
        };
        let predicted: Vec<usize> = (0..track.len())
            .filter(|&t| trajectory.predicted[t])
            .collect();
        assert!(predicted.len() > 20);
        // The gate's first pick waits for confirmation (GATE_FRAMES frames in a row).
        for t in predicted {
            if !trajectory.predicted[t + 1 - GATE_FRAMES] {
                continue;
            }
            let (a, b) = (in_wrist(t - 1), in_wrist(t));
            assert!((a.translation - b.translation).norm() < 1e-9, "frame {t}");
            assert!(rotation::angle_between(&a.rotation, &b.rotation) < 1e-9);
        }
    }
}

/// A gated network whose gate favours `anchor` by `strength` (the logit's lead over the rest).
fn gate_favouring(anchor: Anchor, strength: f32) -> Network {
    let mut network = gated_network(anchor);
    if let Network::H2oca(h) = &mut network {
        let head = h.mlp_output_gate.as_mut().expect("a gate");
        let mut bias = [0.0f32; ANCHORS];
        bias[anchor.index()] = strength;
        head.bias = Some(Param::from_tensor(Tensor::from_floats(
            bias,
            &Device::flex(),
        )));
    }
    network
}

fn identity_inputs() -> Inputs {
    Inputs {
        encoding: Encoding::default(),
        normaliser: Normaliser::identity(),
    }
}

fn same_trajectories(a: &[h2oca_track::Trajectory], b: &[h2oca_track::Trajectory]) {
    for (a, b) in a.iter().zip(b) {
        assert_eq!(a.predicted, b.predicted);
        for t in 0..a.translation.len() {
            assert!(same(&a.translation[t], &b.translation[t]), "frame {t}");
            assert!(same(&a.rotation[t], &b.rotation[t]), "frame {t}");
        }
    }
}

#[test]
fn an_ensemble_tracks_by_its_members_agreement() {
    let tracks = tracks();
    let run = |networks: Vec<Network>| {
        let mut networks = networks.into_iter();
        let first = Tracker::new(networks.next().unwrap(), identity_inputs()).unwrap();
        let members = networks.map(|n| (n, identity_inputs())).collect();
        let ensemble = first.with_members(members).unwrap();
        ensemble.track(&tracks, Mode::Recursive)
    };
    let hand = || gate_favouring(Anchor::RightHand, 10.0);
    let rest = || gate_favouring(Anchor::Still, 10.0);
    let carried = run(vec![hand()]);
    let held = run(vec![rest()]);
    // Copies of one network track as it does.
    same_trajectories(&run(vec![hand(), hand(), hand()]), &carried);
    // A confident member outvotes an unsure one, whichever comes first.
    same_trajectories(
        &run(vec![gate_favouring(Anchor::Still, 2.0), hand()]),
        &carried,
    );
    same_trajectories(
        &run(vec![rest(), gate_favouring(Anchor::RightHand, 2.0)]),
        &held,
    );
    // The two differ, so the comparisons above can fail.
    let moved = |t: &[h2oca_track::Trajectory]| t[0].translation.last().copied().unwrap();
    assert!((moved(&carried) - moved(&held)).norm() > 1e-3);
}

#[test]
fn an_ensemble_refuses_a_member_of_other_settings() {
    let first = Tracker::new(gated_network(Anchor::Still), identity_inputs()).unwrap();
    let other = random_network(
        &H2ocaConfig {
            gate: false,
            ..small()
        },
        None,
    );
    let err = first
        .with_members(vec![(other, identity_inputs())])
        .err()
        .expect("refused")
        .to_string();
    assert!(
        err.contains("ensemble member 1") && err.contains("settings but the seed"),
        "{err}"
    );
}
