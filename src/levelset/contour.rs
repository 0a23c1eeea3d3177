//! Contours of a level set in world coordinates: marching squares in 2D (closed, ordered
//! polylines, outer boundaries counter-clockwise and holes clockwise) and marching tetrahedra in
//! 3D (a closed, consistently oriented triangle surface, counter-clockwise seen from outside).
//!
//! The inside is `phi < level` (ventrack's convention: `phi < 0` inside). The grid is closed by
//! a virtual ring of outside samples one voxel beyond its faces, so a region touching the image
//! border still gets a closed contour (crossing half a voxel beyond the last voxel). Crossings
//! are placed by linear interpolation along grid edges, kept at least 1/1000 of an edge away
//! from a grid point so that no two contour vertices coincide.

use super::grid::GridMap;
use super::LevelSetError;
use crate::geometry::{Dim, Point, Surface};
use crate::image::Volume;
use crate::Result;
use std::collections::HashMap;

/// Value of the grid extended by the outside ring: indices in `-1..=n`.
#[inline]
fn ext_value(phi: &Volume, level: f64, c: [isize; 3]) -> f64 {
    let mut cl = [0usize; 3];
    let mut outside = false;
    for a in 0..3 {
        let n = phi.dims[a] as isize;
        if c[a] < 0 || c[a] >= n {
            outside = true;
        }
        cl[a] = c[a].clamp(0, n - 1) as usize;
    }
    let v = phi.get(cl[0], cl[1], cl[2]) as f64;
    if outside {
        // Mirror the nearest voxel about the level: the crossing falls half way.
        level + (v - level).abs().max(1e-6)
    } else {
        v
    }
}

#[inline]
fn crossing(a: f64, b: f64, level: f64) -> f64 {
    ((level - a) / (b - a)).clamp(1e-3, 1.0 - 1e-3)
}

fn check_level(phi: &Volume, d: usize, level: f64) -> Result<()> {
    if (d == 2) != phi.is_2d() {
        return Err(LevelSetError::ContourDimension { d, dims: phi.dims }.into());
    }
    if !level.is_finite() {
        return Err(LevelSetError::LevelNotFinite.into());
    }
    if !phi.data.iter().any(|&v| (v as f64) < level) {
        return Err(LevelSetError::NoInside { level }.into());
    }
    Ok(())
}

/// The zero-level contour of a 2D level set (`phi < level` inside) as closed polylines in world
/// coordinates, each loop ordered, outer boundaries counter-clockwise and holes clockwise.
pub fn marching_squares(phi: &Volume, level: f64) -> Result<Surface<2>> {
    check_level(phi, 2, level)?;
    let map = GridMap::<2>::of(phi).ok_or(LevelSetError::DegenerateAxes { d: 2 })?;
    let (nx, ny) = (phi.dims[0] as isize, phi.dims[1] as isize);
    // Extended grid point (i, j) in -1..=n -> key.
    let ew = (nx + 2) as usize;
    let key = |i: isize, j: isize, axis: usize| -> usize {
        (((j + 1) as usize * ew + (i + 1) as usize) << 1) | axis
    };
    let mut vert_of: HashMap<usize, u32> = HashMap::new();
    let mut points: Vec<Point<2>> = Vec::new();
    let mut facets: Vec<u32> = Vec::new();
    // Values of the extended grid, row by row.
    let val = |i: isize, j: isize| ext_value(phi, level, [i, j, 0]);
    for j in -1..ny {
        for i in -1..nx {
            let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let v = c.map(|(a, b)| val(a, b));
            let ins = v.map(|x| x < level);
            if ins.iter().all(|&b| b) || ins.iter().all(|&b| !b) {
                continue;
            }
            // Crossings on the cell edges in counter-clockwise order: (edge, is_exit).
            let mut xs: Vec<(usize, bool)> = Vec::with_capacity(4);
            for e in 0..4 {
                let (p, q) = (e, (e + 1) % 4);
                if ins[p] != ins[q] {
                    xs.push((e, ins[p]));
                }
            }
            let center_inside = v.iter().sum::<f64>() / 4.0 < level;
            let m = xs.len();
            let mut vid = |e: usize| -> u32 {
                // Edge e joins corner e and corner e+1; key it by its lower grid point and axis.
                let (p, q) = (e, (e + 1) % 4);
                let ((pi, pj), (qi, qj)) = (c[p], c[q]);
                let (lo, axis) = if pj == qj {
                    ((pi.min(qi), pj), 0)
                } else {
                    ((pi, pj.min(qj)), 1)
                };
                let k = key(lo.0, lo.1, axis);
                *vert_of.entry(k).or_insert_with(|| {
                    let t = crossing(v[p], v[q], level);
                    let a = Point::<2>::new(pi as f64, pj as f64);
                    let b = Point::<2>::new(qi as f64, qj as f64);
                    points.push(map.world(&(a + (b - a) * t)));
                    (points.len() - 1) as u32
                })
            };
            for s in 0..m {
                if !xs[s].1 {
                    continue;
                }
                // Pair the exit with the next entry (centre inside: the inside regions join) or
                // the previous entry (centre outside).
                let partner = if center_inside {
                    (1..m).map(|o| (s + o) % m).find(|&t| !xs[t].1)
                } else {
                    (1..m).map(|o| (s + m - o) % m).find(|&t| !xs[t].1)
                };
                // Invariant: crossings alternate exit/entry around a cell, so an entry exists.
                let t = partner.expect("an exit crossing always has an entry crossing");
                let (a, b) = (vid(xs[s].0), vid(xs[t].0));
                facets.extend([a, b]);
            }
        }
    }
    if map.is_mirrored() {
        for f in facets.chunks_exact_mut(2) {
            f.swap(0, 1);
        }
    }
    let raw = Surface::new(points, facets)?;
    let loops = raw.loops().ok_or(LevelSetError::OpenContour)?;
    let loops: Vec<Vec<Point<2>>> = loops
        .iter()
        .map(|l| l.iter().map(|&i| raw.points[i as usize]).collect())
        .collect();
    Ok(Surface::from_loops(&loops)?)
}

