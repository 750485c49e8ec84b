//! `split.json`.
#![no_main]

use h2oca_data::split::Split;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = h2oca_fuzz::file("split.json", data);
    if let Ok(split) = Split::read(&path) {
        let _ = split.part("Date01_Sub01_boxsmall_lift");
    }
});
