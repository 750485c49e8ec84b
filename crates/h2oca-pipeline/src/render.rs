//! A sequence drawn as a camera sees it: the human blue, the ground-truth object green and a
//! prediction red (thesis Fig 4.2), as PNG frames and an animated GIF.

use std::path::{Path, PathBuf};
use std::time::Instant;

use h2oca_body::skeleton::pose_for_model;
use h2oca_data::sequence::{SequenceName, frame_time_ms};
use h2oca_data::view::Track;
use h2oca_data::{Dataset, Trajectory};
use h2oca_eval::render::{self as raster, Canvas, Pinhole};
use h2oca_geometry::{RigidTransform, Vec3};

use crate::Result;
use crate::body::load_bodies;
use h2oca_eval::score::{score_trajectory, scoring_points};

/// An error and its causes, as one line.
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text += &format!(": {c}");
        cause = c.source();
    }
    text
}

/// How `render_sequence` draws.
#[derive(Debug, Clone, Copy)]
pub struct RenderOptions {
    pub size: (u32, u32),
    /// Every N-th frame.
    pub every: usize,
    pub gif: bool,
    /// Each frame as a PNG too.
    pub png: bool,
}

/// What `render_sequence` made.
pub struct Rendered {
    pub frames: usize,
    pub gif: Option<PathBuf>,
    /// Seconds spent drawing (posing and rasterising) and in all.
    pub drawing_s: f64,
    pub total_s: f64,
}

/// A floor grid around the body's mean pelvis (camera frame): on the recorded floor `(n, d)`
/// (`n . p + d = 0`, `n` up) when there is one, else on the plane through the lowest foot
/// point, normal to the mean pelvis-to-neck direction.
fn floor(track: &Track, recorded: Option<(Vec3, f64)>) -> Vec<(Vec3, Vec3)> {
    const PELVIS: usize = 0;
    const NECK: usize = 12;
    const FEET: [usize; 4] = [7, 8, 10, 11];
    let up = track
        .joints
        .iter()
        .map(|j| j[NECK] - j[PELVIS])
        .sum::<Vec3>()
        .normalize();
    let pelvis = track.joints.iter().map(|j| j[PELVIS]).sum::<Vec3>() / track.len() as f64;
    if let Some((n, d)) = recorded {
        return raster::floor_grid(&(pelvis - n * (n.dot(&pelvis) + d)), &n, 3.0, 0.5);
    }
    let lowest = track
        .joints
        .iter()
        .flat_map(|j| FEET.map(|f| up.dot(&(j[f] - pelvis))))
        .fold(f64::INFINITY, f64::min);
    raster::floor_grid(&(pelvis + up * lowest), &up, 3.0, 0.5)
}

/// The median step between frames, in milliseconds (30 fps when there are too few frames).
fn frame_step_ms(track: &Track) -> f64 {
    let ms: Vec<u64> = track
        .frame_times
        .iter()
        .filter_map(|t| frame_time_ms(t))
        .collect();
    let mut steps: Vec<u64> = ms.windows(2).map(|w| w[1].saturating_sub(w[0])).collect();
    steps.sort_unstable();
    steps
        .get(steps.len() / 2)
        .map_or(1000.0 / 30.0, |&s| s as f64)
}

