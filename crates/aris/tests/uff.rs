//! UFF interchange: write → read round trips of every variant, hand-written samples with
//! known numbers, malformed files → the right error, truncation/mutation at every byte (no
//! panic), and cross-checks with Python's pyuff (when available) in both directions.
//!
//! Tolerances come from the fields' widths (see `aris::uff`): `E20.12` fields keep 13–14
//! significant digits (relative 5e-13), `E13.5` fields 6–7 (5e-6), `D25.17` and binary 58b
//! are exact (single precision binary: exact in `f32`).

use aris::frf::C64;
use aris::uff::{
    self, function_type, Abscissa, Analysis55, Axis, Dataset, Dof, Encoding, Node, NodeValues,
    Ordinate, Precision, Uff151, Uff164, Uff55, Uff58,
};
use aris::Error;

/// Relative bound of an `E20.12` field (13 significant digits at worst).
const E20: f64 = 5.0e-13;
/// Relative bound of an `E13.5` field (6 significant digits at worst).
const E13: f64 = 5.0e-6;

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs() || a == b
}

fn assert_close(a: &[f64], b: &[f64], rel: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            close(*x, *y, rel),
            "{what}[{k}]: {x:e} vs {y:e} (rel {rel:e})"
        );
    }
}

fn parts(o: &Ordinate) -> (Vec<f64>, Vec<f64>) {
    let c = o.to_complex();
    (
        c.iter().map(|v| v.re).collect(),
        c.iter().map(|v| v.im).collect(),
    )
}

/// A deterministic spread of magnitudes and signs (no RNG crate needed).
fn values(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (s >> 11) as f64 / (1u64 << 53) as f64; // [0, 1)
            let e = ((s >> 3) % 13) as i32 - 6;
            (2.0 * u - 1.0) * 10f64.powi(e)
        })
        .collect()
}

fn sample58(complex: bool, even: bool, precision: Precision, encoding: Encoding) -> Uff58 {
    let n = 37; // not a multiple of any line's field count: exercises the last line
    let re = values(n, 1);
    let im = values(n, 2);
    let ordinate = if complex {
        Ordinate::Complex(re.iter().zip(&im).map(|(a, b)| C64::new(*a, *b)).collect())
    } else {
        Ordinate::Real(re)
    };
    let abscissa = if even {
        Abscissa::Even {
            start: 5.0,
            step: 0.25,
        }
    } else {
        Abscissa::Uneven((0..n).map(|k| 1.5 * 1.1f64.powi(k as i32)).collect())
    };
    let mut f = Uff58::new(abscissa, ordinate);
    f.id = [
        "transmissibility / force_r".into(),
        "braun1980-hydraulic.toml".into(),
        "NONE".into(),
        "load case 1".into(),
        "aris test".into(),
    ];
    f.function_type = function_type::FRF;
    f.function_id = 7;
    f.version = 2;
    f.load_case = 0;
    f.response = Dof {
        entity: "fuselage".into(),
        node: 12,
        direction: 3,
    };
    f.reference = Dof {
        entity: "rotor".into(),
        node: 1,
        direction: -3,
    };
    f.precision = precision;
    f.encoding = encoding;
    f.abscissa_axis = Axis {
        data_type: 18,
        length_exp: 0,
        force_exp: 0,
        temperature_exp: 0,
        label: "Frequency".into(),
        units: "Hz".into(),
    };
    f.ordinate_axis = Axis {
        data_type: 12,
        length_exp: 1,
        force_exp: 0,
        temperature_exp: 0,
        label: "Acceleration".into(),
        units: "m/s^2".into(),
    };
    f.denominator_axis = Axis {
        data_type: 13,
        length_exp: 0,
        force_exp: 1,
        temperature_exp: 0,
        label: "Force".into(),
        units: "N".into(),
    };
    f
}

fn read_one58(bytes: &[u8]) -> Uff58 {
    let file = uff::read(bytes).expect("reads");
    let mut f: Vec<&Uff58> = file.functions().collect();
    assert_eq!(f.len(), 1);
    f.remove(0).clone()
}

