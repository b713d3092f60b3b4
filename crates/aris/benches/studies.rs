//! Criterion benches of the design studies, one group per study kind, on the Table 2
//! hydraulic rig (`examples/braun1980-hydraulic.toml`):
//!
//! * `sweep`: `isolator.m_d` over 41 values, metrics `antiresonance_hz` and
//!   `isolation_efficiency.4P` (the README's sweep);
//! * `sensitivity`: the exact ∂ln f_a/∂ln p of every parameter (dual numbers);
//! * `monte_carlo`: 400 samples of the tolerance study of `examples/studies/` (k_D, M_D,
//!   A_s, k_v), metrics `antiresonance_hz` and `isolation_efficiency.4P`;
//! * `monte_carlo_band`: issue 9's workload — designs × frequencies of |T| with the peak on
//!   the grid and |T| at 4Ω ([`aris::study::band_responses`]) — against designs (1e2 … 1e4 at
//!   500 frequencies) and frequencies (100 … 2000 at 1e3 designs): time per element is flat
//!   when the cost is linear;
//! * `rpm_robustness`: η at 4Ω over ±10 % rpm, 201 speeds.
//!
//! `ARIS_BENCH_FULL=1` adds the 1e4-design point of `monte_carlo_band`'s design curve
//! (default: up to 3e3). Ratios against numpy come from `bench/studies.py`, which times both
//! sides in one run.

use std::hint::black_box;
use std::time::Duration;

use aris::frf::C64;
use aris::metrics::{Metric, MetricOptions};
use aris::montecarlo::{draw, monte_carlo, Distribution, Sampling};
use aris::params::ParameterSpace;
use aris::study::{band_responses, sweep, Axis, Spacing};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

const MODEL: &str = include_str!("../../../examples/braun1980-hydraulic.toml");

fn full() -> bool {
    std::env::var_os("ARIS_BENCH_FULL").is_some_and(|v| v != "0")
}

fn space() -> ParameterSpace {
    ParameterSpace::from_toml(MODEL)
        .and_then(|s| s.with_rotor_if_missing(4, 383.0))
        .expect("the example file is valid")
}

fn metrics(s: &ParameterSpace) -> Vec<Metric> {
    ["antiresonance_hz", "isolation_efficiency.4P"]
        .iter()
        .map(|n| Metric::parse(n, s.base()).expect("a rig metric"))
        .collect()
}

/// The tolerance parameters (index, distribution): ±2 %, ±5 %, ±0.5 %, ±10 % at 3σ.
fn tolerances(s: &ParameterSpace) -> Vec<(usize, Distribution)> {
    [
        ("isolator.k_d", 0.02),
        ("isolator.m_d", 0.05),
        ("isolator.a_s", 0.005),
        ("isolator.k_v", 0.10),
    ]
    .iter()
    .map(|&(p, tol)| {
        let i = s.index(p).expect("the example writes it");
        let v = s.parameters()[i].value;
        (
            i,
            Distribution::from_tolerance(v, tol * v, 3.0).expect("valid"),
        )
    })
    .collect()
}

fn study_sweep(c: &mut Criterion) {
    let s = space();
    let m = metrics(&s);
    let axis = Axis {
        parameter: s.index("isolator.m_d").unwrap(),
        values: Spacing::Linear {
            from: 1.1,
            to: 1.5,
            points: 41,
        }
        .values()
        .unwrap(),
    };
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    g.throughput(Throughput::Elements(41));
    g.bench_function("m_d_41", |b| {
        b.iter(|| {
            sweep(
                &s,
                black_box(std::slice::from_ref(&axis)),
                &m,
                &MetricOptions::default(),
                &|_| {},
            )
            .unwrap()
        })
    });
    g.finish();
}

fn study_sensitivity(c: &mut Criterion) {
    let s = space();
    let m = Metric::parse("antiresonance_undamped_hz", s.base()).unwrap();
    let all: Vec<usize> = (0..s.parameters().len()).collect();
    let mut g = c.benchmark_group("sensitivity");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    g.bench_function("all_parameters", |b| {
        b.iter(|| aris::sensitivity::sensitivities(&s, &m, black_box(&all)).unwrap())
    });
    g.finish();
}

fn study_monte_carlo(c: &mut Criterion) {
    let s = space();
    let m = metrics(&s);
    let p = tolerances(&s);
    let mut g = c.benchmark_group("monte_carlo");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.throughput(Throughput::Elements(400));
    g.bench_function("tolerances_400", |b| {
        b.iter(|| {
            monte_carlo(
                &s,
                &p,
                &m,
                &[],
                black_box(400),
                1,
                Sampling::LatinHypercube,
                &MetricOptions::default(),
                &|_| {},
            )
            .unwrap()
        })
    });
    g.finish();
}

/// Peak |T| on the grid and |T| at the last frequency (4Ω).
fn band_metrics(h: &[C64]) -> (f64, f64) {
    let peak = h[..h.len() - 1]
        .iter()
        .map(|v| v.norm())
        .fold(0.0, f64::max);
    (peak, h[h.len() - 1].norm())
}

fn study_monte_carlo_band(c: &mut Criterion) {
    let s = space();
    let p = tolerances(&s);
    let dists: Vec<Distribution> = p.iter().map(|x| x.1).collect();
    let mut g = c.benchmark_group("monte_carlo_band");
    g.sample_size(10).measurement_time(Duration::from_secs(4));
    let mut cases: Vec<(usize, usize)> = vec![(100, 500), (300, 500), (1000, 500), (3000, 500)];
    if full() {
        cases.push((10_000, 500));
    }
    cases.extend([(1000, 100), (1000, 1000), (1000, 2000)]);
    for (designs, points) in cases {
        let samples = draw(&dists, designs, 1, Sampling::Plain);
        let mut freqs = aris::frf::sweep(5.0, 60.0, points, false).unwrap();
        freqs.push(4.0 * 383.0 / 60.0);
        let design = |i: usize| -> Vec<(usize, f64)> {
            p.iter()
                .map(|x| x.0)
                .zip(samples[i].iter().copied())
                .collect()
        };
        g.throughput(Throughput::Elements((designs * freqs.len()) as u64));
        // `modal`: the study kernel (aris::frf::batch); `auto`: every design rebuilt from the
        // file and planned by the engine.
        for (label, method) in [
            ("modal", aris::frf::Method::Modal),
            ("auto", aris::frf::Method::Auto),
        ] {
            let id = BenchmarkId::new(format!("{label}_points{points}"), designs);
            g.bench_function(id, |b| {
                b.iter(|| {
                    band_responses(
                        &s,
                        designs,
                        &design,
                        "transmissibility",
                        "f_r",
                        black_box(&freqs),
                        method,
                        &|_, h| band_metrics(h),
                        &|_| {},
                    )
                    .unwrap()
                })
            });
        }
    }
    g.finish();
}

fn study_rpm(c: &mut Criterion) {
    let s = space();
    let mut g = c.benchmark_group("rpm_robustness");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    g.throughput(Throughput::Elements(201));
    g.bench_function("band_10pct_201", |b| {
        b.iter(|| {
            aris::robustness::rpm_robustness(
                s.base(),
                None,
                0.9 * 383.0,
                1.1 * 383.0,
                black_box(201),
                0.9,
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(
    studies,
    study_sweep,
    study_sensitivity,
    study_monte_carlo,
    study_monte_carlo_band,
    study_rpm
);
criterion_main!(studies);
