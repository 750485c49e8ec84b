//! `.npz` archives: the zip container, `.npy` headers and every dtype the reader takes.
#![no_main]

use h2oca_io::NpzFile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = h2oca_fuzz::file("input.npz", data);
    if let Ok(mut npz) = NpzFile::open(&path) {
        for key in npz.keys().to_vec() {
            let _ = npz.f64(&key);
            let _ = npz.i64(&key);
            let _ = npz.strings(&key);
        }
    }
});
