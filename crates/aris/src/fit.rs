//! Identification: a model's physical parameters adjusted so that its frequency response
//! matches a measured one (Braun 1980, section 6: the rig's measured transmissibility gives
//! the real stiffness, damping and pendulum mass).
//!
//! # Residuals
//!
//! At each measured frequency `f_k` of the band, with the model's `H(f_k; p)` and the measured
//! `D_k`, the two residuals are the real and imaginary parts of the complex logarithm of their
//! ratio,
//!
//! ```text
//! r_k = √w_k · ln(H(f_k; p) / D_k) = √w_k · [ ln|H| − ln|D| ,  arg(H/D) (rad, in (−π, π]) ]
//! ```
//!
//! Log-magnitude and phase weigh a relative error equally wherever it is: a 1 % error at the
//! notch (|H| ≈ 1e-3) counts as much as a 1 % error at the resonance peak (|H| ≈ 10), so
//! neither dominates the other, as a plain complex difference `H − D` would let the peak do.
//! For measurement noise proportional to |H| (relative complex noise of standard deviation σ
//! per component), `ln(1 + ε) ≈ ε` makes every residual of equal variance σ², so this
//! least-squares fit is also the maximum-likelihood one and the covariance below is honest.
//! The phase of the ratio needs no unwrapping. Optional weights `w_k ≥ 0` (e.g. a coherence)
//! multiply each point's squared residuals.
//!
//! # Parameters and solver
//!
//! Each parameter is fitted as `θ = ln(p / p₀)` (`p₀` its start), so positives stay positive
//! and the scales of kg, N/m and N s/m do not matter. Bounds are those of
//! [`crate::config::PhysicalRange`] for the parameter's unit (a ratio, `zeta_tot`, in [1e-12, 0.999]):
//! `θ` is clamped into them. The minimiser is Levenberg–Marquardt of the `levenberg-marquardt`
//! crate (MINPACK's `lmder` design) with at most [`FitOptions::max_evaluations`] residual
//! evaluations.
//!
//! **Jacobian: exact.** With `r = √w ln(H/D)`, `∂r/∂θ_j = √w · p_j (∂H/∂p_j) / H`, and
//! `∂H/∂p` comes from the model's dual-number tangent and the bordered direct solve of
//! [`crate::tangent`] (no step size; tests hold it against central differences to 1e-6). A
//! file whose parameters have no exact tangent yet (a system file's nodal parameters) falls
//! back to central differences, `h = 1e-5` in `ln p` (truncation ∝ h² ≈ 1e-10, round-off
//! ∝ 1e-15/h ≈ 1e-10), and [`FitResult::jacobian`] says which was used.
//!
//! # Uncertainty
//!
//! With the Jacobian `J` at the fitted point (m residuals, n parameters), the residual variance
//! `s² = ‖r‖² / (m − n)` and `Cov(θ) = s² (JᵀJ)⁻¹`; a value's standard error is
//! `p · √Cov_jj` (first order in `θ`), the correlation `Cov_ij / √(Cov_ii Cov_jj)`. When the
//! smallest singular value of `J` is below 1e-4 of the largest (JᵀJ's condition above 1e8),
//! the data do not determine the combination along its singular vector; the fit says which
//! (the vector's largest entries, as a combination of `ln p`).

use std::cell::RefCell;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::DMatrix;
use nalgebra034 as na34;
use serde::Serialize;

use crate::config::{Model, PhysicalRange};
use crate::error::{Error, Result};
use crate::frf::{frequency_response, C64};
use crate::params::ParameterSpace;

/// The Jacobian's central-difference step in `ln p`.
pub const LOG_STEP: f64 = 1e-5;

/// Singular values of `J` below this fraction of the largest mark a parameter combination as
/// not identifiable from the data.
pub const IDENTIFIABILITY_RATIO: f64 = 1e-4;

/// A measured frequency response of one channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// Frequencies, Hz, strictly increasing.
    pub frequencies_hz: Vec<f64>,
    /// The measured H at each frequency.
    pub values: Vec<C64>,
    /// Optional weights, one per frequency, finite and ≥ 0 (each multiplies the point's
    /// squared residuals).
    pub weights: Option<Vec<f64>>,
}

