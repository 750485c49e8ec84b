//! A training run's folder: its configuration, weights, input normalisation, history and
//! checkpoints.

use std::path::{Path, PathBuf};

use h2oca_data::calib::Cameras;
use h2oca_data::coords::Encoding;
use h2oca_data::split::Holdout;
use h2oca_model::H2ocaConfig;
use h2oca_model::checkpoint;
use h2oca_model::schedule::Schedule;
use h2oca_model::train::{Strategy, TrainConfig, Variant};
use serde::{Deserialize, Serialize};

use crate::{PipelineError, Result};
use h2oca_eval::table::{read_csv, write_csv};

pub const CONFIG_FILE: &str = "config.toml";
pub const MODEL_FILE: &str = "model.safetensors";
pub const NORMALISER_FILE: &str = "normaliser.json";
pub const HISTORY_FILE: &str = "history.csv";
const CHECKPOINTS: &str = "checkpoints";
/// Epoch checkpoints kept (the newest); older ones are removed.
const KEEP_CHECKPOINTS: usize = 2;

/// Everything a run depends on: `RUN/config.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// `builtin`, or an SMPL / SMPL-H .npz, for J0 and the joints.
    pub body: String,
    /// The cameras that view each sequence; all when absent.
    pub cameras: Cameras,
    pub encoding: Encoding,
    pub variant: Variant,
    /// Training sequences held out for validation (BEHAVE's split has no validation list).
    pub validation: Holdout,
    /// Networks trained with these settings, the `k`-th (from 0) with seed `train.seed + k`:
    /// the first in the run folder itself, the others in `members/k`. Tracking averages their
    /// predictions (`h2oca_track::Tracker::with_members`), or takes one (`members`). 1: one
    /// network.
    pub ensemble: usize,
    /// How an ensemble's networks track: all of them voting, or the one that tracked the
    /// validation split best (`crate::selection`).
    pub members: Members,
    pub train: TrainConfig,
}

impl RunConfig {
    /// This run with `asked`'s tracking settings (the ensemble's `members` and the model's
    /// fields that training does not read), which can change without training anew.
    pub fn retracked(&self, asked: &RunConfig) -> RunConfig {
        let mut run = self.clone();
        run.members = asked.members;
        run.train.model = run.train.model.tracking_of(&asked.train.model);
        run
    }
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            body: "builtin".into(),
            cameras: Cameras::All,
            encoding: Encoding::default(),
            variant: Variant::default(),
            validation: Holdout::default(),
            ensemble: 1,
            members: Members::default(),
            train: TrainConfig::default(),
        }
    }
}

/// How the networks of an ensemble track together.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Members {
    /// Every network: their gates multiply (a product of experts), their offsets average.
    #[default]
    Vote,
    /// The network with the highest recursive ADD AUC on the validation split, clean and
    /// regressor-like input averaged, chosen after training (`selection.json`).
    BestOnValidation,
}

/// A named recipe (`h2oca train --preset`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// The thesis's (§4.1): the original network trained in two stages (teacher-forced, then
    /// chains of 12 windows) with AdamW under a cyclic rate from 1e-7 to 1e-4, feed-forward
    /// 2048, on camera 3 alone (the camera its evaluation scores).
    Thesis,
    /// What the original's `H2O_CA.py` runs: the original network, teacher-forced at a constant
    /// 1e-4 for 20 epochs, on camera 1 (its training default), without the late copies.
    Original,
}

impl RunConfig {
    /// The settings of `preset`; everything it does not name keeps its default.
    pub fn preset(preset: Preset) -> Self {
        let mut run = Self::default();
        run.train.model = H2ocaConfig::original();
        run.train.lagged_copies = Vec::new();
        match preset {
            Preset::Thesis => {
                run.train.strategy = Strategy::TwoStage;
                run.train.chain_length = 12;
                run.train.learning_rate = 1e-4;
                run.train.schedule = Schedule::Cyclic {
                    base_lr: 1e-7,
                    half_cycle_steps: 2000,
                };
                run.cameras = Cameras::Only(vec![3]);
            }
            Preset::Original => run.cameras = Cameras::Only(vec![1]),
        }
        run
    }

