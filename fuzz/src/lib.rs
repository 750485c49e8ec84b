//! What the fuzz targets share: the readers take paths, so each input is written to a file in
//! a scratch folder of the fuzzing process (in memory where `/dev/shm` exists) and read from
//! there, through the same entry points the command line uses.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use h2oca_data::synth::{SynthConfig, generate};

/// This process's scratch folder, made once.
pub fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = Path::new("/dev/shm");
        let base = if base.is_dir() {
            base.to_path_buf()
        } else {
            std::env::temp_dir()
        };
        let dir = base.join(format!("h2oca-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a scratch folder");
        dir
    })
}

/// Writes `bytes` to `name` in the scratch folder and returns its path.
pub fn file(name: &str, bytes: &[u8]) -> PathBuf {
    let path = scratch().join(name);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).expect("a scratch subfolder");
    }
    std::fs::write(&path, bytes).expect("a scratch file");
    path
}

/// A small valid synthetic dataset (one sequence of 30 frames, the fewest it makes), made once per process.
pub fn dataset() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch().join("dataset");
        let _ = std::fs::remove_dir_all(&dir);
        let config = SynthConfig {
            sequences: 1,
            frames: 30,
            seed: 1,
            ..SynthConfig::default()
        };
        generate(&config, &dir, false, &|| {}).expect("the synthetic dataset");
        dir
    })
}

/// A small untrained network (burn's default initialisation) and its inputs.
pub fn small_network() -> (h2oca_model::Network, h2oca_model::weights::Inputs) {
    use h2oca_data::coords::Encoding;
    use h2oca_data::normalise::Normaliser;
    use h2oca_model::burn::prelude::Device;
    use h2oca_model::{Architecture, H2ocaConfig, Network};

    let config = H2ocaConfig {
        d_model: 8,
        heads: 2,
        feed_forward: 16,
        ..H2ocaConfig::default()
    };
    let network = Network::new(Architecture::H2oca, &config, &Device::flex());
    let inputs = h2oca_model::weights::Inputs {
        encoding: Encoding::default(),
        normaliser: Normaliser::identity(),
    };
    (network, inputs)
}

/// The small network with the built-in body model: enough to play streams through.
pub fn small_model() -> h2oca_track::stream::Model {
    let (network, inputs) = small_network();
    let tracker = h2oca_track::Tracker::new(network, inputs).expect("a valid small network");
    h2oca_track::stream::Model::new(tracker, h2oca_body::builtin::model())
}
