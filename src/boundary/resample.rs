//! Resampling of closed 2D boundaries: `N` vertices of equal spacing per component (the paper
//! used 225 per boundary), or the paper's manual rule (a start vertex and a stride).

use super::BoundaryError;
use crate::geometry::{Point, Surface};
use crate::Result;

/// `n` points of equal arc-length spacing along the closed polyline `points` (closing segment
/// implied), the first at `points[0]`, in the same direction.
pub fn resample_loop(points: &[Point<2>], n: usize) -> Result<Vec<Point<2>>> {
    if n < 3 {
        return Err(BoundaryError::TooFewVertices { n }.into());
    }
    let cum = cumulative_length(points)?;
    let total = cum[points.len()];
    let arcs: Vec<f64> = (0..n).map(|k| total * k as f64 / n as f64).collect();
    Ok(at_arc_lengths(points, &cum, &arcs))
}

/// The cumulative arc length at every vertex of the closed polyline `points`, ending with the
/// total length (closing segment included); refused when it has under 3 vertices or no length.
pub(super) fn cumulative_length(points: &[Point<2>]) -> Result<Vec<f64>> {
    let m = points.len();
    if m < 3 {
        return Err(BoundaryError::ShortBoundary { m }.into());
    }
    let mut cum = Vec::with_capacity(m + 1);
    cum.push(0.0);
    for i in 0..m {
        let l = (points[(i + 1) % m] - points[i]).norm();
        cum.push(cum[i] + l);
    }
    let total = cum[m];
    if total <= 0.0 || !total.is_finite() {
        return Err(BoundaryError::ZeroLength.into());
    }
    Ok(cum)
}

/// The points of the closed polyline `points` (cumulative lengths `cum`) at the arc lengths
/// `arcs`, which are increasing and within `[0, total)`.
fn at_arc_lengths(points: &[Point<2>], cum: &[f64], arcs: &[f64]) -> Vec<Point<2>> {
    let m = points.len();
    let mut seg = 0;
    arcs.iter()
        .map(|&s| {
            while seg + 1 < m && cum[seg + 1] <= s {
                seg += 1;
            }
            let len = cum[seg + 1] - cum[seg];
            let t = if len > 0.0 { (s - cum[seg]) / len } else { 0.0 };
            let (a, b) = (points[seg], points[(seg + 1) % m]);
            a + (b - a) * t
        })
        .collect()
}

/// Every loop of `s` resampled to `n` equally spaced vertices (see [`resample_loop`]), loops in
/// the same order and orientation.
pub fn resample(s: &Surface<2>, n: usize) -> Result<Surface<2>> {
    let loops = loops_of(s)?;
    let out: Result<Vec<_>> = loops.iter().map(|l| resample_loop(l, n)).collect();
    Ok(Surface::from_loops(&out?)?)
}

/// The fewest vertices [`resample_spaced`] puts on a loop, however short: a hexagon.
pub const MIN_LOOP_VERTICES: usize = 6;

/// Every loop of `s` resampled to equal spacing as near `spacing` (world units) as a whole
/// number of vertices allows (at least [`MIN_LOOP_VERTICES`] per loop): the boundary resolution
/// as a length, so small and large loops get the same spacing.
pub fn resample_spaced(s: &Surface<2>, spacing: f64) -> Result<Surface<2>> {
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(BoundaryError::BadSpacing { spacing }.into());
    }
    let loops = loops_of(s)?;
    let out: Result<Vec<_>> = loops
        .iter()
        .map(|l| {
            let n = (loop_length(l) / spacing).round() as usize;
            resample_loop(l, n.max(MIN_LOOP_VERTICES))
        })
        .collect();
    Ok(Surface::from_loops(&out?)?)
}

/// The length of the closed polyline `points` (closing segment included).
pub fn loop_length(points: &[Point<2>]) -> f64 {
    let m = points.len();
    (0..m)
        .map(|i| (points[(i + 1) % m] - points[i]).norm())
        .sum()
}

