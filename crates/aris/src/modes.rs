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
//! non-symmetric eigensolver (`linalg::evd::evd_real`, as `Mat::eigen`), applied to the balanced,
//! condensed A, so the
//! banded-pencil QZ pitfall recorded in `shared/ECOSYSTEM.md` does not arise.

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};
use crate::frf::C64;
use crate::statespace::{FirstOrder, SecondOrder, StateSpace};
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
    /// Which eigenproblem produced the modes.
    pub method: ModesPath,
}

/// Which eigenproblem is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ModesMethod {
    /// [`ModesMethod::Symmetric`] when the model has no first-order states and its damping
    /// is proportional (checked), else [`ModesMethod::General`].
    #[default]
    Auto,
    /// The non-symmetric eigenproblem of the balanced first-order matrix A (any model).
    General,
    /// The symmetric generalized problem `K̃ φ = ω² M φ` by Cholesky of M, with the modal
    /// damping `φᵀ C φ` (which must come out diagonal): only for undamped or
    /// proportionally damped models without first-order (massless, damped) states;
    /// otherwise [`Error::Untrusted`].
    Symmetric,
}

/// The path that produced a [`Modes`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModesPath {
    /// faer's non-symmetric `eigen` of the balanced first-order matrix.
    General,
    /// faer's self-adjoint eigen of `L⁻¹ K̃ L⁻ᵀ`, `M = L Lᵀ` (undamped or proportional).
    Symmetric,
}

/// What [`modes_with`] computes and how.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModesOptions {
    /// Compute mode shapes (`false`: every [`Mode::shape`] is empty; eigenvalues only,
    /// about a third of the work on the general path).
    pub vectors: bool,
    /// The eigenproblem.
    pub method: ModesMethod,
}

impl Default for ModesOptions {
    fn default() -> Self {
        Self {
            vectors: true,
            method: ModesMethod::Auto,
        }
    }
}

/// Damped modes of a model, with shapes, by the automatic method.
pub fn modes(model: &LinearModel) -> Result<Modes> {
    modes_with(model, &ModesOptions::default())
}

/// Damped modes of a model as `options` ask.
///
/// Both paths return the same roots `λ` of `det(λ² M + λ C + K) = 0` (on the reduced,
/// condensed coordinates) and pass them through the same guards and listing; the symmetric
/// path solves `s² + d_i s + ω_i² = 0` per mode, `d_i = φ_iᵀ C φ_i` (mass-normalised φ).
pub fn modes_with(model: &LinearModel, options: &ModesOptions) -> Result<Modes> {
    let r = model.reduce()?;
    // The critical path is the eigenproblem: it starts as soon as the balanced first-order
    // matrix exists. The proportional-damping screen runs beside A's solves and balancing
    // (it needs only M, C and K̃); the rest of the state-space form (inputs, outputs,
    // coordinate maps), its check against the direct solve (O(n³) complex solves) and the
    // rigid-body directions run on the other core while the eigensolver runs on this one.
    // The check's verdict comes first, as when it ran before the eigenproblem.
    let screen = options.method == ModesMethod::Auto;
    let (first, not_proportional) = StateSpace::first_order(model, &r, |so| {
        screen && so.is_some_and(clearly_not_proportional)
    })?;
    let FirstOrder {
        a,
        second_order,
        rest,
    } = first;
    let n = a.nrows();
    let (solved, aside) = rayon::join(
        || eigenproblem(&a, second_order.as_ref(), not_proportional, options),
        || -> Result<_> {
            let unchecked = rest.finish(&r, a.clone(), second_order.clone())?;
            unchecked.check(&r)?;
            let rigid_dirs = r.rigid_body_directions();
            let rigid = rigid_body_shapes(&rigid_dirs, &r.basis);
            // Roots at the origin: two per rigid-body direction that no damper touches, one
            // per damped one (its pair splits into 0 and −c/m); counted from the structure
            // (the rank of the damper pattern on the rigid directions), never guessed from
            // their size — the eigensolver returns a double root anywhere up to ~√ε·max|λ|,
            // so a size threshold would hide genuine low modes of a very stiff model.
            let damped_rigid = if rigid_dirs.ncols() == 0 {
                0
            } else {
                let p = &rigid_dirs.transpose() * &r.c_pattern * &rigid_dirs;
                crate::psd::psd_split(&crate::system::symmetrize(p))
                    .pivots
                    .len()
            };
            Ok((unchecked.ss, rigid, damped_rigid))
        },
    );
    let (ss, rigid, damped_rigid) = aside?;
    let ss = &ss;
    let (lams, shapes, method) = solved?;
    let wmax = lams.iter().map(|z| z.norm()).fold(0.0_f64, f64::max);
    let at_origin = (2 * rigid.len() - damped_rigid).min(n);
    let mut by_size: Vec<usize> = (0..n).collect();
    by_size.sort_by(|&a, &b| lams[a].norm().total_cmp(&lams[b].norm()));
    let mut drop = vec![false; n];
    for &i in by_size.iter().take(at_origin) {
        drop[i] = true;
    }
    check_eigenvalues(&lams, &drop, wmax, n)?;
    // The roots listed: not dropped, not 0, upper half-plane or real.
    let mut kept: Vec<(usize, C64)> = Vec::new();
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
        kept.push((j, lam));
    }
    let cols: Vec<usize> = kept.iter().map(|k| k.0).collect();
    let mut shapes = shapes.on_coordinates(ss, &cols);
    let mut out = Vec::with_capacity(kept.len());
    for (x, &(_, lam)) in kept.iter().enumerate() {
        let r_abs = lam.norm();
        let mut shape = shapes
            .as_mut()
            .map(|s| std::mem::take(&mut s[x]))
            .unwrap_or_default();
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
        method,
    })
}

