//! The component-mode path: a structure with many coordinates that each carry only their own
//! single-coordinate mass, spring and damper (a fuselage's modal coordinates `q_j`, an
//! isolator's internal mass) and are coupled to the rest only through a few multi-coordinate
//! springs and dampers, solved exactly by eliminating those coordinates per frequency.
//!
//! **Equations.** The dynamic stiffness is a sum over the model's elements,
//! `Z(ω) = K − ω²M + iωC = Σ_e w_e(ω) a_e a_eᵀ` with `w_e = k`, `iωc` or `−ω²m`. Let
//!
//! * `Q` = the coordinates with a positive single-coordinate inertia that are touched by no
//!   multi-coordinate inertia and no matrix block (constraints: the path is taken only when
//!   the model has no rigid link, so `reduce()` leaves the coordinates as they are);
//!   `D_Q(ω) = diag(d_j)`, `d_j = k_j − ω²m_j + iωc_j` from their single-coordinate elements;
//! * the multi-coordinate elements that touch `Q`, grouped by identical unit combination
//!   `â_g` (`a = |a| â`, the first coefficient positive; `w_g = Σ (k − ω²m + iωc)|a|²` over
//!   the group), the columns of `A = [â_g]` (n × r), `W = diag(w_g)`;
//! * `R` = every other coordinate, `Z'_RR` = the `R` block of all remaining elements.
//!
//! With `y = Aᵀx` (the groups' deflections) `Z x = b` is exactly
//!
//! ```text
//! Q rows:   D_Q x_Q + A_Q W y = b_Q        → x_Q = D_Q⁻¹ (b_Q − A_Q W y)
//! R rows:   Z'_RR x_R + A_R W y = b_R
//! y rows:   (I + G W) y − A_Rᵀ x_R = A_Qᵀ D_Q⁻¹ b_Q,      G(ω) = A_Qᵀ D_Q⁻¹ A_Q   (r × r)
//! ```
//!
//! a dense system of `|R| + r` unknowns per frequency (42 for the 200- and 1000-coordinate
//! benchmark gearboxes: 12 rigid-body coordinates, 30 isolator combinations), solved by a
//! row- and column-equilibrated LU with partial pivoting (hand-written on split real and
//! imaginary arrays, so its updates vectorise; compiled for AVX2 as well and chosen at run
//! time, bit-identical: no FMA contraction). Uncoupled coordinates (no group) cost one
//! division each; a model with no R and no group solves nothing densely. The entries of `G` and of
//! `A_Qᵀ D_Q⁻¹ b` are "terms" `t(ω) = Σ_j (1/d_j(ω)) p_tj` with fixed weights
//! `p_tj = â_jg â_jh` (or `â_jg b_j`): terms with many nonzero weights are evaluated for a
//! block of frequencies as one real matrix product `[Re, Im of 1/d] (N × |Q|) · P (|Q| × T)`
//! (nalgebra's GEMM), the rest as short sums. Outputs are the rows `d + iωv − ω²a` applied
//! to `x = [x_Q; x_R]` by their nonzero entries only (no n × n product).
//!
//! **Trust** (per point; a refused point is computed by the pivoted direct path, which also
//! decides singularity as the reference does):
//! * `|d_j| ≥ 1e-8 (|k_j| + ω²m_j + ω|c_j|)`: the elimination of `x_j` would otherwise divide
//!   by a cancellation (an undamped coordinate's resonance hit within 1e-8);
//! * LU pivots above `1e-14` of the largest and the largest entry of `U` at most `1e6` (the
//!   equilibrated matrix has entries ≤ 1): partial pivoting's growth is bounded, so the
//!   backward error is about `1e6 · s ε` of the system's size;
//! * the result finite.
//!
//! At set-up the plan is checked against the direct solve at three frequencies (just above
//! the lowest `Q` resonance, the geometric middle, just below the highest) to 3e-10 of each
//! channel's size there (see `plan.rs`), as the modal path is.

use nalgebra::DMatrix;
use rayon::prelude::*;

use super::direct::DirectPlan;
use super::C64;
use crate::system::{Element, ElementKind, LinearModel};

