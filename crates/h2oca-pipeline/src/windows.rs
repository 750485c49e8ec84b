//! Building a dataset's windows, timed: reading and viewing every sequence, then cutting every
//! window once as a training epoch would.

use std::path::PathBuf;
use std::time::Instant;

use h2oca_data::Dataset;
use h2oca_data::calib::Cameras;
use h2oca_data::coords::Encoding;
use h2oca_data::split::SplitPart;
use h2oca_data::windows::WindowSpec;
use serde::Serialize;

use crate::Result;
use crate::body::load_bodies;
use crate::video::split_sequences;

/// Which windows to build.
#[derive(Debug, Clone)]
pub struct WindowsSettings {
    pub data: PathBuf,
    /// `builtin`, or an SMPL / SMPL-H file, for J0 and the joints.
    pub body: String,
    /// The cameras that view each sequence.
    pub cameras: Cameras,
    /// `None`: every sequence.
    pub split: Option<SplitPart>,
    pub encoding: Encoding,
    pub spec: WindowSpec,
}

/// What building the windows took.
#[derive(Debug, Clone, Serialize)]
pub struct WindowsReport {
    pub sequences: usize,
    pub threads: usize,
    pub tracks: usize,
    pub frames: usize,
    pub windows: usize,
    pub bytes_read: u64,
    /// Reading, camera views, coordinates and window index, all sequences in parallel.
    pub read_and_view_s: f64,
    /// Cutting every window once, in batches of 256.
    pub windows_s: f64,
    pub problems: Vec<String>,
}

/// Builds every window of the chosen sequences and cameras, and says how long it took.
pub fn build_windows(settings: &WindowsSettings) -> Result<WindowsReport> {
    let data = Dataset::open(&settings.data)?;
    let bodies = load_bodies(&settings.body)?;
    let mut problems = data.problems.clone();
    let names = split_sequences(&data, settings.split);
    let started = Instant::now();
    let loaded = h2oca_data::load::windows(
        &data,
        &names,
        &bodies,
        &settings.cameras,
        &h2oca_data::load::Copies::default(),
        settings.encoding,
        settings.spec,
    )?;
    problems.extend(loaded.problems);
    let (set, bytes_read) = (loaded.set, loaded.bytes_read);
    let read_and_view_s = started.elapsed().as_secs_f64();

    let started = Instant::now();
    let mut cut = 0;
    let indices: Vec<usize> = (0..set.len()).collect();
    for batch in indices.chunks(256) {
        cut += set.batch(batch).len();
    }
    Ok(WindowsReport {
        sequences: names.len(),
        threads: rayon::current_num_threads(),
        tracks: set.tracks(),
        frames: set.frames(),
        windows: cut,
        bytes_read,
        read_and_view_s,
        windows_s: started.elapsed().as_secs_f64(),
        problems: problems.iter().map(|p| p.to_string()).collect(),
    })
}
