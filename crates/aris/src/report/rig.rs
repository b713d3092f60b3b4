//! The rig report: the paper's uniaxial functional model (section 6) with one isolator.

use serde::Serialize;

use super::figure::{
    Figure, FrfFigure, FrfSeries, Marker, MarkerKind, Plot, SpectrumFigure, TimeChannelData,
    TimeFigure,
};
use super::{marked_resonances, ModesTable, ReportKind, ReportOptions, TuningRow};
use crate::config::{Model, RigModel, Source};
use crate::frf::{frequency_response, peak, sweep, C64};
use crate::isolation::{isolation, Isolation};
use crate::isolator::Isolator;
use crate::rig::{INPUT, TRANSMISSIBILITY};
use crate::time::{simulate, steady_state, Excitation, Start, TimeOptions};
use crate::tuning::tune;
use crate::{Error, Result};

/// The rig part of a [`super::Report`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RigReport {
    /// `"mechanical"` or `"hydraulic"`.
    pub isolator_type: String,
    /// The parameter table (Table 2 style).
    pub parameters: Vec<ParamRow>,
    /// The isolator's tuning.
    pub tuning: TuningRow,
    /// The full model's lowest antiresonance f_a, Hz (the report's reference frequency).
    pub antiresonance_hz: f64,
    /// Modes with damping ratio below 0.5, Hz (the marked resonances).
    pub resonances_hz: Vec<f64>,
    /// Isolation at f_a.
    pub at_antiresonance: IsolationAt,
    /// The transmissibility peak at the isolation-system resonance, searched in [f_a/4, f_a]:
    /// `(Hz, |T|)`.
    pub peak: (f64, f64),
    /// The rotor whose harmonics the report evaluates.
    pub rotor: RotorInfo,
    /// Isolation at each rotor harmonic.
    pub harmonics: Vec<HarmonicRow>,
    /// The isolation case F_R = 1000 N sin(2π f_a t): steady amplitude and phase per channel.
    pub isolation_case: Vec<SteadyChannel>,
}

/// One row of the parameter table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamRow {
    /// The paper's symbol.
    pub symbol: String,
    /// What it is.
    pub quantity: String,
    /// Its value.
    pub value: ParamValue,
    /// Its unit.
    pub unit: String,
    /// Where the value comes from.
    pub source: ParamSource,
}

/// A parameter's value: as written in the file, or a number of the model.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ParamValue {
    /// The text of the file's value.
    Written(String),
    /// A value of the model (SI).
    Number(f64),
}

/// Where a parameter's value comes from.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", content = "detail", rename_all = "snake_case")]
pub enum ParamSource {
    /// Written in the file.
    Given,
    /// Written in the file with a comment saying `ASSUMED` (the paper does not publish it).
    Assumed,
    /// Derived from other values, by the named relation.
    Derived(String),
    /// Absent from the file: the default 0.
    Default,
    /// Stage `n` (1-based) of `[[isolator.stage]]`.
    Stage(usize),
    /// The model's value, the file's text not given ([`ReportOptions::source`] `None`).
    Model,
}

/// Isolation at one frequency (see [`crate::isolation`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IsolationAt {
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// |T| with the isolator.
    pub transmissibility: f64,
    /// |T_rigid|.
    pub rigid_transmissibility: f64,
    /// 1 − |T| / |T_rigid|.
    pub isolation_efficiency: f64,
}

impl From<Isolation> for IsolationAt {
    fn from(s: Isolation) -> Self {
        IsolationAt {
            frequency_hz: s.frequency_hz,
            transmissibility: s.transmissibility,
            rigid_transmissibility: s.rigid_transmissibility,
            isolation_efficiency: s.isolation_efficiency,
        }
    }
}

/// The rotor of a report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RotorInfo {
    /// Blade count n.
    pub blades: u32,
    /// Speed, rpm.
    pub rpm: f64,
    /// Blade-passage frequency n·Ω, Hz.
    pub blade_passage_hz: f64,
    /// From the file's `[rotor]`; else assumed: four blades with 4Ω on the antiresonance.
    pub from_file: bool,
}

/// Isolation at one rotor harmonic.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HarmonicRow {
    /// k·n·Ω, Hz.
    pub frequency_hz: f64,
    /// The rotor's force amplitude, N.
    pub excitation: f64,
    /// |T| with the isolator.
    pub transmissibility: f64,
    /// |T_rigid|.
    pub rigid_transmissibility: f64,
    /// 1 − |T| / |T_rigid|.
    pub isolation_efficiency: f64,
}

