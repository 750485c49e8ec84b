//! A dataset's sequences as model windows: read, viewed from the chosen cameras, turned into a
//! coordinate system and cut, sequences in parallel.

use rayon::prelude::*;

use crate::anchors::Anchor;
use crate::bodies::Bodies;
use crate::calib::{Camera, Cameras};
use crate::coords::{self, Encoding};
use crate::human_noise::HumanNoise;
use crate::sequence::{OBJECT_FILE, SMPL_FILE};
use crate::view::{Track, WorldMotion};
use crate::windows::{WindowSet, WindowSpec};
use crate::{DataError, Dataset, Problem, Result};
use h2oca_geometry::RigidTransform;

/// The windows of some sequences, what was wrong with them and the bytes read.
pub struct Loaded {
    pub set: WindowSet,
    pub problems: Vec<Problem>,
    pub bytes_read: u64,
}

/// The copies of every sequence made besides its own windows (training's; validation and
/// evaluation score the sequences as they are).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Copies {
    /// One late copy per lag (see [`WorldMotion::lagged`]).
    pub lags: Vec<usize>,
    /// This noise on the late copies' person (seeded by the seed and the sequence's name,
    /// see [`HumanNoise::apply_to`]), their object and gate labels those of the clean
    /// person's late copy: a gate that reads the person must learn that a fit's jitter is
    /// not a motion.
    pub noise: Option<(HumanNoise, u64)>,
}

/// The windows of `names`, in that order (so the result does not depend on the thread count),
/// each sequence posed with its subject's body model from `bodies`, from its `cameras`;
/// after each sequence's own, those of its late `copies`.
pub fn windows(
    data: &Dataset,
    names: &[String],
    bodies: &Bodies,
    cameras: &Cameras,
    copies: &Copies,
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
                        sequence_windows(data, name, bodies, cameras, copies, encoding, spec),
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

/// The windows of `names` with the object where a tracker puts it. Every sequence seen from
/// its `cameras` is handed to `track` at once (a tracker batches them), which gives back each
/// track's object poses in its camera's frame; the windows read them in the world, with the
/// gate labels of the true path ([`WorldMotion::rollout`]).
pub fn rollout_windows(
    data: &Dataset,
    names: &[String],
    bodies: &Bodies,
    cameras: &Cameras,
    encoding: Encoding,
    spec: WindowSpec,
    track: impl FnOnce(&[Track]) -> Vec<Vec<RigidTransform>>,
) -> Result<Loaded> {
    let mut problems = Vec::new();
    let mut sequences = Vec::with_capacity(names.len());
    let mut chosen = Vec::with_capacity(names.len());
    for name in names {
        let seq = data.read_motion(name, &mut problems)?;
        let rig = data.rig(&seq.date, &mut problems)?;
        chosen.push(cameras.of(name, &rig));
        sequences.push(seq);
    }
    let worlds: Vec<WorldMotion<'_>> = sequences
        .par_iter()
        .map(|seq| WorldMotion::new(seq, bodies.get(seq.gender)?))
        .collect::<Result<_>>()?;
    // The world's labels, the same from every camera.
    let labels: Vec<Vec<Anchor>> = worlds
        .par_iter()
        .map(|w| coords::labels(w.motion()))
        .collect();
    let views: Vec<(usize, &Camera)> = chosen
        .iter()
        .enumerate()
        .flat_map(|(i, cams)| cams.iter().map(move |c| (i, c)))
        .collect();
    let tracks: Vec<Track> = views
        .par_iter()
        .map(|&(i, camera)| worlds[i].in_camera(camera))
        .collect();
    let poses = track(&tracks);
    assert_eq!(poses.len(), tracks.len(), "a path per track");
    drop(tracks);
    let parts: Vec<WindowSet> = views
        .par_iter()
        .zip(poses)
        .map(|(&(i, camera), path)| {
            let world = path
                .iter()
                .map(|p| camera.world_from_camera.compose(p))
                .collect();
            let mut set = WindowSet::new(encoding.system, spec);
            set.push_cameras(
                &worlds[i].rollout(world, labels[i].clone()),
                std::slice::from_ref(camera),
                encoding,
            );
            set
        })
        .collect();
    problems.dedup();
    Ok(Loaded {
        set: WindowSet::concat(encoding.system, spec, parts),
        problems,
        bytes_read: 0,
    })
}

/// The windows of one sequence.
fn sequence_windows(
    data: &Dataset,
    name: &str,
    bodies: &Bodies,
    cameras: &Cameras,
    copies: &Copies,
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
    let noisy = copies.noise.map(|(noise, seed)| {
        let mut person = seq.clone();
        noise.apply_to(&mut person, seed);
        person
    });
    let noisy_world = noisy
        .as_ref()
        .map(|person| WorldMotion::new(person, bodies.get(seq.gender)?))
        .transpose()?;
    for &lag in &copies.lags {
        let late = world.lagged(lag);
        let copy = match &noisy_world {
            // The late object with the noisy person, labelled as the clean person moves it.
            Some(person) => {
                person.rollout(late.motion().object.to_vec(), coords::labels(late.motion()))
            }
            None => late,
        };
        set.push_cameras(&copy, &chosen, encoding);
    }
    Ok(Loaded {
        set,
        problems,
        bytes_read,
    })
}
