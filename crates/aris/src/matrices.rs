//! A model given as matrices: the `[matrices]` block of a generic model file.
//!
//! ```toml
//! [matrices]
//! coordinates = ["z1", "z2"]          # joined with [model].coordinates by name
//! m = [[3.0, 0.0], [0.0, 0.7]]        # inline, kg (or `M`)
//! k = { file = "absorber-K.mtx" }     # MatrixMarket, N/m
//! c = { file = "absorber-C.npy" }     # numpy .npy, N s/m
//! ```
//!
//! Each matrix is added to M, C or K on its coordinates, beside the elements of the file (the
//! two forms sum). It becomes one element of kind [`crate::system::ElementKind::Matrix`], so
//! every analysis sees it as any other element. A matrix must be:
//!
//! - **finite and square**, of the size of `coordinates`;
//! - **symmetric**: `|A_ij − A_ji| ≤ tol · max(√(A_ii A_jj), |A_ij|, |A_ji|)` (then `(A + Aᵀ)/2`
//!   is used), `tol` = `tolerance` (default [`DEFAULT_TOLERANCE`] = 1e-10: what exports written
//!   with 11 or more significant digits keep);
//! - **positive semi-definite**: no negative diagonal, no nonzero entry in the row of a zero
//!   diagonal, `|A_ij| ≤ (1 + tol) √(A_ii A_jj)` (each 2 × 2 principal minor; names the entry),
//!   and the Jacobi-scaled matrix `S = D^-1/2 A D^-1/2` (`D = diag A`, unit diagonal) has no
//!   eigenvalue below `−tol · λ_max(S)`. Scaling first makes the decision independent of the
//!   units and sizes of the coordinates (a 1e-6 kg mass beside a 1e6 kg one is not "zero").
//!
//! **Rank and pattern.** The structural decisions of aris (massless, undamped and rigid-body
//! directions; [`crate::system::Reduced::m_pattern`] etc.) are made on unit-weight patterns. An
//! element's pattern is its unit combination; a matrix has no geometry beyond its values, so its
//! pattern is computed from them: a diagonally pivoted Cholesky factorisation of `S`, stopped
//! when the largest remaining (scaled) Schur diagonal is `≤ tol`, gives `A = Σ_k a_k a_kᵀ` with
//! `a_k = D^{1/2} l_k`; the pattern is `Σ_k â_k â_kᵀ`, `â_k = a_k/|a_k|` ([`MatrixBlock::terms`]).
//! A diagonal matrix gives unit vectors exactly, exact zero couplings stay zero. What the
//! factorisation leaves (the Schur remainder, at most `tol` per scaled direction) is removed from
//! the values when it is above the factorisation's rounding (64 n ε), so that the values and
//! the pattern have one null space; for an exactly structured matrix (a diagonal one, a free
//! chain's K assembled from springs) it is rounding or exactly zero, and the values are the
//! file's, bit for bit. The price: a direction whose scaled stiffness is below `tol` (a
//! 1 N/m restraint in series with a 1e12 N/m link *inside one matrix*) counts as zero; write
//! such a restraint as an `[[element]]`, whose geometry aris can see.
//!
//! Files are read through the resolver of [`crate::config::Model::from_toml_with`] (the command
//! line reads them relative to the model file): **MatrixMarket** `.mtx` (`coordinate` or
//! `array`, `real` or `integer`, `general`, `symmetric` or `skew-symmetric`; the
//! `nalgebra-sparse` reader) and **numpy** `.npy` (2-D, `float64` or `float32`, either byte
//! order, C or Fortran order; the `npyz` reader). The format is taken from the extension
//! (`.mtx`, `.mm`, `.npy`) or from `format = "mtx" | "npy"`. Errors are
//! [`Error::MatrixInput`], naming the key, the file and (for MatrixMarket syntax errors) the
//! line. Matrix entries are not design parameters of studies (`aris params` lists element
//! values only): write a value you want to vary as an `[[element]]`.

use std::collections::BTreeMap;
use std::ops::Range;

use nalgebra::DMatrix;
use serde::Deserialize;
use toml::Spanned;

use crate::config::{PhysicalRange, Resolver};
use crate::error::{Error, Result};

/// Default relative tolerance of the symmetry, semi-definiteness and rank decisions.
pub const DEFAULT_TOLERANCE: f64 = 1e-10;
/// Accepted range of `tolerance`.
pub const TOLERANCE_RANGE: (f64, f64) = (1e-15, 1e-3);
/// The largest matrix read (coordinates per block): bounds the dense storage a file's header
/// can ask for (`n²` values, 8 bytes each: 200 MB at this size).
pub const MAX_SIZE: usize = 5000;

