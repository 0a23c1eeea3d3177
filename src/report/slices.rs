//! The 3D figures: three orthogonal world planes (sagittal, coronal, axial) through a
//! ventricle, side by side, each over the scan's slice in grey with anatomical orientation
//! letters: the tetrahedral mesh cut into one polygon per tetrahedron filled by its inverse mean
//! ratio (with the 2D figures' colour bar), or the tracked boundary surface cut into segments.
//!
//! The planes are the world's `x`, `y` and `z` planes (the mesh is in the scan's world, mm),
//! through the centroid of the largest ventricle wall moved to the nearest voxel centre, so the
//! grey slice of an axis-aligned scan is its own voxels; an oblique scan is resampled linearly.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;

use nalgebra::Vector3;
use plotters::prelude::*;

use super::cuts::{cut_mesh, cut_surface, Plane};
use super::{colour_bar, imr_colour, orientation_labels, render, text, Area, Chart, DrawResult};
use super::{ScanView, AXIS_NAMES};
use crate::geometry::{Mesh, Point, Surface};
use crate::image::Volume;
use crate::{Error, Result};

/// Width and height of one panel's plot, in pixels.
const PANEL: u32 = 500;

/// The smallest box holding `points`.
fn bounds<'a>(points: impl Iterator<Item = &'a Point<3>>) -> Option<(Point<3>, Point<3>)> {
    points.fold(None, |b, p| match b {
        None => Some((*p, *p)),
        Some((lo, hi)) => Some((lo.inf(p), hi.sup(p))),
    })
}

/// The point the three cut planes go through: the centroid of the largest ventricle wall (the
/// boundary component with the most vertices, other than the outline, which has the largest
/// extent), else the centre of the points' box; moved to the nearest voxel centre of `scan`.
/// `component` gives each point's boundary component (0: none), as [`Mesh::boundary_id`].
pub fn cut_centre(points: &[Point<3>], component: &[u32], scan: Option<&Volume>) -> Point<3> {
    let mut groups: BTreeMap<u32, Vec<Point<3>>> = BTreeMap::new();
    for (p, &c) in points.iter().zip(component) {
        if c > 0 {
            groups.entry(c).or_default().push(*p);
        }
    }
    let extent = |g: &[Point<3>]| bounds(g.iter()).map_or(0.0, |(lo, hi)| (hi - lo).norm());
    let outline = groups
        .iter()
        .max_by(|a, b| extent(a.1).total_cmp(&extent(b.1)))
        .map(|(&k, _)| k);
    let wall = groups
        .iter()
        .filter(|(k, _)| Some(**k) != outline)
        .max_by_key(|(_, g)| g.len());
    let centre = match (wall, bounds(points.iter())) {
        (Some((_, g)), _) => g.iter().sum::<Point<3>>() / g.len() as f64,
        (None, Some((lo, hi))) => (lo + hi) / 2.0,
        (None, None) => Point::<3>::zeros(),
    };
    match scan {
        Some(s) => {
            let ijk = s.index_of(&centre);
            let snapped: [f64; 3] =
                std::array::from_fn(|a| ijk[a].round().clamp(0.0, (s.dims[a] - 1) as f64));
            s.world(snapped)
        }
        None => centre,
    }
}

/// Each vertex's connected component of facets, numbered from 1 (0: in no facet).
fn surface_components(surface: &Surface<3>) -> Vec<u32> {
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let n = surface.points.len();
    let mut parent: Vec<usize> = (0..n).collect();
    let mut used = vec![false; n];
    for f in surface.facets.chunks_exact(3) {
        let a = root(&mut parent, f[0] as usize);
        for &v in f {
            used[v as usize] = true;
            let b = root(&mut parent, v as usize);
            parent[b] = a;
        }
    }
    (0..n)
        .map(|i| {
            if used[i] {
                root(&mut parent, i) as u32 + 1
            } else {
                0
            }
        })
        .collect()
}

/// The square of world space every panel shows (the same mm per pixel in all three).
#[derive(Debug, Clone, Copy)]
struct Window {
    centre: Point<3>,
    side: f64,
}

impl Window {
    /// A cube around `points` with a small margin.
    fn around(points: &[Point<3>]) -> Result<Self> {
        let (lo, hi) = bounds(points.iter())
            .ok_or_else(|| Error::BadInput("a 3D figure needs at least one point".into()))?;
        Ok(Window {
            centre: (lo + hi) / 2.0,
            side: ((hi - lo).max() * 1.08).max(1e-6),
        })
    }

    /// The horizontal and vertical ranges of `plane`'s panel.
    fn ranges(&self, plane: Plane) -> (Range<f64>, Range<f64>) {
        let (u, v) = plane.in_plane();
        let h = self.side / 2.0;
        (
            self.centre[u] - h..self.centre[u] + h,
            self.centre[v] - h..self.centre[v] + h,
        )
    }
}

/// The grey level range of a scan: its smallest and largest value.
fn grey_range(scan: &Volume) -> (f32, f32) {
    scan.data
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        })
}

