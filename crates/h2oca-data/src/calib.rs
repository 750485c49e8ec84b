//! Camera calibrations: `calibs/<Date>/config/<k>/config.json` (camera k to world) and
//! `calibs/intrinsics/<k>/calibration.json` (colour intrinsics and distortion).

use std::path::{Path, PathBuf};

use h2oca_geometry::{Mat3, RigidTransform, Vec3, rotation};
use serde::{Deserialize, Serialize};

use crate::{DataError, Problem, Result};

/// BEHAVE's four Kinects.
pub const CAMERAS: usize = 4;

/// Colour-camera intrinsics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// OpenCV distortion `k1, k2, p1, p2, k3, k4, k5, k6` (`opencv[4..]` of the file), possibly
    /// empty.
    pub distortion: Vec<f64>,
}

/// One camera of a capture.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub index: usize,
    /// `p_world = R p_camera + t`, as `config.json` stores it.
    pub world_from_camera: RigidTransform,
    pub intrinsics: Option<Intrinsics>,
}

/// The cameras of one capture date.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraRig {
    pub cameras: Vec<Camera>,
    /// False when the dataset had no calibration and the world frame stands in as camera 0.
    pub calibrated: bool,
}

impl CameraRig {
    /// The world frame as the only camera.
    pub fn world_only() -> Self {
        Self {
            cameras: vec![Camera {
                index: 0,
                world_from_camera: RigidTransform::identity(),
                intrinsics: None,
            }],
            calibrated: false,
        }
    }

    pub fn camera(&self, index: usize) -> Option<&Camera> {
        self.cameras.iter().find(|c| c.index == index)
    }
}

/// Which of a date's cameras view each sequence.
///
/// A recording's cameras see the same motion: in the built-in dataset the recursive scores of
/// a sequence's four cameras agree to 1e-12 in the median sequence, and 90 % of the scores'
/// variance is between sequences. So one camera of each of four times the sequences costs
/// what four cameras of each did, and trains and scores on four times the motions.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(try_from = "CamerasText", into = "CamerasText")]
pub enum Cameras {
    /// Every camera of the date.
    #[default]
    All,
    /// These cameras, those of them the date has.
    Only(Vec<usize>),
    /// One camera a sequence, taken by a hash of its name (the same in every run).
    OnePerSequence,
}

/// How [`Cameras`] are written: a list of indices, or `"all"` / `"one-per-sequence"`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(
    untagged,
    expecting = "a list of camera indices, \"all\" or \"one-per-sequence\""
)]
enum CamerasText {
    Indices(Vec<usize>),
    Rule(String),
}

impl TryFrom<CamerasText> for Cameras {
    type Error = String;

    fn try_from(text: CamerasText) -> std::result::Result<Self, String> {
        match text {
            CamerasText::Indices(indices) => Ok(Self::Only(indices)),
            CamerasText::Rule(rule) => rule.parse(),
        }
    }
}

impl From<Cameras> for CamerasText {
    fn from(cameras: Cameras) -> Self {
        match cameras {
            Cameras::Only(indices) => Self::Indices(indices),
            rule => Self::Rule(rule.to_string()),
        }
    }
}

impl std::str::FromStr for Cameras {
    type Err = String;

    /// `all`, `one-per-sequence`, or comma-separated indices (`0,2`).
    fn from_str(text: &str) -> std::result::Result<Self, String> {
        match text.trim() {
            "all" => Ok(Self::All),
            "one-per-sequence" => Ok(Self::OnePerSequence),
            list => list
                .split(',')
                .map(|k| k.trim().parse::<usize>())
                .collect::<std::result::Result<Vec<_>, _>>()
                .map(Self::Only)
                .map_err(|_| {
                    format!(
                        "cameras `{text}`: expected comma-separated camera indices (`0,2`), \
                         `all` or `one-per-sequence`"
                    )
                }),
        }
    }
}

impl std::fmt::Display for Cameras {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::All => f.write_str("all"),
            Self::OnePerSequence => f.write_str("one-per-sequence"),
            Self::Only(indices) => {
                let indices: Vec<String> = indices.iter().map(usize::to_string).collect();
                f.write_str(&indices.join(","))
            }
        }
    }
}

