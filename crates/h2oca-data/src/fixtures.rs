//! A small dataset in BEHAVE's layout, written by the layout writers, for tests (feature
//! `fixtures`). Two sequences of a box handled by a walking person, four calibrated cameras on
//! a ring, an ASCII PLY template with quads, and a split.

use std::f64::consts::TAU;
use std::path::Path;

use h2oca_geometry::{RigidTransform, Vec3, rotation};

use crate::calib::Intrinsics;
use crate::layout::{
    frame_names_30fps, write_extrinsic, write_info, write_intrinsics, write_object_fit_all,
    write_smpl_fit_all, write_split,
};
use crate::sequence::Gender;
use crate::{DataError, Result};

/// The real BEHAVE sample: `$H2OCA_BEHAVE_SAMPLE`, by default `../shared/behave-sample` beside
/// the project. `None`, with the reason on stderr, when it is missing; in CI (`CI` set) a
/// missing sample is a failure, not a skip.
pub fn behave_sample_dir() -> Option<std::path::PathBuf> {
    let dir = std::env::var_os("H2OCA_BEHAVE_SAMPLE")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/behave-sample")
        });
    if dir.is_dir() {
        return Some(dir);
    }
    let msg = format!(
        "the BEHAVE sample folder {} is missing; set H2OCA_BEHAVE_SAMPLE to its path",
        dir.display()
    );
    assert!(std::env::var_os("CI").is_none(), "{msg}");
    eprintln!("skipped: {msg}");
    None
}

/// The sequences the fixture writes: (name, frames, gender).
pub const SEQUENCES: [(&str, usize, Gender); 2] = [
    ("Date05_Sub06_boxsmall_hand", 40, Gender::Female),
    ("Date03_Sub03_boxsmall", 30, Gender::Male),
];

/// A camera `k` of 4 on a ring of radius 2.5 m around the scene centre, looking at it: the
/// camera-to-world transform (camera axes x right, y down, z forward).
pub fn ring_camera(k: usize) -> RigidTransform {
    let centre = Vec3::new(0.0, 0.3, 2.5);
    let angle = TAU * k as f64 / 4.0;
    let eye = centre + Vec3::new(2.5 * angle.sin(), -0.4, -2.5 * angle.cos());
    let forward = (centre - eye).normalize();
    let right = Vec3::new(0.0, 1.0, 0.0).cross(&forward).normalize();
    let down = forward.cross(&right);
    RigidTransform::new(
        h2oca_geometry::Mat3::from_columns(&[right, down, forward]),
        eye,
    )
}

pub fn intrinsics() -> Intrinsics {
    Intrinsics {
        width: 2048,
        height: 1536,
        fx: 979.784,
        fy: 979.840,
        cx: 1018.952,
        cy: 779.486,
        distortion: vec![0.5, -2.6, 0.0, 0.0, 1.4, 0.4, -2.5, 1.3],
    }
}

/// Smooth parameters of frame `t`: (SMPL-H pose, trans, object angle, object translation).
pub fn frame(t: usize, phase: f64) -> (Vec<f64>, Vec3, Vec3, Vec3) {
    let s = t as f64 / 30.0 + phase;
    let mut pose = vec![0.0; 156];
    // Upright in BEHAVE's y-down world: turn by pi about x, then a slow yaw.
    let root = rotation::compose(
        &Vec3::new(0.0, 0.3 * s.sin(), 0.0),
        &Vec3::new(std::f64::consts::PI, 0.0, 0.0),
    );
    pose[..3].copy_from_slice(root.as_slice());
    for (j, amp) in [
        (1, 0.4),
        (2, -0.4),
        (4, 0.5),
        (5, 0.5),
        (16, 0.3),
        (18, 0.6),
    ] {
        pose[3 * j] = amp * (2.0 * s).sin();
    }
    let trans = Vec3::new(0.3 * s, 0.5, 2.6 + 0.1 * s.cos());
    let angle = Vec3::new(0.1 * s, 0.8 + 0.5 * s, -0.2);
    let object = Vec3::new(0.3 * s + 0.2, 0.9, 2.3);
    (pose, trans, angle, object)
}

/// An axis-aligned box `size` (metres) with quad faces, as ASCII PLY with colours.
pub fn box_ply(size: Vec3, offset: Vec3) -> String {
    let mut text = String::from(
        "ply\nformat ascii 1.0\ncomment box\nelement vertex 8\nproperty float x\nproperty float y\n\
         property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
         element face 6\nproperty list uchar int vertex_indices\nend_header\n",
    );
    for k in 0..8 {
        let c = Vec3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64);
        let p = offset + c.component_mul(&size) - size / 2.0;
        text.push_str(&format!("{} {} {} 200 100 50\n", p.x, p.y, p.z));
    }
    for quad in [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ] {
        text.push_str(&format!(
            "4 {} {} {} {}\n",
            quad[0], quad[1], quad[2], quad[3]
        ));
    }
    text
}

/// Writes the fixture dataset under `root`.
pub fn write_dataset(root: &Path) -> Result<()> {
    let params = root.join(crate::dataset::PARAMS_DIR);
    for (i, (name, frames, gender)) in SEQUENCES.iter().enumerate() {
        let dir = params.join(name);
        let times = frame_names_30fps(3000, *frames);
        let (mut poses, mut trans, mut angles, mut otrans) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for t in 0..*frames {
            let (p, tr, a, o) = frame(t, i as f64);
            poses.extend(p);
            trans.push(tr);
            angles.push(a);
            otrans.push(o);
        }
        let betas = vec![[0.5, -0.3, 0.2, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0]; *frames];
        write_smpl_fit_all(
            &dir.join("smpl_fit_all.npz"),
            &times,
            &poses,
            &betas,
            &trans,
        )?;
        write_object_fit_all(&dir.join("object_fit_all.npz"), &times, &angles, &otrans)?;
        write_info(&dir.join("info.json"), "boxsmall", *gender)?;
    }
    for date in ["Date05", "Date03"] {
        for k in 0..4 {
            write_extrinsic(
                &crate::calib::extrinsic_path(root, date, k),
                &ring_camera(k),
            )?;
        }
    }
    for k in 0..4 {
        write_intrinsics(&crate::calib::intrinsics_path(root, k), &intrinsics())?;
    }
    let objects = root.join("objects").join("boxsmall");
    std::fs::create_dir_all(&objects).map_err(|e| DataError::dataset(&objects, e.to_string()))?;
    let ply = objects.join("boxsmall_f1000.ply");
    std::fs::write(
        &ply,
        box_ply(Vec3::new(0.3, 0.2, 0.25), Vec3::new(0.4, 1.0, 0.1)),
    )
    .map_err(|e| DataError::dataset(&ply, e.to_string()))?;
    write_split(
        &root.join("split.json"),
        &[SEQUENCES[0].0.to_string()],
        &[],
        &[SEQUENCES[1].0.to_string()],
    )
}
