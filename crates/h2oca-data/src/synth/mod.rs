//! The built-in dataset: synthetic human-object interaction written in BEHAVE's layout, so
//! that everything downstream reads it through the BEHAVE reader alone.
//!
//! Each sequence is scripted in a gravity-aligned scene (y up, floor at y = 0) with the
//! built-in body model, then written in BEHAVE's world frame, which is camera 1's (y down,
//! tilted), with the `J0`-correct move of the SMPL parameters. Four cameras stand on a ring
//! looking at the scene. Next to each sequence, `annotations.npz` holds per frame the
//! fraction of the object hidden by the body in each camera and who touches the object.

pub mod chain;
pub mod motion;
pub mod objects;
pub mod occlusion;
pub mod scenario;

use std::f64::consts::TAU;
use std::path::Path;

use h2oca_body::{BodyModel, builtin};
use h2oca_geometry::{Mat3, RigidTransform, Vec3};
use h2oca_io::NpzWriter;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::bodies::Bodies;
use crate::calib::{Intrinsics, extrinsic_path, intrinsics_path};
use crate::dataset::{PARAMS_DIR, SPLIT_FILE};
use crate::human_noise::{Drift, HumanNoise, normal, normal3};
use crate::layout::{
    frame_names_30fps, write_extrinsic, write_info, write_intrinsics, write_object_fit_all,
    write_smpl_fit_all, write_split,
};
use crate::sequence::Gender;
use crate::template::OBJECTS;
use crate::view::move_human;
use crate::{DataError, Result};

use motion::Body;
use objects::ObjectTemplate;
use occlusion::DepthCamera;
use scenario::{Frame, Interaction};

pub use crate::sequence::ANNOTATIONS_FILE;
pub const BODY_MODEL_FILE: &str = "body_models/builtin.npz";
pub const CONFIG_FILE: &str = "synth.toml";

/// Noise on the generated human parameters (the avatar-regressor option).
pub type AvatarNoise = HumanNoise;

/// What to generate; saved as `synth.toml` in the dataset, so that an interrupted run can be
/// resumed and a run repeated exactly.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SynthConfig {
    pub sequences: usize,
    pub frames: usize,
    /// Object names (BEHAVE's); empty for all 20.
    pub objects: Vec<String>,
    /// Interactions; empty for all.
    pub interactions: Vec<Interaction>,
    pub seed: u64,
    pub noise: Option<AvatarNoise>,
    /// The object fits' frame-to-frame jitter; none for the exact poses.
    pub fit_jitter: Option<FitJitter>,
    /// Pose each subject with a body model of its gender ([`builtin::MALE_REST`],
    /// [`builtin::FEMALE_REST`]), written as SMPL-H's are released
    /// (`body_models/SMPLH_male.pkl`, `SMPLH_female.pkl`); else everyone with the built-in
    /// body (`body_models/builtin.npz`).
    #[serde(default)]
    pub gendered_bodies: bool,
    /// Write `split.json` as BEHAVE's is, train and test only: the validation subject's
    /// sequences join the training split (for `h2oca train --val-subjects` or `--val-dates` to
    /// hold out).
    #[serde(default)]
    pub behave_split: bool,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            sequences: 192,
            frames: 300,
            objects: Vec::new(),
            interactions: Vec::new(),
            seed: 0,
            noise: None,
            fit_jitter: Some(FitJitter::behave()),
            gendered_bodies: false,
            behave_split: false,
        }
    }
}

/// White noise on each frame's fits, as BEHAVE's per-frame fits of the object and of the
/// human have it: the object turned about a random axis (normal per axis in its frame) and
/// shifted; each joint's rotation turned likewise and the body shifted.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FitJitter {
    /// The object's: standard deviation per axis, degrees.
    pub rotation_deg: f64,
    /// The object's: standard deviation per axis, millimetres.
    pub translation_mm: f64,
    /// Each joint's rotation: standard deviation per axis, degrees.
    pub human_rotation_deg: f64,
    /// The body's translation: standard deviation per axis, millimetres.
    pub human_translation_mm: f64,
}

