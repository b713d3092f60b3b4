//! The small-system path (reduced size n ≤ 8, the paper's rigs have 3–6): an unpivoted
//! complex-symmetric LDLᵀ of `Z = K − ω²M + iωC`, [`LANES`] frequencies at a time in a
//! structure-of-arrays layout (each scalar of the algorithm is a `[f64; LANES]`, one lane per
//! frequency), which the compiler vectorises; fixed-size stack arrays, no allocation.
//!
//! Z is complex *symmetric* (`Zᵀ = Z`, not Hermitian), so `Z = L D Lᵀ` and for one output row
//! `y(ω) = d + iωv − ω²a` and one input column b
//!
//! ```text
//! h = yᵀ Z⁻¹ b = (L⁻¹ y)ᵀ D⁻¹ (L⁻¹ b)
//! ```
//!
//! two forward substitutions and a dot product; no inverse, no back substitution.
//!
//! **Guard.** Without pivoting the factorisation is backward stable when its growth is
//! bounded: the backward error is at most about `n ε ‖|L||D||Lᵀ|‖`. On the equilibrated
//! matrix `Z̃ = D_s Z D_s`, `D_s = diag(1/√|Z_ii|)` (the scaling [`super::direct::solve_at`]
//! uses) the factors are `L̃ = D_s L D_s⁻¹`, `d̃ = D_s² d`, so elimination itself does not
//! depend on that scaling and the guard is evaluated on the equilibrated quantities without
//! forming them: with `s_ik = L_ik d_k`,
//!
//! ```text
//! γ̃_ik = |d̃_k| |L̃_ik|² = |s_ik|² / (|d_k| |Z_ii|) ≤ τ = 100     (all i ≥ k)
//! |d̃_k| = |d_k| / |Z_kk| ≥ 1e-10
//! ```
//!
//! tested squared (no square roots, no divisions). A lane that fails either, or whose result is
//! not finite, is recomputed by the pivoted direct path ([`super::direct`]), which then also
//! decides singularity (`Error::SingularSystem`) exactly as the reference does. With γ ≤ 100
//! the backward error is within about 100 n ε of Z's size, so away from a singular point the
//! result agrees with the pivoted reference to `~1e-13·κ(Z̃)`.
//!
//! **Work per point** (real flops counted from the code below; one input, one output row;
//! `T = n(n+1)/2` entries of the triangle, `S = n(n−1)/2` below the diagonal,
//! `P = Σ_j j(n−j) = (n³ − n)/6` inner updates):
//!
//! | step | flops |
//! |---|---|
//! | ω², Z (`k − ω²m`, `ωc`), `|Z_ii|²` | 1 + 3T + 3n |
//! | factor: updates, pivots' reciprocals, `L = s·d⁻¹` | 8P + 6n + 6S (+ n divisions) |
//! | guard: pivot bounds, growth per entry | 4n + 7S |
//! | input: `u = L⁻¹b`, `t = D⁻¹u` | 8S + 6n |
//! | output: `y(ω)`, `g = L⁻¹y`, `h = gᵀt` | 3n + 8S + 8n |
//!
//! n = 3: 28 + 68 + 33 + 42 + 57 = **228 flops and 3 divisions per point** (no FMA: the
//! kernel avoids `mul_add` so its result is the same on every instruction set); each further
//! channel on the same input adds 11n + 8S (57 at n = 3).

use super::direct::Row;
use super::C64;

/// Frequencies evaluated together (AVX-512 holds 8 doubles).
pub(crate) const LANES: usize = 8;
/// Largest reduced size handled here.
pub(crate) const MAX_N: usize = 8;

/// Growth bound τ of the guard (squared in the test).
const TAU2: f64 = 1e4;
/// Smallest equilibrated pivot |d̃| (squared in the test).
const MIN_PIVOT2: f64 = 1e-20;

type V = [f64; LANES];

