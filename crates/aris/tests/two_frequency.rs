//! Two-frequency isolators (issue 10): spring–mass stages on the pendulum mass.
//!
//! - The one-stage closed form (`aris::stage`, the roots of P(x), x = ω²) against the assembled
//!   model's undamped transmission zeros on random designs of both isolators, 1e-9 relative
//!   (the same tolerance and argument as `tests/tuning.rs`: zeros by orthogonal deflation and
//!   a Newton polish are good to ~1e-12 here; a wrong formula shows at 1e-3 or above).
//! - Two-target tuning put back into the model: its zeros sit on both targets (1e-9).
//! - The pendulum mass for one target with a stage present, through the model's zero.
//! - The example `examples/two-frequency-hydraulic.toml`: isolation ≥ 99 % at 4Ω and 8Ω.
//! - The five-axis system with two-stage isolators isolates both harmonics for random elastic
//!   fuselages (the paper's independence claim, as in `tests/nodal.rs`).
//! - Bad input: f₂ ≤ f₁, μ above μ_max, unreachable targets, stage keys out of range.
#![allow(clippy::needless_range_loop)]

mod common;
use aris::config::{Kind, Model};
use aris::frf::frequency_response;
use aris::isolator::{Hydraulic, Isolator, Mechanical, Stage};
use aris::nodal::{
    ElasticMode, Fuselage, Gearbox, Link, NodalSystem, PlacedIsolator, Point, RigidBody,
    FUSELAGE_OUTPUTS, HUB_INPUTS,
};
use aris::rig::{Rig, INPUT, TRANSMISSIBILITY};
use aris::stage::{
    one_stage_antiresonances_hz, two_frequency_tuning, StageBranch, TuningRequirement,
    TwoFrequencyOptions,
};
use aris::zeros::path_zeros;
use aris::Error;
use common::cases;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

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

/// Every undamped antiresonance (Hz, ascending) of the rig's transmissibility path.
fn model_zeros_hz(rig: &Rig, iso: &Isolator) -> Vec<f64> {
    let m = rig.model(iso).unwrap().without_damping();
    let z = path_zeros(
        &m,
        m.output_index(TRANSMISSIBILITY).unwrap(),
        m.input_index(INPUT).unwrap(),
    )
    .unwrap();
    let mut v: Vec<f64> = z
        .antiresonances
        .iter()
        .map(|z| z.s.norm() / TWO_PI)
        .collect();
    v.sort_by(f64::total_cmp);
    v
}

fn with_stages(iso: &Isolator, stages: Vec<Stage>) -> Isolator {
    let mut iso = iso.clone();
    match &mut iso {
        Isolator::Mechanical(m) => m.stages = stages,
        Isolator::Hydraulic(h) => h.stages = stages,
    }
    iso
}

/// The bare isolator's antiresonance by its exact equation, Hz.
fn bare_hz(iso: &Isolator) -> f64 {
    iso.closed_form_tuning().unwrap().exact_hz[0]
}

prop_compose! {
    fn mechanical(rigid: bool)(
        m_d in 0.5f64..5.0, q in 2.0f64..12.0, e in 0.02f64..0.2,
        k_d in 1e5f64..1e7, lkf in 7.0f64..9.0, lkr in 7.0f64..9.0,
        k_t in 0.0f64..2e3, i_d in 0.0f64..0.05,
    ) -> Isolator {
        Isolator::Mechanical(Mechanical {
            m_d, i_d, r_d: q * e, e, k_d, c_d: 0.0,
            k_f: if rigid { f64::INFINITY } else { 10f64.powf(lkf) }, c_f: 0.0,
            k_r: if rigid { f64::INFINITY } else { 10f64.powf(lkr) }, c_r: 0.0,
            k_t, c_t: 0.0, stages: vec![],
        })
    }
}