impl FitJitter {
    /// Measured on the sample Date01_Sub01_backpack_back: the residuals of a 7-frame
    /// quadratic (Savitzky-Golay) smoothing, robust standard deviation (1.4826 MAD) scaled to
    /// the noise's, are 0.46, 1.18 and 0.78 degrees about the object's three axes (0.86 as one
    /// figure) and 0.24, 0.18 and 0.35 mm along them (0.27); the lag-one correlation of the
    /// rotation's second differences (-0.51 to -0.63, white noise's is -0.67) says the noise
    /// is close to white. The same measure on the SMPL-H fit gives 0.71 degrees (root mean
    /// square over the 22 body joints' three axes: 0.3 at the spine, 0.7 at the shoulders,
    /// 0.9 to 1.0 at the elbows and wrists) and 0.55 mm for the translation.
    pub fn behave() -> Self {
        Self {
            rotation_deg: 0.86,
            translation_mm: 0.27,
            human_rotation_deg: 0.71,
            human_translation_mm: 0.55,
        }
    }

    /// The object's `pose` as a fit with this jitter would give it.
    fn apply_object(&self, pose: &RigidTransform, rng: &mut impl Rng) -> RigidTransform {
        let turn = normal3(rng) * self.rotation_deg.to_radians();
        let shift = normal3(rng) * (self.translation_mm / 1000.0);
        RigidTransform::new(
            pose.rotation * h2oca_geometry::rotation::exp(&turn),
            pose.translation + shift,
        )
    }

    /// The human's SMPL parameters (axis-angle per joint, translation) as a fit with this
    /// jitter would give them.
    fn apply_human(&self, pose: &mut [f64], trans: &mut Vec3, rng: &mut impl Rng) {
        for joint in pose.chunks_exact_mut(3) {
            let turn = normal3(rng) * self.human_rotation_deg.to_radians();
            let a = Vec3::new(joint[0], joint[1], joint[2]);
            joint.copy_from_slice(h2oca_geometry::rotation::compose(&turn, &a).as_slice());
        }
        *trans += normal3(rng) * (self.human_translation_mm / 1000.0);
    }
}

/// One subject: a body shape, a gender, a capture date, and a split part.
struct Subject {
    name: String,
    date: String,
    gender: Gender,
    betas: [f64; 10],
}

/// BEHAVE's subject table (Sub01-05 male, Sub06-08 female), one date each.
fn subjects(rng: &mut impl Rng) -> Vec<Subject> {
    (1..=8)
        .map(|k| {
            let mut betas = [0.0; 10];
            for (i, b) in betas.iter_mut().enumerate() {
                let scale = if i < 4 { 0.9 } else { 0.4 };
                *b = normal(rng) * scale;
            }
            Subject {
                name: format!("Sub{k:02}"),
                date: format!("Date{k:02}"),
                gender: if k <= 5 { Gender::Male } else { Gender::Female },
                betas,
            }
        })
        .collect()
}

/// Held out whole: Sub03 and Sub06 are the test subjects (a quarter of the sequences, as
/// BEHAVE's test split holds 90 of its 321), Sub08 validation.
fn split_of(subject: &str) -> &'static str {
    match subject {
        "Sub03" | "Sub06" => "test",
        "Sub08" => "val",
        _ => "train",
    }
}

fn shuffle<T>(items: &mut [T], rng: &mut impl Rng) {
    for i in (1..items.len()).rev() {
        items.swap(i, rng.random_range(0..=i));
    }
}

