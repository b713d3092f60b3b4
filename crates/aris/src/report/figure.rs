//! Figure data: what a plot shows (curves, axes with their units, markers), not how it looks.
//! Colours, line styles and fonts are the renderer's (`aris-render`).

use serde::Serialize;

/// One figure of a report: a file name stem and its plot's data.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figure {
    /// File name stem, e.g. `"transmissibility"` (→ `transmissibility.png`, `.csv`).
    pub name: String,
    /// The plot's data.
    pub plot: Plot,
}

/// The kinds of plot a report draws.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Plot {
    /// Amplitude (log) over phase against frequency.
    Frf(FrfFigure),
    /// Stacked time histories.
    Time(TimeFigure),
    /// Line spectra: amplitude per frequency.
    Spectrum(SpectrumFigure),
    /// Curves on log–log axes.
    Curves(CurveFigure),
    /// A 3-D sketch of a nodal system's arrangement.
    Arrangement(ArrangementFigure),
}

/// A frequency response: amplitude and phase of each series over one frequency grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrfFigure {
    /// The plot's title.
    pub title: String,
    /// The amplitude axis' label with its unit.
    pub magnitude_label: String,
    /// The frequency grid, Hz.
    pub frequencies_hz: Vec<f64>,
    /// The curves, drawn in order (a later one lies on top).
    pub series: Vec<FrfSeries>,
    /// Logarithmic frequency axis.
    pub log_x: bool,
    /// Vertical marker lines.
    pub markers: Vec<Marker>,
}

/// One curve of an [`FrfFigure`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrfSeries {
    /// Legend label, with the unit where there is one.
    pub label: String,
    /// Which curve colour (position in the renderer's curve palette); `None`: by position.
    pub color_slot: Option<usize>,
    /// |H| per frequency.
    pub magnitude: Vec<f64>,
    /// arg H per frequency, degrees.
    pub phase_deg: Vec<f64>,
}

/// A vertical line at a frequency.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Marker {
    /// Legend label (one legend entry per kind: the first marker's label).
    pub label: String,
    /// Where, Hz.
    pub frequency_hz: f64,
    /// What it marks.
    pub kind: MarkerKind,
}

/// What a [`Marker`] marks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MarkerKind {
    /// An antiresonance of the model.
    Antiresonance,
    /// An isolator's tuning frequency (a nodal system's common antiresonance).
    Tuning,
    /// A resonance (a mode's natural frequency).
    Resonance,
    /// A rotor harmonic k·n·Ω.
    Harmonic,
}

/// Stacked time histories on one time grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeFigure {
    /// The plot's title.
    pub title: String,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// One panel per channel.
    pub channels: Vec<TimeChannelData>,
}

/// One channel of a [`TimeFigure`], in its display unit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeChannelData {
    /// Channel name, e.g. `dz_mm`.
    pub name: String,
    /// Its unit, e.g. `mm`.
    pub unit: String,
    /// Samples at [`TimeFigure::t`].
    pub samples: Vec<f64>,
}

/// Line spectra (the paper's Fig. 3).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpectrumFigure {
    /// The plot's title.
    pub title: String,
    /// The amplitude axis' label with its unit.
    pub y_label: String,
    /// `(label, [(frequency Hz, amplitude)])` per series.
    pub series: Vec<(String, Vec<(f64, f64)>)>,
    /// Right end of the frequency axis, Hz.
    pub x_max_hz: f64,
}

/// Curves on log–log axes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CurveFigure {
    /// The plot's title.
    pub title: String,
    /// x axis label with unit.
    pub x_label: String,
    /// y axis label with unit.
    pub y_label: String,
    /// `(label, [(x, y)])` per curve.
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

/// A nodal system's arrangement: gearbox, hub, isolator lines, fuselage c.g. and points, m.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArrangementFigure {
    /// The plot's title.
    pub title: String,
    /// Gearbox c.g., m.
    pub gearbox_cg: [f64; 3],
    /// Rotor hub, m.
    pub hub: [f64; 3],
    /// Fuselage c.g. (absent when the fuselage is clamped), m.
    pub fuselage_cg: Option<[f64; 3]>,
    /// The isolators, in the file's order.
    pub isolators: Vec<ArrangementIsolator>,
    /// Named fuselage points, m.
    pub points: Vec<(String, [f64; 3])>,
}

/// One isolator line of an [`ArrangementFigure`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArrangementIsolator {
    /// Its name.
    pub name: String,
    /// Gearbox attachment, m.
    pub gearbox_point: [f64; 3],
    /// Fuselage attachment, m.
    pub fuselage_point: [f64; 3],
    /// What links the two.
    pub link: ArrangementLink,
}

/// What an isolator line is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ArrangementLink {
    /// A hydraulic antiresonance isolator.
    Hydraulic,
    /// A mechanical (pendulum) antiresonance isolator.
    Mechanical,
    /// A plain strut.
    Strut,
}

impl Plot {
    /// Every marker of the plot (none for plots without markers).
    pub fn markers(&self) -> &[Marker] {
        match self {
            Plot::Frf(f) => &f.markers,
            _ => &[],
        }
    }
}