/// A Schur remainder (scaled) up to this many ε per coordinate is the factorisation's rounding,
/// not data, and is left in the values.
const ROUNDING_PER_COORDINATE: f64 = 64.0;

/// Which matrix of `M q̈ + C q̇ + K q = f` a block adds to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MatrixTarget {
    /// M, kg (kg m² on angles).
    Mass,
    /// C, N s/m.
    Damping,
    /// K, N/m.
    Stiffness,
}

impl MatrixTarget {
    /// The key in the file: `m`, `c`, `k`.
    pub fn key(self) -> &'static str {
        match self {
            MatrixTarget::Mass => "m",
            MatrixTarget::Damping => "c",
            MatrixTarget::Stiffness => "k",
        }
    }

    /// The symbol in messages: `M`, `C`, `K`.
    pub fn symbol(self) -> &'static str {
        match self {
            MatrixTarget::Mass => "M",
            MatrixTarget::Damping => "C",
            MatrixTarget::Stiffness => "K",
        }
    }

    /// The unit of [`PhysicalRange`] its diagonal is checked against (the widest of a length
    /// and an angle coordinate, as for generic elements).
    fn range_unit(self) -> &'static str {
        match self {
            MatrixTarget::Mass => "kg m²",
            MatrixTarget::Damping => "N s/m",
            MatrixTarget::Stiffness => "N/m",
        }
    }
}

/// A validated symmetric positive semi-definite matrix block (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct MatrixBlock {
    target: MatrixTarget,
    values: DMatrix<f64>,
    terms: Vec<Vec<(usize, f64)>>,
}

impl MatrixBlock {
    /// Validates `values` (finite, square, symmetric and positive semi-definite within
    /// `tolerance`) and computes its pattern terms; the values kept are symmetrised and
    /// cleared of the rank decision's remainder.
    pub fn new(
        target: MatrixTarget,
        values: DMatrix<f64>,
        tolerance: f64,
    ) -> std::result::Result<Self, MatrixDefect> {
        let (values, terms) = validate(values, tolerance)?;
        Ok(Self {
            target,
            values,
            terms,
        })
    }

    /// M, C or K.
    pub fn target(&self) -> MatrixTarget {
        self.target
    }

    /// The symmetric PSD values on the block's coordinates.
    pub fn values(&self) -> &DMatrix<f64> {
        &self.values
    }

    /// The unit rank-one terms of its pattern: `(block index, coefficient)`, each of unit norm.
    pub fn terms(&self) -> &[Vec<(usize, f64)>] {
        &self.terms
    }

    /// Number of coordinates.
    pub fn size(&self) -> usize {
        self.values.nrows()
    }

    /// The numerical rank (number of pattern terms).
    pub fn rank(&self) -> usize {
        self.terms.len()
    }
}

