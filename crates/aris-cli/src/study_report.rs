//! `--report DIR` of `aris sweep` and `aris study`: a self-contained HTML page (inline SVG, no
//! scripts, print CSS, the same style as `aris report`) with the study's plots, tables and
//! settings, its data as CSV and its numbers as summary.json beside it. Built in a temporary
//! directory and swapped into place, so an interrupted run leaves no half directory. Every
//! number shown comes from the library's study result.

use std::path::Path;

use anyhow::Result;

use aris_render::html::{esc, page, svg_inline};

pub use aris_render::html::{n, table};

/// A figure: written as `NAME.png` into the report, inlined as SVG in the page.
pub fn figure<F: crate::plot::Figure>(
    dir: &Path,
    name: &str,
    fig: &F,
    caption: &str,
) -> Result<String> {
    crate::plot::write(fig, &dir.join(format!("{name}.png")))?;
    let svg = aris_render::plot::to_svg(fig)?;
    Ok(format!(
        "<figure>{}<figcaption>{}</figcaption></figure>",
        svg_inline(&svg),
        esc(caption)
    ))
}

/// What was run, shown on the page: the model file, the study file's text (or the command
/// line of `aris sweep`).
pub struct Settings {
    /// The model file.
    pub model: String,
    /// `("study file NAME", text)` or `("command", line)`.
    pub what: (String, String),
}

/// Writes the report into `dir`: `fill` writes the files into the build directory and returns
/// the page's body sections; the page, summary.json and aris's marker are added and the
/// directory is swapped into place.
pub fn write(
    dir: &Path,
    title: &str,
    settings: &Settings,
    summary: &serde_json::Value,
    fill: impl FnOnce(&Path) -> Result<String>,
) -> Result<()> {
    let staging = crate::write::TempDir::for_report(dir)?;
    let build = staging.path();
    let sections = fill(build)?;
    let body = aris_render::html::study_body(
        title,
        &settings.model,
        (&settings.what.0, &settings.what.1),
        &sections,
    );
    crate::write::atomic(
        &build.join("summary.json"),
        format!("{}\n", serde_json::to_string_pretty(summary)?).as_bytes(),
    )?;
    crate::write::atomic(&build.join("index.html"), page(title, &body).as_bytes())?;
    staging.commit()
}

/// Text for a table cell, escaped.
pub fn esc_cell(s: &str) -> String {
    esc(s)
}
