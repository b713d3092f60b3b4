//! The multi-axis nodal isolation system against hand-computed cases, the uniaxial rig, the
//! paper's claim that tuned isolation does not depend on the fuselage, and structural
//! identities (six rigid-body modes, reciprocity).
#![allow(clippy::needless_range_loop)]

mod common;
use aris::frf::frequency_response;
use aris::isolator::{Hydraulic, Isolator};
use aris::modes::modes;
use aris::nodal::{
    ElasticMode, Fuselage, Gearbox, Link, NodalSystem, PlacedIsolator, Point, RigidBody,
    FUSELAGE_OUTPUTS, HUB_INPUTS,
};
use aris::rig::{Rig, INPUT, TRANSMISSIBILITY};
use aris::system::{Output, Quantity};
use common::cases;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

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

fn hydraulic(m_d: f64, k_d: f64) -> Hydraulic {
    Hydraulic {
        m_d,
        a_p: 7.3e-3,
        a_s: 1e-3,
        k_d,
        c_d: 0.0,
        k_p: 0.0,
        k_s: 2e3,
        c_s: 0.0,
        k_z: 800.0,
        c_z: 0.0,
        k_v: 5e7,
        c_v: 0.0,
    }
}

/// Fig. 1 in spirit: four inclined legs and a longitudinal and a lateral isolator, all
/// hydraulic, tuned to `target_hz` by Eq. (5); the fuselage with `modes`.
fn hexapod(target_hz: f64, k_d: [f64; 6], modes: Vec<ElasticMode>) -> NodalSystem {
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
            let mut h = hydraulic(1.0, k);
            h.m_d = Isolator::Hydraulic(h.clone())
                .pendulum_mass_for(target_hz)
                .unwrap()
                .exact_kg;
            placed(n, Link::Isolator(Isolator::Hydraulic(h)), *a, *b)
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

/// A rigid body on springs to ground, by hand. Mass m, diagonal inertia (Ixx, Iyy, Izz) at
/// the origin; four vertical springs k at (±a, ±b, 0), two along x at (0, ±b, 0), two along y
/// at (±a, 0, 0). Translations: ω_z² = 4k/m, ω_x² = ω_y² = 2k/m. Rotations (moment arm of a
/// spring along n at r is r × n): roll 4kb²/Ixx (vertical springs at y = ±b), pitch 4ka²/Iyy,
/// yaw (2kb² + 2ka²)/Izz (x-springs at y = ±b, y-springs at x = ±a); all uncoupled.
#[test]
fn rigid_body_on_springs_by_hand() {
    let (m, ixx, iyy, izz, k, a, b) = (50.0, 3.0, 5.0, 6.0, 2.0e5, 0.4, 0.25);
    let strut = || Link::Strut { k, c: 0.0 };
    let mut isolators = Vec::new();
    for (i, (x, y)) in [(a, b), (a, -b), (-a, b), (-a, -b)].iter().enumerate() {
        isolators.push(placed(
            &format!("v{i}"),
            strut(),
            [*x, *y, 0.0],
            [*x, *y, -0.2],
        ));
    }
    isolators.push(placed("x1", strut(), [0.0, b, 0.0], [-0.2, b, 0.0]));
    isolators.push(placed("x2", strut(), [0.0, -b, 0.0], [-0.2, -b, 0.0]));
    isolators.push(placed("y1", strut(), [a, 0.0, 0.0], [a, -0.2, 0.0]));
    isolators.push(placed("y2", strut(), [-a, 0.0, 0.0], [-a, -0.2, 0.0]));
    let sys = NodalSystem {
        gearbox: Gearbox {
            body: body(m, [ixx, iyy, izz], [0.0; 3]),
            hub: Vector3::new(0.0, 0.0, 0.5),
        },
        fuselage: Fuselage {
            body: body(1.0, [1.0; 3], [0.0; 3]),
            fixed: true,
            points: vec![],
            modes: vec![],
        },
        isolators,
    };
    let md = modes(&sys.model().unwrap()).unwrap();
    let mut f: Vec<f64> = md.modes.iter().map(|m| m.frequency_hz).collect();
    let mut expect: Vec<f64> = [
        4.0 * k / m,
        2.0 * k / m,
        2.0 * k / m,
        4.0 * k * b * b / ixx,
        4.0 * k * a * a / iyy,
        (2.0 * k * b * b + 2.0 * k * a * a) / izz,
    ]
    .iter()
    .map(|w2| w2.sqrt() / TWO_PI)
    .collect();
    f.sort_by(f64::total_cmp);
    expect.sort_by(f64::total_cmp);
    assert_eq!(f.len(), 6);
    for (x, e) in f.iter().zip(&expect) {
        assert!((x / e - 1.0).abs() < 1e-10, "{f:?} vs {expect:?}");
    }
}

/// The uniaxial rig as a one-isolator system (isolator axis through both c.g.s, hub at the
/// gearbox c.g.): hub_fz → fuselage_fz is exactly the rig's M_F z̈_F / F_R, and the zeros agree.
#[test]
fn uniaxial_rig_is_a_special_case() {
    let h = hydraulic(1.27, 1.5508e6);
    let h = Hydraulic {
        c_d: 60.0,
        c_s: 3.0,
        c_v: 10.0,
        ..h
    };
    let iso = Isolator::Hydraulic(h);
    let rig = Rig::free_free(135.0, 300.0);
    let sys = NodalSystem {
        gearbox: Gearbox {
            body: body(135.0, [10.0, 11.0, 12.0], [0.0, 0.0, 1.0]),
            hub: Vector3::new(0.0, 0.0, 1.0),
        },
        fuselage: Fuselage {
            body: body(300.0, [40.0, 50.0, 60.0], [0.0, 0.0, 0.0]),
            fixed: false,
            points: vec![],
            modes: vec![],
        },
        isolators: vec![placed(
            "iso",
            Link::Isolator(iso.clone()),
            [0.0, 0.0, 0.8],
            [0.0, 0.0, 0.2],
        )],
    };
    let lm = sys.model().unwrap();
    let rm = rig.model(&iso).unwrap();
    let fs: Vec<f64> = (1..60).map(|i| i as f64 * 0.97).collect();
    let o = lm.output_index("fuselage_fz").unwrap();
    let i = lm.input_index("hub_fz").unwrap();
    let a = frequency_response(&lm, &[(o, i)], &fs).unwrap();
    let b = frequency_response(
        &rm,
        &[(
            rm.output_index(TRANSMISSIBILITY).unwrap(),
            rm.input_index(INPUT).unwrap(),
        )],
        &fs,
    )
    .unwrap();
    for (x, y) in a.channels[0].values.iter().zip(&b.channels[0].values) {
        assert!((x - y).norm() <= 1e-10 * y.norm(), "{x} vs {y}");
    }
    let za = aris::zeros::path_zeros(&lm, o, i).unwrap();
    let zb = aris::zeros::path_zeros(&rm, 0, 0).unwrap();
    let (fa, fb) = (
        za.lowest().unwrap().frequency_hz,
        zb.lowest().unwrap().frequency_hz,
    );
    assert!((fa / fb - 1.0).abs() < 1e-9, "{fa} vs {fb}");
}

/// Six rigid-body modes of the free-free hexapod; reciprocity of the hub receptance matrix
/// (hub load j → the displacement conjugate to hub load i equals i → j).
#[test]
fn free_free_system_rigid_modes_and_reciprocity() {
    let sys = hexapod(25.5, [1.5e6; 6], vec![]);
    let mut lm = sys.model().unwrap();
    let md = modes(&lm).unwrap();
    assert_eq!(md.rigid_body.len(), 6, "six rigid-body modes");
    // Each is a motion without strain: K z = 0 and every hinge constraint G z = 0.
    let asm = lm.assemble();
    for shape in &md.rigid_body {
        let z = nalgebra::DVector::from_column_slice(shape);
        assert!(
            (&asm.k * &z).norm() <= 1e-8 * asm.k.norm() * z.norm(),
            "K z ≠ 0"
        );
        assert!((&asm.g * &z).norm() <= 1e-10 * z.norm(), "G z ≠ 0");
    }
    for (n, name) in HUB_INPUTS.iter().enumerate() {
        let on = lm.inputs()[n].on.clone();
        lm.add_output(Output::of(
            format!("conj_{name}"),
            "",
            Quantity::Displacement,
            on,
        ))
        .unwrap();
    }
    let base = lm.outputs().len() - 6;
    let pairs: Vec<_> = (0..6)
        .flat_map(|i| (0..6).map(move |j| (base + i, j)))
        .collect();
    let frf = frequency_response(&lm, &pairs, &[7.0, 31.0]).unwrap();
    for f in 0..2 {
        for i in 0..6 {
            for j in 0..6 {
                let a = frf.channels[i * 6 + j].values[f];
                let b = frf.channels[j * 6 + i].values[f];
                assert!(
                    (a - b).norm() <= 1e-10 * (a.norm() + b.norm()).max(1e-30),
                    "{i},{j}: {a} vs {b}"
                );
            }
        }
    }
}

prop_compose! {
    fn elastic_modes()(n in 0usize..4, seed in prop::collection::vec(-1.0f64..1.0, 4 * 7 * 3),
                       freqs in prop::collection::vec(6.0f64..60.0, 4),
                       zetas in prop::collection::vec(0.0f64..0.05, 4)) -> Vec<ElasticMode> {
        let names = ["fl", "fr", "rl", "rr", "lon", "lat", "pilot"];
        (0..n).map(|j| ElasticMode {
            frequency_hz: freqs[j],
            damping_ratio: zetas[j],
            modal_mass: 1.0,
            shapes: names.iter().enumerate().map(|(p, name)| {
                let s = &seed[(j * 7 + p) * 3..(j * 7 + p) * 3 + 3];
                // Mass-normalised shapes of a ~3 t structure: a few centimetres per unit q.
                (name.to_string(), Vector3::new(s[0], s[1], s[2]) * 0.03, None)
            }).collect(),
        }).collect()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(48)))]

    /// The paper's claim (section 2): with ideal quasi-hinges and every isolator tuned to the
    /// same frequency, the fuselage response at that frequency vanishes for every hub load
    /// component — for a rigid fuselage and for any elastic one. Undamped isolators, so "to
    /// the limit set by damping" is zero: the residual is measured against the rigid mount.
    #[test]
    fn tuned_isolation_is_independent_of_the_fuselage(
        target in 15.0f64..40.0, k_d in prop::collection::vec(5e5f64..3e6, 6), modes in elastic_modes(),
    ) {
        let sys = hexapod(target, k_d.clone().try_into().unwrap(), modes);
        let lm = sys.model().unwrap();
        let rigid = sys.rigid_model().unwrap();
        let outs: Vec<usize> = FUSELAGE_OUTPUTS.iter().chain(["pilot.ax", "pilot.ay", "pilot.az"].iter())
            .map(|n| lm.output_index(n).unwrap()).collect();
        let pairs: Vec<_> = (0..6).flat_map(|j| outs.iter().map(move |&o| (o, j))).collect();
        let iso = frequency_response(&lm, &pairs, &[target]).unwrap();
        let rpairs: Vec<_> = (0..6).flat_map(|j| (0..6).map(move |o| (o, j))).collect();
        let rig = frequency_response(&rigid, &rpairs, &[target]).unwrap();
        // Scale: the largest rigid-mount fuselage load for each hub load component.
        for j in 0..6 {
            let scale = (0..6).map(|o| rig.channels[j * 6 + o].values[0].norm()).fold(0.0, f64::max);
            for (k, _) in outs.iter().enumerate().take(6) {
                let r = iso.channels[j * outs.len() + k].values[0].norm();
                prop_assert!(r <= 1e-8 * scale, "hub load {} → {}: {} vs rigid scale {}", HUB_INPUTS[j], FUSELAGE_OUTPUTS[k], r, scale);
            }
        }
        // Away from the tuning the fuselage does respond (the test is not vacuous).
        let off = frequency_response(&lm, &[(outs[2], 2)], &[target * 1.3]).unwrap();
        prop_assert!(off.channels[0].values[0].norm() > 1e-4);
    }
}

