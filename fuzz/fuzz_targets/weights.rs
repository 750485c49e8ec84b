//! Network weights files (ours and PyTorch `state_dict`s as safetensors).
#![no_main]

use h2oca_model::burn::prelude::Device;
use h2oca_model::weights;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = h2oca_fuzz::file("model.safetensors", data);
    let _ = weights::load(&path, &Device::flex());
});
