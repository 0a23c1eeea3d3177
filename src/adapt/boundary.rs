//! Boundary vertex adaptation: where a ventricle shrinks or grows a lot, boundary edges longer
//! than `bounds[1] * spacing` are split at their midpoint (put on the front by the caller's
//! projection) and edges shorter than `bounds[0] * spacing` are collapsed onto one of their
//! ends, together with the cells on them. An operation is accepted only if every cell it changes
//! or makes is positively oriented and no worse (inverse mean ratio) than the worse of
//! `max_quality` and the cells it replaces, and a collapse also keeps the mesh a manifold (the
//! link condition) and every boundary component at least `min_component` vertices.
//!
//! Every boundary vertex has a persistent id ([`VertexIds`]): a kept vertex keeps its id and its
//! position, an inserted one gets a new id and its two parents, so a vertex is the same vertex
//! at every time it exists, and what is tracked per vertex (the first scan's position, say) is
//! interpolated for an inserted one from its parents.

use std::collections::{BTreeMap, HashMap};

use crate::boundary::{mesh_boundary, BoundaryError};
use crate::geometry::{Dim, Dimension, Mesh, Point, Surface};
use crate::image::Volume;
use crate::levelset::{Contour, ZeroSet};
use crate::quality::inverse_mean_ratio;
use crate::Result;

/// The id of a vertex that is not on the boundary.
pub const NO_ID: u64 = u64::MAX;

/// Persistent ids of the boundary vertices of a mesh.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VertexIds {
    /// Per mesh vertex: its id, [`NO_ID`] for an interior vertex.
    pub id: Vec<u64>,
    /// The two parents (ids) of every inserted vertex, by its id.
    pub parents: BTreeMap<u64, [u64; 2]>,
    /// The next free id.
    pub next: u64,
}

impl VertexIds {
    /// Ids `0, 1, ...` for the boundary and interface vertices (`boundary_id > 0`) of `mesh`, in
    /// vertex order.
    pub fn of_mesh<const D: usize>(mesh: &Mesh<D>) -> Self
    where
        Dim<D>: Dimension<D>,
    {
        Self::of_mesh_from(mesh, &[], 0)
    }

    /// Ids `first, first + 1, ...` for the boundary and interface vertices of `mesh` (those with
    /// `boundary_id > 0` and those listed in `also`), in vertex order, no parents: the ids of a
    /// new mesh generation, which go on from the last generation's next free id.
    pub fn of_mesh_from<const D: usize>(mesh: &Mesh<D>, also: &[u32], first: u64) -> Self
    where
        Dim<D>: Dimension<D>,
    {
        let mut on = mesh
            .boundary_id
            .iter()
            .map(|&b| b > 0)
            .collect::<Vec<bool>>();
        for &v in also {
            if let Some(o) = on.get_mut(v as usize) {
                *o = true;
            }
        }
        let mut next = first;
        let id = on
            .iter()
            .map(|&o| {
                if o {
                    next += 1;
                    next - 1
                } else {
                    NO_ID
                }
            })
            .collect();
        VertexIds {
            id,
            parents: BTreeMap::new(),
            next,
        }
    }

    /// The id of every vertex in `vertices` as a signed integer (-1 for [`NO_ID`]), and its
    /// two parents (-1, -1 for a vertex that was not inserted): the `vertex_id` and
    /// `parent_ids` arrays of the output files.
    pub fn arrays(&self, vertices: impl Iterator<Item = usize>) -> (Vec<i64>, Vec<i64>) {
        let signed = |i: u64| if i == NO_ID { -1 } else { i as i64 };
        let mut ids = Vec::new();
        let mut parents = Vec::new();
        for v in vertices {
            let id = self.id.get(v).copied().unwrap_or(NO_ID);
            ids.push(signed(id));
            let p = self.parents.get(&id).copied().unwrap_or([NO_ID; 2]);
            parents.extend(p.map(signed));
        }
        (ids, parents)
    }
}

