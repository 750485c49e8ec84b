//! `h2oca train`, `infer` and `bench` as a user runs them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use h2oca_io::{NpzFile, NpzWriter};
use safetensors::SafeTensors;

fn h2oca(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_h2oca"))
        .args(args)
        .output()
        .expect("run h2oca")
}

fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn failure(o: Output) -> String {
    assert!(!o.status.success(), "succeeded unexpectedly");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A tiny network, for runs that take seconds.
const TINY: &str = r#"
[train]
batch_size = 32
learning_rate = 1e-3
[train.model]
d_model = 16
heads = 2
feed_forward = 32
"#;

/// A small built-in dataset in `dir/data` and the path `dir/tiny.toml` for a configuration.
fn tiny_setup(dir: &Path) -> (PathBuf, PathBuf) {
    let data = dir.join("data");
    ok(h2oca(&[
        "synth",
        "--out",
        s(&data),
        "--sequences",
        "9",
        "--frames",
        "60",
    ]));
    (data, dir.join("tiny.toml"))
}

/// `h2oca train` of one epoch with the configuration at `config`, into `run`.
fn train_one_epoch(data: &Path, config: &Path, run: &Path) {
    ok(h2oca(&[
        "train",
        "--data",
        s(data),
        "--out",
        s(run),
        "--config",
        s(config),
        "--epochs",
        "1",
    ]));
}

/// history.csv without its timing column.
fn losses(run: &Path) -> Vec<String> {
    std::fs::read_to_string(run.join("history.csv"))
        .unwrap()
        .lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string())
        .collect()
}

