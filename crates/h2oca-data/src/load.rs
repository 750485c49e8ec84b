//! A dataset's sequences as model windows: read, viewed from the chosen cameras, turned into a
//! coordinate system and cut, sequences in parallel.

use rayon::prelude::*;

use crate::bodies::Bodies;
use crate::calib::Cameras;
use crate::coords::Encoding;
use crate::sequence::{OBJECT_FILE, SMPL_FILE};
use crate::view::WorldMotion;
use crate::windows::{WindowSet, WindowSpec};
use crate::{DataError, Dataset, Problem, Result};

/// The windows of some sequences, what was wrong with them and the bytes read.
pub struct Loaded {
    pub set: WindowSet,
    pub problems: Vec<Problem>,
    pub bytes_read: u64,
}

/// The windows of `names`, in that order (so the result does not depend on the thread count),
/// each sequence posed with its subject's body model from `bodies`, from its `cameras`;
/// after each sequence's own,
/// those of its late copies, one per lag in `lags` (see [`WorldMotion::lagged`]).
pub fn windows(
    data: &Dataset,
    names: &[String],
    bodies: &Bodies,
    cameras: &Cameras,
    lags: &[usize],
    encoding: Encoding,
    spec: WindowSpec,
) -> Result<Loaded> {
    // The disk is asked for every file at once, from a thread of its own (asking takes a
    // while: the work starts on the first files meanwhile); sequences are taken in that
    // order (not split in halves), by one worker more than the threads at hand, so that while
    // one waits for its file the others keep the cores busy.
    let workers = rayon::ThreadPoolBuilder::new()
        .num_threads(rayon::current_num_threads() + 1)
        .build()
        .map_err(|e| DataError::dataset(&data.root, format!("no threads to read it: {e}")))?;
    let mut per_sequence: Vec<(usize, Result<Loaded>)> = std::thread::scope(|scope| {
        scope.spawn(|| data.prefetch(names));
        workers.install(|| {
            names
                .iter()
                .enumerate()
                .par_bridge()
                .map(|(i, name)| {
                    (
                        i,
                        sequence_windows(data, name, bodies, cameras, lags, encoding, spec),
                    )
                })
                .collect()
        })
    });
    per_sequence.sort_unstable_by_key(|(i, _)| *i);
    let mut parts = Vec::with_capacity(per_sequence.len());
    let (mut problems, mut bytes_read) = (Vec::new(), 0);
    for (_, result) in per_sequence {
        let part = result?;
        problems.extend(part.problems);
        bytes_read += part.bytes_read;
        parts.push(part.set);
    }
    problems.dedup();
    Ok(Loaded {
        set: WindowSet::concat(encoding.system, spec, parts),
        problems,
        bytes_read,
    })
}

/// The windows of one sequence.
fn sequence_windows(
    data: &Dataset,
    name: &str,
    bodies: &Bodies,
    cameras: &Cameras,
    lags: &[usize],
    encoding: Encoding,
    spec: WindowSpec,
) -> Result<Loaded> {
    let mut problems = Vec::new();
    let seq = data.read_motion(name, &mut problems)?;
    let bytes_read = [SMPL_FILE, OBJECT_FILE]
        .iter()
        .map(|f| {
            std::fs::metadata(seq.dir.join(f))
                .map(|m| m.len())
                .unwrap_or(0)
        })
        .sum();
    let rig = data.rig(&seq.date, &mut problems)?;
    let chosen = cameras.of(name, &rig);
    let mut set = WindowSet::new(encoding.system, spec);
    let world = WorldMotion::new(&seq, bodies.get(seq.gender)?)?;
    set.push_cameras(&world, &chosen, encoding);
    for &lag in lags {
        set.push_cameras(&world.lagged(lag), &chosen, encoding);
    }
    Ok(Loaded {
        set,
        problems,
        bytes_read,
    })
}
