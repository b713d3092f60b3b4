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
//!   [`crate::isolator`] (or a plain strut) sits between `z_R` and `z_F`. The axis is the line
//!   of the two hinges, `n = ±(a − b)/|a − b|` (validation requires the given axis to be that
//!   line): a strut on two spherical hinges can only push along it, and only then is the
//!   isolator unstretched by a rigid rotation of the whole assembly, `n·(θ × (a − b)) = 0`.
//!   Finite hinge stiffness adds the two strain-free elements derived in
//!   [the next section](#stiff-quasi-hinges).
//! * Hub loads are inputs: a force `F` at the hub `h` is the generalised force `F` on `u` and
//!   `(h − c) × F` on `θ`; a moment acts on `θ` directly.
//! * Outputs: the fuselage c.g. force `M_F ü` and moment `I_F θ̈` (the resultant load the
//!   isolators put into the fuselage's rigid-body motion), and accelerations at named points.
//!
//! Why the isolation is independent of the fuselage (section 2): an isolator's force on the
//! fuselage is `G_RF(ω) z_R + G_FF(ω) z_F`; at its tuning `G_RF = 0`, so if every isolator is
//! tuned to the same ω_a the fuselage feels only forces of its own motion, and its response to
//! any hub load vanishes, whatever its modes (tested over random fuselage modal models).
//!
//! # Stiff quasi-hinges
//!
//! The isolator is a strut of length `L = |a − b|` between the gearbox point `a` and the
//! fuselage point `b`, on a quasi-hinge at each end. Across its axis it is rigid, so it
//! swings: for a cross axis `t` (two per isolator, `t₁`, `t₂ ⊥ n`) its lateral end offset is
//! `w = t·(u_g(a) − u_f(b))` and its swing angle `ψ = w/L` (about `n × t`). A real
//! (elastomeric) quasi-hinge resists the strut's rotation *relative to the body it sits on*
//! with a rotational stiffness `k_h`; with the bodies' rotations `θ_g`, `θ_f` about `n × t`,
//!
//! ```text
//! V = ½ k_h (ψ − θ_g)² + ½ k_h (ψ − θ_f)²
//!   = ½ (2 k_h / L²) s² + ½ (k_h / 2) (θ_g − θ_f)²,
//! s = w − (L/2)(θ_g + θ_f) = t·(u_g(p) − u_f(p)),   p = (a + b)/2,
//! ```
//!
//! (the second line is the first rearranged, with `θ̄ = (θ_g + θ_f)/2`: `(ψ − θ_g)² + (ψ −
//! θ_f)² = 2 (ψ − θ̄)² + ½ (θ_g − θ_f)²` and `L (ψ − θ̄) = s`). So a strut on two equal
//! hinges is exactly two elements, each strain-free under any common rigid motion of gearbox
//! and fuselage, because each measures a difference of the two bodies' motions *at one
//! material point or as one rotation*:
//!
//! * **lateral** (`hinge_lateral`, N/m): a spring on `s = t·(u_g(p) − u_f(p))`, both bodies'
//!   motion across the axis evaluated at the strut's midpoint `p` — a bushing at `p`. `s` is
//!   the lateral offset of the strut's ends less what the bodies' mean rotation makes of it, so
//!   the stiffness is the strut's lateral stiffness: the force across the axis per metre of
//!   relative lateral displacement of `a` and `b` with neither body rotating (it then acts at
//!   both ends, with end moments F·L/2 that a force through `p` gives). Two hinges of
//!   rotational stiffness `k_h` give `2 k_h / L²`.
//! * **bending** (`hinge_bending`, N·m/rad): a spring on the relative rotation `t·(θ_g − θ_f)`
//!   (fuselage rotation at `b` including its modes' rotations). Two hinges of `k_h` in series
//!   give `k_h / 2`. (Summed over both cross axes, the rotation about `t` or about `n × t` is
//!   the same energy, so the element uses `t`.) A common rotation cancels and translations do
//!   not enter: strain-free too.
//!
//! The same split holds for any symmetric strut, e.g. an elastic beam clamped in both bodies:
//! the two-node Euler–Bernoulli beam stiffness is exactly `12EI/L³` on `s` plus `EI/L` on
//! `θ_g − θ_f`. Measuring the lateral motion instead at two different points, `t·(u_g(a) −
//! u_f(b))`, is not strain-free: a rigid rotation θ of the whole aircraft stretches it by
//! `t·(θ × (a − b))`, which grounds the free-free assembly (issue 7: it turned two of the six
//! rigid-body modes into pitch and roll modes near 0.1 Hz). On an elastic fuselage the motion
//! at `p` is `φ(b) + φ_r(b) × (p − b)` per modal coordinate, with the rotation `φ_r` taken as
//! zero where a mode gives translations only.
//!
//! # Grounding check
//!
//! [`NodalSystem::model`] ends, for a free fuselage, with [`NodalSystem::grounding_check`]:
//! the six rigid-body motions of the free-free assembly ([`NodalSystem::rigid_body_motions`])
//! must leave every element unstrained, `K r = 0`, `C r = 0`, and satisfy every constraint,
//! `G r = 0` — the check structural FE codes run on every model. A failure is a bug of the
//! assembly, reported with the elements that strain.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::isolator::Isolator;
use crate::system::{Combination, ElementKind, LinearModel};
use crate::tangent::{CombinationOf, ElementSink, Part, Scalar};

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

