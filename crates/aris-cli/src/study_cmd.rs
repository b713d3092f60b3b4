//! `aris params`, `aris sweep`, `aris study`: design studies over a model file's parameters.
//! The library computes ([`aris::study`], [`aris::metrics`], [`aris::params`]); this file reads
//! the files, runs the designs on a thread pool with a progress bar, and presents the result.

use std::path::{Path, PathBuf};

use anyhow::Result;
use aris::error::line_col;
use aris::metrics::{available, Metric, MetricOptions};
use aris::montecarlo::MonteCarloResult;
use aris::params::ParameterSpace;
use aris::robustness::RpmRobustness;
use aris::sensitivity::Sensitivities;
use aris::study::{Axis, Spacing, SweepResult};
use aris::study_file::{Plan, StudyFile};
use clap::Args;
use comfy_table::{presets, CellAlignment, Table};
use serde_json::json;

use crate::commands::{csv_io, UsageError};
use crate::load::FileError;

/// `aris sweep`'s arguments.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The model file (TOML).
    pub file: PathBuf,
    /// The parameter, by its path in the file (e.g. `isolator.m_d`); `aris params FILE` lists
    /// them.
    #[arg(long)]
    pub param: String,
    /// First value.
    #[arg(long, allow_negative_numbers = true, requires = "to")]
    pub from: Option<f64>,
    /// Last value (included).
    #[arg(long, allow_negative_numbers = true, requires = "from")]
    pub to: Option<f64>,
    /// Number of values (with --from/--to).
    #[arg(long, default_value_t = 21)]
    pub points: usize,
    /// Space the values logarithmically.
    #[arg(long)]
    pub log: bool,
    /// The values, comma-separated (instead of --from/--to).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true, conflicts_with_all = ["from", "to"])]
    pub values: Vec<f64>,
    /// A second parameter (full grid with the first).
    #[arg(long)]
    pub param2: Option<String>,
    /// Its values, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        requires = "param2"
    )]
    pub values2: Vec<f64>,
    /// A metric; repeat for several (`aris params FILE` lists them).
    #[arg(long = "metric", required = true)]
    pub metrics: Vec<String>,
    /// Rotor speed, rpm, for a file without `[rotor]` (rotor-harmonic metrics).
    #[arg(long)]
    pub rotor_rpm: Option<f64>,
    /// Blade count with --rotor-rpm.
    #[arg(long, default_value_t = 4)]
    pub blades: u32,
    #[command(flatten)]
    pub out: OutArgs,
}

