//! `aris export --state-space OUT.{json,npz,mat}` on the real binary, checked against
//! `aris frf --json` (the library's direct solve of `(K − ω²M + iωC) q = B u`):
//!
//! - in Rust, from the JSON file: `H(iω) = C (iωI − A)⁻¹ B + D` by nalgebra's complex LU;
//! - in Python, from each of the three files as a user reads them (`json`, `numpy.load`,
//!   `scipy.io.loadmat`), `H` by `numpy.linalg.solve`; skipped with a visible message when no
//!   interpreter with numpy and scipy is found (`ARIS_PYTHON`, else `target/pyenv`, else
//!   `python3`; an `ARIS_PYTHON` that cannot import them is a failure).
//!
//! At 50 log-spaced frequencies of each example's band (the band its README example uses)
//! and every input × exported output, the error is at most 1e-9 of the channel's largest
//! |H| over the band. That tolerance is the issue's; what it leaves is the rounding of the
//! first-order form itself (A holds M⁻¹K̃, solved, not formed by an inverse: for the five-axis
//! elastic example's quasi-hinges, 1.15e9 N/m against κ(M) ≈ 2e5, the worst measured in its
//! band is 3.4e-10; it grows towards the rigid-body modes, 1.4e-9 over 0.5–100 Hz).

use std::path::{Path, PathBuf};
use std::process::Command as Proc;

use assert_cmd::Command;
use nalgebra::{Complex, DMatrix};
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

/// The examples and their bands (Hz).
const MODELS: [(&str, f64, f64); 6] = [
    ("braun1980-hydraulic.toml", 5.0, 60.0),
    ("braun1980-mechanical.toml", 1.0, 100.0),
    ("two-dof-absorber.toml", 0.5, 40.0),
    ("five-axis-system.toml", 5.0, 50.0),
    ("five-axis-system-elastic.toml", 5.0, 50.0),
    ("five-axis-system-uff.toml", 5.0, 50.0),
];

/// The issue's tolerance, relative to the channel's largest |H| over the band.
const TOL: f64 = 1e-9;

