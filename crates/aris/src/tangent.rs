//! The exact tangent of an assembled model with respect to one parameter, and the derivatives
//! of its frequency response.
//!
//! # One builder, two scalars
//!
//! The model builders (`Mechanical::build`, `Hydraulic::build`, `Rig::build`,
//! `Rig::build_rigid`) are generic over a [`Scalar`] and write into an [`ElementSink`]:
//! [`LinearModel`] is the `f64` sink (the validated model, bit-identical to a hand-written
//! f64 builder), [`TangentModel`] the [`Dual64`] sink. Seeding one parameter's dual part with
//! 1 and building once gives every element value, combination coefficient, input and output
//! row together with its exact derivative (forward-mode automatic differentiation, no step
//! size). An element list of a new kind (e.g. a two-frequency isolator's stages) becomes
//! differentiable by writing its builder once against `ElementSink<T>` with `T: Scalar`.
//!
//! # Derivatives of H
//!
//! With `Z(s) = s²M + sC + K`, the rigid links `G z = 0` and an output row
//! `c(s) = d + s v + s² a`, the response to input `b` is `H = c·z` where the bordered system
//!
//! ```text
//! [ Z   σGᵀ ] [z]   [b]
//! [ σG   0  ] [μ] = [0]          (σ = max|Z_ij|, a scale only)
//! ```
//!
//! holds. Differentiating it (one LU, re-used for every right-hand side) gives `∂H/∂p`,
//! `∂H/∂s`, `∂²H/∂s²` and `∂²H/∂s∂p` exactly, the constraints' own derivative included
//! (`G' z` on the right), so no derivative of a null-space basis is needed:
//!
//! ```text
//! A x_p  = [b' − Z' z − σG'ᵀμ ; −σG' z]                      H_p  = c'·z + c·z_p
//! A x_s  = [−Z_s z ; 0],  Z_s = 2sM + C                       H_s  = c_s·z + c·z_s
//! A x_ss = [−2Z_s z_s − 2M z ; 0]                             H_ss = 2a·z + 2c_s·z_s + c·z_ss
//! A x_sp = [−Z_s z_p − Z_sp z − Z' z_s − σG'ᵀμ_s ; −σG' z_s]  H_sp = c_sp·z + c_s·z_p + c'·z_s + c·z_sp
//! ```
//!
//! with `Z_sp = 2sM' + C'`, `c_s = v + 2sa`, `c_sp = v' + 2sa'`. On the imaginary axis
//! `∂/∂ω = i ∂/∂s`.

use nalgebra::{DMatrix, DVector};
use num_dual::{Dual64, DualNum};

use crate::error::{Error, Result};
use crate::frf::C64;
use crate::matrices::MatrixTarget;
use crate::system::{Element, ElementKind, Input, LinearModel, Output};

/// The scalar of a generic model builder: `f64` (the model) or a dual number (its tangent).
pub trait Scalar: DualNum<f64> + Copy {}
impl<T: DualNum<f64> + Copy> Scalar for T {}

/// A linear combination of coordinates with coefficients of type `T`.
pub type CombinationOf<T> = Vec<(usize, T)>;

/// What an element contributes, generic over the scalar (see [`ElementKind`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Part<T> {
    /// Inertia: adds `m a aᵀ` to M.
    Inertia(T),
    /// Spring: adds `k a aᵀ` to K.
    Spring(T),
    /// Damper: adds `c a aᵀ` to C.
    Damper(T),
    /// Rigid link: the constraint `a·z = 0`.
    Rigid,
}

/// A spring of stiffness `k`, or a rigid link when `k` is infinite.
pub fn spring<T: Scalar>(k: T) -> Part<T> {
    if k.re().is_infinite() {
        Part::Rigid
    } else {
        Part::Spring(k)
    }
}

