use thiserror::Error;

/// Why a geometric computation could not produce an answer.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GeometryError {
    #[error("{what}: lengths differ ({left} against {right})")]
    LengthMismatch {
        what: &'static str,
        left: usize,
        right: usize,
    },
    #[error("{what}: needs at least {needed} points, got {got}")]
    TooFewPoints {
        what: &'static str,
        needed: usize,
        got: usize,
    },
    #[error("{what}: degenerate input ({why})")]
    Degenerate { what: &'static str, why: String },
    #[error("{what}: input holds a non-finite value")]
    NonFinite { what: &'static str },
}
