//! Every kind of broken input gives an error that names the file and the field (or a warning
//! where the data can still be used).

use std::path::{Path, PathBuf};

use h2oca_data::fixtures::{self, SEQUENCES};
use h2oca_data::mesh::read_ply;
use h2oca_data::{Dataset, Problem};
use h2oca_io::NpzWriter;

fn fixture() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    fixtures::write_dataset(dir.path()).unwrap();
    let seq = dir
        .path()
        .join("behave-30fps-params-v1")
        .join(SEQUENCES[0].0);
    (dir, seq)
}

/// The error reading the first fixture sequence after `break_it` changed its folder.
fn error_after(break_it: impl FnOnce(&Path)) -> String {
    let (dir, seq) = fixture();
    break_it(&seq);
    let data = Dataset::open(dir.path()).unwrap();
    data.read_sequence(SEQUENCES[0].0, &mut Vec::new())
        .expect_err("broken input must not read")
        .to_string()
}

fn assert_mentions(text: &str, needles: &[&str]) {
    for n in needles {
        assert!(text.contains(n), "expected {n:?} in: {text}");
    }
}

/// Rewrites smpl_fit_all.npz with one key replaced (or removed) and the others kept.
fn replace_smpl_key(seq: &Path, key: &str, replacement: Option<(&[usize], Vec<f64>)>) {
    let path = seq.join("smpl_fit_all.npz");
    let mut npz = h2oca_io::NpzFile::open(&path).unwrap();
    let times = npz.strings("frame_times").unwrap();
    let mut w = NpzWriter::new(false);
    for k in ["poses", "betas", "trans"] {
        let a = npz.f64(k).unwrap();
        if k == key {
            if let Some((shape, data)) = &replacement {
                w.add(k, shape, data);
            }
        } else {
            w.add(k, &a.shape, &a.data);
        }
    }
    w.add_strings("frame_times", &times.shape, &times.data);
    w.write(&path).unwrap();
}

#[test]
fn truncated_and_corrupted_archives() {
    let e = error_after(|seq| {
        let path = seq.join("smpl_fit_all.npz");
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    });
    assert_mentions(&e, &["smpl_fit_all.npz"]);
    let e = error_after(|seq| {
        std::fs::write(seq.join("object_fit_all.npz"), b"PK\x03\x04garbage").unwrap()
    });
    assert_mentions(&e, &["object_fit_all.npz", "not a readable .npz"]);
    let e = error_after(|seq| std::fs::remove_file(seq.join("object_fit_all.npz")).unwrap());
    assert_mentions(&e, &["object_fit_all.npz"]);
}

#[test]
fn missing_keys_wrong_shapes_and_dtypes() {
    let e = error_after(|seq| replace_smpl_key(seq, "trans", None));
    assert_mentions(&e, &["smpl_fit_all.npz", "missing key `trans`"]);
    let e = error_after(|seq| replace_smpl_key(seq, "poses", Some((&[40, 100], vec![0.0; 4000]))));
    assert_mentions(
        &e,
        &[
            "smpl_fit_all.npz",
            "`poses`",
            "(40, 100)",
            "(40, 156 or 72)",
        ],
    );
    let e = error_after(|seq| replace_smpl_key(seq, "trans", Some((&[39, 3], vec![0.0; 117]))));
    assert_mentions(&e, &["`trans`", "(39, 3)", "expected (40, 3)"]);
    let e = error_after(|seq| {
        let path = seq.join("object_fit_all.npz");
        let mut w = NpzWriter::new(false);
        w.add("angles", &[40, 3], &vec![0.0f64; 120]);
        w.add("trans", &[40, 3], &vec![0.0f64; 120]);
        w.add("frame_times", &[40], &vec![0.0f64; 40]);
        w.write(&path).unwrap();
    });
    assert_mentions(
        &e,
        &["object_fit_all.npz", "`frame_times`", "<f8", "unicode"],
    );
    let e = error_after(|seq| {
        let path = seq.join("object_fit_all.npz");
        let mut w = NpzWriter::new(false);
        w.add("angles", &[1, 3], &[0.0f64; 3]);
        w.add("trans", &[1, 3], &[0.0f64; 3]);
        w.add_strings("frame_times", &[1], &["3.000".to_string()]);
        w.write(&path).unwrap();
    });
    assert_mentions(
        &e,
        &[
            "object_fit_all.npz",
            "frame_times",
            "`3.000` is not a frame name",
        ],
    );
}