prop_compose! {
    fn hydraulic(rigid: bool)(
        m_d in 0.3f64..5.0, q in 2.0f64..12.0, a_s in 2e-4f64..2e-3,
        k_d in 1e5f64..3e6, k_p in 0.0f64..5e5, k_s in 0.0f64..2e4,
        k_z in 0.0f64..5e4, lkv in 7.0f64..10.0,
    ) -> Isolator {
        Isolator::Hydraulic(Hydraulic {
            m_d, a_p: q * a_s, a_s, k_d, c_d: 0.0, k_p, k_s, c_s: 0.0, k_z, c_z: 0.0,
            k_v: if rigid { f64::INFINITY } else { 10f64.powf(lkv) }, c_v: 0.0, stages: vec![],
        })
    }
}

prop_compose! {
    fn any_rig()(m_r in 50.0f64..500.0, m_f in 100.0f64..2000.0,
                 k_air in 0.0f64..1e4, k_leaf in 0.0f64..1e4) -> Rig {
        rig(m_r, m_f, k_air, k_leaf)
    }
}

prop_compose! {
    /// A stage of mass ratio μ ∈ [0.02, 1] whose own frequency is 0.3–3 times the bare
    /// isolator's antiresonance, with some damping (removed before the zeros are compared).
    fn staged(iso: Isolator)(mu in 0.02f64..1.0, ratio in 0.3f64..3.0, c in 0.0f64..5.0) -> Isolator {
        let w = TWO_PI * bare_hz(&iso) * ratio;
        let m = mu * iso.pendulum_mass();
        with_stages(&iso, vec![Stage { m, k: m * w * w, c }])
    }
}

fn staged_mechanical(rigid: bool) -> impl Strategy<Value = Isolator> {
    mechanical(rigid).prop_flat_map(staged)
}

fn staged_hydraulic(rigid: bool) -> impl Strategy<Value = Isolator> {
    hydraulic(rigid).prop_flat_map(staged)
}

fn assert_same(closed: &[f64], model: &[f64]) -> Result<(), TestCaseError> {
    prop_assert_eq!(
        closed.len(),
        model.len(),
        "closed form {:?} vs model {:?}",
        closed,
        model
    );
    for (c, z) in closed.iter().zip(model) {
        prop_assert!(rel(*c, *z) < 1e-9, "closed form {} vs model {} Hz", c, z);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(64)))]

    /// Hydraulic, compressible and incompressible fluid: P is a quadratic in ω², two
    /// antiresonances, equal to the model's (64 + 64 designs).
    #[test]
    fn one_stage_hydraulic_closed_form_equals_model(
        a in staged_hydraulic(false), b in staged_hydraulic(true), r in any_rig(),
    ) {
        for iso in [a, b] {
            let closed = one_stage_antiresonances_hz(&iso).unwrap();
            prop_assert_eq!(closed.len(), 2);
            assert_same(&closed, &model_zeros_hz(&r, &iso))?;
        }
    }

    /// Mechanical with bar inertia and flexible bearings (a cubic: three antiresonances) and
    /// with rigid bearings (a quadratic), equal to the model's (64 + 64 designs).
    #[test]
    fn one_stage_mechanical_closed_form_equals_model(
        a in staged_mechanical(false), b in staged_mechanical(true), r in any_rig(),
    ) {
        for iso in [a, b] {
            let closed = one_stage_antiresonances_hz(&iso).unwrap();
            assert_same(&closed, &model_zeros_hz(&r, &iso))?;
        }
    }

    /// Two random targets: the designed isolator, assembled, has zeros on both (1e-9), for
    /// both isolators and both branches, μ anywhere in (0, μ_max).
    #[test]
    fn two_target_tuning_reproduces_targets(
        h in hydraulic(false), m in mechanical(false), f1 in 10.0f64..40.0,
        ratio in 1.3f64..3.0, frac in 0.05f64..0.95, upper in any::<bool>(),
    ) {
        let r = rig(135.0, 300.0, 0.0, 0.0);
        let f2 = f1 * ratio;
        let branch = if upper { StageBranch::Upper } else { StageBranch::Lower };
        // Bar inertia lowered so that both targets are reachable (M_req > 0 at f₂).
        let m = match m {
            Isolator::Mechanical(mut mm) => { mm.i_d *= 0.01; Isolator::Mechanical(mm) }
            other => other,
        };
        for iso in [h, m] {
            let probe = two_frequency_tuning(&iso, f1, f2, &TwoFrequencyOptions::default()).unwrap();
            let mu = probe.max_stage_mass_ratio.map_or(0.5, |mx| frac * mx);
            let opts = TwoFrequencyOptions { stage_mass_ratio: Some(mu), branch };
            let d = two_frequency_tuning(&iso, f1, f2, &opts).unwrap();
            prop_assert!(d.m_d > 0.0 && d.stage.m > 0.0 && d.stage.k > 0.0);
            prop_assert!(rel(d.stage.m / d.m_d, mu) < 1e-12);
            let zs = model_zeros_hz(&r, &d.isolator);
            for f in [f1, f2] {
                let best = zs.iter().map(|z| rel(*z, f)).fold(f64::INFINITY, f64::min);
                prop_assert!(best < 1e-9, "target {} Hz, model zeros {:?}", f, zs);
            }
            // The stage's own frequency lies between the targets.
            let fs = d.stage.frequency_hz();
            prop_assert!(f1 < fs && fs < f2, "stage {} Hz", fs);
        }
    }

    /// With a stage present, the pendulum mass for one target (the equation's mass less the
    /// stage's dynamic mass) puts a model zero on the target.
    #[test]
    fn pendulum_mass_with_a_stage_round_trip(h in staged_hydraulic(false), target in 15.0f64..40.0) {
        let model = rig_file_model(&h);
        let t = aris::tuning::tune(&model, Some(target));
        let Ok(t) = t else { return Ok(()) }; // no positive M_D for this stage and target
        let mut iso = h.clone();
        if let Isolator::Hydraulic(hh) = &mut iso { hh.m_d = t[0].pendulum_mass.unwrap().exact_kg; }
        let zs = model_zeros_hz(&rig(135.0, 300.0, 0.0, 0.0), &iso);
        let best = zs.iter().map(|z| rel(*z, target)).fold(f64::INFINITY, f64::min);
        prop_assert!(best < 1e-9, "target {} Hz, zeros {:?}", target, zs);
    }
}

