//! The reader, camera views, coordinate systems and windows on a dataset written in BEHAVE's
//! layout by the project's own writers.

use std::path::Path;

use h2oca_body::builtin;
use h2oca_data::calib::read_extrinsic;
use h2oca_data::coords::{
    self, CoordinateSystem, Encoding, HumanRows, RotationOffsetKind, integrate_object, rotation_gap,
};
use h2oca_data::fixtures::{self, SEQUENCES, ring_camera};
use h2oca_data::human_noise::HumanNoise;
use h2oca_data::layout::{frame_names_30fps, write_object_fit_all, write_smpl_fit_all};
use h2oca_data::load::Copies;
use h2oca_data::normalise::Normaliser;
use h2oca_data::sequence::Gender;
use h2oca_data::split::SplitPart;
use h2oca_data::view::{move_human, view, views};
use h2oca_data::windows::{WindowSet, WindowSpec};
use h2oca_data::{Dataset, Problem};
use h2oca_geometry::{RigidTransform, Vec3, rotation};

fn dataset() -> (tempfile::TempDir, Dataset) {
    let dir = tempfile::tempdir().unwrap();
    fixtures::write_dataset(dir.path()).unwrap();
    let data = Dataset::open(dir.path()).unwrap();
    (dir, data)
}

#[test]
fn reads_what_was_written() {
    let (_dir, data) = dataset();
    assert_eq!(
        data.sequence_names(),
        ["Date03_Sub03_boxsmall", "Date05_Sub06_boxsmall_hand"]
    );
    let mut problems = Vec::new();
    let seq = data.read_sequence(SEQUENCES[0].0, &mut problems).unwrap();
    assert!(problems.is_empty(), "{problems:?}");
    assert_eq!(seq.len(), 40);
    assert_eq!(
        seq.frame_times[..3],
        ["t0003.000", "t0003.033", "t0003.067"]
    );
    assert_eq!(seq.gender, Gender::Female);
    assert_eq!(seq.object, "boxsmall");
    let (pose, trans, angle, object) = fixtures::frame(7, 0.0);
    assert!((seq.trans[7] - trans).norm() < 1e-6, "f32 in the file");
    assert!((seq.pose(7)[3] - pose[3]).abs() < 1e-6);
    assert_eq!(seq.object_angles[7], angle);
    assert_eq!(seq.object_trans[7], object);
    assert_eq!(data.split_part(SEQUENCES[0].0), SplitPart::Train);
    assert_eq!(data.split_part(SEQUENCES[1].0), SplitPart::Test);

    let rig = data.rig("Date05", &mut problems).unwrap();
    assert!(rig.calibrated);
    assert_eq!(rig.cameras.len(), 4);
    let k2 = rig.camera(2).unwrap();
    assert!(
        (k2.world_from_camera.rotation - ring_camera(2).rotation)
            .abs()
            .max()
            < 1e-15
    );
    assert_eq!(k2.intrinsics.as_ref().unwrap(), &fixtures::intrinsics());

    // The quads of the ASCII template are fanned into triangles, vertex order kept.
    let template = data.template("boxsmall").unwrap();
    assert_eq!(template.mesh.vertices.len(), 8);
    assert_eq!(template.mesh.faces.len(), 12);
    assert!((template.centre - Vec3::new(0.4, 1.0, 0.1)).norm() < 1e-6);

    let report = data.inspect();
    assert_eq!(report.sequences.len(), 2);
    assert!(report.problems.is_empty(), "{:?}", report.problems);
    assert_eq!(report.sequences[1].cameras, vec![0, 1, 2, 3]);
}

#[test]
fn world_camera_world_round_trip() {
    let (_dir, data) = dataset();
    let seq = data.read_sequence(SEQUENCES[0].0, &mut Vec::new()).unwrap();
    let model = builtin::model();
    let j0 = model.shape(&seq.betas[0]).unwrap().joints[0];
    let root = Vec3::new(seq.pose(5)[0], seq.pose(5)[1], seq.pose(5)[2]);
    for k in 0..4 {
        let world_from_camera = ring_camera(k);
        let (r_k, t_k) = move_human(&root, &seq.trans[5], &j0, &world_from_camera.inverse());
        let (r_w, t_w) = move_human(&r_k, &t_k, &j0, &world_from_camera);
        assert!(rotation_gap(&r_w, &root) < 1e-12);
        assert!((t_w - seq.trans[5]).norm() < 1e-12);
    }
}

