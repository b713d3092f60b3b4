//! Exact normalised sensitivities S = ∂ln(metric)/∂ln(p) (% per %) of every metric.
//!
//! # How each metric is differentiated
//!
//! The model's tangent along one parameter comes from the generic builders of
//! [`crate::tangent`] (dual numbers through `Rig::build`, `Mechanical::build`,
//! `Hydraulic::build`, the `zeta_tot` damping rule; a generic file's `element.NAME.value`
//! seeds its element directly), and the derivatives of H from one bordered LU per frequency
//! ([`crate::tangent::Tangent::at`]). No finite difference anywhere. With `H_ω = i H_s`:
//!
//! | metric | derivative |
//! |---|---|
//! | `transmissibility`, `stroke_mm_per_kn`, `pressure_bar_per_kn`, `frf:` | `∂\|H\|/∂p = Re(H̄ (H_p + H_ω ∂ω/∂p)) / \|H\|` (∂ω/∂p = ω/rpm for `rotor.rpm` at a harmonic, else 0) |
//! | `isolation_efficiency` | η = 1 − t/r: `η' = −(t' r − t r')/r²`, r' from the rigid reference's own tangent |
//! | `worst_isolation_over_rpm` | the minimum over the metric's discrete rpm grid is attained at one speed: η' there (envelope theorem; a tie is a kink, its one-sided value is given) |
//! | `antiresonance_hz` | implicit function theorem on the complex zero: `ds₀/dp = −H_p/H_s` at s₀, `d\|s₀\|/dp = Re(s̄₀ ds₀)/\|s₀\|` |
//! | `antiresonance_undamped_hz` | Eq. (2)/(5) with dual numbers (below), exactly the undamped zero; tests hold the implicit-function route on the undamped model to it |
//! | `peak_transmissibility` | interior peak: envelope theorem, `∂\|H\|/∂p` at ω*; a peak at a band end (f_a/4 or f_a) moves with the end |
//! | `resonance_hz` | interior: `dω*/dp = −g_ωp / g_ωω` with g = \|H\|² (second derivatives from the tangent); at a band end: the end's derivative |
//!
//! Rig files (both isolators): every parameter. Generic files: `element.NAME.value` (and
//! `rotor.rpm`). System files: each isolator's antiresonance (its free-free rig of the
//! gearbox and fuselage masses, as `aris tune`) to every parameter, and every per-axis metric
//! to every value the nodal builder reads (gearbox and fuselage masses, the fuselage modes'
//! values, each isolator's, strut's and hinge's values, `zeta_tot` through the file's damping
//! rule with the gearbox mass) and to `rotor.rpm`: [`crate::nodal::NodalSystem::build`] is
//! generic over the scalar, so its dual-number tangent is the model's exactly. The geometry
//! (points, axes, inertia tensors, mode shapes) is no parameter.
//!
//! # Eq. (2)/(5) with dual numbers
//!
//! The assembled model's undamped transmission zero *is* the paper's exact equation, Eq. (2)
//! for the mechanical isolator and Eq. (5) for the hydraulic one (tests/tuning.rs holds them
//! to 1e-9), and it depends only on the isolator's own parameters (at the zero the fuselage
//! side is still, so the rig's and the bodies' values and every damping value drop out: their
//! S is exactly 0). Eq. (2)/(5) are written here generic over [`num_dual::DualNum`] and
//! differentiated in forward mode: exact to rounding, no step size.

use num_dual::{Dual64, DualNum};

use crate::config::{damping_from_ratio, Kind, Model};
use crate::error::{Error, Result};
use crate::frf::C64;
use crate::isolator::{Hydraulic, Isolator, Mechanical};
use crate::metrics::{Metric, MetricOptions};
use crate::nodal::{FUSELAGE_OUTPUTS, HUB_INPUTS};
use crate::params::ParameterSpace;
use crate::rig::{Rig, INPUT, TRANSMISSIBILITY};
use crate::system::LinearModel;
use crate::tangent::{Tangent, TangentModel};
use crate::tuning::tune;

fn compliance<D: DualNum<f64> + Copy>(k: D) -> D {
    if k.re().is_infinite() {
        D::from(0.0)
    } else {
        k.recip()
    }
}

/// The mechanical isolator's parameters as dual numbers.
#[derive(Debug, Clone, Copy)]
#[allow(missing_docs)]
pub struct MechanicalD<D> {
    pub m_d: D,
    pub i_d: D,
    pub r_d: D,
    pub e: D,
    pub k_d: D,
    pub k_f: D,
    pub k_r: D,
    pub k_t: D,
}

