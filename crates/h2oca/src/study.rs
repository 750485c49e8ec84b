//! `h2oca study`: the thesis's studies as reproducible commands.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};
use h2oca_eval::trilateration::StudyConfig;
use h2oca_pipeline::Progress;
use h2oca_pipeline::study::{TrilaterationSettings, trilateration};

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
        Study::Trilateration(a) => run_trilateration(a),
    }
}

fn run_trilateration(args: TrilaterationArgs) -> Result<()> {
    let settings = TrilaterationSettings {
        out: args.out,
        config: StudyConfig {
            seed: args.seed,
            trials: args.trials,
            steps: args.steps,
            starts: args.starts,
            ..StudyConfig::default()
        },
        data: args.data,
        sequence: args.sequence,
        frame: args.frame,
        body: args.body,
    };
    let s = trilateration(&settings, Progress::stderr())?;
    if args.json {
        return crate::print::emit(&serde_json::to_string_pretty(&s)?);
    }
    let j = &s.joint_error;
    crate::print::emit(&format!(
        "Fig 3.4: error = {:.3} sigma + {:.3} (R^2 {:.4}); true position in the top 3 / top \
         10 at sigma 0: {:.0} % / {:.0} %, over all sigmas {:.1} % / {:.1} %; joints of \
         {} frame {}: a 3 cm joint error moves the object centre {:.1} cm, \
         5 cm {:.1} cm -> {}",
        s.fig3_4.slope,
        s.fig3_4.intercept,
        s.fig3_4.r2,
        s.fig3_5.at_zero_pct,
        s.fig3_6.at_zero_pct,
        s.fig3_5.mean_pct,
        s.fig3_6.mean_pct,
        j.sequence,
        j.frame,
        j.position_error_cm_at_3cm,
        j.position_error_cm_at_5cm,
        settings.out.display()
    ))
}
