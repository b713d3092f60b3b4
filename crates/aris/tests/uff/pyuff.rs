//! Cross-checks with Python's pyuff, the UFF implementation people trust: aris writes →
//! pyuff reads, and pyuff writes → aris reads (58 ASCII and binary, real and complex, even
//! and uneven; 55; 15, 2411, 151, 164). Runs when `ARIS_PYTHON` names an interpreter with
//! pyuff (`scripts/pyenv.sh` makes one) or `python3` imports pyuff; otherwise prints
//! `SKIPPED` and passes.
//!
//! Both readers parse the same decimal text with correctly rounded conversions, so pyuff's
//! numbers and aris's must be identical (compared exactly); against the values written the
//! fields' widths bound the error (1e-12 relative for double precision ordinates).

use std::path::{Path, PathBuf};
use std::process::Command;

use super::*;
use serde_json::Value;

fn python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("ARIS_PYTHON").filter(|p| !p.is_empty()) {
        let p = PathBuf::from(p);
        let ok = Command::new(&p)
            .args(["-c", "import pyuff, numpy"])
            .status()
            .is_ok_and(|s| s.success());
        assert!(
            ok,
            "ARIS_PYTHON={} cannot import pyuff and numpy",
            p.display()
        );
        return Some(p);
    }
    let p = PathBuf::from("python3");
    Command::new(&p)
        .args(["-c", "import pyuff, numpy"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|_| p)
}

fn run_python(py: &Path, script: &str, args: &[&Path]) -> Value {
    let out = Command::new(py)
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "python failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("python prints JSON")
}

/// Turns pyuff's dictionaries into JSON: arrays as lists, complex as `{"re", "im"}`.
const CONVERT: &str = r#"
import json, sys
import numpy as np
import pyuff

def conv(v):
    if isinstance(v, np.ndarray):
        if np.iscomplexobj(v):
            return {"re": v.real.tolist(), "im": v.imag.tolist()}
        return v.tolist()
    if isinstance(v, (complex, np.complexfloating)):
        return {"re": float(v.real), "im": float(v.imag)}
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, (list, tuple)):
        return [conv(x) for x in v]
    return v

def read(path):
    sets = pyuff.UFF(path).read_sets()
    if isinstance(sets, dict):
        sets = [sets]
    return [{k: conv(v) for k, v in s.items()} for s in sets]
"#;

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("an array, not {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// pyuff's `data` (or `r1`) as real and imaginary parts.
fn re_im(v: &Value) -> (Vec<f64>, Vec<f64>) {
    if v.get("re").is_some() {
        (f64s(&v["re"]), f64s(&v["im"]))
    } else {
        let r = f64s(v);
        let n = r.len();
        (r, vec![0.0; n])
    }
}

fn exact(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(x == y, "{what}[{k}]: pyuff {x:e} vs aris {y:e}");
    }
}

fn skipped() -> bool {
    if python().is_none() {
        // Straight to the process' standard error, not through the test harness' capture,
        // so the skip shows in a normal `cargo test` run.
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED: pyuff not available (set ARIS_PYTHON, e.g. ARIS_PYTHON=\"$(scripts/pyenv.sh)\"): the pyuff round trips did not run"
        );
        return true;
    }
    false
}

