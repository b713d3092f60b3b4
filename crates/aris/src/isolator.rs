//! The paper's two antiresonance isolators: their elements and their tuning equations.
//!
//! Both are assembled from [`Element`](crate::system::Element)s between a gearbox-side coordinate `z_R` and a
//! fuselage-side coordinate `z_F`; the paper's closed-form tuning equations live beside them
//! and are tested against the assembled model's transmission zeros (`tests/tuning.rs`).
//!
//! Reference: D. Braun, *Development of antiresonance force isolators for helicopter vibration
//! reduction*, 6th European Rotorcraft Forum, Bristol 1980, paper 18 (Eqs. 1–6, Appendices A
//! and B; Appendix A as reconstructed in `shared/seed/NOTES.md`).
//!
//! A stiffness of `f64::INFINITY` means rigid: it becomes a constraint, and the closed forms
//! are evaluated in their exact limit by writing them with compliances `g = 1/k` (g = 0).
#![allow(non_snake_case)]

use crate::error::{Error, Result};
pub use crate::stage::Stage;
use crate::system::LinearModel;
use crate::tangent::{spring, ElementSink, Part, Scalar};

/// `{prefix}{name}` (a coordinate's name), without allocating when there is no prefix.
fn prefixed<'a>(prefix: &str, name: &'a str) -> std::borrow::Cow<'a, str> {
    if prefix.is_empty() {
        name.into()
    } else {
        format!("{prefix}{name}").into()
    }
}

/// The element name `{prefix}isolator.{key}`, or an empty name (no allocation) for a sink
/// that does not keep names ([`ElementSink::keeps_names`]).
fn element_name(keeps: bool, prefix: &str, key: &str) -> String {
    if keeps {
        format!("{prefix}isolator.{key}")
    } else {
        String::new()
    }
}

/// Compliance `g = 1/k`, 0 for a rigid (infinite) stiffness.
fn compliance<T: Scalar>(k: T) -> T {
    if k.re().is_infinite() {
        T::zero()
    } else {
        k.recip()
    }
}

/// The isolators' values are generic over the scalar `T` (`f64` by default, the validated
/// model; a dual number for the exact tangent of [`crate::tangent`]): one builder, one source
/// of truth. `map` converts field by field with the field's key (`"m_d"`, …; a stage's `"stage.1.k"`).
macro_rules! field_map {
    ($ty:ident, [$($f:ident),* $(,)?]) => {
        impl $ty<f64> {
            /// The keys of its values, as the file names them.
            pub const KEYS: &'static [&'static str] = &[$(stringify!($f)),*];

            /// The same isolator with each value `v` of key `k` replaced by `f(k, v)` (e.g.
            /// a dual number seeded on one key).
            pub fn map<U>(&self, f: impl Fn(&str, f64) -> U) -> $ty<U> {
                $ty {
                    $($f: f(stringify!($f), self.$f),)*
                    stages: crate::stage::map_stages(&self.stages, &f),
                }
            }
        }
    };
}

/// Mechanical-pendulum isolator (paper section 4, Fig. 5, Eq. 1, Appendix A).
///
/// Coordinates `(z_R, z_F, z_D, φ_D)`. Stations along the rigid bar from the gearbox-side
/// bearing: that bearing at x = 0, the fuselage-side bearing at x = e, the pendulum mass at
/// x = R_D = Q_R·e; the bar point at x moves as `z_D − (R_D − x) φ_D`. Elements:
///
/// | element | acts on |
/// |---|---|
/// | k_D, c_D (isolator spring) | z_R − z_F |
/// | k_R, c_R (gearbox-side bearing, radial) | z_D − R_D φ_D − z_R |
/// | k_F, c_F (fuselage-side bearing, radial) | z_D − (R_D − e) φ_D − z_F |
/// | 2k_T, 2c_T (two bearings, torsion) | φ_D |
/// | M_D | z_D |
/// | I_D | φ_D |
#[derive(Debug, Clone, PartialEq)]
pub struct Mechanical<T = f64> {
    /// Pendulum mass M_D, kg.
    pub m_d: T,
    /// Moment of inertia of the pendulum bar I_D, kg·m².
    pub i_d: T,
    /// Pendulum bar length R_D, m.
    pub r_d: T,
    /// Distance between the pendulum bearings e, m.
    pub e: T,
    /// Isolator spring stiffness k_D, N/m.
    pub k_d: T,
    /// Isolator spring damping c_D, N·s/m.
    pub c_d: T,
    /// Fuselage-side bearing radial stiffness k_F, N/m (∞: rigid).
    pub k_f: T,
    /// Fuselage-side bearing radial damping c_F, N·s/m.
    pub c_f: T,
    /// Gearbox-side bearing radial stiffness k_R, N/m (∞: rigid).
    pub k_r: T,
    /// Gearbox-side bearing radial damping c_R, N·s/m.
    pub c_r: T,
    /// Torsional stiffness of one pendulum bearing k_T, N·m/rad.
    pub k_t: T,
    /// Torsional damping of one pendulum bearing c_T, N·m·s/rad.
    pub c_t: T,
    /// Further spring–mass stages on the pendulum mass point z_D (two-frequency isolation).
    pub stages: Vec<Stage<T>>,
}

