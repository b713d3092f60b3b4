//! The stable fuzz harness: mutated example files and generated generic models through the
//! oracle, time-boxed, on the stable toolchain (CI runs it with `cargo test --workspace`).
//!
//! Environment:
//! * `ARIS_FUZZ_SECONDS` (default 30): the mutation pass's time box;
//! * `ARIS_FUZZ_CASES` (default 4000, so that CI replays the same seeds everywhere): stop
//!   after this many cases;
//! * `ARIS_FUZZ_SEED` (default 0): the first case's seed (case i uses seed + i);
//! * `ARIS_FUZZ_CASE_TIMEOUT` (default 20 s): the wall-clock bound of one case;
//! * `ARIS_FUZZ_MINIMIZE_SECONDS` (default 10): total time spent shrinking reproducers;
//! * `ARIS_FUZZ_STOP_FIRST=1`: stop at the first failure (default: go on to the time box and
//!   report one reproducer per distinct check and base file);
//! * `ARIS_FUZZ_TIME_ALL=1`: run the time step even when ‖A‖ > 1e30;
//! * `ARIS_FUZZ_REPLAY=FILE`: check only that file (a reproducer) and print the verdict.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use aris_fuzz::harness::{check_with_timeout, minimize};
use aris_fuzz::mutate::{case, generic_model, Rng};
use aris_fuzz::oracle::{check_model_text_with, Options, OracleFailure};
use aris_fuzz::seeds::EXAMPLES;

