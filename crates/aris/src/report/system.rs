//! The report of a multi-axis nodal isolation system: per-axis transmissibility, isolation per
//! axis at each rotor harmonic, the transmissibility matrix at the blade-passage frequency, the
//! fuselage points, the modes, the isolators' tuning, the quasi-hinge study and the arrangement.

use serde::Serialize;

use super::figure::{
    ArrangementFigure, ArrangementIsolator, ArrangementLink, CurveFigure, Figure, FrfFigure,
    FrfSeries, Marker, MarkerKind, Plot,
};
use super::rig::RotorInfo;
use super::{marked_resonances, ModesTable, ReportKind};
use crate::config::Model;
use crate::frf::{frequency_response, sweep, FrequencyResponse};
use crate::isolator::Isolator;
use crate::nalgebra::Vector3;
use crate::nodal::{Link, NodalSystem, FUSELAGE_OUTPUTS, HUB_INPUTS};
use crate::tuning::tune;
use crate::{Error, Result};

/// The six load components, in the order of [`HUB_INPUTS`] and [`FUSELAGE_OUTPUTS`].
pub const AXIS_LABEL: [&str; 6] = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"];

/// The nodal-system part of a [`super::Report`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SystemReport {
    /// Gearbox mass, kg.
    pub gearbox_mass: f64,
    /// Fuselage mass, kg.
    pub fuselage_mass: f64,
    /// Number of the fuselage's elastic modes.
    pub elastic_modes: usize,
    /// The first isolator's undamped antiresonance (the isolators' common tuning), Hz.
    pub tuning_hz: Option<f64>,
    /// Each isolator's tuning, in the order of the model's isolators.
    pub tunings: Vec<super::TuningRow>,
    /// The isolator table, in the file's order.
    pub isolators: Vec<SystemIsolatorRow>,
    /// Modes with damping ratio below 0.5, Hz.
    pub resonances_hz: Vec<f64>,
    /// The rotor; [`RotorInfo::from_file`] false: four blades with 4Ω on the tuning
    /// (383 rpm when there is no tuning).
    pub rotor: RotorInfo,
    /// Per-axis isolation at the harmonics k·n·Ω, k = 1, 2, 3.
    pub harmonics: Vec<SystemHarmonic>,
    /// |fuselage c.g. load o / hub load j| at n·Ω: `matrix[o][j]`.
    pub matrix_at_blade_passage: [[f64; 6]; 6],
    /// Every (hub load j, fuselage load o) curve over the frequency grid of the
    /// transmissibility figure, in the order j·6 + o.
    pub matrix_frf: Vec<MatrixCurve>,
    /// Accelerations of the fuselage points per hub load at n·Ω (none without points).
    pub points: PointsTable,
    /// The quasi-hinge stiffness study.
    pub hinge: HingeStudy,
}

/// One row of the isolator table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SystemIsolatorRow {
    /// Its name.
    pub name: String,
    /// What it is.
    pub link: SystemLink,
    /// Model, exact and simplified antiresonance, Hz, of the tuning at its position in the
    /// tuning list (`None`: no tuning there).
    pub tuning_hz: Option<(Option<f64>, Option<f64>, f64)>,
    /// Gearbox attachment, m.
    pub gearbox_point: [f64; 3],
    /// Fuselage attachment, m.
    pub fuselage_point: [f64; 3],
    /// Its axis (unit vector).
    pub axis: [f64; 3],
    /// Quasi-hinge lateral stiffness, N/m.
    pub hinge_lateral: f64,
    /// Quasi-hinge bending stiffness, N m/rad.
    pub hinge_bending: f64,
}

/// What links an isolator row's two points.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SystemLink {
    /// An antiresonance isolator.
    Isolator {
        /// `"mechanical"` or `"hydraulic"`.
        isolator_type: String,
        /// Its pendulum mass, kg.
        pendulum_mass: f64,
    },
    /// A plain strut of axial stiffness k, N/m.
    Strut {
        /// Stiffness, N/m.
        k: f64,
    },
}

/// Per-axis isolation at one harmonic.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SystemHarmonic {
    /// k·n·Ω, Hz.
    pub frequency_hz: f64,
    /// |T_jj| per axis.
    pub transmissibility: [f64; 6],
    /// |T_rigid,jj| per axis.
    pub rigid_transmissibility: [f64; 6],
    /// 1 − |T_jj| / |T_rigid,jj| per axis.
    pub isolation_efficiency: [f64; 6],
}

