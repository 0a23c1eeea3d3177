//! The 2D meshing domain: closed boundary loops checked for being simple, non-crossing and
//! consistently nested before any triangulation is attempted, so that bad input gives a clear
//! error instead of a panic deep inside the triangulator.

use super::MeshingError;
use crate::geometry::{Point, Surface};
use crate::Result;
use robust::{orient2d, Coord};

/// A validated planar domain: the loops of a [`Surface<2>`] with their nesting.
///
/// The nesting depth of a loop is the number of other loops enclosing it. Loops at even depth
/// (0 = the outer brain boundary) run counter-clockwise and bound tissue on their left; loops
/// at odd depth (the ventricles) run clockwise and are holes in the tissue.
#[derive(Debug, Clone)]
pub struct Domain {
    /// Point indices of each loop, in order (the closing segment is implied).
    pub loops: Vec<Vec<u32>>,
    /// Nesting depth of each loop.
    pub depth: Vec<usize>,
    /// The loop each point belongs to.
    pub loop_of: Vec<u32>,
}

fn coord(p: &Point<2>) -> Coord<f64> {
    Coord { x: p[0], y: p[1] }
}

/// Sign of the orientation of `c` relative to the directed line `a -> b` (exact predicate).
fn orient(a: &Point<2>, b: &Point<2>, c: &Point<2>) -> f64 {
    orient2d(coord(a), coord(b), coord(c))
}

/// Whether `c`, known to be collinear with `a`-`b`, lies within the closed segment's box.
fn on_segment(a: &Point<2>, b: &Point<2>, c: &Point<2>) -> bool {
    c[0] >= a[0].min(b[0])
        && c[0] <= a[0].max(b[0])
        && c[1] >= a[1].min(b[1])
        && c[1] <= a[1].max(b[1])
}

/// Whether the closed segments `p1`-`p2` and `q1`-`q2` share any point (exact).
fn segments_intersect(p1: &Point<2>, p2: &Point<2>, q1: &Point<2>, q2: &Point<2>) -> bool {
    let d1 = orient(q1, q2, p1);
    let d2 = orient(q1, q2, p2);
    let d3 = orient(p1, p2, q1);
    let d4 = orient(p1, p2, q2);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_segment(q1, q2, p1))
        || (d2 == 0.0 && on_segment(q1, q2, p2))
        || (d3 == 0.0 && on_segment(p1, p2, q1))
        || (d4 == 0.0 && on_segment(p1, p2, q2))
}

/// Signed area of a loop (positive when counter-clockwise).
pub fn loop_area(points: &[Point<2>], l: &[u32]) -> f64 {
    let mut s = 0.0;
    for i in 0..l.len() {
        let a = points[l[i] as usize];
        let b = points[l[(i + 1) % l.len()] as usize];
        s += a[0] * b[1] - b[0] * a[1];
    }
    0.5 * s
}

/// Whether `p` is strictly inside the loop `l` (even-odd rule; `p` is known not to lie on it).
fn inside(points: &[Point<2>], l: &[u32], p: &Point<2>) -> bool {
    let mut c = false;
    let n = l.len();
    for i in 0..n {
        let a = points[l[i] as usize];
        let b = points[l[(i + 1) % n] as usize];
        if (a[1] > p[1]) != (b[1] > p[1]) {
            // The edge crosses the horizontal line through p: is the crossing to the right?
            let o = orient(&a, &b, p);
            if (o > 0.0) == (b[1] > a[1]) {
                c = !c;
            }
        }
    }
    c
}

/// A point's coordinates, for a message.
fn xy(p: &Point<2>) -> [f64; 2] {
    [p[0], p[1]]
}

