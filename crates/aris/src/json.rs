//! The JSON documents of `aris tune --json` and `aris modes --json` (less the `file` key the
//! CLI adds), built once here from the library's values so that the CLI and the Python
//! package (`aris.Model.tune()`, `.modes()`) give the same document by construction.
//!
//! Keys come out in alphabetical order (serde_json's default map is sorted). Units are in the key names (`_hz`, `_kg`, `_n_per_m`); every value is SI.

use serde_json::{json, Value};

use crate::isolator::Isolator;
use crate::tuning::IsolatorTuning;

/// The ratio the paper's tuning equations use (Q_R = R_D/e or Q_A = A_p/A_s).
fn ratio(iso: &Isolator) -> f64 {
    match iso {
        Isolator::Mechanical(m) => m.lever_ratio(),
        Isolator::Hydraulic(h) => h.area_ratio(),
    }
}

/// `aris tune --json`'s document less `file`: `{"isolators": [...]}`, one object per
/// isolator (index, name, type, M_D, the ratio Q_R or Q_A, k_tot, the antiresonance by the
/// model, undamped, Eqs. (2)/(3) or (5)/(6) exact and simplified, the stages and the
/// pendulum mass for `target_hz`).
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
                "stages": crate::stage::stages_of(&t.isolator).iter().map(|s| json!({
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

/// `aris modes --json`'s document less `file`: coordinates, the damped modes (natural and
/// damped frequency in Hz, damping ratio, eigenvalue in rad/s, the shape per coordinate), the
/// rigid-body modes and the method used.
pub fn modes(m: &crate::modes::Modes) -> Value {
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