/// The paper's manual rule: vertices `start, start + stride, start + 2 stride, ...` of the
/// closed polyline, as many as fit before wrapping around (`len / stride`).
pub fn stride_loop(points: &[Point<2>], start: usize, stride: usize) -> Result<Vec<Point<2>>> {
    let m = points.len();
    if stride == 0 || m == 0 {
        return Err(BoundaryError::ZeroStride.into());
    }
    let count = m / stride;
    if count < 3 {
        return Err(BoundaryError::StrideTooLarge { stride, count, m }.into());
    }
    Ok((0..count)
        .map(|k| points[(start + k * stride) % m])
        .collect())
}

/// [`stride_loop`] applied to every loop of `s`.
pub fn stride(s: &Surface<2>, start: usize, stride: usize) -> Result<Surface<2>> {
    let loops = loops_of(s)?;
    let out: Result<Vec<_>> = loops
        .iter()
        .map(|l| stride_loop(l, start, stride))
        .collect();
    Ok(Surface::from_loops(&out?)?)
}

/// The closed polylines of `s` as point lists.
pub fn loops_of(s: &Surface<2>) -> Result<Vec<Vec<Point<2>>>> {
    let loops = s.loops().ok_or(BoundaryError::NotClosed)?;
    Ok(loops
        .iter()
        .map(|l| l.iter().map(|&i| s.points[i as usize]).collect())
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Vec<Point<2>> {
        [(0., 0.), (4., 0.), (4., 2.), (0., 2.)]
            .iter()
            .map(|&(x, y)| Point::<2>::new(x, y))
            .collect()
    }

    #[test]
    fn equal_spacing_on_the_polyline() {
        let r = resample_loop(&square(), 24).unwrap();
        assert_eq!(r.len(), 24);
        assert_eq!(r[0], Point::<2>::new(0.0, 0.0));
        // Perimeter 12: spacing 0.5 along the boundary; corners are hit exactly here.
        for k in 0..24 {
            let d = (r[(k + 1) % 24] - r[k]).norm();
            assert!((d - 0.5).abs() < 1e-12, "{d}");
            let p = r[k];
            let on = p[1].abs() < 1e-12
                || (p[1] - 2.0).abs() < 1e-12
                || p[0].abs() < 1e-12
                || (p[0] - 4.0).abs() < 1e-12;
            assert!(on);
        }
        let s = resample(&Surface::from_loops(&[square()]).unwrap(), 10).unwrap();
        assert!(s.enclosed_measure() > 0.0);
        assert!(resample_loop(&square(), 2).is_err());
    }

    #[test]
    fn spacing_sets_the_count_per_loop() {
        let big: Vec<Point<2>> = square().iter().map(|p| p * 5.0).collect();
        let s = Surface::from_loops(&[square(), big]).unwrap();
        let r = resample_spaced(&s, 0.5).unwrap();
        let loops = r.loops().unwrap();
        // Perimeters 12 and 60: 24 and 120 vertices, each 0.5 apart.
        assert_eq!(
            loops.iter().map(|l| l.len()).collect::<Vec<_>>(),
            vec![24, 120]
        );
        let tiny = resample_spaced(&s, 100.0).unwrap();
        assert!(tiny
            .loops()
            .unwrap()
            .iter()
            .all(|l| l.len() == MIN_LOOP_VERTICES));
        assert!(resample_spaced(&s, 0.0).is_err());
        assert!(resample_spaced(&s, f64::NAN).is_err());
    }

    #[test]
    fn stride_rule() {
        let pts: Vec<Point<2>> = (0..10)
            .map(|i| Point::<2>::new(i as f64, (i * i) as f64))
            .collect();
        let r = stride_loop(&pts, 3, 3).unwrap();
        assert_eq!(r, vec![pts[3], pts[6], pts[9]]);
        assert!(stride_loop(&pts, 0, 4).is_err());
        assert!(stride_loop(&pts, 0, 0).is_err());
    }
}
