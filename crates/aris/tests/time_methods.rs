//! The fast time-response paths against the reference: the per-step dense stepping as it was
//! before the fast paths (`z_{k+1} = e^{FΔt} z_k` with nalgebra, one strided dot product per
//! output and step, kept here verbatim as the independent reference), on random models of
//! 1–50 coordinates (damped and undamped, massless coordinates, rigid links), harmonic and
//! sampled (first-order hold) input. Agreement to 1e-9 of each channel's largest |value|:
//! both paths are exact discretisations, so they differ by rounding only (about 1e-13 here;
//! the modal path's own bound is κ(V)·ε ≤ 1e-10, see `aris::time::modal::MAX_CONDITION`).
#![allow(clippy::needless_range_loop)]

use aris::error::Error;
use aris::problems::sdof;
use aris::statespace::StateSpace;
use aris::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};
use aris::time::{
    bounded_exp, foh_matrices, simulate_outputs, simulate_sampled_with, simulate_with, Excitation,
    Harmonic, Start, TimeMethod, TimeOptions,
};
use nalgebra::{DMatrix, DVector};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;
const REL: f64 = 1e-9;

/// The reference harmonic stepping (the implementation before the fast paths): per output the
/// samples, then the input's; and per output the scale of its rounding, `max_k ‖C_o‖‖x(k)‖ +
/// |d_o u(k)|` (a state's rounding is relative to the whole state, which `C_o` maps).
fn reference_harmonic(
    lm: &LinearModel,
    exc: &Excitation,
    opts: &TimeOptions,
) -> (Vec<Vec<f64>>, Vec<f64>) {
    let ss = StateSpace::new(lm).unwrap();
    let steps = (opts.duration / opts.dt + 1e-9).floor() as usize;
    let n = ss.n_states();
    let nh = exc.harmonics.len();
    let na = n + 2 * nh;
    let mut f = DMatrix::zeros(na, na);
    f.view_mut((0, 0), (n, n)).copy_from(&ss.a);
    let bi = ss.b.column(exc.input).into_owned();
    for (k, h) in exc.harmonics.iter().enumerate() {
        let w = TWO_PI * h.frequency_hz;
        let (s, c) = (n + 2 * k, n + 2 * k + 1);
        for i in 0..n {
            f[(i, s)] = bi[i] * h.amplitude;
        }
        f[(s, c)] = w;
        f[(c, s)] = -w;
    }
    let phi = bounded_exp(&(&f * opts.dt), "reference").unwrap();
    let mut z = DVector::zeros(na);
    for (k, h) in exc.harmonics.iter().enumerate() {
        let p = h.phase_deg.to_radians();
        z[n + 2 * k] = p.sin();
        z[n + 2 * k + 1] = p.cos();
    }
    if opts.start == Start::SteadyState {
        for h in &exc.harmonics {
            let w = TWO_PI * h.frequency_hz;
            let m = DMatrix::from_fn(n, n, |i, j| {
                aris::frf::C64::new(-ss.a[(i, j)], if i == j { w } else { 0.0 })
            });
            let rhs =
                bi.map(|b| aris::frf::C64::from_polar(b * h.amplitude, h.phase_deg.to_radians()));
            let x = m.lu().solve(&rhs).unwrap();
            for i in 0..n {
                z[i] += x[i].im;
            }
        }
    }
    let ny = ss.c.nrows();
    let di = ss.d.column(exc.input).into_owned();
    let mut outputs = vec![Vec::with_capacity(steps + 2); ny + 1];
    let mut terms = vec![0.0_f64; ny];
    let mut znext = DVector::zeros(na);
    for _ in 0..=steps {
        let u: f64 = exc
            .harmonics
            .iter()
            .enumerate()
            .map(|(k, h)| h.amplitude * z[n + 2 * k])
            .sum();
        let x = z.rows(0, n);
        for o in 0..ny {
            if ss.proper[o] {
                outputs[o].push((ss.c.row(o) * x)[0] + di[o] * u);
                let t = ss.c.row(o).norm() * x.norm() + (di[o] * u).abs();
                terms[o] = terms[o].max(t);
            }
        }
        outputs[ny].push(u);
        phi.mul_to(&z, &mut znext);
        std::mem::swap(&mut z, &mut znext);
    }
    (outputs, terms)
}

