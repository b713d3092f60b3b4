//! The study file (`aris study MODEL STUDY.toml`): what to vary, what to compute.
//!
//! ```toml
//! kind = "sweep"                      # the study kind
//! metrics = ["antiresonance_hz"]      # metric names (see crate::metrics)
//!
//! [rotor]                             # optional: a rotor for a model file without one
//! blades = 4
//! rpm = 383.0
//!
//! [[parameter]]                       # one or two for a sweep
//! path = "isolator.m_d"               # see crate::params
//! from = 1.1
//! to = 1.5
//! points = 41
//! spacing = "linear"                  # or "log"; or instead: values = [1.1, 1.2]
//! ```
//!
//! Raw structs with `deny_unknown_fields` and spans, as for the model file: every error names
//! its key and carries the byte span of the value at fault (the front end prints the study
//! file's line), and lists the valid choices.

use serde::Deserialize;
use toml::Spanned;

use crate::error::{Error, Result};
use crate::metrics::{Metric, AXES};
use crate::montecarlo::{Distribution, Requirement, Sampling};
use crate::params::ParameterSpace;
use crate::study::{Axis, Spacing};

/// `[[parameter]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawParameter {
    pub path: Spanned<String>,
    pub from: Option<Spanned<f64>>,
    pub to: Option<Spanned<f64>>,
    pub points: Option<Spanned<i64>>,
    pub spacing: Option<Spanned<String>>,
    pub values: Option<Spanned<Vec<f64>>>,
    // Monte Carlo:
    pub distribution: Option<Spanned<String>>,
    pub mean: Option<Spanned<f64>>,
    pub sigma: Option<Spanned<f64>>,
    pub sigma_rel: Option<Spanned<f64>>,
    pub tolerance: Option<Spanned<f64>>,
    pub tolerance_rel: Option<Spanned<f64>>,
    pub k: Option<Spanned<f64>>,
    pub lo: Option<Spanned<f64>>,
    pub hi: Option<Spanned<f64>>,
    pub median: Option<Spanned<f64>>,
    pub sigma_ln: Option<Spanned<f64>>,
}

/// `[rpm]` of a rotor-speed study.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawRpm {
    pub from: Spanned<f64>,
    pub to: Spanned<f64>,
    pub points: Option<Spanned<i64>>,
    /// η the isolation bandwidth is measured against.
    pub requirement: Option<Spanned<f64>>,
    /// A system's axis (fx fy fz mx my mz).
    pub axis: Option<Spanned<String>>,
}

/// `[rotor]` of a study file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawStudyRotor {
    pub blades: Spanned<i64>,
    pub rpm: Spanned<f64>,
}

/// The study file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct StudyFile {
    pub kind: Spanned<String>,
    #[serde(default)]
    pub metrics: Option<Spanned<Vec<Spanned<String>>>>,
    pub parameter: Option<Vec<Spanned<RawParameter>>>,
    pub rotor: Option<Spanned<RawStudyRotor>>,
    // Monte Carlo:
    pub samples: Option<Spanned<i64>>,
    pub seed: Option<Spanned<i64>>,
    pub sampling: Option<Spanned<String>>,
    pub requirements: Option<Spanned<Vec<Spanned<String>>>>,
    // Rotor speed:
    pub rpm: Option<Spanned<RawRpm>>,
    // Sensitivity: the parameters by path (default: all).
    pub parameters: Option<Spanned<Vec<Spanned<String>>>>,
}

/// The study kinds.
pub const KINDS: &[&str] = &["sweep", "sensitivity", "monte_carlo", "rpm"];