/// Where a generic builder writes its coordinates, elements, inputs and outputs.
pub trait ElementSink<T> {
    /// Adds a coordinate (or returns the index of an existing one with that name).
    fn coordinate(&mut self, name: &str) -> usize;
    /// Adds an element.
    fn element(&mut self, name: String, part: Part<T>, on: CombinationOf<T>) -> Result<()>;
    /// Whether the sink keeps the elements' names: a builder may hand a sink that does not
    /// (the study kernel's dense sink) empty names instead of formatting them.
    fn keeps_names(&self) -> bool {
        true
    }
    /// Adds a named force input on a combination.
    fn input(&mut self, name: &str, on: CombinationOf<T>) -> Result<()>;
    /// Adds a named output `y = d·z + v·ż + a·z̈`.
    fn output(
        &mut self,
        name: &str,
        unit: &str,
        displacement: CombinationOf<T>,
        velocity: CombinationOf<T>,
        acceleration: CombinationOf<T>,
    ) -> Result<()>;
}

impl ElementSink<f64> for LinearModel {
    fn coordinate(&mut self, name: &str) -> usize {
        LinearModel::coordinate(self, name)
    }

    fn element(&mut self, name: String, part: Part<f64>, on: CombinationOf<f64>) -> Result<()> {
        let kind = match part {
            Part::Inertia(v) => ElementKind::Inertia(v),
            Part::Spring(v) => ElementKind::Spring(v),
            Part::Damper(v) => ElementKind::Damper(v),
            Part::Rigid => ElementKind::Rigid,
        };
        self.add(Element::new(name, kind, on))
    }

    fn input(&mut self, name: &str, on: CombinationOf<f64>) -> Result<()> {
        self.add_input(Input {
            name: name.into(),
            on,
        })
    }

    fn output(
        &mut self,
        name: &str,
        unit: &str,
        displacement: CombinationOf<f64>,
        velocity: CombinationOf<f64>,
        acceleration: CombinationOf<f64>,
    ) -> Result<()> {
        self.add_output(Output {
            name: name.into(),
            unit: unit.into(),
            displacement,
            velocity,
            acceleration,
        })
    }
}

/// The dual-number sink: the model's values with their derivative along one seed.
#[derive(Debug, Clone, Default)]
pub struct TangentModel {
    coordinates: Vec<String>,
    elements: Vec<(String, Part<Dual64>, CombinationOf<Dual64>)>,
    inputs: Vec<(String, CombinationOf<Dual64>)>,
    outputs: Vec<(String, [CombinationOf<Dual64>; 3])>,
}

impl ElementSink<Dual64> for TangentModel {
    fn coordinate(&mut self, name: &str) -> usize {
        if let Some(i) = self.coordinates.iter().position(|c| c == name) {
            return i;
        }
        self.coordinates.push(name.into());
        self.coordinates.len() - 1
    }

    fn element(
        &mut self,
        name: String,
        part: Part<Dual64>,
        on: CombinationOf<Dual64>,
    ) -> Result<()> {
        self.elements.push((name, part, on));
        Ok(())
    }

    fn input(&mut self, name: &str, on: CombinationOf<Dual64>) -> Result<()> {
        self.inputs.push((name.into(), on));
        Ok(())
    }

    fn output(
        &mut self,
        name: &str,
        _unit: &str,
        displacement: CombinationOf<Dual64>,
        velocity: CombinationOf<Dual64>,
        acceleration: CombinationOf<Dual64>,
    ) -> Result<()> {
        self.outputs
            .push((name.into(), [displacement, velocity, acceleration]));
        Ok(())
    }
}

impl TangentModel {
    /// An empty tangent model.
    pub fn new() -> Self {
        Self::default()
    }