/// Outputs shared by the study commands.
#[derive(Debug, Args)]
pub struct OutArgs {
    /// Write one row per design as CSV to this file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write a plot (.svg or .png): the metrics over the parameter, stacked.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Renders a library error against a file's text (file:line:col and the line).
fn file_error(path: &Path, source: &str, e: &aris::Error) -> FileError {
    let at = e.span().filter(|s| s.end > 0).map(|span| {
        let (line, col) = line_col(source, span.start);
        (
            line,
            col,
            source.lines().nth(line - 1).unwrap_or("").to_string(),
        )
    });
    FileError {
        path: path.to_path_buf(),
        message: e.to_string(),
        at,
    }
}

fn read(path: &Path, what: &str) -> Result<String> {
    let s = std::fs::read_to_string(path).map_err(|e| FileError {
        path: path.to_path_buf(),
        message: format!("cannot read the {what}: {e}"),
        at: None,
    })?;
    crate::write::protect(path);
    Ok(s)
}

fn space(file: &Path, rotor: Option<(u32, f64)>) -> Result<ParameterSpace> {
    let src = read(file, "model file")?;
    let s = ParameterSpace::from_toml(&src).map_err(|e| file_error(file, &src, &e))?;
    Ok(match rotor {
        Some((blades, rpm)) => s
            .with_rotor_if_missing(blades, rpm)
            .map_err(|e| UsageError(format!("--rotor-rpm {rpm} --blades {blades}: {e}")))?,
        None => s,
    })
}

fn table() -> Table {
    let mut t = Table::new();
    t.load_preset(presets::UTF8_HORIZONTAL_ONLY);
    t
}

/// `aris params FILE`.
pub fn params(file: &Path, json_out: bool) -> Result<()> {
    let s = space(file, None)?;
    let metrics = available(s.base());
    if json_out {
        return crate::out::json(&json!({
            "file": file.display().to_string(),
            "parameters": s.parameters().iter().map(|p| json!({"path": p.path, "value": p.value, "unit": p.unit})).collect::<Vec<_>>(),
            "metrics": metrics.iter().map(|(n, u, w)| json!({"name": n, "unit": u, "description": w})).collect::<Vec<_>>(),
        }));
    }
    let mut t = table();
    t.set_header(vec!["parameter", "value", "unit"]);
    for p in s.parameters() {
        t.add_row(vec![
            p.path.clone(),
            format!("{}", p.value),
            p.unit.to_string(),
        ]);
    }
    crate::outln!("{t}");
    let mut t = table();
    t.set_header(vec!["metric", "unit", "what"]);
    for (n, u, w) in metrics {
        t.add_row(vec![n, u, w]);
    }
    crate::outln!("{t}");
    Ok(())
}

/// Runs a study on rayon's global pool, which the global `--threads N` sizes (main.rs).
fn on_pool<R>(f: impl FnOnce() -> R) -> R {
    f()
}

fn progress_bar(designs: usize) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if designs < 50 || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(designs as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} designs, {eta} left")
    {
        pb.set_style(style);
    }
    pb
}

fn metrics(names: &[String], s: &ParameterSpace) -> Result<Vec<Metric>> {
    names
        .iter()
        .map(|n| Metric::parse(n, s.base()).map_err(Into::into))
        .collect()
}

/// `aris sweep FILE --param P ...`.
pub fn sweep(a: &SweepArgs, json_out: bool) -> Result<()> {
    crate::commands::check_plot_path(a.out.plot.as_deref())?;
    crate::commands::check_outputs(a.out.csv.as_deref(), a.out.plot.as_deref())?;
    let s = space(&a.file, a.rotor_rpm.map(|r| (a.blades, r)))?;
    let spacing = match (a.from, a.to) {
        (Some(from), Some(to)) if a.log => Spacing::Log {
            from,
            to,
            points: a.points,
        },
        (Some(from), Some(to)) => Spacing::Linear {
            from,
            to,
            points: a.points,
        },
        _ if !a.values.is_empty() => Spacing::List(a.values.clone()),
        _ => return Err(UsageError(
            "give the parameter's range: --from A --to B [--points N] [--log], or --values a,b,c"
                .into(),
        )
        .into()),
    };
    let mut axes = vec![Axis {
        parameter: s.index(&a.param)?,
        values: spacing
            .values()
            .map_err(|e| UsageError(format!("--param {}: {e}", a.param)))?,
    }];
    if let Some(p2) = &a.param2 {
        if a.values2.is_empty() {
            return Err(UsageError("--param2 needs --values2 a,b,c".into()).into());
        }
        axes.push(Axis {
            parameter: s.index(p2)?,
            values: Spacing::List(a.values2.clone()).values()?,
        });
    }
    let m = metrics(&a.metrics, &s)?;
    run_sweep(&a.file, &s, &axes, &m, &a.out, json_out)
}

fn run_sweep(
    file: &Path,
    s: &ParameterSpace,
    axes: &[Axis],
    m: &[Metric],
    out: &OutArgs,
    json_out: bool,
) -> Result<()> {
    let n: usize = axes.iter().map(|a| a.values.len()).product();
    let pb = progress_bar(n);
    let r = on_pool(|| {
        aris::study::sweep(s, axes, m, &MetricOptions::default(), &|k| pb.inc(k as u64))
    })?;
    pb.finish_and_clear();
    present_sweep(file, &r, out, json_out)
}