field_map!(
    Mechanical,
    [m_d, i_d, r_d, e, k_d, c_d, k_f, c_f, k_r, c_r, k_t, c_t]
);

impl<T: Scalar> Mechanical<T> {
    /// Lever ratio Q_R = R_D / e.
    pub fn lever_ratio(&self) -> T {
        self.r_d / self.e
    }

    /// k_T* = 2 k_T / e², N/m.
    pub fn k_t_star(&self) -> T {
        self.k_t * 2.0 / (self.e * self.e)
    }

    /// I_D* = I_D / e², kg.
    pub fn i_d_star(&self) -> T {
        self.i_d / (self.e * self.e)
    }

    /// Total isolator stiffness (Eq. 2): `k_tot = k_D + 1/(1/k_F + 1/k_R + 1/k_T*)`, N/m.
    pub fn k_tot(&self) -> T {
        let kts = self.k_t_star();
        let g = compliance(self.k_f) + compliance(self.k_r);
        self.k_d + kts / (kts * g + 1.0)
    }

    /// Adds `z_D` and `φ_D` (named `{prefix}z_d`, `{prefix}phi_d`) and the isolator's
    /// elements between coordinates `zr` and `zf` to any element sink (the f64 model or its
    /// tangent). Returns `(z_D, φ_D)`.
    pub fn build<S: ElementSink<T>>(
        &self,
        model: &mut S,
        prefix: &str,
        zr: usize,
        zf: usize,
    ) -> Result<(usize, usize)> {
        let zd = model.coordinate(&prefixed(prefix, "z_d"));
        let ph = model.coordinate(&prefixed(prefix, "phi_d"));
        let names = model.keeps_names();
        let p = |s: &str| element_name(names, prefix, s);
        let one = T::one();
        let rd = self.r_d;
        let spring_rel = vec![(zr, one), (zf, -one)];
        let bear_r = vec![(zd, one), (ph, -rd), (zr, -one)];
        let bear_f = vec![(zd, one), (ph, -(rd - self.e)), (zf, -one)];
        let els = [
            (p("k_d"), Part::Spring(self.k_d), spring_rel.clone()),
            (p("c_d"), Part::Damper(self.c_d), spring_rel),
            (p("k_r"), spring(self.k_r), bear_r.clone()),
            (p("c_r"), Part::Damper(self.c_r), bear_r),
            (p("k_f"), spring(self.k_f), bear_f.clone()),
            (p("c_f"), Part::Damper(self.c_f), bear_f),
            (p("k_t"), Part::Spring(self.k_t * 2.0), vec![(ph, one)]),
            (p("c_t"), Part::Damper(self.c_t * 2.0), vec![(ph, one)]),
            (p("m_d"), Part::Inertia(self.m_d), vec![(zd, one)]),
            (p("i_d"), Part::Inertia(self.i_d), vec![(ph, one)]),
        ];
        for (name, part, on) in els {
            model.element(name, part, on)?;
        }
        crate::stage::add_stages(&self.stages, model, prefix, zd)?;
        Ok((zd, ph))
    }
}

