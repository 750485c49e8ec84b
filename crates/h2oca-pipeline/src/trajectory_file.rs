//! Trajectory files: BEHAVE's `object_fit_all.npz` layout (`angles` [T,3] and `trans` [T,3]
//! in f32, `frame_times`) plus `predicted` (whether each frame is the tracker's).

use std::collections::HashMap;
use std::path::Path;

use h2oca_data::Trajectory;
use h2oca_data::view::Track;
use h2oca_geometry::Vec3;
use h2oca_io::{NpzFile, NpzWriter};

use crate::{PipelineError, Result};

/// Writes `trajectory` to `path` (atomically).
pub fn write_trajectory(path: &Path, trajectory: &Trajectory) -> Result<()> {
    let n = trajectory.len();
    let f32s =
        |v: &[Vec3]| -> Vec<f32> { v.iter().flat_map(|p| p.iter().map(|&x| x as f32)).collect() };
    let mut w = NpzWriter::new(false);
    w.add("angles", &[n, 3], &f32s(&trajectory.rotation));
    w.add("trans", &[n, 3], &f32s(&trajectory.translation));
    w.add_strings("frame_times", &[n], &trajectory.frame_times);
    w.add("predicted", &[n], &trajectory.predicted);
    Ok(w.write(path)?)
}

/// `[T, 3]` rows of `key` as vectors.
fn triples(npz: &mut NpzFile, key: &str) -> Result<Vec<Vec3>> {
    let a = npz.f64(key)?;
    if a.shape.len() != 2 || a.shape[1] != 3 {
        return Err(PipelineError::unusable(
            npz.path(),
            format!(
                "`{key}` has shape {}, expected (T, 3)",
                h2oca_io::format_shape(&a.shape)
            ),
        ));
    }
    if let Some(i) = a.data.iter().position(|x| !x.is_finite()) {
        return Err(PipelineError::unusable(
            npz.path(),
            format!("`{key}` has a non-finite value in row {}", i / 3),
        ));
    }
    Ok(a.data
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect())
}

/// Reads the trajectory file at `path` (BEHAVE's object layout; `predicted` and `frame_times`
/// optional, any tracker's) as a trajectory of `track`'s frames: matched by frame_times when
/// the file has them, else by position. A frame the file has no row for holds a zero pose and
/// does not count (`predicted` false), nor does one the file marks as not predicted.
pub fn read_trajectory(path: &Path, track: &Track) -> Result<Trajectory> {
    let mut npz = NpzFile::open(path)?;
    let rotation = triples(&mut npz, "angles")?;
    let translation = triples(&mut npz, "trans")?;
    if rotation.len() != translation.len() {
        return Err(PipelineError::unusable(
            path,
            format!(
                "`angles` has {} rows and `trans` {}",
                rotation.len(),
                translation.len()
            ),
        ));
    }
    let flags: Option<Vec<bool>> = if npz.contains("predicted") {
        Some(
            npz.f64("predicted")?
                .data
                .iter()
                .map(|&x| x != 0.0)
                .collect(),
        )
    } else {
        None
    };
    // Each ground-truth frame's row in the file.
    let rows: Vec<Option<usize>> = if npz.contains("frame_times") {
        let times = npz.strings("frame_times")?.data;
        let at: HashMap<&str, usize> = times
            .iter()
            .enumerate()
            .map(|(i, t)| (t.as_str(), i))
            .collect();
        track
            .frame_times
            .iter()
            .map(|t| at.get(t.as_str()).copied())
            .collect()
    } else if rotation.len() == track.len() {
        (0..track.len()).map(Some).collect()
    } else {
        return Err(PipelineError::unusable(
            path,
            format!(
                "{} rows for {} frames, and no frame_times to match them by",
                rotation.len(),
                track.len()
            ),
        ));
    };
    let predicted = rows
        .iter()
        .map(|r| r.is_some_and(|i| flags.as_ref().is_none_or(|f| f.get(i) == Some(&true))))
        .collect();
    let pick = |v: &[Vec3]| -> Vec<Vec3> {
        rows.iter()
            .map(|r| r.map_or(Vec3::zeros(), |i| v[i]))
            .collect()
    };
    Ok(Trajectory {
        sequence: track.sequence.clone(),
        camera: track.camera,
        frame_times: track.frame_times.clone(),
        rotation: pick(&rotation),
        translation: pick(&translation),
        predicted,
    })
}
