//! The library's one error type.
//!
//! Every variant carries the data a user needs to fix the problem: which element, key or
//! frequency, which value, and what was expected. Errors that come from a model file carry the
//! byte span of the offending value so that a front end can print the line (see
//! [`Error::span`]); the library itself never prints.

use std::ops::Range;

/// Everything that can go wrong in aris.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The model file is not valid TOML or does not match the schema (unknown key, wrong
    /// type, missing key). The message is the TOML parser's, which names the key.
    #[error("{message}")]
    Parse {
        /// The parser's message.
        message: String,
        /// Byte range of the offending text in the source.
        span: Option<Range<usize>>,
    },

    /// A parameter has a value outside its physical range.
    #[error("`{key}` = {}: {expected}", show(*value))]
    InvalidParameter {
        /// The TOML key (dotted path) or element name.
        key: String,
        /// The value given.
        value: f64,
        /// What was expected, e.g. "a mass must be finite and >= 0 kg".
        expected: String,
        /// Byte range of the value in the source, where it came from a file.
        span: Option<Range<usize>>,
    },

    /// A required parameter is missing.
    #[error("missing `{key}`: {expected}")]
    MissingParameter {
        /// The key that is missing.
        key: String,
        /// What it is and what to give.
        expected: String,
        /// Byte range of the table that lacks it.
        span: Option<Range<usize>>,
    },

    /// The file is structurally inconsistent (two model kinds, an unknown coordinate, ...).
    #[error("{message}")]
    InvalidModel {
        /// What is wrong and how to fix it.
        message: String,
        /// Byte range of the offending part of the source.
        span: Option<Range<usize>>,
    },

    /// A lever or area ratio at or below 1: the pendulum mass would have to be negative or
    /// infinite (Eqs. 2, 3, 5, 6 contain Q·(Q−1)).
    #[error("`{key}` gives a ratio of {ratio}: an antiresonance isolator needs a lever or area ratio above 1 (Q·(Q−1) > 0)")]
    CannotTune {
        /// The key (or keys) that set the ratio.
        key: String,
        /// The ratio.
        ratio: f64,
        /// Byte range of the value in the source.
        span: Option<Range<usize>>,
    },

    /// The tuning equation has no physical solution for this target or design.
    #[error("no physical tuning: {reason}")]
    NoTuning {
        /// Why, with the numbers.
        reason: String,
    },

    /// The dynamic stiffness is singular at a frequency (an undamped resonance hit exactly,
    /// or a rigid-body mode at 0 Hz).
    #[error("the system is singular at {frequency_hz} Hz (an undamped resonance or a rigid-body mode at 0 Hz); choose frequencies that avoid it")]
    SingularSystem {
        /// The frequency, Hz.
        frequency_hz: f64,
    },

    /// A direction in the model has neither mass, damping nor stiffness: it is a mechanism.
    #[error("the model is a mechanism: {coordinates} can move with no mass, damping or stiffness acting on it")]
    Unrestrained {
        /// The coordinates involved.
        coordinates: String,
    },

    /// The model has no inertia, so it has no dynamics.
    #[error("the model has no mass or inertia: modes, zeros and time response need at least one")]
    NoInertia,

    /// An output needs a derivative of the input (for example the acceleration of a massless
    /// coordinate that a force acts on directly): it has no state-space form.
    #[error("output `{output}` depends on a derivative of input `{input}` (it acts on a massless coordinate); it has no state-space form")]
    ImproperOutput {
        /// The output's name.
        output: String,
        /// The input's name.
        input: String,
    },

    /// A time history was asked for only some outputs, and this one was not among them.
    #[error("output `{output}` was not among the outputs this time history computed")]
    NotRequested {
        /// The output's name.
        output: String,
    },

    /// The input never reaches the output: the transfer function is identically constant.
    #[error("input `{input}` does not reach output `{output}`: the path has no dynamics and no transmission zeros")]
    NoTransmission {
        /// The input's name.
        input: String,
        /// The output's name.
        output: String,
    },

    /// An eigenvalue computation failed to converge.
    #[error("the eigenvalue solver did not converge ({what})")]
    Eigen {
        /// Which computation.
        what: String,
    },

    /// A result failed a check that guards its accuracy (an overflow, a state-space form that
    /// disagrees with the direct solve, an unstable mode of a passive model): it is not
    /// returned as a number.
    #[error("{what} cannot be trusted: {condition}")]
    Untrusted {
        /// The result, e.g. "the damped modes".
        what: String,
        /// The check that failed, with its numbers.
        condition: String,
    },

    /// A name (input, output, channel, coordinate) was not found.
    #[error("unknown {what} `{name}`; available: {available}")]
    UnknownName {
        /// What kind of name ("channel", "input", ...).
        what: String,
        /// The name given.
        name: String,
        /// The names that exist, comma-separated.
        available: String,
    },

    /// An analysis argument is out of range (frequency range, point count, ...).
    #[error("{what}: {expected}")]
    InvalidArgument {
        /// The argument.
        what: String,
        /// What was expected.
        expected: String,
    },

    /// The grounding check failed: a rigid-body motion of the free-free assembly strains
    /// elements or violates constraints. A correct assembly is strain-free under rigid
    /// motion, so this is a bug of the model assembly, not of the input.
    #[error("grounding check failed: the rigid-body {motion} of the free-free system strains {elements} (relative strain {strain:.2e} above {tolerance:.0e}); a rigid motion must strain nothing, so the model assembly is wrong")]
    GroundingCheckFailed {
        /// The rigid-body motion, e.g. "rotation about y (through the gearbox c.g.)".
        motion: String,
        /// The elements (and constraints) that strain, comma-separated.
        elements: String,
        /// The largest relative strain or residual.
        strain: f64,
        /// The tolerance it exceeded.
        tolerance: f64,
    },

    /// A Universal File Format (UFF) file cannot be read: a truncated dataset, a record of the
    /// wrong length, a field that is not a number, a missing `-1` end marker, a non-finite
    /// value. Names the dataset (its number, when the identifier record was read), the file's
    /// line (1-based) and the field.
    #[error("UFF{}, line {line}: {field}: expected {expected}, found {found}", uff_dataset(*dataset))]
    UffRead {
        /// The dataset number (58, 55, ...), if its identifier record was read.
        dataset: Option<u32>,
        /// The line of the file (1-based) where the problem is.
        line: usize,
        /// The record and field, e.g. "record 7 field 2 (number of values)".
        field: String,
        /// What the format requires there.
        expected: String,
        /// What the file has (truncated to 40 characters).
        found: String,
    },

    /// Fuselage modes named by `[fuselage] modes_from` cannot be used: the UFF file cannot be
    /// read, has no normal-mode dataset 55, lacks a node or a direction the model needs, or
    /// holds complex modes. Names the model file's key (and its span), the UFF file, and the
    /// dataset and line of the UFF file where the problem is.
    #[error("`{key}`: {file}{}: {message}", uff_at(*dataset, *line))]
    ModesFrom {
        /// The model file's key, e.g. `fuselage.nodes.front_left`.
        key: String,
        /// The UFF file as the model names it.
        file: String,
        /// The dataset number (55), where one is at fault.
        dataset: Option<u32>,
        /// The line of the UFF file (1-based), where known.
        line: Option<usize>,
        /// What is wrong and what is needed.
        message: String,
        /// Byte range of the key's value in the model source.
        span: Option<Range<usize>>,
    },

    /// A model matrix (`[matrices]` of a generic file) cannot be used: its value or file cannot
    /// be read, has the wrong shape or size, a non-finite entry, or is not symmetric or not
    /// positive semi-definite (the entry or eigenvalue named by coordinate). Names the model
    /// file's key (and its span), the matrix file, and the file's line where known.
    #[error("`{key}`{}: {message}", matrix_at(file.as_deref(), *line))]
    MatrixInput {
        /// The model file's key, e.g. `matrices.k`.
        key: String,
        /// The matrix file as the model names it, if the matrix comes from one.
        file: Option<String>,
        /// The line of the matrix file (1-based), where known.
        line: Option<usize>,
        /// What is wrong and what is needed.
        message: String,
        /// Byte range of the key's value in the model source.
        span: Option<Range<usize>>,
    },

    /// A dataset cannot be written to a UFF file as given (a label longer than its field or
    /// not ASCII, a node number or direction outside its field, a non-finite value, an
    /// abscissa that does not match the ordinate).
    #[error("cannot write UFF dataset {dataset}: {field}: {expected}")]
    UffWrite {
        /// The dataset number.
        dataset: u32,
        /// The field.
        field: String,
        /// What the format allows.
        expected: String,
    },
}

