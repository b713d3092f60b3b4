//! Models given as matrices (`[matrices]`: inline, MatrixMarket `.mtx`, numpy `.npy`) against
//! the same models written as elements: the same FRF (every channel at 60 frequencies), damped
//! modes and antiresonances, to 1e-12, for the example generic models and random element models,
//! and for files that combine both forms; each bad input is one clear error.
//!
//! Tolerance: written with shortest round-trip decimals, the matrices are the element form's
//! assembled M, C, K bit for bit, so the values the analyses see are the same; what differs is
//! the unit-weight pattern (a matrix's from its pivoted Cholesky terms, the elements' from their
//! combinations), which only decides the null spaces — the same here — and the order of
//! rank-one sums in the combined forms (rounding, ~1e-16). 1e-12 relative (with a floor of
//! 1e-12 of the channel's largest value, for points near a notch) leaves room for that.

use aris::config::Model;
use aris::frf::frequency_response;
use aris::modes::modes;
use aris::zeros::path_zeros;
use aris::Error;
use nalgebra::DMatrix;

const REL: f64 = 1e-12;
/// Matrices and elements combined sum the same terms in another order: each entry of K differs
/// by rounding (ε|K_ij|), which the response of a free or nearly free model at the lowest
/// frequency amplifies by the dynamic stiffness' condition, k_max/(ω_min² m_min) ≈ 1e6/(3.7 ×
/// 0.1) here. Measured: at most 4.2e-12 over the 40 random models (the pure matrix forms: 0,
/// bit for bit); 1e-10 leaves a factor 25.
const COMBINED: f64 = 1e-10;

fn repo_file(rel: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(rel);
    std::fs::read_to_string(path).unwrap()
}

/// A resolver over in-memory files.
fn files(list: Vec<(String, Vec<u8>)>) -> impl Fn(&str) -> Result<Vec<u8>, String> {
    move |n: &str| {
        list.iter()
            .find(|f| f.0 == n)
            .map(|f| f.1.clone())
            .ok_or_else(|| format!("cannot read {n}: no such file"))
    }
}

/// The same FRF, modes and zeros to `rel` (see the module docs): FRF values within
/// `rel·(|y| + max|y|)` of the channel; eigenvalues and zeros within `rel·|λ| + 0.1·rel·|λ_max|`
/// (the nonsymmetric eigensolver's backward error is a fraction of ‖A‖ ≥ |λ_max|, and the two
/// forms may order the state differently, their patterns being different matrices with the
/// same null spaces).
fn assert_same(a: &Model, b: &Model, what: &str) {
    assert_within(a, b, REL, what)
}

fn assert_within(a: &Model, b: &Model, rel: f64, what: &str) {
    let (la, lb) = (&a.linear, &b.linear);
    assert_eq!(la.coordinates(), lb.coordinates(), "{what}");
    assert_eq!(la.outputs().len(), lb.outputs().len(), "{what}");
    let pairs: Vec<(usize, usize)> = (0..la.outputs().len())
        .flat_map(|o| (0..la.inputs().len()).map(move |i| (o, i)))
        .collect();
    let f: Vec<f64> = (0..60)
        .map(|k| 0.3 * (1000.0f64).powf(k as f64 / 59.0) + 0.0123)
        .collect();
    let ha = frequency_response(la, &pairs, &f).unwrap();
    let hb = frequency_response(lb, &pairs, &f).unwrap();
    let mut worst = 0.0f64;
    for (ca, cb) in ha.channels.iter().zip(&hb.channels) {
        let max = cb.values.iter().map(|v| v.norm()).fold(0.0, f64::max);
        for (k, (x, y)) in ca.values.iter().zip(&cb.values).enumerate() {
            worst = worst.max((x - y).norm() / (y.norm() + max));
            assert!(
                (x - y).norm() <= rel * (y.norm() + max),
                "{what}: {} → {} at {} Hz: {x} vs {y}",
                ca.input,
                ca.output,
                f[k]
            );
        }
    }
    if std::env::var_os("ARIS_WORST").is_some() {
        eprintln!("{what}: worst FRF difference {worst:.1e} (of |y| + max|y|)");
    }
    let (ma, mb) = (modes(la).unwrap(), modes(lb).unwrap());
    assert_eq!(ma.modes.len(), mb.modes.len(), "{what}");
    assert_eq!(ma.rigid_body.len(), mb.rigid_body.len(), "{what}");
    let lmax = mb
        .modes
        .iter()
        .map(|m| m.eigenvalue.norm())
        .fold(0.0, f64::max);
    for (x, y) in ma.modes.iter().zip(&mb.modes) {
        assert!(
            (x.eigenvalue - y.eigenvalue).norm() <= rel * (y.eigenvalue.norm() + 0.1 * lmax),
            "{what}: mode {} vs {}",
            x.eigenvalue,
            y.eigenvalue
        );
    }
    for o in 0..la.outputs().len() {
        let (za, zb) = (path_zeros(la, o, 0), path_zeros(lb, o, 0));
        match (za, zb) {
            (Ok(za), Ok(zb)) => {
                assert_eq!(za.antiresonances.len(), zb.antiresonances.len(), "{what}");
                assert_eq!(za.at_origin, zb.at_origin, "{what}");
                assert_eq!(za.real.len(), zb.real.len(), "{what}");
                for (x, y) in za.antiresonances.iter().zip(&zb.antiresonances) {
                    assert!(
                        (x.s - y.s).norm() <= rel * (y.s.norm() + 0.1 * lmax),
                        "{what}: output {o}: zero {} vs {}",
                        x.s,
                        y.s
                    );
                }
            }
            (Err(ea), Err(eb)) => assert_eq!(ea, eb, "{what}"),
            (za, zb) => panic!("{what}: output {o}: {za:?} vs {zb:?}"),
        }
    }
}