/// The lower triangles of K, M, C (packed by columns) and the channels' rows.
#[derive(Debug, Clone)]
pub(crate) struct SmallPlan {
    n: usize,
    k: Vec<f64>,
    m: Vec<f64>,
    c: Vec<f64>,
    /// Distinct input columns.
    inputs: Vec<Vec<f64>>,
    /// Per channel: input slot, output row.
    channels: Vec<(usize, Row)>,
}

/// Packed index of (i, j), i ≥ j, lower triangle by columns.
#[inline(always)]
fn tri(n: usize, i: usize, j: usize) -> usize {
    j * n - j * (j + 1) / 2 + i
}

impl SmallPlan {
    pub fn new(
        n: usize,
        k: &[f64],
        m: &[f64],
        c: &[f64],
        inputs: Vec<Vec<f64>>,
        channels: Vec<(usize, Row)>,
    ) -> Self {
        assert!((1..=MAX_N).contains(&n));
        let pack = |a: &[f64]| {
            let mut p = vec![0.0; n * (n + 1) / 2];
            for j in 0..n {
                for i in j..n {
                    // The reduced matrices are symmetrised; average anyway.
                    p[tri(n, i, j)] = 0.5 * (a[i + j * n] + a[j + i * n]);
                }
            }
            p
        };
        SmallPlan {
            n,
            k: pack(k),
            m: pack(m),
            c: pack(c),
            inputs,
            channels,
        }
    }

    /// Evaluates `omega.len()` (≤ [`LANES`]) frequencies: `h[ch * LANES + lane]`; returns a
    /// mask of lanes the guard refused (to be recomputed by the direct path).
    pub fn eval_block(&self, omega: &[f64], h: &mut [C64]) -> [bool; LANES] {
        debug_assert!(!omega.is_empty() && omega.len() <= LANES);
        // Pad with the last frequency: every lane then runs the same code on a valid point,
        // and a point's result does not depend on its neighbours.
        let mut w = [omega[omega.len() - 1]; LANES];
        w[..omega.len()].copy_from_slice(omega);
        let arch = pulp::Arch::new();
        match self.n {
            1 => arch.dispatch(|| kernel::<1>(self, &w, h)),
            2 => arch.dispatch(|| kernel::<2>(self, &w, h)),
            3 => arch.dispatch(|| kernel::<3>(self, &w, h)),
            4 => arch.dispatch(|| kernel::<4>(self, &w, h)),
            5 => arch.dispatch(|| kernel::<5>(self, &w, h)),
            6 => arch.dispatch(|| kernel::<6>(self, &w, h)),
            7 => arch.dispatch(|| kernel::<7>(self, &w, h)),
            _ => arch.dispatch(|| kernel::<8>(self, &w, h)),
        }
    }
}

