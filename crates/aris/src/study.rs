//! Design studies over a model file's parameters ([`crate::params`]) and metrics
//! ([`crate::metrics`]).
//!
//! * [`sweep`]: one or two parameters over linear, logarithmic or listed values, full grid;
//!   one row per design with its values and its metrics, or the reason it could not be
//!   evaluated (a singular design is a row, not a failed study and never a NaN).
//!
//! Designs run in parallel (rayon) in chunks; the caller's progress callback is told after
//! each chunk, never per design (a per-item update inside rayon costs more than the work).
//! Rows come back in design order whatever the thread count.

use rayon::prelude::*;

use crate::config::{damping_from_ratio, Kind, PhysicalRange};
use crate::error::{Error, Result};
use crate::frf::batch::{DenseSink, PoleResidue};
use crate::frf::{FrfOptions, FrfPlan, Method, C64};
use crate::isolator::Isolator;
use crate::metrics::{evaluate, Metric, MetricOptions};
use crate::params::ParameterSpace;
use crate::rig::Rig;

/// How an axis' values are spaced.
#[derive(Debug, Clone, PartialEq)]
pub enum Spacing {
    /// `points` values from `from` to `to` inclusive, evenly spaced.
    Linear {
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// Count (≥ 2).
        points: usize,
    },
    /// The same, evenly spaced in ln (both ends > 0).
    Log {
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// Count (≥ 2).
        points: usize,
    },
    /// The values as given.
    List(Vec<f64>),
}

/// Largest number of values on one axis and of designs in one study.
pub const MAX_DESIGNS: usize = 10_000_000;

impl Spacing {
    /// The values.
    pub fn values(&self) -> Result<Vec<f64>> {
        let bad = |expected: &str| Error::InvalidArgument {
            what: format!("{self:?}"),
            expected: expected.into(),
        };
        let v: Vec<f64> = match *self {
            Spacing::Linear { from, to, points } | Spacing::Log { from, to, points } => {
                if !(2..=MAX_DESIGNS).contains(&points) {
                    return Err(bad(&format!("from 2 to {MAX_DESIGNS} points")));
                }
                if !(from.is_finite() && to.is_finite()) || from == to {
                    return Err(bad("two different finite ends"));
                }
                let log = matches!(self, Spacing::Log { .. });
                if log && !(from > 0.0 && to > 0.0) {
                    return Err(bad("ends above 0 for a logarithmic spacing"));
                }
                let (a, b) = if log {
                    (from.ln(), to.ln())
                } else {
                    (from, to)
                };
                (0..points)
                    .map(|k| {
                        // The ends exactly as given.
                        if k == 0 {
                            return from;
                        }
                        if k == points - 1 {
                            return to;
                        }
                        let x = a + (b - a) * k as f64 / (points - 1) as f64;
                        if log {
                            x.exp()
                        } else {
                            x
                        }
                    })
                    .collect()
            }
            Spacing::List(ref v) => {
                if v.is_empty() || v.len() > MAX_DESIGNS {
                    return Err(bad(&format!("from 1 to {MAX_DESIGNS} values")));
                }
                if v.iter().any(|x| !x.is_finite()) {
                    return Err(bad("finite values"));
                }
                v.clone()
            }
        };
        Ok(v)
    }
}

/// One swept parameter: its index in the [`ParameterSpace`] and its values.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Axis {
    /// Index of the parameter.
    pub parameter: usize,
    /// Its values.
    pub values: Vec<f64>,
}

/// One design's outcome.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Row {
    /// The design's parameter values, one per axis.
    pub parameters: Vec<f64>,
    /// The metrics in order, or why this design could not be evaluated.
    pub metrics: std::result::Result<Vec<f64>, String>,
}

/// The result of a sweep.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SweepResult {
    /// Parameter paths, one per axis.
    pub parameters: Vec<String>,
    /// Parameter units.
    pub parameter_units: Vec<String>,
    /// Metric names.
    pub metrics: Vec<String>,
    /// Metric units.
    pub metric_units: Vec<String>,
    /// Values per axis (a 2-D grid is row-major: the first axis outer).
    pub axis_values: Vec<Vec<f64>>,
    /// One per design.
    pub rows: Vec<Row>,
}

