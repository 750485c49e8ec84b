//! The reader on the real BEHAVE files in `$H2OCA_BEHAVE_SAMPLE` (default
//! `../shared/behave-sample` beside the project), checked against the values its README lists.

use h2oca_body::builtin;
use h2oca_data::Dataset;
use h2oca_data::sequence::Gender;
use h2oca_data::split::SplitPart;
use h2oca_data::template::load_template;
use h2oca_data::view::view;
use h2oca_geometry::{RigidTransform, Vec3};

const SEQ: &str = "Date01_Sub01_backpack_back";

use h2oca_data::fixtures::behave_sample_dir as sample_dir;

#[test]
fn sequence_values_match_the_release() {
    let Some(dir) = sample_dir() else { return };
    let data = Dataset::open(&dir).unwrap();
    assert_eq!(data.sequence_names(), [SEQ]);
    let mut problems = Vec::new();
    let seq = data.read_sequence(SEQ, &mut problems).unwrap();
    assert_eq!(seq.len(), 1408);
    assert_eq!(seq.frame_times[0], "t0003.000");
    assert_eq!(seq.frame_times[1407], "t0049.900");
    assert_eq!(seq.segments, vec![0..1408], "the frames are contiguous");
    assert_eq!(seq.pose_width, 156);
    assert_eq!(
        seq.object_angles[0],
        Vec3::new(
            -1.9832912867702848,
            0.16858757803036192,
            0.04104725166787884
        )
    );
    assert_eq!(
        seq.object_trans[0],
        Vec3::new(-0.11792814008972541, 1.0078679249599714, 2.246987905858601)
    );
    assert_eq!(
        seq.object_angles[1407],
        Vec3::new(1.0300950545966978, -1.5848318895924383, -2.041158937966899)
    );
    assert!((seq.trans[0] - Vec3::new(-0.017069466, 0.51268405, 2.6984968)).norm() < 1e-6);
    assert!((seq.betas[0][0] - 0.46807602).abs() < 1e-7);
    // No info.json in the sample: object from the name, gender from the subject table.
    assert_eq!(seq.object, "backpack");
    assert_eq!(seq.gender, Gender::Male);
    assert!(
        problems.iter().any(|p| p.message.contains("info.json")),
        "{problems:?}"
    );
    assert_eq!(data.split_part(SEQ), SplitPart::Train);
    assert_eq!(
        data.split_part("Date03_Sub04_boxtiny_part2"),
        SplitPart::Test
    );
}

#[test]
fn templates_of_both_ply_flavours() {
    let Some(dir) = sample_dir() else { return };
    let backpack = load_template(&dir.join("objects"), "backpack").unwrap();
    assert_eq!(backpack.mesh.vertices.len(), 548);
    assert_eq!(backpack.mesh.faces.len(), 999);
    assert!((backpack.centre - Vec3::new(0.5598243, 1.02897869, 0.14998407)).norm() < 1e-7);
    // Float positions with alpha and int index lists.
    let ball = load_template(&dir.join("objects"), "basketball").unwrap();
    assert_eq!(ball.mesh.vertices.len(), 508);
    assert_eq!(ball.mesh.faces.len(), 1000);
    assert!((ball.centre - Vec3::new(0.5526, 1.1407, 0.6387)).norm() < 1e-4);

    // Posed by frame 0, the centred template's centroid is the object translation.
    let data = Dataset::open(&dir).unwrap();
    let seq = data.read_sequence(SEQ, &mut Vec::new()).unwrap();
    let pose = RigidTransform::from_axis_angle(&seq.object_angles[0], &seq.object_trans[0]);
    let posed = backpack.posed(&pose);
    let centroid = posed.iter().sum::<Vec3>() / posed.len() as f64;
    assert!((centroid - seq.object_trans[0]).norm() < 1e-12);
    assert!(((centroid - seq.trans[0]).norm() - 0.68).abs() < 0.05);
}

#[test]
fn world_frame_stands_in_for_the_missing_calibration() {
    let Some(dir) = sample_dir() else { return };
    let data = Dataset::open(&dir).unwrap();
    let mut problems = Vec::new();
    let rig = data.rig("Date01", &mut problems).unwrap();
    assert!(!rig.calibrated);
    assert_eq!(rig.cameras.len(), 1);
    assert!(
        problems
            .iter()
            .any(|p| p.message.contains("no calibration for Date01"))
    );

    let seq = data.read_sequence(SEQ, &mut Vec::new()).unwrap();
    let track = view(&seq, &rig.cameras[0], &builtin::model()).unwrap();
    assert_eq!(track.len(), 1408);
    // In the world frame the object pose is the file's, and the pelvis is J0 + trans.
    assert!((track.object_pose[0].translation - seq.object_trans[0]).norm() < 1e-12);
    let j0 = builtin::model().shape(&seq.betas[0]).unwrap().joints[0];
    assert!((track.joints[0][0] - (j0 + seq.trans[0])).norm() < 1e-12);
    // The root rotation maps the body's up axis to world (0.055, -0.918, -0.394).
    let root = h2oca_geometry::rotation::exp(&Vec3::new(
        track.pose[0][0],
        track.pose[0][1],
        track.pose[0][2],
    ));
    let up = root * Vec3::y();
    assert!(
        (up - Vec3::new(0.055, -0.918, -0.394)).norm() < 2e-3,
        "{up:?}"
    );

    let report = data.inspect();
    assert_eq!(report.sequences.len(), 1);
    assert_eq!(report.sequences[0].frames, 1408);
    assert_eq!(report.sequences[0].cameras, vec![0]);
}
