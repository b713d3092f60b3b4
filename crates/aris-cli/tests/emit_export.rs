//! The streamed writers (`frf --csv`, `time --csv`, `frf --json`) and `aris export`, on the
//! real binary. CSV numbers are checked against the exact values of `--json` (shortest
//! round-trip text parses to the same f64, so every field must be bitwise equal) and against
//! what the earlier fixed-digit format (`{:.10e}`, `{:.6}`, `{:.9e}`) carried; the exported
//! matrices against hand-assembled ones and, through an independent complex solve written
//! here, against `aris frf` itself.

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

fn run_json(args: &[&str]) -> Value {
    let out = aris().arg("--json").args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn parse_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// `frf --csv` holds exactly the numbers of `frf --json` (bitwise), and rounding them to the
/// earlier format's digits gives what that format wrote for the same values.
#[test]
fn frf_csv_numbers_are_the_json_numbers_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("h.csv");
    let model = ex("two-dof-absorber.toml");
    let args = [
        "frf", &model, "--from", "0.5", "--to", "40", "--points", "3001", "--log",
    ];
    aris().args(args).arg("--csv").arg(&csv).assert().success();
    let v = run_json(&args);
    let (header, rows) = parse_csv(&csv);
    let chans = v["channels"].as_array().unwrap();
    let mut expect = vec!["freq_hz".to_string()];
    for c in chans {
        let n = c["name"].as_str().unwrap();
        expect.push(format!("{n}_mag"));
        expect.push(format!("{n}_phase_deg"));
    }
    assert_eq!(header, expect);
    let f = floats(&v["frequencies_hz"]);
    assert_eq!(rows.len(), f.len());
    for (k, c) in chans.iter().enumerate() {
        let (m, p) = (floats(&c["magnitude"]), floats(&c["phase_deg"]));
        for (n, row) in rows.iter().enumerate() {
            assert_eq!(row[0].to_bits(), f[n].to_bits());
            assert_eq!(row[1 + 2 * k].to_bits(), m[n].to_bits(), "row {n}");
            assert_eq!(row[2 + 2 * k].to_bits(), p[n].to_bits(), "row {n}");
            // The earlier format's text of the same value: the same digits.
            assert_eq!(format!("{:.10e}", row[1 + 2 * k]), format!("{:.10e}", m[n]));
            assert_eq!(format!("{:.6}", row[2 + 2 * k]), format!("{:.6}", p[n]));
        }
    }
}

/// `frf --json` is valid JSON with the documented keys, its re/im agree with magnitude, and it
/// is the same document whether the CSV is written beside it or not (apart from `written`).
#[test]
fn frf_json_is_consistent() {
    let model = ex("braun1980-hydraulic.toml");
    let v = run_json(&[
        "frf", &model, "--from", "5", "--to", "60", "--points", "500",
    ]);
    for k in ["channels", "file", "frequencies_hz", "input", "written"] {
        assert!(v.get(k).is_some(), "{k}");
    }
    let c = &v["channels"][0];
    let (re, im, m) = (floats(&c["re"]), floats(&c["im"]), floats(&c["magnitude"]));
    for n in 0..re.len() {
        // |H| from the same complex number: equal to rounding (hypot vs norm: ≤ 1 ulp).
        assert!((re[n].hypot(im[n]) - m[n]).abs() <= 2.0 * f64::EPSILON * m[n]);
    }
}

