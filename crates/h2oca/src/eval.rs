//! `h2oca eval`: every (sequence, camera) of a split tracked by trained networks and the
//! baselines, in each mode, scored and tabulated.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use h2oca_data::Dataset;
use h2oca_data::split::SplitPart;
use h2oca_data::view::{Track, views};
use h2oca_data::windows::WindowSpec;
use h2oca_eval::evaluation::{VideoScore, write_per_video, write_plots, write_summary};
use h2oca_geometry::Vec3;
use h2oca_track::baselines::{self, Baseline};
use h2oca_track::neighbour::NearestNeighbour;
use h2oca_track::{Mode, Trajectory};
use indicatif::{ProgressBar, ProgressStyle};

use crate::body::load_model;
use crate::metrics::Prediction;
use crate::metrics::{score_track, scoring_points};
use crate::render::{RenderOptions, render_sequence};
use crate::split_choice::SplitChoice;
use crate::track::load_tracker;

#[derive(Args)]
#[command(
    about = "Evaluate trained networks and the baselines on a split",
    long_about = "Track every (sequence, camera) of a split with each --model and each baseline, \
                  in each mode, and score every trajectory against the ground truth (the \
                  metrics of `h2oca metrics`). DIR gets per_video.csv and per_video.md (one row \
                  per video, method and mode, as the thesis's Table A.2), summary.json (the \
                  means per method and mode: {\"methods\": {NAME: {MODE: {metric: value}}}}), \
                  per mode add_recall_<mode>.png (ADD recall against the threshold) and \
                  add_over_time_<mode>.png (mean ADD at each frame), and renders/: animations \
                  of the first network's best, median and worst video (by ADD AUC, in next-4 \
                  when it is evaluated) with renders/renders.json naming them.",
    after_help = "Examples:\n  \
        h2oca eval --data target/synthetic --model runs/first --out runs/first/eval\n  \
        h2oca eval --data target/synthetic --model runs/first --model runs/encoder --modes next-1,recursive --baselines hold,constant-velocity --out eval"
)]
pub struct EvalArgs {
    #[arg(long)]
    data: PathBuf,
    /// Trained networks (run folders); repeat for several.
    #[arg(long, required = true)]
    model: Vec<PathBuf>,
    #[arg(long, value_enum, default_value = "test")]
    split: SplitChoice,
    #[arg(long, value_delimiter = ',', default_value = "next-1,next-4,recursive")]
    modes: Vec<Mode>,
    /// `all`, `none`, or a comma-separated list (hold, constant-velocity, rigid-attachment,
    /// nearest-neighbour).
    #[arg(long, default_value = "all")]
    baselines: String,
    /// Cameras to use (comma-separated); all by default.
    #[arg(long, value_delimiter = ',')]
    cameras: Option<Vec<usize>>,
    #[arg(long)]
    out: PathBuf,
    /// The dataset whose training split the nearest-neighbour baseline searches (by default
    /// --data, less the sequences evaluated).
    #[arg(long)]
    train_data: Option<PathBuf>,
    /// `builtin`, or an SMPL / SMPL-H .npz, for J0, the joints and the rigid attachment.
    #[arg(long, default_value = "builtin")]
    body: String,
    /// `cpu`, or a GPU backend built in (`cuda`, `wgpu`).
    #[arg(long, default_value = "cpu")]
    device: String,
    /// Leave out the animations.
    #[arg(long)]
    no_renders: bool,
}

/// The mode the animations show: next-4 when evaluated (the thesis's reset interval), else the
/// first.
fn render_mode(modes: &[Mode]) -> Option<Mode> {
    modes
        .iter()
        .copied()
        .find(|m| *m == Mode::Next(4))
        .or_else(|| modes.first().copied())
}

/// Animations of the best, median and worst video of `method` in `mode` (by ADD AUC) into
/// `out/renders`, listed in `out/renders/renders.json`.
fn write_renders(
    args: &EvalArgs,
    data: &Dataset,
    tracks: &[Track],
    trajectories: &[Trajectory],
    rows: &[VideoScore],
    (method, mode): (&str, Mode),
) -> Result<()> {
    let mut scored: Vec<(usize, f64)> = tracks
        .iter()
        .enumerate()
        .filter_map(|(i, t)| {
            let video = format!("{}.{}", t.sequence, t.camera);
            rows.iter()
                .find(|r| r.video == video && r.method == method && r.mode == mode.to_string())
                .map(|r| (i, r.scores.add_auc))
        })
        .filter(|(_, auc)| auc.is_finite())
        .collect();
    if scored.is_empty() {
        return Ok(());
    }
    scored.sort_by(|a, b| b.1.total_cmp(&a.1));
    let dir = args.out.join("renders");
    let picks = [
        ("best", scored[0]),
        ("median", scored[scored.len() / 2]),
        ("worst", scored[scored.len() - 1]),
    ];
    let mut listed = Vec::new();
    for (which, (i, auc)) in picks {
        let (track, traj) = (&tracks[i], &trajectories[i]);
        let prediction = Prediction {
            rotation: traj.rotation.clone(),
            translation: traj.translation.clone(),
            counted: traj.predicted.clone(),
        };
        let folder = dir.join(which);
        let rendered = render_sequence(
            data,
            track,
            Some(&prediction),
            &args.body,
            &folder,
            RenderOptions {
                size: (320, 240),
                every: 2,
                gif: true,
                png: false,
            },
        )?;
        let gif = rendered.gif.expect("asked for");
        let file = gif.strip_prefix(&args.out).unwrap_or(&gif).to_path_buf();
        listed.push(serde_json::json!({
            "which": which,
            "video": format!("{}.{}", track.sequence, track.camera),
            "method": method,
            "mode": mode.to_string(),
            "add_auc": auc,
            "file": file,
        }));
    }
    let text = serde_json::to_string_pretty(&listed)?;
    h2oca_io::write_atomic(&dir.join("renders.json"), |w| {
        std::io::Write::write_all(w, text.as_bytes())
    })?;
    Ok(())
}

