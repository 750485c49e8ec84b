//! The bad-input matrix: every file a dataset is read from, corrupted in each way a file can
//! be, read through the real command line. Each must fail (or, where the data can still be
//! used, warn) with a message naming the file and the problem, never panic, and leave no
//! output file behind.

use std::path::Path;
use std::process::{Command, Output};

use h2oca_io::{NpzFile, NpzWriter};

fn h2oca(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_h2oca"))
        .args(args)
        .output()
        .expect("run h2oca")
}

/// How a file is spoilt.
enum Corruption {
    Truncated,
    Empty,
    WrongMagic,
    Directory,
    Removed,
    Text(&'static str),
    /// An `.npz` rewritten with one array changed (`None`: dropped).
    Array(&'static str, Option<Array>),
    /// An `.npz` whose array `key` declares `shape` but holds a few bytes.
    HugeShape(&'static str),
}

enum Array {
    F64(Vec<usize>, Vec<f64>),
    Strings(Vec<usize>, Vec<String>),
}

use Corruption::*;

/// What a corruption must give: a failure whose message holds every fragment, or (for data
/// that can still be used) a warning.
enum Expect {
    Fails(&'static [&'static str]),
    Warns(&'static [&'static str]),
}

fn spoil(path: &Path, how: &Corruption) {
    let bytes = if path.is_file() {
        std::fs::read(path).unwrap()
    } else {
        Vec::new()
    };
    match how {
        Truncated => std::fs::write(path, &bytes[..bytes.len() / 2]).unwrap(),
        Empty => std::fs::write(path, b"").unwrap(),
        WrongMagic => {
            let mut b = bytes.clone();
            b[..4].copy_from_slice(b"JUNK");
            std::fs::write(path, b).unwrap();
        }
        Directory => {
            std::fs::remove_file(path).unwrap();
            std::fs::create_dir(path).unwrap();
        }
        Removed => std::fs::remove_file(path).unwrap(),
        Text(t) => std::fs::write(path, t).unwrap(),
        Array(key, replacement) => rewrite(path, key, replacement.as_ref()),
        HugeShape(key) => {
            rewrite(path, key, None);
            // A member `key.npy` whose header declares 10^12 rows of 72 f64.
            let header = "{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000000, 72), }";
            let mut npy = b"\x93NUMPY\x01\x00".to_vec();
            let pad = 64 - (10 + header.len() + 1) % 64;
            let text = format!("{header}{}\n", " ".repeat(pad));
            npy.extend((text.len() as u16).to_le_bytes());
            npy.extend(text.as_bytes());
            npy.extend([0u8; 64]);
            let file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .open(path)
                .unwrap();
            let mut zip = zip::ZipWriter::new_append(file).unwrap();
            zip.start_file(
                format!("{key}.npy"),
                zip::write::SimpleFileOptions::default(),
            )
            .unwrap();
            std::io::Write::write_all(&mut zip, &npy).unwrap();
            zip.finish().unwrap();
        }
    }
}

/// `path` written again with `key` replaced (or left out), every other array as it was.
fn rewrite(path: &Path, key: &str, replacement: Option<&Array>) {
    let mut npz = NpzFile::open(path).unwrap();
    let mut out = NpzWriter::new(false);
    for name in npz.keys().to_vec() {
        if name == key {
            continue;
        }
        if let Ok(a) = npz.strings(&name) {
            out.add_strings(&name, &a.shape, &a.data);
        } else {
            let a = npz.f64(&name).unwrap();
            out.add(&name, &a.shape, &a.data);
        }
    }
    match replacement {
        Some(Array::F64(shape, data)) => out.add(key, shape, data),
        Some(Array::Strings(shape, data)) => out.add_strings(key, shape, data),
        None => {}
    }
    out.write(path).unwrap();
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let target = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &target);
        } else {
            std::fs::copy(&p, &target).unwrap();
        }
    }
}

