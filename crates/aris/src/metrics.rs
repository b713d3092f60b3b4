//! Design metrics: the named numbers a study asks of each design.
//!
//! | name | file | unit | what |
//! |---|---|---|---|
//! | `antiresonance_hz` | rig | Hz | lowest transmission zero \|s\|/2π of F_R → M_F z̈_F, with damping (`aris tune`'s "model") |
//! | `antiresonance_undamped_hz` | rig | Hz | the same with all damping removed: Eq. (2) / (5) exactly |
//! | `antiresonance_hz.NAME`, `antiresonance_undamped_hz.NAME` | system | Hz | each isolator's, between the gearbox and fuselage masses (as `aris tune`) |
//! | `resonance_hz`, `peak_transmissibility` | rig | Hz, 1 | the isolation-system resonance: largest \|T\| between f_a/4 and f_a ([`crate::frf::peak`], as `aris report`) |
//! | `resonance_hz.AXIS`, `peak_transmissibility.AXIS` | system | Hz, 1 | the same on the diagonal channel of AXIS (fx fy fz mx my mz), f_a the first isolator's |
//! | `transmissibility.mP`, `isolation_efficiency.mP` | rig (with `[rotor]`) | 1 | \|T\| and η = 1 − \|T\|/\|T_rigid\| at m·Ω ([`crate::isolation`]); `4P` is 4 Ω |
//! | `transmissibility.AXIS.mP`, `isolation.AXIS.mP` | system (with `[rotor]`) | 1 | the same per axis, T_rigid from [`crate::nodal::NodalSystem::rigid_model`] |
//! | `stroke_mm_per_kn` | rig (with `[rotor]`) | mm/kN | \|Δz\| = \|z_F − z_R\| per unit hub force at n·Ω |
//! | `pressure_bar_per_kn` | hydraulic rig (with `[rotor]`) | bar/kN | \|Δp\| per unit hub force at n·Ω |
//! | `worst_isolation_over_rpm` (`.AXIS` for a system) | with `[rotor]` | 1 | min η at n·Ω over the rpm band of [`MetricOptions`] |
//! | `frf:CHANNEL@FREQ_HZ` | any | the channel's | \|H\| of output CHANNEL from the rotor's input (else the first input) at FREQ_HZ |
//!
//! Every value is checked finite; a design the engine cannot evaluate is an error, never NaN.
//! All frequency responses go through one internal function (`response`), the place where a
//! faster engine with the same meaning plugs in.

use crate::config::{Kind, Model};
use crate::error::{Error, Result};
use crate::frf::{frequency_response, FrequencyResponse};
use crate::isolator::Isolator;
use crate::nodal::{FUSELAGE_OUTPUTS, HUB_INPUTS};
use crate::rig::{INPUT, TRANSMISSIBILITY};
use crate::system::LinearModel;
use crate::tuning::{tune, IsolatorTuning};

/// The axis labels of a system's per-axis metrics, in the order of
/// [`crate::nodal::HUB_INPUTS`].
pub const AXES: [&str; 6] = ["fx", "fy", "fz", "mx", "my", "mz"];

/// Settings shared by the metrics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricOptions {
    /// The rotor-speed band of `worst_isolation_over_rpm`, as fractions of the file's rpm.
    pub rpm_band: (f64, f64),
    /// Rotor speeds evaluated over the band (evenly spaced, ends included).
    pub rpm_points: usize,
}

impl Default for MetricOptions {
    /// ±4 % rpm (the issue's 96 % to 104 %), 41 speeds.
    fn default() -> Self {
        Self {
            rpm_band: (0.96, 1.04),
            rpm_points: 41,
        }
    }
}

