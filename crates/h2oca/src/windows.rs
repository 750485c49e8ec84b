//! `h2oca windows`: read a dataset, view it from its cameras and build the model's windows,
//! reporting counts and how long each stage took.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use h2oca_data::Dataset;
use h2oca_data::coords::{self, CoordinateSystem, Encoding, RotationOffsetKind};
use h2oca_data::split::SplitPart;
use h2oca_data::view::view;
use h2oca_data::windows::{self, WindowSpec};
use serde::Serialize;

use crate::body::load_model;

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

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum SplitChoice {
    Train,
    Test,
    All,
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
    /// `builtin`, or an SMPL / SMPL-H .npz, for J0 and the joints.
    #[arg(long, default_value = "builtin")]
    body: String,
    /// Cameras to use (comma-separated); all of each date's by default.
    #[arg(long, value_delimiter = ',')]
    camera: Option<Vec<usize>>,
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

#[derive(Serialize)]
struct Report {
    sequences: usize,
    tracks: usize,
    frames: usize,
    windows: usize,
    bytes_read: u64,
    read_s: f64,
    view_s: f64,
    windows_s: f64,
    problems: Vec<String>,
}

pub fn run(args: WindowsArgs) -> Result<()> {
    if args.width < 2 || args.stride == 0 {
        bail!("--width must be at least 2 and --stride at least 1");
    }
    let data = Dataset::open(&args.data)?;
    let model = load_model(&args.body)?;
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
    let mut problems = data.problems.clone();
    let mut sequences = Vec::new();
    let mut bytes_read = 0;
    let started = Instant::now();
    for name in data.sequence_names() {
        let part = data.split_part(&name);
        let wanted = match args.split {
            SplitChoice::All => true,
            SplitChoice::Train => part == SplitPart::Train,
            SplitChoice::Test => part == SplitPart::Test,
        };
        if !wanted {
            continue;
        }
        let seq = data.read_sequence(&name, &mut problems)?;
        for file in [
            h2oca_data::sequence::SMPL_FILE,
            h2oca_data::sequence::OBJECT_FILE,
        ] {
            bytes_read += std::fs::metadata(seq.dir.join(file))
                .map(|m| m.len())
                .unwrap_or(0);
        }
        let rig = data.rig(&seq.date, &mut problems)?;
        sequences.push((seq, rig));
    }
    let read_s = started.elapsed().as_secs_f64();

    let started = Instant::now();
    let mut features = Vec::new();
    let mut frames = 0;
    for (seq, rig) in &sequences {
        for camera in &rig.cameras {
            if args
                .camera
                .as_ref()
                .is_some_and(|c| !c.contains(&camera.index))
            {
                continue;
            }
            let track = view(seq, camera, &model)?;
            frames += track.len();
            features.push(coords::features(&track, encoding));
        }
    }
    let view_s = started.elapsed().as_secs_f64();

    let started = Instant::now();
    let spec = WindowSpec {
        width: args.width,
        masked: 4.min(args.width - 1),
        stride: args.stride,
    };
    let built = windows::build(&features, encoding.system, spec);
    let windows_s = started.elapsed().as_secs_f64();

    let report = Report {
        sequences: sequences.len(),
        tracks: features.len(),
        frames,
        windows: built.len(),
        bytes_read,
        read_s,
        view_s,
        windows_s,
        problems: problems.iter().map(|p| p.to_string()).collect(),
    };
    if args.json {
        crate::emit(&serde_json::to_string_pretty(&report)?)
    } else {
        let mut text = format!(
            "{} sequences, {} tracks (sequence x camera), {} frames -> {} windows of {}\n\
             read {:.1} MB in {:.3} s; views and coordinates {:.3} s; windows {:.3} s\n",
            report.sequences,
            report.tracks,
            report.frames,
            report.windows,
            args.width,
            report.bytes_read as f64 / 1e6,
            report.read_s,
            report.view_s,
            report.windows_s
        );
        for p in &report.problems {
            text.push_str(&format!("warning: {p}\n"));
        }
        crate::emit(&text)
    }
}
