//! The report of a multi-axis nodal isolation system: per-axis transmissibility, isolation per
//! axis at each rotor harmonic, the transmissibility matrix at the blade-passage frequency,
//! the fuselage points, the modes, the isolators' tuning and a 3-D sketch of the arrangement.

#![allow(clippy::needless_range_loop)] // indices pair the six hub loads with the six fuselage loads
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{anyhow, Result};
use aris::config::Model;
use aris::frf::{frequency_response, sweep, FrequencyResponse};
use aris::isolator::Isolator;
use aris::nodal::{Link, NodalSystem, FUSELAGE_OUTPUTS, HUB_INPUTS};
use aris::tuning::tune;
use plotters::prelude::*;
use plotters::style::FontStyle;
use serde_json::json;

use crate::plot::{Figure, FrfPlot, Marker, MarkerKind, Series};
use crate::report::{esc, g, modes_table, page, svg_inline, write_csv, write_figure};

const AXIS_LABEL: [&str; 6] = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"];

/// A 3-D sketch of the arrangement: gearbox c.g. and hub, isolator lines, fuselage c.g. and
/// points (plotters' 3-D projection).
struct Sketch<'a> {
    sys: &'a NodalSystem,
    title: String,
}

impl Figure for Sketch<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 700)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let err =
            |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("cannot render the sketch: {e:?}");
        root.fill(&WHITE).map_err(err)?;
        let s = self.sys;
        // Plotters' 3-D y axis is vertical: map (x, y, z) → (x, z, y).
        let p = |v: &aris::nalgebra::Vector3<f64>| (v.x, v.z, v.y);
        let mut all = vec![s.gearbox.body.cg, s.gearbox.hub];
        if !s.fuselage.fixed {
            all.push(s.fuselage.body.cg);
        }
        for i in &s.isolators {
            all.push(i.gearbox_point);
            all.push(i.fuselage_point);
        }
        all.extend(s.fuselage.points.iter().map(|q| q.position));
        let lo = all
            .iter()
            .fold(aris::nalgebra::Vector3::repeat(f64::INFINITY), |a, v| {
                a.inf(v)
            });
        let hi = all.iter().fold(
            aris::nalgebra::Vector3::repeat(f64::NEG_INFINITY),
            |a, v| a.sup(v),
        );
        let span = (hi - lo).max().max(0.5);
        let mid = (hi + lo) / 2.0;
        let r = |k: usize| (mid[k] - 0.6 * span)..(mid[k] + 0.6 * span);
        let mut ch = ChartBuilder::on(root)
            .caption(
                &self.title,
                ("sans-serif", 20).into_font().style(FontStyle::Bold),
            )
            .margin(10)
            .build_cartesian_3d(r(0), r(2), r(1))
            .map_err(err)?;
        ch.with_projection(|mut pb| {
            pb.yaw = 0.6;
            pb.pitch = 0.35;
            pb.scale = 0.85;
            pb.into_matrix()
        });
        ch.configure_axes()
            .light_grid_style(RGBColor(235, 235, 235))
            .label_style(("sans-serif", 13).into_font())
            .max_light_lines(3)
            .draw()
            .map_err(err)?;
        let blue = RGBColor(31, 119, 180);
        let red = RGBColor(214, 39, 40);
        let green = RGBColor(44, 160, 44);
        for i in &s.isolators {
            let color = match i.link {
                Link::Isolator(Isolator::Hydraulic(_)) => blue,
                Link::Isolator(Isolator::Mechanical(_)) => RGBColor(148, 103, 189),
                Link::Strut { .. } => RGBColor(120, 120, 120),
            };
            ch.draw_series(LineSeries::new(
                vec![p(&i.gearbox_point), p(&i.fuselage_point)],
                color.stroke_width(4),
            ))
            .map_err(err)?;
            ch.draw_series(std::iter::once(Text::new(
                i.name.clone(),
                p(&((i.gearbox_point + i.fuselage_point) / 2.0)),
                ("sans-serif", 13).into_font(),
            )))
            .map_err(err)?;
            // The gearbox attachment tied to the gearbox c.g.
            ch.draw_series(LineSeries::new(
                vec![p(&i.gearbox_point), p(&s.gearbox.body.cg)],
                RGBColor(200, 200, 200).stroke_width(1),
            ))
            .map_err(err)?;
        }
        ch.draw_series(LineSeries::new(
            vec![p(&s.gearbox.body.cg), p(&s.gearbox.hub)],
            red.stroke_width(3),
        ))
        .map_err(err)?;
        let marks: Vec<(String, aris::nalgebra::Vector3<f64>, RGBColor)> = {
            let mut v = vec![
                ("gearbox c.g.".to_string(), s.gearbox.body.cg, red),
                ("hub".to_string(), s.gearbox.hub, red),
            ];
            if !s.fuselage.fixed {
                v.push(("fuselage c.g.".into(), s.fuselage.body.cg, green));
            }
            v.extend(
                s.fuselage
                    .points
                    .iter()
                    .map(|q| (q.name.clone(), q.position, green)),
            );
            v
        };
        for (name, pos, c) in marks {
            ch.draw_series(std::iter::once(Circle::new(p(&pos), 6, c.filled())))
                .map_err(err)?;
            ch.draw_series(std::iter::once(Text::new(
                name,
                p(&pos),
                ("sans-serif", 14).into_font(),
            )))
            .map_err(err)?;
        }
        Ok(())
    }
}

