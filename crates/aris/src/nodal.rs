//! The multi-axis nodal isolation system (paper section 2, Fig. 1): a gearbox on several
//! uniaxial isolators around it, a rigid or elastic fuselage, hub loads.
//!
//! Everything is assembled from the same [`Element`]s as the rest of aris:
//!
//! * A rigid body has coordinates `(u_x, u_y, u_z, θ_x, θ_y, θ_z)` at its c.g. A point `p`
//!   moves as `u + θ × (p − c)`, so its motion along a unit axis `n` is the linear combination
//!   `n·u + ((p − c) × n)·θ`. Its mass is three inertias on `u_x, u_y, u_z`; its inertia tensor
//!   `I = Σ λ_k v_k v_kᵀ` (eigen-decomposed) is three inertias on the combinations `v_k·θ`.
//! * An elastic fuselage adds one coordinate `q_j` per mode with modal mass `m_j`, stiffness
//!   `m_j ω_j²` and damping `2 ζ_j ω_j m_j`; its shape `φ_j(p)` at each point adds `φ_j(p)·n q_j`
//!   to the point's motion along `n` (the form of an FE model's modal export; the shapes are
//!   taken as orthogonal to the rigid-body modes, as a free-free export gives them).
//! * Each isolator gets its own end coordinates `z_R` and `z_F`, tied exactly (rigid links,
//!   eliminated by null-space reduction) to `n·u_gearbox(a)` and `n·u_fuselage(b)`: an ideal
//!   quasi-hinge couples the isolator to the bodies only along its axis. Then the isolator of
//!   [`crate::isolator`] (or a plain strut) sits between `z_R` and `z_F`. Finite hinge lateral
//!   and bending stiffness add springs on the relative motion across the axis.
//! * Hub loads are inputs: a force `F` at the hub `h` is the generalised force `F` on `u` and
//!   `(h − c) × F` on `θ`; a moment acts on `θ` directly.
//! * Outputs: the fuselage c.g. force `M_F ü` and moment `I_F θ̈` (the resultant load the
//!   isolators put into the fuselage's rigid-body motion), and accelerations at named points.
//!
//! Why the isolation is independent of the fuselage (section 2): an isolator's force on the
//! fuselage is `G_RF(ω) z_R + G_FF(ω) z_F`; at its tuning `G_RF = 0`, so if every isolator is
//! tuned to the same ω_a the fuselage feels only forces of its own motion, and its response to
//! any hub load vanishes, whatever its modes (tested over random fuselage modal models).

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::isolator::Isolator;
use crate::system::{Combination, Element, ElementKind, Input, LinearModel, Output, Quantity};

/// A rigid body's mass properties.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBody {
    /// Mass, kg.
    pub mass: f64,
    /// Inertia tensor about the c.g., kg·m² (symmetric positive definite).
    pub inertia: Matrix3<f64>,
    /// C.g. position, m.
    pub cg: Vector3<f64>,
}

/// A mode shape at one point: the point's name, its translation (m per unit modal
/// coordinate) and optionally its rotation (rad per unit modal coordinate).
pub type ShapeAt = (String, Vector3<f64>, Option<Vector3<f64>>);

/// One elastic mode of the fuselage.
#[derive(Debug, Clone, PartialEq)]
pub struct ElasticMode {
    /// Natural frequency, Hz.
    pub frequency_hz: f64,
    /// Modal damping ratio.
    pub damping_ratio: f64,
    /// Modal mass, kg (1 for mass-normalised shapes).
    pub modal_mass: f64,
    /// Shape at each point by name: translation (m per unit q) and, optionally, rotation
    /// (rad per unit q).
    pub shapes: Vec<ShapeAt>,
}

/// A named point on the fuselage.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Name (used for outputs and to find mode shapes).
    pub name: String,
    /// Position, m.
    pub position: Vector3<f64>,
}

/// The fuselage: rigid or elastic, or fixed (ground).
#[derive(Debug, Clone, PartialEq)]
pub struct Fuselage {
    /// Rigid-body mass properties (ignored if fixed).
    pub body: RigidBody,
    /// Clamped to ground (for rigs and checks).
    pub fixed: bool,
    /// Named points (pilot seat, cabin floor, ...).
    pub points: Vec<Point>,
    /// Elastic modes.
    pub modes: Vec<ElasticMode>,
}

