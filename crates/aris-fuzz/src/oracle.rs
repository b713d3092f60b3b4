//! The oracle: what must hold for every model file the validator accepts.
//!
//! A rejected file (`Err` from [`Model::from_toml`]) is always a valid outcome, and so is an
//! analysis that returns an `Err` naming its condition (singular, improper, no inertia, …).
//! A panic, a hang (caught by [`crate::harness`]) or an `Ok` with a non-finite or inconsistent
//! number is a failure. For an accepted model the checks are, in order:
//!
//! | check | what must hold | against what |
//! |---|---|---|
//! | `validate.finite` | assembled M, C, K, G and the reduced M, C, K, B finite | — |
//! | `modes.finite` | every eigenvalue, frequency, ζ and shape finite | — |
//! | `modes.damping` | ζ ≥ −max(1e-6, min(1e-3, 10 ε max\|λ\|/\|λ\|)) for a passive model (every element ≥ 0, which the validator enforces) | physics: a passive system does not gain energy |
//! | `modes.eigenvalue` | σ_min(λ²M + λC + K) ≤ 1e-6 (\|λ\|²‖M‖ + \|λ\|‖C‖ + ‖K‖) on the reduced coordinates | the second-order equations, independent of the state-space path |
//! | `modes.residual` | ‖(λ²M + λC + K) q‖ ≤ 1e-6 (\|λ\|²‖M‖ + \|λ\|‖C‖ + ‖K‖) ‖q‖, q = Nᵀ·shape | the same, for the shape |
//! | `modes.rigid_count` | number of rigid-body modes = n − rank[G; springs with k > 0] | an exact, scale-free structural rank (rank Σ kᵢ aᵢaᵢᵀ = rank [aᵢ] for kᵢ > 0), so no stiffness threshold; 6 (+ mechanisms) for a free-free system file; skipped if that rank is itself ambiguous (a singular value of the unit rows in 1e-10..1e-6) |
//! | `modes.rigid_shape` | ‖K q‖ ≤ 1e-8 ‖K‖ ‖q‖ for each rigid-body shape | — |
//! | `frf.finite`, `frf.statespace` | direct FRF finite at five frequencies 0.73–311 Hz, every output × the first and last input; the state-space `C (iωI − A)⁻¹ B + D` equals it to max(1e-6, 100 ε κ) × max(the path's largest \|H\|, the size of the terms this H is summed from), κ the larger condition number of the two solves | two independent paths |
//! | `zeros.finite` | every zero of up to four outputs (the first three and the last) ← first input finite | — |
//! | `tuning.finite`, `tuning.closed_form` | each isolator's undamped model zeros contain each root of the paper's exact closed form (Eq. 2 / 5) to 1e-6 relative, or 1e3·ε·(k_max/k_min) over the model's springs where that is larger (the accuracy the assembled matrices allow) | the paper's equations |
//! | `time.finite`, `time.steady` | one exact step (Δt = 1/(64 f_max), as the CLI) from rest and from the steady state is finite; from the steady state it equals Σ Im{H A e^{iωt}} of the direct FRF to max(1e-6, 100 ε κ) × max(the amplitude, the terms both paths sum) | the frequency response |
//!
//! The time step is skipped when ‖A‖ + ‖b‖·max amplitude + max ω > 1e30 (the matrix whose
//! exponential the simulation takes; nalgebra's `exp()` does not return beyond about 1e38) unless `ARIS_FUZZ_TIME_ALL=1` or [`Options::time_all`] is set.

use std::fmt;

use aris::config::{Kind, Model};
use aris::frf::{frequency_response, C64};
use aris::nalgebra::{DMatrix, DVector};
use aris::statespace::StateSpace;
use aris::system::{ElementKind, LinearModel, Reduced};
use aris::time::{evaluate_steady, simulate, steady_state, Excitation, Start, TimeOptions};

/// A violated check: which one, and the numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct OracleFailure {
    /// The check's name, e.g. `modes.damping` (see the module docs).
    pub check: &'static str,
    /// What was computed and what was expected.
    pub detail: String,
}

impl fmt::Display for OracleFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.check, self.detail)
    }
}

impl std::error::Error for OracleFailure {}

fn fail<T>(check: &'static str, detail: impl Into<String>) -> Result<T, OracleFailure> {
    Err(OracleFailure {
        check,
        detail: detail.into(),
    })
}

