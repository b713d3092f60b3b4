//! The system file: `[gearbox]`, `[fuselage]` (points, modes or `modes_from`) and
//! `[[isolator]]`s with points and axes, validated into a [`NodalSystem`]. Every error names
//! its key and points at its line. Uses [`super::common`] and [`super::isolator_table`].

use std::collections::BTreeMap;
use std::ops::Range;

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use toml::Spanned;

use super::common::{OneOrMany, PhysicalRange, Range_, Resolver, Table};
use super::isolator_table::{isolator, system_key_span, RawIsolator};
use crate::error::{Error, Result};
use crate::nodal::{
    ElasticMode, Fuselage, Gearbox, Link, NodalSystem, PlacedIsolator, Point, RigidBody,
};

/// `[gearbox]` of a system file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGearbox {
    /// Mass, kg.
    pub mass: Spanned<f64>,
    /// Inertia tensor about the c.g., kg m²: `[ixx, iyy, izz]` or a 3×3 array.
    pub inertia: Spanned<toml::Value>,
    /// C.g. position, m.
    pub cg: Spanned<toml::Value>,
    /// Rotor hub position, m.
    pub hub: Spanned<toml::Value>,
}

/// `[[fuselage.point]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPoint {
    /// Name.
    pub name: Spanned<String>,
    /// Position, m.
    pub position: Spanned<toml::Value>,
}

/// `[[fuselage.mode]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMode {
    /// Natural frequency, Hz.
    pub frequency_hz: Spanned<f64>,
    /// Modal damping ratio (default 0).
    pub damping_ratio: Option<Spanned<f64>>,
    /// Modal mass, kg (default 1: mass-normalised shapes).
    pub modal_mass: Option<Spanned<f64>>,
    /// Shape per point name: `[tx, ty, tz]` or `[tx, ty, tz, rx, ry, rz]`.
    pub shape: Spanned<BTreeMap<String, Spanned<Vec<f64>>>>,
}

/// `[fuselage]` of a system file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFuselage {
    /// Mass, kg.
    pub mass: Option<Spanned<f64>>,
    /// Inertia about the c.g., kg m².
    pub inertia: Option<Spanned<toml::Value>>,
    /// C.g. position, m.
    pub cg: Option<Spanned<toml::Value>>,
    /// Clamped to ground.
    pub fixed: Option<bool>,
    /// Named points.
    pub point: Option<Vec<Spanned<RawPoint>>>,
    /// Elastic modes.
    pub mode: Option<Vec<Spanned<RawMode>>>,
    /// A UFF file (dataset 55) to read the elastic modes from, relative to the model file.
    pub modes_from: Option<Spanned<String>>,
    /// The UFF mode numbers to take from `modes_from` (default: every mode in the file).
    pub modes: Option<Spanned<Vec<Spanned<i64>>>>,
    /// Point name (or isolator name) → UFF node number, for `modes_from`.
    pub nodes: Option<Spanned<BTreeMap<String, Spanned<i64>>>>,
}