/// The reference first-order hold (the implementation before the fast paths), and the terms'
/// size per output as for [`reference_harmonic`].
fn reference_foh(lm: &LinearModel, input: usize, u: &[f64], dt: f64) -> (Vec<Vec<f64>>, Vec<f64>) {
    let ss = StateSpace::new(lm).unwrap();
    let b = ss.b.column(input).into_owned();
    let bm = DMatrix::from_column_slice(b.len(), 1, b.as_slice());
    let (phi, g1, g2) = foh_matrices(&ss.a, &bm, dt).unwrap();
    let n = ss.n_states();
    let ny = ss.c.nrows();
    let mut x = DVector::zeros(n);
    let mut out = vec![Vec::with_capacity(u.len()); ny];
    let mut terms = vec![0.0_f64; ny];
    for k in 0..u.len() {
        for o in 0..ny {
            out[o].push((ss.c.row(o) * &x)[0] + ss.d[(o, input)] * u[k]);
            let t = ss.c.row(o).norm() * x.norm() + (ss.d[(o, input)] * u[k]).abs();
            terms[o] = terms[o].max(t);
        }
        if k + 1 < u.len() {
            x = &phi * &x + g1.column(0) * u[k] + g2.column(0) * (u[k + 1] - u[k]);
        }
    }
    (out, terms)
}

/// Largest difference over a channel, relative to the reference channel's largest |value|, or
/// to the rounding floor of the sum it is formed from if larger (`terms`: see
/// [`reference_harmonic`]; 1e-3·terms·1e-9 = 1e-12·terms ≈ the state's rounding after a few
/// thousand steps: an acceleration `−M⁻¹K x + M⁻¹b u` whose terms are 1e6 times its value, or a
/// displacement 1e-6 of the state's other entries, is exact only to that floor on either path).
fn rel_diff_t(a: &[f64], r: &[f64], terms: f64) -> f64 {
    let scale = r
        .iter()
        .fold(0.0_f64, |m, v| m.max(v.abs()))
        .max(1e-3 * terms);
    rel_scaled(a, r, scale)
}

/// Largest difference over a channel, relative to the reference channel's largest |value|.
fn rel_diff(a: &[f64], r: &[f64]) -> f64 {
    let scale = r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    rel_scaled(a, r, scale)
}

fn rel_scaled(a: &[f64], r: &[f64], scale: f64) -> f64 {
    assert_eq!(a.len(), r.len());
    let d = a
        .iter()
        .zip(r)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    if scale == 0.0 {
        d
    } else {
        d / scale
    }
}

#[path = "common/splitmix.rs"]
mod splitmix;
use splitmix::Rng;

/// A random grounded chain-like model: n coordinates, most with mass (some massless),
/// springs along the chain, to ground and between random pairs, dampers unless `undamped`,
/// rigid links between a few pairs, one force, outputs every displacement plus a velocity
/// and an acceleration.
fn random_model(rng: &mut Rng, n: usize, undamped: bool, rigid: bool) -> LinearModel {
    let mut lm = LinearModel::new();
    for i in 0..n {
        lm.coordinate(&format!("z{i}"));
    }
    let mut count = 0;
    let mut add = |lm: &mut LinearModel, kind, on| {
        count += 1;
        lm.add(Element::new(format!("e{count}"), kind, on)).unwrap();
    };
    for i in 0..n {
        if i == 0 || rng.uniform() < 0.85 {
            add(
                &mut lm,
                ElementKind::Inertia(rng.log_uniform(0.1, 100.0)),
                vec![(i, 1.0)],
            );
        }
        let on = if i == 0 {
            vec![(0, 1.0)]
        } else {
            vec![(i, 1.0), (i - 1, -1.0)]
        };
        add(
            &mut lm,
            ElementKind::Spring(rng.log_uniform(1e3, 1e6)),
            on.clone(),
        );
        if !undamped && rng.uniform() < 0.7 {
            add(
                &mut lm,
                ElementKind::Damper(rng.log_uniform(0.1, 100.0)),
                on,
            );
        }
    }
    for _ in 0..n / 3 {
        let (a, b) = (rng.below(n), rng.below(n));
        if a != b {
            add(
                &mut lm,
                ElementKind::Spring(rng.log_uniform(1e3, 1e5)),
                vec![(a, 1.0), (b, -0.7)],
            );
        }
    }
    if rigid && n >= 3 {
        for _ in 0..(n / 6).max(1) {
            let a = 1 + rng.below(n - 1);
            add(&mut lm, ElementKind::Rigid, vec![(a, 1.0), (a - 1, -0.5)]);
        }
    }
    let f = rng.below(n);
    lm.add_input(Input {
        name: "f".into(),
        on: vec![(f, 1.0)],
    })
    .unwrap();
    for i in 0..n {
        lm.add_output(Output::of(
            format!("x{i}"),
            "m/N",
            Quantity::Displacement,
            vec![(i, 1.0)],
        ))
        .unwrap();
    }
    let j = rng.below(n);
    lm.add_output(Output::of("v", "m/s/N", Quantity::Velocity, vec![(j, 1.0)]))
        .unwrap();
    lm.add_output(Output::of(
        "a",
        "m/s²/N",
        Quantity::Acceleration,
        vec![(j, 1.0)],
    ))
    .unwrap();
    lm
}