#[test]
fn smpl_72_value_poses_give_the_views_of_their_smplh_poses() {
    let (_dir, data) = dataset();
    let name = SEQUENCES[0].0;
    let smplh = data.read_sequence(name, &mut Vec::new()).unwrap();
    assert_eq!(smplh.pose_width, 156);
    // The same frames with SMPL's 72-value selection of each pose.
    let selected: Vec<f64> = (0..smplh.len())
        .flat_map(|t| h2oca_body::skeleton::smplh_pose_to_smpl(smplh.pose(t)).unwrap())
        .collect();
    let path = data.sequence_dir(name).unwrap().join("smpl_fit_all.npz");
    write_smpl_fit_all(
        &path,
        &smplh.frame_times,
        &selected,
        &smplh.betas,
        &smplh.trans,
    )
    .unwrap();
    let smpl = data.read_sequence(name, &mut Vec::new()).unwrap();
    assert_eq!(smpl.pose_width, 72);
    let model = builtin::model();
    let rig = data.rig(&smpl.date, &mut Vec::new()).unwrap();
    let (a, b) = (
        views(&smplh, &rig.cameras, &model).unwrap(),
        views(&smpl, &rig.cameras, &model).unwrap(),
    );
    for (a, b) in a.iter().zip(&b) {
        // Written as f32 both times: the same values.
        assert_eq!(a.pose, b.pose);
        assert_eq!(a.joints, b.joints);
        assert_eq!(a.object_pose, b.object_pose);
    }
}

#[test]
fn camera_frame_body_is_the_world_body_seen_by_the_camera() {
    let (_dir, data) = dataset();
    let seq = data.read_sequence(SEQUENCES[0].0, &mut Vec::new()).unwrap();
    let rig = data.rig(&seq.date, &mut Vec::new()).unwrap();
    let model = builtin::model();
    let shaped = model.shape(&seq.betas[0]).unwrap();
    let template = data.template(&seq.object).unwrap();
    for camera in &rig.cameras {
        let track = view(&seq, camera, &model).unwrap();
        let camera_from_world = camera.world_from_camera.inverse();
        for t in [0, 17, 39] {
            let smpl = h2oca_body::skeleton::smplh_pose_to_smpl(seq.pose(t)).unwrap();
            let world = model.pose(&shaped, &smpl, &seq.trans[t]).unwrap();
            let in_camera = model
                .pose(&shaped, &track.pose[t], &track.trans[t])
                .unwrap();
            for (w, c) in world.vertices.iter().zip(&in_camera.vertices) {
                assert!((camera_from_world.apply(w) - c).norm() < 1e-12);
            }
            for (w, c) in world.joints.iter().zip(&track.joints[t]) {
                assert!((camera_from_world.apply(w) - c).norm() < 1e-12);
            }
            // The object's mesh moves the same way.
            let object_world =
                RigidTransform::from_axis_angle(&seq.object_angles[t], &seq.object_trans[t]);
            for (w, c) in template
                .posed(&object_world)
                .iter()
                .zip(template.posed(&track.object_pose[t]))
            {
                assert!((camera_from_world.apply(w) - c).norm() < 1e-12);
            }
        }
    }
}

fn encodings() -> Vec<Encoding> {
    let mut out = Vec::new();
    for system in [
        CoordinateSystem::Absolute,
        CoordinateSystem::Offsets,
        CoordinateSystem::CrossOffsets,
    ] {
        for rotation in [
            RotationOffsetKind::Componentwise,
            RotationOffsetKind::Geodesic,
        ] {
            out.push(Encoding { system, rotation });
        }
    }
    out
}

