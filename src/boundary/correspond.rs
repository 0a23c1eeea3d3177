//! One-to-one correspondence of boundary vertices across times: a given set of boundary points
//! (the resampled polylines in 2D, a mesh's boundary vertices in 3D) is carried from one time's
//! zero level set to the next, so that point `i` at one time is point `i` at the next.
//!
//! The points follow the motion of the front ([`follow`]): the path from one time to the next is
//! a list of checkpoint level sets (signed distances; the constant-speed evolution's
//! re-initialisations, ending at the next time's level set), and between two checkpoints the
//! front is their blend, `(1 - s) phi_a + s phi_b`, taken in substeps that move it at most
//! [`CarryParams::step`] voxels at any point. At every substep each point is projected on the
//! current front by Newton steps on the multilinear interpolant, `x <- x - phi grad / |grad|^2`
//! (a move along the normal), then redistributed along the front: it moves tangentially toward
//! the area-weighted centroid of its facets (arc length in 2D, area in 3D) plus its offset from
//! that centroid at the start, scaled with the local size, so even spacing stays even, a
//! boundary carried onto itself does not move, and a move that folds a facet (or in 3D pushes an
//! edge out of the spacing bound) is refused. [`carry`] is the one-jump case: a single
//! checkpoint, no start level set.
//!
//! At every checkpoint the carried points are checked against the checkpoint's zero set by their
//! true distance to it ([`crate::levelset::ZeroSet`]; a point the projection left further than
//! half the tolerance is moved onto its nearest point), and for fold-over (2D: every polyline
//! simple, no two crossing, each with the orientation it had; 3D: every triangle keeps the side
//! its normal faced at the previous checkpoint, and the enclosed volume its sign). At the end
//! the extremes of the relative spacing (edge length over the mean) must be within
//! `max_spacing_ratio` of the start's. A failed check is a [`BoundaryError`] with exit code 1
//! that names the vertex and its distance where it applies; a target with another number of
//! boundary components is [`BoundaryError::ComponentCount`], exit code 2 (bad input). In 3D the
//! level set is interpolated piecewise linearly on the Kuhn tetrahedra, the interpolant whose
//! zero set `marching_tetrahedra` extracts, so a contour is already on it.

use super::BoundaryError;
use crate::error::Error;
use crate::geometry::{Dim, Dimension, FacetShape, Mesh, Point, Surface};
use crate::image::Volume;
use crate::levelset::{sample, Contour, GridMap, ZeroSet};
use crate::Result;

/// Parameters of [`carry`] and [`follow`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarryParams {
    /// Newton steps at most per projection.
    pub newton_iter: usize,
    /// Largest accepted distance to the target's zero level set, in voxels (of the smallest
    /// spacing): the true distance to its contour.
    pub tolerance: f64,
    /// Relaxation sweeps at the last checkpoint (0: none).
    pub relax_iter: usize,
    /// Relaxation sweeps after every substep.
    pub relax_per_step: usize,
    /// Fraction of the move toward the redistribution target taken per sweep.
    pub relax: f64,
    /// Largest move of the front per substep, in voxels.
    pub step: f64,
    /// Most substeps between two checkpoints.
    pub max_substeps: usize,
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
            relax_per_step: 3,
            relax: 0.5,
            step: 0.5,
            max_substeps: 64,
            max_spacing_ratio: 2.0,
        }
    }
}

/// A boundary carried to the next time.
#[derive(Debug, Clone)]
pub struct Carried<const D: usize> {
    /// The same facets as the input, with the moved points.
    pub surface: Surface<D>,
    /// The carried points at every checkpoint of the path, in order, the last being
    /// `surface.points` (same count and order as the input): the intermediate targets of a warp
    /// that follows the motion.
    pub checkpoints: Vec<Vec<Point<D>>>,
    /// Distance each point moved (world units): the paper's per-vertex movement.
    pub movement: Vec<f64>,
    /// Largest distance of a point to the target's zero level set, in voxels.
    pub max_residual: f64,
    /// Change factor of the extremes of the relative spacing (>= 1; see
    /// [`CarryParams::max_spacing_ratio`]).
    pub spacing_ratio: f64,
}

/// The front at one substep: the blend `(1 - s) from + s to` of two level sets on one grid.
#[derive(Clone, Copy)]
struct Front<'a> {
    from: &'a Volume,
    to: &'a Volume,
    s: f64,
}

