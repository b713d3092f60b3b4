//! `aris export FILE --state-space OUT.{json,npz,mat}`: the model as a first-order system
//!
//! ```text
//! ẋ = A x + B u,    y = C x + D u,    H(iω) = C (iω I − A)⁻¹ B + D    (ω in rad/s),
//! ```
//!
//! u the model's inputs (forces, N), y its outputs per unit input (each with its unit), so that
//! `H` is what `aris frf` computes. The system is the library's [`aris::statespace`] form
//! (rigid links eliminated, massless undamped coordinates condensed statically, massless damped
//! ones kept as first-order states; checked there against the direct solve), written on the
//! **physical** state, not the balanced one: the first `n_m` states are displacements (named
//! by the coordinate they equal, else `q1`, `q2`, …), the next `n_m` their velocities
//! (`d/dt …`, so A's upper right block is the identity), then the first-order states. Every
//! coordinate of the model follows from the state by `z = Z x + Z_u u` (exported as `Z`,
//! `Zu` with the coordinate names). The balancing scales are powers of two, so undoing them
//! is exact.
//!
//! Outputs that need a derivative of the input (an acceleration of a massless point a force
//! acts on directly) have no such form: they are left out and listed as omitted, or refused
//! when asked for by `--output`.
//!
//! Formats, by the extension: `.json` (shortest round-trip numbers, matrices as arrays of
//! rows), `.npz` (numpy `savez` layout: one `.npy` per entry, `<f8` C-order matrices, names as
//! `<U` string arrays, text entries as 0-d `<U` arrays) and `.mat` (MATLAB/Octave Level 5,
//! [`crate::mat5`]: double matrices, names as cell columns of char rows).

use std::io::{Cursor, Write};
use std::path::Path;

use anyhow::{bail, Context, Result};
use aris::config::Model;
use aris::statespace::StateSpace;
use nalgebra::DMatrix;
use serde::Serialize;

use crate::commands::UsageError;

/// The file formats `--state-space` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `.json`.
    Json,
    /// `.npz`.
    Npz,
    /// `.mat` (Level 5).
    Mat,
}

impl Format {
    /// The format of an output path, by its extension (case-insensitive).
    pub fn of(path: &Path) -> Result<Self> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("json") => Ok(Self::Json),
            Some("npz") => Ok(Self::Npz),
            Some("mat") => Ok(Self::Mat),
            _ => bail!(UsageError(format!(
                "--state-space {}: the format is taken from the extension, which must be \
                 .json, .npz or .mat",
                path.display()
            ))),
        }
    }
}

const CONVENTION: &str = "x' = A x + B u, y = C x + D u; H(i w) = C (i w I - A)^-1 B + D, w in \
rad/s; u: the inputs (N), y: the outputs per unit input (output_units); states: displacements, \
their velocities (d/dt), first-order states; coordinates z = Z x + Zu u";

/// The state-space document, whatever the file format.
#[derive(Serialize)]
pub struct Doc {
    format: &'static str,
    version: u32,
    /// The model file as given.
    pub file: String,
    /// The model's `title`, or "".
    pub title: String,
    convention: &'static str,
    /// Input names (columns of B and D).
    pub inputs: Vec<String>,
    /// Output names (rows of C and D).
    pub outputs: Vec<String>,
    /// Output units (per unit input).
    pub output_units: Vec<String>,
    /// State names.
    pub states: Vec<String>,
    /// `displacement`, `velocity` or `first-order`, per state.
    pub state_kinds: Vec<String>,
    /// The model's named coordinates (rows of Z, Zu).
    pub coordinates: Vec<String>,
    /// Outputs left out (no proper state-space form).
    pub omitted_outputs: Vec<String>,
    /// A (nx × nx).
    #[serde(serialize_with = "rows")]
    pub a: DMatrix<f64>,
    /// B (nx × nu).
    #[serde(serialize_with = "rows")]
    pub b: DMatrix<f64>,
    /// C (ny × nx).
    #[serde(serialize_with = "rows")]
    pub c: DMatrix<f64>,
    /// D (ny × nu).
    #[serde(serialize_with = "rows")]
    pub d: DMatrix<f64>,
    /// Z of z = Z x + Zu u.
    #[serde(serialize_with = "rows", rename = "z")]
    pub z: DMatrix<f64>,
    /// Zu of z = Z x + Zu u.
    #[serde(serialize_with = "rows", rename = "zu")]
    pub zu: DMatrix<f64>,
}