/// Camera k of the ring: 2 to 3.5 m from the scene centre, 1 to 1.6 m high, looking at it
/// (camera axes x right, y down, z forward), as the scene-from-camera transform.
fn ring_camera(k: usize, rng: &mut impl Rng) -> RigidTransform {
    let centre = Vec3::new(0.0, 0.8, 0.0);
    let angle = TAU * k as f64 / 4.0 + rng.random_range(-0.3..0.3);
    let radius = rng.random_range(2.0..3.5);
    let eye = Vec3::new(
        radius * angle.sin(),
        rng.random_range(1.0..1.6),
        radius * angle.cos(),
    );
    let forward = (centre - eye).normalize();
    let right = forward.cross(&Vec3::y()).normalize();
    let down = forward.cross(&right);
    RigidTransform::new(Mat3::from_columns(&[right, down, forward]), eye)
}

fn intrinsics(k: usize) -> Intrinsics {
    // Azure-Kinect-like colour cameras, each slightly different.
    let d = k as f64;
    Intrinsics {
        width: 2048,
        height: 1536,
        fx: 976.0 + 2.0 * d,
        fy: 976.1 + 2.0 * d,
        cx: 1018.0 + d,
        cy: 779.0 - d,
        distortion: vec![0.0; 8],
    }
}

/// A summary of what was written.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SynthSummary {
    pub sequences: Vec<String>,
    pub frames: usize,
    pub objects: Vec<String>,
    pub train: usize,
    pub val: usize,
    pub test: usize,
}

/// BEHAVE's 321 sequences by interaction and object, counted from its `split.json`; the
/// `typing`, `open`, `ground` and `liftreal` sequences (13) have no script here.
const BEHAVE_MIX: &[(Interaction, &[(&str, usize)])] = {
    use Interaction::*;
    &[
        (
            Free,
            &[
                ("backpack", 3),
                ("basketball", 10),
                ("boxlarge", 8),
                ("boxlong", 8),
                ("boxmedium", 8),
                ("boxsmall", 8),
                ("boxtiny", 8),
                ("chairblack", 3),
                ("chairwood", 3),
                ("keyboard", 2),
                ("monitor", 2),
                ("plasticcontainer", 9),
                ("stool", 3),
                ("suitcase", 4),
                ("tablesmall", 4),
                ("tablesquare", 4),
                ("toolbox", 9),
                ("trashbin", 10),
                ("yogaball", 5),
                ("yogamat", 9),
            ],
        ),
        (
            HoldOneHand,
            &[
                ("backpack", 8),
                ("boxlarge", 2),
                ("boxlong", 2),
                ("boxmedium", 2),
                ("boxsmall", 2),
                ("boxtiny", 2),
                ("chairblack", 8),
                ("chairwood", 8),
                ("keyboard", 1),
                ("monitor", 6),
                ("suitcase", 1),
                ("tablesmall", 2),
                ("tablesquare", 2),
                ("yogamat", 1),
            ],
        ),
        (
            LiftAndPutDown,
            &[
                ("chairblack", 7),
                ("chairwood", 7),
                ("plasticcontainer", 1),
                ("stool", 4),
                ("suitcase", 8),
                ("tablesmall", 7),
                ("tablesquare", 7),
                ("toolbox", 1),
            ],
        ),
        (
            SitOn,
            &[
                ("chairblack", 8),
                ("chairwood", 8),
                ("monitor", 1),
                ("stool", 7),
                ("tablesquare", 7),
                ("yogaball", 6),
            ],
        ),
        (
            CarryWalking,
            &[
                ("keyboard", 8),
                ("monitor", 8),
                ("stool", 3),
                ("suitcase", 2),
                ("tablesmall", 5),
                ("tablesquare", 5),
            ],
        ),
        (CarryOnBack, &[("backpack", 8)]),
        (LeanOn, &[("tablesmall", 7)]),
        (Play, &[("yogaball", 7)]),
        (Hug, &[("backpack", 4)]),
        (TwoHands, &[("backpack", 4)]),
        (SitStand, &[("chairblack", 1)]),
        (Typing, &[("keyboard", 7)]),
        (Open, &[("suitcase", 3)]),
        (Ground, &[("suitcase", 2)]),
    ]
};

