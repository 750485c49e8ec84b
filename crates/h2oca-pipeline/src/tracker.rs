//! Trained networks loaded for tracking or for raw inference.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use h2oca_data::template::{is_known_object, load_template};
use h2oca_model::burn::prelude::Device;
use h2oca_model::train::Trainer;
use h2oca_model::weights::{self, ModelSource};
use h2oca_model::{Network, backend};
use h2oca_track::Tracker;
use h2oca_track::server::{ObjectCheck, UnknownObject};

use crate::run::{Members, RunFolder, model_file};
use crate::selection::Selection;
use crate::{PipelineError, Result};

/// A trained network and its inputs' preparation, from a run folder or its model file.
/// A run folder of an ensemble (`ensemble` in its config.toml) tracks with all its members
/// voting, or with the one its selection chose (`members`). A run folder's config.toml says
/// how the tracker reads the gate (`H2ocaConfig::tracking_of`), so that an edit of those
/// settings takes effect without training again; a model file's own record says it alone.
pub fn load_tracker(path: &Path, device_name: &str) -> Result<Tracker> {
    let device = backend::device(device_name)?;
    let folder = RunFolder::new(path);
    if !(path.is_dir() && folder.exists()) {
        return network_tracker(&model_file(path), &device);
    }
    let config = folder
        .config()?
        .validated(&folder.config_path().display().to_string())?;
    let settings = &config.train.model;
    let load = |file: &Path| {
        load_with_inputs(file, &device)
            .map(|(network, inputs)| (network.tracked_as(settings), inputs))
    };
    let ensemble = config.ensemble;
    let chosen = config.members == Members::BestOnValidation && ensemble > 1;
    let first = if chosen {
        Selection::read(path)?.chosen
    } else {
        0
    };
    let (network, inputs) = load(&folder.member_model_path(first))?;
    let tracker = Tracker::new(network, inputs)?;
    if chosen {
        return Ok(tracker);
    }
    let members = (1..ensemble)
        .map(|k| {
            let file = folder.member_model_path(k);
            if !file.is_file() {
                return Err(PipelineError::unusable(
                    &file,
                    format!(
                        "missing: the run is an ensemble of {ensemble} networks (`ensemble` in \
                         its config.toml) and member {k} has no trained weights; train it with \
                         `h2oca train --resume --data DATA --out {}`",
                        path.display()
                    ),
                ));
            }
            load(&file)
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(tracker.with_members(members)?)
}

/// The tracker of one model file's network.
pub fn network_tracker(file: &Path, device: &Device) -> Result<Tracker> {
    let (network, inputs) = load_with_inputs(file, device)?;
    Ok(Tracker::new(network, inputs)?)
}

/// A model file's network and its inputs' preparation.
fn load_with_inputs(file: &Path, device: &Device) -> Result<(Network, weights::Inputs)> {
    let (network, description) = weights::load(file, device)?;
    let inputs = description.inputs.ok_or_else(|| {
        PipelineError::unusable(
            file,
            "the file does not record how its inputs were made (coordinate system and \
             normalisation); track with a model written by `h2oca train`",
        )
    })?;
    Ok((network, inputs))
}

/// The network a model argument names, for inference: a run folder, a checkpoint folder, or
/// a safetensors file (ours, or a PyTorch `state_dict` of the original, whose attention heads
/// `heads` gives).
pub fn load_network(path: &Path, heads: Option<usize>, device: &Device) -> Result<Network> {
    match ModelSource::find(path)? {
        ModelSource::Checkpoint(dir) => Ok(Trainer::resume(&dir, device)?.network()),
        ModelSource::Weights(file) => {
            let description = weights::describe(&file)?;
            let (network, _) = match heads {
                Some(h) if !description.from_metadata => {
                    let mut config = description.config.clone();
                    config.heads = h;
                    weights::load_with(&file, description.architecture, &config, device)?
                }
                Some(_) => {
                    return Err(PipelineError::unusable(
                        &file,
                        "--heads is for PyTorch state_dicts; this file records its own",
                    ));
                }
                None => weights::load(&file, device)?,
            };
            Ok(network)
        }
    }
}

/// Which objects a streaming server's sessions may track: those with a template in `objects`
/// (a folder in BEHAVE's layout), or BEHAVE's 20 without one.
pub fn object_check(objects: Option<PathBuf>) -> Result<ObjectCheck> {
    match objects {
        None => Ok(Arc::new(|name: &str| {
            if is_known_object(name) {
                Ok(())
            } else {
                Err(UnknownObject::new(
                    name,
                    format!("unknown object `{name}` (not one of BEHAVE's 20)"),
                ))
            }
        })),
        Some(dir) if !dir.is_dir() => Err(PipelineError::unusable(
            &dir,
            "not a folder (--objects expects BEHAVE's objects folder)",
        )),
        Some(dir) => Ok(Arc::new(move |name: &str| {
            load_template(&dir, name)
                .map(|_| ())
                .map_err(|e| UnknownObject::new(name, e.to_string()))
        })),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use h2oca_data::coords::Encoding;
    use h2oca_data::normalise::Normaliser;
    use h2oca_model::{Architecture, H2ocaConfig};

    /// A small network with the default settings, saved as a run folder's weights.
    fn run_folder(dir: &Path) -> RunFolder {
        let config = H2ocaConfig {
            d_model: 8,
            heads: 2,
            feed_forward: 16,
            ..H2ocaConfig::default()
        };
        let network = Network::new(
            Architecture::H2oca,
            &config,
            &backend::device("cpu").unwrap(),
        );
        let inputs = weights::Inputs {
            encoding: Encoding::default(),
            normaliser: Normaliser::identity(),
        };
        let folder = RunFolder::new(dir);
        weights::save(&network, Some(&inputs), &folder.model_path()).unwrap();
        folder
    }

    #[test]
    fn a_run_folders_config_says_how_the_tracker_reads_the_gate() {
        let dir = tempfile::tempdir().unwrap();
        let folder = run_folder(dir.path());
        let edited = "[train.model]\nhindsight = false\ncarry_smoothing = 3\ngrasp_lag = 0\n\
                      release_dip = 0.7\n";
        std::fs::write(folder.config_path(), edited).unwrap();
        let tracker = load_tracker(dir.path(), "cpu").unwrap();
        assert!(!tracker.has_hindsight());
        assert_eq!((tracker.carry_smoothing(), tracker.grasp_lag()), (3, 0));
        assert_eq!(tracker.release_dip(), 0.7);
        // The weights' own record, without the run's config.toml: the defaults they saved.
        let file = load_tracker(&folder.model_path(), "cpu").unwrap();
        assert!(file.has_hindsight());
        assert_eq!((file.carry_smoothing(), file.grasp_lag()), (1, 4));
        assert_eq!(file.release_dip(), h2oca_track::GATE_DIP);
        // An edit out of range is refused, naming the file and the setting.
        std::fs::write(folder.config_path(), "[train.model]\ngrasp_lag = 99\n").unwrap();
        let err = load_tracker(dir.path(), "cpu")
            .err()
            .expect("refused")
            .to_string();
        assert!(
            err.contains("config.toml: [train.model]: grasp_lag 99 (expected at most 8"),
            "{err}"
        );
    }
}
