//! Every file in `crates/aris-fuzz/reproducers/` (inputs the fuzzers found, each naming the
//! check it failed in its first lines) must pass the oracle: each one is either rejected by
//! the validator or analysed correctly. Fails until the library's fixes land; a reproducer
//! whose fix has landed stays here as a regression test.

use std::time::Duration;

use aris_fuzz::harness::check_with_timeout;
use aris_fuzz::oracle::Options;

#[test]
fn reproducers_pass_the_oracle() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/reproducers");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .expect("reproducers/ exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    let mut failures = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).expect("readable reproducer");
        match check_with_timeout(&text, Options::default(), Duration::from_secs(20)) {
            Ok(rep) => println!(
                "{}: passes ({})",
                f.display(),
                if rep.accepted { "accepted" } else { "rejected" }
            ),
            Err(e) => failures.push(format!("{}: {e}", f.file_name().unwrap().to_string_lossy())),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} reproducers fail the oracle:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
}
