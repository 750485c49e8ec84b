//! Procedural templates for BEHAVE's 20 objects, of realistic size and shape, built from closed
//! primitives (subdivided boxes, cylinders, spheres).
//!
//! Each template is made in its own upright frame (y up, +z its front), then centred by its
//! vertex mean, which is the frame BEHAVE's poses refer to. `bottom` is how far the base lies
//! below that centre, so an object resting on the floor has its centre at height `bottom`.

use std::f64::consts::{PI, TAU};

use h2oca_geometry::Vec3;

use crate::mesh::Mesh;

/// How a person handles an object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Handling {
    /// Gripped with both hands on its sides (boxes, suitcase, toolbox, ...).
    TwoHands,
    /// Held in one hand (keyboard, basketball, ...).
    OneHand,
    /// Sat on (chairs, stool).
    Seat,
    /// Leant on, too big to lift (tables).
    Support,
    /// Worn on the back.
    Back,
}

/// A generated template.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectTemplate {
    pub name: &'static str,
    /// Centred by the vertex mean.
    pub mesh: Mesh,
    /// Half extents of the bounding box (metres) in the centred frame.
    pub half_extent: Vec3,
    /// The bounding box centre in the centred frame.
    pub box_centre: Vec3,
    pub handling: Handling,
}

impl ObjectTemplate {
    /// Height of the centre above the floor when the object stands upright on it.
    pub fn bottom(&self) -> f64 {
        self.half_extent.y - self.box_centre.y
    }

    /// Height of its top surface above the centre.
    pub fn top(&self) -> f64 {
        self.box_centre.y + self.half_extent.y
    }
}

#[derive(Default)]
struct Builder {
    vertices: Vec<Vec3>,
    faces: Vec<[u32; 3]>,
}

impl Builder {
    fn quad(&mut self, a: u32, b: u32, c: u32, d: u32) {
        self.faces.push([a, b, c]);
        self.faces.push([a, c, d]);
    }

    /// An axis-aligned box centred at `c` with half sizes `h`, each face an `n x n` grid
    /// (shared edges welded), outward-facing.
    fn cuboid(&mut self, c: Vec3, h: Vec3, n: usize) {
        let base = self.vertices.len() as u32;
        let mut index = std::collections::HashMap::new();
        let mut vertex = |b: &mut Builder, ijk: [usize; 3]| -> u32 {
            *index.entry(ijk).or_insert_with(|| {
                let p = Vec3::new(
                    c.x + h.x * (2.0 * ijk[0] as f64 / n as f64 - 1.0),
                    c.y + h.y * (2.0 * ijk[1] as f64 / n as f64 - 1.0),
                    c.z + h.z * (2.0 * ijk[2] as f64 / n as f64 - 1.0),
                );
                b.vertices.push(p);
                b.vertices.len() as u32 - 1
            })
        };
        // For each face: the fixed axis, its value (0 or n), and the two running axes ordered
        // so that (u x v) points outward.
        let faces = [
            (0, n, 1, 2),
            (0, 0, 2, 1),
            (1, n, 2, 0),
            (1, 0, 0, 2),
            (2, n, 0, 1),
            (2, 0, 1, 0),
        ];
        for (axis, value, u, v) in faces {
            for i in 0..n {
                for j in 0..n {
                    let at = |di: usize, dj: usize| {
                        let mut ijk = [0; 3];
                        ijk[axis] = value;
                        ijk[u] = i + di;
                        ijk[v] = j + dj;
                        ijk
                    };
                    let q = [at(0, 0), at(1, 0), at(1, 1), at(0, 1)].map(|k| vertex(self, k));
                    self.quad(q[0], q[1], q[2], q[3]);
                }
            }
        }
        debug_assert!(self.vertices.len() as u32 > base);
    }