/// A validated study, ready to run.
#[derive(Debug, Clone, PartialEq)]
pub enum Plan {
    /// A full-grid sweep.
    Sweep {
        /// One or two axes.
        axes: Vec<Axis>,
        /// The metrics.
        metrics: Vec<Metric>,
        /// Requirements (`metric >= limit`): a two-parameter sweep's plot marks where each
        /// flips. Their metrics are among `metrics` (appended if the file did not list them).
        requirements: Vec<Requirement>,
    },
    /// A tolerance Monte Carlo.
    MonteCarlo {
        /// Parameter index and distribution.
        parameters: Vec<(usize, Distribution)>,
        /// The metrics.
        metrics: Vec<Metric>,
        /// Requirements for the yield.
        requirements: Vec<Requirement>,
        /// Sample count.
        samples: usize,
        /// Seed.
        seed: u64,
        /// Plain or Latin hypercube.
        sampling: Sampling,
    },
    /// Exact normalised sensitivities.
    Sensitivity {
        /// The metrics.
        metrics: Vec<Metric>,
        /// Parameter indices.
        parameters: Vec<usize>,
    },
    /// Isolation over an rpm band.
    Rpm {
        /// A system's axis.
        axis: Option<usize>,
        /// Band, rpm.
        from: f64,
        /// Band, rpm.
        to: f64,
        /// Speeds.
        points: usize,
        /// η requirement for the bandwidth.
        requirement: f64,
    },
}

fn at<T>(v: &Spanned<T>, key: &str, message: impl std::fmt::Display) -> Error {
    Error::Parse {
        message: format!("`{key}`: {message}"),
        span: Some(v.span()),
    }
}

impl StudyFile {
    /// Parses a study file's text.
    pub fn from_toml(source: &str) -> Result<Self> {
        toml::from_str(source).map_err(|e| Error::Parse {
            message: e.message().to_string(),
            span: e.span(),
        })
    }

    /// The study's rotor (blade count, rpm), for a model file without `[rotor]`.
    pub fn rotor(&self) -> Option<(u32, f64)> {
        self.rotor.as_ref().map(|r| {
            let r = r.get_ref();
            (
                u32::try_from(*r.blades.get_ref()).unwrap_or(0),
                *r.rpm.get_ref(),
            )
        })
    }

    /// Resolves the study against a model's parameters and metrics.
    pub fn plan(&self, space: &ParameterSpace) -> Result<Plan> {
        let metrics = self
            .metrics
            .iter()
            .flat_map(|m| m.get_ref())
            .enumerate()
            .map(|(k, m)| {
                Metric::parse(m.get_ref(), space.base())
                    .map_err(|e| at(m, &format!("metrics[{}]", k + 1), e))
            })
            .collect::<Result<Vec<_>>>()?;
        let kind = self.kind.get_ref().as_str();
        let only = |present: bool, key: &str, kinds: &str| -> Result<()> {
            if present {
                return Err(at(
                    &self.kind,
                    key,
                    format!("`{key}` belongs to a {kinds} study, not to kind = \"{kind}\""),
                ));
            }
            Ok(())
        };
        if kind != "monte_carlo" {
            only(self.samples.is_some(), "samples", "monte_carlo")?;
            only(self.seed.is_some(), "seed", "monte_carlo")?;
            only(self.sampling.is_some(), "sampling", "monte_carlo")?;
        }
        if kind != "monte_carlo" && kind != "sweep" {
            only(
                self.requirements.is_some(),
                "requirements",
                "monte_carlo or sweep",
            )?;
        }
        if kind != "rpm" {
            only(self.rpm.is_some(), "rpm", "rpm")?;
        }
        if kind != "sensitivity" {
            only(self.parameters.is_some(), "parameters", "sensitivity")?;
        }
        if metrics.is_empty() && kind == "sweep" {
            return Err(at(
                &self.kind,
                "metrics",
                "name at least one metric, e.g. metrics = [\"antiresonance_hz\"]",
            ));
        }
        match kind {
            "sensitivity" => self.sensitivity(space, metrics),
            "monte_carlo" => self.monte_carlo(space, metrics),
            "rpm" => self.rpm_plan(space),
            "sweep" => {
                let list = self.parameter.as_deref().unwrap_or_default();
                if list.is_empty() || list.len() > 2 {
                    return Err(at(
                        &self.kind,
                        "parameter",
                        format!(
                            "a sweep takes one or two `[[parameter]]` tables, this file gives {}",
                            list.len()
                        ),
                    ));
                }
                let mut axes = Vec::new();
                for (k, p) in list.iter().enumerate() {
                    axes.push(self.axis(p, k, space)?);
                }
                let requirements = self.requirements(space)?;
                let mut metrics = metrics;
                for r in &requirements {
                    if !metrics.iter().any(|m| m.name() == r.metric.name()) {
                        metrics.push(r.metric.clone());
                    }
                }
                Ok(Plan::Sweep {
                    axes,
                    metrics,
                    requirements,
                })
            }
            other => Err(at(
                &self.kind,
                "kind",
                format!("unknown study kind `{other}`; valid: {}", KINDS.join(", ")),
            )),
        }
    }

