//! The small-system path (reduced size n ≤ 8, the paper's rigs have 3–6): an unpivoted
//! complex-symmetric LDLᵀ of `Z = K − ω²M + iωC`, [`LANES`] frequencies at a time in a
//! structure-of-arrays layout (each scalar of the algorithm is a `[f64; LANES]`, one lane per
//! frequency), which the compiler vectorises; fixed-size stack arrays, no allocation (beyond
//! one per chunk of frequencies for the ω's, and one for more than 8 channels).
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
//! n = 3: 28 + 68 + 33 + 42 + 57 = **228 flops and 3 divisions per point**; the complex
//! multiply–subtracts of the updates and substitutions, the dot product and `k − ω²m` are
//! fused (`mul_add`: an FMA is correctly rounded, so the result is the same bit for bit on
//! every instruction set — with FMA hardware or through libm's `fma` on the baseline); each
//! further channel on the same input adds 11n + 8S (57 at n = 3).
//!
//! **Speed** (measured; `frf_speed` / `workloads`, and BENCHMARKS.md): the loop over blocks
//! runs inside pulp's instruction-set dispatch (so the kernel is compiled for AVX-512 where
//! available: a closure would be compiled for the baseline and merely called), and
//! [`LANES`] = 16 frequencies per block (two AVX-512 registers per scalar of the algorithm):
//! the three pivots' reciprocals are a dependent chain of divisions, and two independent
//! registers per operation hide their latency (in one process, one thread, per CPU-second:
//! 16 lanes ~1.5× 8 lanes, FMA another ~1.2×; together ~1.8× the unfused 8-lane kernel).

use std::mem::MaybeUninit;

use super::direct::Row;
use super::{write_slice, Uninit, C64};

/// Frequencies evaluated together (two AVX-512 registers of 8 doubles per scalar).
pub(crate) const LANES: usize = 16;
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

    /// Evaluates every frequency of `omega` (rad/s) into `out[ch][p]` (each slice at least
    /// `omega.len()` long), [`LANES`] at a time, inside one instruction-set dispatch (so the
    /// kernel is inlined into the loop over blocks with its size known); the indices of the
    /// points the guard refused are appended to `refused` (their `out` values are meaningless
    /// and must be recomputed by the direct path). Every element `out[ch][..omega.len()]` is
    /// written (the output may be uninitialised).
    pub fn eval_chunk(&self, omega: &[f64], out: &mut [Uninit<'_>], refused: &mut Vec<usize>) {
        debug_assert!(out.len() == self.channels.len());
        debug_assert!(out.iter().all(|o| o.len() >= omega.len()));
        let op = Chunk {
            p: self,
            omega,
            out,
            refused,
        };
        // The op's `with_simd` is `#[inline(always)]` down to the kernel, so the whole loop is
        // compiled inside pulp's target-feature function (AVX-512 / AVX2 / baseline). A
        // closure would not do: its body is a separate function, compiled for the baseline
        // instruction set, that the dispatch merely calls.
        pulp::Arch::new().dispatch(op);
    }
}

/// One chunk's evaluation as a pulp operation (see [`SmallPlan::eval_chunk`]).
struct Chunk<'a, 'b, 'c> {
    p: &'a SmallPlan,
    omega: &'a [f64],
    out: &'b mut [Uninit<'c>],
    refused: &'b mut Vec<usize>,
}

impl pulp::WithSimd for Chunk<'_, '_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Chunk {
            p,
            omega,
            out,
            refused,
        } = self;
        match p.n {
            1 => chunk::<1>(p, omega, out, refused),
            2 => chunk::<2>(p, omega, out, refused),
            3 => chunk::<3>(p, omega, out, refused),
            4 => chunk::<4>(p, omega, out, refused),
            5 => chunk::<5>(p, omega, out, refused),
            6 => chunk::<6>(p, omega, out, refused),
            7 => chunk::<7>(p, omega, out, refused),
            _ => chunk::<8>(p, omega, out, refused),
        }
    }
}