/// What the oracle did with one input (for statistics; failures are the `Err` side).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Report {
    /// The validator accepted the file.
    pub accepted: bool,
    /// The validator's error, when it rejected the file.
    pub rejected: Option<String>,
    /// Analyses that returned an `Err` (allowed): `(analysis, error)`.
    pub analysis_errors: Vec<(&'static str, String)>,
    /// The time step was skipped because ‖A‖ + ‖b‖·max amplitude + max ω exceeded 1e30.
    pub time_skipped: bool,
}

/// Tunables of the oracle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Run the time step even when the exponentiated matrix's norm exceeds 1e30 (nalgebra's
    /// `exp()` may then never return).
    pub time_all: bool,
}

impl Default for Options {
    /// `time_all` from `ARIS_FUZZ_TIME_ALL=1`.
    fn default() -> Self {
        Options {
            time_all: std::env::var("ARIS_FUZZ_TIME_ALL").is_ok_and(|v| v == "1"),
        }
    }
}

/// Frequencies (Hz) of the FRF comparison: spread over the range the models live in.
pub const FRF_HZ: [f64; 5] = [0.73, 4.3, 19.1, 77.7, 311.0];
/// Relative tolerance of every "two paths agree" check.
pub const REL_TOL: f64 = 1e-6;
/// How negative a passive model's damping ratio may come out (rounding); more for a mode far
/// below the largest (10 ε max|λ| / |λ|), but never more than 1e-3.
pub const ZETA_TOL: f64 = 1e-6;
/// ‖A‖ + ‖b‖·max amplitude + max ω beyond which the time step is skipped unless asked for.
pub const TIME_NORM_LIMIT: f64 = 1e30;

/// Parses, validates and, if accepted, runs every check. `Ok(())` if the file is rejected or
/// every check holds.
pub fn check_model_text(text: &str) -> Result<(), OracleFailure> {
    check_model_text_with(text, &Options::default()).map(|_| ())
}

/// As [`check_model_text`], with options, returning what happened.
pub fn check_model_text_with(text: &str, opts: &Options) -> Result<Report, OracleFailure> {
    let mut rep = Report::default();
    let model = match Model::from_toml(text) {
        Ok(m) => m,
        Err(e) => {
            rep.rejected = Some(e.to_string());
            return Ok(rep);
        }
    };
    rep.accepted = true;
    check_model(&model, opts, &mut rep)?;
    Ok(rep)
}

/// Parses and validates only: for an accepted file, the assembled matrices are finite and
/// the constraint reduction either succeeds with finite matrices or says why not.
pub fn check_validation_text(text: &str) -> Result<Report, OracleFailure> {
    let mut rep = Report::default();
    let model = match Model::from_toml(text) {
        Ok(m) => m,
        Err(e) => {
            rep.rejected = Some(e.to_string());
            return Ok(rep);
        }
    };
    rep.accepted = true;
    check_assembly(&model.linear, &mut rep)?;
    Ok(rep)
}

/// `x ≤ tol`, false for NaN: a NaN never passes a check.
fn within(x: f64, tol: f64) -> bool {
    x <= tol
}

fn all_finite(m: &DMatrix<f64>) -> bool {
    m.iter().all(|x| x.is_finite())
}

fn c_finite(z: C64) -> bool {
    z.re.is_finite() && z.im.is_finite()
}

fn check_assembly(lm: &LinearModel, rep: &mut Report) -> Result<Option<Reduced>, OracleFailure> {
    let asm = lm.assemble();
    for (name, m) in [("M", &asm.m), ("C", &asm.c), ("K", &asm.k), ("G", &asm.g)] {
        if !all_finite(m) {
            return fail(
                "validate.finite",
                format!("the accepted model's assembled {name} has a non-finite entry: {m}"),
            );
        }
    }
    match lm.reduce() {
        Ok(r) => {
            for (name, m) in [("M", &r.m), ("C", &r.c), ("K", &r.k), ("B", &r.b)] {
                if !all_finite(m) {
                    return fail(
                        "validate.finite",
                        format!("the reduced {name} has a non-finite entry: {m}"),
                    );
                }
            }
            Ok(Some(r))
        }
        Err(e) => {
            rep.analysis_errors.push(("reduce", e.to_string()));
            Ok(None)
        }
    }
}

