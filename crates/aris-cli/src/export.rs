//! `aris export FILE --matrices OUT.json`: the model's linear system as plain matrices, so
//! that another tool (numpy, scipy, Octave, a peer benchmark) computes the same responses.
//!
//! What is written (JSON, every number in shortest round-trip form, so it parses back to the
//! same f64): the **reduced** system aris solves, after exact elimination of the rigid links,
//!
//! ```text
//! M q̈ + C q̇ + K q = B u,    z = N q,    y_o = d_o·q + v_o·q̇ + a_o·q̈,
//! H_o,i(iω) = (d_o + iω v_o − ω² a_o) (K − ω² M + iω C)⁻¹ B[:, i],
//! ```
//!
//! with N (`basis`, original × reduced, orthonormal columns) mapping the reduced coordinates
//! back to the named ones, and beside it the assembled original M, C, K and the constraint
//! rows G (G z = 0) for a tool that wants to do its own elimination. Matrices are arrays of
//! rows. Without rigid links N is the identity and the reduced system is the original one.
//!
//! The subcommand grows by flags, each one more output file: `--state-space OUT.{json,npz,mat}`
//! writes the first-order form A, B, C, D ([`crate::export_ss`]).

use std::path::Path;

use anyhow::{bail, Result};
use aris::config::Model;
use aris::system::Combination;
use nalgebra::DMatrix;
use serde::Serialize;

/// What to export (the flags of `aris export`).
pub struct ExportArgs<'a> {
    /// `--matrices OUT.json`.
    pub matrices: Option<&'a Path>,
    /// `--state-space OUT.{json,npz,mat}`.
    pub state_space: Option<&'a Path>,
    /// `--input NAME` (repeatable; empty: every input), for `--state-space`.
    pub inputs: &'a [String],
    /// `--output NAME` (repeatable; empty: every output with a state-space form).
    pub outputs: &'a [String],
}

/// Runs `aris export`.
pub fn run(file: &Path, args: &ExportArgs, json_out: bool) -> Result<()> {
    if args.matrices.is_none() && args.state_space.is_none() {
        bail!(crate::commands::UsageError(
            "nothing to export: give --matrices OUT.json and/or --state-space \
             OUT.{json,npz,mat}"
                .into()
        ));
    }
    if args.state_space.is_none() && !(args.inputs.is_empty() && args.outputs.is_empty()) {
        bail!(crate::commands::UsageError(
            "--input and --output choose the state-space system's channels: give \
             --state-space OUT.{json,npz,mat}"
                .into()
        ));
    }
    let format = args
        .state_space
        .map(crate::export_ss::Format::of)
        .transpose()?;
    for p in [args.matrices, args.state_space].into_iter().flatten() {
        crate::write::resolve(p)?;
    }
    if let (Some(a), Some(b)) = (args.matrices, args.state_space) {
        crate::write::distinct(a, b)?;
    }
    let model = crate::load::load(file)?;
    // Everything is computed before anything is written: a model without a state-space
    // form leaves no matrices file behind either.
    let doc = args.matrices.map(|_| matrices(file, &model)).transpose()?;
    let ss = match (args.state_space, format) {
        (Some(_), Some(f)) => {
            let d = crate::export_ss::build(file, &model, args.inputs, args.outputs)?;
            let bytes = crate::export_ss::encode(&d, f)?;
            Some((d, bytes))
        }
        _ => None,
    };
    let mut written = Vec::new();
    let mut lines = Vec::new();
    if let (Some(path), Some(doc)) = (args.matrices, &doc) {
        crate::write::stream(path, |w| {
            serde_json::to_writer(&mut *w, doc).map_err(std::io::Error::from)?;
            w.write_all(b"\n")?;
            Ok(())
        })?;
        let shown = path.display().to_string();
        lines.push(format!(
            "wrote {shown}: {} coordinates ({} after eliminating the rigid links), {} inputs, \
             {} outputs",
            doc.coordinates.len(),
            doc.reduced.m.0.ncols(),
            doc.inputs.len(),
            doc.outputs.len()
        ));
        written.push(shown);
    }
    if let (Some(path), Some((d, bytes))) = (args.state_space, &ss) {
        crate::write::atomic(path, bytes)?;
        let shown = path.display().to_string();
        let mut line = format!(
            "wrote {shown}: {} states, {} inputs, {} outputs",
            d.states.len(),
            d.inputs.len(),
            d.outputs.len()
        );
        if !d.omitted_outputs.is_empty() {
            line.push_str(&format!(
                " (left out, no state-space form: {})",
                d.omitted_outputs.join(", ")
            ));
        }
        lines.push(line);
        written.push(shown);
    }
    if json_out {
        let mut v = serde_json::json!({
            "file": file.display().to_string(),
            "written": written,
        });
        if let Some((d, _)) = &ss {
            v["state_space"] = serde_json::json!({
                "states": d.states.len(),
                "inputs": d.inputs,
                "outputs": d.outputs,
                "omitted_outputs": d.omitted_outputs,
            });
        }
        return crate::out::json(&v);
    }
    for l in lines {
        crate::outln!("{l}");
    }
    Ok(())
}