#[test]
fn every_corrupted_input_is_named_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let clean = dir.path().join("clean");
    let made = h2oca(&[
        "synth",
        "--out",
        clean.to_str().unwrap(),
        "--sequences",
        "3",
        "--frames",
        "40",
    ]);
    assert!(made.status.success());
    let params = clean.join("behave-30fps-params-v1");
    let seq = std::fs::read_dir(&params)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .min()
        .unwrap();
    let date = seq.split('_').next().unwrap().to_string();
    let frames = 40;
    let smpl = format!("behave-30fps-params-v1/{seq}/smpl_fit_all.npz");
    let object = format!("behave-30fps-params-v1/{seq}/object_fit_all.npz");
    let info = format!("behave-30fps-params-v1/{seq}/info.json");
    let config = format!("calibs/{date}/config/0/config.json");
    let nan_poses = {
        let mut p = vec![0.1; frames * 156];
        p[5 * 156 + 3] = f64::NAN;
        p
    };
    let cases: Vec<(&str, Corruption, Expect)> = vec![
        (&smpl, Truncated, Expect::Fails(&["not a readable .npz"])),
        (&smpl, Empty, Expect::Fails(&["not a readable .npz"])),
        (&smpl, WrongMagic, Expect::Fails(&["invalid Zip archive"])),
        (&smpl, Directory, Expect::Fails(&["it is a directory"])),
        (&smpl, Removed, Expect::Fails(&["No such file"])),
        (&smpl, Array("poses", None), Expect::Fails(&["poses"])),
        (
            &smpl,
            Array(
                "poses",
                Some(Array::F64(vec![frames, 70], vec![0.0; frames * 70])),
            ),
            Expect::Fails(&["poses", "(40, 156 or 72)"]),
        ),
        (
            &smpl,
            Array(
                "poses",
                Some(Array::Strings(vec![frames], vec!["x".into(); frames])),
            ),
            Expect::Fails(&["poses", "numeric"]),
        ),
        (
            &smpl,
            HugeShape("poses"),
            Expect::Fails(&["poses", "needs more bytes than the member holds"]),
        ),
        (
            &smpl,
            Array("poses", Some(Array::F64(vec![frames, 156], nan_poses))),
            Expect::Warns(&["NaN or infinite", "dropped"]),
        ),
        (
            &smpl,
            Array(
                "frame_times",
                Some(Array::Strings(vec![frames], vec!["soon".into(); frames])),
            ),
            Expect::Fails(&["frame_times", "`soon` is not a frame name"]),
        ),
        (&object, Truncated, Expect::Fails(&["not a readable .npz"])),
        (&object, Array("angles", None), Expect::Fails(&["angles"])),
        (
            &object,
            Array(
                "trans",
                Some(Array::F64(vec![frames, 2], vec![0.0; frames * 2])),
            ),
            Expect::Fails(&["trans", "(40, 3)"]),
        ),
        (
            &info,
            Text("{\"obj_name\": "),
            Expect::Fails(&["info.json"]),
        ),
        (
            &config,
            Text("{\"rotation\": [1, 0, 0]}"),
            Expect::Fails(&["config.json"]),
        ),
        (&config, Text("not json"), Expect::Fails(&["config.json"])),
        (&config, Directory, Expect::Fails(&["config.json"])),
        (
            "split.json",
            Text("{\"train\": 3}"),
            Expect::Fails(&["split.json"]),
        ),
    ];
    for (k, (file, how, expect)) in cases.iter().enumerate() {
        let data = dir.path().join(format!("case{k}"));
        copy_dir(&clean, &data);
        let path = data.join(file);
        spoil(&path, how);
        let out = dir.path().join(format!("out{k}"));
        let o = h2oca(&[
            "stats",
            "--split",
            "all",
            "--data",
            data.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        let label = format!("case {k} ({file})");
        assert!(!stderr.contains("panicked"), "{label}: {stderr}");
        let name = Path::new(file).file_name().unwrap().to_str().unwrap();
        match expect {
            Expect::Fails(fragments) => {
                assert!(!o.status.success(), "{label}: succeeded\n{stderr}");
                assert!(
                    stderr.contains(name),
                    "{label}: the file is not named: {stderr}"
                );
                for f in *fragments {
                    assert!(stderr.contains(f), "{label}: no `{f}` in: {stderr}");
                }
                // The output folder may have been made (to check it can be written to) but
                // holds nothing.
                let written: Vec<_> = std::fs::read_dir(&out)
                    .map(|d| d.map(|e| e.unwrap().path()).collect())
                    .unwrap_or_default();
                assert!(written.is_empty(), "{label}: wrote {written:?}");
            }
            Expect::Warns(fragments) => {
                assert!(o.status.success(), "{label}: {stderr}");
                for f in *fragments {
                    assert!(stderr.contains(f), "{label}: no `{f}` in: {stderr}");
                }
            }
        }
        std::fs::remove_dir_all(&data).unwrap();
    }
}