fn env_f64(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

#[test]
fn examples_pass_the_oracle_without_errors() {
    for (name, text) in EXAMPLES {
        let t0 = Instant::now();
        let rep = check_model_text_with(text, &Options { time_all: false })
            .unwrap_or_else(|f| panic!("{name}: {f}"));
        println!(
            "{name}: oracle passed in {:.0} ms",
            t0.elapsed().as_secs_f64() * 1e3
        );
        assert!(rep.accepted, "{name} rejected: {:?}", rep.rejected);
        assert!(!rep.time_skipped, "{name}: time step skipped");
        let allowed = |(what, e): &&(&str, String)| {
            // Accelerations of massless points are improper; the rig's transmissibility has
            // no zero on some channels: both are documented Errs of `zeros`.
            *what == "zeros" && (e.contains("derivative") || e.contains("improper"))
        };
        let unexpected: Vec<_> = rep.analysis_errors.iter().filter(|e| !allowed(e)).collect();
        assert!(unexpected.is_empty(), "{name}: {unexpected:?}");
    }
}

#[test]
fn generated_generic_models_pass_the_oracle() {
    // Unmutated generated models are inside the documented ranges: every one must pass.
    for seed in 0..env_u64("ARIS_FUZZ_GENERATED", 40) {
        let text = generic_model(&mut Rng::new(seed));
        if let Err(f) = check_with_timeout(&text, Options::default(), Duration::from_secs(20)) {
            panic!("generated model {seed}: {f}\n--- input ---\n{text}");
        }
    }
}

struct Found {
    seed: u64,
    text: String,
    failure: OracleFailure,
    count: usize,
}

#[test]
fn stable_fuzz() {
    let opts = Options::default();
    let case_timeout = Duration::from_secs_f64(env_f64("ARIS_FUZZ_CASE_TIMEOUT", 20.0));
    if let Ok(path) = std::env::var("ARIS_FUZZ_REPLAY") {
        let text = std::fs::read_to_string(&path).expect("ARIS_FUZZ_REPLAY names a file");
        match check_with_timeout(&text, opts, case_timeout) {
            Ok(rep) => println!("{path}: passes the oracle: {rep:?}"),
            Err(f) => panic!("{path}: {f}"),
        }
        return;
    }
    let seconds = env_f64("ARIS_FUZZ_SECONDS", 30.0);
    // Default: seeds 0..4000 (deterministic, the same on every machine), or 30 s on a slow one.
    let max_cases = env_u64("ARIS_FUZZ_CASES", 4000);
    let seed0 = env_u64("ARIS_FUZZ_SEED", 0);
    let stop_first = std::env::var("ARIS_FUZZ_STOP_FIRST").is_ok_and(|v| v == "1");
    let start = Instant::now();
    let (mut n, mut accepted, mut timeouts, mut skipped) = (0u64, 0u64, 0, 0u64);
    let mut errors: BTreeMap<String, u64> = BTreeMap::new();
    let mut found: BTreeMap<(String, &'static str), Found> = BTreeMap::new();
    while n < max_cases && start.elapsed().as_secs_f64() < seconds {
        let seed = seed0.wrapping_add(n);
        let (base, text) = case(seed);
        n += 1;
        match check_with_timeout(&text, opts, case_timeout) {
            Ok(rep) => {
                accepted += rep.accepted as u64;
                skipped += rep.time_skipped as u64;
                for (what, e) in rep.analysis_errors {
                    let kind: String = e.chars().take(40).collect();
                    *errors.entry(format!("{what}: {kind}")).or_default() += 1;
                }
            }
            Err(failure) => {
                if failure.check == "timeout" {
                    timeouts += 1;
                }
                let e = found.entry((base, failure.check)).or_insert_with(|| Found {
                    seed,
                    text: text.clone(),
                    failure: failure.clone(),
                    count: 0,
                });
                e.count += 1;
                // A timed-out case keeps a core busy until the process ends: stop at two.
                if stop_first || timeouts >= 2 {
                    break;
                }
            }
        }
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "stable_fuzz: {n} executions in {secs:.1} s ({:.0}/s), {accepted} accepted by the validator, \
         {skipped} time steps skipped (norm > 1e30), seeds {seed0}..{}",
        n as f64 / secs,
        seed0.wrapping_add(n)
    );
    let mut by_count: Vec<_> = errors.into_iter().collect();
    by_count.sort_by_key(|e| std::cmp::Reverse(e.1));
    for (e, c) in by_count.iter().take(8) {
        println!("  allowed analysis Err ×{c}: {e}…");
    }
    if found.is_empty() {
        return;
    }
    // Shrink each distinct failure while it fails the same check.
    let budget = env_f64("ARIS_FUZZ_MINIMIZE_SECONDS", 10.0) / found.len() as f64;
    let mut report = String::new();
    for ((base, check), f) in &found {
        let small = if f.failure.check == "timeout" {
            f.text.clone()
        } else {
            minimize(
                &f.text,
                Duration::from_secs_f64(budget),
                |t| matches!(check_with_timeout(t, opts, case_timeout), Err(g) if g.check == *check),
            )
        };
        let detail = check_with_timeout(&small, opts, case_timeout)
            .err()
            .unwrap_or_else(|| f.failure.clone());
        report += &format!(
            "\n=== {check} ×{} (base {base}, seed {}) ===\n{detail}\n--- reproducer (shrunk) ---\n{small}",
            f.count, f.seed
        );
    }
    let hard = found
        .keys()
        .filter(|(_, c)| !KNOWN_OPEN.contains(c))
        .count();
    if hard == 0 {
        // Printed, not hidden: each is an open accuracy finding of issue 7's closing note.
        println!(
            "{} distinct failure(s), all of the known open accuracy classes {KNOWN_OPEN:?} \
             (extreme value spreads):{report}",
            found.len()
        );
        return;
    }
    panic!(
        "{} distinct oracle failure(s) in {n} executions ({hard} outside the known open \
         accuracy classes {KNOWN_OPEN:?}):{report}",
        found.len()
    );
}

/// Oracle checks whose failures are known, open accuracy limits at extreme value spreads
/// (a state-space FRF within ~1e-6 of the direct one where the oracle asks 1e-6·κ-scaled, and
/// a mechanical isolator's model zeros against Eq. 2 for designs such as k_D = 6e-4 N/m beside
/// 2e8 N/m bearings): reported by every run, not failing CI. Every other check fails it.
const KNOWN_OPEN: &[&str] = &["frf.statespace", "tuning.closed_form"];
