//! Dataset 55: data at nodes (mode shapes, frequency-response shapes).
//!
//! Records 1–5: ID lines. Record 6: `6I10` model type, analysis type, data characteristic
//! (1 scalar, 2 three-DOF translation, 3 six-DOF translation and rotation, ...), specific data
//! type, data type (2 real, 5 complex), number of values per node (NDV). Record 7: `8I10`
//! number of integer parameters NINT, number of real parameters NRVAL, then the NINT integers.
//! Record 8: `6E13.5` the NRVAL reals. For normal modes (analysis type 2) the integers are load
//! case and mode number, the reals frequency (Hz), modal mass, modal viscous and hysteretic
//! damping ratio; for complex modes (3 first order, 7 second order) the reals are eigenvalue,
//! modal A and modal B as real/imaginary pairs. Then per node: record 9 `I10` the node number,
//! record 10 `6E13.5` its NDV values (real, imaginary pairs when complex), 6 to a line.

use super::text::{self, Ctx};
use crate::error::{Error, Result};
use crate::frf::C64;

/// Records 7 and 8 by analysis type.
#[derive(Debug, Clone, PartialEq)]
pub enum Analysis55 {
    /// Analysis type 2.
    NormalMode {
        /// Load case number.
        load_case: i64,
        /// Mode number.
        mode: i64,
        /// Natural frequency, Hz.
        frequency_hz: f64,
        /// Modal mass.
        modal_mass: f64,
        /// Modal viscous damping ratio.
        viscous_damping_ratio: f64,
        /// Modal hysteretic damping ratio.
        hysteretic_damping_ratio: f64,
    },
    /// Analysis types 3 (complex eigenvalue, first order) and 7 (second order).
    ComplexMode {
        /// Type 7 rather than 3.
        second_order: bool,
        /// Load case number.
        load_case: i64,
        /// Mode number.
        mode: i64,
        /// The eigenvalue λ, rad/s (`Re λ = −ζω`, `Im λ = ω_d`).
        eigenvalue: C64,
        /// Modal A.
        modal_a: C64,
        /// Modal B.
        modal_b: C64,
    },
    /// Analysis type 5.
    FrequencyResponse {
        /// Load case number.
        load_case: i64,
        /// Frequency step number.
        step: i64,
        /// Frequency, Hz.
        frequency_hz: f64,
    },
    /// Any other analysis type, in record 7/8's general form.
    Other {
        /// Record 6 field 2.
        analysis_type: i32,
        /// Record 7's integer parameters.
        ints: Vec<i64>,
        /// Record 8's real parameters.
        reals: Vec<f64>,
    },
}

impl Analysis55 {
    /// Record 6 field 2.
    pub fn analysis_type(&self) -> i32 {
        match self {
            Analysis55::NormalMode { .. } => 2,
            Analysis55::ComplexMode { second_order, .. } => {
                if *second_order {
                    7
                } else {
                    3
                }
            }
            Analysis55::FrequencyResponse { .. } => 5,
            Analysis55::Other { analysis_type, .. } => *analysis_type,
        }
    }

    fn params(&self) -> (Vec<i64>, Vec<f64>) {
        match self {
            Analysis55::NormalMode {
                load_case,
                mode,
                frequency_hz,
                modal_mass,
                viscous_damping_ratio,
                hysteretic_damping_ratio,
            } => (
                vec![*load_case, *mode],
                vec![
                    *frequency_hz,
                    *modal_mass,
                    *viscous_damping_ratio,
                    *hysteretic_damping_ratio,
                ],
            ),
            Analysis55::ComplexMode {
                load_case,
                mode,
                eigenvalue,
                modal_a,
                modal_b,
                ..
            } => (
                vec![*load_case, *mode],
                vec![
                    eigenvalue.re,
                    eigenvalue.im,
                    modal_a.re,
                    modal_a.im,
                    modal_b.re,
                    modal_b.im,
                ],
            ),
            Analysis55::FrequencyResponse {
                load_case,
                step,
                frequency_hz,
            } => (vec![*load_case, *step], vec![*frequency_hz]),
            Analysis55::Other { ints, reals, .. } => (ints.clone(), reals.clone()),
        }
    }
}

