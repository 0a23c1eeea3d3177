//! Narrow gaps of a resampled 2D boundary kept open.
//!
//! The boundary vertices are prescribed to the 2D mesher. A level set barely positive in a
//! one-voxel cut (an evolution just past a septum that a seeded split cut, say) puts its two
//! contours a few hundredths of a voxel apart, although the voxels say nothing finer than a
//! voxel; with vertices a spacing apart along both sides, the triangles across the gap have the
//! gap for height and the spacing for base, and neither refinement nor smoothing of the interior
//! repairs them (worst inverse mean ratios of 5 to 21 were measured at such remeshes). A finer
//! spacing along the gap makes good triangles at that time but not later: the mesh is warped to
//! the later times without new vertices, and when the septum opens (tenfold in one step on the
//! phantoms) those narrow cells are stretched across it. So where two parts of the boundary
//! (two loops, or a loop and itself further along it) are closer than [`MIN_GAP`] spacings, the
//! vertices on both sides move apart along the line to their nearest point on the other side,
//! each by half the shortfall: the gap becomes about [`MIN_GAP`] spacings, and no vertex moves
//! more than `MIN_GAP / 2` spacings off the contour (the correspondence projects it back on the
//! front at the next step). Every other vertex stays where [`super::resample_spaced`] put it,
//! on the contour.

use super::resample::{cumulative_length, loops_of, resample_spaced};
use crate::geometry::{Point, Surface};
use crate::Result;

/// The narrowest gap between two parts of the boundary, as a fraction of the spacing: a
/// triangle across it with the spacing for base has inverse mean ratio about 2, and one across
/// a gap five times wider (the septum after it opened) about 1.5.
pub const MIN_GAP: f64 = 0.5;

/// Loops resampled by [`resample_spaced_apart`], and what was moved.
#[derive(Debug, Clone)]
pub struct Apart {
    /// The resampled loops, in the input's order and orientation.
    pub loops: Vec<Vec<Point<2>>>,
    /// Vertices moved apart to keep a gap open.
    pub moved: usize,
    /// The largest such move (world units; 0 when none).
    pub largest_move: f64,
}

/// A boundary segment, for distance queries.
#[derive(Debug, Clone, Copy)]
struct Segment {
    a: Point<2>,
    b: Point<2>,
    /// The loop it belongs to.
    lp: usize,
    /// Arc length of `a` and `b` along that loop.
    arcs: [f64; 2],
}

/// The segments of every loop, bucketed on a uniform grid of side `cell`.
struct SegmentGrid {
    segments: Vec<Segment>,
    lo: Point<2>,
    cell: f64,
    n: [usize; 2],
    buckets: Vec<Vec<u32>>,
    /// Per loop: its length.
    lengths: Vec<f64>,
}

impl SegmentGrid {
    fn new(loops: &[Vec<Point<2>>], cums: &[Vec<f64>], cell: f64) -> Self {
        let mut segments = Vec::new();
        for (k, (l, cum)) in loops.iter().zip(cums).enumerate() {
            let m = l.len();
            segments.extend((0..m).map(|i| Segment {
                a: l[i],
                b: l[(i + 1) % m],
                lp: k,
                arcs: [cum[i], cum[i + 1]],
            }));
        }
        let (mut lo, mut hi) = (
            Point::<2>::repeat(f64::INFINITY),
            Point::<2>::repeat(f64::MIN),
        );
        for s in &segments {
            lo = lo.inf(&s.a);
            hi = hi.sup(&s.a);
        }
        let mut cell = cell;
        let count = |cell: f64| -> [usize; 2] {
            std::array::from_fn(|a| (((hi[a] - lo[a]) / cell).floor() as usize) + 1)
        };
        // At most a few buckets per segment, whatever the cell asked for.
        while count(cell).iter().product::<usize>() > 4 * segments.len() + 64 {
            cell *= 1.5;
        }
        let n = count(cell);
        let mut grid = SegmentGrid {
            segments,
            lo,
            cell,
            n,
            buckets: vec![Vec::new(); n[0] * n[1]],
            lengths: cums.iter().map(|c| c[c.len() - 1]).collect(),
        };
        for (i, s) in grid.segments.iter().enumerate() {
            let (p, q) = (grid.bucket(&s.a.inf(&s.b)), grid.bucket(&s.a.sup(&s.b)));
            for y in p[1]..=q[1] {
                for x in p[0]..=q[0] {
                    grid.buckets[y * n[0] + x].push(i as u32);
                }
            }
        }
        grid
    }

