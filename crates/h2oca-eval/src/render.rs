//! A small z-buffered rasteriser for qualitative results (thesis Fig 4.2): meshes in a camera's
//! frame (OpenCV's: x right, y down, z forward) seen through its pinhole, flat-shaded by the
//! angle between each face and the line of sight, depth-tested per pixel; depth-tested
//! segments for a floor grid; a text overlay; PNG and animated GIF files written atomically.
//! Lens distortion is not modelled (the pictures are for people, not for measuring).

use std::path::Path;

use h2oca_data::calib::Intrinsics;
use h2oca_geometry::Vec3;
use plotters::prelude::*;

use crate::EvalError;
use crate::plot::{FONT, PlottersError, register_fonts};

/// The thesis's colours: human blue, ground truth green, prediction red.
pub const HUMAN: [u8; 3] = [70, 110, 220];
pub const TRUTH: [u8; 3] = [40, 180, 70];
pub const PREDICTION: [u8; 3] = [220, 50, 50];
pub const FLOOR: [u8; 3] = [170, 170, 170];
pub const BACKGROUND: [u8; 3] = [250, 250, 250];

/// Nothing nearer than this (metres) is drawn: it would be behind or inside the lens.
const NEAR: f32 = 0.05;

/// A pinhole camera of a given image size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    pub width: u32,
    pub height: u32,
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
}

impl Pinhole {
    /// A calibrated camera's intrinsics for an image of `width x height`: scaled uniformly to
    /// fit, centred where the aspect ratios differ.
    pub fn fitted(k: &Intrinsics, width: u32, height: u32) -> Self {
        let s = (width as f64 / k.width as f64).min(height as f64 / k.height as f64);
        let (ox, oy) = (
            (width as f64 - s * k.width as f64) / 2.0,
            (height as f64 - s * k.height as f64) / 2.0,
        );
        Self {
            width,
            height,
            fx: (s * k.fx) as f32,
            fy: (s * k.fy) as f32,
            cx: (s * k.cx + ox) as f32,
            cy: (s * k.cy + oy) as f32,
        }
    }

    /// A camera with the given horizontal field of view (degrees), centred, square pixels: for
    /// frames that come without intrinsics.
    pub fn with_fov(width: u32, height: u32, fov_deg: f64) -> Self {
        let f = (width as f64 / 2.0 / (fov_deg.to_radians() / 2.0).tan()) as f32;
        Self {
            width,
            height,
            fx: f,
            fy: f,
            cx: width as f32 / 2.0,
            cy: height as f32 / 2.0,
        }
    }

    /// Pixel coordinates and depth of a camera-frame point (`None` behind the near plane).
    pub fn project(&self, p: &Vec3) -> Option<[f32; 3]> {
        let z = p.z as f32;
        (z > NEAR).then(|| {
            [
                self.fx * p.x as f32 / z + self.cx,
                self.fy * p.y as f32 / z + self.cy,
                z,
            ]
        })
    }
}

/// An RGB image with a depth buffer (inverse depth: larger is nearer, 0 is empty).
#[derive(Debug, Clone)]
pub struct Canvas {
    pub camera: Pinhole,
    rgb: Vec<u8>,
    inverse_depth: Vec<f32>,
}

impl Canvas {
    pub fn new(camera: Pinhole, background: [u8; 3]) -> Self {
        let n = camera.width as usize * camera.height as usize;
        Self {
            camera,
            rgb: background.repeat(n),
            inverse_depth: vec![0.0; n],
        }
    }

    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = 3 * (y as usize * self.camera.width as usize + x as usize);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    pub fn rgb(&self) -> &[u8] {
        &self.rgb
    }

    /// Writes `colour` at pixel `i` if `inverse_depth` is nearer than what is there.
    fn plot(&mut self, i: usize, inverse_depth: f32, colour: [u8; 3]) {
        if inverse_depth > self.inverse_depth[i] {
            self.inverse_depth[i] = inverse_depth;
            self.rgb[3 * i..3 * i + 3].copy_from_slice(&colour);
        }
    }

