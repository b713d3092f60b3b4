//! Design synthesis: the free parameters of a model file chosen within bounds so that the
//! requirements hold and an objective is best (`aris design MODEL DESIGN.toml`).
//!
//! # Problem
//! Variables x_j (parameters by path, [`crate::params`]; one variable may drive the same key of
//! every named isolator of a system alike) within bounds lo_j ≤ x_j ≤ hi_j; constraints
//! g_i(x) ≤ 0 from the requirements ([`crate::design_file`]); an objective f(x): isolator mass
//! Σ M_D, −(worst η at nΩ over the rpm band), or peak |T| at the isolation-system resonance.
//!
//! # Elimination of the tuning equality
//! A requirement `f_a = target` whose isolator's `m_d` is a variable is not left to the
//! optimiser: M_D is solved from the exact closed form (Eq. 2 mechanical, Eq. 5 hydraulic,
//! [`crate::isolator::Isolator::pendulum_mass_for`]) after the other variables are set, which
//! puts the model's undamped zero on the target exactly (tests/tuning.rs holds the two equal
//! to 1e-9). The bounds of that `m_d` become the inequality `lo ≤ M_D ≤ hi`, and the
//! equality's reported value is still the model's zero of the final design.
//!
//! # Optimiser
//! Each variable is scaled to u ∈ [0, 1] (linearly, or in ln x for `scale = "log"`); a point
//! outside the box is evaluated at its projection plus 10³·(distance)², so Nelder–Mead slides
//! onto a bound that is active. Constraints are normalised (g = −margin / scale, scale the
//! limit's own size) and handled by the Powell–Hestenes–Rockafellar augmented Lagrangian
//!
//! ```text
//! Φ(u) = f(x)/|f₀| + ρ/2 · Σ_i [max(0, g_i + λ_i/ρ)² − (λ_i/ρ)²]
//! ```
//!
//! minimised by argmin's Nelder–Mead (at most `max_iterations` per run), then
//! λ_i ← max(0, λ_i + ρ g_i), ρ × 10 when the violation did not fall by 4× (ρ ≤ 1e8), at most
//! `max_outer` times. Converged: the largest violation ≤ 1e-6 (of each constraint's scale), the
//! objective changed by ≤ 1e-7 between two updates, and the last Nelder–Mead run met its
//! tolerance. Multi-start: the file's design (clamped into the box), then `starts − 1` points
//! uniform in the box from a ChaCha12 stream of the seed (deterministic). The best feasible
//! start wins. A design that no start makes feasible is answered with the requirement that
//! could not be met and the best margin any evaluated design reached on it, never as a design.
//! A point the model cannot be built or evaluated at costs 1e10 (a wall), counted.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha12Rng;
use serde::Serialize;
use std::cell::RefCell;

use crate::config::{Kind, Model};
use crate::design_file::{at, DesignFile, OBJECTIVES, REQUIREMENT_KINDS};
use crate::error::{Error, Result};
use crate::isolator::Isolator;
use crate::metrics::{evaluate, isolation_over_rpm, Metric, MetricOptions, AXES};
use crate::nodal::Link;
use crate::params::ParameterSpace;

/// Relative feasibility tolerance on each constraint (of its scale).
pub const FEASIBILITY_TOLERANCE: f64 = 1e-6;
/// A constraint is reported active when its margin is within this fraction of its scale.
pub const ACTIVE_TOLERANCE: f64 = 1e-4;
/// Largest `starts`, `max_iterations`, `max_outer`.
pub const MAX_STARTS: usize = 64;
/// Largest Nelder–Mead iteration count per run.
pub const MAX_ITERATIONS: usize = 10_000;
/// Largest augmented-Lagrangian update count.
pub const MAX_OUTER: usize = 50;

/// One design variable.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Variable {
    /// The path as written (`isolator.a_p`, `isolator.*.k_d`).
    pub path: String,
    /// The parameter indices it drives (several for "all isolators alike").
    #[serde(skip)]
    pub indices: Vec<usize>,
    /// Lower bound, SI.
    pub lower: f64,
    /// Upper bound, SI.
    pub upper: f64,
    /// Scaled in ln x (else linearly).
    pub log: bool,
    /// SI unit.
    pub unit: String,
    /// Solved from the tuning equation instead of searched (see the module docs).
    pub eliminated: bool,
}

impl Variable {
    fn to_x(&self, u: f64) -> f64 {
        // The bounds themselves exactly (ln/exp would round them).
        if u >= 1.0 {
            return self.upper;
        }
        if u <= 0.0 {
            return self.lower;
        }
        let x = if self.log {
            (self.lower.ln() + u * (self.upper.ln() - self.lower.ln())).exp()
        } else {
            self.lower + u * (self.upper - self.lower)
        };
        x.clamp(self.lower, self.upper)
    }
    fn to_u(&self, x: f64) -> f64 {
        let x = x.clamp(self.lower, self.upper);
        if self.log {
            (x.ln() - self.lower.ln()) / (self.upper.ln() - self.lower.ln())
        } else {
            (x - self.lower) / (self.upper - self.lower)
        }
    }
}

/// A requirement as a constraint.
#[derive(Debug, Clone, PartialEq)]
pub enum Constraint {
    /// |f_a − target| ≤ tolerance (undamped model zero), Hz.
    Antiresonance {
        /// A system's isolator.
        isolator: Option<String>,
        /// Target, Hz.
        target_hz: f64,
        /// Tolerance, Hz.
        tolerance_hz: f64,
        /// Met by construction (M_D eliminated).
        eliminated: bool,
    },
    /// Isolation-system resonance ≤ fraction · nΩ.
    ResonanceBelow {
        /// The fraction.
        fraction: f64,
        /// A system's axis.
        axis: Option<usize>,
    },
    /// load / k_tot ≤ max_mm (each isolator).
    StaticDeflection {
        /// Load per isolator, N.
        load_n: f64,
        /// Limit, mm.
        max_mm: f64,
    },
    /// |Δz| per kN at nΩ ≤ max.
    Stroke {
        /// Limit, mm/kN.
        max_mm_per_kn: f64,
    },
    /// |Δp| per kN at nΩ ≤ max.
    Pressure {
        /// Limit, bar/kN.
        max_bar_per_kn: f64,
    },
    /// η at nΩ ≥ min over the band.
    Isolation {
        /// Least η.
        min: f64,
        /// A system's axis.
        axis: Option<usize>,
    },
    /// lo ≤ x ≤ hi of an eliminated variable.
    Bound {
        /// Variable index.
        variable: usize,
    },
}

