//! The modal path: one eigendecomposition of the first-order system, then a sum over poles.
//!
//! With `ẋ = A x + B u`, `y = C x + D u` from [`crate::statespace::StateSpace`] (constraints
//! eliminated, massless coordinates condensed; its outputs mean the same `d·z + v·ż + a·z̈`
//! as the direct path's) and `A = V Λ V⁻¹` (faer `Mat::eigen`, columns of V of unit norm),
//!
//! ```text
//! H(iω) = D + C (iωI − A)⁻¹ B = D + Σ_k r_k / (iω − λ_k),   r_k = (C v_k)(w_k B)
//! ```
//!
//! with `w_k` the rows of V⁻¹. The residues are computed once per channel, so a frequency
//! costs one complex reciprocal per mode (shared by the channels) and one complex
//! multiply-add per mode and channel: about `8·n_x + 8·n_x·n_ch` real flops and `n_x`
//! divisions, `n_x` the number of states (2n for n massive coordinates).
//!
//! Refused (the caller falls back to the direct path and says why) when an output is improper,
//! when the state-space form or the eigensolver fails, or when the eigenvector matrix is
//! ill-conditioned: `κ₁(V) = ‖V‖₁‖V⁻¹‖₁ > 1e6` (a defective or nearly defective system — a
//! Jordan block, e.g. a critically damped mode or an undamped rigid-body direction — whose
//! modal sum loses about `ε·κ(V)` of the channel's size; 1e6 keeps that below 1e-9 with
//! margin for the eigensolver's own backward error).

use faer::linalg::solvers::DenseSolveCore;
use nalgebra::DMatrix;

use super::C64;
use crate::statespace::StateSpace;
use crate::system::{symmetrize, LinearModel, Reduced, ReducedOutput};

/// Undamped rigid-body directions R (`K R = 0`, `C R = 0`, decided on the element patterns)
/// split off exactly: with E a basis of `{e : Rᵀ M e = 0}` (which holds every massless
/// direction), `[R E]ᵀ Z [R E] = diag(s² RᵀMR, EᵀZE)`, so
///
/// ```text
/// H(s) = y(s) R (RᵀMR)⁻¹ Rᵀ b / s² + (the model projected on E)(s)
/// ```
///
/// and the double pole at 0 (a Jordan block of the first-order form, which would make V
/// singular) never reaches the eigensolver. Returns the projected model and `R (RᵀMR)⁻¹ Rᵀ`.
fn split_rigid(r: &Reduced) -> Option<(Reduced, DMatrix<f64>)> {
    let rd = r.rigid_body_directions();
    if rd.ncols() == 0 {
        return None;
    }
    let cp = symmetrize(rd.transpose() * &r.c_pattern * &rd);
    if !crate::psd::psd_split(&cp).pivots.is_empty() {
        return None; // a damped rigid direction: simple poles at 0, left to the eigensolver
    }
    let mrr = symmetrize(rd.transpose() * &r.m * &rd);
    let g = crate::psd::spd_inverse(&mrr)?;
    let n = r.m.nrows();
    // P = I − R G Rᵀ M projects onto {Rᵀ M e = 0} along R; E: its left singular vectors.
    let p = DMatrix::identity(n, n) - &rd * &g * rd.transpose() * &r.m;
    let svd = p.svd(true, false);
    let u = svd.u?;
    let smax = svd.singular_values.max();
    let keep: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&j| svd.singular_values[j] > 1e-8 * smax)
        .collect();
    if keep.len() + rd.ncols() != n {
        return None;
    }
    let e = DMatrix::from_fn(n, keep.len(), |i, j| u[(i, keep[j])]);
    let et = e.transpose();
    let proj = |a: &DMatrix<f64>| symmetrize(&et * a * &e);
    let row = |v: &nalgebra::RowDVector<f64>| v * &e;
    let reduced = Reduced {
        basis: &r.basis * &e,
        m: proj(&r.m),
        c: proj(&r.c),
        k: proj(&r.k),
        m_pattern: proj(&r.m_pattern),
        c_pattern: proj(&r.c_pattern),
        k_pattern: proj(&r.k_pattern),
        b: &et * &r.b,
        outputs: r
            .outputs
            .iter()
            .map(|o| ReducedOutput {
                displacement: row(&o.displacement),
                velocity: row(&o.velocity),
                acceleration: row(&o.acceleration),
            })
            .collect(),
    };
    Some((reduced, &rd * g * rd.transpose()))
}

