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
//! a dense system of `|R| + r` unknowns per frequency.
//!
//! **Second elimination** (`Cluster`): a few `Q` coordinates touched by at most three groups,
//! by no input and by no group dense in such coordinates (an isolator's two internal masses,
//! joined by its middle spring) form a cluster `C`, eliminated before the dense system. With
//! the cluster's groups `a` (weights `w_a`, coefficients `α` on `C`, external parts `e_a` =
//! the combination without `C`, deflections `z_a = e_aᵀ x`) its energy
//! `Σ_a w_a (α_aᵀ x_C + z_a)² + x_Cᵀ D_C x_C` is stationary at
//! `x_C = −K_C⁻¹ α W_C z`, `K_C = D_C + α W_C αᵀ`, and becomes `zᵀ T z`,
//! `T = W_C − W_C αᵀ K_C⁻¹ α W_C` (exact; `K_C` by a pivoted LU of at most 4 × 4, guarded as
//! `d_j`). An external part touching the rest of `Q` is a group of `y`; one on `R` only is a
//! column of `B` (`u = Bᵀ x_R`); an empty one drops. So `W` is no longer diagonal, and with
//! `X = T_yu`, `T_uu` the system above becomes
//!
//! ```text
//! [ Z'_RR + A_R X Bᵀ + B T_uu Bᵀ    A_R W + B Xᵀ ] [x_R]   [ b_R           ]
//! [ G X Bᵀ − A_Rᵀ                   I + G W      ] [ y ] = [ A_Qᵀ D_Q⁻¹ b_Q ]
//! ```
//!
//! and `x_Q = D_Q⁻¹ (b_Q − A_Q (W y + X u))`. The n = 200 benchmark gearbox: 188 coordinates
//! eliminated (176 modal, then the 12 isolator masses in 6 clusters), 12 rigid-body
//! coordinates + 18 groups per frequency (30 unknowns; 42 without the clusters). It is solved
//! for 8 frequencies at once (`Lanes`: every entry an `[f64; 8]` of real and of imaginary
//! parts, so each step of the elimination is one vector operation across the frequencies;
//! the system is assembled and the solution mapped back to the outputs the same way),
//! row- and column-equilibrated, by an LU **without pivoting** under a growth guard; a
//! frequency the guard refuses is solved again alone by the row- and column-equilibrated LU
//! with partial pivoting (`Lu`). Both are compiled for AVX-512F and AVX2 as well and chosen
//! at run time, bit-identical: fused multiply-adds only where written (`mul_add`), never a
//! contraction. Uncoupled coordinates (no group) cost one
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
//! * the dense LU (equilibrated: entries ≤ 1): pivots above `1e-14` of the largest, and
//!   `max|L| · max|U| ≤ 1e6` (for partial pivoting `|L| ≤ 1`, so this is its growth bound
//!   `max|U| ≤ 1e6`): the LU's backward error is at most `γ_s ‖|L||U|‖`, about
//!   `1e6 · s² ε` of the system's size at the worst the guard admits (Higham, *Accuracy and
//!   Stability of Numerical Algorithms*, 2nd ed., thm. 9.3); the unpivoted lanes failing it
//!   are solved by the pivoted LU, which must pass it too;
//! * the result finite.
//!
//! **Set-up check** (`ComponentPlan::check`, independent of the elimination): at three
//! frequencies (just above the lowest `Q` resonance, the geometric middle, just below the
//! highest) the path's full solution `x` (eliminated coordinates included) is put back into
//! the model's own `Z(ω) x = b` (the reduced model's K, M, C, assembled by the direct path's
//! plan, not by this one), O(n²) per input: its normwise backward error in the direct path's
//! equilibration `D = diag(1/√|Z_ii|)`,
//! `η = ‖D (Z x − b)‖_∞ / (‖D Z D‖_∞ ‖D⁻¹ x‖_∞ + ‖D b‖_∞)`, must be at most `1e-12`, and
//! every channel must equal its output row applied to `x` to `1e-12` of `Σ_k |y_k x_k|`.
//! Why `1e-12`: η is the smallest relative change of the equilibrated `Z` and `b` of which
//! `x` is the exact solution (Rigal and Gaches 1967), so the check accepts only a solution as
//! good as a backward-stable solve of the whole system with a backward error of `1e-12`
//! (the direct path's own is about `n ε ≈ 2e-14` at n = 200; the forward error of either is
//! the condition number times it). Measured: η ≤ 6e-15 over the 26 random models of
//! `tests/frf_component_modes.rs` and the n = 200 gearbox, so `1e-12` leaves a factor of
//! about 200 for rounding, while an error of `1e-8` of the solution's size in one coordinate
//! gives η ≫ `1e-9` (the unit test). A failed check refuses the path with its reason (the
//! direct solve is kept as the reference in the tests, not at set-up).

use nalgebra::DMatrix;
use rayon::prelude::*;

use super::direct::DirectPlan;
use super::{Uninit, C64};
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
/// Largest backward error (and relative output difference) the set-up check accepts (see
/// [`ComponentPlan::check`]).
pub(crate) const CHECK_ETA: f64 = 1e-12;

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

/// The second elimination's part of the plan.
#[derive(Debug, Clone)]
struct Second {
    /// Combinations on R only left by the clusters (`B`'s columns: (index in R, coefficient)).
    ucombos: Vec<Vec<(usize, f64)>>,
    /// The isolator-like clusters eliminated second (see [`Cluster`]).
    clusters: Vec<Cluster>,
    /// Nonzero pattern of `W` (group, group), of `X` (group, u-combination) and of `T_uu`
    /// (u, u); the diagonal of `W` comes first (`wpat[g] = (g, g)`).
    wpat: Vec<(usize, usize)>,
    xpat: Vec<(usize, usize)>,
    tpat: Vec<(usize, usize)>,
}

/// Where a cluster group's external part `e_a` (its combination without the cluster's
/// coordinates) went.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Ext {
    /// Empty (the group acts only inside the cluster).
    None,
    /// A group of y (it touches Q).
    Y(usize),
    /// A combination on R only (a column of `B`).
    U(usize),
}

/// A group touching a cluster: its k, m, c (of the unit combination), its coefficients on
/// the cluster's coordinates (`α_a`, local index) and its external part.
#[derive(Debug, Clone)]
struct ClusterGroup {
    k: f64,
    m: f64,
    c: f64,
    alpha: Vec<(usize, f64)>,
    ext: Ext,
}

/// A few coordinates with only their own mass, spring and damper, touched by few groups and
/// by no input (an isolator's internal masses), eliminated exactly per frequency before the
/// dense system: with `D_C` their own `k − ω²m + iωc`, `w_a` the groups' weights, `α` (k × g)
/// the groups' coefficients on them and `z_a = e_aᵀ x` the groups' external deflections,
/// `K_C = D_C + α W_C αᵀ`, `x_C = −K_C⁻¹ α W_C z` and the cluster's energy becomes
/// `zᵀ T z`, `T = W_C − W_C αᵀ K_C⁻¹ α W_C` (its entries go into `W`, `X` and `T_uu`).
#[derive(Debug, Clone)]
struct Cluster {
    /// Model coordinates and their single-coordinate k, m, c.
    coords: Vec<usize>,
    ck: Vec<f64>,
    cm: Vec<f64>,
    cc: Vec<f64>,
    groups: Vec<ClusterGroup>,
    /// Offsets of this cluster's `T` (g × g) and `F = K_C⁻¹ α W_C` (k × g) per point.
    toff: usize,
    foff: usize,
    /// For each (a, b) with both external parts nonempty (not (U, Y)): where `T_ab` goes.
    scatter: Vec<(usize, usize, Dest)>,
}

/// Destination of a cluster's `T_ab`: an index into the values of `wpat`, `xpat` or `tpat`.
#[derive(Debug, Clone, Copy)]
enum Dest {
    W(usize),
    X(usize),
    T(usize),
}

/// Largest cluster eliminated second, and most groups touching one of its coordinates.
const MAX_CLUSTER: usize = 4;
const MAX_TOUCH: usize = 3;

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
    /// The second elimination (boxed: the plan lives in an enum beside smaller plans).
    sec: Box<Second>,
    terms: Vec<Term>,
    /// Dense term weights, |Q| × (number of dense terms).
    p: DMatrix<f64>,
    /// Per input slot: b on Q, b on R.
    bq: Vec<Vec<f64>>,
    br: Vec<Vec<f64>>,
    /// Per channel: input slot, nonzero entries of its row.
    channels: Vec<(usize, Vec<RowEntry>)>,
    n: usize,
    /// `|R| + r` of the first elimination alone (what [`Self::pays`] asks).
    size1: usize,
    parallel: bool,
    /// Solve [`LANES`] points at a time by [`Lanes`] (false: every point by the pivoted
    /// [`Lu`]; for tests).
    lanes: bool,
}

