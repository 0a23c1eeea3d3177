//! One-to-one correspondence of boundary vertices across times: a given set of boundary points
//! (the resampled polylines in 2D, a mesh's boundary vertices in 3D) is carried from one time's
//! zero level set to the next, so that point `i` at one time is point `i` at the next.
//!
//! Each point moves along the gradient of the target's level set (ideally a signed distance,
//! ventrack sign) by Newton steps on its multilinear interpolant, `x <- x - phi grad / |grad|^2`,
//! which lands it on the target's zero level set; then a tangential relaxation (each point moves
//! toward the midpoint of its neighbours in 2D, which evens the spacing, and in 3D toward the mean
//! of its neighbours plus its offset from them at the start, which restores the start's spacing
//! pattern; without the normal part of the move, projected again; a move that would fold a facet,
//! or in 3D push an edge out of the spacing bound, is refused), so the points stay on the level
//! set. Finally the result is checked:
//! every point within `tolerance` voxels of the zero level set, no fold-over (2D: every polyline
//! simple, no two crossing, each with the orientation it had; 3D: every triangle keeps the side
//! its normal faced, and the enclosed volume its sign), and the extremes of the relative spacing (edge
//! length over the mean) within `max_spacing_ratio` of the start's. A failed check is a
//! [`BoundaryError`] with exit code 1; a target with another number of boundary components is
//! [`BoundaryError::ComponentCount`], exit code 2 (bad input). In 3D the level set is interpolated piecewise linearly on the Kuhn
//! tetrahedra, the interpolant whose zero set `marching_tetrahedra` extracts, so a contour is
//! already on it.

use super::BoundaryError;
use crate::error::Error;
use crate::geometry::{Dim, Dimension, FacetShape, Mesh, Point, Surface};
use crate::image::Volume;
use crate::levelset::{sample, Contour, GridMap};
use crate::Result;

/// Parameters of [`carry`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarryParams {
    /// Newton steps at most per projection.
    pub newton_iter: usize,
    /// Largest accepted distance to the target's zero level set, in voxels (of the smallest
    /// spacing), measured as `|phi| / |grad phi|` of the interpolant.
    pub tolerance: f64,
    /// Relaxation sweeps (0: none).
    pub relax_iter: usize,
    /// Fraction of the move toward the neighbours' mean taken per sweep.
    pub relax: f64,
    /// Bound on the change of the extremes of the relative spacing (edge length over mean edge
    /// length): the carried boundary's longest relative edge at most this factor times the
    /// start's, its shortest at least the start's over this factor.
    pub max_spacing_ratio: f64,
}

impl Default for CarryParams {
    fn default() -> Self {
        CarryParams {
            newton_iter: 50,
            tolerance: 0.1,
            relax_iter: 100,
            relax: 0.5,
            max_spacing_ratio: 2.0,
        }
    }
}

/// A boundary carried to the next time.
#[derive(Debug, Clone)]
pub struct Carried<const D: usize> {
    /// The same facets as the input, with the moved points.
    pub surface: Surface<D>,
    /// Distance each point moved (world units): the paper's per-vertex movement.
    pub movement: Vec<f64>,
    /// Largest distance of a point to the target's zero level set, in voxels.
    pub max_residual: f64,
    /// Change factor of the extremes of the relative spacing (>= 1; see
    /// [`CarryParams::max_spacing_ratio`]).
    pub spacing_ratio: f64,
}

/// Newton projection of `x` onto the zero level set of the interpolant of `phi`; returns the
/// point and its residual distance `|phi| / |grad phi|` (world units).
fn project<const D: usize>(
    phi: &Volume,
    map: &GridMap<D>,
    mut x: Point<D>,
    iters: usize,
    h: f64,
) -> (Point<D>, f64)
where
    Dim<D>: Dimension<D>,
{
    for _ in 0..iters {
        let (v, g) = sample(phi, map, &x);
        let g2 = g.norm_squared();
        if g2 < 1e-24 || v.abs() / g2.sqrt() < 1e-4 * h {
            break;
        }
        let mut step = g * (-v / g2);
        // Never jump further than the distance the level set promises plus a voxel.
        let lim = v.abs() / g2.sqrt() + h;
        let sn = step.norm();
        if sn > lim {
            step *= lim / sn;
        }
        // Backtrack until |phi| falls: the interpolant is only piecewise smooth, and a full step
        // can land on a flat patch where the gradient vanishes.
        let mut moved = false;
        for _ in 0..30 {
            let (vn, gn) = sample(phi, map, &(x + step));
            if vn.abs() < v.abs() && (gn.norm_squared() > 1e-24 || vn.abs() < 1e-4 * h) {
                x += step;
                moved = true;
                break;
            }
            step *= 0.5;
        }
        if !moved {
            break;
        }
    }
    let (v, g) = sample(phi, map, &x);
    // On a saddle of the interpolant the gradient vanishes; |phi| of a distance function is
    // then the distance, and 0 means the point is on the level set.
    (x, v.abs() / g.norm().max(1e-3))
}

