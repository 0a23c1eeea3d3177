//! Property tests of the correspondence that follows the motion (`boundary::follow`): carried
//! vertices never fold at any checkpoint (2D: simple polylines; 3D: every triangle faces the
//! front's outward normal), they land on the front, a boundary carried onto itself does not
//! move, and an affine change of the front is followed; over several shapes and seeds, with
//! shrinkage of 50% and more, in 2D and 3D.

use ventrack::boundary::{follow, is_simple, mesh_boundary, resample_spaced, Carried, CarryParams};
use ventrack::geometry::{Dim, Dimension, Point, Surface};
use ventrack::image::Volume;
use ventrack::levelset::{
    contour, evolve_to_target, marching_squares, sample, signed_distance, Contour, EvolveParams,
    GridMap, ZeroSet,
};
use ventrack::meshing::{stuff, GridLevelSet, StuffingOptions};

/// A deterministic stream of numbers in [0, 1) (a linear congruential generator).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// An ellipse (or ellipsoid) `(centre, radii)` as a solid.
type Blob = ([f64; 3], [f64; 3]);

/// The mask of the union of `blobs` on a grid of `dims`.
fn mask(dims: [usize; 3], blobs: &[Blob]) -> Volume {
    let mut m = Volume::filled(dims, 0.0);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let p = [i as f64, j as f64, k as f64];
                let inside = blobs.iter().any(|(c, r)| {
                    (0..3)
                        .filter(|&a| dims[a] > 1)
                        .map(|a| ((p[a] - c[a]) / r[a]).powi(2))
                        .sum::<f64>()
                        < 1.0
                });
                let idx = m.index(i, j, k);
                m.data[idx] = inside as u8 as f32;
            }
        }
    }
    m
}

/// The evolution's path from `a` to `b` (its checkpoints), then `b`: what the pipeline follows.
fn path(a: &Volume, b: &Volume) -> Vec<Volume> {
    let r = evolve_to_target(a, b, &EvolveParams::default()).unwrap();
    let mut p: Vec<Volume> = r.fronts.into_iter().map(|f| f.1).collect();
    p.push(b.clone());
    p
}

fn follow_path<const D: usize>(from: &Surface<D>, a: &Volume, b: &Volume) -> Carried<D>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    let p = path(a, b);
    let refs: Vec<&Volume> = p.iter().collect();
    let c = follow(from, a, &refs, &CarryParams::default()).unwrap();
    assert_eq!(c.checkpoints.len(), p.len());
    assert!(c.checkpoints.iter().all(|x| x.len() == from.points.len()));
    assert_eq!(c.checkpoints.last(), Some(&c.surface.points));
    c
}

/// Every carried point within the tolerance of the target's zero set (true distance).
fn assert_on_front<const D: usize>(c: &Carried<D>, target: &Volume)
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    let z = ZeroSet::<D>::of(target).unwrap();
    for (i, p) in c.surface.points.iter().enumerate() {
        let d = z.distance(p);
        assert!(d <= 0.1, "vertex {i} is {d} from the front");
    }
    assert!(c.max_residual <= 0.1);
}

/// 2D: at every checkpoint the polylines are simple and keep their orientation.
fn assert_no_fold_2d(from: &Surface<2>, c: &Carried<2>) {
    let area0 = from.enclosed_measure();
    for (k, x) in c.checkpoints.iter().enumerate() {
        let s = Surface {
            points: x.clone(),
            facets: from.facets.clone(),
        };
        assert!(is_simple(&s), "checkpoint {k}: the polylines cross");
        assert_eq!(s.enclosed_measure() > 0.0, area0 > 0.0, "checkpoint {k}");
    }
}

/// 3D: at every checkpoint every triangle's normal faces the way the front's level set grows
/// (outward), so no triangle is inverted or flipped against the front.
fn assert_no_fold_3d(from: &Surface<3>, c: &Carried<3>, fronts: &[Volume]) {
    for (k, (x, phi)) in c.checkpoints.iter().zip(fronts).enumerate() {
        let map = GridMap::<3>::of(phi).unwrap();
        for (fi, f) in from.facets.chunks_exact(3).enumerate() {
            let n = <Dim<3>>::facet_normal(x, f);
            let m = (x[f[0] as usize] + x[f[1] as usize] + x[f[2] as usize]) / 3.0;
            let (_, g) = sample(phi, &map, &m);
            assert!(
                n.dot(&g) > 0.0,
                "checkpoint {k}: triangle {fi} faces inward"
            );
        }
    }
}

