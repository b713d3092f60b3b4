//! Tolerance Monte Carlo: parameters drawn from distributions, metrics per sample, statistics,
//! and the yield against requirements.
//!
//! Reproducible: sample `i` draws from its own ChaCha12 stream (`seed`, stream `i`), and the
//! Latin-hypercube strata come from per-parameter streams, so a seed gives bit-identical
//! samples and results at any thread count. Normal quantiles by Wichura's AS241 (PPND16,
//! *Applied Statistics* 37, 1988; about 1e-16 relative).

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha12Rng;

use crate::error::{Error, Result};
use crate::metrics::{Metric, MetricOptions};
use crate::params::ParameterSpace;
use crate::study::run_designs;

/// A parameter's distribution (values in the parameter's SI unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// Normal with this mean and standard deviation.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (> 0).
        sigma: f64,
    },
    /// Uniform on [lo, hi].
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end (> lo).
        hi: f64,
    },
    /// ln x normal: median `median`, standard deviation of ln x `sigma_ln`.
    LogNormal {
        /// Median (> 0).
        median: f64,
        /// Standard deviation of ln x (> 0).
        sigma_ln: f64,
    },
}

impl Distribution {
    /// A normal distribution from a tolerance: nominal ± `tolerance` at `k` σ.
    pub fn from_tolerance(nominal: f64, tolerance: f64, k: f64) -> Result<Self> {
        if !(tolerance.is_finite() && tolerance > 0.0 && k.is_finite() && k > 0.0) {
            return Err(Error::InvalidArgument {
                what: format!("tolerance ±{tolerance} at {k} σ"),
                expected: "a tolerance above 0 and k above 0 (σ = tolerance / k)".into(),
            });
        }
        let d = Distribution::Normal {
            mean: nominal,
            sigma: tolerance / k,
        };
        d.check()?;
        Ok(d)
    }

    /// Checks the distribution's own parameters.
    pub fn check(&self) -> Result<()> {
        let bad = |expected: &str| {
            Err(Error::InvalidArgument {
                what: format!("{self:?}"),
                expected: expected.into(),
            })
        };
        match *self {
            Distribution::Normal { mean, sigma } => {
                if !(mean.is_finite() && sigma.is_finite() && sigma > 0.0) {
                    return bad("a finite mean and σ > 0");
                }
            }
            Distribution::Uniform { lo, hi } => {
                if !(lo.is_finite() && hi.is_finite() && hi > lo) {
                    return bad("finite ends with hi > lo");
                }
            }
            Distribution::LogNormal { median, sigma_ln } => {
                if !(median.is_finite() && median > 0.0 && sigma_ln.is_finite() && sigma_ln > 0.0) {
                    return bad("a median above 0 and σ_ln > 0");
                }
            }
        }
        Ok(())
    }

    /// The value at probability `u` ∈ (0, 1) (the inverse CDF).
    pub fn quantile(&self, u: f64) -> f64 {
        match *self {
            Distribution::Normal { mean, sigma } => mean + sigma * normal_quantile(u),
            Distribution::Uniform { lo, hi } => lo + (hi - lo) * u,
            Distribution::LogNormal { median, sigma_ln } => {
                median * (sigma_ln * normal_quantile(u)).exp()
            }
        }
    }
}

/// Plain random sampling or Latin hypercube.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// Independent uniforms per sample.
    Plain,
    /// One sample per 1/N stratum of each parameter, strata randomly paired.
    LatinHypercube,
}

/// Largest sample count.
pub const MAX_SAMPLES: usize = 10_000_000;

/// A requirement on a metric: `metric >= limit` or `metric <= limit`.
#[derive(Debug, Clone, PartialEq)]
pub struct Requirement {
    /// The metric.
    pub metric: Metric,
    /// `true`: at least `limit`; `false`: at most.
    pub at_least: bool,
    /// The limit, in the metric's unit.
    pub limit: f64,
}

