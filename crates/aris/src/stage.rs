//! Further spring–mass stages on an isolator's force generator: two-frequency (and more)
//! antiresonance isolation.
//!
//! The paper names the step itself (section 5): "possibility for two-frequency isolation by
//! simple addition of a second spring-mass system". A stage is a mass `m` (kg) attached by a
//! spring `k` (N/m) and a damper `c` (N s/m) to the pendulum mass: the coordinate z_D of both
//! isolators (for the mechanical one, z_D is the bar point at the pendulum mass, x = R_D).
//! Its elements, on combinations like everything else:
//!
//! | element | acts on |
//! |---|---|
//! | m (`isolator.stage.N.m`) | z_sN |
//! | k, c (`isolator.stage.N.k`, `.c`) | z_sN − z_D |
//!
//! # The closed form of a one-stage isolator
//!
//! At e^{iωt}, x = ω², undamped, the stage's own equation `−m x z_s + k (z_s − z_D) = 0` gives
//! `z_s = k z_D / (k − m x)`, and its force on the pendulum mass is
//! `k (z_D − z_s) = −x · [m k / (k − m x)] · z_D`. The stage acts on z_D alone, and the only
//! other inertia on z_D is M_D itself (Appendix A: the bar inertia I_D sits on φ_D, and the
//! bearings, springs and the lever act through stiffness combinations; Appendix B: M_D on z_D,
//! the rest stiffness). Eliminating z_s (a Schur complement, exact) therefore replaces M_D by
//! the dynamic mass
//!
//! ```text
//! M_D(x) = M_D + m k / (k − m x)
//! ```
//!
//! in the dynamic stiffness, and nothing else changes. The path's zeros are the zeros of the
//! cofactor of the (R, F) entry times det of the eliminated block; the cofactor is affine in
//! the z_D diagonal entry, so the tuning equation of the bare isolator, solved for the mass as
//! `M_D = M_req(x)` (Eq. 2 or 5), holds with M_D(x) in place of M_D. Writing both equations
//! as `M_req(x) = N(x) / (x D(x))` with
//!
//! ```text
//! mechanical (Eq. 2, compliances g = 1/k):
//!   N(x) = k_tot [k_T*(g_F + g_R) + 1] − x I_D* [k_D (g_F + g_R) + 1]          = n₀ + n₁ x
//!   D(x) = k_D [(k_T* − x I_D*) g_F g_R + (Q−1)² g_R + Q² g_F] + Q(Q−1)       = d₀ + d₁ x
//! hydraulic (Eq. 5, g_v = 1/k_v):
//!   N = k_tot (k_z g_v + 1),  D = (k_D + k_p + k_s Q²) g_v + Q(Q−1)            (n₁ = d₁ = 0)
//! ```
//!
//! and multiplying `M_D + m k/(k − m x) = N/(x D)` by `x D (k − m x)`, the undamped
//! antiresonances are the positive roots of
//!
//! ```text
//! P(x) = [k (M_D + m) − M_D m x] · x (d₀ + d₁ x) − (k − m x)(n₀ + n₁ x) = p₃x³ + p₂x² + p₁x + p₀
//! p₀ = −k n₀,   p₁ = k (M_D + m) d₀ − k n₁ + m n₀,
//! p₂ = k (M_D + m) d₁ − M_D m d₀ + m n₁,   p₃ = −M_D m d₁.
//! ```
//!
//! For the hydraulic isolator, and for the mechanical one whose bearings are rigid or whose
//! bar has no inertia (d₁ = 0), P is a quadratic in ω²: two antiresonances, one on each side
//! of the stage's own frequency √(k/m) (its discriminant is
//! `(k M_D − A m)² + k² m² + 2 k m (k M_D + A m) > 0` with A = n₀/d₀, so both roots are real
//! and positive). The mechanical isolator with bar inertia and flexible bearings already has
//! two antiresonances without a stage (Eq. 2's second root); with one it has three: P is a
//! cubic. `tests/two_frequency.rs` holds these roots against the model's zeros (1e-9).
//!
//! # Tuning to two targets
//!
//! Given x₁ = ω₁² < x₂ = ω₂², a stage mass ratio μ = m/M_D and y = k/m (the stage's frequency
//! squared), the two conditions `M_D [1 + μ y/(y − x_i)] = R_i`, R_i = M_req(x_i), divide to
//! one quadratic in y (ρ = R₁/R₂, c = 1 + μ):
//!
//! ```text
//! c (1 − ρ) y² − [c (x₂ − ρ x₁) + x₁ − ρ x₂] y + (1 − ρ) x₁ x₂ = 0,
//! ```
//!
//! then `M_D = R₁ (y − x₁)/(c y − x₁)`, m = μ M_D, k = m y. Real roots exist only up to a largest
//! mass ratio μ_max (the discriminant, a quadratic in c, vanishes there; for the hydraulic
//! isolator ρ = x₂/x₁ = r and μ_max = (r − 1)²/(4r), 0.5625 for targets an octave apart). Both
//! roots lie between x₁ and x₂: the *upper* branch puts the stage's frequency nearer f₂ and
//! leaves the pendulum mass near its one-frequency value (as μ → 0, M_D → R₁ and the stage
//! becomes a small absorber at f₂), the *lower* branch nearer f₁ with a light pendulum. The
//! default is the upper branch with μ = μ_max/2 (μ = 0.5 where the targets set no limit): the
//! stage is as heavy as the feasible range comfortably allows, which widens the notches, and
//! moving μ changes both notches smoothly.

