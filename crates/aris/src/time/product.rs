//! The modal time response's one matrix product, `Y = T G`, with the table packed once.
//!
//! Every block of `bl` samples of an output row is `y = T g` (`T`: the `bl × 2J` table of
//! `e^{s iΔt}`, shared by every row and block; `g`: the block's `2J` coefficients), so a
//! piece of a row is one product `Y (bl × nb) = T (bl × w) · G (w × nb)` with `w ≤ 2J` the
//! columns the row uses (`time::modal`). At 24 coordinates and 1e6 samples these products are
//! 2.4 GFLOP, the whole of the response's arithmetic.
//!
//! `T` is packed once per response into panels of [`MR`] rows (`panel[q·MR + i] = T[p·MR + i,
//! q]`), so a panel's `MR × w` values are contiguous: 9.6 KiB at w = 50, held in L1 while
//! every block of a piece passes over it. Column-major `T` has its columns `bl·8` bytes apart
//! (8 KiB at bl = 1024): a panel's reads then touch `w` different 4 KiB pages and, at that
//! stride, one L1 set. Measured on this project's 2-core machine (AVX-512, 108 GFLOP/s
//! per core on a register-only FMA loop), `T (1024 × 50) · G (50 × 64)` in cache, one
//! thread: faer's `matmul` 61–66 GFLOP/s; this kernel reading column-major `T` 44 GFLOP/s
//! (57 with the columns padded off the 8 KiB stride), on packed panels 83–85 GFLOP/s. In the
//! 24-coordinate, 1e6-sample response (24 rows) the products take 42–45 ms of CPU time with
//! faer and 37–39 ms with this kernel (both threads summed, alternating runs): less gained
//! than in cache, as the pieces alternate with faulting in their fresh pages.
//!
//! The kernel ([`tile`]) keeps a `24 × 8` block of `Y` in 24 AVX-512 registers and adds one
//! rank-one term per column of `T`: three loads, eight broadcasts, 24 fused multiply–adds
//! (pulp's x86-64-v4 operations, dispatched at run time; the loop checked in the assembly:
//! 24 `vfmadd231pd` on zmm registers, no spills). Each entry is `Σ_q T_iq G_qj` accumulated
//! in order q = 0, 1, … with one rounding per `mul_add`, whatever thread or tile computes it.
//! Rows past the last whole panel and columns past the last whole group of [`NR`] go to
//! faer's `matmul`, as does everything on a machine without AVX-512.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

/// Rows of a panel (three vectors of 8).
pub(super) const MR: usize = 24;
/// Columns of `Y` per kernel call.
pub(super) const NR: usize = 8;

/// The table `T` (`bl × k`), column-major, and its packed panels.
pub(super) struct Table {
    /// `T`, column-major, `bl × k`.
    t: Vec<f64>,
    bl: usize,
    k: usize,
    /// `⌊bl / MR⌋` panels of `MR × k`: `packed[p·MR·k + q·MR + i] = T[p·MR + i, q]`.
    packed: Vec<f64>,
    /// The AVX-512 kernel's instruction set, if this machine has it.
    arch: Option<pulp::x86::V4>,
}

impl Table {
    /// Takes `t` (`bl × k`, column-major) and packs it (only if the kernel can run: otherwise
    /// the products are faer's alone).
    pub fn new(t: Vec<f64>, bl: usize, k: usize) -> Self {
        assert_eq!(t.len(), bl * k);
        let arch = kernel_arch();
        let np = bl / MR;
        let mut packed = Vec::new();
        if arch.is_some() && np > 0 {
            packed = vec![0.0; np * MR * k];
            for p in 0..np {
                for q in 0..k {
                    let src = &t[q * bl + p * MR..q * bl + (p + 1) * MR];
                    packed[(p * k + q) * MR..(p * k + q + 1) * MR].copy_from_slice(src);
                }
            }
        }
        Table {
            t,
            bl,
            k,
            packed,
            arch,
        }
    }

