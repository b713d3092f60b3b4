//! The subcommands: call the library, then present (table, JSON, CSV, plot).

use std::io::Write as _;
use std::path::Path;

use anyhow::{bail, Result};
use aris::config::{Kind, Model, TimeChannel};
use aris::frf::C64;
use aris::frf::{frequency_response_with, sweep, FrfOptions};
use aris::isolator::Isolator;
use aris::time::{Excitation, Start, TimeHistory, TimeOptions};
use aris::tuning::tune;
use aris::zeros::path_zeros;
use comfy_table::{presets, CellAlignment, Table};
use serde_json::{json, Value};

use crate::{Cli, Command};

/// A command-line argument that cannot be used (exit code 2).
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

pub(crate) fn check_plot_path(path: Option<&Path>) -> Result<()> {
    if let Some(p) = path {
        let ext = p
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        if !matches!(ext.as_deref(), Some("svg" | "png")) {
            return Err(UsageError(format!(
                "cannot plot to {}: the file name must end in .svg or .png",
                p.display()
            ))
            .into());
        }
    }
    Ok(())
}

/// `--from`/`--to` (and `--log`) as a frequency range, with the flags named.
fn check_range(from: f64, to: f64, log: bool) -> Result<()> {
    let bad = |m: String| -> Result<()> { Err(UsageError(m).into()) };
    if !(from.is_finite() && from >= 0.0) {
        return bad(format!(
            "--from {from}: the first frequency must be a finite number of at least 0 Hz"
        ));
    }
    if !to.is_finite() {
        return bad(format!(
            "--to {to}: the last frequency must be a finite number"
        ));
    }
    if to <= from {
        return bad(format!(
            "--to {to} with --from {from}: the last frequency (--to) must be above the start frequency (--from)"
        ));
    }
    if log && from <= 0.0 {
        return bad(format!(
            "--log with --from {from}: a logarithmic sweep must start above 0 Hz"
        ));
    }
    Ok(())
}

/// The output paths of a run, checked before any work: each may be written (see
/// `write::resolve`) and they are not the same file.
pub(crate) fn check_outputs(csv: Option<&Path>, plot: Option<&Path>) -> Result<()> {
    for p in [csv, plot].into_iter().flatten() {
        crate::write::resolve(p)?;
    }
    if let (Some(c), Some(p)) = (csv, plot) {
        crate::write::distinct(c, p)?;
    }
    Ok(())
}

/// An output failed after others were written: the error, and which outputs exist (whole).
#[derive(Debug)]
pub struct PartialOutput {
    pub written: Vec<String>,
    pub error: anyhow::Error,
}

impl std::fmt::Display for PartialOutput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:#}; already written (complete): {}",
            self.error,
            self.written.join(", ")
        )
    }
}

impl std::error::Error for PartialOutput {}

/// Adds the outputs already written to an error, if there are any.
fn after(written: &[String]) -> impl FnOnce(anyhow::Error) -> anyhow::Error + '_ {
    move |error| {
        if written.is_empty() {
            error
        } else {
            PartialOutput {
                written: written.to_vec(),
                error,
            }
            .into()
        }
    }
}

/// A CSV writer's failure as the I/O error it is (so it reads "cannot write FILE: …").
pub fn csv_io(e: csv::Error) -> anyhow::Error {
    std::io::Error::from(e).into()
}

