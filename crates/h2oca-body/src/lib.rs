//! Body models for h2oca: SMPL and SMPL-H files in `.npz` form, and a built-in open body model
//! with the SMPL 24-joint skeleton that needs no licensed file.
//!
//! The forward model is SMPL's (reference `behave-format.md` §3.2): shape blend, joint
//! regression, pose blend, forward kinematics and linear blend skinning, then `trans` added, so
//! that the pelvis lands at `J0(beta) + trans` (BEHAVE's convention).

pub mod builtin;
mod error;
mod file;
mod model;
pub mod skeleton;

pub use error::BodyError;
pub use model::{BodyModel, LANES, Posed, Shaped};
