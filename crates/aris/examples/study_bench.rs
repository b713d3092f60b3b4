//! The Monte Carlo workload of issue 9's speed target, aris's side (`bench/studies.py` runs
//! numpy on the same samples beside it and prints the ratio).
//!
//! ```text
//! cargo run --release -p aris --example study_bench -- [--designs N] [--points P]
//!     [--from HZ] [--to HZ] [--seed S] [--budget SECONDS] [--threads T] [--out DIR]
//!     [--method modal|auto|small|direct]
//! ```
//!
//! The work: `N` designs of the Table 2 hydraulic rig (`examples/braun1980-hydraulic.toml`)
//! with normal tolerances (3σ) of ±2 % on `isolator.k_d`, ±5 % on `isolator.m_d`, ±0.5 % on
//! `isolator.a_s` and ±10 % on `isolator.k_v`, drawn by [`aris::montecarlo::draw`] (plain
//! sampling, seeded); per design the transmissibility |T| = |M_F z̈_F / F_R| at `P` evenly
//! spaced frequencies from `--from` to `--to` plus the rotor's 4Ω (4 × 383 rpm / 60 =
//! 25.53 Hz), and from it three metrics: the largest |T| on the grid, the frequency where it
//! is, and |T| at 4Ω. The designs run through [`aris::study::band_responses`]: by default
//! with `--method modal`, the study kernel (each design's values set on the file's
//! validated rig and checked as the file checks them, M, C, K written straight into a dense
//! sink, pole–residue per design checked against a direct solve: [`aris::frf::batch`]);
//! `--method auto` rebuilds every design from the file's raw values
//! ([`aris::params::ParameterSpace::model_with`]) and evaluates it on an `FrfPlan`. Only
//! the study call is timed (median of repetitions within `--budget`, after one warm-up call).
//!
//! With `--out DIR` it writes, for the numpy side: `samples.f64` (N × 4 parameter values,
//! little-endian f64, sample-major), `metrics.f64` (N × 3) and `curves.f64` (|T| of the first
//! min(N, 64) designs over the P + 1 frequencies), and `frequencies.f64`. The JSON on
//! standard output gives the timing and the sizes.

use std::time::Instant;

use aris::frf::Method;
use aris::montecarlo::{draw, Distribution, Sampling};
use aris::params::ParameterSpace;
use aris::study::band_responses;

const MODEL: &str = include_str!("../../../examples/braun1980-hydraulic.toml");

/// (path, relative tolerance at 3σ).
pub const TOLERANCES: [(&str, f64); 4] = [
    ("isolator.k_d", 0.02),
    ("isolator.m_d", 0.05),
    ("isolator.a_s", 0.005),
    ("isolator.k_v", 0.10),
];

/// Rotor speed and blade count of the 4Ω frequency.
const RPM: f64 = 383.0;
const BLADES: f64 = 4.0;

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(|v| {
            v.parse()
                .unwrap_or_else(|_| panic!("{name}: cannot parse `{v}`"))
        })
        .unwrap_or(default)
}