/// Runs every check on a validated model.
pub fn check_model(model: &Model, opts: &Options, rep: &mut Report) -> Result<(), OracleFailure> {
    let lm = &model.linear;
    let Some(r) = check_assembly(lm, rep)? else {
        return Ok(());
    };
    check_modes(model, &r, rep)?;
    check_frf(lm, &r, rep)?;
    check_zeros(lm, rep)?;
    check_tuning(model, rep)?;
    check_time(model, &r, opts, rep)?;
    Ok(())
}

/// Every element value ≥ 0 (the validator enforces it; checked again, not assumed).
fn passive(lm: &LinearModel) -> bool {
    lm.elements().iter().all(|e| match e.kind {
        ElementKind::Inertia(v) | ElementKind::Spring(v) | ElementKind::Damper(v) => v >= 0.0,
        ElementKind::Rigid => true,
        // Validated symmetric PSD when the block was made; checked again here.
        ElementKind::Matrix(_) => e.block.as_ref().is_some_and(|b| {
            b.values()
                .clone()
                .symmetric_eigenvalues()
                .iter()
                .all(|&l| l >= -1e-9 * b.values().norm())
        }),
    })
}

/// The structural rigid-body count: n − rank of the stacked, row-normalised coefficient
/// vectors of the rigid links and of the springs with k > 0. `Err(singular values)` when the
/// rank is ambiguous (a singular value between 1e-10 and 1e-6: nearly parallel combinations).
pub fn structural_rigid_count(lm: &LinearModel) -> Result<usize, Vec<f64>> {
    let n = lm.coordinates().len();
    let mut rows: Vec<DVector<f64>> = Vec::new();
    for e in lm.elements() {
        // A stiffness matrix block: its pattern terms are its rows.
        if let (ElementKind::Matrix(target), Some(b)) = (e.kind, &e.block) {
            if target == aris::system::MatrixTarget::Stiffness {
                for t in b.terms() {
                    let mut a = DVector::<f64>::zeros(n);
                    for &(l, c) in t {
                        a[e.on[l].0] += c;
                    }
                    rows.push(a);
                }
            }
            continue;
        }
        let keep = match e.kind {
            ElementKind::Spring(k) => k > 0.0,
            ElementKind::Rigid => true,
            _ => false,
        };
        if !keep {
            continue;
        }
        let mut a = DVector::<f64>::zeros(n);
        for &(i, c) in &e.on {
            a[i] += c;
        }
        let norm = a.norm();
        if norm > 0.0 && norm.is_finite() {
            rows.push(a / norm);
        }
    }
    if rows.is_empty() {
        return Ok(n);
    }
    let mut a = DMatrix::<f64>::zeros(rows.len(), n);
    for (i, r) in rows.iter().enumerate() {
        a.set_row(i, &r.transpose());
    }
    let sv = a.svd(false, false).singular_values;
    let smax = sv.iter().cloned().fold(0.0_f64, f64::max);
    let mut rank = 0;
    let mut ambiguous = false;
    for &s in sv.iter() {
        if s > 1e-6 * smax {
            rank += 1;
        } else if s > 1e-10 * smax {
            ambiguous = true;
        }
    }
    if ambiguous {
        return Err(sv.iter().cloned().collect());
    }
    Ok(n - rank)
}

/// Rank of the reduced K by SVD with the library's own relative threshold (1e-10), for the
/// failure message only.
fn svd_rigid_count(k: &DMatrix<f64>) -> usize {
    let sv = k.clone().svd(false, false).singular_values;
    let smax = sv.iter().cloned().fold(0.0_f64, f64::max);
    sv.iter()
        .filter(|&&s| s <= 1e-10 * smax || smax == 0.0)
        .count()
}

fn cnorm(m: &DMatrix<f64>) -> f64 {
    m.norm()
}

