//! Modal (diagonal) form of the exact time response.
//!
//! With `A = V Λ V⁻¹` (faer's non-symmetric eigensolver; columns of V of unit length), the
//! response of `ẋ = A x + b u` is a sum of exponentials:
//!
//! * **Harmonic input** `u = Σ_h Im{a_h e^{iω_h t}}`, `a_h = A_h e^{iφ_h}`: the steady state is
//!   `x_p(t) = Σ_h Im{X_h e^{iω_h t}}`, `(iω_h I − A) X_h = b a_h` (solved directly, as the dense
//!   path does for a steady start: a modal sum `V (iω − Λ)⁻¹ V⁻¹ b` loses digits to cancelling
//!   residues of stiff modes, measured 1e-7 at κ(V) = 1e4); from rest the homogeneous part
//!   `Σ_k v_k c_k e^{λ_k t}` cancels it at t = 0: `c = −V⁻¹ x_p(0)`, conjugate for conjugate
//!   roots. Every output is then `y(t) = Re Σ_j H_j e^{s_j t}` over the
//!   exponents `s_j ∈ {iω_h} ∪ {λ_k}` (one per conjugate pair, weight 2): the closed-form solution
//!   of the same equation the dense exosystem steps, evaluated at each sample with no recursion.
//!   At `t = (jB + i)Δt` the factor `e^{s t} = e^{s jBΔt} · e^{s iΔt}` is two exponentials from
//!   tables, so an error does not accumulate over steps, and a block of B samples of every
//!   output is one real matrix product `Tᵀ G` (T: the B × 2J table, G: each block's coefficients).
//! * **Sampled input (first-order hold)**: `η_{k+1} = μ η_k + β₀ u_k + β₁ u_{k+1}` per mode,
//!   `μ = e^{λΔt}`, `β = V⁻¹ γ` from the dense step's exact `γ₀ = Γ₁ − Γ₂`, `γ₁ = Γ₂`: a
//!   diagonal complex update (one per conjugate pair) instead of a dense `na × na` one.
//!
//! Used only when it can be trusted: V has a condition number `κ₁(V) ≤` [`MAX_CONDITION`]
//! (a defective or nearly defective A — rigid-body modes, repeated roots without a full set
//! of vectors — is refused), the eigenvalues come in exact conjugate pairs, every column
//! satisfies `‖Φ v − e^{λΔt} v‖ ≤ 1e-10·max(1, ‖AΔt‖₁)` against the dense step Φ, and (harmonic,
//! from rest) no excitation frequency lies so close to a root that the particular and
//! homogeneous parts cancel: `|iω − λ|·T ≥ 1e-3` over the run's duration T, which bounds the
//! cancellation's rounding to `ε / 1e-3` of the channel's amplitude. Otherwise the reason is
//! returned and the caller steps densely.

use faer::MatRef;
use nalgebra::DMatrix;

use crate::frf::C64;

/// Largest accepted `κ₁(V) = ‖V‖₁‖V⁻¹‖₁` (unit columns). The modal sums lose about
/// `κ·ε ≈ 1e-10` of the channel's scale at this bound, below the 1e-9 the paths agree to.
pub const MAX_CONDITION: f64 = 1e6;

/// Smallest accepted `|iω − λ|·T` for a run from rest (see the module documentation).
const MIN_DETUNING_TIME: f64 = 1e-3;

/// An eigendecomposition `A = V Λ V⁻¹`, columns ordered: `nc` complex representatives
/// (Im λ > 0), their `nc` conjugates, `nr` real roots.
pub(super) struct Basis {
    pub lam: Vec<C64>,
    pub v: DMatrix<C64>,
    pub v_inv: DMatrix<C64>,
    pub nc: usize,
    pub nr: usize,
    /// κ₁(V).
    pub kappa: f64,
    /// Clusters of (nearly) repeated complex roots among the representatives: columns
    /// `start..start + k` of V span an invariant subspace, `A W = W B` with B (k × k) dense.
    pub clusters: Vec<Cluster>,
}

/// A block of the block-diagonal form: `A W = W B`, W = columns `start..start + k` of V.
pub(super) struct Cluster {
    pub start: usize,
    pub b: DMatrix<C64>,
}

/// Relative distance below which roots are treated as one cluster (a block, not a diagonal):
/// a root repeated by symmetry (six identical isolators) comes out split by rounding, its
/// computed eigenvectors nearly parallel (κ(V) = 1e13 on the peers' 24-coordinate gearbox).
const CLUSTER_REL: f64 = 1e-6;

/// `e^M` of a small complex matrix through its real form `[[X, −Y], [Y, X]]`.
pub(super) fn cexp(m: &DMatrix<C64>) -> DMatrix<C64> {
    let k = m.nrows();
    let r = DMatrix::from_fn(2 * k, 2 * k, |i, j| {
        let z = m[(i % k, j % k)];
        match (i < k, j < k) {
            (true, true) | (false, false) => z.re,
            (true, false) => -z.im,
            (false, true) => z.im,
        }
    });
    let e = r.exp();
    DMatrix::from_fn(k, k, |i, j| C64::new(e[(i, j)], e[(i + k, j)]))
}

