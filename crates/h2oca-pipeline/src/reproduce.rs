//! Reproducing the thesis: the four networks of its Table 4.1 trained with its recipe
//! (`--preset thesis`), scored with the baselines on the test split, and its Tables 4.1, 4.2,
//! 4.3 and A.2 written with the published numbers beside ours. The time it will take is
//! measured and said before any training; an interrupted run, run again, resumes its trainings.

use std::path::PathBuf;
use std::time::Instant;

use h2oca_data::Dataset;
use h2oca_data::calib::Cameras;
use h2oca_data::normalise::Normaliser;
use h2oca_data::split::SplitPart;
use h2oca_data::windows::WindowSet;
use h2oca_eval::published;
use h2oca_eval::report::{self, Block};
use h2oca_eval::score::score_trajectory;
use h2oca_eval::table::write_records;
use h2oca_eval::thesis_tables::{self, Methods, Table};
use h2oca_model::schedule::Schedule;
use h2oca_model::train::Trainer;
use h2oca_model::{backend, weights};
use h2oca_track::baselines::{self, Baseline};
use h2oca_track::neighbour::NearestNeighbour;
use h2oca_track::{Mode, Tracker};

use crate::ablate::{SETUPS, Setup};
use crate::body::load_bodies;
use crate::evaluate::{Baselines, EvalSettings, Evaluation, NEAREST, evaluate, human_meshes};
use crate::run::{Preset, RunConfig, RunFolder};
use crate::train::{estimate, resumable_run, train_or_resume, training_windows};
use crate::video::{HumanInput, split_tracks};
use crate::{PipelineError, Progress, Result, output_folder};

/// The thesis's camera: Table 4.1 scores it alone.
pub const THESIS_CAMERA: usize = 3;

/// The quick recipe's half cycle of the learning rate, in steps.
const QUICK_HALF_CYCLE_STEPS: u64 = 10;

/// What to reproduce, from which data, into which folder.
#[derive(Debug, Clone)]
pub struct ReproduceSettings {
    /// A dataset in BEHAVE's layout with its split.
    pub data: PathBuf,
    /// Its people's body models (see [`load_bodies`]).
    pub body: String,
    pub out: PathBuf,
    /// The recipe at a small size (64-wide networks, 2 epochs: one teacher-forced, one
    /// chained): the whole path in minutes, not the thesis's numbers.
    pub quick: bool,
    /// Say what it would take and stop.
    pub estimate_only: bool,
}

/// One training the tables need, and what is left of it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedRun {
    pub label: &'static str,
    pub folder: PathBuf,
    pub epochs_left: usize,
    /// Expected seconds on this machine.
    pub seconds: f64,
}

/// The work ahead, as measured before it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub training_windows: usize,
    pub runs: Vec<PlannedRun>,
    pub evaluation_seconds: f64,
}

impl Plan {
    pub fn seconds(&self) -> f64 {
        self.runs.iter().map(|r| r.seconds).sum::<f64>() + self.evaluation_seconds
    }

    /// The plan in lines: each run, the evaluation and the total.
    pub fn describe(&self) -> String {
        let mut out = format!(
            "{} networks to train on {} training windows, then the evaluation; on this machine:\n",
            self.runs.len(),
            self.training_windows
        );
        for r in &self.runs {
            out += &format!(
                "  {:<28} {:>3} epochs left, about {}\n",
                r.label,
                r.epochs_left,
                duration(r.seconds)
            );
        }
        out += &format!(
            "  {:<28}                 about {}\n  in all: about {}; interrupted, run it again \
             to resume",
            "evaluation",
            duration(self.evaluation_seconds),
            duration(self.seconds())
        );
        out
    }
}

/// `1 h 05 min`, `12 min`, `40 s`.
pub fn duration(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min", s / 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

/// What a reproduction did.
#[derive(Debug, Clone)]
pub struct Reproduction {
    pub plan: Plan,
    /// `None` with `estimate_only`.
    pub done: Option<Reproduced>,
}

/// The tables written, and the evaluation behind them.
#[derive(Debug, Clone)]
pub struct Reproduced {
    pub evaluation: Evaluation,
    pub tables: Vec<Table>,
    pub markdown: PathBuf,
    pub html: PathBuf,
    pub csv: Vec<PathBuf>,
    pub seconds: f64,
}

/// The thesis's setups (the ablation's first four).
fn thesis_setups() -> &'static [Setup] {
    &SETUPS[..4]
}

