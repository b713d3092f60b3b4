//! Every frequency-response path against the direct reference.
//!
//! The reference is the original per-frequency solve: `aris::frf::solve_at` (nalgebra's
//! equilibrated LU with partial pivoting, every input) followed by `aris::frf::observe`. Each
//! path (small-direct, direct, modal, auto) must agree with it to 1e-9 of the channel's size
//! over the sweep (`max |H_ref|`): away from exact zeros relative errors mean nothing, so
//! complex values are compared scaled by that norm. Where the reference itself is sensitive
//! (a point next to an undamped resonance) both sides carry an error of about
//! `ε·κ(Z̃)·‖y‖‖x‖` (backward error times the condition of the equilibrated dynamic
//! stiffness, `x = Z⁻¹b`); the tolerance adds `1e-13·κ(Z̃)·‖y‖‖x‖` (≈ 500 ε, a margin for
//! n ≤ 300) for that, and nothing else. A reference error (a singular point) must be the
//! same error from every path.
#![allow(clippy::needless_range_loop)]

mod common;
use aris::frf::{
    frequency_response_with, observe, solve_at, FrfOptions, FrfPlan, Method, Path, C64,
};
use aris::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};
use aris::Error;
use common::cases;
use nalgebra::DMatrix;
use proptest::prelude::*;

const TAU: f64 = std::f64::consts::TAU;

/// `h[ch][f]` and the sensitivity bound `[ch][f]`.
type Reference = (Vec<Vec<C64>>, Vec<Vec<f64>>);

