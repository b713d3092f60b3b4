//! The engine against independent references: the paper's printed Appendix B matrices, the
//! hand-expanded Appendix A energy, analytic 1- and 2-DOF frequency responses, static and
//! high-frequency limits, reciprocity, the state-space form against the direct solve, and
//! textbook modes.
#![allow(non_snake_case, clippy::needless_range_loop)]

mod common;
use aris::frf::{frequency_response, solve_at, C64};
use aris::isolator::{Hydraulic, Isolator, Mechanical};
use aris::modes::modes;
use aris::rig::{Rig, INPUT, TRANSMISSIBILITY};
use aris::statespace::StateSpace;
use aris::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};
use common::cases;
use nalgebra::DMatrix;
use proptest::prelude::*;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

fn free_rig(m_r: f64, m_f: f64) -> Rig {
    Rig::free_free(m_r, m_f)
}

fn close(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) -> bool {
    (a - b).norm() <= tol * b.norm().max(1.0)
}

prop_compose! {
    fn hydraulic()(
        m_d in 0.3f64..5.0, q in 1.5f64..12.0, a_s in 2e-4f64..2e-3,
        k_d in 1e5f64..3e6, k_p in 0.0f64..5e5, k_s in 0.0f64..2e4, k_z in 0.0f64..5e4,
        k_v in 1e7f64..1e10, c_d in 0.0f64..500.0, c_s in 0.0f64..50.0,
        c_z in 0.0f64..50.0, c_v in 0.0f64..500.0,
    ) -> Hydraulic {
        Hydraulic { m_d, a_p: q * a_s, a_s, k_d, c_d, k_p, k_s, c_s, k_z, c_z, k_v, c_v, stages: vec![] }
    }
}

