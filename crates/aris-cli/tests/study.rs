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
    assert_eq!(grid["rows"].as_array().unwrap().len(), 63);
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
    // Every metric has an exact sensitivity, a system's per-axis ones too (nodal tangent).
    let ok = |args: &[&str], needle: &str| {
        let out = aris().args(args).output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(text.contains(needle), "{args:?}: `{needle}` not in: {text}");
    };
    ok(
        &["study", &ex("braun1980-hydraulic.toml"), &st],
        "peak_transmissibility",
    );
    let st = study_file(
        dir.path(),
        "kind = \"sensitivity\"\nmetrics = [\"isolation.fz.4P\"]\nparameters = [\"gearbox.mass\", \"isolator.front_left.k_d\"]\n",
    );
    ok(
        &["study", &ex("five-axis-system.toml"), &st],
        "isolator.front_left.k_d",
    );
}

/// The page's number format (crate::report::g): 5 decimals, trailing zeros trimmed, in
/// 1e-3..1e5; else 4-digit scientific.
fn g(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&v.abs()) {
        let s = format!("{v:.5}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.4e}")
    }
}

/// Runs with `--report DIR`, checks the directory's files and returns the page; its
/// summary.json must equal the `--json` output of the same run.
fn report(args: &[&str], dir: &Path, files: &[&str]) -> (String, Value) {
    let v = json(args);
    aris()
        .args(args)
        .args(["--report", dir.to_str().unwrap()])
        .assert()
        .success();
    for f in files.iter().chain(&["index.html", "summary.json"]) {
        let p = dir.join(f);
        assert!(
            p.metadata().map(|m| m.len() > 0).unwrap_or(false),
            "{} missing",
            p.display()
        );
    }
    let page = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(page.contains("<svg") && page.contains("@media print"));
    assert!(
        !page.contains("<script") && !page.contains("src=\"http") && !page.contains("href=\"http")
    );
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary, v, "summary.json is the --json output");
    (page, v)
}

#[test]
fn report_of_each_study_kind_has_its_page_figures_and_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let hyd = ex("braun1980-hydraulic.toml");
    // A one-parameter sweep from the flags: every design's metric is on the page.
    let (page, v) = report(
        &[
            "sweep",
            &hyd,
            "--param",
            "isolator.m_d",
            "--from",
            "1.2",
            "--to",
            "1.5",
            "--points",
            "4",
            "--metric",
            "antiresonance_hz",
        ],
        &dir.path().join("sweep"),
        &["sweep.png", "designs.csv"],
    );
    for row in v["rows"].as_array().unwrap() {
        let fa = row["metrics"][0].as_f64().unwrap();
        assert!(page.contains(&format!(">{}<", g(fa))), "{fa} on the page");
    }
    assert!(page.contains("aris sweep"), "the command line is shown");
    // A two-parameter sweep with a requirement: the heat map and the requirement's count.
    let (page, v) = report(
        &["study", &hyd, &ex("studies/sweep-grid.toml")],
        &dir.path().join("grid"),
        &["sweep.png", "designs.csv"],
    );
    let req = v["requirements"][0].as_str().unwrap().replace('>', "&gt;");
    assert!(page.contains(&req), "{req}");
    // The count of designs meeting it, from the --json rows (η at 4Ω is the second metric).
    let rows = v["rows"].as_array().unwrap();
    let met = rows
        .iter()
        .filter(|r| r["metrics"][1].as_f64().is_some_and(|e| e >= 0.95))
        .count();
    assert!(
        met > 0 && met < rows.len(),
        "the limit line crosses the grid"
    );
    assert!(
        page.contains(&format!("met by {met} of {} designs", rows.len())),
        "{met}"
    );
    assert!(
        page.contains("kind = &quot;sweep&quot;"),
        "the study file is shown"
    );
    // Monte Carlo: statistics, yield and failing designs.
    let (page, v) = report(
        &["study", &hyd, &ex("studies/monte-carlo-tolerances.toml")],
        &dir.path().join("mc"),
        &["histograms.png", "samples.csv"],
    );
    let m = &v["metrics"][0];
    assert!(page.contains(&format!(">{}<", g(m["mean"].as_f64().unwrap()))));
    assert!(page.contains(&format!(">{}<", g(m["std"].as_f64().unwrap()))));
    let y = format!("{:.2} %", 100.0 * v["yield"].as_f64().unwrap());
    assert!(page.contains(&y), "yield {y}");
    if let Some(f) = v["failures"].as_array().unwrap().first() {
        assert!(
            page.contains(&format!(">{}<", f["sample"])),
            "failing sample"
        );
    }
    // Sensitivity: the ranked values.
    let (page, v) = report(
        &["study", &hyd, &ex("studies/sensitivity.toml")],
        &dir.path().join("sens"),
        &["tornado.png", "sensitivities.csv"],
    );
    for s in v["metrics"][0]["sensitivities"].as_array().unwrap() {
        let x = s["sensitivity"].as_f64().unwrap();
        assert!(page.contains(&format!("{x:+.6}")), "{x}");
    }
    // Rotor-speed robustness: worst case and bandwidth per harmonic.
    let (page, v) = report(
        &[
            "study",
            &ex("five-axis-system.toml"),
            &ex("studies/rpm-robustness.toml"),
        ],
        &dir.path().join("rpm"),
        &["isolation_over_rpm.png", "rpm.csv"],
    );
    for h in v["harmonics"].as_array().unwrap() {
        let w = h["worst"]["isolation_efficiency"].as_f64().unwrap();
        assert!(page.contains(&format!(">{}<", g(w))), "worst {w}");
        if let Some(b) = h["bandwidth_rpm"]["width"].as_f64() {
            assert!(page.contains(&format!("{b:.3}")), "bandwidth {b}");
        }
    }
    // A rerun replaces the earlier report; a file in the way is refused and nothing written.
    aris()
        .args(["study", &hyd, &ex("studies/sensitivity.toml")])
        .args(["--report", dir.path().join("sens").to_str().unwrap()])
        .assert()
        .success();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let out = aris()
        .args(["study", &hyd, &ex("studies/sensitivity.toml")])
        .args(["--report", file.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".aris"))
        .collect();
    assert!(left.is_empty(), "no temporary directory left: {left:?}");
}