/// Headers equal; values within `rel_y` (ordinate) and `rel_x` (abscissa).
fn assert_58(back: &Uff58, orig: &Uff58, rel_y: f64, rel_x: f64) {
    assert_eq!(back.id, orig.id);
    assert_eq!(
        (
            back.function_type,
            back.function_id,
            back.version,
            back.load_case
        ),
        (
            orig.function_type,
            orig.function_id,
            orig.version,
            orig.load_case
        )
    );
    assert_eq!(back.response, orig.response);
    assert_eq!(back.reference, orig.reference);
    assert_eq!(back.precision, orig.precision);
    assert_eq!(back.encoding, orig.encoding);
    assert_eq!(back.abscissa_axis, orig.abscissa_axis);
    assert_eq!(back.ordinate_axis, orig.ordinate_axis);
    assert_eq!(back.denominator_axis, orig.denominator_axis);
    assert_eq!(back.z_axis, orig.z_axis);
    assert_eq!(
        std::mem::discriminant(&back.ordinate),
        std::mem::discriminant(&orig.ordinate)
    );
    let (br, bi) = parts(&back.ordinate);
    let (or, oi) = parts(&orig.ordinate);
    assert_close(&br, &or, rel_y, "re");
    assert_close(&bi, &oi, rel_y, "im");
    match (&back.abscissa, &orig.abscissa) {
        (Abscissa::Even { start: a, step: b }, Abscissa::Even { start: c, step: d }) => {
            assert_eq!(
                (a, b),
                (c, d),
                "start and step 5.0, 0.25 are exact in E13.5"
            );
        }
        (Abscissa::Uneven(a), Abscissa::Uneven(b)) => assert_close(a, b, rel_x, "x"),
        _ => panic!("abscissa kind changed"),
    }
}

#[test]
fn dataset58_round_trips_every_variant() {
    for complex in [false, true] {
        for even in [false, true] {
            for precision in [Precision::Single, Precision::Double] {
                for encoding in [
                    Encoding::Ascii,
                    Encoding::Binary {
                        little_endian: true,
                    },
                    Encoding::Binary {
                        little_endian: false,
                    },
                ] {
                    let f = sample58(complex, even, precision, encoding);
                    let bytes = uff::write(&[Dataset::Function(f.clone())]).unwrap();
                    let back = read_one58(&bytes);
                    let what = format!("{complex} {even} {precision:?} {encoding:?}");
                    match (encoding, precision) {
                        // Exact: raw f64.
                        (Encoding::Binary { .. }, Precision::Double) => {
                            assert_eq!(back, f, "{what}")
                        }
                        // Exact in f32: compare with the values rounded to f32.
                        (Encoding::Binary { .. }, Precision::Single) => {
                            let mut g = f.clone();
                            let r = |v: f64| f64::from(v as f32);
                            g.ordinate = match &f.ordinate {
                                Ordinate::Real(v) => {
                                    Ordinate::Real(v.iter().map(|&x| r(x)).collect())
                                }
                                Ordinate::Complex(v) => Ordinate::Complex(
                                    v.iter().map(|c| C64::new(r(c.re), r(c.im))).collect(),
                                ),
                            };
                            if let Abscissa::Uneven(x) = &f.abscissa {
                                g.abscissa = Abscissa::Uneven(x.iter().map(|&v| r(v)).collect());
                            }
                            assert_eq!(back, g, "{what}");
                            assert_58(&back, &f, 6.0e-8, 6.0e-8); // f32 rounding, 2^-24
                        }
                        (Encoding::Ascii, Precision::Double) => assert_58(&back, &f, E20, E13),
                        (Encoding::Ascii, Precision::Single) => assert_58(&back, &f, E13, E13),
                    }
                }
            }
        }
    }
}

#[test]
fn dataset58_ascii_double_is_13_digits_and_record7_step_7() {
    // One value per sign; an abscissa step with more digits than E13.5 holds.
    let y = vec![std::f64::consts::PI, -std::f64::consts::E];
    let mut f = Uff58::new(
        Abscissa::Even {
            start: 0.0,
            step: 1.0 / 3.0,
        },
        Ordinate::Real(y.clone()),
    );
    f.precision = Precision::Double;
    let back = read_one58(&uff::write(&[Dataset::Function(f)]).unwrap());
    let Ordinate::Real(b) = &back.ordinate else {
        panic!()
    };
    assert_close(b, &y, E20, "y");
    let Abscissa::Even { step, .. } = back.abscissa else {
        panic!()
    };
    assert!(
        (step - 1.0 / 3.0).abs() <= 5e-7 * (1.0 / 3.0),
        "{step}: 7 digits for a positive step"
    );
}

