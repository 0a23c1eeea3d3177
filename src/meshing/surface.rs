//! A closed triangle surface turned into a grid level set, so that meshing from an OBJ or VTP
//! surface goes through the same path as meshing from an image (issue: meshing from a closed
//! surface).
//!
//! Inside/outside is decided by the even-odd rule along grid lines parallel to x: a voxel is
//! inside when the line from `-inf` to it crosses the surface an odd number of times. The
//! crossing test is exact in its combinatorics: each edge's side test is evaluated in one
//! canonical order (so the two triangles sharing an edge see exactly opposite values) and ties
//! are broken by simulation of simplicity (the line is moved by `(eps, eps^2)` in (y, z)), so a
//! line through an edge or a vertex is counted once. The even-odd rule needs no orientation and
//! handles nested shells (a cavity) whichever way they are oriented.
//!
//! Values are the exact distance to the triangles within `band` of the surface, and the grid
//! Euclidean distance transform of the inside set beyond it (never below `band`, so the field
//! stays monotone across the band's edge).

use super::intersect::self_intersections;
use super::{MeshingError, OpenEdges};
use crate::geometry::{Point, Surface};
use crate::image::Volume;
use crate::Result;
use rayon::prelude::*;

/// The most voxels [`surface_level_set`] allocates (256 MB of `f32`).
pub const MAX_SURFACE_GRID_VOXELS: usize = 64 << 20;

/// Whether every undirected edge of the triangle surface is shared by exactly two triangles:
/// the surface is closed (watertight), whatever its orientation.
pub fn is_closed(s: &Surface<3>) -> bool {
    let u = edge_use(s);
    u.open == 0 && u.many == 0
}

/// How the edges of a triangle surface are shared: `open` edges of one triangle, `many` of
/// more than two, and the first of each (its vertices, a triangle holding it, and for `many`
/// the number of triangles), in the order of the sorted edges.
struct EdgeUse {
    open: usize,
    many: usize,
    first_open: Option<(u32, u32, u32)>,
    first_many: Option<((u32, u32, u32), usize)>,
}

fn edge_use(s: &Surface<3>) -> EdgeUse {
    let mut e: Vec<(u32, u32, u32)> = s
        .facets
        .chunks_exact(3)
        .enumerate()
        .flat_map(|(t, f)| {
            (0..3).map(move |k| {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                (a.min(b), a.max(b), t as u32)
            })
        })
        .collect();
    e.sort_unstable();
    let mut u = EdgeUse {
        open: 0,
        many: 0,
        first_open: None,
        first_many: None,
    };
    for run in e.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
        match run.len() {
            2 => {}
            1 => {
                u.open += 1;
                u.first_open = u.first_open.or(Some(run[0]));
            }
            _ => {
                u.many += 1;
                u.first_many = u.first_many.or(Some((run[0], run.len())));
            }
        }
    }
    u
}

/// Checks that a triangle surface bounds a domain: it is closed (every edge is shared by exactly
/// two triangles, see [`is_closed`]) and does not intersect itself (see
/// [`self_intersections`]). Errors (bad input) say how many edges are open or shared by more
/// than two triangles and name one with its triangle, or name one pair of intersecting
/// triangles and a point where they meet; triangles are counted from 0 in the surface's
/// order (the file's).
pub fn check_surface(s: &Surface<3>) -> Result<()> {
    if s.n_facets() < 4 {
        return Err(MeshingError::TooFewTriangles {
            triangles: s.n_facets(),
        }
        .into());
    }
    let EdgeUse {
        open,
        many,
        first_open,
        first_many,
    } = edge_use(s);
    let pt = |v: u32| xyz(&s.points[v as usize]);
    if first_open.is_some() || first_many.is_some() {
        return Err(MeshingError::SurfaceNotClosed(Box::new(OpenEdges {
            open,
            open_edge: first_open.map(|(a, b, t)| (pt(a), pt(b), t as usize)),
            many,
            many_edge: first_many.map(|((a, b, t), k)| (pt(a), pt(b), t as usize, k - 1)),
        }))
        .into());
    }
    let r = self_intersections(s);
    if let Some(c) = r.first {
        return Err(MeshingError::SelfIntersecting {
            a: c.a,
            b: c.b,
            at: xyz(&c.point),
            pairs: r.pairs,
        }
        .into());
    }
    Ok(())
}