/// The zero-level surface of a 3D level set (`phi < level` inside) as a closed triangle surface in
/// world coordinates, every triangle counter-clockwise seen from outside. Each voxel cube is cut
/// into six tetrahedra around its main diagonal (Kuhn/Freudenthal), which match across faces, so
/// the surface is closed and has no ambiguous cases.
pub fn marching_tetrahedra(phi: &Volume, level: f64) -> Result<Surface<3>> {
    check_level(phi, 3, level)?;
    let map = GridMap::<3>::of(phi).ok_or(LevelSetError::DegenerateAxes { d: 3 })?;
    let [nx, ny, nz] = phi.dims.map(|n| n as isize);
    const PERMS: [[usize; 3]; 6] = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut out = TetSurface {
        map,
        level,
        ew: (nx + 2) as usize,
        eh: (ny + 2) as usize,
        vert_of: HashMap::new(),
        points: Vec::new(),
        facets: Vec::new(),
    };
    for k in -1..nz {
        for j in -1..ny {
            for i in -1..nx {
                let base = [i, j, k];
                let cv: [f64; 8] = std::array::from_fn(|b| ext_value(phi, level, corner(base, b)));
                let n_in = cv.iter().filter(|&&x| x < level).count();
                if n_in == 0 || n_in == 8 {
                    continue;
                }
                for perm in PERMS {
                    let b1 = 1usize << perm[0];
                    let b2 = b1 | (1 << perm[1]);
                    let tet = [0usize, b1, b2, 7];
                    out.add_tet(base, tet, tet.map(|b| cv[b]));
                }
            }
        }
    }
    Ok(Surface::new(out.points, out.facets)?)
}

/// Corner `bits` (bit `a` set: one step along axis `a`) of the voxel cube at `base`.
fn corner(base: [isize; 3], bits: usize) -> [isize; 3] {
    [
        base[0] + (bits & 1) as isize,
        base[1] + ((bits >> 1) & 1) as isize,
        base[2] + ((bits >> 2) & 1) as isize,
    ]
}

/// The surface of [`marching_tetrahedra`] as it is built: the crossings found so far (one per
/// grid edge, shared by the tetrahedra around it) and the triangles.
struct TetSurface {
    map: GridMap<3>,
    level: f64,
    /// Width and height of the extended grid (`-1..=n` per axis).
    ew: usize,
    eh: usize,
    vert_of: HashMap<usize, u32>,
    points: Vec<Point<3>>,
    facets: Vec<u32>,
}

impl TetSurface {
    /// The key of an extended grid point.
    fn gkey(&self, c: [isize; 3]) -> usize {
        ((c[2] + 1) as usize * self.eh + (c[1] + 1) as usize) * self.ew + (c[0] + 1) as usize
    }

