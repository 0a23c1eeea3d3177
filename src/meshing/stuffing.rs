//! Isosurface stuffing (Labelle and Shewchuk, SIGGRAPH 2007): fills the domain `phi < 0` of a
//! level set with tetrahedra cut from a body-centred cubic (BCC) lattice.
//!
//! The lattice has the corners of cubes of side `h` and their centres as vertices; its
//! tetrahedra join two neighbouring centres (a *black* edge of length `h`) to two corners of the
//! square face between them (another black edge); the four other edges are *red* (length
//! `h sqrt(3) / 2`). The algorithm:
//! 1. evaluates `phi` at the lattice vertices and finds a *cut point* on every edge whose
//!    endpoints have strictly opposite signs;
//! 2. *snaps* (warps) every lattice vertex that a cut point comes closer to than `alpha` times
//!    the edge length (`alpha_long` for black, `alpha_short` for red edges) onto the closest
//!    such cut point, where its value becomes zero;
//! 3. fills each lattice tetrahedron with the stencil of its sign pattern; quadrilateral faces
//!    shared by two lattice tetrahedra are split by rules that depend on the face alone (the
//!    paper's parity rule for faces across a black edge), so neighbours agree.
//!
//! With the paper's parameters every dihedral angle lies between about 10.7 and 164.8 degrees,
//! for any level set (the bound holds for any cut point positions the rules allow).
//!
//! With a grade, the lattice is the graded BCC lattice of [`super::graded`]: uniform within a
//! band along the surface, so the stencils, the snapping and the bound above apply there
//! unchanged, and coarser by octree levels inside, where the lattice and transition cells are
//! of a few fixed shapes with dihedral angles in [`TRANSITION_MIN_DIHEDRAL`] to
//! [`TRANSITION_MAX_DIHEDRAL`] degrees (measured over every transition pattern).

use super::graded::{self, GradedLattice, Node};
use super::implicit::{Difference, LevelSet};
use super::{CSF, TISSUE};
use crate::geometry::{simplex_measure, Mesh, Point};
use crate::{Error, Result};
use rayon::prelude::*;

/// Parameters of [`stuff`].
#[derive(Debug, Clone, PartialEq)]
pub struct StuffingOptions {
    /// Lattice spacing `h` (world units): the cube side, the length of the black edges.
    pub size: f64,
    /// Snapping threshold on black (long) edges, as a fraction of the edge length.
    pub alpha_long: f64,
    /// Snapping threshold on red (short) edges.
    pub alpha_short: f64,
    /// Split interior edges so that no cell keeps all four vertices on the boundary (where an
    /// edge split can avoid it), as FEMWARP needs a free vertex in every cell.
    pub split_prescribed: bool,
    /// Refuse lattices with more vertices than this (memory guard).
    pub max_lattice_vertices: usize,
    /// Grading: inside the domain the cell size may grow as `size + grade * d` with the
    /// distance `d` to the surface, in octree levels of the BCC lattice (cells of `size 2^l`);
    /// 0 gives the uniform lattice. Near the surface the lattice stays uniform, so the
    /// boundary, and the cells on it, are those of the uniform lattice.
    pub grade: f64,
}

impl Default for StuffingOptions {
    fn default() -> Self {
        StuffingOptions {
            size: 1.0,
            alpha_long: ALPHA_LONG,
            alpha_short: ALPHA_SHORT,
            split_prescribed: false,
            max_lattice_vertices: 200_000_000,
            grade: 0.0,
        }
    }
}

/// The paper's black-edge threshold for the uniform lattice (dihedral angles in
/// `[10.7, 164.8]` degrees).
pub const ALPHA_LONG: f64 = 0.24462;
/// The paper's red-edge threshold for the uniform lattice.
pub const ALPHA_SHORT: f64 = 0.41189;

/// The smallest dihedral angle of the cells of a graded lattice that no surface touches
/// (degrees): lattice cells of every level and the transition cells between levels, a finite
/// set of shapes, measured over every transition pattern. It is above the uniform stencils'
/// 10.7, so a graded mesh keeps the uniform bounds.
pub const TRANSITION_MIN_DIHEDRAL: f64 = 30.0;
/// The largest dihedral angle of those cells (degrees), measured: 180 - atan(1 / sqrt 2).
pub const TRANSITION_MAX_DIHEDRAL: f64 = 144.7357;

/// The most octree levels a graded lattice uses: its largest cells are `2^5 = 32` times the
/// boundary's (and the lattice's margin grows with them).
pub const MAX_GRADED_LEVELS: u32 = 5;

/// The number of coarser levels worth building for `opts.grade` over a domain of extent `ext`:
/// the size `h 2^l` must be reachable at half the smallest extent.
fn graded_levels(opts: &StuffingOptions, ext: &Point<3>) -> u32 {
    if opts.grade.is_nan() || opts.grade <= 0.0 {
        return 0;
    }
    let reach = 1.0 + opts.grade * 0.5 * ext.min() / opts.size;
    (reach.log2().floor().max(0.0) as u32).min(MAX_GRADED_LEVELS)
}

/// Fills the domain `phi < 0` with tetrahedra by isosurface stuffing on a uniform BCC lattice
/// of spacing `opts.size`. The boundary vertices (those on the zero level) get
/// `boundary_id > 0`.
///
/// Errors (bad input): a non-positive or non-finite size, a lattice size larger than the
/// domain, a domain with no inside (empty mask), or a lattice beyond `max_lattice_vertices`.
pub fn stuff(phi: &dyn LevelSet, opts: &StuffingOptions) -> Result<Mesh<3>> {
    check_grade(opts)?;
    let levels = graded_levels(opts, &(phi.bounds().1 - phi.bounds().0));
    let mesh = stuff_levels(phi, opts, levels)?;
    if opts.split_prescribed {
        super::split::split_prescribed_cells(&mesh)
    } else {
        Ok(mesh)
    }
}

/// Fills the domain `outer < 0` with two labelled regions sharing a conforming interface:
/// region [`TISSUE`] where `inner > 0`, region [`CSF`] (the ventricles) where `inner < 0`, the same
/// labels as the 2D mesher's.
/// Both regions are stuffed on one lattice with one snapping pass, so the interface is made of
/// the same triangles on both sides; its vertices, like the outer boundary's, get
/// `boundary_id > 0` (one id per connected component).
///
/// Each region's cells come from the single-region stencils, so the single-region angle bounds
/// hold for them, except where a cut quad could not be split the same way from both sides:
/// there a Steiner point cones both prisms (counted in the cells' quality, not proven). With a
/// grade, both surfaces lie in the uniform band and the regions coarsen away from them.
/// Errors as [`stuff`], and when the two surfaces cross the same lattice edge (closer than
/// about one lattice cell: use a smaller size).
pub fn stuff_regions(
    outer: &dyn LevelSet,
    inner: &dyn LevelSet,
    opts: &StuffingOptions,
) -> Result<Mesh<3>> {
    check_grade(opts)?;
    let levels = graded_levels(opts, &(outer.bounds().1 - outer.bounds().0));
    stuff_regions_levels(outer, inner, opts, levels)
}

/// [`stuff_regions`] on the lattice with `levels` octree levels above the finest.
fn stuff_regions_levels(
    outer: &dyn LevelSet,
    inner: &dyn LevelSet,
    opts: &StuffingOptions,
    levels: u32,
) -> Result<Mesh<3>> {
    let lattice = Lattice::around(outer, opts, levels)?;
    let tissue = Difference {
        outer,
        cavity: inner,
    };
    let csf = Intersection(outer, inner);
    let (st, a, b) = if levels == 0 {
        let st = State::new_regions(&lattice, outer, inner, opts, None)?;
        let a = st.fill(&st.sign, &st.sign2, &tissue)?;
        let b = st.fill(&st.sign2, &st.sign, &csf)?;
        (st, a, b)
    } else {
        // Both surfaces in the uniform band.
        let graded = graded_lattice(&lattice, levels, opts, &[outer, inner]);
        let (used, fine) = support(&lattice, &graded);
        let st = State::new_regions(&lattice, outer, inner, opts, Some((&used, &fine)))?;
        let a = st.fill_graded(&graded, &fine, &st.sign, &st.sign2, &tissue)?;
        let b = st.fill_graded(&graded, &fine, &st.sign2, &st.sign, &csf)?;
        (st, a, b)
    };
    let mut regions = vec![TISSUE; a.cells.len()];
    regions.resize(a.cells.len() + b.cells.len(), CSF);
    let mut cells = a.cells;
    cells.extend(b.cells);
    let mut steiner = a.steiner;
    steiner.extend(b.steiner);
    let mesh = st.into_mesh(cells, &steiner, Some(regions))?;
    if opts.split_prescribed {
        super::split::split_prescribed_cells(&mesh)
    } else {
        Ok(mesh)
    }
}

/// Stuffing on the lattice with `levels` octree levels above the finest (0: uniform).
fn stuff_levels(phi: &dyn LevelSet, opts: &StuffingOptions, levels: u32) -> Result<Mesh<3>> {
    let lattice = Lattice::around(phi, opts, levels)?;
    if levels == 0 {
        let mut st = State::new(&lattice, phi);
        st.snap(opts, None);
        let filled = st.fill(&st.sign, &[], phi)?;
        st.into_mesh(filled.cells, &filled.steiner, None)
    } else {
        let graded = graded_lattice(&lattice, levels, opts, &[phi]);
        let (mut st, fine_vertex) = State::new_graded(&lattice, phi, &graded);
        st.snap(opts, Some(&fine_vertex));
        let filled = st.fill_graded(&graded, &fine_vertex, &st.sign, &[], phi)?;
        st.into_mesh(filled.cells, &filled.steiner, None)
    }
}

