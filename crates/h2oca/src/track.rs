//! `h2oca track`: one camera's view of a sequence tracked by a trained network.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use h2oca_pipeline::evaluate::TrackingSpeed;
use h2oca_pipeline::tracker::load_tracker;
use h2oca_pipeline::trajectory_file::write_trajectory;
use h2oca_track::Mode;

use crate::args::VideoArgs;

#[derive(Args)]
#[command(
    about = "Track the object of one sequence in one camera with a trained network",
    long_about = "Predict the object's pose in every frame of a sequence seen from camera K. The \
                  first 8 frames of each gap-free segment are the ground truth (hot start); \
                  after them, --mode next-N resets the object context and pose to the ground \
                  truth of the frames before the one predicted every N frames (next-1: each frame \
                  from ground truth alone; next-4), and --mode recursive never resets. The \
                  output is in BEHAVE's object_fit_all.npz layout, in camera K's frame: angles \
                  [T,3] and trans [T,3] (f32), frame_times, and predicted (bool per frame: false \
                  for the given frames).",
    after_help = "Examples:\n  \
        h2oca track --data target/synthetic --model runs/first --sequence Date03_Sub03_boxlarge_lift --camera 1 --mode next-4 --out traj.npz\n  \
        h2oca track --data ../shared/behave-sample --model runs/first --sequence Date01_Sub01_backpack_back --camera 0 --mode recursive --out traj.npz"
)]
pub struct TrackArgs {
    #[command(flatten)]
    video: VideoArgs,
    /// A run folder, or a model.safetensors written by `h2oca train`.
    #[arg(long)]
    model: PathBuf,
    /// next-N (next-1, next-4, ...) or recursive.
    #[arg(long, default_value = "next-1")]
    mode: Mode,
    #[arg(long)]
    out: PathBuf,
    /// `cpu`, or a GPU backend built in (`cuda`, `wgpu`).
    #[arg(long, default_value = "cpu")]
    device: String,
}

pub fn run(args: TrackArgs) -> Result<()> {
    h2oca_io::check_writable(&args.out)?;
    let tracker = load_tracker(&args.model, &args.device)?;
    let (_, track) = args.video.open()?;
    let started = Instant::now();
    let trajectories = tracker.track(std::slice::from_ref(&track), args.mode);
    let seconds = started.elapsed().as_secs_f64();
    let speed = TrackingSpeed::of("", args.mode, &trajectories, seconds);
    let trajectory = &trajectories[0];
    write_trajectory(&args.out, trajectory)?;
    let predicted = trajectory.predicted_frames();
    crate::print::emit(&format!(
        "{}: {} frames in camera {} ({predicted} predicted, {} given), mode {}, tracked {speed} -> {}",
        args.video.sequence,
        trajectory.len(),
        args.video.camera,
        trajectory.len() - predicted,
        args.mode,
        args.out.display()
    ))
}
