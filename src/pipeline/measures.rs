//! What a clinician reads off the tracked boundary: the area (2D) or volume (3D) of every
//! ventricle from the tracked mesh's boundary, and the wall motion of each boundary vertex
//! along its outward normal.
//!
//! The tracked boundary is the meshed tissue's boundary, oriented outward from the tissue
//! (see [`Surface`]): the brain outline encloses a positive measure and every ventricle, a hole
//! of the mesh, a negative one. So a component with a negative enclosed measure is a
//! ventricle, and its volume is exactly the polygon (polyhedron) the tracked vertices span.

use crate::geometry::{Dim, Dimension, Point, Surface};

/// The ventricle areas (2D) or volumes (3D) of a tracked boundary: one per hole of the mesh,
/// in the order of [`Surface::components`] (the same at every time, as the tracked boundary
/// keeps its facets).
pub fn ventricle_measures<const D: usize>(s: &Surface<D>) -> Vec<f64>
where
    Dim<D>: Dimension<D>,
{
    component_measures(s)
        .into_iter()
        .filter(|&m| m < 0.0)
        .map(|m| -m)
        .collect()
}

/// The signed measure each component of `s` encloses, in the order of
/// [`Surface::components`]: positive for the outline, negative for a ventricle.
pub fn component_measures<const D: usize>(s: &Surface<D>) -> Vec<f64>
where
    Dim<D>: Dimension<D>,
{
    let (label, n) = s.components();
    measures_by_label(&s.points, &s.facets, &label, n)
}

/// The signed measure each of `n` components encloses, given the component `label` of every
/// facet of `facets` on `points` (so that moved points need no new labelling).
pub(super) fn measures_by_label<const D: usize>(
    points: &[Point<D>],
    facets: &[u32],
    label: &[u32],
    n: usize,
) -> Vec<f64>
where
    Dim<D>: Dimension<D>,
{
    let mut m = vec![0.0; n];
    for (f, &c) in facets.chunks_exact(D).zip(label) {
        m[c as usize] += <Dim<D>>::cone_measure(points, f);
    }
    m
}

/// Unit normals at the vertices of `s` (the area-weighted mean of the facets' normals),
/// pointing away from the region each component encloses: out of a ventricle for a ventricle
/// wall, out of the brain for its outline. A vertex on no facet gets the zero vector.
pub fn outward_vertex_normals<const D: usize>(s: &Surface<D>) -> Vec<Point<D>>
where
    Dim<D>: Dimension<D>,
{
    let (label, _) = s.components();
    let sign: Vec<f64> = component_measures(s)
        .iter()
        .map(|&m| if m < 0.0 { -1.0 } else { 1.0 })
        .collect();
    let mut n = vec![Point::<D>::zeros(); s.points.len()];
    for (f, &c) in s.facets.chunks_exact(D).zip(&label) {
        let fnorm = <Dim<D>>::facet_normal(&s.points, f) * sign[c as usize];
        for &v in f {
            n[v as usize] += fnorm;
        }
    }
    for v in &mut n {
        let len = v.norm();
        if len > 0.0 {
            *v /= len;
        }
    }
    n
}

/// The signed normal displacement of every vertex from `from` to `to` (the same points in the
/// same order): the displacement's component along the outward normal, positive when the wall
/// moves out of the region it encloses (a ventricle growing). The normal is the mean of the
/// two times' normals, perpendicular to a chord of a circle, so a vertex that only slides
/// along an unchanged wall reads about 0. `None` when the point counts differ.
pub fn signed_normal_displacement<const D: usize>(
    from: &Surface<D>,
    to: &Surface<D>,
) -> Option<Vec<f64>>
where
    Dim<D>: Dimension<D>,
{
    if from.points.len() != to.points.len() {
        return None;
    }
    let (a, b) = (outward_vertex_normals(from), outward_vertex_normals(to));
    Some(
        from.points
            .iter()
            .zip(&to.points)
            .zip(a.iter().zip(&b))
            .map(|((p, q), (na, nb))| {
                let n = na + nb;
                let len = n.norm();
                if len > 0.0 {
                    (q - p).dot(&n) / len
                } else {
                    0.0
                }
            })
            .collect(),
    )
}

/// Evans' index and the frontal-occipital horn ratio of an axial slice's tracked boundary,
/// taking world +y as anterior (the top of the image as displayed) and x as left-right: the
/// widest left-right span of all ventricles over their anterior half (the frontal horns) and
/// over their posterior half (the occipital horns), over the widest left-right span of the
/// outline (standing in for the inner skull). `None` without a ventricle or an outline.
pub fn horn_ratios(s: &Surface<2>) -> Option<(f64, f64)> {
    let measures = component_measures(s);
    let (label, _) = s.components();
    let pick = |hole: bool| -> Vec<[Point<2>; 2]> {
        s.facets
            .chunks_exact(2)
            .zip(&label)
            .filter(|(_, &c)| (measures[c as usize] < 0.0) == hole)
            .map(|(f, _)| [s.points[f[0] as usize], s.points[f[1] as usize]])
            .collect()
    };
    let (walls, outline) = (pick(true), pick(false));
    let (lo, hi) = y_range(&walls)?;
    let mid = 0.5 * (lo + hi);
    let frontal = widest_span(&walls, mid, hi)?;
    let occipital = widest_span(&walls, lo, mid)?;
    let (olo, ohi) = y_range(&outline)?;
    let width = widest_span(&outline, olo, ohi)?;
    Some((frontal / width, (frontal + occipital) / (2.0 * width)))
}

