//! `aris design` library: known optima against the closed forms (Eq. 2, Eq. 5), margins
//! against the metrics recomputed on the designed model, infeasible requirements and bad input.

use aris::config::{Kind, Model};
use aris::design::{design, Problem, Status};
use aris::design_file::DesignFile;
use aris::metrics::{evaluate, Metric, MetricOptions};
use aris::params::ParameterSpace;

const HYDRAULIC: &str = include_str!("../../../examples/braun1980-hydraulic.toml");
const MECHANICAL: &str = include_str!("../../../examples/braun1980-mechanical.toml");

fn run(model: &str, design_toml: &str) -> aris::design::DesignResult {
    let f = DesignFile::from_toml(design_toml).unwrap();
    let p = Problem::new(&f, ParameterSpace::from_toml(model).unwrap(), None, None).unwrap();
    design(&p, &|_| {}).unwrap()
}

fn problem_error(model: &str, design_toml: &str) -> aris::Error {
    let f = match DesignFile::from_toml(design_toml) {
        Ok(f) => f,
        Err(e) => return e,
    };
    Problem::new(&f, ParameterSpace::from_toml(model).unwrap(), None, None).unwrap_err()
}

/// The designed model: the file with the result's values set.
fn designed(model: &str, r: &aris::design::DesignResult, rotor: Option<(u32, f64)>) -> Model {
    let mut s = ParameterSpace::from_toml(model).unwrap();
    if let Some((b, rpm)) = rotor {
        s = s.with_rotor_if_missing(b, rpm).unwrap();
    }
    s.model_with(&r.changes).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

const MIN_MASS_HYDRAULIC: &str = r#"
objective = "min_isolator_mass"
[[variable]]
path = "isolator.m_d"
lower = 0.5
upper = 5.0
[[variable]]
path = "isolator.a_p"
lower = 5.0e-3
upper = 8.5e-3
[[requirement]]
kind = "antiresonance"
target_hz = 25.5
tolerance_hz = 0.01
"#;

/// Minimise M_D subject to f_a = target, Q_A = A_p/A_s in [5, 8.5]: M_D of Eq. (5) falls
/// with Q (k_tot grows only by Q²·2.8 kN/m against Q(Q−1)), so the optimum is Q's upper
/// bound and M_D is Eq. (5)'s mass there. Tolerance 1e-6: the bound is reached exactly by
/// the projection, M_D is the closed form itself; the model's undamped zero equals Eq. (5)
/// to 1e-9 (tests/tuning.rs).
#[test]
fn min_mass_hydraulic_sits_on_the_area_ratio_bound_with_eq5_mass() {
    let r = run(HYDRAULIC, MIN_MASS_HYDRAULIC);
    assert_eq!(r.status, Status::Converged, "{r:#?}");
    let ap = r
        .parameters
        .iter()
        .find(|p| p.path == "isolator.a_p")
        .unwrap();
    assert!(rel(ap.after, 8.5e-3) < 1e-6, "a_p = {}", ap.after);
    assert_eq!(ap.at_bound.as_deref(), Some("upper"));
    let md = r
        .parameters
        .iter()
        .find(|p| p.path == "isolator.m_d")
        .unwrap();
    assert!(md.eliminated);
    // Eq. (5) at the bound, computed on the hand-edited file.
    let edited = Model::from_toml(&HYDRAULIC.replace("a_p = 7.3e-3", "a_p = 8.5e-3")).unwrap();
    let Kind::Rig(rig) = &edited.kind else {
        panic!()
    };
    let eq5 = rig.isolator.pendulum_mass_for(25.5).unwrap().exact_kg;
    assert!(rel(md.after, eq5) < 1e-6, "{} vs Eq. 5 {eq5}", md.after);
    assert!(rel(r.objective_after, eq5) < 1e-6);
    // The equality holds on the model's zero; margins equal the metrics recomputed.
    let m = designed(HYDRAULIC, &r, None);
    let fa = evaluate(
        &m,
        &[Metric::Antiresonance {
            isolator: None,
            damped: false,
        }],
        &MetricOptions::default(),
    )
    .unwrap()[0];
    assert!((fa - 25.5).abs() < 1e-6 * 25.5, "{fa}");
    let c = &r.constraints[0];
    assert_eq!(c.after, fa);
    assert!(c.active && c.met);
}

/// The mechanical isolator: the lever ratio Q_R = R_D/e (key `r_d`, e fixed) in [8, 11];
/// M_D of Eq. (2) falls with Q_R, so the optimum is r_d's upper bound with Eq. (2)'s mass.
#[test]
fn min_mass_mechanical_sits_on_the_lever_ratio_bound_with_eq2_mass() {
    let r = run(
        MECHANICAL,
        r#"
objective = "min_isolator_mass"
[[variable]]
path = "isolator.m_d"
lower = 0.5
upper = 5.0
[[variable]]
path = "isolator.r_d"
lower = 0.48
upper = 0.66
scale = "linear"
[[requirement]]
kind = "antiresonance"
target_hz = 24.0
"#,
    );
    assert_eq!(r.status, Status::Converged, "{r:#?}");
    let rd = r
        .parameters
        .iter()
        .find(|p| p.path == "isolator.r_d")
        .unwrap();
    assert!(rel(rd.after, 0.66) < 1e-6, "r_d = {}", rd.after);
    let edited = Model::from_toml(&MECHANICAL.replace("r_d = 0.576", "r_d = 0.66")).unwrap();
    let Kind::Rig(rig) = &edited.kind else {
        panic!()
    };
    let eq2 = rig.isolator.pendulum_mass_for(24.0).unwrap().exact_kg;
    let md = r
        .parameters
        .iter()
        .find(|p| p.path == "isolator.m_d")
        .unwrap();
    assert!(rel(md.after, eq2) < 1e-6, "{} vs Eq. 2 {eq2}", md.after);
}

/// No k_d in [1e6, 2e6] N/m keeps 10 kN under 1 mm (it needs k_tot ≥ 1e7 N/m): infeasible,
/// named, with the best margin = 1 mm − 10 kN / k_tot(k_d = 2e6) (1e-6: the search reaches
/// the bound).
#[test]
fn an_unreachable_deflection_limit_is_infeasible_and_named() {
    let r = run(
        HYDRAULIC,
        r#"
objective = "min_peak_transmissibility"
[optimiser]
starts = 2
max_outer = 4
[[variable]]
path = "isolator.k_d"
lower = 1.0e6
upper = 2.0e6
[[requirement]]
kind = "static_deflection"
load_n = 10000.0
max_mm = 1.0
"#,
    );
    let Status::Infeasible {
        constraint,
        best_margin,
        ..
    } = &r.status
    else {
        panic!("{r:#?}")
    };
    assert!(constraint.contains("static_deflection"), "{constraint}");
    let edited = Model::from_toml(&HYDRAULIC.replace("k_d = 1.5508e6", "k_d = 2.0e6")).unwrap();
    let Kind::Rig(rig) = &edited.kind else {
        panic!()
    };
    let expect = 1.0 - 1e3 * 1e4 / rig.isolator.k_tot();
    assert!(
        (best_margin - expect).abs() < 1e-6,
        "{best_margin} vs {expect}"
    );
}

/// A resonance limit and a stroke limit with M_D not eliminated (the antiresonance a penalty
/// equality): every reported value equals the metric recomputed on the designed model
/// (1e-12 relative: the same computation on the same model).
#[test]
fn reported_margins_equal_the_metrics_of_the_designed_model() {
    let r = run(
        HYDRAULIC,
        r#"
objective = "min_isolator_mass"
[rotor]
blades = 4
rpm = 383.0
[optimiser]
starts = 1
[[variable]]
path = "isolator.a_p"
lower = 5.0e-3
upper = 9.0e-3
[[requirement]]
kind = "resonance_below"
fraction = 0.75
[[requirement]]
kind = "stroke"
max_mm_per_kn = 1.0
"#,
    );
    let m = designed(HYDRAULIC, &r, Some((4, 383.0)));
    let v = evaluate(
        &m,
        &[Metric::ResonanceHz { axis: None }, Metric::StrokeMmPerKn],
        &MetricOptions::default(),
    )
    .unwrap();
    assert!(rel(r.constraints[0].after, v[0]) < 1e-12);
    assert!(rel(r.constraints[1].after, v[1]) < 1e-12);
    assert!(
        (r.constraints[0].margin - (0.75 * 4.0 * 383.0 / 60.0 - v[0])).abs() < 1e-9,
        "{r:#?}"
    );
}

#[test]
fn bad_design_files_are_errors_with_key_and_span() {
    let cases: &[(&str, &str)] = &[
        (
            "objective = \"min_mass\"\n[[variable]]\npath = \"isolator.m_d\"\nlower = 1.0\nupper = 2.0\n",
            "valid: min_isolator_mass",
        ),
        (
            "objective = \"min_isolator_mass\"\n[[variable]]\npath = \"isolator.m_dd\"\nlower = 1.0\nupper = 2.0\n",
            "available: isolator.m_d",
        ),
        (
            "objective = \"min_isolator_mass\"\n[[variable]]\npath = \"isolator.m_d\"\nlower = 1.0\nupper = 2.0e12\n",
            "variable[1].upper",
        ),
        (
            "objective = \"min_isolator_mass\"\n[[variable]]\npath = \"isolator.a_p\"\nlower = 5e-4\nupper = 8e-3\n",
            "ratio",
        ),
        (
            "objective = \"min_isolator_mass\"\n[[variable]]\npath = \"isolator.m_d\"\nlower = 1.0\nupper = 2.0\n[[requirement]]\nkind = \"weight\"\n",
            "valid: antiresonance, resonance_below",
        ),
        (
            "objective = \"min_isolator_mass\"\n[[variable]]\npath = \"isolator.m_d\"\nlower = 2.0\nupper = 1.0\n",
            "above lower",
        ),
        (
            "objective = \"min_isolator_mass\"\n[[variable]]\npath = \"isolator.m_d\"\nlower = 1.0\nupper = 2.0\n[[requirement]]\nkind = \"stroke\"\nmax_mm_per_kn = 1.0\n",
            "[rotor]",
        ),
        (
            "objective = \"min_isolator_mass\"\nbogus = 1\n",
            "unknown field",
        ),
    ];
    for (text, needle) in cases {
        let e = problem_error(HYDRAULIC, text);
        let s = e.to_string();
        assert!(s.contains(needle), "{text}\n→ {s}");
        assert!(e.span().is_some(), "no span: {s}");
    }
}

/// Every example design file validates against the model it names in its first line.
#[test]
fn example_design_files_validate() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut n = 0;
    for e in std::fs::read_dir(dir.join("designs")).unwrap() {
        let path = e.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let first = text.lines().next().unwrap();
        let model = first
            .split_whitespace()
            .find(|w| w.starts_with("examples/") && !w.contains("designs/"))
            .unwrap_or_else(|| panic!("{}: first line names no model", path.display()));
        let model =
            std::fs::read_to_string(dir.join(model.trim_start_matches("examples/"))).unwrap();
        let f = DesignFile::from_toml(&text).unwrap();
        Problem::new(&f, ParameterSpace::from_toml(&model).unwrap(), None, None)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        n += 1;
    }
    assert!(n >= 3);
}

