//! Damped modes: eigenvalues and eigenvectors of the first-order system matrix.
//!
//! For each eigenvalue λ of A (see [`crate::statespace`]):
//!
//! ```text
//! f_n = |λ| / 2π  (undamped natural frequency, Hz),   f_d = |Im λ| / 2π  (damped, Hz),
//! ζ = −Re λ / |λ|  (damping ratio),
//! ```
//!
//! each complex-conjugate pair listed once (Im λ > 0), real roots (overdamped or first-order
//! motion) listed individually with ζ = 1. Roots with `|λ| ≤ 1e-6·max|λ|` belong to
//! rigid-body motion: they are not listed as modes; instead the rigid-body modes are reported
//! as the null space of the stiffness matrix on the constraint-reduced coordinates (a free
//! body's translation has no frequency, only a shape). Eigenvectors come from faer's
//! non-symmetric eigensolver (`Mat::eigen`), applied to the balanced, condensed A, so the
//! banded-pencil QZ pitfall recorded in `shared/ECOSYSTEM.md` does not arise.

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};
use crate::frf::C64;
use crate::statespace::StateSpace;
use crate::system::LinearModel;

/// One damped mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// The eigenvalue λ, rad/s.
    pub eigenvalue: C64,
    /// |λ|/2π, Hz.
    pub frequency_hz: f64,
    /// |Im λ|/2π, Hz.
    pub damped_frequency_hz: f64,
    /// −Re λ/|λ|.
    pub damping_ratio: f64,
    /// Displacement shape on the original coordinates, scaled so that its largest entry is 1.
    pub shape: Vec<C64>,
}

/// All modes of a model.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    /// Coordinate names, the order of every shape.
    pub coordinates: Vec<String>,
    /// The vibration modes, by increasing frequency.
    pub modes: Vec<Mode>,
    /// Rigid-body mode shapes (largest entry 1), one per zero-stiffness direction.
    pub rigid_body: Vec<Vec<f64>>,
}

/// Damped modes of a model.
pub fn modes(model: &LinearModel) -> Result<Modes> {
    let r = model.reduce()?;
    let ss = StateSpace::from_reduced(model, &r)?;
    let n = ss.n_states();
    let a = faer::Mat::<f64>::from_fn(n, n, |i, j| ss.a[(i, j)]);
    let evd = a.eigen().map_err(|e| Error::Eigen {
        what: format!("damped modes of a {n}-state system: {e:?}"),
    })?;
    let s = evd.S();
    let u = evd.U();
    let lams: Vec<C64> = (0..n).map(|i| C64::new(s[i].re, s[i].im)).collect();
    let wmax = lams.iter().map(|z| z.norm()).fold(0.0_f64, f64::max);
    // Rigid-body roots: counted from the structure, not guessed from their size. Each
    // rigid-body direction of K that no damper touches gives a double root at 0, which the
    // eigensolver returns anywhere up to ~√ε·max|λ| (so a size threshold would hide genuine
    // low modes of a very stiff model): the 2·n_rigid roots nearest 0 are removed. If a
    // damper does act on a rigid direction, its roots are split (0 and −c/m) and the
    // threshold 1e-6·max|λ| is used instead.
    let rigid = rigid_body_shapes(&r.k, &r.basis);
    let undamped_rigid = rigid_null_is_undamped(&r.k, &r.c);
    let mut by_size: Vec<usize> = (0..n).collect();
    by_size.sort_by(|&a, &b| lams[a].norm().total_cmp(&lams[b].norm()));
    let mut drop = vec![false; n];
    if undamped_rigid {
        for &i in by_size.iter().take((2 * rigid.len()).min(n)) {
            drop[i] = true;
        }
    } else {
        for i in 0..n {
            drop[i] = lams[i].norm() <= 1e-6 * wmax;
        }
    }
    let mut out = Vec::new();
    for (j, &lam) in lams.iter().enumerate() {
        let r_abs = lam.norm();
        if drop[j] || r_abs == 0.0 {
            continue;
        }
        let is_real = lam.im.abs() <= 1e-9 * r_abs;
        if !is_real && lam.im < 0.0 {
            continue;
        }
        let lam = if is_real { C64::new(lam.re, 0.0) } else { lam };
        let nz = ss.z_of_x.nrows();
        let mut shape: Vec<C64> = (0..nz)
            .map(|i| {
                let mut acc = C64::new(0.0, 0.0);
                for k in 0..n {
                    acc += C64::new(u[(k, j)].re, u[(k, j)].im) * ss.z_of_x[(i, k)];
                }
                acc
            })
            .collect();
        normalize(&mut shape);
        out.push(Mode {
            eigenvalue: lam,
            frequency_hz: r_abs / (2.0 * std::f64::consts::PI),
            damped_frequency_hz: lam.im.abs() / (2.0 * std::f64::consts::PI),
            damping_ratio: -lam.re / r_abs,
            shape,
        });
    }
    out.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    Ok(Modes {
        coordinates: model.coordinates().to_vec(),
        modes: out,
        rigid_body: rigid,
    })
}

