//! `h2oca windows`: read a dataset, view it from its cameras and build the model's windows,
//! reporting counts and how long each stage took.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use h2oca_data::calib::Cameras;
use h2oca_data::coords::{CoordinateSystem, Encoding, RotationOffsetKind};
use h2oca_data::windows::WindowSpec;
use h2oca_pipeline::windows::{WindowsSettings, build_windows};

use crate::args::SplitChoice;

#[derive(Clone, Copy, ValueEnum)]
enum System {
    Absolute,
    Offsets,
    CrossOffsets,
}

#[derive(Clone, Copy, ValueEnum)]
enum RotationOffsets {
    Componentwise,
    Geodesic,
}

#[derive(Args)]
#[command(
    about = "Build the model's windows from a dataset and report counts and timings",
    long_about = "Read every sequence of a dataset, express it in each camera (SMPL root and \
                  translation with BEHAVE's J0 correction, joints by forward kinematics), turn \
                  it into a coordinate system and cut windows of 12 frames (stride 1, every \
                  start used, never across a gap). Prints the window count and the time spent \
                  reading, viewing and windowing.",
    after_help = "Examples:\n  \
        h2oca windows --data ../shared/behave-sample\n  \
        h2oca windows --data data/synthetic --split train --system cross-offsets --json"
)]
pub struct WindowsArgs {
    /// The dataset's root folder.
    #[arg(long)]
    data: PathBuf,
    /// The body models that pose the people, for J0 and the joints: `builtin`, one
    /// SMPL / SMPL-H file (.pkl as released, or .npz), or a folder of them by gender
    /// (SMPLH_male.pkl, SMPLH_female.pkl, or male/model.npz ...).
    #[arg(long, default_value = "builtin", visible_alias = "body-dir")]
    body: String,
    /// Cameras to use: `all`, `one-per-sequence` (one camera a sequence, by a hash of its name) or comma-separated
    /// indices.
    #[arg(long, default_value = "all")]
    camera: Cameras,
    #[arg(long, value_enum, default_value = "all")]
    split: SplitChoice,
    #[arg(long, value_enum, default_value = "offsets")]
    system: System,
    #[arg(long, value_enum, default_value = "componentwise")]
    rotation_offsets: RotationOffsets,
    /// Frames per window.
    #[arg(long, default_value_t = 12)]
    width: usize,
    #[arg(long, default_value_t = 1)]
    stride: usize,
    #[arg(long)]
    json: bool,
}

pub fn run(args: WindowsArgs) -> Result<()> {
    if args.width < 2 || args.stride == 0 {
        bail!("--width must be at least 2 and --stride at least 1");
    }
    let encoding = Encoding {
        system: match args.system {
            System::Absolute => CoordinateSystem::Absolute,
            System::Offsets => CoordinateSystem::Offsets,
            System::CrossOffsets => CoordinateSystem::CrossOffsets,
        },
        rotation: match args.rotation_offsets {
            RotationOffsets::Componentwise => RotationOffsetKind::Componentwise,
            RotationOffsets::Geodesic => RotationOffsetKind::Geodesic,
        },
    };
    let report = build_windows(&WindowsSettings {
        data: args.data,
        body: args.body,
        cameras: args.camera,
        split: args.split.part(),
        encoding,
        spec: WindowSpec {
            width: args.width,
            masked: 4.min(args.width - 1),
            stride: args.stride,
        },
    })?;
    if args.json {
        crate::print::emit(&serde_json::to_string_pretty(&report)?)
    } else {
        let text = format!(
            "{} sequences, {} tracks (sequence x camera), {} frames -> {} windows of {}\n\
             read {:.1} MB and built the views in {:.3} s ({:.0} MB/s, {} threads); cut every window in {:.3} s\n",
            report.sequences,
            report.tracks,
            report.frames,
            report.windows,
            args.width,
            report.bytes_read as f64 / 1e6,
            report.read_and_view_s,
            report.bytes_read as f64 / 1e6 / report.read_and_view_s.max(1e-9),
            report.threads,
            report.windows_s
        );
        for p in &report.problems {
            eprintln!("warning: {p}");
        }
        crate::print::emit(&text)
    }
}