    /// The crossing on the edge from tetrahedron vertex `p` to `q` (values `tv`), added the
    /// first time it is asked for.
    fn vertex(
        &mut self,
        base: [isize; 3],
        tet: [usize; 4],
        tv: [f64; 4],
        p: usize,
        q: usize,
    ) -> u32 {
        // Tet vertices are nested bit sets: the edge runs from the smaller set.
        let (lo, hi) = if tet[p] & tet[q] == tet[p] {
            (p, q)
        } else {
            (q, p)
        };
        let off = tet[hi] & !tet[lo];
        let key = self.gkey(corner(base, tet[lo])) * 8 + off;
        let (map, level, points) = (&self.map, self.level, &mut self.points);
        *self.vert_of.entry(key).or_insert_with(|| {
            let t = crossing(tv[lo], tv[hi], level);
            let a = corner(base, tet[lo]).map(|x| x as f64);
            let b = corner(base, tet[hi]).map(|x| x as f64);
            let a = Point::<3>::from(a);
            let b = Point::<3>::from(b);
            points.push(map.world(&(a + (b - a) * t)));
            (points.len() - 1) as u32
        })
    }

    /// The triangles of tetrahedron `tet` (corner bit sets of the cube at `base`, values `tv`).
    fn add_tet(&mut self, base: [isize; 3], tet: [usize; 4], tv: [f64; 4]) {
        let level = self.level;
        let inside: Vec<usize> = (0..4).filter(|&q| tv[q] < level).collect();
        let outside: Vec<usize> = (0..4).filter(|&q| tv[q] >= level).collect();
        if inside.is_empty() || outside.is_empty() {
            return;
        }
        let mut vid = |p: usize, q: usize| self.vertex(base, tet, tv, p, q);
        let tris: Vec<[u32; 3]> = match (inside.len(), outside.len()) {
            (1, 3) => {
                let a = inside[0];
                vec![[vid(a, outside[0]), vid(a, outside[1]), vid(a, outside[2])]]
            }
            (3, 1) => {
                let a = outside[0];
                vec![[vid(inside[0], a), vid(inside[1], a), vid(inside[2], a)]]
            }
            _ => {
                let (a, b) = (inside[0], inside[1]);
                let (c, d) = (outside[0], outside[1]);
                let (ac, ad, bd, bc) = (vid(a, c), vid(a, d), vid(b, d), vid(b, c));
                vec![[ac, ad, bd], [ac, bd, bc]]
            }
        };
        // Orient each triangle so its normal points from the inside corners to the outside
        // ones (the crossings lie on the plane of the linear interpolant).
        let cen = |set: &[usize]| -> Point<3> {
            let mut s = Point::<3>::zeros();
            for &q in set {
                s += Point::<3>::from(corner(base, tet[q]).map(|x| x as f64));
            }
            self.map.world(&(s / set.len() as f64))
        };
        let dir = cen(&outside) - cen(&inside);
        for mut t in tris {
            let (p0, p1, p2) = (
                self.points[t[0] as usize],
                self.points[t[1] as usize],
                self.points[t[2] as usize],
            );
            if (p1 - p0).cross(&(p2 - p0)).dot(&dir) < 0.0 {
                t.swap(1, 2);
            }
            self.facets.extend(t);
        }
    }
}

/// Contour extraction in dimension `D`: [`marching_squares`] for 2, [`marching_tetrahedra`] for
/// 3, so generic code can ask for "the boundary" once.
pub trait Contour<const D: usize> {
    /// The `level` contour of `phi` (inside `phi < level`).
    fn contour(phi: &Volume, level: f64) -> Result<Surface<D>>;
}

impl Contour<2> for Dim<2> {
    fn contour(phi: &Volume, level: f64) -> Result<Surface<2>> {
        marching_squares(phi, level)
    }
}

impl Contour<3> for Dim<3> {
    fn contour(phi: &Volume, level: f64) -> Result<Surface<3>> {
        marching_tetrahedra(phi, level)
    }
}

