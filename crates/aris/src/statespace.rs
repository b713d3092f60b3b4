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
use crate::psd::{mul, psd_split, psd_split_scaled, spd_inverse, unit_columns, SpdSolver};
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
    let z = faer::Mat::<C64>::from_fn(n, n, |i, j| {
        s * s * r.m[(i, j)] + s * r.c[(i, j)] + r.k[(i, j)]
    });
    let rhs = faer::Mat::<C64>::from_fn(n, r.b.ncols(), |i, j| C64::new(r.b[(i, j)], 0.0));
    let x = csolve(&z, rhs)?;
    let ny = r.outputs.len();
    let mut h = DMatrix::zeros(ny, r.b.ncols());
    let mut terms = DMatrix::zeros(ny, r.b.ncols());
    let xnorm: Vec<f64> = (0..r.b.ncols())
        .map(|i| (0..n).map(|k| x[(k, i)].norm_sqr()).sum::<f64>().sqrt())
        .collect();
    for (o, out) in r.outputs.iter().enumerate() {
        let y: Vec<(usize, C64)> = (0..n)
            .map(|k| {
                (
                    k,
                    out.displacement[k] + s * out.velocity[k] + s * s * out.acceleration[k],
                )
            })
            .filter(|t| t.1 != C64::new(0.0, 0.0))
            .collect();
        let ynorm = y.iter().map(|v| v.1.norm_sqr()).sum::<f64>().sqrt();
        for i in 0..r.b.ncols() {
            let mut acc = C64::new(0.0, 0.0);
            for &(k, yk) in &y {
                acc += yk * x[(k, i)];
            }
            h[(o, i)] = acc;
            terms[(o, i)] = ynorm * xnorm[i];
        }
    }
    let ok = h.iter().all(|z| z.re.is_finite() && z.im.is_finite())
        && terms.iter().all(|t| t.is_finite());
    ok.then_some((h, terms))
}

/// `M⁻¹ rhs` by faer's partially pivoted LU; `None` if the result is not finite (a singular
/// matrix).
pub(crate) fn csolve(m: &faer::Mat<C64>, rhs: faer::Mat<C64>) -> Option<faer::Mat<C64>> {
    use faer::linalg::solvers::Solve;
    if m.nrows() == 0 {
        return Some(rhs);
    }
    let lu = m.partial_piv_lu();
    let mut x = rhs;
    lu.solve_in_place(x.as_mut());
    let ok = (0..x.ncols())
        .all(|j| (0..x.nrows()).all(|i| x[(i, j)].re.is_finite() && x[(i, j)].im.is_finite()));
    ok.then_some(x)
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
    /// The balancing scale: the physical state (displacements `y_m`, velocities `ẏ_m`, first-order
    /// `y_d`, in the model's units) is `x_phys = diag(balance) x`. Every entry is a power of
    /// two, so [`StateSpace::physical`] undoes the balancing exactly.
    pub balance: Vec<f64>,
    /// The condensed second-order form, when there are no first-order states (`n_damped =
    /// 0`): the symmetric path of [`crate::modes`] works on it.
    pub(crate) second_order: Option<SecondOrder>,
}

/// [`StateSpace`] on the physical state (see [`StateSpace::physical`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PhysicalStateSpace {
    /// System matrix (nx × nx).
    pub a: DMatrix<f64>,
    /// Input matrix (nx × nu).
    pub b: DMatrix<f64>,
    /// Output matrix (ny × nx).
    pub c: DMatrix<f64>,
    /// Feedthrough (ny × nu).
    pub d: DMatrix<f64>,
    /// `Z` of `z = Z x + Z_u u` on the physical state (n × nx); `Z_u` is
    /// [`StateSpace::z_of_u`].
    pub z_of_x: DMatrix<f64>,
}

/// The condensed second-order system on the massive directions w (no first-order states):
/// `M ẅ + C ẇ + K̃ w = …`, all symmetric, and the original coordinates `z = Z_w w + …`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SecondOrder {
    /// M on the massive directions (SPD).
    pub m: DMatrix<f64>,
    /// C on them.
    pub c: DMatrix<f64>,
    /// The statically condensed stiffness K̃ (symmetrised).
    pub k: DMatrix<f64>,
    /// `Z_w` (n × n_massive).
    pub z_of_w: DMatrix<f64>,
}

/// Directions on q: the unit vectors `e_p` (p in `sel`), then `dense`'s columns.
struct Dirs<'a> {
    sel: &'a [usize],
    dense: &'a DMatrix<f64>,
}

