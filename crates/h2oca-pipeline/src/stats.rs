//! Dataset statistics: where the object is in each camera (thesis Figures 3.1 and 3.2).

use std::collections::BTreeMap;
use std::path::PathBuf;

use h2oca_data::Dataset;
use h2oca_data::split::SplitPart;
use h2oca_data::stats::{CameraPositions, object_positions};
use h2oca_geometry::Vec3;
use serde::Serialize;

use crate::video::{split_name, split_sequences};
use crate::{PipelineError, Result, output_folder};

/// Which sequences to count, and where the figures go.
#[derive(Debug, Clone)]
pub struct PositionSettings {
    pub data: PathBuf,
    pub out: PathBuf,
    /// `None`: every sequence (the thesis plots the test split).
    pub split: Option<SplitPart>,
    /// Histogram bins per component.
    pub bins: usize,
}

/// The object's positions per camera, the figures written and the problems found.
#[derive(Debug, Clone, Serialize)]
pub struct Positions {
    pub split: &'static str,
    pub sequences: Vec<String>,
    pub cameras: Vec<CameraPositions>,
    pub files: Vec<PathBuf>,
    pub problems: Vec<String>,
}

/// Histograms of the object's position in each camera's frame and counts of their signs, as
/// PNG with the numbers as CSV in `out`.
pub fn positions(settings: &PositionSettings) -> Result<Positions> {
    output_folder(&settings.out)?;
    let data = Dataset::open(&settings.data)?;
    let names = split_sequences(&data, settings.split);
    let split = split_name(settings.split);
    if names.is_empty() {
        return Err(PipelineError::unusable(
            &settings.data,
            format!("no sequence in the {split} split (use --split all for every sequence)"),
        ));
    }
    let mut problems = data.problems.clone();
    let mut per_camera: BTreeMap<usize, Vec<Vec3>> = BTreeMap::new();
    for name in &names {
        let seq = data.read_sequence(name, &mut problems)?;
        let rig = data.rig(&seq.date, &mut problems)?;
        for camera in &rig.cameras {
            let camera_from_world = camera.world_from_camera.inverse();
            per_camera
                .entry(camera.index)
                .or_default()
                .extend(seq.object_trans.iter().map(|t| camera_from_world.apply(t)));
        }
    }
    let per_camera: Vec<(usize, Vec<Vec3>)> = per_camera.into_iter().collect();
    let cameras = object_positions(&per_camera, settings.bins);
    let files = h2oca_eval::figures::write_position_figures(
        &settings.out,
        &cameras,
        &format!("{split} split"),
    )?;
    Ok(Positions {
        split,
        sequences: names,
        cameras,
        files,
        problems: problems.iter().map(|p| p.to_string()).collect(),
    })
}
