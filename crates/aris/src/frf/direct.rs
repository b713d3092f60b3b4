//! The direct path: an equilibrated, partially pivoted complex LU of the dynamic stiffness at
//! each frequency.
//!
//! [`solve_at`] is the reference every other path is tested against (nalgebra's LU, every
//! input column). [`DirectPlan`] is the same algorithm for sweeps without its per-point costs:
//! the factorisation runs in place in a workspace allocated once per chunk of frequencies,
//! pivots are read from the factor itself, and only the inputs the channels need are solved.

use nalgebra::DMatrix;

use super::C64;
use crate::error::{Error, Result};
use crate::system::{Reduced, ReducedOutput};

/// Pivots at or below this fraction of the largest are singular to working precision (a
/// rigid-body mode at 0 Hz, an undamped resonance hit exactly): reported, not solved.
pub(crate) const SINGULAR_PIVOT: f64 = 1e-14;

/// Dynamic-stiffness solve `Q = (K − ω²M + iωC)⁻¹ B` on the reduced coordinates.
///
/// The dynamic stiffness Z is equilibrated first, `Z̃ = D Z D` with `D = diag(1/√|Z_ii|)`, so
/// that the LU's pivots and its singularity test do not depend on units or on how widely the
/// masses and stiffnesses are spread (a 1e-9 kg coordinate beside a 1e9 kg one).
pub fn solve_at(r: &Reduced, omega: f64) -> Result<DMatrix<C64>> {
    let n = r.m.nrows();
    let z = DMatrix::from_fn(n, n, |i, j| {
        C64::new(
            r.k[(i, j)] - omega * omega * r.m[(i, j)],
            omega * r.c[(i, j)],
        )
    });
    let d: Vec<f64> = (0..n).map(|i| equilibration(z[(i, i)])).collect();
    let zs = DMatrix::from_fn(n, n, |i, j| z[(i, j)] * (d[i] * d[j]));
    let b = DMatrix::from_fn(n, r.b.ncols(), |i, j| C64::new(r.b[(i, j)] * d[i], 0.0));
    let singular = || singular(omega);
    let lu = zs.lu();
    let u = lu.u();
    let piv: Vec<f64> = (0..n).map(|i| u[(i, i)].norm()).collect();
    let pmax = piv.iter().cloned().fold(0.0_f64, f64::max);
    if piv.iter().any(|&p| p <= SINGULAR_PIVOT * pmax) {
        return Err(singular());
    }
    let mut q = lu.solve(&b).ok_or_else(singular)?;
    for i in 0..n {
        q.row_mut(i).scale_mut(d[i]);
    }
    if q.iter().any(|x| !x.re.is_finite() || !x.im.is_finite()) {
        return Err(singular());
    }
    Ok(q)
}

/// `1/√|Z_ii|`, or 1 where that is not a finite positive number.
fn equilibration(zii: C64) -> f64 {
    let a = zii.norm();
    if a > 0.0 && a.is_finite() {
        1.0 / a.sqrt()
    } else {
        1.0
    }
}

pub(crate) fn singular(omega: f64) -> Error {
    Error::SingularSystem {
        frequency_hz: omega / (2.0 * std::f64::consts::PI),
    }
}

/// `H = (d + iω v − ω² a)·Q[:, input]`: an output's response from the coordinates solved by
/// [`solve_at`] (the reference pair: `observe(&r.outputs[o], &solve_at(&r, ω)?, i, ω)`).
pub fn observe(out: &ReducedOutput, q: &DMatrix<C64>, input: usize, w: f64) -> C64 {
    (0..q.nrows())
        .map(|k| {
            C64::new(
                out.displacement[k] - w * w * out.acceleration[k],
                w * out.velocity[k],
            ) * q[(k, input)]
        })
        .sum()
}

/// An output row `y = d·q + v·q̇ + a·q̈` as three dense vectors on q.
#[derive(Debug, Clone)]
pub(crate) struct Row {
    pub d: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
}

impl Row {
    pub fn of(out: &ReducedOutput) -> Self {
        Row {
            d: out.displacement.as_slice().to_vec(),
            v: out.velocity.as_slice().to_vec(),
            a: out.acceleration.as_slice().to_vec(),
        }
    }
}

/// The matrices of the direct path, copied once from the reduced model (column-major).
#[derive(Debug, Clone)]
pub(crate) struct DirectPlan {
    pub n: usize,
    pub k: Vec<f64>,
    pub m: Vec<f64>,
    pub c: Vec<f64>,
    /// The distinct inputs the channels use: (input index, column of B).
    pub inputs: Vec<Vec<f64>>,
    /// Per channel: (slot in `inputs`, output row).
    pub channels: Vec<(usize, Row)>,
}

