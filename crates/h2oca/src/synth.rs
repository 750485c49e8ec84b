//! `h2oca synth`: write the built-in synthetic dataset in BEHAVE's layout.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use h2oca_data::synth::scenario::Interaction;
use h2oca_data::synth::{AvatarNoise, FitJitter, SynthConfig};
use h2oca_pipeline::Progress;
use h2oca_pipeline::synth::{Existing, SynthSettings, synthesize};

#[derive(Args)]
#[command(
    about = "Generate the built-in synthetic human-object interaction dataset",
    long_about = "Generate synthetic human-object interaction in BEHAVE's layout: the built-in \
                  body model (saved in the dataset) lifting, carrying, pushing and pulling, \
                  holding, hugging, sitting on, leaning on and carrying on the back BEHAVE's 20 \
                  objects, seen by four calibrated cameras on a ring. Every sequence has \
                  annotations.npz with the fraction of the object hidden by the body per camera \
                  and who touches the object. The split holds out whole subjects (Sub03 test, \
                  Sub08 validation). The same seed gives the same bytes.",
    after_help = "Examples:\n  \
        h2oca synth --out target/synthetic --overwrite --debug-view\n  \
        h2oca synth --out data/boxes --objects boxsmall,boxlarge --interactions lift,move --sequences 8\n  \
        h2oca synth --out data/noisy --avatar-noise 1.5,3,2,2 --seed 7\n\n\
        Interactions: lift, hug, move (carry while walking), push (push and pull), hand (one hand), \
        back, sit, lean."
)]
pub struct SynthArgs {
    /// Output folder (must be empty or absent, unless --overwrite).
    #[arg(long)]
    out: PathBuf,
    /// Replace the output folder if it holds a dataset this command made before (anything
    /// else is never deleted).
    #[arg(long, conflicts_with = "resume")]
    overwrite: bool,
    /// Finish a run that was interrupted: keep the sequences it completed (the settings must
    /// be the same, as saved in synth.toml).
    #[arg(long)]
    resume: bool,
    #[arg(long, default_value_t = SynthConfig::default().sequences)]
    sequences: usize,
    /// Frames per sequence (30 fps).
    #[arg(long, default_value_t = 300)]
    frames: usize,
    /// Objects to use (comma-separated BEHAVE names); all 20 by default.
    #[arg(long, value_delimiter = ',')]
    objects: Vec<String>,
    /// Interactions to use (comma-separated action words); all by default.
    #[arg(long, value_delimiter = ',')]
    interactions: Vec<String>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Avatar-regressor noise on the human parameters: JITTER_CM,JITTER_DEG,BIAS_CM,BIAS_DEG.
    #[arg(long, value_delimiter = ',', num_args = 1)]
    avatar_noise: Option<Vec<f64>>,
    /// The fits' per-frame jitter, OBJECT_DEG,OBJECT_MM[,HUMAN_DEG,HUMAN_MM] (standard
    /// deviation per axis of the object's rotation and translation, and of each joint's
    /// rotation and the body's translation); BEHAVE's, measured on its sample, by default.
    #[arg(
        long,
        value_delimiter = ',',
        num_args = 1,
        conflicts_with = "exact_fits"
    )]
    fit_jitter: Option<Vec<f64>>,
    /// Write the object's and the human's poses exactly, without the fits' jitter.
    #[arg(long)]
    exact_fits: bool,
    /// Pose each subject with a body model of its gender, written as SMPL-H's are released
    /// (body_models/SMPLH_male.pkl, SMPLH_female.pkl; give --body-dir OUT/body_models to the
    /// other commands); else everyone with the built-in body.
    #[arg(long)]
    gendered_bodies: bool,
    /// Write split.json as BEHAVE's is, train and test only (the validation subject, Sub08,
    /// joins train).
    #[arg(long)]
    behave_split: bool,
    /// Also write a debug view of each sequence's motion (seen by camera 1 and from above) to
    /// <out>/debug/<sequence>.png.
    #[arg(long)]
    debug_view: bool,
    #[arg(long)]
    json: bool,
}

pub fn run(args: SynthArgs) -> Result<()> {
    if args.sequences == 0 || args.sequences > 10_000 {
        bail!("--sequences must be between 1 and 10000");
    }
    if args.frames > 100_000 {
        bail!("--frames must be at most 100000");
    }
    let interactions = args
        .interactions
        .iter()
        .map(|a| {
            Interaction::from_action(a).ok_or_else(|| {
                let known: Vec<&str> = Interaction::ALL.iter().map(|i| i.action()).collect();
                anyhow::anyhow!(
                    "--interactions: unknown `{a}` (expected one of {})",
                    known.join(", ")
                )
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let noise = match args.avatar_noise.as_deref() {
        None => None,
        Some([jc, jd, bc, bd]) if [jc, jd, bc, bd].iter().all(|x| x.is_finite() && **x >= 0.0) => {
            Some(AvatarNoise {
                jitter_cm: *jc,
                jitter_deg: *jd,
                bias_cm: *bc,
                bias_deg: *bd,
                ..AvatarNoise::default()
            })
        }
        Some(_) => bail!(
            "--avatar-noise: expected four non-negative numbers JITTER_CM,JITTER_DEG,BIAS_CM,BIAS_DEG"
        ),
    };
    let fit_jitter = match args.fit_jitter.as_deref() {
        _ if args.exact_fits => None,
        None => Some(FitJitter::behave()),
        Some(v) if matches!(v.len(), 2 | 4) && v.iter().all(|x| x.is_finite() && *x >= 0.0) => {
            let behave = FitJitter::behave();
            Some(FitJitter {
                rotation_deg: v[0],
                translation_mm: v[1],
                human_rotation_deg: v.get(2).copied().unwrap_or(behave.human_rotation_deg),
                human_translation_mm: v.get(3).copied().unwrap_or(behave.human_translation_mm),
            })
        }
        Some(_) => bail!(
            "--fit-jitter: expected two or four non-negative numbers \
             OBJECT_DEG,OBJECT_MM[,HUMAN_DEG,HUMAN_MM]"
        ),
    };
    let config = SynthConfig {
        sequences: args.sequences,
        frames: args.frames,
        objects: args.objects,
        interactions,
        seed: args.seed,
        noise,
        fit_jitter,
        gendered_bodies: args.gendered_bodies,
        behave_split: args.behave_split,
    };
    let existing = match (args.overwrite, args.resume) {
        (true, _) => Existing::Overwrite,
        (_, true) => Existing::Resume,
        _ => Existing::Refuse,
    };
    let summary = synthesize(
        &SynthSettings {
            config,
            out: args.out.clone(),
            existing,
            debug_view: args.debug_view,
        },
        Progress::stderr(),
    )?;
    if args.json {
        return crate::print::emit(&serde_json::to_string_pretty(&summary)?);
    }
    crate::print::emit(&format!(
        "wrote {} sequences ({} frames, {} objects) to {}: {} train, {} val, {} test\n",
        summary.sequences.len(),
        summary.frames,
        summary.objects.len(),
        args.out.display(),
        summary.train,
        summary.val,
        summary.test
    ))
}
