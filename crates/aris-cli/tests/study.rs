//! `aris params`, `aris sweep`, `aris study` on the examples and on each kind of bad input,
//! in a temporary directory. Expected numbers come from `aris tune` on a hand-edited file and
//! from the library's closed forms, never from the study commands' own earlier output.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use serde_json::Value;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

fn ex(name: &str) -> String {
    examples().join(name).display().to_string()
}

fn aris() -> Command {
    Command::cargo_bin("aris").unwrap()
}

fn json(args: &[&str]) -> Value {
    let out = aris().arg("--json").args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Runs and expects exit code 2 with every `needle` in standard error; returns it.
fn bad(args: &[&str], needles: &[&str]) -> String {
    let out = aris().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    err
}

fn study_file(dir: &Path, text: &str) -> String {
    let p = dir.join("study.toml");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn params_lists_paths_and_metrics() {
    let v = json(&["params", &ex("five-axis-system.toml")]);
    let paths: Vec<&str> = v["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["path"].as_str().unwrap())
        .collect();
    for p in ["gearbox.mass", "isolator.front_left.m_d", "rotor.rpm"] {
        assert!(paths.contains(&p), "{p} in {paths:?}");
    }
    let v = json(&["params", &ex("five-axis-system-elastic.toml")]);
    let s = v.to_string();
    assert!(s.contains("fuselage.mode.2.frequency_hz"), "{s}");
    let v = json(&["params", &ex("two-dof-absorber.toml")]);
    assert!(v["parameters"][0]["path"]
        .as_str()
        .unwrap()
        .starts_with("element."));
}

#[test]
fn sweep_antiresonance_equals_tune_of_the_hand_edited_file() {
    let dir = tempfile::tempdir().unwrap();
    for file in ["braun1980-mechanical.toml", "braun1980-hydraulic.toml"] {
        let v = json(&[
            "sweep",
            &ex(file),
            "--param",
            "isolator.m_d",
            "--from",
            "1.1",
            "--to",
            "1.5",
            "--points",
            "5",
            "--metric",
            "antiresonance_hz",
        ]);
        let src = std::fs::read_to_string(examples().join(file)).unwrap();
        for row in v["rows"].as_array().unwrap() {
            let m_d = row["parameters"][0].as_f64().unwrap();
            let edited: String = src
                .lines()
                .map(|l| {
                    if l.starts_with("m_d ") {
                        format!("m_d = {m_d:?}\n")
                    } else {
                        format!("{l}\n")
                    }
                })
                .collect();
            let p = dir.path().join(file);
            std::fs::write(&p, edited).unwrap();
            let t = json(&["tune", p.to_str().unwrap()]);
            let want = t["isolators"][0]["antiresonance_hz"]["model"]
                .as_f64()
                .unwrap();
            let got = row["metrics"][0].as_f64().unwrap();
            assert!(
                (got / want - 1.0).abs() < 1e-9,
                "{file} {m_d}: {got} {want}"
            );
        }
    }
}

#[test]
fn each_study_kind_runs_from_its_example() {
    let dir = tempfile::tempdir().unwrap();
    let hyd = ex("braun1980-hydraulic.toml");
    let sweep = json(&["study", &hyd, &ex("studies/sweep-pendulum-mass.toml")]);
    assert_eq!(sweep["rows"].as_array().unwrap().len(), 9);
    let grid = json(&["study", &hyd, &ex("studies/sweep-grid.toml")]);
    assert_eq!(grid["rows"].as_array().unwrap().len(), 12);
    let mc = json(&["study", &hyd, &ex("studies/monte-carlo-tolerances.toml")]);
    let y = mc["yield"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&y));
    assert_eq!(mc["metrics"][0]["percentiles"].as_array().unwrap().len(), 5);
    let rpm = json(&[
        "study",
        &ex("five-axis-system.toml"),
        &ex("studies/rpm-robustness.toml"),
    ]);
    assert_eq!(rpm["harmonics"].as_array().unwrap().len(), 3);
    // Plots and CSV.
    let svg = dir.path().join("s.svg");
    let csv = dir.path().join("s.csv");
    aris()
        .args(["study", &hyd, &ex("studies/sweep-pendulum-mass.toml")])
        .args([
            "--plot",
            svg.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ])
        .assert()
        .success();
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 10);
}

#[test]
fn monte_carlo_csv_is_bit_identical_at_1_and_2_threads() {
    let dir = tempfile::tempdir().unwrap();
    let hyd = ex("braun1980-hydraulic.toml");
    let mut out = Vec::new();
    for t in ["1", "2"] {
        let csv = dir.path().join(format!("mc{t}.csv"));
        aris()
            .args(["study", &hyd, &ex("studies/monte-carlo-tolerances.toml")])
            .args(["--threads", t, "--csv", csv.to_str().unwrap()])
            .assert()
            .success();
        out.push(std::fs::read(&csv).unwrap());
    }
    assert_eq!(out[0], out[1]);
    assert_eq!(String::from_utf8_lossy(&out[0]).lines().count(), 401);
}

#[test]
fn bad_input_is_one_clear_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let hyd = ex("braun1980-hydraulic.toml");
    let mech = ex("braun1980-mechanical.toml");
    let csv = d.join("out.csv");
    let c = csv.to_str().unwrap();
    // Unknown path: closest first.
    bad(
        &[
            "sweep",
            &hyd,
            "--param",
            "isolator.md",
            "--from",
            "1",
            "--to",
            "2",
        ]
        .iter()
        .chain(&["--metric", "antiresonance_hz", "--csv", c])
        .copied()
        .collect::<Vec<_>>(),
        &["unknown parameter `isolator.md`", "available: isolator.m_d"],
    );
    // A range crossing a physical limit: a mass ≤ 0, a lever ratio ≤ 1.
    bad(
        &[
            "sweep",
            &hyd,
            "--param",
            "isolator.m_d",
            "--from",
            "-1",
            "--to",
            "2",
        ]
        .iter()
        .chain(&["--metric", "antiresonance_hz", "--csv", c])
        .copied()
        .collect::<Vec<_>>(),
        &["isolator.m_d", "above 0"],
    );
    bad(
        &[
            "sweep",
            &mech,
            "--param",
            "isolator.e",
            "--from",
            "0.05",
            "--to",
            "0.7",
        ]
        .iter()
        .chain(&["--metric", "antiresonance_hz"])
        .copied()
        .collect::<Vec<_>>(),
        &["isolator.e", "ratio"],
    );
    // Unknown metric.
    bad(
        &[
            "sweep",
            &hyd,
            "--param",
            "isolator.m_d",
            "--values",
            "1.2,1.3",
        ]
        .iter()
        .chain(&["--metric", "antiresonance", "--csv", c])
        .copied()
        .collect::<Vec<_>>(),
        &[
            "unknown metric `antiresonance`",
            "available: antiresonance_hz",
        ],
    );
    assert!(!csv.exists(), "nothing written");
    let mc = |extra: &str| {
        format!(
            "kind = \"monte_carlo\"\nmetrics = [\"antiresonance_hz\"]\nsamples = 10\n\
             [[parameter]]\npath = \"isolator.m_d\"\n{extra}\n"
        )
    };
    // σ ≤ 0: the study file, its line and the key.
    let s = study_file(d, &mc("sigma = 0.0"));
    bad(
        &["study", &hyd, &s, "--csv", c],
        &["study.toml:4:", "parameter[1]", "σ > 0"],
    );
    // N = 0.
    let s = study_file(
        d,
        &mc("sigma = 0.01").replace("samples = 10", "samples = 0"),
    );
    bad(&["study", &hyd, &s], &["study.toml:3:", "samples"]);
    // A requirement on an unknown metric.
    let s = study_file(
        d,
        &mc("sigma = 0.01").replace(
            "samples = 10",
            "samples = 10\nrequirements = [\"isolation_efficiency.4Q >= 0.9\"]",
        ),
    );
    bad(&["study", &hyd, &s], &["requirements[1]", "unknown metric"]);
    // An unknown key.
    let s = study_file(d, &mc("sigma = 0.01\nsigmaa = 2"));
    bad(
        &["study", &hyd, &s],
        &["study.toml:", "unknown field `sigmaa`", "sigma_ln"],
    );
    // An unknown kind, with the valid ones.
    let s = study_file(d, "kind = \"swep\"\nmetrics = [\"antiresonance_hz\"]\n");
    bad(
        &["study", &hyd, &s],
        &["study.toml:1:", "sweep, sensitivity, monte_carlo, rpm"],
    );
    assert!(!csv.exists(), "nothing written");
}

