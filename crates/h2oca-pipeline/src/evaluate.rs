//! Evaluation: every video of a split tracked by trained networks and the baselines, in each
//! mode, scored, tabulated and plotted.

use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

use h2oca_body::skeleton::pose_for_model;
use h2oca_body::{BodyModel, Shaped};
use h2oca_data::calib::Cameras;
use h2oca_data::split::SplitPart;
use h2oca_data::view::Track;
use h2oca_data::windows::WindowSpec;
use h2oca_data::{Dataset, Trajectory};
use h2oca_eval::evaluation::{Summary, VideoScore, write_per_video, write_plots};
use h2oca_geometry::Vec3;
use h2oca_track::baselines::{self, Baseline};
use h2oca_track::neighbour::NearestNeighbour;
use h2oca_track::{Mode, Tracker};
use serde::Serialize;

use crate::body::load_bodies;
use crate::render::{RenderOptions, render_sequence};
use crate::tracker::load_tracker;
use crate::video::{HumanInput, split_name, split_tracks};
use crate::{PipelineError, Progress, Result, output_folder};
use h2oca_eval::rhobin::HumanMeshes;
use h2oca_eval::score::{score_trajectory, scoring_points};
use rayon::prelude::*;

/// The nearest-neighbour baseline's name (it needs a training split, unlike the others).
pub const NEAREST: &str = "nearest-neighbour";

/// The baselines an evaluation runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Baselines {
    /// The closed-form ones.
    pub closed_form: Vec<Baseline>,
    /// Whether the nearest-neighbour one runs too.
    pub nearest_neighbour: bool,
}

impl Baselines {
    pub fn all() -> Self {
        Self {
            closed_form: Baseline::ALL.to_vec(),
            nearest_neighbour: true,
        }
    }

    pub fn none() -> Self {
        Self {
            closed_form: Vec::new(),
            nearest_neighbour: false,
        }
    }

    /// `all`, `none`, or a comma-separated list of names.
    pub fn parse(spec: &str) -> Result<Self> {
        match spec {
            "all" => Ok(Self::all()),
            "none" => Ok(Self::none()),
            list => {
                let mut chosen = Self::none();
                for name in list.split(',').map(str::trim) {
                    if name == NEAREST {
                        chosen.nearest_neighbour = true;
                    } else {
                        let b = name.parse::<Baseline>().map_err(|e| {
                            PipelineError::setting(
                                "--baselines",
                                format!("{e}, {NEAREST}, all or none"),
                            )
                        })?;
                        chosen.closed_form.push(b);
                    }
                }
                Ok(chosen)
            }
        }
    }

    fn count(&self) -> usize {
        self.closed_form.len() + usize::from(self.nearest_neighbour)
    }
}

/// What to evaluate and where the results go.
#[derive(Debug, Clone)]
pub struct EvalSettings {
    pub data: PathBuf,
    /// Trained networks (run folders or model files).
    pub models: Vec<PathBuf>,
    /// The split scored (`None`: every sequence).
    pub split: Option<SplitPart>,
    pub modes: Vec<Mode>,
    pub baselines: Baselines,
    /// The cameras that view each sequence.
    pub cameras: Cameras,
    /// The videos scored, as `<sequence>.<camera>` (all of the split and cameras when `None`).
    pub videos: Option<Vec<String>>,
    pub out: PathBuf,
    /// The dataset whose training split the nearest-neighbour baseline searches (`data` when
    /// `None`).
    pub train_data: Option<PathBuf>,
    /// The body models of `data`'s people (see [`load_bodies`]), for J0, the joints and the
    /// rigid attachment.
    pub body: String,
    /// Those of `train_data`'s people (`body` when `None`).
    pub train_body: Option<String>,
    pub device: String,
    /// The human inputs each method is scored with (the first leads the summary).
    pub inputs: Vec<HumanInput>,
    /// Animations of the first network's best, median and worst video (first input).
    pub renders: bool,
}