/// Frequencies per block of the `G` matrix product (and per parallel task).
const BLOCK: usize = 64;
/// A term with at least this many nonzero weights goes into the block matrix product.
const DENSE_TERM: usize = 8;
/// `|d_j|` below this fraction of `|k_j| + ω²m_j + ω|c_j|` refuses the point.
const MIN_D: f64 = 1e-8;
/// Pivots at or below this fraction of the largest refuse the point.
const MIN_PIVOT: f64 = 1e-14;
/// Largest admissible entry of U (the equilibrated matrix has entries ≤ 1).
const MAX_GROWTH: f64 = 1e6;

/// A multi-coordinate combination group touching Q.
#[derive(Debug, Clone)]
struct Group {
    k: f64,
    m: f64,
    c: f64,
    /// (index in Q, coefficient of â)
    on_q: Vec<(usize, f64)>,
    /// (index in R, coefficient of â)
    on_r: Vec<(usize, f64)>,
}

/// One nonzero entry of an output row: (coordinate, displacement, velocity, acceleration
/// coefficients).
type RowEntry = (usize, f64, f64, f64);

/// What a term's value is.
#[derive(Debug, Clone, Copy)]
enum TermOf {
    /// `G_gh` (g ≤ h).
    Pair(usize, usize),
    /// `(A_Qᵀ D⁻¹ b)_g` for input slot `s`.
    Rhs(usize, usize),
}

#[derive(Debug, Clone)]
struct Term {
    of: TermOf,
    /// Column in the dense weight matrix, or `None`: evaluated from `sparse`.
    dense: Option<usize>,
    sparse: Vec<(usize, f64)>,
}

/// The component-mode plan (see the module docs).
#[derive(Debug, Clone)]
pub(crate) struct ComponentPlan {
    /// Q coordinates (model indices) and their single-coordinate k, m, c.
    q: Vec<usize>,
    qk: Vec<f64>,
    qm: Vec<f64>,
    qc: Vec<f64>,
    /// R coordinates (model indices).
    rc: Vec<usize>,
    /// Z'_RR's K, M, C (|R| × |R|, column-major).
    zk: Vec<f64>,
    zm: Vec<f64>,
    zc: Vec<f64>,
    groups: Vec<Group>,
    terms: Vec<Term>,
    /// Dense term weights, |Q| × (number of dense terms).
    p: DMatrix<f64>,
    /// Per input slot: b on Q, b on R.
    bq: Vec<Vec<f64>>,
    br: Vec<Vec<f64>>,
    /// Per channel: input slot, nonzero entries of its row.
    channels: Vec<(usize, Vec<RowEntry>)>,
    n: usize,
    parallel: bool,
}

/// The combination with repeated coordinates summed, zeros dropped, sorted by coordinate.
fn merged(on: &[(usize, f64)]) -> Vec<(usize, f64)> {
    let mut out: Vec<(usize, f64)> = Vec::with_capacity(on.len());
    for &(i, a) in on {
        match out.iter_mut().find(|t| t.0 == i) {
            Some(t) => t.1 += a,
            None => out.push((i, a)),
        }
    }
    out.retain(|t| t.1 != 0.0);
    out.sort_by_key(|t| t.0);
    out
}

fn value(e: &Element) -> f64 {
    match e.kind {
        ElementKind::Inertia(v) | ElementKind::Spring(v) | ElementKind::Damper(v) => v,
        _ => 0.0,
    }
}

/// Adds `v a aᵀ` to the K, M or C slot of the element kind, on the coordinates of `local`.
fn add_kmc(kind: ElementKind, v: f64, k: &mut f64, m: &mut f64, c: &mut f64) {
    match kind {
        ElementKind::Inertia(_) => *m += v,
        ElementKind::Spring(_) => *k += v,
        ElementKind::Damper(_) => *c += v,
        _ => {}
    }
}

