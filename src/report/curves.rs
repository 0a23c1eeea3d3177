//! Quantities over time: one line with markers per series (a subject, a component), dashed or
//! dotted for references such as the truth, with a legend that shows each line's pattern.

use super::{render, text};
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
    /// Its line pattern.
    pub dash: Dash,
}

/// The pattern of a [`Curve`]'s line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dash {
    /// A solid line (a measured series).
    Solid,
    /// Long dashes (a reference such as the truth).
    Dashed,
    /// Short dashes (a second reference, drawn over the first where they coincide).
    Dotted,
}

impl Dash {
    /// Dash and gap lengths in pixels, `None` for a solid line.
    fn lengths(self) -> Option<(u32, u32)> {
        match self {
            Dash::Solid => None,
            Dash::Dashed => Some((9, 5)),
            Dash::Dotted => Some((3, 4)),
        }
    }
}

/// The dashes of a legend sample 24 pixels long with pattern `dash`, as `(start, end)` pixel
/// offsets: at most four, repeated to four (a repeated dash draws the same pixels).
fn legend_dashes(dash: Dash) -> [(i32, i32); 4] {
    let (on, off) = dash
        .lengths()
        .map_or((24, 0), |(a, b)| (a as i32, b as i32));
    let mut out = [(0, on.min(24)); 4];
    let mut at = 0;
    for d in out.iter_mut() {
        if at < 24 {
            *d = (at, (at + on).min(24));
        } else {
            *d = (0, on.min(24));
        }
        at += on + off;
    }
    out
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
            .caption(title, text(20))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0 - xpad..x1 + xpad, 0.0..y1 * 1.1 + 1e-9)?;
        c.configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(text(14))
            .axis_desc_style(text(16))
            .draw()?;
        for s in series {
            let style = s.style;
            let pts = s.points.clone();
            let legend = match s.dash.lengths() {
                Some((on, off)) => {
                    c.draw_series(DashedLineSeries::new(pts.clone(), on, off, style))?
                }
                None => c.draw_series(LineSeries::new(pts.clone(), style))?,
            };
            let dash = s.dash;
            legend.label(s.label.clone()).legend(move |(x, y)| {
                let d = legend_dashes(dash);
                let piece = |k: usize| PathElement::new(vec![(d[k].0, 0), (d[k].1, 0)], style);
                EmptyElement::at((x, y)) + piece(0) + piece(1) + piece(2) + piece(3)
            });
            c.draw_series(
                pts.into_iter()
                    .map(|p| Circle::new(p, 3, style.color.filled())),
            )?;
        }
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(text(14))
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        root.present()?;
        Ok(())
    })
}
