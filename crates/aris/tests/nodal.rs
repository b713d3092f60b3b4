//! The multi-axis nodal isolation system against hand-computed cases, the uniaxial rig, the
//! paper's claim that tuned isolation does not depend on the fuselage, and structural
//! identities (six rigid-body modes, reciprocity, the grounding check K r = C r = G r = 0 for
//! the free-free assembly's rigid-body motions, with stiff quasi-hinges too).
#![allow(clippy::needless_range_loop)]

mod common;
use aris::config::{Kind, Model};
use aris::frf::frequency_response;
use aris::isolator::{Hydraulic, Isolator, Mechanical};
use aris::modes::modes;
use aris::nodal::{
    ElasticMode, Fuselage, Gearbox, Link, NodalSystem, PlacedIsolator, Point, RigidBody,
    FUSELAGE_OUTPUTS, HUB_INPUTS,
};
use aris::rig::{Rig, INPUT, TRANSMISSIBILITY};
use aris::system::{Element, ElementKind, LinearModel, Output, Quantity};
use aris::Error;
use common::cases;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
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
        stages: vec![],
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

// ---------------------------------------------------------------------------------------------
// Grounding: a free-free system keeps exactly six rigid-body modes whatever its quasi-hinges'
// stiffness (issue 7, item 2).

/// The rigid-body motion `k` of the two bodies built here by hand, independently of the
/// library: unit translations along x, y, z, then unit rotations about x, y, z through the
/// gearbox c.g.; a point p moves as u + θ × (p − o). Returns (gearbox (u, θ), fuselage (u, θ)).
fn rigid_motion(sys: &NodalSystem, k: usize) -> [(Vector3<f64>, Vector3<f64>); 2] {
    let o = sys.gearbox.body.cg;
    let e = |i: usize| Vector3::ith(i, 1.0);
    let at = |c: Vector3<f64>| {
        if k < 3 {
            (e(k), Vector3::zeros())
        } else {
            (e(k - 3).cross(&(c - o)), e(k - 3))
        }
    };
    [at(sys.gearbox.body.cg), at(sys.fuselage.body.cg)]
}

/// Checks, for each of the six rigid-body motions r of the free-free assembly, that its body
/// coordinates are the hand-built rigid motion, that its modal coordinates are zero, and that
/// K r = 0, C r = 0, G r = 0 on the assembled matrices (tolerances: `1e-10` relative to
/// ‖K‖‖r‖, ‖C‖‖r‖ and ‖r‖ — rounding in these O(1) motions is ~1e-14, an offset lateral
/// spring of 1e4 N/m beside k_v Q_A² ≈ 3e9 N/m strains at ~1e-7). Returns the motions.
fn assert_strain_free(sys: &NodalSystem, lm: &LinearModel) -> Result<DMatrix<f64>, String> {
    let g = sys.grounding_check(lm).map_err(|e| e.to_string())?;
    let r = g.motions;
    if r.ncols() != 6 {
        return Err(format!("{} rigid-body motions", r.ncols()));
    }
    let asm = lm.assemble();
    for k in 0..6 {
        let z: DVector<f64> = r.column(k).into_owned();
        for (b, (u, th)) in ["gearbox", "fuselage"].iter().zip(rigid_motion(sys, k)) {
            for (i, axis) in ["x", "y", "z"].iter().enumerate() {
                let ui = lm.index_of(&format!("{b}.u{axis}")).unwrap();
                let ri = lm.index_of(&format!("{b}.r{axis}")).unwrap();
                if (z[ui] - u[i]).abs() > 1e-14 || (z[ri] - th[i]).abs() > 1e-14 {
                    return Err(format!("motion {k}: {b}.{axis} is not the rigid motion"));
                }
            }
        }
        for j in 0..sys.fuselage.modes.len() {
            let qj = lm.index_of(&format!("fuselage.q{}", j + 1)).unwrap();
            if z[qj] != 0.0 {
                return Err(format!(
                    "motion {k}: modal coordinate q{} = {}",
                    j + 1,
                    z[qj]
                ));
            }
        }
        let kr = (&asm.k * &z).norm() / (asm.k.norm() * z.norm());
        let cr = if asm.c.norm() > 0.0 {
            (&asm.c * &z).norm() / (asm.c.norm() * z.norm())
        } else {
            0.0
        };
        let gr = (&asm.g * &z).norm() / z.norm();
        if kr > 1e-10 || cr > 1e-10 || gr > 1e-10 {
            return Err(format!(
                "motion {k}: ‖Kr‖ {kr:.2e}, ‖Cr‖ {cr:.2e}, ‖Gr‖ {gr:.2e}"
            ));
        }
    }
    Ok(r)
}