#[test]
fn malformed_json() {
    let e = error_after(|seq| std::fs::write(seq.join("info.json"), "{\"cat\": ").unwrap());
    assert_mentions(&e, &["info.json", "JSON", "malformed"]);
    let e = error_after(|seq| {
        std::fs::write(
            seq.join("info.json"),
            r#"{"cat": "boxsmall", "gender": "robot"}"#,
        )
        .unwrap()
    });
    assert_mentions(&e, &["info.json", "gender", "`robot`"]);

    let (dir, _) = fixture();
    std::fs::write(dir.path().join("split.json"), r#"{"train": ["a"]}"#).unwrap();
    let e = Dataset::open(dir.path()).unwrap_err().to_string();
    assert_mentions(&e, &["split.json", "expected {\"train\""]);

    let (dir, _) = fixture();
    let calib = dir.path().join("calibs/intrinsics/2/calibration.json");
    std::fs::write(
        &calib,
        r#"{"color": {"fx": 1, "fy": 1, "cx": 1, "cy": 1, "width": 0, "height": 10}}"#,
    )
    .unwrap();
    let data = Dataset::open(dir.path()).unwrap();
    let e = data.rig("Date05", &mut Vec::new()).unwrap_err().to_string();
    assert_mentions(
        &e,
        &["calibration.json", "color.width", "positive whole number"],
    );
}

#[test]
fn unknown_object_and_missing_template() {
    let (dir, seq) = fixture();
    std::fs::write(
        seq.join("info.json"),
        r#"{"cat": "spaceship", "gender": "male"}"#,
    )
    .unwrap();
    let data = Dataset::open(dir.path()).unwrap();
    let report = data.inspect();
    let problem = report
        .problems
        .iter()
        .find(|p| p.sequence.as_deref() == Some(SEQUENCES[0].0))
        .expect("a problem for the sequence");
    assert_mentions(
        &problem.message,
        &["unknown object `spaceship`", "no template folder"],
    );

    let (dir, _) = fixture();
    std::fs::remove_file(dir.path().join("objects/boxsmall/boxsmall_f1000.ply")).unwrap();
    let data = Dataset::open(dir.path()).unwrap();
    let e = data.template("boxsmall").unwrap_err().to_string();
    assert_mentions(
        &e,
        &[
            "objects/boxsmall",
            "no simplified template `boxsmall_fNNNN.ply`",
        ],
    );
}

#[test]
fn missing_calibration_and_split_are_warnings() {
    let (dir, _) = fixture();
    std::fs::remove_dir_all(dir.path().join("calibs")).unwrap();
    std::fs::remove_file(dir.path().join("split.json")).unwrap();
    let data = Dataset::open(dir.path()).unwrap();
    let report = data.inspect();
    let text: Vec<String> = report.problems.iter().map(Problem::to_string).collect();
    assert!(
        text.iter().any(|p| p.contains("split.json: missing")),
        "{text:?}"
    );
    assert!(
        text.iter().any(|p| p.contains("no calibration for Date05")),
        "{text:?}"
    );
    assert!(report.sequences.iter().all(|s| s.cameras == [0]));
}

#[test]
fn not_a_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let e = Dataset::open(dir.path()).unwrap_err().to_string();
    assert_mentions(&e, &["no sequences", "smpl_fit_all.npz"]);
    let e = Dataset::open(dir.path().join("nope"))
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["nope", "no such directory"]);
}

