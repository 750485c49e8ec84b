//! The streaming tracker on a 30 s synthetic sequence: start from the first 8 frames, then one
//! object pose per frame of the person, never corrected, and its mean ADD beside holding the
//! object where it started. `cargo run --release -p h2oca-track --example streaming
//! -- [MODEL]`, MODEL a model.safetensors written by `h2oca train` (without one, an untrained
//! network shows the calls; its poses mean nothing).

use h2oca_data::Dataset;
use h2oca_data::normalise::Normaliser;
use h2oca_data::synth::{SynthConfig, generate};
use h2oca_data::view::views;
use h2oca_model::weights::{self, Inputs};
use h2oca_model::{Architecture, H2ocaConfig, Network, backend};
use h2oca_track::Tracker as Network2;
use h2oca_track::stream::{HumanFrame, Model, ObjectPose, StartFrame, Tracker};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let device = backend::device("cpu")?;
    let network = match std::env::args().nth(1) {
        Some(path) => {
            let (network, description) = weights::load(path.as_ref(), &device)?;
            let inputs = description
                .inputs
                .ok_or("the model does not record its inputs")?;
            Network2::new(network, inputs)?
        }
        None => {
            eprintln!("no model given: an untrained network (its poses mean nothing)");
            let network = Network::new(Architecture::H2oca, &H2ocaConfig::default(), &device);
            let inputs = Inputs {
                encoding: Default::default(),
                normaliser: Normaliser::identity(),
            };
            Network2::new(network, inputs)?
        }
    };

    // One synthetic sequence, seen from its first camera.
    let dir = tempfile::tempdir()?;
    let synth = SynthConfig {
        sequences: 1,
        frames: 900,
        ..SynthConfig::default()
    };
    generate(&synth, dir.path(), false, &|| {})?;
    let data = Dataset::open(dir.path())?;
    let body = h2oca_body::builtin::model();
    let seq = data.read_sequence(&data.sequence_names()[0], &mut Vec::new())?;
    let rig = data.rig(&seq.date, &mut Vec::new())?;
    let track = views(&seq, &rig.cameras[..1], &body)?.remove(0);
    let template = data.template(&track.object)?;

    let model = Model::new(network, body);
    let human = |t: usize| HumanFrame {
        pose: track.pose[t],
        betas: track.betas[t],
        trans: track.trans[t],
    };
    let start: Vec<StartFrame> = (0..8)
        .map(|t| StartFrame {
            human: human(t),
            object: ObjectPose {
                rotation: track.object_pose[t].axis_angle(),
                translation: track.object_pose[t].translation,
            },
        })
        .collect();
    let mut tracker = Tracker::new(&model, template.clone(), &start)?;
    // ADD: the mean distance between the template's vertices posed two ways.
    let add = |a: &h2oca_geometry::RigidTransform, b: &h2oca_geometry::RigidTransform| {
        let (pa, pb) = (template.posed(a), template.posed(b));
        pa.iter().zip(&pb).map(|(x, y)| (x - y).norm()).sum::<f64>() / pa.len() as f64
    };
    let (mut total, mut held_still) = (0.0, 0.0);
    for t in 8..track.len() {
        let pose = tracker.push(&human(t))?;
        let error = add(&pose.transform(), &track.object_pose[t]);
        total += error;
        held_still += add(&track.object_pose[7], &track.object_pose[t]);
        if t % 90 == 0 {
            println!(
                "frame {t:3}: translation {:.3?}, ADD {:.1} cm, {} template vertices",
                pose.translation.as_slice(),
                100.0 * error,
                tracker.vertices(&pose).len()
            );
        }
    }
    let frames = (track.len() - 8) as f64;
    println!(
        "{} frames ({:.0} s) tracked from the first 8 alone: mean ADD {:.1} cm (holding the \
         object where it started: {:.1} cm)",
        track.len() - 8,
        frames / 30.0,
        100.0 * total / frames,
        100.0 * held_still / frames
    );
    Ok(())
}