/// An orthonormal basis of the invariant subspace of the k roots nearest `sigma` by inverse
/// subspace iteration, with `B = Wᴴ A W`; `None` unless `‖A W − W B‖ ≤ 1e-13·‖A‖₁` within 8
/// iterations (a defective cluster never gets there).
fn invariant_subspace(
    a: &DMatrix<f64>,
    sigma: C64,
    k: usize,
) -> Option<(DMatrix<C64>, DMatrix<C64>)> {
    let n = a.nrows();
    let ac = a.map(|x| C64::new(x, 0.0));
    let anorm = norm1(&ac);
    let shifted = DMatrix::from_fn(n, n, |i, j| {
        ac[(i, j)] - if i == j { sigma } else { C64::new(0.0, 0.0) }
    });
    let lu = shifted.lu();
    // A fixed pseudo-random start (deterministic), orthonormalised.
    let mut seed = 0x9E37_79B9_7F4A_7C15_u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut w = DMatrix::from_fn(n, k, |_, _| C64::new(rnd(), rnd()))
        .qr()
        .q();
    for _ in 0..8 {
        let z = lu.solve(&w)?;
        if z.iter().any(|v| !(v.re.is_finite() && v.im.is_finite())) {
            return None;
        }
        w = z.qr().q();
        let b = w.adjoint() * &ac * &w;
        let r = &ac * &w - &w * &b;
        if norm1(&r) <= 1e-13 * anorm {
            return Some((w, b));
        }
    }
    None
}

impl Basis {
    /// Representatives: one per conjugate pair, then the real roots.
    pub fn reps(&self) -> Vec<usize> {
        (0..self.nc)
            .chain(2 * self.nc..2 * self.nc + self.nr)
            .collect()
    }

    /// 2 for a pair's representative (the pair's sum is twice its real part), 1 for a real root.
    pub fn weight(&self, k: usize) -> f64 {
        if k < self.nc {
            2.0
        } else {
            1.0
        }
    }

    /// `C V` (rows × nx).
    pub fn cv(&self, c: &DMatrix<f64>) -> DMatrix<C64> {
        c.map(|x| C64::new(x, 0.0)) * &self.v
    }
}