/// The objective.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Objective {
    /// Σ M_D over the isolators, kg.
    MinIsolatorMass,
    /// Worst η at nΩ over the rpm band (maximised).
    MaxWorstIsolation {
        /// A system's axis.
        axis: Option<usize>,
    },
    /// Peak |T| at the isolation-system resonance.
    MinPeakTransmissibility {
        /// A system's axis.
        axis: Option<usize>,
    },
}

/// Optimiser settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DesignOptions {
    /// Multi-start count (the file's design is the first).
    pub starts: usize,
    /// Seed of the further starts.
    pub seed: u64,
    /// Nelder–Mead iterations per run.
    pub max_iterations: usize,
    /// Augmented-Lagrangian updates.
    pub max_outer: usize,
}

impl Default for DesignOptions {
    fn default() -> Self {
        Self {
            starts: 4,
            seed: 0,
            max_iterations: 400,
            max_outer: 20,
        }
    }
}

/// A validated design problem.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The model with its parameters (and the design file's rotor if it had none).
    pub space: ParameterSpace,
    /// The variables.
    pub variables: Vec<Variable>,
    /// The constraints, in the file's order (bounds of eliminated variables last).
    pub constraints: Vec<Constraint>,
    /// The objective.
    pub objective: Objective,
    /// The rotor speeds of the band, rpm.
    pub band_rpm: Vec<f64>,
    /// Optimiser settings.
    pub options: DesignOptions,
    /// (isolator name, parameter index of its m_d, target Hz) solved by Eq. 2/5.
    eliminations: Vec<(Option<String>, usize, f64)>,
}

fn int(v: &Option<toml::Spanned<i64>>, key: &str, lo: i64, hi: i64, default: i64) -> Result<i64> {
    match v {
        None => Ok(default),
        Some(s) if (lo..=hi).contains(s.get_ref()) => Ok(*s.get_ref()),
        Some(s) => Err(at(s, key, format!("must be an integer from {lo} to {hi}"))),
    }
}

fn positive(v: &Option<toml::Spanned<f64>>, key: &str, kind: &str, what: &str) -> Result<f64> {
    match v {
        Some(s) if s.get_ref().is_finite() && *s.get_ref() > 0.0 => Ok(*s.get_ref()),
        Some(s) => Err(at(s, key, format!("{what} must be finite and above 0"))),
        None => Err(Error::Parse {
            message: format!("`{key}`: a `{kind}` requirement needs `{key}` ({what})"),
            span: None,
        }),
    }
}

fn isolator_names(model: &Model) -> Vec<Option<String>> {
    match &model.kind {
        Kind::Rig(_) => vec![None],
        Kind::System(s) => s
            .isolators
            .iter()
            .filter(|i| matches!(i.link, Link::Isolator(_)))
            .map(|i| Some(i.name.clone()))
            .collect(),
        Kind::Generic => vec![],
    }
}

fn isolators(model: &Model) -> Vec<(Option<String>, &Isolator)> {
    match &model.kind {
        Kind::Rig(r) => vec![(None, &r.isolator)],
        Kind::System(s) => s
            .isolators
            .iter()
            .filter_map(|i| match &i.link {
                Link::Isolator(iso) => Some((Some(i.name.clone()), iso)),
                _ => None,
            })
            .collect(),
        Kind::Generic => vec![],
    }
}

fn m_d_path(name: &Option<String>) -> String {
    name.as_ref()
        .map_or("isolator.m_d".into(), |n| format!("isolator.{n}.m_d"))
}

