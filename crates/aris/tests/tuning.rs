//! The paper's tuning equations (2), (3), (5), (6) against the assembled model's numeric
//! antiresonance (lowest transmission zero of F_R → M_F z̈_F), for random physical designs.
//!
//! Tolerance 1e-9 relative: the zeros come from orthogonal deflation and an eigenvalue solve
//! of a balanced matrix whose frequency spread (bearing modes vs. tuning) is at most ~1e3, so
//! the expected error is ~1e-13; 1e-9 leaves room without hiding a wrong formula (a formula
//! error shows at the 1e-3 level or above).
#![allow(non_snake_case, clippy::needless_range_loop)]

mod common;
use aris::isolator::{Hydraulic, Isolator, Mechanical};
use aris::rig::{Rig, INPUT, TRANSMISSIBILITY};
use aris::zeros::path_zeros;
use common::cases;
use proptest::prelude::*;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

fn rig(m_r: f64, m_f: f64, k_air: f64, k_leaf: f64) -> Rig {
    Rig {
        m_r,
        m_f,
        k_air,
        c_air: 0.0,
        k_leaf_r: k_leaf,
        c_leaf_r: 0.0,
        k_leaf_f: 2.0 * k_leaf,
        c_leaf_f: 0.0,
    }
}

/// All antiresonances (rad/s) of the rig's transmissibility path.
fn model_zeros(rig: &Rig, iso: &Isolator) -> Vec<f64> {
    let m = rig.model(iso).unwrap();
    let z = path_zeros(
        &m,
        m.output_index(TRANSMISSIBILITY).unwrap(),
        m.input_index(INPUT).unwrap(),
    )
    .unwrap();
    z.antiresonances.iter().map(|z| z.s.norm()).collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Eq. (2) exactly as printed (finite k_F, k_R), solved for M_D: an independent transcription
/// of the paper's formula, against which the library's compliance form is checked.
fn eq2_as_printed(m: &Mechanical, w: f64) -> f64 {
    let (kF, kR, kD) = (m.k_f, m.k_r, m.k_d);
    let Q = m.r_d / m.e;
    let kTs = 2.0 * m.k_t / (m.e * m.e);
    let IDs = m.i_d / (m.e * m.e);
    let ktot = kD + 1.0 / (1.0 / kF + 1.0 / kR + 1.0 / kTs);
    let w2 = w * w;
    (ktot * (kTs * (kF + kR) + kF * kR) - w2 * IDs * (kD * (kF + kR) + kF * kR))
        / (w2
            * (kD * (kTs - w2 * IDs + kF * (Q - 1.0).powi(2) + kR * Q * Q)
                + kF * kR * Q * (Q - 1.0)))
}

/// Eq. (5) exactly as printed (finite k_v), solved for M_D.
fn eq5_as_printed(h: &Hydraulic, w: f64) -> f64 {
    let Q = h.a_p / h.a_s;
    let ktot = h.k_d + h.k_p + Q * Q * (h.k_s + h.k_z * h.k_v / (h.k_z + h.k_v));
    ktot * (h.k_z + h.k_v) / (w * w * (h.k_d + h.k_p + h.k_s * Q * Q + h.k_v * Q * (Q - 1.0)))
}

prop_compose! {
    fn mechanical(rigid: bool)(
        m_d in 0.5f64..5.0, q in 2.0f64..12.0, e in 0.02f64..0.2,
        // Elastomeric bearings: 1e7 to 1e9 N/m radially ("very high radial stiffness",
        // Table 1). Beyond k_R/k_D ≈ 1e4 the notch itself is only resolved to ~1e-9 in
        // double precision (the dynamic stiffness' condition number is ~k_R/(ω_a² M_D)).
        k_d in 1e5f64..1e7, lkf in 7.0f64..9.0, lkr in 7.0f64..9.0,
        k_t in 0.0f64..2e3, i_d in 0.0f64..0.05,
    ) -> Mechanical {
        Mechanical {
            m_d, i_d, r_d: q * e, e, k_d, c_d: 0.0,
            k_f: if rigid { f64::INFINITY } else { 10f64.powf(lkf) }, c_f: 0.0,
            k_r: if rigid { f64::INFINITY } else { 10f64.powf(lkr) }, c_r: 0.0,
            k_t, c_t: 0.0,
            stages: vec![],
        }
    }
}

prop_compose! {
    fn hydraulic(rigid: bool)(
        m_d in 0.3f64..5.0, q in 2.0f64..12.0, a_s in 2e-4f64..2e-3,
        k_d in 1e5f64..3e6, k_p in 0.0f64..5e5, k_s in 0.0f64..2e4,
        k_z in 0.0f64..5e4, lkv in 7.0f64..10.0,
    ) -> Hydraulic {
        Hydraulic {
            m_d, a_p: q * a_s, a_s, k_d, c_d: 0.0, k_p, k_s, c_s: 0.0, k_z, c_z: 0.0,
            k_v: if rigid { f64::INFINITY } else { 10f64.powf(lkv) }, c_v: 0.0,
            stages: vec![],
        }
    }
}

prop_compose! {
    fn any_rig()(m_r in 50.0f64..500.0, m_f in 100.0f64..2000.0,
                 k_air in 0.0f64..1e4, k_leaf in 0.0f64..1e4) -> Rig {
        rig(m_r, m_f, k_air, k_leaf)
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(128)))]

    /// Eq. (2): both roots (the tuning and, with bar inertia, the second antiresonance) equal
    /// the full four-coordinate model's zeros; the library's Eq. (2) equals the printed one.
    #[test]
    fn eq2_equals_mechanical_model(m in mechanical(false), r in any_rig()) {
        let roots = m.eq2_antiresonances().unwrap();
        let zs = model_zeros(&r, &Isolator::Mechanical(m.clone()));
        prop_assert_eq!(zs.len(), roots.len(), "zeros {:?} vs Eq. 2 {:?}", zs, roots);
        for (z, w) in zs.iter().zip(&roots) {
            prop_assert!(rel(*z, *w) < 1e-9, "model {} vs Eq. 2 {} rad/s", z, w);
        }
        let w = roots[0];
        prop_assert!(rel(m.eq2_pendulum_mass(w), eq2_as_printed(&m, w)) < 1e-12);
        prop_assert!(rel(m.eq2_pendulum_mass(w), m.m_d) < 1e-9);
    }

    /// Rigid bearings (k_F = k_R = "inf", constraints eliminated exactly):
    /// ω_a² = (k_D + 2k_T/e²) / (M_D Q(Q−1) + I_D/e²), the limit of Eq. (2).
    #[test]
    fn rigid_bearing_limit(m in mechanical(true), r in any_rig()) {
        let q = m.r_d / m.e;
        let w = ((m.k_d + 2.0 * m.k_t / (m.e * m.e)) / (m.m_d * q * (q - 1.0) + m.i_d / (m.e * m.e))).sqrt();
        let zs = model_zeros(&r, &Isolator::Mechanical(m.clone()));
        prop_assert_eq!(zs.len(), 1);
        prop_assert!(rel(zs[0], w) < 1e-9, "model {} vs closed form {}", zs[0], w);
        prop_assert!(rel(m.eq2_antiresonances().unwrap()[0], w) < 1e-12);
    }

    /// Eq. (3): rigid bearings, k_T = 0, I_D = 0 gives M_D = k_D / (ω² Q(Q−1)) exactly.
    #[test]
    fn eq3_is_exact_in_its_limit(mut m in mechanical(true), r in any_rig()) {
        m.k_t = 0.0;
        m.i_d = 0.0;
        let zs = model_zeros(&r, &Isolator::Mechanical(m.clone()));
        let q = m.r_d / m.e;
        let w = (m.k_d / (m.m_d * q * (q - 1.0))).sqrt();
        prop_assert!(rel(zs[0], w) < 1e-9);
        prop_assert!(rel(m.eq3_antiresonance(), w) < 1e-12);
    }

    /// Eq. (5): the three-coordinate hydraulic model with compressible fluid.
    #[test]
    fn eq5_equals_hydraulic_model(h in hydraulic(false), r in any_rig()) {
        let w = h.eq5_antiresonance();
        let zs = model_zeros(&r, &Isolator::Hydraulic(h.clone()));
        prop_assert_eq!(zs.len(), 1);
        prop_assert!(rel(zs[0], w) < 1e-9, "model {} vs Eq. 5 {}", zs[0], w);
        prop_assert!(rel(h.eq5_pendulum_mass(w), eq5_as_printed(&h, w)) < 1e-12);
    }

    /// Eq. (6): k_v = "inf" (incompressible fluid, the constraint ξ = 0) is exact.
    #[test]
    fn eq6_is_exact_for_incompressible_fluid(h in hydraulic(true), r in any_rig()) {
        let w = h.eq6_antiresonance();
        let zs = model_zeros(&r, &Isolator::Hydraulic(h.clone()));
        prop_assert_eq!(zs.len(), 1);
        prop_assert!(rel(zs[0], w) < 1e-9, "model {} vs Eq. 6 {}", zs[0], w);
        prop_assert!(rel(h.eq5_antiresonance(), w) < 1e-12, "Eq. 5 at k_v = inf is Eq. 6");
    }

    /// The pendulum mass for a target frequency, put back into the design, tunes the model
    /// to that target (both isolator types, exact equations).
    #[test]
    fn pendulum_mass_round_trip(m in mechanical(false), h in hydraulic(false), target in 10.0f64..60.0) {
        let r = rig(135.0, 300.0, 0.0, 0.0);
        let mut m = m;
        m.i_d = 0.0; // so that every target is reachable
        let iso = Isolator::Mechanical(m.clone());
        m.m_d = iso.pendulum_mass_for(target).unwrap().exact_kg;
        let z = model_zeros(&r, &Isolator::Mechanical(m))[0];
        prop_assert!(rel(z / TWO_PI, target) < 1e-9);
        let mut h = h;
        h.m_d = Isolator::Hydraulic(h.clone()).pendulum_mass_for(target).unwrap().exact_kg;
        let z = model_zeros(&r, &Isolator::Hydraulic(h))[0];
        prop_assert!(rel(z / TWO_PI, target) < 1e-9);
    }
}