fn rows<S: serde::Serializer>(m: &DMatrix<f64>, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.collect_seq((0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>()))
}

/// Builds the document: the chosen inputs (all when `inputs` is empty) and outputs (all proper
/// ones when `outputs` is empty; an improper one asked for is an error).
pub fn build(file: &Path, model: &Model, inputs: &[String], outputs: &[String]) -> Result<Doc> {
    let lm = &model.linear;
    if lm.inputs().is_empty() {
        bail!("the model has no inputs: add an `[[input]]` to the file");
    }
    if lm.outputs().is_empty() {
        bail!("the model has no outputs: add an `[[output]]` to the file");
    }
    let ss = StateSpace::new(lm)?;
    let ins: Vec<usize> = if inputs.is_empty() {
        (0..lm.inputs().len()).collect()
    } else {
        inputs
            .iter()
            .map(|n| lm.input_index(n))
            .collect::<aris::Result<_>>()?
    };
    let mut omitted = Vec::new();
    let outs: Vec<usize> = if outputs.is_empty() {
        let (ok, bad): (Vec<usize>, Vec<usize>) =
            (0..lm.outputs().len()).partition(|&o| ss.proper[o]);
        omitted = bad.iter().map(|&o| lm.outputs()[o].name.clone()).collect();
        ok
    } else {
        let outs = outputs
            .iter()
            .map(|n| lm.output_index(n))
            .collect::<aris::Result<Vec<_>>>()?;
        if let Some(&o) = outs.iter().find(|&&o| !ss.proper[o]) {
            bail!(
                "output `{}` needs a derivative of the input (an acceleration or velocity of a \
                 massless point that a force acts on directly): it has no state-space form \
                 ẋ = A x + B u, y = C x + D u",
                lm.outputs()[o].name
            );
        }
        outs
    };
    if outs.is_empty() {
        bail!(
            "no output of the model has a state-space form (each needs a derivative of the \
             input): {}",
            omitted.join(", ")
        );
    }
    let p = ss.physical();
    let nx = ss.n_states();
    let select = |m: &DMatrix<f64>, r: &[usize], c: &[usize]| {
        DMatrix::from_fn(r.len(), c.len(), |i, j| m[(r[i], c[j])])
    };
    let all_x: Vec<usize> = (0..nx).collect();
    let all_z: Vec<usize> = (0..lm.coordinates().len()).collect();
    let (states, kinds) = state_names(&ss, &p.z_of_x, lm.coordinates());
    Ok(Doc {
        format: "aris-state-space",
        version: 1,
        file: file.display().to_string(),
        title: model.title.clone().unwrap_or_default(),
        convention: CONVENTION,
        inputs: ins.iter().map(|&i| lm.inputs()[i].name.clone()).collect(),
        outputs: outs.iter().map(|&o| lm.outputs()[o].name.clone()).collect(),
        output_units: outs.iter().map(|&o| lm.outputs()[o].unit.clone()).collect(),
        states,
        state_kinds: kinds,
        coordinates: lm.coordinates().to_vec(),
        omitted_outputs: omitted,
        a: p.a,
        b: select(&p.b, &all_x, &ins),
        c: select(&p.c, &outs, &all_x),
        d: select(&p.d, &outs, &ins),
        z: p.z_of_x,
        zu: select(&ss.z_of_u, &all_z, &ins),
    })
}

/// Names of the physical states: a displacement or first-order state is named by the
/// coordinate it equals exactly (that coordinate's row of Z is the state's unit row and its
/// row of Zu is zero), else `q<k>` / `y<k>`; a velocity state is `d/dt` of its displacement.
fn state_names(ss: &StateSpace, z: &DMatrix<f64>, coords: &[String]) -> (Vec<String>, Vec<String>) {
    let (nm, nd) = (ss.n_massive, ss.n_damped);
    let equal_to = |j: usize| {
        (0..z.nrows()).find(|&i| {
            (0..z.ncols()).all(|k| z[(i, k)] == if k == j { 1.0 } else { 0.0 })
                && ss.z_of_u.row(i).iter().all(|&v| v == 0.0)
        })
    };
    let mut names = Vec::with_capacity(2 * nm + nd);
    let mut kinds = Vec::with_capacity(2 * nm + nd);
    for j in 0..nm {
        names.push(equal_to(j).map_or_else(|| format!("q{}", j + 1), |i| coords[i].clone()));
        kinds.push("displacement".to_string());
    }
    for j in 0..nm {
        names.push(format!("d/dt {}", names[j]));
        kinds.push("velocity".to_string());
    }
    for k in 0..nd {
        let j = 2 * nm + k;
        names.push(equal_to(j).map_or_else(|| format!("y{}", k + 1), |i| coords[i].clone()));
        kinds.push("first-order".to_string());
    }
    (names, kinds)
}

