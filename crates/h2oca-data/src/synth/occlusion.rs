//! How much of the object the body hides from a camera: the body mesh is rasterised into a
//! depth buffer (each pixel the first body surface its ray meets), and an object vertex is
//! hidden when its pixel's body depth lies in front of it.

use h2oca_geometry::{RigidTransform, Vec3};

use crate::calib::Intrinsics;

/// A pinhole camera at reduced resolution.
pub struct DepthCamera {
    camera_from_scene: RigidTransform,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: usize,
    height: usize,
    depth: Vec<f64>,
}

impl DepthCamera {
    /// `scale` shrinks the image (0.125 turns 2048 x 1536 into 256 x 192).
    pub fn new(scene_from_camera: &RigidTransform, k: &Intrinsics, scale: f64) -> Self {
        let width = ((k.width as f64 * scale).round() as usize).max(1);
        let height = ((k.height as f64 * scale).round() as usize).max(1);
        Self {
            camera_from_scene: scene_from_camera.inverse(),
            fx: k.fx * scale,
            fy: k.fy * scale,
            cx: k.cx * scale,
            cy: k.cy * scale,
            width,
            height,
            depth: vec![f64::INFINITY; width * height],
        }
    }

    /// Pixel coordinates and depth of a scene point (`None` behind the camera).
    fn project(&self, p: &Vec3) -> Option<(f64, f64, f64)> {
        let c = self.camera_from_scene.apply(p);
        (c.z > 0.05).then(|| {
            (
                self.fx * c.x / c.z + self.cx,
                self.fy * c.y / c.z + self.cy,
                c.z,
            )
        })
    }

    /// Rasterises a mesh's depth (nearest surface per pixel).
    pub fn draw(&mut self, vertices: &[Vec3], faces: &[[u32; 3]]) {
        self.depth.fill(f64::INFINITY);
        let projected: Vec<Option<(f64, f64, f64)>> =
            vertices.iter().map(|v| self.project(v)).collect();
        for f in faces {
            let (Some(a), Some(b), Some(c)) = (
                projected[f[0] as usize],
                projected[f[1] as usize],
                projected[f[2] as usize],
            ) else {
                continue;
            };
            let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
            // Outward triangles facing the camera wind clockwise on this y-down image; the
            // nearest surface of a closed mesh always faces the camera, so the rest are skipped.
            if area > -1e-12 {
                continue;
            }
            let inv = 1.0 / area;
            let x0 = a.0.min(b.0).min(c.0).floor().max(0.0) as usize;
            let x1 = (a.0.max(b.0).max(c.0).ceil() as isize).min(self.width as isize - 1);
            let y0 = a.1.min(b.1).min(c.1).floor().max(0.0) as usize;
            let y1 = (a.1.max(b.1).max(c.1).ceil() as isize).min(self.height as isize - 1);
            if x1 < 0 || y1 < 0 {
                continue;
            }
            for y in y0..=y1 as usize {
                let py = y as f64 + 0.5;
                for x in x0..=x1 as usize {
                    let px = x as f64 + 0.5;
                    let w0 = ((b.0 - px) * (c.1 - py) - (b.1 - py) * (c.0 - px)) * inv;
                    let w1 = ((c.0 - px) * (a.1 - py) - (c.1 - py) * (a.0 - px)) * inv;
                    let w2 = 1.0 - w0 - w1;
                    if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                        continue;
                    }
                    // Triangles cover a few pixels here: depth interpolated on the image.
                    let z = w0 * a.2 + w1 * b.2 + w2 * c.2;
                    let d = &mut self.depth[y * self.width + x];
                    if z < *d {
                        *d = z;
                    }
                }
            }
        }
    }

    /// The fraction of `points` in view that lie behind the drawn surface (0 when none is in
    /// view).
    pub fn hidden_fraction(&self, points: &[Vec3]) -> f64 {
        let (mut seen, mut hidden) = (0usize, 0usize);
        for p in points {
            let Some((x, y, z)) = self.project(p) else {
                continue;
            };
            if x < 0.0 || y < 0.0 || x >= self.width as f64 || y >= self.height as f64 {
                continue;
            }
            seen += 1;
            if self.depth[y as usize * self.width + x as usize] < z - 0.01 {
                hidden += 1;
            }
        }
        if seen == 0 {
            0.0
        } else {
            hidden as f64 / seen as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use h2oca_geometry::Mat3;

    #[test]
    fn a_wall_hides_what_is_behind_it_only() {
        let k = Intrinsics {
            width: 200,
            height: 200,
            fx: 100.0,
            fy: 100.0,
            cx: 100.0,
            cy: 100.0,
            distortion: vec![],
        };
        // Camera at the origin looking down +z; a wall square at z = 2 covering x, y in [-1, 0].
        let mut cam = DepthCamera::new(
            &RigidTransform::new(Mat3::identity(), Vec3::zeros()),
            &k,
            1.0,
        );
        let wall = [
            Vec3::new(-1.0, -1.0, 2.0),
            Vec3::new(0.0, -1.0, 2.0),
            Vec3::new(0.0, 0.0, 2.0),
            Vec3::new(-1.0, 0.0, 2.0),
        ];
        // Wound to face the camera (its outward normal points at it).
        cam.draw(&wall, &[[0, 2, 1], [0, 3, 2]]);
        let mut back = DepthCamera::new(
            &RigidTransform::new(Mat3::identity(), Vec3::zeros()),
            &k,
            1.0,
        );
        back.draw(&wall, &[[0, 1, 2], [0, 2, 3]]);
        assert_eq!(
            back.hidden_fraction(&[Vec3::new(-0.5, -0.5, 3.0)]),
            0.0,
            "back faces are skipped"
        );
        let behind = [Vec3::new(-0.5, -0.5, 3.0), Vec3::new(-0.2, -0.8, 4.0)];
        let beside = [Vec3::new(0.5, 0.5, 3.0), Vec3::new(-0.5, -0.5, 1.0)];
        assert_eq!(cam.hidden_fraction(&behind), 1.0);
        assert_eq!(cam.hidden_fraction(&beside), 0.0);
        assert_eq!(cam.hidden_fraction(&[behind[0], beside[0]]), 0.5);
        assert_eq!(cam.hidden_fraction(&[Vec3::new(0.0, 0.0, -1.0)]), 0.0);
    }
}