/// The run configuration of `setup`: the thesis preset, its variant, the body models.
pub fn run_config(settings: &ReproduceSettings, setup: &Setup) -> Result<RunConfig> {
    let mut run = RunConfig::preset(Preset::Thesis);
    run.variant = setup.variant;
    setup.variant.apply(&mut run.train);
    run.body = settings.body.clone();
    if settings.quick {
        let model = &mut run.train.model;
        (model.d_model, model.heads, model.feed_forward) = (64, 4, 256);
        run.train.epochs = 2;
        run.train.chain_from_epoch = 1;
        // A cycle of the thesis's 2000 steps would hold a small run at its lowest rate.
        run.train.schedule = Schedule::Cyclic {
            base_lr: 1e-7,
            half_cycle_steps: QUICK_HALF_CYCLE_STEPS,
        };
    }
    run.validated("the thesis preset")
}

/// The runs' folders and configurations; a folder holding a run trained with other settings
/// is refused before anything trains.
fn planned_configs(settings: &ReproduceSettings) -> Result<Vec<(Setup, PathBuf, RunConfig)>> {
    thesis_setups()
        .iter()
        .map(|setup| {
            let folder = settings.out.join("runs").join(setup.folder);
            let config = run_config(settings, setup)?;
            resumable_run(&folder, &config)?;
            Ok((*setup, folder, config))
        })
        .collect()
}

/// The evaluation the tables need: every network, hold and the nearest neighbour, at n = 1,
/// n = 4 and recursively, with clean and regressor input, on camera 3 of the test split (the
/// thesis's camera; the nearest neighbour searches camera 3's training windows, which on
/// BEHAVE already take 2 GB).
fn eval_settings(settings: &ReproduceSettings, models: Vec<PathBuf>) -> EvalSettings {
    EvalSettings {
        baselines: Baselines {
            closed_form: vec![Baseline::Hold],
            nearest_neighbour: true,
        },
        cameras: Cameras::Only(vec![THESIS_CAMERA]),
        body: settings.body.clone(),
        renders: false,
        ..EvalSettings::new(&settings.data, models, settings.out.join("eval"))
    }
}

/// Table A.2's videos on the other cameras, those of them the test split has.
fn other_listed_videos(data: &Dataset) -> Vec<String> {
    let tests: Vec<String> = data
        .sequence_names()
        .into_iter()
        .filter(|n| data.split_part(n) == SplitPart::Test)
        .collect();
    published::table_a2()
        .into_iter()
        .map(|r| r.video)
        .filter(|v| {
            v.rsplit_once('.').is_some_and(|(sequence, camera)| {
                camera != THESIS_CAMERA.to_string() && tests.iter().any(|t| t == sequence)
            })
        })
        .collect()
}

/// The rest of Table A.2: the thesis's model (trained with the next-4 loss) on `videos`, at
/// n = 1 and recursively, with clean input.
fn listed_eval_settings(
    settings: &ReproduceSettings,
    model: PathBuf,
    videos: Vec<String>,
) -> EvalSettings {
    EvalSettings {
        baselines: Baselines::none(),
        modes: vec![Mode::Next(1), Mode::Recursive],
        inputs: vec![HumanInput::Clean],
        videos: Some(videos),
        body: settings.body.clone(),
        renders: false,
        ..EvalSettings::new(&settings.data, vec![model], settings.out.join("eval-a2"))
    }
}

/// A network of `run`'s architecture, untrained: it tracks as fast as the trained one will.
fn untrained_tracker(run: &RunConfig, sample: &WindowSet) -> Result<Tracker> {
    let device = backend::device("cpu")?;
    let trainer = Trainer::new(run.train.clone(), Normaliser::fit(sample), &device);
    let inputs = weights::Inputs {
        encoding: run.encoding,
        normaliser: trainer.normaliser.clone(),
    };
    Ok(Tracker::new(trainer.network(), inputs)?)
}