impl Problem {
    /// Validates a design file against a model file's parameters. `options` overrides the
    /// file's `[optimiser]` where given (`starts`, `seed` from the command line).
    pub fn new(
        file: &DesignFile,
        space: ParameterSpace,
        starts: Option<usize>,
        seed: Option<u64>,
    ) -> Result<Problem> {
        let space = match file.rotor() {
            Some((b, rpm)) => space.with_rotor_if_missing(b, rpm).map_err(|e| {
                at(
                    file.rotor.as_ref().expect("rotor given"),
                    "rotor",
                    e.to_string(),
                )
            })?,
            None => space,
        };
        let model = space.base().clone();
        if matches!(model.kind, Kind::Generic) {
            return Err(at(
                &file.objective,
                "objective",
                "a design needs a rig or system file with isolators; this model is generic",
            ));
        }
        let system = matches!(model.kind, Kind::System(_));
        let axis_of = |a: &Option<toml::Spanned<String>>, key: &str| -> Result<Option<usize>> {
            if !system {
                if let Some(a) = a {
                    return Err(at(
                        a,
                        key,
                        "an axis belongs to a system file, not a rig file",
                    ));
                }
                return Ok(None);
            }
            match a {
                None => Ok(Some(2)),
                Some(s) => AXES
                    .iter()
                    .position(|x| *x == s.get_ref().as_str())
                    .map(Some)
                    .ok_or_else(|| {
                        at(
                            s,
                            key,
                            format!("unknown axis `{}`; valid: {}", s.get_ref(), AXES.join(", ")),
                        )
                    }),
            }
        };
        let needs_rotor = |v: &toml::Spanned<String>, key: &str| -> Result<()> {
            if model.rotor.is_none() {
                return Err(at(v, key, "this needs a rotor: the model file has no `[rotor]`; give one in the design file (`[rotor]` blades, rpm)"));
            }
            Ok(())
        };
        let objective = match file.objective.get_ref().as_str() {
            "min_isolator_mass" => Objective::MinIsolatorMass,
            "max_worst_isolation" => {
                needs_rotor(&file.objective, "objective")?;
                Objective::MaxWorstIsolation {
                    axis: axis_of(&file.axis, "axis")?,
                }
            }
            "min_peak_transmissibility" => Objective::MinPeakTransmissibility {
                axis: axis_of(&file.axis, "axis")?,
            },
            other => {
                return Err(at(
                    &file.objective,
                    "objective",
                    format!(
                        "unknown objective `{other}`; valid: {}",
                        OBJECTIVES.join(", ")
                    ),
                ))
            }
        };
        if objective == Objective::MinIsolatorMass {
            axis_of(&file.axis, "axis")?;
        }
        // Options.
        let o = file.optimiser.as_ref().map(|o| o.get_ref());
        let d = DesignOptions::default();
        let mut options = DesignOptions {
            starts: int(
                &o.and_then(|o| o.starts.clone()),
                "optimiser.starts",
                1,
                MAX_STARTS as i64,
                d.starts as i64,
            )? as usize,
            seed: int(
                &o.and_then(|o| o.seed.clone()),
                "optimiser.seed",
                0,
                i64::MAX,
                0,
            )? as u64,
            max_iterations: int(
                &o.and_then(|o| o.max_iterations.clone()),
                "optimiser.max_iterations",
                10,
                MAX_ITERATIONS as i64,
                d.max_iterations as i64,
            )? as usize,
            max_outer: int(
                &o.and_then(|o| o.max_outer.clone()),
                "optimiser.max_outer",
                1,
                MAX_OUTER as i64,
                d.max_outer as i64,
            )? as usize,
        };
        if let Some(s) = starts {
            if !(1..=MAX_STARTS).contains(&s) {
                return Err(Error::InvalidArgument {
                    what: format!("--starts {s}"),
                    expected: format!("from 1 to {MAX_STARTS}"),
                });
            }
            options.starts = s;
        }
        if let Some(s) = seed {
            options.seed = s;
        }
        // Band.
        let band_rpm = match (&file.band, &model.rotor) {
            (Some(b), _) => {
                let b = b.get_ref();
                let (lo, hi) = (*b.from_rpm.get_ref(), *b.to_rpm.get_ref());
                if !(lo.is_finite() && lo > 0.0) {
                    return Err(at(
                        &b.from_rpm,
                        "band.from_rpm",
                        "must be finite and above 0 rpm",
                    ));
                }
                if !(hi.is_finite() && hi >= lo) {
                    return Err(at(
                        &b.to_rpm,
                        "band.to_rpm",
                        format!("must be finite and at least from_rpm = {lo}"),
                    ));
                }
                let n = int(&b.points, "band.points", 2, 1000, 21)? as usize;
                (0..n)
                    .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
                    .collect()
            }
            (None, Some(r)) => {
                let o = MetricOptions::default();
                let n = 21;
                (0..n)
                    .map(|k| {
                        r.rpm
                            * (o.rpm_band.0
                                + (o.rpm_band.1 - o.rpm_band.0) * k as f64 / (n - 1) as f64)
                    })
                    .collect()
            }
            (None, None) => vec![],
        };
        // Variables.
        let raw_vars = file.variable.as_deref().unwrap_or_default();
        if raw_vars.is_empty() {
            return Err(at(
                &file.objective,
                "variable",
                "give at least one `[[variable]]` (path, lower, upper)",
            ));
        }
        let mut variables: Vec<Variable> = Vec::new();
        for (k, v) in raw_vars.iter().enumerate() {
            let v = v.get_ref();
            let key = |s: &str| format!("variable[{}].{s}", k + 1);
            let path = v.path.get_ref().clone();
            let indices: Vec<usize> = if let Some(rest) = path.strip_prefix("isolator.*.") {
                if !system {
                    return Err(at(&v.path, &key("path"), "`isolator.*.KEY` (all isolators alike) belongs to a system file; a rig file's isolator is `isolator.KEY`"));
                }
                let idx: Vec<usize> = isolator_names(&model)
                    .iter()
                    .filter_map(|n| {
                        space
                            .index(&format!("isolator.{}.{rest}", n.as_deref().unwrap_or("")))
                            .ok()
                    })
                    .collect();
                if idx.is_empty() {
                    let e = space.index(&format!(
                        "isolator.{}.{rest}",
                        isolator_names(&model)
                            .first()
                            .cloned()
                            .flatten()
                            .unwrap_or_default()
                    ));
                    return Err(at(
                        &v.path,
                        &key("path"),
                        e.err()
                            .map_or("no isolator writes this key".into(), |e| e.to_string()),
                    ));
                }
                idx
            } else {
                vec![space
                    .index(&path)
                    .map_err(|e| at(&v.path, &key("path"), e))?]
            };
            if path == "rotor.rpm" {
                return Err(at(
                    &v.path,
                    &key("path"),
                    "the rotor speed is a requirement's datum, not a design variable",
                ));
            }
            for other in &variables {
                if other.indices.iter().any(|i| indices.contains(i)) {
                    return Err(at(
                        &v.path,
                        &key("path"),
                        format!("drives a parameter that `{}` already drives", other.path),
                    ));
                }
            }
            let (lo, hi) = (*v.lower.get_ref(), *v.upper.get_ref());
            if !lo.is_finite() {
                return Err(at(&v.lower, &key("lower"), "must be finite"));
            }
            if !(hi.is_finite() && hi > lo) {
                return Err(at(
                    &v.upper,
                    &key("upper"),
                    format!("must be finite and above lower = {lo}"),
                ));
            }
            let log = match v.scale.as_ref().map(|s| (s, s.get_ref().as_str())) {
                None | Some((_, "log")) => true,
                Some((_, "linear")) => false,
                Some((s, other)) => {
                    return Err(at(
                        s,
                        &key("scale"),
                        format!("unknown scale `{other}`; valid: log, linear"),
                    ))
                }
            };
            if log && lo <= 0.0 {
                return Err(at(
                    &v.lower,
                    &key("lower"),
                    "a log-scaled variable needs lower > 0 (or scale = \"linear\")",
                ));
            }
            // Both bounds must describe a model the file could: the physical ranges and the
            // model's own checks (Q > 1, ...).
            for (b, s, name) in [(lo, &v.lower, "lower"), (hi, &v.upper, "upper")] {
                let changes: Vec<(usize, f64)> = indices.iter().map(|&i| (i, b)).collect();
                if let Err(e) = space.model_with(&changes) {
                    return Err(at(
                        s,
                        &key(name),
                        format!("the model at this bound is not valid: {e}"),
                    ));
                }
            }
            variables.push(Variable {
                path,
                unit: space.parameters()[indices[0]].unit.to_string(),
                indices,
                lower: lo,
                upper: hi,
                log,
                eliminated: false,
            });
        }
        // Requirements.
        let mut constraints = Vec::new();
        let mut eliminations = Vec::new();
        for (k, r) in file.requirement.iter().flatten().enumerate() {
            let r = r.get_ref();
            let key = |s: &str| format!("requirement[{}].{s}", k + 1);
            let kind = r.kind.get_ref().as_str();
            let allowed: &[&str] = match kind {
                "antiresonance" => &["target_hz", "tolerance_hz", "isolator"],
                "resonance_below" => &["fraction", "axis"],
                "static_deflection" => &["load_n", "max_mm"],
                "stroke" => &["max_mm_per_kn"],
                "pressure" => &["max_bar_per_kn"],
                "isolation" => &["min", "axis"],
                other => {
                    return Err(at(
                        &r.kind,
                        &key("kind"),
                        format!(
                            "unknown requirement kind `{other}`; valid: {}",
                            REQUIREMENT_KINDS.join(", ")
                        ),
                    ))
                }
            };
            let given = [
                ("target_hz", r.target_hz.is_some()),
                ("tolerance_hz", r.tolerance_hz.is_some()),
                ("isolator", r.isolator.is_some()),
                ("fraction", r.fraction.is_some()),
                ("axis", r.axis.is_some()),
                ("load_n", r.load_n.is_some()),
                ("max_mm", r.max_mm.is_some()),
                ("max_mm_per_kn", r.max_mm_per_kn.is_some()),
                ("max_bar_per_kn", r.max_bar_per_kn.is_some()),
                ("min", r.min.is_some()),
            ];
            for (name, present) in given {
                if present && !allowed.contains(&name) {
                    return Err(at(
                        &r.kind,
                        &key(name),
                        format!(
                            "`{name}` does not belong to a `{kind}` requirement; its keys: {}",
                            allowed.join(", ")
                        ),
                    ));
                }
            }
            let p = |v: &Option<toml::Spanned<f64>>, n: &str, what: &str| {
                positive(v, &key(n), kind, what).map_err(|e| match e {
                    Error::Parse {
                        message,
                        span: None,
                    } => Error::Parse {
                        message,
                        span: Some(r.kind.span()),
                    },
                    e => e,
                })
            };
            match kind {
                "antiresonance" => {
                    let target_hz = p(&r.target_hz, "target_hz", "the target frequency, Hz")?;
                    let tolerance_hz = match &r.tolerance_hz {
                        None => 0.01,
                        Some(_) => p(&r.tolerance_hz, "tolerance_hz", "the tolerance, Hz")?,
                    };
                    let names = isolator_names(&model);
                    let which: Vec<Option<String>> = match (&r.isolator, system) {
                        (Some(s), false) => {
                            return Err(at(
                                s,
                                &key("isolator"),
                                "a rig file has one isolator: leave `isolator` out",
                            ))
                        }
                        (Some(s), true) => {
                            let n = Some(s.get_ref().clone());
                            if !names.contains(&n) {
                                return Err(at(
                                    s,
                                    &key("isolator"),
                                    format!(
                                        "unknown isolator `{}`; valid: {}",
                                        s.get_ref(),
                                        names
                                            .iter()
                                            .flatten()
                                            .cloned()
                                            .collect::<Vec<_>>()
                                            .join(", ")
                                    ),
                                ));
                            }
                            vec![n]
                        }
                        (None, _) => names,
                    };
                    for name in which {
                        let idx = space.index(&m_d_path(&name)).ok();
                        let var =
                            idx.and_then(|i| variables.iter().position(|v| v.indices.contains(&i)));
                        // The first target of an isolator fixes its M_D (Eq. 2/5 less the
                        // stages' dynamic mass); a further target (two-frequency isolation)
                        // is a constraint on the zero nearest it, met by the other variables.
                        let first = !eliminations
                            .iter()
                            .any(|e: &(Option<String>, usize, f64)| e.0 == name);
                        let eliminated = var.is_some() && first;
                        if let (Some(i), Some(_), true) = (idx, var, first) {
                            eliminations.push((name.clone(), i, target_hz));
                        }
                        constraints.push(Constraint::Antiresonance {
                            isolator: name,
                            target_hz,
                            tolerance_hz,
                            eliminated,
                        });
                    }
                }
                "resonance_below" => {
                    needs_rotor(&r.kind, &key("kind"))?;
                    let fraction = p(&r.fraction, "fraction", "the fraction of nΩ")?;
                    constraints.push(Constraint::ResonanceBelow {
                        fraction,
                        axis: axis_of(&r.axis, &key("axis"))?,
                    });
                }
                "static_deflection" => constraints.push(Constraint::StaticDeflection {
                    load_n: p(
                        &r.load_n,
                        "load_n",
                        "the static load each isolator carries, N",
                    )?,
                    max_mm: p(&r.max_mm, "max_mm", "the deflection limit, mm")?,
                }),
                "stroke" | "pressure" => {
                    needs_rotor(&r.kind, &key("kind"))?;
                    let hydraulic = matches!(&model.kind, Kind::Rig(rm) if matches!(rm.isolator, Isolator::Hydraulic(_)));
                    if system || (kind == "pressure" && !hydraulic) {
                        return Err(at(
                            &r.kind,
                            &key("kind"),
                            format!(
                                "a `{kind}` requirement needs a {}rig file",
                                if kind == "pressure" { "hydraulic " } else { "" }
                            ),
                        ));
                    }
                    constraints.push(if kind == "stroke" {
                        Constraint::Stroke {
                            max_mm_per_kn: p(
                                &r.max_mm_per_kn,
                                "max_mm_per_kn",
                                "the stroke limit, mm/kN",
                            )?,
                        }
                    } else {
                        Constraint::Pressure {
                            max_bar_per_kn: p(
                                &r.max_bar_per_kn,
                                "max_bar_per_kn",
                                "the pressure limit, bar/kN",
                            )?,
                        }
                    });
                }
                _ => {
                    needs_rotor(&r.kind, &key("kind"))?;
                    let min = p(&r.min, "min", "the least isolation efficiency, 0 < min < 1")?;
                    if min >= 1.0 {
                        return Err(at(r.min.as_ref().expect("given"), &key("min"), "the isolation efficiency η = 1 − |T|/|T_rigid| is below 1; give 0 < min < 1"));
                    }
                    constraints.push(Constraint::Isolation {
                        min,
                        axis: axis_of(&r.axis, &key("axis"))?,
                    });
                }
            }
        }
        // Eliminated variables: every parameter they drive must be solved.
        let solved: Vec<usize> = eliminations.iter().map(|e| e.1).collect();
        for (j, v) in variables.iter_mut().enumerate() {
            let n = v.indices.iter().filter(|i| solved.contains(i)).count();
            if n == 0 {
                continue;
            }
            if n != v.indices.len() {
                let s = &raw_vars[j].get_ref().path;
                return Err(at(s, &format!("variable[{}].path", j + 1), "drives the pendulum mass of isolators with and without an antiresonance target; split it into one variable per isolator"));
            }
            v.eliminated = true;
            constraints.push(Constraint::Bound { variable: j });
        }
        Ok(Problem {
            space,
            variables,
            constraints,
            objective,
            band_rpm,
            options,
            eliminations,
        })
    }