/// The number of eigenvalues of the constraint-reduced stiffness NᵀKN below `1e-10·λ_max`
/// (the threshold `modes` uses), and the smallest one above it relative to λ_max.
fn reduced_null_space(lm: &LinearModel) -> (usize, f64) {
    let red = lm.reduce().unwrap();
    let ev = red.k.clone().symmetric_eigen().eigenvalues;
    let max = ev.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let zero = ev.iter().filter(|v| v.abs() <= 1e-10 * max).count();
    let gap = ev
        .iter()
        .filter(|v| v.abs() > 1e-10 * max)
        .fold(f64::INFINITY, |m, v| m.min(v.abs() / max));
    (zero, gap)
}

fn example(name: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name);
    std::fs::read_to_string(path).unwrap()
}

/// The case: `hinge_lateral_stiffness = 1e4` and `hinge_bending_stiffness = 1e3` on
/// every isolator of both five-axis examples. Checked against the physics of a free-free
/// body pair: exactly six rigid-body modes (before the fix, three or four, with pitch and
/// roll modes near 0.1 Hz), K r = 0 for each rigid motion directly, and no vibration mode
/// below 1 Hz (the softest physical one is the gearbox on its isolators, several Hz). The
/// elastic example's mode shapes are given rotations (the bending stiffness needs them).
#[test]
fn five_axis_examples_with_stiff_hinges_keep_six_rigid_modes() {
    for name in ["five-axis-system.toml", "five-axis-system-elastic.toml"] {
        let mut text = String::new();
        let mut in_shape = false;
        for line in example(name).lines() {
            if line.starts_with('[') {
                in_shape = line == "[fuselage.mode.shape]";
            }
            if in_shape && line.ends_with(']') && line.contains(" = [") {
                // Rotations (rad per unit modal coordinate) of the elastic structure.
                text.push_str(&line.replace(']', ", 0.002, -0.001, 0.0005]"));
            } else {
                text.push_str(line);
            }
            text.push('\n');
            if line == "[[isolator]]" {
                text.push_str("hinge_lateral_stiffness = 1e4\nhinge_bending_stiffness = 1e3\n");
            }
        }
        assert_eq!(text.matches("hinge_lateral_stiffness = 1e4").count(), 6);
        let model = Model::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let Kind::System(sys) = &model.kind else {
            panic!("{name}: not a system")
        };
        assert!(sys
            .isolators
            .iter()
            .all(|i| i.hinge_lateral == 1e4 && i.hinge_bending == 1e3));
        if name.contains("elastic") {
            assert!(sys.fuselage.modes[0].shapes.iter().all(|s| s.2.is_some()));
        }
        let lm = &model.linear;
        let md = modes(lm).unwrap();
        let f: Vec<f64> = md.modes.iter().map(|m| m.frequency_hz).collect();
        assert_eq!(
            md.rigid_body.len(),
            6,
            "{name}: rigid-body modes; modes at {f:?}"
        );
        assert!(
            f.iter().all(|&x| x > 1.0),
            "{name}: a mode below 1 Hz: {f:?}"
        );
        assert_strain_free(sys, lm).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (zero, gap) = reduced_null_space(lm);
        assert_eq!(zero, 6, "{name}");
        assert!(
            gap > 1e-8,
            "{name}: softest elastic direction {gap:.2e} of λ_max"
        );
    }
}