/// The hydraulic isolator's parameters as dual numbers.
#[derive(Debug, Clone, Copy)]
#[allow(missing_docs)]
pub struct HydraulicD<D> {
    pub m_d: D,
    pub a_p: D,
    pub a_s: D,
    pub k_d: D,
    pub k_p: D,
    pub k_s: D,
    pub k_z: D,
    pub k_v: D,
}

/// The lowest root of Eq. (2), ω_a in rad/s (as [`Mechanical::eq2_antiresonances`]).
pub fn eq2_lowest<D: DualNum<f64> + Copy>(m: &MechanicalD<D>) -> D {
    let q = m.r_d / m.e;
    let e2 = m.e * m.e;
    let (kts, ids) = (m.k_t * 2.0 / e2, m.i_d / e2);
    let (gf, gr) = (compliance(m.k_f), compliance(m.k_r));
    let k_tot = m.k_d + kts / (kts * (gf + gr) + 1.0);
    let a = -(m.m_d * m.k_d * ids * gf * gr);
    let b = m.m_d * (m.k_d * (kts * gf * gr + (q - 1.0).powi(2) * gr + q * q * gf) + q * (q - 1.0))
        + ids * (m.k_d * (gf + gr) + 1.0);
    let c = -(k_tot * (kts * (gf + gr) + 1.0));
    let disc = b * b - a * c * 4.0;
    let x1 = -(c * 2.0) / (b + disc.sqrt());
    x1.sqrt()
}

/// Eq. (5), ω_a in rad/s (as [`Hydraulic::eq5_antiresonance`]).
pub fn eq5<D: DualNum<f64> + Copy>(h: &HydraulicD<D>) -> D {
    let q = h.a_p / h.a_s;
    let gv = compliance(h.k_v);
    let k_tot = h.k_d + h.k_p + q * q * (h.k_s + h.k_z / (h.k_z * gv + 1.0));
    (k_tot * (h.k_z * gv + 1.0) / (h.m_d * ((h.k_d + h.k_p + h.k_s * q * q) * gv + q * (q - 1.0))))
        .sqrt()
}

/// The dual form of an isolator, with the derivative seed on `key` (if it is one of its
/// parameters), and ω_a by Eq. (2)/(5).
pub fn antiresonance_dual(iso: &Isolator, key: Option<&str>) -> Dual64 {
    let d = |k: &str, v: f64| Dual64::new(v, if key == Some(k) { 1.0 } else { 0.0 });
    match iso {
        Isolator::Mechanical(Mechanical {
            m_d,
            i_d,
            r_d,
            e,
            k_d,
            k_f,
            k_r,
            k_t,
            ..
        }) => eq2_lowest(&MechanicalD {
            m_d: d("m_d", *m_d),
            i_d: d("i_d", *i_d),
            r_d: d("r_d", *r_d),
            e: d("e", *e),
            k_d: d("k_d", *k_d),
            k_f: d("k_f", *k_f),
            k_r: d("k_r", *k_r),
            k_t: d("k_t", *k_t),
        }),
        Isolator::Hydraulic(Hydraulic {
            m_d,
            a_p,
            a_s,
            k_d,
            k_p,
            k_s,
            k_z,
            k_v,
            ..
        }) => eq5(&HydraulicD {
            m_d: d("m_d", *m_d),
            a_p: d("a_p", *a_p),
            a_s: d("a_s", *a_s),
            k_d: d("k_d", *k_d),
            k_p: d("k_p", *k_p),
            k_s: d("k_s", *k_s),
            k_z: d("k_z", *k_z),
            k_v: d("k_v", *k_v),
        }),
    }
}

/// One metric's sensitivities.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Sensitivities {
    /// The metric's name.
    pub metric: String,
    /// Its value at the base design.
    pub value: f64,
    /// (parameter path, S = ∂ln metric/∂ln p), ranked by |S|, largest first.
    pub ranked: Vec<(String, f64)>,
}

/// The exact sensitivities of `metric` to each parameter `parameters` (indices) of the base
/// design, with the default [`MetricOptions`].
pub fn sensitivities(
    space: &ParameterSpace,
    metric: &Metric,
    parameters: &[usize],
) -> Result<Sensitivities> {
    sensitivities_with(space, metric, parameters, &MetricOptions::default())
}