fn check_modes(model: &Model, r: &Reduced, rep: &mut Report) -> Result<(), OracleFailure> {
    let lm = &model.linear;
    let md = match aris::modes::modes(lm) {
        Ok(m) => m,
        Err(e) => {
            rep.analysis_errors.push(("modes", e.to_string()));
            return Ok(());
        }
    };
    let n_states = StateSpace::from_reduced(lm, r)
        .map(|s| s.n_states())
        .unwrap_or(0);
    let wmax = md
        .modes
        .iter()
        .map(|m| m.eigenvalue.norm())
        .fold(0.0_f64, f64::max);
    for (j, m) in md.modes.iter().enumerate() {
        let finite = c_finite(m.eigenvalue)
            && m.frequency_hz.is_finite()
            && m.damped_frequency_hz.is_finite()
            && m.damping_ratio.is_finite()
            && m.shape.iter().all(|&z| c_finite(z));
        if !finite {
            return fail(
                "modes.finite",
                format!(
                    "mode {}: λ = {}, f = {} Hz, ζ = {}, shape {:?}",
                    j + 1,
                    m.eigenvalue,
                    m.frequency_hz,
                    m.damping_ratio,
                    m.shape
                ),
            );
        }
    }
    if passive(lm) {
        for (j, m) in md.modes.iter().enumerate() {
            // Rounding moves Re λ by about ε·max|λ|: allowed up to 1e-3 in ζ, never more,
            // so a mode with ζ = −1 (a positive real root) is always reported.
            let rounding = 10.0 * f64::EPSILON * wmax / m.eigenvalue.norm().max(f64::MIN_POSITIVE);
            let tol = ZETA_TOL.max(rounding.min(1e-3));
            if m.damping_ratio < -tol {
                return fail(
                    "modes.damping",
                    format!(
                        "passive model, mode {} of {}: ζ = {:e} < −{tol:e} (λ = {:e}, f = {:e} Hz; largest |λ| {:e}, {} states)",
                        j + 1,
                        md.modes.len(),
                        m.damping_ratio,
                        m.eigenvalue,
                        m.frequency_hz,
                        wmax,
                        n_states
                    ),
                );
            }
        }
    }
    // Eigen residual on the second-order equations (reduced coordinates q = Nᵀ z).
    let (nm, nc, nk) = (cnorm(&r.m), cnorm(&r.c), cnorm(&r.k));
    let nt = r.basis.transpose();
    for (j, m) in md.modes.iter().enumerate() {
        let z = DVector::from_iterator(m.shape.len(), m.shape.iter().cloned());
        let ntc = nt.map(|x| C64::new(x, 0.0));
        let q = &ntc * &z;
        let lam = m.eigenvalue;
        let p = DMatrix::from_fn(r.m.nrows(), r.m.ncols(), |a, b| {
            lam * lam * r.m[(a, b)] + lam * r.c[(a, b)] + C64::new(r.k[(a, b)], 0.0)
        });
        let scale1 = lam.norm_sqr() * nm + lam.norm() * nc + nk;
        let sv = p.clone().svd(false, false).singular_values;
        let smin = sv.iter().cloned().fold(f64::INFINITY, f64::min);
        if !within(smin, REL_TOL * scale1) {
            return fail(
                "modes.eigenvalue",
                format!(
                    "mode {} (λ = {:e}, f = {:e} Hz, ζ = {:e}) is no eigenvalue of the second-order equations: σ_min(λ²M + λC + K) = {:e} > {REL_TOL:e} × (|λ|²‖M‖ + |λ|‖C‖ + ‖K‖) = {:e} (‖M‖ {:e}, ‖C‖ {:e}, ‖K‖ {:e})",
                    j + 1,
                    lam,
                    m.frequency_hz,
                    m.damping_ratio,
                    smin,
                    REL_TOL * scale1,
                    nm,
                    nc,
                    nk
                ),
            );
        }
        let res = (&p * &q).norm();
        let scale = scale1 * q.norm();
        if !within(res, REL_TOL * scale) {
            return fail(
                "modes.residual",
                format!(
                    "mode {} (λ = {:e}, f = {:e} Hz, ζ = {:e}): ‖(λ²M + λC + K) q‖ = {:e} > {:e} × {:e} (‖M‖ {:e}, ‖C‖ {:e}, ‖K‖ {:e}, ‖q‖ {:e})",
                    j + 1,
                    lam,
                    m.frequency_hz,
                    m.damping_ratio,
                    res,
                    REL_TOL,
                    scale,
                    nm,
                    nc,
                    nk,
                    q.norm()
                ),
            );
        }
    }
    // Rigid-body modes.
    for (j, shape) in md.rigid_body.iter().enumerate() {
        if shape.iter().any(|x| !x.is_finite()) {
            return fail(
                "modes.finite",
                format!("rigid-body shape {}: {shape:?}", j + 1),
            );
        }
        let z = DVector::from_column_slice(shape);
        let q = &nt * &z;
        let res = (&r.k * &q).norm();
        if !within(res, 1e-8 * nk * q.norm()) {
            return fail(
                "modes.rigid_shape",
                format!(
                    "rigid-body shape {} of {}: ‖K q‖ = {:e} > 1e-8 × ‖K‖ {:e} × ‖q‖ {:e}: {shape:?}",
                    j + 1,
                    md.rigid_body.len(),
                    res,
                    nk,
                    q.norm()
                ),
            );
        }
    }
    let free_free_system = matches!(&model.kind, Kind::System(s) if !s.fuselage.fixed);
    match structural_rigid_count(lm) {
        Ok(expected) => {
            if free_free_system && expected < 6 {
                // A free-free assembly moves rigidly in 6 ways whatever its stiffnesses; a
                // spring that strains under one of them is not rotation-invariant.
                return fail(
                    "modes.rigid_count",
                    format!(
                        "free-free system: the assembled springs leave only {expected} strain-free motions (structural rank), not 6; the library reports {} rigid-body modes (SVD of the reduced K with threshold 1e-10 gives {})",
                        md.rigid_body.len(),
                        svd_rigid_count(&r.k)
                    ),
                );
            }
            if md.rigid_body.len() != expected {
                return fail(
                    "modes.rigid_count",
                    format!(
                        "the library reports {} rigid-body modes, expected {} (structural rank{}; SVD of the reduced K with threshold 1e-10 gives {}); {} vibration modes, {} states",
                        md.rigid_body.len(),
                        expected,
                        if free_free_system { ", free-free system: 6 + mechanisms" } else { "" },
                        svd_rigid_count(&r.k),
                        md.modes.len(),
                        n_states
                    ),
                );
            }
        }
        Err(_ambiguous) => {}
    }
    Ok(())
}