/// A point's coordinates, for a message.
fn xyz(p: &Point<3>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// The signed distance of a closed triangle surface (negative inside) on a grid of voxel size
/// `h` covering the surface's box plus `pad` (at least 1) voxels each side, exact within `band` (world units)
/// of the surface. Errors (bad input): a non-positive `h` or
/// `band`, a grid larger than [`MAX_SURFACE_GRID_VOXELS`], or a line that crosses the surface
/// an odd number of times (the surface is not watertight at that place); and every error of
/// [`check_surface`] (not closed, self-intersecting).
pub fn surface_level_set(s: &Surface<3>, h: f64, band: f64, pad: usize) -> Result<Volume> {
    let pad = pad.max(1);
    if !(h > 0.0 && h.is_finite() && band > 0.0 && band.is_finite()) {
        return Err(MeshingError::SurfaceGridParameters { h, band }.into());
    }
    check_surface(s)?;
    let (mut lo, mut hi) = (s.points[0], s.points[0]);
    for p in &s.points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let mut dims = [0usize; 3];
    let mut origin = [0.0; 3];
    for a in 0..3 {
        let n = ((hi[a] - lo[a]) / h).ceil() as usize + 1 + 2 * pad;
        dims[a] = n.max(2);
        // Centre the grid on the box.
        origin[a] = 0.5 * (lo[a] + hi[a]) - 0.5 * (dims[a] - 1) as f64 * h;
    }
    let total = dims.iter().try_fold(1usize, |acc, &n| acc.checked_mul(n));
    if total.is_none_or(|t| t > MAX_SURFACE_GRID_VOXELS) {
        return Err(MeshingError::SurfaceGridTooLarge { dims, h }.into());
    }
    let [nx, ny, nz] = dims;
    let tri = |f: usize| -> [Point<3>; 3] {
        let t = s.facet(f);
        [
            s.points[t[0] as usize],
            s.points[t[1] as usize],
            s.points[t[2] as usize],
        ]
    };
    let coord = |a: usize, i: usize| origin[a] + i as f64 * h;

    // Crossings of the x lines: (line j + ny k, x), per triangle, then sorted.
    let mut cross: Vec<(u32, f64)> = (0..s.n_facets())
        .into_par_iter()
        .flat_map_iter(|f| {
            let t = tri(f);
            let idx = |v: f64, a: usize| (v - origin[a]) / h;
            let (ylo, yhi) = min_max(t.map(|p| idx(p.y, 1)));
            let (zlo, zhi) = min_max(t.map(|p| idx(p.z, 2)));
            // One line more on each side: the index of a vertex lying exactly on a line may
            // round either way, and the perturbed test below decides such lines, not the box.
            let (j0, j1) = (
                (ylo.floor() - 1.0).max(0.0) as usize,
                (yhi.ceil() + 1.0).min((ny - 1) as f64),
            );
            let (k0, k1) = (
                (zlo.floor() - 1.0).max(0.0) as usize,
                (zhi.ceil() + 1.0).min((nz - 1) as f64),
            );
            let mut out = Vec::new();
            if j1 < 0.0 || k1 < 0.0 {
                return out.into_iter();
            }
            let (j1, k1) = (j1 as usize, k1 as usize);
            let q = t.map(|p| [p.y, p.z]);
            for k in k0..=k1 {
                for j in j0..=j1 {
                    let p = [coord(1, j), coord(2, k)];
                    let e = [
                        side(q[1], q[2], p),
                        side(q[2], q[0], p),
                        side(q[0], q[1], p),
                    ];
                    let same = (e[0].1 == e[1].1) && (e[1].1 == e[2].1);
                    let sum = e[0].0 + e[1].0 + e[2].0;
                    if !same || sum == 0.0 {
                        continue;
                    }
                    // Barycentric weights from the sub-triangle areas.
                    let x = (e[0].0 * t[0].x + e[1].0 * t[1].x + e[2].0 * t[2].x) / sum;
                    out.push(((j + ny * k) as u32, x));
                }
            }
            out.into_iter()
        })
        .collect();
    cross.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));

    let mut inside = vec![false; nx * ny * nz];
    let mut c = 0;
    while c < cross.len() {
        let line = cross[c].0 as usize;
        let mut e = c;
        while e < cross.len() && cross[e].0 as usize == line {
            e += 1;
        }
        let xs = &cross[c..e];
        if xs.len() % 2 == 1 {
            let (j, k) = (line % ny, line / ny);
            return Err(MeshingError::NotWatertight {
                y: coord(1, j),
                z: coord(2, k),
                crossings: xs.len(),
            }
            .into());
        }
        let row = &mut inside[line * nx..(line + 1) * nx];
        let mut q = 0;
        for (i, r) in row.iter_mut().enumerate() {
            let x = coord(0, i);
            while q < xs.len() && xs[q].1 < x {
                q += 1;
            }
            *r = q % 2 == 1;
        }
        c = e;
    }

    // Exact squared distances within the band, triangle by triangle (z slabs in parallel).
    let nb = (band / h).ceil() as isize;
    let boxes: Vec<[[usize; 2]; 3]> = (0..s.n_facets())
        .map(|f| {
            let t = tri(f);
            let mut b = [[0usize; 2]; 3];
            for (a, ba) in b.iter_mut().enumerate() {
                let (l, u) = min_max(t.map(|p| (p[a] - origin[a]) / h));
                let l = (l.floor() as isize - nb).max(0) as usize;
                let u = ((u.ceil() as isize + nb).max(0) as usize).min(dims[a] - 1);
                *ba = [l, u];
            }
            b
        })
        .collect();
    let mut d2 = vec![f32::INFINITY; nx * ny * nz];
    let band2 = band * band;
    d2.par_chunks_mut(nx * ny)
        .enumerate()
        .for_each(|(k, slab)| {
            for (f, b) in boxes.iter().enumerate() {
                if k < b[2][0] || k > b[2][1] {
                    continue;
                }
                let t = tri(f);
                let z = coord(2, k);
                for j in b[1][0]..=b[1][1] {
                    let y = coord(1, j);
                    for i in b[0][0]..=b[0][1] {
                        let p = Point::<3>::new(coord(0, i), y, z);
                        let d = (closest_on_triangle(&p, &t) - p).norm_squared();
                        let cell = &mut slab[i + nx * j];
                        if d <= band2 && (d as f32) < *cell {
                            *cell = d as f32;
                        }
                    }
                }
            }
        });

    let mut vol = Volume::filled(dims, 0.0);
    vol.spacing = [h; 3];
    vol.origin = origin;
    let far =
        crate::levelset::signed_distance_of(&inside, &vol).ok_or(MeshingError::EnclosesNoVoxel)?;
    let bandf = band as f32;
    for (((v, &d), &ins), &fv) in vol.data.iter_mut().zip(&d2).zip(&inside).zip(&far.data) {
        let mag = if d.is_finite() {
            d.sqrt()
        } else {
            fv.abs().max(bandf)
        };
        *v = if ins { -mag } else { mag };
    }
    Ok(vol)
}

