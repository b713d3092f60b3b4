//! The model file: raw TOML structs, then a validated [`Model`].
//!
//! Parsing is two steps, as in ripgrep's arguments: [`RawFile`] mirrors the TOML exactly
//! (`deny_unknown_fields`, every value wrapped in [`toml::Spanned`] so its position is known),
//! and [`Model::from_toml`] checks every value and builds the validated model, so that each
//! error names its key and points at its line. SI units throughout; a stiffness may be the
//! string `"inf"` (rigid) where the key allows it.
//!
//! Two kinds of file:
//!
//! * a **rig file**: `[rig]` and one `[isolator]` (`type = "mechanical" | "hydraulic"`),
//!   the paper's uniaxial test rig. `[[isolator]]` (an array) is accepted by the parser so that
//!   multi-isolator systems can come later without changing these files.
//! * a **generic file**: `[model] coordinates = [...]`, `[[element]]`, `[[input]]`,
//!   `[[output]]`: any lumped model.

use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;

use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use toml::Spanned;

use crate::error::{Error, Result};
use crate::isolator::{Hydraulic, Isolator, Mechanical};
use crate::rig::Rig;
use crate::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};

/// A number, or the string `"inf"` for an infinite (rigid) stiffness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Number(pub f64);

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Number;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number, or \"inf\" for a rigid stiffness")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<Number, E> {
                Ok(Number(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<Number, E> {
                Ok(Number(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<Number, E> {
                Ok(Number(v as f64))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<Number, E> {
                match v.trim().to_ascii_lowercase().as_str() {
                    "inf" | "infinity" | "+inf" => Ok(Number(f64::INFINITY)),
                    _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// A table given once (`[isolator]`) or as an array of tables (`[[isolator]]`).
#[derive(Debug, Clone, PartialEq)]
pub enum OneOrMany<T> {
    /// `[name]`
    One(T),
    /// `[[name]]`, each with its own span (so that an error names the right table)
    Many(Vec<Spanned<T>>),
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for OneOrMany<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = OneOrMany<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a table or an array of tables")
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                map: A,
            ) -> std::result::Result<Self::Value, A::Error> {
                T::deserialize(de::value::MapAccessDeserializer::new(map)).map(OneOrMany::One)
            }
            fn visit_seq<A: SeqAccess<'de>>(
                self,
                seq: A,
            ) -> std::result::Result<Self::Value, A::Error> {
                Vec::<Spanned<T>>::deserialize(de::value::SeqAccessDeserializer::new(seq))
                    .map(OneOrMany::Many)
            }
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}

type P = Option<Spanned<Number>>;

/// `[rig]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawRig {
    pub m_r: P,
    pub m_f: P,
    pub k_air: P,
    pub c_air: P,
    pub k_leaf_r: P,
    pub c_leaf_r: P,
    pub k_leaf_f: P,
    pub c_leaf_f: P,
}

/// `[isolator]` as written: the keys of both types; validation rejects those that do not
/// belong to the chosen `type`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawIsolator {
    #[serde(rename = "type")]
    pub kind: Option<Spanned<String>>,
    pub m_d: P,
    pub i_d: P,
    pub r_d: P,
    pub e: P,
    pub a_p: P,
    pub a_s: P,
    pub k_d: P,
    pub c_d: P,
    pub zeta_tot: P,
    pub k_f: P,
    pub c_f: P,
    pub k_r: P,
    pub c_r: P,
    pub k_t: P,
    pub c_t: P,
    pub k_p: P,
    pub k_s: P,
    pub c_s: P,
    pub k_z: P,
    pub c_z: P,
    pub k_v: P,
    pub c_v: P,
    // System files only:
    pub name: Option<Spanned<String>>,
    pub gearbox_point: Option<Spanned<toml::Value>>,
    pub fuselage_point: Option<Spanned<toml::Value>>,
    pub axis: Option<Spanned<toml::Value>>,
    pub hinge_lateral_stiffness: P,
    pub hinge_bending_stiffness: P,
    pub k: P,
    pub c: P,
    /// `[[isolator.stage]]` (or `stages = [{ m = .., k = .., c = .. }]`): spring–mass stages
    /// on the pendulum mass (see [`crate::stage`]).
    #[serde(alias = "stages")]
    pub stage: Option<Spanned<Vec<Spanned<RawStage>>>>,
}

/// One `[[isolator.stage]]`: mass `m` (kg), spring `k` (N/m) and damper `c` (N s/m, default 0)
/// to the pendulum mass.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawStage {
    pub m: P,
    pub k: P,
    pub c: P,
}

/// Validates an isolator's stages; `table` is the isolator's name in messages.
fn stages(i: &RawIsolator, table: &str) -> Result<Vec<crate::stage::Stage>> {
    let Some(list) = &i.stage else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for (j, raw) in list.get_ref().iter().enumerate() {
        let name = format!("{table}.stage.{}", j + 1);
        let t = Table {
            name: &name,
            span: raw.span(),
        };
        let r = raw.get_ref();
        use Range_::*;
        out.push(crate::stage::Stage {
            m: t.get("m", &r.m, Positive, None, "the stage mass m (kg)")?,
            k: t.get("k", &r.k, Positive, None, "the stage stiffness k (N/m)")?,
            c: t.get(
                "c",
                &r.c,
                NonNegative,
                Some(0.0),
                "the stage damping c (N s/m)",
            )?,
        });
    }
    Ok(out)
}

/// `[model]` of a generic file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawModel {
    /// Coordinate names.
    pub coordinates: Spanned<Vec<Spanned<String>>>,
}

/// `[[element]]` of a generic file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawElement {
    /// Optional name for messages.
    pub name: Option<String>,
    /// "mass" | "inertia" | "spring" | "damper".
    pub kind: Spanned<String>,
    /// The value (kg, N/m, N·s/m); `"inf"` for a rigid spring.
    pub value: Spanned<Number>,
    /// Coefficients by coordinate name.
    pub on: Spanned<BTreeMap<String, Spanned<f64>>>,
}

/// `[[input]]` of a generic file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInput {
    /// Its name.
    pub name: Spanned<String>,
    /// Coefficients by coordinate name.
    pub on: Spanned<BTreeMap<String, Spanned<f64>>>,
}

/// `[[output]]` of a generic file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    /// Its name.
    pub name: Spanned<String>,
    /// "displacement" | "velocity" | "acceleration" | "force".
    pub quantity: Spanned<String>,
    /// Coefficients by coordinate name (for a motion).
    pub on: Option<Spanned<BTreeMap<String, Spanned<f64>>>>,
    /// The element whose force is observed (for `quantity = "force"`).
    pub element: Option<Spanned<String>>,
}

