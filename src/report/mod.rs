//! Figures of the paper's kinds, as PNG: quality histograms per step (Fig. 4/10/12/18),
//! boundary movement arrows and distance per vertex index (Fig. 5/13/19), and the mesh at chosen
//! steps (Fig. 3/9/17). Drawn with plotters into a pixel buffer, with the DejaVu Sans font
//! embedded so that a fresh machine needs no system fonts.

mod curves;
pub use curves::{curves, Curve};

use crate::geometry::{Mesh, Point};
use crate::io::write_atomic;
use crate::quality::HISTOGRAM_EDGES;
use crate::{Error, Result};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

mod volumes;
pub use volumes::volume_plot;

const FONT: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is a valid TrueType file; a failure only loses the text.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// Draws into an RGB buffer of `size` with `draw`, then saves it as PNG at `path` atomically.
fn render(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> DrawResult,
) -> Result<()> {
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

/// Quality histograms, one panel per mesh: `panels` holds a title and the 11 bin counts of
/// [`crate::quality::QualityStats::histogram`] for each.
pub fn quality_histograms(path: &Path, panels: &[(String, [usize; 11])]) -> Result<()> {
    if panels.is_empty() {
        return Err(Error::BadInput("no histogram to draw".into()));
    }
    let cols = panels.len().min(3);
    let rows = panels.len().div_ceil(cols);
    let size = (420 * cols as u32, 300 * rows as u32);
    render(path, size, |root| {
        root.fill(&WHITE)?;
        let areas = root.split_evenly((rows, cols));
        for ((title, counts), area) in panels.iter().zip(areas) {
            let ymax = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
            let mut chart = ChartBuilder::on(&area)
                .caption(title, (FONT, 16))
                .margin(8)
                .x_label_area_size(40)
                .y_label_area_size(48)
                .build_cartesian_2d(0f64..11f64, 0f64..ymax)?;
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
                .x_label_style((FONT, 9))
                .y_label_formatter(&|y| format!("{y:.0}"))
                .light_line_style(TRANSPARENT)
                .y_desc("cells")
                .x_desc("inverse mean ratio")
                .label_style((FONT, 11))
                .draw()?;
            chart.draw_series(counts.iter().enumerate().map(|(i, &c)| {
                Rectangle::new(
                    [(i as f64 + 0.1, 0.0), (i as f64 + 0.9, c as f64)],
                    RGBColor(60, 110, 180).filled(),
                )
            }))?;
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
            .caption(
                format!("inverse mean ratio: {title}"),
                (FONT, 20).into_font(),
            )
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
        let mut a = ChartBuilder::on(&left)
            .caption(format!("{title}: vertex paths"), (FONT, 17))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(lo.x - pad..hi.x + pad, lo.y - pad..hi.y + pad)?;
        a.configure_mesh()
            .x_desc("x (mm)")
            .y_desc("y (mm)")
            .label_style((FONT, 12))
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
            .label_font((FONT, 12))
            .draw()?;
        let top = dist
            .iter()
            .chain(signed)
            .map(|v| v.abs())
            .fold(0.0, f64::max)
            .max(1e-6)
            * 1.15;
        let mut b = ChartBuilder::on(&right)
            .caption(format!("{title}: motion per vertex"), (FONT, 17))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..dist.len() as f64, -top..top)?;
        b.configure_mesh()
            .x_desc("boundary vertex index")
            .y_desc("displacement (mm)")
            .label_style((FONT, 12))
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
            .label_font((FONT, 12))
            .draw()?;
        root.present()?;
        Ok(())
    })
}

/// The mesh coloured by the inverse mean ratio of each cell (white at q = 1 to red at q >= 3),
/// prescribed vertices in black: the paper's Fig. 3/9/17.
pub fn mesh_figure(path: &Path, title: &str, mesh: &Mesh<2>, q: &[f64]) -> Result<()> {
    let (mut lo, mut hi) = (mesh.points[0], mesh.points[0]);
    for p in &mesh.points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let ext = hi - lo;
    let w = 900u32;
    let h = ((w as f64) * ext.y / ext.x.max(1e-12)).clamp(200.0, 1400.0) as u32 + 40;
    render(path, (w, h), |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 16))
            .margin(10)
            .build_cartesian_2d(lo.x..hi.x, lo.y..hi.y)?;
        let tri = |c: usize| -> Vec<(f64, f64)> {
            mesh.cell(c)
                .iter()
                .map(|&v| (mesh.points[v as usize].x, mesh.points[v as usize].y))
                .collect()
        };
        chart.draw_series((0..mesh.n_cells()).map(|c| {
            let t = ((q.get(c).copied().unwrap_or(1.0) - 1.0) / 2.0).clamp(0.0, 1.0);
            let g = (255.0 * (1.0 - t)) as u8;
            Polygon::new(tri(c), RGBColor(255, g, g).filled())
        }))?;
        chart.draw_series((0..mesh.n_cells()).map(|c| {
            let mut p = tri(c);
            p.push(p[0]);
            PathElement::new(p, RGBColor(90, 90, 90).stroke_width(1))
        }))?;
        root.present()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_are_written_as_png() {
        let dir = tempfile::tempdir().unwrap();
        let h = dir.path().join("h.png");
        quality_histograms(&h, &[("initial".into(), [5, 3, 1, 0, 0, 0, 0, 0, 0, 0, 2])]).unwrap();
        let img = image::open(&h).unwrap();
        assert_eq!((img.width(), img.height()), (420, 300));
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