/// One block of LANES frequencies for a reduced size N. Every operation is a loop over the
/// lanes (same code per lane, so a point's value never depends on its block), no `mul_add`
/// (the result is the same bit for bit whatever the instruction set).
#[inline(always)]
fn kernel<const N: usize>(p: &SmallPlan, w: &V, h: &mut [C64]) -> [bool; LANES] {
    let zero = [0.0; LANES];
    let mut w2 = zero;
    for l in 0..LANES {
        w2[l] = w[l] * w[l];
    }
    // s[i][j] (i ≥ j): Z, then the factor's s_ij = L_ij d_j; l_*: L_ij; inv_*: 1/d_j.
    let mut sr = [[zero; N]; N];
    let mut si = [[zero; N]; N];
    for j in 0..N {
        for i in j..N {
            let t = tri(N, i, j);
            let (k, m, c) = (p.k[t], p.m[t], p.c[t]);
            for l in 0..LANES {
                sr[i][j][l] = k - w2[l] * m;
                si[i][j][l] = w[l] * c;
            }
        }
    }
    let mut z2 = [zero; N];
    for i in 0..N {
        for l in 0..LANES {
            z2[i][l] = sr[i][i][l] * sr[i][i][l] + si[i][i][l] * si[i][i][l];
        }
    }
    let mut lr = [[zero; N]; N];
    let mut li = [[zero; N]; N];
    let mut ir = [zero; N];
    let mut ii = [zero; N];
    let mut bad = zero;
    for j in 0..N {
        for i in j..N {
            for k in 0..j {
                for l in 0..LANES {
                    let (ar, ai) = (sr[i][k][l], si[i][k][l]);
                    let (br, bi) = (lr[j][k][l], li[j][k][l]);
                    sr[i][j][l] -= ar * br - ai * bi;
                    si[i][j][l] -= ar * bi + ai * br;
                }
            }
        }
        let mut d2 = zero;
        for l in 0..LANES {
            let (dr, di) = (sr[j][j][l], si[j][j][l]);
            d2[l] = dr * dr + di * di;
            let q = 1.0 / d2[l];
            ir[j][l] = dr * q;
            ii[j][l] = -di * q;
            // |d̃_j| ≥ 1e-10 and |d̃_j| ≤ τ (the i = j case of the growth test); NaN fails.
            let ok = d2[l] >= MIN_PIVOT2 * z2[j][l] && d2[l] <= TAU2 * z2[j][l];
            bad[l] += if ok { 0.0 } else { 1.0 };
        }
        for i in j + 1..N {
            for l in 0..LANES {
                let (ar, ai) = (sr[i][j][l], si[i][j][l]);
                let s2 = ar * ar + ai * ai;
                let ok = s2 * s2 <= TAU2 * d2[l] * z2[i][l];
                bad[l] += if ok { 0.0 } else { 1.0 };
                lr[i][j][l] = ar * ir[j][l] - ai * ii[j][l];
                li[i][j][l] = ar * ii[j][l] + ai * ir[j][l];
            }
        }
    }
    for (slot, b) in p.inputs.iter().enumerate() {
        // u = L⁻¹ b, t = D⁻¹ u.
        let mut ur = [zero; N];
        let mut ui = [zero; N];
        for i in 0..N {
            for l in 0..LANES {
                ur[i][l] = b[i];
            }
            for k in 0..i {
                for l in 0..LANES {
                    let (ar, ai) = (lr[i][k][l], li[i][k][l]);
                    ur[i][l] -= ar * ur[k][l] - ai * ui[k][l];
                    ui[i][l] -= ar * ui[k][l] + ai * ur[k][l];
                }
            }
        }
        let mut tr = [zero; N];
        let mut ti = [zero; N];
        for i in 0..N {
            for l in 0..LANES {
                tr[i][l] = ur[i][l] * ir[i][l] - ui[i][l] * ii[i][l];
                ti[i][l] = ur[i][l] * ii[i][l] + ui[i][l] * ir[i][l];
            }
        }
        for (ch, (s, row)) in p.channels.iter().enumerate() {
            if *s != slot {
                continue;
            }
            // g = L⁻¹ y(ω), h = gᵀ t.
            let mut gr = [zero; N];
            let mut gi = [zero; N];
            let mut hr = zero;
            let mut hi = zero;
            for i in 0..N {
                for l in 0..LANES {
                    gr[i][l] = row.d[i] - w2[l] * row.a[i];
                    gi[i][l] = w[l] * row.v[i];
                }
                for k in 0..i {
                    for l in 0..LANES {
                        let (ar, ai) = (lr[i][k][l], li[i][k][l]);
                        gr[i][l] -= ar * gr[k][l] - ai * gi[k][l];
                        gi[i][l] -= ar * gi[k][l] + ai * gr[k][l];
                    }
                }
                for l in 0..LANES {
                    hr[l] += gr[i][l] * tr[i][l] - gi[i][l] * ti[i][l];
                    hi[l] += gr[i][l] * ti[i][l] + gi[i][l] * tr[i][l];
                }
            }
            let out = &mut h[ch * LANES..ch * LANES + LANES];
            for l in 0..LANES {
                out[l] = C64::new(hr[l], hi[l]);
                let fin = hr[l].is_finite() && hi[l].is_finite();
                bad[l] += if fin { 0.0 } else { 1.0 };
            }
        }
    }
    let mut mask = [false; LANES];
    for l in 0..LANES {
        mask[l] = bad[l] != 0.0;
    }
    mask
}
