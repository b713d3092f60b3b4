//! `aris fit`: read a measured FRF (UFF 58 or CSV), fit the model's parameters
//! ([`aris::fit`]), print the result, optionally plot the overlay and write the fitted model.
//!
//! CSV headers (case-sensitive, any order, other columns ignored): `freq_hz`, then either `re`
//! and `im` or `mag` and `phase_deg`; optionally `weight`. A UFF file may hold several 58 sets:
//! `--dataset N` (1-based among them) or `--response NODE[:DIR]` / `--reference NODE[:DIR]`
//! picks one; by default the only one, or the one whose ID line 1 is `CHANNEL / INPUT` (as
//! `aris frf --uff` writes).

use std::path::Path;

use anyhow::{anyhow, bail, Result};
use aris::fit::{fit, model_response, FitOptions, FitResult, Measured};
use aris::frf::{unwrap_phase_deg, C64};
use aris::params::ParameterSpace;
use aris::uff;

use crate::commands::UsageError;

/// The `aris fit` arguments.
pub struct FitArgs<'a> {
    pub file: &'a Path,
    pub measured: &'a Path,
    pub params: &'a [String],
    pub channel: Option<&'a str>,
    pub input: Option<&'a str>,
    pub band: Option<(f64, f64)>,
    pub dataset: Option<usize>,
    pub response: Option<&'a str>,
    pub reference: Option<&'a str>,
    pub max_evaluations: usize,
    pub plot: Option<&'a Path>,
    pub write: Option<&'a Path>,
    pub json: bool,
}

fn usage(m: String) -> anyhow::Error {
    UsageError(m).into()
}

/// Runs `aris fit`.
pub fn run(a: &FitArgs) -> Result<()> {
    crate::commands::check_plot_path(a.plot)?;
    if let Some(w) = a.write {
        crate::write::distinct(a.file, w)?;
    }
    let (_, source) = crate::load::load_with_source(a.file)?;
    let space = ParameterSpace::from_toml_with(&source, &crate::load::resolver(a.file))
        .map_err(|e| anyhow!("{}: {e}", a.file.display()))?;
    let channel = a
        .channel
        .map(str::to_string)
        .or_else(|| space.base().default_channels().first().cloned());
    let measured = read_measured(a, channel.as_deref())?;
    let options = FitOptions {
        output: channel,
        input: a.input.map(str::to_string),
        band: a.band,
        max_evaluations: a.max_evaluations,
    };
    let r = fit(&space, a.params, &measured, &options)?;
    if a.json {
        crate::out::json(&serde_json::to_value(&r)?)?;
    } else {
        print_table(&r)?;
    }
    if let Some(p) = a.plot {
        plot(&space, &r, &measured, p)?;
    }
    if let Some(w) = a.write {
        if !r.converged {
            bail!(
                "not writing {}: the fit did not converge ({})",
                w.display(),
                r.termination
            );
        }
        let text = write_fitted(&source, &r)?;
        crate::write::atomic(w, text.as_bytes())?;
        if !a.json {
            eprintln!(
                "wrote {} (the fitted values, commented `# fitted: was …`)",
                w.display()
            );
        }
    }
    Ok(())
}

