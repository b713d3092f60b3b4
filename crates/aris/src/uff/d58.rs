//! Dataset 58 (function at nodal DOF) and its binary variant 58b.
//!
//! Records 1–5: ID lines (80A1). Record 6: `2(I5,I10),2(1X,10A1,I10,I4)` function type, id,
//! version, load case, response entity/node/direction, reference entity/node/direction.
//! Record 7: `3I10,3E13.5` ordinate data type (2/4 real single/double, 5/6 complex), number
//! of values, abscissa spacing (1 even, 0 uneven), abscissa start and step, z-axis value.
//! Records 8–11: `I10,3I5,2(1X,20A1)` abscissa, ordinate, ordinate-denominator and z-axis
//! characteristics (specific data type, length/force/temperature unit exponents, label,
//! units label). Record 12: the values — `6E13.5` single precision, `4E20.12` double even,
//! `2(E13.5,E20.12)` double uneven real, `E13.5,2E20.12` double uneven complex — ordered
//! `x, Re y, Im y` with `x` only for uneven spacing; in 58b the same sequence as raw IEEE
//! values (f32 or f64, byte order from the identifier record), then `    -1`.

use super::text::{self, Ctx, Lines};
use super::{Note, Precision};
use crate::error::{Error, Result};
use crate::frf::C64;

mod write;
pub(crate) use write::write;

/// Record 6 field 1: the function types of the dataset 58 description.
pub mod function_type {
    /// General or unknown.
    pub const GENERAL: u32 = 0;
    /// Time response.
    pub const TIME_RESPONSE: u32 = 1;
    /// Auto spectrum.
    pub const AUTO_SPECTRUM: u32 = 2;
    /// Cross spectrum.
    pub const CROSS_SPECTRUM: u32 = 3;
    /// Frequency response function.
    pub const FRF: u32 = 4;
    /// Transmissibility.
    pub const TRANSMISSIBILITY: u32 = 5;
    /// Coherence.
    pub const COHERENCE: u32 = 6;
    /// Power spectral density.
    pub const PSD: u32 = 9;

    /// The name of a function type (0–27), `"unknown"` otherwise.
    pub fn name(t: u32) -> &'static str {
        const NAMES: [&str; 28] = [
            "general",
            "time response",
            "auto spectrum",
            "cross spectrum",
            "frequency response function",
            "transmissibility",
            "coherence",
            "auto correlation",
            "cross correlation",
            "power spectral density",
            "energy spectral density",
            "probability density function",
            "spectrum",
            "cumulative frequency distribution",
            "peaks valley",
            "stress/cycles",
            "strain/cycles",
            "orbit",
            "mode indicator function",
            "force pattern",
            "partial power",
            "partial coherence",
            "eigenvalue",
            "eigenvector",
            "shock response spectrum",
            "finite impulse response filter",
            "multiple coherence",
            "order function",
        ];
        NAMES.get(t as usize).copied().unwrap_or("unknown")
    }
}

/// A degree of freedom: record 6's entity name, node and direction.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Dof {
    /// Entity name (at most 10 characters; `NONE` if unused).
    pub entity: String,
    /// Node number.
    pub node: i64,
    /// Direction: 0 scalar, ±1..±3 translation X, Y, Z, ±4..±6 rotation X, Y, Z.
    pub direction: i32,
}

/// Records 8–11: the data characteristics of one axis.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Axis {
    /// Specific data type (0 unknown, 1 general, 8 displacement, 11 velocity, 12
    /// acceleration, 13 excitation force, 15 pressure, 17 time, 18 frequency, ...).
    pub data_type: i32,
    /// Length units exponent.
    pub length_exp: i32,
    /// Force units exponent.
    pub force_exp: i32,
    /// Temperature units exponent.
    pub temperature_exp: i32,
    /// Axis label (at most 20 characters; `NONE` if not used).
    pub label: String,
    /// Axis units label (at most 20 characters; `NONE` if not used).
    pub units: String,
}

