//! The measure the mesh encloses. A mesh's boundary facets are chords of the level set their
//! vertices lie on, so across a convex wall they cut inside it: the ventricles of the
//! synthetic cohort, one to three voxels thick at 2 mm, lose 1.3-2.5% of their volume to the
//! chords of a one-voxel lattice. With `[boundary] level = "measure"` the ventricle walls are
//! then moved out along their normals, all by one distance of a few hundredths of a voxel, so
//! that the mesh itself, and not only its level set, encloses the segmented area or volume.

use super::measures::{component_measures, measures_by_label, outward_vertex_normals};
use crate::geometry::{Dim, Dimension, Mesh, Point, Surface};

/// Secant iterations on the distance at most: the enclosed measure is nearly linear in it
/// (a few suffice for the pipeline's hundredths of a voxel).
const ITERATIONS: usize = 30;

/// Relative error of the enclosed measure at which the iterations stop.
const TOLERANCE: f64 = 1e-12;

/// Halvings of the distance tried when the full one would invert a cell.
const HALVINGS: usize = 4;

/// Ventricle walls moved out along their normals by one distance.
#[derive(Debug, Clone)]
pub struct Enclosing<const D: usize> {
    /// Every point of the surface; only the ventricle walls' moved.
    pub points: Vec<Point<D>>,
    /// The distance the walls moved, positive outward (out of the ventricles).
    pub distance: f64,
    /// The ventricles' total measure before and after.
    pub measure: [f64; 2],
}

/// The total measure of the ventricles (the components enclosing a negative measure) of the
/// surface with facets `facets` and points `points`.
fn ventricle_total<const D: usize>(points: &[Point<D>], facets: &[u32], label: &[u32]) -> f64
where
    Dim<D>: Dimension<D>,
{
    let n = label.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
    let m = measures_by_label(points, facets, label, n);
    m.iter().filter(|&&x| x < 0.0).map(|x| -x).sum()
}

/// The ventricle walls of `s` moved along their outward vertex normals by the one distance
/// (at most `limit` either way) at which the ventricles enclose `target` in all; the outline
/// stays. `None` when `s` has no ventricle wall.
pub fn walls_enclosing<const D: usize>(
    s: &Surface<D>,
    target: f64,
    limit: f64,
) -> Option<Enclosing<D>>
where
    Dim<D>: Dimension<D>,
{
    let (label, _) = s.components();
    let signed = component_measures(s);
    let mut wall = vec![false; s.points.len()];
    for (f, &c) in s.facets.chunks_exact(D).zip(&label) {
        if signed[c as usize] < 0.0 {
            f.iter().for_each(|&v| wall[v as usize] = true);
        }
    }
    if !wall.contains(&true) {
        return None;
    }
    let normals = outward_vertex_normals(s);
    let moved = |d: f64| -> Vec<Point<D>> {
        (s.points.iter().zip(&normals).zip(&wall))
            .map(|((p, n), &w)| if w { p + n * d } else { *p })
            .collect()
    };
    let total = |d: f64| ventricle_total(&moved(d), &s.facets, &label);
    let before = total(0.0);
    // Secant from 0 and a probe of a hundredth of the limit.
    let (mut d0, mut m0) = (0.0, before);
    let mut d1 = 0.01 * limit;
    let mut m1 = total(d1);
    for _ in 0..ITERATIONS {
        if m1 == m0 || (m1 - target).abs() <= TOLERANCE * target.abs() {
            break;
        }
        let d2 = (d1 + (target - m1) * (d1 - d0) / (m1 - m0)).clamp(-limit, limit);
        (d0, m0) = (d1, m1);
        d1 = d2;
        m1 = total(d1);
    }
    Some(Enclosing {
        points: moved(d1),
        distance: d1,
        measure: [before, m1],
    })
}