use crate::error::{Error, Result};
use crate::isolator::Isolator;
use crate::tangent::{ElementSink, Part, Scalar};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// A spring–mass stage attached to the pendulum mass.
///
/// Generic over the scalar like the isolators (`f64` by default; a dual number for the exact
/// tangent of [`crate::tangent`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stage<T = f64> {
    /// Stage mass m, kg.
    pub m: T,
    /// Stage spring k (to the pendulum mass), N/m.
    pub k: T,
    /// Stage damper c (beside k), N s/m.
    pub c: T,
}

/// The stages with each value `v` of key `stage.N.m|k|c` replaced by `f(key, v)` (the
/// isolators' `map`).
pub fn map_stages<U>(stages: &[Stage], f: &impl Fn(&str, f64) -> U) -> Vec<Stage<U>> {
    stages
        .iter()
        .enumerate()
        .map(|(j, s)| Stage {
            m: f(&format!("stage.{}.m", j + 1), s.m),
            k: f(&format!("stage.{}.k", j + 1), s.k),
            c: f(&format!("stage.{}.c", j + 1), s.c),
        })
        .collect()
}

impl Stage {
    /// The stage's own natural frequency on a fixed pendulum mass, √(k/m)/2π, Hz.
    pub fn frequency_hz(&self) -> f64 {
        (self.k / self.m).sqrt() / TWO_PI
    }
}

/// Adds each stage's coordinate (`{prefix}z_s1`, `{prefix}z_s2`, …) and its elements
/// (`{prefix}isolator.stage.N.m`, `.k`, `.c`), attached to the pendulum mass coordinate `zd`.
/// Returns the stage coordinates.
pub fn add_stages<T: Scalar, S: ElementSink<T>>(
    stages: &[Stage<T>],
    model: &mut S,
    prefix: &str,
    zd: usize,
) -> Result<Vec<usize>> {
    let one = T::one();
    let mut out = Vec::with_capacity(stages.len());
    for (j, s) in stages.iter().enumerate() {
        let n = j + 1;
        let zs = model.coordinate(&format!("{prefix}z_s{n}"));
        let p = |q: &str| format!("{prefix}isolator.stage.{n}.{q}");
        let rel = vec![(zs, one), (zd, -one)];
        model.element(p("m"), Part::Inertia(s.m), vec![(zs, one)])?;
        model.element(p("k"), Part::Spring(s.k), rel.clone())?;
        model.element(p("c"), Part::Damper(s.c), rel)?;
        out.push(zs);
    }
    Ok(out)
}

