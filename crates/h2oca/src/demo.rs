//! `h2oca demo`: the whole job on the built-in dataset, by the same commands a user runs:
//! synthesize, train H2O-CA and the encoder-only baseline, evaluate them with the other
//! baselines, and write a report of what this run measured.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use h2oca_data::Dataset;
use h2oca_data::split::SplitPart;
use h2oca_eval::evaluation::{History, write_training_curves};
use h2oca_eval::report::{self, Block};

#[derive(Args)]
#[command(
    about = "Run the whole job on the built-in dataset and write a report",
    long_about = "Synthesize the built-in dataset, train H2O-CA and the encoder-only baseline \
                  on its training split (validated on its validation split), evaluate both and \
                  the baselines (hold, constant velocity, rigid attachment) on its test split in \
                  next-1, next-4 and recursive modes, and write DIR/report.md and \
                  DIR/report.html with the dataset, the training curves, the tables and the \
                  plots. Every number in the report is what this run measured. --quick trains \
                  smaller networks for fewer epochs. Run again, it resumes the trainings.",
    after_help = "Examples:\n  \
        h2oca demo --quick\n  \
        h2oca demo --out target/demo-full\n  \
        h2oca demo --quick --behave ../shared/behave-sample"
)]
pub struct DemoArgs {
    #[arg(long, default_value = "target/demo")]
    out: PathBuf,
    /// Smaller networks and fewer epochs (minutes instead of most of an hour on 2 cores).
    #[arg(long)]
    quick: bool,
    /// Also track and score a BEHAVE dataset (its world frame as the only camera when it has no
    /// calibration) with the network trained here.
    #[arg(long)]
    behave: Option<PathBuf>,
}

/// The training settings of the demo's runs.
pub(crate) fn train_config(quick: bool) -> String {
    // The full run's feed-forward width is a quarter of the original's 2048, which holds 3.1M
    // of its 3.7M parameters: 12 epochs then fit in the 45 minutes the demo is allowed.
    let (d_model, ff, epochs) = if quick { (64, 256, 4) } else { (128, 512, 12) };
    format!(
        "[train]\nepochs = {epochs}\nbatch_size = 64\nlearning_rate = 5e-4\n\
         [train.model]\nd_model = {d_model}\nheads = 4\nfeed_forward = {ff}\n"
    )
}

/// Runs one subcommand as `h2oca <args>` would.
pub(crate) fn h2oca(args: &[&str]) -> Result<()> {
    eprintln!("$ h2oca {}", args.join(" "));
    let mut argv = vec!["h2oca"];
    argv.extend_from_slice(args);
    let cli = <crate::Cli as clap::Parser>::try_parse_from(argv)?;
    crate::dispatch(cli.command)
}

pub(crate) fn s(p: &Path) -> &str {
    p.to_str().expect("paths of the demo are UTF-8")
}

/// A run's history: `(epoch, train loss, validation loss)`.
fn history(run: &Path) -> Result<History> {
    let path = run.join("history.csv");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    Ok(text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some((
                f.first()?.parse().ok()?,
                f.get(1)?.parse().ok()?,
                f.get(2)?.parse().ok(),
            ))
        })
        .collect())
}

/// Trains `variant` from `config` into `run`, or resumes it when `run` already has a
/// configuration (an interrupted command goes on where it stopped).
pub(crate) fn train_or_resume(
    data: &Path,
    run: &Path,
    config: &Path,
    variant: &str,
    extra: &[&str],
) -> Result<()> {
    let mut args = vec!["train", "--data", s(data), "--out", s(run)];
    if run.join("config.toml").is_file() {
        args.push("--resume");
    } else {
        args.extend(["--config", s(config), "--variant", variant]);
        args.extend_from_slice(extra);
    }
    h2oca(&args)
}

/// The seconds a run's epochs took (the last column of its history.csv).
fn training_seconds(run: &Path) -> f64 {
    std::fs::read_to_string(run.join("history.csv"))
        .unwrap_or_default()
        .lines()
        .skip(1)
        .filter_map(|l| l.rsplit(',').next()?.parse::<f64>().ok())
        .sum()
}

fn fmt(v: f64) -> String {
    format!("{v:.2}")
}