#[test]
fn shrinking_ellipses_and_two_discs_never_fold_in_2d() {
    let dims = [72, 64, 1];
    let mut rng = Lcg(7);
    let mut cases: Vec<(Vec<Blob>, Vec<Blob>)> = Vec::new();
    for _ in 0..4 {
        let c = [34.0 + 4.0 * rng.next(), 31.0 + 3.0 * rng.next(), 0.0];
        let r = [18.0 + 8.0 * rng.next(), 13.0 + 8.0 * rng.next(), 1.0];
        // Area shrinks to 40-50%: each radius by a factor 0.63-0.7, unevenly.
        let (fx, fy) = (0.63 + 0.07 * rng.next(), 0.63 + 0.07 * rng.next());
        let c2 = [
            c[0] + 3.0 * (rng.next() - 0.5),
            c[1] + 3.0 * (rng.next() - 0.5),
            0.0,
        ];
        cases.push((vec![(c, r)], vec![(c2, [r[0] * fx, r[1] * fy, 1.0])]));
    }
    // Two discs that shrink by half in area, one faster than the other.
    cases.push((
        vec![
            ([20.0, 32.0, 0.0], [12.0, 12.0, 1.0]),
            ([52.0, 32.0, 0.0], [11.0, 13.0, 1.0]),
        ],
        vec![
            ([21.0, 33.0, 0.0], [8.0, 8.5, 1.0]),
            ([50.0, 31.0, 0.0], [6.0, 7.5, 1.0]),
        ],
    ));
    for (n, (a, b)) in cases.iter().enumerate() {
        let (ma, mb) = (mask(dims, a), mask(dims, b));
        let (sa, sb) = (signed_distance(&ma).unwrap(), signed_distance(&mb).unwrap());
        let from = resample_spaced(&marching_squares(&sa, 0.0).unwrap(), 1.0).unwrap();
        let c = follow_path(&from, &sa, &sb);
        assert_on_front(&c, &sb);
        assert_no_fold_2d(&from, &c);
        let shrink = c.surface.enclosed_measure() / from.enclosed_measure();
        assert!(shrink < 0.55, "case {n}: area ratio {shrink}");
        // Redistribution keeps the spacing even: no edge below a quarter of the mean.
        let l: Vec<f64> = (from.facets.chunks_exact(2))
            .map(|f| (c.surface.points[f[0] as usize] - c.surface.points[f[1] as usize]).norm())
            .collect();
        let mean = l.iter().sum::<f64>() / l.len() as f64;
        let min = l.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(
            min > 0.25 * mean,
            "case {n}: shortest edge {min}, mean {mean}"
        );
    }
}

#[test]
fn shrinking_ellipsoids_never_fold_in_3d() {
    let dims = [36, 34, 32];
    let mut rng = Lcg(11);
    for n in 0..2 {
        let c = [
            17.0 + 2.0 * rng.next(),
            16.5 + 2.0 * rng.next(),
            15.5 + rng.next(),
        ];
        let r = [
            11.0 + 2.0 * rng.next(),
            10.0 + 2.0 * rng.next(),
            9.0 + 2.0 * rng.next(),
        ];
        // Volume to about 45%: each radius by 0.74-0.8.
        let f = [
            0.74 + 0.06 * rng.next(),
            0.74 + 0.06 * rng.next(),
            0.74 + 0.06 * rng.next(),
        ];
        let r2 = [r[0] * f[0], r[1] * f[1], r[2] * f[2]];
        let sa = signed_distance(&mask(dims, &[(c, r)])).unwrap();
        let sb = signed_distance(&mask(dims, &[(c, r2)])).unwrap();
        // The boundary of a stuffed mesh of the ellipsoid, as the pipeline carries in 3D.
        let opts = StuffingOptions {
            size: 2.0,
            ..StuffingOptions::default()
        };
        let mesh = stuff(&GridLevelSet::new(&sa).unwrap(), &opts).unwrap();
        let (from, _) = mesh_boundary(&mesh).unwrap();
        let fronts = path(&sa, &sb);
        let refs: Vec<&Volume> = fronts.iter().collect();
        let c = follow(&from, &sa, &refs, &CarryParams::default()).unwrap();
        assert_on_front(&c, &sb);
        assert_no_fold_3d(&from, &c, &fronts);
        let shrink = c.surface.enclosed_measure() / from.enclosed_measure();
        assert!(shrink < 0.55, "case {n}: volume ratio {shrink}");
    }
}

/// The largest move of any point, relative to the size of the boundary.
fn relative_move<const D: usize>(from: &Surface<D>, c: &Carried<D>) -> f64 {
    let size = from
        .points
        .iter()
        .map(|p| (p - from.points[0]).norm())
        .fold(0.0, f64::max);
    c.movement.iter().copied().fold(0.0, f64::max) / size
}