/// Moves the ventricle walls of `mesh` (boundary `surface`, mesh vertex `vertex_of` of every
/// surface point) out so that the mesh encloses `target` ([`walls_enclosing`], at most `limit`
/// either way), halving the distance while it would invert a cell. Returns what moved, or
/// `None` (nothing changed) without a ventricle wall or when every halving still inverts.
pub fn enclose<const D: usize>(
    mesh: &mut Mesh<D>,
    surface: &mut Surface<D>,
    vertex_of: &[u32],
    target: f64,
    limit: f64,
) -> Option<Enclosing<D>>
where
    Dim<D>: Dimension<D>,
{
    let mut e = walls_enclosing(surface, target, limit)?;
    let start: Vec<Point<D>> = surface.points.clone();
    for _ in 0..=HALVINGS {
        let mut trial = mesh.points.clone();
        for (&v, p) in vertex_of.iter().zip(&e.points) {
            trial[v as usize] = *p;
        }
        let ok = (0..mesh.n_cells()).all(|c| !crate::geometry::is_inverted(&trial, mesh.cell(c)));
        if ok {
            mesh.points = trial;
            surface.points.clone_from(&e.points);
            return Some(e);
        }
        // Half the distance: the points halfway to their start.
        for (p, q) in e.points.iter_mut().zip(&start) {
            *p = q + (*p - q) * 0.5;
        }
        e.distance *= 0.5;
        let (label, _) = surface.components();
        e.measure[1] = ventricle_total(&e.points, &surface.facets, &label);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square outline of half-width 10 around a square ventricle of half-diagonal `r` (its
    /// corners on the axes), the ventricle clockwise (a hole).
    fn squares(r: f64) -> Surface<2> {
        let outline = [[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]];
        let hole = [[r, 0.0], [0.0, -r], [-r, 0.0], [0.0, r]];
        let points = (outline.iter().chain(&hole))
            .map(|p| Point::<2>::new(p[0], p[1]))
            .collect();
        Surface {
            points,
            facets: vec![0, 1, 1, 2, 2, 3, 3, 0, 4, 5, 5, 6, 6, 7, 7, 4],
        }
    }

    /// An octahedron of vertex radius `r` around the origin, outward or reversed (a hole).
    fn octahedron(r: f64, hole: bool, offset: u32) -> (Vec<Point<3>>, Vec<u32>) {
        let p = [
            [r, 0.0, 0.0],
            [-r, 0.0, 0.0],
            [0.0, r, 0.0],
            [0.0, -r, 0.0],
            [0.0, 0.0, r],
            [0.0, 0.0, -r],
        ];
        let faces = [
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        let points = p
            .iter()
            .map(|q| Point::<3>::new(q[0], q[1], q[2]))
            .collect();
        let facets = (faces.iter())
            .flat_map(|f| {
                let f = if hole { [f[0], f[2], f[1]] } else { *f };
                f.map(|v| v + offset)
            })
            .collect();
        (points, facets)
    }

    #[test]
    fn a_square_hole_grows_to_the_target_area_and_the_outline_stays() {
        // The corners' normals are the diagonals: the square of half-diagonal r + d has area
        // 2 (r + d)^2, so area 50 takes d = 5 - 3 = 2 from r = 3.
        let s = squares(3.0);
        let e = walls_enclosing(&s, 50.0, 4.0).unwrap();
        assert!((e.distance - 2.0).abs() < 1e-9, "{}", e.distance);
        assert!((e.measure[0] - 18.0).abs() < 1e-12);
        assert!((e.measure[1] - 50.0).abs() < 1e-9);
        assert_eq!(&e.points[..4], &s.points[..4]);
        // A smaller target moves the walls in.
        let e = walls_enclosing(&s, 8.0, 4.0).unwrap();
        assert!((e.distance + 1.0).abs() < 1e-9, "{}", e.distance);
    }

    #[test]
    fn an_octahedral_hole_reaches_the_target_volume_along_its_axes() {
        // Volume 4/3 (r + d)^3: from r = 1 to volume 2 takes d = 1.5^(1/3) - 1.
        let (mut points, mut facets) = octahedron(10.0, false, 0);
        let (p, f) = octahedron(1.0, true, 6);
        points.extend(p);
        facets.extend(f);
        let s = Surface { points, facets };
        let e = walls_enclosing(&s, 2.0, 0.5).unwrap();
        assert!(
            (e.distance - (1.5f64.cbrt() - 1.0)).abs() < 1e-9,
            "{}",
            e.distance
        );
        assert!((e.measure[1] - 2.0).abs() < 1e-9);
        assert_eq!(&e.points[..6], &s.points[..6]);
    }

    #[test]
    fn a_move_that_would_invert_a_cell_is_halved_until_none_is() {
        // Four triangles on the outline's sides, four at its corners. Area 450 would take the
        // hole's corners 15 out, past the outline's sides at 10; half of it (9) inverts none.
        let mut s = squares(3.0);
        let cells = vec![
            0, 1, 5, 1, 2, 4, 2, 3, 7, 3, 0, 6, 1, 4, 5, 2, 7, 4, 3, 6, 7, 0, 5, 6,
        ];
        let mut mesh = Mesh::new(s.points.clone(), cells, None, true).unwrap();
        let vertex_of: Vec<u32> = (0..8).collect();
        let e = enclose(&mut mesh, &mut s, &vertex_of, 450.0, 20.0).unwrap();
        assert!((e.distance - 6.0).abs() < 1e-9, "{}", e.distance);
        assert!((e.measure[1] - 162.0).abs() < 1e-9);
        assert!((0..mesh.n_cells()).all(|c| !mesh.is_inverted(c)));
        assert_eq!(mesh.points, s.points);
        assert!((mesh.points[4] - Point::<2>::new(9.0, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn the_distance_stays_within_the_limit_and_an_outline_alone_is_left_alone() {
        let e = walls_enclosing(&squares(3.0), 1e6, 0.5).unwrap();
        assert_eq!(e.distance, 0.5);
        let (points, facets) = octahedron(1.0, false, 0);
        assert!(walls_enclosing(&Surface { points, facets }, 2.0, 0.5).is_none());
    }
}