/// [`sensitivities`] with explicit metric options (the rpm band of
/// `worst_isolation_over_rpm`).
pub fn sensitivities_with(
    space: &ParameterSpace,
    metric: &Metric,
    parameters: &[usize],
    options: &MetricOptions,
) -> Result<Sensitivities> {
    let model = space.base();
    let value = crate::metrics::evaluate(model, std::slice::from_ref(metric), options)?[0];
    let zeta_paths: Vec<String> = space
        .parameters()
        .iter()
        .filter(|p| p.path.ends_with(".zeta_tot"))
        .map(|p| p.path.clone())
        .collect();
    let mut ranked = Vec::new();
    for &i in parameters {
        let p = &space.parameters()[i];
        let s = match metric {
            // Eq. (2)/(5)'s own value: S = p ε / ω_a, exact to rounding.
            Metric::Antiresonance {
                isolator,
                damped: false,
            } if !has_stages(model, isolator.as_deref()) => {
                let (w, dw) = undamped_by_equation(model, isolator.as_deref(), &p.path)?;
                p.value * dw / w
            }
            _ => p.value * derivative(model, &zeta_paths, metric, &p.path, value, options)? / value,
        };
        if !s.is_finite() {
            return Err(Error::Untrusted {
                what: format!("the sensitivity of `{}` to `{}`", metric.name(), p.path),
                condition: format!("it evaluated to {s} (metric value {value})"),
            });
        }
        ranked.push((p.path.clone(), s));
    }
    ranked.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()).then(a.0.cmp(&b.0)));
    Ok(Sensitivities {
        metric: metric.name(),
        value,
        ranked,
    })
}

fn seed(path: &str, key: &str) -> f64 {
    if path == key {
        1.0
    } else {
        0.0
    }
}

/// A rig (or a system isolator's free-free rig) as dual numbers seeded on `path`: the rig's
/// keys under `rig_prefix`, the isolator's under `iso_prefix`, `zeta_tot` through the file's
/// damping rule `c_D = 2 ζ √(k_tot M_R)` when the file gives it.
fn dual_rig(
    rig: &Rig<Dual64>,
    iso: &Isolator,
    iso_prefix: &str,
    zeta: Option<f64>,
    path: &str,
) -> Result<Isolator<Dual64>> {
    if let Some(key) = path.strip_prefix(iso_prefix) {
        let known = match iso {
            Isolator::Mechanical(_) => Mechanical::KEYS,
            Isolator::Hydraulic(_) => Hydraulic::KEYS,
        };
        let stage = key
            .strip_prefix("stage.")
            .and_then(|r| r.split_once('.'))
            .is_some_and(|(n, q)| {
                n.parse::<usize>()
                    .is_ok_and(|n| n >= 1 && n <= crate::stage::stages_of(iso).len())
                    && ["m", "k", "c"].contains(&q)
            });
        if !(known.contains(&key) || stage || (key == "zeta_tot" && zeta.is_some())) {
            return Err(refused(
                path,
                "it is not a value of the isolator's element model",
            ));
        }
    }
    let mut d = iso.map(|k, v| Dual64::new(v, seed(path, &format!("{iso_prefix}{k}"))));
    if let Some(z) = zeta {
        let zd = Dual64::new(z, seed(path, &format!("{iso_prefix}zeta_tot")));
        let c = damping_from_ratio(zd, d.k_tot(), rig.m_r);
        match &mut d {
            Isolator::Mechanical(m) => m.c_d = Dual64::new(m.c_d.re, c.eps),
            Isolator::Hydraulic(h) => h.c_d = Dual64::new(h.c_d.re, c.eps),
        }
    }
    Ok(d)
}

fn refused(path: &str, why: &str) -> Error {
    Error::InvalidArgument {
        what: format!("an exact sensitivity to `{path}`"),
        expected: format!("a parameter with an exact derivative: {why} (aris never passes a finite difference off as exact)"),
    }
}

/// The tangents a metric needs along one parameter.
pub struct Tangents {
    /// The design's model.
    pub model: Tangent,
    /// The design's model without damping.
    pub undamped: Tangent,
    /// The isolation-efficiency reference (rigid isolator), if the file has one.
    pub rigid: Option<Tangent>,
    /// Names of the model's inputs and outputs, in the tangent's order.
    pub names: (Vec<String>, Vec<String>),
}

fn pack(model: TangentModel, rigid: Option<TangentModel>, lm: &LinearModel) -> Tangents {
    Tangents {
        model: model.assemble(false),
        undamped: model.assemble(true),
        rigid: rigid.map(|r| r.assemble(false)),
        names: (
            lm.inputs().iter().map(|i| i.name.clone()).collect(),
            lm.outputs().iter().map(|o| o.name.clone()).collect(),
        ),
    }
}

