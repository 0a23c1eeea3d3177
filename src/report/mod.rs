//! Figures of the paper's kinds, as PNG: quality histograms per step (Fig. 4/10/12/18),
//! boundary movement arrows and distance per vertex index (Fig. 5/13/19), the mesh at every scan
//! time (Fig. 3/9/17; in 3D three orthogonal cuts over the scan) and the tracked boundary over
//! each scan. Drawn with plotters into a pixel buffer, with the DejaVu Sans font embedded so that
//! a fresh machine needs no system fonts.
//!
//! # Orientation
//! The letters at the sides of the mesh and scan figures name the patient's directions of the
//! scan's world: RAS+ (NIfTI, and PNG/TIFF/VTK image data, which carry no anatomy and whose world
//! is x to the right, y up) has +x toward the patient's right (R), +y anterior (A) and +z
//! superior (S); a DICOM scan's LPS world has +x left (L) and +y posterior (P). Axes are drawn
//! with world coordinates increasing to the right and upward, so an axial RAS+ figure is seen
//! from above (the patient's right on the right, anterior at the top): the neurological
//! convention. A 2D scan is taken as an axial slice (x, y).

mod curves;
mod cuts;
pub mod profile;
mod slices;
pub use curves::{curves, Curve, Dash};
pub use cuts::{cut_mesh, cut_surface, CutPolygon, Plane};
pub use slices::{boundary_cuts_figure, cut_centre, mesh_cuts_figure};

use crate::geometry::{Mesh, Point};
use crate::image::Volume;
use crate::io::{write_atomic, WorldFrame};
use crate::quality::HISTOGRAM_EDGES;
use crate::{Error, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use std::sync::Once;

mod volumes;
pub use volumes::volume_plot;

const FONT: &str = "sans-serif";

/// World axis names, in order.
const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

/// A drawing area of a figure.
type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// A chart with world axes in mm.
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A scan as the figures draw it: its image and the anatomical frame of its world.
#[derive(Debug, Clone, Copy)]
pub struct ScanView<'a> {
    /// The image (world geometry in mm).
    pub image: &'a Volume,
    /// Which patient directions its world axes point to.
    pub frame: WorldFrame,
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is a valid TrueType file; a failure only loses the text.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// The figures' text at `px` pixels, rounded up to an even size. Plotters 0.3.7 (ab_glyph)
/// places each glyph's bitmap at `(size / 2 + glyph top) as i32` below the text origin, which
/// truncates toward zero: at an odd size the half pixel goes down for a glyph taller than half
/// the size (digits) and up for a short one (a period, a comma), so the decimal point sat one
/// pixel above the baseline and read as a middle dot. At an even size the sum is an integer and
/// every glyph shares one baseline. The font is registered first: a style made before that
/// would hold no font and draw nothing.
fn text(px: u32) -> TextStyle<'static> {
    register_font();
    TextStyle::from((FONT, f64::from(px + px % 2)))
}

/// The patient directions at the negative and positive ends of world axis `axis` in `frame`.
pub fn axis_letters(frame: WorldFrame, axis: usize) -> (&'static str, &'static str) {
    match (frame, axis) {
        (WorldFrame::Ras, 0) => ("L", "R"),
        (WorldFrame::Lps, 0) => ("R", "L"),
        (WorldFrame::Ras, 1) => ("P", "A"),
        (WorldFrame::Lps, 1) => ("A", "P"),
        _ => ("I", "S"),
    }
}

/// The orientation letters at the middle of each side of `chart`, whose horizontal axis is
/// world axis `u` and vertical axis `v` (see the module's orientation section).
fn orientation_labels(
    chart: &mut Chart<'_, '_>,
    frame: WorldFrame,
    (u, v): (usize, usize),
) -> DrawResult {
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let (dx, dy) = (0.04 * (xr.end - xr.start), 0.04 * (yr.end - yr.start));
    let (xm, ym) = (0.5 * (xr.start + xr.end), 0.5 * (yr.start + yr.end));
    let ((left, right), (bottom, top)) = (axis_letters(frame, u), axis_letters(frame, v));
    let spots = [
        (left, (xr.start + dx, ym)),
        (right, (xr.end - dx, ym)),
        (bottom, (xm, yr.start + dy)),
        (top, (xm, yr.end - dy)),
    ];
    let style = text(16)
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Center));
    chart.draw_series(spots.iter().map(|&(letter, at)| {
        EmptyElement::at(at)
            + Rectangle::new([(-10, -10), (10, 10)], WHITE.mix(0.85).filled())
            + Rectangle::new([(-10, -10), (10, 10)], BLACK.stroke_width(1))
            + Text::new(letter, (0, 1), style.clone())
    }))?;
    Ok(())
}

