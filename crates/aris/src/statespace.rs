//! First-order (state-space) form of a reduced model, with massless coordinates condensed.
//!
//! The reduced equations `M q̈ + C q̇ + K q = B u` may have a singular M (a pendulum bar
//! without inertia, a bearing point). Because M and C are positive semi-definite, the
//! coordinates split exactly (by the eigenvectors of M, then of C on M's null space) into
//!
//! * massive directions `y_m` (second order),
//! * massless but damped directions `y_d` (first order: `C_dd ẏ_d + … = …`),
//! * massless and undamped directions `y_a` (algebraic: `K_aa y_a = B_a u − K_aw w`, static
//!   condensation, exact at every frequency because nothing else acts on them).
//!
//! The state is `x = [y_m, ẏ_m, y_d]` and
//!
//! ```text
//! ẋ = A x + B u,     y = C x + D u.
//! ```
//!
//! The state is then balanced by a diagonal similarity (Parlett–Reinsch, powers of two) so
//! that eigenvalues and zeros are computed accurately when stiffnesses span many decades.
//! Outputs that would need a derivative of the input (accelerations of massless points that a
//! force acts on directly) are reported as [`Error::ImproperOutput`].

use nalgebra::{DMatrix, RowDVector};

use crate::error::{Error, Result};
use crate::frf::C64;
use crate::psd::{psd_split, psd_split_scaled, spd_inverse, unit_columns};
use crate::system::{symmetrize, LinearModel, Reduced};

fn sub(a: &DMatrix<f64>, l: &DMatrix<f64>, r: &DMatrix<f64>) -> DMatrix<f64> {
    l.transpose() * a * r
}

/// `y(s) (M s² + C s + K)⁻¹ B` on the reduced coordinates, every output × input, with
/// `y(s) = d + s v + s² a` (the reference the state-space form is checked against).
///
/// Also returns, per output and input, `‖y(s)‖·‖q‖`: the size of the terms the value is summed
/// from, the scale of its rounding error when the path itself cancels (a transfer that is
/// identically zero comes out as noise of that size from either path).
fn direct_at_s(r: &Reduced, s: C64) -> Option<(DMatrix<C64>, DMatrix<f64>)> {
    let n = r.m.nrows();
    let z = DMatrix::from_fn(n, n, |i, j| {
        s * s * r.m[(i, j)] + s * r.c[(i, j)] + r.k[(i, j)]
    });
    let x = z.lu().solve(&r.b.map(|x| C64::new(x, 0.0)))?;
    let ny = r.outputs.len();
    let mut h = DMatrix::zeros(ny, r.b.ncols());
    let mut terms = DMatrix::zeros(ny, r.b.ncols());
    for (o, out) in r.outputs.iter().enumerate() {
        let y: Vec<C64> = (0..n)
            .map(|k| out.displacement[k] + s * out.velocity[k] + s * s * out.acceleration[k])
            .collect();
        let ynorm = y.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
        for i in 0..r.b.ncols() {
            let mut acc = C64::new(0.0, 0.0);
            for k in 0..n {
                acc += y[k] * x[(k, i)];
            }
            h[(o, i)] = acc;
            terms[(o, i)] = ynorm * x.column(i).norm();
        }
    }
    let ok = h.iter().all(|z| z.re.is_finite() && z.im.is_finite())
        && terms.iter().all(|t| t.is_finite());
    ok.then_some((h, terms))
}

/// `ẋ = A x + B u`, `y = C x + D u`, plus the map from the state to the original coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// System matrix (nx × nx), balanced.
    pub a: DMatrix<f64>,
    /// Input matrix (nx × nu).
    pub b: DMatrix<f64>,
    /// Output matrix (ny × nx), one row per model output (rows of improper outputs are zero).
    pub c: DMatrix<f64>,
    /// Feedthrough (ny × nu).
    pub d: DMatrix<f64>,
    /// Original coordinates from the state: `z = Z x + Z_u u` (this is `Z`, n × nx).
    pub z_of_x: DMatrix<f64>,
    /// `Z_u` of `z = Z x + Z_u u` (n × nu): the statically condensed coordinates' direct
    /// response to the input.
    pub z_of_u: DMatrix<f64>,
    /// Which outputs have a proper state-space form (false: they need u̇).
    pub proper: Vec<bool>,
    /// Number of massive directions (second-order); the state has 2·n_m + n_d entries.
    pub n_massive: usize,
    /// Number of massless damped directions (first-order).
    pub n_damped: usize,
}

