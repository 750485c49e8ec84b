//! The network's shape: parameter count, outputs, masking.

use burn::module::Module;
use burn::prelude::*;
use h2oca_model::{H2ocaConfig, MaskedTokens};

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

#[test]
fn the_original_has_3_712_262_parameters() {
    let device = Device::flex();
    let model = H2ocaConfig::original().init(&device);
    assert_eq!(model.num_params(), 3_712_262);
    // The default adds the anchor inputs' embedding and the heads of the gate and the body
    // gate.
    let added = (9 * 128 + 128) + 2 * (128 * 6 + 6);
    assert_eq!(
        H2ocaConfig::default().init(&device).num_params(),
        3_712_262 + added
    );
    // Every size is a field: a narrower model counts accordingly. Embeddings, heads, then per
    // transformer 2 encoder layers (attention, feed-forward, 2 norms), a norm, 1 decoder layer
    // (2 attentions, feed-forward, 3 norms), a norm.
    let attention = 4 * 16 * 16 + 4 * 16;
    let ff = 16 * 32 + 32 + 32 * 16 + 16;
    let encoder_layer = attention + ff + 2 * 32;
    let decoder_layer = 2 * attention + ff + 3 * 32;
    let transformer = 2 * encoder_layer + 32 + decoder_layer + 32;
    let expected = 2 * (72 * 16 + 16) + 2 * (3 * 16 + 16) + 2 * (16 * 3 + 3) + 2 * transformer;
    assert_eq!(small().init(&device).num_params(), expected);
    // The encoder-only baseline of the original: 1,206,534 (18,688 of them the unused human
    // embeddings).
    assert_eq!(
        H2ocaConfig::default()
            .init_encoder_only(&device)
            .num_params(),
        1_206_534
    );
}

#[test]
fn a_window_costs_90_mflop_forward() {
    // Per transformer and window of 12: 2 encoder layers of 4*12*128^2 + 2*12^2*128 (attention)
    // and 2*12*128*2048 (feed-forward) multiply-adds, a decoder layer with twice the attention;
    // the embeddings and heads; two flops a multiply-add.
    let flops = H2ocaConfig::default().forward_flops();
    assert_eq!(flops, 89_149_440.0);
}

#[test]
fn encoder_only_baseline_sees_only_the_visible_object_frames() {
    let device = Device::flex();
    let model = small().init_encoder_only(&device);
    let ramp: Vec<f32> = (0..2 * 12 * 3).map(|i| (i as f32 * 0.37).sin()).collect();
    let rot = Tensor::<1>::from_floats(ramp.as_slice(), &device).reshape([2, 12, 3]);
    let out = model.forward(rot.clone(), rot.clone());
    assert_eq!(out.rotation.dims(), [2, 12, 3]);
    let hidden = rot
        .clone()
        .slice_assign(s![.., 8..12, ..], Tensor::zeros([2, 4, 3], &device));
    let again = model.forward(hidden.clone(), hidden);
    let diff = (out.rotation - again.rotation)
        .abs()
        .max()
        .into_scalar::<f32>();
    assert!(diff < 1e-6, "{diff}");
}

#[test]
fn masked_object_tokens_do_not_leak_into_the_predictions() {
    for masked_tokens in [MaskedTokens::Zero, MaskedTokens::Position] {
        for residual in [false, true] {
            masked_tokens_do_not_leak(H2ocaConfig {
                masked_tokens,
                residual,
                ..small()
            });
        }
    }
}

fn masked_tokens_do_not_leak(config: H2ocaConfig) {
    let device = Device::flex();
    let model = config.init(&device);
    let b = 3;
    let rand = |d: usize, seed: u64| {
        let data: Vec<f32> = (0..b * 12 * d)
            .map(|i| (((i as u64 * 2654435761 + seed) % 1000) as f32 / 500.0) - 1.0)
            .collect();
        Tensor::<1>::from_floats(data.as_slice(), &device).reshape([b, 12, d])
    };
    let (pose, joints) = (rand(72, 1), rand(72, 2));
    let (rot, trans) = (rand(3, 3), rand(3, 4));
    let out = model.forward(pose.clone(), joints.clone(), rot.clone(), trans.clone());
    assert_eq!(out.rotation.dims(), [b, 12, 3]);
    assert_eq!(out.translation.dims(), [b, 12, 3]);
    let max_diff = |a: Tensor<3>, b: Tensor<3>| (a - b).abs().max().into_scalar::<f32>();
    // Changing the masked frames 8..11 of the object input changes nothing.
    let scribble =
        |x: Tensor<3>| x.slice_assign(s![.., 8..12, ..], Tensor::ones([b, 4, 3], &device) * 9.0);
    let again = model.forward(
        pose.clone(),
        joints.clone(),
        scribble(rot.clone()),
        scribble(trans.clone()),
    );
    assert!(
        max_diff(out.rotation.clone(), again.rotation) < 1e-6,
        "masked tokens leak"
    );
    assert!(
        max_diff(out.translation.clone(), again.translation) < 1e-6,
        "masked tokens leak"
    );
    // But a visible one does matter, and only to its own branch.
    let early =
        |x: Tensor<3>| x.slice_assign(s![.., 0..1, ..], Tensor::ones([b, 1, 3], &device) * 9.0);
    let moved = model.forward(pose, joints, early(rot), trans);
    assert!(
        max_diff(out.rotation, moved.rotation) > 1e-4,
        "visible tokens ignored"
    );
    assert!(
        max_diff(out.translation, moved.translation) < 1e-6,
        "the branches are independent"
    );
}