impl Domain {
    /// Loops, depths, enclosing loop, signed areas and the loop of each point, after every
    /// check but orientation.
    #[allow(clippy::type_complexity)]
    fn analyse(
        surface: &Surface<2>,
    ) -> Result<(Vec<Vec<u32>>, Vec<usize>, Vec<usize>, Vec<f64>, Vec<u32>)> {
        let pts = &surface.points;
        let n = pts.len();
        if n == 0 || surface.facets.is_empty() {
            return Err(MeshingError::EmptyBoundary.into());
        }
        let (mut outdeg, mut indeg) = (vec![0u32; n], vec![0u32; n]);
        for f in surface.facets.chunks_exact(2) {
            outdeg[f[0] as usize] += 1;
            indeg[f[1] as usize] += 1;
        }
        for p in 0..n {
            if outdeg[p] != 1 || indeg[p] != 1 {
                return Err(MeshingError::PointNotOnOneLoop {
                    point: p,
                    at: xy(&pts[p]),
                    incoming: indeg[p],
                    outgoing: outdeg[p],
                }
                .into());
            }
        }
        let loops = surface.loops().ok_or(MeshingError::NotClosedLoops)?;
        let mut loop_of = vec![0u32; n];
        for (k, l) in loops.iter().enumerate() {
            if l.len() < 3 {
                return Err(MeshingError::ShortLoop {
                    loop_index: k,
                    points: l.len(),
                }
                .into());
            }
            for &p in l {
                loop_of[p as usize] = k as u32;
            }
        }
        // Repeated points.
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_unstable_by(|&a, &b| {
            let (pa, pb) = (pts[a as usize], pts[b as usize]);
            pa[0].total_cmp(&pb[0]).then(pa[1].total_cmp(&pb[1]))
        });
        for w in order.windows(2) {
            if pts[w[0] as usize] == pts[w[1] as usize] {
                return Err(MeshingError::RepeatedPoint {
                    first: w[0].min(w[1]),
                    second: w[0].max(w[1]),
                    at: xy(&pts[w[0] as usize]),
                }
                .into());
            }
        }
        Self::check_crossings(pts, &loops, &loop_of)?;
        // Nesting: with no crossings, one vertex decides whether a loop is inside another.
        let mut depth = vec![0usize; loops.len()];
        let mut parent = vec![usize::MAX; loops.len()];
        let areas: Vec<f64> = loops.iter().map(|l| loop_area(pts, l)).collect();
        for (k, l) in loops.iter().enumerate() {
            let p = pts[l[0] as usize];
            let mut best = f64::INFINITY;
            for (j, m) in loops.iter().enumerate() {
                if j != k && inside(pts, m, &p) {
                    depth[k] += 1;
                    if areas[j].abs() < best {
                        best = areas[j].abs();
                        parent[k] = j;
                    }
                }
            }
        }
        Ok((loops, depth, parent, areas, loop_of))
    }

    /// Checks a boundary surface: every point on exactly one closed loop, no repeated points, no
    /// segment crossing or touching another (within a loop or between loops), outer loops
    /// counter-clockwise and holes clockwise with a hole always inside an outer loop.
    pub fn new(surface: &Surface<2>) -> Result<Self> {
        let (loops, depth, parent, areas, loop_of) = Self::analyse(surface)?;
        for k in 0..loops.len() {
            let ccw = areas[k] > 0.0;
            if depth[k] % 2 == 0 && !ccw {
                return Err(if depth[k] == 0 {
                    MeshingError::HoleOutside { loop_index: k }
                } else {
                    MeshingError::HoleInHole {
                        loop_index: k,
                        hole: parent[k],
                    }
                }
                .into());
            }
            if depth[k] % 2 == 1 && ccw {
                return Err(MeshingError::OuterInOuter {
                    loop_index: k,
                    outer: parent[k],
                }
                .into());
            }
        }
        Ok(Domain {
            loops,
            depth,
            loop_of,
        })
    }