    fn requirements(&self, space: &ParameterSpace) -> Result<Vec<Requirement>> {
        self.requirements
            .iter()
            .flat_map(|r| r.get_ref())
            .enumerate()
            .map(|(k, r)| {
                Requirement::parse(r.get_ref(), space.base())
                    .map_err(|e| at(r, &format!("requirements[{}]", k + 1), e))
            })
            .collect()
    }

    fn monte_carlo(&self, space: &ParameterSpace, metrics: Vec<Metric>) -> Result<Plan> {
        let requirements = self.requirements(space)?;
        if metrics.is_empty() && requirements.is_empty() {
            return Err(at(
                &self.kind,
                "metrics",
                "name at least one metric or requirement",
            ));
        }
        let samples = match &self.samples {
            Some(n) => match usize::try_from(*n.get_ref()) {
                Ok(v) if (1..=crate::montecarlo::MAX_SAMPLES).contains(&v) => v,
                _ => {
                    return Err(at(
                        n,
                        "samples",
                        format!(
                            "the sample count must be from 1 to {}",
                            crate::montecarlo::MAX_SAMPLES
                        ),
                    ))
                }
            },
            None => {
                return Err(at(
                    &self.kind,
                    "samples",
                    "give the sample count, e.g. samples = 1000",
                ))
            }
        };
        let seed = match &self.seed {
            Some(s) => u64::try_from(*s.get_ref())
                .map_err(|_| at(s, "seed", "the seed must be an integer >= 0"))?,
            None => 0,
        };
        let sampling = match self.sampling.as_ref().map(|s| (s, s.get_ref().as_str())) {
            None | Some((_, "plain")) => Sampling::Plain,
            Some((_, "latin_hypercube")) => Sampling::LatinHypercube,
            Some((s, other)) => {
                return Err(at(
                    s,
                    "sampling",
                    format!("unknown sampling `{other}`; valid: plain, latin_hypercube"),
                ))
            }
        };
        let list = self.parameter.as_deref().unwrap_or_default();
        if list.is_empty() {
            return Err(at(
                &self.kind,
                "parameter",
                "give at least one `[[parameter]]` with a distribution",
            ));
        }
        let mut parameters = Vec::new();
        for (k, p) in list.iter().enumerate() {
            parameters.push(self.distribution(p, k, space)?);
        }
        Ok(Plan::MonteCarlo {
            parameters,
            metrics,
            requirements,
            samples,
            seed,
            sampling,
        })
    }

