//! Writers for BEHAVE's file formats, with its dtypes (`<f4` SMPL parameters, `<f8` object
//! poses, `<U9` frame names). Every file is written atomically.

use std::path::Path;

use h2oca_geometry::{RigidTransform, Vec3};
use h2oca_io::{NpzWriter, write_text};
use serde_json::json;

use crate::calib::Intrinsics;
use crate::sequence::Gender;
use crate::{DataError, Result};

fn ensure_parent(path: &Path) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| DataError::dataset(dir, e.to_string()))?;
    }
    Ok(())
}

fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    ensure_parent(path)?;
    let text = serde_json::to_string_pretty(value).expect("JSON values serialise");
    write_text(path, &text)?;
    Ok(())
}

fn flat(rows: &[Vec3]) -> Vec<f64> {
    rows.iter().flat_map(|v| v.iter().copied()).collect()
}

/// `smpl_fit_all.npz`: `poses (T, W)`, `betas (T, 10)`, `trans (T, 3)` as `<f4`,
/// `frame_times (T,)` as `<U9`, `save_name` as the release has it.
pub fn write_smpl_fit_all(
    path: &Path,
    frame_times: &[String],
    poses: &[f64],
    betas: &[[f64; 10]],
    trans: &[Vec3],
) -> Result<()> {
    let t = frame_times.len();
    let width = poses.len() / t.max(1);
    assert!(betas.len() == t && trans.len() == t && width * t == poses.len());
    ensure_parent(path)?;
    let f32s = |x: &[f64]| x.iter().map(|&v| v as f32).collect::<Vec<f32>>();
    let mut w = NpzWriter::new(false);
    w.add("poses", &[t, width], &f32s(poses));
    w.add("betas", &[t, 10], &f32s(&betas.concat()));
    w.add("trans", &[t, 3], &f32s(&flat(trans)));
    w.add_strings("frame_times", &[t], frame_times);
    w.add_strings("save_name", &[], &["fit03".to_string()]);
    w.write(path)?;
    Ok(())
}

/// `object_fit_all.npz`: `angles (T, 3)`, `trans (T, 3)` as `<f8`, `frame_times (T,)`.
pub fn write_object_fit_all(
    path: &Path,
    frame_times: &[String],
    angles: &[Vec3],
    trans: &[Vec3],
) -> Result<()> {
    let t = frame_times.len();
    assert!(angles.len() == t && trans.len() == t);
    ensure_parent(path)?;
    let mut w = NpzWriter::new(false);
    w.add("angles", &[t, 3], &flat(angles));
    w.add("trans", &[t, 3], &flat(trans));
    w.add_strings("frame_times", &[t], frame_times);
    w.add_strings("save_name", &[], &["fit01-smooth".to_string()]);
    w.write(path)?;
    Ok(())
}

/// `info.json` with the keys the reader uses.
pub fn write_info(path: &Path, object: &str, gender: Gender) -> Result<()> {
    write_json(path, &json!({"cat": object, "gender": gender.as_str()}))
}

/// `config.json`: camera k to world, rotation row-major.
pub fn write_extrinsic(path: &Path, world_from_camera: &RigidTransform) -> Result<()> {
    let r = world_from_camera.rotation;
    let rotation: Vec<f64> = (0..3)
        .flat_map(|i| (0..3).map(move |j| r[(i, j)]))
        .collect();
    let t = world_from_camera.translation;
    write_json(
        path,
        &json!({"rotation": rotation, "translation": [t.x, t.y, t.z]}),
    )
}

/// `calibration.json` with the colour camera (`opencv` = `cx, cy, fx, fy` then distortion).
pub fn write_intrinsics(path: &Path, k: &Intrinsics) -> Result<()> {
    let mut opencv = vec![k.cx, k.cy, k.fx, k.fy];
    opencv.extend(&k.distortion);
    write_json(
        path,
        &json!({"color": {
            "width": k.width, "height": k.height,
            "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy,
            "opencv": opencv,
        }}),
    )
}

/// `split.json` (`val` left out when empty, as in BEHAVE's).
pub fn write_split(path: &Path, train: &[String], val: &[String], test: &[String]) -> Result<()> {
    if val.is_empty() {
        write_json(path, &json!({"train": train, "test": test}))
    } else {
        write_json(path, &json!({"train": train, "val": val, "test": test}))
    }
}

/// A frame name `t%08.3f` from whole milliseconds (`3033` is `t0003.033`).
pub fn frame_name(ms: u64) -> String {
    format!("t{:04}.{:03}", ms / 1000, ms % 1000)
}

/// BEHAVE's 30 fps frame names from `start_ms`: steps of 33 or 34 ms, rounded from k/30 s.
pub fn frame_names_30fps(start_ms: u64, frames: usize) -> Vec<String> {
    (0..frames as u64)
        .map(|k| frame_name(start_ms + (k * 1000 + 15) / 30))
        .collect()
}
