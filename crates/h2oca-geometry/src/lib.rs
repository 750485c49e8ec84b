//! Geometry for h2oca: rotations in every representation the project meets, rigid transforms and
//! changes of frame, frame-to-frame offsets, similarity alignment (Umeyama/Procrustes) and
//! trilateration.
//!
//! Conventions (`DESIGN.md` §4): f64 throughout, metres and radians, points transform as
//! `v' = R v + t`, axis-angle vectors are rotation vectors whose norm is the angle.

mod error;
pub mod lanes;
pub mod offsets;
pub mod procrustes;
pub mod rigid;
pub mod rotation;
pub mod trilateration;

pub use error::GeometryError;
pub use nalgebra;
pub use rigid::RigidTransform;
pub use rotation::{Mat3, Vec3};
