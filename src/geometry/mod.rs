//! The ground floor, generic over dimension: points, simplices, [`Mesh`] and [`Surface`].
//!
//! A mesh of dimension `D` is made of simplices with `D + 1` vertices (triangles for `D = 2`,
//! tetrahedra for `D = 3`), stored flat with stride `D + 1` as in a VTK connectivity array. The
//! few formulas that differ between the two dimensions live in one small trait,
//! [`Dimension`], implemented for [`Dim<2>`] and [`Dim<3>`]; everything else is written once.

mod facets;
mod mesh;
mod simplex;
mod surface;
mod union_find;

pub use mesh::{Mesh, Orientation};
pub use simplex::{
    barycentric_lattice, cell_det, is_inverted, jacobian, simplex_angles, simplex_measure, Dim,
    Dimension, FacetShape,
};
pub use surface::Surface;
pub use union_find::UnionFind;

/// A point (or vector) of `D` coordinates.
pub type Point<const D: usize> = nalgebra::SVector<f64, D>;

/// The point in space as file formats store it: `(x, y, 0)` for a point of the plane.
#[inline]
pub fn to_xyz<const D: usize>(p: &Point<D>) -> [f64; 3] {
    let mut xyz = [0.0; 3];
    for (c, v) in xyz.iter_mut().zip(p.iter()) {
        *c = *v;
    }
    xyz
}

/// A `D x D` matrix: the Jacobian of a simplex.
pub type Jacobian<const D: usize> = nalgebra::SMatrix<f64, D, D>;