impl<'a> Front<'a> {
    /// The front `phi` itself.
    fn at(phi: &'a Volume) -> Self {
        Front {
            from: phi,
            to: phi,
            s: 1.0,
        }
    }

    /// The blended value and world gradient at `x`.
    fn sample<const D: usize>(&self, map: &GridMap<D>, x: &Point<D>) -> (f64, Point<D>)
    where
        Dim<D>: Dimension<D>,
    {
        let (b, gb) = sample(self.to, map, x);
        if self.s >= 1.0 || std::ptr::eq(self.from, self.to) {
            return (b, gb);
        }
        let (a, ga) = sample(self.from, map, x);
        (a + (b - a) * self.s, ga + (gb - ga) * self.s)
    }
}

/// Newton projection of `x` onto the zero level set of `front`, moving at most `travel` (world
/// units) in all; returns the point and its residual `|phi| / |grad phi|` (world units). The
/// bound keeps a point where a thin part of the front vanishes for a moment (a blend of two
/// level sets closes a one-voxel gap half way) from jumping to another part of the front.
fn project<const D: usize>(
    front: &Front,
    map: &GridMap<D>,
    mut x: Point<D>,
    (iters, travel): (usize, f64),
    h: f64,
) -> (Point<D>, f64)
where
    Dim<D>: Dimension<D>,
{
    let x0 = x;
    for _ in 0..iters {
        let (v, g) = front.sample(map, &x);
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
            let (vn, gn) = front.sample(map, &(x + step));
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
        let off = (x - x0).norm();
        if off > travel {
            x = x0 + (x - x0) * (travel / off);
            break;
        }
    }
    let (v, g) = front.sample(map, &x);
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
    first_crossing(s).is_none()
}

/// The first two segments (facet indices) of a 2D surface that meet other than as neighbours
/// sharing a vertex, if any (see [`is_simple`]).
pub fn first_crossing(s: &Surface<2>) -> Option<(usize, usize)> {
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
                    return Some((i, j));
                }
                continue;
            }
            let (a, b) = (&p[si[0] as usize], &p[si[1] as usize]);
            let (c, d) = (&p[sj[0] as usize], &p[sj[1] as usize]);
            if segments_meet(a, b, c, d) {
                return Some((i, j));
            }
        }
    }
    None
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
                guard_spacing: false,
                improve_triangles: false,
            },
            FacetShape::Triangle => Policy {
                guard_spacing: true,
                improve_triangles: true,
            },
        }
    }
}

/// One carry of `from` along a path of fronts: what every step needs.
struct Carry<'a, const D: usize> {
    from: &'a Surface<D>,
    map: GridMap<D>,
    /// The smallest voxel spacing: the unit of the tolerances.
    h: f64,
    params: &'a CarryParams,
    policy: Policy,
    /// Neighbours of each point along facets.
    nb: Vec<Vec<u32>>,
    /// Facets around each point, for the fold guards and the redistribution.
    around: Vec<Vec<usize>>,
    /// The surface's edges, each once, for the spacing.
    edges: Vec<(u32, u32)>,
    /// Each point's offset from the area-weighted centroid of its facets at the start, and the
    /// measure of those facets: what the redistribution restores.
    offset: Vec<(Point<D>, f64)>,
    /// The points at the last accepted checkpoint: a facet folds when its normal turns from
    /// the way it faced there.
    reference: Vec<Point<D>>,
    /// The longest move of one projection (world units): unbounded for a jump, a few voxels
    /// when following a path in substeps.
    travel: f64,
}