/// Largest accepted `κ₁(V)`.
pub(crate) const KAPPA_MAX: f64 = 1e6;

/// Poles and residues of the requested channels.
#[derive(Debug, Clone)]
pub(crate) struct ModalPlan {
    /// Real and imaginary parts of the poles.
    lr: Vec<f64>,
    li: Vec<f64>,
    /// Per channel: residues (re, im per pole) and the feedthrough.
    res: Vec<(Vec<f64>, Vec<f64>, f64)>,
    /// Points closer than this to a pole (relative part, absolute part) use the direct path.
    near_rel: f64,
    near_abs: f64,
    /// κ₁(V), for the report.
    pub kappa: f64,
    /// Split-off rigid-body part per channel, `(ρ_d, ρ_v, ρ_a)`: `ρ_d/s² + ρ_v/s + ρ_a`,
    /// and below which ω the double pole at 0 is too near (the direct path decides there).
    rigid: Option<(Vec<[f64; 3]>, f64)>,
}

impl ModalPlan {
    /// The modal form of `pairs`, or the reason it is refused.
    pub fn new(
        model: &LinearModel,
        r: &Reduced,
        pairs: &[(usize, usize)],
    ) -> std::result::Result<Self, String> {
        let split = split_rigid(r);
        let rigid_res: Option<Vec<[f64; 3]>> = split.as_ref().map(|(_, g)| {
            pairs
                .iter()
                .map(|&(o, i)| {
                    let gb = g * r.b.column(i);
                    let out = &r.outputs[o];
                    [
                        (&out.displacement * &gb)[0],
                        (&out.velocity * &gb)[0],
                        (&out.acceleration * &gb)[0],
                    ]
                })
                .collect()
        });
        let r = split.as_ref().map_or(r, |(p, _)| p);
        let ss =
            StateSpace::from_reduced(model, r).map_err(|e| format!("no state-space form ({e})"))?;
        for &(o, _) in pairs {
            if !ss.proper[o] {
                return Err(format!(
                    "output `{}` needs a derivative of the input (improper)",
                    model.outputs()[o].name
                ));
            }
        }
        let nx = ss.n_states();
        if nx == 0 {
            return Err("the model has no states".into());
        }
        let a = faer::Mat::<f64>::from_fn(nx, nx, |i, j| ss.a[(i, j)]);
        let evd = a
            .eigen()
            .map_err(|e| format!("the eigensolver failed ({e:?})"))?;
        let s = evd.S();
        let u = evd.U();
        let lam: Vec<C64> = (0..nx).map(|k| C64::new(s[k].re, s[k].im)).collect();
        if lam.iter().any(|l| !(l.re.is_finite() && l.im.is_finite())) {
            return Err("the eigensolver returned a non-finite eigenvalue".into());
        }
        // V with unit columns, V⁻¹, κ₁(V).
        let mut v = faer::Mat::<faer::c64>::from_fn(nx, nx, |i, j| u[(i, j)]);
        for j in 0..nx {
            let nrm = (0..nx).map(|i| v[(i, j)].norm_sqr()).sum::<f64>().sqrt();
            if !(nrm > 0.0 && nrm.is_finite()) {
                return Err("an eigenvector is zero or not finite".into());
            }
            for i in 0..nx {
                v[(i, j)] /= nrm;
            }
        }
        let vinv = v.partial_piv_lu().inverse();
        let norm1 = |m: &faer::Mat<faer::c64>| {
            (0..m.ncols())
                .map(|j| (0..m.nrows()).map(|i| m[(i, j)].norm()).sum::<f64>())
                .fold(0.0_f64, f64::max)
        };
        let kappa = norm1(&v) * norm1(&vinv);
        if !(kappa.is_finite() && kappa <= KAPPA_MAX) {
            return Err(format!(
                "the eigenvector matrix is ill-conditioned, κ₁(V) = {kappa:.1e} > {KAPPA_MAX:.0e} \
                 (a defective or nearly defective system: repeated roots, critical damping or an \
                 undamped rigid-body direction)"
            ));
        }
        let mut res = Vec::with_capacity(pairs.len());
        for &(o, i) in pairs {
            let (mut rr, mut ri) = (vec![0.0; nx], vec![0.0; nx]);
            for k in 0..nx {
                let mut cv = C64::new(0.0, 0.0);
                for p in 0..nx {
                    cv += v[(p, k)] * ss.c[(o, p)];
                }
                let mut wb = C64::new(0.0, 0.0);
                for p in 0..nx {
                    wb += vinv[(k, p)] * ss.b[(p, i)];
                }
                let rk = cv * wb;
                rr[k] = rk.re;
                ri[k] = rk.im;
            }
            if rr.iter().chain(&ri).any(|x| !x.is_finite()) {
                return Err("a residue overflowed".into());
            }
            res.push((rr, ri, ss.d[(o, i)]));
        }
        let lmax = lam.iter().map(|l| l.norm()).fold(0.0_f64, f64::max);
        let lmin = lam
            .iter()
            .map(|l| l.norm())
            .filter(|&x| x > 0.0)
            .fold(f64::INFINITY, f64::min);
        let rigid = rigid_res.map(|rr| (rr, 1e-6 * if lmin.is_finite() { lmin } else { 1.0 }));
        Ok(ModalPlan {
            rigid,
            lr: lam.iter().map(|l| l.re).collect(),
            li: lam.iter().map(|l| l.im).collect(),
            res,
            near_rel: 1e-6,
            // The eigensolver resolves a pole to about n_x·ε·max|λ| (absolutely); within a
            // thousand times that of a pole the term's relative error could pass 1e-10.
            near_abs: 1e3 * nx as f64 * f64::EPSILON * lmax,
            kappa,
        })
    }

