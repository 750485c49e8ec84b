//! Triangle meshes from PLY (every flavour BEHAVE ships) and OBJ, vertex order kept.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use h2oca_geometry::Vec3;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};

use crate::{DataError, Result};

/// A triangle mesh: vertices in file order, polygons fanned into triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<Vec3>,
    pub faces: Vec<[u32; 3]>,
}

impl Mesh {
    /// The arithmetic mean of the vertices (BEHAVE's template centre).
    pub fn vertex_mean(&self) -> Vec3 {
        self.vertices.iter().sum::<Vec3>() / self.vertices.len().max(1) as f64
    }

    fn check(self, path: &Path) -> Result<Self> {
        if self.vertices.is_empty() {
            return Err(DataError::field(path, "vertex", "the mesh has no vertices"));
        }
        if self
            .vertices
            .iter()
            .any(|v| !v.iter().all(|c| c.is_finite()))
        {
            return Err(DataError::field(
                path,
                "vertex",
                "holds NaN or infinite coordinates",
            ));
        }
        let n = self.vertices.len();
        if let Some(f) = self
            .faces
            .iter()
            .find(|f| f.iter().any(|&i| i as usize >= n))
        {
            return Err(DataError::field(
                path,
                "face",
                format!("face {f:?} indexes past the {n} vertices"),
            ));
        }
        Ok(self)
    }
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(x) => x.into(),
        Property::UChar(x) => x.into(),
        Property::Short(x) => x.into(),
        Property::UShort(x) => x.into(),
        Property::Int(x) => x.into(),
        Property::UInt(x) => x.into(),
        Property::Float(x) => x.into(),
        Property::Double(x) => x,
        _ => return None,
    })
}

fn index_list(p: &Property) -> Option<Vec<i64>> {
    fn widen<T: Copy + Into<i64>>(v: &[T]) -> Vec<i64> {
        v.iter().map(|&x| x.into()).collect()
    }
    Some(match p {
        Property::ListChar(v) => widen(v),
        Property::ListUChar(v) => widen(v),
        Property::ListShort(v) => widen(v),
        Property::ListUShort(v) => widen(v),
        Property::ListInt(v) => widen(v),
        Property::ListUInt(v) => widen(v),
        _ => return None,
    })
}

/// Fans a polygon into triangles, rejecting negative indices.
fn fan(path: &Path, polygon: &[i64], faces: &mut Vec<[u32; 3]>) -> Result<()> {
    if polygon.len() < 3 || polygon.iter().any(|&i| i < 0 || i > u32::MAX as i64) {
        return Err(DataError::field(
            path,
            "face",
            format!("polygon {polygon:?} is not a list of at least 3 vertex indices"),
        ));
    }
    for k in 1..polygon.len() - 1 {
        faces.push([polygon[0] as u32, polygon[k] as u32, polygon[k + 1] as u32]);
    }
    Ok(())
}

/// Reads a PLY mesh: ASCII or binary (either endianness), positions `x y z` of any numeric
/// type, any other vertex properties ignored, faces from `vertex_indices` (or `vertex_index`)
/// lists of any integer type.
pub fn read_ply(path: &Path) -> Result<Mesh> {
    let file = File::open(path).map_err(|e| DataError::dataset(path, e.to_string()))?;
    let mut reader = BufReader::new(file);
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut reader)
        .map_err(|e| DataError::field(path, "PLY", format!("not a readable PLY file: {e}")))?;
    let vertices = ply
        .payload
        .get("vertex")
        .ok_or_else(|| DataError::field(path, "vertex", "the file has no `vertex` element"))?;
    let mut mesh = Mesh {
        vertices: Vec::with_capacity(vertices.len()),
        faces: Vec::new(),
    };
    for (i, v) in vertices.iter().enumerate() {
        let mut xyz = [0.0; 3];
        for (c, name) in ["x", "y", "z"].iter().enumerate() {
            xyz[c] = v.get(*name).and_then(scalar).ok_or_else(|| {
                DataError::field(
                    path,
                    format!("vertex {i} `{name}`"),
                    "missing or not a number",
                )
            })?;
        }
        mesh.vertices.push(Vec3::from(xyz));
    }
    if let Some(faces) = ply.payload.get("face") {
        for (i, f) in faces.iter().enumerate() {
            let list = ["vertex_indices", "vertex_index"]
                .iter()
                .find_map(|k| f.get(*k))
                .and_then(index_list)
                .ok_or_else(|| {
                    DataError::field(
                        path,
                        format!("face {i}"),
                        "no integer `vertex_indices` list",
                    )
                })?;
            fan(path, &list, &mut mesh.faces)?;
        }
    }
    mesh.check(path)
}

/// Reads an OBJ mesh (all its objects, in file order).
pub fn read_obj(path: &Path) -> Result<Mesh> {
    let options = tobj::LoadOptions {
        triangulate: true,
        ..Default::default()
    };
    let file = File::open(path).map_err(|e| DataError::dataset(path, e.to_string()))?;
    // Materials are not read: only geometry is used, and an `mtllib` line may name any file.
    let no_materials = |_: &Path| Err(tobj::LoadError::OpenFileFailed);
    let (models, _) = tobj::load_obj_buf(&mut BufReader::new(file), &options, no_materials)
        .map_err(|e| DataError::field(path, "OBJ", format!("not a readable OBJ file: {e}")))?;
    let mut mesh = Mesh {
        vertices: Vec::new(),
        faces: Vec::new(),
    };
    for model in models {
        let base = mesh.vertices.len() as u32;
        mesh.vertices.extend(
            model
                .mesh
                .positions
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2])),
        );
        mesh.faces.extend(
            model
                .mesh
                .indices
                .chunks_exact(3)
                .map(|c| [base + c[0], base + c[1], base + c[2]]),
        );
    }
    mesh.check(path)
}

/// Reads a mesh by its extension (`.ply` or `.obj`).
pub fn read_mesh(path: &Path) -> Result<Mesh> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("ply") => read_ply(path),
        Some("obj") => read_obj(path),
        _ => Err(DataError::dataset(path, "expected a .ply or .obj mesh")),
    }
}