/// The scan sampled on `plane` over the chart's window, one grey square per sample (about
/// the scan's smallest spacing, at most 400 a side); nothing where the plane leaves the scan.
fn scan_slice(chart: &mut Chart<'_, '_>, scan: &Volume, plane: Plane) -> DrawResult {
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let spacing = scan.spacing.iter().copied().fold(f64::INFINITY, f64::min);
    let h = spacing.max((xr.end - xr.start) / 400.0);
    let (nu, nv) = (
        ((xr.end - xr.start) / h).ceil() as usize,
        ((yr.end - yr.start) / h).ceil() as usize,
    );
    let (lo, hi) = grey_range(scan);
    let span = f64::from((hi - lo).max(1e-6));
    let (u, v) = plane.in_plane();
    let squares = (0..nv).flat_map(|j| (0..nu).map(move |i| (i, j)));
    chart.draw_series(squares.filter_map(|(i, j)| {
        let (a, b) = (
            xr.start + (i as f64 + 0.5) * h,
            yr.start + (j as f64 + 0.5) * h,
        );
        let mut p = Vector3::zeros();
        p[plane.axis] = plane.at;
        p[u] = a;
        p[v] = b;
        let ijk = scan.index_of(&p);
        let inside = (0..3).all(|k| ijk[k] > -0.5 && ijk[k] < scan.dims[k] as f64 - 0.5);
        inside.then(|| {
            let g = (255.0 * f64::from(scan.sample(ijk) - lo) / span).clamp(0.0, 255.0) as u8;
            Rectangle::new(
                [(a - 0.5 * h, b - 0.5 * h), (a + 0.5 * h, b + 0.5 * h)],
                RGBColor(g, g, g).filled(),
            )
        })
    }))?;
    Ok(())
}

/// How a three-panel figure says what its colours mean.
#[derive(Debug, Clone, Copy)]
enum Legend {
    /// The inverse mean ratio colour bar at the right.
    ColourBar,
    /// A legend entry in each panel for lines of this label and colour.
    Line(&'static str, RGBColor),
}

/// The legend entry of `legend` in the lower right of `chart`.
fn line_legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, legend: Legend) -> DrawResult {
    let Legend::Line(label, colour) = legend else {
        return Ok(());
    };
    chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(text(12))
        .draw()?;
    Ok(())
}

/// What a panel draws on its plane, over the scan's slice.
type PanelContent<'a> = &'a dyn Fn(&mut Chart<'_, '_>, Plane) -> DrawResult;

/// One panel: the plane's caption, axes in mm, the scan's slice, `content`, orientation.
fn panel(
    area: &Area<'_>,
    plane: Plane,
    window: &Window,
    scan: Option<ScanView<'_>>,
    content: PanelContent<'_>,
    legend: Legend,
) -> DrawResult {
    let (u, v) = plane.in_plane();
    let caption = format!(
        "{}: {} = {:.1} mm",
        plane.name(),
        AXIS_NAMES[plane.axis],
        plane.at
    );
    let area = area.titled(&caption, text(16))?;
    let (xr, yr) = window.ranges(plane);
    let mut chart = ChartBuilder::on(&area)
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(format!("{} (mm)", AXIS_NAMES[u]))
        .y_desc(format!("{} (mm)", AXIS_NAMES[v]))
        .label_style(text(12))
        .draw()?;
    if let Some(s) = scan {
        scan_slice(&mut chart, s.image, plane)?;
    }
    content(&mut chart, plane)?;
    line_legend(&mut chart, legend)?;
    let frame = scan.map(|s| s.frame).unwrap_or_default();
    orientation_labels(&mut chart, frame, (u, v))
}

/// Three panels (sagittal, coronal, axial through `centre`) under `title`, with `legend`.
fn three_panels(
    path: &Path,
    title: &str,
    centre: Point<3>,
    window: Window,
    scan: Option<ScanView<'_>>,
    legend: Legend,
    content: PanelContent<'_>,
) -> Result<()> {
    // A panel's plot is PANEL square: the caption, margins and label areas around it.
    let (pw, ph) = (PANEL + 16 + 56, PANEL + 16 + 40 + 22);
    let bar = matches!(legend, Legend::ColourBar);
    let bar_w = if bar { 140 } else { 0 };
    render(path, (3 * pw + bar_w, ph + 26), |root| {
        root.fill(&WHITE)?;
        let body = root.titled(title, text(20))?;
        let (panels, right) = body.split_horizontally(3 * pw);
        for (k, area) in panels.split_evenly((1, 3)).iter().enumerate() {
            let plane = Plane {
                axis: k,
                at: centre[k],
            };
            panel(area, plane, &window, scan, content, legend)?;
        }
        if bar {
            colour_bar(&right)?;
        }
        root.present()?;
        Ok(())
    })
}

