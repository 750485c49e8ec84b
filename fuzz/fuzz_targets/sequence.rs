//! A sequence folder with one of its files fuzzed (the first byte picks which: SMPL fits,
//! object fits, info.json or annotations), read as `h2oca` reads it; what reads without error
//! then goes through the camera views and the windows.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use h2oca_data::calib::CameraRig;
use h2oca_data::coords::Encoding;
use h2oca_data::sequence::{ANNOTATIONS_FILE, INFO_FILE, OBJECT_FILE, SMPL_FILE, read_sequence};
use h2oca_data::view::WorldMotion;
use h2oca_data::windows::{WindowSet, WindowSpec};
use libfuzzer_sys::fuzz_target;

const FILES: [&str; 4] = [SMPL_FILE, OBJECT_FILE, INFO_FILE, ANNOTATIONS_FILE];

/// One copy of the valid sequence per fuzzed file, so that the others stay valid.
fn folders() -> &'static [PathBuf] {
    static DIRS: OnceLock<Vec<PathBuf>> = OnceLock::new();
    DIRS.get_or_init(|| {
        let root = h2oca_fuzz::dataset().join("behave-30fps-params-v1");
        let source = std::fs::read_dir(&root)
            .expect("the synthetic sequences")
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .find(|p| p.is_dir())
            .expect("a synthetic sequence");
        (0..FILES.len())
            .map(|k| {
                let dir = h2oca_fuzz::scratch()
                    .join(format!("sequence{k}"))
                    .join(source.file_name().unwrap());
                std::fs::create_dir_all(&dir).unwrap();
                for file in FILES {
                    std::fs::copy(source.join(file), dir.join(file)).unwrap();
                }
                dir
            })
            .collect()
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&pick, bytes)) = data.split_first() else {
        return;
    };
    let k = pick as usize % FILES.len();
    let dir = &folders()[k];
    std::fs::write(dir.join(FILES[k]), bytes).unwrap();
    let mut problems = Vec::new();
    let Ok(seq) = read_sequence(dir, &mut problems) else {
        return;
    };
    let body = h2oca_body::builtin::model();
    let Ok(motion) = WorldMotion::new(&seq, &body) else {
        return;
    };
    let encoding = Encoding::default();
    let mut set = WindowSet::new(encoding.system, WindowSpec::default());
    set.push_cameras(&motion, &CameraRig::world_only().cameras, encoding);
});
