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
fn merged(on: &Combination) -> Combination {
    let mut out: Combination = Vec::with_capacity(on.len());
    for &(i, a) in on {
        match out.iter_mut().find(|t| t.0 == i) {
            Some(t) => t.1 += a,
            None => out.push((i, 0.0 + a)),
        }
    }
    out
}

/// `A += v·(a aᵀ)` on the entries the combination touches (`(aᵢ aⱼ)·v` per entry, as the
/// dense outer product scaled by v computes it).
fn add_rank_one(m: &mut DMatrix<f64>, a: &Combination, v: f64) {
    for &(j, aj) in a {
        for &(i, ai) in a {
            m[(i, j)] += (ai * aj) * v;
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
        for e in &self.elements {
            let a = merged(&e.on);
            match &e.kind {
                ElementKind::Inertia(v) => add_rank_one(&mut m, &a, *v),
                ElementKind::Spring(v) => add_rank_one(&mut k, &a, *v),
                ElementKind::Damper(v) => add_rank_one(&mut c, &a, *v),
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
            let mut a = merged(&e.on);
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
        // Without rigid links N = I and the congruences are the matrices themselves (the
        // sparse assembly is exactly symmetric); otherwise NᵀAN by N's sparsity (identity
        // columns for the untouched coordinates, dense ones only within a constraint group).
        let identity = asm.g.nrows() == 0;
        let sparse = (!identity).then(|| SparseCols::of(&basis));
        let congruence = |a: DMatrix<f64>| match &sparse {
            None => a,
            Some(sp) => symmetrize(sp.congruence(&a)),
        };
        let [mp, cp, kp] = self.patterns().map(congruence);
        let (m, c, k) = (congruence(asm.m), congruence(asm.c), congruence(asm.k));
        // Rows on q: aᵀ N = Σ aᵢ N[i, :] over the combination's entries.
        let row = |on: &Combination| {
            let mut r = nalgebra::RowDVector::<f64>::zeros(basis.ncols());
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
