//! Training checkpoints: everything a run needs to go on exactly where it stopped. One folder
//! per epoch holds the weights (burnpack, which keeps the parameter ids the optimiser state is
//! keyed by), the optimiser's moments, the normalisation statistics and the progress;
//! `state.json` is written last, so a folder without it is an interrupted write.

use std::path::{Path, PathBuf};

use burn::prelude::*;
use burn::store::{BurnpackStore, ModuleSnapshot};
use h2oca_data::normalise::Normaliser;
use serde::{Deserialize, Serialize};

use crate::Network;
use crate::train::{TrainConfig, TrainState, Trainer};

pub const STATE_FILE: &str = "state.json";
const MODEL_FILE: &str = "model.bpk";
const OPTIMIZER_FILE: &str = "optimizer.bpk";
const NORMALISER_FILE: &str = "normaliser.json";

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error(transparent)]
    Io(#[from] h2oca_io::IoError),
    #[error(transparent)]
    Data(#[from] h2oca_data::DataError),
    #[error("{path}: {message}")]
    Content { path: PathBuf, message: String },
}

fn content(path: &Path, message: impl std::fmt::Display) -> CheckpointError {
    CheckpointError::Content {
        path: path.to_path_buf(),
        message: message.to_string(),
    }
}

#[derive(Serialize, Deserialize)]
struct Saved {
    config: TrainConfig,
    state: TrainState,
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), CheckpointError> {
    Ok(h2oca_io::write_atomic(path, |w| {
        std::io::Write::write_all(w, bytes)
    })?)
}

fn read(path: &Path) -> Result<Vec<u8>, CheckpointError> {
    std::fs::read(path).map_err(|e| h2oca_io::IoError::io(path, e).into())
}

impl Trainer {
    /// Writes the checkpoint folder `dir` (created if needed).
    pub fn save_checkpoint(&self, dir: &Path) -> Result<(), CheckpointError> {
        std::fs::create_dir_all(dir).map_err(|e| h2oca_io::IoError::io(dir, e))?;
        let mut store = BurnpackStore::from_bytes(None);
        let model_path = dir.join(MODEL_FILE);
        self.model()
            .save_into(&mut store)
            .map_err(|e| content(&model_path, e))?;
        write(
            &model_path,
            &store.get_bytes().map_err(|e| content(&model_path, e))?,
        )?;
        let optimizer_path = dir.join(OPTIMIZER_FILE);
        let optimizer = self
            .optimizer
            .into_bytes()
            .map_err(|e| content(&optimizer_path, e))?;
        write(&optimizer_path, &optimizer)?;
        self.normaliser.save(&dir.join(NORMALISER_FILE))?;
        let saved = Saved {
            config: self.config.clone(),
            state: self.state.clone(),
        };
        let json = serde_json::to_vec_pretty(&saved).expect("a state serialises");
        write(&dir.join(STATE_FILE), &json)
    }

    /// A trainer as it was when `dir` was saved, on `device` (with autodiff).
    pub fn resume(dir: &Path, device: &Device) -> Result<Self, CheckpointError> {
        let state_path = dir.join(STATE_FILE);
        let saved: Saved = serde_json::from_slice(&read(&state_path)?)
            .map_err(|e| content(&state_path, format!("not a checkpoint state: {e}")))?;
        let normaliser = Normaliser::load(&dir.join(NORMALISER_FILE))?;
        let model_path = dir.join(MODEL_FILE);
        let model_bytes = read(&model_path)?;
        // Checked before the network is built: a forged configuration must not allocate.
        let config = &saved.config.model;
        config
            .validate()
            .map_err(|why| content(&state_path, format!("`config.model`: {why}")))?;
        let least = config.min_parameters(saved.config.architecture);
        if least > model_bytes.len() as u128 {
            return Err(content(
                &model_path,
                format!(
                    "{} bytes cannot hold the {least} or more parameters of the network {} \
                     describes",
                    model_bytes.len(),
                    state_path.display()
                ),
            ));
        }
        let device = device.clone().autodiff();
        let mut model = Network::new(saved.config.architecture, config, &device);
        let mut store = BurnpackStore::from_bytes(Some(
            burn::store::burn_pack::Bytes::from_bytes_vec(model_bytes),
        ));
        let result = model
            .load_from(&mut store)
            .map_err(|e| content(&model_path, e))?;
        if !result.errors.is_empty() || !result.missing.is_empty() || !result.unused.is_empty() {
            return Err(content(
                &model_path,
                format!("does not fit the configured network: {result}"),
            ));
        }
        let mut trainer =
            Trainer::with_model(model, saved.config, normaliser, saved.state, &device);
        let optimizer_path = dir.join(OPTIMIZER_FILE);
        let bytes = burn::store::burn_pack::Bytes::from_bytes_vec(read(&optimizer_path)?);
        trainer.optimizer = trainer
            .optimizer
            .clone()
            .from_bytes(bytes)
            .map_err(|e| content(&optimizer_path, e))?;
        Ok(trainer)
    }
}
