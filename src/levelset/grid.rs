//! Grid geometry shared by the level set routines: voxel index <-> world coordinates in `D`
//! dimensions, and multilinear interpolation of a [`Volume`] with its world gradient.
//!
//! In 2D an image's world plane is taken as the (x, y) plane: a grid point's world position is
//! the (x, y) part of [`Volume::world`], and the 2 x 2 block of `direction * diag(spacing)` must
//! be invertible.

use crate::geometry::{Dim, Dimension, Jacobian, Point};
use crate::image::Volume;

/// The affine map between voxel coordinates and world coordinates of a `D`-dimensional grid.
#[derive(Debug, Clone)]
pub struct GridMap<const D: usize> {
    /// World position of voxel 0.
    pub origin: Point<D>,
    /// `direction * diag(spacing)`, restricted to `D` axes.
    pub a: Jacobian<D>,
    /// Its inverse.
    pub a_inv: Jacobian<D>,
    /// Grid size per axis.
    pub dims: [usize; D],
}

impl<const D: usize> GridMap<D>
where
    Dim<D>: Dimension<D>,
{
    /// The map of `v`; `None` if `v` does not have `D` dimensions or its axes are degenerate.
    pub fn of(v: &Volume) -> Option<Self> {
        let dim = if v.is_2d() { 2 } else { 3 };
        if dim != D {
            return None;
        }
        let mut a = Jacobian::<D>::zeros();
        let mut origin = Point::<D>::zeros();
        let mut dims = [0; D];
        for r in 0..D {
            origin[r] = v.origin[r];
            dims[r] = v.dims[r];
            for c in 0..D {
                a[(r, c)] = v.direction[(r, c)] * v.spacing[c];
            }
        }
        let a_inv = a.try_inverse()?;
        Some(GridMap {
            origin,
            a,
            a_inv,
            dims,
        })
    }

    /// World position of the (fractional) voxel coordinate `ijk`.
    #[inline]
    pub fn world(&self, ijk: &Point<D>) -> Point<D> {
        self.origin + self.a * ijk
    }

    /// Voxel coordinate of the world position `x`.
    #[inline]
    pub fn voxel(&self, x: &Point<D>) -> Point<D> {
        self.a_inv * (x - self.origin)
    }

    /// Whether the map reverses orientation (a mirrored axis).
    pub fn is_mirrored(&self) -> bool {
        Dim::<D>::det(&self.a) < 0.0
    }
}

/// Interpolation of `v` at the world position `x` (bilinear in 2D; in 3D piecewise linear on the
/// Kuhn tetrahedra of each voxel cube, as the contours use), with the gradient of the
/// interpolant in world coordinates. The grid is extended as the contours extend it
/// ([`super::marching_squares`]): by a ring of outside samples one voxel beyond each face, holding
/// the nearest voxel's value mirrored to positive (`|phi|`), so the zero level set closes half a
/// voxel beyond a region that touches the border; positions further out are clamped onto the
/// ring.
pub fn sample<const D: usize>(v: &Volume, map: &GridMap<D>, x: &Point<D>) -> (f64, Point<D>)
where
    Dim<D>: Dimension<D>,
{
    let q = map.voxel(x);
    // Extended index range per axis: -1..=n.
    let mut base = [0isize; 3];
    let mut t = [0.0f64; 3];
    for a in 0..D {
        let n = map.dims[a] as isize;
        let c = q[a].clamp(-1.0, n as f64);
        let b = (c.floor() as isize).clamp(-1, n - 1);
        base[a] = b;
        t[a] = c - b as f64;
    }
    let fetch = |bits: usize| -> f64 {
        let mut idx = [0usize; 3];
        let mut ring = false;
        for a in 0..D {
            let n = map.dims[a] as isize;
            let c = base[a] + ((bits >> a) & 1) as isize;
            ring |= c < 0 || c >= n;
            idx[a] = c.clamp(0, n - 1) as usize;
        }
        let f = v.get(idx[0], idx[1], idx[2]) as f64;
        if ring {
            f.abs().max(1e-6)
        } else {
            f
        }
    };
    // Bilinear in 2D; in 3D piecewise linear on the six Kuhn tetrahedra of the cube, the same
    // interpolant as marching_tetrahedra: its zero set is exactly that surface.
    let (val, g) = <Dim<D>>::cell_interpolant(&t, fetch);
    // d/dx = A^-T d/dq
    (val, map.a_inv.transpose() * g)
}