/// NOTES.md's worked figures from Table 2: Eq. (6) gives f_a = 27.15 Hz for the hydraulic
/// isolator (k_tot = 1.7e6 N/m, M_D = 1.27 kg, Q_A = 7.3) and Eq. (3) without bar inertia
/// 31.1 Hz for the mechanical one (k_tot = 6.3e6 N/m, M_D = 2 kg, Q_R = 9.6).
#[test]
fn table2_worked_figures() {
    let f6 = (1.7e6_f64 / (1.27 * 7.3 * 6.3)).sqrt() / TWO_PI;
    assert!((f6 - 27.15).abs() < 0.005, "{f6}");
    let h = Hydraulic {
        m_d: 1.27,
        a_p: 7.3e-3,
        a_s: 1e-3,
        k_d: 1.7e6,
        c_d: 0.0,
        k_p: 0.0,
        k_s: 0.0,
        c_s: 0.0,
        k_z: 0.0,
        c_z: 0.0,
        k_v: f64::INFINITY,
        c_v: 0.0,
        stages: vec![],
    };
    assert!((h.eq6_antiresonance() / TWO_PI - 27.15).abs() < 0.005);
    let m = Mechanical {
        m_d: 2.0,
        i_d: 0.0,
        r_d: 0.96,
        e: 0.1,
        k_d: 6.3e6,
        c_d: 0.0,
        k_f: f64::INFINITY,
        c_f: 0.0,
        k_r: f64::INFINITY,
        c_r: 0.0,
        k_t: 0.0,
        c_t: 0.0,
        stages: vec![],
    };
    assert!((m.eq3_antiresonance() / TWO_PI - 31.1).abs() < 0.05);
}

