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
    let rows_in_file = rotation.len();
    let same_length = |key: &str, found: usize| {
        if found == rows_in_file {
            Ok(())
        } else {
            Err(PipelineError::unusable(
                path,
                format!("`{key}` has {found} entries and `angles` {rows_in_file} rows"),
            ))
        }
    };
    let flags: Option<Vec<bool>> = if npz.contains("predicted") {
        let flags: Vec<bool> = npz
            .f64("predicted")?
            .data
            .iter()
            .map(|&x| x != 0.0)
            .collect();
        same_length("predicted", flags.len())?;
        Some(flags)
    } else {
        None
    };
    // Each ground-truth frame's row in the file.
    let rows: Vec<Option<usize>> = if npz.contains("frame_times") {
        let times = npz.strings("frame_times")?.data;
        same_length("frame_times", times.len())?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Progress;
    use crate::video::camera_track;
    use h2oca_data::Dataset;
    use h2oca_data::fixtures::{self, SEQUENCES};

    #[test]
    fn a_trajectory_round_trips_and_a_file_of_mismatched_lengths_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::write_dataset(dir.path()).unwrap();
        let data = Dataset::open(dir.path()).unwrap();
        let track = camera_track(&data, SEQUENCES[1].0, 0, "builtin", Progress::quiet()).unwrap();
        let n = track.len();
        let trajectory = Trajectory {
            sequence: track.sequence.clone(),
            camera: track.camera,
            frame_times: track.frame_times.clone(),
            rotation: (0..n)
                .map(|t| Vec3::new(0.5, 0.0, t as f64 * 0.01))
                .collect(),
            translation: (0..n).map(|t| Vec3::new(0.0, 0.25, t as f64)).collect(),
            predicted: (0..n).map(|t| t >= 8).collect(),
        };
        let file = dir.path().join("traj.npz");
        write_trajectory(&file, &trajectory).unwrap();
        let back = read_trajectory(&file, &track).unwrap();
        assert_eq!(back.predicted, trajectory.predicted);
        for (a, b) in back.translation.iter().zip(&trajectory.translation) {
            assert!((a - b).norm() < 1e-5, "stored as f32");
        }

        // More frame names than rows: refused, naming the file and the keys.
        let mut w = NpzWriter::new(false);
        w.add("angles", &[2, 3], &[0.0f32; 6]);
        w.add("trans", &[2, 3], &[0.0f32; 6]);
        w.add_strings("frame_times", &[n], &track.frame_times);
        let bad = dir.path().join("bad.npz");
        w.write(&bad).unwrap();
        let err = read_trajectory(&bad, &track).unwrap_err().to_string();
        assert!(
            err.contains("bad.npz") && err.contains(&format!("`frame_times` has {n} entries")),
            "{err}"
        );
    }
}
