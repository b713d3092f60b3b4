//! Plots from figure data: frequency responses (amplitude, log scale, over phase), stacked time
//! histories, line spectra and log–log curves, rendered to SVG text or PNG bytes with the
//! embedded DejaVu Sans font so that no system font is needed.
//!
//! Colours: curves take [`COLORS`] (saturated hues); marker lines (antiresonances, tuning,
//! resonances, rotor harmonics) take their own greys and dash patterns ([`MarkerStyle`]), so
//! that no marker is ever the colour of a curve.

use std::sync::Once;

use crate::{Error, Result};
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::*;
use plotters::style::FontStyle;

pub use aris::report::{Marker, MarkerKind};

/// One curve.
pub struct Series<'a> {
    /// Legend label.
    pub label: String,
    /// Position in [`COLORS`]; `None` picks by the series' position.
    pub color_slot: Option<usize>,
    /// |H| per frequency.
    pub magnitude: &'a [f64],
    /// arg H per frequency, degrees.
    pub phase_deg: &'a [f64],
}

/// A frequency-response plot: amplitude over phase.
pub struct FrfPlot<'a> {
    /// Title.
    pub title: String,
    /// Amplitude axis label.
    pub magnitude_label: String,
    /// Frequency grid, Hz (at least two points).
    pub frequencies_hz: &'a [f64],
    /// Curves.
    pub series: Vec<Series<'a>>,
    /// Logarithmic frequency axis.
    pub log_x: bool,
    /// Vertical markers.
    pub markers: Vec<Marker>,
}

impl<'a> FrfPlot<'a> {
    /// The plot of a report's frequency-response figure.
    pub fn of(f: &'a aris::report::FrfFigure) -> Self {
        FrfPlot {
            title: f.title.clone(),
            magnitude_label: f.magnitude_label.clone(),
            frequencies_hz: &f.frequencies_hz,
            series: f
                .series
                .iter()
                .map(|s| Series {
                    label: s.label.clone(),
                    color_slot: s.color_slot,
                    magnitude: &s.magnitude,
                    phase_deg: &s.phase_deg,
                })
                .collect(),
            log_x: f.log_x,
            markers: f.markers.clone(),
        }
    }

    /// The colour of series `k`.
    pub fn series_color(&self, k: usize) -> RGBColor {
        curve_color(self.series[k].color_slot.unwrap_or(k))
    }
}

/// The curve colour of palette position `slot` (wrapping).
pub fn curve_color(slot: usize) -> RGBColor {
    COLORS[slot % COLORS.len()]
}

/// How a marker line is drawn: a grey (not a curve colour) and a dash pattern per kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MarkerStyle {
    /// Line colour.
    pub color: RGBColor,
    /// Dash length, px.
    pub dash: u32,
    /// Gap length, px.
    pub gap: u32,
}

/// Marker greys: every one is distinct from every [`COLORS`] entry.
pub const MARKER_COLORS: [RGBColor; 4] = [
    RGBColor(70, 70, 70),
    RGBColor(110, 110, 110),
    RGBColor(150, 150, 150),
    RGBColor(185, 185, 185),
];

impl MarkerStyle {
    /// The style of a marker kind: antiresonance dark grey, long dashes; tuning dark grey,
    /// dash-gap; resonance mid grey, short dashes; rotor harmonic light grey, dots.
    pub fn of(kind: MarkerKind) -> Self {
        let (color, dash, gap) = match kind {
            MarkerKind::Antiresonance => (MARKER_COLORS[0], 12, 4),
            MarkerKind::Tuning => (MARKER_COLORS[1], 8, 6),
            MarkerKind::Resonance => (MARKER_COLORS[2], 5, 4),
            MarkerKind::Harmonic => (MARKER_COLORS[3], 2, 4),
        };
        MarkerStyle { color, dash, gap }
    }

    /// What the caption calls it, e.g. "dark grey, long dashes".
    pub fn describe(kind: MarkerKind) -> &'static str {
        match kind {
            MarkerKind::Antiresonance => "dark grey, long dashes",
            MarkerKind::Tuning => "dark grey, dashes",
            MarkerKind::Resonance => "grey, short dashes",
            MarkerKind::Harmonic => "light grey, dots",
        }
    }
}

/// Antiresonance and tuning markers are drawn last, on top of a rotor harmonic that falls on
/// them.
fn on_top(kind: MarkerKind) -> bool {
    matches!(kind, MarkerKind::Antiresonance | MarkerKind::Tuning)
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

/// The curve palette.
pub const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(30, 30, 30),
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

/// Something that can be drawn on any plotters backend.
pub trait Figure {
    /// Size in pixels.
    fn size(&self) -> (u32, u32) {
        (1100, 760)
    }
    /// Draws the figure.
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()>
    where
        DB::ErrorType: 'static;
}

impl Figure for FrfPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        draw(root, self)
    }
}

/// Renders a figure to an SVG document.
pub fn to_svg<F: Figure>(fig: &F) -> Result<String> {
    register_font();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, fig.size()).into_drawing_area();
        fig.draw(&root)?;
        root.present()
            .map_err(|e| Error::Render(format!("cannot render the plot: {e}")))?;
    }
    Ok(svg)
}