/// The defect itself, as the check sees it: the old lateral element, a spring on
/// t·(u_g(a) − u_f(b)) between two different points, is stretched by a rigid rotation θ by
/// t·(θ × (a − b)) ≠ 0 (hand formula), so the grounding check must reject a model that
/// contains it and name it, while the same model without it passes.
#[test]
fn grounding_check_rejects_a_lateral_spring_between_two_points() {
    let mut sys = hexapod(25.5, [1.5e6; 6], vec![]);
    for i in &mut sys.isolators {
        i.hinge_lateral = 1e4;
        i.hinge_bending = 1e3;
    }
    let mut lm = sys.model().unwrap();
    assert_strain_free(&sys, &lm).unwrap();
    let iso = &sys.isolators[0];
    let (a, b) = (iso.gearbox_point, iso.fuselage_point);
    // A cross axis t ⊥ n, and the rotation about n × t, which stretches it most.
    let n = iso.line_axis();
    let t = n.cross(&Vector3::x()).normalize();
    let along = |body: &str, c: Vector3<f64>, p: Vector3<f64>, sign: f64| {
        let arm = (p - c).cross(&t);
        let mut on = Vec::new();
        for (k, ax) in ["x", "y", "z"].iter().enumerate() {
            on.push((lm.index_of(&format!("{body}.u{ax}")).unwrap(), sign * t[k]));
            on.push((
                lm.index_of(&format!("{body}.r{ax}")).unwrap(),
                sign * arm[k],
            ));
        }
        on
    };
    let mut on = along("gearbox", sys.gearbox.body.cg, a, 1.0);
    on.extend(along("fuselage", sys.fuselage.body.cg, b, -1.0));
    let theta = n.cross(&t);
    let stretch = t.dot(&theta.cross(&(a - b)));
    assert!(
        stretch.abs() > 0.1,
        "the hand formula says it strains: {stretch}"
    );
    lm.add(Element::new(
        "fl.offset_lateral",
        ElementKind::Spring(1e4),
        on,
    ))
    .unwrap();
    match sys.grounding_check(&lm) {
        Err(Error::GroundingCheckFailed {
            motion, elements, ..
        }) => {
            assert!(motion.starts_with("rotation"), "{motion}");
            assert_eq!(elements, "fl.offset_lateral");
        }
        other => panic!("expected a grounding failure, got {other:?}"),
    }
}

/// One vertical strut, by hand. Fuselage fixed, strut from b = (0, 0, 0) up to the gearbox
/// point a = (0, 0, L), gearbox c.g. on the axis above it (so the axial strut decouples), a
/// yaw spring added (no element resists rotation about the axis). The lateral element is a
/// bushing at the midpoint p = (0, 0, L/2), the bending element a spring on the rotation:
///
/// * a lateral force F_x on the gearbox at p: the bushing takes it with no moment about p,
///   so the gearbox translates, x = F/k_lat, θ_y = 0;
/// * F_x at a = F_x at p plus the moment (a − p) × F = F L/2 about y: θ_y = F L/(2 k_bend),
///   and a moves x_a = x_p + θ_y L/2 = F/k_lat + F L²/(4 k_bend).
///
/// And the quasi-hinge reading of the two parameters: a rigid strut on two hinges of
/// rotational stiffness k_h each is k_lat = 2k_h/L², k_bend = k_h/2 (module docs). Statics of
/// that strut by hand, F at a: the gearbox hinge carries no moment (nothing else acts on the
/// gearbox about a), so θ_g = ψ, the strut's swing; the strut's moment about b, F L = k_h ψ
/// (fuselage hinge) + k_h (ψ − θ_g) = k_h ψ, so x_a = ψ L = F L²/k_h and θ_g = F L/k_h.
#[test]
fn lateral_hinge_element_on_one_strut_by_hand() {
    let (big_l, k_axial, f) = (0.4, 1e6, 100.0);
    let a = Vector3::new(0.0, 0.0, big_l);
    let response = |hub: Vector3<f64>, k_lat: f64, k_bend: f64| {
        let mut iso = placed(
            "s",
            Link::Strut { k: k_axial, c: 0.0 },
            [0.0, 0.0, big_l],
            [0.0; 3],
        );
        iso.hinge_lateral = k_lat;
        iso.hinge_bending = k_bend;
        let sys = NodalSystem {
            gearbox: Gearbox {
                body: body(100.0, [5.0, 6.0, 7.0], [0.0, 0.0, 1.0]),
                hub,
            },
            fuselage: Fuselage {
                body: body(1.0, [1.0; 3], [0.0; 3]),
                fixed: true,
                points: vec![],
                modes: vec![],
            },
            isolators: vec![iso],
        };
        let mut lm = sys.model().unwrap();
        let rz = lm.index_of("gearbox.rz").unwrap();
        lm.add(Element::new(
            "yaw",
            ElementKind::Spring(1e3),
            vec![(rz, 1.0)],
        ))
        .unwrap();
        let red = lm.reduce().unwrap();
        let j = lm.input_index("hub_fx").unwrap();
        let q = red.k.clone().lu().solve(&(red.b.column(j) * f)).unwrap();
        let z = &red.basis * q;
        let at = |name: &str| z[lm.index_of(name).unwrap()];
        // x of point a: u_x + ((a − c) × x)·θ = u_x + (a_z − c_z) θ_y.
        let theta_y = at("gearbox.ry");
        let x_a = at("gearbox.ux") + (a.z - 1.0) * theta_y;
        for other in ["gearbox.uy", "gearbox.uz", "gearbox.rx", "gearbox.rz"] {
            assert!(
                at(other).abs() < 1e-12 * x_a.abs(),
                "{other} = {}",
                at(other)
            );
        }
        (x_a, theta_y)
    };
    let close = |x: f64, e: f64| (x / e - 1.0).abs() < 1e-9;
    let (k_lat, k_bend) = (3e4, 2e3);
    let p = Vector3::new(0.0, 0.0, big_l / 2.0);
    // Force at the midpoint: pure translation of the gearbox, x = F/k_lat.
    let (x_a, th) = response(p, k_lat, k_bend);
    let x_p = x_a - th * big_l / 2.0;
    assert!(close(x_p, f / k_lat), "{x_p} vs {}", f / k_lat);
    assert!(th.abs() < 1e-12, "θ_y = {th}");
    // Force at the gearbox point.
    let (x_a, th) = response(a, k_lat, k_bend);
    let expect = f / k_lat + f * big_l * big_l / (4.0 * k_bend);
    assert!(close(x_a, expect), "{x_a} vs {expect}");
    assert!(close(th, f * big_l / (2.0 * k_bend)), "θ_y = {th}");
    // Two quasi-hinges of k_h each.
    let k_h = 500.0;
    let (x_a, th) = response(a, 2.0 * k_h / (big_l * big_l), k_h / 2.0);
    assert!(
        close(x_a, f * big_l * big_l / k_h),
        "{x_a} vs {}",
        f * big_l * big_l / k_h
    );
    assert!(
        close(th, f * big_l / k_h),
        "θ_g = {th} vs {}",
        f * big_l / k_h
    );
}