/// What sits between an isolator's two ends.
#[derive(Debug, Clone, PartialEq)]
pub enum Link {
    /// One of the paper's antiresonance isolators.
    Isolator(Isolator),
    /// A plain axial spring and damper.
    Strut {
        /// Axial stiffness, N/m.
        k: f64,
        /// Axial damping, N·s/m.
        c: f64,
    },
}

/// An isolator placed between gearbox and fuselage.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedIsolator {
    /// Name, e.g. `front_left`.
    pub name: String,
    /// The isolator or strut.
    pub link: Link,
    /// Gearbox-side attachment point, m.
    pub gearbox_point: Vector3<f64>,
    /// Fuselage-side attachment point, m.
    pub fuselage_point: Vector3<f64>,
    /// The name under which the fuselage point's mode shapes are given.
    pub fuselage_point_name: String,
    /// Unit axis (gearbox side positive along it).
    pub axis: Vector3<f64>,
    /// Quasi-hinge lateral stiffness across the axis (each of two directions), N/m.
    pub hinge_lateral: f64,
    /// Quasi-hinge bending stiffness about the two cross axes, N·m/rad.
    pub hinge_bending: f64,
}

/// The gearbox (rotor-transmission unit).
#[derive(Debug, Clone, PartialEq)]
pub struct Gearbox {
    /// Mass properties.
    pub body: RigidBody,
    /// Rotor hub position, m.
    pub hub: Vector3<f64>,
}

/// A nodal isolation system.
#[derive(Debug, Clone, PartialEq)]
pub struct NodalSystem {
    /// The gearbox.
    pub gearbox: Gearbox,
    /// The fuselage.
    pub fuselage: Fuselage,
    /// The isolators.
    pub isolators: Vec<PlacedIsolator>,
}

/// Names of the six hub-load inputs, in order.
pub const HUB_INPUTS: [&str; 6] = ["hub_fx", "hub_fy", "hub_fz", "hub_mx", "hub_my", "hub_mz"];
/// Names of the six fuselage c.g. load outputs, in order.
pub const FUSELAGE_OUTPUTS: [&str; 6] = [
    "fuselage_fx",
    "fuselage_fy",
    "fuselage_fz",
    "fuselage_mx",
    "fuselage_my",
    "fuselage_mz",
];

const AXES: [Vector3<f64>; 3] = [
    Vector3::new(1.0, 0.0, 0.0),
    Vector3::new(0.0, 1.0, 0.0),
    Vector3::new(0.0, 0.0, 1.0),
];

/// Coordinates of a body in a model.
#[derive(Debug, Clone, Copy)]
struct BodyCoords {
    u: [usize; 3],
    r: [usize; 3],
    cg: Vector3<f64>,
}

impl BodyCoords {
    fn add(m: &mut LinearModel, prefix: &str, cg: Vector3<f64>) -> Self {
        let u = ["ux", "uy", "uz"].map(|s| m.coordinate(&format!("{prefix}.{s}")));
        let r = ["rx", "ry", "rz"].map(|s| m.coordinate(&format!("{prefix}.{s}")));
        Self { u, r, cg }
    }

    /// Motion of point `p` along unit `n`: n·u + ((p − c) × n)·θ.
    fn along(&self, p: &Vector3<f64>, n: &Vector3<f64>) -> Combination {
        let arm = (p - self.cg).cross(n);
        let mut c = Vec::new();
        for k in 0..3 {
            c.push((self.u[k], n[k]));
            c.push((self.r[k], arm[k]));
        }
        c
    }

    /// Rotation about unit `n`: n·θ.
    fn rotation(&self, n: &Vector3<f64>) -> Combination {
        (0..3).map(|k| (self.r[k], n[k])).collect()
    }
}

fn add_body(m: &mut LinearModel, name: &str, body: &RigidBody, c: &BodyCoords) -> Result<()> {
    for k in 0..3 {
        m.add(Element::new(
            format!("{name}.mass"),
            ElementKind::Inertia(body.mass),
            vec![(c.u[k], 1.0)],
        ))?;
    }
    let eig = body.inertia.symmetric_eigen();
    for k in 0..3 {
        let v = eig.eigenvectors.column(k);
        m.add(Element::new(
            format!("{name}.inertia"),
            ElementKind::Inertia(eig.eigenvalues[k].max(0.0)),
            (0..3).map(|i| (c.r[i], v[i])).collect(),
        ))?;
    }
    Ok(())
}

