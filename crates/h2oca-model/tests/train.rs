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
use h2oca_model::train::{TrainConfig, trainer, zero_offset_loss};

fn window_sets(root: &std::path::Path) -> (WindowSet, WindowSet) {
    let data = Dataset::open(root).unwrap();
    let model = BodyModel::from_npz(root.join(BODY_MODEL_FILE)).unwrap();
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

#[test]
fn validation_loss_falls_below_predicting_zero_offsets() {
    let dir = tempfile::tempdir().unwrap();
    let synth = SynthConfig {
        sequences: 16,
        frames: 150,
        seed: 2,
        interactions: vec![
            Interaction::CarryWalking,
            Interaction::PushPull,
            Interaction::LiftAndPutDown,
        ],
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
    let mut t = trainer(config.clone(), Normaliser::fit(&train), &device);
    let before = t.evaluate(&val);
    let mut history = vec![];
    for _ in 0..config.epochs {
        let train_loss = t.epoch(&train, |_, _| {});
        history.push((train_loss, t.evaluate(&val)));
    }
    let after = history.last().unwrap().1;
    eprintln!("zero-offset {floor:.3e}, before {before:.3e}, history {history:?}");
    assert!(
        after < 0.5 * floor,
        "validation loss {after:.3e} is not well below {floor:.3e}"
    );
    assert!(after < before);
}

#[test]
fn the_same_seed_gives_the_same_weights() {
    let dir = tempfile::tempdir().unwrap();
    let synth = SynthConfig {
        sequences: 9,
        frames: 60,
        seed: 1,
        ..SynthConfig::default()
    };
    generate(&synth, dir.path(), false, &|| {}).unwrap();
    let (train, _) = window_sets(dir.path());
    let config = TrainConfig {
        model: H2ocaConfig {
            d_model: 16,
            heads: 2,
            feed_forward: 32,
            ..H2ocaConfig::default()
        },
        batch_size: 32,
        learning_rate: 1e-3,
        seed: 3,
        ..TrainConfig::default()
    };
    let device = Device::flex();
    let weights = |seed: u64| {
        let mut t = trainer(
            TrainConfig {
                seed,
                ..config.clone()
            },
            Normaliser::fit(&train),
            &device,
        );
        t.epoch(&train, |_, _| {});
        t.model()
            .mlp_output_pose
            .weight
            .val()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap()
    };
    let (a, b, c) = (weights(3), weights(3), weights(4));
    assert_eq!(a, b, "same seed, same weights (dropout included)");
    assert_ne!(a, c);
}
