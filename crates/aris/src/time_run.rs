//! A model file's time run: what every front-end's `time` (the CLI's `aris time`, the Python
//! package's `Model.time`, the web studio's panel) shares, so none of them decides it itself.
//!
//! - The **isolation case** of Figs. 12/13 (Braun 1980, section 4): a sinusoid at the lowest
//!   antiresonance (transmission zero, `zeros::path_zeros`) of the path from the first input to
//!   the model's first default channel.
//! - The **default span**: from the steady state 5 periods of the lowest excitation frequency;
//!   from rest 5 slowest time constants τ (`time::slowest_time_constant`), at least 5 periods and
//!   at most 60 s (20 periods when the model has no decaying mode); the step 1/64 of the highest
//!   excitation frequency's period.
//! - The file's **time channels** (`config::Model::time_channels`) in their display units:
//!   samples and complex steady-state amplitudes per harmonic, each the SI value × the channel's
//!   scale.
//!
//! Errors name no front-end's flag: a front-end adds how to give a frequency in its own terms.

use crate::config::{Model, Source, TimeChannel};
use crate::error::{Error, Result};
use crate::frf::C64;
use crate::time::{
    simulate_outputs, slowest_time_constant, steady_state, Excitation, TimeHistory, TimeMethod,
    TimeOptions,
};
use crate::zeros::path_zeros;

/// The isolation case's frequency (Hz): the lowest antiresonance of the path from input 0 to
/// the model's first default channel. [`Error::InvalidModel`] when the model has no outputs or
/// that path has no antiresonance (the message says which).
pub fn isolation_case_hz(model: &Model) -> Result<f64> {
    let lm = &model.linear;
    let name = model
        .default_channels()
        .into_iter()
        .next()
        .ok_or_else(|| Error::InvalidModel {
            message: "the model has no outputs, so no antiresonance to excite at".into(),
            span: None,
        })?;
    let z = path_zeros(lm, lm.output_index(&name)?, 0)?;
    z.lowest()
        .map(|z| z.frequency_hz)
        .ok_or_else(|| Error::InvalidModel {
            message: format!(
                "the path {} → {name} has no antiresonance to excite at",
                lm.inputs()[0].name
            ),
            span: None,
        })
}

/// The run's duration and step (s): the given ones, else the defaults of the module doc
/// (which need the excitation's lowest and highest frequency, and τ from rest).
pub fn default_span(
    model: &Model,
    exc: &Excitation,
    from_rest: bool,
    duration: Option<f64>,
    dt: Option<f64>,
) -> Result<(f64, f64)> {
    let fmin = exc
        .harmonics
        .iter()
        .map(|h| h.frequency_hz)
        .fold(f64::INFINITY, f64::min);
    let fmax = exc
        .harmonics
        .iter()
        .map(|h| h.frequency_hz)
        .fold(0.0, f64::max);
    let duration = match duration {
        Some(d) => d,
        None if from_rest => slowest_time_constant(&model.linear)?
            .map_or(20.0 / fmin, |t| (5.0 * t).clamp(5.0 / fmin, 60.0)),
        None => 5.0 / fmin,
    };
    Ok((duration, dt.unwrap_or(1.0 / (64.0 * fmax))))
}

/// A time channel's samples and steady state, in the channel's display units.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSeries {
    /// The channel (name, unit, source, scale).
    pub channel: TimeChannel,
    /// Samples at the run's times, × the channel's scale.
    pub samples: Vec<f64>,
    /// Complex steady-state amplitude per harmonic of the excitation, × the channel's scale.
    pub steady: Vec<C64>,
}

/// Simulates the run and maps the model's outputs onto the chosen time channels. Only the
/// outputs those channels read are computed ([`simulate_outputs`]): the returned history
/// holds their samples, the input and the times; the other outputs read as not requested.
pub fn channel_series(
    model: &Model,
    exc: &Excitation,
    opts: &TimeOptions,
    chosen: Vec<TimeChannel>,
) -> Result<(TimeHistory, Vec<ChannelSeries>)> {
    let read: Vec<usize> = chosen
        .iter()
        .filter_map(|c| match c.source {
            Source::Output(o) => Some(o),
            Source::Input => None,
        })
        .collect();
    let th = simulate_outputs(&model.linear, exc, opts, TimeMethod::Auto, &read)?;
    let ys = steady_state(&model.linear, exc)?;
    let data = chosen
        .into_iter()
        .map(|c| {
            let (samples, steady): (Vec<f64>, Vec<C64>) = match c.source {
                Source::Input => (
                    th.input.iter().map(|v| v * c.scale).collect(),
                    exc.harmonics
                        .iter()
                        .map(|h| C64::from_polar(h.amplitude * c.scale, h.phase_deg.to_radians()))
                        .collect(),
                ),
                Source::Output(o) => (
                    th.output(o)?.iter().map(|v| v * c.scale).collect(),
                    ys[o].iter().map(|y| y * c.scale).collect(),
                ),
            };
            Ok(ChannelSeries {
                channel: c,
                samples,
                steady,
            })
        })
        .collect::<Result<_>>()?;
    Ok((th, data))
}
