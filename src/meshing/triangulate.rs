//! Step 10 of Algorithm 1 in 2D: the initial triangle mesh of the pre-treatment slice, by
//! constrained Delaunay refinement (spade), in the spirit of Triangle's `pq<angle>a<area>`.
//!
//! The given boundary vertices are kept exactly, in their order, as the first points of the mesh
//! so that FEMWARP can move them to their targets. By default no Steiner point is put on a
//! boundary segment (Triangle's `-Y`); with [`TriangulateOptions::split_boundary`] segments may
//! be split and each new boundary vertex is reported with the segment and the parameter it lies
//! at, so its target can be interpolated along the boundary.
//!
//! Sizes: spade's refinement takes one global area limit, so grading is built on top of it: a
//! size field `h(x) = h0 + grade * d(x)` (edge length growing linearly with the distance `d` to
//! the ventricle boundary) gives the area limit `sqrt(3)/4 h(x)^2` of the equilateral triangle of
//! that edge; after each refinement the centroid of every triangle above its local limit is
//! inserted and the triangulation refined again for the angle bound, until no triangle is too
//! large.
//!
//! Regions: tissue is region [`TISSUE`] (0); the ventricles are holes ([`RegionMode::Holes`]) or
//! meshed too as region [`CSF`] (1), conforming to the tissue along the ventricle boundary.

use super::domain::Domain;
use super::{MeshingError, RegionMode, CSF, TISSUE};
use crate::geometry::{simplex_angles, Mesh, Point, Surface};
use crate::Result;
use spade::handles::FixedVertexHandle;
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, DelaunayTriangulation, HasPosition, Point2,
    RefinementParameters, Triangulation,
};

/// Controls of [`triangulate`], after Triangle's switches.
#[derive(Debug, Clone, PartialEq)]
pub struct TriangulateOptions {
    /// Minimum angle in degrees (Triangle's `q`). Spade guarantees termination up to about 30.
    pub min_angle: f64,
    /// Largest triangle area at the ventricle boundary (Triangle's `a`). `None`: the area of
    /// the equilateral triangle whose edge is the median ventricle boundary segment.
    pub max_area: Option<f64>,
    /// Grading: how fast the edge length grows with the distance to the ventricle boundary
    /// (`h = h0 + grade * d`); 0 gives a uniform size.
    pub grade: f64,
    /// Ventricles as holes or as a CSF region.
    pub regions: RegionMode,
    /// Allow Steiner points on the boundary segments (off by default: the boundary is kept).
    pub split_boundary: bool,
    /// Upper limit on the number of mesh vertices; hitting it is a run-time failure.
    pub max_vertices: usize,
}

impl Default for TriangulateOptions {
    fn default() -> Self {
        TriangulateOptions {
            min_angle: 30.0,
            max_area: None,
            grade: 0.0,
            regions: RegionMode::Holes,
            split_boundary: false,
            max_vertices: 20_000_000,
        }
    }
}

impl TriangulateOptions {
    /// The area of the equilateral triangle with edge `h`: the area limit that asks for edge
    /// length `h` (the `--size` option).
    pub fn area_for_size(h: f64) -> f64 {
        3f64.sqrt() / 4.0 * h * h
    }
}

/// A Steiner point put on a boundary segment (only with [`TriangulateOptions::split_boundary`]):
/// it lies at `(1 - t) * points[a] + t * points[b]`, so its target is the same combination of
/// the targets of `a` and `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundarySteiner {
    /// Its index in the mesh.
    pub point: u32,
    /// Start of the input segment it lies on.
    pub a: u32,
    /// End of that segment.
    pub b: u32,
    /// Position along the segment, in (0, 1).
    pub t: f64,
}

/// Why a cell keeps an angle below the requested minimum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SmallAngleCause {
    /// The small angle sits at an input vertex where two boundary segments meet at `angle`
    /// degrees (below 60, which refinement cannot resolve).
    InputCorner {
        /// The input vertex.
        vertex: u32,
        /// The angle between its two boundary segments on the cell's side, in degrees.
        angle: f64,
    },
    /// The cell joins two different boundary components closer than the requested size.
    NarrowGap,
    /// The cell lies on a kept boundary segment that refinement was not allowed to split (the
    /// segment is long for the requested angle; `split_boundary` resolves it).
    BoundarySegment,
    /// The cell touches the boundary, or its circumcentre encroaches a kept boundary segment
    /// (lies in its diametral circle), so refinement was not allowed to insert it.
    NearBoundary,
    /// None of the above (should not happen).
    Interior,
}

/// A cell whose smallest angle is below [`TriangulateOptions::min_angle`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmallAngle {
    /// Cell index.
    pub cell: usize,
    /// Its smallest angle, in degrees.
    pub angle: f64,
    /// Why refinement left it.
    pub cause: SmallAngleCause,
}

