//! Metrics, tables, plots, renders and reports (see `DESIGN.md` §2).

mod error;
pub mod evaluation;
pub mod figures;
pub mod metrics;
pub mod plot;
pub mod render;
pub mod report;
pub mod score;
pub mod simplify;
pub mod trilateration;

pub use error::EvalError;
