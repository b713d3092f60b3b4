//! Fuselage modes from a UFF file (`[fuselage] modes_from`, dataset 55) against the same modes
//! typed into the model file: the same system response (every FRF channel at 120 frequencies,
//! the damped modes, the antiresonances of a path) on the five-axis elastic example and on
//! random elastic fuselages; modal mass ≠ 1 renormalised; each kind of bad input one error.

use aris::config::{Kind, Model};
use aris::frf::frequency_response;
use aris::modes::modes;
use aris::nodal::ElasticMode;
use aris::uff::{self, Analysis55, Dataset, Node, NodeValues, Uff55};
use aris::zeros::path_zeros;
use aris::Error;
use proptest::prelude::*;

fn example(name: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name);
    std::fs::read_to_string(path).unwrap()
}

/// The node numbers of examples/five-axis-system-uff.toml's `[fuselage.nodes]`.
const NODES: [(&str, i64); 8] = [
    ("front_left", 101),
    ("front_right", 102),
    ("rear_left", 103),
    ("rear_right", 104),
    ("longitudinal", 105),
    ("lateral", 106),
    ("pilot_seat", 201),
    ("cabin_floor", 202),
];

fn node_of(name: &str) -> i64 {
    NODES.iter().find(|n| n.0 == name).unwrap().1
}

/// A dataset 55 of normal mode `number` with the shapes of `m` at [`NODES`], scaled by
/// `√modal_mass` (so that the file's shapes have modal mass `modal_mass`).
fn set55(number: i64, m: &ElasticMode, modal_mass: f64, ndv: usize) -> Uff55 {
    let mut nodes = Vec::new();
    let mut values = Vec::new();
    let s = modal_mass.sqrt();
    for (name, t, r) in &m.shapes {
        nodes.push(node_of(name));
        values.extend(t.iter().map(|x| x * s));
        if ndv == 6 {
            values.extend(r.unwrap_or_default().iter().map(|x| x * s));
        }
    }
    Uff55 {
        id: [
            "aris fuselage modes".into(),
            "NONE".into(),
            "NONE".into(),
            "NONE".into(),
            format!("mode {number}"),
        ],
        model_type: 1,
        analysis: Analysis55::NormalMode {
            load_case: 1,
            mode: number,
            frequency_hz: m.frequency_hz,
            modal_mass,
            viscous_damping_ratio: m.damping_ratio,
            hysteretic_damping_ratio: 0.0,
        },
        data_characteristic: if ndv == 6 { 3 } else { 2 },
        specific_data_type: 8,
        values_per_node: ndv,
        nodes,
        values: NodeValues::Real(values),
    }
}

fn system_of(model: &Model) -> &aris::nodal::NodalSystem {
    match &model.kind {
        Kind::System(s) => s,
        _ => panic!("not a system"),
    }
}

/// The example UFF file: dataset 2411 with the positions of the nodes, then one dataset 55
/// per mode typed into five-axis-system-elastic.toml (modal mass 1, translations only).
fn example_uff() -> Vec<u8> {
    let typed = Model::from_toml(&example("five-axis-system-elastic.toml")).unwrap();
    let sys = system_of(&typed);
    let mut nodes = Vec::new();
    for (name, id) in NODES {
        let p = sys
            .fuselage
            .points
            .iter()
            .find(|p| p.name == name)
            .map(|p| p.position)
            .or_else(|| {
                sys.isolators
                    .iter()
                    .find(|i| i.name == name)
                    .map(|i| i.fuselage_point)
            })
            .unwrap();
        nodes.push(Node::new(id, [p.x, p.y, p.z]));
    }
    let mut sets = vec![Dataset::Nodes2411(nodes)];
    for (j, m) in sys.fuselage.modes.iter().enumerate() {
        sets.push(Dataset::Modal(set55(j as i64 + 1, m, 1.0, 3)));
    }
    uff::write(&sets).unwrap()
}