/// The planned sequences: (name, subject index, object, interaction).
///
/// BEHAVE's sequences of the chosen objects and interactions that have a script, one entry
/// each, are put in an order whose every prefix follows BEHAVE's mix of interactions
/// ([`stratified`]) and taken in turn (again from the start when more are asked for); each
/// batch taken is dealt out to the subjects interaction by interaction, so that every subject,
/// and so every part of the split, gets the mix too. When the choice leaves none of BEHAVE's
/// (an interaction BEHAVE has not, such as `push`), every pair that has a script counts once.
fn plan(
    config: &SynthConfig,
    rng: &mut impl Rng,
) -> Result<Vec<(String, usize, String, Interaction)>> {
    let objects: Vec<String> = if config.objects.is_empty() {
        OBJECTS.iter().map(|(n, _)| n.to_string()).collect()
    } else {
        config.objects.clone()
    };
    let mut templates = Vec::with_capacity(objects.len());
    for name in &objects {
        templates.push(objects::template(name).ok_or_else(|| {
            DataError::dataset(
                name,
                "unknown object: expected one of BEHAVE's 20 names (boxsmall, chairwood, ...)",
            )
        })?);
    }
    let chosen =
        |i: &Interaction| config.interactions.is_empty() || config.interactions.contains(i);
    let takes = |name: &str, i: Interaction| templates.iter().any(|t| t.name == name && i.takes(t));
    let mut units: Vec<(String, Interaction)> = BEHAVE_MIX
        .iter()
        .filter(|(i, _)| chosen(i))
        .flat_map(|(i, counts)| {
            counts
                .iter()
                .filter(|(o, _)| takes(o, *i))
                .flat_map(move |(o, n)| std::iter::repeat_n((o.to_string(), *i), *n))
        })
        .collect();
    if units.is_empty() {
        units = Interaction::ALL
            .iter()
            .filter(|i| chosen(i))
            .flat_map(|i| {
                templates
                    .iter()
                    .filter(|t| i.takes(t))
                    .map(|t| (t.name.to_string(), *i))
            })
            .collect();
    }
    if units.is_empty() {
        return Err(DataError::dataset(
            "synth",
            "no object takes any of the chosen interactions",
        ));
    }
    let units = stratified(units, rng);
    // Sub01 (train), Sub03 (test), Sub08 (val), Sub06 (test), then the rest of the training
    // subjects: every part of the split gets sequences early.
    let order = [0usize, 2, 7, 5, 1, 3, 4, 6];
    let rank = |i: &Interaction| Interaction::ALL.iter().position(|a| a == i);
    let mut names = std::collections::HashSet::new();
    let mut out = Vec::with_capacity(config.sequences);
    let (mut next, mut idle) = (0, 0);
    while out.len() < config.sequences {
        if idle >= units.len() {
            return Err(DataError::dataset(
                "synth",
                format!(
                    "only {} distinct sequences exist for these objects and interactions",
                    out.len()
                ),
            ));
        }
        let want = (config.sequences - out.len()).min(units.len());
        let mut batch: Vec<&(String, Interaction)> = (0..want)
            .map(|i| &units[(next + i) % units.len()])
            .collect();
        next += want;
        batch.sort_by_key(|(object, interaction)| (rank(interaction), object.clone()));
        for (p, (object, interaction)) in batch.into_iter().enumerate() {
            // The subjects in turn; one that has this sequence already passes it on.
            let free = (0..order.len())
                .map(|r| order[(p + r) % order.len()])
                .find_map(|subject| {
                    let name = format!(
                        "Date{:02}_Sub{:02}_{object}{}",
                        subject + 1,
                        subject + 1,
                        interaction.name_suffix()
                    );
                    (!names.contains(&name)).then_some((name, subject))
                });
            match free {
                Some((name, subject)) if out.len() < config.sequences => {
                    names.insert(name.clone());
                    out.push((name, subject, object.clone(), *interaction));
                    idle = 0;
                }
                _ => idle += 1,
            }
        }
    }
    Ok(out)
}

