//! The modal path: one eigendecomposition, then a sum over modes per frequency.
//!
//! Three forms, tried in this order (each checked against the direct solve by the plan; the
//! first that passes is used):
//!
//! 1. **Proportional** (every reduced coordinate massive, `Φᵀ C Φ` diagonal on the
//!    mass-normalised undamped modes `K Φ = M Φ Ω²`, `Φᵀ M Φ = I`): with `M = L Lᵀ` (Jacobi-
//!    scaled Cholesky) and faer's self-adjoint eigen of `L⁻¹ K L⁻ᵀ`,
//!
//!    ```text
//!    H(ω) = Σ_k (y(iω)·φ_k)(φ_kᵀ b) / (ω_k² − ω² + iω d_k),   d_k = φ_kᵀ C φ_k,
//!    ```
//!
//!    `y(s) = d + s v + s² a` the output row. Real residues, one real rational term per mode:
//!    n terms for n coordinates (the first-order form has 2n poles), and no inverse of an
//!    eigenvector matrix (Φ is M-orthonormal: κ = 1 in the M-norm).
//! 2. **Second order** (every reduced coordinate massive, any damping): the eigenvalues λ_k
//!    and right vectors φ_k of the quadratic problem `(λ² M + λ C + K) φ = 0` from faer's eigen
//!    of the balanced companion matrix `[0 I; −M⁻¹K −M⁻¹C]`; since M, C, K are symmetric the
//!    left vectors are the right ones (transposed, not conjugated), so no V⁻¹ is formed:
//!
//!    ```text
//!    H(s) = a M⁻¹ b + Σ_k y(λ_k)·φ_k (φ_kᵀ b) / (φ_kᵀ (2 λ_k M + C) φ_k) / (s − λ_k).
//!    ```
//!
//!    Each λ_k is then refined by the two-sided Rayleigh quotient of the quadratic problem
//!    (the root of `λ² φᵀMφ + λ φᵀCφ + φᵀKφ = 0` nearest the eigensolver's λ_k), which is
//!    accurate to `O(‖δφ‖²)`: the eigensolver's absolute error `ε‖A‖` (set by the highest
//!    mode) would otherwise be a relative error `ε·ω_max/(ζ_k ω_k)` at a low, lightly damped
//!    resonance — 1e-10..4e-9 on the benchmark models. The vectors of low bands (poles
//!    below a gap `|λ_{j+1}| ≥ 3|λ_j|`, `|λ_j| ≤ 0.1 max|λ|`) are then refined by one step of
//!    subspace iteration and Rayleigh–Ritz on the band ([`ritz_bands`]): the eigensolver's
//!    vector error `ε‖A‖/gap`, which a quiet channel reads as a relative error of its small
//!    components, becomes `ε|λ_band|²/gap`. Refused when an eigenvalue is
//!    ill-conditioned: Tisseur's relative condition number
//!    `κ(λ) = (|λ|²‖M‖ + |λ|‖C‖ + ‖K‖)‖φ‖² / (|λ|·|φᵀ(2λM + C)φ|) > 1e6` (a defective or
//!    nearly defective root: critical damping).
//! 3. **First order** (any model, massless coordinates too): `A = V Λ V⁻¹` of the balanced
//!    state matrix from [`crate::statespace::StateSpace`],
//!
//!    ```text
//!    H(iω) = D + C (iωI − A)⁻¹ B = D + Σ_k r_k / (iω − λ_k),   r_k = (C v_k)(w_k B)
//!    ```
//!
//!    with `w_k` the rows of V⁻¹; refused when `κ₁(V) = ‖V‖₁‖V⁻¹‖₁ > 1e6` (a defective or
//!    nearly defective system, whose modal sum loses about `ε·κ(V)` of the channel's size).
//!
//! A frequency costs one real reciprocal per conjugate pair of poles (shared by the channels)
//! and, per pair and channel, two real-times-complex multiply-adds (`modal_kernel.rs`:
//! `r q(λ) + r̄ q(λ̄) = a u + b v` with real `a`, `b`; eight frequencies per register): cost
//! linear in the number of modes, and only the requested channels. Undamped rigid-body
//! directions are split off exactly first (`split_rigid`). Refused altogether (the caller
//! falls back to the direct path and says why) when an output is improper or every form
//! fails.
//!
//! # Error budget (the contract: the direct solve's value to 1e-9 of the channel's size)
//!
//! * Poles: the eigensolver's absolute error `ε‖A‖` (‖A‖ ≈ ω_max²) is a relative error
//!   `ε‖A‖/(|λ|·ζ)` near a low, lightly damped resonance; the Rayleigh quotient makes it
//!   `O(‖δφ‖²)`. Reported as `max κ(λ)·η` (condition × backward error of each refined pair).
//! * Residues: first order in the vector error `δφ`, which the band refinement brings from
//!   `ε‖A‖/gap` to `ε|λ_band|²/gap` (n = 200 benchmark: worst error over every channel
//!   2.4e-10 → 1.4e-11 of the channel's size, measured against the direct solve; n = 24:
//!   3.7e-11 → 1.4e-12).
//! * Summation: `n_poles·ε` of the largest term, below 1e-13 here.
//! * Near a pole (within `1e-6|λ| + 1e3·n_x ε max|λ|`) the point is solved directly.
//!
//! The budget's sum is checked, not assumed: the plan compares the modal sum with the direct
//! solve at set-up (just above the lowest pole, and at the pole the indicator `κ(λ)·η` finds
//! worst) and at one point of each sweep, to 3e-10 of the channel's size (a factor 3 inside
//! the contract, for the points in between), and falls back to the direct path, saying why,
//! when either check fails. The first-order and proportional forms, without the indicator,
//! are checked at up to 8 poles at set-up and three points per sweep.

use faer::linalg::solvers::DenseSolveCore;
use nalgebra::DMatrix;

use super::modal_kernel::{Basis, Kernel, Part};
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

/// Largest accepted condition number (`κ₁(V)` of the first-order form, `max_k κ(λ_k)` of the
/// second-order form).
pub(crate) const KAPPA_MAX: f64 = 1e6;