/// Why a matrix is refused (indices are the block's; [`MatrixDefect::describe`] names them).
#[derive(Debug, Clone, PartialEq)]
pub enum MatrixDefect {
    /// Not square or empty.
    Shape {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// A NaN or infinite entry.
    NonFinite {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// The value.
        value: f64,
    },
    /// `A_ij ≠ A_ji` beyond the tolerance.
    Asymmetric {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// `A_ij`.
        a_ij: f64,
        /// `A_ji`.
        a_ji: f64,
        /// The absolute tolerance of this pair.
        tolerance: f64,
    },
    /// A negative diagonal entry.
    NegativeDiagonal {
        /// Index.
        i: usize,
        /// The value.
        value: f64,
    },
    /// `A_ii = 0` but `A_ij ≠ 0`.
    ZeroDiagonalRow {
        /// The zero diagonal.
        i: usize,
        /// The nonzero entry's column.
        j: usize,
        /// `A_ij`.
        value: f64,
    },
    /// `|A_ij| > (1 + tol) √(A_ii A_jj)`: the 2 × 2 principal minor is negative.
    Minor {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// `A_ij`.
        a_ij: f64,
        /// `√(A_ii A_jj)`.
        bound: f64,
    },
    /// The scaled matrix has an eigenvalue below `−tolerance`.
    Indefinite {
        /// The most negative eigenvalue of `S = D^-1/2 A D^-1/2`.
        scaled_eigenvalue: f64,
        /// Its tolerance, `tol · λ_max(S)`.
        tolerance: f64,
        /// The most negative eigenvalue of `A` itself (in its unit).
        eigenvalue: f64,
        /// The spectral norm of `A`.
        norm: f64,
        /// The direction (in `A`'s coordinates, unit norm): its largest entries.
        direction: Vec<(usize, f64)>,
    },
}

fn show(v: f64) -> String {
    if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

impl MatrixDefect {
    /// A message naming entries by coordinate (`names` are the block's coordinates) and the
    /// matrix by `what` (e.g. `K`).
    pub fn describe(&self, what: &str, names: &[String]) -> String {
        let n = |i: usize| names.get(i).map_or_else(|| format!("#{i}"), |s| s.clone());
        match self {
            MatrixDefect::Shape { rows, cols } => {
                format!("{what} must be a square matrix with at least one row; it is {rows} × {cols}")
            }
            MatrixDefect::NonFinite { i, j, value } => format!(
                "{what}[{}, {}] = {value}: every entry must be a finite number",
                n(*i),
                n(*j)
            ),
            MatrixDefect::Asymmetric {
                i,
                j,
                a_ij,
                a_ji,
                tolerance,
            } => format!(
                "{what} is not symmetric: {what}[{a}, {b}] = {} but {what}[{b}, {a}] = {} (difference {} above the tolerance {})",
                show(*a_ij),
                show(*a_ji),
                show((a_ij - a_ji).abs()),
                show(*tolerance),
                a = n(*i),
                b = n(*j),
            ),
            MatrixDefect::NegativeDiagonal { i, value } => format!(
                "{what} is not positive semi-definite: the diagonal entry {what}[{a}, {a}] = {} is negative",
                show(*value),
                a = n(*i)
            ),
            MatrixDefect::ZeroDiagonalRow { i, j, value } => format!(
                "{what} is not positive semi-definite: {what}[{a}, {a}] = 0 but {what}[{a}, {b}] = {} (a zero diagonal needs a zero row)",
                show(*value),
                a = n(*i),
                b = n(*j)
            ),
            MatrixDefect::Minor { i, j, a_ij, bound } => format!(
                "{what} is not positive semi-definite: |{what}[{a}, {b}]| = {} exceeds √({what}[{a}, {a}]·{what}[{b}, {b}]) = {} (the 2 × 2 minor on {a}, {b} is negative)",
                show(a_ij.abs()),
                show(*bound),
                a = n(*i),
                b = n(*j)
            ),
            MatrixDefect::Indefinite {
                scaled_eigenvalue,
                tolerance,
                eigenvalue,
                norm,
                direction,
            } => format!(
                "{what} is not positive semi-definite: its most negative eigenvalue is {} ({} of its norm {}), scaled to unit diagonal {} below the tolerance −{}; along {}",
                show(*eigenvalue),
                show(eigenvalue / norm),
                show(*norm),
                show(*scaled_eigenvalue),
                show(*tolerance),
                direction
                    .iter()
                    .map(|&(i, v)| format!("{} {:+.3}", n(i), v))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    }
}

/// The checks of the module docs; returns the symmetrised values without the rank remainder
/// and the pattern terms.
#[allow(clippy::type_complexity)]
fn validate(
    a: DMatrix<f64>,
    tol: f64,
) -> std::result::Result<(DMatrix<f64>, Vec<Vec<(usize, f64)>>), MatrixDefect> {
    let n = a.nrows();
    if n == 0 || a.ncols() != n {
        return Err(MatrixDefect::Shape {
            rows: a.nrows(),
            cols: a.ncols(),
        });
    }
    for j in 0..n {
        for i in 0..n {
            if !a[(i, j)].is_finite() {
                return Err(MatrixDefect::NonFinite {
                    i,
                    j,
                    value: a[(i, j)],
                });
            }
        }
    }
    // Symmetry: the worst pair relative to its own scale.
    let mut worst: Option<(f64, MatrixDefect)> = None;
    for j in 0..n {
        for i in 0..j {
            let (x, y) = (a[(i, j)], a[(j, i)]);
            let scale = (a[(i, i)] * a[(j, j)])
                .abs()
                .sqrt()
                .max(x.abs())
                .max(y.abs());
            let t = tol * scale;
            let d = (x - y).abs();
            if d > t {
                let r = d / scale;
                if worst.as_ref().is_none_or(|w| r > w.0) {
                    worst = Some((
                        r,
                        MatrixDefect::Asymmetric {
                            i,
                            j,
                            a_ij: x,
                            a_ji: y,
                            tolerance: t,
                        },
                    ));
                }
            }
        }
    }
    if let Some((_, d)) = worst {
        return Err(d);
    }
    let mut a = crate::system::symmetrize(a);
    for i in 0..n {
        if a[(i, i)] < 0.0 {
            return Err(MatrixDefect::NegativeDiagonal {
                i,
                value: a[(i, i)],
            });
        }
    }
    for i in 0..n {
        if a[(i, i)] == 0.0 {
            if let Some(j) = (0..n).find(|&j| a[(i, j)] != 0.0) {
                return Err(MatrixDefect::ZeroDiagonalRow {
                    i,
                    j,
                    value: a[(i, j)],
                });
            }
        }
    }
    let live: Vec<usize> = (0..n).filter(|&i| a[(i, i)] > 0.0).collect();
    let d: Vec<f64> = live.iter().map(|&i| a[(i, i)].sqrt()).collect();
    let m = live.len();
    let mut s = DMatrix::from_fn(m, m, |x, y| a[(live[x], live[y])] / d[x] / d[y]);
    for x in 0..m {
        s[(x, x)] = 1.0;
    }
    // 2 × 2 minors: the worst |S_xy| above 1 + tol.
    let mut worst: Option<(f64, usize, usize)> = None;
    for y in 0..m {
        for x in 0..y {
            let v = s[(x, y)].abs();
            if v > 1.0 + tol && worst.is_none_or(|w| v > w.0) {
                worst = Some((v, x, y));
            }
        }
    }
    if let Some((_, x, y)) = worst {
        let (i, j) = (live[x], live[y]);
        return Err(MatrixDefect::Minor {
            i,
            j,
            a_ij: a[(i, j)],
            bound: d[x] * d[y],
        });
    }
    if m > 0 {
        let eig = s.clone().symmetric_eigen();
        let (kmin, lmin) =
            eig.eigenvalues
                .iter()
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |b, (k, &l)| if l < b.1 { (k, l) } else { b },
                );
        let lmax = eig.eigenvalues.iter().cloned().fold(0.0_f64, f64::max);
        let t = tol * lmax.max(1.0);
        if lmin < -t {
            // The direction in A's coordinates, x = D^-1/2 v, and A's own spectrum.
            let mut x = vec![0.0; n];
            for (k, &i) in live.iter().enumerate() {
                x[i] = eig.eigenvectors[(k, kmin)] / d[k];
            }
            let norm_x = x.iter().map(|v| v * v).sum::<f64>().sqrt();
            let mut direction: Vec<(usize, f64)> = x
                .iter()
                .enumerate()
                .filter(|t| t.1.abs() > 1e-3 * norm_x)
                .map(|(i, &v)| (i, v / norm_x))
                .collect();
            direction.sort_by(|p, q| q.1.abs().total_cmp(&p.1.abs()));
            direction.truncate(6);
            let ea = a.clone().symmetric_eigenvalues();
            let eigenvalue = ea.iter().cloned().fold(f64::INFINITY, f64::min);
            let norm = ea.iter().fold(0.0_f64, |b, v| b.max(v.abs()));
            return Err(MatrixDefect::Indefinite {
                scaled_eigenvalue: lmin,
                tolerance: t,
                eigenvalue,
                norm,
                direction,
            });
        }
    }
    // Diagonally pivoted Cholesky of S, full symmetric Schur updates; stops at tol.
    let mut perm: Vec<usize> = (0..m).collect();
    let mut cols: Vec<Vec<f64>> = Vec::new(); // columns of L, indexed by the original x
    let mut rank = 0;
    while rank < m {
        let (best, bv) = (rank..m).map(|k| (k, s[(perm[k], perm[k])])).fold(
            (rank, f64::NEG_INFINITY),
            |b, c| if c.1 > b.1 { c } else { b },
        );
        if bv <= tol {
            break;
        }
        perm.swap(rank, best);
        let p = perm[rank];
        let piv = bv.sqrt();
        let mut l = vec![0.0; m];
        l[p] = piv;
        for &q in &perm[rank + 1..] {
            l[q] = s[(q, p)] / piv;
        }
        for &q in &perm[rank..] {
            for &r in &perm[rank..] {
                s[(r, q)] -= l[r] * l[q];
            }
        }
        cols.push(l);
        rank += 1;
    }
    // Remove the remainder R (on the non-pivot coordinates) from the values, A − D^½ R D^½,
    // when it is data rather than the factorisation's own rounding (an exactly singular
    // matrix, e.g. a free-free K assembled from springs, leaves ~n ε: its values stay the
    // file's, bit for bit).
    let rounding = ROUNDING_PER_COORDINATE * m as f64 * f64::EPSILON;
    let rem_max = perm[rank..]
        .iter()
        .flat_map(|&q| perm[rank..].iter().map(move |&r| (r, q)))
        .fold(0.0_f64, |b, (r, q)| b.max(s[(r, q)].abs()));
    if rem_max > rounding {
        for &q in &perm[rank..] {
            for &r in &perm[rank..] {
                a[(live[r], live[q])] -= s[(r, q)] * d[r] * d[q];
            }
        }
    }
    let a = crate::system::symmetrize(a);
    let terms = cols
        .iter()
        .map(|l| {
            let v: Vec<(usize, f64)> = l
                .iter()
                .enumerate()
                .filter(|t| *t.1 != 0.0)
                .map(|(x, &v)| (live[x], v * d[x]))
                .collect();
            let norm = v.iter().map(|t| t.1 * t.1).sum::<f64>().sqrt();
            v.into_iter().map(|(i, x)| (i, x / norm)).collect()
        })
        .collect();
    Ok((a, terms))
}

// ---------------------------------------------------------------------------------------------
// The file's `[matrices]` block.

/// `[matrices]` (or each `[[matrices]]`) of a generic file, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMatrices {
    /// The coordinates of the rows and columns, by name.
    pub coordinates: Spanned<Vec<Spanned<String>>>,
    /// M: inline rows, or `{ file = "...", format = "mtx" | "npy" }`.
    #[serde(alias = "M")]
    pub m: Option<Spanned<toml::Value>>,
    /// C, as `m`.
    #[serde(alias = "C")]
    pub c: Option<Spanned<toml::Value>>,
    /// K, as `m`.
    #[serde(alias = "K")]
    pub k: Option<Spanned<toml::Value>>,
    /// Relative tolerance of the symmetry, semi-definiteness and rank decisions.
    pub tolerance: Option<Spanned<f64>>,
}

/// One matrix of a block, read and validated.
pub(crate) struct ReadMatrix {
    /// `matrices.k` (or `matrices[2].k`).
    pub key: String,
    /// The validated block.
    pub block: MatrixBlock,
    /// The span of its value.
    pub span: Range<usize>,
}

fn err(
    key: &str,
    file: Option<&str>,
    line: Option<usize>,
    message: String,
    span: &Range<usize>,
) -> Error {
    Error::MatrixInput {
        key: key.to_string(),
        file: file.map(str::to_string),
        line,
        message,
        span: Some(span.clone()),
    }
}

/// The coordinate names of a block, checked (non-empty, each once, at most [`MAX_SIZE`]).
pub(crate) fn coordinate_names(raw: &RawMatrices, label: &str) -> Result<Vec<Spanned<String>>> {
    let list = raw.coordinates.get_ref();
    let key = format!("{label}.coordinates");
    if list.is_empty() || list.len() > MAX_SIZE {
        return Err(err(
            &key,
            None,
            None,
            format!(
                "give between 1 and {MAX_SIZE} coordinate names (it has {})",
                list.len()
            ),
            &raw.coordinates.span(),
        ));
    }
    let mut seen = BTreeMap::new();
    for name in list {
        if seen.insert(name.get_ref().clone(), ()).is_some() {
            return Err(err(
                &key,
                None,
                None,
                format!("coordinate `{}` is listed twice", name.get_ref()),
                &name.span(),
            ));
        }
    }
    Ok(list.clone())
}

/// Reads and validates the matrices of one block (`label`: `matrices` or `matrices[2]`).
pub(crate) fn read_block(
    raw: &RawMatrices,
    label: &str,
    resolve: Option<&Resolver<'_>>,
) -> Result<Vec<ReadMatrix>> {
    let names: Vec<String> = coordinate_names(raw, label)?
        .iter()
        .map(|s| s.get_ref().clone())
        .collect();
    let tol = match &raw.tolerance {
        None => DEFAULT_TOLERANCE,
        Some(t) => {
            let v = *t.get_ref();
            if !(TOLERANCE_RANGE.0..=TOLERANCE_RANGE.1).contains(&v) {
                return Err(Error::InvalidParameter {
                    key: format!("{label}.tolerance"),
                    value: v,
                    expected: format!(
                        "a relative tolerance between {:e} and {:e}",
                        TOLERANCE_RANGE.0, TOLERANCE_RANGE.1
                    ),
                    span: Some(t.span()),
                });
            }
            v
        }
    };
    let mut out = Vec::new();
    for (target, value) in [
        (MatrixTarget::Mass, &raw.m),
        (MatrixTarget::Damping, &raw.c),
        (MatrixTarget::Stiffness, &raw.k),
    ] {
        let Some(value) = value else { continue };
        let key = format!("{label}.{}", target.key());
        let span = value.span();
        let (values, file) = read_values(value.get_ref(), &key, names.len(), resolve, &span)?;
        let fail = |m: String| err(&key, file.as_deref(), None, m, &span);
        let what = target.symbol();
        if values.nrows() != names.len() || values.ncols() != names.len() {
            return Err(fail(format!(
                "{what} is {} × {}, but `{label}.coordinates` names {} coordinates",
                values.nrows(),
                values.ncols(),
                names.len()
            )));
        }
        // Physical range of the diagonal (as for an element's value; 0 allowed: massless,
        // undamped or unrestrained coordinates).
        let pr = PhysicalRange::ALL
            .iter()
            .find(|r| r.unit == target.range_unit())
            .copied()
            .expect("listed unit");
        for i in 0..names.len() {
            let v = values[(i, i)];
            if v.is_finite() && v > 0.0 {
                pr.check(
                    &format!("{key}[{}, {}]", names[i], names[i]),
                    v,
                    &format!("a diagonal entry of {what}"),
                    Some(span.clone()),
                )
                .map_err(|e| match e {
                    Error::InvalidParameter { expected, .. } => fail(format!(
                        "{what}[{n}, {n}] = {}: {expected}",
                        show(v),
                        n = names[i]
                    )),
                    other => other,
                })?;
            }
        }
        let block =
            MatrixBlock::new(target, values, tol).map_err(|d| fail(d.describe(what, &names)))?;
        out.push(ReadMatrix { key, block, span });
    }
    if out.is_empty() {
        return Err(Error::MissingParameter {
            key: format!("{label}.m"),
            expected: "a `[matrices]` block gives at least one of `m`, `c`, `k` (or `M`, `C`, `K`)"
                .into(),
            span: Some(raw.coordinates.span()),
        });
    }
    Ok(out)
}

/// The values of one matrix, and the file they came from.
fn read_values(
    v: &toml::Value,
    key: &str,
    n: usize,
    resolve: Option<&Resolver<'_>>,
    span: &Range<usize>,
) -> Result<(DMatrix<f64>, Option<String>)> {
    match v {
        toml::Value::Array(rows) => inline(rows, key, span).map(|m| (m, None)),
        toml::Value::Table(t) => {
            for k in t.keys() {
                if k != "file" && k != "format" {
                    return Err(err(
                        key,
                        None,
                        None,
                        format!("unknown key `{k}`: a matrix file is `{{ file = \"K.mtx\" }}`, optionally with `format = \"mtx\" | \"npy\"`"),
                        span,
                    ));
                }
            }
            let Some(toml::Value::String(file)) = t.get("file") else {
                return Err(err(
                    key,
                    None,
                    None,
                    "a matrix file is `{ file = \"K.mtx\" }` (a string)".into(),
                    span,
                ));
            };
            let format = match t.get("format") {
                Some(toml::Value::String(f)) => f.to_ascii_lowercase(),
                Some(_) => {
                    return Err(err(
                        key,
                        Some(file),
                        None,
                        "`format` is \"mtx\" or \"npy\"".into(),
                        span,
                    ))
                }
                None => {
                    let lower = file.to_ascii_lowercase();
                    if lower.ends_with(".mtx") || lower.ends_with(".mm") {
                        "mtx".into()
                    } else if lower.ends_with(".npy") {
                        "npy".into()
                    } else {
                        return Err(err(
                            key,
                            Some(file),
                            None,
                            "cannot tell the format from the name: use a `.mtx` or `.npy` file, or give `format = \"mtx\" | \"npy\"`".into(),
                            span,
                        ));
                    }
                }
            };
            let Some(resolve) = resolve else {
                return Err(err(
                    key,
                    Some(file),
                    None,
                    "reading a matrix file needs a file resolver: load the model with `Model::from_toml_with` (the command line does)".into(),
                    span,
                ));
            };
            let bytes = resolve(file).map_err(|m| err(key, Some(file), None, m, span))?;
            let m = match format.as_str() {
                "mtx" => read_mtx(&bytes, n),
                "npy" => read_npy(&bytes, n),
                other => Err((
                    None,
                    format!("unknown format `{other}`: expected \"mtx\" or \"npy\""),
                )),
            }
            .map_err(|(line, m)| err(key, Some(file), line, m, span))?;
            Ok((m, Some(file.clone())))
        }
        _ => Err(err(
            key,
            None,
            None,
            "a matrix is inline rows `[[a, b], [c, d]]` or a file `{ file = \"K.mtx\" }`".into(),
            span,
        )),
    }
}

fn inline(rows: &[toml::Value], key: &str, span: &Range<usize>) -> Result<DMatrix<f64>> {
    let fail = |m: String| err(key, None, None, m, span);
    let n = rows.len();
    if n == 0 || n > MAX_SIZE {
        return Err(fail(format!(
            "give between 1 and {MAX_SIZE} rows (it has {n})"
        )));
    }
    let mut out = DMatrix::zeros(n, n);
    for (i, row) in rows.iter().enumerate() {
        let toml::Value::Array(row) = row else {
            return Err(fail(format!(
                "row {} is not an array of numbers: a matrix is written as rows, `[[a, b], [c, d]]`",
                i + 1
            )));
        };
        if row.len() != n {
            return Err(fail(format!(
                "row {} has {} entries, but the matrix has {n} rows (it must be square)",
                i + 1,
                row.len()
            )));
        }
        for (j, x) in row.iter().enumerate() {
            out[(i, j)] = match x {
                toml::Value::Float(f) => *f,
                toml::Value::Integer(k) => *k as f64,
                other => {
                    return Err(fail(format!(
                        "row {}, column {}: expected a number, found {}",
                        i + 1,
                        j + 1,
                        other.type_str()
                    )))
                }
            };
        }
    }
    Ok(out)
}

type ReadError = (Option<usize>, String);

/// A MatrixMarket file (the `nalgebra-sparse` reader), as a dense matrix; duplicate entries of a
/// coordinate file are summed (the format's convention).
fn read_mtx(bytes: &[u8], n: usize) -> std::result::Result<DMatrix<f64>, ReadError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        (Some(line), "not a text file (invalid UTF-8)".to_string())
    })?;
    // The size line is checked before the reader allocates anything of that size.
    if let Some((line, rows, cols)) = mtx_size(text) {
        if rows != n || cols != n {
            return Err((
                Some(line),
                format!("the matrix is {rows} × {cols}, but the block names {n} coordinates"),
            ));
        }
    }
    let coo = nalgebra_sparse::io::load_coo_from_matrix_market_str::<f64>(text).map_err(|e| {
        let line = pest_line(e.message());
        let msg = e.message().lines().next().unwrap_or("").trim().to_string();
        let msg = if line.is_some() {
            format!(
                "not a valid MatrixMarket file ({:?}): {}",
                e.kind(),
                e.message().replace('\n', " ")
            )
        } else {
            format!("not a valid MatrixMarket file ({:?}): {msg}", e.kind())
        };
        (line, msg)
    })?;
    let mut m = DMatrix::zeros(coo.nrows(), coo.ncols());
    for (i, j, v) in coo.triplet_iter() {
        m[(i, j)] += *v;
    }
    Ok(m)
}