impl<'a, const D: usize> Carry<'a, D>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    /// Checks the path (grids of dimension `D` on one grid, the last with an inside and as many
    /// boundary components as `from`) and prepares the carry; returns the last front's zero set.
    fn new(
        from: &'a Surface<D>,
        path: &[&Volume],
        params: &'a CarryParams,
    ) -> Result<(Self, ZeroSet<D>)> {
        let target = *path.last().ok_or(BoundaryError::EmptyPath)?;
        let map = GridMap::<D>::of(target).ok_or(BoundaryError::TargetNotAGrid {
            dims: target.dims,
            dim: D,
        })?;
        if let Some(v) = path.iter().find(|v| v.dims != target.dims) {
            return Err(BoundaryError::PathGridsDiffer {
                found: v.dims,
                target: target.dims,
            }
            .into());
        }
        if !target.data.iter().any(|&v| v < 0.0) {
            return Err(BoundaryError::EmptyTarget.into());
        }
        let h = crate::levelset::min_spacing(target);
        let zero = ZeroSet::<D>::of(target)?;
        let (nt, nf) = (zero.surface.components().1, from.components().1);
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
        let mut c = Carry {
            from,
            map,
            h,
            params,
            policy: Policy::of(<Dim<D>>::FACET_SHAPE),
            nb: neighbours(from),
            around,
            edges: edges(from),
            offset: Vec::new(),
            reference: from.points.clone(),
            travel: f64::INFINITY,
        };
        c.offset = (0..from.points.len())
            .map(|i| {
                let (m, w) = c.centroid(&from.points, i);
                (from.points[i] - m, w)
            })
            .collect();
        Ok((c, zero))
    }

    /// The area-weighted centroid of the facets around point `i` (arc length in 2D) and their
    /// measure.
    fn centroid(&self, x: &[Point<D>], i: usize) -> (Point<D>, f64) {
        let (mut c, mut w) = (Point::<D>::zeros(), 0.0);
        for &fi in &self.around[i] {
            let f = self.facet(fi);
            let a = <Dim<D>>::facet_normal(x, f).norm();
            let m = f
                .iter()
                .fold(Point::<D>::zeros(), |s, &v| s + x[v as usize])
                / D as f64;
            c += m * a;
            w += a;
        }
        if w > 0.0 {
            (c / w, w)
        } else {
            (x[i], 0.0)
        }
    }

    /// Where the redistribution moves point `i`: the centroid of its facets plus its start
    /// offset from it, scaled with the local size of the facets.
    fn redistributed(&self, x: &[Point<D>], i: usize) -> Point<D> {
        let (m, w) = self.centroid(x, i);
        let (o, w0) = self.offset[i];
        let scale = if w0 > 0.0 {
            (w / w0).powf(1.0 / (D as f64 - 1.0))
        } else {
            1.0
        };
        m + o * scale
    }

    /// `x` projected onto `front`.
    fn project(&self, front: &Front, x: Point<D>) -> Point<D> {
        let it = (self.params.newton_iter, self.travel);
        project(front, &self.map, x, it, self.h).0
    }

    /// The move `d` at `x` without its part along the front's normal there.
    fn tangential(&self, front: &Front, x: &Point<D>, mut d: Point<D>) -> Point<D> {
        let (_, g) = front.sample(&self.map, x);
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
    /// it did at the last checkpoint.
    fn facet_ok(&self, x: &[Point<D>], fi: usize) -> bool {
        let f = self.facet(fi);
        let n_old = <Dim<D>>::facet_normal(&self.reference, f);
        <Dim<D>>::facet_normal(x, f).dot(&n_old) > 1e-3 * n_old.norm_squared()
    }

    /// Folded facets around point `i`.
    fn folds_around(&self, x: &[Point<D>], i: usize) -> usize {
        self.around[i]
            .iter()
            .filter(|&&fi| !self.facet_ok(x, fi))
            .count()
    }

    /// How far the edges at point `i` are out of the spacing bounds (guarded policy only).
    fn spacing_badness(&self, x: &[Point<D>], i: usize, bounds: (f64, f64, f64)) -> f64 {
        if !self.policy.guard_spacing {
            return 0.0;
        }
        let (lo, hi, mean) = bounds;
        self.nb[i]
            .iter()
            .map(|&j| {
                let l = (x[i] - x[j as usize]).norm() / mean;
                (lo / l - 1.0).max(l / hi - 1.0).max(0.0)
            })
            .sum()
    }

    /// `sweeps` of the tangential redistribution on `front`: each point moves part of the way to
    /// [`Carry::redistributed`] along the front, projected again; a move that folds more facets
    /// around the point, or (where guarded) takes an edge there further out of the spacing
    /// bounds, is refused. It may undo a fold the projection made where points converge.
    fn relax(&self, front: &Front, x: &mut [Point<D>], sweeps: usize) {
        let from = &self.from.points;
        let m_start = mean_length(&self.edges, from);
        let (lo_start, hi_start) = spacing_extremes(&self.edges, from, m_start);
        let r_guard = 0.9 * self.params.max_spacing_ratio;
        for _ in 0..sweeps {
            let prev = x.to_vec();
            let bounds = (
                lo_start / r_guard,
                hi_start * r_guard,
                mean_length(&self.edges, x),
            );
            for i in 0..x.len() {
                if self.around[i].is_empty() {
                    continue;
                }
                let xi = x[i];
                let target = self.redistributed(&prev, i);
                let d = self.tangential(front, &xi, (target - xi) * self.params.relax);
                if d.norm() < 1e-12 * self.h {
                    continue;
                }
                let before = (self.folds_around(x, i), self.spacing_badness(x, i, bounds));
                x[i] = self.project(front, xi + d);
                let after = (self.folds_around(x, i), self.spacing_badness(x, i, bounds));
                if after.0 > before.0 || (after.0 == before.0 && after.1 > before.1 + 1e-12) {
                    x[i] = xi;
                }
            }
        }
    }

    /// The relaxation restores the start's spacing pattern, which can leave a few carried
    /// triangles badly shaped where the boundary changed most; a boundary triangle with three
    /// prescribed vertices bounds the quality of the cell on it, which no interior vertex move
    /// can repair. So slide the vertices of poor triangles along the front toward their
    /// neighbours' mean while that lowers the worst triangle around them (no new fold).
    fn improve_triangles(&self, front: &Front, x: &mut [Point<D>]) {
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
                let m = nb
                    .iter()
                    .fold(Point::<D>::zeros(), |s, &j| s + x[j as usize])
                    / nb.len() as f64;
                let xi = x[i];
                let before = (self.folds_around(x, i), worst_around(x, i));
                for frac in [0.5, 0.25, 0.125] {
                    let d = self.tangential(front, &xi, (m - xi) * frac);
                    x[i] = self.project(front, xi + d);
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

    /// The points at a checkpoint against its zero set: a point the projection left further
    /// than half the tolerance moves onto its nearest point of the zero set (when that folds
    /// nothing more); returns the farthest point and its true distance, in voxels.
    fn settle(&self, zero: &ZeroSet<D>, x: &mut [Point<D>]) -> (usize, f64) {
        let mut worst = (0, 0.0f64);
        for i in 0..x.len() {
            let Some((p, mut d)) = zero.nearest(&x[i]) else {
                return (i, f64::INFINITY);
            };
            if d > 0.5 * self.params.tolerance * self.h {
                let xi = x[i];
                let before = self.folds_around(x, i);
                x[i] = p;
                if self.folds_around(x, i) > before {
                    x[i] = xi;
                } else {
                    d = 0.0;
                }
            }
            if d / self.h > worst.1 {
                worst = (i, d / self.h);
            }
        }
        worst
    }

    /// Carries `x` (on `start`, or anywhere near the first front when `None`) along the path to
    /// its last front; returns the points at every checkpoint and the largest true distance to
    /// the last front (voxels).
    fn along(
        &mut self,
        x: &mut [Point<D>],
        start: Option<&Volume>,
        path: &[&Volume],
        last_zero: &ZeroSet<D>,
    ) -> Result<(Vec<Vec<Point<D>>>, f64)> {
        let mut prev = start;
        if start.is_some() {
            self.travel = (2.0 * self.params.step + 1.0) * self.h;
        }
        let mut out = Vec::with_capacity(path.len());
        let mut residual = 0.0;
        for (k, &cp) in path.iter().enumerate() {
            let is_last = k + 1 == path.len();
            let a = prev.unwrap_or(cp);
            let n = self.substeps(a, cp, x);
            for j in 1..=n {
                let front = Front {
                    from: a,
                    to: cp,
                    s: j as f64 / n as f64,
                };
                for xi in x.iter_mut() {
                    *xi = self.project(&front, *xi);
                }
                self.relax(&front, x, self.params.relax_per_step);
            }
            let front = Front::at(cp);
            if is_last {
                self.relax(&front, x, self.params.relax_iter);
                if self.policy.improve_triangles {
                    self.improve_triangles(&front, x);
                }
            }
            let own;
            let zero = if is_last {
                last_zero
            } else {
                own = ZeroSet::<D>::of(cp)?;
                &own
            };
            let (vertex, distance) = self.settle(zero, x);
            if distance > self.params.tolerance {
                return Err(BoundaryError::Residual {
                    vertex,
                    residual: distance,
                    tolerance: self.params.tolerance,
                    checkpoint: k + 1,
                    checkpoints: path.len(),
                }
                .into());
            }
            let carried = Surface {
                points: x.to_vec(),
                facets: self.from.facets.clone(),
            };
            self.check_folds(&carried)
                .map_err(|e| BoundaryError::AtCheckpoint {
                    checkpoint: k + 1,
                    checkpoints: path.len(),
                    cause: Box::new(e),
                })?;
            self.reference = carried.points.clone();
            out.push(carried.points);
            residual = distance;
            prev = Some(cp);
        }
        Ok((out, residual))
    }

    /// Substeps from front `a` to front `b`: the largest change of the level set at the points,
    /// in steps of [`CarryParams::step`] voxels (1 when `a` is `b`).
    fn substeps(&self, a: &Volume, b: &Volume, x: &[Point<D>]) -> usize {
        if std::ptr::eq(a, b) {
            return 1;
        }
        let change = x
            .iter()
            .map(|p| (sample(b, &self.map, p).0 - sample(a, &self.map, p).0).abs())
            .fold(0.0, f64::max);
        let n = (change / (self.params.step.max(1e-3) * self.h)).ceil() as usize;
        n.clamp(1, self.params.max_substeps.max(1))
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
    if let Some((a, b)) = first_crossing(&s2) {
        let f = s2.facet(a);
        let at = (s2.points[f[0] as usize] + s2.points[f[1] as usize]) * 0.5;
        return Err(BoundaryError::PolylinesCross {
            vertices: [f[0] as usize, f[1] as usize],
            other: [s2.facet(b)[0] as usize, s2.facet(b)[1] as usize],
            at: [at[0], at[1]],
        });
    }
    if let (Some(a), Some(b)) = (loop_areas(&s2), loop_areas(&f2)) {
        if a.iter().zip(&b).any(|(x, y)| (x > &0.0) != (y > &0.0)) {
            return Err(BoundaryError::PolylineReversed);
        }
    }
    Ok(())
}

/// Carries the boundary `from`, which lies on the zero level set of `start`, along `path` (the
/// checkpoint level sets from `start` to the next time, the last being the next time's; all on
/// one grid, ventrack sign, signed distances), keeping its facets: point `i` of the result is
/// point `i` of `from`, moved, at every checkpoint. See the module documentation.
pub fn follow<const D: usize>(
    from: &Surface<D>,
    start: &Volume,
    path: &[&Volume],
    params: &CarryParams,
) -> Result<Carried<D>>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    if start.dims != path.last().map_or(start.dims, |v| v.dims) {
        return Err(BoundaryError::PathGridsDiffer {
            found: start.dims,
            target: path[path.len() - 1].dims,
        }
        .into());
    }
    carry_along(from, Some(start), path, params)
}

/// Carries the boundary `from` onto the zero level set of `target` (ventrack sign, `< 0`
/// inside; a signed distance works best) in one jump, keeping its facets: point `i` of the
/// result is point `i` of `from`, moved. See the module documentation for the checks.
pub fn carry<const D: usize>(
    from: &Surface<D>,
    target: &Volume,
    params: &CarryParams,
) -> Result<Carried<D>>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    carry_along(from, None, &[target], params)
}

fn carry_along<const D: usize>(
    from: &Surface<D>,
    start: Option<&Volume>,
    path: &[&Volume],
    params: &CarryParams,
) -> Result<Carried<D>>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    let (mut c, zero) = Carry::new(from, path, params)?;
    let mut x = from.points.clone();
    let (checkpoints, max_residual) = c.along(&mut x, start, path, &zero)?;
    let movement: Vec<f64> = x
        .iter()
        .zip(&from.points)
        .map(|(a, b)| (a - b).norm())
        .collect();
    let spacing_ratio = c.check_spacing(&x)?;
    Ok(Carried {
        surface: Surface {
            points: x,
            facets: from.facets.clone(),
        },
        checkpoints,
        movement,
        max_residual,
        spacing_ratio,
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
/// point, the mesh vertex it is: the 3D correspondence carries these points. The points are in
/// mesh vertex order, so that a run's boundary file lists the prescribed vertices in the order
/// `ventrack warp --targets` reads them (as in 2D, where they are the mesh's first points).
pub fn mesh_boundary<const D: usize>(mesh: &Mesh<D>) -> Result<(Surface<D>, Vec<u32>)>
where
    Dim<D>: Dimension<D>,
{
    let facets = mesh.boundary_facets();
    let mut local = vec![u32::MAX; mesh.n_points()];
    for &v in &facets {
        local[v as usize] = 0;
    }
    let mut ids = Vec::new();
    for (v, l) in local.iter_mut().enumerate() {
        if *l == 0 {
            *l = ids.len() as u32;
            ids.push(v as u32);
        }
    }
    let points = ids.iter().map(|&v| mesh.points[v as usize]).collect();
    let out = facets.iter().map(|&v| local[v as usize]).collect();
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
