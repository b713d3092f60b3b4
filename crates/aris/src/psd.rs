//! Rank-revealing splits of symmetric positive semi-definite matrices (M, C, K).
//!
//! The state-space condensation, the rigid-body count and the zero classification all have to
//! decide which directions of a PSD matrix are zero — a massless pendulum angle, an undamped
//! bearing point, a free body's translation. Deciding that from eigenvalues compared with the
//! largest one fails both ways when values span many decades (a 1e-6 kg mass beside a 1e6 kg
//! one is not massless; a 1 N/m spring beside a 1e12 N/m one is a restraint), and comparing
//! with the largest eigenvalue *of a projection* counts rounding noise as a value (the cause
//! of issue 7's massless-angle defect).
//!
//! [`psd_split`] therefore:
//!
//! 1. treats a direction whose diagonal is below `ABS_REL · scale` as structurally zero,
//!    where `scale` is the largest diagonal of the *whole* matrix the decision is about (not of
//!    a projection of it). On the unit-weight patterns a diagonal is a sum of squared projected
//!    unit rows: an exact zero comes out as rounding noise, and `ABS_REL = 1e-14` leaves room
//!    for the projection noise of a constraint group (1e-20 and 1e-24 were tried and made
//!    rigid-body directions of the five-axis system live). The price: a coefficient below
//!    ~1e-7 of the others in one element's row counts as absent (an open finding);
//! 2. scales the rest symmetrically to unit diagonal (Jacobi equilibration: the decision is
//!    independent of the units and size of each coordinate);
//! 3. runs a diagonally pivoted Cholesky factorisation `P̂ = L Lᵀ` of the scaled matrix and
//!    stops when the largest remaining Schur-complement diagonal is below `REL = 1e-13`
//!    (the scaled matrix has unit diagonal, so this is a relative decision per direction).
//!
//! The range is represented by the pivot coordinates (unit vectors — sparsity and exactly
//! zero couplings are preserved), the null space by `[−L₁⁻ᵀ L₂ᵀ; I]` unscaled: each null
//! vector is one non-pivot coordinate plus a combination of pivot coordinates, so
//! `[E_pivots, N]` is unit triangular up to scaling and always invertible.

use nalgebra::DMatrix;

/// A direction whose diagonal is below this fraction of the matrix' largest diagonal is
/// structurally zero.
pub(crate) const ABS_REL: f64 = 1e-14;
/// Pivoted Cholesky stops when the largest scaled Schur diagonal is below this.
pub(crate) const REL: f64 = 1e-13;

/// The split of a PSD matrix `P` (p × p) into range and null directions.
#[derive(Debug, Clone)]
pub(crate) struct PsdSplit {
    /// Pivot coordinates spanning a complement of the null space (unit vectors `e_p`).
    pub pivots: Vec<usize>,
    /// Null-space basis (p × (p − rank)), each column of unit Euclidean norm; `P · null ≈ 0`.
    pub null: DMatrix<f64>,
}

/// Splits a unit-weight pattern of [`crate::system::Reduced`] (or a projection of one onto
/// unit vectors): a sum of unit rows, so a diagonal is at most the number of elements on it
/// and 1 is the scale against which rounding noise is judged — an element that the rigid
/// links make inactive leaves ~1e-33 on the diagonal, not a value.
pub(crate) fn psd_split(p: &DMatrix<f64>) -> PsdSplit {
    psd_split_scaled(p, Some(1.0))
}

/// As [`psd_split`], deciding structural zeros against `scale` (the largest diagonal of the
/// matrix the decision is about, when `p` is a projection of it).
pub(crate) fn psd_split_scaled(p: &DMatrix<f64>, scale: Option<f64>) -> PsdSplit {
    split(p, scale, true)
}

/// [`psd_split_scaled`] with every Schur update carried out, the textbook loop: the reference
/// the zero-column skip is tested against (same pivots, same null space).
#[cfg(test)]
pub(crate) fn psd_split_every_update(p: &DMatrix<f64>, scale: Option<f64>) -> PsdSplit {
    split(p, scale, false)
}

