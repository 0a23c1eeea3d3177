//! [`Surface`]: the `(D - 1)`-dimensional boundary type, closed polylines in 2D and triangle
//! surfaces in 3D, with orientation.

use super::{simplex::Dimension, Dim, Point, UnionFind};
use crate::error::MeshError;

/// An oriented boundary of dimension `D - 1`: segments (2D) or triangles (3D), stored flat with
/// stride `D`.
///
/// Orientation convention: the outward normal of a closed component points away from the region
/// it encloses. In 2D an outer boundary runs counter-clockwise and a hole clockwise; in 3D a
/// triangle is counter-clockwise seen from outside.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Surface<const D: usize> {
    /// Vertex coordinates.
    pub points: Vec<Point<D>>,
    /// Facets, `D` point indices each.
    pub facets: Vec<u32>,
}

impl<const D: usize> Surface<D> {
    /// The same facets on the points' first two coordinates (a 2D surface's own copy; a 3D
    /// one's projection on the x-y plane).
    pub fn project_xy(&self) -> Surface<2> {
        Surface {
            points: self
                .points
                .iter()
                .map(|p| Point::<2>::new(p[0], p[1]))
                .collect(),
            facets: self.facets.clone(),
        }
    }
}

impl<const D: usize> Surface<D>
where
    Dim<D>: Dimension<D>,
{
    /// Builds a surface from points and flat facets, checking indices and coordinates.
    pub fn new(points: Vec<Point<D>>, facets: Vec<u32>) -> Result<Self, MeshError> {
        if facets.len() % D != 0 {
            return Err(MeshError::Stride {
                len: facets.len(),
                stride: D,
            });
        }
        if points.is_empty() || facets.is_empty() {
            return Err(MeshError::Empty {
                points: points.len(),
                cells: facets.len() / D,
            });
        }
        if let Some(p) = points.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(MeshError::NonFinite { point: p });
        }
        for (f, facet) in facets.chunks_exact(D).enumerate() {
            for (k, &v) in facet.iter().enumerate() {
                if v as usize >= points.len() {
                    return Err(MeshError::IndexOutOfRange {
                        cell: f,
                        index: v as u64,
                        points: points.len(),
                    });
                }
                if facet[..k].contains(&v) {
                    return Err(MeshError::RepeatedVertex { cell: f, vertex: v });
                }
            }
        }
        Ok(Surface { points, facets })
    }

    /// Number of facets.
    pub fn n_facets(&self) -> usize {
        self.facets.len() / D
    }

    /// The point indices of facet `f`.
    pub fn facet(&self, f: usize) -> &[u32] {
        &self.facets[f * D..(f + 1) * D]
    }

    /// Whether every (D-2)-face (a vertex in 2D, an edge in 3D) is shared by exactly two facets
    /// with opposite orientation, i.e. the surface is closed and consistently oriented.
    pub fn is_closed_and_oriented(&self) -> bool {
        // Each directed (D-2)-face must be cancelled by its reverse.
        let mut faces: Vec<(u32, u32, i8)> = Vec::new();
        for f in self.facets.chunks_exact(D) {
            <Dim<D>>::facet_ridges(f, &mut faces);
        }
        faces.sort_unstable();
        faces
            .chunks(2)
            .all(|w| w.len() == 2 && w[0].0 == w[1].0 && w[0].1 == w[1].1 && w[0].2 != w[1].2)
            && faces
                .windows(3)
                .all(|w| !(w[0].0 == w[2].0 && w[0].1 == w[2].1))
    }

    /// The signed measure enclosed by the surface (area in 2D, volume in 3D) by the divergence
    /// theorem: positive for an outward-oriented closed surface.
    pub fn enclosed_measure(&self) -> f64 {
        let mut s = 0.0;
        for f in self.facets.chunks_exact(D) {
            s += <Dim<D>>::cone_measure(&self.points, f);
        }
        s
    }

    /// Connected components: a component label (0, 1, ...) per facet, and the count.
    pub fn components(&self) -> (Vec<u32>, usize) {
        let n = self.points.len();
        let mut sets = UnionFind::new(n);
        for f in self.facets.chunks_exact(D) {
            for w in f.windows(2) {
                sets.union(w[0], w[1]);
            }
        }
        let mut label = vec![u32::MAX; n];
        let mut count = 0;
        let mut out = Vec::with_capacity(self.n_facets());
        for f in self.facets.chunks_exact(D) {
            let r = sets.find(f[0]) as usize;
            if label[r] == u32::MAX {
                label[r] = count as u32;
                count += 1;
            }
            out.push(label[r]);
        }
        (out, count)
    }

    /// The same surface with every facet reversed.
    pub fn reversed(&self) -> Self {
        let mut s = self.clone();
        for f in s.facets.chunks_exact_mut(D) {
            f.swap(0, 1);
        }
        s
    }
}