/// A rig file for a hydraulic isolator with one stage (through the parser, so the config
/// path is what is tested).
fn rig_file_model(iso: &Isolator) -> Model {
    let Isolator::Hydraulic(h) = iso else {
        unreachable!()
    };
    let s = h.stages[0];
    let toml = format!(
        "[rig]\nm_r = 135.0\nm_f = 300.0\n[isolator]\ntype = \"hydraulic\"\nm_d = {}\na_p = {}\na_s = {}\nk_d = {}\nk_p = {}\nk_s = {}\nk_z = {}\nk_v = {}\n[[isolator.stage]]\nm = {}\nk = {}\nc = {}\n",
        h.m_d, h.a_p, h.a_s, h.k_d, h.k_p, h.k_s, h.k_z, h.k_v, s.m, s.k, s.c
    );
    let m = Model::from_toml(&toml).unwrap();
    let Kind::Rig(r) = &m.kind else {
        unreachable!()
    };
    assert_eq!(r.isolator.clone(), with_stages(iso, vec![s]));
    m
}

/// The requirement's mass is the paper's Eq. (2)/(5) pendulum mass.
#[test]
fn requirement_is_the_papers_equation() {
    let h = Hydraulic {
        m_d: 1.27,
        a_p: 7.3e-3,
        a_s: 1e-3,
        k_d: 1.5508e6,
        c_d: 0.0,
        k_p: 0.0,
        k_s: 2e3,
        c_s: 0.0,
        k_z: 800.0,
        c_z: 0.0,
        k_v: 5e7,
        c_v: 0.0,
        stages: vec![],
    };
    let m = Mechanical {
        m_d: 2.0,
        i_d: 0.03,
        r_d: 0.96,
        e: 0.1,
        k_d: 6e6,
        c_d: 0.0,
        k_f: 5e8,
        c_f: 0.0,
        k_r: 3e8,
        c_r: 0.0,
        k_t: 100.0,
        c_t: 0.0,
        stages: vec![],
    };
    for w in [50.0, 150.0, 400.0] {
        let x = w * w;
        let rh = TuningRequirement::of(&Isolator::Hydraulic(h.clone())).mass_at(x);
        assert!(rel(rh, h.eq5_pendulum_mass(w)) < 1e-14);
        let rm = TuningRequirement::of(&Isolator::Mechanical(m.clone())).mass_at(x);
        assert!(rel(rm, m.eq2_pendulum_mass(w)) < 1e-14);
    }
    // A stage of vanishing mass leaves the bare antiresonance (the second root runs off to
    // the stage's frequency and beyond).
    let tiny = with_stages(
        &Isolator::Hydraulic(h.clone()),
        vec![Stage {
            m: 1e-9,
            k: 1e-9 * (TWO_PI * 80.0f64).powi(2),
            c: 0.0,
        }],
    );
    let roots = one_stage_antiresonances_hz(&tiny).unwrap();
    assert!(
        rel(roots[0], h.eq5_antiresonance() / TWO_PI) < 1e-6,
        "{roots:?}"
    );
}

