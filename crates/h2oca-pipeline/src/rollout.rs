//! Rollout copies of the training split (`TrainConfig::rollouts_from_epoch`): the object where
//! the network being trained puts it when it tracks each sequence recursively from its given
//! frames, labelled by what moved the true object.

use std::path::Path;

use h2oca_data::split::SplitPart;
use h2oca_data::view::Track;
use h2oca_data::windows::{WindowSet, WindowSpec};
use h2oca_geometry::RigidTransform;
use h2oca_model::Network;
use h2oca_model::weights::Inputs;
use h2oca_track::{Mode, Tracker};

use crate::body::load_bodies;
use crate::run::RunConfig;
use crate::train::validation_dataset;
use crate::{Progress, Result};

/// The training split of the dataset at `path`, seen from the run's cameras, with the object
/// where `network` tracks it in recursive mode.
pub fn rollout_windows(
    path: &Path,
    run: &RunConfig,
    network: Network,
    inputs: Inputs,
    progress: Progress,
) -> Result<WindowSet> {
    let data = validation_dataset(path, run, Progress::quiet())?;
    let bodies = load_bodies(&run.body)?;
    let names: Vec<String> = data
        .sequence_names()
        .into_iter()
        .filter(|n| data.split_part(n) == SplitPart::Train)
        .collect();
    let spec = WindowSpec {
        width: run.train.model.window,
        masked: run.train.model.masked,
        stride: 1,
    };
    let tracker = Tracker::new(network, inputs)?;
    let track = |tracks: &[Track]| -> Vec<Vec<RigidTransform>> {
        tracker
            .track(tracks, Mode::Recursive)
            .iter()
            .map(|t| (0..t.len()).map(|k| t.pose(k)).collect())
            .collect()
    };
    let loaded = h2oca_data::load::rollout_windows(
        &data,
        &names,
        &bodies,
        &run.cameras,
        run.encoding,
        spec,
        track,
    )?;
    for p in &loaded.problems {
        progress.warn(p);
    }
    Ok(loaded.set)
}
