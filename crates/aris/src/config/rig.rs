//! The rig file: `[rig]` and one `[isolator]` (`type = "mechanical" | "hydraulic"`), the
//! paper's uniaxial test rig, validated into a [`RigModel`]. `[[isolator]]` (an array) is
//! accepted by the parser so that a rig file and a system file read their isolators alike; a
//! rig takes exactly one. Uses [`super::common`] and [`super::isolator_table`].

use serde::Deserialize;
use toml::Spanned;

use super::common::{OneOrMany, Range_, Table, P};
use super::isolator_table::{isolator, system_key_span, RawIsolator, SYSTEM_ONLY};
use crate::error::{Error, Result};
use crate::isolator::Isolator;
use crate::rig::Rig;

/// `[rig]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawRig {
    pub m_r: P,
    pub m_f: P,
    pub k_air: P,
    pub c_air: P,
    pub k_leaf_r: P,
    pub c_leaf_r: P,
    pub k_leaf_f: P,
    pub c_leaf_f: P,
}

/// The paper's test rig with one isolator.
#[derive(Debug, Clone, PartialEq)]
pub struct RigModel {
    /// The rig.
    pub rig: Rig,
    /// The isolator.
    pub isolator: Isolator,
    /// Whether c_D was derived from `zeta_tot` (c_D = 2 ζ_tot √(k_tot M_R)).
    pub zeta_tot: Option<f64>,
}

/// Validates a rig file's `[rig]` and `[isolator]` tables.
pub(crate) fn rig_model(
    rig: Option<Spanned<RawRig>>,
    isolators: Option<Spanned<OneOrMany<RawIsolator>>>,
) -> Result<RigModel> {
    let rig_raw = rig.ok_or_else(|| Error::MissingParameter {
        key: "rig".into(),
        expected: "a `[rig]` table with at least m_r and m_f (kg)".into(),
        span: isolators.as_ref().map(|i| i.span()),
    })?;
    let iso_raw = isolators.ok_or_else(|| Error::MissingParameter {
        key: "isolator".into(),
        expected: "an `[isolator]` table with `type = \"mechanical\"` or `\"hydraulic\"`".into(),
        span: Some(rig_raw.span()),
    })?;
    let iso_span = iso_raw.span();
    let iso = match iso_raw.into_inner() {
        OneOrMany::One(i) => Spanned::new(iso_span.clone(), i),
        OneOrMany::Many(mut v) => {
            if v.len() != 1 {
                return Err(Error::InvalidModel {
                    message: format!(
                        "the uniaxial rig takes exactly one isolator, this file gives {}",
                        v.len()
                    ),
                    span: Some(iso_span),
                });
            }
            v.remove(0)
        }
    };
    let t = Table {
        name: "rig",
        span: rig_raw.span(),
    };
    let r = rig_raw.get_ref();
    use Range_::*;
    let rig = Rig {
        m_r: t.get(
            "m_r",
            &r.m_r,
            Positive,
            None,
            "the rotor-transmission mass M_R (kg)",
        )?,
        m_f: t.get("m_f", &r.m_f, Positive, None, "the fuselage mass M_F (kg)")?,
        k_air: t.get(
            "k_air",
            &r.k_air,
            NonNegative,
            Some(0.0),
            "the air-spring stiffness (N/m)",
        )?,
        c_air: t.get(
            "c_air",
            &r.c_air,
            NonNegative,
            Some(0.0),
            "the air-spring damping (N s/m)",
        )?,
        k_leaf_r: t.get(
            "k_leaf_r",
            &r.k_leaf_r,
            NonNegative,
            Some(0.0),
            "the leaf-spring stiffness at M_R (N/m)",
        )?,
        c_leaf_r: t.get(
            "c_leaf_r",
            &r.c_leaf_r,
            NonNegative,
            Some(0.0),
            "the leaf-spring damping at M_R (N s/m)",
        )?,
        k_leaf_f: t.get(
            "k_leaf_f",
            &r.k_leaf_f,
            NonNegative,
            Some(0.0),
            "the leaf-spring stiffness at M_F (N/m)",
        )?,
        c_leaf_f: t.get(
            "c_leaf_f",
            &r.c_leaf_f,
            NonNegative,
            Some(0.0),
            "the leaf-spring damping at M_F (N s/m)",
        )?,
    };
    for k in SYSTEM_ONLY {
        if let Some(span) = system_key_span(iso.get_ref(), k) {
            return Err(Error::InvalidModel {
                message: format!("`isolator.{k}` belongs to a system file (with `[gearbox]` and `[fuselage]`); the uniaxial rig places its one isolator itself"),
                span: Some(span),
            });
        }
    }
    let (isolator, zeta) = isolator(&iso, rig.m_r, "isolator")?;
    Ok(RigModel {
        rig,
        isolator,
        zeta_tot: zeta,
    })
}
