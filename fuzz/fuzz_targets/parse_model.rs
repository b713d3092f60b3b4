//! The model-file parser and validator on raw bytes (libFuzzer's own mutations, seeded with
//! `examples/` and guided by `fuzz/toml.dict`): no panic, and an accepted file assembles to
//! finite matrices.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Err(f) = aris_fuzz::oracle::check_validation_text(text) {
            panic!("oracle failure: {f}");
        }
    }
});