/// Steady-state amplitude and phase of one channel: y = A sin(ωt + φ).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SteadyChannel {
    /// Channel name.
    pub name: String,
    /// Its unit.
    pub unit: String,
    /// A.
    pub amplitude: f64,
    /// φ against the excitation's sin(ωt), degrees.
    pub phase_deg: f64,
}

struct Param {
    key: &'static str,
    symbol: &'static str,
    unit: &'static str,
    what: &'static str,
}

const fn p(
    key: &'static str,
    symbol: &'static str,
    unit: &'static str,
    what: &'static str,
) -> Param {
    Param {
        key,
        symbol,
        unit,
        what,
    }
}

const RIG_PARAMS: &[Param] = &[
    p("m_f", "M_F", "kg", "fuselage mass"),
    p("m_r", "M_R", "kg", "rotor-transmission mass"),
    p("k_air", "k_air", "N/m", "air spring"),
    p("c_air", "c_air", "N s/m", "air-spring damping"),
    p("k_leaf_r", "k_leaf,R", "N/m", "leaf-spring guide of M_R"),
    p("c_leaf_r", "c_leaf,R", "N s/m", "its damping"),
    p("k_leaf_f", "k_leaf,F", "N/m", "leaf-spring guide of M_F"),
    p("c_leaf_f", "c_leaf,F", "N s/m", "its damping"),
];

const MECH_PARAMS: &[Param] = &[
    p("m_d", "M_D", "kg", "pendulum mass"),
    p("i_d", "I_D", "kg m²", "bar inertia"),
    p("r_d", "R_D", "m", "pendulum bar length"),
    p("e", "e", "m", "bearing distance"),
    p("k_d", "k_D", "N/m", "isolator spring"),
    p("c_d", "c_D", "N s/m", "isolator spring damping"),
    p(
        "zeta_tot",
        "ζ_tot",
        "–",
        "isolator damping ratio (sets c_D)",
    ),
    p("k_f", "k_F", "N/m", "fuselage-side bearing, radial"),
    p("c_f", "c_F", "N s/m", "its damping"),
    p("k_r", "k_R", "N/m", "gearbox-side bearing, radial"),
    p("c_r", "c_R", "N s/m", "its damping"),
    p("k_t", "k_T", "N m/rad", "bearing torsion (each of two)"),
    p("c_t", "c_T", "N m s/rad", "its damping"),
];

const HYD_PARAMS: &[Param] = &[
    p("m_d", "M_D", "kg", "pendulum mass"),
    p("a_p", "A_p", "m²", "primary bellows area"),
    p("a_s", "A_s", "m²", "secondary bellows area"),
    p("k_d", "k_D", "N/m", "isolator spring"),
    p("c_d", "c_D", "N s/m", "isolator spring damping"),
    p(
        "zeta_tot",
        "ζ_tot",
        "–",
        "isolator damping ratio (sets c_D)",
    ),
    p("k_p", "k_p", "N/m", "primary bellows"),
    p("k_s", "k_s", "N/m", "secondary bellows"),
    p("c_s", "c_s", "N s/m", "its damping"),
    p("k_z", "k_z", "N/m", "additional spring"),
    p("c_z", "c_z", "N s/m", "its damping"),
    p("k_v", "k_v", "N/m", "volume stiffness"),
    p("c_v", "c_v", "N s/m", "volume damping"),
];

/// A key's value as written and whether its line says ASSUMED.
struct Written {
    value: String,
    assumed: bool,
}

/// Finds `key = value  # comment` in `[table]` of the source (no TOML re-parse: comments).
fn written(source: &str, table: &str, key: &str) -> Option<Written> {
    let mut current = String::new();
    for line in source.lines() {
        let t = line.trim();
        if t.starts_with('[') {
            current = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            continue;
        }
        if current != table {
            continue;
        }
        let (code, comment) = match t.find('#') {
            Some(i) => (&t[..i], &t[i..]),
            None => (t, ""),
        };
        if let Some((k, v)) = code.split_once('=') {
            if k.trim() == key {
                return Some(Written {
                    value: v.trim().trim_matches('"').to_string(),
                    assumed: comment.contains("ASSUMED"),
                });
            }
        }
    }
    None
}