/// Draws into an RGB buffer of `size` with `draw`, then saves it as PNG at `path` atomically.
fn render(path: &Path, size: (u32, u32), draw: impl FnOnce(Area<'_>) -> DrawResult) -> Result<()> {
    register_font();
    let mut buf = vec![255u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw(root)
            .map_err(|e| Error::Failed(format!("{}: drawing failed: {e}", path.display())))?;
    }
    let img = image::RgbImage::from_raw(size.0, size.1, buf)
        .ok_or_else(|| Error::Failed("figure buffer has the wrong size".into()))?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| Error::Failed(format!("{}: PNG encoding failed: {e}", path.display())))?;
    write_atomic(path, |w| w.write_all(&png))
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

/// The label of histogram bin `i` of [`HISTOGRAM_EDGES`].
pub fn bin_label(i: usize) -> String {
    if i + 1 < HISTOGRAM_EDGES.len() {
        format!("{:.1}-{:.1}", HISTOGRAM_EDGES[i], HISTOGRAM_EDGES[i + 1])
    } else {
        format!(">{:.0}", HISTOGRAM_EDGES[HISTOGRAM_EDGES.len() - 1])
    }
}

/// One histogram panel: its title and one or two labelled sets of the 11 bin counts.
pub type HistogramPanel = (String, Vec<(String, [usize; 11])>);

/// Quality histograms, one panel per time: `panels` holds a title and one or two
/// `(label, the 11 bin counts of [`crate::quality::QualityStats::histogram`])` (FEMWARP's last
/// step and after the improvement), drawn side by side on a log count axis so that the few
/// worst cells stay visible.
pub fn quality_histograms(path: &Path, panels: &[HistogramPanel]) -> Result<()> {
    if panels.is_empty() {
        return Err(Error::BadInput("no histogram to draw".into()));
    }
    let cols = panels.len().min(2);
    let rows = panels.len().div_ceil(cols);
    // 24 pixels for the figure's title (an 18 px line and its padding).
    let size = (560 * cols as u32, 340 * rows as u32 + 24);
    let colours = [RGBColor(230, 120, 40), RGBColor(60, 110, 180)];
    render(path, size, |root| {
        root.fill(&WHITE)?;
        let body = root.titled("inverse mean ratio of the cells at each time", text(18))?;
        let areas = body.split_evenly((rows, cols));
        for ((title, sets), area) in panels.iter().zip(areas) {
            let top = sets
                .iter()
                .flat_map(|(_, c)| c.iter().copied())
                .max()
                .unwrap_or(1)
                .max(1) as f64
                * 3.0;
            let mut chart = ChartBuilder::on(&area)
                .caption(title, text(16))
                .margin(8)
                .x_label_area_size(40)
                .y_label_area_size(55)
                .build_cartesian_2d(0f64..11f64, (0.5f64..top).log_scale())?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(12)
                .x_label_formatter(&|x| {
                    // Bin edges under the bars; the last bar holds everything above 3.
                    let i = x.round() as usize;
                    match i {
                        0..=10 => format!("{:.1}", HISTOGRAM_EDGES[i]),
                        _ => "inf".into(),
                    }
                })
                .x_label_style(text(12))
                .y_label_formatter(&|y| format!("{y:.0}"))
                .y_desc("cells (log scale)")
                .x_desc("inverse mean ratio (1 = ideal; last bar: >= 3)")
                .label_style(text(12))
                .draw()?;
            let width = 0.8 / sets.len().max(1) as f64;
            for (k, (label, counts)) in sets.iter().enumerate() {
                let colour = colours[k % colours.len()];
                let x0 = 0.1 + k as f64 * width;
                chart
                    .draw_series(counts.iter().enumerate().filter(|(_, &c)| c > 0).map(
                        |(i, &c)| {
                            Rectangle::new(
                                [(i as f64 + x0, 0.5), (i as f64 + x0 + width, c as f64)],
                                colour.filled(),
                            )
                        },
                    ))?
                    .label(label.as_str())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled())
                    });
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(text(12))
                .draw()?;
        }
        root.present()?;
        Ok(())
    })
}