/// Reference values `h[ch][f]` with the per-point sensitivity `ε-bound[ch][f]`, or the first
/// error.
fn reference(lm: &LinearModel, pairs: &[(usize, usize)], hz: &[f64]) -> Result<Reference, Error> {
    let r = lm.reduce()?;
    let n = r.m.nrows();
    let mut h = vec![Vec::new(); pairs.len()];
    let mut sens = vec![Vec::new(); pairs.len()];
    for &f in hz {
        let w = TAU * f;
        let q = solve_at(&r, w)?;
        // κ of the equilibrated dynamic stiffness (an SVD: independent of the LU).
        let z = DMatrix::from_fn(n, n, |i, j| {
            C64::new(r.k[(i, j)] - w * w * r.m[(i, j)], w * r.c[(i, j)])
        });
        let d: Vec<f64> = (0..n)
            .map(|i| {
                let a = z[(i, i)].norm();
                if a > 0.0 && a.is_finite() {
                    1.0 / a.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        let zs = DMatrix::from_fn(n, n, |i, j| z[(i, j)] * (d[i] * d[j]));
        let sv = zs.singular_values();
        let kappa = sv.max() / sv.min();
        for (ch, &(o, i)) in pairs.iter().enumerate() {
            let v = observe(&r.outputs[o], &q, i, w);
            if !(v.re.is_finite() && v.im.is_finite()) {
                return Err(Error::Untrusted {
                    what: "overflow".into(),
                    condition: String::new(),
                });
            }
            let out = &r.outputs[o];
            let ynorm = (0..n)
                .map(|k| {
                    C64::new(
                        out.displacement[k] - w * w * out.acceleration[k],
                        w * out.velocity[k],
                    )
                    .norm_sqr()
                })
                .sum::<f64>()
                .sqrt();
            let xnorm = q.column(i).norm();
            h[ch].push(v);
            sens[ch].push(kappa * ynorm * xnorm);
        }
    }
    Ok((h, sens))
}

/// Compares one path's result with the reference; returns the path used.
fn check_path(lm: &LinearModel, pairs: &[(usize, usize)], hz: &[f64], method: Method) -> Path {
    let refr = reference(lm, pairs, hz);
    let opts = FrfOptions {
        method,
        ..FrfOptions::default()
    };
    // A plan (as a study would build it: many points expected) and the one-call entry.
    let plan = FrfPlan::new(lm, pairs, &opts).expect("the reference reduced it");
    let mut out = vec![Vec::new(); pairs.len()];
    let got = plan.eval_into(hz, &mut out);
    if std::env::var("FRF_PATHS_VERBOSE").is_ok() {
        eprintln!("{method:?}: {:?}", got);
    }
    let one = frequency_response_with(lm, pairs, hz, &opts);
    match (&refr, &got) {
        (Err(e), Err(g)) => {
            if let Error::SingularSystem { .. } = e {
                assert_eq!(e, g, "{method:?}: the same singular point");
            } else {
                assert_eq!(std::mem::discriminant(e), std::mem::discriminant(g));
            }
            assert!(one.is_err());
            return plan.method().path;
        }
        (Ok(_), Err(g)) => panic!("{method:?} failed where the reference did not: {g}"),
        (Err(e), Ok(_)) => panic!("{method:?} succeeded where the reference failed: {e}"),
        (Ok(_), Ok(_)) => {}
    }
    let (h, sens) = refr.unwrap();
    let used = got.unwrap();
    let one = one.expect("the one-call entry agrees with the plan");
    for ch in 0..pairs.len() {
        let scale = h[ch].iter().map(|v| v.norm()).fold(0.0, f64::max);
        for p in 0..hz.len() {
            let tol = 1e-9 * scale + 1e-13 * sens[ch][p];
            let err = (out[ch][p] - h[ch][p]).norm();
            assert!(
                err <= tol || err == 0.0,
                "{method:?} ({:?}: {}) channel {ch} at {} Hz: {} vs reference {}, error {:.2e} \
                 of the channel's size {:.2e}",
                used.path,
                used.reason,
                hz[p],
                out[ch][p],
                h[ch][p],
                err / scale,
                scale
            );
            let e1 = (one.channels[ch].values[p] - h[ch][p]).norm();
            assert!(e1 <= tol || e1 == 0.0, "one-call entry, {method:?}");
        }
    }
    used.path
}

// ---------------------------------------------------------------------------------------------
// Random models of 1–300 coordinates
// ---------------------------------------------------------------------------------------------

/// A random chain-like model: `n` coordinates, each massive (70 %), massless damped or
/// massless undamped; springs and dampers between neighbours and to random partners, ground
/// springs unless free-free (then springs act only on differences: rigid-body modes), some
/// damped free-free rigid directions, rigid links between random pairs (`"inf"` springs),
/// undamped models, values spread over decades.
#[derive(Debug, Clone)]
struct Spec {
    n: usize,
    free: bool,
    undamped: bool,
    ground_damper: bool,
    /// (class draw, value draws)
    coords: Vec<(f64, f64, f64)>,
    /// (a, b, kind draw, value draw)
    extra: Vec<(usize, usize, f64, f64)>,
    rigid: Vec<(usize, usize, f64)>,
    freqs: Vec<f64>,
    with_zero: bool,
}

/// CI sizes: 1–60 coordinates (the modal path is tried from 9).
fn size() -> impl Strategy<Value = usize> {
    prop_oneof![5 => 1usize..=8, 3 => 9usize..=30, 2 => 31usize..=60]
}

fn spec() -> impl Strategy<Value = Spec> {
    spec_of(size())
}

fn spec_of(size: impl Strategy<Value = usize>) -> impl Strategy<Value = Spec> {
    size.prop_flat_map(|n| {
        (
            Just(n),
            prop::bool::weighted(0.3),
            prop::bool::weighted(0.2),
            prop::bool::weighted(0.3),
            prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0), n),
            prop::collection::vec((0..n, 0..n, 0.0f64..1.0, 0.0f64..1.0), 0..=n.min(12)),
            prop::collection::vec((0..n, 0..n, -1.5f64..1.5), 0..=(n / 3).min(4)),
            prop::collection::vec(-1.0f64..3.5, if n > 60 { 3 } else { 12 }),
            prop::bool::weighted(0.2),
        )
    })
    .prop_map(
        |(n, free, undamped, ground_damper, coords, extra, rigid, freqs, with_zero)| Spec {
            n,
            free,
            undamped,
            ground_damper,
            coords,
            extra,
            rigid,
            freqs,
            with_zero,
        },
    )
}

fn val(lo: f64, hi: f64, u: f64) -> f64 {
    10f64.powf(lo + u * (hi - lo))
}

fn build(s: &Spec) -> LinearModel {
    let n = s.n;
    let mut lm = LinearModel::new();
    for i in 0..n {
        lm.coordinate(&format!("z{i}"));
    }
    let mut count = 0;
    let mut add = |lm: &mut LinearModel, kind: ElementKind, on: Vec<(usize, f64)>| {
        count += 1;
        lm.add(Element::new(format!("e{count}"), kind, on)).unwrap();
    };
    let damper = |v: f64| ElementKind::Damper(if s.undamped { 0.0 } else { v });
    for i in 0..n {
        let (class, u1, u2) = s.coords[i];
        let class = if i == 0 || s.undamped {
            0
        } else {
            (class * 10.0) as usize
        };
        // Neighbour link (or ground for the first coordinate of a grounded model).
        let on = if i == 0 {
            vec![(0, 1.0)]
        } else {
            vec![(i, 1.0), (i - 1, -1.0)]
        };
        match class {
            0..=6 => add(
                &mut lm,
                ElementKind::Inertia(val(-1.0, 2.0, u1)),
                vec![(i, 1.0)],
            ),
            7 | 8 => add(&mut lm, damper(val(0.0, 2.0, u1)), on.clone()),
            _ => {}
        }
        if !(i == 0 && s.free) {
            add(&mut lm, ElementKind::Spring(val(3.0, 6.0, u2)), on.clone());
        }
        if class <= 6 && u2 < 0.5 && !(i == 0 && s.free) {
            add(&mut lm, damper(val(-1.0, 1.5, u1)), on);
        }
    }
    if s.free && s.ground_damper {
        add(&mut lm, damper(5.0), vec![(0, 1.0)]);
    }
    for &(a, b, kind, u) in &s.extra {
        if a == b {
            continue;
        }
        let on = vec![(a, 1.0), (b, -1.0)];
        if kind < 0.6 {
            add(&mut lm, ElementKind::Spring(val(2.0, 6.0, u)), on);
        } else {
            add(&mut lm, damper(val(-1.0, 1.0, u)), on);
        }
    }
    // Rigid links z_a = ratio·z_b between distinct coordinates (translation-preserving when
    // free-free: ratio 1), at most n − 1.
    for &(a, b, ratio) in s.rigid.iter().take(n.saturating_sub(1)) {
        if a == b {
            continue;
        }
        let ratio = if s.free || ratio.abs() < 0.2 {
            1.0
        } else {
            ratio
        };
        add(&mut lm, ElementKind::Rigid, vec![(a, 1.0), (b, -ratio)]);
    }
    lm.add_input(Input {
        name: "f0".into(),
        on: vec![(n - 1, 1.0)],
    })
    .unwrap();
    lm.add_input(Input {
        name: "f1".into(),
        on: vec![(0, 1.0), (n / 2, 0.5)],
    })
    .unwrap();
    let mid = n / 2;
    for (j, (q, on)) in [
        (Quantity::Displacement, vec![(0, 1.0)]),
        (Quantity::Velocity, vec![(mid, 1.0), (n - 1, -1.0)]),
        (Quantity::Acceleration, vec![(n - 1, 1.0)]),
    ]
    .into_iter()
    .enumerate()
    {
        lm.add_output(Output::of(format!("y{j}"), "m/N", q, on))
            .unwrap();
    }
    lm.add_output(Output {
        name: "force".into(),
        unit: "1".into(),
        displacement: vec![(mid, 1e4)],
        velocity: vec![(mid, 10.0)],
        acceleration: vec![],
    })
    .unwrap();
    lm
}

fn sweep_of(s: &Spec) -> Vec<f64> {
    let mut hz: Vec<f64> = s.freqs.iter().map(|&l| 10f64.powf(l) / TAU).collect();
    hz.sort_by(f64::total_cmp);
    if s.with_zero {
        hz.insert(0, 0.0);
    }
    hz
}

/// 32 cases (or `PROPTEST_CASES`) from a fixed seed, as tests/robustness.rs does.
fn config() -> ProptestConfig {
    let mut c = ProptestConfig::with_cases(cases(32));
    if std::env::var("PROPTEST_RNG_SEED").is_err() {
        c.rng_seed = proptest::test_runner::RngSeed::Fixed(0x0f2f_2026);
    }
    c
}

/// Every path equals the reference on one random model (the property of the tests below).
fn every_path(s: &Spec) -> Result<(), TestCaseError> {
    {
        let lm = build(s);
        // Models the reduction or the reference rejects (a mechanism) are not this test's.
        let Ok(r) = lm.reduce() else { return Ok(()) };
        let hz = sweep_of(s);
        let pairs: Vec<(usize, usize)> = (0..4).flat_map(|o| (0..2).map(move |i| (o, i))).collect();
        if matches!(
            reference(&lm, &pairs, &hz[..1]),
            Err(Error::Unrestrained { .. })
        ) {
            return Ok(());
        }
        for m in [Method::Direct, Method::Small, Method::Modal, Method::Auto] {
            let path = check_path(&lm, &pairs, &hz, m);
            if m == Method::Small && r.m.nrows() <= 8 {
                prop_assert_eq!(path, Path::SmallDirect);
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    /// Every path equals the reference on random models of 1–60 coordinates.
    #[test]
    fn every_path_equals_the_direct_reference(s in spec()) {
        every_path(&s)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x0f2f_2300),
        ..ProptestConfig::with_cases(cases(8))
    })]

    /// The same on 61–300 coordinates (about a minute: `cargo test -p aris --test frf_paths
    /// -- --ignored`).
    #[test]
    #[ignore]
    fn every_path_equals_the_direct_reference_large(s in spec_of(61usize..=300)) {
        every_path(&s)?;
    }
}

// ---------------------------------------------------------------------------------------------
// The paper's examples
// ---------------------------------------------------------------------------------------------

#[test]
fn examples_every_path_equals_the_reference() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples");
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let src = std::fs::read_to_string(&path).unwrap();
        let model = aris::config::Model::from_toml_with(&src, &|name: &str| {
            // Files a model names (`modes_from`) are read relative to it, as the CLI does.
            std::fs::read(path.parent().unwrap().join(name)).map_err(|e| e.to_string())
        })
        .unwrap();
        let lm = &model.linear;
        let pairs: Vec<(usize, usize)> = (0..lm.outputs().len())
            .flat_map(|o| (0..lm.inputs().len()).map(move |i| (o, i)))
            .collect();
        let hz = aris::frf::sweep(0.5, 200.0, 97, true).unwrap();
        let mut paths = Vec::new();
        for m in [Method::Direct, Method::Small, Method::Modal, Method::Auto] {
            paths.push(check_path(lm, &pairs, &hz, m));
        }
        eprintln!("{}: {:?}", path.display(), paths);
        seen += 1;
    }
    assert!(seen >= 5);
}