/// The nearest-neighbour baseline's name (it needs the training split, unlike the others).
const NEAREST: &str = "nearest-neighbour";

/// The closed-form baselines asked for, and whether the nearest-neighbour one is.
fn parse_baselines(spec: &str) -> Result<(Vec<Baseline>, bool)> {
    match spec {
        "all" => Ok((Baseline::ALL.to_vec(), true)),
        "none" => Ok((Vec::new(), false)),
        list => {
            let mut nearest = false;
            let mut out = Vec::new();
            for name in list.split(',').map(str::trim) {
                if name == NEAREST {
                    nearest = true;
                } else {
                    out.push(
                        name.parse::<Baseline>()
                            .map_err(|e| anyhow::anyhow!("{e}, {NEAREST}, all or none"))?,
                    );
                }
            }
            Ok((out, nearest))
        }
    }
}

/// The nearest-neighbour baseline over the training split's windows, in `tracker`'s encoding.
/// Its index is the training split of `--train-data` (by default `--data`), less every sequence
/// of the name of one being evaluated, so that no video is its own neighbour.
fn nearest_neighbour(
    args: &EvalArgs,
    tracks: &[Track],
    tracker: &h2oca_track::Tracker,
) -> Result<NearestNeighbour> {
    let root = args.train_data.as_ref().unwrap_or(&args.data);
    let data = &Dataset::open(root)?;
    let body = load_model(&args.body)?;
    let names: Vec<String> = data
        .sequence_names()
        .into_iter()
        .filter(|n| data.split_part(n) == SplitPart::Train)
        .filter(|n| !tracks.iter().any(|t| &t.sequence == n))
        .collect();
    let spec = WindowSpec {
        width: tracker.visible() + tracker.masked(),
        masked: tracker.masked(),
        stride: 1,
    };
    let loaded = h2oca_data::load::windows(
        data,
        &names,
        &body,
        args.cameras.as_deref(),
        tracker.inputs().encoding,
        spec,
    )?;
    if loaded.set.is_empty() {
        bail!(
            "{}: the training split has no windows for the nearest-neighbour baseline once the \
             evaluated sequences are left out; give another dataset with --train-data",
            root.display()
        );
    }
    let device = h2oca_model::backend::device(&args.device).map_err(anyhow::Error::msg)?;
    Ok(NearestNeighbour::new(
        loaded.set,
        tracker.inputs().clone(),
        &device,
    ))
}

/// The split's tracks from the chosen cameras.
fn load_tracks(args: &EvalArgs, data: &Dataset) -> Result<Vec<Track>> {
    let body = load_model(&args.body)?;
    let mut tracks = Vec::new();
    for name in data.sequence_names() {
        if !args.split.accepts(data.split_part(&name)) {
            continue;
        }
        let mut problems = Vec::new();
        let seq = data.read_sequence(&name, &mut problems)?;
        let rig = data.rig(&seq.date, &mut problems)?;
        for p in problems {
            eprintln!("warning: {p}");
        }
        let cameras: Vec<_> = rig
            .cameras
            .iter()
            .filter(|c| args.cameras.as_ref().is_none_or(|w| w.contains(&c.index)))
            .cloned()
            .collect();
        tracks.extend(views(&seq, &cameras, &body)?);
    }
    Ok(tracks)
}

/// A method's name: the network's architecture, or the run folder's name when two share one.
fn method_names(models: &[PathBuf], architectures: &[&str]) -> Vec<String> {
    architectures
        .iter()
        .zip(models)
        .map(|(a, m)| {
            if architectures.iter().filter(|b| *b == a).count() > 1 {
                let folder = m.file_name().map(|n| n.to_string_lossy().into_owned());
                format!("{a} ({})", folder.unwrap_or_default())
            } else {
                a.to_string()
            }
        })
        .collect()
}

