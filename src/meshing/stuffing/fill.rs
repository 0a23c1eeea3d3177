//! Step 3 of isosurface stuffing: every lattice tetrahedron filled with the stencil of its
//! sign pattern, the coarse cells of a graded lattice whole, and the node ids compacted into a
//! mesh.

use super::super::graded::{GradedLattice, Node};
use super::cut::State;
use super::stencils::{cone_prism, prism_cyclic, quad_diagonal, split_prism, split_pyramid};
use super::{LevelSet, MeshingError};
use crate::geometry::{simplex_measure, Mesh, Point};
use crate::{Error, Result};
use rayon::prelude::*;

/// Cells made by a fill, as node ids, and the Steiner points they use.
#[derive(Default)]
pub(super) struct Filled {
    /// The cells, as node ids.
    pub(super) cells: Vec<[u32; 4]>,
    /// The Steiner points, by node id.
    pub(super) steiner: Vec<(u32, Point<3>)>,
}

impl Filled {
    /// The parts of a parallel fill joined in order; the first error if any part failed.
    fn join(parts: Vec<Result<Filled>>) -> Result<Filled> {
        let mut all = Filled::default();
        for part in parts {
            let part = part?;
            all.cells.extend(part.cells);
            all.steiner.extend(part.steiner);
        }
        Ok(all)
    }
}

impl State<'_> {
    /// Fills every lattice tetrahedron with the stencil of its pattern of `sign` (step 3);
    /// cells are node ids. `other` is the sign of the complementary region in a two-region
    /// mesh (empty otherwise): cut quads shared with it are split the same way on both sides.
    pub(super) fn fill(&self, sign: &[i8], other: &[i8], phi: &dyn LevelSet) -> Result<Filled> {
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
        Filled::join(slabs)
    }

    /// Fills a graded lattice: its finest tetrahedra with the stencils, its coarser ones whole
    /// where they are inside. Every tetrahedron with a vertex that is not fine must see no
    /// sign change (the refinement rule guarantees it when `phi` is close to a distance).
    ///
    /// `sign` and `other` are the region's signs and the complementary region's (empty for
    /// one region), as in [`State::fill`].
    pub(super) fn fill_graded(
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
        let mut all = Filled::join(chunks)?;
        self.fill_coarse(g, sign, &mut all)?;
        Ok(all)
    }

    /// Adds the coarse tetrahedra of a graded lattice that are inside, whole, to `all`, and the
    /// cone points they use; a coarse tetrahedron that the surface reaches is an error.
    fn fill_coarse(&self, g: &GradedLattice, sign: &[i8], all: &mut Filled) -> Result<()> {
        let lat = self.lat;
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
        Ok(())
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
        let cut = |i: usize, j: usize| self.cut_node(p[i], p[j]);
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
                return Err(MeshingError::CyclicPrism.into());
            }
        } else {
            steiner_here = self.fill_prism(p, tet, &s, other, out)?;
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

    /// The node id of the cut point on the lattice edge `p q`.
    fn cut_node(&self, p: [i64; 3], q: [i64; 3]) -> u32 {
        self.lat.n_vertices as u32 + self.lat.edge(p, q).0 as u32
    }

    /// The stencil of a lattice tetrahedron `p` (id `tet`) with two vertices inside and two
    /// outside (signs `s`): the prism between its inside edge and the cut quad, split into
    /// three tetrahedra, or coned from a Steiner point on the cut quad (returned with its id)
    /// in a two-region mesh where no split suits both sides.
    fn fill_prism(
        &self,
        p: [[i64; 3]; 4],
        tet: u32,
        s: &[i8; 4],
        other: &[i8],
        out: &mut Vec<[u32; 4]>,
    ) -> Result<Option<(u32, Point<3>)>> {
        let lat = self.lat;
        let v = p.map(|q| lat.id(q));
        let cut = |i: usize, j: usize| self.cut_node(p[i], p[j]);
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
            Ok(None)
        } else if shared {
            let id = lat.n_vertices as u32 + lat.n_edges() as u32 + tet;
            let quad = [bottom[1], bottom[2], top[1], top[2]];
            let x = quad
                .iter()
                .fold(Point::<3>::zeros(), |acc, &q| acc + self.node_position(q))
                / 4.0;
            // Both regions record the same point under the same id.
            cone_prism(id, bottom, top, d01, d20, out);
            Ok(Some((id, x)))
        } else {
            Err(MeshingError::CyclicPrism.into())
        }
    }

    /// Compacts the node ids used by `cells` into a [`Mesh`].
    pub(super) fn into_mesh(
        self,
        cells: Vec<[u32; 4]>,
        steiner: &[(u32, Point<3>)],
        regions: Option<Vec<i32>>,
    ) -> Result<Mesh<3>> {
        if cells.is_empty() {
            return Err(MeshingError::EmptyDomain.into());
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

/// The error of a graded fill whose surface reaches a coarse cell (at `x`): the refinement
/// rule keeps surfaces away from them when the level set is close to a distance.
fn coarse_cell_cut(x: &Point<3>) -> Error {
    MeshingError::CoarseCellCut {
        near: [x.x, x.y, x.z],
    }
    .into()
}