// ---------------------------------------------------------------------------------------------
// Refusals and special points
// ---------------------------------------------------------------------------------------------

#[path = "common/models.rs"]
mod models;
use models::{bench_model, sdofs};

/// Critically damped SDOFs (c = 2√(km): a double root, one eigenvector, a Jordan block of
/// the first-order form). Alone they are proportionally damped, and the proportional form
/// (`1/(ω_k² − ω² + iω d_k)`, no eigenvectors of the first-order form) is exact for them: the
/// modal path is taken. With a massless coordinate hung on each mass by a spring (condensed
/// statically: the same dynamics, but only the first-order form applies), the modal path
/// refuses (κ₁(V)); Auto (more than 8 coordinates) and Modal fall back to direct and say why.
/// Either way the values are the closed form's.
#[test]
fn critically_damped_falls_back_to_direct_and_says_so() {
    let (m, k) = (2.0_f64, 8.0e4_f64);
    let c = 2.0 * (k * m).sqrt();
    for massless in [false, true] {
        for count in [1, 12] {
            let mut lm = sdofs(count, m, k, c);
            if massless {
                for i in 0..count {
                    let p = lm.coordinate(&format!("p{i}"));
                    lm.add(Element::new(
                        format!("kp{i}"),
                        ElementKind::Spring(k),
                        vec![(p, 1.0), (i, -1.0)],
                    ))
                    .unwrap();
                }
            }
            let hz = aris::frf::sweep(1.0, 100.0, 200, true).unwrap();
            for method in [Method::Modal, Method::Auto] {
                let opts = FrfOptions {
                    method,
                    ..FrfOptions::default()
                };
                let frf = frequency_response_with(&lm, &[(0, 0)], &hz, &opts).unwrap();
                let n = if massless { 2 * count } else { count };
                if method == Method::Auto && n <= 8 {
                    assert_eq!(frf.method.path, Path::SmallDirect);
                    continue;
                }
                if massless {
                    assert_eq!(frf.method.path, Path::Direct, "{:?}", frf.method);
                    assert!(
                        frf.method.reason.contains("modal refused"),
                        "{}",
                        frf.method.reason
                    );
                } else if method == Method::Auto {
                    // Uncoupled SDOFs: every coordinate is eliminated exactly (0 unknowns per
                    // frequency), cheaper than any eigendecomposition.
                    assert_eq!(frf.method.path, Path::ComponentModes, "{:?}", frf.method);
                } else {
                    assert_eq!(frf.method.path, Path::Modal, "{:?}", frf.method);
                    assert!(frf.method.reason.contains("proportional"));
                }
                // Against the closed form: count / (k − mω² + icω).
                for (f, h) in hz.iter().zip(&frf.channels[0].values) {
                    let w = TAU * f;
                    let exact = count as f64 / C64::new(k - m * w * w, c * w);
                    assert!((h - exact).norm() <= 1e-12 * exact.norm());
                }
                check_path(&lm, &[(0, 0)], &hz, method);
            }
        }
    }
}

