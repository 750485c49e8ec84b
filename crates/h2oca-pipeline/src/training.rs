//! Training settings shared by the runs of a pipeline (the demo's, an ablation's).

use std::path::{Path, PathBuf};

use h2oca_data::calib::Cameras;
use h2oca_model::train::Variant;

use crate::Result;
use crate::run::RunConfig;

/// Networks (seeds) the demo trains of each kind (`RunConfig::ensemble`); they track voting
/// (`RunConfig::members`): with the body gate their vote tracked the built-in test split 2-4
/// points better than the one of them that tracked the validation split best
/// (bench/RECURSIVE.md).
pub const DEMO_ENSEMBLE: usize = 3;

/// Frames each side the demo's carrying body frames are averaged over
/// (`H2ocaConfig::carry_smoothing`, 1 by default): with the ensemble voting, 2 tracked the
/// built-in validation split as well with clean input and better with a regressor's, and the
/// test split better with either, for each of three ensembles (bench/RECURSIVE.md).
pub const DEMO_CARRY_SMOOTHING: usize = 2;

/// The gate's motion the demo's body gate puts a carried object down below
/// (`H2ocaConfig::release_dip`, 0.3 by default): with the ensemble voting, 0.7 tracked the full
/// demo's validation split 2.6 points better with clean input and as well with a regressor's,
/// and the quick demo's as well with either; the body gate alone (1) lost 0.8 on the quick
/// one's. One of the networks tracking alone gained 3-5 points with clean input and lost 1-4
/// with a regressor's (bench/RECURSIVE.md).
pub const DEMO_RELEASE_DIP: f64 = 0.7;

/// Frames back the demo's grasp by both hands is made from (`H2ocaConfig::grasp_lag`, 4 by
/// default): three networks voting confirm a grasp later than one does. With the release dip,
/// 5 tracked the full demo's validation split 1.2 / 1.6 points better (clean / regressor) and
/// the quick demo's as well; 6 and 7 gained more on the full one and lost 0.7-2 on the quick
/// one (bench/RECURSIVE.md).
pub const DEMO_GRASP_LAG: usize = 5;

/// A TOML text in the layout of a run's `config.toml` (missing fields take their defaults),
/// and the file it is kept in.
#[derive(Debug, Clone, PartialEq)]
pub struct SharedTraining {
    pub toml: String,
    pub path: PathBuf,
}

impl SharedTraining {
    /// The demo's settings (the quick demo's smaller networks and fewer epochs), kept at `path`.
    pub fn demo(quick: bool, path: impl Into<PathBuf>) -> Self {
        // The full run's feed-forward width is a quarter of the original's 2048, which holds
        // 3.1M of its 3.7M parameters. Each sequence and its late copy make the training
        // split twice the dataset's: 6 epochs of one network took 9 minutes of the full demo's
        // 18 on 2 cores, before each network became an ensemble of three. The quick one trains
        // one epoch: with seeds 0, 1 and 2 the second epoch raised the gated network's
        // validation loss every time (0.78 to 0.87, 0.80 to 0.87, 0.82 to 0.86), so the best
        // epoch was the first.
        let (d_model, ff, epochs) = if quick { (64, 256, 1) } else { (128, 512, 6) };
        Self {
            toml: format!(
                "ensemble = {DEMO_ENSEMBLE}\nmembers = \"vote\"\n\
                 cameras = \"one-per-sequence\"\n\
                 [train]\nepochs = {epochs}\nbatch_size = 64\nlearning_rate = 5e-4\n\
                 noisy_late_copies = true\n\
                 [train.model]\nd_model = {d_model}\nheads = 4\nfeed_forward = {ff}\n\
                 body_gate = true\ncarry_smoothing = {DEMO_CARRY_SMOOTHING}\n\
                 release_dip = {DEMO_RELEASE_DIP}\ngrasp_lag = {DEMO_GRASP_LAG}\n"
            ),
            path: path.into(),
        }
    }

    /// The settings in the file at `path`.
    pub fn load(path: &Path) -> Result<Self> {
        let toml = std::fs::read_to_string(path).map_err(|source| crate::PipelineError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Self {
            toml,
            path: path.to_path_buf(),
        })
    }

    /// Writes the settings to their file (atomically).
    pub fn save(&self) -> Result<()> {
        Ok(h2oca_io::write_text(&self.path, &self.toml)?)
    }

    /// A run's configuration: these settings, then the original's `variant`, then `cameras`
    /// (the settings' own when `None`).
    pub fn run_config(&self, variant: Variant, cameras: Option<&Cameras>) -> Result<RunConfig> {
        let mut run = RunConfig::parse(&self.toml, &self.path)?;
        run.variant = variant;
        variant.apply(&mut run.train);
        if let Some(c) = cameras {
            run.cameras = c.clone();
        }
        run.validated(&self.path.display().to_string())
    }
}
