//! The demo: the whole job on the built-in dataset (synthesize it, train H2O-CA and the
//! encoder-only baseline, evaluate them with the other baselines) and a report of what the
//! run measured.

use std::path::{Path, PathBuf};
use std::time::Instant;

use h2oca_data::Dataset;
use h2oca_data::calib::Cameras;
use h2oca_data::split::SplitPart;
use h2oca_data::synth::{self, SynthConfig};
use h2oca_eval::evaluation::{History, Summary, write_training_curves};
use h2oca_eval::report::{self, Block};
use h2oca_eval::score::Scores;
use h2oca_model::train::Variant;

use crate::evaluate::{EvalSettings, Evaluation, RenderedVideo, evaluate};
use crate::run::{Members, RunFolder};
use crate::selection::{SELECTION_FILE, Selection};
use crate::synth::{Existing, SynthSettings, synthesize};
use crate::train::train_or_resume;
use crate::training::SharedTraining;
use crate::{Progress, Result, output_folder};

/// Where the demo works and what it adds to the built-in dataset.
#[derive(Debug, Clone)]
pub struct DemoSettings {
    pub out: PathBuf,
    /// Smaller networks and fewer epochs (under 10 minutes on 2 cores).
    pub quick: bool,
    /// A BEHAVE dataset also tracked and scored (every sequence) with the network trained here.
    pub behave: Option<PathBuf>,
    /// The body models of its people (see [`crate::body::load_bodies`]); the built-in body
    /// when `None`.
    pub behave_body: Option<String>,
}

/// What the demo did.
#[derive(Debug, Clone)]
pub struct Demo {
    pub evaluation: Evaluation,
    pub behave: Option<Evaluation>,
    pub report_md: PathBuf,
    pub report_html: PathBuf,
    pub seconds: f64,
}

/// The networks the demo trains: the method name (and run folder) and the variant.
const NETWORKS: [(&str, Variant); 2] = [
    ("h2oca", Variant::H2oca),
    ("encoder-only", Variant::Encoder),
];

