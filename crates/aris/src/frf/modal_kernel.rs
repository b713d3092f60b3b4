//! The modal sum's evaluation kernel: eight frequencies at a time, real coefficients.
//!
//! Every modal form is written as `S_c(ω) = Σ_j g_{jc} b_j(ω)`: complex basis functions
//! `b_j` of the frequency (shared by every channel) times real coefficients `g_{jc}`, one
//! column `c` per requested channel (and part of it). For a pole-residue form
//! `D + Σ_k r_k/(iω − λ_k)` of a real system the poles come in conjugate pairs with
//! conjugate residues, and with `q(λ) = 1/(iω − λ)`, `r = a + ib`,
//!
//! ```text
//! r q(λ) + r̄ q(λ̄) = a u + b v,      u = q(λ) + q(λ̄),   v = i (q(λ) − q(λ̄)),
//! ```
//!
//! two basis functions per pair with real coefficients: 4 real multiply-adds per pole pair
//! and channel instead of 8 for the two complex ones (a pole without a conjugate partner, or
//! a real one, is `Re r · q + Im r · (i q)`). The proportional form's basis is
//! `q_k = 1/(ω_k² − ω² + iω d_k)` per undamped mode, its columns the displacement, velocity
//! and acceleration parts of each channel (times 1, iω, −ω²).
//!
//! **One real division per pair.** With `λ = α + iβ`,
//!
//! ```text
//! den = (iω − λ)(iω − λ̄) = (α² + β² − ω²) − 2iαω,   |den|² = m₁ m₂,
//! m₁ = α² + (β − ω)²,   m₂ = α² + (β + ω)²            (|iω − λ|², |iω − λ̄|²)
//! u = (2iω − 2α)/den = [−2α (α² + β² + ω²) + 2iω (β² − ω² − α²)] / (m₁ m₂)
//! v = −2β/den        = [−2β (α² + β² − ω²) − 4iαβω] / (m₁ m₂)
//! ```
//!
//! one reciprocal `1/(m₁m₂)` per pair and frequency instead of `1/m₁` and `1/m₂`. Rounding
//! near a pole (`ω ≈ β`, `m₁` small): `m₁`, `m₂` are sums of squares (relative error a few ε,
//! and `m₁m₂` is the exact `|den|²`, not `P² + Q²` of the rounded `P = α² + β² − ω²`, which
//! would lose `β/|iω − λ|` digits); `β² − ω²` is formed as `(β − ω)(β + ω)` in one FMA with
//! `± α²` added, so the two numerators' small parts carry an absolute error of order
//! `ε β |β − ω|`, i.e. a few ε of `|u|`, `|v|` — the same relative accuracy as the
//! two-division form (tested against it and the direct solve near a pole).
//!
//! **Layout and order.** The sum runs in structure-of-arrays lanes (8 frequencies per
//! register; the whole loop over a chunk's blocks inside one pulp dispatch, so it is compiled
//! for AVX-512 / AVX2 where available), twelve columns at a time: 24 independent accumulator
//! registers (re, im), one broadcast coefficient per column and basis function, each basis
//! load feeding 24 FMAs. Each value is the same sequential sum over `j` whatever the lane, the
//! block, the chunk or the grouping of columns, with `mul_add` throughout: an FMA is correctly
//! rounded (hardware FMA, or libm's `fma` on the baseline), so results are bit-identical
//! across chunkings, threads and instruction sets. The epilogue adds the feedthrough, the
//! velocity/acceleration parts and the split-off rigid-body part, refuses lanes near a pole
//! or not finite (the caller solves them directly), tracks each channel's largest `|H|²` (the
//! sweep check's scale) and writes straight into the caller's output. No allocation per
//! frequency (two small buffers per chunk).

use std::mem::MaybeUninit;

use super::{write_slice, Uninit};

/// Frequencies per block (lanes).
pub(crate) const LANES: usize = 8;
/// Columns summed together (24 accumulator registers); a remainder of 8 or 4 columns is
/// summed with fewer.
const COLS: usize = 12;
/// Columns are padded to a multiple of this with zero columns.
const COL_PAD: usize = 4;