/// The `level` contour of `phi` in dimension `D` (see [`Contour`]).
pub fn contour<const D: usize>(phi: &Volume, level: f64) -> Result<Surface<D>>
where
    Dim<D>: Contour<D>,
{
    <Dim<D> as Contour<D>>::contour(phi, level)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball(dims: [usize; 3], c: [f64; 3], r: f64, hole: Option<f64>) -> Volume {
        let mut v = Volume::filled(dims, 0.0);
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let d = ((i as f64 - c[0]).powi(2)
                        + (j as f64 - c[1]).powi(2)
                        + if dims[2] > 1 {
                            (k as f64 - c[2]).powi(2)
                        } else {
                            0.0
                        })
                    .sqrt();
                    let mut s = d - r;
                    if let Some(h) = hole {
                        s = s.max(h - d);
                    }
                    let idx = v.index(i, j, k);
                    v.data[idx] = s as f32;
                }
            }
        }
        v
    }

    #[test]
    fn circle_with_hole_is_ccw_outer_cw_hole_and_accurate() {
        let phi = ball([40, 40, 1], [19.3, 20.1, 0.0], 12.0, Some(5.0));
        let s = marching_squares(&phi, 0.0).unwrap();
        assert!(s.is_closed_and_oriented());
        let loops = s.loops().unwrap();
        assert_eq!(loops.len(), 2);
        let mut areas: Vec<f64> = loops
            .iter()
            .map(|l| {
                let n = l.len();
                (0..n)
                    .map(|q| {
                        let (a, b) = (s.points[l[q] as usize], s.points[l[(q + 1) % n] as usize]);
                        0.5 * (a[0] * b[1] - b[0] * a[1])
                    })
                    .sum::<f64>()
            })
            .collect();
        areas.sort_by(f64::total_cmp);
        // Hole clockwise (negative), outer counter-clockwise (positive).
        assert!(
            (areas[0] + std::f64::consts::PI * 25.0).abs() < 1.5,
            "{areas:?}"
        );
        assert!(
            (areas[1] - std::f64::consts::PI * 144.0).abs() < 3.0,
            "{areas:?}"
        );
        for p in &s.points {
            let d = ((p[0] - 19.3).powi(2) + (p[1] - 20.1).powi(2)).sqrt();
            assert!((d - 12.0).abs() < 0.05 || (d - 5.0).abs() < 0.05, "{d}");
        }
    }

    #[test]
    fn world_coordinates_and_mirrored_axis_keep_ccw() {
        let mut phi = ball([30, 30, 1], [14.5, 14.5, 0.0], 8.0, None);
        phi.spacing = [0.5, 0.5, 1.0];
        phi.origin = [10.0, -3.0, 0.0];
        phi.direction[(1, 1)] = -1.0;
        let s = marching_squares(&phi, 0.0).unwrap();
        let area = s.enclosed_measure();
        assert!((area - std::f64::consts::PI * 16.0).abs() < 0.5, "{area}");
        for p in &s.points {
            let d = ((p[0] - 17.25).powi(2) + (p[1] + 10.25).powi(2)).sqrt();
            assert!((d - 4.0).abs() < 0.03, "{d}");
        }
    }

    #[test]
    fn region_touching_border_is_closed() {
        let mut phi = Volume::filled([6, 5, 1], 1.0);
        for j in 0..3 {
            for i in 0..4 {
                let idx = phi.index(i, j, 0);
                phi.data[idx] = -1.0;
            }
        }
        let s = marching_squares(&phi, 0.0).unwrap();
        assert!(s.is_closed_and_oriented());
        // A 4 x 3 block of voxels, closed half a voxel beyond its outer voxel centres: 4 x 3
        // less the four corners marching squares cuts (1/8 each).
        assert!(
            (s.enclosed_measure() - 11.5).abs() < 1e-9,
            "{}",
            s.enclosed_measure()
        );
    }

    #[test]
    fn saddle_cells_give_simple_loops() {
        // A checkerboard of two diagonal voxels: both centre rules must give closed loops.
        for c in [-0.1f32, 0.1] {
            let mut phi = Volume::filled([4, 4, 1], 1.0);
            for (i, j) in [(1, 1), (2, 2)] {
                let idx = phi.index(i, j, 0);
                phi.data[idx] = -1.0;
            }
            let idx = phi.index(1, 2, 0);
            phi.data[idx] = c;
            let s = marching_squares(&phi, 0.0).unwrap();
            assert!(s.is_closed_and_oriented());
            assert!(s.enclosed_measure() > 0.0);
        }
    }

    #[test]
    fn sphere_surface_closed_oriented_accurate() {
        let phi = ball([24, 22, 20], [11.2, 10.4, 9.7], 7.0, Some(3.0));
        let s = marching_tetrahedra(&phi, 0.0).unwrap();
        assert!(s.is_closed_and_oriented());
        assert_eq!(s.components().1, 2);
        let exact = 4.0 / 3.0 * std::f64::consts::PI * (343.0 - 27.0);
        let v = s.enclosed_measure();
        assert!((v - exact).abs() / exact < 0.03, "{v} vs {exact}");
        for p in &s.points {
            let d = ((p[0] - 11.2).powi(2) + (p[1] - 10.4).powi(2) + (p[2] - 9.7).powi(2)).sqrt();
            assert!((d - 7.0).abs() < 0.1 || (d - 3.0).abs() < 0.2, "{d}");
        }
    }

    #[test]
    fn no_inside_is_an_error() {
        let phi = Volume::filled([5, 5, 1], 1.0);
        assert!(matches!(
            marching_squares(&phi, 0.0),
            Err(crate::Error::LevelSet(LevelSetError::NoInside { .. }))
        ));
        assert!(marching_tetrahedra(&phi, 0.0).is_err());
    }
}