    /// Draws a triangle mesh given in the camera frame. Faces are two-sided, shaded by
    /// `0.35 + 0.65 |cos|` of the angle between their normal and the line of sight; faces
    /// reaching behind the near plane are left out.
    pub fn draw_mesh(&mut self, vertices: &[Vec3], faces: &[[u32; 3]], colour: [u8; 3]) {
        let projected: Vec<Option<[f32; 3]>> =
            vertices.iter().map(|v| self.camera.project(v)).collect();
        for face in faces {
            let [a, b, c] = face.map(|k| k as usize);
            let (Some(pa), Some(pb), Some(pc)) = (
                projected.get(a).copied().flatten(),
                projected.get(b).copied().flatten(),
                projected.get(c).copied().flatten(),
            ) else {
                continue;
            };
            let (va, vb, vc) = (vertices[a], vertices[b], vertices[c]);
            let normal = (vb - va).cross(&(vc - va));
            let sight = (va + vb + vc) / 3.0;
            let cos = normal.dot(&sight) / (normal.norm() * sight.norm()).max(1e-12);
            let shade = 0.35 + 0.65 * cos.abs() as f32;
            let shaded = colour.map(|ch| (ch as f32 * shade).round().min(255.0) as u8);
            self.fill_triangle([pa, pb, pc], shaded);
        }
    }

    fn fill_triangle(&mut self, [a, b, c]: [[f32; 3]; 3], colour: [u8; 3]) {
        let (w, h) = (self.camera.width as f32, self.camera.height as f32);
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if area.abs() < 1e-12 {
            return;
        }
        let x0 = a[0].min(b[0]).min(c[0]).floor().max(0.0);
        let x1 = a[0].max(b[0]).max(c[0]).ceil().min(w - 1.0);
        let y0 = a[1].min(b[1]).min(c[1]).floor().max(0.0);
        let y1 = a[1].max(b[1]).max(c[1]).ceil().min(h - 1.0);
        if x0 > x1 || y0 > y1 {
            return;
        }
        let inv = [1.0 / a[2], 1.0 / b[2], 1.0 / c[2]];
        let edge = |p: [f32; 3], q: [f32; 3], x: f32, y: f32| {
            (q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0])
        };
        let width = self.camera.width as usize;
        for y in y0 as usize..=y1 as usize {
            let py = y as f32 + 0.5;
            for x in x0 as usize..=x1 as usize {
                let px = x as f32 + 0.5;
                // Barycentric weights; the sign of the area makes both windings work.
                let wa = edge(b, c, px, py) / area;
                let wb = edge(c, a, px, py) / area;
                let wc = 1.0 - wa - wb;
                if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                    continue;
                }
                // 1/z is linear in screen space: perspective-correct depth.
                let inverse_depth = wa * inv[0] + wb * inv[1] + wc * inv[2];
                self.plot(y * width + x, inverse_depth, colour);
            }
        }
    }

    /// Draws a depth-tested segment between two camera-frame points, cut at the near plane.
    pub fn draw_segment(&mut self, from: &Vec3, to: &Vec3, colour: [u8; 3]) {
        let near = f64::from(NEAR) * 1.01;
        let cut = |p: &Vec3, q: &Vec3| -> Vec3 {
            if p.z >= near {
                *p
            } else {
                p + (q - p) * ((near - p.z) / (q.z - p.z))
            }
        };
        if from.z < near && to.z < near {
            return;
        }
        let (from, to) = (cut(from, to), cut(to, from));
        let (Some(a), Some(b)) = (self.camera.project(&from), self.camera.project(&to)) else {
            return;
        };
        let steps = (b[0] - a[0])
            .abs()
            .max((b[1] - a[1]).abs())
            .ceil()
            .clamp(1.0, 1e5) as usize;
        let (w, h) = (self.camera.width as f32, self.camera.height as f32);
        for s in 0..=steps {
            let t = s as f32 / steps as f32;
            let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            if x < 0.0 || y < 0.0 || x >= w || y >= h {
                continue;
            }
            let inverse_depth = (1.0 - t) / a[2] + t / b[2];
            let i = y as usize * self.camera.width as usize + x as usize;
            self.plot(i, inverse_depth, colour);
        }
    }

    /// Writes `lines` of text in the top-left corner, on a light box.
    pub fn label(&mut self, lines: &[String]) -> Result<(), EvalError> {
        register_fonts();
        let size = (self.camera.width, self.camera.height);
        let font_px = (self.camera.height / 28).max(10);
        let area = BitMapBackend::with_buffer(&mut self.rgb, size).into_drawing_area();
        let style = TextStyle::from((FONT, font_px)).color(&BLACK);
        let longest = lines.iter().map(|l| l.len()).max().unwrap_or(0) as i32;
        let box_w = 8 + longest * font_px as i32 * 11 / 20;
        let box_h = 6 + lines.len() as i32 * (font_px as i32 + 4);
        let draw = || -> Result<(), PlottersError> {
            area.draw(&Rectangle::new(
                [(4, 4), (4 + box_w, 4 + box_h)],
                RGBColor(255, 255, 255).mix(0.8).filled(),
            ))?;
            for (k, line) in lines.iter().enumerate() {
                area.draw_text(line, &style, (9, 8 + k as i32 * (font_px as i32 + 4)))?;
            }
            area.present()
        };
        draw().map_err(|why| EvalError::Plot {
            path: "(frame label)".into(),
            why: why.into(),
        })
    }
}

