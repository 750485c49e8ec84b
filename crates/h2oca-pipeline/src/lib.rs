//! The application layer of h2oca (see `DESIGN.md` §2): what the command line runs, as
//! functions a Rust program can call and test.
//!
//! It owns the run folder ([`run`]), trajectory files ([`trajectory_file`]), loading a trained
//! tracker ([`tracker`]), drawing a trajectory ([`render`]), and the
//! pipelines: [`train`], [`evaluate`], [`ablate`], the studies ([`study`]) and the [`demo`].
//! Each pipeline takes a typed settings struct and returns a typed result, and writes the
//! files it always has; [`Progress`] decides whether it shows bars and notes on stderr.

pub mod ablate;
pub mod bench;
pub mod body;
pub mod demo;
mod error;
pub mod evaluate;
pub mod infer;
pub mod posing;
mod progress;
pub mod render;
pub mod reproduce;
mod rollout;
pub mod run;
pub mod selection;
pub mod stats;
pub mod study;
pub mod synth;
pub mod tracker;
pub mod train;
pub mod training;
pub mod trajectory_file;
pub mod video;
pub mod windows;

pub use error::{PipelineError, Result};
pub use progress::Progress;

/// Makes an output folder before any work: an output that cannot be written is refused first,
/// not after hours of training.
pub fn output_folder(path: &std::path::Path) -> Result<()> {
    std::fs::create_dir_all(path).map_err(|source| PipelineError::OutputFolder {
        path: path.to_path_buf(),
        source,
    })
}
