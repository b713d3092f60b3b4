//! The generic file: `[model] coordinates = [...]`, `[[element]]`, `[[input]]`, `[[output]]`
//! and `[matrices]` blocks: any lumped model, validated into its [`LinearModel`]. Uses only
//! [`super::common`] (and [`crate::matrices`] for the blocks).

use std::collections::BTreeMap;
use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

use super::common::{Number, OneOrMany, PhysicalRange, Resolver};
use crate::error::{Error, Result};
use crate::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};

/// `[model]` of a generic file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawModel {
    /// Coordinate names.
    pub coordinates: Spanned<Vec<Spanned<String>>>,
}

/// `[[element]]` of a generic file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawElement {
    /// Optional name for messages.
    pub name: Option<String>,
    /// "mass" | "inertia" | "spring" | "damper".
    pub kind: Spanned<String>,
    /// The value (kg, N/m, N·s/m); `"inf"` for a rigid spring.
    pub value: Spanned<Number>,
    /// Coefficients by coordinate name.
    pub on: Spanned<BTreeMap<String, Spanned<f64>>>,
}

/// `[[input]]` of a generic file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInput {
    /// Its name.
    pub name: Spanned<String>,
    /// Coefficients by coordinate name.
    pub on: Spanned<BTreeMap<String, Spanned<f64>>>,
}

/// `[[output]]` of a generic file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    /// Its name.
    pub name: Spanned<String>,
    /// "displacement" | "velocity" | "acceleration" | "force".
    pub quantity: Spanned<String>,
    /// Coefficients by coordinate name (for a motion).
    pub on: Option<Spanned<BTreeMap<String, Spanned<f64>>>>,
    /// The element whose force is observed (for `quantity = "force"`).
    pub element: Option<Spanned<String>>,
}

/// The tables of a generic file, as written.
pub(crate) struct GenericTables {
    pub(crate) model: Option<Spanned<RawModel>>,
    pub(crate) matrices: Option<Spanned<OneOrMany<crate::matrices::RawMatrices>>>,
    pub(crate) element: Option<Vec<Spanned<RawElement>>>,
    pub(crate) input: Option<Vec<Spanned<RawInput>>>,
    pub(crate) output: Option<Vec<Spanned<RawOutput>>>,
}

/// Smallest nonzero magnitude of a combination coefficient in a generic file.
pub const MIN_COEFFICIENT: f64 = 1e-9;
/// Largest magnitude of a combination coefficient in a generic file.
pub const MAX_COEFFICIENT: f64 = 1e9;

