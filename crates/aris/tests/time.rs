//! Time response against closed forms, the frequency response's steady state, an energy
//! balance, and the first-order hold's order; isolation efficiency against the paper's claim.
#![allow(clippy::needless_range_loop)]

use aris::config::{Kind, Model};
use aris::frf::{frequency_response, peak, C64};
use aris::isolation::isolation;
use aris::system::{Element, ElementKind, Output, Quantity};
use aris::time::{
    evaluate_steady, simulate, simulate_sampled, steady_state, Excitation, Start, TimeOptions,
};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

use aris::problems::sdof;

fn example(name: &str) -> Model {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name);
    Model::from_toml(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// Undamped SDOF driven by F₀ sin ωt from rest (Thomson, *Theory of Vibration*, §3.1):
/// x(t) = F₀/(k − mω²) · (sin ωt − (ω/ω_n) sin ω_n t).
#[test]
fn undamped_sdof_from_rest_equals_closed_form() {
    let (m, k, f0, f) = (2.0, 5.0e4, 30.0, 9.0);
    let lm = sdof(m, k, 0.0);
    let exc = Excitation::single(0, f, f0);
    let opts = TimeOptions {
        dt: 7.3e-4,
        duration: 3.0,
        start: Start::FromRest,
    };
    let th = simulate(&lm, &exc, &opts).unwrap();
    let (w, wn) = (TWO_PI * f, (k / m).sqrt());
    let amp = f0 / (k - m * w * w);
    for (n, &t) in th.t.iter().enumerate() {
        let x = amp * ((w * t).sin() - w / wn * (wn * t).sin());
        assert!(
            (th.outputs[0][n] - x).abs() < 1e-10 * amp.abs(),
            "t = {t}: {} vs {x}",
            th.outputs[0][n]
        );
    }
    assert!(!th.settling.settled, "an undamped transient never settles");
    assert!(th.settling.slowest_time_constant_s.is_none());
}

/// From rest, run long enough (30 time constants), the response converges to the frequency
/// response's steady state: amplitude and phase of the last period to 1e-6; a run started on
/// the steady state equals it at every sample.
#[test]
fn from_rest_converges_to_steady_state_and_steady_start_equals_it() {
    let mut lm = sdof(1.5, 2.0e4, 40.0);
    // A second mass to make it a 2-DOF with coupling.
    let z2 = lm.coordinate("z2");
    lm.add(Element::new(
        "m2",
        ElementKind::Inertia(0.5),
        vec![(z2, 1.0)],
    ))
    .unwrap();
    lm.add(Element::new(
        "k2",
        ElementKind::Spring(3.0e3),
        vec![(0, 1.0), (z2, -1.0)],
    ))
    .unwrap();
    lm.add(Element::new(
        "c2",
        ElementKind::Damper(3.0),
        vec![(0, 1.0), (z2, -1.0)],
    ))
    .unwrap();
    lm.add_output(Output::of(
        "a2",
        "m/s²/N",
        Quantity::Acceleration,
        vec![(z2, 1.0)],
    ))
    .unwrap();
    let exc = Excitation {
        input: 0,
        harmonics: vec![aris::time::Harmonic {
            frequency_hz: 11.0,
            amplitude: 10.0,
            phase_deg: 20.0,
        }],
    };
    let ys = steady_state(&lm, &exc).unwrap();
    let dt = 1.0 / (11.0 * 64.0);
    let rest = simulate(
        &lm,
        &exc,
        &TimeOptions {
            dt,
            duration: 1.0,
            start: Start::FromRest,
        },
    )
    .unwrap();
    let tau = rest.settling.slowest_time_constant_s.unwrap();
    let long = TimeOptions {
        dt,
        duration: (30.0 * tau / (64.0 * dt)).ceil() * 64.0 * dt,
        start: Start::FromRest,
    };
    let th = simulate(&lm, &exc, &long).unwrap();
    assert!(th.settling.settled && th.settling.transient_remaining < 1e-12);
    for o in 0..lm.outputs().len() {
        // Amplitude and phase of the last period by projection on e^{iωt} (64 samples).
        let n = th.t.len();
        let mut acc = C64::new(0.0, 0.0);
        for s in n - 64..n {
            let ph = C64::from_polar(1.0, -TWO_PI * 11.0 * th.t[s]);
            acc += ph * th.outputs[o][s];
        }
        // y = Im{Y e^{iωt}} = (Y e^{iωt} − conj)/2i  ⇒  Σ y e^{−iωt} = N Y / 2i.
        let y_fit = acc * C64::new(0.0, 2.0) / 64.0;
        let y = ys[o][0];
        assert!((y_fit.norm() / y.norm() - 1.0).abs() < 1e-6, "output {o}");
        let dphi = (y_fit / y).arg().to_degrees();
        assert!(dphi.abs() < 1e-6 * 57.3, "output {o}: phase off by {dphi}°");
    }
    let st = simulate(
        &lm,
        &exc,
        &TimeOptions {
            dt,
            duration: 0.5,
            start: Start::SteadyState,
        },
    )
    .unwrap();
    for o in 0..lm.outputs().len() {
        let amp = ys[o][0].norm();
        for (n, &t) in st.t.iter().enumerate() {
            let y = evaluate_steady(&ys[o], &exc, t);
            assert!(
                (st.outputs[o][n] - y).abs() < 1e-9 * amp,
                "output {o} at {t}"
            );
        }
    }
}

/// The first-order hold on a sampled sinusoid is second-order accurate: halving Δt divides
/// the error (against the exact harmonic solution) by about 4.
#[test]
fn first_order_hold_is_second_order() {
    let lm = sdof(1.0, 4.0e4, 20.0);
    let (f, t_end) = (13.0, 0.4);
    let exc = Excitation::single(0, f, 1.0);
    let exact = simulate(
        &lm,
        &exc,
        &TimeOptions {
            dt: t_end / 8.0,
            duration: t_end,
            start: Start::FromRest,
        },
    )
    .unwrap();
    let x_exact = *exact.outputs[0].last().unwrap();
    let mut errs = vec![];
    for steps in [200usize, 400, 800, 1600] {
        let dt = t_end / steps as f64;
        let u: Vec<f64> = (0..=steps)
            .map(|k| (TWO_PI * f * k as f64 * dt).sin())
            .collect();
        let out = simulate_sampled(&lm, 0, &u, dt).unwrap();
        errs.push((out[0][steps] - x_exact).abs());
    }
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (3.5..4.5).contains(&ratio),
            "error ratio {ratio} ({errs:?})"
        );
    }
}

