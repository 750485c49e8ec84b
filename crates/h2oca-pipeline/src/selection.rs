//! An ensemble's network chosen by how it tracks (`members = "best-on-validation"` in a run's
//! config.toml): each network of the run tracks the validation split recursively, with clean
//! and with regressor-like human input, and the one with the highest mean ADD AUC over both
//! tracks from then on. Seeds differ more than any setting does: on the quick demo's validation
//! split its three networks scored 63.05, 42.98 and 48.19 % with clean input, and their vote
//! 57.77 %.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use h2oca_data::split::SplitPart;
use h2oca_data::view::Track;
use h2oca_eval::score::trajectory_add_auc;
use h2oca_geometry::Vec3;
use h2oca_model::backend;
use h2oca_track::{Mode, Tracker};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::evaluate::scoring_templates;
use crate::run::RunFolder;
use crate::tracker::network_tracker;
use crate::train::validation_dataset;
use crate::video::{HumanInput, split_tracks};
use crate::{PipelineError, Progress, Result};

/// The choice, in the run folder.
pub const SELECTION_FILE: &str = "selection.json";

/// How one network of the run tracked the validation split.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MemberScore {
    /// 0 for the run folder's own network, `k` for `members/k`.
    pub member: usize,
    /// Recursive ADD AUC %, the mean over the validation videos, with each human input.
    pub add_auc_clean: f64,
    pub add_auc_regressor: f64,
}

impl MemberScore {
    /// What the choice maximises.
    pub fn mean(&self) -> f64 {
        (self.add_auc_clean + self.add_auc_regressor) / 2.0
    }
}

/// The network a run tracks with, and every member's scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    pub chosen: usize,
    pub members: Vec<MemberScore>,
}

impl Selection {
    fn path(run: &Path) -> PathBuf {
        run.join(SELECTION_FILE)
    }

    /// The selection of the run in `run`.
    pub fn read(run: &Path) -> Result<Self> {
        let path = Self::path(run);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            PipelineError::unusable(
                &path,
                format!(
                    "{e}: the run tracks with the member that tracked its validation split best \
                     (`members = \"best-on-validation\"` in its config.toml), and none has been \
                     chosen; choose it with `h2oca train --resume --data DATA --out {}`",
                    run.display()
                ),
            )
        })?;
        serde_json::from_str(&text)
            .map_err(|e| PipelineError::unusable(&path, format!("malformed selection: {e}")))
    }

    /// Whether the choice is older than a member's weights (or missing).
    fn stale(folder: &RunFolder, ensemble: usize) -> bool {
        let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
        let Some(chosen_at) = modified(&Self::path(folder.path())) else {
            return true;
        };
        (0..ensemble).any(|k| modified(&folder.member_model_path(k)).is_none_or(|m| m > chosen_at))
    }
}

/// Chooses the network of the run in `run` (trained on `data`) unless its choice is newer
/// than every member's weights, and writes `selection.json`.
pub fn select_if_stale(data: &Path, run: &Path, progress: Progress) -> Result<()> {
    let folder = RunFolder::new(run);
    let config = folder.config()?;
    if config.ensemble > 1 && Selection::stale(&folder, config.ensemble) {
        select(data, run, progress)?;
    }
    Ok(())
}

/// Scores every network of the run in `run` on the validation split of `data` and writes the
/// choice.
pub fn select(data: &Path, run: &Path, progress: Progress) -> Result<Selection> {
    let folder = RunFolder::new(run);
    let config = folder.config()?;
    let dataset = validation_dataset(data, &config, progress)?;
    let tracks = |input| {
        split_tracks(
            &dataset,
            Some(SplitPart::Val),
            &config.cameras,
            &config.body,
            input,
            progress,
        )
    };
    let (clean, regressor) = (tracks(HumanInput::Clean)?, tracks(HumanInput::Regressor)?);
    if clean.is_empty() {
        return Err(PipelineError::unusable(
            data,
            "the validation split has no videos to choose the ensemble's network on (give the \
             run `members = \"vote\"`, or a validation split)",
        ));
    }
    let templates = scoring_templates(&dataset, &clean)?;
    let device = backend::device("cpu")?;
    progress.note(format_args!(
        "choosing among {} networks by their recursive ADD AUC on {} validation videos",
        config.ensemble,
        clean.len()
    ));
    let members = (0..config.ensemble)
        .map(|member| {
            let tracker = network_tracker(&folder.member_model_path(member), &device)?;
            Ok(MemberScore {
                member,
                add_auc_clean: recursive_add_auc(&tracker, &clean, &templates),
                add_auc_regressor: recursive_add_auc(&tracker, &regressor, &templates),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let chosen = members
        .iter()
        .max_by(|a, b| a.mean().total_cmp(&b.mean()).then(b.member.cmp(&a.member)))
        .map_or(0, |m| m.member);
    for m in &members {
        progress.note(format_args!(
            "  member {}: {:.2} % clean, {:.2} % regressor{}",
            m.member,
            m.add_auc_clean,
            m.add_auc_regressor,
            if m.member == chosen { " (chosen)" } else { "" }
        ));
    }
    let selection = Selection { chosen, members };
    let text = serde_json::to_string_pretty(&selection).expect("a selection serialises");
    h2oca_io::write_text(&Selection::path(run), &text)?;
    Ok(selection)
}

/// The mean recursive ADD AUC % of `tracker` over `tracks` (videos without a score skipped).
fn recursive_add_auc(
    tracker: &Tracker,
    tracks: &[Track],
    templates: &HashMap<String, Vec<Vec3>>,
) -> f64 {
    let trajectories = tracker.track(tracks, Mode::Recursive);
    let scores: Vec<f64> = tracks
        .par_iter()
        .zip(&trajectories)
        .map(|(track, trajectory)| trajectory_add_auc(&templates[&track.object], track, trajectory))
        .filter(|s| s.is_finite())
        .collect();
    scores.iter().sum::<f64>() / scores.len().max(1) as f64
}
