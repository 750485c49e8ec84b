//! `h2oca study`: the thesis's studies as reproducible commands.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use h2oca_data::Dataset;
use h2oca_eval::evaluation::line_chart;
use h2oca_eval::trilateration::{self as study, StudyConfig};
use indicatif::{ProgressBar, ProgressStyle};

use crate::track::camera_track;

#[derive(Args)]
#[command(
    about = "The thesis's studies, reproduced",
    after_help = "Examples:\n  h2oca study trilateration --out target/trilateration"
)]
pub struct StudyArgs {
    #[command(subcommand)]
    study: Study,
}

#[derive(Subcommand)]
enum Study {
    Trilateration(TrilaterationArgs),
}

#[derive(Args)]
#[command(
    about = "Thesis §3.3.4: trilateration under noise (Figs 3.4-3.6) and with a real body's joints",
    long_about = "Thesis §3.3.4. Fig 3.4: 24 random anchors in a cube of side 50, the target at \
                  its centre, distance noise sigma from 0 to 5: the mean error of the \
                  least-squares position, with a linear fit. Figs 3.5 and 3.6: 10 anchors, \
                  Newton-Raphson from random starts, its local minima ranked by residual cost: \
                  how often one within 0.01 of the target is among the top 3 and the top 10. And \
                  the 24 joints of a frame of a real sequence as anchors, the object's centre as \
                  the target: what a joint error of a few centimetres (an avatar regressor's) \
                  does to the position. Writes PNG plots, CSV numbers and summary.json to DIR.",
    after_help = "Examples:\n  \
        h2oca study trilateration --out target/trilateration\n  \
        h2oca study trilateration --out target/tri --data ../shared/behave-sample --frame 700 --json"
)]
struct TrilaterationArgs {
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Trials per noise level.
    #[arg(long, default_value_t = 100)]
    trials: usize,
    /// Noise levels per curve.
    #[arg(long, default_value_t = 100)]
    steps: usize,
    /// Newton-Raphson starts per trial (Figs 3.5-3.6).
    #[arg(long, default_value_t = 20)]
    starts: usize,
    /// The dataset whose joints serve as anchors: the BEHAVE sample at $H2OCA_BEHAVE_SAMPLE or
    /// ../shared/behave-sample when there is one, else a small built-in dataset made in
    /// DIR/anchor-data.
    #[arg(long)]
    data: Option<PathBuf>,
    /// Its sequence (the first by default).
    #[arg(long)]
    sequence: Option<String>,
    /// Its frame (the middle one by default).
    #[arg(long)]
    frame: Option<usize>,
    /// `builtin`, or an SMPL/SMPL-H model file, for the joints.
    #[arg(long, default_value = "builtin")]
    body: String,
    /// Print summary.json to stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: StudyArgs) -> Result<()> {
    match args.study {
        Study::Trilateration(a) => trilateration(a),
    }
}

/// The dataset the real-anchor variant reads, made when there is none.
fn anchor_data(args: &TrilaterationArgs) -> Result<PathBuf> {
    if let Some(d) = &args.data {
        return Ok(d.clone());
    }
    let sample = std::env::var_os("H2OCA_BEHAVE_SAMPLE")
        .map_or_else(|| PathBuf::from("../shared/behave-sample"), PathBuf::from);
    if sample.is_dir() {
        return Ok(sample);
    }
    let made = args.out.join("anchor-data");
    // Made once; an interrupted making resumes.
    let resume = made.join(h2oca_data::synth::CONFIG_FILE).is_file();
    if !resume {
        eprintln!(
            "no BEHAVE sample: making a small built-in dataset in {}",
            made.display()
        );
    }
    let config = h2oca_data::synth::SynthConfig {
        sequences: 3,
        frames: 60,
        ..Default::default()
    };
    h2oca_data::synth::generate(&config, &made, resume, &|| {})?;
    Ok(made)
}