#[test]
fn dataset55_round_trips() {
    let nodes = vec![1, 2, 30, 4000];
    let re: Vec<f64> = values(nodes.len() * 3, 3);
    let normal = Uff55 {
        id: [
            "mode shapes".into(),
            "NONE".into(),
            "NONE".into(),
            "NONE".into(),
            "mode 1".into(),
        ],
        model_type: 1,
        analysis: Analysis55::NormalMode {
            load_case: 1,
            mode: 1,
            frequency_hz: 17.0446,
            modal_mass: 2.5,
            viscous_damping_ratio: 0.00222,
            hysteretic_damping_ratio: 0.0,
        },
        data_characteristic: 2,
        specific_data_type: 8,
        values_per_node: 3,
        nodes: nodes.clone(),
        values: NodeValues::Real(re.clone()),
    };
    // Six complex values per node: twelve numbers, two lines per node.
    let c: Vec<C64> = values(nodes.len() * 6, 4)
        .into_iter()
        .zip(values(nodes.len() * 6, 5))
        .map(|(a, b)| C64::new(a, b))
        .collect();
    let complex = Uff55 {
        analysis: Analysis55::ComplexMode {
            second_order: false,
            load_case: 0,
            mode: 3,
            eigenvalue: C64::new(-0.25, 107.1),
            modal_a: C64::new(1.5, -0.5),
            modal_b: C64::new(0.0, 2.0),
        },
        data_characteristic: 3,
        values_per_node: 6,
        values: NodeValues::Complex(c.clone()),
        ..normal.clone()
    };
    let fr = Uff55 {
        analysis: Analysis55::FrequencyResponse {
            load_case: 2,
            step: 9,
            frequency_hz: 27.25,
        },
        ..normal.clone()
    };
    let other = Uff55 {
        analysis: Analysis55::Other {
            analysis_type: 4,
            ints: vec![1, 2, 3, 4, 5, 6, 7, 8, 9],
            reals: vec![0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5],
        },
        ..normal.clone()
    };
    let sets = [normal, complex, fr, other];
    let bytes = uff::write(&sets.clone().map(Dataset::Modal)).unwrap();
    let file = uff::read(&bytes).unwrap();
    let back: Vec<&Uff55> = file.modal().collect();
    assert_eq!(back.len(), 4);
    for (b, o) in back.iter().zip(&sets) {
        assert_eq!(b.id, o.id);
        assert_eq!(b.nodes, o.nodes);
        assert_eq!(
            (
                b.model_type,
                b.data_characteristic,
                b.specific_data_type,
                b.values_per_node
            ),
            (
                o.model_type,
                o.data_characteristic,
                o.specific_data_type,
                o.values_per_node
            )
        );
        assert_eq!(b.analysis.analysis_type(), o.analysis.analysis_type());
        let flat = |v: &NodeValues| match v {
            NodeValues::Real(v) => v.clone(),
            NodeValues::Complex(v) => v.iter().flat_map(|c| [c.re, c.im]).collect(),
        };
        assert_close(&flat(&b.values), &flat(&o.values), E13, "shape");
    }
    // Exactly representable record 8 values come back exactly.
    assert_eq!(back[1].analysis, sets[1].analysis);
    assert_eq!(back[2].analysis, sets[2].analysis);
    assert_eq!(back[3].analysis, sets[3].analysis);
    let Analysis55::NormalMode { frequency_hz, .. } = back[0].analysis else {
        panic!()
    };
    assert_eq!(frequency_hz, 17.0446);
    assert!(close(back[0].value(1, 2).unwrap().re, re[5], E13));
    assert_eq!(back[0].value(1, 3), None, "three values per node");
}