/// How a matrix is written.
#[derive(Clone, Copy, Debug)]
enum Form {
    Inline,
    MtxCoordinate,
    MtxArray,
    Npy,
    NpyFortran,
    NpyBigEndian,
}

fn inline(a: &DMatrix<f64>) -> String {
    let rows: Vec<String> = (0..a.nrows())
        .map(|i| {
            let r: Vec<String> = (0..a.ncols()).map(|j| format!("{:?}", a[(i, j)])).collect();
            format!("[{}]", r.join(", "))
        })
        .collect();
    format!("[{}]", rows.join(", "))
}

/// MatrixMarket text: `coordinate real symmetric` (lower triangle, nonzeros) or
/// `array real general` (column-major).
fn mtx(a: &DMatrix<f64>, coordinate: bool) -> Vec<u8> {
    let n = a.nrows();
    let mut s = String::new();
    if coordinate {
        let mut entries = Vec::new();
        for j in 0..n {
            for i in j..n {
                if a[(i, j)] != 0.0 {
                    entries.push(format!("{} {} {:?}", i + 1, j + 1, a[(i, j)]));
                }
            }
        }
        s.push_str("%%MatrixMarket matrix coordinate real symmetric\n% written by aris tests\n");
        s.push_str(&format!("{n} {n} {}\n", entries.len()));
        for e in entries {
            s.push_str(&e);
            s.push('\n');
        }
    } else {
        s.push_str("%%MatrixMarket matrix array real general\n");
        s.push_str(&format!("{n} {n}\n"));
        for j in 0..n {
            for i in 0..n {
                s.push_str(&format!("{:?}\n", a[(i, j)]));
            }
        }
    }
    s.into_bytes()
}

/// A `.npy` file by hand, per the format (version 1.0): magic, header length, the header dict
/// padded with spaces to a multiple of 64 bytes ending in `\n`, then the data.
fn npy_raw(descr: &str, fortran: bool, shape: &[usize], data: &[u8]) -> Vec<u8> {
    let shape_s = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape_s}, }}",
        if fortran { "True" } else { "False" }
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(data);
    out
}

fn npy(a: &DMatrix<f64>, form: Form) -> Vec<u8> {
    let n = a.nrows();
    match form {
        // The crate's writer (C order, little-endian float64).
        Form::Npy => {
            let mut buf = Vec::new();
            {
                use npyz::WriterBuilder;
                let mut w = npyz::WriteOptions::<f64>::new()
                    .default_dtype()
                    .shape(&[n as u64, n as u64])
                    .writer(&mut buf)
                    .begin_nd()
                    .unwrap();
                for i in 0..n {
                    for j in 0..n {
                        w.push(&a[(i, j)]).unwrap();
                    }
                }
                w.finish().unwrap();
            }
            buf
        }
        Form::NpyFortran => {
            let data: Vec<u8> = a.as_slice().iter().flat_map(|v| v.to_le_bytes()).collect();
            npy_raw("<f8", true, &[n, n], &data)
        }
        Form::NpyBigEndian => {
            let mut data = Vec::new();
            for i in 0..n {
                for j in 0..n {
                    data.extend(a[(i, j)].to_be_bytes());
                }
            }
            npy_raw(">f8", false, &[n, n], &data)
        }
        _ => unreachable!(),
    }
}

