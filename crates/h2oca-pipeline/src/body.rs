//! The body models a command names: `builtin`, an SMPL / SMPL-H file, or a folder of them by
//! gender.

use std::path::Path;

use h2oca_body::{BodyModel, builtin};
use h2oca_data::Bodies;

use crate::{PipelineError, Result};

/// The built-in open body model for `builtin`, else the SMPL / SMPL-H file at `spec` (`.npz`
/// or pickle).
pub fn load_body(spec: &str) -> Result<BodyModel> {
    if spec == "builtin" {
        return Ok(builtin::model());
    }
    if Path::new(spec).is_dir() {
        return Err(PipelineError::unusable(
            spec,
            "is a folder, not a body model file (a folder of models by gender serves the \
             commands that pose a dataset's people; this one poses one model)",
        ));
    }
    BodyModel::from_file(spec).map_err(|source| PipelineError::BodyModel {
        spec: spec.to_string(),
        source: Box::new(source),
    })
}

/// The models that pose a dataset's people: for a folder, one per gender (see
/// [`Bodies::from_folder`]), else [`load_body`]'s one model for everyone.
pub fn load_bodies(spec: &str) -> Result<Bodies> {
    if spec != "builtin" && Path::new(spec).is_dir() {
        Ok(Bodies::from_folder(Path::new(spec))?)
    } else {
        Ok(Bodies::one(load_body(spec)?))
    }
}

#[cfg(test)]
mod tests {
    use h2oca_data::Dataset;
    use h2oca_data::fixtures;
    use h2oca_data::sequence::Gender;
    use h2oca_data::view::Track;
    use h2oca_data::view::views;

    use super::*;
    use crate::Progress;
    use crate::video::{HumanInput, split_tracks};

    /// The built-in model with its template lifted by `dy`: another body, another `J0`.
    fn lifted(dy: f64) -> BodyModel {
        let mut model = builtin::model();
        for v in &mut model.v_template {
            v.y += dy;
        }
        model
    }

    #[test]
    fn each_subject_is_posed_with_its_own_genders_model() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::write_dataset(dir.path()).unwrap();
        let data = Dataset::open(dir.path()).unwrap();
        let models = dir.path().join("smplh");
        std::fs::create_dir_all(models.join("female")).unwrap();
        let (male, female) = (lifted(0.05), lifted(-0.08));
        male.save(models.join("SMPLH_male.pkl")).unwrap();
        female.save(models.join("female/model.npz")).unwrap();

        let spec = models.display().to_string();
        let tracks = split_tracks(
            &data,
            None,
            &h2oca_data::calib::Cameras::All,
            &spec,
            HumanInput::Clean,
            Progress::quiet(),
        )
        .unwrap();
        let mut seen = Vec::new();
        for name in data.sequence_names() {
            let seq = data.read_sequence(&name, &mut Vec::new()).unwrap();
            let cameras = data.rig(&seq.date, &mut Vec::new()).unwrap().cameras;
            let (own, other) = match seq.gender {
                Gender::Female => (&female, &male),
                _ => (&male, &female),
            };
            let ours: Vec<&Track> = tracks.iter().filter(|t| t.sequence == name).collect();
            let posed = |model: &BodyModel| views(&seq, &cameras, model).unwrap();
            for (track, want) in ours.iter().zip(posed(own)) {
                assert_eq!(track.gender, seq.gender);
                // The joints, and the camera-frame translation that J0 pivots.
                assert_eq!(track.joints, want.joints, "{name}");
                assert_eq!(track.trans, want.trans, "{name}");
            }
            assert_ne!(ours[0].joints, posed(other)[0].joints, "{name}");
            seen.push(seq.gender);
        }
        assert!(seen.contains(&Gender::Female) && seen.contains(&Gender::Male));
    }

    #[test]
    fn a_folder_is_refused_where_one_model_is_posed() {
        let dir = tempfile::tempdir().unwrap();
        let e = load_body(&dir.path().display().to_string()).unwrap_err();
        assert!(
            e.to_string().contains("is a folder, not a body model file"),
            "{e}"
        );
    }
}
