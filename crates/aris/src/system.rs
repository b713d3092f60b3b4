//! The element abstraction and the assembled linear system.
//!
//! Every physical part of every model in aris is one [`Element`]: an inertia, a spring or a
//! viscous damper acting on a *linear combination* `a·z` of the named coordinates `z`,
//!
//! ```text
//! T = ½ m (a·ż)²,   V = ½ k (a·z)²,   R = ½ c (a·ż)²   (Rayleigh dissipation)
//! ```
//!
//! so that it adds the rank-one term `value · a aᵀ` to M, K or C. Levers, hydraulic area ratios
//! and the projection of a rigid body's motion on an isolator axis are all such combinations
//! (see `shared/seed/NOTES.md`). A rigid element (`k = ∞`) is the linear constraint `a·z = 0`;
//! [`LinearModel::reduce`] eliminates all constraints exactly by an orthonormal null-space
//! basis `N` (z = N q), never by a large number.
//!
//! Inputs are forces on combinations (generalised force `f·a` on the coordinates). Outputs are
//! linear combinations of displacements, velocities and accelerations of the coordinates,
//! `y = d·z + v·ż + a·z̈`, which covers a point's motion, an element's force (`k a·z + c a·ż`)
//! and derived channels such as the fuselage-c.g. transmissibility `M_F z̈_F / F_R`.
//!
//! Units: SI throughout (kg, kg·m², N/m, N·m/rad, N·s/m, m, rad, N, Pa).

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};
pub use crate::matrices::{MatrixBlock, MatrixTarget};

/// A linear combination of coordinates: `(coordinate index, coefficient)` pairs.
pub type Combination = Vec<(usize, f64)>;

/// What an element contributes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ElementKind {
    /// Inertia, kg (or kg·m² on an angle): adds `m a aᵀ` to M.
    Inertia(f64),
    /// Spring, N/m (or N·m/rad): adds `k a aᵀ` to K.
    Spring(f64),
    /// Viscous damper, N·s/m: adds `c a aᵀ` to C.
    Damper(f64),
    /// Rigid link (a spring of infinite stiffness): the constraint `a·z = 0`.
    Rigid,
    /// A symmetric positive semi-definite matrix block added to M, C or K on the element's
    /// coordinates (`on` lists them, each with coefficient 1, in the block's order), its values
    /// in [`Element::block`]: a model given as matrices (`[matrices]`, see
    /// [`crate::matrices`]). Its unit-weight pattern is the sum of its unit rank-one terms
    /// ([`MatrixBlock::terms`]), so it has the block's null space and takes part in the
    /// structural decisions as elements do.
    Matrix(MatrixTarget),
}

/// One inertia, spring, damper or rigid link acting on a linear combination of coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    /// A name for messages and reports, e.g. `isolator.k_d`.
    pub name: String,
    /// What it is and its value.
    pub kind: ElementKind,
    /// The combination it acts on.
    pub on: Combination,
    /// The values of an [`ElementKind::Matrix`] element (`None` for every other kind).
    pub block: Option<Arc<MatrixBlock>>,
}

impl Element {
    /// An element of the given kind (not a matrix: see [`Element::matrix`]).
    pub fn new(name: impl Into<String>, kind: ElementKind, on: Combination) -> Self {
        Self {
            name: name.into(),
            kind,
            on,
            block: None,
        }
    }

    /// A matrix block on the coordinates `coordinates` (the block's rows, in order).
    pub fn matrix(name: impl Into<String>, block: MatrixBlock, coordinates: &[usize]) -> Self {
        Self {
            name: name.into(),
            kind: ElementKind::Matrix(block.target()),
            on: coordinates.iter().map(|&i| (i, 1.0)).collect(),
            block: Some(Arc::new(block)),
        }
    }
}

/// A named force input acting on a combination of coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Input {
    /// Its name, e.g. `f_r`.
    pub name: String,
    /// The generalised force direction.
    pub on: Combination,
}

/// A named output `y = d·z + v·ż + a·z̈` per unit input.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Its name, e.g. `transmissibility`.
    pub name: String,
    /// Unit of the output per unit input, e.g. `1` or `m/N`.
    pub unit: String,
    /// Coefficients on displacements.
    pub displacement: Combination,
    /// Coefficients on velocities.
    pub velocity: Combination,
    /// Coefficients on accelerations.
    pub acceleration: Combination,
}

/// Which derivative an output observes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// z
    Displacement,
    /// ż
    Velocity,
    /// z̈
    Acceleration,
}

impl Quantity {
    /// SI unit of this quantity of a translational coordinate.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Displacement => "m",
            Quantity::Velocity => "m/s",
            Quantity::Acceleration => "m/s²",
        }
    }
}

impl Output {
    /// An output observing one quantity of a combination.
    pub fn of(
        name: impl Into<String>,
        unit: impl Into<String>,
        quantity: Quantity,
        on: Combination,
    ) -> Self {
        let mut o = Self {
            name: name.into(),
            unit: unit.into(),
            displacement: vec![],
            velocity: vec![],
            acceleration: vec![],
        };
        match quantity {
            Quantity::Displacement => o.displacement = on,
            Quantity::Velocity => o.velocity = on,
            Quantity::Acceleration => o.acceleration = on,
        }
        o
    }
}