/// The stages of an isolator.
pub fn stages_of(iso: &Isolator) -> &[Stage] {
    match iso {
        Isolator::Mechanical(m) => &m.stages,
        Isolator::Hydraulic(h) => &h.stages,
    }
}

fn compliance(k: f64) -> f64 {
    if k.is_infinite() {
        0.0
    } else {
        1.0 / k
    }
}

/// The bare isolator's tuning equation solved for the pendulum mass (Eq. 2 or 5):
/// `M_req(x) = (n₀ + n₁ x) / (x (d₀ + d₁ x))`, x = ω² (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TuningRequirement {
    /// n₀, N/m.
    pub n0: f64,
    /// n₁, kg.
    pub n1: f64,
    /// d₀, 1.
    pub d0: f64,
    /// d₁, s² (kg per N/m).
    pub d1: f64,
}

impl TuningRequirement {
    /// The coefficients of the isolator's exact tuning equation (stages ignored).
    pub fn of(iso: &Isolator) -> Self {
        match iso {
            Isolator::Mechanical(m) => {
                let q = m.lever_ratio();
                let (gf, gr) = (compliance(m.k_f), compliance(m.k_r));
                let (kts, ids, kd) = (m.k_t_star(), m.i_d_star(), m.k_d);
                Self {
                    n0: m.k_tot() * (kts * (gf + gr) + 1.0),
                    n1: -ids * (kd * (gf + gr) + 1.0),
                    d0: kd * (kts * gf * gr + (q - 1.0).powi(2) * gr + q * q * gf) + q * (q - 1.0),
                    d1: -kd * ids * gf * gr,
                }
            }
            Isolator::Hydraulic(h) => {
                let q = h.area_ratio();
                let gv = compliance(h.k_v);
                Self {
                    n0: h.k_tot() * (h.k_z * gv + 1.0),
                    n1: 0.0,
                    d0: (h.k_d + h.k_p + h.k_s * q * q) * gv + q * (q - 1.0),
                    d1: 0.0,
                }
            }
        }
    }

    /// M_req(x), kg: the pendulum mass that tunes the bare isolator to ω² = x.
    pub fn mass_at(&self, x: f64) -> f64 {
        (self.n0 + self.n1 * x) / (x * (self.d0 + self.d1 * x))
    }
}

/// The coefficients `[p₀, p₁, p₂, p₃]` of P(x) (module docs) for a pendulum mass `m_d` and one
/// stage.
pub fn one_stage_polynomial(req: &TuningRequirement, m_d: f64, s: &Stage) -> [f64; 4] {
    let (m, k) = (s.m, s.k);
    let e0 = k * (m_d + m);
    let e1 = -m_d * m;
    [
        -k * req.n0,
        e0 * req.d0 - k * req.n1 + m * req.n0,
        e0 * req.d1 + e1 * req.d0 + m * req.n1,
        e1 * req.d1,
    ]
}

/// P(x) evaluated in its product form (no cancellation of the expanded coefficients).
fn p_eval(req: &TuningRequirement, m_d: f64, s: &Stage, x: f64) -> f64 {
    (s.k * (m_d + s.m) - m_d * s.m * x) * x * (req.d0 + req.d1 * x)
        - (s.k - s.m * x) * (req.n0 + req.n1 * x)
}

