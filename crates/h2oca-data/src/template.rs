//! Object templates: BEHAVE's simplified registration meshes, centred by their vertex mean.

use std::path::{Path, PathBuf};

use h2oca_geometry::{RigidTransform, Vec3};

use crate::mesh::{Mesh, read_mesh};
use crate::{DataError, Result};

/// BEHAVE's 20 objects with the file name of each one's simplified registration template.
pub const OBJECTS: [(&str, &str); 20] = [
    ("backpack", "backpack_f1000.ply"),
    ("basketball", "basketball_f1000.ply"),
    ("boxlarge", "boxlarge_f1000.ply"),
    ("boxlong", "boxlong_f1000.ply"),
    ("boxmedium", "boxmedium_f1000.ply"),
    ("boxsmall", "boxsmall_f1000.ply"),
    ("boxtiny", "boxtiny_f1000.ply"),
    ("chairblack", "chairblack_f2500.ply"),
    ("chairwood", "chairwood_f2500.ply"),
    ("keyboard", "keyboard_f1000.ply"),
    ("monitor", "monitor_closed_f1000.ply"),
    ("plasticcontainer", "plasticcontainer_f1000.ply"),
    ("stool", "stool_f1000.ply"),
    ("suitcase", "suitcase_f1000.ply"),
    ("tablesmall", "tablesmall_f1000.ply"),
    ("tablesquare", "tablesquare_f2000.ply"),
    ("toolbox", "toolbox_f1000.ply"),
    ("trashbin", "trashbin_f1000.ply"),
    ("yogaball", "yogaball_f1000.ply"),
    ("yogamat", "yogamat_f1000.ply"),
];

/// Whether `name` is one of BEHAVE's objects.
pub fn is_known_object(name: &str) -> bool {
    OBJECTS.iter().any(|(n, _)| *n == name)
}

/// A posable object template.
#[derive(Debug, Clone, PartialEq)]
pub struct Template {
    pub name: String,
    pub path: PathBuf,
    /// The mesh as stored (not centred), vertex order kept.
    pub mesh: Mesh,
    /// The vertex mean subtracted before posing.
    pub centre: Vec3,
}

impl Template {
    pub fn from_mesh(name: &str, path: PathBuf, mesh: Mesh) -> Self {
        let centre = mesh.vertex_mean();
        Self {
            name: name.into(),
            path,
            mesh,
            centre,
        }
    }

    /// The template in its canonical frame: `v - centre`.
    pub fn centred(&self) -> Vec<Vec3> {
        self.mesh.vertices.iter().map(|v| v - self.centre).collect()
    }

    /// The template posed by an object pose: `R (v - centre) + t`.
    pub fn posed(&self, pose: &RigidTransform) -> Vec<Vec3> {
        self.mesh
            .vertices
            .iter()
            .map(|v| pose.apply(&(v - self.centre)))
            .collect()
    }
}

/// The template file of `name` under `objects_dir/<name>/`: BEHAVE's own file name when it is
/// there, otherwise the one `*_f<digits>.ply` in the folder (the first by name when several).
pub fn find_template(objects_dir: &Path, name: &str) -> Result<PathBuf> {
    let dir = objects_dir.join(name);
    if let Some((_, file)) = OBJECTS.iter().find(|(n, _)| *n == name) {
        let known = dir.join(file);
        if known.is_file() {
            return Ok(known);
        }
    }
    let mut candidates: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| {
            DataError::dataset(&dir, format!("no template folder for object `{name}`: {e}"))
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_stem()
                .and_then(|s| s.to_str())
                .and_then(|s| s.rsplit_once("_f"))
                .is_some_and(|(_, n)| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()))
                && p.extension().is_some_and(|e| e.eq_ignore_ascii_case("ply"))
        })
        .collect();
    candidates.sort();
    candidates.into_iter().next().ok_or_else(|| {
        DataError::dataset(
            &dir,
            format!("no simplified template `{name}_fNNNN.ply` for object `{name}`"),
        )
    })
}

/// Loads the template of `name` from `objects_dir`.
pub fn load_template(objects_dir: &Path, name: &str) -> Result<Template> {
    let path = find_template(objects_dir, name)?;
    let mesh = read_mesh(&path)?;
    Ok(Template::from_mesh(name, path, mesh))
}