/// A lumped linear model: named coordinates, elements, inputs and outputs.
///
/// Build it with [`LinearModel::coordinate`], [`LinearModel::add`], [`LinearModel::add_input`]
/// and [`LinearModel::add_output`]; every value is checked as it is added.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinearModel {
    coordinates: Vec<String>,
    elements: Vec<Element>,
    inputs: Vec<Input>,
    outputs: Vec<Output>,
}

/// The assembled matrices of a [`LinearModel`] on its original coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Assembled {
    /// Mass matrix M, symmetric positive semi-definite.
    pub m: DMatrix<f64>,
    /// Damping matrix C, symmetric positive semi-definite.
    pub c: DMatrix<f64>,
    /// Stiffness matrix K (finite springs only), symmetric positive semi-definite.
    pub k: DMatrix<f64>,
    /// Constraint rows G (one per rigid element): G z = 0.
    pub g: DMatrix<f64>,
}

/// A combination with repeated coordinates summed (in order of appearance, as [`dense`]
/// does), each coordinate once.
///
/// `pos` is scratch of one entry per coordinate, all `usize::MAX` on entry and on return
/// (where each coordinate went in the result): `O(|a|)` instead of a search per entry, the
/// same sums in the same order (the first `0.0 + a`, then `+=` in order of appearance).
fn merged(on: &Combination, pos: &mut [usize]) -> Combination {
    let mut out: Combination = Vec::with_capacity(on.len());
    for &(i, a) in on {
        match pos[i] {
            usize::MAX => {
                pos[i] = out.len();
                out.push((i, 0.0 + a));
            }
            p => out[p].1 += a,
        }
    }
    for &(i, _) in &out {
        pos[i] = usize::MAX;
    }
    out
}

/// `A += v·(a aᵀ)` on the entries the combination touches (`(aᵢ aⱼ)·v` per entry, as the
/// dense outer product scaled by v computes it).
///
/// The entries are visited column by column with the combination stably sorted by
/// coordinate, so that a run of consecutive coordinates is one contiguous slice of the
/// column (a vectorised loop). Each entry still receives the same products in the same order
/// as the plain double loop over `a` (pairs with the same coordinates keep their relative
/// order in a stable sort), so the result is bit for bit the same.
fn add_rank_one(m: &mut DMatrix<f64>, a: &Combination, v: f64) {
    if a.len() <= 4 {
        for &(j, aj) in a {
            for &(i, ai) in a {
                m[(i, j)] += (ai * aj) * v;
            }
        }
        return;
    }
    let n = m.nrows();
    let mut s = a.clone();
    s.sort_by_key(|t| t.0);
    let val: Vec<f64> = s.iter().map(|t| t.1).collect();
    // Runs of consecutive coordinates: (first position in s, length).
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for p in 0..s.len() {
        match runs.last_mut() {
            Some((st, len)) if s[*st].0 + *len == s[p].0 => *len += 1,
            _ => runs.push((p, 1)),
        }
    }
    // `AddRuns::with_simd` is `#[inline(always)]` down to the loop: compiled inside pulp's
    // target-feature function (AVX-512 / AVX2 / baseline).
    pulp::Arch::new().dispatch(AddRuns {
        data: m.as_mut_slice(),
        n,
        s: &s,
        val: &val,
        runs: &runs,
        v,
    })
}

/// [`add_runs`] as a pulp operation.
struct AddRuns<'a> {
    data: &'a mut [f64],
    n: usize,
    s: &'a [(usize, f64)],
    val: &'a [f64],
    runs: &'a [(usize, usize)],
    v: f64,
}

impl pulp::WithSimd for AddRuns<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        add_runs(self.data, self.n, self.s, self.val, self.runs, self.v)
    }
}

/// The loop of [`add_rank_one`] over the columns of the sorted combination `s` and its runs;
/// compiled also for AVX-512F and AVX2 (chosen at run time; no FMA contraction in any, so
/// the results are the same bit for bit).
#[inline(always)]
fn add_runs(
    data: &mut [f64],
    n: usize,
    s: &[(usize, f64)],
    val: &[f64],
    runs: &[(usize, usize)],
    v: f64,
) {
    for &(j, aj) in s {
        let col = &mut data[j * n..(j + 1) * n];
        for &(st, len) in runs {
            let i0 = s[st].0;
            for (dst, &ai) in col[i0..i0 + len].iter_mut().zip(&val[st..st + len]) {
                *dst += (ai * aj) * v;
            }
        }
    }
}

/// The nonzero pattern of a matrix' columns, for products with a sparse basis N.
struct SparseCols {
    /// Per column: (row, value) of its nonzero entries.
    cols: Vec<Vec<(usize, f64)>>,
}

impl SparseCols {
    fn of(a: &DMatrix<f64>) -> Self {
        let cols = (0..a.ncols())
            .map(|j| {
                (0..a.nrows())
                    .filter(|&i| a[(i, j)] != 0.0)
                    .map(|i| (i, a[(i, j)]))
                    .collect()
            })
            .collect();
        Self { cols }
    }

