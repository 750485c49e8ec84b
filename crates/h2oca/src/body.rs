//! `h2oca body`: evaluate a body model, to check a model file or look at a pose.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use h2oca_body::skeleton::pose_for_model;
use h2oca_body::{BodyModel, builtin};
use h2oca_geometry::Vec3;
use h2oca_io::NpzFile;
use serde::Serialize;

#[derive(Args)]
#[command(
    about = "Pose a body model and print its joints (and write the mesh)",
    long_about = "Pose a body model and print its joints; optionally write the posed mesh as PLY \
                  or save the model as .npz. The model is the built-in open body model or an \
                  SMPL / SMPL-H .npz (v_template, shapedirs, posedirs, J_regressor, weights, \
                  kintree_table, f). Poses of 72 (SMPL) or 156 (SMPL-H) values are converted \
                  to the model's skeleton.",
    after_help = "Examples:\n  \
        h2oca body --model builtin --betas 1.0,0.5 --json\n  \
        h2oca body --rotate left_shoulder=0,0,-1.2 --rotate left_elbow=0,1.5,0 --mesh-out arm.ply\n  \
        h2oca body --model SMPLH_male.npz --pose-npz smpl_fit_all.npz --frame 100 --json\n  \
        h2oca body --model builtin --save-model builtin-body.npz"
)]
pub struct BodyArgs {
    /// `builtin`, or the path of an SMPL / SMPL-H model in .npz form.
    #[arg(long, default_value = "builtin")]
    model: String,
    /// Shape coefficients, comma-separated (at most 10; missing ones are 0).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    betas: Option<Vec<f64>>,
    /// An .npz with `pose` or `poses` (72 or 156 values, or one row per frame), and optionally
    /// `betas` and `trans` (BEHAVE's smpl_fit_all.npz works as it is).
    #[arg(long)]
    pose_npz: Option<PathBuf>,
    /// The frame to take from --pose-npz when its arrays have one row per frame.
    #[arg(long, default_value_t = 0)]
    frame: usize,
    /// Set one joint's rotation, as NAME=x,y,z (axis-angle, radians; NAME or index). Repeatable.
    #[arg(long, value_name = "JOINT=X,Y,Z")]
    rotate: Vec<String>,
    /// Translation x,y,z (metres); the pelvis lands at J0 + trans.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, num_args = 1)]
    trans: Option<Vec<f64>>,
    /// Write the posed mesh here as PLY.
    #[arg(long)]
    mesh_out: Option<PathBuf>,
    /// Save the model itself here, in the .npz layout of an SMPL file.
    #[arg(long)]
    save_model: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Joint {
    index: usize,
    name: String,
    position: [f64; 3],
}

#[derive(Serialize)]
struct Report {
    model: String,
    vertices: usize,
    faces: usize,
    joints: Vec<Joint>,
    betas: Vec<f64>,
    trans: [f64; 3],
    /// Extent of the posed mesh along the model's y axis (metres).
    height_y: f64,
    mesh: Option<PathBuf>,
    saved_model: Option<PathBuf>,
}

/// Parameters read from --pose-npz.
#[derive(Default)]
struct FileParams {
    pose: Option<Vec<f64>>,
    betas: Option<Vec<f64>>,
    trans: Option<Vec<f64>>,
}

pub fn load_model(spec: &str) -> Result<BodyModel> {
    if spec == "builtin" {
        Ok(builtin::model())
    } else {
        BodyModel::from_npz(spec).with_context(|| format!("loading body model {spec}"))
    }
}

/// Row `frame` of `key` (or the whole array when it is one-dimensional).
fn row(npz: &mut NpzFile, key: &str, frame: usize) -> Result<Vec<f64>> {
    let array = npz.f64(key)?;
    match array.shape.as_slice() {
        [_] => Ok(array.data),
        [frames, width] => {
            if frame >= *frames {
                bail!(
                    "{}: --frame {frame} is out of range: `{key}` has {frames} frames",
                    npz.path().display()
                );
            }
            Ok(array.data[frame * width..(frame + 1) * width].to_vec())
        }
        other => bail!(
            "{}: key `{key}` has shape {}, expected (N,) or (frames, N)",
            npz.path().display(),
            h2oca_io::format_shape(other)
        ),
    }
}

fn read_params(path: &PathBuf, frame: usize) -> Result<FileParams> {
    let mut npz = NpzFile::open(path)?;
    let Some(pose_key) = npz.find_key(&["pose", "poses"]) else {
        bail!(
            "{}: missing key `pose` or `poses` (the file has: {})",
            path.display(),
            npz.keys().join(", ")
        );
    };
    let mut params = FileParams {
        pose: Some(row(&mut npz, pose_key, frame)?),
        ..FileParams::default()
    };
    if npz.contains("betas") {
        params.betas = Some(row(&mut npz, "betas", frame)?);
    }
    if npz.contains("trans") {
        params.trans = Some(row(&mut npz, "trans", frame)?);
    }
    Ok(params)
}

/// Parses `NAME=x,y,z` against the model's joints.
fn parse_rotation(model: &BodyModel, spec: &str) -> Result<(usize, [f64; 3])> {
    let usage = || format!("--rotate {spec:?}: expected JOINT=X,Y,Z, e.g. left_elbow=0,1.5,0");
    let (name, values) = spec.split_once('=').with_context(usage)?;
    let joint = model
        .joint_index(name)
        .or_else(|| {
            name.parse()
                .ok()
                .filter(|&j: &usize| j < model.num_joints())
        })
        .with_context(|| {
            format!(
                "--rotate: no joint {name:?} in {} (joints: {})",
                model.source,
                model.joint_names.join(", ")
            )
        })?;
    let v: Vec<f64> = values
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(usage)?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok((joint, [*x, *y, *z])),
        _ => bail!(usage()),
    }
}