/// The shortest and longest boundary (and interface) edge of `mesh`; `[0, 0]` without one.
pub fn edge_range<const D: usize>(mesh: &Mesh<D>) -> [f64; 2]
where
    Dim<D>: Dimension<D>,
{
    let lengths = boundary_edges(mesh)
        .into_iter()
        .map(|(a, b)| (mesh.points[a as usize] - mesh.points[b as usize]).norm());
    lengths
        .fold(None, |r: Option<[f64; 2]>, l| match r {
            None => Some([l, l]),
            Some([lo, hi]) => Some([lo.min(l), hi.max(l)]),
        })
        .unwrap_or([0.0; 2])
}

/// Parameters of [`adapt_boundary`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptParams {
    /// The boundary spacing (world units).
    pub spacing: f64,
    /// Shortest and longest accepted boundary edge, as multiples of `spacing`.
    pub bounds: [f64; 2],
    /// Quality bound: a changed cell may be as bad as this or as the worst cell it replaces.
    pub max_quality: f64,
    /// Fewest vertices a boundary component keeps.
    pub min_component: usize,
    /// Passes over the boundary at most (each pass touches every cell at most once).
    pub max_passes: usize,
}

impl Default for AdaptParams {
    fn default() -> Self {
        AdaptParams {
            spacing: 1.0,
            bounds: [0.5, 2.0],
            max_quality: 3.0,
            min_component: 6,
            max_passes: 10,
        }
    }
}

/// What [`adapt_boundary`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AdaptReport {
    /// Edges split.
    pub splits: usize,
    /// Edges collapsed.
    pub collapses: usize,
    /// Operations refused (an invalid or too poor cell, the link condition, a small component).
    pub refused: usize,
    /// Ids of the removed vertices.
    pub removed: Vec<u64>,
    /// Ids of the inserted vertices (their parents are in [`VertexIds::parents`]).
    pub inserted: Vec<u64>,
}

/// Splits and collapses boundary edges of `mesh` until every boundary edge is within
/// `params.bounds` times the spacing, or no operation is accepted. `ids` follows the vertices;
/// each array of `tracked` (one point per mesh vertex, e.g. the first scan's positions) is kept
/// for kept vertices and interpolated for inserted ones; `project` puts a new boundary point on
/// the current front. Refuses (bad input) a spacing or bounds that are not positive and
/// increasing, and ids or tracked arrays of another length than the mesh's vertices.
pub fn adapt_boundary<const D: usize>(
    mesh: &mut Mesh<D>,
    ids: &mut VertexIds,
    tracked: &mut [&mut Vec<Point<D>>],
    project: &dyn Fn(&Point<D>) -> Point<D>,
    params: &AdaptParams,
) -> Result<AdaptReport>
where
    Dim<D>: Dimension<D>,
{
    let [lo, hi] = params.bounds;
    if !(params.spacing > 0.0 && params.spacing.is_finite() && lo > 0.0 && 2.0 * lo <= hi) {
        return Err(BoundaryError::BadAdaptParams {
            spacing: params.spacing,
            bounds: params.bounds,
        }
        .into());
    }
    let n = mesh.n_points();
    if ids.id.len() != n || tracked.iter().any(|t| t.len() != n) {
        return Err(BoundaryError::AdaptSizes { vertices: n }.into());
    }
    let mut report = AdaptReport::default();
    for _ in 0..params.max_passes {
        let mut pass = Pass::new(mesh, ids, tracked, project, params);
        let changed = pass.run(&mut report);
        pass.finish();
        if !changed {
            break;
        }
    }
    Ok(report)
}

/// [`adapt_boundary`] with inserted vertices put on the zero set of `front` (the level set
/// whose zero set the boundary is on: the meshed domain's at the time reached), at their
/// nearest point.
pub fn adapt_on_front<const D: usize>(
    mesh: &mut Mesh<D>,
    ids: &mut VertexIds,
    tracked: &mut [&mut Vec<Point<D>>],
    front: &Volume,
    params: &AdaptParams,
) -> Result<AdaptReport>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    let zero = ZeroSet::<D>::of(front)?;
    let project = |p: &Point<D>| zero.nearest(p).map_or(*p, |(q, _)| q);
    adapt_boundary(mesh, ids, tracked, &project, params)
}