/// 2-norm condition number of a complex matrix (∞ if singular).
fn cond(m: DMatrix<C64>) -> f64 {
    let sv = m.svd(false, false).singular_values;
    let smax = sv.iter().cloned().fold(0.0_f64, f64::max);
    let smin = sv.iter().cloned().fold(f64::INFINITY, f64::min);
    if smin > 0.0 {
        smax / smin
    } else {
        f64::INFINITY
    }
}

/// One frequency of the direct path: the responses of every pair, the size of the terms each
/// response is summed from (Σ |coefficient · Q|: cancellation below ε times this is noise),
/// and the condition number of the dynamic stiffness.
struct DirectPoint {
    f: f64,
    h: Vec<C64>,
    terms: Vec<f64>,
    kappa: f64,
}

fn check_frf(lm: &LinearModel, r: &Reduced, rep: &mut Report) -> Result<(), OracleFailure> {
    if lm.inputs().is_empty() || lm.outputs().is_empty() {
        return Ok(());
    }
    // Every output from the first and the last input (a system file's hub_fx and hub_mz:
    // all six hub loads would triple the cost for little more coverage).
    let ni = lm.inputs().len();
    let inputs: Vec<usize> = if ni > 1 { vec![0, ni - 1] } else { vec![0] };
    let pairs: Vec<(usize, usize)> = (0..lm.outputs().len())
        .flat_map(|o| inputs.iter().map(move |&i| (o, i)))
        .collect();
    // Direct path, one frequency at a time (a singular frequency is an allowed Err).
    let mut direct: Vec<DirectPoint> = Vec::new();
    for &f in &FRF_HZ {
        let w = 2.0 * std::f64::consts::PI * f;
        match frequency_response(lm, &pairs, &[f]) {
            Ok(fr) => {
                let h: Vec<C64> = fr.channels.iter().map(|c| c.values[0]).collect();
                if let Some((k, v)) = h.iter().enumerate().find(|(_, v)| !c_finite(**v)) {
                    let (o, i) = pairs[k];
                    return fail(
                        "frf.finite",
                        format!(
                            "direct H({} ← {}) at {f} Hz = {v}",
                            lm.outputs()[o].name,
                            lm.inputs()[i].name
                        ),
                    );
                }
                let q = aris::frf::solve_at(r, w).ok();
                let terms = pairs
                    .iter()
                    .map(|&(o, i)| {
                        let (out, Some(q)) = (&r.outputs[o], q.as_ref()) else {
                            return 0.0;
                        };
                        (0..q.nrows())
                            .map(|k| {
                                (C64::new(
                                    out.displacement[k] - w * w * out.acceleration[k],
                                    w * out.velocity[k],
                                ) * q[(k, i)])
                                    .norm()
                            })
                            .sum()
                    })
                    .collect();
                let n = r.m.nrows();
                let z = DMatrix::from_fn(n, n, |a, b| {
                    C64::new(r.k[(a, b)] - w * w * r.m[(a, b)], w * r.c[(a, b)])
                });
                direct.push(DirectPoint {
                    f,
                    h,
                    terms,
                    kappa: cond(z),
                });
            }
            Err(e) => rep.analysis_errors.push(("frf", e.to_string())),
        }
    }
    if direct.is_empty() {
        return Ok(());
    }
    let ss = match StateSpace::from_reduced(lm, r) {
        Ok(ss) => ss,
        Err(e) => {
            rep.analysis_errors.push(("statespace", e.to_string()));
            return Ok(());
        }
    };
    let nx = ss.n_states();
    let kappa_ss: Vec<f64> = direct
        .iter()
        .map(|p| {
            let w = 2.0 * std::f64::consts::PI * p.f;
            cond(DMatrix::from_fn(nx, nx, |a, b| {
                C64::new(-ss.a[(a, b)], if a == b { w } else { 0.0 })
            }))
        })
        .collect();
    for (k, &(o, i)) in pairs.iter().enumerate() {
        if !ss.proper[o] {
            continue;
        }
        let hmax = direct.iter().map(|p| p.h[k].norm()).fold(0.0_f64, f64::max);
        for (p, &kss) in direct.iter().zip(&kappa_ss) {
            let w = 2.0 * std::f64::consts::PI * p.f;
            let h_d = p.h[k];
            let h_ss = ss.transfer_at(o, i, w);
            // Both paths are accurate to about ε·κ of the system each solves: the tolerance
            // is 1e-6, or 100 ε κ if larger, of the path's largest |H| or of the terms this
            // response is summed from, whichever is larger (an antiresonance cancels them).
            let rel = REL_TOL.max(100.0 * f64::EPSILON * p.kappa.max(kss));
            let tol = rel * hmax.max(p.terms[k]);
            let ok = match h_ss {
                Some(h) => c_finite(h) && (h - h_d).norm() <= tol,
                None => false,
            };
            if !ok {
                return fail(
                    "frf.statespace",
                    format!(
                        "H({} ← {}) at {} Hz: state space {:?} vs direct {:e}; |difference| {:e} > {rel:e} × max(max|H| on the path {:e}, terms {:e}) (κ direct {:e}, κ state space {:e})",
                        lm.outputs()[o].name,
                        lm.inputs()[i].name,
                        p.f,
                        h_ss,
                        h_d,
                        h_ss.map_or(f64::NAN, |h| (h - h_d).norm()),
                        hmax,
                        p.terms[k],
                        p.kappa,
                        kss
                    ),
                );
            }
        }
    }
    Ok(())
}