    /// The bucket holding `x`, clamped to the grid.
    fn bucket(&self, x: &Point<2>) -> [usize; 2] {
        std::array::from_fn(|a| {
            let c = ((x[a] - self.lo[a]) / self.cell).floor().max(0.0) as usize;
            c.min(self.n[a] - 1)
        })
    }

    /// The nearest point to `x`, the point at arc length `s` of loop `lp`, on a segment of
    /// another loop, or of its own loop where that is less than half as far as it is along the
    /// loop (the loop came back: a thin horn), with its distance; `None` when none is within a
    /// cell.
    fn nearest(&self, x: &Point<2>, lp: usize, s: f64) -> Option<(f64, Point<2>)> {
        let c = self.bucket(x);
        let mut best: Option<(f64, Point<2>)> = None;
        for y in c[1].saturating_sub(1)..=(c[1] + 1).min(self.n[1] - 1) {
            for b in c[0].saturating_sub(1)..=(c[0] + 1).min(self.n[0] - 1) {
                for &i in &self.buckets[y * self.n[0] + b] {
                    let g = &self.segments[i as usize];
                    let q = nearest_on_segment(x, &g.a, &g.b);
                    let d = (x - q).norm();
                    if best.is_none_or(|(e, _)| d < e)
                        && (g.lp != lp || 2.0 * d < self.arc_gap(lp, s, g.arcs))
                    {
                        best = Some((d, q));
                    }
                }
            }
        }
        best
    }

    /// The distance along loop `lp` from arc length `s` to the arc interval `arcs`.
    fn arc_gap(&self, lp: usize, s: f64, arcs: [f64; 2]) -> f64 {
        if s >= arcs[0] && s <= arcs[1] {
            return 0.0;
        }
        let total = self.lengths[lp];
        let cyclic = |u: f64| {
            let d = (s - u).abs() % total;
            d.min(total - d)
        };
        cyclic(arcs[0]).min(cyclic(arcs[1]))
    }
}

/// The nearest point to `p` on the segment `a`-`b`.
pub fn nearest_on_segment(p: &Point<2>, a: &Point<2>, b: &Point<2>) -> Point<2> {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    a + ab * t
}

