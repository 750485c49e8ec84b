//! The built-in dataset, read back through the BEHAVE reader alone: contacts are rigid, objects
//! at rest stay still on the floor, the split holds out subjects, the same seed gives the same
//! bytes.

use std::collections::BTreeMap;
use std::path::Path;

use h2oca_data::Dataset;
use h2oca_data::sequence::Gender;
use h2oca_data::split::SplitPart;
use h2oca_data::synth::scenario::{Contact, Interaction};
use h2oca_data::synth::{BODY_MODEL_FILE, SynthConfig, generate};
use h2oca_data::view::view;
use h2oca_geometry::{RigidTransform, Vec3, rotation};

fn small(seed: u64) -> SynthConfig {
    SynthConfig {
        sequences: 10,
        frames: 240,
        seed,
        // The exact poses: the physics is checked on them.
        fit_jitter: None,
        ..SynthConfig::default()
    }
}

fn make(dir: &Path, config: &SynthConfig) {
    generate(config, dir, false, &|| {}).unwrap();
}

/// The axis-aligned bounds of `points`.
fn box_bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    points.iter().fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    )
}

/// The largest change of `rel` over a run of frames: (metres, degrees).
fn drift(rel: &[RigidTransform]) -> (f64, f64) {
    let first = rel[0];
    rel.iter().fold((0.0f64, 0.0f64), |(t, r), x| {
        (
            t.max((x.translation - first.translation).norm()),
            r.max(rotation::angle_between(&x.rotation, &first.rotation).to_degrees()),
        )
    })
}

#[test]
fn contacts_are_rigid_and_objects_at_rest_stay_on_the_floor() {
    // BEHAVE's mix, then every interaction on its own.
    let mut seen = BTreeMap::new();
    let dir = tempfile::tempdir().unwrap();
    make(dir.path(), &small(3));
    check_physics(dir.path(), &mut seen);
    for interaction in Interaction::ALL {
        let dir = tempfile::tempdir().unwrap();
        let config = SynthConfig {
            sequences: 2,
            frames: 360,
            interactions: vec![interaction],
            ..small(4)
        };
        make(dir.path(), &config);
        check_physics(dir.path(), &mut seen);
    }
    // Each subject posed with its gender's model, written as SMPL-H's are released: the
    // contacts are rigid with that model's joints.
    let dir = tempfile::tempdir().unwrap();
    let gendered = SynthConfig {
        gendered_bodies: true,
        ..small(3)
    };
    make(dir.path(), &gendered);
    check_physics(dir.path(), &mut seen);
    let data = Dataset::open(dir.path()).unwrap();
    let genders: Vec<_> = data
        .sequence_names()
        .iter()
        .map(|n| data.read_sequence(n, &mut Vec::new()).unwrap().gender)
        .collect();
    assert!(genders.contains(&Gender::Male) && genders.contains(&Gender::Female));
    let bodies = h2oca_data::synth::bodies(dir.path()).unwrap();
    let head = |g| bodies.get(g).unwrap().shape(&[0.0; 10]).unwrap().joints[15];
    let apart = (head(Gender::Male) - head(Gender::Female)).norm();
    assert!(apart > 0.03, "the heads are {apart} m apart");
    assert!(!dir.path().join(BODY_MODEL_FILE).exists());
    assert!(
        bodies
            .source(Gender::Female)
            .unwrap()
            .ends_with("body_models/SMPLH_female.pkl")
    );
    // Every kind of contact happens somewhere.
    for c in [
        Contact::None,
        Contact::BothHands,
        Contact::RightHand,
        Contact::Back,
        Contact::Seat,
        Contact::Lean,
        Contact::RightFoot,
    ] {
        assert!(
            seen.contains_key(&(c as u8)),
            "no frame with {c:?}: {seen:?}"
        );
    }
}

