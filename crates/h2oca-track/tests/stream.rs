//! The streaming tracker: what it commits is what the recursive tracker predicts for the same
//! frames, an observation re-anchors it, it holds one window of frames, and bad input is refused
//! without ending the stream.

use h2oca_body::BodyModel;
use h2oca_data::anchors::{ANCHORS, Anchor};
use h2oca_data::coords::{self, CoordinateSystem, Encoding};
use h2oca_data::normalise::Normaliser;
use h2oca_data::view::Track;
use h2oca_geometry::Vec3;
use h2oca_model::burn::module::Param;
use h2oca_model::burn::prelude::*;
use h2oca_model::weights::Inputs;
use h2oca_model::{Architecture, H2ocaConfig, Network};
use h2oca_track::stream::{HumanFrame, Model, ObjectPose, StartFrame, Stream, StreamError};
use h2oca_track::{Mode, Rows, Tracker};

mod common;

fn track_and_body() -> (Track, BodyModel) {
    let (mut tracks, body) = common::synthetic_tracks(1, 60, 5, 1..2);
    (tracks.remove(0), body)
}

/// A small network without a gate; `silent` zeroes its heads, so that it predicts zero
/// offsets, or with `residual` the last visible ones again (constant velocity).
fn model(system: CoordinateSystem, residual: bool, silent: bool, body: BodyModel) -> Model {
    let config = H2ocaConfig {
        residual,
        anchor_inputs: false,
        gate: false,
        ..small()
    };
    model_of(config, system, silent, body)
}

fn small() -> H2ocaConfig {
    H2ocaConfig {
        d_model: 16,
        heads: 2,
        feed_forward: 32,
        ..H2ocaConfig::default()
    }
}

/// An untrained network drawn from `seed`: the device's generator is shared by the tests
/// running at once, so it is seeded and drawn from under one lock.
fn seeded_network(config: &H2ocaConfig, seed: u64) -> Network {
    static DRAWS: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _drawing = DRAWS.lock().unwrap_or_else(|e| e.into_inner());
    let device = Device::flex();
    device.seed(seed);
    Network::new(Architecture::H2oca, config, &device)
}

fn model_of(config: H2ocaConfig, system: CoordinateSystem, silent: bool, body: BodyModel) -> Model {
    let device = Device::flex();
    let mut network = seeded_network(&config, 0);
    if silent && let Network::H2oca(h) = &mut network {
        for head in [&mut h.mlp_output_pose, &mut h.mlp_output_trans] {
            head.weight = Param::from_tensor(Tensor::zeros([16, 3], &device));
            head.bias = Some(Param::from_tensor(Tensor::zeros([3], &device)));
        }
    }
    let inputs = Inputs {
        encoding: Encoding {
            system,
            ..Encoding::default()
        },
        normaliser: Normaliser::identity(),
    };
    Model::new(Tracker::new(network, inputs).unwrap(), body)
}

fn human(track: &Track, t: usize) -> HumanFrame {
    HumanFrame {
        pose: track.pose[t],
        betas: track.betas[t],
        trans: track.trans[t],
    }
}

fn start(track: &Track, from: usize) -> Vec<StartFrame> {
    (from..from + 8)
        .map(|t| StartFrame {
            human: human(track, t),
            object: ObjectPose {
                rotation: track.object_pose[t].axis_angle(),
                translation: track.object_pose[t].translation,
            },
        })
        .collect()
}

fn rows(rotation: &[f32], translation: &[f32]) -> Rows {
    Rows {
        rotation: rotation.to_vec(),
        translation: translation.to_vec(),
        gate: None,
        body_gate: None,
    }
}

fn push(model: &Model, stream: &mut Stream, frame: &HumanFrame) -> Result<ObjectPose, StreamError> {
    let windows = stream.prepare(model, frame)?;
    stream.complete(&model.predict(&windows))
}

/// Pushes `track`'s frames through a stream of `model` and checks that every committed pose
/// is the recursive tracker's, and that the network moved the object (`what` names the case).
fn commits_the_offline_poses(model: &Model, track: &Track, what: &str) {
    let offline = &model
        .network
        .track(std::slice::from_ref(track), Mode::Recursive)[0];
    let mut stream = Stream::new(model, &start(track, 0)).unwrap();
    let mut compared = 0;
    for t in 8..track.len() {
        push(model, &mut stream, &human(track, t)).unwrap();
        assert_eq!(stream.frame(), t as u64);
        let (frame, pose) = stream.committed();
        // The first commit is frame 8, once frame 11's person has arrived.
        assert_eq!(frame, (t as u64).saturating_sub(3).max(7), "{what}");
        if frame >= 8 {
            let f = frame as usize;
            let gap_r = coords::rotation_gap(&pose.rotation, &offline.rotation[f]);
            let gap_t = (pose.translation - offline.translation[f]).norm();
            assert!(
                gap_r < 1e-4 && gap_t < 1e-4,
                "{what} frame {f}: {gap_r} {gap_t}"
            );
            compared += 1;
        }
    }
    assert_eq!(compared, track.len() - 11);
    // The network moves the object: the comparison is not of two held poses.
    let moved = (offline.translation[track.len() - 4] - offline.translation[7]).norm();
    assert!(moved > 1e-3, "{what}: {moved}");
}