/// One curve of the transmissibility matrix over frequency.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MatrixCurve {
    /// Hub load name.
    pub input: String,
    /// Fuselage load name.
    pub output: String,
    /// Magnitude per frequency.
    pub magnitude: Vec<f64>,
    /// Unwrapped phase per frequency, degrees.
    pub phase_deg: Vec<f64>,
}

/// The fuselage points' accelerations per hub load.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointsTable {
    /// Row names, `POINT.ax` etc.
    pub names: Vec<String>,
    /// `values[row][j]`: |acceleration / hub load j|.
    pub values: Vec<[f64; 6]>,
}

/// The residual transmissibility at the tuning frequency as every isolator's quasi-hinges
/// stiffen (the paper: secondary springs in the suspension impair the isolation).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HingeStudy {
    /// The frequency, Hz (the tuning, else n·Ω).
    pub frequency_hz: f64,
    /// Lateral stiffness with bending 0: `(N/m, residual |T_jj|/|T_rigid,jj| per axis)`.
    pub lateral: Vec<HingeCurve>,
    /// Bending stiffness with lateral 0 (only where the mode shapes carry rotations).
    pub bending: Option<Vec<HingeCurve>>,
}

/// One point of a [`HingeStudy`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HingeCurve {
    /// The hinge stiffness.
    pub stiffness: f64,
    /// Residual per axis.
    pub residual: [f64; 6],
}

fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn diag(frf: &FrequencyResponse, j: usize, n: usize) -> Vec<f64> {
    frf.channels[j * 6 + j]
        .values
        .iter()
        .take(n)
        .map(|v| v.norm())
        .collect()
}