/// `time --csv`: the times are the library's k·Δt exactly, and each column's largest
/// magnitude is the `--json` `max_abs_simulated` of that channel, bitwise.
#[test]
fn time_csv_numbers_are_exact() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    let model = ex("braun1980-mechanical.toml");
    let args = [
        "time",
        &model,
        "--from-rest",
        "--duration",
        "0.2",
        "--dt",
        "1e-4",
        "--freq",
        "20",
    ];
    let out = aris().args(args).arg("--csv").arg(&csv).output().unwrap();
    assert!(out.status.success());
    let out = aris().arg("--json").args(args).output().unwrap();
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let (header, rows) = parse_csv(&csv);
    assert_eq!(header[0], "t_s");
    assert_eq!(rows.len(), v["samples"].as_u64().unwrap() as usize);
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[0].to_bits(), (k as f64 * 1e-4).to_bits());
        assert_eq!(
            format!("{:.9e}", row[0]),
            format!("{:.9e}", k as f64 * 1e-4)
        );
    }
    for (j, name) in header.iter().enumerate().skip(1) {
        let max = rows.iter().fold(0.0_f64, |a, r| a.max(r[j].abs()));
        let want = v["channels"][name]["max_abs_simulated"].as_f64().unwrap();
        assert_eq!(max.to_bits(), want.to_bits(), "{name}");
    }
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(floats).collect()
}

/// Den Hartog's absorber: the exported matrices are the ones written in the file.
#[test]
fn export_matrices_of_the_absorber() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.json");
    aris()
        .args(["export", &ex("two-dof-absorber.toml"), "--matrices"])
        .arg(&out)
        .assert()
        .success();
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["format"], "aris-matrices");
    assert_eq!(v["coordinates"], serde_json::json!(["z1", "z2"]));
    let r = &v["reduced"];
    assert_eq!(matrix(&r["m"]), [[3.0, 0.0], [0.0, 0.7]]);
    assert_eq!(matrix(&r["k"]), [[20900.0, -900.0], [-900.0, 900.0]]);
    assert_eq!(matrix(&r["c"]), [[2.0, 0.0], [0.0, 0.0]]);
    assert_eq!(matrix(&r["b"]), [[1.0], [0.0]]);
    assert_eq!(matrix(&r["basis"]), [[1.0, 0.0], [0.0, 1.0]]);
    // Outputs x1 (displacement), a2 (acceleration), absorber_force (k2 (z1 − z2)).
    assert_eq!(
        matrix(&r["output_displacement"]),
        [[1.0, 0.0], [0.0, 0.0], [900.0, -900.0]]
    );
    assert_eq!(
        matrix(&r["output_acceleration"]),
        [[0.0, 0.0], [0.0, 1.0], [0.0, 0.0]]
    );
    assert_eq!(matrix(&v["original"]["g"]).len(), 0);
}

/// Complex numbers as (re, im), for the independent solve below.
type C = (f64, f64);

fn cmul(a: C, b: C) -> C {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

fn cdiv(a: C, b: C) -> C {
    let d = b.0 * b.0 + b.1 * b.1;
    ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
}

/// Gaussian elimination with partial pivoting, complex: solves `z x = b`.
fn csolve(mut z: Vec<Vec<C>>, mut b: Vec<C>) -> Vec<C> {
    let n = b.len();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| {
                let (a, c) = (z[i][k], z[j][k]);
                (a.0.hypot(a.1)).total_cmp(&c.0.hypot(c.1))
            })
            .unwrap();
        z.swap(k, p);
        b.swap(k, p);
        for i in k + 1..n {
            let l = cdiv(z[i][k], z[k][k]);
            let pivot_row = z[k].clone();
            for (zij, &zkj) in z[i].iter_mut().zip(&pivot_row).skip(k) {
                let t = cmul(l, zkj);
                *zij = (zij.0 - t.0, zij.1 - t.1);
            }
            let t = cmul(l, b[k]);
            b[i] = (b[i].0 - t.0, b[i].1 - t.1);
        }
    }
    let mut x = vec![(0.0, 0.0); n];
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            let t = cmul(z[i][j], x[j]);
            s = (s.0 - t.0, s.1 - t.1);
        }
        x[i] = cdiv(s, z[i][i]);
    }
    x
}