prop_compose! {
    fn mechanical()(
        m_d in 0.5f64..5.0, q in 2.0f64..12.0, e in 0.02f64..0.2, k_d in 1e5f64..1e7,
        k_f in 1e7f64..1e10, k_r in 1e7f64..1e10, k_t in 0.0f64..2e3, i_d in 0.0f64..0.05,
        c_d in 0.0f64..500.0, c_f in 0.0f64..50.0, c_r in 0.0f64..50.0, c_t in 0.0f64..1.0,
    ) -> Mechanical {
        Mechanical { m_d, i_d, r_d: q * e, e, k_d, c_d, k_f, c_f, k_r, c_r, k_t, c_t, stages: vec![] }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(128)))]

    /// Appendix B as printed (with the scan's `M_p` read as M_F, M_D): the assembled
    /// hydraulic M, C, K equal the paper's matrices entry by entry.
    #[test]
    fn hydraulic_matrices_equal_appendix_b(h in hydraulic(), m_r in 50.0f64..500.0, m_f in 100.0f64..2000.0) {
        let lm = free_rig(m_r, m_f).model(&Isolator::Hydraulic(h.clone())).unwrap();
        let a = lm.assemble();
        let Q = h.a_p / h.a_s;
        let (kD, kp, ks, kz, kv) = (h.k_d, h.k_p, h.k_s, h.k_z, h.k_v);
        let (cD, cs, cz, cv) = (h.c_d, h.c_s, h.c_z, h.c_v);
        let M = DMatrix::from_row_slice(3, 3, &[m_r, 0.0, 0.0, 0.0, m_f, 0.0, 0.0, 0.0, h.m_d]);
        let C = DMatrix::from_row_slice(3, 3, &[
            cD + cz + cs * Q * Q + cv * (Q - 1.0).powi(2), -cD - cs * Q * Q - cv * Q * (Q - 1.0), -cz + cv * (Q - 1.0),
            -cD - cs * Q * Q - cv * Q * (Q - 1.0), cD + (cs + cv) * Q * Q, -cv * Q,
            -cz + cv * (Q - 1.0), -cv * Q, cz + cv,
        ]);
        let K = DMatrix::from_row_slice(3, 3, &[
            kD + kp + kz + ks * Q * Q + kv * (Q - 1.0).powi(2), -kD - kp - ks * Q * Q - kv * Q * (Q - 1.0), -kz + kv * (Q - 1.0),
            -kD - kp - ks * Q * Q - kv * Q * (Q - 1.0), kD + kp + (ks + kv) * Q * Q, -kv * Q,
            -kz + kv * (Q - 1.0), -kv * Q, kz + kv,
        ]);
        prop_assert!(close(&a.m, &M, 1e-14));
        prop_assert!(close(&a.c, &C, 1e-13), "C = {} expected {}", a.c, C);
        prop_assert!(close(&a.k, &K, 1e-13), "K = {} expected {}", a.k, K);
        prop_assert_eq!(a.g.nrows(), 0);
    }

    /// Appendix A (reconstructed in NOTES.md): K expanded by hand from
    /// V = ½k_D(z_R−z_F)² + ½k_R(z_D−R_Dφ−z_R)² + ½k_F(z_D−(R_D−e)φ−z_F)² + ½(2k_T)φ²,
    /// coordinates (z_R, z_F, z_D, φ_D).
    #[test]
    fn mechanical_stiffness_equals_hand_expansion(m in mechanical()) {
        let lm = free_rig(135.0, 650.0).model(&Isolator::Mechanical(m.clone())).unwrap();
        let a = lm.assemble();
        let (kD, kF, kR, kT, RD, e) = (m.k_d, m.k_f, m.k_r, m.k_t, m.r_d, m.e);
        let b = RD - e;
        let K = DMatrix::from_row_slice(4, 4, &[
            kD + kR, -kD, -kR, kR * RD,
            -kD, kD + kF, -kF, kF * b,
            -kR, -kF, kR + kF, -kR * RD - kF * b,
            kR * RD, kF * b, -kR * RD - kF * b, kR * RD * RD + kF * b * b + 2.0 * kT,
        ]);
        prop_assert!(close(&a.k, &K, 1e-13), "K = {} expected {}", a.k, K);
        let M = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![135.0, 650.0, m.m_d, m.i_d]));
        prop_assert!(close(&a.m, &M, 1e-14));
    }

    /// The state-space form (massless coordinates condensed, balanced) reproduces the direct
    /// dynamic-stiffness solve for every rig channel, including I_D = 0 with damped bearings
    /// (a massless, damped bar angle: a first-order state) and rigid bearings.
    #[test]
    fn state_space_equals_direct_solve(m in mechanical(), h in hydraulic(), massless in any::<bool>(),
                                       rigid in any::<bool>(), f in 1.0f64..400.0) {
        let mut m = m;
        if massless { m.i_d = 0.0; }
        if rigid { m.k_f = f64::INFINITY; m.k_r = f64::INFINITY; }
        for iso in [Isolator::Mechanical(m.clone()), Isolator::Hydraulic(h.clone())] {
            let rig = Rig { k_air: 2e3, c_air: 30.0, k_leaf_f: 1e3, ..free_rig(135.0, 300.0) };
            let lm = rig.model(&iso).unwrap();
            let ss = StateSpace::new(&lm).unwrap();
            let pairs: Vec<_> = (0..lm.outputs().len()).map(|o| (o, 0)).collect();
            let frf = frequency_response(&lm, &pairs, &[f]).unwrap();
            for (o, ch) in frf.channels.iter().enumerate() {
                prop_assert!(ss.proper[o]);
                let h_ss = ss.transfer_at(o, 0, TWO_PI * f).unwrap();
                let h_d = ch.values[0];
                // Both paths solve systems whose condition number reaches ~1e9 here (a
                // fluid stiffness up to 1e10 N/m beside a 2e3 N/m air spring, at 1 Hz), so
                // 1e-6 is what double precision guarantees; a modelling error shows as O(1).
                prop_assert!((h_ss - h_d).norm() <= 1e-6 * h_d.norm().max(1e-30),
                    "{}: state space {} vs direct {}", ch.output, h_ss, h_d);
            }
        }
    }

    /// Maxwell–Betti reciprocity: for a random symmetric mass–spring–damper chain, the
    /// receptance z_i/F_j equals z_j/F_i.
    #[test]
    fn reciprocity(ms in prop::collection::vec(0.1f64..10.0, 4), ks in prop::collection::vec(1e2f64..1e5, 5),
                   cs in prop::collection::vec(0.0f64..10.0, 5), f in 0.5f64..50.0) {
        let mut lm = LinearModel::new();
        let z: Vec<usize> = (0..4).map(|i| lm.coordinate(&format!("z{i}"))).collect();
        for i in 0..4 {
            lm.add(Element::new(format!("m{i}"), ElementKind::Inertia(ms[i]), vec![(z[i], 1.0)])).unwrap();
        }
        for i in 0..5 {
            let on = match i { 0 => vec![(z[0], 1.0)], 4 => vec![(z[3], 1.0)], _ => vec![(z[i - 1], 1.0), (z[i], -1.0)] };
            lm.add(Element::new(format!("k{i}"), ElementKind::Spring(ks[i]), on.clone())).unwrap();
            lm.add(Element::new(format!("c{i}"), ElementKind::Damper(cs[i]), on)).unwrap();
        }
        for i in 0..4 {
            lm.add_input(Input { name: format!("f{i}"), on: vec![(z[i], 1.0)] }).unwrap();
            lm.add_output(Output::of(format!("x{i}"), "m/N", Quantity::Displacement, vec![(z[i], 1.0)])).unwrap();
        }
        let pairs: Vec<_> = (0..4).flat_map(|i| (0..4).map(move |j| (i, j))).collect();
        let frf = frequency_response(&lm, &pairs, &[f]).unwrap();
        for i in 0..4 {
            for j in 0..4 {
                let a = frf.channels[i * 4 + j].values[0];
                let b = frf.channels[j * 4 + i].values[0];
                prop_assert!((a - b).norm() <= 1e-12 * a.norm());
            }
        }
    }
}