impl Requirement {
    /// Parses `"METRIC >= LIMIT"` or `"METRIC <= LIMIT"` for `model`.
    pub fn parse(text: &str, model: &crate::config::Model) -> Result<Self> {
        let (m, op, l) = if let Some((m, l)) = text.split_once(">=") {
            (m, true, l)
        } else if let Some((m, l)) = text.split_once("<=") {
            (m, false, l)
        } else {
            return Err(Error::InvalidArgument {
                what: format!("requirement `{text}`"),
                expected: "`METRIC >= LIMIT` or `METRIC <= LIMIT`".into(),
            });
        };
        let limit: f64 = l.trim().parse().map_err(|_| Error::InvalidArgument {
            what: format!("requirement `{text}`"),
            expected: "a finite number as the limit".into(),
        })?;
        if !limit.is_finite() {
            return Err(Error::InvalidArgument {
                what: format!("requirement `{text}`"),
                expected: "a finite number as the limit".into(),
            });
        }
        Ok(Requirement {
            metric: Metric::parse(m.trim(), model)?,
            at_least: op,
            limit,
        })
    }

    /// How far `v` misses the limit, relative to |limit| (≤ 0: met).
    pub fn violation(&self, v: f64) -> f64 {
        let d = if self.at_least {
            self.limit - v
        } else {
            v - self.limit
        };
        d / self.limit.abs().max(f64::MIN_POSITIVE)
    }

    /// Its text.
    pub fn text(&self) -> String {
        format!(
            "{} {} {}",
            self.metric.name(),
            if self.at_least { ">=" } else { "<=" },
            self.limit
        )
    }
}

/// Statistics of one metric over the evaluated samples.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Samples evaluated.
    pub count: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1).
    pub std: f64,
    /// Percentiles 1, 5, 50, 95, 99 (linear interpolation between order statistics).
    pub percentiles: [(f64, f64); 5],
    /// Histogram: 20 equal bins from min to max, (lower edge, count).
    pub histogram: Vec<(f64, usize)>,
    /// Bin width.
    pub bin_width: f64,
}

/// One sample: its parameter values and its metrics, or why it could not be evaluated.
pub type Sample = (Vec<f64>, std::result::Result<Vec<f64>, String>);

/// The result of a Monte Carlo study.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MonteCarloResult {
    /// Parameter paths.
    pub parameters: Vec<String>,
    /// Metric names (the requested ones, then any only a requirement names).
    pub metrics: Vec<String>,
    /// Metric units.
    pub metric_units: Vec<String>,
    /// Per sample: its parameter values and its metrics (or why it could not be evaluated).
    pub samples: Vec<Sample>,
    /// Per metric.
    pub summaries: Vec<Summary>,
    /// The requirements' texts.
    pub requirements: Vec<String>,
    /// Fraction of all samples that were evaluated and meet every requirement.
    pub yield_fraction: f64,
    /// Samples that fail (index, the worst requirement's index, its relative violation), the
    /// worst first; samples that could not be evaluated are failures too (requirement None).
    pub failures: Vec<(usize, Option<usize>, f64)>,
}