impl Mechanical {
    /// Eq. (2) solved for the pendulum mass M_D (kg) that tunes the isolator to ω_a (rad/s).
    ///
    /// Written with compliances g_F = 1/k_F, g_R = 1/k_R (numerator and denominator of Eq. 2
    /// multiplied by g_F·g_R), so rigid bearings are the exact limit g = 0:
    ///
    /// ```text
    /// M_D = (k_tot [k_T*(g_F + g_R) + 1] − ω² I_D* [k_D (g_F + g_R) + 1])
    ///     / (ω² {k_D [(k_T* − ω² I_D*) g_F g_R + (Q−1)² g_R + Q² g_F] + Q(Q−1)})
    /// ```
    pub fn eq2_pendulum_mass(&self, omega: f64) -> f64 {
        let (x, q) = (omega * omega, self.lever_ratio());
        let (gf, gr) = (compliance(self.k_f), compliance(self.k_r));
        let (kts, ids) = (self.k_t_star(), self.i_d_star());
        let num = self.k_tot() * (kts * (gf + gr) + 1.0) - x * ids * (self.k_d * (gf + gr) + 1.0);
        let den = x
            * (self.k_d * ((kts - x * ids) * gf * gr + (q - 1.0).powi(2) * gr + q * q * gf)
                + q * (q - 1.0));
        num / den
    }

    /// The antiresonance frequencies (rad/s) that Eq. (2) gives for this design's M_D, lowest
    /// first: Eq. (2) is a quadratic `a x² + b x + c = 0` in x = ω_a²,
    ///
    /// ```text
    /// a = −M_D k_D I_D* g_F g_R
    /// b = M_D {k_D [k_T* g_F g_R + (Q−1)² g_R + Q² g_F] + Q(Q−1)} + I_D* [k_D (g_F + g_R) + 1]
    /// c = −k_tot [k_T* (g_F + g_R) + 1]
    /// ```
    ///
    /// With a ≤ 0, b > 0, c < 0 both roots are positive; the second exists only with bar
    /// inertia and flexible bearings (a ≠ 0). Roots are taken in the cancellation-free form
    /// x₁ = −2c / (b + √(b² − 4ac)), x₂ = c / (a x₁).
    pub fn eq2_antiresonances(&self) -> Result<Vec<f64>> {
        let q = self.lever_ratio();
        let (gf, gr) = (compliance(self.k_f), compliance(self.k_r));
        let (kts, ids, md, kd) = (self.k_t_star(), self.i_d_star(), self.m_d, self.k_d);
        let a = -md * kd * ids * gf * gr;
        let b = md * (kd * (kts * gf * gr + (q - 1.0).powi(2) * gr + q * q * gf) + q * (q - 1.0))
            + ids * (kd * (gf + gr) + 1.0);
        let c = -self.k_tot() * (kts * (gf + gr) + 1.0);
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 || b <= 0.0 {
            return Err(Error::NoTuning {
                reason: format!(
                    "Eq. (2) has no real antiresonance for this design (discriminant {disc:.3e})"
                ),
            });
        }
        let x1 = -2.0 * c / (b + disc.sqrt());
        let mut roots = vec![x1.sqrt()];
        if a != 0.0 {
            let x2 = c / (a * x1);
            if x2 > 0.0 && x2.is_finite() {
                roots.push(x2.sqrt());
            }
        }
        Ok(roots)
    }

    /// Eq. (3) as the paper prints it, `M_D = k_D / (ω_a² Q_R(Q_R − 1))`, with the isolator
    /// spring k_D (exact for rigid bearings, k_T = 0, I_D = 0). Returns ω_a in rad/s.
    pub fn eq3_antiresonance(&self) -> f64 {
        let q = self.lever_ratio();
        (self.k_d / (self.m_d * q * (q - 1.0))).sqrt()
    }

    /// Eq. (3) solved for M_D (kg) at ω_a (rad/s).
    pub fn eq3_pendulum_mass(&self, omega: f64) -> f64 {
        let q = self.lever_ratio();
        self.k_d / (omega * omega * q * (q - 1.0))
    }

    /// A variant of Eq. (3), not the paper's: k_tot (the bearings' torsion stiffness added,
    /// as in Eq. 2's numerator) in place of k_D. It is closer to the full model when k_T is
    /// not small; shown beside Eq. (3) under its own name. Returns ω_a in rad/s.
    pub fn eq3_ktot_antiresonance(&self) -> f64 {
        let q = self.lever_ratio();
        (self.k_tot() / (self.m_d * q * (q - 1.0))).sqrt()
    }