impl ComponentPlan {
    /// The plan, or why the model does not have the structure (`Err(reason)`).
    pub fn new(
        model: &LinearModel,
        direct: &DirectPlan,
        parallel: bool,
    ) -> std::result::Result<Self, String> {
        let n = model.coordinates().len();
        if let Some(e) = model
            .elements()
            .iter()
            .find(|e| matches!(e.kind, ElementKind::Rigid))
        {
            return Err(format!(
                "rigid link `{}`: the reduced coordinates are not the model's",
                e.name
            ));
        }
        if n != direct.n {
            return Err("the constraints change the coordinates".into());
        }
        let combos: Vec<Vec<(usize, f64)>> =
            model.elements().iter().map(|e| merged(&e.on)).collect();
        let mut mass = vec![false; n];
        let mut barred = vec![false; n];
        for (e, a) in model.elements().iter().zip(&combos) {
            match e.kind {
                ElementKind::Inertia(v) if a.len() == 1 && v > 0.0 => mass[a[0].0] = true,
                ElementKind::Inertia(v) if a.len() > 1 && v > 0.0 => {
                    for &(i, _) in a {
                        barred[i] = true;
                    }
                }
                ElementKind::Matrix(_) => {
                    for &(i, _) in &e.on {
                        barred[i] = true;
                    }
                }
                _ => {}
            }
        }
        // slot[i]: Ok(index in Q) or Err(index in R)
        let (mut q, mut rc) = (Vec::new(), Vec::new());
        let mut slot: Vec<std::result::Result<usize, usize>> = Vec::with_capacity(n);
        for i in 0..n {
            if mass[i] && !barred[i] {
                slot.push(Ok(q.len()));
                q.push(i);
            } else {
                slot.push(Err(rc.len()));
                rc.push(i);
            }
        }
        if q.is_empty() {
            return Err(
                "no coordinate has only its own mass and is coupled only by springs and dampers"
                    .into(),
            );
        }
        let (nq, nr) = (q.len(), rc.len());
        let (mut qk, mut qm, mut qc) = (vec![0.0; nq], vec![0.0; nq], vec![0.0; nq]);
        let (mut zk, mut zm, mut zc) = (vec![0.0; nr * nr], vec![0.0; nr * nr], vec![0.0; nr * nr]);
        let mut groups: Vec<Group> = Vec::new();
        let mut keys: std::collections::HashMap<Vec<(usize, u64)>, usize> =
            std::collections::HashMap::new();
        for (e, a) in model.elements().iter().zip(&combos) {
            if let (ElementKind::Matrix(t), Some(b)) = (e.kind, &e.block) {
                let dst = match t {
                    crate::system::MatrixTarget::Mass => &mut zm,
                    crate::system::MatrixTarget::Damping => &mut zc,
                    crate::system::MatrixTarget::Stiffness => &mut zk,
                };
                let vals = b.values();
                for (bj, &(j, _)) in e.on.iter().enumerate() {
                    for (bi, &(i, _)) in e.on.iter().enumerate() {
                        let (Err(ri), Err(rj)) = (slot[i], slot[j]) else {
                            unreachable!("matrix blocks touch only R")
                        };
                        dst[ri + rj * nr] += vals[(bi, bj)];
                    }
                }
                continue;
            }
            let v = value(e);
            if v == 0.0 || a.is_empty() {
                continue;
            }
            let touches_q = a.iter().any(|&(i, _)| slot[i].is_ok());
            if a.len() == 1 {
                if let Ok(j) = slot[a[0].0] {
                    let w = v * a[0].1 * a[0].1;
                    add_kmc(e.kind, w, &mut qk[j], &mut qm[j], &mut qc[j]);
                    continue;
                }
            }
            if !touches_q {
                for &(j, aj) in a {
                    for &(i, ai) in a {
                        let (Err(ri), Err(rj)) = (slot[i], slot[j]) else {
                            unreachable!("checked: no Q coordinate")
                        };
                        let (mut k, mut m, mut c) = (0.0, 0.0, 0.0);
                        add_kmc(e.kind, (ai * aj) * v, &mut k, &mut m, &mut c);
                        zk[ri + rj * nr] += k;
                        zm[ri + rj * nr] += m;
                        zc[ri + rj * nr] += c;
                    }
                }
                continue;
            }
            // A multi-coordinate spring or damper on Q (inertias are barred): its group.
            let norm2: f64 = a.iter().map(|t| t.1 * t.1).sum();
            let s = a[0].1.signum() / norm2.sqrt();
            let unit: Vec<(usize, f64)> = a.iter().map(|&(i, c)| (i, c * s)).collect();
            let key: Vec<(usize, u64)> = unit.iter().map(|&(i, c)| (i, c.to_bits())).collect();
            let g = *keys.entry(key).or_insert_with(|| {
                groups.push(Group {
                    k: 0.0,
                    m: 0.0,
                    c: 0.0,
                    on_q: unit
                        .iter()
                        .filter_map(|&(i, c)| slot[i].ok().map(|j| (j, c)))
                        .collect(),
                    on_r: unit
                        .iter()
                        .filter_map(|&(i, c)| slot[i].err().map(|j| (j, c)))
                        .collect(),
                });
                groups.len() - 1
            });
            let gr = &mut groups[g];
            add_kmc(e.kind, v * norm2, &mut gr.k, &mut gr.m, &mut gr.c);
        }
        // Inputs and channels on the model's coordinates (no constraints: reduced = model).
        let bq = direct
            .inputs
            .iter()
            .map(|b| q.iter().map(|&i| b[i]).collect())
            .collect::<Vec<Vec<f64>>>();
        let br = direct
            .inputs
            .iter()
            .map(|b| rc.iter().map(|&i| b[i]).collect())
            .collect();
        let channels = direct
            .channels
            .iter()
            .map(|(s, row)| {
                let nz = (0..n)
                    .filter(|&i| row.d[i] != 0.0 || row.v[i] != 0.0 || row.a[i] != 0.0)
                    .map(|i| (i, row.d[i], row.v[i], row.a[i]))
                    .collect();
                (*s, nz)
            })
            .collect();
        // Terms: G_gh (g ≤ h) and A_Qᵀ D⁻¹ b per input; weights over Q.
        let mut terms = Vec::new();
        let mut dense_cols: Vec<Vec<(usize, f64)>> = Vec::new();
        let mut push = |of: TermOf, w: Vec<(usize, f64)>, terms: &mut Vec<Term>| {
            if w.is_empty() {
                return;
            }
            let dense = (w.len() >= DENSE_TERM).then(|| {
                dense_cols.push(w.clone());
                dense_cols.len() - 1
            });
            terms.push(Term {
                of,
                dense,
                sparse: if dense.is_some() { Vec::new() } else { w },
            });
        };
        let mut wq = vec![0.0; nq];
        for g in 0..groups.len() {
            for &(j, c) in &groups[g].on_q {
                wq[j] = c;
            }
            for h in g..groups.len() {
                let w: Vec<(usize, f64)> = groups[h]
                    .on_q
                    .iter()
                    .filter(|&&(j, _)| wq[j] != 0.0)
                    .map(|&(j, c)| (j, wq[j] * c))
                    .collect();
                push(TermOf::Pair(g, h), w, &mut terms);
            }
            for (s, b) in bq.iter().enumerate() {
                let w: Vec<(usize, f64)> = groups[g]
                    .on_q
                    .iter()
                    .filter(|&&(j, _)| b[j] != 0.0)
                    .map(|&(j, c)| (j, b[j] * c))
                    .collect();
                push(TermOf::Rhs(s, g), w, &mut terms);
            }
            for &(j, _) in &groups[g].on_q {
                wq[j] = 0.0;
            }
        }
        let mut p = DMatrix::zeros(nq, dense_cols.len());
        for (t, col) in dense_cols.iter().enumerate() {
            for &(j, w) in col {
                p[(j, t)] = w;
            }
        }
        Ok(ComponentPlan {
            q,
            qk,
            qm,
            qc,
            rc,
            zk,
            zm,
            zc,
            groups,
            terms,
            p,
            bq,
            br,
            channels,
            n,
            parallel,
        })
    }