/// The positive real roots of `p₀ + p₁x + p₂x² + p₃x³` (degree ≤ 3), ascending, each polished by
/// a bounded Newton iteration on `f`.
fn positive_roots(p: [f64; 4], f: impl Fn(f64) -> f64) -> Vec<f64> {
    let d = |x: f64| p[1] + 2.0 * p[2] * x + 3.0 * p[3] * x * x;
    let mut roots: Vec<f64> = Vec::new();
    if p[3] == 0.0 {
        // Quadratic, cancellation-free.
        let (a, b, c) = (p[2], p[1], p[0]);
        if a == 0.0 {
            if b != 0.0 {
                roots.push(-c / b);
            }
        } else {
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                let q = -0.5 * (b + b.signum() * disc.sqrt());
                if q != 0.0 {
                    roots.push(q / a);
                    roots.push(c / q);
                }
            }
        }
    } else {
        // Cubic: eigenvalues of the companion matrix of the polynomial in t = x / σ, σ the
        // magnitude of the smallest root's estimate |p₀/p₁|, so the companion is balanced.
        let sigma = if p[1] != 0.0 {
            (p[0] / p[1]).abs()
        } else {
            1.0
        };
        let q = [
            p[0] / (p[3] * sigma.powi(3)),
            p[1] / (p[3] * sigma.powi(2)),
            p[2] / (p[3] * sigma),
        ];
        let comp = nalgebra::Matrix3::new(0.0, 0.0, -q[0], 1.0, 0.0, -q[1], 0.0, 1.0, -q[2]);
        for l in comp.complex_eigenvalues().iter() {
            if l.im.abs() <= 1e-6 * l.norm() {
                roots.push(l.re * sigma);
            }
        }
    }
    let mut out: Vec<f64> = Vec::new();
    for mut x in roots.into_iter().filter(|x| x.is_finite() && *x > 0.0) {
        for _ in 0..50 {
            let dx = f(x) / d(x);
            if !dx.is_finite() {
                break;
            }
            let next = x - dx;
            if next.is_nan() || next <= 0.0 {
                break;
            }
            x = next;
            if dx.abs() <= 4.0 * f64::EPSILON * x {
                break;
            }
        }
        if !out.iter().any(|r| (r - x).abs() <= 1e-12 * x) {
            out.push(x);
        }
    }
    out.sort_by(f64::total_cmp);
    out
}

/// The undamped antiresonances (Hz, ascending) of an isolator with exactly one stage, by the
/// closed form of the module docs.
pub fn one_stage_antiresonances_hz(iso: &Isolator) -> Result<Vec<f64>> {
    let stages = stages_of(iso);
    let [s] = stages else {
        return Err(Error::InvalidArgument {
            what: format!(
                "the one-stage closed form of an isolator with {} stages",
                stages.len()
            ),
            expected: "exactly one `[[isolator.stage]]`".into(),
        });
    };
    let req = TuningRequirement::of(iso);
    let m_d = iso.pendulum_mass();
    let p = one_stage_polynomial(&req, m_d, s);
    let roots = positive_roots(p, |x| p_eval(&req, m_d, s, x));
    if roots.is_empty() {
        return Err(Error::NoTuning {
            reason: "the one-stage tuning polynomial has no positive root".into(),
        });
    }
    Ok(roots.into_iter().map(|x| x.sqrt() / TWO_PI).collect())
}

/// Which of the two stage frequencies that meet both targets (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageBranch {
    /// Stage frequency nearer f₂, pendulum mass near its one-frequency value (default).
    Upper,
    /// Stage frequency nearer f₁, light pendulum.
    Lower,
}

/// The free choices of [`two_frequency_tuning`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoFrequencyOptions {
    /// Stage mass ratio μ = m / M_D; `None`: μ_max / 2 (0.5 where the targets set no limit).
    pub stage_mass_ratio: Option<f64>,
    /// The branch.
    pub branch: StageBranch,
}

impl Default for TwoFrequencyOptions {
    fn default() -> Self {
        Self {
            stage_mass_ratio: None,
            branch: StageBranch::Upper,
        }
    }
}

/// A two-frequency design: the pendulum mass and one stage putting the undamped
/// antiresonances at both targets.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoFrequencyDesign {
    /// The targets f₁ < f₂, Hz.
    pub targets_hz: [f64; 2],
    /// Pendulum mass M_D, kg.
    pub m_d: f64,
    /// The stage (its damper kept from the input isolator's stage, else 0).
    pub stage: Stage,
    /// The stage mass ratio μ = m / M_D used.
    pub stage_mass_ratio: f64,
    /// The largest μ for which these targets can be met (`None`: no limit).
    pub max_stage_mass_ratio: Option<f64>,
    /// The branch used.
    pub branch: StageBranch,
    /// The designed isolator (the input with M_D and the stage replaced).
    pub isolator: Isolator,
    /// Every undamped antiresonance of the designed isolator by the closed form, Hz.
    pub antiresonances_hz: Vec<f64>,
}

