//! `h2oca ablate`: thesis Table 4.1. H2O-CA trained with the next-frame loss, with the next-4
//! loss and chained, and the encoder-only baseline, each trained on the same data with the same
//! settings and scored on the test split at n=1, n=4 and recursively.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use h2oca_data::calib::Cameras;
use h2oca_pipeline::Progress;
use h2oca_pipeline::ablate::{AblateSettings, ablate};
use h2oca_pipeline::training::SharedTraining;

#[derive(Args)]
#[command(
    about = "Train and score the ablation of thesis Table 4.1",
    long_about = "Train H2O-CA with the next-frame loss, with the next-4 loss, chained (12 \
                  windows in one graph) and the encoder-only baseline on the dataset's training \
                  split, all with the same settings, score each on the test split at n=1, n=4 \
                  and recursively, with clean and with regressor-like human input, and write \
                  DIR/ablation.md (the two inputs side by side) and DIR/ablation.csv (one row \
                  per setup, mode and input). Runs go to DIR/runs/<setup>; run again, it \
                  resumes them.",
    after_help = "Examples:\n  \
        h2oca ablate --data target/demo/data --out target/ablation --quick\n  \
        h2oca ablate --data target/synthetic --out target/ablation --config my-training.toml \
        --cameras 2"
)]
pub struct AblateArgs {
    #[arg(long)]
    data: PathBuf,
    #[arg(long, default_value = "target/ablation")]
    out: PathBuf,
    /// Training settings shared by every setup (TOML, as a run's config.toml); the demo's by
    /// default.
    #[arg(long)]
    config: Option<PathBuf>,
    /// The quick demo's smaller networks and fewer epochs (ignored with --config).
    #[arg(long)]
    quick: bool,
    /// Cameras to train and score on: `all`, `one-per-sequence` (one camera a sequence, by a hash of its name) or comma-separated
    /// indices (the thesis used camera 3 alone); the training
    /// settings' by default (the demo's: one per sequence).
    #[arg(long)]
    cameras: Option<Cameras>,
}

pub fn run(args: AblateArgs) -> Result<()> {
    let training = match &args.config {
        Some(path) => SharedTraining::load(path)?,
        None => {
            h2oca_pipeline::output_folder(&args.out)?;
            let training = SharedTraining::demo(args.quick, args.out.join("ablate.toml"));
            training.save()?;
            training
        }
    };
    let settings = AblateSettings {
        data: args.data,
        out: args.out,
        training,
        cameras: args.cameras,
    };
    let ablation = ablate(&settings, Progress::stderr())?;
    crate::print::emit(&format!(
        "ablation: {} and {}",
        ablation.markdown.display(),
        ablation.csv.display()
    ))
}