fn print_table(r: &FitResult) -> Result<()> {
    use std::fmt::Write as _;
    let mut s = String::new();
    if !r.converged {
        writeln!(
            s,
            "NOT CONVERGED: {}; the values below are the fit's last state",
            r.termination
        )?;
    }
    writeln!(
        s,
        "fit of {} / {}: {} points, {:.6} to {:.6} Hz; {} ({} iterations, {} evaluations)",
        r.output,
        r.input,
        r.points,
        r.band_hz.0,
        r.band_hz.1,
        r.termination,
        r.iterations,
        r.evaluations
    )?;
    let mut t = comfy_table::Table::new();
    t.load_preset(comfy_table::presets::UTF8_HORIZONTAL_ONLY);
    t.set_header([
        "parameter",
        "unit",
        "start",
        "fitted",
        "std. error",
        "rel. error",
    ]);
    for p in &r.parameters {
        let (se, rel) = match p.standard_error {
            Some(se) => (
                format!("{se:.4e}"),
                format!("{:.3} %", 100.0 * se / p.value),
            ),
            None => ("—".into(), "—".into()),
        };
        t.add_row([
            p.path.clone(),
            p.unit.clone(),
            format!("{:.6e}", p.start),
            format!(
                "{:.6e}{}",
                p.value,
                if p.at_bound { " (at bound)" } else { "" }
            ),
            se,
            rel,
        ]);
    }
    writeln!(s, "{t}")?;
    if let Some(c) = &r.correlation {
        if c.len() > 1 {
            writeln!(s, "correlation:")?;
            for (p, row) in r.parameters.iter().zip(c) {
                let cells: Vec<String> = row.iter().map(|x| format!("{x:+.3}")).collect();
                writeln!(s, "  {:<24} {}", p.path, cells.join("  "))?;
            }
        }
    }
    writeln!(
        s,
        "residual: norm {:.4e}, rms {:.4e} (ln-magnitude and phase in rad)",
        r.residual_norm, r.residual_rms
    )?;
    let hz = |x: Option<f64>| x.map_or("none in the band".to_string(), |f| format!("{f:.4} Hz"));
    writeln!(
        s,
        "fitted model: antiresonance {}, resonance {}",
        hz(r.antiresonance_hz),
        hz(r.resonance_hz)
    )?;
    if let Some(w) = &r.identifiability_warning {
        writeln!(s, "warning: {w}")?;
    }
    writeln!(s, "Jacobian: {}", r.jacobian)?;
    crate::out::line(format_args!("{}", s.trim_end()))
}

fn plot(space: &ParameterSpace, r: &FitResult, m: &Measured, path: &Path) -> Result<()> {
    let (lo, hi) = r.band_hz;
    let keep: Vec<usize> = (0..m.frequencies_hz.len())
        .filter(|&k| m.frequencies_hz[k] >= lo && m.frequencies_hz[k] <= hi)
        .collect();
    let f: Vec<f64> = keep.iter().map(|&k| m.frequencies_hz[k]).collect();
    let d: Vec<C64> = keep.iter().map(|&k| m.values[k]).collect();
    let h = model_response(space, r, &f)?;
    let (dm, dp): (Vec<f64>, Vec<f64>) =
        (d.iter().map(|x| x.norm()).collect(), unwrap_phase_deg(&d));
    let (hm, hp): (Vec<f64>, Vec<f64>) =
        (h.iter().map(|x| x.norm()).collect(), unwrap_phase_deg(&h));
    use crate::plot::{FrfPlot, Marker, MarkerKind, Series};
    let mut markers = Vec::new();
    if let Some(fa) = r.antiresonance_hz {
        markers.push(Marker {
            label: format!("antiresonance {fa:.3} Hz"),
            frequency_hz: fa,
            kind: MarkerKind::Antiresonance,
        });
    }
    if let Some(fr) = r.resonance_hz {
        markers.push(Marker {
            label: format!("resonance {fr:.3} Hz"),
            frequency_hz: fr,
            kind: MarkerKind::Resonance,
        });
    }
    let fig = FrfPlot {
        title: format!("fit: {} / {}", r.output, r.input),
        magnitude_label: format!("|{}|", r.output),
        frequencies_hz: &f,
        series: vec![
            Series {
                label: "measured".into(),
                color_slot: None,
                magnitude: &dm,
                phase_deg: &dp,
            },
            Series {
                label: "fitted model".into(),
                color_slot: None,
                magnitude: &hm,
                phase_deg: &hp,
            },
        ],
        log_x: f.first().is_some_and(|&a| a > 0.0) && f.len() > 1 && f[f.len() - 1] / f[0] > 10.0,
        markers,
    };
    crate::plot::write(&fig, path)
}

/// The input file's text with the fitted values set, each commented `# fitted: was OLD`
/// ahead of the line's own comment; everything else (comments, layout) kept.
pub fn write_fitted(source: &str, r: &FitResult) -> Result<String> {
    let values: Vec<(String, f64)> = r
        .parameters
        .iter()
        .map(|p| (p.path.clone(), p.value))
        .collect();
    crate::write::set_toml_values(source, &values, "fitted")
}