#[test]
fn nodes_and_headers_round_trip() {
    let nodes: Vec<Node> = (0..5)
        .map(|k| Node {
            label: k + 1,
            definition_cs: k % 2,
            displacement_cs: 0,
            color: 11,
            xyz: [values(1, k as u64)[0], -1.0 / 3.0, 1e-300],
        })
        .collect();
    let header = Uff151 {
        model_name: "braun1980-hydraulic.toml".into(),
        description: "frequency response".into(),
        db_app: "aris".into(),
        created: ("14-Dec-26".into(), "21:30:00".into()),
        version: (1, 2, 0),
        saved: ("14-Dec-26".into(), "21:31:00".into()),
        program: "aris 0.1.0".into(),
        written: ("14-Dec-26".into(), "21:32:00".into()),
    };
    let sets = vec![
        Dataset::Header(header.clone()),
        Dataset::Units(Uff164::si()),
        Dataset::Nodes15(nodes.clone()),
        Dataset::Nodes2411(nodes.clone()),
    ];
    let file = uff::read(&uff::write(&sets).unwrap()).unwrap();
    assert!(file.notes.is_empty(), "{:?}", file.notes);
    assert_eq!(file.entries.len(), 4);
    assert_eq!(file.entries[0].dataset, sets[0], "151 exact");
    assert_eq!(file.entries[1].dataset, sets[1], "164 exact (D25.17)");
    assert_eq!(file.entries[3].dataset, sets[3], "2411 exact (D25.17)");
    let Dataset::Nodes15(n15) = &file.entries[2].dataset else {
        panic!()
    };
    for (a, b) in n15.iter().zip(&nodes) {
        assert_eq!(
            (a.label, a.definition_cs, a.displacement_cs, a.color),
            (b.label, b.definition_cs, b.displacement_cs, b.color)
        );
        assert_close(&a.xyz, &b.xyz, E13, "15 xyz");
    }
    assert_eq!(file.nodes().count(), 10);
    // The start lines: each dataset after the previous one's end marker.
    assert_eq!(file.entries[0].line, 1);
    assert_eq!(file.entries[1].line, 11);
}

/// A hand-written file in the layout of the dataset descriptions: a 151 header, an unknown
/// dataset 82 (skipped with a note), a complex uneven double 58, a real even single 58 with
/// touching fields and `D` exponents, a 55 normal mode and a 15.
const SAMPLE: &str = "    -1
   151
model.fem
NONE
NONE
14-Dec-26 21:00:00           1         0         0
14-Dec-26 21:00:00
hand written
14-Dec-26 21:00:00
    -1
    -1
    82
         1         3         0
NONE
         1         2         3
    -1
    -1
    58
H_101+Z_1-Z
NONE
NONE
NONE
NONE
    4         1    1         0 fuselage         101   3      rotor         1  -3
         6         3         0  0.00000E+00  0.00000E+00  0.00000E+00
        18    0    0    0 Frequency            Hz
        12    1    0    0 Acceleration         m/s^2
        13    0    1    0 Force                N
         0    0    0    0 NONE                 NONE
  1.00000E+01  1.500000000000E+00 -2.500000000000E-01
  2.00000E+01 -3.000000000000E+00  1.250000000000E-01
  4.00000E+01  6.000000000000E+00  0.000000000000E+00
    -1
    -1
    58
NONE
NONE
NONE
NONE
NONE
    1         0    0         0       NONE         0   0       NONE         0   0
         2         7         1  2.50000E+00  5.00000E-01  0.00000E+00
        17    0    0    0 Time                 s
         0    0    0    0 NONE                 NONE
         0    0    0    0 NONE                 NONE
         0    0    0    0 NONE                 NONE
 1.000000D+00-2.000000D+00 3.000000D+00-4.000000D+00 5.000000D+00-6.000000D+00
  7.00000E+00
    -1
    -1
    55
NONE
NONE
NONE
NONE
NONE
         1         2         2         8         2         3
         2         4         1         1
  1.70446E+01  2.50000E+00  2.22000E-03  0.00000E+00
         1
  1.00000E+00  0.00000E+00 -5.00000E-01
         2
  2.50000E-01  1.00000E+00  0.00000E+00
    -1
    -1
    15
         1         0         0        11  0.00000E+00  0.00000E+00  1.00000E+00
         2         0         0        11 -1.00000E+00  2.50000E-01  0.00000E+00
    -1
";