#[test]
fn a_run_resumed_or_repeated_from_its_config_ends_with_the_same_model() {
    let dir = tempfile::tempdir().unwrap();
    let (data, config) = tiny_setup(dir.path());
    std::fs::write(&config, TINY).unwrap();
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    let train = |out: &Path, extra: &[&str]| {
        let mut args = vec!["train", "--data", s(&data), "--out", s(out)];
        args.extend_from_slice(extra);
        h2oca(&args)
    };
    let common = ["--config", s(&config), "--cameras", "0,2", "--seed", "4"];
    ok(train(&a, &[&common[..], &["--epochs", "2"]].concat()));
    ok(train(&b, &[&common[..], &["--epochs", "1"]].concat()));
    let resumed = ok(train(&b, &["--resume", "--epochs", "2"]));
    assert!(String::from_utf8_lossy(&resumed.stderr).contains("resuming"));
    ok(train(&c, &["--config", s(&a.join("config.toml"))]));

    for name in [
        "config.toml",
        "normaliser.json",
        "model.safetensors",
        "history.csv",
    ] {
        assert!(a.join(name).is_file(), "{name}");
    }
    let history = losses(&a);
    assert_eq!(history[0], "epoch,train_loss,validation_loss,lr");
    assert_eq!(history.len(), 3);
    assert!(history[1].starts_with("1,") && history[2].starts_with("2,"));
    assert_eq!(losses(&b), history, "resumed history");
    assert_eq!(losses(&c), history, "repeated history");
    let model = std::fs::read(a.join("model.safetensors")).unwrap();
    for run in [&b, &c] {
        let other = std::fs::read(run.join("model.safetensors")).unwrap();
        assert!(
            other == model,
            "{} differs from the uninterrupted run",
            run.display()
        );
    }
    assert!(a.join("checkpoints/epoch-0002/state.json").is_file());

    // A run folder is never overwritten, and a resumed run keeps its settings.
    let err = failure(train(&a, &["--epochs", "3"]));
    assert!(
        err.contains("already holds a run") && err.contains("--resume"),
        "{err}"
    );
    let err = failure(train(&a, &["--resume", "--seed", "9"]));
    assert!(err.contains("settings come from"), "{err}");
    // A late copy is at least a frame late.
    let zero_lag = dir.path().join("zero-lag.toml");
    std::fs::write(&zero_lag, "[train]\nlagged_copies = [3, 0]\n").unwrap();
    let d = dir.path().join("d");
    let err = failure(train(&d, &["--config", s(&zero_lag)]));
    assert!(
        err.contains("lagged_copies = [3, 0]") && err.contains("at least 1"),
        "{err}"
    );
    assert!(!d.join("model.safetensors").exists());
    let err = failure(h2oca(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&dir.path().join("d")),
        "--config",
        s(&data.join("split.json")),
    ]));
    assert!(
        err.contains("split.json") && err.contains("not a run configuration"),
        "{err}"
    );

    // track: every frame, the first 8 given, in BEHAVE's object layout.
    let seq = std::fs::read_dir(data.join("behave-30fps-params-v1"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .find(|n| n.starts_with("Date03"))
        .unwrap();
    let traj = dir.path().join("traj.npz");
    let track = |mode: &str, camera: &str| {
        h2oca(&[
            "track",
            "--data",
            s(&data),
            "--model",
            s(&a),
            "--sequence",
            &seq,
            "--camera",
            camera,
            "--mode",
            mode,
            "--out",
            s(&traj),
        ])
    };
    for mode in ["next-1", "next-4", "recursive"] {
        let out = String::from_utf8(ok(track(mode, "2")).stdout).unwrap();
        assert!(
            out.contains("tracked 60 frames in ") && out.contains(" frames/s)"),
            "{out}"
        );
        let mut npz = NpzFile::open(&traj).unwrap();
        let angles = npz.f64("angles").unwrap();
        let predicted = npz.f64("predicted").unwrap();
        assert_eq!(angles.shape, vec![60, 3]);
        assert_eq!(npz.strings("frame_times").unwrap().data.len(), 60);
        assert_eq!(
            predicted.data.iter().filter(|&&p| p == 0.0).count(),
            8,
            "{mode}"
        );
        assert!(predicted.data[..8].iter().all(|&p| p == 0.0));
    }
    let err = failure(track("next-1", "7"));
    assert!(
        err.contains("camera 7") && err.contains("cameras: 0, 1, 2, 3"),
        "{err}"
    );
    let err = failure(track("sideways", "1"));
    assert!(err.contains("next-N"), "{err}");

    // eval: every video of the test split, each method and mode, tabulated.
    let eval_dir = dir.path().join("eval");
    let printed = ok(h2oca(&[
        "eval",
        "--data",
        s(&data),
        "--model",
        s(&a),
        "--modes",
        "next-1,recursive",
        "--baselines",
        "hold,constant-velocity,nearest-neighbour",
        "--cameras",
        "0,1",
        "--out",
        s(&eval_dir),
    ]));
    let printed = String::from_utf8(printed.stdout).unwrap();
    let speeds = printed.split_once("tracking speed").map(|(_, rest)| rest);
    let speeds: Vec<&str> = speeds.unwrap_or_default().lines().skip(1).collect();
    assert_eq!(speeds.len(), 2, "{printed}");
    for (line, mode) in speeds.iter().zip(["next-1", "recursive"]) {
        assert!(
            line.contains(mode) && line.ends_with(" frames/s)"),
            "{line}"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(eval_dir.join("summary.json")).unwrap())
            .unwrap();
    // Animations of the network's best, median and worst video, each file there.
    let renders: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(eval_dir.join("renders/renders.json")).unwrap(),
    )
    .unwrap();
    let renders = renders.as_array().unwrap();
    assert_eq!(renders.len(), 3);
    for (r, which) in renders.iter().zip(["best", "median", "worst"]) {
        assert_eq!(r["which"], which);
        assert_eq!(r["mode"], "recursive");
        let gif = std::fs::read(eval_dir.join(r["file"].as_str().unwrap())).unwrap();
        assert_eq!(&gif[..6], b"GIF89a");
    }
    let aucs: Vec<f64> = renders
        .iter()
        .map(|r| r["add_auc"].as_f64().unwrap())
        .collect();
    assert!(aucs[0] >= aucs[1] && aucs[1] >= aucs[2], "{aucs:?}");
    for method in ["h2oca", "hold", "constant-velocity", "nearest-neighbour"] {
        for mode in ["next-1", "recursive"] {
            let m = &summary["methods"][method][mode];
            let auc = m["add_auc"]
                .as_f64()
                .unwrap_or_else(|| panic!("{method} {mode}: {summary}"));
            assert!((0.0..=100.0).contains(&auc), "{method} {mode}: {m}");
        }
    }
    let videos = 4; // two test sequences (Sub03's and Sub06's), two cameras
    let csv = std::fs::read_to_string(eval_dir.join("per_video.csv")).unwrap();
    // Four methods, two modes, and the clean and regressor-like human inputs.
    assert_eq!(csv.lines().count(), 1 + videos * 4 * 2 * 2);
    assert!(csv.starts_with("video,method,mode,input,"), "{csv}");
    let regressor = &summary["other_inputs"]["regressor"]["methods"]["h2oca"]["next-1"];
    assert!(regressor["add_auc"].as_f64().is_some(), "{summary}");
    // Two recordings: an interval around the mean.
    let mean = summary["methods"]["h2oca"]["next-1"]["add_auc"]
        .as_f64()
        .unwrap();
    let interval = &summary["methods"]["h2oca"]["next-1"]["add_auc_ci95"];
    let (lo, hi) = (interval[0].as_f64().unwrap(), interval[1].as_f64().unwrap());
    assert!(lo <= mean && mean <= hi, "{interval} around {mean}");
    for png in [
        "add_recall_next-1.png",
        "add_over_time_recursive.png",
        "per_video.md",
    ] {
        assert!(eval_dir.join(png).is_file(), "{png}");
    }
    let err = failure(h2oca(&[
        "eval",
        "--data",
        s(&data),
        "--model",
        s(&a),
        "--baselines",
        "teleport",
        "--out",
        s(&eval_dir),
    ]));
    assert!(
        err.contains("unknown baseline `teleport`") && err.contains("nearest-neighbour"),
        "{err}"
    );

    // The nearest neighbour never searches the videos it tracks.
    let err = failure(h2oca(&[
        "eval",
        "--data",
        s(&data),
        "--model",
        s(&a),
        "--split",
        "all",
        "--baselines",
        "nearest-neighbour",
        "--out",
        s(&eval_dir),
    ]));
    assert!(err.contains("--train-data"), "{err}");

    // infer reads a run folder.
    let input = dir.path().join("in.npz");
    let mut w = NpzWriter::new(false);
    w.add("smpl_pose", &[2, 12, 72], &vec![0.01f32; 2 * 12 * 72]);
    w.add("smpl_joints", &[2, 12, 72], &vec![0.0f32; 2 * 12 * 72]);
    w.add("obj_pose", &[2, 12, 3], &vec![0.0f32; 72]);
    w.add("obj_trans", &[2, 12, 3], &vec![0.001f32; 72]);
    w.write(&input).unwrap();
    let out = dir.path().join("out.npz");
    ok(h2oca(&[
        "infer",
        "--model",
        s(&a),
        "--windows",
        s(&input),
        "--out",
        s(&out),
    ]));
    let mut result = NpzFile::open(&out).unwrap();
    let rot = result.f64("obj_pose").unwrap();
    assert_eq!(rot.shape, vec![2, 12, 3]);
    // Two identical windows, two identical predictions.
    assert_eq!(rot.data[..36], rot.data[36..]);
    // A checkpoint folder is a model too.
    let checkpoint = a.join("checkpoints/epoch-0002");
    ok(h2oca(&[
        "infer",
        "--model",
        s(&checkpoint),
        "--windows",
        s(&input),
        "--out",
        s(&out),
    ]));
    assert_eq!(
        NpzFile::open(&out).unwrap().f64("obj_trans").unwrap().shape,
        vec![2, 12, 3]
    );
}

#[test]
fn rollout_epochs_are_kept_and_resume_to_the_same_weights() {
    let dir = tempfile::tempdir().unwrap();
    let (data, config) = tiny_setup(dir.path());
    std::fs::write(
        &config,
        TINY.replace("[train]", "[train]\nrollouts_from_epoch = 1"),
    )
    .unwrap();
    let plain = dir.path().join("plain.toml");
    std::fs::write(&plain, TINY).unwrap();
    let run = |out: &str, config: &Path, epochs: &str| {
        let out = dir.path().join(out);
        let args = ["train", "--data", s(&data), "--out", s(&out)];
        let o = ok(h2oca(
            &[&args[..], &["--config", s(config), "--epochs", epochs]].concat(),
        ));
        let said = [o.stdout, o.stderr].concat();
        (out, String::from_utf8_lossy(&said).to_string())
    };
    let (rolled, said) = run("rolled", &config, "2");
    assert!(
        said.contains("best epoch 2"),
        "an epoch on rollouts is kept: {said}"
    );
    let (without, _) = run("without", &plain, "2");
    let (h, w) = (losses(&rolled), losses(&without));
    assert_eq!(h[1], w[1], "the first epoch trains without rollouts");
    assert_ne!(h[2], w[2], "the second trains on the rollouts too");
    // Resumed after the first epoch, the rollouts are made again from the same network.
    let (resumed, _) = run("resumed", &config, "1");
    ok(h2oca(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&resumed),
        "--resume",
        "--epochs",
        "2",
    ]));
    assert_eq!(losses(&resumed), h);
    assert!(
        std::fs::read(resumed.join("model.safetensors")).unwrap()
            == std::fs::read(rolled.join("model.safetensors")).unwrap(),
        "a resumed run ends with the uninterrupted run's weights"
    );
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../h2oca-model/tests/fixtures")
        .join(name)
}

