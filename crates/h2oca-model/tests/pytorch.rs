//! The network against PyTorch: the original `CombinedTrans` at a reduced width, its weights
//! and eval-mode outputs written once by `tests/fixtures/make_pytorch_fixture.py`.

use std::path::{Path, PathBuf};

use burn::prelude::*;
use h2oca_model::weights::{self, WeightsError};
use h2oca_model::{Architecture, H2ocaConfig, Network};
use safetensors::SafeTensors;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// A tensor of the io fixture as f32 values and its shape.
fn io_tensor(io: &SafeTensors, key: &str) -> (Vec<f32>, Vec<usize>) {
    let view = io.tensor(key).unwrap();
    let values = view
        .data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    (values, view.shape().to_vec())
}

fn input(io: &SafeTensors, key: &str, device: &Device) -> Tensor<3> {
    let (values, shape) = io_tensor(io, key);
    Tensor::<1>::from_floats(values.as_slice(), device).reshape([shape[0], shape[1], shape[2]])
}

fn outputs(network: &Network, io: &SafeTensors, device: &Device) -> [Vec<f32>; 2] {
    let out = network.forward(
        input(io, "smpl_pose", device),
        input(io, "smpl_joints", device),
        input(io, "obj_pose", device),
        input(io, "obj_trans", device),
    );
    [out.rotation, out.translation].map(|t| t.into_data().try_to_vec::<f32>().unwrap())
}

/// Largest |ours - theirs| relative to the largest |theirs| of the tensor (the float32
/// rounding of two implementations is relative to the scale of the values, not of each one).
fn relative_error(ours: &[f32], theirs: &[f32]) -> f64 {
    assert_eq!(ours.len(), theirs.len());
    let scale = theirs.iter().fold(0.0f64, |m, &b| m.max((b as f64).abs()));
    let diff = ours
        .iter()
        .zip(theirs)
        .fold(0.0f64, |m, (&a, &b)| m.max((a as f64 - b as f64).abs()));
    diff / scale
}

fn assert_matches_pytorch(network: &Network, device: &Device) {
    let bytes = std::fs::read(fixture("combined_trans_small_io.safetensors")).unwrap();
    let io = SafeTensors::deserialize(&bytes).unwrap();
    let [rotation, translation] = outputs(network, &io, device);
    // The masked frames 8..12 of each window: the rows anything reads (ours computes no
    // others, and gives them as zero).
    let masked = |rows: &[f32]| -> Vec<f32> {
        rows.chunks_exact(12 * 3)
            .flat_map(|window| window[8 * 3..].to_vec())
            .collect()
    };
    for (ours, key) in [(rotation, "out_obj_pose"), (translation, "out_obj_trans")] {
        let (theirs, shape) = io_tensor(&io, key);
        assert_eq!(shape, vec![3, 12, 3]);
        assert_eq!(ours.len(), theirs.len());
        let err = relative_error(&masked(&ours), &masked(&theirs));
        assert!(err < 1e-5, "{key}: relative error {err:e}");
        let visible = ours.chunks_exact(12 * 3).flat_map(|w| &w[..8 * 3]);
        assert!(
            visible.into_iter().all(|&x| x == 0.0),
            "{key}: visible rows"
        );
    }
}

#[test]
fn pytorch_state_dict_loads_and_gives_pytorch_outputs() {
    let device = Device::flex();
    let (network, description) =
        weights::load(&fixture("combined_trans_small.safetensors"), &device).unwrap();
    assert_eq!(description.architecture, Architecture::H2oca);
    assert!(!description.from_metadata);
    let expected = H2ocaConfig {
        d_model: 16,
        feed_forward: 24,
        ..H2ocaConfig::original()
    };
    assert_eq!(description.config, expected);
    assert_eq!(network.num_params(), 16_694);
    assert_matches_pytorch(&network, &device);
}

#[test]
fn export_uses_pytorch_names_and_round_trips() {
    let device = Device::flex();
    let source = fixture("combined_trans_small.safetensors");
    let (network, _) = weights::load(&source, &device).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("exported.safetensors");
    weights::save(&network, None, &out).unwrap();

    // Same keys, shapes and values as the PyTorch file (which PyTorch wrote).
    let (theirs, ours) = (
        std::fs::read(&source).unwrap(),
        std::fs::read(&out).unwrap(),
    );
    let (theirs, ours) = (
        SafeTensors::deserialize(&theirs).unwrap(),
        SafeTensors::deserialize(&ours).unwrap(),
    );
    let mut names = ours.names();
    names.sort();
    let mut expected = theirs.names();
    expected.sort();
    assert_eq!(names, expected);
    for name in names {
        let (a, b) = (ours.tensor(name).unwrap(), theirs.tensor(name).unwrap());
        assert_eq!(a.shape(), b.shape(), "{name}");
        assert_eq!(a.data(), b.data(), "{name}");
    }

    let (reloaded, description) = weights::load(&out, &device).unwrap();
    assert!(description.from_metadata);
    assert_matches_pytorch(&reloaded, &device);
}