    /// `Nᵀ A N` for this N: `(A N)[:, j] = Σ A[:, i] N[i, j]`, then
    /// `(Nᵀ A N)[l, j] = Σ N[i, l] (A N)[i, j]`, in `O(n·nnz(N))`.
    fn congruence(&self, a: &DMatrix<f64>) -> DMatrix<f64> {
        let n = a.nrows();
        let r = self.cols.len();
        let mut an = DMatrix::zeros(n, r);
        for (j, col) in self.cols.iter().enumerate() {
            let mut out = an.column_mut(j);
            for &(i, v) in col {
                out.axpy(v, &a.column(i), 1.0);
            }
        }
        DMatrix::from_fn(r, r, |l, j| {
            self.cols[l].iter().map(|&(i, v)| v * an[(i, j)]).sum()
        })
    }
}

fn dense(n: usize, on: &Combination) -> DVector<f64> {
    let mut v = DVector::zeros(n);
    for &(i, a) in on {
        v[i] += a;
    }
    v
}

impl LinearModel {
    /// An empty model.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a coordinate (or returns the index of an existing one with that name).
    pub fn coordinate(&mut self, name: &str) -> usize {
        if let Some(i) = self.index_of(name) {
            return i;
        }
        self.coordinates.push(name.to_string());
        self.coordinates.len() - 1
    }

