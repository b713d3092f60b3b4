//! What `aris report` computes, as a value: the parameter table with its given, assumed,
//! derived and default rows, the tuning table, the modes, the figure data (curves, axes,
//! units, markers for resonances, harmonics and tuning), the isolation per rotor harmonic and,
//! for a nodal system, its transmissibility matrix and quasi-hinge study.
//!
//! [`Report::build`] computes everything from a validated [`Model`] (and, for the parameter
//! table's "assumed" tags, the model file's text); it does no I/O. Front-ends render the value:
//! the `aris-render` crate turns it into an HTML page with PNG figures and CSV data, Python
//! returns it, the CLI writes the files. Every number a front-end shows comes from here.
//!
//! The analyses are those of D. Braun (1980): the transmissibility `T = M_F z̈_F / F_R` of
//! the rig (Figs. 10, 11), the isolation case (Figs. 12, 13), the isolator as a notch filter
//! of the rotor's harmonics (Fig. 3), and the nodal system of section 2 (Fig. 1).

mod figure;
mod generic;
mod rig;
mod system;

pub use figure::{
    ArrangementFigure, ArrangementIsolator, ArrangementLink, CurveFigure, Figure, FrfFigure,
    FrfSeries, Marker, MarkerKind, Plot, SpectrumFigure, TimeChannelData, TimeFigure,
};
pub use generic::{GenericReport, PathRow};
pub use rig::{
    HarmonicRow, IsolationAt, ParamRow, ParamSource, ParamValue, RigReport, RotorInfo,
    SteadyChannel,
};
pub use system::{
    HingeCurve, HingeStudy, MatrixCurve, PointsTable, SystemHarmonic, SystemIsolatorRow,
    SystemLink, SystemReport, AXIS_LABEL,
};

use serde::Serialize;

use crate::config::{Kind, Model};
use crate::isolator::Isolator;
use crate::modes::Modes;
use crate::tuning::IsolatorTuning;
use crate::Result;

/// What [`Report::build`] needs besides the model.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReportOptions {
    /// How the report names the model file (shown on the page and in the summary); the page's
    /// title when the model has none.
    pub file: String,
    /// The model file's text, for the parameter table's "assumed" tags (a line whose comment
    /// says `ASSUMED`) and the values as written; `None`: every row shows the model's value as
    /// "given".
    pub source: Option<String>,
}

/// Everything `aris report` shows for one model file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// The model file as [`ReportOptions::file`] names it.
    pub file: String,
    /// The model's own title, if it has one.
    pub title: Option<String>,
    /// The page's heading: the model's title, else the file.
    pub heading: String,
    /// The damped modes.
    pub modes: ModesTable,
    /// The figures, in page order, each with its data.
    pub figures: Vec<Figure>,
    /// What is particular to the kind of model.
    pub kind: ReportKind,
}

/// The part of a report that depends on the kind of model.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ReportKind {
    /// The paper's uniaxial rig with one isolator (section 6).
    Rig(RigReport),
    /// A generic lumped model (elements on named coordinates).
    Generic(GenericReport),
    /// A multi-axis nodal isolation system (section 2, Fig. 1).
    System(SystemReport),
}

impl Report {
    /// Computes the report of `model`.
    ///
    /// Errors: the analyses' own (a singular system, modes that cannot be trusted, ...); a rig
    /// without an antiresonance on the transmissibility path and a system whose fuselage is
    /// clamped are [`crate::Error::InvalidModel`] (the report's figures are defined relative
    /// to those).
    pub fn build(model: &Model, options: &ReportOptions) -> Result<Report> {
        let heading = model.title.clone().unwrap_or_else(|| options.file.clone());
        let (modes, figures, kind) = match &model.kind {
            Kind::Rig(rm) => rig::build(model, rm, options, &heading)?,
            Kind::Generic => generic::build(model, &heading)?,
            Kind::System(sys) => system::build(model, sys, &heading)?,
        };
        Ok(Report {
            file: options.file.clone(),
            title: model.title.clone(),
            heading,
            modes,
            figures,
            kind,
        })
    }

    /// The figure named `name` (e.g. `"transmissibility"`).
    pub fn figure(&self, name: &str) -> Option<&Figure> {
        self.figures.iter().find(|f| f.name == name)
    }
}

/// The modes table: natural and damped frequency, damping ratio and shape magnitudes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModesTable {
    /// Coordinate names, the order of every shape.
    pub coordinates: Vec<String>,
    /// The vibration modes by increasing frequency.
    pub modes: Vec<ModeRow>,
    /// Number of rigid-body modes (at 0 Hz).
    pub rigid_body: usize,
}