/// Single degree of freedom, analytic: z/F = 1 / (k − mω² + icω); magnitude and phase.
#[test]
fn sdof_frf_is_analytic() {
    let (m, k, c) = (2.0, 8.0e3, 12.0);
    let lm = aris::problems::sdof(m, k, c);
    let fs: Vec<f64> = (1..200).map(|i| i as f64 * 0.1).collect();
    let frf = frequency_response(&lm, &[(0, 0), (2, 0)], &fs).unwrap();
    let phase = frf.channels[0].phase_deg();
    for (n, &f) in fs.iter().enumerate() {
        let w = TWO_PI * f;
        let h = C64::new(1.0, 0.0) / C64::new(k - m * w * w, c * w);
        assert!((frf.channels[0].values[n] - h).norm() < 1e-14 * h.norm());
        assert!((frf.channels[1].values[n] + w * w * h).norm() < 1e-12 * (w * w * h).norm());
        // Phase lags from 0 towards −180°, −90° at ω_n = 10.07 Hz.
        let expect = -(c * w).atan2(k - m * w * w).to_degrees();
        assert!(
            (phase[n] - expect).abs() < 1e-9,
            "{} vs {}",
            phase[n],
            expect
        );
    }
    // Damped SDOF eigenvalue: λ = −ζω_n ± iω_n√(1−ζ²), ζ = c / (2√(km)).
    let md = modes(&lm).unwrap();
    let wn = (k / m).sqrt();
    let zeta = c / (2.0 * (k * m).sqrt());
    assert_eq!(md.modes.len(), 1);
    assert!((md.modes[0].frequency_hz - wn / TWO_PI).abs() < 1e-12 * wn);
    assert!((md.modes[0].damping_ratio - zeta).abs() < 1e-12);
    assert!(
        (md.modes[0].damped_frequency_hz - wn * (1.0 - zeta * zeta).sqrt() / TWO_PI).abs() < 1e-10
    );
}

/// Undamped 2-DOF chain ground–k1–m1–k2–m2, force on m1, analytic receptances
/// (e.g. Den Hartog, *Mechanical Vibrations*, §3.2):
/// z1/F = (k2 − m2ω²)/Δ, z2/F = k2/Δ, Δ = (k1 + k2 − m1ω²)(k2 − m2ω²) − k2².
#[test]
fn two_dof_frf_is_analytic() {
    let (m1, m2, k1, k2) = (5.0, 1.5, 4.0e4, 6.0e3);
    let mut lm = LinearModel::new();
    let a = lm.coordinate("z1");
    let b = lm.coordinate("z2");
    lm.add(Element::new("m1", ElementKind::Inertia(m1), vec![(a, 1.0)]))
        .unwrap();
    lm.add(Element::new("m2", ElementKind::Inertia(m2), vec![(b, 1.0)]))
        .unwrap();
    lm.add(Element::new("k1", ElementKind::Spring(k1), vec![(a, 1.0)]))
        .unwrap();
    lm.add(Element::new(
        "k2",
        ElementKind::Spring(k2),
        vec![(a, 1.0), (b, -1.0)],
    ))
    .unwrap();
    lm.add_input(Input {
        name: "f".into(),
        on: vec![(a, 1.0)],
    })
    .unwrap();
    lm.add_output(Output::of(
        "z1",
        "m/N",
        Quantity::Displacement,
        vec![(a, 1.0)],
    ))
    .unwrap();
    lm.add_output(Output::of(
        "z2",
        "m/N",
        Quantity::Displacement,
        vec![(b, 1.0)],
    ))
    .unwrap();
    let fs = [0.5, 3.0, 7.7, 11.0, 25.0, 80.0];
    let frf = frequency_response(&lm, &[(0, 0), (1, 0)], &fs).unwrap();
    for (n, &f) in fs.iter().enumerate() {
        let w2 = (TWO_PI * f).powi(2);
        let det = (k1 + k2 - m1 * w2) * (k2 - m2 * w2) - k2 * k2;
        let h1 = (k2 - m2 * w2) / det;
        let h2 = k2 / det;
        assert!((frf.channels[0].values[n].re - h1).abs() < 1e-12 * h1.abs());
        assert!((frf.channels[1].values[n].re - h2).abs() < 1e-12 * h2.abs());
        assert!(frf.channels[0].values[n].im.abs() < 1e-12 * h1.abs());
    }
}

