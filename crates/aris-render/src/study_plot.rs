//! Plots of a study: metrics over a swept parameter, one panel per metric, stacked (one curve
//! per value of a second parameter).

use std::path::Path;

use crate::{Error, Result};
use aris::study::SweepResult;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::plot::{Figure, COLORS};

/// A labelled curve.
pub type Curve = (String, Vec<(f64, f64)>);

/// Panels of (x, y) curves sharing an x axis.
pub struct StackPlot {
    pub title: String,
    pub x_label: String,
    /// Per panel: its y label and its curves (label, points).
    pub panels: Vec<(String, Vec<Curve>)>,
}

impl StackPlot {
    /// The metrics of a sweep over its first parameter.
    pub fn of_sweep(file: &Path, r: &SweepResult) -> Self {
        let inner = r.axis_values.get(1).map_or(1, |v| v.len());
        let panels = r
            .metrics
            .iter()
            .zip(&r.metric_units)
            .enumerate()
            .map(|(m, (name, unit))| {
                let curves = (0..inner)
                    .map(|j| {
                        let label = match (r.parameters.get(1), r.axis_values.get(1)) {
                            (Some(p), Some(v)) => format!("{p} = {}", v[j]),
                            _ => name.clone(),
                        };
                        let pts = r
                            .rows
                            .iter()
                            .skip(j)
                            .step_by(inner)
                            .filter_map(|row| {
                                row.metrics.as_ref().ok().map(|v| (row.parameters[0], v[m]))
                            })
                            .collect();
                        (label, pts)
                    })
                    .collect();
                (format!("{name} / {unit}"), curves)
            })
            .collect();
        Self {
            title: format!("sweep of {}", file.display()),
            x_label: format!("{} / {}", r.parameters[0], r.parameter_units[0]),
            panels,
        }
    }
}

/// Whether a parameter's values are logarithmically spaced (a sweep's `Spacing::Log`): at
/// least three positive values in one direction whose successive ratios agree to 1e-9 and
/// differ from 1. Such an axis is drawn on a log scale.
pub fn log_spaced(v: &[f64]) -> bool {
    if v.len() < 3 || v.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
        return false;
    }
    let r0 = v[1] / v[0];
    (r0 - 1.0).abs() > 1e-6
        && v.windows(2)
            .all(|w| ((w[1] / w[0]) / r0 - 1.0).abs() <= 1e-9)
}

/// An axis on a linear or a log scale: values are drawn at `to(v)` (log10 on a log scale)
/// and tick labels show the value again, so one chart type serves both.
#[derive(Clone, Copy)]
struct Scale {
    log: bool,
}

impl Scale {
    fn of(values: &[f64]) -> Self {
        Self {
            log: log_spaced(values),
        }
    }
    fn to(self, v: f64) -> f64 {
        if self.log {
            v.log10()
        } else {
            v
        }
    }
    fn label(self, v: f64) -> String {
        fmt(if self.log { 10f64.powf(v) } else { v })
    }
    fn desc(self, d: &str) -> String {
        if self.log {
            format!("{d} (log scale)")
        } else {
            d.to_string()
        }
    }
}

/// The distinct x values of a panel's curves, ascending.
fn distinct_x(curves: &[Curve]) -> Vec<f64> {
    let mut x: Vec<f64> = curves
        .iter()
        .flat_map(|c| c.1.iter().map(|p| p.0))
        .collect();
    x.sort_by(f64::total_cmp);
    x.dedup();
    x
}

fn fmt(v: f64) -> String {
    let a = v.abs();
    if a < 1e-12 {
        return "0".into();
    }
    if v == 0.0 || (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.2e}")
    }
}