/// The bytes of the document in `format`.
pub fn encode(doc: &Doc, format: Format) -> Result<Vec<u8>> {
    match format {
        Format::Json => {
            let mut v = serde_json::to_vec(doc)?;
            v.push(b'\n');
            Ok(v)
        }
        Format::Npz => npz(doc),
        Format::Mat => {
            use crate::mat5::Value::{Matrix, Text, Texts};
            let vars = [
                ("A", Matrix(&doc.a)),
                ("B", Matrix(&doc.b)),
                ("C", Matrix(&doc.c)),
                ("D", Matrix(&doc.d)),
                ("Z", Matrix(&doc.z)),
                ("Zu", Matrix(&doc.zu)),
                ("inputs", Texts(&doc.inputs)),
                ("outputs", Texts(&doc.outputs)),
                ("output_units", Texts(&doc.output_units)),
                ("states", Texts(&doc.states)),
                ("state_kinds", Texts(&doc.state_kinds)),
                ("coordinates", Texts(&doc.coordinates)),
                ("omitted_outputs", Texts(&doc.omitted_outputs)),
                ("file", Text(&doc.file)),
                ("title", Text(&doc.title)),
                ("format", Text(doc.format)),
                ("convention", Text(doc.convention)),
            ];
            crate::mat5::file(
                "MATLAB 5.0 MAT-file, written by aris export --state-space",
                &vars,
            )
            .context("the state-space system is too large for a Level 5 MAT-file (4 GiB)")
        }
    }
}

fn npy_matrix(m: &DMatrix<f64>) -> std::io::Result<Vec<u8>> {
    use npyz::WriterBuilder;
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&[m.nrows() as u64, m.ncols() as u64])
        .writer(&mut buf)
        .begin_nd()?;
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            w.push(&m[(i, j)])?;
        }
    }
    w.finish()?;
    Ok(buf)
}

/// `<U` strings, 1-d (`shape = [len]`) or 0-d (`shape = []`, one string).
fn npy_strings(v: &[&str], shape: &[u64]) -> std::io::Result<Vec<u8>> {
    use npyz::WriterBuilder;
    let width = v
        .iter()
        .map(|s| s.chars().count())
        .max()
        .unwrap_or(0)
        .max(1);
    let dtype = npyz::DType::Plain(
        format!("<U{width}")
            .parse::<npyz::TypeStr>()
            .map_err(std::io::Error::other)?,
    );
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::<str>::new()
        .dtype(dtype)
        .shape(shape)
        .writer(&mut buf)
        .begin_nd()?;
    for s in v {
        w.push(*s)?;
    }
    w.finish()?;
    Ok(buf)
}

fn npz(doc: &Doc) -> Result<Vec<u8>> {
    let list = |v: &[String]| -> std::io::Result<Vec<u8>> {
        let refs: Vec<&str> = v.iter().map(String::as_str).collect();
        npy_strings(&refs, &[refs.len() as u64])
    };
    let text = |s: &str| npy_strings(&[s], &[]);
    let entries: Vec<(&str, Vec<u8>)> = vec![
        ("A", npy_matrix(&doc.a)?),
        ("B", npy_matrix(&doc.b)?),
        ("C", npy_matrix(&doc.c)?),
        ("D", npy_matrix(&doc.d)?),
        ("Z", npy_matrix(&doc.z)?),
        ("Zu", npy_matrix(&doc.zu)?),
        ("inputs", list(&doc.inputs)?),
        ("outputs", list(&doc.outputs)?),
        ("output_units", list(&doc.output_units)?),
        ("states", list(&doc.states)?),
        ("state_kinds", list(&doc.state_kinds)?),
        ("coordinates", list(&doc.coordinates)?),
        ("omitted_outputs", list(&doc.omitted_outputs)?),
        ("file", text(&doc.file)?),
        ("title", text(&doc.title)?),
        ("format", text(doc.format)?),
        ("convention", text(doc.convention)?),
    ];
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .large_file(entries.iter().map(|e| e.1.len()).sum::<usize>() >= u32::MAX as usize);
    for (name, bytes) in &entries {
        zip.start_file(format!("{name}.npy"), opts)?;
        zip.write_all(bytes)?;
    }
    Ok(zip.finish()?.into_inner())
}
