//! Wavefront OBJ scans.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = h2oca_fuzz::file("input.obj", data);
    if let Ok(mesh) = h2oca_data::mesh::read_obj(&path) {
        let _ = mesh.vertex_mean();
    }
});
