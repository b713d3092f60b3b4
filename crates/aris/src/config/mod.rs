//! The model file: raw TOML structs, then a validated [`Model`].
//!
//! Parsing is two steps, as in ripgrep's arguments: [`RawFile`] mirrors the TOML exactly
//! (`deny_unknown_fields`, every value wrapped in [`toml::Spanned`] so its position is known),
//! and [`Model::from_toml`] checks every value and builds the validated model, so that each
//! error names its key and points at its line. SI units throughout; a stiffness may be the
//! string `"inf"` (rigid) where the key allows it.
//!
//! Three kinds of file, one entry ([`Model::from_toml`], which tells them apart by their
//! tables), each kind validated in its own module:
//!
//! * a **rig file** (`rig.rs`): `[rig]` and one `[isolator]` (`type = "mechanical" |
//!   "hydraulic"`), the paper's uniaxial test rig. `[[isolator]]` (an array) is accepted by the
//!   parser so that rig and system files read their isolators alike.
//! * a **system file** (`system.rs`): `[gearbox]`, `[fuselage]`, `[[isolator]]`s with points
//!   and axes: a multi-axis nodal isolation system.
//! * a **generic file** (`generic.rs`): `[model] coordinates = [...]`, `[[element]]`,
//!   `[[input]]`, `[[output]]`, `[matrices]`: any lumped model.
//!
//! Shared by the kinds: `common.rs` (numbers, [`OneOrMany`], [`PhysicalRange`], the checked
//! read of a key), `isolator_table.rs` (the `[isolator]` table of rig and system files) and
//! `rotor.rs` (`[rotor]`, any kind). The dependency is one-way: this module uses the kinds,
//! the kinds use the shared modules, `common` uses none of them and no kind uses another.

mod common;
mod generic;
mod isolator_table;
mod rig;
mod rotor;
mod system;

use serde::Deserialize;
use toml::Spanned;

use crate::error::{Error, Result};
use crate::isolator::Isolator;
use crate::system::LinearModel;

pub use common::{Number, OneOrMany, PhysicalRange, Resolver};
pub use generic::{RawElement, RawInput, RawModel, RawOutput, MAX_COEFFICIENT, MIN_COEFFICIENT};
pub use isolator_table::{damping_from_ratio, RawIsolator, RawStage};
pub use rig::{RawRig, RigModel};
pub use rotor::{RawRotor, Rotor};
pub use system::{RawFuselage, RawGearbox, RawMode, RawPoint};

/// The whole file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFile {
    /// Free text shown in reports.
    pub title: Option<String>,
    /// The rig.
    pub rig: Option<Spanned<RawRig>>,
    /// The isolator(s).
    pub isolator: Option<Spanned<OneOrMany<RawIsolator>>>,
    /// A generic model.
    pub model: Option<Spanned<RawModel>>,
    /// Generic elements.
    pub element: Option<Vec<Spanned<RawElement>>>,
    /// Generic inputs.
    pub input: Option<Vec<Spanned<RawInput>>>,
    /// Generic outputs.
    pub output: Option<Vec<Spanned<RawOutput>>>,
    /// Matrices of a generic model (`[matrices]` or `[[matrices]]`).
    pub matrices: Option<Spanned<OneOrMany<crate::matrices::RawMatrices>>>,
    /// Rotor excitation.
    pub rotor: Option<Spanned<RawRotor>>,
    /// The gearbox of a system file.
    pub gearbox: Option<Spanned<RawGearbox>>,
    /// The fuselage of a system file.
    pub fuselage: Option<Spanned<RawFuselage>>,
}

/// What a file describes.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    /// The paper's rig with an isolator.
    Rig(RigModel),
    /// Any lumped model.
    Generic,
    /// A multi-axis nodal isolation system (gearbox, fuselage, isolators).
    System(crate::nodal::NodalSystem),
}

/// A validated model: what the file describes, and its assembled linear model.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// `title` from the file.
    pub title: Option<String>,
    /// Rig or generic.
    pub kind: Kind,
    /// The linear model every analysis runs on.
    pub linear: LinearModel,
    /// The rotor excitation, if the file gives one.
    pub rotor: Option<Rotor>,
}

impl Model {
    /// Parses and validates a model file's text. A file that reads another file
    /// (`[fuselage] modes_from`) needs [`Model::from_toml_with`].
    pub fn from_toml(source: &str) -> Result<Self> {
        Self::from_toml_with_opt(source, None)
    }

    /// Parses and validates a model file's text; `resolve` returns the bytes of a file the
    /// model names (`[fuselage] modes_from`), given the name as written, or a message why not.
    pub fn from_toml_with(source: &str, resolve: &Resolver<'_>) -> Result<Self> {
        Self::from_toml_with_opt(source, Some(resolve))
    }

    fn from_toml_with_opt(source: &str, resolve: Option<&Resolver<'_>>) -> Result<Self> {
        let raw: RawFile = toml::from_str(source).map_err(|e| Error::Parse {
            message: e.message().to_string(),
            span: e.span(),
        })?;
        Self::from_raw_with_opt(raw, resolve)
    }

    /// Validates an already parsed file.
    pub fn from_raw(raw: RawFile) -> Result<Self> {
        Self::from_raw_with_opt(raw, None)
    }

    /// Validates an already parsed file, reading the files it names through `resolve`.
    pub fn from_raw_with(raw: RawFile, resolve: &Resolver<'_>) -> Result<Self> {
        Self::from_raw_with_opt(raw, Some(resolve))
    }