/// The abscissa: even spacing (start and step, record 7) or the values themselves.
#[derive(Debug, Clone, PartialEq)]
pub enum Abscissa {
    /// `x_k = start + k·step`.
    Even {
        /// The first abscissa value.
        start: f64,
        /// The increment.
        step: f64,
    },
    /// One abscissa value per ordinate value.
    Uneven(Vec<f64>),
}

/// The ordinate values.
#[derive(Debug, Clone, PartialEq)]
pub enum Ordinate {
    /// Real values (data types 2 and 4).
    Real(Vec<f64>),
    /// Complex values (data types 5 and 6).
    Complex(Vec<C64>),
}

impl Ordinate {
    /// The number of values.
    pub fn len(&self) -> usize {
        match self {
            Ordinate::Real(v) => v.len(),
            Ordinate::Complex(v) => v.len(),
        }
    }

    /// Whether there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values as complex numbers (real ones with zero imaginary part).
    pub fn to_complex(&self) -> Vec<C64> {
        match self {
            Ordinate::Real(v) => v.iter().map(|&x| C64::new(x, 0.0)).collect(),
            Ordinate::Complex(v) => v.clone(),
        }
    }
}

/// ASCII (58) or binary (58b) record 12.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Fixed-column text.
    Ascii,
    /// Raw IEEE 754 values; `little_endian` is the byte order (written little endian).
    Binary {
        /// Byte order of the values.
        little_endian: bool,
    },
}

/// Dataset 58: a function at nodal DOF.
#[derive(Debug, Clone, PartialEq)]
pub struct Uff58 {
    /// ID lines 1–5 (records 1–5; `NONE` when empty). Line 1 is the function description.
    pub id: [String; 5],
    /// Record 6 field 1, see [`function_type`].
    pub function_type: u32,
    /// Function identification number.
    pub function_id: i64,
    /// Version or sequence number.
    pub version: i64,
    /// Load case identification number (0: single point excitation).
    pub load_case: i64,
    /// Response DOF.
    pub response: Dof,
    /// Reference DOF.
    pub reference: Dof,
    /// Single or double precision of the values.
    pub precision: Precision,
    /// Record 7 field 6: z-axis value.
    pub z_axis_value: f64,
    /// Record 8: abscissa characteristics.
    pub abscissa_axis: Axis,
    /// Record 9: ordinate (numerator) characteristics.
    pub ordinate_axis: Axis,
    /// Record 10: ordinate denominator characteristics.
    pub denominator_axis: Axis,
    /// Record 11: z-axis characteristics.
    pub z_axis: Axis,
    /// The abscissa.
    pub abscissa: Abscissa,
    /// The ordinate.
    pub ordinate: Ordinate,
    /// ASCII or binary values.
    pub encoding: Encoding,
}

impl Uff58 {
    /// A function with the given values and every other field at its neutral default:
    /// `NONE` ID lines and labels, an FRF (type 4), double precision, ASCII, frequency
    /// abscissa (specific data type 18).
    pub fn new(abscissa: Abscissa, ordinate: Ordinate) -> Self {
        let none = |n: &str| Dof {
            entity: n.into(),
            node: 0,
            direction: 0,
        };
        Uff58 {
            id: std::array::from_fn(|_| "NONE".to_string()),
            function_type: function_type::FRF,
            function_id: 0,
            version: 0,
            load_case: 0,
            response: none("NONE"),
            reference: none("NONE"),
            precision: Precision::Double,
            z_axis_value: 0.0,
            abscissa_axis: Axis {
                data_type: 18,
                label: "NONE".into(),
                units: "NONE".into(),
                ..Axis::default()
            },
            ordinate_axis: none_axis(),
            denominator_axis: none_axis(),
            z_axis: none_axis(),
            abscissa,
            ordinate,
            encoding: Encoding::Ascii,
        }
    }

