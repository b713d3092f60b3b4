//! Criterion benches of the engine's workloads (the models of `bench/models`, the calls of
//! `examples/workloads/entries.rs`).
//!
//! Sizes: by default reduced so that `cargo bench -p aris` finishes in a few minutes on two
//! cores; `ARIS_BENCH_FULL=1` uses the sizes (3 coordinates × 1e6 frequencies, 24 ×
//! 1e5, 200 × 1e3, modes at 200 and 1000, zeros at 200, 1e6 time steps, set-up at 1000,
//! cost vs N up to 1e7). A missing model file (n1000 is generated: `python3
//! bench/gen_models.py`) skips its benches with a message. Ratios against the peers come from
//! `bench/peers.py`, which runs them in the same session.

#[path = "../examples/workloads/entries.rs"]
mod entries;

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn full() -> bool {
    std::env::var_os("ARIS_BENCH_FULL").is_some_and(|v| v != "0")
}

/// `full` at `ARIS_BENCH_FULL=1`, else `small`.
fn size(full_size: usize, small: usize) -> usize {
    if full() {
        full_size
    } else {
        small
    }
}

fn model(n: usize) -> Option<aris::config::Model> {
    match entries::load(n) {
        Ok(m) => Some(m),
        Err(e) => {
            eprintln!("skipping the n = {n} benches: {e}");
            None
        }
    }
}

fn frf(c: &mut Criterion) {
    let mut g = c.benchmark_group("frf");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for (n, full_n, small_n, all) in [
        (3, 1_000_000, 100_000, false),
        (24, 100_000, 10_000, true),
        (200, 1_000, 100, true),
    ] {
        let Some(m) = model(n) else { continue };
        let lm = &m.linear;
        let outs = entries::displacement_outputs(lm);
        let outs = if all { outs } else { outs[..1].to_vec() };
        let pairs: Vec<(usize, usize)> = outs.iter().map(|&o| (o, 0)).collect();
        let hz = entries::grid(size(full_n, small_n));
        g.throughput(Throughput::Elements(hz.len() as u64));
        g.bench_function(BenchmarkId::new(format!("n{n}"), hz.len()), |b| {
            b.iter(|| entries::frf(lm, &pairs, black_box(&hz)).unwrap())
        });
    }
    g.finish();
}

fn cost_vs_n(c: &mut Criterion) {
    let Some(m) = model(3) else { return };
    let lm = &m.linear;
    let pairs = [(entries::displacement_outputs(lm)[0], 0)];
    let mut g = c.benchmark_group("frf_cost_vs_n");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    let top = if full() { 7 } else { 5 };
    for e in 2..=top {
        let hz = entries::grid(10usize.pow(e));
        g.throughput(Throughput::Elements(hz.len() as u64));
        g.bench_function(BenchmarkId::new("n3", hz.len()), |b| {
            b.iter(|| entries::frf(lm, &pairs, black_box(&hz)).unwrap())
        });
    }
    g.finish();
}

fn modes(c: &mut Criterion) {
    let mut g = c.benchmark_group("modes");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    let sizes: &[usize] = if full() { &[24, 200, 1000] } else { &[24, 200] };
    for &n in sizes {
        let Some(m) = model(n) else { continue };
        g.bench_function(BenchmarkId::new("with_vectors", n), |b| {
            b.iter(|| entries::modes(black_box(&m.linear)).unwrap())
        });
    }
    g.finish();
}

fn zeros(c: &mut Criterion) {
    let mut g = c.benchmark_group("zeros");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for n in [24, size(200, 24)] {
        let Some(m) = model(n) else { continue };
        let lm = &m.linear;
        let o = lm.output_index("d_f_z").unwrap();
        g.bench_function(BenchmarkId::new("one_path", n), |b| {
            b.iter(|| entries::zeros(black_box(lm), o, 0).unwrap())
        });
        if !full() {
            break;
        }
    }
    g.finish();
}

fn time(c: &mut Criterion) {
    let mut g = c.benchmark_group("time");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    let steps = size(1_000_000, 100_000);
    for n in [3, 24] {
        let Some(m) = model(n) else { continue };
        let (exc, opts) = entries::time_case(steps);
        let outs = entries::displacement_outputs(&m.linear);
        g.throughput(Throughput::Elements(steps as u64));
        g.bench_function(BenchmarkId::new(format!("n{n}"), steps), |b| {
            b.iter(|| entries::time(black_box(&m.linear), &exc, &opts, &outs).unwrap())
        });
    }
    g.finish();
}

fn setup(c: &mut Criterion) {
    let mut g = c.benchmark_group("setup");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for n in [200, size(1000, 200)] {
        let Some(m) = model(n) else { continue };
        g.bench_function(BenchmarkId::new("reduce", n), |b| {
            b.iter(|| entries::setup(black_box(&m.linear)).unwrap())
        });
        if !full() {
            break;
        }
    }
    g.finish();
}

criterion_group!(benches, frf, cost_vs_n, modes, zeros, time, setup);
criterion_main!(benches);