#[test]
fn coordinate_systems_convert_both_ways() {
    let (_dir, data) = dataset();
    let seq = data.read_sequence(SEQUENCES[0].0, &mut Vec::new()).unwrap();
    let rig = data.rig(&seq.date, &mut Vec::new()).unwrap();
    let track = view(&seq, &rig.cameras[1], &builtin::model()).unwrap();
    let aa = track.object_axis_angles();
    let tr = track.object_translations();
    for enc in encodings() {
        let f = coords::features(&track, enc);
        assert_eq!(f.len(), track.len());
        let (r, t) = integrate_object(
            enc,
            (aa[0], tr[0]),
            &f.object_rotation,
            &f.object_translation,
            Some(HumanRows {
                pose: &f.pose,
                joints: &f.joints,
            }),
        );
        for i in 0..track.len() {
            assert!(rotation_gap(&r[i], &aa[i]) < 1e-12, "{enc:?} frame {i}");
            assert!((t[i] - tr[i]).norm() < 1e-12, "{enc:?} frame {i}");
        }
    }
    // Cross-offsets are the object's offsets minus the pelvis's (thesis 3.3.3).
    let off = coords::features(
        &track,
        Encoding {
            system: CoordinateSystem::Offsets,
            ..Default::default()
        },
    );
    let cross = coords::features(
        &track,
        Encoding {
            system: CoordinateSystem::CrossOffsets,
            ..Default::default()
        },
    );
    let pelvis = Vec3::new(off.joints[9][0], off.joints[9][1], off.joints[9][2]);
    assert!((cross.object_translation[9] - (off.object_translation[9] - pelvis)).norm() < 1e-15);
}

#[test]
fn tracks_pushed_directly_equal_their_features_pushed() {
    let (_dir, data) = dataset();
    let seq = data.read_sequence(SEQUENCES[0].0, &mut Vec::new()).unwrap();
    let rig = data.rig(&seq.date, &mut Vec::new()).unwrap();
    let tracks = h2oca_data::view::views(&seq, &rig.cameras, &builtin::model()).unwrap();
    for enc in encodings() {
        let (mut direct, mut via) = (
            WindowSet::new(enc.system, WindowSpec::default()),
            WindowSet::new(enc.system, WindowSpec::default()),
        );
        for track in &tracks {
            direct.push_track(track, enc);
            via.push(&coords::features(track, enc));
        }
        assert!(!direct.is_empty());
        assert!(direct == via, "{enc:?}");
    }
}

/// The largest difference between two buffers, relative to the larger's largest magnitude.
fn relative_gap(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = a
        .iter()
        .chain(b)
        .fold(0.0f64, |m, &x| m.max(f64::from(x.abs())));
    let gap = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (&x, &y)| m.max(f64::from((x - y).abs())));
    gap / scale.max(1e-30)
}

#[test]
fn cameras_sharing_world_rows_equal_each_camera_pushed_alone() {
    let (_dir, data) = dataset();
    let seq = data.read_sequence(SEQUENCES[0].0, &mut Vec::new()).unwrap();
    let rig = data.rig(&seq.date, &mut Vec::new()).unwrap();
    let model = builtin::model();
    let motion = h2oca_data::view::WorldMotion::new(&seq, &model).unwrap();
    for enc in encodings() {
        let (mut shared, mut alone) = (
            WindowSet::new(enc.system, WindowSpec::default()),
            WindowSet::new(enc.system, WindowSpec::default()),
        );
        shared.push_cameras(&motion, &rig.cameras, enc);
        for camera in &rig.cameras {
            alone.push_track(&motion.in_camera(camera), enc);
        }
        assert_eq!(
            (shared.len(), shared.tracks(), shared.frames()),
            (alone.len(), alone.tracks(), alone.frames())
        );
        assert_eq!(shared.runs(), alone.runs());
        for (a, b) in [
            (shared.all(), alone.all()),
            (shared.informative_rows(), alone.informative_rows()),
        ] {
            assert_eq!(a.origin, b.origin);
            // The joints and translations moved into the camera in f64 from f32 world rows:
            // equal to f32 rounding.
            for (x, y) in [
                (&a.pose, &b.pose),
                (&a.joints, &b.joints),
                (&a.object_rotation, &b.object_rotation),
                (&a.object_translation, &b.object_translation),
            ] {
                assert!(relative_gap(x, y) < 1e-6, "{enc:?}: {}", relative_gap(x, y));
            }
        }
        // The cameras see different things.
        let w = shared.all();
        let per_camera = w.joints.len() / rig.cameras.len();
        assert!(
            relative_gap(
                &w.joints[..per_camera],
                &w.joints[per_camera..2 * per_camera]
            ) > 0.01
        );
    }
}