impl Measured {
    /// Checks and wraps measured data: lengths agree, frequencies finite, positive and strictly
    /// increasing, values finite and nonzero, weights finite and non-negative. Errors name the
    /// 0-based point.
    pub fn new(
        frequencies_hz: Vec<f64>,
        values: Vec<C64>,
        weights: Option<Vec<f64>>,
    ) -> Result<Self> {
        let bad = |expected: String| Error::InvalidArgument {
            what: "the measured frequency response".into(),
            expected,
        };
        if frequencies_hz.len() != values.len() {
            return Err(bad(format!(
                "{} frequencies but {} values",
                frequencies_hz.len(),
                values.len()
            )));
        }
        if let Some(w) = &weights {
            if w.len() != values.len() {
                return Err(bad(format!(
                    "{} weights for {} values",
                    w.len(),
                    values.len()
                )));
            }
            if let Some((k, x)) = w
                .iter()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
            {
                return Err(bad(format!(
                    "weight {x} at point {k}: weights must be finite and ≥ 0"
                )));
            }
        }
        for (k, &f) in frequencies_hz.iter().enumerate() {
            if !(f.is_finite() && f > 0.0) {
                return Err(bad(format!(
                    "frequency {f} Hz at point {k}: frequencies must be finite and > 0"
                )));
            }
            if k > 0 && f <= frequencies_hz[k - 1] {
                return Err(bad(format!(
                    "frequencies not increasing at point {k}: {f} Hz after {} Hz",
                    frequencies_hz[k - 1]
                )));
            }
        }
        for (k, h) in values.iter().enumerate() {
            if !(h.re.is_finite() && h.im.is_finite()) {
                return Err(bad(format!(
                    "value {h} at point {k} ({} Hz) is not a finite number",
                    frequencies_hz[k]
                )));
            }
            if h.norm() == 0.0 {
                return Err(bad(format!(
                    "value 0 at point {k} ({} Hz): the log-magnitude residual needs |H| > 0",
                    frequencies_hz[k]
                )));
            }
        }
        Ok(Self {
            frequencies_hz,
            values,
            weights,
        })
    }
}

/// What to fit and how.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// The output's name (None: the model's first default channel).
    pub output: Option<String>,
    /// The input's name (None: the model's first input).
    pub input: Option<String>,
    /// The band, Hz, inclusive (None: every measured point).
    pub band: Option<(f64, f64)>,
    /// The most residual evaluations the minimiser may make (Jacobian evaluations excluded).
    pub max_evaluations: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            output: None,
            input: None,
            band: None,
            max_evaluations: 200,
        }
    }
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedParameter {
    /// Its path, e.g. `isolator.k_d`.
    pub path: String,
    /// Its SI unit.
    pub unit: String,
    /// The file's (start) value.
    pub start: f64,
    /// The fitted value (the last state when not converged).
    pub value: f64,
    /// Its standard error (None when JᵀJ is singular).
    pub standard_error: Option<f64>,
    /// The value sits on a bound of its physical range.
    pub at_bound: bool,
}

/// The result of a fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitResult {
    /// The output and input fitted.
    pub output: String,
    /// The input.
    pub input: String,
    /// The parameters, in the order asked.
    pub parameters: Vec<FittedParameter>,
    /// Correlation matrix of the parameters (None when JᵀJ is singular).
    pub correlation: Option<Vec<Vec<f64>>>,
    /// ‖r‖ of the residuals defined in the module documentation.
    pub residual_norm: f64,
    /// ‖r‖ / √m: the RMS residual, ≈ the relative noise level for a good fit.
    pub residual_rms: f64,
    /// Measured points in the band.
    pub points: usize,
    /// Band used, Hz.
    pub band_hz: (f64, f64),
    /// Residual evaluations made by the minimiser.
    pub evaluations: usize,
    /// Jacobian evaluations (one per Levenberg–Marquardt iteration).
    pub iterations: usize,
    /// The minimiser met its tolerance.
    pub converged: bool,
    /// Why it stopped.
    pub termination: String,
    /// The fitted model's antiresonance on the channel: the deepest interior minimum of |H| in
    /// the band, Hz (None if |H| has no interior minimum there).
    pub antiresonance_hz: Option<f64>,
    /// The fitted model's resonance: the highest interior maximum of |H| in the band, Hz.
    pub resonance_hz: Option<f64>,
    /// Set when the data do not determine some parameter combination.
    pub identifiability_warning: Option<String>,
    /// How the Jacobian was obtained.
    pub jacobian: String,
}

struct Setup<'a> {
    space: &'a ParameterSpace,
    index: Vec<usize>,
    start: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    output: usize,
    input: usize,
    freqs: Vec<f64>,
    data: Vec<C64>,
    sqrt_w: Vec<f64>,
}