/// Off-diagonal modal damping accepted as rounding: `|D_ij| ≤ DIAG_TOL·√(D_ii D_jj)`.
///
/// Dropping `D_ij` perturbs the modal dynamic stiffness `z_k = ω_k² − ω² + iω d_k` by
/// `ω|D_ij|`, and `|z_k| ≥ ω d_k` at every ω, so the symmetrically scaled perturbation
/// `ω|D_ij|/√(|z_i||z_j|)` is at most `|D_ij|/√(d_i d_j)` at every frequency: 1e-10 keeps the
/// dropped coupling's effect on H at the 1e-10 level (the FRF check catches an amplified
/// rest). The congruences round at about `n·ε·max d` (4e-14 of it at n = 200), which this
/// accepts for modal damping spread over more than three decades.
pub(crate) const DIAG_TOL: f64 = 1e-10;

/// The undamped modes of `(M, K)` and the modal damping.
pub(crate) struct SymModes {
    /// `ω_k²` (eigenvalues of `L⁻¹KL⁻ᵀ`, ascending).
    pub w2: Vec<f64>,
    /// The modal damping matrix `Φᵀ C Φ` (n × n).
    pub dmat: faer::Mat<f64>,
    /// Whether `Φᵀ C Φ` is diagonal (proportional damping, or none), see [`is_diagonal`].
    pub diagonal: bool,
    /// Mass-normalised shapes Φ (n × n), when asked for.
    pub phi: Option<faer::Mat<f64>>,
}

/// Whether the modal damping is diagonal: for every pair either `|D_ij| ≤ DIAG_TOL·√(D_ii
/// D_jj)` ([`DIAG_TOL`]), or below the rounding floor `1e-10·max|D_kk|` and too small to
/// move a shape by 1e-9 relative (`|D_ij|·max(ω, D_ii, D_jj) ≤ 1e-9 |ω_i² − ω_j²|`).
pub(crate) fn is_diagonal(dmat: faer::MatRef<'_, f64>, w2: &[f64]) -> bool {
    let nm = w2.len();
    let dmax = (0..nm).map(|i| dmat[(i, i)].abs()).fold(0.0_f64, f64::max);
    let om: Vec<f64> = w2.iter().map(|&l| l.max(0.0).sqrt()).collect();
    for j in 0..nm {
        for i in 0..j {
            let dij = 0.5 * (dmat[(i, j)] + dmat[(j, i)]).abs();
            if !dij.is_finite() {
                return false;
            }
            if dij <= DIAG_TOL * (dmat[(i, i)].abs() * dmat[(j, j)].abs()).sqrt() {
                continue;
            }
            let size = om[i]
                .max(om[j])
                .max(dmat[(i, i)].abs())
                .max(dmat[(j, j)].abs());
            let coupled = dij * size > 1e-9 * (w2[i] - w2[j]).abs();
            if dij > 1e-10 * dmax && coupled {
                return false;
            }
        }
    }
    true
}

/// `M = S⁻¹ L̂ L̂ᵀ S⁻¹` (Jacobi-scaled Cholesky), the self-adjoint eigen of
/// `K' = L⁻¹ K L⁻ᵀ = Ψ Ω² Ψᵀ`, the modal damping `D = Ψᵀ C' Ψ` (`C' = L⁻¹ C L⁻ᵀ`) and, if
/// asked, `Φ = S L̂⁻ᵀ Ψ`. `Ok(None)` when M is not positive definite.
pub(crate) fn symmetric_modes(
    m: &DMatrix<f64>,
    c: &DMatrix<f64>,
    k: &DMatrix<f64>,
    vectors: bool,
) -> std::result::Result<Option<SymModes>, String> {
    use faer::linalg::triangular_solve::{
        solve_lower_triangular_in_place, solve_upper_triangular_in_place,
    };
    let nm = m.nrows();
    if nm == 0 || (0..nm).any(|i| !(m[(i, i)].is_finite() && m[(i, i)] > 0.0)) {
        return Ok(None);
    }
    let sc: Vec<f64> = (0..nm).map(|i| 1.0 / m[(i, i)].sqrt()).collect();
    let scaled = |a: &DMatrix<f64>| {
        faer::Mat::<f64>::from_fn(nm, nm, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]) * sc[i] * sc[j])
    };
    let Ok(llt) = scaled(m).llt(faer::Side::Lower) else {
        return Ok(None);
    };
    let l = llt.L();
    let par = faer::Par::Seq;
    // X' = L̂⁻¹ X̂ L̂⁻ᵀ for symmetric X̂: Y = L̂⁻¹ X̂, then L̂⁻¹ Yᵀ.
    let congruence = |x: faer::Mat<f64>| {
        let mut y = x;
        solve_lower_triangular_in_place(l, y.as_mut(), par);
        let mut z = y.transpose().to_owned();
        solve_lower_triangular_in_place(l, z.as_mut(), par);
        faer::Mat::<f64>::from_fn(nm, nm, |i, j| 0.5 * (z[(i, j)] + z[(j, i)]))
    };
    let kp = congruence(scaled(k));
    let cp = congruence(scaled(c));
    if (0..nm).any(|j| (0..nm).any(|i| !(kp[(i, j)].is_finite() && cp[(i, j)].is_finite()))) {
        return Err("the mass-normalised stiffness or damping overflowed".into());
    }
    let evd = kp
        .self_adjoint_eigen(faer::Side::Lower)
        .map_err(|e| format!("the self-adjoint eigensolver failed ({e:?})"))?;
    let psi = evd.U();
    let w2: Vec<f64> = (0..nm).map(|i| evd.S()[i]).collect();
    let dmat = psi.transpose() * (&cp * psi);
    let diagonal = is_diagonal(dmat.as_ref(), &w2);
    let phi = vectors.then(|| {
        let mut phi = psi.to_owned();
        solve_upper_triangular_in_place(l.transpose(), phi.as_mut(), par);
        for j in 0..nm {
            for i in 0..nm {
                phi[(i, j)] *= sc[i];
            }
        }
        phi
    });
    Ok(Some(SymModes {
        w2,
        dmat,
        diagonal,
        phi,
    }))
}