/// `[gearbox]` of a system file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGearbox {
    /// Mass, kg.
    pub mass: Spanned<f64>,
    /// Inertia tensor about the c.g., kg m²: `[ixx, iyy, izz]` or a 3×3 array.
    pub inertia: Spanned<toml::Value>,
    /// C.g. position, m.
    pub cg: Spanned<toml::Value>,
    /// Rotor hub position, m.
    pub hub: Spanned<toml::Value>,
}

/// `[[fuselage.point]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPoint {
    /// Name.
    pub name: Spanned<String>,
    /// Position, m.
    pub position: Spanned<toml::Value>,
}

/// `[[fuselage.mode]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMode {
    /// Natural frequency, Hz.
    pub frequency_hz: Spanned<f64>,
    /// Modal damping ratio (default 0).
    pub damping_ratio: Option<Spanned<f64>>,
    /// Modal mass, kg (default 1: mass-normalised shapes).
    pub modal_mass: Option<Spanned<f64>>,
    /// Shape per point name: `[tx, ty, tz]` or `[tx, ty, tz, rx, ry, rz]`.
    pub shape: Spanned<BTreeMap<String, Spanned<Vec<f64>>>>,
}

/// `[fuselage]` of a system file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFuselage {
    /// Mass, kg.
    pub mass: Option<Spanned<f64>>,
    /// Inertia about the c.g., kg m².
    pub inertia: Option<Spanned<toml::Value>>,
    /// C.g. position, m.
    pub cg: Option<Spanned<toml::Value>>,
    /// Clamped to ground.
    pub fixed: Option<bool>,
    /// Named points.
    pub point: Option<Vec<Spanned<RawPoint>>>,
    /// Elastic modes.
    pub mode: Option<Vec<Spanned<RawMode>>>,
    /// A UFF file (dataset 55) to read the elastic modes from, relative to the model file.
    pub modes_from: Option<Spanned<String>>,
    /// The UFF mode numbers to take from `modes_from` (default: every mode in the file).
    pub modes: Option<Spanned<Vec<Spanned<i64>>>>,
    /// Point name (or isolator name) → UFF node number, for `modes_from`.
    pub nodes: Option<Spanned<BTreeMap<String, Spanned<i64>>>>,
}

/// `[rotor]`: the rotor's blade-passage excitation.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRotor {
    /// Blade count n.
    pub blades: Spanned<i64>,
    /// Rotor speed, rpm.
    pub rpm: Spanned<f64>,
    /// Amplitude of each harmonic k·n·Ω (k = 1, 2, …), in the input's unit (N).
    pub amplitudes: Spanned<Vec<f64>>,
    /// Phase of each harmonic, degrees (default 0).
    pub phases_deg: Option<Spanned<Vec<f64>>>,
    /// The input it drives (default: the model's first input, `f_r` for a rig).
    pub input: Option<Spanned<String>>,
}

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

/// The rotor's excitation: blade count, speed and the amplitude of each n·Ω harmonic.
#[derive(Debug, Clone, PartialEq)]
pub struct Rotor {
    /// Blade count n.
    pub blades: u32,
    /// Rotor speed, rpm.
    pub rpm: f64,
    /// Amplitude of harmonic k·n·Ω, k = 1, 2, …, in the input's unit.
    pub amplitudes: Vec<f64>,
    /// Phase of each harmonic, degrees.
    pub phases_deg: Vec<f64>,
    /// Index of the input it drives.
    pub input: usize,
}

impl Rotor {
    /// The excitation this rotor produces.
    pub fn excitation(&self) -> crate::time::Excitation {
        crate::time::Excitation::rotor(
            self.input,
            self.blades,
            self.rpm,
            &self.amplitudes,
            &self.phases_deg,
        )
        .expect("validated when the file was read")
    }