/// Runs the demo in `settings.out` (`data/`, `runs/`, `eval/`, `eval-behave/`, the report);
/// run again, it resumes the trainings and keeps the dataset.
pub fn demo(settings: &DemoSettings, progress: Progress) -> Result<Demo> {
    let started = Instant::now();
    let out = &settings.out;
    output_folder(out)?;
    let data = out.join("data");
    let training = SharedTraining::demo(
        settings.quick,
        out.join(if settings.quick {
            "demo-quick.toml"
        } else {
            "demo.toml"
        }),
    );
    training.save()?;

    if !data.join(synth::CONFIG_FILE).is_file() {
        progress.note(format_args!(
            "making the built-in dataset in {}",
            data.display()
        ));
        let settings = SynthSettings {
            config: SynthConfig::default(),
            out: data.clone(),
            existing: Existing::Refuse,
            debug_view: false,
        };
        synthesize(&settings, progress)?;
    }
    let mut runs = Vec::new();
    let mut cameras = Cameras::All;
    for (name, variant) in NETWORKS {
        let run = out.join("runs").join(name);
        progress.note(format_args!("training {name} in {}", run.display()));
        let config = training.run_config(variant, None)?;
        train_or_resume(&data, &run, &config, progress)?;
        cameras = config.cameras;
        runs.push((name, RunFolder::new(run)));
    }
    let models = runs.iter().map(|(_, r)| r.path().to_path_buf()).collect();
    progress.note("evaluating the networks and the baselines on the test split");
    let evaluation = evaluate(
        &EvalSettings {
            cameras,
            ..EvalSettings::new(&data, models, out.join("eval"))
        },
        progress,
    )?;
    let behave = match &settings.behave {
        Some(behave) => {
            progress.note(format_args!("scoring {}", behave.display()));
            let eval = EvalSettings {
                split: None,
                train_data: Some(data.clone()),
                body: settings.behave_body.clone().unwrap_or("builtin".into()),
                // The synthetic people the nearest neighbour searches are the built-in body's.
                train_body: Some("builtin".into()),
                ..EvalSettings::new(
                    behave,
                    vec![runs[0].1.path().to_path_buf()],
                    out.join("eval-behave"),
                )
            };
            Some((evaluate(&eval, progress)?, eval.body))
        }
        None => None,
    };

    let curves: Vec<(String, History)> = runs
        .iter()
        .map(|(name, run)| {
            let rows = run.history()?;
            Ok((
                name.to_string(),
                rows.iter()
                    .map(|r| (r.epoch, r.train_loss, r.validation_loss))
                    .collect(),
            ))
        })
        .collect::<Result<_>>()?;
    write_training_curves(&out.join("training.png"), &curves)?;
    let training_seconds = runs
        .iter()
        .map(|(_, run)| run.training_seconds())
        .sum::<Result<f64>>()?;
    let mut blocks = vec![Block::Paragraph(format!(
        "Made by `h2oca demo{}`: this invocation took {:.0} s; the networks' training took \
         {training_seconds:.0} s in all, by their history.csv (a network an earlier invocation \
         trained is resumed, not trained again). Every number below was measured by these runs.",
        if settings.quick { " --quick" } else { "" },
        started.elapsed().as_secs_f64(),
    ))];
    blocks.extend(dataset_blocks(&data)?);
    blocks.extend(training_blocks(&curves, &training));
    blocks.extend(selection_blocks(&runs)?);
    blocks.extend(result_blocks(&evaluation));
    if let Some((b, body)) = &behave {
        blocks.push(Block::Heading(2, "Real data (BEHAVE)".into()));
        blocks.push(Block::Paragraph(format!(
            "The network trained on synthetic data above, tracking real BEHAVE sequences as they \
             are; the nearest neighbour searches the synthetic training split. {}",
            body_note(body)
        )));
        blocks.push(results_table(&b.summary));
    }
    report::write(out, "h2oca demo report", &blocks)?;
    Ok(Demo {
        evaluation,
        behave: behave.map(|(b, _)| b),
        report_md: out.join("report.md"),
        report_html: out.join("report.html"),
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Which body model posed the real people, said in the report itself.
fn body_note(body: &str) -> String {
    if body == "builtin" {
        "The people are posed with the built-in body model, standing in for the SMPL-H models \
         BEHAVE was fitted with (their licence keeps them out of this project): their joints and \
         the camera transform's pivot (`J0`) are the built-in body's, not the subjects' own, \
         and the poses' hand joints are not used."
            .to_string()
    } else if std::path::Path::new(body).is_dir() {
        format!(
            "The people are posed with the SMPL-H models in `{body}`, each subject with its own \
             gender's."
        )
    } else {
        format!("The people are posed with the body model `{body}`.")
    }
}

/// The dataset's size and split.
fn dataset_blocks(data: &Path) -> Result<Vec<Block>> {
    let dataset = Dataset::open(data)?.inspect();
    let count = |part: SplitPart| dataset.sequences.iter().filter(|q| q.split == part).count();
    let frames: usize = dataset.sequences.iter().map(|q| q.frames).sum();
    let mut objects: Vec<&str> = dataset
        .sequences
        .iter()
        .map(|q| q.object.as_str())
        .collect();
    objects.sort();
    objects.dedup();
    Ok(vec![
        Block::Heading(2, "Dataset".into()),
        Block::Paragraph(format!(
            "The built-in synthetic dataset in `{}`: {} sequences ({} training, {} validation, \
             {} test), {frames} frames at 30 fps, {} objects, four cameras, one of which (by a hash of \
             the sequence's name) views each sequence in training and in scoring.",
            data.display(),
            dataset.sequences.len(),
            count(SplitPart::Train),
            count(SplitPart::Val),
            count(SplitPart::Test),
            objects.len()
        )),
    ])
}

/// Each network's epochs and best validation loss, the settings and the curves.
fn training_blocks(curves: &[(String, History)], training: &SharedTraining) -> Vec<Block> {
    let rows = curves
        .iter()
        .map(|(name, h)| {
            let best = h
                .iter()
                .filter_map(|r| r.2.map(|v| (r.0, v)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            vec![
                name.clone(),
                h.len().to_string(),
                best.map_or("-".into(), |b| b.0.to_string()),
                best.map_or("-".into(), |b| format!("{:.3e}", b.1)),
            ]
        })
        .collect();
    vec![
        Block::Heading(2, "Training".into()),
        Block::Table(
            ["network", "epochs", "best epoch", "validation loss"]
                .map(String::from)
                .to_vec(),
            rows,
        ),
        Block::Code(training.toml.clone()),
        Block::Image("training.png".into(), "training and validation loss".into()),
    ]
}

/// Which ensembles track voting, and for those that track with one network, which one and how
/// each tracked the validation split.
fn selection_blocks(runs: &[(&str, RunFolder)]) -> Result<Vec<Block>> {
    let mut rows = Vec::new();
    let mut voting = Vec::new();
    for (name, run) in runs {
        let config = run.config()?;
        if config.ensemble > 1 && config.members == Members::Vote {
            voting.push(format!("{name} ({})", config.ensemble));
        }
        if !run.path().join(SELECTION_FILE).is_file() {
            continue;
        }
        let selection = Selection::read(run.path())?;
        for m in &selection.members {
            rows.push(vec![
                name.to_string(),
                m.member.to_string(),
                format!("{:.2}", m.add_auc_clean),
                format!("{:.2}", m.add_auc_regressor),
                if m.member == selection.chosen {
                    "tracks"
                } else {
                    ""
                }
                .to_string(),
            ]);
        }
    }
    let mut blocks = Vec::new();
    if !voting.is_empty() {
        blocks.push(Block::Paragraph(format!(
            "The networks of each ensemble track together (`members = \"vote\"`): their gates' \
             log-probabilities and their offsets average. Ensembles: {}.",
            voting.join(", ")
        )));
    }
    if rows.is_empty() {
        return Ok(blocks);
    }
    blocks.extend([
        Block::Paragraph(
            "Each ensemble tracks with the network whose recursive ADD AUC on the validation \
             split, clean and regressor input averaged, is highest (`members = \
             \"best-on-validation\"`); the test split plays no part in the choice."
                .into(),
        ),
        Block::Table(
            [
                "network",
                "member",
                "validation ADD AUC % clean",
                "regressor",
                "",
            ]
            .map(String::from)
            .to_vec(),
            rows,
        ),
    ]);
    Ok(blocks)
}

/// The test split's table, the verdicts, the plots and the animations.
fn result_blocks(evaluation: &Evaluation) -> Vec<Block> {
    let summary = &evaluation.summary;
    let mut blocks = vec![
        Block::Heading(2, "Results on the test split".into()),
        Block::Paragraph(
            "Means over the test videos (sequence x camera), with the human input as the dataset \
             has it (clean) and with an avatar regressor's error added (regressor: TRACE's 3.67 \
             cm Chamfer on BEHAVE); the first 8 frames of each are given, the rest predicted. \
             next-N resets to the ground truth every N frames; recursive never does. Best per \
             mode and column in bold; 95 % intervals by bootstrap, resampling whole recordings. Per \
             video: eval/per_video.md. Recursive tracking comes first: it is the tracker a \
             user has; next-N needs the object's ground truth every N frames (the thesis's \
             protocol). The RHOBIN columns are the BEHAVE tracking challenge's (CVPR 2024-25): \
             the object's vertex error every 10th frame after one similarity per 300 frames \
             fitted on the human and the object together, and the acceleration error of its \
             translation."
                .into(),
        ),
        results_table(summary),
    ];
    // Recursive tracking first: it is what a user runs (the next-n modes need the object's
    // ground truth every n frames).
    let against: [(&str, &[&str]); 3] = [
        (
            "recursive",
            &[
                "hold",
                "rigid-attachment",
                "nearest-neighbour",
                "constant-velocity",
                "encoder-only",
            ],
        ),
        ("next-1", &["constant-velocity", "encoder-only"]),
        ("next-4", &["constant-velocity", "encoder-only"]),
    ];
    let verdicts: Vec<String> = against
        .iter()
        .flat_map(|(mode, others)| {
            others
                .iter()
                .filter_map(|other| comparison(summary, other, mode))
                .collect::<Vec<_>>()
        })
        .collect();
    blocks.push(Block::Paragraph(verdicts.join(" ")));
    for mode in ["recursive", "next-4", "next-1"] {
        blocks.push(Block::Image(
            format!("eval/add_recall_{mode}.png"),
            format!("ADD recall, {mode}"),
        ));
        blocks.push(Block::Image(
            format!("eval/add_over_time_{mode}.png"),
            format!("mean ADD over time, {mode}"),
        ));
    }
    blocks.extend(render_blocks(&evaluation.renders));
    blocks
}

/// One metric of a score.
type Metric = fn(&Scores) -> f64;

/// One row per method and mode, a column per metric and human input (clean, then
/// regressor-like), the best mean of each column in bold, the ADD AUCs with their 95 %
/// bootstrap intervals (resampling recordings).
fn results_table(summary: &Summary) -> Block {
    let metrics: [(&str, Metric, bool, bool); 7] = [
        ("ADD AUC % [95 % CI]", |s| s.add_auc, true, true),
        ("ADD-S AUC %", |s| s.adds_auc, true, false),
        ("ADD AUC 0-50 cm %", |s| s.add_auc_50cm, true, false),
        ("CD cm", |s| s.cd_cm, false, false),
        ("rot deg", |s| s.rot_err_deg, false, false),
        ("RHOBIN v2v mm", |s| s.rhobin_v2v_mm, false, false),
        ("RHOBIN acc mm/f²", |s| s.rhobin_acc_mm, false, false),
    ];
    let inputs: Vec<&Summary> = summary.inputs().collect();
    let mut rows = Vec::new();
    let mut modes = summary.modes();
    // The recursive mode, the tracker a user runs, heads the table.
    modes.sort_by_key(|m| *m != "recursive");
    for mode in modes {
        let names: Vec<&String> = summary
            .methods
            .iter()
            .filter(|(_, modes)| modes.contains_key(mode))
            .map(|(name, _)| name)
            .collect();
        for name in &names {
            let mut row = vec![mode.to_string(), name.to_string()];
            for (_, value, higher, interval) in metrics {
                for input in &inputs {
                    let of = |n: &str| input.get(n, mode);
                    let values = names.iter().filter_map(|n| of(n)).map(|m| value(&m.mean));
                    let best = if higher {
                        values.fold(f64::MIN, f64::max)
                    } else {
                        values.fold(f64::MAX, f64::min)
                    };
                    let Some(means) = of(name) else {
                        row.push("-".into());
                        continue;
                    };
                    let v = value(&means.mean);
                    let mut cell = format!("{v:.2}");
                    if v == best {
                        cell = format!("**{cell}**");
                    }
                    let (lo, hi) = (value(&means.ci95.0), value(&means.ci95.1));
                    if interval && lo.is_finite() && hi.is_finite() {
                        cell += &format!(" [{lo:.2}, {hi:.2}]");
                    }
                    row.push(cell);
                }
            }
            rows.push(row);
        }
    }
    let mut head = vec!["mode".to_string(), "method".to_string()];
    for (metric, ..) in metrics {
        head.extend(inputs.iter().map(|i| format!("{metric}, {}", i.input)));
    }
    Block::Table(head, rows)
}

/// The evaluation's animations as report blocks.
fn render_blocks(renders: &[RenderedVideo]) -> Vec<Block> {
    if renders.is_empty() {
        return Vec::new();
    }
    let mut blocks = vec![
        Block::Heading(2, "What the tracker did".into()),
        Block::Paragraph(
            "The test videos where H2O-CA scored best, median and worst (ADD AUC), every second \
             frame: the human blue, the ground-truth object green, the prediction red (hidden \
             where it lies on the truth), each frame's ADD and centre error in the corner."
                .into(),
        ),
    ];
    for r in renders {
        blocks.push(Block::Image(
            format!("eval/{}", r.file.display()),
            format!(
                "{} video: {}, {} (ADD AUC {:.2} %)",
                r.which, r.video, r.mode, r.add_auc
            ),
        ));
    }
    blocks
}

/// Whether H2O-CA beats `other` on ADD AUC in `mode`, as a sentence with the numbers.
fn comparison(summary: &Summary, other: &str, mode: &str) -> Option<String> {
    let ours = summary.get("h2oca", mode)?.mean.add_auc;
    let theirs = summary.get(other, mode)?.mean.add_auc;
    let verdict = if ours > theirs {
        "beats"
    } else {
        "does not beat"
    };
    Some(format!(
        "In {mode}, H2O-CA {verdict} {other} on ADD AUC: {ours:.2} % against {theirs:.2} %."
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::RunConfig;

    #[test]
    fn the_report_says_which_ensembles_vote() {
        let dir = tempfile::tempdir().unwrap();
        let run = |name: &str, ensemble: usize, members: Members| {
            let folder = RunFolder::new(dir.path().join(name));
            std::fs::create_dir_all(folder.path()).unwrap();
            let config = RunConfig {
                ensemble,
                members,
                ..RunConfig::default()
            };
            folder.write_config(&config).unwrap();
            folder
        };
        let runs = [
            ("h2oca", run("a", 3, Members::Vote)),
            ("encoder-only", run("b", 1, Members::Vote)),
        ];
        let blocks = selection_blocks(&runs).unwrap();
        let [Block::Paragraph(text)] = blocks.as_slice() else {
            panic!("one paragraph: {blocks:?}");
        };
        assert!(
            text.contains("`members = \"vote\"`") && text.ends_with("Ensembles: h2oca (3)."),
            "{text}"
        );
        // An ensemble tracking with its chosen network and no selection yet says nothing.
        let chosen = [("h2oca", run("c", 3, Members::BestOnValidation))];
        assert!(selection_blocks(&chosen).unwrap().is_empty());
    }

    #[test]
    fn the_report_says_which_body_posed_the_real_people() {
        let builtin = body_note("builtin");
        assert!(
            builtin.contains("built-in body model, standing in for the SMPL-H models"),
            "{builtin}"
        );
        assert_eq!(
            body_note("models/smplh_female.npz"),
            "The people are posed with the body model `models/smplh_female.npz`."
        );
    }
}
