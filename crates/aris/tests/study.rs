//! Studies against independent references: the hand-edited file through `tune`, the paper's
//! closed forms, `frequency_response` at the harmonics of each rpm.

use aris::config::Model;
use aris::metrics::{Metric, MetricOptions};
use aris::params::ParameterSpace;
use aris::study::{sweep, Axis, Spacing};

fn example(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/../../examples/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// The file with the value of `key = ...` in table `[table]` replaced, as a user would edit it.
fn edited(src: &str, key: &str, value: f64) -> String {
    let mut done = false;
    src.lines()
        .map(|l| {
            if !done && l.trim_start().starts_with(&format!("{key} ")) {
                done = true;
                format!("{key} = {value:?}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn sweep_of_the_pendulum_mass_equals_tune_of_the_edited_file_and_eq_2_and_5() {
    for file in ["braun1980-mechanical.toml", "braun1980-hydraulic.toml"] {
        let src = example(file);
        let space = ParameterSpace::from_toml(&src).unwrap();
        let base = space.base();
        let metrics = [
            Metric::parse("antiresonance_hz", base).unwrap(),
            Metric::parse("antiresonance_undamped_hz", base).unwrap(),
        ];
        let p = space.index("isolator.m_d").unwrap();
        let values = Spacing::Linear {
            from: 1.1,
            to: 1.5,
            points: 41,
        }
        .values()
        .unwrap();
        let r = sweep(
            &space,
            &[Axis {
                parameter: p,
                values: values.clone(),
            }],
            &metrics,
            &MetricOptions::default(),
            &|_| {},
        )
        .unwrap();
        assert_eq!(r.rows.len(), 41);
        for (row, &m_d) in r.rows.iter().zip(&values) {
            let got = row.metrics.as_ref().unwrap();
            let model = Model::from_toml(&edited(&src, "m_d", m_d)).unwrap();
            let t = &aris::tuning::tune(&model, None).unwrap()[0];
            // The same computation on the same model: agreement to rounding.
            assert!(rel(got[0], t.model_hz().unwrap()) < 1e-9, "{file} {m_d}");
            // Eq. (2) / (5), exact: the undamped model's zero (tested to 1e-9 in tuning.rs).
            let eq = t.closed_form.exact_hz[0];
            assert!(rel(got[1], eq) < 1e-9, "{file} {m_d}: {} vs {eq}", got[1]);
        }
    }
}

#[test]
fn a_range_crossing_a_physical_limit_is_refused_before_any_design_runs() {
    let space = ParameterSpace::from_toml(&example("braun1980-mechanical.toml")).unwrap();
    let m = [Metric::parse("antiresonance_hz", space.base()).unwrap()];
    // R_D / e = 9.6 with e = 0.06: e from 0.01 to 1 crosses R_D/e = 1 (e = 0.576).
    let e = space.index("isolator.e").unwrap();
    let values = Spacing::Linear {
        from: 0.01,
        to: 1.0,
        points: 5,
    }
    .values()
    .unwrap();
    let err = sweep(
        &space,
        &[Axis {
            parameter: e,
            values,
        }],
        &m,
        &MetricOptions::default(),
        &|_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("isolator.e") && err.contains("ratio"), "{err}");
}

#[test]
fn rows_are_in_design_order_at_any_thread_count() {
    let space = ParameterSpace::from_toml(&example("braun1980-hydraulic.toml")).unwrap();
    let m = [Metric::parse("antiresonance_hz", space.base()).unwrap()];
    let axes = [
        Axis {
            parameter: space.index("isolator.m_d").unwrap(),
            values: vec![1.2, 1.3, 1.4],
        },
        Axis {
            parameter: space.index("isolator.k_d").unwrap(),
            values: vec![1.4e6, 1.5e6],
        },
    ];
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| sweep(&space, &axes, &m, &MetricOptions::default(), &|_| {}).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a, b);
    assert_eq!(a.rows[1].parameters, vec![1.2, 1.5e6]);
    assert_eq!(a.rows[2].parameters, vec![1.3, 1.4e6]);
}

#[test]
fn monte_carlo_is_bit_identical_at_1_and_2_threads_and_matches_first_order_propagation() {
    use aris::montecarlo::{monte_carlo, Distribution, Sampling};
    let space = ParameterSpace::from_toml(&example("braun1980-hydraulic.toml")).unwrap();
    let m = [Metric::parse("antiresonance_undamped_hz", space.base()).unwrap()];
    let p = space.index("isolator.m_d").unwrap();
    let m_d = space.parameters()[p].value;
    // σ = 0.1 % of M_D: first order is exact to O(σ²) = 1e-6 relative.
    let sigma = 1e-3 * m_d;
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                monte_carlo(
                    &space,
                    &[(p, Distribution::Normal { mean: m_d, sigma })],
                    &m,
                    &[],
                    2000,
                    42,
                    Sampling::LatinHypercube,
                    &MetricOptions::default(),
                    &|_| {},
                )
                .unwrap()
            })
    };
    let (a, b) = (run(1), run(2));
    // Bit-identical: every sample's parameters and metrics.
    assert_eq!(a.samples, b.samples);
    // f_a ∝ M_D^(−1/2) exactly by Eq. (5) (the undamped model equals it to 1e-9), so to first
    // order mean f_a = f_a(M_D) and std f_a = f_a/2 · σ/M_D.
    let f0 = aris::tuning::tune(space.base(), None).unwrap()[0]
        .closed_form
        .exact_hz[0];
    let s = &a.summaries[0];
    let std1 = 0.5 * f0 * sigma / m_d;
    assert!(rel(s.mean, f0) < 1e-5, "{} vs {f0}", s.mean);
    // The sample std of 2000 Latin-hypercube draws is within a few 0.1 % of σ.
    assert!(rel(s.std, std1) < 1e-2, "{} vs {std1}", s.std);
}

#[test]
fn rpm_robustness_equals_the_frequency_response_at_the_harmonics_of_each_rpm() {
    let model = Model::from_toml(&example("five-axis-system.toml")).unwrap();
    let r = aris::robustness::rpm_robustness(&model, Some(2), 360.0, 400.0, 9, 0.9).unwrap();
    let lm = &model.linear;
    let o = lm.output_index("fuselage_fz").unwrap();
    let i = lm.input_index("hub_fz").unwrap();
    let aris::config::Kind::System(sys) = &model.kind else {
        panic!()
    };
    let rigid = sys.rigid_model().unwrap();
    let (ro, ri) = (
        rigid.output_index("fuselage_fz").unwrap(),
        rigid.input_index("hub_fz").unwrap(),
    );
    for h in &r.harmonics {
        let f: Vec<f64> = r.rpm.iter().map(|x| h.multiple as f64 * x / 60.0).collect();
        let t = aris::frf::frequency_response(lm, &[(o, i)], &f).unwrap();
        let tr = aris::frf::frequency_response(&rigid, &[(ro, ri)], &f).unwrap();
        for k in 0..f.len() {
            let (tv, rv) = (
                t.channels[0].values[k].norm(),
                tr.channels[0].values[k].norm(),
            );
            assert!(rel(h.transmissibility[k], tv) < 1e-12);
            assert!((h.isolation_efficiency[k] - (1.0 - tv / rv)).abs() < 1e-12);
        }
        let worst = h
            .isolation_efficiency
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        assert_eq!(h.worst.1, worst);
    }
}

/// S by central differences of the assembled model's undamped zero (the metric itself, not
/// the closed form), step ±1e-4 in ln p: truncation O(h²) ≈ 1e-8, rounding of the zeros
/// (≈ 1e-12 relative) over 2h ≈ 5e-9.
fn central(space: &ParameterSpace, metric: &Metric, i: usize) -> f64 {
    let h = 1e-4;
    let p = space.parameters()[i].value;
    let f = |x: f64| {
        let m = space.model_with(&[(i, x)]).unwrap();
        aris::metrics::evaluate(&m, std::slice::from_ref(metric), &MetricOptions::default())
            .unwrap()[0]
    };
    (f(p * (1.0 + h)).ln() - f(p * (1.0 - h)).ln()) / ((1.0 + h).ln() - (1.0 - h).ln())
}

fn random_design(src: &str, prefix: &str, seed: u64) -> ParameterSpace {
    use rand::{RngCore, SeedableRng};
    let base = ParameterSpace::from_toml(src).unwrap();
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

#[test]
fn sensitivities_equal_central_differences_and_minus_one_half_for_the_pendulum_mass() {
    use aris::sensitivity::sensitivities;
    let cases = [
        (
            "braun1980-hydraulic.toml",
            "isolator.",
            "antiresonance_undamped_hz",
        ),
        (
            "braun1980-mechanical.toml",
            "isolator.",
            "antiresonance_undamped_hz",
        ),
        (
            "five-axis-system.toml",
            "isolator.front_left.",
            "antiresonance_undamped_hz.front_left",
        ),
    ];
    for (file, prefix, metric) in cases {
        for seed in 0..3u64 {
            let src = example(file);
            let space = random_design(&src, prefix, seed);
            let m = Metric::parse(metric, space.base()).unwrap();
            let all: Vec<usize> = (0..space.parameters().len()).collect();
            let s = sensitivities(&space, &m, &all).unwrap();
            for (path, exact) in &s.ranked {
                let i = space.index(path).unwrap();
                if space.parameters()[i].value == 0.0 {
                    continue;
                }
                let cd = central(&space, &m, i);
                assert!(
                    (exact - cd).abs() <= 1e-6 * exact.abs() + 1e-8,
                    "{file} seed {seed} {path}: exact {exact} vs central {cd}"
                );
            }
        }
    }
}

#[test]
fn the_pendulum_mass_moves_the_tuning_as_its_inverse_square_root() {
    use aris::sensitivity::sensitivities;
    // Eq. (5): ω_a² = C / M_D with C free of M_D, so S = −1/2 for any k_v; Eq. (2) without bar
    // inertia (I_D = 0: a = 0, b ∝ M_D) likewise. Dual numbers give it to rounding (4 ulp).
    let hyd = ParameterSpace::from_toml(&example("braun1980-hydraulic.toml")).unwrap();
    let mech = ParameterSpace::from_toml(&example("braun1980-mechanical.toml")).unwrap();
    let i_d = mech.index("isolator.i_d").unwrap();
    let mech = mech.with_values(&[(i_d, 0.0)]).unwrap();
    for space in [hyd, mech] {
        let m = Metric::parse("antiresonance_undamped_hz", space.base()).unwrap();
        let p = space.index("isolator.m_d").unwrap();
        let s = sensitivities(&space, &m, &[p]).unwrap();
        assert!(
            (s.ranked[0].1 + 0.5).abs() < 4.0 * f64::EPSILON,
            "{}",
            s.ranked[0].1
        );
    }
}

#[test]
fn a_sweep_file_takes_requirements_and_sweeps_their_metrics() {
    use aris::study_file::{Plan, StudyFile};
    let space = ParameterSpace::from_toml(&example("braun1980-hydraulic.toml"))
        .unwrap()
        .with_rotor_if_missing(4, 383.0)
        .unwrap();
    let sf = StudyFile::from_toml(
        "kind = \"sweep\"\nmetrics = [\"antiresonance_hz\"]\nrequirements = [\"isolation_efficiency.4P >= 0.95\"]\n\
         [[parameter]]\npath = \"isolator.m_d\"\nvalues = [1.3, 1.4]\n",
    )
    .unwrap();
    match sf.plan(&space).unwrap() {
        Plan::Sweep {
            metrics,
            requirements,
            ..
        } => {
            let names: Vec<String> = metrics.iter().map(|m| m.name()).collect();
            assert_eq!(names, ["antiresonance_hz", "isolation_efficiency.4P"]);
            assert_eq!(requirements.len(), 1);
            assert!(requirements[0].at_least && requirements[0].limit == 0.95);
        }
        other => panic!("not a sweep: {other:?}"),
    }
    // Still refused where it has no meaning.
    let sf = StudyFile::from_toml(
        "kind = \"sensitivity\"\nmetrics = [\"antiresonance_undamped_hz\"]\nrequirements = [\"antiresonance_hz >= 1\"]\n",
    )
    .unwrap();
    let e = sf.plan(&space).unwrap_err().to_string();
    assert!(
        e.contains("requirements") && e.contains("monte_carlo or sweep"),
        "{e}"
    );
}

#[test]
fn band_responses_equal_the_frequency_response_of_each_edited_file_at_1_and_2_threads() {
    use aris::frf::{frequency_response, Method, C64};
    use aris::study::band_responses;
    let src = example("braun1980-hydraulic.toml");
    let space = ParameterSpace::from_toml(&src).unwrap();
    let (p, q) = (
        space.index("isolator.m_d").unwrap(),
        space.index("isolator.k_d").unwrap(),
    );
    // Six designs; the last one's m_d = -1 cannot be described by the file: its row says so.
    let designs = [
        (1.2, 1.5e6),
        (1.27, 1.5508e6),
        (1.3, 1.6e6),
        (1.4, 1.45e6),
        (1.35, 1.7e6),
        (-1.0, 1.5e6),
    ];
    let design = |i: usize| vec![(p, designs[i].0), (q, designs[i].1)];
    let freqs: Vec<f64> = (0..203).map(|k| 5.0 + 0.27 * k as f64).collect();
    let run = |threads: usize, method: Method| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                band_responses(
                    &space,
                    designs.len(),
                    &design,
                    "transmissibility",
                    "f_r",
                    &freqs,
                    method,
                    &|i, h: &[C64]| (i, h.to_vec()),
                    &|_| {},
                )
                .unwrap()
            })
    };
    let (a, b) = (run(1, Method::Auto), run(2, Method::Auto));
    assert_eq!(a, b, "bit-identical at 1 and 2 threads");
    let direct = run(2, Method::Direct);
    for (i, &(m_d, k_d)) in designs.iter().enumerate() {
        if m_d < 0.0 {
            let e = a[i].as_ref().unwrap_err();
            assert!(e.contains("isolator.m_d"), "{e}");
            continue;
        }
        // The reference: the file edited by hand, parsed, and its frequency response (the
        // same Auto path: bit for bit).
        let text = edited(&edited(&src, "m_d", m_d), "k_d", k_d);
        let model = Model::from_toml(&text).unwrap();
        let lm = &model.linear;
        let pair = (
            lm.output_index("transmissibility").unwrap(),
            lm.input_index("f_r").unwrap(),
        );
        let h = frequency_response(lm, &[pair], &freqs).unwrap();
        let (j, got) = a[i].as_ref().unwrap();
        assert_eq!(*j, i);
        assert_eq!(got, &h.channels[0].values, "design {i}");
        // The direct reference path agrees to 1e-9 of the curve's largest |T| (engine promise).
        let scale = got.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let d = &direct[i].as_ref().unwrap().1;
        let err = got
            .iter()
            .zip(d)
            .map(|(x, y)| (x - y).norm())
            .fold(0.0, f64::max);
        assert!(err <= 1e-9 * scale, "design {i}: {err:e} of {scale:e}");
    }
}

