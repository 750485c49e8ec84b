//! Metrics, tables, plots, renders and reports (see `DESIGN.md` §2).

mod error;
pub mod figures;
pub mod plot;

pub use error::EvalError;
