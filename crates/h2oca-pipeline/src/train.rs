//! Training a network into a run folder, resumably.

use std::path::{Path, PathBuf};
use std::time::Instant;

use h2oca_data::Dataset;
use h2oca_data::human_noise::HumanNoise;
use h2oca_data::load::Copies;
use h2oca_data::normalise::Normaliser;
use h2oca_data::split::{Holdout, SplitPart};
use h2oca_data::windows::{WindowSet, WindowSpec};
use h2oca_model::train::Trainer;
use h2oca_model::{backend, weights};

use crate::body::load_bodies;
use crate::rollout::rollout_windows;
use crate::run::{EpochRow, Members, RunConfig, RunFolder};
use crate::selection::select_if_stale;
use crate::{PipelineError, Progress, Result, output_folder};

/// How a training starts.
#[derive(Debug, Clone)]
pub enum Start {
    /// A new run with these settings (the folder must not hold one).
    New(Box<RunConfig>),
    /// Go on from the run's newest checkpoint, with its own settings; `epochs` may extend it.
    Resume { epochs: Option<usize> },
}

/// What to train: a dataset, a run folder, how it starts, the device's name.
#[derive(Debug, Clone)]
pub struct TrainSettings {
    pub data: PathBuf,
    pub out: PathBuf,
    pub start: Start,
    pub device: String,
}

/// What a training did.
#[derive(Debug, Clone, PartialEq)]
pub struct Trained {
    pub epochs: usize,
    /// The best epoch (from 1; 0 when none was trained) and its validation loss.
    pub best_epoch: usize,
    pub best_validation: Option<f64>,
    pub model: PathBuf,
}

impl RunConfig {
    /// The configuration, checked; `origin` names where it came from in the error.
    pub fn validated(self, origin: &str) -> Result<Self> {
        let refused = |why: String| PipelineError::ModelSettings {
            origin: origin.to_string(),
            why,
        };
        self.train
            .model
            .validate()
            .map_err(|why| refused(why.to_string()))?;
        if self.ensemble == 0 {
            return Err(refused(
                "ensemble = 0: an ensemble has at least one network".to_string(),
            ));
        }
        if self.train.lagged_copies.contains(&0) {
            return Err(refused(format!(
                "lagged_copies = {:?}: each lag is a number of frames, at least 1",
                self.train.lagged_copies
            )));
        }
        Ok(self)
    }

    /// Ensemble member `k`'s settings (from 1): these, with its own seed.
    pub fn member(&self, k: usize) -> Self {
        let mut member = self.clone();
        member.ensemble = 1;
        member.train.seed = self.train.seed.wrapping_add(k as u64);
        member
    }
}

/// The windows of one part of the split, as the run's settings cut them.
fn split_windows(
    data: &Dataset,
    run: &RunConfig,
    part: SplitPart,
    progress: Progress,
) -> Result<WindowSet> {
    let bodies = load_bodies(&run.body)?;
    let names: Vec<String> = data
        .sequence_names()
        .into_iter()
        .filter(|n| data.split_part(n) == part)
        .collect();
    let spec = WindowSpec {
        width: run.train.model.window,
        masked: run.train.model.masked,
        stride: 1,
    };
    // Copies teach the training split only: validation scores the sequences as they are.
    let copies = match part {
        SplitPart::Train => Copies {
            lags: run.train.lagged_copies.clone(),
            noise: run
                .train
                .noisy_late_copies
                .then(|| (HumanNoise::regressor(), run.train.seed)),
        },
        _ => Copies::default(),
    };
    let loaded = h2oca_data::load::windows(
        data,
        &names,
        &bodies,
        &run.cameras,
        &copies,
        run.encoding,
        spec,
    )?;
    for p in &loaded.problems {
        progress.warn(p);
    }
    Ok(loaded.set)
}

/// What a holdout names, in words (the default when it names nothing).
fn held_out(holdout: &Holdout) -> String {
    let default = Holdout::behave();
    let (h, how) = if holdout.is_empty() {
        (
            &default,
            "BEHAVE's default; [validation] in the run's settings or --val-dates and --val-subjects choose",
        )
    } else {
        (holdout, "as the run's settings say")
    };
    let named: Vec<&str> = h
        .dates
        .iter()
        .chain(&h.subjects)
        .map(String::as_str)
        .collect();
    format!("{}: {how}", named.join(", "))
}