/// The result of [`triangulate`]: the mesh and what the refinement could not achieve.
#[derive(Debug, Clone)]
pub struct TriangulateReport {
    /// The mesh. Its first `input_points` points are the surface's points, in order; cells are
    /// labelled [`TISSUE`] or [`CSF`]; `boundary_id` marks boundary and interface vertices.
    pub mesh: Mesh<2>,
    /// Number of input boundary points at the start of `mesh.points`.
    pub input_points: usize,
    /// Steiner points on boundary segments (empty unless `split_boundary`).
    pub boundary_steiner: Vec<BoundarySteiner>,
    /// Cells with an angle below the requested minimum, with the reason.
    pub small_angles: Vec<SmallAngle>,
    /// Cells whose vertices are all prescribed (boundary or interface vertices) that no interior
    /// edge split could avoid: all three edges on the boundary, or the pass limit was hit.
    pub all_prescribed: Vec<usize>,
    /// Interior edges split to avoid cells with only prescribed vertices.
    pub splits: usize,
    /// Refinement passes (grading and splits each need one more).
    pub passes: usize,
    /// The edge length asked for at the ventricle boundary (`h0`).
    pub size: f64,
}

type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

fn p2(p: &Point<2>) -> Point2<f64> {
    Point2::new(p[0], p[1])
}

/// A vertex of the distance structure: a ventricle boundary point and its index.
#[derive(Debug, Clone, Copy)]
struct RefVertex {
    p: Point2<f64>,
    id: u32,
}

impl HasPosition for RefVertex {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.p
    }
}

/// The size field: target edge length `h0 + grade * d(x)`, `d` the distance to the reference
/// (ventricle) boundary, found by nearest boundary vertex and then its two segments.
struct SizeField {
    h0: f64,
    grade: f64,
    points: Vec<Point<2>>,
    /// Per point: its neighbours along the loop.
    nbr: Vec<[u32; 2]>,
    tree: Option<DelaunayTriangulation<RefVertex>>,
}

fn point_segment_distance(p: &Point<2>, a: &Point<2>, b: &Point<2>) -> f64 {
    (p - crate::boundary::nearest_on_segment(p, a, b)).norm()
}

impl SizeField {
    fn distance(&self, p: &Point<2>) -> f64 {
        let Some(tree) = &self.tree else { return 0.0 };
        let Some(v) = tree.nearest_neighbor(p2(p)) else {
            return 0.0;
        };
        let id = v.data().id as usize;
        let a = self.points[id];
        let [u, w] = self.nbr[id];
        point_segment_distance(p, &a, &self.points[u as usize]).min(point_segment_distance(
            p,
            &a,
            &self.points[w as usize],
        ))
    }

    fn area(&self, p: &Point<2>) -> f64 {
        let h = self.h0 + self.grade * self.distance(p);
        TriangulateOptions::area_for_size(h)
    }
}

/// The triangulation of one set of closed loops (spade's even-odd rule decides inside).
struct Refined {
    /// All vertices; the first `n_input` are the given ones, in order.
    points: Vec<Point<2>>,
    /// Inner triangles, counter-clockwise.
    triangles: Vec<[u32; 3]>,
    /// Per input segment `(a, b)`: the vertices strictly between `a` and `b` along it.
    chains: Vec<Vec<u32>>,
    splits: usize,
    passes: usize,
}

