//! `--report DIR` of `aris sweep` and `aris study`: a self-contained HTML page (inline SVG, no
//! scripts, print CSS, the same style as `aris report`) with the study's plots, tables and
//! settings, its data as CSV and its numbers as summary.json beside it. Built in a temporary
//! directory and swapped into place, so an interrupted run leaves no half directory. Every
//! number shown comes from the library's study result.

use std::path::Path;

use anyhow::Result;

use aris_render::html::{esc, g, page, svg_inline};

/// An HTML table: a header and rows of cells (already escaped).
pub fn table(header: &[String], rows: impl IntoIterator<Item = Vec<String>>) -> String {
    let mut h = String::from("<table><thead><tr>");
    for c in header {
        h.push_str(&format!("<th>{}</th>", esc(c)));
    }
    h.push_str("</tr></thead><tbody>");
    for r in rows {
        h.push_str("<tr>");
        for c in r {
            let numeric = c.starts_with(|ch: char| ch.is_ascii_digit() || "+-–.".contains(ch));
            if numeric {
                h.push_str(&format!("<td class=\"num\">{c}</td>"));
            } else {
                h.push_str(&format!("<td>{c}</td>"));
            }
        }
        h.push_str("</tr>");
    }
    h.push_str("</tbody></table>");
    h
}

/// A number as the page shows it.
pub fn n(v: f64) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        g(v)
    }
}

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
    let body = format!(
        "<h1>{t}</h1><p class=\"lead\">Model file <code>{m}</code>. Data: <a href=\"summary.json\">summary.json</a> and the CSV files beside this page.</p>\
         {sections}\
         <h2>Settings</h2><p>{what}:</p><pre>{text}</pre>",
        t = esc(title),
        m = esc(&settings.model),
        what = esc(&settings.what.0),
        text = esc(&settings.what.1),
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
