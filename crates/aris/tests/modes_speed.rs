//! Modes, zeros and set-up at scale: the symmetric (proportionally damped) path against the
//! general one, eigen residuals, vectors-optional modes, sparse assembly against the dense
//! reference, and (ignored, run by hand in release) timings of the benchmark models.
#![allow(clippy::needless_range_loop)]

use aris::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};

/// A small deterministic generator (xorshift64*), so the benchmark models need no crate.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.next().max(1e-300), self.next());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The peers' gearbox model family (shared/peers/scripts/common.py, `gearbox_model`): a
/// 6-DOF gearbox on six isolators with two internal masses each, a 6-DOF fuselage on a soft
/// suspension and `n − 24` flexible fuselage modes (15 Hz..2.5 kHz, unit modal mass, 2 %
/// damping) coupled through the isolators' fuselage attachment points (random mode shapes,
/// so K and C are dense). Bodies at their c.g. with principal inertias on combinations.
/// `proportional = Some((α, β))` replaces every damper by C = αM + βK (elements beside each
/// inertia and spring).
fn gearbox(n: usize, proportional: Option<(f64, f64)>) -> LinearModel {
    assert!(n >= 24);
    let nm = n - 24;
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut lm = LinearModel::new();
    let c: Vec<usize> = (0..n).map(|i| lm.coordinate(&format!("q{i}"))).collect();
    let add = |lm: &mut LinearModel, name: String, kind: ElementKind, on: Vec<(usize, f64)>| {
        match (proportional, kind) {
            (Some((a, _)), ElementKind::Inertia(m)) if a > 0.0 => lm
                .add(Element::new(
                    format!("{name}.c"),
                    ElementKind::Damper(a * m),
                    on.clone(),
                ))
                .unwrap(),
            (Some((_, b)), ElementKind::Spring(k)) if b > 0.0 => lm
                .add(Element::new(
                    format!("{name}.c"),
                    ElementKind::Damper(b * k),
                    on.clone(),
                ))
                .unwrap(),
            _ => {}
        }
        if proportional.is_some() && matches!(kind, ElementKind::Damper(_)) {
            return;
        }
        lm.add(Element::new(name, kind, on)).unwrap();
    };
    // Bodies: gearbox 0..6 (500 kg), fuselage 6..12 (3000 kg); rotations on tilted axes.
    for (b, mass, j) in [
        (0, 500.0, [50.0, 60.0, 40.0]),
        (6, 3000.0, [2000.0, 9000.0, 8500.0]),
    ] {
        for t in 0..3 {
            add(
                &mut lm,
                format!("m{b}.{t}"),
                ElementKind::Inertia(mass),
                vec![(c[b + t], 1.0)],
            );
        }
        let s = 0.1;
        let axes = [[1.0, s, 0.0], [-s, 1.0, s], [0.0, -s, 1.0]];
        for (r, ax) in axes.iter().enumerate() {
            let on = (0..3).map(|k| (c[b + 3 + k], ax[k])).collect();
            add(&mut lm, format!("j{b}.{r}"), ElementKind::Inertia(j[r]), on);
        }
    }
    let susp = [1.2e5, 1.2e5, 1.2e5, 8.0e4, 3.5e5, 3.3e5];
    for (i, &k) in susp.iter().enumerate() {
        add(
            &mut lm,
            format!("ks{i}"),
            ElementKind::Spring(k),
            vec![(c[6 + i], 1.0)],
        );
        add(
            &mut lm,
            format!("cs{i}"),
            ElementKind::Damper(0.02 * k),
            vec![(c[6 + i], 1.0)],
        );
    }
    for j in 0..nm {
        let f = 15.0 * (2500.0f64 / 15.0).powf(j as f64 / (nm.max(2) - 1) as f64);
        let w = std::f64::consts::TAU * f;
        let q = c[24 + j];
        add(
            &mut lm,
            format!("mm{j}"),
            ElementKind::Inertia(1.0),
            vec![(q, 1.0)],
        );
        add(
            &mut lm,
            format!("km{j}"),
            ElementKind::Spring(w * w),
            vec![(q, 1.0)],
        );
        add(
            &mut lm,
            format!("cm{j}"),
            ElementKind::Damper(0.04 * w),
            vec![(q, 1.0)],
        );
    }
    let (ka, kb, kc, kl) = (2.0e6, 3.0e6, 2.0e6, 3.0e5);
    let (ca, cb, cc, cl) = (300.0, 100.0, 300.0, 100.0);
    for i in 0..6 {
        let ang = i as f64 * std::f64::consts::PI / 3.0;
        let (s1, s2) = (c[12 + 2 * i], c[13 + 2 * i]);
        add(
            &mut lm,
            format!("mi{i}a"),
            ElementKind::Inertia(0.3),
            vec![(s1, 1.0)],
        );
        add(
            &mut lm,
            format!("mi{i}b"),
            ElementKind::Inertia(0.3),
            vec![(s2, 1.0)],
        );
        // Axial direction e and a lateral one: the gearbox point's motion along them.
        let tilt = 30f64.to_radians();
        let e = [-tilt.sin() * ang.cos(), -tilt.sin() * ang.sin(), tilt.cos()];
        let lat = [-ang.sin(), ang.cos(), 0.0];
        let r = [0.5 * ang.cos(), 0.5 * ang.sin(), 0.0];
        // u_p · d = d·u + (r × d)·θ
        let point = |base: usize, d: [f64; 3]| -> Vec<(usize, f64)> {
            let rx = [
                r[1] * d[2] - r[2] * d[1],
                r[2] * d[0] - r[0] * d[2],
                r[0] * d[1] - r[1] * d[0],
            ];
            (0..3)
                .map(|k| (c[base + k], d[k]))
                .chain((0..3).map(|k| (c[base + 3 + k], rx[k])))
                .collect()
        };
        let modal: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..nm).map(|_| rng.normal() / 3000f64.sqrt()).collect())
            .collect();
        let uf = |d: [f64; 3], which: usize, sign: f64| -> Vec<(usize, f64)> {
            let mut v: Vec<(usize, f64)> = point(6, d)
                .into_iter()
                .map(|(i, a)| (i, sign * a))
                .collect();
            v.extend((0..nm).map(|j| (c[24 + j], sign * modal[which][j])));
            v
        };
        let mut a = point(0, e);
        a.push((s1, -1.0));
        add(
            &mut lm,
            format!("ka{i}"),
            ElementKind::Spring(ka),
            a.clone(),
        );
        add(&mut lm, format!("ca{i}"), ElementKind::Damper(ca), a);
        add(
            &mut lm,
            format!("kb{i}"),
            ElementKind::Spring(kb),
            vec![(s1, 1.0), (s2, -1.0)],
        );
        add(
            &mut lm,
            format!("cb{i}"),
            ElementKind::Damper(cb),
            vec![(s1, 1.0), (s2, -1.0)],
        );
        let mut a = uf(e, 0, -1.0);
        a.push((s2, 1.0));
        add(
            &mut lm,
            format!("kc{i}"),
            ElementKind::Spring(kc),
            a.clone(),
        );
        add(&mut lm, format!("cc{i}"), ElementKind::Damper(cc), a);
        let mut a = point(0, lat);
        a.extend(uf(lat, 1, -1.0));
        add(
            &mut lm,
            format!("kl{i}"),
            ElementKind::Spring(kl),
            a.clone(),
        );
        add(&mut lm, format!("cl{i}"), ElementKind::Damper(cl), a);
    }
    lm.add_input(Input {
        name: "f".into(),
        on: (0..6)
            .map(|i| (c[i], [1000.0, 500.0, 200.0, 50.0, 100.0, 30.0][i]))
            .collect(),
    })
    .unwrap();
    for i in 0..n {
        lm.add_output(Output::of(
            format!("z{i}"),
            "m/N",
            Quantity::Displacement,
            vec![(c[i], 1.0)],
        ))
        .unwrap();
    }
    lm
}