fn vec3(values: &[f64], what: &str) -> Result<Vec3> {
    match values {
        [x, y, z] => Ok(Vec3::new(*x, *y, *z)),
        _ => bail!("{what}: expected 3 values x,y,z, got {}", values.len()),
    }
}

pub fn run(args: BodyArgs) -> Result<()> {
    if let Some(path) = &args.mesh_out {
        h2oca_io::check_writable(path)?;
    }
    let model = load_model(&args.model)?;
    let file = match &args.pose_npz {
        Some(path) => read_params(path, args.frame)?,
        None => FileParams::default(),
    };
    let betas = args.betas.or(file.betas).unwrap_or_default();
    let trans = match args.trans.or(file.trans) {
        Some(t) => vec3(&t, "trans")?,
        None => Vec3::zeros(),
    };
    let mut pose = match &file.pose {
        Some(p) => pose_for_model(p, model.num_joints())?.into_owned(),
        None => model.rest_pose(),
    };
    for spec in &args.rotate {
        let (joint, aa) = parse_rotation(&model, spec)?;
        pose[3 * joint..3 * joint + 3].copy_from_slice(&aa);
    }

    let shaped = model.shape(&betas)?;
    let posed = model.pose(&shaped, &pose, &trans)?;

    if let Some(path) = &args.mesh_out {
        let vertices: Vec<[f64; 3]> = posed.vertices.iter().map(|v| [v.x, v.y, v.z]).collect();
        h2oca_io::ply::write_mesh(path, &vertices, &model.faces)?;
    }
    if let Some(path) = &args.save_model {
        model.save_npz(path)?;
    }

    let (lo, hi) = posed
        .vertices
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v.y), hi.max(v.y))
        });
    let report = Report {
        model: model.source.clone(),
        vertices: model.num_vertices(),
        faces: model.faces.len(),
        joints: posed
            .joints
            .iter()
            .enumerate()
            .map(|(index, p)| Joint {
                index,
                name: model.joint_names[index].clone(),
                position: [p.x, p.y, p.z],
            })
            .collect(),
        betas,
        trans: [trans.x, trans.y, trans.z],
        height_y: hi - lo,
        mesh: args.mesh_out,
        saved_model: args.save_model,
    };
    if args.json {
        crate::emit(&serde_json::to_string_pretty(&report)?)
    } else {
        crate::emit(&table(&report))
    }
}

fn table(r: &Report) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "model {}: {} vertices, {} faces, {} joints; mesh extent along y {:.3} m",
        r.model,
        r.vertices,
        r.faces,
        r.joints.len(),
        r.height_y
    );
    let _ = writeln!(
        out,
        "{:>3}  {:<16} {:>9} {:>9} {:>9}",
        "#", "joint", "x", "y", "z"
    );
    for j in &r.joints {
        let [x, y, z] = j.position;
        let _ = writeln!(
            out,
            "{:>3}  {:<16} {x:>9.4} {y:>9.4} {z:>9.4}",
            j.index, j.name
        );
    }
    if let Some(p) = &r.mesh {
        let _ = writeln!(out, "posed mesh written to {}", p.display());
    }
    if let Some(p) = &r.saved_model {
        let _ = writeln!(out, "model saved to {}", p.display());
    }
    out
}
