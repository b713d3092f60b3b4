//! The component-mode path (`Method::ComponentModes`, `frf/component.rs`) against the direct
//! reference (`Method::Direct`: the equilibrated, pivoted LU of the whole dynamic stiffness).
//!
//! Random models of the structure the path is for: a core of 2–30 coordinates (some with
//! multi-coordinate inertias, so they stay in R; some free-free, so the core has rigid-body
//! modes), 0–300 modal coordinates (mass, spring ω², damper 2ζω; some undamped), coupled by
//! random springs and dampers on combinations dense in the modal coordinates; forces on Q and
//! on R; displacement, velocity and acceleration outputs on both. Every channel must agree
//! with the direct path to 1e-9 of its size over the sweep (`max_f |H_direct|`): the two
//! are different exact eliminations of the same linear system, each backward stable, so away
//! from an undamped resonance hit exactly they agree to a few hundred ε times the condition
//! of the equilibrated system; the sweep's frequencies are random, never exactly on a pole.
//! Models where the path must not apply fall back with the reason.
#![allow(clippy::needless_range_loop)]

use aris::frf::{frequency_response_with, FrfOptions, Method, Path, C64};
use aris::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};

const TOL: f64 = 1e-9;

#[path = "common/splitmix.rs"]
mod splitmix;
use splitmix::Rng;

fn el(name: &str, kind: ElementKind, on: Vec<(usize, f64)>) -> Element {
    Element::new(name, kind, on)
}

/// A random core + modal-coordinate model; returns it and its sweep (Hz).
fn random_model(rng: &mut Rng, nc: usize, nm: usize) -> (LinearModel, Vec<f64>) {
    let mut lm = LinearModel::new();
    let core: Vec<usize> = (0..nc).map(|i| lm.coordinate(&format!("c{i}"))).collect();
    let modal: Vec<usize> = (0..nm).map(|j| lm.coordinate(&format!("q{j}"))).collect();
    let free = rng.uniform() < 0.5; // free-free core: rigid-body modes
    for i in 0..nc {
        let m = rng.range(1.0, 100.0);
        if i + 1 < nc && rng.uniform() < 0.5 {
            // A multi-coordinate inertia (a body's point mass off its coordinate).
            let e = rng.range(-0.5, 0.5);
            lm.add(el(
                &format!("m{i}"),
                ElementKind::Inertia(m),
                vec![(core[i], 1.0), (core[i + 1], e)],
            ))
            .unwrap();
        } else {
            lm.add(el(
                &format!("m{i}"),
                ElementKind::Inertia(m),
                vec![(core[i], 1.0)],
            ))
            .unwrap();
        }
        if i + 1 < nc {
            let on = vec![(core[i], 1.0), (core[i + 1], -1.0)];
            lm.add(el(
                &format!("k{i}"),
                ElementKind::Spring(rng.range(1e4, 1e6)),
                on.clone(),
            ))
            .unwrap();
            lm.add(el(
                &format!("c{i}"),
                ElementKind::Damper(rng.range(1.0, 100.0)),
                on,
            ))
            .unwrap();
        }
        if !free && (i == 0 || rng.uniform() < 0.3) {
            lm.add(el(
                &format!("kg{i}"),
                ElementKind::Spring(rng.range(1e4, 1e5)),
                vec![(core[i], 1.0)],
            ))
            .unwrap();
            lm.add(el(
                &format!("cg{i}"),
                ElementKind::Damper(rng.range(10.0, 100.0)),
                vec![(core[i], 1.0)],
            ))
            .unwrap();
        }
    }
    let mut fmax: f64 = 50.0;
    for j in 0..nm {
        let f = 5.0 * (200.0_f64).powf(j as f64 / nm.max(2) as f64) * rng.range(0.9, 1.1);
        fmax = fmax.max(f);
        let w = std::f64::consts::TAU * f;
        let m = rng.range(0.5, 2.0);
        lm.add(el(
            &format!("mq{j}"),
            ElementKind::Inertia(m),
            vec![(modal[j], 1.0)],
        ))
        .unwrap();
        lm.add(el(
            &format!("kq{j}"),
            ElementKind::Spring(m * w * w),
            vec![(modal[j], 1.0)],
        ))
        .unwrap();
        if rng.uniform() < 0.8 {
            let zeta = rng.range(0.005, 0.05);
            lm.add(el(
                &format!("cq{j}"),
                ElementKind::Damper(2.0 * zeta * w * m),
                vec![(modal[j], 1.0)],
            ))
            .unwrap();
        }
    }
    // Couplings: a core combination minus a dense modal combination.
    let ncpl = rng.int(1, 6);
    for g in 0..ncpl {
        let mut on = vec![(core[rng.int(0, nc - 1)], 1.0)];
        if rng.uniform() < 0.5 {
            on.push((core[rng.int(0, nc - 1)], rng.range(-1.0, 1.0)));
        }
        for j in 0..nm {
            if rng.uniform() < 0.9 {
                on.push((modal[j], 0.1 * rng.gauss()));
            }
        }
        let k = rng.range(1e4, 1e6);
        lm.add(el(&format!("kc{g}"), ElementKind::Spring(k), on.clone()))
            .unwrap();
        if rng.uniform() < 0.7 {
            lm.add(el(
                &format!("cc{g}"),
                ElementKind::Damper(rng.range(1.0, 100.0)),
                on.clone(),
            ))
            .unwrap();
        }
        if rng.uniform() < 0.3 {
            // The same direction scaled: a second element of the group (or a new group).
            let on2: Vec<(usize, f64)> = on.iter().map(|&(i, a)| (i, -2.0 * a)).collect();
            lm.add(el(&format!("kd{g}"), ElementKind::Spring(0.1 * k), on2))
                .unwrap();
        }
    }
    let qi = if nm > 0 { modal[nm / 2] } else { core[0] };
    lm.add_input(Input {
        name: "f_q".into(),
        on: vec![(qi, 1.0)],
    })
    .unwrap();
    lm.add_input(Input {
        name: "f_r".into(),
        on: vec![(core[0], 1.0), (core[nc - 1], 0.5)],
    })
    .unwrap();
    let qo = if nm > 0 { modal[0] } else { core[0] };
    let outs = [
        Output::of("d_q", "m/N", Quantity::Displacement, vec![(qo, 1.0)]),
        Output::of(
            "v_c",
            "m/s/N",
            Quantity::Velocity,
            vec![(core[nc - 1], 1.0)],
        ),
        Output::of(
            "a_mix",
            "m/s²/N",
            Quantity::Acceleration,
            vec![(core[0], 1.0), (qo, -1.0)],
        ),
        Output::of("d_c0", "m/N", Quantity::Displacement, vec![(core[0], 1.0)]),
    ];
    for o in outs {
        lm.add_output(o).unwrap();
    }
    let mut hz: Vec<f64> = (0..25).map(|_| rng.range(0.3, 1.2 * fmax)).collect();
    hz.sort_by(f64::total_cmp);
    (lm, hz)
}