/// Neighbour lists of the surface's points (along facets).
fn neighbours<const D: usize>(s: &Surface<D>) -> Vec<Vec<u32>> {
    let mut nb = vec![Vec::new(); s.points.len()];
    for f in s.facets.chunks_exact(D) {
        for a in 0..D {
            for b in 0..D {
                if a != b && !nb[f[a] as usize].contains(&f[b]) {
                    nb[f[a] as usize].push(f[b]);
                }
            }
        }
    }
    nb
}

/// Edges (point pairs) of the surface, each once.
fn edges<const D: usize>(s: &Surface<D>) -> Vec<(u32, u32)>
where
    Dim<D>: Dimension<D>,
{
    let mut e = Vec::new();
    for f in s.facets.chunks_exact(D) {
        for &[a, b] in <Dim<D>>::FACET_EDGES {
            let (p, q) = (f[a], f[b]);
            e.push((p.min(q), p.max(q)));
        }
    }
    e.sort_unstable();
    e.dedup();
    e
}

/// Mean length of the edges `e` of the points `p`.
fn mean_length<const D: usize>(e: &[(u32, u32)], p: &[Point<D>]) -> f64 {
    e.iter()
        .map(|&(a, b)| (p[a as usize] - p[b as usize]).norm())
        .sum::<f64>()
        / e.len().max(1) as f64
}

/// The extremes of the relative spacing: the shortest and longest edge of `e` over `mean`.
fn spacing_extremes<const D: usize>(e: &[(u32, u32)], p: &[Point<D>], mean: f64) -> (f64, f64) {
    e.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &(a, b)| {
        let l = (p[a as usize] - p[b as usize]).norm() / mean;
        (lo.min(l), hi.max(l))
    })
}

/// Carried triangles with an inverse mean ratio above this are improved by sliding their
/// vertices along the target surface.
const POOR_TRIANGLE: f64 = 1.5;

/// Inverse mean ratio of the triangle `f` of points `p` in 3D (`(|e1|^2 + |e2|^2 + |e3|^2) /
/// (4 sqrt(3) area)`, 1 for an equilateral triangle; infinite for a degenerate one).
fn triangle_quality<const D: usize>(p: &[Point<D>], f: &[u32]) -> f64
where
    Dim<D>: Dimension<D>,
{
    let (a, b, c) = (p[f[0] as usize], p[f[1] as usize], p[f[2] as usize]);
    let l2 = (b - a).norm_squared() + (c - b).norm_squared() + (a - c).norm_squared();
    let area = 0.5 * <Dim<D>>::facet_normal(p, f).norm();
    if area > 0.0 {
        l2 / (4.0 * 3f64.sqrt() * area)
    } else {
        f64::INFINITY
    }
}

fn orient2(a: &Point<2>, b: &Point<2>, c: &Point<2>) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether two segments cross or touch (collinear overlaps included).
fn segments_meet(a: &Point<2>, b: &Point<2>, c: &Point<2>, d: &Point<2>) -> bool {
    let (d1, d2) = (orient2(a, b, c), orient2(a, b, d));
    let (d3, d4) = (orient2(c, d, a), orient2(c, d, b));
    if ((d1 > 0.0) != (d2 > 0.0) && d1 != 0.0 && d2 != 0.0)
        && ((d3 > 0.0) != (d4 > 0.0) && d3 != 0.0 && d4 != 0.0)
    {
        return true;
    }
    let on = |p: &Point<2>, q: &Point<2>, r: &Point<2>, o: f64| {
        o == 0.0
            && r[0] >= p[0].min(q[0])
            && r[0] <= p[0].max(q[0])
            && r[1] >= p[1].min(q[1])
            && r[1] <= p[1].max(q[1])
    };
    on(a, b, c, d1) || on(a, b, d, d2) || on(c, d, a, d3) || on(c, d, b, d4)
}