/// `units` (grouped by interaction) in an order whose every prefix follows their mix: each
/// unit's key is its place in its group, shuffled, plus a random fraction, over the group's
/// size, and the units are sorted by key (systematic sampling within each group).
fn stratified(units: Vec<(String, Interaction)>, rng: &mut impl Rng) -> Vec<(String, Interaction)> {
    let mut groups: Vec<Vec<(String, Interaction)>> = Vec::new();
    for unit in units {
        match groups.iter_mut().find(|g| g[0].1 == unit.1) {
            Some(group) => group.push(unit),
            None => groups.push(vec![unit]),
        }
    }
    let mut keyed = Vec::new();
    for mut group in groups {
        shuffle(&mut group, rng);
        let n = group.len() as f64;
        for (j, unit) in group.into_iter().enumerate() {
            keyed.push(((j as f64 + rng.random::<f64>()) / n, unit));
        }
    }
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
    keyed.into_iter().map(|(_, unit)| unit).collect()
}

/// Generates the dataset into `out`, which must be empty or absent; or, with `resume`, a
/// dataset an interrupted run of the same configuration left there, whose finished sequences
/// are kept. `progress` is called once per finished sequence.
pub fn generate(
    config: &SynthConfig,
    out: &Path,
    resume: bool,
    progress: &(dyn Fn() + Sync),
) -> Result<SynthSummary> {
    if config.frames < 30 {
        return Err(DataError::dataset(out, "--frames must be at least 30"));
    }
    let config_path = out.join(CONFIG_FILE);
    if resume {
        let text = std::fs::read_to_string(&config_path).map_err(|e| {
            DataError::dataset(&config_path, format!("cannot resume without it: {e}"))
        })?;
        let earlier: SynthConfig = toml::from_str(&text)
            .map_err(|e| DataError::field(&config_path, "config", format!("malformed: {e}")))?;
        if &earlier != config {
            return Err(DataError::dataset(
                &config_path,
                "cannot resume: the dataset was begun with other settings",
            ));
        }
    } else {
        let occupied = out.exists()
            && std::fs::read_dir(out)
                .map(|mut d| d.next().is_some())
                .unwrap_or(true);
        if occupied {
            return Err(DataError::dataset(
                out,
                "the output folder exists and is not empty",
            ));
        }
        std::fs::create_dir_all(out)
            .map_err(|e| DataError::dataset(out, format!("cannot create it: {e}")))?;
        let text = toml::to_string(config).expect("the config serialises");
        h2oca_io::write_text(&config_path, &text)?;
    }

    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let people = subjects(&mut rng);
    let plan = plan(config, &mut rng)?;
    let cameras: Vec<RigidTransform> = (0..4).map(|k| ring_camera(k, &mut rng)).collect();
    // BEHAVE's world is camera 1's frame.
    let world_from_scene = cameras[1].inverse();

    let bodies = write_bodies(out, config.gendered_bodies)?;
    for person in &people {
        for (k, scene_from_camera) in cameras.iter().enumerate() {
            write_extrinsic(
                &extrinsic_path(out, &person.date, k),
                &world_from_scene.compose(scene_from_camera),
            )?;
        }
    }
    for k in 0..4 {
        write_intrinsics(&intrinsics_path(out, k), &intrinsics(k))?;
    }
    let mut used_objects: Vec<String> = plan.iter().map(|p| p.2.clone()).collect();
    used_objects.sort();
    used_objects.dedup();
    for name in &used_objects {
        let t = objects::template(name).expect("planned objects exist");
        write_template(out, name, &t)?;
    }

    let results: Vec<Result<()>> = plan
        .par_iter()
        .enumerate()
        .map(|(i, (name, subject, object, interaction))| {
            let seed = config
                .seed
                .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                .wrapping_add(i as u64 + 1);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let person = &people[*subject];
            let template = objects::template(object).expect("planned objects exist");
            let written = write_sequence(
                out,
                name,
                person,
                &template,
                *interaction,
                config,
                bodies.get(person.gender)?,
                &cameras,
                &world_from_scene,
                &mut rng,
            );
            progress();
            written
        })
        .collect();
    results.into_iter().collect::<Result<Vec<()>>>()?;

    let names: Vec<String> = plan.iter().map(|p| p.0.clone()).collect();
    let part = |which: &str| -> Vec<String> {
        plan.iter()
            .filter(|p| split_of(&people[p.1].name) == which)
            .map(|p| p.0.clone())
            .collect()
    };
    let (mut train, mut val, test) = (part("train"), part("val"), part("test"));
    if config.behave_split {
        train.append(&mut val);
    }
    write_split(&out.join(SPLIT_FILE), &train, &val, &test)?;
    Ok(SynthSummary {
        frames: names.len() * config.frames,
        sequences: names,
        objects: used_objects,
        train: train.len(),
        val: val.len(),
        test: test.len(),
    })
}