    /// The constraint's name, unit and scale (normalisation) as text.
    fn describe(&self, c: &Constraint) -> (String, &'static str, String) {
        let nomega = self
            .space
            .base()
            .rotor
            .as_ref()
            .map_or(0.0, |r| r.blade_passage_hz());
        let ax = |a: &Option<usize>| a.map_or(String::new(), |j| format!(".{}", AXES[j]));
        match c {
            Constraint::Antiresonance {
                isolator,
                target_hz,
                tolerance_hz,
                ..
            } => (
                format!(
                    "antiresonance{}",
                    isolator.as_ref().map_or(String::new(), |n| format!(".{n}"))
                ),
                "Hz",
                format!("= {target_hz} ± {tolerance_hz}"),
            ),
            Constraint::ResonanceBelow { fraction, axis } => (
                format!("resonance{}", ax(axis)),
                "Hz",
                format!("≤ {fraction}·nΩ = {:.4}", fraction * nomega),
            ),
            Constraint::StaticDeflection { load_n, max_mm } => (
                format!("static_deflection@{load_n}N"),
                "mm",
                format!("≤ {max_mm}"),
            ),
            Constraint::Stroke { max_mm_per_kn } => {
                ("stroke".into(), "mm/kN", format!("≤ {max_mm_per_kn}"))
            }
            Constraint::Pressure { max_bar_per_kn } => {
                ("pressure".into(), "bar/kN", format!("≤ {max_bar_per_kn}"))
            }
            Constraint::Isolation { min, axis } => (
                format!("worst_isolation{}", ax(axis)),
                "1",
                format!(
                    "≥ {min} over {:.1}–{:.1} rpm",
                    self.band_rpm.first().unwrap_or(&0.0),
                    self.band_rpm.last().unwrap_or(&0.0)
                ),
            ),
            Constraint::Bound { variable } => {
                let v = &self.variables[*variable];
                (
                    format!("bounds of {}", v.path),
                    "",
                    format!("in [{}, {}]", v.lower, v.upper),
                )
            }
        }
    }