/// The summary table of an evaluation: one row per method and mode, the best of each mode in
/// bold.
fn results_table(eval: &Path) -> Result<(Block, serde_json::Value)> {
    let path = eval.join("summary.json");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?,
    )?;
    let methods = summary["methods"].as_object().cloned().unwrap_or_default();
    let mut modes: Vec<String> = methods
        .values()
        .flat_map(|m| m.as_object().into_iter().flat_map(|o| o.keys().cloned()))
        .collect();
    modes.sort();
    modes.dedup();
    let columns = [
        ("add_auc", "ADD AUC %", true),
        ("adds_auc", "ADD-S AUC %", true),
        ("cd_cm", "CD cm", false),
        ("trans_err_cm", "trans cm", false),
        ("rot_err_deg", "rot deg", false),
    ];
    let mut rows = Vec::new();
    for mode in &modes {
        let best = |key: &str, higher: bool| -> f64 {
            let values = methods.values().filter_map(|m| m[mode][key].as_f64());
            if higher {
                values.fold(f64::MIN, f64::max)
            } else {
                values.fold(f64::MAX, f64::min)
            }
        };
        for (name, m) in &methods {
            if m.get(mode).is_none() {
                continue;
            }
            let mut row = vec![mode.clone(), name.clone()];
            for (key, _, higher) in columns {
                let v = m[mode][key].as_f64().unwrap_or(f64::NAN);
                let cell = fmt(v);
                row.push(if v == best(key, higher) {
                    format!("**{cell}**")
                } else {
                    cell
                });
            }
            rows.push(row);
        }
    }
    let mut head = vec!["mode".to_string(), "method".to_string()];
    head.extend(columns.iter().map(|c| c.1.to_string()));
    Ok((Block::Table(head, rows), summary))
}

/// The animations `h2oca eval` made (its renders/renders.json), as report blocks.
fn render_blocks(eval: &Path) -> Result<Vec<Block>> {
    let path = eval.join("renders/renders.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(Vec::new());
    };
    let renders: Vec<serde_json::Value> =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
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
        let file = r["file"].as_str().unwrap_or_default();
        blocks.push(Block::Image(
            format!("eval/{file}"),
            format!(
                "{} video: {}, {} (ADD AUC {:.2} %)",
                r["which"].as_str().unwrap_or_default(),
                r["video"].as_str().unwrap_or_default(),
                r["mode"].as_str().unwrap_or_default(),
                r["add_auc"].as_f64().unwrap_or(f64::NAN)
            ),
        ));
    }
    Ok(blocks)
}

/// Whether H2O-CA beats `other` on ADD AUC in `mode`, as a sentence with the numbers.
fn comparison(summary: &serde_json::Value, other: &str, mode: &str) -> Option<String> {
    let ours = summary["methods"]["h2oca"][mode]["add_auc"].as_f64()?;
    let theirs = summary["methods"][other][mode]["add_auc"].as_f64()?;
    let verdict = if ours > theirs {
        "beats"
    } else {
        "does not beat"
    };
    Some(format!(
        "In {mode}, H2O-CA {verdict} {other} on ADD AUC: {ours:.2} % against {theirs:.2} %."
    ))
}