/// The values at the nodes.
#[derive(Debug, Clone, PartialEq)]
pub enum NodeValues {
    /// Data type 2: `values_per_node` reals per node.
    Real(Vec<f64>),
    /// Data type 5: `values_per_node` complex values per node.
    Complex(Vec<C64>),
}

/// Dataset 55.
#[derive(Debug, Clone, PartialEq)]
pub struct Uff55 {
    /// ID lines 1–5 (`NONE` when empty).
    pub id: [String; 5],
    /// Record 6 field 1: 0 unknown, 1 structural, 2 heat transfer, 3 fluid flow.
    pub model_type: i32,
    /// Records 7 and 8, with the analysis type.
    pub analysis: Analysis55,
    /// Record 6 field 3: 1 scalar, 2 three-DOF translation, 3 six-DOF translation and rotation.
    pub data_characteristic: i32,
    /// Record 6 field 4: 8 displacement, 11 velocity, 12 acceleration, ...
    pub specific_data_type: i32,
    /// Record 6 field 6 (NDV): values per node (3 for X, Y, Z; 6 with RX, RY, RZ).
    pub values_per_node: usize,
    /// Node numbers, one per node record.
    pub nodes: Vec<i64>,
    /// `values_per_node` values per node, node after node.
    pub values: NodeValues,
}

impl Uff55 {
    /// The `k`-th value (0-based, `k < values_per_node`) at the `i`-th node, as complex.
    pub fn value(&self, i: usize, k: usize) -> Option<C64> {
        if k >= self.values_per_node {
            return None;
        }
        let j = i.checked_mul(self.values_per_node)?.checked_add(k)?;
        match &self.values {
            NodeValues::Real(v) => v.get(j).map(|&x| C64::new(x, 0.0)),
            NodeValues::Complex(v) => v.get(j).copied(),
        }
    }
}

/// Integers from consecutive lines until `n` are read; returns them and the next line index.
fn ints_across(
    body: &[(usize, &[u8])],
    mut at: usize,
    n: usize,
    ctx: Ctx,
    what: &str,
) -> Result<(Vec<i64>, usize)> {
    let mut out = Vec::new();
    while out.len() < n {
        let Some(&(line, l)) = body.get(at) else {
            let line = body.last().map_or(0, |l| l.0) + 1;
            return Err(ctx.truncated(line, what.to_string()));
        };
        let v = text::ints(l, 10).map_err(|f| ctx.err(line, what, "integers (I10)", &f))?;
        out.extend(v);
        at += 1;
    }
    if out.len() > n {
        let line = body[at - 1].0;
        return Err(ctx.err(line, what, format!("{n} integers"), body[at - 1].1));
    }
    Ok((out, at))
}

/// Reals from consecutive lines until `n` are read.
fn reals_across(
    body: &[(usize, &[u8])],
    mut at: usize,
    n: usize,
    ctx: Ctx,
    what: &dyn Fn() -> String,
) -> Result<(Vec<f64>, usize)> {
    let mut out = Vec::with_capacity(n.min(4096));
    while out.len() < n {
        let Some(&(line, l)) = body.get(at) else {
            let line = body.last().map_or(0, |l| l.0) + 1;
            return Err(ctx.truncated(line, what()));
        };
        let v = text::reals(l, &[13]).map_err(|f| ctx.err(line, what(), "a number (E13.5)", &f))?;
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(ctx.err(line, what(), "a finite number", x.to_string().as_bytes()));
        }
        out.extend(v);
        at += 1;
        if out.len() > n {
            return Err(ctx.err(line, what(), format!("{n} values (record length)"), l));
        }
    }
    Ok((out, at))
}