impl EvalSettings {
    /// Every baseline and mode on the test split of `data`, with renders, into `out`.
    pub fn new(data: impl Into<PathBuf>, models: Vec<PathBuf>, out: impl Into<PathBuf>) -> Self {
        Self {
            data: data.into(),
            models,
            split: Some(SplitPart::Test),
            modes: vec![Mode::Next(1), Mode::Next(4), Mode::Recursive],
            baselines: Baselines::all(),
            cameras: Cameras::All,
            videos: None,
            out: out.into(),
            train_data: None,
            body: "builtin".into(),
            train_body: None,
            device: "cpu".into(),
            inputs: HumanInput::ALL.to_vec(),
            renders: true,
        }
    }
}

/// How fast a network tracked every video of a mode, batched.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingSpeed {
    pub method: String,
    pub mode: Mode,
    pub frames: usize,
    pub seconds: f64,
}

impl TrackingSpeed {
    pub fn of(method: &str, mode: Mode, trajectories: &[Trajectory], seconds: f64) -> Self {
        Self {
            method: method.to_string(),
            mode,
            frames: trajectories.iter().map(Trajectory::len).sum(),
            seconds,
        }
    }

    pub fn frames_per_second(&self) -> f64 {
        self.frames as f64 / self.seconds.max(1e-9)
    }
}

impl fmt::Display for TrackingSpeed {
    /// `N frames in S s (R frames/s)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} frames in {:.3} s ({:.0} frames/s)",
            self.frames,
            self.seconds,
            self.frames_per_second()
        )
    }
}

/// One animation an evaluation made: `renders/renders.json` lists them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RenderedVideo {
    /// `best`, `median` or `worst`.
    pub which: String,
    pub video: String,
    pub method: String,
    pub mode: String,
    pub add_auc: f64,
    /// The GIF, relative to the evaluation's folder.
    pub file: PathBuf,
}

/// What an evaluation measured (and wrote to its folder).
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Videos (sequence x camera) scored.
    pub videos: usize,
    /// The networks' method names, in the order given.
    pub networks: Vec<String>,
    pub rows: Vec<VideoScore>,
    pub summary: Summary,
    pub speeds: Vec<TrackingSpeed>,
    pub renders: Vec<RenderedVideo>,
}