    /// A closed cylinder along y, centred at `c`, radius `r`, half height `h`, `k` around and
    /// `rings` rows of side vertices, capped by fans.
    fn cylinder(&mut self, c: Vec3, r: f64, h: f64, k: usize, rings: usize) {
        let base = self.vertices.len() as u32;
        for i in 0..rings {
            let y = c.y - h + 2.0 * h * i as f64 / (rings - 1) as f64;
            for j in 0..k {
                let a = TAU * j as f64 / k as f64;
                self.vertices
                    .push(Vec3::new(c.x + r * a.cos(), y, c.z - r * a.sin()));
            }
        }
        let at = |i: usize, j: usize| base + (i * k + j % k) as u32;
        for i in 0..rings - 1 {
            for j in 0..k {
                self.quad(at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
            }
        }
        let bottom = self.vertices.len() as u32;
        self.vertices.push(Vec3::new(c.x, c.y - h, c.z));
        self.vertices.push(Vec3::new(c.x, c.y + h, c.z));
        for j in 0..k {
            self.faces.push([bottom, at(0, j + 1), at(0, j)]);
            self.faces
                .push([bottom + 1, at(rings - 1, j), at(rings - 1, j + 1)]);
        }
    }

    /// A UV sphere centred at `c` with radii `r` (an ellipsoid), `k` around and `rings`
    /// latitude rows.
    fn sphere(&mut self, c: Vec3, r: Vec3, k: usize, rings: usize) {
        let base = self.vertices.len() as u32;
        self.vertices.push(c - Vec3::new(0.0, r.y, 0.0));
        for i in 1..rings {
            let phi = PI * i as f64 / rings as f64;
            for j in 0..k {
                let a = TAU * j as f64 / k as f64;
                self.vertices.push(
                    c + Vec3::new(
                        r.x * phi.sin() * a.cos(),
                        -r.y * phi.cos(),
                        -r.z * phi.sin() * a.sin(),
                    ),
                );
            }
        }
        self.vertices.push(c + Vec3::new(0.0, r.y, 0.0));
        let top = self.vertices.len() as u32 - 1;
        let at = |i: usize, j: usize| base + 1 + ((i - 1) * k + j % k) as u32;
        for j in 0..k {
            self.faces.push([base, at(1, j + 1), at(1, j)]);
            self.faces
                .push([top, at(rings - 1, j), at(rings - 1, j + 1)]);
        }
        for i in 1..rings - 1 {
            for j in 0..k {
                self.quad(at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
            }
        }
    }

    fn finish(self, name: &'static str, handling: Handling) -> ObjectTemplate {
        let mean = self.vertices.iter().sum::<Vec3>() / self.vertices.len() as f64;
        let vertices: Vec<Vec3> = self.vertices.iter().map(|v| v - mean).collect();
        let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
        for v in &vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        ObjectTemplate {
            name,
            mesh: Mesh {
                vertices,
                faces: self.faces,
            },
            half_extent: (hi - lo) / 2.0,
            box_centre: (hi + lo) / 2.0,
            handling,
        }
    }
}

fn v(x: f64, y: f64, z: f64) -> Vec3 {
    Vec3::new(x, y, z)
}

/// A box of full size `size` standing on y = 0.
fn boxy(name: &'static str, size: Vec3, n: usize, handling: Handling) -> ObjectTemplate {
    let mut b = Builder::default();
    b.cuboid(v(0.0, size.y / 2.0, 0.0), size / 2.0, n);
    b.finish(name, handling)
}

/// A seat on `legs` legs at the corners of a square of half side `s`, seat height `h`, with an
/// optional back of height `back`.
fn seat(name: &'static str, s: f64, h: f64, back: Option<f64>, round: bool) -> ObjectTemplate {
    let mut b = Builder::default();
    if round {
        b.cylinder(v(0.0, h - 0.02, 0.0), s, 0.02, 24, 3);
        for k in 0..3 {
            let a = TAU * k as f64 / 3.0;
            b.cylinder(
                v(0.7 * s * a.cos(), (h - 0.04) / 2.0, 0.7 * s * a.sin()),
                0.02,
                (h - 0.04) / 2.0,
                8,
                6,
            );
        }
    } else {
        b.cuboid(v(0.0, h - 0.025, 0.0), v(s, 0.025, s), 6);
        for (x, z) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let leg = v(x * (s - 0.03), (h - 0.05) / 2.0, z * (s - 0.03));
            b.cuboid(leg, v(0.02, (h - 0.05) / 2.0, 0.02), 2);
        }
    }
    if let Some(back) = back {
        b.cuboid(v(0.0, h + back / 2.0, -s + 0.02), v(s, back / 2.0, 0.02), 6);
    }
    b.finish(name, Handling::Seat)
}

fn table(name: &'static str, half: Vec3, n: usize) -> ObjectTemplate {
    let mut b = Builder::default();
    let h = 2.0 * half.y;
    b.cuboid(v(0.0, h - 0.02, 0.0), v(half.x, 0.02, half.z), n);
    for (x, z) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        b.cuboid(
            v(x * (half.x - 0.04), (h - 0.04) / 2.0, z * (half.z - 0.04)),
            v(0.025, (h - 0.04) / 2.0, 0.025),
            3,
        );
    }
    b.finish(name, Handling::Support)
}

