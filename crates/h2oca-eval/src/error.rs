use std::path::PathBuf;

use thiserror::Error;

use crate::plot::DrawError;

#[derive(Debug, Error)]
pub enum EvalError {
    #[error(transparent)]
    Io(#[from] h2oca_io::IoError),
    #[error(transparent)]
    Geometry(#[from] h2oca_geometry::GeometryError),
    #[error("{}: drawing failed: {why}", path.display())]
    Draw { path: PathBuf, why: String },
    /// A plot or a label that plotters could not draw (the same message as `Draw`).
    #[error("{}: drawing failed: {why}", path.display())]
    Plot { path: PathBuf, why: DrawError },
    #[error("{}: {why}", path.display())]
    Table { path: PathBuf, why: String },
}