#[test]
fn pyuff_reads_what_aris_writes() {
    if skipped() {
        return;
    }
    let py = python().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut files: Vec<(PathBuf, Uff58)> = Vec::new();
    for complex in [false, true] {
        for even in [false, true] {
            for precision in [Precision::Single, Precision::Double] {
                for binary in [false, true] {
                    let enc = if binary {
                        Encoding::Binary {
                            little_endian: true,
                        }
                    } else {
                        Encoding::Ascii
                    };
                    let f = sample58(complex, even, precision, enc);
                    let p = dir
                        .path()
                        .join(format!("a58_{complex}_{even}_{precision:?}_{binary}.uff"));
                    std::fs::write(&p, uff::write(&[Dataset::Function(f.clone())]).unwrap())
                        .unwrap();
                    files.push((p, f));
                }
            }
        }
    }
    let paths: Vec<&Path> = files.iter().map(|(p, _)| p.as_path()).collect();
    let script = format!("{CONVERT}\nprint(json.dumps([read(p) for p in sys.argv[1:]]))\n");
    let got = run_python(&py, &script, &paths);
    for ((path, orig), sets) in files.iter().zip(got.as_array().unwrap()) {
        let what = path.file_name().unwrap().to_string_lossy().to_string();
        let s = &sets[0];
        let mine = read_one58(&std::fs::read(path).unwrap());
        // Identical numbers: pyuff's reading and aris's of the same file.
        let (pr, pi) = re_im(&s["data"]);
        let (ar, ai) = parts(&mine.ordinate);
        exact(&pr, &ar, &format!("{what} re"));
        exact(&pi, &ai, &format!("{what} im"));
        exact(&f64s(&s["x"]), &mine.x(), &format!("{what} x"));
        // Against the values written.
        let single = orig.precision == Precision::Single;
        let binary = matches!(orig.encoding, Encoding::Binary { .. });
        let rel = match (binary, single) {
            (true, false) => 0.0,
            (true, true) => 6e-8,
            (false, false) => 1e-12,
            (false, true) => E13,
        };
        let (or, oi) = parts(&orig.ordinate);
        assert_close(&pr, &or, rel, &format!("{what} re vs written"));
        assert_close(&pi, &oi, rel, &format!("{what} im vs written"));
        let rel_x = if binary && !single {
            0.0
        } else if binary {
            6e-8
        } else {
            E13
        };
        assert_close(
            &f64s(&s["x"]),
            &orig.x(),
            rel_x,
            &format!("{what} x vs written"),
        );
        // Header fields.
        assert_eq!(s["type"], 58);
        assert_eq!(s["binary"], i64::from(binary), "{what}");
        assert_eq!(s["func_type"], 4);
        assert_eq!(s["rsp_node"], 12);
        assert_eq!(s["rsp_dir"], 3);
        assert_eq!(s["ref_node"], 1);
        assert_eq!(s["ref_dir"], -3);
        assert_eq!(s["rsp_ent_name"], "fuselage");
        assert_eq!(s["id1"], "transmissibility / force_r");
        assert_eq!(s["ord_data_type"], mine.ordinate_data_type());
        assert_eq!(s["abscissa_axis_units_lab"], "Hz");
        assert_eq!(s["ordinate_axis_units_lab"], "m/s^2");
        assert_eq!(s["orddenom_spec_data_type"], 13);
    }

    // 55 (the variants pyuff reads: real 3 and 6 values per node, complex 3), 15, 2411,
    // 151, 164.
    let nodes = vec![1i64, 2, 3];
    let r3 = values(9, 7);
    let r6 = values(18, 8);
    let c3: Vec<C64> = values(9, 9)
        .into_iter()
        .zip(values(9, 10))
        .map(|(a, b)| C64::new(a, b))
        .collect();
    let base = Uff55 {
        id: std::array::from_fn(|_| "NONE".to_string()),
        model_type: 1,
        analysis: Analysis55::NormalMode {
            load_case: 1,
            mode: 2,
            frequency_hz: 17.0446,
            modal_mass: 1.25,
            viscous_damping_ratio: 0.00222,
            hysteretic_damping_ratio: 0.0,
        },
        data_characteristic: 2,
        specific_data_type: 8,
        values_per_node: 3,
        nodes: nodes.clone(),
        values: NodeValues::Real(r3.clone()),
    };
    let six = Uff55 {
        data_characteristic: 3,
        values_per_node: 6,
        values: NodeValues::Real(r6.clone()),
        ..base.clone()
    };
    let cplx = Uff55 {
        analysis: Analysis55::ComplexMode {
            second_order: false,
            load_case: 1,
            mode: 3,
            eigenvalue: C64::new(-0.2375, 107.09),
            modal_a: C64::new(0.0, 0.0),
            modal_b: C64::new(0.0, 0.0),
        },
        values: NodeValues::Complex(c3.clone()),
        ..base.clone()
    };
    let xyz = |k: usize| [values(3, 20 + k as u64)[0], -0.5 * k as f64, 1.0 / 3.0];
    let pts: Vec<Node> = (0..3).map(|k| Node::new(k as i64 + 1, xyz(k))).collect();
    let header = Uff151 {
        model_name: "model.toml".into(),
        description: "aris test".into(),
        db_app: "aris".into(),
        program: "aris".into(),
        version: (1, 0, 0),
        ..Uff151::default()
    };
    let sets = vec![
        Dataset::Header(header),
        Dataset::Units(Uff164::si()),
        Dataset::Nodes15(pts.clone()),
        Dataset::Nodes2411(pts.clone()),
        Dataset::Modal(base.clone()),
        Dataset::Modal(six.clone()),
        Dataset::Modal(cplx.clone()),
    ];
    let p = dir.path().join("mixed.uff");
    std::fs::write(&p, uff::write(&sets).unwrap()).unwrap();
    let got = run_python(
        &py,
        &format!("{CONVERT}\nprint(json.dumps(read(sys.argv[1])))\n"),
        &[&p],
    );
    let got = got.as_array().unwrap();
    assert_eq!(got.len(), 7);
    let mine = uff::read(&std::fs::read(&p).unwrap()).unwrap();
    assert_eq!(got[0]["model_name"], "model.toml");
    assert_eq!(got[0]["program"], "aris");
    assert_eq!(got[1]["units_code"], 1);
    assert_eq!(got[1]["length"], 1.0);
    assert_eq!(got[1]["temp_offset"], 273.15);
    for (k, kind) in [(2usize, 15), (3, 2411)] {
        assert_eq!(got[k]["type"], kind);
        let (Dataset::Nodes15(n) | Dataset::Nodes2411(n)) = &mine.entries[k].dataset else {
            panic!()
        };
        for (c, key) in ["x", "y", "z"].iter().enumerate() {
            let a: Vec<f64> = n.iter().map(|n| n.xyz[c]).collect();
            exact(&f64s(&got[k][key]), &a, &format!("{kind} {key}"));
            let o: Vec<f64> = pts.iter().map(|n| n.xyz[c]).collect();
            let rel = if kind == 15 { E13 } else { 0.0 };
            assert_close(&a, &o, rel, &format!("{kind} {key} vs written"));
        }
        assert_eq!(f64s(&got[k]["node_nums"]), vec![1.0, 2.0, 3.0]);
    }
    let mine55: Vec<&Uff55> = mine.modal().collect();
    for (j, orig) in [base, six, cplx].iter().enumerate() {
        let s = &got[4 + j];
        let m = mine55[j];
        assert_eq!(f64s(&s["node_nums"]), vec![1.0, 2.0, 3.0]);
        let ndv = orig.values_per_node;
        for d in 0..ndv {
            let key = format!("r{}", d + 1);
            let (pr, pi) = re_im(&s[key.as_str()]);
            let a: Vec<C64> = (0..3).map(|i| m.value(i, d).unwrap()).collect();
            let o: Vec<C64> = (0..3).map(|i| orig.value(i, d).unwrap()).collect();
            exact(&pr, &a.iter().map(|c| c.re).collect::<Vec<_>>(), &key);
            exact(&pi, &a.iter().map(|c| c.im).collect::<Vec<_>>(), &key);
            assert_close(&pr, &o.iter().map(|c| c.re).collect::<Vec<_>>(), E13, &key);
            assert_close(&pi, &o.iter().map(|c| c.im).collect::<Vec<_>>(), E13, &key);
        }
        match &orig.analysis {
            Analysis55::NormalMode {
                frequency_hz,
                modal_mass,
                viscous_damping_ratio,
                mode,
                ..
            } => {
                assert_eq!(s["freq"], *frequency_hz);
                assert_eq!(s["modal_m"], *modal_mass);
                assert_eq!(s["modal_damp_vis"], *viscous_damping_ratio);
                assert_eq!(s["mode_n"], *mode);
            }
            Analysis55::ComplexMode {
                eigenvalue, mode, ..
            } => {
                assert_eq!(s["eig"]["re"], eigenvalue.re);
                assert_eq!(s["eig"]["im"], eigenvalue.im);
                assert_eq!(s["mode_n"], *mode);
            }
            _ => unreachable!(),
        }
    }
}