fn write_f64(path: &std::path::Path, v: &[f64]) {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(path, bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

/// Peak |T| on the grid (the first P values), its frequency, and |T| at 4Ω (the last value).
fn metrics(freqs: &[f64], h: &[aris::frf::C64]) -> [f64; 3] {
    let p = freqs.len() - 1;
    // Compared by |T|² (no hypot per point; the peak's |T| as `norm` gives it): the largest
    // in 8 lanes (vectorised), then its first position.
    let mut lanes = [f64::MIN; 8];
    for c in h[..p].chunks(8) {
        for (l, v) in lanes.iter_mut().zip(c) {
            *l = l.max(v.norm_sqr());
        }
    }
    let peak = lanes.iter().copied().fold(f64::MIN, f64::max);
    let best = h[..p]
        .iter()
        .position(|v| v.norm_sqr() == peak)
        .unwrap_or(0);
    [h[best].norm(), freqs[best], h[p].norm()]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let designs: usize = arg(&args, "--designs", 10_000);
    let points: usize = arg(&args, "--points", 500);
    let from: f64 = arg(&args, "--from", 5.0);
    let to: f64 = arg(&args, "--to", 60.0);
    let seed: u64 = arg(&args, "--seed", 1);
    let budget: f64 = arg(&args, "--budget", 2.0);
    let threads: usize = arg(&args, "--threads", 0);
    let method = match arg(&args, "--method", "modal".to_string()).as_str() {
        "auto" => Method::Auto,
        "small" => Method::Small,
        "modal" => Method::Modal,
        "direct" => Method::Direct,
        m => panic!("--method {m}: auto, small, modal or direct"),
    };
    let out: Option<String> = args
        .iter()
        .position(|a| a == "--out")
        .and_then(|i| args.get(i + 1).cloned());
    if threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global()
            .expect("the global pool is built once");
    }

    let space = ParameterSpace::from_toml(MODEL).expect("the example file is valid");
    let mut params = Vec::new();
    let mut dists = Vec::new();
    for (path, tol) in TOLERANCES {
        let i = space.index(path).expect("the example writes the value");
        let nominal = space.parameters()[i].value;
        params.push(i);
        dists.push(Distribution::from_tolerance(nominal, tol * nominal, 3.0).expect("valid"));
    }
    let samples = draw(&dists, designs, seed, Sampling::Plain);
    let mut freqs = aris::frf::sweep(from, to, points, false).expect("a valid band");
    freqs.push(BLADES * RPM / 60.0);
    let design = |i: usize| -> Vec<(usize, f64)> {
        params
            .iter()
            .copied()
            .zip(samples[i].iter().copied())
            .collect()
    };
    let run = || {
        band_responses(
            &space,
            designs,
            &design,
            "transmissibility",
            "f_r",
            &freqs,
            method,
            &|_, h| metrics(&freqs, h),
            &|_| {},
        )
        .expect("the channel exists")
    };

    let t0 = Instant::now();
    let first = run();
    let t_first = t0.elapsed().as_secs_f64();
    let mut times = vec![t_first];
    if budget > 0.0 && t_first < budget {
        let reps = ((budget / t_first.max(1e-9)) as usize).clamp(3, 31);
        times.clear();
        for _ in 0..reps {
            let t0 = Instant::now();
            let r = run();
            times.push(t0.elapsed().as_secs_f64());
            assert_eq!(r, first, "the same results on every repetition");
        }
    }
    let failed = first.iter().filter(|r| r.is_err()).count();
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];

    if let Some(dir) = &out {
        let dir = std::path::Path::new(dir);
        std::fs::create_dir_all(dir).expect("the output directory");
        let flat: Vec<f64> = samples.iter().flatten().copied().collect();
        write_f64(&dir.join("samples.f64"), &flat);
        let m: Vec<f64> = first
            .iter()
            .flat_map(|r| r.clone().unwrap_or([f64::NAN; 3]))
            .collect();
        write_f64(&dir.join("metrics.f64"), &m);
        write_f64(&dir.join("frequencies.f64"), &freqs);
        let k = designs.min(64);
        let curves = band_responses(
            &space,
            k,
            &design,
            "transmissibility",
            "f_r",
            &freqs,
            method,
            &|_, h| h.iter().map(|v| v.norm()).collect::<Vec<f64>>(),
            &|_| {},
        )
        .expect("the channel exists");
        let c: Vec<f64> = curves
            .into_iter()
            .flat_map(|r| r.unwrap_or_else(|_| vec![f64::NAN; freqs.len()]))
            .collect();
        write_f64(&dir.join("curves.f64"), &c);
    }
    println!(
        "{{\"designs\": {designs}, \"points\": {points}, \"threads\": {}, \"failed\": {failed}, \
         \"method\": \"{method:?}\", \"median_s\": {median}, \"min_s\": {}, \"reps\": {}, \"first_s\": {t_first}, \
         \"parameters\": {:?}, \"tolerances_3sigma\": {:?}}}",
        rayon::current_num_threads(),
        sorted[0],
        times.len(),
        TOLERANCES.map(|t| t.0),
        TOLERANCES.map(|t| t.1),
    );
}