/// The two-sided Rayleigh quotient of the quadratic problem for every column φ_k of
/// `fr + i fi`: the root of `λ² φᵀMφ + λ φᵀCφ + φᵀKφ = 0` (no conjugate; M, C, K
/// symmetric, so φᵀ is the left vector) nearest `l0[k]`, kept only as a correction (a root
/// that moves by more than 1e-6 of its size belongs to a cluster the vector does not
/// resolve: `l0[k]` stays). Returns the roots and `φᵀMφ`, `φᵀCφ` (for the residues'
/// denominators `φᵀ(2λM + C)φ`), and the backward errors
/// `η_k = ‖(λ_k²M + λ_kC + K)φ_k‖/((|λ_k|²‖M‖ + |λ_k|‖C‖ + ‖K‖)‖φ_k‖)` of the returned pairs
/// (`norms`: ‖M‖, ‖C‖, ‖K‖; `φ_k` of unit 2-norm).
type Rayleigh = (Vec<C64>, Vec<C64>, Vec<C64>, Vec<f64>);

fn rayleigh(
    mf: &faer::Mat<f64>,
    cf: &faer::Mat<f64>,
    kf: &faer::Mat<f64>,
    fr: &faer::Mat<f64>,
    fi: &faer::Mat<f64>,
    l0: &[C64],
    norms: [f64; 3],
) -> Rayleigh {
    let (n, nx) = (fr.nrows(), fr.ncols());
    let (pm, pc, pk) = ((mf * fr, mf * fi), (cf * fr, cf * fi), (kf * fr, kf * fi));
    // φᵀ X φ for all modes at once: X·Φ by blocked products.
    let quad = |(xr, xi): &(faer::Mat<f64>, faer::Mat<f64>)| {
        (0..nx)
            .map(|k| {
                let mut s = C64::new(0.0, 0.0);
                for i in 0..n {
                    let (a, b) = (fr[(i, k)], fi[(i, k)]);
                    s += C64::new(
                        a * xr[(i, k)] - b * xi[(i, k)],
                        a * xi[(i, k)] + b * xr[(i, k)],
                    );
                }
                s
            })
            .collect::<Vec<C64>>()
    };
    let (qm, qc, qk) = (quad(&pm), quad(&pc), quad(&pk));
    let lam: Vec<C64> = (0..nx)
        .map(|k| {
            let (m, c, kk, l0) = (qm[k], qc[k], qk[k], l0[k]);
            // Cancellation-free roots.
            let disc = (c * c - 4.0 * m * kk).sqrt();
            let t = if (c + disc).norm() >= (c - disc).norm() {
                c + disc
            } else {
                c - disc
            };
            let q = -0.5 * t;
            let cands = [q / m, if q.norm() > 0.0 { kk / q } else { q / m }];
            let l1 = if (cands[0] - l0).norm() <= (cands[1] - l0).norm() {
                cands[0]
            } else {
                cands[1]
            };
            if l1.re.is_finite()
                && l1.im.is_finite()
                && (l1 - l0).norm() <= 1e-6 * l0.norm().max(f64::MIN_POSITIVE)
            {
                l1
            } else {
                l0
            }
        })
        .collect();
    let [nm, nc, nk] = norms;
    let bw = (0..nx)
        .map(|k| {
            let (l, l2) = (lam[k], lam[k] * lam[k]);
            let mut r2 = 0.0;
            for i in 0..n {
                let z = l2 * C64::new(pm.0[(i, k)], pm.1[(i, k)])
                    + l * C64::new(pc.0[(i, k)], pc.1[(i, k)])
                    + C64::new(pk.0[(i, k)], pk.1[(i, k)]);
                r2 += z.norm_sqr();
            }
            let ln = l.norm();
            let e = r2.sqrt() / (ln * ln * nm + ln * nc + nk);
            if e.is_nan() {
                f64::INFINITY
            } else {
                e
            }
        })
        .collect();
    (lam, qm, qc, bw)
}

/// Ratio of consecutive pole magnitudes that separates a low band from the modes above it.
const BAND_GAP: f64 = 3.0;