/// Workspace of one chunk: the factor, the equilibration, the permutation, one solution.
pub(crate) struct DirectWork {
    z: Vec<C64>,
    d: Vec<f64>,
    perm: Vec<usize>,
    x: Vec<C64>,
}

impl DirectPlan {
    /// `inputs` are the distinct input columns in the order of `slots`; `channels[ch]` names
    /// its input slot and output row.
    pub fn new(r: &Reduced, inputs: &[usize], channels: Vec<(usize, Row)>) -> Self {
        let col = |m: &DMatrix<f64>| m.as_slice().to_vec();
        DirectPlan {
            n: r.m.nrows(),
            k: col(&r.k),
            m: col(&r.m),
            c: col(&r.c),
            inputs: inputs
                .iter()
                .map(|&i| r.b.column(i).iter().copied().collect())
                .collect(),
            channels,
        }
    }

    pub fn work(&self) -> DirectWork {
        let n = self.n;
        DirectWork {
            z: vec![C64::new(0.0, 0.0); n * n],
            d: vec![0.0; n],
            perm: vec![0; n],
            x: vec![C64::new(0.0, 0.0); n],
        }
    }

    /// Every channel at one frequency, `h[ch]`, allocation-free.
    ///
    /// The same algorithm as [`solve_at`]: `Z̃ = D Z D`, LU with partial pivoting (largest
    /// `|z|²` in the column), singular when a pivot is at most 1e-14 of the largest, the
    /// solution scaled back by D and checked finite; then `h = y(ω)·x`, checked finite.
    pub fn eval_point(&self, wk: &mut DirectWork, omega: f64, h: &mut [C64]) -> Result<()> {
        let n = self.n;
        let w2 = omega * omega;
        let z = &mut wk.z;
        for idx in 0..n * n {
            z[idx] = C64::new(self.k[idx] - w2 * self.m[idx], omega * self.c[idx]);
        }
        for i in 0..n {
            wk.d[i] = equilibration(z[i + i * n]);
        }
        for j in 0..n {
            for i in 0..n {
                z[i + j * n] *= wk.d[i] * wk.d[j];
            }
        }
        // In-place right-looking LU, column-major, row swaps recorded in perm.
        let mut pmax = 0.0_f64;
        let mut pmin = f64::INFINITY;
        for k in 0..n {
            let mut p = k;
            let mut best = z[k + k * n].norm_sqr();
            for i in k + 1..n {
                let v = z[i + k * n].norm_sqr();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            wk.perm[k] = p;
            if p != k {
                for j in 0..n {
                    z.swap(k + j * n, p + j * n);
                }
            }
            let piv = z[k + k * n];
            let a = piv.norm();
            pmax = pmax.max(a);
            pmin = pmin.min(a);
            if !(a > 0.0 && a.is_finite()) {
                continue;
            }
            let inv = piv.inv();
            for i in k + 1..n {
                z[i + k * n] *= inv;
            }
            for j in k + 1..n {
                let f = z[k + j * n];
                if f == C64::new(0.0, 0.0) {
                    continue;
                }
                let (lo, hi) = z.split_at_mut(j * n);
                let lcol = &lo[k * n..k * n + n];
                let ucol = &mut hi[..n];
                for i in k + 1..n {
                    ucol[i] -= lcol[i] * f;
                }
            }
        }
        if pmin <= SINGULAR_PIVOT * pmax || pmax == 0.0 {
            return Err(singular(omega));
        }
        for slot in 0..self.inputs.len() {
            let b = &self.inputs[slot];
            let x = &mut wk.x;
            for i in 0..n {
                x[i] = C64::new(b[i] * wk.d[i], 0.0);
            }
            for k in 0..n {
                x.swap(k, wk.perm[k]);
            }
            // L y = P b (unit lower), then U x = y.
            for k in 0..n {
                let xk = x[k];
                for i in k + 1..n {
                    x[i] -= z[i + k * n] * xk;
                }
            }
            for k in (0..n).rev() {
                x[k] /= z[k + k * n];
                let xk = x[k];
                for i in 0..k {
                    x[i] -= z[i + k * n] * xk;
                }
            }
            for i in 0..n {
                x[i] *= wk.d[i];
                if !(x[i].re.is_finite() && x[i].im.is_finite()) {
                    return Err(singular(omega));
                }
            }
            for (ch, (s, row)) in self.channels.iter().enumerate() {
                if *s != slot {
                    continue;
                }
                let mut acc = C64::new(0.0, 0.0);
                for k in 0..n {
                    acc += C64::new(row.d[k] - w2 * row.a[k], omega * row.v[k]) * x[k];
                }
                h[ch] = acc;
            }
        }
        Ok(())
    }
}