/// examples/fuselage-modes.uff is what aris's writer makes of the typed example's modes.
/// Regenerate with `ARIS_REGENERATE=1 cargo test -p aris --test modes_from
/// example_uff_file_is_current`.
#[test]
fn example_uff_file_is_current() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/fuselage-modes.uff");
    let bytes = example_uff();
    if std::env::var_os("ARIS_REGENERATE").is_some() {
        std::fs::write(&path, &bytes).unwrap();
    }
    assert!(
        std::fs::read(&path).unwrap() == bytes,
        "examples/fuselage-modes.uff is stale: regenerate it (see this test's doc)"
    );
}

/// A resolver over one in-memory file.
fn with_file(name: &'static str, bytes: Vec<u8>) -> impl Fn(&str) -> Result<Vec<u8>, String> {
    move |n: &str| {
        if n == name {
            Ok(bytes.clone())
        } else {
            Err(format!("no file {n}"))
        }
    }
}

/// `|a − b| ≤ rel·|b| + floor·max|b|` for every FRF value, and the damped modes' frequencies
/// and damping ratios to `rel`.
fn assert_same_response(a: &Model, b: &Model, rel: f64, what: &str) {
    let (la, lb) = (&a.linear, &b.linear);
    let pairs: Vec<(usize, usize)> = (0..la.outputs().len())
        .flat_map(|o| (0..la.inputs().len()).map(move |i| (o, i)))
        .collect();
    assert_eq!(la.outputs().len(), lb.outputs().len());
    let f: Vec<f64> = (0..120)
        .map(|k| 0.5 * (400.0f64).powf(k as f64 / 119.0))
        .collect();
    let ha = frequency_response(la, &pairs, &f).unwrap();
    let hb = frequency_response(lb, &pairs, &f).unwrap();
    let mut worst = 0.0f64;
    for (ca, cb) in ha.channels.iter().zip(&hb.channels) {
        assert_eq!((&ca.output, &ca.input), (&cb.output, &cb.input));
        let max = cb.values.iter().map(|v| v.norm()).fold(0.0, f64::max);
        for (k, (x, y)) in ca.values.iter().zip(&cb.values).enumerate() {
            worst = worst.max((x - y).norm() / (y.norm() + 1e-3 * max));
            assert!(
                (x - y).norm() <= rel * y.norm() + 1e-3 * rel * max,
                "{what}: {} → {} at {} Hz: {x} vs {y}",
                ca.input,
                ca.output,
                f[k]
            );
        }
    }
    if std::env::var_os("ARIS_WORST").is_some() {
        eprintln!("{what}: worst relative FRF difference {worst:.2e}");
    }
    let (ma, mb) = (modes(la).unwrap(), modes(lb).unwrap());
    assert_eq!(ma.modes.len(), mb.modes.len(), "{what}");
    assert_eq!(ma.rigid_body.len(), mb.rigid_body.len(), "{what}");
    for (x, y) in ma.modes.iter().zip(&mb.modes) {
        assert!(
            (x.frequency_hz - y.frequency_hz).abs() <= rel * y.frequency_hz,
            "{what}: mode {} vs {} Hz",
            x.frequency_hz,
            y.frequency_hz
        );
        assert!(
            (x.damping_ratio - y.damping_ratio).abs() <= rel * y.damping_ratio.max(1e-3),
            "{what}: damping {} vs {}",
            x.damping_ratio,
            y.damping_ratio
        );
    }
}

/// The antiresonances of hub force → pilot-seat acceleration (or the first path), both ways.
fn assert_same_zeros(a: &Model, b: &Model, rel: f64, what: &str) {
    let lm = &a.linear;
    let o = lm
        .outputs()
        .iter()
        .position(|o| o.name.contains("pilot_seat"))
        .unwrap_or(0);
    let za = path_zeros(&a.linear, o, 0).unwrap();
    let zb = path_zeros(&b.linear, o, 0).unwrap();
    assert_eq!(za.antiresonances.len(), zb.antiresonances.len(), "{what}");
    assert!(!zb.antiresonances.is_empty(), "{what}: no antiresonance");
    for (x, y) in za.antiresonances.iter().zip(&zb.antiresonances) {
        assert!(
            (x.s - y.s).norm() <= rel * y.s.norm(),
            "{what}: zero {} vs {}",
            x.s,
            y.s
        );
    }
}

