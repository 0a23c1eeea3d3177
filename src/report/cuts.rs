//! Cuts by an axis-aligned world plane: a tetrahedral mesh into one polygon per cut
//! tetrahedron, a triangulated surface into one segment per cut triangle. These are what the 3D
//! figures draw over the scan's slice.
//!
//! A vertex exactly on the plane counts as above it, so a face lying in the plane is cut from
//! the tetrahedron below it only: the polygons tile the cross-section once, without overlaps.

use crate::geometry::{Mesh, Point, Surface};

/// The world plane `x[axis] = at` (mm): sagittal for `axis` 0 (x), coronal for 1 (y), axial
/// for 2 (z) in both RAS+ and LPS worlds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// The world axis normal to the plane.
    pub axis: usize,
    /// Where the plane crosses that axis (mm).
    pub at: f64,
}

impl Plane {
    /// The two in-plane world axes `(u, v)`, drawn to the right and upward: y-z on a sagittal
    /// plane, x-z on a coronal one, x-y on an axial one.
    pub fn in_plane(&self) -> (usize, usize) {
        match self.axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        }
    }

    /// The plane's name in anatomy.
    pub fn name(&self) -> &'static str {
        match self.axis {
            0 => "sagittal",
            1 => "coronal",
            _ => "axial",
        }
    }

    /// Signed distance of `p` from the plane along its axis.
    pub fn distance(&self, p: &Point<3>) -> f64 {
        p[self.axis] - self.at
    }

    /// The in-plane coordinates `(u, v)` of `p`.
    pub fn project(&self, p: &Point<3>) -> (f64, f64) {
        let (u, v) = self.in_plane();
        (p[u], p[v])
    }

    /// Where the edge from `a` (below the plane, distance `da < 0`) to `b` (at or above it,
    /// `db >= 0`) meets the plane; `b` itself when it lies on the plane.
    fn crossing(&self, a: &Point<3>, da: f64, b: &Point<3>, db: f64) -> Point<3> {
        // da < 0 <= db, so the denominator is negative and t lies in (0, 1].
        let t = da / (da - db);
        let mut p = a + (b - a) * t;
        p[self.axis] = self.at;
        p
    }

    /// The corners of `corners` below the plane and those at or above it (indices), or
    /// `None` when all lie on one side.
    fn split(&self, corners: &[Point<3>]) -> Option<(Vec<usize>, Vec<usize>)> {
        let (below, above): (Vec<usize>, Vec<usize>) =
            (0..corners.len()).partition(|&i| self.distance(&corners[i]) < 0.0);
        (!below.is_empty() && !above.is_empty()).then_some((below, above))
    }
}

/// The cut of one tetrahedron: a triangle or a convex quadrilateral on the plane, its corners
/// in order around it.
#[derive(Debug, Clone, PartialEq)]
pub struct CutPolygon {
    /// The mesh cell it comes from.
    pub cell: usize,
    /// Its corners, on the plane.
    pub points: Vec<Point<3>>,
}

/// The polygon where `plane` cuts the tetrahedron with corners `c`, if it does.
fn cut_tet(plane: &Plane, c: &[Point<3>; 4]) -> Option<Vec<Point<3>>> {
    let (below, above) = plane.split(c)?;
    let d: Vec<f64> = c.iter().map(|p| plane.distance(p)).collect();
    let x = |a: usize, b: usize| plane.crossing(&c[a], d[a], &c[b], d[b]);
    Some(match (below.as_slice(), above.as_slice()) {
        // One corner apart: a triangle on its three edges.
        (&[a], rest) => rest.iter().map(|&b| x(a, b)).collect(),
        (rest, &[b]) => rest.iter().map(|&a| x(a, b)).collect(),
        // Two and two: consecutive crossings share a corner, so they share a face.
        (&[a0, a1], &[b0, b1]) => vec![x(a0, b0), x(a0, b1), x(a1, b1), x(a1, b0)],
        _ => return None,
    })
}

/// The polygons where `plane` cuts the cells of a tetrahedral mesh, one per cut cell.
pub fn cut_mesh(mesh: &Mesh<3>, plane: Plane) -> Vec<CutPolygon> {
    (0..mesh.n_cells())
        .filter_map(|cell| {
            cut_tet(&plane, &mesh.cell_points(cell)).map(|points| CutPolygon { cell, points })
        })
        .collect()
}