/// Whether the segments of a 2D surface are pairwise disjoint except for neighbours sharing a
/// vertex: every polyline simple and no two crossing.
pub fn is_simple(s: &Surface<2>) -> bool {
    let segs: Vec<[u32; 2]> = s.facets.chunks_exact(2).map(|f| [f[0], f[1]]).collect();
    let p = &s.points;
    // Sort by the left end so only overlapping x ranges are compared.
    let mut order: Vec<usize> = (0..segs.len()).collect();
    let xmin = |i: usize| p[segs[i][0] as usize][0].min(p[segs[i][1] as usize][0]);
    let xmax = |i: usize| p[segs[i][0] as usize][0].max(p[segs[i][1] as usize][0]);
    order.sort_by(|&a, &b| xmin(a).total_cmp(&xmin(b)));
    for (k, &i) in order.iter().enumerate() {
        let xi = xmax(i);
        for &j in &order[k + 1..] {
            if xmin(j) > xi {
                break;
            }
            let (si, sj) = (segs[i], segs[j]);
            if si.iter().any(|v| sj.contains(v)) {
                // Neighbours: they meet at the shared vertex; they must not fold back on
                // each other (collinear overlap).
                let shared = if si.contains(&sj[0]) { sj[0] } else { sj[1] };
                let oi = if si[0] == shared { si[1] } else { si[0] };
                let oj = if sj[0] == shared { sj[1] } else { sj[0] };
                let (c, a, b) = (&p[shared as usize], &p[oi as usize], &p[oj as usize]);
                if orient2(c, a, b) == 0.0 && (a - c).dot(&(b - c)) > 0.0 {
                    return false;
                }
                continue;
            }
            let (a, b) = (&p[si[0] as usize], &p[si[1] as usize]);
            let (c, d) = (&p[sj[0] as usize], &p[sj[1] as usize]);
            if segments_meet(a, b, c, d) {
                return false;
            }
        }
    }
    true
}

/// Signed area of each loop of a 2D surface (in the order of [`Surface::loops`]), or `None` if
/// it is not made of loops.
fn loop_areas(s: &Surface<2>) -> Option<Vec<f64>> {
    let loops = s.loops()?;
    Some(
        loops
            .iter()
            .map(|l| {
                let n = l.len();
                (0..n)
                    .map(|q| <Dim<2>>::cone_measure(&s.points, &[l[q], l[(q + 1) % n]]))
                    .sum()
            })
            .collect(),
    )
}

/// What the carry does differently for polylines (2D) and triangle surfaces (3D).
struct Policy {
    /// The relaxation restores each point's start offset from its neighbours' mean (3D: keeps
    /// the start's spacing pattern and a mesh boundary's grading) instead of moving it to the
    /// mean (2D: evens the spacing along the polyline).
    keep_offsets: bool,
    /// The relaxation refuses moves that take an edge out of the spacing bounds. In 2D the final
    /// fold check is global (simplicity), and untangling points the projection swapped needs
    /// moves through short edges: only folds are guarded there.
    guard_spacing: bool,
    /// Poorly shaped carried triangles are improved after the relaxation.
    improve_triangles: bool,
}

impl Policy {
    fn of(shape: FacetShape) -> Self {
        match shape {
            FacetShape::Segment => Policy {
                keep_offsets: false,
                guard_spacing: false,
                improve_triangles: false,
            },
            FacetShape::Triangle => Policy {
                keep_offsets: true,
                guard_spacing: true,
                improve_triangles: true,
            },
        }
    }
}

/// One carry of `from` onto the zero level set of `target`: what every step needs.
struct Carry<'a, const D: usize> {
    from: &'a Surface<D>,
    target: &'a Volume,
    map: GridMap<D>,
    /// The smallest voxel spacing: the unit of the tolerances.
    h: f64,
    params: &'a CarryParams,
    policy: Policy,
    /// Neighbours of each point along facets.
    nb: Vec<Vec<u32>>,
    /// Facets around each point, for the fold guards.
    around: Vec<Vec<usize>>,
    /// The surface's edges, each once, for the spacing.
    edges: Vec<(u32, u32)>,
}