/// The outputs whose zeros are computed: all of them for up to four, else the first three
/// and the last (a system file's zeros cost about 0.1 s per path in the test profile).
fn zero_outputs(lm: &LinearModel) -> Vec<usize> {
    let n = lm.outputs().len();
    if n <= 4 {
        (0..n).collect()
    } else {
        vec![0, 1, 2, n - 1]
    }
}

fn check_zeros(lm: &LinearModel, rep: &mut Report) -> Result<(), OracleFailure> {
    if lm.inputs().is_empty() {
        return Ok(());
    }
    for o in zero_outputs(lm) {
        match aris::zeros::path_zeros(lm, o, 0) {
            Ok(pz) => {
                let bad = pz.antiresonances.iter().find(|z| {
                    !(c_finite(z.s) && z.frequency_hz.is_finite() && z.damping_ratio.is_finite())
                });
                if let Some(z) = bad {
                    return fail(
                        "zeros.finite",
                        format!("path {} ← {}: zero {:?}", pz.output, pz.input, z),
                    );
                }
                if pz.real.iter().any(|x| !x.is_finite()) {
                    return fail(
                        "zeros.finite",
                        format!(
                            "path {} ← {}: real zeros {:?}",
                            pz.output, pz.input, pz.real
                        ),
                    );
                }
            }
            Err(e) => rep.analysis_errors.push(("zeros", e.to_string())),
        }
    }
    Ok(())
}

