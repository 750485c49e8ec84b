//! Videos: a dataset's sequences seen from its cameras.

use h2oca_data::Dataset;
use h2oca_data::calib::Cameras;
use h2oca_data::human_noise::HumanNoise;
use h2oca_data::split::SplitPart;
use h2oca_data::view::{Track, views};

use crate::body::load_bodies;
use crate::{PipelineError, Progress, Result};

/// The name of a split selection (`None`: every sequence).
pub fn split_name(split: Option<SplitPart>) -> &'static str {
    match split {
        None => "all",
        Some(SplitPart::Train) => "train",
        Some(SplitPart::Val) => "val",
        Some(SplitPart::Test) => "test",
        Some(SplitPart::None) => "none",
    }
}

/// The dataset's sequences in `split` (`None`: all), in name order.
pub fn split_sequences(data: &Dataset, split: Option<SplitPart>) -> Vec<String> {
    data.sequence_names()
        .into_iter()
        .filter(|n| split.is_none_or(|part| data.split_part(n) == part))
        .collect()
}

/// One sequence of `data` seen from `camera`, with `body` (`builtin` or a file) for J0 and
/// the joints; the problems found are reported as warnings.
pub fn camera_track(
    data: &Dataset,
    sequence: &str,
    camera: usize,
    body: &str,
    progress: Progress,
) -> Result<Track> {
    let root = &data.root;
    if !data.sequence_names().iter().any(|n| n == sequence) {
        return Err(PipelineError::unusable(
            root,
            format!(
                "no sequence `{sequence}` (`h2oca inspect --data {}` lists them)",
                root.display()
            ),
        ));
    }
    let mut problems = Vec::new();
    let seq = data.read_sequence(sequence, &mut problems)?;
    let rig = data.rig(&seq.date, &mut problems)?;
    for p in &problems {
        progress.warn(p);
    }
    let Some(camera) = rig.cameras.iter().find(|c| c.index == camera) else {
        let have: Vec<String> = rig.cameras.iter().map(|c| c.index.to_string()).collect();
        return Err(PipelineError::unusable(
            root,
            format!(
                "camera {camera} is not in {}'s calibration (cameras: {})",
                seq.date,
                have.join(", ")
            ),
        ));
    };
    let bodies = load_bodies(body)?;
    let body = bodies.get(seq.gender)?;
    Ok(views(&seq, std::slice::from_ref(camera), body)?.remove(0))
}

/// The human parameters a tracker is given: as the dataset has them, or with an avatar
/// regressor's error added.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HumanInput {
    Clean,
    /// [`HumanNoise::regressor`], seeded by [`NOISE_SEED`] and each sequence's name.
    Regressor,
}

/// The seed of the regressor-like noise of an evaluation.
pub const NOISE_SEED: u64 = 0;

impl HumanInput {
    pub const ALL: [HumanInput; 2] = [HumanInput::Clean, HumanInput::Regressor];

    pub fn name(self) -> &'static str {
        match self {
            HumanInput::Clean => "clean",
            HumanInput::Regressor => "regressor",
        }
    }

    pub fn noise(self) -> Option<HumanNoise> {
        match self {
            HumanInput::Clean => None,
            HumanInput::Regressor => Some(HumanNoise::regressor()),
        }
    }
}

impl std::str::FromStr for HumanInput {
    type Err = PipelineError;

    fn from_str(s: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|i| i.name() == s)
            .ok_or_else(|| {
                PipelineError::setting(
                    "--inputs",
                    format!("unknown input `{s}` (expected clean or regressor)"),
                )
            })
    }
}

/// Every sequence of `split` seen from each of its `cameras`, with the human parameters of `input`.
pub fn split_tracks(
    data: &Dataset,
    split: Option<SplitPart>,
    cameras: &Cameras,
    body: &str,
    input: HumanInput,
    progress: Progress,
) -> Result<Vec<Track>> {
    let bodies = load_bodies(body)?;
    let mut tracks = Vec::new();
    for name in split_sequences(data, split) {
        let mut problems = Vec::new();
        let mut seq = data.read_sequence(&name, &mut problems)?;
        if let Some(noise) = input.noise() {
            noise.apply_to(&mut seq, NOISE_SEED);
        }
        let rig = data.rig(&seq.date, &mut problems)?;
        for p in problems {
            progress.warn(p);
        }
        let chosen = cameras.of(&name, &rig);
        tracks.extend(views(&seq, &chosen, bodies.get(seq.gender)?)?);
    }
    Ok(tracks)
}