/// Writes, with pyuff, one file per 58 variant (and 55, 15, 2411, 151, 164), and prints the
/// values given to pyuff and pyuff's own reading of each file.
const PYUFF_WRITES: &str = r#"
out_dir = sys.argv[1]
rng = np.random.default_rng(1980)
n = 23
x_even = 1.0 + 0.5 * np.arange(n)
x_uneven = np.round(np.geomspace(1.0, 100.0, n), 3)
result = []

def write(name, sets, force_double=True):
    path = out_dir + "/" + name
    # "add" to a new file: pyuff 2.5.8's "overwrite" reopens the file for the binary data
    # of a 58b set and so erases the header it has just written.
    pyuff.UFF(path).write_sets(sets, mode="add", force_double=force_double)
    return path

for binary in (0, 1):
    for complex_ in (False, True):
        for even in (True, False):
            for single in ((False, True) if binary == 0 else (False,)):
                y = rng.standard_normal(n) * 10.0 ** rng.integers(-5, 5, n)
                if complex_:
                    y = y + 1j * rng.standard_normal(n)
                x = x_even if even else x_uneven
                odt = (5 if single else 6) if complex_ else (2 if single else 4)
                d = pyuff.prepare_58(
                    binary=binary, func_type=4, rsp_node=101, rsp_dir=3, ref_node=1,
                    ref_dir=-3, data=y, x=x, id1="pyuff set", rsp_ent_name="resp",
                    ref_ent_name="ref", abscissa_spacing=1 if even else 0,
                    abscissa_spec_data_type=18, ordinate_spec_data_type=12,
                    orddenom_spec_data_type=13, ord_data_type=odt,
                    ordinate_axis_units_lab="m/s^2")
                name = "p58_b%d_c%d_e%d_s%d.uff" % (binary, complex_, even, single)
                path = write(name, [d], force_double=not single)
                result.append({"path": path, "kind": 58, "binary": binary, "complex": complex_,
                               "even": even, "single": single, "x": x.tolist(),
                               "y": conv(np.asarray(y)), "read": read(path)})

