//! The H2O-CA networks (burn), their losses, training strategies and checkpoints
//! (see `DESIGN.md` §2). The network matches the original exactly (reference
//! `original-h2oca.md` §3), its quirks selectable, its bugs fixed.

pub mod backend;
pub mod checkpoint;
pub mod encoding;
pub mod h2oca;
pub mod loss;
mod ops;
pub mod schedule;
pub mod train;
pub mod transformer;
pub mod weights;

pub use burn;
pub use h2oca::{
    Architecture, ConfigError, EncoderOnly, H2oca, H2ocaConfig, MaskedTokens, Network, Prediction,
};
