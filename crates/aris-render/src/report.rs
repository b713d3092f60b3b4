//! The files of a report: `index.html` (self-contained, figures inline as SVG), a PNG and a
//! CSV behind every figure, `summary.json`; all from an [`aris::report::Report`].

#![allow(clippy::needless_range_loop)] // indices pair the six hub loads with the six fuselage loads

use std::fmt::Write as _;

use aris::nodal::{FUSELAGE_OUTPUTS, HUB_INPUTS};
use aris::report::{
    GenericReport, MarkerKind, ParamSource, ParamValue, Plot, Report, ReportKind, RigReport,
    SystemLink, SystemReport, TuningRow, AXIS_LABEL,
};
use serde_json::json;

use crate::html::{esc, g, modes_table, page, svg_inline};
use crate::plot::{self, CurvePlot, Figure, FrfPlot, MarkerStyle, SpectrumPlot, TimePlot};
use crate::sketch::Sketch;
use crate::{Error, Result};

/// One file of a report: its name (no directories) and its bytes.
pub type File = (String, Vec<u8>);

/// Every file of the report, in memory: `index.html`, `summary.json`, and for each figure
/// `NAME.png` and its data as CSV (`NAME.csv`, plus `transmissibility_matrix.csv` and
/// `isolation.csv` for a nodal system). A front-end writes them into one directory.
pub fn report_files(r: &Report) -> Result<Vec<File>> {
    Ok(report_files_with_summary(r)?.0)
}

/// [`report_files`] and the summary `summary.json` holds (what `aris report --json` prints).
pub fn report_files_with_summary(r: &Report) -> Result<(Vec<File>, serde_json::Value)> {
    let mut files = Vec::new();
    let mut svgs = Vec::new();
    for f in &r.figures {
        let (svg, png) = match &f.plot {
            Plot::Frf(d) => both(&FrfPlot::of(d))?,
            Plot::Time(d) => both(&TimePlot::of(d))?,
            Plot::Spectrum(d) => both(&SpectrumPlot(d))?,
            Plot::Curves(d) => both(&CurvePlot(d))?,
            Plot::Arrangement(d) => both(&Sketch(d))?,
        };
        files.push((format!("{}.png", f.name), png));
        svgs.push(svg);
    }
    let (body, summary) = match &r.kind {
        ReportKind::Rig(k) => rig(r, k, &svgs, &mut files)?,
        ReportKind::Generic(k) => generic(r, k, &svgs, &mut files)?,
        ReportKind::System(k) => system(r, k, &svgs, &mut files)?,
    };
    files.push((
        "summary.json".into(),
        serde_json::to_string_pretty(&summary)
            .map_err(|e| Error::Render(format!("cannot write summary.json: {e}")))?
            .into_bytes(),
    ));
    files.push(("index.html".into(), page(&r.heading, &body).into_bytes()));
    Ok((files, summary))
}

fn both<F: Figure>(f: &F) -> Result<(String, Vec<u8>)> {
    Ok((plot::to_svg(f)?, plot::to_png(f)?))
}

fn csv_file(name: &str, header: &[&str], rows: &[Vec<String>]) -> Result<File> {
    let err = |e: csv::Error| Error::Render(format!("cannot write {name}.csv: {e}"));
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(err)?;
    for r in rows {
        w.write_record(r).map_err(err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::Render(format!("cannot write {name}.csv: {e}")))?;
    Ok((format!("{name}.csv"), bytes))
}

fn frf<'a>(r: &'a Report, name: &str) -> Result<&'a aris::report::FrfFigure> {
    match r.figure(name).map(|f| &f.plot) {
        Some(Plot::Frf(f)) => Ok(f),
        _ => Err(Error::Render(format!(
            "the report has no frequency-response figure `{name}`"
        ))),
    }
}

/// "Dashed: antiresonance (…), resonances (…), rotor harmonics (…)" for a caption.
fn marker_legend(kinds: &[(MarkerKind, &str)]) -> String {
    let parts: Vec<String> = kinds
        .iter()
        .map(|(k, what)| format!("{what} ({})", MarkerStyle::describe(*k)))
        .collect();
    format!("Dashed: {}", parts.join(", "))
}

