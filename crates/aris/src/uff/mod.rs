//! Universal File Format (UFF) interchange: the vibration-test world's files of measured
//! functions (dataset 58, ASCII and binary 58b), modal data at nodes (55), nodes (15, 2411)
//! and headers (151, 164).
//!
//! No I/O: [`read()`] takes the file's bytes, [`write()`] returns them. Datasets this module does
//! not know are skipped with a [`Note`]; a malformed dataset it knows is an
//! [`Error::UffRead`](crate::Error::UffRead) naming the dataset number, the line and the field.
//!
//! ## Format
//!
//! A file is a sequence of datasets, each between two `    -1` lines; the line after the
//! first holds the dataset number in columns 1–6 (`    58`, or `    58b` plus the byte order,
//! floating-point format and byte count for the binary variant). Records are fixed-column
//! Fortran text (`I10`, `E13.5`, `E20.12`, `D25.16`, `80A1`). The layouts follow the
//! University of Cincinnati SDRL dataset descriptions (the text Python's pyuff quotes).
//!
//! Reading is lenient where real files differ (whitespace-separated numbers, touching fixed
//! fields, `D` exponents, CR/LF, a line break after 58b binary data) and strict where a value
//! would be wrong (non-numeric or non-finite fields, too few or too many values, a missing end
//! marker, binary data shorter than record 7 declares).
//!
//! ## Precision of the text fields (what a write → read round trip keeps)
//!
//! | field | columns | relative error |
//! |---|---|---|
//! | `E20.12` (58 double-precision ordinates, even abscissa) | 20 | ≤ 5·10⁻¹³ (13–14 digits) |
//! | `E13.5` (58 single precision, uneven abscissa, record 7's start and step; 55; 15) | 13 | ≤ 5·10⁻⁶ (6–7 digits) |
//! | `D25.16` (2411 coordinates, 164 factors) | 25 | exact (18 digits) |
//! | 58b binary | — | exact (`f64`, or `f32` for single precision) |
//!
//! Every field is written with at least one blank before it, so whitespace-splitting readers
//! work too. The spec's `E13.5` for the abscissa of an uneven 58 set limits its frequencies to
//! 6–7 digits in ASCII; the binary variant keeps them exact.

mod d55;
mod d58;
mod header;
mod nodes;
mod text;

pub use d55::{Analysis55, NodeValues, Uff55};
pub use d58::{function_type, Abscissa, Axis, Dof, Encoding, Ordinate, Uff58};
pub use header::{Uff151, Uff164};
pub use nodes::Node;

use crate::error::Result;
use text::{is_marker, Ctx, Lines};

/// Single (`f32`, `E13.5`) or double (`f64`, `E20.12`) precision of a dataset's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// Single precision: 58 ordinate data types 2 (real) and 5 (complex).
    Single,
    /// Double precision: 58 ordinate data types 4 (real) and 6 (complex).
    Double,
}

/// One dataset of a UFF file.
// A file holds tens of datasets, each with vectors of values: the size of the inline
// variants does not matter, and unboxed variants keep construction and matching plain.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Dataset {
    /// Dataset 151: the header (model name, description, program, dates).
    Header(Uff151),
    /// Dataset 164: the unit system.
    Units(Uff164),
    /// Dataset 15: nodes, single precision coordinates (`4I10,1P3E13.5`).
    Nodes15(Vec<Node>),
    /// Dataset 2411: nodes, double precision coordinates (`4I10` / `1P3D25.16`).
    Nodes2411(Vec<Node>),
    /// Dataset 55: data at nodes (mode shapes).
    Modal(Uff55),
    /// Dataset 58 or 58b: a function at nodal DOF (FRF, spectrum, time history, ...).
    Function(Uff58),
}

impl Dataset {
    /// The dataset number (151, 164, 15, 2411, 55, 58).
    pub fn number(&self) -> u32 {
        match self {
            Dataset::Header(_) => 151,
            Dataset::Units(_) => 164,
            Dataset::Nodes15(_) => 15,
            Dataset::Nodes2411(_) => 2411,
            Dataset::Modal(_) => 55,
            Dataset::Function(_) => 58,
        }
    }
}

/// A dataset as read, with the line its `-1` start marker is on (1-based).
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Line of the dataset's start marker.
    pub line: usize,
    /// The dataset.
    pub dataset: Dataset,
}

/// Something the reader passed over or adjusted without failing.
#[derive(Debug, Clone, PartialEq)]
pub struct Note {
    /// Line of the dataset's start marker.
    pub line: usize,
    /// The dataset number, if it was read.
    pub dataset: Option<u32>,
    /// What happened.
    pub message: String,
}

/// The datasets of a file, in order, and the notes about what was skipped.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct UffFile {
    /// The known datasets.
    pub entries: Vec<Entry>,
    /// Unknown datasets skipped, header fields corrected.
    pub notes: Vec<Note>,
}

impl UffFile {
    /// The 58 datasets (functions), in file order.
    pub fn functions(&self) -> impl Iterator<Item = &Uff58> {
        self.entries.iter().filter_map(|e| match &e.dataset {
            Dataset::Function(f) => Some(f),
            _ => None,
        })
    }

    /// The 55 datasets (data at nodes), in file order.
    pub fn modal(&self) -> impl Iterator<Item = &Uff55> {
        self.entries.iter().filter_map(|e| match &e.dataset {
            Dataset::Modal(m) => Some(m),
            _ => None,
        })
    }