#[test]
fn committed_frames_are_the_recursive_trackers_predictions() {
    let (track, body) = track_and_body();
    for system in [
        CoordinateSystem::Offsets,
        CoordinateSystem::CrossOffsets,
        CoordinateSystem::Absolute,
    ] {
        let model = model(system, true, false, body.clone());
        commits_the_offline_poses(&model, &track, &format!("{system:?}"));
    }
}

#[test]
fn a_gated_stream_commits_the_offline_trackers_poses() {
    let (track, body) = track_and_body();
    // An untrained gate: its picks change from frame to frame, so the stream must follow the
    // offline tracker's decisions, confirmations included, frame by frame.
    let model = model_of(small(), CoordinateSystem::Offsets, false, body);
    assert!(model.network.has_gate());
    commits_the_offline_poses(&model, &track, "gated");
}

#[test]
fn a_stream_with_a_body_gate_commits_the_offline_trackers_poses() {
    let (track, body) = track_and_body();
    // Grasps within the look-back alone, as above.
    let config = H2ocaConfig {
        grasp_since_rest: false,
        ..small()
    };
    // A body gate sure that the person does not move the object (its head's weights zero,
    // its bias favouring rest), or none.
    let with_body = |body_gate: bool| {
        let device = Device::flex();
        let mut network = seeded_network(&config, 0);
        if let Network::H2oca(h) = &mut network {
            let head = h.mlp_output_body_gate.as_mut().expect("a body gate");
            head.weight = Param::from_tensor(head.weight.val().zeros_like());
            let mut bias = [0.0f32; ANCHORS];
            bias[Anchor::Still.index()] = 10.0;
            head.bias = Some(Param::from_tensor(Tensor::from_floats(bias, &device)));
            if !body_gate {
                h.mlp_output_body_gate = None;
            }
        }
        let inputs = Inputs {
            encoding: Encoding::default(),
            normaliser: Normaliser::identity(),
        };
        Model::new(Tracker::new(network, inputs).unwrap(), body.clone())
    };
    // The untrained gate takes the object up; the body gate keeps it where it was given.
    let without = with_body(false);
    assert!(!without.network.has_body_gate());
    commits_the_offline_poses(&without, &track, "no body gate");
    let gated = with_body(true);
    assert!(gated.network.has_body_gate());
    let held = path(&gated, &track);
    for (t, p) in held.iter().enumerate().skip(8) {
        let given = track.object_pose[7].translation;
        assert!((p - given).norm() < 1e-12, "frame {t}: {p:?}");
    }
    let mut stream = Stream::new(&gated, &start(&track, 0)).unwrap();
    for t in 8..track.len() {
        push(&gated, &mut stream, &human(&track, t)).unwrap();
        let (frame, pose) = stream.committed();
        let gap = (pose.translation - held[frame as usize]).norm();
        assert!(gap < 1e-9, "frame {frame}: {gap}");
    }
}

/// The recursive tracker's translations of `track`.
fn path(model: &Model, track: &Track) -> Vec<Vec3> {
    model
        .network
        .track(std::slice::from_ref(track), Mode::Recursive)[0]
        .translation
        .clone()
}

#[test]
fn a_stream_averaging_the_gate_over_its_windows_commits_the_offline_trackers_poses() {
    let (track, body) = track_and_body();
    // Grasps within the look-back alone, so that the comparison is of the gate's decisions:
    // the memory since the rest can start grasps decided at different frames from one frame.
    let own = H2ocaConfig {
        grasp_since_rest: false,
        ..small()
    };
    let config = H2ocaConfig {
        gate_horizon_weight: 0.5,
        ..own.clone()
    };
    let averaged = model_of(config, CoordinateSystem::Offsets, false, body.clone());
    commits_the_offline_poses(&averaged, &track, "averaged gate");
    // The averaging changes what the untrained gate decides: the two paths differ.
    let own = model_of(own, CoordinateSystem::Offsets, false, body);
    assert_ne!(path(&averaged, &track), path(&own, &track));
}