/// [`random_model`] with `niso` two-mass isolators added between the core and the modal
/// structure (the benchmark's layout): spring (and, unless undamped, damper) `a` from a core
/// combination to the first mass, `b` between the masses, `c` from the second mass to a core
/// coordinate plus a dense modal combination; an output on one isolator mass. The masses are
/// the second elimination's clusters.
fn random_isolated_model(
    rng: &mut Rng,
    nc: usize,
    nm: usize,
    niso: usize,
) -> (LinearModel, Vec<f64>) {
    let (mut lm, hz) = random_model(rng, nc, nm);
    let modal: Vec<usize> = (0..nm)
        .map(|j| lm.index_of(&format!("q{j}")).unwrap())
        .collect();
    let undamped = rng.uniform() < 0.3;
    let mut first = None;
    for s in 0..niso {
        let ia = lm.coordinate(&format!("i{s}_a"));
        let ib = lm.coordinate(&format!("i{s}_b"));
        first.get_or_insert(ib);
        for (name, i) in [("a", ia), ("b", ib)] {
            lm.add(el(
                &format!("mi{s}{name}"),
                ElementKind::Inertia(rng.range(0.1, 2.0)),
                vec![(i, 1.0)],
            ))
            .unwrap();
        }
        let c0 = rng.int(0, nc - 1);
        let mut on_a = vec![(c0, rng.range(0.5, 1.0)), (ia, -1.0)];
        if nc > 1 && rng.uniform() < 0.5 {
            on_a.push(((c0 + 1) % nc, rng.range(-0.5, 0.5)));
        }
        let on_b = vec![(ia, 1.0), (ib, -1.0)];
        let mut on_c = vec![(ib, 1.0), (rng.int(0, nc - 1), -1.0)];
        for &q in &modal {
            if rng.uniform() < 0.8 {
                on_c.push((q, 0.1 * rng.gauss()));
            }
        }
        for (name, on) in [("a", on_a), ("b", on_b), ("c", on_c)] {
            lm.add(el(
                &format!("ki{s}{name}"),
                ElementKind::Spring(rng.range(1e5, 3e6)),
                on.clone(),
            ))
            .unwrap();
            if !undamped {
                lm.add(el(
                    &format!("ci{s}{name}"),
                    ElementKind::Damper(rng.range(10.0, 300.0)),
                    on,
                ))
                .unwrap();
            }
        }
    }
    if let Some(ib) = first {
        lm.add_output(Output::of(
            "d_iso",
            "m/N",
            Quantity::Displacement,
            vec![(ib, 1.0)],
        ))
        .unwrap();
    }
    (lm, hz)
}