nodes = np.array([1, 2, 3, 4])
r = [rng.standard_normal(4) for _ in range(6)]
c = [rng.standard_normal(4) + 1j * rng.standard_normal(4) for _ in range(3)]
sets = [
    pyuff.prepare_151(model_name="pyuff model", description="written by pyuff", db_app="pyuff",
                      date_db_created="14-Dec-26", time_db_created="21:00:00", version_db1=1,
                      version_db2=0, file_type=0, date_db_saved="14-Dec-26",
                      time_db_saved="21:00:00", program="pyuff", date_db_written="14-Dec-26",
                      time_db_written="21:00:00"),
    pyuff.prepare_164(units_code=1, units_description="SI", temp_mode=1, length=1.0,
                      force=1.0, temp=1.0, temp_offset=273.15),
    pyuff.prepare_15(node_nums=nodes, def_cs=np.zeros(4, int), disp_cs=np.zeros(4, int),
                     color=np.ones(4, int), x=r[0], y=r[1], z=r[2]),
    pyuff.prepare_2411(node_nums=nodes, def_cs=np.zeros(4, int), disp_cs=np.zeros(4, int),
                       color=np.ones(4, int), x=r[3], y=r[4], z=r[5]),
    pyuff.prepare_55(model_type=1, analysis_type=2, data_ch=2, spec_data_type=8, data_type=2,
                     n_data_per_node=3, r1=r[0], r2=r[1], r3=r[2], load_case=1, mode_n=1,
                     freq=17.0446, modal_m=2.5, modal_damp_vis=0.00222, modal_damp_his=0.0,
                     node_nums=nodes),
    pyuff.prepare_55(model_type=1, analysis_type=2, data_ch=3, spec_data_type=8, data_type=2,
                     n_data_per_node=6, r1=r[0], r2=r[1], r3=r[2], r4=r[3], r5=r[4], r6=r[5],
                     load_case=1, mode_n=2, freq=27.25, modal_m=1.0, modal_damp_vis=0.01,
                     modal_damp_his=0.0, node_nums=nodes),
    pyuff.prepare_55(model_type=1, analysis_type=3, data_ch=2, spec_data_type=8, data_type=5,
                     n_data_per_node=3, r1=c[0], r2=c[1], r3=c[2], load_case=1, mode_n=3,
                     eig=-0.25 + 107.1j, modal_a=1.5 - 0.5j, modal_b=2j, node_nums=nodes),
]
path = write("p_mixed.uff", sets)
result.append({"path": path, "kind": 0, "sets": [{k: conv(v) for k, v in s.items()} for s in sets], "read": read(path)})