fn compare_harmonic(lm: &LinearModel, exc: &Excitation, opts: &TimeOptions, tag: &str) -> bool {
    let (reference, terms) = reference_harmonic(lm, exc, opts);
    let dense = simulate_with(lm, exc, opts, TimeMethod::Dense).unwrap();
    assert_eq!(dense.stepping.method, TimeMethod::Dense);
    let modal = simulate_with(lm, exc, opts, TimeMethod::Modal);
    let ny = lm.outputs().len();
    for o in 0..ny {
        if dense.unavailable[o].is_some() {
            assert!(reference[o].is_empty());
            continue;
        }
        let d = rel_diff_t(&dense.outputs[o], &reference[o], terms[o]);
        assert!(d < REL, "{tag}: dense output {o} differs by {d:e}");
        if let Ok(m) = &modal {
            let d = rel_diff_t(&m.outputs[o], &reference[o], terms[o]);
            assert!(
                d < REL,
                "{tag}: modal output {o} differs by {d:e} ({:?})",
                m.stepping
            );
        }
    }
    // The reference's oscillator is stepped too (its rounding grows with the steps).
    let d = rel_diff(&dense.input, &reference[ny]);
    assert!(d < REL, "{tag}: dense input differs by {d:e}");
    match modal {
        Ok(m) => {
            assert_eq!(m.stepping.method, TimeMethod::Modal);
            let d = rel_diff(&m.input, &reference[ny]);
            assert!(d < REL, "{tag}: modal input differs by {d:e}");
            // The modal input is the closed form, not a stepped oscillator.
            let amp: f64 = exc.harmonics.iter().map(|h| h.amplitude.abs()).sum();
            for (k, &t) in m.t.iter().enumerate() {
                let u: f64 = exc
                    .harmonics
                    .iter()
                    .map(|h| {
                        h.amplitude * (TWO_PI * h.frequency_hz * t + h.phase_deg.to_radians()).sin()
                    })
                    .sum();
                assert!((m.input[k] - u).abs() < 1e-12 * amp, "{tag}: input at {t}");
            }
            assert_eq!(m.t, dense.t);
            true
        }
        Err(Error::Untrusted { .. }) => false,
        Err(e) => panic!("{tag}: unexpected error {e}"),
    }
}

/// Fast dense and modal harmonic paths equal the reference stepping on random models.
#[test]
fn harmonic_paths_equal_reference_stepping_on_random_models() {
    let mut rng = Rng(0x5EED_0001);
    let (mut tried, mut modal) = (0, 0);
    for case in 0..48 {
        let n = match case % 4 {
            0 => 1 + rng.below(3),
            1 => 3 + rng.below(8),
            2 => 10 + rng.below(15),
            _ => 25 + rng.below(26),
        };
        let undamped = case % 3 == 0;
        let rigid = case % 5 == 1 || case % 5 == 3;
        let lm = random_model(&mut rng, n, undamped, rigid);
        if StateSpace::new(&lm).is_err() {
            continue;
        }
        let harmonics = (0..1 + rng.below(2))
            .map(|k| Harmonic {
                frequency_hz: rng.log_uniform(0.5, 60.0) * (k + 1) as f64,
                amplitude: rng.log_uniform(0.1, 1e3),
                phase_deg: 360.0 * rng.uniform(),
            })
            .collect();
        let exc = Excitation {
            input: 0,
            harmonics,
        };
        for start in [Start::FromRest, Start::SteadyState] {
            let opts = TimeOptions {
                dt: rng.log_uniform(2e-4, 2e-3),
                duration: 0.0,
                start,
            };
            // 1200–2500 samples: crosses several blocks and a partial last one.
            let opts = TimeOptions {
                duration: opts.dt * (1200 + rng.below(1300)) as f64,
                ..opts
            };
            tried += 1;
            if compare_harmonic(&lm, &exc, &opts, &format!("case {case} n {n} {start:?}")) {
                modal += 1;
            }
        }
    }
    assert!(tried >= 80, "only {tried} runs");
    // Random chains are diagonalisable with well-conditioned vectors: most runs go modal.
    assert!(modal * 4 >= tried * 3, "modal in {modal} of {tried} runs");
}