    /// Index of a coordinate by name.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.coordinates.iter().position(|c| c == name)
    }

    /// The coordinate names, in order.
    pub fn coordinates(&self) -> &[String] {
        &self.coordinates
    }

    /// The elements.
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }

    /// The inputs.
    pub fn inputs(&self) -> &[Input] {
        &self.inputs
    }

    /// The outputs.
    pub fn outputs(&self) -> &[Output] {
        &self.outputs
    }

    fn check_combination(&self, what: &str, on: &Combination) -> Result<()> {
        if on.is_empty() || on.iter().all(|&(_, a)| a == 0.0) {
            return Err(Error::InvalidModel {
                message: format!("{what} acts on no coordinate (all coefficients zero)"),
                span: None,
            });
        }
        for &(i, a) in on {
            if i >= self.coordinates.len() {
                return Err(Error::InvalidModel {
                    message: format!("{what} refers to coordinate #{i}, which does not exist"),
                    span: None,
                });
            }
            if !a.is_finite() {
                return Err(Error::InvalidParameter {
                    key: what.to_string(),
                    value: a,
                    expected: "coefficients must be finite".into(),
                    span: None,
                });
            }
        }
        Ok(())
    }

    /// Adds an element after checking its value (finite and ≥ 0) and its combination.
    pub fn add(&mut self, element: Element) -> Result<()> {
        let (value, unit) = match element.kind {
            ElementKind::Inertia(v) => (v, "an inertia must be finite and >= 0"),
            ElementKind::Spring(v) => (
                v,
                "a stiffness must be >= 0 (write \"inf\" for a rigid link)",
            ),
            ElementKind::Damper(v) => (v, "a damping coefficient must be finite and >= 0"),
            ElementKind::Rigid | ElementKind::Matrix(_) => (0.0, ""),
        };
        if !value.is_finite() || value < 0.0 {
            return Err(Error::InvalidParameter {
                key: element.name.clone(),
                value,
                expected: unit.into(),
                span: None,
            });
        }
        self.check_combination(&element.name, &element.on)?;
        if matches!(element.kind, ElementKind::Matrix(_)) != element.block.is_some() {
            return Err(Error::InvalidModel {
                message: format!(
                    "{}: a matrix element needs its block, and only a matrix element has one",
                    element.name
                ),
                span: None,
            });
        }
        if let (ElementKind::Matrix(target), Some(block)) = (element.kind, &element.block) {
            if target != block.target() {
                return Err(Error::InvalidModel {
                    message: format!(
                        "{}: the kind and the block name different matrices",
                        element.name
                    ),
                    span: None,
                });
            }
            let mut seen = vec![false; self.coordinates.len()];
            let unique = element
                .on
                .iter()
                .all(|&(i, _)| !std::mem::replace(&mut seen[i], true));
            if block.size() != element.on.len()
                || !unique
                || element.on.iter().any(|&(_, a)| a != 1.0)
            {
                return Err(Error::InvalidModel {
                    message: format!(
                        "{}: a {}×{} matrix block needs {} distinct coordinates, each with coefficient 1 (it has {})",
                        element.name,
                        block.size(),
                        block.size(),
                        block.size(),
                        element.on.len()
                    ),
                    span: None,
                });
            }
        }
        self.elements.push(element);
        Ok(())
    }

    /// Adds a named force input.
    pub fn add_input(&mut self, input: Input) -> Result<()> {
        self.check_combination(&format!("input `{}`", input.name), &input.on)?;
        if self.inputs.iter().any(|i| i.name == input.name) {
            return Err(Error::InvalidModel {
                message: format!("input `{}` is defined twice", input.name),
                span: None,
            });
        }
        self.inputs.push(input);
        Ok(())
    }

    /// Adds a named output.
    pub fn add_output(&mut self, output: Output) -> Result<()> {
        let what = format!("output `{}`", output.name);
        let mut all = output.displacement.clone();
        all.extend(&output.velocity);
        all.extend(&output.acceleration);
        self.check_combination(&what, &all)?;
        if self.outputs.iter().any(|o| o.name == output.name) {
            return Err(Error::InvalidModel {
                message: format!("{what} is defined twice"),
                span: None,
            });
        }
        self.outputs.push(output);
        Ok(())
    }

    /// The same model with every damper removed (the paper's tuning equations disregard
    /// damping; this is the model they describe).
    pub fn without_damping(&self) -> Self {
        let mut m = self.clone();
        m.elements.retain(|e| match &e.kind {
            ElementKind::Damper(_) => false,
            ElementKind::Matrix(t) => *t != MatrixTarget::Damping,
            _ => true,
        });
        // Outputs that observe damper forces keep their coefficients: they are data of the
        // output, not elements.
        m
    }

    /// Replaces output `index` (used to analyse a variant of an output, e.g. its displacement
    /// form for transmission zeros).
    pub fn replace_output(&mut self, index: usize, output: Output) {
        self.outputs[index] = output;
    }

    /// Index of an input by name.
    pub fn input_index(&self, name: &str) -> Result<usize> {
        self.inputs
            .iter()
            .position(|i| i.name == name)
            .ok_or_else(|| Error::UnknownName {
                what: "input".into(),
                name: name.into(),
                available: self
                    .inputs
                    .iter()
                    .map(|i| i.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Index of an output by name.
    pub fn output_index(&self, name: &str) -> Result<usize> {
        self.outputs
            .iter()
            .position(|o| o.name == name)
            .ok_or_else(|| Error::UnknownName {
                what: "channel".into(),
                name: name.into(),
                available: self
                    .outputs
                    .iter()
                    .map(|o| o.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Assembles M, C, K and the constraint rows G on the original coordinates:
    /// `M = Σ mᵢ aᵢ aᵢᵀ`, `C = Σ cᵢ aᵢ aᵢᵀ`, `K = Σ kᵢ aᵢ aᵢᵀ`, `G = [aⱼᵀ]` for rigid j.
    ///
    /// Each rank-one term is added only on the coordinates its combination touches
    /// (`O(|a|²)` per element, not `O(n²)`); entry by entry the same sums as the dense outer
    /// products `v·(a aᵀ)`, in the same order, so the result is identical to them.
    pub fn assemble(&self) -> Assembled {
        let n = self.coordinates.len();
        let mut m = DMatrix::zeros(n, n);
        let mut c = DMatrix::zeros(n, n);
        let mut k = DMatrix::zeros(n, n);
        let mut rows = Vec::new();
        let mut pos = vec![usize::MAX; n];
        for e in &self.elements {
            match &e.kind {
                ElementKind::Inertia(v) => add_rank_one(&mut m, &merged(&e.on, &mut pos), *v),
                ElementKind::Spring(v) => add_rank_one(&mut k, &merged(&e.on, &mut pos), *v),
                ElementKind::Damper(v) => add_rank_one(&mut c, &merged(&e.on, &mut pos), *v),
                ElementKind::Rigid => rows.push(dense(n, &e.on).normalize()),
                ElementKind::Matrix(target) => {
                    let b = e.block.as_ref().expect("checked by add");
                    let dst = match target {
                        MatrixTarget::Mass => &mut m,
                        MatrixTarget::Damping => &mut c,
                        MatrixTarget::Stiffness => &mut k,
                    };
                    let values = b.values();
                    for (bj, &(j, _)) in e.on.iter().enumerate() {
                        for (bi, &(i, _)) in e.on.iter().enumerate() {
                            dst[(i, j)] += values[(bi, bj)];
                        }
                    }
                }
            }
        }
        let mut g = DMatrix::zeros(rows.len(), n);
        for (r, a) in rows.iter().enumerate() {
            g.set_row(r, &a.transpose());
        }
        Assembled { m, c, k, g }
    }

    /// The unit-weight patterns `Σ âᵢ âᵢᵀ` (`âᵢ = aᵢ/|aᵢ|`) of the inertias, dampers and
    /// springs with a nonzero value, on the original coordinates (see [`Reduced::m_pattern`]).
    fn patterns(&self) -> [DMatrix<f64>; 3] {
        let n = self.coordinates.len();
        let mut pat = [
            DMatrix::zeros(n, n),
            DMatrix::zeros(n, n),
            DMatrix::zeros(n, n),
        ];
        let mut pos = vec![usize::MAX; n];
        for e in &self.elements {
            let slot = match &e.kind {
                ElementKind::Inertia(v) if *v > 0.0 => 0,
                ElementKind::Damper(v) if *v > 0.0 => 1,
                ElementKind::Spring(v) if *v > 0.0 => 2,
                ElementKind::Matrix(target) => {
                    let b = e.block.as_ref().expect("checked by add");
                    let slot = match target {
                        MatrixTarget::Mass => 0,
                        MatrixTarget::Damping => 1,
                        MatrixTarget::Stiffness => 2,
                    };
                    // Each term is a unit combination over the block's coordinates.
                    for term in b.terms() {
                        let a: Combination = term.iter().map(|&(l, v)| (e.on[l].0, v)).collect();
                        add_rank_one(&mut pat[slot], &a, 1.0);
                    }
                    continue;
                }
                _ => continue,
            };
            let mut a = merged(&e.on, &mut pos);
            let norm = a.iter().map(|t| t.1 * t.1).sum::<f64>().sqrt();
            for t in &mut a {
                t.1 /= norm;
            }
            add_rank_one(&mut pat[slot], &a, 1.0);
        }
        pat
    }

    /// Eliminates the constraints exactly and returns the reduced system on `q`, `z = N q`.
    pub fn reduce(&self) -> Result<Reduced> {
        self.reduce_with(true)
    }

    /// As [`LinearModel::reduce`]; with `patterns` false the three unit-weight patterns are
    /// left empty (0 × 0) for a caller that may not read them (`FrfPlan::new`: the
    /// component-mode path never does), to be completed by [`LinearModel::fill_patterns`]
    /// before the value is read or handed out. Everything else is the same bit for bit.
    pub(crate) fn reduce_with(&self, patterns: bool) -> Result<Reduced> {
        let n = self.coordinates.len();
        if n == 0 {
            return Err(Error::InvalidModel {
                message: "the model has no coordinates".into(),
                span: None,
            });
        }
        let asm = self.assemble();
        let basis = null_space(&asm.g, n);
        if basis.ncols() == 0 {
            return Err(Error::InvalidModel {
                message: "the rigid links fix every coordinate: nothing can move".into(),
                span: None,
            });
        }
        let identity = asm.g.nrows() == 0;
        let sparse = (!identity).then(|| SparseCols::of(&basis));
        let congruence = |a: DMatrix<f64>| congruence(sparse.as_ref(), a);
        let [mp, cp, kp] = if patterns {
            self.patterns().map(congruence)
        } else {
            std::array::from_fn(|_| DMatrix::zeros(0, 0))
        };
        let (m, c, k) = (congruence(asm.m), congruence(asm.c), congruence(asm.k));
        // Rows on q: aᵀ N = Σ aᵢ N[i, :] over the combination's entries. With N = I that is
        // `r[i] += aᵢ` (aᵢ·1 = aᵢ, and the products with N's zeros add ±0 to entries that
        // are +0 or nonzero: no change), so only the combination's entries are visited.
        let row = |on: &Combination| {
            let mut r = nalgebra::RowDVector::<f64>::zeros(basis.ncols());
            if identity {
                for &(i, a) in on {
                    r[i] += a;
                }
                return r;
            }
            for &(i, a) in on {
                for j in 0..r.len() {
                    r[j] += a * basis[(i, j)];
                }
            }
            r
        };
        let mut b = DMatrix::zeros(basis.ncols(), self.inputs.len());
        for (j, input) in self.inputs.iter().enumerate() {
            b.set_column(j, &row(&input.on).transpose());
        }
        let outputs = self
            .outputs
            .iter()
            .map(|o| ReducedOutput {
                displacement: row(&o.displacement),
                velocity: row(&o.velocity),
                acceleration: row(&o.acceleration),
            })
            .collect();
        Ok(Reduced {
            basis,
            m,
            c,
            k,
            m_pattern: mp,
            c_pattern: cp,
            k_pattern: kp,
            b,
            outputs,
        })
    }

    /// Completes a [`Reduced`] of this model made by `reduce_with(false)`: its three
    /// patterns, computed exactly as [`LinearModel::reduce`] computes them (a no-op when
    /// they are there).
    pub(crate) fn fill_patterns(&self, r: &mut Reduced) {
        if r.m_pattern.nrows() == r.basis.ncols() && r.basis.ncols() > 0 {
            return;
        }
        let identity = !self
            .elements
            .iter()
            .any(|e| matches!(e.kind, ElementKind::Rigid));
        let sparse = (!identity).then(|| SparseCols::of(&r.basis));
        let [mp, cp, kp] = self.patterns().map(|a| congruence(sparse.as_ref(), a));
        r.m_pattern = mp;
        r.c_pattern = cp;
        r.k_pattern = kp;
    }
}

/// `Nᵀ A N`: without rigid links N = I and the congruence is the matrix itself (the sparse
/// assembly is exactly symmetric); otherwise by N's sparsity (identity columns for the
/// untouched coordinates, dense ones only within a constraint group), symmetrized.
fn congruence(sparse: Option<&SparseCols>, a: DMatrix<f64>) -> DMatrix<f64> {
    match sparse {
        None => a,
        Some(sp) => symmetrize(sp.congruence(&a)),
    }
}

/// An output's coefficients on the reduced coordinates q.
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedOutput {
    /// On q.
    pub displacement: nalgebra::RowDVector<f64>,
    /// On q̇.
    pub velocity: nalgebra::RowDVector<f64>,
    /// On q̈.
    pub acceleration: nalgebra::RowDVector<f64>,
}

/// The constraint-free system `M q̈ + C q̇ + K q = B u`, with `z = N q`.
#[derive(Debug, Clone, PartialEq)]
pub struct Reduced {
    /// N: orthonormal basis of the constraints' null space (n × r).
    pub basis: DMatrix<f64>,
    /// Nᵀ M N.
    pub m: DMatrix<f64>,
    /// Nᵀ C N.
    pub c: DMatrix<f64>,
    /// Nᵀ K N.
    pub k: DMatrix<f64>,
    /// `Nᵀ (Σ âᵢ âᵢᵀ) N` over the inertias with a nonzero value, `âᵢ = aᵢ/|aᵢ|`: the same
    /// null space as M, but with every element weighted 1, so which directions are massless
    /// is decided by geometry alone, whatever the masses' values (1e-9 kg beside 1e9 kg).
    pub m_pattern: DMatrix<f64>,
    /// The same for the dampers (null space of C).
    pub c_pattern: DMatrix<f64>,
    /// The same for the springs (null space of K: the rigid-body directions).
    pub k_pattern: DMatrix<f64>,
    /// Nᵀ F, one column per input.
    pub b: DMatrix<f64>,
    /// The outputs on q.
    pub outputs: Vec<ReducedOutput>,
}

impl Reduced {
    /// The rigid-body directions: a basis of the reduced stiffness's null space (r × n_rigid,
    /// columns of unit norm), decided on [`Reduced::k_pattern`] — by geometry, so a 1 N/m
    /// spring beside a 1e15 N/m one is a restraint (K itself cannot tell: 1e15 + 1e-6 rounds
    /// to 1e15), and rounding noise is not.
    pub fn rigid_body_directions(&self) -> DMatrix<f64> {
        crate::psd::psd_split(&self.k_pattern).null
    }
}

/// `(A + Aᵀ)/2`: removes the rounding asymmetry of a congruence `Wᵀ A W`.
pub(crate) fn symmetrize(a: DMatrix<f64>) -> DMatrix<f64> {
    (&a + a.transpose()) * 0.5
}

/// Orthonormal basis of `{z : G z = 0}` (n × (n − rank G)).
///
/// Structure-preserving: a coordinate that no constraint touches keeps its own unit column,
/// and coordinates are mixed only within a connected group of constraints (a union–find over
/// the rows' nonzero columns). Within a group the basis is the right singular vectors of G_g
/// whose singular values are below `1e-10·max(1, σ_max)` (rows of G are unit vectors).
/// So a massless pendulum angle beside a hinge-constrained gearbox stays an exact massless
/// reduced coordinate instead of a rounding-level mixture of massive ones.
fn null_space(g: &DMatrix<f64>, n: usize) -> DMatrix<f64> {
    if g.nrows() == 0 {
        return DMatrix::identity(n, n);
    }
    // Union–find of coordinates joined by a constraint row.
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let mut touched = vec![false; n];
    for r in 0..g.nrows() {
        let cols: Vec<usize> = (0..n).filter(|&j| g[(r, j)] != 0.0).collect();
        for &j in &cols {
            touched[j] = true;
        }
        for w in cols.windows(2) {
            let (a, b) = (find(&mut parent, w[0]), find(&mut parent, w[1]));
            if a != b {
                parent[a] = b;
            }
        }
    }
    let mut cols: Vec<DVector<f64>> = Vec::new();
    let mut done = vec![false; n];
    for j in 0..n {
        if done[j] {
            continue;
        }
        if !touched[j] {
            done[j] = true;
            let mut e = DVector::zeros(n);
            e[j] = 1.0;
            cols.push(e);
            continue;
        }
        let root = find(&mut parent, j);
        let members: Vec<usize> = (0..n)
            .filter(|&i| touched[i] && find(&mut parent, i) == root)
            .collect();
        for &i in &members {
            done[i] = true;
        }
        let rows: Vec<usize> = (0..g.nrows())
            .filter(|&r| members.iter().any(|&i| g[(r, i)] != 0.0))
            .collect();
        // SVD of the group's rows, padded with zero rows to be square so that V is complete;
        // singular values are accurate to ε (not √ε as eigenvalues of GᵀG would be), so
        // constraints independent to 1e-10 stay independent.
        let m = members.len().max(rows.len());
        let gg = DMatrix::from_fn(m, members.len(), |a, b| {
            if a < rows.len() {
                g[(rows[a], members[b])]
            } else {
                0.0
            }
        });
        let svd = gg.svd(false, true);
        let vt = svd.v_t.expect("requested");
        let smax = svd.singular_values.iter().cloned().fold(0.0_f64, f64::max);
        let tol = 1e-10 * smax.max(1.0);
        for k in 0..svd.singular_values.len() {
            if svd.singular_values[k] <= tol {
                let mut v = DVector::zeros(n);
                for (a, &i) in members.iter().enumerate() {
                    v[i] = vt[(k, a)];
                }
                cols.push(v);
            }
        }
    }
    if cols.is_empty() {
        DMatrix::zeros(n, 0)
    } else {
        DMatrix::from_columns(&cols)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two masses, a spring between them and a rigid link z1 = z2: the reduced system is one
    /// mass of m1 + m2 (checked by hand: q = (z1 + z2)/√2, NᵀMN = (m1 + m2)/2 per unit q, and
    /// the spring acting on z1 − z2 vanishes on the constraint).
    #[test]
    fn rigid_link_is_eliminated_exactly() {
        let mut m = LinearModel::new();
        let a = m.coordinate("a");
        let b = m.coordinate("b");
        m.add(Element::new(
            "ma",
            ElementKind::Inertia(2.0),
            vec![(a, 1.0)],
        ))
        .unwrap();
        m.add(Element::new(
            "mb",
            ElementKind::Inertia(3.0),
            vec![(b, 1.0)],
        ))
        .unwrap();
        m.add(Element::new(
            "k",
            ElementKind::Spring(7.0),
            vec![(a, 1.0), (b, -1.0)],
        ))
        .unwrap();
        m.add(Element::new(
            "link",
            ElementKind::Rigid,
            vec![(a, 1.0), (b, -1.0)],
        ))
        .unwrap();
        let r = m.reduce().unwrap();
        assert_eq!(r.basis.ncols(), 1);
        let n = r.basis.column(0);
        // Physical mass along the allowed motion z = n q with |n| = 1: m_eff = Σ mᵢ nᵢ² = 2.5.
        assert!((r.m[(0, 0)] - 2.5).abs() < 1e-14);
        assert!(r.k[(0, 0)].abs() < 1e-14);
        assert!((n[0] - n[1]).abs() < 1e-14);
    }

    use crate::testing::uniform;

    /// A random model of `n` coordinates: single-coordinate masses, springs and dampers,
    /// long combinations (runs of consecutive coordinates, gaps, repeated coordinates and
    /// zero coefficients, as a fuselage attachment has), matrix blocks, and with `rigid`
    /// two rigid links; one input, outputs of every kind.
    fn random_model(n: usize, rigid: bool, seed: u64) -> LinearModel {
        let mut st = seed;
        let mut m = LinearModel::new();
        for i in 0..n {
            m.coordinate(&format!("z{i}"));
        }
        for i in 0..n {
            let v = 0.5 + uniform(&mut st);
            m.add(Element::new(
                format!("m{i}"),
                ElementKind::Inertia(v),
                vec![(i, 1.0)],
            ))
            .unwrap();
        }
        for e in 0..3 * n {
            let len = 1 + (uniform(&mut st) * n as f64) as usize % n;
            let start = (uniform(&mut st) * n as f64) as usize % n;
            let mut on: Combination = Vec::new();
            for l in 0..len {
                // Mostly consecutive, sometimes a gap or a repeat, sometimes a zero.
                let i = match (uniform(&mut st) * 10.0) as usize {
                    0 => (start + l + 3) % n,
                    1 => start,
                    _ => (start + l) % n,
                };
                let a = if uniform(&mut st) < 0.05 {
                    0.0
                } else {
                    2.0 * uniform(&mut st) - 1.0
                };
                on.push((i, a));
            }
            on.push((start, 1.0));
            let v = 1e3 * uniform(&mut st);
            let kind = match e % 4 {
                0 => ElementKind::Spring(v),
                1 => ElementKind::Damper(v),
                2 => ElementKind::Inertia(v),
                _ => ElementKind::Spring(0.0),
            };
            m.add(Element::new(format!("e{e}"), kind, on)).unwrap();
        }
        let coords = [1, 3, 4];
        let vals = DMatrix::from_fn(3, 3, |i, j| if i == j { 2.0 } else { -0.5 });
        for target in [MatrixTarget::Mass, MatrixTarget::Stiffness] {
            let block = MatrixBlock::new(target, vals.clone(), 1e-12).unwrap();
            m.add(Element::matrix(format!("{target:?}"), block, &coords))
                .unwrap();
        }
        if rigid {
            m.add(Element::new(
                "r0",
                ElementKind::Rigid,
                vec![(0, 1.0), (2, -1.0)],
            ))
            .unwrap();
            m.add(Element::new(
                "r1",
                ElementKind::Rigid,
                vec![(n - 1, 1.0), (n - 2, 0.5)],
            ))
            .unwrap();
        }
        m.add_input(Input {
            name: "f".into(),
            on: vec![(0, 1.0), (n / 2, -0.3), (0, 0.25)],
        })
        .unwrap();
        for (o, q) in [
            Quantity::Displacement,
            Quantity::Velocity,
            Quantity::Acceleration,
        ]
        .into_iter()
        .enumerate()
        {
            let on = vec![(o, 1.0), (n - 1 - o, -2.0), (o, 0.5)];
            m.add_output(Output::of(format!("y{o}"), "m", q, on))
                .unwrap();
        }
        m
    }

    /// The textbook assembly: `M = Σ v (a aᵀ)` by dense outer products of the dense
    /// combinations, `Σ âᵢ âᵢᵀ` likewise for the patterns (the reference the sparse,
    /// vectorised assembly must equal bit for bit).
    fn dense_reference(m: &LinearModel) -> ([DMatrix<f64>; 3], [DMatrix<f64>; 3]) {
        let n = m.coordinates().len();
        let z = || DMatrix::<f64>::zeros(n, n);
        let (mut mat, mut pat) = ([z(), z(), z()], [z(), z(), z()]);
        for e in m.elements() {
            let (slot, v) = match e.kind {
                ElementKind::Inertia(v) => (0, v),
                ElementKind::Damper(v) => (1, v),
                ElementKind::Spring(v) => (2, v),
                ElementKind::Matrix(t) => {
                    let slot = match t {
                        MatrixTarget::Mass => 0,
                        MatrixTarget::Damping => 1,
                        MatrixTarget::Stiffness => 2,
                    };
                    let b = e.block.as_ref().unwrap();
                    for (bj, &(j, _)) in e.on.iter().enumerate() {
                        for (bi, &(i, _)) in e.on.iter().enumerate() {
                            mat[slot][(i, j)] += b.values()[(bi, bj)];
                        }
                    }
                    for term in b.terms() {
                        let mut a = DVector::<f64>::zeros(n);
                        for &(l, c) in term {
                            a[e.on[l].0] += c;
                        }
                        pat[slot] += &a * a.transpose();
                    }
                    continue;
                }
                ElementKind::Rigid => continue,
            };
            let a = dense(n, &e.on);
            // Entry by entry (ai·aj)·v, as `v·(a aᵀ)` is meant.
            mat[slot] += (&a * a.transpose()).map(|x| x * v);
            if v > 0.0 {
                let u = &a / a.norm();
                pat[slot] += &u * u.transpose();
            }
        }
        (mat, pat)
    }

    /// `add_rank_one` (sorted runs, vectorised) equals the plain double loop over the
    /// combination bit for bit, repeated coordinates and gaps included.
    #[test]
    fn rank_one_by_runs_equals_the_double_loop() {
        let mut st = 7u64;
        for case in 0..200 {
            let n = 1 + case % 40;
            let len = 1 + (uniform(&mut st) * 3.0 * n as f64) as usize;
            let a: Combination = (0..len)
                .map(|_| {
                    let i = (uniform(&mut st) * n as f64) as usize % n;
                    (i, 2.0 * uniform(&mut st) - 1.0)
                })
                .collect();
            let v = 10.0 * uniform(&mut st);
            let start = DMatrix::from_fn(n, n, |_, _| uniform(&mut st));
            let mut fast = start.clone();
            add_rank_one(&mut fast, &a, v);
            let mut plain = start;
            for &(j, aj) in &a {
                for &(i, ai) in &a {
                    plain[(i, j)] += (ai * aj) * v;
                }
            }
            assert!(
                fast.iter()
                    .zip(plain.iter())
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
                "case {case}"
            );
        }
    }

    /// The assembly and (without rigid links, N = I) the reduced patterns equal the dense
    /// textbook sums exactly (==, not to a tolerance: every entry is the same sum of the
    /// same products in the same order); with rigid links the patterns made later by
    /// `fill_patterns` equal those of `reduce()` exactly, and everything else is the same.
    #[test]
    fn sparse_assembly_and_lazy_patterns_equal_the_references() {
        for seed in 0..12u64 {
            for rigid in [false, true] {
                let n = 7 + (seed as usize * 5) % 23;
                let m = random_model(n, rigid, seed);
                let asm = m.assemble();
                let (mat, pat) = dense_reference(&m);
                assert_eq!(asm.m, mat[0], "M, seed {seed}");
                assert_eq!(asm.c, mat[1], "C, seed {seed}");
                assert_eq!(asm.k, mat[2], "K, seed {seed}");
                let r = m.reduce().unwrap();
                if !rigid {
                    // The patterns' unit vectors divide by a norm summed in another order
                    // than the reference's (dense, by coordinate): equal to a few ε.
                    for (p, q) in [&r.m_pattern, &r.c_pattern, &r.k_pattern].iter().zip(&pat) {
                        let scale = q.amax().max(1.0);
                        assert!((*p - q).amax() <= 8.0 * f64::EPSILON * scale, "seed {seed}");
                        // The same nonzero pattern exactly.
                        assert!(p
                            .iter()
                            .zip(q.iter())
                            .all(|(a, b)| (*a == 0.0) == (*b == 0.0)));
                    }
                    assert_eq!(r.m, asm.m);
                    // Rows on q with N = I: the dense combinations.
                    let o = &m.outputs()[0];
                    assert_eq!(
                        r.outputs[0].displacement,
                        dense(n, &o.displacement).transpose()
                    );
                    assert_eq!(r.b.column(0), dense(n, &m.inputs()[0].on).column(0));
                }
                let mut lazy = m.reduce_with(false).unwrap();
                assert_eq!(lazy.m_pattern.nrows(), 0);
                m.fill_patterns(&mut lazy);
                assert_eq!(lazy, r, "seed {seed}, rigid {rigid}");
            }
        }
    }

    #[test]
    fn negative_and_nan_values_are_rejected() {
        let mut m = LinearModel::new();
        let a = m.coordinate("a");
        for kind in [
            ElementKind::Inertia(-1.0),
            ElementKind::Spring(f64::NAN),
            ElementKind::Damper(f64::INFINITY),
        ] {
            let err = m.add(Element::new("x", kind, vec![(a, 1.0)])).unwrap_err();
            assert!(matches!(err, Error::InvalidParameter { .. }), "{err}");
        }
        let err = m
            .add(Element::new("x", ElementKind::Spring(1.0), vec![(a, 0.0)]))
            .unwrap_err();
        assert!(matches!(err, Error::InvalidModel { .. }));
    }
}