/// The second elimination (isolator masses as clusters, `frf/component.rs`'s `Cluster`) on
/// random models with rigid-body cores (half of them free-free) and undamped isolators (30 %),
/// against the direct path to 1e-9 of each channel's size (the same argument as above: two
/// exact eliminations of one system); the path must take at least one cluster.
#[test]
fn random_isolated_models_agree_with_direct() {
    let mut rng = Rng(0x150_1a7e);
    for case in 0..12 {
        let nc = rng.int(2, 12);
        let nm = if case % 4 == 0 { 0 } else { rng.int(5, 80) };
        let niso = rng.int(1, 6);
        let (lm, hz) = random_isolated_model(&mut rng, nc, nm, niso);
        let (path, reason, worst) = compare(&lm, &hz, Method::ComponentModes);
        assert_eq!(path, Path::ComponentModes, "case {case}: {reason}");
        // Every isolator is a cluster unless its second mass shares a group with modal
        // coordinates that are candidates too (few couplings: the component is too large).
        assert!(!reason.contains("(0 of them in"), "case {case}: {reason}");
        assert!(
            worst <= TOL,
            "case {case} ({nc} + {nm} + {niso} isolators): {worst:.2e} ({reason})"
        );
    }
}

fn all_pairs(lm: &LinearModel) -> Vec<(usize, usize)> {
    let mut p = Vec::new();
    for o in 0..lm.outputs().len() {
        for i in 0..lm.inputs().len() {
            p.push((o, i));
        }
    }
    p
}

fn opts(method: Method) -> FrfOptions {
    FrfOptions {
        method,
        ..FrfOptions::default()
    }
}

/// The worst `|H − H_direct| / max_f |H_direct|` over the channels, and the path used.
fn compare(lm: &LinearModel, hz: &[f64], method: Method) -> (Path, String, f64) {
    let pairs = all_pairs(lm);
    let d = frequency_response_with(lm, &pairs, hz, &opts(Method::Direct)).unwrap();
    let c = frequency_response_with(lm, &pairs, hz, &opts(method)).unwrap();
    let mut worst = 0.0_f64;
    for (cd, cc) in d.channels.iter().zip(&c.channels) {
        let scale = cd.values.iter().map(|v| v.norm()).fold(0.0, f64::max);
        for (a, b) in cd.values.iter().zip(&cc.values) {
            worst = worst.max((a - b).norm() / scale);
        }
    }
    (c.method.path, c.method.reason, worst)
}

#[test]
fn random_structured_models_agree_with_direct() {
    let mut rng = Rng(0x5eed_c0de);
    let mut sizes: Vec<(usize, usize)> = (0..24)
        .map(|k| (rng.int(2, 30), if k % 6 == 0 { 0 } else { rng.int(1, 60) }))
        .collect();
    sizes.push((30, 300));
    sizes.push((2, 120));
    for (case, &(nc, nm)) in sizes.iter().enumerate() {
        let (lm, hz) = random_model(&mut rng, nc, nm);
        let (path, reason, worst) = compare(&lm, &hz, Method::ComponentModes);
        assert_eq!(
            path,
            Path::ComponentModes,
            "case {case} ({nc} + {nm}): {reason}"
        );
        assert!(
            worst <= TOL,
            "case {case} ({nc} + {nm}): {worst:.2e} of the channel's size ({reason})"
        );
    }
}

#[test]
fn auto_takes_the_path_when_it_pays_and_says_why() {
    let mut rng = Rng(7);
    let (lm, hz) = random_model(&mut rng, 6, 80);
    let (path, reason, worst) = compare(&lm, &hz, Method::Auto);
    assert_eq!(path, Path::ComponentModes, "{reason}");
    assert!(reason.contains("eliminated exactly"), "{reason}");
    assert!(
        reason.contains("checked by its residual in the full system"),
        "{reason}"
    );
    assert!(worst <= TOL, "{worst:.2e}");
}

#[test]
fn a_rigid_link_falls_back_to_direct_with_the_reason() {
    let mut rng = Rng(11);
    let (mut lm, hz) = random_model(&mut rng, 4, 20);
    lm.add(el("link", ElementKind::Rigid, vec![(0, 1.0), (1, -1.0)]))
        .unwrap();
    let (path, reason, worst) = compare(&lm, &hz, Method::ComponentModes);
    assert_eq!(path, Path::Direct);
    assert!(reason.contains("rigid link `link`"), "{reason}");
    assert_eq!(worst, 0.0);
}