fn check_tuning(model: &Model, rep: &mut Report) -> Result<(), OracleFailure> {
    let tunings = match aris::tuning::tune(model, None) {
        Ok(t) => t,
        Err(e) => {
            rep.analysis_errors.push(("tuning", e.to_string()));
            return Ok(());
        }
    };
    for t in &tunings {
        let zs = t
            .model
            .antiresonances
            .iter()
            .chain(&t.model_undamped.antiresonances);
        for z in zs {
            if !(c_finite(z.s) && z.frequency_hz.is_finite() && z.damping_ratio.is_finite()) {
                return fail(
                    "tuning.finite",
                    format!("isolator `{}`: model zero {:?}", t.name, z),
                );
            }
        }
        let cf = &t.closed_form;
        if cf.exact_hz.iter().any(|f| !f.is_finite()) || !cf.simplified_hz.is_finite() {
            return fail(
                "tuning.finite",
                format!(
                    "isolator `{}`: closed forms exact {:?}, simplified {}",
                    t.name, cf.exact_hz, cf.simplified_hz
                ),
            );
        }
        let model_hz: Vec<f64> = t
            .model_undamped
            .antiresonances
            .iter()
            .map(|z| z.frequency_hz)
            .collect();
        // The accuracy contract of a zero: 1e-6, or what the model's stiffness spread allows
        // (the assembled matrices carry a soft spring beside a stiff one only to ε·k_max/k_min;
        // no method on M, C, K does better).
        let (kmin, kmax) = model
            .linear
            .elements()
            .iter()
            .filter_map(|e| match e.kind {
                aris::system::ElementKind::Spring(k) if k > 0.0 => {
                    Some(k * e.on.iter().map(|(_, a)| a * a).sum::<f64>())
                }
                _ => None,
            })
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), k| {
                (lo.min(k), hi.max(k))
            });
        let spread = if kmin.is_finite() && kmin > 0.0 {
            kmax / kmin
        } else {
            1.0
        };
        let tol = REL_TOL.max(1e3 * f64::EPSILON * spread);
        for &e in &cf.exact_hz {
            let found = model_hz.iter().any(|&m| (m - e).abs() <= tol * e.abs());
            if !found {
                return fail(
                    "tuning.closed_form",
                    format!(
                        "isolator `{}`: {} gives {e} Hz, the undamped model's antiresonances are {model_hz:?} Hz (real zeros {:?}, {} at the origin)",
                        t.name,
                        cf.exact_equation,
                        t.model_undamped.real,
                        t.model_undamped.at_origin
                    ),
                );
            }
        }
    }
    Ok(())
}