fn num(v: f64) -> String {
    format!("{v:e}")
}

fn present_sweep(file: &Path, r: &SweepResult, out: &OutArgs, json_out: bool) -> Result<()> {
    if let Some(path) = &out.csv {
        crate::write::stream(path, |o| {
            let mut w = csv::Writer::from_writer(o);
            let mut header: Vec<String> = r.parameters.clone();
            header.extend(r.metrics.iter().cloned());
            header.push("error".into());
            w.write_record(&header).map_err(csv_io)?;
            for row in &r.rows {
                let mut rec: Vec<String> = row.parameters.iter().map(|v| num(*v)).collect();
                match &row.metrics {
                    Ok(v) => {
                        rec.extend(v.iter().map(|v| num(*v)));
                        rec.push(String::new());
                    }
                    Err(e) => {
                        rec.extend(r.metrics.iter().map(|_| String::new()));
                        rec.push(e.clone());
                    }
                }
                w.write_record(&rec).map_err(csv_io)?;
            }
            w.flush()?;
            Ok(())
        })?;
    }
    if let Some(path) = &out.plot {
        let plot = crate::study_plot::StackPlot::of_sweep(file, r);
        crate::plot::write(&plot, path)?;
    }
    if json_out {
        return crate::out::json(&json!({
            "file": file.display().to_string(),
            "kind": "sweep",
            "parameters": r.parameters.iter().zip(&r.parameter_units).zip(&r.axis_values)
                .map(|((p, u), v)| json!({"path": p, "unit": u, "values": v})).collect::<Vec<_>>(),
            "metrics": r.metrics.iter().zip(&r.metric_units).map(|(n, u)| json!({"name": n, "unit": u})).collect::<Vec<_>>(),
            "rows": r.rows.iter().map(|row| match &row.metrics {
                Ok(v) => json!({"parameters": row.parameters, "metrics": v, "error": null}),
                Err(e) => json!({"parameters": row.parameters, "metrics": null, "error": e}),
            }).collect::<Vec<_>>(),
        }));
    }
    let mut t = table();
    let mut header: Vec<String> = r
        .parameters
        .iter()
        .zip(&r.parameter_units)
        .map(|(p, u)| format!("{p} / {u}"))
        .collect();
    header.extend(
        r.metrics
            .iter()
            .zip(&r.metric_units)
            .map(|(m, u)| format!("{m} / {u}")),
    );
    let failed = r.rows.iter().filter(|r| r.metrics.is_err()).count();
    if failed > 0 {
        header.push("not evaluated".into());
    }
    t.set_header(header);
    for row in &r.rows {
        let mut rec: Vec<String> = row.parameters.iter().map(|v| format!("{v:.6}")).collect();
        match &row.metrics {
            Ok(v) => rec.extend(v.iter().map(|v| format!("{v:.6}"))),
            Err(e) => {
                rec.extend(r.metrics.iter().map(|_| "–".to_string()));
                rec.push(e.clone());
            }
        }
        t.add_row(rec);
    }
    for i in 0..t.column_count() {
        if let Some(c) = t.column_mut(i) {
            c.set_cell_alignment(CellAlignment::Right);
        }
    }
    crate::outln!("{t}");
    if failed > 0 {
        crate::outln!(
            "{failed} of {} designs could not be evaluated (reason in the row)",
            r.rows.len()
        );
    }
    Ok(())
}

