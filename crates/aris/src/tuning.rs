//! Tuning of each isolator of a model: the antiresonance from the full model (the lowest
//! transmission zero of the path from the shaker force to the fuselage-c.g.
//! transmissibility) beside the paper's exact and simplified closed forms, and the pendulum
//! mass for a target frequency.

use crate::config::{Kind, Model};
use crate::error::Result;
use crate::isolator::{ClosedFormTuning, Isolator, PendulumMass};
use crate::rig;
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
    /// The paper's closed forms.
    pub closed_form: ClosedFormTuning,
    /// The pendulum mass for the target, if one was given.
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
                    pendulum_mass: target_hz.map(|t| iso.pendulum_mass_for(t)).transpose()?,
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
                .map(|t| r.isolator.pendulum_mass_for(t))
                .transpose()?;
            Ok(vec![IsolatorTuning {
                name: "isolator".into(),
                isolator: r.isolator.clone(),
                model: zeros,
                model_undamped: undamped,
                closed_form: r.isolator.closed_form_tuning()?,
                pendulum_mass,
            }])
        }
    }
}