/// Reads a 55 dataset from the lines between its identifier record and end marker.
pub(crate) fn read(body: &[(usize, &[u8])], ctx: Ctx, id_line: usize) -> Result<Uff55> {
    if body.len() < 8 {
        let line = body.last().map_or(id_line, |l| l.0) + 1;
        return Err(ctx.truncated(
            line,
            format!("record {} (the 8 header records)", body.len() + 1),
        ));
    }
    let id: [String; 5] = std::array::from_fn(|k| text::text(body[k].1));
    let (l6, r6) = body[5];
    let f6 = text::ints(r6, 10).map_err(|f| ctx.err(l6, "record 6", "six integers (6I10)", &f))?;
    if f6.len() != 6 {
        return Err(ctx.err(l6, "record 6", "six integers (6I10)", r6));
    }
    let small = |k: usize, what: &str| -> Result<i32> {
        i32::try_from(f6[k]).map_err(|_| {
            ctx.err(
                l6,
                format!("record 6 field {} ({what})", k + 1),
                "a small integer",
                r6,
            )
        })
    };
    let model_type = small(0, "model type")?;
    let analysis_type = small(1, "analysis type")?;
    let data_characteristic = small(2, "data characteristic")?;
    let specific_data_type = small(3, "specific data type")?;
    let complex = match f6[4] {
        2 | 4 => false,
        5 | 6 => true,
        _ => {
            return Err(ctx.err(
                l6,
                "record 6 field 5 (data type)",
                "2 (real) or 5 (complex)",
                f6[4].to_string().as_bytes(),
            ))
        }
    };
    let ndv = usize::try_from(f6[5])
        .ok()
        .filter(|&n| (1..=1000).contains(&n))
        .ok_or_else(|| {
            ctx.err(
                l6,
                "record 6 field 6 (values per node)",
                "1 to 1000",
                f6[5].to_string().as_bytes(),
            )
        })?;
    // Record 7: NINT, NRVAL, then NINT integers (8 to a line).
    let (l7, r7) = body[6];
    let head = text::ints(r7, 10).map_err(|f| ctx.err(l7, "record 7", "integers (8I10)", &f))?;
    if head.len() < 2 {
        return Err(ctx.err(l7, "record 7", "NINT and NRVAL (8I10)", r7));
    }
    let count = |v: i64, what: &str| -> Result<usize> {
        usize::try_from(v)
            .ok()
            .filter(|&n| n <= 100)
            .ok_or_else(|| ctx.err(l7, what, "0 to 100", v.to_string().as_bytes()))
    };
    let nint = count(head[0], "record 7 field 1 (number of integer values)")?;
    let nreal = count(head[1], "record 7 field 2 (number of real values)")?;
    let mut ints: Vec<i64> = head[2..].to_vec();
    let mut at = 7;
    if ints.len() < nint {
        let (more, next) = ints_across(
            body,
            at,
            nint - ints.len(),
            ctx,
            "record 7 (integer parameters)",
        )?;
        ints.extend(more);
        at = next;
    } else if ints.len() > nint {
        return Err(ctx.err(
            l7,
            "record 7",
            format!("{} integers (NINT = {nint})", nint + 2),
            r7,
        ));
    }
    let (reals, mut at) = reals_across(body, at, nreal, ctx, &|| {
        "record 8 (real parameters)".to_string()
    })?;
    let int = |k: usize| ints.get(k).copied().unwrap_or(0);
    let real = |k: usize| reals.get(k).copied().unwrap_or(0.0);
    let analysis = match analysis_type {
        2 => Analysis55::NormalMode {
            load_case: int(0),
            mode: int(1),
            frequency_hz: real(0),
            modal_mass: real(1),
            viscous_damping_ratio: real(2),
            hysteretic_damping_ratio: real(3),
        },
        3 | 7 => Analysis55::ComplexMode {
            second_order: analysis_type == 7,
            load_case: int(0),
            mode: int(1),
            eigenvalue: C64::new(real(0), real(1)),
            modal_a: C64::new(real(2), real(3)),
            modal_b: C64::new(real(4), real(5)),
        },
        5 => Analysis55::FrequencyResponse {
            load_case: int(0),
            step: int(1),
            frequency_hz: real(0),
        },
        t => Analysis55::Other {
            analysis_type: t,
            ints: ints.clone(),
            reals: reals.clone(),
        },
    };
    // Records 9 and 10 per node.
    let per = if complex { 2 * ndv } else { ndv };
    let mut nodes = Vec::new();
    let mut flat = Vec::new();
    while at < body.len() {
        let (line, l) = body[at];
        let node_fields = text::ints(l, 10)
            .ok()
            .filter(|v| v.len() == 1)
            .ok_or_else(|| ctx.err(line, "record 9 (node number)", "one integer (I10)", l))?;
        let node = node_fields[0];
        let (v, next) = reals_across(body, at + 1, per, ctx, &|| {
            format!("record 10 (the {per} values of node {node})")
        })?;
        nodes.push(node);
        flat.extend(v);
        at = next;
    }
    let values = if complex {
        NodeValues::Complex(flat.chunks_exact(2).map(|c| C64::new(c[0], c[1])).collect())
    } else {
        NodeValues::Real(flat)
    };
    Ok(Uff55 {
        id,
        model_type,
        analysis,
        data_characteristic,
        specific_data_type,
        values_per_node: ndv,
        nodes,
        values,
    })
}