    /// The k_tot variant of Eq. (3) solved for M_D (kg) at ω_a (rad/s).
    pub fn eq3_ktot_pendulum_mass(&self, omega: f64) -> f64 {
        let q = self.lever_ratio();
        self.k_tot() / (omega * omega * q * (q - 1.0))
    }

    /// Adds `z_D` and `φ_D` (named `{prefix}z_d`, `{prefix}phi_d`) and the isolator's
    /// elements between coordinates `zr` and `zf`. Returns `(z_D, φ_D)`.
    pub fn add_to(
        &self,
        model: &mut LinearModel,
        prefix: &str,
        zr: usize,
        zf: usize,
    ) -> Result<(usize, usize)> {
        self.build(model, prefix, zr, zf)
    }
}

/// Hydraulic (bellows) isolator (paper section 5, Fig. 8, Eq. 4, Appendix B).
///
/// Coordinates `(z_R, z_F, z_D)`, area ratio Q_A = A_p / A_s. Appendix B's K and C are the
/// sums of these rank-one elements (NOTES.md):
///
/// | element | acts on |
/// |---|---|
/// | k_D + k_p, c_D (isolator spring, primary bellows) | z_R − z_F |
/// | k_s, c_s (secondary bellows) | Q_A (z_R − z_F) |
/// | k_z, c_z (additional spring) | z_R − z_D |
/// | k_v, c_v (fluid volume stiffness) | ξ = (Q_A − 1) z_R − Q_A z_F + z_D |
/// | M_D | z_D |
///
/// The dynamic fluid pressure follows from the pendulum mass's equation of motion, valid for
/// finite and infinite k_v alike: `Δp = k_v ξ + c_v ξ̇ = −(M_D z̈_D + k_z (z_D − z_R) +
/// c_z (ż_D − ż_R)) / A_s` (Pa).
#[derive(Debug, Clone, PartialEq)]
pub struct Hydraulic<T = f64> {
    /// Pendulum mass M_D, kg.
    pub m_d: T,
    /// Effective area of the primary bellows A_p, m².
    pub a_p: T,
    /// Effective area of the secondary bellows A_s, m².
    pub a_s: T,
    /// Isolator spring stiffness k_D, N/m.
    pub k_d: T,
    /// Isolator spring damping c_D, N·s/m.
    pub c_d: T,
    /// Primary bellows axial stiffness k_p, N/m.
    pub k_p: T,
    /// Secondary bellows axial stiffness k_s, N/m.
    pub k_s: T,
    /// Secondary bellows axial damping c_s, N·s/m.
    pub c_s: T,
    /// Additional spring stiffness k_z, N/m.
    pub k_z: T,
    /// Additional spring damping c_z, N·s/m.
    pub c_z: T,
    /// Volume stiffness of the fluid and bellows k_v, N/m (∞: incompressible).
    pub k_v: T,
    /// Volume damping c_v, N·s/m.
    pub c_v: T,
    /// Further spring–mass stages on the pendulum mass z_D (two-frequency isolation).
    pub stages: Vec<Stage<T>>,
}

field_map!(
    Hydraulic,
    [m_d, a_p, a_s, k_d, c_d, k_p, k_s, c_s, k_z, c_z, k_v, c_v]
);

impl<T: Scalar> Hydraulic<T> {
    /// Area ratio Q_A = A_p / A_s.
    pub fn area_ratio(&self) -> T {
        self.a_p / self.a_s
    }

    /// Total isolator stiffness of Eq. (5): `k_tot = k_D + k_p + Q²(k_s + k_z k_v/(k_z + k_v))`,
    /// written as `k_z/(1 + k_z g_v)` with g_v = 1/k_v so that k_v = ∞ gives Eq. (6)'s.
    pub fn k_tot(&self) -> T {
        let q = self.area_ratio();
        let gv = compliance(self.k_v);
        self.k_d + self.k_p + q * q * (self.k_s + self.k_z / (self.k_z * gv + 1.0))
    }