/// The model's SI value of a parameter key, for a table without the file's text.
fn model_value(rm: &RigModel, table: &str, key: &str) -> Option<f64> {
    let r = &rm.rig;
    let v = match (table, key, &rm.isolator) {
        ("rig", "m_f", _) => r.m_f,
        ("rig", "m_r", _) => r.m_r,
        ("rig", "k_air", _) => r.k_air,
        ("rig", "c_air", _) => r.c_air,
        ("rig", "k_leaf_r", _) => r.k_leaf_r,
        ("rig", "c_leaf_r", _) => r.c_leaf_r,
        ("rig", "k_leaf_f", _) => r.k_leaf_f,
        ("rig", "c_leaf_f", _) => r.c_leaf_f,
        ("isolator", "zeta_tot", _) => return rm.zeta_tot,
        ("isolator", k, Isolator::Mechanical(m)) => match k {
            "m_d" => m.m_d,
            "i_d" => m.i_d,
            "r_d" => m.r_d,
            "e" => m.e,
            "k_d" => m.k_d,
            "c_d" => m.c_d,
            "k_f" => m.k_f,
            "c_f" => m.c_f,
            "k_r" => m.k_r,
            "c_r" => m.c_r,
            "k_t" => m.k_t,
            "c_t" => m.c_t,
            _ => return None,
        },
        ("isolator", k, Isolator::Hydraulic(h)) => match k {
            "m_d" => h.m_d,
            "a_p" => h.a_p,
            "a_s" => h.a_s,
            "k_d" => h.k_d,
            "c_d" => h.c_d,
            "k_p" => h.k_p,
            "k_s" => h.k_s,
            "c_s" => h.c_s,
            "k_z" => h.k_z,
            "c_z" => h.c_z,
            "k_v" => h.k_v,
            "c_v" => h.c_v,
            _ => return None,
        },
        _ => return None,
    };
    Some(v)
}

fn params_table(source: Option<&str>, rm: &RigModel) -> Vec<ParamRow> {
    let mut rows = Vec::new();
    let iso_params = match rm.isolator {
        Isolator::Mechanical(_) => MECH_PARAMS,
        Isolator::Hydraulic(_) => HYD_PARAMS,
    };
    let c_d = match &rm.isolator {
        Isolator::Mechanical(m) => m.c_d,
        Isolator::Hydraulic(h) => h.c_d,
    };
    for (table, list) in [("rig", RIG_PARAMS), ("isolator", iso_params)] {
        for p in list {
            let found = match source {
                Some(s) => written(s, table, p.key),
                // Without the file's text: the model's value where this module can name it.
                None => None,
            };
            if source.is_none() {
                // Without the file's text: the model's value, given or default not known.
                if let Some(v) = model_value(rm, table, p.key) {
                    rows.push(ParamRow {
                        symbol: p.symbol.into(),
                        quantity: p.what.into(),
                        value: ParamValue::Number(v),
                        unit: p.unit.into(),
                        source: ParamSource::Model,
                    });
                }
                continue;
            }
            let (value, src) = match found {
                Some(w) if w.assumed => (ParamValue::Written(w.value), ParamSource::Assumed),
                Some(w) => (ParamValue::Written(w.value), ParamSource::Given),
                None if p.key == "c_d" && rm.zeta_tot.is_some() => (
                    ParamValue::Number(c_d),
                    ParamSource::Derived("derived: 2 ζ_tot √(k_tot M_R)".into()),
                ),
                None if p.key == "zeta_tot" => continue,
                None => (ParamValue::Written("0".into()), ParamSource::Default),
            };
            rows.push(ParamRow {
                symbol: p.symbol.into(),
                quantity: p.what.into(),
                value,
                unit: p.unit.into(),
                source: src,
            });
        }
    }
    for (j, st) in crate::stage::stages_of(&rm.isolator).iter().enumerate() {
        let n = j + 1;
        for (sym, what, v, unit) in [
            ("m", "stage mass", st.m, "kg"),
            ("k", "stage spring (to the pendulum mass)", st.k, "N/m"),
            ("c", "stage damping", st.c, "N s/m"),
        ] {
            rows.push(ParamRow {
                symbol: sym.into(),
                quantity: what.into(),
                value: ParamValue::Number(v),
                unit: unit.into(),
                source: ParamSource::Stage(n),
            });
        }
    }
    let iso = &rm.isolator;
    let (qname, q, eq) = match iso {
        Isolator::Mechanical(m) => ("Q_R = R_D/e", m.lever_ratio(), "Eq. 2"),
        Isolator::Hydraulic(h) => ("Q_A = A_p/A_s", h.area_ratio(), "Eq. 5"),
    };
    rows.push(ParamRow {
        symbol: qname.into(),
        quantity: "lever / area ratio".into(),
        value: ParamValue::Number(q),
        unit: "–".into(),
        source: ParamSource::Derived("derived".into()),
    });
    rows.push(ParamRow {
        symbol: "k_tot".into(),
        quantity: format!("total isolator stiffness ({eq})"),
        value: ParamValue::Number(iso.k_tot()),
        unit: "N/m".into(),
        source: ParamSource::Derived("derived".into()),
    });
    rows
}

