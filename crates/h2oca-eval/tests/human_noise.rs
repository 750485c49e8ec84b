//! The regressor-like noise preset against the figure it is calibrated to: TRACE's mean
//! Chamfer distance of 3.67 cm on BEHAVE (thesis Table A.1), measured on the real sample's
//! motion with the built-in body.

use h2oca_body::builtin;
use h2oca_body::skeleton::pose_for_model;
use h2oca_data::Dataset;
use h2oca_data::fixtures::behave_sample_dir;
use h2oca_data::human_noise::HumanNoise;
use h2oca_data::sequence::Sequence;
use h2oca_eval::metrics::chamfer;

/// The mean Chamfer distance (cm) between the body posed by `a` and by `b`, every 8th frame.
fn mean_chamfer_cm(a: &Sequence, b: &Sequence) -> f64 {
    let model = builtin::model();
    let shaped = model.shape(&a.betas[0]).unwrap();
    let frames: Vec<usize> = (0..a.len()).step_by(8).collect();
    let total: f64 = frames
        .iter()
        .map(|&t| {
            let mesh = |s: &Sequence| {
                let pose = pose_for_model(s.pose(t), model.num_joints()).unwrap();
                model.pose(&shaped, &pose, &s.trans[t]).unwrap().vertices
            };
            chamfer(&mesh(a), &mesh(b))
        })
        .sum();
    100.0 * total / frames.len() as f64
}

#[test]
fn the_regressor_preset_is_as_far_from_the_truth_as_trace() {
    let Some(dir) = behave_sample_dir() else {
        return;
    };
    let data = Dataset::open(&dir).unwrap();
    let name = data.sequence_names().remove(0);
    let clean = data.read_sequence(&name, &mut Vec::new()).unwrap();
    let mut noisy = clean.clone();
    HumanNoise::regressor().apply_to(&mut noisy, 0);
    let cd = mean_chamfer_cm(&clean, &noisy);
    eprintln!("regressor preset: mean Chamfer {cd:.3} cm over {name}");
    assert!((cd - 3.67).abs() < 0.25, "{cd:.3} cm, TRACE's is 3.67 cm");

    // Seeded: the same seed gives the same noise, another seed other noise.
    let mut again = clean.clone();
    HumanNoise::regressor().apply_to(&mut again, 0);
    assert_eq!(again, noisy);
    let mut other = clean.clone();
    HumanNoise::regressor().apply_to(&mut other, 1);
    assert_ne!(other, noisy);
    // No noise, no change.
    let mut same = clean.clone();
    HumanNoise::default().apply_to(&mut same, 0);
    assert_eq!(same, clean);
}