/// A grade must be finite and non-negative.
fn check_grade(opts: &StuffingOptions) -> Result<()> {
    if opts.grade >= 0.0 && opts.grade.is_finite() {
        Ok(())
    } else {
        Err(Error::BadInput(format!(
            "the grade must be a non-negative number, got {}",
            opts.grade
        )))
    }
}

/// The graded lattice for the level sets `phis` (whose zero levels must all lie in the
/// uniform band; the domain is inside the first): a cell of level `l > 0` is refined where a
/// surface may come within 1.5 finest cells of it (so no vertex of a coarse cell is ever cut
/// or snapped), or, inside the domain, where the size field `h + grade d` is below its size.
fn graded_lattice(
    lat: &Lattice,
    levels: u32,
    opts: &StuffingOptions,
    phis: &[&dyn LevelSet],
) -> GradedLattice {
    let h = lat.h;
    let id = |p: [i64; 3]| lat.id(p);
    graded::build(lat.n, levels, &graded::Ids(&id), |t, level| {
        let size = h * (1u64 << level) as f64;
        // Inside the domain: inside the first level set (the others cut regions out of it).
        let mut inside_all = true;
        let mut d = f64::INFINITY;
        for (k, phi) in phis.iter().enumerate() {
            let v = t.map(|p| phi.eval(&lat.position(p)));
            // A zero, a NaN or a sign change: the surface is in the cell.
            if !v.iter().all(|x| x.abs() > 0.0) {
                return true;
            }
            let inside = v[0] < 0.0;
            if v.iter().any(|&x| (x < 0.0) != inside) {
                return true;
            }
            if k == 0 {
                inside_all = inside;
            }
            d = v.iter().fold(d, |a, x| a.min(x.abs()));
        }
        // Every point of a BCC cell lies within 0.56 size of a vertex (its circumradius), so
        // a surface `d - 0.6 size` away leaves the cell at least `1.5 h` from it: its
        // vertices' finest edges (length at most h) then see no sign change.
        d < 0.6 * size + 1.5 * h || (inside_all && size - h > opts.grade * d)
    })
}

/// Which lattice vertices a graded lattice uses, and which are *fine* (all 24 lattice
/// tetrahedra around them are of the finest level).
fn support(lat: &Lattice, g: &GradedLattice) -> (Vec<bool>, Vec<bool>) {
    let nv = lat.n_vertices;
    let mut used = vec![false; nv];
    let mut fine_count = vec![0u8; nv];
    for t in &g.fine {
        for p in t {
            let v = lat.id(*p) as usize;
            used[v] = true;
            fine_count[v] += 1;
        }
    }
    for t in &g.coarse {
        for n in t {
            if let Node::Lattice(p) = n {
                used[lat.id(*p) as usize] = true;
            }
        }
    }
    (used, fine_count.iter().map(|&c| c == 24).collect())
}

/// The error of a graded fill whose surface reaches a coarse cell (at `x`): the refinement
/// rule keeps surfaces away from them when the level set is close to a distance.
fn coarse_cell_cut(x: &Point<3>) -> Error {
    Error::Failed(format!(
        "graded stuffing: the surface reaches a coarse cell near ({:.4}, {:.4}, {:.4}); the \
         level set is far from a distance there (use a smaller grade)",
        x.x, x.y, x.z
    ))
}

/// The sign of lattice vertex `v` for region `r` of a two-region mesh: -1 inside the region,
/// 0 when snapped onto its boundary, 1 outside.
fn region_sign_of(label: &[u8], snapped_to: &[u8], v: usize, r: u8) -> i8 {
    if snapped_to[v] != u8::MAX && (label[v] == r || snapped_to[v] == r) {
        0
    } else if label[v] == r {
        -1
    } else {
        1
    }
}

/// The intersection of two domains: `max(a, b)`.
struct Intersection<'a>(&'a dyn LevelSet, &'a dyn LevelSet);

impl LevelSet for Intersection<'_> {
    fn eval(&self, x: &Point<3>) -> f64 {
        self.0.eval(x).max(self.1.eval(x))
    }
    fn bounds(&self) -> (Point<3>, Point<3>) {
        self.0.bounds()
    }
}

/// The BCC lattice over a box: corners `lo + h (i, j, k)` for `0 <= i <= n[0]`, ..., and
/// centres `lo + h (i + 1/2, j + 1/2, k + 1/2)` for `0 <= i < n[0]`, .... Vertices are
/// addressed by *doubled* integer coordinates: even for corners, odd for centres.
pub(crate) struct Lattice {
    lo: Point<3>,
    h: f64,
    n: [i64; 3],
    n_corners: usize,
    n_vertices: usize,
}

impl Lattice {
    /// The lattice over `phi`'s bounding box with two cells of margin; with `levels > 0`, a
    /// box of whole cubes of level `levels` whose outermost centres lie outside the domain.
    fn around(phi: &dyn LevelSet, opts: &StuffingOptions, levels: u32) -> Result<Self> {
        let h = opts.size;
        if !(h > 0.0 && h.is_finite()) {
            return Err(Error::BadInput(format!(
                "the lattice size must be positive and finite, got {h}"
            )));
        }
        let (lo, hi) = phi.bounds();
        let ext = hi - lo;
        if ext.iter().any(|e| !e.is_finite() || *e < 0.0) {
            return Err(Error::BadInput(
                "the domain's bounding box is empty or not finite".into(),
            ));
        }
        if h > ext.max() {
            return Err(Error::BadInput(format!(
                "the lattice size {h} is larger than the domain (extent {:.4} x {:.4} x {:.4})",
                ext.x, ext.y, ext.z
            )));
        }
        let (lo, n) = if levels == 0 {
            // Two cells of margin so that the lattice's outer layer is outside the domain.
            let lo = lo - Point::<3>::repeat(2.0 * h);
            let mut n = [0i64; 3];
            for a in 0..3 {
                n[a] = ((ext[a] + 4.0 * h) / h).ceil() as i64;
            }
            (lo, n)
        } else {
            // The coarse lattice spans its outermost centres: half a coarse cube and two fine
            // cells of margin.
            let s = 1i64 << levels;
            let big = h * s as f64;
            let lo = lo - Point::<3>::repeat(0.5 * big + 2.0 * h);
            let mut n = [0i64; 3];
            for a in 0..3 {
                n[a] = s * ((ext[a] + big + 4.0 * h) / big).ceil().max(2.0) as i64;
            }
            (lo, n)
        };
        let n_corners = ((n[0] + 1) * (n[1] + 1) * (n[2] + 1)) as usize;
        let n_vertices = n_corners + (n[0] * n[1] * n[2]) as usize;
        if n_vertices > opts.max_lattice_vertices || n_vertices > (u32::MAX / 16) as usize {
            return Err(Error::BadInput(format!(
                "lattice of {n_vertices} vertices ({} x {} x {} cubes) is too large; use a \
                 larger size",
                n[0], n[1], n[2]
            )));
        }
        Ok(Lattice {
            lo,
            h,
            n,
            n_corners,
            n_vertices,
        })
    }

    /// Vertex id of doubled coordinates `p` (which must be a lattice vertex).
    #[inline]
    fn id(&self, p: [i64; 3]) -> u32 {
        if p[0] & 1 == 0 {
            let (i, j, k) = (p[0] / 2, p[1] / 2, p[2] / 2);
            (i + (self.n[0] + 1) * (j + (self.n[1] + 1) * k)) as u32
        } else {
            let (i, j, k) = (p[0] / 2, p[1] / 2, p[2] / 2);
            (self.n_corners as i64 + i + self.n[0] * (j + self.n[1] * k)) as u32
        }
    }

    /// Doubled coordinates of vertex `v`.
    #[inline]
    fn coords(&self, v: u32) -> [i64; 3] {
        let v = v as i64;
        if (v as usize) < self.n_corners {
            let (nx, ny) = (self.n[0] + 1, self.n[1] + 1);
            [2 * (v % nx), 2 * ((v / nx) % ny), 2 * (v / (nx * ny))]
        } else {
            let c = v - self.n_corners as i64;
            let (nx, ny) = (self.n[0], self.n[1]);
            [
                2 * (c % nx) + 1,
                2 * ((c / nx) % ny) + 1,
                2 * (c / (nx * ny)) + 1,
            ]
        }
    }

    /// Whether doubled coordinates `p` name a lattice vertex.
    #[inline]
    fn valid(&self, p: [i64; 3]) -> bool {
        let odd = p[0] & 1;
        (0..3).all(|a| p[a] >= 0 && p[a] <= 2 * self.n[a] && p[a] & 1 == odd)
    }

    /// World position of doubled coordinates `p`.
    #[inline]
    fn position(&self, p: [i64; 3]) -> Point<3> {
        self.lo + Point::<3>::new(p[0] as f64, p[1] as f64, p[2] as f64) * (0.5 * self.h)
    }

