//! End to end on phantoms with known truth: masks at several times -> signed distance ->
//! boundary at the first time -> constant-speed evolution and correspondence to every later
//! time. The tracked boundary must lie within 1 voxel (mean) and 2 voxels (Hausdorff) of the
//! true boundary at every time, in 2D and 3D, with the guarantees of `boundary::carry`.

use ventrack::boundary::{is_simple, resample, track, CarryParams};
use ventrack::geometry::{Point, Surface};
use ventrack::image::Volume;
use ventrack::levelset::{
    evolve_to_target, marching_squares, signed_distance, symmetric_difference, EvolveParams,
};

/// An ellipse (2D) or ellipsoid (3D) of centre `c` and semi-axes `r`, in voxel units, on a grid
/// with spacing `sp` and origin `o` (so world coordinates differ from voxel coordinates).
#[derive(Clone, Copy)]
struct Shape {
    c: [f64; 3],
    r: [f64; 3],
}

fn mask(dims: [usize; 3], s: Shape, sp: f64, o: [f64; 3]) -> Volume {
    let mut m = Volume::filled(dims, 0.0);
    m.spacing = [sp; 3];
    m.origin = o;
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let mut q =
                    ((i as f64 - s.c[0]) / s.r[0]).powi(2) + ((j as f64 - s.c[1]) / s.r[1]).powi(2);
                if dims[2] > 1 {
                    q += ((k as f64 - s.c[2]) / s.r[2]).powi(2);
                }
                let idx = m.index(i, j, k);
                m.data[idx] = (q < 1.0) as u8 as f32;
            }
        }
    }
    m
}

/// Distance (voxels) of a world point to the true boundary: to an ellipse by dense sampling, to
/// an ellipsoid by the first-order estimate |F| / |grad F| refined on the surface normal.
fn truth_distance<const D: usize>(p: &Point<D>, s: Shape, sp: f64, o: [f64; 3]) -> f64 {
    let v: Vec<f64> = (0..D).map(|a| (p[a] - o[a]) / sp).collect();
    if D == 2 {
        let mut best = f64::INFINITY;
        let n = 20000;
        for t in 0..n {
            let th = std::f64::consts::TAU * t as f64 / n as f64;
            let (x, y) = (s.c[0] + s.r[0] * th.cos(), s.c[1] + s.r[1] * th.sin());
            best = best.min(((v[0] - x).powi(2) + (v[1] - y).powi(2)).sqrt());
        }
        best
    } else {
        // Newton toward the ellipsoid along the gradient of F = sum (x/r)^2 - 1, then distance.
        let mut q = [v[0] - s.c[0], v[1] - s.c[1], v[2] - s.c[2]];
        let q0 = q;
        for _ in 0..20 {
            let f: f64 = (0..3).map(|a| (q[a] / s.r[a]).powi(2)).sum::<f64>() - 1.0;
            let g: Vec<f64> = (0..3).map(|a| 2.0 * q[a] / s.r[a].powi(2)).collect();
            let g2: f64 = g.iter().map(|x| x * x).sum();
            for a in 0..3 {
                q[a] -= f * g[a] / g2;
            }
        }
        ((q[0] - q0[0]).powi(2) + (q[1] - q0[1]).powi(2) + (q[2] - q0[2]).powi(2)).sqrt()
    }
}

fn check_accuracy<const D: usize>(
    s: &Surface<D>,
    shape: Shape,
    sp: f64,
    o: [f64; 3],
) -> (f64, f64) {
    let d: Vec<f64> = s
        .points
        .iter()
        .map(|p| truth_distance(p, shape, sp, o))
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let max = d.iter().cloned().fold(0.0, f64::max);
    (mean, max)
}

#[test]
fn phantom_2d_four_times() {
    let dims = [96, 96, 1];
    let (sp, o) = (0.8, [-20.0, 5.0, 0.0]);
    // Asymmetric change: the centre drifts while the axes shrink by different amounts.
    let shapes = [
        Shape {
            c: [47.0, 46.0, 0.0],
            r: [30.0, 22.0, 1.0],
        },
        Shape {
            c: [49.0, 45.0, 0.0],
            r: [27.0, 21.0, 1.0],
        },
        Shape {
            c: [51.5, 45.5, 0.0],
            r: [24.0, 19.5, 1.0],
        },
        Shape {
            c: [53.0, 47.0, 0.0],
            r: [22.0, 17.0, 1.0],
        },
    ];
    let sds: Vec<Volume> = shapes
        .iter()
        .map(|&s| signed_distance(&mask(dims, s, sp, o)).unwrap())
        .collect();
    let start = resample(&marching_squares(&sds[0], 0.0).unwrap(), 225).unwrap();
    let (mean, max) = check_accuracy(&start, shapes[0], sp, o);
    assert!(mean < 1.0 && max < 2.0, "start: mean {mean} max {max}");
    // Constant-speed evolution from each time's level set to the next.
    for t in 0..3 {
        let r = evolve_to_target(&sds[t], &sds[t + 1], &EvolveParams::default()).unwrap();
        let before = symmetric_difference(&sds[t], &sds[t + 1]);
        let after = symmetric_difference(&r.phi, &sds[t + 1]);
        assert!(after * 4 < before, "time {t}: {before} -> {after}");
        eprintln!(
            "2D evolution {t}->{}: {} iterations, symmetric difference {before} -> {after}",
            t + 1,
            r.iterations
        );
    }
    let params = CarryParams::default();
    let tracked = track(&start, &sds[1..], &params).unwrap();
    let area0 = start.enclosed_measure();
    for (t, c) in tracked.iter().enumerate() {
        let (mean, max) = check_accuracy(&c.surface, shapes[t + 1], sp, o);
        eprintln!(
            "2D time {}: mean {mean:.3} max {max:.3} voxels, residual {:.4}, spacing ratio {:.3}",
            t + 1,
            c.max_residual,
            c.spacing_ratio
        );
        assert!(
            mean < 1.0 && max < 2.0,
            "time {}: mean {mean} max {max}",
            t + 1
        );
        assert!(c.max_residual <= 0.1);
        assert!(c.spacing_ratio <= params.max_spacing_ratio);
        assert!(is_simple(&c.surface));
        assert_eq!(c.surface.points.len(), 225);
        assert!(c.surface.enclosed_measure() > 0.0 && c.surface.enclosed_measure() < area0);
    }
}