impl<'a, const D: usize> Carry<'a, D>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    /// Checks the target (a grid of dimension `D` with an inside, with as many boundary
    /// components as `from`) and prepares the carry.
    fn new(from: &'a Surface<D>, target: &'a Volume, params: &'a CarryParams) -> Result<Self> {
        let map = GridMap::<D>::of(target).ok_or(BoundaryError::TargetNotAGrid {
            dims: target.dims,
            dim: D,
        })?;
        if !target.data.iter().any(|&v| v < 0.0) {
            return Err(BoundaryError::EmptyTarget.into());
        }
        let h = crate::levelset::min_spacing(target);
        let target_boundary = crate::levelset::contour::<D>(target, 0.0)?;
        let (nt, nf) = (target_boundary.components().1, from.components().1);
        if nt != nf {
            return Err(BoundaryError::ComponentCount {
                from: nf,
                target: nt,
            }
            .into());
        }
        let mut around = vec![Vec::new(); from.points.len()];
        for (fi, f) in from.facets.chunks_exact(D).enumerate() {
            for &v in f {
                around[v as usize].push(fi);
            }
        }
        Ok(Carry {
            from,
            target,
            map,
            h,
            params,
            policy: Policy::of(<Dim<D>>::FACET_SHAPE),
            nb: neighbours(from),
            around,
            edges: edges(from),
        })
    }

    /// `x` projected onto the target's zero level set.
    fn project(&self, x: Point<D>) -> Point<D> {
        project(self.target, &self.map, x, self.params.newton_iter, self.h).0
    }

    /// The move `d` at `x` without its part along the target's normal there.
    fn tangential(&self, x: &Point<D>, mut d: Point<D>) -> Point<D> {
        let (_, g) = sample(self.target, &self.map, x);
        let gn = g.norm();
        if gn > 1e-12 {
            let nrm = g / gn;
            d -= nrm * d.dot(&nrm);
        }
        d
    }

    fn facet(&self, fi: usize) -> &'a [u32] {
        let facets: &'a [u32] = &self.from.facets;
        &facets[fi * D..(fi + 1) * D]
    }

    /// Whether facet `fi` at the points `x` has not folded over: its normal still faces the way
    /// it did.
    fn facet_ok(&self, x: &[Point<D>], fi: usize) -> bool {
        let f = self.facet(fi);
        let n_old = <Dim<D>>::facet_normal(&self.from.points, f);
        <Dim<D>>::facet_normal(x, f).dot(&n_old) > 1e-3 * n_old.norm_squared()
    }

    /// Folded facets around point `i`.
    fn folds_around(&self, x: &[Point<D>], i: usize) -> usize {
        self.around[i]
            .iter()
            .filter(|&&fi| !self.facet_ok(x, fi))
            .count()
    }

    /// The tangential relaxation: each point moves toward its neighbours' mean (see
    /// [`Policy::keep_offsets`]) along the target, projected again; a move that folds more
    /// facets around the point, or (where guarded) takes an edge there further out of the
    /// spacing bounds, is refused. The relaxation must not create what the final checks refuse,
    /// but may undo a fold the projection made where points converge.
    fn relax(&self, x: &mut [Point<D>]) {
        let from = &self.from.points;
        // The start's relative spacing extremes, which the relaxation keeps (with a margin)
        // within the bound the final check applies.
        let m_start = mean_length(&self.edges, from);
        let (lo_start, hi_start) = spacing_extremes(&self.edges, from, m_start);
        let r_guard = 0.9 * self.params.max_spacing_ratio;
        for _ in 0..self.params.relax_iter {
            let prev = x.to_vec();
            let m_cur = mean_length(&self.edges, x);
            for i in 0..x.len() {
                let nb = &self.nb[i];
                if nb.is_empty() {
                    continue;
                }
                let mut m = Point::<D>::zeros();
                for &j in nb {
                    m += prev[j as usize];
                }
                m /= nb.len() as f64;
                if self.policy.keep_offsets {
                    // The start's offset from the neighbours' mean (its Laplacian coordinate),
                    // scaled with the boundary: a boundary carried onto itself does not move.
                    let mut m0 = Point::<D>::zeros();
                    for &j in nb {
                        m0 += from[j as usize];
                    }
                    m0 /= nb.len() as f64;
                    m += (from[i] - m0) * (m_cur / m_start);
                }
                let xi = x[i];
                let d = self.tangential(&xi, (m - xi) * self.params.relax);
                let cand = self.project(xi + d);
                // Badness: (folded facets, distance of the edges out of bounds).
                let badness = |x: &[Point<D>]| {
                    let spacing: f64 = nb
                        .iter()
                        .map(|&j| {
                            let l = (x[i] - x[j as usize]).norm() / m_cur;
                            (lo_start / r_guard / l - 1.0)
                                .max(l / (hi_start * r_guard) - 1.0)
                                .max(0.0)
                        })
                        .sum();
                    let folds = self.folds_around(x, i);
                    (
                        folds,
                        if self.policy.guard_spacing {
                            spacing
                        } else {
                            0.0
                        },
                    )
                };
                let before = badness(x);
                x[i] = cand;
                let after = badness(x);
                if after.0 > before.0 || (after.0 == before.0 && after.1 > before.1 + 1e-12) {
                    x[i] = xi;
                }
            }
        }
    }

    /// The relaxation restores the start's spacing pattern, which can leave a few carried
    /// triangles badly shaped where the boundary changed most; a boundary triangle with three
    /// prescribed vertices bounds the quality of the cell on it, which no interior vertex move
    /// can repair. So slide the vertices of poor triangles along the target surface toward
    /// their neighbours' mean while that lowers the worst triangle around them (no new fold).
    fn improve_triangles(&self, x: &mut [Point<D>]) {
        // A triangle is poor when its quality is above POOR_TRIANGLE and above its quality at
        // the start (so a boundary carried onto itself stays put); measured relative to that.
        let q0: Vec<f64> = (0..self.from.n_facets())
            .map(|fi| triangle_quality(&self.from.points, self.facet(fi)).max(POOR_TRIANGLE))
            .collect();
        let worst_around = |x: &[Point<D>], i: usize| -> f64 {
            self.around[i]
                .iter()
                .map(|&fi| triangle_quality(x, self.facet(fi)) / q0[fi])
                .fold(0.0, f64::max)
        };
        for _ in 0..self.params.relax_iter {
            let mut moved = false;
            for i in 0..x.len() {
                let nb = &self.nb[i];
                if nb.is_empty() || worst_around(x, i) <= 1.0 {
                    continue;
                }
                let mut m = Point::<D>::zeros();
                for &j in nb {
                    m += x[j as usize];
                }
                m /= nb.len() as f64;
                let xi = x[i];
                let before = (self.folds_around(x, i), worst_around(x, i));
                for frac in [0.5, 0.25, 0.125] {
                    let d = self.tangential(&xi, (m - xi) * frac);
                    x[i] = self.project(xi + d);
                    let folds = self.folds_around(x, i);
                    if folds <= before.0 && worst_around(x, i) < before.1 * (1.0 - 1e-6) {
                        moved = true;
                        break;
                    }
                    x[i] = xi;
                }
            }
            if !moved {
                break;
            }
        }
    }

    /// The largest distance of a point of `x` to the target's zero level set, in voxels.
    fn max_residual(&self, x: &[Point<D>]) -> f64 {
        let mut max_res: f64 = 0.0;
        for xi in x {
            let (_, r) = project(self.target, &self.map, *xi, 0, self.h);
            max_res = max_res.max(r / self.h);
        }
        max_res
    }

    /// No fold-over: every polyline simple, no two crossing, each with the orientation it had
    /// (2D); every triangle keeps the side its normal faced, and the enclosed volume its sign
    /// (3D).
    fn check_folds(&self, carried: &Surface<D>) -> Result<(), BoundaryError> {
        match <Dim<D>>::FACET_SHAPE {
            FacetShape::Segment => check_polylines(self.from, carried),
            FacetShape::Triangle => {
                let from = self.from;
                let flipped = (carried.enclosed_measure() > 0.0) != (from.enclosed_measure() > 0.0);
                for fi in 0..carried.n_facets() {
                    if flipped || !self.facet_ok(&carried.points, fi) {
                        return Err(BoundaryError::TriangleFolded { facet: fi });
                    }
                }
                Ok(())
            }
        }
    }

    /// The change factor of the extremes of the relative spacing from the start to `x`, within
    /// [`CarryParams::max_spacing_ratio`]. Evening out the spacing is allowed.
    fn check_spacing(&self, x: &[Point<D>]) -> Result<f64, BoundaryError> {
        // The carried boundary's longest relative edge may be at most `ratio` times the start's
        // longest, its shortest at least the start's shortest over `ratio`.
        let from = &self.from.points;
        let (lo0, hi0) = spacing_extremes(&self.edges, from, mean_length(&self.edges, from));
        let (lo1, hi1) = spacing_extremes(&self.edges, x, mean_length(&self.edges, x));
        let ratio = (hi1 / hi0).max(lo0 / lo1).max(1.0);
        let limit = self.params.max_spacing_ratio;
        if !ratio.is_finite() || ratio > limit {
            return Err(BoundaryError::Spacing { ratio, limit });
        }
        Ok(ratio)
    }
}