    fn distribution(
        &self,
        p: &Spanned<RawParameter>,
        k: usize,
        space: &ParameterSpace,
    ) -> Result<(usize, Distribution)> {
        let key = |s: &str| format!("parameter[{}].{s}", k + 1);
        let r = p.get_ref();
        let index = space
            .index(r.path.get_ref())
            .map_err(|e| at(&r.path, &key("path"), e))?;
        let nominal = space.parameters()[index].value;
        for (present, name) in [
            (r.from.is_some(), "from"),
            (r.to.is_some(), "to"),
            (r.points.is_some(), "points"),
            (r.spacing.is_some(), "spacing"),
            (r.values.is_some(), "values"),
        ] {
            if present {
                return Err(at(
                    p,
                    &key(name),
                    "a Monte Carlo parameter takes a distribution, not a range",
                ));
            }
        }
        let v = |x: &Option<Spanned<f64>>| x.as_ref().map(|s| *s.get_ref());
        let kind = r
            .distribution
            .as_ref()
            .map_or("normal", |d| d.get_ref().as_str());
        let d = match kind {
            "normal" => {
                let mean = v(&r.mean).unwrap_or(nominal);
                let kk = v(&r.k).unwrap_or(3.0);
                match (v(&r.sigma), v(&r.sigma_rel), v(&r.tolerance), v(&r.tolerance_rel)) {
                    (Some(s), None, None, None) => Distribution::Normal { mean, sigma: s },
                    (None, Some(s), None, None) => Distribution::Normal { mean, sigma: s * mean.abs() },
                    (None, None, Some(t), None) => Distribution::from_tolerance(mean, t, kk)
                        .map_err(|e| at(p, &key("tolerance"), e))?,
                    (None, None, None, Some(t)) => Distribution::from_tolerance(mean, t * mean.abs(), kk)
                        .map_err(|e| at(p, &key("tolerance_rel"), e))?,
                    _ => return Err(at(p, &format!("parameter[{}]", k + 1), "a normal distribution takes exactly one of sigma, sigma_rel, tolerance (with k, default 3), tolerance_rel")),
                }
            }
            "uniform" => match (v(&r.lo), v(&r.hi)) {
                (Some(lo), Some(hi)) => Distribution::Uniform { lo, hi },
                _ => return Err(at(p, &format!("parameter[{}]", k + 1), "a uniform distribution takes lo and hi")),
            },
            "lognormal" => match v(&r.sigma_ln) {
                Some(s) => Distribution::LogNormal { median: v(&r.median).unwrap_or(nominal), sigma_ln: s },
                None => return Err(at(p, &format!("parameter[{}]", k + 1), "a log-normal distribution takes sigma_ln (and median, default the file's value)")),
            },
            other => {
                return Err(at(
                    r.distribution.as_ref().expect("not the default"),
                    &key("distribution"),
                    format!("unknown distribution `{other}`; valid: normal, uniform, lognormal"),
                ))
            }
        };
        d.check()
            .map_err(|e| at(p, &format!("parameter[{}]", k + 1), e))?;
        Ok((index, d))
    }

