//! Every analysis (modes, FRF by both paths, zeros, tuning, one time step) on every model
//! the validator accepts, through the full oracle, with the structure-aware TOML mutator.
#![no_main]

use libfuzzer_sys::{fuzz_mutator, fuzz_target};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(f) = aris_fuzz::check_model_text(text) {
        panic!("oracle failure: {f}");
    }
});

fuzz_mutator!(|data: &mut [u8], size: usize, max_size: usize, seed: u32| {
    aris_fuzz::mutate::libfuzzer_mutate(data, size, max_size, seed, false)
});