/// The lowest and highest y of the segments.
fn y_range(segs: &[[Point<2>; 2]]) -> Option<(f64, f64)> {
    let ys = segs.iter().flat_map(|s| [s[0].y, s[1].y]);
    let lo = ys.clone().fold(f64::INFINITY, f64::min);
    let hi = ys.fold(f64::NEG_INFINITY, f64::max);
    (lo < hi).then_some((lo, hi))
}

/// The widest x span of the segments' crossings with horizontal lines between `lo` and `hi`
/// (200 levels).
fn widest_span(segs: &[[Point<2>; 2]], lo: f64, hi: f64) -> Option<f64> {
    const LEVELS: usize = 200;
    let mut best: Option<f64> = None;
    for k in 0..=LEVELS {
        let y = lo + (hi - lo) * k as f64 / LEVELS as f64;
        let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
        for [p, q] in segs {
            if (p.y - y) * (q.y - y) <= 0.0 && p.y != q.y {
                let x = p.x + (q.x - p.x) * (y - p.y) / (q.y - p.y);
                a = a.min(x);
                b = b.max(x);
            }
        }
        if a < b {
            best = Some(best.map_or(b - a, |w: f64| w.max(b - a)));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(r: f64, n: usize, phase: f64, clockwise: bool) -> Vec<Point<2>> {
        let mut v: Vec<Point<2>> = (0..n)
            .map(|i| {
                let t = (i as f64 + phase) / n as f64 * std::f64::consts::TAU;
                Point::<2>::new(r * t.cos(), r * t.sin())
            })
            .collect();
        if clockwise {
            v.reverse();
        }
        v
    }

    fn annulus(r_out: f64, r_in: f64, phase: f64) -> Surface<2> {
        Surface::<2>::from_loops(&[
            circle(r_out, 64, phase, false),
            circle(r_in, 48, phase, true),
        ])
        .unwrap()
    }

    #[test]
    fn the_hole_is_the_ventricle_and_its_area_is_the_polygons() {
        let s = annulus(10.0, 3.0, 0.0);
        let m = ventricle_measures(&s);
        assert_eq!(m.len(), 1);
        // The regular 48-gon of circumradius 3.
        let exact = 0.5 * 48.0 * 9.0 * (std::f64::consts::TAU / 48.0).sin();
        assert!((m[0] - exact).abs() < 1e-9, "{} vs {exact}", m[0]);
    }

    #[test]
    fn growth_is_positive_and_sliding_is_zero() {
        let s = annulus(10.0, 3.0, 0.0);
        // Both walls move outward of what they enclose: the ventricle grows, the brain grows.
        let grown = annulus(10.5, 3.2, 0.0);
        let d = signed_normal_displacement(&s, &grown).unwrap();
        assert!(d[..64].iter().all(|&x| (x - 0.5).abs() < 1e-9));
        assert!(d[64..].iter().all(|&x| (x - 0.2).abs() < 1e-9));
        let shrunk = annulus(10.0, 2.8, 0.0);
        let d = signed_normal_displacement(&s, &shrunk).unwrap();
        assert!(d[64..].iter().all(|&x| (x + 0.2).abs() < 1e-9));
        // The same circles, every vertex slid along them by a third of a segment.
        let slid = annulus(10.0, 3.0, 0.33);
        let d = signed_normal_displacement(&s, &slid).unwrap();
        assert!(d.iter().all(|&x| x.abs() < 1e-9), "{d:?}");
        let other = Surface::<2>::from_loops(&[circle(1.0, 5, 0.0, false)]).unwrap();
        assert!(signed_normal_displacement(&s, &other).is_none());
    }

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64, hole: bool) -> Vec<Point<2>> {
        let mut v = vec![
            Point::<2>::new(x0, y0),
            Point::<2>::new(x1, y0),
            Point::<2>::new(x1, y1),
            Point::<2>::new(x0, y1),
        ];
        if hole {
            v.reverse();
        }
        v
    }

    #[test]
    fn horn_ratios_of_two_rectangular_horns() {
        // Outline 100 wide; frontal horns (y 10..30) span x -20..20, occipital ones (y -30..-10)
        // span x -10..10, joined by nothing: four holes.
        let s = Surface::<2>::from_loops(&[
            rect(-50.0, -60.0, 50.0, 60.0, false),
            rect(-20.0, 10.0, -5.0, 30.0, true),
            rect(5.0, 10.0, 20.0, 30.0, true),
            rect(-10.0, -30.0, -2.0, -10.0, true),
            rect(2.0, -30.0, 10.0, -10.0, true),
        ])
        .unwrap();
        let (evans, fohr) = horn_ratios(&s).unwrap();
        assert!((evans - 0.4).abs() < 1e-9, "{evans}");
        assert!((fohr - 0.3).abs() < 1e-9, "{fohr}");
        assert_eq!(ventricle_measures(&s).len(), 4);
    }
}