/// Segments of a square grid of lines `spacing` apart on the plane through `centre` with unit
/// normal `normal`, reaching `half_extent` from it.
pub fn floor_grid(
    centre: &Vec3,
    normal: &Vec3,
    half_extent: f64,
    spacing: f64,
) -> Vec<(Vec3, Vec3)> {
    let n = normal.normalize();
    // Any direction not along the normal gives the grid's first axis.
    let helper = if n.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let u = n.cross(&helper).normalize();
    let v = n.cross(&u);
    let lines = (half_extent / spacing).floor() as i64;
    let mut out = Vec::new();
    for k in -lines..=lines {
        let offset = k as f64 * spacing;
        out.push((
            centre + u * offset - v * half_extent,
            centre + u * offset + v * half_extent,
        ));
        out.push((
            centre + v * offset - u * half_extent,
            centre + v * offset + u * half_extent,
        ));
    }
    out
}

/// Writes an RGB image as PNG, atomically.
pub fn write_png(path: &Path, canvas: &Canvas) -> Result<(), EvalError> {
    h2oca_io::write_atomic(path, |w| {
        let mut encoder = png::Encoder::new(w, canvas.camera.width, canvas.camera.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        writer
            .write_image_data(&canvas.rgb)
            .map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)
    })?;
    Ok(())
}

/// Writes the frames `frames` yields (each drawn when it is needed, so a long sequence never
/// sits in memory) as an animated GIF of `width x height` that loops, `step_ms` milliseconds
/// apart on average (GIF counts in hundredths of a second, so the delays alternate: 30 fps is
/// 3, 4, 3, ...), atomically; returns how many there were. No frames, or a failed one, write
/// nothing.
pub fn write_gif(
    path: &Path,
    (width, height): (u32, u32),
    step_ms: f64,
    frames: impl IntoIterator<Item = Result<Canvas, EvalError>>,
) -> Result<usize, EvalError> {
    let (w, h) = (
        u16::try_from(width).map_err(|_| too_big(path))?,
        u16::try_from(height).map_err(|_| too_big(path))?,
    );
    let mut count = 0;
    let mut failure = None;
    let written = h2oca_io::write_atomic(path, |out| {
        let mut encoder = gif::Encoder::new(out, w, h, &[]).map_err(std::io::Error::other)?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(std::io::Error::other)?;
        for canvas in frames {
            let canvas = canvas.map_err(|e| {
                let message = e.to_string();
                failure = Some(e);
                std::io::Error::other(message)
            })?;
            // Speed 10 of 1-30: a good palette at a few milliseconds a frame.
            let mut frame = gif::Frame::from_rgb_speed(w, h, &canvas.rgb, 10);
            // Each frame's delay rounds its end time, so the rounding never accumulates.
            let end = |k: usize| (k as f64 * step_ms / 10.0).round() as u64;
            frame.delay = (end(count + 1) - end(count)).clamp(2, 65535) as u16;
            encoder.write_frame(&frame).map_err(std::io::Error::other)?;
            count += 1;
        }
        if count == 0 {
            return Err(std::io::Error::other("no frames to animate"));
        }
        Ok(())
    });
    match (written, failure) {
        (_, Some(e)) => Err(e),
        (Err(e), None) => Err(e.into()),
        (Ok(()), None) => Ok(count),
    }
}