/// The 2D fold-over check of [`Carry::check_folds`]: the carried polylines are simple and run
/// the way the start's did.
fn check_polylines<const D: usize>(
    from: &Surface<D>,
    carried: &Surface<D>,
) -> Result<(), BoundaryError> {
    let (s2, f2) = (carried.project_xy(), from.project_xy());
    if !is_simple(&s2) {
        return Err(BoundaryError::PolylinesCross);
    }
    if let (Some(a), Some(b)) = (loop_areas(&s2), loop_areas(&f2)) {
        if a.iter().zip(&b).any(|(x, y)| (x > &0.0) != (y > &0.0)) {
            return Err(BoundaryError::PolylineReversed);
        }
    }
    Ok(())
}

/// Carries the boundary `from` onto the zero level set of `target` (ventrack sign, `< 0`
/// inside; a signed distance works best), keeping its facets: point `i` of the result is point
/// `i` of `from`, moved. See the module documentation for the method and the checks.
pub fn carry<const D: usize>(
    from: &Surface<D>,
    target: &Volume,
    params: &CarryParams,
) -> Result<Carried<D>>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    let c = Carry::new(from, target, params)?;
    let mut x: Vec<Point<D>> = from.points.iter().map(|p| c.project(*p)).collect();
    c.relax(&mut x);
    if c.policy.improve_triangles {
        c.improve_triangles(&mut x);
    }
    let max_res = c.max_residual(&x);
    let movement: Vec<f64> = x
        .iter()
        .zip(&from.points)
        .map(|(a, b)| (a - b).norm())
        .collect();
    let surface = Surface {
        points: x,
        facets: from.facets.clone(),
    };
    if max_res > params.tolerance {
        return Err(BoundaryError::Residual {
            residual: max_res,
            tolerance: params.tolerance,
        }
        .into());
    }
    c.check_folds(&surface)?;
    let ratio = c.check_spacing(&surface.points)?;
    Ok(Carried {
        surface,
        movement,
        max_residual: max_res,
        spacing_ratio: ratio,
    })
}

