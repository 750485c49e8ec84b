//! `h2oca stats`: dataset statistics (thesis Figures 3.1 and 3.2).

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use h2oca_pipeline::stats::{PositionSettings, positions};

use crate::args::SplitChoice;

#[derive(Args)]
#[command(
    about = "Plot the distribution of the object's position in each camera",
    long_about = "Thesis Figures 3.1 and 3.2: per-camera histograms of the three components of \
                  the object's position (in that camera's frame), and counts of their signs, as \
                  PNG, with the numbers as CSV. The thesis plots the test set, the default here.",
    after_help = "Examples:\n  \
        h2oca stats --data data/synthetic --out target/stats\n  \
        h2oca stats --data ../shared/behave-sample --split all --out target/stats --json"
)]
pub struct StatsArgs {
    /// The dataset's root folder.
    #[arg(long)]
    data: PathBuf,
    /// Folder for the figures and CSV files (created if needed).
    #[arg(long)]
    out: PathBuf,
    #[arg(long, value_enum, default_value = "test")]
    split: SplitChoice,
    /// Histogram bins per component.
    #[arg(long, default_value_t = 40)]
    bins: usize,
    #[arg(long)]
    json: bool,
}

pub fn run(args: StatsArgs) -> Result<()> {
    if args.bins == 0 || args.bins > 10_000 {
        bail!("--bins must be between 1 and 10000");
    }
    let report = positions(&PositionSettings {
        data: args.data,
        out: args.out,
        split: args.split.part(),
        bins: args.bins,
    })?;
    if args.json {
        return crate::print::emit(&serde_json::to_string_pretty(&report)?);
    }
    let mut text = format!(
        "{} sequences of the {} split\n",
        report.sequences.len(),
        report.split
    );
    for cam in &report.cameras {
        let ranges: Vec<String> = cam
            .histograms
            .iter()
            .zip(["x", "y", "z"])
            .map(|(h, c)| format!("{c} in [{:.1}, {:.1}] m", h.lo, h.hi))
            .collect();
        text.push_str(&format!(
            "camera {}: {} frames, {}\n",
            cam.camera,
            cam.frames,
            ranges.join(", ")
        ));
    }
    for f in &report.files {
        text.push_str(&format!("wrote {}\n", f.display()));
    }
    for p in &report.problems {
        eprintln!("warning: {p}");
    }
    crate::print::emit(&text)
}