impl Dirs<'_> {
    fn len(&self) -> usize {
        self.sel.len() + self.dense.ncols()
    }

    /// `A U` (A's selected columns, then A times the dense ones).
    fn right(&self, a: &DMatrix<f64>) -> DMatrix<f64> {
        let mut out = DMatrix::zeros(a.nrows(), self.len());
        for (j, &p) in self.sel.iter().enumerate() {
            out.set_column(j, &a.column(p));
        }
        if self.dense.ncols() > 0 {
            out.columns_mut(self.sel.len(), self.dense.ncols())
                .copy_from(&mul(a, self.dense));
        }
        out
    }

    /// `Uᵀ A`.
    fn left_t(&self, a: &DMatrix<f64>) -> DMatrix<f64> {
        let mut out = DMatrix::zeros(self.len(), a.ncols());
        for (j, &p) in self.sel.iter().enumerate() {
            out.set_row(j, &a.row(p));
        }
        if self.dense.ncols() > 0 {
            out.rows_mut(self.sel.len(), self.dense.ncols())
                .copy_from(&mul(&self.dense.transpose(), a));
        }
        out
    }

    /// U itself (n × len).
    fn dense_matrix(&self, n: usize) -> DMatrix<f64> {
        let mut out = DMatrix::zeros(n, self.len());
        for (j, &p) in self.sel.iter().enumerate() {
            out[(p, j)] = 1.0;
        }
        if self.dense.ncols() > 0 {
            out.columns_mut(self.sel.len(), self.dense.ncols())
                .copy_from(self.dense);
        }
        out
    }
}

/// `S M` for a sparse S (the constraint basis: unit columns outside constraint groups),
/// `O(nnz(S)·cols)`.
fn sparse_left(s: &DMatrix<f64>, m: &DMatrix<f64>) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(s.nrows(), m.ncols());
    for k in 0..s.ncols() {
        for i in 0..s.nrows() {
            let v = s[(i, k)];
            if v != 0.0 {
                for j in 0..m.ncols() {
                    out[(i, j)] += v * m[(k, j)];
                }
            }
        }
    }
    out
}

/// A state-space form not yet checked against the direct solve (see
/// [`StateSpace::from_reduced_unchecked`]).
pub(crate) struct Unchecked {
    /// The form.
    pub ss: StateSpace,
    /// ω₀ of the check's test points, rad/s.
    w0: f64,
}