/// One metric.
#[derive(Debug, Clone, PartialEq)]
pub enum Metric {
    /// Antiresonance, Hz; `isolator` names a system's isolator; `damped` false: undamped.
    Antiresonance {
        /// A system's isolator.
        isolator: Option<String>,
        /// With the model's damping.
        damped: bool,
    },
    /// Isolation-system resonance (frequency of the peak), Hz.
    ResonanceHz {
        /// A system's axis.
        axis: Option<usize>,
    },
    /// Largest |T| at the isolation-system resonance.
    PeakTransmissibility {
        /// A system's axis.
        axis: Option<usize>,
    },
    /// |T| at m·Ω.
    Transmissibility {
        /// A system's axis.
        axis: Option<usize>,
        /// m of m·Ω (`4P`: 4).
        multiple: u32,
    },
    /// η at m·Ω.
    IsolationEfficiency {
        /// A system's axis.
        axis: Option<usize>,
        /// m of m·Ω.
        multiple: u32,
    },
    /// |Δz| per unit hub force at n·Ω, mm/kN.
    StrokeMmPerKn,
    /// |Δp| per unit hub force at n·Ω, bar/kN.
    PressureBarPerKn,
    /// Minimum η at n·Ω over the rpm band.
    WorstIsolationOverRpm {
        /// A system's axis.
        axis: Option<usize>,
    },
    /// |H| of an output at a frequency.
    Frf {
        /// Output index.
        output: usize,
        /// Output name.
        channel: String,
        /// Frequency, Hz.
        frequency_hz: f64,
    },
}

/// Largest m of an `mP` harmonic.
pub const MAX_MULTIPLE: u32 = 1000;

impl Metric {
    /// Parses a metric name for `model`; an unknown name is an error listing the valid ones,
    /// closest first.
    pub fn parse(name: &str, model: &Model) -> Result<Metric> {
        let m = parse(name, model);
        match m {
            Some(Ok(m)) => Ok(m),
            Some(Err(e)) => Err(e),
            None => {
                let mut names: Vec<String> = available(model).into_iter().map(|a| a.0).collect();
                names.sort_by_key(|n| strsim::levenshtein(n, name));
                Err(Error::UnknownName {
                    what: "metric".into(),
                    name: name.into(),
                    available: names.join(", "),
                })
            }
        }
    }

    /// Its canonical name.
    pub fn name(&self) -> String {
        let ax = |a: &Option<usize>| a.map_or(String::new(), |j| format!(".{}", AXES[j]));
        match self {
            Metric::Antiresonance { isolator, damped } => format!(
                "antiresonance{}_hz{}",
                if *damped { "" } else { "_undamped" },
                isolator.as_ref().map_or(String::new(), |n| format!(".{n}"))
            ),
            Metric::ResonanceHz { axis } => format!("resonance_hz{}", ax(axis)),
            Metric::PeakTransmissibility { axis } => format!("peak_transmissibility{}", ax(axis)),
            Metric::Transmissibility { axis, multiple } => {
                format!("transmissibility{}.{multiple}P", ax(axis))
            }
            Metric::IsolationEfficiency {
                axis: None,
                multiple,
            } => {
                format!("isolation_efficiency.{multiple}P")
            }
            Metric::IsolationEfficiency {
                axis: Some(j),
                multiple,
            } => format!("isolation.{}.{multiple}P", AXES[*j]),
            Metric::StrokeMmPerKn => "stroke_mm_per_kn".into(),
            Metric::PressureBarPerKn => "pressure_bar_per_kn".into(),
            Metric::WorstIsolationOverRpm { axis } => {
                format!("worst_isolation_over_rpm{}", ax(axis))
            }
            Metric::Frf {
                channel,
                frequency_hz,
                ..
            } => format!("frf:{channel}@{frequency_hz}"),
        }
    }

    /// Its unit.
    pub fn unit(&self, model: &Model) -> String {
        match self {
            Metric::Antiresonance { .. } | Metric::ResonanceHz { .. } => "Hz".into(),
            Metric::StrokeMmPerKn => "mm/kN".into(),
            Metric::PressureBarPerKn => "bar/kN".into(),
            Metric::Frf { output, .. } => model.linear.outputs()[*output].unit.clone(),
            _ => "1".into(),
        }
    }
}

fn axis_of(s: &str) -> Option<usize> {
    AXES.iter().position(|a| *a == s)
}

fn multiple_of(s: &str) -> Option<u32> {
    let m: u32 = s.strip_suffix('P')?.parse().ok()?;
    (1..=MAX_MULTIPLE).contains(&m).then_some(m)
}