/// The same box in the binary flavours BEHAVE's templates come in.
#[test]
fn ply_flavours_read_alike() {
    let dir = tempfile::tempdir().unwrap();
    let ascii = dir.path().join("ascii.ply");
    std::fs::write(
        &ascii,
        fixtures::box_ply(h2oca_geometry::Vec3::new(1.0, 2.0, 3.0), Default::default()),
    )
    .unwrap();
    let reference = read_ply(&ascii).unwrap();

    for (format, double, list) in [
        ("binary_big_endian", true, "uint"),
        ("binary_little_endian", true, "uint"),
        ("binary_little_endian", false, "int"),
    ] {
        let mut bytes = format!(
            "ply\nformat {format} 1.0\nelement vertex 8\nproperty {t} x\nproperty {t} y\nproperty {t} z\n\
             property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n\
             element face 12\nproperty list uchar {list} vertex_indices\nend_header\n",
            t = if double { "double" } else { "float" }
        )
        .into_bytes();
        let big = format == "binary_big_endian";
        for v in &reference.vertices {
            for c in v.iter() {
                match (double, big) {
                    (true, true) => bytes.extend(c.to_be_bytes()),
                    (true, false) => bytes.extend(c.to_le_bytes()),
                    (false, _) => bytes.extend((*c as f32).to_le_bytes()),
                }
            }
            bytes.extend([1, 2, 3, 255]);
        }
        for f in &reference.faces {
            bytes.push(3);
            for i in f {
                bytes.extend(if big {
                    i.to_be_bytes()
                } else {
                    i.to_le_bytes()
                });
            }
        }
        let path = dir.path().join(format!("{format}-{double}.ply"));
        std::fs::write(&path, bytes).unwrap();
        assert_eq!(
            read_ply(&path).unwrap(),
            reference,
            "{format} {double} {list}"
        );
    }

    let broken = dir.path().join("broken.ply");
    std::fs::write(
        &broken,
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\n2\n",
    )
    .unwrap();
    let e = read_ply(&broken).unwrap_err().to_string();
    assert_mentions(&e, &["broken.ply", "vertex 0 `y`"]);
    let bad_index = dir.path().join("index.ply");
    std::fs::write(
        &bad_index,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
         element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
    )
    .unwrap();
    let e = read_ply(&bad_index).unwrap_err().to_string();
    assert_mentions(&e, &["index.ply", "face", "past the 3 vertices"]);
}

/// Rewrites both files' `frame_times` with `edit` applied to the same names.
fn edit_frame_times(seq: &Path, edit: impl Fn(&mut Vec<String>)) {
    for file in ["smpl_fit_all.npz", "object_fit_all.npz"] {
        let path = seq.join(file);
        let mut npz = h2oca_io::NpzFile::open(&path).unwrap();
        let mut w = NpzWriter::new(false);
        for key in npz.keys().to_vec() {
            if key == "frame_times" {
                let mut times = npz.strings(&key).unwrap();
                edit(&mut times.data);
                w.add_strings(&key, &times.shape, &times.data);
            } else if let Ok(a) = npz.f64(&key) {
                w.add(&key, &a.shape, &a.data);
            }
        }
        w.write(&path).unwrap();
    }
}

#[test]
fn repeated_and_unordered_frame_names_in_both_files() {
    // The two files agree, so nothing needs joining, and still such frames are refused.
    let e = error_after(|seq| edit_frame_times(seq, |t| t[5] = t[4].clone()));
    assert_mentions(&e, &["smpl_fit_all.npz", "frame_times", "appears twice"]);
    let e = error_after(|seq| edit_frame_times(seq, |t| t.swap(3, 9)));
    assert_mentions(
        &e,
        &[
            "smpl_fit_all.npz",
            "frame_times",
            "not in increasing time order",
        ],
    );
    // Seconds that fit u64 but whose milliseconds do not.
    let e =
        error_after(|seq| edit_frame_times(seq, |t| t[0] = "t9999999999999999999.000".to_string()));
    assert_mentions(&e, &["frame_times", "is not a frame name"]);
}
