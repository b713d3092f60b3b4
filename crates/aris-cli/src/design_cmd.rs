//! `aris design FILE DESIGN.toml`: read the design file ([`aris::design_file`]), run the
//! optimiser ([`aris::design`]), print a before/after table (or `--json`), and with `--out`
//! write the designed model: the input file with each changed value set and commented
//! `# designed: was …`, comments and layout kept (toml_edit), written atomically. A result
//! that is not converged or not feasible is printed as such, exits 1, and writes nothing.

use std::path::Path;

use anyhow::{anyhow, bail, Result};
use aris::design::{design, DesignResult, Problem, Status};
use aris::design_file::DesignFile;
use aris::params::ParameterSpace;

use crate::load::FileError;

/// The `aris design` arguments.
pub struct DesignArgs<'a> {
    pub file: &'a Path,
    pub design: &'a Path,
    pub out: Option<&'a Path>,
    pub json: bool,
    pub seed: Option<u64>,
    pub starts: Option<usize>,
}

fn progress(starts: usize) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(starts as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:30} start {pos}/{len}, {elapsed} elapsed")
    {
        pb.set_style(style);
    }
    pb
}

/// Runs `aris design`.
pub fn run(a: &DesignArgs) -> Result<()> {
    if let Some(o) = a.out {
        crate::write::distinct(a.file, o)?;
        crate::write::distinct(a.design, o)?;
    }
    let (_, source) = crate::load::load_with_source(a.file)?;
    let dsrc = std::fs::read_to_string(a.design).map_err(|e| FileError {
        path: a.design.to_path_buf(),
        message: format!("cannot read the design file: {e}"),
        at: None,
    })?;
    let at = |e: &aris::Error| crate::study_cmd::file_error(a.design, &dsrc, e);
    let df = DesignFile::from_toml(&dsrc).map_err(|e| at(&e))?;
    let space = ParameterSpace::from_toml_with(&source, &crate::load::resolver(a.file))
        .map_err(|e| anyhow!("{}: {e}", a.file.display()))?;
    let p = Problem::new(&df, space, a.starts, a.seed).map_err(|e| match e {
        aris::Error::InvalidArgument { .. } => anyhow::Error::from(e),
        e => at(&e).into(),
    })?;
    // Shown only once a start has taken over a second (indicatif draws at most ~20/s; the
    // bar is hidden off a terminal).
    let pb = progress(p.options.starts);
    let t0 = std::time::Instant::now();
    let r = design(&p, &|k| {
        if t0.elapsed().as_secs_f64() > 1.0 {
            pb.set_position(k as u64 + 1);
        }
    })?;
    pb.finish_and_clear();
    if a.json {
        crate::out::json(&serde_json::to_value(&r)?)?;
    } else {
        print_table(&r)?;
    }
    match &r.status {
        Status::Converged => {}
        Status::NotConverged { reason } => bail!(
            "the design did not converge ({reason}); the last iterate is not an answer{}",
            a.out
                .map_or(String::new(), |o| format!(", {} not written", o.display()))
        ),
        Status::Infeasible {
            constraint,
            best_margin,
            unit,
        } => bail!(
            "the requirements cannot all be met within the bounds: `{constraint}` is not met by any design tried (best margin {best_margin:.6e} {unit}){}",
            a.out
                .map_or(String::new(), |o| format!("; {} not written", o.display()))
        ),
    }
    if let Some(o) = a.out {
        let values: Vec<(String, f64)> = r
            .parameters
            .iter()
            // A value the design left as it was (an isolator already tuned) is not rewritten.
            .filter(|p| p.after != p.before)
            .map(|p| (p.path.clone(), p.after))
            .collect();
        let text = crate::write::set_toml_values(&source, &values, "designed")?;
        crate::write::atomic(o, text.as_bytes())?;
        if !a.json {
            eprintln!(
                "wrote {} (the designed values, commented `# designed: was …`)",
                o.display()
            );
        }
    }
    Ok(())
}

fn num(v: f64) -> String {
    if v == 0.0 || (1e-3..1e5).contains(&v.abs()) {
        format!("{v:.6}")
    } else {
        format!("{v:.6e}")
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or("—".into(), num)
}

fn print_table(r: &DesignResult) -> Result<()> {
    use comfy_table::{presets::NOTHING, Table};
    use std::fmt::Write as _;
    let mut s = String::new();
    match &r.status {
        Status::Converged => writeln!(
            s,
            "converged: {} {} = {} {} (was {}), start {} of {}, {} Nelder–Mead iterations, {} evaluations",
            r.sense,
            r.objective,
            num(r.objective_after),
            r.objective_unit,
            opt(r.objective_before),
            r.best_start + 1,
            r.starts,
            r.iterations,
            r.evaluations
        )?,
        Status::NotConverged { reason } => writeln!(
            s,
            "NOT CONVERGED: {reason}; the values below are the last iterate, not a design"
        )?,
        Status::Infeasible {
            constraint,
            best_margin,
            unit,
        } => writeln!(
            s,
            "INFEASIBLE: `{constraint}` cannot be met within the bounds (best margin found {} {unit}); the values below are the least-violating design tried, not a design",
            num(*best_margin)
        )?,
    }
    let mut t = Table::new();
    t.load_preset(NOTHING);
    t.set_header(vec!["parameter", "unit", "before", "after", "note"]);
    for p in &r.parameters {
        let note = if p.eliminated {
            "solved by Eq. 2/5 for the target".to_string()
        } else {
            p.at_bound
                .as_ref()
                .map_or(String::new(), |b| format!("at {b} bound"))
        };
        t.add_row(vec![
            p.path.clone(),
            p.unit.clone(),
            num(p.before),
            num(p.after),
            note,
        ]);
    }
    writeln!(s, "{t}")?;
    let mut t = Table::new();
    t.load_preset(NOTHING);
    t.set_header(vec![
        "requirement",
        "unit",
        "limit",
        "before",
        "after",
        "margin",
        "",
    ]);
    for c in &r.constraints {
        t.add_row(vec![
            c.name.clone(),
            c.unit.clone(),
            c.requirement.clone(),
            opt(c.before),
            num(c.after),
            num(c.margin),
            match (c.met, c.active) {
                (false, _) => "VIOLATED".into(),
                (true, true) => "active".into(),
                (true, false) => String::new(),
            },
        ]);
    }
    write!(s, "{t}")?;
    crate::outln!("{s}");
    Ok(())
}
