//! `h2oca train`: train a network on a dataset's training split, validate on its validation
//! split, and keep the run in a folder that can be resumed and repeated.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use h2oca_data::Dataset;
use h2oca_data::coords::Encoding;
use h2oca_data::normalise::Normaliser;
use h2oca_data::split::SplitPart;
use h2oca_data::windows::{WindowSet, WindowSpec};
use h2oca_model::train::{TrainConfig, Trainer, Variant};
use h2oca_model::{backend, checkpoint, weights};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use crate::body::load_model;

pub const CONFIG_FILE: &str = "config.toml";
pub const MODEL_FILE: &str = "model.safetensors";
pub const NORMALISER_FILE: &str = "normaliser.json";
const HISTORY_FILE: &str = "history.csv";
const CHECKPOINTS: &str = "checkpoints";
/// Epoch checkpoints kept (the newest); older ones are removed.
const KEEP_CHECKPOINTS: usize = 2;

#[derive(Clone, Copy, ValueEnum)]
enum VariantArg {
    H2oca,
    NextFrame,
    Chain,
    Encoder,
}

#[derive(Args)]
#[command(
    about = "Train H2O-CA (or a variant) on a dataset",
    long_about = "Train on the dataset's training split and validate on its validation split \
                  (never the test split). RUN gets config.toml (every setting: `--config` it to \
                  repeat the run), normaliser.json (the training split's statistics, applied at \
                  inference), history.csv (epoch, train_loss, validation_loss, lr, seconds), \
                  model.safetensors (the best epoch by validation loss, under the original's \
                  PyTorch key names) and a checkpoint per epoch under checkpoints/. An \
                  interrupted run goes on with --resume and ends with the weights it would have \
                  had. A non-finite loss stops the run; the last good checkpoint stays.",
    after_help = "Examples:\n  \
        h2oca train --data target/synthetic --out runs/first --epochs 5\n  \
        h2oca train --data target/synthetic --out runs/chain --variant chain --cameras 0,1\n  \
        h2oca train --data target/synthetic --out runs/first --resume\n  \
        h2oca train --data target/synthetic --out runs/again --config runs/first/config.toml"
)]
pub struct TrainArgs {
    /// The dataset's root folder.
    #[arg(long)]
    data: PathBuf,
    /// The run folder.
    #[arg(long)]
    out: PathBuf,
    /// A run configuration (TOML, as a run's config.toml); missing fields take their defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// The original's variant: sets the network, loss and strategy it used.
    #[arg(long, value_enum)]
    variant: Option<VariantArg>,
    #[arg(long)]
    epochs: Option<usize>,
    #[arg(long)]
    seed: Option<u64>,
    /// Cameras to train on (comma-separated); all by default.
    #[arg(long, value_delimiter = ',')]
    cameras: Option<Vec<usize>>,
    /// Go on from the newest checkpoint in --out, with its settings (--epochs may extend it).
    #[arg(long)]
    resume: bool,
    /// `cpu`, or a GPU backend built in (`cuda`, `wgpu`).
    #[arg(long, default_value = "cpu")]
    device: String,
}

/// Everything a run depends on: `RUN/config.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// `builtin`, or an SMPL / SMPL-H .npz, for J0 and the joints.
    pub body: String,
    /// The cameras used; all when absent.
    pub cameras: Option<Vec<usize>>,
    pub encoding: Encoding,
    pub variant: Variant,
    pub train: TrainConfig,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            body: "builtin".into(),
            cameras: None,
            encoding: Encoding::default(),
            variant: Variant::default(),
            train: TrainConfig::default(),
        }
    }
}

impl RunConfig {
    pub fn load(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        toml::from_str(&text)
            .with_context(|| format!("{}: not a run configuration", path.display()))
    }
}

/// One row of `history.csv` (`epoch` counts from 1).
#[derive(Debug, Clone, PartialEq)]
struct EpochRow {
    epoch: usize,
    train_loss: f64,
    validation_loss: Option<f64>,
    lr: f64,
    seconds: f64,
}