/// One mesh's inverse mean ratio histogram (the 11 bins of
/// [`crate::quality::QualityStats::histogram`], the last one `>= 3`) as bars on the quality
/// axis, titled "inverse mean ratio: `title`": the figure of `ventrack quality --histogram`.
pub fn quality_histogram(path: &Path, histogram: &[usize; 11], title: &str) -> Result<()> {
    register_font();
    const W: u32 = 800;
    const H: u32 = 500;
    let mut buf = vec![255u8; (W * H * 3) as usize];
    let fail = |e: &dyn std::fmt::Display| Error::Failed(format!("drawing the histogram: {e}"));
    {
        let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let top = histogram.iter().copied().max().unwrap_or(0).max(1) as f64 * 1.08;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("inverse mean ratio: {title}"), text(20))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(1.0f64..3.2f64, 0f64..top)
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc("inverse mean ratio (last bar: >= 3)")
            .y_desc("cells")
            .y_label_formatter(&|v| format!("{v:.0}"))
            .disable_x_mesh()
            .draw()
            .map_err(|e| fail(&e))?;
        chart
            .draw_series(histogram.iter().enumerate().map(|(i, &n)| {
                let x0 = 1.0 + 0.2 * i as f64;
                Rectangle::new(
                    [(x0 + 0.01, 0.0), (x0 + 0.19, n as f64)],
                    BLUE.mix(0.6).filled(),
                )
            }))
            .map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))?;
    }
    write_atomic(path, |w| {
        use image::ImageEncoder;
        image::codecs::png::PngEncoder::new(w)
            .write_image(&buf, W, H, image::ExtendedColorType::Rgb8)
            .map_err(std::io::Error::other)
    })
}

/// Boundary movement between two times (the paper's Fig. 5/13/19): (a) each vertex at the
/// earlier and the later time joined by its path, in world mm; (b) per vertex index, the
/// distance it moved and its signed normal displacement (outward positive), in mm.
pub fn boundary_movement(
    path: &Path,
    title: &str,
    from: &[Point<2>],
    to: &[Point<2>],
    signed: &[f64],
) -> Result<()> {
    if from.len() != to.len() || from.is_empty() || signed.len() != from.len() {
        return Err(Error::BadInput(format!(
            "boundary movement needs equal, non-empty vertex lists and one displacement per \
             vertex ({}, {} and {})",
            from.len(),
            to.len(),
            signed.len()
        )));
    }
    let dist: Vec<f64> = from.iter().zip(to).map(|(a, b)| (b - a).norm()).collect();
    let (mut lo, mut hi) = (from[0], from[0]);
    for p in from.iter().chain(to) {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let pad = 0.05 * (hi - lo).max();
    render(path, (1200, 560), |root| {
        root.fill(&WHITE)?;
        let (left, right) = root.split_horizontally(560);
        paths_panel(&left, title, from, to, (lo, hi, pad))?;
        let top = dist
            .iter()
            .chain(signed)
            .map(|v| v.abs())
            .fold(0.0, f64::max)
            .max(1e-6)
            * 1.15;
        let mut b = ChartBuilder::on(&right)
            .caption(format!("{title}: motion per vertex"), text(18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..dist.len() as f64, -top..top)?;
        b.configure_mesh()
            .x_label_formatter(&|x| format!("{x:.0}"))
            .x_desc("boundary vertex index")
            .y_desc("displacement (mm)")
            .label_style(text(12))
            .draw()?;
        b.draw_series(LineSeries::new(
            [(0.0, 0.0), (dist.len() as f64, 0.0)],
            RGBColor(160, 160, 160),
        ))?;
        let grey = RGBColor(60, 110, 180);
        b.draw_series(LineSeries::new(
            dist.iter().enumerate().map(|(i, &d)| (i as f64, d)),
            grey,
        ))?
        .label("distance moved")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], grey));
        let orange = RGBColor(230, 100, 20);
        b.draw_series(LineSeries::new(
            signed.iter().enumerate().map(|(i, &d)| (i as f64, d)),
            orange.stroke_width(2),
        ))?
        .label("signed normal displacement (outward +)")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], orange.stroke_width(2)));
        b.configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(text(12))
            .draw()?;
        root.present()?;
        Ok(())
    })
}