fn params_table(k: &RigReport) -> String {
    let mut h = String::from(
        "<table><thead><tr><th>symbol</th><th>quantity</th><th>value</th><th>unit</th><th>source</th></tr></thead><tbody>",
    );
    for p in &k.parameters {
        let value = match &p.value {
            ParamValue::Written(s) => s.clone(),
            ParamValue::Number(v) => g(*v),
        };
        if let ParamSource::Stage(n) = p.source {
            let _ = write!(
                h,
                "<tr><td>{}<sub>{n}</sub></td><td>{} {n}</td><td class=\"num\">{}</td><td>{}</td><td>[[isolator.stage]] {n}</td></tr>",
                esc(&p.symbol),
                esc(&p.quantity),
                esc(&value),
                esc(&p.unit)
            );
            continue;
        }
        let (src, class) = match &p.source {
            ParamSource::Assumed => ("assumed (see the file's comment)".to_string(), "assumed"),
            ParamSource::Given => ("given".into(), ""),
            ParamSource::Derived(how) => (how.clone(), "derived"),
            ParamSource::Default => ("default (absent from the file)".into(), "default"),
            ParamSource::Model | ParamSource::Stage(_) => ("the model's value".into(), ""),
        };
        let _ = write!(
            h,
            "<tr class=\"{class}\"><td>{}</td><td>{}</td><td class=\"num\">{}</td><td>{}</td><td>{}</td></tr>",
            esc(&p.symbol),
            esc(&p.quantity),
            esc(&value),
            esc(&p.unit),
            src
        );
    }
    h.push_str("</tbody></table>");
    h
}

fn tuning_table(t: &TuningRow) -> String {
    let f = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.4}"));
    let zeta = t
        .zero_damping_ratio
        .map_or("–".into(), |z| format!("{z:.2e}"));
    format!(
        "<table><thead><tr><th>antiresonance by</th><th>f<sub>a</sub> / Hz</th></tr></thead><tbody>\
         <tr><td>full model: lowest transmission zero of F<sub>R</sub> → M<sub>F</sub>z̈<sub>F</sub>, |s|/2π (zero damping ratio {zeta})</td><td class=\"num\">{}</td></tr>\
         <tr><td>full model with all damping removed</td><td class=\"num\">{}</td></tr>\
         <tr><td>exact tuning equation, {}</td><td class=\"num\">{}</td></tr>\
         <tr><td>simplified tuning equation, {}</td><td class=\"num\">{}</td></tr>\
         {}</tbody></table>",
        f(t.model_hz),
        f(t.model_undamped_hz),
        t.exact_equation,
        f(t.exact_hz.first().copied()),
        t.simplified_equation,
        f(Some(t.simplified_hz)),
        t.variant.as_ref().map_or(String::new(), |(label, hz)| format!(
            "<tr><td>{label} (a variant, not the paper's)</td><td class=\"num\">{}</td></tr>",
            f(Some(*hz))
        )),
    ) + &stage_rows(t)
}