fn diag(frf: &FrequencyResponse, j: usize, n: usize) -> Vec<f64> {
    frf.channels[j * 6 + j]
        .values
        .iter()
        .take(n)
        .map(|v| v.norm())
        .collect()
}

/// Writes the system report into `dir`.
pub fn system_report(
    file: &Path,
    model: &Model,
    sys: &NodalSystem,
    dir: &Path,
    step: &dyn Fn(&str),
) -> Result<serde_json::Value> {
    if sys.fuselage.fixed {
        anyhow::bail!("the report needs a free fuselage (its loads are the report's outputs); this file clamps it (`fixed = true`)");
    }
    let lm = &model.linear;
    step("tuning");
    let tunings = tune(model, None)?;
    let common: Option<f64> = tunings.first().and_then(|t| t.model_undamped_hz());
    step("modes");
    let modes = aris::modes::modes(lm)?;
    let resonances: Vec<f64> = modes
        .modes
        .iter()
        .filter(|m| m.damping_ratio < 0.5)
        .map(|m| m.frequency_hz)
        .collect();
    // Rotor harmonics: the file's [rotor], else a four-bladed rotor on the isolators' tuning.
    let (blades, rpm, from_file) = match (&model.rotor, common) {
        (Some(r), _) => (r.blades, r.rpm, true),
        (None, Some(f)) => (4, f * 15.0, false),
        (None, None) => (4, 383.0, false),
    };
    let f1 = blades as f64 * rpm / 60.0;
    let hf: Vec<f64> = (1..=3).map(|k| k as f64 * f1).collect();
    step("frequency response");
    let f_top = 2.2 * f1.max(common.unwrap_or(f1));
    let freqs = sweep(0.5, f_top, 2500, false)?;
    let outs: Vec<usize> = FUSELAGE_OUTPUTS
        .iter()
        .map(|n| lm.output_index(n))
        .collect::<aris::Result<_>>()?;
    let ins: Vec<usize> = HUB_INPUTS
        .iter()
        .map(|n| lm.input_index(n))
        .collect::<aris::Result<_>>()?;
    let pairs: Vec<(usize, usize)> = ins
        .iter()
        .flat_map(|&j| outs.iter().map(move |&o| (o, j)))
        .collect();
    // pairs are grouped by input: channel index = j * 6 + o.
    let rigid_lm = sys.rigid_model()?;
    let mut all_f = freqs.clone();
    all_f.extend(&hf);
    let frf = frequency_response(lm, &pairs, &all_f)?;
    let rig = frequency_response(&rigid_lm, &pairs, &all_f)?;
    let n = freqs.len();
    step("plots");
    let title = model
        .title
        .clone()
        .unwrap_or_else(|| file.display().to_string());
    let mags: Vec<Vec<f64>> = (0..6).map(|j| diag(&frf, j, n)).collect();
    let phases: Vec<Vec<f64>> = (0..6)
        .map(|j| aris::frf::unwrap_phase_deg(&frf.channels[j * 6 + j].values[..n]))
        .collect();
    let mut markers = Vec::new();
    if let Some(f) = common {
        markers.push(Marker {
            label: format!("isolator tuning {f:.2} Hz"),
            frequency_hz: f,
            kind: MarkerKind::Antiresonance,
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
    let fig = FrfPlot {
        title: "Per-axis transmissibility T_jj = fuselage c.g. load j / hub load j".into(),
        magnitude_label: "|T_jj|".into(),
        frequencies_hz: &freqs,
        series: (0..6)
            .map(|j| Series {
                label: format!("{} → {}", HUB_INPUTS[j], FUSELAGE_OUTPUTS[j]),
                color: None,
                magnitude: &mags[j],
                phase_deg: &phases[j],
            })
            .collect(),
        log_x: false,
        markers,
    };
    let svg_t = write_figure(dir, "transmissibility", &fig)?;
    // Hinge stiffness: the residual at the tuning frequency as the quasi-hinges stiffen.
    step("hinge stiffness");
    let f_tune = common.unwrap_or(f1);
    let rig_t = frequency_response(&rigid_lm, &pairs, &[f_tune])?;
    let residual = |lateral: f64, bending: f64| -> Result<Vec<f64>> {
        let mut s2 = sys.clone();
        for i in &mut s2.isolators {
            i.hinge_lateral = lateral;
            i.hinge_bending = bending;
        }
        let r = frequency_response(&s2.model()?, &pairs, &[f_tune])?;
        Ok((0..6)
            .map(|j| {
                r.channels[j * 6 + j].values[0].norm() / rig_t.channels[j * 6 + j].values[0].norm()
            })
            .collect())
    };
    let ks: Vec<f64> = (0..=24)
        .map(|i| 10f64.powf(1.0 + 6.0 * i as f64 / 24.0))
        .collect();
    let lateral: Vec<Vec<f64>> = ks
        .iter()
        .map(|&k| residual(k, 0.0))
        .collect::<Result<_>>()?;
    let bending_ok = sys
        .fuselage
        .modes
        .iter()
        .all(|m| m.shapes.iter().all(|s| s.2.is_some()));
    let kb: Vec<f64> = (0..=24)
        .map(|i| 10f64.powf(6.0 * i as f64 / 24.0))
        .collect();
    let bending: Option<Vec<Vec<f64>>> = if bending_ok {
        Some(
            kb.iter()
                .map(|&k| residual(0.0, k))
                .collect::<Result<_>>()?,
        )
    } else {
        None
    };
    let mut curves: Vec<(String, Vec<(f64, f64)>)> = (0..6)
        .map(|j| {
            (
                format!("{}: lateral stiffness (N/m)", AXIS_LABEL[j]),
                ks.iter().zip(&lateral).map(|(&k, r)| (k, r[j])).collect(),
            )
        })
        .collect();
    if let Some(b) = &bending {
        curves.push((
            "Fz: bending stiffness (N m/rad)".into(),
            kb.iter().zip(b).map(|(&k, r)| (k.max(1.0), r[2])).collect(),
        ));
    }
    let hinge_fig = crate::plot::CurvePlot {
        title: format!("Residual transmissibility at {f_tune:.2} Hz over quasi-hinge stiffness"),
        x_label: "hinge stiffness of every isolator (lateral N/m, bending N m/rad)".into(),
        y_label: "|T_jj| / |T_rigid,jj|  (= 1 − η)".into(),
        series: curves,
    };
    let svg_h = write_figure(dir, "hinge", &hinge_fig)?;
    let mut rows = Vec::new();
    for (k, r) in ks.iter().zip(&lateral) {
        let mut row = vec!["lateral".to_string(), format!("{k:.6e}")];
        row.extend(r.iter().map(|v| format!("{v:.10e}")));
        rows.push(row);
    }
    if let Some(b) = &bending {
        for (k, r) in kb.iter().zip(b) {
            let mut row = vec!["bending".to_string(), format!("{k:.6e}")];
            row.extend(r.iter().map(|v| format!("{v:.10e}")));
            rows.push(row);
        }
    }
    write_csv(
        dir,
        "hinge",
        &[
            "hinge",
            "stiffness",
            "residual_fx",
            "residual_fy",
            "residual_fz",
            "residual_mx",
            "residual_my",
            "residual_mz",
        ],
        &rows,
    )?;
    let sketch = Sketch {
        sys,
        title: "Arrangement (x forward, y left, z up; m)".into(),
    };
    let svg_k = write_figure(dir, "arrangement", &sketch)?;
    step("data");
    let mut header = vec!["freq_hz".to_string()];
    for j in 0..6 {
        header.push(format!("{}_{}_mag", HUB_INPUTS[j], FUSELAGE_OUTPUTS[j]));
        header.push(format!(
            "{}_{}_phase_deg",
            HUB_INPUTS[j], FUSELAGE_OUTPUTS[j]
        ));
    }
    let rows: Vec<Vec<String>> = (0..n)
        .map(|k| {
            let mut r = vec![format!("{:.8e}", freqs[k])];
            for j in 0..6 {
                r.push(format!("{:.10e}", mags[j][k]));
                r.push(format!("{:.6}", phases[j][k]));
            }
            r
        })
        .collect();
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    write_csv(dir, "transmissibility", &hdr, &rows)?;
    // The whole 6×6 matrix over frequency, magnitude and phase.
    let mut header = vec!["freq_hz".to_string()];
    for j in 0..6 {
        for o in 0..6 {
            header.push(format!("{}_{}_mag", HUB_INPUTS[j], FUSELAGE_OUTPUTS[o]));
            header.push(format!(
                "{}_{}_phase_deg",
                HUB_INPUTS[j], FUSELAGE_OUTPUTS[o]
            ));
        }
    }
    let phase36: Vec<Vec<f64>> = (0..36)
        .map(|c| aris::frf::unwrap_phase_deg(&frf.channels[c].values[..n]))
        .collect();
    let rows: Vec<Vec<String>> = (0..n)
        .map(|k| {
            let mut r = vec![format!("{:.8e}", freqs[k])];
            for c in 0..36 {
                r.push(format!("{:.10e}", frf.channels[c].values[k].norm()));
                r.push(format!("{:.6}", phase36[c][k]));
            }
            r
        })
        .collect();
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    write_csv(dir, "transmissibility_matrix", &hdr, &rows)?;
    // Per-axis isolation at each harmonic.
    let eff = |j: usize, k: usize| {
        let t = frf.channels[j * 6 + j].values[n + k].norm();
        let r = rig.channels[j * 6 + j].values[n + k].norm();
        (t, r, 1.0 - t / r)
    };
    let mut rows = Vec::new();
    for (k, f) in hf.iter().enumerate() {
        for j in 0..6 {
            let (t, r, e) = eff(j, k);
            rows.push(vec![
                format!("{}", k + 1),
                format!("{f:.8e}"),
                AXIS_LABEL[j].to_string(),
                format!("{t:.10e}"),
                format!("{r:.10e}"),
                format!("{e:.10e}"),
            ]);
        }
    }
    write_csv(
        dir,
        "isolation",
        &[
            "harmonic",
            "frequency_hz",
            "axis",
            "transmissibility",
            "rigid_transmissibility",
            "isolation_efficiency",
        ],
        &rows,
    )?;
    let summary = json!({
        "file": file.display().to_string(),
        "title": model.title,
        "antiresonance_hz": common,
        "isolators": tunings.iter().map(|t| json!({
            "name": t.name,
            "type": t.isolator.type_name(),
            "antiresonance_hz": t.model_hz(),
            "antiresonance_exact_hz": t.closed_form.exact_hz.first(),
        })).collect::<Vec<_>>(),
        "resonances_hz": resonances,
        "rigid_body_modes": modes.rigid_body.len(),
        "rotor": { "blades": blades, "rpm": rpm, "from_file": from_file },
        "harmonics": hf.iter().enumerate().map(|(k, f)| json!({
            "frequency_hz": f,
            "transmissibility": (0..6).map(|j| (AXIS_LABEL[j].to_string(), json!(eff(j, k).0))).collect::<serde_json::Map<_, _>>(),
            "isolation_efficiency": (0..6).map(|j| (AXIS_LABEL[j].to_string(), json!(eff(j, k).2))).collect::<serde_json::Map<_, _>>(),
        })).collect::<Vec<_>>(),
    });
    crate::write::atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    step("page");
    // Tables.
    let mut iso_rows = String::new();
    for (pi, t) in sys
        .isolators
        .iter()
        .zip(tunings.iter().map(Some).chain(std::iter::repeat(None)))
    {
        let v = |x: &aris::nalgebra::Vector3<f64>| format!("({}, {}, {})", g(x.x), g(x.y), g(x.z));
        let (ty, md, fa) = match (&pi.link, t) {
            (Link::Isolator(i), Some(t)) => (
                i.type_name().to_string(),
                g(i.pendulum_mass()),
                format!(
                    "{:.4} / {:.4} / {:.4}",
                    t.model_hz().unwrap_or(f64::NAN),
                    t.closed_form.exact_hz.first().copied().unwrap_or(f64::NAN),
                    t.closed_form.simplified_hz
                ),
            ),
            (Link::Strut { k, .. }, _) => (format!("strut k = {}", g(*k)), "–".into(), "–".into()),
            _ => ("?".into(), "–".into(), "–".into()),
        };
        let _ = write!(
            iso_rows,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{} / {}</td></tr>",
            esc(&pi.name),
            esc(&ty),
            v(&pi.gearbox_point),
            v(&pi.fuselage_point),
            v(&pi.axis),
            md,
            fa,
            g(pi.hinge_lateral),
            g(pi.hinge_bending)
        );
    }
    let mut eff_rows = String::new();
    for (k, f) in hf.iter().enumerate() {
        let _ = write!(
            eff_rows,
            "<tr><td>{}·n·Ω</td><td class=\"num\">{f:.3}</td>",
            k + 1
        );
        for j in 0..6 {
            let _ = write!(
                eff_rows,
                "<td class=\"num\">{:.2} %</td>",
                100.0 * eff(j, k).2
            );
        }
        eff_rows.push_str("</tr>");
    }
    let mut mat = String::from("<table><thead><tr><th>fuselage \\ hub</th>");
    for j in 0..6 {
        let _ = write!(mat, "<th>{}</th>", HUB_INPUTS[j]);
    }
    mat.push_str("</tr></thead><tbody>");
    for o in 0..6 {
        let _ = write!(mat, "<tr><td>{}</td>", FUSELAGE_OUTPUTS[o]);
        for j in 0..6 {
            let _ = write!(
                mat,
                "<td class=\"num\">{:.3e}</td>",
                frf.channels[j * 6 + o].values[n].norm()
            );
        }
        mat.push_str("</tr>");
    }
    mat.push_str("</tbody></table>");
    let mut pts = String::new();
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
            .collect::<aris::Result<_>>()?;
        let pp: Vec<(usize, usize)> = ins
            .iter()
            .flat_map(|&j| idx.iter().map(move |&o| (o, j)))
            .collect();
        let pf = frequency_response(lm, &pp, &[f1])?;
        pts.push_str("<table><thead><tr><th>acceleration \\ hub load</th>");
        for j in 0..6 {
            let _ = write!(pts, "<th>{}</th>", HUB_INPUTS[j]);
        }
        pts.push_str("</tr></thead><tbody>");
        for (r, nm) in names.iter().enumerate() {
            let _ = write!(pts, "<tr><td>{}</td>", esc(nm));
            for j in 0..6 {
                let _ = write!(
                    pts,
                    "<td class=\"num\">{:.3e}</td>",
                    pf.channels[j * idx.len() + r].values[0].norm()
                );
            }
            pts.push_str("</tr>");
        }
        pts.push_str("</tbody></table>");
    }
    let rotor_note = if from_file {
        format!("the file's rotor: {blades} blades at {} rpm", g(rpm))
    } else {
        format!("no <code>[rotor]</code> in the file: assumed four blades with 4Ω on the isolators' tuning ({rpm:.1} rpm)")
    };
    let body = format!(
        "<h1>{t}</h1><p class=\"lead\">Multi-axis nodal isolation system (D. Braun 1980, section 2 and Fig. 1): gearbox {gm} kg on {ni} isolators, fuselage {fm} kg{el}. Model file <code>{f}</code>.</p>\
         <div class=\"keys\"><div><b>{common}</b><span>isolator tuning (undamped model)</span></div>\
         <div><b>{e_fz:.2} %</b><span>vertical isolation at n·Ω = {f1:.2} Hz</span></div>\
         <div><b>{nrb}</b><span>rigid-body modes (free-free: 6)</span></div></div>\
         <h2>1. Arrangement</h2><figure>{sk}<figcaption>Isolator lines from the gearbox point to the fuselage point; ideal quasi-hinges couple only along each axis.</figcaption></figure>\
         <table><thead><tr><th>isolator</th><th>type</th><th>gearbox point / m</th><th>fuselage point / m</th><th>axis</th><th>M<sub>D</sub> / kg</th><th>f<sub>a</sub> model / exact / simplified, Hz</th><th>hinge lateral / bending</th></tr></thead><tbody>{iso_rows}</tbody></table>\
         <h2>2. Per-axis transmissibility</h2><figure>{ft}<figcaption>Fuselage c.g. load per hub load of the same component (diagonal of the transmissibility matrix). Dashed: isolator tuning (grey), resonances (orange), rotor harmonics (green).</figcaption></figure>\
         <h2>3. Isolation per axis at the rotor harmonics</h2><p>Rotor: {rotor_note}. Isolation efficiency η = 1 − |T<sub>jj</sub>| / |T<sub>rigid,jj</sub>|, with T<sub>rigid</sub> the gearbox joined rigidly to the fuselage's rigid-body motion at the gearbox c.g.</p>\
         <table><thead><tr><th>harmonic</th><th>f / Hz</th><th>Fx</th><th>Fy</th><th>Fz</th><th>Mx</th><th>My</th><th>Mz</th></tr></thead><tbody>{eff_rows}</tbody></table>\
         <h2>4. Transmissibility matrix at n·Ω = {f1:.3} Hz</h2><p>|fuselage c.g. load / hub load| (N/N, N/(N m), N m/N, N m/(N m)); the whole matrix over frequency is in <code>transmissibility_matrix.csv</code>.</p>{mat}\
         <h3>Fuselage points at n·Ω</h3>{pts}\
         <h2>5. Secondary stiffness in the quasi-hinges</h2><p>The paper: damping and secondary springs in the transmission suspension impair the isolation. Every isolator's hinges given the same lateral (and, where the mode shapes carry rotations, bending) stiffness; the residual at the tuning frequency rises continuously from the ideal hinges' value (which only damping sets).</p><figure>{sh}<figcaption>Residual fraction 1 − η per axis at the isolators' tuning frequency.</figcaption></figure>\
         <h2>6. Modes of the coupled system</h2>{modes_tab}",
        t = esc(&title),
        gm = g(sys.gearbox.body.mass),
        ni = sys.isolators.len(),
        fm = g(sys.fuselage.body.mass),
        el = if sys.fuselage.modes.is_empty() { ", rigid".to_string() } else { format!(" with {} elastic modes", sys.fuselage.modes.len()) },
        f = esc(&file.display().to_string()),
        common = common.map_or("–".into(), |f| format!("{f:.3} Hz")),
        e_fz = 100.0 * eff(2, 0).2,
        nrb = modes.rigid_body.len(),
        sk = svg_inline(&svg_k),
        ft = svg_inline(&svg_t),
        sh = svg_inline(&svg_h),
        modes_tab = modes_table(&modes),
    );
    crate::write::atomic(&dir.join("index.html"), page(&title, &body).as_bytes())?;
    Ok(summary)
}