    /// A finest-level BCC tetrahedron `[c0, c1, k0, k1]` (centres, then corners) in the order
    /// and with the id that the uniform fill gives it: `[c, c + 2 e_a, sq[m], sq[m + 1]]`.
    fn canonical_tet(&self, t: &[[i64; 3]; 4]) -> ([[i64; 3]; 4], u32) {
        let a = (0..3).position(|a| t[0][a] != t[1][a]).unwrap_or(0);
        let c = if t[0][a] < t[1][a] { t[0] } else { t[1] };
        let (b, d) = ((a + 1) % 3, (a + 2) % 3);
        let corner = |k: [i64; 3]| -> usize {
            match (k[b] > c[b], k[d] > c[d]) {
                (false, false) => 0,
                (true, false) => 1,
                (true, true) => 2,
                (false, true) => 3,
            }
        };
        let (i, j) = (corner(t[2]), corner(t[3]));
        let m = if (i + 1) % 4 == j { i } else { j };
        let sq = |m: usize| -> [i64; 3] {
            let (sb, sd) = [(-1, -1), (1, -1), (1, 1), (-1, 1)][m % 4];
            let mut q = c;
            q[a] += 1;
            q[b] += sb;
            q[d] += sd;
            q
        };
        let mut c2 = c;
        c2[a] += 2;
        let centre = (self.id(c) as usize - self.n_corners) as u32;
        (
            [c, c2, sq(m), sq(m + 1)],
            (centre * 3 + a as u32) * 4 + m as u32,
        )
    }

    fn n_edges(&self) -> usize {
        3 * self.n_vertices + 8 * (self.n_vertices - self.n_corners)
    }

    /// Index of the lattice edge `p q`, and whether `p` is its canonical first endpoint (the
    /// lower one of a black edge, the centre of a red edge).
    #[inline]
    fn edge(&self, p: [i64; 3], q: [i64; 3]) -> (usize, bool) {
        if (p[0] - q[0]).abs() == 1 {
            // Red: centre to corner.
            let (c, k, first) = if p[0] & 1 == 1 {
                (p, q, true)
            } else {
                (q, p, false)
            };
            let oct = ((k[0] > c[0]) as usize)
                | ((k[1] > c[1]) as usize) << 1
                | ((k[2] > c[2]) as usize) << 2;
            let local = self.id(c) as usize - self.n_corners;
            (3 * self.n_vertices + 8 * local + oct, first)
        } else {
            let a = (0..3).position(|a| p[a] != q[a]).unwrap_or(0);
            let first = p[a] < q[a];
            let low = if first { p } else { q };
            (3 * self.id(low) as usize + a, first)
        }
    }

    /// The canonical endpoints of edge `e`.
    fn edge_endpoints(&self, e: usize) -> ([i64; 3], [i64; 3]) {
        let nb = 3 * self.n_vertices;
        if e < nb {
            let p = self.coords((e / 3) as u32);
            let mut q = p;
            q[e % 3] += 2;
            (p, q)
        } else {
            let local = (e - nb) / 8;
            let oct = (e - nb) % 8;
            let c = self.coords((self.n_corners + local) as u32);
            let mut k = c;
            for (a, kk) in k.iter_mut().enumerate() {
                *kk += if oct >> a & 1 == 1 { 1 } else { -1 };
            }
            (c, k)
        }
    }
}

/// The 14 neighbour offsets of a lattice vertex (6 black, then 8 red), doubled coordinates.
const NEIGHBOURS: [[i64; 3]; 14] = [
    [2, 0, 0],
    [-2, 0, 0],
    [0, 2, 0],
    [0, -2, 0],
    [0, 0, 2],
    [0, 0, -2],
    [1, 1, 1],
    [1, 1, -1],
    [1, -1, 1],
    [1, -1, -1],
    [-1, 1, 1],
    [-1, 1, -1],
    [-1, -1, 1],
    [-1, -1, -1],
];

#[inline]
fn add(p: [i64; 3], d: [i64; 3]) -> [i64; 3] {
    [p[0] + d[0], p[1] + d[1], p[2] + d[2]]
}

/// Sign of a value: -1 inside, 0 on the surface, 1 outside.
#[inline]
fn sign(v: f64) -> i8 {
    if v < 0.0 {
        -1
    } else if v > 0.0 {
        1
    } else {
        0
    }
}

/// The root of `phi` on the segment `a b` where `phi(a) = fa` and `phi(b) = fb` have opposite
/// signs, as the parameter `t` in `(0, 1)` from `a` (Illinois variant of regula falsi).
fn root(phi: &dyn LevelSet, a: &Point<3>, fa: f64, b: &Point<3>, fb: f64) -> f64 {
    let (mut t0, mut f0, mut t1, mut f1) = (0.0f64, fa, 1.0f64, fb);
    let mut side = 0i8;
    let mut t = 0.5;
    for _ in 0..40 {
        t = (t0 * f1 - t1 * f0) / (f1 - f0);
        if !(t > t0 && t < t1) {
            t = 0.5 * (t0 + t1);
        }
        if t1 - t0 < 1e-12 {
            break;
        }
        let ft = phi.eval(&(a + (b - a) * t));
        if ft == 0.0 {
            break;
        }
        if (ft < 0.0) == (f0 < 0.0) {
            t0 = t;
            f0 = ft;
            if side == -1 {
                f1 *= 0.5;
            }
            side = -1;
        } else {
            t1 = t;
            f1 = ft;
            if side == 1 {
                f0 *= 0.5;
            }
            side = 1;
        }
        if (t1 - t0) < 1e-10 {
            t = 0.5 * (t0 + t1);
            break;
        }
    }
    t.clamp(1e-9, 1.0 - 1e-9)
}

/// Values, signs, snapped positions and cut points over a lattice.
pub(crate) struct State<'a> {
    lat: &'a Lattice,
    /// Position of each lattice vertex (moved by snapping).
    pos: Vec<Point<3>>,
    /// Sign of each lattice vertex: -1 inside, 0 on the surface, 1 outside (of the first
    /// region in a two-region mesh).
    sign: Vec<i8>,
    /// The same for the second region of a two-region mesh (empty otherwise).
    sign2: Vec<i8>,
    /// Cut parameter from the canonical endpoint, per edge; NaN where there is none.
    cut: Cuts,
}

/// The cut points of a lattice: one per edge (uniform lattice), or only where they are
/// (graded lattice, whose finest lattice is mostly unused).
enum Cuts {
    Dense(Vec<f64>),
    Sparse(foldhash::HashMap<usize, f64>),
}

impl Cuts {
    /// The cut parameter of edge `e`, NaN where there is none.
    #[inline]
    fn get(&self, e: usize) -> f64 {
        match self {
            Cuts::Dense(v) => v[e],
            Cuts::Sparse(m) => m.get(&e).copied().unwrap_or(f64::NAN),
        }
    }
}

impl<'a> State<'a> {
    fn new(lat: &'a Lattice, phi: &dyn LevelSet) -> Self {
        let nv = lat.n_vertices;
        let pos: Vec<Point<3>> = (0..nv as u32)
            .into_par_iter()
            .map(|v| lat.position(lat.coords(v)))
            .collect();
        let val: Vec<f64> = pos
            .par_iter()
            .with_min_len(1024)
            .map(|x| phi.eval(x))
            .collect();
        let sign: Vec<i8> = val.iter().map(|&v| sign(v)).collect();
        let mut cut = vec![f64::NAN; lat.n_edges()];
        let (black, red) = cut.split_at_mut(3 * nv);
        let cut_edge = |p: [i64; 3], q: [i64; 3]| -> f64 {
            if !lat.valid(q) {
                return f64::NAN;
            }
            let (u, w) = (lat.id(p) as usize, lat.id(q) as usize);
            if sign[u] * sign[w] < 0 {
                root(phi, &pos[u], val[u], &pos[w], val[w])
            } else {
                f64::NAN
            }
        };
        black
            .par_chunks_mut(3)
            .with_min_len(1024)
            .enumerate()
            .for_each(|(v, e)| {
                let p = lat.coords(v as u32);
                for (a, t) in e.iter_mut().enumerate() {
                    let mut q = p;
                    q[a] += 2;
                    *t = cut_edge(p, q);
                }
            });
        red.par_chunks_mut(8)
            .with_min_len(512)
            .enumerate()
            .for_each(|(c, e)| {
                let p = lat.coords((lat.n_corners + c) as u32);
                for (oct, t) in e.iter_mut().enumerate() {
                    let d = [
                        if oct & 1 == 1 { 1 } else { -1 },
                        if oct & 2 == 2 { 1 } else { -1 },
                        if oct & 4 == 4 { 1 } else { -1 },
                    ];
                    *t = cut_edge(p, add(p, d));
                }
            });
        State {
            lat,
            pos,
            sign,
            sign2: Vec::new(),
            cut: Cuts::Dense(cut),
        }
    }

