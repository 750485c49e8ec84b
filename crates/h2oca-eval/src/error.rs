use std::path::PathBuf;

use thiserror::Error;

#[derive(Debug, Error)]
pub enum EvalError {
    #[error(transparent)]
    Io(#[from] h2oca_io::IoError),
    #[error(transparent)]
    Geometry(#[from] h2oca_geometry::GeometryError),
    #[error("{}: drawing failed: {why}", path.display())]
    Draw { path: PathBuf, why: String },
}