#[test]
fn an_ensemble_tracks_with_the_member_that_tracked_its_validation_split_best() {
    let dir = tempfile::tempdir().unwrap();
    let (data, config) = tiny_setup(dir.path());
    std::fs::write(
        &config,
        format!("ensemble = 2\nmembers = \"best-on-validation\"\n{TINY}"),
    )
    .unwrap();
    let run = dir.path().join("run");
    train_one_epoch(&data, &config, &run);
    let read_selection = || {
        let text = std::fs::read_to_string(run.join("selection.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()
    };
    let selection = read_selection();
    let members = selection["members"].as_array().unwrap();
    assert_eq!(members.len(), 2, "{selection}");
    let mean = |m: &serde_json::Value| {
        let score = |key: &str| m[key].as_f64().unwrap();
        let (clean, regressor) = (score("add_auc_clean"), score("add_auc_regressor"));
        assert!((0.0..=100.0).contains(&clean) && (0.0..=100.0).contains(&regressor));
        clean + regressor
    };
    let best = if mean(&members[1]) > mean(&members[0]) {
        1
    } else {
        0
    };
    assert_eq!(selection["chosen"].as_u64(), Some(best), "{selection}");

    // The run tracks exactly as its chosen network alone does.
    let seq = std::fs::read_dir(data.join("behave-30fps-params-v1"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .find(|n| n.starts_with("Date03"))
        .unwrap();
    let track = |model: &Path, out: &Path| {
        h2oca(&[
            "track",
            "--data",
            s(&data),
            "--model",
            s(model),
            "--sequence",
            &seq,
            "--camera",
            "0",
            "--mode",
            "recursive",
            "--out",
            s(out),
        ])
    };
    let chosen = if best == 0 {
        run.join("model.safetensors")
    } else {
        run.join("members/1/model.safetensors")
    };
    let (by_run, by_member) = (dir.path().join("run.npz"), dir.path().join("member.npz"));
    ok(track(&run, &by_run));
    ok(track(&chosen, &by_member));
    let poses = |path: &Path| {
        let mut npz = NpzFile::open(path).unwrap();
        (
            npz.f64("angles").unwrap().data,
            npz.f64("trans").unwrap().data,
        )
    };
    assert_eq!(poses(&by_run), poses(&by_member));

    // Without its choice the run is refused, with the way to make it; resuming makes it again.
    std::fs::remove_file(run.join("selection.json")).unwrap();
    let err = failure(track(&run, &by_run));
    assert!(
        err.contains("selection.json") && err.contains("h2oca train --resume"),
        "{err}"
    );
    ok(h2oca(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&run),
        "--resume",
    ]));
    assert_eq!(read_selection(), selection);
}

#[test]
fn infer_on_a_pytorch_state_dict_gives_pytorchs_outputs() {
    let bytes = std::fs::read(fixture("combined_trans_small_io.safetensors")).unwrap();
    let io = SafeTensors::deserialize(&bytes).unwrap();
    let values = |key: &str| -> (Vec<f32>, Vec<usize>) {
        let v = io.tensor(key).unwrap();
        let data = v
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        (data, v.shape().to_vec())
    };
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.npz");
    let mut w = NpzWriter::new(true);
    for key in ["smpl_pose", "smpl_joints", "obj_pose", "obj_trans"] {
        let (data, shape) = values(key);
        w.add(key, &shape, &data);
    }
    w.write(&input).unwrap();
    let out = dir.path().join("out.npz");
    let model = fixture("combined_trans_small.safetensors");
    ok(h2oca(&[
        "infer",
        "--model",
        s(&model),
        "--windows",
        s(&input),
        "--out",
        s(&out),
    ]));
    let mut result = NpzFile::open(&out).unwrap();
    for (ours, theirs) in [("obj_pose", "out_obj_pose"), ("obj_trans", "out_obj_trans")] {
        let got = result.f64(ours).unwrap();
        let (want, shape) = values(theirs);
        assert_eq!(got.shape, shape);
        // The masked frames 8..12 of each window (the visible frames' rows are zero).
        let rows = got.data.chunks_exact(36).zip(want.chunks_exact(36));
        let (mut scale, mut err) = (0.0f64, 0.0f64);
        for (got, want) in rows {
            assert!(got[..24].iter().all(|&x| x == 0.0), "{ours}: visible rows");
            for (&a, &b) in got[24..].iter().zip(&want[24..]) {
                scale = scale.max(f64::from(b).abs());
                err = err.max((a - f64::from(b)).abs());
            }
        }
        assert!(err / scale < 1e-5, "{ours}: {:e}", err / scale);
    }

    // A tensor of the wrong shape is named with its shape and the one expected.
    let mut w = NpzWriter::new(false);
    w.add("smpl_pose", &[3, 12, 72], &vec![0.0f32; 3 * 12 * 72]);
    w.add("smpl_joints", &[3, 12, 70], &vec![0.0f32; 3 * 12 * 70]);
    w.write(&input).unwrap();
    let err = failure(h2oca(&[
        "infer",
        "--model",
        s(&model),
        "--windows",
        s(&input),
        "--out",
        s(&out),
    ]));
    assert!(
        err.contains("`smpl_joints` has shape (3, 12, 70), expected (3, 12, 72)"),
        "{err}"
    );
    let err = failure(h2oca(&[
        "infer",
        "--model",
        s(&input),
        "--windows",
        s(&input),
        "--out",
        s(&out),
    ]));
    assert!(err.contains("not a safetensors file"), "{err}");
}

#[test]
fn bench_reports_every_figure_as_json() {
    let o = ok(h2oca(&[
        "bench",
        "--json",
        "--steps",
        "1",
        "--inferences",
        "3",
        "--warm-up",
        "0",
        "--threads",
        "1",
    ]));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The original's 3,712,262 and the anchor inputs' embedding and the heads of the gate and
    // the body gate.
    assert_eq!(v["params"], 3_712_262 + (9 + 1) * 128 + 2 * (128 + 1) * 6);
    assert_eq!(v["threads"], 1);
    assert!(v["backend"].as_str().unwrap().starts_with("flex"));
    for key in [
        "train_b64_ms",
        "train_b256_ms",
        "infer_b1_ms",
        "infer_b1_p99_ms",
        "infer_b256_ms",
        "matmul_peak_gflops",
        "train_b64_gflops",
        "train_b256_gflops",
        "infer_b256_gflops",
    ] {
        let ms = v[key].as_f64().unwrap_or(-1.0);
        assert!(ms > 0.0, "{key}: {}", v[key]);
    }
    assert!(v["infer_b1_p99_ms"].as_f64() >= v["infer_b1_ms"].as_f64());
    // The nominal work of a training window, 3 x 89.1 MFLOP, at the step's time.
    let rate = 64.0 * 3.0 * 89_149_440.0 / (v["train_b64_ms"].as_f64().unwrap() * 1e6);
    let reported = v["train_b64_gflops"].as_f64().unwrap();
    assert!(
        (reported - rate).abs() < 1e-9 * rate,
        "{reported} vs {rate}"
    );
}

#[test]
fn ablate_trains_every_setup_and_tabulates_each_mode() {
    let dir = tempfile::tempdir().unwrap();
    let (data, config) = tiny_setup(dir.path());
    std::fs::write(&config, TINY.replace("[train]", "[train]\nepochs = 1")).unwrap();
    let out = dir.path().join("ablation");
    ok(h2oca(&[
        "ablate",
        "--data",
        s(&data),
        "--out",
        s(&out),
        "--config",
        s(&config),
        "--cameras",
        "1",
    ]));
    let csv = std::fs::read_to_string(out.join("ablation.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "setup,next_n,input,add_auc,adds_auc,cd_cm,trans_err_cm,rot_err_deg,add_1s_cm,add_3s_cm,add_10s_cm"
    );
    // Twenty-five setups by three modes by two human inputs, each with five finite metrics.
    assert_eq!(lines.len(), 1 + 25 * 3 * 2, "{csv}");
    for (line, (setup, n, input)) in lines[1..].iter().zip(
        [
            "H2O-CA w/ next-frame loss",
            "H2O-CA (next-4 loss)",
            "H2O-CA chain",
            "H2O-Encoder",
            "+ anchor inputs",
            "+ gate",
            "+ anchor inputs + gate",
            "+ late copies",
            "+ late copies + hindsight",
            "+ body anchors only",
            "+ ensemble of 3",
            "+ smoothed carry",
            "+ best of 3 on validation",
            "+ one hand over both",
            "+ nearer hand when uneven",
            "+ gate over its windows",
            "+ grasp before the confirmation",
            "+ grasp since the rest",
            "+ put down when sure",
            "+ noisy late copies",
            "+ body gate",
            "+ networks voting",
            "+ carry smoothed over 2 frames",
            "+ released below gate motion 0.7",
            "+ grasp by both hands 5 frames back (default)",
        ]
        .iter()
        .flat_map(|s| ["1", "4", "recursive"].map(|n| (*s, n)))
        .flat_map(|(s, n)| ["clean", "regressor"].map(|i| (s, n, i))),
    ) {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(
            (fields[0], fields[1], fields[2]),
            (setup, n, input),
            "{line}"
        );
        let add: f64 = fields[3].parse().unwrap();
        assert!((0.0..=100.0).contains(&add), "{line}");
        assert!(
            fields[3..8]
                .iter()
                .all(|v| v.parse::<f64>().unwrap().is_finite())
        );
        // The drift: finite where the videos are long enough (these are 2 s).
        let drift: Vec<f64> = fields[8..].iter().map(|v| v.parse().unwrap()).collect();
        assert!(drift[0].is_finite() && drift[2].is_nan(), "{line}");
    }
    // Each setup was trained as its variant, on the camera asked for.
    let config_of = |run: &str| {
        std::fs::read_to_string(out.join("runs").join(run).join("config.toml")).unwrap()
    };
    let chain = config_of("chain");
    assert!(chain.contains("strategy = \"chain\""), "{chain}");
    let encoder = config_of("encoder-only");
    assert!(
        encoder.contains("architecture = \"encoder-only\""),
        "{encoder}"
    );
    let next = config_of("next-frame-loss");
    assert!(
        next.contains("frames = \"next-frame\"") && next.contains("cameras = [1]"),
        "{next}"
    );
    // The thesis's setups are its network; the ingredients' are each on or off.
    let thesis = config_of("next-4-loss");
    assert!(
        thesis.contains("anchor_inputs = false")
            && thesis.contains("gate = false")
            && thesis.contains("lagged_copies = []"),
        "{thesis}"
    );
    let gated = config_of("anchor-inputs-gate");
    assert!(
        gated.contains("anchor_inputs = true")
            && gated.contains("gate = true")
            && gated.contains("lagged_copies = []")
            && gated.contains("hindsight = false"),
        "{gated}"
    );
    let lagged = config_of("anchor-inputs-gate-lagged");
    assert!(
        lagged.contains("lagged_copies = [3]") && lagged.contains("hindsight = false"),
        "{lagged}"
    );
    let default = config_of("anchor-inputs-gate-lagged-hindsight");
    assert!(
        default.contains("lagged_copies = [3]")
            && default.contains("hindsight = true")
            && default.contains("free_motion = true"),
        "{default}"
    );
    let bodies = config_of("anchor-inputs-gate-lagged-hindsight-bodies");
    assert!(
        bodies.contains("free_motion = false")
            && bodies.contains("ensemble = 1")
            && bodies.contains("carry_smoothing = 0"),
        "{bodies}"
    );
    // The ensemble's members: the same settings, each its own seed.
    let ensemble = out.join("runs/anchor-inputs-gate-lagged-hindsight-bodies-ensemble");
    let first = std::fs::read_to_string(ensemble.join("config.toml")).unwrap();
    assert!(
        first.contains("ensemble = 3") && first.contains("carry_smoothing = 0"),
        "{first}"
    );
    for k in [1, 2] {
        let member =
            std::fs::read_to_string(ensemble.join(format!("members/{k}/config.toml"))).unwrap();
        assert_eq!(
            member,
            first
                .replace("ensemble = 3", "ensemble = 1")
                .replace("seed = 0", &format!("seed = {k}")),
        );
        assert!(
            ensemble
                .join(format!("members/{k}/model.safetensors"))
                .is_file()
        );
    }
    let smoothed = config_of("anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed");
    assert!(
        smoothed.contains("ensemble = 3")
            && smoothed.contains("members = \"vote\"")
            && smoothed.contains("carry_smoothing = 1"),
        "{smoothed}"
    );
    let best = out.join("runs/anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best");
    let config = std::fs::read_to_string(best.join("config.toml")).unwrap();
    assert!(
        config.contains("members = \"best-on-validation\"")
            && config.contains("carry_smoothing = 1")
            && config.contains("one_hand_share = 1.0")
            && config.contains("uneven_hands = false")
            && config.contains("gate_horizon_weight = 0.0")
            && config.contains("grasp_lag = 0")
            && config.contains("grasp_since_rest = false")
            && config.contains("put_down = 0.85"),
        "{config}"
    );
    assert!(best.join("selection.json").is_file());
    let one_hand =
        config_of("anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand");
    assert_eq!(
        one_hand,
        config.replace("one_hand_share = 1.0", "one_hand_share = 0.5"),
        "the row differs from the row before in the one-hand share alone"
    );
    let uneven = config_of(
        "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven",
    );
    assert_eq!(
        uneven,
        one_hand.replace("uneven_hands = false", "uneven_hands = true"),
        "the row differs from the row before in the uneven hands alone"
    );
    let windows = config_of(
        "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows",
    );
    assert_eq!(
        windows,
        uneven.replace("gate_horizon_weight = 0.0", "gate_horizon_weight = 0.25"),
        "the row differs from the row before in the gate's horizon alone"
    );
    let grasp = config_of(
        "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp",
    );
    assert_eq!(
        grasp,
        windows.replace("grasp_lag = 0", "grasp_lag = 4"),
        "the row differs from the row before in the grasp's lag alone"
    );
    let since_rest = config_of(
        "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest",
    );
    assert_eq!(
        since_rest,
        grasp.replace("grasp_since_rest = false", "grasp_since_rest = true"),
        "the row differs from the row before in the grasp's look-back alone"
    );
    let put_down = config_of(
        "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down",
    );
    assert_eq!(
        put_down,
        since_rest.replace("put_down = 0.85", "put_down = 0.95"),
        "the row differs from the row before in the put-down alone"
    );
    let body_gate = config_of(
        "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down-noisy-body-gate",
    );
    let voting = config_of(
        "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down-noisy-body-gate-vote",
    );
    assert!(body_gate.contains("body_gate = true"), "{body_gate}");
    assert_eq!(
        voting,
        body_gate.replace("members = \"best-on-validation\"", "members = \"vote\""),
        "the row differs from the row before in its networks voting alone"
    );
    let smoothed_more = config_of(
        "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down-noisy-body-gate-vote-smoothed-2",
    );
    assert_eq!(
        smoothed_more,
        voting.replace("carry_smoothing = 1", "carry_smoothing = 2"),
        "the row differs from the row before in its carry's smoothing alone"
    );
    let release_dip = config_of(
        "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down-noisy-body-gate-vote-smoothed-2-release-dip",
    );
    assert_eq!(
        release_dip,
        smoothed_more.replace("release_dip = 0.3", "release_dip = 0.7"),
        "the row differs from the row before in its release dip alone"
    );
    let grasp_lag = config_of(
        "anchor-inputs-gate-lagged-hindsight-bodies-ensemble-smoothed-best-one-hand-uneven-windows-grasp-since-rest-put-down-noisy-body-gate-vote-smoothed-2-release-dip-grasp-lag-5",
    );
    assert_eq!(
        grasp_lag,
        release_dip.replace("grasp_lag = 4", "grasp_lag = 5"),
        "the default differs from the row before in its grasp's lag alone"
    );
    let md = std::fs::read_to_string(out.join("ablation.md")).unwrap();
    assert!(md.contains("| H2O-CA chain | 4 |"), "{md}");
}

#[test]
fn serve_answers_a_bounded_load_and_stops_on_sigterm() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;

    let err = failure(h2oca(&["bench-serve", "--url", "ws://10.1.2.3:8765"]));
    assert!(err.contains("loads only a server on this machine"), "{err}");

    let dir = tempfile::tempdir().unwrap();
    let (data, config) = tiny_setup(dir.path());
    std::fs::write(&config, TINY).unwrap();
    let run = dir.path().join("run");
    train_one_epoch(&data, &config, &run);
    let err = failure(h2oca(&[
        "serve",
        "--model",
        s(&run),
        "--listen",
        "127.0.0.1:99999",
    ]));
    assert!(err.contains("--listen 127.0.0.1:99999"), "{err}");

    let mut server = Command::new(env!("CARGO_BIN_EXE_h2oca"))
        .args(["serve", "--model", s(&run), "--listen", "127.0.0.1:0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(server.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let url = line
        .trim()
        .strip_prefix("listening on ")
        .unwrap()
        .to_string();
    assert!(url.starts_with("ws://127.0.0.1:"), "{line}");
    let load = ok(h2oca(&[
        "bench-serve",
        "--url",
        &url,
        "--streams",
        "3",
        "--fps",
        "30",
        "--seconds",
        "1",
        "--json",
    ]));
    let report: serde_json::Value = serde_json::from_slice(&load.stdout).unwrap();
    assert_eq!(report["errors"], 0, "{report}");
    let answered = report["frames_answered"].as_u64().unwrap();
    assert!((80..=95).contains(&answered), "{report}");
    assert_eq!(report["frames_sent"], answered);
    assert!(report["latency_ms"]["p99"].as_f64().unwrap() > 0.0);

    let killed = Command::new("kill")
        .args(["-TERM", &server.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = server.wait_with_output().unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{log}");
    assert_eq!(log.matches("closed by the client").count(), 3, "{log}");
    assert!(log.contains("stopped: 3 sessions, 0 refused"), "{log}");
}

#[test]
fn a_run_killed_mid_epoch_resumes_to_the_uninterrupted_weights() {
    let dir = tempfile::tempdir().unwrap();
    let (data, config) = tiny_setup(dir.path());
    std::fs::write(&config, TINY).unwrap();
    let (whole, killed) = (dir.path().join("whole"), dir.path().join("killed"));
    let args = |out: &Path| {
        vec![
            "train".to_string(),
            "--data".into(),
            s(&data).into(),
            "--out".into(),
            s(out).into(),
            "--config".into(),
            s(&config).into(),
            "--epochs".into(),
            "4".into(),
            "--seed".into(),
            "7".into(),
        ]
    };
    ok(h2oca(
        &args(&whole).iter().map(String::as_str).collect::<Vec<_>>(),
    ));

    let mut child = Command::new(env!("CARGO_BIN_EXE_h2oca"))
        .args(args(&killed))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let first = killed.join("checkpoints/epoch-0001/state.json");
    let started = std::time::Instant::now();
    while !first.is_file() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before its first checkpoint"
        );
        assert!(
            started.elapsed().as_secs() < 300,
            "no checkpoint after 5 minutes"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    // Into the second epoch, then SIGKILL: no chance to tidy up.
    std::thread::sleep(std::time::Duration::from_millis(50));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run ended before it could be killed"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!killed.join("checkpoints/epoch-0004").exists());

    let resumed = ok(h2oca(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&killed),
        "--resume",
    ]));
    assert!(String::from_utf8_lossy(&resumed.stderr).contains("resuming"));
    assert_eq!(losses(&killed), losses(&whole));
    let (a, b) = (
        std::fs::read(whole.join("model.safetensors")).unwrap(),
        std::fs::read(killed.join("model.safetensors")).unwrap(),
    );
    assert!(
        a == b,
        "the resumed run's weights differ from the uninterrupted run's"
    );
}

#[test]
fn a_split_without_validation_holds_out_training_sequences_by_date_or_subject() {
    let dir = tempfile::tempdir().unwrap();
    let (data, config) = tiny_setup(dir.path());
    std::fs::write(&config, TINY).unwrap();
    // BEHAVE's layout: train and test lists only (the validation sequence trains).
    let split_path = data.join("split.json");
    let split: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&split_path).unwrap()).unwrap();
    let mut train: Vec<serde_json::Value> = split["train"].as_array().unwrap().clone();
    train.extend(split["val"].as_array().unwrap().iter().cloned());
    let behave = serde_json::json!({"train": train, "test": split["test"]});
    std::fs::write(&split_path, behave.to_string()).unwrap();
    let train_run = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "train",
            "--data",
            s(&data),
            "--out",
            s(out),
            "--config",
            s(&config),
            "--epochs",
            "1",
        ];
        args.extend_from_slice(extra);
        ok(h2oca(&args))
    };
    // By default Date04's training sequences validate.
    let default = dir.path().join("default");
    let out = train_run(&default, &[]);
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(
        log.contains("validation: 1 training sequences held out (Date04: BEHAVE's default"),
        "{log}"
    );
    assert!(
        !log.contains("the validation split has no windows"),
        "{log}"
    );
    let history = std::fs::read_to_string(default.join("history.csv")).unwrap();
    let row: Vec<&str> = history.lines().nth(1).unwrap().split(',').collect();
    assert!(
        row[2].parse::<f64>().is_ok(),
        "no validation loss: {history}"
    );
    // A preset is the whole recipe; with --config it is refused.
    let err = failure(h2oca(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&dir.path().join("p")),
        "--preset",
        "thesis",
        "--config",
        s(&config),
    ]));
    assert!(
        err.contains("--preset") && err.contains("--config"),
        "{err}"
    );
    // Named subjects instead, kept in the run's settings.
    let chosen = dir.path().join("chosen");
    let out = train_run(&chosen, &["--val-subjects", "Sub01,Sub02"]);
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(
        log.contains(
            "validation: 3 training sequences held out (Sub01, Sub02: as the run's settings say)"
        ),
        "{log}"
    );
    let saved = std::fs::read_to_string(chosen.join("config.toml")).unwrap();
    assert!(
        saved.contains("[validation]") && saved.contains(r#"subjects = ["Sub01", "Sub02"]"#),
        "{saved}"
    );
    let err = failure(h2oca(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&chosen),
        "--resume",
        "--val-dates",
        "Date01",
    ]));
    assert!(
        err.contains(
            "drop --config, --preset, --variant, --seed, --cameras, --val-subjects, --val-dates and --body-dir"
        ),
        "{err}"
    );
}