fn norm1(m: &DMatrix<C64>) -> f64 {
    (0..m.ncols())
        .map(|j| m.column(j).iter().map(|z| z.norm()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The modal basis of A, checked against the dense exact step `phi = e^{AΔt}`; `Err` gives the
/// reason it cannot be used.
pub(super) fn basis(
    a: &DMatrix<f64>,
    phi: &DMatrix<f64>,
    dt: f64,
) -> std::result::Result<Basis, String> {
    let n = a.nrows();
    if n == 0 {
        return Err("the model has no dynamic state".into());
    }
    let fa = faer::Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    let evd = fa
        .eigen()
        .map_err(|e| format!("the eigensolver failed ({e:?})"))?;
    let (s, u) = (evd.S(), evd.U());
    let col = |j: usize| -> Vec<C64> {
        (0..n)
            .map(|i| C64::new(u[(i, j)].re, u[(i, j)].im))
            .collect()
    };
    let (mut pos, mut neg, mut real) = (vec![], 0usize, vec![]);
    for j in 0..n {
        let l = C64::new(s[j].re, s[j].im);
        if !(l.re.is_finite() && l.im.is_finite()) {
            return Err("an eigenvalue is not finite".into());
        }
        match l.im.partial_cmp(&0.0) {
            Some(std::cmp::Ordering::Greater) => pos.push(j),
            Some(std::cmp::Ordering::Less) => neg += 1,
            _ => real.push(j),
        }
    }
    if pos.len() != neg {
        return Err(format!(
            "the eigenvalues are not in exact conjugate pairs ({} above the real axis, {neg} below)",
            pos.len()
        ));
    }
    let (nc, nr) = (pos.len(), real.len());
    let mut lam = vec![C64::new(0.0, 0.0); n];
    let mut v = DMatrix::<C64>::zeros(n, n);
    let unit = |x: Vec<C64>| -> Vec<C64> {
        let nrm = x.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        x.into_iter().map(|z| z / nrm).collect()
    };
    // Clusters of nearly equal roots above the axis (union of close pairs), in order.
    let lam_of = |j: usize| C64::new(s[j].re, s[j].im);
    let mut group: Vec<usize> = (0..pos.len()).collect();
    for p in 0..pos.len() {
        for q in 0..p {
            let (lp, lq) = (lam_of(pos[p]), lam_of(pos[q]));
            if (lp - lq).norm() <= CLUSTER_REL * lp.norm().max(lq.norm()) {
                let (gp, gq) = (group[p], group[q]);
                for g in group.iter_mut() {
                    if *g == gp {
                        *g = gq;
                    }
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..pos.len()).collect();
    order.sort_by_key(|&p| (group[p], p));
    let mut clusters = Vec::new();
    let mut k = 0;
    while k < order.len() {
        let g = group[order[k]];
        let len = order[k..].iter().take_while(|&&p| group[p] == g).count();
        let members: Vec<usize> = order[k..k + len].iter().map(|&p| pos[p]).collect();
        let cols: DMatrix<C64> = if len == 1 {
            let x = unit(col(members[0]));
            DMatrix::from_fn(n, 1, |i, _| x[i])
        } else {
            let sigma = members.iter().map(|&j| lam_of(j)).sum::<C64>() / len as f64;
            let sigma = sigma + C64::new(1e-9, 1e-9) * sigma.norm();
            let (w, b) = invariant_subspace(a, sigma, len).ok_or_else(|| {
                format!(
                    "{len} roots near {sigma:.6e} have no well-conditioned invariant subspace \
                     (defective)"
                )
            })?;
            clusters.push(Cluster { start: k, b });
            w
        };
        for (m, &j) in members.iter().enumerate() {
            lam[k + m] = lam_of(j);
            lam[k + m + nc] = lam_of(j).conj();
            for i in 0..n {
                v[(i, k + m)] = cols[(i, m)];
                v[(i, k + m + nc)] = cols[(i, m)].conj();
            }
        }
        k += len;
    }
    for (k, &j) in real.iter().enumerate() {
        // A real root's vector is real up to a complex factor: remove it, keep the real part.
        let x = col(j);
        let big = x
            .iter()
            .copied()
            .max_by(|p, q| p.norm().total_cmp(&q.norm()))
            .unwrap_or(C64::new(1.0, 0.0));
        let ph = if big.norm() > 0.0 {
            big / big.norm()
        } else {
            C64::new(1.0, 0.0)
        };
        let x = unit(x.into_iter().map(|z| C64::new((z / ph).re, 0.0)).collect());
        lam[2 * nc + k] = C64::new(s[j].re, 0.0);
        for i in 0..n {
            v[(i, 2 * nc + k)] = x[i];
        }
    }
    if v.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return Err("an eigenvector is not finite".into());
    }
    let v_inv = v
        .clone()
        .lu()
        .try_inverse()
        .ok_or_else(|| "the eigenvector matrix is singular (a defective root)".to_string())?;
    let kappa = norm1(&v) * norm1(&v_inv);
    if !(kappa.is_finite() && kappa <= MAX_CONDITION) {
        return Err(format!(
            "the eigenvector matrix has condition {kappa:.1e} (limit {MAX_CONDITION:.0e}): the \
             state matrix is defective or nearly so (rigid-body motion, coincident roots)"
        ));
    }
    // Each column against the dense exact step: ‖Φ v − e^{λΔt} v‖ (unit v).
    let adt = a
        .column_iter()
        .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
        * dt;
    let tol = 1e-10 * adt.max(1.0);
    let phic = phi.map(|x| C64::new(x, 0.0));
    let pv = &phic * &v;
    let in_cluster = |k: usize| {
        let r = if k >= nc && k < 2 * nc { k - nc } else { k };
        k < 2 * nc
            && clusters
                .iter()
                .any(|c| r >= c.start && r < c.start + c.b.nrows())
    };
    for c in &clusters {
        let kk = c.b.nrows();
        let e = cexp(&(&c.b * C64::new(dt, 0.0)));
        let w = v.columns(c.start, kk);
        let r = pv.columns(c.start, kk) - w * &e;
        let r = norm1(&r.into_owned());
        if r.is_nan() || r > tol {
            return Err(format!(
                "a cluster of {kk} roots disagrees with the exact step by {r:.1e} (limit {tol:.1e})"
            ));
        }
    }
    for k in 0..n {
        if in_cluster(k) {
            continue;
        }
        let mu = (lam[k] * dt).exp();
        let r = (0..n)
            .map(|i| (pv[(i, k)] - mu * v[(i, k)]).norm_sqr())
            .sum::<f64>()
            .sqrt();
        if r.is_nan() || r > tol {
            return Err(format!(
                "mode {k} (λ = {:.6e}) disagrees with the exact step by {r:.1e} (limit {tol:.1e})",
                lam[k]
            ));
        }
    }
    Ok(Basis {
        lam,
        v,
        v_inv,
        nc,
        nr,
        kappa,
        clusters,
    })
}

/// Harmonic excitation in modal form: the exponents `s_j` and, per output row, the
/// coefficients `H_{rj}` of `y_r(t) = Re Σ_j H_{rj} e^{s_j t}`.
#[derive(Clone)]
pub(super) struct Exponentials {
    pub s: Vec<C64>,
    pub h: DMatrix<C64>,
    /// Blocks: `y_r(t) += Re{g_r e^{Bt} c}` (g: rows × k, weight included).
    pub blocks: Vec<BlockTerm>,
}

/// One cluster's term `Re{g e^{Bt} c}` of every row.
#[derive(Clone)]
pub(super) struct BlockTerm {
    pub b: DMatrix<C64>,
    pub c: Vec<C64>,
    pub g: DMatrix<C64>,
}

impl Basis {
    fn cluster_of(&self, k: usize) -> Option<&Cluster> {
        self.clusters
            .iter()
            .find(|c| k >= c.start && k < c.start + c.b.nrows())
    }
}

/// The exponentials of a harmonic run (see the module documentation). `harm`: (ω_h rad/s,
/// a_h complex amplitude, X_h the complex steady-state amplitude of the state); rows of
/// `c`/`d` are the outputs; the input itself is appended as the last row. `duration`: the
/// run's length T, s.
pub(super) fn harmonic(
    basis: &Basis,
    c: &DMatrix<f64>,
    d: &[f64],
    harm: &[(f64, C64, Vec<C64>)],
    from_rest: bool,
    duration: f64,
) -> std::result::Result<Exponentials, String> {
    let n = basis.lam.len();
    let cv = basis.cv(c);
    let ny = c.nrows();
    let reps = basis.reps();
    let mut s = Vec::new();
    let mut coef: Vec<Vec<C64>> = vec![vec![]; ny + 1];
    let mut xp0 = vec![0.0; n];
    let mut ck_all: Vec<C64> = Vec::new();
    for (w, a, x) in harm {
        let iw = C64::new(0.0, *w);
        if from_rest {
            for k in 0..n {
                let det = iw - basis.lam[k];
                if det.norm() * duration < MIN_DETUNING_TIME {
                    return Err(format!(
                        "the excitation at {:.6e} Hz is within {:.1e} rad/s of the root {:.6e} \
                         (over {duration:.3e} s the particular and transient parts would cancel)",
                        w / (2.0 * std::f64::consts::PI),
                        det.norm(),
                        basis.lam[k]
                    ));
                }
            }
        }
        s.push(iw);
        for o in 0..ny {
            let y: C64 = (0..n).map(|k| x[k] * c[(o, k)]).sum::<C64>() + d[o] * a;
            // Im{Y e^{iωt}} = Re{−iY e^{iωt}}.
            coef[o].push(C64::new(y.im, -y.re));
        }
        coef[ny].push(C64::new(a.im, -a.re));
        for k in 0..n {
            xp0[k] += x[k].im;
        }
    }
    if from_rest {
        // c = V⁻¹ (x(0) − x_p(0)), x(0) = 0.
        let ck = &basis.v_inv
            * nalgebra::DVector::from_iterator(n, xp0.iter().map(|&v| C64::new(-v, 0.0)));
        ck_all = ck.iter().copied().collect();
        for &k in &reps {
            if basis.cluster_of(k).is_some() {
                continue;
            }
            s.push(basis.lam[k]);
            let wk = basis.weight(k);
            for o in 0..ny {
                coef[o].push(cv[(o, k)] * ck[k] * wk);
            }
            coef[ny].push(C64::new(0.0, 0.0));
        }
    }
    let mut blocks = Vec::new();
    if from_rest {
        for cl in &basis.clusters {
            let kk = cl.b.nrows();
            blocks.push(BlockTerm {
                b: cl.b.clone(),
                c: (0..kk).map(|m| ck_all[cl.start + m]).collect(),
                g: DMatrix::from_fn(ny + 1, kk, |r, m| {
                    if r < ny {
                        cv[(r, cl.start + m)] * 2.0
                    } else {
                        C64::new(0.0, 0.0)
                    }
                }),
            });
        }
    }
    let j = s.len();
    let h = DMatrix::from_fn(ny + 1, j, |r, q| coef[r][q]);
    let finite = |z: &C64| z.re.is_finite() && z.im.is_finite();
    if !h.iter().all(finite) || !blocks.iter().all(|b| b.c.iter().all(finite)) {
        return Err("a modal coefficient overflowed".into());
    }
    Ok(Exponentials { s, h, blocks })
}

/// Samples `0..samples` (t = kΔt) of every row of `y_r(t) = Re Σ_j H_{rj} e^{s_j t}`, blocked:
/// one matrix product per row and item of [`CHUNK`] blocks (then checked for finiteness while
/// in cache, where the a-priori bound does not cover it), the items filled by [`parallel_fill`]
/// (each value is computed the same way whatever the thread count). Also returns per row the
/// first non-finite sample.
#[cfg(test)]
pub(super) fn evaluate(
    e: &Exponentials,
    dt: f64,
    samples: usize,
) -> (Vec<Vec<f64>>, Vec<Option<usize>>) {
    let prep = prepare(e.clone(), dt, samples);
    let (out, bad, _) = evaluate_prepared(&prep, Rows::fresh(e.h.nrows(), samples));
    (out, bad)
}

/// Rows, their first non-finite samples, the sample times if asked.
type Evaluated = (Vec<Vec<f64>>, Vec<Option<usize>>, Option<Vec<f64>>);

/// Samples per block: the whole run up to 2048, else 1024.
fn block_len(samples: usize) -> usize {
    if samples <= 2048 {
        samples.max(1)
    } else {
        1024
    }
}

/// The rows an evaluation writes: fresh zeros (the allocator maps untouched pages), the first
/// `faulted` pieces of [`CHUNK`] blocks (row by row, in order: the items' order) already
/// faulted in.
///
/// No `MADV_HUGEPAGE` on them: measured on this project's machine (see `time::pages`), 0.74–1.1×
/// the 4 KiB time with free 2 MiB blocks at hand, but 4–8× slower once free memory is
/// fragmented (direct compaction), and 5–20× slower in about one call of four that gets free
/// blocks the host had taken back.
pub(super) struct Rows {
    rows: Vec<Vec<f64>>,
    faulted: usize,
}

impl Rows {
    /// `n` rows of `samples` zeros, none faulted in.
    pub fn fresh(n: usize, samples: usize) -> Self {
        Rows {
            rows: (0..n).map(|_| vec![0.0; samples]).collect(),
            faulted: 0,
        }
    }

    /// Faults the rows' pieces in, in item order, until `stop` is set (read before each piece,
    /// so this returns within one piece's faults of it). Run beside the set-up of an
    /// evaluation, on a core that would otherwise wait for it; the pieces not reached are
    /// faulted in by the evaluation's own threads as before. (The rows are allocated by the
    /// caller's thread, in its allocator arena: allocated on a pool thread, glibc serves them
    /// from that thread's arena and `calloc` then clears them with a store per byte, measured
    /// at 17 ms of CPU time per 1e6-sample, 26-row run.)
    pub fn fault_in_until(mut self, stop: &std::sync::atomic::AtomicBool) -> Self {
        let Some(samples) = self.rows.first().map(|y| y.len()) else {
            return self;
        };
        let piece = CHUNK * block_len(samples);
        'rows: for y in self.rows.iter_mut() {
            for part in y.chunks_mut(piece) {
                if stop.load(std::sync::atomic::Ordering::Acquire) {
                    break 'rows;
                }
                super::pages::prefault(part);
                self.faulted += 1;
            }
        }
        self
    }
}

/// What an evaluation needs before its first sample: the tables `e^{s iΔt}` (packed for the
/// product) and `e^{s jBΔt}`, the blocks' factors, the finiteness bound and the exponents each
/// row uses.
pub(super) struct Prepared {
    e: Exponentials,
    dt: f64,
    samples: usize,
    bl: usize,
    j_single: usize,
    tt: super::product::Table,
    t_max: f64,
    p: Vec<C64>,
    factors: Vec<Vec<C64>>,
    used: Vec<usize>,
}

/// The tables and bounds of `e` for `samples` samples at step `dt` (see [`Prepared`]).
pub(super) fn prepare(e: Exponentials, dt: f64, samples: usize) -> Prepared {
    let j = e.s.len();
    let rows = e.h.nrows();
    let bl = block_len(samples);
    let nb = samples.div_ceil(bl);
    // Blocks (clusters of repeated roots): table columns (e^{B iΔt} c)_m; block factors
    // P_jb = e^{B jb·bl·Δt}, formed exactly every 64 blocks and by products in between (a
    // row's coefficients g_r P_jb are formed where its pieces are filled).
    let kb: usize = e.blocks.iter().map(|b| b.c.len()).sum();
    let jt = j + kb;
    // Tᵀ: bl × 2jt column-major: column 2q = Re e^{s_q iΔt}, 2q+1 = Im (single exponents),
    // then the blocks' columns. The three tables are independent: built side by side.
    let mut tt_all = vec![0.0; bl * 2 * jt];
    let (p, factors) = {
        use rayon::prelude::*;
        let (single, block_cols) = tt_all.split_at_mut(bl * 2 * j);
        let tables = || {
            single
                .par_chunks_mut(2 * bl)
                .zip(e.s.par_iter())
                .for_each(|(col, &s)| {
                    for i in 0..bl {
                        let z = (s * (i as f64 * dt)).exp();
                        col[i] = z.re;
                        col[bl + i] = z.im;
                    }
                });
            let mut off = 0;
            for blk in &e.blocks {
                let kk = blk.c.len();
                let e1 = cexp(&(&blk.b * C64::new(dt, 0.0)));
                let mut v = nalgebra::DVector::from_column_slice(&blk.c);
                for i in 0..bl {
                    for m in 0..kk {
                        block_cols[2 * (off + m) * bl + i] = v[m].re;
                        block_cols[(2 * (off + m) + 1) * bl + i] = v[m].im;
                    }
                    v = &e1 * v;
                }
                off += kk;
            }
        };
        // P: e^{s_q · jb·bl·Δt}, nb × j.
        let p = || -> Vec<C64> {
            (0..nb)
                .into_par_iter()
                .flat_map_iter(|jb| {
                    let t0 = (jb * bl) as f64 * dt;
                    e.s.iter().map(move |&s| (s * t0).exp())
                })
                .collect()
        };
        let factors = || -> Vec<Vec<C64>> {
            e.blocks
                .iter()
                .map(|blk| {
                    let kk = blk.c.len();
                    let eb = cexp(&(&blk.b * C64::new(bl as f64 * dt, 0.0)));
                    let mut pj = DMatrix::<C64>::identity(kk, kk);
                    let mut all = Vec::with_capacity(nb * kk * kk);
                    for jb in 0..nb {
                        if jb % 64 == 0 {
                            pj = cexp(&(&blk.b * C64::new((jb * bl) as f64 * dt, 0.0)));
                        } else {
                            pj = &pj * &eb;
                        }
                        all.extend_from_slice(pj.as_slice());
                    }
                    all
                })
                .collect()
        };
        let ((), (p, factors)) = rayon::join(tables, || rayon::join(p, factors));
        (p, factors)
    };
    let j_single = j;
    let j = jt;
    // The a-priori finiteness bound (see `finite_bound`): the table's largest entry.
    let t_max = if tt_all.iter().all(|v| v.is_finite()) {
        tt_all.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
    } else {
        f64::INFINITY
    };
    let tt = super::product::Table::new(tt_all, bl, 2 * j);
    // Per row, the exponents it uses: a row whose coefficients past the first `used[r]`
    // single exponents are exactly zero (the input row: only the excitation's own) skips
    // those table columns; dropping exact zeros from a sum changes no rounding.
    let used: Vec<usize> = (0..rows)
        .map(|r| {
            let blocks_zero = e
                .blocks
                .iter()
                .all(|b| b.g.row(r).iter().all(|z| *z == C64::new(0.0, 0.0)));
            if !blocks_zero {
                return j;
            }
            (0..j_single)
                .rev()
                .find(|&q| e.h[(r, q)] != C64::new(0.0, 0.0))
                .map_or(0, |q| q + 1)
        })
        .collect();
    Prepared {
        e,
        dt,
        samples,
        bl,
        j_single,
        tt,
        t_max,
        p,
        factors,
        used,
    }
}

/// Fills `out` with the samples of `prep`'s rows, then (if `out` has one more row) the sample
/// times `t_k = k·Δt` (the same products as `sample_times`), every piece by the same pipeline.
pub(super) fn evaluate_prepared(prep: &Prepared, out: Rows) -> Evaluated {
    let Rows {
        rows: mut out,
        faulted,
    } = out;
    let (bl, dt) = (prep.bl, prep.dt);
    let rows = prep.e.h.nrows();
    assert!(out.len() == rows || out.len() == rows + 1);
    assert!(out.iter().all(|y| y.len() == prep.samples));
    let ctx = EvalCtx {
        tt: &prep.tt,
        t_max: prep.t_max,
        bl,
        j_single: prep.j_single,
        h: &prep.e.h,
        p: &prep.p,
        blocks: &prep.e.blocks,
        factors: &prep.factors,
        used: &prep.used,
    };
    let mut items = Vec::new();
    for (r, y) in out.iter_mut().enumerate() {
        for (c, part) in y.chunks_mut(CHUNK * bl).enumerate() {
            let faulted = items.len() < faulted;
            items.push(Item {
                r,
                c0: c * CHUNK,
                y: part,
                faulted,
            });
        }
    }
    let firsts = parallel_fill(items, |item, g| {
        if item.r == rows {
            for (i, v) in item.y.iter_mut().enumerate() {
                *v = (item.c0 * bl + i) as f64 * dt;
            }
            None
        } else {
            ctx.fill(item, g)
        }
    });
    let mut bad = vec![None; rows];
    for (r, first) in firsts {
        if let Some(k) = first {
            bad[r] = Some(bad[r].map_or(k, |b: usize| b.min(k)));
        }
    }
    let t = (out.len() > rows).then(|| out.pop().unwrap_or_default());
    (out, bad, t)
}

/// A piece of one output row: blocks `c0..` of row `r`, the samples `y` (every block full
/// but possibly the row's last).
pub(super) struct Item<'a> {
    r: usize,
    c0: usize,
    y: &'a mut [f64],
    /// Whether its pages were faulted in ahead ([`Rows::fault_in_until`]).
    faulted: bool,
}

/// Everything [`evaluate`] needs to fill an [`Item`].
struct EvalCtx<'a> {
    /// Tᵀ: bl × 2j, with its packed panels.
    tt: &'a super::product::Table,
    t_max: f64,
    bl: usize,
    j_single: usize,
    h: &'a DMatrix<C64>,
    /// e^{s_q · jb·bl·Δt}, nb × j_single.
    p: &'a [C64],
    /// The blocks (their `g`: rows × kk).
    blocks: &'a [BlockTerm],
    /// Per block, `P_jb = e^{B jb·bl·Δt}` (kk × kk column-major) for every jb.
    factors: &'a [Vec<C64>],
    used: &'a [usize],
}

impl EvalCtx<'_> {
    /// Writes the item's samples (`Tᵀ G`, one matrix product for its full blocks, one for a
    /// partial last block) and returns its first non-finite sample (index in the row).
    fn fill(&self, item: Item<'_>, g: &mut Vec<f64>) -> Option<usize> {
        let Item { r, c0, y, .. } = item;
        let (bl, j_single) = (self.bl, self.j_single);
        let ju = self.used[r];
        let w = 2 * ju;
        let nblk = y.len().div_ceil(bl);
        let full = y.len() / bl;
        let part = y.len() - full * bl;
        // G: w × nblk, column jb = [Re(H p), −Im(H p)] per exponent used.
        g.clear();
        g.resize(w * nblk, 0.0);
        for b in 0..nblk {
            let jb = c0 + b;
            let col = &mut g[b * w..(b + 1) * w];
            for q in 0..ju.min(j_single) {
                let z = self.h[(r, q)] * self.p[jb * j_single + q];
                col[2 * q] = z.re;
                col[2 * q + 1] = -z.im;
            }
            if ju > j_single {
                // (g_r P_jb)_m = Σ_l g_rl (P_jb)_lm, block after block.
                let mut q = j_single;
                for (blk, f) in self.blocks.iter().zip(self.factors) {
                    let kk = blk.c.len();
                    let pj = &f[jb * kk * kk..(jb + 1) * kk * kk];
                    for m in 0..kk {
                        let z: C64 = (0..kk).map(|l| blk.g[(r, l)] * pj[m * kk + l]).sum();
                        col[2 * q] = z.re;
                        col[2 * q + 1] = -z.im;
                        q += 1;
                    }
                }
            }
        }
        // Blocks whose samples are finite by construction need no pass over them.
        let bounded = g
            .chunks_exact(w.max(1))
            .all(|col| finite_bound(self.t_max, col));
        if full > 0 {
            self.tt
                .product(&mut y[..full * bl], bl, &g[..w * full], w, full);
        }
        if part > 0 {
            self.tt
                .product(&mut y[full * bl..], part, &g[w * full..], w, 1);
        }
        let mut first = None;
        if !bounded {
            super::dense::note_non_finite(y, c0 * bl, &mut first);
        }
        first
    }
}

/// Fills `items` with `fill` on every thread of the pool, each thread faulting in the pages of
/// the items it takes.
///
/// A first write to a fresh page costs a fault (on a virtual machine, one in the guest and one
/// in the host). Measured on this kind of machine (2 cores, 208 MB written once): one thread
/// faulting every page takes about as long as writing them all (84 ms), two threads each
/// faulting their own half 46–52 ms. So the items are split over the pool (rayon's
/// work-stealing split: each thread runs contiguous runs of items), and the thread that takes
/// an item first maps its pages with [`prefault`] (one `madvise(MADV_POPULATE_WRITE)` where
/// the kernel has it, else a write per page) and then fills it while it is fresh in the page
/// tables. Each sample is computed by the same code whichever thread takes its item: the result
/// is bitwise the same for any thread count. Returns `(row, first non-finite sample)` per item,
/// in item order.
pub(super) fn parallel_fill<'a, F>(items: Vec<Item<'a>>, fill: F) -> Vec<(usize, Option<usize>)>
where
    F: Fn(Item<'a>, &mut Vec<f64>) -> Option<usize> + Sync + Send,
{
    use rayon::prelude::*;
    items
        .into_par_iter()
        .with_max_len(1)
        .map_init(Vec::new, |g, item| {
            if !item.faulted {
                super::pages::prefault(item.y);
            }
            let r = item.r;
            (r, fill(item, g))
        })
        .collect()
}

/// Largest bound on a block's samples taken as "finite by construction" (far below
/// `f64::MAX ≈ 1.8e308`).
const SAFE_BOUND: f64 = 1e300;

/// Whether every sample `y_i = Σ_q T_iq g_q` of a block is finite without looking at it.
///
/// With every `|T_iq| ≤ t_max` (all finite) and `g` finite, each partial sum of the product,
/// in any order and with or without fused multiply–adds, is bounded by
/// `Σ_q |T_iq||g_q| (1 + ε)^K ≤ t_max ‖g‖₁ (1 + 2Kε)` (K = `g.len()`, Kε ≪ 1: the standard
/// bound on a rounded dot product, Higham, *Accuracy and Stability*, §3.1). Below
/// [`SAFE_BOUND`] nothing can overflow and no operand is inf or NaN, so every sample is
/// finite: the pass that checks them is needed only for blocks this bound does not cover.
pub(super) fn finite_bound(t_max: f64, g: &[f64]) -> bool {
    let g1: f64 = g.iter().map(|v| v.abs()).sum();
    let k = g.len() as f64;
    let bound = t_max * g1 * (1.0 + 2.0 * k * f64::EPSILON);
    // NaN (a non-finite coefficient or table entry) compares false: not bounded.
    bound <= SAFE_BOUND
}

/// Blocks per matrix product in [`evaluate`]: 64 × 1024 samples = 512 KiB, checked while in L2.
const CHUNK: usize = 64;

/// The diagonal update's coefficients, split into real and imaginary parts (one per mode).
struct FohCoef<'a> {
    mr: &'a [f64],
    mi: &'a [f64],
    b0r: &'a [f64],
    b0i: &'a [f64],
    b1r: &'a [f64],
    b1i: &'a [f64],
}