    /// `T` as a matrix view.
    pub fn t(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.t, self.bl, self.k)
    }

    /// `y = T[..rows, ..w] · g`: `y` is `rows × nb` column-major (column stride `rows`),
    /// `g` is `w × nb` column-major (column stride `w`), `rows ≤ bl`, `w ≤ k`.
    pub fn product(&self, y: &mut [f64], rows: usize, g: &[f64], w: usize, nb: usize) {
        assert!(rows <= self.bl && w <= self.k);
        assert!(y.len() == rows * nb && g.len() == w * nb);
        let gm = MatRef::from_column_major_slice(g, w, nb);
        let tt = self.t().subrows(0, rows).subcols(0, w);
        let np = if self.arch.is_some() { rows / MR } else { 0 };
        let nt = if np > 0 { nb / NR } else { 0 };
        if let (true, Some(arch)) = (nt > 0, self.arch) {
            pulp::Simd::vectorize(
                arch,
                Panels {
                    packed: &self.packed,
                    k: self.k,
                    np,
                    nt,
                    w,
                    g,
                    y: &mut *y,
                    rows,
                },
            );
        }
        let r0 = np * MR;
        let c0 = nt * NR;
        let mut ym = MatMut::from_column_major_slice_mut(y, rows, nb);
        // Rows below the panels, every column.
        if r0 < rows {
            matmul(
                ym.as_mut().subrows_mut(r0, rows - r0),
                Accum::Replace,
                tt.subrows(r0, rows - r0),
                gm,
                1.0,
                Par::Seq,
            );
        }
        // Columns right of the tiles, the panels' rows.
        if c0 < nb && r0 > 0 {
            matmul(
                ym.subrows_mut(0, r0).subcols_mut(c0, nb - c0),
                Accum::Replace,
                tt.subrows(0, r0),
                gm.subcols(c0, nb - c0),
                1.0,
                Par::Seq,
            );
        }
    }
}

/// The kernel's instruction set at run time: pulp's x86-64-v4 (AVX-512 F/BW/CD/DQ/VL, FMA).
fn kernel_arch() -> Option<pulp::x86::V4> {
    #[cfg(target_arch = "x86_64")]
    {
        pulp::x86::V4::try_new()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        None
    }
}

/// `Y[..np·MR, ..nt·NR] = T · G` by [`tile`]s, panel by panel (a panel stays in L1 while the
/// tiles of its rows pass over `G`); a pulp operation, compiled for AVX-512 inside
/// `V4::vectorize`.
struct Panels<'a> {
    /// The packed table (panels of `MR × k`).
    packed: &'a [f64],
    k: usize,
    /// Panels and tiles to compute.
    np: usize,
    nt: usize,
    /// Columns of the table used, `G`'s rows.
    w: usize,
    /// `G`: `w × nb`, column-major.
    g: &'a [f64],
    /// `Y`: `rows × nb`, column-major.
    y: &'a mut [f64],
    rows: usize,
}

impl pulp::WithSimd for Panels<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        assert_eq!(3 * S::F64_LANES, MR, "the tile is three vectors of 8");
        let Panels {
            packed,
            k,
            np,
            nt,
            w,
            g,
            y,
            rows,
        } = self;
        for p in 0..np {
            let panel = &packed[p * MR * k..p * MR * k + MR * w];
            for c in 0..nt {
                tile(
                    simd,
                    panel,
                    &g[c * NR * w..(c + 1) * NR * w],
                    w,
                    y,
                    rows,
                    c * NR,
                    p * MR,
                );
            }
        }
    }
}

