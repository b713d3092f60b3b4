//! Exact sensitivities and tangents against independent references: central differences of
//! the metrics and of the assembled matrices (Richardson-extrapolated), Eq. (2)/(5) with dual
//! numbers.

use aris::config::Model;
use aris::metrics::{Metric, MetricOptions};
use aris::params::ParameterSpace;
use aris::sensitivity::{antiresonance_by_implicit_function, sensitivities, tangents};

fn example(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/../../examples/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

fn zeta_paths(space: &ParameterSpace) -> Vec<String> {
    space
        .parameters()
        .iter()
        .filter(|p| p.path.ends_with(".zeta_tot"))
        .map(|p| p.path.clone())
        .collect()
}

/// A random design: every isolator value under `prefix` scaled by e^u, u uniform in ±0.3.
fn random_design(base: &ParameterSpace, prefix: &str, seed: u64) -> ParameterSpace {
    use rand::{RngCore, SeedableRng};
    let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(seed);
    let changes: Vec<(usize, f64)> = base
        .parameters()
        .iter()
        .enumerate()
        .filter(|(_, p)| p.path.starts_with(prefix) && !p.path.ends_with("zeta_tot"))
        .map(|(i, p)| {
            let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            (i, p.value * (0.6 * u - 0.3).exp())
        })
        .collect();
    base.with_values(&changes).unwrap()
}

/// S = (dv/d ln p)/v by central differences in ln p, Richardson-extrapolated:
/// `(4 D(h) − D(2h)) / 3` has a truncation error O(h⁴). `h` per metric (see the caller).
/// (On v, not ln v: an isolation efficiency may be negative.)
fn central(space: &ParameterSpace, metric: &Metric, i: usize, h: f64) -> f64 {
    let p = space.parameters()[i].value;
    let f = |x: f64| {
        let m = space.model_with(&[(i, p * x.exp())]).unwrap();
        aris::metrics::evaluate(&m, std::slice::from_ref(metric), &MetricOptions::default())
            .unwrap()[0]
    };
    let d = |h: f64| (f(h) - f(-h)) / (2.0 * h);
    (4.0 * d(h) - d(2.0 * h)) / 3.0 / f(0.0)
}

/// Every metric of a rig file with a rotor, and the central-difference step in ln p and the
/// absolute floor of the comparison for each. The metrics evaluate to ~1e-13 relative (direct
/// solve, polished zeros): h = 1e-3 gives round-off ~1e-10 and truncation h⁴ ~ 1e-12. The
/// mechanical rig's stiff bearings (k_F = 2e8 N/m beside k_D = 6e6 N/m) make its responses
/// noisier, ~3e-11 relative (measured: the central difference of S(c_air) of
/// `transmissibility.4P` wanders by 1.5e-8 at h = 1e-3 and settles on the exact value to 1e-10
/// at h = 1e-2): h = 3e-3 for it (noise ~1e-9 there; truncation h⁴ ~ 1e-10 times the scale of
/// the fastest values, the lever's) and the absolute floor 3e-8 in S (in % per %, far below
/// any use). The
/// resonance frequency comes from a golden-section search stopped at 1e-9 relative: h = 1e-2
/// makes that noise ~1e-7 (truncation h⁴ ~ 1e-8), and the floor 2e-6 covers it.
fn rig_metrics(model: &Model) -> Vec<(Metric, f64, f64)> {
    let mechanical = matches!(
        &model.kind,
        aris::config::Kind::Rig(r) if matches!(r.isolator, aris::isolator::Isolator::Mechanical(_))
    );
    let h = if mechanical { 3e-3 } else { 1e-3 };
    let mut names = vec![
        "antiresonance_hz",
        "antiresonance_undamped_hz",
        "peak_transmissibility",
        "transmissibility.4P",
        "isolation_efficiency.4P",
        "stroke_mm_per_kn",
        "worst_isolation_over_rpm",
        "frf:acc_f@20",
    ];
    if matches!(
        &model.kind,
        aris::config::Kind::Rig(r) if matches!(r.isolator, aris::isolator::Isolator::Hydraulic(_))
    ) {
        names.push("pressure_bar_per_kn");
    }
    let mut out: Vec<(Metric, f64, f64)> = names
        .into_iter()
        .map(|n| (Metric::parse(n, model).unwrap(), h, 3e-8))
        .collect();
    out.push((Metric::parse("resonance_hz", model).unwrap(), 1e-2, 2e-6));
    out
}

#[test]
fn every_rig_metric_sensitivity_equals_central_differences() {
    for file in ["braun1980-hydraulic.toml", "braun1980-mechanical.toml"] {
        let base = ParameterSpace::from_toml(&example(file))
            .unwrap()
            .with_rotor_if_missing(4, 383.0)
            .unwrap();
        for seed in [None, Some(7u64)] {
            let space = match seed {
                None => base.clone(),
                Some(s) => random_design(&base, "isolator.", s),
            };
            let all: Vec<usize> = (0..space.parameters().len())
                .filter(|&i| space.parameters()[i].value != 0.0)
                .collect();
            for (metric, h, floor) in rig_metrics(space.base()) {
                let s = sensitivities(&space, &metric, &all).unwrap();
                for (path, exact) in &s.ranked {
                    let i = space.index(path).unwrap();
                    // A metric that moves fast (|S| ≫ 1, e.g. a harmonic near the notch)
                    // varies on a scale 1/|S| in ln p: the step shrinks with it.
                    let cd = central(&space, &metric, i, h / exact.abs().max(1.0));
                    assert!(
                        (exact - cd).abs() <= 1e-6 * exact.abs() + floor,
                        "{file} {seed:?} {} / {path}: exact {exact:e} vs central {cd:e}",
                        metric.name()
                    );
                }
            }
        }
    }
}

#[test]
fn tangent_matrices_equal_central_differences_of_the_assembled_matrices() {
    // The dual-number tangent's values are the f64 model's (1e-14: the same sums in another
    // order) and its derivatives the central differences of `LinearModel::assemble` (step
    // h = 1e-3 relative, Richardson: truncation O(h⁴) ≈ 1e-12; round-off: an entry of size
    // max|A| loses ε·max|A| per evaluation, ≈ 2ε·max|A|/(h p) in the difference quotient, so
    // the bound is 1e-8 of the derivative plus 10 ε max|A| / (h p)).
    let mut files: Vec<(String, ParameterSpace)> =
        ["braun1980-hydraulic.toml", "braun1980-mechanical.toml"]
            .into_iter()
            .map(|f| {
                (
                    f.to_string(),
                    ParameterSpace::from_toml(&example(f)).unwrap(),
                )
            })
            .collect();
    // The nodal builder's tangent (systems): masses, modes, isolators, hinges, zeta_tot
    // through c_D = 2ζ√(k_tot M_gearbox).
    files.extend(five_axis_designs());
    for (file, space) in &files {
        let zeta = zeta_paths(space);
        let a0 = space.base().linear.assemble();
        let system = file.starts_with("five");
        for (i, p) in space.parameters().iter().enumerate() {
            if p.value == 0.0
                || p.path == "rotor.rpm"
                || (system && !system_parameters(space).contains(&i))
            {
                continue;
            }
            let t = tangents(space.base(), &zeta, &p.path).unwrap().model;
            let pairs = [
                (&t.m, &t.dm, &a0.m, 'M'),
                (&t.c, &t.dc, &a0.c, 'C'),
                (&t.k, &t.dk, &a0.k, 'K'),
                (&t.g, &t.dg, &a0.g, 'G'),
            ];
            let h = 1e-3 * p.value;
            let at = |x: f64| space.model_with(&[(i, x)]).unwrap().linear.assemble();
            let (p1, m1, p2, m2) = (
                at(p.value + h),
                at(p.value - h),
                at(p.value + 2.0 * h),
                at(p.value - 2.0 * h),
            );
            for (j, (v, dv, v0, name)) in pairs.into_iter().enumerate() {
                // `LinearModel::assemble` gives each constraint row at unit length; the
                // tangent's bordered solve takes the rows as written (a scale only).
                let v = &if name == 'G' {
                    let mut g = v.clone();
                    for mut r in g.row_iter_mut() {
                        let n = r.norm();
                        r /= n;
                    }
                    g
                } else {
                    v.clone()
                };
                let scale = v0.amax().max(1e-300);
                assert!(
                    (v - v0).amax() <= 1e-14 * scale,
                    "{file} {}: {name} differs",
                    p.path
                );
                let pick = |a: &aris::system::Assembled| match j {
                    0 => a.m.clone(),
                    1 => a.c.clone(),
                    2 => a.k.clone(),
                    _ => a.g.clone(),
                };
                let d1 = (pick(&p1) - pick(&m1)) / (2.0 * h);
                let d2 = (pick(&p2) - pick(&m2)) / (4.0 * h);
                let cd = (d1 * 4.0 - d2) / 3.0;
                let dscale = cd.amax().max(dv.amax());
                let round_off = 10.0 * f64::EPSILON * scale / h;
                assert!(
                    (dv - &cd).amax() <= 1e-8 * dscale + round_off,
                    "{file} {}: d{name}/dp {dv} vs central {cd}",
                    p.path
                );
            }
        }
    }
}

#[test]
fn the_undamped_zero_by_the_implicit_function_theorem_equals_eq_2_and_5_with_dual_numbers() {
    // Two independent routes: the assembled undamped model's zero (bordered solve) and the
    // paper's closed form with dual numbers. The zero is polished to ~1e-13: 1e-9 relative.
    for file in ["braun1980-hydraulic.toml", "braun1980-mechanical.toml"] {
        for seed in 0..3u64 {
            let space = random_design(
                &ParameterSpace::from_toml(&example(file)).unwrap(),
                "isolator.",
                seed,
            );
            let zeta = zeta_paths(&space);
            let m = Metric::parse("antiresonance_undamped_hz", space.base()).unwrap();
            let all: Vec<usize> = (0..space.parameters().len()).collect();
            let s = sensitivities(&space, &m, &all).unwrap();
            for (path, by_equation) in &s.ranked {
                let p = space.parameters()[space.index(path).unwrap()].value;
                let d = antiresonance_by_implicit_function(space.base(), &zeta, None, true, path)
                    .unwrap();
                let by_zero = p * d / s.value;
                assert!(
                    (by_zero - by_equation).abs() <= 1e-9 * by_equation.abs() + 1e-10,
                    "{file} seed {seed} {path}: zero {by_zero:e} vs Eq. {by_equation:e}"
                );
            }
        }
    }
}

#[test]
fn five_axis_system_antiresonances_and_rpm_sensitivities_equal_central_differences() {
    let space = ParameterSpace::from_toml(&example("five-axis-system.toml")).unwrap();
    let space = random_design(&space, "isolator.front_left.", 3);
    let all: Vec<usize> = (0..space.parameters().len())
        .filter(|&i| space.parameters()[i].value != 0.0)
        .collect();
    let m = Metric::parse("antiresonance_hz.front_left", space.base()).unwrap();
    let s = sensitivities(&space, &m, &all).unwrap();
    assert!(s.ranked[0].1.abs() > 0.1, "{:?}", s.ranked[0]);
    for (path, exact) in &s.ranked {
        let cd = central(&space, &m, space.index(path).unwrap(), 1e-3);
        assert!(
            (exact - cd).abs() <= 1e-6 * exact.abs() + 1e-9,
            "{path}: exact {exact:e} vs central {cd:e}"
        );
    }
    if space.base().rotor.is_some() {
        // 4P sits near the notch (relative width ~2ζ = 0.004): the step must be far smaller,
        // h = 1e-5 (truncation h⁴ negligible, round-off ~1e-13/h = 1e-8).
        let rpm = space.index("rotor.rpm").unwrap();
        for name in [
            "isolation.fz.4P",
            "transmissibility.fz.4P",
            "worst_isolation_over_rpm.fz",
        ] {
            let m = Metric::parse(name, space.base()).unwrap();
            let exact = sensitivities(&space, &m, &[rpm]).unwrap().ranked[0].1;
            let cd = central(&space, &m, rpm, 1e-5);
            assert!(
                (exact - cd).abs() <= 1e-6 * exact.abs() + 1e-7,
                "{name}: exact {exact:e} vs central {cd:e}"
            );
        }
    }
}

/// The five-axis system (rigid fuselage, with stiff quasi-hinges written on `front_left` so
/// that the hinge values are parameters too) and its elastic variant (fuselage modes), each
/// with `front_left` detuned (a tuned system isolates perfectly: |T| = 0 has no derivative of
/// its magnitude).
fn five_axis_designs() -> Vec<(String, ParameterSpace)> {
    let rigid = example("five-axis-system.toml").replacen(
        "name = \"front_left\"\n",
        "name = \"front_left\"\nhinge_lateral_stiffness = 2.0e5\nhinge_bending_stiffness = 300.0\n",
        1,
    );
    assert!(rigid.contains("hinge_bending_stiffness = 300.0"));
    [
        ("five-axis-system.toml + hinges", rigid),
        (
            "five-axis-system-elastic.toml",
            example("five-axis-system-elastic.toml"),
        ),
    ]
    .into_iter()
    .map(|(name, text)| {
        let space = ParameterSpace::from_toml(&text).unwrap();
        (
            name.to_string(),
            random_design(&space, "isolator.front_left.", 5),
        )
    })
    .collect()
}

/// Parameters of the system tests: the masses, the fuselage modes' values, every value of one
/// hydraulic (`front_left`, with its hinges) and one mechanical (`lateral`) isolator.
fn system_parameters(space: &ParameterSpace) -> Vec<usize> {
    (0..space.parameters().len())
        .filter(|&i| {
            let p = &space.parameters()[i];
            p.value != 0.0
                && [
                    "gearbox.",
                    "fuselage.",
                    "isolator.front_left.",
                    "isolator.lateral.",
                ]
                .iter()
                .any(|q| p.path.starts_with(q))
        })
        .collect()
}

#[test]
fn five_axis_system_per_axis_sensitivities_to_nodal_values_equal_central_differences() {
    // Step h = 3e-3 in ln p (Richardson), from a scan of h = 3e-2 … 1e-4 on these designs:
    // the per-axis metrics carry ~1e-10 relative noise (a cross-axis response such as
    // `transmissibility.my` is a small difference of the isolators' forces; a damping ratio
    // moves it by 1e-4 % per %), i.e. ~1e-10/h ≈ 3e-8 absolute in S, and the truncation
    // (h⁴ times the notch's scale) is ≤ 5e-8 relative at 3e-3 (smaller steps are noisier:
    // 1e-3 gave 1.3e-7 off for a zeta_tot, 1e-4 up to 2e-6). Tolerance: 1e-6 relative (the
    // issue's) plus 1e-7 absolute in S (% per %) for that noise. A fuselage mode's frequency
    // moves the response on the scale of its distance to 4P (mode 3 of the elastic file sits
    // at 27 Hz, 5 % above 25.5 Hz: truncation 2e-5 relative at 3e-3), so its step is 3e-4
    // (there: 1e-8 relative; noise ≤ 5e-8 absolute in S).
    for (file, space) in five_axis_designs() {
        let params = system_parameters(&space);
        let names: Vec<String> = space.parameters().iter().map(|p| p.path.clone()).collect();
        assert!(names.iter().any(|p| p == "gearbox.mass"));
        for name in [
            "isolation.fz.4P",
            "transmissibility.my.4P",
            "worst_isolation_over_rpm.fz",
        ] {
            let m = Metric::parse(name, space.base()).unwrap();
            let s = sensitivities(&space, &m, &params).unwrap();
            assert!(
                s.ranked[0].1.abs() > 1e-3,
                "{file} {name}: {:?}",
                s.ranked[0]
            );
            for (path, exact) in &s.ranked {
                let i = space.index(path).unwrap();
                let h = if path.ends_with(".frequency_hz") {
                    3e-4
                } else {
                    3e-3
                };
                let cd = central(&space, &m, i, h);
                assert!(
                    (exact - cd).abs() <= 1e-6 * exact.abs() + 1e-7,
                    "{file} {name} / {path}: exact {exact:e} vs central {cd:e}"
                );
            }
        }
    }
}

#[test]
fn a_generic_file_s_element_values_equal_central_differences() {
    let space = ParameterSpace::from_toml(&example("two-dof-absorber.toml")).unwrap();
    let all: Vec<usize> = (0..space.parameters().len()).collect();
    for name in ["frf:x1@3", "frf:a2@8", "frf:absorber_force@4"] {
        let m = Metric::parse(name, space.base()).unwrap();
        let s = sensitivities(&space, &m, &all).unwrap();
        for (path, exact) in &s.ranked {
            let cd = central(&space, &m, space.index(path).unwrap(), 1e-3);
            assert!(
                (exact - cd).abs() <= 1e-6 * exact.abs() + 1e-9,
                "{name} / {path}: exact {exact:e} vs central {cd:e}"
            );
        }
    }
}

/// Two-frequency isolators (examples/two-frequency-hydraulic.toml): Eq. (2)/(5) describe the
/// isolator without its stages, so the undamped antiresonance's S must come from the model's
/// own zero. Checked against (a) Richardson central differences of the model's zero (1e-6),
/// and (b) dimensional homogeneity, independent of both: every zero of K − ω²M scales as
/// √(k/m), so the S of all masses sum to −1/2 and those of all stiffnesses to +1/2
/// (masses: m_d and the stage's m; the areas enter as a ratio, so S(a_p) + S(a_s) = 0).
#[test]
fn two_frequency_antiresonance_sensitivity_is_the_models_zero_not_eq5() {
    let space = ParameterSpace::from_toml(&example("two-frequency-hydraulic.toml")).unwrap();
    let model = space.base();
    let metric = Metric::parse("antiresonance_undamped_hz", model).unwrap();
    let all: Vec<usize> = (0..space.parameters().len())
        .filter(|&i| {
            let p = &space.parameters()[i].path;
            p.starts_with("isolator.") && !p.ends_with("zeta_tot")
        })
        .collect();
    let s = sensitivities(&space, &metric, &all).unwrap();
    let get = |path: &str| s.ranked.iter().find(|(p, _)| p == path).unwrap().1;
    for (j, &i) in all.iter().enumerate() {
        let path = &space.parameters()[i].path;
        let cd = central(&space, &metric, i, 1e-3);
        let exact = get(path);
        assert!(
            (exact - cd).abs() <= 1e-6 * cd.abs().max(1e-3),
            "{j}: {path}: exact {exact} vs central {cd}"
        );
    }
    let stage_m = get("isolator.stage.1.m");
    assert!(stage_m < -1e-2, "the stage mass moves the zero: {stage_m}");
    let masses = get("isolator.m_d") + stage_m;
    assert!((masses + 0.5).abs() < 1e-9, "Σ S(masses) = {masses}");
    let stiff: f64 = s
        .ranked
        .iter()
        .filter(|(p, _)| {
            let k = p.rsplit('.').next().unwrap();
            k.starts_with('k')
        })
        .map(|(_, v)| v)
        .sum();
    assert!((stiff - 0.5).abs() < 1e-9, "Σ S(stiffnesses) = {stiff}");
    assert!((get("isolator.a_p") + get("isolator.a_s")).abs() < 1e-9);
}
