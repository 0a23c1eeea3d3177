//! The body-centred cubic lattice: vertex ids, doubled coordinates and edges, and the graded
//! lattice built on it.

use super::super::graded::{self, GradedLattice, Node};
use super::{LevelSet, MeshingError, StuffingOptions};
use crate::geometry::Point;
use crate::Result;
use rayon::prelude::*;

/// The BCC lattice over a box: corners `lo + h (i, j, k)` for `0 <= i <= n[0]`, ..., and
/// centres `lo + h (i + 1/2, j + 1/2, k + 1/2)` for `0 <= i < n[0]`, .... Vertices are
/// addressed by *doubled* integer coordinates: even for corners, odd for centres.
pub(super) struct Lattice {
    /// The lowest corner.
    pub(super) lo: Point<3>,
    /// The cube side.
    pub(super) h: f64,
    /// Cubes along each axis.
    pub(super) n: [i64; 3],
    /// Corners (ids `0..n_corners`; centres follow).
    pub(super) n_corners: usize,
    /// Corners and centres.
    pub(super) n_vertices: usize,
}

impl Lattice {
    /// The lattice over `phi`'s bounding box with two cells of margin; with `levels > 0`, a
    /// box of whole cubes of level `levels` whose outermost centres lie outside the domain.
    pub(super) fn around(phi: &dyn LevelSet, opts: &StuffingOptions, levels: u32) -> Result<Self> {
        let h = opts.size;
        if !(h > 0.0 && h.is_finite()) {
            return Err(MeshingError::LatticeSize { size: h }.into());
        }
        let (lo, hi) = phi.bounds();
        let ext = hi - lo;
        if ext.iter().any(|e| !e.is_finite() || *e < 0.0) {
            return Err(MeshingError::EmptyBox.into());
        }
        if h > ext.max() {
            return Err(MeshingError::SizeLargerThanDomain {
                size: h,
                extent: [ext.x, ext.y, ext.z],
            }
            .into());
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
            return Err(MeshingError::LatticeTooLarge {
                vertices: n_vertices,
                cubes: n,
            }
            .into());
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
    pub(super) fn id(&self, p: [i64; 3]) -> u32 {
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
    pub(super) fn coords(&self, v: u32) -> [i64; 3] {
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
    pub(super) fn valid(&self, p: [i64; 3]) -> bool {
        let odd = p[0] & 1;
        (0..3).all(|a| p[a] >= 0 && p[a] <= 2 * self.n[a] && p[a] & 1 == odd)
    }

    /// World position of doubled coordinates `p`.
    #[inline]
    pub(super) fn position(&self, p: [i64; 3]) -> Point<3> {
        self.lo + Point::<3>::new(p[0] as f64, p[1] as f64, p[2] as f64) * (0.5 * self.h)
    }

    /// The world positions of all vertices, by id.
    pub(super) fn positions(&self) -> Vec<Point<3>> {
        (0..self.n_vertices as u32)
            .into_par_iter()
            .map(|v| self.position(self.coords(v)))
            .collect()
    }

    /// A finest-level BCC tetrahedron `[c0, c1, k0, k1]` (centres, then corners) in the order
    /// and with the id that the uniform fill gives it: `[c, c + 2 e_a, sq[m], sq[m + 1]]`.
    pub(super) fn canonical_tet(&self, t: &[[i64; 3]; 4]) -> ([[i64; 3]; 4], u32) {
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

    /// The number of edge slots: 3 black edges from every vertex (towards `+x`, `+y`, `+z`),
    /// then 8 red edges from every centre (some slots lead out of the lattice).
    pub(super) fn n_edges(&self) -> usize {
        3 * self.n_vertices + 8 * (self.n_vertices - self.n_corners)
    }

    /// Index of the lattice edge `p q`, and whether `p` is its canonical first endpoint (the
    /// lower one of a black edge, the centre of a red edge).
    #[inline]
    pub(super) fn edge(&self, p: [i64; 3], q: [i64; 3]) -> (usize, bool) {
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
    pub(super) fn edge_endpoints(&self, e: usize) -> ([i64; 3], [i64; 3]) {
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
pub(super) const NEIGHBOURS: [[i64; 3]; 14] = [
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
pub(super) fn add(p: [i64; 3], d: [i64; 3]) -> [i64; 3] {
    [p[0] + d[0], p[1] + d[1], p[2] + d[2]]
}

/// The graded lattice for the level sets `phis` (whose zero levels must all lie in the
/// uniform band; the domain is inside the first): a cell of level `l > 0` is refined where a
/// surface may come within 1.5 finest cells of it (so no vertex of a coarse cell is ever cut
/// or snapped), or, inside the domain, where the size field `h + grade d` is below its size.
pub(super) fn graded_lattice(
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
pub(super) fn support(lat: &Lattice, g: &GradedLattice) -> (Vec<bool>, Vec<bool>) {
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