# The shapes of pyuff's own tests (tests/test_58.py), written the way they write them.
# test_write_read_58: three complex FRFs on integer frequencies, ASCII, binary, ASCII, in one
# file written set by set.
np.random.seed(0)
frequency = np.arange(10)
path = out_dir + "/suite_write_read_58.uff"
for i, b in enumerate([0, 1, 0]):
    acc = np.random.normal(size=len(frequency)) + 1j * np.random.normal(size=len(frequency))
    d = pyuff.prepare_58(binary=b, func_type=4, rsp_node=1, rsp_dir=1, ref_dir=1,
                         ref_node=i + 1, data=acc, x=frequency, id1="id1",
                         rsp_ent_name="TestCase", ref_ent_name="TestCase", abscissa_spacing=1,
                         abscissa_spec_data_type=18, ordinate_spec_data_type=12,
                         orddenom_spec_data_type=13)
    pyuff.UFF(path)._write_set(d, "add")
result.append({"path": path, "kind": "suite", "read": read(path)})
# test_write_read_func_type_0: a real time signal, even spacing.
path = out_dir + "/suite_func_type_0.uff"
d = pyuff.prepare_58(binary=0, func_type=0, rsp_node=0, rsp_dir=0, ref_node=0, ref_dir=0,
                     data=np.array([1.0, 2.0, 3.0, 4.0]), x=np.array([0.0, 1.0, 2.0, 3.0]),
                     id1="TestFuncType0", rsp_ent_name="TestEntity", ref_ent_name="TestEntity",
                     abscissa_spacing=1, abscissa_spec_data_type=17, ordinate_spec_data_type=2,
                     orddenom_spec_data_type=0)
pyuff.UFF(path).write_sets([d], mode="overwrite")
result.append({"path": path, "kind": "suite", "read": read(path)})
# test_double_uneven: a PSD on uneven frequencies, the full dictionary with None set to 0.
for k, (y, x) in enumerate([([1.0, 2.0, 2.0, 4.0, 1.0], [20.0, 100, 300, 500, 2000]),
                            ([1.0, 2.0, 2.0, 4.0], [20.0, 100, 300, 500])]):
    path = out_dir + "/suite_double_uneven_%d.uff" % k
    s = pyuff.prepare_58(binary=None, id1="my_test", func_type=9, ver_num=0, load_case_id=0,
                         rsp_ent_name="CH1", rsp_node=0, rsp_dir=1, ord_data_type=4,
                         num_pts=len(y), abscissa_spacing=0, abscissa_spec_data_type=18,
                         ordinate_spec_data_type=12, data=y, x=x, return_full_dict=True)
    for key, value in s.items():
        if value is None:
            s[key] = 0
    pyuff.UFF(path)._write_set(s, "add")
    result.append({"path": path, "kind": "suite", "read": read(path)})
# test_write_read_58_utf8_headers: non-ASCII ID lines and entity names, ASCII and binary.
for b in (0, 1):
    path = out_dir + "/suite_utf8_%d.uff" % b
    f = np.arange(10, dtype=float)
    d = pyuff.prepare_58(binary=b, func_type=4, rsp_node=1, rsp_dir=1, ref_dir=1, ref_node=1,
                         data=np.random.normal(size=10) + 1j * np.random.normal(size=10), x=f,
                         id1="Time for 车速", id2="Ünit tëst àcc", id3="Données résultat",
                         rsp_ent_name="Tëst", ref_ent_name="Rëf", abscissa_spacing=1,
                         abscissa_spec_data_type=18, ordinate_spec_data_type=12,
                         orddenom_spec_data_type=13)
    pyuff.UFF(path)._write_set(d, "add")
    result.append({"path": path, "kind": "suite", "read": read(path)})