/// A matrix serialised as an array of rows, without copying it.
struct Rows<'a>(&'a DMatrix<f64>);

impl Serialize for Rows<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let m = self.0;
        s.collect_seq((0..m.nrows()).map(|i| Row(m, i)))
    }
}

struct Row<'a>(&'a DMatrix<f64>, usize);

impl Serialize for Row<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let (m, i) = (self.0, self.1);
        s.collect_seq((0..m.ncols()).map(|j| m[(i, j)]))
    }
}

/// An owned matrix, serialised as rows.
struct Owned(DMatrix<f64>);

impl Serialize for Owned {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        Rows(&self.0).serialize(s)
    }
}

#[derive(Serialize)]
struct Matrices {
    format: &'static str,
    version: u32,
    file: String,
    convention: &'static str,
    coordinates: Vec<String>,
    inputs: Vec<String>,
    outputs: Vec<OutputInfo>,
    reduced: System,
    original: Original,
}

#[derive(Serialize)]
struct OutputInfo {
    name: String,
    unit: String,
}

/// One second-order system `M q̈ + C q̇ + K q = B u`, outputs `d·q + v·q̇ + a·q̈`.
#[derive(Serialize)]
struct System {
    /// N (original × reduced): z = N q.
    basis: Owned,
    m: Owned,
    c: Owned,
    k: Owned,
    /// One column per input.
    b: Owned,
    /// One row per output.
    output_displacement: Owned,
    output_velocity: Owned,
    output_acceleration: Owned,
}

/// The assembled system on the named coordinates, before eliminating G z = 0.
#[derive(Serialize)]
struct Original {
    m: Owned,
    c: Owned,
    k: Owned,
    /// One row per constraint (none without rigid links).
    g: Owned,
    b: Owned,
    output_displacement: Owned,
    output_velocity: Owned,
    output_acceleration: Owned,
}

const CONVENTION: &str = "M q'' + C q' + K q = B u; z = basis q; y = D q + V q' + A q'' \
(output_displacement, output_velocity, output_acceleration rows); \
H(i w) = (D + i w V - w^2 A) (K - w^2 M + i w C)^-1 B, w in rad/s; matrices are arrays of rows";

fn rows_of(n: usize, rows: &[&Combination]) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(rows.len(), n);
    for (i, on) in rows.iter().enumerate() {
        for &(j, v) in on.iter() {
            m[(i, j)] += v;
        }
    }
    m
}

fn stack(rows: Vec<nalgebra::RowDVector<f64>>, ncols: usize) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(rows.len(), ncols);
    for (i, r) in rows.iter().enumerate() {
        m.row_mut(i).copy_from(r);
    }
    m
}

fn matrices(file: &Path, model: &Model) -> Result<Matrices> {
    let lm = &model.linear;
    let n = lm.coordinates().len();
    let r = lm.reduce()?;
    let nr = r.m.ncols();
    let asm = lm.assemble();
    let outs = lm.outputs();
    let inputs: Vec<&Combination> = lm.inputs().iter().map(|i| &i.on).collect();
    let reduced = System {
        basis: Owned(r.basis.clone()),
        m: Owned(r.m.clone()),
        c: Owned(r.c.clone()),
        k: Owned(r.k.clone()),
        b: Owned(r.b.clone()),
        output_displacement: Owned(stack(
            r.outputs.iter().map(|o| o.displacement.clone()).collect(),
            nr,
        )),
        output_velocity: Owned(stack(
            r.outputs.iter().map(|o| o.velocity.clone()).collect(),
            nr,
        )),
        output_acceleration: Owned(stack(
            r.outputs.iter().map(|o| o.acceleration.clone()).collect(),
            nr,
        )),
    };
    let original = Original {
        m: Owned(asm.m),
        c: Owned(asm.c),
        k: Owned(asm.k),
        g: Owned(asm.g),
        b: Owned(rows_of(n, &inputs).transpose()),
        output_displacement: Owned(rows_of(
            n,
            &outs.iter().map(|o| &o.displacement).collect::<Vec<_>>(),
        )),
        output_velocity: Owned(rows_of(
            n,
            &outs.iter().map(|o| &o.velocity).collect::<Vec<_>>(),
        )),
        output_acceleration: Owned(rows_of(
            n,
            &outs.iter().map(|o| &o.acceleration).collect::<Vec<_>>(),
        )),
    };
    Ok(Matrices {
        format: "aris-matrices",
        version: 1,
        file: file.display().to_string(),
        convention: CONVENTION,
        coordinates: lm.coordinates().to_vec(),
        inputs: lm.inputs().iter().map(|i| i.name.clone()).collect(),
        outputs: outs
            .iter()
            .map(|o| OutputInfo {
                name: o.name.clone(),
                unit: o.unit.clone(),
            })
            .collect(),
        reduced,
        original,
    })
}