    /// The tangent of an f64 model whose values do not depend on the parameter, except the
    /// elements `seeded` (indices into [`LinearModel::elements`]), whose value's derivative is
    /// 1 (a generic file's `element.NAME.value`).
    pub fn constant(model: &LinearModel, seeded: &[usize]) -> Self {
        let lift = |c: &[(usize, f64)]| -> CombinationOf<Dual64> {
            c.iter().map(|&(i, a)| (i, Dual64::from(a))).collect()
        };
        let mut t = TangentModel {
            coordinates: model.coordinates().to_vec(),
            ..Self::default()
        };
        for (j, e) in model.elements().iter().enumerate() {
            let d = |v: f64| Dual64::new(v, if seeded.contains(&j) { 1.0 } else { 0.0 });
            let part = match e.kind {
                ElementKind::Inertia(v) => Part::Inertia(d(v)),
                ElementKind::Spring(v) => Part::Spring(d(v)),
                ElementKind::Damper(v) => Part::Damper(d(v)),
                ElementKind::Rigid => Part::Rigid,
                ElementKind::Matrix(target) => {
                    // A matrix block is never a parameter: its values are constants. It enters
                    // as rank-one pieces that sum to it exactly (up to rounding):
                    // A = Σ_a A_aa e_a e_aᵀ + Σ_{a<b} (A_ab/4)[(e_a+e_b)(e_a+e_b)ᵀ − (e_a−e_b)(e_a−e_b)ᵀ].
                    let block = e.block.as_ref().expect("a matrix element has its block");
                    let v = block.values();
                    let piece = |x: f64| match target {
                        MatrixTarget::Mass => Part::Inertia(Dual64::from(x)),
                        MatrixTarget::Damping => Part::Damper(Dual64::from(x)),
                        MatrixTarget::Stiffness => Part::Spring(Dual64::from(x)),
                    };
                    let one = Dual64::from(1.0);
                    for (a, &(ia, _)) in e.on.iter().enumerate() {
                        if v[(a, a)] != 0.0 {
                            t.elements
                                .push((e.name.clone(), piece(v[(a, a)]), vec![(ia, one)]));
                        }
                        for (b, &(ib, _)) in e.on.iter().enumerate().skip(a + 1) {
                            let x = v[(a, b)];
                            if x != 0.0 {
                                t.elements.push((
                                    e.name.clone(),
                                    piece(x / 4.0),
                                    vec![(ia, one), (ib, one)],
                                ));
                                t.elements.push((
                                    e.name.clone(),
                                    piece(-x / 4.0),
                                    vec![(ia, one), (ib, -one)],
                                ));
                            }
                        }
                    }
                    continue;
                }
            };
            t.elements.push((e.name.clone(), part, lift(&e.on)));
        }
        for i in model.inputs() {
            t.inputs.push((i.name.clone(), lift(&i.on)));
        }
        for o in model.outputs() {
            let mut rows = [
                lift(&o.displacement),
                lift(&o.velocity),
                lift(&o.acceleration),
            ];
            // A generic file's force output observes k (a·z) or c (a·ż) of one element
            // (config.rs: the rows are `value · a`, unit N/N): its rows move with the value.
            for &j in seeded {
                let e = &model.elements()[j];
                let (row, v) = match e.kind {
                    ElementKind::Spring(v) => (0, v),
                    ElementKind::Damper(v) => (1, v),
                    _ => continue,
                };
                let scaled: Vec<(usize, f64)> = e.on.iter().map(|&(i, a)| (i, v * a)).collect();
                let same = [&o.displacement, &o.velocity][row] == &scaled
                    && [&o.velocity, &o.displacement][row].is_empty()
                    && o.acceleration.is_empty()
                    && o.unit == "N/N";
                if same {
                    rows[row] =
                        e.on.iter()
                            .map(|&(i, a)| (i, Dual64::new(v * a, a)))
                            .collect();
                }
            }
            t.outputs.push((o.name.clone(), rows));
        }
        t
    }

    /// Index of an input by name.
    pub fn input_index(&self, name: &str) -> Result<usize> {
        self.inputs
            .iter()
            .position(|i| i.0 == name)
            .ok_or_else(|| unknown("input", name))
    }

    /// Index of an output by name.
    pub fn output_index(&self, name: &str) -> Result<usize> {
        self.outputs
            .iter()
            .position(|o| o.0 == name)
            .ok_or_else(|| unknown("output", name))
    }