/// One pass: every operation locks the vertices of the cells it touched, so the vertex-cell
/// lists stay true for the vertices still free.
struct Pass<'a, 'b, const D: usize> {
    mesh: &'a mut Mesh<D>,
    ids: &'a mut VertexIds,
    tracked: &'a mut [&'b mut Vec<Point<D>>],
    project: &'a dyn Fn(&Point<D>) -> Point<D>,
    params: &'a AdaptParams,
    cells_of: Vec<Vec<u32>>,
    locked: Vec<bool>,
    dead_cell: Vec<bool>,
    removed_vertex: Vec<bool>,
    /// Boundary vertices per boundary component (`boundary_id`).
    component_size: BTreeMap<u32, usize>,
}

impl<'a, 'b, const D: usize> Pass<'a, 'b, D>
where
    Dim<D>: Dimension<D>,
{
    fn new(
        mesh: &'a mut Mesh<D>,
        ids: &'a mut VertexIds,
        tracked: &'a mut [&'b mut Vec<Point<D>>],
        project: &'a dyn Fn(&Point<D>) -> Point<D>,
        params: &'a AdaptParams,
    ) -> Self {
        let n = mesh.n_points();
        let mut cells_of = vec![Vec::new(); n];
        for c in 0..mesh.n_cells() {
            for &v in mesh.cell(c) {
                cells_of[v as usize].push(c as u32);
            }
        }
        let mut component_size = BTreeMap::new();
        for &b in mesh.boundary_id.iter().filter(|&&b| b > 0) {
            *component_size.entry(b).or_insert(0) += 1;
        }
        Pass {
            dead_cell: vec![false; mesh.n_cells()],
            mesh,
            ids,
            tracked,
            project,
            params,
            cells_of,
            locked: vec![false; n],
            removed_vertex: vec![false; n],
            component_size,
        }
    }

    /// Splits the long boundary edges (longest first), then collapses the short ones
    /// (shortest first); whether anything changed.
    fn run(&mut self, report: &mut AdaptReport) -> bool {
        let h = self.params.spacing;
        let [lo, hi] = self.params.bounds;
        let mut edges: Vec<(f64, u32, u32)> = boundary_edges(self.mesh)
            .into_iter()
            .map(|(a, b)| (self.length(a, b), a, b))
            .collect();
        edges.sort_by(|x, y| y.0.total_cmp(&x.0));
        let before = (report.splits, report.collapses);
        for &(l, a, b) in edges.iter().filter(|e| e.0 > hi * h) {
            if self.free(a, b) && self.length(a, b) == l {
                self.try_split(a, b, report);
            }
        }
        for &(l, a, b) in edges.iter().rev().filter(|e| e.0 < lo * h) {
            if self.free(a, b) && self.length(a, b) == l && !self.try_collapse(a, b, report) {
                self.try_collapse(b, a, report);
            }
        }
        before != (report.splits, report.collapses)
    }

    fn length(&self, a: u32, b: u32) -> f64 {
        (self.mesh.points[a as usize] - self.mesh.points[b as usize]).norm()
    }

    fn free(&self, a: u32, b: u32) -> bool {
        !self.locked[a as usize] && !self.locked[b as usize]
    }

    /// The corners of cell `c` with `from` replaced by `to`.
    fn corners_with(&self, c: u32, from: u32, to: &Point<D>) -> Vec<Point<D>> {
        self.mesh
            .cell(c as usize)
            .iter()
            .map(|&v| {
                if v == from {
                    *to
                } else {
                    self.mesh.points[v as usize]
                }
            })
            .collect()
    }

    fn quality(&self, c: u32) -> f64 {
        let x: Vec<Point<D>> = (self.mesh.cell(c as usize).iter())
            .map(|&v| self.mesh.points[v as usize])
            .collect();
        inverse_mean_ratio(&x).q
    }

    /// Whether every cell of `corners` is valid and within `bound`.
    fn acceptable(corners: &[Vec<Point<D>>], bound: f64) -> bool {
        corners.iter().all(|x| {
            let q = inverse_mean_ratio(x);
            !q.inverted && q.q <= bound
        })
    }

    /// Locks the vertices of the cells of `v`.
    fn lock_star(&mut self, v: u32) {
        for &c in &self.cells_of[v as usize] {
            for &w in self.mesh.cell(c as usize) {
                self.locked[w as usize] = true;
            }
        }
    }

    /// Splits boundary edge `(a, b)` at its projected midpoint with the cells on it.
    fn try_split(&mut self, a: u32, b: u32, report: &mut AdaptReport) -> bool {
        let (pa, pb) = (self.mesh.points[a as usize], self.mesh.points[b as usize]);
        let m = (self.project)(&((pa + pb) * 0.5));
        let shared: Vec<u32> = (self.cells_of[a as usize].iter())
            .filter(|c| self.mesh.cell(**c as usize).contains(&b))
            .copied()
            .collect();
        let worst = shared.iter().map(|&c| self.quality(c)).fold(0.0, f64::max);
        let bound = worst.max(self.params.max_quality);
        let children: Vec<Vec<Point<D>>> = shared
            .iter()
            .flat_map(|&c| [self.corners_with(c, a, &m), self.corners_with(c, b, &m)])
            .collect();
        if shared.is_empty() || !Self::acceptable(&children, bound) {
            report.refused += 1;
            return false;
        }
        self.lock_star(a);
        self.lock_star(b);
        let new = self.mesh.points.len() as u32;
        self.mesh.points.push(m);
        self.mesh
            .boundary_id
            .push(self.mesh.boundary_id[a as usize]);
        for t in self.tracked.iter_mut() {
            let mid = (t[a as usize] + t[b as usize]) * 0.5;
            t.push(mid);
        }
        let id = self.ids.next;
        self.ids.next += 1;
        let parents = [self.ids.id[a as usize], self.ids.id[b as usize]];
        self.ids.id.push(id);
        self.ids.parents.insert(id, parents);
        self.locked.push(true);
        self.removed_vertex.push(false);
        self.cells_of.push(Vec::new());
        for &c in &shared {
            let nv = D + 1;
            let start = c as usize * nv;
            let mut copy: Vec<u32> = self.mesh.cells[start..start + nv].to_vec();
            for v in &mut self.mesh.cells[start..start + nv] {
                if *v == a {
                    *v = new;
                }
            }
            for v in &mut copy {
                if *v == b {
                    *v = new;
                }
            }
            self.mesh.cells.extend(copy);
            self.mesh.regions.push(self.mesh.regions[c as usize]);
            self.dead_cell.push(false);
        }
        if let Some(s) = self
            .component_size
            .get_mut(&self.mesh.boundary_id[a as usize])
        {
            *s += 1;
        }
        report.splits += 1;
        report.inserted.push(id);
        true
    }

    /// Collapses boundary edge `(keep, gone)`: `gone` is removed, its cells take `keep` (which
    /// stays where it is), the cells on the edge vanish.
    fn try_collapse(&mut self, keep: u32, gone: u32, report: &mut AdaptReport) -> bool {
        let (k, g) = (keep as usize, gone as usize);
        let comp = self.mesh.boundary_id[g];
        let small =
            self.component_size.get(&comp).copied().unwrap_or(0) <= self.params.min_component;
        if comp == 0 || self.mesh.boundary_id[k] != comp || small || !self.link_condition(k, g) {
            report.refused += 1;
            return false;
        }
        let pk = self.mesh.points[k];
        let (on_edge, moved): (Vec<u32>, Vec<u32>) =
            (self.cells_of[g].iter()).partition(|c| self.mesh.cell(**c as usize).contains(&keep));
        let worst = (self.cells_of[g].iter())
            .map(|&c| self.quality(c))
            .fold(0.0, f64::max);
        let after: Vec<Vec<Point<D>>> = moved
            .iter()
            .map(|&c| self.corners_with(c, gone, &pk))
            .collect();
        if !Self::acceptable(&after, worst.max(self.params.max_quality)) {
            report.refused += 1;
            return false;
        }
        self.lock_star(keep);
        self.lock_star(gone);
        for &c in &on_edge {
            self.dead_cell[c as usize] = true;
        }
        for &c in &moved {
            let nv = D + 1;
            for v in &mut self.mesh.cells[c as usize * nv..(c as usize + 1) * nv] {
                if *v == gone {
                    *v = keep;
                }
            }
        }
        self.removed_vertex[g] = true;
        report.removed.push(self.ids.id[g]);
        if let Some(s) = self.component_size.get_mut(&comp) {
            *s -= 1;
        }
        report.collapses += 1;
        true
    }

    /// The link condition at the vertex level: the vertices that share a cell with both `a` and
    /// `b` are exactly those of the cells on the edge `ab`.
    fn link_condition(&self, a: usize, b: usize) -> bool {
        let star = |v: usize| -> Vec<u32> {
            let mut s: Vec<u32> = (self.cells_of[v].iter())
                .flat_map(|&c| self.mesh.cell(c as usize).iter().copied())
                .filter(|&w| w as usize != a && w as usize != b)
                .collect();
            s.sort_unstable();
            s.dedup();
            s
        };
        let (sa, sb) = (star(a), star(b));
        let common: Vec<u32> = sa
            .iter()
            .filter(|v| sb.binary_search(v).is_ok())
            .copied()
            .collect();
        let mut edge: Vec<u32> = (self.cells_of[a].iter())
            .filter(|&&c| self.mesh.cell(c as usize).contains(&(b as u32)))
            .flat_map(|&c| self.mesh.cell(c as usize).iter().copied())
            .filter(|&w| w as usize != a && w as usize != b)
            .collect();
        edge.sort_unstable();
        edge.dedup();
        !edge.is_empty() && common == edge
    }

    /// Drops the dead cells and the removed vertices, renumbering the rest in order.
    fn finish(self) {
        let nv = D + 1;
        let mut new_index = vec![u32::MAX; self.mesh.n_points()];
        let mut next = 0u32;
        for (v, slot) in new_index.iter_mut().enumerate() {
            if !self.removed_vertex[v] {
                *slot = next;
                next += 1;
            }
        }
        let keep = |v: usize| !self.removed_vertex[v];
        let mut cells = Vec::with_capacity(self.mesh.cells.len());
        let mut regions = Vec::with_capacity(self.mesh.regions.len());
        for c in (0..self.dead_cell.len()).filter(|&c| !self.dead_cell[c]) {
            cells.extend(
                self.mesh.cells[c * nv..(c + 1) * nv]
                    .iter()
                    .map(|&v| new_index[v as usize]),
            );
            regions.push(self.mesh.regions[c]);
        }
        self.mesh.cells = cells;
        self.mesh.regions = regions;
        retain_by(&mut self.mesh.points, keep);
        retain_by(&mut self.mesh.boundary_id, keep);
        retain_by(&mut self.ids.id, keep);
        for t in self.tracked.iter_mut() {
            retain_by(t, keep);
        }
    }
}