/// Rayleigh–Ritz on the low bands of the quadratic problem.
///
/// The eigensolver's vectors carry an absolute error of about `ε‖A‖/gap` (‖A‖ ≈ ω_max²: set
/// by the stiffest mode), which for a low cluster (the suspension modes of the benchmark's
/// n = 200 model at 0.7 Hz beside fuselage modes up to 2.5 kHz) is 1e-9 of the small
/// components that a quiet channel reads, and it mixes the cluster's vectors among
/// themselves (gap ≪ ‖A‖). A band is every pole with `|λ| ≤ |λ_j|` where
/// `|λ_{j+1}| ≥ 3|λ_j|` and `|λ_j| ≤ 0.1 max|λ|`. For it:
///
/// 1. one step of subspace (inverse) iteration of the first-order operator at shift 0,
///    `X ← −K⁻¹(M X Λ + C X)`, shrinks each vector's components along modes above the band
///    by at least the gap 3 (along the stiff modes by `|λ_j/λ_k|`, orders of magnitude);
/// 2. `Q`: an orthonormal basis of `span[Re X, Im X]` (thin SVD, directions below 1e-14 of
///    the largest dropped), and the projected problem `(λ² QᵀMQ + λ QᵀCQ + QᵀKQ) c = 0`,
///    solved by eigen of its balanced companion matrix, whose norm is the band's `|λ|²`, not
///    ω_max²: its vectors are accurate to `ε|λ_band|²/gap`, and the cluster's members are
///    separated;
/// 3. each pole of the band takes the Ritz pair nearest it (each Ritz pair once, moved by at
///    most 1e-6 of |λ|; else the pole keeps its vector), `φ = Q c`.
///
/// Bands are refined from the widest to the narrowest, so each pole ends with the smallest
/// band holding it. The caller refines λ by the Rayleigh quotient afterwards. Measured on
/// the n = 200 benchmark model (numpy prototype of the same steps): the modal sum's worst
/// error against the direct solve, over the check points of every channel, from 2.4e-10 to
/// 1.0e-11 of the channel's size. Returns whether any vector changed.
fn ritz_bands(
    mf: &faer::Mat<f64>,
    cf: &faer::Mat<f64>,
    kf: &faer::Mat<f64>,
    kinv: &faer::Mat<f64>,
    fr: &mut faer::Mat<f64>,
    fi: &mut faer::Mat<f64>,
    lam: &mut [C64],
) -> bool {
    let (n, nx) = (fr.nrows(), fr.ncols());
    if nx < 2 {
        return false;
    }
    let mut order: Vec<usize> = (0..nx).collect();
    order.sort_by(|&a, &b| lam[a].norm().total_cmp(&lam[b].norm()));
    let mags: Vec<f64> = order.iter().map(|&k| lam[k].norm()).collect();
    let lmax = mags[nx - 1];
    let cuts: Vec<usize> = (0..nx - 1)
        .filter(|&j| {
            mags[j] > 0.0 && mags[j + 1] >= BAND_GAP * mags[j] && mags[j] <= 0.1 * lmax && j + 1 < n
        })
        .collect();
    let mut changed = false;
    for &j in cuts.iter().rev() {
        let band = &order[..=j];
        let b = band.len();
        // X ← −K⁻¹(M X Λ + C X) on the band's vectors.
        let xr = faer::Mat::<f64>::from_fn(n, b, |i, c| fr[(i, band[c])]);
        let xi = faer::Mat::<f64>::from_fn(n, b, |i, c| fi[(i, band[c])]);
        let (mr, mi, cr, ci) = (mf * &xr, mf * &xi, cf * &xr, cf * &xi);
        let yr = faer::Mat::<f64>::from_fn(n, b, |i, c| {
            let l = lam[band[c]];
            l.re * mr[(i, c)] - l.im * mi[(i, c)] + cr[(i, c)]
        });
        let yi = faer::Mat::<f64>::from_fn(n, b, |i, c| {
            let l = lam[band[c]];
            l.re * mi[(i, c)] + l.im * mr[(i, c)] + ci[(i, c)]
        });
        let (ur, ui) = (kinv * &yr, kinv * &yi);
        // [Re X, Im X] with unit columns (a zero column, e.g. Im of a real pole, stays 0).
        let mut w = faer::Mat::<f64>::zeros(n, 2 * b);
        for c in 0..b {
            let nrm = (0..n)
                .map(|i| ur[(i, c)] * ur[(i, c)] + ui[(i, c)] * ui[(i, c)])
                .sum::<f64>()
                .sqrt();
            if !(nrm > 0.0 && nrm.is_finite()) {
                return changed;
            }
            for i in 0..n {
                w[(i, c)] = ur[(i, c)] / nrm;
                w[(i, b + c)] = ui[(i, c)] / nrm;
            }
        }
        let Ok(svd) = w.thin_svd() else {
            return changed;
        };
        let sv = svd.S();
        let ns = n.min(2 * b);
        let smax = (0..ns).map(|c| sv[c]).fold(0.0_f64, f64::max);
        let keep: Vec<usize> = (0..ns).filter(|&c| sv[c] > 1e-14 * smax).collect();
        let p = keep.len();
        if p == 0 || p >= n {
            continue;
        }
        let su = svd.U();
        let q = faer::Mat::<f64>::from_fn(n, p, |i, c| su[(i, keep[c])]);
        let qt = q.transpose();
        let proj = |x: &faer::Mat<f64>| {
            let y = qt * (x * &q);
            DMatrix::from_fn(p, p, |i, c| 0.5 * (y[(i, c)] + y[(c, i)]))
        };
        let (mq, cq, kq) = (proj(mf), proj(cf), proj(kf));
        let Some(mqi) = crate::psd::spd_inverse(&mq) else {
            continue;
        };
        let (mk, mc) = (&mqi * &kq, &mqi * &cq);
        let mut a = DMatrix::zeros(2 * p, 2 * p);
        for c in 0..p {
            a[(c, p + c)] = 1.0;
            for i in 0..p {
                a[(p + i, c)] = -mk[(i, c)];
                a[(p + i, p + c)] = -mc[(i, c)];
            }
        }
        if a.iter().any(|x| !x.is_finite()) {
            continue;
        }
        let scale = crate::statespace::balance(&a);
        let ab = faer::Mat::<f64>::from_fn(2 * p, 2 * p, |i, c| a[(i, c)] * scale[c] / scale[i]);
        let Ok(evd) = ab.eigen() else {
            continue;
        };
        let (s, u) = (evd.S(), evd.U());
        let mut used = vec![false; 2 * p];
        for &k in band {
            let l0 = lam[k];
            let mut best = None;
            let mut bd = f64::INFINITY;
            for t in 0..2 * p {
                let d = (C64::new(s[t].re, s[t].im) - l0).norm();
                if !used[t] && d < bd {
                    bd = d;
                    best = Some(t);
                }
            }
            let Some(t) = best else { continue };
            if bd > 1e-6 * l0.norm() {
                continue;
            }
            used[t] = true;
            let cvec: Vec<C64> = (0..p)
                .map(|i| {
                    let z = u[(i, t)];
                    C64::new(z.re, z.im) * scale[i]
                })
                .collect();
            let mut v = vec![C64::new(0.0, 0.0); n];
            for (i, vi) in v.iter_mut().enumerate() {
                for (c, &cc) in cvec.iter().enumerate() {
                    *vi += cc * q[(i, c)];
                }
            }
            let nrm = v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
            if !(nrm > 0.0 && nrm.is_finite()) {
                continue;
            }
            for (i, z) in v.iter().enumerate() {
                fr[(i, k)] = z.re / nrm;
                fi[(i, k)] = z.im / nrm;
            }
            lam[k] = C64::new(s[t].re, s[t].im);
            changed = true;
        }
    }
    changed
}

/// Which of the three forms a plan uses (for the report).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FormKind {
    /// Form 1: undamped modes, diagonal modal damping.
    Proportional,
    /// Form 2: the quadratic problem's poles, symmetric residues.
    SecondOrder,
    /// Form 3: the state matrix's poles, residues from V⁻¹.
    FirstOrder,
}