/// Fast dense and modal first-order-hold paths equal the reference on random models and a
/// random piecewise-linear input.
#[test]
fn sampled_paths_equal_reference_stepping_on_random_models() {
    let mut rng = Rng(0x5EED_0002);
    let (mut tried, mut modal) = (0, 0);
    for case in 0..32 {
        let n = [2, 5, 12, 30, 50][case % 5] - rng.below(2);
        let lm = random_model(&mut rng, n, case % 3 == 0, case % 4 == 1);
        if StateSpace::new(&lm).is_err() {
            continue;
        }
        let dt = rng.log_uniform(2e-4, 2e-3);
        let len = 1000 + rng.below(1500);
        let mut u = Vec::with_capacity(len);
        let mut v = 0.0;
        for k in 0..len {
            v += rng.uniform() - 0.5;
            u.push(v + 10.0 * (0.37 * k as f64 * dt * TWO_PI * 20.0).sin());
        }
        let (reference, terms) = reference_foh(&lm, 0, &u, dt);
        let dense = simulate_sampled_with(&lm, 0, &u, dt, TimeMethod::Dense).unwrap();
        tried += 1;
        for (o, r) in reference.iter().enumerate() {
            let d = rel_diff_t(&dense.outputs[o], r, terms[o]);
            assert!(d < REL, "case {case}: dense output {o} differs by {d:e}");
        }
        match simulate_sampled_with(&lm, 0, &u, dt, TimeMethod::Modal) {
            Ok(m) => {
                modal += 1;
                assert_eq!(m.stepping.method, TimeMethod::Modal);
                for (o, r) in reference.iter().enumerate() {
                    let d = rel_diff_t(&m.outputs[o], r, terms[o]);
                    assert!(
                        d < REL,
                        "case {case} n {n}: modal output {o} differs by {d:e}"
                    );
                }
            }
            Err(Error::Untrusted { .. }) => {}
            Err(e) => panic!("case {case}: {e}"),
        }
    }
    assert!(tried >= 28 && modal * 4 >= tried * 3, "{modal} of {tried}");
}