#[test]
fn monte_carlo_in_chunks_is_bit_identical_to_the_whole_study() {
    // How aris.dask splits a study: samples a..b evaluated alone, concatenated, then put
    // together; reference: the one-call study with the same seed (plain and Latin hypercube).
    use aris::montecarlo::{
        monte_carlo, monte_carlo_from_samples, monte_carlo_samples, Distribution, Requirement,
        Sampling,
    };
    let space = ParameterSpace::from_toml(&example("braun1980-hydraulic.toml")).unwrap();
    let m = [Metric::parse("antiresonance_hz", space.base()).unwrap()];
    let req = [Requirement::parse("antiresonance_hz <= 27.2", space.base()).unwrap()];
    let p = space.index("isolator.m_d").unwrap();
    let m_d = space.parameters()[p].value;
    let params = [(
        p,
        Distribution::Normal {
            mean: m_d,
            sigma: 0.01 * m_d,
        },
    )];
    let opts = MetricOptions::default();
    for sampling in [Sampling::Plain, Sampling::LatinHypercube] {
        let whole =
            monte_carlo(&space, &params, &m, &req, 37, 5, sampling, &opts, &|_| {}).unwrap();
        let mut parts = Vec::new();
        for r in [0..10, 10..11, 11..11, 11..37] {
            parts.extend(
                monte_carlo_samples(
                    &space,
                    &params,
                    &m,
                    &req,
                    37,
                    5,
                    sampling,
                    r,
                    &opts,
                    &|_| {},
                )
                .unwrap(),
            );
        }
        let joined = monte_carlo_from_samples(&space, &params, &m, &req, parts).unwrap();
        assert_eq!(joined, whole);
        assert!(whole.yield_fraction > 0.0 && whole.yield_fraction < 1.0);
    }
    // A range outside the study is refused, not truncated.
    assert!(monte_carlo_samples(
        &space,
        &params,
        &m,
        &req,
        37,
        5,
        Sampling::Plain,
        30..38,
        &opts,
        &|_| {}
    )
    .is_err());
}