    /// Size of the dense system per frequency, `|R| + r`.
    pub fn size(&self) -> usize {
        self.rc.len() + self.groups.len()
    }

    /// Whether the path pays against the direct one: the dense system is at most half the
    /// model's size (its LU at most 1/8 of the direct path's).
    pub fn pays(&self) -> bool {
        2 * self.size() <= self.n
    }

    /// A description for the reason string.
    pub fn describe(&self) -> String {
        format!(
            "{} coordinates eliminated exactly, {} + {} combinations solved per frequency",
            self.q.len(),
            self.rc.len(),
            self.groups.len()
        )
    }

    /// Frequencies (rad/s) for the set-up check: just above the lowest natural frequency of
    /// the eliminated coordinates, their geometric middle and just below the highest.
    pub fn check_omegas(&self) -> Vec<f64> {
        let mut lo = f64::INFINITY;
        let mut hi = 0.0_f64;
        for j in 0..self.q.len() {
            let w = (self.qk[j] / self.qm[j]).sqrt();
            if w > 0.0 && w.is_finite() {
                lo = lo.min(w);
                hi = hi.max(w);
            }
        }
        if hi <= 0.0 {
            return vec![1.0, 10.0, 100.0];
        }
        let mut v = vec![lo * 1.001, (lo * hi).sqrt(), hi * 0.999];
        v.dedup();
        v
    }