    fn from_raw_with_opt(raw: RawFile, resolve: Option<&Resolver<'_>>) -> Result<Self> {
        let generic = raw.model.is_some()
            || raw.matrices.is_some()
            || raw.element.is_some()
            || raw.input.is_some()
            || raw.output.is_some();
        let system = raw.gearbox.is_some() || raw.fuselage.is_some();
        let rigfile = !system && (raw.rig.is_some() || raw.isolator.is_some());
        if system && raw.rig.is_some() {
            return Err(Error::InvalidModel {
                message: "a system file (`[gearbox]`, `[fuselage]`, `[[isolator]]`) has no `[rig]`"
                    .into(),
                span: raw.rig.as_ref().map(|r| r.span()),
            });
        }
        if generic && (rigfile || system) {
            return Err(Error::InvalidModel {
                message: "a file describes either the test rig (`[rig]` + `[isolator]`) or a generic model (`[model]`, `[[element]]`, `[[input]]`, `[[output]]`), not both".into(),
                span: raw.rig.as_ref().map(|r| r.span()),
            });
        }
        let title = raw.title.clone();
        let raw_rotor = raw.rotor.clone();
        let (kind, linear) = if system {
            let sys = system::system(
                raw.gearbox.as_ref(),
                raw.fuselage.as_ref(),
                raw.isolator.as_ref(),
                resolve,
            )?;
            let linear = sys.model()?;
            (Kind::System(sys), linear)
        } else if rigfile {
            let rm = rig::rig_model(raw.rig, raw.isolator)?;
            let linear = rm.rig.model(&rm.isolator)?;
            (Kind::Rig(rm), linear)
        } else if generic {
            let tables = generic::GenericTables {
                model: raw.model,
                matrices: raw.matrices,
                element: raw.element,
                input: raw.input,
                output: raw.output,
            };
            (Kind::Generic, generic::generic_model(tables, resolve)?)
        } else {
            return Err(Error::InvalidModel {
                message: "the file describes no model: give `[rig]` with `[isolator]`, or `[model]` with `[[element]]`s".into(),
                span: None,
            });
        };
        let rotor = raw_rotor.map(|r| rotor::rotor(&r, &linear)).transpose()?;
        Ok(Model {
            title,
            kind,
            linear,
            rotor,
        })
    }
}

/// Where a time-history channel comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// The excitation itself.
    Input,
    /// A model output (by index), per unit input.
    Output(usize),
}

/// A channel of a time history: a scaled input or output, in display units.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeChannel {
    /// Name, e.g. `dz_mm`.
    pub name: String,
    /// Unit of the channel, e.g. `mm`.
    pub unit: String,
    /// Where it comes from.
    pub source: Source,
    /// Factor from the source's SI value to the channel's unit.
    pub scale: f64,
}

impl Model {
    /// The channels of a time history. For a rig, those of the paper's Figs. 12 and 13:
    /// `force_r` (N), `acc_r`, `acc_f`, `acc_d` (m/s²), `dz_mm` (mm), and `dp_bar` (bar,
    /// hydraulic) or `phi_d` (rad, mechanical). For a generic model: `u` and every output.
    pub fn time_channels(&self) -> Vec<TimeChannel> {
        let lm = &self.linear;
        let out = |name: &str, src: &str, unit: &str, scale: f64| TimeChannel {
            name: name.into(),
            unit: unit.into(),
            source: Source::Output(lm.output_index(src).expect("rig outputs exist")),
            scale,
        };
        match &self.kind {
            Kind::Rig(r) => {
                let mut v = vec![
                    TimeChannel {
                        name: "force_r".into(),
                        unit: "N".into(),
                        source: Source::Input,
                        scale: 1.0,
                    },
                    out("acc_r", "acc_r", "m/s²", 1.0),
                    out("acc_f", "acc_f", "m/s²", 1.0),
                    out("dz_mm", "dz", "mm", 1e3),
                    out("acc_d", "acc_d", "m/s²", 1.0),
                ];
                match r.isolator {
                    Isolator::Hydraulic(_) => v.push(out("dp_bar", "delta_p", "bar", 1e-5)),
                    Isolator::Mechanical(_) => v.push(out("phi_d", "phi_d", "rad", 1.0)),
                }
                v
            }
            Kind::Generic | Kind::System(_) => {
                let mut v = vec![TimeChannel {
                    name: "u".into(),
                    unit: "N".into(),
                    source: Source::Input,
                    scale: 1.0,
                }];
                for (i, o) in lm.outputs().iter().enumerate() {
                    v.push(TimeChannel {
                        name: o.name.clone(),
                        unit: o
                            .unit
                            .trim_end_matches("/N")
                            .trim_end_matches("/load")
                            .to_string(),
                        source: Source::Output(i),
                        scale: 1.0,
                    });
                }
                v
            }
        }
    }

    /// The isolators in this model (one for a rig file, none for a generic one).
    pub fn isolators(&self) -> Vec<&Isolator> {
        match &self.kind {
            Kind::Rig(r) => vec![&r.isolator],
            Kind::Generic => vec![],
            Kind::System(s) => s
                .isolators
                .iter()
                .filter_map(|i| match &i.link {
                    crate::nodal::Link::Isolator(iso) => Some(iso),
                    crate::nodal::Link::Strut { .. } => None,
                })
                .collect(),
        }
    }

    /// The channels shown when none are asked for: the transmissibility for a rig file, every
    /// output of a generic file.
    pub fn default_channels(&self) -> Vec<String> {
        match &self.kind {
            Kind::Rig(_) => vec![crate::rig::TRANSMISSIBILITY.to_string()],
            Kind::System(s) if !s.fuselage.fixed => crate::nodal::FUSELAGE_OUTPUTS
                .iter()
                .map(|s| s.to_string())
                .collect(),
            Kind::Generic | Kind::System(_) => self
                .linear
                .outputs()
                .iter()
                .map(|o| o.name.clone())
                .collect(),
        }
    }
}