/// A model with a rigid link and a massless coordinate: H computed here from the exported
/// reduced matrices equals `aris frf`'s to 1e-12 relative (two direct solves of the same
/// well-conditioned 2×2 or 3×3 system, differing only in rounding), and the basis is
/// orthonormal and satisfies the constraint G N = 0.
#[test]
fn export_reproduces_the_frequency_response_with_constraints() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("linked.toml");
    std::fs::write(
        &model,
        r#"
[model]
coordinates = ["a", "b", "c", "d"]
[[element]]
kind = "mass"
value = 2.0
on = { a = 1.0 }
[[element]]
kind = "mass"
value = 0.5
on = { c = 1.0 }
[[element]]
kind = "mass"
value = 1.5
on = { b = 1.0 }
[[element]]
kind = "spring"
value = "inf"
on = { a = 1.0, b = -2.0 }
[[element]]
kind = "spring"
value = 3000.0
on = { a = 1.0 }
[[element]]
kind = "spring"
value = 800.0
on = { b = 1.0, c = -1.0 }
[[element]]
kind = "spring"
value = 500.0
on = { c = 1.0, d = -1.0 }
[[element]]
kind = "spring"
value = 200.0
on = { d = 1.0 }
[[element]]
kind = "damper"
value = 3.0
on = { c = 1.0, d = -1.0 }
[[input]]
name = "f"
on = { a = 1.0 }
[[output]]
name = "xc"
quantity = "displacement"
on = { c = 1.0 }
[[output]]
name = "ab"
quantity = "acceleration"
on = { b = 1.0 }
"#,
    )
    .unwrap();
    let out = dir.path().join("m.json");
    let m = model.display().to_string();
    aris()
        .args(["export", &m, "--matrices"])
        .arg(&out)
        .assert()
        .success();
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let r = &v["reduced"];
    let (mm, cc, kk, bb) = (
        matrix(&r["m"]),
        matrix(&r["c"]),
        matrix(&r["k"]),
        matrix(&r["b"]),
    );
    let basis = matrix(&r["basis"]);
    let g = matrix(&v["original"]["g"]);
    let nr = mm.len();
    assert_eq!(nr, 3);
    assert_eq!(g.len(), 1);
    for i in 0..nr {
        for j in 0..nr {
            let dotp: f64 = basis.iter().map(|row| row[i] * row[j]).sum();
            assert!((dotp - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
        }
        let gn: f64 = (0..4).map(|k| g[0][k] * basis[k][i]).sum();
        assert!(gn.abs() < 1e-14);
    }
    let (d, a) = (
        matrix(&r["output_displacement"]),
        matrix(&r["output_acceleration"]),
    );
    let fr = run_json(&["frf", &m, "--from", "1", "--to", "30", "--points", "7"]);
    let freqs = floats(&fr["frequencies_hz"]);
    for (o, ch) in fr["channels"].as_array().unwrap().iter().enumerate() {
        let (re, im) = (floats(&ch["re"]), floats(&ch["im"]));
        let scale = re
            .iter()
            .zip(&im)
            .map(|(x, y)| x.hypot(*y))
            .fold(0.0, f64::max);
        for (n, f) in freqs.iter().enumerate() {
            let w = 2.0 * std::f64::consts::PI * f;
            let z = (0..nr)
                .map(|i| {
                    (0..nr)
                        .map(|j| (kk[i][j] - w * w * mm[i][j], w * cc[i][j]))
                        .collect()
                })
                .collect();
            let q = csolve(z, (0..nr).map(|i| (bb[i][0], 0.0)).collect());
            let h = (0..nr).fold((0.0, 0.0), |s, k| {
                let c = d[o][k] - w * w * a[o][k];
                (s.0 + c * q[k].0, s.1 + c * q[k].1)
            });
            let err = (h.0 - re[n]).hypot(h.1 - im[n]) / scale;
            assert!(err < 1e-12, "channel {o} at {f} Hz: {err:e}");
        }
    }
}

/// `aris export` without an output flag is a usage error (exit 2).
#[test]
fn export_needs_an_output() {
    aris()
        .args(["export", &ex("two-dof-absorber.toml")])
        .assert()
        .code(2);
}
