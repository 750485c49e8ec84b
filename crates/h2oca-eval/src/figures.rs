//! Dataset figures: thesis Figure 3.1 (per-camera histograms of the object position
//! components) and Figure 3.2 (per-camera counts of their signs), with the numbers as CSV.

use std::io::Write;
use std::path::{Path, PathBuf};

use h2oca_data::stats::{COMPONENTS, CameraPositions};
use plotters::prelude::*;

use crate::EvalError;
use crate::plot::{FONT, png};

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
    png(&histograms, size, |root| {
        let (top, grid) = root.split_vertically(40);
        top.titled(&format!("Object position per camera ({title})"), (FONT, 22))
            .map_err(|e| e.to_string())?;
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
                .build_cartesian_2d(h.lo..h.hi, 0.0..top)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .label_style((FONT, 12))
                .x_labels(6)
                .y_labels(5)
                .y_label_formatter(&|y| format!("{y:.0}"))
                .draw()
                .map_err(|e| e.to_string())?;
            chart
                .draw_series(h.counts.iter().enumerate().map(|(k, &n)| {
                    let (a, b) = h.edges(k);
                    Rectangle::new([(a, 0.0), (b, n as f64)], BLUE.mix(0.6).filled())
                }))
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    })?;

    let signs = dir.join(SIGNS_PNG);
    png(&signs, size, |root| {
        let (top, grid) = root.split_vertically(40);
        top.titled(
            &format!("Sign of the object position per camera ({title})"),
            (FONT, 22),
        )
        .map_err(|e| e.to_string())?;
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
                .build_cartesian_2d(-1.0..1.0, 0.0..top)
                .map_err(|e| e.to_string())?;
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
                .draw()
                .map_err(|e| e.to_string())?;
            chart
                .draw_series([
                    Rectangle::new([(-0.9, 0.0), (-0.1, neg as f64)], RED.mix(0.6).filled()),
                    Rectangle::new([(0.1, 0.0), (0.9, pos as f64)], GREEN.mix(0.6).filled()),
                ])
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    })?;

    let hist_csv = dir.join(HISTOGRAM_CSV);
    h2oca_io::write_atomic(&hist_csv, |w| {
        writeln!(w, "camera,component,bin_lo_m,bin_hi_m,count")?;
        for cam in stats {
            for (c, h) in cam.histograms.iter().enumerate() {
                for (k, n) in h.counts.iter().enumerate() {
                    let (a, b) = h.edges(k);
                    writeln!(w, "{},{},{a:.4},{b:.4},{n}", cam.camera, COMPONENTS[c])?;
                }
            }
        }
        Ok(())
    })?;
    let signs_csv = dir.join(SIGNS_CSV);
    h2oca_io::write_atomic(&signs_csv, |w| {
        writeln!(w, "camera,component,negative,non_negative")?;
        for cam in stats {
            for (c, [neg, pos]) in cam.signs.iter().enumerate() {
                writeln!(w, "{},{},{neg},{pos}", cam.camera, COMPONENTS[c])?;
            }
        }
        Ok(())
    })?;
    Ok(vec![histograms, signs, hist_csv, signs_csv])
}