/// The mode the animations show: recursive when evaluated (the tracker a user runs), else next-4
/// (the thesis's reset interval), else the first.
fn render_mode(modes: &[Mode]) -> Option<Mode> {
    let has = |wanted: Mode| modes.iter().copied().find(|m| *m == wanted);
    has(Mode::Recursive)
        .or_else(|| has(Mode::Next(4)))
        .or_else(|| modes.first().copied())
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

/// The sequences the nearest-neighbour baseline may search in `index`: its training split,
/// less every sequence named as one of `evaluated`, so that no video is its own neighbour
/// (when the index is the evaluated dataset, or holds a copy of a sequence of it).
pub fn neighbour_sequences(index: &Dataset, evaluated: &[&str]) -> Vec<String> {
    index
        .sequence_names()
        .into_iter()
        .filter(|n| index.split_part(n) == SplitPart::Train)
        .filter(|n| !evaluated.contains(&n.as_str()))
        .collect()
}

/// The human's vertices every few frames as `given` to the trackers and as `truth` has it
/// (the same video), posed with `body`: for RHOBIN's vertex error.
pub fn human_meshes(given: &Track, truth: &Track, body: &BodyModel) -> Result<HumanMeshes> {
    let mut shaped: Option<Shaped> = None;
    HumanMeshes::new(given.len(), |t, true_one| {
        let track = if true_one { truth } else { given };
        if shaped
            .as_ref()
            .is_none_or(|s| s.betas != track.betas[t][..])
        {
            shaped = Some(body.shape(&track.betas[t])?);
        }
        let pose = pose_for_model(&track.pose[t], body.num_joints())?;
        let shape = shaped.as_ref().expect("just set");
        Ok(body.pose(shape, &pose, &track.trans[t])?.vertices)
    })
}

/// The nearest-neighbour baseline over the searchable windows, in `tracker`'s encoding.
fn nearest_neighbour(
    settings: &EvalSettings,
    tracks: &[Track],
    tracker: &Tracker,
) -> Result<NearestNeighbour> {
    let root = settings.train_data.as_ref().unwrap_or(&settings.data);
    let data = &Dataset::open(root)?;
    let bodies = load_bodies(settings.train_body.as_ref().unwrap_or(&settings.body))?;
    let evaluated: Vec<&str> = tracks.iter().map(|t| t.sequence.as_str()).collect();
    let spec = WindowSpec {
        width: tracker.visible() + tracker.masked(),
        masked: tracker.masked(),
        stride: 1,
    };
    let loaded = h2oca_data::load::windows(
        data,
        &neighbour_sequences(data, &evaluated),
        &bodies,
        &settings.cameras,
        &h2oca_data::load::Copies::default(),
        tracker.inputs().encoding,
        spec,
    )?;
    if loaded.set.is_empty() {
        return Err(PipelineError::unusable(
            root,
            "the training split has no windows for the nearest-neighbour baseline once the \
             evaluated sequences are left out; give another dataset with --train-data",
        ));
    }
    let device = h2oca_model::backend::device(&settings.device)?;
    Ok(NearestNeighbour::new(
        loaded.set,
        tracker.inputs().clone(),
        &device,
    ))
}

/// The videos an evaluation scores, with `input`'s human.
fn evaluated_tracks(
    settings: &EvalSettings,
    data: &Dataset,
    input: HumanInput,
    progress: Progress,
) -> Result<Vec<Track>> {
    let mut tracks = split_tracks(
        data,
        settings.split,
        &settings.cameras,
        &settings.body,
        input,
        progress,
    )?;
    if let Some(videos) = &settings.videos {
        tracks.retain(|t| videos.contains(&format!("{}.{}", t.sequence, t.camera)));
    }
    Ok(tracks)
}

/// The scoring points of each object the videos `tracks` show.
pub fn scoring_templates(data: &Dataset, tracks: &[Track]) -> Result<HashMap<String, Vec<Vec3>>> {
    let mut templates = HashMap::new();
    for track in tracks {
        if !templates.contains_key(&track.object) {
            let points = scoring_points(&data.template(&track.object)?);
            templates.insert(track.object.clone(), points);
        }
    }
    Ok(templates)
}

/// Tracks every video of the split with each network and baseline in each mode, scores each
/// trajectory, and writes `per_video.csv` / `.md`, `summary.json`, the plots and (when asked)
/// `renders/` into the output folder.
pub fn evaluate(settings: &EvalSettings, progress: Progress) -> Result<Evaluation> {
    if settings.modes.is_empty() {
        return Err(PipelineError::setting("--modes", "needs at least one mode"));
    }
    let distinct = |i: usize| !settings.inputs[..i].contains(&settings.inputs[i]);
    if settings.inputs.is_empty() || !(0..settings.inputs.len()).all(distinct) {
        return Err(PipelineError::setting(
            "--inputs",
            "needs at least one input, each named once",
        ));
    }
    output_folder(&settings.out)?;
    let trackers = settings
        .models
        .iter()
        .map(|m| {
            load_tracker(m, &settings.device).map_err(|e| PipelineError::Loading {
                path: m.clone(),
                source: Box::new(e),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let architectures: Vec<&str> = trackers.iter().map(|t| t.architecture().name()).collect();
    let names = method_names(&settings.models, &architectures);
    let data = Dataset::open(&settings.data)?;
    let inputs = settings
        .inputs
        .iter()
        .map(|&input| Ok((input, evaluated_tracks(settings, &data, input, progress)?)))
        .collect::<Result<Vec<_>>>()?;
    // The true human, for RHOBIN's alignment of the human and the object together.
    let loaded_clean;
    let clean: &[Track] = match inputs.iter().find(|(i, _)| *i == HumanInput::Clean) {
        Some((_, tracks)) => tracks,
        None => {
            loaded_clean = evaluated_tracks(settings, &data, HumanInput::Clean, progress)?;
            &loaded_clean
        }
    };
    let tracks = &inputs[0].1;
    if tracks.is_empty() {
        return Err(PipelineError::unusable(
            &settings.data,
            format!(
                "the {} split has no sequences (with the chosen cameras)",
                split_name(settings.split)
            ),
        ));
    }
    let bodies = load_bodies(&settings.body)?;
    let (visible, masked) = trackers
        .first()
        .map_or((8, 4), |t| (t.visible(), t.masked()));
    let nearest = match (settings.baselines.nearest_neighbour, trackers.first()) {
        (true, Some(tracker)) => Some(nearest_neighbour(settings, tracks, tracker)?),
        _ => None,
    };
    let methods = trackers.len() + settings.baselines.count();
    let bar = progress.bar(
        (tracks.len() * methods * settings.modes.len() * inputs.len()) as u64,
        "{msg} [{bar:30}] {pos}/{len} videos {per_sec} ETA {eta}",
    );
    let templates = scoring_templates(&data, tracks)?;
    let mut rows = Vec::new();
    let shown = render_mode(&settings.modes).filter(|_| settings.renders && !names.is_empty());
    let mut shown_runs = Vec::new();
    let mut speeds = Vec::new();
    for (k, (input, tracks)) in inputs.iter().enumerate() {
        let leading = k == 0;
        let humans: Vec<HumanMeshes> = tracks
            .par_iter()
            .zip(clean)
            .map(|(given, truth)| human_meshes(given, truth, bodies.get(given.gender)?))
            .collect::<Result<_>>()?;
        let neighbours = nearest.as_ref().map(|nn| {
            bar.set_message(format!("{NEAREST} search"));
            (nn, nn.neighbours(tracks, visible, masked))
        });
        for &mode in &settings.modes {
            let mut runs: Vec<(String, Vec<Trajectory>)> = Vec::new();
            for (tracker, name) in trackers.iter().zip(&names) {
                bar.set_message(format!("{name} {mode}"));
                let started = Instant::now();
                let trajectories = tracker.track(tracks, mode);
                let seconds = started.elapsed().as_secs_f64();
                if leading {
                    speeds.push(TrackingSpeed::of(name, mode, &trajectories, seconds));
                }
                runs.push((name.clone(), trajectories));
            }
            if leading && shown == Some(mode) {
                shown_runs = runs[0].1.clone();
            }
            for &b in &settings.baselines.closed_form {
                let trajectories = tracks
                    .iter()
                    .map(|t| {
                        let body = bodies.get(t.gender)?;
                        Ok(baselines::track(b, t, mode, visible, masked, body)?)
                    })
                    .collect::<Result<Vec<_>>>()?;
                runs.push((b.name().to_string(), trajectories));
            }
            if let Some((nn, found)) = &neighbours {
                runs.push((NEAREST.to_string(), nn.track(tracks, found, mode)));
            }
            for (method, trajectories) in runs {
                bar.set_message(format!("scoring {method} {mode}"));
                // Scoring (ADD-S and Chamfer's nearest-point queries) is most of an
                // evaluation's time: the videos in parallel, in order.
                let scored: Vec<VideoScore> = tracks
                    .par_iter()
                    .zip(&trajectories)
                    .zip(&humans)
                    .map(|((track, traj), human)| {
                        let points = &templates[&track.object];
                        let (scores, per_frame) =
                            score_trajectory(points, track, traj, Some(human));
                        bar.inc(1);
                        VideoScore {
                            video: format!("{}.{}", track.sequence, track.camera),
                            method: method.clone(),
                            mode: mode.to_string(),
                            input: input.name().to_string(),
                            scores,
                            add_by_frame: per_frame
                                .iter()
                                .enumerate()
                                .filter_map(|(t, e)| e.map(|e| (t, e.add)))
                                .collect(),
                        }
                    })
                    .collect();
                rows.extend(scored);
            }
        }
    }
    bar.finish_and_clear();
    let summary = Summary::of(&rows);
    write_per_video(&settings.out, &rows)?;
    summary.write(&settings.out)?;
    for (k, (input, _)) in inputs.iter().enumerate() {
        let suffix = if k == 0 {
            String::new()
        } else {
            format!("_{}", input.name())
        };
        write_plots(&settings.out, &rows, input.name(), &suffix)?;
    }
    let renders = match shown {
        Some(mode) => {
            progress.note(format_args!(
                "rendering the best, median and worst video of {}",
                names[0]
            ));
            write_renders(
                settings,
                &data,
                tracks,
                &shown_runs,
                &rows,
                (&names[0], mode, inputs[0].0.name()),
            )?
        }
        None => Vec::new(),
    };
    Ok(Evaluation {
        videos: inputs[0].1.len(),
        networks: names,
        rows,
        summary,
        speeds,
        renders,
    })
}

/// Animations of the best, median and worst video of `method` in `mode` (by ADD AUC) into
/// `out/renders`, listed in `out/renders/renders.json`.
fn write_renders(
    settings: &EvalSettings,
    data: &Dataset,
    tracks: &[Track],
    trajectories: &[Trajectory],
    rows: &[VideoScore],
    (method, mode, input): (&str, Mode, &str),
) -> Result<Vec<RenderedVideo>> {
    let mut scored: Vec<(usize, f64)> = tracks
        .iter()
        .enumerate()
        .filter_map(|(i, t)| {
            let video = format!("{}.{}", t.sequence, t.camera);
            rows.iter()
                .find(|r| {
                    r.video == video
                        && r.method == method
                        && r.mode == mode.to_string()
                        && r.input == input
                })
                .map(|r| (i, r.scores.add_auc))
        })
        .filter(|(_, auc)| auc.is_finite())
        .collect();
    if scored.is_empty() {
        return Ok(Vec::new());
    }
    scored.sort_by(|a, b| b.1.total_cmp(&a.1));
    let dir = settings.out.join("renders");
    let picks = [
        ("best", scored[0]),
        ("median", scored[scored.len() / 2]),
        ("worst", scored[scored.len() - 1]),
    ];
    let mut listed = Vec::new();
    for (which, (i, auc)) in picks {
        let (track, traj) = (&tracks[i], &trajectories[i]);
        let rendered = render_sequence(
            data,
            track,
            Some(traj),
            &settings.body,
            &dir.join(which),
            RenderOptions {
                size: (320, 240),
                every: 2,
                gif: true,
                png: false,
            },
        )?;
        let gif = rendered.gif.expect("asked for");
        listed.push(RenderedVideo {
            which: which.to_string(),
            video: format!("{}.{}", track.sequence, track.camera),
            method: method.to_string(),
            mode: mode.to_string(),
            add_auc: auc,
            file: relative(&gif, &settings.out),
        });
    }
    let text = serde_json::to_string_pretty(&listed).expect("renders serialise");
    h2oca_io::write_text(&dir.join("renders.json"), &text)?;
    Ok(listed)
}

fn relative(path: &Path, base: &Path) -> PathBuf {
    path.strip_prefix(base).unwrap_or(path).to_path_buf()
}

#[cfg(test)]
mod tests {
    use super::*;
    use h2oca_data::fixtures::{self, SEQUENCES};

    #[test]
    fn the_nearest_neighbour_never_searches_a_video_it_scores() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::write_dataset(dir.path()).unwrap();
        let data = Dataset::open(dir.path()).unwrap();
        let (train, test) = (SEQUENCES[0].0, SEQUENCES[1].0);
        assert_eq!(data.split_part(train), SplitPart::Train);
        // Scoring the test split: the training split is searched, and never a test sequence.
        assert_eq!(neighbour_sequences(&data, &[test]), [train]);
        // Scoring every sequence (`--split all`): the training one is scored, so not searched.
        assert!(neighbour_sequences(&data, &[train, test]).is_empty());
        // Another dataset's video of the same name as a training sequence.
        assert!(neighbour_sequences(&data, &[train]).is_empty());
        assert_eq!(neighbour_sequences(&data, &["Date01_Sub01_x"]), [train]);
    }

    #[test]
    fn baselines_parse_by_name_and_unknown_ones_name_the_choices() {
        assert_eq!(Baselines::parse("all").unwrap(), Baselines::all());
        assert_eq!(Baselines::parse("none").unwrap(), Baselines::none());
        let some = Baselines::parse("hold, nearest-neighbour").unwrap();
        assert_eq!(some.closed_form, [Baseline::Hold]);
        assert!(some.nearest_neighbour);
        let err = Baselines::parse("hold,teleport").unwrap_err().to_string();
        assert!(
            err.starts_with("--baselines: unknown baseline `teleport`")
                && err.ends_with("nearest-neighbour, all or none"),
            "{err}"
        );
    }
}