impl Unchecked {
    /// The check [`StateSpace::from_reduced`] makes: `Err` if the form cannot be trusted.
    pub fn check(&self, r: &Reduced) -> Result<()> {
        self.ss.check_against_direct(r, self.w0)
    }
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
        let u = Self::from_reduced_unchecked(model, r)?;
        u.ss.check_against_direct(r, u.w0)?;
        Ok(u.ss)
    }

    /// The form [`StateSpace::from_reduced`] returns, before its check against the direct
    /// solve: the caller must run [`Unchecked::check`] and use the form only if it passes
    /// (the modes do the check on one core while the eigensolver runs on the other).
    pub(crate) fn from_reduced_unchecked(model: &LinearModel, r: &Reduced) -> Result<Unchecked> {
        let (fo, ()) = Self::first_order(model, r, |_| ())?;
        fo.rest.finish(r, fo.a, fo.second_order)
    }

    /// The first stage of [`StateSpace::from_reduced_unchecked`]: the splits, the static
    /// condensation and the balanced first-order matrix A, which is all an eigensolver needs
    /// (the rest of the form, [`Assembly::finish`], can then be built beside it).
    ///
    /// From [`PARALLEL_FROM`] massive directions on, the mass matrix' condition test
    /// ([`SpdSolver::well_conditioned`], a symmetric eigenproblem), the second-order form and
    /// `beside` (given that form, when there are no first-order states) run on another core
    /// while this one factors M, solves for A's rows and balances A. Errors are those of the
    /// sequential order: an ill-conditioned mass matrix is reported before anything the
    /// solves find.
    pub(crate) fn first_order<T: Send>(
        model: &LinearModel,
        r: &Reduced,
        beside: impl FnOnce(Option<&SecondOrder>) -> T + Send,
    ) -> Result<(FirstOrder, T)> {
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
        let n0 = ms.null;
        // On N0: damped (pivots of N0ᵀ C N0) and algebraic (its null space) directions. Zero
        // is decided against the scale of the whole C, not of the projection.
        let c00 = symmetrize(n0.transpose() * &r.c_pattern * &n0);
        let cs = psd_split_scaled(&c00, Some(max_diag(&r.c_pattern).max(1.0)));
        let ud = &n0 * unit_columns(n0.ncols(), &cs.pivots);
        let ua = &n0 * &cs.null;
        let (nm, nd) = (ms.pivots.len(), ud.ncols());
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
        // w = [y_m, y_d] directions (pivot unit vectors of M, then the dense damped ones),
        // and the algebraic ones (dense). Products with unit vectors are selections: a model
        // without massless coordinates costs no congruence at all.
        let uw = Dirs {
            sel: &ms.pivots,
            dense: &ud,
        };
        let none = DMatrix::zeros(n, 0);
        let ua_d = Dirs {
            sel: &[],
            dense: &ua,
        };
        let na = ua.ncols();
        // Static condensation of y_a: K_aa y_a = B_a u − K_aw w, so y_a = −G w + H u.
        let kua = ua_d.right(&r.k); // K ua, n × na
        let kaa = symmetrize(ua_d.left_t(&kua));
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
        let kaw = uw.left_t(&kua).transpose(); // uaᵀ K uw, na × nw
        let ba = ua.transpose() * &r.b;
        let g = &kaa_inv * &kaw; // na × nw
        let h = &kaa_inv * &ba; // na × nu
        let kww = uw.left_t(&uw.right(&r.k));
        let kwa = kaw.transpose();
        let kt = if na == 0 { kww } else { &kww - mul(&kwa, &g) }; // condensed stiffness
        let bt = uw.left_t(&r.b) - &kwa * &h; // condensed input
        let um = Dirs {
            sel: &ms.pivots,
            dense: &none,
        };
        let mmm = symmetrize(um.left_t(&um.right(&r.m)));
        let cww = symmetrize(uw.left_t(&uw.right(&r.c)));
        let mass_error = || Error::Untrusted {
            what: "the mass matrix".into(),
            condition: "its massive part is singular to working precision after scaling \
                        (inertias on nearly dependent combinations)"
                .into(),
        };
        let cmm = cww.view((0, 0), (nm, nm)).into_owned();
        // Beside the solves: M's condition test, the map from w to the original coordinates
        // and the second-order form (when there are no first-order states).
        let side = || {
            let ok = SpdSolver::well_conditioned(&mmm);
            // q = W y,  y = [w; y_a],  w = Sw x,  y_a = −G w + H u:  q = Pq x + Pu u with
            // Pw = uw − ua G (n × nw).
            let mut pw = uw.dense_matrix(n);
            if na > 0 {
                pw -= mul(&ua, &g);
            }
            let so = (nd == 0).then(|| SecondOrder {
                m: mmm.clone(),
                c: cmm.clone(),
                k: symmetrize(kt.clone()),
                z_of_w: sparse_left(&r.basis, &pw),
            });
            let t = beside(so.as_ref());
            (ok, pw, so, t)
        };
        let nx = 2 * nm + nd;
        let solves = || -> Result<Solved> {
            let mmm_inv = SpdSolver::factor(&mmm).ok_or_else(mass_error)?;
            let cdd = cww.view((nm, nm), (nd, nd)).into_owned();
            let cdd_inv = SpdSolver::new(&cdd).ok_or_else(|| unrestrained(&ud))?;
            let cmd = cww.view((0, nm), (nm, nd)).into_owned();
            let cdm = cww.view((nm, 0), (nd, nm)).into_owned();
            // x = [y_m (0..nm), v (nm..2nm), y_d (2nm..nx)]; w = Sw x, v = Sv x are
            // selections, so `K̃ Sw + C Sv` is K̃'s and C's columns placed into x's order.
            let place = |kt_rows: &DMatrix<f64>, c_rows: &DMatrix<f64>| {
                let mut t = DMatrix::zeros(kt_rows.nrows(), nx);
                t.columns_mut(0, nm).copy_from(&kt_rows.columns(0, nm));
                t.columns_mut(nm, nm).copy_from(c_rows);
                t.columns_mut(2 * nm, nd)
                    .copy_from(&kt_rows.columns(nm, nd));
                t
            };
            let ktm = kt.rows(0, nm).into_owned();
            let ktd = kt.rows(nm, nd).into_owned();
            let btm = bt.rows(0, nm).into_owned();
            let btd = bt.rows(nm, nd).into_owned();
            // Solves, not products with explicit inverses (see `SpdSolver`).
            let singular = || Error::Untrusted {
                what: "the state-space form".into(),
                condition: "a solve with the mass or damping matrix overflowed".into(),
            };
            // ẏ_d = C_dd⁻¹ (B̃_d u − K̃_d w − C_dm v)
            let rd = -cdd_inv.solve(&place(&ktd, &cdm)).ok_or_else(singular)?;
            let rd_u = cdd_inv.solve(&btd).ok_or_else(singular)?;
            // v̇ = M_mm⁻¹ (B̃_m u − K̃_m w − C_mm v − C_md ẏ_d)
            let mut tm = place(&ktm, &cmm);
            if nd > 0 {
                tm += mul(&cmd, &rd);
            }
            let rv = -mmm_inv.solve(&tm).ok_or_else(singular)?;
            let rv_u = mmm_inv.solve(&(&btm - &cmd * &rd_u)).ok_or_else(singular)?;
            let mut a = DMatrix::zeros(nx, nx);
            let mut b = DMatrix::zeros(nx, nu);
            for j in 0..nm {
                a[(j, nm + j)] = 1.0;
            }
            a.rows_mut(nm, nm).copy_from(&rv);
            b.rows_mut(nm, nm).copy_from(&rv_u);
            a.rows_mut(2 * nm, nd).copy_from(&rd);
            b.rows_mut(2 * nm, nd).copy_from(&rd_u);
            // Balance: D⁻¹ A D, by the reciprocals of the scales (powers of two, so
            // `a·d_j·(1/d_i)` is the correctly rounded `a·d_j/d_i`, bit for bit).
            let scale = balance(&a);
            let inv: Vec<f64> = scale.iter().map(|d| 1.0 / d).collect();
            let ab = DMatrix::from_fn(nx, nx, |i, j| a[(i, j)] * scale[j] * inv[i]);
            Ok((a, b, ab, scale))
        };
        let (built, (well_conditioned, pw, second_order, t)) = if nm >= PARALLEL_FROM {
            rayon::join(solves, side)
        } else {
            (solves(), side())
        };
        if !well_conditioned {
            return Err(mass_error());
        }
        let (a, b, ab, scale) = built?;
        // ω₀: the geometric mean of the massive directions' `√(K̃_ii / M_ii)` (a frequency
        // inside the model's band), the centre of the check's test points.
        let logs: Vec<f64> = (0..nm)
            .filter(|&i| kt[(i, i)] > 0.0 && mmm[(i, i)] > 0.0)
            .map(|i| 0.5 * (kt[(i, i)] / mmm[(i, i)]).ln())
            .collect();
        let w0 = if logs.is_empty() {
            1.0
        } else {
            (logs.iter().sum::<f64>() / logs.len() as f64).exp()
        };
        let pu = &ua * &h; // n × nu
        let rest = Assembly {
            a,
            b,
            scale,
            pw,
            pu,
            n_massive: nm,
            n_damped: nd,
            w0,
        };
        Ok((
            FirstOrder {
                a: ab,
                second_order,
                rest,
            },
            t,
        ))
    }
}