fn read_measured(a: &FitArgs, channel: Option<&str>) -> Result<Measured> {
    let path = a.measured;
    let bytes = std::fs::read(path).map_err(|e| {
        usage(format!(
            "{}: cannot read the measured file: {e}",
            path.display()
        ))
    })?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("csv") => read_csv(path, &bytes),
        Some("uff" | "unv") => read_uff(a, &bytes, channel),
        _ => Err(usage(format!(
            "{}: the measured file must end in .csv, .uff or .unv",
            path.display()
        ))),
    }
}

/// Checks the points one by one so that errors name the place (`at(k)`).
fn checked(
    f: Vec<f64>,
    v: Vec<C64>,
    w: Option<Vec<f64>>,
    at: &dyn Fn(usize) -> String,
) -> Result<Measured> {
    for k in 0..f.len() {
        if !f[k].is_finite() || f[k] <= 0.0 {
            return Err(usage(format!(
                "{}: frequency {} Hz: frequencies must be finite and > 0",
                at(k),
                f[k]
            )));
        }
        if k > 0 && f[k] <= f[k - 1] {
            return Err(usage(format!(
                "{}: frequencies not increasing ({} Hz after {} Hz)",
                at(k),
                f[k],
                f[k - 1]
            )));
        }
        if !(v[k].re.is_finite() && v[k].im.is_finite()) {
            return Err(usage(format!(
                "{}: the value {} is not a finite number",
                at(k),
                v[k]
            )));
        }
    }
    Measured::new(f, v, w)
        .map_err(|e| usage(format!("{}: {e}", at(0).split(':').next().unwrap_or(""))))
}

fn read_csv(path: &Path, bytes: &[u8]) -> Result<Measured> {
    let shown = path.display().to_string();
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = rd
        .headers()
        .map_err(|e| usage(format!("{shown}: cannot read the CSV header: {e}")))?
        .clone();
    let col = |n: &str| headers.iter().position(|h| h == n);
    let fcol = col("freq_hz").ok_or_else(|| {
        usage(format!(
            "{shown}:1: no `freq_hz` column (the header must name `freq_hz` and `re`,`im` or `mag`,`phase_deg`; found: {})",
            headers.iter().collect::<Vec<_>>().join(", ")
        ))
    })?;
    let polar = match (col("re"), col("im"), col("mag"), col("phase_deg")) {
        (Some(r), Some(i), _, _) => (false, r, i),
        (_, _, Some(m), Some(p)) => (true, m, p),
        _ => {
            return Err(usage(format!(
                "{shown}:1: the header needs `re` and `im` or `mag` and `phase_deg` columns beside `freq_hz`"
            )))
        }
    };
    let wcol = col("weight");
    let (mut f, mut v, mut w, mut lines) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for rec in rd.records() {
        let rec = rec.map_err(|e| usage(format!("{shown}: {e}")))?;
        let line = rec.position().map_or(0, |p| p.line() as usize);
        let num = |c: usize, name: &str| -> Result<f64> {
            let s = rec.get(c).unwrap_or("");
            s.parse::<f64>()
                .map_err(|_| usage(format!("{shown}:{line}: `{name}` = `{s}` is not a number")))
        };
        f.push(num(fcol, "freq_hz")?);
        let (a, b) = (
            num(polar.1, if polar.0 { "mag" } else { "re" })?,
            num(polar.2, if polar.0 { "phase_deg" } else { "im" })?,
        );
        v.push(if polar.0 {
            C64::from_polar(a, b.to_radians())
        } else {
            C64::new(a, b)
        });
        if let Some(c) = wcol {
            w.push(num(c, "weight")?);
        }
        lines.push(line);
    }
    if f.is_empty() {
        return Err(usage(format!("{shown}: no data rows")));
    }
    let at = |k: usize| format!("{shown}:{}", lines[k]);
    checked(f, v, wcol.map(|_| w), &at)
}

fn parse_dof(s: &str, flag: &str) -> Result<(i64, Option<i32>)> {
    let (n, d) = match s.split_once(':') {
        Some((n, d)) => (n, Some(d)),
        None => (s, None),
    };
    let node = n.parse::<i64>().map_err(|_| {
        usage(format!(
            "{flag} {s}: expected NODE or NODE:DIRECTION (integers, e.g. 1:3)"
        ))
    })?;
    let dir = d.map(|d| d.parse::<i32>()).transpose().map_err(|_| {
        usage(format!(
            "{flag} {s}: the direction must be an integer (-6..6)"
        ))
    })?;
    Ok((node, dir))
}

