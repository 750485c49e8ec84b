//! `h2oca train`: train a network on a dataset's training split, validate on its validation
//! split, and keep the run in a folder that can be resumed and repeated.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use h2oca_data::calib::Cameras;
use h2oca_model::train::Variant;
use h2oca_pipeline::Progress;
use h2oca_pipeline::run::{Preset, RunConfig, RunFolder};
use h2oca_pipeline::train::{Start, TrainSettings, train};

#[derive(Clone, Copy, ValueEnum)]
enum VariantArg {
    H2oca,
    NextFrame,
    Chain,
    Encoder,
}

#[derive(Clone, Copy, ValueEnum)]
enum PresetArg {
    /// The thesis's recipe: the original network in two stages under a cyclic rate
    /// (1e-7 to 1e-4), camera 3.
    Thesis,
    /// The original's run: its network teacher-forced at 1e-4 for 20 epochs, camera 1.
    Original,
}

#[derive(Args)]
#[command(
    about = "Train H2O-CA (or a variant) on a dataset",
    long_about = "Train on the dataset's training split and validate on its validation split \
                  (never the test split). A split with no validation list (BEHAVE's) has part \
                  of its training split hold out: the sequences of --val-dates and \
                  --val-subjects, by default Date04's. RUN gets config.toml (every setting: `--config` it to \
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
        h2oca train --data behave --out runs/behave --val-subjects Sub02\n  \
        h2oca train --data behave --out runs/thesis --preset thesis\n  \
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
    #[arg(long, conflicts_with = "preset")]
    config: Option<PathBuf>,
    /// A named recipe instead of the defaults (the flags below still apply on top).
    #[arg(long, value_enum)]
    preset: Option<PresetArg>,
    /// The original's variant: sets the network, loss and strategy it used.
    #[arg(long, value_enum)]
    variant: Option<VariantArg>,
    #[arg(long)]
    epochs: Option<usize>,
    #[arg(long)]
    seed: Option<u64>,
    /// Cameras to train on: `all`, `one-per-sequence` (one camera a sequence, by a hash of its name) or comma-separated
    /// indices; all by default.
    #[arg(long)]
    cameras: Option<Cameras>,
    /// Subjects whose training sequences validate (comma-separated, `Sub02`), for a split with
    /// no validation list such as BEHAVE's; by default there, Date04's sequences validate.
    #[arg(long, value_delimiter = ',')]
    val_subjects: Option<Vec<String>>,
    /// Capture dates whose training sequences validate (comma-separated, `Date04`).
    #[arg(long, value_delimiter = ',')]
    val_dates: Option<Vec<String>>,
    /// The body models that pose the people: a folder of SMPL-H files by gender, as released
    /// (SMPLH_male.pkl and SMPLH_female.pkl from the MANO site, or AMASS's male/model.npz,
    /// female/model.npz), or one model file (.pkl or .npz) for everyone; the built-in body by
    /// default.
    #[arg(long, visible_alias = "body")]
    body_dir: Option<String>,
    /// Go on from the newest checkpoint in --out, with its settings (--epochs may extend it).
    #[arg(long)]
    resume: bool,
    /// `cpu`, or a GPU backend built in (`cuda`, `wgpu`).
    #[arg(long, default_value = "cpu")]
    device: String,
}

/// The run's settings: defaults (or `--preset`), then `--config`, then `--variant`, then the
/// other flags.
fn settings(args: &TrainArgs) -> Result<RunConfig> {
    let mut run = match (&args.config, args.preset) {
        (Some(path), _) => RunConfig::load(path)?,
        (None, Some(PresetArg::Thesis)) => RunConfig::preset(Preset::Thesis),
        (None, Some(PresetArg::Original)) => RunConfig::preset(Preset::Original),
        (None, None) => RunConfig::default(),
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
        run.cameras = c.clone();
    }
    if let Some(subjects) = &args.val_subjects {
        run.validation.subjects = subjects.clone();
    }
    if let Some(dates) = &args.val_dates {
        run.validation.dates = dates.clone();
    }
    if let Some(body) = &args.body_dir {
        run.body = body.clone();
    }
    let origin = match (&args.config, args.preset) {
        (Some(p), _) => p.display().to_string(),
        (None, Some(_)) => "the preset".into(),
        (None, None) => "the defaults".into(),
    };
    Ok(run.validated(&origin)?)
}

pub fn run(args: TrainArgs) -> Result<()> {
    let start = if args.resume {
        if args.config.is_some()
            || args.preset.is_some()
            || args.variant.is_some()
            || args.seed.is_some()
            || args.cameras.is_some()
            || args.val_subjects.is_some()
            || args.val_dates.is_some()
            || args.body_dir.is_some()
        {
            bail!(
                "with --resume the settings come from {}: drop --config, --preset, --variant, \
                 --seed, --cameras, --val-subjects, --val-dates and --body-dir",
                RunFolder::new(&args.out).config_path().display()
            );
        }
        Start::Resume {
            epochs: args.epochs,
        }
    } else {
        Start::New(Box::new(settings(&args)?))
    };
    let settings = TrainSettings {
        data: args.data,
        out: args.out,
        start,
        device: args.device,
    };
    let trained = train(&settings, Progress::stderr())?;
    crate::print::emit(&format!(
        "trained {} epochs; best epoch {} (validation {:.4e}) in {}",
        trained.epochs,
        trained.best_epoch,
        trained.best_validation.unwrap_or(f64::NAN),
        trained.model.display()
    ))
}
