//! Writing dataset 58 and 58b: checks what the format can hold, then record by record in the
//! widths of the dataset description (see the parent module), every field after a blank.

use super::{Abscissa, Axis, Encoding, Ordinate, Uff58};
use crate::error::{Error, Result};
use crate::uff::text;
use crate::uff::Precision;

fn check(f: &Uff58) -> Result<()> {
    let ds = 58;
    for (k, s) in f.id.iter().enumerate() {
        text::check_text(ds, &format!("ID line {}", k + 1), s, 80)?;
    }
    text::check_int(ds, "function type", i64::from(f.function_type), 5)?;
    text::check_int(ds, "function id", f.function_id, 10)?;
    text::check_int(ds, "version", f.version, 5)?;
    text::check_int(ds, "load case", f.load_case, 10)?;
    for (what, d) in [("response", &f.response), ("reference", &f.reference)] {
        text::check_text(ds, &format!("{what} entity name"), &d.entity, 10)?;
        text::check_int(ds, &format!("{what} node"), d.node, 10)?;
        if !(-6..=6).contains(&d.direction) {
            return Err(Error::UffWrite {
                dataset: ds,
                field: format!("{what} direction"),
                expected: format!("-6 to 6, not {}", d.direction),
            });
        }
    }
    for (k, a) in [
        &f.abscissa_axis,
        &f.ordinate_axis,
        &f.denominator_axis,
        &f.z_axis,
    ]
    .into_iter()
    .enumerate()
    {
        let rec = k + 8;
        text::check_int(
            ds,
            &format!("record {rec} specific data type"),
            a.data_type.into(),
            10,
        )?;
        for (w, v) in [
            ("length", a.length_exp),
            ("force", a.force_exp),
            ("temperature", a.temperature_exp),
        ] {
            text::check_int(ds, &format!("record {rec} {w} units exponent"), v.into(), 5)?;
        }
        text::check_text(ds, &format!("record {rec} axis label"), &a.label, 20)?;
        text::check_text(ds, &format!("record {rec} axis units label"), &a.units, 20)?;
    }
    let n = f.ordinate.len();
    if n == 0 {
        return Err(Error::UffWrite {
            dataset: ds,
            field: "ordinate".into(),
            expected: "at least one value".into(),
        });
    }
    text::check_int(ds, "number of values", n as i64, 10)?;
    text::check_finite(ds, "z-axis value", f.z_axis_value)?;
    match &f.abscissa {
        Abscissa::Even { start, step } => {
            text::check_finite(ds, "abscissa start", *start)?;
            text::check_finite(ds, "abscissa step", *step)?;
        }
        Abscissa::Uneven(x) => {
            if x.len() != n {
                return Err(Error::UffWrite {
                    dataset: ds,
                    field: "abscissa".into(),
                    expected: format!("one value per ordinate value ({n}), not {}", x.len()),
                });
            }
            for (k, v) in x.iter().enumerate() {
                text::check_finite(ds, &format!("abscissa value {}", k + 1), *v)?;
            }
        }
    }
    let bad = match &f.ordinate {
        Ordinate::Real(v) => v.iter().position(|x| !x.is_finite()),
        Ordinate::Complex(v) => v
            .iter()
            .position(|x| !(x.re.is_finite() && x.im.is_finite())),
    };
    if let Some(k) = bad {
        return Err(Error::UffWrite {
            dataset: ds,
            field: format!("ordinate value {}", k + 1),
            expected: "a finite number".into(),
        });
    }
    Ok(())
}

fn axis_record(out: &mut String, a: &Axis) {
    text::i_field(out, a.data_type.into(), 10);
    text::i_field(out, a.length_exp.into(), 5);
    text::i_field(out, a.force_exp.into(), 5);
    text::i_field(out, a.temperature_exp.into(), 5);
    out.push(' ');
    text::a_field(out, if a.label.is_empty() { "NONE" } else { &a.label }, 20);
    out.push(' ');
    text::a_field(out, if a.units.is_empty() { "NONE" } else { &a.units }, 20);
    out.push('\n');
}