fn needs_rotor(model: &Model, name: &str) -> Option<Result<Metric>> {
    model.rotor.is_none().then(|| {
        Err(Error::InvalidArgument {
            what: format!("metric `{name}`"),
            expected: "a rotor: the model file has no `[rotor]` (give one, or the study's rotor speed and blade count)".into(),
        })
    })
}

/// `None`: not a metric name for this model.
fn parse(name: &str, model: &Model) -> Option<Result<Metric>> {
    if let Some(rest) = name.strip_prefix("frf:") {
        let (ch, f) = rest.rsplit_once('@')?;
        let output = model.linear.output_index(ch).ok()?;
        let frequency_hz: f64 = f.parse().ok()?;
        if !(frequency_hz.is_finite() && frequency_hz >= 0.0) {
            return Some(Err(Error::InvalidArgument {
                what: format!("metric `{name}`"),
                expected: "a finite frequency >= 0 Hz after `@`".into(),
            }));
        }
        return Some(Ok(Metric::Frf {
            output,
            channel: ch.into(),
            frequency_hz,
        }));
    }
    let parts: Vec<&str> = name.split('.').collect();
    let harmonic = name.contains('P') && !name.starts_with("peak") || name.starts_with("worst");
    let stroke = matches!(parts[0], "stroke_mm_per_kn" | "pressure_bar_per_kn");
    match &model.kind {
        Kind::Generic => None,
        Kind::Rig(r) => {
            let m = match parts.as_slice() {
                ["antiresonance_hz"] => Metric::Antiresonance {
                    isolator: None,
                    damped: true,
                },
                ["antiresonance_undamped_hz"] => Metric::Antiresonance {
                    isolator: None,
                    damped: false,
                },
                ["resonance_hz"] => Metric::ResonanceHz { axis: None },
                ["peak_transmissibility"] => Metric::PeakTransmissibility { axis: None },
                ["transmissibility", m] => Metric::Transmissibility {
                    axis: None,
                    multiple: multiple_of(m)?,
                },
                ["isolation_efficiency", m] => Metric::IsolationEfficiency {
                    axis: None,
                    multiple: multiple_of(m)?,
                },
                ["stroke_mm_per_kn"] => Metric::StrokeMmPerKn,
                ["pressure_bar_per_kn"] if matches!(r.isolator, Isolator::Hydraulic(_)) => {
                    Metric::PressureBarPerKn
                }
                ["worst_isolation_over_rpm"] => Metric::WorstIsolationOverRpm { axis: None },
                _ => return None,
            };
            if harmonic || stroke {
                if let Some(e) = needs_rotor(model, name) {
                    return Some(e);
                }
            }
            Some(Ok(m))
        }
        Kind::System(s) => {
            let named = |n: &str| {
                s.isolators
                    .iter()
                    .any(|i| i.name == n && matches!(i.link, crate::nodal::Link::Isolator(_)))
            };
            let m = match parts.as_slice() {
                [a, n] if (*a == "antiresonance_hz" || *a == "antiresonance_undamped_hz") => {
                    if !named(n) {
                        return None;
                    }
                    Metric::Antiresonance {
                        isolator: Some(n.to_string()),
                        damped: *a == "antiresonance_hz",
                    }
                }
                ["resonance_hz", a] => Metric::ResonanceHz {
                    axis: Some(axis_of(a)?),
                },
                ["peak_transmissibility", a] => Metric::PeakTransmissibility {
                    axis: Some(axis_of(a)?),
                },
                ["transmissibility", a, m] => Metric::Transmissibility {
                    axis: Some(axis_of(a)?),
                    multiple: multiple_of(m)?,
                },
                ["isolation", a, m] => Metric::IsolationEfficiency {
                    axis: Some(axis_of(a)?),
                    multiple: multiple_of(m)?,
                },
                ["worst_isolation_over_rpm", a] => Metric::WorstIsolationOverRpm {
                    axis: Some(axis_of(a)?),
                },
                _ => return None,
            };
            if s.fuselage.fixed && !matches!(m, Metric::Antiresonance { .. }) {
                return Some(Err(Error::InvalidArgument {
                    what: format!("metric `{name}`"),
                    expected: "a free fuselage: its c.g. loads are the per-axis outputs, and this file clamps it (`fixed = true`)".into(),
                }));
            }
            if harmonic {
                if let Some(e) = needs_rotor(model, name) {
                    return Some(e);
                }
            }
            Some(Ok(m))
        }
    }
}