/// A free-free pair (a rigid-body mode: a double root at 0 with one eigenvector, defective):
/// the modal form is refused with the condition named, Auto steps densely and says why, and
/// the dense result still equals the reference (and the closed form of the rigid drift).
#[test]
fn defective_model_falls_back_to_dense_and_says_so() {
    let mut lm = LinearModel::new();
    let (a, b) = (lm.coordinate("a"), lm.coordinate("b"));
    for (name, kind, on) in [
        ("ma", ElementKind::Inertia(2.0), vec![(a, 1.0)]),
        ("mb", ElementKind::Inertia(3.0), vec![(b, 1.0)]),
        ("k", ElementKind::Spring(4e4), vec![(a, 1.0), (b, -1.0)]),
        ("c", ElementKind::Damper(5.0), vec![(a, 1.0), (b, -1.0)]),
    ] {
        lm.add(Element::new(name, kind, on)).unwrap();
    }
    lm.add_input(Input {
        name: "f".into(),
        on: vec![(a, 1.0)],
    })
    .unwrap();
    lm.add_output(Output::of(
        "xa",
        "m/N",
        Quantity::Displacement,
        vec![(a, 1.0)],
    ))
    .unwrap();
    let exc = Excitation::single(0, 7.0, 10.0);
    let opts = TimeOptions {
        dt: 1e-3,
        duration: 4.0,
        start: Start::FromRest,
    };
    match simulate_with(&lm, &exc, &opts, TimeMethod::Modal) {
        Err(Error::Untrusted { condition, .. }) => {
            assert!(
                condition.contains("condition") || condition.contains("defective"),
                "{condition}"
            )
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    let th = simulate_with(&lm, &exc, &opts, TimeMethod::Auto).unwrap();
    assert_eq!(th.stepping.method, TimeMethod::Dense);
    let note = th.stepping.note.clone().unwrap();
    assert!(
        note.contains("defective") || note.contains("singular"),
        "{note}"
    );
    let (reference, _) = reference_harmonic(&lm, &exc, &opts);
    assert!(rel_diff(&th.outputs[0], &reference[0]) < REL);
    // The mean motion: the centre of mass moves as F₀/(m_tot ω) · (t − sin ωt / ω) from rest.
    let (mt, w) = (5.0, TWO_PI * 7.0);
    let drift = 10.0 / (mt * w) * (4.0 - (w * 4.0).sin() / w);
    let last = *th.outputs[0].last().unwrap();
    // x_a = x_cg + relative motion (bounded by F₀/k·(m_b/m_tot)-ish, < 1e-3 of the drift).
    assert!((last / drift - 1.0).abs() < 1e-2, "{last} vs drift {drift}");
}

/// Excitation exactly at an undamped natural frequency from rest (a secular response,
/// t·sin ωt, not a sum of the modes' exponentials): Auto falls back to dense, which equals
/// the closed form x(t) = F₀/(2k) (sin ωt − ωt cos ωt) (Thomson, §3.1, the limit ω → ω_n).
#[test]
fn excitation_at_an_undamped_root_falls_back_to_dense() {
    let (m, k, f0) = (2.0, 5.0e4, 30.0);
    let lm = sdof(m, k, 0.0);
    let wn = (k / m).sqrt();
    let exc = Excitation::single(0, wn / TWO_PI, f0);
    let opts = TimeOptions {
        dt: 3.1e-4,
        duration: 2.0,
        start: Start::FromRest,
    };
    let th = simulate_with(&lm, &exc, &opts, TimeMethod::Auto).unwrap();
    assert_eq!(th.stepping.method, TimeMethod::Dense);
    let note = th.stepping.note.clone().unwrap();
    assert!(note.contains("root") || note.contains("singular"), "{note}");
    let peak = f0 / (2.0 * k) * wn * 2.0;
    for (n, &t) in th.t.iter().enumerate() {
        let x = f0 / (2.0 * k) * ((wn * t).sin() - wn * t * (wn * t).cos());
        assert!((th.outputs[0][n] - x).abs() < 1e-10 * peak, "t = {t}");
    }
    assert!(matches!(
        simulate_with(&lm, &exc, &opts, TimeMethod::Modal),
        Err(Error::Untrusted { .. })
    ));
}

/// A short run is stepped densely under Auto (the eigendecomposition would not pay), and a
/// long one on the same model modally; both equal the reference.
#[test]
fn auto_chooses_by_run_length() {
    let lm = sdof(1.0, 4.0e4, 20.0);
    let exc = Excitation::single(0, 13.0, 2.0);
    let short = TimeOptions {
        dt: 1e-3,
        duration: 2e-3,
        start: Start::FromRest,
    };
    let th = simulate_with(&lm, &exc, &short, TimeMethod::Auto).unwrap();
    assert_eq!(th.stepping.method, TimeMethod::Dense);
    let long = TimeOptions {
        duration: 3.0,
        ..short
    };
    let th = simulate_with(&lm, &exc, &long, TimeMethod::Auto).unwrap();
    assert_eq!(th.stepping.method, TimeMethod::Modal);
    assert!(th.stepping.eigenvector_condition.unwrap() < 10.0);
    let (reference, _) = reference_harmonic(&lm, &exc, &long);
    for o in 0..3 {
        assert!(rel_diff(&th.outputs[o], &reference[o]) < REL);
    }
}

/// Three identical damped absorbers on one mass: their antisymmetric motions share a double
/// root (exactly, by symmetry), whose computed eigenvectors are nearly parallel. The modal
/// path takes that root as a 2 × 2 block (an invariant subspace by inverse iteration) instead
/// of refusing, and equals the reference stepping, from rest and on the steady state.
#[test]
fn repeated_roots_by_symmetry_are_taken_as_a_block() {
    let lm = symmetric_model();
    let exc = Excitation::single(0, 15.0, 100.0);
    for start in [Start::FromRest, Start::SteadyState] {
        let opts = TimeOptions {
            dt: 5e-4,
            duration: 3.0,
            start,
        };
        let th = simulate_with(&lm, &exc, &opts, TimeMethod::Auto).unwrap();
        assert_eq!(th.stepping.method, TimeMethod::Modal, "{:?}", th.stepping);
        assert!(th.stepping.eigenvector_condition.unwrap() < 1e3);
        let (reference, terms) = reference_harmonic(&lm, &exc, &opts);
        for o in 0..4 {
            let d = rel_diff_t(&th.outputs[o], &reference[o], terms[o]);
            assert!(d < REL, "{start:?} output {o}: {d:e}");
        }
    }
}

/// A main mass carrying three identical absorbers: a root repeated three times by symmetry.
/// Outputs: the four displacements.
fn symmetric_model() -> LinearModel {
    let mut lm = LinearModel::new();
    let main = lm.coordinate("main");
    lm.add(Element::new(
        "M",
        ElementKind::Inertia(10.0),
        vec![(main, 1.0)],
    ))
    .unwrap();
    lm.add(Element::new(
        "K",
        ElementKind::Spring(1e5),
        vec![(main, 1.0)],
    ))
    .unwrap();
    lm.add(Element::new(
        "C",
        ElementKind::Damper(20.0),
        vec![(main, 1.0)],
    ))
    .unwrap();
    for i in 0..3 {
        let z = lm.coordinate(&format!("a{i}"));
        for (name, kind, on) in [
            ("m", ElementKind::Inertia(1.0), vec![(z, 1.0)]),
            ("k", ElementKind::Spring(2e4), vec![(z, 1.0), (main, -1.0)]),
            ("c", ElementKind::Damper(2.0), vec![(z, 1.0), (main, -1.0)]),
        ] {
            lm.add(Element::new(format!("{name}{i}"), kind, on))
                .unwrap();
        }
    }
    lm.add_input(Input {
        name: "f".into(),
        on: vec![(main, 1.0)],
    })
    .unwrap();
    for (i, c) in ["main", "a0", "a1", "a2"].iter().enumerate() {
        lm.add_output(Output::of(
            *c,
            "m/N",
            Quantity::Displacement,
            vec![(i, 1.0)],
        ))
        .unwrap();
    }
    lm
}

/// `simulate_outputs` against the full run and the reference stepping: a requested output's
/// samples are the full run's, bit for bit on the modal path (each row is evaluated on its
/// own) and to rounding on the dense one; the others read as not requested; an index past
/// the outputs is refused. 40 001 samples (39 blocks of 1024 and a partial one: whole tiles
/// of the product kernel and its edges) on the symmetric model (a block of repeated roots)
/// and on a random 12-coordinate chain.
#[test]
fn selected_outputs_equal_the_full_run() {
    let mut rng = Rng(0x5EED_0051);
    let models = [symmetric_model(), random_model(&mut rng, 12, false, false)];
    for (m, lm) in models.iter().enumerate() {
        let ny = lm.outputs().len();
        let exc = Excitation::single(0, 15.0, 100.0);
        let opts = TimeOptions {
            dt: 5e-5,
            duration: 2.0,
            start: Start::FromRest,
        };
        let pick: Vec<usize> = (0..ny).filter(|o| o % 2 == 1).collect();
        for method in [TimeMethod::Modal, TimeMethod::Dense] {
            let full = simulate_with(lm, &exc, &opts, method).unwrap();
            let some = simulate_outputs(lm, &exc, &opts, method, &pick).unwrap();
            assert_eq!(some.stepping.method, method);
            assert_eq!(some.t, full.t);
            assert_eq!(some.input, full.input);
            for o in 0..ny {
                if pick.contains(&o) {
                    let (a, b) = (some.output(o).unwrap(), full.output(o).unwrap());
                    if method == TimeMethod::Modal {
                        assert!(
                            a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                            "model {m} output {o}: modal samples differ from the full run's"
                        );
                    } else {
                        let d = rel_diff(a, b);
                        assert!(d < 1e-13, "model {m} output {o}: dense {d:e}");
                    }
                } else {
                    assert!(some.outputs[o].is_empty());
                    match some.output(o) {
                        Err(Error::NotRequested { output }) => {
                            assert_eq!(output, lm.outputs()[o].name)
                        }
                        r => panic!("model {m} output {o}: {r:?}"),
                    }
                }
            }
        }
        // The modal samples against the reference stepping.
        let (reference, terms) = reference_harmonic(lm, &exc, &opts);
        let th = simulate_outputs(lm, &exc, &opts, TimeMethod::Modal, &pick).unwrap();
        assert_eq!(th.t.len(), 40_001);
        for &o in &pick {
            let d = rel_diff_t(&th.outputs[o], &reference[o], terms[o]);
            assert!(d < REL, "model {m} output {o}: {d:e} from the reference");
        }
        match simulate_outputs(lm, &exc, &opts, TimeMethod::Auto, &[ny]) {
            Err(Error::InvalidArgument { what, .. }) => assert!(what.contains(&ny.to_string())),
            r => panic!("index {ny} of {ny} outputs: {:?}", r.map(|t| t.stepping)),
        }
    }
}
