use std::path::PathBuf;

use thiserror::Error;

pub type Result<T, E = PipelineError> = std::result::Result<T, E>;

/// Why a pipeline could not run: a lower layer's error, or a setting or file it cannot use,
/// named with the path or flag concerned.
#[derive(Debug, Error)]
pub enum PipelineError {
    #[error(transparent)]
    Io(#[from] h2oca_io::IoError),
    #[error(transparent)]
    Data(#[from] h2oca_data::DataError),
    #[error(transparent)]
    Body(Box<h2oca_body::BodyError>),
    #[error(transparent)]
    Eval(#[from] h2oca_eval::EvalError),
    #[error(transparent)]
    Weights(#[from] h2oca_model::weights::WeightsError),
    #[error(transparent)]
    Checkpoint(#[from] h2oca_model::checkpoint::CheckpointError),
    #[error(transparent)]
    Device(#[from] h2oca_model::backend::UnknownDevice),
    #[error(transparent)]
    Track(#[from] h2oca_track::TrackError),
    #[error("loading body model {spec}")]
    BodyModel {
        spec: String,
        #[source]
        source: Box<h2oca_body::BodyError>,
    },
    #[error("reading {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("creating the output folder {}", path.display())]
    OutputFolder {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}", path.display())]
    File {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: not a run configuration", path.display())]
    Config {
        path: PathBuf,
        #[source]
        source: toml::de::Error,
    },
    #[error("{origin}: [train.model]: {why}")]
    ModelSettings { origin: String, why: String },
    #[error("{}: {why}", path.display())]
    Unusable { path: PathBuf, why: String },
    #[error("{flag}: {why}")]
    Setting { flag: &'static str, why: String },
    #[error("--frame {frame}: {sequence} has {frames} frames (0 to {})", frames.saturating_sub(1))]
    FrameOutOfRange {
        frame: usize,
        sequence: String,
        frames: usize,
    },
    #[error("--trials and --starts must be at least 1, --steps at least 2")]
    StudySize,
    #[error("a training step failed: {0}")]
    TrainStep(#[from] h2oca_model::train::TrainError),
    #[error("{why}{kept}")]
    TrainingStopped {
        why: h2oca_model::train::TrainError,
        /// Where the last good checkpoint is, as a clause (or nothing).
        kept: String,
    },
    #[error("loading {}", path.display())]
    Loading {
        path: PathBuf,
        #[source]
        source: Box<PipelineError>,
    },
}

impl PipelineError {
    /// A file or folder that cannot serve: `path: why`.
    pub(crate) fn unusable(path: impl Into<PathBuf>, why: impl Into<String>) -> Self {
        Self::Unusable {
            path: path.into(),
            why: why.into(),
        }
    }

    /// A setting out of its range: `flag: why`.
    pub(crate) fn setting(flag: &'static str, why: impl Into<String>) -> Self {
        Self::Setting {
            flag,
            why: why.into(),
        }
    }
}

impl From<h2oca_body::BodyError> for PipelineError {
    fn from(e: h2oca_body::BodyError) -> Self {
        Self::Body(Box::new(e))
    }
}
