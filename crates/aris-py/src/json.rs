//! The CLI's JSON documents, built the same way (`serde_json::json!` from the library's values),
//! so that `aris.Model.tune()` and `aris tune --json` give the same numbers by construction;
//! and their conversion to Python objects.

use aris_lib::config::Model;
use aris_lib::isolator::Isolator;
use aris_lib::tuning::IsolatorTuning;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::{json, Value};

/// The ratio the paper's tuning equations use (Q_R = R_D/e or Q_A = A_p/A_s).
fn ratio(iso: &Isolator) -> f64 {
    match iso {
        Isolator::Mechanical(m) => m.lever_ratio(),
        Isolator::Hydraulic(h) => h.area_ratio(),
    }
}

/// `aris tune --json`'s `isolators`, one object per isolator.
pub fn tunings(tunings: &[IsolatorTuning], target_hz: Option<f64>) -> Value {
    let isolators: Vec<Value> = tunings
        .iter()
        .enumerate()
        .map(|(k, t)| {
            json!({
                "index": k,
                "name": t.name,
                "type": t.isolator.type_name(),
                "m_d_kg": t.isolator.pendulum_mass(),
                "ratio": ratio(&t.isolator),
                "k_tot_n_per_m": t.isolator.k_tot(),
                "antiresonance_hz": {
                    "model": t.model_hz(),
                    "model_undamped": t.model_undamped_hz(),
                    "exact": t.closed_form.exact_hz.first(),
                    "simplified": t.closed_form.simplified_hz,
                    "simplified_variant": t.closed_form.variant.map(|v| v.1),
                },
                "equations": {
                    "exact": t.closed_form.exact_equation,
                    "simplified": t.closed_form.simplified_equation,
                    "simplified_variant": t.closed_form.variant.map(|v| v.0),
                },
                "all_antiresonances_hz": {
                    "model": t.model.antiresonances.iter().map(|z| z.frequency_hz).collect::<Vec<_>>(),
                    "model_undamped": t.model_undamped.antiresonances.iter().map(|z| z.frequency_hz).collect::<Vec<_>>(),
                    "exact": t.closed_form.exact_hz,
                },
                "antiresonance_damping_ratio": t.model.lowest().map(|z| z.damping_ratio),
                "stages": aris_lib::stage::stages_of(&t.isolator).iter().map(|s| json!({
                    "m_kg": s.m, "k_n_per_m": s.k, "c_n_s_per_m": s.c,
                    "frequency_hz": s.frequency_hz(),
                })).collect::<Vec<_>>(),
                "antiresonances_sorted_hz": {
                    "model": t.model_all_hz(),
                    "model_undamped": t.model_undamped_all_hz(),
                    "one_stage_closed_form": t.stage_closed_form_hz,
                },
                "target_hz": target_hz,
                "pendulum_mass_kg": t.pendulum_mass.map(|p| json!({
                    "exact": p.exact_kg,
                    "simplified": p.simplified_kg,
                    "simplified_variant": p.variant.map(|v| v.1),
                })),
            })
        })
        .collect();
    json!({ "isolators": isolators })
}

/// `aris modes --json` less `file`.
pub fn modes(m: &aris_lib::modes::Modes) -> Value {
    let modes: Vec<Value> = m
        .modes
        .iter()
        .enumerate()
        .map(|(k, md)| {
            json!({
                "index": k + 1,
                "frequency_hz": md.frequency_hz,
                "damped_frequency_hz": md.damped_frequency_hz,
                "damping_ratio": md.damping_ratio,
                "eigenvalue": { "re": md.eigenvalue.re, "im": md.eigenvalue.im },
                "shape": m.coordinates.iter().zip(&md.shape).map(|(c, v)| json!({
                    "coordinate": c,
                    "re": v.re,
                    "im": v.im,
                    "magnitude": v.norm(),
                    "phase_deg": v.im.atan2(v.re).to_degrees(),
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    let rigid: Vec<Value> = m
        .rigid_body
        .iter()
        .map(|s| {
            json!({ "shape": m.coordinates.iter().zip(s).map(|(c, v)| json!({"coordinate": c, "value": v})).collect::<Vec<_>>() })
        })
        .collect();
    json!({
        "coordinates": m.coordinates,
        "modes": modes,
        "rigid_body_modes": rigid,
        "method": format!("{:?}", m.method),
    })
}

/// The model's kind as a word.
pub fn kind(model: &Model) -> &'static str {
    match model.kind {
        aris_lib::config::Kind::Rig(_) => "rig",
        aris_lib::config::Kind::System(_) => "system",
        aris_lib::config::Kind::Generic => "generic",
    }
}

/// A JSON value as the Python object `json.loads` would give (dict, list, float, int, str,
/// bool, None).
pub fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}