/// The combination with repeated coordinates summed, zeros dropped, sorted by coordinate.
///
/// `pos` is scratch of one entry per coordinate, `usize::MAX` on entry and on return: each
/// entry is found in `O(1)` (the same sums, in order of appearance, as a search would give).
fn merged(on: &[(usize, f64)], pos: &mut [usize]) -> Vec<(usize, f64)> {
    let mut out: Vec<(usize, f64)> = Vec::with_capacity(on.len());
    for &(i, a) in on {
        match pos[i] {
            usize::MAX => {
                pos[i] = out.len();
                out.push((i, a));
            }
            p => out[p].1 += a,
        }
    }
    for &(i, _) in &out {
        pos[i] = usize::MAX;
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

/// What [`cluster`] returns: Q, its k, m, c, the groups, the u-combinations, the clusters
/// and the patterns of `W`, `X`, `T_uu`.
type Clustered = (
    Vec<usize>,
    Vec<f64>,
    Vec<f64>,
    Vec<f64>,
    Vec<Group>,
    Vec<Vec<(usize, f64)>>,
    Vec<Cluster>,
    Vec<(usize, usize)>,
    Vec<(usize, usize)>,
    Vec<(usize, usize)>,
);

/// The second elimination's structure: a Q coordinate touched by at most [`MAX_TOUCH`]
/// groups, by no input and by no group on more than [`MAX_CLUSTER`] such coordinates is a
/// candidate; candidates sharing a group form a cluster, kept when it has at most
/// [`MAX_CLUSTER`] coordinates. Every group touching a cluster becomes
/// the cluster's; its part outside the cluster becomes a new group (when it touches the
/// remaining Q), a u-combination (R only) or nothing. The rest of Q and the other groups
/// are re-indexed.
fn cluster(
    q: Vec<usize>,
    qk: Vec<f64>,
    qm: Vec<f64>,
    qc: Vec<f64>,
    groups: Vec<Group>,
    inputs: &[Vec<f64>],
) -> Clustered {
    let nq = q.len();
    let mut touch = vec![0usize; nq];
    for g in &groups {
        for &(j, _) in &g.on_q {
            touch[j] += 1;
        }
    }
    let mut cand: Vec<bool> = (0..nq)
        .map(|j| (1..=MAX_TOUCH).contains(&touch[j]) && inputs.iter().all(|b| b[q[j]] == 0.0))
        .collect();
    // A group on more candidates than a cluster may hold would join them all: they stay in Q.
    let dense: Vec<bool> = groups
        .iter()
        .map(|g| g.on_q.iter().filter(|t| cand[t.0]).count() > MAX_CLUSTER)
        .collect();
    for (g, _) in groups.iter().zip(&dense).filter(|t| *t.1) {
        for &(j, _) in &g.on_q {
            cand[j] = false;
        }
    }
    let mut parent: Vec<usize> = (0..nq).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for g in &groups {
        let mut first = None;
        for &(j, _) in &g.on_q {
            if !cand[j] {
                continue;
            }
            match first {
                None => first = Some(j),
                Some(f) => {
                    let (a, b) = (root(&mut parent, f), root(&mut parent, j));
                    parent[a] = b;
                }
            }
        }
    }
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); nq];
    for j in 0..nq {
        if cand[j] {
            let r = root(&mut parent, j);
            members[r].push(j);
        }
    }
    // in_cl[j] = Some((cluster, local index))
    let mut in_cl: Vec<Option<(usize, usize)>> = vec![None; nq];
    let mut clusters: Vec<Cluster> = Vec::new();
    for m in members
        .iter()
        .filter(|m| !m.is_empty() && m.len() <= MAX_CLUSTER)
    {
        let c = clusters.len();
        for (l, &j) in m.iter().enumerate() {
            in_cl[j] = Some((c, l));
        }
        clusters.push(Cluster {
            coords: m.iter().map(|&j| q[j]).collect(),
            ck: m.iter().map(|&j| qk[j]).collect(),
            cm: m.iter().map(|&j| qm[j]).collect(),
            cc: m.iter().map(|&j| qc[j]).collect(),
            groups: Vec::new(),
            toff: 0,
            foff: 0,
            scatter: Vec::new(),
        });
    }
    // The remaining Q, re-indexed.
    let mut newq = vec![usize::MAX; nq];
    let (mut q1, mut k1, mut m1, mut c1) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for j in 0..nq {
        if in_cl[j].is_none() {
            newq[j] = q1.len();
            q1.push(q[j]);
            k1.push(qk[j]);
            m1.push(qm[j]);
            c1.push(qc[j]);
        }
    }
    let mut out: Vec<Group> = Vec::new();
    let mut ucombos: Vec<Vec<(usize, f64)>> = Vec::new();
    for g in groups {
        let on_q: Vec<(usize, f64)> = g
            .on_q
            .iter()
            .filter(|t| in_cl[t.0].is_none())
            .map(|&(j, a)| (newq[j], a))
            .collect();
        let Some(c) = g.on_q.iter().find_map(|t| in_cl[t.0].map(|v| v.0)) else {
            out.push(Group { on_q, ..g });
            continue;
        };
        let alpha = g
            .on_q
            .iter()
            .filter_map(|&(j, a)| in_cl[j].map(|(_, l)| (l, a)))
            .collect();
        let ext = if !on_q.is_empty() {
            out.push(Group {
                k: 0.0,
                m: 0.0,
                c: 0.0,
                on_q,
                on_r: g.on_r,
            });
            Ext::Y(out.len() - 1)
        } else if !g.on_r.is_empty() {
            ucombos.push(g.on_r);
            Ext::U(ucombos.len() - 1)
        } else {
            Ext::None
        };
        clusters[c].groups.push(ClusterGroup {
            k: g.k,
            m: g.m,
            c: g.c,
            alpha,
            ext,
        });
    }
    let mut wpat: Vec<(usize, usize)> = (0..out.len()).map(|g| (g, g)).collect();
    let (mut xpat, mut tpat) = (Vec::new(), Vec::new());
    let (mut toff, mut foff) = (0, 0);
    for cl in &mut clusters {
        let na = cl.groups.len();
        cl.toff = toff;
        cl.foff = foff;
        toff += na * na;
        foff += cl.coords.len() * na;
        for a in 0..na {
            for b in 0..na {
                let dest = match (cl.groups[a].ext, cl.groups[b].ext) {
                    (Ext::Y(g), Ext::Y(h)) if g == h => Dest::W(g),
                    (Ext::Y(g), Ext::Y(h)) => {
                        wpat.push((g, h));
                        Dest::W(wpat.len() - 1)
                    }
                    (Ext::Y(g), Ext::U(u)) => {
                        xpat.push((g, u));
                        Dest::X(xpat.len() - 1)
                    }
                    (Ext::U(u), Ext::U(v)) => {
                        tpat.push((u, v));
                        Dest::T(tpat.len() - 1)
                    }
                    _ => continue,
                };
                cl.scatter.push((a, b, dest));
            }
        }
    }
    (q1, k1, m1, c1, out, ucombos, clusters, wpat, xpat, tpat)
}

/// The O(n²) pass of the set-up check at `omega`: `rows[i] += |Z_ij| d_i d_j` and, for
/// each slot, `res[slot][i] += Z_ij x[slot]_j`, column by column. `|Z_ij|` is
/// `√(re² + im²)` (within an ulp or two of `hypot`: a fraction of the 1e-12 the bound is
/// compared at); returns false when a square could have overflowed or lost digits to
/// underflow (the caller then redoes the row sums by `hypot`). Compiled also for AVX-512F
/// and AVX2, chosen at run time (no FMA contraction: the same bits).
fn z_pass(
    direct: &DirectPlan,
    omega: f64,
    d: &[f64],
    xs: &[Vec<C64>],
    rows: &mut [f64],
    res: &mut [Vec<C64>],
) -> bool {
    // `ZPass::with_simd` is `#[inline(always)]` down to the loop: compiled inside pulp's
    // target-feature function (AVX-512 / AVX2 / baseline), as `small.rs`'s chunks are.
    pulp::Arch::new().dispatch(ZPass {
        direct,
        omega,
        d,
        xs,
        rows,
        res,
    })
}

/// [`z_pass`] as a pulp operation.
struct ZPass<'a> {
    direct: &'a DirectPlan,
    omega: f64,
    d: &'a [f64],
    xs: &'a [Vec<C64>],
    rows: &'a mut [f64],
    res: &'a mut [Vec<C64>],
}

impl pulp::WithSimd for ZPass<'_> {
    type Output = bool;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> bool {
        let ZPass {
            direct,
            omega,
            d,
            xs,
            rows,
            res,
        } = self;
        z_pass_impl(direct, omega, d, xs, rows, res)
    }
}

// The range test is written with `&` (not `contains`, which short-circuits) to keep the
// loop branch-free and vectorised.
#[allow(clippy::manual_range_contains)]
#[inline(always)]
fn z_pass_impl(
    direct: &DirectPlan,
    omega: f64,
    d: &[f64],
    xs: &[Vec<C64>],
    rows: &mut [f64],
    res: &mut [Vec<C64>],
) -> bool {
    let n = direct.n;
    let w2 = omega * omega;
    let mut safe = true;
    for j in 0..n {
        let (kc, mc, cc) = (
            &direct.k[j * n..(j + 1) * n],
            &direct.m[j * n..(j + 1) * n],
            &direct.c[j * n..(j + 1) * n],
        );
        let dj = d[j];
        let mut ok = true;
        for ((r, &di), ((&k, &m), &c)) in rows[..n]
            .iter_mut()
            .zip(&d[..n])
            .zip(kc.iter().zip(mc).zip(cc))
        {
            let (re, im) = (k - w2 * m, omega * c);
            let s = re * re + im * im;
            ok &= (s >= f64::MIN_POSITIVE) & (s <= f64::MAX) | ((re == 0.0) & (im == 0.0));
            *r += s.sqrt() * di * dj;
        }
        safe &= ok;
        for (x, r) in xs.iter().zip(res.iter_mut()) {
            let xj = x[j];
            for (ri, ((&k, &m), &c)) in r[..n].iter_mut().zip(kc.iter().zip(mc).zip(cc)) {
                *ri += C64::new(k - w2 * m, omega * c) * xj;
            }
        }
    }
    safe
}

/// Per channel of the direct plan: the coordinates where its output row (d, v or a) is
/// nonzero, ascending.
fn row_nonzeros(direct: &DirectPlan) -> Vec<Vec<usize>> {
    direct
        .channels
        .iter()
        .map(|(_, row)| {
            (0..direct.n)
                .filter(|&k| row.d[k] != 0.0 || row.v[k] != 0.0 || row.a[k] != 0.0)
                .collect()
        })
        .collect()
}

/// [`ComponentPlan::eval_block`] as a pulp operation.
struct EvalBlock<'a> {
    plan: &'a ComponentPlan,
    omega: &'a [f64],
    h: &'a mut [C64],
    xs: Option<&'a mut [Vec<C64>]>,
}