    /// |λ_k| of every pole, rad/s.
    pub fn pole_magnitudes(&self) -> Vec<f64> {
        self.lr
            .iter()
            .zip(&self.li)
            .map(|(a, b)| a.hypot(*b))
            .collect()
    }

    /// Number of poles.
    pub fn n_poles(&self) -> usize {
        self.lr.len()
    }

    /// Every channel at one frequency into `h`, using `scratch` (2·n_poles). Returns false
    /// when ω is within the resolution of a pole (the caller uses the direct path there, which
    /// reports a singular point as the reference does).
    pub fn eval_point(&self, omega: f64, scratch: &mut [f64], h: &mut [C64]) -> bool {
        pulp::Arch::new().dispatch(|| self.eval_point_impl(omega, scratch, h))
    }

    /// [`ModalPlan::eval_point`], inlined into pulp's instruction-set dispatch so the loops
    /// over poles vectorise; sums kept in 8 partial sums in a fixed order (deterministic).
    #[inline(always)]
    fn eval_point_impl(&self, omega: f64, scratch: &mut [f64], h: &mut [C64]) -> bool {
        let np = self.lr.len();
        let (qr, qi) = scratch.split_at_mut(np);
        let mut near = 0.0;
        for k in 0..np {
            // 1/(iω − λ) = conj(iω − λ)/|iω − λ|².
            let (dr, di) = (-self.lr[k], omega - self.li[k]);
            let m2 = dr * dr + di * di;
            let lim = self.near_rel * (self.lr[k].abs() + self.li[k].abs()) + self.near_abs;
            near += if m2 > lim * lim { 0.0 } else { 1.0 };
            let q = 1.0 / m2;
            qr[k] = dr * q;
            qi[k] = -di * q;
        }
        if near != 0.0 {
            return false;
        }
        if let Some((_, w0)) = &self.rigid {
            if omega.abs() <= *w0 {
                return false;
            }
        }
        const P: usize = 8;
        for (ch, (rr, ri, d)) in self.res.iter().enumerate() {
            let (mut hr, mut hi) = ([0.0; P], [0.0; P]);
            let full = np / P * P;
            for k0 in (0..full).step_by(P) {
                for l in 0..P {
                    let k = k0 + l;
                    hr[l] += rr[k] * qr[k] - ri[k] * qi[k];
                    hi[l] += rr[k] * qi[k] + ri[k] * qr[k];
                }
            }
            for k in full..np {
                hr[k - full] += rr[k] * qr[k] - ri[k] * qi[k];
                hi[k - full] += rr[k] * qi[k] + ri[k] * qr[k];
            }
            let (mut sr, mut si) = (*d, 0.0);
            if let Some((rho, _)) = &self.rigid {
                // ρ_d/(iω)² + ρ_v/(iω) + ρ_a
                let [rd, rv, ra] = rho[ch];
                sr += ra - rd / (omega * omega);
                si -= rv / omega;
            }
            for l in 0..P {
                sr += hr[l];
                si += hi[l];
            }
            h[ch] = C64::new(sr, si);
        }
        true
    }
}
