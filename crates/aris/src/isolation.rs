//! Isolation efficiency of a rig's isolator at given frequencies.
//!
//! `η(ω) = 1 − |T(ω)| / |T_rigid(ω)|`, with `T = M_F z̈_F / F_R` the fuselage-c.g.
//! transmissibility and `T_rigid` that of the same rig with the isolator replaced by a rigid
//! link ([`crate::rig::Rig::rigid_model`]); for a free-free rig `T_rigid = M_F / (M_R + M_F)`
//! at every frequency. η = 1 is perfect isolation, η = 0 no better than a rigid mount, η < 0
//! amplification.

use crate::error::Result;
use crate::frf::frequency_response;
use crate::rig::{Rig, INPUT, TRANSMISSIBILITY};
use crate::system::LinearModel;

/// Isolation at one frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Isolation {
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// |T| with the isolator.
    pub transmissibility: f64,
    /// arg T, degrees.
    pub phase_deg: f64,
    /// |T_rigid|.
    pub rigid_transmissibility: f64,
    /// 1 − |T| / |T_rigid|.
    pub isolation_efficiency: f64,
}

/// Isolation of the rig model `isolated` (built by [`Rig::model`]) at each frequency.
pub fn isolation(
    rig: &Rig,
    isolated: &LinearModel,
    frequencies_hz: &[f64],
) -> Result<Vec<Isolation>> {
    let rigid = rig.rigid_model()?;
    let t = frequency_response(
        isolated,
        &[(
            isolated.output_index(TRANSMISSIBILITY)?,
            isolated.input_index(INPUT)?,
        )],
        frequencies_hz,
    )?;
    let r = frequency_response(&rigid, &[(0, 0)], frequencies_hz)?;
    Ok(frequencies_hz
        .iter()
        .zip(t.channels[0].values.iter().zip(&r.channels[0].values))
        .map(|(&f, (tv, rv))| Isolation {
            frequency_hz: f,
            transmissibility: tv.norm(),
            phase_deg: tv.im.atan2(tv.re).to_degrees(),
            rigid_transmissibility: rv.norm(),
            isolation_efficiency: 1.0 - tv.norm() / rv.norm(),
        })
        .collect())
}