/// Every metric name valid for `model`, with its unit and what it is (harmonics listed for the
/// file's rotor, or for `4P`, `8P`, `12P` if it has none; `frf:` once per output at
/// `FREQ_HZ`).
pub fn available(model: &Model) -> Vec<(String, String, String)> {
    let mut out = Vec::new();
    let mut add = |n: String, u: &str, w: &str| out.push((n, u.to_string(), w.to_string()));
    let multiples: Vec<u32> = match &model.rotor {
        Some(r) => (1..=r.amplitudes.len() as u32)
            .map(|k| k * r.blades)
            .collect(),
        None => vec![4, 8, 12],
    };
    match &model.kind {
        Kind::Generic => {}
        Kind::Rig(r) => {
            add(
                "antiresonance_hz".into(),
                "Hz",
                "lowest transmission zero of F_R → M_F z̈_F (damped model, as `aris tune`)",
            );
            add(
                "antiresonance_undamped_hz".into(),
                "Hz",
                "the same without damping (Eq. 2 / 5)",
            );
            add(
                "resonance_hz".into(),
                "Hz",
                "frequency of the largest |T| between f_a/4 and f_a",
            );
            add(
                "peak_transmissibility".into(),
                "1",
                "largest |T| between f_a/4 and f_a",
            );
            for m in &multiples {
                add(
                    format!("transmissibility.{m}P"),
                    "1",
                    &format!("|T| at {m}·Ω"),
                );
                add(
                    format!("isolation_efficiency.{m}P"),
                    "1",
                    &format!("1 − |T|/|T_rigid| at {m}·Ω"),
                );
            }
            add(
                "stroke_mm_per_kn".into(),
                "mm/kN",
                "|z_F − z_R| per unit hub force at n·Ω",
            );
            if matches!(r.isolator, Isolator::Hydraulic(_)) {
                add(
                    "pressure_bar_per_kn".into(),
                    "bar/kN",
                    "|Δp| per unit hub force at n·Ω",
                );
            }
            add(
                "worst_isolation_over_rpm".into(),
                "1",
                "min isolation efficiency at n·Ω over the rpm band",
            );
        }
        Kind::System(s) => {
            for i in &s.isolators {
                if matches!(i.link, crate::nodal::Link::Isolator(_)) {
                    add(
                        format!("antiresonance_hz.{}", i.name),
                        "Hz",
                        "the isolator's antiresonance (damped, as `aris tune`)",
                    );
                    add(
                        format!("antiresonance_undamped_hz.{}", i.name),
                        "Hz",
                        "the same without damping (Eq. 2 / 5)",
                    );
                }
            }
            if !s.fuselage.fixed {
                for a in AXES {
                    add(
                        format!("resonance_hz.{a}"),
                        "Hz",
                        "frequency of the largest |T| of the axis between f_a/4 and f_a",
                    );
                    add(
                        format!("peak_transmissibility.{a}"),
                        "1",
                        "largest |T| of the axis between f_a/4 and f_a",
                    );
                    for m in &multiples {
                        add(
                            format!("transmissibility.{a}.{m}P"),
                            "1",
                            &format!("|T| of the axis at {m}·Ω"),
                        );
                        add(
                            format!("isolation.{a}.{m}P"),
                            "1",
                            &format!("isolation efficiency of the axis at {m}·Ω"),
                        );
                    }
                    add(
                        format!("worst_isolation_over_rpm.{a}"),
                        "1",
                        "min isolation of the axis at n·Ω over the rpm band",
                    );
                }
            }
        }
    }
    for o in model.linear.outputs() {
        add(
            format!("frf:{}@FREQ_HZ", o.name),
            &o.unit,
            "|H| from the rotor's (else the first) input",
        );
    }
    out
}