/// Poles and residues of the requested channels.
#[derive(Debug, Clone)]
pub(crate) struct ModalPlan {
    /// Basis, coefficients and the nearness limits (points closer to a pole use the direct
    /// path).
    kernel: Kernel,
    /// Which form.
    pub kind: FormKind,
    /// `max_k κ(λ_k)·η_k` (second-order form; 0 for the others): Tisseur's condition times
    /// the backward error `η_k = ‖(λ²M + λC + K)φ‖/((|λ|²‖M‖ + |λ|‖C‖ + ‖K‖)‖φ‖)` of every
    /// refined pair, a first-order estimate of the poles' relative error (the Rayleigh
    /// quotient's is of second order), reported.
    bound: f64,
    /// The half-power frequency of the pole with the largest `κ(λ_k)·η_k`.
    worst: Option<f64>,
    /// The form's condition number, for the report (`κ₁(V)`, `max κ(λ)`, or 1).
    pub kappa: f64,
    /// Split-off rigid-body part per channel, `(ρ_d, ρ_v, ρ_a)`: `ρ_d/s² + ρ_v/s + ρ_a`,
    /// and below which ω the double pole at 0 is too near (the direct path decides there).
    rigid: Option<(Vec<[f64; 3]>, f64)>,
}

impl ModalPlan {
    /// The modal form of `pairs` that passes `check` (the forms in the module's order), or
    /// every form's reason for refusal.
    pub fn new(
        model: &LinearModel,
        r: &Reduced,
        pairs: &[(usize, usize)],
        check: &dyn Fn(&ModalPlan) -> std::result::Result<(), String>,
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
        let n = r.m.nrows();
        if n == 0 {
            return Err("the model has no states".into());
        }
        let mut why: Vec<String> = Vec::new();
        let all_massive = crate::psd::psd_split(&r.m_pattern).pivots.len() == n;
        if all_massive {
            match symmetric_modes(&r.m, &r.c, &r.k, true) {
                Ok(Some(sm)) if sm.diagonal => {
                    let p = Self::proportional(r, pairs, sm, rigid_res.clone());
                    match p.and_then(|p| check(&p).map(|()| p)) {
                        Ok(p) => return Ok(p),
                        Err(e) => why.push(format!("proportional form: {e}")),
                    }
                }
                Ok(Some(_)) => {}
                Ok(None) => why.push("the mass matrix is not positive definite".into()),
                Err(e) => why.push(e),
            }
            let p = Self::second_order(r, pairs, rigid_res.clone());
            match p.and_then(|p| check(&p).map(|()| p)) {
                Ok(p) => return Ok(p),
                Err(e) => why.push(format!("second-order form: {e}")),
            }
        }
        let p = Self::first_order(model, r, pairs, rigid_res);
        match p.and_then(|p| check(&p).map(|()| p)) {
            Ok(p) => Ok(p),
            Err(e) => {
                why.push(e);
                Err(why.join("; "))
            }
        }
    }

    /// Form 1 from the undamped modes.
    fn proportional(
        r: &Reduced,
        pairs: &[(usize, usize)],
        sm: SymModes,
        rigid_res: Option<Vec<[f64; 3]>>,
    ) -> std::result::Result<Self, String> {
        let n = r.m.nrows();
        let phi = sm.phi.expect("vectors asked for");
        // ω_k² and d_k refined as Rayleigh quotients on the unscaled matrices,
        // `φᵀKφ/φᵀMφ`, `φᵀCφ/φᵀMφ`: the self-adjoint eigensolver resolves ω_k² to ε·max ω²
        // (absolutely), a relative error ε·(ω_max/ω_k)²/(2ζ_k) at a low resonance; the
        // quotient's error is of second order in the shape's.
        let to_f = crate::psd::to_faer;
        let (kphi, mphi, cphi) = (to_f(&r.k) * &phi, to_f(&r.m) * &phi, to_f(&r.c) * &phi);
        let quot = |x: &faer::Mat<f64>, k: usize| {
            let (mut a, mut b) = (0.0, 0.0);
            for i in 0..n {
                a += phi[(i, k)] * x[(i, k)];
                b += phi[(i, k)] * mphi[(i, k)];
            }
            a / b
        };
        let w2: Vec<f64> = (0..n)
            .map(|k| {
                let q = quot(&kphi, k);
                // A negative ω² is rounding of a zero one (K is positive semi-definite).
                if q.is_finite() {
                    q.max(0.0)
                } else {
                    sm.w2[k].max(0.0)
                }
            })
            .collect();
        let d: Vec<f64> = (0..n)
            .map(|k| {
                let q = quot(&cphi, k);
                if q.is_finite() {
                    q.max(0.0)
                } else {
                    sm.dmat[(k, k)].max(0.0)
                }
            })
            .collect();
        let phi_n = DMatrix::from_fn(n, n, |i, j| phi[(i, j)]);
        // Φᵀ b per input, rows·Φ per output part.
        let mut res = Vec::with_capacity(pairs.len());
        for &(o, i) in pairs {
            let beta = phi_n.transpose() * r.b.column(i);
            let out = &r.outputs[o];
            let part = |row: &nalgebra::RowDVector<f64>| -> Vec<f64> {
                if row.iter().all(|&x| x == 0.0) {
                    return Vec::new();
                }
                let mut g = vec![0.0; n];
                for (p, &v) in row.iter().enumerate() {
                    if v != 0.0 {
                        for k in 0..n {
                            g[k] += v * phi_n[(p, k)];
                        }
                    }
                }
                for k in 0..n {
                    g[k] *= beta[k];
                }
                g
            };
            res.push([
                part(&out.displacement),
                part(&out.velocity),
                part(&out.acceleration),
            ]);
        }
        if res.iter().flatten().flatten().any(|x| !x.is_finite()) {
            return Err("a residue overflowed".into());
        }
        let w2max = w2.iter().fold(0.0_f64, |a, &b| a.max(b));
        let lmin = w2
            .iter()
            .map(|x| x.sqrt())
            .filter(|&x| x > 0.0)
            .fold(f64::INFINITY, f64::min);
        let mut columns = Vec::new();
        for (ch, [gd, gv, ga]) in res.into_iter().enumerate() {
            for (part, g) in [(Part::One, gd), (Part::IOmega, gv), (Part::MinusOmega2, ga)] {
                if !g.is_empty() {
                    columns.push((ch, part, g));
                }
            }
        }
        let kernel = Kernel::new(
            Basis::Real { w2, d },
            columns,
            vec![0.0; pairs.len()],
            1e-6,
            // ω_k² is resolved to about n·ε·max ω² (absolutely).
            1e3 * n as f64 * f64::EPSILON * w2max,
        );
        Ok(ModalPlan {
            kind: FormKind::Proportional,
            rigid: rigid_res.map(|rr| (rr, 1e-6 * if lmin.is_finite() { lmin } else { 1.0 })),
            kernel,
            bound: 0.0,
            worst: None,
            kappa: 1.0,
        })
    }

