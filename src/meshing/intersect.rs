//! Self-intersections of a triangle surface, with exact predicates (Shewchuk's adaptive
//! `orient3d` / `orient2d` from the `robust` crate), so that touching counts as meeting and
//! no tolerance is involved.
//!
//! What is tested, for each pair of distinct triangles:
//! - no shared vertex: any common point, touching included (an edge or a vertex resting on
//!   the other triangle, coplanar overlap);
//! - one shared vertex `v`: any common point other than `v` (a triangle passing through the
//!   other, or two coplanar triangles overlapping in the corner at `v`);
//! - a shared edge: the two triangles lying in one plane on the same side of the edge (folded
//!   onto each other); otherwise two triangles on one edge meet only along it;
//! - the same three vertices: always reported.
//!
//! Vertices with exactly the same coordinates are one vertex (marching cubes, for one, repeats
//! the vertices where the level set is zero at a grid point); a triangle with two corners at
//! one vertex is a collapsed triangle of no area and is left out.
//!
//! Not tested: degenerate triangles (exactly collinear corners) where they share a vertex with
//! the other triangle, and pairs of two degenerate triangles; a degenerate triangle that
//! shares no vertex with a non-degenerate one is tested as the segment it is. They are counted
//! in [`SelfIntersections::degenerate`].
//!
//! Candidate pairs come from a uniform grid of cells about the size of the average triangle's
//! bounding box: each triangle is listed in the cells its box overlaps, and a pair is tested
//! only in the cell holding the lowest corner of the intersection of their boxes, so each pair
//! is tested once. Cells are processed in parallel.

use crate::geometry::{Point, Surface};
use rayon::prelude::*;
use robust::{orient2d, orient3d, Coord, Coord3D};

/// Two triangles of a surface that meet where they must not.
#[derive(Debug, Clone, PartialEq)]
pub struct TriangleContact {
    /// The first triangle (facet index, counted from 0 in the surface's order).
    pub a: usize,
    /// The second triangle (`b > a`).
    pub b: usize,
    /// A point where they meet (computed in floating point from the exact decision).
    pub point: Point<3>,
}

/// The result of [`self_intersections`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SelfIntersections {
    /// The number of pairs of triangles that meet where they must not.
    pub pairs: usize,
    /// The pair with the smallest `(a, b)`, if any.
    pub first: Option<TriangleContact>,
    /// Triangles with exactly collinear corners (partly untested, see the module docs).
    pub degenerate: usize,
}

/// Finds the pairs of triangles of `s` that intersect other than along their shared vertices
/// or edge (see the module docs for the exact rules).
pub fn self_intersections(s: &Surface<3>) -> SelfIntersections {
    let n = s.n_facets();
    // One index per distinct position (+0 and -0 alike).
    let mut first_at = std::collections::HashMap::with_capacity(s.points.len());
    let weld: Vec<u32> = s
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let k = [p.x, p.y, p.z].map(|x| (x + 0.0).to_bits());
            *first_at.entry(k).or_insert(i as u32)
        })
        .collect();
    let tris: Vec<Tri> = (0..n)
        .into_par_iter()
        .map(|f| {
            let idx = [s.facets[3 * f], s.facets[3 * f + 1], s.facets[3 * f + 2]];
            Tri::new(
                idx.map(|i| weld[i as usize]),
                idx.map(|i| s.points[i as usize]),
            )
        })
        .collect();
    let degenerate = tris.iter().filter(|t| t.axis.is_none()).count();
    let mut out = SelfIntersections {
        degenerate,
        ..Default::default()
    };
    if n < 2 {
        return out;
    }
    let grid = Grid::new(&tris);
    // (cell, triangle) for every cell a triangle's box overlaps, grouped by cell.
    let mut entries: Vec<(u64, u32)> = tris
        .par_iter()
        .enumerate()
        .filter(|(_, t)| !t.collapsed())
        .flat_map_iter(|(f, t)| {
            let (l, h) = (grid.cell(&t.lo), grid.cell(&t.hi));
            let g = &grid;
            (l[2]..=h[2]).flat_map(move |k| {
                (l[1]..=h[1])
                    .flat_map(move |j| (l[0]..=h[0]).map(move |i| (g.key([i, j, k]), f as u32)))
            })
        })
        .collect();
    entries.par_sort_unstable();
    let mut starts = vec![0usize];
    for e in 1..entries.len() {
        if entries[e].0 != entries[e - 1].0 {
            starts.push(e);
        }
    }
    starts.push(entries.len());
    let (pairs, first) = starts
        .par_windows(2)
        .map(|w| {
            let cell = &entries[w[0]..w[1]];
            let key = cell[0].0;
            let mut count = 0usize;
            let mut first: Option<TriangleContact> = None;
            for (i, &(_, a)) in cell.iter().enumerate() {
                let ta = &tris[a as usize];
                for &(_, b) in &cell[i + 1..] {
                    let tb = &tris[b as usize];
                    if !ta.boxes_meet(tb) {
                        continue;
                    }
                    let corner = [0, 1, 2].map(|k| ta.lo[k].max(tb.lo[k]));
                    if grid.key(grid.cell(&corner)) != key {
                        continue;
                    }
                    if let Some(point) = meet(ta, tb) {
                        count += 1;
                        if first.is_none() {
                            first = Some(TriangleContact {
                                a: a as usize,
                                b: b as usize,
                                point,
                            });
                        }
                    }
                }
            }
            (count, first)
        })
        .reduce(
            || (0, None),
            |(c1, f1), (c2, f2)| {
                let f = match (f1, f2) {
                    (Some(x), Some(y)) => Some(if (y.a, y.b) < (x.a, x.b) { y } else { x }),
                    (x, y) => x.or(y),
                };
                (c1 + c2, f)
            },
        );
    out.pairs = pairs;
    out.first = first;
    out
}