/// The TOML value of matrix `key` in `form`, adding its file to `out` when it has one.
fn matrix_value(
    a: &DMatrix<f64>,
    key: &str,
    form: Form,
    out: &mut Vec<(String, Vec<u8>)>,
) -> String {
    let (name, bytes) = match form {
        Form::Inline => return inline(a),
        Form::MtxCoordinate => (format!("{key}.mtx"), mtx(a, true)),
        Form::MtxArray => (format!("{key}-array.mtx"), mtx(a, false)),
        f => (format!("{key}-{f:?}.npy"), npy(a, f)),
    };
    out.push((name.clone(), bytes));
    format!("{{ file = \"{name}\" }}")
}

/// The element form of `source` rewritten with its finite masses, springs and dampers as
/// matrices (each in `form`, on all coordinates), rigid links kept as elements, force outputs
/// as the displacement or velocity outputs they are (`k a·z`, `c a·ż`); `keep` elements (by
/// name) stay elements and out of the matrices.
fn as_matrices(source: &str, form: [Form; 3], keep: &[&str]) -> (String, Vec<(String, Vec<u8>)>) {
    let model = Model::from_toml(source).unwrap();
    let mut doc: toml::Table = toml::from_str(source).unwrap();
    let elements = doc.remove("element").unwrap();
    let elements = elements.as_array().unwrap();
    let named = |e: &toml::Value| e.get("name").and_then(|n| n.as_str()).map(str::to_string);
    let lm = &model.linear;
    // Matrices from the elements that go: a model of only those.
    let mut only = doc.clone();
    let mut rest = Vec::new();
    let mut moved = Vec::new();
    for e in elements {
        let rigid = e.get("value").and_then(|v| v.as_str()) == Some("inf");
        if rigid || named(e).is_some_and(|n| keep.contains(&n.as_str())) {
            rest.push(e.clone());
        } else {
            moved.push(e.clone());
        }
    }
    only.insert("element".into(), toml::Value::Array(moved));
    only.remove("output"); // a force output may name a kept element
    let asm = Model::from_toml(&toml::to_string(&only).unwrap())
        .unwrap()
        .linear
        .assemble();
    // Force outputs become the motions they observe.
    if let Some(outputs) = doc.get_mut("output").and_then(|o| o.as_array_mut()) {
        for (o, out) in outputs.iter_mut().zip(lm.outputs()) {
            if o.get("quantity").and_then(|q| q.as_str()) != Some("force") {
                continue;
            }
            if rest
                .iter()
                .any(|e| named(e).as_deref() == o.get("element").and_then(|v| v.as_str()))
            {
                continue;
            }
            let (q, on) = if out.displacement.is_empty() {
                ("velocity", &out.velocity)
            } else {
                ("displacement", &out.displacement)
            };
            let mut t = toml::Table::new();
            for &(i, c) in on {
                t.insert(lm.coordinates()[i].clone(), toml::Value::Float(c));
            }
            let o = o.as_table_mut().unwrap();
            o.remove("element");
            o.insert("quantity".into(), toml::Value::String(q.into()));
            o.insert("on".into(), toml::Value::Table(t));
        }
    }
    if !rest.is_empty() {
        doc.insert("element".into(), toml::Value::Array(rest));
    }
    // The matrices name every coordinate, in the model's order.
    doc.remove("model");
    let mut text = toml::to_string(&doc).unwrap();
    let coords: Vec<String> = lm.coordinates().iter().map(|c| format!("{c:?}")).collect();
    let mut out = Vec::new();
    let mut block = format!("\n[matrices]\ncoordinates = [{}]\n", coords.join(", "));
    for ((key, a), f) in [("m", &asm.m), ("c", &asm.c), ("k", &asm.k)]
        .into_iter()
        .zip(form)
    {
        if a.iter().all(|&v| v == 0.0) {
            continue;
        }
        block.push_str(&format!("{key} = {}\n", matrix_value(a, key, f, &mut out)));
    }
    text.push_str(&block);
    (text, out)
}