/// Lightly damped, well separated modes: the modal path is taken (not refused), and agrees.
#[test]
fn modal_is_taken_for_a_damped_chain() {
    let s = Spec {
        n: 40,
        free: false,
        undamped: false,
        ground_damper: false,
        coords: (0..40)
            .map(|i| (0.1, (i as f64 * 0.37) % 1.0, 0.2))
            .collect(),
        extra: vec![],
        rigid: vec![],
        freqs: vec![],
        with_zero: false,
    };
    let lm = build(&s);
    let hz = aris::frf::sweep(0.1, 300.0, 400, true).unwrap();
    let pairs = [(0, 0), (2, 1), (3, 0)];
    let path = check_path(&lm, &pairs, &hz, Method::Auto);
    assert_eq!(path, Path::Modal);
    let frf = frequency_response_with(&lm, &pairs, &hz, &FrfOptions::default()).unwrap();
    assert_eq!(frf.method.path, Path::Modal, "{}", frf.method.reason);
}

/// A free-free chain (an undamped rigid-body direction: a Jordan block at 0 in the first-order
/// form) still takes the modal path: the rigid part is split off exactly.
#[test]
fn modal_is_taken_for_a_free_free_chain() {
    let s = Spec {
        n: 30,
        free: true,
        undamped: false,
        ground_damper: false,
        coords: (0..30)
            .map(|i| (0.1, (i as f64 * 0.37) % 1.0, 0.2))
            .collect(),
        extra: vec![],
        rigid: vec![(3, 4, 1.0)],
        freqs: vec![],
        with_zero: false,
    };
    let lm = build(&s);
    assert_eq!(lm.reduce().unwrap().rigid_body_directions().ncols(), 1);
    let hz = aris::frf::sweep(0.1, 300.0, 400, true).unwrap();
    let pairs = [(0, 0), (2, 1), (3, 0)];
    assert_eq!(check_path(&lm, &pairs, &hz, Method::Modal), Path::Modal);
}