/// The 1-based line and the size of a MatrixMarket file's size line (the first line that is
/// neither a comment nor blank).
fn mtx_size(text: &str) -> Option<(usize, usize, usize)> {
    let (k, line) = text
        .lines()
        .enumerate()
        .find(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('%'))?;
    let mut it = line.split_whitespace().map(|t| t.parse::<usize>().ok());
    let rows = it.next()??;
    let cols = it.next()??;
    Some((k + 1, rows, cols))
}

/// The line of a pest error message (` --> 3:5`), if it has one.
fn pest_line(message: &str) -> Option<usize> {
    let at = message.find("--> ")?;
    let rest = &message[at + 4..];
    let end = rest.find(':')?;
    rest[..end].trim().parse().ok()
}

/// A numpy `.npy` file (the `npyz` reader): 2-D, float64 or float32, C or Fortran order.
fn read_npy(bytes: &[u8], n: usize) -> std::result::Result<DMatrix<f64>, ReadError> {
    let bad = |m: String| (None, m);
    let file = npyz::NpyFile::new(bytes).map_err(|e| bad(format!("not a valid .npy file: {e}")))?;
    let shape = file.shape().to_vec();
    if shape.len() != 2 {
        return Err(bad(format!(
            "the array has {} dimensions (shape {shape:?}); a matrix has 2",
            shape.len()
        )));
    }
    let (rows, cols) = (shape[0] as usize, shape[1] as usize);
    if rows as u64 != shape[0] || cols as u64 != shape[1] || rows != n || cols != n {
        return Err(bad(format!(
            "the array is {} × {}, but the block names {n} coordinates",
            shape[0], shape[1]
        )));
    }
    let order = file.order();
    let values: Vec<f64> = match file.dtype() {
        npyz::DType::Plain(ts)
            if ts.type_char() == npyz::TypeChar::Float && ts.size_field() == 8 =>
        {
            file.into_vec::<f64>()
        }
        npyz::DType::Plain(ts)
            if ts.type_char() == npyz::TypeChar::Float && ts.size_field() == 4 =>
        {
            file.into_vec::<f32>()
                .map(|v| v.into_iter().map(f64::from).collect())
        }
        other => {
            return Err(bad(format!(
                "the array's dtype is `{}`; a matrix is float64 (or float32)",
                other.descr()
            )))
        }
    }
    .map_err(|e| bad(format!("cannot read the array's data: {e}")))?;
    if values.len() != rows * cols {
        return Err(bad(format!(
            "the array holds {} values, its shape {rows} × {cols} needs {}",
            values.len(),
            rows * cols
        )));
    }
    Ok(match order {
        npyz::Order::C => DMatrix::from_row_slice(rows, cols, &values),
        npyz::Order::Fortran => DMatrix::from_column_slice(rows, cols, &values),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A diagonal matrix: unit-vector terms exactly, values unchanged.
    #[test]
    fn diagonal_terms_are_unit_vectors() {
        let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![2.0, 0.0, 1e-6]));
        let b = MatrixBlock::new(MatrixTarget::Mass, a.clone(), DEFAULT_TOLERANCE).unwrap();
        assert_eq!(b.values(), &a);
        assert_eq!(b.rank(), 2);
        let mut terms = b.terms().to_vec();
        terms.sort_by_key(|t| t[0].0);
        assert_eq!(terms, vec![vec![(0, 1.0)], vec![(2, 1.0)]]);
    }

    /// A spring's k[[1, −1], [−1, 1]]: rank one, the term (1, −1)/√2, remainder exactly zero.
    #[test]
    fn spring_block_has_rank_one() {
        let k = 900.0;
        let a = DMatrix::from_row_slice(2, 2, &[k, -k, -k, k]);
        let b = MatrixBlock::new(MatrixTarget::Stiffness, a.clone(), DEFAULT_TOLERANCE).unwrap();
        assert_eq!(b.values(), &a);
        assert_eq!(b.rank(), 1);
        let t = &b.terms()[0];
        assert!((t[0].1 + t[1].1).abs() < 1e-15 && (t[0].1.abs() - 0.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn defects_name_the_entry() {
        let names: Vec<String> = ["a", "b"].iter().map(|s| s.to_string()).collect();
        let e = validate(DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.5, 1.0]), 1e-10).unwrap_err();
        assert!(
            matches!(e, MatrixDefect::Asymmetric { i: 0, j: 1, .. }),
            "{e:?}"
        );
        let m = e.describe("M", &names);
        assert!(m.contains("M[a, b] = 2 but M[b, a] = 2.5"), "{m}");
        let e = validate(DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]), 1e-10).unwrap_err();
        assert!(matches!(e, MatrixDefect::Minor { i: 0, j: 1, .. }), "{e:?}");
        let e = validate(DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, 1.0]), 1e-10).unwrap_err();
        assert!(
            matches!(e, MatrixDefect::NegativeDiagonal { i: 0, .. }),
            "{e:?}"
        );
        // Indefinite with every 2 × 2 minor fine: [[1, .9, -.9], [.9, 1, .9], [-.9, .9, 1]].
        let e = validate(
            DMatrix::from_row_slice(3, 3, &[1.0, 0.9, -0.9, 0.9, 1.0, 0.9, -0.9, 0.9, 1.0]),
            1e-10,
        )
        .unwrap_err();
        let MatrixDefect::Indefinite {
            scaled_eigenvalue, ..
        } = e
        else {
            panic!("{e:?}")
        };
        // Its eigenvalues: 1 − 1.8 = −0.8 (direction (1, −1, 1)) and 1.9 twice.
        assert!((scaled_eigenvalue + 0.8).abs() < 1e-12);
    }
}
