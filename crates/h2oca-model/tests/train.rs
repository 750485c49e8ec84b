//! A short training run on a small built-in dataset: the validation loss falls well below the
//! loss of predicting zero offsets.

use burn::prelude::*;
use h2oca_body::BodyModel;
use h2oca_data::Dataset;
use h2oca_data::coords::{self, Encoding};
use h2oca_data::normalise::Normaliser;
use h2oca_data::split::SplitPart;
use h2oca_data::synth::scenario::Interaction;
use h2oca_data::synth::{BODY_MODEL_FILE, SynthConfig, generate};
use h2oca_data::view::views;
use h2oca_data::windows::{WindowSet, WindowSpec};
use h2oca_model::H2ocaConfig;
use h2oca_model::train::{Strategy, TrainConfig, TrainError, Trainer, zero_offset_loss};
use h2oca_model::{H2oca, Network};

fn window_sets(root: &std::path::Path) -> (WindowSet, WindowSet) {
    let data = Dataset::open(root).unwrap();
    let model = BodyModel::from_file(root.join(BODY_MODEL_FILE)).unwrap();
    let encoding = Encoding::default();
    let spec = WindowSpec::default();
    let (mut train, mut val) = (
        WindowSet::new(encoding.system, spec),
        WindowSet::new(encoding.system, spec),
    );
    for name in data.sequence_names() {
        let seq = data.read_sequence(&name, &mut Vec::new()).unwrap();
        let rig = data.rig(&seq.date, &mut Vec::new()).unwrap();
        let set = match data.split_part(&name) {
            SplitPart::Train => &mut train,
            SplitPart::Val => &mut val,
            _ => continue,
        };
        for track in views(&seq, &rig.cameras[..2], &model).unwrap() {
            set.push(&coords::features(&track, encoding));
        }
    }
    (train, val)
}

/// The backend's random generator (initialisation, dropout) is one per process: tests that
/// train take turns, or their draws interleave.
static TRAINING: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn take_turn() -> std::sync::MutexGuard<'static, ()> {
    TRAINING.lock().unwrap_or_else(|e| e.into_inner())
}

/// A small built-in dataset's training and validation windows.
fn small_sets(sequences: usize, frames: usize, seed: u64) -> (WindowSet, WindowSet) {
    let dir = tempfile::tempdir().unwrap();
    let synth = SynthConfig {
        sequences,
        frames,
        seed,
        // Exact object poses: these tests check that training learns the motion, which the
        // fits' white jitter would hide at this size.
        fit_jitter: None,
        ..SynthConfig::default()
    };
    generate(&synth, dir.path(), false, &|| {}).unwrap();
    window_sets(dir.path())
}

fn tiny_config(seed: u64) -> TrainConfig {
    TrainConfig {
        model: H2ocaConfig {
            d_model: 16,
            heads: 2,
            feed_forward: 32,
            ..H2ocaConfig::default()
        },
        batch_size: 32,
        learning_rate: 1e-3,
        seed,
        ..TrainConfig::default()
    }
}

/// One layer's weights, to compare models.
fn head_weights(network: &Network) -> Vec<f32> {
    let h: &H2oca = match network {
        Network::H2oca(h) => h,
        Network::EncoderOnly(_) => panic!("an H2O-CA network"),
    };
    h.mlp_output_pose
        .weight
        .val()
        .into_data()
        .try_to_vec::<f32>()
        .unwrap()
}