impl StateSpace {
    /// The state-space form of a model (constraints eliminated, massless coordinates condensed).
    pub fn new(model: &LinearModel) -> Result<Self> {
        let r = model.reduce()?;
        Self::from_reduced(model, &r)
    }

    /// As [`StateSpace::new`], from an already reduced model.
    ///
    /// The splits into massive, damped-massless and algebraic directions are made on the
    /// unit-weight patterns of M and C ([`Reduced::m_pattern`]: geometry, not values) by a
    /// Jacobi-scaled pivoted Cholesky, zero decided against the whole pattern's scale, so they
    /// depend neither on units, nor on the values' spread, nor on how the constraint reduction
    /// mixed the coordinates. The result is checked before it is returned: every
    /// entry finite, and the state-space transfer matrix equal to the direct solve of
    /// `(M s² + C s + K) q = B u` at three test points in the right half-plane (where a
    /// passive model has no poles) to 1e-7 relative; otherwise [`Error::Untrusted`].
    pub fn from_reduced(model: &LinearModel, r: &Reduced) -> Result<Self> {
        let n = r.m.nrows();
        let nu = r.b.ncols();
        let finite = |m: &DMatrix<f64>| m.iter().all(|x| x.is_finite());
        if !(finite(&r.m) && finite(&r.c) && finite(&r.k) && finite(&r.b)) {
            return Err(Error::Untrusted {
                what: "the assembled matrices".into(),
                condition: "an entry of M, C, K or B overflowed to infinity or NaN".into(),
            });
        }
        let max_diag = |m: &DMatrix<f64>| (0..m.nrows()).map(|i| m[(i, i)]).fold(0.0, f64::max);
        // Massive directions: pivot coordinates of M; massless: M's null space N0.
        let ms = psd_split(&r.m_pattern);
        if ms.pivots.is_empty() {
            return Err(Error::NoInertia);
        }
        let um = unit_columns(n, &ms.pivots);
        let n0 = ms.null;
        // On N0: damped (pivots of N0ᵀ C N0) and algebraic (its null space) directions. Zero
        // is decided against the scale of the whole C, not of the projection.
        let c00 = symmetrize(n0.transpose() * &r.c_pattern * &n0);
        let cs = psd_split_scaled(&c00, Some(max_diag(&r.c_pattern).max(1.0)));
        let ud = &n0 * unit_columns(n0.ncols(), &cs.pivots);
        let ua = &n0 * &cs.null;
        let (nm, nd) = (um.ncols(), ud.ncols());
        let unrestrained = |cols: &DMatrix<f64>| {
            // Name the original coordinates that the singular directions move most.
            let z = &r.basis * cols;
            let mut names: Vec<String> = Vec::new();
            for j in 0..z.ncols() {
                let col = z.column(j);
                let max = col.amax();
                for i in 0..col.len() {
                    if col[i].abs() > 0.1 * max && !names.contains(&model.coordinates()[i]) {
                        names.push(model.coordinates()[i].clone());
                    }
                }
            }
            Error::Unrestrained {
                coordinates: names.join(", "),
            }
        };
        // w = [y_m, y_d] directions, and the algebraic ones.
        let mut uw = DMatrix::zeros(n, nm + nd);
        uw.columns_mut(0, nm).copy_from(&um);
        uw.columns_mut(nm, nd).copy_from(&ud);
        let nw = nm + nd;
        // Static condensation of y_a: K_aa y_a = B_a u − K_aw w, so y_a = −G w + H u.
        let kaa = symmetrize(sub(&r.k, &ua, &ua));
        let kaa_inv = spd_inverse(&kaa).ok_or_else(|| {
            // Name the algebraic directions the stiffness does not hold.
            let kp = symmetrize(sub(&r.k_pattern, &ua, &ua));
            let ks = psd_split_scaled(&kp, Some(max_diag(&r.k_pattern).max(1.0)));
            if ks.null.ncols() > 0 {
                unrestrained(&(&ua * &ks.null))
            } else {
                Error::Untrusted {
                    what: "the static condensation of massless, undamped coordinates".into(),
                    condition: "their stiffness matrix is singular to working precision after \
                                scaling (stiffnesses on nearly dependent combinations)"
                        .into(),
                }
            }
        })?;
        let kaw = sub(&r.k, &ua, &uw);
        let ba = ua.transpose() * &r.b;
        let g = &kaa_inv * &kaw; // na × nw
        let h = &kaa_inv * &ba; // na × nu
        let kww = sub(&r.k, &uw, &uw);
        let kwa = kaw.transpose();
        let kt = &kww - &kwa * &g; // condensed stiffness
        let bt = uw.transpose() * &r.b - &kwa * &h; // condensed input
        let mmm = symmetrize(sub(&r.m, &um, &um));
        let cww = symmetrize(sub(&r.c, &uw, &uw));
        let mmm_inv = spd_inverse(&mmm).ok_or_else(|| Error::Untrusted {
            what: "the mass matrix".into(),
            condition: "its massive part is singular to working precision after scaling \
                        (inertias on nearly dependent combinations)"
                .into(),
        })?;
        let cdd = cww.view((nm, nm), (nd, nd)).into_owned();
        let cdd_inv = spd_inverse(&cdd).ok_or_else(|| unrestrained(&ud))?;
        let cmm = cww.view((0, 0), (nm, nm)).into_owned();
        let cmd = cww.view((0, nm), (nm, nd)).into_owned();
        let cdm = cww.view((nm, 0), (nd, nm)).into_owned();
        let nx = 2 * nm + nd;
        // Selections: x = [y_m (0..nm), v (nm..2nm), y_d (2nm..nx)].
        let mut sw = DMatrix::zeros(nw, nx); // w from x
        for j in 0..nm {
            sw[(j, j)] = 1.0;
        }
        for j in 0..nd {
            sw[(nm + j, 2 * nm + j)] = 1.0;
        }
        let mut sv = DMatrix::zeros(nm, nx);
        for j in 0..nm {
            sv[(j, nm + j)] = 1.0;
        }
        let ktm = kt.rows(0, nm).into_owned();
        let ktd = kt.rows(nm, nd).into_owned();
        let btm = bt.rows(0, nm).into_owned();
        let btd = bt.rows(nm, nd).into_owned();
        // ẏ_d = C_dd⁻¹ (B̃_d u − K̃_d w − C_dm v)
        let rd = -(&cdd_inv * (&ktd * &sw + &cdm * &sv));
        let rd_u = &cdd_inv * &btd;
        // v̇ = M_mm⁻¹ (B̃_m u − K̃_m w − C_mm v − C_md ẏ_d)
        let rv = -(&mmm_inv * (&ktm * &sw + &cmm * &sv + &cmd * &rd));
        let rv_u = &mmm_inv * (&btm - &cmd * &rd_u);
        let mut a = DMatrix::zeros(nx, nx);
        let mut b = DMatrix::zeros(nx, nu);
        a.rows_mut(0, nm).copy_from(&sv);
        a.rows_mut(nm, nm).copy_from(&rv);
        b.rows_mut(nm, nm).copy_from(&rv_u);
        a.rows_mut(2 * nm, nd).copy_from(&rd);
        b.rows_mut(2 * nm, nd).copy_from(&rd_u);
        // q = W y,  y = [w; y_a],  w = Sw x,  y_a = −G w + H u.
        let pq = &uw * &sw - &ua * (&g * &sw); // n × nx
        let pu = &ua * &h; // n × nu
        let vq = &pq * &a;
        let vu = &pq * &b;
        let aq = &vq * &a;
        let au = &vq * &b;
        let ny = r.outputs.len();
        let mut c = DMatrix::zeros(ny, nx);
        let mut d = DMatrix::zeros(ny, nu);
        let mut proper = vec![true; ny];
        let tiny = |row: &RowDVector<f64>, m: &DMatrix<f64>, j: usize| {
            let s = (row * m.column(j))[0];
            let scale = row.abs() * m.column(j).abs();
            s.abs() > 1e-10 * scale[0] && scale[0] > 0.0
        };
        for (o, out) in r.outputs.iter().enumerate() {
            let (rdisp, rvel, racc) = (&out.displacement, &out.velocity, &out.acceleration);
            proper[o] =
                (0..nu).all(|j| !(tiny(rvel, &pu, j) || tiny(racc, &pu, j) || tiny(racc, &vu, j)));
            if proper[o] {
                c.set_row(o, &(rdisp * &pq + rvel * &vq + racc * &aq));
                d.set_row(o, &(rdisp * &pu + rvel * &vu + racc * &au));
            }
        }
        if !(finite(&a) && finite(&b) && finite(&c) && finite(&d)) {
            return Err(Error::Untrusted {
                what: "the state-space form".into(),
                condition: "an entry overflowed (stiffness over mass or damping beyond the range \
                            of floating point)"
                    .into(),
            });
        }
        // Balance: A ← D⁻¹ A D.
        let scale = balance(&a);
        let mut ab = a.clone();
        for i in 0..nx {
            for j in 0..nx {
                ab[(i, j)] = a[(i, j)] * scale[j] / scale[i];
            }
        }
        let mut bb = b.clone();
        for i in 0..nx {
            bb.row_mut(i).scale_mut(1.0 / scale[i]);
        }
        let mut cb = c.clone();
        let mut zx = &r.basis * &pq;
        for j in 0..nx {
            cb.column_mut(j).scale_mut(scale[j]);
            zx.column_mut(j).scale_mut(scale[j]);
        }
        let ss = StateSpace {
            a: ab,
            b: bb,
            c: cb,
            d,
            z_of_x: zx,
            z_of_u: &r.basis * &pu,
            proper,
            n_massive: nm,
            n_damped: nd,
        };
        ss.check_against_direct(r, &mmm, &kt)?;
        Ok(ss)
    }

