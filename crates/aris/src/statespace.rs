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

use nalgebra::{DMatrix, DVector, RowDVector};

use crate::error::{Error, Result};
use crate::system::{LinearModel, Reduced};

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
    /// Which outputs have a proper state-space form (false: they need u̇).
    pub proper: Vec<bool>,
    /// Number of massive directions (second-order); the state has 2·n_m + n_d entries.
    pub n_massive: usize,
    /// Number of massless damped directions (first-order).
    pub n_damped: usize,
}

/// Relative threshold below which an eigenvalue of M or C counts as zero.
const ZERO_REL: f64 = 1e-12;

fn split(mat: &DMatrix<f64>, basis: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>, f64) {
    // Eigenvectors of bᵀ·mat·b split into "nonzero" and "zero" groups, expressed in the
    // columns of `basis`.
    let n = basis.ncols();
    if n == 0 {
        return (basis.clone(), basis.clone(), 0.0);
    }
    let proj = basis.transpose() * mat * basis;
    let proj = (&proj + proj.transpose()) * 0.5;
    let eig = proj.symmetric_eigen();
    let max = eig.eigenvalues.iter().cloned().fold(0.0_f64, f64::max);
    let tol = ZERO_REL * max;
    let (mut big, mut small) = (Vec::new(), Vec::new());
    for i in 0..n {
        let v: DVector<f64> = basis * eig.eigenvectors.column(i);
        if max > 0.0 && eig.eigenvalues[i] > tol {
            big.push(v);
        } else {
            small.push(v);
        }
    }
    let rows = basis.nrows();
    let cols = |v: &[DVector<f64>]| {
        if v.is_empty() {
            DMatrix::zeros(rows, 0)
        } else {
            DMatrix::from_columns(v)
        }
    };
    (cols(&big), cols(&small), max)
}

fn sub(a: &DMatrix<f64>, l: &DMatrix<f64>, r: &DMatrix<f64>) -> DMatrix<f64> {
    l.transpose() * a * r
}

fn inverse(a: &DMatrix<f64>, what: impl Fn() -> Error) -> Result<DMatrix<f64>> {
    if a.nrows() == 0 {
        return Ok(a.clone());
    }
    let inv = a.clone().lu().try_inverse().ok_or_else(&what)?;
    // Guard against a numerically singular block: ‖A‖·‖A⁻¹‖ beyond 1e14.
    let cond = a.norm() * inv.norm();
    if !cond.is_finite() || cond > 1e14 {
        return Err(what());
    }
    Ok(inv)
}

impl StateSpace {
    /// The state-space form of a model (constraints eliminated, massless coordinates condensed).
    pub fn new(model: &LinearModel) -> Result<Self> {
        let r = model.reduce()?;
        Self::from_reduced(model, &r)
    }

    /// As [`StateSpace::new`], from an already reduced model.
    pub fn from_reduced(model: &LinearModel, r: &Reduced) -> Result<Self> {
        let n = r.m.nrows();
        let nu = r.b.ncols();
        let ident = DMatrix::<f64>::identity(n, n);
        let (um, us, mmax) = split(&r.m, &ident);
        if mmax <= 0.0 || um.ncols() == 0 {
            return Err(Error::NoInertia);
        }
        let (ud, ua, _) = split(&r.c, &us);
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
        let uw = {
            let mut cols: Vec<DVector<f64>> = Vec::new();
            for j in 0..nm {
                cols.push(um.column(j).into_owned());
            }
            for j in 0..nd {
                cols.push(ud.column(j).into_owned());
            }
            DMatrix::from_columns(&cols)
        };
        let nw = nm + nd;
        // Static condensation of y_a: y_a = −G w + H u.
        let kaa = sub(&r.k, &ua, &ua);
        let kaa_inv = inverse(&kaa, || unrestrained(&ua))?;
        let kaw = sub(&r.k, &ua, &uw);
        let ba = ua.transpose() * &r.b;
        let g = &kaa_inv * &kaw; // na × nw
        let h = &kaa_inv * &ba; // na × nu
        let kww = sub(&r.k, &uw, &uw);
        let kwa = kaw.transpose();
        let kt = &kww - &kwa * &g; // condensed stiffness
        let bt = uw.transpose() * &r.b - &kwa * &h; // condensed input
        let mmm = sub(&r.m, &um, &um);
        let cww = sub(&r.c, &uw, &uw);
        let mmm_inv = inverse(&mmm, || Error::NoInertia)?;
        let cdd = cww.view((nm, nm), (nd, nd)).into_owned();
        let cdd_inv = inverse(&cdd, || unrestrained(&ud))?;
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
            let scale = row.norm() * m.column(j).norm();
            s.abs() > 1e-10 * scale && scale > 0.0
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
        Ok(StateSpace {
            a: ab,
            b: bb,
            c: cb,
            d,
            z_of_x: zx,
            proper,
            n_massive: nm,
            n_damped: nd,
        })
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
pub(crate) fn balance(a: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut m = a.clone();
    let mut d = vec![1.0; n];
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
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut cc = c;
            let mut rr = r;
            while cc < rr / 2.0 {
                f *= 2.0;
                cc *= 2.0;
                rr /= 2.0;
            }
            while cc >= rr * 2.0 {
                f /= 2.0;
                cc /= 2.0;
                rr *= 2.0;
            }
            if (cc + rr) < 0.95 * s {
                converged = false;
                d[i] *= f;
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