fn uniform(rng: &mut ChaCha12Rng) -> f64 {
    // (k + 0.5) / 2^53: strictly inside (0, 1).
    ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// The parameter values of every sample (sample-major).
pub fn draw(
    distributions: &[Distribution],
    samples: usize,
    seed: u64,
    sampling: Sampling,
) -> Vec<Vec<f64>> {
    // Latin hypercube: a Fisher–Yates permutation of the strata per parameter, each from its
    // own stream (counted down from u64::MAX, apart from the samples' streams 0, 1, …).
    let perms: Vec<Vec<usize>> = match sampling {
        Sampling::Plain => vec![],
        Sampling::LatinHypercube => (0..distributions.len())
            .map(|j| {
                let mut rng = ChaCha12Rng::seed_from_u64(seed);
                rng.set_stream(u64::MAX - j as u64);
                let mut p: Vec<usize> = (0..samples).collect();
                for i in (1..samples).rev() {
                    let k = (rng.next_u64() % (i as u64 + 1)) as usize;
                    p.swap(i, k);
                }
                p
            })
            .collect(),
    };
    (0..samples)
        .map(|i| {
            let mut rng = ChaCha12Rng::seed_from_u64(seed);
            rng.set_stream(i as u64);
            distributions
                .iter()
                .enumerate()
                .map(|(j, d)| {
                    let u = uniform(&mut rng);
                    let u = match sampling {
                        Sampling::Plain => u,
                        Sampling::LatinHypercube => (perms[j][i] as f64 + u) / samples as f64,
                    };
                    d.quantile(u)
                })
                .collect()
        })
        .collect()
}

fn summary(values: &mut [f64]) -> Summary {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n.max(1) as f64;
    let std = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let pct = |p: f64| {
        if n == 0 {
            return f64::NAN;
        }
        let x = p / 100.0 * (n - 1) as f64;
        let (k, f) = (x.floor() as usize, x - x.floor());
        values[k] + f * (values[(k + 1).min(n - 1)] - values[k])
    };
    let percentiles = [1.0, 5.0, 50.0, 95.0, 99.0].map(|p| (p, pct(p)));
    let (lo, hi) = (values.first().copied(), values.last().copied());
    let (histogram, bin_width) = match (lo, hi) {
        (Some(lo), Some(hi)) => {
            let bins = 20;
            let w = if hi > lo {
                (hi - lo) / bins as f64
            } else {
                1.0
            };
            let mut h: Vec<(f64, usize)> = (0..bins).map(|b| (lo + b as f64 * w, 0)).collect();
            for v in values.iter() {
                let b = (((v - lo) / w) as usize).min(bins - 1);
                h[b].1 += 1;
            }
            (h, w)
        }
        _ => (vec![], 0.0),
    };
    Summary {
        count: n,
        mean,
        std,
        percentiles,
        histogram,
        bin_width,
    }
}

/// Runs `samples` designs with the parameters `(index, distribution)` drawn as given.
#[allow(clippy::too_many_arguments)]
pub fn monte_carlo(
    space: &ParameterSpace,
    parameters: &[(usize, Distribution)],
    metrics: &[Metric],
    requirements: &[Requirement],
    samples: usize,
    seed: u64,
    sampling: Sampling,
    options: &MetricOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<MonteCarloResult> {
    let all = monte_carlo_samples(
        space,
        parameters,
        metrics,
        requirements,
        samples,
        seed,
        sampling,
        0..samples,
        options,
        progress,
    )?;
    monte_carlo_from_samples(space, parameters, metrics, requirements, all)
}

/// The metrics a study evaluates: the requested ones, then any only a requirement names.
fn all_metrics(metrics: &[Metric], requirements: &[Requirement]) -> Vec<Metric> {
    let mut all: Vec<Metric> = metrics.to_vec();
    for r in requirements {
        if !all.contains(&r.metric) {
            all.push(r.metric.clone());
        }
    }
    all
}

/// Samples `range` of the study [`monte_carlo`] runs with the same arguments: the same draws
/// (sample `i` from its own stream, the Latin-hypercube strata of all `samples`), each
/// evaluated alone, so the chunks `0..a`, `a..b`, …, concatenated, are bit for bit the
/// samples of the whole study (how a study is split over processes or machines; the parts
/// are put together by [`monte_carlo_from_samples`]).
#[allow(clippy::too_many_arguments)]
pub fn monte_carlo_samples(
    space: &ParameterSpace,
    parameters: &[(usize, Distribution)],
    metrics: &[Metric],
    requirements: &[Requirement],
    samples: usize,
    seed: u64,
    sampling: Sampling,
    range: std::ops::Range<usize>,
    options: &MetricOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Sample>> {
    if !(1..=MAX_SAMPLES).contains(&samples) {
        return Err(Error::InvalidArgument {
            what: format!("{samples} samples"),
            expected: format!("from 1 to {MAX_SAMPLES} samples"),
        });
    }
    if range.start > range.end || range.end > samples {
        return Err(Error::InvalidArgument {
            what: format!("samples {}..{} of {samples}", range.start, range.end),
            expected: format!("a range inside 0..{samples}"),
        });
    }
    if parameters.is_empty() {
        return Err(Error::InvalidArgument {
            what: "a Monte Carlo study with no parameter".into(),
            expected: "at least one parameter with a distribution".into(),
        });
    }
    for (_, d) in parameters {
        d.check()?;
    }
    let all = all_metrics(metrics, requirements);
    if all.is_empty() {
        return Err(Error::InvalidArgument {
            what: "a Monte Carlo study with no metric".into(),
            expected: "at least one metric or requirement".into(),
        });
    }
    let dists: Vec<Distribution> = parameters.iter().map(|p| p.1).collect();
    let mut values = draw(&dists, samples, seed, sampling);
    values.truncate(range.end);
    let values = values.split_off(range.start);
    let design = |i: usize| -> Vec<(usize, f64)> {
        parameters
            .iter()
            .zip(&values[i])
            .map(|(p, &v)| (p.0, v))
            .collect()
    };
    let results = run_designs(space, values.len(), &design, &all, options, progress);
    Ok(values.into_iter().zip(results).collect())
}

/// The result of a Monte Carlo study from all its samples (in sample order, as
/// [`monte_carlo_samples`] gives them): statistics, yield and failures exactly as
/// [`monte_carlo`] computes them.
pub fn monte_carlo_from_samples(
    space: &ParameterSpace,
    parameters: &[(usize, Distribution)],
    metrics: &[Metric],
    requirements: &[Requirement],
    samples: Vec<Sample>,
) -> Result<MonteCarloResult> {
    let all = all_metrics(metrics, requirements);
    if samples.is_empty() {
        return Err(Error::InvalidArgument {
            what: "a Monte Carlo study with 0 samples".into(),
            expected: format!("from 1 to {MAX_SAMPLES} samples"),
        });
    }
    if let Some((k, _)) = samples.iter().enumerate().find(|(_, s)| {
        s.0.len() != parameters.len() || s.1.as_ref().is_ok_and(|v| v.len() != all.len())
    }) {
        return Err(Error::InvalidArgument {
            what: format!("sample {k}"),
            expected: format!(
                "{} parameter values and {} metric values",
                parameters.len(),
                all.len()
            ),
        });
    }
    let n = samples.len();
    let summaries = (0..all.len())
        .map(|m| {
            let mut v: Vec<f64> = samples
                .iter()
                .filter_map(|r| r.1.as_ref().ok().map(|v| v[m]))
                .collect();
            summary(&mut v)
        })
        .collect();
    let req_index: Vec<usize> = requirements
        .iter()
        .map(|r| {
            all.iter()
                .position(|m| *m == r.metric)
                .expect("added above")
        })
        .collect();
    let mut failures = Vec::new();
    let mut pass = 0;
    for (i, r) in samples.iter().enumerate() {
        match &r.1 {
            Err(_) => failures.push((i, None, f64::INFINITY)),
            Ok(v) => {
                let worst = requirements
                    .iter()
                    .zip(&req_index)
                    .enumerate()
                    .map(|(k, (q, &m))| (k, q.violation(v[m])))
                    .max_by(|a, b| a.1.total_cmp(&b.1));
                match worst {
                    Some((k, x)) if x > 0.0 => failures.push((i, Some(k), x)),
                    _ => pass += 1,
                }
            }
        }
    }
    failures.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)));
    let base = space.base();
    Ok(MonteCarloResult {
        parameters: parameters
            .iter()
            .map(|p| space.parameters()[p.0].path.clone())
            .collect(),
        metrics: all.iter().map(|m| m.name()).collect(),
        metric_units: all.iter().map(|m| m.unit(base)).collect(),
        samples,
        summaries,
        requirements: requirements.iter().map(|r| r.text()).collect(),
        yield_fraction: pass as f64 / n as f64,
        failures,
    })
}

