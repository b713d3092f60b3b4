//! Datasets 15 and 2411: nodes.
//!
//! 15: one record per node, `4I10,1P3E13.5`: node label, definition coordinate system,
//! displacement coordinate system, colour, X, Y, Z. 2411: two records per node, `4I10` (the
//! same four integers) and `1P3D25.16` (X, Y, Z in double precision).

use super::text::{self, Ctx};
use crate::error::Result;

/// A node: label, coordinate systems, colour and position.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// Node label (number).
    pub label: i64,
    /// Definition (export) coordinate system number.
    pub definition_cs: i64,
    /// Displacement coordinate system number.
    pub displacement_cs: i64,
    /// Colour.
    pub color: i64,
    /// Coordinates X, Y, Z in the definition system.
    pub xyz: [f64; 3],
}

impl Node {
    /// A node in the global system (0), colour 0.
    pub fn new(label: i64, xyz: [f64; 3]) -> Self {
        Node {
            label,
            definition_cs: 0,
            displacement_cs: 0,
            color: 0,
            xyz,
        }
    }
}

fn four_ints(ctx: Ctx, line: usize, l: &[u8], rec: &str) -> Result<[i64; 4]> {
    let v = text::ints(l, 10).map_err(|f| ctx.err(line, rec, "four integers (4I10)", &f))?;
    <[i64; 4]>::try_from(v.as_slice()).map_err(|_| ctx.err(line, rec, "four integers (4I10)", l))
}

fn three_reals(ctx: Ctx, line: usize, l: &[u8], rec: &str, w: usize) -> Result<[f64; 3]> {
    let v = text::reals(l, &[w]).map_err(|f| ctx.err(line, rec, "a number", &f))?;
    let xyz = <[f64; 3]>::try_from(v.as_slice())
        .map_err(|_| ctx.err(line, rec, "three coordinates", l))?;
    if let Some(x) = xyz.iter().find(|x| !x.is_finite()) {
        return Err(ctx.err(line, rec, "a finite coordinate", x.to_string().as_bytes()));
    }
    Ok(xyz)
}

fn node(i: [i64; 4], xyz: [f64; 3]) -> Node {
    Node {
        label: i[0],
        definition_cs: i[1],
        displacement_cs: i[2],
        color: i[3],
        xyz,
    }
}

/// Reads dataset 15.
pub(crate) fn read15(body: &[(usize, &[u8])], ctx: Ctx, _id: usize) -> Result<Vec<Node>> {
    let mut out = Vec::with_capacity(body.len());
    for &(line, l) in body {
        if l.trim_ascii().is_empty() {
            continue;
        }
        // 4I10 then 3E13.5: split by whitespace when that gives 7 numbers, else by columns.
        let tokens: Vec<&[u8]> = l
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty())
            .collect();
        let fields: Vec<&[u8]> = if tokens.len() == 7 {
            tokens
        } else {
            text::fixed(l, &[10, 10, 10, 10, 13, 13, 13])
        };
        let mut ints = [0i64; 4];
        for (k, f) in fields[..4].iter().enumerate() {
            ints[k] = text::parse_int(f).ok_or_else(|| {
                ctx.err(
                    line,
                    format!("record 1 field {} (node integers)", k + 1),
                    "an integer",
                    f,
                )
            })?;
        }
        let mut xyz = [0.0; 3];
        for (k, f) in fields[4..7].iter().enumerate() {
            xyz[k] = text::parse_real(f)
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    ctx.err(
                        line,
                        format!("record 1 field {} (coordinate)", k + 5),
                        "a finite number",
                        f,
                    )
                })?;
        }
        out.push(node(ints, xyz));
    }
    Ok(out)
}

/// Reads dataset 2411.
pub(crate) fn read2411(body: &[(usize, &[u8])], ctx: Ctx, _id: usize) -> Result<Vec<Node>> {
    let mut out = Vec::with_capacity(body.len() / 2);
    let mut it = body.iter().filter(|(_, l)| !l.trim_ascii().is_empty());
    while let Some(&(line, l)) = it.next() {
        let ints = four_ints(ctx, line, l, "record 1 (node integers)")?;
        let Some(&(line2, l2)) = it.next() else {
            return Err(ctx.truncated(
                line + 1,
                format!("record 2 (coordinates of node {})", ints[0]),
            ));
        };
        let xyz = three_reals(ctx, line2, l2, "record 2 (coordinates)", 25)?;
        out.push(node(ints, xyz));
    }
    Ok(out)
}

fn check(ds: u32, nodes: &[Node]) -> Result<()> {
    for (k, n) in nodes.iter().enumerate() {
        for (what, v) in [
            ("label", n.label),
            ("definition coordinate system", n.definition_cs),
            ("displacement coordinate system", n.displacement_cs),
            ("colour", n.color),
        ] {
            text::check_int(ds, &format!("node {} {what}", k + 1), v, 10)?;
        }
        for (c, v) in n.xyz.iter().enumerate() {
            text::check_finite(ds, &format!("node {} coordinate {}", k + 1, c + 1), *v)?;
        }
    }
    Ok(())
}

fn ints_record(s: &mut String, n: &Node) {
    for v in [n.label, n.definition_cs, n.displacement_cs, n.color] {
        text::i_field(s, v, 10);
    }
}

/// Writes dataset 15.
pub(crate) fn write15(nodes: &[Node]) -> Result<String> {
    check(15, nodes)?;
    let mut s = String::new();
    text::open(&mut s, 15);
    for n in nodes {
        ints_record(&mut s, n);
        for v in n.xyz {
            text::e_field(&mut s, v, 13, 6);
        }
        s.push('\n');
    }
    text::close(&mut s);
    Ok(s)
}

/// Writes dataset 2411 (coordinates with 17 decimals: exact).
pub(crate) fn write2411(nodes: &[Node]) -> Result<String> {
    check(2411, nodes)?;
    let mut s = String::new();
    text::open(&mut s, 2411);
    for n in nodes {
        ints_record(&mut s, n);
        s.push('\n');
        for v in n.xyz {
            text::e_field_with(&mut s, v, 25, 17, 'D');
        }
        s.push('\n');
    }
    text::close(&mut s);
    Ok(s)
}
