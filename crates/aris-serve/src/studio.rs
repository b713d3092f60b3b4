//! What the page shows, computed by the library: the file's parameters with their slider
//! ranges, and for a set of changed values the transmissibility sweep, the tuning (model zeros
//! beside Eqs. 2/3 or 5/6 with their numbers), the resonance, the rotor harmonics and a
//! steady-state time history. Plain data (serde), so the API and its tests read the same value.
//!
//! Nothing here does physics of its own: every number comes from `aris` (`tuning::tune`,
//! `frf::frequency_response`, `frf::peak`, `time::simulate`); this module only picks
//! the requests and formats the equations' inputs as text.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use aris::config::{Kind, Model};
use aris::isolator::Isolator;
use aris::params::ParameterSpace;
use aris::time::{Excitation, Start, TimeOptions};
use serde::{Deserialize, Serialize};

use crate::error::{ApiError, FileError};
use crate::ranges::{slider_range, SliderRange};

/// Points of the live sweep (the 2000-point target).
pub const SWEEP_POINTS: usize = 2000;
/// Largest sweep a request may ask for.
pub const MAX_SWEEP_POINTS: usize = 20_000;
/// Rotor assumed for marking harmonics when the file has no `[rotor]`: the BK 117's
/// four-blade rotor at 383 rpm (the two-frequency example's speed), 4Ω = 25.53 Hz.
pub const DEFAULT_BLADES: u32 = 4;
/// See [`DEFAULT_BLADES`].
pub const DEFAULT_RPM: f64 = 383.0;
/// Hub-force amplitude of the time history when the file has no `[rotor]`, N.
pub const DEFAULT_FORCE_N: f64 = 1000.0;
/// Harmonics k·n·Ω marked on the plot, k = 1..=this.
pub const HARMONICS_MARKED: u32 = 3;
/// Samples per period and periods of the time history.
const SAMPLES_PER_PERIOD: f64 = 40.0;
const PERIODS: f64 = 8.0;

/// One parameter as the page shows it.
#[derive(Debug, Clone, Serialize)]
pub struct ParamView {
    /// Its path (`isolator.m_d`).
    pub path: String,
    /// The file's value, SI.
    pub value: f64,
    /// Its unit.
    pub unit: String,
    /// Slider and number-field limits.
    pub range: SliderRange,
}

/// The file as the page shows it before any change.
#[derive(Debug, Clone, Serialize)]
pub struct ModelView {
    /// The file as given on the command line.
    pub file: String,
    /// Its `title`.
    pub title: Option<String>,
    /// `rig`, `system` or `generic`.
    pub kind: &'static str,
    /// The file's version (see [`Evaluation::version`]).
    pub version: u64,
    /// The parameters in file order.
    pub parameters: Vec<ParamView>,
    /// Default sweep range, Hz.
    pub sweep_from_hz: f64,
    /// See `sweep_from_hz`.
    pub sweep_to_hz: f64,
    /// The file's rotor (blades, rpm), or the assumed one.
    pub blades: u32,
    /// See `blades`.
    pub rpm: f64,
    /// Whether the rotor is the file's (`[rotor]`) or assumed for marking.
    pub rotor_from_file: bool,
}

/// What the page sends: changed values and view settings.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalRequest {
    /// Parameter path → value (SI). Values are JSON numbers; anything else is refused.
    #[serde(default)]
    pub values: BTreeMap<String, serde_json::Value>,
    /// Sweep start, Hz.
    pub from_hz: Option<f64>,
    /// Sweep end, Hz.
    pub to_hz: Option<f64>,
    /// Sweep points (default [`SWEEP_POINTS`]).
    pub points: Option<usize>,
    /// Rotor speed for the harmonics when the file has no `[rotor]`, rpm.
    pub rpm: Option<f64>,
    /// Blade count for the harmonics when the file has no `[rotor]`.
    pub blades: Option<u32>,
}

