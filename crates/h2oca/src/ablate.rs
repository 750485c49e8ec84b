//! `h2oca ablate`: thesis Table 4.1. H2O-CA trained with the next-frame loss, with the next-4
//! loss and chained, and the encoder-only baseline, each trained on the same data with the same
//! settings and scored on the test split at n=1, n=4 and recursively.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use h2oca_eval::report::{self, Block};

use crate::demo::{h2oca, s, train_config, train_or_resume};

#[derive(Args)]
#[command(
    about = "Train and score the ablation of thesis Table 4.1",
    long_about = "Train H2O-CA with the next-frame loss, with the next-4 loss, chained (12 \
                  windows in one graph) and the encoder-only baseline on the dataset's training \
                  split, all with the same settings, score each on the test split at n=1, n=4 \
                  and recursively, and write DIR/ablation.md and DIR/ablation.csv (one row per \
                  setup and mode). Runs go to DIR/runs/<setup>; run again, it resumes them.",
    after_help = "Examples:\n  \
        h2oca ablate --data target/demo/data --out target/ablation --quick\n  \
        h2oca ablate --data target/synthetic --out target/ablation --config my-training.toml \
        --cameras 2"
)]
pub struct AblateArgs {
    #[arg(long)]
    data: PathBuf,
    #[arg(long, default_value = "target/ablation")]
    out: PathBuf,
    /// Training settings shared by every setup (TOML, as a run's config.toml); the demo's by
    /// default.
    #[arg(long)]
    config: Option<PathBuf>,
    /// The quick demo's smaller networks and fewer epochs (ignored with --config).
    #[arg(long)]
    quick: bool,
    /// Cameras to train and score on (comma-separated; the thesis used camera 3 alone); all
    /// by default.
    #[arg(long)]
    cameras: Option<String>,
}

/// The setups of Table 4.1: run folder, training variant, the thesis's name for it.
const SETUPS: [(&str, &str, &str); 4] = [
    ("next-frame-loss", "next-frame", "H2O-CA w/ next-frame loss"),
    ("next-4-loss", "h2oca", "H2O-CA (next-4 loss)"),
    ("chain", "chain", "H2O-CA chain"),
    ("encoder-only", "encoder", "H2O-Encoder"),
];

const MODES: [(&str, &str); 3] = [("next-1", "1"), ("next-4", "4"), ("recursive", "recursive")];

/// The metrics in the table: summary key, column heading.
const METRICS: [(&str, &str); 5] = [
    ("add_auc", "ADD AUC %"),
    ("adds_auc", "ADD-S AUC %"),
    ("cd_cm", "CD cm"),
    ("trans_err_cm", "trans cm"),
    ("rot_err_deg", "rot deg"),
];

pub fn run(args: AblateArgs) -> Result<()> {
    crate::output_folder(&args.out)?;
    let config = match &args.config {
        Some(c) => c.clone(),
        None => {
            let path = args.out.join("ablate.toml");
            h2oca_io::write_atomic(&path, |w| {
                std::io::Write::write_all(w, train_config(args.quick).as_bytes())
            })?;
            path
        }
    };
    let settings = std::fs::read_to_string(&config)
        .with_context(|| format!("reading {}", config.display()))?;
    let cameras: Vec<&str> = args
        .cameras
        .as_deref()
        .map(|c| vec!["--cameras", c])
        .unwrap_or_default();
    let runs = args.out.join("runs");
    let mut eval = vec!["eval", "--data", s(&args.data)];
    let run_dirs: Vec<PathBuf> = SETUPS.iter().map(|(dir, ..)| runs.join(dir)).collect();
    for ((_, variant, _), run) in SETUPS.iter().zip(&run_dirs) {
        train_or_resume(&args.data, run, &config, variant, &cameras)?;
        eval.extend(["--model", s(run)]);
    }
    let eval_dir = args.out.join("eval");
    eval.extend([
        "--baselines",
        "none",
        "--modes",
        "next-1,next-4,recursive",
        "--no-renders",
    ]);
    eval.extend(&cameras);
    eval.extend(["--out", s(&eval_dir)]);
    h2oca(&eval)?;

    let rows = table_rows(&eval_dir)?;
    write_csv(&args.out.join("ablation.csv"), &rows)?;
    let mut head = vec!["setup".to_string(), "next-n".to_string()];
    head.extend(METRICS.iter().map(|m| m.1.to_string()));
    let blocks = [
        Block::Heading(1, "Ablation (thesis Table 4.1)".into()),
        Block::Paragraph(format!(
            "Each setup trained on the training split of `{}` with the settings below and \
             scored on its test split{}: n=1 and n=4 reset the object to the ground truth every \
             n frames, recursive never does. Measured by this run; per video: eval/per_video.md.",
            args.data.display(),
            args.cameras
                .as_deref()
                .map_or(String::new(), |c| format!(" (cameras {c})"))
        )),
        Block::Table(head, rows),
        Block::Code(settings),
    ];
    let md = args.out.join("ablation.md");
    h2oca_io::write_atomic(&md, |w| {
        std::io::Write::write_all(w, report::markdown(&blocks).as_bytes())
    })?;
    crate::emit(&format!(
        "ablation: {} and {}",
        md.display(),
        args.out.join("ablation.csv").display()
    ))
}

/// One row per setup and mode from an evaluation's summary, metrics to two decimals.
fn table_rows(eval: &Path) -> Result<Vec<Vec<String>>> {
    let path = eval.join("summary.json");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?,
    )
    .with_context(|| format!("parsing {}", path.display()))?;
    let methods = summary["methods"].as_object().cloned().unwrap_or_default();
    let mut rows = Vec::new();
    for (dir, _, label) in SETUPS {
        // Eval names a network by its architecture, adding the run folder when two share one.
        let suffix = format!("({dir})");
        let scores = methods
            .iter()
            .find(|(name, _)| *name == dir || name.ends_with(&suffix))
            .map(|(_, v)| v)
            .with_context(|| format!("{}: no method for {dir}", path.display()))?;
        for (mode, n) in MODES {
            let scores = &scores[mode];
            let mut row = vec![label.to_string(), n.to_string()];
            for (key, _) in METRICS {
                let v = scores[key].as_f64().with_context(|| {
                    format!("{}: no `{key}` for {dir} in {mode}", path.display())
                })?;
                row.push(format!("{v:.2}"));
            }
            rows.push(row);
        }
    }
    Ok(rows)
}

fn write_csv(path: &Path, rows: &[Vec<String>]) -> Result<()> {
    let mut text = String::from("setup,next_n");
    for (key, _) in METRICS {
        text.push(',');
        text.push_str(key);
    }
    text.push('\n');
    for row in rows {
        text.push_str(&row.join(","));
        text.push('\n');
    }
    h2oca_io::write_atomic(path, |w| std::io::Write::write_all(w, text.as_bytes()))?;
    Ok(())
}