#[test]
fn late_copies_add_windows_of_the_same_person_with_a_late_object() {
    let (_dir, data) = dataset();
    let bodies = h2oca_data::Bodies::one(builtin::model());
    let names = &data.sequence_names()[..1];
    let (enc, spec) = (Encoding::default(), WindowSpec::default());
    let load = |copies: Copies| {
        h2oca_data::load::windows(
            &data,
            names,
            &bodies,
            &h2oca_data::calib::Cameras::Only(vec![1]),
            &copies,
            enc,
            spec,
        )
        .unwrap()
        .set
        .all()
    };
    let late = |lags: Vec<usize>| Copies {
        lags,
        ..Copies::default()
    };
    let (plain, late) = (load(Copies::default()), load(late(vec![3])));
    // The sequence's windows, then its copy's: the person the same, the object not.
    assert_eq!(late.len(), 2 * plain.len());
    let (pose, object) = (plain.pose.len(), plain.object_translation.len());
    assert_eq!(late.pose[..pose], plain.pose[..]);
    assert_eq!(late.pose[pose..], plain.pose[..]);
    assert_eq!(
        late.object_translation[..object],
        plain.object_translation[..]
    );
    assert_ne!(
        late.object_translation[object..],
        plain.object_translation[..]
    );
    // Noisy late copies: the late copy's object and gate labels, another person.
    let noisy = |seed: u64| {
        load(Copies {
            lags: vec![3],
            noise: Some((HumanNoise::regressor(), seed)),
        })
    };
    let copy = noisy(7);
    assert_eq!(copy.len(), late.len());
    assert_eq!(copy.pose[..pose], plain.pose[..]);
    assert_ne!(copy.pose[pose..], plain.pose[..]);
    assert_eq!(copy.object_translation, late.object_translation);
    assert_eq!(copy.object_rotation, late.object_rotation);
    assert!(
        late.anchors.iter().any(|&a| a != 0),
        "a sequence that moves"
    );
    assert_eq!(copy.anchors, late.anchors);
    // The seed chooses the noise, and the same seed gives the same windows.
    assert_eq!(noisy(7), copy);
    assert_ne!(noisy(8).pose, copy.pose);
}

#[test]
fn rollout_copies_carry_the_trackers_object_and_the_truths_labels() {
    let (_dir, data) = dataset();
    let bodies = h2oca_data::Bodies::one(builtin::model());
    let names = &data.sequence_names()[..1];
    let (enc, spec) = (Encoding::default(), WindowSpec::default());
    let cameras = h2oca_data::calib::Cameras::Only(vec![1]);
    let plain = h2oca_data::load::windows(
        &data,
        names,
        &bodies,
        &cameras,
        &Copies::default(),
        enc,
        spec,
    )
    .unwrap()
    .set
    .all();
    // A tracker that drifts 5 cm a frame to the side from frame 20 on.
    let drift_from = 20;
    let mut seen = 0;
    let all =
        h2oca_data::load::rollout_windows(&data, names, &bodies, &cameras, enc, spec, |tracks| {
            seen = tracks.len();
            tracks
                .iter()
                .map(|t| {
                    let mut path = t.object_pose.clone();
                    for (k, p) in path.iter_mut().enumerate().skip(drift_from) {
                        p.translation.x += 0.05 * (k + 1 - drift_from) as f64;
                    }
                    path
                })
                .collect()
        })
        .unwrap()
        .set
        .all();
    assert_eq!(seen, 1, "one track: the sequence from its one camera");
    assert_eq!(all.len(), plain.len());
    assert_eq!(all.pose, plain.pose, "the person is the same");
    assert_ne!(all.object_translation, plain.object_translation);
    // The labels are the true object's, not the drifting one's (which no body frame carries).
    assert_eq!(all.anchors, plain.anchors);
}

