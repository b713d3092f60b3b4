//! `aris params`, `aris sweep`, `aris study`: design studies over a model file's parameters.
//! The library computes ([`aris::study`], [`aris::metrics`], [`aris::params`]); this file reads
//! the files, runs the designs on a thread pool with a progress bar, and presents the result.

use std::path::{Path, PathBuf};

use anyhow::Result;
use aris::error::line_col;
use aris::metrics::{available, Metric, MetricOptions};
use aris::montecarlo::{MonteCarloResult, Requirement};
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
use crate::study_report::Settings;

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
    /// The second parameter's first value.
    #[arg(
        long,
        allow_negative_numbers = true,
        requires = "to2",
        requires = "param2"
    )]
    pub from2: Option<f64>,
    /// Its last value (included).
    #[arg(long, allow_negative_numbers = true, requires = "from2")]
    pub to2: Option<f64>,
    /// Number of its values (with --from2/--to2).
    #[arg(long, default_value_t = 21)]
    pub points2: usize,
    /// Space its values logarithmically.
    #[arg(long)]
    pub log2: bool,
    /// Its values, comma-separated (instead of --from2/--to2).
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        requires = "param2",
        conflicts_with_all = ["from2", "to2"]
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
    /// Write an HTML report (index.html with the plots, tables and settings; CSV and
    /// summary.json beside it) into this directory.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Renders a library error against a file's text (file:line:col and the line).
pub(crate) fn file_error(path: &Path, source: &str, e: &aris::Error) -> FileError {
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
    let s = ParameterSpace::from_toml_with(&src, &crate::load::resolver(file))
        .map_err(|e| file_error(file, &src, &e))?;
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

/// The values of one sweep axis from its flags (`suffix` is "" or "2").
fn spacing(
    range: (Option<f64>, Option<f64>),
    points: usize,
    log: bool,
    values: &[f64],
    suffix: &str,
) -> Result<Spacing> {
    Ok(match range {
        (Some(from), Some(to)) if log => Spacing::Log { from, to, points },
        (Some(from), Some(to)) => Spacing::Linear { from, to, points },
        _ if !values.is_empty() => Spacing::List(values.to_vec()),
        _ => {
            return Err(UsageError(format!(
                "give --param{suffix}'s range: --from{suffix} A --to{suffix} B [--points{suffix} N] [--log{suffix}], or --values{suffix} a,b,c"
            ))
            .into())
        }
    })
}

fn check_report(out: &OutArgs) -> Result<()> {
    if let Some(d) = &out.report {
        crate::write::resolve_report_dir(d)?;
    }
    Ok(())
}

/// `aris sweep FILE --param P ...`.
pub fn sweep(a: &SweepArgs, json_out: bool) -> Result<()> {
    crate::commands::check_plot_path(a.out.plot.as_deref())?;
    crate::commands::check_outputs(a.out.csv.as_deref(), a.out.plot.as_deref())?;
    check_report(&a.out)?;
    let s = space(&a.file, a.rotor_rpm.map(|r| (a.blades, r)))?;
    let first = spacing((a.from, a.to), a.points, a.log, &a.values, "")?;
    let mut axes = vec![Axis {
        parameter: s.index(&a.param)?,
        values: first
            .values()
            .map_err(|e| UsageError(format!("--param {}: {e}", a.param)))?,
    }];
    if let Some(p2) = &a.param2 {
        let second = spacing((a.from2, a.to2), a.points2, a.log2, &a.values2, "2")?;
        axes.push(Axis {
            parameter: s.index(p2)?,
            values: second
                .values()
                .map_err(|e| UsageError(format!("--param2 {p2}: {e}")))?,
        });
    }
    let m = metrics(&a.metrics, &s)?;
    let line: Vec<String> = std::env::args().skip(1).collect();
    let ctx = Ctx {
        file: &a.file,
        out: &a.out,
        json_out,
        settings: Settings {
            model: a.file.display().to_string(),
            what: ("command".into(), format!("aris {}", line.join(" "))),
        },
    };
    run_sweep(&ctx, &s, &axes, &m, &[])
}

/// Where a study's result goes.
struct Ctx<'a> {
    file: &'a Path,
    out: &'a OutArgs,
    json_out: bool,
    settings: Settings,
}