/// Keeps the entries `v` of `x` with `keep(v)`.
fn retain_by<T>(x: &mut Vec<T>, keep: impl Fn(usize) -> bool) {
    let mut i = 0;
    x.retain(|_| {
        i += 1;
        keep(i - 1)
    });
}

/// The edges of the boundary and interface facets, each once, as `(smaller, larger)`.
pub fn boundary_edges<const D: usize>(mesh: &Mesh<D>) -> Vec<(u32, u32)>
where
    Dim<D>: Dimension<D>,
{
    let mut e: Vec<(u32, u32)> = mesh
        .boundary_facets()
        .chunks_exact(D)
        .flat_map(|f| {
            <Dim<D>>::FACET_EDGES
                .iter()
                .map(|&[a, b]| (f[a].min(f[b]), f[a].max(f[b])))
        })
        .collect();
    e.sort_unstable();
    e.dedup();
    e
}

/// The boundary of the adapted `mesh` (its facets and, per surface point, the mesh vertex),
/// oriented facet by facet like the boundary before the adaptation, `old` (with the id of each
/// of its points in `old_ids`): a facet with the ids of an old facet as that one, the others
/// (around inserted or collapsed vertices) consistently with their neighbours across a shared
/// ridge (a vertex in 2D, an edge in 3D). The mesh's own facets face out of their cell, which
/// is not the tracked boundary's convention on interfaces.
pub fn adapted_boundary<const D: usize>(
    mesh: &Mesh<D>,
    ids: &VertexIds,
    old: &Surface<D>,
    old_ids: &[u64],
) -> Result<(Surface<D>, Vec<u32>)>
where
    Dim<D>: Dimension<D>,
{
    let (s, vertex_of) = mesh_boundary(mesh)?;
    let id_of = |p: u32| ids.id[vertex_of[p as usize] as usize];
    let mut known: HashMap<Vec<u64>, Vec<u64>> = HashMap::new();
    for f in old.facets.chunks_exact(D) {
        let o: Vec<u64> = f.iter().map(|&p| old_ids[p as usize]).collect();
        let mut key = o.clone();
        key.sort_unstable();
        known.insert(key, o);
    }
    let facets: Vec<&[u32]> = s.facets.chunks_exact(D).collect();
    // Per facet: kept as the mesh gives it (true) or flipped (false), once known.
    let mut keep: Vec<Option<bool>> = facets
        .iter()
        .map(|f| {
            let n: Vec<u64> = f.iter().map(|&p| id_of(p)).collect();
            let mut key = n.clone();
            key.sort_unstable();
            known.get(&key).map(|o| odd(&n) == odd(o))
        })
        .collect();
    // Facets around every ridge, with the ridge's induced orientation.
    let mut around: HashMap<Vec<u32>, Vec<(usize, bool)>> = HashMap::new();
    for (fi, f) in facets.iter().enumerate() {
        for k in 0..D {
            let mut r: Vec<u32> = f
                .iter()
                .enumerate()
                .filter(|e| e.0 != k)
                .map(|e| *e.1)
                .collect();
            let sign = (k % 2 == 0) != odd(&r);
            r.sort_unstable();
            around.entry(r).or_default().push((fi, sign));
        }
    }
    let mut queue: Vec<usize> = (0..facets.len()).filter(|&f| keep[f].is_some()).collect();
    while let Some(fi) = queue.pop() {
        let Some(kf) = keep[fi] else { continue };
        for k in 0..D {
            let mut r: Vec<u32> = (facets[fi].iter().enumerate())
                .filter(|e| e.0 != k)
                .map(|e| *e.1)
                .collect();
            let sign = ((k % 2 == 0) != odd(&r)) == kf;
            r.sort_unstable();
            let Some(list) = around.get(&r).filter(|l| l.len() == 2) else {
                continue;
            };
            for &(g, sg) in list.iter().filter(|(g, _)| *g != fi) {
                if keep[g].is_none() {
                    // Consistent neighbours induce opposite orientations on their ridge.
                    keep[g] = Some(sg != sign);
                    queue.push(g);
                }
            }
        }
    }
    let mut out = s.facets.clone();
    for (f, k) in out.chunks_exact_mut(D).zip(&keep) {
        if *k == Some(false) {
            f.swap(0, 1);
        }
    }
    Ok((
        Surface {
            points: s.points,
            facets: out,
        },
        vertex_of,
    ))
}

/// Whether the sequence of distinct values `v` is an odd permutation of its sorted order.
fn odd<T: PartialOrd>(v: &[T]) -> bool {
    let mut n = 0;
    for i in 0..v.len() {
        n += v[i + 1..].iter().filter(|w| **w < v[i]).count();
    }
    n % 2 == 1
}