/// A triangle with its vertex indices, bounding box and the coordinate axis along which its
/// projection is non-degenerate (None: the corners are collinear).
struct Tri {
    idx: [u32; 3],
    p: [Point<3>; 3],
    lo: [f64; 3],
    hi: [f64; 3],
    axis: Option<usize>,
}

impl Tri {
    fn new(idx: [u32; 3], p: [Point<3>; 3]) -> Self {
        let lo = [0, 1, 2].map(|k| p[0][k].min(p[1][k]).min(p[2][k]));
        let hi = [0, 1, 2].map(|k| p[0][k].max(p[1][k]).max(p[2][k]));
        // The projection along the axis with the largest exact normal component.
        let axis = (0..3)
            .map(|k| (k, o2(&p[0], &p[1], &p[2], k).abs()))
            .filter(|&(_, a)| a > 0.0)
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(k, _)| k);
        Tri {
            idx,
            p,
            lo,
            hi,
            axis,
        }
    }

    /// Two corners at one vertex: no area, nothing to test.
    fn collapsed(&self) -> bool {
        let i = self.idx;
        i[0] == i[1] || i[1] == i[2] || i[0] == i[2]
    }

    fn boxes_meet(&self, o: &Tri) -> bool {
        (0..3).all(|k| self.lo[k] <= o.hi[k] && o.lo[k] <= self.hi[k])
    }
}

/// The uniform grid of candidate cells.
struct Grid {
    origin: [f64; 3],
    h: f64,
    dims: [u64; 3],
}

impl Grid {
    /// Cells the size of the average triangle box, coarsened while the triangles would be
    /// listed in more than 16 cells each on average (a few huge triangles).
    fn new(tris: &[Tri]) -> Self {
        let mut lo = tris[0].lo;
        let mut hi = tris[0].hi;
        let mut ext = 0.0;
        for t in tris {
            for k in 0..3 {
                lo[k] = lo[k].min(t.lo[k]);
                hi[k] = hi[k].max(t.hi[k]);
            }
            ext += (0..3).map(|k| t.hi[k] - t.lo[k]).fold(0.0, f64::max);
        }
        let size = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        let mut h = (ext / tris.len() as f64)
            .max(size * 1e-6)
            .max(f64::MIN_POSITIVE);
        let budget = 16 * tris.len() as u64 + 1024;
        loop {
            let g = Grid {
                origin: lo,
                h,
                dims: [0, 1, 2].map(|k| ((hi[k] - lo[k]) / h).floor() as u64 + 1),
            };
            let listed: u64 = tris
                .iter()
                .map(|t| {
                    let (a, b) = (g.cell(&t.lo), g.cell(&t.hi));
                    (0..3).map(|k| b[k] - a[k] + 1).product::<u64>()
                })
                .fold(0, u64::saturating_add);
            if listed <= budget || h >= size {
                return g;
            }
            h *= 2.0;
        }
    }

