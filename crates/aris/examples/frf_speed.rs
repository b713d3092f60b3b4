//! Points per second of each frequency-response path, measured in one run (ratios, not
//! absolute times, are what to read): `cargo run --release -p aris --example frf_speed`.

use std::time::Instant;

use aris::frf::{observe, solve_at, FrfOptions, FrfPlan, Method, C64};
use aris::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};

/// A grounded, damped chain of `n` masses, force at the end, displacement of the first.
fn chain(n: usize) -> LinearModel {
    let mut lm = LinearModel::new();
    for i in 0..n {
        lm.coordinate(&format!("z{i}"));
    }
    for i in 0..n {
        let on = if i == 0 {
            vec![(0, 1.0)]
        } else {
            vec![(i, 1.0), (i - 1, -1.0)]
        };
        let u = (i as f64 * 0.37) % 1.0;
        lm.add(Element::new(
            format!("m{i}"),
            ElementKind::Inertia(1.0 + 3.0 * u),
            vec![(i, 1.0)],
        ))
        .unwrap();
        lm.add(Element::new(
            format!("k{i}"),
            ElementKind::Spring(1e5 * (1.0 + u)),
            on.clone(),
        ))
        .unwrap();
        lm.add(Element::new(
            format!("c{i}"),
            ElementKind::Damper(5.0 + u),
            on,
        ))
        .unwrap();
    }
    lm.add_input(Input {
        name: "f".into(),
        on: vec![(n - 1, 1.0)],
    })
    .unwrap();
    lm.add_output(Output::of(
        "x",
        "m/N",
        Quantity::Displacement,
        vec![(0, 1.0)],
    ))
    .unwrap();
    lm
}

/// CPU time of the calling thread, s (Linux: /proc/thread-self/schedstat, ns on CPU); on a
/// machine shared with other jobs this, not the wall clock, measures the work of a one-thread
/// run.
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

/// Returns points per CPU-second of the calling thread (meaningful for one-thread runs) and
/// prints it beside the wall-clock rate.
fn rate(label: &str, points: usize, mut f: impl FnMut()) -> f64 {
    f();
    let t = Instant::now();
    let c = thread_cpu_s();
    f();
    let cpu = thread_cpu_s() - c;
    let s = t.elapsed().as_secs_f64();
    let r = points as f64 / cpu;
    println!(
        "{label:40} {points:>9} points {s:8.4} s wall {:10.3e}/s, {cpu:8.4} s cpu {r:10.3e}/s",
        points as f64 / s
    );
    r
}

fn main() {
    for (n, npts, nref) in [
        (3, 1_000_000, 20_000),
        (24, 100_000, 5_000),
        (200, 1_000, 50),
    ] {
        let lm = chain(n);
        let hz: Vec<f64> = (0..npts)
            .map(|i| 1.0 + 1999.0 * i as f64 / (npts - 1) as f64)
            .collect();
        let r = lm.reduce().unwrap();
        let reference = rate(&format!("n={n} reference solve_at, 1 thread"), nref, || {
            let mut acc = C64::new(0.0, 0.0);
            for &f in &hz[..nref] {
                let w = std::f64::consts::TAU * f;
                let q = solve_at(&r, w).unwrap();
                acc += observe(&r.outputs[0], &q, 0, w);
            }
            std::hint::black_box(acc);
        });
        for (m, par) in [
            (Method::Direct, false),
            (Method::Small, false),
            (Method::Modal, false),
        ] {
            if m == Method::Small && n > 8 {
                continue;
            }
            // FRF_SPEED_ONLY=small|modal|direct: one path (for a profiler).
            if let Ok(only) = std::env::var("FRF_SPEED_ONLY") {
                if format!("{m:?}").to_lowercase() != only {
                    continue;
                }
            }
            let opts = FrfOptions {
                method: m,
                parallel: par,
                points_hint: None,
            };
            let plan = FrfPlan::new(&lm, &[(0, 0)], &opts).unwrap();
            let mut out = vec![Vec::new()];
            let pts = if m == Method::Direct {
                npts.min(nref * 10)
            } else {
                npts
            };
            let x = rate(
                &format!(
                    "n={n} {} ({}) {}",
                    plan.method().path.as_str(),
                    if par { "2 threads" } else { "1 thread" },
                    ""
                ),
                pts,
                || {
                    plan.eval_into(&hz[..pts], &mut out).unwrap();
                },
            );
            println!("{:40} ratio to reference (cpu): {:.1}", "", x / reference);
        }
    }
}