/// The template as BEHAVE ships them: not centred (shifted by an arbitrary offset), binary PLY.
fn write_template(out: &Path, name: &str, t: &ObjectTemplate) -> Result<()> {
    let file = OBJECTS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, f)| *f)
        .expect("a BEHAVE object");
    let path = out.join("objects").join(name).join(file);
    std::fs::create_dir_all(path.parent().expect("has a parent"))
        .map_err(|e| DataError::dataset(out, e.to_string()))?;
    let offset = Vec3::new(0.55, 1.0, 0.15);
    let vertices: Vec<[f64; 3]> = t
        .mesh
        .vertices
        .iter()
        .map(|v| (v + offset).into())
        .collect();
    h2oca_io::ply::write_mesh(&path, &vertices, &t.mesh.faces)?;
    Ok(())
}

/// The folder of the body models a synthetic dataset is written with.
pub const BODY_MODELS_FOLDER: &str = "body_models";

/// Writes the body models that pose the subjects into `out` (see
/// [`SynthConfig::gendered_bodies`]).
fn write_bodies(out: &Path, gendered: bool) -> Result<Bodies> {
    let folder = out.join(BODY_MODELS_FOLDER);
    std::fs::create_dir_all(&folder).map_err(|e| DataError::dataset(&folder, e.to_string()))?;
    if !gendered {
        let model = builtin::model();
        model.save(out.join(BODY_MODEL_FILE))?;
        return Ok(Bodies::one(model));
    }
    for (rest, gender) in [
        (&builtin::MALE_REST, "male"),
        (&builtin::FEMALE_REST, "female"),
    ] {
        let model = builtin::with_rest_shape(rest, &format!("builtin {gender}"));
        model.save(folder.join(format!("SMPLH_{gender}.pkl")))?;
    }
    Bodies::from_folder(&folder)
}

/// The body models a synthetic dataset at `root` was written with.
pub fn bodies(root: &Path) -> Result<Bodies> {
    let one = root.join(BODY_MODEL_FILE);
    if one.is_file() {
        Ok(Bodies::one(BodyModel::from_file(&one)?))
    } else {
        Bodies::from_folder(&root.join(BODY_MODELS_FOLDER))
    }
}