#[test]
fn windows_cover_every_start_without_rereading() {
    let (_dir, data) = dataset();
    let model = builtin::model();
    let mut tracks = Vec::new();
    for name in data.sequence_names() {
        let seq = data.read_sequence(&name, &mut Vec::new()).unwrap();
        let rig = data.rig(&seq.date, &mut Vec::new()).unwrap();
        for camera in &rig.cameras {
            tracks.push(view(&seq, camera, &model).unwrap());
        }
    }
    let enc = Encoding::default();
    let features: Vec<_> = tracks.iter().map(|t| coords::features(t, enc)).collect();
    let set = WindowSet::build(&features, enc.system, WindowSpec::default());
    let w = set.all();
    assert_eq!(set.len(), w.len());
    // 4 cameras x ((40 - 11) + (30 - 11)) windows, the last start of each included.
    assert_eq!(w.len(), 4 * (29 + 19));
    assert_eq!(w.pose.len(), w.len() * 12 * 72);
    assert_eq!(w.object_rotation.len(), w.len() * 12 * 3);
    let last = w
        .origin
        .iter()
        .filter(|o| o.track == 0)
        .map(|o| o.start)
        .max()
        .unwrap();
    assert_eq!(last, tracks[0].len() - 12);
    // Row 0 of each offset window is zero; row i is the offset into frame start + i.
    let b = 5;
    let o = w.origin[b];
    let rows = &w.object_translation[b * 36..(b + 1) * 36];
    assert_eq!(&rows[..3], &[0.0; 3]);
    let expected = features[o.track].object_translation[o.start + 3];
    for c in 0..3 {
        assert_eq!(rows[9 + c], expected[c] as f32);
    }

    // Normalisation statistics from the training windows only, saved and read back.
    let train: Vec<_> = features
        .iter()
        .zip(&tracks)
        .filter(|(_, t)| data.split_part(&t.sequence) == SplitPart::Train)
        .map(|(f, _)| f.clone())
        .collect();
    let train_set = WindowSet::build(&train, enc.system, WindowSpec::default());
    assert_eq!(train_set.len(), 4 * 29);
    let norm = Normaliser::fit(&train_set);
    let train_windows = train_set.informative_rows();
    assert_eq!(train_windows.object_translation.len(), 4 * 39 * 3);
    let path = _dir.path().join("normalisation.json");
    norm.save(&path).unwrap();
    assert_eq!(Normaliser::load(&path).unwrap(), norm);
    let mut normalised = train_windows.clone();
    norm.apply(&mut normalised);
    let m = h2oca_data::normalise::Moments::of(&normalised.object_translation, 3);
    for c in 0..3 {
        assert!(
            m.mean[c].abs() < 1e-5 && (m.std[c] - 1.0).abs() < 1e-4,
            "{m:?}"
        );
    }
    let mut back = normalised.object_translation.clone();
    let mut rot = normalised.object_rotation.clone();
    norm.invert_object(&mut rot, &mut back);
    for (a, b) in back.iter().zip(&train_windows.object_translation) {
        assert!((a - b).abs() < 1e-6);
    }
    let mut shifted = train_windows.clone();
    Normaliser::original().apply(&mut shifted);
    assert!((shifted.joints[100] - (train_windows.joints[100] - 0.01)).abs() < 1e-7);
    assert_eq!(shifted.pose, train_windows.pose);
}

fn rewrite_object_file(dir: &Path, skip_first: usize, nan_at: Option<usize>) {
    let name = SEQUENCES[0].0;
    let times = frame_names_30fps(3000, 40);
    let mut angles = Vec::new();
    let mut trans = Vec::new();
    for t in 0..40 {
        let (_, _, a, o) = fixtures::frame(t, 0.0);
        angles.push(a);
        trans.push(if nan_at == Some(t) {
            Vec3::new(f64::NAN, 0.0, 0.0)
        } else {
            o
        });
    }
    let path = dir
        .join("behave-30fps-params-v1")
        .join(name)
        .join("object_fit_all.npz");
    write_object_fit_all(
        &path,
        &times[skip_first..],
        &angles[skip_first..],
        &trans[skip_first..],
    )
    .unwrap();
}

