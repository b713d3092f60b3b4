//! Fuselage elastic modes from an FE or test export: the normal modes of a UFF file's
//! dataset 55 at the nodes that the model's fuselage points sit on (`[fuselage] modes_from`).
//!
//! Input: the UFF file's bytes, the map from the model's point names (named points and the
//! fuselage ends of isolators, by isolator name) to UFF node numbers, and optionally the mode
//! numbers to take. Output: one [`ElasticMode`] per dataset 55, in file order (or selection
//! order), with
//!
//! * frequency (Hz) and viscous modal damping ratio from record 8 of the dataset;
//! * **unit modal mass**: record 8 carries the modal mass `m_r` of the shapes `φ` as written,
//!   `φᵀ M φ = m_r`; the shapes are renormalised to `φ / √m_r`, so `(φ/√m_r)ᵀ M (φ/√m_r) = 1`,
//!   the same physics as typing `modal_mass = m_r` with the shapes unscaled;
//! * the shape at each point from the node's values: 3 values per node are the translations
//!   X, Y, Z (m per unit modal coordinate), 6 add the rotations RX, RY, RZ (rad), in the
//!   model's axes.
//!
//! Refused, each with an [`Error::ModesFrom`] naming the model key, the UFF file, the dataset
//! and its line: a file the reader rejects, a file with no dataset 55, complex modes (analysis
//! type 3 or 7, or complex shapes: a real normal-mode set is required), a dataset 55 that is
//! not a normal-mode set, other than 3 or 6 values per node, a modal mass that is not positive
//! (0, as some writers leave it, says nothing of the scaling), a hysteretic damping ratio other
//! than 0 (the model's modal damping is viscous), a damping ratio outside [0, 1), a node the
//! dataset does not hold, a selected mode number that is not in the file or one given twice,
//! a node whose displacement coordinate system (datasets 15, 2411) is not the global one.

use crate::error::{Error, Result};
use crate::nodal::{ElasticMode, ShapeAt};
use crate::uff::{self, Analysis55, Dataset, NodeValues};
use nalgebra::Vector3;

/// The model key of the file itself.
pub const KEY_FILE: &str = "fuselage.modes_from";
/// The model key of the mode selection.
pub const KEY_MODES: &str = "fuselage.modes";

/// Modes read from a UFF file, with where each came from.
#[derive(Debug, Clone, PartialEq)]
pub struct UffModes {
    /// The modes, mass-normalised.
    pub modes: Vec<ElasticMode>,
    /// Per mode: the UFF mode number (record 7) and the line of its dataset's start marker.
    pub sources: Vec<(i64, usize)>,
    /// Per mode: values per node (3 translations, or 6 with rotations).
    pub values_per_node: Vec<usize>,
}