    /// Form 2: the quadratic eigenproblem's poles with symmetric residues.
    fn second_order(
        r: &Reduced,
        pairs: &[(usize, usize)],
        rigid_res: Option<Vec<[f64; 3]>>,
    ) -> std::result::Result<Self, String> {
        let n = r.m.nrows();
        let nx = 2 * n;
        let minv = crate::psd::spd_inverse(&r.m)
            .ok_or_else(|| "the mass matrix is singular to working precision".to_string())?;
        let mk = crate::psd::mul(&minv, &r.k);
        let mc = crate::psd::mul(&minv, &r.c);
        let mut a = DMatrix::zeros(nx, nx);
        for j in 0..n {
            a[(j, n + j)] = 1.0;
            for i in 0..n {
                a[(n + i, j)] = -mk[(i, j)];
                a[(n + i, n + j)] = -mc[(i, j)];
            }
        }
        if a.iter().any(|x| !x.is_finite()) {
            return Err("the companion matrix overflowed".into());
        }
        let scale = crate::statespace::balance(&a);
        let ab = faer::Mat::<f64>::from_fn(nx, nx, |i, j| a[(i, j)] * scale[j] / scale[i]);
        let evd = ab
            .eigen()
            .map_err(|e| format!("the eigensolver failed ({e:?})"))?;
        let s = evd.S();
        let u = evd.U();
        // φ_k: the displacement half of the (unbalanced) eigenvector, unit 2-norm.
        let mut fr = faer::Mat::<f64>::zeros(n, nx);
        let mut fi = faer::Mat::<f64>::zeros(n, nx);
        for k in 0..nx {
            let mut nrm = 0.0;
            for i in 0..n {
                let v = u[(i, k)] * scale[i];
                fr[(i, k)] = v.re;
                fi[(i, k)] = v.im;
                nrm += v.re * v.re + v.im * v.im;
            }
            let nrm = nrm.sqrt();
            if !(nrm > 0.0 && nrm.is_finite()) {
                return Err("an eigenvector has no displacement part".into());
            }
            for i in 0..n {
                fr[(i, k)] /= nrm;
                fi[(i, k)] /= nrm;
            }
        }
        let to_f = crate::psd::to_faer;
        let (mf, cf, kf) = (to_f(&r.m), to_f(&r.c), to_f(&r.k));
        let l0: Vec<C64> = (0..nx).map(|k| C64::new(s[k].re, s[k].im)).collect();
        if l0.iter().any(|l| !(l.re.is_finite() && l.im.is_finite())) {
            return Err("the eigensolver returned a non-finite eigenvalue".into());
        }
        let norm1 = |x: &DMatrix<f64>| {
            (0..n)
                .map(|j| (0..n).map(|i| x[(i, j)].abs()).sum::<f64>())
                .fold(0.0_f64, f64::max)
        };
        let norms = [norm1(&r.m), norm1(&r.c), norm1(&r.k)];
        let (mut lam, mut qm, mut qc, mut bw) = rayleigh(&mf, &cf, &kf, &fr, &fi, &l0, norms);
        // Small components of a low mode's vector carry the eigensolver's absolute error
        // ε‖A‖ (set by the highest mode), which the residues of channels that the mode
        // barely moves would show. One step of the fixed-point (inverse) iteration
        // `φ ← −K⁻¹(λ²M + λC)φ` shrinks the components along mode j by about |λ_k/λ_j|²;
        // it is kept for a mode only where it contracts (a second step moves the vector by
        // less than half the first), i.e. where no lower mode's component grows.
        let kinv = crate::psd::spd_inverse(&r.k).map(|x| to_f(&x));
        if let Some(kinv) = &kinv {
            let step = |fr: &faer::Mat<f64>, fi: &faer::Mat<f64>, lam: &[C64]| {
                let (mr, mi, cr, ci) = (&mf * fr, &mf * fi, &cf * fr, &cf * fi);
                let mut yr = faer::Mat::<f64>::zeros(n, nx);
                let mut yi = faer::Mat::<f64>::zeros(n, nx);
                for k in 0..nx {
                    let (l, l2) = (lam[k], lam[k] * lam[k]);
                    for i in 0..n {
                        let y = l2 * C64::new(mr[(i, k)], mi[(i, k)])
                            + l * C64::new(cr[(i, k)], ci[(i, k)]);
                        yr[(i, k)] = -y.re;
                        yi[(i, k)] = -y.im;
                    }
                }
                let (mut xr, mut xi) = (kinv * &yr, kinv * &yi);
                // Unit norm, phase aligned with the previous vector; the step's length.
                let mut moved = vec![0.0; nx];
                for k in 0..nx {
                    let (mut dotp, mut nrm) = (C64::new(0.0, 0.0), 0.0);
                    for i in 0..n {
                        let x = C64::new(xr[(i, k)], xi[(i, k)]);
                        dotp += C64::new(fr[(i, k)], -fi[(i, k)]) * x;
                        nrm += x.norm_sqr();
                    }
                    let f = if dotp.norm() > 0.0 && nrm > 0.0 {
                        dotp.conj() / (dotp.norm() * nrm.sqrt())
                    } else {
                        C64::new(f64::NAN, 0.0)
                    };
                    let mut d2 = 0.0;
                    for i in 0..n {
                        let x = C64::new(xr[(i, k)], xi[(i, k)]) * f;
                        xr[(i, k)] = x.re;
                        xi[(i, k)] = x.im;
                        d2 += (x - C64::new(fr[(i, k)], fi[(i, k)])).norm_sqr();
                    }
                    moved[k] = d2.sqrt();
                }
                (xr, xi, moved)
            };
            let (x1r, x1i, d0) = step(&fr, &fi, &lam);
            let (l1, ..) = rayleigh(&mf, &cf, &kf, &x1r, &x1i, &lam, norms);
            let (x2r, x2i, d1) = step(&x1r, &x1i, &l1);
            for k in 0..nx {
                if d1[k].is_finite() && d0[k].is_finite() && d1[k] <= 0.5 * d0[k] {
                    for i in 0..n {
                        fr[(i, k)] = x2r[(i, k)];
                        fi[(i, k)] = x2i[(i, k)];
                    }
                }
            }
            (lam, qm, qc, bw) = rayleigh(&mf, &cf, &kf, &fr, &fi, &lam, norms);
        }
        if let Some(kinv) = &kinv {
            if ritz_bands(&mf, &cf, &kf, kinv, &mut fr, &mut fi, &mut lam) {
                (lam, qm, qc, bw) = rayleigh(&mf, &cf, &kf, &fr, &fi, &lam, norms);
            }
        }
        let [nm_, nc_, nk_] = norms;
        let mut den = Vec::with_capacity(nx);
        let mut kappa = 0.0_f64;
        let (mut bound, mut worst) = (0.0_f64, None);
        for k in 0..nx {
            let l = lam[k];
            let dk = 2.0 * l * qm[k] + qc[k];
            let ln = l.norm();
            let kk = (ln * ln * nm_ + ln * nc_ + nk_) / (ln * dk.norm());
            let kk = if kk.is_nan() { f64::INFINITY } else { kk };
            kappa = kappa.max(kk);
            if kk * bw[k] > bound || worst.is_none() {
                bound = kk * bw[k];
                worst = Some(l.im.abs() + l.re.abs());
            }
            den.push(dk);
        }
        if !(kappa.is_finite() && kappa <= KAPPA_MAX) {
            return Err(format!(
                "an eigenvalue is ill-conditioned, κ(λ) = {kappa:.1e} > {KAPPA_MAX:.0e} (a \
                 defective or nearly defective root: repeated roots or critical damping)"
            ));
        }
        let mut res = Vec::with_capacity(pairs.len());
        // φ_kᵀ b / φ_kᵀ(2λ_kM + C)φ_k once per input; output rows by their nonzeros.
        let mut betas: Vec<(usize, Vec<C64>)> = Vec::new();
        let nz = |row: &nalgebra::RowDVector<f64>| -> Vec<(usize, f64)> {
            row.iter()
                .enumerate()
                .filter(|(_, &v)| v != 0.0)
                .map(|(p, &v)| (p, v))
                .collect()
        };
        let ydot = |row: &[(usize, f64)], k: usize| -> C64 {
            let mut s = C64::new(0.0, 0.0);
            for &(p, v) in row {
                s += C64::new(v * fr[(p, k)], v * fi[(p, k)]);
            }
            s
        };
        // a M⁻¹ b per channel: the feedthrough of an acceleration output.
        for &(o, i) in pairs {
            let out = &r.outputs[o];
            let bi = r.b.column(i);
            if !betas.iter().any(|(x, _)| *x == i) {
                let bnz: Vec<(usize, f64)> = (0..n)
                    .filter(|&p| bi[p] != 0.0)
                    .map(|p| (p, bi[p]))
                    .collect();
                let bk = (0..nx).map(|k| ydot(&bnz, k) / den[k]).collect();
                betas.push((i, bk));
            }
            let beta = &betas.iter().find(|(x, _)| *x == i).expect("just added").1;
            let (dn, vn, an) = (
                nz(&out.displacement),
                nz(&out.velocity),
                nz(&out.acceleration),
            );
            let has_a = !an.is_empty();
            let (mut rr, mut ri) = (vec![0.0; nx], vec![0.0; nx]);
            for k in 0..nx {
                let l = lam[k];
                let mut y = ydot(&dn, k);
                if !vn.is_empty() {
                    y += l * ydot(&vn, k);
                }
                if has_a {
                    y += l * l * ydot(&an, k);
                }
                let rk = y * beta[k];
                rr[k] = rk.re;
                ri[k] = rk.im;
            }
            let d = if has_a {
                (&out.acceleration * (&minv * bi))[0]
            } else {
                0.0
            };
            if rr.iter().chain(&ri).any(|x| !x.is_finite()) || !d.is_finite() {
                return Err("a residue overflowed".into());
            }
            res.push((rr, ri, d));
        }
        let mut plan = Self::poles(FormKind::SecondOrder, lam, res, kappa, rigid_res);
        plan.bound = bound;
        plan.worst = worst.filter(|w| w.is_finite() && *w > 0.0);
        Ok(plan)
    }

