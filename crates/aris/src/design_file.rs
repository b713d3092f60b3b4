//! The design file (`aris design MODEL DESIGN.toml`): free parameters with bounds,
//! requirements as constraints, one objective.
//!
//! ```toml
//! objective = "min_isolator_mass"     # or "max_worst_isolation", "min_peak_transmissibility"
//! axis = "fz"                         # systems: the axis of the objective (default fz)
//!
//! [rotor]                             # optional: a rotor for a model file without one
//! blades = 4
//! rpm = 383.0
//!
//! [band]                              # optional: the rpm band (default ±4 % of the rotor's)
//! from_rpm = 368.0
//! to_rpm = 398.0
//! points = 21
//!
//! [optimiser]                         # optional
//! starts = 4                          # multi-start: the file's design, then seeded points
//! seed = 0
//! max_iterations = 400                # per Nelder–Mead run
//! max_outer = 20                      # augmented-Lagrangian updates
//!
//! [[variable]]
//! path = "isolator.a_p"               # see crate::params; systems: "isolator.*.k_d" drives
//! lower = 5.0e-3                      #   the same key of every named isolator alike
//! upper = 9.0e-3
//! scale = "log"                       # or "linear" (default log)
//!
//! [[requirement]]
//! kind = "antiresonance"              # see REQUIREMENT_KINDS
//! target_hz = 25.5333
//! tolerance_hz = 0.01
//! ```
//!
//! | requirement `kind` | keys | constraint |
//! |---|---|---|
//! | `antiresonance` | `target_hz`, `tolerance_hz` (0.01), `isolator` (systems; default every isolator) | \|f_a − target\| ≤ tolerance, f_a the model's undamped zero (Eq. 2 / 5) |
//! | `resonance_below` | `fraction`, `axis` (systems, fz) | isolation-system resonance ≤ fraction · nΩ |
//! | `static_deflection` | `load_n`, `max_mm` | load / k_tot ≤ max (each isolator's k_tot, each carrying `load_n`) |
//! | `stroke` | `max_mm_per_kn` | \|Δz\| per kN at nΩ ≤ max (rig files) |
//! | `pressure` | `max_bar_per_kn` | \|Δp\| per kN at nΩ ≤ max (hydraulic rig files) |
//! | `isolation` | `min`, `axis` (systems, fz) | η at nΩ ≥ min at every rpm of the band |
//!
//! Raw structs with `deny_unknown_fields` and spans, as the study file: every error names its
//! key, carries the byte span of the value at fault, and lists the valid choices.

use serde::Deserialize;
use toml::Spanned;

use crate::error::{Error, Result};
use crate::study_file::RawStudyRotor;

/// `[[variable]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawVariable {
    pub path: Spanned<String>,
    pub lower: Spanned<f64>,
    pub upper: Spanned<f64>,
    pub scale: Option<Spanned<String>>,
}

/// `[[requirement]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawRequirement {
    pub kind: Spanned<String>,
    pub target_hz: Option<Spanned<f64>>,
    pub tolerance_hz: Option<Spanned<f64>>,
    pub isolator: Option<Spanned<String>>,
    pub fraction: Option<Spanned<f64>>,
    pub axis: Option<Spanned<String>>,
    pub load_n: Option<Spanned<f64>>,
    pub max_mm: Option<Spanned<f64>>,
    pub max_mm_per_kn: Option<Spanned<f64>>,
    pub max_bar_per_kn: Option<Spanned<f64>>,
    pub min: Option<Spanned<f64>>,
}

/// `[band]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawBand {
    pub from_rpm: Spanned<f64>,
    pub to_rpm: Spanned<f64>,
    pub points: Option<Spanned<i64>>,
}

/// `[optimiser]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawOptimiser {
    pub starts: Option<Spanned<i64>>,
    pub seed: Option<Spanned<i64>>,
    pub max_iterations: Option<Spanned<i64>>,
    pub max_outer: Option<Spanned<i64>>,
}

/// The design file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct DesignFile {
    pub objective: Spanned<String>,
    pub axis: Option<Spanned<String>>,
    pub rotor: Option<Spanned<RawStudyRotor>>,
    pub band: Option<Spanned<RawBand>>,
    pub optimiser: Option<Spanned<RawOptimiser>>,
    pub variable: Option<Vec<Spanned<RawVariable>>>,
    pub requirement: Option<Vec<Spanned<RawRequirement>>>,
}

/// The objectives.
pub const OBJECTIVES: &[&str] = &[
    "min_isolator_mass",
    "max_worst_isolation",
    "min_peak_transmissibility",
];

/// The requirement kinds.
pub const REQUIREMENT_KINDS: &[&str] = &[
    "antiresonance",
    "resonance_below",
    "static_deflection",
    "stroke",
    "pressure",
    "isolation",
];

/// An error at a value of the design file: `` `key`: message `` with the value's span.
pub(crate) fn at<T>(v: &Spanned<T>, key: &str, message: impl std::fmt::Display) -> Error {
    Error::Parse {
        message: format!("`{key}`: {message}"),
        span: Some(v.span()),
    }
}

impl DesignFile {
    /// Parses a design file's text (unknown keys, wrong types and missing keys are errors
    /// with the key and its span).
    pub fn from_toml(source: &str) -> Result<Self> {
        toml::from_str(source).map_err(|e| Error::Parse {
            message: e.message().to_string(),
            span: e.span(),
        })
    }

    /// The design file's rotor (blade count, rpm), for a model file without `[rotor]`.
    pub fn rotor(&self) -> Option<(u32, f64)> {
        self.rotor.as_ref().map(|r| {
            let r = r.get_ref();
            (
                u32::try_from(*r.blades.get_ref()).unwrap_or(0),
                *r.rpm.get_ref(),
            )
        })
    }
}