/// Checks the physics of every sequence in `dir`, counting the frames of each contact.
fn check_physics(dir: &Path, seen: &mut BTreeMap<u8, usize>) {
    let data = Dataset::open(dir).unwrap();
    let bodies = h2oca_data::synth::bodies(dir).unwrap();
    for name in data.sequence_names() {
        let mut problems = Vec::new();
        let seq = data.read_sequence(&name, &mut problems).unwrap();
        let model = bodies.get(seq.gender).unwrap();
        assert!(problems.is_empty(), "{problems:?}");
        let notes = seq.annotations.clone().expect("annotations.npz");
        // The motion alone is the same sequence without them.
        let motion = data.read_motion(&name, &mut problems).unwrap();
        assert!(motion.annotations.is_none() && problems.is_empty());
        let mut without = seq.clone();
        without.annotations = None;
        assert_eq!(motion, without);
        let floor = notes.floor.expect("the floor plane");
        let height = |p: &Vec3| Vec3::new(floor[0], floor[1], floor[2]).dot(p) + floor[3];
        let rig = data.rig(&seq.date, &mut Vec::new()).unwrap();
        assert_eq!(rig.cameras.len(), 4);
        let track = view(&seq, &rig.cameras[2], model).unwrap();
        let template = data.template(&seq.object).unwrap();
        let camera_from_world = rig.cameras[2].world_from_camera.inverse();
        let floor_in_camera = |p: &Vec3| height(&camera_from_world.inverse().apply(p));
        let shaped = model.shape(&seq.betas[0]).unwrap();

        let mut run: Vec<(u8, Vec<[RigidTransform; 2]>)> = Vec::new();
        for t in 0..seq.len() {
            let c = notes.contact[t];
            *seen.entry(c).or_insert(0) += 1;
            let frames = model
                .joint_frames(&shaped, &track.pose[t], &track.trans[t])
                .unwrap();
            let object = track.object_pose[t];
            let rel = [20, 21].map(|j| frames[j].inverse().compose(&object));
            let rel = if c == Contact::Back as u8 {
                [frames[9].inverse().compose(&object); 2]
            } else {
                rel
            };
            match run.last_mut() {
                Some((last, items)) if *last == c => items.push(rel),
                _ => run.push((c, vec![rel])),
            }
            // Smooth motion, no jumps: at 30 fps the object and the hands move under 3 m/s
            // (these sequences are short, so their motions are quick).
            if t > 0 {
                let step = (object.translation - track.object_pose[t - 1].translation).norm();
                assert!(
                    step < 3.0 / 30.0,
                    "{name} frame {t}: the object jumps {step} m"
                );
                let wrist_step = (track.joints[t][21] - track.joints[t - 1][21]).norm();
                assert!(
                    wrist_step < 3.0 / 30.0,
                    "{name} frame {t}: the right wrist jumps {wrist_step} m"
                );
            }
            // A worn backpack hangs behind the back, its front (the pocket, the template's +z)
            // facing backwards, as BEHAVE's does.
            if c == Contact::Back as u8 {
                let chest = frames[9];
                let forward = chest.rotation * Vec3::z();
                let front = object.rotation * Vec3::z();
                assert!(
                    front.dot(&forward) < -0.8,
                    "{name} frame {t}: the worn backpack faces {front:?}, the body {forward:?}"
                );
                let behind = (object.translation - chest.translation).dot(&forward);
                assert!(
                    behind < -0.1,
                    "{name} frame {t}: the backpack is {behind} m ahead"
                );
            }
            // A held box stays in front of the body, not inside it: its centre is at least a
            // torso's half depth from the spine (the segment from the pelvis to the neck).
            if c == Contact::BothHands as u8 && !name.ends_with("_push") {
                let (pelvis, neck) = (track.joints[t][0], track.joints[t][12]);
                let spine = neck - pelvis;
                let rel = object.translation - pelvis;
                let along = (rel.dot(&spine) / spine.norm_squared()).clamp(0.0, 1.0);
                let off_axis = (rel - spine * along).norm();
                assert!(
                    off_axis > 0.15,
                    "{name} frame {t}: the object is {off_axis} m from the body axis"
                );
            }
            // No object below the floor, held or not; resting objects still, on the floor.
            let posed = template.posed(&object);
            let lowest = posed
                .iter()
                .map(floor_in_camera)
                .fold(f64::INFINITY, f64::min);
            assert!(
                lowest > -1e-3,
                "{name} frame {t}: object {lowest} m below the floor"
            );
            // No hand inside a box: every hand joint outside the box shrunk by 1 cm.
            if seq.object.starts_with("box") {
                let (lo, hi) = box_bounds(&template.centred());
                let object_from_camera = object.inverse();
                for j in [20, 21, 22, 23] {
                    let p = object_from_camera.apply(&track.joints[t][j]);
                    let inside = (0..3).all(|k| p[k] > lo[k] + 0.01 && p[k] < hi[k] - 0.01);
                    assert!(
                        !inside,
                        "{name} frame {t}: hand joint {j} inside the box at {p:?} (box {lo:?} to {hi:?}), contact {c}"
                    );
                }
            }
            let touched = matches!(c, 1..=4 | 7);
            if !touched {
                assert!(
                    lowest < 1e-3,
                    "{name} frame {t}: resting object floats {lowest} m"
                );
                if t > 0 && !matches!(notes.contact[t - 1], 1..=4 | 7) {
                    let moved = (object.translation - track.object_pose[t - 1].translation).norm();
                    assert!(
                        moved < 1e-9,
                        "{name} frame {t}: resting object moved {moved} m"
                    );
                }
            }
        }
        for (c, items) in &run {
            let wrists: &[usize] = match *c {
                x if x == Contact::BothHands as u8 => &[0, 1],
                x if x == Contact::LeftHand as u8 => &[0],
                x if x == Contact::RightHand as u8 => &[1],
                x if x == Contact::Back as u8 || x == Contact::RightFoot as u8 => &[0],
                _ => &[],
            };
            // A worn backpack swings on its straps (within 10 cm and 20 degrees of the chest
            // frame); everything else held is rigid.
            let (most_m, most_deg) = if *c == Contact::Back as u8 {
                (0.1, 20.0)
            } else {
                (1e-3, 0.1)
            };
            for &w in wrists {
                let rel: Vec<RigidTransform> = items.iter().map(|r| r[w]).collect();
                let (dt, dr) = drift(&rel);
                assert!(
                    dt < most_m && dr < most_deg,
                    "{name}: contact {c} drifts {dt} m, {dr} deg"
                );
            }
        }
        // The body stays on the floor.
        let lowest_joint = track
            .joints
            .iter()
            .flatten()
            .map(floor_in_camera)
            .fold(f64::INFINITY, f64::min);
        assert!(lowest_joint > 0.0, "{name}: a joint below the floor");
        // Occlusion fractions are fractions.
        assert!(
            notes
                .occlusion
                .iter()
                .flatten()
                .all(|x| (0.0..=1.0).contains(x))
        );
    }
}

