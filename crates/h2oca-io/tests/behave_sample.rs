//! Reads the real BEHAVE 30 fps parameter files: stored ZIP members, `.npy` v1.0, `<f4`, `<f8`
//! and `<U9`. The folder is `$H2OCA_BEHAVE_SAMPLE`, by default `../shared/behave-sample` beside
//! the project.

use std::path::PathBuf;

use h2oca_io::NpzFile;

fn sample_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("H2OCA_BEHAVE_SAMPLE")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/behave-sample")
        });
    if dir.is_dir() {
        return Some(dir);
    }
    let msg = format!(
        "BEHAVE sample folder {} is missing; set H2OCA_BEHAVE_SAMPLE to its path",
        dir.display()
    );
    assert!(std::env::var_os("CI").is_none(), "{msg}");
    eprintln!("skipped: {msg}");
    None
}

#[test]
fn reads_the_real_30fps_files() {
    let Some(dir) = sample_dir() else { return };
    let seq = dir.join("behave-30fps-params-v1/Date01_Sub01_backpack_back");

    let mut smpl = NpzFile::open(seq.join("smpl_fit_all.npz")).unwrap();
    let poses = smpl.f64("poses").unwrap();
    assert_eq!(poses.shape, [1408, 156]);
    let expected = [
        -2.7359672,
        -0.09573538,
        0.08437356,
        -0.8471681,
        -0.07479429,
        0.08045941,
    ];
    for (got, want) in poses.data[..6].iter().zip(expected) {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
    let times = smpl.strings("frame_times").unwrap();
    assert_eq!(times.shape, [1408]);
    assert_eq!(times.data[0], "t0003.000");
    assert_eq!(times.data[1407], "t0049.900");
    assert_eq!(smpl.strings("save_name").unwrap().data, ["fit03"]);

    let mut object = NpzFile::open(seq.join("object_fit_all.npz")).unwrap();
    let angles = object.f64("angles").unwrap();
    assert_eq!(angles.shape, [1408, 3]);
    assert_eq!(
        angles.data[..3],
        [
            -1.9832912867702848,
            0.16858757803036192,
            0.04104725166787884
        ]
    );
}