/// The exact tangents of a design's model (and of its rigid reference) along the parameter at
/// `path`. `zeta_paths` lists the file's `…zeta_tot` parameter paths (a system's isolators keep
/// no record of it). `rotor.rpm` moves no matrix: its tangents are constant.
pub fn tangents(model: &Model, zeta_paths: &[String], path: &str) -> Result<Tangents> {
    let constant = |lm: &LinearModel, seeded: &[usize]| TangentModel::constant(lm, seeded);
    match &model.kind {
        _ if path == "rotor.rpm" => {
            let rigid = match &model.kind {
                Kind::Rig(r) => Some(constant(&r.rig.rigid_model()?, &[])),
                Kind::System(s) if !s.fuselage.fixed => Some(constant(&s.rigid_model()?, &[])),
                _ => None,
            };
            Ok(pack(constant(&model.linear, &[]), rigid, &model.linear))
        }
        Kind::Rig(r) => {
            if let Some(key) = path.strip_prefix("rig.") {
                if !Rig::KEYS.contains(&key) {
                    return Err(refused(path, "not a rig value"));
                }
            } else if !path.starts_with("isolator.") {
                return Err(refused(path, "not a value of this rig file"));
            }
            let rig = r
                .rig
                .map(|k, v| Dual64::new(v, seed(path, &format!("rig.{k}"))));
            let iso = dual_rig(&rig, &r.isolator, "isolator.", r.zeta_tot, path)?;
            let mut tm = TangentModel::new();
            rig.build(&mut tm, &iso)?;
            let mut rigid = TangentModel::new();
            rig.build_rigid(&mut rigid)?;
            let _ = zeta_paths;
            Ok(pack(tm, Some(rigid), &model.linear))
        }
        Kind::Generic => {
            let label = path
                .strip_prefix("element.")
                .and_then(|p| p.strip_suffix(".value"))
                .ok_or_else(|| refused(path, "not an element value of this generic file"))?;
            let els = model.linear.elements();
            let j = els
                .iter()
                .position(|e| e.name == format!("{label}.value"))
                .or_else(|| {
                    label
                        .parse::<usize>()
                        .ok()
                        .filter(|&n| n >= 1 && n <= els.len())
                        .map(|n| n - 1)
                })
                .ok_or_else(|| refused(path, "no element of that name"))?;
            Ok(pack(constant(&model.linear, &[j]), None, &model.linear))
        }
        Kind::System(s) => {
            // Every value the nodal builder consumes, seeded on `path` (the geometry is not a
            // parameter); a path it never reads has no tangent here.
            let used = std::cell::Cell::new(false);
            let mut v = s.values_map(|p, x| {
                let e = seed(path, p);
                if e != 0.0 && !(s.fuselage.fixed && p == "fuselage.mass") {
                    used.set(true);
                }
                Dual64::new(x, e)
            });
            // c_D = 2 ζ_tot √(k_tot M_gearbox) where the file gives ζ_tot (as validated).
            for (placed, lv) in s.isolators.iter().zip(v.links.iter_mut()) {
                let prefix = format!("isolator.{}.", placed.name);
                let (crate::nodal::Link::Isolator(iso), crate::nodal::LinkOf::Isolator(d)) =
                    (&placed.link, &mut lv.link)
                else {
                    continue;
                };
                if !zeta_paths.contains(&format!("{prefix}zeta_tot")) {
                    continue;
                }
                let c_d = match iso {
                    Isolator::Mechanical(m) => m.c_d,
                    Isolator::Hydraulic(h) => h.c_d,
                };
                let zeta = c_d / (2.0 * (iso.k_tot() * s.gearbox.body.mass).sqrt());
                let zd = Dual64::new(zeta, seed(path, &format!("{prefix}zeta_tot")));
                if zd.eps != 0.0 {
                    used.set(true);
                }
                let c = damping_from_ratio(zd, d.k_tot(), v.gearbox_mass);
                match d {
                    Isolator::Mechanical(m) => m.c_d = Dual64::new(m.c_d.re, c.eps),
                    Isolator::Hydraulic(h) => h.c_d = Dual64::new(h.c_d.re, c.eps),
                }
            }
            if !used.get() {
                return Err(refused(
                    path,
                    "not a value of this system's model (masses, fuselage modes, isolator, strut and hinge values)",
                ));
            }
            let mut tm = TangentModel::new();
            s.build(&v, &mut tm)?;
            let rigid = if s.fuselage.fixed {
                None
            } else {
                let mut r = TangentModel::new();
                s.build_rigid(&v, &mut r)?;
                Some(r)
            };
            Ok(pack(tm, rigid, &model.linear))
        }
    }
}