/// The diagonally pivoted Cholesky split behind [`psd_split_scaled`]; `skip_zeros` skips the
/// update of a column whose pivot-column entry is zero (see the loop).
fn split(p: &DMatrix<f64>, scale: Option<f64>, skip_zeros: bool) -> PsdSplit {
    let n = p.nrows();
    let dmax = (0..n).map(|i| p[(i, i)]).fold(0.0_f64, f64::max);
    let scale = scale.unwrap_or(dmax).max(dmax);
    let floor = ABS_REL * scale;
    let live: Vec<usize> = (0..n)
        .filter(|&i| p[(i, i)].is_finite() && p[(i, i)] > floor)
        .collect();
    // Scaled copy on the live coordinates: P̂ = S P S, S = diag(1/√P_ii).
    let s: Vec<f64> = live.iter().map(|&i| 1.0 / p[(i, i)].sqrt()).collect();
    let m = live.len();
    let mut a = DMatrix::from_fn(m, m, |i, j| p[(live[i], live[j])] * s[i] * s[j]);
    // Diagonally pivoted Cholesky, in place; rows and columns are swapped physically (the
    // same pivots and arithmetic as an index permutation, but the Schur update runs over
    // contiguous columns). `perm[k]`: the live index now at position k.
    let mut perm: Vec<usize> = (0..m).collect();
    let mut rank = 0;
    while rank < m {
        let (mut best, mut bv) = (rank, f64::NEG_INFINITY);
        for k in rank..m {
            let v = a[(k, k)];
            if v > bv {
                (best, bv) = (k, v);
            }
        }
        if bv.is_nan() || bv <= REL {
            break;
        }
        if best != rank {
            a.swap_rows(rank, best);
            a.swap_columns(rank, best);
            perm.swap(rank, best);
        }
        let d = bv.sqrt();
        // Column of L: l_k = a[k, rank] / d for the remaining k; Schur update.
        let col: Vec<f64> = (rank + 1..m).map(|k| a[(k, rank)] / d).collect();
        a[(rank, rank)] = d;
        for (x, k) in (rank + 1..m).enumerate() {
            a[(k, rank)] = col[x];
        }
        // A zero entry of the column changes nothing (`t −= cx·0` leaves every finite `t` as it
        // is, up to the sign of a zero), so its column's update is skipped: a sparse pattern's
        // split costs O(n²·nnz/n), not O(n³). Only with a finite column (∞·0 is NaN).
        let skip = skip_zeros && col.iter().all(|x| x.is_finite());
        for (y, l) in (rank + 1..m).enumerate() {
            let cy = col[y];
            if cy == 0.0 && skip {
                continue;
            }
            let mut dst = a.column_mut(l);
            let dst = &mut dst.as_mut_slice()[rank + 1..m];
            for (t, &cx) in dst.iter_mut().zip(&col) {
                *t -= cx * cy;
            }
        }
        rank += 1;
    }
    let pivots: Vec<usize> = perm[..rank].iter().map(|&k| live[k]).collect();
    // Null vectors: for each non-pivot live coordinate j, x_piv = −L₁⁻ᵀ l₂(j), x_j = 1, then
    // unscaled by S; for each dead coordinate, its unit vector.
    let mut cols: Vec<Vec<f64>> = Vec::new();
    for pj in rank..m {
        let kj = perm[pj];
        // l₂(j): the row of L for j over the pivot columns.
        let l2: Vec<f64> = (0..rank).map(|c| a[(pj, c)]).collect();
        // Solve L₁ᵀ y = l₂ (L₁ lower triangular: L₁[r][c] = a[r, c] for r ≥ c).
        let mut y = vec![0.0; rank];
        for r in (0..rank).rev() {
            let mut acc = l2[r];
            for q in r + 1..rank {
                acc -= a[(q, r)] * y[q];
            }
            y[r] = acc / a[(r, r)];
        }
        let mut v = vec![0.0; n];
        for r in 0..rank {
            let k = perm[r];
            v[live[k]] = -y[r] * s[k];
        }
        v[live[kj]] = s[kj];
        cols.push(v);
    }
    let mut is_live = vec![false; n];
    for &i in &live {
        is_live[i] = true;
    }
    for i in 0..n {
        if !is_live[i] {
            let mut v = vec![0.0; n];
            v[i] = 1.0;
            cols.push(v);
        }
    }
    let mut null = DMatrix::zeros(n, cols.len());
    for (j, c) in cols.iter().enumerate() {
        let norm = c.iter().map(|x| x * x).sum::<f64>().sqrt();
        for i in 0..n {
            null[(i, j)] = c[i] / norm;
        }
    }
    PsdSplit { pivots, null }
}

