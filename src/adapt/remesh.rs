//! Whole-domain remeshing at a topology event, and the transfer of what is tracked from the
//! old mesh to the new one.
//!
//! The new mesh (made by the initial mesher from the current time's level set) knows where
//! its points are now; the transfer says where each of them was at the first scan, so that the
//! displacement since the first scan stays defined across the event:
//! - a new interior vertex inside a cell of the old mesh takes the barycentric interpolation
//!   of the old vertices' first-scan positions (exact for an affine motion);
//! - a new boundary vertex, and an interior vertex outside the old mesh (where a ventricle
//!   shrank into the old hole, or the brain grew), takes the interpolation at its nearest
//!   point on the old boundary, along the old boundary facet.
//!
//! Each component of the new boundary is also said to come from the old boundary components
//! its points are nearest to: which parts came from which.

use crate::geometry::{Dim, Dimension, Mesh, Point, Surface};
use crate::Result;

/// A tracked mesh: where its points are now and were at the first scan, and its boundary
/// surface (boundary and interfaces) with the mesh vertex of every surface point.
#[derive(Debug, Clone, Copy)]
pub struct Tracked<'a, const D: usize> {
    /// The mesh now.
    pub mesh: &'a Mesh<D>,
    /// Every mesh point's position at the first scan.
    pub initial_points: &'a [Point<D>],
    /// The boundary surface.
    pub boundary: &'a Surface<D>,
    /// The mesh vertex of every surface point.
    pub vertex_of: &'a [u32],
}

/// What the transfer made for a new mesh.
#[derive(Debug, Clone)]
pub struct Transferred<const D: usize> {
    /// Every new mesh point's position at the first scan.
    pub initial_points: Vec<Point<D>>,
    /// Per new surface point: its nearest point on the old boundary (where it came from).
    pub previous: Vec<Point<D>>,
    /// New points located in an old cell (the others took the old boundary's values).
    pub located: usize,
    /// Per new boundary component: the old boundary components its points are nearest to,
    /// most points first.
    pub parents: Vec<Vec<u32>>,
    /// Largest distance of a new surface point to the old boundary (world units).
    pub largest_gap: f64,
}

/// A uniform grid of buckets over the bounding boxes of simplices, for point location and
/// nearest-facet queries.
struct Buckets<const D: usize> {
    lo: Point<D>,
    h: f64,
    n: [usize; D],
    items: Vec<Vec<u32>>,
}

impl<const D: usize> Buckets<D> {
    /// Buckets of side about the mean simplex size over `simplices` (`k` point indices each).
    fn new(points: &[Point<D>], simplices: &[u32], k: usize) -> Self {
        let (mut lo, mut hi) = (
            Point::<D>::repeat(f64::INFINITY),
            Point::<D>::repeat(f64::MIN),
        );
        let mut size = 0.0;
        let count = (simplices.len() / k).max(1);
        for s in simplices.chunks_exact(k) {
            let (a, b) = bbox(points, s);
            lo = lo.inf(&a);
            hi = hi.sup(&b);
            size += (b - a).norm();
        }
        let mut h = (size / count as f64).max(1e-12);
        let per_axis = |h: f64| -> [usize; D] {
            std::array::from_fn(|a| (((hi[a] - lo[a]) / h).ceil() as usize).max(1))
        };
        // At most a few buckets per simplex.
        while per_axis(h).iter().product::<usize>() > 4 * count + 64 {
            h *= 1.5;
        }
        let n = per_axis(h);
        let mut out = Buckets {
            lo,
            h,
            n,
            items: vec![Vec::new(); n.iter().product()],
        };
        for (i, s) in simplices.chunks_exact(k).enumerate() {
            let (a, b) = bbox(points, s);
            let (ca, cb) = (out.cell_of(&a), out.cell_of(&b));
            out.for_range(ca, cb, |slot| slot.push(i as u32));
        }
        out
    }

    /// The bucket coordinates of `x`, clamped to the grid.
    fn cell_of(&self, x: &Point<D>) -> [usize; D] {
        std::array::from_fn(|a| {
            let c = ((x[a] - self.lo[a]) / self.h).floor();
            (c.max(0.0) as usize).min(self.n[a] - 1)
        })
    }

    /// Calls `f` on every bucket of the box `[a, b]` of bucket coordinates.
    fn for_range(&mut self, a: [usize; D], b: [usize; D], mut f: impl FnMut(&mut Vec<u32>)) {
        let mut c = a;
        loop {
            let mut idx = 0;
            for ax in (0..D).rev() {
                idx = idx * self.n[ax] + c[ax];
            }
            f(&mut self.items[idx]);
            let mut ax = 0;
            loop {
                if ax == D {
                    return;
                }
                if c[ax] < b[ax] {
                    c[ax] += 1;
                    break;
                }
                c[ax] = a[ax];
                ax += 1;
            }
        }
    }