impl Ctx<'_> {
    /// Writes the report if asked (`fill` writes the files and returns the page's sections).
    fn report(
        &self,
        title: &str,
        summary: &serde_json::Value,
        fill: impl FnOnce(&Path) -> Result<String>,
    ) -> Result<()> {
        if let Some(dir) = &self.out.report {
            crate::study_report::write(dir, title, &self.settings, summary, fill)?;
            if !self.json_out {
                crate::outln!("report written to {}", dir.join("index.html").display());
            }
        }
        Ok(())
    }
}

/// A requirement as the study file writes it.
fn requirement_text(r: &Requirement) -> String {
    format!(
        "{} {} {}",
        r.metric.name(),
        if r.at_least { ">=" } else { "<=" },
        r.limit
    )
}

fn run_sweep(
    ctx: &Ctx,
    s: &ParameterSpace,
    axes: &[Axis],
    m: &[Metric],
    requirements: &[Requirement],
) -> Result<()> {
    let n: usize = axes.iter().map(|a| a.values.len()).product();
    let pb = progress_bar(n);
    let r = on_pool(|| {
        aris::study::sweep(s, axes, m, &MetricOptions::default(), &|k| pb.inc(k as u64))
    })?;
    pb.finish_and_clear();
    present_sweep(ctx, &r, requirements)
}

fn num(v: f64) -> String {
    format!("{v:e}")
}

fn write_sweep_csv(path: &Path, r: &SweepResult) -> Result<()> {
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
    })
}

/// Rows shown on a report page at most (the CSV beside it has them all).
const PAGE_ROWS: usize = 400;

fn present_sweep(ctx: &Ctx, r: &SweepResult, requirements: &[Requirement]) -> Result<()> {
    let file = ctx.file;
    if let Some(path) = &ctx.out.csv {
        write_sweep_csv(path, r)?;
    }
    let reqs: Vec<(String, String, f64)> = requirements
        .iter()
        .map(|q| (q.metric.name(), requirement_text(q), q.limit))
        .collect();
    let fig = aris_render::study_plot::SweepFigure::of_sweep(file, r, &reqs);
    if let Some(path) = &ctx.out.plot {
        crate::plot::write(&fig, path)?;
    }
    let failed = r.rows.iter().filter(|r| r.metrics.is_err()).count();
    let summary = json!({
        "file": file.display().to_string(),
        "kind": "sweep",
        "parameters": r.parameters.iter().zip(&r.parameter_units).zip(&r.axis_values)
            .map(|((p, u), v)| json!({"path": p, "unit": u, "values": v})).collect::<Vec<_>>(),
        "metrics": r.metrics.iter().zip(&r.metric_units).map(|(n, u)| json!({"name": n, "unit": u})).collect::<Vec<_>>(),
        "requirements": reqs.iter().map(|q| &q.1).collect::<Vec<_>>(),
        "rows": r.rows.iter().map(|row| match &row.metrics {
            Ok(v) => json!({"parameters": row.parameters, "metrics": v, "error": null}),
            Err(e) => json!({"parameters": row.parameters, "metrics": null, "error": e}),
        }).collect::<Vec<_>>(),
    });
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
    if failed > 0 {
        header.push("not evaluated".into());
    }
    ctx.report(&format!("Sweep of {}", file.display()), &summary, |d| {
        use crate::study_report::{esc_cell, figure, n, table};
        write_sweep_csv(&d.join("designs.csv"), r)?;
        let caption = match &fig {
            aris_render::study_plot::SweepFigure::Heat(_) => {
                "Each metric over the grid of both parameters (colour bar at the right; grey: not evaluated); black line: where a requirement on the metric is met exactly (linear interpolation in the grid cells)."
            }
            aris_render::study_plot::SweepFigure::Stack(_) => {
                "Each metric over the swept parameter (one curve per value of a second parameter)."
            }
        };
        let fig_html = figure(d, "sweep", &fig, caption)?;
        let rows = r.rows.iter().take(PAGE_ROWS).map(|row| {
            let mut rec: Vec<String> = row.parameters.iter().map(|v| n(*v)).collect();
            match &row.metrics {
                Ok(v) => rec.extend(v.iter().map(|v| n(*v))),
                Err(e) => {
                    rec.extend(r.metrics.iter().map(|_| "–".to_string()));
                    rec.push(esc_cell(e));
                }
            }
            if failed > 0 && row.metrics.is_ok() {
                rec.push(String::new());
            }
            rec
        });
        let more = if r.rows.len() > PAGE_ROWS {
            format!(
                "<p>The first {PAGE_ROWS} of {} designs; all are in designs.csv.</p>",
                r.rows.len()
            )
        } else {
            String::new()
        };
        let axes: Vec<String> = r
            .parameters
            .iter()
            .zip(&r.parameter_units)
            .zip(&r.axis_values)
            .map(|((p, u), v)| {
                format!(
                    "<code>{}</code>: {} values from {} to {} {}",
                    esc_cell(p),
                    v.len(),
                    n(v[0]),
                    n(v[v.len() - 1]),
                    esc_cell(u)
                )
            })
            .collect();
        let req = if reqs.is_empty() {
            String::new()
        } else {
            let met = |q: &Requirement| {
                let k = r.metrics.iter().position(|m| *m == q.metric.name());
                r.rows
                    .iter()
                    .filter(|row| match (&row.metrics, k) {
                        (Ok(v), Some(k)) => {
                            if q.at_least {
                                v[k] >= q.limit
                            } else {
                                v[k] <= q.limit
                            }
                        }
                        _ => false,
                    })
                    .count()
            };
            let items: Vec<String> = requirements
                .iter()
                .map(|q| {
                    format!(
                        "<li><code>{}</code>: met by {} of {} designs</li>",
                        esc_cell(&requirement_text(q)),
                        met(q),
                        r.rows.len()
                    )
                })
                .collect();
            format!("<h2>Requirements</h2><ul>{}</ul>", items.join(""))
        };
        Ok(format!(
            "<div class=\"keys\"><div><b>{}</b><span>designs</span></div><div><b>{failed}</b><span>not evaluated</span></div></div>\
             <p>{}</p><h2>Plot</h2>{fig_html}{req}<h2>Designs</h2>{}{more}",
            r.rows.len(),
            axes.join("; "),
            table(&header, rows),
        ))
    })?;
    if ctx.json_out {
        return crate::out::json(&summary);
    }
    let mut t = table();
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
    check_report(out)?;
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
    let ctx = Ctx {
        file,
        out,
        json_out,
        settings: Settings {
            model: file.display().to_string(),
            what: (format!("study file {}", study.display()), src.clone()),
        },
    };
    match plan {
        Plan::Sweep {
            axes,
            metrics,
            requirements,
        } => run_sweep(&ctx, &s, &axes, &metrics, &requirements),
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
            present_mc(&ctx, &r)
        }
        Plan::Sensitivity {
            metrics,
            parameters,
        } => {
            let r = metrics
                .iter()
                .map(|m| aris::sensitivity::sensitivities(&s, m, &parameters))
                .collect::<aris::Result<Vec<_>>>()?;
            present_sensitivity(&ctx, &r)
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
            present_rpm(&ctx, &r)
        }
    }
}

