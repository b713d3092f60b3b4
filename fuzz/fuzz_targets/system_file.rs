//! System files (`[gearbox]`, `[fuselage]`, `[[isolator]]`): the validator and every
//! analysis on the accepted ones, through the full oracle. Inputs that are not system files
//! are skipped. The custom mutator is the stable harness's structure-aware TOML mutator.
#![no_main]

use libfuzzer_sys::{fuzz_mutator, fuzz_target};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if !(text.contains("[gearbox]") || text.contains("[fuselage]")) {
        return;
    }
    if let Err(f) = aris_fuzz::check_model_text(text) {
        panic!("oracle failure: {f}");
    }
});

fuzz_mutator!(|data: &mut [u8], size: usize, max_size: usize, seed: u32| {
    aris_fuzz::mutate::libfuzzer_mutate(data, size, max_size, seed, true)
});
