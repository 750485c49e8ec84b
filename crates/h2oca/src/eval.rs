//! `h2oca eval`: every (sequence, camera) of a split tracked by trained networks and the
//! baselines, in each mode, scored and tabulated.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use h2oca_data::calib::Cameras;
use h2oca_pipeline::Progress;
use h2oca_pipeline::evaluate::{Baselines, EvalSettings, evaluate};
use h2oca_pipeline::video::HumanInput;
use h2oca_track::Mode;

use crate::args::SplitChoice;

#[derive(Args)]
#[command(
    about = "Evaluate trained networks and the baselines on a split",
    long_about = "Track every (sequence, camera) of a split with each --model and each baseline, \
                  in each mode, with each human input (clean: as the dataset has it; \
                  regressor: with an avatar regressor's error added), and score every \
                  trajectory against the ground truth (the metrics of `h2oca metrics`). DIR \
                  gets per_video.csv and per_video.md (one row per video, method, mode and \
                  input, as the thesis's Table A.2), summary.json (per method and mode the \
                  number of videos, the mean of every metric and its 95 % bootstrap interval \
                  resampling recordings, metric_ci95: [lo, hi], for the first input: \
                  {\"input\", \"methods\": {NAME: {MODE: {...}}}, \"other_inputs\": {INPUT: \
                  {...}}}), per mode and input add_recall_<mode>[_<input>].png (ADD recall \
                  against the threshold) and add_over_time_<mode>[_<input>].png (mean ADD at \
                  each frame), and renders/: animations of the first network's best, median \
                  and worst video (by ADD AUC, in next-4 when it is evaluated, first input) with \
                  renders/renders.json naming them.",
    after_help = "Examples:\n  \
        h2oca eval --data target/synthetic --model runs/first --out runs/first/eval\n  \
        h2oca eval --data target/synthetic --model runs/first --model runs/encoder --modes next-1,recursive --baselines hold,constant-velocity --out eval"
)]
pub struct EvalArgs {
    #[arg(long)]
    data: PathBuf,
    /// Trained networks (run folders); repeat for several.
    #[arg(long, required = true)]
    model: Vec<PathBuf>,
    #[arg(long, value_enum, default_value = "test")]
    split: SplitChoice,
    #[arg(long, value_delimiter = ',', default_value = "next-1,next-4,recursive")]
    modes: Vec<Mode>,
    /// `all`, `none`, or a comma-separated list (hold, constant-velocity, rigid-attachment,
    /// nearest-neighbour).
    #[arg(long, default_value = "all")]
    baselines: String,
    /// Cameras to use: `all`, `one-per-sequence` (one camera a sequence, by a hash of its name) or comma-separated
    /// indices.
    #[arg(long, default_value = "all")]
    cameras: Cameras,
    #[arg(long)]
    out: PathBuf,
    /// The dataset whose training split the nearest-neighbour baseline searches (by default
    /// --data, less the sequences evaluated).
    #[arg(long)]
    train_data: Option<PathBuf>,
    /// The body models that pose the people, for J0, the joints and the rigid attachment: `builtin`, one
    /// SMPL / SMPL-H file (.pkl as released, or .npz), or a folder of them by gender
    /// (SMPLH_male.pkl, SMPLH_female.pkl, or male/model.npz ...).
    #[arg(long, default_value = "builtin", visible_alias = "body-dir")]
    body: String,
    /// The body models of --train-data's people, as --body (--body's by default).
    #[arg(long, requires = "train_data")]
    train_body: Option<String>,
    /// `cpu`, or a GPU backend built in (`cuda`, `wgpu`).
    #[arg(long, default_value = "cpu")]
    device: String,
    /// The human inputs scored: `clean` (as the dataset has them) and `regressor` (with an
    /// avatar regressor's error: TRACE's 3.67 cm on BEHAVE).
    #[arg(long, value_delimiter = ',', default_value = "clean,regressor")]
    inputs: Vec<HumanInput>,
    /// Leave out the animations.
    #[arg(long)]
    no_renders: bool,
}

pub fn run(args: EvalArgs) -> Result<()> {
    let settings = EvalSettings {
        data: args.data,
        models: args.model,
        split: args.split.part(),
        modes: args.modes,
        baselines: Baselines::parse(&args.baselines)?,
        cameras: args.cameras,
        videos: None,
        out: args.out,
        train_data: args.train_data,
        body: args.body,
        train_body: args.train_body,
        device: args.device,
        inputs: args.inputs,
        renders: !args.no_renders,
    };
    let evaluation = evaluate(&settings, Progress::stderr())?;
    crate::print::emit(&crate::print::evaluation(&evaluation, &settings.out))
}