fn bad(message: String, span: Range<usize>) -> Error {
    Error::InvalidModel {
        message,
        span: Some(span),
    }
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// `[x, y, z]` in metres (or any unit) from a TOML value.
fn vector(v: &Spanned<toml::Value>, key: &str) -> Result<Vector3<f64>> {
    let err = || {
        bad(
            format!("`{key}` must be an array of three finite numbers [x, y, z]"),
            v.span(),
        )
    };
    let arr = v.get_ref().as_array().ok_or_else(err)?;
    if arr.len() != 3 {
        return Err(err());
    }
    let xs: Vec<f64> = arr
        .iter()
        .map(number)
        .collect::<Option<_>>()
        .ok_or_else(err)?;
    if xs.iter().any(|x| !x.is_finite()) {
        return Err(err());
    }
    if xs.iter().any(|x| x.abs() > 1e3) {
        return Err(bad(
            format!("`{key}`: coordinates must lie within ±1000 m (metres, an aircraft's size)"),
            v.span(),
        ));
    }
    Ok(Vector3::new(xs[0], xs[1], xs[2]))
}

/// An inertia tensor: `[ixx, iyy, izz]` or `[[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]`.
fn inertia(v: &Spanned<toml::Value>, key: &str) -> Result<Matrix3<f64>> {
    let err = || {
        bad(
            format!("`{key}` must be [ixx, iyy, izz] or a symmetric 3×3 array [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]] in kg m²"),
            v.span(),
        )
    };
    let arr = v.get_ref().as_array().ok_or_else(err)?;
    let m = if arr.len() == 3 && arr.iter().all(|x| number(x).is_some()) {
        let d: Vec<f64> = arr.iter().map(|x| number(x).unwrap_or(f64::NAN)).collect();
        Matrix3::from_diagonal(&Vector3::new(d[0], d[1], d[2]))
    } else if arr.len() == 3 {
        let mut m = Matrix3::zeros();
        for (i, row) in arr.iter().enumerate() {
            let r = row.as_array().ok_or_else(err)?;
            if r.len() != 3 {
                return Err(err());
            }
            for (j, x) in r.iter().enumerate() {
                m[(i, j)] = number(x).ok_or_else(err)?;
            }
        }
        m
    } else {
        return Err(err());
    };
    if m.iter().any(|x| !x.is_finite()) {
        return Err(err());
    }
    if (m - m.transpose()).norm() > 1e-12 * m.norm() {
        return Err(bad(format!("`{key}` is not symmetric"), v.span()));
    }
    let eig = m.symmetric_eigen();
    let pr = PhysicalRange::of("(kg m²)").expect("listed unit");
    if eig.eigenvalues.max() > pr.max
        || eig.eigenvalues.min() > 0.0 && eig.eigenvalues.min() < pr.min
    {
        return Err(bad(
            format!(
                "`{key}`: principal moments {:.4e}, {:.4e}, {:.4e} kg m² must lie between {:e} and {:e} kg m²",
                eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2], pr.min, pr.max
            ),
            v.span(),
        ));
    }
    if eig.eigenvalues.min() <= 1e-12 * eig.eigenvalues.max().max(0.0) {
        return Err(bad(
            format!(
                "`{key}` is singular or not positive definite: principal moments {:.4e}, {:.4e}, {:.4e} kg m²",
                eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2]
            ),
            v.span(),
        ));
    }
    Ok(m)
}

fn positive(v: &Spanned<f64>, key: &str, what: &str) -> Result<f64> {
    let x = *v.get_ref();
    if !(x.is_finite() && x > 0.0) {
        return Err(Error::InvalidParameter {
            key: key.into(),
            value: x,
            expected: format!("{what} must be a finite number above 0"),
            span: Some(v.span()),
        });
    }
    if let Some(pr) = PhysicalRange::of(what) {
        pr.check(key, x, what, Some(v.span()))?;
    }
    Ok(x)
}