type V = [f64; LANES];

/// What a coefficient column is multiplied by before it is added to its channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Part {
    /// 1.
    One,
    /// iω (a velocity part).
    IOmega,
    /// −ω² (an acceleration part).
    MinusOmega2,
}

/// The basis functions.
#[derive(Debug, Clone)]
pub(crate) enum Basis {
    /// Poles `α + iβ`: the first `npairs` are upper poles of conjugate pairs (basis `u`, `v`),
    /// the rest single poles (basis `q`, `iq`). Two basis functions each.
    Poles {
        /// Real parts.
        al: Vec<f64>,
        /// Imaginary parts.
        be: Vec<f64>,
        /// How many of them are pairs.
        npairs: usize,
    },
    /// Undamped modes, `q_k = 1/(ω_k² − ω² + iω d_k)`, one basis function each.
    Real {
        /// ω_k².
        w2: Vec<f64>,
        /// d_k.
        d: Vec<f64>,
    },
}

/// The coefficients and the channels they feed.
#[derive(Debug, Clone)]
pub(crate) struct Kernel {
    pub basis: Basis,
    /// Number of basis functions.
    nb: usize,
    /// Columns, padded to a multiple of [`COL_PAD`] with zero columns.
    ncol: usize,
    /// `g[j·ncol + c]`.
    g: Vec<f64>,
    /// Per real column: its channel and part.
    cols: Vec<(usize, Part)>,
    /// Per channel: the constant term (feedthrough).
    feed: Vec<f64>,
    /// A point closer than `near_rel·(|α| + |β|) + near_abs` to a pole (or
    /// `near_rel·(ω_k² + |ω| d_k) + near_abs` to a mode's `|z_k|`) is refused.
    near_rel: f64,
    near_abs: f64,
}

impl Kernel {
    /// A kernel from its basis, per-column coefficients `g[c][j]` with their channel and
    /// part, the feedthrough per channel, and the nearness limits.
    pub fn new(
        basis: Basis,
        columns: Vec<(usize, Part, Vec<f64>)>,
        feed: Vec<f64>,
        near_rel: f64,
        near_abs: f64,
    ) -> Self {
        let nb = match &basis {
            Basis::Poles { al, .. } => 2 * al.len(),
            Basis::Real { w2, .. } => w2.len(),
        };
        let ncol = columns.len().div_ceil(COL_PAD) * COL_PAD;
        let mut g = vec![0.0; nb * ncol];
        for (c, (_, _, gc)) in columns.iter().enumerate() {
            debug_assert_eq!(gc.len(), nb);
            for (j, &v) in gc.iter().enumerate() {
                g[j * ncol + c] = v;
            }
        }
        Kernel {
            basis,
            nb,
            ncol,
            g,
            cols: columns.into_iter().map(|(ch, p, _)| (ch, p)).collect(),
            feed,
            near_rel,
            near_abs,
        }
    }