    /// One frequency (rad/s), every channel: `false` if the point is refused.
    pub fn eval_point(&self, omega: f64, h: &mut [C64]) -> bool {
        let mut hb = vec![C64::new(0.0, 0.0); h.len()];
        let ok = self.eval_block(&[omega], &mut hb);
        h.copy_from_slice(&hb);
        ok[0]
    }

    /// A chunk of frequencies (rad/s): `out[ch][p]`, and the indices of refused points.
    pub fn eval_chunk(&self, omega: &[f64], out: &mut [&mut [C64]], refused: &mut Vec<usize>) {
        let nch = self.channels.len();
        let blocks: Vec<(Vec<C64>, Vec<bool>)> = if self.parallel && omega.len() > BLOCK {
            omega
                .par_chunks(BLOCK)
                .map(|w| {
                    let mut hb = vec![C64::new(0.0, 0.0); nch * w.len()];
                    let ok = self.eval_block(w, &mut hb);
                    (hb, ok)
                })
                .collect()
        } else {
            omega
                .chunks(BLOCK)
                .map(|w| {
                    let mut hb = vec![C64::new(0.0, 0.0); nch * w.len()];
                    let ok = self.eval_block(w, &mut hb);
                    (hb, ok)
                })
                .collect()
        };
        for (b, (hb, ok)) in blocks.iter().enumerate() {
            let np = ok.len();
            for (l, &good) in ok.iter().enumerate() {
                let p = b * BLOCK + l;
                if !good {
                    refused.push(p);
                    continue;
                }
                for ch in 0..nch {
                    out[ch][p] = hb[ch * np + l];
                }
            }
        }
    }