/// The roots (and, if asked, their eigenvectors) by the path `options` choose, from the
/// balanced first-order matrix `a` and the condensed second-order form (`None` with
/// first-order states); `not_proportional`: the verdict of [`clearly_not_proportional`] on
/// that form under [`ModesMethod::Auto`].
fn eigenproblem(
    a: &DMatrix<f64>,
    second_order: Option<&SecondOrder>,
    not_proportional: bool,
    options: &ModesOptions,
) -> Result<(Vec<C64>, Shapes, ModesPath)> {
    let symmetric = match (options.method, second_order) {
        (ModesMethod::General, _) => None,
        // Auto on a model whose damping is grossly non-proportional: straight to the general
        // problem, without the symmetric eigenproblem that would only be thrown away.
        (ModesMethod::Auto, Some(_)) if not_proportional => None,
        (_, Some(so)) if so.m.nrows() > 0 => match symmetric_roots(so, options.vectors)? {
            Some(sym) => Some(sym),
            None if options.method == ModesMethod::Symmetric => {
                return Err(not_proportional_error());
            }
            None => None,
        },
        (ModesMethod::Symmetric, _) => return Err(not_proportional_error()),
        _ => None,
    };
    let (lams, shapes, method) = match symmetric {
        Some((lams, shapes)) => {
            let shapes = if options.vectors {
                Shapes::Symmetric(shapes)
            } else {
                Shapes::None
            };
            (lams, shapes, ModesPath::Symmetric)
        }
        None => {
            let (lams, u) = general_eigen(a, options.vectors)?;
            let shapes = match u {
                Some(u) => Shapes::General(u),
                None => Shapes::None,
            };
            (lams, shapes, ModesPath::General)
        }
    };
    Ok((lams, shapes, method))
}