/// A and B on the physical state, A balanced, and the balancing scale.
type Solved = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, Vec<f64>);

/// The number of massive directions from which [`StateSpace::first_order`] runs its side
/// work on another core (below, the fork costs more than it saves).
const PARALLEL_FROM: usize = 48;

/// The balanced first-order matrix and the rest of its form, from
/// [`StateSpace::first_order`].
pub(crate) struct FirstOrder {
    /// A, balanced: [`StateSpace::a`].
    pub a: DMatrix<f64>,
    /// [`StateSpace::second_order`].
    pub second_order: Option<SecondOrder>,
    /// What the rest of the form is built from ([`Assembly::finish`]).
    pub rest: Assembly,
}

/// The parts of a state-space form besides A (see [`FirstOrder`]).
pub(crate) struct Assembly {
    /// A on the physical state (unbalanced).
    a: DMatrix<f64>,
    /// B on the physical state.
    b: DMatrix<f64>,
    /// The balancing scale ([`StateSpace::balance`]).
    scale: Vec<f64>,
    /// `Pw = uw − ua G` (n × nw): reduced coordinates from w.
    pw: DMatrix<f64>,
    /// `Pu = ua H` (n × nu): reduced coordinates from the input.
    pu: DMatrix<f64>,
    n_massive: usize,
    n_damped: usize,
    /// ω₀ of the check's test points, rad/s.
    w0: f64,
}

