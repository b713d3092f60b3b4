//! Times the time-history engine on the peers' W2 workload (u = sin(2π·20·t), Δt = 1e-4 s,
//! from rest, the n displacements at every step) on matrices written by
//! `scripts/time_bench.py` (`M`, `C`, `K`, `F` as whitespace-separated text), beside the
//! implementation before the fast paths (per-step nalgebra stepping, kept here as "before").
//!
//! `cargo run --release -p aris --example time_bench -- DIR N STEPS` reads `DIR/model{N}.txt`,
//! prints one line of timings (JSON) and writes the FOH and exact results as raw f64
//! (`DIR/aris_foh{N}.bin`, `DIR/aris_exact{N}.bin`, sample-major) for the script to compare.
use std::time::Instant;

use aris::statespace::StateSpace;
use aris::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};
use aris::time::{
    bounded_exp, simulate_sampled_with, simulate_with, Excitation, Start, TimeMethod, TimeOptions,
};
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// A symmetric PSD matrix as elements: `Σ λ_i v_i v_iᵀ`, one element per positive λ_i.
fn add_psd(lm: &mut LinearModel, name: &str, m: &DMatrix<f64>, kind: fn(f64) -> ElementKind) {
    let n = m.nrows();
    let e = SymmetricEigen::new(m.clone());
    let top = e.eigenvalues.iter().fold(0.0_f64, |a, &b| a.max(b));
    for i in 0..n {
        let l = e.eigenvalues[i];
        if l > 1e-13 * top {
            let on = (0..n).map(|j| (j, e.eigenvectors[(j, i)])).collect();
            lm.add(Element::new(format!("{name}{i}"), kind(l), on))
                .unwrap();
        }
    }
}

fn read(path: &str) -> (usize, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, Vec<f64>) {
    let text = std::fs::read_to_string(path).unwrap();
    let v: Vec<f64> = text
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect();
    let n = v[0] as usize;
    let mat = |k: usize| DMatrix::from_row_slice(n, n, &v[1 + k * n * n..1 + (k + 1) * n * n]);
    let f = v[1 + 3 * n * n..1 + 3 * n * n + n].to_vec();
    (n, mat(0), mat(1), mat(2), f)
}

fn model(m: &DMatrix<f64>, c: &DMatrix<f64>, k: &DMatrix<f64>, f: &[f64]) -> LinearModel {
    let n = m.nrows();
    let mut lm = LinearModel::new();
    for i in 0..n {
        lm.coordinate(&format!("q{i}"));
    }
    add_psd(&mut lm, "m", m, ElementKind::Inertia);
    add_psd(&mut lm, "c", c, ElementKind::Damper);
    add_psd(&mut lm, "k", k, ElementKind::Spring);
    lm.add_input(Input {
        name: "f".into(),
        on: f
            .iter()
            .enumerate()
            .filter(|(_, &x)| x != 0.0)
            .map(|(i, &x)| (i, x))
            .collect(),
    })
    .unwrap();
    for i in 0..n {
        lm.add_output(Output::of(
            format!("x{i}"),
            "m",
            Quantity::Displacement,
            vec![(i, 1.0)],
        ))
        .unwrap();
    }
    lm
}

/// The stepping before the fast paths (as in tests/time_methods.rs), outputs only.
fn before(lm: &LinearModel, exc: &Excitation, opts: &TimeOptions) -> Vec<Vec<f64>> {
    let ss = StateSpace::new(lm).unwrap();
    let steps = (opts.duration / opts.dt + 1e-9).floor() as usize;
    let n = ss.n_states();
    let na = n + 2;
    let mut f = DMatrix::zeros(na, na);
    f.view_mut((0, 0), (n, n)).copy_from(&ss.a);
    let h = exc.harmonics[0];
    let w = 2.0 * std::f64::consts::PI * h.frequency_hz;
    for i in 0..n {
        f[(i, n)] = ss.b[(i, 0)] * h.amplitude;
    }
    f[(n, n + 1)] = w;
    f[(n + 1, n)] = -w;
    let phi = bounded_exp(&(&f * opts.dt), "before").unwrap();
    let mut z = DVector::zeros(na);
    z[n + 1] = 1.0;
    let mut out = vec![Vec::with_capacity(steps + 1); ss.c.nrows()];
    let mut zn = DVector::zeros(na);
    for _ in 0..=steps {
        let x = z.rows(0, n);
        for (o, series) in out.iter_mut().enumerate() {
            series.push((ss.c.row(o) * x)[0]);
        }
        phi.mul_to(&z, &mut zn);
        std::mem::swap(&mut z, &mut zn);
    }
    out
}