/// Builds and validates the system of a file that has `[gearbox]` or `[fuselage]` from its
/// `[gearbox]`, `[fuselage]` and `[[isolator]]` tables; `resolve` gives the bytes of a
/// `[fuselage] modes_from` file (without it, such a file is refused).
pub(crate) fn system(
    raw_gearbox: Option<&Spanned<RawGearbox>>,
    raw_fuselage: Option<&Spanned<RawFuselage>>,
    raw_isolators: Option<&Spanned<OneOrMany<RawIsolator>>>,
    resolve: Option<&Resolver<'_>>,
) -> Result<NodalSystem> {
    let gb = raw_gearbox.ok_or_else(|| Error::MissingParameter {
        key: "gearbox".into(),
        expected: "a `[gearbox]` table: mass, inertia, cg, hub".into(),
        span: raw_fuselage.map(|f| f.span()),
    })?;
    let fu = raw_fuselage.ok_or_else(|| Error::MissingParameter {
        key: "fuselage".into(),
        expected:
            "a `[fuselage]` table: mass, inertia, cg (or fixed = true), optional points and modes"
                .into(),
        span: Some(gb.span()),
    })?;
    let g = gb.get_ref();
    let gearbox = Gearbox {
        body: RigidBody {
            mass: positive(&g.mass, "gearbox.mass", "the gearbox mass (kg)")?,
            inertia: inertia(&g.inertia, "gearbox.inertia")?,
            cg: vector(&g.cg, "gearbox.cg")?,
        },
        hub: vector(&g.hub, "gearbox.hub")?,
    };
    let f = fu.get_ref();
    let fixed = f.fixed.unwrap_or(false);
    let need = |key: &str| Error::MissingParameter {
        key: format!("fuselage.{key}"),
        expected: "the fuselage's mass (kg), inertia (kg m²) and cg (m), unless `fixed = true`"
            .into(),
        span: Some(fu.span()),
    };
    let body = if fixed {
        RigidBody {
            mass: 0.0,
            inertia: Matrix3::identity(),
            cg: Vector3::zeros(),
        }
    } else {
        RigidBody {
            mass: positive(
                f.mass.as_ref().ok_or_else(|| need("mass"))?,
                "fuselage.mass",
                "the fuselage mass (kg)",
            )?,
            inertia: inertia(
                f.inertia.as_ref().ok_or_else(|| need("inertia"))?,
                "fuselage.inertia",
            )?,
            cg: vector(f.cg.as_ref().ok_or_else(|| need("cg"))?, "fuselage.cg")?,
        }
    };
    let mut points = Vec::new();
    for p in f.point.iter().flatten() {
        let pr = p.get_ref();
        let name = pr.name.get_ref().clone();
        if points.iter().any(|q: &Point| q.name == name) {
            return Err(bad(
                format!("fuselage point `{name}` is defined twice"),
                pr.name.span(),
            ));
        }
        points.push(Point {
            name,
            position: vector(&pr.position, "fuselage.point.position")?,
        });
    }
    let mut modes = Vec::new();
    for (j, m) in f.mode.iter().flatten().enumerate() {
        if fixed {
            return Err(bad(
                "a fixed fuselage has no elastic modes".into(),
                m.span(),
            ));
        }
        let mr = m.get_ref();
        let key = |k: &str| format!("fuselage.mode[{}].{k}", j + 1);
        let frequency_hz = positive(
            &mr.frequency_hz,
            &key("frequency_hz"),
            "a mode's frequency (Hz)",
        )?;
        let damping_ratio = match &mr.damping_ratio {
            Some(z) if !(z.get_ref().is_finite() && (0.0..1.0).contains(z.get_ref())) => {
                return Err(Error::InvalidParameter {
                    key: key("damping_ratio"),
                    value: *z.get_ref(),
                    expected: "a modal damping ratio must be in [0, 1)".into(),
                    span: Some(z.span()),
                })
            }
            Some(z) => *z.get_ref(),
            None => 0.0,
        };
        let modal_mass = match &mr.modal_mass {
            Some(v) => positive(v, &key("modal_mass"), "a modal mass (kg)")?,
            None => 1.0,
        };
        let mut shapes = Vec::new();
        let table: &BTreeMap<String, Spanned<Vec<f64>>> = mr.shape.get_ref();
        for (name, vals) in table {
            let v = vals.get_ref();
            if !(v.len() == 3 || v.len() == 6) || v.iter().any(|x| !x.is_finite()) {
                return Err(bad(
                    format!("{}.{name} must be [tx, ty, tz] or [tx, ty, tz, rx, ry, rz] (finite numbers)", key("shape")),
                    vals.span(),
                ));
            }
            let rot = (v.len() == 6).then(|| Vector3::new(v[3], v[4], v[5]));
            shapes.push((name.clone(), Vector3::new(v[0], v[1], v[2]), rot));
        }
        modes.push(ElasticMode {
            frequency_hz,
            damping_ratio,
            modal_mass,
            shapes,
        });
    }
    let list: Vec<(RawIsolator, Range<usize>)> = match raw_isolators {
        None => vec![],
        Some(s) => match s.get_ref() {
            OneOrMany::One(i) => vec![(i.clone(), s.span())],
            OneOrMany::Many(v) => v.iter().map(|i| (i.get_ref().clone(), i.span())).collect(),
        },
    };
    if list.is_empty() {
        return Err(Error::MissingParameter {
            key: "isolator".into(),
            expected: "at least one `[[isolator]]` with name, type, gearbox_point, fuselage_point and axis".into(),
            span: Some(gb.span()),
        });
    }
    let mut isolators: Vec<PlacedIsolator> = Vec::new();
    for (n, (ri, span)) in list.into_iter().enumerate() {
        let name = ri
            .name
            .as_ref()
            .map_or(format!("isolator{}", n + 1), |s| s.get_ref().clone());
        let name_span = ri.name.as_ref().map_or(span.clone(), |s| s.span());
        if isolators.iter().any(|i| i.name == name) {
            return Err(bad(format!("two isolators are named `{name}`"), name_span));
        }
        let t = Table {
            name: "isolator",
            span: span.clone(),
        };
        let req = |v: &Option<Spanned<toml::Value>>, key: &str| {
            v.clone().ok_or_else(|| Error::MissingParameter {
                key: format!("isolator `{name}`: {key}"),
                expected: "every system isolator needs gearbox_point, fuselage_point and axis"
                    .into(),
                span: Some(span.clone()),
            })
        };
        let gearbox_point = vector(
            &req(&ri.gearbox_point, "gearbox_point")?,
            "isolator.gearbox_point",
        )?;
        let fp = req(&ri.fuselage_point, "fuselage_point")?;
        let (fuselage_point, fuselage_point_name) = match fp.get_ref() {
            toml::Value::String(s) => {
                let p = points.iter().find(|p| &p.name == s).ok_or_else(|| {
                    bad(
                        format!(
                            "isolator `{name}`: fuselage point `{s}` is not a `[[fuselage.point]]`; points: {}",
                            points.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ")
                        ),
                        fp.span(),
                    )
                })?;
                (p.position, s.clone())
            }
            _ => (vector(&fp, "isolator.fuselage_point")?, name.clone()),
        };
        let ax = req(&ri.axis, "axis")?;
        let axis = vector(&ax, "isolator.axis")?;
        if axis.norm() <= 1e-12 {
            return Err(bad(
                format!("isolator `{name}`: the axis is zero; give its direction, e.g. [0, 0, 1]"),
                ax.span(),
            ));
        }
        if (gearbox_point - fuselage_point).norm() <= 1e-9 {
            return Err(bad(
                format!(
                    "isolator `{name}` has zero length: gearbox_point and fuselage_point coincide"
                ),
                fp.span(),
            ));
        }
        if let Some(deg) = crate::nodal::axis_off_line_deg(&axis, &gearbox_point, &fuselage_point) {
            return Err(bad(
                format!(
                    "isolator `{name}`: `isolator.axis` is {deg:.3e}° off the line from fuselage_point to gearbox_point; a strut on two quasi-hinges acts along that line, so give axis = gearbox_point − fuselage_point"
                ),
                ax.span(),
            ));
        }
        use Range_::*;
        let hinge_lateral = t.get(
            "hinge_lateral_stiffness",
            &ri.hinge_lateral_stiffness,
            NonNegative,
            Some(0.0),
            "the hinge lateral stiffness (N/m)",
        )?;
        let hinge_bending = t.get(
            "hinge_bending_stiffness",
            &ri.hinge_bending_stiffness,
            NonNegative,
            Some(0.0),
            "the hinge bending stiffness (N m/rad)",
        )?;
        let kind = ri.kind.as_ref().map(|k| k.get_ref().as_str());
        let link = if kind == Some("strut") {
            if let Some(st) = &ri.stage {
                return Err(bad(
                    format!("isolator `{name}`: a strut has no pendulum mass to carry a stage"),
                    st.span(),
                ));
            }
            for (k, present) in [("m_d", ri.m_d.is_some()), ("k_d", ri.k_d.is_some())] {
                if present {
                    return Err(bad(
                        format!("isolator `{name}`: a strut takes `k` and `c`, not `{k}`"),
                        span.clone(),
                    ));
                }
            }
            Link::Strut {
                k: t.get(
                    "k",
                    &ri.k,
                    NonNegative,
                    None,
                    "a strut's axial stiffness (N/m)",
                )?,
                c: t.get(
                    "c",
                    &ri.c,
                    NonNegative,
                    Some(0.0),
                    "a strut's axial damping (N s/m)",
                )?,
            }
        } else {
            for k in ["k", "c"] {
                if let Some(s) = system_key_span(&ri, k) {
                    return Err(bad(format!("isolator `{name}`: `{k}` is a strut's parameter; an isolator takes k_d, c_d, ..."), s));
                }
            }
            let (iso, _) = isolator(
                &Spanned::new(span.clone(), ri.clone()),
                gearbox.body.mass,
                &format!("isolator.{name}"),
            )?;
            Link::Isolator(iso)
        };
        isolators.push(PlacedIsolator {
            name,
            link,
            gearbox_point,
            fuselage_point,
            fuselage_point_name,
            axis: axis.normalize(),
            hinge_lateral,
            hinge_bending,
        });
    }
    if let Some(file) = &f.modes_from {
        modes = modes_from(f, file, &points, &isolators, resolve)?;
    } else {
        for (key, span) in [
            ("nodes", f.nodes.as_ref().map(|n| n.span())),
            ("modes", f.modes.as_ref().map(|n| n.span())),
        ] {
            if let Some(span) = span {
                return Err(bad(
                    format!("`fuselage.{key}` belongs to modes read from a UFF file: give `fuselage.modes_from = \"FILE.uff\"` too"),
                    span,
                ));
            }
        }
    }
    let sys = NodalSystem {
        gearbox,
        fuselage: Fuselage {
            body,
            fixed,
            points,
            modes,
        },
        isolators,
    };
    sys.validate().map_err(|e| match e {
        Error::InvalidModel {
            message,
            span: None,
        } => Error::InvalidModel {
            message,
            span: Some(fu.span()),
        },
        other => other,
    })?;
    Ok(sys)
}

