//! Frequency-response plots: amplitude (log scale) over phase, SVG or PNG, with the embedded
//! DejaVu Sans font so that no system font is needed (see shared/ECOSYSTEM.md).

use std::path::Path;
use std::sync::Once;

use anyhow::{anyhow, bail, Context, Result};
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::*;
use plotters::style::FontStyle;

/// One curve.
pub struct Series<'a> {
    pub label: String,
    pub magnitude: &'a [f64],
    pub phase_deg: &'a [f64],
}

/// What to draw.
pub struct FrfPlot<'a> {
    pub title: String,
    pub magnitude_label: String,
    pub frequencies_hz: &'a [f64],
    pub series: Vec<Series<'a>>,
    pub log_x: bool,
    /// Vertical markers: (label, frequency in Hz).
    pub markers: Vec<(String, f64)>,
}

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            let bytes = if matches!(style, FontStyle::Bold) {
                dejavu::sans::bold()
            } else {
                dejavu::sans::regular()
            };
            // The font is compiled in; failing to parse it would be a broken build.
            let _ = plotters::style::register_font("sans-serif", style, bytes);
        }
    });
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{v:.0e}")
    }
}

/// Writes the plot to `path` (`.svg` or `.png`), atomically.
pub fn write_frf(plot: &FrfPlot, path: &Path) -> Result<()> {
    register_font();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let size = (1100u32, 760u32);
    match ext.as_str() {
        "svg" => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
                draw(&root, plot)?;
                root.present()
                    .map_err(|e| anyhow!("cannot render the plot: {e}"))?;
            }
            crate::write::atomic(path, svg.as_bytes())
        }
        "png" => {
            let dir = match path.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            let tmp = tempfile::Builder::new()
                .prefix(".aris-")
                .suffix(".png")
                .tempfile_in(dir)
                .with_context(|| format!("cannot create a temporary file in {}", dir.display()))?;
            {
                let root = BitMapBackend::new(tmp.path(), size).into_drawing_area();
                draw(&root, plot)?;
                root.present()
                    .map_err(|e| anyhow!("cannot render the plot: {e}"))?;
            }
            tmp.persist(path)
                .map_err(|e| e.error)
                .with_context(|| format!("cannot write {}", path.display()))?;
            Ok(())
        }
        _ => bail!(
            "cannot plot to {}: the file name must end in .svg or .png",
            path.display()
        ),
    }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    p: &FrfPlot,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("cannot render the plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let (top, bottom) = root.split_vertically((size_of(root).1 as f64 * 0.58) as u32);
    let f0 = p.frequencies_hz[0];
    let f1 = *p.frequencies_hz.last().expect("at least two points");
    let all_mag: Vec<f64> = p
        .series
        .iter()
        .flat_map(|s| s.magnitude.iter().cloned())
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    let mmax = all_mag.iter().cloned().fold(f64::MIN_POSITIVE, f64::max);
    let mmin = all_mag
        .iter()
        .cloned()
        .fold(mmax, f64::min)
        .max(mmax * 1e-7);
    let (ylo, yhi) = (mmin / 2.0, mmax * 2.0);
    let all_ph: Vec<f64> = p
        .series
        .iter()
        .flat_map(|s| s.phase_deg.iter().cloned())
        .collect();
    let pmin = all_ph.iter().cloned().fold(f64::INFINITY, f64::min);
    let pmax = all_ph.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let (plo, phi) = (
        (pmin / 45.0).floor() * 45.0 - 10.0,
        (pmax / 45.0).ceil() * 45.0 + 10.0,
    );
    if p.log_x {
        panels(
            &top,
            &bottom,
            p,
            (f0..f1).log_scale(),
            (ylo, yhi),
            (plo, phi),
        )
        .map_err(err)?;
    } else {
        panels(&top, &bottom, p, f0..f1, (ylo, yhi), (plo, phi)).map_err(err)?;
    }
    Ok(())
}

fn size_of<DB: DrawingBackend>(a: &DrawingArea<DB, plotters::coord::Shift>) -> (u32, u32) {
    a.dim_in_pixel()
}

fn panels<DB, X>(
    top: &DrawingArea<DB, plotters::coord::Shift>,
    bottom: &DrawingArea<DB, plotters::coord::Shift>,
    p: &FrfPlot,
    x: X,
    (ylo, yhi): (f64, f64),
    (plo, phi): (f64, f64),
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64> + Clone,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let font = ("sans-serif", 17).into_font();
    let mut amp = ChartBuilder::on(top)
        .caption(
            &p.title,
            ("sans-serif", 22).into_font().style(FontStyle::Bold),
        )
        .margin(12)
        .margin_right(40)
        .x_label_area_size(36)
        .y_label_area_size(90)
        .build_cartesian_2d(x.clone(), (ylo..yhi).log_scale())?;
    amp.configure_mesh()
        .y_desc(p.magnitude_label.as_str())
        .x_label_formatter(&|v| fmt_num(*v))
        .y_label_formatter(&|v| fmt_num(*v))
        .label_style(font.clone())
        .axis_desc_style(font.clone())
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()?;
    for (k, s) in p.series.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        amp.draw_series(LineSeries::new(
            p.frequencies_hz
                .iter()
                .zip(s.magnitude)
                .map(|(&f, &m)| (f, m.clamp(ylo, yhi))),
            c.stroke_width(2),
        ))?
        .label(s.label.as_str())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(2)));
    }
    for (label, f) in &p.markers {
        let grey = RGBColor(120, 120, 120);
        amp.draw_series(DashedLineSeries::new(
            vec![(*f, ylo), (*f, yhi)],
            6,
            4,
            grey.stroke_width(1),
        ))?
        .label(label.as_str())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], grey.stroke_width(1)));
    }
    amp.configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(180, 180, 180))
        .label_font(font.clone())
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    let mut ph = ChartBuilder::on(bottom)
        .margin(12)
        .margin_right(40)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d(x, plo..phi)?;
    ph.configure_mesh()
        .x_desc("frequency / Hz")
        .y_desc("phase / deg")
        .x_label_formatter(&|v| fmt_num(*v))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style(font.clone())
        .axis_desc_style(font)
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()?;
    for (k, s) in p.series.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        ph.draw_series(LineSeries::new(
            p.frequencies_hz
                .iter()
                .cloned()
                .zip(s.phase_deg.iter().cloned()),
            c.stroke_width(2),
        ))?;
    }
    for (_, f) in &p.markers {
        ph.draw_series(DashedLineSeries::new(
            vec![(*f, plo), (*f, phi)],
            6,
            4,
            RGBColor(120, 120, 120).stroke_width(1),
        ))?;
    }
    Ok(())
}
