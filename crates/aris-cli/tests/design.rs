//! `aris design` through the binary: the example designs, the written file (comments kept,
//! `# designed: was …`, `aris tune` of it shows the target, its metrics equal the reported
//! margins), and each kind of bad input (exit 2, file and line named, nothing written).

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

const HYDRAULIC: &str = "braun1980-hydraulic.toml";

/// The lightest tuned isolator, written, then read back by `aris tune` and `aris sweep`.
#[test]
fn min_mass_design_is_written_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("designed.toml");
    let out = aris()
        .args([
            "--json",
            "design",
            &ex(HYDRAULIC),
            &ex("designs/min-mass-hydraulic.toml"),
            "--out",
        ])
        .arg(&out_path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["status"]["status"], "converged", "{r:#}");
    let written = std::fs::read_to_string(&out_path).unwrap();
    // Comments and layout kept; each changed value commented with its old value.
    assert!(written.contains("# Braun (1980), Table 2, right column"));
    assert!(written.contains("# designed: was 1.27; pendulum mass M_D, kg (Table 2)"));
    assert!(written.contains("# designed: was 7.3e-3;"));
    // `aris tune` of the written file shows the target (undamped model zero = Eq. 5).
    let tune = aris().arg("tune").arg(&out_path).output().unwrap();
    assert!(tune.status.success());
    let text = String::from_utf8_lossy(&tune.stdout);
    let line = text
        .lines()
        .find(|l| l.contains("full model, undamped"))
        .unwrap();
    let f: f64 = line.split_whitespace().last().unwrap().parse().unwrap();
    assert!((f - 25.5333).abs() < 1e-4, "{line}");
    // Every reported value equals the metric recomputed on the written file (`aris sweep`
    // of one value = the file's own): resonance and antiresonance, 1e-9 relative (the value
    // is written with full precision, so the model is the same).
    let c = r["constraints"].as_array().unwrap();
    let names: Vec<&str> = c.iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "antiresonance",
            "resonance",
            "static_deflection@1324.35N",
            "bounds of isolator.m_d"
        ]
    );
    let sweep = aris()
        .args(["--json", "sweep"])
        .arg(&out_path)
        .args([
            "--param",
            "isolator.k_s",
            "--values",
            "2000",
            "--metric",
            "antiresonance_undamped_hz",
            "--metric",
            "resonance_hz",
        ])
        .output()
        .unwrap();
    assert!(
        sweep.status.success(),
        "{}",
        String::from_utf8_lossy(&sweep.stderr)
    );
    let s: Value = serde_json::from_slice(&sweep.stdout).unwrap();
    let text = s.to_string();
    for (k, name) in [(0, "antiresonance_undamped_hz"), (1, "resonance_hz")] {
        let reported = c[k]["after"].as_f64().unwrap();
        assert!(text.contains(name), "sweep JSON has no {name}: {text}");
        let v = find_number(&s, name).unwrap_or_else(|| panic!("{name} in {text}"));
        assert!(
            ((reported - v) / v).abs() < 1e-9,
            "{name}: reported {reported}, recomputed {v}"
        );
    }
    // The static deflection from k_tot: 1324.35 N / k_tot in mm.
    assert!(c[2]["margin"].as_f64().unwrap() > 0.0);
}

/// The first number in the JSON row that belongs to metric `name`: the sweep's rows hold
/// the metric values in the order of its `metrics` list.
fn find_number(v: &Value, name: &str) -> Option<f64> {
    let metrics = v["metrics"].as_array()?;
    let k = metrics
        .iter()
        .position(|m| m.as_str() == Some(name) || m["name"].as_str() == Some(name))?;
    let row = &v["rows"].as_array()?[0];
    row["metrics"].as_array()?[k].as_f64()
}

/// Runs and expects `code` with every needle in standard error.
fn fails(args: &[&str], code: i32, needles: &[&str]) -> String {
    let out = aris().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    err
}