    /// The parameter changes (index, value) of a point x (variables' values), with the
    /// eliminated pendulum masses solved. Returns the model too.
    pub fn changes_at(&self, x: &[f64]) -> Result<(Vec<(usize, f64)>, Model)> {
        let mut changes: Vec<(usize, f64)> = Vec::new();
        for (v, &xv) in self.variables.iter().zip(x) {
            if !v.eliminated {
                changes.extend(v.indices.iter().map(|&i| (i, xv)));
            }
        }
        if self.eliminations.is_empty() {
            let m = self.space.model_with(&changes)?;
            return Ok((changes, m));
        }
        let m = self.space.model_with(&changes)?;
        let isos = isolators(&m);
        for (name, idx, target) in &self.eliminations {
            let iso = isos
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, i)| *i)
                .ok_or_else(|| Error::NoTuning {
                    reason: "isolator not found".into(),
                })?;
            // Eq. 2/5 less the stages' dynamic mass at the target (two-frequency isolators).
            let md = crate::tuning::pendulum_mass_for(iso, *target)?.exact_kg;
            // Outside the physical range the model build below says so.
            changes.push((*idx, md));
        }
        let m = self.space.model_with(&changes)?;
        Ok((changes, m))
    }

    /// Each constraint's value and margin (≥ 0 met) at a model; `skip_eliminated` leaves
    /// equalities met by construction at their target (during the search).
    fn evaluate_constraints(
        &self,
        model: &Model,
        changes: &[(usize, f64)],
        skip_eliminated: bool,
    ) -> Result<Vec<(f64, f64, f64)>> {
        let nomega = model.rotor.as_ref().map_or(0.0, |r| r.blade_passage_hz());
        let opts = MetricOptions::default();
        // The model's zeros, found once for all its antiresonance requirements.
        let mut tunings: Option<Vec<crate::tuning::IsolatorTuning>> = None;
        let mut out = Vec::with_capacity(self.constraints.len());
        for c in &self.constraints {
            // (value, margin, scale)
            let v = match c {
                Constraint::Antiresonance {
                    isolator,
                    target_hz,
                    tolerance_hz,
                    eliminated,
                } => {
                    let f = if *eliminated && skip_eliminated {
                        *target_hz
                    } else {
                        {
                            if tunings.is_none() {
                                tunings = Some(crate::tuning::tune(model, None)?);
                            }
                            let t = tunings.as_deref().expect("set above");
                            nearest_undamped_zero_hz(t, isolator.as_deref(), *target_hz)?
                        }
                    };
                    (f, tolerance_hz - (f - target_hz).abs(), *target_hz)
                }
                Constraint::ResonanceBelow { fraction, axis } => {
                    let f = evaluate(model, &[Metric::ResonanceHz { axis: *axis }], &opts)?[0];
                    (f, fraction * nomega - f, fraction * nomega)
                }
                Constraint::StaticDeflection { load_n, max_mm } => {
                    let d = isolators(model)
                        .iter()
                        .map(|(_, i)| 1e3 * load_n / i.k_tot())
                        .fold(0.0, f64::max);
                    (d, max_mm - d, *max_mm)
                }
                Constraint::Stroke { max_mm_per_kn } => {
                    let s = evaluate(model, &[Metric::StrokeMmPerKn], &opts)?[0];
                    (s, max_mm_per_kn - s, *max_mm_per_kn)
                }
                Constraint::Pressure { max_bar_per_kn } => {
                    let s = evaluate(model, &[Metric::PressureBarPerKn], &opts)?[0];
                    (s, max_bar_per_kn - s, *max_bar_per_kn)
                }
                Constraint::Isolation { min, axis } => {
                    let w = self.worst_isolation(model, *axis)?;
                    (w, w - min, *min)
                }
                Constraint::Bound { variable } => {
                    let v = &self.variables[*variable];
                    // The value of the driven parameter closest to a bound (several for
                    // an `isolator.*` variable, each solved for its own isolator).
                    let mut worst = (f64::NAN, f64::INFINITY);
                    for (i, x) in changes {
                        if v.indices.contains(i) {
                            let m = (x - v.lower).min(v.upper - x);
                            if m < worst.1 {
                                worst = (*x, m);
                            }
                        }
                    }
                    (worst.0, worst.1, v.upper - v.lower)
                }
            };
            if !(v.0.is_finite() && v.1.is_finite()) {
                return Err(Error::Untrusted {
                    what: format!("constraint `{}`", self.describe(c).0),
                    condition: format!("it evaluated to {}", v.0),
                });
            }
            out.push(v);
        }
        Ok(out)
    }

    fn worst_isolation(&self, model: &Model, axis: Option<usize>) -> Result<f64> {
        Ok(isolation_over_rpm(model, axis, &self.band_rpm)?
            .into_iter()
            .fold(f64::INFINITY, f64::min))
    }

    /// The objective's value (as reported: kg, η, |T|).
    fn objective_value(&self, model: &Model) -> Result<f64> {
        let opts = MetricOptions::default();
        Ok(match self.objective {
            Objective::MinIsolatorMass => isolators(model)
                .iter()
                .map(|(_, i)| {
                    i.pendulum_mass() + crate::stage::stages_of(i).iter().map(|s| s.m).sum::<f64>()
                })
                .sum(),
            Objective::MaxWorstIsolation { axis } => self.worst_isolation(model, axis)?,
            Objective::MinPeakTransmissibility { axis } => {
                evaluate(model, &[Metric::PeakTransmissibility { axis }], &opts)?[0]
            }
        })
    }

    fn objective_name(&self) -> (String, &'static str, &'static str) {
        match self.objective {
            Objective::MinIsolatorMass => (
                "isolator mass Σ (M_D + stage masses)".into(),
                "kg",
                "minimise",
            ),
            Objective::MaxWorstIsolation { axis } => (
                format!(
                    "worst isolation over the band{}",
                    axis.map_or(String::new(), |j| format!(" ({})", AXES[j]))
                ),
                "1",
                "maximise",
            ),
            Objective::MinPeakTransmissibility { axis } => (
                format!(
                    "peak transmissibility{}",
                    axis.map_or(String::new(), |j| format!(" ({})", AXES[j]))
                ),
                "1",
                "minimise",
            ),
        }
    }

    /// Minimised form of the objective: f for minimisation, −f for maximisation.
    fn signed(&self, f: f64) -> f64 {
        match self.objective {
            Objective::MaxWorstIsolation { .. } => -f,
            _ => f,
        }
    }

    /// The file's design as variable values (a variable driving several keys: the first).
    pub fn base_x(&self) -> Vec<f64> {
        self.variables
            .iter()
            .map(|v| self.space.parameters()[v.indices[0]].value)
            .collect()
    }
}