#[test]
fn bad_two_target_requests_are_errors_that_say_why() {
    let h = Isolator::Hydraulic(Hydraulic {
        m_d: 1.27,
        a_p: 7.3e-3,
        a_s: 1e-3,
        k_d: 1.5508e6,
        c_d: 0.0,
        k_p: 0.0,
        k_s: 2e3,
        c_s: 0.0,
        k_z: 800.0,
        c_z: 0.0,
        k_v: 5e7,
        c_v: 0.0,
        stages: vec![],
    });
    let d = TwoFrequencyOptions::default();
    for (f1, f2) in [(30.0, 30.0), (40.0, 30.0), (-1.0, 30.0), (20.0, f64::NAN)] {
        let e = two_frequency_tuning(&h, f1, f2, &d).unwrap_err();
        assert!(matches!(e, Error::InvalidArgument { .. }), "{e}");
    }
    // Targets an octave apart: μ_max = 9/16 for the hydraulic isolator (ρ = x₂/x₁ = 4).
    let ok = two_frequency_tuning(&h, 25.0, 50.0, &d).unwrap();
    assert!(rel(ok.max_stage_mass_ratio.unwrap(), 9.0 / 16.0) < 1e-12);
    assert!(rel(ok.stage_mass_ratio, 9.0 / 32.0) < 1e-12);
    let too_heavy = TwoFrequencyOptions {
        stage_mass_ratio: Some(0.6),
        ..d
    };
    let e = two_frequency_tuning(&h, 25.0, 50.0, &too_heavy)
        .unwrap_err()
        .to_string();
    assert!(e.contains("μ_max = 0.5625"), "{e}");
    let zero = TwoFrequencyOptions {
        stage_mass_ratio: Some(0.0),
        ..d
    };
    assert!(matches!(
        two_frequency_tuning(&h, 25.0, 50.0, &zero),
        Err(Error::InvalidArgument { .. })
    ));
    // A mechanical bar whose inertia alone tunes it below f₂: no positive mass can.
    let m = Isolator::Mechanical(Mechanical {
        m_d: 2.0,
        i_d: 0.5,
        r_d: 0.96,
        e: 0.1,
        k_d: 6e6,
        c_d: 0.0,
        k_f: f64::INFINITY,
        c_f: 0.0,
        k_r: f64::INFINITY,
        c_r: 0.0,
        k_t: 0.0,
        c_t: 0.0,
        stages: vec![],
    });
    let e = two_frequency_tuning(&m, 20.0, 80.0, &d).unwrap_err();
    assert!(
        matches!(&e, Error::NoTuning { reason } if reason.contains("bar inertia")),
        "{e}"
    );
}

fn example(name: &str) -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/");
    std::fs::read_to_string(format!("{path}{name}")).unwrap()
}