fn write_history(path: &Path, rows: &[EpochRow]) -> Result<()> {
    let mut text = String::from("epoch,train_loss,validation_loss,lr,seconds\n");
    for r in rows {
        let val = r
            .validation_loss
            .map(|v| format!("{v:e}"))
            .unwrap_or_default();
        text += &format!(
            "{},{:e},{val},{:e},{:.3}\n",
            r.epoch, r.train_loss, r.lr, r.seconds
        );
    }
    Ok(h2oca_io::write_atomic(path, |w| {
        std::io::Write::write_all(w, text.as_bytes())
    })?)
}

fn read_history(path: &Path) -> Result<Vec<EpochRow>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let bad = || {
            format!(
                "{}: line {}: expected epoch,train_loss,validation_loss,lr,seconds",
                path.display(),
                i + 1
            )
        };
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 5 {
            bail!(bad());
        }
        let num = |s: &str| s.parse::<f64>().with_context(bad);
        rows.push(EpochRow {
            epoch: f[0].parse().with_context(bad)?,
            train_loss: num(f[1])?,
            validation_loss: if f[2].is_empty() {
                None
            } else {
                Some(num(f[2])?)
            },
            lr: num(f[3])?,
            seconds: num(f[4])?,
        });
    }
    Ok(rows)
}

fn checkpoint_dir(run: &Path, epoch: usize) -> PathBuf {
    run.join(CHECKPOINTS).join(format!("epoch-{epoch:04}"))
}

/// The newest complete checkpoint of a run (one whose state file was written).
fn newest_checkpoint(run: &Path) -> Option<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(run.join(CHECKPOINTS))
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join(checkpoint::STATE_FILE).is_file())
        .collect();
    dirs.sort();
    dirs.pop()
}

/// Removes all but the newest `KEEP_CHECKPOINTS` epoch checkpoints.
fn prune_checkpoints(run: &Path) -> Result<()> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(run.join(CHECKPOINTS))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("epoch-"))
        })
        .collect();
    dirs.sort();
    for old in dirs.iter().rev().skip(KEEP_CHECKPOINTS) {
        std::fs::remove_dir_all(old).with_context(|| format!("removing {}", old.display()))?;
    }
    Ok(())
}

/// The run's settings: defaults, then `--config`, then `--variant`, then the other flags.
fn settings(args: &TrainArgs) -> Result<RunConfig> {
    let mut run = match &args.config {
        Some(path) => RunConfig::load(path)?,
        None => RunConfig::default(),
    };
    if let Some(v) = args.variant {
        run.variant = match v {
            VariantArg::H2oca => Variant::H2oca,
            VariantArg::NextFrame => Variant::NextFrame,
            VariantArg::Chain => Variant::Chain,
            VariantArg::Encoder => Variant::Encoder,
        };
        run.variant.apply(&mut run.train);
    }
    if let Some(e) = args.epochs {
        run.train.epochs = e;
    }
    if let Some(s) = args.seed {
        run.train.seed = s;
    }
    if let Some(c) = &args.cameras {
        run.cameras = Some(c.clone());
    }
    run.train.model.validate().map_err(|why| {
        let source = args
            .config
            .as_ref()
            .map_or("the defaults".into(), |p| p.display().to_string());
        anyhow::anyhow!("{source}: [train.model]: {why}")
    })?;
    Ok(run)
}

fn split_windows(data: &Dataset, run: &RunConfig, part: SplitPart) -> Result<WindowSet> {
    let model = load_model(&run.body)?;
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
    let loaded = h2oca_data::load::windows(
        data,
        &names,
        &model,
        run.cameras.as_deref(),
        run.encoding,
        spec,
    )?;
    for p in &loaded.problems {
        eprintln!("warning: {p}");
    }
    Ok(loaded.set)
}

