//! PLY templates: binary little and big endian and ASCII, any property layout.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = h2oca_fuzz::file("input.ply", data);
    if let Ok(mesh) = h2oca_data::mesh::read_ply(&path) {
        let _ = mesh.vertex_mean();
    }
});
