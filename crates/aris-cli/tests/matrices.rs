//! The real `aris` binary on models given as matrices: the example (its `.mtx` and `.npy`
//! beside it, read relative to the model file) against the element example, a model copied
//! into a temporary directory with its files, `export --matrices`, and a bad matrix file.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use serde_json::Value;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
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

fn ex(name: &str) -> String {
    examples().join(name).display().to_string()
}

/// `aris zeros` and `aris frf` on the matrices example equal the element example; the
/// antiresonance is √(k₂/m₂)/2π (Den Hartog).
#[test]
fn matrices_example_equals_element_example() {
    let expect = (900.0f64 / 0.7).sqrt() / (2.0 * std::f64::consts::PI);
    let z = json(&["zeros", &ex("matrices-absorber.toml"), "--channel", "x1"]);
    let f = z["paths"][0]["antiresonances"][0]["frequency_hz"]
        .as_f64()
        .unwrap();
    assert!((f / expect - 1.0).abs() < 1e-12, "{f} vs {expect}");
    let frf = |file: &str| {
        json(&[
            "frf",
            &ex(file),
            "--from",
            "1",
            "--to",
            "20",
            "--points",
            "50",
            "--channel",
            "x1",
            "--channel",
            "a2",
            "--channel",
            "absorber_force",
        ])
    };
    let (a, b) = (frf("matrices-absorber.toml"), frf("two-dof-absorber.toml"));
    for (ca, cb) in a["channels"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["channels"].as_array().unwrap())
    {
        assert_eq!(ca["name"], cb["name"]);
        for part in ["re", "im"] {
            for (x, y) in ca[part]
                .as_array()
                .unwrap()
                .iter()
                .zip(cb[part].as_array().unwrap())
            {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                assert!((x - y).abs() <= 1e-12 * y.abs().max(1e-6), "{x} vs {y}");
            }
        }
    }
    let m = json(&["modes", &ex("matrices-absorber.toml")]);
    assert_eq!(m["modes"].as_array().unwrap().len(), 2);
}

/// A model in a temporary directory with its K as a MatrixMarket file beside it (read relative
/// to the model, not to the working directory), exported back as the same matrix.
#[test]
fn mtx_beside_model_and_export() {
    let dir = tempfile::tempdir().unwrap();
    let sub = dir.path().join("model");
    std::fs::create_dir(&sub).unwrap();
    std::fs::write(
        sub.join("k.mtx"),
        "%%MatrixMarket matrix coordinate real symmetric\n2 2 3\n1 1 20900\n2 1 -900\n2 2 900\n",
    )
    .unwrap();
    let model = sub.join("m.toml");
    std::fs::write(
        &model,
        r#"[matrices]
coordinates = ["z1", "z2"]
m = [[3.0, 0.0], [0.0, 0.7]]
k = { file = "k.mtx" }
[[input]]
name = "f1"
on = { z1 = 1.0 }
[[output]]
name = "x1"
quantity = "displacement"
on = { z1 = 1.0 }
"#,
    )
    .unwrap();
    let m = model.display().to_string();
    let z = json(&["zeros", &m]);
    let f = z["paths"][0]["antiresonances"][0]["frequency_hz"]
        .as_f64()
        .unwrap();
    let expect = (900.0f64 / 0.7).sqrt() / (2.0 * std::f64::consts::PI);
    assert!((f / expect - 1.0).abs() < 1e-12, "{f} vs {expect}");
    let out = dir.path().join("out.json");
    let o = out.display().to_string();
    json(&["export", &m, "--matrices", &o]);
    let v: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let k: Vec<Vec<f64>> = serde_json::from_value(v["original"]["k"].clone()).unwrap();
    assert_eq!(k, vec![vec![20900.0, -900.0], vec![-900.0, 900.0]]);
    let time = aris()
        .args(["time", &m, "--duration", "0.5"])
        .output()
        .unwrap();
    assert!(
        time.status.success(),
        "{}",
        String::from_utf8_lossy(&time.stderr)
    );

    // A bad file: exit 2, the model file's line, the key, the matrix file and its line.
    std::fs::write(
        sub.join("k.mtx"),
        "%%MatrixMarket matrix coordinate real symmetric\n2 2 2\n1 1 20900\n2 2 oops\n",
    )
    .unwrap();
    let out = aris().args(["zeros", &m]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("m.toml:4:"), "{err}");
    assert!(err.contains("`matrices.k` (k.mtx, line 4)"), "{err}");
    // Missing: the path it tried.
    std::fs::remove_file(sub.join("k.mtx")).unwrap();
    let out = aris().args(["zeros", &m]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot read") && err.contains("k.mtx"),
        "{err}"
    );
}

/// Studies read a model's matrix files too (once, relative to the model file): a sweep of the
/// element `k2` beside the matrix blocks gives, at k2's own value, the magnitude `aris frf`
/// computes from the file at that frequency.
#[test]
fn a_sweep_reads_the_matrix_files_and_matches_frf() {
    let file = ex("matrices-absorber.toml");
    let f = json(&["frf", &file, "--from", "4", "--to", "6", "--points", "3"]);
    let ch = &f["channels"][0];
    let name = ch["name"].as_str().unwrap();
    let want = ch["magnitude"][1].as_f64().unwrap();
    let metric = format!("frf:{name}@5");
    let s = json(&[
        "sweep",
        &file,
        "--param",
        "element.k2.value",
        "--values",
        "900",
        "--metric",
        &metric,
    ]);
    let got = s["rows"][0]["metrics"][0].as_f64().unwrap();
    assert!((got - want).abs() <= 1e-12 * want, "{got} vs {want}");
}