/// Unit columns `e_p` (n × pivots.len()).
pub(crate) fn unit_columns(n: usize, pivots: &[usize]) -> DMatrix<f64> {
    let mut e = DMatrix::zeros(n, pivots.len());
    for (j, &p) in pivots.iter().enumerate() {
        e[(p, j)] = 1.0;
    }
    e
}

/// Inverse of a symmetric positive-definite matrix by Jacobi-scaled Cholesky; `None` if it is
/// not positive definite to working precision (scaled condition beyond 1e13).
pub(crate) fn spd_inverse(p: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = p.nrows();
    if n == 0 {
        return Some(p.clone());
    }
    if (0..n).any(|i| !(p[(i, i)].is_finite() && p[(i, i)] > 0.0)) {
        return None;
    }
    let s: Vec<f64> = (0..n).map(|i| 1.0 / p[(i, i)].sqrt()).collect();
    // The scaled, symmetrised matrix in faer (its self-adjoint eigenvalues and Cholesky are
    // blocked: O(n³) at matrix-product speed).
    let a = faer::Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (p[(i, j)] + p[(j, i)]) * s[i] * s[j]);
    let ev = a.self_adjoint_eigenvalues(faer::Side::Lower).ok()?;
    let (lo, hi) = ev
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(l, h), &v| (l.min(v), h.max(v)));
    if !(lo > 0.0 && hi / lo < 1e13) {
        return None;
    }
    use faer::linalg::solvers::DenseSolveCore;
    let inv = a.llt(faer::Side::Lower).ok()?.inverse();
    let out = DMatrix::from_fn(n, n, |i, j| inv[(i, j)] * s[i] * s[j]);
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// A symmetric positive-definite matrix factored by Jacobi-scaled Cholesky, for solves
/// `P⁻¹ R` without forming `P⁻¹` (the explicit inverse times R loses up to κ(P)·ε more:
/// measured 100× on the five-axis elastic example's M⁻¹K, κ(M) ≈ 2e5).
pub(crate) struct SpdSolver {
    llt: Option<faer::linalg::solvers::Llt<f64>>,
    s: Vec<f64>,
}

/// `S P S` symmetrised, `S = diag(1/√P_ii)`, as faer; `None` if a diagonal is not positive
/// and finite.
fn scaled(p: &DMatrix<f64>) -> Option<faer::Mat<f64>> {
    let n = p.nrows();
    if (0..n).any(|i| !(p[(i, i)].is_finite() && p[(i, i)] > 0.0)) {
        return None;
    }
    let s: Vec<f64> = (0..n).map(|i| 1.0 / p[(i, i)].sqrt()).collect();
    Some(faer::Mat::<f64>::from_fn(n, n, |i, j| {
        0.5 * (p[(i, j)] + p[(j, i)]) * s[i] * s[j]
    }))
}

impl SpdSolver {
    /// Factors `p`; `None` as for [`spd_inverse`] (not positive definite to working precision:
    /// scaled condition beyond 1e13). The same as [`SpdSolver::well_conditioned`] and then
    /// [`SpdSolver::factor`] (which a caller may run side by side, the check on another core).
    pub(crate) fn new(p: &DMatrix<f64>) -> Option<Self> {
        if !Self::well_conditioned(p) {
            return None;
        }
        Self::factor(p)
    }