/// The training and validation windows of the dataset at `path` as `run` cuts them, its
/// validation holdout taken out of the training split.
pub fn training_windows(
    path: &Path,
    run: &RunConfig,
    progress: Progress,
) -> Result<(WindowSet, WindowSet)> {
    let data = validation_dataset(path, run, progress)?;
    let train = split_windows(&data, run, SplitPart::Train, progress)?;
    let val = split_windows(&data, run, SplitPart::Val, progress)?;
    Ok((train, val))
}

/// The dataset at `path` with the run's validation sequences held out of its training split.
pub fn validation_dataset(path: &Path, run: &RunConfig, progress: Progress) -> Result<Dataset> {
    let mut data = Dataset::open(path)?;
    if let Some(split) = &data.split {
        let held = split.holding_out(&run.validation);
        if held.val.len() > split.val.len() {
            progress.note(format_args!(
                "validation: {} training sequences held out ({})",
                held.val.len() - split.val.len(),
                held_out(&run.validation)
            ));
        }
        data.split = Some(held);
    }
    Ok(data)
}

/// How long a training is expected to take on this machine.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    pub epochs_left: usize,
    pub seconds: f64,
}

/// Windows each strategy is timed on: two chained steps' worth at the run's batch size.
fn probe_windows(run: &RunConfig) -> usize {
    2 * run.train.batch_size * run.train.chain_length.max(1)
}

/// Times one epoch of each strategy `run` still has to train with (epochs `done..`) over the
/// first windows of `train`, and a validation pass over them, and scales both to the whole
/// split: the seconds the rest of the training should take on this machine.
pub fn estimate(
    train: &WindowSet,
    val: &WindowSet,
    run: &RunConfig,
    done: usize,
) -> Result<Estimate> {
    let epochs: Vec<usize> = (done..run.train.epochs).collect();
    if epochs.is_empty() || train.is_empty() {
        return Ok(Estimate {
            epochs_left: epochs.len(),
            seconds: 0.0,
        });
    }
    let device = backend::device("cpu")?;
    let probe = train.first(probe_windows(run));
    let mut trainer = Trainer::new(run.train.clone(), Normaliser::fit(&probe), &device);
    let per_window = |seconds: f64| seconds / probe.len() as f64;
    let mut seconds = 0.0;
    let mut timed: Vec<(h2oca_model::train::Strategy, f64)> = Vec::new();
    for &epoch in &epochs {
        let strategy = run.train.strategy_at(epoch);
        let cost = match timed.iter().find(|(s, _)| *s == strategy) {
            Some((_, cost)) => *cost,
            None => {
                trainer.state.epochs_done = epoch;
                let started = Instant::now();
                trainer
                    .epoch(&probe, |_, _| {})
                    .map_err(|why| PipelineError::TrainingStopped {
                        why,
                        kept: String::new(),
                    })?;
                let cost = per_window(started.elapsed().as_secs_f64());
                timed.push((strategy, cost));
                cost
            }
        };
        seconds += cost * train.len() as f64;
    }
    if !val.is_empty() {
        let started = Instant::now();
        trainer.evaluate(&probe);
        seconds += per_window(started.elapsed().as_secs_f64()) * (val.len() * epochs.len()) as f64;
    }
    Ok(Estimate {
        epochs_left: epochs.len(),
        seconds,
    })
}

/// Trains on the dataset's training split, validating on its validation split (never the
/// test split), into the run folder: `config.toml`, `normaliser.json`, `history.csv`, the best
/// epoch's `model.safetensors` and a checkpoint per epoch; an ensemble's other members, each a
/// run folder of its own, in `members/k`. An interrupted run resumed ends with the weights it
/// would have had.
pub fn train(settings: &TrainSettings, progress: Progress) -> Result<Trained> {
    // The members read the same windows: they are loaded once.
    let mut windows = None;
    let (trained, run) = train_network(settings, &mut windows, progress)?;
    let folder = RunFolder::new(&settings.out);
    for k in 1..run.ensemble {
        let member = folder.member(k);
        let start = if member.exists() {
            Start::Resume {
                epochs: Some(run.train.epochs),
            }
        } else {
            Start::New(Box::new(run.member(k)))
        };
        progress.note(format_args!(
            "ensemble member {} of {} in {}",
            k + 1,
            run.ensemble,
            member.path().display()
        ));
        let settings = TrainSettings {
            out: member.path().to_path_buf(),
            start,
            ..settings.clone()
        };
        train_network(&settings, &mut windows, progress)?;
    }
    if run.members == Members::BestOnValidation {
        select_if_stale(&settings.data, &settings.out, progress)?;
    }
    Ok(trained)
}