#[test]
fn a_boundary_carried_onto_itself_does_not_move() {
    // 2D: a boundary already carried onto a front (as every later time's is), carried again.
    let sa = signed_distance(&mask(
        [64, 60, 1],
        &[([30.0, 29.0, 0.0], [20.0, 14.0, 1.0])],
    ))
    .unwrap();
    let sb = signed_distance(&mask(
        [64, 60, 1],
        &[([32.0, 30.0, 0.0], [15.0, 12.0, 1.0])],
    ))
    .unwrap();
    let start = resample_spaced(&marching_squares(&sa, 0.0).unwrap(), 1.0).unwrap();
    let on_b = follow_path(&start, &sa, &sb).surface;
    let again = follow(&on_b, &sb, &[&sb], &CarryParams::default()).unwrap();
    assert!(
        relative_move(&on_b, &again) < 1e-9,
        "{}",
        relative_move(&on_b, &again)
    );
    // 3D: the contour of a level set carried onto it.
    let s3 = signed_distance(&mask(
        [30, 28, 26],
        &[([14.0, 13.0, 12.5], [9.0, 8.0, 7.0])],
    ))
    .unwrap();
    let surf = contour::<3>(&s3, 0.0).unwrap();
    let c = follow(&surf, &s3, &[&s3, &s3], &CarryParams::default()).unwrap();
    assert!(
        relative_move(&surf, &c) < 1e-9,
        "{}",
        relative_move(&surf, &c)
    );
}

#[test]
fn an_affine_change_of_the_front_is_followed() {
    // The front of an ellipse under x -> A x + t (stretch, shear, shift): the carried points
    // land on the image front, stay simple and in order, and the carried loop has the image's
    // area and centroid.
    let dims = [80, 72, 1];
    let (c, r) = ([38.0, 35.0], [16.0, 11.0]);
    let a = [[1.12, 0.08], [0.0, 0.9]];
    let t = [1.5, -1.0];
    let inside_image = |p: [f64; 2]| {
        // Invert the map, then test the ellipse.
        let q = [p[0] - t[0] - c[0], p[1] - t[1] - c[1]];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let u = (a[1][1] * q[0] - a[0][1] * q[1]) / det;
        let v = (-a[1][0] * q[0] + a[0][0] * q[1]) / det;
        (u / r[0]).powi(2) + (v / r[1]).powi(2) < 1.0
    };
    let mut mb = Volume::filled(dims, 0.0);
    for j in 0..dims[1] {
        for i in 0..dims[0] {
            let idx = mb.index(i, j, 0);
            mb.data[idx] = inside_image([i as f64, j as f64]) as u8 as f32;
        }
    }
    let sa = signed_distance(&mask(dims, &[([c[0], c[1], 0.0], [r[0], r[1], 1.0])])).unwrap();
    let sb = signed_distance(&mb).unwrap();
    let from = resample_spaced(&marching_squares(&sa, 0.0).unwrap(), 1.0).unwrap();
    let carried = follow_path(&from, &sa, &sb);
    assert_on_front(&carried, &sb);
    assert_no_fold_2d(&from, &carried);
    // The front is followed: the enclosed area scales by det A and the centroid moves by t.
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let (a0, a1) = (from.enclosed_measure(), carried.surface.enclosed_measure());
    assert!(
        (a1 / a0 / det - 1.0).abs() < 0.02,
        "area {a0} -> {a1}, det {det}"
    );
    // The centroid of the enclosed region (shoelace).
    let centroid = |s: &Surface<2>| {
        let (mut m, mut area) = (Point::<2>::zeros(), 0.0);
        for f in s.facets.chunks_exact(2) {
            let (p, q) = (s.points[f[0] as usize], s.points[f[1] as usize]);
            let w = p[0] * q[1] - q[0] * p[1];
            m += (p + q) * w;
            area += w;
        }
        m / (3.0 * area)
    };
    let shift = centroid(&carried.surface) - centroid(&from);
    let expected = Point::<2>::new(t[0], t[1]);
    assert!((shift - expected).norm() < 0.3, "centroid moved {shift:?}");
    // Vertex order along each loop is kept: consecutive vertices stay neighbours.
    let long = (from.facets.chunks_exact(2))
        .map(|f| {
            (carried.surface.points[f[0] as usize] - carried.surface.points[f[1] as usize]).norm()
        })
        .fold(0.0, f64::max);
    assert!(long < 2.0, "longest carried edge {long}");
}
