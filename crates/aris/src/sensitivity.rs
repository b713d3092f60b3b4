//! Exact normalised sensitivities S = ∂ln(metric)/∂ln(p) (% per %).
//!
//! Today's exact path covers the undamped antiresonance (`antiresonance_undamped_hz`, per
//! isolator for a system): the assembled model's undamped transmission zero *is* the paper's
//! exact equation, Eq. (2) for the mechanical isolator and Eq. (5) for the hydraulic one
//! (tests/tuning.rs holds them to 1e-9, tests/study.rs across sweeps), and it depends only on
//! the isolator's own parameters (at the zero the fuselage side is still, so the rig's and the
//! bodies' values and every damping value drop out: their S is exactly 0). Eq. (2)/(5) are
//! written here once more, generic over [`num_dual::DualNum`], and differentiated with dual
//! numbers (forward mode, one pass per parameter): exact to rounding, no step size. The
//! generic forms are tested against `isolator.rs` at `f64` to 1e-15.
//!
//! Other metrics have no exact derivative yet (an adjoint on the dynamic stiffness needs the
//! element values' derivatives through the file's builders): asking for one is an error that
//! says so, never a finite difference passed off as exact.

use num_dual::{Dual64, DualNum};

use crate::config::Kind;
use crate::error::{Error, Result};
use crate::isolator::{Hydraulic, Isolator, Mechanical};
use crate::metrics::Metric;
use crate::params::ParameterSpace;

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
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivities {
    /// The metric's name.
    pub metric: String,
    /// Its value at the base design.
    pub value: f64,
    /// (parameter path, S = ∂ln metric/∂ln p), ranked by |S|, largest first.
    pub ranked: Vec<(String, f64)>,
}

/// The exact sensitivities of `metric` to each parameter `parameters` (indices) of the base
/// design.
pub fn sensitivities(
    space: &ParameterSpace,
    metric: &Metric,
    parameters: &[usize],
) -> Result<Sensitivities> {
    let Metric::Antiresonance {
        isolator,
        damped: false,
    } = metric
    else {
        return Err(Error::InvalidArgument {
            what: format!("an exact sensitivity of `{}`", metric.name()),
            expected: "antiresonance_undamped_hz (per isolator for a system): the only metric with an exact derivative so far (Eq. 2 / 5 with dual numbers); others would need finite differences, which aris does not pass off as exact".into(),
        });
    };
    let base = space.base();
    // The isolator, and the path prefix of its parameters.
    let (iso, prefix): (&Isolator, String) = match (&base.kind, isolator) {
        (Kind::Rig(r), None) => (&r.isolator, "isolator.".into()),
        (Kind::System(s), Some(name)) => {
            let placed = s
                .isolators
                .iter()
                .find(|i| &i.name == name)
                .expect("validated by Metric::parse");
            match &placed.link {
                crate::nodal::Link::Isolator(i) => (i, format!("isolator.{name}.")),
                crate::nodal::Link::Strut { .. } => unreachable!("validated by Metric::parse"),
            }
        }
        _ => unreachable!("validated by Metric::parse"),
    };
    let f0 = antiresonance_dual(iso, None).re;
    if !(f0.is_finite() && f0 > 0.0) {
        return Err(Error::NoTuning {
            reason: "Eq. (2)/(5) gives no positive antiresonance at the base design".into(),
        });
    }
    let mut ranked = Vec::new();
    for &i in parameters {
        let p = &space.parameters()[i];
        let key = p.path.strip_prefix(&prefix).filter(|k| !k.contains('.'));
        let s = match key {
            // Damping does not move the undamped zero.
            Some(k) if !k.starts_with('c') && k != "zeta_tot" => {
                let d = antiresonance_dual(iso, Some(k));
                p.value * d.eps / d.re
            }
            _ => 0.0,
        };
        if !s.is_finite() {
            return Err(Error::Untrusted {
                what: format!("the sensitivity to `{}`", p.path),
                condition: format!("it evaluated to {s}"),
            });
        }
        ranked.push((p.path.clone(), s));
    }
    ranked.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()).then(a.0.cmp(&b.0)));
    Ok(Sensitivities {
        metric: metric.name(),
        value: f0 / std::f64::consts::TAU,
        ranked,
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