fn write_mc_csv(path: &Path, r: &MonteCarloResult) -> Result<()> {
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
    })
}

fn present_mc(ctx: &Ctx, r: &MonteCarloResult) -> Result<()> {
    let file = ctx.file;
    if let Some(path) = &ctx.out.csv {
        write_mc_csv(path, r)?;
    }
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
    let plot = aris_render::study_plot::StackPlot {
        title: format!("Monte Carlo of {}: histograms", file.display()),
        x_label: "metric value (see legend)".into(),
        panels,
    };
    if let Some(path) = &ctx.out.plot {
        crate::plot::write(&plot, path)?;
    }
    let failures: Vec<_> = r.failures.iter().take(10).collect();
    let why = |f: &(usize, Option<usize>, f64)| match f.1 {
        Some(k) => format!("{} (misses by {:.3e} relative)", r.requirements[k], f.2),
        None => r.samples[f.0].1.as_ref().err().cloned().unwrap_or_default(),
    };
    let summary = json!({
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
    });
    let stats_header: Vec<String> = [
        "metric", "unit", "n", "mean", "std", "p1", "p5", "p50", "p95", "p99",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    ctx.report(
        &format!("Monte Carlo of {}", file.display()),
        &summary,
        |d| {
            use crate::study_report::{esc_cell, figure, n, table};
            write_mc_csv(&d.join("samples.csv"), r)?;
            let fig = figure(
                d,
                "histograms",
                &plot,
                "Histogram of each metric over the samples that could be evaluated.",
            )?;
            let stats = table(
                &stats_header,
                r.metrics
                    .iter()
                    .zip(&r.metric_units)
                    .zip(&r.summaries)
                    .map(|((m, u), s)| {
                        let mut row = vec![
                            esc_cell(m),
                            esc_cell(u),
                            s.count.to_string(),
                            n(s.mean),
                            n(s.std),
                        ];
                        row.extend(s.percentiles.iter().map(|(_, v)| n(*v)));
                        row
                    }),
            );
            let mut keys = format!(
                "<div class=\"keys\"><div><b>{}</b><span>samples</span></div>",
                r.samples.len()
            );
            let mut yield_html = String::new();
            if !r.requirements.is_empty() {
                keys.push_str(&format!(
                    "<div><b>{:.2} %</b><span>yield</span></div><div><b>{}</b><span>failing designs</span></div>",
                    100.0 * r.yield_fraction,
                    r.failures.len()
                ));
                let req: Vec<String> = r
                    .requirements
                    .iter()
                    .map(|q| format!("<code>{}</code>", esc_cell(q)))
                    .collect();
                yield_html = format!(
                    "<h2>Yield</h2><p>{:.2} % of {} samples meet {}.</p>",
                    100.0 * r.yield_fraction,
                    r.samples.len(),
                    req.join(" and ")
                );
                if !r.failures.is_empty() {
                    let mut h = vec!["sample".to_string()];
                    h.extend(r.parameters.iter().cloned());
                    h.push("worst requirement or reason".into());
                    yield_html.push_str(&format!(
                        "<p>Failing designs, worst first ({} in all{}; all samples are in samples.csv):</p>{}",
                        r.failures.len(),
                        if r.failures.len() > 50 { ", the first 50 shown" } else { "" },
                        table(
                            &h,
                            r.failures.iter().take(50).map(|f| {
                                let mut row = vec![f.0.to_string()];
                                row.extend(r.samples[f.0].0.iter().map(|v| n(*v)));
                                row.push(esc_cell(&why(f)));
                                row
                            })
                        )
                    ));
                }
            }
            keys.push_str("</div>");
            Ok(format!(
                "{keys}<p>Parameters varied: {}.</p><h2>Statistics</h2>{stats}<h2>Histograms</h2>{fig}{yield_html}",
                r.parameters
                    .iter()
                    .map(|p| format!("<code>{}</code>", esc_cell(p)))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        },
    )?;
    if ctx.json_out {
        return crate::out::json(&summary);
    }
    let mut t = table();
    t.set_header(stats_header);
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

fn write_sensitivity_csv(path: &Path, r: &[Sensitivities]) -> Result<()> {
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
    })
}

fn present_sensitivity(ctx: &Ctx, r: &[Sensitivities]) -> Result<()> {
    let file = ctx.file;
    if let Some(path) = &ctx.out.csv {
        write_sensitivity_csv(path, r)?;
    }
    let plot = aris_render::study_plot::TornadoPlot {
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
    if let Some(path) = &ctx.out.plot {
        crate::plot::write(&plot, path)?;
    }
    let summary = json!({
        "file": file.display().to_string(),
        "kind": "sensitivity",
        "metrics": r.iter().map(|s| json!({
            "name": s.metric,
            "value": s.value,
            "sensitivities": s.ranked.iter().map(|(p, v)| json!({"parameter": p, "sensitivity": v})).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    });
    ctx.report(
        &format!("Sensitivities of {}", file.display()),
        &summary,
        |d| {
            use crate::study_report::{esc_cell, figure, n, table};
            write_sensitivity_csv(&d.join("sensitivities.csv"), r)?;
            let fig = figure(
                d,
                "tornado",
                &plot,
                "Normalised sensitivities S = ∂ln(metric)/∂ln(p), % per %, the 15 largest per metric (blue: the metric grows with the parameter).",
            )?;
            let mut h = String::new();
            for s in r {
                h.push_str(&format!(
                    "<h3><code>{}</code> = {} at the file's design</h3>{}",
                    esc_cell(&s.metric),
                    n(s.value),
                    table(
                        &["rank".to_string(), "parameter".into(), "S".into()],
                        s.ranked.iter().enumerate().map(|(k, (p, v))| {
                            vec![
                                (k + 1).to_string(),
                                format!("<code>{}</code>", esc_cell(p)),
                                format!("{v:+.6}"),
                            ]
                        })
                    )
                ));
            }
            Ok(format!(
                "<p>Exact derivatives (the dual-number tangent of the model and the implicit-function and envelope theorems; Eq. 2 / 5 with dual numbers for the undamped antiresonance), not finite differences.</p><h2>Tornado plot</h2>{fig}<h2>Ranked sensitivities</h2>{h}"
            ))
        },
    )?;
    if ctx.json_out {
        return crate::out::json(&summary);
    }
    for s in r {
        crate::outln!(
            "{} = {:.6} at the file's design; S = ∂ln(metric)/∂ln(p), % per %, exact (dual-number tangent, no finite differences)",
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

fn write_rpm_csv(path: &Path, r: &RpmRobustness) -> Result<()> {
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
    })
}

fn present_rpm(ctx: &Ctx, r: &RpmRobustness) -> Result<()> {
    let file = ctx.file;
    if let Some(path) = &ctx.out.csv {
        write_rpm_csv(path, r)?;
    }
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
    let plot = aris_render::study_plot::StackPlot {
        title: format!("isolation over rotor speed, {}", file.display()),
        x_label: "rotor speed / rpm".into(),
        panels,
    };
    if let Some(path) = &ctx.out.plot {
        crate::plot::write(&plot, path)?;
    }
    let summary = json!({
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
    });
    let header = vec![
        "harmonic".to_string(),
        "worst η".into(),
        "at rpm".into(),
        format!("band with η ≥ {} / rpm", r.requirement),
        "width / rpm".into(),
    ];
    let band = |h: &aris::robustness::HarmonicCurve| match h.bandwidth_rpm {
        Some((a, b)) => (format!("{a:.3} .. {b:.3}"), format!("{:.3}", b - a)),
        None => (
            format!("none (η < {} at {} rpm)", r.requirement, r.nominal_rpm),
            "0".into(),
        ),
    };
    let band_line = format!(
        "rotor speed {} .. {} rpm ({} speeds), nominal {} rpm",
        r.rpm[0],
        r.rpm[r.rpm.len() - 1],
        r.rpm.len(),
        r.nominal_rpm
    );
    ctx.report(
        &format!("Rotor-speed robustness of {}", file.display()),
        &summary,
        |d| {
            use crate::study_report::{esc_cell, figure, n, table};
            write_rpm_csv(&d.join("rpm.csv"), r)?;
            let fig = figure(
                d,
                "isolation_over_rpm",
                &plot,
                "Isolation efficiency η = 1 − T at each rotor harmonic over the rotor-speed band.",
            )?;
            let summary_table = table(
                &header,
                r.harmonics.iter().map(|h| {
                    let (b, w) = band(h);
                    vec![
                        format!("{}P", h.multiple),
                        n(h.worst.1),
                        format!("{:.3}", h.worst.0),
                        esc_cell(&b),
                        w,
                    ]
                }),
            );
            let keys: String = r
                .harmonics
                .iter()
                .map(|h| {
                    // An end at the band's edge means "at least" this width.
                    let (first, last) = (r.rpm[0], r.rpm[r.rpm.len() - 1]);
                    let edge = matches!(h.bandwidth_rpm, Some((a, b)) if a <= first || b >= last);
                    format!(
                        "<div><b>{}{} rpm</b><span>isolation bandwidth at {}P (η ≥ {})</span></div>",
                        if edge { "≥ " } else { "" },
                        band(h).1,
                        h.multiple,
                        r.requirement
                    )
                })
                .collect();
            let mut ch = vec!["rpm".to_string()];
            for h in &r.harmonics {
                ch.push(format!("T at {}P", h.multiple));
                ch.push(format!("η at {}P", h.multiple));
            }
            let curve = table(
                &ch,
                r.rpm.iter().enumerate().take(PAGE_ROWS).map(|(i, rpm)| {
                    let mut row = vec![n(*rpm)];
                    for h in &r.harmonics {
                        row.push(n(h.transmissibility[i]));
                        row.push(n(h.isolation_efficiency[i]));
                    }
                    row
                }),
            );
            Ok(format!(
                "<div class=\"keys\">{keys}</div><p>{}.</p><h2>Worst case and bandwidth</h2>{summary_table}<h2>Isolation over rotor speed</h2>{fig}<h2>Curve</h2>{curve}",
                esc_cell(&band_line)
            ))
        },
    )?;
    if ctx.json_out {
        return crate::out::json(&summary);
    }
    let mut t = table();
    t.set_header(header);
    for h in &r.harmonics {
        let (b, w) = band(h);
        t.add_row(vec![
            format!("{}P", h.multiple),
            format!("{:.6}", h.worst.1),
            format!("{:.3}", h.worst.0),
            b,
            w,
        ]);
    }
    crate::outln!("{band_line}");
    crate::outln!("{t}");
    Ok(())
}