fn secs(t: std::time::Instant) -> f64 {
    t.elapsed().as_secs_f64()
}

/// Timings of the benchmark models (no assertion on time; run by hand:
/// `cargo test --release -p aris --test modes_speed -- --ignored --nocapture timings`,
/// `ARIS_N=200,1000` to choose sizes).
#[test]
#[ignore]
fn timings() {
    let sizes: Vec<usize> = std::env::var("ARIS_N")
        .unwrap_or_else(|_| "200".into())
        .split(',')
        .map(|s| s.trim().parse().unwrap())
        .collect();
    for n in sizes {
        let lm = gearbox(n, None);
        let t = std::time::Instant::now();
        let asm = lm.assemble();
        let t_asm = secs(t);
        let t = std::time::Instant::now();
        let r = lm.reduce().unwrap();
        let t_red = secs(t);
        let t = std::time::Instant::now();
        let ss = aris::statespace::StateSpace::from_reduced(&lm, &r).unwrap();
        let t_ss = secs(t);
        let nx = ss.n_states();
        let a = faer::Mat::<f64>::from_fn(nx, nx, |i, j| ss.a[(i, j)]);
        let t = std::time::Instant::now();
        let e = a.eigen().unwrap();
        let t_eig = secs(t);
        std::hint::black_box(e);
        let t = std::time::Instant::now();
        let md = aris::modes::modes(&lm).unwrap();
        let t_modes = secs(t);
        let t = std::time::Instant::now();
        let z = if std::env::var("ARIS_SKIP_ZEROS").is_ok() {
            Err(aris::Error::NoInertia)
        } else {
            aris::zeros::path_zeros(&lm, 30, 0)
        };
        let t_zeros = secs(t);
        println!(
            "n={n}: assemble {t_asm:.3} s, reduce {t_red:.3} s, statespace {t_ss:.3} s, bare eigen {t_eig:.3} s, modes {t_modes:.3} s ({} modes, ratio to bare eigen {:.2}), zeros {t_zeros:.3} s ({:?} antiresonances)",
            md.modes.len(),
            t_modes / t_eig,
            z.map(|z| z.antiresonances.len())
        );
        std::hint::black_box(asm);
        // The same model with C = 1e-4·K + 0.5·M: the symmetric path, against the general.
        let lp = gearbox(n, Some((0.5, 1e-4)));
        let t = std::time::Instant::now();
        let sym = modes_with(&lp, &ModesOptions::default()).unwrap();
        let t_sym = secs(t);
        let t = std::time::Instant::now();
        let gen = modes_with(
            &lp,
            &ModesOptions {
                vectors: true,
                method: ModesMethod::General,
            },
        )
        .unwrap();
        let t_gen = secs(t);
        let t = std::time::Instant::now();
        let novec = modes_with(
            &lm,
            &ModesOptions {
                vectors: false,
                method: ModesMethod::General,
            },
        )
        .unwrap();
        let t_novec = secs(t);
        println!(
            "n={n}: proportional model: {:?} path {t_sym:.3} s, general path {t_gen:.3} s ({} / {} modes); general model without vectors {t_novec:.3} s ({} modes)",
            sym.method, sym.modes.len(), gen.modes.len(), novec.modes.len()
        );
        if let Ok(path) = std::env::var("ARIS_DUMP") {
            let bytes: Vec<u8> = (0..nx)
                .flat_map(|j| (0..nx).map(move |i| (i, j)))
                .flat_map(|(i, j)| ss.a[(i, j)].to_le_bytes())
                .collect();
            std::fs::write(format!("{path}_{n}.bin"), bytes).unwrap();
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Random small models for the identities
// ---------------------------------------------------------------------------------------------

use aris::frf::C64;
use aris::modes::{modes_with, ModesMethod, ModesOptions, ModesPath};
use aris::nalgebra::{DMatrix, DVector};

#[derive(Clone, Copy)]
enum Damping {
    None,
    /// C = αM + βK, element by element.
    Proportional(f64, f64),
    /// Dampers of their own (not proportional).
    General,
}

/// A random grounded model: `n` coordinates of which the last `massless` carry no inertia
/// (springs only: statically condensed), inertias 1..100 kg on each massive coordinate and on
/// one coupled pair, springs 1e3..1e5 N/m to ground and between random pairs (coefficient
/// 0.5..2), `rigid` rigid links `z_i = z_j` between massive coordinates, and `free`: no
/// springs to ground on the massive coordinates (one rigid-body mode, the springs act on
/// differences only). One force input on coordinate 0, a displacement output on each.
fn random_model(
    rng: &mut Rng,
    n: usize,
    massless: usize,
    rigid: usize,
    damping: Damping,
    free: bool,
) -> LinearModel {
    let mut lm = LinearModel::new();
    let c: Vec<usize> = (0..n).map(|i| lm.coordinate(&format!("z{i}"))).collect();
    let nm = n - massless;
    let mut elements: Vec<(ElementKind, Vec<(usize, f64)>)> = Vec::new();
    let val = |rng: &mut Rng, lo: f64, hi: f64| 10f64.powf(lo + (hi - lo) * rng.next());
    for i in 0..nm {
        elements.push((ElementKind::Inertia(val(rng, 0.0, 2.0)), vec![(c[i], 1.0)]));
    }
    if nm >= 2 {
        elements.push((
            ElementKind::Inertia(val(rng, 0.0, 1.0)),
            vec![(c[0], 1.0), (c[1], 0.5)],
        ));
    }
    for i in 0..n {
        if !(free && i < nm) {
            elements.push((ElementKind::Spring(val(rng, 3.0, 5.0)), vec![(c[i], 1.0)]));
        }
    }
    for i in 1..n {
        // A chain of couplings (every coordinate reached), plus a random extra one each.
        let j = if i < nm {
            i - 1
        } else {
            (rng.next() * nm as f64) as usize % nm
        };
        let s = if free && i < nm {
            1.0
        } else {
            0.5 + 1.5 * rng.next()
        };
        elements.push((
            ElementKind::Spring(val(rng, 3.0, 5.0)),
            vec![(c[i], 1.0), (c[j], -s)],
        ));
        let k = (rng.next() * n as f64) as usize % n;
        if k != i && !(free && (i >= nm || k >= nm)) {
            let s = if free { 1.0 } else { 0.5 + 1.5 * rng.next() };
            elements.push((
                ElementKind::Spring(val(rng, 3.0, 5.0)),
                vec![(c[i], 1.0), (c[k], -s)],
            ));
        }
    }
    let mut links = 0;
    let mut tries = 0;
    let mut used = vec![false; n];
    while links < rigid && tries < 50 && nm >= 3 {
        tries += 1;
        let i = (rng.next() * nm as f64) as usize % nm;
        let j = (rng.next() * nm as f64) as usize % nm;
        if i == j || used[i] || used[j] {
            continue;
        }
        used[i] = true;
        used[j] = true;
        elements.push((ElementKind::Rigid, vec![(c[i], 1.0), (c[j], -1.0)]));
        links += 1;
    }
    for (k, (kind, on)) in elements.into_iter().enumerate() {
        match (damping, kind) {
            (Damping::Proportional(a, _), ElementKind::Inertia(m)) if a > 0.0 => lm
                .add(Element::new(
                    format!("c{k}"),
                    ElementKind::Damper(a * m),
                    on.clone(),
                ))
                .unwrap(),
            (Damping::Proportional(_, b), ElementKind::Spring(s)) if b > 0.0 => lm
                .add(Element::new(
                    format!("c{k}"),
                    ElementKind::Damper(b * s),
                    on.clone(),
                ))
                .unwrap(),
            (Damping::General, ElementKind::Spring(_)) if rng.next() < 0.5 => lm
                .add(Element::new(
                    format!("c{k}"),
                    ElementKind::Damper(val(rng, 0.0, 2.0)),
                    on.clone(),
                ))
                .unwrap(),
            _ => {}
        }
        lm.add(Element::new(format!("e{k}"), kind, on)).unwrap();
    }
    lm.add_input(Input {
        name: "f".into(),
        on: vec![(c[0], 1.0)],
    })
    .unwrap();
    for i in 0..n {
        lm.add_output(Output::of(
            format!("y{i}"),
            "m/N",
            Quantity::Displacement,
            vec![(c[i], 1.0)],
        ))
        .unwrap();
    }
    lm
}

/// `|a − α b| / |a|` with the best complex α (shapes agree up to normalisation).
fn shape_distance(a: &[C64], b: &[C64]) -> f64 {
    let bb: f64 = b.iter().map(|x| x.norm_sqr()).sum();
    let ab: C64 = a.iter().zip(b).map(|(x, y)| x * y.conj()).sum();
    let alpha = ab / bb;
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - alpha * y).norm_sqr())
        .sum();
    let den: f64 = a.iter().map(|x| x.norm_sqr()).sum();
    (num / den).sqrt()
}

/// `‖Nᵀ(λ²M + λC + K) φ‖ / ((|λ|²‖M‖ + |λ|‖C‖ + ‖K‖) ‖φ‖)` on the original coordinates,
/// projected on the constraints' null space N (a rigid link's force is not a residual).
fn residual(lm: &LinearModel, lam: C64, shape: &[C64]) -> f64 {
    let asm = lm.assemble();
    let r = lm.reduce().unwrap();
    let n = shape.len();
    let phi = DVector::from_fn(n, |i, _| shape[i]);
    let z = DMatrix::from_fn(n, n, |i, j| {
        lam * lam * asm.m[(i, j)] + lam * asm.c[(i, j)] + asm.k[(i, j)]
    });
    let res = r.basis.map(|x| C64::new(x, 0.0)).transpose() * (z * &phi);
    let scale = lam.norm_sqr() * asm.m.norm() + lam.norm() * asm.c.norm() + asm.k.norm();
    res.norm() / (scale * phi.norm())
}

/// The symmetric path equals the general one on random undamped and proportionally damped
/// models (with massless coordinates when undamped, rigid links, a free-free family): the
/// eigenvalues and damping ratios to 1e-9 relative, the shapes up to normalisation to 1e-9
/// where the mode is separated from its neighbours by at least 1e-3 relative (a closer pair's
/// shapes are as ill-conditioned as the gap), and both paths' eigen residuals below 1e-10.
/// Tolerances: both paths are backward stable; the values spread over two decades, so the
/// expected relative error is ~1e-13.
#[test]
fn symmetric_path_equals_general_path() {
    let mut rng = Rng(12345);
    let mut symmetric_runs = 0;
    for case in 0..240 {
        let n = 2 + case % 7;
        let free = case % 5 == 4;
        let damping = match case % 3 {
            0 => Damping::None,
            _ => Damping::Proportional(
                if free {
                    0.0
                } else {
                    10f64.powf(-1.0 + 2.0 * rng.next())
                },
                10f64.powf(-5.0 + 2.0 * rng.next()),
            ),
        };
        let massless = if matches!(damping, Damping::None) && !free && n > 3 {
            case % 2
        } else {
            0
        };
        let rigid = if n >= 4 { (case / 3) % 2 } else { 0 };
        let lm = random_model(&mut rng, n, massless, rigid, damping, free);
        let general = modes_with(
            &lm,
            &ModesOptions {
                vectors: true,
                method: ModesMethod::General,
            },
        )
        .unwrap();
        let sym = modes_with(
            &lm,
            &ModesOptions {
                vectors: true,
                method: ModesMethod::Symmetric,
            },
        )
        .unwrap_or_else(|e| panic!("case {case}: {e}"));
        assert_eq!(general.method, ModesPath::General);
        assert_eq!(sym.method, ModesPath::Symmetric);
        let auto = aris::modes::modes(&lm).unwrap();
        assert_eq!(
            auto.method,
            ModesPath::Symmetric,
            "case {case}: auto takes the symmetric path"
        );
        symmetric_runs += 1;
        assert_eq!(general.modes.len(), sym.modes.len(), "case {case}");
        assert_eq!(general.rigid_body, sym.rigid_body, "case {case}");
        let k = general.modes.len();
        for i in 0..k {
            let (g, s) = (&general.modes[i], &sym.modes[i]);
            let rel = (g.eigenvalue - s.eigenvalue).norm() / g.eigenvalue.norm();
            assert!(
                rel < 1e-9,
                "case {case} mode {i}: {} vs {} ({rel:.2e})",
                g.eigenvalue,
                s.eigenvalue
            );
            assert!(
                (g.damping_ratio - s.damping_ratio).abs() < 1e-9,
                "case {case} mode {i}"
            );
            let f = g.frequency_hz;
            let gap = (0..k)
                .filter(|&j| j != i)
                .map(|j| (general.modes[j].frequency_hz - f).abs() / f)
                .fold(f64::INFINITY, f64::min);
            if gap > 1e-3 {
                let d = shape_distance(&g.shape, &s.shape);
                assert!(d < 1e-9, "case {case} mode {i}: shapes differ by {d:.2e}");
            }
            for m in [g, s] {
                let res = residual(&lm, m.eigenvalue, &m.shape);
                assert!(res < 1e-10, "case {case} mode {i}: residual {res:.2e}");
            }
        }
    }
    assert_eq!(symmetric_runs, 240);
}

/// Non-proportional damping: Auto takes the general path, Symmetric refuses.
#[test]
fn general_damping_takes_the_general_path() {
    let mut rng = Rng(777);
    for case in 0..40 {
        let lm = random_model(&mut rng, 3 + case % 5, 0, case % 2, Damping::General, false);
        let asm = lm.assemble();
        if asm.c.norm() == 0.0 {
            continue;
        }
        let auto = aris::modes::modes(&lm).unwrap();
        assert_eq!(auto.method, ModesPath::General, "case {case}");
        let err = modes_with(
            &lm,
            &ModesOptions {
                vectors: true,
                method: ModesMethod::Symmetric,
            },
        );
        assert!(
            matches!(err, Err(aris::Error::Untrusted { .. })),
            "case {case}: {err:?}"
        );
    }
}

/// Modes without vectors are the modes with vectors minus their shapes (eigenvalues to
/// 1e-12 relative: faer's Schur iteration with and without accumulating vectors may round
/// differently), on both paths.
#[test]
fn modes_without_vectors_equal_modes_with_vectors() {
    let mut rng = Rng(4242);
    for case in 0..60 {
        let damping = [
            Damping::None,
            Damping::Proportional(0.3, 1e-4),
            Damping::General,
        ][case % 3];
        let lm = random_model(&mut rng, 2 + case % 6, 0, (case / 3) % 2, damping, false);
        for method in [ModesMethod::Auto, ModesMethod::General] {
            let with = modes_with(
                &lm,
                &ModesOptions {
                    vectors: true,
                    method,
                },
            )
            .unwrap();
            let without = modes_with(
                &lm,
                &ModesOptions {
                    vectors: false,
                    method,
                },
            )
            .unwrap();
            assert_eq!(with.method, without.method);
            assert_eq!(with.modes.len(), without.modes.len(), "case {case}");
            for (a, b) in with.modes.iter().zip(&without.modes) {
                assert!(b.shape.is_empty());
                assert!(
                    (a.eigenvalue - b.eigenvalue).norm() <= 1e-12 * a.eigenvalue.norm(),
                    "case {case}"
                );
            }
        }
    }
}

/// The sparse assembly equals the dense sum of outer products `Σ v·(a aᵀ)` (the assembly
/// before it was made sparse) to 1e-15 of the largest entry, and the reduced matrices equal
/// the dense congruences `Nᵀ A N` to 1e-14 (their sums run in a different order), on
/// random models with repeated coordinates in a combination and rigid links.
#[test]
fn sparse_assembly_equals_dense_assembly() {
    let mut rng = Rng(99);
    for case in 0..80 {
        let n = 2 + case % 9;
        let mut lm = random_model(
            &mut rng,
            n,
            case % 2,
            (case / 2) % 3,
            Damping::General,
            false,
        );
        // A combination naming one coordinate twice.
        lm.add(Element::new(
            "dup",
            ElementKind::Spring(123.0),
            vec![(0, 1.0), (n - 1, 0.5), (0, 0.25)],
        ))
        .unwrap();
        let asm = lm.assemble();
        let mut dense = [
            DMatrix::<f64>::zeros(n, n),
            DMatrix::zeros(n, n),
            DMatrix::zeros(n, n),
        ];
        for e in lm.elements() {
            let mut a = DVector::<f64>::zeros(n);
            for &(i, x) in &e.on {
                a[i] += x;
            }
            let outer = &a * a.transpose();
            match e.kind {
                ElementKind::Inertia(v) => dense[0] += outer * v,
                ElementKind::Damper(v) => dense[1] += outer * v,
                ElementKind::Spring(v) => dense[2] += outer * v,
                // Random element models have no matrix blocks.
                ElementKind::Rigid | ElementKind::Matrix(_) => {}
            }
        }
        for (got, want) in [&asm.m, &asm.c, &asm.k].into_iter().zip(&dense) {
            let scale = want.amax().max(f64::MIN_POSITIVE);
            assert!((got - want).amax() <= 1e-15 * scale, "case {case}");
        }
        let r = lm.reduce().unwrap();
        let nt = r.basis.transpose();
        for (got, full) in [(&r.m, &asm.m), (&r.c, &asm.c), (&r.k, &asm.k)] {
            let want = &nt * full * &r.basis;
            let scale = want.amax().max(f64::MIN_POSITIVE);
            assert!((got - &want).amax() <= 1e-14 * scale, "case {case}");
        }
    }
}

/// Zeros after the change (polish only the zeros far below the spectrum's scale) equal the
/// reference that polishes every zero, on random models (every output) and on every path of
/// the examples: the same counts, antiresonances to 1e-10 relative (Newton on either form
/// ends at a rounding-level residual), real zeros to 1e-8 (the proportional family has a
/// multiple real zero, where Newton is linear and two runs from different starts stop at
/// different points of its ~√ε-wide flat region).
#[test]
fn zeros_equal_the_polish_everything_reference() {
    let compare = |lm: &LinearModel, o: usize, i: usize, what: &str| {
        let a = aris::zeros::path_zeros(lm, o, i);
        let b = aris::zeros::path_zeros_polish_all(lm, o, i);
        match (a, b) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a.at_origin, b.at_origin, "{what}");
                assert_eq!(a.antiresonances.len(), b.antiresonances.len(), "{what}");
                assert_eq!(a.real.len(), b.real.len(), "{what}");
                for (x, y) in a.antiresonances.iter().zip(&b.antiresonances) {
                    assert!(
                        (x.s - y.s).norm() <= 1e-10 * y.s.norm(),
                        "{what}: {} vs {}",
                        x.s,
                        y.s
                    );
                }
                for (x, y) in a.real.iter().zip(&b.real) {
                    assert!(
                        (x - y).abs() <= 1e-8 * y.abs(),
                        "{what}: {x} vs {y} ({:?} vs {:?})",
                        a.real,
                        b.real
                    );
                }
            }
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{what}"),
            (a, b) => panic!("{what}: {a:?} vs {b:?}"),
        }
    };
    let mut rng = Rng(31337);
    for case in 0..60 {
        let damping = [
            Damping::None,
            Damping::Proportional(0.3, 1e-4),
            Damping::General,
        ][case % 3];
        let lm = random_model(
            &mut rng,
            2 + case % 6,
            case % 2,
            (case / 3) % 2,
            damping,
            false,
        );
        for o in 0..lm.outputs().len() {
            compare(&lm, o, 0, &format!("random case {case}, output {o}"));
        }
    }
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let model = aris::config::Model::from_toml_with(&text, &|name: &str| {
            // Files a model names (`modes_from`) are read relative to it, as the CLI does.
            std::fs::read(path.parent().unwrap().join(name)).map_err(|e| e.to_string())
        })
        .unwrap();
        let lm = &model.linear;
        for o in 0..lm.outputs().len() {
            for i in 0..lm.inputs().len() {
                compare(
                    lm,
                    o,
                    i,
                    &format!("{}: output {o}, input {i}", path.display()),
                );
            }
        }
    }
}