    /// Finds any two segments that touch or cross, with a uniform grid of buckets so that only
    /// nearby segments are compared.
    fn check_crossings(pts: &[Point<2>], loops: &[Vec<u32>], loop_of: &[u32]) -> Result<()> {
        let mut segs: Vec<[u32; 2]> = Vec::new();
        for l in loops {
            for i in 0..l.len() {
                segs.push([l[i], l[(i + 1) % l.len()]]);
            }
        }
        let (mut lo, mut hi) = (pts[0], pts[0]);
        let mut total = 0.0;
        for p in pts {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        for s in &segs {
            total += (pts[s[1] as usize] - pts[s[0] as usize]).norm();
        }
        let ext = hi - lo;
        let mean = total / segs.len() as f64;
        let cap = (2 * segs.len()).max(1) as f64;
        let mut cell = mean.max((ext[0] * ext[1] / cap).sqrt()).max(1e-300);
        let (mut nx, mut ny);
        loop {
            nx = ((ext[0] / cell) as usize + 1).max(1);
            ny = ((ext[1] / cell) as usize + 1).max(1);
            if (nx as f64) * (ny as f64) <= 4.0 * cap + 16.0 {
                break;
            }
            cell *= 1.5;
        }
        let idx = |x: f64, lo: f64, n: usize| (((x - lo) / cell) as usize).min(n - 1);
        let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for (s, seg) in segs.iter().enumerate() {
            let (a, b) = (pts[seg[0] as usize], pts[seg[1] as usize]);
            let (i0, i1) = (
                idx(a[0].min(b[0]), lo[0], nx),
                idx(a[0].max(b[0]), lo[0], nx),
            );
            let (j0, j1) = (
                idx(a[1].min(b[1]), lo[1], ny),
                idx(a[1].max(b[1]), lo[1], ny),
            );
            for j in j0..=j1 {
                for i in i0..=i1 {
                    buckets[j * nx + i].push(s as u32);
                }
            }
        }
        for b in &buckets {
            for (x, &s) in b.iter().enumerate() {
                for &t in &b[x + 1..] {
                    let (p, q) = (segs[s as usize], segs[t as usize]);
                    let (p1, p2) = (&pts[p[0] as usize], &pts[p[1] as usize]);
                    let (q1, q2) = (&pts[q[0] as usize], &pts[q[1] as usize]);
                    let bad = if p[1] == q[0] || p[0] == q[1] {
                        // Consecutive segments: they meet at the shared point; they overlap only
                        // if the loop folds back on itself there.
                        let (a, m, c) = if p[1] == q[0] {
                            (p1, p2, q2)
                        } else {
                            (q1, q2, p2)
                        };
                        orient(a, m, c) == 0.0 && (m - a).dot(&(c - m)) < 0.0
                    } else {
                        segments_intersect(p1, p2, q1, q2)
                    };
                    if bad {
                        return Err(MeshingError::SegmentsMeet {
                            loops: [loop_of[p[0] as usize], loop_of[q[0] as usize]],
                            p,
                            p_at: [xy(p1), xy(p2)],
                            q,
                            q_at: [xy(q1), xy(q2)],
                        }
                        .into());
                    }
                }
            }
        }
        Ok(())
    }

    /// The same boundary with every loop oriented by its nesting (outer boundaries
    /// counter-clockwise, holes clockwise), for inputs whose orientation is unknown (a traced
    /// contour). Every other check of [`Domain::new`] applies.
    pub fn orient_loops(surface: &Surface<2>) -> Result<Surface<2>> {
        let (loops, depth, _, areas, _) = Self::analyse(surface)?;
        let mut facets = Vec::with_capacity(surface.facets.len());
        for (k, l) in loops.iter().enumerate() {
            let flip = (depth[k] % 2 == 0) != (areas[k] > 0.0);
            let m = l.len();
            for i in 0..m {
                let (a, b) = (l[i], l[(i + 1) % m]);
                facets.extend(if flip { [b, a] } else { [a, b] });
            }
        }
        Ok(Surface::new(surface.points.clone(), facets)?)
    }

    /// Whether loop `k` is a hole (a ventricle: odd depth).
    pub fn is_hole(&self, k: usize) -> bool {
        self.depth[k] % 2 == 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly(v: &[(f64, f64)]) -> Vec<Point<2>> {
        v.iter().map(|&(x, y)| Point::<2>::new(x, y)).collect()
    }

    fn square(c: (f64, f64), r: f64, ccw: bool) -> Vec<Point<2>> {
        let mut v = poly(&[
            (c.0 - r, c.1 - r),
            (c.0 + r, c.1 - r),
            (c.0 + r, c.1 + r),
            (c.0 - r, c.1 + r),
        ]);
        if !ccw {
            v.reverse();
        }
        v
    }

    fn err(loops: &[Vec<Point<2>>]) -> String {
        let s = Surface::from_loops(loops).unwrap();
        Domain::new(&s).unwrap_err().to_string()
    }

    #[test]
    fn nesting_depths() {
        let s = Surface::from_loops(&[
            square((0., 0.), 10., true),
            square((0., 0.), 5., false),
            square((0., 0.), 2., true),
            square((20., 0.), 1., true),
        ])
        .unwrap();
        let d = Domain::new(&s).unwrap();
        assert_eq!(d.depth, vec![0, 1, 2, 0]);
        assert!(d.is_hole(1) && !d.is_hole(2));
    }

    #[test]
    fn bad_domains_are_named() {
        let e = err(&[poly(&[(0., 0.), (2., 2.), (2., 0.), (0., 2.)])]);
        assert!(e.contains("loop 0 intersects itself"), "{e}");
        let e = err(&[square((0., 0.), 2., true), square((1.5, 0.), 1., false)]);
        assert!(e.contains("loops 0 and 1 cross"), "{e}");
        let e = err(&[square((0., 0.), 2., true), square((5., 0.), 1., false)]);
        assert!(
            e.contains("loop 1 is clockwise") && e.contains("outside"),
            "{e}"
        );
        let wrong = [square((0., 0.), 2., true), square((0., 0.), 1., true)];
        let e = err(&wrong);
        assert!(e.contains("loop 1 is counter-clockwise"), "{e}");
        let fixed = Domain::orient_loops(&Surface::from_loops(&wrong).unwrap()).unwrap();
        assert!(Domain::new(&fixed).is_ok());
        assert!((fixed.enclosed_measure() - 12.0).abs() < 1e-12);
        // A hole touching the outer boundary at a vertex.
        let e = err(&[
            square((0., 0.), 2., true),
            poly(&[(0., 0.), (-2., 0.5), (0., 1.)]),
        ]);
        assert!(e.contains("cross") || e.contains("same point"), "{e}");
        // An open polyline.
        let s = Surface::new(poly(&[(0., 0.), (1., 0.), (1., 1.)]), vec![0, 1, 1, 2]).unwrap();
        let e = Domain::new(&s).unwrap_err().to_string();
        assert!(
            e.contains("not made of closed loops") && e.contains("point 0"),
            "{e}"
        );
    }
}