/// A two-frequency design (examples/designs/two-frequency-hydraulic.toml): least M_D + stage
/// mass with undamped zeros at 4Ω and 8Ω. Checked on the designed model by `tune` (the
/// model's own transmission zeros, independent of the design's bookkeeping): each target has a
/// zero within its tolerance (plus the documented 1e-6 feasibility slack), and the objective
/// equals M_D + m of the designed model.
#[test]
fn two_frequency_design_meets_both_targets_by_the_models_zeros() {
    const TWO: &str = include_str!("../../../examples/two-frequency-hydraulic.toml");
    const DESIGN: &str = include_str!("../../../examples/designs/two-frequency-hydraulic.toml");
    let r = run(TWO, DESIGN);
    assert_eq!(r.status, Status::Converged, "{:?}", r.status);
    let m = designed(TWO, &r, None);
    let t = &aris::tuning::tune(&m, None).unwrap()[0];
    let zeros = t.model_undamped_all_hz();
    for target in [4.0 * 383.0 / 60.0, 8.0 * 383.0 / 60.0] {
        let near = zeros
            .iter()
            .map(|z| (z - target).abs())
            .fold(f64::INFINITY, f64::min);
        assert!(near <= 0.01 + 1e-6 * target, "{target}: {zeros:?}");
    }
    let Kind::Rig(rig) = &m.kind else {
        panic!("a rig file")
    };
    let stages = aris::stage::stages_of(&rig.isolator);
    let mass = rig.isolator.pendulum_mass() + stages.iter().map(|s| s.m).sum::<f64>();
    assert!(rel(r.objective_after, mass) < 1e-12);
    assert!(
        r.objective_after < 1.2775,
        "no lighter than the file's design"
    );
}