    /// A configuration file (TOML, as a run's config.toml; missing fields take defaults).
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| PipelineError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// `text`, read from `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        toml::from_str(text).map_err(|source| PipelineError::Config {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// One row of `history.csv` (`epoch` counts from 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochRow {
    pub epoch: usize,
    pub train_loss: f64,
    pub validation_loss: Option<f64>,
    pub lr: f64,
    pub seconds: f64,
}

/// A run folder, as `h2oca train` writes it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunFolder {
    root: PathBuf,
}

impl RunFolder {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    pub fn path(&self) -> &Path {
        &self.root
    }

    pub fn config_path(&self) -> PathBuf {
        self.root.join(CONFIG_FILE)
    }

    /// The best epoch's weights.
    pub fn model_path(&self) -> PathBuf {
        self.root.join(MODEL_FILE)
    }

    pub fn normaliser_path(&self) -> PathBuf {
        self.root.join(NORMALISER_FILE)
    }

    pub fn history_path(&self) -> PathBuf {
        self.root.join(HISTORY_FILE)
    }

    /// Whether a run was started here (its configuration was written).
    pub fn exists(&self) -> bool {
        self.config_path().is_file()
    }

    /// The run folder of ensemble member `k` (from 1; member 0 is this one).
    pub fn member(&self, k: usize) -> RunFolder {
        RunFolder::new(self.root.join("members").join(k.to_string()))
    }

    /// Ensemble member `k`'s weights (0: this run's own).
    pub fn member_model_path(&self, k: usize) -> PathBuf {
        if k == 0 {
            self.model_path()
        } else {
            self.member(k).model_path()
        }
    }

    pub fn config(&self) -> Result<RunConfig> {
        RunConfig::load(&self.config_path())
    }

    pub fn write_config(&self, config: &RunConfig) -> Result<()> {
        let text = toml::to_string(config).expect("a run configuration serialises");
        Ok(h2oca_io::write_text(&self.config_path(), &text)?)
    }

    /// The epochs trained so far.
    pub fn history(&self) -> Result<Vec<EpochRow>> {
        Ok(read_csv(
            &self.history_path(),
            "epoch,train_loss,validation_loss,lr,seconds",
        )?)
    }

    pub fn write_history(&self, rows: &[EpochRow]) -> Result<()> {
        Ok(write_csv(&self.history_path(), rows)?)
    }

    /// The seconds the run's epochs took, by its history.
    /// The seconds its epochs took, by its history (an ensemble's members' included).
    pub fn training_seconds(&self) -> Result<f64> {
        let mut seconds: f64 = self.history()?.iter().map(|r| r.seconds).sum();
        let ensemble = if self.exists() {
            self.config()?.ensemble
        } else {
            1
        };
        for k in 1..ensemble {
            let member = self.member(k);
            if member.exists() {
                seconds += member.training_seconds()?;
            }
        }
        Ok(seconds)
    }

    /// The checkpoint written after `epoch` (counting from 1).
    pub fn checkpoint_dir(&self, epoch: usize) -> PathBuf {
        self.root
            .join(CHECKPOINTS)
            .join(format!("epoch-{epoch:04}"))
    }

    /// The newest complete checkpoint (one whose state file was written).
    pub fn newest_checkpoint(&self) -> Option<PathBuf> {
        let mut dirs: Vec<PathBuf> = std::fs::read_dir(self.root.join(CHECKPOINTS))
            .ok()?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join(checkpoint::STATE_FILE).is_file())
            .collect();
        dirs.sort();
        dirs.pop()
    }

    /// Removes all but the newest `KEEP_CHECKPOINTS` epoch checkpoints.
    pub fn prune_checkpoints(&self) -> Result<()> {
        let folder = self.root.join(CHECKPOINTS);
        let entries = std::fs::read_dir(&folder).map_err(|source| PipelineError::Read {
            path: folder.clone(),
            source,
        })?;
        let mut dirs: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("epoch-"))
            })
            .collect();
        dirs.sort();
        for old in dirs.iter().rev().skip(KEEP_CHECKPOINTS) {
            std::fs::remove_dir_all(old).map_err(|source| PipelineError::File {
                path: old.clone(),
                source,
            })?;
        }
        Ok(())
    }
}

