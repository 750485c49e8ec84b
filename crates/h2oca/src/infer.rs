//! `h2oca infer`: the raw network on raw input tensors, in eval mode.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use h2oca_io::{NpzFile, NpzWriter};
use h2oca_model::burn::prelude::*;
use h2oca_model::train::Trainer;
use h2oca_model::weights::{self, ModelSource};
use h2oca_model::{Network, backend};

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

/// The network a model argument names, for inference.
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
                Some(_) => bail!(
                    "{}: --heads is for PyTorch state_dicts; this file records its own",
                    file.display()
                ),
                None => weights::load(&file, device)?,
            };
            Ok(network)
        }
    }
}

/// Input `key` of shape `[B, window, width]` (B taken from the first key read).
fn input(
    npz: &mut NpzFile,
    key: &str,
    window: usize,
    width: usize,
    batch: &mut Option<usize>,
) -> Result<Vec<f32>> {
    let array = npz.f64(key)?;
    let ok = match array.shape.as_slice() {
        &[b, w, c] => w == window && c == width && batch.is_none_or(|n| n == b),
        _ => false,
    };
    if !ok {
        bail!(
            "{}: `{key}` has shape {}, expected ({}, {window}, {width})",
            npz.path().display(),
            h2oca_io::format_shape(&array.shape),
            batch.map_or("B".to_string(), |b| b.to_string())
        );
    }
    *batch = Some(array.shape[0]);
    if let Some(i) = array.data.iter().position(|x| !x.is_finite()) {
        bail!(
            "{}: `{key}` has a non-finite value at flat index {i}",
            npz.path().display()
        );
    }
    Ok(array.data.iter().map(|&x| x as f32).collect())
}

pub fn run(args: InferArgs) -> Result<()> {
    h2oca_io::check_writable(&args.out)?;
    let device = backend::device(&args.device).map_err(anyhow::Error::msg)?;
    let network = load_network(&args.model, args.heads, &device)
        .with_context(|| format!("loading the model {}", args.model.display()))?;
    let c = network.config().clone();
    let mut npz = NpzFile::open(&args.windows)?;
    let mut batch = None;
    let (pose, joints) = match network.architecture() {
        h2oca_model::Architecture::H2oca => (
            input(&mut npz, "smpl_pose", c.window, c.pose_dim, &mut batch)?,
            input(&mut npz, "smpl_joints", c.window, c.joint_dim, &mut batch)?,
        ),
        h2oca_model::Architecture::EncoderOnly => (Vec::new(), Vec::new()),
    };
    let rotation = input(&mut npz, "obj_pose", c.window, 3, &mut batch)?;
    let translation = input(&mut npz, "obj_trans", c.window, 3, &mut batch)?;
    let b = batch.unwrap_or(0);
    let t = |v: &[f32], width: usize| {
        if v.is_empty() {
            Tensor::<3>::zeros([b, c.window, width], &device)
        } else {
            Tensor::<1>::from_floats(v, &device).reshape([b, c.window, width])
        }
    };
    let out = network.forward(
        t(&pose, c.pose_dim),
        t(&joints, c.joint_dim),
        t(&rotation, 3),
        t(&translation, 3),
    );
    let values = |x: Tensor<3>| -> Result<Vec<f32>> {
        x.into_data()
            .try_to_vec::<f32>()
            .map_err(|e| anyhow::anyhow!("reading the output: {e:?}"))
    };
    let mut writer = NpzWriter::new(false);
    writer.add("obj_pose", &[b, c.window, 3], &values(out.rotation)?);
    writer.add("obj_trans", &[b, c.window, 3], &values(out.translation)?);
    writer.write(&args.out)?;
    crate::emit(&format!(
        "{b} windows through the {} network ({}) -> {}",
        network.architecture().name(),
        backend::describe(&args.device),
        args.out.display()
    ))
}