/// The example is tuned to 4Ω and 8Ω of a four-bladed rotor at 383 rpm; with ζ_tot = 0.2 %
/// the isolation at both harmonics is at least 99 % (the paper's figure for one harmonic).
#[test]
fn example_isolates_both_harmonics() {
    let model = Model::from_toml(&example("two-frequency-hydraulic.toml")).unwrap();
    let Kind::Rig(r) = &model.kind else {
        panic!("a rig file")
    };
    let omega_hz = 383.0 / 60.0;
    let (f1, f2) = (4.0 * omega_hz, 8.0 * omega_hz);
    let t = aris::tuning::tune(&model, None).unwrap();
    let zs = t[0].model_undamped_all_hz();
    for f in [f1, f2] {
        let best = zs.iter().map(|z| rel(*z, f)).fold(f64::INFINITY, f64::min);
        // The file holds the tuning's values to 6 significant digits.
        assert!(best < 1e-5, "{f} Hz vs zeros {zs:?}");
    }
    let iso = aris::isolation::isolation(&r.rig, &model.linear, &[f1, f2]).unwrap();
    for i in &iso {
        assert!(
            i.isolation_efficiency >= 0.99,
            "{} Hz: {:.4}",
            i.frequency_hz,
            i.isolation_efficiency
        );
    }
    // The file's values are the tuning function's (the comment says how they were obtained).
    let mut bare = r.isolator.clone();
    if let Isolator::Hydraulic(h) = &mut bare {
        h.stages.clear();
    }
    let d = two_frequency_tuning(&bare, f1, f2, &TwoFrequencyOptions::default()).unwrap();
    let Isolator::Hydraulic(h) = &r.isolator else {
        panic!()
    };
    assert!(rel(h.m_d, d.m_d) < 1e-5, "{} vs {}", h.m_d, d.m_d);
    assert!(rel(h.stages[0].m, d.stage.m) < 1e-5);
    assert!(rel(h.stages[0].k, d.stage.k) < 1e-5);
}

#[test]
fn stage_keys_are_validated_with_their_spans() {
    let base = "[rig]\nm_r = 135.0\nm_f = 300.0\n[isolator]\ntype = \"hydraulic\"\nm_d = 1.0\na_p = 7.3e-3\na_s = 1e-3\nk_d = 1.5e6\nk_v = \"inf\"\n";
    let cases = [
        (
            "[[isolator.stage]]\nm = 0.0\nk = 1e4\n",
            "isolator.stage.1.m",
        ),
        (
            "[[isolator.stage]]\nm = 0.2\nk = -1e4\n",
            "isolator.stage.1.k",
        ),
        (
            "[[isolator.stage]]\nm = 0.2\nk = 1e4\n[[isolator.stage]]\nm = 0.2\nk = 1e4\nc = -1\n",
            "isolator.stage.2.c",
        ),
        ("[[isolator.stage]]\nm = 0.2\n", "isolator.stage.1.k"),
    ];
    for (stage, key) in cases {
        let src = format!("{base}{stage}");
        let e = Model::from_toml(&src).unwrap_err();
        let (k, span) = match &e {
            Error::InvalidParameter { key, span, .. } => (key.clone(), span.clone()),
            Error::MissingParameter { key, span, .. } => (key.clone(), span.clone()),
            other => panic!("{other}"),
        };
        assert_eq!(k, key, "{e}");
        let span = span.expect("a span");
        assert!(
            span.start >= base.len(),
            "span {span:?} inside the stage tables"
        );
    }
    let e = Model::from_toml(&format!(
        "{base}[[isolator.stage]]\nm = 0.2\nk = 1e4\nq = 1\n"
    ))
    .unwrap_err();
    assert!(matches!(e, Error::Parse { .. }), "{e}");
    assert!(e.to_string().contains("unknown field `q`"), "{e}");
    // `stages = [...]` is the same thing.
    let a = Model::from_toml(&format!("{base}[[isolator.stage]]\nm = 0.2\nk = 1e4\n")).unwrap();
    let b = Model::from_toml(&base.replace(
        "k_v = \"inf\"\n",
        "k_v = \"inf\"\nstages = [{ m = 0.2, k = 1e4 }]\n",
    ))
    .unwrap();
    assert_eq!(a, b);
    assert!(a.linear.index_of("z_s1").is_some());
}

// ---- the five-axis system -------------------------------------------------------------------

fn body(mass: f64, i: [f64; 3], cg: [f64; 3]) -> RigidBody {
    RigidBody {
        mass,
        inertia: Matrix3::from_diagonal(&Vector3::from(i)),
        cg: Vector3::from(cg),
    }
}