/// One parameter before and after.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParameterChange {
    /// The parameter's path in the model file.
    pub path: String,
    /// SI unit.
    pub unit: String,
    /// The file's value.
    pub before: f64,
    /// The designed value.
    pub after: f64,
    /// The variable that sets it.
    pub variable: String,
    /// `lower`, `upper`, or none.
    pub at_bound: Option<String>,
    /// Solved from Eq. 2/5 for the target.
    pub eliminated: bool,
}

/// One constraint before and after.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConstraintReport {
    /// Its name.
    pub name: String,
    /// The value's unit.
    pub unit: String,
    /// The requirement, as text.
    pub requirement: String,
    /// The file's design (None: it could not be evaluated there).
    pub before: Option<f64>,
    /// Margin of the file's design (≥ 0 met).
    pub margin_before: Option<f64>,
    /// The designed value.
    pub after: f64,
    /// Margin of the design (≥ 0 met), in the value's unit.
    pub margin: f64,
    /// Whether it is met.
    pub met: bool,
    /// Whether it is active (margin within 1e-4 of its scale; an equality always is).
    pub active: bool,
    /// The best margin any evaluated design reached on it.
    pub best_margin_found: f64,
}

/// The outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Status {
    /// Converged to a feasible design.
    Converged,
    /// The best start is feasible, but the optimiser's tests were not met: not an answer.
    NotConverged {
        /// Why.
        reason: String,
    },
    /// No start met every requirement.
    Infeasible {
        /// The requirement that cannot be met.
        constraint: String,
        /// The best margin any evaluated design reached on it.
        best_margin: f64,
        /// Its unit.
        unit: String,
    },
}

/// The result of a design run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignResult {
    /// Converged, not converged or infeasible.
    pub status: Status,
    /// The objective: what, unit, sense.
    pub objective: String,
    /// Its unit.
    pub objective_unit: String,
    /// `minimise` or `maximise`.
    pub sense: String,
    /// The file's design's objective (None: not evaluable).
    pub objective_before: Option<f64>,
    /// The design's objective.
    pub objective_after: f64,
    /// Every parameter the design sets.
    pub parameters: Vec<ParameterChange>,
    /// Every constraint.
    pub constraints: Vec<ConstraintReport>,
    /// Nelder–Mead iterations, all starts.
    pub iterations: usize,
    /// Augmented-Lagrangian updates of the best start.
    pub outer_iterations: usize,
    /// Design evaluations, all starts.
    pub evaluations: usize,
    /// Evaluations at which the model could not be built or evaluated.
    pub failed_evaluations: usize,
    /// Starts run; the best start (0: the file's design).
    pub starts: usize,
    /// Index of the start that won.
    pub best_start: usize,
    /// The seed.
    pub seed: u64,
    /// The variables as designed.
    pub variables: Vec<Variable>,
    /// (parameter index, value) to write: not serialised.
    #[serde(skip)]
    pub changes: Vec<(usize, f64)>,
}

impl DesignResult {
    /// Whether the result is an answer (converged and feasible).
    pub fn converged(&self) -> bool {
        self.status == Status::Converged
    }
}

struct Eval<'a> {
    p: &'a Problem,
    lambda: Vec<f64>,
    rho: f64,
    f_scale: f64,
    evaluations: RefCell<usize>,
    failed: RefCell<usize>,
    best_margin: RefCell<Vec<f64>>,
}

/// Normalised (objective, constraints g ≤ 0) at variable values x.
fn point(p: &Problem, x: &[f64]) -> Result<(f64, Vec<f64>, Vec<f64>)> {
    let (changes, model) = p.changes_at(x)?;
    let cs = p.evaluate_constraints(&model, &changes, true)?;
    let f = p.signed(p.objective_value(&model)?);
    let g: Vec<f64> = cs.iter().map(|c| -c.1 / c.2).collect();
    let margins = cs.iter().map(|c| c.1).collect();
    Ok((f, g, margins))
}

const WALL: f64 = 1e10;