    /// Every channel at every frequency `to_omega·freqs[p]` (rad/s) into `out[ch][p]` (each
    /// slice at least `freqs.len()` long), [`LANES`] at a time, the whole loop inside one
    /// instruction-set dispatch. `rigid` is the split-off rigid-body part per channel,
    /// `(ρ_d, ρ_v, ρ_a)` added as `ρ_a − ρ_d/ω² − iρ_v/ω`, and the ω at or below which a point
    /// is refused. Appends to `refused` the (ascending) indices of the points within a pole's
    /// resolution or whose value is not finite (their `out` values are meaningless: the
    /// caller solves them directly), and raises `scale2[ch]` to the largest `|H|²` of the
    /// points not refused for nearness to a pole (a NaN never raises it; an infinite `|H|²`
    /// does, and the caller then measures the scale from the values). Every element `out[ch][..freqs.len()]` is written (the output may
    /// be uninitialised).
    pub fn eval_chunk(
        &self,
        freqs: &[f64],
        to_omega: f64,
        rigid: Option<(&[[f64; 3]], f64)>,
        out: &mut [Uninit<'_>],
        refused: &mut Vec<usize>,
        scale2: &mut [f64],
    ) {
        let nch = self.feed.len();
        debug_assert_eq!(out.len(), nch);
        debug_assert_eq!(scale2.len(), nch);
        debug_assert!(out.iter().all(|o| o.len() >= freqs.len()));
        debug_assert!(rigid.is_none_or(|(r, _)| r.len() == nch));
        if freqs.is_empty() {
            return;
        }
        let mut basis = vec![[0.0; LANES]; 2 * self.nb];
        let mut acc = vec![[0.0; LANES]; 3 * nch];
        pulp::Arch::new().dispatch(Chunk {
            k: self,
            freqs,
            to_omega,
            rigid,
            out,
            refused,
            scale2,
            basis: &mut basis,
            acc: &mut acc,
        });
    }

    /// The basis functions at the lanes `om` into `br`, `bi`; `near[l]` becomes non-zero for a
    /// lane within a pole's resolution.
    #[inline(always)]
    fn basis_block(&self, om: &V, near: &mut V, br: &mut [V], bi: &mut [V]) {
        let (nr, na) = (self.near_rel, self.near_abs);
        match &self.basis {
            Basis::Poles { al, be, npairs } => {
                let (pairs_r, singles_r) = br.split_at_mut(2 * npairs);
                let (pairs_i, singles_i) = bi.split_at_mut(2 * npairs);
                let poles = al.iter().zip(be);
                for ((((&a, &b), xr), xi), _) in poles
                    .clone()
                    .zip(pairs_r.chunks_exact_mut(2))
                    .zip(pairs_i.chunks_exact_mut(2))
                    .zip(0..*npairs)
                {
                    let lim = nr * (a.abs() + b.abs()) + na;
                    let lim2 = lim * lim;
                    let (a2, s) = (a * a, a.mul_add(a, b * b));
                    let (m2a, m2b, m4ab) = (-2.0 * a, -2.0 * b, -4.0 * a * b);
                    // Lane loops kept element-wise (one register operation each).
                    let (mut dm, mut dp) = ([0.0; LANES], [0.0; LANES]);
                    let (mut m1, mut m2) = ([0.0; LANES], [0.0; LANES]);
                    for l in 0..LANES {
                        (dm[l], dp[l]) = (b - om[l], b + om[l]);
                        // |iω − λ|², |iω − λ̄|²: their product is |den|².
                        m1[l] = dm[l].mul_add(dm[l], a2);
                        m2[l] = dp[l].mul_add(dp[l], a2);
                    }
                    let mut inv = [0.0; LANES];
                    for l in 0..LANES {
                        let far = (m1[l] > lim2) & (m2[l] > lim2);
                        near[l] += if far { 0.0 } else { 1.0 };
                        inv[l] = 1.0 / (m1[l] * m2[l]);
                    }
                    let (mut ur, mut ui, mut vr, mut vi) =
                        ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
                    for l in 0..LANES {
                        let w = om[l];
                        // α² + β² + ω², β² − ω² − α², α² + β² − ω².
                        let t = w.mul_add(w, s);
                        let pm = dm[l].mul_add(dp[l], -a2);
                        let pp = dm[l].mul_add(dp[l], a2);
                        ur[l] = m2a * t * inv[l];
                        ui[l] = 2.0 * w * pm * inv[l];
                        vr[l] = m2b * pp * inv[l];
                        vi[l] = m4ab * w * inv[l];
                    }
                    xr[0] = ur;
                    xi[0] = ui;
                    xr[1] = vr;
                    xi[1] = vi;
                }
                for ((((&a, &b), xr), xi), _) in poles
                    .skip(*npairs)
                    .zip(singles_r.chunks_exact_mut(2))
                    .zip(singles_i.chunks_exact_mut(2))
                    .zip(0..)
                {
                    let lim = nr * (a.abs() + b.abs()) + na;
                    let lim2 = lim * lim;
                    let (mut qr, mut qi) = ([0.0; LANES], [0.0; LANES]);
                    for l in 0..LANES {
                        // q = 1/(iω − λ) = (−α + i(β − ω))/|iω − λ|².
                        let dm = b - om[l];
                        let m1 = dm.mul_add(dm, a * a);
                        near[l] += if m1 > lim2 { 0.0 } else { 1.0 };
                        let inv = 1.0 / m1;
                        qr[l] = -a * inv;
                        qi[l] = dm * inv;
                    }
                    let mut iqr = [0.0; LANES];
                    for l in 0..LANES {
                        iqr[l] = -qi[l];
                    }
                    xr[0] = qr;
                    xi[0] = qi;
                    xr[1] = iqr;
                    xi[1] = qr;
                }
            }
            Basis::Real { w2, d } => {
                for ((&w2k, &dk), (xr, xi)) in
                    w2.iter().zip(d).zip(br.iter_mut().zip(bi.iter_mut()))
                {
                    for l in 0..LANES {
                        let w = om[l];
                        let (a, b) = ((-w).mul_add(w, w2k), w * dk);
                        let m2 = a.mul_add(a, b * b);
                        let lim = nr * w.abs().mul_add(dk, w2k) + na;
                        near[l] += if m2 > lim * lim { 0.0 } else { 1.0 };
                        let q = 1.0 / m2;
                        xr[l] = a * q;
                        xi[l] = -b * q;
                    }
                }
            }
        }
    }

    /// Columns `c0..c0 + C` summed over the basis and added to their channels `hr`, `hi`.
    #[inline(always)]
    fn group<const C: usize>(
        &self,
        c0: usize,
        om: &V,
        br: &[V],
        bi: &[V],
        hr: &mut [V],
        hi: &mut [V],
    ) {
        let mut ar = [[0.0; LANES]; C];
        let mut ai = [[0.0; LANES]; C];
        for ((xr, xi), grow) in br.iter().zip(bi).zip(self.g.chunks_exact(self.ncol)) {
            let g = &grow[c0..c0 + C];
            for c in 0..C {
                let gc = g[c];
                for l in 0..LANES {
                    ar[c][l] = gc.mul_add(xr[l], ar[c][l]);
                    ai[c][l] = gc.mul_add(xi[l], ai[c][l]);
                }
            }
        }
        for c in 0..C {
            let Some(&(ch, part)) = self.cols.get(c0 + c) else {
                break;
            };
            let (yr, yi) = (&mut hr[ch], &mut hi[ch]);
            match part {
                Part::One => {
                    for l in 0..LANES {
                        yr[l] += ar[c][l];
                        yi[l] += ai[c][l];
                    }
                }
                Part::IOmega => {
                    for l in 0..LANES {
                        yr[l] += -om[l] * ai[c][l];
                        yi[l] += om[l] * ar[c][l];
                    }
                }
                Part::MinusOmega2 => {
                    for l in 0..LANES {
                        let o2 = -om[l] * om[l];
                        yr[l] += o2 * ar[c][l];
                        yi[l] += o2 * ai[c][l];
                    }
                }
            }
        }
    }
}

/// One chunk's evaluation as a [`pulp::WithSimd`] operation: its `with_simd` is monomorphised
/// and inlined into pulp's `#[target_feature]` entry with the loop over blocks, so the lanes
/// vectorise to the detected instruction set (a closure would be compiled apart, for the
/// baseline one, and merely called).
struct Chunk<'a, 'b, 'c> {
    k: &'a Kernel,
    freqs: &'a [f64],
    to_omega: f64,
    rigid: Option<(&'a [[f64; 3]], f64)>,
    out: &'b mut [Uninit<'c>],
    refused: &'b mut Vec<usize>,
    scale2: &'b mut [f64],
    /// `2·nb` lanes: the basis' real parts, then imaginary parts.
    basis: &'b mut [V],
    /// `3·nch` lanes: each channel's real part, imaginary part, largest |H|² per lane.
    acc: &'b mut [V],
}