pub fn run(args: DemoArgs) -> Result<()> {
    let started = Instant::now();
    crate::output_folder(&args.out)?;
    let data = args.out.join("data");
    let runs = args.out.join("runs");
    let eval = args.out.join("eval");
    let config = args.out.join(if args.quick {
        "demo-quick.toml"
    } else {
        "demo.toml"
    });
    h2oca_io::write_atomic(&config, |w| {
        std::io::Write::write_all(w, train_config(args.quick).as_bytes())
    })?;

    if !data.join(h2oca_data::synth::CONFIG_FILE).is_file() {
        h2oca(&["synth", "--out", s(&data)])?;
    }
    let mut trained = Vec::new();
    for (name, variant) in [("h2oca", "h2oca"), ("encoder-only", "encoder")] {
        let run = runs.join(name);
        train_or_resume(&data, &run, &config, variant, &[])?;
        trained.push((name.to_string(), run));
    }
    let mut eval_args = vec!["eval", "--data", s(&data)];
    for (_, run) in &trained {
        eval_args.extend(["--model", s(run)]);
    }
    eval_args.extend(["--out", s(&eval)]);
    h2oca(&eval_args)?;
    let behave_eval = args.out.join("eval-behave");
    if let Some(behave) = &args.behave {
        h2oca(&[
            "eval",
            "--data",
            s(behave),
            "--model",
            s(&trained[0].1),
            "--split",
            "all",
            "--train-data",
            s(&data),
            "--out",
            s(&behave_eval),
        ])?;
    }

    // The report.
    let dataset = Dataset::open(&data)?.inspect();
    let count = |part: SplitPart| dataset.sequences.iter().filter(|q| q.split == part).count();
    let frames: usize = dataset.sequences.iter().map(|q| q.frames).sum();
    let mut objects: Vec<&str> = dataset
        .sequences
        .iter()
        .map(|q| q.object.as_str())
        .collect();
    objects.sort();
    objects.dedup();
    let curves: Vec<(String, History)> = trained
        .iter()
        .map(|(name, run)| Ok((name.clone(), history(run)?)))
        .collect::<Result<_>>()?;
    write_training_curves(&args.out.join("training.png"), &curves)?;
    let (table, summary) = results_table(&eval)?;

    let mut blocks = vec![
        Block::Paragraph(format!(
            "Made by `h2oca demo{}`: this invocation took {:.0} s; the networks' training took \
             {:.0} s in all, by their history.csv (a network an earlier invocation trained is \
             resumed, not trained again). Every number below was measured by these runs.",
            if args.quick { " --quick" } else { "" },
            started.elapsed().as_secs_f64(),
            trained
                .iter()
                .map(|(_, run)| training_seconds(run))
                .sum::<f64>()
        )),
        Block::Heading(2, "Dataset".into()),
        Block::Paragraph(format!(
            "The built-in synthetic dataset in `{}`: {} sequences ({} training, {} validation, {} test), \
             {frames} frames at 30 fps, {} objects, four cameras.",
            data.display(),
            dataset.sequences.len(),
            count(SplitPart::Train),
            count(SplitPart::Val),
            count(SplitPart::Test),
            objects.len()
        )),
        Block::Heading(2, "Training".into()),
    ];
    let mut rows = Vec::new();
    for (name, h) in &curves {
        let best = h
            .iter()
            .filter_map(|r| r.2.map(|v| (r.0, v)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        rows.push(vec![
            name.clone(),
            h.len().to_string(),
            best.map_or("-".into(), |b| b.0.to_string()),
            best.map_or("-".into(), |b| format!("{:.3e}", b.1)),
        ]);
    }
    blocks.push(Block::Table(
        vec![
            "network".into(),
            "epochs".into(),
            "best epoch".into(),
            "validation loss".into(),
        ],
        rows,
    ));
    blocks.push(Block::Code(train_config(args.quick)));
    blocks.push(Block::Image(
        "training.png".into(),
        "training and validation loss".into(),
    ));
    blocks.push(Block::Heading(2, "Results on the test split".into()));
    blocks.push(Block::Paragraph(
        "Means over the test videos (sequence x camera); the first 8 frames of each are given, \
         the rest predicted. next-N resets to the ground truth every N frames; recursive never \
         does. Best per mode in bold. Per video: eval/per_video.md."
            .into(),
    ));
    blocks.push(table);
    let verdicts: Vec<String> = ["next-1", "next-4"]
        .iter()
        .flat_map(|mode| {
            ["constant-velocity", "encoder-only"]
                .iter()
                .filter_map(|other| comparison(&summary, other, mode))
                .collect::<Vec<_>>()
        })
        .collect();
    blocks.push(Block::Paragraph(verdicts.join(" ")));
    for mode in ["next-1", "next-4", "recursive"] {
        blocks.push(Block::Image(
            format!("eval/add_recall_{mode}.png"),
            format!("ADD recall, {mode}"),
        ));
        blocks.push(Block::Image(
            format!("eval/add_over_time_{mode}.png"),
            format!("mean ADD over time, {mode}"),
        ));
    }
    blocks.extend(render_blocks(&eval)?);
    if args.behave.is_some() {
        let (table, _) = results_table(&behave_eval)?;
        blocks.push(Block::Heading(2, "Real data (BEHAVE)".into()));
        blocks.push(Block::Paragraph(
            "The network trained on synthetic data above, tracking real BEHAVE sequences as they \
             are; the nearest neighbour searches the synthetic training split."
                .into(),
        ));
        blocks.push(table);
    }
    report::write(&args.out, "h2oca demo report", &blocks)?;
    crate::emit(&format!(
        "report: {} and {} ({:.0} s)",
        args.out.join("report.md").display(),
        args.out.join("report.html").display(),
        started.elapsed().as_secs_f64()
    ))
}