#[test]
fn split_holds_out_subjects() {
    let dir = tempfile::tempdir().unwrap();
    make(dir.path(), &small(5));
    let data = Dataset::open(dir.path()).unwrap();
    let mut parts: BTreeMap<String, SplitPart> = BTreeMap::new();
    for name in data.sequence_names() {
        let subject = name.split('_').nth(1).unwrap().to_string();
        let part = data.split_part(&name);
        assert_ne!(part, SplitPart::None, "{name}");
        if let Some(previous) = parts.insert(subject.clone(), part) {
            assert_eq!(previous, part, "{subject} is in two parts");
        }
    }
    let counted = |p: SplitPart| parts.values().filter(|&&x| x == p).count();
    assert!(
        counted(SplitPart::Train) >= 1
            && counted(SplitPart::Val) >= 1
            && counted(SplitPart::Test) >= 1
    );
    // Both genders.
    let report = data.inspect();
    assert!(report.problems.is_empty(), "{:?}", report.problems);
    let genders: std::collections::HashSet<_> = report.sequences.iter().map(|s| s.gender).collect();
    assert_eq!(genders.len(), 2);

    // BEHAVE's form: train and test only, the validation subject's sequences in train.
    let behave = tempfile::tempdir().unwrap();
    let config = SynthConfig {
        behave_split: true,
        ..small(5)
    };
    make(behave.path(), &config);
    let split: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(behave.path().join("split.json")).unwrap())
            .unwrap();
    assert!(
        split.get("val").is_none() && split.get("train").is_some(),
        "{split}"
    );
    let again = Dataset::open(behave.path()).unwrap();
    for name in again.sequence_names() {
        let subject = name.split('_').nth(1).unwrap();
        let want = match parts[subject] {
            SplitPart::Val => SplitPart::Train,
            other => other,
        };
        assert_eq!(again.split_part(&name), want, "{name}");
    }
}