/// The evaluation's expected seconds: one test video tracked by each network (untrained, of
/// its architecture) in each mode and scored as the evaluation scores it, scaled to every
/// video, method, mode and input.
fn evaluation_estimate(
    eval: &EvalSettings,
    configs: &[(Setup, PathBuf, RunConfig)],
    sample: &WindowSet,
    searched: usize,
    progress: Progress,
) -> Result<f64> {
    let data = Dataset::open(&eval.data)?;
    let tracks = split_tracks(
        &data,
        eval.split,
        &eval.cameras,
        &eval.body,
        HumanInput::Clean,
        progress,
    )?;
    let Some(track) = tracks.first() else {
        return Err(PipelineError::unusable(
            &eval.data,
            "the test split has no sequences: split.json must list the test sequences",
        ));
    };
    let scale = tracks.iter().map(|t| t.len()).sum::<usize>() as f64 / track.len().max(1) as f64
        * eval.inputs.len() as f64;
    let threads = rayon::current_num_threads().max(1) as f64;
    let mut seconds = 0.0;
    let video = std::slice::from_ref(track);
    let trackers = configs
        .iter()
        .map(|(_, _, run)| untrained_tracker(run, sample))
        .collect::<Result<Vec<_>>>()?;
    for tracker in &trackers {
        for &mode in &eval.modes {
            let started = Instant::now();
            tracker.track(video, mode);
            seconds += started.elapsed().as_secs_f64() * scale;
        }
    }
    // The nearest neighbour's search grows with the windows it searches.
    let tracker = &trackers[0];
    let device = backend::device("cpu")?;
    let nn = NearestNeighbour::new(sample.clone(), tracker.inputs().clone(), &device);
    let searched = searched as f64 / sample.len().max(1) as f64;
    // One search serves every mode.
    let started = Instant::now();
    let found = nn.neighbours(video, tracker.visible(), tracker.masked());
    seconds += started.elapsed().as_secs_f64() * scale * searched;
    for &mode in &eval.modes {
        let started = Instant::now();
        nn.track(video, &found, mode);
        seconds += started.elapsed().as_secs_f64() * scale;
    }
    let bodies = load_bodies(&eval.body)?;
    let body = bodies.get(track.gender)?;
    let points = h2oca_eval::score::scoring_points(&data.template(&track.object)?);
    let started = Instant::now();
    let trajectory = baselines::track(Baseline::Hold, track, Mode::Recursive, 8, 4, body)?;
    let human = human_meshes(track, track, body)?;
    score_trajectory(&points, track, &trajectory, Some(&human));
    let methods = configs.len() + eval.baselines.closed_form.len() + 1;
    // Both cores score videos side by side.
    seconds +=
        started.elapsed().as_secs_f64() * scale * (methods * eval.modes.len()) as f64 / threads;
    Ok(seconds)
}

/// Measures the work, says it, and (unless only the estimate was asked) trains, evaluates and
/// writes the tables into `out`: `tables.md`, `tables.html` and a CSV per table.
pub fn reproduce(settings: &ReproduceSettings, progress: Progress) -> Result<Reproduction> {
    let started = Instant::now();
    output_folder(&settings.out)?;
    let configs = planned_configs(settings)?;
    progress.note("measuring how long the trainings will take");
    let (train, val) = training_windows(&settings.data, &configs[0].2, progress)?;
    if train.is_empty() {
        return Err(PipelineError::unusable(
            &settings.data,
            "the training split has no windows on the thesis's camera 3: split.json must list \
             training sequences, and calibs/ hold camera 3's extrinsics for their dates",
        ));
    }
    let mut runs = Vec::new();
    for (setup, folder, config) in &configs {
        let done = match RunFolder::new(folder) {
            run if run.exists() && run.history_path().is_file() => run.history()?.len(),
            _ => 0,
        };
        let e = estimate(&train, &val, config, done)?;
        runs.push(PlannedRun {
            label: setup.label,
            folder: folder.clone(),
            epochs_left: e.epochs_left,
            seconds: e.seconds,
        });
    }
    let models: Vec<PathBuf> = configs.iter().map(|c| c.1.clone()).collect();
    let eval = eval_settings(settings, models.clone());
    let plan = Plan {
        training_windows: train.len(),
        evaluation_seconds: evaluation_estimate(
            &eval,
            &configs,
            &train.first(1024),
            train.len() + val.len(),
            progress,
        )?,
        runs,
    };
    drop((train, val));
    if settings.estimate_only {
        return Ok(Reproduction { plan, done: None });
    }
    progress.note(plan.describe());

    for (setup, folder, config) in &configs {
        progress.note(format_args!(
            "training {} in {}",
            setup.label,
            folder.display()
        ));
        train_or_resume(&settings.data, folder, config, progress)?;
    }
    progress.note("evaluating the networks and the baselines on the test split");
    let evaluating = Instant::now();
    let evaluation = evaluate(&eval, progress)?;
    let mut rows = evaluation.rows.clone();
    let listed = other_listed_videos(&Dataset::open(&settings.data)?);
    if !listed.is_empty() {
        progress.note(format_args!(
            "scoring Table A.2's {} videos on other cameras",
            listed.len()
        ));
        let more = evaluate(
            &listed_eval_settings(settings, models[1].clone(), listed),
            progress,
        )?;
        rows.extend(more.rows.into_iter().map(|mut r| {
            r.method.clone_from(&evaluation.networks[1]);
            r
        }));
    }
    let evaluated = evaluating.elapsed().as_secs_f64();
    let names = &evaluation.networks;
    let methods = Methods {
        next_frame: &names[0],
        next_4: &names[1],
        chain: &names[2],
        encoder: &names[3],
        nearest: NEAREST,
        hold: Baseline::Hold.name(),
    };
    let tables = thesis_tables::tables(&rows, &methods, Some(THESIS_CAMERA));
    let mut csv = Vec::new();
    for t in &tables {
        let path = settings.out.join(format!("{}.csv", t.stem));
        let head: Vec<&str> = t.head.iter().map(String::as_str).collect();
        write_records(&path, &head, &t.rows)?;
        csv.push(path);
    }
    let seconds = started.elapsed().as_secs_f64();
    let timing = Timing {
        evaluation: evaluated,
        total: seconds,
    };
    let blocks = blocks(settings, &configs, &plan, &tables, timing)?;
    let markdown = settings.out.join("tables.md");
    h2oca_io::write_text(&markdown, &report::markdown(&blocks))?;
    let html = settings.out.join("tables.html");
    h2oca_io::write_text(
        &html,
        &report::html("The thesis's tables, reproduced", &blocks),
    )?;
    Ok(Reproduction {
        plan,
        done: Some(Reproduced {
            evaluation,
            tables,
            markdown,
            html,
            csv,
            seconds,
        }),
    })
}

