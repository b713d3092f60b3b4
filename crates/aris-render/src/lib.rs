//! # aris-render — aris's values drawn and written
//!
//! The presentation layer between the `aris` library and its front-ends (the `aris` command
//! line, the Python package, the web studio). It computes no physics: every number comes from
//! a library value, chiefly [`aris::report::Report`].
//!
//! - [`report_files`]: a report's files in memory, `(name, bytes)`: `index.html` (one
//!   self-contained page, figures inline as SVG, print CSS, no scripts), a PNG and a CSV per
//!   figure, `summary.json`. A front-end writes them into a directory of its choice.
//! - [`plot`]: plotters figures from figure data, to SVG text ([`plot::to_svg`]) or PNG bytes
//!   ([`plot::to_png`]), with the DejaVu Sans font compiled in. Curves and marker lines have
//!   disjoint palettes ([`plot::COLORS`], [`plot::MarkerStyle`]).
//! - [`study_plot`]: the plots of sweeps, Monte Carlo runs and sensitivities.
//! - [`html`]: the page frame, escaping and number formatting shared by every HTML page.
//!
//! ```no_run
//! let model = aris::config::Model::from_toml(&std::fs::read_to_string("m.toml")?)?;
//! let report = aris::report::Report::build(&model, &Default::default())?;
//! for (name, bytes) in aris_render::report_files(&report)? {
//!     std::fs::write(std::path::Path::new("out").join(name), bytes)?;
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

pub mod html;
pub mod plot;
mod report;
mod sketch;
#[allow(missing_docs)]
pub mod study_plot;

pub use report::{report_files, report_files_with_summary, File};
pub use sketch::Sketch;

/// Why a figure or a file could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Drawing, encoding or formatting failed; the message says which figure or file.
    #[error("{0}")]
    Render(String),
}

/// Result of this crate.
pub type Result<T> = std::result::Result<T, Error>;