/// Draws `track` (and `prediction`) frame by frame into `out`.
pub fn render_sequence(
    data: &Dataset,
    track: &Track,
    prediction: Option<&Trajectory>,
    body: &str,
    out: &Path,
    options: RenderOptions,
) -> Result<Rendered> {
    let RenderOptions {
        size,
        every,
        gif,
        png,
    } = options;
    let started = Instant::now();
    crate::output_folder(out)?;
    let date = SequenceName::parse(&track.sequence).map_or("", |n| n.date);
    let rig = data.rig(date, &mut Vec::new())?;
    let seen_by = rig.cameras.iter().find(|c| c.index == track.camera);
    let camera = match seen_by.and_then(|c| c.intrinsics.as_ref()) {
        Some(k) => Pinhole::fitted(k, size.0, size.1),
        None => Pinhole::with_fov(size.0, size.1, 60.0),
    };
    // The floor the dataset records (world frame), moved into the camera: n' = A n,
    // d' = d - n' . b for p' = A p + b.
    let recorded = data
        .read_sequence(&track.sequence, &mut Vec::new())?
        .annotations
        .and_then(|a| a.floor)
        .zip(seen_by)
        .map(|(f, c)| {
            let camera_from_world = c.world_from_camera.inverse();
            let n = camera_from_world.rotation * Vec3::new(f[0], f[1], f[2]);
            (n, f[3] - n.dot(&camera_from_world.translation))
        });
    let bodies = load_bodies(body)?;
    let model = bodies.get(track.gender)?;
    let template = data.template(&track.object)?;
    let object = template.centred();
    let errors = prediction.map(|p| {
        let points = scoring_points(&template);
        score_trajectory(&points, track, p, None).1
    });
    let grid = floor(track, recorded);
    let mut shaped: Option<h2oca_body::Shaped> = None;
    let mut drawing = 0.0;
    let mut draw = |t: usize| -> Result<Canvas> {
        let begun = Instant::now();
        let betas = &track.betas[t];
        if shaped.as_ref().is_none_or(|s| s.betas != betas[..]) {
            shaped = Some(model.shape(betas)?);
        }
        let pose = pose_for_model(&track.pose[t], model.num_joints())?;
        let human = model.pose(shaped.as_ref().expect("just set"), &pose, &track.trans[t])?;
        let mut canvas = Canvas::new(camera, raster::BACKGROUND);
        for (a, b) in &grid {
            canvas.draw_segment(a, b, raster::FLOOR);
        }
        canvas.draw_mesh(&human.vertices, &model.faces, raster::HUMAN);
        let at =
            |pose: &RigidTransform| -> Vec<Vec3> { object.iter().map(|v| pose.apply(v)).collect() };
        canvas.draw_mesh(
            &at(&track.object_pose[t]),
            &template.mesh.faces,
            raster::TRUTH,
        );
        let mut label = vec![
            format!("{} camera {}", track.sequence, track.camera),
            format!("frame {t} ({})", track.frame_times[t]),
        ];
        if let (Some(p), Some(errors)) = (prediction, &errors) {
            match errors[t] {
                Some(e) => {
                    canvas.draw_mesh(&at(&p.pose(t)), &template.mesh.faces, raster::PREDICTION);
                    label.push(format!(
                        "ADD {:.1} cm, centre {:.1} cm",
                        100.0 * e.add,
                        100.0 * e.centre
                    ));
                }
                None => label.push("given (ground truth)".into()),
            }
        }
        canvas.label(&label)?;
        drawing += begun.elapsed().as_secs_f64();
        Ok(canvas)
    };
    let frames: Vec<usize> = (0..track.len()).step_by(every.max(1)).collect();
    let mut write_frame = |t: usize| -> Result<Canvas> {
        let canvas = draw(t)?;
        if png {
            raster::write_png(&out.join(format!("frame_{t:05}.png")), &canvas)?;
        }
        Ok(canvas)
    };
    let gif_path = out.join("animation.gif");
    if gif {
        // At the data's frame rate.
        raster::write_gif(
            &gif_path,
            size,
            frame_step_ms(track) * every as f64,
            frames.iter().map(|&t| {
                write_frame(t).map_err(|e| h2oca_eval::EvalError::Draw {
                    path: gif_path.clone(),
                    why: error_chain(&e),
                })
            }),
        )?;
    } else {
        for &t in &frames {
            write_frame(t)?;
        }
    }
    Ok(Rendered {
        frames: frames.len(),
        gif: gif.then_some(gif_path),
        drawing_s: drawing,
        total_s: started.elapsed().as_secs_f64(),
    })
}