/// Every antiresonance (and the one-stage closed form) of an isolator with stages.
fn stage_rows(t: &TuningRow) -> String {
    if !t.has_stages {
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
        list(&t.model_all_hz),
        list(&t.model_undamped_all_hz),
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

#[allow(clippy::too_many_lines)]
fn rig(
    r: &Report,
    k: &RigReport,
    svgs: &[String],
    files: &mut Vec<File>,
) -> Result<(String, serde_json::Value)> {
    let t = &k.tuning;
    let fa = k.antiresonance_hz;
    let tf = frf(r, "transmissibility")?;
    let (rigid, iso) = (&tf.series[0], &tf.series[1]);
    let rows: Vec<Vec<String>> = tf
        .frequencies_hz
        .iter()
        .enumerate()
        .map(|(n, f)| {
            vec![
                format!("{f:.8e}"),
                format!("{:.10e}", iso.magnitude[n]),
                format!("{:.6}", iso.phase_deg[n]),
                format!("{:.10e}", rigid.magnitude[n]),
                format!("{:.6}", rigid.phase_deg[n]),
            ]
        })
        .collect();
    files.push(csv_file(
        "transmissibility",
        &[
            "freq_hz",
            "transmissibility_mag",
            "transmissibility_phase_deg",
            "rigid_mag",
            "rigid_phase_deg",
        ],
        &rows,
    )?);
    let Some(Plot::Time(th)) = r.figure("time_history").map(|f| &f.plot) else {
        return Err(Error::Render("the rig report has no time history".into()));
    };
    let mut header: Vec<&str> = vec!["t_s"];
    header.extend(th.channels.iter().map(|d| d.name.as_str()));
    let rows: Vec<Vec<String>> =
        th.t.iter()
            .enumerate()
            .map(|(n, t)| {
                let mut r = vec![format!("{t:.9e}")];
                r.extend(th.channels.iter().map(|d| format!("{:.9e}", d.samples[n])));
                r
            })
            .collect();
    files.push(csv_file("time_history", &header, &rows)?);
    let rows: Vec<Vec<String>> = k
        .harmonics
        .iter()
        .enumerate()
        .map(|(j, s)| {
            vec![
                format!("{}", j + 1),
                format!("{:.8e}", s.frequency_hz),
                format!("{:.8e}", s.excitation),
                format!("{:.10e}", s.transmissibility),
                format!("{:.10e}", s.rigid_transmissibility),
                format!("{:.10e}", s.isolation_efficiency),
                format!("{:.8e}", s.transmissibility * s.excitation),
                format!("{:.8e}", s.rigid_transmissibility * s.excitation),
            ]
        })
        .collect();
    files.push(csv_file(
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
    )?);
    let (f_peak, t_peak) = k.peak;
    let at_fa = &k.at_antiresonance;
    let summary = json!({
        "file": r.file,
        "title": r.title,
        "isolator": k.isolator_type,
        "antiresonance_hz": fa,
        "antiresonance_undamped_hz": t.model_undamped_hz,
        "antiresonances_hz": t.model_all_hz,
        "antiresonances_undamped_hz": t.model_undamped_all_hz,
        "antiresonance_exact_hz": t.exact_hz.first(),
        "antiresonance_simplified_hz": t.simplified_hz,
        "equations": { "exact": t.exact_equation, "simplified": t.simplified_equation },
        "resonances_hz": k.resonances_hz,
        "modes": r.modes.modes.iter().map(|m| json!({
            "frequency_hz": m.frequency_hz, "damped_frequency_hz": m.damped_frequency_hz, "damping_ratio": m.damping_ratio,
        })).collect::<Vec<_>>(),
        "isolation_at_antiresonance": {
            "frequency_hz": fa, "transmissibility": at_fa.transmissibility,
            "rigid_transmissibility": at_fa.rigid_transmissibility, "isolation_efficiency": at_fa.isolation_efficiency,
        },
        "peak_transmissibility": { "frequency_hz": f_peak, "transmissibility": t_peak },
        "rotor": { "blades": k.rotor.blades, "rpm": k.rotor.rpm, "from_file": k.rotor.from_file },
        "harmonics": k.harmonics.iter().map(|s| json!({
            "frequency_hz": s.frequency_hz,
            "excitation": s.excitation,
            "transmissibility": s.transmissibility,
            "rigid_transmissibility": s.rigid_transmissibility,
            "isolation_efficiency": s.isolation_efficiency,
        })).collect::<Vec<_>>(),
        "isolation_case": k.isolation_case.iter().map(|d| (d.name.clone(), json!({
            "unit": d.unit,
            "amplitude": d.amplitude,
            "phase_deg": d.phase_deg,
        }))).collect::<serde_json::Map<_, _>>(),
    });
    let mut harm_rows = String::new();
    for (j, s) in k.harmonics.iter().enumerate() {
        let _ = write!(
            harm_rows,
            "<tr><td>{}·n·Ω</td><td class=\"num\">{:.3}</td><td class=\"num\">{}</td><td class=\"num\">{:.4e}</td><td class=\"num\">{:.4}</td><td class=\"num\">{:.2} %</td></tr>",
            j + 1,
            s.frequency_hz,
            g(s.excitation),
            s.transmissibility,
            s.rigid_transmissibility,
            100.0 * s.isolation_efficiency
        );
    }
    let mut case_rows = String::new();
    for d in &k.isolation_case {
        let _ = write!(
            case_rows,
            "<tr><td>{}</td><td>{}</td><td class=\"num\">{:.4e}</td><td class=\"num\">{:.2}</td></tr>",
            esc(&d.name),
            esc(&d.unit),
            d.amplitude,
            d.phase_deg
        );
    }
    let rotor_note = if k.rotor.from_file {
        format!(
            "the file's rotor: {} blades at {} rpm, n·Ω = {:.3} Hz",
            k.rotor.blades,
            g(k.rotor.rpm),
            k.rotor.blade_passage_hz
        )
    } else {
        format!(
            "the file has no <code>[rotor]</code>: assumed a four-bladed rotor (as the BK 117) whose 4Ω falls on the antiresonance ({:.1} rpm), with 1000, 300 and 100 N at 4Ω, 8Ω, 12Ω",
            k.rotor.rpm
        )
    };
    let captions = [
        format!(
            "Amplitude and phase of the fuselage-c.g. transmissibility (cf. the paper's Figs. 10 and 11). {}. The rigid mount is the rig with the isolator replaced by a rigid link. Peak at the isolation-system resonance: |T| = {t_peak:.3} at {f_peak:.3} Hz.",
            marker_legend(&[
                (MarkerKind::Antiresonance, "antiresonance"),
                (MarkerKind::Resonance, "resonances"),
                (MarkerKind::Harmonic, "rotor harmonics"),
            ])
        ),
        "Time histories in the isolation case: F_R = 1000 N sin(2π f_a t), steady state (cf. Figs. 12 and 13). The fuselage acceleration nearly vanishes while the pendulum mass swings against the gearbox.".to_string(),
        format!(
            "The isolator as a notch filter (cf. Fig. 3): the rotor's excitation spectrum in, the fuselage's inertia force M_F z̈_F out, with the isolator and with a rigid mount. Rotor: {rotor_note}."
        ),
    ];
    let iso_desc = match k.isolator_type.as_str() {
        "mechanical" => "mechanical pendulum (section 4, Eq. 1, Appendix A)",
        _ => "hydraulic bellows (section 5, Eq. 4, Appendix B)",
    };
    let resonances = &k.resonances_hz;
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
        title = esc(&r.heading),
        file = esc(&r.file),
        eff = 100.0 * at_fa.isolation_efficiency,
        nres = resonances.len(),
        res0 = resonances.first().map_or("–".into(), |f| format!("{f:.2} Hz")),
        params = params_table(k),
        tuning = tuning_table(t),
        modes_tab = modes_table(&r.modes),
        f0 = svg_inline(&svgs[0]),
        c0 = esc(&captions[0]),
        f1 = svg_inline(&svgs[1]),
        c1 = esc(&captions[1]),
        f2 = svg_inline(&svgs[2]),
        c2 = captions[2],
    );
    Ok((body, summary))
}

fn generic(
    r: &Report,
    k: &GenericReport,
    svgs: &[String],
    files: &mut Vec<File>,
) -> Result<(String, serde_json::Value)> {
    let fig = frf(r, "frequency_response")?;
    let mut header = vec!["freq_hz".to_string()];
    for p in &k.paths {
        header.push(format!("{}_mag", p.output));
        header.push(format!("{}_phase_deg", p.output));
    }
    let rows: Vec<Vec<String>> = fig
        .frequencies_hz
        .iter()
        .enumerate()
        .map(|(n, f)| {
            let mut row = vec![format!("{f:.8e}")];
            for s in &fig.series {
                row.push(format!("{:.10e}", s.magnitude[n]));
                row.push(format!("{:.6}", s.phase_deg[n]));
            }
            row
        })
        .collect();
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    files.push(csv_file("frequency_response", &hdr, &rows)?);
    let summary = json!({
        "file": r.file,
        "title": r.title,
        "antiresonance_hz": k.antiresonance_hz,
        "resonances_hz": k.resonances_hz,
        "paths": k.paths.iter().map(|z| json!({
            "channel": z.output,
            "antiresonances_hz": z.antiresonances_hz,
        })).collect::<Vec<_>>(),
        "harmonics": [],
    });
    let mut zrows = String::new();
    for z in &k.paths {
        let list: Vec<String> = z
            .antiresonances_hz
            .iter()
            .map(|a| format!("{a:.4}"))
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
         <h2>Frequency response</h2><figure>{svg}<figcaption>Amplitude and phase per unit input; {legend}.</figcaption></figure>",
        t = esc(&r.heading),
        f = esc(&r.file),
        n = k.coordinates,
        e = k.elements,
        modes_tab = modes_table(&r.modes),
        svg = svg_inline(&svgs[0]),
        legend = marker_legend(&[
            (MarkerKind::Antiresonance, "antiresonances"),
            (MarkerKind::Resonance, "resonances"),
        ])
        .replacen("Dashed", "dashed", 1),
    );
    Ok((body, summary))
}

#[allow(clippy::too_many_lines)]
fn system(
    r: &Report,
    k: &SystemReport,
    svgs: &[String],
    files: &mut Vec<File>,
) -> Result<(String, serde_json::Value)> {
    // Hinge study.
    let mut rows = Vec::new();
    for c in &k.hinge.lateral {
        let mut row = vec!["lateral".to_string(), format!("{:.6e}", c.stiffness)];
        row.extend(c.residual.iter().map(|v| format!("{v:.10e}")));
        rows.push(row);
    }
    if let Some(b) = &k.hinge.bending {
        for c in b {
            let mut row = vec!["bending".to_string(), format!("{:.6e}", c.stiffness)];
            row.extend(c.residual.iter().map(|v| format!("{v:.10e}")));
            rows.push(row);
        }
    }
    files.push(csv_file(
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
    )?);
    let tf = frf(r, "transmissibility")?;
    let freqs = &tf.frequencies_hz;
    let mut header = vec!["freq_hz".to_string()];
    for j in 0..6 {
        header.push(format!("{}_{}_mag", HUB_INPUTS[j], FUSELAGE_OUTPUTS[j]));
        header.push(format!(
            "{}_{}_phase_deg",
            HUB_INPUTS[j], FUSELAGE_OUTPUTS[j]
        ));
    }
    let rows: Vec<Vec<String>> = (0..freqs.len())
        .map(|n| {
            let mut row = vec![format!("{:.8e}", freqs[n])];
            for s in &tf.series {
                row.push(format!("{:.10e}", s.magnitude[n]));
                row.push(format!("{:.6}", s.phase_deg[n]));
            }
            row
        })
        .collect();
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    files.push(csv_file("transmissibility", &hdr, &rows)?);
    // The whole 6×6 matrix over frequency, magnitude and phase.
    let mut header = vec!["freq_hz".to_string()];
    for c in &k.matrix_frf {
        header.push(format!("{}_{}_mag", c.input, c.output));
        header.push(format!("{}_{}_phase_deg", c.input, c.output));
    }
    let rows: Vec<Vec<String>> = (0..freqs.len())
        .map(|n| {
            let mut row = vec![format!("{:.8e}", freqs[n])];
            for c in &k.matrix_frf {
                row.push(format!("{:.10e}", c.magnitude[n]));
                row.push(format!("{:.6}", c.phase_deg[n]));
            }
            row
        })
        .collect();
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    files.push(csv_file("transmissibility_matrix", &hdr, &rows)?);
    let mut rows = Vec::new();
    for (j, h) in k.harmonics.iter().enumerate() {
        for a in 0..6 {
            rows.push(vec![
                format!("{}", j + 1),
                format!("{:.8e}", h.frequency_hz),
                AXIS_LABEL[a].to_string(),
                format!("{:.10e}", h.transmissibility[a]),
                format!("{:.10e}", h.rigid_transmissibility[a]),
                format!("{:.10e}", h.isolation_efficiency[a]),
            ]);
        }
    }
    files.push(csv_file(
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
    )?);
    let per_axis = |v: &[f64; 6]| {
        (0..6)
            .map(|a| (AXIS_LABEL[a].to_string(), json!(v[a])))
            .collect::<serde_json::Map<_, _>>()
    };
    let summary = json!({
        "file": r.file,
        "title": r.title,
        "antiresonance_hz": k.tuning_hz,
        "isolators": k.tunings.iter().map(|t| json!({
            "name": t.name,
            "type": t.isolator_type,
            "antiresonance_hz": t.model_hz,
            "antiresonance_exact_hz": t.exact_hz.first(),
        })).collect::<Vec<_>>(),
        "resonances_hz": k.resonances_hz,
        "rigid_body_modes": r.modes.rigid_body,
        "rotor": { "blades": k.rotor.blades, "rpm": k.rotor.rpm, "from_file": k.rotor.from_file },
        "harmonics": k.harmonics.iter().map(|h| json!({
            "frequency_hz": h.frequency_hz,
            "transmissibility": per_axis(&h.transmissibility),
            "isolation_efficiency": per_axis(&h.isolation_efficiency),
        })).collect::<Vec<_>>(),
    });
    let mut iso_rows = String::new();
    for pi in &k.isolators {
        let v = |x: &[f64; 3]| format!("({}, {}, {})", g(x[0]), g(x[1]), g(x[2]));
        let (ty, md, fa) = match (&pi.link, &pi.tuning_hz) {
            (
                SystemLink::Isolator {
                    isolator_type,
                    pendulum_mass,
                },
                Some((model, exact, simplified)),
            ) => (
                isolator_type.clone(),
                g(*pendulum_mass),
                format!(
                    "{:.4} / {:.4} / {:.4}",
                    model.unwrap_or(f64::NAN),
                    exact.unwrap_or(f64::NAN),
                    simplified
                ),
            ),
            (SystemLink::Strut { k }, _) => {
                (format!("strut k = {}", g(*k)), "–".into(), "–".into())
            }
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
    for (j, h) in k.harmonics.iter().enumerate() {
        let _ = write!(
            eff_rows,
            "<tr><td>{}·n·Ω</td><td class=\"num\">{:.3}</td>",
            j + 1,
            h.frequency_hz
        );
        for a in 0..6 {
            let _ = write!(
                eff_rows,
                "<td class=\"num\">{:.2} %</td>",
                100.0 * h.isolation_efficiency[a]
            );
        }
        eff_rows.push_str("</tr>");
    }
    let mut mat = String::from("<table><thead><tr><th>fuselage \\ hub</th>");
    for name in HUB_INPUTS {
        let _ = write!(mat, "<th>{name}</th>");
    }
    mat.push_str("</tr></thead><tbody>");
    for (o, row) in k.matrix_at_blade_passage.iter().enumerate() {
        let _ = write!(mat, "<tr><td>{}</td>", FUSELAGE_OUTPUTS[o]);
        for v in row {
            let _ = write!(mat, "<td class=\"num\">{v:.3e}</td>");
        }
        mat.push_str("</tr>");
    }
    mat.push_str("</tbody></table>");
    let mut pts = String::new();
    if !k.points.names.is_empty() {
        pts.push_str("<table><thead><tr><th>acceleration \\ hub load</th>");
        for name in HUB_INPUTS {
            let _ = write!(pts, "<th>{name}</th>");
        }
        pts.push_str("</tr></thead><tbody>");
        for (nm, row) in k.points.names.iter().zip(&k.points.values) {
            let _ = write!(pts, "<tr><td>{}</td>", esc(nm));
            for v in row {
                let _ = write!(pts, "<td class=\"num\">{v:.3e}</td>");
            }
            pts.push_str("</tr>");
        }
        pts.push_str("</tbody></table>");
    }
    let (blades, rpm) = (k.rotor.blades, k.rotor.rpm);
    let f1 = k.rotor.blade_passage_hz;
    let rotor_note = if k.rotor.from_file {
        format!("the file's rotor: {blades} blades at {} rpm", g(rpm))
    } else {
        format!("no <code>[rotor]</code> in the file: assumed four blades with 4Ω on the isolators' tuning ({rpm:.1} rpm)")
    };
    let legend = marker_legend(&[
        (MarkerKind::Tuning, "isolator tuning"),
        (MarkerKind::Resonance, "resonances"),
        (MarkerKind::Harmonic, "rotor harmonics"),
    ]);
    let e_fz = 100.0
        * k.harmonics
            .first()
            .map_or(f64::NAN, |h| h.isolation_efficiency[2]);
    let body = format!(
        "<h1>{t}</h1><p class=\"lead\">Multi-axis nodal isolation system (D. Braun 1980, section 2 and Fig. 1): gearbox {gm} kg on {ni} isolators, fuselage {fm} kg{el}. Model file <code>{f}</code>.</p>\
         <div class=\"keys\"><div><b>{common}</b><span>isolator tuning (undamped model)</span></div>\
         <div><b>{e_fz:.2} %</b><span>vertical isolation at n·Ω = {f1:.2} Hz</span></div>\
         <div><b>{nrb}</b><span>rigid-body modes (free-free: 6)</span></div></div>\
         <h2>1. Arrangement</h2><figure>{sk}<figcaption>Isolator lines from the gearbox point to the fuselage point; ideal quasi-hinges couple only along each axis.</figcaption></figure>\
         <table><thead><tr><th>isolator</th><th>type</th><th>gearbox point / m</th><th>fuselage point / m</th><th>axis</th><th>M<sub>D</sub> / kg</th><th>f<sub>a</sub> model / exact / simplified, Hz</th><th>hinge lateral / bending</th></tr></thead><tbody>{iso_rows}</tbody></table>\
         <h2>2. Per-axis transmissibility</h2><figure>{ft}<figcaption>Fuselage c.g. load per hub load of the same component (diagonal of the transmissibility matrix). {legend}.</figcaption></figure>\
         <h2>3. Isolation per axis at the rotor harmonics</h2><p>Rotor: {rotor_note}. Isolation efficiency η = 1 − |T<sub>jj</sub>| / |T<sub>rigid,jj</sub>|, with T<sub>rigid</sub> the gearbox joined rigidly to the fuselage's rigid-body motion at the gearbox c.g.</p>\
         <table><thead><tr><th>harmonic</th><th>f / Hz</th><th>Fx</th><th>Fy</th><th>Fz</th><th>Mx</th><th>My</th><th>Mz</th></tr></thead><tbody>{eff_rows}</tbody></table>\
         <h2>4. Transmissibility matrix at n·Ω = {f1:.3} Hz</h2><p>|fuselage c.g. load / hub load| (N/N, N/(N m), N m/N, N m/(N m)); the whole matrix over frequency is in <code>transmissibility_matrix.csv</code>.</p>{mat}\
         <h3>Fuselage points at n·Ω</h3>{pts}\
         <h2>5. Secondary stiffness in the quasi-hinges</h2><p>The paper: damping and secondary springs in the transmission suspension impair the isolation. Every isolator's hinges given the same lateral (and, where the mode shapes carry rotations, bending) stiffness; the residual at the tuning frequency rises continuously from the ideal hinges' value (which only damping sets).</p><figure>{sh}<figcaption>Residual fraction 1 − η per axis at the isolators' tuning frequency.</figcaption></figure>\
         <h2>6. Modes of the coupled system</h2>{modes_tab}",
        t = esc(&r.heading),
        gm = g(k.gearbox_mass),
        ni = k.isolators.len(),
        fm = g(k.fuselage_mass),
        el = if k.elastic_modes == 0 { ", rigid".to_string() } else { format!(" with {} elastic modes", k.elastic_modes) },
        f = esc(&r.file),
        common = k.tuning_hz.map_or("–".into(), |f| format!("{f:.3} Hz")),
        nrb = r.modes.rigid_body,
        sk = svg_inline(&svgs[0]),
        ft = svg_inline(&svgs[1]),
        sh = svg_inline(&svgs[2]),
        modes_tab = modes_table(&r.modes),
    );
    Ok((body, summary))
}