#[test]
fn an_ensembles_stream_commits_the_offline_trackers_poses() {
    let (track, body) = track_and_body();
    // Untrained members of other seeds: their gates disagree, so their vote decides.
    let member = |seed: u64| {
        let network = seeded_network(&small(), seed);
        let inputs = Inputs {
            encoding: Encoding::default(),
            normaliser: Normaliser::identity(),
        };
        (network, inputs)
    };
    let first = model_of(small(), CoordinateSystem::Offsets, false, body);
    let model = Model::new(
        first
            .network
            .with_members(vec![member(1), member(2)])
            .unwrap(),
        first.body,
    );
    assert_eq!(model.network.networks(), 3);
    commits_the_offline_poses(&model, &track, "ensemble");
}

#[test]
fn an_observation_re_anchors_the_stream() {
    let (track, body) = track_and_body();
    // Zero offsets: every frame holds the pose it integrates from.
    let model = model(CoordinateSystem::Offsets, false, true, body);
    let mut stream = Stream::new(&model, &start(&track, 0)).unwrap();
    let given = track.object_pose[7];
    for t in 8..20 {
        let pose = push(&model, &mut stream, &human(&track, t)).unwrap();
        assert!((pose.translation - given.translation).norm() < 1e-9);
    }
    let seen = ObjectPose {
        rotation: Vec3::new(0.1, -0.2, 0.3),
        translation: Vec3::new(0.5, 0.25, 2.0),
    };
    stream.observe(&seen).unwrap();
    let (frame, pose) = stream.committed();
    assert_eq!(frame, 19);
    assert!((pose.translation - seen.translation).norm() < 1e-12);
    assert!((pose.rotation - seen.rotation).norm() < 1e-12);
    for t in 20..30 {
        let pose = push(&model, &mut stream, &human(&track, t)).unwrap();
        assert!(
            (pose.translation - seen.translation).norm() < 1e-9,
            "frame {t}"
        );
        assert!(
            coords::rotation_gap(&pose.rotation, &seen.rotation) < 1e-6,
            "frame {t}"
        );
    }
}

#[test]
fn an_observation_restarts_from_the_path_between_known_poses() {
    let (track, body) = track_and_body();
    // A residual network with silent heads continues at constant velocity.
    let model = model(CoordinateSystem::Offsets, true, true, body);
    let velocity = Vec3::new(0.01, -0.02, 0.005);
    let spin = Vec3::new(0.0, 0.0, 0.02);
    let start: Vec<StartFrame> = (0..8)
        .map(|t| StartFrame {
            human: human(&track, t),
            object: ObjectPose {
                rotation: Vec3::new(0.3, 0.0, 0.0) + spin * t as f64,
                translation: Vec3::new(0.1, 0.2, 2.0) + velocity * t as f64,
            },
        })
        .collect();
    let mut stream = Stream::new(&model, &start).unwrap();
    let at = |t: usize| Vec3::new(0.1, 0.2, 2.0) + velocity * t as f64;
    for t in 8..20 {
        let pose = push(&model, &mut stream, &human(&track, t)).unwrap();
        assert!((pose.translation - at(t)).norm() < 1e-5, "frame {t}");
    }
    // Seen 6 cm off the prediction: the motion goes on from there at the velocity that joins
    // the two known poses (frame 7's and this one, 12 frames on).
    let offset = Vec3::new(0.06, 0.0, 0.0);
    let seen = ObjectPose {
        rotation: Vec3::new(0.3, 0.0, 0.0) + spin * 19.0,
        translation: at(19) + offset,
    };
    stream.observe(&seen).unwrap();
    assert_eq!(stream.committed(), (19, seen));
    for t in 20..40 {
        let pose = push(&model, &mut stream, &human(&track, t)).unwrap();
        let expected = at(19) + offset + (velocity + offset / 12.0) * (t - 19) as f64;
        assert!(
            (pose.translation - expected).norm() < 1e-5,
            "frame {t}: {pose:?} {expected:?}"
        );
        let turned = Vec3::new(0.3, 0.0, 0.0) + spin * t as f64;
        assert!(
            coords::rotation_gap(&pose.rotation, &turned) < 1e-5,
            "frame {t}"
        );
    }
}

#[test]
fn a_long_stream_holds_one_window() {
    let (track, body) = track_and_body();
    let model = model(CoordinateSystem::Offsets, true, false, body);
    let mut stream = Stream::new(&model, &start(&track, 0)).unwrap();
    // Back and forth through the track, 600 frames.
    for k in 0..600 {
        let t = 8 + (k % 50);
        push(&model, &mut stream, &human(&track, t)).unwrap();
        assert!(stream.held() <= 12);
    }
    assert_eq!(stream.frame(), 607);
    stream.reset(&model, &start(&track, 10)).unwrap();
    assert_eq!(stream.frame(), 7);
}

