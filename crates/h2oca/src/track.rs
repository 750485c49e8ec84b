//! `h2oca track`: one camera's view of a sequence tracked by a trained network.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use h2oca_data::Dataset;
use h2oca_data::view::{Track, views};
use h2oca_io::NpzWriter;
use h2oca_model::{backend, weights};
use h2oca_track::{Mode, Tracker, Trajectory};

use crate::body::load_model;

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

/// One sequence seen from one camera: the options of the commands that read a video.
#[derive(Args)]
pub struct VideoArgs {
    /// The dataset's root folder.
    #[arg(long)]
    pub data: PathBuf,
    #[arg(long)]
    pub sequence: String,
    #[arg(long)]
    pub camera: usize,
    /// `builtin`, or an SMPL / SMPL-H .npz, for J0 and the joints.
    #[arg(long, default_value = "builtin")]
    pub body: String,
}

impl VideoArgs {
    /// The dataset and the video's track.
    pub fn open(&self) -> Result<(Dataset, Track)> {
        let data = Dataset::open(&self.data)?;
        let track = camera_track(&data, &self.sequence, self.camera, &self.body)?;
        Ok((data, track))
    }
}

/// A trained network and its inputs' preparation, from a run folder or its model file.
pub fn load_tracker(path: &Path, device_name: &str) -> Result<Tracker> {
    let device = backend::device(device_name).map_err(anyhow::Error::msg)?;
    let file = if path.is_dir() {
        path.join(crate::train::MODEL_FILE)
    } else {
        path.to_path_buf()
    };
    let (network, description) = weights::load(&file, &device)?;
    let inputs = description.inputs.with_context(|| {
        format!(
            "{}: the file does not record how its inputs were made (coordinate system and \
             normalisation); track with a model written by `h2oca train`",
            file.display()
        )
    })?;
    Ok(Tracker::new(network, inputs)?)
}

pub fn write_trajectory(path: &Path, t: &Trajectory) -> Result<()> {
    let n = t.frame_times.len();
    let f32s = |v: &[h2oca_geometry::Vec3]| -> Vec<f32> {
        v.iter().flat_map(|p| p.iter().map(|&x| x as f32)).collect()
    };
    let mut w = NpzWriter::new(false);
    w.add("angles", &[n, 3], &f32s(&t.rotation));
    w.add("trans", &[n, 3], &f32s(&t.translation));
    w.add_strings("frame_times", &[n], &t.frame_times);
    w.add("predicted", &[n], &t.predicted);
    Ok(w.write(path)?)
}

/// One sequence of `data` seen from `camera` (with `body`, `builtin` or a file,
/// for J0 and the joints); the problems found are printed as warnings.
pub fn camera_track(data: &Dataset, sequence: &str, camera: usize, body: &str) -> Result<Track> {
    let root = &data.root;
    if !data.sequence_names().iter().any(|n| n == sequence) {
        bail!(
            "{}: no sequence `{sequence}` (`h2oca inspect --data {}` lists them)",
            root.display(),
            root.display()
        );
    }
    let mut problems = Vec::new();
    let seq = data.read_sequence(sequence, &mut problems)?;
    let rig = data.rig(&seq.date, &mut problems)?;
    for p in &problems {
        eprintln!("warning: {p}");
    }
    let Some(camera) = rig.cameras.iter().find(|c| c.index == camera) else {
        let have: Vec<String> = rig.cameras.iter().map(|c| c.index.to_string()).collect();
        bail!(
            "{}: camera {camera} is not in {}'s calibration (cameras: {})",
            root.display(),
            seq.date,
            have.join(", ")
        );
    };
    let body = load_model(body)?;
    Ok(views(&seq, std::slice::from_ref(camera), &body)?.remove(0))
}

pub fn run(args: TrackArgs) -> Result<()> {
    h2oca_io::check_writable(&args.out)?;
    let tracker = load_tracker(&args.model, &args.device)?;
    let (_, track) = args.video.open()?;
    let started = Instant::now();
    let trajectories = tracker.track(std::slice::from_ref(&track), args.mode);
    let speed = tracking_speed(&trajectories, started.elapsed());
    let trajectory = &trajectories[0];
    write_trajectory(&args.out, trajectory)?;
    let predicted = trajectory.predicted.iter().filter(|&&p| p).count();
    crate::emit(&format!(
        "{}: {} frames in camera {} ({predicted} predicted, {} given), mode {}, tracked {speed} -> {}",
        args.video.sequence,
        trajectory.frame_times.len(),
        args.video.camera,
        trajectory.frame_times.len() - predicted,
        args.mode,
        args.out.display()
    ))
}

/// "N frames in S s (R frames/s)": how fast `trajectories` were tracked in `elapsed`.
pub(crate) fn tracking_speed(trajectories: &[Trajectory], elapsed: Duration) -> String {
    let frames: usize = trajectories.iter().map(|t| t.frame_times.len()).sum();
    let seconds = elapsed.as_secs_f64();
    format!(
        "{frames} frames in {seconds:.3} s ({:.0} frames/s)",
        frames as f64 / seconds.max(1e-9)
    )
}