/// The example read from the UFF file is the typed example: the same validated system (the
/// shapes are 3-digit decimals, exact in E13.5), hence bit-for-bit the same response.
#[test]
fn example_from_uff_equals_typed_example() {
    let typed = Model::from_toml(&example("five-axis-system-elastic.toml")).unwrap();
    let resolve = with_file("fuselage-modes.uff", example_uff());
    let from = Model::from_toml_with(&example("five-axis-system-uff.toml"), &resolve).unwrap();
    assert_eq!(system_of(&from), system_of(&typed));
    assert_same_response(&from, &typed, 1e-12, "example");
    assert_same_zeros(&from, &typed, 1e-12, "example");
}

/// The five-axis example without its typed modes, with `extra` appended to `[fuselage]` and
/// `tail` at the end of the file.
fn five_axis(extra: &str, tail: &str) -> String {
    let src = example("five-axis-system-elastic.toml");
    let a = src.find("[[fuselage.mode]]").unwrap();
    let b = src.find("[[fuselage.point]]").unwrap();
    let head = src[..a].replace(
        "cg = [0.2, 0.0, -0.3]\n",
        &format!("cg = [0.2, 0.0, -0.3]\n{extra}\n"),
    );
    format!("{head}{}\n{tail}\n", &src[b..])
}

fn nodes_table() -> String {
    let mut s = "[fuselage.nodes]\n".to_string();
    for (n, id) in NODES {
        s.push_str(&format!("{n} = {id}\n"));
    }
    s
}

/// Typed `[[fuselage.mode]]`s with the given modal masses and shapes (exact decimal text).
fn typed_modes(modes: &[ElasticMode]) -> String {
    let mut s = String::new();
    for m in modes {
        s.push_str(&format!(
            "[[fuselage.mode]]\nfrequency_hz = {:?}\ndamping_ratio = {:?}\nmodal_mass = {:?}\n[fuselage.mode.shape]\n",
            m.frequency_hz, m.damping_ratio, m.modal_mass
        ));
        for (n, t, r) in &m.shapes {
            let mut v: Vec<f64> = t.iter().copied().collect();
            if let Some(r) = r {
                v.extend(r.iter());
            }
            let v: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
            s.push_str(&format!("{n} = [{}]\n", v.join(", ")));
        }
    }
    s
}

/// The modes of a UFF file as read back, unscaled (modal mass as in the file), through the
/// UFF reader only: what the typed reference files are made of.
fn as_read(bytes: &[u8]) -> Vec<ElasticMode> {
    let f = uff::read(bytes).unwrap();
    f.modal()
        .map(|s| {
            let Analysis55::NormalMode {
                frequency_hz,
                modal_mass,
                viscous_damping_ratio,
                ..
            } = s.analysis
            else {
                panic!()
            };
            let shapes = NODES
                .iter()
                .map(|(name, id)| {
                    let i = s.nodes.iter().position(|n| n == id).unwrap();
                    let v = |k| s.value(i, k).unwrap().re;
                    let t = nalgebra::Vector3::new(v(0), v(1), v(2));
                    let r =
                        (s.values_per_node == 6).then(|| nalgebra::Vector3::new(v(3), v(4), v(5)));
                    (name.to_string(), t, r)
                })
                .collect();
            ElasticMode {
                frequency_hz,
                damping_ratio: viscous_damping_ratio,
                modal_mass,
                shapes,
            }
        })
        .collect()
}

fn mass_normalised(m: &ElasticMode) -> ElasticMode {
    let s = 1.0 / m.modal_mass.sqrt();
    ElasticMode {
        modal_mass: 1.0,
        shapes: m
            .shapes
            .iter()
            .map(|(n, t, r)| (n.clone(), t * s, r.map(|r| r * s)))
            .collect(),
        ..m.clone()
    }
}

