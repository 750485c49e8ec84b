//! `h2oca render`: a sequence seen through one camera, the human blue, the ground-truth object
//! green and a prediction red (thesis Fig 4.2), as PNG frames and an animated GIF.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use h2oca_pipeline::render::{RenderOptions, render_sequence};
use h2oca_pipeline::trajectory_file::read_trajectory;

use crate::args::VideoArgs;

#[derive(Args)]
#[command(
    about = "Render a sequence with its ground truth and a prediction",
    long_about = "Draw sequence S as camera K sees it (its intrinsics; a 60-degree pinhole when \
                  the dataset has none): the human mesh (the body model posed by each frame's \
                  parameters) in blue, the ground-truth object in green, the predicted object \
                  of --pred (a trajectory in BEHAVE's object layout, as `h2oca track` writes) in \
                  red on the frames it predicts, a floor grid under the feet, and in a corner \
                  the frame and its errors (ADD, centre error). Writes DIR/frame_NNNNN.png for \
                  every N-th frame and, with --gif, DIR/animation.gif at the data's frame rate.",
    after_help = "Examples:\n  \
        h2oca render --data target/demo/data --sequence Date03_Sub03_boxlarge_lift --camera 1 --out target/render --gif\n  \
        h2oca render --data ../shared/behave-sample --sequence Date01_Sub01_backpack_back --camera 0 --pred traj.npz --out target/render --every 5 --gif"
)]
pub struct RenderArgs {
    #[command(flatten)]
    video: VideoArgs,
    /// A trajectory to draw in red (and score, frame by frame).
    #[arg(long)]
    pred: Option<PathBuf>,
    #[arg(long)]
    out: PathBuf,
    /// Also write DIR/animation.gif.
    #[arg(long)]
    gif: bool,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x480", value_parser = parse_size)]
    size: (u32, u32),
    /// Every N-th frame.
    #[arg(long, default_value_t = 1)]
    every: usize,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("`{s}` is not a size like 640x480");
    let (w, h) = s.split_once('x').ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return Err(format!("`{s}`: each side must be 16 to 8192 pixels"));
    }
    Ok((w, h))
}

pub fn run(args: RenderArgs) -> Result<()> {
    if args.every == 0 {
        bail!("--every must be at least 1");
    }
    h2oca_pipeline::output_folder(&args.out)?;
    let (data, track) = args.video.open()?;
    let prediction = match &args.pred {
        Some(p) => Some(read_trajectory(p, &track)?),
        None => None,
    };
    let r = render_sequence(
        &data,
        &track,
        prediction.as_ref(),
        &args.video.body,
        &args.out,
        RenderOptions {
            size: args.size,
            every: args.every,
            gif: args.gif,
            png: true,
        },
    )?;
    crate::print::emit(&format!(
        "{} frames of {} camera {} in {:.2} s ({:.0} frames/s drawing, {:.0} with the files) -> {}{}",
        r.frames,
        args.video.sequence,
        args.video.camera,
        r.total_s,
        r.frames as f64 / r.drawing_s.max(1e-9),
        r.frames as f64 / r.total_s.max(1e-9),
        args.out.display(),
        r.gif
            .map_or(String::new(), |g| format!(" and {}", g.display()))
    ))
}