/// A ratio at or below 1 cannot tune: the file layer rejects it (checked in config tests);
/// here the closed form says so too: Q(Q−1) ≤ 0 gives a non-positive or infinite M_D.
#[test]
fn target_above_bar_inertia_limit_is_rejected() {
    // With rigid bearings ω² (M_D Q(Q−1) + I_D*) = k_D + k_T*: a target with
    // ω² I_D* > k_D + k_T* needs a negative pendulum mass.
    let m = Mechanical {
        m_d: 2.0,
        i_d: 0.03,
        r_d: 0.96,
        e: 0.1,
        k_d: 6.3e6,
        c_d: 0.0,
        k_f: f64::INFINITY,
        c_f: 0.0,
        k_r: f64::INFINITY,
        c_r: 0.0,
        k_t: 0.0,
        c_t: 0.0,
        stages: vec![],
    };
    let limit_hz = (6.3e6_f64 / (0.03 / 0.01)).sqrt() / TWO_PI; // about 230 Hz
    let iso = Isolator::Mechanical(m);
    assert!(iso.pendulum_mass_for(0.9 * limit_hz).is_ok());
    let err = iso.pendulum_mass_for(1.1 * limit_hz).unwrap_err();
    assert!(matches!(err, aris::Error::NoTuning { .. }), "{err}");
}