    /// n·Ω in Hz.
    pub fn blade_passage_hz(&self) -> f64 {
        self.blades as f64 * self.rpm / 60.0
    }
}

/// The paper's test rig with one isolator.
#[derive(Debug, Clone, PartialEq)]
pub struct RigModel {
    /// The rig.
    pub rig: Rig,
    /// The isolator.
    pub isolator: Isolator,
    /// Whether c_D was derived from `zeta_tot` (c_D = 2 ζ_tot √(k_tot M_R)).
    pub zeta_tot: Option<f64>,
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

/// Returns the bytes of a file a model names (as written in the model), or why it cannot.
pub type Resolver<'a> = dyn Fn(&str) -> std::result::Result<Vec<u8>, String> + 'a;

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
            let sys = crate::system_config::system(&raw, resolve)?;
            let linear = sys.model()?;
            (Kind::System(sys), linear)
        } else if rigfile {
            let rm = rig_model(raw)?;
            let linear = rm.rig.model(&rm.isolator)?;
            (Kind::Rig(rm), linear)
        } else if generic {
            (Kind::Generic, generic_model(raw, resolve)?)
        } else {
            return Err(Error::InvalidModel {
                message: "the file describes no model: give `[rig]` with `[isolator]`, or `[model]` with `[[element]]`s".into(),
                span: None,
            });
        };
        let rotor = raw_rotor.map(|r| rotor(&r, &linear)).transpose()?;
        Ok(Model {
            title,
            kind,
            linear,
            rotor,
        })
    }
}

fn rotor(raw: &Spanned<RawRotor>, linear: &LinearModel) -> Result<Rotor> {
    let r = raw.get_ref();
    let blades = *r.blades.get_ref();
    if !(1..=64).contains(&blades) {
        return Err(Error::InvalidParameter {
            key: "rotor.blades".into(),
            value: blades as f64,
            expected: "the blade count must be an integer from 1 to 64".into(),
            span: Some(r.blades.span()),
        });
    }
    let rpm = *r.rpm.get_ref();
    if !(rpm.is_finite() && (1.0..=1e5).contains(&rpm)) {
        return Err(Error::InvalidParameter {
            key: "rotor.rpm".into(),
            value: rpm,
            expected: "the rotor speed must be a finite number from 1 to 1e5 rpm".into(),
            span: Some(r.rpm.span()),
        });
    }
    let amplitudes = r.amplitudes.get_ref().clone();
    let amax = crate::time::MAX_AMPLITUDE;
    if amplitudes.is_empty()
        || amplitudes
            .iter()
            .any(|a| !a.is_finite() || *a < 0.0 || *a > amax)
    {
        return Err(Error::InvalidModel {
            message: format!("`rotor.amplitudes` must list at least one amplitude from 0 to {amax:e} (N), one per harmonic n·Ω, 2n·Ω, …"),
            span: Some(r.amplitudes.span()),
        });
    }
    let phases_deg = match &r.phases_deg {
        Some(p) => {
            if p.get_ref().len() != amplitudes.len() || p.get_ref().iter().any(|x| !x.is_finite()) {
                return Err(Error::InvalidModel {
                    message: format!(
                        "`rotor.phases_deg` must give one finite phase per amplitude ({} of them)",
                        amplitudes.len()
                    ),
                    span: Some(p.span()),
                });
            }
            p.get_ref().clone()
        }
        None => vec![0.0; amplitudes.len()],
    };
    let input = match &r.input {
        Some(name) => linear
            .input_index(name.get_ref())
            .map_err(|e| Error::InvalidModel {
                message: e.to_string(),
                span: Some(name.span()),
            })?,
        None => 0,
    };
    Ok(Rotor {
        blades: blades as u32,
        rpm,
        amplitudes,
        phases_deg,
        input,
    })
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

pub(crate) fn invalid(key: &str, v: &Spanned<Number>, expected: &str) -> Error {
    Error::InvalidParameter {
        key: key.to_string(),
        value: v.get_ref().0,
        expected: expected.to_string(),
        span: Some(v.span()),
    }
}

/// What a parameter may be.
#[derive(Clone, Copy)]
pub(crate) enum Range_ {
    /// finite, > 0
    Positive,
    /// finite, >= 0
    NonNegative,
    /// > 0 or inf
    PositiveOrInf,
}

/// The documented physical range of a parameter, by its SI unit. Values outside it are
/// rejected before any numerics see them (a 1e300 kg pendulum or a 1e-308 kg one is a typing
/// error, and the arithmetic of M, C, K would overflow or underflow on it). `0` stays allowed
/// where a parameter may be absent, and `"inf"` where a stiffness may be rigid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicalRange {
    /// The unit, as written in messages.
    pub unit: &'static str,
    /// Smallest nonzero value.
    pub min: f64,
    /// Largest finite value.
    pub max: f64,
}

