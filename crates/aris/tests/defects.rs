//! Regression tests for the defects of issue 7, one per numbered item, each checked against
//! something independent of the code path that failed: the direct dynamic-stiffness solve,
//! the determinant of the dynamic stiffness at each eigenvalue, a singular-perturbation limit,
//! hand-derived 2-DOF roots and the paper's Eq. (5). (Item 2, grounding, is in `nodal.rs`;
//! items 7 and 8 are CLI behaviour, in `aris-cli/tests/cli.rs`; item 9 in `tuning.rs`.)
#![allow(clippy::needless_range_loop)]

use aris::config::Model;
use aris::error::Error;
use aris::frf::{frequency_response, C64};
use aris::modes::modes;
use aris::statespace::StateSpace;
use aris::time::{bounded_exp, simulate, Excitation, Start, TimeOptions};
use aris::tuning::tune;
use nalgebra::DMatrix;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

fn example(name: &str) -> String {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    std::fs::read_to_string(dir.join(name)).unwrap()
}

/// The five-axis example with the `longitudinal` isolator's bar inertia set to `i_d`
/// (`None`: the line removed, I_D = 0, the paper's simplification for Eq. 3).
fn five_axis_with_i_d(i_d: Option<f64>) -> String {
    let src = example("five-axis-system.toml");
    let mut out = String::new();
    let mut in_longitudinal = false;
    for line in src.lines() {
        if line.starts_with("name = ") {
            in_longitudinal = line.contains("\"longitudinal\"");
        }
        if in_longitudinal && line.starts_with("i_d") {
            if let Some(v) = i_d {
                out.push_str(&format!("i_d = {v:e}\n"));
            }
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// σ_min / σ_max of `Z(λ) = M λ² + C λ + K` on the reduced coordinates: zero at an
/// eigenvalue, whatever path computed it.
fn det_residual(model: &aris::system::LinearModel, lam: C64) -> f64 {
    let r = model.reduce().unwrap();
    let n = r.m.nrows();
    let z = DMatrix::from_fn(n, n, |i, j| {
        lam * lam * r.m[(i, j)] + lam * r.c[(i, j)] + r.k[(i, j)]
    });
    // Equilibrate so that σ_min/σ_max measures singularity, not units.
    let d: Vec<f64> = (0..n)
        .map(|i| 1.0 / z[(i, i)].norm().max(f64::MIN_POSITIVE).sqrt())
        .collect();
    let z = DMatrix::from_fn(n, n, |i, j| z[(i, j)] * d[i] * d[j]);
    let sv = z.svd(false, false).singular_values;
    sv.min() / sv.max()
}

/// Item 1: a massless pendulum angle (I_D = 0) inside a system file. Checked against (a) the
/// determinant of the dynamic stiffness at every eigenvalue, (b) passivity (ζ ≥ 0), (c) the
/// singular-perturbation limit I_D → 0: the modes of I_D = 1e-9 kg m² are those of I_D = 0
/// plus one mode above 1e6 Hz (the bar's own rotation on its bearings, √(k/I_D)), (d) the
/// direct frequency response, and (e) a steady time history that returns and equals the
/// frequency response at 25 Hz.
#[test]
fn massless_rotation_in_a_system_file() {
    let m0 = Model::from_toml(&five_axis_with_i_d(None)).unwrap();
    let modes0 = modes(&m0.linear).unwrap();
    assert_eq!(
        modes0.rigid_body.len(),
        6,
        "free-free: six rigid-body modes"
    );
    for m in &modes0.modes {
        assert!(m.damping_ratio >= 0.0, "{m:?}");
        // The stiffest genuine mode is the other isolator's bar rotation, √(k_R R_D²/I_D)
        // ≈ 7.5 kHz; the defect produced modes at 3e8 … 9e65 Hz.
        assert!(
            m.frequency_hz < 1e5,
            "no spurious high modes: {}",
            m.frequency_hz
        );
        let res = det_residual(&m0.linear, m.eigenvalue);
        assert!(res < 1e-9, "det Z(λ) ≠ 0 at {}: {res:e}", m.eigenvalue);
    }
    let ms = Model::from_toml(&five_axis_with_i_d(Some(1e-9))).unwrap();
    let modes_s = modes(&ms.linear).unwrap();
    let low: Vec<f64> = modes_s
        .modes
        .iter()
        .map(|m| m.frequency_hz)
        .filter(|&f| f < 1e6)
        .collect();
    assert_eq!(low.len(), modes0.modes.len());
    assert_eq!(modes_s.modes.len(), modes0.modes.len() + 1);
    for (a, b) in low.iter().zip(&modes0.modes) {
        // The perturbation is O(I_D ω²/k) ≈ 1e-9 · (2π·1e3)² / 1e5 < 1e-6.
        assert!(
            (a / b.frequency_hz - 1.0).abs() < 1e-6,
            "{a} vs {}",
            b.frequency_hz
        );
    }
    // State space against the direct solve at 5..50 Hz for every hub load and output.
    let ss = StateSpace::new(&m0.linear).unwrap();
    let lm = &m0.linear;
    let freqs = [5.0, 17.3, 25.533, 40.0];
    for i in 0..lm.inputs().len() {
        let pairs: Vec<(usize, usize)> = (0..lm.outputs().len()).map(|o| (o, i)).collect();
        let direct = frequency_response(lm, &pairs, &freqs).unwrap();
        for (o, ch) in direct.channels.iter().enumerate() {
            let scale = ch.values.iter().map(|v| v.norm()).fold(0.0, f64::max);
            for (k, &f) in freqs.iter().enumerate() {
                let h = ss.transfer_at(o, i, TWO_PI * f).unwrap();
                assert!(
                    (h - ch.values[k]).norm() <= 1e-7 * scale,
                    "{} from {} at {f} Hz: {h} vs {}",
                    ch.output,
                    ch.input,
                    ch.values[k]
                );
            }
        }
    }
    // Time: on the steady state at 25 Hz, the samples follow the frequency response.
    let input = lm.input_index("hub_fz").unwrap();
    let exc = Excitation::single(input, 25.0, 1000.0);
    let opts = TimeOptions {
        dt: 1.0 / 1600.0,
        duration: 0.2,
        start: Start::SteadyState,
    };
    let th = simulate(lm, &exc, &opts).unwrap();
    let o = lm.output_index("fuselage_fz").unwrap();
    let h = frequency_response(lm, &[(o, input)], &[25.0])
        .unwrap()
        .channels[0]
        .values[0];
    let peak = th
        .output(o)
        .unwrap()
        .iter()
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(
        (peak / (1000.0 * h.norm()) - 1.0).abs() < 5e-3,
        "{peak} vs {}",
        1000.0 * h.norm()
    );
}

/// A generic two-mass chain: m1 on k1 to ground (optional), k2 between m1 and m2.
fn chain(m1: f64, m2: f64, k1: Option<f64>, k2: f64) -> String {
    let ground = k1.map_or(String::new(), |k| {
        format!("[[element]]\nkind = \"spring\"\nvalue = {k:e}\non = {{ z1 = 1.0 }}\n")
    });
    format!(
        "[model]\ncoordinates = [\"z1\", \"z2\"]\n\
         [[element]]\nkind = \"mass\"\nvalue = {m1:e}\non = {{ z1 = 1.0 }}\n\
         [[element]]\nkind = \"mass\"\nvalue = {m2:e}\non = {{ z2 = 1.0 }}\n{ground}\
         [[element]]\nkind = \"spring\"\nvalue = {k2:e}\non = {{ z1 = 1.0, z2 = -1.0 }}\n\
         [[input]]\nname = \"f1\"\non = {{ z1 = 1.0 }}\n\
         [[output]]\nname = \"x1\"\nquantity = \"displacement\"\non = {{ z1 = 1.0 }}\n"
    )
}

/// The roots ω² of the 2-DOF chain: det [[k1 + k2 − x m1, −k2], [−k2, k2 − x m2]] = 0,
/// m1 m2 x² − (m1 k2 + m2 (k1 + k2)) x + k1 k2 = 0, in the cancellation-free form.
fn chain_roots(m1: f64, m2: f64, k1: f64, k2: f64) -> (f64, f64) {
    let (a, b, c) = (m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2);
    let q = -0.5 * (b - (b * b - 4.0 * a * c).sqrt());
    let (x1, x2) = (c / q, q / a);
    (x1.min(x2), x1.max(x2))
}

/// Item 3: widely spread values. (a) 1 N/m to ground beside 1e12 N/m between two 1 kg masses:
/// a real 0.1125 Hz mode, no rigid-body mode; (b) the same without the ground spring: exactly
/// one rigid-body mode; (c) 1e-6 kg beside 1e6 kg: both modes by the hand-derived roots.
#[test]
fn widely_spread_values() {
    let m = Model::from_toml(&chain(1.0, 1.0, Some(1.0), 1e12)).unwrap();
    let md = modes(&m.linear).unwrap();
    assert!(md.rigid_body.is_empty());
    let (x1, x2) = chain_roots(1.0, 1.0, 1.0, 1e12);
    assert_eq!(md.modes.len(), 2);
    // The low root is decided by a cancellation in the assembled K (K₂₂ − K₂₁²/K₁₁ = 1e12 −
    // (1e12 − 0.5)): any method on M, K loses ε·k₂/k₁ ≈ 2e-4 of it (measured 5e-5).
    assert!((md.modes[0].frequency_hz / (x1.sqrt() / TWO_PI) - 1.0).abs() < 1e-3);
    assert!((md.modes[1].frequency_hz / (x2.sqrt() / TWO_PI) - 1.0).abs() < 1e-9);
    let m = Model::from_toml(&chain(1.0, 1.0, None, 1e12)).unwrap();
    let md = modes(&m.linear).unwrap();
    assert_eq!(md.rigid_body.len(), 1);
    assert_eq!(md.modes.len(), 1);
    // Free-free: ω² = k2 (1/m1 + 1/m2).
    assert!((md.modes[0].frequency_hz / ((2e12f64).sqrt() / TWO_PI) - 1.0).abs() < 1e-9);
    let m = Model::from_toml(&chain(1e6, 1e-6, Some(1e12), 1.0)).unwrap();
    let md = modes(&m.linear).unwrap();
    let (x1, x2) = chain_roots(1e6, 1e-6, 1e12, 1.0);
    assert_eq!(md.modes.len(), 2);
    assert!((md.modes[0].frequency_hz / (x1.sqrt() / TWO_PI) - 1.0).abs() < 1e-9);
    assert!((md.modes[1].frequency_hz / (x2.sqrt() / TWO_PI) - 1.0).abs() < 1e-9);
    // The antiresonance of f1 → x1 is m2 alone on k2: ω² = k2/m2 (Den Hartog).
    let t = aris::zeros::path_zeros(&m.linear, 0, 0).unwrap();
    let w = TWO_PI * t.antiresonances[0].frequency_hz;
    assert!((w * w / 1e6 - 1.0).abs() < 1e-9);
}

/// Item 3: a nearly incompressible fluid, k_v = 1e13 … 1e15 N/m (within the documented
/// range): the model's antiresonance equals Eq. (5) (and tends to Eq. 6).
#[test]
fn nearly_incompressible_fluid_keeps_its_antiresonance() {
    let src = example("braun1980-hydraulic.toml");
    for kv in [1e11, 1e13, 1e14, 1e15] {
        let text: String = src
            .lines()
            .map(|l| {
                if l.starts_with("k_v") {
                    format!("k_v = {kv:e}\n")
                } else {
                    format!("{l}\n")
                }
            })
            .collect();
        let m = Model::from_toml(&text).unwrap();
        let t = &tune(&m, None).unwrap()[0];
        let eq5 = t.closed_form.exact_hz[0];
        let model = t.model_undamped_hz().expect("an antiresonance");
        // The zero is decided by the fluid stiffness against the soft k_z = 800 N/m beside it:
        // the assembled matrices carry it to ε·k_v/k_z (1.25e12 at k_v = 1e15: 3e-4);
        // measured 5e-10 … 1.6e-6 for k_v = 1e11 … 1e15.
        let tol = 10.0 * f64::EPSILON * kv / 800.0;
        assert!(
            (model / eq5 - 1.0).abs() < tol.max(1e-9),
            "k_v {kv:e}: {model} vs {eq5}"
        );
        let damped = t.model_hz().expect("an antiresonance with damping");
        assert!(
            (damped / eq5 - 1.0).abs() < 1e-4,
            "k_v {kv:e}: {damped} vs {eq5}"
        );
    }
}

/// Item 4: no hang. The exponential refuses a step matrix beyond its bound at once (nalgebra's
/// `exp` never returns past ~1e38), and the balancing of a matrix with an infinite entry
/// returns (the state-space builder then reports the overflow).
#[test]
fn exponential_and_balancing_are_bounded() {
    let f = DMatrix::from_row_slice(2, 2, &[0.0, 1e40, -1e40, 0.0]);
    assert!(matches!(
        bounded_exp(&f, "test"),
        Err(Error::Untrusted { .. })
    ));
    let f = DMatrix::from_row_slice(2, 2, &[0.0, f64::INFINITY, -1.0, 0.0]);
    assert!(matches!(
        bounded_exp(&f, "test"),
        Err(Error::Untrusted { .. })
    ));
    // 1e100 N/m is outside the documented range: rejected before any numerics.
    let src = example("braun1980-hydraulic.toml").replace("k_s = 2.0e3", "k_s = 1e100");
    assert!(src.contains("k_s = 1e100"));
    let err = Model::from_toml(&src).unwrap_err();
    assert!(err.to_string().contains("1e15"), "{err}");
}

/// Item 5: non-finite results are errors. A coefficient of 1e308 and an amplitude of 1e308
/// are refused with their limits; the acceleration of a massless coordinate that the force
/// drives directly is an improper output: its time history is an error naming it, not zeros.
#[test]
fn no_silent_non_finite_results() {
    let big = chain(1.0, 1.0, Some(1.0), 1e3).replace(
        "name = \"x1\"\nquantity = \"displacement\"\non = { z1 = 1.0 }",
        "name = \"x1\"\nquantity = \"displacement\"\non = { z1 = 1e308 }",
    );
    let err = Model::from_toml(&big).unwrap_err();
    assert!(err.to_string().contains("coefficient"), "{err}");
    let m = Model::from_toml(&chain(1.0, 1.0, Some(1.0), 1e3)).unwrap();
    let exc = Excitation::single(0, 1.0, 1e308);
    let opts = TimeOptions {
        dt: 0.01,
        duration: 0.1,
        start: Start::FromRest,
    };
    assert!(matches!(
        simulate(&m.linear, &exc, &opts),
        Err(Error::InvalidArgument { .. })
    ));
    // z1 massless, a spring to ground and a damper to z2 (mass); force on z1; output z̈1.
    // z1 follows the force algebraically (k z1 + c(ż1 − ż2) = F), so z̈1 needs Ḟ.
    let improper = "[model]\ncoordinates = [\"z1\", \"z2\"]\n\
        [[element]]\nkind = \"mass\"\nvalue = 2.0\non = { z2 = 1.0 }\n\
        [[element]]\nkind = \"spring\"\nvalue = 1e4\non = { z1 = 1.0 }\n\
        [[element]]\nkind = \"spring\"\nvalue = 1e3\non = { z2 = 1.0 }\n\
        [[element]]\nkind = \"damper\"\nvalue = 10.0\non = { z1 = 1.0, z2 = -1.0 }\n\
        [[input]]\nname = \"f\"\non = { z1 = 1.0 }\n\
        [[output]]\nname = \"a1\"\nquantity = \"acceleration\"\non = { z1 = 1.0 }\n\
        [[output]]\nname = \"x2\"\nquantity = \"displacement\"\non = { z2 = 1.0 }\n";
    let m = Model::from_toml(improper).unwrap();
    let exc = Excitation::single(0, 5.0, 100.0);
    let th = simulate(&m.linear, &exc, &opts).unwrap();
    match th.output(0) {
        Err(Error::ImproperOutput { output, .. }) => assert_eq!(output, "a1"),
        other => panic!("expected an improper-output error, got {other:?}"),
    }
    assert!(th.output(1).unwrap().iter().all(|v| v.is_finite()));
}

/// Item 6: values outside the documented physical ranges are refused with the range, and a
/// missing key of the sixth `[[isolator]]` is reported with its name at its own line.
#[test]
fn ranges_and_messages() {
    let src = example("braun1980-hydraulic.toml");
    for (key, bad) in [("m_d", "1e300"), ("m_d", "1e-308"), ("m_f", "1e100")] {
        let text: String = src
            .lines()
            .map(|l| {
                if l.starts_with(&format!("{key} ")) {
                    format!("{key} = {bad}\n")
                } else {
                    format!("{l}\n")
                }
            })
            .collect();
        let err = Model::from_toml(&text).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("between 1e-9 and 1e9 kg"), "{msg}");
        assert!(msg.contains(bad), "the value as written: {msg}");
    }
    let src = example("five-axis-system.toml");
    let mut parts: Vec<String> = src.split("[[isolator]]").map(String::from).collect();
    assert_eq!(parts.len(), 7, "six isolators");
    parts[6] = parts[6]
        .lines()
        .filter(|l| !l.starts_with("k_d"))
        .collect::<Vec<_>>()
        .join("\n");
    let text = parts.join("[[isolator]]");
    let err = Model::from_toml(&text).unwrap_err();
    assert!(err.to_string().contains("isolator.lateral.k_d"), "{err}");
    let span = err.span().expect("a span");
    let line = aris::error::line_col(&text, span.start).0;
    let sixth = text.match_indices("[[isolator]]").nth(5).unwrap().0;
    assert_eq!(line, aris::error::line_col(&text, sixth).0);
}