/// One `MR × NR` block of `Y`: rows `r0..r0 + MR`, columns `c0..c0 + NR`,
/// `y[i, j] = Σ_{q<w} panel[q·MR + i] · g[q + j·w]`, summed in order q = 0, 1, … with one
/// fused multiply–add per term. The 24 accumulators stay in registers: per q, three loads,
/// eight broadcasts, 24 `mul_add`s.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn tile<S: pulp::Simd>(
    simd: S,
    panel: &[f64],
    g: &[f64],
    w: usize,
    y: &mut [f64],
    rows: usize,
    c0: usize,
    r0: usize,
) {
    let gc: [&[f64]; NR] = std::array::from_fn(|j| &g[j * w..(j + 1) * w]);
    let mut acc = [simd.splat_f64s(0.0); 3 * NR];
    for q in 0..w {
        let (x, _) = S::as_simd_f64s(&panel[q * MR..(q + 1) * MR]);
        let (x0, x1, x2) = (x[0], x[1], x[2]);
        for j in 0..NR {
            let b = simd.splat_f64s(gc[j][q]);
            acc[3 * j] = simd.mul_add_e_f64s(x0, b, acc[3 * j]);
            acc[3 * j + 1] = simd.mul_add_e_f64s(x1, b, acc[3 * j + 1]);
            acc[3 * j + 2] = simd.mul_add_e_f64s(x2, b, acc[3 * j + 2]);
        }
    }
    for j in 0..NR {
        let at = (c0 + j) * rows + r0;
        let (d, _) = S::as_mut_simd_f64s(&mut y[at..at + MR]);
        d[0] = acc[3 * j];
        d[1] = acc[3 * j + 1];
        d[2] = acc[3 * j + 2];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::uniform;

    /// `Σ_{q<w} t_iq g_qj` summed in order q = 0, 1, … with one `mul_add` per term: what the
    /// kernel computes for every entry of a tile.
    fn sequential(t: MatRef<'_, f64>, g: &[f64], w: usize, i: usize, j: usize) -> (f64, f64) {
        let mut acc = 0.0_f64;
        let mut mag = 0.0_f64;
        for q in 0..w {
            acc = t[(i, q)].mul_add(g[q + j * w], acc);
            mag += (t[(i, q)] * g[q + j * w]).abs();
        }
        (acc, mag)
    }

    /// Against the plain sum, on shapes that cross every edge: rows below, at and past a
    /// panel (24), columns below, at and past a tile (8), prefixes w of the table's k columns.
    /// Tile entries equal the sequential `mul_add` sum bit for bit; every entry (faer's edges
    /// too) lies within `2wε Σ|t g|` of it (the dot product's rounding bound, twice).
    #[test]
    fn product_equals_the_sequential_sum_on_every_edge() {
        let mut st = 0x7AB1_E5EE_D000_0001_u64;
        let mut tiles = 0usize;
        for &(bl, k) in &[
            (1usize, 3usize),
            (23, 5),
            (24, 8),
            (25, 50),
            (48, 2),
            (1030, 51),
        ] {
            let t: Vec<f64> = (0..bl * k).map(|_| 2.0 * uniform(&mut st) - 1.0).collect();
            let table = Table::new(t, bl, k);
            let tm = table.t();
            for &nb in &[1usize, 7, 8, 9, 17] {
                for w in [1, k / 2 + 1, k] {
                    for rows in [bl, bl.saturating_sub(7).max(1)] {
                        let g: Vec<f64> =
                            (0..w * nb).map(|_| 4.0 * uniform(&mut st) - 2.0).collect();
                        let mut y = vec![f64::NAN; rows * nb];
                        table.product(&mut y, rows, &g, w, nb);
                        let np = if table.arch.is_some() { rows / MR } else { 0 };
                        let nt = if np > 0 { nb / NR } else { 0 };
                        for j in 0..nb {
                            for i in 0..rows {
                                let (want, mag) = sequential(tm, &g, w, i, j);
                                let got = y[i + j * rows];
                                if i < np * MR && j < nt * NR {
                                    tiles += 1;
                                    assert_eq!(
                                        got.to_bits(),
                                        want.to_bits(),
                                        "bl {bl} w {w} nb {nb} ({i}, {j})"
                                    );
                                } else {
                                    let bound = 2.0 * w as f64 * f64::EPSILON * mag;
                                    assert!(
                                        (got - want).abs() <= bound,
                                        "bl {bl} w {w} nb {nb} ({i}, {j}): {got} vs {want}"
                                    );
                                }
                            }
                        }
                    }
                }
            }
        }
        if kernel_arch().is_some() {
            assert!(tiles > 10_000, "only {tiles} tile entries checked");
        }
    }
}