    fn sensitivity(&self, space: &ParameterSpace, metrics: Vec<Metric>) -> Result<Plan> {
        if self.parameter.is_some() {
            return Err(at(&self.kind, "parameter", "a sensitivity study lists its parameters as `parameters = [\"isolator.m_d\", ...]` (default: all)"));
        }
        if metrics.is_empty() {
            return Err(at(
                &self.kind,
                "metrics",
                "name at least one metric, e.g. metrics = [\"antiresonance_undamped_hz\"]",
            ));
        }
        // Every metric has an exact sensitivity (crate::sensitivity); a parameter without an
        // exact tangent is refused when the study runs, naming it.
        let parameters = match &self.parameters {
            None => (0..space.parameters().len()).collect(),
            Some(list) => list
                .get_ref()
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    space
                        .index(p.get_ref())
                        .map_err(|e| at(p, &format!("parameters[{}]", k + 1), e))
                })
                .collect::<Result<Vec<_>>>()?,
        };
        Ok(Plan::Sensitivity {
            metrics,
            parameters,
        })
    }

    fn rpm_plan(&self, space: &ParameterSpace) -> Result<Plan> {
        let Some(rpm) = &self.rpm else {
            return Err(at(
                &self.kind,
                "rpm",
                "give `[rpm]` with from, to (rpm), points, requirement",
            ));
        };
        if self.parameter.is_some() {
            return Err(at(
                &self.kind,
                "parameter",
                "an rpm study varies the rotor speed only",
            ));
        }
        let r = rpm.get_ref();
        let points = match &r.points {
            Some(n) => usize::try_from(*n.get_ref())
                .map_err(|_| at(n, "rpm.points", "must be at least 2"))?,
            None => 81,
        };
        let axis = match (&r.axis, &space.base().kind) {
            (None, crate::config::Kind::System(_)) => Some(2),
            (None, _) => None,
            (Some(a), crate::config::Kind::System(_)) => {
                Some(AXES.iter().position(|x| x == a.get_ref()).ok_or_else(|| {
                    at(
                        a,
                        "rpm.axis",
                        format!("unknown axis; valid: {}", AXES.join(", ")),
                    )
                })?)
            }
            (Some(a), _) => return Err(at(a, "rpm.axis", "only a system file has axes")),
        };
        Ok(Plan::Rpm {
            axis,
            from: *r.from.get_ref(),
            to: *r.to.get_ref(),
            points,
            requirement: r.requirement.as_ref().map_or(0.9, |q| *q.get_ref()),
        })
    }

    fn axis(&self, p: &Spanned<RawParameter>, k: usize, space: &ParameterSpace) -> Result<Axis> {
        let key = |s: &str| format!("parameter[{}].{s}", k + 1);
        let r = p.get_ref();
        let parameter = space
            .index(r.path.get_ref())
            .map_err(|e| at(&r.path, &key("path"), e))?;
        for (present, name) in [
            (r.distribution.is_some(), "distribution"),
            (r.mean.is_some(), "mean"),
            (r.sigma.is_some(), "sigma"),
            (r.sigma_rel.is_some(), "sigma_rel"),
            (r.tolerance.is_some(), "tolerance"),
            (r.tolerance_rel.is_some(), "tolerance_rel"),
            (r.k.is_some(), "k"),
            (r.lo.is_some(), "lo"),
            (r.hi.is_some(), "hi"),
            (r.median.is_some(), "median"),
            (r.sigma_ln.is_some(), "sigma_ln"),
        ] {
            if present {
                return Err(at(
                    p,
                    &key(name),
                    "a sweep parameter takes a range (from, to, points, spacing) or values, not a distribution",
                ));
            }
        }
        let spacing = match (&r.values, &r.from, &r.to) {
            (Some(v), None, None) => {
                if r.points.is_some() || r.spacing.is_some() {
                    return Err(at(
                        v,
                        &key("values"),
                        "a list of values takes no `points` or `spacing`",
                    ));
                }
                Spacing::List(v.get_ref().clone())
            }
            (None, Some(from), Some(to)) => {
                let points = match &r.points {
                    Some(n) => usize::try_from(*n.get_ref())
                        .map_err(|_| at(n, &key("points"), "must be at least 2"))?,
                    None => 21,
                };
                let (from, to) = (*from.get_ref(), *to.get_ref());
                match r.spacing.as_ref().map(|s| s.get_ref().as_str()) {
                    None | Some("linear") => Spacing::Linear { from, to, points },
                    Some("log") => Spacing::Log { from, to, points },
                    Some(other) => {
                        return Err(at(
                            r.spacing.as_ref().expect("matched Some"),
                            &key("spacing"),
                            format!("unknown spacing `{other}`; valid: linear, log"),
                        ))
                    }
                }
            }
            _ => {
                return Err(at(
                    p,
                    &format!("parameter[{}]", k + 1),
                    "give `from`, `to` (and `points`, `spacing`), or `values`",
                ))
            }
        };
        let values = spacing.values().map_err(|e| at(p, &key("from"), e))?;
        Ok(Axis { parameter, values })
    }
}