#[test]
fn encoder_only_round_trips_with_its_own_names() {
    let device = Device::flex();
    let config = H2ocaConfig {
        d_model: 8,
        heads: 2,
        feed_forward: 16,
        ..H2ocaConfig::default()
    };
    let network = Network::new(Architecture::EncoderOnly, &config, &device);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("encoder.safetensors");
    let inputs = weights::Inputs {
        encoding: h2oca_data::coords::Encoding::default(),
        normaliser: h2oca_data::normalise::Normaliser::original(),
    };
    weights::save(&network, Some(&inputs), &out).unwrap();
    let bytes = std::fs::read(&out).unwrap();
    let file = SafeTensors::deserialize(&bytes).unwrap();
    assert!(
        file.names()
            .contains(&"transformer_model_pose.self_attn.in_proj_weight")
    );
    assert!(file.names().contains(&"mlp_obj_pose.layers.0.weight"));
    let (reloaded, description) = weights::load(&out, &device).unwrap();
    assert_eq!(description.architecture, Architecture::EncoderOnly);
    assert_eq!(description.config, config);
    assert_eq!(description.inputs, Some(inputs));
    let x = || Tensor::<3>::ones([2, 12, 3], &device) * 0.1;
    let h = || Tensor::<3>::zeros([2, 12, 72], &device);
    let a = network.forward(h(), h(), x(), x()).rotation.into_data();
    let b = reloaded.forward(h(), h(), x(), x()).rotation.into_data();
    assert_eq!(a, b);
}

#[test]
fn a_tensor_of_the_wrong_shape_or_a_missing_one_is_named() {
    let device = Device::flex();
    let dir = tempfile::tempdir().unwrap();
    let source = std::fs::read(fixture("combined_trans_small.safetensors")).unwrap();
    let file = SafeTensors::deserialize(&source).unwrap();
    // Drop one tensor and write the rest back.
    let kept: Vec<(String, safetensors::tensor::TensorView)> = file
        .tensors()
        .into_iter()
        .filter(|(k, _)| k != "transformer_model_trans.decoder.norm.weight")
        .collect();
    let path = dir.path().join("partial.safetensors");
    std::fs::write(&path, safetensors::serialize(kept, None).unwrap()).unwrap();
    let err = weights::load(&path, &device).unwrap_err().to_string();
    assert!(err.contains("partial.safetensors"), "{err}");
    assert!(
        err.contains("missing tensors: transformer_model_trans.decoder.norm.weight"),
        "{err}"
    );

    let junk = dir.path().join("junk.safetensors");
    std::fs::write(&junk, b"not a safetensors file at all").unwrap();
    let err = weights::load(&junk, &device).unwrap_err();
    assert!(matches!(err, WeightsError::Format { .. }), "{err}");
    assert!(err.to_string().contains("junk.safetensors"), "{err}");
}

#[test]
fn a_configuration_the_tensors_do_not_hold_is_refused_before_the_network_is_built() {
    let device = Device::flex();
    let dir = tempfile::tempdir().unwrap();
    let source = std::fs::read(fixture("combined_trans_small.safetensors")).unwrap();
    let file = SafeTensors::deserialize(&source).unwrap();
    let config = H2ocaConfig {
        d_model: 16,
        feed_forward: 24,
        ..H2ocaConfig::original()
    };
    let write = |name: &str, config: &H2ocaConfig| {
        let metadata = [(
            weights::CONFIG_KEY.to_string(),
            serde_json::to_string(config).unwrap(),
        )];
        let path = dir.path().join(name);
        let bytes = safetensors::serialize(file.tensors(), Some(metadata.into())).unwrap();
        std::fs::write(&path, bytes).unwrap();
        path
    };
    // The honest metadata loads.
    let (_, description) = weights::load(&write("honest.safetensors", &config), &device).unwrap();
    assert!(description.from_metadata);
    // Sizes that would need terabytes, or a window no network has: named, nothing allocated.
    let forged = [
        (
            H2ocaConfig {
                d_model: 1 << 40,
                ..config.clone()
            },
            "says d_model 1099511627776, the tensors 16",
        ),
        (
            H2ocaConfig {
                heads: 3,
                ..config.clone()
            },
            "3 heads do not divide d_model 16",
        ),
        (
            H2ocaConfig {
                feed_forward: 1 << 40,
                ..config.clone()
            },
            "says feed_forward 1099511627776, the tensors 24",
        ),
        (
            H2ocaConfig {
                window: 1 << 40,
                ..config.clone()
            },
            "window 1099511627776 with 4 masked frames",
        ),
        (
            H2ocaConfig {
                heads: 0,
                ..config.clone()
            },
            "heads must be at least 1",
        ),
    ];
    for (k, (config, expected)) in forged.iter().enumerate() {
        let path = write(&format!("forged{k}.safetensors"), config);
        let err = weights::load(&path, &device).unwrap_err().to_string();
        assert!(err.contains(&format!("forged{k}.safetensors")), "{err}");
        assert!(err.contains(expected), "{err}");
    }
}