fn export(model: &str, out: &Path, extra: &[&str]) {
    let o = aris()
        .args(["export", model, "--state-space"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{model}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn matrix(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect();
    let nc = rows.first().map_or(0, Vec::len);
    DMatrix::from_fn(rows.len(), nc, |i, j| rows[i][j])
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// `aris frf --json` for one input and the given channels: frequencies and, per channel,
/// the complex values.
fn frf(
    model: &str,
    from: f64,
    to: f64,
    input: &str,
    outputs: &[String],
) -> (Vec<f64>, Vec<Vec<Complex<f64>>>) {
    let mut args: Vec<String> = ["--json", "frf", model, "--from"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.extend([
        from.to_string(),
        "--to".into(),
        to.to_string(),
        "--points".into(),
        "50".into(),
        "--log".into(),
        "--input".into(),
        input.into(),
    ]);
    for o in outputs {
        args.push("--channel".into());
        args.push(o.clone());
    }
    let out = aris().args(&args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let chans = v["channels"].as_array().unwrap();
    assert_eq!(chans.len(), outputs.len());
    let h = chans
        .iter()
        .zip(outputs)
        .map(|(c, o)| {
            assert_eq!(c["name"].as_str().unwrap(), o);
            floats(&c["re"])
                .into_iter()
                .zip(floats(&c["im"]))
                .map(|(re, im)| Complex::new(re, im))
                .collect()
        })
        .collect();
    (floats(&v["frequencies_hz"]), h)
}

/// The exported system's values at one frequency (outputs × inputs).
type Response = DMatrix<Complex<f64>>;

/// `C (iωI − A)⁻¹ B + D` (ny × nu).
fn transfer(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    d: &DMatrix<f64>,
    w: f64,
) -> DMatrix<Complex<f64>> {
    let n = a.nrows();
    let z = DMatrix::from_fn(n, n, |i, j| {
        Complex::new(-a[(i, j)], if i == j { w } else { 0.0 })
    });
    let bc = b.map(|x| Complex::new(x, 0.0));
    let x = z.lu().solve(&bc).expect("iωI − A is singular");
    c.map(|x| Complex::new(x, 0.0)) * x + d.map(|x| Complex::new(x, 0.0))
}

/// Worst error of `h[f][o][i]` (a function giving the exported system's value) against
/// `aris frf`, relative to each channel's largest |H| over the band.
fn worst_error(
    model: &str,
    from: f64,
    to: f64,
    inputs: &[String],
    outputs: &[String],
    h: &dyn Fn(&[f64]) -> Vec<Response>,
) -> f64 {
    let mut worst = 0.0_f64;
    let mut values: Option<Vec<Response>> = None;
    for (i, input) in inputs.iter().enumerate() {
        let (f, refs) = frf(model, from, to, input, outputs);
        let hs = values.get_or_insert_with(|| h(&f));
        for (o, r) in refs.iter().enumerate() {
            let scale = r.iter().map(|z| z.norm()).fold(0.0, f64::max);
            assert!(scale > 0.0, "{model}: {} from {input} is zero", outputs[o]);
            for (k, want) in r.iter().enumerate() {
                let err = (hs[k][(o, i)] - want).norm() / scale;
                assert!(
                    err.is_finite(),
                    "{model}: {} from {input} at {} Hz",
                    outputs[o],
                    f[k]
                );
                worst = worst.max(err);
            }
        }
    }
    worst
}

/// Every example: the JSON file's A, B, C, D give `aris frf`'s response to 1e-9 (Rust only,
/// no Python needed).
#[test]
fn json_state_space_reproduces_frf() {
    let dir = tempfile::tempdir().unwrap();
    for (name, from, to) in MODELS {
        let model = ex(name);
        let out = dir.path().join("ss.json");
        export(&model, &out, &[]);
        let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert_eq!(v["format"], "aris-state-space");
        let (a, b, c, d) = (
            matrix(&v["a"]),
            matrix(&v["b"]),
            matrix(&v["c"]),
            matrix(&v["d"]),
        );
        let (ins, outs) = (strings(&v["inputs"]), strings(&v["outputs"]));
        let nx = a.nrows();
        assert_eq!((a.ncols(), b.nrows(), c.ncols()), (nx, nx, nx), "{name}");
        assert_eq!((b.ncols(), c.nrows()), (ins.len(), outs.len()), "{name}");
        assert_eq!(strings(&v["states"]).len(), nx);
        let h = |f: &[f64]| {
            f.iter()
                .map(|f| transfer(&a, &b, &c, &d, 2.0 * std::f64::consts::PI * f))
                .collect()
        };
        let worst = worst_error(&model, from, to, &ins, &outs, &h);
        eprintln!("{name}: {nx} states, worst relative error {worst:.2e}");
        assert!(worst <= TOL, "{name}: {worst:e}");
    }
}

/// The physical state: displacements named by their coordinates, then `d/dt` of each (A's
/// rows `ẋ_j = x_{n+j}` exactly, B zero there), and `z = Z x + Zu u` names the coordinates.
#[test]
fn states_are_physical_and_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("h.json");
    export(&ex("braun1980-hydraulic.toml"), &out, &[]);
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(
        strings(&v["states"]),
        ["z_r", "z_f", "z_d", "d/dt z_r", "d/dt z_f", "d/dt z_d"]
    );
    assert_eq!(
        strings(&v["state_kinds"]),
        [
            "displacement",
            "displacement",
            "displacement",
            "velocity",
            "velocity",
            "velocity"
        ]
    );
    let (a, b, z) = (matrix(&v["a"]), matrix(&v["b"]), matrix(&v["z"]));
    for j in 0..3 {
        for k in 0..6 {
            assert_eq!(a[(j, k)], if k == j + 3 { 1.0 } else { 0.0 });
        }
        assert_eq!(b[(j, 0)], 0.0);
    }
    assert_eq!(strings(&v["coordinates"]), ["z_r", "z_f", "z_d"]);
    for i in 0..3 {
        for k in 0..6 {
            assert_eq!(z[(i, k)], if k == i { 1.0 } else { 0.0 });
        }
    }
    assert_eq!(
        strings(&v["outputs"]),
        [
            "transmissibility",
            "acc_r",
            "acc_f",
            "acc_d",
            "dz",
            "delta_p"
        ]
    );
    assert_eq!(v["output_units"][4], "m/N");
    assert!(v["omitted_outputs"].as_array().unwrap().is_empty());
}

/// A generic model with a massless damped coordinate (a first-order state), a massless
/// undamped one the force acts on (condensed statically: Zu ≠ 0) and an acceleration of that
/// point (improper: needs u̇): left out by default, refused when asked for.
const MASSLESS: &str = r#"
[model]
coordinates = ["a", "b", "c"]
[[element]]
kind = "mass"
value = 2.0
on = { a = 1.0 }
[[element]]
kind = "spring"
value = 1000.0
on = { a = 1.0 }
[[element]]
kind = "spring"
value = 500.0
on = { a = 1.0, b = -1.0 }
[[element]]
kind = "damper"
value = 3.0
on = { b = 1.0 }
[[element]]
kind = "spring"
value = 800.0
on = { a = 1.0, c = -1.0 }
[[element]]
kind = "spring"
value = 300.0
on = { c = 1.0 }
[[input]]
name = "f"
on = { c = 1.0 }
[[output]]
name = "xa"
quantity = "displacement"
on = { a = 1.0 }
[[output]]
name = "vb"
quantity = "velocity"
on = { b = 1.0 }
[[output]]
name = "xc"
quantity = "displacement"
on = { c = 1.0 }
[[output]]
name = "ac"
quantity = "acceleration"
on = { c = 1.0 }
"#;

#[test]
fn massless_coordinates_and_an_improper_output() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("massless.toml");
    std::fs::write(&model, MASSLESS).unwrap();
    let m = model.display().to_string();
    let out = dir.path().join("ss.json");
    let o = aris()
        .args(["export", &m, "--state-space"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("left out") && said.contains("ac"), "{said}");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(strings(&v["states"]), ["a", "d/dt a", "b"]);
    assert_eq!(
        strings(&v["state_kinds"]),
        ["displacement", "velocity", "first-order"]
    );
    assert_eq!(strings(&v["outputs"]), ["xa", "vb", "xc"]);
    assert_eq!(strings(&v["omitted_outputs"]), ["ac"]);
    // c = (800 a + f) / 1100: Z's row of c, Zu = 1/1100.
    let (z, zu) = (matrix(&v["z"]), matrix(&v["zu"]));
    assert!((z[(2, 0)] - 800.0 / 1100.0).abs() < 1e-15);
    assert!((zu[(2, 0)] - 1.0 / 1100.0).abs() < 1e-18);
    let (a, b, c, d) = (
        matrix(&v["a"]),
        matrix(&v["b"]),
        matrix(&v["c"]),
        matrix(&v["d"]),
    );
    let ins = strings(&v["inputs"]);
    let outs = strings(&v["outputs"]);
    let h = |f: &[f64]| {
        f.iter()
            .map(|f| transfer(&a, &b, &c, &d, 2.0 * std::f64::consts::PI * f))
            .collect()
    };
    let worst = worst_error(&m, 0.5, 20.0, &ins, &outs, &h);
    assert!(worst <= TOL, "{worst:e}");
    // Asked for by name, the improper output is an error naming it.
    let o = aris()
        .args(["export", &m, "--output", "ac", "--state-space"])
        .arg(dir.path().join("bad.json"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("`ac`") && err.contains("derivative"), "{err}");
    assert!(!dir.path().join("bad.json").exists());
}

/// `--input`/`--output` pick columns of B, D and rows of C, D: bitwise the full export's.
#[test]
fn choosing_inputs_and_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let model = ex("five-axis-system.toml");
    let (full, part) = (dir.path().join("full.json"), dir.path().join("part.json"));
    export(&model, &full, &[]);
    export(
        &model,
        &part,
        &[
            "--input",
            "hub_fz",
            "--input",
            "hub_mx",
            "--output",
            "pilot_seat.az",
        ],
    );
    let read =
        |p: &Path| -> Value { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };
    let (f, p) = (read(&full), read(&part));
    assert_eq!(strings(&p["inputs"]), ["hub_fz", "hub_mx"]);
    assert_eq!(strings(&p["outputs"]), ["pilot_seat.az"]);
    assert_eq!(p["a"], f["a"]);
    let fi = strings(&f["inputs"]);
    let fo = strings(&f["outputs"]);
    let o = fo.iter().position(|x| x == "pilot_seat.az").unwrap();
    for (k, name) in ["hub_fz", "hub_mx"].iter().enumerate() {
        let i = fi.iter().position(|x| x == name).unwrap();
        for r in 0..f["b"].as_array().unwrap().len() {
            assert_eq!(p["b"][r][k], f["b"][r][i]);
        }
        assert_eq!(p["d"][0][k], f["d"][o][i]);
    }
    assert_eq!(p["c"][0], f["c"][o]);
    // An unknown name is an error naming it; nothing is written.
    let bad = dir.path().join("bad.json");
    let o = aris()
        .args(["export", &model, "--input", "hub_fw", "--state-space"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("hub_fw"));
    assert!(!bad.exists());
}

/// Bad output paths: an unknown extension (usage, exit 2), the model file itself, a missing
/// directory, a directory whose parent is a regular file: refused, nothing written or changed.
#[test]
fn bad_output_paths() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.toml");
    std::fs::copy(examples().join("two-dof-absorber.toml"), &model).unwrap();
    let m = model.display().to_string();
    let before = std::fs::read(&model).unwrap();
    let run = |out: &Path| {
        aris()
            .args(["export", &m, "--state-space"])
            .arg(out)
            .output()
            .unwrap()
    };
    let o = run(&dir.path().join("ss.txt"));
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(".json, .npz or .mat"), "{err}");
    assert!(!dir.path().join("ss.txt").exists());
    // The model file, under a name the extension check accepts (a hard link) and as itself.
    let link = dir.path().join("m.mat");
    std::fs::hard_link(&model, &link).unwrap();
    let o = run(&link);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("model file"));
    let o = aris()
        .args(["export", &m, "--state-space", &m])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read(&model).unwrap(), before);
    let o = run(&dir.path().join("missing").join("ss.npz"));
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("does not exist"));
    let o = run(&model.join("ss.npz"));
    assert!(!o.status.success());
    // --input without --state-space is a usage error.
    let o = aris()
        .args(["export", &m, "--matrices"])
        .arg(dir.path().join("m.json"))
        .args(["--input", "f"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let mut left = left;
    left.sort();
    assert_eq!(left, ["m.mat", "m.toml"], "nothing else written");
}

/// `--matrices` and `--state-space` in one run: both files, the same model.
#[test]
fn matrices_and_state_space_together() {
    let dir = tempfile::tempdir().unwrap();
    let (m, s) = (dir.path().join("m.json"), dir.path().join("s.npz"));
    let o = aris()
        .args([
            "--json",
            "export",
            &ex("two-dof-absorber.toml"),
            "--matrices",
        ])
        .arg(&m)
        .arg("--state-space")
        .arg(&s)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["written"].as_array().unwrap().len(), 2);
    assert_eq!(v["state_space"]["states"], 4);
    assert!(m.is_file() && s.is_file());
    // The same file twice is refused.
    let o = aris()
        .args(["export", &ex("two-dof-absorber.toml"), "--matrices"])
        .arg(&m)
        .arg("--state-space")
        .arg(dir.path().join("./m.json"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

fn python() -> Option<PathBuf> {
    let check = |p: &Path| {
        Proc::new(p)
            .args(["-c", "import numpy, scipy.io"])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if let Some(p) = std::env::var_os("ARIS_PYTHON").filter(|p| !p.is_empty()) {
        let p = PathBuf::from(p);
        assert!(
            check(&p),
            "ARIS_PYTHON={} cannot import numpy and scipy",
            p.display()
        );
        return Some(p);
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/pyenv/bin/python");
    [venv, PathBuf::from("python3")]
        .into_iter()
        .find(|p| check(p))
}

/// Reads an exported file as a user would and prints, as JSON, the names and
/// `C (iωI − A)⁻¹ B + D` at the given frequencies (Hz), by numpy.
const READ_AND_EVALUATE: &str = r#"
import json, sys
import numpy as np
path, freqs = sys.argv[1], json.loads(sys.argv[2])
if path.endswith(".npz"):
    with np.load(path) as z:
        A, B, C, D = (z[k] for k in "ABCD")
        names = {k: [str(s) for s in z[k]] for k in ("inputs", "outputs", "output_units", "states")}
        title = str(z["title"])
elif path.endswith(".mat"):
    import scipy.io
    m = scipy.io.loadmat(path)
    A, B, C, D = (m[k] for k in "ABCD")
    names = {k: [str(c[0]) if c.size else "" for c in m[k].ravel()]
             for k in ("inputs", "outputs", "output_units", "states")}
    title = str(m["title"][0]) if m["title"].size else ""
else:
    with open(path) as f:
        j = json.load(f)
    A, B, C, D = (np.array(j[k], dtype=float) for k in "abcd")
    names = {k: j[k] for k in ("inputs", "outputs", "output_units", "states")}
    title = j["title"]
n = A.shape[0]
H = np.array([C @ np.linalg.solve(2j * np.pi * f * np.eye(n) - A, B) + D for f in freqs])
print(json.dumps({"names": names, "title": title, "shape": [A.shape, B.shape, C.shape, D.shape],
                  "re": H.real.tolist(), "im": H.imag.tolist()}))
"#;

/// Every example, every format, read by Python (json / numpy.load / scipy.io.loadmat) and
/// evaluated by numpy: `aris frf`'s response to 1e-9, and the same names in every format.
#[test]
fn export_state_space_to_python() {
    let Some(py) = python() else {
        eprintln!(
            "SKIPPED: no Python with numpy and scipy (set ARIS_PYTHON, e.g. \
             ARIS_PYTHON=\"$(scripts/pyenv.sh)\"): the state-space files were not read by Python"
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut models: Vec<(String, f64, f64)> =
        MODELS.iter().map(|(n, a, b)| (ex(n), *a, *b)).collect();
    let massless = dir.path().join("massless.toml");
    std::fs::write(&massless, MASSLESS).unwrap();
    models.push((massless.display().to_string(), 0.5, 20.0));
    for (model, from, to) in &models {
        let json = dir.path().join("ss.json");
        export(model, &json, &[]);
        let v: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let (ins, outs) = (strings(&v["inputs"]), strings(&v["outputs"]));
        for ext in ["json", "npz", "mat"] {
            let out = dir.path().join(format!("ss.{ext}"));
            if ext != "json" {
                export(model, &out, &[]);
            }
            let h = |f: &[f64]| {
                let o = Proc::new(&py)
                    .args(["-c", READ_AND_EVALUATE])
                    .arg(&out)
                    .arg(serde_json::to_string(f).unwrap())
                    .output()
                    .unwrap();
                assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
                let r: Value = serde_json::from_slice(&o.stdout).unwrap();
                for k in ["inputs", "outputs", "output_units", "states"] {
                    assert_eq!(r["names"][k], v[k], "{model} .{ext}: {k}");
                }
                assert_eq!(r["title"], v["title"], "{model} .{ext}");
                let (re, im) = (r["re"].as_array().unwrap(), r["im"].as_array().unwrap());
                (0..f.len())
                    .map(|k| {
                        let (re, im) = (matrix(&re[k]), matrix(&im[k]));
                        DMatrix::from_fn(re.nrows(), re.ncols(), |i, j| {
                            Complex::new(re[(i, j)], im[(i, j)])
                        })
                    })
                    .collect()
            };
            let worst = worst_error(model, *from, *to, &ins, &outs, &h);
            eprintln!("{model} .{ext}: worst relative error {worst:.2e}");
            assert!(worst <= TOL, "{model} .{ext}: {worst:e}");
        }
    }
}