/// Reads the normal modes of a UFF file at the given nodes.
///
/// `file` is the file's name as the model gives it (for messages); `nodes` maps point names to
/// node numbers; `select` takes the modes with these numbers (record 7's mode number), in this
/// order, instead of every dataset 55 in file order.
pub fn from_uff(
    bytes: &[u8],
    file: &str,
    nodes: &[(String, i64)],
    select: Option<&[i64]>,
) -> Result<UffModes> {
    let err =
        |key: &str, dataset: Option<u32>, line: Option<usize>, message: String| Error::ModesFrom {
            key: key.into(),
            file: file.into(),
            dataset,
            line,
            message,
            span: None,
        };
    let uff = uff::read(bytes).map_err(|e| match e {
        Error::UffRead {
            dataset,
            line,
            field,
            expected,
            found,
        } => err(
            KEY_FILE,
            dataset,
            Some(line),
            format!("not a readable UFF file: {field}: expected {expected}, found {found}"),
        ),
        other => err(KEY_FILE, None, None, other.to_string()),
    })?;
    let sets: Vec<(usize, &uff::Uff55)> = uff
        .entries
        .iter()
        .filter_map(|e| match &e.dataset {
            Dataset::Modal(m) => Some((e.line, m)),
            _ => None,
        })
        .collect();
    if sets.is_empty() {
        let mut has: Vec<String> = uff
            .entries
            .iter()
            .map(|e| e.dataset.number().to_string())
            .chain(
                uff.notes
                    .iter()
                    .filter_map(|n| n.dataset.map(|d| d.to_string())),
            )
            .collect();
        has.dedup();
        return Err(err(
            KEY_FILE,
            Some(55),
            None,
            format!(
                "the file has no dataset 55 (modal data at nodes); it holds {}",
                if has.is_empty() {
                    "no datasets".to_string()
                } else {
                    format!("datasets {}", has.join(", "))
                }
            ),
        ));
    }
    // Values are taken in the model's (global) axes: a node whose displacement coordinate
    // system (datasets 15/2411) is a local one would be silently misread, so it is refused.
    for e in &uff.entries {
        if let Dataset::Nodes15(ns) | Dataset::Nodes2411(ns) = &e.dataset {
            for (name, node) in nodes {
                if let Some(n) = ns
                    .iter()
                    .find(|n| n.label == *node && n.displacement_cs != 0)
                {
                    return Err(err(
                        &format!("fuselage.nodes.{name}"),
                        Some(e.dataset.number()),
                        Some(e.line),
                        format!(
                            "node {node}'s displacement coordinate system is {} (not the global 0): its mode shape values are in a local frame, which aris does not rotate; export them in the global frame",
                            n.displacement_cs
                        ),
                    ));
                }
            }
        }
    }
    let number = |s: &uff::Uff55| match &s.analysis {
        Analysis55::NormalMode { mode, .. } | Analysis55::ComplexMode { mode, .. } => Some(*mode),
        _ => None,
    };
    let chosen: Vec<(usize, &uff::Uff55)> = match select {
        None => sets.clone(),
        Some(sel) => {
            let available = || {
                sets.iter()
                    .filter_map(|(_, s)| number(s).map(|n| n.to_string()))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let mut out = Vec::new();
            for (k, &n) in sel.iter().enumerate() {
                if sel[..k].contains(&n) {
                    return Err(err(
                        KEY_MODES,
                        None,
                        None,
                        format!("mode {n} is selected twice"),
                    ));
                }
                let hits: Vec<_> = sets.iter().filter(|(_, s)| number(s) == Some(n)).collect();
                match hits.as_slice() {
                    [] => {
                        return Err(err(
                            KEY_MODES,
                            Some(55),
                            None,
                            format!(
                                "no dataset 55 holds mode {n}; its modes: {}",
                                available()
                            ),
                        ))
                    }
                    [one] => out.push(**one),
                    [a, b, ..] => {
                        return Err(err(
                            KEY_MODES,
                            Some(55),
                            Some(b.0),
                            format!(
                                "mode {n} is in two datasets (lines {} and {}): a file of several load cases cannot be selected from by mode number",
                                a.0, b.0
                            ),
                        ))
                    }
                }
            }
            out
        }
    };
    let mut seen: Vec<(i64, usize)> = Vec::new();
    let mut modes = Vec::new();
    let mut sources = Vec::new();
    let mut per_node = Vec::new();
    for (line, s) in chosen {
        let at = |message: String| err(KEY_FILE, Some(55), Some(line), message);
        let (mode, frequency_hz, modal_mass, zeta, hysteretic) = match &s.analysis {
            Analysis55::NormalMode {
                mode,
                frequency_hz,
                modal_mass,
                viscous_damping_ratio,
                hysteretic_damping_ratio,
                ..
            } => (
                *mode,
                *frequency_hz,
                *modal_mass,
                *viscous_damping_ratio,
                *hysteretic_damping_ratio,
            ),
            Analysis55::ComplexMode {
                mode, second_order, ..
            } => {
                return Err(at(format!(
                    "mode {mode} is a complex mode (analysis type {}): fuselage modes need a real normal-mode set (analysis type 2: frequency, modal mass, damping ratio, real shapes)",
                    if *second_order { 7 } else { 3 }
                )))
            }
            other => {
                return Err(at(format!(
                    "analysis type {} is not a normal-mode set: fuselage modes need analysis type 2 (normal modes)",
                    other.analysis_type()
                )))
            }
        };
        if let Some((_, first)) = seen.iter().find(|(m, _)| *m == mode) {
            return Err(at(format!(
                "mode {mode} appears twice (datasets on lines {first} and {line}): a file of several load cases; give `modes_from` a file of one load case"
            )));
        }
        seen.push((mode, line));
        let NodeValues::Real(_) = &s.values else {
            return Err(at(format!(
                "mode {mode} has complex shapes (data type 5): fuselage modes need a real normal-mode set (data type 2)"
            )));
        };
        let ndv = s.values_per_node;
        if ndv != 3 && ndv != 6 {
            return Err(at(format!(
                "mode {mode} gives {ndv} value(s) per node (data characteristic {}): a mode shape needs the directions X, Y, Z (3 values), or X, Y, Z, RX, RY, RZ (6)",
                s.data_characteristic
            )));
        }
        if !(frequency_hz.is_finite() && frequency_hz > 0.0) {
            return Err(at(format!(
                "mode {mode} has frequency {frequency_hz} Hz: an elastic mode's frequency must be above 0"
            )));
        }
        if !(modal_mass.is_finite() && modal_mass > 0.0) {
            return Err(at(format!(
                "mode {mode} has modal mass {modal_mass}: the shapes are renormalised to unit modal mass (φ/√m), which needs the modal mass (1 for mass-normalised shapes)"
            )));
        }
        if !(0.0..1.0).contains(&zeta) {
            return Err(at(format!(
                "mode {mode} has viscous damping ratio {zeta}: a modal damping ratio must be in [0, 1)"
            )));
        }
        if hysteretic != 0.0 {
            return Err(at(format!(
                "mode {mode} has hysteretic damping ratio {hysteretic}: the model's modal damping is viscous; give it as the viscous ratio (record 8 field 3) and 0 here"
            )));
        }
        let scale = 1.0 / modal_mass.sqrt();
        let mut shapes: Vec<ShapeAt> = Vec::with_capacity(nodes.len());
        for (name, node) in nodes {
            let Some(i) = s.nodes.iter().position(|n| n == node) else {
                let mut list: Vec<String> =
                    s.nodes.iter().take(20).map(|n| n.to_string()).collect();
                if s.nodes.len() > 20 {
                    list.push(format!("… ({} nodes)", s.nodes.len()));
                }
                return Err(err(
                    &format!("fuselage.nodes.{name}"),
                    Some(55),
                    Some(line),
                    format!(
                        "node {node} is not in mode {mode}'s shape; its nodes: {}",
                        list.join(", ")
                    ),
                ));
            };
            let v = |k: usize| s.value(i, k).map_or(f64::NAN, |c| c.re) * scale;
            let t = Vector3::new(v(0), v(1), v(2));
            let r = (ndv == 6).then(|| Vector3::new(v(3), v(4), v(5)));
            if t.iter().chain(r.iter().flatten()).any(|x| !x.is_finite()) {
                return Err(err(
                    &format!("fuselage.nodes.{name}"),
                    Some(55),
                    Some(line),
                    format!("node {node}'s shape in mode {mode} is not finite after renormalising by modal mass {modal_mass}"),
                ));
            }
            shapes.push((name.clone(), t, r));
        }
        // The order typed modes have (a TOML table's keys, sorted).
        shapes.sort_by(|a, b| a.0.cmp(&b.0));
        modes.push(ElasticMode {
            frequency_hz,
            damping_ratio: zeta,
            modal_mass: 1.0,
            shapes,
        });
        sources.push((mode, line));
        per_node.push(ndv);
    }
    Ok(UffModes {
        modes,
        sources,
        values_per_node: per_node,
    })
}