    /// Values, signs and cut points over the vertices of a graded lattice; also which
    /// vertices are *fine* (all 24 lattice tetrahedra around them are of the finest level):
    /// only these may snap.
    fn new_graded(lat: &'a Lattice, phi: &dyn LevelSet, g: &GradedLattice) -> (Self, Vec<bool>) {
        let nv = lat.n_vertices;
        let (used, fine_vertex) = support(lat, g);
        let pos: Vec<Point<3>> = (0..nv as u32)
            .into_par_iter()
            .map(|v| lat.position(lat.coords(v)))
            .collect();
        let val: Vec<f64> = (0..nv)
            .into_par_iter()
            .with_min_len(1024)
            .map(|v| if used[v] { phi.eval(&pos[v]) } else { 1.0 })
            .collect();
        let sign: Vec<i8> = val.iter().map(|&v| sign(v)).collect();
        let mut edges: Vec<(usize, bool, u32, u32)> = g
            .fine
            .par_iter()
            .flat_map_iter(|t| {
                [(0, 1), (2, 3), (0, 2), (0, 3), (1, 2), (1, 3)]
                    .into_iter()
                    .filter_map(|(i, j)| {
                        let (u, w) = (lat.id(t[i]), lat.id(t[j]));
                        if sign[u as usize] * sign[w as usize] < 0 {
                            let (e, first) = lat.edge(t[i], t[j]);
                            Some((e, first, u, w))
                        } else {
                            None
                        }
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        edges.sort_unstable_by_key(|x| x.0);
        edges.dedup_by_key(|x| x.0);
        let cut: foldhash::HashMap<usize, f64> = edges
            .par_iter()
            .map(|&(e, first, u, w)| {
                let (a, b) = if first { (u, w) } else { (w, u) };
                let (a, b) = (a as usize, b as usize);
                (e, root(phi, &pos[a], val[a], &pos[b], val[b]))
            })
            .collect();
        (
            State {
                lat,
                pos,
                sign,
                sign2: Vec::new(),
                cut: Cuts::Sparse(cut),
            },
            fine_vertex,
        )
    }

    /// Values, cut points and snapping for two regions inside `outer`: label 0 outside, 1 where
    /// `inner >= 0` (tissue), 2 where `inner < 0` (CSF). An edge between labels 1 and 2 is cut
    /// at the root of `inner`, any other edge between different labels at the root of
    /// `outer`. A snapped vertex lies on the boundary of both regions of its edge.
    /// On a graded lattice, `support` holds the used and the fine vertices (see [`support`]):
    /// unused vertices are outside, and only fine vertices snap.
    fn new_regions(
        lat: &'a Lattice,
        outer: &dyn LevelSet,
        inner: &dyn LevelSet,
        opts: &StuffingOptions,
        support: Option<(&[bool], &[bool])>,
    ) -> Result<Self> {
        let nv = lat.n_vertices;
        let pos: Vec<Point<3>> = (0..nv as u32)
            .into_par_iter()
            .map(|v| lat.position(lat.coords(v)))
            .collect();
        let used = |v: usize| support.is_none_or(|(u, _)| u[v]);
        let vals: Vec<(f64, f64)> = pos
            .par_iter()
            .enumerate()
            .with_min_len(1024)
            .map(|(v, x)| {
                if used(v) {
                    (outer.eval(x), inner.eval(x))
                } else {
                    (1.0, 1.0)
                }
            })
            .collect();
        let label: Vec<u8> = vals
            .iter()
            .map(|&(o, i)| {
                if o >= 0.0 {
                    0
                } else if i >= 0.0 {
                    1
                } else {
                    2
                }
            })
            .collect();
        let n_edges = lat.n_edges();
        let cut: Vec<f64> = (0..n_edges)
            .into_par_iter()
            .with_min_len(4096)
            .map(|e| {
                let (p, q) = lat.edge_endpoints(e);
                if !lat.valid(q) {
                    return f64::NAN;
                }
                let (u, w) = (lat.id(p) as usize, lat.id(q) as usize);
                let (lu, lw) = (label[u], label[w]);
                if lu == lw || !used(u) || !used(w) {
                    return f64::NAN;
                }
                if lu.min(lw) == 1 && lu.max(lw) == 2 {
                    root(inner, &pos[u], vals[u].1, &pos[w], vals[w].1)
                } else {
                    root(outer, &pos[u], vals[u].0, &pos[w], vals[w].0)
                }
            })
            .collect();
        // Snapping: onto the closest violating cut point of an edge to a vertex of another
        // (unsnapped) label; the vertex then lies on both regions' boundaries.
        let red_len = 0.5 * 3f64.sqrt() * lat.h;
        let mut snapped_to: Vec<u8> = vec![u8::MAX; nv];
        let mut pos = pos;
        for v in 0..nv {
            if support.is_some_and(|(_, fine)| !fine[v]) {
                continue;
            }
            let lv = label[v];
            let p = lat.coords(v as u32);
            let mut best: Option<(f64, Point<3>, u8)> = None;
            for (m, d) in NEIGHBOURS.iter().enumerate() {
                let q = add(p, *d);
                if !lat.valid(q) {
                    continue;
                }
                let w = lat.id(q) as usize;
                if label[w] == lv {
                    continue;
                }
                // The cut point survives if some region still sees opposite signs across the
                // edge (a neighbour snapped onto another surface keeps it for this one).
                if snapped_to[w] != u8::MAX
                    && !(1..=2u8).any(|r| {
                        let sv = if lv == r { -1 } else { 1 };
                        region_sign_of(&label, &snapped_to, w, r) * sv < 0
                    })
                {
                    continue;
                }
                let (e, first) = lat.edge(p, q);
                let tv = if first { cut[e] } else { 1.0 - cut[e] };
                let (alpha, len) = if m < 6 {
                    (opts.alpha_long, lat.h)
                } else {
                    (opts.alpha_short, red_len)
                };
                if tv < alpha && best.is_none_or(|(bd, _, _)| tv * len < bd) {
                    let x = lat.position(p) + (lat.position(q) - lat.position(p)) * tv;
                    best = Some((tv * len, x, label[w]));
                }
            }
            if let Some((_, x, lw)) = best {
                pos[v] = x;
                snapped_to[v] = lw;
            }
        }
        let region_sign = |r: u8| -> Vec<i8> {
            (0..nv)
                .map(|v| region_sign_of(&label, &snapped_to, v, r))
                .collect()
        };
        let (sign, sign2) = (region_sign(1), region_sign(2));
        // Both surfaces on one edge: the regions' cut points would differ there.
        for (e, t) in cut.iter().enumerate() {
            if t.is_nan() {
                continue;
            }
            let (p, q) = lat.edge_endpoints(e);
            let (u, w) = (lat.id(p) as usize, lat.id(q) as usize);
            let crosses_outer = (vals[u].0 < 0.0) != (vals[w].0 < 0.0);
            let crosses_inner = (vals[u].1 < 0.0) != (vals[w].1 < 0.0);
            let inner_matters = label[u] == 2 || label[w] == 2;
            // An interface edge with an end snapped onto the outer surface: a junction of the
            // three parts that the stencils cannot resolve.
            let interface = label[u].min(label[w]) == 1 && label[u].max(label[w]) == 2;
            let junction = interface && (snapped_to[u] == 0 || snapped_to[w] == 0);
            if (crosses_outer && crosses_inner && inner_matters) || junction {
                return Err(Error::BadInput(format!(
                    "the inner surface comes within one lattice cell of the outer one near ({:.3}, {:.3}, {:.3}); use a smaller size",
                    pos[u].x, pos[u].y, pos[u].z
                )));
            }
        }
        Ok(State {
            lat,
            pos,
            sign,
            sign2,
            cut: Cuts::Dense(cut),
        })
    }

    /// Moves every violated lattice vertex onto its closest violating cut point (step 2).
    /// Vertices are visited in index order; a snapped vertex's edges lose their cut points.
    /// Only the vertices flagged in `allowed` (all when `None`) are considered.
    fn snap(&mut self, opts: &StuffingOptions, allowed: Option<&[bool]>) {
        let lat = self.lat;
        let red_len = 0.5 * 3f64.sqrt() * lat.h;
        for v in 0..lat.n_vertices {
            let sv = self.sign[v];
            if sv == 0 || allowed.is_some_and(|a| !a[v]) {
                continue;
            }
            let p = lat.coords(v as u32);
            let mut best: Option<(f64, Point<3>)> = None;
            for (m, d) in NEIGHBOURS.iter().enumerate() {
                let q = add(p, *d);
                if !lat.valid(q) {
                    continue;
                }
                let w = lat.id(q) as usize;
                if self.sign[w] != -sv {
                    continue;
                }
                let (e, first) = lat.edge(p, q);
                let t = self.cut.get(e);
                let tv = if first { t } else { 1.0 - t };
                let (alpha, len) = if m < 6 {
                    (opts.alpha_long, lat.h)
                } else {
                    (opts.alpha_short, red_len)
                };
                if tv < alpha && best.is_none_or(|(bd, _)| tv * len < bd) {
                    let x = lat.position(p) + (lat.position(q) - lat.position(p)) * tv;
                    best = Some((tv * len, x));
                }
            }
            if let Some((_, x)) = best {
                self.pos[v] = x;
                self.sign[v] = 0;
            }
        }
    }

    /// Position of a node: a lattice vertex (`id < n_vertices`) or the cut point of edge
    /// `id - n_vertices`.
    fn node_position(&self, id: u32) -> Point<3> {
        let nv = self.lat.n_vertices;
        if (id as usize) < nv {
            self.pos[id as usize]
        } else {
            let e = id as usize - nv;
            let (p, q) = self.lat.edge_endpoints(e);
            let (a, b) = (self.lat.position(p), self.lat.position(q));
            a + (b - a) * self.cut.get(e)
        }
    }

    /// Fills every lattice tetrahedron with the stencil of its pattern of `sign` (step 3);
    /// cells are node ids. `other` is the sign of the complementary region in a two-region
    /// mesh (empty otherwise): cut quads shared with it are split the same way on both sides.
    fn fill(&self, sign: &[i8], other: &[i8], phi: &dyn LevelSet) -> Result<Filled> {
        let lat = self.lat;
        let n = lat.n;
        let slabs: Vec<Result<Filled>> = (0..n[2])
            .into_par_iter()
            .map(|k| {
                let mut out = Filled::default();
                for j in 0..n[1] {
                    for i in 0..n[0] {
                        let c = [2 * i + 1, 2 * j + 1, 2 * k + 1];
                        for a in 0..3 {
                            if c[a] + 2 > 2 * n[a] {
                                continue;
                            }
                            let mut c2 = c;
                            c2[a] += 2;
                            let (b, d) = ((a + 1) % 3, (a + 2) % 3);
                            let mut sq = [[0i64; 3]; 4];
                            for (m, (sb, sd)) in
                                [(-1, -1), (1, -1), (1, 1), (-1, 1)].iter().enumerate()
                            {
                                let mut q = c;
                                q[a] += 1;
                                q[b] += sb;
                                q[d] += sd;
                                sq[m] = q;
                            }
                            let centre = (lat.id(c) as usize - lat.n_corners) as u32;
                            for m in 0..4 {
                                let p = [c, c2, sq[m], sq[(m + 1) % 4]];
                                let tet = (centre * 3 + a as u32) * 4 + m as u32;
                                self.fill_tet(p, tet, sign, other, phi, &mut out)?;
                            }
                        }
                    }
                }
                Ok(out)
            })
            .collect();
        let mut all = Filled::default();
        for s in slabs {
            let s = s?;
            all.cells.extend(s.cells);
            all.steiner.extend(s.steiner);
        }
        Ok(all)
    }

    /// Fills a graded lattice: its finest tetrahedra with the stencils, its coarser ones whole
    /// where they are inside. Every tetrahedron with a vertex that is not fine must see no
    /// sign change (the refinement rule guarantees it when `phi` is close to a distance).
    ///
    /// `sign` and `other` are the region's signs and the complementary region's (empty for
    /// one region), as in [`State::fill`].
    fn fill_graded(
        &self,
        g: &GradedLattice,
        fine_vertex: &[bool],
        sign: &[i8],
        other: &[i8],
        phi: &dyn LevelSet,
    ) -> Result<Filled> {
        let lat = self.lat;
        let uncut = |t: &[[i64; 3]; 4]| -> Result<()> {
            let v = t.map(|p| lat.id(p) as usize);
            let s = v.map(|id| sign[id]);
            let coarse_zero = v.iter().zip(&s).any(|(&id, &x)| x == 0 && !fine_vertex[id]);
            if coarse_zero || (s.contains(&-1) && s.contains(&1)) {
                return Err(coarse_cell_cut(&self.pos[v[0]]));
            }
            Ok(())
        };
        let chunks: Vec<Result<Filled>> = g
            .fine
            .par_chunks(4096)
            .map(|chunk| {
                let mut out = Filled::default();
                for t in chunk {
                    if t.iter().any(|&p| !fine_vertex[lat.id(p) as usize]) {
                        uncut(t)?;
                    }
                    let (p, tet) = lat.canonical_tet(t);
                    self.fill_tet(p, tet, sign, other, phi, &mut out)?;
                }
                Ok(out)
            })
            .collect();
        let mut all = Filled::default();
        for c in chunks {
            let c = c?;
            all.cells.extend(c.cells);
            all.steiner.extend(c.steiner);
        }
        // Cone points take the ids after every node of the uniform fill.
        let cone_base = lat.n_vertices + lat.n_edges() + 12 * (lat.n_vertices - lat.n_corners);
        let mut cone_used = vec![false; g.cone_points.len()];
        for t in &g.coarse {
            let corners: Vec<[i64; 3]> = t
                .iter()
                .filter_map(|n| match n {
                    Node::Lattice(p) => Some(*p),
                    Node::Cone(_) => None,
                })
                .collect();
            let v: Vec<usize> = corners.iter().map(|&p| lat.id(p) as usize).collect();
            if v.iter().any(|&id| sign[id] == 0 || sign[id] != sign[v[0]]) {
                return Err(coarse_cell_cut(&self.pos[v[0]]));
            }
            if sign[v[0]] > 0 {
                continue;
            }
            let mut c = [0u32; 4];
            let mut x = [Point::<3>::zeros(); 4];
            for (k, n) in t.iter().enumerate() {
                (c[k], x[k]) = match *n {
                    Node::Lattice(p) => {
                        let id = lat.id(p);
                        (id, self.pos[id as usize])
                    }
                    Node::Cone(j) => {
                        let q = g.cone_points[j as usize];
                        let x = lat.lo + Point::<3>::new(q[0], q[1], q[2]) * (0.5 * lat.h);
                        if !cone_used[j as usize] {
                            cone_used[j as usize] = true;
                            all.steiner.push(((cone_base + j as usize) as u32, x));
                        }
                        ((cone_base + j as usize) as u32, x)
                    }
                };
            }
            if simplex_measure(&x) < 0.0 {
                c.swap(2, 3);
            }
            all.cells.push(c);
        }
        Ok(all)
    }

    /// The stencil of one lattice tetrahedron `p` (doubled coordinates; `p[0] p[1]` and
    /// `p[2] p[3]` are its black edges).
    fn fill_tet(
        &self,
        p: [[i64; 3]; 4],
        tet: u32,
        sign: &[i8],
        other: &[i8],
        phi: &dyn LevelSet,
        filled: &mut Filled,
    ) -> Result<()> {
        let lat = self.lat;
        let v = p.map(|q| lat.id(q));
        let s = v.map(|id| sign[id as usize]);
        let out = &mut filled.cells;
        let n_in = s.iter().filter(|&&x| x < 0).count();
        let n_out = s.iter().filter(|&&x| x > 0).count();
        if n_in == 0 && n_out > 0 {
            return Ok(());
        }
        let start = out.len();
        let mut steiner_here: Option<(u32, Point<3>)> = None;
        let nv = lat.n_vertices as u32;
        let cut = |i: usize, j: usize| nv + lat.edge(p[i], p[j]).0 as u32;
        if n_out == 0 {
            if n_in == 0 {
                // Four vertices on the surface. One region: drop the tetrahedron (the paper's
                // angle bounds do not cover it; the surface then passes through its vertices).
                // Two regions: a tetrahedron with four vertices on the interface would leave a
                // void, so the region holding its centroid keeps it (no bound proven there).
                if other.is_empty() || v.iter().any(|&id| other[id as usize] != 0) {
                    return Ok(());
                }
                let g = v
                    .iter()
                    .fold(Point::<3>::zeros(), |acc, &id| acc + self.pos[id as usize])
                    / 4.0;
                if phi.eval(&g) >= 0.0 {
                    return Ok(());
                }
            }
            out.push(v);
        } else if n_in == 1 {
            let i = (0..4).position(|k| s[k] < 0).unwrap_or(0);
            let mut t = v;
            for k in 0..4 {
                if s[k] > 0 {
                    t[k] = cut(i, k);
                }
            }
            out.push(t);
        } else if n_in == 2 && n_out == 1 {
            let ins: Vec<usize> = (0..4).filter(|&k| s[k] < 0).collect();
            let (a, b) = (ins[0], ins[1]);
            let z = (0..4).position(|k| s[k] == 0).unwrap_or(0);
            let o = (0..4).position(|k| s[k] > 0).unwrap_or(0);
            let d02 = quad_diagonal(p[a], p[b], p[o]);
            split_pyramid(v[z], [v[a], v[b], cut(b, o), cut(a, o)], d02, out);
        } else if n_in == 3 {
            let o = (0..4).position(|k| s[k] > 0).unwrap_or(0);
            let ins: Vec<usize> = (0..4).filter(|&k| k != o).collect();
            let bottom = [v[ins[0]], v[ins[1]], v[ins[2]]];
            let top = [cut(ins[0], o), cut(ins[1], o), cut(ins[2], o)];
            let mut d = [false; 3];
            for (m, (i, j)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
                // Face (x, y, o): x to the cut point on y o is p_i - q_j.
                d[m] = quad_diagonal(p[ins[i]], p[ins[j]], p[o]);
            }
            // Proven never cyclic: both red faces take their diagonal from the cut point on
            // the black edge through the outside vertex, which thus has two diagonals.
            if !split_prism(bottom, top, d, out) {
                return Err(Error::Failed("isosurface stuffing: cyclic prism".into()));
            }
        } else {
            // Two inside, two outside: a prism between the lattice edge a b and the cut quad.
            let ins: Vec<usize> = (0..4).filter(|&k| s[k] < 0).collect();
            let outs: Vec<usize> = (0..4).filter(|&k| s[k] > 0).collect();
            let (a, b, o1, o2) = (ins[0], ins[1], outs[0], outs[1]);
            let bottom = [v[a], cut(a, o1), cut(a, o2)];
            let top = [v[b], cut(b, o1), cut(b, o2)];
            // Quad (0, 1) is face a b o1: a to c(b, o1) is p0 - q1.
            let d01 = quad_diagonal(p[a], p[b], p[o1]);
            // Quad (2, 0) is face a b o2: b to c(a, o2) is q0 - p2, that is p_2 - q_0.
            let d20 = !quad_diagonal(p[a], p[b], p[o2]);
            // Quad (1, 2) is the cut quad, free: the shorter diagonal if it is not cyclic. In a
            // two-region mesh the other region's prism across the same cut quad must accept the
            // same diagonal; when no diagonal suits both, a Steiner point on the cut quad cones
            // both prisms (both sides reach the same decision from the same data).
            let len = |x: u32, y: u32| (self.node_position(x) - self.node_position(y)).norm();
            let prefer = len(bottom[1], top[2]) <= len(bottom[2], top[1]);
            let shared = !other.is_empty() && outs.iter().all(|&k| other[v[k] as usize] < 0);
            let ok = |d12: bool| {
                !prism_cyclic([d01, d12, d20])
                    && (!shared
                        || !prism_cyclic([
                            quad_diagonal(p[o1], p[o2], p[a]),
                            d12,
                            !quad_diagonal(p[o1], p[o2], p[b]),
                        ]))
            };
            if let Some(d12) = [prefer, !prefer].into_iter().find(|&d| ok(d)) {
                split_prism(bottom, top, [d01, d12, d20], out);
            } else if shared {
                let id = lat.n_vertices as u32 + lat.n_edges() as u32 + tet;
                let quad = [bottom[1], bottom[2], top[1], top[2]];
                let x = quad
                    .iter()
                    .fold(Point::<3>::zeros(), |acc, &q| acc + self.node_position(q))
                    / 4.0;
                // Both regions record the same point under the same id.
                steiner_here = Some((id, x));
                cone_prism(id, bottom, top, d01, d20, out);
            } else {
                return Err(Error::Failed("isosurface stuffing: cyclic prism".into()));
            }
        }
        // Orient every new cell positively.
        if let Some(st) = steiner_here {
            filled.steiner.push(st);
        }
        for t in &mut filled.cells[start..] {
            let x = t.map(|id| match steiner_here {
                Some((sid, sx)) if sid == id => sx,
                _ => self.node_position(id),
            });
            if simplex_measure(&x) < 0.0 {
                t.swap(2, 3);
            }
        }
        Ok(())
    }

    /// Compacts the node ids used by `cells` into a [`Mesh`].
    fn into_mesh(
        self,
        cells: Vec<[u32; 4]>,
        steiner: &[(u32, Point<3>)],
        regions: Option<Vec<i32>>,
    ) -> Result<Mesh<3>> {
        if cells.is_empty() {
            return Err(Error::BadInput(
                "the domain is empty at this lattice size: the level set is nowhere negative \
                 enough (empty mask, or a size larger than the domain)"
                    .into(),
            ));
        }
        let total = cells.iter().flatten().max().map_or(0, |&m| m as usize + 1);
        let steiner: std::collections::HashMap<u32, Point<3>> = steiner.iter().cloned().collect();
        let mut map = vec![u32::MAX; total];
        let mut points = Vec::new();
        let mut flat = Vec::with_capacity(cells.len() * 4);
        for t in &cells {
            for &id in t {
                let m = &mut map[id as usize];
                if *m == u32::MAX {
                    *m = points.len() as u32;
                    points.push(match steiner.get(&id) {
                        Some(x) => *x,
                        None => self.node_position(id),
                    });
                }
                flat.push(*m);
            }
        }
        Ok(Mesh::new(points, flat, regions, false)?)
    }
}

/// The diagonal of the quadrilateral `(x, y, c_yo, c_xo)` that a stencil cuts out of the lattice
/// face `(x, y, o)` (`x`, `y` inside, `o` outside, `c_uo` the cut point on `u o`): `true` for
/// `x - c_yo`, `false` for `y - c_xo`. The choice depends on the face alone, so the two lattice
/// tetrahedra sharing the face agree.
///
/// Across a black edge `x y` this is the paper's parity rule: the parity of a diagonal from a
/// lattice vertex `u` to a cut point `c` is the number of coordinates in which `u > c`; corner
/// edges take the odd diagonal, centre edges the even one. Across a red edge the diagonal ends
/// at the cut point on the face's black edge.
#[inline]
fn quad_diagonal(x: [i64; 3], y: [i64; 3], o: [i64; 3]) -> bool {
    let black = (x[0] - y[0]).abs() != 1;
    if black {
        // x - c_yo with c_yo = y + t (o - y), 0 < t < 1: along the edge's axis the sign is that
        // of x - y; across it, that of y - o.
        let mut count = 0;
        for a in 0..3 {
            if x[a] != y[a] {
                count += (x[a] > y[a]) as u32;
            } else {
                count += (o[a] < y[a]) as u32;
            }
        }
        let odd = count % 2 == 1;
        let corner = x[0] & 1 == 0;
        odd == corner
    } else {
        // x o black: the diagonal ends at c_xo, so it is y - c_xo.
        let xo_black = (x[0] - o[0]).abs() != 1;
        !xo_black
    }
}

/// Cells made by a fill, as node ids, and the Steiner points they use.
#[derive(Default)]
struct Filled {
    cells: Vec<[u32; 4]>,
    steiner: Vec<(u32, Point<3>)>,
}

/// Whether the quad diagonals `d` of a prism (as in [`split_prism`]) are cyclic.
fn prism_cyclic(d: [bool; 3]) -> bool {
    // Cyclic exactly when the three diagonals all turn the same way.
    d[0] == d[1] && d[1] == d[2]
}

/// Cones the prism (as in [`split_prism`]) from the Steiner point `s` on its cut quad
/// `(1, 2)`: over the bottom and top triangles and the quads `(0, 1)` and `(2, 0)` split along
/// their diagonals `d01` and `d20`.
fn cone_prism(s: u32, p: [u32; 3], q: [u32; 3], d01: bool, d20: bool, out: &mut Vec<[u32; 4]>) {
    out.push([s, p[0], p[1], p[2]]);
    out.push([s, q[0], q[1], q[2]]);
    for (i, j, d) in [(0, 1, d01), (2, 0, d20)] {
        if d {
            out.push([s, p[i], p[j], q[j]]);
            out.push([s, p[i], q[j], q[i]]);
        } else {
            out.push([s, p[i], p[j], q[i]]);
            out.push([s, p[j], q[j], q[i]]);
        }
    }
}

/// Splits the pyramid with apex `z` over the quad `u` (cyclic order) along `u0 u2` (`d02`) or
/// `u1 u3`.
fn split_pyramid(z: u32, u: [u32; 4], d02: bool, out: &mut Vec<[u32; 4]>) {
    if d02 {
        out.push([z, u[0], u[1], u[2]]);
        out.push([z, u[0], u[2], u[3]]);
    } else {
        out.push([z, u[1], u[2], u[3]]);
        out.push([z, u[1], u[3], u[0]]);
    }
}

/// Splits the prism with bottom `p`, top `q` (vertical edges `p_i q_i`) into three tetrahedra
/// that honour the quad diagonals `d` (for the quads `(0,1), (1,2), (2,0)`: `true` is
/// `p_i - q_j`, `false` is `p_j - q_i`). Returns false (and adds nothing) when the diagonals
/// are cyclic, which no three tetrahedra can honour.
fn split_prism(p: [u32; 3], q: [u32; 3], d: [bool; 3], out: &mut Vec<[u32; 4]>) -> bool {
    const PAIRS: [(usize, usize); 3] = [(0, 1), (1, 2), (2, 0)];
    let mut on_p = [0u8; 3];
    let mut on_q = [0u8; 3];
    for (m, &(i, j)) in PAIRS.iter().enumerate() {
        if d[m] {
            on_p[i] += 1;
            on_q[j] += 1;
        } else {
            on_p[j] += 1;
            on_q[i] += 1;
        }
    }
    // The quad opposite vertex i joins the other two vertical edges j, k.
    let quad_opposite = |i: usize| -> (usize, usize, bool) {
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        // Quad (j, k) is PAIRS[j]; its diagonal p_j - q_k when d[j].
        (j, k, d[j])
    };
    for i in 0..3 {
        if on_p[i] == 2 {
            let (j, k, djk) = quad_opposite(i);
            out.push([p[i], q[0], q[1], q[2]]);
            split_pyramid(p[i], [p[j], p[k], q[k], q[j]], djk, out);
            return true;
        }
        if on_q[i] == 2 {
            let (j, k, djk) = quad_opposite(i);
            out.push([q[i], p[0], p[1], p[2]]);
            split_pyramid(q[i], [p[j], p[k], q[k], q[j]], djk, out);
            return true;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::simplex_angles;
    use crate::meshing::implicit::{ellipsoid, sphere, Difference};

    /// Smallest and largest dihedral angle of a mesh, degrees.
    pub(crate) fn dihedral_range(m: &Mesh<3>) -> (f64, f64) {
        (0..m.n_cells())
            .map(|c| simplex_angles(&m.cell_points(c)[..4]))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, b| {
                (a.0.min(b.0), a.1.max(b.1))
            })
    }

    fn opts(h: f64) -> StuffingOptions {
        StuffingOptions {
            size: h,
            ..Default::default()
        }
    }

    #[test]
    fn lattice_coordinates_round_trip() {
        let ls = sphere(Point::<3>::zeros(), 1.0);
        let lat = Lattice::around(&ls, &opts(0.3), 0).unwrap();
        for v in (0..lat.n_vertices as u32).step_by(7) {
            let p = lat.coords(v);
            assert!(lat.valid(p));
            assert_eq!(lat.id(p), v);
        }
        // Every edge's endpoints map back to the edge.
        for e in (0..lat.n_edges()).step_by(5) {
            let (p, q) = lat.edge_endpoints(e);
            if lat.valid(q) {
                assert_eq!(lat.edge(p, q), (e, true));
                assert_eq!(lat.edge(q, p), (e, false));
            }
        }
    }

    #[test]
    fn sphere_is_filled_with_bounded_dihedral_angles() {
        let r = 1.0;
        let m = stuff(&sphere(Point::<3>::new(0.1, -0.2, 0.05), r), &opts(0.17)).unwrap();
        let (lo, hi) = dihedral_range(&m);
        eprintln!("sphere: {} cells, dihedral {lo:.2} .. {hi:.2}", m.n_cells());
        assert!(lo >= 10.7 && hi <= 164.8, "dihedral angles {lo} .. {hi}");
        // Volume close to the ball's (the surface is inscribed in a piecewise linear way).
        let vol = m.measure(None);
        let exact = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        assert!(
            (vol - exact).abs() / exact < 0.03,
            "volume {vol} vs {exact}"
        );
        // Boundary vertices lie on the sphere, interior ones strictly inside.
        for (p, &b) in m.points.iter().zip(&m.boundary_id) {
            let d = (p - Point::<3>::new(0.1, -0.2, 0.05)).norm() - r;
            if b > 0 {
                assert!(d.abs() < 1e-6, "boundary vertex off the surface by {d}");
            } else {
                assert!(d < 0.0);
            }
        }
        assert_eq!(m.boundary_id.iter().max(), Some(&1));
        // Conforming: the boundary facets form a closed, outward surface enclosing the volume
        // (a hanging or overlapping face would show up as an open or extra boundary facet).
        let s = crate::geometry::Surface::new(m.points.clone(), m.boundary_facets()).unwrap();
        assert!(s.is_closed_and_oriented());
        assert!((s.enclosed_measure() - vol).abs() < 1e-9 * vol);
        assert_eq!(s.components().1, 1);
    }

    #[test]
    fn ellipsoid_with_cavity_has_bounded_angles_and_two_boundaries() {
        let outer = ellipsoid(Point::<3>::zeros(), Point::<3>::new(1.6, 1.1, 0.9));
        let cavity = ellipsoid(
            Point::<3>::new(0.2, 0.0, 0.0),
            Point::<3>::new(0.6, 0.35, 0.3),
        );
        let d = Difference {
            outer: &outer,
            cavity: &cavity,
        };
        let m = stuff(&d, &opts(0.09)).unwrap();
        let (lo, hi) = dihedral_range(&m);
        eprintln!(
            "ellipsoid: {} cells, dihedral {lo:.2} .. {hi:.2}",
            m.n_cells()
        );
        assert!(lo >= 10.7 && hi <= 164.8, "dihedral angles {lo} .. {hi}");
        assert_eq!(m.boundary_id.iter().max(), Some(&2));
        let exact = 4.0 / 3.0 * std::f64::consts::PI * (1.6 * 1.1 * 0.9 - 0.6 * 0.35 * 0.3);
        let vol = m.measure(None);
        assert!(
            (vol - exact).abs() / exact < 0.03,
            "volume {vol} vs {exact}"
        );
    }

    #[test]
    fn bad_input_is_reported() {
        let ls = sphere(Point::<3>::zeros(), 1.0);
        assert!(matches!(stuff(&ls, &opts(0.0)), Err(Error::BadInput(_))));
        assert!(matches!(
            stuff(&ls, &opts(f64::NAN)),
            Err(Error::BadInput(_))
        ));
        assert!(matches!(stuff(&ls, &opts(5.0)), Err(Error::BadInput(_))));
        let empty = crate::meshing::implicit::FnLevelSet {
            f: |_: &Point<3>| 1.0,
            lo: Point::<3>::zeros(),
            hi: Point::<3>::repeat(1.0),
        };
        assert!(matches!(stuff(&empty, &opts(0.2)), Err(Error::BadInput(_))));
    }
}

#[cfg(test)]
mod graded_tests {
    use super::tests::dihedral_range;
    use super::*;
    use crate::geometry::{simplex_angles, Surface};
    use crate::meshing::implicit::{ellipsoid, sphere, Difference};
    use crate::meshing::{CSF, TISSUE};
    use std::collections::BTreeSet;

    /// The boundary facets of a mesh as sets of rounded coordinates (comparable across
    /// meshes whose vertices are numbered differently).
    /// A facet by its corners' coordinates (rounded to 1e-9, sorted), comparable across meshes
    /// whose vertices are numbered differently.
    fn facet_key(m: &Mesh<3>, f: [u32; 3]) -> [[i64; 3]; 3] {
        let mut k = f.map(|v| {
            let p = m.points[v as usize];
            [p.x, p.y, p.z].map(|x| (x * 1e9).round() as i64)
        });
        k.sort_unstable();
        k
    }

    fn boundary(m: &Mesh<3>) -> BTreeSet<[[i64; 3]; 3]> {
        m.boundary_facets()
            .chunks(3)
            .map(|f| facet_key(m, [f[0], f[1], f[2]]))
            .collect()
    }

    /// The graded mesh and the all-fine mesh of the same lattice: the same boundary, the same
    /// volume, fewer cells; the graded one conforms (its boundary is one closed surface).
    fn compare(phi: &dyn LevelSet, h: f64, grade: f64) -> (Mesh<3>, Mesh<3>) {
        let o = StuffingOptions {
            size: h,
            grade,
            ..Default::default()
        };
        let levels = graded_levels(&o, &(phi.bounds().1 - phi.bounds().0));
        assert!(levels >= 2, "{levels} levels");
        let graded = stuff_levels(phi, &o, levels).unwrap();
        let fine = stuff_levels(phi, &StuffingOptions { grade: 0.0, ..o }, levels).unwrap();
        assert_eq!(boundary(&graded), boundary(&fine));
        let (vg, vf) = (graded.measure(None), fine.measure(None));
        assert!((vg - vf).abs() < 1e-9 * vf, "volume {vg} vs {vf}");
        assert!(graded.n_cells() < fine.n_cells());
        let s = Surface::new(graded.points.clone(), graded.boundary_facets()).unwrap();
        assert!(s.is_closed_and_oriented());
        assert!((s.enclosed_measure() - vg).abs() < 1e-9 * vg);
        (graded, fine)
    }

    /// The dihedral range of the cells with no vertex on the boundary and of the rest.
    pub(super) fn ranges(m: &Mesh<3>) -> ((f64, f64), (f64, f64)) {
        let mut inner = (f64::INFINITY, f64::NEG_INFINITY);
        let mut outer = inner;
        for c in 0..m.n_cells() {
            let (a, b) = simplex_angles(&m.cell_points(c)[..4]);
            let r = if m.cell(c).iter().any(|&v| m.boundary_id[v as usize] > 0) {
                &mut outer
            } else {
                &mut inner
            };
            *r = (r.0.min(a), r.1.max(b));
        }
        (inner, outer)
    }

    #[test]
    fn graded_sphere_keeps_the_uniform_boundary_with_fewer_cells() {
        let phi = sphere(Point::<3>::new(0.05, -0.1, 0.02), 1.0);
        let (g, f) = compare(&phi, 0.05, 2.0);
        let (lo, hi) = dihedral_range(&g);
        let (inner, outer) = ranges(&g);
        eprintln!(
            "graded sphere: {} cells (all fine: {}), dihedral {lo:.2} .. {hi:.2}; cells off the \
             boundary {:.2} .. {:.2}, on it {:.2} .. {:.2}",
            g.n_cells(),
            f.n_cells(),
            inner.0,
            inner.1,
            outer.0,
            outer.1
        );
        assert!(outer.0 >= 10.7 && outer.1 <= 164.8);
        assert!(lo >= 10.7 && hi <= 164.8);
        assert!(inner.0 >= TRANSITION_MIN_DIHEDRAL - 1e-9 && inner.1 <= TRANSITION_MAX_DIHEDRAL);
        assert!((g.n_cells() as f64) < 0.6 * f.n_cells() as f64);
    }

    #[test]
    fn graded_ellipsoid_with_cavity_keeps_the_uniform_boundary() {
        let outer = ellipsoid(Point::<3>::zeros(), Point::<3>::new(1.6, 1.1, 0.9));
        let cavity = ellipsoid(
            Point::<3>::new(0.2, 0.0, 0.0),
            Point::<3>::new(0.6, 0.35, 0.3),
        );
        let d = Difference {
            outer: &outer,
            cavity: &cavity,
        };
        let (g, f) = compare(&d, 0.04, 1.0);
        let (lo, hi) = dihedral_range(&g);
        eprintln!(
            "graded ellipsoid with a cavity: {} cells (all fine: {}), dihedral {lo:.2} .. {hi:.2}",
            g.n_cells(),
            f.n_cells()
        );
        assert!(lo >= 10.7 && hi <= 164.8);
        assert_eq!(g.boundary_id.iter().max(), Some(&2));
    }

    /// The facets between the two regions, as coordinate sets.
    fn interface(m: &Mesh<3>) -> BTreeSet<[[i64; 3]; 3]> {
        let mut seen = std::collections::HashMap::new();
        for c in 0..m.n_cells() {
            let cell = m.cell(c);
            for f in [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]] {
                seen.entry(facet_key(m, f.map(|i| cell[i])))
                    .or_insert_with(Vec::new)
                    .push(m.regions[c]);
            }
        }
        seen.into_iter()
            .filter(|(_, r)| r.len() == 2 && r[0] != r[1])
            .map(|(k, _)| k)
            .collect()
    }

    #[test]
    fn graded_two_regions_keep_the_uniform_boundary_and_interface() {
        let outer = ellipsoid(Point::<3>::zeros(), Point::<3>::new(1.6, 1.1, 0.9));
        let inner = ellipsoid(
            Point::<3>::new(0.2, 0.0, 0.0),
            Point::<3>::new(0.6, 0.35, 0.3),
        );
        let o = StuffingOptions {
            size: 0.04,
            grade: 1.0,
            ..Default::default()
        };
        let levels = graded_levels(&o, &(outer.bounds().1 - outer.bounds().0));
        assert!(levels >= 2);
        let g = stuff_regions_levels(&outer, &inner, &o, levels).unwrap();
        let f = stuff_regions_levels(&outer, &inner, &StuffingOptions { grade: 0.0, ..o }, levels)
            .unwrap();
        assert_eq!(boundary(&g), boundary(&f));
        assert_eq!(interface(&g), interface(&f));
        for r in [TISSUE, CSF] {
            let (vg, vf) = (g.measure(Some(r)), f.measure(Some(r)));
            assert!((vg - vf).abs() < 1e-9 * vf, "region {r}: {vg} vs {vf}");
        }
        assert!(g.n_cells() < f.n_cells());
        let (lo, hi) = dihedral_range(&g);
        eprintln!(
            "graded two regions: {} cells (all fine: {}), dihedral {lo:.2} .. {hi:.2}",
            g.n_cells(),
            f.n_cells()
        );
        assert!(lo >= 10.7 && hi <= 164.8);
        let s = Surface::new(g.points.clone(), g.boundary_facets()).unwrap();
        assert!(s.is_closed_and_oriented());
    }

    #[test]
    fn bad_grades_are_refused() {
        let phi = sphere(Point::<3>::zeros(), 1.0);
        for grade in [-1.0, f64::NAN, f64::INFINITY] {
            let o = StuffingOptions {
                size: 0.2,
                grade,
                ..Default::default()
            };
            assert!(matches!(stuff(&phi, &o), Err(Error::BadInput(_))));
        }
    }
}

#[cfg(test)]
mod stress {
    use super::graded_tests::ranges;
    use super::tests::dihedral_range;
    use super::*;
    use crate::meshing::implicit::{ellipsoid, Difference};
    use rand::{Rng, SeedableRng};

    /// A random centre in the unit cube and semi-axes in `[lo, 1.5)`.
    fn random_ellipsoid(rng: &mut impl Rng, lo: f64) -> (Point<3>, Point<3>) {
        let c = Point::<3>::new(rng.gen(), rng.gen(), rng.gen());
        let r = Point::<3>::new(
            rng.gen_range(lo..1.5),
            rng.gen_range(lo..1.5),
            rng.gen_range(lo..1.5),
        );
        (c, r)
    }

    #[test]
    fn random_ellipsoids_with_cavities_keep_the_dihedral_bound() {
        // Random shapes and lattice offsets exercise every stencil and snapping pattern.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut cells = 0;
        for _ in 0..20 {
            let (c, r) = random_ellipsoid(&mut rng, 0.6);
            let outer = ellipsoid(c, r);
            let cavity = ellipsoid(c, r * rng.gen_range(0.2..0.5));
            let d = Difference {
                outer: &outer,
                cavity: &cavity,
            };
            let m = stuff(
                &d,
                &StuffingOptions {
                    size: rng.gen_range(0.07..0.2),
                    ..Default::default()
                },
            )
            .unwrap();
            let (a, b) = dihedral_range(&m);
            lo = lo.min(a);
            hi = hi.max(b);
            cells += m.n_cells();
        }
        eprintln!("random: {cells} cells, dihedral {lo:.2} .. {hi:.2}");
        assert!(lo >= 10.7 && hi <= 164.8, "dihedral angles {lo} .. {hi}");
    }

    #[test]
    fn random_graded_meshes_keep_the_uniform_bound() {
        // Random shapes, grades and lattice offsets: the cells on the boundary come from the
        // uniform stencils, the others are lattice or transition cells of fixed shapes.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut tlo, mut thi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut cells, mut points) = (0, 0);
        for _ in 0..12 {
            let (c, r) = random_ellipsoid(&mut rng, 0.8);
            let outer = ellipsoid(c, r);
            let cavity = ellipsoid(c, r * rng.gen_range(0.15..0.3));
            let d = Difference {
                outer: &outer,
                cavity: &cavity,
            };
            let m = stuff(
                &d,
                &StuffingOptions {
                    size: rng.gen_range(0.03..0.06),
                    grade: rng.gen_range(0.3..3.0),
                    ..Default::default()
                },
            )
            .unwrap();
            let (inner, on) = ranges(&m);
            (lo, hi) = (lo.min(inner.0).min(on.0), hi.max(inner.1).max(on.1));
            (tlo, thi) = (tlo.min(inner.0), thi.max(inner.1));
            cells += m.n_cells();
            points += m.points.len();
        }
        eprintln!(
            "random graded: {cells} cells ({points} vertices), dihedral {lo:.2} .. {hi:.2}; off \
             the boundary {tlo:.3} .. {thi:.3}"
        );
        assert!(lo >= 10.7 && hi <= 164.8, "dihedral angles {lo} .. {hi}");
        assert!(
            tlo >= TRANSITION_MIN_DIHEDRAL - 1e-9 && thi <= TRANSITION_MAX_DIHEDRAL,
            "transition cells {tlo} .. {thi}"
        );
    }

    #[test]
    fn random_two_region_meshes_keep_the_dihedral_bound() {
        // The bound holds for every cell but the lattice tetrahedra with all four vertices
        // snapped onto the interface (kept so that no void opens between the regions).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut lo_all, mut hi_all) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut cells, mut flat) = (0, 0);
        for _ in 0..15 {
            let (c, r) = random_ellipsoid(&mut rng, 0.6);
            let outer = ellipsoid(c, r);
            let inner = ellipsoid(c, r * rng.gen_range(0.2..0.6));
            let m = super::stuff_regions(
                &outer,
                &inner,
                &StuffingOptions {
                    size: rng.gen_range(0.07..0.15),
                    ..Default::default()
                },
            )
            .unwrap();
            for k in 0..m.n_cells() {
                let x = m.cell_points(k);
                let (a, b) = crate::geometry::simplex_angles(&x[..4]);
                lo_all = lo_all.min(a);
                hi_all = hi_all.max(b);
                if x[..4].iter().all(|p| inner.eval(p).abs() < 1e-9) {
                    flat += 1;
                } else {
                    lo = lo.min(a);
                    hi = hi.max(b);
                }
            }
            cells += m.n_cells();
        }
        eprintln!(
            "random two-region: {cells} cells, dihedral {lo:.2} .. {hi:.2}; with the {flat} \
             cells on the interface {lo_all:.2} .. {hi_all:.2}"
        );
        assert!(lo >= 10.7 && hi <= 164.8, "dihedral angles {lo} .. {hi}");
        assert!(lo_all > 0.0 && (flat as f64) < 1e-3 * cells as f64);
    }
}

#[cfg(test)]
mod two_regions {
    use super::tests::dihedral_range;
    use super::*;
    use crate::meshing::implicit::ellipsoid;

    #[test]
    fn tissue_and_csf_share_a_conforming_interface() {
        let outer = ellipsoid(Point::<3>::zeros(), Point::<3>::new(1.6, 1.1, 0.9));
        let inner = ellipsoid(
            Point::<3>::new(0.2, 0.0, 0.0),
            Point::<3>::new(0.6, 0.35, 0.3),
        );
        let m = stuff_regions(
            &outer,
            &inner,
            &StuffingOptions {
                size: 0.09,
                ..Default::default()
            },
        )
        .unwrap();
        let (lo, hi) = dihedral_range(&m);
        eprintln!(
            "two regions: {} cells, dihedral {lo:.2} .. {hi:.2}",
            m.n_cells()
        );
        assert!(lo >= 10.7 && hi <= 164.8, "dihedral angles {lo} .. {hi}");
        let pi43 = 4.0 / 3.0 * std::f64::consts::PI;
        let (v1, v2) = (m.measure(Some(TISSUE)), m.measure(Some(CSF)));
        let (e1, e2) = (
            pi43 * (1.6 * 1.1 * 0.9 - 0.6 * 0.35 * 0.3),
            pi43 * 0.6 * 0.35 * 0.3,
        );
        assert!(
            (v1 - e1).abs() / e1 < 0.03 && (v2 - e2).abs() / e2 < 0.05,
            "{v1} {v2}"
        );
        // Every facet with one cell is on the outer surface; every facet between regions on the
        // inner one: no hanging face inside (a non-conforming interface would leave facets of
        // one cell on the inner surface).
        let mut count = std::collections::HashMap::new();
        for c in 0..m.n_cells() {
            let cell = m.cell(c);
            for f in [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]] {
                let mut k = f.map(|i| cell[i]);
                k.sort_unstable();
                count.entry(k).or_insert_with(Vec::new).push(m.regions[c]);
            }
        }
        let (mut n_outer, mut n_interface) = (0, 0);
        for (k, r) in &count {
            let on = |f: &dyn LevelSet| {
                k.iter()
                    .all(|&v| f.eval(&m.points[v as usize]).abs() < 1e-6)
            };
            match r.len() {
                1 => {
                    assert!(on(&outer), "a one-cell facet off the outer surface");
                    n_outer += 1;
                }
                2 if r[0] != r[1] => {
                    assert!(on(&inner), "an interface facet off the inner surface");
                    n_interface += 1;
                }
                2 => {}
                _ => panic!("a facet in {} cells", r.len()),
            }
        }
        assert!(n_outer > 100 && n_interface > 100);
        // Two boundary components: the outer surface and the interface.
        assert_eq!(m.boundary_id.iter().max(), Some(&2));
        for (p, &b) in m.points.iter().zip(&m.boundary_id) {
            if b == 0 {
                assert!(outer.eval(p) < 0.0 && inner.eval(p).abs() > 1e-9);
            }
        }
    }
}