/// Issue 7, item 9: Eq. (3) is evaluated as the paper prints it, with the isolator spring
/// k_D, not k_tot. By hand for rigid bearings, I_D = 0, k_T = 300 N m/rad, e = 0.06 m:
/// k_T* = 2 k_T / e² = 166 666.7 N/m, k_tot = k_D + k_T* (bearings rigid, Eq. 2's numerator);
/// Eq. (3): ω² = k_D / (M_D Q(Q−1)); the named variant: ω² = k_tot / (M_D Q(Q−1)).
#[test]
fn eq3_uses_the_isolator_spring_as_printed() {
    let m = Mechanical {
        m_d: 2.7,
        i_d: 0.0,
        r_d: 0.576,
        e: 0.06,
        k_d: 6.1336e6,
        c_d: 0.0,
        k_f: f64::INFINITY,
        c_f: 0.0,
        k_r: f64::INFINITY,
        c_r: 0.0,
        k_t: 300.0,
        c_t: 0.0,
        stages: vec![],
    };
    let q: f64 = 9.6;
    let kts = 2.0 * 300.0 / (0.06 * 0.06);
    let w3 = (6.1336e6 / (2.7 * q * (q - 1.0))).sqrt();
    let wv = ((6.1336e6 + kts) / (2.7 * q * (q - 1.0))).sqrt();
    assert!((m.eq3_antiresonance() / w3 - 1.0).abs() < 1e-12);
    assert!((m.eq3_ktot_antiresonance() / wv - 1.0).abs() < 1e-12);
    let w = TWO_PI * 25.0;
    assert!((m.eq3_pendulum_mass(w) / (6.1336e6 / (w * w * q * (q - 1.0))) - 1.0).abs() < 1e-12);
    let cf = aris::isolator::Isolator::Mechanical(m)
        .closed_form_tuning()
        .unwrap();
    assert_eq!(cf.simplified_equation, "Eq. (3)");
    assert!((cf.simplified_hz * TWO_PI / w3 - 1.0).abs() < 1e-12);
    assert!((cf.variant.unwrap().1 * TWO_PI / wv - 1.0).abs() < 1e-12);
}
