use std::path::PathBuf;

use thiserror::Error;

use crate::npy_header::HeaderError;

pub type Result<T, E = IoError> = std::result::Result<T, E>;

/// A file that could not be read or written, with what was wrong in it.
#[derive(Debug, Error)]
pub enum IoError {
    // The reason is in the message and not a `source`: an error chain would say it twice.
    #[error("{}: {reason}", path.display())]
    Io {
        path: PathBuf,
        reason: std::io::Error,
    },
    #[error("{}: not a readable {format} file: {why}", path.display())]
    Format {
        path: PathBuf,
        format: &'static str,
        why: String,
    },
    #[error("{}: missing key `{key}` (the file has: {})", path.display(), available.join(", "))]
    MissingKey {
        path: PathBuf,
        key: String,
        available: Vec<String>,
    },
    #[error("{}: key `{key}` has shape {}, expected {expected}", path.display(), format_shape(found))]
    Shape {
        path: PathBuf,
        key: String,
        found: Vec<usize>,
        expected: String,
    },
    #[error("{}: key `{key}` has dtype {found}, expected {expected}", path.display())]
    DType {
        path: PathBuf,
        key: String,
        found: String,
        expected: &'static str,
    },
    #[error("{}: key `{key}`: {why}", path.display())]
    Value {
        path: PathBuf,
        key: String,
        why: String,
    },
    #[error("{}: key `{key}`: bad .npy header: {header}", path.display())]
    Header {
        path: PathBuf,
        key: String,
        header: HeaderError,
    },
}

impl IoError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            reason: source,
        }
    }
}

/// A shape the way NumPy prints it: `(6890, 3)`, `(24,)`, `()`.
pub fn format_shape(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => {
            let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
            format!("({})", dims.join(", "))
        }
    }
}
