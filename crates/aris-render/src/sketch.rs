//! The 3-D sketch of a nodal system's arrangement (plotters' 3-D projection).

use aris::nalgebra::Vector3;
use aris::report::{ArrangementFigure, ArrangementLink};
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::plot::Figure;
use crate::{Error, Result};

/// A 3-D sketch of the arrangement: gearbox c.g. and hub, isolator lines, fuselage c.g. and
/// points (plotters' 3-D projection).
pub struct Sketch<'a>(pub &'a ArrangementFigure);

impl Figure for Sketch<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 700)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| {
            Error::Render(format!("cannot render the sketch: {e:?}"))
        };
        root.fill(&WHITE).map_err(err)?;
        let s = self.0;
        // Plotters' 3-D y axis is vertical: map (x, y, z) → (x, z, y).
        let p = |v: &Vector3<f64>| (v.x, v.z, v.y);
        let v = |a: &[f64; 3]| Vector3::new(a[0], a[1], a[2]);
        let (gcg, hub) = (v(&s.gearbox_cg), v(&s.hub));
        let mut all = vec![gcg, hub];
        if let Some(f) = &s.fuselage_cg {
            all.push(v(f));
        }
        for i in &s.isolators {
            all.push(v(&i.gearbox_point));
            all.push(v(&i.fuselage_point));
        }
        all.extend(s.points.iter().map(|q| v(&q.1)));
        let lo = all
            .iter()
            .fold(Vector3::repeat(f64::INFINITY), |a, v| a.inf(v));
        let hi = all
            .iter()
            .fold(Vector3::repeat(f64::NEG_INFINITY), |a, v| a.sup(v));
        let span = (hi - lo).max().max(0.5);
        let mid = (hi + lo) / 2.0;
        let r = |k: usize| (mid[k] - 0.6 * span)..(mid[k] + 0.6 * span);
        let mut ch = ChartBuilder::on(root)
            .caption(
                &s.title,
                ("sans-serif", 20).into_font().style(FontStyle::Bold),
            )
            .margin(10)
            .build_cartesian_3d(r(0), r(2), r(1))
            .map_err(err)?;
        ch.with_projection(|mut pb| {
            pb.yaw = 0.6;
            pb.pitch = 0.35;
            pb.scale = 0.85;
            pb.into_matrix()
        });
        ch.configure_axes()
            .light_grid_style(RGBColor(235, 235, 235))
            .label_style(("sans-serif", 13).into_font())
            .max_light_lines(3)
            .draw()
            .map_err(err)?;
        let blue = RGBColor(31, 119, 180);
        let red = RGBColor(214, 39, 40);
        let green = RGBColor(44, 160, 44);
        for i in &s.isolators {
            let color = match i.link {
                ArrangementLink::Hydraulic => blue,
                ArrangementLink::Mechanical => RGBColor(148, 103, 189),
                ArrangementLink::Strut => RGBColor(120, 120, 120),
            };
            let (gp, fp) = (v(&i.gearbox_point), v(&i.fuselage_point));
            ch.draw_series(LineSeries::new(vec![p(&gp), p(&fp)], color.stroke_width(4)))
                .map_err(err)?;
            ch.draw_series(std::iter::once(Text::new(
                i.name.clone(),
                p(&((gp + fp) / 2.0)),
                ("sans-serif", 13).into_font(),
            )))
            .map_err(err)?;
            // The gearbox attachment tied to the gearbox c.g.
            ch.draw_series(LineSeries::new(
                vec![p(&gp), p(&gcg)],
                RGBColor(200, 200, 200).stroke_width(1),
            ))
            .map_err(err)?;
        }
        ch.draw_series(LineSeries::new(vec![p(&gcg), p(&hub)], red.stroke_width(3)))
            .map_err(err)?;
        let marks: Vec<(String, Vector3<f64>, RGBColor)> = {
            let mut m = vec![
                ("gearbox c.g.".to_string(), gcg, red),
                ("hub".to_string(), hub, red),
            ];
            if let Some(f) = &s.fuselage_cg {
                m.push(("fuselage c.g.".into(), v(f), green));
            }
            m.extend(s.points.iter().map(|q| (q.0.clone(), v(&q.1), green)));
            m
        };
        for (name, pos, c) in marks {
            ch.draw_series(std::iter::once(Circle::new(p(&pos), 6, c.filled())))
                .map_err(err)?;
            ch.draw_series(std::iter::once(Text::new(
                name,
                p(&pos),
                ("sans-serif", 14).into_font(),
            )))
            .map_err(err)?;
        }
        Ok(())
    }
}