    fn cell(&self, x: &[f64; 3]) -> [u64; 3] {
        [0, 1, 2].map(|k| {
            let c = ((x[k] - self.origin[k]) / self.h).floor();
            (c.max(0.0) as u64).min(self.dims[k] - 1)
        })
    }

    fn key(&self, c: [u64; 3]) -> u64 {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }
}

fn c3(p: &Point<3>) -> Coord3D<f64> {
    Coord3D {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

fn o3(a: &Point<3>, b: &Point<3>, c: &Point<3>, d: &Point<3>) -> f64 {
    orient3d(c3(a), c3(b), c3(c), c3(d))
}

/// `p` projected along coordinate axis `axis` (the other two coordinates, in cyclic order).
fn proj(p: &Point<3>, axis: usize) -> Coord<f64> {
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    Coord { x: p[u], y: p[v] }
}

fn o2(a: &Point<3>, b: &Point<3>, c: &Point<3>, axis: usize) -> f64 {
    orient2d(proj(a, axis), proj(b, axis), proj(c, axis))
}

/// Whether `a` and `b` have strictly the same sign (both non-zero).
fn same_strict(a: f64, b: f64) -> bool {
    (a > 0.0 && b > 0.0) || (a < 0.0 && b < 0.0)
}

/// Whether `a` and `b` have strictly opposite signs.
fn opposite(a: f64, b: f64) -> bool {
    (a > 0.0 && b < 0.0) || (a < 0.0 && b > 0.0)
}

/// Whether three values have no two of strictly opposite sign.
fn no_opposite(s: [f64; 3]) -> bool {
    !(s.iter().any(|&x| x > 0.0) && s.iter().any(|&x| x < 0.0))
}

/// Where two triangles meet improperly (see the module docs), if they do.
fn meet(a: &Tri, b: &Tri) -> Option<Point<3>> {
    let shared: Vec<(usize, usize)> = (0..3)
        .flat_map(|i| (0..3).map(move |j| (i, j)))
        .filter(|&(i, j)| a.idx[i] == b.idx[j])
        .collect();
    match shared.len() {
        0 => meet_disjoint(a, b),
        1 => {
            let (ax, bx) = (a.axis?, b.axis?);
            let (i, j) = shared[0];
            let ea = [a.p[(i + 1) % 3], a.p[(i + 2) % 3]];
            let eb = [b.p[(j + 1) % 3], b.p[(j + 2) % 3]];
            segment_triangle(&ea[0], &ea[1], &b.p, bx)
                .or_else(|| segment_triangle(&eb[0], &eb[1], &a.p, ax))
        }
        2 => {
            let ax = a.axis?;
            b.axis?;
            let (i, j) = shared[0];
            let (u, w) = (&a.p[i], &a.p[shared[1].0]);
            let ra = &a.p[3 - i - shared[1].0];
            let rb = &b.p[3 - j - shared[1].1];
            if o3(u, w, ra, rb) != 0.0 || !same_strict(o2(u, w, ra, ax), o2(u, w, rb, ax)) {
                return None;
            }
            // Folded onto each other: report the apex inside the other triangle, or the
            // middle of the shared edge (in both).
            Some(if inside_2d(rb, &a.p, ax) {
                *rb
            } else if inside_2d(ra, &b.p, ax) {
                *ra
            } else {
                0.5 * (u + w)
            })
        }
        _ => Some((a.p[0] + a.p[1] + a.p[2]) / 3.0),
    }
}

/// Triangles without a shared vertex: do they have a common point? They do exactly when an
/// edge of one meets the other (closed) triangle.
fn meet_disjoint(a: &Tri, b: &Tri) -> Option<Point<3>> {
    let side = |t: &Tri, o: &Tri| o.p.map(|q| o3(&t.p[0], &t.p[1], &t.p[2], &q));
    let sa = b.axis.map(|_| side(b, a)); // a's corners against b's plane
    let sb = a.axis.map(|_| side(a, b));
    let apart = |s: &Option<[f64; 3]>| {
        s.is_some_and(|s| same_strict(s[0], s[1]) && same_strict(s[1], s[2]))
    };
    if apart(&sa) || apart(&sb) {
        return None;
    }
    let edges = |t: &Tri, o: &Tri, s: [f64; 3], axis: usize| {
        (0..3).find_map(|k| {
            let (p, q) = (&t.p[k], &t.p[(k + 1) % 3]);
            segment_triangle_with(p, q, s[k], s[(k + 1) % 3], &o.p, axis)
        })
    };
    let from_a = match (b.axis, sa) {
        (Some(ax), Some(s)) => edges(a, b, s, ax),
        _ => None,
    };
    from_a.or_else(|| match (a.axis, sb) {
        (Some(ax), Some(s)) => edges(b, a, s, ax),
        _ => None,
    })
}

/// Where segment `pq` meets the closed, non-degenerate triangle `t` (projected along `axis`
/// in the coplanar case), if it does.
fn segment_triangle(
    p: &Point<3>,
    q: &Point<3>,
    t: &[Point<3>; 3],
    axis: usize,
) -> Option<Point<3>> {
    let op = o3(&t[0], &t[1], &t[2], p);
    let oq = o3(&t[0], &t[1], &t[2], q);
    segment_triangle_with(p, q, op, oq, t, axis)
}

/// [`segment_triangle`] with the orientations of `p` and `q` against `t`'s plane given.
fn segment_triangle_with(
    p: &Point<3>,
    q: &Point<3>,
    op: f64,
    oq: f64,
    t: &[Point<3>; 3],
    axis: usize,
) -> Option<Point<3>> {
    if same_strict(op, oq) {
        return None;
    }
    if op == 0.0 && oq == 0.0 {
        return segment_triangle_2d(p, q, t, axis);
    }
    // The segment meets the plane in one point: inside the triangle exactly when the line
    // pq passes on no side of any of its edges.
    let s = [
        o3(p, q, &t[0], &t[1]),
        o3(p, q, &t[1], &t[2]),
        o3(p, q, &t[2], &t[0]),
    ];
    if !no_opposite(s) {
        return None;
    }
    Some(if op == 0.0 {
        *p
    } else if oq == 0.0 {
        *q
    } else {
        p + (q - p) * (op / (op - oq))
    })
}

/// Whether `x` lies in the closed triangle `t`, all in the plane, projected along `axis`.
fn inside_2d(x: &Point<3>, t: &[Point<3>; 3], axis: usize) -> bool {
    no_opposite([
        o2(&t[0], &t[1], x, axis),
        o2(&t[1], &t[2], x, axis),
        o2(&t[2], &t[0], x, axis),
    ])
}

/// Segment `pq` and triangle `t` in one plane, projected along `axis` (where `t` is not
/// degenerate): a common point, if any.
fn segment_triangle_2d(
    p: &Point<3>,
    q: &Point<3>,
    t: &[Point<3>; 3],
    axis: usize,
) -> Option<Point<3>> {
    if inside_2d(p, t, axis) {
        return Some(*p);
    }
    if inside_2d(q, t, axis) {
        return Some(*q);
    }
    // Neither end is in the triangle: the segment crosses an edge properly, or passes
    // through a corner.
    for k in 0..3 {
        let (e0, e1) = (&t[k], &t[(k + 1) % 3]);
        let d1 = o2(p, q, e0, axis);
        if d1 == 0.0 && between(p, q, e0, axis) {
            return Some(*e0);
        }
        let d2 = o2(p, q, e1, axis);
        let d3 = o2(e0, e1, p, axis);
        let d4 = o2(e0, e1, q, axis);
        if opposite(d1, d2) && opposite(d3, d4) {
            return Some(p + (q - p) * (d3 / (d3 - d4)));
        }
    }
    None
}

/// Whether `x`, on the line `pq`, lies between `p` and `q` (projected along `axis`).
fn between(p: &Point<3>, q: &Point<3>, x: &Point<3>, axis: usize) -> bool {
    let (p, q, x) = (proj(p, axis), proj(q, axis), proj(x, axis));
    p.x.min(q.x) <= x.x && x.x <= p.x.max(q.x) && p.y.min(q.y) <= x.y && x.y <= p.y.max(q.y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meshing::shapes::uv_sphere;

    fn surf(p: &[[f64; 3]], f: &[u32]) -> Surface<3> {
        Surface::new(
            p.iter()
                .map(|c| Point::<3>::new(c[0], c[1], c[2]))
                .collect(),
            f.to_vec(),
        )
        .unwrap()
    }

    #[test]
    fn two_crossing_triangles_are_found_with_a_point_on_both() {
        // A triangle in z = 0 and a second one whose lowest corner is at height `z` above the
        // first one's interior.
        let pair = |z: f64| {
            surf(
                &[
                    [0.0, 0.0, 0.0],
                    [2.0, 0.0, 0.0],
                    [0.0, 2.0, 0.0],
                    [0.5, 0.5, z],
                    [0.5, 0.5, 1.0],
                    [3.0, 3.0, 0.5],
                ],
                &[0, 1, 2, 3, 4, 5],
            )
        };
        let r = self_intersections(&pair(-1.0));
        assert_eq!(r.pairs, 1);
        let c = r.first.unwrap();
        assert_eq!((c.a, c.b), (0, 1));
        assert!(c.point.z.abs() < 1e-12 && c.point.x >= 0.0 && c.point.x + c.point.y <= 2.0);
        // Moved up so that the second only touches the first with a corner: still a contact.
        assert_eq!(self_intersections(&pair(0.0)).pairs, 1);
        // Lifted off: none.
        assert_eq!(self_intersections(&pair(1e-300)).pairs, 0);
    }

    #[test]
    fn coplanar_cases() {
        // Two overlapping coplanar triangles without a shared vertex.
        let p = [
            [0.0, 0.0, 1.0],
            [2.0, 0.0, 1.0],
            [0.0, 2.0, 1.0],
            [1.0, 1.0, 1.0],
            [3.0, 1.0, 1.0],
            [1.0, 3.0, 1.0],
        ];
        assert_eq!(self_intersections(&surf(&p, &[0, 1, 2, 3, 4, 5])).pairs, 1);
        // Sharing vertex 0, one inside the other's corner.
        let q = [
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [1.0, 0.5, 0.0],
            [0.5, 1.0, 0.0],
            [-1.0, -1.0, 0.0],
        ];
        assert_eq!(self_intersections(&surf(&q, &[0, 1, 2, 0, 3, 4])).pairs, 1);
        // Sharing vertex 0, opposite corners (a bow tie): fine.
        let r = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
        ];
        assert_eq!(self_intersections(&surf(&r, &[0, 1, 2, 0, 3, 4])).pairs, 0);
        // Sharing an edge: flat (fine), folded onto each other (reported), or bent (fine).
        let e = |z: f64, y: f64| {
            surf(
                &[
                    [0.0, 0.0, 0.0],
                    [1.0, 0.0, 0.0],
                    [0.3, 1.0, 0.0],
                    [0.6, y, z],
                ],
                &[0, 1, 2, 1, 0, 3],
            )
        };
        assert_eq!(self_intersections(&e(0.0, -1.0)).pairs, 0);
        assert_eq!(self_intersections(&e(0.0, 0.5)).pairs, 1);
        assert_eq!(self_intersections(&e(0.1, 0.5)).pairs, 0);
        // The same triangle twice.
        let d = surf(&r[..3], &[0, 1, 2, 2, 1, 0]);
        assert_eq!(self_intersections(&d).pairs, 1);
    }

    /// The regular octahedron with radius 1, outward counter-clockwise triangles.
    fn octahedron() -> (Vec<[f64; 3]>, Vec<u32>) {
        let p = vec![
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ];
        let f = vec![
            0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5,
        ];
        (p, f)
    }

    #[test]
    fn closed_tetrahedron_and_octahedron_are_clean_until_a_vertex_is_pushed_through() {
        let tet = surf(
            &[
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            &[0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3],
        );
        assert!(tet.is_closed_and_oriented());
        assert_eq!(self_intersections(&tet), SelfIntersections::default());
        let (mut p, f) = octahedron();
        assert_eq!(self_intersections(&surf(&p, &f)).pairs, 0);
        // The top vertex pushed out through the opposite face (0, 3, 5), x - y - z = 1: the
        // edges from vertices 1 and 2 to it pierce that face.
        p[4] = [0.5, -0.5, -0.5];
        let s = surf(&p, &f);
        assert!(crate::meshing::is_closed(&s));
        let r = self_intersections(&s);
        assert!(r.pairs > 0);
        let c = r.first.unwrap();
        // An upper triangle (0..4, around vertex 4) against a lower one (4..8).
        assert!(c.a < 4 && c.b >= 4, "{c:?}");
        // Pushed exactly onto that face: touching counts.
        p[4] = [0.5, -0.25, -0.25];
        assert!(self_intersections(&surf(&p, &f)).pairs > 0);
    }

    #[test]
    fn a_sphere_is_clean_and_a_dent_through_it_is_not() {
        let s = uv_sphere(Point::<3>::zeros(), 1.0, 40, 80);
        assert_eq!(self_intersections(&s), SelfIntersections::default());
        // Two spheres overlapping.
        let mut t = s.clone();
        let n = t.points.len() as u32;
        t.points
            .extend(s.points.iter().map(|p| p + Point::<3>::new(1.0, 0.0, 0.0)));
        t.facets.extend(s.facets.iter().map(|&i| i + n));
        let r = self_intersections(&t);
        assert!(r.pairs > 80, "{r:?}");
        let c = r.first.unwrap();
        assert!(c.a < s.n_facets() && c.b >= s.n_facets());
        assert!((c.point.norm() - 1.0).abs() < 0.01, "{c:?}");
        // Nested: fine.
        let mut u = s.clone();
        u.points.extend(s.points.iter().map(|p| 0.5 * p));
        u.facets.extend(s.facets.iter().map(|&i| i + n));
        assert_eq!(self_intersections(&u).pairs, 0);
    }

    #[test]
    fn a_sphere_of_100k_triangles() {
        let s = uv_sphere(Point::<3>::zeros(), 1.0, 225, 224);
        assert!(s.n_facets() > 100_000);
        let t = std::time::Instant::now();
        let r = self_intersections(&s);
        // `cargo test --release --lib a_sphere_of_100k -- --nocapture` prints the time.
        println!(
            "self_intersections: {} triangles in {:.3} s",
            s.n_facets(),
            t.elapsed().as_secs_f64()
        );
        assert_eq!(r, SelfIntersections::default());
    }

    #[test]
    fn degenerate_triangles_are_counted() {
        let s = surf(
            &[
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [2.0, 0.0, 0.0],
                [0.5, -1.0, -1.0],
                [0.5, 1.0, -1.0],
                [0.5, 0.0, 2.0],
            ],
            &[0, 1, 2, 3, 4, 5],
        );
        let r = self_intersections(&s);
        // The segment 0..2 passes through the second triangle.
        assert_eq!((r.degenerate, r.pairs), (1, 1));
    }

    #[test]
    fn repeated_vertices_are_one_and_collapsed_triangles_are_left_out() {
        // A closed tetrahedron whose vertex 3 is repeated as 4 (one face uses the copy), plus
        // a collapsed triangle at vertex 0 (as marching cubes makes at a zero grid point).
        let s = surf(
            &[
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
                [0.0, 0.0, 1.0],
                [0.0, 0.0, 0.0],
                [0.0, 0.0, 0.0],
            ],
            &[0, 2, 1, 0, 1, 3, 0, 4, 2, 1, 2, 3, 0, 5, 6],
        );
        let r = self_intersections(&s);
        assert_eq!(r.pairs, 0, "{r:?}");
        // A real crossing is still found with a repeated vertex around.
        let s = surf(
            &[
                [0.0, 0.0, 0.0],
                [2.0, 0.0, 0.0],
                [0.0, 2.0, 0.0],
                [0.5, 0.5, -1.0],
                [0.5, 0.5, 1.0],
                [0.6, 0.4, 1.0],
                [0.0, 0.0, 0.0],
            ],
            &[0, 1, 2, 3, 4, 5, 6, 1, 2],
        );
        assert!(self_intersections(&s).pairs >= 1);
    }
}