fn min_max(v: [f64; 3]) -> (f64, f64) {
    (v[0].min(v[1]).min(v[2]), v[0].max(v[1]).max(v[2]))
}

/// The side of 2D point `p` relative to the directed edge `a -> b`: the (doubled) signed area
/// of `(a, b, p)` and its sign after simulation of simplicity (`p` moved by `(eps, eps^2)`),
/// `true` for positive. The area is evaluated from the lexicographically smaller endpoint, so
/// `side(b, a, p)` is exactly `side(a, b, p)` negated.
fn side(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> (f64, bool) {
    let flip = (b[0], b[1]) < (a[0], a[1]);
    let (a, b) = if flip { (b, a) } else { (a, b) };
    let u = [b[0] - a[0], b[1] - a[1]];
    let e = u[0] * (p[1] - a[1]) - u[1] * (p[0] - a[0]);
    // d/d eps of e is -u[1], the eps^2 term u[0] (> 0 when u[1] == 0, as a < b); a zero-length
    // edge (u = 0) gives `false` from both triangles, so the pair is skipped consistently.
    let pos = if e != 0.0 {
        e > 0.0
    } else if u[1] != 0.0 {
        u[1] < 0.0
    } else {
        u[0] > 0.0
    };
    if flip {
        (-e, !pos)
    } else {
        (e, pos)
    }
}

/// The point of triangle `t` closest to `p` (Ericson, Real-Time Collision Detection, 5.1.5).
fn closest_on_triangle(p: &Point<3>, t: &[Point<3>; 3]) -> Point<3> {
    let [a, b, c] = *t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let den = va + vb + vc;
    if den.abs() < f64::MIN_POSITIVE {
        // A degenerate triangle: its closest vertex.
        return *[a, b, c]
            .iter()
            .min_by(|x, y| (*x - p).norm_squared().total_cmp(&(*y - p).norm_squared()))
            .unwrap_or(&a);
    }
    a + ab * (vb / den) + ac * (vc / den)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meshing::shapes::uv_sphere;
    use crate::meshing::{GridLevelSet, LevelSet};

    /// Vertices lying exactly on the grid's lines (as marching cubes' do, on its own grid):
    /// the inside test must still classify every voxel away from the surface.
    #[test]
    fn vertices_on_grid_lines_are_classified_consistently() {
        let mut checked = 0;
        for (n, h) in [(24, 0.05), (30, 0.04), (36, 0.025), (20, 0.03)] {
            // The ring vertices' y and z moved onto multiples of the grid spacing (the grid is
            // centred on the symmetric box, so its lines pass through them).
            let mut s = uv_sphere(Point::<3>::zeros(), 0.95, n, n);
            for p in &mut s.points {
                p.y = (p.y / h).round() * h;
                p.z = (p.z / h).round() * h;
            }
            let Ok(v) = surface_level_set(&s, h, 2.0 * h, 3) else {
                continue;
            };
            checked += 1;
            let g = GridLevelSet::new(&v).unwrap();
            for k in 0..v.dims[2] {
                for j in 0..v.dims[1] {
                    for i in 0..v.dims[0] {
                        let w = v.world([i as f64, j as f64, k as f64]);
                        let r = w.norm();
                        if (r - 0.95).abs() > 0.1 {
                            assert_eq!(g.eval(&w) < 0.0, r < 0.95, "voxel at {w:?}, h {h}");
                        }
                    }
                }
            }
        }
        assert!(checked >= 2, "{checked} surfaces checked");
    }

    fn join(a: &Surface<3>, b: &Surface<3>) -> Surface<3> {
        let n = a.points.len() as u32;
        let mut pts = a.points.clone();
        pts.extend(&b.points);
        let mut f = a.facets.clone();
        f.extend(b.facets.iter().map(|&i| i + n));
        Surface::new(pts, f).unwrap()
    }

    fn voxels(v: &Volume) -> impl Iterator<Item = (Point<3>, f32)> + '_ {
        let [nx, ny, _] = v.dims;
        v.data.iter().enumerate().map(move |(q, &x)| {
            let ijk = [
                (q % nx) as f64,
                ((q / nx) % ny) as f64,
                (q / (nx * ny)) as f64,
            ];
            (v.world(ijk), x)
        })
    }

    #[test]
    fn nested_shells_make_a_cavity_whatever_their_orientation() {
        let o = Point::<3>::zeros();
        let outer = uv_sphere(o, 1.0, 16, 32);
        let inner = uv_sphere(Point::<3>::new(0.1, 0.0, 0.0), 0.5, 12, 24);
        for shell in [join(&outer, &inner), join(&outer, &inner.reversed())] {
            let phi = surface_level_set(&shell, 0.05, 0.15, 2).unwrap();
            let g = GridLevelSet::new(&phi).unwrap();
            assert!(g.eval(&Point::<3>::new(0.1, 0.0, 0.0)) > 0.4);
            assert!(g.eval(&Point::<3>::new(-0.7, 0.0, 0.0)) < -0.1);
            assert!(g.eval(&Point::<3>::new(0.0, 0.0, 1.2)) > 0.1);
        }
    }

    #[test]
    fn lines_through_edges_and_vertices_are_counted_once() {
        // A cube whose edges, vertices and face diagonals lie exactly on grid lines.
        let p: Vec<Point<3>> = (0..8)
            .map(|q| {
                Point::<3>::new(
                    if q & 1 == 0 { -1.0 } else { 1.0 },
                    if q & 2 == 0 { -1.0 } else { 1.0 },
                    if q & 4 == 0 { -1.0 } else { 1.0 },
                )
            })
            .collect();
        #[rustfmt::skip]
        let f = vec![
            0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 1, 5, 0, 5, 4,
            2, 6, 7, 2, 7, 3, 0, 4, 6, 0, 6, 2, 1, 3, 7, 1, 7, 5,
        ];
        let cube = Surface::new(p, f).unwrap();
        assert!(cube.is_closed_and_oriented());
        let phi = surface_level_set(&cube, 0.25, 0.5, 2).unwrap();
        for (x, v) in voxels(&phi) {
            let m = x.abs().max();
            if (m - 1.0).abs() > 1e-9 {
                assert_eq!(v < 0.0, m < 1.0, "at {x:?}: {v}");
                if m < 1.0 && 1.0 - m < 0.49 {
                    assert!((v as f64 + (1.0 - m)).abs() < 1e-6, "at {x:?}: {v}");
                }
            }
        }
    }

    #[test]
    fn open_or_bad_input_is_an_error() {
        let s = uv_sphere(Point::<3>::zeros(), 1.0, 8, 12);
        let open = Surface::new(s.points.clone(), s.facets[3..].to_vec()).unwrap();
        let e = surface_level_set(&open, 0.1, 0.2, 1).unwrap_err();
        assert!(e.to_string().contains("not closed"), "{e}");
        assert!(surface_level_set(&s, 0.0, 0.2, 1).is_err());
        let e = surface_level_set(&s, 1e-4, 0.2, 1).unwrap_err();
        assert!(e.to_string().contains("too large"), "{e}");
    }
}