impl Cameras {
    /// The cameras of `rig` that view sequence `name`.
    pub fn of(&self, name: &str, rig: &CameraRig) -> Vec<Camera> {
        match self {
            Self::All => rig.cameras.clone(),
            Self::Only(wanted) => rig
                .cameras
                .iter()
                .filter(|c| wanted.contains(&c.index))
                .cloned()
                .collect(),
            Self::OnePerSequence => {
                let hash = crate::human_noise::name_hash(name);
                rig.cameras
                    .get((hash % rig.cameras.len().max(1) as u64) as usize)
                    .cloned()
                    .into_iter()
                    .collect()
            }
        }
    }
}

fn read_json(path: &Path) -> Result<serde_json::Value> {
    let text =
        std::fs::read_to_string(path).map_err(|e| DataError::dataset(path, e.to_string()))?;
    serde_json::from_str(&text)
        .map_err(|e| DataError::field(path, "JSON", format!("malformed: {e}")))
}

fn numbers(path: &Path, value: &serde_json::Value, field: &str, n: usize) -> Result<Vec<f64>> {
    let bad = || {
        DataError::field(
            path,
            field,
            format!("expected a list of {n} finite numbers"),
        )
    };
    let list = value
        .get(field)
        .and_then(|v| v.as_array())
        .ok_or_else(bad)?;
    let out: Vec<f64> = list
        .iter()
        .filter_map(|x| x.as_f64())
        .filter(|x| x.is_finite())
        .collect();
    if out.len() == n && list.len() == n {
        Ok(out)
    } else {
        Err(bad())
    }
}

/// Reads `config.json`: `rotation` (9 numbers, row-major) and `translation` (3), camera to
/// world. The rotation must be orthonormal with determinant 1 (to 1e-4).
pub fn read_extrinsic(path: &Path) -> Result<RigidTransform> {
    let json = read_json(path)?;
    let r = numbers(path, &json, "rotation", 9)?;
    let t = numbers(path, &json, "translation", 3)?;
    let rotation = Mat3::from_row_slice(&r);
    if !rotation::is_rotation(&rotation, 1e-4) {
        return Err(DataError::field(
            path,
            "rotation",
            "is not a rotation matrix (orthonormal, determinant 1)",
        ));
    }
    Ok(RigidTransform::new(rotation, Vec3::new(t[0], t[1], t[2])))
}

/// Reads the colour intrinsics of `calibration.json`: `color.{width, height, fx, fy, cx, cy}`
/// and the distortion `color.opencv[4..]` (or the named `k1, k2, p1, p2, k3` when `opencv` is
/// absent).
pub fn read_intrinsics(path: &Path) -> Result<Intrinsics> {
    let json = read_json(path)?;
    let color = json
        .get("color")
        .ok_or_else(|| DataError::field(path, "color", "missing"))?;
    let number = |key: &str| {
        color
            .get(key)
            .and_then(|v| v.as_f64())
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                DataError::field(
                    path,
                    format!("color.{key}"),
                    "missing or not a finite number",
                )
            })
    };
    let size = |key: &str| {
        let x = number(key)?;
        if x >= 1.0 && x.fract() == 0.0 && x <= 65535.0 {
            Ok(x as u32)
        } else {
            Err(DataError::field(
                path,
                format!("color.{key}"),
                "expected a positive whole number of pixels",
            ))
        }
    };
    let distortion = match color.get("opencv").and_then(|v| v.as_array()) {
        Some(list) => list.iter().skip(4).filter_map(|x| x.as_f64()).collect(),
        None => ["k1", "k2", "p1", "p2", "k3"]
            .iter()
            .map(|k| color.get(*k).and_then(|v| v.as_f64()).unwrap_or(0.0))
            .collect(),
    };
    let intrinsics = Intrinsics {
        width: size("width")?,
        height: size("height")?,
        fx: number("fx")?,
        fy: number("fy")?,
        cx: number("cx")?,
        cy: number("cy")?,
        distortion,
    };
    if intrinsics.fx <= 0.0 || intrinsics.fy <= 0.0 {
        return Err(DataError::field(
            path,
            "color.fx/fy",
            "focal lengths must be positive",
        ));
    }
    Ok(intrinsics)
}

/// Where a date's calibration files are.
pub fn extrinsic_path(root: &Path, date: &str, k: usize) -> PathBuf {
    root.join("calibs")
        .join(date)
        .join("config")
        .join(k.to_string())
        .join("config.json")
}

pub fn intrinsics_path(root: &Path, k: usize) -> PathBuf {
    root.join("calibs")
        .join("intrinsics")
        .join(k.to_string())
        .join("calibration.json")
}