/// Energy balance over one steady-state period: the mean input power F·ż_R equals the mean
/// power dissipated by every damper, Σ c (a·ż)² (hydraulic Table-2 rig, all its dampers).
#[test]
fn energy_balance_over_a_period() {
    let model = example("braun1980-hydraulic.toml");
    let mut lm = model.linear.clone();
    let zr = lm.index_of("z_r").unwrap();
    lm.add_output(Output::of("v_in", "", Quantity::Velocity, vec![(zr, 1.0)]))
        .unwrap();
    let dampers: Vec<(f64, Vec<(usize, f64)>)> = lm
        .elements()
        .iter()
        .filter_map(|e| match e.kind {
            ElementKind::Damper(c) if c > 0.0 => Some((c, e.on.clone())),
            _ => None,
        })
        .collect();
    assert!(dampers.len() >= 2);
    for (k, (_, on)) in dampers.iter().enumerate() {
        lm.add_output(Output::of(
            format!("vd{k}"),
            "",
            Quantity::Velocity,
            on.clone(),
        ))
        .unwrap();
    }
    let f = 21.0;
    let samples = 256;
    let exc = Excitation::single(0, f, 500.0);
    let dt = 1.0 / (f * samples as f64);
    let th = simulate(
        &lm,
        &exc,
        &TimeOptions {
            dt,
            duration: (samples - 1) as f64 * dt,
            start: Start::SteadyState,
        },
    )
    .unwrap();
    let first = lm.output_index("v_in").unwrap();
    // Rectangle rule over a whole period is exact for trigonometric polynomials of low degree.
    let p_in: f64 = (0..samples)
        .map(|s| th.input[s] * th.outputs[first][s])
        .sum::<f64>()
        / samples as f64;
    let p_d: f64 = dampers
        .iter()
        .enumerate()
        .map(|(k, (c, _))| {
            (0..samples)
                .map(|s| c * th.outputs[first + 1 + k][s].powi(2))
                .sum::<f64>()
                / samples as f64
        })
        .sum();
    assert!(p_in > 0.0);
    assert!(
        (p_in / p_d - 1.0).abs() < 1e-9,
        "input {p_in} W vs dissipated {p_d} W"
    );
}

/// The paper (section 7): with the hydraulic isolator's very low self-damping (about 0.2 %),
/// isolation is better than 99 % — checked at the model's tuning frequency for the Table-2
/// example.
#[test]
fn hydraulic_table2_example_isolates_better_than_99_percent() {
    let model = example("braun1980-hydraulic.toml");
    let Kind::Rig(rm) = &model.kind else { panic!() };
    let t = aris::tuning::tune(&model, None).unwrap();
    let fa = t[0].model_hz().unwrap();
    let iso = isolation(&rm.rig, &model.linear, &[fa]).unwrap();
    assert!(iso[0].isolation_efficiency > 0.99, "{:?}", iso[0]);
    // The mechanical isolator, with ζ_tot = 2.5 %, does not reach 99 % (Fig. 10 vs Fig. 11).
    let model = example("braun1980-mechanical.toml");
    let Kind::Rig(rm) = &model.kind else { panic!() };
    let fa = aris::tuning::tune(&model, None).unwrap()[0]
        .model_hz()
        .unwrap();
    let iso = isolation(&rm.rig, &model.linear, &[fa]).unwrap();
    assert!(
        iso[0].isolation_efficiency < 0.99 && iso[0].isolation_efficiency > 0.8,
        "{:?}",
        iso[0]
    );
}

/// Free-free rig: T_rigid = M_F / (M_R + M_F) at every frequency (the definition's reference).
#[test]
fn rigid_reference_of_free_free_rig() {
    let rig = aris::rig::Rig::free_free(135.0, 300.0);
    let lm = rig.rigid_model().unwrap();
    let r = frequency_response(&lm, &[(0, 0)], &[0.3, 7.0, 300.0]).unwrap();
    for v in &r.channels[0].values {
        assert!((v.norm() - 300.0 / 435.0).abs() < 1e-12);
    }
}

/// The peak finder against the SDOF's analytic resonance peak: |x/F| is largest at
/// ω = ω_n √(1 − 2ζ²) with value 1 / (2ζ√(1 − ζ²) k).
#[test]
fn peak_finder_matches_sdof_resonance() {
    let (m, k, c) = (2.0, 8.0e3, 12.0);
    let lm = sdof(m, k, c);
    let (f, v) = peak(&lm, 0, 0, 1.0, 100.0).unwrap();
    let wn = (k / m).sqrt();
    let z = c / (2.0 * (k * m).sqrt());
    let fp = wn * (1.0 - 2.0 * z * z).sqrt() / TWO_PI;
    let vp = 1.0 / (2.0 * z * (1.0 - z * z).sqrt() * k);
    assert!((f / fp - 1.0).abs() < 1e-6, "{f} vs {fp}");
    assert!((v / vp - 1.0).abs() < 1e-10, "{v} vs {vp}");
}
