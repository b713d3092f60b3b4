//! `aris report`: the paper's results for one model file in one self-contained HTML page, with
//! a PNG and a CSV behind every figure and a `summary.json`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use aris::config::{Kind, Model, RigModel};
use aris::frf::{frequency_response, peak, sweep};
use aris::isolation::{isolation, Isolation};
use aris::isolator::Isolator;
use aris::modes::Modes;
use aris::rig::{INPUT, TRANSMISSIBILITY};
use aris::time::{Excitation, Start, TimeOptions};
use aris::tuning::{tune, IsolatorTuning};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use crate::commands::{time_channels, ChannelData};
use crate::plot::{self, FrfPlot, Marker, MarkerKind, Series, SpectrumPlot, TimePlot};

/// What a parameter row shows.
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

pub(crate) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

pub(crate) fn svg_inline(svg: &str) -> String {
    // Make the plotters SVG scale with the page: width/height → viewBox.
    if let Some(end) = svg.find('>') {
        let head = &svg[..end];
        let w = attr(head, "width");
        let h = attr(head, "height");
        if let (Some(w), Some(h)) = (w, h) {
            return format!(
                "<svg viewBox=\"0 0 {w} {h}\" width=\"100%\" xmlns=\"http://www.w3.org/2000/svg\" role=\"img\"{}",
                &svg[end..]
            );
        }
    }
    svg.to_string()
}

fn attr<'a>(head: &'a str, name: &str) -> Option<&'a str> {
    let pat = format!("{name}=\"");
    let i = head.find(&pat)? + pat.len();
    let j = head[i..].find('"')? + i;
    Some(&head[i..j])
}

pub(crate) fn g(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.is_infinite() {
        "∞ (rigid)".into()
    } else if (1e-3..1e5).contains(&v.abs()) {
        let s = format!("{v:.5}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.4e}")
    }
}

struct Figure {
    caption: String,
    svg: String,
}

/// Runs the report.
pub fn run(file: &Path, out: Option<&Path>, json_out: bool) -> Result<()> {
    let (model, source) = crate::load::load_with_source(file)?;
    let stem = file
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("model")
        .to_string();
    let dir: PathBuf = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(format!("{stem}-report")));
    // Built whole in a temporary directory beside `dir`, then swapped into place: an earlier
    // report there is replaced, never mixed with this one; an interruption leaves nothing.
    let staging = crate::write::TempDir::for_report(&dir)?;
    let build = staging.path();
    let bar = ProgressBar::new(8);
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{bar:30}] {pos}/{len} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let step = |msg: &str| {
        bar.set_message(msg.to_string());
        bar.inc(1);
    };
    let result = match &model.kind {
        Kind::Rig(rm) => rig_report(file, &model, rm, &source, build, &step),
        Kind::Generic => generic_report(file, &model, build, &step),
        Kind::System(sys) => crate::report_system::system_report(file, &model, sys, build, &step),
    };
    bar.finish_and_clear();
    let summary = result?;
    staging.commit()?;
    if json_out {
        crate::out::json(&summary)?;
    } else {
        crate::outln!("report written to {}", dir.join("index.html").display());
        crate::outln!("  figures as PNG and their data as CSV beside it, numbers in summary.json");
    }
    Ok(())
}

pub(crate) fn write_figure<F: plot::Figure>(dir: &Path, name: &str, fig: &F) -> Result<String> {
    plot::write(fig, &dir.join(format!("{name}.png")))?;
    plot::to_svg(fig)
}

pub(crate) fn write_csv(
    dir: &Path,
    name: &str,
    header: &[&str],
    rows: &[Vec<String>],
) -> Result<()> {
    crate::write::stream(&dir.join(format!("{name}.csv")), |out| {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(header).map_err(crate::commands::csv_io)?;
        for r in rows {
            w.write_record(r).map_err(crate::commands::csv_io)?;
        }
        w.flush()?;
        Ok(())
    })
}

