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
    let rigid_dirs = r.rigid_body_directions();
    let rigid = rigid_body_shapes(&rigid_dirs, &r.basis);
    // Roots at the origin: two per rigid-body direction that no damper touches, one per
    // damped one (its pair splits into 0 and −c/m); counted from the structure (the rank of
    // the damper pattern on the rigid directions), never guessed from their size — the
    // eigensolver returns a double root anywhere up to ~√ε·max|λ|, so a size threshold would
    // hide genuine low modes of a very stiff model.
    let damped_rigid = if rigid_dirs.ncols() == 0 {
        0
    } else {
        let p = &rigid_dirs.transpose() * &r.c_pattern * &rigid_dirs;
        crate::psd::psd_split(&crate::system::symmetrize(p))
            .pivots
            .len()
    };
    let at_origin = (2 * rigid.len() - damped_rigid).min(n);
    let mut by_size: Vec<usize> = (0..n).collect();
    by_size.sort_by(|&a, &b| lams[a].norm().total_cmp(&lams[b].norm()));
    let mut drop = vec![false; n];
    for &i in by_size.iter().take(at_origin) {
        drop[i] = true;
    }
    check_eigenvalues(&lams, &drop, wmax, n)?;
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
        // An undamped mode's real part is rounding noise of either sign: within the
        // eigensolver's backward error (as in `check_eigenvalues`) it is zero, so that an
        // undamped model shows ζ = 0, not −0.00000.
        let noise = 1e3 * (n as f64) * f64::EPSILON * wmax;
        let lam = if lam.re.abs() <= noise.min(1e-9 * r_abs) {
            C64::new(0.0, lam.im)
        } else {
            lam
        };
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
            // `+ 0.0` turns −0 into 0 (an undamped mode prints as 0, not −0).
            damping_ratio: -lam.re / r_abs + 0.0,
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

/// The guards on the eigenvalues of a passive model: all finite; the rigid-body roots that
/// were removed by count really are near the origin (below 1e-3 of the lowest kept root, or
/// 1e-6 of the largest); and no remaining
/// root grows, `Re λ ≤ tol`, with `tol` the eigensolver's backward error `n·ε·max|λ|` (a
/// generous multiple of it) plus `1e-9·|λ|`. A failure is a numerical one (a passive model
/// has no growing mode), reported as [`Error::Untrusted`] instead of printed.
fn check_eigenvalues(lams: &[C64], drop: &[bool], wmax: f64, n: usize) -> Result<()> {
    let what = || format!("the damped modes of a {n}-state system");
    let min_kept = lams
        .iter()
        .zip(drop)
        .filter(|(_, &d)| !d)
        .map(|(l, _)| l.norm())
        .fold(f64::INFINITY, f64::min);
    if let Some(l) = lams
        .iter()
        .find(|l| !(l.re.is_finite() && l.im.is_finite()))
    {
        return Err(Error::Untrusted {
            what: what(),
            condition: format!("the eigensolver returned a non-finite eigenvalue ({l})"),
        });
    }
    for (l, &d) in lams.iter().zip(drop) {
        // The roots removed by count must lie well below the lowest kept one (a rigid-body
        // double root scatters to ~√ε of the spectrum's scale, far below any real mode);
        // when every root is a rigid-body one there is nothing to compare with.
        let near = (1e-3 * min_kept).max(1e-6 * wmax);
        if d && min_kept.is_finite() && l.norm() > near {
            return Err(Error::Untrusted {
                what: what(),
                condition: format!(
                    "a rigid-body root is at |λ| = {:.3e} rad/s, not near 0 (lowest vibration \
                     root {:.3e}, largest {:.3e})",
                    l.norm(),
                    min_kept,
                    wmax
                ),
            });
        }
        let tol = 1e3 * (n as f64) * f64::EPSILON * wmax + 1e-9 * l.norm();
        // A kept root smaller than the eigensolver's resolution (its backward error, as
        // `tol`) cannot be told from 0: a near-zero mode (a spring or damper so soft beside
        // the rest that only its existence is known) — say so rather than list noise.
        if !d && l.norm() <= 1e3 * (n as f64) * f64::EPSILON * wmax {
            return Err(Error::Untrusted {
                what: what(),
                condition: format!(
                    "a root at |λ| = {:.3e} rad/s lies below the eigensolver's resolution \
                     ({:.3e} rad/s beside a largest root of {:.3e}): the model's values span \
                     too many decades for this near-zero mode to be resolved",
                    l.norm(),
                    1e3 * (n as f64) * f64::EPSILON * wmax,
                    wmax
                ),
            });
        }
        if !d && l.re > tol {
            return Err(Error::Untrusted {
                what: what(),
                condition: format!(
                    "a mode grows (λ = {:.4e}{:+.4e}i rad/s, damping ratio {:.3e}), which a \
                     passive model cannot do: the eigenproblem is too ill-conditioned",
                    l.re,
                    l.im,
                    -l.re / l.norm()
                ),
            });
        }
    }
    Ok(())
}

/// The rigid-body directions (reduced coordinates), mapped to the original coordinates.
fn rigid_body_shapes(dirs: &DMatrix<f64>, basis: &DMatrix<f64>) -> Vec<Vec<f64>> {
    let cols: Vec<DVector<f64>> = (0..dirs.ncols()).map(|i| basis * dirs.column(i)).collect();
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