/// Two unit vectors perpendicular to `n` and to each other.
fn cross_axes(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let trial = if n.x.abs() < 0.9 { AXES[0] } else { AXES[1] };
    let t1 = n.cross(&trial).normalize();
    let t2 = n.cross(&t1).normalize();
    (t1, t2)
}

fn negate(c: &Combination) -> Combination {
    c.iter().map(|&(i, a)| (i, -a)).collect()
}

fn join(a: &Combination, b: &Combination) -> Combination {
    let mut c = a.clone();
    c.extend(b.iter().cloned());
    c
}

impl NodalSystem {
    fn fuselage_mode_shape(&self, point: &str, j: usize) -> Option<&ShapeAt> {
        self.fuselage.modes[j]
            .shapes
            .iter()
            .find(|(n, _, _)| n == point)
    }

    /// Checks the geometry and the modal data; every message names the part at fault.
    pub fn validate(&self) -> Result<()> {
        let geom = |m: String| Error::InvalidModel {
            message: m,
            span: None,
        };
        for (what, b) in [
            ("gearbox", &self.gearbox.body),
            ("fuselage", &self.fuselage.body),
        ] {
            if what == "fuselage" && self.fuselage.fixed {
                continue;
            }
            let eig = b.inertia.symmetric_eigen();
            let max = eig.eigenvalues.max();
            if (b.inertia - b.inertia.transpose()).norm() > 1e-12 * b.inertia.norm() {
                return Err(geom(format!("the {what} inertia tensor is not symmetric")));
            }
            if eig.eigenvalues.min() <= 1e-12 * max.max(0.0) || !max.is_finite() {
                return Err(geom(format!(
                    "the {what} inertia tensor is singular or not positive definite (principal moments {:.4e}, {:.4e}, {:.4e} kg m²)",
                    eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2]
                )));
            }
        }
        if self.isolators.is_empty() {
            return Err(geom(
                "the system has no isolator between gearbox and fuselage".into(),
            ));
        }
        for iso in &self.isolators {
            if (iso.gearbox_point - iso.fuselage_point).norm() <= 1e-9 {
                return Err(geom(format!(
                    "isolator `{}` has zero length: its gearbox and fuselage points coincide",
                    iso.name
                )));
            }
            if (iso.axis.norm() - 1.0).abs() > 1e-9 {
                return Err(geom(format!(
                    "isolator `{}`: the axis must be a unit vector",
                    iso.name
                )));
            }
            for j in 0..self.fuselage.modes.len() {
                match self.fuselage_mode_shape(&iso.fuselage_point_name, j) {
                    None => {
                        return Err(geom(format!(
                            "fuselage mode {} has no shape at `{}` (the fuselage point of isolator `{}`)",
                            j + 1,
                            iso.fuselage_point_name,
                            iso.name
                        )))
                    }
                    Some((_, _, None)) if iso.hinge_bending > 0.0 => {
                        return Err(geom(format!(
                            "fuselage mode {} gives no rotations at `{}`, which the bending stiffness of isolator `{}`'s hinge needs",
                            j + 1,
                            iso.fuselage_point_name,
                            iso.name
                        )))
                    }
                    _ => {}
                }
            }
        }
        for p in &self.fuselage.points {
            for j in 0..self.fuselage.modes.len() {
                if self.fuselage_mode_shape(&p.name, j).is_none() {
                    return Err(geom(format!(
                        "fuselage mode {} has no shape at point `{}`",
                        j + 1,
                        p.name
                    )));
                }
            }
        }
        Ok(())
    }

    /// Motion of a fuselage point along `n`, rigid plus modal (empty if the fuselage is fixed).
    fn fuselage_along(
        &self,
        f: &Option<BodyCoords>,
        q: &[usize],
        name: &str,
        p: &Vector3<f64>,
        n: &Vector3<f64>,
    ) -> Combination {
        let Some(f) = f else { return vec![] };
        let mut c = f.along(p, n);
        for (j, &qj) in q.iter().enumerate() {
            if let Some((_, t, _)) = self.fuselage_mode_shape(name, j) {
                c.push((qj, t.dot(n)));
            }
        }
        c
    }

    fn fuselage_rotation(
        &self,
        f: &Option<BodyCoords>,
        q: &[usize],
        name: &str,
        n: &Vector3<f64>,
    ) -> Combination {
        let Some(f) = f else { return vec![] };
        let mut c = f.rotation(n);
        for (j, &qj) in q.iter().enumerate() {
            if let Some((_, _, Some(r))) = self.fuselage_mode_shape(name, j) {
                c.push((qj, r.dot(n)));
            }
        }
        c
    }

    fn bodies(&self, m: &mut LinearModel) -> Result<(BodyCoords, Option<BodyCoords>, Vec<usize>)> {
        let g = BodyCoords::add(m, "gearbox", self.gearbox.body.cg);
        add_body(m, "gearbox", &self.gearbox.body, &g)?;
        let f = if self.fuselage.fixed {
            None
        } else {
            let f = BodyCoords::add(m, "fuselage", self.fuselage.body.cg);
            add_body(m, "fuselage", &self.fuselage.body, &f)?;
            Some(f)
        };
        let mut q = Vec::new();
        if f.is_some() {
            for (j, mode) in self.fuselage.modes.iter().enumerate() {
                let qj = m.coordinate(&format!("fuselage.q{}", j + 1));
                let w = 2.0 * std::f64::consts::PI * mode.frequency_hz;
                let name = format!("fuselage.mode{}", j + 1);
                m.add(Element::new(
                    format!("{name}.modal_mass"),
                    ElementKind::Inertia(mode.modal_mass),
                    vec![(qj, 1.0)],
                ))?;
                m.add(Element::new(
                    format!("{name}.stiffness"),
                    ElementKind::Spring(mode.modal_mass * w * w),
                    vec![(qj, 1.0)],
                ))?;
                m.add(Element::new(
                    format!("{name}.damping"),
                    ElementKind::Damper(2.0 * mode.damping_ratio * w * mode.modal_mass),
                    vec![(qj, 1.0)],
                ))?;
                q.push(qj);
            }
        }
        Ok((g, f, q))
    }

    fn hub_inputs_and_outputs(
        &self,
        m: &mut LinearModel,
        g: &BodyCoords,
        f: &Option<BodyCoords>,
        q: &[usize],
    ) -> Result<()> {
        let arm = self.gearbox.hub - g.cg;
        for k in 0..3 {
            // Force e_k at the hub: e_k on u, arm × e_k on θ.
            let mom = arm.cross(&AXES[k]);
            let mut on: Combination = vec![(g.u[k], 1.0)];
            on.extend((0..3).filter(|&i| mom[i] != 0.0).map(|i| (g.r[i], mom[i])));
            m.add_input(Input {
                name: HUB_INPUTS[k].into(),
                on,
            })?;
        }
        for k in 0..3 {
            m.add_input(Input {
                name: HUB_INPUTS[3 + k].into(),
                on: vec![(g.r[k], 1.0)],
            })?;
        }
        if let Some(f) = f {
            let b = &self.fuselage.body;
            for k in 0..3 {
                m.add_output(Output::of(
                    FUSELAGE_OUTPUTS[k],
                    "N/load",
                    Quantity::Acceleration,
                    vec![(f.u[k], b.mass)],
                ))?;
            }
            for k in 0..3 {
                let on: Combination = (0..3)
                    .map(|i| (f.r[i], b.inertia[(k, i)]))
                    .filter(|&(_, a)| a != 0.0)
                    .collect();
                m.add_output(Output::of(
                    FUSELAGE_OUTPUTS[3 + k],
                    "N m/load",
                    Quantity::Acceleration,
                    on,
                ))?;
            }
            for p in &self.fuselage.points {
                for (k, ax) in ["ax", "ay", "az"].iter().enumerate() {
                    let on = self.fuselage_along(&Some(*f), q, &p.name, &p.position, &AXES[k]);
                    m.add_output(Output::of(
                        format!("{}.{ax}", p.name),
                        "m/s²/load",
                        Quantity::Acceleration,
                        on,
                    ))?;
                }
            }
        }
        Ok(())
    }

    /// The assembled linear model: coordinates, elements, the six hub-load inputs, the six
    /// fuselage c.g. load outputs and the point accelerations.
    pub fn model(&self) -> Result<LinearModel> {
        self.validate()?;
        let mut m = LinearModel::new();
        let (g, f, q) = self.bodies(&mut m)?;
        for iso in &self.isolators {
            let p = format!("{}.", iso.name);
            let zr = m.coordinate(&format!("{p}z_r"));
            let zf = m.coordinate(&format!("{p}z_f"));
            let n = iso.axis;
            // Ideal quasi-hinges: z_R = n·u_g(a), z_F = n·u_f(b), exactly.
            m.add(Element::new(
                format!("{p}hinge_r"),
                ElementKind::Rigid,
                join(&vec![(zr, 1.0)], &negate(&g.along(&iso.gearbox_point, &n))),
            ))?;
            m.add(Element::new(
                format!("{p}hinge_f"),
                ElementKind::Rigid,
                join(
                    &vec![(zf, 1.0)],
                    &negate(&self.fuselage_along(
                        &f,
                        &q,
                        &iso.fuselage_point_name,
                        &iso.fuselage_point,
                        &n,
                    )),
                ),
            ))?;
            match &iso.link {
                Link::Isolator(Isolator::Mechanical(mech)) => {
                    mech.add_to(&mut m, &p, zr, zf)?;
                }
                Link::Isolator(Isolator::Hydraulic(h)) => {
                    h.add_to(&mut m, &p, zr, zf)?;
                }
                Link::Strut { k, c } => {
                    m.add(Element::new(
                        format!("{p}k"),
                        ElementKind::Spring(*k),
                        vec![(zr, 1.0), (zf, -1.0)],
                    ))?;
                    m.add(Element::new(
                        format!("{p}c"),
                        ElementKind::Damper(*c),
                        vec![(zr, 1.0), (zf, -1.0)],
                    ))?;
                }
            }
            let (t1, t2) = cross_axes(&n);
            for t in [t1, t2] {
                if iso.hinge_lateral > 0.0 {
                    let rel = join(
                        &g.along(&iso.gearbox_point, &t),
                        &negate(&self.fuselage_along(
                            &f,
                            &q,
                            &iso.fuselage_point_name,
                            &iso.fuselage_point,
                            &t,
                        )),
                    );
                    m.add(Element::new(
                        format!("{p}hinge_lateral"),
                        ElementKind::Spring(iso.hinge_lateral),
                        rel,
                    ))?;
                }
                if iso.hinge_bending > 0.0 {
                    let rel = join(
                        &g.rotation(&t),
                        &negate(&self.fuselage_rotation(&f, &q, &iso.fuselage_point_name, &t)),
                    );
                    m.add(Element::new(
                        format!("{p}hinge_bending"),
                        ElementKind::Spring(iso.hinge_bending),
                        rel,
                    ))?;
                }
            }
        }
        self.hub_inputs_and_outputs(&mut m, &g, &f, &q)?;
        Ok(m)
    }

    /// The reference for isolation: gearbox and fuselage joined rigidly at the gearbox c.g.
    /// (all six relative motions constrained), no isolators; same inputs and outputs.
    pub fn rigid_model(&self) -> Result<LinearModel> {
        self.validate()?;
        let mut m = LinearModel::new();
        let (g, f, q) = self.bodies(&mut m)?;
        let c = self.gearbox.body.cg;
        for k in 0..3 {
            let gu = g.along(&c, &AXES[k]);
            let fu = self.fuselage_along(&f, &q, "", &c, &AXES[k]);
            m.add(Element::new(
                "rigid mount",
                ElementKind::Rigid,
                join(&gu, &negate(&fu)),
            ))?;
            let gr = g.rotation(&AXES[k]);
            let fr = self.fuselage_rotation(&f, &q, "", &AXES[k]);
            m.add(Element::new(
                "rigid mount",
                ElementKind::Rigid,
                join(&gr, &negate(&fr)),
            ))?;
        }
        self.hub_inputs_and_outputs(&mut m, &g, &f, &q)?;
        Ok(m)
    }
}