    /// The abscissa values, one per ordinate value.
    pub fn x(&self) -> Vec<f64> {
        match &self.abscissa {
            Abscissa::Even { start, step } => (0..self.ordinate.len())
                .map(|k| start + k as f64 * step)
                .collect(),
            Abscissa::Uneven(x) => x.clone(),
        }
    }

    /// Record 7 field 1: 2, 4 (real single, double), 5, 6 (complex single, double).
    pub fn ordinate_data_type(&self) -> i32 {
        match (&self.ordinate, self.precision) {
            (Ordinate::Real(_), Precision::Single) => 2,
            (Ordinate::Real(_), Precision::Double) => 4,
            (Ordinate::Complex(_), Precision::Single) => 5,
            (Ordinate::Complex(_), Precision::Double) => 6,
        }
    }
}

fn none_axis() -> Axis {
    Axis {
        label: "NONE".into(),
        units: "NONE".into(),
        ..Axis::default()
    }
}

// ---- reading -------------------------------------------------------------------------------

/// Records 1–11, parsed.
struct Head {
    f: Uff58,
    n: usize,
    even: bool,
    complex: bool,
}

fn int_field(ctx: Ctx, line: usize, f: &[u8], name: &str, blank_ok: bool) -> Result<i64> {
    if blank_ok && f.trim_ascii().is_empty() {
        return Ok(0);
    }
    text::parse_int(f).ok_or_else(|| ctx.err(line, name, "an integer", f))
}

fn i32_field(ctx: Ctx, line: usize, f: &[u8], name: &str) -> Result<i32> {
    let v = int_field(ctx, line, f, name, true)?;
    i32::try_from(v).map_err(|_| ctx.err(line, name, "an integer of at most 9 digits", f))
}

fn axis(ctx: Ctx, (line, l): (usize, &[u8]), rec: usize) -> Result<Axis> {
    let f = text::fixed(l, &[10, 5, 5, 5, 21, 21]);
    let name = |k: usize, what: &str| format!("record {rec} field {k} ({what})");
    Ok(Axis {
        data_type: i32_field(ctx, line, f[0], &name(1, "specific data type"))?,
        length_exp: i32_field(ctx, line, f[1], &name(2, "length units exponent"))?,
        force_exp: i32_field(ctx, line, f[2], &name(3, "force units exponent"))?,
        temperature_exp: i32_field(ctx, line, f[3], &name(4, "temperature units exponent"))?,
        label: text::text(f[4]),
        units: text::text(f[5]),
    })
}