/// The flat record 12 sequence: `[x,] re [, im]` per point.
fn flat(f: &Uff58) -> Vec<f64> {
    let x = match &f.abscissa {
        Abscissa::Uneven(x) => Some(x),
        Abscissa::Even { .. } => None,
    };
    let mut v = Vec::new();
    match &f.ordinate {
        Ordinate::Real(y) => {
            for (k, y) in y.iter().enumerate() {
                v.extend(x.map(|x| x[k]));
                v.push(*y);
            }
        }
        Ordinate::Complex(y) => {
            for (k, y) in y.iter().enumerate() {
                v.extend(x.map(|x| x[k]));
                v.push(y.re);
                v.push(y.im);
            }
        }
    }
    v
}

/// Writes one dataset 58 (or 58b) into `out`.
pub(crate) fn write(f: &Uff58, out: &mut Vec<u8>) -> Result<()> {
    check(f)?;
    let n = f.ordinate.len();
    let values = flat(f);
    let even = matches!(f.abscissa, Abscissa::Even { .. });
    let complex = matches!(f.ordinate, Ordinate::Complex(_));
    let single = f.precision == Precision::Single;
    let size = if single { 4 } else { 8 };
    let mut s = String::new();
    s.push_str("    -1\n");
    let mut idr = String::from("    58");
    if let Encoding::Binary { little_endian } = f.encoding {
        idr.push('b');
        let bytes = values.len() * size;
        for (v, w) in [
            (if little_endian { 1 } else { 2 }, 6),
            (2, 6),
            (11, 12),
            (bytes as i64, 12),
            (0, 6),
            (0, 6),
            (0, 12),
            (0, 12),
        ] {
            text::i_field(&mut idr, v, w);
        }
    }
    text::a_field(&mut s, &idr, 80);
    s.push('\n');
    for l in &f.id {
        text::id_line(&mut s, l);
    }
    // Record 6.
    text::i_field(&mut s, f.function_type.into(), 5);
    text::i_field(&mut s, f.function_id, 10);
    text::i_field(&mut s, f.version, 5);
    text::i_field(&mut s, f.load_case, 10);
    for d in [&f.response, &f.reference] {
        s.push(' ');
        let e = if d.entity.is_empty() {
            "NONE"
        } else {
            &d.entity
        };
        for _ in e.len()..10 {
            s.push(' ');
        }
        s.push_str(e);
        text::i_field(&mut s, d.node, 10);
        text::i_field(&mut s, d.direction.into(), 4);
    }
    s.push('\n');
    // Record 7.
    text::i_field(&mut s, f.ordinate_data_type().into(), 10);
    text::i_field(&mut s, n as i64, 10);
    text::i_field(&mut s, i64::from(even), 10);
    let (start, step) = match f.abscissa {
        Abscissa::Even { start, step } => (start, step),
        Abscissa::Uneven(_) => (0.0, 0.0),
    };
    for v in [start, step, f.z_axis_value] {
        text::e_field(&mut s, v, 13, 6);
    }
    s.push('\n');
    for a in [
        &f.abscissa_axis,
        &f.ordinate_axis,
        &f.denominator_axis,
        &f.z_axis,
    ] {
        axis_record(&mut s, a);
    }
    match f.encoding {
        Encoding::Binary { little_endian } => {
            out.extend_from_slice(s.as_bytes());
            out.reserve(values.len() * size);
            for v in &values {
                if single {
                    let x = *v as f32;
                    out.extend_from_slice(&if little_endian {
                        x.to_le_bytes()
                    } else {
                        x.to_be_bytes()
                    });
                } else {
                    out.extend_from_slice(&if little_endian {
                        v.to_le_bytes()
                    } else {
                        v.to_be_bytes()
                    });
                }
            }
            out.extend_from_slice(b"    -1\n");
        }
        Encoding::Ascii => {
            // (width, decimals) per field of a line, repeating.
            let line: &[(usize, usize)] = match (single, even, complex) {
                (true, _, _) => &[(13, 6); 6],
                (false, true, _) => &[(20, 13); 4],
                (false, false, false) => &[(13, 6), (20, 13), (13, 6), (20, 13)],
                (false, false, true) => &[(13, 6), (20, 13), (20, 13)],
            };
            for chunk in values.chunks(line.len()) {
                for (v, &(w, d)) in chunk.iter().zip(line) {
                    let v = if single { f64::from(*v as f32) } else { *v };
                    text::e_field(&mut s, v, w, d);
                }
                s.push('\n');
            }
            s.push_str("    -1\n");
            out.extend_from_slice(s.as_bytes());
        }
    }
    Ok(())
}