/// The values of a [`NodalSystem`] a study parameter can move, over the builder's scalar `T`
/// (`f64` for the model, a dual number for its tangent, [`crate::tangent`]); the geometry
/// (points, axes, inertia tensors, mode shapes) stays the system's `f64`.
#[derive(Debug, Clone, PartialEq)]
pub struct NodalValues<T> {
    /// Gearbox mass, kg.
    pub gearbox_mass: T,
    /// Fuselage mass, kg (unused for a fixed fuselage).
    pub fuselage_mass: T,
    /// Per elastic mode.
    pub modes: Vec<ModeValues<T>>,
    /// Per placed isolator, in order.
    pub links: Vec<LinkValues<T>>,
}

/// An elastic mode's values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeValues<T> {
    /// Natural frequency, Hz.
    pub frequency_hz: T,
    /// Modal damping ratio.
    pub damping_ratio: T,
    /// Modal mass, kg.
    pub modal_mass: T,
}

/// A placed isolator's values.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkValues<T> {
    /// The isolator or strut.
    pub link: LinkOf<T>,
    /// Quasi-hinge lateral stiffness, N/m.
    pub hinge_lateral: T,
    /// Quasi-hinge bending stiffness, N·m/rad.
    pub hinge_bending: T,
}

/// [`Link`] over a scalar `T`.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkOf<T> {
    /// One of the paper's isolators.
    Isolator(Isolator<T>),
    /// A plain axial spring (N/m) and damper (N·s/m).
    Strut {
        /// Axial stiffness, N/m.
        k: T,
        /// Axial damping, N·s/m.
        c: T,
    },
}

/// Relative tolerance of the grounding check ([`NodalSystem::grounding_check`]). The
/// rigid-body motions are O(1) (unit translations and rotations, arms of metres) and every
/// checked row is a unit vector, so a strain-free row evaluates to rounding, about
/// `n ε ‖r‖ ≈ 1e-14` for n ≲ 100 coordinates, plus the least-squares solve's backward error
/// of the same order times the geometry's conditioning (lever ratios ~10, arms ~10 m at
/// most). 1e-10 leaves two to three decades above that, and lies far below the strains the
/// check exists to catch: an assembly error is geometric (an offset of the points, a
/// misdirected axis: strains of O(1) down to the 1e-6 rad accepted in an axis' direction,
/// which the model does not use; see [`AXIS_LINE_TOLERANCE_RAD`]).
pub const GROUNDING_TOLERANCE: f64 = 1e-10;

