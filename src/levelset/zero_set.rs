//! True distances to a zero level set: the contour of a level set ([`super::contour`]) with a
//! bucket grid over its facets, so that the distance of a point to the front is the Euclidean
//! distance to the nearest facet, not `|phi| / |grad phi|` of an interpolant (which a plateau or
//! a saddle of the level set turns into any number).

use std::collections::HashMap;

use super::Contour;
use crate::geometry::{Dim, Dimension, Point, Surface};
use crate::image::Volume;
use crate::Result;

/// The zero set of a level set as its contour, searchable by position.
#[derive(Debug, Clone)]
pub struct ZeroSet<const D: usize> {
    /// The contour (closed polylines in 2D, a closed triangle surface in 3D).
    pub surface: Surface<D>,
    /// Bucket edge length (world units).
    cell: f64,
    /// Facets overlapping each bucket.
    buckets: HashMap<[i64; 3], Vec<u32>>,
    /// Lowest and highest occupied bucket per axis: the search stops beyond them.
    range: ([i64; 3], [i64; 3]),
}

fn bucket_of<const D: usize>(x: &Point<D>, cell: f64) -> [i64; 3] {
    let mut b = [0i64; 3];
    for a in 0..D {
        b[a] = (x[a] / cell).floor() as i64;
    }
    b
}

impl<const D: usize> ZeroSet<D>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    /// The zero set of `phi` (`< 0` inside), bucketed at twice the smallest voxel size.
    pub fn of(phi: &Volume) -> Result<Self> {
        let surface = super::contour::<D>(phi, 0.0)?;
        Ok(Self::from_surface(surface, 2.0 * super::min_spacing(phi)))
    }

    /// A surface bucketed at `cell` (world units, positive).
    pub fn from_surface(surface: Surface<D>, cell: f64) -> Self {
        let mut buckets: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
        for (fi, f) in surface.facets.chunks_exact(D).enumerate() {
            let (mut a, mut b) = ([i64::MAX; 3], [i64::MIN; 3]);
            for &v in f {
                let q = bucket_of(&surface.points[v as usize], cell);
                for ax in 0..3 {
                    a[ax] = a[ax].min(q[ax]);
                    b[ax] = b[ax].max(q[ax]);
                }
            }
            for ax in 0..3 {
                lo[ax] = lo[ax].min(a[ax]);
                hi[ax] = hi[ax].max(b[ax]);
            }
            for k in a[2]..=b[2] {
                for j in a[1]..=b[1] {
                    for i in a[0]..=b[0] {
                        buckets.entry([i, j, k]).or_default().push(fi as u32);
                    }
                }
            }
        }
        ZeroSet {
            surface,
            cell,
            buckets,
            range: (lo, hi),
        }
    }

    /// The nearest point of the zero set to `x` and its distance; `None` for an empty set.
    pub fn nearest(&self, x: &Point<D>) -> Option<(Point<D>, f64)> {
        let c = bucket_of(x, self.cell);
        let (lo, hi) = self.range;
        let reach = (0..D)
            .map(|a| (c[a] - lo[a]).abs().max((hi[a] - c[a]).abs()))
            .max()?;
        let mut best: Option<(Point<D>, f64)> = None;
        for r in 0..=reach {
            // Every point of ring r is at least (r - 1) cells away from x.
            if best.is_some_and(|b| b.1 < (r - 1) as f64 * self.cell) {
                break;
            }
            self.scan_ring(x, c, r, &mut best);
        }
        best
    }

    /// Updates `best` with the facets of the buckets at Chebyshev distance `r` from `c`.
    fn scan_ring(&self, x: &Point<D>, c: [i64; 3], r: i64, best: &mut Option<(Point<D>, f64)>) {
        let span = |a: usize| if a < D { -r..=r } else { 0..=0 };
        for dk in span(2) {
            for dj in span(1) {
                for di in span(0) {
                    let d = [di, dj, dk];
                    if d.iter().map(|v| v.abs()).max() != Some(r) {
                        continue;
                    }
                    let key = [c[0] + di, c[1] + dj, c[2] + dk];
                    let Some(list) = self.buckets.get(&key) else {
                        continue;
                    };
                    for &fi in list {
                        let f = self.surface.facet(fi as usize);
                        let v: [Point<D>; D] =
                            std::array::from_fn(|k| self.surface.points[f[k] as usize]);
                        let p = closest_on_simplex(x, &v);
                        let dist = (p - x).norm();
                        if best.is_none_or(|b| dist < b.1) {
                            *best = Some((p, dist));
                        }
                    }
                }
            }
        }
    }

    /// The distance of `x` to the zero set (infinite for an empty set).
    pub fn distance(&self, x: &Point<D>) -> f64 {
        self.nearest(x).map_or(f64::INFINITY, |b| b.1)
    }
}

/// The closest point to `x` of the simplex with corners `v` (1 to 3 points in any dimension;
/// of more, the first three): the projection on its affine hull when that falls inside, else
/// the closest point of the nearest face (a degenerate simplex is its faces). On the stack: it
/// runs for every facet near every carried point.
pub fn closest_on_simplex<const D: usize>(x: &Point<D>, v: &[Point<D>]) -> Point<D> {
    match v {
        [] => *x,
        [a] => *a,
        [a, b] => closest_on_segment(x, a, b),
        [a, b, c, ..] => closest_on_triangle(x, a, b, c),
    }
}