    /// The simplices in the buckets within `ring` buckets of `x`'s.
    fn near(&mut self, x: &Point<D>, ring: usize) -> Vec<u32> {
        let c = self.cell_of(x);
        let a = std::array::from_fn(|ax| c[ax].saturating_sub(ring));
        let b = std::array::from_fn(|ax| (c[ax] + ring).min(self.n[ax] - 1));
        let mut out = Vec::new();
        self.for_range(a, b, |slot| out.extend_from_slice(slot));
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Rings needed to cover the whole grid.
    fn max_ring(&self) -> usize {
        self.n.iter().copied().max().unwrap_or(1)
    }
}

fn bbox<const D: usize>(points: &[Point<D>], s: &[u32]) -> (Point<D>, Point<D>) {
    let mut a = points[s[0] as usize];
    let mut b = a;
    for &v in &s[1..] {
        a = a.inf(&points[v as usize]);
        b = b.sup(&points[v as usize]);
    }
    (a, b)
}

/// The barycentric coordinates of `x` in the cell with corners `c` (`D + 1` points); `None`
/// for a degenerate cell.
pub fn barycentric<const D: usize>(c: &[Point<D>], x: &Point<D>) -> Option<Vec<f64>>
where
    Dim<D>: Dimension<D>,
{
    let inv = crate::geometry::jacobian(c).try_inverse()?;
    let l = inv * (x - c[0]);
    let mut out = vec![1.0 - l.sum()];
    out.extend(l.iter());
    Some(out)
}

/// The nearest point to `x` on the simplex with corners `c` (any count up to `D + 1`), as
/// weights of the corners: the nearest of the projections on the affine hulls of every
/// subset of corners that fall inside their subset.
pub fn nearest_on_simplex<const D: usize>(c: &[Point<D>], x: &Point<D>) -> Vec<f64> {
    let k = c.len();
    let mut best = (f64::INFINITY, vec![0.0; k]);
    for subset in 1u32..(1 << k) {
        let idx: Vec<usize> = (0..k).filter(|&i| subset & (1 << i) != 0).collect();
        let Some(w) = project_on_hull(&idx.iter().map(|&i| c[i]).collect::<Vec<_>>(), x) else {
            continue;
        };
        if w.iter().any(|&v| v < -1e-12) {
            continue;
        }
        let p: Point<D> = idx.iter().zip(&w).map(|(&i, &v)| c[i] * v).sum();
        let d = (p - x).norm_squared();
        if d < best.0 {
            let mut full = vec![0.0; k];
            idx.iter().zip(&w).for_each(|(&i, &v)| full[i] = v);
            best = (d, full);
        }
    }
    best.1
}

/// The weights of the projection of `x` on the affine hull of the points `c`; `None` when
/// they are affinely dependent.
fn project_on_hull<const D: usize>(c: &[Point<D>], x: &Point<D>) -> Option<Vec<f64>> {
    let m = c.len() - 1;
    if m == 0 {
        return Some(vec![1.0]);
    }
    let e: Vec<Point<D>> = c[1..].iter().map(|p| p - c[0]).collect();
    let g = nalgebra::DMatrix::from_fn(m, m, |i, j| e[i].dot(&e[j]));
    let b = nalgebra::DVector::from_fn(m, |i, _| e[i].dot(&(x - c[0])));
    let l = g.lu().solve(&b)?;
    let mut w = vec![1.0 - l.sum()];
    w.extend(l.iter());
    Some(w)
}

/// The old boundary with its facets bucketed, for nearest-point queries.
struct OldBoundary<'a, const D: usize> {
    surface: &'a Surface<D>,
    /// Every surface point's first-scan position.
    initial: Vec<Point<D>>,
    /// Per surface point: its component.
    component: Vec<u32>,
    buckets: Buckets<D>,
}

impl<const D: usize> OldBoundary<'_, D>
where
    Dim<D>: Dimension<D>,
{
    /// The nearest point on the old boundary to `x`: the point, its first-scan position and
    /// the component of the facet's first corner.
    fn nearest(&mut self, x: &Point<D>) -> (Point<D>, Point<D>, u32) {
        let s = self.surface;
        let mut best = (f64::INFINITY, *x, *x, 0);
        let mut ring = 0;
        loop {
            for f in self.buckets.near(x, ring) {
                let fv = s.facet(f as usize);
                let c: Vec<Point<D>> = fv.iter().map(|&v| s.points[v as usize]).collect();
                let w = nearest_on_simplex(&c, x);
                let p: Point<D> = c.iter().zip(&w).map(|(p, &v)| p * v).sum();
                let d = (p - x).norm();
                if d < best.0 {
                    let x0: Point<D> = fv
                        .iter()
                        .zip(&w)
                        .map(|(&v, &wv)| self.initial[v as usize] * wv)
                        .sum();
                    best = (d, p, x0, self.component[fv[0] as usize]);
                }
            }
            // Every facet within `ring * h` of x's bucket has been seen.
            if best.0 <= ring as f64 * self.buckets.h || ring > self.buckets.max_ring() {
                return (best.1, best.2, best.3);
            }
            ring += 1;
        }
    }
}

