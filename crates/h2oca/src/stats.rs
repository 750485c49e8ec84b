//! `h2oca stats`: dataset statistics (thesis Figures 3.1 and 3.2).

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use crate::split_choice::SplitChoice;
use h2oca_data::Dataset;
use h2oca_data::stats::{CameraPositions, object_positions};
use h2oca_geometry::Vec3;
use serde::Serialize;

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

#[derive(Serialize)]
struct Report {
    split: &'static str,
    sequences: Vec<String>,
    cameras: Vec<CameraPositions>,
    files: Vec<PathBuf>,
    problems: Vec<String>,
}

pub fn run(args: StatsArgs) -> Result<()> {
    if args.bins == 0 || args.bins > 10_000 {
        bail!("--bins must be between 1 and 10000");
    }
    crate::output_folder(&args.out)?;
    let data = Dataset::open(&args.data)?;
    let names: Vec<String> = data
        .sequence_names()
        .into_iter()
        .filter(|n| args.split.accepts(data.split_part(n)))
        .collect();
    let split = args.split.name();
    if names.is_empty() {
        bail!(
            "{}: no sequence in the {split} split (use --split all for every sequence)",
            args.data.display()
        );
    }
    let mut problems = data.problems.clone();
    let mut per_camera: BTreeMap<usize, Vec<Vec3>> = BTreeMap::new();
    for name in &names {
        let seq = data.read_sequence(name, &mut problems)?;
        let rig = data.rig(&seq.date, &mut problems)?;
        for camera in &rig.cameras {
            let camera_from_world = camera.world_from_camera.inverse();
            per_camera
                .entry(camera.index)
                .or_default()
                .extend(seq.object_trans.iter().map(|t| camera_from_world.apply(t)));
        }
    }
    let per_camera: Vec<(usize, Vec<Vec3>)> = per_camera.into_iter().collect();
    let stats = object_positions(&per_camera, args.bins);
    let files =
        h2oca_eval::figures::write_position_figures(&args.out, &stats, &format!("{split} split"))?;
    let report = Report {
        split,
        sequences: names,
        cameras: stats,
        files,
        problems: problems.iter().map(|p| p.to_string()).collect(),
    };
    if args.json {
        return crate::emit(&serde_json::to_string_pretty(&report)?);
    }
    let mut text = format!(
        "{} sequences of the {split} split\n",
        report.sequences.len()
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
    crate::emit(&text)
}
