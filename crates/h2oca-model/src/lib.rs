//! The H2O-CA networks, their losses, training strategies and checkpoints (see `DESIGN.md` §2).
