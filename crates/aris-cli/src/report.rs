//! `aris report`: the paper's results for one model file in one self-contained HTML page, with
//! a PNG and a CSV behind every figure and a `summary.json`. The report is the library's
//! [`aris::report::Report`], its files are aris-render's; this module reads the model file and
//! writes the directory.

use std::path::{Path, PathBuf};

use anyhow::Result;
use aris::report::{Report, ReportOptions};
use indicatif::{ProgressBar, ProgressStyle};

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
    let bar = ProgressBar::new(3);
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{bar:30}] {pos}/{len} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let step = |msg: &str| {
        bar.set_message(msg.to_string());
        bar.inc(1);
    };
    step("analyses");
    let options = ReportOptions {
        file: file.display().to_string(),
        source: Some(source),
    };
    let built = Report::build(&model, &options)
        .map_err(anyhow::Error::from)
        .and_then(|report| {
            step("figures and page");
            Ok(aris_render::report_files_with_summary(&report)?)
        });
    let (files, summary) = match built {
        Ok(b) => b,
        Err(e) => {
            bar.finish_and_clear();
            return Err(e);
        }
    };
    step("files");
    // Built whole in a temporary directory beside `dir`, then swapped into place: an earlier
    // report there is replaced, never mixed with this one; an interruption leaves nothing.
    let staging = crate::write::TempDir::for_report(&dir)?;
    let written = files
        .iter()
        .try_for_each(|(name, bytes)| crate::write::atomic(&staging.path().join(name), bytes));
    bar.finish_and_clear();
    written?;
    staging.commit()?;
    if json_out {
        crate::out::json(&summary)?;
    } else {
        crate::outln!("report written to {}", dir.join("index.html").display());
        crate::outln!("  figures as PNG and their data as CSV beside it, numbers in summary.json");
    }
    Ok(())
}