/// The loop over blocks of [`LANES`] frequencies (inlined into the dispatch's target-feature
/// context): full blocks store straight into the output, the tail block through a buffer.
#[inline(always)]
fn chunk<const N: usize>(
    p: &SmallPlan,
    omega: &[f64],
    out: &mut [Uninit<'_>],
    refused: &mut Vec<usize>,
) {
    let nch = p.channels.len();
    let mut hb = [[C64::new(0.0, 0.0); LANES]; MAX_CHANNELS_INLINE];
    let mut heap: Vec<[C64; LANES]> = Vec::new();
    if nch > MAX_CHANNELS_INLINE {
        heap.resize(nch, [C64::new(0.0, 0.0); LANES]);
    }
    for (b, wb) in omega.chunks(LANES).enumerate() {
        let p0 = b * LANES;
        // Pad with the last frequency: every lane then runs the same code on a valid point,
        // and a point's result does not depend on its neighbours.
        let mut w = [wb[wb.len() - 1]; LANES];
        w[..wb.len()].copy_from_slice(wb);
        let h = if nch > MAX_CHANNELS_INLINE {
            &mut heap[..]
        } else {
            &mut hb[..nch]
        };
        let bad = kernel::<N>(p, &w, h);
        if wb.len() == LANES {
            for (o, hc) in out.iter_mut().zip(h.iter()) {
                // A fixed-size store (no copy call).
                let o = o[p0..]
                    .first_chunk_mut::<LANES>()
                    .expect("a full block fits the output");
                for (d, &v) in o.iter_mut().zip(hc) {
                    d.write(v);
                }
            }
        } else {
            for (o, hc) in out.iter_mut().zip(h.iter()) {
                write_slice(&mut o[p0..p0 + wb.len()], &hc[..wb.len()]);
            }
        }
        if bad != 0 {
            for l in 0..wb.len() {
                if bad & (1 << l) != 0 {
                    refused.push(p0 + l);
                }
            }
        }
    }
}

/// Channels whose block results live on the stack in [`chunk`] (more go to one allocation).
const MAX_CHANNELS_INLINE: usize = 8;

/// One block of LANES frequencies for a reduced size N: `h[ch][lane]`; returns the mask of
/// refused lanes (bit l: lane l). Every operation is a loop over the
/// lanes (same code per lane, so a point's value never depends on its block); `mul_add` is
/// exact-rounded, so the result is the same bit for bit whatever the instruction set.
#[inline(always)]
fn kernel<const N: usize>(p: &SmallPlan, w: &V, h: &mut [[C64; LANES]]) -> u32 {
    let zero = [0.0; LANES];
    let mut w2 = zero;
    for l in 0..LANES {
        w2[l] = w[l] * w[l];
    }
    // s[i][j] (i ≥ j): Z, then the factor's s_ij = L_ij d_j; s[j][i] (i > j): L_ij, once
    // computed (one array, no separate L: less stack and no zero fill); inv_*: 1/d_j. Every
    // entry is written here (the upper triangle with Z's symmetric entries, overwritten by L
    // before it is read), so the arrays are not zero-filled first (a zero fill of N² lanes
    // was a `memset` call per block: 7 % of a 3-coordinate sweep).
    let mut sr_s = [[MaybeUninit::<V>::uninit(); N]; N];
    let mut si_s = [[MaybeUninit::<V>::uninit(); N]; N];
    for j in 0..N {
        for i in 0..N {
            let t = tri(N, i.max(j), i.min(j));
            let (k, m, c) = (p.k[t], p.m[t], p.c[t]);
            let (mut zr, mut zi) = (zero, zero);
            for l in 0..LANES {
                zr[l] = (-w2[l]).mul_add(m, k);
                zi[l] = w[l] * c;
            }
            sr_s[i][j].write(zr);
            si_s[i][j].write(zi);
        }
    }
    // SAFETY: every entry (i, j) of both arrays was written just above; `MaybeUninit<V>` has
    // the layout of `V`, so the arrays are `[[V; N]; N]`.
    let sr = unsafe { &mut *(&mut sr_s as *mut [[MaybeUninit<V>; N]; N]).cast::<[[V; N]; N]>() };
    let si = unsafe { &mut *(&mut si_s as *mut [[MaybeUninit<V>; N]; N]).cast::<[[V; N]; N]>() };
    let mut z2 = [zero; N];
    for i in 0..N {
        for l in 0..LANES {
            z2[i][l] = sr[i][i][l] * sr[i][i][l] + si[i][i][l] * si[i][i][l];
        }
    }
    let mut ir = [zero; N];
    let mut ii = [zero; N];
    let mut bad = zero;
    for j in 0..N {
        for i in j..N {
            for k in 0..j {
                for l in 0..LANES {
                    let (ar, ai) = (sr[i][k][l], si[i][k][l]);
                    let (br, bi) = (sr[k][j][l], si[k][j][l]);
                    sr[i][j][l] = ai.mul_add(bi, (-ar).mul_add(br, sr[i][j][l]));
                    si[i][j][l] = (-ai).mul_add(br, (-ar).mul_add(bi, si[i][j][l]));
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
                sr[j][i][l] = ar * ir[j][l] - ai * ii[j][l];
                si[j][i][l] = ar * ii[j][l] + ai * ir[j][l];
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
                    let (ar, ai) = (sr[k][i][l], si[k][i][l]);
                    ur[i][l] = ai.mul_add(ui[k][l], (-ar).mul_add(ur[k][l], ur[i][l]));
                    ui[i][l] = (-ai).mul_add(ur[k][l], (-ar).mul_add(ui[k][l], ui[i][l]));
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
                        let (ar, ai) = (sr[k][i][l], si[k][i][l]);
                        gr[i][l] = ai.mul_add(gi[k][l], (-ar).mul_add(gr[k][l], gr[i][l]));
                        gi[i][l] = (-ai).mul_add(gr[k][l], (-ar).mul_add(gi[k][l], gi[i][l]));
                    }
                }
                for l in 0..LANES {
                    hr[l] = (-gi[i][l]).mul_add(ti[i][l], gr[i][l].mul_add(tr[i][l], hr[l]));
                    hi[l] = gi[i][l].mul_add(tr[i][l], gr[i][l].mul_add(ti[i][l], hi[l]));
                }
            }
            let out = &mut h[ch];
            for l in 0..LANES {
                out[l] = C64::new(hr[l], hi[l]);
                let fin = hr[l].is_finite() && hi[l].is_finite();
                bad[l] += if fin { 0.0 } else { 1.0 };
            }
        }
    }
    let mut mask = 0;
    for l in 0..LANES {
        mask |= u32::from(bad[l] != 0.0) << l;
    }
    mask
}