    /// Adds `z_D` (named `{prefix}z_d`) and the isolator's elements between `zr` and `zf` to
    /// any element sink.
    pub fn build<S: ElementSink<T>>(
        &self,
        model: &mut S,
        prefix: &str,
        zr: usize,
        zf: usize,
    ) -> Result<usize> {
        let zd = model.coordinate(&prefixed(prefix, "z_d"));
        let names = model.keeps_names();
        let p = |s: &str| element_name(names, prefix, s);
        let one = T::one();
        let q = self.area_ratio();
        let rel = vec![(zr, one), (zf, -one)];
        let sec = vec![(zr, q), (zf, -q)];
        let add = vec![(zr, one), (zd, -one)];
        let xi = vec![(zr, q - 1.0), (zf, -q), (zd, one)];
        let els = [
            (p("k_d+k_p"), Part::Spring(self.k_d + self.k_p), rel.clone()),
            (p("c_d"), Part::Damper(self.c_d), rel),
            (p("k_s"), Part::Spring(self.k_s), sec.clone()),
            (p("c_s"), Part::Damper(self.c_s), sec),
            (p("k_z"), Part::Spring(self.k_z), add.clone()),
            (p("c_z"), Part::Damper(self.c_z), add),
            (p("k_v"), spring(self.k_v), xi.clone()),
            (p("c_v"), Part::Damper(self.c_v), xi),
            (p("m_d"), Part::Inertia(self.m_d), vec![(zd, one)]),
        ];
        for (name, part, on) in els {
            model.element(name, part, on)?;
        }
        crate::stage::add_stages(&self.stages, model, prefix, zd)?;
        Ok(zd)
    }
}

impl Hydraulic {
    /// Total stiffness of Eq. (6) (incompressible fluid): `k_D + k_p + Q²(k_s + k_z)`, N/m.
    pub fn k_tot_incompressible(&self) -> f64 {
        let q = self.area_ratio();
        self.k_d + self.k_p + q * q * (self.k_s + self.k_z)
    }

    /// Eq. (5) solved for M_D (kg) at ω_a (rad/s), with g_v = 1/k_v:
    /// `M_D = k_tot (k_z g_v + 1) / (ω² [(k_D + k_p + k_s Q²) g_v + Q(Q−1)])`.
    pub fn eq5_pendulum_mass(&self, omega: f64) -> f64 {
        let q = self.area_ratio();
        let gv = compliance(self.k_v);
        self.k_tot() * (self.k_z * gv + 1.0)
            / (omega * omega * ((self.k_d + self.k_p + self.k_s * q * q) * gv + q * (q - 1.0)))
    }

    /// Eq. (5) solved for ω_a (rad/s) at this design's M_D.
    pub fn eq5_antiresonance(&self) -> f64 {
        (self.eq5_pendulum_mass(1.0) / self.m_d).sqrt()
    }

    /// Eq. (6) solved for M_D (kg) at ω_a (rad/s): `M_D = k_tot / (ω² Q(Q−1))`.
    pub fn eq6_pendulum_mass(&self, omega: f64) -> f64 {
        let q = self.area_ratio();
        self.k_tot_incompressible() / (omega * omega * q * (q - 1.0))
    }

    /// Eq. (6) solved for ω_a (rad/s).
    pub fn eq6_antiresonance(&self) -> f64 {
        (self.eq6_pendulum_mass(1.0) / self.m_d).sqrt()
    }

    /// Adds `z_D` (named `{prefix}z_d`) and the isolator's elements between `zr` and `zf`.
    pub fn add_to(
        &self,
        model: &mut LinearModel,
        prefix: &str,
        zr: usize,
        zf: usize,
    ) -> Result<usize> {
        self.build(model, prefix, zr, zf)
    }
}

/// One of the paper's isolators.
#[derive(Debug, Clone, PartialEq)]
pub enum Isolator<T = f64> {
    /// Mechanical pendulum (section 4).
    Mechanical(Mechanical<T>),
    /// Hydraulic bellows (section 5).
    Hydraulic(Hydraulic<T>),
}

impl<T: Scalar> Isolator<T> {
    /// Total stiffness k_tot by the exact equation's definition, N/m.
    pub fn k_tot(&self) -> T {
        match self {
            Isolator::Mechanical(m) => m.k_tot(),
            Isolator::Hydraulic(h) => h.k_tot(),
        }
    }
}

impl Isolator {
    /// The same isolator with each value `v` of key `k` replaced by `f(k, v)`.
    pub fn map<U>(&self, f: impl Fn(&str, f64) -> U) -> Isolator<U> {
        match self {
            Isolator::Mechanical(m) => Isolator::Mechanical(m.map(f)),
            Isolator::Hydraulic(h) => Isolator::Hydraulic(h.map(f)),
        }
    }
}