/// The transmissibility (or the model's first default channel) over the sweep.
#[derive(Debug, Clone, Serialize)]
pub struct FrfView {
    /// Channel name.
    pub channel: String,
    /// Its unit.
    pub unit: String,
    /// Frequencies, Hz.
    pub frequencies_hz: Vec<f64>,
    /// |H|.
    pub magnitude: Vec<f64>,
    /// arg H, degrees, unwrapped.
    pub phase_deg: Vec<f64>,
    /// Which path computed it (`small`, `direct`, `modal`) and why.
    pub method: String,
}

/// One isolator's tuning.
#[derive(Debug, Clone, Serialize)]
pub struct TuningView {
    /// Its name.
    pub name: String,
    /// `hydraulic` or `mechanical`.
    pub r#type: &'static str,
    /// The model's antiresonance (lowest transmission zero, damped), Hz = `aris tune`'s
    /// `antiresonance_hz.model`.
    pub model_hz: Option<f64>,
    /// The same, undamped, Hz.
    pub model_undamped_hz: Option<f64>,
    /// Eq. (2)/(5), Hz.
    pub exact_hz: Option<f64>,
    /// Eq. (3)/(6), Hz.
    pub simplified_hz: f64,
    /// `Eq. (5)` or `Eq. (2)`.
    pub exact_equation: &'static str,
    /// `Eq. (6)` or `Eq. (3)`.
    pub simplified_equation: &'static str,
    /// The equations with this design's numbers, one line each.
    pub equations: Vec<String>,
}

/// A rotor harmonic k·n·Ω.
#[derive(Debug, Clone, Serialize)]
pub struct HarmonicView {
    /// `4Ω` style label (k·n).
    pub label: String,
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// |H| of the plotted channel there.
    pub magnitude: f64,
}

/// The isolation-system resonance.
#[derive(Debug, Clone, Serialize)]
pub struct ResonanceView {
    /// Frequency of the transmissibility peak, Hz.
    pub frequency_hz: f64,
    /// |T| there.
    pub peak: f64,
}

/// One time-history channel.
#[derive(Debug, Clone, Serialize)]
pub struct TimeChannelView {
    /// Name (`acc_f`).
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Samples.
    pub samples: Vec<f64>,
}

/// The steady-state time history under the rotor's excitation.
#[derive(Debug, Clone, Serialize)]
pub struct TimeView {
    /// What drives it.
    pub excitation: String,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Channels.
    pub channels: Vec<TimeChannelView>,
}

/// Server time per part of one evaluation, ms.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Timing {
    /// Rebuilding the model with the values.
    pub model_ms: f64,
    /// Tuning (zeros and closed forms).
    pub tuning_ms: f64,
    /// The sweep.
    pub frf_ms: f64,
    /// Resonance and harmonics.
    pub marks_ms: f64,
    /// The time history.
    pub time_ms: f64,
    /// All of it.
    pub total_ms: f64,
}

/// Everything the page draws for one set of values.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    /// The file's version (bumped when the file on disk changes).
    pub version: u64,
    /// The values used (path → SI value), the changed ones and the file's.
    pub values: BTreeMap<String, f64>,
    /// Per isolator.
    pub tuning: Vec<TuningView>,
    /// The sweep.
    pub frf: FrfView,
    /// The resonance (rig files).
    pub resonance: Option<ResonanceView>,
    /// Why there is no resonance mark, if there is none.
    pub resonance_note: Option<String>,
    /// Rotor harmonics inside the sweep.
    pub harmonics: Vec<HarmonicView>,
    /// The time history, or why there is none.
    pub time: Result<TimeView, String>,
    /// Server time.
    pub timing: Timing,
}

fn kind_name(m: &Model) -> &'static str {
    match m.kind {
        Kind::Rig(_) => "rig",
        Kind::System(_) => "system",
        Kind::Generic => "generic",
    }
}

/// The page's view of a parsed file.
pub fn model_view(file: &str, space: &ParameterSpace, version: u64) -> ModelView {
    let base = space.base();
    let (blades, rpm, rotor_from_file) = match &base.rotor {
        Some(r) => (r.blades, r.rpm, true),
        None => (DEFAULT_BLADES, DEFAULT_RPM, false),
    };
    let (from, to) = default_band(base, blades, rpm);
    ModelView {
        file: file.to_string(),
        title: base.title.clone(),
        kind: kind_name(base),
        version,
        parameters: space
            .parameters()
            .iter()
            .map(|p| ParamView {
                path: p.path.clone(),
                value: p.value,
                unit: p.unit.to_string(),
                range: slider_range(p.value, p.unit),
            })
            .collect(),
        sweep_from_hz: from,
        sweep_to_hz: to,
        blades,
        rpm,
        rotor_from_file,
    }
}

