//! BEHAVE-layout data: readers for the release's files, camera views, coordinate systems,
//! windows and normalisation (see `DESIGN.md` §2). Filled by the data issue.