/// The tangent of a system isolator's tuning model: its free-free rig between the gearbox and
/// fuselage masses (as [`crate::tuning::tune`]).
fn system_tuning_tangent(
    model: &Model,
    zeta_paths: &[String],
    isolator: &str,
    path: &str,
) -> Result<Tangents> {
    let Kind::System(s) = &model.kind else {
        unreachable!("called for systems")
    };
    let placed = s
        .isolators
        .iter()
        .find(|i| i.name == isolator)
        .ok_or_else(|| refused(path, "no such isolator"))?;
    let crate::nodal::Link::Isolator(iso) = &placed.link else {
        return Err(refused(path, "a strut has no antiresonance"));
    };
    let mg = Dual64::new(s.gearbox.body.mass, seed(path, "gearbox.mass"));
    let mf = if s.fuselage.fixed {
        mg
    } else {
        Dual64::new(s.fuselage.body.mass, seed(path, "fuselage.mass"))
    };
    let free = Rig::free_free(0.0, 0.0).map(|_, v| Dual64::from(v));
    let rig = Rig {
        m_r: mg,
        m_f: mf,
        ..free
    };
    let prefix = format!("isolator.{isolator}.");
    let zeta = if zeta_paths.contains(&format!("{prefix}zeta_tot")) {
        // c_D = 2 ζ √(k_tot M_gearbox): recover ζ from the design's c_D.
        let c_d = match iso {
            Isolator::Mechanical(m) => m.c_d,
            Isolator::Hydraulic(h) => h.c_d,
        };
        Some(c_d / (2.0 * (iso.k_tot() * s.gearbox.body.mass).sqrt()))
    } else {
        None
    };
    let iso_d = if path.starts_with(&prefix) {
        dual_rig(&rig, iso, &prefix, zeta, path)?
    } else {
        // Other parameters do not enter this isolator's tuning model.
        dual_rig(&rig, iso, &prefix, zeta, "")?
    };
    let mut tm = TangentModel::new();
    rig.build(&mut tm, &iso_d)?;
    let f64_rig = Rig::free_free(s.gearbox.body.mass, mf.re);
    let lm = f64_rig.model(iso)?;
    Ok(pack(tm, None, &lm))
}

fn index(names: &[String], name: &str) -> Result<usize> {
    names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| Error::UnknownName {
            what: "channel".into(),
            name: name.into(),
            available: names.join(", "),
        })
}

/// |H| and its total derivative at ω (rad/s) with ∂ω/∂p = `domega`.
fn magnitude(t: &Tangent, o: usize, i: usize, omega: f64, domega: f64) -> Result<(f64, f64)> {
    let d = t.at(C64::new(0.0, omega), o, i)?;
    let h_w = C64::new(0.0, 1.0) * d.h_s;
    let mag = d.h.norm();
    if mag == 0.0 {
        return Err(Error::Untrusted {
            what: "the derivative of |H|".into(),
            condition: format!("|H| = 0 at {} Hz", omega / std::f64::consts::TAU),
        });
    }
    Ok((mag, (d.h.conj() * (d.h_p + h_w * domega)).re / mag))
}

/// Checks a value recomputed on the tangent's bordered system against the engine's.
fn agrees(what: &str, tangent: f64, engine: f64) -> Result<()> {
    if (tangent - engine).abs() <= 1e-7 * engine.abs().max(f64::MIN_POSITIVE) {
        Ok(())
    } else {
        Err(Error::Untrusted {
            what: format!("the exact derivative of {what}"),
            condition: format!("the bordered solve gives {tangent:e}, the engine {engine:e}: the system is too ill-conditioned to trust its derivative"),
        })
    }
}

/// Transmissibility (t, dt) and its rigid reference (r, dr) at ω of a rig or a system axis.
fn t_and_r(
    model: &Model,
    tg: &Tangents,
    axis: Option<usize>,
    omega: f64,
    domega: f64,
) -> Result<((f64, f64), (f64, f64))> {
    let (out, inp) = match axis {
        None => (TRANSMISSIBILITY, INPUT),
        Some(j) => (FUSELAGE_OUTPUTS[j], HUB_INPUTS[j]),
    };
    let (o, i) = (index(&tg.names.1, out)?, index(&tg.names.0, inp)?);
    let t = magnitude(&tg.model, o, i, omega, domega)?;
    let rigid = tg.rigid.as_ref().ok_or_else(|| Error::InvalidArgument {
        what: "an isolation efficiency".into(),
        expected: "a rig file, or a system file with a free fuselage".into(),
    })?;
    let rigid_lm = match &model.kind {
        Kind::Rig(r) => r.rig.rigid_model()?,
        Kind::System(s) => s.rigid_model()?,
        Kind::Generic => unreachable!("no rigid tangent for a generic file"),
    };
    let (ro, ri) = (rigid_lm.output_index(out)?, rigid_lm.input_index(inp)?);
    let r = magnitude(rigid, ro, ri, omega, domega)?;
    Ok((t, r))
}