/// A unit icosphere subdivided `levels` times (outward triangles).
fn icosphere(levels: usize) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<[f64; 3]> = vec![
        [-1., t, 0.],
        [1., t, 0.],
        [-1., -t, 0.],
        [1., -t, 0.],
        [0., -1., t],
        [0., 1., t],
        [0., -1., -t],
        [0., 1., -t],
        [t, 0., -1.],
        [t, 0., 1.],
        [-t, 0., -1.],
        [-t, 0., 1.],
    ];
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut nf = Vec::new();
        for tri in &f {
            let mut m = [0u32; 3];
            for e in 0..3 {
                let (a, b) = (tri[e].min(tri[(e + 1) % 3]), tri[e].max(tri[(e + 1) % 3]));
                m[e] = *mid.entry((a, b)).or_insert_with(|| {
                    let (p, q) = (v[a as usize], v[b as usize]);
                    v.push([(p[0] + q[0]) / 2., (p[1] + q[1]) / 2., (p[2] + q[2]) / 2.]);
                    (v.len() - 1) as u32
                });
            }
            nf.push([tri[0], m[0], m[2]]);
            nf.push([tri[1], m[1], m[0]]);
            nf.push([tri[2], m[2], m[1]]);
            nf.push([m[0], m[1], m[2]]);
        }
        f = nf;
    }
    for p in &mut v {
        let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        *p = [p[0] / n, p[1] / n, p[2] / n];
    }
    (v, f)
}

#[test]
fn phantom_3d_three_times() {
    let dims = [48, 48, 48];
    let (sp, o) = (1.5, [3.0, -7.0, 11.0]);
    let shapes = [
        Shape {
            c: [23.0, 24.0, 23.5],
            r: [15.0, 12.0, 11.0],
        },
        Shape {
            c: [24.5, 23.0, 24.0],
            r: [13.5, 11.5, 10.0],
        },
        Shape {
            c: [26.0, 23.5, 24.5],
            r: [12.0, 10.5, 9.5],
        },
    ];
    let sds: Vec<Volume> = shapes
        .iter()
        .map(|&s| signed_distance(&mask(dims, s, sp, o)).unwrap())
        .collect();
    // "Mesh boundary vertices": an icosphere scaled into the first shape, carried onto its level
    // set (the 3D mesher places its own boundary vertices).
    let (v, f) = icosphere(3);
    let pts: Vec<Point<3>> = v
        .iter()
        .map(|p| {
            Point::<3>::new(
                o[0] + sp * (shapes[0].c[0] + 0.9 * shapes[0].r[0] * p[0]),
                o[1] + sp * (shapes[0].c[1] + 0.9 * shapes[0].r[1] * p[1]),
                o[2] + sp * (shapes[0].c[2] + 0.9 * shapes[0].r[2] * p[2]),
            )
        })
        .collect();
    let sphere = Surface::<3>::new(pts, f.iter().flatten().copied().collect()).unwrap();
    assert!(sphere.is_closed_and_oriented() && sphere.enclosed_measure() > 0.0);
    let params = CarryParams::default();
    let tracked = track(&sphere, &sds, &params).unwrap();
    let r = evolve_to_target(&sds[0], &sds[1], &EvolveParams::default()).unwrap();
    assert!(symmetric_difference(&r.phi, &sds[1]) * 4 < symmetric_difference(&sds[0], &sds[1]));
    for (t, c) in tracked.iter().enumerate() {
        let (mean, max) = check_accuracy(&c.surface, shapes[t], sp, o);
        eprintln!(
            "3D time {t}: mean {mean:.3} max {max:.3} voxels, residual {:.4}, spacing ratio {:.3}",
            c.max_residual, c.spacing_ratio
        );
        assert!(mean < 1.0 && max < 2.0, "time {t}: mean {mean} max {max}");
        assert!(c.max_residual <= 0.1);
        assert!(c.surface.is_closed_and_oriented() && c.surface.enclosed_measure() > 0.0);
        assert_eq!(c.surface.points.len(), sphere.points.len());
    }
}