fn placed(name: &str, link: Link, a: [f64; 3], b: [f64; 3]) -> PlacedIsolator {
    let (a, b) = (Vector3::from(a), Vector3::from(b));
    PlacedIsolator {
        name: name.into(),
        link,
        gearbox_point: a,
        fuselage_point: b,
        fuselage_point_name: name.into(),
        axis: (a - b).normalize(),
        hinge_lateral: 0.0,
        hinge_bending: 0.0,
    }
}

/// `tests/nodal.rs`'s Fig.-1 hexapod, every isolator hydraulic with one stage, tuned to both
/// targets by [`two_frequency_tuning`].
fn hexapod(f1: f64, f2: f64, k_d: [f64; 6], modes: Vec<ElasticMode>) -> NodalSystem {
    let geometry = [
        ("fl", [0.4, 0.3, 0.6], [0.5, 0.4, 0.3]),
        ("fr", [0.4, -0.3, 0.6], [0.55, -0.4, 0.3]),
        ("rl", [-0.4, 0.3, 0.6], [-0.5, 0.45, 0.3]),
        ("rr", [-0.4, -0.3, 0.6], [-0.45, -0.4, 0.3]),
        ("lon", [0.4, 0.0, 0.7], [0.8, 0.05, 0.7]),
        ("lat", [0.0, 0.3, 0.7], [0.05, 0.7, 0.7]),
    ];
    let isolators = geometry
        .iter()
        .zip(k_d)
        .map(|((n, a, b), k)| {
            let h = Isolator::Hydraulic(Hydraulic {
                m_d: 1.0,
                a_p: 7.3e-3,
                a_s: 1e-3,
                k_d: k,
                c_d: 0.0,
                k_p: 0.0,
                k_s: 2e3,
                c_s: 0.0,
                k_z: 800.0,
                c_z: 0.0,
                k_v: 5e7,
                c_v: 0.0,
                stages: vec![],
            });
            let d = two_frequency_tuning(&h, f1, f2, &TwoFrequencyOptions::default()).unwrap();
            placed(n, Link::Isolator(d.isolator), *a, *b)
        })
        .collect();
    NodalSystem {
        gearbox: Gearbox {
            body: body(450.0, [110.0, 120.0, 60.0], [0.0, 0.0, 1.0]),
            hub: Vector3::new(0.05, 0.0, 1.8),
        },
        fuselage: Fuselage {
            body: body(2800.0, [1500.0, 6000.0, 5500.0], [0.2, 0.0, -0.3]),
            fixed: false,
            points: vec![Point {
                name: "pilot".into(),
                position: Vector3::new(2.5, 0.4, -0.8),
            }],
            modes,
        },
        isolators,
    }
}

prop_compose! {
    fn elastic_modes()(n in 0usize..4, seed in prop::collection::vec(-1.0f64..1.0, 4 * 7 * 3),
                       freqs in prop::collection::vec(6.0f64..90.0, 4),
                       zetas in prop::collection::vec(0.0f64..0.05, 4)) -> Vec<ElasticMode> {
        let names = ["fl", "fr", "rl", "rr", "lon", "lat", "pilot"];
        (0..n).map(|j| ElasticMode {
            frequency_hz: freqs[j],
            damping_ratio: zetas[j],
            modal_mass: 1.0,
            shapes: names.iter().enumerate().map(|(p, name)| {
                let s = &seed[(j * 7 + p) * 3..(j * 7 + p) * 3 + 3];
                (name.to_string(), Vector3::new(s[0], s[1], s[2]) * 0.03, None)
            }).collect(),
        }).collect()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(24)))]

    /// Every isolator with a stage tuned to f₁ and f₂: at both, the fuselage loads vanish for
    /// every hub load component, for a rigid and any elastic fuselage (undamped isolators:
    /// residual ≤ 1e-8 of the rigid mount's largest load, as in `tests/nodal.rs`).
    #[test]
    fn two_stage_isolation_is_independent_of_the_fuselage(
        f1 in 15.0f64..30.0, ratio in 1.5f64..2.5,
        k_d in prop::collection::vec(5e5f64..3e6, 6), modes in elastic_modes(),
    ) {
        let f2 = f1 * ratio;
        let sys = hexapod(f1, f2, k_d.clone().try_into().unwrap(), modes);
        let lm = sys.model().unwrap();
        let rigid = sys.rigid_model().unwrap();
        let outs: Vec<usize> = FUSELAGE_OUTPUTS.iter().chain(["pilot.ax", "pilot.ay", "pilot.az"].iter())
            .map(|n| lm.output_index(n).unwrap()).collect();
        let pairs: Vec<_> = (0..6).flat_map(|j| outs.iter().map(move |&o| (o, j))).collect();
        let iso = frequency_response(&lm, &pairs, &[f1, f2]).unwrap();
        let rpairs: Vec<_> = (0..6).flat_map(|j| (0..6).map(move |o| (o, j))).collect();
        let rig = frequency_response(&rigid, &rpairs, &[f1, f2]).unwrap();
        for fi in 0..2 {
            for j in 0..6 {
                let scale = (0..6).map(|o| rig.channels[j * 6 + o].values[fi].norm()).fold(0.0, f64::max);
                for k in 0..6 {
                    let r = iso.channels[j * outs.len() + k].values[fi].norm();
                    prop_assert!(r <= 1e-8 * scale, "f{} hub load {} → {}: {} vs rigid scale {}", fi + 1, HUB_INPUTS[j], FUSELAGE_OUTPUTS[k], r, scale);
                }
            }
        }
        // Between the targets the fuselage does respond (the test is not vacuous).
        let off = frequency_response(&lm, &[(outs[2], 2)], &[f1 * 1.2]).unwrap();
        prop_assert!(off.channels[0].values[0].norm() > 1e-4);
    }
}

