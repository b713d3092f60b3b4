//! The report of a generic lumped model: modes, the antiresonances of each default path, the
//! frequency response from the first input.

use serde::Serialize;

use super::figure::{Figure, FrfFigure, FrfSeries, Marker, MarkerKind, Plot};
use super::{ModesTable, ReportKind};
use crate::config::Model;
use crate::frf::{frequency_response, sweep};
use crate::Result;

/// The generic-model part of a [`super::Report`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GenericReport {
    /// Number of coordinates.
    pub coordinates: usize,
    /// Number of elements.
    pub elements: usize,
    /// The first path's lowest antiresonance, Hz.
    pub antiresonance_hz: Option<f64>,
    /// Every mode's natural frequency, Hz.
    pub resonances_hz: Vec<f64>,
    /// The antiresonances of each path from the first input.
    pub paths: Vec<PathRow>,
}

/// The antiresonances of one input → output path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathRow {
    /// Input name.
    pub input: String,
    /// Output name.
    pub output: String,
    /// Antiresonances by increasing frequency, Hz.
    pub antiresonances_hz: Vec<f64>,
}

pub(super) fn build(model: &Model, title: &str) -> Result<(ModesTable, Vec<Figure>, ReportKind)> {
    let lm = &model.linear;
    let modes = crate::modes::modes(lm)?;
    let names = model.default_channels();
    let outs: Vec<usize> = names
        .iter()
        .map(|n| lm.output_index(n))
        .collect::<Result<_>>()?;
    let zeros: Vec<_> = outs
        .iter()
        .map(|&o| crate::zeros::path_zeros(lm, o, 0))
        .collect::<Result<_>>()?;
    let fmax = modes
        .modes
        .iter()
        .map(|m| m.frequency_hz)
        .fold(1.0, f64::max);
    let fmin = modes
        .modes
        .iter()
        .map(|m| m.frequency_hz)
        .fold(fmax, f64::min);
    let freqs = sweep(fmin / 10.0, fmax * 10.0, 2000, true)?;
    let pairs: Vec<(usize, usize)> = outs.iter().map(|&o| (o, 0)).collect();
    let frf = frequency_response(lm, &pairs, &freqs)?;
    let mut markers = Vec::new();
    for z in zeros.iter().flat_map(|z| z.antiresonances.iter()) {
        markers.push(Marker {
            label: "antiresonance".into(),
            frequency_hz: z.frequency_hz,
            kind: MarkerKind::Antiresonance,
        });
    }
    for m in &modes.modes {
        markers.push(Marker {
            label: "resonance".into(),
            frequency_hz: m.frequency_hz,
            kind: MarkerKind::Resonance,
        });
    }
    let fig = FrfFigure {
        title: format!("{title}: frequency response from {}", lm.inputs()[0].name),
        magnitude_label: "amplitude".into(),
        series: frf
            .channels
            .iter()
            .map(|c| FrfSeries {
                label: format!("{} [{}]", c.output, c.unit),
                color_slot: None,
                magnitude: c.magnitude(),
                phase_deg: c.phase_deg(),
            })
            .collect(),
        frequencies_hz: freqs,
        log_x: true,
        markers,
    };
    let kind = ReportKind::Generic(GenericReport {
        coordinates: lm.coordinates().len(),
        elements: lm.elements().len(),
        antiresonance_hz: zeros
            .first()
            .and_then(|z| z.lowest())
            .map(|z| z.frequency_hz),
        resonances_hz: modes.modes.iter().map(|m| m.frequency_hz).collect(),
        paths: zeros
            .iter()
            .map(|z| PathRow {
                input: z.input.clone(),
                output: z.output.clone(),
                antiresonances_hz: z.antiresonances.iter().map(|a| a.frequency_hz).collect(),
            })
            .collect(),
    });
    Ok((
        ModesTable::of(&modes),
        vec![Figure {
            name: "frequency_response".into(),
            plot: Plot::Frf(fig),
        }],
        kind,
    ))
}