fn params_table(source: &str, rm: &RigModel) -> String {
    let mut h = String::from(
        "<table><thead><tr><th>symbol</th><th>quantity</th><th>value</th><th>unit</th><th>source</th></tr></thead><tbody>",
    );
    let iso_params = match rm.isolator {
        Isolator::Mechanical(_) => MECH_PARAMS,
        Isolator::Hydraulic(_) => HYD_PARAMS,
    };
    for (table, list) in [("rig", RIG_PARAMS), ("isolator", iso_params)] {
        for p in list {
            let (value, src, class) = match written(source, table, p.key) {
                Some(w) if w.assumed => (w.value, "assumed (see the file's comment)", "assumed"),
                Some(w) => (w.value, "given", ""),
                None if p.key == "c_d" && rm.zeta_tot.is_some() => (
                    g(match &rm.isolator {
                        Isolator::Mechanical(m) => m.c_d,
                        Isolator::Hydraulic(h) => h.c_d,
                    }),
                    "derived: 2 ζ_tot √(k_tot M_R)",
                    "derived",
                ),
                None if p.key == "zeta_tot" => continue,
                None => ("0".to_string(), "default (absent from the file)", "default"),
            };
            let _ = write!(
                h,
                "<tr class=\"{class}\"><td>{}</td><td>{}</td><td class=\"num\">{}</td><td>{}</td><td>{}</td></tr>",
                esc(p.symbol),
                esc(p.what),
                esc(&value),
                esc(p.unit),
                src
            );
        }
    }
    for (j, st) in aris::stage::stages_of(&rm.isolator).iter().enumerate() {
        let n = j + 1;
        for (sym, what, v, unit) in [
            ("m", "stage mass", st.m, "kg"),
            ("k", "stage spring (to the pendulum mass)", st.k, "N/m"),
            ("c", "stage damping", st.c, "N s/m"),
        ] {
            let _ = write!(
                h,
                "<tr><td>{sym}<sub>{n}</sub></td><td>{what} {n}</td><td class=\"num\">{}</td><td>{unit}</td><td>[[isolator.stage]] {n}</td></tr>",
                g(v)
            );
        }
    }
    let iso = &rm.isolator;
    let (qname, q) = match iso {
        Isolator::Mechanical(m) => ("Q_R = R_D/e", m.lever_ratio()),
        Isolator::Hydraulic(h) => ("Q_A = A_p/A_s", h.area_ratio()),
    };
    let _ = write!(
        h,
        "<tr class=\"derived\"><td>{qname}</td><td>lever / area ratio</td><td class=\"num\">{}</td><td>–</td><td>derived</td></tr>\
         <tr class=\"derived\"><td>k_tot</td><td>total isolator stiffness ({})</td><td class=\"num\">{}</td><td>N/m</td><td>derived</td></tr>",
        g(q),
        match iso {
            Isolator::Mechanical(_) => "Eq. 2",
            Isolator::Hydraulic(_) => "Eq. 5",
        },
        g(iso.k_tot())
    );
    h.push_str("</tbody></table>");
    h
}

fn tuning_table(t: &IsolatorTuning) -> String {
    let f = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.4}"));
    let zeta = t
        .model
        .lowest()
        .map_or("–".into(), |z| format!("{:.2e}", z.damping_ratio));
    format!(
        "<table><thead><tr><th>antiresonance by</th><th>f<sub>a</sub> / Hz</th></tr></thead><tbody>\
         <tr><td>full model: lowest transmission zero of F<sub>R</sub> → M<sub>F</sub>z̈<sub>F</sub>, |s|/2π (zero damping ratio {zeta})</td><td class=\"num\">{}</td></tr>\
         <tr><td>full model with all damping removed</td><td class=\"num\">{}</td></tr>\
         <tr><td>exact tuning equation, {}</td><td class=\"num\">{}</td></tr>\
         <tr><td>simplified tuning equation, {}</td><td class=\"num\">{}</td></tr>\
         {}</tbody></table>",
        f(t.model_hz()),
        f(t.model_undamped_hz()),
        t.closed_form.exact_equation,
        f(t.closed_form.exact_hz.first().copied()),
        t.closed_form.simplified_equation,
        f(Some(t.closed_form.simplified_hz)),
        t.closed_form.variant.map_or(String::new(), |(label, hz)| format!(
            "<tr><td>{label} (a variant, not the paper's)</td><td class=\"num\">{}</td></tr>",
            f(Some(hz))
        )),
    ) + &stage_rows(t)
}