/// Runs one command.
pub fn run(cli: &Cli) -> Result<()> {
    match &cli.command {
        Command::Tune {
            file,
            target_hz,
            targets,
            stage_mass_ratio,
            stage_branch,
        } => match targets {
            Some(t) => cmd_tune_two(file, t, *stage_mass_ratio, *stage_branch, cli.json),
            None => cmd_tune(file, *target_hz, cli.json),
        },
        Command::Modes { file, uff } => {
            if let Some(u) = uff {
                crate::uff_out::modes(file, u, cli.json)?;
            }
            cmd_modes(file, cli.json)
        }
        Command::Frf {
            file,
            from,
            to,
            points,
            log,
            channels,
            input,
            csv,
            plot,
            uff,
            method,
        } => {
            check_plot_path(plot.as_deref())?;
            let model = crate::load::load(file)?;
            check_range(*from, *to, *log)?;
            let (input, outs) = resolve(&model, channels, input.as_deref())?;
            crate::limits::check_sweep(*points, outs.len(), plot.is_some())?;
            check_outputs(csv.as_deref(), plot.as_deref())?;
            let freqs = sweep(*from, *to, *points, *log)?;
            if let Some(u) = uff {
                crate::uff_out::check_path(u, &[csv.as_deref(), plot.as_deref()])?;
            }
            cmd_frf(
                file,
                &model,
                &freqs,
                input,
                &outs,
                *log,
                csv.as_deref(),
                plot.as_deref(),
                cli.json,
                (*method).into(),
                uff.as_deref(),
            )
        }
        Command::Fit {
            file,
            measured,
            params,
            channel,
            input,
            band,
            dataset,
            response,
            reference,
            max_evaluations,
            plot,
            write,
        } => crate::fit_cmd::run(&crate::fit_cmd::FitArgs {
            file,
            measured,
            params,
            channel: channel.as_deref(),
            input: input.as_deref(),
            band: crate::fit_cmd::band(band)?,
            dataset: *dataset,
            response: response.as_deref(),
            reference: reference.as_deref(),
            max_evaluations: *max_evaluations,
            plot: plot.as_deref(),
            write: write.as_deref(),
            json: cli.json,
        }),
        Command::Design {
            file,
            design,
            out,
            seed,
            starts,
        } => crate::design_cmd::run(&crate::design_cmd::DesignArgs {
            file,
            design,
            out: out.as_deref(),
            json: cli.json,
            seed: *seed,
            starts: *starts,
        }),
        Command::Time {
            file,
            freq,
            rotor,
            rotor_rpm,
            blades,
            harmonics,
            amplitude,
            duration,
            dt,
            from_rest,
            channels,
            csv,
            plot,
        } => {
            check_plot_path(plot.as_deref())?;
            let model = crate::load::load(file)?;
            check_outputs(csv.as_deref(), plot.as_deref())?;
            let exc = excitation(
                &model, *freq, *rotor, *rotor_rpm, *blades, harmonics, *amplitude,
            )?;
            let opts = TimeArgs {
                duration: *duration,
                dt: *dt,
                from_rest: *from_rest,
                channels,
                csv: csv.as_deref(),
                plot: plot.as_deref(),
            };
            cmd_time(file, &model, &exc, &opts, cli.json)
        }
        Command::Params { file } => crate::study_cmd::params(file, cli.json),
        Command::Sweep(a) => crate::study_cmd::sweep(a, cli.json),
        Command::Study { file, study, out } => crate::study_cmd::study(file, study, out, cli.json),
        Command::Report { file, output } => crate::report::run(file, output.as_deref(), cli.json),
        Command::Zeros {
            file,
            channels,
            input,
        } => {
            let model = crate::load::load(file)?;
            let (input, outs) = resolve(&model, channels, input.as_deref())?;
            cmd_zeros(file, &model, input, &outs, cli.json)
        }
        Command::Export {
            file,
            matrices,
            state_space,
            inputs,
            outputs,
        } => {
            let args = crate::export::ExportArgs {
                matrices: matrices.as_deref(),
                state_space: state_space.as_deref(),
                inputs,
                outputs,
            };
            crate::export::run(file, &args, cli.json)
        }
    }
}

fn resolve(model: &Model, channels: &[String], input: Option<&str>) -> Result<(usize, Vec<usize>)> {
    let lm = &model.linear;
    let input = match input {
        Some(name) => lm.input_index(name)?,
        None => 0,
    };
    let names = if channels.is_empty() {
        model.default_channels()
    } else {
        channels.to_vec()
    };
    if names.is_empty() {
        bail!("the model has no outputs: add an `[[output]]` to the file");
    }
    let outs = names
        .iter()
        .map(|n| lm.output_index(n))
        .collect::<aris::Result<Vec<_>>>()?;
    Ok((input, outs))
}

fn table() -> Table {
    let mut t = Table::new();
    t.load_preset(presets::UTF8_HORIZONTAL_ONLY);
    t
}

fn right(t: &mut Table, from: usize) {
    for i in from..t.column_count() {
        if let Some(c) = t.column_mut(i) {
            c.set_cell_alignment(CellAlignment::Right);
        }
    }
}

/// A library document (an object) with the CLI's `"file"` key added.
fn with_file(mut doc: Value, file: &Path) -> Value {
    if let Value::Object(o) = &mut doc {
        o.insert("file".into(), Value::String(file.display().to_string()));
    }
    doc
}

fn print_json(v: &Value) -> Result<()> {
    crate::out::json(v)
}

fn describe(iso: &Isolator) -> String {
    match iso {
        Isolator::Mechanical(m) => format!(
            "mechanical pendulum: M_D = {} kg, I_D = {} kg m², Q_R = R_D/e = {:.4}, k_tot = {:.4e} N/m",
            m.m_d,
            m.i_d,
            m.lever_ratio(),
            m.k_tot()
        ),
        Isolator::Hydraulic(h) => format!(
            "hydraulic bellows: M_D = {} kg, Q_A = A_p/A_s = {:.4}, k_tot = {:.4e} N/m, k_v = {}",
            h.m_d,
            h.area_ratio(),
            h.k_tot(),
            if h.k_v.is_infinite() { "inf (incompressible)".to_string() } else { format!("{:.4e} N/m", h.k_v) }
        ),
    }
}