impl Error {
    /// Byte range in the model source that this error points at, if it came from a file.
    pub fn span(&self) -> Option<Range<usize>> {
        match self {
            Error::Parse { span, .. }
            | Error::InvalidParameter { span, .. }
            | Error::MissingParameter { span, .. }
            | Error::InvalidModel { span, .. }
            | Error::CannotTune { span, .. }
            | Error::ModesFrom { span, .. }
            | Error::MatrixInput { span, .. } => span.clone(),
            _ => None,
        }
    }
}

/// The dataset part of an [`Error::UffRead`] message: " dataset 58", or nothing when the
/// number was not read.
fn uff_dataset(d: Option<u32>) -> String {
    d.map(|d| format!(" dataset {d}")).unwrap_or_default()
}

/// Where in a UFF file: " dataset 55, line 12", " line 3", or nothing.
fn uff_at(dataset: Option<u32>, line: Option<usize>) -> String {
    match (dataset, line) {
        (Some(d), Some(l)) => format!(" dataset {d} (line {l})"),
        (Some(d), None) => format!(" dataset {d}"),
        (None, Some(l)) => format!(" line {l}"),
        (None, None) => String::new(),
    }
}

/// Where a matrix came from: " (K.mtx, line 3)", " (K.npy)", or nothing for an inline one.
fn matrix_at(file: Option<&str>, line: Option<usize>) -> String {
    match (file, line) {
        (Some(f), Some(l)) => format!(" ({f}, line {l})"),
        (Some(f), None) => format!(" ({f})"),
        _ => String::new(),
    }
}

/// A value as a user would write it: plain for ordinary magnitudes, scientific otherwise
/// (`1e300`, not three hundred digits).
fn show(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// 1-based line and column of byte offset `offset` in `source`.
pub fn line_col(source: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(source.len());
    let before = &source[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}
