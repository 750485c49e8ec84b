//! File formats shared by every h2oca crate: NumPy `.npy` inside `.npz` archives (BEHAVE's
//! parameter files and SMPL-style body models), PLY meshes, and atomic writes.
//!
//! Every error names the file and, where there is one, the key or field, what was found and
//! what was expected. Every write goes to a temporary file in the target's folder and is renamed
//! into place, so a failed or interrupted write never leaves a partial file.

mod atomic;
mod error;
mod npy_header;
pub mod npz;
pub mod ply;

pub use atomic::{check_writable, write_atomic, write_text};
pub use error::{IoError, Result, format_shape};
pub use npy_header::HeaderError;
pub use npz::{Array, NpzFile, NpzWriter};