#[test]
fn validation_loss_falls_below_predicting_zero_offsets() {
    let _turn = take_turn();
    let dir = tempfile::tempdir().unwrap();
    let synth = SynthConfig {
        sequences: 16,
        frames: 150,
        seed: 2,
        // Motions that the body's own translation carries most of, which a network this
        // small learns in three epochs.
        interactions: vec![Interaction::CarryWalking, Interaction::PushPull],
        // Exact object poses: these tests check that training learns the motion, which the
        // fits' white jitter would hide at this size.
        fit_jitter: None,
        ..SynthConfig::default()
    };
    generate(&synth, dir.path(), false, &|| {}).unwrap();
    let (train, val) = window_sets(dir.path());
    assert!(
        train.len() > 1000 && !val.is_empty(),
        "{} train, {} val",
        train.len(),
        val.len()
    );

    let config = TrainConfig {
        model: H2ocaConfig {
            d_model: 32,
            heads: 2,
            feed_forward: 64,
            dropout: 0.0,
            // The offsets alone, against the zero-offset floor (a gate's loss has no such
            // floor).
            anchor_inputs: false,
            gate: false,
            ..H2ocaConfig::default()
        },
        epochs: 3,
        batch_size: 64,
        learning_rate: 1e-3,
        seed: 5,
        ..TrainConfig::default()
    };
    let device = Device::flex();
    let floor = zero_offset_loss(&val, &config, &device);
    let mut t = Trainer::new(config.clone(), Normaliser::fit(&train), &device);
    let before = t.evaluate(&val);
    let mut history = vec![];
    for _ in 0..config.epochs {
        let train_loss = t.epoch(&train, |_, _| {}).unwrap();
        history.push((train_loss, t.evaluate(&val)));
    }
    let after = history.last().unwrap().1;
    eprintln!("zero-offset {floor:.3e}, before {before:.3e}, history {history:?}");
    // Sixteen sequences of hand-held motion are few for even this small a network: it fits
    // the training split (its loss falls four-fold) and gains a quarter over zero offsets on
    // the held-out subject.
    assert!(
        after < 0.8 * floor,
        "validation loss {after:.3e} is not well below {floor:.3e}"
    );
    assert!(
        history.last().unwrap().0 < 0.4 * history[0].0,
        "the training loss did not fall: {history:?}"
    );
    assert!(after < before);
}

#[test]
fn the_same_seed_gives_the_same_weights() {
    let _turn = take_turn();
    let (train, _) = small_sets(9, 60, 1);
    let device = Device::flex();
    let weights = |seed: u64| {
        let mut t = Trainer::new(tiny_config(seed), Normaliser::fit(&train), &device);
        t.epoch(&train, |_, _| {}).unwrap();
        head_weights(t.model())
    };
    let (a, b, c) = (weights(3), weights(3), weights(4));
    assert_eq!(a, b, "same seed, same weights (dropout included)");
    assert_ne!(a, c);
}

#[test]
fn recursive_and_chain_rollouts_train_and_repeat() {
    let _turn = take_turn();
    let (train, val) = small_sets(9, 60, 4);
    let device = Device::flex();
    for strategy in [Strategy::Recursive, Strategy::Chain] {
        let run = || {
            // Batches of 4 want a smaller step than the tiny runs' 1e-3, which knocks a
            // residual network (starting at constant velocity) off in two epochs.
            let config = TrainConfig {
                strategy,
                batch_size: 4,
                learning_rate: 1e-4,
                ..tiny_config(8)
            };
            let mut t = Trainer::new(config, Normaliser::fit(&train), &device);
            let before = t.evaluate(&val);
            let mut windows = 0;
            for _ in 0..2 {
                let loss = t.epoch(&train, |n, _| windows += n).unwrap();
                assert!(loss.is_finite());
            }
            // Every window is visited once per epoch, whatever the strategy.
            assert_eq!(windows, 2 * train.len(), "{strategy:?}");
            (
                before,
                t.evaluate(&val),
                head_weights(t.model()),
                t.state.steps,
            )
        };
        let (before, after, weights, steps) = run();
        eprintln!("{strategy:?}: {before:.3e} -> {after:.3e} in {steps} steps");
        assert!(after < before, "{strategy:?}: {before:.3e} -> {after:.3e}");
        let chains = train
            .runs()
            .iter()
            .map(|r| r.len().div_ceil(12))
            .sum::<usize>() as u64;
        match strategy {
            // One step per window position of each group of 4 rollouts side by side.
            Strategy::Recursive => assert!(steps < 2 * train.len() as u64),
            // One step per group of 4 chains.
            _ => assert_eq!(steps, 2 * chains.div_ceil(4)),
        }
        assert_eq!(run().2, weights, "{strategy:?} repeats for a seed");
    }
}