impl Surface<2> {
    /// A surface made of closed polylines, each given by its vertices in order (the closing
    /// segment from the last vertex back to the first is implied).
    pub fn from_loops(loops: &[Vec<Point<2>>]) -> Result<Self, MeshError> {
        let mut points = Vec::new();
        let mut facets = Vec::new();
        for l in loops {
            let base = points.len() as u32;
            let n = l.len() as u32;
            if n < 3 {
                return Err(MeshError::Empty {
                    points: l.len(),
                    cells: 0,
                });
            }
            points.extend_from_slice(l);
            for i in 0..n {
                facets.extend([base + i, base + (i + 1) % n]);
            }
        }
        Surface::new(points, facets)
    }

    /// The closed polylines as ordered point index lists, following the segments. Assumes each
    /// vertex has one incoming and one outgoing segment (checked: `None` otherwise).
    pub fn loops(&self) -> Option<Vec<Vec<u32>>> {
        let n = self.points.len();
        let mut next = vec![u32::MAX; n];
        for f in self.facets.chunks_exact(2) {
            if next[f[0] as usize] != u32::MAX {
                return None;
            }
            next[f[0] as usize] = f[1];
        }
        let mut used = vec![false; n];
        let mut loops = Vec::new();
        for f in self.facets.chunks_exact(2) {
            let start = f[0];
            if used[start as usize] {
                continue;
            }
            let mut l = Vec::new();
            let mut v = start;
            loop {
                if used[v as usize] {
                    return None;
                }
                used[v as usize] = true;
                l.push(v);
                v = next[v as usize];
                if v == u32::MAX {
                    return None;
                }
                if v == start {
                    break;
                }
            }
            loops.push(l);
        }
        Some(loops)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_loop_and_hole() {
        let outer: Vec<Point<2>> = [(0., 0.), (4., 0.), (4., 4.), (0., 4.)]
            .iter()
            .map(|&(x, y)| Point::<2>::new(x, y))
            .collect();
        let hole: Vec<Point<2>> = [(1., 1.), (1., 2.), (2., 2.), (2., 1.)]
            .iter()
            .map(|&(x, y)| Point::<2>::new(x, y))
            .collect();
        let s = Surface::from_loops(&[outer, hole]).unwrap();
        assert!(s.is_closed_and_oriented());
        assert!((s.enclosed_measure() - 15.0).abs() < 1e-12);
        assert_eq!(s.components().1, 2);
        assert_eq!(s.loops().unwrap().len(), 2);
        assert!((s.reversed().enclosed_measure() + 15.0).abs() < 1e-12);
    }

    #[test]
    fn tetrahedron_surface() {
        let p = vec![
            Point::<3>::new(0., 0., 0.),
            Point::<3>::new(1., 0., 0.),
            Point::<3>::new(0., 1., 0.),
            Point::<3>::new(0., 0., 1.),
        ];
        // Outward faces of a right-handed tetrahedron.
        let s = Surface::<3>::new(p, vec![1, 2, 3, 0, 3, 2, 0, 1, 3, 0, 2, 1]).unwrap();
        assert!(s.is_closed_and_oriented());
        assert!((s.enclosed_measure() - 1.0 / 6.0).abs() < 1e-15);
        let mut open = s.clone();
        open.facets.truncate(9);
        assert!(!open.is_closed_and_oriented());
    }
}
