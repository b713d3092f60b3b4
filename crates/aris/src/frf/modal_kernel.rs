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

use super::C64;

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
    /// points not refused.
    pub fn eval_chunk(
        &self,
        freqs: &[f64],
        to_omega: f64,
        rigid: Option<(&[[f64; 3]], f64)>,
        out: &mut [&mut [C64]],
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
                    let (mut ur, mut ui, mut vr, mut vi) =
                        ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
                    for l in 0..LANES {
                        let w = om[l];
                        let (dm, dp) = (b - w, b + w);
                        // |iω − λ|², |iω − λ̄|²: their product is |den|².
                        let (m1, m2) = (dm.mul_add(dm, a2), dp.mul_add(dp, a2));
                        near[l] += if m1 > lim2 && m2 > lim2 { 0.0 } else { 1.0 };
                        let inv = 1.0 / (m1 * m2);
                        // α² + β² + ω², β² − ω² − α², α² + β² − ω².
                        let t = w.mul_add(w, s);
                        let pm = dm.mul_add(dp, -a2);
                        let pp = dm.mul_add(dp, a2);
                        ur[l] = m2a * t * inv;
                        ui[l] = 2.0 * w * pm * inv;
                        vr[l] = m2b * pp * inv;
                        vi[l] = m4ab * w * inv;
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
    out: &'b mut [&'c mut [C64]],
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
            for (yr, yi) in hr.iter().zip(hi.iter()) {
                for l in 0..LANES {
                    near[l] += if yr[l].is_finite() && yi[l].is_finite() {
                        0.0
                    } else {
                        1.0
                    };
                }
            }
            let mut keep = [0.0; LANES];
            for l in 0..len {
                keep[l] = if near[l] == 0.0 { 1.0 } else { 0.0 };
            }
            for (((yr, yi), m), o) in hr
                .iter()
                .zip(hi.iter())
                .zip(s2.iter_mut())
                .zip(out.iter_mut())
            {
                for l in 0..LANES {
                    // A refused lane's value may be NaN: it is masked to 0, not compared.
                    let a2 = if keep[l] != 0.0 {
                        yi[l].mul_add(yi[l], yr[l] * yr[l])
                    } else {
                        0.0
                    };
                    m[l] = m[l].max(a2);
                }
                let o = &mut o[p0..p0 + len];
                if len == LANES {
                    for l in 0..LANES {
                        o[l] = C64::new(yr[l], yi[l]);
                    }
                } else {
                    for (l, ol) in o.iter_mut().enumerate() {
                        *ol = C64::new(yr[l], yi[l]);
                    }
                }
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