    /// A block of at most [`BLOCK`] frequencies: `h[ch * np + p]`; per point whether it was
    /// accepted.
    ///
    /// On x86-64 with AVX2 the same code is compiled for AVX2 and chosen at run time (no FMA
    /// contraction either way: the results are the same bit for bit).
    fn eval_block(&self, omega: &[f64], h: &mut [C64]) -> Vec<bool> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { self.eval_block_avx2(omega, h) };
        }
        self.eval_block_impl(omega, h)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn eval_block_avx2(&self, omega: &[f64], h: &mut [C64]) -> Vec<bool> {
        self.eval_block_impl(omega, h)
    }

    #[inline(always)]
    fn eval_block_impl(&self, omega: &[f64], h: &mut [C64]) -> Vec<bool> {
        let np = omega.len();
        let nq = self.q.len();
        let mut ok = vec![true; np];
        // 1/d_j per point, guarded.
        let mut ere = DMatrix::<f64>::zeros(np, nq);
        let mut eim = DMatrix::<f64>::zeros(np, nq);
        for (p, &w) in omega.iter().enumerate() {
            let w2 = w * w;
            for j in 0..nq {
                let d = C64::new(self.qk[j] - w2 * self.qm[j], w * self.qc[j]);
                let scale = self.qk[j].abs() + w2 * self.qm[j] + (w * self.qc[j]).abs();
                let d2 = d.norm_sqr();
                if !(d2 >= (MIN_D * scale) * (MIN_D * scale) && d2 > 0.0 && d2.is_finite()) {
                    ok[p] = false;
                    break;
                }
                ere[(p, j)] = d.re / d2;
                eim[(p, j)] = -d.im / d2;
            }
        }
        let (tre, tim) = if self.p.ncols() > 0 {
            (&ere * &self.p, &eim * &self.p)
        } else {
            (DMatrix::zeros(np, 0), DMatrix::zeros(np, 0))
        };
        let nr = self.rc.len();
        let ng = self.groups.len();
        let s = nr + ng;
        let mut lu = Lu::new(s);
        let mut wg = vec![C64::new(0.0, 0.0); ng];
        let mut gm = vec![C64::new(0.0, 0.0); ng * ng];
        let mut rhs = vec![vec![C64::new(0.0, 0.0); ng]; self.bq.len()];
        let mut x = vec![C64::new(0.0, 0.0); s];
        let mut xfull = vec![C64::new(0.0, 0.0); self.n];
        let mut u = vec![C64::new(0.0, 0.0); ng];
        let mut acc = vec![C64::new(0.0, 0.0); nq];
        let zero = C64::new(0.0, 0.0);
        for (p, &w) in omega.iter().enumerate() {
            if !ok[p] {
                continue;
            }
            let w2 = w * w;
            // Terms.
            gm.iter_mut().for_each(|v| *v = zero);
            rhs.iter_mut()
                .for_each(|r| r.iter_mut().for_each(|v| *v = zero));
            for t in &self.terms {
                let v = match t.dense {
                    Some(c) => C64::new(tre[(p, c)], tim[(p, c)]),
                    None => t.sparse.iter().fold(zero, |acc, &(j, wt)| {
                        acc + C64::new(ere[(p, j)] * wt, eim[(p, j)] * wt)
                    }),
                };
                match t.of {
                    TermOf::Pair(g, hh) => {
                        gm[g + hh * ng] = v;
                        gm[hh + g * ng] = v;
                    }
                    TermOf::Rhs(sl, g) => rhs[sl][g] = v,
                }
            }
            for (v, g) in wg.iter_mut().zip(&self.groups) {
                *v = C64::new(g.k - w2 * g.m, w * g.c);
            }
            // The system S = [[Z'_RR, A_R W], [−A_Rᵀ, I + G W]].
            for j in 0..nr {
                for i in 0..nr {
                    lu.set(
                        i,
                        j,
                        C64::new(
                            self.zk[i + j * nr] - w2 * self.zm[i + j * nr],
                            w * self.zc[i + j * nr],
                        ),
                    );
                }
            }
            for (g, grp) in self.groups.iter().enumerate() {
                for i in 0..nr {
                    lu.set(i, nr + g, zero);
                    lu.set(nr + g, i, zero);
                }
                for &(i, c) in &grp.on_r {
                    lu.set(i, nr + g, wg[g] * c);
                    lu.set(nr + g, i, C64::new(-c, 0.0));
                }
            }
            for hh in 0..ng {
                for g in 0..ng {
                    let one = if g == hh { 1.0 } else { 0.0 };
                    lu.set(nr + g, nr + hh, gm[g + hh * ng] * wg[hh] + one);
                }
            }
            if !lu.factor() {
                ok[p] = false;
                continue;
            }
            for sl in 0..self.bq.len() {
                for i in 0..nr {
                    x[i] = C64::new(self.br[sl][i], 0.0);
                }
                x[nr..nr + ng].copy_from_slice(&rhs[sl]);
                lu.solve(&mut x);
                // x_Q = D⁻¹ (b_Q − A_Q W y)
                for g in 0..ng {
                    u[g] = wg[g] * x[nr + g];
                }
                acc.iter_mut().for_each(|v| *v = zero);
                for (g, grp) in self.groups.iter().enumerate() {
                    for &(j, c) in &grp.on_q {
                        acc[j] += u[g] * c;
                    }
                }
                for j in 0..nq {
                    let e = C64::new(ere[(p, j)], eim[(p, j)]);
                    xfull[self.q[j]] = e * (C64::new(self.bq[sl][j], 0.0) - acc[j]);
                }
                for i in 0..nr {
                    xfull[self.rc[i]] = x[i];
                }
                if xfull
                    .iter()
                    .any(|v| !(v.re.is_finite() && v.im.is_finite()))
                {
                    ok[p] = false;
                    break;
                }
                for (ch, (cs, row)) in self.channels.iter().enumerate() {
                    if *cs != sl {
                        continue;
                    }
                    let mut hv = zero;
                    for &(k, d, v, aa) in row {
                        hv += C64::new(d - w2 * aa, w * v) * xfull[k];
                    }
                    h[ch * np + p] = hv;
                }
            }
        }
        ok
    }
}

/// The dense system's workspace in split real/imaginary, column-major arrays (`s × s`), so
/// the elimination's inner loops are contiguous `f64` operations the compiler vectorises.
#[derive(Debug, Clone)]
struct Lu {
    s: usize,
    re: Vec<f64>,
    im: Vec<f64>,
    perm: Vec<usize>,
    rsc: Vec<f64>,
    csc: Vec<f64>,
}

impl Lu {
    fn new(s: usize) -> Self {
        Lu {
            s,
            re: vec![0.0; s * s],
            im: vec![0.0; s * s],
            perm: vec![0; s],
            rsc: vec![0.0; s],
            csc: vec![0.0; s],
        }
    }

    #[inline(always)]
    fn set(&mut self, i: usize, j: usize, v: C64) {
        self.re[i + j * self.s] = v.re;
        self.im[i + j * self.s] = v.im;
    }