fn check_forms(source: &str, what: &str) {
    let elements = Model::from_toml(source).unwrap();
    let forms = [
        [Form::Inline; 3],
        [Form::MtxCoordinate, Form::MtxArray, Form::MtxCoordinate],
        [Form::Npy, Form::NpyFortran, Form::NpyBigEndian],
        [Form::Inline, Form::MtxCoordinate, Form::Npy],
    ];
    for form in forms {
        let (text, fs) = as_matrices(source, form, &[]);
        let m = Model::from_toml_with(&text, &files(fs))
            .unwrap_or_else(|e| panic!("{what} {form:?}: {e}\n{text}"));
        assert_same(&m, &elements, &format!("{what} {form:?}"));
    }
}

#[test]
fn two_dof_absorber_as_matrices() {
    check_forms(
        &repo_file("examples/two-dof-absorber.toml"),
        "two-dof-absorber",
    );
}

#[test]
fn bench_models_as_matrices() {
    check_forms(&repo_file("bench/models/n3.toml"), "n3");
    check_forms(&repo_file("bench/models/n24.toml"), "n24");
}

/// The committed example is the two-DOF absorber: the same FRF, modes and zeros.
#[test]
fn matrices_example_equals_absorber() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let resolve = |n: &str| std::fs::read(dir.join(n)).map_err(|e| e.to_string());
    let m = Model::from_toml_with(&repo_file("examples/matrices-absorber.toml"), &resolve).unwrap();
    let e = Model::from_toml(&repo_file("examples/two-dof-absorber.toml")).unwrap();
    assert_same(&m, &e, "examples/matrices-absorber.toml");
}

/// Matrices and elements combined: the springs named `keep` stay elements (one of them observed
/// by a force output), the rest is matrices.
#[test]
fn matrices_and_elements_combined() {
    let src = repo_file("examples/two-dof-absorber.toml");
    let (text, fs) = as_matrices(
        &src,
        [Form::Inline, Form::Npy, Form::MtxCoordinate],
        &["k2", "m1"],
    );
    assert!(
        text.contains("absorber_force") && text.contains("element = \"k2\""),
        "{text}"
    );
    let m = Model::from_toml_with(&text, &files(fs)).unwrap();
    let e = Model::from_toml(&src).unwrap();
    assert_same(&m, &e, "absorber, k2 and m1 as elements");
}

/// A small deterministic generator (SplitMix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn log(&mut self, lo: f64, hi: f64) -> f64 {
        lo * (hi / lo).powf(self.next())
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.next() * n as f64) as usize).min(n - 1)
    }
}