/// Textbook modes: two equal masses between three equal springs (fixed–mass–mass–fixed),
/// ω₁ = √(k/m) with shape (1, 1), ω₂ = √(3k/m) with shape (1, −1) (S. S. Rao, *Mechanical
/// Vibrations*, ch. 5, the two-degree-of-freedom spring–mass system with k1 = k2 = k3 = k,
/// m1 = m2 = m).
#[test]
fn textbook_two_dof_modes() {
    let (m, k) = (10.0, 1.0e4);
    let mut lm = LinearModel::new();
    let a = lm.coordinate("x1");
    let b = lm.coordinate("x2");
    for (i, on) in [(a, 1.0), (b, 1.0)].into_iter().enumerate() {
        lm.add(Element::new(
            format!("m{i}"),
            ElementKind::Inertia(m),
            vec![on],
        ))
        .unwrap();
    }
    lm.add(Element::new("k1", ElementKind::Spring(k), vec![(a, 1.0)]))
        .unwrap();
    lm.add(Element::new(
        "k2",
        ElementKind::Spring(k),
        vec![(a, 1.0), (b, -1.0)],
    ))
    .unwrap();
    lm.add(Element::new("k3", ElementKind::Spring(k), vec![(b, 1.0)]))
        .unwrap();
    let md = modes(&lm).unwrap();
    assert_eq!(md.modes.len(), 2);
    assert!(md.rigid_body.is_empty());
    let w1 = (k / m).sqrt() / TWO_PI;
    let w2 = (3.0 * k / m).sqrt() / TWO_PI;
    assert!((md.modes[0].frequency_hz - w1).abs() < 1e-12 * w1);
    assert!((md.modes[1].frequency_hz - w2).abs() < 1e-12 * w2);
    let s0 = &md.modes[0].shape;
    let s1 = &md.modes[1].shape;
    assert!((s0[0] - s0[1]).norm() < 1e-12 && (s0[0].norm() - 1.0).abs() < 1e-12);
    assert!((s1[0] + s1[1]).norm() < 1e-12);
    assert!(md.modes.iter().all(|m| m.damping_ratio.abs() < 1e-12));
}