/// Carries `start` through each target in turn (`targets[t]` the level set at time `t + 1`);
/// returns the boundary at every time after the start.
pub fn track<const D: usize>(
    start: &Surface<D>,
    targets: &[Volume],
    params: &CarryParams,
) -> Result<Vec<Carried<D>>>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    let mut out: Vec<Carried<D>> = Vec::with_capacity(targets.len());
    for (t, target) in targets.iter().enumerate() {
        let from = out.last().map(|c| &c.surface).unwrap_or(start);
        let time = t + 1;
        let c = carry(from, target, params).map_err(|e| match e {
            Error::Boundary(cause) => Error::Boundary(BoundaryError::AtTime {
                time,
                cause: Box::new(cause),
            }),
            Error::BadInput(m) => Error::BadInput(format!("time {time}: {m}")),
            Error::Failed(m) => Error::Failed(format!("time {time}: {m}")),
            other => other,
        })?;
        out.push(c);
    }
    Ok(out)
}

/// The boundary of a mesh as a surface of its own (compact point numbering) and, per surface
/// point, the mesh vertex it is: the 3D correspondence carries these points.
pub fn mesh_boundary<const D: usize>(mesh: &Mesh<D>) -> Result<(Surface<D>, Vec<u32>)>
where
    Dim<D>: Dimension<D>,
{
    let facets = mesh.boundary_facets();
    let mut local = vec![u32::MAX; mesh.n_points()];
    let mut ids = Vec::new();
    let mut points = Vec::new();
    let mut out = Vec::with_capacity(facets.len());
    for &v in &facets {
        if local[v as usize] == u32::MAX {
            local[v as usize] = ids.len() as u32;
            ids.push(v);
            points.push(mesh.points[v as usize]);
        }
        out.push(local[v as usize]);
    }
    Ok((Surface::new(points, out)?, ids))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::resample;
    use crate::levelset::{marching_squares, signed_distance};

    fn ellipse_mask(n: usize, c: (f64, f64), r: (f64, f64)) -> Volume {
        let mut m = Volume::filled([n, n, 1], 0.0);
        for j in 0..n {
            for i in 0..n {
                let s = ((i as f64 - c.0) / r.0).powi(2) + ((j as f64 - c.1) / r.1).powi(2);
                let idx = m.index(i, j, 0);
                m.data[idx] = (s < 1.0) as u8 as f32;
            }
        }
        m
    }

    #[test]
    fn carried_circle_keeps_order_and_lands_on_target() {
        let a = signed_distance(&ellipse_mask(64, (30.0, 31.0), (18.0, 15.0))).unwrap();
        let b = signed_distance(&ellipse_mask(64, (33.0, 30.0), (14.0, 16.0))).unwrap();
        let s0 = resample(&marching_squares(&a, 0.0).unwrap(), 120).unwrap();
        let c = carry(&s0, &b, &CarryParams::default()).unwrap();
        assert!(c.max_residual <= 0.1);
        assert!(c.spacing_ratio <= 2.0);
        assert_eq!(c.surface.points.len(), 120);
        assert!(c.surface.enclosed_measure() > 0.0);
        // Point i moves to a nearby point: its move is bounded by the largest shape change.
        assert!(c.movement.iter().all(|&m| m < 8.0), "{:?}", c.movement);
    }

    #[test]
    fn component_count_change_is_bad_input() {
        let a = signed_distance(&ellipse_mask(64, (30.0, 31.0), (18.0, 15.0))).unwrap();
        let mut two = ellipse_mask(64, (18.0, 31.0), (8.0, 8.0));
        let other = ellipse_mask(64, (46.0, 31.0), (8.0, 8.0));
        for (x, y) in two.data.iter_mut().zip(&other.data) {
            *x = x.max(*y);
        }
        let b = signed_distance(&two).unwrap();
        let s0 = resample(&marching_squares(&a, 0.0).unwrap(), 60).unwrap();
        let e = carry(&s0, &b, &CarryParams::default()).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("components"), "{e}");
    }

    #[test]
    fn contour_carried_onto_itself_stays_put_even_at_the_border() {
        // A 3D region cut by the grid border: its contour closes on the outside ring, and the
        // sampler extends the grid the same way, so carrying the contour onto its own level set
        // moves nothing.
        let mut m = Volume::filled([20, 18, 16], 0.0);
        for k in 0..16 {
            for j in 0..18 {
                for i in 0..20 {
                    let d = ((i as f64 - 3.0).powi(2)
                        + (j as f64 - 9.0).powi(2)
                        + (k as f64 - 8.0).powi(2))
                    .sqrt();
                    let idx = m.index(i, j, k);
                    m.data[idx] = (d < 7.0) as u8 as f32;
                }
            }
        }
        let sd = signed_distance(&m).unwrap();
        let s = crate::levelset::marching_tetrahedra(&sd, 0.0).unwrap();
        assert!(s.points.iter().any(|p| p[0] < 0.0));
        let c = carry(&s, &sd, &CarryParams::default()).unwrap();
        assert!(
            c.movement.iter().all(|&d| d < 1e-9),
            "{:?}",
            c.movement.iter().cloned().fold(0.0, f64::max)
        );
        assert!(c.max_residual < 1e-6);
    }

    #[test]
    fn simplicity_detects_crossings() {
        let pts = |v: &[(f64, f64)]| -> Vec<Point<2>> {
            v.iter().map(|&(x, y)| Point::<2>::new(x, y)).collect()
        };
        let good = Surface::from_loops(&[pts(&[(0., 0.), (2., 0.), (2., 2.), (0., 2.)])]).unwrap();
        assert!(is_simple(&good));
        let bow = Surface::from_loops(&[pts(&[(0., 0.), (2., 2.), (2., 0.), (0., 2.)])]).unwrap();
        assert!(!is_simple(&bow));
        let two = Surface::from_loops(&[
            pts(&[(0., 0.), (2., 0.), (2., 2.), (0., 2.)]),
            pts(&[(1., 1.), (3., 1.), (3., 3.), (1., 3.)]),
        ])
        .unwrap();
        assert!(!is_simple(&two));
    }
}