fn too_big(path: &Path) -> EvalError {
    EvalError::Draw {
        path: path.to_path_buf(),
        why: "a GIF is at most 65535 pixels a side".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square facing the camera, `half` wide, centred on the optical axis at depth `z`,
    /// shifted by `dx` to the right.
    fn square(half: f64, z: f64, dx: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let v = vec![
            Vec3::new(dx - half, -half, z),
            Vec3::new(dx + half, -half, z),
            Vec3::new(dx + half, half, z),
            Vec3::new(dx - half, half, z),
        ];
        (v, vec![[0, 1, 2], [0, 2, 3]])
    }

    fn camera() -> Pinhole {
        Pinhole::with_fov(64, 48, 90.0)
    }

    #[test]
    fn the_nearer_surface_hides_the_farther_in_either_drawing_order() {
        let (far, far_faces) = square(1.0, 2.0, 0.0);
        let (near, near_faces) = square(0.2, 1.0, 0.0);
        let mut a = Canvas::new(camera(), BACKGROUND);
        a.draw_mesh(&far, &far_faces, PREDICTION);
        a.draw_mesh(&near, &near_faces, TRUTH);
        let mut b = Canvas::new(camera(), BACKGROUND);
        b.draw_mesh(&near, &near_faces, TRUTH);
        b.draw_mesh(&far, &far_faces, PREDICTION);
        assert_eq!(a.rgb(), b.rgb());
        // Facing the camera: (nearly) full shade. The centre is the near square's; off it, the
        // far one's; the corners see past both.
        let like =
            |px: [u8; 3], colour: [u8; 3]| px.iter().zip(colour).all(|(&p, c)| p.abs_diff(c) <= 4);
        assert!(like(a.pixel(32, 24), TRUTH), "{:?}", a.pixel(32, 24));
        assert!(like(a.pixel(32 + 12, 24), PREDICTION));
        assert_eq!(a.pixel(1, 1), BACKGROUND);
        // The far square spans x/z in [-0.5, 0.5]: pixels 16..48 of 64 at f = 32.
        assert!(like(a.pixel(17, 24), PREDICTION));
        assert_eq!(a.pixel(14, 24), BACKGROUND);
    }

    #[test]
    fn oblique_faces_are_darker_and_hidden_segments_stay_hidden() {
        // A square turned 60 degrees about the vertical axis.
        let (c, s) = (60f64.to_radians().cos(), 60f64.to_radians().sin());
        let v = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]
            .map(|(x, y)| Vec3::new(x * c, y, 2.0 + x * s))
            .to_vec();
        let mut canvas = Canvas::new(camera(), BACKGROUND);
        canvas.draw_mesh(&v, &[[0, 1, 2], [0, 2, 3]], HUMAN);
        let px = canvas.pixel(32, 24);
        assert!(px[2] < HUMAN[2] && px[2] > HUMAN[2] / 2, "{px:?}");
        // A segment behind it does not show through; one in front does.
        canvas.draw_segment(&Vec3::new(-1.0, 0.0, 3.0), &Vec3::new(1.0, 0.0, 3.0), FLOOR);
        assert_eq!(canvas.pixel(32, 24), px);
        canvas.draw_segment(&Vec3::new(-1.0, 0.0, 1.0), &Vec3::new(1.0, 0.0, 1.0), FLOOR);
        assert_eq!(canvas.pixel(32, 24), FLOOR);
        // A segment reaching behind the camera is cut at the near plane: its visible part shows.
        let mut cut = Canvas::new(camera(), BACKGROUND);
        cut.draw_segment(&Vec3::new(0.0, 0.5, -2.0), &Vec3::new(0.0, 0.5, 2.0), FLOOR);
        assert_eq!(cut.pixel(32, 24 + 8), FLOOR);
        // Behind the camera: nothing.
        let before = canvas.rgb().to_vec();
        let (back, faces) = square(1.0, -2.0, 0.0);
        canvas.draw_mesh(&back, &faces, TRUTH);
        assert!(canvas.rgb() == before.as_slice());
    }

    #[test]
    fn intrinsics_fit_the_image_and_the_principal_point_projects_to_it() {
        let k = Intrinsics {
            width: 2048,
            height: 1536,
            fx: 979.8,
            fy: 979.8,
            cx: 1018.9,
            cy: 779.0,
            distortion: Vec::new(),
        };
        let p = Pinhole::fitted(&k, 640, 480);
        assert!((p.fx - 306.1875).abs() < 1e-3 && (p.cx - 318.40625).abs() < 1e-3);
        let [x, y, z] = p.project(&Vec3::new(0.0, 0.0, 3.0)).unwrap();
        assert_eq!((x, y, z), (p.cx, p.cy, 3.0));
        assert!(p.project(&Vec3::new(0.0, 0.0, 0.01)).is_none());
        let grid = floor_grid(&Vec3::zeros(), &Vec3::y(), 1.0, 0.5);
        assert_eq!(grid.len(), 10);
        assert!(
            grid.iter()
                .all(|(a, b)| a.y.abs() < 1e-12 && b.y.abs() < 1e-12)
        );
    }

    #[test]
    fn png_and_gif_hold_the_frames() {
        let dir = tempfile::tempdir().unwrap();
        let (v, f) = square(0.5, 2.0, 0.0);
        let mut canvas = Canvas::new(camera(), BACKGROUND);
        canvas.draw_mesh(&v, &f, TRUTH);
        canvas.label(&["frame 1".into()]).unwrap();
        let path = dir.path().join("f.png");
        write_png(&path, &canvas).unwrap();
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        reader.next_frame(&mut buf).unwrap();
        assert!(buf == canvas.rgb());
        // The label darkened some pixels of its corner.
        assert!(canvas.rgb()[..3 * 64 * 12].iter().any(|&c| c < 100));

        let gif_path = dir.path().join("a.gif");
        let n = write_gif(
            &gif_path,
            (64, 48),
            1000.0 / 30.0,
            [Ok(canvas.clone()), Ok(canvas.clone()), Ok(canvas)],
        )
        .unwrap();
        assert_eq!(n, 3);
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut decoder = options
            .read_info(std::fs::File::open(&gif_path).unwrap())
            .unwrap();
        let mut delays = Vec::new();
        while let Some(frame) = decoder.read_next_frame().unwrap() {
            assert_eq!((frame.width, frame.height), (64, 48));
            delays.push(frame.delay);
        }
        // 30 fps: 0.1 s after three frames.
        assert_eq!(delays, vec![3, 4, 3]);
        let none = dir.path().join("none.gif");
        assert!(write_gif(&none, (64, 48), 33.3, []).is_err());
        let failed = write_gif(
            &none,
            (64, 48),
            33.3,
            [Err(EvalError::Draw {
                path: "x".into(),
                why: "broken frame".into(),
            })],
        );
        assert!(failed.unwrap_err().to_string().contains("broken frame"));
        assert!(!none.exists());
    }
}
