//! Camera calibration JSON: each input is read as an extrinsic `config.json` and as an
//! intrinsic `calibration.json`.
#![no_main]

use h2oca_data::calib::{read_extrinsic, read_intrinsics};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = h2oca_fuzz::file("config.json", data);
    let _ = read_extrinsic(&path);
    let _ = read_intrinsics(&path);
});