    /// Row- and column-equilibrated LU with partial pivoting, in place:
    /// `diag(rsc) A diag(csc) = P L U`. `false` when a pivot is at most [`MIN_PIVOT`] of the
    /// largest, an entry of U exceeds [`MAX_GROWTH`], or a value is not finite.
    #[inline(always)]
    fn factor(&mut self) -> bool {
        let s = self.s;
        let (re, im) = (&mut self.re, &mut self.im);
        let abs2 = |re: &[f64], im: &[f64], k: usize| re[k] * re[k] + im[k] * im[k];
        for i in 0..s {
            let m = (0..s)
                .map(|j| abs2(re, im, i + j * s))
                .fold(0.0, f64::max)
                .sqrt();
            if !(m > 0.0 && m.is_finite()) {
                return false;
            }
            self.rsc[i] = 1.0 / m;
        }
        for j in 0..s {
            let m = (0..s)
                .map(|i| abs2(re, im, i + j * s) * (self.rsc[i] * self.rsc[i]))
                .fold(0.0, f64::max)
                .sqrt();
            if !(m > 0.0 && m.is_finite()) {
                return false;
            }
            self.csc[j] = 1.0 / m;
            for i in 0..s {
                let f = self.rsc[i] * self.csc[j];
                re[i + j * s] *= f;
                im[i + j * s] *= f;
            }
        }
        let mut pmax = 0.0_f64;
        let mut pmin = f64::INFINITY;
        let mut umax = 0.0_f64;
        for k in 0..s {
            let mut p = k;
            let mut best = abs2(re, im, k + k * s);
            for i in k + 1..s {
                let v = abs2(re, im, i + k * s);
                if v > best {
                    best = v;
                    p = i;
                }
            }
            self.perm[k] = p;
            if p != k {
                for j in 0..s {
                    re.swap(k + j * s, p + j * s);
                    im.swap(k + j * s, p + j * s);
                }
            }
            let piv = C64::new(re[k + k * s], im[k + k * s]);
            let pa = piv.norm();
            if !(pa > 0.0 && pa.is_finite()) {
                return false;
            }
            pmax = pmax.max(pa);
            pmin = pmin.min(pa);
            let inv = piv.inv();
            for i in k + 1..s {
                let (a, b) = (re[i + k * s], im[i + k * s]);
                re[i + k * s] = a * inv.re - b * inv.im;
                im[i + k * s] = a * inv.im + b * inv.re;
            }
            for j in k + 1..s {
                let (fr, fi) = (re[k + j * s], im[k + j * s]);
                umax = umax.max(fr * fr + fi * fi);
                if fr == 0.0 && fi == 0.0 {
                    continue;
                }
                let (rlo, rhi) = re.split_at_mut(j * s);
                let (ilo, ihi) = im.split_at_mut(j * s);
                let lr = &rlo[k * s + k + 1..k * s + s];
                let li = &ilo[k * s + k + 1..k * s + s];
                let ur = &mut rhi[k + 1..s];
                let ui = &mut ihi[k + 1..s];
                for (((ur, ui), &lr), &li) in ur.iter_mut().zip(ui.iter_mut()).zip(lr).zip(li) {
                    *ur -= lr * fr - li * fi;
                    *ui -= lr * fi + li * fr;
                }
            }
        }
        umax = umax.sqrt().max(pmax);
        pmin > MIN_PIVOT * pmax && umax <= MAX_GROWTH && umax.is_finite()
    }

    /// Solves with the factor: `x ← A⁻¹ x`.
    #[inline(always)]
    fn solve(&self, x: &mut [C64]) {
        let s = self.s;
        let (re, im) = (&self.re, &self.im);
        for i in 0..s {
            x[i] *= self.rsc[i];
        }
        for k in 0..s {
            x.swap(k, self.perm[k]);
        }
        for k in 0..s {
            let xk = x[k];
            for i in k + 1..s {
                x[i] -= C64::new(re[i + k * s], im[i + k * s]) * xk;
            }
        }
        for k in (0..s).rev() {
            x[k] /= C64::new(re[k + k * s], im[k + k * s]);
            let xk = x[k];
            for i in 0..k {
                x[i] -= C64::new(re[i + k * s], im[i + k * s]) * xk;
            }
        }
        for i in 0..s {
            x[i] *= self.csc[i];
        }
    }
}