/// The paper's closed-form tuning of one isolator.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedFormTuning {
    /// Antiresonance by the exact equation (2 or 5), Hz; for the mechanical isolator with bar
    /// inertia, the second root of Eq. (2) follows.
    pub exact_hz: Vec<f64>,
    /// Antiresonance by the simplified equation (3 or 6), Hz.
    pub simplified_hz: f64,
    /// Which equation is "exact", e.g. "Eq. (2)".
    pub exact_equation: &'static str,
    /// Which equation is "simplified", e.g. "Eq. (3)".
    pub simplified_equation: &'static str,
    /// A named variant of the simplified equation beside it (mechanical: Eq. (3) with k_tot
    /// in place of k_D), `(label, Hz)`.
    pub variant: Option<(&'static str, f64)>,
}

/// The label of the mechanical isolator's Eq. (3) variant.
pub const EQ3_KTOT: &str = "Eq. (3) with k_tot for k_D";

/// The pendulum mass for a target frequency by the paper's equations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PendulumMass {
    /// By the exact equation (2 or 5), kg.
    pub exact_kg: f64,
    /// By the simplified equation (3 or 6), kg.
    pub simplified_kg: f64,
    /// By the variant of [`ClosedFormTuning::variant`], `(label, kg)`.
    pub variant: Option<(&'static str, f64)>,
}

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

impl Isolator {
    /// "mechanical" or "hydraulic".
    pub fn type_name(&self) -> &'static str {
        match self {
            Isolator::Mechanical(_) => "mechanical",
            Isolator::Hydraulic(_) => "hydraulic",
        }
    }

    /// Pendulum mass M_D, kg.
    pub fn pendulum_mass(&self) -> f64 {
        match self {
            Isolator::Mechanical(m) => m.m_d,
            Isolator::Hydraulic(h) => h.m_d,
        }
    }

    /// Antiresonance frequencies by the paper's closed forms.
    pub fn closed_form_tuning(&self) -> Result<ClosedFormTuning> {
        Ok(match self {
            Isolator::Mechanical(m) => ClosedFormTuning {
                exact_hz: m
                    .eq2_antiresonances()?
                    .into_iter()
                    .map(|w| w / TWO_PI)
                    .collect(),
                simplified_hz: m.eq3_antiresonance() / TWO_PI,
                exact_equation: "Eq. (2)",
                simplified_equation: "Eq. (3)",
                variant: Some((EQ3_KTOT, m.eq3_ktot_antiresonance() / TWO_PI)),
            },
            Isolator::Hydraulic(h) => ClosedFormTuning {
                exact_hz: vec![h.eq5_antiresonance() / TWO_PI],
                simplified_hz: h.eq6_antiresonance() / TWO_PI,
                exact_equation: "Eq. (5)",
                simplified_equation: "Eq. (6)",
                variant: None,
            },
        })
    }

    /// The pendulum mass that tunes this isolator to `target_hz`, by both equations.
    pub fn pendulum_mass_for(&self, target_hz: f64) -> Result<PendulumMass> {
        if !(target_hz.is_finite() && target_hz > 0.0) {
            return Err(Error::InvalidArgument {
                what: format!("target frequency {target_hz} Hz"),
                expected: "a finite frequency above 0 Hz".into(),
            });
        }
        let w = TWO_PI * target_hz;
        let (exact, simplified, variant) = match self {
            Isolator::Mechanical(m) => (
                m.eq2_pendulum_mass(w),
                m.eq3_pendulum_mass(w),
                Some((EQ3_KTOT, m.eq3_ktot_pendulum_mass(w))),
            ),
            Isolator::Hydraulic(h) => (h.eq5_pendulum_mass(w), h.eq6_pendulum_mass(w), None),
        };
        if !(exact.is_finite() && exact > 0.0) {
            return Err(Error::NoTuning {
                reason: format!(
                    "the exact equation gives M_D = {exact:.6e} kg for {target_hz} Hz: the bar inertia alone already tunes the isolator below this target; lower the target or the bar inertia"
                ),
            });
        }
        Ok(PendulumMass {
            exact_kg: exact,
            simplified_kg: simplified,
            variant,
        })
    }
}