impl pulp::WithSimd for EvalBlock<'_> {
    type Output = Vec<bool>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Vec<bool> {
        self.plan.eval_block_impl(self.omega, self.h, self.xs)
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
        let mut pos = vec![usize::MAX; n];
        let combos: Vec<Vec<(usize, f64)>> = model
            .elements()
            .iter()
            .map(|e| merged(&e.on, &mut pos))
            .collect();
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
        // Second elimination: clusters of Q coordinates touched by few groups.
        let size1 = rc.len() + groups.len();
        let (q, qk, qm, qc, groups, ucombos, clusters, wpat, xpat, tpat) =
            cluster(q, qk, qm, qc, groups, &direct.inputs);
        let nq = q.len();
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
            sec: Box::new(Second {
                ucombos,
                clusters,
                wpat,
                xpat,
                tpat,
            }),
            terms,
            p,
            bq,
            br,
            channels,
            n,
            size1,
            parallel,
            lanes: true,
        })
    }

    /// Size of the dense system per frequency, `|R| + r`.
    pub fn size(&self) -> usize {
        self.rc.len() + self.groups.len()
    }

    /// Whether the path pays against the direct one: the dense system of the first
    /// elimination alone is at most half the model's size (its LU at most 1/8 of the direct
    /// path's). The second elimination (the clusters) only makes a path that pays cheaper: it
    /// does not change which models `Auto` sends here (a model whose coordinates are mostly
    /// clusters, as the n = 24 gearbox, is cheaper by the small or modal path).
    pub fn pays(&self) -> bool {
        2 * self.size1 <= self.n
    }

    /// A description for the reason string.
    pub fn describe(&self) -> String {
        let nc: usize = self.sec.clusters.iter().map(|c| c.coords.len()).sum();
        format!(
            "{} coordinates eliminated exactly ({nc} of them in {} clusters), {} + {} \
             combinations solved per frequency",
            self.q.len() + nc,
            self.sec.clusters.len(),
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

    /// The set-up check: at each of [`Self::check_omegas`] the path's full solution `x` of
    /// every input (eliminated coordinates included) must satisfy the model's own system
    /// `Z(ω) x = b` (K, M, C of the reduced model, assembled independently of this plan) to a
    /// backward error of at most [`CHECK_ETA`], and each channel must equal its output row
    /// applied to that `x` (see the module docs). A point the path refuses is not checked
    /// (the direct path computes it in a sweep).
    pub fn check(&self, direct: &DirectPlan) -> std::result::Result<(), String> {
        let nz = row_nonzeros(direct);
        for w in self.check_omegas() {
            let (ok, eta, out) = self.backward_error_nz(direct, &nz, w, |_| {});
            if !ok {
                continue;
            }
            let f = w / std::f64::consts::TAU;
            if eta > CHECK_ETA {
                return Err(format!(
                    "the component-mode solution's backward error in the full system is                      {eta:.1e} > {CHECK_ETA:.0e} at {f:.6e} Hz"
                ));
            }
            if out > CHECK_ETA {
                return Err(format!(
                    "a component-mode output differs from its row applied to the solution by                      {out:.1e} > {CHECK_ETA:.0e} at {f:.6e} Hz"
                ));
            }
        }
        Ok(())
    }

    /// At `omega` (rad/s): whether the point is accepted, the largest backward error over the
    /// input slots of the (possibly `corrupt`ed) solutions, and the largest relative
    /// difference of a channel from its output row applied to its solution.
    ///
    /// With `D = diag(1/√|Z_ii|)` (the direct path's equilibration), `Z̃ = D Z D`,
    /// `x̃ = D⁻¹ x`, `b̃ = D b`: `η = ‖D (Z x − b)‖_∞ / (‖Z̃‖_∞ ‖x̃‖_∞ + ‖b̃‖_∞)`, the
    /// normwise backward error of the equilibrated system (Rigal and Gaches 1967: the
    /// smallest relative perturbation of `Z̃` and `b̃` of which `x̃` is the exact solution).
    /// O(n²) per slot. Outputs: `|h − y·x| / Σ_k |y_k||x_k|` per channel.
    #[cfg(test)]
    pub(crate) fn backward_error(
        &self,
        direct: &DirectPlan,
        omega: f64,
        corrupt: impl Fn(&mut [Vec<C64>]),
    ) -> (bool, f64, f64) {
        self.backward_error_nz(direct, &row_nonzeros(direct), omega, corrupt)
    }

    /// [`Self::backward_error`] with the nonzero entries of the direct plan's output rows
    /// given (`nz[ch]`, by [`row_nonzeros`]: the same at every frequency).
    fn backward_error_nz(
        &self,
        direct: &DirectPlan,
        nz: &[Vec<usize>],
        omega: f64,
        corrupt: impl Fn(&mut [Vec<C64>]),
    ) -> (bool, f64, f64) {
        let n = self.n;
        let nch = self.channels.len();
        let mut h = vec![C64::new(0.0, 0.0); nch];
        let mut xs = vec![vec![C64::new(0.0, 0.0); n]; self.bq.len()];
        if !self.eval_block(&[omega], &mut h, Some(&mut xs))[0] {
            return (false, 0.0, 0.0);
        }
        corrupt(&mut xs);
        let w2 = omega * omega;
        let z = |idx: usize| C64::new(direct.k[idx] - w2 * direct.m[idx], omega * direct.c[idx]);
        let d: Vec<f64> = (0..n)
            .map(|i| {
                let a = z(i + i * n).norm();
                if a > 0.0 && a.is_finite() {
                    1.0 / a.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        // ‖Z̃‖_∞: the largest row sum of |d_i Z_ij d_j|. |Z_ij| as √(re² + im²) (within an
        // ulp or two of `hypot`, a fraction of the 1e-12 this bound is compared at, and
        // vectorised); where a square could overflow or lose digits to underflow, all of it
        // again by `hypot`.
        // One pass over Z for both sums: the row sums and, per input slot, the residual
        // `r = Z x − b` (for each slot column by column, as a plain loop would).
        let mut rows = vec![0.0_f64; n];
        let mut res: Vec<Vec<C64>> = direct
            .inputs
            .iter()
            .take(xs.len())
            .map(|b| b.iter().map(|&bi| C64::new(-bi, 0.0)).collect())
            .collect();
        let safe = z_pass(direct, omega, &d, &xs, &mut rows, &mut res);
        if !safe {
            rows.iter_mut().for_each(|r| *r = 0.0);
            for j in 0..n {
                for i in 0..n {
                    rows[i] += z(i + j * n).norm() * d[i] * d[j];
                }
            }
        }
        let znorm = rows.iter().cloned().fold(0.0, f64::max);
        let mut eta = 0.0_f64;
        for ((x, b), r) in xs.iter().zip(&direct.inputs).zip(&res) {
            let rn = (0..n).map(|i| r[i].norm() * d[i]).fold(0.0, f64::max);
            let xn = (0..n).map(|i| x[i].norm() / d[i]).fold(0.0, f64::max);
            let bn = (0..n).map(|i| b[i].abs() * d[i]).fold(0.0, f64::max);
            let den = znorm * xn + bn;
            let e = if den > 0.0 { rn / den } else { 0.0 };
            eta = if e.is_nan() {
                f64::INFINITY
            } else {
                eta.max(e)
            };
        }
        // Per channel `y·x` over the row's nonzero entries only: a zero entry adds a zero
        // term (±0, which changes neither sum) as long as `x` is finite; a slot whose `x`
        // is not makes every channel of it fail (as the full sum's NaN would).
        let finite: Vec<bool> = xs
            .iter()
            .map(|x| x.iter().all(|v| v.re.is_finite() && v.im.is_finite()))
            .collect();
        let mut out = 0.0_f64;
        for (ch, (sl, row)) in direct.channels.iter().enumerate() {
            if !finite[*sl] {
                out = f64::INFINITY;
                continue;
            }
            let x = &xs[*sl];
            let (mut y, mut size) = (C64::new(0.0, 0.0), 0.0);
            for &k in &nz[ch] {
                let t = C64::new(row.d[k] - w2 * row.a[k], omega * row.v[k]) * x[k];
                y += t;
                size += t.norm();
            }
            let e = (h[ch] - y).norm();
            let e = if e == 0.0 { 0.0 } else { e / size };
            out = if e.is_nan() {
                f64::INFINITY
            } else {
                out.max(e)
            };
        }
        (true, eta, out)
    }

    /// A chunk of frequencies (rad/s): `out[ch][p]` written for every point it accepts (the
    /// others are left as they are and their indices pushed to `refused`, in order). Blocks
    /// of [`BLOCK`] points run in parallel, each writing its own part of every channel
    /// (first touch of fresh output pages on the thread that computes them). Returns the
    /// first accepted point (index, channel) whose value is not finite, if any.
    pub fn eval_chunk(
        &self,
        omega: &[f64],
        out: &mut [Uninit<'_>],
        refused: &mut Vec<usize>,
    ) -> Option<(usize, usize)> {
        let nch = self.channels.len();
        let nb = omega.len().div_ceil(BLOCK);
        let mut per: Vec<Vec<Uninit<'_>>> = (0..nb).map(|_| Vec::with_capacity(nch)).collect();
        for o in out.iter_mut() {
            for (b, part) in o[..omega.len()].chunks_mut(BLOCK).enumerate() {
                per[b].push(part);
            }
        }
        let one = |(mut o, w): (Vec<Uninit<'_>>, &[f64])| {
            let np = w.len();
            let mut hb = vec![C64::new(0.0, 0.0); nch * np];
            let ok = self.eval_block(w, &mut hb, None);
            let mut bad = None;
            for (ch, o) in o.iter_mut().enumerate() {
                for (p, (d, &v)) in o.iter_mut().zip(&hb[ch * np..(ch + 1) * np]).enumerate() {
                    if ok[p] {
                        d.write(v);
                        if bad.is_none() && !(v.re.is_finite() && v.im.is_finite()) {
                            bad = Some((p, ch));
                        }
                    }
                }
            }
            (ok, bad)
        };
        type Block = (Vec<bool>, Option<(usize, usize)>);
        let blocks: Vec<Block> = if self.parallel && nb > 1 {
            per.into_par_iter()
                .zip(omega.par_chunks(BLOCK))
                .map(one)
                .collect()
        } else {
            per.into_iter().zip(omega.chunks(BLOCK)).map(one).collect()
        };
        let mut first = None;
        for (b, (ok, bad)) in blocks.iter().enumerate() {
            for (l, &good) in ok.iter().enumerate() {
                if !good {
                    refused.push(b * BLOCK + l);
                }
            }
            if first.is_none() {
                first = bad.map(|(p, ch)| (b * BLOCK + p, ch));
            }
        }
        first
    }

    /// A block of at most [`BLOCK`] frequencies: `h[ch * np + p]`; per point whether it was
    /// accepted.
    ///
    /// On x86-64 the same code is compiled for AVX-512F and for AVX2 and chosen at run time
    /// (with FMA; fused multiply-adds only where the code calls `mul_add`, never contracted by
    /// the compiler: the results are the same bit for bit).
    fn eval_block(&self, omega: &[f64], h: &mut [C64], xs: Option<&mut [Vec<C64>]>) -> Vec<bool> {
        // `EvalBlock::with_simd` is `#[inline(always)]` down to the kernels: compiled inside
        // pulp's target-feature function (AVX-512 / AVX2 with FMA / baseline).
        pulp::Arch::new().dispatch(EvalBlock {
            plan: self,
            omega,
            h,
            xs,
        })
    }

    /// As [`Self::eval_block`]; with `xs` (one frequency only) the full solution `x` of each
    /// input slot is also stored in `xs[slot]` (for the set-up check).
    ///
    /// The points go through the dense system [`LANES`] at a time ([`Lanes`]: unpivoted LU,
    /// vectorised across the frequencies); a point its guard refuses is solved again alone
    /// by the pivoted [`Lu`].
    #[inline(always)]
    fn eval_block_impl(
        &self,
        omega: &[f64],
        h: &mut [C64],
        mut xs: Option<&mut [Vec<C64>]>,
    ) -> Vec<bool> {
        let np = omega.len();
        let nq = self.q.len();
        let mut ok = vec![true; np];
        // 1/d_j per point, guarded; rows padded to whole lane groups (zero rows) so that a
        // lane group's values of one column are one contiguous `[f64; LANES]`.
        let npad = np.div_ceil(LANES) * LANES;
        // Real parts in rows 0..npad, imaginary parts in rows npad..2·npad: one matrix product
        // for both (the weights are packed once per block).
        let mut e = DMatrix::<f64>::zeros(2 * npad, nq);
        // Column by column (contiguous in the points, so the loop vectorises); a point any
        // coordinate refuses gets a zero row (its values are never read).
        let mut bad = vec![false; npad];
        for j in 0..nq {
            let (k, m, c) = (self.qk[j], self.qm[j], self.qc[j]);
            let (re, im) = e.as_mut_slice()[2 * j * npad..2 * (j + 1) * npad].split_at_mut(npad);
            let (re, im) = (&mut re[..np], &mut im[..np]);
            for (((re, im), &w), bad) in re.iter_mut().zip(im.iter_mut()).zip(omega).zip(&mut bad) {
                let w2 = w * w;
                let (dr, di) = (k - w2 * m, w * c);
                let scale = k.abs() + w2 * m + (w * c).abs();
                let d2 = dr * dr + di * di;
                *bad |= !(d2 >= (MIN_D * scale) * (MIN_D * scale) && d2 > 0.0 && d2.is_finite());
                *re = dr / d2;
                *im = -di / d2;
            }
        }
        for (p, ok) in ok.iter_mut().enumerate() {
            if bad[p] {
                *ok = false;
                for j in 0..nq {
                    e[(p, j)] = 0.0;
                    e[(npad + p, j)] = 0.0;
                }
            }
        }
        // W, X, T_uu values and the clusters' T and F per point (a cluster whose K_C the
        // guard refuses refuses the point).
        let (nw, nx, nt) = (
            self.sec.wpat.len(),
            self.sec.xpat.len(),
            self.sec.tpat.len(),
        );
        let tlen = self
            .sec
            .clusters
            .last()
            .map_or(0, |c| c.toff + c.groups.len().pow(2));
        let flen = self
            .sec
            .clusters
            .last()
            .map_or(0, |c| c.foff + c.coords.len() * c.groups.len());
        let zero = C64::new(0.0, 0.0);
        let mut pw = PointW {
            w: vec![zero; np * nw],
            x: vec![zero; np * nx],
            t: vec![zero; np * nt],
            ct: vec![zero; np * tlen],
            cf: vec![zero; np * flen],
            nw,
            nx,
            nt,
            flen,
        };
        for (p, &w) in omega.iter().enumerate() {
            if !ok[p] {
                continue;
            }
            let w2 = w * w;
            for (g, grp) in self.groups.iter().enumerate() {
                pw.w[p * nw + g] = C64::new(grp.k - w2 * grp.m, w * grp.c);
            }
            for cl in &self.sec.clusters {
                let na = cl.groups.len();
                let t = &mut pw.ct[p * tlen + cl.toff..p * tlen + cl.toff + na * na];
                let f = &mut pw.cf[p * flen + cl.foff..p * flen + cl.foff + cl.coords.len() * na];
                if !cl.eval(w, t, f) {
                    ok[p] = false;
                    break;
                }
                for &(a, b, d) in &cl.scatter {
                    let v = t[a + b * na];
                    match d {
                        Dest::W(i) => pw.w[p * nw + i] += v,
                        Dest::X(i) => pw.x[p * nx + i] += v,
                        Dest::T(i) => pw.t[p * nt + i] += v,
                    }
                }
            }
        }
        let t = if self.p.ncols() > 0 {
            &e * &self.p
        } else {
            DMatrix::zeros(2 * npad, 0)
        };
        let ev = Evals {
            omega,
            e: &e,
            t: &t,
            npad,
            pw: &pw,
        };
        let nr = self.rc.len();
        let ng = self.groups.len();
        let ns = self.bq.len();
        let s = nr + ng;
        let mut sc = Scratch {
            sm: vec![zero; s * s],
            uv: vec![zero; self.sec.ucombos.len()],
            vg: vec![zero; ng],
            gm: vec![zero; ng * ng],
            rhs: vec![vec![zero; ng]; ns],
            x: vec![zero; s],
            xfull: vec![zero; self.n],
            acc: vec![zero; nq],
        };
        let mut redo = vec![false; np];
        let laned = s > 0 && self.lanes;
        if laned {
            let mut lanes = Lanes::new(s);
            let mut ls = LaneScratch::new(self, ns);
            let (mut xr, mut xi) = (vec![[0.0; LANES]; s], vec![[0.0; LANES]; s]);
            for p0 in (0..np).step_by(LANES) {
                let mut live = [false; LANES];
                for (l, v) in live.iter_mut().enumerate() {
                    *v = p0 + l < np && ok[p0 + l];
                }
                if !live.iter().any(|&v| v) {
                    continue;
                }
                self.system_lanes(p0, omega, &live, &ev, &mut ls, &mut lanes);
                let good = lanes.factor();
                for l in 0..LANES {
                    if live[l] && !good[l] {
                        redo[p0 + l] = true;
                        #[cfg(test)]
                        tests::LANE_REFUSED.with(|c| c.set(c.get() + 1));
                    }
                }
                let mut solved = [false; LANES];
                for l in 0..LANES {
                    solved[l] = live[l] && good[l];
                }
                for sl in 0..ns {
                    for i in 0..s {
                        let (re, im) = if i < nr {
                            ([self.br[sl][i]; LANES], [0.0; LANES])
                        } else {
                            let v = ls.rhs[sl * ng + i - nr];
                            (v.re, v.im)
                        };
                        for l in 0..LANES {
                            xr[i][l] = if solved[l] { re[l] } else { 0.0 };
                            xi[i][l] = if solved[l] { im[l] } else { 0.0 };
                        }
                    }
                    lanes.solve(&mut xr, &mut xi);
                    let fin = self.finish_lanes(
                        p0,
                        np,
                        &solved,
                        sl,
                        &ev,
                        &mut ls,
                        (&xr, &xi),
                        h,
                        xs.as_deref_mut(),
                    );
                    for l in 0..LANES {
                        if solved[l] && !fin[l] {
                            ok[p0 + l] = false;
                        }
                    }
                }
            }
        }
        let mut lu = Lu::new(s);
        for (p, &w) in omega.iter().enumerate() {
            if !ok[p] || (laned && !redo[p]) {
                continue;
            }
            self.system(p, w, &ev, &mut sc, |i, j, v| lu.set(i, j, v));
            if !lu.factor() {
                ok[p] = false;
                continue;
            }
            for sl in 0..ns {
                for i in 0..nr {
                    sc.x[i] = C64::new(self.br[sl][i], 0.0);
                }
                sc.x[nr..nr + ng].copy_from_slice(&sc.rhs[sl]);
                lu.solve(&mut sc.x);
                if !self.finish(p, np, w, sl, &ev, &mut sc, h, xs.as_deref_mut()) {
                    ok[p] = false;
                    break;
                }
            }
        }
        ok
    }

    /// The terms, the groups' `w_g` and the right-hand sides of point `p` into `sc`, and the
    /// system `S = [[Z'_RR, A_R W], [−A_Rᵀ, I + G W]]` entry by entry through `set(i, j, v)`
    /// (every entry is set).
    #[inline(always)]
    fn system(
        &self,
        p: usize,
        w: f64,
        ev: &Evals<'_>,
        sc: &mut Scratch,
        mut set: impl FnMut(usize, usize, C64),
    ) {
        let zero = C64::new(0.0, 0.0);
        let nr = self.rc.len();
        let ng = self.groups.len();
        let w2 = w * w;
        sc.gm.iter_mut().for_each(|v| *v = zero);
        sc.rhs
            .iter_mut()
            .for_each(|r| r.iter_mut().for_each(|v| *v = zero));
        for t in &self.terms {
            let v = match t.dense {
                Some(c) => C64::new(ev.t[(p, c)], ev.t[(ev.npad + p, c)]),
                None => t.sparse.iter().fold(zero, |acc, &(j, wt)| {
                    acc + C64::new(ev.e[(p, j)] * wt, ev.e[(ev.npad + p, j)] * wt)
                }),
            };
            match t.of {
                TermOf::Pair(g, hh) => {
                    sc.gm[g + hh * ng] = v;
                    sc.gm[hh + g * ng] = v;
                }
                TermOf::Rhs(sl, g) => sc.rhs[sl][g] = v,
            }
        }
        let nx = ev.pw.nx;
        let nt = ev.pw.nt;
        let wv = &ev.pw.w[p * ev.pw.nw..(p + 1) * ev.pw.nw];
        let xv = &ev.pw.x[p * nx..(p + 1) * nx];
        let tv = &ev.pw.t[p * nt..(p + 1) * nt];
        let s = nr + ng;
        let sm = &mut sc.sm;
        sm.iter_mut().for_each(|v| *v = zero);
        // R × R: Z'_RR + A_R X Bᵀ + B T_uu Bᵀ.
        for j in 0..nr {
            for i in 0..nr {
                sm[i + j * s] = C64::new(
                    self.zk[i + j * nr] - w2 * self.zm[i + j * nr],
                    w * self.zc[i + j * nr],
                );
            }
        }
        for (&(h, u), &x) in self.sec.xpat.iter().zip(xv) {
            for &(i, ci) in &self.groups[h].on_r {
                for &(j, cj) in &self.sec.ucombos[u] {
                    sm[i + j * s] += x * (ci * cj);
                }
            }
        }
        for (&(u, v), &t) in self.sec.tpat.iter().zip(tv) {
            for &(i, ci) in &self.sec.ucombos[u] {
                for &(j, cj) in &self.sec.ucombos[v] {
                    sm[i + j * s] += t * (ci * cj);
                }
            }
        }
        // R × y: A_R W + B Xᵀ; y × R: G X Bᵀ − A_Rᵀ; y × y: I + G W.
        for (&(g, h), &wgh) in self.sec.wpat.iter().zip(wv) {
            for &(i, c) in &self.groups[g].on_r {
                sm[i + (nr + h) * s] += wgh * c;
            }
            if wgh != zero {
                let col = &mut sm[(nr + h) * s + nr..(nr + h) * s + nr + ng];
                for (gg, v) in col.iter_mut().enumerate() {
                    *v += sc.gm[gg + g * ng] * wgh;
                }
            }
        }
        for (&(h, u), &x) in self.sec.xpat.iter().zip(xv) {
            for &(i, c) in &self.sec.ucombos[u] {
                sm[i + (nr + h) * s] += x * c;
                for gg in 0..ng {
                    sm[nr + gg + i * s] += sc.gm[gg + h * ng] * (x * c);
                }
            }
        }
        for (g, grp) in self.groups.iter().enumerate() {
            for &(i, c) in &grp.on_r {
                sm[nr + g + i * s] -= c;
            }
            sm[nr + g + (nr + g) * s] += 1.0;
        }
        for j in 0..s {
            for i in 0..s {
                set(i, j, sm[i + j * s]);
            }
        }
    }

    /// From the dense solution `sc.x = [x_R; y]` of input slot `sl` at point `p`:
    /// `x_Q = D⁻¹ (b_Q − A_Q W y)`, the full `x` (into `xs[sl]` if asked) and the channels of
    /// the slot into `h[ch * np + p]`. `false` when `x` is not finite.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn finish(
        &self,
        p: usize,
        np: usize,
        w: f64,
        sl: usize,
        ev: &Evals<'_>,
        sc: &mut Scratch,
        h: &mut [C64],
        xs: Option<&mut [Vec<C64>]>,
    ) -> bool {
        let zero = C64::new(0.0, 0.0);
        let nr = self.rc.len();
        let w2 = w * w;
        let pw = ev.pw;
        let wv = &pw.w[p * pw.nw..(p + 1) * pw.nw];
        let xv = &pw.x[p * pw.nx..(p + 1) * pw.nx];
        // u = Bᵀ x_R, V = W y + X u.
        for (u, c) in sc.uv.iter_mut().zip(&self.sec.ucombos) {
            *u = c.iter().fold(zero, |acc, &(i, a)| acc + sc.x[i] * a);
        }
        sc.vg.iter_mut().for_each(|v| *v = zero);
        for (&(g, h), &wgh) in self.sec.wpat.iter().zip(wv) {
            sc.vg[g] += wgh * sc.x[nr + h];
        }
        for (&(h, u), &x) in self.sec.xpat.iter().zip(xv) {
            sc.vg[h] += x * sc.uv[u];
        }
        sc.acc.iter_mut().for_each(|v| *v = zero);
        for (g, grp) in self.groups.iter().enumerate() {
            let vg = sc.vg[g];
            for &(j, c) in &grp.on_q {
                sc.acc[j] += vg * c;
            }
        }
        // The clusters: x_C = −F z.
        for cl in &self.sec.clusters {
            let na = cl.groups.len();
            let k = cl.coords.len();
            let f = &pw.cf[p * pw.flen + cl.foff..p * pw.flen + cl.foff + k * na];
            for (l, &ci) in cl.coords.iter().enumerate() {
                let mut v = zero;
                for (b, gb) in cl.groups.iter().enumerate() {
                    let z = match gb.ext {
                        Ext::None => continue,
                        Ext::Y(h) => sc.x[nr + h],
                        Ext::U(u) => sc.uv[u],
                    };
                    v -= f[l + b * k] * z;
                }
                sc.xfull[ci] = v;
            }
        }
        for (j, &qj) in self.q.iter().enumerate() {
            let e = C64::new(ev.e[(p, j)], ev.e[(ev.npad + p, j)]);
            sc.xfull[qj] = e * (C64::new(self.bq[sl][j], 0.0) - sc.acc[j]);
        }
        for (i, &ri) in self.rc.iter().enumerate() {
            sc.xfull[ri] = sc.x[i];
        }
        if sc
            .xfull
            .iter()
            .any(|v| !(v.re.is_finite() && v.im.is_finite()))
        {
            return false;
        }
        if let Some(xs) = xs {
            xs[sl].clone_from(&sc.xfull);
        }
        for (ch, (cs, row)) in self.channels.iter().enumerate() {
            if *cs != sl {
                continue;
            }
            let mut hv = zero;
            for &(k, d, v, aa) in row {
                hv += C64::new(d - w2 * aa, w * v) * sc.xfull[k];
            }
            h[ch * np + p] = hv;
        }
        true
    }

    /// [`Self::system`] for the lane group of points `p0 .. p0 + LANES` at once, straight
    /// into `lanes` (every entry of `S` a lane array; the same operations in the same order
    /// as the scalar assembly, lane by lane): the terms into `ls.gm` and `ls.rhs`, the
    /// points' `W`, `X`, `T_uu` and cluster `F` into `ls`. A lane not `live` (past the end,
    /// or refused before the solve) holds the identity.
    #[inline(always)]
    fn system_lanes(
        &self,
        p0: usize,
        omega: &[f64],
        live: &[bool; LANES],
        ev: &Evals<'_>,
        ls: &mut LaneScratch,
        lanes: &mut Lanes,
    ) {
        let nr = self.rc.len();
        let ng = self.groups.len();
        let s = nr + ng;
        let np = omega.len();
        let (mut w, mut w2) = ([0.0; LANES], [0.0; LANES]);
        for l in 0..LANES {
            w[l] = if p0 + l < np { omega[p0 + l] } else { 0.0 };
            w2[l] = w[l] * w[l];
        }
        // The points' W, X, T_uu and cluster F values, lane by lane (zero in dead lanes).
        let pw = ev.pw;
        let gather = |src: &[C64], stride: usize, dst: &mut [Z8]| {
            for (i, d) in dst.iter_mut().enumerate() {
                let mut z = Z8::ZERO;
                for l in 0..LANES {
                    if live[l] {
                        let v = src[(p0 + l) * stride + i];
                        z.re[l] = v.re;
                        z.im[l] = v.im;
                    }
                }
                *d = z;
            }
        };
        gather(&pw.w, pw.nw, &mut ls.w);
        gather(&pw.x, pw.nx, &mut ls.x);
        gather(&pw.t, pw.nt, &mut ls.t);
        gather(&pw.cf, pw.flen, &mut ls.cf);
        // The terms: G (symmetric) and the right-hand sides.
        let col = |m: &DMatrix<f64>, c: usize, im: bool| ev.lane(m, c, im, p0);
        ls.gm.iter_mut().for_each(|v| *v = Z8::ZERO);
        ls.rhs.iter_mut().for_each(|v| *v = Z8::ZERO);
        for t in &self.terms {
            let v = match t.dense {
                Some(c) => Z8 {
                    re: col(ev.t, c, false),
                    im: col(ev.t, c, true),
                },
                None => t.sparse.iter().fold(Z8::ZERO, |acc, &(j, wt)| {
                    let (er, ei) = (col(ev.e, j, false), col(ev.e, j, true));
                    let mut z = Z8::ZERO;
                    for l in 0..LANES {
                        z.re[l] = er[l] * wt;
                        z.im[l] = ei[l] * wt;
                    }
                    acc.add(z)
                }),
            };
            match t.of {
                TermOf::Pair(g, hh) => {
                    ls.gm[g + hh * ng] = v;
                    ls.gm[hh + g * ng] = v;
                }
                TermOf::Rhs(sl, g) => ls.rhs[sl * ng + g] = v,
            }
        }
        let (re, im) = (&mut lanes.re, &mut lanes.im);
        // R × R: Z'_RR (assigned), then + A_R X Bᵀ + B T_uu Bᵀ; the rest starts at zero.
        for j in 0..s {
            for i in 0..s {
                let k = i + j * s;
                if i < nr && j < nr {
                    let (zk, zm, zc) = (
                        self.zk[i + j * nr],
                        self.zm[i + j * nr],
                        self.zc[i + j * nr],
                    );
                    let (mut x, mut y) = ([0.0; LANES], [0.0; LANES]);
                    for l in 0..LANES {
                        x[l] = zk - w2[l] * zm;
                        y[l] = w[l] * zc;
                    }
                    (re[k], im[k]) = (x, y);
                } else {
                    (re[k], im[k]) = ([0.0; LANES], [0.0; LANES]);
                }
            }
        }
        {
            let mut add = |k: usize, v: Z8| {
                let (a, b) = (re[k], im[k]);
                let (mut x, mut y) = ([0.0; LANES], [0.0; LANES]);
                for l in 0..LANES {
                    x[l] = a[l] + v.re[l];
                    y[l] = b[l] + v.im[l];
                }
                re[k] = x;
                im[k] = y;
            };
            for (&(h, u), &x) in self.sec.xpat.iter().zip(&ls.x) {
                for &(i, ci) in &self.groups[h].on_r {
                    for &(j, cj) in &self.sec.ucombos[u] {
                        add(i + j * s, x.scale(ci * cj));
                    }
                }
            }
            for (&(u, v), &t) in self.sec.tpat.iter().zip(&ls.t) {
                for &(i, ci) in &self.sec.ucombos[u] {
                    for &(j, cj) in &self.sec.ucombos[v] {
                        add(i + j * s, t.scale(ci * cj));
                    }
                }
            }
            // R × y: A_R W + B Xᵀ; y × R: G X Bᵀ − A_Rᵀ; y × y: I + G W.
            for (&(g, h), &wgh) in self.sec.wpat.iter().zip(&ls.w) {
                for &(i, c) in &self.groups[g].on_r {
                    add(i + (nr + h) * s, wgh.scale(c));
                }
                if !wgh.is_zero() {
                    for gg in 0..ng {
                        add(nr + gg + (nr + h) * s, ls.gm[gg + g * ng].mul(wgh));
                    }
                }
            }
            for (&(h, u), &x) in self.sec.xpat.iter().zip(&ls.x) {
                for &(i, c) in &self.sec.ucombos[u] {
                    let xc = x.scale(c);
                    add(i + (nr + h) * s, xc);
                    for gg in 0..ng {
                        add(nr + gg + i * s, ls.gm[gg + h * ng].mul(xc));
                    }
                }
            }
            for (g, grp) in self.groups.iter().enumerate() {
                for &(i, c) in &grp.on_r {
                    add(nr + g + i * s, Z8::real(-c));
                }
                add(nr + g + (nr + g) * s, Z8::real(1.0));
            }
        }
        for (l, &v) in live.iter().enumerate() {
            if !v {
                lanes.identity(l);
            }
        }
    }

    /// [`Self::finish`] for a lane group: from the dense solutions `x = [x_R; y]` (lane
    /// arrays) of input slot `sl`, the full `x` of each lane and the slot's channels into
    /// `h[ch * np + p]` for the `solved` lanes (with `xs`, one point only: lane 0's full `x`
    /// into `xs[sl]`). Per lane whether its `x` is finite.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn finish_lanes(
        &self,
        p0: usize,
        np: usize,
        solved: &[bool; LANES],
        sl: usize,
        ev: &Evals<'_>,
        ls: &mut LaneScratch,
        (xr, xi): (&[V], &[V]),
        h: &mut [C64],
        xs: Option<&mut [Vec<C64>]>,
    ) -> [bool; LANES] {
        let nr = self.rc.len();
        let x = |i: usize| Z8 {
            re: xr[i],
            im: xi[i],
        };
        // u = Bᵀ x_R, V = W y + X u.
        for (u, c) in ls.uv.iter_mut().zip(&self.sec.ucombos) {
            *u = c
                .iter()
                .fold(Z8::ZERO, |acc, &(i, a)| acc.add(x(i).scale(a)));
        }
        ls.vg.iter_mut().for_each(|v| *v = Z8::ZERO);
        for (&(g, h), &wgh) in self.sec.wpat.iter().zip(&ls.w) {
            ls.vg[g] = ls.vg[g].add(wgh.mul(x(nr + h)));
        }
        for (&(h, u), &xv) in self.sec.xpat.iter().zip(&ls.x) {
            ls.vg[h] = ls.vg[h].add(xv.mul(ls.uv[u]));
        }
        ls.acc.iter_mut().for_each(|v| *v = Z8::ZERO);
        for (g, grp) in self.groups.iter().enumerate() {
            let vg = ls.vg[g];
            for &(j, c) in &grp.on_q {
                ls.acc[j] = ls.acc[j].add(vg.scale(c));
            }
        }
        // The clusters: x_C = −F z.
        for cl in &self.sec.clusters {
            let k = cl.coords.len();
            for (l, &ci) in cl.coords.iter().enumerate() {
                let mut v = Z8::ZERO;
                for (b, gb) in cl.groups.iter().enumerate() {
                    let z = match gb.ext {
                        Ext::None => continue,
                        Ext::Y(h) => x(nr + h),
                        Ext::U(u) => ls.uv[u],
                    };
                    v = v.sub(ls.cf[cl.foff + l + b * k].mul(z));
                }
                ls.xfull[ci] = v;
            }
        }
        for (j, &qj) in self.q.iter().enumerate() {
            let e = Z8 {
                re: ev.lane(ev.e, j, false, p0),
                im: ev.lane(ev.e, j, true, p0),
            };
            let (b, a) = (self.bq[sl][j], ls.acc[j]);
            let mut d = Z8::ZERO;
            for l in 0..LANES {
                d.re[l] = b - a.re[l];
                d.im[l] = 0.0 - a.im[l];
            }
            ls.xfull[qj] = e.mul(d);
        }
        for (i, &ri) in self.rc.iter().enumerate() {
            ls.xfull[ri] = x(i);
        }
        let mut fin = [true; LANES];
        for v in &ls.xfull {
            for l in 0..LANES {
                fin[l] &= v.re[l].is_finite() && v.im[l].is_finite();
            }
        }
        if let Some(xs) = xs {
            for (d, v) in xs[sl].iter_mut().zip(&ls.xfull) {
                *d = C64::new(v.re[0], v.im[0]);
            }
        }
        let mut w = [0.0; LANES];
        for (l, v) in w.iter_mut().enumerate() {
            if p0 + l < np {
                *v = ev.omega[p0 + l];
            }
        }
        for (ch, (cs, row)) in self.channels.iter().enumerate() {
            if *cs != sl {
                continue;
            }
            let mut hv = Z8::ZERO;
            for &(k, d, v, aa) in row {
                let mut c = Z8::ZERO;
                for l in 0..LANES {
                    c.re[l] = d - w[l] * w[l] * aa;
                    c.im[l] = w[l] * v;
                }
                hv = hv.add(c.mul(ls.xfull[k]));
            }
            for l in 0..LANES {
                if solved[l] && fin[l] {
                    h[ch * np + p0 + l] = C64::new(hv.re[l], hv.im[l]);
                }
            }
        }
        fin
    }
}

/// The reciprocals `1/d_j` per point and the dense terms of a block (rows padded to whole
/// lane groups), and the block's frequencies (rad/s).
struct Evals<'a> {
    omega: &'a [f64],
    /// `[Re; Im]` of `1/d_j` (2·npad × |Q|) and of the dense terms (2·npad × terms).
    e: &'a DMatrix<f64>,
    t: &'a DMatrix<f64>,
    /// Rows per part (the block's points rounded up to whole lane groups).
    npad: usize,
    pw: &'a PointW,
}

impl Evals<'_> {
    /// Column `c` of `m` (`e` or `t`) at the lane group `p0 .. p0 + LANES`, real or
    /// imaginary part.
    #[inline(always)]
    fn lane(&self, m: &DMatrix<f64>, c: usize, im: bool, p0: usize) -> V {
        let o = c * 2 * self.npad + if im { self.npad } else { 0 } + p0;
        m.as_slice()[o..o + LANES]
            .try_into()
            .expect("a whole lane group (padded rows)")
    }
}

/// Per point of a block: the values of `W`, `X`, `T_uu` (on their patterns) and each
/// cluster's `T` and `F` (`[p * len + index]`).
struct PointW {
    w: Vec<C64>,
    x: Vec<C64>,
    t: Vec<C64>,
    ct: Vec<C64>,
    cf: Vec<C64>,
    nw: usize,
    nx: usize,
    nt: usize,
    flen: usize,
}

impl Cluster {
    /// At `w` (rad/s): `T = W_C − W_C αᵀ F` into `t` (g × g) and `F = K_C⁻¹ α W_C` into `f`
    /// (k × g), by the LU of `K_C` with partial pivoting; `false` when a pivot is below
    /// [`MIN_D`] of the largest row scale `|k_i| + ω²m_i + ω|c_i| + Σ_a |w_a| α_ai²` (the
    /// cluster's own resonance with its surroundings held, hit within 1e-8) or a value is not
    /// finite.
    fn eval(&self, w: f64, t: &mut [C64], f: &mut [C64]) -> bool {
        let zero = C64::new(0.0, 0.0);
        let k = self.coords.len();
        let na = self.groups.len();
        let w2 = w * w;
        let mut km = [zero; MAX_CLUSTER * MAX_CLUSTER];
        let mut scale = 0.0_f64;
        let mut rs = [0.0_f64; MAX_CLUSTER];
        for i in 0..k {
            km[i + i * k] = C64::new(self.ck[i] - w2 * self.cm[i], w * self.cc[i]);
            rs[i] = self.ck[i].abs() + w2 * self.cm[i] + (w * self.cc[i]).abs();
        }
        let wa = |g: &ClusterGroup| C64::new(g.k - w2 * g.m, w * g.c);
        for g in &self.groups {
            let wg = wa(g);
            for &(i, ai) in &g.alpha {
                rs[i] += wg.norm() * ai * ai;
                for &(j, aj) in &g.alpha {
                    km[i + j * k] += wg * (ai * aj);
                }
            }
        }
        for &r in &rs[..k] {
            scale = scale.max(r);
        }
        // F ← α W, then F ← K⁻¹ F (pivoted LU of K in km).
        f.iter_mut().for_each(|v| *v = zero);
        for (b, g) in self.groups.iter().enumerate() {
            let wg = wa(g);
            for &(i, ai) in &g.alpha {
                f[i + b * k] += wg * ai;
            }
        }
        for c in 0..k {
            let mut piv = c;
            for i in c + 1..k {
                if km[i + c * k].norm_sqr() > km[piv + c * k].norm_sqr() {
                    piv = i;
                }
            }
            if piv != c {
                for j in 0..k {
                    km.swap(c + j * k, piv + j * k);
                }
                for b in 0..na {
                    f.swap(c + b * k, piv + b * k);
                }
            }
            let d = km[c + c * k];
            if !(d.norm() >= MIN_D * scale && d.norm() > 0.0 && d.norm().is_finite()) {
                return false;
            }
            let inv = d.inv();
            for i in c + 1..k {
                let l = km[i + c * k] * inv;
                for j in c + 1..k {
                    let v = km[c + j * k];
                    km[i + j * k] -= l * v;
                }
                for b in 0..na {
                    let v = f[c + b * k];
                    f[i + b * k] -= l * v;
                }
            }
        }
        for b in 0..na {
            for c in (0..k).rev() {
                let mut v = f[c + b * k];
                for j in c + 1..k {
                    v -= km[c + j * k] * f[j + b * k];
                }
                f[c + b * k] = v / km[c + c * k];
            }
        }
        // T = W − W αᵀ F.
        for (a, ga) in self.groups.iter().enumerate() {
            let wg = wa(ga);
            for b in 0..na {
                let af = ga
                    .alpha
                    .iter()
                    .fold(zero, |acc, &(i, ai)| acc + f[i + b * k] * ai);
                let diag = if a == b { wg } else { zero };
                t[a + b * na] = diag - wg * af;
            }
        }
        t.iter()
            .chain(f.iter())
            .all(|v| v.re.is_finite() && v.im.is_finite())
    }
}

/// Per-point buffers of a block.
struct Scratch {
    /// The dense system being assembled (s × s).
    sm: Vec<C64>,
    /// u = Bᵀ x_R and V = W y + X u.
    uv: Vec<C64>,
    vg: Vec<C64>,
    gm: Vec<C64>,
    rhs: Vec<Vec<C64>>,
    x: Vec<C64>,
    xfull: Vec<C64>,
    acc: Vec<C64>,
}

/// Frequencies per lane group of [`Lanes`] (one AVX-512 register of `f64`).
const LANES: usize = 8;
/// One value per lane.
type V = [f64; LANES];

/// The dense system of [`LANES`] frequencies at once, `[f64; LANES]` per entry (split real
/// and imaginary, column-major `s × s`), so every operation of the elimination is one
/// vector operation across the frequencies (the loops over a lane array vectorise).
///
/// Row- and column-equilibrated as [`Lu`], then factored **without pivoting**,
/// `diag(rsc) S diag(csc) = L U`. Without pivoting the backward error is bounded by
/// `γ_s ‖|L||U|‖` (Higham, *Accuracy and Stability of Numerical Algorithms*, thm. 9.3), so a
/// lane is accepted only when `max|L| · max|U| ≤` [`MAX_GROWTH`] (the bound [`Lu`] accepts
/// for partial pivoting, whose `|L| ≤ 1`), its pivots are above [`MIN_PIVOT`] of its largest
/// and everything is finite; a refused lane is solved again by the pivoted [`Lu`].
#[derive(Debug, Clone)]
struct Lanes {
    s: usize,
    re: Vec<V>,
    im: Vec<V>,
    rsc: Vec<V>,
    csc: Vec<V>,
}

impl Lanes {
    fn new(s: usize) -> Self {
        Lanes {
            s,
            re: vec![[0.0; LANES]; s * s],
            im: vec![[0.0; LANES]; s * s],
            rsc: vec![[0.0; LANES]; s],
            csc: vec![[0.0; LANES]; s],
        }
    }

    /// Lane `l` holds the identity (an unused lane).
    fn identity(&mut self, l: usize) {
        let s = self.s;
        for j in 0..s {
            for i in 0..s {
                self.re[i + j * s][l] = if i == j { 1.0 } else { 0.0 };
                self.im[i + j * s][l] = 0.0;
            }
        }
    }

    /// Equilibrates and factors every lane in place; per lane whether it is accepted.
    ///
    /// Every lane operation reads whole lane arrays into values and writes them back
    /// ([`msub`], [`vmax`]): the compiler cannot tell the real and imaginary arrays apart,
    /// and with loads after stores it would not vectorise across the lanes.
    #[inline(always)]
    fn factor(&mut self) -> [bool; LANES] {
        let s = self.s;
        let (re, im) = (&mut self.re, &mut self.im);
        let mut good = [true; LANES];
        // Row scales: 1/max_j |S_ij|.
        let mut rs = vec![[0.0; LANES]; s];
        for j in 0..s {
            for (i, r) in rs.iter_mut().enumerate() {
                *r = vmax(*r, abs2(re[i + j * s], im[i + j * s]));
            }
        }
        for (r, out) in rs.iter_mut().zip(self.rsc.iter_mut()) {
            let mut v = [0.0; LANES];
            for l in 0..LANES {
                good[l] &= r[l] > 0.0 && r[l].is_finite();
                v[l] = 1.0 / r[l].sqrt();
            }
            *r = v;
            *out = v;
        }
        // Column scales: 1/max_i |rsc_i S_ij|, then the scaling.
        for j in 0..s {
            let mut m = [0.0; LANES];
            for (i, r) in rs.iter().enumerate() {
                let a = abs2(re[i + j * s], im[i + j * s]);
                let mut v = [0.0; LANES];
                for l in 0..LANES {
                    v[l] = a[l] * (r[l] * r[l]);
                }
                m = vmax(m, v);
            }
            let mut c = [0.0; LANES];
            for l in 0..LANES {
                good[l] &= m[l] > 0.0 && m[l].is_finite();
                c[l] = 1.0 / m[l].sqrt();
            }
            self.csc[j] = c;
            for (i, r) in rs.iter().enumerate() {
                let (a, b) = (re[i + j * s], im[i + j * s]);
                let (mut x, mut y) = ([0.0; LANES], [0.0; LANES]);
                for l in 0..LANES {
                    let f = r[l] * c[l];
                    x[l] = a[l] * f;
                    y[l] = b[l] * f;
                }
                re[i + j * s] = x;
                im[i + j * s] = y;
            }
        }
        let mut pmax = [0.0_f64; LANES];
        let mut pmin = [f64::INFINITY; LANES];
        let mut lmax = [0.0_f64; LANES];
        let mut umax = [0.0_f64; LANES];
        for k in 0..s {
            let kk = k + k * s;
            let (pr, pi) = (re[kk], im[kk]);
            let a2 = abs2(pr, pi);
            pmax = vmax(pmax, a2);
            let (mut ir, mut ii) = ([0.0; LANES], [0.0; LANES]);
            for l in 0..LANES {
                pmin[l] = if a2[l] < pmin[l] { a2[l] } else { pmin[l] };
                ir[l] = pr[l] / a2[l];
                ii[l] = -pi[l] / a2[l];
            }
            for i in k + 1..s {
                let (x, y) = (re[i + k * s], im[i + k * s]);
                let (mut a, mut b) = ([0.0; LANES], [0.0; LANES]);
                for l in 0..LANES {
                    a[l] = x[l] * ir[l] - y[l] * ii[l];
                    b[l] = x[l] * ii[l] + y[l] * ir[l];
                }
                lmax = vmax(lmax, abs2(a, b));
                re[i + k * s] = a;
                im[i + k * s] = b;
            }
            for j in k + 1..s {
                let (fr, fi) = (re[k + j * s], im[k + j * s]);
                umax = vmax(umax, abs2(fr, fi));
                if fr.iter().chain(fi.iter()).all(|&v| v == 0.0) {
                    // Nothing to subtract in any lane (the R rows are sparse in the group
                    // columns: most of the first |R| steps' work).
                    continue;
                }
                for i in k + 1..s {
                    let (a, b) = msub(
                        re[i + j * s],
                        im[i + j * s],
                        re[i + k * s],
                        im[i + k * s],
                        fr,
                        fi,
                    );
                    re[i + j * s] = a;
                    im[i + j * s] = b;
                }
            }
        }
        for l in 0..LANES {
            // Squared magnitudes: the pivots' ratio and the growth bound squared.
            let u2 = if umax[l] > pmax[l] { umax[l] } else { pmax[l] };
            let l2 = if lmax[l] > 1.0 { lmax[l] } else { 1.0 };
            good[l] &= pmin[l] > (MIN_PIVOT * MIN_PIVOT) * pmax[l]
                && l2 * u2 <= MAX_GROWTH * MAX_GROWTH
                && (l2 * u2).is_finite();
        }
        good
    }

    /// Solves every lane with its factor: `x ← S⁻¹ x` (`xr`, `xi`: `s` lane values each).
    #[inline(always)]
    fn solve(&self, xr: &mut [V], xi: &mut [V]) {
        let s = self.s;
        let (re, im) = (&self.re, &self.im);
        for i in 0..s {
            let (r, a, b) = (self.rsc[i], xr[i], xi[i]);
            let (mut x, mut y) = ([0.0; LANES], [0.0; LANES]);
            for l in 0..LANES {
                x[l] = a[l] * r[l];
                y[l] = b[l] * r[l];
            }
            xr[i] = x;
            xi[i] = y;
        }
        for k in 0..s {
            let (kr, ki) = (xr[k], xi[k]);
            for i in k + 1..s {
                let (a, b) = msub(xr[i], xi[i], re[i + k * s], im[i + k * s], kr, ki);
                xr[i] = a;
                xi[i] = b;
            }
        }
        for k in (0..s).rev() {
            let (a, b) = (re[k + k * s], im[k + k * s]);
            let (xk, yk) = (xr[k], xi[k]);
            let (mut kr, mut ki) = ([0.0; LANES], [0.0; LANES]);
            for l in 0..LANES {
                let d = a[l] * a[l] + b[l] * b[l];
                kr[l] = (xk[l] * a[l] + yk[l] * b[l]) / d;
                ki[l] = (yk[l] * a[l] - xk[l] * b[l]) / d;
            }
            xr[k] = kr;
            xi[k] = ki;
            for i in 0..k {
                let (a, b) = msub(xr[i], xi[i], re[i + k * s], im[i + k * s], kr, ki);
                xr[i] = a;
                xi[i] = b;
            }
        }
        for i in 0..s {
            let (c, a, b) = (self.csc[i], xr[i], xi[i]);
            let (mut x, mut y) = ([0.0; LANES], [0.0; LANES]);
            for l in 0..LANES {
                x[l] = a[l] * c[l];
                y[l] = b[l] * c[l];
            }
            xr[i] = x;
            xi[i] = y;
        }
    }
}

/// A complex value per lane: real and imaginary parts as lane arrays. Every operation is
/// the scalar `C64` operation lane by lane (the same products and sums in the same order).
#[derive(Debug, Clone, Copy)]
struct Z8 {
    re: V,
    im: V,
}

impl Z8 {
    const ZERO: Z8 = Z8 {
        re: [0.0; LANES],
        im: [0.0; LANES],
    };

    /// The real value `v` in every lane.
    #[inline(always)]
    fn real(v: f64) -> Z8 {
        Z8 {
            re: [v; LANES],
            im: [0.0; LANES],
        }
    }

    #[inline(always)]
    fn add(self, o: Z8) -> Z8 {
        let mut z = Z8::ZERO;
        for l in 0..LANES {
            z.re[l] = self.re[l] + o.re[l];
            z.im[l] = self.im[l] + o.im[l];
        }
        z
    }

    #[inline(always)]
    fn sub(self, o: Z8) -> Z8 {
        let mut z = Z8::ZERO;
        for l in 0..LANES {
            z.re[l] = self.re[l] - o.re[l];
            z.im[l] = self.im[l] - o.im[l];
        }
        z
    }

    /// The complex product, `(a + ib)(c + id) = (ac − bd) + i(ad + bc)` as `C64`'s.
    #[inline(always)]
    fn mul(self, o: Z8) -> Z8 {
        let mut z = Z8::ZERO;
        for l in 0..LANES {
            z.re[l] = self.re[l] * o.re[l] - self.im[l] * o.im[l];
            z.im[l] = self.re[l] * o.im[l] + self.im[l] * o.re[l];
        }
        z
    }

    /// Times a real number.
    #[inline(always)]
    fn scale(self, f: f64) -> Z8 {
        let mut z = Z8::ZERO;
        for l in 0..LANES {
            z.re[l] = self.re[l] * f;
            z.im[l] = self.im[l] * f;
        }
        z
    }

    /// Zero in every lane (either sign).
    #[inline(always)]
    fn is_zero(&self) -> bool {
        self.re.iter().chain(self.im.iter()).all(|&v| v == 0.0)
    }
}

/// The lane path's per-group buffers (see [`ComponentPlan::system_lanes`]).
struct LaneScratch {
    /// `G` (ng × ng) and the right-hand sides `A_Qᵀ D⁻¹ b` (`[slot * ng + g]`).
    gm: Vec<Z8>,
    rhs: Vec<Z8>,
    /// The points' `W`, `X`, `T_uu` values on their patterns and the clusters' `F`.
    w: Vec<Z8>,
    x: Vec<Z8>,
    t: Vec<Z8>,
    cf: Vec<Z8>,
    /// `u = Bᵀ x_R`, `V = W y + X u`, `A_Q V` and the full solution.
    uv: Vec<Z8>,
    vg: Vec<Z8>,
    acc: Vec<Z8>,
    xfull: Vec<Z8>,
}

impl LaneScratch {
    fn new(plan: &ComponentPlan, ns: usize) -> Self {
        let ng = plan.groups.len();
        let flen = plan
            .sec
            .clusters
            .last()
            .map_or(0, |c| c.foff + c.coords.len() * c.groups.len());
        let z = |n: usize| vec![Z8::ZERO; n];
        LaneScratch {
            gm: z(ng * ng),
            rhs: z(ns * ng),
            w: z(plan.sec.wpat.len()),
            x: z(plan.sec.xpat.len()),
            t: z(plan.sec.tpat.len()),
            cf: z(flen),
            uv: z(plan.sec.ucombos.len()),
            vg: z(ng),
            acc: z(plan.q.len()),
            xfull: z(plan.n),
        }
    }
}

/// `a − b·c` lane by lane (complex, split parts), by four fused multiply-adds:
/// `Re = (−b_r)c_r + (b_i c_i + a_r)`, `Im = (−b_r)c_i + ((−b_i)c_r + a_i)`, each rounded once
/// per `mul_add` (explicit `mul_add`, never a contraction the compiler chooses, so every
/// dispatch target computes the same bits; without hardware FMA it is the exact software one).
#[inline(always)]
fn msub(ar: V, ai: V, br: V, bi: V, cr: V, ci: V) -> (V, V) {
    let (mut r, mut i) = ([0.0; LANES], [0.0; LANES]);
    for l in 0..LANES {
        r[l] = (-br[l]).mul_add(cr[l], bi[l].mul_add(ci[l], ar[l]));
        i[l] = (-br[l]).mul_add(ci[l], (-bi[l]).mul_add(cr[l], ai[l]));
    }
    (r, i)
}

/// `|z|²` lane by lane.
#[inline(always)]
fn abs2(re: V, im: V) -> V {
    let mut v = [0.0; LANES];
    for l in 0..LANES {
        v[l] = re[l] * re[l] + im[l] * im[l];
    }
    v
}

/// The larger lane by lane (`a` where `b` is NaN: a NaN entry fails the finiteness checks
/// later).
#[inline(always)]
fn vmax(a: V, b: V) -> V {
    let mut v = [0.0; LANES];
    for l in 0..LANES {
        v[l] = if b[l] > a[l] { b[l] } else { a[l] };
    }
    v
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frf::direct::Row;
    use crate::system::{Input, Output, Quantity};

    thread_local! {
        /// Lanes refused by [`Lanes::factor`]'s guard on this thread.
        pub(super) static LANE_REFUSED: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
    }

    /// The direct plan and the component plan of every output of input 0 (serial).
    fn plans(lm: &LinearModel) -> (DirectPlan, ComponentPlan) {
        let r = lm.reduce().unwrap();
        let channels = r.outputs.iter().map(|o| (0, Row::of(o))).collect();
        let direct = DirectPlan::new(&r, &[0], channels);
        let comp = ComponentPlan::new(lm, &direct, false).unwrap();
        (direct, comp)
    }

    /// A free-free core of three coordinates and 20 modal coordinates (every fourth
    /// undamped), coupled by two springs dense in the modal coordinates.
    fn model() -> LinearModel {
        let mut lm = LinearModel::new();
        let c: Vec<usize> = (0..3).map(|i| lm.coordinate(&format!("c{i}"))).collect();
        let q: Vec<usize> = (0..20).map(|j| lm.coordinate(&format!("q{j}"))).collect();
        let add = |lm: &mut LinearModel, name: String, kind, on| {
            lm.add(Element::new(&name, kind, on)).unwrap();
        };
        for i in 0..3 {
            add(
                &mut lm,
                format!("m{i}"),
                ElementKind::Inertia(10.0 + i as f64),
                vec![(c[i], 1.0)],
            );
        }
        add(
            &mut lm,
            "k01".into(),
            ElementKind::Spring(1e5),
            vec![(c[0], 1.0), (c[1], -1.0)],
        );
        add(
            &mut lm,
            "c12".into(),
            ElementKind::Damper(20.0),
            vec![(c[1], 1.0), (c[2], -1.0)],
        );
        for j in 0..20 {
            let w = std::f64::consts::TAU * (10.0 + 37.0 * j as f64);
            add(
                &mut lm,
                format!("mq{j}"),
                ElementKind::Inertia(1.0),
                vec![(q[j], 1.0)],
            );
            add(
                &mut lm,
                format!("kq{j}"),
                ElementKind::Spring(w * w),
                vec![(q[j], 1.0)],
            );
            if j % 4 != 0 {
                add(
                    &mut lm,
                    format!("cq{j}"),
                    ElementKind::Damper(0.04 * w),
                    vec![(q[j], 1.0)],
                );
            }
        }
        for (g, core) in [(0, c[0]), (1, c[2])] {
            let mut on = vec![(core, 1.0)];
            for j in 0..20 {
                on.push((q[j], 0.05 * (((g * 20 + j) * 7919 % 13) as f64 - 6.0)));
            }
            add(
                &mut lm,
                format!("kc{g}"),
                ElementKind::Spring(2e5),
                on.clone(),
            );
            add(&mut lm, format!("cc{g}"), ElementKind::Damper(30.0), on);
        }
        lm.add_input(Input {
            name: "f".into(),
            on: vec![(c[0], 1.0), (q[3], 0.5)],
        })
        .unwrap();
        for (i, &k) in [c[0], c[2], q[0], q[7]].iter().enumerate() {
            lm.add_output(Output::of(
                format!("y{i}"),
                "m/N",
                Quantity::Displacement,
                vec![(k, 1.0)],
            ))
            .unwrap();
        }
        lm
    }

    #[test]
    fn the_residual_check_accepts_the_solution_and_refuses_a_corrupted_one() {
        let (direct, comp) = plans(&model());
        assert!(comp.check(&direct).is_ok());
        for w in comp.check_omegas() {
            let (ok, eta, out) = comp.backward_error(&direct, w, |_| {});
            assert!(
                ok && eta <= CHECK_ETA && out <= CHECK_ETA,
                "{eta:e} {out:e}"
            );
            // One coordinate of the solution off by 1e-8 of the solution's size: the residual
            // sees it (a solution wrong in one eliminated coordinate, as a wrong D_Q would
            // make it).
            let (_, bad, _) = comp.backward_error(&direct, w, |xs| {
                let big = xs[0].iter().map(|v| v.norm()).fold(0.0, f64::max);
                xs[0][10] += C64::new(1e-8 * big, 0.0);
            });
            assert!(bad > 1e3 * CHECK_ETA, "{bad:e}");
        }
    }

    /// The check's figures against the textbook formulas on the solution it checks: dense
    /// loops over every entry with `hypot` (`Complex::norm`), the residual and the row sums
    /// in separate passes. η to 1e-13 relative (the fused pass takes |Z_ij| as √(re² + im²),
    /// within 2 ulp of `hypot`, and sums the same terms in the same order otherwise), the
    /// output difference to 1e-15 (the same terms; the skipped ones are zeros). A solution
    /// with a NaN in a coordinate no channel row touches is refused.
    #[test]
    fn the_check_equals_the_textbook_backward_error() {
        let (direct, comp) = plans(&model());
        let n = direct.n;
        for w in comp.check_omegas() {
            let seen = std::sync::Mutex::new(Vec::new());
            let (ok, eta, out) = comp.backward_error(&direct, w, |xs| {
                *seen.lock().unwrap() = xs.to_vec();
            });
            assert!(ok);
            let xs = seen.into_inner().unwrap();
            let w2 = w * w;
            let z = |i: usize, j: usize| {
                let idx = i + j * n;
                C64::new(direct.k[idx] - w2 * direct.m[idx], w * direct.c[idx])
            };
            let d: Vec<f64> = (0..n).map(|i| 1.0 / z(i, i).norm().sqrt()).collect();
            let znorm = (0..n)
                .map(|i| (0..n).map(|j| z(i, j).norm() * d[i] * d[j]).sum::<f64>())
                .fold(0.0, f64::max);
            let (x, b) = (&xs[0], &direct.inputs[0]);
            // r_i = −b_i + Σ_j Z_ij x_j in this order (a residual is rounding noise: only
            // the same order of summation gives the same figure).
            let rn = (0..n)
                .map(|i| {
                    let mut r = C64::new(-b[i], 0.0);
                    for j in 0..n {
                        r += z(i, j) * x[j];
                    }
                    r.norm() * d[i]
                })
                .fold(0.0, f64::max);
            let xn = (0..n).map(|i| x[i].norm() / d[i]).fold(0.0, f64::max);
            let bn = (0..n).map(|i| b[i].abs() * d[i]).fold(0.0, f64::max);
            let eta_ref = rn / (znorm * xn + bn);
            assert!(
                (eta - eta_ref).abs() <= 1e-13 * eta_ref,
                "{eta:e} {eta_ref:e}"
            );
            let mut out_ref = 0.0_f64;
            let mut h = vec![C64::new(0.0, 0.0); direct.channels.len()];
            comp.eval_block(&[w], &mut h, None);
            for (ch, (_, row)) in direct.channels.iter().enumerate() {
                let t: Vec<C64> = (0..n)
                    .map(|k| C64::new(row.d[k] - w2 * row.a[k], w * row.v[k]) * x[k])
                    .collect();
                let y: C64 = t.iter().sum();
                let size: f64 = t.iter().map(|t| t.norm()).sum();
                let e = (h[ch] - y).norm();
                out_ref = out_ref.max(if e == 0.0 { 0.0 } else { e / size });
            }
            // h from a second evaluation of the same point (the same code: the same value).
            assert!((out - out_ref).abs() <= 1e-15, "{out:e} {out_ref:e}");
            // q5 is observed by no channel: a NaN there is still refused.
            let (_, eta_nan, out_nan) = comp.backward_error(&direct, w, |xs| {
                xs[0][8] = C64::new(f64::NAN, 0.0);
            });
            assert!(
                eta_nan > CHECK_ETA || out_nan > CHECK_ETA,
                "{eta_nan} {out_nan}"
            );
        }
    }

    /// The lanes (unpivoted, vectorised) against the pivoted LU point by point, on the model
    /// above and on the n = 200 benchmark gearbox (1000 frequencies, 1 … 2000 Hz as the
    /// benchmark): the same system solved two backward-stable ways (growth-guarded), to 1e-11
    /// of each channel's size; the lanes must refuse fewer than 1 % of the points.
    #[test]
    fn lanes_agree_with_the_pivoted_lu() {
        let src = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../bench/models/n200.toml"
        ))
        .unwrap();
        let gearbox = crate::config::Model::from_toml(&src).unwrap().linear;
        for (lm, np) in [(model(), 400), (gearbox, 1000)] {
            let (_, lane) = plans(&lm);
            let mut piv = lane.clone();
            piv.lanes = false;
            let omega: Vec<f64> = (0..np)
                .map(|k| std::f64::consts::TAU * (1.0 + 1999.0 * k as f64 / (np - 1) as f64))
                .collect();
            let nch = lane.channels.len();
            let run = |c: &ComponentPlan| {
                let zero = std::mem::MaybeUninit::new(C64::new(0.0, 0.0));
                let mut out = vec![vec![zero; np]; nch];
                let mut refused = Vec::new();
                let mut slices: Vec<Uninit<'_>> = out.iter_mut().map(|v| &mut v[..]).collect();
                assert_eq!(c.eval_chunk(&omega, &mut slices, &mut refused), None);
                // SAFETY: every element was initialised above (and only overwritten since).
                let out: Vec<Vec<C64>> = out
                    .into_iter()
                    .map(|v| v.into_iter().map(|x| unsafe { x.assume_init() }).collect())
                    .collect();
                (out, refused)
            };
            LANE_REFUSED.with(|c| c.set(0));
            let (a, ra) = run(&lane);
            let lane_refused = LANE_REFUSED.with(|c| c.get());
            let (b, rb) = run(&piv);
            assert_eq!(ra, rb);
            assert!(
                lane_refused * 100 < np,
                "{lane_refused} of {np} lanes refused"
            );
            for (ca, cb) in a.iter().zip(&b) {
                let scale = cb.iter().map(|v| v.norm()).fold(0.0, f64::max);
                for (p, (x, y)) in ca.iter().zip(cb).enumerate() {
                    if ra.contains(&p) {
                        continue;
                    }
                    assert!((x - y).norm() <= 1e-11 * scale, "{p}: {x} {y} ({scale:e})");
                }
            }
        }
    }
}