/// [`train`] of one network, and the run's settings; `windows` the training and validation
/// windows, loaded if `None`.
fn train_network(
    settings: &TrainSettings,
    windows: &mut Option<(WindowSet, WindowSet)>,
    progress: Progress,
) -> Result<(Trained, RunConfig)> {
    let device = backend::device(&settings.device)?;
    let folder = RunFolder::new(&settings.out);
    let (run, resume_from) = match &settings.start {
        Start::Resume { epochs } => {
            let mut run = folder.config()?;
            if let Some(e) = epochs {
                run.train.epochs = *e;
            }
            (run, folder.newest_checkpoint())
        }
        Start::New(run) => {
            if folder.exists() {
                return Err(PipelineError::unusable(
                    &settings.out,
                    "already holds a run: pass --resume to go on with it, or choose another --out",
                ));
            }
            (run.as_ref().clone(), None)
        }
    };
    output_folder(&settings.out)?;
    folder.write_config(&run)?;

    if windows.is_none() {
        *windows = Some(training_windows(&settings.data, &run, progress)?);
    }
    let (train, val) = windows.as_ref().expect("loaded above");
    if train.is_empty() {
        return Err(PipelineError::unusable(
            &settings.data,
            format!(
                "the training split has no windows of {} frames (check split.json and --cameras)",
                run.train.model.window
            ),
        ));
    }
    if val.is_empty() {
        progress.warn(
            "the validation split has no windows: the best model is the one with the lowest \
             training loss",
        );
    }
    let mut history = Vec::new();
    let mut trainer = match &resume_from {
        Some(dir) => {
            let mut t = Trainer::resume(dir, &device)?;
            t.config.epochs = run.train.epochs;
            let done = t.state.epochs_done;
            history = folder.history()?;
            history.retain(|r| r.epoch <= done);
            progress.note(format_args!(
                "resuming {} after epoch {done}",
                settings.out.display()
            ));
            t
        }
        None => {
            if matches!(settings.start, Start::Resume { .. }) {
                progress.note(format_args!(
                    "no checkpoint in {}: starting from the beginning",
                    settings.out.display()
                ));
            }
            Trainer::new(run.train.clone(), Normaliser::fit(train), &device)
        }
    };
    trainer.normaliser.save(&folder.normaliser_path())?;
    progress.note(format_args!(
        "{} training windows, {} validation windows, {} parameters, {} on {}",
        train.len(),
        val.len(),
        h2oca_model::burn::module::Module::num_params(trainer.model()),
        trainer.model().architecture().name(),
        backend::describe(&settings.device)
    ));

    let bar = progress.bar(
        (run.train.epochs * train.len()) as u64,
        "{msg} [{bar:30}] {percent}% {per_sec} ETA {eta}",
    );
    bar.set_position((trainer.state.epochs_done * train.len()) as u64);
    bar.reset_eta();
    while trainer.state.epochs_done < run.train.epochs {
        let epoch = trainer.state.epochs_done;
        let lr = trainer.learning_rate();
        let started = Instant::now();
        let with_rollouts;
        let windows = if run
            .train
            .rollouts_from_epoch
            .is_some_and(|from| epoch >= from)
        {
            let inputs = weights::Inputs {
                encoding: run.encoding,
                normaliser: trainer.normaliser.clone(),
            };
            let rollouts =
                rollout_windows(&settings.data, &run, trainer.network(), inputs, progress)?;
            bar.inc_length(rollouts.len() as u64);
            let mut set = train.clone();
            set.append(rollouts);
            with_rollouts = set;
            &with_rollouts
        } else {
            train
        };
        let (mut sum, mut steps) = (0.0, 0usize);
        let train_loss = trainer.epoch(windows, |windows, loss| {
            sum += loss;
            steps += 1;
            bar.set_message(format!(
                "epoch {}/{} loss {:.3e}",
                epoch + 1,
                run.train.epochs,
                sum / steps as f64
            ));
            bar.inc(windows as u64);
        });
        let train_loss = train_loss.map_err(|why| {
            bar.abandon();
            let kept = folder
                .newest_checkpoint()
                .map(|p| format!("; the last good checkpoint is {}", p.display()))
                .unwrap_or_default();
            PipelineError::TrainingStopped { why, kept }
        })?;
        let validation = (!val.is_empty()).then(|| trainer.evaluate(val));
        let improved = trainer.end_epoch(validation.unwrap_or(train_loss));
        if improved {
            let inputs = weights::Inputs {
                encoding: run.encoding,
                normaliser: trainer.normaliser.clone(),
            };
            weights::save(&trainer.network(), Some(&inputs), &folder.model_path())?;
        }
        history.push(EpochRow {
            epoch: epoch + 1,
            train_loss,
            validation_loss: validation,
            lr,
            seconds: started.elapsed().as_secs_f64(),
        });
        folder.write_history(&history)?;
        trainer.save_checkpoint(&folder.checkpoint_dir(epoch + 1))?;
        folder.prune_checkpoints()?;
        progress.above(
            &bar,
            format_args!(
                "epoch {}: train {train_loss:.4e}, validation {}{}",
                epoch + 1,
                validation.map(|v| format!("{v:.4e}")).unwrap_or("-".into()),
                if improved { " (best)" } else { "" }
            ),
        );
    }
    bar.finish_and_clear();
    let trained = Trained {
        epochs: run.train.epochs,
        best_epoch: trainer.state.best_epoch.map(|e| e + 1).unwrap_or(0),
        best_validation: trainer.state.best_validation,
        model: folder.model_path(),
    };
    Ok((trained, run))
}