/// Renders a figure to PNG bytes.
pub fn to_png<F: Figure>(fig: &F) -> Result<Vec<u8>> {
    use image::ImageEncoder as _;
    register_font();
    let (w, h) = fig.size();
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        fig.draw(&root)?;
        root.present()
            .map_err(|e| Error::Render(format!("cannot render the plot: {e}")))?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&rgb, w, h, image::ColorType::Rgb8)
        .map_err(|e| Error::Render(format!("cannot encode the plot as PNG: {e}")))?;
    Ok(png)
}

/// Renders a figure for a file name ending in `.svg` or `.png` (any case).
pub fn render_for(fig: &impl Figure, file_name: &str) -> Result<Vec<u8>> {
    let ext = file_name
        .rsplit_once('.')
        .map(|(_, e)| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "svg" => Ok(to_svg(fig)?.into_bytes()),
        "png" => to_png(fig),
        _ => Err(Error::Render(format!(
            "cannot plot to {file_name}: the file name must end in .svg or .png"
        ))),
    }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    p: &FrfPlot,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| {
        Error::Render(format!("cannot render the plot: {e:?}"))
    };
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
        let c = p.series_color(k);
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
    let mut seen: Vec<MarkerKind> = Vec::new();
    let mut order: Vec<&Marker> = p.markers.iter().collect();
    order.sort_by_key(|m| on_top(m.kind));
    for m in order {
        let st = MarkerStyle::of(m.kind);
        let c = st.color;
        let series = amp.draw_series(DashedLineSeries::new(
            vec![(m.frequency_hz, ylo), (m.frequency_hz, yhi)],
            st.dash,
            st.gap,
            c.stroke_width(2),
        ))?;
        if !seen.contains(&m.kind) {
            seen.push(m.kind);
            series.label(m.label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(2))
            });
        }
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
    for k in 0..p.series.len() {
        let (s, c) = (&p.series[k], p.series_color(k));
        ph.draw_series(LineSeries::new(
            p.frequencies_hz
                .iter()
                .cloned()
                .zip(s.phase_deg.iter().cloned()),
            c.stroke_width(2),
        ))?;
    }
    let mut order: Vec<&Marker> = p.markers.iter().collect();
    order.sort_by_key(|m| on_top(m.kind));
    for m in order {
        let st = MarkerStyle::of(m.kind);
        ph.draw_series(DashedLineSeries::new(
            vec![(m.frequency_hz, plo), (m.frequency_hz, phi)],
            st.dash,
            st.gap,
            st.color.stroke_width(2),
        ))?;
    }
    Ok(())
}

/// Stacked time histories, one panel per channel (the paper's Figs. 12 and 13).
pub struct TimePlot<'a> {
    /// Title.
    pub title: String,
    /// Sample times, s.
    pub t: &'a [f64],
    /// (label with unit, samples)
    pub channels: Vec<(String, &'a [f64])>,
}

impl<'a> TimePlot<'a> {
    /// One panel per channel of a report's time figure, labelled `name / unit`.
    pub fn of(f: &'a aris::report::TimeFigure) -> Self {
        Self {
            title: f.title.clone(),
            t: &f.t,
            channels: f
                .channels
                .iter()
                .map(|d| (format!("{} / {}", d.name, d.unit), d.samples.as_slice()))
                .collect(),
        }
    }
}

impl Figure for TimePlot<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 130 * self.channels.len().max(1) as u32 + 110)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| {
            Error::Render(format!("cannot render the plot: {e:?}"))
        };
        root.fill(&WHITE).map_err(err)?;
        let root = root
            .titled(
                &self.title,
                ("sans-serif", 22).into_font().style(FontStyle::Bold),
            )
            .map_err(err)?;
        let n = self.channels.len().max(1);
        let h = root.dim_in_pixel().1;
        let bottom_axis = 50u32;
        let panel = (h.saturating_sub(bottom_axis)) / n as u32;
        let mut rest = root.clone();
        let (t0, t1) = (self.t[0], *self.t.last().expect("samples"));
        for (k, (label, y)) in self.channels.iter().enumerate() {
            let last = k + 1 == n;
            let area = if last {
                rest.clone()
            } else {
                let (area, next) = rest.split_vertically(panel);
                rest = next;
                area
            };
            let ymax = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let ymax = if ymax > 0.0 { ymax * 1.15 } else { 1.0 };
            let c = COLORS[k % COLORS.len()];
            let mut ch = ChartBuilder::on(&area)
                .margin_left(12)
                .margin_right(40)
                .margin_top(6)
                .x_label_area_size(if last { bottom_axis } else { 0 })
                .y_label_area_size(110)
                .build_cartesian_2d(t0..t1, -ymax..ymax)
                .map_err(err)?;
            let mut mesh = ch.configure_mesh();
            mesh.y_desc(label.as_str())
                .y_labels(3)
                .y_label_formatter(&|v| fmt_num(*v))
                .x_label_formatter(&|v| fmt_num(*v))
                .label_style(("sans-serif", 15).into_font())
                .axis_desc_style(("sans-serif", 15).into_font())
                .light_line_style(RGBColor(240, 240, 240))
                .bold_line_style(RGBColor(215, 215, 215));
            if last {
                mesh.x_desc("time / s");
            }
            mesh.draw().map_err(err)?;
            ch.draw_series(LineSeries::new(
                self.t.iter().cloned().zip(y.iter().cloned()),
                c.stroke_width(1),
            ))
            .map_err(err)?;
        }
        Ok(())
    }
}