    /// The plan of a pole-residue form.
    fn poles(
        kind: FormKind,
        lam: Vec<C64>,
        res: Vec<(Vec<f64>, Vec<f64>, f64)>,
        kappa: f64,
        rigid_res: Option<Vec<[f64; 3]>>,
    ) -> Self {
        let nx = lam.len();
        let lmax = lam.iter().map(|l| l.norm()).fold(0.0_f64, f64::max);
        let lmin = lam
            .iter()
            .map(|l| l.norm())
            .filter(|&x| x > 0.0)
            .fold(f64::INFINITY, f64::min);
        let rigid = rigid_res.map(|rr| (rr, 1e-6 * if lmin.is_finite() { lmin } else { 1.0 }));
        // Conjugate pairs (each upper pole with the lower one nearest its conjugate, within
        // 1e-8 of |λ|), averaged so the pair is exactly conjugate, residues likewise; the
        // rest (real poles, unpaired ones) as single poles.
        let mut partner = vec![usize::MAX; nx];
        let mut taken = vec![false; nx];
        for k in 0..nx {
            if lam[k].im <= 0.0 {
                continue;
            }
            let target = lam[k].conj();
            let mut best = None;
            let mut bd = f64::INFINITY;
            for j in 0..nx {
                if lam[j].im < 0.0 && !taken[j] {
                    let dd = (lam[j] - target).norm();
                    if dd < bd {
                        bd = dd;
                        best = Some(j);
                    }
                }
            }
            if let Some(j) = best {
                if bd <= 1e-8 * lam[k].norm() {
                    partner[k] = j;
                    taken[j] = true;
                    taken[k] = true;
                }
            }
        }
        let pr: Vec<(usize, usize)> = (0..nx)
            .filter(|&k| partner[k] != usize::MAX)
            .map(|k| (k, partner[k]))
            .collect();
        let singles: Vec<usize> = (0..nx).filter(|&k| !taken[k]).collect();
        let mut al = Vec::with_capacity(pr.len() + singles.len());
        let mut be = Vec::with_capacity(pr.len() + singles.len());
        for &(k, j) in &pr {
            al.push(0.5 * (lam[k].re + lam[j].re));
            be.push(0.5 * (lam[k].im - lam[j].im));
        }
        for &k in &singles {
            al.push(lam[k].re);
            be.push(lam[k].im);
        }
        let mut columns = Vec::with_capacity(res.len());
        let mut feed = Vec::with_capacity(res.len());
        for (ch, (rr, ri, d)) in res.iter().enumerate() {
            let mut g = Vec::with_capacity(2 * al.len());
            for &(k, j) in &pr {
                g.push(0.5 * (rr[k] + rr[j]));
                g.push(0.5 * (ri[k] - ri[j]));
            }
            for &k in &singles {
                g.push(rr[k]);
                g.push(ri[k]);
            }
            columns.push((ch, Part::One, g));
            feed.push(*d);
        }
        let kernel = Kernel::new(
            Basis::Poles {
                al,
                be,
                npairs: pr.len(),
            },
            columns,
            feed,
            1e-6,
            // The eigensolver resolves a pole to about n_x·ε·max|λ| (absolutely); within a
            // thousand times that of a pole the term's relative error could pass 1e-10.
            1e3 * nx as f64 * f64::EPSILON * lmax,
        );
        ModalPlan {
            kind,
            rigid,
            kernel,
            bound: 0.0,
            worst: None,
            kappa,
        }
    }