/// Every loop of `s` resampled to the spacing `spacing` ([`resample_spaced`]), then its narrow
/// gaps opened to [`MIN_GAP`] spacings (see the module documentation).
pub fn resample_spaced_apart(s: &Surface<2>, spacing: f64) -> Result<Apart> {
    let loops = loops_of(&resample_spaced(s, spacing)?)?;
    let gap = MIN_GAP * spacing;
    let cums: Vec<Vec<f64>> = loops
        .iter()
        .map(|l| cumulative_length(l))
        .collect::<Result<_>>()?;
    let grid = SegmentGrid::new(&loops, &cums, gap);
    let mut moves = Vec::new();
    for (k, l) in loops.iter().enumerate() {
        for (i, x) in l.iter().enumerate() {
            if let Some((d, q)) = grid.nearest(x, k, cums[k][i]) {
                if d < gap && d > 0.0 {
                    moves.push((k, i, (x - q) * (0.5 * (gap - d) / d)));
                }
            }
        }
    }
    let mut out = Apart {
        loops,
        moved: moves.len(),
        largest_move: 0.0,
    };
    for (k, i, m) in moves {
        out.loops[k][i] += m;
        out.largest_move = out.largest_move.max(m.norm());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed rectangle `[x0, x1] x [y0, y1]` as a polyline of `k` points a side.
    fn rect(x0: f64, x1: f64, y0: f64, y1: f64, k: usize) -> Vec<Point<2>> {
        let corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)];
        let mut v = Vec::new();
        for c in 0..4 {
            let (a, b) = (corners[c], corners[(c + 1) % 4]);
            for i in 0..k {
                let t = i as f64 / k as f64;
                v.push(Point::<2>::new(
                    a.0 + (b.0 - a.0) * t,
                    a.1 + (b.1 - a.1) * t,
                ));
            }
        }
        v
    }

    /// The distance from `p` to the closed polyline `r`.
    fn distance(p: &Point<2>, r: &[Point<2>]) -> f64 {
        (0..r.len())
            .map(|j| (p - nearest_on_segment(p, &r[j], &r[(j + 1) % r.len()])).norm())
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn far_apart_loops_are_only_resampled() {
        let loops = vec![rect(0., 20., 0., 10., 7), rect(30., 40., 0., 10., 5)];
        let s = Surface::from_loops(&loops).unwrap();
        let a = resample_spaced_apart(&s, 1.0).unwrap();
        assert_eq!((a.moved, a.largest_move), (0, 0.0));
        let u = resample_spaced(&s, 1.0).unwrap();
        assert_eq!(Surface::from_loops(&a.loops).unwrap().points, u.points);
        assert!(resample_spaced_apart(&s, 0.0).is_err());
    }

    #[test]
    fn a_narrow_gap_is_opened_to_the_minimum() {
        // Two 10 x 10 squares 0.04 apart (a septum just cut), spacing 1.
        let gap = 0.04;
        let loops = vec![
            rect(0., 10., 0., 10., 9),
            rect(10. + gap, 20. + gap, 0., 10., 9),
        ];
        let s = Surface::from_loops(&loops).unwrap();
        let a = resample_spaced_apart(&s, 1.0).unwrap();
        let u = loops_of(&resample_spaced(&s, 1.0).unwrap()).unwrap();
        let half = 0.5 * (MIN_GAP - gap);
        assert!(a.moved >= 2 * 9, "{}", a.moved);
        assert!((a.largest_move - half).abs() < 1e-9, "{}", a.largest_move);
        for ((l, r), v) in a.loops.iter().zip(&loops).zip(&u) {
            assert_eq!(l.len(), v.len());
            for (p, q) in l.iter().zip(v) {
                // Kept, or moved straight out of the gap (along x) by at most half the
                // shortfall; never closer to the other side.
                let m = p - q;
                assert!(
                    m.norm() <= half + 1e-9 && m[1].abs() < 1e-12,
                    "{p:?} from {q:?}"
                );
                assert!(distance(p, r) <= half + 1e-9);
                assert!(m.norm() == 0.0 || (m[0] < 0.0) == (q[0] < 10.0 + 0.5 * gap));
            }
        }
        // The gap is open: no vertex of one square within MIN_GAP of a vertex of the other.
        for p in &a.loops[0] {
            for q in &a.loops[1] {
                assert!((p - q).norm() > MIN_GAP * 0.99, "{p:?} {q:?}");
            }
        }
    }

    #[test]
    fn a_thin_horn_is_opened_too() {
        // One loop: a 10 x 10 square with a horn 0.1 wide and 6 long.
        let p = |x: f64, y: f64| Point::<2>::new(x, y);
        let horn = vec![
            p(0., 0.),
            p(10., 0.),
            p(10., 4.95),
            p(16., 4.95),
            p(16., 5.05),
            p(10., 5.05),
            p(10., 10.),
            p(0., 10.),
        ];
        let s = Surface::from_loops(&[horn]).unwrap();
        let a = resample_spaced_apart(&s, 1.0).unwrap();
        assert!(a.moved > 0);
        let l = &a.loops[0];
        for (i, x) in l.iter().enumerate() {
            for y in &l[i + 1..] {
                let along = (x[0] - y[0]).abs();
                if x[0] > 11.0 && x[0] < 15.0 && along < 0.2 {
                    assert!((x - y).norm() > MIN_GAP * 0.99, "{x:?} {y:?}");
                }
            }
        }
    }
}
