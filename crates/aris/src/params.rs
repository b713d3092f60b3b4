//! Design parameters: every finite number of a model file, named by its path as written, and
//! models rebuilt with some of them changed.
//!
//! A parameter's path is the key's place in the file:
//!
//! | file | paths |
//! |---|---|
//! | rig file | `rig.m_r`, `rig.k_air`, …, `isolator.m_d`, `isolator.k_d`, `isolator.zeta_tot`, … |
//! | stages (`[[isolator.stage]]`) | `isolator.stage.1.m`, `isolator.stage.1.k`, `isolator.stage.1.c` (1-based; in a system file `isolator.front_left.stage.1.k`) |
//! | system file | `gearbox.mass`, `fuselage.mass`, `fuselage.mode.2.frequency_hz` (1-based, as the file's error messages count), `isolator.front_left.m_d` (a named `[[isolator]]`; unnamed ones are `isolator1`, `isolator2`, … as in the file's messages) |
//! | generic file | `element.NAME.value` (an unnamed `[[element]]`: `element.N.value`, 1-based) |
//! | any file with `[rotor]` | `rotor.rpm` |
//!
//! Only values written in the file and finite are parameters (a key left at its default, or
//! `"inf"`, is not: write the value to study it). A design is the file with some values
//! replaced; [`ParameterSpace::model_with`] changes the parsed file's raw structs (no TOML is
//! re-parsed) and validates them with [`Model::from_raw`], the same validation as the file, so
//! a study can never evaluate a model the file could not describe. The replaced values keep
//! their original byte spans, so an error points at the line that holds the parameter.

use toml::Spanned;

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::sync::Arc;

use crate::config::{Model, Number, OneOrMany, RawFile, RawIsolator, RawRig, RawRotor, Resolver};
use crate::error::{Error, Result};

type P = Option<Spanned<Number>>;

macro_rules! fields {
    ($keys:ident, $get:ident, $get_mut:ident, $ty:ty, [$($f:ident),* $(,)?]) => {
        const $keys: &[&str] = &[$(stringify!($f)),*];
        fn $get<'a>(r: &'a $ty, key: &str) -> Option<&'a P> {
            match key {
                $(stringify!($f) => Some(&r.$f),)*
                _ => None,
            }
        }
        fn $get_mut<'a>(r: &'a mut $ty, key: &str) -> Option<&'a mut P> {
            match key {
                $(stringify!($f) => Some(&mut r.$f),)*
                _ => None,
            }
        }
    };
}

fields!(
    RIG_KEYS,
    rig_get,
    rig_get_mut,
    RawRig,
    [m_r, m_f, k_air, c_air, k_leaf_r, c_leaf_r, k_leaf_f, c_leaf_f]
);

fields!(
    ISOLATOR_KEYS,
    iso_get,
    iso_get_mut,
    RawIsolator,
    [
        m_d,
        i_d,
        r_d,
        e,
        a_p,
        a_s,
        k_d,
        c_d,
        zeta_tot,
        k_f,
        c_f,
        k_r,
        c_r,
        k_t,
        c_t,
        k_p,
        k_s,
        c_s,
        k_z,
        c_z,
        k_v,
        c_v,
        hinge_lateral_stiffness,
        hinge_bending_stiffness,
        k,
        c,
    ]
);

/// The SI unit of a rig or isolator key.
fn key_unit(key: &str) -> &'static str {
    match key {
        "m_d" | "m_r" | "m_f" => "kg",
        "i_d" => "kg m²",
        "r_d" | "e" => "m",
        "a_p" | "a_s" => "m²",
        "zeta_tot" => "1",
        "k_t" | "hinge_bending_stiffness" => "N m/rad",
        "c_t" => "N m s/rad",
        k if k.starts_with('k') || k == "hinge_lateral_stiffness" => "N/m",
        _ => "N s/m",
    }
}