/// Finite hinge lateral stiffness degrades the isolation continuously from the ideal zero:
/// the residual fuselage response at the tuning frequency grows monotonically with the
/// stiffness and vanishes as it goes to zero (the paper: secondary springs in the suspension
/// impair the isolation).
#[test]
fn hinge_stiffness_degrades_isolation_continuously() {
    let target = 25.5;
    let residual = |k_lat: f64| {
        let mut sys = hexapod(target, [1.5e6; 6], vec![]);
        for i in &mut sys.isolators {
            i.hinge_lateral = k_lat;
        }
        let lm = sys.model().unwrap();
        let o = lm.output_index("fuselage_fz").unwrap();
        let i = lm.input_index("hub_fx").unwrap();
        frequency_response(
            &lm,
            &[(o, i), (lm.output_index("fuselage_fx").unwrap(), i)],
            &[target],
        )
        .unwrap()
    };
    let ks = [0.0, 1e1, 1e2, 1e3, 1e4, 1e5];
    let r: Vec<f64> = ks
        .iter()
        .map(|&k| {
            let f = residual(k);
            f.channels
                .iter()
                .map(|c| c.values[0].norm())
                .fold(0.0, f64::max)
        })
        .collect();
    assert!(r[0] < 1e-10, "ideal hinges: {}", r[0]);
    for w in r.windows(2) {
        assert!(w[1] > w[0], "monotone: {r:?}");
    }
    // Small stiffness, small residual: linear in k to first order (ratio ≈ 10 per decade).
    let ratio = r[2] / r[1];
    assert!((8.0..12.0).contains(&ratio), "{r:?}");
}
