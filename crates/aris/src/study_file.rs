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
use crate::metrics::Metric;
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
    pub metrics: Spanned<Vec<Spanned<String>>>,
    pub parameter: Option<Vec<Spanned<RawParameter>>>,
    pub rotor: Option<Spanned<RawStudyRotor>>,
}

/// The study kinds.
pub const KINDS: &[&str] = &["sweep"];

/// A validated study, ready to run.
#[derive(Debug, Clone, PartialEq)]
pub enum Plan {
    /// A full-grid sweep.
    Sweep {
        /// One or two axes.
        axes: Vec<Axis>,
        /// The metrics.
        metrics: Vec<Metric>,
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
            .get_ref()
            .iter()
            .enumerate()
            .map(|(k, m)| {
                Metric::parse(m.get_ref(), space.base())
                    .map_err(|e| at(m, &format!("metrics[{}]", k + 1), e))
            })
            .collect::<Result<Vec<_>>>()?;
        if metrics.is_empty() {
            return Err(at(&self.metrics, "metrics", "name at least one metric"));
        }
        match self.kind.get_ref().as_str() {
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
                Ok(Plan::Sweep { axes, metrics })
            }
            other => Err(at(
                &self.kind,
                "kind",
                format!("unknown study kind `{other}`; valid: {}", KINDS.join(", ")),
            )),
        }
    }

    fn axis(&self, p: &Spanned<RawParameter>, k: usize, space: &ParameterSpace) -> Result<Axis> {
        let key = |s: &str| format!("parameter[{}].{s}", k + 1);
        let r = p.get_ref();
        let parameter = space
            .index(r.path.get_ref())
            .map_err(|e| at(&r.path, &key("path"), e))?;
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