    /// Compares `C (sI − A)⁻¹ B + D` with the direct second-order solve at three points of
    /// the right half-plane, `s = ω₀ e^{iπ/3}·{1, 1/30, 30}`, ω₀ the geometric mean of the
    /// massive directions' `√(K̃_ii / M_ii)` (a frequency inside the model's band).
    fn check_against_direct(
        &self,
        r: &Reduced,
        mmm: &DMatrix<f64>,
        kt: &DMatrix<f64>,
    ) -> Result<()> {
        let nm = self.n_massive;
        let logs: Vec<f64> = (0..nm)
            .filter(|&i| kt[(i, i)] > 0.0 && mmm[(i, i)] > 0.0)
            .map(|i| 0.5 * (kt[(i, i)] / mmm[(i, i)]).ln())
            .collect();
        let w0 = if logs.is_empty() {
            1.0
        } else {
            (logs.iter().sum::<f64>() / logs.len() as f64).exp()
        };
        // Three points on the 60° ray of the right half-plane, a decade and a half either
        // side of ω₀: the condensation's errors show at the model's own frequencies, the
        // cancellation of a badly scaled form below them.
        for factor in [1.0, 1.0 / 30.0, 30.0] {
            let s = C64::from_polar(w0 * factor, std::f64::consts::FRAC_PI_3);
            self.check_at(r, s)?;
        }
        Ok(())
    }

