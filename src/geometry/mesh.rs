//! [`Mesh`]: a simplicial mesh of dimension `D` with a region label per cell and a
//! `boundary_id` per point.

use super::{cell_det, is_inverted, jacobian, simplex::Dimension, Dim, Point, UnionFind};
use crate::error::MeshError;
use rayon::prelude::*;

/// A conforming simplicial mesh: triangles in 2D, tetrahedra in 3D.
///
/// Cells are stored flat with stride `D + 1`; after [`Mesh::new`] every cell is positively
/// oriented (counter-clockwise triangles, right-handed tetrahedra).
///
/// `boundary_id` marks the prescribed vertices, the convention every stage follows: 0 for an
/// interior vertex, `k >= 1` for a vertex on the `k`-th connected component of the topological
/// boundary (facets of one cell) or of an interface between two regions.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh<const D: usize> {
    /// Vertex coordinates.
    pub points: Vec<Point<D>>,
    /// Connectivity, `D + 1` point indices per cell.
    pub cells: Vec<u32>,
    /// Region label per cell (0 when there is a single region).
    pub regions: Vec<i32>,
    /// Per point: 0 interior, `k >= 1` the boundary or interface component it lies on.
    pub boundary_id: Vec<u32>,
}

/// How the cells of a mesh are oriented.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Orientation {
    /// Cells with a positive Jacobian determinant.
    pub positive: usize,
    /// Cells with a negative determinant.
    pub negative: usize,
    /// Cells with a zero determinant.
    pub degenerate: usize,
    /// The first negative cell, if any.
    pub first_negative: Option<usize>,
    /// The first degenerate cell, if any.
    pub first_degenerate: Option<usize>,
}