fn best<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut t_best = f64::INFINITY;
    let mut last = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        let r = f();
        t_best = t_best.min(t0.elapsed().as_secs_f64());
        last = Some(r);
    }
    (t_best, last.unwrap())
}

fn write_bin(path: &str, series: &[Vec<f64>]) {
    let len = series[0].len();
    let mut bytes = Vec::with_capacity(len * series.len() * 8);
    for k in 0..len {
        for s in series {
            bytes.extend_from_slice(&s[k].to_le_bytes());
        }
    }
    std::fs::write(path, bytes).unwrap();
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (dir, n_arg, steps): (&str, usize, usize) = (
        &args[1],
        args[2].parse().unwrap(),
        args[3].parse::<f64>().unwrap() as usize,
    );
    let (n, m, c, k, f) = read(&format!("{dir}/model{n_arg}.txt"));
    let lm = model(&m, &c, &k, &f);
    let dt = 1e-4;
    let exc = Excitation::single(0, 20.0, 1.0);
    // `steps` samples, t = 0 … (steps − 1)Δt, as the peers' script.
    let opts = TimeOptions {
        dt,
        duration: (steps - 1) as f64 * dt,
        start: Start::FromRest,
    };
    let u: Vec<f64> = (0..steps)
        .map(|s| (2.0 * std::f64::consts::PI * 20.0 * s as f64 * dt).sin())
        .collect();
    let reps = 5;
    let (t_auto, exact) = best(reps, || {
        simulate_with(&lm, &exc, &opts, TimeMethod::Auto).unwrap()
    });
    let (t_dense, dense) = best(reps, || {
        simulate_with(&lm, &exc, &opts, TimeMethod::Dense).unwrap()
    });
    let (t_foh, foh) = best(reps, || {
        simulate_sampled_with(&lm, 0, &u, dt, TimeMethod::Auto).unwrap()
    });
    let (t_foh_dense, foh_dense) = best(reps, || {
        simulate_sampled_with(&lm, 0, &u, dt, TimeMethod::Dense).unwrap()
    });
    let (t_before, old) = best(1.max(reps / 2), || before(&lm, &exc, &opts));
    let rel = |a: &[Vec<f64>], b: &[Vec<f64>]| {
        let mut worst = 0.0_f64;
        for (x, y) in a.iter().zip(b) {
            let s = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let d = x
                .iter()
                .zip(y)
                .fold(0.0_f64, |m, (p, q)| m.max((p - q).abs()));
            worst = worst.max(d / s);
        }
        worst
    };
    if let Some(note) = &exact.stepping.note {
        eprintln!("exact: dense because {note}");
    }
    if let Some(note) = &foh.stepping.note {
        eprintln!("foh: dense because {note}");
    }
    write_bin(&format!("{dir}/aris_foh{n_arg}.bin"), &foh.outputs);
    write_bin(&format!("{dir}/aris_exact{n_arg}.bin"), &exact.outputs);
    println!(
        "{{\"n\": {n}, \"steps\": {steps}, \"exact_auto_s\": {t_auto:.6}, \"exact_method\": \"{:?}\", \
         \"exact_dense_s\": {t_dense:.6}, \"foh_auto_s\": {t_foh:.6}, \"foh_method\": \"{:?}\", \
         \"foh_dense_s\": {t_foh_dense:.6}, \"before_s\": {t_before:.6}, \"kappa\": {}, \
         \"exact_vs_dense\": {:.2e}, \"exact_vs_before\": {:.2e}, \"foh_vs_dense\": {:.2e}}}",
        exact.stepping.method,
        foh.stepping.method,
        exact.stepping.eigenvector_condition.map_or("null".to_string(), |k| format!("{k:.3e}")),
        rel(&exact.outputs, &dense.outputs),
        rel(&exact.outputs, &old),
        rel(&foh.outputs, &foh_dense.outputs),
    );
}