print(json.dumps(result))
"#;

#[test]
fn aris_reads_what_pyuff_writes() {
    if skipped() {
        return;
    }
    let py = python().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let got = run_python(&py, &format!("{CONVERT}\n{PYUFF_WRITES}"), &[dir.path()]);
    let got = got.as_array().unwrap();
    let mut n58 = 0;
    let mut n_suite = 0;
    for g in got {
        let path = PathBuf::from(g["path"].as_str().unwrap());
        let what = path.file_name().unwrap().to_string_lossy().to_string();
        let bytes = std::fs::read(&path).unwrap();
        let file = uff::read(&bytes).unwrap_or_else(|e| panic!("{what}: {e}"));
        if g["kind"] == 58 {
            n58 += 1;
            let f = read_one58(&bytes);
            let p = &g["read"][0];
            // Identical to pyuff's own reading of its file.
            let (pr, pi) = re_im(&p["data"]);
            let (ar, ai) = parts(&f.ordinate);
            exact(&ar, &pr, &format!("{what} re"));
            exact(&ai, &pi, &format!("{what} im"));
            exact(&f.x(), &f64s(&p["x"]), &format!("{what} x"));
            // Against the values pyuff was given (it writes %20.11e: 12 digits; abscissa and
            // single precision %13.5e: 6 digits).
            let binary = g["binary"] == 1;
            let single = g["single"].as_bool().unwrap();
            let rel = if binary {
                0.0
            } else if single {
                E13
            } else {
                5e-12
            };
            let (yr, yi) = re_im(&g["y"]);
            assert_close(&ar, &yr, rel, &format!("{what} re vs given"));
            assert_close(&ai, &yi, rel, &format!("{what} im vs given"));
            let rel_x = if binary { 0.0 } else { E13 };
            assert_close(&f.x(), &f64s(&g["x"]), rel_x, &format!("{what} x vs given"));
            assert_eq!(f.encoding != Encoding::Ascii, binary, "{what}");
            assert_eq!(f.precision == Precision::Single, single, "{what}");
            assert_eq!(
                matches!(f.ordinate, Ordinate::Complex(_)),
                g["complex"] == true
            );
            assert_eq!(
                matches!(f.abscissa, Abscissa::Even { .. }),
                g["even"] == true
            );
            assert_eq!(f.response.node, 101);
            assert_eq!(f.response.direction, 3);
            assert_eq!(f.reference.direction, -3);
            assert_eq!(f.response.entity, "resp");
            assert_eq!(f.id[0], "pyuff set");
            assert_eq!(f.ordinate_axis.units, "m/s^2");
            assert_eq!(f.denominator_axis.data_type, 13);
            continue;
        }
        if g["kind"] == "suite" {
            // pyuff's own test shapes: every 58 set as pyuff reads it.
            let sets: Vec<&Uff58> = file.functions().collect();
            let read = g["read"].as_array().unwrap();
            assert_eq!(sets.len(), read.len(), "{what}");
            for (f, p) in sets.iter().zip(read) {
                let (pr, pi) = re_im(&p["data"]);
                let (ar, ai) = parts(&f.ordinate);
                exact(&ar, &pr, &format!("{what} re"));
                exact(&ai, &pi, &format!("{what} im"));
                exact(&f.x(), &f64s(&p["x"]), &format!("{what} x"));
                assert_eq!(i64::from(f.function_type), p["func_type"].as_i64().unwrap());
                for (k, key) in ["id1", "id2", "id3"].iter().enumerate() {
                    if let Some(t) = p[key].as_str() {
                        assert_eq!(f.id[k], t, "{what} {key}");
                    }
                }
                assert_eq!(
                    f.response.entity,
                    p["rsp_ent_name"].as_str().unwrap(),
                    "{what}"
                );
                assert_eq!(
                    f.reference.entity,
                    p["ref_ent_name"].as_str().unwrap_or("NONE")
                );
                assert_eq!(f.response.node, p["rsp_node"].as_i64().unwrap(), "{what}");
                assert_eq!(
                    i64::from(f.response.direction),
                    p["rsp_dir"].as_i64().unwrap()
                );
                assert_eq!(
                    f.reference.node,
                    p["ref_node"].as_i64().unwrap_or(0),
                    "{what}"
                );
                assert_eq!(f.encoding != Encoding::Ascii, p["binary"] == 1, "{what}");
            }
            n_suite += 1;
            continue;
        }
        // The mixed file: 151, 164, 15, 2411, 55 ×3.
        let read = g["read"].as_array().unwrap();
        assert_eq!(file.entries.len(), 7, "{:?}", file.notes);
        let Dataset::Header(h) = &file.entries[0].dataset else {
            panic!()
        };
        assert_eq!(h.model_name, "pyuff model");
        assert_eq!(h.program, "pyuff");
        let Dataset::Units(u) = &file.entries[1].dataset else {
            panic!()
        };
        assert_eq!(
            (u.code, u.factors, u.temperature_offset),
            (1, [1.0; 3], 273.15)
        );
        for k in [2usize, 3] {
            let (Dataset::Nodes15(n) | Dataset::Nodes2411(n)) = &file.entries[k].dataset else {
                panic!()
            };
            for (c, key) in ["x", "y", "z"].iter().enumerate() {
                let a: Vec<f64> = n.iter().map(|n| n.xyz[c]).collect();
                exact(&a, &f64s(&read[k][key]), &format!("nodes {k} {key}"));
                let rel = if k == 2 { E13 } else { 0.0 };
                assert_close(
                    &a,
                    &f64s(&g["sets"][k][key]),
                    rel,
                    &format!("nodes {k} {key} vs given"),
                );
            }
            let labels: Vec<i64> = n.iter().map(|n| n.label).collect();
            assert_eq!(labels, vec![1, 2, 3, 4]);
        }
        let modal: Vec<&Uff55> = file.modal().collect();
        for (j, m) in modal.iter().enumerate() {
            let given = &g["sets"][4 + j];
            let pread = &read[4 + j];
            assert_eq!(m.nodes, vec![1, 2, 3, 4]);
            for d in 0..m.values_per_node {
                let key = format!("r{}", d + 1);
                let a: Vec<C64> = (0..4).map(|i| m.value(i, d).unwrap()).collect();
                let (pr, pi) = re_im(&pread[key.as_str()]);
                exact(&a.iter().map(|c| c.re).collect::<Vec<_>>(), &pr, &key);
                exact(&a.iter().map(|c| c.im).collect::<Vec<_>>(), &pi, &key);
                let (gr, gi) = re_im(&given[key.as_str()]);
                assert_close(&a.iter().map(|c| c.re).collect::<Vec<_>>(), &gr, E13, &key);
                assert_close(&a.iter().map(|c| c.im).collect::<Vec<_>>(), &gi, E13, &key);
            }
            match &m.analysis {
                Analysis55::NormalMode {
                    frequency_hz,
                    modal_mass,
                    viscous_damping_ratio,
                    ..
                } => {
                    assert_eq!(*frequency_hz, given["freq"].as_f64().unwrap());
                    assert_eq!(*modal_mass, given["modal_m"].as_f64().unwrap());
                    assert_eq!(
                        *viscous_damping_ratio,
                        given["modal_damp_vis"].as_f64().unwrap()
                    );
                }
                Analysis55::ComplexMode {
                    eigenvalue,
                    modal_a,
                    modal_b,
                    mode,
                    ..
                } => {
                    assert_eq!(*eigenvalue, C64::new(-0.25, 107.1));
                    assert_eq!(*modal_a, C64::new(1.5, -0.5));
                    assert_eq!(*modal_b, C64::new(0.0, 2.0));
                    assert_eq!(*mode, 3);
                }
                other => panic!("{other:?}"),
            }
        }
        assert_eq!(modal.len(), 3);
    }
    assert_eq!(n58, 12, "8 binary/ASCII double + 4 ASCII single 58 sets");
    assert_eq!(n_suite, 6, "the files of pyuff's own test shapes");
}