/// The segments where `plane` cuts the triangles of a surface, one per cut triangle.
pub fn cut_surface(surface: &Surface<3>, plane: Plane) -> Vec<[Point<3>; 2]> {
    surface
        .facets
        .chunks_exact(3)
        .filter_map(|f| {
            let c = [0, 1, 2].map(|k| surface.points[f[k] as usize]);
            let (below, above) = plane.split(&c)?;
            let d = c.map(|p| plane.distance(&p));
            let x = |a: usize, b: usize| plane.crossing(&c[a], d[a], &c[b], d[b]);
            Some(match (below.as_slice(), above.as_slice()) {
                (&[a], &[b0, b1]) => [x(a, b0), x(a, b1)],
                (&[a0, a1], &[b]) => [x(a0, b), x(a1, b)],
                _ => return None,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The box `[0, 2] x [0, 3] x [0, 5]` as a grid of `n^3` vertices, six tetrahedra per
    /// sub-box, its interior vertices jittered (so cells are irregular).
    fn box_mesh(n: usize) -> Mesh<3> {
        let mut mesh = crate::warp::assembly::tests::jittered_cube(n, 0.25, 17);
        for p in &mut mesh.points {
            p.x *= 2.0;
            p.y *= 3.0;
            p.z *= 5.0;
        }
        mesh
    }

    /// The shoelace area of a polygon in the plane's coordinates.
    fn area(plane: &Plane, poly: &[Point<3>]) -> f64 {
        let q: Vec<(f64, f64)> = poly.iter().map(|p| plane.project(p)).collect();
        let s: f64 = (0..q.len())
            .map(|i| {
                let (a, b) = (q[i], q[(i + 1) % q.len()]);
                a.0 * b.1 - b.0 * a.1
            })
            .sum();
        0.5 * s.abs()
    }

    /// Barycentric coordinates of `p` in the tetrahedron `c`.
    fn barycentric(c: &[Point<3>; 4], p: &Point<3>) -> [f64; 4] {
        let m = nalgebra::Matrix3::from_columns(&[c[1] - c[0], c[2] - c[0], c[3] - c[0]]);
        let l = m.try_inverse().unwrap() * (p - c[0]);
        [1.0 - l.sum(), l.x, l.y, l.z]
    }

    #[test]
    fn cuts_of_a_box_tile_its_cross_section() {
        let mesh = box_mesh(5);
        let size = [2.0, 3.0, 5.0];
        // Planes between grid layers, through the interior vertices' layer (irregular), and
        // through a layer of boundary vertices lying exactly on the plane (faces in it).
        for axis in 0..3 {
            for at in [0.37, 0.5, 0.25, 0.75].map(|f| f * size[axis]) {
                let plane = Plane { axis, at };
                let polys = cut_mesh(&mesh, plane);
                assert!(!polys.is_empty());
                let total: f64 = polys.iter().map(|c| area(&plane, &c.points)).sum();
                let (u, v) = plane.in_plane();
                let exact = size[u] * size[v];
                assert!(
                    (total - exact).abs() < 1e-12 * exact,
                    "axis {axis} at {at}: {total} against {exact}"
                );
                for c in &polys {
                    assert!(c.points.len() == 3 || c.points.len() == 4);
                    let corners = mesh.cell_points(c.cell);
                    for p in &c.points {
                        assert_eq!(p[axis], at, "a corner off the plane");
                        let l = barycentric(&corners, p);
                        assert!(l.iter().all(|&w| w > -1e-12), "outside its cell: {l:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_plane_through_a_face_counts_it_once_and_a_missing_plane_cuts_nothing() {
        // The unit cube's six tetrahedra; z = 0 and z = 1 hold whole faces.
        let mesh = box_mesh(2);
        for at in [0.0, 5.0] {
            let plane = Plane { axis: 2, at };
            let total: f64 = cut_mesh(&mesh, plane)
                .iter()
                .map(|c| area(&plane, &c.points))
                .sum();
            // The bottom face is on the plane with every cell at or above it: not cut; the
            // top face has every cell below it: cut once, the whole 2 x 3 face.
            let expected = if at == 0.0 { 0.0 } else { 6.0 };
            assert!((total - expected).abs() < 1e-12, "z = {at}: {total}");
        }
        assert!(cut_mesh(&mesh, Plane { axis: 0, at: 9.0 }).is_empty());
    }

    #[test]
    fn a_surface_cut_is_the_outline_of_the_section() {
        // The box's boundary triangles cut at mid-height: the segments are the rectangle's
        // perimeter, every end on the plane and on the box's sides.
        let mesh = box_mesh(3);
        let surface = Surface::<3> {
            points: mesh.points.clone(),
            facets: mesh.boundary_facets(),
        };
        let plane = Plane { axis: 2, at: 1.7 };
        let segments = cut_surface(&surface, plane);
        let perimeter: f64 = segments.iter().map(|[a, b]| (b - a).norm()).sum();
        assert!((perimeter - 2.0 * (2.0 + 3.0)).abs() < 1e-12, "{perimeter}");
        for p in segments.iter().flatten() {
            assert_eq!(p.z, 1.7);
            let on_side = [p.x, 2.0 - p.x, p.y, 3.0 - p.y]
                .iter()
                .any(|d| d.abs() < 1e-12);
            assert!(on_side, "{p:?} is not on the box's sides");
        }
    }
}