#[test]
fn a_residual_network_with_silent_heads_predicts_constant_velocity() {
    let device = Device::flex();
    let config = H2ocaConfig {
        residual: true,
        masked_tokens: MaskedTokens::Position,
        ..small()
    };
    let mut model = config.init(&device);
    let silence = |l: burn::nn::Linear| burn::nn::Linear {
        weight: burn::module::Param::from_tensor(l.weight.val().zeros_like()),
        bias: l
            .bias
            .map(|b| burn::module::Param::from_tensor(b.val().zeros_like())),
    };
    model.mlp_output_pose = silence(model.mlp_output_pose);
    model.mlp_output_trans = silence(model.mlp_output_trans);
    let ramp = |d: usize, k: f32| {
        let v: Vec<f32> = (0..2 * 12 * d).map(|i| (i as f32 * k).sin()).collect();
        Tensor::<1>::from_floats(v.as_slice(), &device).reshape([2, 12, d])
    };
    let (rot, trans) = (ramp(3, 0.37), ramp(3, 0.71));
    let out = model.forward(ramp(72, 0.1), ramp(72, 0.2), rot.clone(), trans.clone());
    // Every masked row is the last visible one (frame 7): the offset held, the velocity kept;
    // the visible rows are not predicted (zero).
    for (pred, ctx) in [(out.rotation, rot), (out.translation, trans)] {
        let last = ctx.slice(s![.., 7..8, ..]).expand([2, 4, 3]);
        let masked = pred.clone().slice(s![.., 8..12, ..]);
        let diff = (masked - last).abs().max().into_scalar::<f32>();
        assert!(diff < 1e-6, "{diff}");
        let visible = pred
            .slice(s![.., 0..8, ..])
            .abs()
            .max()
            .into_scalar::<f32>();
        assert_eq!(visible, 0.0);
    }
}

#[test]
fn the_last_layers_computing_some_rows_give_those_rows_of_the_whole() {
    let device = Device::flex();
    device.seed(11);
    let config = small();
    let model = config.init(&device);
    let input = |d: usize, k: f32| {
        let v: Vec<f32> = (0..3 * 12 * d).map(|i| (i as f32 * k).sin()).collect();
        Tensor::<1>::from_floats(v.as_slice(), &device).reshape([3, 12, d])
    };
    let (src, tgt) = (input(16, 0.13), input(16, 0.29));
    let mask = Tensor::<1, Bool>::from_bool(
        TensorData::new(config.decoder_mask.table(12, 4), [144]),
        &device,
    )
    .reshape([12, 12]);
    let t = &model.transformer_model_pose;
    let whole = t.forward(src.clone(), tgt.clone(), Some(mask.clone()));
    for from in [1, 8, 11] {
        let part = t.forward_from(src.clone(), tgt.clone(), Some(mask.clone()), from);
        assert_eq!(part.dims(), [3, 12 - from, 16]);
        let diff = (whole.clone().slice(s![.., from.., ..]) - part)
            .abs()
            .max()
            .into_scalar::<f32>();
        // Fewer rows change the products' summation order: a few f32 ulps at outputs of
        // order 1 (1.1e-6 was seen with unseeded weights); a wrong row would be off by ~1.
        assert!(diff < 1e-5, "from {from}: {diff}");
    }
    let layer = &model.transformer_model_trans.encoder.layers[0];
    let whole = layer.forward(src.clone(), None);
    let part = layer.forward_from(src, None, 8);
    let diff = (whole.slice(s![.., 8.., ..]) - part)
        .abs()
        .max()
        .into_scalar::<f32>();
    assert!(diff < 1e-5, "encoder layer: {diff}");
}

#[test]
fn the_body_gate_reads_the_person_alone() {
    let device = Device::flex();
    let model = H2ocaConfig {
        anchor_inputs: true,
        gate: true,
        body_gate: true,
        ..small()
    }
    .init(&device);
    let b = 2;
    let wave = |d: usize, phase: f32| {
        let data: Vec<f32> = (0..b * 12 * d)
            .map(|i| (i as f32 * 0.31 + phase).sin())
            .collect();
        Tensor::<1>::from_floats(data.as_slice(), &device).reshape([b, 12, d])
    };
    let (pose, joints) = (wave(72, 0.0), wave(72, 1.0));
    let forward = |pose: &Tensor<3>, object: Tensor<3>, anchors: Tensor<3>| {
        model.forward_anchored(
            pose.clone(),
            joints.clone(),
            object.clone(),
            object,
            Some(anchors),
        )
    };
    let out = forward(&pose, wave(3, 2.0), wave(9, 3.0));
    let body = out.body_gate.expect("a body gate");
    assert_eq!(body.dims(), [b, 4, h2oca_data::anchors::ANCHORS]);
    let max_diff = |a: Tensor<3>, b: Tensor<3>| (a - b).abs().max().into_scalar::<f32>();
    // Another object path, visible frames and anchor inputs alike: the gate changes, the
    // body gate does not.
    let other = forward(&pose, wave(3, 5.0), wave(9, 7.0));
    let gate_change = max_diff(out.gate.expect("a gate"), other.gate.expect("a gate"));
    assert!(
        gate_change > 1e-4,
        "the gate reads the object: {gate_change}"
    );
    let body_change = max_diff(body.clone(), other.body_gate.expect("a body gate"));
    assert!(
        body_change < 1e-6,
        "the body gate reads the object: {body_change}"
    );
    // Another person moves it.
    let moved = forward(&wave(72, 4.0), wave(3, 2.0), wave(9, 3.0));
    let body_change = max_diff(body, moved.body_gate.expect("a body gate"));
    assert!(
        body_change > 1e-4,
        "the body gate ignores the person: {body_change}"
    );
    // Without a gate there is no body gate.
    let no_gate = H2ocaConfig {
        body_gate: true,
        ..small()
    }
    .init(&device);
    assert!(no_gate.mlp_output_body_gate.is_none());
}