/// The roots of the balanced first-order matrix A by faer's real eigensolver
/// (`linalg::evd::evd_real`: Hessenberg reduction, multishift QR with aggressive early
/// deflation, back-substitution on the quasi-triangular Schur form — the same call, with
/// the same default parameters, that `Mat::eigen` makes), and if asked its right
/// eigenvectors in faer's real packed form ([`RealVectors`]).
///
/// `Mat::eigen` would then copy every vector into a complex `nx × nx` matrix (both members
/// of each conjugate pair, 4·nx² numbers; 64 MB at nx = 2000) of which the modes read only
/// the upper half-plane's columns: the packed form is kept instead and read directly.
/// The eigenvalues are those `Mat::eigen` returns, bit for bit (the same function, and the
/// pairs unpacked by its rule: `s_re[j] ± i s_im[j]` for the pair starting at `j`).
fn general_eigen(a: &DMatrix<f64>, vectors: bool) -> Result<(Vec<C64>, Option<RealVectors>)> {
    use faer::linalg::evd::{evd_real, evd_scratch, ComputeEigenvectors};
    let n = a.nrows();
    let err = |e: faer::linalg::evd::EvdError| Error::Eigen {
        what: format!("damped modes of a {n}-state system: {e:?}"),
    };
    // A view of nalgebra's column-major storage (evd_real copies it into its own workspace).
    let af = faer::MatRef::from_column_major_slice(a.as_slice(), n, n);
    let par = faer::get_global_parallelism();
    let want = if vectors {
        ComputeEigenvectors::Yes
    } else {
        ComputeEigenvectors::No
    };
    let mut s_re = faer::diag::Diag::<f64>::zeros(n);
    let mut s_im = faer::diag::Diag::<f64>::zeros(n);
    let mut u = vectors.then(|| faer::Mat::<f64>::zeros(n, n));
    let mut buf = faer::dyn_stack::MemBuffer::new(evd_scratch::<f64>(
        n,
        ComputeEigenvectors::No,
        want,
        par,
        Default::default(),
    ));
    evd_real(
        af,
        s_re.as_mut(),
        s_im.as_mut(),
        None,
        u.as_mut().map(|u| u.as_mut()),
        par,
        faer::dyn_stack::MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(err)?;
    // Unpack as faer's `real_to_cplx`: a zero imaginary part is a real root; otherwise the
    // pair (j, j + 1) is s_re[j] ± i s_im[j], eigenvectors U[:, j] ± i U[:, j + 1].
    let (s_re, s_im) = (s_re.column_vector(), s_im.column_vector());
    let mut lams = Vec::with_capacity(n);
    let mut cols = Vec::with_capacity(n);
    let mut j = 0;
    while j < n {
        if s_im[j] == 0.0 {
            lams.push(C64::new(s_re[j], 0.0));
            cols.push(Packed::Real(j));
            j += 1;
        } else if j + 1 == n {
            // A complex root without its conjugate: not a real matrix's spectrum.
            return Err(Error::Eigen {
                what: format!(
                    "damped modes of a {n}-state system: the eigensolver returned an unpaired \
                     complex root ({}{:+}i)",
                    s_re[j], s_im[j]
                ),
            });
        } else {
            lams.push(C64::new(s_re[j], s_im[j]));
            lams.push(C64::new(s_re[j], -s_im[j]));
            cols.push(Packed::Pair(j, 1.0));
            cols.push(Packed::Pair(j, -1.0));
            j += 2;
        }
    }
    Ok((lams, u.map(|u| RealVectors { u, cols })))
}

/// Where root j's eigenvector lies in faer's packed real eigenvector matrix.
#[derive(Debug, Clone, Copy)]
enum Packed {
    /// A real root: the real column.
    Real(usize),
    /// A member of a conjugate pair: `U[:, c] + sign·i·U[:, c + 1]`.
    Pair(usize, f64),
}

/// Right eigenvectors of A in faer's real packed form, and per root where its vector lies.
struct RealVectors {
    u: faer::Mat<f64>,
    cols: Vec<Packed>,
}

impl RealVectors {
    /// Real and imaginary parts of root `j`'s eigenvector at row `i`.
    fn at(&self, i: usize, j: usize) -> (f64, f64) {
        match self.cols[j] {
            Packed::Real(c) => (self.u[(i, c)], 0.0),
            Packed::Pair(c, sign) => (self.u[(i, c)], sign * self.u[(i, c + 1)]),
        }
    }

    /// Columns `(re, im)` of root `j`'s eigenvector (im `None` for a real root).
    fn columns(&self, j: usize) -> (&[f64], Option<(&[f64], f64)>) {
        let col = |c: usize| self.u.col(c).try_as_col_major().expect("owned").as_slice();
        match self.cols[j] {
            Packed::Real(c) => (col(c), None),
            Packed::Pair(c, sign) => (col(c), Some((col(c + 1), sign))),
        }
    }
}

/// Largest relative asymmetry of `C M⁻¹ K` taken as "maybe proportional" (see
/// [`clearly_not_proportional`]).
const PROPORTIONAL_SCREEN: f64 = 1e-3;

/// A cheap screen before the symmetric attempt under [`ModesMethod::Auto`]: Caughey &
/// O'Kelly (*J. Appl. Mech.* 32, 1965) — the undamped modes diagonalise C (classical,
/// "proportional" damping) if and only if `C M⁻¹ K = K M⁻¹ C`, i.e. `P = C M⁻¹ K` is
/// symmetric. `true` when `‖P − Pᵀ‖_F > ` [`PROPORTIONAL_SCREEN`]`·‖C‖_F ‖M⁻¹K‖_F`.
///
/// A model the symmetric path accepts has a modal damping `D = Ψᵀ C' Ψ` diagonal to 1e-10
/// relative, so its commutator `L (C'K' − K'C') Lᵀ` (mass-normalised `C' = L⁻¹CL⁻ᵀ`, M = LLᵀ)
/// is at most about `2·1e-10·κ(M)` of `‖C‖‖M⁻¹K‖`, far below the screen for any mass matrix
/// with κ(M) < 1e6 (after Jacobi scaling); rounding adds `~n ε κ(M)`. A screened-out model
/// is one whose damping is plainly discrete (a damper on some coordinates): ratio O(0.1–1).
/// Costs one Cholesky, one solve and one product (about `4n³` flops, a fraction of the
/// symmetric eigenproblem with vectors it saves). Anything it cannot decide (a Cholesky
/// failure, C = 0, a non-finite value) is `false`: the full test decides.
fn clearly_not_proportional(so: &crate::statespace::SecondOrder) -> bool {
    use faer::linalg::solvers::SolveCore;
    let n = so.m.nrows();
    if n == 0 || (0..n).any(|i| !(so.m[(i, i)].is_finite() && so.m[(i, i)] > 0.0)) {
        return false;
    }
    let s: Vec<f64> = (0..n).map(|i| 1.0 / so.m[(i, i)].sqrt()).collect();
    let ms = faer::Mat::<f64>::from_fn(n, n, |i, j| {
        0.5 * (so.m[(i, j)] + so.m[(j, i)]) * s[i] * s[j]
    });
    let Ok(llt) = ms.llt(faer::Side::Lower) else {
        return false;
    };
    // M⁻¹K = S (S M S)⁻¹ S K.
    let mut x = faer::Mat::<f64>::from_fn(n, n, |i, j| so.k[(i, j)] * s[i]);
    llt.solve_in_place_with_conj(faer::Conj::No, x.as_mut());
    for j in 0..n {
        for i in 0..n {
            x[(i, j)] *= s[i];
        }
    }
    let c = crate::psd::to_faer(&so.c);
    let p = &c * &x;
    let mut asym = 0.0;
    for j in 0..n {
        for i in 0..j {
            let d = p[(i, j)] - p[(j, i)];
            asym += 2.0 * d * d;
        }
    }
    let ratio = asym.sqrt() / (c.norm_l2() * x.norm_l2());
    ratio.is_finite() && ratio > PROPORTIONAL_SCREEN
}

fn not_proportional_error() -> Error {
    Error::Untrusted {
        what: "the symmetric modes".into(),
        condition: "the model has first-order (massless, damped) states or its damping is not \
                    proportional (φᵀCφ is not diagonal on the undamped modes): use the general \
                    method"
            .into(),
    }
}

/// The eigenvectors behind the roots, by path.
enum Shapes {
    /// None asked for.
    None,
    /// The general path's eigenvectors of A (state coordinates, balanced), packed.
    General(RealVectors),
    /// The symmetric path: per root, its real shape on the massive directions w
    /// (nm × 2nm, column j for root j; both roots of a mode share it).
    Symmetric(DMatrix<f64>),
}

impl Shapes {
    /// The shapes of roots `cols` on the original coordinates, one `Vec` per root.
    fn on_coordinates(&self, ss: &StateSpace, cols: &[usize]) -> Option<Vec<Vec<C64>>> {
        let nz = ss.z_of_x.nrows();
        match self {
            Shapes::None => None,
            Shapes::General(v) => {
                let nx = v.u.nrows();
                let z = &ss.z_of_x;
                let nnz = z.iter().filter(|x| **x != 0.0).count();
                if nnz * 8 > z.len() {
                    // Dense Z: a blocked product on the selected columns, as `z_times`.
                    let re = DMatrix::from_fn(nx, cols.len(), |i, j| v.at(i, cols[j]).0);
                    let im = DMatrix::from_fn(nx, cols.len(), |i, j| v.at(i, cols[j]).1);
                    let (zr, zi) = (z_times(z, &re), z_times(z, &im));
                    return Some(
                        (0..cols.len())
                            .map(|j| (0..nz).map(|i| C64::new(zr[(i, j)], zi[(i, j)])).collect())
                            .collect(),
                    );
                }
                // Sparse Z (a scaled selection: no massless coordinates or rigid links): its
                // nonzeros in column order, and per root one pass over them reading the
                // packed columns directly — the sums of `z_times`'s sparse loop, term by term
                // in the same order, without forming the selected columns.
                let mut nzs: Vec<(usize, usize, f64)> = Vec::with_capacity(nnz);
                for k in 0..z.ncols() {
                    for i in 0..z.nrows() {
                        let x = z[(i, k)];
                        if x != 0.0 {
                            nzs.push((i, k, x));
                        }
                    }
                }
                Some(
                    cols.iter()
                        .map(|&c| {
                            let mut out = vec![C64::new(0.0, 0.0); nz];
                            match v.columns(c) {
                                (re, None) => {
                                    for &(i, k, x) in &nzs {
                                        out[i].re += x * re[k];
                                    }
                                }
                                (re, Some((im, sign))) => {
                                    for &(i, k, x) in &nzs {
                                        out[i].re += x * re[k];
                                        out[i].im += x * (sign * im[k]);
                                    }
                                }
                            }
                            out
                        })
                        .collect(),
                )
            }
            Shapes::Symmetric(phi) => {
                let so = ss.second_order.as_ref().expect("symmetric path has it");
                let sel = DMatrix::from_fn(phi.nrows(), cols.len(), |i, j| phi[(i, cols[j])]);
                let z = z_times(&so.z_of_w, &sel);
                Some(
                    (0..cols.len())
                        .map(|j| (0..nz).map(|i| C64::new(z[(i, j)], 0.0)).collect())
                        .collect(),
                )
            }
        }
    }
}

/// `Z X` for the map to the original coordinates: by its nonzeros when sparse (a model
/// without massless coordinates or rigid links: a scaled selection), else a blocked product.
fn z_times(z: &DMatrix<f64>, x: &DMatrix<f64>) -> DMatrix<f64> {
    let nnz = z.iter().filter(|v| **v != 0.0).count();
    if nnz * 8 > z.len() {
        return crate::psd::mul(z, x);
    }
    let mut out = DMatrix::zeros(z.nrows(), x.ncols());
    for k in 0..z.ncols() {
        for i in 0..z.nrows() {
            let v = z[(i, k)];
            if v != 0.0 {
                for j in 0..x.ncols() {
                    out[(i, j)] += v * x[(k, j)];
                }
            }
        }
    }
    out
}

/// The symmetric path ([`crate::frf::modal::symmetric_modes`]): `M = S⁻¹ L̂ L̂ᵀ S⁻¹`
/// (Jacobi-scaled Cholesky), the self-adjoint eigen of `K' = L⁻¹ K̃ L⁻ᵀ = Ψ Λ Ψᵀ`
/// (mass-normalised shapes `Φ = L⁻ᵀ Ψ`), and the modal damping `D = Ψᵀ C' Ψ`,
/// `C' = L⁻¹ C L⁻ᵀ`. `None` if D is not diagonal ([`crate::frf::modal::is_diagonal`]): for
/// every pair `|D_ij| ≤ 1e-10·√(D_ii D_jj)` (a relative rounding threshold: the congruences
/// round at about `n·ε·max D_kk`, so a fixed fraction of the largest modal damping would
/// reject proportional damping spread over decades, and inside a cluster of repeated
/// frequencies — identical isolators — proportional damping is a multiple of the identity in
/// any basis, what is left being rounding), or below `1e-10·max|D_kk|` and too small to move a
/// shape by 1e-9 relative (`|D_ij|·max(ω, D_ii, D_jj) ≤ 1e-9 |ω_i² − ω_j²|`). Otherwise
/// M⁻¹C does not commute with M⁻¹K̃ (non-proportional damping), or repeated frequencies have
/// damping that differs inside their cluster (several rigid-body directions, one of them
/// damped): the general path.
///
/// Returns the 2 nm roots (per mode the roots of `s² + D_ii s + Λ_i`) and, if asked, the
/// shape of each root on w (nm × 2nm).
fn symmetric_roots(so: &SecondOrder, vectors: bool) -> Result<Option<(Vec<C64>, DMatrix<f64>)>> {
    let nm = so.m.nrows();
    let Some(sm) =
        crate::frf::modal::symmetric_modes(&so.m, &so.c, &so.k, vectors).map_err(|e| {
            Error::Eigen {
                what: format!("undamped modes of a {nm}-coordinate system: {e}"),
            }
        })?
    else {
        return Ok(None);
    };
    if !sm.diagonal {
        return Ok(None);
    }
    let mut roots = Vec::with_capacity(2 * nm);
    for i in 0..nm {
        let (d, w2) = (sm.dmat[(i, i)].max(0.0), sm.w2[i]);
        let disc = d * d - 4.0 * w2;
        if disc < 0.0 {
            let im = 0.5 * (-disc).sqrt();
            roots.push(C64::new(-0.5 * d, im));
            roots.push(C64::new(-0.5 * d, -im));
        } else {
            // Real roots, the smaller one from the product w2 (no cancellation).
            let q = -0.5 * (d + disc.sqrt());
            roots.push(C64::new(q, 0.0));
            roots.push(C64::new(if q != 0.0 { w2 / q } else { 0.0 }, 0.0));
        }
    }
    let Some(phi) = sm.phi else {
        return Ok(Some((roots, DMatrix::zeros(nm, 0))));
    };
    let shapes = DMatrix::from_fn(nm, 2 * nm, |i, j| phi[(i, j / 2)]);
    Ok(Some((roots, shapes)))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::statespace::SecondOrder;

    /// Two masses on springs (m = 2, 3 kg; k = 1e4, 5e3 N/m chain).
    fn chain(c: DMatrix<f64>) -> SecondOrder {
        let m = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 3.0]);
        let k = DMatrix::from_row_slice(2, 2, &[1.5e4, -5e3, -5e3, 5e3]);
        SecondOrder {
            m,
            c,
            k,
            z_of_w: DMatrix::identity(2, 2),
        }
    }

    /// `general_eigen` against the previous path, faer's `Mat::eigen` on the same matrix:
    /// the same eigenvalues bit for bit and every root's eigenvector equal to the column
    /// `Mat::eigen` returns (the same function underneath: exact equality expected, not a
    /// tolerance), and the eigen-residual `‖A v − λ v‖ ≤ 1e3·nx·ε·‖A‖_F‖v‖` (a generous
    /// multiple of a backward-stable eigensolver's error). Companion matrices of damped
    /// chains (complex pairs), one with an overdamped coordinate (real roots).
    #[test]
    fn packed_eigenvectors_equal_mat_eigen() {
        for (nm, cscale) in [(1, 1.0), (5, 0.3), (12, 1.0), (9, 400.0)] {
            let mut a = DMatrix::zeros(2 * nm, 2 * nm);
            for i in 0..nm {
                let (m, k) = (1.0 + 0.37 * i as f64, 1e4 * (1.0 + 0.11 * (i * i) as f64));
                a[(i, nm + i)] = 1.0;
                a[(nm + i, i)] = -2.0 * k / m;
                if i > 0 {
                    a[(nm + i, i - 1)] = k / m;
                }
                if i + 1 < nm {
                    a[(nm + i, i + 1)] = k / m;
                }
                let c = if i == nm / 2 { cscale * 40.0 } else { 0.5 };
                a[(nm + i, nm + i)] = -c / m;
            }
            let (lams, v) = general_eigen(&a, true).unwrap();
            let v = v.unwrap();
            let reference = crate::psd::to_faer(&a).eigen().unwrap();
            let (s, u) = (reference.S(), reference.U());
            let nx = 2 * nm;
            assert_eq!(lams.len(), nx);
            let norm_a = a.norm();
            for j in 0..nx {
                assert_eq!((lams[j].re, lams[j].im), (s[j].re, s[j].im), "root {j}");
                let mut vnorm = 0.0;
                for i in 0..nx {
                    let (re, im) = v.at(i, j);
                    assert_eq!(
                        (re, im),
                        (u[(i, j)].re, u[(i, j)].im),
                        "vector {j}, row {i}"
                    );
                    vnorm += re * re + im * im;
                }
                let mut res = 0.0;
                for i in 0..nx {
                    let mut acc = C64::new(0.0, 0.0);
                    for k in 0..nx {
                        let (re, im) = v.at(k, j);
                        acc += a[(i, k)] * C64::new(re, im);
                    }
                    let (re, im) = v.at(i, j);
                    res += (acc - lams[j] * C64::new(re, im)).norm_sqr();
                }
                let tol = 1e3 * nx as f64 * f64::EPSILON * norm_a * vnorm.sqrt();
                assert!(res.sqrt() <= tol, "residual {:.2e} > {tol:.2e}", res.sqrt());
            }
            // Eigenvalues only: the same roots.
            let (only, none) = general_eigen(&a, false).unwrap();
            assert!(none.is_none());
            let mut x: Vec<_> = only.iter().map(|z| (z.re, z.im)).collect();
            let mut y: Vec<_> = lams.iter().map(|z| (z.re, z.im)).collect();
            x.sort_by(|p, q| p.partial_cmp(q).unwrap());
            y.sort_by(|p, q| p.partial_cmp(q).unwrap());
            for (p, q) in x.iter().zip(&y) {
                let scale = (q.0 * q.0 + q.1 * q.1).sqrt().max(1.0);
                assert!((p.0 - q.0).abs() + (p.1 - q.1).abs() <= 1e-10 * scale);
            }
        }
    }

    /// The screen against Caughey & O'Kelly's condition: Rayleigh damping `αM + βK` and no
    /// damping pass it (the full test decides); one discrete damper on the second mass is
    /// screened out.
    #[test]
    fn proportional_screen_rejects_only_discrete_damping() {
        let base = chain(DMatrix::zeros(2, 2));
        let rayleigh = &base.m * 0.7 + &base.k * 2e-4;
        assert!(!clearly_not_proportional(&chain(rayleigh)));
        assert!(!clearly_not_proportional(&base));
        let discrete = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 40.0]);
        assert!(clearly_not_proportional(&chain(discrete)));
    }
}