#[test]
fn a_resumed_run_ends_with_the_weights_of_an_uninterrupted_one() {
    let _turn = take_turn();
    let (train, val) = small_sets(9, 60, 6);
    let device = Device::flex();
    // Both stages, a per-step schedule and dropout: everything that could drift.
    let config = TrainConfig {
        strategy: Strategy::TwoStage,
        chain_from_epoch: 1,
        schedule: h2oca_model::schedule::Schedule::Cyclic {
            base_lr: 1e-5,
            half_cycle_steps: 7,
        },
        epochs: 3,
        ..tiny_config(11)
    };
    let mut whole = Trainer::new(config.clone(), Normaliser::fit(&train), &device);
    for _ in 0..3 {
        whole.epoch(&train, |_, _| {}).unwrap();
        let v = whole.evaluate(&val);
        whole.end_epoch(v);
    }

    let dir = tempfile::tempdir().unwrap();
    let mut first = Trainer::new(config, Normaliser::fit(&train), &device);
    first.epoch(&train, |_, _| {}).unwrap();
    let v = first.evaluate(&val);
    first.end_epoch(v);
    first.save_checkpoint(dir.path()).unwrap();
    drop(first);
    let mut resumed = Trainer::resume(dir.path(), &device).unwrap();
    assert_eq!(resumed.state.epochs_done, 1);
    for _ in 1..3 {
        resumed.epoch(&train, |_, _| {}).unwrap();
        let v = resumed.evaluate(&val);
        resumed.end_epoch(v);
    }
    assert_eq!(resumed.state, whole.state);
    assert_eq!(head_weights(resumed.model()), head_weights(whole.model()));
}

#[test]
fn an_epoch_on_rollouts_is_kept_whatever_its_validation_loss() {
    let _turn = take_turn();
    let (train, _) = small_sets(9, 60, 1);
    let config = TrainConfig {
        rollouts_from_epoch: Some(1),
        ..tiny_config(3)
    };
    let mut t = Trainer::new(config, Normaliser::fit(&train), &Device::flex());
    t.state.epochs_done = 1;
    assert!(t.end_epoch(0.5), "the first epoch is the best so far");
    t.state.epochs_done = 2;
    assert!(
        t.end_epoch(0.9),
        "an epoch on rollouts is kept though its loss is higher"
    );
    assert_eq!(t.state.best_epoch, Some(1));
    // Without rollouts the higher loss is not the best.
    let mut plain = Trainer::new(tiny_config(3), Normaliser::fit(&train), &Device::flex());
    plain.state.epochs_done = 1;
    assert!(plain.end_epoch(0.5));
    plain.state.epochs_done = 2;
    assert!(!plain.end_epoch(0.9));
    assert_eq!(plain.state.best_epoch, Some(0));
}

#[test]
fn a_non_finite_loss_stops_training_and_keeps_the_model() {
    let _turn = take_turn();
    let (train, _) = small_sets(9, 60, 1);
    let device = Device::flex();
    let mut normaliser = Normaliser::fit(&train);
    // A zero deviation turns every translation input into infinity.
    normaliser.object_translation.std = vec![0.0; 3];
    let mut t = Trainer::new(tiny_config(2), normaliser, &device);
    let before = head_weights(t.model());
    let err = t.epoch(&train, |_, _| {}).unwrap_err();
    assert!(
        matches!(
            err,
            TrainError::NonFinite {
                epoch: 0,
                step: 0,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("training stopped"), "{err}");
    assert_eq!(head_weights(t.model()), before);
    assert_eq!(t.state.steps, 0);
}
