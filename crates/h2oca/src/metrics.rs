//! `h2oca metrics`: any trajectory scored against a sequence's ground truth in one camera.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use h2oca_eval::score::{score_trajectory, scoring_points};
use h2oca_pipeline::body::load_bodies;
use h2oca_pipeline::evaluate::human_meshes;
use h2oca_pipeline::trajectory_file::read_trajectory;

use crate::args::VideoArgs;

#[derive(Args)]
#[command(
    about = "Score an object trajectory against a sequence's ground truth",
    long_about = "Score a trajectory (from `h2oca track`, or any tracker writing BEHAVE's \
                  object_fit_all.npz layout: angles [T,3], trans [T,3], in camera K's frame) \
                  against the ground truth of the sequence in camera K, on the object's template \
                  simplified to 1500 vertices. Frames are matched by frame_times when the file has \
                  them, else by position; only frames marked `predicted` count when the file has \
                  that key. Metrics: ADD and ADD-S (mean and AUC over 0-10 cm, the true area \
                  under the recall curve, the original's VOC-style value beside it), Chamfer \
                  distance (thesis eq. 4.2, and the original's half of it), centre error, RMS \
                  vertex error, translation and rotation errors, and Procrustes-aligned errors \
                  per frame and per 10 s window.",
    after_help = "Examples:\n  \
        h2oca metrics --data target/synthetic --sequence Date03_Sub03_boxlarge_lift --camera 1 --pred traj.npz\n  \
        h2oca metrics --data ../shared/behave-sample --sequence Date01_Sub01_backpack_back --camera 0 --pred traj.npz --json"
)]
pub struct MetricsArgs {
    #[command(flatten)]
    video: VideoArgs,
    #[arg(long)]
    pred: PathBuf,
    #[arg(long)]
    json: bool,
}

pub fn run(args: MetricsArgs) -> Result<()> {
    let (data, track) = args.video.open()?;
    let prediction = read_trajectory(&args.pred, &track)?;
    let points = scoring_points(&data.template(&track.object)?);
    // The human as the dataset has it is what a tracker was given.
    let body = load_bodies(&args.video.body)?;
    let human = human_meshes(&track, &track, body.get(track.gender)?)?;
    let (scores, _) = score_trajectory(&points, &track, &prediction, Some(&human));
    let points = points.len();
    if scores.frames == 0 {
        bail!(
            "{}: no frame to score (no predicted frame matches the sequence's frame times)",
            args.pred.display()
        );
    }
    if args.json {
        return crate::print::emit(&serde_json::to_string_pretty(&scores)?);
    }
    crate::print::emit(&format!(
        "{} camera {}: {} frames scored on {} template vertices\n\
         ADD   AUC {:.2} % (VOC {:.2} %), mean {:.2} cm\n\
         ADD-S AUC {:.2} % (VOC {:.2} %), mean {:.2} cm\n\
         Chamfer {:.2} cm (original's {:.2} cm), centre {:.2} cm, v2v {:.2} cm\n\
         translation {:.2} cm, rotation {:.2} deg\n\
         after one similarity of human and object (Table 4.3): per frame human {:.2} cm, \
         object {:.2} cm; per 10 s human {:.2} cm, object {:.2} cm\n\
         RHOBIN: object v2v {:.1} mm, acceleration {:.2} mm/frame^2",
        args.video.sequence,
        args.video.camera,
        scores.frames,
        points,
        scores.add_auc,
        scores.add_auc_voc,
        100.0 * scores.add_mean_m,
        scores.adds_auc,
        scores.adds_auc_voc,
        100.0 * scores.adds_mean_m,
        scores.cd_cm,
        scores.cd_original_cm,
        100.0 * scores.ec_m,
        100.0 * scores.v2v_m,
        scores.trans_err_cm,
        scores.rot_err_deg,
        scores.joint_w1_human_cm,
        scores.joint_w1_object_cm,
        scores.joint_w10s_human_cm,
        scores.joint_w10s_object_cm,
        scores.rhobin_v2v_mm,
        scores.rhobin_acc_mm,
    ))
}