/// ω = 0 on a free-free model: every path reports the reference's `SingularSystem` at 0 Hz.
#[test]
fn rigid_body_mode_at_zero_hz_is_the_same_error_on_every_path() {
    for (n, ground_damper) in [(3, false), (20, false), (20, true)] {
        let s = Spec {
            n,
            free: true,
            undamped: false,
            ground_damper,
            coords: (0..n)
                .map(|i| (0.1, (i as f64 * 0.61) % 1.0, 0.2))
                .collect(),
            extra: vec![],
            rigid: vec![],
            freqs: vec![],
            with_zero: true,
        };
        let lm = build(&s);
        let hz = [0.0, 1.0, 10.0];
        for method in [Method::Direct, Method::Small, Method::Modal, Method::Auto] {
            let opts = FrfOptions {
                method,
                ..FrfOptions::default()
            };
            let e = frequency_response_with(&lm, &[(0, 0)], &hz, &opts).unwrap_err();
            assert_eq!(e, Error::SingularSystem { frequency_hz: 0.0 }, "{method:?}");
            check_path(&lm, &[(0, 0), (3, 1)], &hz[1..], method);
        }
    }
}

/// The result does not depend on the number of threads or on chunking: a sweep evaluated in
/// parallel equals the same sweep evaluated serially, and point by point, bit for bit.
#[test]
fn parallel_serial_and_pointwise_are_identical() {
    let lm = sdofs(3, 1.0, 1e4, 3.0);
    let mut lm2 = lm.clone();
    lm2.add(Element::new(
        "couple",
        ElementKind::Spring(3e3),
        vec![(0, 1.0), (1, -1.0)],
    ))
    .unwrap();
    let chain = build(&Spec {
        n: 30,
        free: false,
        undamped: false,
        ground_damper: false,
        coords: (0..30)
            .map(|i| (0.1, (i as f64 * 0.37) % 1.0, 0.2))
            .collect(),
        extra: vec![],
        rigid: vec![],
        freqs: vec![],
        with_zero: false,
    });
    let hz = aris::frf::sweep(0.5, 80.0, 10_001, false).unwrap();
    for (model, pairs) in [(&lm2, vec![(0, 0)]), (&chain, vec![(0, 0), (3, 1)])] {
        for method in [Method::Small, Method::Direct, Method::Modal] {
            let par = FrfOptions {
                method,
                ..FrfOptions::default()
            };
            let ser = FrfOptions {
                parallel: false,
                ..par.clone()
            };
            let a = frequency_response_with(model, &pairs, &hz, &par).unwrap();
            let b = frequency_response_with(model, &pairs, &hz, &ser).unwrap();
            assert_eq!(a, b);
            let plan = FrfPlan::new(model, &pairs, &par).unwrap();
            let mut h = vec![C64::new(0.0, 0.0); pairs.len()];
            for p in (0..hz.len()).step_by(997) {
                plan.eval_point(hz[p], &mut h).unwrap();
                for ch in 0..pairs.len() {
                    assert_eq!(h[ch], a.channels[ch].values[p]);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The benchmark models (bench/models, generated by bench/gen_models.py): non-proportional
// damping over 15 Hz … 2.5 kHz, every coordinate massive
// ---------------------------------------------------------------------------------------------

/// The benchmark's channels (every displacement `d_*` from the one input) on a sweep of
/// `points` frequencies over the W1 band 1 … 2000 Hz, plus points just above the lowest
/// modes (where a pole's error shows most): the Auto choice is modal, and it equals the
/// reference to 1e-9 of each channel's size. Returns the path and the worst error found by
/// the plan against the reference, relative to the channel's size.
fn bench_case(n: usize, points: usize) -> (Path, f64) {
    let lm = bench_model(n);
    let outs: Vec<usize> = (0..lm.outputs().len())
        .filter(|&o| lm.outputs()[o].name.starts_with("d_"))
        .collect();
    let pairs: Vec<(usize, usize)> = outs.iter().map(|&o| (o, 0)).collect();
    let mut hz: Vec<f64> = (0..points)
        .map(|k| 1.0 + k as f64 * 1999.0 / (points - 1) as f64)
        .collect();
    let modes = aris::modes::modes(&lm).unwrap();
    for m in modes.modes.iter().take(12) {
        hz.push(m.frequency_hz * 1.0001);
        hz.push(m.damped_frequency_hz);
    }
    hz.sort_by(f64::total_cmp);
    // The modal path by name: under Auto the n = 200 gearbox takes the component-mode path
    // (tests/frf_component_modes.rs).
    let opts = FrfOptions {
        points_hint: Some(1000 * n),
        method: if n > 24 { Method::Modal } else { Method::Auto },
        ..FrfOptions::default()
    };
    let plan = FrfPlan::new(&lm, &pairs, &opts).unwrap();
    let mut out = vec![Vec::new(); pairs.len()];
    let used = plan.eval_into(&hz, &mut out).unwrap();
    let (h, _) = reference(&lm, &pairs, &hz).unwrap();
    let mut worst = 0.0_f64;
    for ch in 0..pairs.len() {
        let scale = h[ch].iter().map(|v| v.norm()).fold(0.0, f64::max);
        for p in 0..hz.len() {
            worst = worst.max((out[ch][p] - h[ch][p]).norm() / scale);
        }
    }
    eprintln!("n = {n}: {}; worst error {worst:.2e}", used.reason);
    (used.path, worst)
}

/// n = 24: the second-order form is accepted (1.4e-12 of the channel's size measured; 3.7e-11
/// before the band refinement).
#[test]
fn benchmark_n24_takes_modal_and_equals_the_reference() {
    let (path, worst) = bench_case(24, 200);
    assert_eq!(path, Path::Modal);
    assert!(worst <= 1e-10, "{worst:.2e}");
}

/// n = 200: without the Rayleigh–Ritz refinement of the low (suspension) band the
/// second-order form's residues lost ~8e-10 of a quiet channel's size there and the set-up
/// check refused it; refined, the modal path is taken and equals the reference with a
/// margin of 10 inside the 1e-9 contract.
#[test]
fn benchmark_n200_takes_modal_and_equals_the_reference() {
    let (path, worst) = bench_case(200, 12);
    assert_eq!(path, Path::Modal);
    assert!(worst <= 1e-10, "{worst:.2e}");
}

/// A chain of 30 masses with `C = αM + βK` (every damper beside its inertia or spring):
/// Auto takes the modal path in its proportional form (undamped modes, real residues) and it
/// equals the reference; the same chain with one extra damper (non-proportional) takes the
/// second-order form.
#[test]
fn proportional_chain_takes_the_proportional_form() {
    for extra in [false, true] {
        let n = 30;
        let mut lm = LinearModel::new();
        for i in 0..n {
            lm.coordinate(&format!("z{i}"));
        }
        let (alpha, beta) = (0.5, 2e-4);
        let mut add = |name: String, kind: ElementKind, on: Vec<(usize, f64)>| {
            lm.add(Element::new(name, kind, on)).unwrap();
        };
        for i in 0..n {
            let m = 1.0 + (i as f64 * 0.61) % 2.0;
            let k = 1e4 * (1.0 + (i as f64 * 0.37) % 3.0);
            let on = if i == 0 {
                vec![(0, 1.0)]
            } else {
                vec![(i, 1.0), (i - 1, -1.0)]
            };
            add(format!("m{i}"), ElementKind::Inertia(m), vec![(i, 1.0)]);
            add(
                format!("cm{i}"),
                ElementKind::Damper(alpha * m),
                vec![(i, 1.0)],
            );
            add(format!("k{i}"), ElementKind::Spring(k), on.clone());
            add(format!("ck{i}"), ElementKind::Damper(beta * k), on);
        }
        if extra {
            add("cx".into(), ElementKind::Damper(3.0), vec![(n / 2, 1.0)]);
        }
        lm.add_input(Input {
            name: "f".into(),
            on: vec![(n - 1, 1.0)],
        })
        .unwrap();
        for (j, q) in [
            Quantity::Displacement,
            Quantity::Velocity,
            Quantity::Acceleration,
        ]
        .into_iter()
        .enumerate()
        {
            lm.add_output(Output::of(format!("y{j}"), "1", q, vec![(j * 7, 1.0)]))
                .unwrap();
        }
        let hz = aris::frf::sweep(0.05, 100.0, 300, true).unwrap();
        let pairs = [(0, 0), (1, 0), (2, 0)];
        assert_eq!(check_path(&lm, &pairs, &hz, Method::Auto), Path::Modal);
        let frf = frequency_response_with(&lm, &pairs, &hz, &FrfOptions::default()).unwrap();
        let want = if extra {
            "second-order"
        } else {
            "proportional"
        };
        assert!(frf.method.reason.contains(want), "{}", frf.method.reason);
    }
}

/// The small path's blocks and chunks: a 3-coordinate chain whose first diagonal entry
/// `k_g + k_ab − ω²m_a` vanishes (to rounding) at 10 Hz while Z stays regular (det ≈ −k_ab²),
/// so the unpivoted LDLᵀ's growth guard refuses that lane and the pivoted direct path
/// recomputes it inside an otherwise accepted block. 10 Hz is placed at lanes 3, 4 and 7 of
/// blocks in the first chunk, the second chunk (past 4096 points) and the tail block (a sweep
/// of 2·4096 + 3·8 + 5 points, so the last block has 5 lanes); 10 channels (5 outputs × 2
/// inputs: more channels than the kernel keeps on its stack). Every value equals the
/// reference to 1e-9 of the channel's size, serial and parallel bit for bit.
#[test]
fn small_path_refused_lanes_tail_blocks_and_many_channels() {
    let mut lm = LinearModel::new();
    let a = lm.coordinate("a");
    let b = lm.coordinate("b");
    let c = lm.coordinate("c");
    let w0 = TAU * 10.0;
    let k_ab = 3.0e3;
    let parts = [
        ("ma", ElementKind::Inertia(1.0), vec![(a, 1.0)]),
        ("mb", ElementKind::Inertia(0.4), vec![(b, 1.0)]),
        ("mc", ElementKind::Inertia(2.5), vec![(c, 1.0)]),
        ("kg", ElementKind::Spring(w0 * w0 - k_ab), vec![(a, 1.0)]),
        ("kab", ElementKind::Spring(k_ab), vec![(a, 1.0), (b, -1.0)]),
        ("kbc", ElementKind::Spring(8.0e3), vec![(b, 1.0), (c, -1.0)]),
        ("kc", ElementKind::Spring(2.0e4), vec![(c, 1.0)]),
        ("cbc", ElementKind::Damper(4.0), vec![(b, 1.0), (c, -1.0)]),
        ("cc", ElementKind::Damper(9.0), vec![(c, 1.0)]),
    ];
    for (name, kind, on) in parts {
        lm.add(Element::new(name, kind, on)).unwrap();
    }
    for (name, q) in [("fa", a), ("fc", c)] {
        lm.add_input(Input {
            name: name.into(),
            on: vec![(q, 1.0)],
        })
        .unwrap();
    }
    for (name, q, quantity) in [
        ("da", a, Quantity::Displacement),
        ("db", b, Quantity::Displacement),
        ("dc", c, Quantity::Displacement),
        ("vb", b, Quantity::Velocity),
        ("ac", c, Quantity::Acceleration),
    ] {
        lm.add_output(Output::of(name, "", quantity, vec![(q, 1.0)]))
            .unwrap();
    }
    let n = 2 * 4096 + 3 * 8 + 5;
    let mut hz = aris::frf::sweep(0.5, 80.0, n, false).unwrap();
    for k in [3, 4 + 8 * 100, 4096 + 8 * 7 + 7, n - 2] {
        hz[k] = 10.0;
    }
    let pairs: Vec<(usize, usize)> = (0..5).flat_map(|o| [(o, 0), (o, 1)]).collect();
    for method in [Method::Small, Method::Auto] {
        assert_eq!(check_path(&lm, &pairs, &hz, method), Path::SmallDirect);
        let par = FrfOptions {
            method,
            ..FrfOptions::default()
        };
        let ser = FrfOptions {
            parallel: false,
            ..par.clone()
        };
        let x = frequency_response_with(&lm, &pairs, &hz, &par).unwrap();
        let y = frequency_response_with(&lm, &pairs, &hz, &ser).unwrap();
        assert_eq!(x, y);
    }
}

/// The modal kernel's one-division pair form near a pole (the rounding argued in
/// `frf/modal_kernel.rs`): a lightly damped, non-proportional chain swept at relative offsets
/// `±1e-3 … ±2e-6` from each damped natural frequency `Im λ_k` (and at `|λ_k|`), where the
/// pair's numerators cancel most. The poles come from nalgebra's eigenvalues of the state
/// matrix `[0 I; −M⁻¹K −M⁻¹C]` (independent of the plan's faer eigensolver). Checked against
/// the direct reference to 1e-9 of the channel's size (plus the sensitivity term), as every
/// path; the modal path must be the one taken (points within 1e-6|λ| are solved directly).
#[test]
fn modal_near_poles_equals_the_reference() {
    let s = Spec {
        n: 12,
        free: false,
        undamped: false,
        ground_damper: false,
        coords: (0..12)
            .map(|i| (0.1, (i as f64 * 0.37) % 1.0, 0.05 + 0.02 * i as f64))
            .collect(),
        extra: vec![(0, 7, 0.9, 0.3), (2, 9, 0.7, 0.6)],
        rigid: vec![],
        freqs: vec![],
        with_zero: false,
    };
    let lm = build(&s);
    let r = lm.reduce().unwrap();
    let n = r.m.nrows();
    let minv = r.m.clone().try_inverse().expect("every coordinate massive");
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    a.view_mut((0, n), (n, n)).fill_with_identity();
    a.view_mut((n, 0), (n, n)).copy_from(&(-&minv * &r.k));
    a.view_mut((n, n), (n, n)).copy_from(&(-&minv * &r.c));
    let lam = a.complex_eigenvalues();
    let mut hz = Vec::new();
    for l in lam.iter().filter(|l| l.im > 0.0) {
        for base in [l.im, l.norm()] {
            for d in [1e-3, 1e-4, 1e-5, 3e-6, 2e-6] {
                for sign in [-1.0, 1.0] {
                    hz.push(base * (1.0 + sign * d) / TAU);
                }
            }
        }
    }
    assert!(hz.len() >= 100, "{} damped poles", hz.len() / 20);
    hz.sort_by(f64::total_cmp);
    let pairs = [(0, 0), (3, 1), (2, 0)];
    let path = check_path(&lm, &pairs, &hz, Method::Modal);
    assert_eq!(path, Path::Modal);
}
