//! Plots of a study: metrics over a swept parameter, one panel per metric, stacked (one curve
//! per value of a second parameter).

use std::path::Path;

use anyhow::{anyhow, Result};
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
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("cannot render the plot: {e:?}");
        root.fill(&WHITE).map_err(err)?;
        let root = root
            .titled(
                &self.title,
                ("sans-serif", 20).into_font().style(FontStyle::Bold),
            )
            .map_err(err)?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        for ((ylabel, curves), area) in self.panels.iter().zip(areas) {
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
            ch.configure_mesh()
                .x_desc(self.x_label.as_str())
                .y_desc(ylabel.as_str())
                .x_label_formatter(&|v| fmt(*v))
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
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("cannot render the plot: {e:?}");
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