    /// Assembles M, C, K, G, the inputs and the outputs with their derivatives; `undamped`
    /// leaves the dampers out (as [`LinearModel::without_damping`]).
    pub fn assemble(&self, undamped: bool) -> Tangent {
        let n = self.coordinates.len();
        let z = || DMatrix::<f64>::zeros(n, n);
        let (mut m, mut dm, mut c, mut dc, mut k, mut dk) = (z(), z(), z(), z(), z(), z());
        let mut g_rows: Vec<(DVector<f64>, DVector<f64>)> = Vec::new();
        for (_, part, on) in &self.elements {
            let (a, da) = dense(on, n);
            let (target, dtarget, v) = match *part {
                Part::Inertia(v) => (&mut m, &mut dm, v),
                Part::Spring(v) => (&mut k, &mut dk, v),
                Part::Damper(v) if !undamped => (&mut c, &mut dc, v),
                Part::Damper(_) => continue,
                Part::Rigid => {
                    g_rows.push((a, da));
                    continue;
                }
            };
            // d(v a aᵀ) = v' a aᵀ + v (a' aᵀ + a a'ᵀ)
            let aat = &a * a.transpose();
            *target += &aat * v.re;
            *dtarget += aat * v.eps + (&da * a.transpose() + &a * da.transpose()) * v.re;
        }
        let mut g = DMatrix::zeros(g_rows.len(), n);
        let mut dg = DMatrix::zeros(g_rows.len(), n);
        for (r, (a, da)) in g_rows.iter().enumerate() {
            g.set_row(r, &a.transpose());
            dg.set_row(r, &da.transpose());
        }
        Tangent {
            m,
            dm,
            c,
            dc,
            k,
            dk,
            g,
            dg,
            inputs: self.inputs.iter().map(|(_, on)| dense(on, n)).collect(),
            outputs: self
                .outputs
                .iter()
                .map(|(_, rows)| [dense(&rows[0], n), dense(&rows[1], n), dense(&rows[2], n)])
                .collect(),
        }
    }
}

fn unknown(what: &str, name: &str) -> Error {
    Error::UnknownName {
        what: what.into(),
        name: name.into(),
        available: String::new(),
    }
}

/// A combination as a dense vector and its derivative (repeated coordinates summed).
fn dense(on: &CombinationOf<Dual64>, n: usize) -> (DVector<f64>, DVector<f64>) {
    let mut a = DVector::zeros(n);
    let mut da = DVector::zeros(n);
    for &(i, v) in on {
        a[i] += v.re;
        da[i] += v.eps;
    }
    (a, da)
}

/// The assembled matrices of a model and their exact derivatives along one parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Tangent {
    /// Mass matrix M.
    pub m: DMatrix<f64>,
    /// dM/dp.
    pub dm: DMatrix<f64>,
    /// Damping matrix C.
    pub c: DMatrix<f64>,
    /// dC/dp.
    pub dc: DMatrix<f64>,
    /// Stiffness matrix K.
    pub k: DMatrix<f64>,
    /// dK/dp.
    pub dk: DMatrix<f64>,
    /// Constraint rows G (G z = 0).
    pub g: DMatrix<f64>,
    /// dG/dp.
    pub dg: DMatrix<f64>,
    /// Each input's force vector b and db/dp.
    pub inputs: Vec<(DVector<f64>, DVector<f64>)>,
    /// Each output's rows (displacement, velocity, acceleration) and their derivatives.
    pub outputs: Vec<[(DVector<f64>, DVector<f64>); 3]>,
}

/// H and its exact derivatives at one complex frequency s (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Derivatives {
    /// H(s).
    pub h: C64,
    /// ∂H/∂p.
    pub h_p: C64,
    /// ∂H/∂s.
    pub h_s: C64,
    /// ∂²H/∂s².
    pub h_ss: C64,
    /// ∂²H/∂s∂p.
    pub h_sp: C64,
}

fn cm(a: &DMatrix<f64>) -> DMatrix<C64> {
    a.map(|x| C64::new(x, 0.0))
}

fn cv(a: &DVector<f64>) -> DVector<C64> {
    a.map(|x| C64::new(x, 0.0))
}

fn dot(a: &DVector<C64>, b: &DVector<C64>) -> C64 {
    a.iter().zip(b.iter()).map(|(x, y)| x * y).sum()
}