impl PhysicalRange {
    /// Every range, by unit (the README's table).
    pub const ALL: [PhysicalRange; 9] = [
        PhysicalRange {
            unit: "kg",
            min: 1e-9,
            max: 1e9,
        },
        PhysicalRange {
            unit: "kg m²",
            min: 1e-12,
            max: 1e9,
        },
        PhysicalRange {
            unit: "N/m",
            min: 1e-6,
            max: 1e15,
        },
        PhysicalRange {
            unit: "N m/rad",
            min: 1e-6,
            max: 1e15,
        },
        PhysicalRange {
            unit: "N s/m",
            min: 1e-9,
            max: 1e12,
        },
        PhysicalRange {
            unit: "N m s/rad",
            min: 1e-9,
            max: 1e12,
        },
        PhysicalRange {
            unit: "m",
            min: 1e-6,
            max: 1e3,
        },
        PhysicalRange {
            unit: "m²",
            min: 1e-12,
            max: 1e2,
        },
        PhysicalRange {
            unit: "Hz",
            min: 1e-6,
            max: 1e6,
        },
    ];

    /// The range of a quantity described as `"… (unit)"`.
    pub fn of(what: &str) -> Option<PhysicalRange> {
        let unit = what.rsplit_once('(')?.1.strip_suffix(')')?;
        Self::ALL.iter().copied().find(|r| r.unit == unit)
    }

    /// Checks a nonzero finite value.
    pub fn check(&self, key: &str, x: f64, what: &str, span: Option<Range<usize>>) -> Result<()> {
        if (self.min..=self.max).contains(&x.abs()) {
            return Ok(());
        }
        Err(Error::InvalidParameter {
            key: key.to_string(),
            value: x,
            expected: format!(
                "{what} must lie between {:e} and {:e} {} (the physical range aris accepts{})",
                self.min,
                self.max,
                self.unit,
                match self.unit {
                    "N/m" | "N m/rad" => "; 0 for none and \"inf\" for rigid where the key allows",
                    _ => "",
                }
            ),
            span,
        })
    }
}

pub(crate) struct Table<'a> {
    pub(crate) name: &'a str,
    pub(crate) span: Range<usize>,
}

impl Table<'_> {
    pub(crate) fn get(
        &self,
        key: &str,
        p: &P,
        range: Range_,
        default: Option<f64>,
        what: &str,
    ) -> Result<f64> {
        // The key's full name is only formatted for an error (studies validate every design).
        let full = || format!("{}.{}", self.name, key);
        let Some(v) = p else {
            return default.ok_or_else(|| Error::MissingParameter {
                key: full(),
                expected: what.to_string(),
                span: Some(self.span.clone()),
            });
        };
        let x = v.get_ref().0;
        let ok = match range {
            Range_::Positive => x.is_finite() && x > 0.0,
            Range_::NonNegative => x.is_finite() && x >= 0.0,
            Range_::PositiveOrInf => !x.is_nan() && x > 0.0,
        };
        if ok && x.is_finite() && x != 0.0 {
            if let Some(pr) = PhysicalRange::of(what) {
                if !(pr.min..=pr.max).contains(&x.abs()) {
                    pr.check(&full(), x, what, Some(v.span()))?;
                }
            }
        }
        if !ok {
            let expected = match range {
                Range_::Positive => format!("{what} must be a finite number above 0"),
                Range_::NonNegative => format!("{what} must be a finite number >= 0"),
                Range_::PositiveOrInf => format!("{what} must be above 0, or \"inf\" for rigid"),
            };
            return Err(invalid(&full(), v, &expected));
        }
        Ok(x)
    }
}

fn rig_model(raw: RawFile) -> Result<RigModel> {
    let rig_raw = raw.rig.ok_or_else(|| Error::MissingParameter {
        key: "rig".into(),
        expected: "a `[rig]` table with at least m_r and m_f (kg)".into(),
        span: raw.isolator.as_ref().map(|i| i.span()),
    })?;
    let iso_raw = raw.isolator.ok_or_else(|| Error::MissingParameter {
        key: "isolator".into(),
        expected: "an `[isolator]` table with `type = \"mechanical\"` or `\"hydraulic\"`".into(),
        span: Some(rig_raw.span()),
    })?;
    let iso_span = iso_raw.span();
    let iso = match iso_raw.into_inner() {
        OneOrMany::One(i) => Spanned::new(iso_span.clone(), i),
        OneOrMany::Many(mut v) => {
            if v.len() != 1 {
                return Err(Error::InvalidModel {
                    message: format!(
                        "the uniaxial rig takes exactly one isolator, this file gives {}",
                        v.len()
                    ),
                    span: Some(iso_span),
                });
            }
            v.remove(0)
        }
    };
    let t = Table {
        name: "rig",
        span: rig_raw.span(),
    };
    let r = rig_raw.get_ref();
    use Range_::*;
    let rig = Rig {
        m_r: t.get(
            "m_r",
            &r.m_r,
            Positive,
            None,
            "the rotor-transmission mass M_R (kg)",
        )?,
        m_f: t.get("m_f", &r.m_f, Positive, None, "the fuselage mass M_F (kg)")?,
        k_air: t.get(
            "k_air",
            &r.k_air,
            NonNegative,
            Some(0.0),
            "the air-spring stiffness (N/m)",
        )?,
        c_air: t.get(
            "c_air",
            &r.c_air,
            NonNegative,
            Some(0.0),
            "the air-spring damping (N s/m)",
        )?,
        k_leaf_r: t.get(
            "k_leaf_r",
            &r.k_leaf_r,
            NonNegative,
            Some(0.0),
            "the leaf-spring stiffness at M_R (N/m)",
        )?,
        c_leaf_r: t.get(
            "c_leaf_r",
            &r.c_leaf_r,
            NonNegative,
            Some(0.0),
            "the leaf-spring damping at M_R (N s/m)",
        )?,
        k_leaf_f: t.get(
            "k_leaf_f",
            &r.k_leaf_f,
            NonNegative,
            Some(0.0),
            "the leaf-spring stiffness at M_F (N/m)",
        )?,
        c_leaf_f: t.get(
            "c_leaf_f",
            &r.c_leaf_f,
            NonNegative,
            Some(0.0),
            "the leaf-spring damping at M_F (N s/m)",
        )?,
    };
    for k in SYSTEM_ONLY {
        if let Some(span) = system_key_span(iso.get_ref(), k) {
            return Err(Error::InvalidModel {
                message: format!("`isolator.{k}` belongs to a system file (with `[gearbox]` and `[fuselage]`); the uniaxial rig places its one isolator itself"),
                span: Some(span),
            });
        }
    }
    let (isolator, zeta) = isolator(&iso, rig.m_r, "isolator")?;
    Ok(RigModel {
        rig,
        isolator,
        zeta_tot: zeta,
    })
}