fn bar(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{msg:>14} [{bar:30}] {pos}/{len} noise levels, {per_sec}, eta {eta}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

fn write_csv(path: &Path, header: &str, rows: impl Iterator<Item = Vec<f64>>) -> Result<()> {
    let mut text = format!("{header}\n");
    for row in rows {
        let cells: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    h2oca_io::write_atomic(path, |w| std::io::Write::write_all(w, text.as_bytes()))?;
    Ok(())
}

fn max_y(points: &[(f64, f64)]) -> f64 {
    points.iter().map(|p| p.1).fold(0.0, f64::max) * 1.05
}

fn trilateration(args: TrilaterationArgs) -> Result<()> {
    if args.trials == 0 || args.steps < 2 || args.starts == 0 {
        bail!("--trials and --starts must be at least 1, --steps at least 2");
    }
    crate::output_folder(&args.out)?;
    let config = StudyConfig {
        seed: args.seed,
        trials: args.trials,
        steps: args.steps,
        starts: args.starts,
        ..StudyConfig::default()
    };

    // The real anchors first: a bad dataset fails before the long loops.
    let data_root = anchor_data(&args)?;
    let data = Dataset::open(&data_root)?;
    let sequence = match &args.sequence {
        Some(s) => s.clone(),
        None => data
            .sequence_names()
            .into_iter()
            .next()
            .with_context(|| format!("{}: no sequences", data_root.display()))?,
    };
    let track = camera_track(&data, &sequence, 0, &args.body)?;
    let frame = args.frame.unwrap_or(track.len() / 2);
    if frame >= track.len() {
        bail!(
            "--frame {frame}: {sequence} has {} frames (0 to {})",
            track.len(),
            track.len().saturating_sub(1)
        );
    }
    let centre = track.object_pose[frame].translation;

    let b = bar(config.steps, "Fig 3.4");
    let fig3_4 = study::localisation_error(&config, &|| b.inc(1))?;
    b.finish();
    let b = bar(config.steps, "Figs 3.5-3.6");
    let top = study::true_position_in_top(&config, &[3, 10], &|| b.inc(1))?;
    b.finish();
    let b = bar(config.steps, "joint error");
    let joints = study::joint_error(&config, &track.joints[frame], &centre, &|| b.inc(1))?;
    b.finish();
    let joints_cm: Vec<(f64, f64)> = joints.iter().map(|(s, e)| (s * 100.0, e * 100.0)).collect();

    let out = &args.out;
    write_csv(
        &out.join("fig3_4.csv"),
        "sigma,mean_error",
        fig3_4.iter().map(|(s, e)| vec![*s, *e]),
    )?;
    write_csv(
        &out.join("fig3_5_6.csv"),
        "sigma,top3_pct,top10_pct",
        top[0]
            .iter()
            .zip(&top[1])
            .map(|((s, t3), (_, t10))| vec![*s, *t3, *t10]),
    )?;
    write_csv(
        &out.join("joint_error.csv"),
        "joint_error_cm,mean_position_error_cm",
        joints_cm.iter().map(|(s, e)| vec![*s, *e]),
    )?;
    line_chart(
        &out.join("fig3_4.png"),
        "Average localisation error vs. measurement error (24 anchors)",
        ("distance noise sigma", "mean localisation error"),
        (config.sigma_max, max_y(&fig3_4)),
        &[("least squares".into(), fig3_4.clone())],
    )?;
    for (k, (curve, file)) in [3, 10]
        .iter()
        .zip(top.iter().zip(["fig3_5.png", "fig3_6.png"]))
    {
        line_chart(
            &out.join(file),
            &format!(
                "True position (threshold {}) in the top {k} minima vs. measurement error",
                config.threshold
            ),
            ("distance noise sigma", "frequency %"),
            (config.sigma_max, 105.0),
            &[(format!("top {k} by residual"), curve.clone())],
        )?;
    }
    line_chart(
        &out.join("joint_error.png"),
        &format!("Object centre from the 24 joints of {sequence}, frame {frame}"),
        ("joint error cm (RMS 3D)", "mean position error cm"),
        (config.joint_sigma_max_m * 100.0, max_y(&joints_cm)),
        &[("least squares".into(), joints_cm.clone())],
    )?;

    let fit = study::linear_fit(&fig3_4);
    let at = |curve: &[(f64, f64)], x: f64| study::value_at(curve, x).unwrap_or(f64::NAN);
    let summary = serde_json::json!({
        "config": config,
        "fig3_4": {"slope": fit.slope, "intercept": fit.intercept, "r2": fit.r2},
        "fig3_5": {"top": 3, "at_zero_pct": top[0][0].1, "mean_pct": mean(&top[0])},
        "fig3_6": {"top": 10, "at_zero_pct": top[1][0].1, "mean_pct": mean(&top[1])},
        "joint_error": {
            "data": data_root,
            "sequence": sequence,
            "frame": frame,
            "fit": study::linear_fit(&joints_cm),
            "position_error_cm_at_3cm": at(&joints_cm, 3.0),
            "position_error_cm_at_5cm": at(&joints_cm, 5.0),
        },
    });
    let text = serde_json::to_string_pretty(&summary)?;
    h2oca_io::write_atomic(&out.join("summary.json"), |w| {
        std::io::Write::write_all(w, text.as_bytes())
    })?;
    if args.json {
        crate::emit(&text)
    } else {
        crate::emit(&format!(
            "Fig 3.4: error = {:.3} sigma + {:.3} (R^2 {:.4}); true position in the top 3 / top \
             10 at sigma 0: {:.0} % / {:.0} %, over all sigmas {:.1} % / {:.1} %; joints of \
             {sequence} frame {frame}: a 3 cm joint error moves the object centre {:.1} cm, \
             5 cm {:.1} cm -> {}",
            fit.slope,
            fit.intercept,
            fit.r2,
            top[0][0].1,
            top[1][0].1,
            mean(&top[0]),
            mean(&top[1]),
            at(&joints_cm, 3.0),
            at(&joints_cm, 5.0),
            out.display()
        ))
    }
}

/// The mean of a curve's values.
fn mean(curve: &[(f64, f64)]) -> f64 {
    curve.iter().map(|p| p.1).sum::<f64>() / curve.len().max(1) as f64
}
