//! `h2oca demo`: the whole job on the built-in dataset (synthesize, train H2O-CA and the
//! encoder-only baseline, evaluate them with the other baselines) and a report of what this
//! run measured.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use h2oca_pipeline::Progress;
use h2oca_pipeline::demo::{DemoSettings, demo};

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
    /// Smaller networks and fewer epochs (about 9.5 minutes on 2 cores).
    #[arg(long)]
    quick: bool,
    /// Also track and score a BEHAVE dataset (its world frame as the only camera when it has no
    /// calibration) with the network trained here.
    #[arg(long)]
    behave: Option<PathBuf>,
    /// With --behave: the SMPL-H models that pose its people, a folder by gender (see `h2oca
    /// train --help`); the built-in body stands in when absent, as the report says.
    #[arg(long, visible_alias = "body", requires = "behave")]
    body_dir: Option<String>,
}

pub fn run(args: DemoArgs) -> Result<()> {
    let settings = DemoSettings {
        out: args.out,
        quick: args.quick,
        behave: args.behave,
        behave_body: args.body_dir,
    };
    let done = demo(&settings, Progress::stderr())?;
    let mut text = crate::print::evaluation(&done.evaluation, &settings.out.join("eval"));
    text += &format!(
        "report: {} and {} ({:.0} s)",
        done.report_md.display(),
        done.report_html.display(),
        done.seconds
    );
    crate::print::emit(&text)
}