/// The time history of the isolation case with the model's time channels (display units)
/// and each channel's steady-state amplitude and phase.
fn isolation_case(
    model: &Model,
    exc: &Excitation,
    opts: &TimeOptions,
) -> Result<(Vec<f64>, Vec<TimeChannelData>, Vec<SteadyChannel>)> {
    let th = simulate(&model.linear, exc, opts)?;
    let ys = steady_state(&model.linear, exc)?;
    let mut data = Vec::new();
    let mut steady = Vec::new();
    for c in model.time_channels() {
        let (samples, y0): (Vec<f64>, C64) = match c.source {
            Source::Input => (
                th.input.iter().map(|v| v * c.scale).collect(),
                exc.harmonics
                    .first()
                    .map(|h| C64::from_polar(h.amplitude * c.scale, h.phase_deg.to_radians()))
                    .unwrap_or_default(),
            ),
            Source::Output(o) => (
                th.output(o)?.iter().map(|v| v * c.scale).collect(),
                ys[o].first().map(|y| y * c.scale).unwrap_or_default(),
            ),
        };
        steady.push(SteadyChannel {
            name: c.name.clone(),
            unit: c.unit.clone(),
            amplitude: y0.norm(),
            phase_deg: y0.im.atan2(y0.re).to_degrees(),
        });
        data.push(TimeChannelData {
            name: c.name,
            unit: c.unit,
            samples,
        });
    }
    Ok((th.t, data, steady))
}