impl Setup<'_> {
    fn clamp(&self, theta: &[f64]) -> Vec<f64> {
        theta
            .iter()
            .enumerate()
            .map(|(j, t)| t.clamp(self.lo[j], self.hi[j]))
            .collect()
    }

    fn values(&self, theta: &[f64]) -> Vec<f64> {
        self.clamp(theta)
            .iter()
            .zip(&self.start)
            .map(|(t, p0)| p0 * t.exp())
            .collect()
    }

    fn model(&self, theta: &[f64]) -> Result<Model> {
        let changes: Vec<(usize, f64)> =
            self.index.iter().copied().zip(self.values(theta)).collect();
        self.space.model_with(&changes)
    }

    fn response(&self, model: &Model, freqs: &[f64]) -> Result<Vec<C64>> {
        let r = frequency_response(&model.linear, &[(self.output, self.input)], freqs)?;
        Ok(r.channels
            .into_iter()
            .next()
            .map(|c| c.values)
            .unwrap_or_default())
    }

    fn residuals(&self, theta: &[f64]) -> Result<Vec<f64>> {
        let h = self.response(&self.model(theta)?, &self.freqs)?;
        let mut r = Vec::with_capacity(2 * h.len());
        for k in 0..h.len() {
            if h[k].norm() == 0.0 {
                return Err(Error::Untrusted {
                    what: "the fit residual".into(),
                    condition: format!("the model's |H| is 0 at {} Hz", self.freqs[k]),
                });
            }
            let l = (h[k] / self.data[k]).ln();
            r.push(self.sqrt_w[k] * l.re);
            r.push(self.sqrt_w[k] * l.im);
        }
        Ok(r)
    }

    /// The exact Jacobian: `∂r_k/∂θ_j = √w_k · p_j (∂H/∂p_j)(f_k) / H(f_k)` (real and
    /// imaginary parts), ∂H/∂p from the model's tangent ([`crate::tangent`]); 0 for a
    /// parameter clamped outside its bounds. A model without an exact tangent (a system
    /// file's parameters) falls back to [`Setup::jacobian_central`] and says so in `how`.
    fn jacobian(&self, theta: &[f64]) -> Result<(DMatrix<f64>, bool)> {
        let model = self.model(theta)?;
        let values = self.values(theta);
        let zeta: Vec<String> = self
            .space
            .parameters()
            .iter()
            .filter(|p| p.path.ends_with(".zeta_tot"))
            .map(|p| p.path.clone())
            .collect();
        let out_name = &model.linear.outputs()[self.output].name;
        let in_name = &model.linear.inputs()[self.input].name;
        let m = 2 * self.freqs.len();
        let mut j = DMatrix::zeros(m, theta.len());
        for c in 0..theta.len() {
            let path = &self.space.parameters()[self.index[c]].path;
            let tg = match crate::sensitivity::tangents(&model, &zeta, path) {
                Ok(t) => t,
                Err(Error::InvalidArgument { .. }) => {
                    return Ok((self.jacobian_central(theta)?, false))
                }
                Err(e) => return Err(e),
            };
            if !(self.lo[c]..=self.hi[c]).contains(&theta[c]) {
                continue;
            }
            let o = tg.names.1.iter().position(|n| n == out_name);
            let i = tg.names.0.iter().position(|n| n == in_name);
            let (Some(o), Some(i)) = (o, i) else {
                return Ok((self.jacobian_central(theta)?, false));
            };
            for (k, f) in self.freqs.iter().enumerate() {
                let d = tg
                    .model
                    .at(C64::new(0.0, std::f64::consts::TAU * f), o, i)?;
                if d.h.norm() == 0.0 {
                    return Err(Error::Untrusted {
                        what: "the fit Jacobian".into(),
                        condition: format!("the model's |H| is 0 at {f} Hz"),
                    });
                }
                let g = d.h_p * values[c] / d.h;
                j[(2 * k, c)] = self.sqrt_w[k] * g.re;
                j[(2 * k + 1, c)] = self.sqrt_w[k] * g.im;
            }
        }
        Ok((j, true))
    }

    /// Central differences of the residuals in `θ = ln p` (step [`LOG_STEP`]): the test
    /// reference of the exact Jacobian, and its fallback where no exact tangent exists.
    fn jacobian_central(&self, theta: &[f64]) -> Result<DMatrix<f64>> {
        let n = theta.len();
        let m = 2 * self.freqs.len();
        let mut j = DMatrix::zeros(m, n);
        for c in 0..n {
            let mut tp = theta.to_vec();
            let mut tm = theta.to_vec();
            tp[c] += LOG_STEP;
            tm[c] -= LOG_STEP;
            let rp = self.residuals(&tp)?;
            let rm = self.residuals(&tm)?;
            for i in 0..m {
                j[(i, c)] = (rp[i] - rm[i]) / (2.0 * LOG_STEP);
            }
        }
        Ok(j)
    }
}

struct Problem<'a, 'b> {
    setup: &'b Setup<'a>,
    theta: na34::DVector<f64>,
    error: RefCell<Option<Error>>,
    jacobians: RefCell<usize>,
    /// The lowest ‖r‖² seen and its θ: the fit's last good state.
    best: RefCell<(f64, Vec<f64>)>,
}

impl Problem<'_, '_> {
    fn keep<T>(&self, r: Result<T>) -> Option<T> {
        match r {
            Ok(v) => Some(v),
            Err(e) => {
                self.error.borrow_mut().get_or_insert(e);
                None
            }
        }
    }
}

impl LeastSquaresProblem<f64, na34::Dyn, na34::Dyn> for Problem<'_, '_> {
    type ResidualStorage = na34::VecStorage<f64, na34::Dyn, na34::U1>;
    type JacobianStorage = na34::VecStorage<f64, na34::Dyn, na34::Dyn>;
    type ParameterStorage = na34::VecStorage<f64, na34::Dyn, na34::U1>;

    fn set_params(&mut self, x: &na34::DVector<f64>) {
        self.theta.copy_from(x);
    }

    fn params(&self) -> na34::DVector<f64> {
        self.theta.clone()
    }

    fn residuals(&self) -> Option<na34::DVector<f64>> {
        let r = self.keep(self.setup.residuals(self.theta.as_slice()))?;
        let cost: f64 = r.iter().map(|x| x * x).sum();
        let mut best = self.best.borrow_mut();
        if cost < best.0 {
            *best = (cost, self.theta.as_slice().to_vec());
        }
        Some(na34::DVector::from_vec(r))
    }