/// Writes one dataset 55.
pub(crate) fn write(m: &Uff55) -> Result<String> {
    let ds = 55;
    for (k, s) in m.id.iter().enumerate() {
        text::check_text(ds, &format!("ID line {}", k + 1), s, 80)?;
    }
    let (ints, reals) = m.analysis.params();
    if ints.is_empty() || reals.is_empty() || ints.len() > 10 || reals.len() > 12 {
        return Err(Error::UffWrite {
            dataset: ds,
            field: "records 7 and 8".into(),
            expected: "1 to 10 integer and 1 to 12 real parameters".into(),
        });
    }
    for (k, v) in ints.iter().enumerate() {
        text::check_int(ds, &format!("record 7 integer {}", k + 1), *v, 10)?;
    }
    for (k, v) in reals.iter().enumerate() {
        text::check_finite(ds, &format!("record 8 value {}", k + 1), *v)?;
    }
    let ndv = m.values_per_node;
    let n_values = match &m.values {
        NodeValues::Real(v) => v.len(),
        NodeValues::Complex(v) => v.len(),
    };
    if ndv == 0 || n_values != m.nodes.len() * ndv {
        return Err(Error::UffWrite {
            dataset: ds,
            field: "values".into(),
            expected: format!(
                "{} values ({} nodes × {ndv} per node), not {n_values}",
                m.nodes.len() * ndv,
                m.nodes.len()
            ),
        });
    }
    for (k, n) in m.nodes.iter().enumerate() {
        text::check_int(ds, &format!("node number {}", k + 1), *n, 10)?;
    }
    let flat: Vec<f64> = match &m.values {
        NodeValues::Real(v) => v.clone(),
        NodeValues::Complex(v) => v.iter().flat_map(|c| [c.re, c.im]).collect(),
    };
    if let Some(k) = flat.iter().position(|x| !x.is_finite()) {
        return Err(Error::UffWrite {
            dataset: ds,
            field: format!("value {}", k + 1),
            expected: "a finite number".into(),
        });
    }
    for (k, v) in [
        m.model_type,
        m.analysis.analysis_type(),
        m.data_characteristic,
        m.specific_data_type,
    ]
    .into_iter()
    .enumerate()
    {
        text::check_int(ds, &format!("record 6 field {}", k + 1), v.into(), 10)?;
    }
    text::check_int(ds, "values per node", ndv as i64, 10)?;
    let mut s = String::new();
    text::open(&mut s, 55);
    for l in &m.id {
        text::id_line(&mut s, l);
    }
    let data_type = if matches!(m.values, NodeValues::Complex(_)) {
        5
    } else {
        2
    };
    for v in [
        i64::from(m.model_type),
        i64::from(m.analysis.analysis_type()),
        i64::from(m.data_characteristic),
        i64::from(m.specific_data_type),
        data_type,
        ndv as i64,
    ] {
        text::i_field(&mut s, v, 10);
    }
    s.push('\n');
    let mut rec7 = vec![ints.len() as i64, reals.len() as i64];
    rec7.extend(&ints);
    for chunk in rec7.chunks(8) {
        for v in chunk {
            text::i_field(&mut s, *v, 10);
        }
        s.push('\n');
    }
    for chunk in reals.chunks(6) {
        for v in chunk {
            text::e_field(&mut s, *v, 13, 6);
        }
        s.push('\n');
    }
    let per = flat.len() / m.nodes.len().max(1);
    for (k, n) in m.nodes.iter().enumerate() {
        text::i_field(&mut s, *n, 10);
        s.push('\n');
        for chunk in flat[k * per..(k + 1) * per].chunks(6) {
            for v in chunk {
                text::e_field(&mut s, *v, 13, 6);
            }
            s.push('\n');
        }
    }
    text::close(&mut s);
    Ok(s)
}