const MECH_ONLY: &[&str] = &["i_d", "r_d", "e", "k_f", "c_f", "k_r", "c_r", "k_t", "c_t"];
const HYD_ONLY: &[&str] = &[
    "a_p", "a_s", "k_p", "k_s", "c_s", "k_z", "c_z", "k_v", "c_v",
];

/// Keys that only a system file's isolators take.
pub(crate) const SYSTEM_ONLY: &[&str] = &[
    "name",
    "gearbox_point",
    "fuselage_point",
    "axis",
    "hinge_lateral_stiffness",
    "hinge_bending_stiffness",
    "k",
    "c",
];

pub(crate) fn system_key_span(i: &RawIsolator, k: &str) -> Option<Range<usize>> {
    match k {
        "name" => i.name.as_ref().map(|v| v.span()),
        "gearbox_point" => i.gearbox_point.as_ref().map(|v| v.span()),
        "fuselage_point" => i.fuselage_point.as_ref().map(|v| v.span()),
        "axis" => i.axis.as_ref().map(|v| v.span()),
        "hinge_lateral_stiffness" => i.hinge_lateral_stiffness.as_ref().map(|v| v.span()),
        "hinge_bending_stiffness" => i.hinge_bending_stiffness.as_ref().map(|v| v.span()),
        "k" => i.k.as_ref().map(|v| v.span()),
        _ => i.c.as_ref().map(|v| v.span()),
    }
}