/// The rows of a table's CSV file, as cells.
fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let head: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let mut rows = vec![head];
    rows.extend(
        reader
            .records()
            .map(|r| r.unwrap().iter().map(String::from).collect()),
    );
    rows
}

#[test]
fn reproduce_writes_every_table_beside_the_published_numbers_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("behave-like");
    // BEHAVE's layout: its sequence names, a train/test split only, gendered SMPL-H pickles.
    ok(h2oca(&[
        "synth",
        "--out",
        s(&data),
        "--sequences",
        "8",
        "--frames",
        "60",
        "--seed",
        "4",
        "--gendered-bodies",
        "--behave-split",
    ]));
    let real = with_real_sequence(&data);
    let bodies = data.join("body_models");
    let out = dir.path().join("thesis");
    let args = |extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = ["reproduce", "--data", s(&data), "--body-dir", s(&bodies)]
            .map(String::from)
            .to_vec();
        a.extend(["--out", s(&out), "--quick"].map(String::from));
        a.extend(extra.iter().map(|e| e.to_string()));
        a
    };
    let run = |extra: &[&str]| {
        let a = args(extra);
        h2oca(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    // The estimate comes first, and trains nothing.
    let plan = String::from_utf8(ok(run(&["--estimate"])).stdout).unwrap();
    for setup in [
        "H2O-CA w/ next-frame loss",
        "H2O-CA chain",
        "H2O-Encoder",
        "evaluation",
    ] {
        assert!(plan.contains(setup), "{plan}");
    }
    assert!(
        plan.contains("2 epochs left") && plan.contains("in all: about"),
        "{plan}"
    );
    assert!(!out.join("runs/chain/history.csv").exists());

    let done = ok(run(&[]));
    let stderr = String::from_utf8_lossy(&done.stderr).into_owned();
    assert!(stderr.contains("in all: about"), "{stderr}");
    let tables: Vec<Vec<Vec<String>>> = ["table_4_1", "table_4_2", "table_4_3", "table_a2"]
        .iter()
        .map(|t| csv_rows(&out.join(format!("{t}.csv"))))
        .collect();
    let number = |cell: &str| -> f64 {
        let mean = cell.split(' ').next().unwrap();
        mean.parse()
            .unwrap_or_else(|_| panic!("{cell:?} is not a number"))
    };
    // Every table has both columns, and where both sides have a row, both hold a number.
    for table in &tables {
        let head = &table[0];
        assert!(head.iter().any(|h| h.ends_with("(published)")), "{head:?}");
        assert!(head.iter().any(|h| h.ends_with("(ours)")), "{head:?}");
    }
    // Table 4.1: the thesis's six rows with its numbers, ours on camera 3 beside them.
    let t41 = &tables[0];
    let published: Vec<(&str, &str, &str)> = t41[1..]
        .iter()
        .filter(|r| r[2] != "-")
        .map(|r| (r[0].as_str(), r[1].as_str(), r[2].as_str()))
        .collect();
    assert_eq!(
        published,
        [
            ("H2O-CA w/ next-frame loss", "1", "81.29"),
            ("H2O-CA w/ next-frame loss", "4", "53.80"),
            ("H2O-CA", "1", "75.78"),
            ("H2O-CA", "4", "59.09"),
            ("H2O-CA chain", "4", "69.89"),
            ("H2O-Encoder", "1", "73.99"),
        ]
    );
    for row in &t41[1..] {
        assert!((0.0..=100.0).contains(&number(&row[3])), "{row:?}");
        assert!(number(&row[5]) >= 0.0, "{row:?}");
    }
    // Tables 4.2 and 4.3: the thesis's H2O-CA row with ours beside it; Object pop-up, CHORE
    // and VAHOIT are published only.
    let h2oca_42 = row_of(&tables[1], "H2O-CA, n = 1, clean input");
    assert_eq!(h2oca_42[1], "0.01965");
    assert!(number(&h2oca_42[2]) > 0.0 && number(&h2oca_42[4]) > 0.0);
    let h2oca_43 = row_of(&tables[2], "H2O-CA, n = 1, clean input");
    assert_eq!(h2oca_43[3], "0.02");
    for k in [2, 4, 6, 8] {
        assert!(number(&h2oca_43[k]) >= 0.0, "{h2oca_43:?}");
    }
    assert_eq!(row_of(&tables[2], "CHORE [38]")[2], "-");
    // Table A.2: the one listed video this dataset has, then the two means, by metric.
    let a2 = &tables[3];
    let videos: Vec<(&str, &str)> = a2[1..]
        .iter()
        .map(|r| (r[0].as_str(), r[1].as_str()))
        .collect();
    let expected: Vec<(&str, &str)> = [
        "Date03_Sub03_boxmedium.2",
        "Mean (the thesis's videos here)",
        "Mean (camera 3 of the test split)",
    ]
    .iter()
    .flat_map(|v| ["ADD-S", "ADD", "CD"].map(|m| (*v, m)))
    .collect();
    assert_eq!(videos, expected);
    // That video is on camera 2: scored apart from camera 3's evaluation.
    assert!(out.join("eval-a2/per_video.csv").is_file());
    // The real sequence was read, posed, tracked and scored with the others.
    if let Some(real) = &real {
        let scored = std::fs::read_to_string(out.join("eval/per_video.csv")).unwrap();
        assert!(scored.contains(&format!("{real}.3,")), "{real} not scored");
    }
    assert_eq!((a2[2][8].as_str(), a2[8][8].as_str()), ("72.78", "77.34"));
    for row in &a2[1..] {
        assert!(number(&row[9]) >= 0.0 && number(&row[10]) >= 0.0, "{row:?}");
    }
    let md = std::fs::read_to_string(out.join("tables.md")).unwrap();
    assert!(
        md.contains("## Table A.2: per video") && md.contains("body_models"),
        "{md}"
    );

    // Run again: the runs are done, so nothing trains; the tables are the same.
    let again = ok(run(&[]));
    let stderr = String::from_utf8_lossy(&again.stderr).into_owned();
    assert!(stderr.contains("0 epochs left"), "{stderr}");
    assert!(!stderr.contains("epoch 1:"), "{stderr}");
    for (t, name) in tables
        .iter()
        .zip(["table_4_1", "table_4_2", "table_4_3", "table_a2"])
    {
        assert_eq!(&csv_rows(&out.join(format!("{name}.csv"))), t, "{name}");
    }
    // The full recipe cannot resume the quick one's runs.
    let a = args(&[]);
    let full: Vec<&str> = a
        .iter()
        .map(String::as_str)
        .filter(|a| *a != "--quick")
        .collect();
    let err = failure(h2oca(&full));
    assert!(
        err.contains("holds a run trained with other settings"),
        "{err}"
    );
}

/// Puts the BEHAVE sample's sequence (real fits, 1408 frames) into the test split of the
/// BEHAVE-like dataset at `data`, when the sample is there; its name.
fn with_real_sequence(data: &Path) -> Option<String> {
    let sample = h2oca_data::fixtures::behave_sample_dir()?;
    let name = "Date01_Sub01_backpack_back";
    let copy = |from: &Path, to: &Path| {
        std::fs::create_dir_all(to).unwrap();
        for entry in std::fs::read_dir(from).unwrap() {
            let entry = entry.unwrap();
            std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
        }
    };
    let fits = "behave-30fps-params-v1";
    copy(&sample.join(fits).join(name), &data.join(fits).join(name));
    if !data.join("objects/backpack").is_dir() {
        copy(
            &sample.join("objects/backpack"),
            &data.join("objects/backpack"),
        );
    }
    let split = data.join("split.json");
    let mut parts: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&split).unwrap()).unwrap();
    parts["test"].as_array_mut().unwrap().push(name.into());
    std::fs::write(&split, parts.to_string()).unwrap();
    Some(name.to_string())
}

/// The row of `table` whose first cell is `label`.
fn row_of<'a>(table: &'a [Vec<String>], label: &str) -> &'a [String] {
    table
        .iter()
        .find(|r| r[0] == label)
        .unwrap_or_else(|| panic!("no row {label:?} in {table:?}"))
}