fn head(ctx: Ctx, rec: &[(usize, &[u8])]) -> Result<Head> {
    let id: [String; 5] = std::array::from_fn(|k| text::text(rec[k].1));
    // Record 6.
    let (l6, r6) = rec[5];
    let f = text::fixed(r6, &[5, 10, 5, 10, 11, 10, 4, 11, 10, 4]);
    let ft = int_field(ctx, l6, f[0], "record 6 field 1 (function type)", false)?;
    let function_type = u32::try_from(ft)
        .map_err(|_| ctx.err(l6, "record 6 field 1 (function type)", "0 to 27", f[0]))?;
    let dir = |k: usize, what: &str| -> Result<i32> {
        let name = format!("record 6 field {} ({what} direction)", k + 1);
        let d = i32_field(ctx, l6, f[k], &name)?;
        if (-6..=6).contains(&d) {
            Ok(d)
        } else {
            Err(ctx.err(l6, name, "a direction from -6 to 6", f[k]))
        }
    };
    let response = Dof {
        entity: text::text(f[4]),
        node: int_field(ctx, l6, f[5], "record 6 field 6 (response node)", true)?,
        direction: dir(6, "response")?,
    };
    let reference = Dof {
        entity: text::text(f[7]),
        node: int_field(ctx, l6, f[8], "record 6 field 9 (reference node)", true)?,
        direction: dir(9, "reference")?,
    };
    // Record 7: 3I10,3E13.5.
    let (l7, r7) = rec[6];
    let by_space: Vec<&[u8]> = r7
        .split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
        .collect();
    let f7: Vec<&[u8]> = if (5..=6).contains(&by_space.len())
        && by_space[..3].iter().all(|t| text::parse_int(t).is_some())
        && by_space[3..].iter().all(|t| text::parse_real(t).is_some())
    {
        by_space
    } else {
        text::fixed(r7, &[10, 10, 10, 13, 13, 13])
    };
    let odt = int_field(
        ctx,
        l7,
        f7[0],
        "record 7 field 1 (ordinate data type)",
        false,
    )?;
    let (complex, precision) = match odt {
        2 => (false, Precision::Single),
        4 => (false, Precision::Double),
        5 => (true, Precision::Single),
        6 => (true, Precision::Double),
        _ => {
            return Err(ctx.err(
                l7,
                "record 7 field 1 (ordinate data type)",
                "2, 4 (real single, double) or 5, 6 (complex single, double)",
                f7[0],
            ))
        }
    };
    let n = int_field(ctx, l7, f7[1], "record 7 field 2 (number of values)", false)?;
    let n = usize::try_from(n).ok().filter(|&n| n >= 1).ok_or_else(|| {
        ctx.err(
            l7,
            "record 7 field 2 (number of values)",
            "at least 1",
            f7[1],
        )
    })?;
    let spacing = int_field(ctx, l7, f7[2], "record 7 field 3 (abscissa spacing)", false)?;
    let even = match spacing {
        1 => true,
        0 => false,
        _ => {
            return Err(ctx.err(
                l7,
                "record 7 field 3 (abscissa spacing)",
                "0 (uneven) or 1 (even)",
                f7[2],
            ))
        }
    };
    let real = |k: usize, what: &str, blank_ok: bool| -> Result<f64> {
        let name = format!("record 7 field {} ({what})", k + 1);
        let fld: &[u8] = f7.get(k).copied().unwrap_or(b"");
        if blank_ok && fld.trim_ascii().is_empty() {
            return Ok(0.0);
        }
        match text::parse_real(fld) {
            Some(v) if v.is_finite() => Ok(v),
            _ => Err(ctx.err(l7, name, "a finite number", fld)),
        }
    };
    let start = real(3, "abscissa minimum", false)?;
    let step = real(4, "abscissa increment", false)?;
    let z_axis_value = real(5, "z-axis value", true)?;
    let abscissa = if even {
        Abscissa::Even { start, step }
    } else {
        Abscissa::Uneven(Vec::new())
    };
    let ordinate = if complex {
        Ordinate::Complex(Vec::new())
    } else {
        Ordinate::Real(Vec::new())
    };
    let mut f58 = Uff58::new(abscissa, ordinate);
    f58.id = id;
    f58.function_type = function_type;
    f58.function_id = int_field(ctx, l6, f[1], "record 6 field 2 (function id)", true)?;
    f58.version = int_field(ctx, l6, f[2], "record 6 field 3 (version)", true)?;
    f58.load_case = int_field(ctx, l6, f[3], "record 6 field 4 (load case)", true)?;
    f58.response = response;
    f58.reference = reference;
    f58.precision = precision;
    f58.z_axis_value = z_axis_value;
    f58.abscissa_axis = axis(ctx, rec[7], 8)?;
    f58.ordinate_axis = axis(ctx, rec[8], 9)?;
    f58.denominator_axis = axis(ctx, rec[9], 10)?;
    f58.z_axis = axis(ctx, rec[10], 11)?;
    Ok(Head {
        f: f58,
        n,
        even,
        complex,
    })
}

/// Values per point in record 12: `x` (uneven) + 1 or 2 ordinate parts.
fn per_point(h: &Head) -> usize {
    usize::from(!h.even) + if h.complex { 2 } else { 1 }
}