/// The six rigid-body motions of [`NodalSystem::rigid_body_motions`], in order.
pub const RIGID_MOTIONS: [&str; 6] = [
    "translation along x",
    "translation along y",
    "translation along z",
    "rotation about x (through the gearbox c.g.)",
    "rotation about y (through the gearbox c.g.)",
    "rotation about z (through the gearbox c.g.)",
];

/// One rigid-body motion's residuals in the grounding check.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidMotionResidual {
    /// Which motion (one of [`RIGID_MOTIONS`]).
    pub motion: String,
    /// `‖K r‖ / (‖K‖ ‖r‖)`.
    pub stiffness: f64,
    /// `‖C r‖ / (‖C‖ ‖r‖)` (0 without dampers).
    pub damping: f64,
    /// `‖G r‖ / ‖r‖`.
    pub constraints: f64,
    /// The largest strain of one spring, damper or constraint, `|â·r| / ‖r‖`.
    pub largest_strain: f64,
    /// The element with that strain.
    pub element: String,
}

/// What the grounding check found (all residuals within its tolerance).
#[derive(Debug, Clone, PartialEq)]
pub struct Grounding {
    /// The six rigid-body motions on the model's coordinates, one column each (n × 6).
    pub motions: DMatrix<f64>,
    /// Their residuals, in the order of [`RIGID_MOTIONS`].
    pub residuals: Vec<RigidMotionResidual>,
    /// The tolerance they were checked against.
    pub tolerance: f64,
}