/// The tetrahedral mesh cut by three orthogonal planes through a ventricle, each cut
/// tetrahedron's polygon filled by its inverse mean ratio `q` (white at 1 to red at >= 3, as in
/// 2D), over the scan's slices when given, with axes in mm and the scan's orientation letters.
/// The planes go through the largest ventricle wall of `anchor` when given (the first time's
/// boundary, so that every time is cut at the same planes), else of the mesh's boundary.
pub fn mesh_cuts_figure(
    path: &Path,
    title: &str,
    mesh: &Mesh<3>,
    q: &[f64],
    scan: Option<ScanView<'_>>,
    anchor: Option<&Surface<3>>,
) -> Result<()> {
    if q.len() != mesh.n_cells() {
        return Err(Error::BadInput(format!(
            "{}: {} qualities for {} cells",
            path.display(),
            q.len(),
            mesh.n_cells()
        )));
    }
    let image = scan.map(|s| s.image);
    let centre = match anchor {
        Some(a) => cut_centre(&a.points, &surface_components(a), image),
        None => cut_centre(&mesh.points, &mesh.boundary_id, image),
    };
    let window = Window::around(&mesh.points)?;
    let content = |chart: &mut Chart<'_, '_>, plane: Plane| -> DrawResult {
        let cuts = cut_mesh(mesh, plane);
        let corners = |c: &super::cuts::CutPolygon| -> Vec<(f64, f64)> {
            c.points.iter().map(|p| plane.project(p)).collect()
        };
        chart.draw_series(
            cuts.iter()
                .map(|c| Polygon::new(corners(c), imr_colour(q[c.cell]).filled())),
        )?;
        chart.draw_series(cuts.iter().map(|c| {
            let mut ring = corners(c);
            ring.push(ring[0]);
            PathElement::new(ring, RGBColor(90, 90, 90).stroke_width(1))
        }))?;
        Ok(())
    };
    three_panels(
        path,
        title,
        centre,
        window,
        scan,
        Legend::ColourBar,
        &content,
    )
}

/// The tracked boundary surface cut by three orthogonal planes through a ventricle (one
/// segment per cut triangle), over the scan's slices, with axes in mm and orientation letters.
/// The planes are placed by `anchor` when given, as in [`mesh_cuts_figure`].
pub fn boundary_cuts_figure(
    path: &Path,
    title: &str,
    scan: ScanView<'_>,
    boundary: &Surface<3>,
    anchor: Option<&Surface<3>>,
) -> Result<()> {
    let a = anchor.unwrap_or(boundary);
    let centre = cut_centre(&a.points, &surface_components(a), Some(scan.image));
    let window = Window::around(&boundary.points)?;
    let content = |chart: &mut Chart<'_, '_>, plane: Plane| -> DrawResult {
        let red = RGBColor(230, 30, 30);
        chart.draw_series(cut_surface(boundary, plane).iter().map(|[a, b]| {
            PathElement::new(
                vec![plane.project(a), plane.project(b)],
                red.stroke_width(2),
            )
        }))?;
        Ok(())
    };
    let legend = Legend::Line("tracked boundary", RGBColor(230, 30, 30));
    three_panels(path, title, centre, window, Some(scan), legend, &content)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_planes_go_through_the_largest_wall_on_a_voxel_centre() {
        // An outline (component 1, wide), a small wall (2) and a larger wall (3).
        let p = |x: f64, y: f64, z: f64| Point::<3>::new(x, y, z);
        let points = vec![
            p(0.0, 0.0, 0.0),
            p(100.0, 80.0, 60.0),
            p(10.0, 10.0, 10.0),
            p(12.0, 10.0, 10.0),
            p(60.0, 40.0, 30.0),
            p(62.0, 42.0, 30.0),
            p(61.0, 41.0, 33.0),
            p(50.0, 50.0, 50.0),
        ];
        let component = vec![1, 1, 2, 2, 3, 3, 3, 0];
        let c = cut_centre(&points, &component, None);
        assert!((c - p(61.0, 41.0, 31.0)).norm() < 1e-12, "{c:?}");
        let mut scan = Volume::filled([50, 50, 50], 0.0);
        scan.spacing = [2.0; 3];
        scan.origin = [0.5, 0.0, 0.0];
        let s = cut_centre(&points, &component, Some(&scan));
        // x: (61 - 0.5) / 2 = 30.25 -> voxel 30 at 60.5; y 41/2 = 20.5 rounds to 21 at 42;
        // z 31/2 = 15.5 -> 16 at 32.
        assert!((s - p(60.5, 42.0, 32.0)).norm() < 1e-12, "{s:?}");
        // No walls: the box centre.
        let none = cut_centre(&points, &[0; 8], None);
        assert!((none - p(50.0, 40.0, 30.0)).norm() < 1e-12);
    }

    #[test]
    fn surface_components_follow_shared_vertices() {
        let s = Surface::<3> {
            points: vec![Point::<3>::zeros(); 7],
            facets: vec![0, 1, 2, 2, 3, 0, 4, 5, 6],
        };
        let c = surface_components(&s);
        assert_eq!(c[0], c[1]);
        assert_eq!(c[0], c[3]);
        assert_eq!(c[4], c[6]);
        assert_ne!(c[0], c[4]);
        assert!(c.iter().all(|&k| k > 0));
    }
}