/// One mode of [`ModesTable`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeRow {
    /// |λ|/2π, Hz.
    pub frequency_hz: f64,
    /// |Im λ|/2π, Hz.
    pub damped_frequency_hz: f64,
    /// −Re λ/|λ|.
    pub damping_ratio: f64,
    /// |shape| per coordinate, largest = 1.
    pub shape_magnitude: Vec<f64>,
}

impl ModesTable {
    fn of(m: &Modes) -> Self {
        ModesTable {
            coordinates: m.coordinates.clone(),
            modes: m
                .modes
                .iter()
                .map(|md| ModeRow {
                    frequency_hz: md.frequency_hz,
                    damped_frequency_hz: md.damped_frequency_hz,
                    damping_ratio: md.damping_ratio,
                    shape_magnitude: md.shape.iter().map(|v| v.norm()).collect(),
                })
                .collect(),
            rigid_body: m.rigid_body.len(),
        }
    }
}

/// One isolator's tuning: the model's antiresonances beside the paper's closed forms (the
/// numbers of `aris tune --json`, same names).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuningRow {
    /// The isolator's name.
    pub name: String,
    /// `"mechanical"` or `"hydraulic"`.
    pub isolator_type: String,
    /// Pendulum mass M_D, kg.
    pub m_d_kg: f64,
    /// Lever ratio R_D/e or area ratio A_p/A_s.
    pub ratio: f64,
    /// Total isolator stiffness (Eq. 2 or 5), N/m.
    pub k_tot_n_per_m: f64,
    /// Lowest transmission zero of the full model, |s|/2π, Hz.
    pub model_hz: Option<f64>,
    /// The same with all damping removed, Hz.
    pub model_undamped_hz: Option<f64>,
    /// Damping ratio of the full model's lowest zero.
    pub zero_damping_ratio: Option<f64>,
    /// Which equation is "exact", e.g. "Eq. (2)".
    pub exact_equation: String,
    /// The exact equation's roots, Hz.
    pub exact_hz: Vec<f64>,
    /// Which equation is "simplified".
    pub simplified_equation: String,
    /// The simplified equation's value, Hz.
    pub simplified_hz: f64,
    /// A named variant of the simplified equation, `(label, Hz)`.
    pub variant: Option<(String, f64)>,
    /// Whether the isolator has spring–mass stages (then it has several antiresonances).
    pub has_stages: bool,
    /// Every antiresonance of the full model, sorted, Hz.
    pub model_all_hz: Vec<f64>,
    /// Every antiresonance of the undamped model, sorted, Hz.
    pub model_undamped_all_hz: Vec<f64>,
    /// The one-stage closed form's antiresonances, Hz.
    pub stage_closed_form_hz: Option<Vec<f64>>,
}

impl TuningRow {
    /// The row of one isolator's tuning.
    pub fn of(t: &IsolatorTuning) -> Self {
        TuningRow {
            name: t.name.clone(),
            isolator_type: t.isolator.type_name().to_string(),
            m_d_kg: t.isolator.pendulum_mass(),
            ratio: match &t.isolator {
                Isolator::Mechanical(m) => m.lever_ratio(),
                Isolator::Hydraulic(h) => h.area_ratio(),
            },
            k_tot_n_per_m: t.isolator.k_tot(),
            model_hz: t.model_hz(),
            model_undamped_hz: t.model_undamped_hz(),
            zero_damping_ratio: t.model.lowest().map(|z| z.damping_ratio),
            exact_equation: t.closed_form.exact_equation.to_string(),
            exact_hz: t.closed_form.exact_hz.clone(),
            simplified_equation: t.closed_form.simplified_equation.to_string(),
            simplified_hz: t.closed_form.simplified_hz,
            variant: t.closed_form.variant.map(|(l, hz)| (l.to_string(), hz)),
            has_stages: !crate::stage::stages_of(&t.isolator).is_empty(),
            model_all_hz: t.model_all_hz(),
            model_undamped_all_hz: t.model_undamped_all_hz(),
            stage_closed_form_hz: t.stage_closed_form_hz.clone(),
        }
    }
}

/// Resonances shown as markers: modes with damping ratio below 0.5 (an overdamped mode has no
/// peak to mark).
fn marked_resonances(m: &Modes) -> Vec<f64> {
    m.modes
        .iter()
        .filter(|m| m.damping_ratio < 0.5)
        .map(|m| m.frequency_hz)
        .collect()
}

#[cfg(test)]
mod tests;