/// Checks every value of each axis alone, from the base design, through the file's validation:
/// a range that crosses a physical limit (a mass ≤ 0, a ratio ≤ 1) is bad input, named with the
/// value, before any design runs.
pub fn check_axes(space: &ParameterSpace, axes: &[Axis]) -> Result<()> {
    for a in axes {
        let path = &space.parameters()[a.parameter].path;
        for (k, &v) in a.values.iter().enumerate() {
            if let Err(e) = space.model_with(&[(a.parameter, v)]) {
                return Err(Error::InvalidArgument {
                    what: format!(
                        "`{path}` = {v} (value {} of {} of the range)",
                        k + 1,
                        a.values.len()
                    ),
                    expected: format!("a model the file could describe: {e}"),
                });
            }
        }
    }
    Ok(())
}

/// Designs per chunk of work (progress is reported per chunk).
pub fn chunk_size(designs: usize) -> usize {
    (designs / (8 * rayon::current_num_threads().max(1))).clamp(1, 256)
}

/// Evaluates designs `0..n` in parallel chunks; `design(i)` builds the changes of design i.
pub(crate) fn run_designs(
    space: &ParameterSpace,
    n: usize,
    design: &(dyn Fn(usize) -> Vec<(usize, f64)> + Sync),
    metrics: &[Metric],
    options: &MetricOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Vec<std::result::Result<Vec<f64>, String>> {
    let chunk = chunk_size(n);
    let starts: Vec<usize> = (0..n).step_by(chunk).collect();
    starts
        .par_iter()
        .map(|&s| {
            let out: Vec<_> = (s..(s + chunk).min(n))
                .map(|i| {
                    space
                        .model_with(&design(i))
                        .and_then(|m| evaluate(&m, metrics, options))
                        .map_err(|e| e.to_string())
                })
                .collect();
            progress(out.len());
            out
        })
        .collect::<Vec<_>>()
        .into_iter()
        .flatten()
        .collect()
}

/// One channel's frequency response of designs `0..n` over one set of frequencies, each
/// design's curve handed to `each(design, H)` (H: one complex value per frequency, the same
/// as [`crate::frf::frequency_response`] of that design's model gives, bit for bit) and its
/// result kept, so a Monte Carlo over millions of points stores only what the caller keeps
/// (a peak, a value at a harmonic). `output` and `input` name the channel and the input as
/// in the model file (`transmissibility`, `f_r`); `method` is the engine's path choice
/// ([`Method::Auto`] gives exactly what `frequency_response` gives; the others agree with it
/// to 1e-9 of the channel's size, as the engine promises). [`Method::Modal`] on a rig file
/// takes the study kernel of [`crate::frf::batch`]: each design's rig and isolator values
/// are set on the file's validated rig (each changed value checked as the file checks it:
/// finite, positive, inside its unit's [`PhysicalRange`], ζ_tot in [0, 1), lever or area
/// ratio above 1; c_D re-derived from ζ_tot by the file's rule), the builders write M, C, K
/// of the one channel straight into a dense sink, and the design is evaluated by
/// pole–residue, checked against a direct solve at three of its frequencies; a design any
/// of this refuses (a value the fast check cannot decide, a changed structure, a failed
/// check) runs the general path above instead, so its result or its error is the file's.
/// Designs run in parallel chunks as
/// [`sweep`]'s; results come back in design order, identical at any thread count; a design
/// the file could not describe, or the engine cannot evaluate, is its error's text.
#[allow(clippy::too_many_arguments)]
pub fn band_responses<R: Send>(
    space: &ParameterSpace,
    n: usize,
    design: &(dyn Fn(usize) -> Vec<(usize, f64)> + Sync),
    output: &str,
    input: &str,
    frequencies_hz: &[f64],
    method: Method,
    each: &(dyn Fn(usize, &[C64]) -> R + Sync),
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<std::result::Result<R, String>>> {
    if n > MAX_DESIGNS {
        return Err(Error::InvalidArgument {
            what: format!("{n} designs"),
            expected: format!("from 0 to {MAX_DESIGNS} designs"),
        });
    }
    let lm = &space.base().linear;
    let pair = (lm.output_index(output)?, lm.input_index(input)?);
    let opts = FrfOptions {
        method,
        parallel: false,
        points_hint: Some(frequencies_hz.len()),
    };
    let template = match method {
        Method::Modal => RigTemplate::new(space, output, input),
        _ => None,
    };
    let omega: Vec<f64> = frequencies_hz
        .iter()
        .map(|f| std::f64::consts::TAU * f)
        .collect();
    let chunk = chunk_size(n);
    let starts: Vec<usize> = (0..n).step_by(chunk).collect();
    Ok(starts
        .par_iter()
        .map(|&s| {
            let mut h = vec![Vec::with_capacity(frequencies_hz.len())];
            let out: Vec<_> = (s..(s + chunk).min(n))
                .map(|i| {
                    let changes = design(i);
                    if let Some(t) = &template {
                        if t.eval(space, &changes, &omega, &mut h[0]).is_some() {
                            return Ok(each(i, &h[0]));
                        }
                    }
                    let m = space.model_with(&changes).map_err(|e| e.to_string())?;
                    FrfPlan::new(&m.linear, &[pair], &opts)
                        .and_then(|p| p.eval_into(frequencies_hz, &mut h))
                        .map_err(|e| e.to_string())?;
                    Ok(each(i, &h[0]))
                })
                .collect();
            progress(out.len());
            out
        })
        .collect::<Vec<_>>()
        .into_iter()
        .flatten()
        .collect())
}

/// A full-grid sweep over one or two axes.
pub fn sweep(
    space: &ParameterSpace,
    axes: &[Axis],
    metrics: &[Metric],
    options: &MetricOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<SweepResult> {
    if axes.is_empty() || axes.len() > 2 {
        return Err(Error::InvalidArgument {
            what: format!("a sweep over {} parameters", axes.len()),
            expected: "one or two parameters".into(),
        });
    }
    if axes.len() == 2 && axes[0].parameter == axes[1].parameter {
        return Err(Error::InvalidArgument {
            what: "a sweep of the same parameter twice".into(),
            expected: "two different parameters".into(),
        });
    }
    if metrics.is_empty() {
        return Err(Error::InvalidArgument {
            what: "a sweep with no metric".into(),
            expected: "at least one metric".into(),
        });
    }
    let n: usize = axes.iter().map(|a| a.values.len()).product();
    if n == 0 || n > MAX_DESIGNS {
        return Err(Error::InvalidArgument {
            what: format!("{n} designs"),
            expected: format!("from 1 to {MAX_DESIGNS} designs"),
        });
    }
    check_axes(space, axes)?;
    let inner = axes.get(1).map_or(1, |a| a.values.len());
    let point = |i: usize| -> Vec<f64> {
        let mut p = vec![axes[0].values[i / inner]];
        if let Some(b) = axes.get(1) {
            p.push(b.values[i % inner]);
        }
        p
    };
    let design = |i: usize| -> Vec<(usize, f64)> {
        axes.iter()
            .zip(point(i))
            .map(|(a, v)| (a.parameter, v))
            .collect()
    };
    let results = run_designs(space, n, &design, metrics, options, progress);
    let base = space.base();
    Ok(SweepResult {
        parameters: axes
            .iter()
            .map(|a| space.parameters()[a.parameter].path.clone())
            .collect(),
        parameter_units: axes
            .iter()
            .map(|a| space.parameters()[a.parameter].unit.to_string())
            .collect(),
        metrics: metrics.iter().map(|m| m.name()).collect(),
        metric_units: metrics.iter().map(|m| m.unit(base)).collect(),
        axis_values: axes.iter().map(|a| a.values.clone()).collect(),
        rows: results
            .into_iter()
            .enumerate()
            .map(|(i, r)| Row {
                parameters: point(i),
                metrics: r,
            })
            .collect(),
    })
}

/// A rig file's validated rig and isolator, on which a design's values are set without
/// rebuilding the model from the file (the Monte Carlo kernel of [`band_responses`]).
struct RigTemplate<'a> {
    rig: &'a Rig,
    isolator: &'a Isolator,
    zeta: Option<f64>,
    coordinates: Vec<String>,
    output: &'a str,
    input: &'a str,
    /// The file's design's upper poles (one per conjugate pair) and their null vectors, the
    /// starts of each design's Newton poles ([`PoleResidue::near`]: the samples of a Monte
    /// Carlo are tolerance perturbations of it); empty when it has a real pole or the kernel
    /// refuses it (then every design takes the eigensolver's path).
    start: Vec<C64>,
    vectors: Vec<[C64; crate::frf::batch::MAX_N]>,
}

/// What a parameter sets on the template.
enum Target<'p> {
    Rig(&'p str),
    Isolator(&'p str),
    Zeta,
}

impl<'a> RigTemplate<'a> {
    fn new(space: &'a ParameterSpace, output: &'a str, input: &'a str) -> Option<Self> {
        let base = space.base();
        let Kind::Rig(r) = &base.kind else {
            return None;
        };
        let coordinates = base.linear.coordinates().to_vec();
        let mut sink = DenseSink::new(&coordinates, input, output);
        let (start, vectors) = match r.rig.build(&mut sink, &r.isolator) {
            Ok(()) => PoleResidue::new(&sink, &[])
                .ok()
                .filter(|pr| pr.poles().1 == 0)
                .map_or_else(Default::default, |pr| {
                    (pr.upper_poles().to_vec(), pr.upper_vectors().to_vec())
                }),
            Err(_) => Default::default(),
        };
        Some(Self {
            rig: &r.rig,
            isolator: &r.isolator,
            zeta: r.zeta_tot,
            coordinates,
            output,
            input,
            start,
            vectors,
        })
    }

    /// The file's check of one value by its unit, where it is decided by the value alone
    /// (finite, positive, inside the unit's range: every rule of `Table::get` accepts such a
    /// value); `false` sends the design to the file's own validation.
    fn value_ok(unit: &str, x: f64) -> bool {
        x.is_finite()
            && x > 0.0
            && PhysicalRange::ALL
                .iter()
                .find(|r| r.unit == unit)
                .is_some_and(|r| (r.min..=r.max).contains(&x))
    }

    /// H of the channel for one design into `h`, or `None` where the general path must run.
    fn eval(
        &self,
        space: &ParameterSpace,
        changes: &[(usize, f64)],
        omega: &[f64],
        h: &mut Vec<C64>,
    ) -> Option<()> {
        let mut targets = Vec::with_capacity(changes.len());
        for &(i, x) in changes {
            let p = space.parameters().get(i)?;
            let t = if let Some(k) = p.path.strip_prefix("rig.") {
                Target::Rig(k)
            } else if p.path == "isolator.zeta_tot" && self.zeta.is_some() {
                Target::Zeta
            } else {
                let k = p.path.strip_prefix("isolator.")?;
                let keys = match self.isolator {
                    Isolator::Mechanical(_) => crate::isolator::Mechanical::KEYS,
                    Isolator::Hydraulic(_) => crate::isolator::Hydraulic::KEYS,
                };
                if !keys.contains(&k) || (k == "c_d" && self.zeta.is_some()) {
                    return None;
                }
                Target::Isolator(k)
            };
            let ok = match t {
                Target::Zeta => x.is_finite() && (0.0..1.0).contains(&x),
                _ => Self::value_ok(p.unit, x),
            };
            if !ok {
                return None;
            }
            targets.push((t, x));
        }
        let pick = |want: &dyn Fn(&Target<'_>) -> bool, v: f64| {
            targets
                .iter()
                .rev()
                .find(|(t, _)| want(t))
                .map_or(v, |&(_, x)| x)
        };
        let rig = self
            .rig
            .map(|k, v| pick(&|t| matches!(t, Target::Rig(q) if *q == k), v));
        let mut iso = self
            .isolator
            .map(|k, v| pick(&|t| matches!(t, Target::Isolator(q) if *q == k), v));
        // The file's cross-value rules: a lever or area ratio above 1 (`CannotTune`).
        let ratio = match &iso {
            Isolator::Mechanical(m) => m.lever_ratio(),
            Isolator::Hydraulic(h) => h.area_ratio(),
        };
        if ratio.is_nan() || ratio <= 1.0 {
            return None;
        }
        if let Some(z0) = self.zeta {
            let z = pick(&|t| matches!(t, Target::Zeta), z0);
            let c = damping_from_ratio(z, iso.k_tot(), rig.m_r);
            match &mut iso {
                Isolator::Mechanical(m) => m.c_d = c,
                Isolator::Hydraulic(h) => h.c_d = c,
            }
        }
        let mut sink = DenseSink::new(&self.coordinates, self.input, self.output);
        rig.build(&mut sink, &iso).ok()?;
        let pr = if self.start.is_empty() {
            PoleResidue::new(&sink, omega)
        } else {
            PoleResidue::near(&sink, omega, &self.start, &self.vectors)
        }
        .ok()?;
        pr.eval_into(omega, h).ok()
    }
}