#[test]
fn frame_time_mismatch_and_nan_frames_are_dropped_and_reported() {
    let (dir, data) = dataset();
    rewrite_object_file(dir.path(), 5, None);
    let mut problems: Vec<Problem> = Vec::new();
    let seq = data.read_sequence(SEQUENCES[0].0, &mut problems).unwrap();
    assert_eq!(seq.len(), 35);
    assert_eq!(seq.frame_times[0], "t0003.167");
    // Every dropped frame is named, with the file it was in alone.
    let message = &problems[0].message;
    assert!(
        message.starts_with(
            "frame times differ: the 35 frames both files have are kept, the rest dropped (5 only in "
        ) && message.ends_with(
            "smpl_fit_all.npz: t0003.000 to t0003.133)"
        ),
        "{problems:?}"
    );
    // The object pose stays with its own frame (joined by name, not by index).
    assert_eq!(seq.object_trans[0], fixtures::frame(5, 0.0).3);

    rewrite_object_file(dir.path(), 0, Some(20));
    let mut problems = Vec::new();
    let seq = data.read_sequence(SEQUENCES[0].0, &mut problems).unwrap();
    assert_eq!(seq.len(), 39);
    assert_eq!(seq.segments, vec![0..20, 20..39]);
    // The frame is named with the file and the key that hold the NaN.
    let message = &problems[0].message;
    assert!(
        message.starts_with("1 frames hold NaN or infinite values and were dropped (`trans` of ")
            && message.ends_with("object_fit_all.npz: t0003.667)"),
        "{problems:?}"
    );
}

#[test]
fn rotation_matrices_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("config.json");
    std::fs::write(
        &path,
        r#"{"rotation": [1,0,0, 0,2,0, 0,0,1], "translation": [0,0,0]}"#,
    )
    .unwrap();
    let e = read_extrinsic(&path).unwrap_err().to_string();
    assert!(
        e.contains("config.json") && e.contains("rotation") && e.contains("not a rotation"),
        "{e}"
    );
    std::fs::write(&path, r#"{"rotation": [1,0,0], "translation": [0,0,0]}"#).unwrap();
    let e = read_extrinsic(&path).unwrap_err().to_string();
    assert!(
        e.contains("rotation: expected a list of 9 finite numbers"),
        "{e}"
    );
    let r = rotation::exp(&Vec3::new(0.1, 0.2, 0.3));
    let rows: Vec<String> = (0..9).map(|i| r[(i / 3, i % 3)].to_string()).collect();
    std::fs::write(
        &path,
        format!(
            r#"{{"rotation": [{}], "translation": [1,2,3]}}"#,
            rows.join(",")
        ),
    )
    .unwrap();
    let t = read_extrinsic(&path).unwrap();
    assert!((t.rotation - r).abs().max() < 1e-15, "row-major");
}

#[test]
fn sequences_may_sit_one_level_down_and_templates_may_be_obj() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::write_dataset(dir.path()).unwrap();
    let params = dir.path().join("behave-30fps-params-v1");
    std::fs::create_dir_all(params.join("sequences")).unwrap();
    for (name, _, _) in SEQUENCES {
        std::fs::rename(params.join(name), params.join("sequences").join(name)).unwrap();
    }
    let data = Dataset::open(dir.path()).unwrap();
    assert_eq!(data.sequence_names().len(), 2);
    assert_eq!(
        data.read_sequence(SEQUENCES[1].0, &mut Vec::new())
            .unwrap()
            .len(),
        30
    );

    // A full scan as OBJ (a quad and a triangle), vertex order kept.
    let obj = dir.path().join("scan.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\nf 1 2 5\n",
    )
    .unwrap();
    let mesh = h2oca_data::mesh::read_mesh(&obj).unwrap();
    assert_eq!(mesh.vertices.len(), 5);
    assert_eq!(mesh.vertices[4], Vec3::new(0.0, 0.0, 1.0));
    assert_eq!(mesh.faces.len(), 3);
    // Materials are never opened: an `mtllib` naming an endless file is no hang.
    let with_materials = dir.path().join("materials.obj");
    std::fs::write(
        &with_materials,
        "mtllib /dev/zero\nusemtl skin\nv 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let mesh = h2oca_data::mesh::read_mesh(&with_materials).unwrap();
    assert_eq!((mesh.vertices.len(), mesh.faces.len()), (3, 1));
    let bad = dir.path().join("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nf 1 2 3\n").unwrap();
    let e = h2oca_data::mesh::read_mesh(&bad).unwrap_err().to_string();
    assert!(e.contains("bad.obj"), "{e}");
}