#[test]
fn a_design_the_engine_cannot_evaluate_is_a_row_with_its_reason() {
    // The absorber's ground spring k1 = 0 leaves a rigid-body mode: the static (0 Hz) solve is
    // singular for that design only.
    let v = json(&[
        "sweep",
        &ex("two-dof-absorber.toml"),
        "--param",
        "element.k1.value",
        "--values",
        "0,20000",
        "--metric",
        "frf:x1@0",
    ]);
    let rows = v["rows"].as_array().unwrap();
    assert!(rows[0]["metrics"].is_null());
    assert!(rows[0]["error"]
        .as_str()
        .unwrap()
        .contains("singular at 0 Hz"));
    // The static compliance 1/k1 of the other design.
    let x = rows[1]["metrics"][0].as_f64().unwrap();
    assert!((x * 2.0e4 - 1.0).abs() < 1e-12, "{x}");
    assert!(rows[1]["error"].is_null());
}

#[test]
fn sensitivity_study_ranks_the_parameters_and_refuses_inexact_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let v = json(&[
        "study",
        &ex("braun1980-hydraulic.toml"),
        &ex("studies/sensitivity.toml"),
    ]);
    let s = &v["metrics"][0]["sensitivities"];
    // Eq. (5): S(M_D) = −1/2 exactly, whatever its rank.
    let m_d = s
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["parameter"] == "isolator.m_d")
        .unwrap();
    assert!((m_d["sensitivity"].as_f64().unwrap() + 0.5).abs() < 1e-15);
    let first = s[0]["sensitivity"].as_f64().unwrap().abs();
    assert!(s
        .as_array()
        .unwrap()
        .iter()
        .all(|x| x["sensitivity"].as_f64().unwrap().abs() <= first));
    let svg = dir.path().join("t.svg");
    aris()
        .args([
            "study",
            &ex("braun1980-mechanical.toml"),
            &ex("studies/sensitivity.toml"),
        ])
        .args(["--plot", svg.to_str().unwrap()])
        .assert()
        .success();
    assert!(std::fs::read_to_string(&svg)
        .unwrap()
        .contains("isolator.m_d"));
    let st = study_file(
        dir.path(),
        "kind = \"sensitivity\"\nmetrics = [\"antiresonance_undamped_hz\", \"peak_transmissibility\"]\n",
    );
    bad(
        &["study", &ex("braun1980-hydraulic.toml"), &st],
        &["study.toml:2:", "metrics[2]", "no exact sensitivity"],
    );
}