/// Every antiresonance (and the one-stage closed form) of an isolator with stages.
fn stage_rows(t: &IsolatorTuning) -> String {
    if aris::stage::stages_of(&t.isolator).is_empty() {
        return String::new();
    }
    let list = |v: &[f64]| {
        v.iter()
            .map(|f| format!("{f:.4}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut h = format!(
        "<p>With its spring–mass stage(s) the isolator has several antiresonances; the exact and simplified equations above are those of the isolator without its stages.</p>\
         <table><thead><tr><th>every antiresonance by</th><th>f / Hz</th></tr></thead><tbody>\
         <tr><td>full model</td><td class=\"num\">{}</td></tr>\
         <tr><td>full model with all damping removed</td><td class=\"num\">{}</td></tr>",
        list(&t.model_all_hz()),
        list(&t.model_undamped_all_hz()),
    );
    if let Some(hz) = &t.stage_closed_form_hz {
        let _ = write!(
            h,
            "<tr><td>one-stage closed form (roots of a polynomial in ω², <code>aris::stage</code>)</td><td class=\"num\">{}</td></tr>",
            list(hz)
        );
    }
    h.push_str("</tbody></table>");
    h
}

pub(crate) fn modes_table(m: &Modes) -> String {
    let wide = m.coordinates.len() > 6;
    let mut h = String::from("<table><thead><tr><th>mode</th><th>f<sub>n</sub> / Hz</th><th>f<sub>d</sub> / Hz</th><th>ζ</th>");
    if wide {
        h.push_str("<th>largest shape entries</th>");
    } else {
        for c in &m.coordinates {
            let _ = write!(h, "<th>|{}|</th>", esc(c));
        }
    }
    h.push_str("</tr></thead><tbody>");
    for (k, md) in m.modes.iter().enumerate() {
        let _ = write!(
            h,
            "<tr><td>{}</td><td class=\"num\">{:.4}</td><td class=\"num\">{:.4}</td><td class=\"num\">{:.5}</td>",
            k + 1,
            md.frequency_hz,
            md.damped_frequency_hz,
            md.damping_ratio
        );
        if wide {
            let _ = write!(
                h,
                "<td>{}</td>",
                esc(&crate::commands::dominant(&m.coordinates, &md.shape, 3))
            );
        } else {
            for v in &md.shape {
                let _ = write!(h, "<td class=\"num\">{:.3}</td>", v.norm());
            }
        }
        h.push_str("</tr>");
    }
    h.push_str("</tbody></table>");
    if !m.rigid_body.is_empty() {
        let _ = write!(
            h,
            "<p>{} rigid-body mode(s) at 0 Hz.</p>",
            m.rigid_body.len()
        );
    }
    h
}

#[allow(clippy::too_many_lines)]
fn rig_report(
    file: &Path,
    model: &Model,
    rm: &RigModel,
    source: &str,
    dir: &Path,
    step: &dyn Fn(&str),
) -> Result<serde_json::Value> {
    let lm = &model.linear;
    step("tuning");
    let t = tune(model, None)?.remove(0);
    let fa = t
        .model_hz()
        .context("the model has no antiresonance on the transmissibility path")?;
    step("modes");
    let modes = aris::modes::modes(lm)?;
    // Rotor harmonics: the file's [rotor], or a four-bladed rotor tuned to f_a.
    let (rotor_exc, rotor_note) = match &model.rotor {
        Some(r) => (
            r.excitation(),
            format!(
                "the file's rotor: {} blades at {} rpm, n·Ω = {:.3} Hz",
                r.blades,
                g(r.rpm),
                r.blade_passage_hz()
            ),
        ),
        None => (
            Excitation::rotor(0, 4, fa * 60.0 / 4.0, &[1000.0, 300.0, 100.0], &[])?,
            format!(
                "the file has no <code>[rotor]</code>: assumed a four-bladed rotor (as the BK 117) whose 4Ω falls on the antiresonance ({:.1} rpm), with 1000, 300 and 100 N at 4Ω, 8Ω, 12Ω",
                fa * 15.0
            ),
        ),
    };
    step("frequency response");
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
    let (f_peak, t_peak) = peak(lm, o, i, 0.25 * fa, fa)?;
    let resonances: Vec<f64> = modes
        .modes
        .iter()
        .filter(|m| m.damping_ratio < 0.5)
        .map(|m| m.frequency_hz)
        .collect();
    let antiresonances: Vec<f64> = t
        .model_all_hz()
        .into_iter()
        .filter(|f| (freqs[0]..=f_top).contains(f))
        .collect();
    let mut markers: Vec<Marker> = antiresonances
        .iter()
        .map(|&f| Marker {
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
    step("rotor harmonics");
    let hf: Vec<f64> = rotor_exc.harmonics.iter().map(|h| h.frequency_hz).collect();
    let harm: Vec<Isolation> = isolation(&rm.rig, lm, &hf)?;
    let at_fa = isolation(&rm.rig, lm, &[fa])?[0];
    step("time history");
    let iso_case = Excitation::single(0, fa, 1000.0);
    let opts = TimeOptions {
        dt: 1.0 / (64.0 * fa),
        duration: 5.0 / fa,
        start: Start::SteadyState,
    };
    let (th, chans): (_, Vec<ChannelData>) = time_channels(model, &iso_case, &opts, &[])?;
    step("plots");
    let title = model
        .title
        .clone()
        .unwrap_or_else(|| file.display().to_string());
    // The reference first, so that the isolator's curve lies on top where they coincide.
    let series = vec![
        Series {
            label: "rigid mount (reference)".into(),
            color: Some(plot::COLORS[1]),
            magnitude: &rmag,
            phase_deg: &rph,
        },
        Series {
            label: "with isolator".into(),
            color: Some(plot::COLORS[0]),
            magnitude: &mag,
            phase_deg: &ph,
        },
    ];
    let fig_t = FrfPlot {
        title: format!("{title}: fuselage-c.g. transmissibility T = M_F a_F / F_R"),
        magnitude_label: "|T|".into(),
        frequencies_hz: &freqs,
        series,
        log_x: false,
        markers,
    };
    let svg_t = write_figure(dir, "transmissibility", &fig_t)?;
    let fig_time = TimePlot::of_channels(
        format!("Isolation case: F_R = 1000 N at f_a = {fa:.3} Hz, steady state"),
        &th.t,
        &chans,
    );
    let svg_time = write_figure(dir, "time_history", &fig_time)?;
    let spec_in: Vec<(f64, f64)> = rotor_exc
        .harmonics
        .iter()
        .map(|h| (h.frequency_hz, h.amplitude))
        .collect();
    let spec_out: Vec<(f64, f64)> = harm
        .iter()
        .zip(&rotor_exc.harmonics)
        .map(|(s, h)| (s.frequency_hz, s.transmissibility * h.amplitude))
        .collect();
    let spec_rigid: Vec<(f64, f64)> = harm
        .iter()
        .zip(&rotor_exc.harmonics)
        .map(|(s, h)| (s.frequency_hz, s.rigid_transmissibility * h.amplitude))
        .collect();
    let fig_s = SpectrumPlot {
        title: format!("{title}: rotor excitation in, fuselage response out"),
        y_label: "force amplitude / N".into(),
        series: vec![
            ("rotor excitation F_R".into(), spec_in.clone()),
            ("fuselage M_F a_F, rigid mount".into(), spec_rigid.clone()),
            ("fuselage M_F a_F, isolated".into(), spec_out.clone()),
        ],
        x_max_hz: hf.iter().cloned().fold(0.0, f64::max) * 1.15,
    };
    let svg_s = write_figure(dir, "spectrum", &fig_s)?;
    step("data");
    let rows: Vec<Vec<String>> = freqs
        .iter()
        .enumerate()
        .map(|(n, f)| {
            vec![
                format!("{f:.8e}"),
                format!("{:.10e}", mag[n]),
                format!("{:.6}", ph[n]),
                format!("{:.10e}", rmag[n]),
                format!("{:.6}", rph[n]),
            ]
        })
        .collect();
    write_csv(
        dir,
        "transmissibility",
        &[
            "freq_hz",
            "transmissibility_mag",
            "transmissibility_phase_deg",
            "rigid_mag",
            "rigid_phase_deg",
        ],
        &rows,
    )?;
    let mut header: Vec<&str> = vec!["t_s"];
    header.extend(chans.iter().map(|d| d.channel.name.as_str()));
    let rows: Vec<Vec<String>> =
        th.t.iter()
            .enumerate()
            .map(|(n, t)| {
                let mut r = vec![format!("{t:.9e}")];
                r.extend(chans.iter().map(|d| format!("{:.9e}", d.samples[n])));
                r
            })
            .collect();
    write_csv(dir, "time_history", &header, &rows)?;
    let rows: Vec<Vec<String>> = harm
        .iter()
        .zip(&rotor_exc.harmonics)
        .enumerate()
        .map(|(k, (s, h))| {
            vec![
                format!("{}", k + 1),
                format!("{:.8e}", s.frequency_hz),
                format!("{:.8e}", h.amplitude),
                format!("{:.10e}", s.transmissibility),
                format!("{:.10e}", s.rigid_transmissibility),
                format!("{:.10e}", s.isolation_efficiency),
                format!("{:.8e}", s.transmissibility * h.amplitude),
                format!("{:.8e}", s.rigid_transmissibility * h.amplitude),
            ]
        })
        .collect();
    write_csv(
        dir,
        "spectrum",
        &[
            "harmonic",
            "frequency_hz",
            "excitation_n",
            "transmissibility",
            "rigid_transmissibility",
            "isolation_efficiency",
            "fuselage_force_isolated_n",
            "fuselage_force_rigid_n",
        ],
        &rows,
    )?;
    let summary = json!({
        "file": file.display().to_string(),
        "title": model.title,
        "isolator": rm.isolator.type_name(),
        "antiresonance_hz": fa,
        "antiresonance_undamped_hz": t.model_undamped_hz(),
        "antiresonances_hz": t.model_all_hz(),
        "antiresonances_undamped_hz": t.model_undamped_all_hz(),
        "antiresonance_exact_hz": t.closed_form.exact_hz.first(),
        "antiresonance_simplified_hz": t.closed_form.simplified_hz,
        "equations": { "exact": t.closed_form.exact_equation, "simplified": t.closed_form.simplified_equation },
        "resonances_hz": resonances,
        "modes": modes.modes.iter().map(|m| json!({
            "frequency_hz": m.frequency_hz, "damped_frequency_hz": m.damped_frequency_hz, "damping_ratio": m.damping_ratio,
        })).collect::<Vec<_>>(),
        "isolation_at_antiresonance": {
            "frequency_hz": fa, "transmissibility": at_fa.transmissibility,
            "rigid_transmissibility": at_fa.rigid_transmissibility, "isolation_efficiency": at_fa.isolation_efficiency,
        },
        "peak_transmissibility": { "frequency_hz": f_peak, "transmissibility": t_peak },
        "rotor": { "blades": model.rotor.as_ref().map_or(4, |r| r.blades),
                   "rpm": model.rotor.as_ref().map_or(fa * 15.0, |r| r.rpm),
                   "from_file": model.rotor.is_some() },
        "harmonics": harm.iter().zip(&rotor_exc.harmonics).map(|(s, h)| json!({
            "frequency_hz": s.frequency_hz,
            "excitation": h.amplitude,
            "transmissibility": s.transmissibility,
            "rigid_transmissibility": s.rigid_transmissibility,
            "isolation_efficiency": s.isolation_efficiency,
        })).collect::<Vec<_>>(),
        "isolation_case": chans.iter().map(|d| (d.channel.name.clone(), json!({
            "unit": d.channel.unit,
            "amplitude": d.steady[0].norm(),
            "phase_deg": d.steady[0].im.atan2(d.steady[0].re).to_degrees(),
        }))).collect::<serde_json::Map<_, _>>(),
    });
    crate::write::atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    step("page");
    let mut harm_rows = String::new();
    for (k, (s, h)) in harm.iter().zip(&rotor_exc.harmonics).enumerate() {
        let _ = write!(
            harm_rows,
            "<tr><td>{}·n·Ω</td><td class=\"num\">{:.3}</td><td class=\"num\">{}</td><td class=\"num\">{:.4e}</td><td class=\"num\">{:.4}</td><td class=\"num\">{:.2} %</td></tr>",
            k + 1,
            s.frequency_hz,
            g(h.amplitude),
            s.transmissibility,
            s.rigid_transmissibility,
            100.0 * s.isolation_efficiency
        );
    }
    let mut case_rows = String::new();
    for d in &chans {
        let y = d.steady[0];
        let _ = write!(
            case_rows,
            "<tr><td>{}</td><td>{}</td><td class=\"num\">{:.4e}</td><td class=\"num\">{:.2}</td></tr>",
            esc(&d.channel.name),
            esc(&d.channel.unit),
            y.norm(),
            y.im.atan2(y.re).to_degrees()
        );
    }
    let figures = [
        Figure {
            caption: format!(
                "Amplitude and phase of the fuselage-c.g. transmissibility (cf. the paper's Figs. 10 and 11). Dashed: antiresonance (grey), resonances (orange), rotor harmonics (green). The rigid mount is the rig with the isolator replaced by a rigid link. Peak at the isolation-system resonance: |T| = {t_peak:.3} at {f_peak:.3} Hz."
            ),
            svg: svg_t,
        },
        Figure {
            caption: "Time histories in the isolation case: F_R = 1000 N sin(2π f_a t), steady state (cf. Figs. 12 and 13). The fuselage acceleration nearly vanishes while the pendulum mass swings against the gearbox.".into(),
            svg: svg_time,
        },
        Figure {
            caption: format!(
                "The isolator as a notch filter (cf. Fig. 3): the rotor's excitation spectrum in, the fuselage's inertia force M_F z̈_F out, with the isolator and with a rigid mount. Rotor: {rotor_note}."
            ),
            svg: svg_s,
        },
    ];
    let iso_desc = match &rm.isolator {
        Isolator::Mechanical(_) => "mechanical pendulum (section 4, Eq. 1, Appendix A)",
        Isolator::Hydraulic(_) => "hydraulic bellows (section 5, Eq. 4, Appendix B)",
    };
    let body = format!(
        "<h1>{title}</h1>\
         <p class=\"lead\">Antiresonance isolator: {iso_desc}, on the uniaxial functional model of section 6 (D. Braun, <i>Development of antiresonance force isolators for helicopter vibration reduction</i>, 6th European Rotorcraft Forum, 1980). Model file <code>{file}</code>.</p>\
         <div class=\"keys\"><div><b>{fa:.3} Hz</b><span>antiresonance (full model)</span></div>\
         <div><b>{eff:.2} %</b><span>isolation at the antiresonance</span></div>\
         <div><b>{t_peak:.2}</b><span>peak |T| at {f_peak:.2} Hz</span></div>\
         <div><b>{nres}</b><span>resonances, lowest {res0}</span></div></div>\
         <h2>1. Parameters</h2><p>Table 2 style. Rows marked <span class=\"tag assumed\">assumed</span> are values the paper does not publish: the file's comment says why; <span class=\"tag default\">default</span> rows are absent from the file (0).</p>{params}\
         <h2>2. Tuning</h2>{tuning}\
         <p>The exact equations describe the undamped model, which the full model with its damping removed reproduces; the full model's own zero is complex and its |s|/2π is shown.</p>\
         <h2>3. Modes</h2>{modes_tab}<p>Mode-shape columns: magnitude of each coordinate, largest = 1.</p>\
         <h2>4. Transmissibility</h2><figure>{f0}<figcaption>{c0}</figcaption></figure>\
         <h2>5. Isolation case</h2><figure>{f1}<figcaption>{c1}</figcaption></figure>\
         <table><thead><tr><th>channel</th><th>unit</th><th>amplitude</th><th>phase / deg</th></tr></thead><tbody>{case_rows}</tbody></table>\
         <p>Amplitude and phase of y = A sin(ωt + φ) against the excitation's sin(ωt).</p>\
         <h2>6. Rotor harmonics</h2><figure>{f2}<figcaption>{c2}</figcaption></figure>\
         <table><thead><tr><th>harmonic</th><th>f / Hz</th><th>F / N</th><th>|T|</th><th>|T<sub>rigid</sub>|</th><th>isolation efficiency</th></tr></thead><tbody>{harm_rows}</tbody></table>\
         <h2>Definitions</h2><ul>\
         <li>Fuselage-c.g. transmissibility T(ω) = M<sub>F</sub> z̈<sub>F</sub> / F<sub>R</sub>, amplitude and phase for the e<sup>iωt</sup> convention.</li>\
         <li>Isolation efficiency η(ω) = 1 − |T(ω)| / |T<sub>rigid</sub>(ω)|, where T<sub>rigid</sub> is the same rig with the isolator replaced by a rigid link (and without the isolator's masses); for a free-free rig T<sub>rigid</sub> = M<sub>F</sub>/(M<sub>R</sub> + M<sub>F</sub>) at every frequency. η = 100 % is perfect isolation, η &lt; 0 amplification.</li>\
         <li>Antiresonance: the lowest transmission zero of the path F<sub>R</sub> → M<sub>F</sub> z̈<sub>F</sub>, computed from the assembled model, not from the paper's formulas.</li>\
         <li>Damping ratio ζ of a mode: −Re λ / |λ|.</li></ul>\
         <p class=\"files\">Files beside this page: transmissibility, time_history and spectrum as <code>.png</code> and <code>.csv</code>; <code>summary.json</code>.</p>",
        title = esc(&title),
        file = esc(&file.display().to_string()),
        eff = 100.0 * at_fa.isolation_efficiency,
        nres = resonances.len(),
        res0 = resonances.first().map_or("–".into(), |f| format!("{f:.2} Hz")),
        params = params_table(source, rm),
        tuning = tuning_table(&t),
        modes_tab = modes_table(&modes),
        f0 = svg_inline(&figures[0].svg),
        c0 = esc(&figures[0].caption),
        f1 = svg_inline(&figures[1].svg),
        c1 = esc(&figures[1].caption),
        f2 = svg_inline(&figures[2].svg),
        c2 = figures[2].caption.clone(),
    );
    crate::write::atomic(&dir.join("index.html"), page(&title, &body).as_bytes())?;
    Ok(summary)
}

fn generic_report(
    file: &Path,
    model: &Model,
    dir: &Path,
    step: &dyn Fn(&str),
) -> Result<serde_json::Value> {
    let lm = &model.linear;
    step("modes");
    let modes = aris::modes::modes(lm)?;
    step("zeros");
    let names = model.default_channels();
    let outs: Vec<usize> = names
        .iter()
        .map(|n| lm.output_index(n))
        .collect::<aris::Result<_>>()?;
    let zeros: Vec<_> = outs
        .iter()
        .map(|&o| aris::zeros::path_zeros(lm, o, 0))
        .collect::<aris::Result<_>>()?;
    step("frequency response");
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
    let mags: Vec<Vec<f64>> = frf.channels.iter().map(|c| c.magnitude()).collect();
    let phs: Vec<Vec<f64>> = frf.channels.iter().map(|c| c.phase_deg()).collect();
    step("plots");
    let title = model
        .title
        .clone()
        .unwrap_or_else(|| file.display().to_string());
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
    let fig = FrfPlot {
        title: format!("{title}: frequency response from {}", lm.inputs()[0].name),
        magnitude_label: "amplitude".into(),
        frequencies_hz: &freqs,
        series: frf
            .channels
            .iter()
            .zip(mags.iter().zip(&phs))
            .map(|(c, (m, p))| Series {
                label: format!("{} [{}]", c.output, c.unit),
                color: None,
                magnitude: m,
                phase_deg: p,
            })
            .collect(),
        log_x: true,
        markers,
    };
    let svg = write_figure(dir, "frequency_response", &fig)?;
    step("data");
    let mut header = vec!["freq_hz".to_string()];
    for c in &frf.channels {
        header.push(format!("{}_mag", c.output));
        header.push(format!("{}_phase_deg", c.output));
    }
    let rows: Vec<Vec<String>> = freqs
        .iter()
        .enumerate()
        .map(|(n, f)| {
            let mut r = vec![format!("{f:.8e}")];
            for (m, p) in mags.iter().zip(&phs) {
                r.push(format!("{:.10e}", m[n]));
                r.push(format!("{:.6}", p[n]));
            }
            r
        })
        .collect();
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    write_csv(dir, "frequency_response", &hdr, &rows)?;
    let summary = json!({
        "file": file.display().to_string(),
        "title": model.title,
        "antiresonance_hz": zeros.first().and_then(|z| z.lowest()).map(|z| z.frequency_hz),
        "resonances_hz": modes.modes.iter().map(|m| m.frequency_hz).collect::<Vec<_>>(),
        "paths": zeros.iter().map(|z| json!({
            "channel": z.output,
            "antiresonances_hz": z.antiresonances.iter().map(|a| a.frequency_hz).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "harmonics": [],
    });
    crate::write::atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    step("page");
    let mut zrows = String::new();
    for z in &zeros {
        let list: Vec<String> = z
            .antiresonances
            .iter()
            .map(|a| format!("{:.4}", a.frequency_hz))
            .collect();
        let _ = write!(
            zrows,
            "<tr><td>{} → {}</td><td class=\"num\">{}</td></tr>",
            esc(&z.input),
            esc(&z.output),
            if list.is_empty() {
                "none".into()
            } else {
                list.join(", ")
            }
        );
    }
    let body = format!(
        "<h1>{t}</h1><p class=\"lead\">Generic lumped model <code>{f}</code>: {n} coordinates, {e} elements.</p>\
         <h2>Modes</h2>{modes_tab}\
         <h2>Antiresonances</h2><table><thead><tr><th>path</th><th>antiresonances / Hz</th></tr></thead><tbody>{zrows}</tbody></table>\
         <h2>Frequency response</h2><figure>{svg}<figcaption>Amplitude and phase per unit input; dashed: antiresonances (grey) and resonances (orange).</figcaption></figure>",
        t = esc(&title),
        f = esc(&file.display().to_string()),
        n = lm.coordinates().len(),
        e = lm.elements().len(),
        modes_tab = modes_table(&modes),
        svg = svg_inline(&svg),
    );
    crate::write::atomic(&dir.join("index.html"), page(&title, &body).as_bytes())?;
    Ok(summary)
}

pub(crate) fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>{t} — aris report</title><style>{css}</style></head><body><main>{body}\
         <footer>Generated by aris {v}. Self-contained: no external resources.</footer></main></body></html>\n",
        t = esc(title),
        css = CSS,
        v = env!("CARGO_PKG_VERSION"),
    )
}

const CSS: &str = "body{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;color:#1d1d1f;background:#fafafa;margin:0}\
main{max-width:1100px;margin:0 auto;padding:24px 32px 48px;background:#fff}\
h1{font-size:1.7em;margin:0.2em 0 0.3em}h2{font-size:1.25em;border-bottom:1px solid #ddd;padding-bottom:4px;margin-top:1.8em}\
.lead{color:#444}table{border-collapse:collapse;margin:0.8em 0;font-size:0.92em}\
th,td{border-bottom:1px solid #e3e3e3;padding:4px 10px;text-align:left;vertical-align:top}th{background:#f2f4f7}\
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}\
tr.assumed td{background:#fff7e6}tr.default td{color:#888}tr.derived td{color:#35608a}\
.tag{padding:1px 6px;border-radius:3px}.tag.assumed{background:#fff0cc}.tag.default{background:#eee;color:#666}\
figure{margin:1em 0}figcaption{font-size:0.9em;color:#444;margin-top:4px}\
.keys{display:flex;gap:16px;flex-wrap:wrap;margin:1em 0}.keys div{border:1px solid #dde3ea;border-radius:6px;padding:8px 14px;min-width:180px}\
.keys b{display:block;font-size:1.4em}.keys span{color:#555;font-size:0.88em}\
footer{margin-top:3em;color:#888;font-size:0.85em}code{background:#f3f3f3;padding:0 3px}\
@media print{body{background:#fff}main{padding:0;max-width:none}h2{break-after:avoid}figure,table{break-inside:avoid}}";
