//! The thesis's studies as pipelines: §3.3.4, trilateration under noise (Figs 3.4-3.6) and
//! with a real body's joints as anchors.

use std::path::PathBuf;

use h2oca_data::Dataset;
use h2oca_eval::evaluation::line_chart;
use h2oca_eval::trilateration::{self as study, LinearFit, StudyConfig};
use serde::Serialize;

use crate::video::camera_track;
use crate::{PipelineError, Progress, Result, output_folder};
use h2oca_eval::table::write_numbers;

/// The trilateration study's settings.
#[derive(Debug, Clone)]
pub struct TrilaterationSettings {
    pub out: PathBuf,
    pub config: StudyConfig,
    /// The dataset whose joints serve as anchors: when `None`, the BEHAVE sample at
    /// `$H2OCA_BEHAVE_SAMPLE` or `../shared/behave-sample` if there is one, else a small
    /// built-in dataset made in `out/anchor-data`.
    pub data: Option<PathBuf>,
    /// Its sequence (the first when `None`) and frame (the middle one when `None`).
    pub sequence: Option<String>,
    pub frame: Option<usize>,
    /// `builtin`, or an SMPL / SMPL-H file, for the joints.
    pub body: String,
}

/// A curve's fraction at sigma 0 and over all sigmas (Figs 3.5, 3.6).
#[derive(Debug, Clone, Serialize)]
pub struct TopMinima {
    pub top: usize,
    pub at_zero_pct: f64,
    pub mean_pct: f64,
}

/// The real-anchor variant: a frame's 24 joints, the object centre as the target.
#[derive(Debug, Clone, Serialize)]
pub struct JointAnchors {
    pub data: PathBuf,
    pub sequence: String,
    pub frame: usize,
    pub fit: LinearFit,
    pub position_error_cm_at_3cm: f64,
    pub position_error_cm_at_5cm: f64,
}

/// What the study measured: `out/summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Trilateration {
    pub config: StudyConfig,
    pub fig3_4: LinearFit,
    pub fig3_5: TopMinima,
    pub fig3_6: TopMinima,
    pub joint_error: JointAnchors,
}

/// The dataset the real-anchor variant reads, made when there is none.
fn anchor_data(settings: &TrilaterationSettings, progress: Progress) -> Result<PathBuf> {
    if let Some(d) = &settings.data {
        return Ok(d.clone());
    }
    let sample = std::env::var_os("H2OCA_BEHAVE_SAMPLE")
        .map_or_else(|| PathBuf::from("../shared/behave-sample"), PathBuf::from);
    if sample.is_dir() {
        return Ok(sample);
    }
    let made = settings.out.join("anchor-data");
    // Made once; an interrupted making resumes.
    let resume = made.join(h2oca_data::synth::CONFIG_FILE).is_file();
    if !resume {
        progress.note(format_args!(
            "no BEHAVE sample: making a small built-in dataset in {}",
            made.display()
        ));
    }
    let config = h2oca_data::synth::SynthConfig {
        sequences: 3,
        frames: 60,
        ..Default::default()
    };
    h2oca_data::synth::generate(&config, &made, resume, &|| {})?;
    Ok(made)
}

fn max_y(points: &[(f64, f64)]) -> f64 {
    points.iter().map(|p| p.1).fold(0.0, f64::max) * 1.05
}

/// The mean of a curve's values.
fn mean(curve: &[(f64, f64)]) -> f64 {
    curve.iter().map(|p| p.1).sum::<f64>() / curve.len().max(1) as f64
}

/// Runs the study and writes its PNG plots, CSV numbers and `summary.json` to `out`.
pub fn trilateration(
    settings: &TrilaterationSettings,
    progress: Progress,
) -> Result<Trilateration> {
    let config = &settings.config;
    if config.trials == 0 || config.steps < 2 || config.starts == 0 {
        return Err(PipelineError::StudySize);
    }
    let out = &settings.out;
    output_folder(out)?;

    // The real anchors first: a bad dataset fails before the long loops.
    let data_root = anchor_data(settings, progress)?;
    let data = Dataset::open(&data_root)?;
    let sequence = match &settings.sequence {
        Some(s) => s.clone(),
        None => data
            .sequence_names()
            .into_iter()
            .next()
            .ok_or_else(|| PipelineError::unusable(&data_root, "no sequences"))?,
    };
    let track = camera_track(&data, &sequence, 0, &settings.body, progress)?;
    let frame = settings.frame.unwrap_or(track.len() / 2);
    if frame >= track.len() {
        return Err(PipelineError::FrameOutOfRange {
            frame,
            sequence,
            frames: track.len(),
        });
    }
    let centre = track.object_pose[frame].translation;

    let template = "{msg:>14} [{bar:30}] {pos}/{len} noise levels, {per_sec}, eta {eta}";
    let bar = |what: &str| {
        let b = progress.bar(config.steps as u64, template);
        b.set_message(what.to_string());
        b
    };
    let b = bar("Fig 3.4");
    let fig3_4 = study::localisation_error(config, &|| b.inc(1))?;
    b.finish();
    let b = bar("Figs 3.5-3.6");
    let top = study::true_position_in_top(config, &[3, 10], &|| b.inc(1))?;
    b.finish();
    let b = bar("joint error");
    let joints = study::joint_error(config, &track.joints[frame], &centre, &|| b.inc(1))?;
    b.finish();
    let joints_cm: Vec<(f64, f64)> = joints.iter().map(|(s, e)| (s * 100.0, e * 100.0)).collect();

    let pairs = |curve: &[(f64, f64)]| curve.iter().map(|(x, y)| vec![*x, *y]).collect::<Vec<_>>();
    write_numbers(
        &out.join("fig3_4.csv"),
        &["sigma", "mean_error"],
        pairs(&fig3_4),
    )?;
    write_numbers(
        &out.join("fig3_5_6.csv"),
        &["sigma", "top3_pct", "top10_pct"],
        top[0]
            .iter()
            .zip(&top[1])
            .map(|((s, t3), (_, t10))| vec![*s, *t3, *t10]),
    )?;
    write_numbers(
        &out.join("joint_error.csv"),
        &["joint_error_cm", "mean_position_error_cm"],
        pairs(&joints_cm),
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

    let at = |curve: &[(f64, f64)], x: f64| study::value_at(curve, x).unwrap_or(f64::NAN);
    let minima = |k: usize, curve: &[(f64, f64)]| TopMinima {
        top: k,
        at_zero_pct: curve[0].1,
        mean_pct: mean(curve),
    };
    let result = Trilateration {
        config: config.clone(),
        fig3_4: study::linear_fit(&fig3_4),
        fig3_5: minima(3, &top[0]),
        fig3_6: minima(10, &top[1]),
        joint_error: JointAnchors {
            data: data_root,
            sequence,
            frame,
            fit: study::linear_fit(&joints_cm),
            position_error_cm_at_3cm: at(&joints_cm, 3.0),
            position_error_cm_at_5cm: at(&joints_cm, 5.0),
        },
    };
    let text = serde_json::to_string_pretty(&result).expect("a summary serialises");
    h2oca_io::write_text(&out.join("summary.json"), &text)?;
    Ok(result)
}