    /// The condition test of [`SpdSolver::new`] alone: every diagonal positive and finite,
    /// and the Jacobi-scaled `S P S` (unit diagonal, symmetrised) has eigenvalues
    /// `0 < λ_min`, `λ_max/λ_min < 1e13` (faer's self-adjoint eigenvalues, O(n³)).
    pub(crate) fn well_conditioned(p: &DMatrix<f64>) -> bool {
        let n = p.nrows();
        if n == 0 {
            return true;
        }
        let Some(a) = scaled(p) else {
            return false;
        };
        let Ok(ev) = a.self_adjoint_eigenvalues(faer::Side::Lower) else {
            return false;
        };
        let (lo, hi) = ev
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |(l, h), &v| (l.min(v), h.max(v)));
        lo > 0.0 && hi / lo < 1e13
    }

    /// The Cholesky factor of [`SpdSolver::new`] without its condition test: `None` only if
    /// a diagonal is not positive and finite or the factorisation breaks down. A solver from
    /// here is trusted only together with [`SpdSolver::well_conditioned`].
    pub(crate) fn factor(p: &DMatrix<f64>) -> Option<Self> {
        let n = p.nrows();
        if n == 0 {
            return Some(Self {
                llt: None,
                s: Vec::new(),
            });
        }
        let a = scaled(p)?;
        let s: Vec<f64> = (0..n).map(|i| 1.0 / p[(i, i)].sqrt()).collect();
        let llt = a.llt(faer::Side::Lower).ok()?;
        Some(Self { llt: Some(llt), s })
    }

    /// `P⁻¹ r` = `S (S P S)⁻¹ S r`; `None` if the result is not finite.
    pub(crate) fn solve(&self, r: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        use faer::linalg::solvers::Solve;
        let Some(llt) = &self.llt else {
            return Some(r.clone());
        };
        let s = &self.s;
        let mut x = faer::Mat::<f64>::from_fn(r.nrows(), r.ncols(), |i, j| r[(i, j)] * s[i]);
        llt.solve_in_place(x.as_mut());
        let out = DMatrix::from_fn(r.nrows(), r.ncols(), |i, j| x[(i, j)] * s[i]);
        out.iter().all(|v| v.is_finite()).then_some(out)
    }
}

/// A copy of a nalgebra matrix as a faer one (both column-major).
pub(crate) fn to_faer(a: &DMatrix<f64>) -> faer::Mat<f64> {
    faer::Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)])
}

/// A copy of a faer matrix as a nalgebra one.
pub(crate) fn from_faer(a: faer::MatRef<'_, f64>) -> DMatrix<f64> {
    DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)])
}

/// `a · b` by faer's blocked product (nalgebra's is several times slower from n ≈ 100).
pub(crate) fn mul(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    assert_eq!(a.ncols(), b.nrows(), "mul: shapes");
    if a.nrows() * a.ncols() * b.ncols() < 32 * 32 * 32 {
        return a * b;
    }
    let p = to_faer(a) * to_faer(b);
    from_faer(p.as_ref())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// diag(1e6, 0, 1e-6): the 1e-6 entry is 1e-12 of the largest, yet a value, not noise.
    #[test]
    fn widely_scaled_diagonal_keeps_its_small_entry() {
        let p = DMatrix::from_diagonal(&nalgebra::dvector![1e6, 0.0, 1e-6]);
        let s = psd_split_scaled(&p, None);
        let mut piv = s.pivots.clone();
        piv.sort();
        assert_eq!(piv, vec![0, 2]);
        assert_eq!(s.null.ncols(), 1);
        assert_eq!(s.null[(1, 0)].abs(), 1.0);
    }

    /// m·[1 1; 1 1] (an inertia on z1 + z2): rank 1, null vector (1, −1)/√2.
    #[test]
    fn rank_one_combination() {
        let p = DMatrix::from_row_slice(2, 2, &[3.0, 3.0, 3.0, 3.0]);
        let s = psd_split_scaled(&p, None);
        assert_eq!(s.pivots.len(), 1);
        let v = s.null.column(0);
        assert!((v[0] + v[1]).abs() < 1e-15 && (v[0].abs() - 0.5f64.sqrt()).abs() < 1e-15);
        assert!((&p * v).norm() < 1e-14);
    }

    /// A rounding-level diagonal (1e-30 beside 1e3) is structurally zero even though scaling
    /// would blow it up to 1.
    #[test]
    fn rounding_noise_is_zero() {
        let p = DMatrix::from_row_slice(2, 2, &[1e3, 1e-14, 1e-14, 1e-30]);
        let s = psd_split_scaled(&p, None);
        assert_eq!(s.pivots, vec![0]);
        assert_eq!(s.null.ncols(), 1);
    }

    #[test]
    fn spd_inverse_of_widely_scaled_diagonal_is_exact() {
        let p = DMatrix::from_diagonal(&nalgebra::dvector![1e9, 1e-9]);
        let inv = spd_inverse(&p).unwrap();
        assert!((inv[(0, 0)] * 1e9 - 1.0).abs() < 1e-15);
        assert!((inv[(1, 1)] * 1e-9 - 1.0).abs() < 1e-15);
        assert!(spd_inverse(&DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0])).is_none());
    }
}