    /// Form 3: the first-order form's poles, residues from V⁻¹.
    fn first_order(
        model: &LinearModel,
        r: &Reduced,
        pairs: &[(usize, usize)],
        rigid_res: Option<Vec<[f64; 3]>>,
    ) -> std::result::Result<Self, String> {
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
        Ok(Self::poles(
            FormKind::FirstOrder,
            lam,
            res,
            kappa,
            rigid_res,
        ))
    }

    /// What the report says of this form: its name, the number of modes and its condition.
    pub fn describe(&self) -> String {
        match self.kind {
            FormKind::Proportional => format!(
                "proportional damping: {} undamped modes (mass-normalised), real residues",
                self.n_poles()
            ),
            FormKind::SecondOrder => format!(
                "second-order form: {} poles, symmetric residues, max κ(λ) = {:.1e}, \
                 max κ(λ)·η = {:.1e}",
                self.n_poles(),
                self.kappa,
                self.bound
            ),
            FormKind::FirstOrder => format!(
                "first-order form: {} poles, κ₁(V) = {:.1e}",
                self.n_poles(),
                self.kappa
            ),
        }
    }

    /// The frequencies (rad/s) the set-up check runs at: just above the lowest pole (where a
    /// low mode's lost digits show first) and, for the second-order form, at the half-power
    /// point of the pole with the largest a-posteriori error indicator `κ(λ_k)·η_k`
    /// ([`ModalPlan::bound`]); for the other forms `1.03·|λ|` of up to 8 poles spread over
    /// the band.
    pub fn check_omegas(&self) -> Vec<f64> {
        let mut w: Vec<f64> = self
            .pole_magnitudes()
            .into_iter()
            .filter(|&x| x > 0.0)
            .collect();
        w.sort_by(f64::total_cmp);
        w.dedup();
        if w.is_empty() {
            return vec![1.0];
        }
        if let Some(wk) = self.worst {
            let mut v = vec![1.03 * w[0]];
            if (wk - v[0]).abs() > 1e-3 * wk {
                v.push(wk);
            }
            return v;
        }
        let picks = 8.min(w.len());
        (0..picks).map(|j| 1.03 * w[j * w.len() / picks]).collect()
    }

    /// The frequency (rad/s) of the worst pole by the a-posteriori indicator, if the form has
    /// one (the second-order form): where a sweep's own check looks.
    pub fn worst_omega(&self) -> Option<f64> {
        self.worst
    }

    /// The frequencies (rad/s) of the poles (|λ_k|), or ω_k of every undamped mode.
    pub fn pole_magnitudes(&self) -> Vec<f64> {
        match &self.kernel.basis {
            Basis::Poles { al, be, .. } => al.iter().zip(be).map(|(a, b)| a.hypot(*b)).collect(),
            Basis::Real { w2, .. } => w2.iter().map(|x| x.sqrt()).collect(),
        }
    }

    /// Number of poles (or undamped modes of the proportional form).
    pub fn n_poles(&self) -> usize {
        match &self.kernel.basis {
            Basis::Poles { al, npairs, .. } => al.len() + npairs,
            Basis::Real { w2, .. } => w2.len(),
        }
    }

    /// Every channel at the frequencies `freqs` (Hz) into `out[ch][p]`, with ω = 2π·f
    /// rounded as the direct path's callers round it: see [`Kernel::eval_chunk`] (the indices
    /// of refused points are appended to `refused`, each channel's largest `|H|²` of the
    /// others raises `scale2[ch]`).
    pub fn eval_chunk(
        &self,
        freqs: &[f64],
        out: &mut [super::Uninit<'_>],
        refused: &mut Vec<usize>,
        scale2: &mut [f64],
    ) {
        self.kernel.eval_chunk(
            freqs,
            std::f64::consts::TAU,
            self.rigid.as_ref().map(|(r, w0)| (&r[..], *w0)),
            out,
            refused,
            scale2,
        );
    }

    /// One frequency ω (rad/s) into `h` (allocates: for checks). False when ω is within a
    /// pole's resolution or the sum is not finite.
    pub fn eval_point(&self, omega: f64, h: &mut [C64]) -> bool {
        let mut refused = Vec::new();
        let mut scale2 = vec![0.0; h.len()];
        let mut out: Vec<super::Uninit<'_>> = super::as_uninit(h).chunks_mut(1).collect();
        self.kernel.eval_chunk(
            &[omega],
            1.0,
            self.rigid.as_ref().map(|(r, w0)| (&r[..], *w0)),
            &mut out,
            &mut refused,
            &mut scale2,
        );
        refused.is_empty()
    }
}