fn harmonic(model: &Model, multiple: f64, path: &str) -> Result<(f64, f64)> {
    let rotor = model.rotor.as_ref().ok_or_else(|| Error::InvalidArgument {
        what: "a rotor-harmonic metric".into(),
        expected: "a `[rotor]` in the model file".into(),
    })?;
    let omega = std::f64::consts::TAU * multiple * rotor.rpm / 60.0;
    Ok((
        omega,
        if path == "rotor.rpm" {
            omega / rotor.rpm
        } else {
            0.0
        },
    ))
}

/// d|s₀|/2π dp at the lowest zero of the tuning path (implicit function theorem).
fn antiresonance_derivative(tg: &Tangents, undamped: bool, s0: C64) -> Result<f64> {
    let (o, i) = (
        index(&tg.names.1, TRANSMISSIBILITY)?,
        index(&tg.names.0, INPUT)?,
    );
    let t = if undamped { &tg.undamped } else { &tg.model };
    let d = t.at(s0, o, i)?;
    if d.h_s.norm() == 0.0 {
        return Err(Error::Untrusted {
            what: "the antiresonance's derivative".into(),
            condition: "∂H/∂s vanishes at the zero (a multiple zero)".into(),
        });
    }
    let ds = -d.h_p / d.h_s;
    Ok((s0.conj() * ds).re / s0.norm() / std::f64::consts::TAU)
}

/// The lowest zero s₀ (rad/s, complex) of a tuning, damped or not.
fn lowest_zero(model: &Model, isolator: Option<&str>, undamped: bool) -> Result<C64> {
    let t = tune(model, None)?;
    let t = match isolator {
        None => t.first(),
        Some(n) => t.iter().find(|t| t.name == n),
    }
    .ok_or_else(|| Error::NoTuning {
        reason: "the model has no isolator to tune".into(),
    })?;
    let z = if undamped {
        &t.model_undamped
    } else {
        &t.model
    };
    z.lowest().map(|z| z.s).ok_or_else(|| Error::NoTuning {
        reason: format!("the model of `{}` has no antiresonance", t.name),
    })
}

/// The implicit-function-theorem derivative of an antiresonance (Hz per unit of the parameter),
/// on the assembled model (undamped: without its dampers). Public so tests can hold it
/// against Eq. (2)/(5) and central differences.
pub fn antiresonance_by_implicit_function(
    model: &Model,
    zeta_paths: &[String],
    isolator: Option<&str>,
    undamped: bool,
    path: &str,
) -> Result<f64> {
    let s0 = lowest_zero(model, isolator, undamped)?;
    let tg = match (&model.kind, isolator) {
        (Kind::System(_), Some(n)) => system_tuning_tangent(model, zeta_paths, n, path)?,
        _ => tangents(model, zeta_paths, path)?,
    };
    antiresonance_derivative(&tg, undamped, s0)
}

/// d(metric)/dp at the design, exactly.
fn derivative(
    model: &Model,
    zeta_paths: &[String],
    metric: &Metric,
    path: &str,
    value: f64,
    options: &MetricOptions,
) -> Result<f64> {
    match metric {
        Metric::Antiresonance {
            isolator,
            damped: false,
        } => {
            if has_stages(model, isolator.as_deref()) {
                // Eq. (2)/(5) describe the isolator without its stages: with stages the zero
                // moves with the stages' values too, so differentiate the model's own zero.
                return antiresonance_by_implicit_function(
                    model,
                    zeta_paths,
                    isolator.as_deref(),
                    true,
                    path,
                );
            }
            let (w, dw) = undamped_by_equation(model, isolator.as_deref(), path)?;
            Ok(dw / w * value)
        }
        Metric::Antiresonance {
            isolator,
            damped: true,
        } => {
            antiresonance_by_implicit_function(model, zeta_paths, isolator.as_deref(), false, path)
        }
        _ => {
            let tg = tangents(model, zeta_paths, path)?;
            at_frequency(model, zeta_paths, &tg, metric, path, value, options)
        }
    }
}

