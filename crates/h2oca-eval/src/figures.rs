//! Dataset figures: thesis Figure 3.1 (per-camera histograms of the object position
//! components) and Figure 3.2 (per-camera counts of their signs), with the numbers as CSV.

use std::path::{Path, PathBuf};

use h2oca_data::stats::{COMPONENTS, CameraPositions};
use plotters::prelude::*;

use crate::EvalError;
use crate::plot::{FONT, PlottersError, png};
use crate::table::write_records;

pub const HISTOGRAM_PNG: &str = "fig3_1_object_position.png";
pub const SIGNS_PNG: &str = "fig3_2_object_position_signs.png";
pub const HISTOGRAM_CSV: &str = "object_position_histograms.csv";
pub const SIGNS_CSV: &str = "object_position_signs.csv";

const PANEL: (u32, u32) = (360, 260);

/// Writes both figures and both CSV files into `dir`; returns their paths.
pub fn write_position_figures(
    dir: &Path,
    stats: &[CameraPositions],
    title: &str,
) -> Result<Vec<PathBuf>, EvalError> {
    let cols = stats.len().max(1) as u32;
    let size = (PANEL.0 * cols, PANEL.1 * 3 + 40);

    let histograms = dir.join(HISTOGRAM_PNG);
    png(&histograms, size, |root| -> Result<(), PlottersError> {
        let (top, grid) = root.split_vertically(40);
        top.titled(&format!("Object position per camera ({title})"), (FONT, 22))?;
        let panels = grid.split_evenly((3, cols as usize));
        for (i, area) in panels.iter().enumerate() {
            let (c, cam) = (i / cols as usize, &stats[i % cols as usize]);
            let h = &cam.histograms[c];
            let top = h.counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("camera {}: {} (m)", cam.camera, COMPONENTS[c]),
                    (FONT, 16),
                )
                .margin(8)
                .x_label_area_size(28)
                .y_label_area_size(48)
                .build_cartesian_2d(h.lo..h.hi, 0.0..top)?;
            chart
                .configure_mesh()
                .label_style((FONT, 12))
                .x_labels(6)
                .y_labels(5)
                .y_label_formatter(&|y| format!("{y:.0}"))
                .draw()?;
            chart.draw_series(h.counts.iter().enumerate().map(|(k, &n)| {
                let (a, b) = h.edges(k);
                Rectangle::new([(a, 0.0), (b, n as f64)], BLUE.mix(0.6).filled())
            }))?;
        }
        Ok(())
    })?;

    let signs = dir.join(SIGNS_PNG);
    png(&signs, size, |root| -> Result<(), PlottersError> {
        let (top, grid) = root.split_vertically(40);
        top.titled(
            &format!("Sign of the object position per camera ({title})"),
            (FONT, 22),
        )?;
        let panels = grid.split_evenly((3, cols as usize));
        for (i, area) in panels.iter().enumerate() {
            let (c, cam) = (i / cols as usize, &stats[i % cols as usize]);
            let [neg, pos] = cam.signs[c];
            let top = neg.max(pos).max(1) as f64 * 1.1;
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("camera {}: sign of {}", cam.camera, COMPONENTS[c]),
                    (FONT, 16),
                )
                .margin(8)
                .x_label_area_size(28)
                .y_label_area_size(48)
                .build_cartesian_2d(-1.0..1.0, 0.0..top)?;
            chart
                .configure_mesh()
                .label_style((FONT, 12))
                .x_labels(3)
                .y_labels(5)
                .y_label_formatter(&|y| format!("{y:.0}"))
                .x_label_formatter(&|x| {
                    if *x < -0.1 {
                        "-".into()
                    } else if *x > 0.1 {
                        "+".into()
                    } else {
                        String::new()
                    }
                })
                .draw()?;
            chart.draw_series([
                Rectangle::new([(-0.9, 0.0), (-0.1, neg as f64)], RED.mix(0.6).filled()),
                Rectangle::new([(0.1, 0.0), (0.9, pos as f64)], GREEN.mix(0.6).filled()),
            ])?;
        }
        Ok(())
    })?;

    let hist_csv = dir.join(HISTOGRAM_CSV);
    let mut rows = Vec::new();
    for cam in stats {
        for (c, h) in cam.histograms.iter().enumerate() {
            for (k, n) in h.counts.iter().enumerate() {
                let (a, b) = h.edges(k);
                rows.push([
                    cam.camera.to_string(),
                    COMPONENTS[c].to_string(),
                    format!("{a:.4}"),
                    format!("{b:.4}"),
                    n.to_string(),
                ]);
            }
        }
    }
    write_records(
        &hist_csv,
        &["camera", "component", "bin_lo_m", "bin_hi_m", "count"],
        rows,
    )?;
    let signs_csv = dir.join(SIGNS_CSV);
    let rows = stats.iter().flat_map(|cam| {
        cam.signs.iter().enumerate().map(|(c, [neg, pos])| {
            [
                cam.camera.to_string(),
                COMPONENTS[c].to_string(),
                neg.to_string(),
                pos.to_string(),
            ]
        })
    });
    write_records(
        &signs_csv,
        &["camera", "component", "negative", "non_negative"],
        rows,
    )?;
    Ok(vec![histograms, signs, hist_csv, signs_csv])
}