/// Distributes record 12's flat values into the abscissa and ordinate, checking each.
fn fill(
    mut h: Head,
    values: Vec<f64>,
    ctx: Ctx,
    line_of: impl Fn(usize) -> usize,
) -> Result<Uff58> {
    let p = per_point(&h);
    for (k, v) in values.iter().enumerate() {
        if !v.is_finite() {
            let point = k / p + 1;
            return Err(ctx.err(
                line_of(k),
                format!("record 12, value {} (point {point})", k + 1),
                "a finite number (NaN or infinite ordinates are refused)",
                v.to_string().as_bytes(),
            ));
        }
    }
    let off = usize::from(!h.even);
    if !h.even {
        h.f.abscissa = Abscissa::Uneven(values.iter().step_by(p).copied().collect());
    }
    h.f.ordinate = if h.complex {
        Ordinate::Complex(
            values
                .chunks_exact(p)
                .map(|c| C64::new(c[off], c[off + 1]))
                .collect(),
        )
    } else {
        Ordinate::Real(values.chunks_exact(p).map(|c| c[off]).collect())
    };
    Ok(h.f)
}

/// Reads an ASCII 58 dataset from the lines between its identifier record and end marker.
pub(crate) fn read_ascii(body: &[(usize, &[u8])], ctx: Ctx, id_line: usize) -> Result<Uff58> {
    if body.len() < 11 {
        let line = body.last().map_or(id_line, |l| l.0) + 1;
        return Err(ctx.truncated(
            line,
            format!("record {} (the 11 header records)", body.len() + 1),
        ));
    }
    let h = head(ctx, &body[..11])?;
    let widths: &[usize] = match (h.f.precision, h.even, h.complex) {
        (Precision::Single, _, _) => &[13; 6],
        (Precision::Double, true, _) => &[20; 4],
        (Precision::Double, false, false) => &[13, 20],
        (Precision::Double, false, true) => &[13, 20, 20],
    };
    let want = h.n.saturating_mul(per_point(&h));
    let mut values = Vec::with_capacity(want.min(body.len() * 6));
    let mut lines_of = Vec::with_capacity(values.capacity());
    for &(line, l) in &body[11..] {
        let v = text::reals(l, widths).map_err(|f| {
            ctx.err(
                line,
                format!("record 12, value {}", values.len() + 1),
                "a number",
                &f,
            )
        })?;
        if values.len() + v.len() > want {
            return Err(ctx.err(
                line,
                "record 12 (data values)",
                format!(
                    "{want} values in all ({} points as record 7 declares), not more",
                    h.n
                ),
                l,
            ));
        }
        lines_of.extend(std::iter::repeat_n(line, v.len()));
        values.extend(v);
    }
    if values.len() < want {
        let line = body.last().map_or(id_line, |l| l.0) + 1;
        return Err(Error::UffRead {
            dataset: ctx.dataset,
            line,
            field: "record 12 (data values)".into(),
            expected: format!("{want} values ({} points as record 7 declares)", h.n),
            found: format!("{} values before the end marker (truncated?)", values.len()),
        });
    }
    fill(h, values, ctx, |k| lines_of[k])
}

