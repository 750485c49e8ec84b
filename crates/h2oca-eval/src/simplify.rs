//! Templates simplified to a vertex budget for the metrics (the thesis scores 1500 vertices):
//! meshoptimizer's quadric-error simplification, then only the vertices still in use, in their
//! original order.

use h2oca_geometry::Vec3;

/// `vertices` and `faces` reduced to at most `max_vertices` vertices (unchanged when already
/// within the budget).
pub fn simplify_to(
    vertices: &[Vec3],
    faces: &[[u32; 3]],
    max_vertices: usize,
) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    if vertices.len() <= max_vertices || faces.is_empty() {
        return (vertices.to_vec(), faces.to_vec());
    }
    let positions: Vec<[f32; 3]> = vertices
        .iter()
        .map(|v| [v.x as f32, v.y as f32, v.z as f32])
        .collect();
    let indices: Vec<u32> = faces.iter().flatten().copied().collect();
    // A closed mesh has about twice as many faces as vertices: aim at 6 indices per vertex,
    // then tighten until the budget holds.
    let mut target = (max_vertices * 6).min(indices.len());
    loop {
        let kept = meshopt::simplify_decoder(
            &indices,
            &positions,
            target,
            f32::MAX,
            meshopt::SimplifyOptions::None,
            None,
        );
        let (v, f) = compact(vertices, &kept);
        if v.len() <= max_vertices || target <= 3 {
            return (v, f);
        }
        target = (target as f64 * max_vertices as f64 / v.len() as f64 * 0.97) as usize / 3 * 3;
    }
}

/// The vertices `indices` use, in their original order, and the faces renumbered to them.
fn compact(vertices: &[Vec3], indices: &[u32]) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut used = vec![false; vertices.len()];
    for &i in indices {
        used[i as usize] = true;
    }
    let mut new_index = vec![u32::MAX; vertices.len()];
    let mut kept = Vec::new();
    for (i, v) in vertices.iter().enumerate() {
        if used[i] {
            new_index[i] = kept.len() as u32;
            kept.push(*v);
        }
    }
    let faces = indices
        .chunks_exact(3)
        .map(|f| {
            [
                new_index[f[0] as usize],
                new_index[f[1] as usize],
                new_index[f[2] as usize],
            ]
        })
        .collect();
    (kept, faces)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A UV sphere of `rings x segments` quads.
    fn sphere(rings: u32, segments: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let mut v = vec![Vec3::new(0.0, 0.0, 1.0)];
        for r in 1..rings {
            let th = std::f64::consts::PI * r as f64 / rings as f64;
            for s in 0..segments {
                let ph = std::f64::consts::TAU * s as f64 / segments as f64;
                v.push(Vec3::new(
                    th.sin() * ph.cos(),
                    th.sin() * ph.sin(),
                    th.cos(),
                ));
            }
        }
        v.push(Vec3::new(0.0, 0.0, -1.0));
        let at = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
        let south = v.len() as u32 - 1;
        let mut f = Vec::new();
        for s in 0..segments {
            f.push([0, at(1, s), at(1, s + 1)]);
            f.push([south, at(rings - 1, s + 1), at(rings - 1, s)]);
            for r in 1..rings - 1 {
                f.push([at(r, s), at(r + 1, s), at(r + 1, s + 1)]);
                f.push([at(r, s), at(r + 1, s + 1), at(r, s + 1)]);
            }
        }
        (v, f)
    }

    #[test]
    fn a_dense_sphere_comes_down_to_the_budget_and_keeps_its_shape() {
        let (v, f) = sphere(60, 80);
        assert!(v.len() > 4000);
        let (sv, sf) = simplify_to(&v, &f, 1500);
        assert!(sv.len() <= 1500 && sv.len() > 1000, "{} vertices", sv.len());
        assert!(sf.iter().flatten().all(|&i| (i as usize) < sv.len()));
        // Every kept vertex is an original one, still on the unit sphere.
        assert!(sv.iter().all(|p| (p.norm() - 1.0).abs() < 1e-12));
        let (same, _) = simplify_to(&sv, &sf, 1500);
        assert_eq!(same, sv);
    }
}