#[test]
fn a_massless_coordinate_is_not_eliminated_and_the_result_is_exact() {
    // q0 without its mass: it stays in R (its row is solved densely), the rest eliminated.
    let mut rng = Rng(13);
    let (lm0, hz) = random_model(&mut rng, 3, 30);
    let mut lm = LinearModel::new();
    for c in lm0.coordinates() {
        lm.coordinate(c);
    }
    for e in lm0.elements() {
        if e.name != "mq0" {
            lm.add(e.clone()).unwrap();
        }
    }
    for i in lm0.inputs() {
        lm.add_input(i.clone()).unwrap();
    }
    for o in lm0.outputs() {
        lm.add_output(o.clone()).unwrap();
    }
    let (path, reason, worst) = compare(&lm, &hz, Method::ComponentModes);
    assert_eq!(path, Path::ComponentModes, "{reason}");
    assert!(!reason.contains("33 coordinates eliminated"), "{reason}");
    assert!(worst <= TOL, "{worst:.2e}");
    // Every coordinate massless: nothing to eliminate.
    let mut bare = LinearModel::new();
    let a = bare.coordinate("a");
    let b = bare.coordinate("b");
    for e in [
        el("k", ElementKind::Spring(1e3), vec![(a, 1.0), (b, -1.0)]),
        el("kg", ElementKind::Spring(1e3), vec![(a, 1.0)]),
        el("kb", ElementKind::Spring(1e3), vec![(b, 1.0)]),
        el("c", ElementKind::Damper(1.0), vec![(b, 1.0)]),
        el("m", ElementKind::Inertia(1.0), vec![(a, 1.0), (b, 1.0)]),
    ] {
        bare.add(e).unwrap();
    }
    bare.add_input(Input {
        name: "f".into(),
        on: vec![(a, 1.0)],
    })
    .unwrap();
    bare.add_output(Output::of(
        "d",
        "m/N",
        Quantity::Displacement,
        vec![(b, 1.0)],
    ))
    .unwrap();
    let (path, reason, _) = compare(&bare, &[1.0, 2.0], Method::ComponentModes);
    assert_eq!(path, Path::Direct);
    assert!(
        reason.contains("no coordinate has only its own mass"),
        "{reason}"
    );
}

#[test]
fn a_matrix_block_on_the_modal_coordinates_is_not_eliminated() {
    // A stiffness block coupling every modal coordinate: none is eliminated; Auto does not
    // take the path (it would not pay), forced it still agrees (the block is in Z'_RR).
    let mut rng = Rng(17);
    let (lm0, hz) = random_model(&mut rng, 3, 12);
    let n = lm0.coordinates().len();
    let qs: Vec<usize> = (3..n).collect();
    let m = qs.len();
    let vals = nalgebra::DMatrix::from_fn(m, m, |i, j| {
        if i == j {
            2e3
        } else if i.abs_diff(j) == 1 {
            -1e3
        } else {
            0.0
        }
    });
    let block =
        aris::matrices::MatrixBlock::new(aris::system::MatrixTarget::Stiffness, vals, 1e-12)
            .unwrap();
    let mut lm = lm0.clone();
    lm.add(Element::matrix("kblock", block, &qs)).unwrap();
    let (path, reason, _) = compare(&lm, &hz, Method::Auto);
    assert_ne!(path, Path::ComponentModes, "{reason}");
    assert!(reason.contains("component modes"), "{reason}");
    let (path, reason, worst) = compare(&lm, &hz, Method::ComponentModes);
    assert_eq!(path, Path::ComponentModes, "{reason}");
    assert!(worst <= TOL, "{worst:.2e}");
}

/// The benchmark gearboxes (bench/models, bench/gen_models.py): n = 24 has no modal
/// coordinates (its isolator masses would be eliminated, but the system would not shrink);
/// n = 200 takes the path under Auto: 188 eliminated (the 12 isolator masses second, in six
/// clusters), 12 + 18 per frequency.
#[test]
fn benchmark_models() {
    let load = |n: usize| {
        let path = format!(
            "{}/../../bench/models/n{n}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let src = std::fs::read_to_string(&path).expect("bench model");
        aris::config::Model::from_toml(&src).unwrap().linear
    };
    let hz: Vec<f64> = (0..12).map(|k| 1.0 + 180.0 * k as f64).collect();
    let lm = load(24);
    let pairs = all_pairs(&lm);
    let r = frequency_response_with(&lm, &pairs, &hz, &opts(Method::Auto)).unwrap();
    assert_ne!(r.method.path, Path::ComponentModes, "{}", r.method.reason);
    let lm = load(200);
    let (path, reason, worst) = compare(&lm, &hz, Method::Auto);
    assert_eq!(path, Path::ComponentModes, "{reason}");
    assert!(
        reason.contains("188 coordinates eliminated exactly (12 of them in 6 clusters), 12 + 18"),
        "{reason}"
    );
    assert!(worst <= TOL, "{worst:.2e}");
    let _ = C64::new(0.0, 0.0);
}