fn cmd_tune(file: &Path, target_hz: Option<f64>, json_out: bool) -> Result<()> {
    let model = crate::load::load(file)?;
    if matches!(model.kind, Kind::Generic) {
        bail!(
            "a generic model has no isolator to tune; `aris zeros {}` lists the antiresonances of its paths",
            file.display()
        );
    }
    let tunings = tune(&model, target_hz)?;
    if json_out {
        return print_json(&with_file(aris::json::tunings(&tunings, target_hz), file));
    }
    for (k, t) in tunings.iter().enumerate() {
        let label = if t.name == "isolator" {
            format!("isolator {}", k + 1)
        } else {
            format!("isolator `{}`", t.name)
        };
        crate::outln!("{label} — {}", describe(&t.isolator));
        let mut tab = table();
        tab.set_header(vec!["antiresonance", "by", "f_a / Hz"]);
        let fmt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.4}"));
        let path = if matches!(model.kind, Kind::System(_)) {
            "lowest transmission zero of the isolator between the gearbox and fuselage masses, |s|/2π"
        } else {
            "lowest transmission zero F_R → M_F z̈_F, |s|/2π"
        };
        tab.add_row(vec!["full model".into(), path.into(), fmt(t.model_hz())]);
        tab.add_row(vec![
            "full model, undamped".into(),
            "the same with all damping removed".into(),
            fmt(t.model_undamped_hz()),
        ]);
        let bare = if aris::stage::stages_of(&t.isolator).is_empty() {
            ""
        } else {
            ", the isolator without its stages"
        };
        tab.add_row(vec![
            "exact".into(),
            format!("{}{bare}", t.closed_form.exact_equation),
            fmt(t.closed_form.exact_hz.first().copied()),
        ]);
        tab.add_row(vec![
            "simplified".into(),
            format!("{}{bare}", t.closed_form.simplified_equation),
            fmt(Some(t.closed_form.simplified_hz)),
        ]);
        if let Some((label, hz)) = t.closed_form.variant {
            tab.add_row(vec![
                "variant".into(),
                format!("{label} (not the paper's)"),
                fmt(Some(hz)),
            ]);
        }
        let staged = !aris::stage::stages_of(&t.isolator).is_empty();
        if t.model.antiresonances.len() > 1 {
            let list = |v: &[f64]| {
                v.iter()
                    .map(|f| format!("{f:.4}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            if staged {
                tab.add_row(vec![
                    "all, full model".into(),
                    "every transmission zero of the path, ascending".into(),
                    list(&t.model_all_hz()),
                ]);
                tab.add_row(vec![
                    "all, undamped".into(),
                    "the same with all damping removed".into(),
                    list(&t.model_undamped_all_hz()),
                ]);
            } else {
                tab.add_row(vec![
                    "higher".into(),
                    "further zeros of the model".into(),
                    list(&t.model_all_hz()[1..]),
                ]);
            }
        }
        if let Some(hz) = &t.stage_closed_form_hz {
            tab.add_row(vec![
                "one-stage closed form".into(),
                "roots of the stage's tuning polynomial in ω² (aris::stage)".into(),
                hz.iter()
                    .map(|f| format!("{f:.4}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            ]);
        }
        right(&mut tab, 2);
        crate::outln!("{tab}");
        if let (Some(p), Some(target)) = (t.pendulum_mass, target_hz) {
            let mut tab = table();
            tab.set_header(vec![
                format!("pendulum mass for {target} Hz"),
                "by".into(),
                "M_D / kg".into(),
            ]);
            tab.add_row(vec![
                "exact".into(),
                t.closed_form.exact_equation.to_string(),
                format!("{:.5}", p.exact_kg),
            ]);
            tab.add_row(vec![
                "simplified".into(),
                t.closed_form.simplified_equation.to_string(),
                format!("{:.5}", p.simplified_kg),
            ]);
            if let Some((label, kg)) = p.variant {
                tab.add_row(vec![
                    "variant".into(),
                    format!("{label} (not the paper's)"),
                    format!("{kg:.5}"),
                ]);
            }
            right(&mut tab, 2);
            crate::outln!("{tab}");
        }
    }
    if let (Some(target), Kind::System(_)) = (target_hz, &model.kind) {
        crate::outln!("suggested pendulum masses for a common tuning at {target} Hz (exact equations), to write into the file:");
        for t in &tunings {
            if let Some(p) = t.pendulum_mass {
                crate::outln!(
                    "  [[isolator]] name = \"{}\"  →  m_d = {}   # {}",
                    t.name,
                    p.exact_kg,
                    t.closed_form.exact_equation
                );
            }
        }
    }
    Ok(())
}

/// `aris tune FILE --targets F1 F2`: the pendulum mass and one stage per isolator putting the
/// two undamped antiresonances at F1 and F2 ([`aris::stage::two_frequency_tuning`]), checked
/// through the model's zeros of the designed isolator.
fn cmd_tune_two(
    file: &Path,
    targets: &[f64],
    stage_mass_ratio: Option<f64>,
    branch: crate::StageBranchArg,
    json_out: bool,
) -> Result<()> {
    use aris::stage::{StageBranch, TwoFrequencyOptions};
    let model = crate::load::load(file)?;
    if matches!(model.kind, Kind::Generic) {
        bail!("a generic model has no isolator to tune");
    }
    let opts = TwoFrequencyOptions {
        stage_mass_ratio,
        branch: match branch {
            crate::StageBranchArg::Upper => StageBranch::Upper,
            crate::StageBranchArg::Lower => StageBranch::Lower,
        },
    };
    let (f1, f2) = (targets[0], targets[1]);
    let designs = aris::tuning::tune_two_frequency(&model, f1, f2, &opts)?;
    // The designed isolator's zeros by the full model (the isolator between the free masses
    // of the rig or system), the check beside the closed form.
    let (m_r, m_f) = match &model.kind {
        Kind::Rig(r) => (r.rig.m_r, r.rig.m_f),
        Kind::System(s) => (s.gearbox.body.mass, s.fuselage.body.mass),
        Kind::Generic => unreachable!(),
    };
    let free = aris::rig::Rig::free_free(m_r, m_f);
    let mut rows = Vec::new();
    for (name, d) in &designs {
        let lm = free.model(&d.isolator)?.without_damping();
        let z = aris::zeros::path_zeros(
            &lm,
            lm.output_index(aris::rig::TRANSMISSIBILITY)?,
            lm.input_index(aris::rig::INPUT)?,
        )?;
        let mut zs: Vec<f64> = z.antiresonances.iter().map(|z| z.frequency_hz).collect();
        zs.sort_by(f64::total_cmp);
        rows.push((name, d, zs));
    }
    let branch_name = |b: StageBranch| match b {
        StageBranch::Upper => "upper",
        StageBranch::Lower => "lower",
    };
    if json_out {
        let isolators: Vec<Value> = rows
            .iter()
            .map(|(name, d, zs)| {
                json!({
                    "name": name,
                    "type": d.isolator.type_name(),
                    "targets_hz": d.targets_hz,
                    "m_d_kg": d.m_d,
                    "stage": { "m_kg": d.stage.m, "k_n_per_m": d.stage.k, "c_n_s_per_m": d.stage.c,
                               "frequency_hz": d.stage.frequency_hz() },
                    "stage_mass_ratio": d.stage_mass_ratio,
                    "max_stage_mass_ratio": d.max_stage_mass_ratio,
                    "branch": branch_name(d.branch),
                    "antiresonances_hz": { "closed_form": d.antiresonances_hz, "model_undamped": zs },
                })
            })
            .collect();
        return print_json(&json!({ "file": file.display().to_string(), "isolators": isolators }));
    }
    for (name, d, zs) in &rows {
        let label = if name.as_str() == "isolator" {
            "isolator".to_string()
        } else {
            format!("isolator `{name}`")
        };
        crate::outln!(
            "{label} — two-frequency tuning to {f1} Hz and {f2} Hz ({} branch, μ = m/M_D = {:.6}{})",
            branch_name(d.branch),
            d.stage_mass_ratio,
            d.max_stage_mass_ratio
                .map_or(String::new(), |m| format!(", at most {m:.6} for these targets"))
        );
        let mut tab = table();
        tab.set_header(vec!["value", "key", "designed"]);
        tab.add_row(vec![
            "pendulum mass M_D / kg".to_string(),
            "m_d".into(),
            format!("{:.6}", d.m_d),
        ]);
        tab.add_row(vec![
            "stage mass m / kg".to_string(),
            "stage.m".into(),
            format!("{:.6}", d.stage.m),
        ]);
        tab.add_row(vec![
            "stage stiffness k / (N/m)".to_string(),
            "stage.k".into(),
            format!("{:.6e}", d.stage.k),
        ]);
        tab.add_row(vec![
            "stage frequency √(k/m)/2π / Hz".to_string(),
            "".into(),
            format!("{:.4}", d.stage.frequency_hz()),
        ]);
        let list = |v: &[f64]| {
            v.iter()
                .map(|f| format!("{f:.6}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        tab.add_row(vec![
            "antiresonances, closed form / Hz".to_string(),
            "".into(),
            list(&d.antiresonances_hz),
        ]);
        tab.add_row(vec![
            "antiresonances, full model undamped / Hz".to_string(),
            "".into(),
            list(zs),
        ]);
        right(&mut tab, 2);
        crate::outln!("{tab}");
        let table_name = if name.as_str() == "isolator" {
            "[[isolator.stage]]".to_string()
        } else {
            format!("[[isolator.stage]] (under [[isolator]] name = \"{name}\")")
        };
        crate::outln!(
            "to write into the file: m_d = {}, and {table_name} m = {}, k = {}",
            d.m_d,
            d.stage.m,
            d.stage.k
        );
    }
    Ok(())
}

fn cmd_modes(file: &Path, json_out: bool) -> Result<()> {
    let model = crate::load::load(file)?;
    let m = aris::modes::modes(&model.linear)?;
    if json_out {
        return print_json(&with_file(aris::json::modes(&m), file));
    }
    let mut tab = table();
    let wide = m.coordinates.len() > 6;
    let mut header = vec![
        "mode".to_string(),
        "f_n / Hz".into(),
        "f_d / Hz".into(),
        "ζ".into(),
    ];
    if wide {
        header.push("largest shape entries (|value|, largest = 1)".into());
    } else {
        header.extend(m.coordinates.iter().map(|c| format!("|{c}|")));
    }
    tab.set_header(header);
    for (k, md) in m.modes.iter().enumerate() {
        let mut row = vec![
            format!("{}", k + 1),
            format!("{:.4}", md.frequency_hz),
            format!("{:.4}", md.damped_frequency_hz),
            format!("{:.5}", md.damping_ratio),
        ];
        if wide {
            row.push(dominant(&m.coordinates, &md.shape, 3));
        } else {
            row.extend(md.shape.iter().map(|v| format!("{:.3}", v.norm())));
        }
        tab.add_row(row);
    }
    right(&mut tab, 0);
    crate::outln!("{tab}");
    if m.rigid_body.is_empty() {
        crate::outln!("no rigid-body modes");
    } else {
        crate::outln!("{} rigid-body mode(s) at 0 Hz:", m.rigid_body.len());
        for s in &m.rigid_body {
            let parts: Vec<String> = m
                .coordinates
                .iter()
                .zip(s)
                .filter(|(_, v)| v.abs() >= 0.05)
                .map(|(c, v)| format!("{c} = {v:.3}"))
                .collect();
            crate::outln!("  {}", parts.join(", "));
        }
    }
    crate::outln!("shape columns: magnitude of each coordinate, largest = 1 (phases in --json)");
    Ok(())
}

/// The `n` largest entries of a mode shape, as "name 1.000, name 0.420".
pub fn dominant(coords: &[String], shape: &[C64], n: usize) -> String {
    let mut idx: Vec<usize> = (0..shape.len()).collect();
    idx.sort_by(|&a, &b| shape[b].norm().total_cmp(&shape[a].norm()));
    idx.iter()
        .take(n)
        .map(|&i| format!("{} {:.3}", coords[i], shape[i].norm()))
        .collect::<Vec<_>>()
        .join(", ")
}

fn antiresonance_markers(model: &Model, lo: f64, hi: f64) -> Vec<crate::plot::Marker> {
    match tune(model, None) {
        Ok(ts) => ts
            .iter()
            .flat_map(|t| t.model_all_hz())
            .filter(|f| (lo..=hi).contains(f))
            .map(|f| crate::plot::Marker {
                label: format!("antiresonance {f:.2} Hz"),
                frequency_hz: f,
                kind: crate::plot::MarkerKind::Antiresonance,
            })
            .collect(),
        Err(_) => vec![],
    }
}

#[allow(clippy::too_many_arguments)]
fn cmd_frf(
    file: &Path,
    model: &Model,
    freqs: &[f64],
    input: usize,
    outs: &[usize],
    log: bool,
    csv_path: Option<&Path>,
    plot_path: Option<&Path>,
    json_out: bool,
    method: aris::frf::Method,
    uff_path: Option<&Path>,
) -> Result<()> {
    let lm = &model.linear;
    let pairs: Vec<(usize, usize)> = outs.iter().map(|&o| (o, input)).collect();
    let opts = FrfOptions {
        method,
        ..FrfOptions::default()
    };
    let frf = frequency_response_with(lm, &pairs, freqs, &opts)?;
    // The UFF file holds the same response the other outputs are written from (computed once,
    // by the method asked for).
    if let Some(u) = uff_path {
        crate::uff_out::frf(file, model, &frf, input, outs, log, u, json_out)?;
    }
    let mags: Vec<Vec<f64>> = frf.channels.iter().map(|c| c.magnitude()).collect();
    let phases: Vec<Vec<f64>> = frf.channels.iter().map(|c| c.phase_deg()).collect();
    let mut written = Vec::new();
    if let Some(path) = csv_path {
        let names: Vec<&str> = frf.channels.iter().map(|c| c.output.as_str()).collect();
        crate::write::stream(path, |out| {
            Ok(crate::emit::frf_csv(out, freqs, &names, &mags, &phases)?)
        })?;
        written.push(path.display().to_string());
    }
    if let Some(path) = plot_path {
        let series = frf
            .channels
            .iter()
            .zip(mags.iter().zip(&phases))
            .map(|(c, (m, p))| crate::plot::Series {
                color_slot: None,
                label: format!("{} [{}]", c.output, c.unit),
                magnitude: m,
                phase_deg: p,
            })
            .collect();
        let title = match (&model.kind, &model.title) {
            (_, Some(t)) => t.clone(),
            (Kind::Rig(_), None) => "fuselage-c.g. transmissibility".into(),
            (Kind::Generic | Kind::System(_), None) => "frequency response".into(),
        };
        let magnitude_label = if outs.len() == 1 {
            let c = &frf.channels[0];
            if c.unit == "1" {
                format!("|{}|", c.output)
            } else {
                format!("|{}| / ({})", c.output, c.unit)
            }
        } else {
            "amplitude".into()
        };
        let plot = crate::plot::FrfPlot {
            title,
            magnitude_label,
            frequencies_hz: freqs,
            series,
            log_x: log,
            markers: antiresonance_markers(model, freqs[0], freqs[freqs.len() - 1]),
        };
        crate::plot::write(&plot, path).map_err(after(&written))?;
        written.push(path.display().to_string());
    }
    if json_out {
        // Streamed: written straight to standard output in serde_json's pretty layout, never
        // built as one text (see emit.rs). Fields in alphabetical order, as `json!` prints.
        let channels: Vec<crate::emit::FrfJsonChannel> = frf
            .channels
            .iter()
            .zip(mags.iter().zip(&phases))
            .map(|(c, (m, p))| crate::emit::FrfJsonChannel {
                name: &c.output,
                unit: &c.unit,
                values: &c.values,
                magnitude: m,
                phase_deg: p,
            })
            .collect();
        let file = file.display().to_string();
        let doc = crate::emit::FrfJson {
            channels: &channels,
            file: &file,
            frequencies_hz: freqs,
            input: &lm.inputs()[input].name,
            method: Some(&frf.method),
            written: &written,
        };
        return crate::out::stream(|w| crate::emit::frf_json(w, &doc));
    }
    let mut tab = table();
    tab.set_header(vec![
        "channel", "unit", "max |H|", "at / Hz", "min |H|", "at / Hz",
    ]);
    for (c, m) in frf.channels.iter().zip(&mags) {
        let (imax, imin) = argmax_min(m);
        tab.add_row(vec![
            c.output.clone(),
            c.unit.clone(),
            format!("{:.4e}", m[imax]),
            format!("{:.4}", freqs[imax]),
            format!("{:.4e}", m[imin]),
            format!("{:.4}", freqs[imin]),
        ]);
    }
    right(&mut tab, 2);
    crate::outln!(
        "frequency response from `{}`, {} points, {} to {} Hz{}",
        lm.inputs()[input].name,
        freqs.len(),
        freqs[0],
        freqs[freqs.len() - 1],
        if log { " (log)" } else { "" }
    );
    crate::outln!("{tab}");
    crate::outln!(
        "evaluated by the {} path ({})",
        frf.method.path.as_str(),
        frf.method.reason
    );
    if freqs.len() <= 40 {
        let mut t = table();
        let mut header = vec!["f / Hz".to_string()];
        for c in &frf.channels {
            header.push(format!("|{}|", c.output));
            header.push(format!("∠{} / deg", c.output));
        }
        t.set_header(header);
        for (n, f) in freqs.iter().enumerate() {
            let mut row = vec![format!("{f:.4}")];
            for (m, p) in mags.iter().zip(&phases) {
                row.push(format!("{:.4e}", m[n]));
                row.push(format!("{:.2}", p[n]));
            }
            t.add_row(row);
        }
        right(&mut t, 0);
        crate::outln!("{t}");
    }
    for w in written {
        crate::outln!("wrote {w}");
    }
    Ok(())
}

fn argmax_min(v: &[f64]) -> (usize, usize) {
    let mut imax = 0;
    let mut imin = 0;
    for (i, x) in v.iter().enumerate() {
        if *x > v[imax] {
            imax = i;
        }
        if *x < v[imin] {
            imin = i;
        }
    }
    (imax, imin)
}

fn cmd_zeros(
    file: &Path,
    model: &Model,
    input: usize,
    outs: &[usize],
    json_out: bool,
) -> Result<()> {
    let lm = &model.linear;
    let paths = outs
        .iter()
        .map(|&o| path_zeros(lm, o, input))
        .collect::<aris::Result<Vec<_>>>()?;
    if json_out {
        let v: Vec<Value> = paths
            .iter()
            .map(|p| {
                json!({
                    "channel": p.output,
                    "antiresonances": p.antiresonances.iter().map(|z| json!({
                        "frequency_hz": z.frequency_hz,
                        "damping_ratio": z.damping_ratio,
                        "re": z.s.re,
                        "im": z.s.im,
                    })).collect::<Vec<_>>(),
                    "real_zeros_rad_s": p.real,
                    "zeros_at_origin": p.at_origin,
                })
            })
            .collect();
        return print_json(&json!({
            "file": file.display().to_string(),
            "input": lm.inputs()[input].name,
            "paths": v,
        }));
    }
    let mut tab = table();
    tab.set_header(vec!["path", "antiresonance / Hz", "ζ of zero"]);
    for p in &paths {
        let name = format!("{} → {}", p.input, p.output);
        if p.antiresonances.is_empty() {
            tab.add_row(vec![name.clone(), "none".into(), String::new()]);
        }
        for (k, z) in p.antiresonances.iter().enumerate() {
            let label = if k == 0 { name.clone() } else { String::new() };
            let zeta = if z.damping_ratio.abs() < 1e-12 {
                0.0
            } else {
                z.damping_ratio
            };
            tab.add_row(vec![
                label,
                format!("{:.4}", z.frequency_hz),
                format!("{zeta:.3e}"),
            ]);
        }
    }
    right(&mut tab, 1);
    crate::outln!("{tab}");
    Ok(())
}

/// The isolation case's frequency (`aris::time_run::isolation_case_hz`); a usage error that
/// says to give `--freq` when there is none.
pub fn isolation_case_hz(model: &Model) -> Result<f64> {
    aris::time_run::isolation_case_hz(model)
        .map_err(|e| UsageError(format!("{e}; give --freq")).into())
}

fn excitation(
    model: &Model,
    freq: Option<f64>,
    rotor: bool,
    rotor_rpm: Option<f64>,
    blades: Option<u32>,
    harmonics: &[f64],
    amplitude: f64,
) -> Result<Excitation> {
    let usage = |m: String| -> anyhow::Error { UsageError(m).into() };
    if let Some(f) = freq {
        if !(f.is_finite() && f > 0.0) {
            return Err(usage(format!(
                "--freq {f}: the excitation frequency must be above 0 Hz"
            )));
        }
        return Ok(Excitation::single(0, f, amplitude));
    }
    if rotor || rotor_rpm.is_some() {
        let file_rotor = model.rotor.as_ref();
        if rotor && file_rotor.is_none() && rotor_rpm.is_none() {
            return Err(usage("--rotor: the file has no `[rotor]` table (blades, rpm, amplitudes); add one or give --rotor-rpm and --blades".into()));
        }
        let rpm = rotor_rpm
            .or(file_rotor.map(|r| r.rpm))
            .expect("one of them is given");
        let n = blades.or(file_rotor.map(|r| r.blades)).ok_or_else(|| {
            usage("--rotor-rpm needs --blades (or a `[rotor]` table in the file)".into())
        })?;
        let (amps, phases) = if !harmonics.is_empty() {
            (harmonics.to_vec(), vec![])
        } else if let Some(r) = file_rotor {
            (r.amplitudes.clone(), r.phases_deg.clone())
        } else {
            (vec![amplitude], vec![])
        };
        let input = file_rotor.map_or(0, |r| r.input);
        return Excitation::rotor(input, n, rpm, &amps, &phases).map_err(|e| usage(e.to_string()));
    }
    Ok(Excitation::single(0, isolation_case_hz(model)?, amplitude))
}

struct TimeArgs<'a> {
    duration: Option<f64>,
    dt: Option<f64>,
    from_rest: bool,
    channels: &'a [String],
    csv: Option<&'a Path>,
    plot: Option<&'a Path>,
}

/// A channel's samples and steady state, in display units (the library's).
pub use aris::time_run::ChannelSeries as ChannelData;

/// Runs a time simulation and maps the model outputs to the file's time channels (`names`
/// chosen, all when empty; an unknown name is a usage error listing the available ones).
pub fn time_channels(
    model: &Model,
    exc: &Excitation,
    opts: &TimeOptions,
    names: &[String],
) -> Result<(TimeHistory, Vec<ChannelData>)> {
    let all = model.time_channels();
    let chosen: Vec<TimeChannel> = if names.is_empty() {
        all
    } else {
        names
            .iter()
            .map(|n| {
                all.iter().find(|c| &c.name == n).cloned().ok_or_else(|| {
                    anyhow::Error::from(UsageError(format!(
                        "unknown channel `{n}`; available: {}",
                        all.iter()
                            .map(|c| c.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )))
                })
            })
            .collect::<Result<_>>()?
    };
    Ok(aris::time_run::channel_series(model, exc, opts, chosen)?)
}

fn cmd_time(
    file: &Path,
    model: &Model,
    exc: &Excitation,
    a: &TimeArgs,
    json_out: bool,
) -> Result<()> {
    let (duration, dt) = aris::time_run::default_span(model, exc, a.from_rest, a.duration, a.dt)?;
    let given = format!(
        "--duration {duration} s{} with --dt {dt:.4e} s{}",
        if a.duration.is_some() {
            ""
        } else {
            " (default)"
        },
        if a.dt.is_some() { "" } else { " (default)" },
    );
    let n_channels = if a.channels.is_empty() {
        model.time_channels().len()
    } else {
        a.channels.len()
    };
    crate::limits::check_time(
        duration,
        dt,
        &given,
        model.linear.outputs().len(),
        n_channels,
        a.plot.is_some(),
    )?;
    let opts = TimeOptions {
        dt,
        duration,
        start: if a.from_rest {
            Start::FromRest
        } else {
            Start::SteadyState
        },
    };
    let (th, data) = time_channels(model, exc, &opts, a.channels)?;
    let mut written = Vec::new();
    if let Some(path) = a.csv {
        let names: Vec<&str> = data.iter().map(|d| d.channel.name.as_str()).collect();
        let samples: Vec<&[f64]> = data.iter().map(|d| d.samples.as_slice()).collect();
        crate::write::stream(path, |out| {
            Ok(crate::emit::time_csv(out, &th.t, &names, &samples)?)
        })?;
        written.push(path.display().to_string());
    }
    if let Some(path) = a.plot {
        let title = format!(
            "{}: {}",
            model.title.clone().unwrap_or_else(|| "time history".into()),
            describe_excitation(exc)
        );
        let fig = crate::plot::TimePlot {
            title,
            t: &th.t,
            channels: data
                .iter()
                .map(|d| {
                    (
                        format!("{} / {}", d.channel.name, d.channel.unit),
                        d.samples.as_slice(),
                    )
                })
                .collect(),
        };
        crate::plot::write(&fig, path).map_err(after(&written))?;
        written.push(path.display().to_string());
    }
    let s = &th.settling;
    let unsettled = a.from_rest && !s.settled;
    if json_out {
        let mut channels = serde_json::Map::new();
        for d in &data {
            let first = d.steady[0];
            channels.insert(
                d.channel.name.clone(),
                json!({
                    "unit": d.channel.unit,
                    "amplitude": first.norm(),
                    "phase_deg": first.im.atan2(first.re).to_degrees(),
                    "harmonics": exc.harmonics.iter().zip(&d.steady).map(|(h, y)| json!({
                        "frequency_hz": h.frequency_hz,
                        "amplitude": y.norm(),
                        "phase_deg": y.im.atan2(y.re).to_degrees(),
                    })).collect::<Vec<_>>(),
                    "max_abs_simulated": d.samples.iter().fold(0.0_f64, |m, v| m.max(v.abs())),
                }),
            );
        }
        return print_json(&json!({
            "file": file.display().to_string(),
            "excitation": exc.harmonics.iter().map(|h| json!({
                "frequency_hz": h.frequency_hz, "amplitude": h.amplitude, "phase_deg": h.phase_deg,
            })).collect::<Vec<_>>(),
            "start": if a.from_rest { "rest" } else { "steady_state" },
            "dt_s": dt,
            "duration_s": *th.t.last().unwrap_or(&0.0),
            "samples": th.t.len(),
            "settling": {
                "slowest_time_constant_s": s.slowest_time_constant_s,
                "transient_remaining": s.transient_remaining,
                "settled": s.settled,
            },
            "channels": channels,
            "written": written,
        }));
    }
    crate::outln!(
        "{} — {}, {} samples of {:.3e} s over {:.4} s, {}",
        model
            .title
            .clone()
            .unwrap_or_else(|| file.display().to_string()),
        describe_excitation(exc),
        th.t.len(),
        dt,
        th.t.last().unwrap_or(&0.0),
        if a.from_rest {
            "from rest"
        } else {
            "started on the steady state"
        }
    );
    let mut tab = table();
    let mut header = vec!["channel".to_string(), "unit".into()];
    for h in &exc.harmonics {
        header.push(format!("amplitude at {:.2} Hz", h.frequency_hz));
        header.push("phase / deg".into());
    }
    header.push("max |simulated|".into());
    tab.set_header(header);
    for d in &data {
        let mut row = vec![d.channel.name.clone(), d.channel.unit.clone()];
        for y in &d.steady {
            row.push(format!("{:.4e}", y.norm()));
            row.push(format!("{:.2}", y.im.atan2(y.re).to_degrees()));
        }
        row.push(format!(
            "{:.4e}",
            d.samples.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
        ));
        tab.add_row(row);
    }
    right(&mut tab, 2);
    crate::outln!("{tab}");
    crate::outln!(
        "amplitudes and phases: steady state, y = A sin(ωt + φ) against the excitation's sin(ωt)"
    );
    for w in written {
        crate::outln!("wrote {w}");
    }
    if unsettled {
        let advice = match s.slowest_time_constant_s {
            Some(t) => format!(
                "the slowest mode decays with τ = {t:.3} s, so {:.3}% of the transient is left; run with --duration {:.1} (10 τ) or without --from-rest",
                100.0 * s.transient_remaining,
                10.0 * t
            ),
            None => "a mode of this model does not decay (undamped or rigid-body), so it never settles; run without --from-rest for the steady state".into(),
        };
        let _ = writeln!(
            std::io::stderr(),
            "warning: not yet at steady state: {advice}"
        );
    }
    Ok(())
}

fn describe_excitation(exc: &Excitation) -> String {
    let parts: Vec<String> = exc
        .harmonics
        .iter()
        .map(|h| format!("{} N at {:.3} Hz", h.amplitude, h.frequency_hz))
        .collect();
    format!("F = {}", parts.join(" + "))
}
