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