impl pulp::WithSimd for Chunk<'_, '_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Chunk {
            k,
            freqs,
            to_omega,
            rigid,
            out,
            refused,
            scale2,
            basis,
            acc,
        } = self;
        let nch = k.feed.len();
        let (br, bi) = basis.split_at_mut(k.nb);
        let (hr, rest) = acc.split_at_mut(nch);
        let (hi, s2) = rest.split_at_mut(nch);
        for v in s2.iter_mut() {
            *v = [0.0; LANES];
        }
        for (b, fb) in freqs.chunks(LANES).enumerate() {
            let (p0, len) = (b * LANES, fb.len());
            // Pad with the last frequency: every lane runs the same code on a valid point, and
            // a point's value never depends on its neighbours.
            let mut om = [to_omega * fb[len - 1]; LANES];
            for (o, &f) in om.iter_mut().zip(fb) {
                *o = to_omega * f;
            }
            let mut near = [0.0; LANES];
            k.basis_block(&om, &mut near, br, bi);
            for ((yr, yi), &f) in hr.iter_mut().zip(hi.iter_mut()).zip(&k.feed) {
                *yr = [f; LANES];
                *yi = [0.0; LANES];
            }
            let mut c0 = 0;
            while c0 + COLS <= k.ncol {
                k.group::<COLS>(c0, &om, br, bi, hr, hi);
                c0 += COLS;
            }
            match k.ncol - c0 {
                8 => k.group::<8>(c0, &om, br, bi, hr, hi),
                4 => k.group::<4>(c0, &om, br, bi, hr, hi),
                _ => {}
            }
            if let Some((rho, w0)) = rigid {
                // ρ_d/(iω)² + ρ_v/(iω) + ρ_a.
                let (mut iw, mut iw2) = ([0.0; LANES], [0.0; LANES]);
                for l in 0..LANES {
                    near[l] += if om[l].abs() <= w0 { 1.0 } else { 0.0 };
                    iw[l] = 1.0 / om[l];
                    iw2[l] = iw[l] * iw[l];
                }
                for ((yr, yi), &[rd, rv, ra]) in hr.iter_mut().zip(hi.iter_mut()).zip(rho) {
                    for l in 0..LANES {
                        yr[l] += (-rd).mul_add(iw2[l], ra);
                        yi[l] += -rv * iw[l];
                    }
                }
            }
            // Lanes kept for the scale: not near a pole, not padding.
            let mut keep = [0.0; LANES];
            for l in 0..len {
                keep[l] = if near[l] == 0.0 { 1.0 } else { 0.0 };
            }
            // Per channel: |H|² (for the scale and the finiteness test: `a2 < ∞` fails for
            // a NaN or infinite part, and for |H| > 1e154, whose square overflows: such a
            // point is recomputed by the direct path too), independent per channel (no
            // dependency chain), and the block stored.
            let mut fin = [true; LANES];
            for (((yr, yi), m), o) in hr
                .iter()
                .zip(hi.iter())
                .zip(s2.iter_mut())
                .zip(out.iter_mut())
            {
                for l in 0..LANES {
                    let a2 = yi[l].mul_add(yi[l], yr[l] * yr[l]);
                    fin[l] &= a2 < f64::INFINITY;
                    // A lane near a pole is masked to 0; a NaN never compares greater.
                    let a2 = if keep[l] != 0.0 { a2 } else { 0.0 };
                    m[l] = if a2 > m[l] { a2 } else { m[l] };
                }
                // C64 is `#[repr(C)]` (re, im): the block is interleaved in registers (a
                // local array the compiler keeps in two shuffled registers) and stored as
                // 2·len f64, written once.
                let mut t = [0.0; 2 * LANES];
                for l in 0..LANES {
                    t[2 * l] = yr[l];
                    t[2 * l + 1] = yi[l];
                }
                let o = &mut o[p0..p0 + len];
                // SAFETY: `MaybeUninit<C64>` is laid out as `C64`, `#[repr(C)] { re, im }`
                // of two f64 with no padding: `len` of them are `2·len` `MaybeUninit<f64>`.
                let o: &mut [MaybeUninit<f64>] =
                    unsafe { std::slice::from_raw_parts_mut(o.as_mut_ptr().cast(), 2 * o.len()) };
                match o.first_chunk_mut::<{ 2 * LANES }>() {
                    // A full block: a fixed-size store (two registers), no copy call.
                    Some(o) => {
                        for (d, &v) in o.iter_mut().zip(&t) {
                            d.write(v);
                        }
                    }
                    None => write_slice(o, &t[..2 * len]),
                }
            }
            for l in 0..LANES {
                near[l] += if fin[l] { 0.0 } else { 1.0 };
            }
            for l in 0..len {
                if near[l] != 0.0 {
                    refused.push(p0 + l);
                }
            }
        }
        for (s, m) in scale2.iter_mut().zip(s2.iter()) {
            *s = m.iter().fold(*s, |a, &b| a.max(b));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frf::C64;

    /// The two-division form (the kernel before the one-division rewrite): `q(λ)`, `q(λ̄)`
    /// each as `conj(iω − λ)/|iω − λ|²`, then `u = q(λ) + q(λ̄)`, `v = i(q(λ) − q(λ̄))`.
    fn two_division(a: f64, b: f64, w: f64) -> (C64, C64) {
        let q = |bb: f64| {
            let (dr, di) = (-a, w - bb);
            let m = dr * dr + di * di;
            C64::new(dr / m, -di / m)
        };
        let (q1, q2) = (q(b), q(-b));
        (q1 + q2, C64::new(0.0, 1.0) * (q1 - q2))
    }

    /// Evaluates `k` at `omega` (rad/s) in one chunk: values per column-channel, refused.
    fn eval(k: &Kernel, omega: &[f64]) -> (Vec<Vec<C64>>, Vec<usize>, Vec<f64>) {
        let nch = k.feed.len();
        let mut out = vec![vec![C64::new(0.0, 0.0); omega.len()]; nch];
        let mut refused = Vec::new();
        let mut scale2 = vec![0.0; nch];
        {
            let mut o: Vec<Uninit<'_>> =
                out.iter_mut().map(|v| super::super::as_uninit(v)).collect();
            k.eval_chunk(omega, 1.0, None, &mut o, &mut refused, &mut scale2);
        }
        (out, refused, scale2)
    }

    /// One column per basis function (coefficient 1): channel j is basis function j.
    fn identity_kernel(basis: Basis, nb: usize) -> Kernel {
        let columns = (0..nb)
            .map(|j| {
                let mut g = vec![0.0; nb];
                g[j] = 1.0;
                (j, Part::One, g)
            })
            .collect();
        Kernel::new(basis, columns, vec![0.0; nb], 1e-6, 0.0)
    }

    /// The pair's `u`, `v` (one division) against the two-division form and against
    /// `1/(iω − λ)` summed in complex arithmetic, from 10 % to 2e-6 of `β` off the pole (both
    /// sides of it) and far away, to 1e-14 of `|q(λ)| + |q(λ̄)|` (those forms round to a few ε
    /// of their terms, ≈ |u|, |v| near the pole: 45 ε is a margin, and a form that lost
    /// `β/|iω − λ|` digits — up to 5e5 here — would miss it by orders of magnitude); away from
    /// the pole, where `u`, `v` cancel in the two-division forms (10 digits of `v` at
    /// ω = 1e4 β), against `(2iω − 2α)/den`, `−2β/den` to 1e-14 of |u|, |v|. A lightly damped
    /// pole (ζ = 1e-4) and a heavily damped one; points within 1e-6·(|α| + |β|) are refused.
    #[test]
    fn one_division_pair_equals_two_division_near_a_pole() {
        for (a, b) in [(-0.025_f64, 250.0_f64), (-30.0, 80.0)] {
            let k = identity_kernel(
                Basis::Poles {
                    al: vec![a],
                    be: vec![b],
                    npairs: 1,
                },
                2,
            );
            let mut omega = vec![0.0, 1e-3 * b, 0.5 * b, 3.0 * b, 1e4 * b];
            for d in [1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 2e-6] {
                omega.push(b * (1.0 - d));
                omega.push(b * (1.0 + d));
            }
            let (h, refused, _) = eval(&k, &omega);
            assert!(refused.is_empty(), "{refused:?}");
            let lam = C64::new(a, b);
            for (p, &w) in omega.iter().enumerate() {
                let (u2, v2) = two_division(a, b, w);
                let iw = C64::new(0.0, w);
                let (q1, q2) = (1.0 / (iw - lam), 1.0 / (iw - lam.conj()));
                let (u3, v3) = (q1 + q2, C64::new(0.0, 1.0) * (q1 - q2));
                // The two-division forms round to a few ε of their terms |q(λ)| + |q(λ̄)|
                // (≈ |u|, |v| near the pole; far from it u, v cancel in them).
                let tol = 1e-14 * (q1.norm() + q2.norm());
                for (got, r2, r3) in [(h[0][p], u2, u3), (h[1][p], v2, v3)] {
                    assert!(
                        (got - r2).norm() <= tol,
                        "λ = {lam}, ω = {w}: {got} vs {r2}"
                    );
                    assert!(
                        (got - r3).norm() <= tol,
                        "λ = {lam}, ω = {w}: {got} vs {r3}"
                    );
                }
                // Away from the pole (no cancellation in α² + β² − ω²) against the closed
                // form over den = (iω − λ)(iω − λ̄) itself, relative to |u|, |v|.
                if (w - b).abs() > 0.05 * b {
                    let den = C64::new(a * a + b * b - w * w, -2.0 * a * w);
                    let u4 = C64::new(-2.0 * a, 2.0 * w) / den;
                    let v4 = C64::new(-2.0 * b, 0.0) / den;
                    for (got, r4) in [(h[0][p], u4), (h[1][p], v4)] {
                        let e = (got - r4).norm();
                        assert!(e <= 1e-14 * r4.norm(), "λ = {lam}, ω = {w}: {got} vs {r4}");
                    }
                }
            }
        }
        // Within a pole's resolution (|iω − λ| ≤ 1e-6·(|α| + |β|), possible only for
        // |α| below it): refused (the caller solves directly).
        let (a, b) = (-1e-5, 250.0);
        let k = identity_kernel(
            Basis::Poles {
                al: vec![a],
                be: vec![b],
                npairs: 1,
            },
            2,
        );
        let lim: f64 = 1e-6 * (a.abs() + b.abs());
        let d = (lim * lim - a * a).sqrt();
        let omega = [
            b + 0.9 * d,
            2.0 * b,
            b - 0.9 * d,
            -b + 0.5 * d,
            b + 1.1 * lim,
        ];
        let (_, refused, _) = eval(&k, &omega);
        assert_eq!(refused, vec![0, 2, 3]);
    }

    /// A single pole's `q`, `iq` and the proportional form's `1/(ω_k² − ω² + iω d_k)` with its
    /// velocity and acceleration parts against complex arithmetic (1e-14 relative: a few
    /// roundings), a feedthrough added, and each channel's largest |H|² returned.
    #[test]
    fn single_pole_and_real_basis_equal_complex_arithmetic() {
        let (a, b) = (-3.0, 40.0);
        let k = identity_kernel(
            Basis::Poles {
                al: vec![a, -7.0],
                be: vec![b, 0.0],
                npairs: 0,
            },
            4,
        );
        let omega: Vec<f64> = (0..37).map(|i| 0.37 * i as f64 * b / 7.0).collect();
        let (h, refused, scale2) = eval(&k, &omega);
        assert!(refused.is_empty());
        for (p, &w) in omega.iter().enumerate() {
            let iw = C64::new(0.0, w);
            let q0 = 1.0 / (iw - C64::new(a, b));
            let q1 = 1.0 / (iw - C64::new(-7.0, 0.0));
            let i = C64::new(0.0, 1.0);
            for (ch, r) in [q0, i * q0, q1, i * q1].into_iter().enumerate() {
                assert!((h[ch][p] - r).norm() <= 1e-14 * r.norm(), "{ch} at {w}");
            }
        }
        for ch in 0..4 {
            let m = h[ch].iter().map(|v| v.norm_sqr()).fold(0.0, f64::max);
            assert!((scale2[ch] - m).abs() <= 1e-15 * m);
        }
        let (w2, d) = (vec![4.0e4, 9.0e6], vec![2.0, 30.0]);
        let g = vec![1.5, -0.25];
        let columns = vec![
            (0, Part::One, g.clone()),
            (0, Part::IOmega, g.clone()),
            (0, Part::MinusOmega2, g.clone()),
        ];
        let k = Kernel::new(
            Basis::Real {
                w2: w2.clone(),
                d: d.clone(),
            },
            columns,
            vec![0.5],
            1e-6,
            0.0,
        );
        let omega: Vec<f64> = (1..300).map(|i| 13.0 * i as f64).collect();
        let (h, refused, _) = eval(&k, &omega);
        assert!(refused.is_empty());
        for (p, &w) in omega.iter().enumerate() {
            let s = C64::new(0.0, w);
            let sum: C64 = (0..2)
                .map(|j| g[j] / C64::new(w2[j] - w * w, w * d[j]))
                .sum();
            let r = 0.5 + (1.0 + s + s * s) * sum;
            let terms: f64 = (0..2)
                .map(|j| (g[j] / C64::new(w2[j] - w * w, w * d[j])).norm())
                .sum();
            let size = 0.5 + (1.0 + w + w * w) * terms;
            assert!(
                (h[0][p] - r).norm() <= 1e-14 * size,
                "at {w}: {} vs {r}",
                h[0][p]
            );
        }
    }

    /// Bit-identical whatever the chunking (one chunk, point by point, odd tails) and the
    /// column grouping (columns in groups of 12, 8 and 4): 30 channels of a 7-pair kernel.
    #[test]
    fn chunking_and_grouping_do_not_change_a_bit() {
        let al: Vec<f64> = (0..9).map(|k| -0.01 - 0.3 * k as f64).collect();
        let be: Vec<f64> = (0..9)
            .map(|k| if k < 7 { 10.0 + 17.0 * k as f64 } else { 0.0 })
            .collect();
        let nb = 18;
        let columns: Vec<(usize, Part, Vec<f64>)> = (0..30)
            .map(|c| {
                let g = (0..nb)
                    .map(|j| ((c * 31 + j * 7) % 11) as f64 - 5.0)
                    .collect();
                (c, Part::One, g)
            })
            .collect();
        let k = Kernel::new(
            Basis::Poles { al, be, npairs: 7 },
            columns.clone(),
            vec![0.1; 30],
            1e-6,
            0.0,
        );
        let omega: Vec<f64> = (0..53).map(|i| 1.3 + 2.9 * i as f64).collect();
        let (all, r_all, _) = eval(&k, &omega);
        for cut in [1, 5, 8, 13] {
            let mut parts = vec![Vec::new(); 30];
            for w in omega.chunks(cut) {
                let (h, r, _) = eval(&k, w);
                assert_eq!(r.is_empty(), r_all.is_empty());
                for ch in 0..30 {
                    parts[ch].extend(h[ch].iter().copied());
                }
            }
            assert_eq!(parts, all, "chunks of {cut}");
        }
        // Channel 29 alone (a group of 4 padded columns) is the same as among 30 (groups of 12).
        let one = Kernel::new(
            k.basis.clone(),
            vec![columns[29].clone()]
                .into_iter()
                .map(|(_, p, g)| (0, p, g))
                .collect(),
            vec![0.1],
            1e-6,
            0.0,
        );
        let (h, _, _) = eval(&one, &omega);
        assert_eq!(h[0], all[29]);
    }
}
