//! The `[isolator]` table, shared by rig files and system files: the keys of both types
//! (mechanical, hydraulic) and their stages, validated into an [`Isolator`]. Uses only
//! [`super::common`].

use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

use super::common::{invalid, Range_, Table, P};
use crate::error::{Error, Result};
use crate::isolator::{Hydraulic, Isolator, Mechanical};

/// `[isolator]` as written: the keys of both types; validation rejects those that do not
/// belong to the chosen `type`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawIsolator {
    #[serde(rename = "type")]
    pub kind: Option<Spanned<String>>,
    pub m_d: P,
    pub i_d: P,
    pub r_d: P,
    pub e: P,
    pub a_p: P,
    pub a_s: P,
    pub k_d: P,
    pub c_d: P,
    pub zeta_tot: P,
    pub k_f: P,
    pub c_f: P,
    pub k_r: P,
    pub c_r: P,
    pub k_t: P,
    pub c_t: P,
    pub k_p: P,
    pub k_s: P,
    pub c_s: P,
    pub k_z: P,
    pub c_z: P,
    pub k_v: P,
    pub c_v: P,
    // System files only:
    pub name: Option<Spanned<String>>,
    pub gearbox_point: Option<Spanned<toml::Value>>,
    pub fuselage_point: Option<Spanned<toml::Value>>,
    pub axis: Option<Spanned<toml::Value>>,
    pub hinge_lateral_stiffness: P,
    pub hinge_bending_stiffness: P,
    pub k: P,
    pub c: P,
    /// `[[isolator.stage]]` (or `stages = [{ m = .., k = .., c = .. }]`): spring–mass stages
    /// on the pendulum mass (see [`crate::stage`]).
    #[serde(alias = "stages")]
    pub stage: Option<Spanned<Vec<Spanned<RawStage>>>>,
}

/// One `[[isolator.stage]]`: mass `m` (kg), spring `k` (N/m) and damper `c` (N s/m, default 0)
/// to the pendulum mass.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawStage {
    pub m: P,
    pub k: P,
    pub c: P,
}

/// Validates an isolator's stages; `table` is the isolator's name in messages.
fn stages(i: &RawIsolator, table: &str) -> Result<Vec<crate::stage::Stage>> {
    let Some(list) = &i.stage else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for (j, raw) in list.get_ref().iter().enumerate() {
        let name = format!("{table}.stage.{}", j + 1);
        let t = Table {
            name: &name,
            span: raw.span(),
        };
        let r = raw.get_ref();
        use Range_::*;
        out.push(crate::stage::Stage {
            m: t.get("m", &r.m, Positive, None, "the stage mass m (kg)")?,
            k: t.get("k", &r.k, Positive, None, "the stage stiffness k (N/m)")?,
            c: t.get(
                "c",
                &r.c,
                NonNegative,
                Some(0.0),
                "the stage damping c (N s/m)",
            )?,
        });
    }
    Ok(out)
}

const MECH_ONLY: &[&str] = &["i_d", "r_d", "e", "k_f", "c_f", "k_r", "c_r", "k_t", "c_t"];
const HYD_ONLY: &[&str] = &[
    "a_p", "a_s", "k_p", "k_s", "c_s", "k_z", "c_z", "k_v", "c_v",
];

/// Keys that only a system file's isolators take.
pub(crate) const SYSTEM_ONLY: &[&str] = &[
    "name",
    "gearbox_point",
    "fuselage_point",
    "axis",
    "hinge_lateral_stiffness",
    "hinge_bending_stiffness",
    "k",
    "c",
];

pub(crate) fn system_key_span(i: &RawIsolator, k: &str) -> Option<Range<usize>> {
    match k {
        "name" => i.name.as_ref().map(|v| v.span()),
        "gearbox_point" => i.gearbox_point.as_ref().map(|v| v.span()),
        "fuselage_point" => i.fuselage_point.as_ref().map(|v| v.span()),
        "axis" => i.axis.as_ref().map(|v| v.span()),
        "hinge_lateral_stiffness" => i.hinge_lateral_stiffness.as_ref().map(|v| v.span()),
        "hinge_bending_stiffness" => i.hinge_bending_stiffness.as_ref().map(|v| v.span()),
        "k" => i.k.as_ref().map(|v| v.span()),
        _ => i.c.as_ref().map(|v| v.span()),
    }
}