/// Constrained Delaunay refinement of the region bounded by `segments` (indices into `points`)
/// with the size field; `split` allows Steiner points on the segments.
fn refine_region(
    points: &[Point<2>],
    segments: &[[u32; 2]],
    size: &SizeField,
    opts: &TriangulateOptions,
    split: bool,
    far: f64,
) -> Result<Refined> {
    let n = points.len();
    let verts: Vec<Point2<f64>> = points.iter().map(p2).collect();
    let edges: Vec<[usize; 2]> = segments
        .iter()
        .map(|s| [s[0] as usize, s[1] as usize])
        .collect();
    let mut conflict = None;
    let mut cdt: Cdt =
        Cdt::try_bulk_load_cdt(verts, edges, |e| conflict = Some(e)).map_err(|e| {
            MeshingError::CannotTriangulate {
                message: e.to_string(),
            }
        })?;
    if let Some(e) = conflict {
        return Err(MeshingError::SegmentCrossesAnother { a: e[0], b: e[1] }.into());
    }
    if cdt.num_vertices() != n {
        return Err(MeshingError::RepeatedBoundaryPoints.into());
    }
    let a_cap = if opts.grade > 0.0 {
        TriangulateOptions::area_for_size(size.h0 + opts.grade * far)
    } else {
        TriangulateOptions::area_for_size(size.h0)
    };
    let mut params = RefinementParameters::<f64>::new()
        .with_angle_limit(AngleLimit::from_deg(opts.min_angle))
        .with_max_allowed_area(a_cap)
        .exclude_outer_faces(true)
        .with_max_additional_vertices(opts.max_vertices.saturating_sub(n));
    if !split {
        params = params.keep_constraint_edges();
    }
    let (mut splits, mut passes) = (0, 0);
    let mut excluded;
    loop {
        passes += 1;
        let result = cdt.refine(params.clone());
        if !result.refinement_complete || cdt.num_vertices() >= opts.max_vertices {
            return Err(MeshingError::VertexLimit {
                vertices: cdt.num_vertices(),
                limit: opts.max_vertices,
            }
            .into());
        }
        excluded = vec![false; cdt.num_all_faces()];
        for f in &result.excluded_faces {
            excluded[f.index()] = true;
        }
        // Prescribed vertices: the ends of constraint edges (input and boundary Steiner points).
        let mut prescribed = vec![false; cdt.num_vertices()];
        for e in cdt.undirected_edges() {
            if e.is_constraint_edge() {
                for v in e.vertices() {
                    prescribed[v.fix().index()] = true;
                }
            }
        }
        let mut inserts: Vec<Point2<f64>> = Vec::new();
        let mut midpoints = 0;
        for face in cdt.inner_faces() {
            if excluded[face.fix().index()] {
                continue;
            }
            let vs = face.vertices();
            if vs.iter().all(|v| prescribed[v.fix().index()]) {
                // Split the longest interior edge at its midpoint (the insertion legalizes).
                let best = face
                    .adjacent_edges()
                    .into_iter()
                    .filter(|e| !e.is_constraint_edge())
                    .max_by(|a, b| a.length_2().total_cmp(&b.length_2()));
                if let Some(e) = best {
                    let [a, b] = e.positions();
                    inserts.push(Point2::new(0.5 * (a.x + b.x), 0.5 * (a.y + b.y)));
                    midpoints += 1;
                }
                continue;
            }
            if opts.grade > 0.0 {
                let [a, b, c] = vs.map(|v| v.position());
                let g = Point::<2>::new((a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0);
                if face.area() > size.area(&g) {
                    inserts.push(p2(&g));
                }
            }
        }
        // Stop when nothing is left to do; the excluded set is then that of the last refine.
        if inserts.is_empty() || passes >= 64 {
            break;
        }
        splits += midpoints;
        for p in inserts {
            cdt.insert(p).map_err(|e| MeshingError::RefinementFailed {
                message: e.to_string(),
            })?;
        }
    }
    let triangles: Vec<[u32; 3]> = cdt
        .inner_faces()
        .filter(|f| !excluded[f.fix().index()])
        .map(|f| f.vertices().map(|v| v.fix().index() as u32))
        .collect();
    let points_out: Vec<Point<2>> = cdt
        .vertices()
        .map(|v| {
            let p = v.position();
            Point::<2>::new(p.x, p.y)
        })
        .collect();
    // Chains of Steiner points along each input segment.
    let mut chains = Vec::with_capacity(segments.len());
    for s in segments {
        let mut chain = Vec::new();
        if split {
            let (a, b) = (s[0] as usize, s[1] as usize);
            let (pa, pb) = (points[a], points[b]);
            let dir = pb - pa;
            let mut prev = usize::MAX;
            let mut cur = a;
            while cur != b {
                let next = cdt
                    .vertex(FixedVertexHandle::from_index(cur))
                    .out_edges()
                    .filter(|e| e.is_constraint_edge())
                    .map(|e| e.to().fix().index())
                    .find(|&w| {
                        w != prev
                            && (w == b
                                || (w >= n && {
                                    let q = points_out[w] - pa;
                                    let t = q.dot(&dir);
                                    t > 0.0
                                        && t < dir.norm_squared()
                                        && (q[0] * dir[1] - q[1] * dir[0]).abs()
                                            <= 1e-9 * dir.norm_squared()
                                }))
                    });
                let Some(w) = next else {
                    return Err(MeshingError::LostSegment { a, b }.into());
                };
                if w != b {
                    chain.push(w as u32);
                }
                prev = cur;
                cur = w;
            }
        }
        chains.push(chain);
    }
    Ok(Refined {
        points: points_out,
        triangles,
        chains,
        splits,
        passes,
    })
}

/// Meshes the domain bounded by `surface` (outer loops counter-clockwise, ventricle loops
/// clockwise) by constrained Delaunay refinement.
///
/// Errors ([`MeshingError`]): bad input (exit code 2) for a boundary that is not a set of
/// simple, non-crossing, consistently nested and oriented closed loops; a failure (exit code 1)
/// when the vertex limit is hit.
pub fn triangulate(surface: &Surface<2>, opts: &TriangulateOptions) -> Result<TriangulateReport> {
    if !(opts.min_angle >= 0.0 && opts.min_angle <= 34.0) {
        return Err(MeshingError::MinAngle {
            angle: opts.min_angle,
        }
        .into());
    }
    if let Some(a) = opts.max_area {
        if !(a > 0.0 && a.is_finite()) {
            return Err(MeshingError::MaxArea { area: a }.into());
        }
    }
    if !(opts.grade >= 0.0 && opts.grade.is_finite()) {
        return Err(MeshingError::TriangulateGrade { grade: opts.grade }.into());
    }
    let domain = Domain::new(surface)?;
    let pts = &surface.points;
    let n = pts.len();
    // Reference boundary for the size field: the ventricles, or every loop when there are none.
    let has_holes = (0..domain.loops.len()).any(|k| domain.is_hole(k));
    let mut nbr = vec![[0u32; 2]; n];
    let mut refv = Vec::new();
    let mut lengths = Vec::new();
    for (k, l) in domain.loops.iter().enumerate() {
        let m = l.len();
        for i in 0..m {
            nbr[l[i] as usize] = [l[(i + m - 1) % m], l[(i + 1) % m]];
        }
        if domain.is_hole(k) || !has_holes {
            for i in 0..m {
                let p = pts[l[i] as usize];
                refv.push(RefVertex {
                    p: p2(&p),
                    id: l[i],
                });
                lengths.push((pts[l[(i + 1) % m] as usize] - p).norm());
            }
        }
    }
    lengths.sort_unstable_by(f64::total_cmp);
    let h0 = match opts.max_area {
        Some(a) => (4.0 * a / 3f64.sqrt()).sqrt(),
        None => lengths[lengths.len() / 2],
    };
    let tree = if opts.grade > 0.0 {
        Some(
            DelaunayTriangulation::<RefVertex>::bulk_load(refv).map_err(|e| {
                MeshingError::BadBoundaryPoints {
                    message: e.to_string(),
                }
            })?,
        )
    } else {
        None
    };
    let size = SizeField {
        h0,
        grade: opts.grade,
        points: pts.clone(),
        nbr,
        tree,
    };
    let (mut lo, mut hi) = (pts[0], pts[0]);
    for p in pts {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let far = (hi - lo).norm();

    // Pass 1: the tissue (every loop; spade's even-odd rule leaves the ventricles out).
    let segments: Vec<[u32; 2]> = domain
        .loops
        .iter()
        .flat_map(|l| (0..l.len()).map(move |i| [l[i], l[(i + 1) % l.len()]]))
        .collect();
    let tissue = refine_region(pts, &segments, &size, opts, opts.split_boundary, far)?;

    // Assemble: input points, then Steiner points in order of first appearance.
    let mut points: Vec<Point<2>> = pts.clone();
    let mut map = vec![u32::MAX; tissue.points.len()];
    for (i, m) in map.iter_mut().enumerate().take(n) {
        *m = i as u32;
    }
    let mut cells: Vec<u32> = Vec::with_capacity(tissue.triangles.len() * 3);
    let remap = |v: u32, map: &mut Vec<u32>, points: &mut Vec<Point<2>>, src: &[Point<2>]| {
        if map[v as usize] == u32::MAX {
            map[v as usize] = points.len() as u32;
            points.push(src[v as usize]);
        }
        map[v as usize]
    };
    // Boundary Steiner points first (right after the input), so they are easy to find.
    let mut boundary_steiner = Vec::new();
    for (s, chain) in segments.iter().zip(&tissue.chains) {
        let (pa, pb) = (pts[s[0] as usize], pts[s[1] as usize]);
        let l2 = (pb - pa).norm_squared();
        for &w in chain {
            let id = remap(w, &mut map, &mut points, &tissue.points);
            let t = (tissue.points[w as usize] - pa).dot(&(pb - pa)) / l2;
            boundary_steiner.push(BoundarySteiner {
                point: id,
                a: s[0],
                b: s[1],
                t,
            });
        }
    }
    for t in &tissue.triangles {
        for &v in t {
            let id = remap(v, &mut map, &mut points, &tissue.points);
            cells.push(id);
        }
    }
    let mut regions = vec![TISSUE; tissue.triangles.len()];
    let (mut splits, mut passes) = (tissue.splits, tissue.passes);

    // Pass 2 (CSF): every loop but the outermost ones, with the tissue's boundary vertices, so
    // the even-odd rule now selects the ventricles; their boundary is kept as refined above.
    if opts.regions == RegionMode::Csf && has_holes {
        let mut local_of = vec![u32::MAX; points.len()];
        let mut local_pts: Vec<Point<2>> = Vec::new();
        let mut global: Vec<u32> = Vec::new();
        let mut segs2: Vec<[u32; 2]> = Vec::new();
        let mut seg_index = 0;
        for (k, l) in domain.loops.iter().enumerate() {
            let m = l.len();
            for i in 0..m {
                let s = seg_index + i;
                if domain.depth[k] == 0 {
                    continue;
                }
                let mut chain: Vec<u32> = vec![map[segments[s][0] as usize]];
                chain.extend(tissue.chains[s].iter().map(|&w| map[w as usize]));
                chain.push(map[segments[s][1] as usize]);
                for w in chain.windows(2) {
                    let mut loc = [0u32; 2];
                    for (j, &g) in w.iter().enumerate() {
                        if local_of[g as usize] == u32::MAX {
                            local_of[g as usize] = local_pts.len() as u32;
                            local_pts.push(points[g as usize]);
                            global.push(g);
                        }
                        loc[j] = local_of[g as usize];
                    }
                    segs2.push(loc);
                }
            }
            seg_index += m;
        }
        let csf = refine_region(&local_pts, &segs2, &size, opts, false, far)?;
        let n_local = local_pts.len();
        let mut map2 = vec![u32::MAX; csf.points.len()];
        map2[..n_local].copy_from_slice(&global);
        for t in &csf.triangles {
            for &v in t {
                let id = remap(v, &mut map2, &mut points, &csf.points);
                cells.push(id);
            }
            regions.push(CSF);
        }
        splits += csf.splits;
        passes += csf.passes;
    }

    // The boundary and interface edges: the input segments, split into their chains.
    let mut boundary_edges = Vec::with_capacity(segments.len());
    for (s, chain) in segments.iter().zip(&tissue.chains) {
        let mut prev = s[0];
        for &w in chain.iter().chain(std::iter::once(&s[1])) {
            let w = map[w as usize];
            boundary_edges.push((prev, w));
            prev = w;
        }
    }
    // The mesh is built directly rather than by `Mesh::new`: the boundary and interface edges
    // are known (the loop segments and their chains), so the component labels come from them
    // with the same convention as `Mesh::topological_boundary_ids` (1, 2, ... in order of the
    // smallest vertex index) without sorting every facet; validation is the foundation's.
    let np = points.len();
    let mut mesh = Mesh {
        points,
        cells,
        regions,
        boundary_id: vec![0; np],
    };
    mesh.validate()?;
    if let Some(c) = {
        use rayon::prelude::*;
        (0..mesh.n_cells())
            .into_par_iter()
            .with_min_len(4096)
            .find_first(|&c| mesh.cell_det(c) <= 0.0)
    } {
        return Err(MeshingError::NotCounterClockwise { triangle: c }.into());
    }
    mesh.boundary_id = component_labels(np, &boundary_edges);
    let (small_angles, all_prescribed) =
        diagnose(&mesh, &boundary_edges, &domain, surface, opts.min_angle);
    Ok(TriangulateReport {
        mesh,
        input_points: n,
        boundary_steiner,
        small_angles,
        all_prescribed,
        splits,
        passes,
        size: h0,
    })
}

/// Labels the vertices of `edges` by connected component, 1, 2, ... in order of their smallest
/// vertex index (0 for vertices on no edge): the convention of
/// [`Mesh::topological_boundary_ids`].
fn component_labels(n: usize, edges: &[(u32, u32)]) -> Vec<u32> {
    let mut sets = crate::geometry::UnionFind::new(n);
    let mut on = vec![false; n];
    for &(a, b) in edges {
        on[a as usize] = true;
        on[b as usize] = true;
        sets.union(a, b);
    }
    sets.labels(&on)
}

/// Whether the circumcentre of the triangle `x` lies in the diametral circle of a boundary edge
/// (linear in the boundary: only called for the few cells below the angle bound).
fn encroaches(
    x: &[Point<2>],
    bedges: &std::collections::HashSet<(u32, u32)>,
    mesh: &Mesh<2>,
) -> bool {
    let (a, b) = (x[1] - x[0], x[2] - x[0]);
    let d = 2.0 * (a[0] * b[1] - a[1] * b[0]);
    let (a2, b2) = (a.norm_squared(), b.norm_squared());
    let cc = x[0] + Point::<2>::new(b[1] * a2 - a[1] * b2, a[0] * b2 - b[0] * a2) / d;
    bedges.iter().any(|&(u, v)| {
        let (pu, pv) = (mesh.points[u as usize], mesh.points[v as usize]);
        (cc - (pu + pv) * 0.5).norm_squared() < 0.25 * (pv - pu).norm_squared()
    })
}

/// Finds the cells below the angle bound (with a cause) and the cells with only prescribed
/// vertices.
fn diagnose(
    mesh: &Mesh<2>,
    boundary_edges: &[(u32, u32)],
    domain: &Domain,
    surface: &Surface<2>,
    min_angle: f64,
) -> (Vec<SmallAngle>, Vec<usize>) {
    let pts = &surface.points;
    let n = pts.len();
    // Input corner angle on the tissue side (left of the loop direction), in degrees.
    let mut corner = vec![180.0f64; n];
    for l in &domain.loops {
        let m = l.len();
        for i in 0..m {
            let (u, v, w) = (l[(i + m - 1) % m], l[i], l[(i + 1) % m]);
            let (a, b) = (
                pts[w as usize] - pts[v as usize],
                pts[u as usize] - pts[v as usize],
            );
            // Angle swept counter-clockwise from the outgoing to the incoming segment.
            let ang = (a[0] * b[1] - a[1] * b[0]).atan2(a.dot(&b)).to_degrees();
            corner[v as usize] = if ang < 0.0 { ang + 360.0 } else { ang };
        }
    }
    let bedges: std::collections::HashSet<(u32, u32)> = boundary_edges
        .iter()
        .map(|&(a, b)| (a.min(b), a.max(b)))
        .collect();
    use rayon::prelude::*;
    let allp: Vec<usize> = (0..mesh.n_cells())
        .into_par_iter()
        .with_min_len(4096)
        .filter(|&c| {
            mesh.cell(c)
                .iter()
                .all(|&v| mesh.boundary_id[v as usize] != 0)
        })
        .collect();
    // Slightly below the bound's cosine so that no cell the exact test flags is missed.
    let cos_bound = (min_angle - 1e-6).to_radians().cos() - 1e-12;
    let below: Vec<(usize, f64)> = (0..mesh.n_cells())
        .into_par_iter()
        .with_min_len(4096)
        .filter_map(|c| {
            // Cheap test first: an angle below the bound has a cosine above its cosine.
            let x = mesh.cell_points(c);
            let small = (0..3).any(|k| {
                let (a, b) = (x[(k + 1) % 3] - x[k], x[(k + 2) % 3] - x[k]);
                a.dot(&b) > cos_bound * (a.norm_squared() * b.norm_squared()).sqrt()
            });
            if !small {
                return None;
            }
            let (lo, _) = simplex_angles(&x[..3]);
            (lo < min_angle - 1e-6).then_some((c, lo))
        })
        .collect();
    let mut small = Vec::with_capacity(below.len());
    for (c, lo) in below {
        let t = mesh.cell(c);
        let x = mesh.cell_points(c);
        // The vertex with the smallest angle.
        let mut best = (f64::INFINITY, 0usize);
        for k in 0..3 {
            let (a, b) = (x[(k + 1) % 3] - x[k], x[(k + 2) % 3] - x[k]);
            let ang = (a[0] * b[1] - a[1] * b[0])
                .abs()
                .atan2(a.dot(&b))
                .to_degrees();
            if ang < best.0 {
                best = (ang, k);
            }
        }
        let v = t[best.1];
        let side = |ang: f64| {
            if mesh.regions[c] == CSF {
                360.0 - ang
            } else {
                ang
            }
        };
        let ids: Vec<u32> = t
            .iter()
            .map(|&v| mesh.boundary_id[v as usize])
            .filter(|&b| b != 0)
            .collect();
        let cause = if (v as usize) < n && side(corner[v as usize]) < 60.0 {
            SmallAngleCause::InputCorner {
                vertex: v,
                angle: side(corner[v as usize]),
            }
        } else if ids.windows(2).any(|w| w[0] != w[1]) || (ids.len() == 3 && ids[0] != ids[2]) {
            SmallAngleCause::NarrowGap
        } else if (0..3).any(|k| {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            bedges.contains(&(a.min(b), a.max(b)))
        }) {
            SmallAngleCause::BoundarySegment
        } else if !ids.is_empty() || encroaches(&x, &bedges, mesh) {
            SmallAngleCause::NearBoundary
        } else {
            SmallAngleCause::Interior
        };
        small.push(SmallAngle {
            cell: c,
            angle: lo,
            cause,
        });
    }
    (small, allp)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::simplex_measure;
    use crate::meshing::shapes::{brain_slice, disk_with_elliptical_hole};

    fn centroid(m: &Mesh<2>, c: usize) -> Point<2> {
        let x = m.cell_points(c);
        (x[0] + x[1] + x[2]) / 3.0
    }

    fn in_ellipse(p: &Point<2>) -> bool {
        ((p[0] - 0.1) / 0.5).powi(2) + (p[1] / 0.25).powi(2) < 1.0
    }

    /// Properties every mesh must have: input kept first and exactly, valid positive cells,
    /// the measure of the domain, and every small angle explained.
    fn check_common(s: &Surface<2>, r: &TriangulateReport, opts: &TriangulateOptions) {
        let m = &r.mesh;
        assert_eq!(r.input_points, s.points.len());
        assert_eq!(&m.points[..s.points.len()], &s.points[..]);
        assert!(m.validate().is_ok());
        assert_eq!(m.boundary_id, m.topological_boundary_ids());
        for c in 0..m.n_cells() {
            assert!(m.cell_det(c) > 0.0, "cell {c} not positive");
        }
        let total: f64 = (0..m.n_cells())
            .map(|c| simplex_measure(&m.cell_points(c)[..3]))
            .sum();
        let expected = match opts.regions {
            RegionMode::Holes => s.enclosed_measure(),
            RegionMode::Csf => Domain::new(s)
                .unwrap()
                .loops
                .iter()
                .zip(Domain::new(s).unwrap().depth)
                .filter(|(_, d)| *d == 0)
                .map(|(l, _)| super::super::domain::loop_area(&s.points, l))
                .sum(),
        };
        assert!(
            ((total - expected) / expected).abs() < 1e-9,
            "area {total} vs {expected}"
        );
        for c in 0..m.n_cells() {
            let (lo, _) = simplex_angles(&m.cell_points(c)[..3]);
            if lo < opts.min_angle - 1e-6 {
                assert!(
                    r.small_angles.iter().any(|a| a.cell == c),
                    "cell {c} angle {lo} not reported"
                );
            }
        }
        for a in &r.small_angles {
            assert_ne!(a.cause, SmallAngleCause::Interior, "unexplained {a:?}");
        }
        assert!(r.all_prescribed.is_empty(), "{:?}", r.all_prescribed);
        // Every interior vertex is a Steiner point; input points are all on the boundary.
        for p in 0..s.points.len() {
            assert_ne!(m.boundary_id[p], 0);
        }
    }

    #[test]
    fn disk_with_hole_keeps_boundary() {
        let s = disk_with_elliptical_hole(0.05);
        let opts = TriangulateOptions::default();
        let r = triangulate(&s, &opts).unwrap();
        check_common(&s, &r, &opts);
        let m = &r.mesh;
        assert!(r.boundary_steiner.is_empty());
        // Boundary kept: the only boundary vertices are the input ones.
        let nb = m.boundary_id.iter().filter(|&&b| b != 0).count();
        assert_eq!(nb, s.points.len());
        for c in 0..m.n_cells() {
            assert!(!in_ellipse(&centroid(m, c)));
        }
        let bad = r.small_angles.len() as f64 / m.n_cells() as f64;
        assert!(
            bad < 0.01,
            "{} small-angle cells of {}",
            r.small_angles.len(),
            m.n_cells()
        );
        // Cells no larger than asked (the default size is the boundary spacing).
        let amax = TriangulateOptions::area_for_size(r.size);
        for c in 0..m.n_cells() {
            let a = simplex_measure(&m.cell_points(c)[..3]);
            let on_boundary = m.cell(c).iter().any(|&v| m.boundary_id[v as usize] != 0);
            assert!(
                a <= amax * (1.0 + 1e-9) || on_boundary && a <= 2.0 * amax,
                "cell {c} area {a} > {amax}"
            );
        }
    }

    #[test]
    fn csf_region_conforms() {
        let s = disk_with_elliptical_hole(0.05);
        let opts = TriangulateOptions {
            regions: RegionMode::Csf,
            ..Default::default()
        };
        let r = triangulate(&s, &opts).unwrap();
        check_common(&s, &r, &opts);
        let m = &r.mesh;
        let hole_area = -s.enclosed_measure()
            + Domain::new(&s).unwrap().loops[..1]
                .iter()
                .map(|l| super::super::domain::loop_area(&s.points, l))
                .sum::<f64>();
        assert!((m.measure(Some(CSF)) - hole_area).abs() < 1e-9 * hole_area);
        assert!(m.n_cells() > 0 && m.regions.contains(&TISSUE));
        for c in 0..m.n_cells() {
            assert_eq!(m.regions[c] == CSF, in_ellipse(&centroid(m, c)), "cell {c}");
        }
    }

    #[test]
    fn split_boundary_reports_targets() {
        let s = disk_with_elliptical_hole(0.2);
        let opts = TriangulateOptions {
            split_boundary: true,
            max_area: Some(TriangulateOptions::area_for_size(0.05)),
            regions: RegionMode::Csf,
            ..Default::default()
        };
        let r = triangulate(&s, &opts).unwrap();
        check_common(&s, &r, &opts);
        assert!(!r.boundary_steiner.is_empty());
        let m = &r.mesh;
        for b in &r.boundary_steiner {
            let (pa, pb) = (s.points[b.a as usize], s.points[b.b as usize]);
            let q = pa * (1.0 - b.t) + pb * b.t;
            assert!((m.points[b.point as usize] - q).norm() < 1e-12);
            assert!(b.t > 0.0 && b.t < 1.0);
            assert_ne!(m.boundary_id[b.point as usize], 0);
        }
        // Splitting allowed: refinement meets the angle everywhere on this smooth domain.
        assert!(
            r.small_angles.is_empty(),
            "{:?}",
            &r.small_angles[..r.small_angles.len().min(5)]
        );
        let nb = m.boundary_id.iter().filter(|&&b| b != 0).count();
        assert_eq!(nb, s.points.len() + r.boundary_steiner.len());
    }

    #[test]
    fn grading_coarsens_away_from_ventricles() {
        let s = brain_slice(2.0);
        let uniform = triangulate(&s, &TriangulateOptions::default()).unwrap();
        let opts = TriangulateOptions {
            grade: 0.3,
            ..Default::default()
        };
        let graded = triangulate(&s, &opts).unwrap();
        check_common(&s, &graded, &opts);
        assert!(graded.passes > 1);
        assert!(graded.mesh.n_cells() * 2 < uniform.mesh.n_cells());
        // Near the ventricles (within 5 mm of x = +-17, y = 5) cells stay at the fine size;
        // far away (in the rim) they are larger.
        let m = &graded.mesh;
        let amax0 = TriangulateOptions::area_for_size(graded.size);
        let (mut near, mut far) = (Vec::new(), Vec::new());
        for c in 0..m.n_cells() {
            let g = centroid(m, c);
            let a = simplex_measure(&m.cell_points(c)[..3]);
            if g.norm() > 35.0 && g.norm() < 45.0 && g[0].abs() > 30.0 {
                far.push(a);
            } else if (g[0].abs() - 17.0).abs() < 3.0 && (g[1] - 5.0).abs() < 5.0 {
                near.push(a);
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        assert!(!near.is_empty() && !far.is_empty());
        assert!(mean(&near) <= amax0 * 1.5, "{} vs {amax0}", mean(&near));
        assert!(
            mean(&far) > 4.0 * mean(&near),
            "far {} near {}",
            mean(&far),
            mean(&near)
        );
    }

    #[test]
    fn all_prescribed_cells_are_split() {
        // A square with a hole 0.15 from its side, boundary points 0.25 apart: the corners and
        // the gap give cells with three boundary vertices until split.
        let side = |x0: f64, y0: f64, len: f64, k: usize, ccw: bool| {
            let mut v = Vec::new();
            for (dx, dy, sx, sy) in [
                (1., 0., 0., 0.),
                (0., 1., 1., 0.),
                (-1., 0., 1., 1.),
                (0., -1., 0., 1.),
            ] {
                for i in 0..k {
                    let t = len * i as f64 / k as f64;
                    v.push(Point::<2>::new(
                        x0 + sx * len + dx * t,
                        y0 + sy * len + dy * t,
                    ));
                }
            }
            if !ccw {
                v.reverse();
            }
            v
        };
        let s = Surface::from_loops(&[
            side(0.0, 0.0, 4.0, 16, true),
            side(0.15, 1.0, 2.0, 8, false),
        ])
        .unwrap();
        let opts = TriangulateOptions::default();
        let r = triangulate(&s, &opts).unwrap();
        assert!(r.splits > 0, "{} splits, {:?}", r.splits, r.all_prescribed);
        check_common(&s, &r, &opts);
        // A triangular ventricle meshed as CSF is one cell with three boundary edges: reported.
        let outer = vec![
            Point::<2>::new(-2.0, -2.0),
            Point::<2>::new(2.0, -2.0),
            Point::<2>::new(2.0, 2.0),
            Point::<2>::new(-2.0, 2.0),
        ];
        let tri = vec![
            Point::<2>::new(-0.1, 0.0),
            Point::<2>::new(0.0, 0.1),
            Point::<2>::new(0.1, 0.0),
        ];
        let s = Surface::from_loops(&[outer, tri]).unwrap();
        let r = triangulate(
            &s,
            &TriangulateOptions {
                regions: RegionMode::Csf,
                max_area: Some(0.05),
                ..Default::default()
            },
        )
        .unwrap();
        let csf: Vec<usize> = (0..r.mesh.n_cells())
            .filter(|&c| r.mesh.regions[c] == CSF)
            .collect();
        assert_eq!(csf.len(), 1);
        assert_eq!(r.all_prescribed, csf);
    }

    #[test]
    fn bad_input_and_limits() {
        let s = disk_with_elliptical_hole(0.1);
        let e = triangulate(
            &s,
            &TriangulateOptions {
                max_vertices: 500,
                max_area: Some(1e-4),
                ..Default::default()
            },
        )
        .unwrap_err();
        assert_eq!(e.exit_code(), 1, "{e}");
        assert!(e.to_string().contains("vertex limit"));
        for o in [
            TriangulateOptions {
                min_angle: 50.0,
                ..Default::default()
            },
            TriangulateOptions {
                max_area: Some(-1.0),
                ..Default::default()
            },
            TriangulateOptions {
                grade: f64::NAN,
                ..Default::default()
            },
        ] {
            assert_eq!(triangulate(&s, &o).unwrap_err().exit_code(), 2);
        }
        let e = triangulate(&s.reversed(), &TriangulateOptions::default()).unwrap_err();
        assert_eq!(e.exit_code(), 2);
    }
}