/// An isolator's axis must be the line of its two hinges (a strut on two spherical hinges
/// acts only along it; any other axis stretches under a rigid rotation): a system file whose
/// axis is off the line is rejected with the isolator's name, the key and the axis' line; a
/// system built in code is rejected by `validate`.
#[test]
fn axis_off_the_hinge_line_is_rejected() {
    let src = example("five-axis-system.toml");
    let bad = src.replacen("axis = [-0.1, -0.1, 0.3]", "axis = [-0.1, -0.1, 0.31]", 1);
    assert_ne!(bad, src);
    let err = Model::from_toml(&bad).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("front_left") && msg.contains("isolator.axis"),
        "{msg}"
    );
    let span = err.span().expect("a span");
    assert!(bad[span].contains("0.31"));
    // The reverse sense is the same line: accepted.
    let reversed = src.replacen("axis = [-0.1, -0.1, 0.3]", "axis = [0.1, 0.1, -0.3]", 1);
    Model::from_toml(&reversed).unwrap();
    let mut sys = hexapod(25.5, [1.5e6; 6], vec![]);
    sys.isolators[2].axis = (sys.isolators[2].axis + Vector3::new(0.0, 1e-3, 0.0)).normalize();
    let msg = sys.model().unwrap_err().to_string();
    assert!(
        msg.contains("`rl`") && msg.contains("off the line"),
        "{msg}"
    );
}

fn mechanical(k_d: f64, k_f: f64, k_r: f64, c: f64) -> Mechanical {
    Mechanical {
        m_d: 2.7,
        i_d: 0.03,
        r_d: 0.576,
        e: 0.06,
        k_d,
        c_d: c,
        k_f,
        c_f: c * 0.1,
        k_r,
        c_r: c * 0.2,
        k_t: 300.0,
        c_t: c * 1e-3,
        stages: vec![],
    }
}