pub fn run(args: TrainArgs) -> Result<()> {
    let device = backend::device(&args.device).map_err(anyhow::Error::msg)?;
    let config_path = args.out.join(CONFIG_FILE);
    let (run, resume_from) = if args.resume {
        if args.config.is_some()
            || args.variant.is_some()
            || args.seed.is_some()
            || args.cameras.is_some()
        {
            bail!(
                "with --resume the settings come from {}: drop --config, --variant, --seed and --cameras",
                config_path.display()
            );
        }
        let mut run = RunConfig::load(&config_path)?;
        if let Some(e) = args.epochs {
            run.train.epochs = e;
        }
        (run, newest_checkpoint(&args.out))
    } else {
        if config_path.exists() {
            bail!(
                "{} already holds a run: pass --resume to go on with it, or choose another --out",
                args.out.display()
            );
        }
        (settings(&args)?, None)
    };
    crate::output_folder(&args.out)?;
    let toml = toml::to_string(&run).context("writing the run configuration")?;
    h2oca_io::write_atomic(&config_path, |w| {
        std::io::Write::write_all(w, toml.as_bytes())
    })?;

    let data = Dataset::open(&args.data)?;
    let train = split_windows(&data, &run, SplitPart::Train)?;
    let val = split_windows(&data, &run, SplitPart::Val)?;
    if train.is_empty() {
        bail!(
            "{}: the training split has no windows of {} frames (check split.json and --cameras)",
            args.data.display(),
            run.train.model.window
        );
    }
    if val.is_empty() {
        eprintln!(
            "warning: the validation split has no windows: the best model is the one with the lowest training loss"
        );
    }
    let mut history = Vec::new();
    let mut trainer = match &resume_from {
        Some(dir) => {
            let mut t = Trainer::resume(dir, &device)?;
            t.config.epochs = run.train.epochs;
            let done = t.state.epochs_done;
            history = read_history(&args.out.join(HISTORY_FILE))?;
            history.retain(|r| r.epoch <= done);
            eprintln!("resuming {} after epoch {done}", args.out.display());
            t
        }
        None => {
            if args.resume {
                eprintln!(
                    "no checkpoint in {}: starting from the beginning",
                    args.out.display()
                );
            }
            let normaliser = Normaliser::fit(&train);
            Trainer::new(run.train.clone(), normaliser, &device)
        }
    };
    trainer.normaliser.save(&args.out.join(NORMALISER_FILE))?;
    eprintln!(
        "{} training windows, {} validation windows, {} parameters, {} on {}",
        train.len(),
        val.len(),
        h2oca_model::burn::module::Module::num_params(trainer.model()),
        trainer.model().architecture().name(),
        backend::describe(&args.device)
    );

    let bar = ProgressBar::new((run.train.epochs * train.len()) as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {percent}% {per_sec} ETA {eta}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar.set_position((trainer.state.epochs_done * train.len()) as u64);
    bar.reset_eta();
    while trainer.state.epochs_done < run.train.epochs {
        let epoch = trainer.state.epochs_done;
        let lr = trainer.learning_rate();
        let started = Instant::now();
        let (mut sum, mut steps) = (0.0, 0usize);
        let train_loss = trainer.epoch(&train, |windows, loss| {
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
        let train_loss = match train_loss {
            Ok(l) => l,
            Err(e) => {
                bar.abandon();
                let kept = newest_checkpoint(&args.out)
                    .map(|p| format!("; the last good checkpoint is {}", p.display()))
                    .unwrap_or_default();
                bail!("{e}{kept}");
            }
        };
        let validation = (!val.is_empty()).then(|| trainer.evaluate(&val));
        let improved = trainer.end_epoch(validation.unwrap_or(train_loss));
        if improved {
            let inputs = weights::Inputs {
                encoding: run.encoding,
                normaliser: trainer.normaliser.clone(),
            };
            weights::save(
                &trainer.network(),
                Some(&inputs),
                &args.out.join(MODEL_FILE),
            )?;
        }
        history.push(EpochRow {
            epoch: epoch + 1,
            train_loss,
            validation_loss: validation,
            lr,
            seconds: started.elapsed().as_secs_f64(),
        });
        write_history(&args.out.join(HISTORY_FILE), &history)?;
        trainer.save_checkpoint(&checkpoint_dir(&args.out, epoch + 1))?;
        prune_checkpoints(&args.out)?;
        let line = format!(
            "epoch {}: train {train_loss:.4e}, validation {}{}",
            epoch + 1,
            validation.map(|v| format!("{v:.4e}")).unwrap_or("-".into()),
            if improved { " (best)" } else { "" }
        );
        if bar.is_hidden() {
            eprintln!("{line}");
        } else {
            bar.println(line);
        }
    }
    bar.finish_and_clear();
    let best = trainer.state.best_epoch.map(|e| e + 1).unwrap_or(0);
    crate::emit(&format!(
        "trained {} epochs; best epoch {best} (validation {:.4e}) in {}",
        run.train.epochs,
        trainer.state.best_validation.unwrap_or(f64::NAN),
        args.out.join(MODEL_FILE).display()
    ))
}
