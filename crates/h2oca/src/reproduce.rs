//! `h2oca reproduce`: the thesis's Tables 4.1, 4.2, 4.3 and A.2 on a BEHAVE dataset, its
//! published numbers beside ours.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use h2oca_pipeline::Progress;
use h2oca_pipeline::reproduce::{ReproduceSettings, duration, reproduce};

#[derive(Args)]
#[command(
    about = "Train what the thesis's tables need and write them beside its published numbers",
    long_about = "Train the four networks of thesis Table 4.1 (H2O-CA with the next-frame loss, \
                  with the next-4 loss, chained, and the encoder-only one) with the thesis's \
                  recipe (--preset thesis, camera 3) on the dataset's training split, score \
                  them with the hold and nearest-neighbour baselines on every camera of its \
                  test split (n=1, n=4 and recursive; clean and regressor human input), and \
                  write DIR/tables.md, DIR/tables.html and DIR/table_4_1.csv, table_4_2.csv, \
                  table_4_3.csv and table_a2.csv: Tables 4.1, 4.2 (E_c, E_v2v), 4.3 (human and \
                  object error after per-frame and 10 s joint Procrustes) and A.2 (per video), \
                  each with the thesis's published numbers in a column beside ours. Before any \
                  training it times the recipe on this machine and says how long each step \
                  will take. Interrupted, run it again with the same arguments: it resumes.",
    after_help = "Examples:\n  \
        h2oca reproduce --data behave --body-dir smplh --out target/thesis --estimate\n  \
        h2oca reproduce --data behave --body-dir smplh --out target/thesis\n  \
        h2oca reproduce --data target/behave-like --body-dir target/behave-like/body_models \
        --out target/thesis-quick --quick"
)]
pub struct ReproduceArgs {
    /// A dataset in BEHAVE's layout, with its split.json (train and test).
    #[arg(long)]
    data: PathBuf,
    /// The body models that pose its people: a folder of SMPL-H files by gender
    /// (SMPLH_male.pkl and SMPLH_female.pkl as released, or male/model.npz ...), one file,
    /// or `builtin`.
    #[arg(long, visible_alias = "body", default_value = "builtin")]
    body_dir: String,
    #[arg(long, default_value = "target/thesis")]
    out: PathBuf,
    /// The recipe at a small size (64-wide networks, 2 epochs): the whole path in minutes,
    /// not the thesis's numbers.
    #[arg(long)]
    quick: bool,
    /// Only measure and say how long it would take.
    #[arg(long)]
    estimate: bool,
}

pub fn run(args: ReproduceArgs) -> Result<()> {
    let settings = ReproduceSettings {
        data: args.data,
        body: args.body_dir,
        out: args.out,
        quick: args.quick,
        estimate_only: args.estimate,
    };
    let done = reproduce(&settings, Progress::stderr())?;
    let Some(done) = done.done else {
        return crate::print::emit(&done.plan.describe());
    };
    let mut text = String::new();
    for t in &done.tables {
        text += &format!("{}: {} rows\n", t.title, t.rows.len());
    }
    text += &format!(
        "tables: {} and {} (and {} CSV files beside them), in {}",
        done.markdown.display(),
        done.html.display(),
        done.csv.len(),
        duration(done.seconds)
    );
    crate::print::emit(&text)
}