#[test]
fn hand_written_sample_reads_known_numbers() {
    let file = uff::read(SAMPLE.as_bytes()).unwrap();
    assert_eq!(file.entries.len(), 5);
    assert_eq!(file.notes.len(), 1);
    assert_eq!(file.notes[0].dataset, Some(82));
    assert_eq!(file.notes[0].line, 11);
    let Dataset::Header(h) = &file.entries[0].dataset else {
        panic!()
    };
    assert_eq!(h.model_name, "model.fem");
    assert_eq!(h.program, "hand written");
    assert_eq!(h.version, (1, 0, 0));
    let f: Vec<&Uff58> = file.functions().collect();
    assert_eq!(f[0].id[0], "H_101+Z_1-Z");
    assert_eq!(f[0].function_type, function_type::FRF);
    assert_eq!(
        f[0].response,
        Dof {
            entity: "fuselage".into(),
            node: 101,
            direction: 3
        }
    );
    assert_eq!(f[0].reference.node, 1);
    assert_eq!(f[0].reference.direction, -3);
    assert_eq!(f[0].ordinate_axis.units, "m/s^2");
    assert_eq!(f[0].ordinate_axis.length_exp, 1);
    assert_eq!(f[0].abscissa, Abscissa::Uneven(vec![10.0, 20.0, 40.0]));
    assert_eq!(
        f[0].ordinate,
        Ordinate::Complex(vec![
            C64::new(1.5, -0.25),
            C64::new(-3.0, 0.125),
            C64::new(6.0, 0.0)
        ])
    );
    assert_eq!(f[1].precision, Precision::Single);
    assert_eq!(f[1].function_type, function_type::TIME_RESPONSE);
    assert_eq!(f[1].x(), vec![2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5]);
    assert_eq!(
        f[1].ordinate,
        Ordinate::Real(vec![1.0, -2.0, 3.0, -4.0, 5.0, -6.0, 7.0])
    );
    let m: Vec<&Uff55> = file.modal().collect();
    assert_eq!(
        m[0].analysis,
        Analysis55::NormalMode {
            load_case: 1,
            mode: 1,
            frequency_hz: 17.0446,
            modal_mass: 2.5,
            viscous_damping_ratio: 0.00222,
            hysteretic_damping_ratio: 0.0
        }
    );
    assert_eq!(m[0].nodes, vec![1, 2]);
    assert_eq!(
        m[0].values,
        NodeValues::Real(vec![1.0, 0.0, -0.5, 0.25, 1.0, 0.0])
    );
    let n: Vec<&Node> = file.nodes().collect();
    assert_eq!(n[1].xyz, [-1.0, 0.25, 0.0]);
    assert_eq!(n[1].color, 11);
    // CR/LF line ends read the same.
    let crlf = SAMPLE.replace('\n', "\r\n");
    assert_eq!(uff::read(crlf.as_bytes()).unwrap(), file);
}

fn read_err(text: &str) -> (Option<u32>, usize, String, String) {
    match uff::read(text.as_bytes()) {
        Err(Error::UffRead {
            dataset,
            line,
            field,
            expected,
            ..
        }) => (dataset, line, field, expected),
        other => panic!("expected a UffRead error, got {other:?}"),
    }
}