/// Line spectra in and out (the paper's Fig. 3): amplitude per rotor harmonic, log scale.
pub struct SpectrumPlot<'a>(pub &'a aris::report::SpectrumFigure);

impl Figure for SpectrumPlot<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| {
            Error::Render(format!("cannot render the plot: {e:?}"))
        };
        root.fill(&WHITE).map_err(err)?;
        let vals: Vec<f64> = self
            .0
            .series
            .iter()
            .flat_map(|(_, s)| s.iter().map(|p| p.1))
            .filter(|v| *v > 0.0 && v.is_finite())
            .collect();
        let vmax = vals.iter().cloned().fold(f64::MIN_POSITIVE, f64::max);
        let vmin = vals.iter().cloned().fold(vmax, f64::min).max(vmax * 1e-6);
        let (lo, hi) = (vmin / 3.0, vmax * 3.0);
        let mut ch = ChartBuilder::on(root)
            .caption(
                &self.0.title,
                ("sans-serif", 22).into_font().style(FontStyle::Bold),
            )
            .margin(12)
            .margin_right(40)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(0.0..self.0.x_max_hz, (lo..hi).log_scale())
            .map_err(err)?;
        ch.configure_mesh()
            .x_desc("frequency / Hz")
            .y_desc(self.0.y_label.as_str())
            .x_label_formatter(&|v| fmt_num(*v))
            .y_label_formatter(&|v| fmt_num(*v))
            .label_style(("sans-serif", 16).into_font())
            .axis_desc_style(("sans-serif", 16).into_font())
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(210, 210, 210))
            .draw()
            .map_err(err)?;
        let ns = self.0.series.len().max(1) as f64;
        for (k, (label, pts)) in self.0.series.iter().enumerate() {
            let c = COLORS[k % COLORS.len()];
            // Side-by-side stems, offset by a fraction of the axis so both remain visible.
            let off = (k as f64 - (ns - 1.0) / 2.0) * self.0.x_max_hz * 0.006;
            ch.draw_series(pts.iter().map(|&(f, a)| {
                PathElement::new(
                    vec![(f + off, lo), (f + off, a.clamp(lo, hi))],
                    c.stroke_width(5),
                )
            }))
            .map_err(err)?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(5)));
            ch.draw_series(
                pts.iter()
                    .map(|&(f, a)| Circle::new((f + off, a.clamp(lo, hi)), 4, c.filled())),
            )
            .map_err(err)?;
        }
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 16).into_font())
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
        Ok(())
    }
}

/// Curves on log–log axes (e.g. a residual over a stiffness).
pub struct CurvePlot<'a>(pub &'a aris::report::CurveFigure);

impl Figure for CurvePlot<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| {
            Error::Render(format!("cannot render the plot: {e:?}"))
        };
        root.fill(&WHITE).map_err(err)?;
        let pts: Vec<(f64, f64)> = self
            .0
            .series
            .iter()
            .flat_map(|(_, s)| s.iter().cloned())
            .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
            .collect();
        let (x0, x1) = pts.iter().fold((f64::INFINITY, 0.0_f64), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
        let ymax = pts.iter().fold(f64::MIN_POSITIVE, |a, p| a.max(p.1));
        let ymin = pts.iter().fold(ymax, |a, p| a.min(p.1)).max(ymax * 1e-9);
        let mut ch = ChartBuilder::on(root)
            .caption(
                &self.0.title,
                ("sans-serif", 20).into_font().style(FontStyle::Bold),
            )
            .margin(12)
            .margin_right(40)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d((x0..x1).log_scale(), (ymin / 2.0..ymax * 2.0).log_scale())
            .map_err(err)?;
        ch.configure_mesh()
            .x_desc(self.0.x_label.as_str())
            .y_desc(self.0.y_label.as_str())
            .x_label_formatter(&|v| fmt_num(*v))
            .y_label_formatter(&|v| fmt_num(*v))
            .label_style(("sans-serif", 16).into_font())
            .axis_desc_style(("sans-serif", 16).into_font())
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(210, 210, 210))
            .draw()
            .map_err(err)?;
        for (k, (label, s)) in self.0.series.iter().enumerate() {
            let c = COLORS[k % COLORS.len()];
            ch.draw_series(LineSeries::new(
                s.iter()
                    .cloned()
                    .filter(|p| p.1 > 0.0)
                    .map(|(x, y)| (x, y.max(ymin / 2.0))),
                c.stroke_width(2),
            ))
            .map_err(err)?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(2)));
        }
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 15).into_font())
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(err)?;
        Ok(())
    }
}