/// Where a parameter sits in the raw file.
#[derive(Debug, Clone, PartialEq)]
enum Loc {
    Rig(&'static str),
    /// `isolator` of a rig file (index None) or the `index`-th `[[isolator]]` of a system.
    Isolator(Option<usize>, &'static str),
    /// The 0-based stage of an isolator (as in `Isolator`) and its key (`m`, `k`, `c`).
    Stage(Option<usize>, usize, &'static str),
    GearboxMass,
    FuselageMass,
    /// 0-based mode index and the field.
    Mode(usize, &'static str),
    /// 0-based element index.
    Element(usize),
    RotorRpm,
}

/// One design parameter of a model file.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Its path, e.g. `isolator.m_d`.
    pub path: String,
    /// The file's value, SI.
    pub value: f64,
    /// Its SI unit (`1` for a ratio, `rpm` for the rotor speed).
    pub unit: &'static str,
    loc: Loc,
}

/// A parsed model file with its parameters: the base design of a study.
#[derive(Debug, Clone)]
pub struct ParameterSpace {
    raw: RawFile,
    base: Model,
    parameters: Vec<Parameter>,
    /// The bytes of the files the model names (`modes_from`, `[matrices]` files), read once
    /// through the caller's resolver, so every design rebuilds from the same data.
    files: Arc<BTreeMap<String, Vec<u8>>>,
}

impl ParameterSpace {
    /// Parses and validates a model file's text and lists its parameters.
    pub fn from_toml(source: &str) -> Result<Self> {
        let raw: RawFile = toml::from_str(source).map_err(|e| Error::Parse {
            message: e.message().to_string(),
            span: e.span(),
        })?;
        Self::from_raw(raw)
    }

    /// As [`ParameterSpace::from_toml`], reading the files the model names (`[fuselage]
    /// modes_from`, `[matrices]` files) through `resolve` (as [`Model::from_toml_with`]).
    /// Each file is read once; every design is rebuilt from those bytes.
    pub fn from_toml_with(source: &str, resolve: &Resolver<'_>) -> Result<Self> {
        let raw: RawFile = toml::from_str(source).map_err(|e| Error::Parse {
            message: e.message().to_string(),
            span: e.span(),
        })?;
        let files = RefCell::new(BTreeMap::new());
        let recording = |name: &str| {
            let bytes = resolve(name)?;
            files.borrow_mut().insert(name.to_string(), bytes.clone());
            Ok(bytes)
        };
        let base = Model::from_raw_with(raw.clone(), &recording)?;
        Ok(Self::assemble(raw, base, Arc::new(files.into_inner())))
    }

    /// Validates an already parsed file (naming no other file) and lists its parameters.
    pub fn from_raw(raw: RawFile) -> Result<Self> {
        let base = Model::from_raw(raw.clone())?;
        Ok(Self::assemble(raw, base, Arc::default()))
    }

    fn assemble(raw: RawFile, base: Model, files: Arc<BTreeMap<String, Vec<u8>>>) -> Self {
        let parameters = list(&raw);
        Self {
            raw,
            base,
            parameters,
            files,
        }
    }

    /// Validates `raw` as the file is, the named files from the bytes read at the start.
    fn build(&self, raw: RawFile) -> Result<Model> {
        if self.files.is_empty() {
            return Model::from_raw(raw);
        }
        let files = &self.files;
        Model::from_raw_with(raw, &|name: &str| {
            files
                .get(name)
                .cloned()
                .ok_or_else(|| format!("`{name}` was not read with the model"))
        })
    }

    fn rebuilt(&self, raw: RawFile) -> Result<Self> {
        let base = self.build(raw.clone())?;
        Ok(Self::assemble(raw, base, self.files.clone()))
    }

    /// The file's own model.
    pub fn base(&self) -> &Model {
        &self.base
    }

    /// Every parameter, in file order.
    pub fn parameters(&self) -> &[Parameter] {
        &self.parameters
    }

    /// Gives a rotor to a file that has none (`blades`, `rpm`, one harmonic of 1 N on the
    /// model's first input), so that rotor-harmonic metrics can be asked of a rig file;
    /// `rotor.rpm` becomes a parameter. A file's own `[rotor]` is kept.
    pub fn with_rotor_if_missing(mut self, blades: u32, rpm: f64) -> Result<Self> {
        if self.raw.rotor.is_some() {
            return Ok(self);
        }
        fn s<T>(v: T) -> Spanned<T> {
            Spanned::new(0..0, v)
        }
        self.raw.rotor = Some(s(RawRotor {
            blades: s(blades as i64),
            rpm: s(rpm),
            amplitudes: s(vec![1.0]),
            phases_deg: None,
            input: None,
        }));
        self.rebuilt(self.raw.clone())
    }

    /// The index of the parameter at `path`; an unknown path is an error listing the valid
    /// ones, closest first (Levenshtein distance).
    pub fn index(&self, path: &str) -> Result<usize> {
        if let Some(i) = self.parameters.iter().position(|p| p.path == path) {
            return Ok(i);
        }
        let mut names: Vec<&str> = self.parameters.iter().map(|p| p.path.as_str()).collect();
        names.sort_by_key(|n| strsim::levenshtein(n, path));
        Err(Error::UnknownName {
            what: "parameter".into(),
            name: path.into(),
            available: if names.is_empty() {
                "none (the file writes no finite value)".into()
            } else {
                names.join(", ")
            },
        })
    }

    /// The same file with the parameters `changes` (index, value) set: a new base design.
    pub fn with_values(&self, changes: &[(usize, f64)]) -> Result<Self> {
        let mut raw = self.raw.clone();
        for &(i, v) in changes {
            set(&mut raw, &self.parameters[i].loc, v);
        }
        self.rebuilt(raw)
    }

    /// The model with the parameters `changes` (index, value) set, validated as the file is.
    pub fn model_with(&self, changes: &[(usize, f64)]) -> Result<Model> {
        if changes.is_empty() {
            return Ok(self.base.clone());
        }
        let mut raw = self.raw.clone();
        for &(i, v) in changes {
            set(&mut raw, &self.parameters[i].loc, v);
        }
        self.build(raw)
    }
}

fn isolators(raw: &RawFile) -> Vec<&RawIsolator> {
    match raw.isolator.as_ref().map(|s| s.get_ref()) {
        None => vec![],
        Some(OneOrMany::One(i)) => vec![i],
        Some(OneOrMany::Many(v)) => v.iter().map(|s| s.get_ref()).collect(),
    }
}

fn list(raw: &RawFile) -> Vec<Parameter> {
    let mut out = Vec::new();
    let mut push = |path: String, value: f64, unit: &'static str, loc: Loc| {
        if value.is_finite() {
            out.push(Parameter {
                path,
                value,
                unit,
                loc,
            });
        }
    };
    let system = raw.gearbox.is_some() || raw.fuselage.is_some();
    if let Some(r) = &raw.rig {
        for &k in RIG_KEYS {
            if let Some(Some(v)) = rig_get(r.get_ref(), k) {
                push(format!("rig.{k}"), v.get_ref().0, key_unit(k), Loc::Rig(k));
            }
        }
    }
    if let Some(g) = &raw.gearbox {
        push(
            "gearbox.mass".into(),
            *g.get_ref().mass.get_ref(),
            "kg",
            Loc::GearboxMass,
        );
    }
    if let Some(f) = &raw.fuselage {
        let f = f.get_ref();
        if let Some(m) = &f.mass {
            push(
                "fuselage.mass".into(),
                *m.get_ref(),
                "kg",
                Loc::FuselageMass,
            );
        }
        for (j, m) in f.mode.iter().flatten().enumerate() {
            let m = m.get_ref();
            let fields: [(&'static str, Option<f64>, &'static str); 3] = [
                ("frequency_hz", Some(*m.frequency_hz.get_ref()), "Hz"),
                (
                    "damping_ratio",
                    m.damping_ratio.as_ref().map(|v| *v.get_ref()),
                    "1",
                ),
                (
                    "modal_mass",
                    m.modal_mass.as_ref().map(|v| *v.get_ref()),
                    "kg",
                ),
            ];
            for (k, v, unit) in fields {
                if let Some(v) = v {
                    push(
                        format!("fuselage.mode.{}.{k}", j + 1),
                        v,
                        unit,
                        Loc::Mode(j, k),
                    );
                }
            }
        }
    }
    for (n, iso) in isolators(raw).into_iter().enumerate() {
        let (prefix, index) = if system {
            let name = iso
                .name
                .as_ref()
                .map_or(format!("isolator{}", n + 1), |s| s.get_ref().clone());
            (format!("isolator.{name}"), Some(n))
        } else {
            ("isolator".to_string(), None)
        };
        for &k in ISOLATOR_KEYS {
            if let Some(Some(v)) = iso_get(iso, k) {
                push(
                    format!("{prefix}.{k}"),
                    v.get_ref().0,
                    key_unit(k),
                    Loc::Isolator(index, k),
                );
            }
        }
        for (j, st) in iso
            .stage
            .iter()
            .flat_map(|l| l.get_ref().iter())
            .enumerate()
        {
            let st = st.get_ref();
            for (k, v, unit) in [
                ("m", &st.m, "kg"),
                ("k", &st.k, "N/m"),
                ("c", &st.c, "N s/m"),
            ] {
                if let Some(v) = v {
                    push(
                        format!("{prefix}.stage.{}.{k}", j + 1),
                        v.get_ref().0,
                        unit,
                        Loc::Stage(index, j, k),
                    );
                }
            }
        }
    }
    let elements = raw.element.as_deref().unwrap_or_default();
    for (j, el) in elements.iter().enumerate() {
        let e = el.get_ref();
        let unique = e.name.as_ref().filter(|n| {
            elements
                .iter()
                .filter(|o| o.get_ref().name.as_ref() == Some(n))
                .count()
                == 1
        });
        let label = unique.cloned().unwrap_or_else(|| (j + 1).to_string());
        let unit = match e.kind.get_ref().as_str() {
            "mass" | "inertia" => "kg",
            "spring" => "N/m",
            _ => "N s/m",
        };
        push(
            format!("element.{label}.value"),
            e.value.get_ref().0,
            unit,
            Loc::Element(j),
        );
    }
    if let Some(r) = &raw.rotor {
        push(
            "rotor.rpm".into(),
            *r.get_ref().rpm.get_ref(),
            "rpm",
            Loc::RotorRpm,
        );
    }
    out
}

/// Replaces the value at `loc`, keeping its span. Every `loc` came from [`list`] of this
/// file, so the value exists.
fn set(raw: &mut RawFile, loc: &Loc, v: f64) {
    fn num(p: &mut P, v: f64) {
        let s = p.as_mut().expect("listed parameter is present");
        *s = Spanned::new(s.span(), Number(v));
    }
    fn real(s: &mut Spanned<f64>, v: f64) {
        *s = Spanned::new(s.span(), v);
    }
    match *loc {
        Loc::Rig(k) => {
            let r = raw.rig.as_mut().expect("listed").get_mut();
            num(rig_get_mut(r, k).expect("listed key"), v);
        }
        Loc::Isolator(index, k) => {
            let iso = match raw.isolator.as_mut().expect("listed").get_mut() {
                OneOrMany::One(i) => i,
                OneOrMany::Many(list) => list[index.unwrap_or(0)].get_mut(),
            };
            num(iso_get_mut(iso, k).expect("listed key"), v);
        }
        Loc::Stage(index, j, k) => {
            let iso = match raw.isolator.as_mut().expect("listed").get_mut() {
                OneOrMany::One(i) => i,
                OneOrMany::Many(list) => list[index.unwrap_or(0)].get_mut(),
            };
            let st = iso.stage.as_mut().expect("listed").get_mut()[j].get_mut();
            let p = match k {
                "m" => &mut st.m,
                "k" => &mut st.k,
                _ => &mut st.c,
            };
            num(p, v);
        }
        Loc::GearboxMass => real(&mut raw.gearbox.as_mut().expect("listed").get_mut().mass, v),
        Loc::FuselageMass => real(
            raw.fuselage
                .as_mut()
                .expect("listed")
                .get_mut()
                .mass
                .as_mut()
                .expect("listed"),
            v,
        ),
        Loc::Mode(j, k) => {
            let m = raw.fuselage.as_mut().expect("listed").get_mut();
            let m = m.mode.as_mut().expect("listed")[j].get_mut();
            match k {
                "frequency_hz" => real(&mut m.frequency_hz, v),
                "damping_ratio" => real(m.damping_ratio.as_mut().expect("listed"), v),
                _ => real(m.modal_mass.as_mut().expect("listed"), v),
            }
        }
        Loc::Element(j) => {
            let e = raw.element.as_mut().expect("listed")[j].get_mut();
            e.value = Spanned::new(e.value.span(), Number(v));
        }
        Loc::RotorRpm => real(&mut raw.rotor.as_mut().expect("listed").get_mut().rpm, v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RIG: &str = r#"
        [rig]
        m_r = 135.0
        m_f = 300.0
        [isolator]
        type = "hydraulic"
        m_d = 1.27
        a_p = 7.3e-3
        a_s = 1.0e-3
        k_d = 1.0e6
        k_z = 1.3e4
        k_v = "inf"
    "#;

    #[test]
    fn lists_finite_values_and_suggests_the_closest_path() {
        let s = ParameterSpace::from_toml(RIG).unwrap();
        let paths: Vec<&str> = s.parameters().iter().map(|p| p.path.as_str()).collect();
        assert_eq!(
            paths,
            [
                "rig.m_r",
                "rig.m_f",
                "isolator.m_d",
                "isolator.a_p",
                "isolator.a_s",
                "isolator.k_d",
                "isolator.k_z"
            ]
        );
        let e = s.index("isolator.m_dd").unwrap_err().to_string();
        assert!(
            e.contains("available: isolator.m_d, "),
            "closest first: {e}"
        );
    }

    #[test]
    fn stage_values_are_parameters() {
        let src = format!("{RIG}\n[[isolator.stage]]\nm = 0.3\nk = 2e4\n");
        let s = ParameterSpace::from_toml(&src).unwrap();
        let paths: Vec<&str> = s.parameters().iter().map(|p| p.path.as_str()).collect();
        assert!(
            paths.ends_with(&["isolator.stage.1.m", "isolator.stage.1.k"]),
            "{paths:?}"
        );
        let k = s.index("isolator.stage.1.k").unwrap();
        let edited = Model::from_toml(&src.replace("k = 2e4", "k = 3e4")).unwrap();
        assert_eq!(s.model_with(&[(k, 3e4)]).unwrap(), edited);
        assert!(matches!(
            s.model_with(&[(k, -1.0)]),
            Err(Error::InvalidParameter { .. })
        ));
    }

    #[test]
    fn a_changed_value_is_validated_as_the_file_is() {
        let s = ParameterSpace::from_toml(RIG).unwrap();
        let m = s.index("isolator.m_d").unwrap();
        let edited = Model::from_toml(&RIG.replace("m_d = 1.27", "m_d = 1.4")).unwrap();
        assert_eq!(s.model_with(&[(m, 1.4)]).unwrap(), edited);
        let a = s.index("isolator.a_s").unwrap();
        // A_p/A_s = 0.73: below 1, the file could not say it either.
        assert!(matches!(
            s.model_with(&[(a, 1e-2)]),
            Err(Error::CannotTune { .. })
        ));
        assert!(matches!(
            s.model_with(&[(m, -1.0)]),
            Err(Error::InvalidParameter { .. })
        ));
    }
}