/// The free-free rig: one rigid-body mode (uniform translation), and at low frequency the
/// transmissibility tends to M_F / (M_R + M_F + M_D) (everything moves as one body); at high
/// frequency, for the incompressible hydraulic isolator, springs no longer matter and the
/// inertia coupling through the constraint z_D = (1−Q) z_R + Q z_F gives
/// T∞ = M_F M_D Q(Q−1) / ((M_R + M_D(Q−1)²)(M_F + M_D Q²) − M_D² Q²(Q−1)²).
#[test]
fn free_free_rig_limits_and_rigid_body_mode() {
    let (m_r, m_f) = (135.0, 300.0);
    let h = Hydraulic {
        m_d: 1.27,
        a_p: 7.3e-3,
        a_s: 1e-3,
        k_d: 1.2e6,
        c_d: 0.0,
        k_p: 0.0,
        k_s: 0.0,
        c_s: 0.0,
        k_z: 5e3,
        c_z: 0.0,
        k_v: f64::INFINITY,
        c_v: 0.0,
        stages: vec![],
    };
    let lm = free_rig(m_r, m_f)
        .model(&Isolator::Hydraulic(h.clone()))
        .unwrap();
    let o = lm.output_index(TRANSMISSIBILITY).unwrap();
    let i = lm.input_index(INPUT).unwrap();
    let frf = frequency_response(&lm, &[(o, i)], &[1e-3, 1e5]).unwrap();
    let t0 = frf.channels[0].values[0];
    let expect0 = m_f / (m_r + m_f + h.m_d);
    // At 1 mHz the first correction is of relative order (f / f_a)² ≈ 1e-9 (a few times that
    // with the mass ratios): 5e-8 separates it from a wrong limit, which would be O(1).
    assert!(
        (t0.re - expect0).abs() < 5e-8 * expect0,
        "{t0} vs {expect0}"
    );
    let (q, md): (f64, f64) = (7.3, h.m_d);
    let det = (m_r + md * (q - 1.0).powi(2)) * (m_f + md * q * q) - (md * q * (q - 1.0)).powi(2);
    let tinf = m_f * md * q * (q - 1.0) / det;
    let t1 = frf.channels[0].values[1];
    assert!((t1.norm() - tinf).abs() < 1e-5 * tinf, "{t1} vs {tinf}");
    let mds = modes(&lm).unwrap();
    assert_eq!(mds.rigid_body.len(), 1);
    assert!(mds.rigid_body[0].iter().all(|v| (v - 1.0).abs() < 1e-12));
    // Exactly at 0 Hz the free-free dynamic stiffness is singular: a clear error.
    let r = lm.reduce().unwrap();
    assert!(matches!(
        solve_at(&r, 0.0),
        Err(aris::Error::SingularSystem { .. })
    ));
}

/// A mechanism (a coordinate with nothing acting on it but a force) is named, not a panic.
#[test]
fn mechanism_is_reported() {
    let mut lm = LinearModel::new();
    let a = lm.coordinate("a");
    let b = lm.coordinate("floating");
    lm.add(Element::new("m", ElementKind::Inertia(1.0), vec![(a, 1.0)]))
        .unwrap();
    lm.add(Element::new("k", ElementKind::Spring(1.0), vec![(a, 1.0)]))
        .unwrap();
    lm.add(Element::new("k2", ElementKind::Spring(0.0), vec![(b, 1.0)]))
        .unwrap();
    let err = modes(&lm).unwrap_err();
    assert!(err.to_string().contains("floating"), "{err}");
}

/// A very stiff design (bar inertia 1.5e-6 kg m², a 1e10 N/m bearing: modes from 2 Hz to
/// ~1e8 Hz) on the free-free rig: every undamped mode is found and equals the symmetric
/// eigenproblem M^{-1/2} K M^{-1/2} (an independent solver path), and the one rigid-body
/// mode is not mistaken for, or allowed to hide, a low mode.
#[test]
fn stiff_model_keeps_its_low_modes() {
    let m = Mechanical {
        m_d: 4.92,
        i_d: 1.4559e-6,
        r_d: 1.5685,
        e: 0.13604,
        k_d: 1e5,
        c_d: 0.0,
        k_f: 2.49e9,
        c_f: 0.0,
        k_r: 1e7,
        c_r: 0.0,
        k_t: 0.0,
        c_t: 0.0,
        stages: vec![],
    };
    let lm = free_rig(50.0, 100.0)
        .model(&Isolator::Mechanical(m))
        .unwrap();
    let md = modes(&lm).unwrap();
    assert_eq!(md.rigid_body.len(), 1);
    let a = lm.assemble();
    let mh = a.m.map_diagonal(|x| 1.0 / x.sqrt());
    let s = DMatrix::from_diagonal(&mh) * &a.k * DMatrix::from_diagonal(&mh);
    let mut w: Vec<f64> = s
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .map(|l| l.max(0.0).sqrt() / TWO_PI)
        .collect();
    w.sort_by(f64::total_cmp);
    let elastic = &w[1..];
    assert_eq!(
        md.modes.len(),
        elastic.len(),
        "{:?} vs {elastic:?}",
        md.modes.iter().map(|m| m.frequency_hz).collect::<Vec<_>>()
    );
    for (m, e) in md.modes.iter().zip(elastic) {
        assert!(
            (m.frequency_hz / e - 1.0).abs() < 1e-6,
            "{} vs {e}",
            m.frequency_hz
        );
    }
}
