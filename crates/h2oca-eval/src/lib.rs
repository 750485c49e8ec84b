//! Scoring object trajectories and showing the results (see `DESIGN.md` §2): the metrics (ADD,
//! ADD-S, AUCs, Chamfer, centre, vertex, translation, rotation and Procrustes-aligned errors),
//! a trajectory's scores on a simplified template, per-video tables and their summary, plots,
//! the RHOBIN challenge's tracking metrics, a rasteriser for renders and animations,
//! Markdown/HTML reports, and the trilateration study.
//! It knows nothing of networks: it scores any tracker's [`h2oca_data::Trajectory`].

mod error;
pub mod evaluation;
pub mod figures;
pub mod joint_procrustes;
pub mod metrics;
pub mod plot;
pub mod published;
pub mod render;
pub mod report;
pub mod rhobin;
pub mod score;
pub mod simplify;
pub mod table;
pub mod thesis_tables;
pub mod trilateration;

pub use error::EvalError;
