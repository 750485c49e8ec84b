//! `h2oca infer`: the raw network on raw input tensors, in eval mode.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use h2oca_model::backend;
use h2oca_pipeline::infer::infer;
use h2oca_pipeline::tracker::load_network;

#[derive(Args)]
#[command(
    about = "Run the raw network on windows given as tensors",
    long_about = "Run the network in eval mode (no dropout) on input tensors exactly as given: no \
                  normalisation, no offsets, no integration. This is how to check our network \
                  against another implementation of it.\n\nInput keys (any float type, read as \
                  f32): smpl_pose [B,12,72], smpl_joints [B,12,72], obj_pose [B,12,3], \
                  obj_trans [B,12,3] (the encoder-only network reads only the last two). Output \
                  keys (f32): obj_pose [B,12,3], obj_trans [B,12,3], of which the network \
                  predicts the masked frames (the last 4): the rows of the frames it was given \
                  are zero.\n\nThe model is a run \
                  folder (its model.safetensors), a checkpoint folder, or a safetensors file: \
                  ours, or a PyTorch state_dict of the original CombinedTrans under its own key \
                  names (its sizes read off the shapes; 4 heads unless --heads).",
    after_help = "Examples:\n  \
        h2oca infer --model runs/first --windows in.npz --out out.npz\n  \
        h2oca infer --model combined_trans.safetensors --heads 4 --windows in.npz --out out.npz"
)]
pub struct InferArgs {
    #[arg(long)]
    model: PathBuf,
    #[arg(long)]
    windows: PathBuf,
    #[arg(long)]
    out: PathBuf,
    /// Attention heads of a PyTorch state_dict (which does not record them).
    #[arg(long)]
    heads: Option<usize>,
    /// `cpu`, or a GPU backend built in (`cuda`, `wgpu`).
    #[arg(long, default_value = "cpu")]
    device: String,
}

pub fn run(args: InferArgs) -> Result<()> {
    h2oca_io::check_writable(&args.out)?;
    let device = backend::device(&args.device)?;
    let network = load_network(&args.model, args.heads, &device)
        .with_context(|| format!("loading the model {}", args.model.display()))?;
    let b = infer(&network, &args.windows, &args.out)?;
    crate::print::emit(&format!(
        "{b} windows through the {} network ({}) -> {}",
        network.architecture().name(),
        backend::describe(&args.device),
        args.out.display()
    ))
}