/// One block of the diagonal first-order-hold recursion: stores `[Re η, Im η, u]` per sample
/// into `buf` (column-major) and steps; `u` holds the block's samples and the next one (absent
/// for the run's last block, which takes no step after its last sample).
#[inline(never)]
fn foh_block(c: &FohCoef, u: &[f64], last: bool, re: &mut [f64], im: &mut [f64], buf: &mut [f64]) {
    let m = re.len();
    let nz = 2 * m + 1;
    let len = buf.len() / nz;
    for i in 0..len {
        let col = &mut buf[i * nz..(i + 1) * nz];
        col[..m].copy_from_slice(re);
        col[m..2 * m].copy_from_slice(im);
        col[2 * m] = u[i];
        if !(last && i + 1 == len) {
            let (u0, u1) = (u[i], u[i + 1]);
            for q in 0..m {
                let (xr, xi) = (re[q], im[q]);
                re[q] = c.mr[q] * xr - c.mi[q] * xi + (c.b0r[q] * u0 + c.b1r[q] * u1);
                im[q] = c.mr[q] * xi + c.mi[q] * xr + (c.b0i[q] * u0 + c.b1i[q] * u1);
            }
        }
    }
}

/// Modal first-order-hold run from rest: `η_{k+1} = μ η_k + β₀ u_k + β₁ u_{k+1}` per
/// representative mode, outputs `y = Re Σ w C v η + d u` by one matrix product per block.
pub(super) fn run_foh(
    basis: &Basis,
    dt: f64,
    gamma0: &[f64],
    gamma1: &[f64],
    c: &DMatrix<f64>,
    d: &[f64],
    u: &[f64],
) -> (Vec<Vec<f64>>, Vec<Option<usize>>) {
    let n = basis.lam.len();
    let reps = basis.reps();
    let m = reps.len();
    let to_c = |g: &[f64]| nalgebra::DVector::from_iterator(n, g.iter().map(|&x| C64::new(x, 0.0)));
    let b0 = &basis.v_inv * to_c(gamma0);
    let b1 = &basis.v_inv * to_c(gamma1);
    let split = |f: &dyn Fn(usize) -> C64| -> (Vec<f64>, Vec<f64>) {
        reps.iter().map(|&k| (f(k).re, f(k).im)).unzip()
    };
    let (mr, mi) = split(&|k| (basis.lam[k] * dt).exp());
    let (b0r, b0i) = split(&|k| b0[k]);
    let (b1r, b1i) = split(&|k| b1[k]);
    let cv = basis.cv(c);
    let ny = c.nrows();
    let nz = 2 * m + 1;
    let g = DMatrix::from_fn(ny, nz, |o, q| {
        if q < m {
            basis.weight(reps[q]) * cv[(o, reps[q])].re
        } else if q < 2 * m {
            -basis.weight(reps[q - m]) * cv[(o, reps[q - m])].im
        } else {
            d[o]
        }
    });
    let g_t = g.transpose();
    let g_t = MatRef::from_column_major_slice(g_t.as_slice(), nz, ny);
    let samples = u.len();
    let bl = super::dense::BLOCK;
    let mut series: Vec<Vec<f64>> = (0..ny).map(|_| Vec::with_capacity(samples)).collect();
    let mut buf = vec![0.0; nz * bl];
    let mut scratch = Vec::new();
    let mut bad = vec![None; ny];
    let (mut re, mut im) = (vec![0.0; m], vec![0.0; m]);
    let coef = FohCoef {
        mr: &mr,
        mi: &mi,
        b0r: &b0r,
        b0i: &b0i,
        b1r: &b1r,
        b1i: &b1i,
    };
    let mut k = 0;
    while k < samples {
        let len = bl.min(samples - k);
        let last = k + len == samples;
        foh_block(
            &coef,
            &u[k..(k + len + 1).min(samples)],
            last,
            &mut re,
            &mut im,
            &mut buf[..nz * len],
        );
        super::dense::emit_block(g_t, &buf, nz, len, &mut scratch, &mut series, &mut bad);
        k += len;
    }
    (series, bad)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bound against its definition: a block of a finite table and finite coefficients
    /// far from overflow is covered; an inf or NaN anywhere, or a bound past
    /// [`SAFE_BOUND`], sends the block to the explicit pass.
    #[test]
    fn finite_bound_covers_only_what_it_proves() {
        let g = [1.0, -2.0, 0.5, 1e-300];
        assert!(finite_bound(1.0, &g));
        assert!(finite_bound(1e290, &g));
        // t_max·‖g‖₁ = 3.5e300 > 1e300.
        assert!(!finite_bound(1e300, &g));
        assert!(!finite_bound(f64::INFINITY, &g));
        assert!(!finite_bound(f64::INFINITY, &[0.0, 0.0]));
        assert!(!finite_bound(1.0, &[1.0, f64::NAN]));
        assert!(!finite_bound(1.0, &[f64::INFINITY, 1.0]));
        assert!(!finite_bound(1.0, &[f64::MAX, f64::MAX]));
    }

    /// The parallel evaluation against the closed form `y_r(t) = Re Σ_q H_rq e^{s_q t}`
    /// summed directly, over a run longer than one item (65 536 samples) and ending in a
    /// partial block, with a row that uses only the first exponent (its other coefficients
    /// exactly zero, as the input row's are) and a zero row; to 1e-12 of the row's scale (the
    /// table's exponentials are formed exactly per block, so rounding does not grow with t).
    /// The result is bitwise the same in a one-thread pool.
    #[test]
    fn parallel_rows_equal_the_closed_form_and_do_not_depend_on_threads() {
        let s = vec![
            C64::new(0.0, 2.0 * std::f64::consts::PI * 20.0),
            C64::new(-3.0, 180.0),
            C64::new(-0.5, 41.0),
            C64::new(-7.0, 0.0),
        ];
        let h = DMatrix::from_row_slice(
            4,
            4,
            &[
                C64::new(0.3, -1.0),
                C64::new(-0.2, 0.4),
                C64::new(1.5, 0.1),
                C64::new(0.7, 0.0),
                C64::new(0.0, -1.0),
                C64::new(0.0, 0.0),
                C64::new(0.0, 0.0),
                C64::new(0.0, 0.0),
                C64::new(0.0, 0.0),
                C64::new(0.0, 0.0),
                C64::new(0.0, 0.0),
                C64::new(0.0, 0.0),
                C64::new(2.0, 3.0),
                C64::new(0.0, 0.0),
                C64::new(-1.0, 0.5),
                C64::new(0.0, 0.0),
            ],
        );
        let e = Exponentials {
            s: s.clone(),
            h: h.clone(),
            blocks: vec![],
        };
        let dt = 1e-4;
        let samples = 2 * CHUNK * 1024 + 3 * 1024 + 517;
        let (rows, bad) = evaluate(&e, dt, samples);
        assert!(bad.iter().all(|b| b.is_none()));
        for (r, row) in rows.iter().enumerate() {
            assert_eq!(row.len(), samples);
            let scale: f64 = (0..4).map(|q| h[(r, q)].norm()).sum::<f64>().max(1e-300);
            for i in (0..samples).step_by(331).chain(samples - 3..samples) {
                let t = i as f64 * dt;
                let want: f64 = (0..4).map(|q| (h[(r, q)] * (s[q] * t).exp()).re).sum();
                assert!(
                    (row[i] - want).abs() <= 1e-12 * scale,
                    "row {r} sample {i}: {} against {want}",
                    row[i]
                );
            }
        }
        assert!(rows[2].iter().all(|&v| v == 0.0));
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let (one, bad1) = pool.install(|| evaluate(&e, dt, samples));
        assert_eq!(bad1, bad);
        for (a, b) in one.iter().zip(&rows) {
            assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }

    /// A case the bound does not cover still gets the explicit pass: exponents that grow
    /// (`s = +700` rad/s over 1.5 s overflows `e^{st}`) give a first non-finite sample, and
    /// the samples before it equal `Re(H e^{st})` computed directly (to 1e-12 relative).
    #[test]
    fn unbounded_blocks_are_still_checked() {
        let e = Exponentials {
            s: vec![C64::new(700.0, 0.0), C64::new(0.0, 30.0)],
            h: DMatrix::from_row_slice(1, 2, &[C64::new(1.0, 0.0), C64::new(0.0, -1.0)]),
            blocks: vec![],
        };
        let dt = 1e-3;
        let samples = 1500;
        let (rows, bad) = evaluate(&e, dt, samples);
        let k = bad[0].expect("e^{700 t} overflows before t = 1.5 s");
        // e^{700 t} passes f64::MAX ≈ e^{709.78} at t ≈ 1.014 s.
        assert!((1010..=1020).contains(&k), "first non-finite sample {k}");
        assert!(!rows[0][k].is_finite());
        for i in (0..k.min(1000)).step_by(97) {
            let t = i as f64 * dt;
            let want = (700.0 * t).exp() + (30.0 * t).sin();
            assert!(
                (rows[0][i] - want).abs() <= 1e-12 * want.abs().max(1.0),
                "sample {i}: {} against {want}",
                rows[0][i]
            );
        }
    }
}