/// Every constraint and every spring or damper of nonzero value, with its combination as a
/// dense unit row.
fn strain_rows(model: &LinearModel) -> Vec<(String, DVector<f64>)> {
    let n = model.coordinates().len();
    model
        .elements()
        .iter()
        .filter(|e| match e.kind {
            ElementKind::Spring(v) | ElementKind::Damper(v) => v > 0.0,
            ElementKind::Rigid => true,
            // A system file has no matrix blocks (they are a generic file's `[matrices]`).
            ElementKind::Inertia(_) | ElementKind::Matrix(_) => false,
        })
        .filter_map(|e| {
            let mut a = DVector::<f64>::zeros(n);
            for &(i, c) in &e.on {
                a[i] += c;
            }
            let norm = a.norm();
            (norm > 0.0).then(|| (e.name.clone(), a / norm))
        })
        .collect()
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
    fn add<T, S: ElementSink<T>>(m: &mut S, prefix: &str, cg: Vector3<f64>) -> Self {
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

/// A geometric (f64) combination as a combination of the builder's scalar (exact: `T::from`).
fn lift<T: Scalar>(c: Combination) -> CombinationOf<T> {
    c.into_iter().map(|(i, a)| (i, T::from(a))).collect()
}

fn add_body<T: Scalar, S: ElementSink<T>>(
    m: &mut S,
    name: &str,
    mass: T,
    body: &RigidBody,
    c: &BodyCoords,
) -> Result<()> {
    for k in 0..3 {
        m.element(
            format!("{name}.mass"),
            Part::Inertia(mass),
            vec![(c.u[k], T::one())],
        )?;
    }
    let eig = body.inertia.symmetric_eigen();
    for k in 0..3 {
        let v = eig.eigenvectors.column(k);
        m.element(
            format!("{name}.inertia"),
            Part::Inertia(T::from(eig.eigenvalues[k].max(0.0))),
            (0..3).map(|i| (c.r[i], T::from(v[i]))).collect(),
        )?;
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

/// Largest angle (rad) between an isolator's given axis and the line of its two points that
/// is accepted: the rounding of a direction written to about six significant digits. The
/// model itself uses the line (see [`PlacedIsolator::line_axis`]), so this only rejects
/// axes that say something else.
pub const AXIS_LINE_TOLERANCE_RAD: f64 = 1e-6;

/// The angle in degrees between an isolator's axis and the line of its points `a`, `b`
/// (either sense), if above [`AXIS_LINE_TOLERANCE_RAD`].
pub(crate) fn axis_off_line_deg(
    axis: &Vector3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
) -> Option<f64> {
    let line = (a - b).normalize();
    let n = axis.normalize();
    let sin = n.cross(&line).norm();
    let angle = sin.atan2(n.dot(&line).abs());
    (angle > AXIS_LINE_TOLERANCE_RAD).then(|| angle.to_degrees())
}

impl PlacedIsolator {
    /// The isolator's axis as the model uses it: the unit vector along the line of its two
    /// points, `±(a − b)/|a − b|`, with the sign of [`PlacedIsolator::axis`].
    pub fn line_axis(&self) -> Vector3<f64> {
        let line = (self.gearbox_point - self.fuselage_point).normalize();
        if line.dot(&self.axis) < 0.0 {
            -line
        } else {
            line
        }
    }

    /// The strut's midpoint `(a + b)/2`, where the lateral hinge element acts.
    pub fn midpoint(&self) -> Vector3<f64> {
        (self.gearbox_point + self.fuselage_point) / 2.0
    }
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
            if let Some(deg) = axis_off_line_deg(&iso.axis, &iso.gearbox_point, &iso.fuselage_point)
            {
                return Err(geom(format!(
                    "isolator `{}`: the axis is {deg:.3e}° off the line from its fuselage point to its gearbox point; a strut on two quasi-hinges acts along that line, so give axis = gearbox_point − fuselage_point",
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

    /// Motion along `n` of the fuselage at a point `p` near its point `name` at `b`: rigid,
    /// plus per mode `(φ(b) + φ_r(b) × (p − b))·n` (the rotation taken as zero where the mode
    /// gives none).
    fn fuselage_along_at(
        &self,
        f: &Option<BodyCoords>,
        q: &[usize],
        name: &str,
        b: &Vector3<f64>,
        p: &Vector3<f64>,
        n: &Vector3<f64>,
    ) -> Combination {
        let Some(f) = f else { return vec![] };
        let mut c = f.along(p, n);
        let arm = (p - b).cross(n);
        for (j, &qj) in q.iter().enumerate() {
            if let Some((_, t, r)) = self.fuselage_mode_shape(name, j) {
                let rot = r.map_or(0.0, |r| arm.dot(&r));
                c.push((qj, t.dot(n) + rot));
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

    fn bodies<T: Scalar, S: ElementSink<T>>(
        &self,
        v: &NodalValues<T>,
        m: &mut S,
    ) -> Result<(BodyCoords, Option<BodyCoords>, Vec<usize>)> {
        let g = BodyCoords::add(m, "gearbox", self.gearbox.body.cg);
        add_body(m, "gearbox", v.gearbox_mass, &self.gearbox.body, &g)?;
        let f = if self.fuselage.fixed {
            None
        } else {
            let f = BodyCoords::add(m, "fuselage", self.fuselage.body.cg);
            add_body(m, "fuselage", v.fuselage_mass, &self.fuselage.body, &f)?;
            Some(f)
        };
        let mut q = Vec::new();
        if f.is_some() {
            for (j, mode) in v.modes.iter().enumerate() {
                let qj = m.coordinate(&format!("fuselage.q{}", j + 1));
                // ω = 2π f, k = m ω², c = 2 ζ ω m (each product in the f64 model's order).
                let w = mode.frequency_hz * (2.0 * std::f64::consts::PI);
                let name = format!("fuselage.mode{}", j + 1);
                let one = vec![(qj, T::one())];
                m.element(
                    format!("{name}.modal_mass"),
                    Part::Inertia(mode.modal_mass),
                    one.clone(),
                )?;
                m.element(
                    format!("{name}.stiffness"),
                    Part::Spring(mode.modal_mass * w * w),
                    one.clone(),
                )?;
                m.element(
                    format!("{name}.damping"),
                    Part::Damper(mode.damping_ratio * 2.0 * w * mode.modal_mass),
                    one,
                )?;
                q.push(qj);
            }
        }
        Ok((g, f, q))
    }

    fn hub_inputs_and_outputs<T: Scalar, S: ElementSink<T>>(
        &self,
        v: &NodalValues<T>,
        m: &mut S,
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
            m.input(HUB_INPUTS[k], lift(on))?;
        }
        for k in 0..3 {
            m.input(HUB_INPUTS[3 + k], vec![(g.r[k], T::one())])?;
        }
        if let Some(f) = f {
            let b = &self.fuselage.body;
            let acc = |m: &mut S, name: &str, unit: &str, on: CombinationOf<T>| {
                m.output(name, unit, vec![], vec![], on)
            };
            for k in 0..3 {
                acc(
                    m,
                    FUSELAGE_OUTPUTS[k],
                    "N/load",
                    vec![(f.u[k], v.fuselage_mass)],
                )?;
            }
            for k in 0..3 {
                let on: Combination = (0..3)
                    .map(|i| (f.r[i], b.inertia[(k, i)]))
                    .filter(|&(_, a)| a != 0.0)
                    .collect();
                acc(m, FUSELAGE_OUTPUTS[3 + k], "N m/load", lift(on))?;
            }
            for p in &self.fuselage.points {
                for (k, ax) in ["ax", "ay", "az"].iter().enumerate() {
                    let on = self.fuselage_along(&Some(*f), q, &p.name, &p.position, &AXES[k]);
                    acc(m, &format!("{}.{ax}", p.name), "m/s²/load", lift(on))?;
                }
            }
        }
        Ok(())
    }

    /// The values of this system that a study parameter can move ([`NodalValues`]), each
    /// as `f(path, value)` with its parameter path as [`crate::params`] names it
    /// (`gearbox.mass`, `fuselage.mode.2.frequency_hz`, `isolator.front_left.k_d`,
    /// `isolator.front_left.hinge_lateral_stiffness`, a strut's `isolator.NAME.k`, …):
    /// `f64` values give the model, dual numbers seeded on one path its tangent.
    pub fn values_map<T>(&self, f: impl Fn(&str, f64) -> T) -> NodalValues<T> {
        NodalValues {
            gearbox_mass: f("gearbox.mass", self.gearbox.body.mass),
            fuselage_mass: f("fuselage.mass", self.fuselage.body.mass),
            modes: self
                .fuselage
                .modes
                .iter()
                .enumerate()
                .map(|(j, m)| {
                    let key = |k: &str| format!("fuselage.mode.{}.{k}", j + 1);
                    ModeValues {
                        frequency_hz: f(&key("frequency_hz"), m.frequency_hz),
                        damping_ratio: f(&key("damping_ratio"), m.damping_ratio),
                        modal_mass: f(&key("modal_mass"), m.modal_mass),
                    }
                })
                .collect(),
            links: self
                .isolators
                .iter()
                .map(|iso| {
                    let key = |k: &str| format!("isolator.{}.{k}", iso.name);
                    LinkValues {
                        link: match &iso.link {
                            Link::Isolator(i) => LinkOf::Isolator(i.map(|k, v| f(&key(k), v))),
                            Link::Strut { k, c } => LinkOf::Strut {
                                k: f(&key("k"), *k),
                                c: f(&key("c"), *c),
                            },
                        },
                        hinge_lateral: f(&key("hinge_lateral_stiffness"), iso.hinge_lateral),
                        hinge_bending: f(&key("hinge_bending_stiffness"), iso.hinge_bending),
                    }
                })
                .collect(),
        }
    }

    /// The system's own values ([`NodalSystem::values_map`] with `f64`).
    pub fn values(&self) -> NodalValues<f64> {
        self.values_map(|_, v| v)
    }

    /// The assembled linear model: coordinates, elements, the six hub-load inputs, the six
    /// fuselage c.g. load outputs and the point accelerations.
    pub fn model(&self) -> Result<LinearModel> {
        self.validate()?;
        let mut m = LinearModel::new();
        self.build(&self.values(), &mut m)?;
        if !self.fuselage.fixed {
            self.grounding_check(&m)?;
        }
        Ok(m)
    }

    /// [`NodalSystem::model`]'s assembly with the values `v` (this system's geometry, its
    /// values or their tangent) into any element sink, without validation and the grounding
    /// check (run by `model()` on the `f64` model: a geometric property, the same for every
    /// value). `v` must come from this system's [`NodalSystem::values_map`].
    pub fn build<T: Scalar, S: ElementSink<T>>(&self, v: &NodalValues<T>, m: &mut S) -> Result<()> {
        assert_eq!(v.links.len(), self.isolators.len(), "values of this system");
        let (g, f, q) = self.bodies(v, m)?;
        for (iso, lv) in self.isolators.iter().zip(&v.links) {
            let p = format!("{}.", iso.name);
            let zr = m.coordinate(&format!("{p}z_r"));
            let zf = m.coordinate(&format!("{p}z_f"));
            let n = iso.line_axis();
            // Ideal quasi-hinges: z_R = n·u_g(a), z_F = n·u_f(b), exactly.
            m.element(
                format!("{p}hinge_r"),
                Part::Rigid,
                lift(join(
                    &vec![(zr, 1.0)],
                    &negate(&g.along(&iso.gearbox_point, &n)),
                )),
            )?;
            m.element(
                format!("{p}hinge_f"),
                Part::Rigid,
                lift(join(
                    &vec![(zf, 1.0)],
                    &negate(&self.fuselage_along(
                        &f,
                        &q,
                        &iso.fuselage_point_name,
                        &iso.fuselage_point,
                        &n,
                    )),
                )),
            )?;
            match &lv.link {
                LinkOf::Isolator(Isolator::Mechanical(mech)) => {
                    mech.build(m, &p, zr, zf)?;
                }
                LinkOf::Isolator(Isolator::Hydraulic(h)) => {
                    h.build(m, &p, zr, zf)?;
                }
                LinkOf::Strut { k, c } => {
                    let rel = vec![(zr, T::one()), (zf, -T::one())];
                    m.element(format!("{p}k"), Part::Spring(*k), rel.clone())?;
                    m.element(format!("{p}c"), Part::Damper(*c), rel)?;
                }
            }
            // Stiff quasi-hinges (module docs): a bushing across the axis at the strut's
            // midpoint, s = t·(u_g(p) − u_f(p)), and the relative rotation t·(θ_g − θ_f).
            let (t1, t2) = cross_axes(&n);
            let mid = iso.midpoint();
            for t in [t1, t2] {
                if lv.hinge_lateral.re() > 0.0 {
                    let rel = join(
                        &g.along(&mid, &t),
                        &negate(&self.fuselage_along_at(
                            &f,
                            &q,
                            &iso.fuselage_point_name,
                            &iso.fuselage_point,
                            &mid,
                            &t,
                        )),
                    );
                    m.element(
                        format!("{p}hinge_lateral"),
                        Part::Spring(lv.hinge_lateral),
                        lift(rel),
                    )?;
                }
                if lv.hinge_bending.re() > 0.0 {
                    let rel = join(
                        &g.rotation(&t),
                        &negate(&self.fuselage_rotation(&f, &q, &iso.fuselage_point_name, &t)),
                    );
                    m.element(
                        format!("{p}hinge_bending"),
                        Part::Spring(lv.hinge_bending),
                        lift(rel),
                    )?;
                }
            }
        }
        self.hub_inputs_and_outputs(v, m, &g, &f, &q)
    }

    /// The six rigid-body motions of the free-free assembly on every coordinate of `model`
    /// (this system's [`NodalSystem::model`], possibly with elements added), one column each:
    /// unit translations along x, y, z, then unit rotations about x, y, z through the gearbox
    /// c.g. (m and rad). Gearbox and fuselage c.g. coordinates move as one rigid body, the
    /// fuselage's modal coordinates are zero, and every other coordinate (the isolators' end
    /// coordinates and their internal ones: pendulum `z_d`, `phi_d`, ...) follows by statics:
    /// the least-squares solution of `â·r = 0` for every constraint and every spring and
    /// damper of nonzero value, `â` its combination scaled to unit length. Unit weights make
    /// the solve independent of the stiffness values (no `k_v/k_z ≈ 10⁷` in its condition),
    /// so it asks whether the assembly's *geometry* admits a strain-free motion; where it
    /// does, the solution has no strain at all and so also minimises the strain energy under
    /// the constraints. A fixed fuselage has no rigid-body motion: zero columns.
    pub fn rigid_body_motions(&self, model: &LinearModel) -> Result<DMatrix<f64>> {
        let n = model.coordinates().len();
        if self.fuselage.fixed {
            return Ok(DMatrix::zeros(n, 0));
        }
        let index = |name: String| {
            model.index_of(&name).ok_or_else(|| Error::InvalidModel {
                message: format!(
                    "the grounding check needs coordinate `{name}`: the model is not this system's"
                ),
                span: None,
            })
        };
        let origin = self.gearbox.body.cg;
        // Prescribed: the bodies' c.g. coordinates and the modal coordinates (zero).
        let mut prescribed = DMatrix::zeros(n, 6);
        let mut fixed_coord = vec![false; n];
        for (body, cg) in [
            ("gearbox", self.gearbox.body.cg),
            ("fuselage", self.fuselage.body.cg),
        ] {
            for k in 0..3 {
                let u = index(format!("{body}.{}", ["ux", "uy", "uz"][k]))?;
                let r = index(format!("{body}.{}", ["rx", "ry", "rz"][k]))?;
                fixed_coord[u] = true;
                fixed_coord[r] = true;
                // Translation along e_k: u = e_k. Rotation about e_j: θ = e_j, u = e_j × (c − o).
                prescribed[(u, k)] = 1.0;
                for j in 0..3 {
                    prescribed[(u, 3 + j)] = AXES[j].cross(&(cg - origin))[k];
                }
                prescribed[(r, 3 + k)] = 1.0;
            }
        }
        for j in 0..self.fuselage.modes.len() {
            fixed_coord[index(format!("fuselage.q{}", j + 1))?] = true;
        }
        let free: Vec<usize> = (0..n).filter(|&i| !fixed_coord[i]).collect();
        let rows = strain_rows(model);
        let mut r = prescribed;
        if !free.is_empty() && !rows.is_empty() {
            let a_f = DMatrix::from_fn(rows.len(), free.len(), |e, j| rows[e].1[free[j]]);
            let a_all = DMatrix::from_fn(rows.len(), n, |e, j| rows[e].1[j]);
            let rhs = -(&a_all * &r);
            let svd = a_f.svd(true, true);
            let eps =
                (rows.len().max(free.len()) as f64) * f64::EPSILON * svd.singular_values.max();
            let x = svd.solve(&rhs, eps).map_err(|e| Error::InvalidModel {
                message: format!("grounding check: least-squares solve failed ({e})"),
                span: None,
            })?;
            for (jj, &j) in free.iter().enumerate() {
                for k in 0..6 {
                    r[(j, k)] = x[(jj, k)];
                }
            }
        }
        Ok(r)
    }

    /// The grounding check (module docs): for each of the six rigid-body motions `r` of the
    /// free-free assembly ([`NodalSystem::rigid_body_motions`]), with `model.assemble()`'s
    /// M, C, K, G,
    ///
    /// ```text
    /// ‖K r‖ ≤ tol ‖K‖ ‖r‖,   ‖C r‖ ≤ tol ‖C‖ ‖r‖,   ‖G r‖ ≤ tol ‖r‖,   |â·r| ≤ tol ‖r‖
    /// ```
    ///
    /// the last for every spring, damper and constraint (`â` its unit combination, so that a
    /// strained soft element is found beside stiff ones), `tol` = [`GROUNDING_TOLERANCE`].
    /// Frobenius norms. An error names the motion and the elements that strain.
    pub fn grounding_check(&self, model: &LinearModel) -> Result<Grounding> {
        let motions = self.rigid_body_motions(model)?;
        let asm = model.assemble();
        let rows = strain_rows(model);
        let tol = GROUNDING_TOLERANCE;
        let rel = |mat: &DMatrix<f64>, r: &DVector<f64>, scale: f64| {
            let x = (mat * r).norm();
            if x == 0.0 {
                0.0
            } else {
                x / (scale * r.norm())
            }
        };
        let mut residuals = Vec::new();
        for k in 0..motions.ncols() {
            let r = motions.column(k).into_owned();
            let strains: Vec<(f64, &str)> = rows
                .iter()
                .map(|(name, a)| (a.dot(&r).abs() / r.norm(), name.as_str()))
                .collect();
            let (largest, element) =
                strains
                    .iter()
                    .cloned()
                    .fold((0.0, ""), |m, s| if s.0 > m.0 { s } else { m });
            let res = RigidMotionResidual {
                motion: RIGID_MOTIONS[k].to_string(),
                stiffness: rel(&asm.k, &r, asm.k.norm()),
                damping: rel(&asm.c, &r, asm.c.norm()),
                constraints: rel(&asm.g, &r, 1.0),
                largest_strain: largest,
                element: element.to_string(),
            };
            if res.stiffness > tol || res.damping > tol || res.constraints > tol || largest > tol {
                let mut names: Vec<&str> = Vec::new();
                for &(s, name) in &strains {
                    if s > tol && !names.contains(&name) {
                        names.push(name);
                    }
                }
                return Err(Error::GroundingCheckFailed {
                    motion: res.motion,
                    elements: names.join(", "),
                    strain: largest
                        .max(res.stiffness)
                        .max(res.damping)
                        .max(res.constraints),
                    tolerance: tol,
                });
            }
            residuals.push(res);
        }
        Ok(Grounding {
            motions,
            residuals,
            tolerance: tol,
        })
    }

    /// The reference for isolation: gearbox and fuselage joined rigidly at the gearbox c.g.
    /// (all six relative motions constrained), no isolators; same inputs and outputs.
    pub fn rigid_model(&self) -> Result<LinearModel> {
        self.validate()?;
        let mut m = LinearModel::new();
        self.build_rigid(&self.values(), &mut m)?;
        Ok(m)
    }

    /// [`NodalSystem::rigid_model`]'s assembly with the values `v` into any element sink
    /// (as [`NodalSystem::build`]).
    pub fn build_rigid<T: Scalar, S: ElementSink<T>>(
        &self,
        v: &NodalValues<T>,
        m: &mut S,
    ) -> Result<()> {
        let (g, f, q) = self.bodies(v, m)?;
        let c = self.gearbox.body.cg;
        for k in 0..3 {
            let gu = g.along(&c, &AXES[k]);
            let fu = self.fuselage_along(&f, &q, "", &c, &AXES[k]);
            m.element(
                "rigid mount".into(),
                Part::Rigid,
                lift(join(&gu, &negate(&fu))),
            )?;
            let gr = g.rotation(&AXES[k]);
            let fr = self.fuselage_rotation(&f, &q, "", &AXES[k]);
            m.element(
                "rigid mount".into(),
                Part::Rigid,
                lift(join(&gr, &negate(&fr))),
            )?;
        }
        self.hub_inputs_and_outputs(v, m, &g, &f, &q)
    }
}