/// Builds the template of one of BEHAVE's 20 objects.
pub fn template(name: &str) -> Option<ObjectTemplate> {
    use Handling::*;
    Some(match name {
        "boxlarge" => boxy("boxlarge", v(0.60, 0.45, 0.45), 9, TwoHands),
        "boxlong" => boxy("boxlong", v(0.90, 0.25, 0.30), 9, TwoHands),
        "boxmedium" => boxy("boxmedium", v(0.45, 0.35, 0.35), 9, TwoHands),
        "boxsmall" => boxy("boxsmall", v(0.35, 0.25, 0.25), 9, TwoHands),
        "boxtiny" => boxy("boxtiny", v(0.22, 0.15, 0.18), 9, OneHand),
        "plasticcontainer" => boxy("plasticcontainer", v(0.55, 0.30, 0.40), 9, TwoHands),
        "keyboard" => boxy("keyboard", v(0.45, 0.03, 0.15), 12, OneHand),
        "yogamat" => {
            let mut b = Builder::default();
            b.cylinder(v(0.0, 0.30, 0.0), 0.08, 0.30, 24, 12);
            b.finish("yogamat", OneHand)
        }
        "trashbin" => {
            let mut b = Builder::default();
            b.cylinder(v(0.0, 0.25, 0.0), 0.15, 0.25, 32, 12);
            b.finish("trashbin", TwoHands)
        }
        "basketball" => {
            let mut b = Builder::default();
            b.sphere(v(0.0, 0.12, 0.0), Vec3::repeat(0.12), 24, 16);
            b.finish("basketball", OneHand)
        }
        "yogaball" => {
            let mut b = Builder::default();
            b.sphere(v(0.0, 0.32, 0.0), Vec3::repeat(0.32), 32, 20);
            b.finish("yogaball", TwoHands)
        }
        "backpack" => {
            let mut b = Builder::default();
            b.cuboid(v(0.0, 0.24, 0.0), v(0.15, 0.22, 0.08), 7);
            b.sphere(v(0.0, 0.18, 0.09), v(0.11, 0.10, 0.04), 16, 8);
            b.finish("backpack", Back)
        }
        "suitcase" => {
            let mut b = Builder::default();
            b.cuboid(v(0.0, 0.30, 0.0), v(0.22, 0.30, 0.11), 8);
            b.cuboid(v(0.0, 0.64, 0.0), v(0.07, 0.02, 0.015), 2);
            b.finish("suitcase", TwoHands)
        }
        "toolbox" => {
            let mut b = Builder::default();
            b.cuboid(v(0.0, 0.10, 0.0), v(0.22, 0.10, 0.11), 8);
            b.cuboid(v(0.0, 0.23, 0.0), v(0.10, 0.015, 0.015), 2);
            b.finish("toolbox", TwoHands)
        }
        "monitor" => {
            let mut b = Builder::default();
            b.cuboid(v(0.0, 0.36, 0.0), v(0.30, 0.19, 0.025), 8);
            b.cuboid(v(0.0, 0.09, -0.02), v(0.03, 0.08, 0.02), 2);
            b.cuboid(v(0.0, 0.01, -0.02), v(0.12, 0.01, 0.10), 3);
            b.finish("monitor", TwoHands)
        }
        "chairblack" => seat("chairblack", 0.23, 0.47, Some(0.45), false),
        "chairwood" => seat("chairwood", 0.21, 0.45, Some(0.40), false),
        "stool" => seat("stool", 0.17, 0.45, None, true),
        "tablesmall" => table("tablesmall", v(0.30, 0.25, 0.30), 8),
        "tablesquare" => table("tablesquare", v(0.40, 0.38, 0.40), 10),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::template::OBJECTS;
    use std::collections::HashMap;

    fn volume(b: &Builder) -> f64 {
        b.faces
            .iter()
            .map(|f| {
                let [a, p, c] = f.map(|i| b.vertices[i as usize]);
                a.dot(&p.cross(&c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn primitives_face_outward() {
        let mut b = Builder::default();
        b.cuboid(v(1.0, 2.0, 3.0), v(0.1, 0.2, 0.3), 4);
        assert!((volume(&b) - 0.048).abs() < 1e-12);
        assert_eq!(b.vertices.len(), 6 * 16 + 2);
        let mut b = Builder::default();
        b.cylinder(v(0.0, 1.0, 0.5), 0.2, 0.5, 64, 4);
        assert!((volume(&b) - PI * 0.04).abs() < 0.002, "{}", volume(&b));
        let mut b = Builder::default();
        b.sphere(v(0.3, 0.0, 0.0), Vec3::repeat(0.5), 64, 32);
        assert!(
            (volume(&b) - 4.0 / 3.0 * PI * 0.125).abs() < 0.01,
            "{}",
            volume(&b)
        );
    }

    #[test]
    fn every_behave_object_is_closed_outward_and_sized() {
        for (name, _) in OBJECTS {
            let t = template(name).unwrap_or_else(|| panic!("no template for {name}"));
            let n = t.mesh.vertices.len();
            assert!((200..=1700).contains(&n), "{name}: {n} vertices");
            let mean = t.mesh.vertex_mean();
            assert!(mean.norm() < 1e-12, "{name} is centred");
            let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
            for f in &t.mesh.faces {
                for k in 0..3 {
                    *edges.entry((f[k], f[(k + 1) % 3])).or_default() += 1;
                }
            }
            for (&(a, b), &c) in &edges {
                assert_eq!(c, 1, "{name}: edge {a}-{b} used {c} times");
                assert!(edges.contains_key(&(b, a)), "{name}: open edge {a}-{b}");
            }
            let volume: f64 = t
                .mesh
                .faces
                .iter()
                .map(|f| {
                    let [a, b, c] = f.map(|i| t.mesh.vertices[i as usize]);
                    a.dot(&b.cross(&c)) / 6.0
                })
                .sum();
            assert!(volume > 1e-4, "{name}: volume {volume}");
            let size = t.half_extent * 2.0;
            assert!(size.max() < 1.0 && size.max() > 0.15, "{name}: {size:?}");
            assert!(t.bottom() > 0.0);
        }
    }
}