fn all_bytes(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(
                    p.strip_prefix(dir).unwrap().display().to_string(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

#[test]
fn same_seed_same_bytes() {
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    let config = SynthConfig {
        sequences: 3,
        frames: 40,
        seed: 11,
        objects: vec!["boxsmall".into(), "chairwood".into()],
        interactions: vec![
            Interaction::LiftAndPutDown,
            Interaction::SitOn,
            Interaction::PushPull,
        ],
        ..SynthConfig::default()
    };
    make(a.path(), &config);
    make(b.path(), &config);
    make(
        c.path(),
        &SynthConfig {
            seed: 12,
            ..config.clone()
        },
    );
    let (fa, fb, fc) = (
        all_bytes(a.path()),
        all_bytes(b.path()),
        all_bytes(c.path()),
    );
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    for (k, v) in &fa {
        assert!(
            v == &fb[k],
            "{k} differs between two runs with the same seed"
        );
    }
    assert_ne!(fa, fc, "another seed gives other data");
}

#[test]
fn refuses_a_non_empty_folder_and_unknown_objects() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("keep.txt"), "mine").unwrap();
    let e = generate(&small(1), dir.path(), false, &|| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("not empty"), "{e}");
    assert_eq!(
        std::fs::read_to_string(dir.path().join("keep.txt")).unwrap(),
        "mine"
    );
    let empty = tempfile::tempdir().unwrap();
    let config = SynthConfig {
        objects: vec!["spaceship".into()],
        ..small(1)
    };
    let e = generate(&config, &empty.path().join("d"), false, &|| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("spaceship") && e.contains("unknown object"),
        "{e}"
    );
}

#[test]
fn avatar_noise_perturbs_the_human_only() {
    use h2oca_data::synth::AvatarNoise;
    let (clean, noisy) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let config = SynthConfig {
        sequences: 2,
        frames: 90,
        seed: 4,
        objects: vec!["boxmedium".into()],
        interactions: vec![Interaction::CarryWalking],
        ..SynthConfig::default()
    };
    make(clean.path(), &config);
    let noise = AvatarNoise {
        jitter_cm: 2.0,
        jitter_deg: 3.0,
        bias_cm: 4.0,
        bias_deg: 2.0,
        ..AvatarNoise::default()
    };
    make(
        noisy.path(),
        &SynthConfig {
            noise: Some(noise),
            ..config
        },
    );
    let (a, b) = (
        Dataset::open(clean.path()).unwrap(),
        Dataset::open(noisy.path()).unwrap(),
    );
    for name in a.sequence_names() {
        let (sa, sb) = (
            a.read_sequence(&name, &mut Vec::new()).unwrap(),
            b.read_sequence(&name, &mut Vec::new()).unwrap(),
        );
        assert_eq!(
            sa.object_trans, sb.object_trans,
            "the object is ground truth, untouched"
        );
        assert_eq!(sa.object_angles, sb.object_angles);
        let n = sa.len() as f64;
        let trans_err = sa
            .trans
            .iter()
            .zip(&sb.trans)
            .map(|(x, y)| (x - y).norm())
            .sum::<f64>()
            / n;
        // Jitter of 2 cm per axis and a 4 cm drifting bias: a few centimetres on average.
        assert!(
            (0.02..0.08).contains(&trans_err),
            "{name}: mean translation noise {trans_err} m"
        );
        let angle_err = (0..sa.len())
            .map(|t| {
                let (p, q) = (sa.pose(t), sb.pose(t));
                let r = |v: &[f64]| rotation::exp(&Vec3::new(v[3], v[4], v[5]));
                rotation::angle_between(&r(p), &r(q)).to_degrees()
            })
            .sum::<f64>()
            / n;
        assert!(
            (2.0..10.0).contains(&angle_err),
            "{name}: mean joint noise {angle_err} degrees"
        );
    }
}

#[test]
fn an_interrupted_run_resumes_to_the_same_bytes() {
    let (whole, broken) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let config = SynthConfig {
        sequences: 3,
        frames: 40,
        seed: 9,
        ..SynthConfig::default()
    };
    make(whole.path(), &config);
    make(broken.path(), &config);
    // As if killed while writing the second sequence and before the split: its last file and
    // split.json are missing.
    let names = Dataset::open(broken.path()).unwrap().sequence_names();
    let seq = broken.path().join("behave-30fps-params-v1").join(&names[1]);
    std::fs::remove_file(seq.join("annotations.npz")).unwrap();
    std::fs::remove_file(seq.join("object_fit_all.npz")).unwrap();
    std::fs::remove_file(broken.path().join("split.json")).unwrap();
    let e = generate(
        &SynthConfig {
            seed: 10,
            ..config.clone()
        },
        broken.path(),
        true,
        &|| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("other settings"), "{e}");
    let count = std::sync::atomic::AtomicUsize::new(0);
    generate(&config, broken.path(), true, &|| {
        count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(count.into_inner(), 3);
    assert!(
        all_bytes(whole.path()) == all_bytes(broken.path()),
        "resumed data differs"
    );
    let e = generate(&config, tempfile::tempdir().unwrap().path(), true, &|| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("synth.toml") && e.contains("cannot resume"),
        "{e}"
    );
}

#[test]
fn fit_jitter_is_white_noise_of_its_size_on_the_object_and_the_human() {
    use h2oca_data::synth::FitJitter;
    let (exact, jittered) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let config = SynthConfig {
        sequences: 2,
        frames: 600,
        seed: 6,
        fit_jitter: None,
        ..SynthConfig::default()
    };
    make(exact.path(), &config);
    let jitter = FitJitter::behave();
    make(
        jittered.path(),
        &SynthConfig {
            fit_jitter: Some(jitter),
            ..config
        },
    );
    let (a, b) = (
        Dataset::open(exact.path()).unwrap(),
        Dataset::open(jittered.path()).unwrap(),
    );
    let (mut turns, mut shifts) = (Vec::new(), Vec::new());
    let (mut joint_turns, mut body_shifts) = (Vec::new(), Vec::new());
    for name in a.sequence_names() {
        let (sa, sb) = (
            a.read_sequence(&name, &mut Vec::new()).unwrap(),
            b.read_sequence(&name, &mut Vec::new()).unwrap(),
        );
        // The motion is the same; the fits differ by the jitter.
        assert_eq!(sa.object_trans.len(), sb.object_trans.len(), "{name}");
        for t in 0..sa.len() {
            let (pa, pb) = (sa.pose(t), sb.pose(t));
            for j in 0..22 {
                let r = |p: &[f64]| rotation::exp(&Vec3::new(p[3 * j], p[3 * j + 1], p[3 * j + 2]));
                let rel = r(pa).transpose() * r(pb);
                joint_turns.extend(rotation::log(&rel).iter().map(|x| x.to_degrees()));
            }
            body_shifts.extend((sb.trans[t] - sa.trans[t]).iter().map(|x| x * 1e3));
            let pose = |s: &h2oca_data::sequence::Sequence| {
                RigidTransform::new(rotation::exp(&s.object_angles[t]), s.object_trans[t])
            };
            let rel = pose(&sa).inverse().compose(&pose(&sb));
            turns.extend(rotation::log(&rel.rotation).iter().map(|x| x.to_degrees()));
            shifts.extend(
                (pose(&sb).translation - pose(&sa).translation)
                    .iter()
                    .map(|x| x * 1e3),
            );
        }
    }
    let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    // 3600 draws per figure: within 5 % of the set size.
    assert!(
        (rms(&turns) / jitter.rotation_deg - 1.0).abs() < 0.05,
        "rotation jitter {} deg per axis",
        rms(&turns)
    );
    assert!(
        (rms(&shifts) / jitter.translation_mm - 1.0).abs() < 0.05,
        "translation jitter {} mm per axis",
        rms(&shifts)
    );
    assert!(
        (rms(&joint_turns) / jitter.human_rotation_deg - 1.0).abs() < 0.05,
        "joint jitter {} deg per axis",
        rms(&joint_turns)
    );
    assert!(
        (rms(&body_shifts) / jitter.human_translation_mm - 1.0).abs() < 0.05,
        "body jitter {} mm per axis",
        rms(&body_shifts)
    );
    // White: consecutive frames' draws are uncorrelated.
    let lag: f64 = turns.windows(4).map(|w| w[0] * w[3]).sum::<f64>() / turns.len() as f64;
    assert!(
        lag.abs() < 0.1 * jitter.rotation_deg.powi(2),
        "lag-one covariance {lag}"
    );
}