/// [`closest_on_simplex`] of the segment `a b`.
fn closest_on_segment<const D: usize>(x: &Point<D>, a: &Point<D>, b: &Point<D>) -> Point<D> {
    let (e, r) = (b - a, x - a);
    let g = e.norm_squared();
    if g > 0.0 {
        let t = e.dot(&r) / g;
        if (0.0..=1.0).contains(&t) {
            return a + e * t;
        }
    }
    nearer(x, *a, *b)
}

/// [`closest_on_simplex`] of the triangle `a b c`.
fn closest_on_triangle<const D: usize>(
    x: &Point<D>,
    a: &Point<D>,
    b: &Point<D>,
    c: &Point<D>,
) -> Point<D> {
    let (e0, e1, r) = (b - a, c - a, x - a);
    // Barycentric coordinates of the projection: the 2 x 2 Gram system.
    let (g00, g01, g11) = (e0.norm_squared(), e0.dot(&e1), e1.norm_squared());
    let det = g00 * g11 - g01 * g01;
    if det > 1e-14 * g00 * g11 {
        let (p, q) = (e0.dot(&r), e1.dot(&r));
        let (s, t) = ((g11 * p - g01 * q) / det, (g00 * q - g01 * p) / det);
        if s >= 0.0 && t >= 0.0 && s + t <= 1.0 {
            return a + e0 * s + e1 * t;
        }
    }
    // Outside (or degenerate): the best of the sides, the first on a tie.
    let sides = [
        closest_on_segment(x, b, c),
        closest_on_segment(x, a, c),
        closest_on_segment(x, a, b),
    ];
    let d = |p: &Point<D>| (p - x).norm_squared();
    sides[1..]
        .iter()
        .fold(sides[0], |best, p| if d(p) < d(&best) { *p } else { best })
}

/// Whichever of `a` and `b` is nearer `x` (`b` on a tie, as before the stack version).
fn nearer<const D: usize>(x: &Point<D>, a: Point<D>, b: Point<D>) -> Point<D> {
    if (a - x).norm_squared() < (b - x).norm_squared() {
        a
    } else {
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::levelset::signed_distance;

    #[test]
    fn closest_points_of_segments_and_triangles() {
        let s = [Point::<2>::new(0.0, 0.0), Point::<2>::new(2.0, 0.0)];
        let p = closest_on_simplex(&Point::<2>::new(1.0, 3.0), &s);
        assert!((p - Point::<2>::new(1.0, 0.0)).norm() < 1e-12);
        let p = closest_on_simplex(&Point::<2>::new(-1.0, 1.0), &s);
        assert!((p - s[0]).norm() < 1e-12);
        let t = [
            Point::<3>::new(0.0, 0.0, 0.0),
            Point::<3>::new(1.0, 0.0, 0.0),
            Point::<3>::new(0.0, 1.0, 0.0),
        ];
        let p = closest_on_simplex(&Point::<3>::new(0.2, 0.3, 5.0), &t);
        assert!((p - Point::<3>::new(0.2, 0.3, 0.0)).norm() < 1e-12);
        let p = closest_on_simplex(&Point::<3>::new(1.0, 1.0, -1.0), &t);
        assert!((p - Point::<3>::new(0.5, 0.5, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn closest_points_of_degenerate_simplices_and_beyond_a_corner() {
        let (a, b) = (
            Point::<3>::new(0.0, 0.0, 0.0),
            Point::<3>::new(2.0, 0.0, 0.0),
        );
        let x = Point::<3>::new(3.0, 1.0, 0.0);
        // A collinear triangle is its longest side; a point beyond a corner gets the corner.
        let flat = [a, Point::<3>::new(1.0, 0.0, 0.0), b];
        assert!((closest_on_simplex(&x, &flat) - b).norm() < 1e-12);
        let t = [a, b, Point::<3>::new(0.0, 2.0, 0.0)];
        let p = closest_on_simplex(&Point::<3>::new(3.0, -1.0, 4.0), &t);
        assert!((p - b).norm() < 1e-12);
        // A segment of one point is that point.
        assert!((closest_on_simplex(&x, &[a, a]) - a).norm() < 1e-12);
    }

    #[test]
    fn distance_to_a_circle_is_euclidean_everywhere() {
        // A disc of radius 10: the distance of any point, near or far from the front (where a
        // level set may be flat), is ||x - c| - r| up to the polygon's chords.
        let mut m = Volume::filled([48, 48, 1], 0.0);
        for j in 0..48 {
            for i in 0..48 {
                let d = ((i as f64 - 24.0).powi(2) + (j as f64 - 24.0).powi(2)).sqrt();
                let idx = m.index(i, j, 0);
                m.data[idx] = (d < 10.0) as u8 as f32;
            }
        }
        let z = ZeroSet::<2>::of(&signed_distance(&m).unwrap()).unwrap();
        for (x, y) in [(24.0, 24.0), (0.0, 0.0), (30.0, 24.5), (47.0, 10.0)] {
            let p = Point::<2>::new(x, y);
            let exact = ((x - 24.0f64).hypot(y - 24.0) - 10.0).abs();
            let d = z.distance(&p);
            assert!((d - exact).abs() < 0.6, "{x} {y}: {d} vs {exact}");
            // The brute force over every facet agrees.
            let brute = z
                .surface
                .facets
                .chunks_exact(2)
                .map(|f| {
                    let v = [
                        z.surface.points[f[0] as usize],
                        z.surface.points[f[1] as usize],
                    ];
                    (closest_on_simplex(&p, &v) - p).norm()
                })
                .fold(f64::INFINITY, f64::min);
            assert!((d - brute).abs() < 1e-12, "{d} vs {brute}");
        }
    }
}