/// The left panel of [`boundary_movement`]: each vertex at both times joined by its path.
fn paths_panel(
    area: &Area<'_>,
    title: &str,
    from: &[Point<2>],
    to: &[Point<2>],
    (lo, hi, pad): (Point<2>, Point<2>, f64),
) -> DrawResult {
    // A square window on a nearly square plot: about the same mm per pixel on both axes.
    let (c, h) = ((lo + hi) / 2.0, 0.5 * (hi - lo).max() + pad);
    let mut a = ChartBuilder::on(area)
        .caption(format!("{title}: vertex paths"), text(18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(c.x - h..c.x + h, c.y - h..c.y + h)?;
    a.configure_mesh()
        .x_desc("x (mm)")
        .y_desc("y (mm)")
        .label_style(text(12))
        .draw()?;
    a.draw_series(
        from.iter()
            .zip(to)
            .map(|(p, q)| PathElement::new(vec![(p.x, p.y), (q.x, q.y)], BLACK)),
    )?
    .label("path of a vertex")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
    a.draw_series(
        from.iter()
            .map(|p| Circle::new((p.x, p.y), 2, BLUE.filled())),
    )?
    .label("earlier time")
    .legend(|(x, y)| Circle::new((x + 9, y), 3, BLUE.filled()));
    a.draw_series(to.iter().map(|p| Circle::new((p.x, p.y), 2, RED.filled())))?
        .label("later time")
        .legend(|(x, y)| Circle::new((x + 9, y), 3, RED.filled()));
    a.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(text(12))
        .draw()?;
    Ok(())
}

/// The colour of an inverse mean ratio: white at q = 1 to red at q >= 3 (an inverted cell,
/// given as infinity, is red).
fn imr_colour(q: f64) -> RGBColor {
    let t = ((q - 1.0) / 2.0).clamp(0.0, 1.0);
    let g = (255.0 * (1.0 - t)) as u8;
    RGBColor(255, g, g)
}

/// The mesh coloured by the inverse mean ratio of each cell (white at q = 1 to red at q >= 3,
/// with its colour bar), on world axes in mm with the orientation letters of `frame` (a 2D
/// scan is an axial slice): the paper's Fig. 3/9/17.
pub fn mesh_figure(
    path: &Path,
    title: &str,
    mesh: &Mesh<2>,
    q: &[f64],
    frame: WorldFrame,
) -> Result<()> {
    let Some(&first) = mesh.points.first() else {
        return Err(Error::BadInput(format!(
            "{}: an empty mesh",
            path.display()
        )));
    };
    let (mut lo, mut hi) = (first, first);
    for p in &mesh.points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let ext = hi - lo;
    // Room at the sides for the orientation letters.
    let pad = 0.06 * ext.max();
    let w = 1000u32;
    let h = ((860.0 * ext.y / ext.x.max(1e-12)) as u32).clamp(200, 1400) + 110;
    render(path, (w, h), |root| {
        root.fill(&WHITE)?;
        let (plot, bar) = root.split_horizontally(w - 140);
        let mut chart = ChartBuilder::on(&plot)
            .caption(title, text(18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(lo.x - pad..hi.x + pad, lo.y - pad..hi.y + pad)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (mm)")
            .y_desc("y (mm)")
            .label_style(text(12))
            .draw()?;
        let tri = |c: usize| -> Vec<(f64, f64)> {
            mesh.cell(c)
                .iter()
                .map(|&v| (mesh.points[v as usize].x, mesh.points[v as usize].y))
                .collect()
        };
        chart.draw_series((0..mesh.n_cells()).map(|c| {
            Polygon::new(
                tri(c),
                imr_colour(q.get(c).copied().unwrap_or(1.0)).filled(),
            )
        }))?;
        chart.draw_series((0..mesh.n_cells()).map(|c| {
            let mut p = tri(c);
            p.push(p[0]);
            PathElement::new(p, RGBColor(90, 90, 90).stroke_width(1))
        }))?;
        orientation_labels(&mut chart, frame, (0, 1))?;
        colour_bar(&bar)?;
        root.present()?;
        Ok(())
    })
}

/// The inverse mean ratio colour bar, 1 to >= 3.
fn colour_bar(area: &Area<'_>) -> DrawResult {
    let mut c = ChartBuilder::on(area)
        .margin_top(60)
        .margin_bottom(60)
        .margin_right(20)
        .y_label_area_size(45)
        .caption("IMR", text(14))
        .build_cartesian_2d(0f64..1f64, 1f64..3f64)?;
    c.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(5)
        .y_label_formatter(&|v| {
            if *v >= 2.99 {
                ">= 3".into()
            } else {
                format!("{v:.1}")
            }
        })
        .y_desc("inverse mean ratio")
        .label_style(text(12))
        .draw()?;
    c.draw_series((0..100).map(|k| {
        let (a, b) = (1.0 + 0.02 * k as f64, 1.0 + 0.02 * (k + 1) as f64);
        Rectangle::new([(0.0, a), (1.0, b)], imr_colour(0.5 * (a + b)).filled())
    }))?;
    Ok(())
}

/// A 2D scan in grey with the tracked boundary over it (ventricle walls and the outline), on
/// world axes in mm with the scan's orientation letters (an axial slice).
pub fn boundary_over_scan(
    path: &Path,
    title: &str,
    view: ScanView<'_>,
    boundary: &crate::geometry::Surface<2>,
) -> Result<()> {
    let scan = view.image;
    let (nx, ny) = (scan.dims[0], scan.dims[1]);
    let corners = [
        [0.0, 0.0],
        [nx as f64 - 1.0, 0.0],
        [0.0, ny as f64 - 1.0],
        [nx as f64 - 1.0, ny as f64 - 1.0],
    ];
    let w: Vec<_> = corners
        .iter()
        .map(|c| scan.world([c[0], c[1], 0.0]))
        .collect();
    let (x0, x1) = (
        w.iter().map(|p| p.x).fold(f64::INFINITY, f64::min),
        w.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max),
    );
    let (y0, y1) = (
        w.iter().map(|p| p.y).fold(f64::INFINITY, f64::min),
        w.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max),
    );
    let (lo, hi) = scan
        .data
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let span = f64::from((hi - lo).max(1e-6));
    let (sx, sy) = (scan.spacing[0], scan.spacing[1]);
    let height = ((800.0 * (y1 - y0) / (x1 - x0).max(1e-9)) as u32).clamp(200, 1400) + 100;
    render(path, (900, height), |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, text(18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(x0 - sx..x1 + sx, y0 - sy..y1 + sy)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (mm)")
            .y_desc("y (mm)")
            .label_style(text(12))
            .draw()?;
        chart.draw_series(
            (0..ny)
                .flat_map(|j| (0..nx).map(move |i| (i, j)))
                .map(|(i, j)| {
                    let c = scan.world([i as f64, j as f64, 0.0]);
                    let g = (255.0 * f64::from(scan.data[scan.index(i, j, 0)] - lo) / span) as u8;
                    Rectangle::new(
                        [
                            (c.x - 0.5 * sx, c.y - 0.5 * sy),
                            (c.x + 0.5 * sx, c.y + 0.5 * sy),
                        ],
                        RGBColor(g, g, g).filled(),
                    )
                }),
        )?;
        let red = RGBColor(230, 30, 30);
        chart
            .draw_series(boundary.facets.chunks_exact(2).map(|f| {
                let (a, b) = (
                    boundary.points[f[0] as usize],
                    boundary.points[f[1] as usize],
                );
                PathElement::new(vec![(a.x, a.y), (b.x, b.y)], red.stroke_width(2))
            }))?
            .label("tracked boundary")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], red.stroke_width(2)));
        orientation_labels(&mut chart, view.frame, (0, 1))?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(text(12))
            .draw()?;
        root.present()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rows (top to bottom) holding dark pixels (coverage over a half) of `s` drawn in
    /// `style` at a fixed origin.
    fn dark_rows(s: &str, style: &TextStyle<'_>) -> Vec<usize> {
        const W: u32 = 80;
        const H: u32 = 48;
        register_font();
        let mut buf = vec![255u8; (W * H * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
            let drawn = root.draw_text(s, &style.color(&BLACK), (4, 8));
            assert!(drawn.is_ok(), "drawing {s:?}: {drawn:?}");
        }
        (0..H as usize)
            .filter(|&y| (0..W as usize).any(|x| buf[3 * (y * W as usize + x)] < 128))
            .collect()
    }

    /// Whether a period drawn in `style` ends on the row where the digits end (every glyph is
    /// placed from the same origin, so a raised point shows alone) and is short.
    fn point_on_baseline(style: &TextStyle<'_>) -> std::result::Result<(), String> {
        let [zero, point, five] = ["0", ".", "5"].map(|s| dark_rows(s, style));
        let bottom = |r: &[usize]| r.last().copied().unwrap_or(0);
        if point.is_empty() || bottom(&point) != bottom(&zero) || bottom(&point) != bottom(&five) {
            return Err(format!(
                "the point ends at row {}, the digits at {} and {}",
                bottom(&point),
                bottom(&zero),
                bottom(&five)
            ));
        }
        if point.len() as f64 >= 0.3 * zero.len() as f64 {
            return Err(format!("a point {} rows high", point.len()));
        }
        Ok(())
    }

    #[test]
    fn a_decimal_point_sits_on_the_baseline() {
        for px in 10..=26 {
            assert_eq!(point_on_baseline(&text(px)), Ok(()), "size {px}");
        }
    }

    #[test]
    fn orientation_letters_follow_the_world_frame() {
        // RAS+: +x right, +y anterior, +z superior; LPS flips x and y only.
        let ras: Vec<_> = (0..3).map(|a| axis_letters(WorldFrame::Ras, a)).collect();
        let lps: Vec<_> = (0..3).map(|a| axis_letters(WorldFrame::Lps, a)).collect();
        assert_eq!(ras, [("L", "R"), ("P", "A"), ("I", "S")]);
        assert_eq!(lps, [("R", "L"), ("A", "P"), ("I", "S")]);
    }

    #[test]
    fn figures_are_written_as_png() {
        let dir = tempfile::tempdir().unwrap();
        let h = dir.path().join("h.png");
        let counts = [5, 3, 1, 0, 0, 0, 0, 0, 0, 0, 2];
        let sets = vec![
            ("FEMWARP".to_string(), counts),
            ("improved".to_string(), counts),
        ];
        quality_histograms(&h, &[("t = 1".into(), sets)]).unwrap();
        let img = image::open(&h).unwrap();
        assert_eq!((img.width(), img.height()), (560, 364));
        let from: Vec<Point<2>> = (0..20)
            .map(|i| {
                let t = i as f64 / 20.0 * std::f64::consts::TAU;
                Point::<2>::new(t.cos(), t.sin())
            })
            .collect();
        let to: Vec<Point<2>> = from.iter().map(|p| p * 0.8).collect();
        let b = dir.path().join("b.png");
        let signed = vec![-0.2; from.len()];
        boundary_movement(&b, "t0 to t1", &from, &to, &signed).unwrap();
        assert!(image::open(&b).is_ok());
        assert!(boundary_movement(&b, "x", &from, &to[..3], &signed).is_err());
        assert!(boundary_movement(&b, "x", &from, &to, &signed[..3]).is_err());
        assert_eq!(bin_label(0), "1.0-1.2");
        assert_eq!(bin_label(10), ">3");
    }
}