    fn jacobian(&self) -> Option<na34::DMatrix<f64>> {
        *self.jacobians.borrow_mut() += 1;
        let j = self.keep(self.setup.jacobian(self.theta.as_slice()))?.0;
        Some(na34::DMatrix::from_column_slice(
            j.nrows(),
            j.ncols(),
            j.as_slice(),
        ))
    }
}

/// The physical range (SI) a parameter of `unit` is kept in.
fn bounds(unit: &str) -> (f64, f64) {
    match PhysicalRange::ALL.iter().find(|r| r.unit == unit) {
        Some(r) => (r.min, r.max),
        // A ratio (`zeta_tot`): a damping ratio must stay below 1.
        None if unit == "1" => (1e-12, 0.999),
        None => (1e-12, 1e12),
    }
}

/// Fits the parameters at `paths` of `space`'s model to `measured`: see the module
/// documentation for the residuals, the solver and the uncertainty.
///
/// Errors: an unknown path (the valid ones closest first), a parameter whose value is not
/// positive, an unknown channel, no measured point in the band, fewer points than parameters.
/// A fit that stops without meeting its tolerance is not an error: it is returned with
/// `converged: false`, the reason, and its last state.
pub fn fit(
    space: &ParameterSpace,
    paths: &[String],
    measured: &Measured,
    options: &FitOptions,
) -> Result<FitResult> {
    if paths.is_empty() {
        return Err(Error::InvalidArgument {
            what: "the fit".into(),
            expected: "at least one parameter to fit".into(),
        });
    }
    let mut index = Vec::new();
    for p in paths {
        let i = space.index(p)?;
        if index.contains(&i) {
            return Err(Error::InvalidArgument {
                what: format!("parameter {p}"),
                expected: "each parameter named once".into(),
            });
        }
        index.push(i);
    }
    let params = space.parameters();
    let start: Vec<f64> = index.iter().map(|&i| params[i].value).collect();
    let mut lo = Vec::new();
    let mut hi = Vec::new();
    for (&i, &p0) in index.iter().zip(&start) {
        let par = &params[i];
        if p0.is_nan() || p0 <= 0.0 {
            return Err(Error::InvalidArgument {
                what: format!("parameter {} = {p0}", par.path),
                expected: "a positive start value: the fit works on ln p (write a positive value in the file)".into(),
            });
        }
        let (a, b) = bounds(par.unit);
        lo.push((a / p0).ln());
        hi.push((b / p0).ln());
    }
    let model = space.base();
    let lm = &model.linear;
    let output = match &options.output {
        Some(n) => lm.output_index(n)?,
        None => match model.default_channels().first() {
            Some(n) => lm.output_index(n)?,
            None if !lm.outputs().is_empty() => 0,
            None => {
                return Err(Error::InvalidArgument {
                    what: "the fit".into(),
                    expected: "a model with an output".into(),
                })
            }
        },
    };
    let input = match &options.input {
        Some(n) => lm.input_index(n)?,
        None => 0,
    };
    if lm.inputs().is_empty() {
        return Err(Error::InvalidArgument {
            what: "the fit".into(),
            expected: "a model with an input".into(),
        });
    }
    let f = &measured.frequencies_hz;
    let (blo, bhi) = match options.band {
        Some((a, b)) => {
            if !(a.is_finite() && b.is_finite() && a < b) {
                return Err(Error::InvalidArgument {
                    what: format!("the band {a} to {b} Hz"),
                    expected: "two finite frequencies, the first below the second".into(),
                });
            }
            (a, b)
        }
        None => match (f.first(), f.last()) {
            (Some(&a), Some(&b)) => (a, b),
            _ => {
                return Err(Error::InvalidArgument {
                    what: "the measured frequency response".into(),
                    expected: "at least one point".into(),
                })
            }
        },
    };
    let keep: Vec<usize> = (0..f.len())
        .filter(|&k| f[k] >= blo && f[k] <= bhi)
        .collect();
    if keep.is_empty() {
        return Err(Error::InvalidArgument {
            what: format!("the band {blo} to {bhi} Hz"),
            expected: format!(
                "measured frequencies inside it (the data run from {} to {} Hz)",
                f.first().copied().unwrap_or(f64::NAN),
                f.last().copied().unwrap_or(f64::NAN)
            ),
        });
    }
    if keep.len() < index.len() {
        return Err(Error::InvalidArgument {
            what: format!("{} measured points in the band", keep.len()),
            expected: format!("at least as many points as parameters ({})", index.len()),
        });
    }
    let setup = Setup {
        space,
        start: start.clone(),
        lo,
        hi,
        output,
        input,
        freqs: keep.iter().map(|&k| f[k]).collect(),
        data: keep.iter().map(|&k| measured.values[k]).collect(),
        sqrt_w: keep
            .iter()
            .map(|&k| measured.weights.as_ref().map_or(1.0, |w| w[k].sqrt()))
            .collect(),
        index,
    };
    let n = paths.len();
    // The start must evaluate: an error here is the model's, reported as is.
    setup.residuals(&vec![0.0; n])?;
    let problem = Problem {
        setup: &setup,
        theta: na34::DVector::zeros(n),
        error: RefCell::new(None),
        jacobians: RefCell::new(0),
        best: RefCell::new((f64::INFINITY, vec![0.0; n])),
    };
    let patience = options.max_evaluations.max(1).div_ceil(n + 1);
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(patience)
        .minimize(problem);
    // The best state seen (the minimiser's own final state when it converged).
    let theta = setup.clamp(&problem.best.borrow().1);
    let converged = report.termination.was_successful();
    let termination = match (&report.termination, problem.error.borrow().as_ref()) {
        (_, Some(e)) if !converged => format!("stopped: a trial model failed: {e}"),
        (TerminationReason::Converged { ftol, xtol }, _) => format!(
            "converged ({})",
            match (ftol, xtol) {
                (true, true) => "residual and step tolerances",
                (true, false) => "residual tolerance",
                _ => "step tolerance",
            }
        ),
        (TerminationReason::ResidualsZero, _) => "converged (residuals zero)".into(),
        (TerminationReason::Orthogonal, _) => "converged (gradient tolerance)".into(),
        (TerminationReason::LostPatience, _) => format!(
            "not converged: the limit of {} residual evaluations was reached",
            options.max_evaluations
        ),
        (t, _) => format!("not converged: {t:?}"),
    };
    let iterations = *problem.jacobians.borrow();
    let r = setup.residuals(&theta)?;
    let (j, exact) = setup.jacobian(&theta)?;
    let m = r.len();
    let rss: f64 = r.iter().map(|x| x * x).sum();
    let values = setup.values(&theta);
    let svd = j.clone().svd(false, true);
    let sv = &svd.singular_values;
    let smax = sv.max();
    let (kmin, smin) = sv.argmin();
    let identifiability_warning = if smax == 0.0 || smin < IDENTIFIABILITY_RATIO * smax {
        let v_t = svd.v_t.as_ref().expect("v_t was asked for");
        let v: Vec<f64> = (0..n).map(|c| v_t[(kmin, c)]).collect();
        let big = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let lead = v.iter().position(|x| x.abs() == big).unwrap_or(0);
        let sign = v[lead].signum();
        let mut terms = Vec::new();
        for (c, &x) in v.iter().enumerate() {
            if x.abs() >= 0.1 * big {
                terms.push(format!("{:+.2}·ln {}", sign * x / big, paths[c]));
            }
        }
        Some(format!(
            "the data do not determine {} (singular values of the Jacobian {:.1e} against {:.1e}): these parameters trade off and their standard errors are not meaningful",
            terms.join(" "),
            smin,
            smax
        ))
    } else {
        None
    };
    let jtj = j.transpose() * &j;
    let s2 = if m > n { rss / (m - n) as f64 } else { 0.0 };
    let cov: Option<DMatrix<f64>> = if smax > 0.0 && smin > 1e-12 * smax {
        jtj.try_inverse().map(|c| c * s2)
    } else {
        None
    };
    let at = |j: usize| theta[j] <= setup.lo[j] || theta[j] >= setup.hi[j];
    let parameters = (0..n)
        .map(|c| FittedParameter {
            path: paths[c].clone(),
            unit: params[setup.index[c]].unit.to_string(),
            start: start[c],
            value: values[c],
            standard_error: cov
                .as_ref()
                .map(|cv| values[c] * cv[(c, c)].max(0.0).sqrt()),
            at_bound: at(c),
        })
        .collect();
    let correlation = cov.as_ref().map(|cv| {
        (0..n)
            .map(|a| {
                (0..n)
                    .map(|b| {
                        let d = (cv[(a, a)] * cv[(b, b)]).sqrt();
                        if d > 0.0 {
                            cv[(a, b)] / d
                        } else if a == b {
                            1.0
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect()
    });
    let fitted = setup.model(&theta)?;
    let (antiresonance_hz, resonance_hz) = extrema(
        &setup,
        &fitted,
        blo.max(f[keep[0]]),
        bhi.min(f[keep[keep.len() - 1]]),
    )?;
    Ok(FitResult {
        output: lm.outputs()[output].name.clone(),
        input: lm.inputs()[input].name.clone(),
        parameters,
        correlation,
        residual_norm: rss.sqrt(),
        residual_rms: (rss / m as f64).sqrt(),
        points: keep.len(),
        band_hz: (blo, bhi),
        evaluations: report.number_of_evaluations,
        iterations,
        converged,
        termination,
        antiresonance_hz,
        resonance_hz,
        identifiability_warning,
        jacobian: if exact {
            "exact (dual-number tangent of the model, ∂H/∂p by the bordered direct solve)".into()
        } else {
            format!("central differences in ln p, step {LOG_STEP:e} (this file's parameters have no exact tangent yet)")
        },
    })
}

/// The fitted model's response on the fit channel at `freqs`.
pub fn model_response(
    space: &ParameterSpace,
    result: &FitResult,
    freqs: &[f64],
) -> Result<Vec<C64>> {
    let model = fitted_space(space, result)?;
    let lm = &model.base().linear;
    let o = lm.output_index(&result.output)?;
    let i = lm.input_index(&result.input)?;
    let r = frequency_response(lm, &[(o, i)], freqs)?;
    Ok(r.channels
        .into_iter()
        .next()
        .map(|c| c.values)
        .unwrap_or_default())
}

/// The file's parameter space with the fitted values set.
pub fn fitted_space(space: &ParameterSpace, result: &FitResult) -> Result<ParameterSpace> {
    let changes = result
        .parameters
        .iter()
        .map(|p| Ok((space.index(&p.path)?, p.value)))
        .collect::<Result<Vec<_>>>()?;
    space.with_values(&changes)
}

/// The deepest interior minimum and highest interior maximum of |H| between `lo` and `hi`:
/// a 400-point logarithmic scan, then golden-section refinement (60 steps, bounded) of the
/// bracket around each.
fn extrema(setup: &Setup, model: &Model, lo: f64, hi: f64) -> Result<(Option<f64>, Option<f64>)> {
    if !(lo > 0.0 && hi > lo) {
        return Ok((None, None));
    }
    const N: usize = 400;
    let grid: Vec<f64> = (0..N)
        .map(|k| lo * (hi / lo).powf(k as f64 / (N - 1) as f64))
        .collect();
    let mags: Vec<f64> = setup
        .response(model, &grid)?
        .iter()
        .map(|h| h.norm())
        .collect();
    let mag = |x: f64| -> Result<f64> { Ok(setup.response(model, &[x])?[0].norm()) };
    let refine = |k: usize, sign: f64| -> Result<f64> {
        // Minimises sign·|H| on [grid[k-1], grid[k+1]].
        let (mut a, mut b) = (grid[k - 1], grid[k + 1]);
        let g = (5f64.sqrt() - 1.0) / 2.0;
        let mut c = b - g * (b - a);
        let mut d = a + g * (b - a);
        let (mut fc, mut fd) = (sign * mag(c)?, sign * mag(d)?);
        for _ in 0..60 {
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = sign * mag(c)?;
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = sign * mag(d)?;
            }
            if (b - a) < 1e-10 * b {
                break;
            }
        }
        Ok(0.5 * (a + b))
    };
    let interior = |better: &dyn Fn(f64, f64) -> bool| -> Option<usize> {
        let mut best: Option<usize> = None;
        for k in 1..N - 1 {
            let local = better(mags[k], mags[k - 1]) && !better(mags[k + 1], mags[k]);
            if local && best.is_none_or(|b| better(mags[k], mags[b])) {
                best = Some(k);
            }
        }
        best
    };
    let kmin = interior(&|x, y| x < y);
    let kmax = interior(&|x, y| x > y);
    Ok((
        kmin.map(|k| refine(k, 1.0)).transpose()?,
        kmax.map(|k| refine(k, -1.0)).transpose()?,
    ))
}

/// Relative complex noise: `D = H (1 + σ (n₁ + i n₂))` with `n₁, n₂` standard normal (Box–Muller
/// from a seeded ChaCha8 stream), for synthetic measurements in tests and examples.
pub fn add_relative_noise(values: &[C64], sigma: f64, seed: u64) -> Vec<C64> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut normal = || {
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    };
    values
        .iter()
        .map(|h| h * C64::new(1.0 + sigma * normal(), sigma * normal()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const HYD: &str = include_str!("../../../examples/braun1980-hydraulic.toml");
    const MECH: &str = include_str!("../../../examples/braun1980-mechanical.toml");

    fn synthetic(space: &ParameterSpace, freqs: &[f64]) -> Vec<C64> {
        let m = space.base();
        let o = m.linear.output_index(&m.default_channels()[0]).unwrap();
        frequency_response(&m.linear, &[(o, 0)], freqs)
            .unwrap()
            .channels[0]
            .values
            .clone()
    }

    fn log_freqs(lo: f64, hi: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64))
            .collect()
    }

    fn off_start(space: &ParameterSpace, paths: &[&str], factor: f64) -> ParameterSpace {
        let ch: Vec<(usize, f64)> = paths
            .iter()
            .enumerate()
            .map(|(j, p)| {
                let i = space.index(p).unwrap();
                let f = if j % 2 == 0 { factor } else { 1.0 / factor };
                (i, space.parameters()[i].value * f)
            })
            .collect();
        space.with_values(&ch).unwrap()
    }

    fn case(src: &str) -> (ParameterSpace, Vec<String>) {
        let space = ParameterSpace::from_toml(src).unwrap();
        let names: Vec<String> = space.parameters().iter().map(|p| p.path.clone()).collect();
        let damping = if names.iter().any(|n| n == "isolator.zeta_tot") {
            "isolator.zeta_tot"
        } else {
            names.iter().find(|n| n.starts_with("isolator.c")).unwrap()
        };
        let paths = vec![
            "isolator.k_d".to_string(),
            damping.to_string(),
            "isolator.m_d".to_string(),
        ];
        (space, paths)
    }

    #[test]
    fn the_exact_jacobian_equals_central_differences() {
        use nalgebra::DVector;
        // Reference: Richardson central differences of the residuals (step below): agreement
        // to 1e-6 of the column's largest entry plus 3e-8 (the residuals' round-off / h).
        // Away from the data (θ ≠ 0) so that the residuals are not zero.
        for src in [HYD, MECH] {
            let space = ParameterSpace::from_toml(src).unwrap();
            let index: Vec<usize> = space
                .parameters()
                .iter()
                .enumerate()
                .filter(|(_, p)| p.value > 0.0 && p.path != "rotor.rpm")
                .map(|(i, _)| i)
                .collect();
            let freqs = log_freqs(5.0, 80.0, 30);
            let data = synthetic(&space, &freqs);
            let o = space
                .base()
                .linear
                .output_index(&space.base().default_channels()[0])
                .unwrap();
            let n = index.len();
            let setup = Setup {
                space: &space,
                start: index.iter().map(|&i| space.parameters()[i].value).collect(),
                index,
                lo: vec![-5.0; n],
                hi: vec![5.0; n],
                output: o,
                input: 0,
                sqrt_w: vec![1.0; freqs.len()],
                freqs,
                data,
            };
            let theta: Vec<f64> = (0..n).map(|j| 0.05 * ((j % 3) as f64 - 1.0)).collect();
            let (exact, is_exact) = setup.jacobian(&theta).unwrap();
            assert!(is_exact);
            // Richardson-extrapolated central differences, h = 1e-3: truncation O(h⁴) ≈
            // 1e-12, round-off of the residuals (~1e-11 where the weak air spring and the stiff
            // isolator spring meet, at the low frequencies) / h ≈ 1e-8. (The plain step of
            // `jacobian_central`, 1e-5, would amplify that round-off to 1e-6.)
            let h = 1e-3;
            let d = |h: f64, c: usize| {
                let (mut tp, mut tm) = (theta.clone(), theta.clone());
                tp[c] += h;
                tm[c] -= h;
                let (rp, rm) = (setup.residuals(&tp).unwrap(), setup.residuals(&tm).unwrap());
                DVector::from_iterator(rp.len(), (0..rp.len()).map(|i| (rp[i] - rm[i]) / (2.0 * h)))
            };
            let mut cd = DMatrix::zeros(exact.nrows(), n);
            for c in 0..n {
                // Near the lightly damped resonance ln H moves fast (|∂r/∂θ| ≈ 50 for
                // ζ = 0.002): there it varies on a scale 1/|J| in θ, and the step shrinks with it.
                let hc = h / exact.column(c).amax().max(1.0);
                cd.set_column(c, &((d(hc, c) * 4.0 - d(2.0 * hc, c)) / 3.0));
            }
            // The fallback agrees too, to its own accuracy.
            let plain = setup.jacobian_central(&theta).unwrap();
            assert!((&plain - &exact).amax() <= 1e-4 * exact.amax());
            for c in 0..n {
                let scale = (0..exact.nrows())
                    .map(|r| cd[(r, c)].abs())
                    .fold(0.0, f64::max);
                for r in 0..exact.nrows() {
                    assert!(
                        (exact[(r, c)] - cd[(r, c)]).abs() <= 1e-6 * scale + 3e-8,
                        "{}: row {r}: exact {} vs central {}",
                        space.parameters()[setup.index[c]].path,
                        exact[(r, c)],
                        cd[(r, c)]
                    );
                }
            }
        }
    }

    #[test]
    fn noise_free_data_recovered_exactly_from_20_percent_off() {
        for src in [HYD, MECH] {
            let (space, paths) = case(src);
            let freqs = log_freqs(5.0, 80.0, 150);
            let d = synthetic(&space, &freqs);
            let refs: Vec<&str> = paths.iter().map(|s| s.as_str()).collect();
            let start = off_start(&space, &refs, 1.2);
            let r = fit(
                &start,
                &paths,
                &Measured::new(freqs, d, None).unwrap(),
                &FitOptions::default(),
            )
            .unwrap();
            assert!(r.converged, "{}", r.termination);
            for p in &r.parameters {
                let truth = space.parameters()[space.index(&p.path).unwrap()].value;
                assert!(
                    ((p.value - truth) / truth).abs() < 1e-6,
                    "{}: {} vs {truth}",
                    p.path,
                    p.value
                );
            }
            assert!(r.residual_rms < 1e-8, "{}", r.residual_rms);
            assert!(r.identifiability_warning.is_none());
            assert!(r.antiresonance_hz.is_some() && r.resonance_hz.is_some());
        }
    }

    /// Runs `trials` noisy fits of each isolator; returns the worst coverage (fraction within
    /// 3 standard errors) and the worst ratio of mean standard error to the spread.
    fn monte_carlo(trials: u64) -> (f64, f64) {
        let mut worst_cover: f64 = 1.0;
        let mut worst_ratio: f64 = 1.0;
        for src in [HYD, MECH] {
            let (space, paths) = case(src);
            let freqs = log_freqs(5.0, 80.0, 120);
            let clean = synthetic(&space, &freqs);
            let truth: Vec<f64> = paths
                .iter()
                .map(|p| space.parameters()[space.index(p).unwrap()].value)
                .collect();
            let n = paths.len();
            let mut inside = vec![0usize; n];
            let mut vals = vec![Vec::new(); n];
            let mut ses = vec![Vec::new(); n];
            for seed in 0..trials {
                let d = add_relative_noise(&clean, 0.01, seed);
                let r = fit(
                    &space,
                    &paths,
                    &Measured::new(freqs.clone(), d, None).unwrap(),
                    &FitOptions::default(),
                )
                .unwrap();
                assert!(r.converged, "{}", r.termination);
                for (j, p) in r.parameters.iter().enumerate() {
                    let se = p.standard_error.unwrap();
                    if (p.value - truth[j]).abs() <= 3.0 * se {
                        inside[j] += 1;
                    }
                    vals[j].push(p.value);
                    ses[j].push(se);
                }
            }
            for j in 0..n {
                let t = trials as f64;
                let mean = vals[j].iter().sum::<f64>() / t;
                let sd =
                    (vals[j].iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (t - 1.0)).sqrt();
                let se = ses[j].iter().sum::<f64>() / t;
                worst_cover = worst_cover.min(inside[j] as f64 / t);
                let ratio = se / sd;
                if (ratio - 1.0).abs() > (worst_ratio - 1.0).abs() {
                    worst_ratio = ratio;
                }
                eprintln!(
                    "{}: coverage {:.3}, se/spread {:.3}",
                    paths[j],
                    inside[j] as f64 / t,
                    ratio
                );
            }
        }
        (worst_cover, worst_ratio)
    }

    #[test]
    fn two_hundred_noisy_trials_cover_the_truth_and_standard_errors_match_the_spread() {
        // 1 % relative complex noise, 200 seeds per isolator (about 5 s in a debug build).
        // Coverage of 3 standard errors is 99.7 % in theory (≥ 95 % asked); the spread of 200
        // samples is itself uncertain by about 1/√400 = 5 %, far inside the 30 % asked.
        let (cover, ratio) = monte_carlo(200);
        assert!(cover >= 0.95, "coverage {cover}");
        assert!((ratio - 1.0).abs() < 0.3, "se/spread {ratio}");
    }

    #[test]
    fn bad_inputs_are_errors() {
        let (space, paths) = case(HYD);
        let freqs = log_freqs(5.0, 80.0, 20);
        let d = synthetic(&space, &freqs);
        let m = Measured::new(freqs.clone(), d.clone(), None).unwrap();
        let band = FitOptions {
            band: Some((200.0, 300.0)),
            ..FitOptions::default()
        };
        let e = fit(&space, &paths, &m, &band).unwrap_err().to_string();
        assert!(e.contains("measured frequencies inside it"), "{e}");
        let e = fit(
            &space,
            &["isolator.k_dd".into()],
            &m,
            &FitOptions::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("isolator.k_d"), "{e}");
        let few = Measured::new(freqs[..2].to_vec(), d[..2].to_vec(), None).unwrap();
        let e = fit(&space, &paths, &few, &FitOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("at least as many points as parameters"), "{e}");
        let mut f2 = freqs.clone();
        f2.swap(3, 4);
        let e = Measured::new(f2, d.clone(), None).unwrap_err().to_string();
        assert!(e.contains("not increasing at point 4"), "{e}");
        let mut d2 = d.clone();
        d2[5] = C64::new(f64::NAN, 0.0);
        let e = Measured::new(freqs.clone(), d2, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("point 5"), "{e}");
        let e = fit(&space, &["isolator.k_p".into()], &m, &FitOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("positive start value"), "{e}");
    }

    #[test]
    fn a_too_short_budget_says_not_converged_and_reports_its_state() {
        let (space, paths) = case(HYD);
        let freqs = log_freqs(5.0, 80.0, 60);
        let d = synthetic(&space, &freqs);
        let refs: Vec<&str> = paths.iter().map(|s| s.as_str()).collect();
        let start = off_start(&space, &refs, 1.5);
        let o = FitOptions {
            max_evaluations: 2,
            ..FitOptions::default()
        };
        let r = fit(&start, &paths, &Measured::new(freqs, d, None).unwrap(), &o).unwrap();
        assert!(!r.converged);
        assert!(
            r.termination.starts_with("not converged"),
            "{}",
            r.termination
        );
        assert!(r.parameters.iter().all(|p| p.value.is_finite()));
    }

    #[test]
    fn a_parameter_the_data_cannot_see_is_named() {
        // k_z = 800 N/m beside k_d = 1.55e6 N/m: its effect on the transmissibility is
        // about 1e-5 of k_d's (singular values 2e-3 against 2e2).
        let (space, _) = case(HYD);
        let freqs = log_freqs(5.0, 80.0, 60);
        let d = synthetic(&space, &freqs);
        let paths = vec!["isolator.k_d".to_string(), "isolator.k_z".to_string()];
        let r = fit(
            &space,
            &paths,
            &Measured::new(freqs, d, None).unwrap(),
            &FitOptions::default(),
        )
        .unwrap();
        let w = r.identifiability_warning.expect("a warning");
        assert!(w.contains("ln isolator.k_z"), "{w}");
    }
}