impl Eval<'_> {
    fn x_of(&self, u: &[f64]) -> Vec<f64> {
        self.p
            .variables
            .iter()
            .zip(u)
            .map(|(v, &u)| v.to_x(u))
            .collect()
    }

    fn phi(&self, u: &[f64]) -> f64 {
        *self.evaluations.borrow_mut() += 1;
        let outside: f64 = u.iter().map(|&u| (u - u.clamp(0.0, 1.0)).powi(2)).sum();
        let x = self.x_of(u);
        match point(self.p, &x) {
            Ok((f, g, margins)) => {
                let mut b = self.best_margin.borrow_mut();
                for (b, m) in b.iter_mut().zip(&margins) {
                    *b = b.max(*m);
                }
                let pen: f64 = g
                    .iter()
                    .zip(&self.lambda)
                    .map(|(g, l)| (g + l / self.rho).max(0.0).powi(2) - (l / self.rho).powi(2))
                    .sum();
                f / self.f_scale + 0.5 * self.rho * pen + 1e3 * outside
            }
            Err(_) => {
                *self.failed.borrow_mut() += 1;
                WALL + outside
            }
        }
    }
}

struct Cost<'a, 'b>(&'a Eval<'b>);

impl argmin::core::CostFunction for Cost<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> std::result::Result<f64, argmin::core::Error> {
        Ok(self.0.phi(u))
    }
}

struct StartResult {
    u: Vec<f64>,
    f: f64,
    violation: f64,
    converged: bool,
    reason: String,
    iterations: usize,
    outer: usize,
}

fn nelder_mead(
    e: &Eval,
    u0: &[f64],
    step: f64,
    max_iter: usize,
) -> Result<(Vec<f64>, bool, usize)> {
    use argmin::core::{Executor, State, TerminationReason, TerminationStatus};
    use argmin::solver::neldermead::NelderMead;
    let mut simplex = vec![u0.to_vec()];
    for (j, &uj) in u0.iter().enumerate() {
        let mut v = u0.to_vec();
        v[j] += if uj > 0.5 { -step } else { step };
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-12)
        .map_err(|e| Error::Untrusted {
            what: "the Nelder–Mead set-up".into(),
            condition: e.to_string(),
        })?;
    let r = Executor::new(Cost(e), solver)
        .configure(|s| s.max_iters(max_iter as u64))
        .run()
        .map_err(|e| Error::Untrusted {
            what: "the Nelder–Mead run".into(),
            condition: e.to_string(),
        })?;
    let st = r.state();
    let best = st.get_best_param().cloned().unwrap_or_else(|| u0.to_vec());
    let converged = matches!(
        st.get_termination_status(),
        TerminationStatus::Terminated(TerminationReason::SolverConverged)
    );
    Ok((best, converged, st.get_iter() as usize))
}

fn run_start(p: &Problem, u0: Vec<f64>, counters: &Eval) -> Result<StartResult> {
    let m = p.constraints.len();
    let x0: Vec<f64> = p
        .variables
        .iter()
        .zip(&u0)
        .map(|(v, &u)| v.to_x(u))
        .collect();
    let f_scale = match point(p, &x0) {
        Ok((f, _, _)) if f.abs() > 1e-12 => f.abs(),
        _ => 1.0,
    };
    let mut e = Eval {
        p,
        lambda: vec![0.0; m],
        rho: 10.0,
        f_scale,
        evaluations: RefCell::new(0),
        failed: RefCell::new(0),
        best_margin: RefCell::new(counters.best_margin.borrow().clone()),
    };
    let mut u = u0;
    let mut last_f = f64::INFINITY;
    let mut last_v = f64::INFINITY;
    let mut iterations = 0;
    let mut result = None;
    for outer in 0..p.options.max_outer {
        let step = (0.1 * 0.5f64.powi(outer as i32)).max(1e-3);
        let (nu, nm_converged, it) = nelder_mead(&e, &u, step, p.options.max_iterations)?;
        iterations += it;
        u = nu.iter().map(|u| u.clamp(0.0, 1.0)).collect();
        let x = e.x_of(&u);
        let (f, g) = match point(p, &x) {
            Ok((f, g, _)) => (f, g),
            Err(err) => {
                result = Some(StartResult {
                    u: u.clone(),
                    f: f64::INFINITY,
                    violation: f64::INFINITY,
                    converged: false,
                    reason: format!("the design could not be evaluated: {err}"),
                    iterations,
                    outer: outer + 1,
                });
                break;
            }
        };
        let violation = g.iter().fold(0.0f64, |a, &g| a.max(g));
        let fn_ = f / f_scale;
        let stable = (fn_ - last_f).abs() <= 1e-7 * (1.0 + fn_.abs());
        if violation <= FEASIBILITY_TOLERANCE && stable && nm_converged {
            result = Some(StartResult {
                u: u.clone(),
                f,
                violation,
                converged: true,
                reason: String::new(),
                iterations,
                outer: outer + 1,
            });
            break;
        }
        for (l, g) in e.lambda.iter_mut().zip(&g) {
            *l = (*l + e.rho * g).max(0.0);
        }
        if violation > FEASIBILITY_TOLERANCE && violation > 0.25 * last_v {
            e.rho = (e.rho * 10.0).min(1e8);
        }
        last_f = fn_;
        last_v = violation;
        result = Some(StartResult {
            u: u.clone(),
            f,
            violation,
            converged: false,
            reason: if violation > FEASIBILITY_TOLERANCE {
                format!("a requirement is still violated by {violation:.3e} of its scale after {} multiplier updates", outer + 1)
            } else if !nm_converged {
                format!(
                    "Nelder–Mead reached its {} iterations without meeting its tolerance",
                    p.options.max_iterations
                )
            } else {
                format!(
                    "the objective still changed after {} multiplier updates",
                    outer + 1
                )
            },
            iterations,
            outer: outer + 1,
        });
    }
    *counters.evaluations.borrow_mut() += *e.evaluations.borrow();
    *counters.failed.borrow_mut() += *e.failed.borrow();
    *counters.best_margin.borrow_mut() = e.best_margin.borrow().clone();
    Ok(result.expect("max_outer >= 1"))
}

