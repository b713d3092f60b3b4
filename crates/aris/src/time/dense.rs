//! Dense exact stepping: `z_{k+1} = Φ z_k (+ γ₀ u_k + γ₁ u_{k+1})`, the step matrices formed once.
//!
//! Φ is stored column-major (column j contiguous), so one step is `na` axpys `z' += Φ[:, j] z_j`:
//! contiguous and element-wise, so the compiler vectorises it without reassociating (the order
//! of every sum is fixed: results are deterministic).
//! States are collected in blocks of [`BLOCK`] steps and all outputs of a block come from one
//! matrix product `Y = Zᵀ Gᵀ` (faer), instead of one strided dot product per output and step.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatRef, Par};
use nalgebra::DMatrix;

/// Steps per block of states whose outputs are formed by one matrix product.
pub(super) const BLOCK: usize = 512;

/// One exact step `out = Φ x + γ₀ u₀ + γ₁ u₁` (γ's empty for an autonomous system).
#[inline(always)]
fn step(phi_cm: &[f64], x: &[f64], g0: &[f64], g1: &[f64], u0: f64, u1: f64, out: &mut [f64]) {
    let na = x.len();
    if g0.is_empty() {
        out.fill(0.0);
    } else {
        for i in 0..na {
            out[i] = g0[i] * u0 + g1[i] * u1;
        }
    }
    for (j, &xj) in x.iter().enumerate() {
        let col = &phi_cm[j * na..(j + 1) * na];
        for (o, &a) in out.iter_mut().zip(col) {
            *o += a * xj;
        }
    }
}

/// One block of states: stores each state (and `u_k` if `u_row`) into `buf` (column-major)
/// and steps; `u` holds the block's samples and the next one (absent for the last block).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn step_block(
    phi_cm: &[f64],
    g0: &[f64],
    g1: &[f64],
    u: &[f64],
    last: bool,
    u_row: bool,
    x: &mut Vec<f64>,
    next: &mut Vec<f64>,
    buf: &mut [f64],
) {
    let na = x.len();
    let nz = na + usize::from(u_row);
    let len = buf.len() / nz;
    for i in 0..len {
        let col = &mut buf[i * nz..(i + 1) * nz];
        col[..na].copy_from_slice(x);
        if u_row {
            col[na] = u[i];
        }
        if !(last && i + 1 == len) {
            let (u0, u1) = if g0.is_empty() {
                (0.0, 0.0)
            } else {
                (u[i], u[i + 1])
            };
            step(phi_cm, x, g0, g1, u0, u1, next);
            std::mem::swap(x, next);
        }
    }
}

/// `Φ` (nalgebra, column-major already) as a contiguous column-major vector.
pub(super) fn column_major(m: &DMatrix<f64>) -> Vec<f64> {
    m.as_slice().to_vec()
}

/// Index of the first non-finite value in `s`, offset by `base`, unless one is known already.
pub(super) fn note_non_finite(s: &[f64], base: usize, first: &mut Option<usize>) {
    // A branch-free reduction (vectorised: one compare per lane), not a short-circuiting
    // `all`, which compiles to a branch per sample: this pass touches every output sample.
    if first.is_none() && !s.iter().fold(true, |ok, v| ok & v.is_finite()) {
        *first = s.iter().position(|v| !v.is_finite()).map(|k| base + k);
    }
}

/// The output map `G` (rows: outputs) applied to a block of states stored column-major
/// (`na × len`, one state per column): `scratch = Zᵀ Gᵀ` (`len × rows`, one output per column),
/// then each output's `len` samples are appended to its series (and checked for finiteness
/// while in cache: `bad[r]` is the first non-finite sample of row r).
pub(super) fn emit_block(
    g_t: MatRef<'_, f64>,
    states: &[f64],
    na: usize,
    len: usize,
    scratch: &mut Vec<f64>,
    series: &mut [Vec<f64>],
    bad: &mut [Option<usize>],
) {
    let rows = g_t.ncols();
    scratch.resize(len * rows, 0.0);
    let z = MatRef::from_column_major_slice(&states[..na * len], na, len);
    let dst = faer::MatMut::from_column_major_slice_mut(&mut scratch[..len * rows], len, rows);
    matmul(dst, Accum::Replace, z.transpose(), g_t, 1.0, Par::Seq);
    for (r, s) in series.iter_mut().enumerate() {
        let block = &scratch[r * len..(r + 1) * len];
        note_non_finite(block, s.len(), &mut bad[r]);
        s.extend_from_slice(block);
    }
}

/// Runs `samples` samples of `z_{k+1} = Φ z_k + γ₀ u_k + γ₁ u_{k+1}` from `z0` (the state of
/// sample 0) and returns, per row of `g` (rows × na), the series `g_r · z_k`. `u` (one value
/// per sample) is used only if the γ's are non-empty; if `u_row` is set, `u_k` is appended to
/// the state as its last entry before `g` is applied (so `g` is rows × (na + 1)). Also returns
/// per row the first non-finite sample.
#[allow(clippy::too_many_arguments)]
pub(super) fn run(
    phi_cm: &[f64],
    g0: &[f64],
    g1: &[f64],
    u: &[f64],
    z0: &[f64],
    samples: usize,
    g: &DMatrix<f64>,
    u_row: bool,
) -> (Vec<Vec<f64>>, Vec<Option<usize>>) {
    let na = z0.len();
    let nz = na + usize::from(u_row);
    let rows = g.nrows();
    let g_t = g.transpose();
    let g_t = MatRef::from_column_major_slice(g_t.as_slice(), nz, rows);
    let mut series: Vec<Vec<f64>> = (0..rows).map(|_| Vec::with_capacity(samples)).collect();
    let mut buf = vec![0.0; nz * BLOCK];
    let mut scratch = Vec::new();
    let mut bad = vec![None; rows];
    let mut x = z0.to_vec();
    let mut next = vec![0.0; na];
    let mut k = 0;
    while k < samples {
        let len = BLOCK.min(samples - k);
        let last = k + len == samples;
        let uk = if u.is_empty() {
            &[][..]
        } else {
            &u[k..(k + len + 1).min(samples)]
        };
        step_block(
            phi_cm,
            g0,
            g1,
            uk,
            last,
            u_row,
            &mut x,
            &mut next,
            &mut buf[..nz * len],
        );
        emit_block(g_t, &buf, nz, len, &mut scratch, &mut series, &mut bad);
        k += len;
    }
    (series, bad)
}