/// The elastic modes of `[fuselage] modes_from`: checks the keys, reads the file through
/// `resolve` and the modes at the nodes of `[fuselage.nodes]` (see [`crate::fuselage_modes`]).
fn modes_from(
    f: &RawFuselage,
    file: &Spanned<String>,
    points: &[Point],
    isolators: &[PlacedIsolator],
    resolve: Option<&Resolver<'_>>,
) -> Result<Vec<ElasticMode>> {
    use crate::fuselage_modes::{from_uff, KEY_FILE, KEY_MODES};
    let name = file.get_ref();
    if f.fixed == Some(true) {
        return Err(bad(
            "a fixed fuselage has no elastic modes: remove `fuselage.modes_from`".into(),
            file.span(),
        ));
    }
    if let Some(m) = f.mode.as_ref().and_then(|m| m.first()) {
        return Err(bad(
            "the elastic modes are read from `fuselage.modes_from`: remove the typed `[[fuselage.mode]]`s (or `modes_from`); to take only some of the file's modes, give `fuselage.modes = [1, 2, 4]`".into(),
            m.span(),
        ));
    }
    let Some(resolve) = resolve else {
        return Err(bad(
            format!("`fuselage.modes_from` = \"{name}\" reads a file, which needs a file resolver: load the model with `Model::from_toml_with` (the command line does)"),
            file.span(),
        ));
    };
    let table = f.nodes.as_ref().ok_or_else(|| Error::MissingParameter {
        key: "fuselage.nodes".into(),
        expected: format!("the UFF node number of each point the model uses, e.g. `[fuselage.nodes]` with `{} = 1203`", needed(points, isolators).first().map_or("front_left", |s| s.as_str())),
        span: Some(file.span()),
    })?;
    let need = needed(points, isolators);
    let mut nodes = Vec::new();
    for (k, v) in table.get_ref() {
        if !need.contains(k) {
            return Err(bad(
                format!("`fuselage.nodes.{k}`: no fuselage point or isolator (by its fuselage end) is named `{k}`; names: {}", need.join(", ")),
                v.span(),
            ));
        }
        if *v.get_ref() < 0 {
            return Err(Error::InvalidParameter {
                key: format!("fuselage.nodes.{k}"),
                value: *v.get_ref() as f64,
                expected: "a UFF node number is an integer ≥ 0".into(),
                span: Some(v.span()),
            });
        }
        nodes.push((k.clone(), *v.get_ref()));
    }
    if let Some(missing) = need.iter().find(|n| !table.get_ref().contains_key(*n)) {
        return Err(Error::MissingParameter {
            key: format!("fuselage.nodes.{missing}"),
            expected: format!("the UFF node number of `{missing}` (every named point and every isolator's fuselage end needs one), e.g. `{missing} = 1203`"),
            span: Some(table.span()),
        });
    }
    let select: Option<Vec<i64>> = f
        .modes
        .as_ref()
        .map(|m| m.get_ref().iter().map(|x| *x.get_ref()).collect());
    if let Some(m) = &f.modes {
        if m.get_ref().is_empty() {
            return Err(bad(
                "`fuselage.modes` is empty: list UFF mode numbers, or leave it out to take every mode".into(),
                m.span(),
            ));
        }
    }
    let with_span = |e: Error| match e {
        Error::ModesFrom {
            key,
            file: uff,
            dataset,
            line,
            message,
            ..
        } => {
            let span = if key == KEY_MODES {
                f.modes.as_ref().map(|m| m.span())
            } else if let Some(n) = key.strip_prefix("fuselage.nodes.") {
                table.get_ref().get(n).map(|v| v.span())
            } else {
                None
            }
            .unwrap_or(file.span());
            Error::ModesFrom {
                key,
                file: uff,
                dataset,
                line,
                message,
                span: Some(span),
            }
        }
        other => other,
    };
    let bytes = resolve(name).map_err(|message| Error::ModesFrom {
        key: KEY_FILE.into(),
        file: name.clone(),
        dataset: None,
        line: None,
        message,
        span: Some(file.span()),
    })?;
    let read = from_uff(&bytes, name, &nodes, select.as_deref()).map_err(with_span)?;
    // Rotations where a hinge's bending stiffness needs them.
    for iso in isolators.iter().filter(|i| i.hinge_bending > 0.0) {
        let n = &iso.fuselage_point_name;
        for (j, &ndv) in read.values_per_node.iter().enumerate() {
            if ndv < 6 {
                let node = nodes.iter().find(|(k, _)| k == n).map_or(0, |x| x.1);
                let (mode, line) = read.sources[j];
                return Err(with_span(Error::ModesFrom {
                    key: format!("fuselage.nodes.{n}"),
                    file: name.clone(),
                    dataset: Some(55),
                    line: Some(line),
                    message: format!("the hinge bending stiffness of isolator `{}` needs the rotations RX, RY, RZ at node {node}, but mode {mode} gives only X, Y, Z (3 values per node)", iso.name),
                    span: None,
                }));
            }
        }
    }
    Ok(read.modes)
}

/// The names a mode shape is needed at: the named points, then each isolator's fuselage end.
fn needed(points: &[Point], isolators: &[PlacedIsolator]) -> Vec<String> {
    let mut v: Vec<String> = points.iter().map(|p| p.name.clone()).collect();
    for i in isolators {
        if !v.contains(&i.fuselage_point_name) {
            v.push(i.fuselage_point_name.clone());
        }
    }
    v
}