/// What this run took, in seconds.
#[derive(Debug, Clone, Copy)]
struct Timing {
    evaluation: f64,
    total: f64,
}

/// The page: what was run and how long it took, then each table with its note, then the
/// runs' settings.
fn blocks(
    settings: &ReproduceSettings,
    configs: &[(Setup, PathBuf, RunConfig)],
    plan: &Plan,
    tables: &[Table],
    timing: Timing,
) -> Result<Vec<Block>> {
    let trained: f64 = configs
        .iter()
        .map(|(_, folder, _)| RunFolder::new(folder).training_seconds())
        .sum::<Result<f64>>()?;
    let recipe = if settings.quick {
        "the thesis's recipe at a small size (--quick: 64-wide networks, 2 epochs), which shows \
         the path, not the thesis's numbers"
    } else {
        "the thesis's recipe (--preset thesis: the original network, feed-forward 2048, two \
         stages with a cyclic rate from 1e-7 to 1e-4, camera 3)"
    };
    let mut out = vec![
        Block::Heading(1, "The thesis's tables, reproduced".into()),
        Block::Paragraph(format!(
            "Trained on the training split of `{}` with {recipe}, each subject posed with the \
             body models `{}`; scored on every camera of its test split. The columns marked \
             published are the thesis's own numbers; ours are means over videos with their \
             95 % bootstrap interval; per video: eval/per_video.md. On this machine the runs \
             trained for {} in all (at this run's start {} of their epochs were left, \
             estimated at {}), the evaluation took {} (estimated {}), this run {}.",
            settings.data.display(),
            settings.body,
            duration(trained),
            plan.runs.iter().map(|r| r.epochs_left).sum::<usize>(),
            duration(plan.runs.iter().map(|r| r.seconds).sum()),
            duration(timing.evaluation),
            duration(plan.evaluation_seconds),
            duration(timing.total),
        )),
    ];
    for t in tables {
        out.push(Block::Heading(2, t.title.clone()));
        out.push(Block::Paragraph(t.note.clone()));
        out.push(Block::Table(t.head.clone(), t.rows.clone()));
    }
    out.push(Block::Heading(2, "Settings of the runs".into()));
    for (setup, folder, config) in configs {
        let text = toml::to_string(config).expect("a run configuration serialises");
        out.push(Block::Paragraph(format!(
            "{} ({})",
            setup.label,
            folder.display()
        )));
        out.push(Block::Code(text));
    }
    Ok(out)
}
