//! The raw network on raw input tensors, in eval mode: no normalisation, no offsets, no
//! integration (how to check our network against another implementation of it).

use std::path::Path;

use h2oca_io::{NpzFile, NpzWriter};
use h2oca_model::Network;
use h2oca_model::burn::prelude::*;

use crate::{PipelineError, Result};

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
        return Err(PipelineError::unusable(
            npz.path(),
            format!(
                "`{key}` has shape {}, expected ({}, {window}, {width})",
                h2oca_io::format_shape(&array.shape),
                batch.map_or("B".to_string(), |b| b.to_string())
            ),
        ));
    }
    *batch = Some(array.shape[0]);
    if let Some(i) = array.data.iter().position(|x| !x.is_finite()) {
        return Err(PipelineError::unusable(
            npz.path(),
            format!("`{key}` has a non-finite value at flat index {i}"),
        ));
    }
    Ok(array.data.iter().map(|&x| x as f32).collect())
}

/// Runs `network` on the windows of the `.npz` at `windows` (`smpl_pose`, `smpl_joints`
/// `[B,12,72]`, `obj_pose`, `obj_trans` `[B,12,3]`; the encoder-only network reads only the
/// last two) and writes its `obj_pose` and `obj_trans` outputs to `out_path`; returns B.
pub fn infer(network: &Network, windows: &Path, out_path: &Path) -> Result<usize> {
    let device = network.device();
    let c = network.config().clone();
    let mut npz = NpzFile::open(windows)?;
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
    let values = |x: Tensor<3>| -> Vec<f32> {
        x.into_data()
            .try_to_vec::<f32>()
            .expect("the network's outputs are f32")
    };
    let mut writer = NpzWriter::new(false);
    writer.add("obj_pose", &[b, c.window, 3], &values(out.rotation));
    writer.add("obj_trans", &[b, c.window, 3], &values(out.translation));
    writer.write(out_path)?;
    Ok(b)
}
