use std::fmt;
use std::path::PathBuf;

use thiserror::Error;

/// Why part of a dataset could not be read.
#[derive(Debug, Error)]
pub enum DataError {
    #[error(transparent)]
    Io(#[from] h2oca_io::IoError),
    #[error(transparent)]
    Body(#[from] h2oca_body::BodyError),
    /// A file whose field holds something other than what it must.
    #[error("{}: {field}: {why}", path.display())]
    Field {
        path: PathBuf,
        field: String,
        why: String,
    },
    /// Something about the dataset as a whole (a folder, a missing file, a name).
    #[error("{}: {why}", path.display())]
    Dataset { path: PathBuf, why: String },
}

impl DataError {
    pub fn field(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        why: impl Into<String>,
    ) -> Self {
        Self::Field {
            path: path.into(),
            field: field.into(),
            why: why.into(),
        }
    }

    pub fn dataset(path: impl Into<PathBuf>, why: impl Into<String>) -> Self {
        Self::Dataset {
            path: path.into(),
            why: why.into(),
        }
    }
}

pub type Result<T, E = DataError> = std::result::Result<T, E>;

/// Something found wrong in a dataset that did not stop it from being read: the data it
/// concerns was dropped or replaced by a documented fallback.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Problem {
    /// The sequence, or `None` for the dataset as a whole.
    pub sequence: Option<String>,
    pub message: String,
}

impl Problem {
    pub fn new(sequence: Option<&str>, message: impl Into<String>) -> Self {
        Self {
            sequence: sequence.map(str::to_owned),
            message: message.into(),
        }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.sequence {
            Some(s) => write!(f, "{s}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}