/// Validates one isolator table; `table` is its name in messages (`isolator` in a rig file,
/// `isolator.front_left` in a system file).
pub(crate) fn isolator(
    raw: &Spanned<RawIsolator>,
    m_r: f64,
    table: &str,
) -> Result<(Isolator, Option<f64>)> {
    let t = Table {
        name: table,
        span: raw.span(),
    };
    let i = raw.get_ref();
    let kind = i.kind.as_ref().ok_or_else(|| Error::MissingParameter {
        key: format!("{table}.type"),
        expected: "\"mechanical\" or \"hydraulic\"".into(),
        span: Some(raw.span()),
    })?;
    let present = |k: &str| -> Option<Range<usize>> {
        let p = match k {
            "i_d" => &i.i_d,
            "r_d" => &i.r_d,
            "e" => &i.e,
            "k_f" => &i.k_f,
            "c_f" => &i.c_f,
            "k_r" => &i.k_r,
            "c_r" => &i.c_r,
            "k_t" => &i.k_t,
            "c_t" => &i.c_t,
            "a_p" => &i.a_p,
            "a_s" => &i.a_s,
            "k_p" => &i.k_p,
            "k_s" => &i.k_s,
            "c_s" => &i.c_s,
            "k_z" => &i.k_z,
            "c_z" => &i.c_z,
            "k_v" => &i.k_v,
            _ => &i.c_v,
        };
        p.as_ref().map(|v| v.span())
    };
    let foreign = |keys: &[&str], ty: &str| -> Result<()> {
        for k in keys {
            if let Some(span) = present(k) {
                return Err(Error::InvalidModel {
                    message: format!("`{table}.{k}` is not a parameter of a {ty} isolator"),
                    span: Some(span),
                });
            }
        }
        Ok(())
    };
    if i.c_d.is_some() && i.zeta_tot.is_some() {
        return Err(Error::InvalidModel {
            message: "give either `isolator.c_d` or `isolator.zeta_tot`, not both".into(),
            span: i.zeta_tot.as_ref().map(|z| z.span()),
        });
    }
    use Range_::*;
    let m_d = t.get("m_d", &i.m_d, Positive, None, "the pendulum mass M_D (kg)")?;
    let k_d = t.get(
        "k_d",
        &i.k_d,
        NonNegative,
        None,
        "the isolator spring stiffness k_D (N/m)",
    )?;
    let c_d = t.get(
        "c_d",
        &i.c_d,
        NonNegative,
        Some(0.0),
        "the isolator spring damping c_D (N s/m)",
    )?;
    let zeta = match &i.zeta_tot {
        Some(z) => {
            let v = z.get_ref().0;
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(invalid(
                    &format!("{table}.zeta_tot"),
                    z,
                    "the damping ratio ζ_tot must be in [0, 1)",
                ));
            }
            Some(v)
        }
        None => None,
    };
    let mut iso = match kind.get_ref().as_str() {
        "mechanical" => {
            foreign(HYD_ONLY, "mechanical")?;
            let m = Mechanical {
                m_d,
                i_d: t.get(
                    "i_d",
                    &i.i_d,
                    NonNegative,
                    Some(0.0),
                    "the bar inertia I_D (kg m²)",
                )?,
                r_d: t.get(
                    "r_d",
                    &i.r_d,
                    Positive,
                    None,
                    "the pendulum bar length R_D (m)",
                )?,
                e: t.get("e", &i.e, Positive, None, "the bearing distance e (m)")?,
                k_d,
                c_d,
                k_f: t.get(
                    "k_f",
                    &i.k_f,
                    PositiveOrInf,
                    None,
                    "the fuselage-side bearing stiffness k_F (N/m)",
                )?,
                c_f: t.get(
                    "c_f",
                    &i.c_f,
                    NonNegative,
                    Some(0.0),
                    "the fuselage-side bearing damping c_F (N s/m)",
                )?,
                k_r: t.get(
                    "k_r",
                    &i.k_r,
                    PositiveOrInf,
                    None,
                    "the gearbox-side bearing stiffness k_R (N/m)",
                )?,
                c_r: t.get(
                    "c_r",
                    &i.c_r,
                    NonNegative,
                    Some(0.0),
                    "the gearbox-side bearing damping c_R (N s/m)",
                )?,
                k_t: t.get(
                    "k_t",
                    &i.k_t,
                    NonNegative,
                    Some(0.0),
                    "the bearing torsional stiffness k_T (N m/rad)",
                )?,
                c_t: t.get(
                    "c_t",
                    &i.c_t,
                    NonNegative,
                    Some(0.0),
                    "the bearing torsional damping c_T (N m s/rad)",
                )?,
                stages: stages(i, table)?,
            };
            let q = m.lever_ratio();
            if q <= 1.0 {
                return Err(Error::CannotTune {
                    key: format!("{table}.r_d / {table}.e"),
                    ratio: q,
                    span: i.r_d.as_ref().map(|v| v.span()),
                });
            }
            Isolator::Mechanical(m)
        }
        "hydraulic" => {
            foreign(MECH_ONLY, "hydraulic")?;
            let h = Hydraulic {
                m_d,
                a_p: t.get(
                    "a_p",
                    &i.a_p,
                    Positive,
                    None,
                    "the primary bellows area A_p (m²)",
                )?,
                a_s: t.get(
                    "a_s",
                    &i.a_s,
                    Positive,
                    None,
                    "the secondary bellows area A_s (m²)",
                )?,
                k_d,
                c_d,
                k_p: t.get(
                    "k_p",
                    &i.k_p,
                    NonNegative,
                    Some(0.0),
                    "the primary bellows stiffness k_p (N/m)",
                )?,
                k_s: t.get(
                    "k_s",
                    &i.k_s,
                    NonNegative,
                    Some(0.0),
                    "the secondary bellows stiffness k_s (N/m)",
                )?,
                c_s: t.get(
                    "c_s",
                    &i.c_s,
                    NonNegative,
                    Some(0.0),
                    "the secondary bellows damping c_s (N s/m)",
                )?,
                k_z: t.get(
                    "k_z",
                    &i.k_z,
                    NonNegative,
                    Some(0.0),
                    "the additional spring stiffness k_z (N/m)",
                )?,
                c_z: t.get(
                    "c_z",
                    &i.c_z,
                    NonNegative,
                    Some(0.0),
                    "the additional spring damping c_z (N s/m)",
                )?,
                k_v: t.get(
                    "k_v",
                    &i.k_v,
                    PositiveOrInf,
                    None,
                    "the volume stiffness k_v (N/m)",
                )?,
                c_v: t.get(
                    "c_v",
                    &i.c_v,
                    NonNegative,
                    Some(0.0),
                    "the volume damping c_v (N s/m)",
                )?,
                stages: stages(i, table)?,
            };
            let q = h.area_ratio();
            if q <= 1.0 {
                return Err(Error::CannotTune {
                    key: format!("{table}.a_p / {table}.a_s"),
                    ratio: q,
                    span: i.a_p.as_ref().map(|v| v.span()),
                });
            }
            Isolator::Hydraulic(h)
        }
        other => {
            return Err(Error::InvalidModel {
                message: format!(
                    "unknown isolator type `{other}`: expected \"mechanical\" or \"hydraulic\""
                ),
                span: Some(kind.span()),
            })
        }
    };
    if let Some(z) = zeta {
        let c = damping_from_ratio(z, iso.k_tot(), m_r);
        match &mut iso {
            Isolator::Mechanical(m) => m.c_d = c,
            Isolator::Hydraulic(h) => h.c_d = c,
        }
    }
    Ok((iso, zeta))
}

/// The isolator spring's damping from `zeta_tot`: `c_D = 2 ζ_tot √(k_tot M_R)`, N·s/m (generic
/// so that [`crate::tangent`] differentiates the same formula).
pub fn damping_from_ratio<T: crate::tangent::Scalar>(zeta: T, k_tot: T, m_r: T) -> T {
    zeta * 2.0 * (k_tot * m_r).sqrt()
}