/// The rig of capture `date`: every camera `k` whose `config.json` exists (intrinsics where
/// present). With no calibration at all for the date, the world frame is the only camera and
/// a problem says so. A calibration file that exists but is broken is an error.
pub fn load_rig(root: &Path, date: &str, problems: &mut Vec<Problem>) -> Result<CameraRig> {
    let mut cameras = Vec::new();
    for k in 0..CAMERAS {
        let path = extrinsic_path(root, date, k);
        if !path.exists() {
            continue;
        }
        let world_from_camera = read_extrinsic(&path)?;
        let ipath = intrinsics_path(root, k);
        let intrinsics = if ipath.exists() {
            Some(read_intrinsics(&ipath)?)
        } else {
            problems.push(Problem::new(
                None,
                format!("{}: missing; camera {k} has no intrinsics", ipath.display()),
            ));
            None
        };
        cameras.push(Camera {
            index: k,
            world_from_camera,
            intrinsics,
        });
    }
    if cameras.is_empty() {
        problems.push(Problem::new(
            None,
            format!(
                "no calibration for {date} under {}: the world frame is the only camera (0)",
                root.join("calibs").display()
            ),
        ));
        return Ok(CameraRig::world_only());
    }
    Ok(CameraRig {
        cameras,
        calibrated: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rig(indices: &[usize]) -> CameraRig {
        CameraRig {
            cameras: indices
                .iter()
                .map(|&index| Camera {
                    index,
                    world_from_camera: RigidTransform::identity(),
                    intrinsics: None,
                })
                .collect(),
            calibrated: true,
        }
    }

    fn indices(cameras: &Cameras, name: &str, rig: &CameraRig) -> Vec<usize> {
        cameras.of(name, rig).iter().map(|c| c.index).collect()
    }

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Config {
        #[serde(default)]
        cameras: Cameras,
    }

    #[test]
    fn cameras_are_written_and_read_back_in_toml_and_on_the_command_line() {
        for cameras in [
            Cameras::All,
            Cameras::OnePerSequence,
            Cameras::Only(vec![0, 2]),
        ] {
            let config = Config {
                cameras: cameras.clone(),
            };
            let text = toml::to_string(&config).unwrap();
            assert_eq!(toml::from_str::<Config>(&text).unwrap(), config, "{text}");
            assert_eq!(cameras.to_string().parse::<Cameras>().unwrap(), cameras);
        }
        assert_eq!(
            toml::from_str::<Config>("").unwrap().cameras,
            Cameras::All,
            "a configuration without cameras (as earlier runs wrote) uses them all"
        );
        assert_eq!(" 3 ".parse::<Cameras>().unwrap(), Cameras::Only(vec![3]));
    }

    #[test]
    fn a_malformed_camera_choice_says_what_is_expected() {
        let err = "1,x".parse::<Cameras>().unwrap_err();
        assert!(
            err.contains("`1,x`") && err.contains("one-per-sequence"),
            "{err}"
        );
        let err = toml::from_str::<Config>("cameras = \"some\"").unwrap_err();
        assert!(err.to_string().contains("one-per-sequence"), "{err}");
        let err = toml::from_str::<Config>("cameras = 3").unwrap_err();
        assert!(err.to_string().contains("camera indices"), "{err}");
    }

    #[test]
    fn one_camera_per_sequence_is_stable_and_spread_over_the_rig() {
        let four = rig(&[0, 1, 2, 3]);
        let mut used = [0usize; 4];
        for k in 0..200 {
            let name = format!("Date01_Sub01_box{k}");
            let chosen = indices(&Cameras::OnePerSequence, &name, &four);
            assert_eq!(chosen.len(), 1, "{name}");
            assert_eq!(chosen, indices(&Cameras::OnePerSequence, &name, &four));
            used[chosen[0]] += 1;
        }
        assert!(used.iter().all(|&n| n >= 30), "{used:?}");
        // FNV-1a of the name, fixed so that runs read the same camera on every platform.
        assert_eq!(indices(&Cameras::OnePerSequence, "a", &four), vec![0]);
        assert_eq!(indices(&Cameras::OnePerSequence, "b", &four), vec![1]);
        assert!(Cameras::OnePerSequence.of("a", &rig(&[])).is_empty());
    }

    #[test]
    fn listed_cameras_keep_those_the_rig_has() {
        let rig = rig(&[1, 2, 3]);
        assert_eq!(indices(&Cameras::Only(vec![0, 2]), "s", &rig), vec![2]);
        assert_eq!(indices(&Cameras::All, "s", &rig), vec![1, 2, 3]);
    }
}