fn design_file(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

const HEAD: &str = "objective = \"min_isolator_mass\"\n[[variable]]\npath = \"isolator.m_d\"\nlower = 1.0\nupper = 2.0\n";

#[test]
fn bad_design_files_name_file_key_and_line_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.toml");
    let out_s = out.display().to_string();
    let cases: &[(&str, &[&str])] = &[
        (
            "objective = \"min_isolator_mass\"\n[[variable]]\npath = \"isolator.m_dd\"\nlower = 1.0\nupper = 2.0\n",
            &["bad.toml:3:", "variable[1].path", "available: isolator.m_d"],
        ),
        (
            &format!("{HEAD}[[requirement]]\nkind = \"weight\"\n"),
            &["bad.toml:7:", "unknown requirement kind `weight`", "valid: antiresonance"],
        ),
        (
            "objective = \"min_isolator_mass\"\n[[variable]]\npath = \"isolator.m_d\"\nlower = 1.0\nupper = 2.0e10\n",
            &["bad.toml:5:", "variable[1].upper", "not valid"],
        ),
        (
            "objective = \"min_isolator_mass\"\n[[variable]]\npath = \"isolator.a_p\"\nlower = 5.0e-4\nupper = 8.0e-3\n",
            &["bad.toml:4:", "variable[1].lower", "ratio"],
        ),
        (
            "objective = \"lightest\"\n",
            &["bad.toml:1:", "valid: min_isolator_mass, max_worst_isolation"],
        ),
        (
            &format!("{HEAD}[[requirement]]\nkind = \"stroke\"\nmax_mm = 1.0\n"),
            &["bad.toml:7:", "`max_mm` does not belong to a `stroke` requirement"],
        ),
        (
            &format!("{HEAD}colour = \"red\"\n"),
            &["bad.toml", "unknown field `colour`"],
        ),
    ];
    for (text, needles) in cases {
        let f = design_file(dir.path(), "bad.toml", text);
        fails(&["design", &ex(HYDRAULIC), &f, "--out", &out_s], 2, needles);
        assert!(!out.exists(), "written despite: {text}");
    }
    let f = design_file(dir.path(), "ok.toml", HEAD);
    fails(
        &["design", &ex(HYDRAULIC), &f, "--starts", "0"],
        2,
        &["--starts 0", "from 1 to 64"],
    );
}

/// No k_d within its bounds holds 10 kN under 1 mm: the run names the requirement and the
/// best margin, exits 1, and writes nothing.
#[test]
fn infeasible_requirements_name_the_constraint_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.toml");
    let f = design_file(
        dir.path(),
        "infeasible.toml",
        "objective = \"min_isolator_mass\"\n[optimiser]\nstarts = 2\nmax_outer = 3\n[[variable]]\npath = \"isolator.k_d\"\nlower = 1.0e6\nupper = 2.0e6\n[[requirement]]\nkind = \"static_deflection\"\nload_n = 10000.0\nmax_mm = 1.0\n",
    );
    let run = aris()
        .args(["design", &ex(HYDRAULIC), &f, "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stdout.contains("INFEASIBLE"), "{stdout}");
    assert!(stderr.contains("static_deflection"), "{stderr}");
    assert!(stderr.contains("not written"), "{stderr}");
    assert!(!out.exists());
}

/// Every example design converges from its model (the model is named on its first line).
#[test]
fn every_example_design_converges() {
    for e in std::fs::read_dir(examples().join("designs")).unwrap() {
        let path = e.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let model = text
            .lines()
            .next()
            .unwrap()
            .split_whitespace()
            .find(|w| w.starts_with("examples/") && !w.contains("designs/"))
            .unwrap()
            .trim_start_matches("examples/")
            .to_string();
        let out = aris()
            .args(["--json", "design", &ex(&model)])
            .arg(&path)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let r: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(r["status"]["status"], "converged", "{}", path.display());
        for c in r["constraints"].as_array().unwrap() {
            assert_eq!(c["met"], true, "{}: {c}", path.display());
        }
    }
}