/// A random element model: 2–7 coordinates, masses on most (some massless), springs and
/// dampers to ground and between pairs (some with lever coefficients), sometimes a rigid link
/// or a free (unrestrained, massive) direction; one force input, displacement, acceleration
/// and force outputs.
fn random_model(seed: u64) -> String {
    let mut r = Rng(seed);
    let n = 2 + r.below(6);
    let c: Vec<String> = (0..n).map(|i| format!("q{i}")).collect();
    let mut s = format!(
        "[model]\ncoordinates = [{}]\n",
        c.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut el = |kind: &str, name: &str, v: String, on: String| {
        s.push_str(&format!(
            "[[element]]\nname = \"{name}\"\nkind = \"{kind}\"\nvalue = {v}\non = {{ {on} }}\n"
        ));
    };
    let massless = if n > 2 && r.next() < 0.3 {
        Some(n - 1)
    } else {
        None
    };
    for i in 0..n {
        if Some(i) != massless {
            el(
                "mass",
                &format!("m{i}"),
                format!("{:?}", r.log(0.1, 100.0)),
                format!("q{i} = 1.0"),
            );
        }
    }
    let grounded = r.next() < 0.7;
    let mut k = 0;
    for i in 0..n {
        if i > 0 {
            let j = r.below(i);
            let lever = if r.next() < 0.3 { r.log(0.5, 3.0) } else { 1.0 };
            let on = format!("q{i} = 1.0, q{j} = {:?}", -lever);
            el(
                "spring",
                &format!("k{k}"),
                format!("{:?}", r.log(1e2, 1e6)),
                on.clone(),
            );
            if r.next() < 0.6 {
                el(
                    "damper",
                    &format!("c{k}"),
                    format!("{:?}", r.log(0.1, 100.0)),
                    on,
                );
            }
            k += 1;
        }
        if (grounded && i == 0) || r.next() < 0.2 {
            el(
                "spring",
                &format!("k{k}"),
                format!("{:?}", r.log(1e2, 1e6)),
                format!("q{i} = 1.0"),
            );
            k += 1;
        }
    }
    // The massless coordinate must be restrained through springs only: it is (it has a spring
    // to a lower coordinate). A rigid link between two massive coordinates, sometimes.
    if n > 3 && r.next() < 0.25 {
        el(
            "spring",
            "link",
            "\"inf\"".into(),
            "q1 = 1.0, q2 = -1.0".into(),
        );
    }
    s.push_str("[[input]]\nname = \"f\"\non = { q0 = 1.0 }\n");
    let last = massless.map_or(n - 1, |m| m.saturating_sub(1).max(1));
    s.push_str(&format!(
        "[[output]]\nname = \"x\"\nquantity = \"displacement\"\non = {{ q{last} = 1.0 }}\n"
    ));
    s.push_str("[[output]]\nname = \"a0\"\nquantity = \"acceleration\"\non = { q0 = 1.0 }\n");
    s.push_str("[[output]]\nname = \"fk0\"\nquantity = \"force\"\nelement = \"k0\"\n");
    s
}

#[test]
fn random_models_as_matrices() {
    let mut checked = 0;
    for seed in 0..40u64 {
        let src = random_model(seed);
        let Ok(elements) = Model::from_toml(&src) else {
            continue;
        };
        // Only models every analysis accepts (a free massless direction is a mechanism).
        if modes(&elements.linear).is_err() {
            continue;
        }
        let form = match seed % 3 {
            0 => [Form::Inline; 3],
            1 => [Form::MtxCoordinate, Form::MtxArray, Form::MtxCoordinate],
            _ => [Form::Npy, Form::NpyFortran, Form::NpyBigEndian],
        };
        let (text, fs) = as_matrices(&src, form, &[]);
        let m = Model::from_toml_with(&text, &files(fs))
            .unwrap_or_else(|e| panic!("seed {seed}: {e}\n{text}"));
        assert_same(&m, &elements, &format!("random model {seed}"));
        // Combined: k0 and the first mass stay elements.
        let (text, fs) = as_matrices(&src, form, &["k0", "m0"]);
        let m = Model::from_toml_with(&text, &files(fs)).unwrap();
        assert_within(
            &m,
            &elements,
            COMBINED,
            &format!("random model {seed}, combined"),
        );
        checked += 1;
    }
    assert!(checked >= 30, "only {checked} random models checked");
}

/// A matrix on coordinates the `[model]` table does not list, joined by name: the absorber
/// with its main mass as an element on z1 and the absorber's mass as a 1 × 1 matrix on z2.
#[test]
fn coordinates_are_joined_by_name() {
    let text = r#"
[model]
coordinates = ["z1"]
[[element]]
kind = "mass"
value = 3.0
on = { z1 = 1.0 }
[[element]]
kind = "damper"
value = 2.0
on = { z1 = 1.0 }
[matrices]
coordinates = ["z2", "z1"]
M = [[0.7, 0.0], [0.0, 0.0]]
K = [[900.0, -900.0], [-900.0, 20900.0]]
[[input]]
name = "f1"
on = { z1 = 1.0 }
[[output]]
name = "x1"
quantity = "displacement"
on = { z1 = 1.0 }
[[output]]
name = "a2"
quantity = "acceleration"
on = { z2 = 1.0 }
[[output]]
name = "absorber_force"
quantity = "displacement"
on = { z1 = 900.0, z2 = -900.0 }
"#;
    let m = Model::from_toml(text).unwrap();
    let e = Model::from_toml(&repo_file("examples/two-dof-absorber.toml")).unwrap();
    assert_same(&m, &e, "joined by name");
    // The antiresonance of the driving point, √(k2/m2)/2π.
    let z = path_zeros(&m.linear, 0, 0).unwrap();
    let f = (900.0f64 / 0.7).sqrt() / (2.0 * std::f64::consts::PI);
    assert!((z.antiresonances[0].frequency_hz / f - 1.0).abs() < 1e-12);
}

/// Without `[model]`, several `[[matrices]]` blocks, and a massless coordinate in a matrix.
#[test]
fn several_blocks_and_massless_coordinates() {
    let text = r#"
[[matrices]]
coordinates = ["a", "b", "c"]
m = [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]
k = [[300.0, -100.0, 0.0], [-100.0, 300.0, -200.0], [0.0, -200.0, 400.0]]
[[matrices]]
coordinates = ["c", "a"]
c = [[0.0, 0.0], [0.0, 3.0]]
[[input]]
name = "f"
on = { a = 1.0 }
[[output]]
name = "xb"
quantity = "displacement"
on = { b = 1.0 }
"#;
    let elements = r#"
[model]
coordinates = ["a", "b", "c"]
[[element]]
kind = "mass"
value = 2.0
on = { a = 1.0 }
[[element]]
kind = "mass"
value = 1.0
on = { b = 1.0 }
[[element]]
kind = "spring"
value = 200.0
on = { a = 1.0 }
[[element]]
kind = "spring"
value = 100.0
on = { a = 1.0, b = -1.0 }
[[element]]
kind = "spring"
value = 200.0
on = { b = 1.0, c = -1.0 }
[[element]]
kind = "spring"
value = 200.0
on = { c = 1.0 }
[[element]]
kind = "damper"
value = 3.0
on = { a = 1.0 }
[[input]]
name = "f"
on = { a = 1.0 }
[[output]]
name = "xb"
quantity = "displacement"
on = { b = 1.0 }
"#;
    let m = Model::from_toml(text).unwrap();
    let e = Model::from_toml(elements).unwrap();
    assert_same(&m, &e, "several blocks");
    // The massless coordinate c is exactly massless in the pattern.
    let r = m.linear.reduce().unwrap();
    assert_eq!(r.m_pattern[(2, 2)], 0.0);
    assert_eq!(r.m_pattern[(0, 1)], 0.0);
}

// ---------------------------------------------------------------------------------------------
// Bad input: one clear error each.

const TAIL: &str = "[[input]]\nname = \"f\"\non = { x1 = 1.0 }\n";

fn bad(block: &str, fs: Vec<(String, Vec<u8>)>) -> Error {
    let text = format!("[matrices]\ncoordinates = [\"x1\", \"x2\"]\n{block}\n{TAIL}");
    Model::from_toml_with(&text, &files(fs)).unwrap_err()
}

fn assert_msg(e: &Error, key: &str, parts: &[&str]) {
    let msg = e.to_string();
    match e {
        Error::MatrixInput { key: k, span, .. } => {
            assert_eq!(k, key, "{msg}");
            assert!(span.is_some(), "{msg}");
        }
        Error::InvalidParameter { key: k, .. } | Error::MissingParameter { key: k, .. } => {
            assert_eq!(k, key, "{msg}")
        }
        Error::Parse { .. } => {}
        other => panic!("unexpected error kind: {other:?}"),
    }
    for p in parts {
        assert!(msg.contains(p), "`{msg}` lacks `{p}`");
    }
}

#[test]
fn bad_inline_matrices() {
    let e = bad("m = [[1.0, 0.0], [0.0]]", vec![]);
    assert_msg(&e, "matrices.m", &["row 2 has 1 entries", "square"]);
    let e = bad("m = [[1.0, \"a\"], [0.0, 1.0]]", vec![]);
    assert_msg(
        &e,
        "matrices.m",
        &["row 1, column 2: expected a number, found string"],
    );
    let e = bad(
        "m = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]",
        vec![],
    );
    assert_msg(&e, "matrices.m", &["M is 3 × 3", "names 2 coordinates"]);
    let e = bad("k = [[1.0, \"nan\"], [0.0, 1.0]]", vec![]);
    assert_msg(&e, "matrices.k", &["expected a number"]);
    let e = bad("k = [[100.0, nan], [nan, 100.0]]", vec![]);
    assert_msg(&e, "matrices.k", &["] = NaN", "finite"]);
    let e = bad("k = [[100.0, 0.0], [0.0, inf]]", vec![]);
    assert_msg(&e, "matrices.k", &["K[x2, x2] = inf", "finite"]);
    let e = bad("m = 3.0", vec![]);
    assert_msg(&e, "matrices.m", &["inline rows", "file"]);
    let e = bad("", vec![]);
    assert_msg(&e, "matrices.m", &["at least one of `m`, `c`, `k`"]);
    let e = bad("q = [[1.0]]", vec![]);
    assert!(
        matches!(e, Error::Parse { .. }) && e.to_string().contains("unknown field `q`"),
        "{e}"
    );
    let e = bad("m = [[1e300, 0.0], [0.0, 1.0]]", vec![]);
    assert_msg(&e, "matrices.m", &["M[x1, x1] = 1e300"]);
    let e = bad("m = [[1.0, 0.0], [0.0, 1.0]]\ntolerance = 0.5", vec![]);
    assert_msg(&e, "matrices.tolerance", &["relative tolerance"]);
    let text = "[matrices]\ncoordinates = [\"x1\", \"x1\"]\nm = [[1.0, 0.0], [0.0, 1.0]]\n";
    let e = Model::from_toml(&format!("{text}{TAIL}")).unwrap_err();
    assert_msg(&e, "matrices.coordinates", &["`x1` is listed twice"]);
}

#[test]
fn non_symmetric_and_indefinite_matrices_name_the_entry() {
    // Non-symmetric M: the entry, both values and the tolerance.
    let e = bad("M = [[2.0, 0.5], [0.4, 1.0]]", vec![]);
    assert_msg(
        &e,
        "matrices.m",
        &[
            "M is not symmetric",
            "M[x1, x2] = 0.5 but M[x2, x1] = 0.4",
            "tolerance",
        ],
    );
    // Within the tolerance it is symmetrised: 1e-13 relative.
    let text = format!(
        "[matrices]\ncoordinates = [\"x1\", \"x2\"]\nm = [[2.0, 0.5], [0.50000000000005, 1.0]]\nk = [[1.0, 0.0], [0.0, 1.0]]\n{TAIL}"
    );
    let m = Model::from_toml(&text).unwrap();
    let a = m.linear.assemble();
    assert_eq!(a.m[(0, 1)], a.m[(1, 0)]);
    // Indefinite M, by its 2 × 2 minor: the entry.
    let e = bad("M = [[1.0, 2.0], [2.0, 1.0]]", vec![]);
    assert_msg(
        &e,
        "matrices.m",
        &[
            "not positive semi-definite",
            "|M[x1, x2]| = 2 exceeds √(M[x1, x1]·M[x2, x2]) = 1",
        ],
    );
    let e = bad("M = [[-1.0, 0.0], [0.0, 1.0]]", vec![]);
    assert_msg(&e, "matrices.m", &["M[x1, x1] = -1 is negative"]);
    let e = bad("K = [[0.0, 5.0], [5.0, 1.0]]", vec![]);
    assert_msg(&e, "matrices.k", &["K[x1, x1] = 0 but K[x1, x2] = 5"]);
    // Indefinite with every minor fine: the eigenvalue, its tolerance and direction.
    let text = format!(
        "[matrices]\ncoordinates = [\"x1\", \"x2\", \"x3\"]\nk = [[1.0, 0.9, -0.9], [0.9, 1.0, 0.9], [-0.9, 0.9, 1.0]]\n{TAIL}"
    );
    let e = Model::from_toml(&text).unwrap_err();
    assert_msg(
        &e,
        "matrices.k",
        &[
            "not positive semi-definite",
            "most negative eigenvalue is -0.8",
            "below the tolerance",
            "x1 -0.577",
            "x2 +0.577",
        ],
    );
    // A tolerance that accepts data written with few digits: a free-free K rounded to 6
    // digits is indefinite at 1e-10, accepted at 1e-5.
    let k = "k = [[1.0, -0.999999], [-0.999999, 0.999997]]";
    let e = bad(&format!("m = [[1.0, 0.0], [0.0, 1.0]]\n{k}"), vec![]);
    assert_msg(&e, "matrices.k", &["not positive semi-definite"]);
    let text = format!(
        "[matrices]\ncoordinates = [\"x1\", \"x2\"]\ntolerance = 1e-5\nm = [[1.0, 0.0], [0.0, 1.0]]\n{k}\n{TAIL}"
    );
    let m = Model::from_toml(&text).unwrap();
    // The remainder below the tolerance is removed: one rigid-body mode.
    assert_eq!(modes(&m.linear).unwrap().rigid_body.len(), 1);
}

#[test]
fn bad_matrix_files() {
    let fs = |name: &str, b: Vec<u8>| vec![(name.to_string(), b)];
    // Missing file: through the resolver, with the file.
    let e = bad("k = { file = \"K.mtx\" }", vec![]);
    assert_msg(&e, "matrices.k", &["K.mtx", "cannot read K.mtx"]);
    // No resolver at all.
    let text =
        format!("[matrices]\ncoordinates = [\"x1\", \"x2\"]\nk = {{ file = \"K.mtx\" }}\n{TAIL}");
    let e = Model::from_toml(&text).unwrap_err();
    assert_msg(&e, "matrices.k", &["file resolver"]);
    // Unknown format, unknown key.
    let e = bad("k = { file = \"K.txt\" }", fs("K.txt", vec![]));
    assert_msg(&e, "matrices.k", &["cannot tell the format"]);
    let e = bad("k = { file = \"K.mtx\", scale = 2 }", vec![]);
    assert_msg(&e, "matrices.k", &["unknown key `scale`"]);
    // MatrixMarket: wrong size (the size line's line), a syntax error with its line, complex.
    let two = mtx(&DMatrix::identity(3, 3), true);
    let e = bad("k = { file = \"K.mtx\" }", fs("K.mtx", two));
    assert_msg(
        &e,
        "matrices.k",
        &["(K.mtx, line 3)", "3 × 3", "2 coordinates"],
    );
    let text = b"%%MatrixMarket matrix coordinate real general\n2 2 2\n1 1 1.0\n2 2 x\n".to_vec();
    let e = bad("k = { file = \"K.mtx\" }", fs("K.mtx", text));
    assert_msg(
        &e,
        "matrices.k",
        &["K.mtx, line 4", "not a valid MatrixMarket file"],
    );
    let text = b"%%MatrixMarket matrix coordinate complex general\n2 2 1\n1 1 1.0 0.0\n".to_vec();
    let e = bad("k = { file = \"K.mtx\" }", fs("K.mtx", text));
    assert_msg(
        &e,
        "matrices.k",
        &["K.mtx", "not a valid MatrixMarket file"],
    );
    let e = bad(
        "k = { file = \"K.mtx\" }",
        fs("K.mtx", vec![0xff, 0xfe, 0x00]),
    );
    assert_msg(&e, "matrices.k", &["K.mtx, line 1", "invalid UTF-8"]);
    // A general file that is not symmetric: named as an inline one is.
    let text = b"%%MatrixMarket matrix coordinate real general\n2 2 3\n1 1 4.0\n1 2 1.0\n2 2 4.0\n"
        .to_vec();
    let e = bad("k = { file = \"K.mtx\" }", fs("K.mtx", text));
    assert_msg(
        &e,
        "matrices.k",
        &["(K.mtx)", "K[x1, x2] = 1 but K[x2, x1] = 0"],
    );
    // A NaN in a file.
    let text = b"%%MatrixMarket matrix array real general\n2 2\n1.0\nNaN\nNaN\n1.0\n".to_vec();
    let e = bad("k = { file = \"K.mtx\" }", fs("K.mtx", text));
    assert_msg(&e, "matrices.k", &["K[x2, x1] = NaN"]);
    // numpy: not a .npy, 1-D, wrong dtype, wrong size, truncated data.
    let e = bad("c = { file = \"C.npy\" }", fs("C.npy", b"hello".to_vec()));
    assert_msg(&e, "matrices.c", &["(C.npy)", "not a valid .npy file"]);
    let one = npy_raw("<f8", false, &[4], &[0u8; 32]);
    let e = bad("c = { file = \"C.npy\" }", fs("C.npy", one));
    assert_msg(&e, "matrices.c", &["1 dimensions", "a matrix has 2"]);
    let ints = npy_raw("<i8", false, &[2, 2], &[0u8; 32]);
    let e = bad("c = { file = \"C.npy\" }", fs("C.npy", ints));
    assert_msg(&e, "matrices.c", &["dtype is `'<i8'`", "float64"]);
    let big = npy(&DMatrix::identity(3, 3), Form::Npy);
    let e = bad("c = { file = \"C.npy\" }", fs("C.npy", big));
    assert_msg(&e, "matrices.c", &["3 × 3", "2 coordinates"]);
    let short = npy_raw("<f8", false, &[2, 2], &[0u8; 20]);
    let e = bad("c = { file = \"C.npy\" }", fs("C.npy", short));
    assert_msg(&e, "matrices.c", &["(C.npy)"]);
    // float32 is accepted (converted exactly).
    let data: Vec<u8> = [2.5f32, 0.0, 0.0, 1.0]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let text = format!("[matrices]\ncoordinates = [\"x1\", \"x2\"]\nm = {{ file = \"M.npy\" }}\nk = [[1.0, 0.0], [0.0, 1.0]]\n{TAIL}");
    let m = Model::from_toml_with(
        &text,
        &files(fs("M.npy", npy_raw("<f4", false, &[2, 2], &data))),
    )
    .unwrap();
    assert_eq!(m.linear.assemble().m[(0, 0)], 2.5);
}

/// The error's span points at the matrix's value in the model file.
#[test]
fn errors_point_at_the_key() {
    let text =
        format!("[matrices]\ncoordinates = [\"x1\", \"x2\"]\nM = [[2.0, 0.5], [0.4, 1.0]]\n{TAIL}");
    let e = Model::from_toml(&text).unwrap_err();
    let span = e.span().unwrap();
    assert!(text[span].starts_with("[[2.0, 0.5]"));
}