    /// Every node of the 15 and 2411 datasets, in file order.
    pub fn nodes(&self) -> impl Iterator<Item = &Node> {
        self.entries.iter().flat_map(|e| match &e.dataset {
            Dataset::Nodes15(n) | Dataset::Nodes2411(n) => n.as_slice(),
            _ => &[],
        })
    }
}

/// Reads a UFF file from its bytes.
///
/// Input: the whole file (ASCII, with binary 58b data where declared). Output: the known
/// datasets in order with their line numbers, and a note per skipped dataset. Errors:
/// [`Error::UffRead`](crate::Error::UffRead) with the dataset, the 1-based line and the field.
pub fn read(bytes: &[u8]) -> Result<UffFile> {
    let mut lines = Lines::new(bytes);
    let mut file = UffFile::default();
    loop {
        // Blank lines between datasets are allowed.
        let (start, l) = loop {
            match lines.next_line() {
                None => return Ok(file),
                Some((_, l)) if l.trim_ascii().is_empty() => continue,
                Some(x) => break x,
            }
        };
        let none = Ctx { dataset: None };
        if !is_marker(l) {
            return Err(none.err(start, "dataset start", "the start marker `    -1`", l));
        }
        let Some((idl, id)) = lines.next_line() else {
            return Err(none.truncated(start + 1, "the dataset number record"));
        };
        let (number, binary, rest) = dataset_id(id).ok_or_else(|| {
            none.err(
                idl,
                "dataset number (columns 1-6)",
                "an integer dataset number",
                id,
            )
        })?;
        let ctx = Ctx {
            dataset: Some(number),
        };
        let dataset = match (number, binary) {
            (58, true) => Some(Dataset::Function(d58::read_binary(
                &mut lines,
                ctx,
                rest,
                start,
                &mut file.notes,
            )?)),
            (58 | 55 | 15 | 2411 | 151 | 164, false) => {
                let body = block(&mut lines, ctx, start)?;
                Some(match number {
                    58 => Dataset::Function(d58::read_ascii(&body, ctx, idl)?),
                    55 => Dataset::Modal(d55::read(&body, ctx, idl)?),
                    15 => Dataset::Nodes15(nodes::read15(&body, ctx, idl)?),
                    2411 => Dataset::Nodes2411(nodes::read2411(&body, ctx, idl)?),
                    151 => Dataset::Header(header::read151(&body, ctx, idl)?),
                    _ => Dataset::Units(header::read164(&body, ctx, idl)?),
                })
            }
            _ => {
                let body = block(&mut lines, ctx, start)?;
                file.notes.push(Note {
                    line: start,
                    dataset: Some(number),
                    message: format!(
                        "dataset {number}{} ({} lines) is not read by aris: skipped",
                        if binary { "b" } else { "" },
                        body.len() + 2
                    ),
                });
                None
            }
        };
        if let Some(dataset) = dataset {
            file.entries.push(Entry {
                line: start,
                dataset,
            });
        }
    }
}

/// The dataset number, whether it is binary (`58b`), and the rest of the identifier record.
fn dataset_id(id: &[u8]) -> Option<(u32, bool, &[u8])> {
    let lead = id.iter().position(|b| !b.is_ascii_whitespace())?;
    let digits = id[lead..].iter().take_while(|b| b.is_ascii_digit()).count();
    if digits == 0 || digits > 9 {
        return None;
    }
    let number: u32 = std::str::from_utf8(&id[lead..lead + digits])
        .ok()?
        .parse()
        .ok()?;
    let after = &id[lead + digits..];
    let binary = matches!(after.first(), Some(b'b' | b'B'));
    let rest = if binary { &after[1..] } else { after };
    Some((number, binary, rest))
}

/// The lines of an ASCII dataset up to its end marker (which is consumed), with numbers.
fn block<'a>(lines: &mut Lines<'a>, ctx: Ctx, start: usize) -> Result<Vec<(usize, &'a [u8])>> {
    let mut body = Vec::new();
    loop {
        match lines.next_line() {
            None => {
                return Err(ctx.err(
                    lines.line(),
                    "end of dataset",
                    format!("the end marker `    -1` of the dataset that starts on line {start}"),
                    b"the end of the file",
                ))
            }
            Some((_, l)) if is_marker(l) => return Ok(body),
            Some(x) => body.push(x),
        }
    }
}

/// Writes datasets as a UFF file.
///
/// Input: the datasets in the order wanted (a 151 header and 164 units first, by custom).
/// Output: the file's bytes (ASCII, with binary data for 58 sets whose encoding is binary).
/// Errors: [`Error::UffWrite`](crate::Error::UffWrite) for a value the format cannot hold (a label longer than its
/// field or not ASCII, a node number wider than its field, a non-finite number, an abscissa
/// whose length differs from the ordinate's); nothing is returned then.
pub fn write(datasets: &[Dataset]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    for d in datasets {
        match d {
            Dataset::Header(h) => out.extend_from_slice(header::write151(h)?.as_bytes()),
            Dataset::Units(u) => out.extend_from_slice(header::write164(u)?.as_bytes()),
            Dataset::Nodes15(n) => out.extend_from_slice(nodes::write15(n)?.as_bytes()),
            Dataset::Nodes2411(n) => out.extend_from_slice(nodes::write2411(n)?.as_bytes()),
            Dataset::Modal(m) => out.extend_from_slice(d55::write(m)?.as_bytes()),
            Dataset::Function(f) => d58::write(f, &mut out)?,
        }
    }
    Ok(out)
}
