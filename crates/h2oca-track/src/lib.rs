//! The tracker and its modes (next-N with reset, fully recursive, streaming) (see `DESIGN.md` §2).