fn combination(
    coords: &BTreeMap<String, usize>,
    on: &Spanned<BTreeMap<String, Spanned<f64>>>,
    what: &str,
) -> Result<Vec<(usize, f64)>> {
    let mut out = Vec::new();
    for (name, coef) in on.get_ref() {
        let Some(&i) = coords.get(name) else {
            return Err(Error::InvalidModel {
                message: format!(
                    "{what} acts on `{name}`, which is not a coordinate; coordinates: {}",
                    coords.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
                span: Some(on.span()),
            });
        };
        let c = *coef.get_ref();
        if !(c.is_finite() && (c == 0.0 || (MIN_COEFFICIENT..=MAX_COEFFICIENT).contains(&c.abs())))
        {
            return Err(Error::InvalidParameter {
                key: format!("{what}.on.{name}"),
                value: c,
                expected: format!(
                    "a coefficient must be 0 or between {MIN_COEFFICIENT:e} and {MAX_COEFFICIENT:e} \
                     in magnitude (lever ratios, lengths and area ratios of real mechanisms)"
                ),
                span: Some(coef.span()),
            });
        }
        out.push((i, c));
    }
    if out.iter().all(|&(_, c)| c == 0.0) {
        return Err(Error::InvalidModel {
            message: format!("{what} acts on no coordinate: give `on = {{ name = coefficient, ... }}` with a nonzero coefficient"),
            span: Some(on.span()),
        });
    }
    Ok(out)
}

/// Attaches a span to a library error raised while adding an element.
fn at(e: Error, span: Range<usize>) -> Error {
    match e {
        Error::InvalidParameter {
            key,
            value,
            expected,
            span: None,
        } => Error::InvalidParameter {
            key,
            value,
            expected,
            span: Some(span),
        },
        Error::InvalidModel {
            message,
            span: None,
        } => Error::InvalidModel {
            message,
            span: Some(span),
        },
        other => other,
    }
}

/// The `[matrices]` blocks of a generic file with their labels (`matrices`, or `matrices[2]`
/// for the second `[[matrices]]`) and spans.
fn matrix_blocks(
    matrices: Option<&Spanned<OneOrMany<crate::matrices::RawMatrices>>>,
) -> Vec<(String, &crate::matrices::RawMatrices, Range<usize>)> {
    match matrices {
        None => vec![],
        Some(s) => match s.get_ref() {
            OneOrMany::One(m) => vec![("matrices".to_string(), m, s.span())],
            OneOrMany::Many(v) => v
                .iter()
                .enumerate()
                .map(|(k, m)| (format!("matrices[{}]", k + 1), m.get_ref(), m.span()))
                .collect(),
        },
    }
}

/// Validates a generic file's `[model]`, `[matrices]`, `[[element]]`, `[[input]]` and
/// `[[output]]` tables into its linear model; `resolve` reads the files a `[matrices]` block names.
pub(crate) fn generic_model(
    tables: GenericTables,
    resolve: Option<&Resolver<'_>>,
) -> Result<LinearModel> {
    let GenericTables {
        model,
        matrices,
        element,
        input,
        output,
    } = tables;
    let blocks = matrix_blocks(matrices.as_ref());
    let mut lm = LinearModel::new();
    let mut coords = BTreeMap::new();
    // Coordinates: `[model].coordinates` (optional when matrices name theirs), then each
    // block's coordinates not named before, in order (joined by name).
    let model_span = model.as_ref().map(|m| m.span());
    match &model {
        Some(model) => {
            let list = &model.get_ref().coordinates;
            if list.get_ref().is_empty() {
                return Err(Error::InvalidModel {
                    message: "`model.coordinates` is empty: name at least one coordinate".into(),
                    span: Some(list.span()),
                });
            }
            for name in list.get_ref() {
                if coords.contains_key(name.get_ref()) {
                    return Err(Error::InvalidModel {
                        message: format!("coordinate `{}` is listed twice", name.get_ref()),
                        span: Some(name.span()),
                    });
                }
                coords.insert(name.get_ref().clone(), lm.coordinate(name.get_ref()));
            }
        }
        None if blocks.is_empty() => {
            return Err(Error::MissingParameter {
                key: "model.coordinates".into(),
                expected: "a `[model]` table with `coordinates = [\"x1\", ...]`".into(),
                span: None,
            })
        }
        None => {}
    }
    for (label, block, _) in &blocks {
        for name in crate::matrices::coordinate_names(block, label)? {
            let i = lm.coordinate(name.get_ref());
            coords.insert(name.get_ref().clone(), i);
        }
    }
    for (label, block, _) in &blocks {
        let idx: Vec<usize> = block
            .coordinates
            .get_ref()
            .iter()
            .map(|n| coords[n.get_ref()])
            .collect();
        for m in crate::matrices::read_block(block, label, resolve)? {
            lm.add(Element::matrix(m.key, m.block, &idx))
                .map_err(|err| at(err, m.span))?;
        }
    }
    let no_input_span = model_span.or_else(|| blocks.first().map(|b| b.2.clone()));
    for (n, el) in element.unwrap_or_default().iter().enumerate() {
        let e = el.get_ref();
        let name = e.name.clone().unwrap_or_else(|| format!("element[{n}]"));
        let on = combination(&coords, &e.on, &name)?;
        let v = e.value.get_ref().0;
        let unit = match e.kind.get_ref().as_str() {
            "mass" | "inertia" => Some("kg m²"),
            "spring" => Some("N/m"),
            "damper" => Some("N s/m"),
            _ => None,
        };
        if let Some(unit) = unit {
            // A generic coordinate may be a length or an angle: the widest of the two ranges.
            let pr = PhysicalRange::ALL
                .iter()
                .find(|r| r.unit == unit)
                .copied()
                .expect("listed unit");
            if v.is_finite() && v > 0.0 {
                pr.check(
                    &format!("{name}.value"),
                    v,
                    &format!("a {} value", e.kind.get_ref()),
                    Some(e.value.span()),
                )?;
                // What the element adds to M, C or K is value·|a|²: that must be in range too
                // (a 2e4 N/m spring on 1e-9·z1 is a 2e-14 N/m spring).
                let a2: f64 = on.iter().map(|(_, c)| c * c).sum();
                pr.check(
                    &format!("{name}.value"),
                    v * a2,
                    &format!(
                        "the effective {} value·|on|² = {:e}",
                        e.kind.get_ref(),
                        v * a2
                    ),
                    Some(e.value.span()),
                )?;
            }
        }
        let kind = match e.kind.get_ref().as_str() {
            "mass" | "inertia" => ElementKind::Inertia(v),
            "spring" if v.is_infinite() && v > 0.0 => ElementKind::Rigid,
            "spring" => ElementKind::Spring(v),
            "damper" => ElementKind::Damper(v),
            other => {
                return Err(Error::InvalidModel {
                    message: format!(
                        "{name}: unknown element kind `{other}`: expected \"mass\", \"spring\" or \"damper\""
                    ),
                    span: Some(e.kind.span()),
                })
            }
        };
        lm.add(Element::new(format!("{name}.value"), kind, on))
            .map_err(|err| at(err, e.value.span()))?;
    }
    for inp in input.unwrap_or_default() {
        let i = inp.get_ref();
        let on = combination(&coords, &i.on, &format!("input `{}`", i.name.get_ref()))?;
        lm.add_input(Input {
            name: i.name.get_ref().clone(),
            on,
        })
        .map_err(|err| at(err, i.name.span()))?;
    }
    for out in output.unwrap_or_default() {
        let o = out.get_ref();
        let what = format!("output `{}`", o.name.get_ref());
        let output = if o.quantity.get_ref() == "force" {
            // The force in a spring or damper: k (a·z) or c (a·ż), per unit input.
            let el = o.element.as_ref().ok_or_else(|| Error::MissingParameter {
                key: format!("{what}: element"),
                expected: "the name of the spring or damper whose force is observed".into(),
                span: Some(out.span()),
            })?;
            if let Some(on) = &o.on {
                return Err(Error::InvalidModel {
                    message: format!("{what}: a force output names its `element`, not `on`"),
                    span: Some(on.span()),
                });
            }
            let found = lm
                .elements()
                .iter()
                .find(|e| e.name == format!("{}.value", el.get_ref()))
                .ok_or_else(|| Error::InvalidModel {
                    message: format!(
                        "{what}: no element is named `{}` (give the element a `name`)",
                        el.get_ref()
                    ),
                    span: Some(el.span()),
                })?;
            let scaled = |v: f64| found.on.iter().map(|&(i, a)| (i, v * a)).collect();
            let (displacement, velocity) = match found.kind {
                ElementKind::Spring(k) => (scaled(k), vec![]),
                ElementKind::Damper(c) => (vec![], scaled(c)),
                _ => {
                    return Err(Error::InvalidModel {
                        message: format!(
                            "{what}: `{}` is not a finite spring or a damper (the force in a mass is its inertia, in a rigid link a reaction)",
                            el.get_ref()
                        ),
                        span: Some(el.span()),
                    })
                }
            };
            Output {
                name: o.name.get_ref().clone(),
                unit: "N/N".into(),
                displacement,
                velocity,
                acceleration: vec![],
            }
        } else {
            let on_raw = o.on.as_ref().ok_or_else(|| Error::MissingParameter {
                key: format!("{what}: on"),
                expected: "the combination it observes, e.g. on = { x1 = 1.0 }".into(),
                span: Some(out.span()),
            })?;
            let on = combination(&coords, on_raw, &what)?;
            let q = match o.quantity.get_ref().as_str() {
                "displacement" => Quantity::Displacement,
                "velocity" => Quantity::Velocity,
                "acceleration" => Quantity::Acceleration,
                other => {
                    return Err(Error::InvalidModel {
                        message: format!(
                            "unknown quantity `{other}`: expected \"displacement\", \"velocity\", \"acceleration\" or \"force\""
                        ),
                        span: Some(o.quantity.span()),
                    })
                }
            };
            Output::of(o.name.get_ref().clone(), format!("{}/N", q.unit()), q, on)
        };
        lm.add_output(output)
            .map_err(|err| at(err, o.name.span()))?;
    }
    if lm.inputs().is_empty() {
        return Err(Error::InvalidModel {
            message: "a generic model needs at least one `[[input]]` (a force on a combination of coordinates)".into(),
            span: no_input_span,
        });
    }
    Ok(lm)
}