/// The `k`-th line (1-based) of the sample replaced.
fn with_line(k: usize, new: &str) -> String {
    SAMPLE
        .lines()
        .enumerate()
        .map(|(i, l)| if i + 1 == k { new } else { l })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn malformed_files_name_dataset_line_and_field() {
    // Lines of SAMPLE: the first 58 starts on 17, its data on 30..32, its end on 33; the
    // second 58's record 7 is on 42, data on 47..48; the 55's record 8 on 59.
    assert_eq!(
        SAMPLE.lines().nth(29),
        Some("  1.00000E+01  1.500000000000E+00 -2.500000000000E-01")
    );
    // Non-numeric field.
    let (d, l, f, _) = read_err(&with_line(
        31,
        "  2.00000E+01 -3.0000x0000000E+00  1.250000000000E-01",
    ));
    assert_eq!((d, l), (Some(58), 31));
    assert!(f.contains("record 12"), "{f}");
    // NaN ordinate.
    let (d, l, f, e) = read_err(&with_line(
        31,
        "  2.00000E+01                 NaN  1.250000000000E-01",
    ));
    assert_eq!((d, l), (Some(58), 31));
    assert!(f.contains("value 5") && e.contains("finite"), "{f}: {e}");
    // Too many values: a wrong record length.
    let (d, l, _, e) = read_err(&with_line(
        32,
        "  4.00000E+01  6.000000000000E+00  0.000000000000E+00  1.0",
    ));
    assert_eq!((d, l), (Some(58), 32));
    assert!(e.contains("9 values"), "{e}");
    // Too few values (a data line lost).
    let lost: String = SAMPLE
        .lines()
        .enumerate()
        .filter(|(i, _)| *i + 1 != 32)
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    let (d, l, _, e) = read_err(&lost);
    assert_eq!((d, l), (Some(58), 32));
    assert!(e.contains("9 values"), "{e}");
    // Record 7: an ordinate data type that does not exist.
    let (d, l, f, _) = read_err(&with_line(
        42,
        "         3         7         1  2.50000E+00  5.00000E-01  0.00000E+00",
    ));
    assert_eq!((d, l), (Some(58), 42));
    assert!(f.contains("record 7 field 1"), "{f}");
    // 55 record 8 non-numeric.
    let (d, l, f, _) = read_err(&with_line(
        59,
        "  1.70446E+01  2.5000?E+00  2.22000E-03  0.00000E+00",
    ));
    assert_eq!((d, l), (Some(55), 59));
    assert!(f.contains("record 8"), "{f}");
    // Missing end marker at the end of the file: names the start line.
    let cut = SAMPLE.trim_end().strip_suffix("    -1").unwrap();
    let (d, _, f, e) = read_err(cut);
    assert_eq!(d, Some(15));
    assert!(
        f.contains("end of dataset") && e.contains("line"),
        "{f}: {e}"
    );
    // Garbage where a dataset should start.
    let (d, l, _, e) = read_err(&format!("{SAMPLE}garbage\n"));
    assert_eq!((d, l), (None, SAMPLE.lines().count() + 1));
    assert!(e.contains("-1"), "{e}");
    // A 58 that ends inside its header.
    let (d, _, f, e) = read_err("    -1\n    58\nNONE\nNONE\n    -1\n");
    assert_eq!(d, Some(58));
    assert!(
        f.contains("record 3") && e.contains("truncated"),
        "{f}: {e}"
    );
}

#[test]
fn binary_58b_errors() {
    let f = sample58(
        true,
        false,
        Precision::Double,
        Encoding::Binary {
            little_endian: true,
        },
    );
    let bytes = uff::write(&[Dataset::Function(f.clone())]).unwrap();
    // Truncated inside the binary data.
    let cut = &bytes[..bytes.len() - 100];
    match uff::read(cut) {
        Err(Error::UffRead {
            dataset: Some(58),
            line: 14,
            field,
            ..
        }) => assert!(field.contains("binary"), "{field}"),
        other => panic!("{other:?}"),
    }
    // Eight bytes too many before the end marker: a wrong record length.
    let mut long = bytes[..bytes.len() - 7].to_vec();
    long.extend_from_slice(&[0u8; 8]);
    long.extend_from_slice(b"    -1\n");
    match uff::read(&long) {
        Err(Error::UffRead {
            dataset: Some(58),
            expected,
            ..
        }) => assert!(expected.contains("wrong record length"), "{expected}"),
        other => panic!("{other:?}"),
    }
    // A line break before the end marker (some writers add one) is accepted.
    let mut crlf = bytes[..bytes.len() - 7].to_vec();
    crlf.extend_from_slice(b"\r\n    -1\n");
    assert!(uff::read(&crlf).is_ok());
    // A byte count in the identifier record that disagrees with record 7 (pyuff 2.5.8 writes
    // 8 bytes per point for complex sets): the data is read by record 7, with a note.
    let text = String::from_utf8_lossy(&bytes[..200]).into_owned();
    let declared = format!("{:>12}", 37 * 3 * 8);
    assert!(text.contains(&declared), "{text}");
    let mut wrong = bytes.clone();
    let at = text.find(&declared).unwrap();
    wrong[at..at + 12].copy_from_slice(format!("{:>12}", 37 * 8).as_bytes());
    let file = uff::read(&wrong).unwrap();
    assert_eq!(file.notes.len(), 1, "{:?}", file.notes);
    assert!(
        file.notes[0].message.contains("record 7 implies 888"),
        "{:?}",
        file.notes
    );
    assert_eq!(file.functions().next().unwrap().ordinate, f.ordinate);
    // A NaN in the binary data is refused.
    let mut nan = bytes.clone();
    let at = bytes.len() - 7 - 8;
    nan[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    match uff::read(&nan) {
        Err(Error::UffRead {
            dataset: Some(58),
            expected,
            ..
        }) => assert!(expected.contains("finite"), "{expected}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn writer_refuses_what_the_format_cannot_hold() {
    let mut f = sample58(false, true, Precision::Double, Encoding::Ascii);
    f.response.entity = "a name longer than ten".into();
    assert!(matches!(
        uff::write(&[Dataset::Function(f.clone())]),
        Err(Error::UffWrite { dataset: 58, .. })
    ));
    f.response.entity = "m/s²".into();
    assert!(uff::write(&[Dataset::Function(f.clone())]).is_err());
    f.response.entity = "NONE".into();
    f.ordinate = Ordinate::Real(vec![1.0, f64::NAN]);
    assert!(uff::write(&[Dataset::Function(f.clone())]).is_err());
    f.ordinate = Ordinate::Real(vec![1.0, 2.0]);
    f.abscissa = Abscissa::Uneven(vec![1.0]);
    assert!(uff::write(&[Dataset::Function(f.clone())]).is_err());
    f.abscissa = Abscissa::Uneven(vec![1.0, 2.0]);
    f.response.direction = 7;
    assert!(uff::write(&[Dataset::Function(f)]).is_err());
}

/// Reads every prefix of `bytes` and every single-byte mutation: `Ok` or `Err`, never a panic.
fn no_panic_on_damage(bytes: &[u8]) {
    for cut in 0..bytes.len() {
        let _ = uff::read(&bytes[..cut]);
    }
    let mut m = bytes.to_vec();
    for at in 0..bytes.len() {
        let orig = m[at];
        for b in [b'x', b'-', b'9', b'\n', b' ', b'b', 0xff, 0x00] {
            m[at] = b;
            let _ = uff::read(&m);
        }
        m[at] = orig;
    }
}

#[test]
fn damaged_files_never_panic() {
    no_panic_on_damage(SAMPLE.as_bytes());
    let mut f = sample58(
        true,
        false,
        Precision::Double,
        Encoding::Binary {
            little_endian: true,
        },
    );
    f.ordinate = Ordinate::Complex(f.ordinate.to_complex()[..5].to_vec());
    f.abscissa = Abscissa::Uneven(f.x()[..5].to_vec());
    let mut g = sample58(
        false,
        true,
        Precision::Single,
        Encoding::Binary {
            little_endian: false,
        },
    );
    g.ordinate = Ordinate::Real(vec![1.0, 2.0, 3.0]);
    let mut h = sample58(false, false, Precision::Single, Encoding::Ascii);
    h.ordinate = Ordinate::Real(vec![1.0, -2.0, 3.0]);
    h.abscissa = Abscissa::Uneven(vec![0.5, 1.0, 1.5]);
    let bytes = uff::write(&[
        Dataset::Function(f),
        Dataset::Function(g),
        Dataset::Function(h),
        Dataset::Units(Uff164::si()),
        Dataset::Nodes2411(vec![Node::new(1, [0.5, -0.5, 2.0])]),
    ])
    .unwrap();
    assert!(uff::read(&bytes).is_ok());
    no_panic_on_damage(&bytes);
}

// ---- pyuff ---------------------------------------------------------------------------------

#[path = "uff/pyuff.rs"]
mod pyuff;

#[test]
fn utf8_names_count_characters_as_pyuff_writes_them() {
    // pyuff formats ` %10s` of a UTF-8 name in characters, so the following columns move by
    // the extra bytes; columns are counted in characters for such lines.
    let line = "    4         1    1         0 fuselage         101   3      rotor         1  -3";
    assert!(SAMPLE.contains(line));
    let utf8 = SAMPLE.replace(line, &line.replace("fuselage", "füselagë"));
    let file = uff::read(utf8.as_bytes()).unwrap();
    let f = file.functions().next().unwrap();
    assert_eq!(f.response.entity, "füselagë");
    assert_eq!((f.response.node, f.response.direction), (101, 3));
    assert_eq!((f.reference.node, f.reference.direction), (1, -3));
}