fn read_uff(a: &FitArgs, bytes: &[u8], channel: Option<&str>) -> Result<Measured> {
    let shown = a.measured.display().to_string();
    let file = uff::read(bytes).map_err(|e| usage(format!("{shown}: {e}")))?;
    let sets: Vec<(usize, &uff::Uff58)> = file
        .entries
        .iter()
        .filter_map(|e| match &e.dataset {
            uff::Dataset::Function(f) => Some((e.line, f)),
            _ => None,
        })
        .collect();
    if sets.is_empty() {
        return Err(usage(format!(
            "{shown}: no dataset 58 (measured function) in the file"
        )));
    }
    let list = || {
        sets.iter()
            .enumerate()
            .map(|(k, (line, f))| {
                format!(
                    "{} (line {line}: `{}`, response {}:{}, reference {}:{})",
                    k + 1,
                    f.id[0].trim(),
                    f.response.node,
                    f.response.direction,
                    f.reference.node,
                    f.reference.direction
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    };
    let k = if let Some(n) = a.dataset {
        if n == 0 || n > sets.len() {
            return Err(usage(format!(
                "--dataset {n}: {shown} has {} dataset(s) 58, numbered from 1: {}",
                sets.len(),
                list()
            )));
        }
        n - 1
    } else if a.response.is_some() || a.reference.is_some() {
        let rsp = a.response.map(|s| parse_dof(s, "--response")).transpose()?;
        let rf = a
            .reference
            .map(|s| parse_dof(s, "--reference"))
            .transpose()?;
        let hit = |d: &uff::Dof, want: Option<(i64, Option<i32>)>| {
            want.is_none_or(|(n, dir)| d.node == n && dir.is_none_or(|x| x == d.direction))
        };
        let found: Vec<usize> = (0..sets.len())
            .filter(|&k| hit(&sets[k].1.response, rsp) && hit(&sets[k].1.reference, rf))
            .collect();
        match found.as_slice() {
            [k] => *k,
            [] => {
                return Err(usage(format!(
                    "{shown}: no dataset 58 has that response/reference; the file has: {}",
                    list()
                )))
            }
            _ => {
                return Err(usage(format!(
                    "{shown}: several datasets 58 match; pick one with --dataset: {}",
                    list()
                )))
            }
        }
    } else if sets.len() == 1 {
        0
    } else {
        let by_name: Vec<usize> = (0..sets.len())
            .filter(|&k| {
                channel.is_some_and(|c| sets[k].1.id[0].trim().starts_with(&format!("{c} / ")))
            })
            .collect();
        match by_name.as_slice() {
            [k] => *k,
            _ => {
                return Err(usage(format!(
                    "{shown} has {} datasets 58: pick one with --dataset N or --response/--reference: {}",
                    sets.len(),
                    list()
                )))
            }
        }
    };
    let (line, set) = sets[k];
    let x = set.x();
    let v = set.ordinate.to_complex();
    if x.len() != v.len() {
        return Err(usage(format!(
            "{shown}: dataset 58 #{} (line {line}): {} abscissa values for {} ordinates",
            k + 1,
            x.len(),
            v.len()
        )));
    }
    let at = |p: usize| {
        format!(
            "{shown}: dataset 58 #{} (line {line}), point {}",
            k + 1,
            p + 1
        )
    };
    // An even abscissa that starts at 0 Hz: the 0 Hz point carries no dynamic information.
    let skip = usize::from(x.first() == Some(&0.0));
    checked(x[skip..].to_vec(), v[skip..].to_vec(), None, &|p| {
        at(p + skip)
    })
}

/// Parses `--band LO HI`.
pub fn band(v: &[f64]) -> Result<Option<(f64, f64)>> {
    match v {
        [] => Ok(None),
        [a, b] if a.is_finite() && b.is_finite() && a < b && *a >= 0.0 => Ok(Some((*a, *b))),
        _ => Err(usage(format!(
            "--band {}: expected two frequencies LO HI in Hz, 0 ≤ LO < HI",
            v.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(" ")
        ))),
    }
}