#[allow(clippy::too_many_arguments)]
fn write_sequence(
    out: &Path,
    name: &str,
    person: &Subject,
    template: &ObjectTemplate,
    interaction: Interaction,
    config: &SynthConfig,
    model: &BodyModel,
    cameras: &[RigidTransform],
    world_from_scene: &RigidTransform,
    rng: &mut ChaCha8Rng,
) -> Result<()> {
    let body = Body::new(model, &person.betas);
    // Drawn whether or not it is used, so that the jitter leaves the motion as it is.
    let mut jitter_rng = ChaCha8Rng::seed_from_u64(rng.random());
    let frames: Vec<Frame> = chain::generate(interaction, &body, template, config.frames, rng);
    let j0 = body.shaped.joints[0];
    let times = frame_names_30fps(3000, frames.len());

    let noise = config.noise.map(|n| Drift::new(n, rng));
    let mut poses = Vec::with_capacity(frames.len() * 156);
    let (mut trans, mut angles, mut positions) = (Vec::new(), Vec::new(), Vec::new());
    let mut occlusion = Vec::with_capacity(frames.len() * cameras.len());
    let mut contact = Vec::with_capacity(frames.len());
    let mut depth: Vec<DepthCamera> = cameras
        .iter()
        .enumerate()
        .map(|(k, c)| DepthCamera::new(c, &intrinsics(k), 0.125))
        .collect();
    let step = (template.mesh.vertices.len() / 300).max(1);
    for (t, f) in frames.iter().enumerate() {
        let (mut pose72, mut tr) = f.pose.params(&body);
        // Occlusion from the clean body.
        let posed = model.pose(&body.shaped, &pose72, &tr)?;
        let object_points: Vec<Vec3> = template
            .mesh
            .vertices
            .iter()
            .step_by(step)
            .map(|v| f.object.apply(v))
            .collect();
        for cam in depth.iter_mut() {
            cam.draw(&posed.vertices, &model.faces);
            occlusion.push(cam.hidden_fraction(&object_points) as f32);
        }
        contact.push(f.contact as u8);
        if let Some(jitter) = &config.fit_jitter {
            jitter.apply_human(&mut pose72, &mut tr, &mut jitter_rng);
        }
        if let Some(drift) = &noise {
            drift.apply(t, &mut pose72, &mut tr, rng);
        }
        // Into BEHAVE's world frame, root about J0.
        let root = Vec3::new(pose72[0], pose72[1], pose72[2]);
        let (root_w, trans_w) = move_human(&root, &tr, &j0, world_from_scene);
        pose72[..3].copy_from_slice(root_w.as_slice());
        let smplh = h2oca_body::skeleton::smpl_pose_to_smplh(&pose72)?;
        poses.extend(smplh);
        trans.push(trans_w);
        let mut object_w = world_from_scene.compose(&f.object);
        if let Some(jitter) = &config.fit_jitter {
            object_w = jitter.apply_object(&object_w, &mut jitter_rng);
        }
        angles.push(object_w.axis_angle());
        positions.push(object_w.translation);
    }
    let dir = out.join(PARAMS_DIR).join(name);
    let betas = vec![person.betas; frames.len()];
    write_smpl_fit_all(
        &dir.join(crate::sequence::SMPL_FILE),
        &times,
        &poses,
        &betas,
        &trans,
    )?;
    write_object_fit_all(
        &dir.join(crate::sequence::OBJECT_FILE),
        &times,
        &angles,
        &positions,
    )?;
    write_info(
        &dir.join(crate::sequence::INFO_FILE),
        template.name,
        person.gender,
    )?;
    let mut w = NpzWriter::new(true);
    w.add_strings("frame_times", &[times.len()], &times);
    w.add("occlusion", &[frames.len(), cameras.len()], &occlusion);
    w.add("contact", &[frames.len()], &contact);
    // The scene's floor (y = 0) in the world: height = up . p + d.
    let scene_from_world = world_from_scene.inverse();
    let up = scene_from_world.rotation.transpose() * Vec3::y();
    let d = scene_from_world.translation.y;
    w.add("floor", &[4], &[up.x, up.y, up.z, d]);
    w.write(&dir.join(ANNOTATIONS_FILE))?;
    Ok(())
}