/// Φ⁻¹(p), the standard normal quantile, by AS241 (PPND16), for p ∈ (0, 1). The
/// coefficients as published (more digits than an f64 holds).
#[allow(clippy::excessive_precision)]
pub fn normal_quantile(p: f64) -> f64 {
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        return q
            * (((((((2509.0809287301226727 * r + 33430.575583588128105) * r
                + 67265.770927008700853)
                * r
                + 45921.953931549871457)
                * r
                + 13731.693765509461125)
                * r
                + 1971.5909503065514427)
                * r
                + 133.14166789178437745)
                * r
                + 3.387132872796366608)
            / (((((((5226.495278852545925 * r + 28729.085735721942674) * r
                + 39307.89580009271061)
                * r
                + 21213.794301586595867)
                * r
                + 5394.1960214247511077)
                * r
                + 687.1870074920579083)
                * r
                + 42.313330701600911252)
                * r
                + 1.0);
    }
    let mut r = if q < 0.0 { p } else { 1.0 - p };
    r = (-r.ln()).sqrt();
    let v = if r <= 5.0 {
        let r = r - 1.6;
        (((((((7.7454501427834140764e-4 * r + 0.0227238449892691845833) * r
            + 0.24178072517745061177)
            * r
            + 1.27045825245236838258)
            * r
            + 3.64784832476320460504)
            * r
            + 5.7694972214606914055)
            * r
            + 4.6303378461565452959)
            * r
            + 1.42343711074968357734)
            / (((((((1.05075007164441684324e-9 * r + 5.475938084995344946e-4) * r
                + 0.0151986665636164571966)
                * r
                + 0.14810397642748007459)
                * r
                + 0.68976733498510000455)
                * r
                + 1.6763848301838038494)
                * r
                + 2.05319162663775882187)
                * r
                + 1.0)
    } else {
        let r = r - 5.0;
        (((((((2.01033439929228813265e-7 * r + 2.71155556874348757815e-5) * r
            + 0.0012426609473880784386)
            * r
            + 0.026532189526576123093)
            * r
            + 0.29656057182850489123)
            * r
            + 1.7848265399172913358)
            * r
            + 5.4637849111641143699)
            * r
            + 6.6579046435011037772)
            / (((((((2.04426310338993978564e-15 * r + 1.4215117583164458887e-7) * r
                + 1.8463183175100546818e-5)
                * r
                + 7.868691311456132591e-4)
                * r
                + 0.0148753612908506148525)
                * r
                + 0.13692988092273580531)
                * r
                + 0.59983220655588793769)
                * r
                + 1.0)
    };
    if q < 0.0 {
        -v
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_quantile_matches_tabulated_values() {
        // Φ⁻¹ from Python 3's statistics.NormalDist.inv_cdf (its own AS241): 0.975 → 1.959963984540054,
        // 0.999 → 3.090232306167814, 1e-10 → −6.361340902404056.
        assert!((normal_quantile(0.975) - 1.959963984540054).abs() < 1e-14);
        assert!((normal_quantile(0.999) - 3.090232306167814).abs() < 1e-13);
        assert!((normal_quantile(1e-10) + 6.361340902404056).abs() < 1e-12);
        assert_eq!(normal_quantile(0.5), 0.0);
    }

    #[test]
    fn latin_hypercube_puts_one_sample_in_each_stratum() {
        let d = [Distribution::Uniform { lo: 0.0, hi: 1.0 }; 2];
        let s = draw(&d, 50, 7, Sampling::LatinHypercube);
        for j in 0..2 {
            let mut strata: Vec<usize> = s.iter().map(|x| (x[j] * 50.0) as usize).collect();
            strata.sort();
            assert_eq!(strata, (0..50).collect::<Vec<_>>());
        }
        assert_eq!(s, draw(&d, 50, 7, Sampling::LatinHypercube));
        assert_ne!(s, draw(&d, 50, 8, Sampling::LatinHypercube));
    }
}