/// A band around the file's antiresonance (or the blade-passage frequency): from a thirtieth
/// to four times it, so the resonance, the notch and 2nΩ are in view.
fn default_band(model: &Model, blades: u32, rpm: f64) -> (f64, f64) {
    let f_ref = aris::tuning::tune(model, None)
        .ok()
        .and_then(|t| t.first().and_then(|t| t.model_hz()))
        .filter(|f| f.is_finite() && *f > 0.0)
        .unwrap_or(blades as f64 * rpm / 60.0);
    (f_ref / 30.0, f_ref * 4.0)
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The changes a request asks for, as (index, value): each path must be a parameter of the
/// file and each value a JSON number.
pub fn changes(
    space: &ParameterSpace,
    values: &BTreeMap<String, serde_json::Value>,
) -> Result<Vec<(usize, f64)>, ApiError> {
    values
        .iter()
        .map(|(path, v)| {
            let i = space
                .index(path)
                .map_err(|e| ApiError::bad_request(e.to_string()))?;
            let x = v.as_f64().ok_or_else(|| {
                ApiError::bad_request(format!(
                    "{path}: `{v}` is not a number (give the value in SI units, e.g. 1.27)"
                ))
            })?;
            Ok((i, x))
        })
        .collect()
}

/// Evaluates the file with the request's values.
pub fn evaluate(
    file: &Path,
    source: &str,
    space: &ParameterSpace,
    version: u64,
    req: &EvalRequest,
) -> Result<Evaluation, ApiError> {
    let t0 = Instant::now();
    let changes = changes(space, &req.values)?;
    let model = space
        .model_with(&changes)
        .map_err(|e| ApiError::invalid(FileError::from_library(file, source, &e)))?;
    let mut timing = Timing {
        model_ms: ms(t0),
        ..Timing::default()
    };
    let mut values: BTreeMap<String, f64> = space
        .parameters()
        .iter()
        .map(|p| (p.path.clone(), p.value))
        .collect();
    for &(i, v) in &changes {
        values.insert(space.parameters()[i].path.clone(), v);
    }
    let analysis = |e: aris::Error| ApiError::analysis(e.to_string());

    let t = Instant::now();
    let tuning = match model.kind {
        Kind::Generic => vec![],
        _ => aris::tuning::tune(&model, None)
            .map_err(analysis)?
            .iter()
            .map(tuning_view)
            .collect::<Result<Vec<_>, _>>()
            .map_err(analysis)?,
    };
    timing.tuning_ms = ms(t);

    let (blades, rpm) = match &model.rotor {
        Some(r) => (r.blades, r.rpm),
        None => (
            req.blades.unwrap_or(DEFAULT_BLADES),
            req.rpm.unwrap_or(DEFAULT_RPM),
        ),
    };
    if blades == 0 || blades > 64 || !(rpm.is_finite() && rpm > 0.0 && rpm <= 1e5) {
        return Err(ApiError::bad_request(format!(
            "rotor {blades} blades at {rpm} rpm: give 1 to 64 blades and a speed above 0, at most 1e5 rpm"
        )));
    }
    let (def_from, def_to) = default_band(&model, blades, rpm);
    let from = req.from_hz.unwrap_or(def_from);
    let to = req.to_hz.unwrap_or(def_to);
    let points = req.points.unwrap_or(SWEEP_POINTS);
    if !(2..=MAX_SWEEP_POINTS).contains(&points) {
        return Err(ApiError::bad_request(format!(
            "{points} points: give 2 to {MAX_SWEEP_POINTS}"
        )));
    }
    let freqs = aris::frf::sweep(from, to, points, from > 0.0)
        .map_err(|e| ApiError::bad_request(e.to_string()))?;

    let t = Instant::now();
    let channel = model
        .default_channels()
        .into_iter()
        .next()
        .ok_or_else(|| ApiError::analysis("the model has no output to plot".into()))?;
    let out = model.linear.output_index(&channel).map_err(analysis)?;
    let r = aris::frf::frequency_response(&model.linear, &[(out, 0)], &freqs).map_err(analysis)?;
    let ch = &r.channels[0];
    let frf = FrfView {
        channel: channel.clone(),
        unit: ch.unit.clone(),
        magnitude: ch.magnitude(),
        phase_deg: ch.phase_deg(),
        frequencies_hz: r.frequencies_hz.to_vec(),
        method: format!("{:?}: {}", r.method.path, r.method.reason),
    };
    timing.frf_ms = ms(t);

    let t = Instant::now();
    // The isolation-system resonance: the largest |T| between f_a/4 and f_a, by
    // `frf::peak` on the band `metrics`' `resonance_hz` and `aris report` use.
    let (resonance, resonance_note) = match (&model.kind, tuning.first().and_then(|t| t.model_hz)) {
        (Kind::Rig(_), Some(fa)) => {
            let input = model
                .linear
                .input_index(aris::rig::INPUT)
                .map_err(analysis)?;
            match aris::frf::peak(&model.linear, out, input, 0.25 * fa, fa) {
                Ok((f, peak)) => (
                    Some(ResonanceView {
                        frequency_hz: f,
                        peak,
                    }),
                    None,
                ),
                Err(e) => (None, Some(e.to_string())),
            }
        }
        (Kind::Rig(_), None) => (
            None,
            Some("no antiresonance on the transmissibility path, so no resonance band".to_string()),
        ),
        _ => (
            None,
            Some("the resonance mark is drawn for rig files".to_string()),
        ),
    };
    let f1 = blades as f64 * rpm / 60.0;
    let hf: Vec<(u32, f64)> = (1..=HARMONICS_MARKED)
        .map(|k| (k, k as f64 * f1))
        .filter(|&(_, f)| f >= from && f <= to)
        .collect();
    let harmonics = if hf.is_empty() {
        vec![]
    } else {
        let fs: Vec<f64> = hf.iter().map(|h| h.1).collect();
        let h = aris::frf::frequency_response(&model.linear, &[(out, 0)], &fs).map_err(analysis)?;
        hf.iter()
            .zip(h.channels[0].magnitude())
            .map(|(&(k, f), m)| HarmonicView {
                label: format!("{}Ω", k * blades),
                frequency_hz: f,
                magnitude: m,
            })
            .collect()
    };
    timing.marks_ms = ms(t);

    let t = Instant::now();
    let time = time_view(&model, blades, rpm);
    timing.time_ms = ms(t);
    timing.total_ms = ms(t0);
    Ok(Evaluation {
        version,
        values,
        tuning,
        frf,
        resonance,
        resonance_note,
        harmonics,
        time,
        timing,
    })
}

fn time_view(model: &Model, blades: u32, rpm: f64) -> Result<TimeView, String> {
    let (exc, what) = match &model.rotor {
        Some(r) => (
            r.excitation(),
            format!(
                "the file's [rotor]: {} blades at {} rpm, harmonics of n·Ω = {:.4} Hz",
                r.blades,
                r.rpm,
                r.blade_passage_hz()
            ),
        ),
        None => {
            let f = blades as f64 * rpm / 60.0;
            (
                Excitation::single(0, f, DEFAULT_FORCE_N),
                format!(
                    "{DEFAULT_FORCE_N} N at n·Ω = {f:.4} Hz ({blades} blades at {rpm} rpm; assumed: the file has no [rotor])"
                ),
            )
        }
    };
    let f = exc
        .harmonics
        .iter()
        .map(|h| h.frequency_hz)
        .fold(f64::INFINITY, f64::min);
    let f_max = exc
        .harmonics
        .iter()
        .map(|h| h.frequency_hz)
        .fold(0.0, f64::max);
    let opts = TimeOptions {
        dt: 1.0 / (SAMPLES_PER_PERIOD * f_max),
        duration: PERIODS / f,
        start: Start::SteadyState,
    };
    // The file's time channels in display units, as every front-end maps them (the library's).
    let (th, series) = aris::time_run::channel_series(model, &exc, &opts, model.time_channels())
        .map_err(|e| e.to_string())?;
    let channels = series
        .into_iter()
        .map(|c| TimeChannelView {
            name: c.channel.name,
            unit: c.channel.unit,
            samples: c.samples,
        })
        .collect();
    Ok(TimeView {
        excitation: what,
        t: th.t,
        channels,
    })
}

/// Significant digits for the equations' numbers.
fn g(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let e = x.abs().log10().floor();
    if (-3.0..5.0).contains(&e) {
        let d = (4.0 - e).max(0.0) as usize;
        format!("{x:.d$}")
    } else {
        format!("{x:.4e}")
    }
}

fn tuning_view(t: &aris::tuning::IsolatorTuning) -> aris::Result<TuningView> {
    let cf = &t.closed_form;
    let exact = cf.exact_hz.first().copied();
    let fx = |v: Option<f64>| v.map_or("–".into(), |v| format!("{v:.4} Hz"));
    let mut equations = Vec::new();
    match &t.isolator {
        Isolator::Hydraulic(h) => {
            let q = h.area_ratio();
            equations.push(format!(
                "Q = A_p/A_s = {} / {} = {}",
                g(h.a_p),
                g(h.a_s),
                g(q)
            ));
            equations.push(format!(
                "{}: M_D = k_tot (k_z/k_v + 1) / (ω_a² [(k_D + k_p + k_s Q²)/k_v + Q(Q−1)]), k_tot = k_D + k_p + Q²(k_s + k_z k_v/(k_z + k_v)) = {} N/m; M_D = {} kg, k_D = {} N/m, k_p = {} N/m, k_s = {} N/m, k_z = {} N/m, k_v = {} N/m → f_a = {}",
                cf.exact_equation,
                g(h.k_tot()),
                g(h.m_d),
                g(h.k_d),
                g(h.k_p),
                g(h.k_s),
                g(h.k_z),
                if h.k_v.is_finite() { g(h.k_v) } else { "∞".into() },
                fx(exact)
            ));
            equations.push(format!(
                "{}: f_a = (1/2π) √(k_tot / (M_D Q(Q−1))) with k_tot = k_D + k_p + Q²(k_s + k_z) = {} N/m → f_a = {:.4} Hz",
                cf.simplified_equation,
                g(h.k_tot_incompressible()),
                cf.simplified_hz
            ));
        }
        Isolator::Mechanical(m) => {
            let q = m.lever_ratio();
            equations.push(format!(
                "Q_R = R_D/e = {} / {} = {}",
                g(m.r_d),
                g(m.e),
                g(q)
            ));
            equations.push(format!(
                "{} (bar inertia I_D = {} kg m², bearings k_f = {} N/m, k_r = {} N/m, k_t = {} N m/rad): f_a = {}",
                cf.exact_equation,
                g(m.i_d),
                g(m.k_f),
                g(m.k_r),
                g(m.k_t),
                fx(exact)
            ));
            equations.push(format!(
                "{}: f_a = (1/2π) √(k_D / (M_D Q_R(Q_R − 1))) with k_D = {} N/m, M_D = {} kg → f_a = {:.4} Hz",
                cf.simplified_equation,
                g(m.k_d),
                g(m.m_d),
                cf.simplified_hz
            ));
            if let Some((label, v)) = cf.variant {
                equations.push(format!("{label}: f_a = {v:.4} Hz"));
            }
        }
    }
    if !aris::stage::stages_of(&t.isolator).is_empty() {
        equations.push(
            "the closed forms describe the isolator without its stages; the model's zeros include them"
                .into(),
        );
    }
    Ok(TuningView {
        name: t.name.clone(),
        r#type: t.isolator.type_name(),
        model_hz: t.model_hz(),
        model_undamped_hz: t.model_undamped_hz(),
        exact_hz: exact,
        simplified_hz: cf.simplified_hz,
        exact_equation: cf.exact_equation,
        simplified_equation: cf.simplified_equation,
        equations,
    })
}
