//! Tuning of each isolator of a model: the antiresonance from the full model (the lowest
//! transmission zero of the path from the shaker force to the fuselage-c.g.
//! transmissibility) beside the paper's exact and simplified closed forms, and the pendulum
//! mass for a target frequency. An isolator with spring–mass stages ([`crate::stage`]) lists
//! every antiresonance of the path, with the one-stage closed form beside them, and can be tuned
//! to two targets ([`tune_two_frequency`]).

use crate::config::{Kind, Model};
use crate::error::Result;
use crate::isolator::{ClosedFormTuning, Isolator, PendulumMass};
use crate::rig;
use crate::stage::{self, TwoFrequencyDesign, TwoFrequencyOptions};
use crate::zeros::{path_zeros, PathZeros};

/// One isolator's tuning.
#[derive(Debug, Clone, PartialEq)]
pub struct IsolatorTuning {
    /// Its name (`isolator` for a rig's single one).
    pub name: String,
    /// The isolator.
    pub isolator: Isolator,
    /// Zeros of the path F_R → M_F z̈_F of the assembled model, with its damping: complex
    /// zeros whose |s|/2π is reported.
    pub model: PathZeros,
    /// The same zeros with all damping removed: what Eqs. (2) and (5) describe exactly.
    pub model_undamped: PathZeros,
    /// The paper's closed forms, of the bare isolator (its stages removed).
    pub closed_form: ClosedFormTuning,
    /// For an isolator with exactly one stage: every undamped antiresonance by the one-stage
    /// closed form ([`crate::stage`]), Hz, ascending.
    pub stage_closed_form_hz: Option<Vec<f64>>,
    /// The pendulum mass for the target, if one was given. With stages, each equation's mass
    /// less the stages' dynamic mass `Σ m k/(k − m ω²)` at the target (exact: the stages enter
    /// the tuning condition only through it).
    pub pendulum_mass: Option<PendulumMass>,
}

impl IsolatorTuning {
    /// The model's antiresonance (lowest transmission zero), Hz.
    pub fn model_hz(&self) -> Option<f64> {
        self.model.lowest().map(|z| z.frequency_hz)
    }

    /// The undamped model's antiresonance, Hz (equals the exact equation).
    pub fn model_undamped_hz(&self) -> Option<f64> {
        self.model_undamped.lowest().map(|z| z.frequency_hz)
    }

    /// Every antiresonance of the model's path (damped), Hz, ascending.
    pub fn model_all_hz(&self) -> Vec<f64> {
        sorted(&self.model)
    }

    /// Every antiresonance of the undamped model's path, Hz, ascending.
    pub fn model_undamped_all_hz(&self) -> Vec<f64> {
        sorted(&self.model_undamped)
    }
}

fn sorted(z: &PathZeros) -> Vec<f64> {
    let mut v: Vec<f64> = z.antiresonances.iter().map(|z| z.frequency_hz).collect();
    v.sort_by(f64::total_cmp);
    v
}

/// The pendulum mass for a target, with the stages' dynamic mass taken off (see
/// [`IsolatorTuning::pendulum_mass`]): Eq. (2)/(5)'s mass less `Σ m k/(k − m ω²)` at the
/// target, exact because the stages enter the tuning condition only through it.
pub fn pendulum_mass_for(iso: &Isolator, target_hz: f64) -> Result<PendulumMass> {
    let mut p = iso.pendulum_mass_for(target_hz)?;
    let stages = stage::stages_of(iso);
    if stages.is_empty() {
        return Ok(p);
    }
    let x = (2.0 * std::f64::consts::PI * target_hz).powi(2);
    let dynamic: f64 = stages.iter().map(|s| s.m * s.k / (s.k - s.m * x)).sum();
    p.exact_kg -= dynamic;
    p.simplified_kg -= dynamic;
    if let Some((_, v)) = &mut p.variant {
        *v -= dynamic;
    }
    if !(p.exact_kg.is_finite() && p.exact_kg > 0.0) {
        return Err(crate::Error::NoTuning {
            reason: format!(
                "the stages' dynamic mass at {target_hz} Hz is {dynamic:.6e} kg, so the pendulum would need M_D = {:.6e} kg: no positive pendulum mass tunes this design there; use `--targets` to design the stage too",
                p.exact_kg
            ),
        });
    }
    Ok(p)
}

