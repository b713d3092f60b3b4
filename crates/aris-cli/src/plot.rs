//! Plots written to files: the figures are aris-render's; this module only writes them
//! (atomically, `.svg` or `.png` by the file name).

use std::path::Path;

use anyhow::{bail, Result};

pub use aris_render::plot::{Figure, FrfPlot, Marker, MarkerKind, Series, TimePlot};

/// Writes a figure to `path` (`.svg` or `.png`), atomically.
pub fn write<F: Figure>(plot: &F, path: &Path) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let bytes = match ext.as_str() {
        "svg" => aris_render::plot::to_svg(plot)?.into_bytes(),
        "png" => aris_render::plot::to_png(plot)?,
        _ => bail!(
            "cannot plot to {}: the file name must end in .svg or .png",
            path.display()
        ),
    };
    crate::write::atomic(path, &bytes)
}
