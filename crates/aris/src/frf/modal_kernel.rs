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
//! The sum runs in structure-of-arrays lanes (8 frequencies per register, auto-vectorised
//! under pulp's runtime AVX2/AVX-512 dispatch), four columns at a time: eight independent
//! accumulator registers, one broadcast coefficient per column and basis function. Each
//! value is the same sequential sum over `j` whatever the lane, the block or the grouping of
//! columns (no `mul_add`): results are bit-identical across chunkings, threads and
//! instruction sets. No allocation per frequency: the caller owns a [`Scratch`] per chunk.

use super::C64;

/// Frequencies per block (lanes).
pub(crate) const LANES: usize = 8;
/// Columns summed together.
const COLS: usize = 4;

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
    /// Columns, padded to a multiple of [`COLS`] with zero columns.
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

/// Per-chunk workspace of a [`Kernel`].
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    br: Vec<[f64; LANES]>,
    bi: Vec<[f64; LANES]>,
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
        let ncol = columns.len().div_ceil(COLS) * COLS;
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

    /// A workspace for [`Kernel::eval_block`].
    pub fn scratch(&self) -> Scratch {
        Scratch {
            br: vec![[0.0; LANES]; self.nb],
            bi: vec![[0.0; LANES]; self.nb],
        }
    }

    /// Every channel at up to [`LANES`] frequencies `w` (rad/s): `h[ch·LANES + l]`. Returns
    /// per lane whether it is refused (within a pole's resolution: the caller uses the
    /// direct path there); a refused lane's `h` is meaningless.
    pub fn eval_block(&self, w: &[f64], s: &mut Scratch, h: &mut [C64]) -> [bool; LANES] {
        let mut om = [0.0; LANES];
        for l in 0..LANES {
            om[l] = w[l.min(w.len() - 1)];
        }
        pulp::Arch::new().dispatch(Block {
            k: self,
            om: &om,
            s,
            h,
        })
    }

    #[inline(always)]
    fn block(&self, om: &[f64; LANES], s: &mut Scratch, h: &mut [C64]) -> [bool; LANES] {
        let mut near = [0.0; LANES];
        let (nr, na) = (self.near_rel, self.near_abs);
        match &self.basis {
            Basis::Poles { al, be, npairs } => {
                for (p, (&a, &b)) in al.iter().zip(be).enumerate() {
                    let lim = nr * (a.abs() + b.abs()) + na;
                    let lim2 = lim * lim;
                    let (mut x0r, mut x0i, mut x1r, mut x1i) =
                        ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
                    if p < *npairs {
                        for l in 0..LANES {
                            // q(λ) = conj(iω − λ)/|iω − λ|², q(λ̄) likewise.
                            let dr = -a;
                            let (d1, d2) = (om[l] - b, om[l] + b);
                            let (m1, m2) = (dr * dr + d1 * d1, dr * dr + d2 * d2);
                            near[l] += if m1 > lim2 && m2 > lim2 { 0.0 } else { 1.0 };
                            let (i1, i2) = (1.0 / m1, 1.0 / m2);
                            let (q1r, q1i, q2r, q2i) = (dr * i1, -d1 * i1, dr * i2, -d2 * i2);
                            x0r[l] = q1r + q2r;
                            x0i[l] = q1i + q2i;
                            x1r[l] = q2i - q1i;
                            x1i[l] = q1r - q2r;
                        }
                    } else {
                        for l in 0..LANES {
                            let dr = -a;
                            let d1 = om[l] - b;
                            let m1 = dr * dr + d1 * d1;
                            near[l] += if m1 > lim2 { 0.0 } else { 1.0 };
                            let i1 = 1.0 / m1;
                            let (q1r, q1i) = (dr * i1, -d1 * i1);
                            x0r[l] = q1r;
                            x0i[l] = q1i;
                            x1r[l] = -q1i;
                            x1i[l] = q1r;
                        }
                    }
                    s.br[2 * p] = x0r;
                    s.bi[2 * p] = x0i;
                    s.br[2 * p + 1] = x1r;
                    s.bi[2 * p + 1] = x1i;
                }
            }
            Basis::Real { w2, d } => {
                for (k, (&w2k, &dk)) in w2.iter().zip(d).enumerate() {
                    let (mut xr, mut xi) = ([0.0; LANES], [0.0; LANES]);
                    for l in 0..LANES {
                        let (a, b) = (w2k - om[l] * om[l], om[l] * dk);
                        let m2 = a * a + b * b;
                        let lim = nr * (w2k + om[l].abs() * dk) + na;
                        near[l] += if m2 > lim * lim { 0.0 } else { 1.0 };
                        let q = 1.0 / m2;
                        xr[l] = a * q;
                        xi[l] = -b * q;
                    }
                    s.br[k] = xr;
                    s.bi[k] = xi;
                }
            }
        }
        let nch = self.feed.len();
        for ch in 0..nch {
            for l in 0..LANES {
                h[ch * LANES + l] = C64::new(self.feed[ch], 0.0);
            }
        }
        let ncol = self.ncol;
        for c0 in (0..ncol).step_by(COLS) {
            let mut ar = [[0.0; LANES]; COLS];
            let mut ai = [[0.0; LANES]; COLS];
            for j in 0..self.nb {
                let (br, bi) = (&s.br[j], &s.bi[j]);
                let g = &self.g[j * ncol + c0..j * ncol + c0 + COLS];
                for c in 0..COLS {
                    let gc = g[c];
                    for l in 0..LANES {
                        ar[c][l] += gc * br[l];
                        ai[c][l] += gc * bi[l];
                    }
                }
            }
            for c in 0..COLS {
                let Some(&(ch, part)) = self.cols.get(c0 + c) else {
                    break;
                };
                for l in 0..LANES {
                    let (x, y) = (ar[c][l], ai[c][l]);
                    let o = om[l];
                    let v = match part {
                        Part::One => C64::new(x, y),
                        Part::IOmega => C64::new(-o * y, o * x),
                        Part::MinusOmega2 => C64::new(-o * o * x, -o * o * y),
                    };
                    h[ch * LANES + l] += v;
                }
            }
        }
        let mut bad = [false; LANES];
        for l in 0..LANES {
            bad[l] = near[l] != 0.0;
        }
        bad
    }
}

/// One block as a [`pulp::WithSimd`] operation: its `with_simd` is monomorphised and
/// inlined into pulp's `#[target_feature]` entry, so the lanes vectorise to the detected
/// instruction set (a closure was compiled apart, for the baseline one: perf showed it).
struct Block<'a> {
    k: &'a Kernel,
    om: &'a [f64; LANES],
    s: &'a mut Scratch,
    h: &'a mut [C64],
}

impl pulp::WithSimd for Block<'_> {
    type Output = [bool; LANES];

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        self.k.block(self.om, self.s, self.h)
    }
}