    /// One point of [`StateSpace::check_against_direct`].
    fn check_at(&self, r: &Reduced, s: C64) -> Result<()> {
        let (Some(hs), Some((hd, terms))) = (self.transfer_matrix_at_s(s), direct_at_s(r, s))
        else {
            return Err(Error::Untrusted {
                what: "the state-space form".into(),
                condition: format!(
                    "its transfer matrix is singular at the test point s = {:.4e}{:+.4e}i rad/s",
                    s.re, s.im
                ),
            });
        };
        for o in 0..self.c.nrows() {
            if !self.proper[o] {
                continue;
            }
            let scale = (0..hd.ncols())
                .map(|i| hd[(o, i)].norm())
                .fold(0.0, f64::max);
            let floor = (0..hd.ncols()).map(|i| terms[(o, i)]).fold(0.0, f64::max);
            for i in 0..hd.ncols() {
                let err = (hs[(o, i)] - hd[(o, i)]).norm();
                // 1e-7 of the path's size (a margin for the frequencies between the test
                // points, where the results are promised to 1e-6), or 1e-9 of the terms it is
                // summed from when the
                // path cancels (then both sides are rounding noise of that size).
                let agrees = err <= 1e-7 * scale + 1e-9 * floor || (scale == 0.0 && err == 0.0);
                if !agrees {
                    return Err(Error::Untrusted {
                        what: "the state-space form".into(),
                        condition: format!(
                            "output #{o} from input #{i} differs from the direct solve by \
                             {:.2e} relative at s = {:.4e}{:+.4e}i rad/s (the first-order form \
                             loses accuracy: the model's values span too many decades)",
                            err / scale.max(f64::MIN_POSITIVE),
                            s.re,
                            s.im
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// `C (sI − A)⁻¹ B + D` at a complex `s` (all outputs × inputs).
    fn transfer_matrix_at_s(&self, s: C64) -> Option<DMatrix<C64>> {
        let n = self.n_states();
        let m = DMatrix::from_fn(n, n, |r, c| {
            let d = if r == c { s } else { C64::new(0.0, 0.0) };
            d - C64::new(self.a[(r, c)], 0.0)
        });
        let rhs = self.b.map(|x| C64::new(x, 0.0));
        let x = m.lu().solve(&rhs)?;
        let h = self.c.map(|x| C64::new(x, 0.0)) * x + self.d.map(|x| C64::new(x, 0.0));
        h.iter()
            .all(|z| z.re.is_finite() && z.im.is_finite())
            .then_some(h)
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }

    /// `H(s) = C (sI − A)⁻¹ B + D` for output `o`, input `i`, at `s = iω`.
    pub fn transfer_at(&self, o: usize, i: usize, omega: f64) -> Option<crate::frf::C64> {
        use crate::frf::C64;
        let n = self.n_states();
        let m = DMatrix::from_fn(n, n, |r, c| {
            let s = if r == c {
                C64::new(0.0, omega)
            } else {
                C64::new(0.0, 0.0)
            };
            s - C64::new(self.a[(r, c)], 0.0)
        });
        let rhs = self.b.column(i).map(|x| C64::new(x, 0.0));
        let x = m.lu().solve(&rhs)?;
        let mut h = C64::new(self.d[(o, i)], 0.0);
        for k in 0..n {
            h += x[k] * self.c[(o, k)];
        }
        Some(h)
    }
}

/// Diagonal balancing by powers of two (Parlett & Reinsch 1969, as in LAPACK's dgebal without
/// permutation): returns `d` such that `D⁻¹ A D` has comparable row and column norms.
///
/// Bounded: at most 100 sweeps, the factor of each step computed in closed form (no inner
/// loop), and a matrix with a non-finite entry is returned unscaled (callers reject it).
pub(crate) fn balance(a: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut d = vec![1.0; n];
    if a.iter().any(|x| !x.is_finite()) {
        return d;
    }
    let mut m = a.clone();
    for _ in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += m[(j, i)].abs();
                    r += m[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 || !(c + r).is_finite() {
                continue;
            }
            // f = 2^k with k the integer nearest log₂ √(r/c): then c·f and r/f are within a
            // factor 2 of each other (what dgebal's doubling loop reaches), clamped so that a
            // scale never leaves the normal range.
            let k = (0.5 * (r / c).log2()).round().clamp(-60.0, 60.0);
            let f = k.exp2();
            if (c * f + r / f) < 0.95 * (c + r) {
                let nd = d[i] * f;
                if !(nd.is_normal() && (1e-150..1e150).contains(&nd)) {
                    continue;
                }
                converged = false;
                d[i] = nd;
                for j in 0..n {
                    m[(i, j)] /= f;
                    m[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    d
}