/// Whether the metric's isolator carries spring–mass stages (two-frequency isolation).
fn has_stages(model: &Model, isolator: Option<&str>) -> bool {
    !crate::stage::stages_of(metric_isolator(model, isolator).0).is_empty()
}

/// The isolator an antiresonance metric names, and the path prefix of its parameters.
fn metric_isolator<'m>(model: &'m Model, isolator: Option<&str>) -> (&'m Isolator, String) {
    match (&model.kind, isolator) {
        (Kind::Rig(r), None) => (&r.isolator, "isolator.".into()),
        (Kind::System(s), Some(name)) => {
            let placed = s
                .isolators
                .iter()
                .find(|i| i.name == name)
                .expect("validated by Metric::parse");
            match &placed.link {
                crate::nodal::Link::Isolator(i) => (i, format!("isolator.{name}.")),
                crate::nodal::Link::Strut { .. } => unreachable!("validated by Metric::parse"),
            }
        }
        _ => unreachable!("validated by Metric::parse"),
    }
}

/// The undamped antiresonance by Eq. (2)/(5) with dual numbers: (ω_a, ∂ω_a/∂p), rad/s.
fn undamped_by_equation(model: &Model, isolator: Option<&str>, path: &str) -> Result<(f64, f64)> {
    let (iso, prefix) = metric_isolator(model, isolator);
    let f0 = antiresonance_dual(iso, None).re;
    if !(f0.is_finite() && f0 > 0.0) {
        return Err(Error::NoTuning {
            reason: "Eq. (2)/(5) gives no positive antiresonance at the base design".into(),
        });
    }
    let key = path.strip_prefix(&prefix).filter(|k| !k.contains('.'));
    Ok(match key {
        // Damping does not move the undamped zero.
        Some(k) if !k.starts_with('c') && k != "zeta_tot" => {
            let d = antiresonance_dual(iso, Some(k));
            (d.re, d.eps)
        }
        _ => (f0, 0.0),
    })
}

