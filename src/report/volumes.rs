//! The ventricles' size over time: one line per ventricle and their total from the tracked
//! mesh, the segmentation's total dotted and the truth's dashed.

use super::{Curve, Dash};
use crate::io::record::VolumeRow;
use crate::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// Colours of the ventricle lines, in order (then repeated).
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// One plotted line: label, points, style, pattern.
type Line = (String, Vec<(f64, f64)>, ShapeStyle, Dash);

/// The lines of [`volume_plot`]: each ventricle, the total, the segmentation's and the truth's
/// totals, scaled by `scale`.
fn volume_lines(rows: &[VolumeRow], scale: f64) -> Vec<Line> {
    let n = rows.iter().map(|r| r.ventricles.len()).max().unwrap_or(0);
    let mut lines: Vec<Line> = Vec::new();
    for k in 0..n {
        let pts = rows
            .iter()
            .filter_map(|r| r.ventricles.get(k).map(|v| (r.time, v * scale)))
            .collect();
        let style = PALETTE[k % PALETTE.len()].stroke_width(2);
        lines.push((format!("ventricle {}", k + 1), pts, style, Dash::Solid));
    }
    let total = rows.iter().map(|r| (r.time, r.total * scale)).collect();
    lines.push((
        "total, tracked mesh".into(),
        total,
        BLACK.stroke_width(3),
        Dash::Solid,
    ));
    let truth: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| r.truth.map(|t| (r.time, t * scale)))
        .collect();
    if !truth.is_empty() {
        lines.push((
            "total, truth".into(),
            truth,
            RED.stroke_width(2),
            Dash::Dashed,
        ));
    }
    // Dotted over the truth's dashes, so both show where they coincide.
    let seg = rows.iter().map(|r| (r.time, r.segmented * scale)).collect();
    lines.push((
        "total, segmentation".into(),
        seg,
        RGBColor(90, 90, 90).stroke_width(2),
        Dash::Dotted,
    ));
    lines
}

/// Draws the volume (3D, mL) or area (2D, mm^2) over time of every ventricle, their total,
/// the segmentation's total and the truth's when known.
pub fn volume_plot(path: &Path, title: &str, dim: usize, rows: &[VolumeRow]) -> Result<()> {
    if rows.is_empty() {
        return Err(Error::BadInput("no volume to plot".into()));
    }
    // 3D volumes in mL, 2D areas in mm^2.
    let (scale, unit, what) = if dim == 3 {
        (1e-3, "mL", "volume")
    } else {
        (1.0, "mm²", "area")
    };
    let curves: Vec<Curve> = volume_lines(rows, scale)
        .into_iter()
        .map(|(label, points, style, dash)| Curve {
            label,
            points: points.into_iter().filter(|p| p.1.is_finite()).collect(),
            style,
            dash,
        })
        .collect();
    let y = format!("ventricle {what} ({unit})");
    super::curves(path, title, "time (scan time units)", &y, &curves)
}