impl<const D: usize> Mesh<D>
where
    Dim<D>: Dimension<D>,
{
    /// Vertices per cell.
    pub const NV: usize = D + 1;

    /// Builds a mesh from points, flat connectivity and optional region labels, validates it,
    /// orients it (a mesh whose cells are all negative is flipped; a mixed one is an error unless
    /// `fix_orientation`) and marks its boundary with [`Mesh::topological_boundary_ids`].
    pub fn new(
        points: Vec<Point<D>>,
        cells: Vec<u32>,
        regions: Option<Vec<i32>>,
        fix_orientation: bool,
    ) -> Result<Self, MeshError> {
        let n_cells = cells.len() / (D + 1);
        let regions = regions.unwrap_or_else(|| vec![0; n_cells]);
        let mut mesh = Mesh {
            boundary_id: vec![0; points.len()],
            points,
            cells,
            regions,
        };
        mesh.validate()?;
        mesh.orient(fix_orientation)?;
        mesh.boundary_id = mesh.topological_boundary_ids();
        Ok(mesh)
    }

    /// Number of cells.
    #[inline]
    pub fn n_cells(&self) -> usize {
        self.cells.len() / (D + 1)
    }

    /// Number of points.
    #[inline]
    pub fn n_points(&self) -> usize {
        self.points.len()
    }

    /// The point indices of cell `c`.
    #[inline]
    pub fn cell(&self, c: usize) -> &[u32] {
        &self.cells[c * (D + 1)..(c + 1) * (D + 1)]
    }

    /// The corner coordinates of cell `c`, in cell order.
    #[inline]
    pub fn cell_points(&self, c: usize) -> [Point<D>; 4] {
        // Fixed size 4 covers D = 2 and 3; only the first D + 1 entries are meaningful.
        let mut x = [Point::<D>::zeros(); 4];
        for (k, &v) in self.cell(c).iter().enumerate() {
            x[k] = self.points[v as usize];
        }
        x
    }

    /// Jacobian determinant of cell `c` (twice the area, six times the volume): [`cell_det`].
    #[inline]
    pub fn cell_det(&self, c: usize) -> f64 {
        cell_det(&self.points, self.cell(c))
    }

    /// Whether cell `c` is inverted (determinant not positive): [`is_inverted`].
    #[inline]
    pub fn is_inverted(&self, c: usize) -> bool {
        is_inverted(&self.points, self.cell(c))
    }

    /// Whether a point is prescribed (`boundary_id > 0`).
    #[inline]
    pub fn is_prescribed(&self, p: usize) -> bool {
        self.boundary_id[p] > 0
    }

    /// Checks sizes, finite coordinates, indices in range, no repeated vertex in a cell and no
    /// zero-volume cell. Orientation is checked separately by [`Mesh::orientation`].
    pub fn validate(&self) -> Result<(), MeshError> {
        let nv = D + 1;
        if self.cells.len() % nv != 0 {
            return Err(MeshError::Stride {
                len: self.cells.len(),
                stride: nv,
            });
        }
        if self.points.is_empty() || self.cells.is_empty() {
            return Err(MeshError::Empty {
                points: self.points.len(),
                cells: self.n_cells(),
            });
        }
        for (name, len, expected) in [
            ("region", self.regions.len(), self.n_cells()),
            ("boundary_id", self.boundary_id.len(), self.n_points()),
        ] {
            if len != expected {
                return Err(MeshError::ArrayLength {
                    name: name.into(),
                    len,
                    expected,
                });
            }
        }
        if let Some(p) = self
            .points
            .iter()
            .position(|p| p.iter().any(|c| !c.is_finite()))
        {
            return Err(MeshError::NonFinite { point: p });
        }
        let n = self.points.len();
        for c in 0..self.n_cells() {
            let cell = self.cell(c);
            for (k, &v) in cell.iter().enumerate() {
                if v as usize >= n {
                    return Err(MeshError::IndexOutOfRange {
                        cell: c,
                        index: v as u64,
                        points: n,
                    });
                }
                if cell[..k].contains(&v) {
                    return Err(MeshError::RepeatedVertex { cell: c, vertex: v });
                }
            }
        }
        let o = self.orientation();
        if let Some(c) = o.first_degenerate {
            return Err(MeshError::Degenerate { cell: c });
        }
        Ok(())
    }

    /// Counts positive, negative and degenerate cells. A cell is degenerate when its determinant
    /// is zero relative to its longest edge (`|det| <= 1e-14 * h^D`).
    pub fn orientation(&self) -> Orientation {
        let mut o = Orientation {
            positive: 0,
            negative: 0,
            degenerate: 0,
            first_negative: None,
            first_degenerate: None,
        };
        // Per cell, in parallel: 0 positive, 1 negative, 2 degenerate; counted in order below.
        let class: Vec<u8> = (0..self.n_cells())
            .into_par_iter()
            .with_min_len(4096)
            .map(|c| {
                let x = self.cell_points(c);
                let det = <Dim<D>>::det(&jacobian(&x[..D + 1]));
                let mut h2: f64 = 0.0;
                for e in <Dim<D>>::EDGES {
                    h2 = h2.max((x[e[0]] - x[e[1]]).norm_squared());
                }
                if det.abs() <= 1e-14 * h2.sqrt().powi(D as i32) {
                    2
                } else if det > 0.0 {
                    0
                } else {
                    1
                }
            })
            .collect();
        for (c, k) in class.into_iter().enumerate() {
            match k {
                0 => o.positive += 1,
                1 => {
                    o.negative += 1;
                    o.first_negative.get_or_insert(c);
                }
                _ => {
                    o.degenerate += 1;
                    o.first_degenerate.get_or_insert(c);
                }
            }
        }
        o
    }

    /// Makes every cell positively oriented. A mesh whose cells are all negative is flipped (it
    /// only follows the other convention); a mixed mesh is an error unless `fix` is set, in which
    /// case the negative cells are flipped.
    pub fn orient(&mut self, fix: bool) -> Result<(), MeshError> {
        let o = self.orientation();
        if o.negative == 0 {
            return Ok(());
        }
        if o.positive > 0 && !fix {
            return Err(MeshError::MixedOrientation {
                positive: o.positive,
                negative: o.negative,
                first_negative: o.first_negative.unwrap_or(0),
            });
        }
        for c in 0..self.n_cells() {
            if self.cell_det(c) < 0.0 {
                let s = c * (D + 1);
                self.cells.swap(s + D - 1, s + D);
            }
        }
        Ok(())
    }

    /// The boundary facets, flat with stride `D`: facets that belong to one cell, and facets
    /// shared by two cells of different regions (interfaces, listed once). Each is oriented
    /// outward from its cell (from the first of the two cells for an interface).
    pub fn boundary_facets(&self) -> Vec<u32> {
        // All facets sorted by their sorted vertex triple; runs of length one are boundary.
        let all = super::facets::sorted_facets::<D>(&self.cells);
        let mut out = Vec::new();
        let mut i = 0;
        while i < all.len() {
            let mut j = i + 1;
            while j < all.len() && all[j].0 == all[i].0 {
                j += 1;
            }
            let (c0, f0) = (all[i].1 as usize, all[i].2 as usize);
            let interface = j - i == 2 && self.regions[c0] != self.regions[all[i + 1].1 as usize];
            if j - i == 1 || interface {
                let cell = self.cell(c0);
                out.extend(<Dim<D>>::FACETS[f0].iter().map(|&k| cell[k]));
            }
            i = j;
        }
        out
    }

    /// Labels the vertices of the boundary and interface facets by connected component
    /// (1, 2, ... in order of their smallest vertex index); interior vertices get 0.
    pub fn topological_boundary_ids(&self) -> Vec<u32> {
        let n = self.n_points();
        let mut sets = UnionFind::new(n);
        let mut on_boundary = vec![false; n];
        for f in self.boundary_facets().chunks_exact(D) {
            for &v in f {
                on_boundary[v as usize] = true;
            }
            for w in f.windows(2) {
                sets.union(w[0], w[1]);
            }
        }
        sets.labels(&on_boundary)
    }

    /// Indices of the prescribed points (`boundary_id > 0`).
    pub fn prescribed(&self) -> Vec<usize> {
        (0..self.n_points())
            .filter(|&p| self.boundary_id[p] > 0)
            .collect()
    }

    /// Total signed measure (area or volume) of the cells of `region`, or of all cells when
    /// `region` is `None`.
    pub fn measure(&self, region: Option<i32>) -> f64 {
        (0..self.n_cells())
            .filter(|&c| region.is_none_or(|r| self.regions[c] == r))
            .map(|c| <Dim<D>>::measure_from_det(self.cell_det(c)))
            .sum()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The unit square split into two counter-clockwise triangles.
    pub fn square() -> Mesh<2> {
        let p = vec![
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(1.0, 0.0),
            Point::<2>::new(1.0, 1.0),
            Point::<2>::new(0.0, 1.0),
        ];
        Mesh::new(p, vec![0, 1, 2, 0, 2, 3], None, false).unwrap()
    }

    /// The unit cube split into six tetrahedra around its diagonal.
    pub fn cube() -> Mesh<3> {
        let mut p = Vec::new();
        for i in 0..8 {
            p.push(Point::<3>::new(
                (i & 1) as f64,
                ((i >> 1) & 1) as f64,
                ((i >> 2) & 1) as f64,
            ));
        }
        let cells = vec![
            0, 1, 3, 7, 0, 3, 2, 7, 0, 2, 6, 7, 0, 6, 4, 7, 0, 4, 5, 7, 0, 5, 1, 7,
        ];
        Mesh::new(p, cells, None, true).unwrap()
    }

    #[test]
    fn square_and_cube_are_valid_and_positive() {
        let s = square();
        assert_eq!(s.orientation().negative, 0);
        assert!((s.measure(None) - 1.0).abs() < 1e-15);
        let c = cube();
        assert_eq!(c.orientation().negative, 0);
        assert!((c.measure(None) - 1.0).abs() < 1e-15);
        // Every vertex is on the boundary, one component.
        assert!(s.boundary_id.iter().all(|&b| b == 1));
        assert!(c.boundary_id.iter().all(|&b| b == 1));
        assert_eq!(s.boundary_facets().len(), 4 * 2);
        assert_eq!(c.boundary_facets().len(), 12 * 3);
    }

    #[test]
    fn clockwise_mesh_is_flipped_mixed_is_reported() {
        let s = square();
        let cw = Mesh::<2>::new(s.points.clone(), vec![0, 2, 1, 0, 3, 2], None, false).unwrap();
        assert_eq!(cw.orientation().negative, 0);
        let mixed = Mesh::<2>::new(s.points.clone(), vec![0, 2, 1, 0, 2, 3], None, false);
        assert!(matches!(mixed, Err(MeshError::MixedOrientation { .. })));
        let fixed = Mesh::<2>::new(s.points.clone(), vec![0, 2, 1, 0, 2, 3], None, true).unwrap();
        assert_eq!(fixed.orientation().positive, 2);
    }

    #[test]
    fn bad_meshes_are_rejected() {
        let s = square();
        let p = s.points.clone();
        assert!(matches!(
            Mesh::<2>::new(p.clone(), vec![0, 1, 7], None, false),
            Err(MeshError::IndexOutOfRange { .. })
        ));
        assert!(matches!(
            Mesh::<2>::new(p.clone(), vec![0, 1, 1], None, false),
            Err(MeshError::RepeatedVertex { .. })
        ));
        assert!(matches!(
            Mesh::<2>::new(p.clone(), vec![], None, false),
            Err(MeshError::Empty { .. })
        ));
        let mut q = p.clone();
        q[2] = Point::<2>::new(0.5, 0.0);
        assert!(matches!(
            Mesh::<2>::new(q, vec![0, 1, 2], None, false),
            Err(MeshError::Degenerate { .. })
        ));
        let mut q = p;
        q[1].x = f64::NAN;
        assert!(matches!(
            Mesh::<2>::new(q, vec![0, 1, 2], None, false),
            Err(MeshError::NonFinite { .. })
        ));
    }

    #[test]
    fn interfaces_and_holes_get_their_own_ids() {
        // A 3x3 grid of squares; the centre square is region 1: its four corners form an
        // interface component distinct from the outer boundary.
        let mut p = Vec::new();
        for j in 0..4 {
            for i in 0..4 {
                p.push(Point::<2>::new(i as f64, j as f64));
            }
        }
        let mut cells = Vec::new();
        let mut regions = Vec::new();
        for j in 0..3u32 {
            for i in 0..3u32 {
                let a = j * 4 + i;
                cells.extend([a, a + 1, a + 5, a, a + 5, a + 4]);
                let r = i32::from(i == 1 && j == 1);
                regions.extend([r, r]);
            }
        }
        let m = Mesh::<2>::new(p, cells, Some(regions), false).unwrap();
        let ids = &m.boundary_id;
        assert_eq!(ids[0], 1);
        assert_eq!(ids[5], 2);
        assert_eq!(ids[6], 2);
        assert_eq!(ids[9], 2);
        assert_eq!(ids[10], 2);
        assert!((m.measure(Some(1)) - 1.0).abs() < 1e-15);
    }
}