impl Figure for StackPlot {
    fn size(&self) -> (u32, u32) {
        (1000, 80 + 300 * self.panels.len().max(1) as u32)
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
                ("sans-serif", 20).into_font().style(FontStyle::Bold),
            )
            .map_err(err)?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        for ((ylabel, curves), area) in self.panels.iter().zip(areas) {
            let sx = Scale::of(&distinct_x(curves));
            let curves: Vec<Curve> = curves
                .iter()
                .map(|(l, p)| (l.clone(), p.iter().map(|&(x, y)| (sx.to(x), y)).collect()))
                .collect();
            let pts: Vec<(f64, f64)> = curves.iter().flat_map(|c| c.1.iter().copied()).collect();
            let (mut x0, mut x1, mut y0, mut y1) = pts.iter().fold(
                (
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                ),
                |(a, b, c, d), p| (a.min(p.0), b.max(p.0), c.min(p.1), d.max(p.1)),
            );
            if !(x0.is_finite() && x1.is_finite()) {
                (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
            }
            if x1 <= x0 {
                x1 = x0 + 1.0;
            }
            let pad = ((y1 - y0) * 0.05).max(1e-12 * y1.abs().max(1e-300));
            let mut ch = ChartBuilder::on(&area)
                .margin(10)
                .margin_right(40)
                .x_label_area_size(45)
                .y_label_area_size(100)
                .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
                .map_err(err)?;
            let x_desc = sx.desc(&self.x_label);
            ch.configure_mesh()
                .x_desc(x_desc.as_str())
                .y_desc(ylabel.as_str())
                .x_label_formatter(&|v| sx.label(*v))
                .y_label_formatter(&|v| fmt(*v))
                .label_style(("sans-serif", 14).into_font())
                .axis_desc_style(("sans-serif", 15).into_font())
                .light_line_style(RGBColor(240, 240, 240))
                .bold_line_style(RGBColor(210, 210, 210))
                .draw()
                .map_err(err)?;
            for (k, (label, s)) in curves.iter().enumerate() {
                let c = COLORS[k % COLORS.len()];
                ch.draw_series(LineSeries::new(s.iter().copied(), c.stroke_width(2)))
                    .map_err(err)?
                    .label(label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(2))
                    });
            }
            ch.configure_series_labels()
                .background_style(WHITE.mix(0.9))
                .border_style(RGBColor(180, 180, 180))
                .label_font(("sans-serif", 14).into_font())
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(err)?;
        }
        Ok(())
    }
}

/// Horizontal bars, one panel per metric, largest |value| on top (a tornado plot).
pub struct TornadoPlot {
    pub title: String,
    /// Per panel: its x label and its bars (label, value).
    pub panels: Vec<(String, Vec<(String, f64)>)>,
}

impl Figure for TornadoPlot {
    fn size(&self) -> (u32, u32) {
        let bars: usize = self.panels.iter().map(|p| p.1.len().max(1)).sum();
        (
            1000,
            80 + 90 * self.panels.len().max(1) as u32 + 28 * bars as u32,
        )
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
                ("sans-serif", 20).into_font().style(FontStyle::Bold),
            )
            .map_err(err)?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        for ((xlabel, bars), area) in self.panels.iter().zip(areas) {
            let m = bars.iter().fold(1e-12_f64, |a, b| a.max(b.1.abs())) * 1.1;
            let n = bars.len().max(1);
            let mut ch = ChartBuilder::on(&area)
                .margin(10)
                .margin_right(40)
                .x_label_area_size(45)
                .y_label_area_size(260)
                .build_cartesian_2d(-m..m, -0.5..(n as f64 - 0.5))
                .map_err(err)?;
            let labels: Vec<String> = bars.iter().map(|b| b.0.clone()).collect();
            ch.configure_mesh()
                .x_desc(xlabel.as_str())
                .x_label_formatter(&|v| fmt(*v))
                // Bar k sits at y = n − 1 − k; label only the integer ticks.
                .y_label_formatter(&|v| {
                    let i = v.round();
                    if (v - i).abs() > 1e-9 || i < 0.0 || i as usize >= labels.len() {
                        return String::new();
                    }
                    labels[labels.len() - 1 - i as usize].clone()
                })
                .y_labels(n + 1)
                .label_style(("sans-serif", 14).into_font())
                .axis_desc_style(("sans-serif", 15).into_font())
                .light_line_style(RGBColor(240, 240, 240))
                .bold_line_style(RGBColor(210, 210, 210))
                .draw()
                .map_err(err)?;
            ch.draw_series(bars.iter().enumerate().map(|(k, (_, v))| {
                let y = (n - 1 - k) as f64;
                let c = if *v >= 0.0 { COLORS[0] } else { COLORS[1] };
                let (a, b) = if *v >= 0.0 { (0.0, *v) } else { (*v, 0.0) };
                Rectangle::new([(a, y - 0.35), (b, y + 0.35)], c.mix(0.8).filled())
            }))
            .map_err(err)?;
        }
        Ok(())
    }
}

/// A line segment in the plane of a two-parameter sweep.
pub type Segment = ((f64, f64), (f64, f64));