/// Runs the design: multi-start augmented Lagrangian around Nelder–Mead. `progress(k)` is
/// called after start k.
pub fn design(p: &Problem, progress: &dyn Fn(usize)) -> Result<DesignResult> {
    let n = p.variables.len();
    let m = p.constraints.len();
    let counters = Eval {
        p,
        lambda: vec![],
        rho: 1.0,
        f_scale: 1.0,
        evaluations: RefCell::new(0),
        failed: RefCell::new(0),
        best_margin: RefCell::new(vec![f64::NEG_INFINITY; m]),
    };
    let mut rng = ChaCha12Rng::seed_from_u64(p.options.seed);
    let base: Vec<f64> = p
        .variables
        .iter()
        .zip(p.base_x())
        .map(|(v, x)| v.to_u(x))
        .collect();
    let mut results = Vec::new();
    let mut iterations = 0;
    for k in 0..p.options.starts {
        let u0: Vec<f64> = if k == 0 {
            base.clone()
        } else {
            (0..n)
                .map(|_| (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
                .collect()
        };
        let r = run_start(p, u0, &counters)?;
        iterations += r.iterations;
        results.push(r);
        progress(k);
    }
    // Best: feasible first, then the lowest objective; among infeasible, the least violation.
    let best = (0..results.len())
        .min_by(|&a, &b| {
            let (ra, rb) = (&results[a], &results[b]);
            let fa = ra.violation <= FEASIBILITY_TOLERANCE;
            let fb = rb.violation <= FEASIBILITY_TOLERANCE;
            fb.cmp(&fa).then(if fa {
                ra.f.total_cmp(&rb.f)
            } else {
                ra.violation.total_cmp(&rb.violation)
            })
        })
        .expect("starts >= 1");
    let r = &results[best];
    let x: Vec<f64> = p
        .variables
        .iter()
        .zip(&r.u)
        .map(|(v, &u)| v.to_x(u))
        .collect();
    let (changes, model) = p.changes_at(&x)?;
    let after = p.evaluate_constraints(&model, &changes, false)?;
    let before_model = p.space.base();
    let before_changes: Vec<(usize, f64)> = p
        .space
        .parameters()
        .iter()
        .enumerate()
        .map(|(i, q)| (i, q.value))
        .collect();
    let before = p
        .evaluate_constraints(before_model, &before_changes, false)
        .ok();
    let best_margin = counters.best_margin.borrow().clone();
    let constraints: Vec<ConstraintReport> = p
        .constraints
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let (name, unit, requirement) = p.describe(c);
            let (value, margin, scale) = after[i];
            let eq = matches!(c, Constraint::Antiresonance { .. });
            ConstraintReport {
                name,
                unit: unit.to_string(),
                requirement,
                before: before.as_ref().map(|b| b[i].0),
                margin_before: before.as_ref().map(|b| b[i].1),
                after: value,
                margin,
                met: margin >= -FEASIBILITY_TOLERANCE * scale,
                active: eq || margin.abs() <= ACTIVE_TOLERANCE * scale,
                best_margin_found: best_margin[i].max(margin),
            }
        })
        .collect();
    let feasible = constraints.iter().all(|c| c.met);
    let status = if !feasible {
        // The requirement that cannot be met: one no evaluated design met, else the most
        // violated at the best design.
        let worst = constraints
            .iter()
            .enumerate()
            .filter(|(_, c)| !c.met)
            .min_by(|a, b| {
                let sa = after[a.0].2;
                let sb = after[b.0].2;
                (a.1.best_margin_found / sa).total_cmp(&(b.1.best_margin_found / sb))
            })
            .expect("an unmet constraint");
        Status::Infeasible {
            constraint: format!("{} {}", worst.1.name, worst.1.requirement),
            best_margin: worst.1.best_margin_found,
            unit: worst.1.unit.clone(),
        }
    } else if !r.converged {
        Status::NotConverged {
            reason: r.reason.clone(),
        }
    } else {
        Status::Converged
    };
    let parameters = changes
        .iter()
        .map(|&(i, v)| {
            let q = &p.space.parameters()[i];
            let var = p
                .variables
                .iter()
                .find(|w| w.indices.contains(&i))
                .expect("driven");
            // Within 1e-6 of the range: the search's resolution on an active bound.
            let tol = 1e-6 * (var.upper - var.lower);
            let at_bound = if !var.eliminated && v <= var.lower + tol {
                Some("lower".to_string())
            } else if !var.eliminated && v >= var.upper - tol {
                Some("upper".to_string())
            } else {
                None
            };
            ParameterChange {
                path: q.path.clone(),
                unit: q.unit.to_string(),
                before: q.value,
                after: v,
                variable: var.path.clone(),
                at_bound,
                eliminated: var.eliminated,
            }
        })
        .collect();
    let (objective, objective_unit, sense) = p.objective_name();
    let evaluations = *counters.evaluations.borrow();
    let failed_evaluations = *counters.failed.borrow();
    Ok(DesignResult {
        status,
        objective,
        objective_unit: objective_unit.into(),
        sense: sense.into(),
        objective_before: p.objective_value(before_model).ok(),
        objective_after: p.objective_value(&model)?,
        parameters,
        constraints,
        iterations,
        outer_iterations: r.outer,
        evaluations,
        failed_evaluations,
        starts: p.options.starts,
        best_start: best,
        seed: p.options.seed,
        variables: p.variables.clone(),
        changes,
    })
}

/// Parses and validates a design file against a model's text and runs it.
pub fn design_from_toml(model_source: &str, design_source: &str) -> Result<DesignResult> {
    let file = DesignFile::from_toml(design_source)?;
    let space = ParameterSpace::from_toml(model_source)?;
    let p = Problem::new(&file, space, None, None)?;
    design(&p, &|_| {})
}

/// The undamped antiresonance of `isolator`'s path nearest `target_hz`, Hz: an isolator with
/// stages has several (two-frequency isolation), and each target is met by its own zero; for a
/// one-zero isolator this is `antiresonance_undamped_hz`.
fn nearest_undamped_zero_hz(
    tunings: &[crate::tuning::IsolatorTuning],
    isolator: Option<&str>,
    target_hz: f64,
) -> Result<f64> {
    let t = tunings
        .iter()
        .find(|t| isolator.is_none_or(|n| t.name == n))
        .ok_or_else(|| Error::InvalidArgument {
            what: format!("isolator `{}`", isolator.unwrap_or("isolator")),
            expected: "an isolator of the model".into(),
        })?;
    t.model_undamped_all_hz()
        .into_iter()
        .min_by(|a, b| (a - target_hz).abs().total_cmp(&(b - target_hz).abs()))
        .ok_or_else(|| Error::NoTuning {
            reason: format!(
                "the model of `{}` has no antiresonance on the transmissibility path",
                t.name
            ),
        })
}