fn check_time(
    model: &Model,
    r: &Reduced,
    opts: &Options,
    rep: &mut Report,
) -> Result<(), OracleFailure> {
    let lm = &model.linear;
    if lm.inputs().is_empty() {
        return Ok(());
    }
    let ss = match StateSpace::new(lm) {
        Ok(ss) => ss,
        Err(e) => {
            rep.analysis_errors.push(("time", e.to_string()));
            return Ok(());
        }
    };
    let exc = match &model.rotor {
        Some(r) => r.excitation(),
        None => Excitation::single(0, 10.0, 1.0),
    };
    // The simulation takes exp() of [[A, B·amplitudes], [0, S(ω)]]: bound that, not only A
    // (a rotor amplitude of 1e308 hangs it as surely as a stiffness of 1e100 does).
    let a_norm = ss.a.norm();
    let amp_max = exc
        .harmonics
        .iter()
        .map(|h| h.amplitude.abs())
        .fold(0.0, f64::max);
    let w_max = exc
        .harmonics
        .iter()
        .map(|h| 2.0 * std::f64::consts::PI * h.frequency_hz.abs())
        .fold(0.0, f64::max);
    let exo_norm = a_norm + ss.b.column(exc.input).norm() * amp_max + w_max;
    if !within(exo_norm, TIME_NORM_LIMIT) && !opts.time_all {
        rep.time_skipped = true;
        return Ok(());
    }
    // The CLI's default step: 64 samples per period of the highest harmonic.
    let fmax = exc
        .harmonics
        .iter()
        .map(|h| h.frequency_hz)
        .fold(0.0_f64, f64::max);
    let dt = 1.0 / (64.0 * fmax);
    // The steady state's size in each output's terms, Σ_h Σ_j |C_oj X_hj|: cancellation
    // below 1e-9 of it is rounding.
    let nx = ss.n_states();
    let mut terms = vec![0.0; ss.c.nrows()];
    let mut kappa: f64 = 0.0;
    for h in &exc.harmonics {
        let w = 2.0 * std::f64::consts::PI * h.frequency_hz;
        let m = DMatrix::from_fn(nx, nx, |a, b| {
            C64::new(-ss.a[(a, b)], if a == b { w } else { 0.0 })
        });
        let rhs =
            ss.b.column(exc.input)
                .map(|b| C64::new(b * h.amplitude, 0.0));
        if let Some(x) = m.lu().solve(&rhs) {
            for (o, t) in terms.iter_mut().enumerate() {
                *t += (0..nx).map(|j| (x[j] * ss.c[(o, j)]).norm()).sum::<f64>()
                    + ss.d[(o, exc.input)].abs() * h.amplitude;
            }
        }
        // The direct path's terms and conditioning too: the reference is only as good as
        // the dynamic-stiffness solve behind it.
        let n = r.m.nrows();
        let z = DMatrix::from_fn(n, n, |a, b| {
            C64::new(r.k[(a, b)] - w * w * r.m[(a, b)], w * r.c[(a, b)])
        });
        kappa = kappa.max(cond(z));
        if let Ok(q) = aris::frf::solve_at(r, w) {
            for (o, t) in terms.iter_mut().enumerate() {
                let out = &r.outputs[o];
                *t += h.amplitude
                    * (0..q.nrows())
                        .map(|k| {
                            (C64::new(
                                out.displacement[k] - w * w * out.acceleration[k],
                                w * out.velocity[k],
                            ) * q[(k, exc.input)])
                                .norm()
                        })
                        .sum::<f64>();
            }
        }
    }
    let rel = REL_TOL.max(100.0 * f64::EPSILON * kappa);
    for start in [Start::FromRest, Start::SteadyState] {
        let th = match simulate(
            lm,
            &exc,
            &TimeOptions {
                dt,
                duration: dt,
                start,
            },
        ) {
            Ok(th) => th,
            Err(e) => {
                rep.analysis_errors.push(("time", e.to_string()));
                continue;
            }
        };
        for (o, y) in th.outputs.iter().enumerate() {
            if y.iter().any(|v| !v.is_finite()) {
                return fail(
                    "time.finite",
                    format!(
                        "{:?} start, output `{}`: samples {y:?} (‖A‖ = {a_norm:e})",
                        start,
                        lm.outputs()[o].name
                    ),
                );
            }
        }
        if th.input.iter().chain(&th.t).any(|v| !v.is_finite()) {
            return fail(
                "time.finite",
                format!("{start:?} start: input {:?}", th.input),
            );
        }
        if start == Start::SteadyState {
            let y_ss = match steady_state(lm, &exc) {
                Ok(y) => y,
                Err(e) => {
                    rep.analysis_errors.push(("steady_state", e.to_string()));
                    continue;
                }
            };
            for (o, yo) in y_ss.iter().enumerate() {
                if !ss.proper[o] {
                    continue;
                }
                let amp: f64 = yo.iter().map(|z| z.norm()).sum();
                for (k, &t) in th.t.iter().enumerate() {
                    let expect = evaluate_steady(yo, &exc, t);
                    let got = th.outputs[o][k];
                    if !within((got - expect).abs(), rel * amp.max(terms[o])) {
                        return fail(
                            "time.steady",
                            format!(
                                "output `{}` at t = {t} s from the steady state: simulated {got:e}, frequency response gives {expect:e}; |difference| {:e} > {rel:e} × max(amplitude {amp:e}, terms {:e}) (κ {kappa:e}, ‖A‖ = {a_norm:e}, Δt = {dt:e} s)",
                                lm.outputs()[o].name,
                                (got - expect).abs(),
                                terms[o]
                            ),
                        );
                    }
                }
            }
        }
    }
    Ok(())
}