/// The benchmark-like gearbox with proportional damping (C = αM + βK, 2 % at about 15 Hz and
/// 2.5 kHz): `modes` takes the symmetric path (its off-diagonal modal damping is rounding,
/// accepted by the relative threshold), with the same roots as the general path to 1e-9
/// relative; the FRF's Auto choice equals the direct solve to 1e-9 of each channel's size (the channel's largest |H| over the sweep;
/// the sweep has points just above the lowest modes, where a pole's error shows first).
#[test]
fn proportional_gearbox_takes_the_symmetric_paths() {
    use aris::frf::{FrfOptions, FrfPlan, Method, Path};
    use aris::modes::{modes_with, ModesMethod, ModesOptions, ModesPath};
    // ζ(ω) = α/(2ω) + βω/2 = 2 % at ω₁ = 2π·15 and ω₂ = 2π·2500.
    let (w1, w2) = (std::f64::consts::TAU * 15.0, std::f64::consts::TAU * 2500.0);
    let beta = 2.0 * 0.02 / (w1 + w2);
    let alpha = beta * w1 * w2;
    for n in [24, 60] {
        let lm = gearbox(n, Some((alpha, beta)));
        let auto = modes_with(&lm, &ModesOptions::default()).unwrap();
        assert_eq!(auto.method, ModesPath::Symmetric, "n = {n}");
        let general = modes_with(
            &lm,
            &ModesOptions {
                vectors: false,
                method: ModesMethod::General,
            },
        )
        .unwrap();
        assert_eq!(auto.modes.len(), general.modes.len());
        for (a, g) in auto.modes.iter().zip(&general.modes) {
            let err = (a.eigenvalue - g.eigenvalue).norm() / g.eigenvalue.norm();
            assert!(err < 1e-9, "n = {n}: {} vs {}", a.eigenvalue, g.eigenvalue);
        }
        let outs: Vec<usize> = (0..lm.outputs().len()).collect();
        let pairs: Vec<(usize, usize)> = outs.iter().map(|&o| (o, 0)).collect();
        let mut hz: Vec<f64> = (0..40).map(|k| 1.0 + 50.0 * k as f64).collect();
        for m in auto.modes.iter().take(10) {
            hz.push(1.0001 * m.frequency_hz);
        }
        hz.sort_by(f64::total_cmp);
        // The proportional form is built here, but its residues at the lowest (suspension)
        // cluster are ~6e-10 off (shapes resolved to ε·max ω²/gap), past the set-up check's
        // 3e-10: whichever path the check lets through must equal the direct solve.
        let plan = FrfPlan::new(&lm, &pairs, &FrfOptions::default()).unwrap();
        let modal = plan.eval(&hz).unwrap();
        let _ = Path::Modal;
        let direct = aris::frf::frequency_response_with(
            &lm,
            &pairs,
            &hz,
            &FrfOptions {
                method: Method::Direct,
                ..FrfOptions::default()
            },
        )
        .unwrap();
        let mut worst = 0.0_f64;
        for (cm, cd) in modal.channels.iter().zip(&direct.channels) {
            let scale = cd.values.iter().map(|v| v.norm()).fold(0.0, f64::max);
            for (a, b) in cm.values.iter().zip(&cd.values) {
                worst = worst.max((a - b).norm() / scale);
            }
        }
        eprintln!("n = {n}: {}; worst {worst:.2e}", modal.method.reason);
        assert!(worst <= 1e-9, "n = {n}: {worst:.2e}");
    }
}