/// The largest stage mass ratio for which the y-quadratic has real roots: the smaller root
/// c > 1 of its discriminant `D(c) = p²c² + (2pq − 4(1−ρ)²x₁x₂) c + q²`, p = x₂ − ρx₁,
/// q = x₁ − ρx₂ (D(1) = (1−ρ)²(x₂−x₁)² > 0).
fn max_mass_ratio(x1: f64, x2: f64, rho: f64) -> Option<f64> {
    let (p, q) = (x2 - rho * x1, x1 - rho * x2);
    let w = 4.0 * (1.0 - rho).powi(2) * x1 * x2;
    let (a, b, c) = (p * p, 2.0 * p * q - w, q * q);
    if a <= 1e-14 * (b.abs() + c) {
        // Linear: b c + q² = 0 (b < 0 since pq ≤ 0 here).
        return (b < 0.0).then(|| -c / b - 1.0);
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let r = -0.5 * (b + b.signum() * disc.sqrt());
    let mut cs = [r / a, c / r];
    cs.sort_by(f64::total_cmp);
    cs.into_iter().find(|&c| c > 1.0).map(|c| c - 1.0)
}

/// Tunes an isolator to two targets `f1_hz < f2_hz` with one stage: M_D, m, k by the closed
/// form of the module docs; the input's other parameters are kept. Errors: targets not
/// finite and positive, f₂ ≤ f₁, μ out of range, an isolator with more than one stage, or no
/// physical solution (M_req ≤ 0 at a target, μ above μ_max, a designed value ≤ 0), each saying
/// why. The designed isolator's antiresonances are recomputed by the closed form and must
/// meet the targets to 1e-9, else [`Error::Untrusted`].
pub fn two_frequency_tuning(
    iso: &Isolator,
    f1_hz: f64,
    f2_hz: f64,
    opts: &TwoFrequencyOptions,
) -> Result<TwoFrequencyDesign> {
    for (name, f) in [("f_1", f1_hz), ("f_2", f2_hz)] {
        if !(f.is_finite() && f > 0.0) {
            return Err(Error::InvalidArgument {
                what: format!("target {name} = {f} Hz"),
                expected: "a finite frequency above 0 Hz".into(),
            });
        }
    }
    if f2_hz <= f1_hz {
        return Err(Error::InvalidArgument {
            what: format!("targets f_1 = {f1_hz} Hz, f_2 = {f2_hz} Hz"),
            expected: "f_2 above f_1 (give the lower target first)".into(),
        });
    }
    let existing = stages_of(iso);
    if existing.len() > 1 {
        return Err(Error::InvalidArgument {
            what: format!(
                "two-target tuning of an isolator with {} stages",
                existing.len()
            ),
            expected: "at most one `[[isolator.stage]]` (the tuning designs one stage)".into(),
        });
    }
    let c_stage = existing.first().map_or(0.0, |s| s.c);
    let req = TuningRequirement::of(iso);
    let (x1, x2) = ((TWO_PI * f1_hz).powi(2), (TWO_PI * f2_hz).powi(2));
    let (r1, r2) = (req.mass_at(x1), req.mass_at(x2));
    for (f, r) in [(f1_hz, r1), (f2_hz, r2)] {
        if !(r.is_finite() && r > 0.0) {
            return Err(Error::NoTuning {
                reason: format!(
                    "the bare isolator's tuning equation needs M_D = {r:.6e} kg at {f} Hz: the bar inertia alone already tunes it below this target, so no positive pendulum and stage mass can"
                ),
            });
        }
    }
    let rho = r1 / r2;
    let mu_max = max_mass_ratio(x1, x2, rho);
    let mu = match opts.stage_mass_ratio {
        Some(mu) => {
            if !(mu.is_finite() && mu > 0.0) {
                return Err(Error::InvalidArgument {
                    what: format!("stage mass ratio μ = {mu}"),
                    expected: "a finite ratio m / M_D above 0".into(),
                });
            }
            mu
        }
        None => mu_max.map_or(0.5, |m| 0.5 * m),
    };
    let c = 1.0 + mu;
    let a2 = c * (1.0 - rho);
    let a1 = -(c * (x2 - rho * x1) + x1 - rho * x2);
    let a0 = (1.0 - rho) * x1 * x2;
    let disc = a1 * a1 - 4.0 * a2 * a0;
    if disc < 0.0 || a2 == 0.0 {
        return Err(Error::NoTuning {
            reason: format!(
                "no stage of mass ratio μ = {mu} puts antiresonances at both {f1_hz} Hz and {f2_hz} Hz{}",
                mu_max.map_or(String::new(), |m| format!(
                    ": the largest stage mass ratio for these targets is μ_max = {m:.6}"
                ))
            ),
        });
    }
    let qq = -0.5 * (a1 + a1.signum() * disc.sqrt());
    let mut ys = [qq / a2, a0 / qq];
    ys.sort_by(f64::total_cmp);
    let y = match opts.branch {
        StageBranch::Upper => ys[1],
        StageBranch::Lower => ys[0],
    };
    let m_d = r1 * (y - x1) / (c * y - x1);
    let m = mu * m_d;
    let k = m * y;
    if !(m_d.is_finite() && m_d > 0.0 && y.is_finite() && y > 0.0 && k > 0.0) {
        return Err(Error::NoTuning {
            reason: format!(
                "the two-target tuning gives M_D = {m_d:.6e} kg, stage k = {k:.6e} N/m for μ = {mu}: not a physical design (both must be above 0); try the other branch or another μ"
            ),
        });
    }
    let stage = Stage { m, k, c: c_stage };
    let mut designed = iso.clone();
    match &mut designed {
        Isolator::Mechanical(mm) => {
            mm.m_d = m_d;
            mm.stages = vec![stage];
        }
        Isolator::Hydraulic(h) => {
            h.m_d = m_d;
            h.stages = vec![stage];
        }
    }
    let antiresonances_hz = one_stage_antiresonances_hz(&designed)?;
    for f in [f1_hz, f2_hz] {
        let best = antiresonances_hz
            .iter()
            .map(|a| (a / f - 1.0).abs())
            .fold(f64::INFINITY, f64::min);
        if best > 1e-9 {
            return Err(Error::Untrusted {
                what: "the two-target tuning".into(),
                condition: format!(
                    "the designed isolator's antiresonances {antiresonances_hz:?} Hz miss the target {f} Hz by {best:.3e} (relative; 1e-9 allowed)"
                ),
            });
        }
    }
    Ok(TwoFrequencyDesign {
        targets_hz: [f1_hz, f2_hz],
        m_d,
        stage,
        stage_mass_ratio: mu,
        max_stage_mass_ratio: mu_max,
        branch: opts.branch,
        isolator: designed,
        antiresonances_hz,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hydraulic_mass_ratio_limit_is_the_closed_form() {
        // ρ = x₂/x₁ = r for the hydraulic isolator: μ_max = (r − 1)²/(4r).
        let (x1, x2) = (1.0e4, 4.0e4);
        let mu = max_mass_ratio(x1, x2, 4.0).unwrap();
        assert!((mu - 9.0 / 16.0).abs() < 1e-12, "{mu}");
    }

    #[test]
    fn quadratic_and_cubic_roots() {
        // (x − 1)(x − 3) and (x − 1)(x − 3)(x − 7), scaled.
        let p2 = [3.0, -4.0, 1.0, 0.0];
        let r = positive_roots(p2, |x| (x - 1.0) * (x - 3.0));
        assert_eq!(r.len(), 2);
        assert!((r[0] - 1.0).abs() < 1e-14 && (r[1] - 3.0).abs() < 1e-14);
        let p3 = [-21.0e6, 31.0e4, -11.0e2, 1.0];
        let f = |x: f64| (x - 100.0) * (x - 300.0) * (x - 700.0);
        let r = positive_roots(p3, f);
        assert_eq!(r.len(), 3, "{r:?}");
        for (a, b) in r.iter().zip([100.0, 300.0, 700.0]) {
            assert!((a / b - 1.0).abs() < 1e-13, "{r:?}");
        }
    }
}