#[test]
fn second_parameter_takes_a_range_or_a_list_and_plots_a_heat_map() {
    let dir = tempfile::tempdir().unwrap();
    let hyd = ex("braun1980-hydraulic.toml");
    let base = [
        "sweep",
        hyd.as_str(),
        "--param",
        "isolator.m_d",
        "--from",
        "1.2",
        "--to",
        "1.5",
        "--points",
        "3",
        "--metric",
        "antiresonance_hz",
        "--param2",
        "isolator.k_v",
    ];
    let ranged: Vec<&str> = base
        .iter()
        .copied()
        .chain(["--from2", "2e7", "--to2", "2e8", "--points2", "4", "--log2"])
        .collect();
    let listed: Vec<&str> = base
        .iter()
        .copied()
        .chain([
            "--values2",
            "2e7,4.308869380063768e7,9.283177667225554e7,2e8",
        ])
        .collect();
    let a = json(&ranged);
    let b = json(&listed);
    assert_eq!(a["rows"].as_array().unwrap().len(), 12);
    for (x, y) in a["rows"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["rows"].as_array().unwrap())
    {
        let (p, q) = (
            x["parameters"][1].as_f64().unwrap(),
            y["parameters"][1].as_f64().unwrap(),
        );
        assert!((p - q).abs() <= 1e-12 * q, "log spacing {p} vs {q}");
        let (p, q) = (
            x["metrics"][0].as_f64().unwrap(),
            y["metrics"][0].as_f64().unwrap(),
        );
        assert!((p - q).abs() <= 1e-9 * q, "{p} vs {q}");
    }
    let svg = dir.path().join("grid.svg");
    let mut args = ranged.clone();
    args.extend(["--plot", svg.to_str().unwrap()]);
    aris().args(&args).assert().success();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg") && text.contains("<rect"));
    // Half a range, or none at all, is one clear error.
    let mut half = base.to_vec();
    half.extend(["--from2", "2e7"]);
    let out = aris().args(&half).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    bad(&base, &["--param2", "--from2", "--values2"]);
}