/// Transfers the first-scan positions of `old` to the new mesh `new_mesh` whose boundary is
/// `new_boundary` (`new_vertex_of`: the mesh vertex of every surface point); see the module
/// documentation for the rule.
pub fn transfer<const D: usize>(
    old: &Tracked<'_, D>,
    new_mesh: &Mesh<D>,
    new_boundary: &Surface<D>,
    new_vertex_of: &[u32],
) -> Result<Transferred<D>>
where
    Dim<D>: Dimension<D>,
{
    let mut old_b = old_boundary(old);
    let mut cells = Buckets::new(&old.mesh.points, &old.mesh.cells, D + 1);
    let mut initial = vec![Point::<D>::zeros(); new_mesh.n_points()];
    let mut done = vec![false; new_mesh.n_points()];
    let mut previous = Vec::with_capacity(new_boundary.points.len());
    let (new_comp, n_new) = point_components(new_boundary);
    let mut votes = vec![std::collections::BTreeMap::<u32, usize>::new(); n_new];
    let mut largest_gap = 0.0f64;
    for (i, &v) in new_vertex_of.iter().enumerate() {
        let x = new_mesh.points[v as usize];
        let (p, x0, c) = old_b.nearest(&x);
        largest_gap = largest_gap.max((p - x).norm());
        previous.push(p);
        initial[v as usize] = x0;
        done[v as usize] = true;
        *votes[new_comp[i] as usize].entry(c).or_default() += 1;
    }
    let mut located = 0;
    for v in 0..new_mesh.n_points() {
        if done[v] {
            continue;
        }
        let x = new_mesh.points[v];
        initial[v] = match locate(old, &mut cells, &x) {
            Some(x0) => {
                located += 1;
                x0
            }
            None => old_b.nearest(&x).1,
        };
    }
    let parents = votes
        .into_iter()
        .map(|m| {
            let mut v: Vec<(u32, usize)> = m.into_iter().collect();
            v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
            v.into_iter().map(|(c, _)| c).collect()
        })
        .collect();
    Ok(Transferred {
        initial_points: initial,
        previous,
        located,
        parents,
        largest_gap,
    })
}

/// The old boundary, its surface points' first-scan positions and components, bucketed.
fn old_boundary<'a, const D: usize>(old: &Tracked<'a, D>) -> OldBoundary<'a, D>
where
    Dim<D>: Dimension<D>,
{
    let s = old.boundary;
    let initial = old
        .vertex_of
        .iter()
        .map(|&v| old.initial_points[v as usize])
        .collect();
    OldBoundary {
        surface: s,
        initial,
        component: point_components(s).0,
        buckets: Buckets::new(&s.points, &s.facets, D),
    }
}

/// The first-scan position of `x` by barycentric interpolation in the old cell holding it.
fn locate<const D: usize>(
    old: &Tracked<'_, D>,
    cells: &mut Buckets<D>,
    x: &Point<D>,
) -> Option<Point<D>>
where
    Dim<D>: Dimension<D>,
{
    let m = old.mesh;
    for c in cells.near(x, 0) {
        let cell = m.cell(c as usize);
        let corners: Vec<Point<D>> = cell.iter().map(|&v| m.points[v as usize]).collect();
        let Some(l) = barycentric(&corners, x) else {
            continue;
        };
        if l.iter().all(|&v| v >= -1e-9) {
            return Some(
                cell.iter()
                    .zip(&l)
                    .map(|(&v, &w)| old.initial_points[v as usize] * w)
                    .sum(),
            );
        }
    }
    None
}

/// Per surface point: its component (as [`Surface::components`] numbers them), and the count.
pub fn point_components<const D: usize>(s: &Surface<D>) -> (Vec<u32>, usize)
where
    Dim<D>: Dimension<D>,
{
    let (per_facet, n) = s.components();
    let mut out = vec![0u32; s.points.len()];
    for (f, &c) in per_facet.iter().enumerate() {
        for &v in s.facet(f) {
            out[v as usize] = c;
        }
    }
    (out, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_point_on_a_segment_and_a_triangle() {
        let s = [Point::<2>::new(0.0, 0.0), Point::<2>::new(2.0, 0.0)];
        let w = nearest_on_simplex(&s, &Point::<2>::new(0.5, 1.0));
        assert!((w[0] - 0.75).abs() < 1e-12 && (w[1] - 0.25).abs() < 1e-12);
        let w = nearest_on_simplex(&s, &Point::<2>::new(3.0, 1.0));
        assert_eq!(w, vec![0.0, 1.0]);
        let t = [
            Point::<3>::new(0.0, 0.0, 0.0),
            Point::<3>::new(1.0, 0.0, 0.0),
            Point::<3>::new(0.0, 1.0, 0.0),
        ];
        let w = nearest_on_simplex(&t, &Point::<3>::new(0.2, 0.3, 5.0));
        assert!((w[1] - 0.2).abs() < 1e-12 && (w[2] - 0.3).abs() < 1e-12);
        let w = nearest_on_simplex(&t, &Point::<3>::new(1.0, 1.0, -1.0));
        assert!((w[1] - 0.5).abs() < 1e-12 && (w[2] - 0.5).abs() < 1e-12 && w[0].abs() < 1e-12);
    }
}