/// The one function through which studies evaluate frequency responses: today the direct
/// solve ([`frequency_response`]); the fast engine's plan, with the same meaning, goes here.
pub(crate) fn response(
    model: &LinearModel,
    pairs: &[(usize, usize)],
    frequencies_hz: &[f64],
) -> Result<FrequencyResponse> {
    frequency_response(model, pairs, frequencies_hz)
}

/// |T| and |T_rigid| of a rig (axis `None`) or a system's axis at each frequency.
pub(crate) fn transmissibility(
    model: &Model,
    axis: Option<usize>,
    frequencies_hz: &[f64],
) -> Result<Vec<(f64, f64)>> {
    let lm = &model.linear;
    let (isolated, rigid, pair) = match (&model.kind, axis) {
        (Kind::Rig(r), None) => {
            let pair = (lm.output_index(TRANSMISSIBILITY)?, lm.input_index(INPUT)?);
            (
                response(lm, &[pair], frequencies_hz)?,
                r.rig.rigid_model()?,
                (0, 0),
            )
        }
        (Kind::System(s), Some(j)) => {
            let pair = (
                lm.output_index(FUSELAGE_OUTPUTS[j])?,
                lm.input_index(HUB_INPUTS[j])?,
            );
            let rigid = s.rigid_model()?;
            let rpair = (
                rigid.output_index(FUSELAGE_OUTPUTS[j])?,
                rigid.input_index(HUB_INPUTS[j])?,
            );
            (response(lm, &[pair], frequencies_hz)?, rigid, rpair)
        }
        _ => {
            return Err(Error::InvalidArgument {
                what: "a transmissibility".into(),
                expected: "a rig file, or an axis of a system file".into(),
            })
        }
    };
    let r = response(&rigid, &[pair], frequencies_hz)?;
    Ok(isolated.channels[0]
        .values
        .iter()
        .zip(&r.channels[0].values)
        .map(|(t, r)| (t.norm(), r.norm()))
        .collect())
}

/// Per-design cache of the tuning (shared by several metrics).
struct Ctx<'a> {
    model: &'a Model,
    tunings: Option<Vec<IsolatorTuning>>,
}

impl Ctx<'_> {
    fn tuning(&mut self, isolator: Option<&str>) -> Result<&IsolatorTuning> {
        if self.tunings.is_none() {
            self.tunings = Some(tune(self.model, None)?);
        }
        let t = self.tunings.as_ref().expect("set above");
        match isolator {
            None => t.first(),
            Some(n) => t.iter().find(|t| t.name == n),
        }
        .ok_or_else(|| Error::NoTuning {
            reason: "the model has no isolator to tune".into(),
        })
    }

    fn antiresonance(&mut self, isolator: Option<&str>, damped: bool) -> Result<f64> {
        let t = self.tuning(isolator)?;
        let f = if damped {
            t.model_hz()
        } else {
            t.model_undamped_hz()
        };
        f.ok_or_else(|| Error::NoTuning {
            reason: format!(
                "the model of `{}` has no antiresonance on the transmissibility path",
                t.name
            ),
        })
    }

    fn peak(&mut self, axis: Option<usize>) -> Result<(f64, f64)> {
        let fa = self.antiresonance(None, true)?;
        let lm = &self.model.linear;
        let (o, i) = match axis {
            None => (lm.output_index(TRANSMISSIBILITY)?, lm.input_index(INPUT)?),
            Some(j) => (
                lm.output_index(FUSELAGE_OUTPUTS[j])?,
                lm.input_index(HUB_INPUTS[j])?,
            ),
        };
        crate::frf::peak(lm, o, i, 0.25 * fa, fa)
    }
}

fn rotor(model: &Model) -> Result<&crate::config::Rotor> {
    model.rotor.as_ref().ok_or_else(|| Error::InvalidArgument {
        what: "a rotor-harmonic metric".into(),
        expected: "a `[rotor]` in the model file".into(),
    })
}

/// Isolation efficiency at the blade-passage frequency n·Ω for each rotor speed.
pub fn isolation_over_rpm(model: &Model, axis: Option<usize>, rpms: &[f64]) -> Result<Vec<f64>> {
    let r = rotor(model)?;
    let f: Vec<f64> = rpms
        .iter()
        .map(|rpm| r.blades as f64 * rpm / 60.0)
        .collect();
    Ok(transmissibility(model, axis, &f)?
        .into_iter()
        .map(|(t, r)| 1.0 - t / r)
        .collect())
}