pub(super) fn build(
    model: &Model,
    rm: &RigModel,
    options: &ReportOptions,
    title: &str,
) -> Result<(ModesTable, Vec<Figure>, ReportKind)> {
    let lm = &model.linear;
    let t = tune(model, None)?.remove(0);
    let fa = t.model_hz().ok_or_else(|| Error::InvalidModel {
        message: "the model has no antiresonance on the transmissibility path".into(),
        span: None,
    })?;
    let modes = crate::modes::modes(lm)?;
    // Rotor harmonics: the file's [rotor], or a four-bladed rotor tuned to f_a.
    let (rotor_exc, rotor) = match &model.rotor {
        Some(r) => (
            r.excitation(),
            RotorInfo {
                blades: r.blades,
                rpm: r.rpm,
                blade_passage_hz: r.blade_passage_hz(),
                from_file: true,
            },
        ),
        None => {
            let exc = Excitation::rotor(0, 4, fa * 60.0 / 4.0, &[1000.0, 300.0, 100.0], &[])?;
            let bp = exc.harmonics.first().map_or(fa, |h| h.frequency_hz);
            (
                exc,
                RotorInfo {
                    blades: 4,
                    rpm: fa * 15.0,
                    blade_passage_hz: bp,
                    from_file: false,
                },
            )
        }
    };
    let f_top = rotor_exc
        .harmonics
        .iter()
        .map(|h| h.frequency_hz)
        .chain(t.model_all_hz())
        .filter(|f| *f < 4.0 * fa)
        .fold(2.0 * fa, f64::max)
        * 1.15;
    let freqs = sweep(0.5, f_top, 3000, false)?;
    let o = lm.output_index(TRANSMISSIBILITY)?;
    let i = lm.input_index(INPUT)?;
    let frf = frequency_response(lm, &[(o, i)], &freqs)?;
    let rigid = frequency_response(&rm.rig.rigid_model()?, &[(0, 0)], &freqs)?;
    let (mag, ph) = (frf.channels[0].magnitude(), frf.channels[0].phase_deg());
    let (rmag, rph) = (rigid.channels[0].magnitude(), rigid.channels[0].phase_deg());
    let peak = peak(lm, o, i, 0.25 * fa, fa)?;
    let resonances = marked_resonances(&modes);
    let mut markers: Vec<Marker> = t
        .model_all_hz()
        .into_iter()
        .filter(|f| (freqs[0]..=f_top).contains(f))
        .map(|f| Marker {
            label: format!("antiresonance {f:.2} Hz"),
            frequency_hz: f,
            kind: MarkerKind::Antiresonance,
        })
        .collect();
    for &f in resonances
        .iter()
        .filter(|f| (freqs[0]..=f_top).contains(*f))
    {
        markers.push(Marker {
            label: "resonance".into(),
            frequency_hz: f,
            kind: MarkerKind::Resonance,
        });
    }
    for h in rotor_exc
        .harmonics
        .iter()
        .filter(|h| h.frequency_hz <= f_top)
    {
        markers.push(Marker {
            label: "rotor harmonic k·n·Ω".into(),
            frequency_hz: h.frequency_hz,
            kind: MarkerKind::Harmonic,
        });
    }
    let hf: Vec<f64> = rotor_exc.harmonics.iter().map(|h| h.frequency_hz).collect();
    let harm: Vec<Isolation> = isolation(&rm.rig, lm, &hf)?;
    let at_fa = isolation(&rm.rig, lm, &[fa])?[0];
    let iso_case = Excitation::single(0, fa, 1000.0);
    let opts = TimeOptions {
        dt: 1.0 / (64.0 * fa),
        duration: 5.0 / fa,
        start: Start::SteadyState,
    };
    let (th_t, chans, steady) = isolation_case(model, &iso_case, &opts)?;
    // The reference first, so that the isolator's curve lies on top where they coincide.
    let fig_t = FrfFigure {
        title: format!("{title}: fuselage-c.g. transmissibility T = M_F a_F / F_R"),
        magnitude_label: "|T|".into(),
        frequencies_hz: freqs,
        series: vec![
            FrfSeries {
                label: "rigid mount (reference)".into(),
                color_slot: Some(1),
                magnitude: rmag,
                phase_deg: rph,
            },
            FrfSeries {
                label: "with isolator".into(),
                color_slot: Some(0),
                magnitude: mag,
                phase_deg: ph,
            },
        ],
        log_x: false,
        markers,
    };
    let fig_time = TimeFigure {
        title: format!("Isolation case: F_R = 1000 N at f_a = {fa:.3} Hz, steady state"),
        t: th_t,
        channels: chans,
    };
    let harmonics: Vec<HarmonicRow> = harm
        .iter()
        .zip(&rotor_exc.harmonics)
        .map(|(s, h)| HarmonicRow {
            frequency_hz: s.frequency_hz,
            excitation: h.amplitude,
            transmissibility: s.transmissibility,
            rigid_transmissibility: s.rigid_transmissibility,
            isolation_efficiency: s.isolation_efficiency,
        })
        .collect();
    let spec_in: Vec<(f64, f64)> = rotor_exc
        .harmonics
        .iter()
        .map(|h| (h.frequency_hz, h.amplitude))
        .collect();
    let spec_out: Vec<(f64, f64)> = harmonics
        .iter()
        .map(|s| (s.frequency_hz, s.transmissibility * s.excitation))
        .collect();
    let spec_rigid: Vec<(f64, f64)> = harmonics
        .iter()
        .map(|s| (s.frequency_hz, s.rigid_transmissibility * s.excitation))
        .collect();
    let fig_s = SpectrumFigure {
        title: format!("{title}: rotor excitation in, fuselage response out"),
        y_label: "force amplitude / N".into(),
        series: vec![
            ("rotor excitation F_R".into(), spec_in),
            ("fuselage M_F a_F, rigid mount".into(), spec_rigid),
            ("fuselage M_F a_F, isolated".into(), spec_out),
        ],
        x_max_hz: hf.iter().cloned().fold(0.0, f64::max) * 1.15,
    };
    let figures = vec![
        Figure {
            name: "transmissibility".into(),
            plot: Plot::Frf(fig_t),
        },
        Figure {
            name: "time_history".into(),
            plot: Plot::Time(fig_time),
        },
        Figure {
            name: "spectrum".into(),
            plot: Plot::Spectrum(fig_s),
        },
    ];
    let kind = ReportKind::Rig(RigReport {
        isolator_type: rm.isolator.type_name().to_string(),
        parameters: params_table(options.source.as_deref(), rm),
        tuning: TuningRow::of(&t),
        antiresonance_hz: fa,
        resonances_hz: resonances,
        at_antiresonance: at_fa.into(),
        peak,
        rotor,
        harmonics,
        isolation_case: steady,
    });
    Ok((ModesTable::of(&modes), figures, kind))
}