/// A debug view of one track, to judge the motion by eye: left, what the camera sees (stick
/// figures of six frames from light to dark, the wrists' and the object's paths); right, the
/// same seen from above (x against depth z).
pub fn motion_debug_view(
    path: &Path,
    track: &h2oca_data::view::Track,
    title: &str,
) -> Result<(), EvalError> {
    use h2oca_body::skeleton::SMPL_PARENTS;
    let n = track.len().max(1);
    let image = |p: &h2oca_geometry::Vec3| (p.x / p.z.max(0.1), p.y / p.z.max(0.1));
    let mut lo = (f64::INFINITY, f64::INFINITY);
    let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    let mut top_lo = (f64::INFINITY, f64::INFINITY);
    let mut top_hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    let grow = |lo: &mut (f64, f64), hi: &mut (f64, f64), q: (f64, f64)| {
        lo.0 = lo.0.min(q.0);
        lo.1 = lo.1.min(q.1);
        hi.0 = hi.0.max(q.0);
        hi.1 = hi.1.max(q.1);
    };
    for t in 0..track.len() {
        for p in track.joints[t]
            .iter()
            .chain([&track.object_pose[t].translation])
        {
            grow(&mut lo, &mut hi, image(p));
            grow(&mut top_lo, &mut top_hi, (p.x, p.z));
        }
    }
    let pad = |lo: (f64, f64), hi: (f64, f64)| {
        let s = ((hi.0 - lo.0).max(hi.1 - lo.1) * 0.55).max(0.05);
        let c = ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0);
        (c.0 - s..c.0 + s, c.1 - s..c.1 + s)
    };
    let (ix, iy) = pad(lo, hi);
    let (tx, tz) = pad(top_lo, top_hi);
    png(path, (1200, 640), |root| -> Result<(), PlottersError> {
        let (top, body) = root.split_vertically(40);
        top.titled(title, (FONT, 20))?;
        let (left, right) = body.split_horizontally(600);
        let mut view = ChartBuilder::on(&left)
            .caption("seen by the camera", (FONT, 16))
            .margin(10)
            .build_cartesian_2d(ix.clone(), iy.end..iy.start)?;
        for k in 0..6 {
            let t = k * (n - 1) / 5;
            let shade = RGBColor(200 - 35 * k as u8, 200 - 35 * k as u8, 255);
            let js = &track.joints[t];
            view.draw_series(SMPL_PARENTS.iter().enumerate().filter_map(|(j, p)| {
                p.map(|p| {
                    PathElement::new(vec![image(&js[p]), image(&js[j])], shade.stroke_width(2))
                })
            }))?;
        }
        let trail =
            |f: &dyn Fn(usize) -> h2oca_geometry::Vec3| (0..track.len()).map(f).collect::<Vec<_>>();
        for (points, colour) in [
            (trail(&|t| track.joints[t][20]), RED),
            (trail(&|t| track.joints[t][21]), MAGENTA),
            (trail(&|t| track.object_pose[t].translation), GREEN),
        ] {
            view.draw_series(std::iter::once(PathElement::new(
                points.iter().map(image).collect::<Vec<_>>(),
                colour.stroke_width(2),
            )))?;
        }
        let mut above = ChartBuilder::on(&right)
            .caption(
                "from above: x against depth (pelvis black, wrists red/magenta, object green)",
                (FONT, 14),
            )
            .margin(10)
            .x_label_area_size(25)
            .y_label_area_size(35)
            .build_cartesian_2d(tx, tz)?;
        above.configure_mesh().label_style((FONT, 11)).draw()?;
        for (points, colour) in [
            (trail(&|t| track.joints[t][0]), BLACK),
            (trail(&|t| track.joints[t][20]), RED),
            (trail(&|t| track.joints[t][21]), MAGENTA),
            (trail(&|t| track.object_pose[t].translation), GREEN),
        ] {
            above.draw_series(std::iter::once(PathElement::new(
                points.iter().map(|p| (p.x, p.z)).collect::<Vec<_>>(),
                colour.stroke_width(2),
            )))?;
        }
        Ok(())
    })
}