/// The metrics of one design, in order.
pub fn evaluate(model: &Model, metrics: &[Metric], options: &MetricOptions) -> Result<Vec<f64>> {
    let mut ctx = Ctx {
        model,
        tunings: None,
    };
    let mut out = Vec::with_capacity(metrics.len());
    for m in metrics {
        let v = match m {
            Metric::Antiresonance { isolator, damped } => {
                ctx.antiresonance(isolator.as_deref(), *damped)?
            }
            Metric::ResonanceHz { axis } => ctx.peak(*axis)?.0,
            Metric::PeakTransmissibility { axis } => ctx.peak(*axis)?.1,
            Metric::Transmissibility { axis, multiple } => {
                let f = *multiple as f64 * rotor(model)?.rpm / 60.0;
                transmissibility(model, *axis, &[f])?[0].0
            }
            Metric::IsolationEfficiency { axis, multiple } => {
                let f = *multiple as f64 * rotor(model)?.rpm / 60.0;
                let (t, r) = transmissibility(model, *axis, &[f])?[0];
                1.0 - t / r
            }
            Metric::StrokeMmPerKn | Metric::PressureBarPerKn => {
                let lm = &model.linear;
                let (name, scale) = if *m == Metric::StrokeMmPerKn {
                    // m/N → mm/kN: 1e3 mm/m · 1e3 N/kN
                    ("dz", 1e6)
                } else {
                    // Pa/N → bar/kN: 1e-5 bar/Pa · 1e3 N/kN
                    ("delta_p", 1e-2)
                };
                let pair = (lm.output_index(name)?, lm.input_index(INPUT)?);
                let f = rotor(model)?.blade_passage_hz();
                scale * response(lm, &[pair], &[f])?.channels[0].values[0].norm()
            }
            Metric::WorstIsolationOverRpm { axis } => {
                let rpm = rotor(model)?.rpm;
                let (lo, hi) = options.rpm_band;
                let n = options.rpm_points.max(2);
                let rpms: Vec<f64> = (0..n)
                    .map(|k| rpm * (lo + (hi - lo) * k as f64 / (n - 1) as f64))
                    .collect();
                isolation_over_rpm(model, *axis, &rpms)?
                    .into_iter()
                    .fold(f64::INFINITY, f64::min)
            }
            Metric::Frf {
                output,
                frequency_hz,
                ..
            } => {
                let input = model.rotor.as_ref().map_or(0, |r| r.input);
                response(&model.linear, &[(*output, input)], &[*frequency_hz])?.channels[0].values
                    [0]
                .norm()
            }
        };
        if !v.is_finite() {
            return Err(Error::Untrusted {
                what: format!("metric `{}`", m.name()),
                condition: format!("it evaluated to {v}"),
            });
        }
        out.push(v);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_metric_lists_the_valid_ones_closest_first() {
        let m = Model::from_toml(
            r#"
            [rig]
            m_r = 135.0
            m_f = 300.0
            [isolator]
            type = "hydraulic"
            m_d = 1.27
            a_p = 7.3e-3
            a_s = 1.0e-3
            k_d = 1.0e6
            k_v = "inf"
        "#,
        )
        .unwrap();
        let e = Metric::parse("antiresonanse_hz", &m)
            .unwrap_err()
            .to_string();
        assert!(e.contains("available: antiresonance_hz, "), "{e}");
        // Harmonic metrics need a rotor.
        let e = Metric::parse("isolation_efficiency.4P", &m)
            .unwrap_err()
            .to_string();
        assert!(e.contains("[rotor]"), "{e}");
        for a in available(&m) {
            let n = a.0.replace("FREQ_HZ", "10");
            if !n.contains('P')
                && !n.starts_with("stroke")
                && !n.starts_with("pressure")
                && !n.starts_with("worst")
            {
                assert_eq!(Metric::parse(&n, &m).unwrap().name(), n);
            }
        }
    }
}