/// `aris study FILE STUDY.toml`.
pub fn study(file: &Path, study: &Path, out: &OutArgs, json_out: bool) -> Result<()> {
    crate::commands::check_plot_path(out.plot.as_deref())?;
    crate::commands::check_outputs(out.csv.as_deref(), out.plot.as_deref())?;
    let src = read(study, "study file")?;
    let sf = StudyFile::from_toml(&src).map_err(|e| file_error(study, &src, &e))?;
    let s = space(file, None)?;
    let s = match sf.rotor() {
        Some((blades, rpm)) => s
            .with_rotor_if_missing(blades, rpm)
            .map_err(|e| file_error(study, &src, &e))?,
        None => s,
    };
    let plan = sf.plan(&s).map_err(|e| file_error(study, &src, &e))?;
    match plan {
        Plan::Sweep { axes, metrics } => run_sweep(file, &s, &axes, &metrics, out, json_out),
        Plan::MonteCarlo {
            parameters,
            metrics,
            requirements,
            samples,
            seed,
            sampling,
        } => {
            let pb = progress_bar(samples);
            let r = on_pool(|| {
                aris::montecarlo::monte_carlo(
                    &s,
                    &parameters,
                    &metrics,
                    &requirements,
                    samples,
                    seed,
                    sampling,
                    &MetricOptions::default(),
                    &|k| pb.inc(k as u64),
                )
            })?;
            pb.finish_and_clear();
            present_mc(file, &r, out, json_out)
        }
        Plan::Sensitivity {
            metrics,
            parameters,
        } => {
            let r = metrics
                .iter()
                .map(|m| aris::sensitivity::sensitivities(&s, m, &parameters))
                .collect::<aris::Result<Vec<_>>>()?;
            present_sensitivity(file, &r, out, json_out)
        }
        Plan::Rpm {
            axis,
            from,
            to,
            points,
            requirement,
        } => {
            let r =
                aris::robustness::rpm_robustness(s.base(), axis, from, to, points, requirement)?;
            present_rpm(file, &r, out, json_out)
        }
    }
}

