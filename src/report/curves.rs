//! Quantities over time: one line with markers per series (a subject, a component), dashed for
//! references such as the truth, with a legend.

use super::{render, FONT};
use crate::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// One series of a [`curves`] plot.
#[derive(Clone)]
pub struct Curve {
    /// Its legend entry.
    pub label: String,
    /// `(x, y)` points, in x order.
    pub points: Vec<(f64, f64)>,
    /// Colour and width.
    pub style: ShapeStyle,
    /// Drawn dashed (a reference).
    pub dashed: bool,
}

/// Draws every curve on one axis with a title, axis labels (with units) and a legend.
pub fn curves(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Curve],
) -> Result<()> {
    let all = || series.iter().flat_map(|c| c.points.iter());
    if all().next().is_none() || all().any(|p| !(p.0.is_finite() && p.1.is_finite())) {
        return Err(Error::BadInput(format!(
            "{}: nothing finite to plot",
            path.display()
        )));
    }
    let (x0, x1) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    let y1 = all().fold(0.0f64, |a, p| a.max(p.1));
    let xpad = ((x1 - x0) * 0.05).max(0.5);
    render(path, (900, 560), |root| {
        root.fill(&WHITE)?;
        let mut c = ChartBuilder::on(&root)
            .caption(title, (FONT, 20))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0 - xpad..x1 + xpad, 0.0..y1 * 1.1 + 1e-9)?;
        c.configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 15))
            .draw()?;
        for s in series {
            let style = s.style;
            let pts = s.points.clone();
            let legend = if s.dashed {
                c.draw_series(DashedLineSeries::new(pts.clone(), 8, 5, style))?
            } else {
                c.draw_series(LineSeries::new(pts.clone(), style))?
            };
            let dashes = if s.dashed {
                vec![0, 8, 13, 22]
            } else {
                vec![0, 22]
            };
            legend.label(s.label.clone()).legend(move |(x, y)| {
                PathElement::new(dashes.iter().map(|d| (x + d, y)).collect::<Vec<_>>(), style)
            });
            c.draw_series(
                pts.into_iter()
                    .map(|p| Circle::new(p, 3, style.color.filled())),
            )?;
        }
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 13))
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        root.present()?;
        Ok(())
    })
}