pub fn run(args: EvalArgs) -> Result<()> {
    let (baselines, with_nearest) = parse_baselines(&args.baselines)?;
    if args.modes.is_empty() {
        bail!("--modes needs at least one mode");
    }
    crate::output_folder(&args.out)?;
    let trackers = args
        .model
        .iter()
        .map(|m| load_tracker(m, &args.device).with_context(|| format!("loading {}", m.display())))
        .collect::<Result<Vec<_>>>()?;
    let architectures: Vec<&str> = trackers.iter().map(|t| t.architecture().name()).collect();
    let names = method_names(&args.model, &architectures);
    let data = Dataset::open(&args.data)?;
    let tracks = load_tracks(&args, &data)?;
    if tracks.is_empty() {
        bail!(
            "{}: the {} split has no sequences (with the chosen cameras)",
            args.data.display(),
            args.split.name()
        );
    }
    let body = load_model(&args.body)?;
    let (visible, masked) = trackers
        .first()
        .map_or((8, 4), |t| (t.visible(), t.masked()));

    let nearest = if with_nearest {
        Some(nearest_neighbour(&args, &tracks, &trackers[0])?)
    } else {
        None
    };
    let methods = trackers.len() + baselines.len() + usize::from(nearest.is_some());
    let bar = ProgressBar::new((tracks.len() * methods * args.modes.len()) as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} videos {per_sec} ETA {eta}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let mut templates: HashMap<String, Vec<Vec3>> = HashMap::new();
    let mut rows = Vec::new();
    let shown = render_mode(&args.modes).filter(|_| !args.no_renders);
    let mut shown_runs = Vec::new();
    let mut speeds = Vec::new();
    for &mode in &args.modes {
        let mut runs: Vec<(String, Vec<Trajectory>)> = Vec::new();
        for (tracker, name) in trackers.iter().zip(&names) {
            bar.set_message(format!("{name} {mode}"));
            let started = Instant::now();
            let trajectories = tracker.track(&tracks, mode);
            let speed = crate::track::tracking_speed(&trajectories, started.elapsed());
            speeds.push(format!("{name} {mode}: {speed}"));
            runs.push((name.clone(), trajectories));
        }
        if shown == Some(mode) {
            shown_runs = runs[0].1.clone();
        }
        for &b in &baselines {
            let trajectories = tracks
                .iter()
                .map(|t| baselines::track(b, t, mode, visible, masked, &body))
                .collect::<Result<Vec<_>, _>>()?;
            runs.push((b.name().to_string(), trajectories));
        }
        if let Some(nn) = &nearest {
            bar.set_message(format!("{NEAREST} {mode}"));
            runs.push((
                NEAREST.to_string(),
                nn.track(&tracks, mode, visible, masked),
            ));
        }
        for (method, trajectories) in runs {
            bar.set_message(format!("scoring {method} {mode}"));
            for (track, traj) in tracks.iter().zip(&trajectories) {
                if !templates.contains_key(&track.object) {
                    let points = scoring_points(&data.template(&track.object)?);
                    templates.insert(track.object.clone(), points);
                }
                let (scores, per_frame) = score_track(
                    &templates[&track.object],
                    track,
                    &traj.rotation,
                    &traj.translation,
                    &traj.predicted,
                );
                rows.push(VideoScore {
                    video: format!("{}.{}", track.sequence, track.camera),
                    method: method.clone(),
                    mode: mode.to_string(),
                    scores,
                    add_by_frame: per_frame
                        .iter()
                        .enumerate()
                        .filter_map(|(t, e)| e.map(|e| (t, e.add)))
                        .collect(),
                });
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    write_per_video(&args.out, &rows)?;
    write_summary(&args.out, &rows)?;
    write_plots(&args.out, &rows)?;
    if let Some(mode) = shown {
        eprintln!("rendering the best, median and worst video of {}", names[0]);
        write_renders(&args, &data, &tracks, &shown_runs, &rows, (&names[0], mode))?;
    }
    summary_text(&args.out, &rows, tracks.len(), &speeds)
}

/// The means per method and mode, and the networks' tracking speeds, printed.
fn summary_text(out: &Path, rows: &[VideoScore], videos: usize, speeds: &[String]) -> Result<()> {
    let summary = h2oca_eval::evaluation::summary(rows);
    let mut text = format!("{videos} videos -> {}\n", out.display());
    text += "method              mode        ADD AUC %  ADD-S AUC %  CD cm   trans cm  rot deg\n";
    for (method, modes) in &summary {
        for (mode, m) in modes {
            text += &format!(
                "{method:<19} {mode:<11} {:>9.2}  {:>11.2}  {:>6.2}  {:>8.2}  {:>7.2}\n",
                m["add_auc"], m["adds_auc"], m["cd_cm"], m["trans_err_cm"], m["rot_err_deg"]
            );
        }
    }
    text += "tracking speed (the networks, every video batched)\n";
    for speed in speeds {
        text += &format!("  {speed}\n");
    }
    crate::emit(&text)
}