prop_compose! {
    /// 1–4 elastic modes of the five-axis fuselage: 3–60 Hz, ζ in [0, 0.08], modal mass
    /// 10⁻²–10³ (log-uniform), shapes of unit-modal-mass size 10⁻³–10⁻² scaled by √m, with or
    /// without rotations, in a random mode numbering.
    fn random_modes()(n in 1usize..5, six in any::<bool>(),
                      f in prop::collection::vec(3.0f64..60.0, 4),
                      z in prop::collection::vec(0.0f64..0.08, 4),
                      lm in prop::collection::vec(-2.0f64..3.0, 4),
                      v in prop::collection::vec(-0.015f64..0.015, 4 * 8 * 6),
                      first in 1i64..50)
        -> (Vec<ElasticMode>, Vec<f64>, usize, i64) {
        let modes: Vec<ElasticMode> = (0..n).map(|j| ElasticMode {
            frequency_hz: f[j],
            damping_ratio: z[j],
            modal_mass: 1.0,
            shapes: NODES.iter().enumerate().map(|(p, (name, _))| {
                let at = |k: usize| v[(j * 8 + p) * 6 + k];
                (name.to_string(),
                 nalgebra::Vector3::new(at(0), at(1), at(2)),
                 six.then(|| nalgebra::Vector3::new(at(3), at(4), at(5))))
            }).collect(),
        }).collect();
        let masses = lm[..n].iter().map(|e| 10f64.powf(*e)).collect();
        (modes, masses, if six { 6 } else { 3 }, first)
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// Random elastic fuselages written to UFF with modal mass m ≠ 1 (shapes √m times the
    /// mass-normalised ones; with rotations, every isolator gets stiff quasi-hinges that use
    /// them), read through `modes_from`, against the same modes typed:
    /// (a) as read and renormalised by hand (φ/√m, modal_mass 1): the same numbers, so the same
    ///     response to 1e-12;
    /// (b) as read with `modal_mass = m` and the shapes unscaled: the same physics on a
    ///     differently scaled modal coordinate, so the response agrees to the rounding of two
    ///     different assemblies amplified by the dynamic stiffness's conditioning (isolator
    ///     stiffnesses of 10⁸ N/m beside modal stiffnesses of 10⁻¹–10⁵): observed ≤ 5.2e-8
    ///     over these cases (`ARIS_WORST=1 … -- --nocapture` prints it), asserted 1e-6.
    #[test]
    fn random_fuselages_from_uff_match_typed((modes, masses, ndv, first) in random_modes()) {
        let sets: Vec<Dataset> = modes.iter().zip(&masses).enumerate()
            .map(|(j, (m, &mm))| Dataset::Modal(set55(first + j as i64, m, mm, ndv)))
            .collect();
        let bytes = uff::write(&sets).unwrap();
        let read = as_read(&bytes);
        let resolve = with_file("f.uff", bytes);
        // With rotations, stiff quasi-hinges that use them (bending needs the rotations).
        let hinges = |t: String| if ndv == 6 {
            t.replace("[[isolator]]\n", "[[isolator]]\nhinge_bending_stiffness = 1e3\nhinge_lateral_stiffness = 1e4\n")
        } else {
            t
        };
        let from = Model::from_toml_with(
            &hinges(five_axis("modes_from = \"f.uff\"", &nodes_table())),
            &resolve,
        ).unwrap();
        let normalised: Vec<ElasticMode> = read.iter().map(mass_normalised).collect();
        let typed = Model::from_toml(&hinges(five_axis("", &typed_modes(&normalised)))).unwrap();
        let unscaled = Model::from_toml(&hinges(five_axis("", &typed_modes(&read)))).unwrap();
        prop_assert_eq!(
            system_of(&from).isolators.iter().all(|i| i.hinge_bending == 1e3),
            ndv == 6
        );
        prop_assert_eq!(&system_of(&from).fuselage.modes, &system_of(&typed).fuselage.modes);
        assert_same_response(&from, &typed, 1e-12, "mass-normalised");
        assert_same_response(&from, &unscaled, 1e-6, "modal mass typed");
        assert_same_zeros(&from, &typed, 1e-12, "mass-normalised");
    }
}

/// `modes = [...]` takes those UFF mode numbers, in that order; the same as typing them.
#[test]
fn mode_selection_takes_the_numbered_modes() {
    let typed = Model::from_toml(&example("five-axis-system-elastic.toml")).unwrap();
    let all = &system_of(&typed).fuselage.modes;
    let resolve = with_file("f.uff", example_uff());
    let from = Model::from_toml_with(
        &five_axis("modes_from = \"f.uff\"\nmodes = [3, 1]", &nodes_table()),
        &resolve,
    )
    .unwrap();
    assert_eq!(
        system_of(&from).fuselage.modes,
        vec![all[2].clone(), all[0].clone()]
    );
}

/// The error of loading `text` with the UFF file `bytes` as `f.uff`.
fn error_of(extra: &str, tail: &str, bytes: Vec<u8>) -> (Error, String) {
    let text = five_axis(extra, tail);
    let resolve = with_file("f.uff", bytes);
    let e = Model::from_toml_with(&text, &resolve).unwrap_err();
    (e, text)
}

fn example_sets() -> Vec<Uff55> {
    uff::read(&example_uff())
        .unwrap()
        .modal()
        .cloned()
        .collect()
}

fn write55(sets: Vec<Uff55>) -> Vec<u8> {
    uff::write(&sets.into_iter().map(Dataset::Modal).collect::<Vec<_>>()).unwrap()
}

/// Each kind of bad input: one error naming the model key (with its span), the UFF file, the
/// dataset and the node or direction.
#[test]
fn bad_input_is_one_clear_error_each() {
    let from = "modes_from = \"f.uff\"";
    let tail = nodes_table();
    let good = example_uff();
    let at = |e: &Error, text: &str| -> String {
        let s = e.span().expect("a span");
        text[s].to_string()
    };

    // No resolver.
    let e = Model::from_toml(&five_axis(from, &tail)).unwrap_err();
    assert!(e.to_string().contains("needs a file resolver"), "{e}");

    // Missing file: the resolver's message, at modes_from.
    let (e, text) = error_of("modes_from = \"missing.uff\"", &tail, good.clone());
    assert!(
        matches!(&e, Error::ModesFrom { key, file, .. } if key == "fuselage.modes_from" && file == "missing.uff"),
        "{e:?}"
    );
    assert!(e.to_string().contains("no file missing.uff"), "{e}");
    assert_eq!(at(&e, &text), "\"missing.uff\"");

    // A node the file does not hold.
    let (e, text) = error_of(from, &tail.replace("= 201", "= 9999"), good.clone());
    let m = e.to_string();
    assert!(
        m.contains("fuselage.nodes.pilot_seat")
            && m.contains("node 9999")
            && m.contains("f.uff dataset 55 (line"),
        "{m}"
    );
    assert_eq!(at(&e, &text), "9999");

    // A point without a node.
    let (e, _) = error_of(from, &tail.replace("cabin_floor = 202\n", ""), good.clone());
    assert!(e.to_string().contains("fuselage.nodes.cabin_floor"), "{e}");

    // A name that is not a point.
    let (e, text) = error_of(from, &format!("{tail}tail_boom = 7\n"), good.clone());
    assert!(e.to_string().contains("tail_boom"), "{e}");
    assert_eq!(at(&e, &text), "7");

    // A missing direction: 1 value per node (scalar data).
    let mut sets = example_sets();
    for s in &mut sets {
        let NodeValues::Real(v) = &s.values else {
            panic!()
        };
        s.values = NodeValues::Real(v.iter().step_by(3).copied().collect());
        s.values_per_node = 1;
        s.data_characteristic = 1;
    }
    let (e, _) = error_of(from, &tail, write55(sets));
    let m = e.to_string();
    assert!(
        m.contains("f.uff dataset 55")
            && m.contains("1 value(s) per node")
            && m.contains("X, Y, Z"),
        "{m}"
    );

    // Rotations needed by a hinge's bending stiffness, absent from the file.
    let text = five_axis(from, &tail).replacen(
        "name = \"front_left\"\n",
        "name = \"front_left\"\nhinge_bending_stiffness = 1e3\n",
        1,
    );
    let resolve = with_file("f.uff", good.clone());
    let e = Model::from_toml_with(&text, &resolve).unwrap_err();
    let m = e.to_string();
    assert!(
        m.contains("fuselage.nodes.front_left") && m.contains("RX, RY, RZ at node 101"),
        "{m}"
    );

    // A complex mode set.
    let mut sets = example_sets();
    sets[1].analysis = Analysis55::ComplexMode {
        second_order: false,
        load_case: 1,
        mode: 2,
        eigenvalue: aris::frf::C64::new(-1.0, 88.0),
        modal_a: aris::frf::C64::new(1.0, 0.0),
        modal_b: aris::frf::C64::new(0.0, 1.0),
    };
    let (e, _) = error_of(from, &tail, write55(sets));
    let m = e.to_string();
    assert!(
        m.contains("complex mode")
            && m.contains("real normal-mode set")
            && m.contains("dataset 55"),
        "{m}"
    );
    // Complex shapes on a normal mode.
    let mut sets = example_sets();
    let NodeValues::Real(v) = &sets[0].values else {
        panic!()
    };
    sets[0].values = NodeValues::Complex(v.iter().map(|&x| aris::frf::C64::new(x, 0.0)).collect());
    let (e, _) = error_of(from, &tail, write55(sets));
    assert!(e.to_string().contains("complex shapes"), "{e}");

    // No dataset 55.
    let nodes_only = uff::write(&[Dataset::Nodes2411(vec![Node::new(1, [0.0; 3])])]).unwrap();
    let (e, _) = error_of(from, &tail, nodes_only);
    let m = e.to_string();
    assert!(
        m.contains("no dataset 55") && m.contains("datasets 2411"),
        "{m}"
    );

    // Malformed UFF: a non-numeric field in record 8, reported with its line.
    let text = String::from_utf8(good.clone()).unwrap();
    let bad = text.replacen("9.500000e+00", "9.5zzzzze+00", 1);
    assert_ne!(bad, text);
    let (e, _) = error_of(from, &tail, bad.into_bytes());
    let m = e.to_string();
    assert!(
        m.contains("f.uff dataset 55 (line") && m.contains("not a readable UFF file"),
        "{m}"
    );

    // Modal mass 0 (some writers' default).
    let mut sets = example_sets();
    if let Analysis55::NormalMode { modal_mass, .. } = &mut sets[0].analysis {
        *modal_mass = 0.0;
    }
    let (e, _) = error_of(from, &tail, write55(sets));
    assert!(e.to_string().contains("modal mass 0"), "{e}");

    // A selected mode not in the file, and typed modes beside the file.
    let (e, text) = error_of(&format!("{from}\nmodes = [1, 7]"), &tail, good.clone());
    assert!(
        e.to_string().contains("mode 7") && e.to_string().contains("its modes: 1, 2, 3"),
        "{e}"
    );
    assert_eq!(at(&e, &text), "[1, 7]");
    let typed = typed_modes(
        &system_of(&Model::from_toml(&example("five-axis-system-elastic.toml")).unwrap())
            .fuselage
            .modes[..1],
    );
    let (e, _) = error_of(from, &format!("{tail}{typed}"), good.clone());
    assert!(e.to_string().contains("remove the typed"), "{e}");

    // The same mode number twice (two load cases in one file).
    let mut sets = example_sets();
    sets.push(sets[0].clone());
    let (e, _) = error_of(from, &tail, write55(sets));
    assert!(e.to_string().contains("mode 1 appears twice"), "{e}");

    // A node whose values are in a local displacement coordinate system.
    let mut f = uff::read(&good).unwrap();
    if let Dataset::Nodes2411(ns) = &mut f.entries[0].dataset {
        ns[2].displacement_cs = 4;
    }
    let local = uff::write(&f.entries.into_iter().map(|e| e.dataset).collect::<Vec<_>>()).unwrap();
    let (e, _) = error_of(from, &tail, local);
    let m = e.to_string();
    assert!(
        m.contains("fuselage.nodes.rear_left")
            && m.contains("dataset 2411")
            && m.contains("coordinate system is 4"),
        "{m}"
    );

    // `[fuselage.nodes]` without a file.
    let (e, _) = error_of("", &tail, good);
    assert!(e.to_string().contains("modes_from"), "{e}");
}