impl Tangent {
    /// H of `output` from `input` and its derivatives at `s` (rad/s, complex), by the
    /// bordered system of the module docs. A singular system is
    /// [`Error::SingularSystem`]; a non-finite result is [`Error::Untrusted`].
    pub fn at(&self, s: C64, output: usize, input: usize) -> Result<Derivatives> {
        let n = self.m.nrows();
        let r = self.g.nrows();
        let (m, c, k) = (cm(&self.m), cm(&self.c), cm(&self.k));
        let (dm, dc, dk) = (cm(&self.dm), cm(&self.dc), cm(&self.dk));
        let zmat = &m * (s * s) + &c * s + &k;
        let dz = &dm * (s * s) + &dc * s + &dk;
        let z_s = &m * (s * 2.0) + &c;
        let z_sp = &dm * (s * 2.0) + &dc;
        let sigma = zmat.iter().map(|x| x.norm()).fold(0.0, f64::max).max(1.0);
        let g = cm(&self.g) * C64::new(sigma, 0.0);
        let dg = cm(&self.dg) * C64::new(sigma, 0.0);
        let mut a = DMatrix::<C64>::zeros(n + r, n + r);
        a.view_mut((0, 0), (n, n)).copy_from(&zmat);
        a.view_mut((0, n), (n, r)).copy_from(&g.transpose());
        a.view_mut((n, 0), (r, n)).copy_from(&g);
        let lu = a.lu();
        let singular = || Error::SingularSystem {
            frequency_hz: s.norm() / std::f64::consts::TAU,
        };
        let solve =
            |top: DVector<C64>, bottom: DVector<C64>| -> Result<(DVector<C64>, DVector<C64>)> {
                let mut rhs = DVector::<C64>::zeros(n + r);
                rhs.rows_mut(0, n).copy_from(&top);
                rhs.rows_mut(n, r).copy_from(&bottom);
                let x = lu.solve(&rhs).ok_or_else(singular)?;
                Ok((x.rows(0, n).into_owned(), x.rows(n, r).into_owned()))
            };
        let (b, db) = (&self.inputs[input].0, &self.inputs[input].1);
        let zero_r = DVector::<C64>::zeros(r);
        let (zv, mu) = solve(cv(b), zero_r.clone())?;
        let (z_p, _) = solve(cv(db) - &dz * &zv - dg.transpose() * &mu, -(&dg * &zv))?;
        let (zv_s, mu_s) = solve(-(&z_s * &zv), zero_r.clone())?;
        let (zv_ss, _) = solve(
            -(&z_s * &zv_s) * C64::new(2.0, 0.0) - (&m * &zv) * C64::new(2.0, 0.0),
            zero_r,
        )?;
        let (zv_sp, _) = solve(
            -(&z_s * &z_p) - &z_sp * &zv - &dz * &zv_s - dg.transpose() * &mu_s,
            -(&dg * &zv_s),
        )?;
        let [(d, dd), (v, dv), (acc, da)] = &self.outputs[output];
        let (d, dd, v, dv, acc, da) = (cv(d), cv(dd), cv(v), cv(dv), cv(acc), cv(da));
        let row = &d + &v * s + &acc * (s * s);
        let row_p = &dd + &dv * s + &da * (s * s);
        let row_s = &v + &acc * (s * 2.0);
        let row_sp = &dv + &da * (s * 2.0);
        let two = C64::new(2.0, 0.0);
        let out = Derivatives {
            h: dot(&row, &zv),
            h_p: dot(&row_p, &zv) + dot(&row, &z_p),
            h_s: dot(&row_s, &zv) + dot(&row, &zv_s),
            h_ss: dot(&acc, &zv) * two + dot(&row_s, &zv_s) * two + dot(&row, &zv_ss),
            h_sp: dot(&row_sp, &zv) + dot(&row_s, &z_p) + dot(&row_p, &zv_s) + dot(&row, &zv_sp),
        };
        let finite = |x: C64| x.re.is_finite() && x.im.is_finite();
        if ![out.h, out.h_p, out.h_s, out.h_ss, out.h_sp]
            .into_iter()
            .all(finite)
        {
            return Err(Error::Untrusted {
                what: "the frequency response's derivatives".into(),
                condition: format!("not finite at s = {s}"),
            });
        }
        Ok(out)
    }
}
