//! `h2oca metrics`: any trajectory scored against a sequence's ground truth in one camera.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::Args;
use h2oca_data::template::Template;
use h2oca_data::view::Track;
use h2oca_eval::score::{FrameErrors, Poses, Scores, VERTEX_BUDGET, score};
use h2oca_eval::simplify::simplify_to;
use h2oca_geometry::Vec3;
use h2oca_io::NpzFile;

use crate::track::VideoArgs;

/// BEHAVE's frame rate (the 30 fps release).
const FPS: f64 = 30.0;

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

/// `[T, 3]` rows of `key` as vectors.
fn triples(npz: &mut NpzFile, key: &str) -> Result<Vec<Vec3>> {
    let a = npz.f64(key)?;
    if a.shape.len() != 2 || a.shape[1] != 3 {
        bail!(
            "{}: `{key}` has shape {}, expected (T, 3)",
            npz.path().display(),
            h2oca_io::format_shape(&a.shape)
        );
    }
    if let Some(i) = a.data.iter().position(|x| !x.is_finite()) {
        bail!(
            "{}: `{key}` has a non-finite value in row {}",
            npz.path().display(),
            i / 3
        );
    }
    Ok(a.data
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect())
}

/// A trajectory file matched to a track's frames: per frame of the track, the predicted pose
/// (zero where the file has no row for it) and whether the frame counts.
pub struct Prediction {
    pub rotation: Vec<Vec3>,
    pub translation: Vec<Vec3>,
    pub counted: Vec<bool>,
}

/// Reads `path` (BEHAVE's object layout, `predicted` and `frame_times` optional) against
/// `track`'s frames: by frame_times when the file has them, else by position.
pub fn read_prediction(path: &Path, track: &Track) -> Result<Prediction> {
    let mut npz = NpzFile::open(path)?;
    let rotation = triples(&mut npz, "angles")?;
    let translation = triples(&mut npz, "trans")?;
    if rotation.len() != translation.len() {
        bail!(
            "{}: `angles` has {} rows and `trans` {}",
            path.display(),
            rotation.len(),
            translation.len()
        );
    }
    let flags: Option<Vec<bool>> = if npz.contains("predicted") {
        Some(
            npz.f64("predicted")?
                .data
                .iter()
                .map(|&x| x != 0.0)
                .collect(),
        )
    } else {
        None
    };
    // Each ground-truth frame's row in the file.
    let rows: Vec<Option<usize>> = if npz.contains("frame_times") {
        let times = npz.strings("frame_times")?.data;
        let at: HashMap<&str, usize> = times
            .iter()
            .enumerate()
            .map(|(i, t)| (t.as_str(), i))
            .collect();
        track
            .frame_times
            .iter()
            .map(|t| at.get(t.as_str()).copied())
            .collect()
    } else if rotation.len() == track.len() {
        (0..track.len()).map(Some).collect()
    } else {
        bail!(
            "{}: {} rows for {} frames, and no frame_times to match them by",
            path.display(),
            rotation.len(),
            track.len()
        );
    };
    let counted = rows
        .iter()
        .map(|r| r.is_some_and(|i| flags.as_ref().is_none_or(|f| f.get(i) == Some(&true))))
        .collect();
    let pick = |v: &[Vec3]| -> Vec<Vec3> {
        rows.iter()
            .map(|r| r.map_or(Vec3::zeros(), |i| v[i]))
            .collect()
    };
    Ok(Prediction {
        rotation: pick(&rotation),
        translation: pick(&translation),
        counted,
    })
}

/// The template's points the metrics are computed on: centred by its vertex mean and
/// simplified to [`VERTEX_BUDGET`] vertices.
pub fn scoring_points(template: &Template) -> Vec<Vec3> {
    simplify_to(&template.centred(), &template.mesh.faces, VERTEX_BUDGET).0
}

/// Scores an object trajectory (`rotation`, `translation`, the frames `counted`) against
/// `track`'s ground truth on `points`.
pub fn score_track(
    points: &[Vec3],
    track: &Track,
    rotation: &[Vec3],
    translation: &[Vec3],
    counted: &[bool],
) -> (Scores, Vec<Option<FrameErrors>>) {
    let (true_r, true_t) = (track.object_axis_angles(), track.object_translations());
    score(
        points,
        Poses {
            rotation: &true_r,
            translation: &true_t,
        },
        Poses {
            rotation,
            translation,
        },
        counted,
        FPS,
    )
}

pub fn run(args: MetricsArgs) -> Result<()> {
    let (data, track) = args.video.open()?;
    let prediction = read_prediction(&args.pred, &track)?;
    let points = scoring_points(&data.template(&track.object)?);
    let (scores, _) = score_track(
        &points,
        &track,
        &prediction.rotation,
        &prediction.translation,
        &prediction.counted,
    );
    let points = points.len();
    if scores.frames == 0 {
        bail!(
            "{}: no frame to score (no predicted frame matches the sequence's frame times)",
            args.pred.display()
        );
    }
    if args.json {
        return crate::emit(&serde_json::to_string_pretty(&scores)?);
    }
    crate::emit(&format!(
        "{} camera {}: {} frames scored on {} template vertices\n\
         ADD   AUC {:.2} % (VOC {:.2} %), mean {:.2} cm\n\
         ADD-S AUC {:.2} % (VOC {:.2} %), mean {:.2} cm\n\
         Chamfer {:.2} cm (original's {:.2} cm), centre {:.2} cm, v2v {:.2} cm\n\
         translation {:.2} cm, rotation {:.2} deg\n\
         Procrustes-aligned: per frame {:.2} cm, per 10 s {:.2} cm",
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
        scores.procrustes_w1_cm,
        scores.procrustes_w10s_cm,
    ))
}