prop_compose! {
    /// A random free-free system: the hexapod's six legs with both ends moved by up to 6 cm,
    /// each leg a hydraulic or mechanical isolator (bearings finite or rigid, fluid finite or
    /// incompressible) or a strut, all damped; random body masses, inertias and c.g.s; random
    /// hinge stiffnesses (zero or log-uniform, 10–10⁶ N/m lateral, 1–10⁵ N m/rad bending);
    /// up to three elastic fuselage modes with rotations at every point.
    fn random_system()(
        moves in prop::collection::vec(-0.06f64..0.06, 36),
        kinds in prop::collection::vec(0usize..5, 6),
        k_d in prop::collection::vec(5e5f64..3e6, 6),
        lat in prop::collection::vec(prop_oneof![Just(0.0), 1.0f64..6.0], 6),
        bend in prop::collection::vec(prop_oneof![Just(0.0), 0.0f64..5.0], 6),
        masses in (200.0f64..800.0, 1500.0f64..4000.0),
        inertia in prop::collection::vec(0.5f64..2.0, 6),
        cgs in prop::collection::vec(-0.2f64..0.2, 6),
        n_modes in 0usize..4,
        shapes in prop::collection::vec(-1.0f64..1.0, 3 * 7 * 6),
        freqs in prop::collection::vec(6.0f64..60.0, 3),
    ) -> NodalSystem {
        let mut sys = hexapod(25.5, k_d.clone().try_into().unwrap(), vec![]);
        for (i, iso) in sys.isolators.iter_mut().enumerate() {
            let m = &moves[6 * i..6 * i + 6];
            iso.gearbox_point += Vector3::new(m[0], m[1], m[2]);
            iso.fuselage_point += Vector3::new(m[3], m[4], m[5]);
            iso.axis = (iso.gearbox_point - iso.fuselage_point).normalize();
            let damped = |h: Hydraulic| Hydraulic { c_d: 80.0, c_s: 3.0, c_z: 1.0, c_v: 10.0, ..h };
            iso.link = match kinds[i] {
                0 => Link::Isolator(Isolator::Hydraulic(damped(hydraulic(1.4, k_d[i])))),
                1 => Link::Isolator(Isolator::Hydraulic(Hydraulic { k_v: f64::INFINITY, ..damped(hydraulic(1.4, k_d[i])) })),
                2 => Link::Isolator(Isolator::Mechanical(mechanical(k_d[i], 2e8, 2e8, 200.0))),
                3 => Link::Isolator(Isolator::Mechanical(mechanical(k_d[i], f64::INFINITY, f64::INFINITY, 200.0))),
                _ => Link::Strut { k: k_d[i], c: 150.0 },
            };
            iso.hinge_lateral = if lat[i] == 0.0 { 0.0 } else { 10f64.powf(lat[i]) };
            iso.hinge_bending = if bend[i] == 0.0 { 0.0 } else { 10f64.powf(bend[i]) };
        }
        sys.gearbox.body = body(masses.0, [110.0 * inertia[0], 120.0 * inertia[1], 60.0 * inertia[2]],
                                [cgs[0] * 0.5, cgs[1] * 0.5, 1.0 + cgs[2]]);
        sys.fuselage.body = body(masses.1, [1500.0 * inertia[3], 6000.0 * inertia[4], 5500.0 * inertia[5]],
                                 [0.2 + cgs[3], cgs[4], -0.3 + cgs[5]]);
        let names = ["fl", "fr", "rl", "rr", "lon", "lat", "pilot"];
        sys.fuselage.modes = (0..n_modes).map(|j| ElasticMode {
            frequency_hz: freqs[j],
            damping_ratio: 0.02,
            modal_mass: 1.0,
            shapes: names.iter().enumerate().map(|(p, name)| {
                let s = &shapes[(j * 7 + p) * 6..(j * 7 + p) * 6 + 6];
                (name.to_string(), Vector3::new(s[0], s[1], s[2]) * 0.03,
                 Some(Vector3::new(s[3], s[4], s[5]) * 0.02))
            }).collect(),
        }).collect();
        sys
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(64)))]

    /// The grounding check as a general property, against the mechanics of a free-free pair
    /// of bodies: for random systems with random hinge stiffnesses, the six rigid-body
    /// motions (body coordinates checked against the hand-built rigid motion) give
    /// K r = 0, C r = 0, G r = 0, and the constraint-reduced stiffness has exactly a
    /// six-dimensional null space.
    #[test]
    fn random_systems_are_strain_free_under_rigid_motion(sys in random_system()) {
        let lm = sys.model().map_err(|e| TestCaseError::fail(e.to_string()))?;
        assert_strain_free(&sys, &lm).map_err(TestCaseError::fail)?;
        let (zero, gap) = reduced_null_space(&lm);
        prop_assert_eq!(zero, 6);
        prop_assert!(gap > 1e-9, "softest elastic direction {:.2e} of λ_max", gap);
    }
}