fn stage_closed_form(iso: &Isolator) -> Result<Option<Vec<f64>>> {
    if stage::stages_of(iso).len() == 1 {
        stage::one_stage_antiresonances_hz(iso).map(Some)
    } else {
        Ok(None)
    }
}

/// The isolators of a model, by name (`isolator` for a rig's single one).
fn named_isolators(model: &Model) -> Vec<(String, &Isolator)> {
    match &model.kind {
        Kind::Generic => vec![],
        Kind::Rig(r) => vec![("isolator".into(), &r.isolator)],
        Kind::System(sys) => sys
            .isolators
            .iter()
            .filter_map(|p| match &p.link {
                crate::nodal::Link::Isolator(iso) => Some((p.name.clone(), iso)),
                _ => None,
            })
            .collect(),
    }
}

/// Tunes every isolator of a model to two targets f₁ < f₂ with one stage each
/// ([`stage::two_frequency_tuning`]): `(name, design)` per isolator.
pub fn tune_two_frequency(
    model: &Model,
    f1_hz: f64,
    f2_hz: f64,
    opts: &TwoFrequencyOptions,
) -> Result<Vec<(String, TwoFrequencyDesign)>> {
    named_isolators(model)
        .into_iter()
        .map(|(name, iso)| Ok((name, stage::two_frequency_tuning(iso, f1_hz, f2_hz, opts)?)))
        .collect()
}

/// Tunes every isolator of a model; `target_hz` asks for the pendulum mass at that frequency.
pub fn tune(model: &Model, target_hz: Option<f64>) -> Result<Vec<IsolatorTuning>> {
    match &model.kind {
        Kind::Generic => Ok(vec![]),
        Kind::System(sys) => {
            // Each isolator's own antiresonance (the zero of its transfer stiffness, which
            // does not depend on the bodies) from the full isolator model between two
            // free masses: the gearbox's and the fuselage's.
            let m_f = if sys.fuselage.fixed {
                sys.gearbox.body.mass
            } else {
                sys.fuselage.body.mass
            };
            let rig = crate::rig::Rig::free_free(sys.gearbox.body.mass, m_f);
            let mut out = Vec::new();
            for placed in &sys.isolators {
                let crate::nodal::Link::Isolator(iso) = &placed.link else {
                    continue;
                };
                let lm = rig.model(iso)?;
                let o = lm.output_index(rig::TRANSMISSIBILITY)?;
                let i = lm.input_index(rig::INPUT)?;
                out.push(IsolatorTuning {
                    name: placed.name.clone(),
                    isolator: iso.clone(),
                    model: path_zeros(&lm, o, i)?,
                    model_undamped: path_zeros(&lm.without_damping(), o, i)?,
                    closed_form: iso.closed_form_tuning()?,
                    stage_closed_form_hz: stage_closed_form(iso)?,
                    pendulum_mass: target_hz.map(|t| pendulum_mass_for(iso, t)).transpose()?,
                });
            }
            Ok(out)
        }
        Kind::Rig(r) => {
            let lm = &model.linear;
            let o = lm.output_index(rig::TRANSMISSIBILITY)?;
            let i = lm.input_index(rig::INPUT)?;
            let zeros = path_zeros(lm, o, i)?;
            let undamped = path_zeros(&lm.without_damping(), o, i)?;
            let pendulum_mass = target_hz
                .map(|t| pendulum_mass_for(&r.isolator, t))
                .transpose()?;
            Ok(vec![IsolatorTuning {
                name: "isolator".into(),
                isolator: r.isolator.clone(),
                model: zeros,
                model_undamped: undamped,
                closed_form: r.isolator.closed_form_tuning()?,
                stage_closed_form_hz: stage_closed_form(&r.isolator)?,
                pendulum_mass,
            }])
        }
    }
}
