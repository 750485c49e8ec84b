use thiserror::Error;

/// Why a body model could not be loaded or evaluated.
#[derive(Debug, Error)]
pub enum BodyError {
    #[error(transparent)]
    Io(#[from] h2oca_io::IoError),
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        what: &'static str,
        expected: String,
        got: usize,
    },
    #[error("{what} holds a non-finite value")]
    NonFinite { what: &'static str },
}