/// Smallest nonzero magnitude of a combination coefficient in a generic file.
pub const MIN_COEFFICIENT: f64 = 1e-9;
/// Largest magnitude of a combination coefficient in a generic file.
pub const MAX_COEFFICIENT: f64 = 1e9;

fn combination(
    coords: &BTreeMap<String, usize>,
    on: &Spanned<BTreeMap<String, Spanned<f64>>>,
    what: &str,
) -> Result<Vec<(usize, f64)>> {
    let mut out = Vec::new();
    for (name, coef) in on.get_ref() {
        let Some(&i) = coords.get(name) else {
            return Err(Error::InvalidModel {
                message: format!(
                    "{what} acts on `{name}`, which is not a coordinate; coordinates: {}",
                    coords.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
                span: Some(on.span()),
            });
        };
        let c = *coef.get_ref();
        if !(c.is_finite() && (c == 0.0 || (MIN_COEFFICIENT..=MAX_COEFFICIENT).contains(&c.abs())))
        {
            return Err(Error::InvalidParameter {
                key: format!("{what}.on.{name}"),
                value: c,
                expected: format!(
                    "a coefficient must be 0 or between {MIN_COEFFICIENT:e} and {MAX_COEFFICIENT:e} \
                     in magnitude (lever ratios, lengths and area ratios of real mechanisms)"
                ),
                span: Some(coef.span()),
            });
        }
        out.push((i, c));
    }
    if out.iter().all(|&(_, c)| c == 0.0) {
        return Err(Error::InvalidModel {
            message: format!("{what} acts on no coordinate: give `on = {{ name = coefficient, ... }}` with a nonzero coefficient"),
            span: Some(on.span()),
        });
    }
    Ok(out)
}

/// Attaches a span to a library error raised while adding an element.
fn at(e: Error, span: Range<usize>) -> Error {
    match e {
        Error::InvalidParameter {
            key,
            value,
            expected,
            span: None,
        } => Error::InvalidParameter {
            key,
            value,
            expected,
            span: Some(span),
        },
        Error::InvalidModel {
            message,
            span: None,
        } => Error::InvalidModel {
            message,
            span: Some(span),
        },
        other => other,
    }
}

/// The `[matrices]` blocks of a generic file with their labels (`matrices`, or `matrices[2]`
/// for the second `[[matrices]]`) and spans.
fn matrix_blocks(raw: &RawFile) -> Vec<(String, &crate::matrices::RawMatrices, Range<usize>)> {
    match raw.matrices.as_ref() {
        None => vec![],
        Some(s) => match s.get_ref() {
            OneOrMany::One(m) => vec![("matrices".to_string(), m, s.span())],
            OneOrMany::Many(v) => v
                .iter()
                .enumerate()
                .map(|(k, m)| (format!("matrices[{}]", k + 1), m.get_ref(), m.span()))
                .collect(),
        },
    }
}

fn generic_model(raw: RawFile, resolve: Option<&Resolver<'_>>) -> Result<LinearModel> {
    let blocks = matrix_blocks(&raw);
    let mut lm = LinearModel::new();
    let mut coords = BTreeMap::new();
    // Coordinates: `[model].coordinates` (optional when matrices name theirs), then each
    // block's coordinates not named before, in order (joined by name).
    let model_span = raw.model.as_ref().map(|m| m.span());
    match &raw.model {
        Some(model) => {
            let list = &model.get_ref().coordinates;
            if list.get_ref().is_empty() {
                return Err(Error::InvalidModel {
                    message: "`model.coordinates` is empty: name at least one coordinate".into(),
                    span: Some(list.span()),
                });
            }
            for name in list.get_ref() {
                if coords.contains_key(name.get_ref()) {
                    return Err(Error::InvalidModel {
                        message: format!("coordinate `{}` is listed twice", name.get_ref()),
                        span: Some(name.span()),
                    });
                }
                coords.insert(name.get_ref().clone(), lm.coordinate(name.get_ref()));
            }
        }
        None if blocks.is_empty() => {
            return Err(Error::MissingParameter {
                key: "model.coordinates".into(),
                expected: "a `[model]` table with `coordinates = [\"x1\", ...]`".into(),
                span: None,
            })
        }
        None => {}
    }
    for (label, block, _) in &blocks {
        for name in crate::matrices::coordinate_names(block, label)? {
            let i = lm.coordinate(name.get_ref());
            coords.insert(name.get_ref().clone(), i);
        }
    }
    for (label, block, _) in &blocks {
        let idx: Vec<usize> = block
            .coordinates
            .get_ref()
            .iter()
            .map(|n| coords[n.get_ref()])
            .collect();
        for m in crate::matrices::read_block(block, label, resolve)? {
            lm.add(Element::matrix(m.key, m.block, &idx))
                .map_err(|err| at(err, m.span))?;
        }
    }
    let no_input_span = model_span.or_else(|| blocks.first().map(|b| b.2.clone()));
    for (n, el) in raw.element.unwrap_or_default().iter().enumerate() {
        let e = el.get_ref();
        let name = e.name.clone().unwrap_or_else(|| format!("element[{n}]"));
        let on = combination(&coords, &e.on, &name)?;
        let v = e.value.get_ref().0;
        let unit = match e.kind.get_ref().as_str() {
            "mass" | "inertia" => Some("kg m²"),
            "spring" => Some("N/m"),
            "damper" => Some("N s/m"),
            _ => None,
        };
        if let Some(unit) = unit {
            // A generic coordinate may be a length or an angle: the widest of the two ranges.
            let pr = PhysicalRange::ALL
                .iter()
                .find(|r| r.unit == unit)
                .copied()
                .expect("listed unit");
            if v.is_finite() && v > 0.0 {
                pr.check(
                    &format!("{name}.value"),
                    v,
                    &format!("a {} value", e.kind.get_ref()),
                    Some(e.value.span()),
                )?;
                // What the element adds to M, C or K is value·|a|²: that must be in range too
                // (a 2e4 N/m spring on 1e-9·z1 is a 2e-14 N/m spring).
                let a2: f64 = on.iter().map(|(_, c)| c * c).sum();
                pr.check(
                    &format!("{name}.value"),
                    v * a2,
                    &format!(
                        "the effective {} value·|on|² = {:e}",
                        e.kind.get_ref(),
                        v * a2
                    ),
                    Some(e.value.span()),
                )?;
            }
        }
        let kind = match e.kind.get_ref().as_str() {
            "mass" | "inertia" => ElementKind::Inertia(v),
            "spring" if v.is_infinite() && v > 0.0 => ElementKind::Rigid,
            "spring" => ElementKind::Spring(v),
            "damper" => ElementKind::Damper(v),
            other => {
                return Err(Error::InvalidModel {
                    message: format!(
                        "{name}: unknown element kind `{other}`: expected \"mass\", \"spring\" or \"damper\""
                    ),
                    span: Some(e.kind.span()),
                })
            }
        };
        lm.add(Element::new(format!("{name}.value"), kind, on))
            .map_err(|err| at(err, e.value.span()))?;
    }
    for inp in raw.input.unwrap_or_default() {
        let i = inp.get_ref();
        let on = combination(&coords, &i.on, &format!("input `{}`", i.name.get_ref()))?;
        lm.add_input(Input {
            name: i.name.get_ref().clone(),
            on,
        })
        .map_err(|err| at(err, i.name.span()))?;
    }
    for out in raw.output.unwrap_or_default() {
        let o = out.get_ref();
        let what = format!("output `{}`", o.name.get_ref());
        let output = if o.quantity.get_ref() == "force" {
            // The force in a spring or damper: k (a·z) or c (a·ż), per unit input.
            let el = o.element.as_ref().ok_or_else(|| Error::MissingParameter {
                key: format!("{what}: element"),
                expected: "the name of the spring or damper whose force is observed".into(),
                span: Some(out.span()),
            })?;
            if let Some(on) = &o.on {
                return Err(Error::InvalidModel {
                    message: format!("{what}: a force output names its `element`, not `on`"),
                    span: Some(on.span()),
                });
            }
            let found = lm
                .elements()
                .iter()
                .find(|e| e.name == format!("{}.value", el.get_ref()))
                .ok_or_else(|| Error::InvalidModel {
                    message: format!(
                        "{what}: no element is named `{}` (give the element a `name`)",
                        el.get_ref()
                    ),
                    span: Some(el.span()),
                })?;
            let scaled = |v: f64| found.on.iter().map(|&(i, a)| (i, v * a)).collect();
            let (displacement, velocity) = match found.kind {
                ElementKind::Spring(k) => (scaled(k), vec![]),
                ElementKind::Damper(c) => (vec![], scaled(c)),
                _ => {
                    return Err(Error::InvalidModel {
                        message: format!(
                            "{what}: `{}` is not a finite spring or a damper (the force in a mass is its inertia, in a rigid link a reaction)",
                            el.get_ref()
                        ),
                        span: Some(el.span()),
                    })
                }
            };
            Output {
                name: o.name.get_ref().clone(),
                unit: "N/N".into(),
                displacement,
                velocity,
                acceleration: vec![],
            }
        } else {
            let on_raw = o.on.as_ref().ok_or_else(|| Error::MissingParameter {
                key: format!("{what}: on"),
                expected: "the combination it observes, e.g. on = { x1 = 1.0 }".into(),
                span: Some(out.span()),
            })?;
            let on = combination(&coords, on_raw, &what)?;
            let q = match o.quantity.get_ref().as_str() {
                "displacement" => Quantity::Displacement,
                "velocity" => Quantity::Velocity,
                "acceleration" => Quantity::Acceleration,
                other => {
                    return Err(Error::InvalidModel {
                        message: format!(
                            "unknown quantity `{other}`: expected \"displacement\", \"velocity\", \"acceleration\" or \"force\""
                        ),
                        span: Some(o.quantity.span()),
                    })
                }
            };
            Output::of(o.name.get_ref().clone(), format!("{}/N", q.unit()), q, on)
        };
        lm.add_output(output)
            .map_err(|err| at(err, o.name.span()))?;
    }
    if lm.inputs().is_empty() {
        return Err(Error::InvalidModel {
            message: "a generic model needs at least one `[[input]]` (a force on a combination of coordinates)".into(),
            span: no_input_span,
        });
    }
    Ok(lm)
}