#[test]
fn bad_input_is_refused_and_the_stream_goes_on() {
    let (track, body) = track_and_body();
    let model = model(CoordinateSystem::Offsets, true, false, body);
    let seven = &start(&track, 0)[..7];
    let err = Stream::new(&model, seven).err().unwrap();
    assert_eq!(
        err.to_string(),
        "a stream starts from 8 frames with the object's pose, not 7"
    );
    let mut stream = Stream::new(&model, &start(&track, 0)).unwrap();
    let mut bad = human(&track, 8);
    bad.pose[5] = f64::NAN;
    let err = push(&model, &mut stream, &bad).unwrap_err();
    assert_eq!(err.to_string(), "pose holds a NaN or infinite value");
    bad = human(&track, 8);
    bad.trans.x = f64::INFINITY;
    assert!(matches!(
        push(&model, &mut stream, &bad),
        Err(StreamError::NonFinite { what: "trans" })
    ));
    assert_eq!(stream.frame(), 7, "a refused frame is not counted");
    assert!(matches!(
        stream.complete(&rows(&[0.0; 36], &[0.0; 36])),
        Err(StreamError::NothingPending)
    ));
    stream.prepare(&model, &human(&track, 8)).unwrap();
    assert!(matches!(
        stream.prepare(&model, &human(&track, 9)),
        Err(StreamError::Pending)
    ));
    assert!(matches!(
        stream.complete(&rows(&[0.0; 6], &[0.0; 36])),
        Err(StreamError::Prediction {
            expected: 36,
            got: 6
        })
    ));
    assert_eq!(
        stream.frame(),
        7,
        "a frame whose prediction is refused is dropped"
    );
    stream.prepare(&model, &human(&track, 8)).unwrap();
    let mut nan = [0.0f32; 36];
    nan[35] = f32::NAN;
    assert!(matches!(
        stream.complete(&rows(&[0.0; 36], &nan)),
        Err(StreamError::NonFinite { .. })
    ));
    // Through the masked frames and past them, the stream goes on exactly as one that never
    // saw the refused frames.
    let mut clean = Stream::new(&model, &start(&track, 0)).unwrap();
    for t in 8..16 {
        let a = push(&model, &mut stream, &human(&track, t)).unwrap();
        let b = push(&model, &mut clean, &human(&track, t)).unwrap();
        assert_eq!(a, b, "frame {t}");
        assert_eq!(stream.frame(), t as u64);
    }
}

#[test]
fn rotation_vectors_are_taken_up_to_whole_turns() {
    // The same motion with every joint's rotation vector turned by whole turns, a different
    // number each frame (as a client wrapping angles, or one sending 1e26-rad garbage that is
    // still some rotation, might): the stream commits the same poses.
    let (track, body) = track_and_body();
    // Without the residual on constant velocity, which would grow the last-bit differences
    // of the reduced vectors frame by frame.
    let model = model(CoordinateSystem::Offsets, false, false, body);
    let turned = |t: usize| {
        let mut f = human(&track, t);
        for j in 0..24 {
            let aa = Vec3::new(f.pose[3 * j], f.pose[3 * j + 1], f.pose[3 * j + 2]);
            let theta = aa.norm();
            if theta > 1e-6 {
                let k = [1.0, -2.0, 3.0][(t + j) % 3];
                let far = aa * ((theta + k * std::f64::consts::TAU) / theta);
                f.pose[3 * j..3 * j + 3].copy_from_slice(far.as_slice());
            }
        }
        f
    };
    let mut plain = Stream::new(&model, &start(&track, 0)).unwrap();
    let mut wound = Stream::new(&model, &start(&track, 0)).unwrap();
    for t in 8..track.len() {
        let a = push(&model, &mut plain, &human(&track, t)).unwrap();
        let b = push(&model, &mut wound, &turned(t)).unwrap();
        let gap_r = coords::rotation_gap(&a.rotation, &b.rotation);
        let gap_t = (a.translation - b.translation).norm();
        // The reduced vectors differ from the plain ones in their last bits, which the
        // network's f32 inputs and the recursion carry on a little.
        assert!(gap_r < 1e-4 && gap_t < 1e-4, "frame {t}: {gap_r} {gap_t}");
    }
    // A rotation vector of 1e26 rad is some rotation: answered with a finite pose.
    let mut f = human(&track, 8);
    f.pose[4] = 1e26;
    let mut stream = Stream::new(&model, &start(&track, 0)).unwrap();
    let pose = push(&model, &mut stream, &f).unwrap();
    assert!(
        pose.rotation
            .iter()
            .chain(pose.translation.iter())
            .all(|x| x.is_finite())
    );
}
