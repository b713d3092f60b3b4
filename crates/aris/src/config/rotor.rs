//! The `[rotor]` table, which any kind of model file may give: the blade-passage excitation,
//! validated into a [`Rotor`] against the model's inputs.

use serde::Deserialize;
use toml::Spanned;

use crate::error::{Error, Result};
use crate::system::LinearModel;

/// `[rotor]`: the rotor's blade-passage excitation.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRotor {
    /// Blade count n.
    pub blades: Spanned<i64>,
    /// Rotor speed, rpm.
    pub rpm: Spanned<f64>,
    /// Amplitude of each harmonic k·n·Ω (k = 1, 2, …), in the input's unit (N).
    pub amplitudes: Spanned<Vec<f64>>,
    /// Phase of each harmonic, degrees (default 0).
    pub phases_deg: Option<Spanned<Vec<f64>>>,
    /// The input it drives (default: the model's first input, `f_r` for a rig).
    pub input: Option<Spanned<String>>,
}

/// The rotor's excitation: blade count, speed and the amplitude of each n·Ω harmonic.
#[derive(Debug, Clone, PartialEq)]
pub struct Rotor {
    /// Blade count n.
    pub blades: u32,
    /// Rotor speed, rpm.
    pub rpm: f64,
    /// Amplitude of harmonic k·n·Ω, k = 1, 2, …, in the input's unit.
    pub amplitudes: Vec<f64>,
    /// Phase of each harmonic, degrees.
    pub phases_deg: Vec<f64>,
    /// Index of the input it drives.
    pub input: usize,
}

impl Rotor {
    /// The excitation this rotor produces.
    pub fn excitation(&self) -> crate::time::Excitation {
        crate::time::Excitation::rotor(
            self.input,
            self.blades,
            self.rpm,
            &self.amplitudes,
            &self.phases_deg,
        )
        .expect("validated when the file was read")
    }

    /// n·Ω in Hz.
    pub fn blade_passage_hz(&self) -> f64 {
        self.blades as f64 * self.rpm / 60.0
    }
}

/// Validates `[rotor]` against the model's inputs.
pub(crate) fn rotor(raw: &Spanned<RawRotor>, linear: &LinearModel) -> Result<Rotor> {
    let r = raw.get_ref();
    let blades = *r.blades.get_ref();
    if !(1..=64).contains(&blades) {
        return Err(Error::InvalidParameter {
            key: "rotor.blades".into(),
            value: blades as f64,
            expected: "the blade count must be an integer from 1 to 64".into(),
            span: Some(r.blades.span()),
        });
    }
    let rpm = *r.rpm.get_ref();
    if !(rpm.is_finite() && (1.0..=1e5).contains(&rpm)) {
        return Err(Error::InvalidParameter {
            key: "rotor.rpm".into(),
            value: rpm,
            expected: "the rotor speed must be a finite number from 1 to 1e5 rpm".into(),
            span: Some(r.rpm.span()),
        });
    }
    let amplitudes = r.amplitudes.get_ref().clone();
    let amax = crate::time::MAX_AMPLITUDE;
    if amplitudes.is_empty()
        || amplitudes
            .iter()
            .any(|a| !a.is_finite() || *a < 0.0 || *a > amax)
    {
        return Err(Error::InvalidModel {
            message: format!("`rotor.amplitudes` must list at least one amplitude from 0 to {amax:e} (N), one per harmonic n·Ω, 2n·Ω, …"),
            span: Some(r.amplitudes.span()),
        });
    }
    let phases_deg = match &r.phases_deg {
        Some(p) => {
            if p.get_ref().len() != amplitudes.len() || p.get_ref().iter().any(|x| !x.is_finite()) {
                return Err(Error::InvalidModel {
                    message: format!(
                        "`rotor.phases_deg` must give one finite phase per amplitude ({} of them)",
                        amplitudes.len()
                    ),
                    span: Some(p.span()),
                });
            }
            p.get_ref().clone()
        }
        None => vec![0.0; amplitudes.len()],
    };
    let input = match &r.input {
        Some(name) => linear
            .input_index(name.get_ref())
            .map_err(|e| Error::InvalidModel {
                message: e.to_string(),
                span: Some(name.span()),
            })?,
        None => 0,
    };
    Ok(Rotor {
        blades: blades as u32,
        rpm,
        amplitudes,
        phases_deg,
        input,
    })
}
