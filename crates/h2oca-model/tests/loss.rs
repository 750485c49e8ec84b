//! Loss values on hand-computed inputs.

use burn::prelude::*;
use h2oca_model::Prediction;
use h2oca_model::loss::{LossConfig, LossFrames, RotationLoss, rodrigues, six_d};

fn tensor3(values: &[f32], dims: [usize; 3], device: &Device) -> Tensor<3> {
    Tensor::<1>::from_floats(values, device).reshape(dims)
}

fn scalar(t: Tensor<1>) -> f64 {
    f64::from(t.into_scalar::<f32>())
}

#[test]
fn rodrigues_and_the_original_flattening() {
    let device = Device::flex();
    let v = Tensor::<1>::from_floats([0.0f32, 0.0, 0.5, 0.0, 0.0, 0.0], &device).reshape([2, 3]);
    let d: Vec<f32> = six_d(rodrigues(v)).into_data().try_to_vec::<f32>().unwrap();
    let (c, s) = (0.5f32.cos(), 0.5f32.sin());
    let want = [c, -s, s, c, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0];
    for (a, b) in d.iter().zip(want) {
        assert!((a - b).abs() < 1e-6, "{d:?}");
    }
}

#[test]
fn losses_match_hand_computation() {
    let device = Device::flex();
    // One window of 12 frames; the target offset of frame 8 turns 0.5 rad about z and moves
    // (1, 2, 3); frames 9-11 are zero; the prediction is zero everywhere.
    let mut rot = vec![0.0f32; 36];
    let mut trans = vec![0.0f32; 36];
    rot[8 * 3 + 2] = 0.5;
    trans[8 * 3..8 * 3 + 3].copy_from_slice(&[1.0, 2.0, 3.0]);
    let zeros = Prediction {
        rotation: Tensor::zeros([1, 12, 3], &device),
        translation: Tensor::zeros([1, 12, 3], &device),
        gate: None,
        body_gate: None,
    };
    let (c, s) = (0.5f64.cos(), 0.5f64.sin());
    let six = (2.0 * (1.0 - c).powi(2) + 2.0 * s * s) / 6.0;
    let target = |v: &[f32]| tensor3(v, [1, 12, 3], &device);

    let next4 = LossConfig::default().loss(&zeros, target(&rot), target(&trans), 4);
    assert!((scalar(next4.rotation) - six / 4.0).abs() < 1e-6);
    assert!((scalar(next4.translation) - 14.0 / 12.0).abs() < 1e-6);
    assert!((scalar(next4.total) - (six / 4.0 + 14.0 / 12.0)).abs() < 1e-6);

    let next1 = LossConfig {
        frames: LossFrames::NextFrame,
        rotation_weight: 2.0,
        translation_weight: 0.5,
        ..LossConfig::default()
    }
    .loss(&zeros, target(&rot), target(&trans), 4);
    assert!((scalar(next1.rotation) - six).abs() < 1e-6);
    assert!((scalar(next1.translation) - 14.0 / 3.0).abs() < 1e-6);
    assert!((scalar(next1.total) - (2.0 * six + 0.5 * 14.0 / 3.0)).abs() < 1e-5);

    let geodesic = LossConfig {
        rotation: RotationLoss::Geodesic,
        frames: LossFrames::NextFrame,
        ..LossConfig::default()
    }
    .loss(&zeros, target(&rot), target(&trans), 4);
    assert!((scalar(geodesic.rotation) - 0.5).abs() < 1e-4);

    let plain = LossConfig {
        rotation: RotationLoss::AxisAngle,
        ..LossConfig::default()
    }
    .loss(&zeros, target(&rot), target(&trans), 4);
    assert!((scalar(plain.rotation) - 0.25 / 12.0).abs() < 1e-7);
}

#[test]
fn the_gate_loss_weighs_changed_anchors() {
    let device = Device::flex();
    const K: usize = 6;
    // Frame 7 (the last visible) rests; frames 8 and 9 are carried by both hands (3), 10 and 11
    // rest again (0). The logits give each frame's own anchor a logit of k (frame 8 + k).
    let labels = [3usize, 3, 0, 0];
    let mut anchors = vec![0.0f32; 12 * K];
    for t in 0..12 {
        let a = if (8..12).contains(&t) {
            labels[t - 8]
        } else {
            0
        };
        anchors[t * K + a] = 1.0;
    }
    let mut logits = vec![0.0f32; 4 * K];
    for (k, &a) in labels.iter().enumerate() {
        logits[k * K + a] = k as f32;
    }
    let zero = Tensor::zeros([1, 12, 3], &device);
    let prediction = Prediction {
        rotation: zero.clone(),
        translation: zero.clone(),
        gate: Some(tensor3(&logits, [1, 4, K], &device)),
        body_gate: None,
    };
    let config = LossConfig {
        rotation_weight: 0.0,
        translation_weight: 0.0,
        ..LossConfig::default()
    };
    let losses = config.loss_with_anchors(
        &prediction,
        zero.clone(),
        zero,
        Some(tensor3(&anchors, [1, 12, K], &device)),
        4,
    );
    let ce = |k: usize| -((k as f64).exp() / ((k as f64).exp() + (K - 1) as f64)).ln();
    let w = config.gate_change_weight;
    let want = (w * ce(0) + w * ce(1) + ce(2) + ce(3)) / (2.0 * w + 2.0);
    let got = scalar(losses.gate.expect("a gate term"));
    assert!((got - want).abs() < 1e-5, "{got} {want}");
    assert!((scalar(losses.total) - want).abs() < 1e-5);
    assert!(losses.body_gate.is_none());
    // A body gate's term is the same cross-entropy of its own logits, added alike: here the
    // uniform logits, ln K a frame.
    let with_body = Prediction {
        body_gate: Some(Tensor::zeros([1, 4, K], &device)),
        ..prediction
    };
    let losses = config.loss_with_anchors(
        &with_body,
        Tensor::zeros([1, 12, 3], &device),
        Tensor::zeros([1, 12, 3], &device),
        Some(tensor3(&anchors, [1, 12, K], &device)),
        4,
    );
    let body = scalar(losses.body_gate.expect("a body gate term"));
    assert!((body - (K as f64).ln()).abs() < 1e-5, "{body}");
    assert!((scalar(losses.total) - want - body).abs() < 1e-5);
}