#[allow(clippy::too_many_lines)]
pub(super) fn build(
    model: &Model,
    sys: &NodalSystem,
    _title: &str,
) -> Result<(ModesTable, Vec<Figure>, ReportKind)> {
    if sys.fuselage.fixed {
        return Err(Error::InvalidModel {
            message: "the report needs a free fuselage (its loads are the report's outputs); this file clamps it (`fixed = true`)".into(),
            span: None,
        });
    }
    let lm = &model.linear;
    let tunings = tune(model, None)?;
    let common: Option<f64> = tunings.first().and_then(|t| t.model_undamped_hz());
    let modes = crate::modes::modes(lm)?;
    let resonances = marked_resonances(&modes);
    // Rotor harmonics: the file's [rotor], else a four-bladed rotor on the isolators' tuning.
    let (blades, rpm, from_file) = match (&model.rotor, common) {
        (Some(r), _) => (r.blades, r.rpm, true),
        (None, Some(f)) => (4, f * 15.0, false),
        (None, None) => (4, 383.0, false),
    };
    let f1 = blades as f64 * rpm / 60.0;
    let hf: Vec<f64> = (1..=3).map(|k| k as f64 * f1).collect();
    let f_top = 2.2 * f1.max(common.unwrap_or(f1));
    let freqs = sweep(0.5, f_top, 2500, false)?;
    let outs: Vec<usize> = FUSELAGE_OUTPUTS
        .iter()
        .map(|n| lm.output_index(n))
        .collect::<Result<_>>()?;
    let ins: Vec<usize> = HUB_INPUTS
        .iter()
        .map(|n| lm.input_index(n))
        .collect::<Result<_>>()?;
    // Grouped by input: channel index = j * 6 + o.
    let pairs: Vec<(usize, usize)> = ins
        .iter()
        .flat_map(|&j| outs.iter().map(move |&o| (o, j)))
        .collect();
    let rigid_lm = sys.rigid_model()?;
    let mut all_f = freqs.clone();
    all_f.extend(&hf);
    let frf = frequency_response(lm, &pairs, &all_f)?;
    let rig = frequency_response(&rigid_lm, &pairs, &all_f)?;
    let n = freqs.len();
    let mut markers = Vec::new();
    if let Some(f) = common {
        markers.push(Marker {
            label: format!("isolator tuning {f:.2} Hz"),
            frequency_hz: f,
            kind: MarkerKind::Tuning,
        });
    }
    for &f in resonances.iter().filter(|f| **f <= f_top) {
        markers.push(Marker {
            label: "resonance".into(),
            frequency_hz: f,
            kind: MarkerKind::Resonance,
        });
    }
    for &f in hf.iter().filter(|f| **f <= f_top) {
        markers.push(Marker {
            label: "rotor harmonic k·n·Ω".into(),
            frequency_hz: f,
            kind: MarkerKind::Harmonic,
        });
    }
    let fig = FrfFigure {
        title: "Per-axis transmissibility T_jj = fuselage c.g. load j / hub load j".into(),
        magnitude_label: "|T_jj|".into(),
        series: (0..6)
            .map(|j| FrfSeries {
                label: format!("{} → {}", HUB_INPUTS[j], FUSELAGE_OUTPUTS[j]),
                color_slot: None,
                magnitude: diag(&frf, j, n),
                phase_deg: crate::frf::unwrap_phase_deg(&frf.channels[j * 6 + j].values[..n]),
            })
            .collect(),
        frequencies_hz: freqs,
        log_x: false,
        markers,
    };
    // Hinge stiffness: the residual at the tuning frequency as the quasi-hinges stiffen.
    let f_tune = common.unwrap_or(f1);
    let rig_t = frequency_response(&rigid_lm, &pairs, &[f_tune])?;
    let residual = |lateral: f64, bending: f64| -> Result<[f64; 6]> {
        let mut s2 = sys.clone();
        for i in &mut s2.isolators {
            i.hinge_lateral = lateral;
            i.hinge_bending = bending;
        }
        let r = frequency_response(&s2.model()?, &pairs, &[f_tune])?;
        let mut res = [0.0; 6];
        for (j, v) in res.iter_mut().enumerate() {
            *v =
                r.channels[j * 6 + j].values[0].norm() / rig_t.channels[j * 6 + j].values[0].norm();
        }
        Ok(res)
    };
    let lateral: Vec<HingeCurve> = (0..=24)
        .map(|i| 10f64.powf(1.0 + 6.0 * i as f64 / 24.0))
        .map(|k| {
            residual(k, 0.0).map(|residual| HingeCurve {
                stiffness: k,
                residual,
            })
        })
        .collect::<Result<_>>()?;
    let bending_ok = sys
        .fuselage
        .modes
        .iter()
        .all(|m| m.shapes.iter().all(|s| s.2.is_some()));
    let bending: Option<Vec<HingeCurve>> = if bending_ok {
        Some(
            (0..=24)
                .map(|i| 10f64.powf(6.0 * i as f64 / 24.0))
                .map(|k| {
                    residual(0.0, k).map(|residual| HingeCurve {
                        stiffness: k,
                        residual,
                    })
                })
                .collect::<Result<_>>()?,
        )
    } else {
        None
    };
    let mut curves: Vec<(String, Vec<(f64, f64)>)> = (0..6)
        .map(|j| {
            (
                format!("{}: lateral stiffness (N/m)", AXIS_LABEL[j]),
                lateral
                    .iter()
                    .map(|c| (c.stiffness, c.residual[j]))
                    .collect(),
            )
        })
        .collect();
    if let Some(b) = &bending {
        curves.push((
            "Fz: bending stiffness (N m/rad)".into(),
            b.iter()
                .map(|c| (c.stiffness.max(1.0), c.residual[2]))
                .collect(),
        ));
    }
    let hinge_fig = CurveFigure {
        title: format!("Residual transmissibility at {f_tune:.2} Hz over quasi-hinge stiffness"),
        x_label: "hinge stiffness of every isolator (lateral N/m, bending N m/rad)".into(),
        y_label: "|T_jj| / |T_rigid,jj|  (= 1 − η)".into(),
        series: curves,
    };
    let sketch = ArrangementFigure {
        title: "Arrangement (x forward, y left, z up; m)".into(),
        gearbox_cg: v3(&sys.gearbox.body.cg),
        hub: v3(&sys.gearbox.hub),
        fuselage_cg: (!sys.fuselage.fixed).then(|| v3(&sys.fuselage.body.cg)),
        isolators: sys
            .isolators
            .iter()
            .map(|i| ArrangementIsolator {
                name: i.name.clone(),
                gearbox_point: v3(&i.gearbox_point),
                fuselage_point: v3(&i.fuselage_point),
                link: match i.link {
                    Link::Isolator(Isolator::Hydraulic(_)) => ArrangementLink::Hydraulic,
                    Link::Isolator(Isolator::Mechanical(_)) => ArrangementLink::Mechanical,
                    Link::Strut { .. } => ArrangementLink::Strut,
                },
            })
            .collect(),
        points: sys
            .fuselage
            .points
            .iter()
            .map(|q| (q.name.clone(), v3(&q.position)))
            .collect(),
    };
    let matrix_frf: Vec<MatrixCurve> = (0..36)
        .map(|c| MatrixCurve {
            input: HUB_INPUTS[c / 6].to_string(),
            output: FUSELAGE_OUTPUTS[c % 6].to_string(),
            magnitude: frf.channels[c].values[..n]
                .iter()
                .map(|v| v.norm())
                .collect(),
            phase_deg: crate::frf::unwrap_phase_deg(&frf.channels[c].values[..n]),
        })
        .collect();
    let harmonics: Vec<SystemHarmonic> = hf
        .iter()
        .enumerate()
        .map(|(k, &f)| {
            let mut h = SystemHarmonic {
                frequency_hz: f,
                transmissibility: [0.0; 6],
                rigid_transmissibility: [0.0; 6],
                isolation_efficiency: [0.0; 6],
            };
            for j in 0..6 {
                let t = frf.channels[j * 6 + j].values[n + k].norm();
                let r = rig.channels[j * 6 + j].values[n + k].norm();
                h.transmissibility[j] = t;
                h.rigid_transmissibility[j] = r;
                h.isolation_efficiency[j] = 1.0 - t / r;
            }
            h
        })
        .collect();
    let mut matrix = [[0.0; 6]; 6];
    for (o, row) in matrix.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = frf.channels[j * 6 + o].values[n].norm();
        }
    }
    let mut points = PointsTable {
        names: Vec::new(),
        values: Vec::new(),
    };
    if !sys.fuselage.points.is_empty() {
        let names: Vec<String> = sys
            .fuselage
            .points
            .iter()
            .flat_map(|p| ["ax", "ay", "az"].map(|a| format!("{}.{a}", p.name)))
            .collect();
        let idx: Vec<usize> = names
            .iter()
            .map(|nm| lm.output_index(nm))
            .collect::<Result<_>>()?;
        let pp: Vec<(usize, usize)> = ins
            .iter()
            .flat_map(|&j| idx.iter().map(move |&o| (o, j)))
            .collect();
        let pf = frequency_response(lm, &pp, &[f1])?;
        points.values = (0..names.len())
            .map(|r| {
                let mut row = [0.0; 6];
                for (j, v) in row.iter_mut().enumerate() {
                    *v = pf.channels[j * idx.len() + r].values[0].norm();
                }
                row
            })
            .collect();
        points.names = names;
    }
    // The isolator table pairs each isolator with the tuning at its position.
    let isolators = sys
        .isolators
        .iter()
        .zip(tunings.iter().map(Some).chain(std::iter::repeat(None)))
        .map(|(pi, t)| SystemIsolatorRow {
            name: pi.name.clone(),
            link: match &pi.link {
                Link::Isolator(i) => SystemLink::Isolator {
                    isolator_type: i.type_name().to_string(),
                    pendulum_mass: i.pendulum_mass(),
                },
                Link::Strut { k, .. } => SystemLink::Strut { k: *k },
            },
            tuning_hz: t.map(|t| {
                (
                    t.model_hz(),
                    t.closed_form.exact_hz.first().copied(),
                    t.closed_form.simplified_hz,
                )
            }),
            gearbox_point: v3(&pi.gearbox_point),
            fuselage_point: v3(&pi.fuselage_point),
            axis: v3(&pi.axis),
            hinge_lateral: pi.hinge_lateral,
            hinge_bending: pi.hinge_bending,
        })
        .collect();
    let kind = ReportKind::System(SystemReport {
        gearbox_mass: sys.gearbox.body.mass,
        fuselage_mass: sys.fuselage.body.mass,
        elastic_modes: sys.fuselage.modes.len(),
        tuning_hz: common,
        tunings: tunings.iter().map(super::TuningRow::of).collect(),
        isolators,
        resonances_hz: resonances,
        rotor: RotorInfo {
            blades,
            rpm,
            blade_passage_hz: f1,
            from_file,
        },
        harmonics,
        matrix_at_blade_passage: matrix,
        matrix_frf,
        points,
        hinge: HingeStudy {
            frequency_hz: f_tune,
            lateral,
            bending,
        },
    });
    let figures = vec![
        Figure {
            name: "arrangement".into(),
            plot: Plot::Arrangement(sketch),
        },
        Figure {
            name: "transmissibility".into(),
            plot: Plot::Frf(fig),
        },
        Figure {
            name: "hinge".into(),
            plot: Plot::Curves(hinge_fig),
        },
    ];
    Ok((ModesTable::of(&modes), figures, kind))
}