/// The weights a model argument names: a run folder's model file, or the file itself.
pub fn model_file(path: &Path) -> PathBuf {
    if path.is_dir() {
        RunFolder::new(path).model_path()
    } else {
        path.to_path_buf()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_presets_are_the_thesis_recipe_and_the_original_run() {
        let thesis = RunConfig::preset(Preset::Thesis);
        assert_eq!(thesis.train.model, H2ocaConfig::original());
        assert_eq!(thesis.train.model.feed_forward, 2048);
        assert_eq!(thesis.train.strategy, Strategy::TwoStage);
        assert_eq!(thesis.train.chain_length, 12);
        assert_eq!(
            thesis.train.schedule,
            Schedule::Cyclic {
                base_lr: 1e-7,
                half_cycle_steps: 2000
            }
        );
        assert_eq!(thesis.train.learning_rate, 1e-4);
        assert_eq!(thesis.cameras, Cameras::Only(vec![3]));
        assert!(thesis.train.lagged_copies.is_empty());
        let original = RunConfig::preset(Preset::Original);
        assert_eq!(original.train.model, H2ocaConfig::original());
        assert_eq!(original.train.strategy, Strategy::TeacherForced);
        assert_eq!(original.train.schedule, Schedule::Constant);
        assert_eq!(
            (original.train.epochs, original.train.learning_rate),
            (20, 1e-4)
        );
        assert_eq!(original.cameras, Cameras::Only(vec![1]));
        // Both survive the round trip through a run's config.toml.
        for run in [thesis, original] {
            let text = toml::to_string(&run).unwrap();
            assert_eq!(
                RunConfig::parse(&text, Path::new("config.toml")).unwrap(),
                run
            );
        }
    }

    #[test]
    fn history_round_trips_exactly_and_bad_rows_name_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let run = RunFolder::new(dir.path());
        let rows = vec![
            EpochRow {
                epoch: 1,
                train_loss: 0.1 + 0.2,
                validation_loss: None,
                lr: 5e-4,
                seconds: 1.25,
            },
            EpochRow {
                epoch: 2,
                train_loss: 1.0 / 3.0,
                validation_loss: Some(2.5e-7),
                lr: 1e-7,
                seconds: 0.0,
            },
        ];
        run.write_history(&rows).unwrap();
        assert_eq!(run.history().unwrap(), rows);
        assert_eq!(run.training_seconds().unwrap(), 1.25);
        let text = std::fs::read_to_string(run.history_path()).unwrap();
        assert!(text.starts_with("epoch,train_loss,validation_loss,lr,seconds\n"));

        std::fs::write(run.history_path(), format!("{text}3,x,,1,1\n")).unwrap();
        let err = run.history().unwrap_err().to_string();
        assert!(
            err.ends_with(
                "history.csv: line 4: expected epoch,train_loss,validation_loss,lr,seconds"
            ),
            "{err}"
        );
    }

    #[test]
    fn only_the_newest_checkpoints_are_kept() {
        let dir = tempfile::tempdir().unwrap();
        let run = RunFolder::new(dir.path());
        for epoch in 1..=4 {
            let d = run.checkpoint_dir(epoch);
            std::fs::create_dir_all(&d).unwrap();
            if epoch < 4 {
                std::fs::write(d.join(checkpoint::STATE_FILE), "{}").unwrap();
            }
        }
        // Epoch 4's state was never written: it is not complete.
        assert_eq!(run.newest_checkpoint(), Some(run.checkpoint_dir(3)));
        run.prune_checkpoints().unwrap();
        let left: Vec<bool> = (1..=4).map(|e| run.checkpoint_dir(e).is_dir()).collect();
        assert_eq!(left, [false, false, true, true]);
    }
}