/// Trains `config` into `out`, or resumes the run already there (an interrupted pipeline
/// goes on where it stopped). A run there trained with other settings is refused; one that
/// differs only in how it tracks takes `config`'s tracking settings.
pub fn train_or_resume(
    data: &std::path::Path,
    out: &std::path::Path,
    config: &RunConfig,
    progress: Progress,
) -> Result<Trained> {
    let start = match resumable_run(out, config)? {
        Some(saved) => {
            if saved != *config {
                RunFolder::new(out).write_config(config)?;
                progress.note(format_args!("{}: tracking settings updated", out.display()));
            }
            Start::Resume { epochs: None }
        }
        None => Start::New(Box::new(config.clone())),
    };
    train(
        &TrainSettings {
            data: data.to_path_buf(),
            out: out.to_path_buf(),
            start,
            device: "cpu".into(),
        },
        progress,
    )
}

/// The configuration of the run in `out`, if there is one; an error if it was trained with
/// other settings than `config` (a quick recipe and a full one cannot share a folder).
pub fn resumable_run(out: &std::path::Path, config: &RunConfig) -> Result<Option<RunConfig>> {
    let folder = RunFolder::new(out);
    if !folder.exists() {
        return Ok(None);
    }
    let saved = folder.config()?;
    if saved.retracked(config) != *config {
        return Err(PipelineError::unusable(
            out,
            "holds a run trained with other settings (a quick one and a full one?): choose \
             another --out, or remove it",
        ));
    }
    Ok(Some(saved))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_resumes_with_new_tracking_settings_but_not_with_new_training_ones() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        let saved = RunConfig::default();
        assert_eq!(resumable_run(&out, &saved).unwrap(), None);
        std::fs::create_dir_all(&out).unwrap();
        RunFolder::new(&out).write_config(&saved).unwrap();
        assert_eq!(resumable_run(&out, &saved).unwrap(), Some(saved.clone()));

        let mut retuned = saved.clone();
        retuned.train.model.release_dip = 0.7;
        retuned.members = Members::BestOnValidation;
        assert_eq!(resumable_run(&out, &retuned).unwrap(), Some(saved.clone()));
        assert_eq!(saved.retracked(&retuned), retuned);

        let mut retrained = retuned.clone();
        retrained.train.epochs += 1;
        let err = resumable_run(&out, &retrained).unwrap_err().to_string();
        assert!(
            err.contains("run") && err.contains("holds a run trained with other settings"),
            "{err}"
        );
    }
}