impl Assembly {
    /// The form [`StateSpace::from_reduced_unchecked`] returns, from [`StateSpace::first_order`]'s
    /// parts: inputs, outputs (with their proper/improper classification) and coordinate maps.
    pub(crate) fn finish(
        self,
        r: &Reduced,
        ab: DMatrix<f64>,
        second_order: Option<SecondOrder>,
    ) -> Result<Unchecked> {
        let Assembly {
            a,
            b,
            scale,
            pw,
            pu,
            n_massive: nm,
            n_damped: nd,
            w0,
        } = self;
        let n = r.m.nrows();
        let nu = r.b.ncols();
        let nx = 2 * nm + nd;
        let finite = |m: &DMatrix<f64>| m.iter().all(|x| x.is_finite());
        let mut pq = DMatrix::zeros(n, nx); // n × nx
        pq.columns_mut(0, nm).copy_from(&pw.columns(0, nm));
        pq.columns_mut(2 * nm, nd).copy_from(&pw.columns(nm, nd));
        // q̇ = Pq ẋ + Pu u̇ and q̈ = Pq Ẍ: the velocity and acceleration rows are formed as
        // (row·Pq)·A and ((row·Pq)·A)·A for the outputs that have them (never Pq·A, n × nx²).
        let ab_ = &a * &b; // A B, nx × nu
        let vu = &pq * &b;
        let au = &pq * &ab_;
        let ny = r.outputs.len();
        let mut c = DMatrix::zeros(ny, nx);
        let mut d = DMatrix::zeros(ny, nu);
        let mut proper = vec![true; ny];
        // `row·m[:, j]` is significant against the size of its terms.
        let tiny = |row: &RowDVector<f64>, m: &DMatrix<f64>, j: usize| {
            let (mut s, mut scale) = (0.0, 0.0);
            for k in 0..row.len() {
                if row[k] != 0.0 {
                    s += row[k] * m[(k, j)];
                    scale += row[k].abs() * m[(k, j)].abs();
                }
            }
            s.abs() > 1e-10 * scale && scale > 0.0
        };
        // Sparse row times matrix: Σ_k row[k]·m[k, :].
        let row_times = |row: &RowDVector<f64>, m: &DMatrix<f64>| {
            let mut out = RowDVector::zeros(m.ncols());
            for k in 0..row.len() {
                if row[k] != 0.0 {
                    for j in 0..m.ncols() {
                        out[j] += row[k] * m[(k, j)];
                    }
                }
            }
            out
        };
        let is_zero = |row: &RowDVector<f64>| row.iter().all(|&x| x == 0.0);
        // Rows needing ·A (velocity part + acceleration part·A) collected, multiplied once.
        let mut needs_a: Vec<usize> = Vec::new();
        let mut rows_v: Vec<RowDVector<f64>> = Vec::new();
        let mut rows_a: Vec<RowDVector<f64>> = Vec::new();
        for (o, out) in r.outputs.iter().enumerate() {
            let (rdisp, rvel, racc) = (&out.displacement, &out.velocity, &out.acceleration);
            proper[o] =
                (0..nu).all(|j| !(tiny(rvel, &pu, j) || tiny(racc, &pu, j) || tiny(racc, &vu, j)));
            if proper[o] {
                c.set_row(o, &row_times(rdisp, &pq));
                d.set_row(
                    o,
                    &(row_times(rdisp, &pu) + row_times(rvel, &vu) + row_times(racc, &au)),
                );
                if !(is_zero(rvel) && is_zero(racc)) {
                    needs_a.push(o);
                    rows_v.push(row_times(rvel, &pq));
                    rows_a.push(row_times(racc, &pq));
                }
            }
        }
        if !needs_a.is_empty() {
            let k = needs_a.len();
            let pv = DMatrix::from_fn(k, nx, |i, j| rows_v[i][j]);
            let pa = DMatrix::from_fn(k, nx, |i, j| rows_a[i][j]);
            let any_acc = rows_a.iter().any(|r| !is_zero(r));
            let inner = if any_acc { pv + mul(&pa, &a) } else { pv };
            let extra = mul(&inner, &a);
            for (i, &o) in needs_a.iter().enumerate() {
                let mut row = c.row_mut(o);
                row += extra.row(i);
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
        let mut bb = b;
        for i in 0..nx {
            bb.row_mut(i).scale_mut(1.0 / scale[i]);
        }
        let mut cb = c;
        let basis_times = |m: &DMatrix<f64>| sparse_left(&r.basis, m);
        let mut zx = basis_times(&pq);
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
            z_of_u: basis_times(&pu),
            proper,
            n_massive: nm,
            n_damped: nd,
            balance: scale,
            second_order,
        };
        Ok(Unchecked { ss, w0 })
    }
}

impl StateSpace {
    /// Compares `C (sI − A)⁻¹ B + D` with the direct second-order solve at three points of
    /// the right half-plane, `s = ω₀ e^{iπ/3}·{1, 1/30, 30}`. The three points are
    /// independent (two O(n³) complex solves each): they run over rayon, and the first
    /// failure in that order is returned, whatever the thread count.
    fn check_against_direct(&self, r: &Reduced, w0: f64) -> Result<()> {
        use rayon::prelude::*;
        // Three points on the 60° ray of the right half-plane, a decade and a half either
        // side of ω₀: the condensation's errors show at the model's own frequencies, the
        // cancellation of a badly scaled form below them.
        let checks: Vec<Result<()>> = [1.0, 1.0 / 30.0, 30.0]
            .par_iter()
            .map(|factor| {
                let s = C64::from_polar(w0 * factor, std::f64::consts::FRAC_PI_3);
                self.check_at(r, s)
            })
            .collect();
        checks.into_iter().collect()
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
    ///
    /// The first `n_m` rows of A are `ẏ_m = v` (one entry each, balanced) and B is zero
    /// there, so `v = s y_m / t` is substituted and the rest solved as an
    /// `(n_m + n_d)`-square complex system — the same equations as the full `2n_m + n_d` LU,
    /// an eighth of its work. The full LU is used if A does not have that form.
    fn transfer_matrix_at_s(&self, s: C64) -> Option<DMatrix<C64>> {
        let n = self.n_states();
        let (nm, nd) = (self.n_massive, self.n_damped);
        let nu = self.b.ncols();
        let structured = nm > 0
            && (0..nm).all(|i| {
                (0..n).all(|j| (self.a[(i, j)] != 0.0) == (j == nm + i))
                    && (0..nu).all(|j| self.b[(i, j)] == 0.0)
            });
        let x = if structured {
            // Unknowns y = [x_0..x_nm, x_2nm..n]; x_{nm+i} = (s / t_i) x_i.
            let ny = nm + nd;
            let col = |c: usize| if c < nm { c } else { c + nm };
            let row = |r: usize| r + nm;
            let sa = |r: usize, c: usize| {
                let d = if r == c { s } else { C64::new(0.0, 0.0) };
                d - self.a[(r, c)]
            };
            let f: Vec<C64> = (0..nm).map(|i| s / self.a[(i, nm + i)]).collect();
            let m = faer::Mat::<C64>::from_fn(ny, ny, |r, c| {
                let (rr, cc) = (row(r), col(c));
                if c < nm {
                    sa(rr, cc) + sa(rr, nm + c) * f[c]
                } else {
                    sa(rr, cc)
                }
            });
            let rhs = faer::Mat::<C64>::from_fn(ny, nu, |r, j| C64::new(self.b[(row(r), j)], 0.0));
            let y = csolve(&m, rhs)?;
            faer::Mat::<C64>::from_fn(n, nu, |k, j| {
                if k < nm {
                    y[(k, j)]
                } else if k < 2 * nm {
                    y[(k - nm, j)] * f[k - nm]
                } else {
                    y[(k - nm, j)]
                }
            })
        } else {
            let m = faer::Mat::<C64>::from_fn(n, n, |r, c| {
                let d = if r == c { s } else { C64::new(0.0, 0.0) };
                d - self.a[(r, c)]
            });
            let rhs = faer::Mat::<C64>::from_fn(n, nu, |i, j| C64::new(self.b[(i, j)], 0.0));
            csolve(&m, rhs)?
        };
        let h = DMatrix::from_fn(self.c.nrows(), nu, |o, j| {
            let mut acc = C64::new(self.d[(o, j)], 0.0);
            for k in 0..n {
                let c = self.c[(o, k)];
                if c != 0.0 {
                    acc += x[(k, j)] * c;
                }
            }
            acc
        });
        h.iter()
            .all(|z| z.re.is_finite() && z.im.is_finite())
            .then_some(h)
    }

    /// The same system on the physical (unbalanced) state `x_phys = diag(balance) x`:
    /// `(A_p, B_p, C_p, Z_p) = (S A S⁻¹, S B, C S⁻¹, Z S⁻¹)` with `S = diag(balance)`, so that
    /// the first `n_m` states are displacements, the next `n_m` their velocities
    /// (`ẋ_j = x_{n_m+j}`, a 1 in A) and the last `n_d` the first-order (massless, damped)
    /// directions. D is unchanged. Exact (the scales are powers of two) unless an entry
    /// leaves the normal range (every scale itself lies within 1e±150).
    pub fn physical(&self) -> PhysicalStateSpace {
        let s = &self.balance;
        let n = self.n_states();
        let a = DMatrix::from_fn(n, n, |i, j| self.a[(i, j)] * s[i] / s[j]);
        let b = DMatrix::from_fn(n, self.b.ncols(), |i, j| self.b[(i, j)] * s[i]);
        let c = DMatrix::from_fn(self.c.nrows(), n, |i, j| self.c[(i, j)] / s[j]);
        let z = DMatrix::from_fn(self.z_of_x.nrows(), n, |i, j| self.z_of_x[(i, j)] / s[j]);
        PhysicalStateSpace {
            a,
            b,
            c,
            d: self.d.clone(),
            z_of_x: z,
        }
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
///
/// The balanced matrix is never formed: its entries are `|a_ji|·d_i/d_j`, and since every
/// `d` is a power of two these products are exact, so the off-diagonal column and row sums
/// are computed from `|A|` and `|Aᵀ|` (both contiguous) term by term equal to those of the
/// scaled copy the textbook loop updates — the same sums in the same order, the same `d`
/// (whenever no scaled entry leaves the normal range; `balance_reference` in the tests is
/// that loop). Terms that are `+0` are left out — the diagonal (zeroed in the copies) and each
/// row's and column's leading and trailing zeros: adding `+0` to a non-negative sum leaves it
/// unchanged bit for bit, and a first-order matrix `[0 I; −M⁻¹K −M⁻¹C]` is about half
/// zeros, most of them at the ends of its rows and columns. A row's and a column's sums are
/// independent chains, run interleaved so that their additions overlap.
pub(crate) fn balance(a: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut d = vec![1.0; n];
    if a.iter().any(|x| !x.is_finite()) {
        return d;
    }
    // |A| by columns (column i: |a_ji|, j = 0..n) and |A|ᵀ by columns (column i: |a_ij|),
    // diagonals zeroed, and the span [lo, hi) of each column's nonzeros.
    let mut abs: Vec<f64> = a.iter().map(|x| x.abs()).collect();
    for j in 0..n {
        abs[j * n + j] = 0.0;
    }
    // The transpose by 16 × 16 tiles (a row-by-row copy writes one cache line per entry).
    let mut abs_t = vec![0.0; n * n];
    const TILE: usize = 16;
    for jb in (0..n).step_by(TILE) {
        for ib in (0..n).step_by(TILE) {
            for j in jb..(jb + TILE).min(n) {
                for i in ib..(ib + TILE).min(n) {
                    abs_t[i * n + j] = abs[j * n + i];
                }
            }
        }
    }
    let span = |v: &[f64]| match v.iter().position(|&x| x != 0.0) {
        Some(lo) => (lo, v.iter().rposition(|&x| x != 0.0).unwrap_or(lo) + 1),
        None => (0, 0),
    };
    let col_span: Vec<(usize, usize)> = (0..n).map(|i| span(&abs[i * n..(i + 1) * n])).collect();
    let row_span: Vec<(usize, usize)> = (0..n).map(|i| span(&abs_t[i * n..(i + 1) * n])).collect();
    let mut dinv = vec![1.0; n];
    // Σ_j v_j·w_j and Σ_j x_j·u_j, each in the order j increasing: two independent chains,
    // each term exact (the weights are powers of two).
    let sums = |v: &[f64], w: &[f64], x: &[f64], u: &[f64]| {
        let (mut s, mut t) = (0.0, 0.0);
        let m = v.len().min(x.len());
        for k in 0..m {
            s += v[k] * w[k];
            t += x[k] * u[k];
        }
        for k in m..v.len() {
            s += v[k] * w[k];
        }
        for k in m..x.len() {
            t += x[k] * u[k];
        }
        (s, t)
    };
    for _ in 0..100 {
        let mut converged = true;
        for i in 0..n {
            // Column i of D⁻¹AD: |a_ji|·d_i/d_j; row i: |a_ij|·d_j/d_i. Scaling a sum by a
            // power of two is exact, so d_i is taken out of the sum.
            let ((cl, ch), (rl, rh)) = (col_span[i], row_span[i]);
            let (cs, rs) = sums(
                &abs[i * n + cl..i * n + ch],
                &dinv[cl..ch],
                &abs_t[i * n + rl..i * n + rh],
                &d[rl..rh],
            );
            let c = d[i] * cs;
            let r = dinv[i] * rs;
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
                dinv[i] = 1.0 / nd;
            }
        }
        if converged {
            break;
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The textbook loop [`balance`] replaced: updates a scaled copy of A in place and sums
    /// its rows (strided) and columns. The reference `balance` must reproduce bit for bit.
    fn balance_reference(a: &DMatrix<f64>) -> Vec<f64> {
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

    /// [`psd_split`] (which skips the Schur update of a column whose pivot-column entry is
    /// zero) against the textbook loop `psd_split_every_update`: the same pivots (in order) and null
    /// space (`==` on every entry) on diagonal patterns with zero (massless), tiny (1e-20:
    /// dead against the scale 1), repeated and spread entries, and on block-sparse and
    /// dense-coupled ones (sums of unit-weight rows on 1–3 coordinates).
    #[test]
    fn mass_pattern_split_equals_psd_split() {
        let mut st = 11u64;
        for case in 0..30 {
            let n = 1 + (case * 5) % 23;
            let mut p = DMatrix::from_fn(n, n, |i, j| {
                if i != j {
                    return 0.0;
                }
                match (uniform(&mut st) * 5.0) as usize {
                    0 => 0.0,
                    1 => 1e-20,
                    2 => 1.0,
                    3 => 3.0,
                    _ => 10f64.powf(6.0 * uniform(&mut st) - 3.0),
                }
            });
            if case % 10 == 9 && n > 1 {
                p[(0, 1)] = 0.5;
                p[(1, 0)] = 0.5;
                p[(0, 0)] = 1.0;
                p[(1, 1)] = 1.0;
            }
            if case % 3 == 0 {
                // Block-sparse: unit rows (a mass on a combination of 1–3 coordinates)
                // summed as `Reduced::m_pattern` is, some rank-deficient.
                for _ in 0..n {
                    let i = (uniform(&mut st) * n as f64) as usize % n;
                    let j = (i + 1 + (uniform(&mut st) * 3.0) as usize) % n;
                    let (wi, wj) = (1.0, uniform(&mut st) - 0.5);
                    p[(i, i)] += wi * wi;
                    p[(j, j)] += wj * wj;
                    if i != j {
                        p[(i, j)] += wi * wj;
                        p[(j, i)] += wi * wj;
                    }
                }
            }
            let (got, want) = (
                psd_split(&p),
                crate::psd::psd_split_every_update(&p, Some(1.0)),
            );
            assert_eq!(got.pivots, want.pivots, "case {case}");
            assert_eq!(got.null, want.null, "case {case}");
        }
    }

    /// The side-by-side first stage ([`PARALLEL_FROM`] massive directions and more) gives the
    /// form the sequential order gives, bit for bit: the same model in a one-thread pool (every
    /// `rayon::join` runs its halves in turn) and in a two-thread pool. A damped chain of 64
    /// masses (every mass on a combination of two coordinates, so M is banded, not diagonal)
    /// with a massless damped coordinate (a first-order state) at its end. The modes agree
    /// too (both vectors on and off).
    #[test]
    fn first_order_side_by_side_equals_sequential() {
        use crate::system::{Element, ElementKind};
        let n = PARALLEL_FROM + 16;
        let mut lm = LinearModel::new();
        let q: Vec<usize> = (0..=n).map(|i| lm.coordinate(&format!("q{i}"))).collect();
        let mut st = 3u64;
        let add = |lm: &mut LinearModel, name: String, kind, on| {
            lm.add(Element::new(name, kind, on)).unwrap();
        };
        for i in 0..n {
            let m = 1.0 + uniform(&mut st);
            let on = if i + 1 < n {
                vec![(q[i], 1.0), (q[i + 1], 0.1)]
            } else {
                vec![(q[i], 1.0)]
            };
            add(&mut lm, format!("m{i}"), ElementKind::Inertia(m), on);
            let k = 1e4 * (1.0 + uniform(&mut st));
            let on = if i == 0 {
                vec![(q[0], 1.0)]
            } else {
                vec![(q[i], 1.0), (q[i - 1], -1.0)]
            };
            add(&mut lm, format!("k{i}"), ElementKind::Spring(k), on.clone());
            if i % 7 == 3 {
                add(&mut lm, format!("c{i}"), ElementKind::Damper(5.0), on);
            }
        }
        // The massless end point: a damper to the last mass, a spring to ground.
        let end = vec![(q[n], 1.0), (q[n - 1], -1.0)];
        add(&mut lm, "c_end".into(), ElementKind::Damper(20.0), end);
        add(
            &mut lm,
            "k_end".into(),
            ElementKind::Spring(3e3),
            vec![(q[n], 1.0)],
        );
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let r = lm.reduce().unwrap();
                let u = StateSpace::from_reduced_unchecked(&lm, &r).unwrap();
                u.check(&r).unwrap();
                let modes: Vec<_> = [true, false]
                    .iter()
                    .map(|&vectors| {
                        let options = crate::modes::ModesOptions {
                            vectors,
                            ..Default::default()
                        };
                        crate::modes::modes_with(&lm, &options).unwrap()
                    })
                    .collect();
                (u.ss, modes)
            })
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one.0.n_massive, n);
        assert_eq!(one.0.n_damped, 1);
        assert_eq!(one, two);
    }

    use crate::testing::uniform;

    /// [`balance`] against [`balance_reference`]: identical scales (bit for bit) on dense
    /// matrices whose entries span 1e±12, on sparse ones (zero rows and columns, which are
    /// skipped), and on first-order matrices `[0 I; −M⁻¹K −M⁻¹C]` of stiff chains — the
    /// shape the modes balance.
    #[test]
    fn balance_equals_the_textbook_loop() {
        let mut st = 7u64;
        for case in 0..40 {
            let n = 1 + (case * 7) % 37;
            let sparse = case % 3 == 1;
            let mut a = DMatrix::from_fn(n, n, |_, _| {
                let mag = 10f64.powf(24.0 * uniform(&mut st) - 12.0);
                let sign = if uniform(&mut st) < 0.5 { -1.0 } else { 1.0 };
                if sparse && uniform(&mut st) < 0.7 {
                    0.0
                } else {
                    sign * mag
                }
            });
            if case % 3 == 2 {
                // Companion of a chain: masses 1e-3..1e3 kg, stiffnesses 1e2..1e10 N/m.
                let nm = n.div_ceil(2).max(1);
                let m: Vec<f64> = (0..nm)
                    .map(|_| 10f64.powf(6.0 * uniform(&mut st) - 3.0))
                    .collect();
                let k: Vec<f64> = (0..nm)
                    .map(|_| 10f64.powf(8.0 * uniform(&mut st) + 2.0))
                    .collect();
                a = DMatrix::zeros(2 * nm, 2 * nm);
                for i in 0..nm {
                    a[(i, nm + i)] = 1.0;
                    let kl = k[i];
                    let kr = if i + 1 < nm { k[i + 1] } else { 0.0 };
                    a[(nm + i, i)] = -(kl + kr) / m[i];
                    if i > 0 {
                        a[(nm + i, i - 1)] = kl / m[i];
                    }
                    if i + 1 < nm {
                        a[(nm + i, i + 1)] = kr / m[i];
                    }
                    a[(nm + i, nm + i)] = -1e-3 * (kl + kr) / m[i];
                }
            }
            let (got, want) = (balance(&a), balance_reference(&a));
            assert_eq!(got, want, "case {case} (n = {})", a.nrows());
        }
        // A non-finite entry: unscaled, as before.
        let mut a = DMatrix::from_element(3, 3, 1.0);
        a[(1, 2)] = f64::NAN;
        assert_eq!(balance(&a), vec![1.0; 3]);
    }
}