#[allow(clippy::too_many_arguments)]
fn at_frequency(
    model: &Model,
    zeta_paths: &[String],
    tg: &Tangents,
    metric: &Metric,
    path: &str,
    value: f64,
    options: &MetricOptions,
) -> Result<f64> {
    let name = metric.name();
    Ok(match metric {
        Metric::Antiresonance { .. } => unreachable!("handled by the caller"),
        Metric::Transmissibility { axis, multiple } => {
            let (w, dw) = harmonic(model, *multiple as f64, path)?;
            let ((t, dt), _) = t_and_r(model, tg, *axis, w, dw)?;
            agrees(&name, t, value)?;
            dt
        }
        Metric::IsolationEfficiency { axis, multiple } => {
            let (w, dw) = harmonic(model, *multiple as f64, path)?;
            let ((t, dt), (r, dr)) = t_and_r(model, tg, *axis, w, dw)?;
            agrees(&name, 1.0 - t / r, value)?;
            -(dt * r - t * dr) / (r * r)
        }
        Metric::WorstIsolationOverRpm { axis } => {
            let rotor = model.rotor.as_ref().expect("validated by Metric::parse");
            let (lo, hi) = options.rpm_band;
            let n = options.rpm_points.max(2);
            let fractions: Vec<f64> = (0..n)
                .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
                .collect();
            let rpms: Vec<f64> = fractions.iter().map(|x| rotor.rpm * x).collect();
            let eta = crate::metrics::isolation_over_rpm(model, *axis, &rpms)?;
            let k = (0..n)
                .min_by(|&a, &b| eta[a].total_cmp(&eta[b]))
                .expect("n >= 2");
            let (w, dw) = harmonic(model, rotor.blades as f64 * fractions[k], path)?;
            let ((t, dt), (r, dr)) = t_and_r(model, tg, *axis, w, dw)?;
            agrees(&name, 1.0 - t / r, value)?;
            -(dt * r - t * dr) / (r * r)
        }
        Metric::StrokeMmPerKn | Metric::PressureBarPerKn => {
            let (ch, scale) = if *metric == Metric::StrokeMmPerKn {
                ("dz", 1e6)
            } else {
                ("delta_p", 1e-2)
            };
            let rotor = model.rotor.as_ref().expect("validated by Metric::parse");
            let (w, dw) = harmonic(model, rotor.blades as f64, path)?;
            let (o, i) = (index(&tg.names.1, ch)?, index(&tg.names.0, INPUT)?);
            let (h, dh) = magnitude(&tg.model, o, i, w, dw)?;
            agrees(&name, scale * h, value)?;
            scale * dh
        }
        Metric::Frf {
            output,
            frequency_hz,
            ..
        } => {
            let input = model.rotor.as_ref().map_or(0, |r| r.input);
            let (o, i) = (
                index(&tg.names.1, &model.linear.outputs()[*output].name)?,
                index(&tg.names.0, &model.linear.inputs()[input].name)?,
            );
            let (h, dh) = magnitude(&tg.model, o, i, std::f64::consts::TAU * frequency_hz, 0.0)?;
            agrees(&name, h, value)?;
            dh
        }
        Metric::ResonanceHz { axis } | Metric::PeakTransmissibility { axis } => {
            let (o, i) = match axis {
                None => (TRANSMISSIBILITY, INPUT),
                Some(j) => (FUSELAGE_OUTPUTS[*j], HUB_INPUTS[*j]),
            };
            let fa = lowest_zero(model, None, false)?.norm() / std::f64::consts::TAU;
            let dfa = match &model.kind {
                Kind::System(s) => {
                    let first = s
                        .isolators
                        .iter()
                        .find(|i| matches!(i.link, crate::nodal::Link::Isolator(_)))
                        .map(|i| i.name.clone());
                    antiresonance_by_implicit_function(
                        model,
                        zeta_paths,
                        first.as_deref(),
                        false,
                        path,
                    )?
                }
                _ => antiresonance_by_implicit_function(model, zeta_paths, None, false, path)?,
            };
            let lm = &model.linear;
            let (lo, hi) = (0.25 * fa, fa);
            let (f, v) = crate::frf::peak(lm, lm.output_index(o)?, lm.input_index(i)?, lo, hi)?;
            let (oi, ii) = (index(&tg.names.1, o)?, index(&tg.names.0, i)?);
            let w = std::f64::consts::TAU * f;
            let d = tg.model.at(C64::new(0.0, w), oi, ii)?;
            agrees(&format!("{name} (|H| at the peak)"), d.h.norm(), v)?;
            let iu = C64::new(0.0, 1.0);
            let (h_w, h_ww, h_wp) = (iu * d.h_s, -d.h_ss, iu * d.h_sp);
            // Band end within the peak search's tolerance (1e-9 relative): the peak moves
            // with the end.
            let end = if (f - lo).abs() <= 1e-7 * f {
                Some(0.25)
            } else if (hi - f).abs() <= 1e-7 * f {
                Some(1.0)
            } else {
                None
            };
            let dw = match end {
                Some(c) => std::f64::consts::TAU * c * dfa,
                None => {
                    let g_ww = 2.0 * (h_w.conj() * h_w + d.h.conj() * h_ww).re;
                    let g_wp = 2.0 * (d.h_p.conj() * h_w + d.h.conj() * h_wp).re;
                    if g_ww.is_nan() || g_ww >= 0.0 {
                        return Err(Error::Untrusted {
                            what: format!("the derivative of `{name}`"),
                            condition: format!(
                                "|H|² is not at a strict maximum at {f} Hz (∂²|H|²/∂ω² = {g_ww:e})"
                            ),
                        });
                    }
                    -g_wp / g_ww
                }
            };
            if matches!(metric, Metric::ResonanceHz { .. }) {
                agrees(&name, f, value)?;
                dw / std::f64::consts::TAU
            } else {
                let mag = d.h.norm();
                (d.h.conj() * (d.h_p + h_w * dw)).re / mag
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generic_forms_equal_isolator_rs_at_f64() {
        let h = Hydraulic {
            m_d: 1.27,
            a_p: 7.3e-3,
            a_s: 1e-3,
            k_d: 1.55e6,
            c_d: 0.0,
            k_p: 10.0,
            k_s: 2e3,
            c_s: 0.0,
            k_z: 800.0,
            c_z: 0.0,
            k_v: 5e7,
            c_v: 0.0,
            stages: vec![],
        };
        let w = antiresonance_dual(&Isolator::Hydraulic(h.clone()), None).re;
        assert!((w / h.eq5_antiresonance() - 1.0).abs() < 1e-15);
        let m = Mechanical {
            m_d: 2.0,
            i_d: 0.03,
            r_d: 0.576,
            e: 0.06,
            k_d: 6.13e6,
            c_d: 0.0,
            k_f: 2e8,
            c_f: 0.0,
            k_r: f64::INFINITY,
            c_r: 0.0,
            k_t: 300.0,
            c_t: 0.0,
            stages: vec![],
        };
        let w = antiresonance_dual(&Isolator::Mechanical(m.clone()), None).re;
        assert!((w / m.eq2_antiresonances().unwrap()[0] - 1.0).abs() < 1e-15);
    }
}