fn present_mc(file: &Path, r: &MonteCarloResult, out: &OutArgs, json_out: bool) -> Result<()> {
    if let Some(path) = &out.csv {
        crate::write::stream(path, |o| {
            let mut w = csv::Writer::from_writer(o);
            let mut header = vec!["sample".to_string()];
            header.extend(r.parameters.iter().cloned());
            header.extend(r.metrics.iter().cloned());
            header.push("error".into());
            w.write_record(&header).map_err(csv_io)?;
            for (i, (p, m)) in r.samples.iter().enumerate() {
                let mut rec = vec![i.to_string()];
                rec.extend(p.iter().map(|v| num(*v)));
                match m {
                    Ok(v) => {
                        rec.extend(v.iter().map(|v| num(*v)));
                        rec.push(String::new());
                    }
                    Err(e) => {
                        rec.extend(r.metrics.iter().map(|_| String::new()));
                        rec.push(e.clone());
                    }
                }
                w.write_record(&rec).map_err(csv_io)?;
            }
            w.flush()?;
            Ok(())
        })?;
    }
    if let Some(path) = &out.plot {
        let panels = r
            .metrics
            .iter()
            .zip(&r.metric_units)
            .zip(&r.summaries)
            .map(|((m, u), s)| {
                let pts = s
                    .histogram
                    .iter()
                    .flat_map(|&(x, c)| [(x, c as f64), (x + s.bin_width, c as f64)])
                    .collect();
                (
                    "samples per bin".to_string(),
                    vec![(format!("{m} / {u}"), pts)],
                )
            })
            .collect();
        let plot = crate::study_plot::StackPlot {
            title: format!("Monte Carlo of {}: histograms", file.display()),
            x_label: "metric value (see legend)".into(),
            panels,
        };
        crate::plot::write(&plot, path)?;
    }
    let failures: Vec<_> = r.failures.iter().take(10).collect();
    let why = |f: &(usize, Option<usize>, f64)| match f.1 {
        Some(k) => format!("{} (misses by {:.3e} relative)", r.requirements[k], f.2),
        None => r.samples[f.0].1.as_ref().err().cloned().unwrap_or_default(),
    };
    if json_out {
        return crate::out::json(&json!({
            "file": file.display().to_string(),
            "kind": "monte_carlo",
            "parameters": r.parameters,
            "samples": r.samples.len(),
            "metrics": r.metrics.iter().zip(&r.metric_units).zip(&r.summaries).map(|((m, u), s)| json!({
                "name": m, "unit": u, "count": s.count, "mean": s.mean, "std": s.std,
                "percentiles": s.percentiles.iter().map(|(p, v)| json!({"percent": p, "value": v})).collect::<Vec<_>>(),
                "histogram": s.histogram.iter().map(|(x, c)| json!({"from": x, "to": x + s.bin_width, "count": c})).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "requirements": r.requirements,
            "yield": r.yield_fraction,
            "failures": r.failures.iter().map(|f| json!({
                "sample": f.0,
                "parameters": r.samples[f.0].0,
                "requirement": f.1.map(|k| r.requirements[k].clone()),
                "violation": if f.2.is_finite() { json!(f.2) } else { json!(null) },
                "error": r.samples[f.0].1.as_ref().err(),
            })).collect::<Vec<_>>(),
        }));
    }
    let mut t = table();
    t.set_header(vec![
        "metric", "unit", "n", "mean", "std", "p1", "p5", "p50", "p95", "p99",
    ]);
    for ((m, u), s) in r.metrics.iter().zip(&r.metric_units).zip(&r.summaries) {
        let mut row = vec![
            m.clone(),
            u.clone(),
            s.count.to_string(),
            format!("{:.6}", s.mean),
            format!("{:.3e}", s.std),
        ];
        row.extend(s.percentiles.iter().map(|(_, v)| format!("{v:.6}")));
        t.add_row(row);
    }
    for i in 2..t.column_count() {
        if let Some(c) = t.column_mut(i) {
            c.set_cell_alignment(CellAlignment::Right);
        }
    }
    crate::outln!("{t}");
    if !r.requirements.is_empty() {
        crate::outln!(
            "yield {:.2} % of {} samples against {}",
            100.0 * r.yield_fraction,
            r.samples.len(),
            r.requirements.join(" and ")
        );
        if !failures.is_empty() {
            crate::outln!(
                "failing designs, worst first ({} in all):",
                r.failures.len()
            );
            for f in failures {
                let p: Vec<String> = r
                    .parameters
                    .iter()
                    .zip(&r.samples[f.0].0)
                    .map(|(n, v)| format!("{n} = {v:.6e}"))
                    .collect();
                crate::outln!("  sample {}: {}: {}", f.0, p.join(", "), why(f));
            }
        }
    }
    Ok(())
}

fn present_sensitivity(
    file: &Path,
    r: &[Sensitivities],
    out: &OutArgs,
    json_out: bool,
) -> Result<()> {
    if let Some(path) = &out.csv {
        crate::write::stream(path, |o| {
            let mut w = csv::Writer::from_writer(o);
            w.write_record(["metric", "parameter", "sensitivity"])
                .map_err(csv_io)?;
            for s in r {
                for (p, v) in &s.ranked {
                    w.write_record([s.metric.as_str(), p, &num(*v)])
                        .map_err(csv_io)?;
                }
            }
            w.flush()?;
            Ok(())
        })?;
    }
    if let Some(path) = &out.plot {
        let plot = crate::study_plot::TornadoPlot {
            title: format!("sensitivities, {}", file.display()),
            panels: r
                .iter()
                .map(|s| {
                    (
                        format!("∂ln {} / ∂ln p", s.metric),
                        s.ranked.iter().take(15).cloned().collect(),
                    )
                })
                .collect(),
        };
        crate::plot::write(&plot, path)?;
    }
    if json_out {
        return crate::out::json(&json!({
            "file": file.display().to_string(),
            "kind": "sensitivity",
            "metrics": r.iter().map(|s| json!({
                "name": s.metric,
                "value": s.value,
                "sensitivities": s.ranked.iter().map(|(p, v)| json!({"parameter": p, "sensitivity": v})).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        }));
    }
    for s in r {
        crate::outln!(
            "{} = {:.6} at the file's design; S = ∂ln(metric)/∂ln(p), % per %, exact (Eq. 2 / 5 with dual numbers)",
            s.metric,
            s.value
        );
        let mut t = table();
        t.set_header(vec!["rank", "parameter", "S"]);
        for (k, (p, v)) in s.ranked.iter().enumerate() {
            t.add_row(vec![(k + 1).to_string(), p.clone(), format!("{v:+.6}")]);
        }
        if let Some(c) = t.column_mut(2) {
            c.set_cell_alignment(CellAlignment::Right);
        }
        crate::outln!("{t}");
    }
    Ok(())
}

fn present_rpm(file: &Path, r: &RpmRobustness, out: &OutArgs, json_out: bool) -> Result<()> {
    if let Some(path) = &out.csv {
        crate::write::stream(path, |o| {
            let mut w = csv::Writer::from_writer(o);
            let mut header = vec!["rpm".to_string()];
            for h in &r.harmonics {
                header.push(format!("transmissibility.{}P", h.multiple));
                header.push(format!("isolation_efficiency.{}P", h.multiple));
            }
            w.write_record(&header).map_err(csv_io)?;
            for (i, rpm) in r.rpm.iter().enumerate() {
                let mut rec = vec![num(*rpm)];
                for h in &r.harmonics {
                    rec.push(num(h.transmissibility[i]));
                    rec.push(num(h.isolation_efficiency[i]));
                }
                w.write_record(&rec).map_err(csv_io)?;
            }
            w.flush()?;
            Ok(())
        })?;
    }
    if let Some(path) = &out.plot {
        let panels = r
            .harmonics
            .iter()
            .map(|h| {
                (
                    format!("η at {}P", h.multiple),
                    vec![(
                        format!("{}·Ω", h.multiple),
                        r.rpm
                            .iter()
                            .copied()
                            .zip(h.isolation_efficiency.iter().copied())
                            .collect(),
                    )],
                )
            })
            .collect();
        let plot = crate::study_plot::StackPlot {
            title: format!("isolation over rotor speed, {}", file.display()),
            x_label: "rotor speed / rpm".into(),
            panels,
        };
        crate::plot::write(&plot, path)?;
    }
    if json_out {
        return crate::out::json(&json!({
            "file": file.display().to_string(),
            "kind": "rpm",
            "nominal_rpm": r.nominal_rpm,
            "requirement": r.requirement,
            "rpm": r.rpm,
            "harmonics": r.harmonics.iter().map(|h| json!({
                "multiple": h.multiple,
                "transmissibility": h.transmissibility,
                "isolation_efficiency": h.isolation_efficiency,
                "worst": {"rpm": h.worst.0, "isolation_efficiency": h.worst.1},
                "bandwidth_rpm": h.bandwidth_rpm.map(|(a, b)| json!({"from": a, "to": b, "width": b - a})),
            })).collect::<Vec<_>>(),
        }));
    }
    let mut t = table();
    t.set_header(vec![
        "harmonic".to_string(),
        "worst η".into(),
        "at rpm".into(),
        format!("band with η ≥ {} / rpm", r.requirement),
        "width / rpm".into(),
    ]);
    for h in &r.harmonics {
        let (band, width) = match h.bandwidth_rpm {
            Some((a, b)) => (format!("{a:.3} .. {b:.3}"), format!("{:.3}", b - a)),
            None => (
                format!("none (η < {} at {} rpm)", r.requirement, r.nominal_rpm),
                "0".into(),
            ),
        };
        t.add_row(vec![
            format!("{}P", h.multiple),
            format!("{:.6}", h.worst.1),
            format!("{:.3}", h.worst.0),
            band,
            width,
        ]);
    }
    crate::outln!(
        "rotor speed {} .. {} rpm ({} speeds), nominal {} rpm",
        r.rpm[0],
        r.rpm[r.rpm.len() - 1],
        r.rpm.len(),
        r.nominal_rpm
    );
    crate::outln!("{t}");
    Ok(())
}
