//! Metrics, tables, plots, renders and reports (see `DESIGN.md` §2).