/// A system file takes `stages = [...]` (or `[[isolator.stage]]`) under a named isolator: the
/// tuning lists both antiresonances by model and closed form, and the stage's values are
/// parameters by their path.
#[test]
fn system_file_stages() {
    let src = example("five-axis-system.toml").replacen(
        "name = \"front_left\"\n",
        "name = \"front_left\"\nstages = [{ m = 0.3, k = 2.0e4, c = 0.1 }]\n",
        1,
    );
    let model = Model::from_toml(&src).unwrap();
    let t = aris::tuning::tune(&model, None).unwrap();
    let fl = t.iter().find(|t| t.name == "front_left").unwrap();
    let closed = fl.stage_closed_form_hz.clone().unwrap();
    assert_eq!(closed.len(), 2);
    let zs = fl.model_undamped_all_hz();
    assert_eq!(zs.len(), 2, "{zs:?}");
    for (c, z) in closed.iter().zip(&zs) {
        assert!(rel(*c, *z) < 1e-9, "{closed:?} vs {zs:?}");
    }
    let other = t.iter().find(|t| t.name == "front_right").unwrap();
    assert!(other.stage_closed_form_hz.is_none());
    let space = aris::params::ParameterSpace::from_toml(&src).unwrap();
    let k = space.index("isolator.front_left.stage.1.k").unwrap();
    assert_eq!(space.parameters()[k].value, 2.0e4);
    // The same with the array-of-tables form.
    let src2 = example("five-axis-system.toml");
    let at = src2.find("[[isolator]]\nname = \"front_right\"").unwrap();
    let src2 = format!(
        "{}[[isolator.stage]]\nm = 0.3\nk = 2.0e4\nc = 0.1\n\n{}",
        &src2[..at],
        &src2[at..]
    );
    let model2 = Model::from_toml(&src2).unwrap();
    assert_eq!(model2.linear, model.linear);
    // A strut has no pendulum mass to carry a stage.
    let strut = "[gearbox]\nmass = 450.0\ninertia = [110.0, 120.0, 60.0]\ncg = [0.0, 0.0, 1.0]\nhub = [0.0, 0.0, 1.8]\n[fuselage]\nfixed = true\n[[isolator]]\nname = \"s\"\ntype = \"strut\"\nk = 1e6\ngearbox_point = [0.0, 0.0, 0.6]\nfuselage_point = [0.0, 0.0, 0.3]\naxis = [0.0, 0.0, 1.0]\nstages = [{ m = 0.3, k = 2.0e4 }]\n";
    let e = Model::from_toml(strut).unwrap_err();
    assert!(e.to_string().contains("strut has no pendulum mass"), "{e}");
}