fn normalize(shape: &mut [C64]) {
    let big = shape
        .iter()
        .cloned()
        .max_by(|a, b| a.norm().total_cmp(&b.norm()));
    if let Some(big) = big {
        if big.norm() > 0.0 {
            for x in shape.iter_mut() {
                *x /= big;
                // Tidy rounding noise in the phase of entries that are exactly in or out of
                // phase (undamped modes): leave genuinely complex shapes alone.
                if x.im.abs() < 1e-12 * x.norm().max(1e-300) {
                    x.im = 0.0;
                }
            }
        }
    }
}

/// Whether the damping leaves the stiffness's null space alone (‖C v‖ ≈ 0 for every v with
/// K v = 0), so that each rigid-body direction is a double root at 0.
fn rigid_null_is_undamped(k: &DMatrix<f64>, c: &DMatrix<f64>) -> bool {
    let eig = k.clone().symmetric_eigen();
    let max = eig.eigenvalues.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let cn = c.norm();
    (0..k.nrows())
        .filter(|&i| eig.eigenvalues[i].abs() <= 1e-10 * max || max == 0.0)
        .all(|i| (c * eig.eigenvectors.column(i)).norm() <= 1e-10 * cn.max(f64::MIN_POSITIVE))
}

/// Null space of the reduced stiffness (eigenvalues ≤ 1e-10·max), mapped to coordinates.
fn rigid_body_shapes(k: &DMatrix<f64>, basis: &DMatrix<f64>) -> Vec<Vec<f64>> {
    let n = k.nrows();
    let eig = k.clone().symmetric_eigen();
    let max = eig.eigenvalues.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let cols: Vec<DVector<f64>> = (0..n)
        .filter(|&i| eig.eigenvalues[i].abs() <= 1e-10 * max || max == 0.0)
        .map(|i| basis * eig.eigenvectors.column(i))
        .collect();
    if cols.is_empty() {
        return vec![];
    }
    // The null space's eigenvectors are an arbitrary basis. Make it readable: pick one pivot
    // coordinate per mode (Gaussian elimination with complete pivoting on the basis) and
    // combine the vectors so that each mode is 1 at its own pivot and 0 at the others — for
    // a free body, one unit translation or rotation each, the rest following rigidly.
    let z = DMatrix::from_columns(&cols);
    let r = z.ncols();
    let mut work = z.clone();
    let mut pivots = Vec::with_capacity(r);
    let mut used_cols = vec![false; r];
    for _ in 0..r {
        let (mut bi, mut bj, mut bv) = (0, 0, -1.0);
        for i in 0..work.nrows() {
            if pivots.contains(&i) {
                continue;
            }
            for j in 0..r {
                if !used_cols[j] && work[(i, j)].abs() > bv {
                    (bi, bj, bv) = (i, j, work[(i, j)].abs());
                }
            }
        }
        used_cols[bj] = true;
        pivots.push(bi);
        let p = work[(bi, bj)];
        for j in 0..r {
            if j != bj {
                let f = work[(bi, j)] / p;
                for i in 0..work.nrows() {
                    let v = work[(i, bj)];
                    work[(i, j)] -= f * v;
                }
            }
        }
    }
    let sel = DMatrix::from_fn(r, r, |a, b| z[(pivots[a], b)]);
    let combined = match sel.try_inverse() {
        Some(inv) => &z * inv,
        None => z,
    };
    (0..r)
        .map(|c| {
            let col = combined.column(c);
            let big = col
                .iter()
                .cloned()
                .fold(0.0_f64, |m, v| if v.abs() > m.abs() { v } else { m });
            let big = if big == 0.0 { 1.0 } else { big };
            col.iter()
                .map(|v| {
                    let x = v / big;
                    if x.abs() < 1e-12 {
                        0.0
                    } else {
                        x
                    }
                })
                .collect()
        })
        .collect()
}