/// Validates one isolator table; `table` is its name in messages (`isolator` in a rig file,
/// `isolator.front_left` in a system file).
pub(crate) fn isolator(
    raw: &Spanned<RawIsolator>,
    m_r: f64,
    table: &str,
) -> Result<(Isolator, Option<f64>)> {
    let t = Table {
        name: table,
        span: raw.span(),
    };
    let i = raw.get_ref();
    let kind = i.kind.as_ref().ok_or_else(|| Error::MissingParameter {
        key: format!("{table}.type"),
        expected: "\"mechanical\" or \"hydraulic\"".into(),
        span: Some(raw.span()),
    })?;
    let present = |k: &str| -> Option<Range<usize>> {
        let p = match k {
            "i_d" => &i.i_d,
            "r_d" => &i.r_d,
            "e" => &i.e,
            "k_f" => &i.k_f,
            "c_f" => &i.c_f,
            "k_r" => &i.k_r,
            "c_r" => &i.c_r,
            "k_t" => &i.k_t,
            "c_t" => &i.c_t,
            "a_p" => &i.a_p,
            "a_s" => &i.a_s,
            "k_p" => &i.k_p,
            "k_s" => &i.k_s,
            "c_s" => &i.c_s,
            "k_z" => &i.k_z,
            "c_z" => &i.c_z,
            "k_v" => &i.k_v,
            _ => &i.c_v,
        };
        p.as_ref().map(|v| v.span())
    };
    let foreign = |keys: &[&str], ty: &str| -> Result<()> {
        for k in keys {
            if let Some(span) = present(k) {
                return Err(Error::InvalidModel {
                    message: format!("`{table}.{k}` is not a parameter of a {ty} isolator"),
                    span: Some(span),
                });
            }
        }
        Ok(())
    };
    if i.c_d.is_some() && i.zeta_tot.is_some() {
        return Err(Error::InvalidModel {
            message: "give either `isolator.c_d` or `isolator.zeta_tot`, not both".into(),
            span: i.zeta_tot.as_ref().map(|z| z.span()),
        });
    }
    use Range_::*;
    let m_d = t.get("m_d", &i.m_d, Positive, None, "the pendulum mass M_D (kg)")?;
    let k_d = t.get(
        "k_d",
        &i.k_d,
        NonNegative,
        None,
        "the isolator spring stiffness k_D (N/m)",
    )?;
    let c_d = t.get(
        "c_d",
        &i.c_d,
        NonNegative,
        Some(0.0),
        "the isolator spring damping c_D (N s/m)",
    )?;
    let zeta = match &i.zeta_tot {
        Some(z) => {
            let v = z.get_ref().0;
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(invalid(
                    &format!("{table}.zeta_tot"),
                    z,
                    "the damping ratio ζ_tot must be in [0, 1)",
                ));
            }
            Some(v)
        }
        None => None,
    };
    let mut iso = match kind.get_ref().as_str() {
        "mechanical" => {
            foreign(HYD_ONLY, "mechanical")?;
            let m = Mechanical {
                m_d,
                i_d: t.get(
                    "i_d",
                    &i.i_d,
                    NonNegative,
                    Some(0.0),
                    "the bar inertia I_D (kg m²)",
                )?,
                r_d: t.get(
                    "r_d",
                    &i.r_d,
                    Positive,
                    None,
                    "the pendulum bar length R_D (m)",
                )?,
                e: t.get("e", &i.e, Positive, None, "the bearing distance e (m)")?,
                k_d,
                c_d,
                k_f: t.get(
                    "k_f",
                    &i.k_f,
                    PositiveOrInf,
                    None,
                    "the fuselage-side bearing stiffness k_F (N/m)",
                )?,
                c_f: t.get(
                    "c_f",
                    &i.c_f,
                    NonNegative,
                    Some(0.0),
                    "the fuselage-side bearing damping c_F (N s/m)",
                )?,
                k_r: t.get(
                    "k_r",
                    &i.k_r,
                    PositiveOrInf,
                    None,
                    "the gearbox-side bearing stiffness k_R (N/m)",
                )?,
                c_r: t.get(
                    "c_r",
                    &i.c_r,
                    NonNegative,
                    Some(0.0),
                    "the gearbox-side bearing damping c_R (N s/m)",
                )?,
                k_t: t.get(
                    "k_t",
                    &i.k_t,
                    NonNegative,
                    Some(0.0),
                    "the bearing torsional stiffness k_T (N m/rad)",
                )?,
                c_t: t.get(
                    "c_t",
                    &i.c_t,
                    NonNegative,
                    Some(0.0),
                    "the bearing torsional damping c_T (N m s/rad)",
                )?,
                stages: stages(i, table)?,
            };
            let q = m.lever_ratio();
            if q <= 1.0 {
                return Err(Error::CannotTune {
                    key: format!("{table}.r_d / {table}.e"),
                    ratio: q,
                    span: i.r_d.as_ref().map(|v| v.span()),
                });
            }
            Isolator::Mechanical(m)
        }
        "hydraulic" => {
            foreign(MECH_ONLY, "hydraulic")?;
            let h = Hydraulic {
                m_d,
                a_p: t.get(
                    "a_p",
                    &i.a_p,
                    Positive,
                    None,
                    "the primary bellows area A_p (m²)",
                )?,
                a_s: t.get(
                    "a_s",
                    &i.a_s,
                    Positive,
                    None,
                    "the secondary bellows area A_s (m²)",
                )?,
                k_d,
                c_d,
                k_p: t.get(
                    "k_p",
                    &i.k_p,
                    NonNegative,
                    Some(0.0),
                    "the primary bellows stiffness k_p (N/m)",
                )?,
                k_s: t.get(
                    "k_s",
                    &i.k_s,
                    NonNegative,
                    Some(0.0),
                    "the secondary bellows stiffness k_s (N/m)",
                )?,
                c_s: t.get(
                    "c_s",
                    &i.c_s,
                    NonNegative,
                    Some(0.0),
                    "the secondary bellows damping c_s (N s/m)",
                )?,
                k_z: t.get(
                    "k_z",
                    &i.k_z,
                    NonNegative,
                    Some(0.0),
                    "the additional spring stiffness k_z (N/m)",
                )?,
                c_z: t.get(
                    "c_z",
                    &i.c_z,
                    NonNegative,
                    Some(0.0),
                    "the additional spring damping c_z (N s/m)",
                )?,
                k_v: t.get(
                    "k_v",
                    &i.k_v,
                    PositiveOrInf,
                    None,
                    "the volume stiffness k_v (N/m)",
                )?,
                c_v: t.get(
                    "c_v",
                    &i.c_v,
                    NonNegative,
                    Some(0.0),
                    "the volume damping c_v (N s/m)",
                )?,
                stages: stages(i, table)?,
            };
            let q = h.area_ratio();
            if q <= 1.0 {
                return Err(Error::CannotTune {
                    key: format!("{table}.a_p / {table}.a_s"),
                    ratio: q,
                    span: i.a_p.as_ref().map(|v| v.span()),
                });
            }
            Isolator::Hydraulic(h)
        }
        other => {
            return Err(Error::InvalidModel {
                message: format!(
                    "unknown isolator type `{other}`: expected \"mechanical\" or \"hydraulic\""
                ),
                span: Some(kind.span()),
            })
        }
    };
    if let Some(z) = zeta {
        let c = damping_from_ratio(z, iso.k_tot(), m_r);
        match &mut iso {
            Isolator::Mechanical(m) => m.c_d = c,
            Isolator::Hydraulic(h) => h.c_d = c,
        }
    }
    Ok((iso, zeta))
}

/// The isolator spring's damping from `zeta_tot`: `c_D = 2 ζ_tot √(k_tot M_R)`, N·s/m (generic
/// so that [`crate::tangent`] differentiates the same formula).
pub fn damping_from_ratio<T: crate::tangent::Scalar>(zeta: T, k_tot: T, m_r: T) -> T {
    zeta * 2.0 * (k_tot * m_r).sqrt()
}