/// The level line `z = level` of a field sampled on a grid (marching squares, linear
/// interpolation along the cell edges). `z[i][j]` is the value at `(x[i], y[j])`; a cell with a
/// corner that could not be evaluated (`None`) is skipped. A saddle cell (corners alternating
/// about the level) is resolved by the mean of its corners. A corner exactly at the level
/// counts as above it, so the line is drawn once where the field touches the level.
pub fn level_line(x: &[f64], y: &[f64], z: &[Vec<Option<f64>>], level: f64) -> Vec<Segment> {
    let mut out = Vec::new();
    for i in 0..x.len().saturating_sub(1) {
        for j in 0..y.len().saturating_sub(1) {
            let c = [
                (x[i], y[j], z[i][j]),
                (x[i + 1], y[j], z[i + 1][j]),
                (x[i + 1], y[j + 1], z[i + 1][j + 1]),
                (x[i], y[j + 1], z[i][j + 1]),
            ];
            let Some(v) = c
                .iter()
                .map(|p| p.2.filter(|v| v.is_finite()))
                .collect::<Option<Vec<f64>>>()
            else {
                continue;
            };
            let above: Vec<bool> = v.iter().map(|&v| v >= level).collect();
            // Crossings on the edges bottom (0→1), right (1→2), top (2→3), left (3→0).
            let cross: Vec<Option<(f64, f64)>> = (0..4)
                .map(|e| {
                    let (a, b) = (e, (e + 1) % 4);
                    (above[a] != above[b]).then(|| {
                        let t = (level - v[a]) / (v[b] - v[a]);
                        (
                            c[a].0 + t * (c[b].0 - c[a].0),
                            c[a].1 + t * (c[b].1 - c[a].1),
                        )
                    })
                })
                .collect();
            let pts: Vec<(usize, (f64, f64))> = cross
                .iter()
                .enumerate()
                .filter_map(|(e, p)| p.map(|p| (e, p)))
                .collect();
            match pts.len() {
                2 => out.push((pts[0].1, pts[1].1)),
                4 => {
                    let centre = v.iter().sum::<f64>() / 4.0 >= level;
                    let p = |e: usize| cross[e].unwrap_or_default();
                    if centre == above[0] {
                        // Corners 0 and 2 join through the centre: cut off corners 1 and 3.
                        out.push((p(0), p(1)));
                        out.push((p(2), p(3)));
                    } else {
                        out.push((p(3), p(0)));
                        out.push((p(1), p(2)));
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// A colour on a perceptually ordered blue–green–yellow scale (viridis anchors), `t` in [0, 1].
fn colour(t: f64) -> RGBColor {
    const A: [(u8, u8, u8); 5] = [
        (68, 1, 84),
        (59, 82, 139),
        (33, 145, 140),
        (94, 201, 98),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * (A.len() - 1) as f64;
    let k = (s.floor() as usize).min(A.len() - 2);
    let f = s - k as f64;
    let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    RGBColor(
        mix(A[k].0, A[k + 1].0),
        mix(A[k].1, A[k + 1].1),
        mix(A[k].2, A[k + 1].2),
    )
}

/// Cell edges around grid values: midpoints between neighbours, half a step beyond the ends.
fn edges(v: &[f64]) -> Vec<f64> {
    let n = v.len();
    if n == 1 {
        let h = (v[0].abs() * 0.05).max(1e-12);
        return vec![v[0] - h, v[0] + h];
    }
    let mut e = vec![v[0] - (v[1] - v[0]) / 2.0];
    e.extend(v.windows(2).map(|w| (w[0] + w[1]) / 2.0));
    e.push(v[n - 1] + (v[n - 1] - v[n - 2]) / 2.0);
    e
}

/// One panel of a heat map: a metric over the grid, and its requirement's level line.
pub struct HeatPanel {
    /// `metric / unit`.
    pub label: String,
    /// `z[i][j]` at `(x[i], y[j])`; `None` where the design could not be evaluated.
    pub z: Vec<Vec<Option<f64>>>,
    /// The requirement (its text and limit), if the study file has one on this metric.
    pub requirement: Option<(String, f64)>,
}

/// A two-parameter sweep as colour-mapped grids (one panel per metric) with colour bars.
pub struct HeatMap {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub panels: Vec<HeatPanel>,
}

impl HeatMap {
    /// The metrics of a two-parameter sweep; `requirements` are (metric name, text, limit).
    pub fn of_sweep(file: &Path, r: &SweepResult, requirements: &[(String, String, f64)]) -> Self {
        let (x, y) = (r.axis_values[0].clone(), r.axis_values[1].clone());
        let panels = r
            .metrics
            .iter()
            .zip(&r.metric_units)
            .enumerate()
            .map(|(m, (name, unit))| HeatPanel {
                label: format!("{name} / {unit}"),
                z: (0..x.len())
                    .map(|i| {
                        (0..y.len())
                            .map(|j| {
                                r.rows
                                    .get(i * y.len() + j)
                                    .and_then(|row| row.metrics.as_ref().ok())
                                    .map(|v| v[m])
                            })
                            .collect()
                    })
                    .collect(),
                requirement: requirements
                    .iter()
                    .find(|q| &q.0 == name)
                    .map(|q| (q.1.clone(), q.2)),
            })
            .collect();
        Self {
            title: format!("sweep of {}", file.display()),
            x_label: format!("{} / {}", r.parameters[0], r.parameter_units[0]),
            y_label: format!("{} / {}", r.parameters[1], r.parameter_units[1]),
            x,
            y,
            panels,
        }
    }
}

impl Figure for HeatMap {
    fn size(&self) -> (u32, u32) {
        (1000, 80 + 520 * self.panels.len().max(1) as u32)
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
                ("sans-serif", 20).into_font().style(FontStyle::Bold),
            )
            .map_err(err)?;
        let (sx, sy) = (Scale::of(&self.x), Scale::of(&self.y));
        let gx: Vec<f64> = self.x.iter().map(|&v| sx.to(v)).collect();
        let gy: Vec<f64> = self.y.iter().map(|&v| sy.to(v)).collect();
        let (x_desc, y_desc) = (sx.desc(&self.x_label), sy.desc(&self.y_label));
        // On a log axis the cell edges are geometric means of neighbours (midpoints in log10).
        let (ex, ey) = (edges(&gx), edges(&gy));
        let xr = ex[0].min(ex[ex.len() - 1])..ex[0].max(ex[ex.len() - 1]);
        let yr = ey[0].min(ey[ey.len() - 1])..ey[0].max(ey[ey.len() - 1]);
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        for (p, area) in self.panels.iter().zip(areas) {
            let vals: Vec<f64> = p.z.iter().flatten().flatten().copied().collect();
            let (mut lo, mut hi) = vals
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            if !(lo.is_finite() && hi.is_finite()) {
                (lo, hi) = (0.0, 1.0);
            }
            if hi <= lo {
                hi = lo + 1e-12 * lo.abs().max(1.0);
            }
            let t = |v: f64| (v - lo) / (hi - lo);
            let (left, right) = area.split_horizontally(830);
            let mut ch = ChartBuilder::on(&left)
                .margin(10)
                .x_label_area_size(45)
                .y_label_area_size(100)
                .caption(p.label.as_str(), ("sans-serif", 16).into_font())
                .build_cartesian_2d(xr.clone(), yr.clone())
                .map_err(err)?;
            ch.configure_mesh()
                .disable_mesh()
                .x_desc(x_desc.as_str())
                .y_desc(y_desc.as_str())
                .x_label_formatter(&|v| sx.label(*v))
                .y_label_formatter(&|v| sy.label(*v))
                .label_style(("sans-serif", 14).into_font())
                .axis_desc_style(("sans-serif", 15).into_font())
                .draw()
                .map_err(err)?;
            let cells = (0..self.x.len()).flat_map(|i| (0..self.y.len()).map(move |j| (i, j)));
            ch.draw_series(cells.map(|(i, j)| {
                let c = match p.z[i][j] {
                    Some(v) => colour(t(v)).filled(),
                    None => RGBColor(200, 200, 200).filled(),
                };
                Rectangle::new([(ex[i], ey[j]), (ex[i + 1], ey[j + 1])], c)
            }))
            .map_err(err)?;
            if let Some((text, level)) = &p.requirement {
                let segs = level_line(&gx, &gy, &p.z, *level);
                let style = BLACK.stroke_width(3);
                ch.draw_series(segs.iter().map(|s| PathElement::new(vec![s.0, s.1], style)))
                    .map_err(err)?
                    .label(format!("{text} (limit line)"))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 22, y)], BLACK.stroke_width(3))
                    });
                ch.configure_series_labels()
                    .background_style(WHITE.mix(0.9))
                    .border_style(RGBColor(180, 180, 180))
                    .label_font(("sans-serif", 14).into_font())
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()
                    .map_err(err)?;
            }
            // The colour bar.
            let mut cb = ChartBuilder::on(&right)
                .margin(10)
                .margin_top(40)
                .x_label_area_size(45)
                .y_label_area_size(80)
                .build_cartesian_2d(0.0..1.0, lo..hi)
                .map_err(err)?;
            cb.configure_mesh()
                .disable_mesh()
                .disable_x_axis()
                .y_label_formatter(&|v| fmt(*v))
                .label_style(("sans-serif", 13).into_font())
                .draw()
                .map_err(err)?;
            let n = 64;
            cb.draw_series((0..n).map(|k| {
                let a = lo + (hi - lo) * k as f64 / n as f64;
                let b = lo + (hi - lo) * (k + 1) as f64 / n as f64;
                Rectangle::new(
                    [(0.0, a), (1.0, b)],
                    colour((k as f64 + 0.5) / n as f64).filled(),
                )
            }))
            .map_err(err)?;
            if let Some((_, level)) = &p.requirement {
                if (lo..=hi).contains(level) {
                    cb.draw_series(std::iter::once(PathElement::new(
                        vec![(0.0, *level), (1.0, *level)],
                        BLACK.stroke_width(2),
                    )))
                    .map_err(err)?;
                }
            }
        }
        Ok(())
    }
}

/// A sweep's figure: stacked curves over one parameter, or heat maps over two.
pub enum SweepFigure {
    /// One parameter (or two, as a family of curves).
    Stack(StackPlot),
    /// Two parameters.
    Heat(HeatMap),
}

impl SweepFigure {
    /// The heat map for a two-parameter sweep with at least two values on each axis, else the
    /// stacked curves.
    pub fn of_sweep(file: &Path, r: &SweepResult, requirements: &[(String, String, f64)]) -> Self {
        if r.axis_values.len() == 2 && r.axis_values.iter().all(|v| v.len() >= 2) {
            Self::Heat(HeatMap::of_sweep(file, r, requirements))
        } else {
            Self::Stack(StackPlot::of_sweep(file, r))
        }
    }
}

impl Figure for SweepFigure {
    fn size(&self) -> (u32, u32) {
        match self {
            Self::Stack(s) => s.size(),
            Self::Heat(h) => h.size(),
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        match self {
            Self::Stack(s) => s.draw(root),
            Self::Heat(h) => h.draw(root),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(x, y) = x + y is linear, so the interpolated level line is exact: every end point lies
    /// on x + y = 1 (to rounding), and the pieces add up to the diagonal's length √2 of the unit
    /// square.
    #[test]
    fn log_axes_for_log_spaced_values_only() {
        use aris::study::Spacing;
        let log = Spacing::Log {
            from: 1e3,
            to: 1e7,
            points: 9,
        };
        let lin = Spacing::Linear {
            from: 1.0,
            to: 2.0,
            points: 9,
        };
        assert!(log_spaced(&log.values().unwrap()));
        assert!(!log_spaced(&lin.values().unwrap()));
        assert!(!log_spaced(&[1.0, 2.0]), "two points say nothing");
        assert!(!log_spaced(&[-1.0, -2.0, -4.0]));
        assert!(!log_spaced(&[3.0, 3.0, 3.0]));
        let s = Scale::of(&log.values().unwrap());
        assert!((s.to(1e5) - 5.0).abs() < 1e-15);
        assert_eq!(s.label(5.0), "1.00e5");
        assert!(s.desc("k").ends_with("(log scale)"));
    }

    #[test]
    fn level_line_of_a_plane() {
        let x = [0.0, 0.25, 0.5, 0.75, 1.0];
        let y = [0.0, 0.5, 1.0];
        let z: Vec<Vec<Option<f64>>> = x
            .iter()
            .map(|a| y.iter().map(|b| Some(a + b)).collect())
            .collect();
        let segs = level_line(&x, &y, &z, 1.0);
        assert!(!segs.is_empty());
        let mut len = 0.0;
        for (a, b) in &segs {
            assert!((a.0 + a.1 - 1.0).abs() < 1e-12, "{a:?}");
            assert!((b.0 + b.1 - 1.0).abs() < 1e-12, "{b:?}");
            len += ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
        }
        assert!((len - 2f64.sqrt()).abs() < 1e-12, "length {len}");
        // No line where the field does not reach the level; a missing corner skips its cell.
        assert!(level_line(&x, &y, &z, 5.0).is_empty());
        let mut holed = z.clone();
        holed[0][0] = None;
        assert!(level_line(&x, &y, &holed, 0.25).is_empty());
    }

    /// A saddle (corners alternating) gives two pieces, never a crossing pair.
    #[test]
    fn level_line_of_a_saddle() {
        let x = [0.0, 1.0];
        let y = [0.0, 1.0];
        let z = vec![vec![Some(1.0), Some(0.0)], vec![Some(0.0), Some(1.0)]];
        let segs = level_line(&x, &y, &z, 0.5);
        assert_eq!(segs.len(), 2);
    }
}