/// Reads a 58b dataset: the identifier record's fields (`rest`, after `58b`), the 11 ASCII
/// records, the binary values and the end marker.
pub(crate) fn read_binary(
    lines: &mut Lines,
    ctx: Ctx,
    rest: &[u8],
    start: usize,
    notes: &mut Vec<Note>,
) -> Result<Uff58> {
    let id_line = lines.line() - 1;
    let fields = text::ints(rest, 6).map_err(|f| {
        ctx.err(
            id_line,
            "58b identifier record",
            "integer fields (I6,I6,I12,I12,...)",
            &f,
        )
    })?;
    if fields.len() < 4 {
        return Err(ctx.err(
            id_line,
            "58b identifier record",
            "byte order, floating-point format, ASCII line count and byte count",
            rest,
        ));
    }
    let little_endian = match fields[0] {
        1 => true,
        2 => false,
        _ => {
            return Err(ctx.err(
                id_line,
                "58b field 3 (byte ordering)",
                "1 (little endian) or 2 (big endian)",
                fields[0].to_string().as_bytes(),
            ))
        }
    };
    if !matches!(fields[1], 0 | 2) {
        return Err(ctx.err(
            id_line,
            "58b field 4 (floating-point format)",
            "2 (IEEE 754); DEC VMS and IBM formats are not read",
            fields[1].to_string().as_bytes(),
        ));
    }
    if fields[2] != 11 {
        return Err(ctx.err(
            id_line,
            "58b field 5 (number of ASCII lines)",
            "11 (records 1 to 11)",
            fields[2].to_string().as_bytes(),
        ));
    }
    let mut rec = Vec::with_capacity(11);
    for k in 0..11 {
        match lines.next_line() {
            Some((_, l)) if text::is_marker(l) => {
                return Err(ctx.truncated(lines.line() - 1, format!("record {}", k + 1)))
            }
            Some(x) => rec.push(x),
            None => return Err(ctx.truncated(lines.line(), format!("record {}", k + 1))),
        }
    }
    let mut h = head(ctx, &rec)?;
    let size = if h.f.precision == Precision::Single {
        4
    } else {
        8
    };
    let data_line = lines.line();
    let n_values = h.n.checked_mul(per_point(&h));
    let n_bytes = n_values.and_then(|v| v.checked_mul(size));
    let declared = fields[3];
    let Some((n_values, n_bytes)) = n_values
        .zip(n_bytes)
        .filter(|&(_, b)| b <= lines.remaining())
    else {
        return Err(Error::UffRead {
            dataset: ctx.dataset,
            line: data_line,
            field: "record 12 (binary data)".into(),
            expected: format!(
                "{} points of {} bytes each as record 7 declares",
                h.n,
                per_point(&h) * size
            ),
            found: format!(
                "{} bytes to the end of the file (truncated?)",
                lines.remaining()
            ),
        });
    };
    if i64::try_from(n_bytes).ok() != Some(declared) {
        notes.push(Note {
            line: start,
            dataset: ctx.dataset,
            message: format!(
                "58b identifier record declares {declared} bytes, record 7 implies {n_bytes}: read {n_bytes}"
            ),
        });
    }
    let bytes = lines.take(n_bytes).unwrap_or_default();
    let values: Vec<f64> = if size == 4 {
        bytes
            .chunks_exact(4)
            .map(|c| {
                let a = [c[0], c[1], c[2], c[3]];
                f64::from(if little_endian {
                    f32::from_le_bytes(a)
                } else {
                    f32::from_be_bytes(a)
                })
            })
            .collect()
    } else {
        bytes
            .chunks_exact(8)
            .map(|c| {
                let mut a = [0u8; 8];
                a.copy_from_slice(c);
                if little_endian {
                    f64::from_le_bytes(a)
                } else {
                    f64::from_be_bytes(a)
                }
            })
            .collect()
    };
    debug_assert_eq!(values.len(), n_values);
    lines.skip_breaks();
    match lines.next_line() {
        Some((_, l)) if text::is_marker(l) => {}
        Some((line, l)) => {
            return Err(ctx.err(
                line,
                "end of dataset",
                format!("the end marker `    -1` right after the {n_bytes} bytes record 7 declares (wrong record length?)"),
                l,
            ))
        }
        None => {
            return Err(ctx.err(
                lines.line(),
                "end of dataset",
                "the end marker `    -1` after the binary data",
                b"the end of the file",
            ))
        }
    }
    h.f.encoding = Encoding::Binary { little_endian };
    fill(h, values, ctx, |_| data_line)
}
