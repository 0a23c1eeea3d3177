//! FEMWARP reproduces affine motions exactly on the shipped unstructured reference meshes (the
//! annulus in 2D, the cube with a cavity in 3D): both back ends, both modes. The P1 Laplacian
//! annihilates linear functions, so the warped interior must be the affine image of the initial
//! mesh up to rounding and the solver tolerance.

use crate::common;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ventrack::geometry::{Dim, Dimension, Jacobian, Mesh, Point};
use ventrack::io::{read_mesh, AnyMesh, ReadOptions};
use ventrack::warp::{
    count_inverted, no_improvement, prescribed_positions, warp, Backend, Mode, Partition,
    SolverOptions, WarpOptions,
};

/// A random affine map `x -> m x + b` with `det m > 0`: a rotation times positive scales times
/// a unit upper-triangular shear, and a shift of the order of the mesh size `size`.
fn random_affine<const D: usize>(rng: &mut ChaCha8Rng, size: f64) -> (Jacobian<D>, Point<D>) {
    // Rotation: a product of plane rotations with random angles (one in 2D, three in 3D).
    let mut rot = Jacobian::<D>::identity();
    for i in 0..D {
        for j in i + 1..D {
            let (s, c) = rng
                .gen_range(-std::f64::consts::PI..std::f64::consts::PI)
                .sin_cos();
            let mut g = Jacobian::<D>::identity();
            g[(i, i)] = c;
            g[(j, j)] = c;
            g[(i, j)] = -s;
            g[(j, i)] = s;
            rot = g * rot;
        }
    }
    let mut scale = Jacobian::<D>::zeros();
    let mut shear = Jacobian::<D>::identity();
    for i in 0..D {
        scale[(i, i)] = rng.gen_range(0.6..1.6);
        for j in i + 1..D {
            shear[(i, j)] = rng.gen_range(-0.4..0.4);
        }
    }
    let m = rot * scale * shear;
    let b = Point::<D>::from_fn(|_, _| rng.gen_range(-size..size));
    (m, b)
}

/// The diagonal of the bounding box: the mesh size the errors are measured against.
fn size<const D: usize>(points: &[Point<D>]) -> f64 {
    let lo = points
        .iter()
        .fold(Point::<D>::repeat(f64::INFINITY), |a, p| a.inf(p));
    let hi = points
        .iter()
        .fold(Point::<D>::repeat(f64::NEG_INFINITY), |a, p| a.sup(p));
    (hi - lo).norm()
}

/// Warps `mesh0` through two random affine targets in turn (so that small-step mode really
/// re-assembles on a moved mesh at the second step) with each back end and mode, and checks
/// that every point after every step is the affine image within 1e-10 of the mesh size.
fn check_affine<const D: usize>(mesh0: &Mesh<D>, seed: u64)
where
    Dim<D>: Dimension<D>,
{
    let part = Partition::of_mesh(mesh0);
    assert!(!part.free.is_empty() && !part.prescribed.is_empty());
    assert_eq!(count_inverted(&mesh0.points, &mesh0.cells), 0);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let s0 = size(&mesh0.points);
    let maps: Vec<(Jacobian<D>, Point<D>)> =
        (0..2).map(|_| random_affine::<D>(&mut rng, s0)).collect();
    let images: Vec<Vec<Point<D>>> = maps
        .iter()
        .map(|(m, b)| mesh0.points.iter().map(|x| m * x + b).collect())
        .collect();
    // det > 0: the images keep every cell's orientation.
    for img in &images {
        assert_eq!(count_inverted(img, &mesh0.cells), 0);
    }
    let targets: Vec<Vec<Point<D>>> = images
        .iter()
        .map(|img| part.prescribed.iter().map(|&p| img[p as usize]).collect())
        .collect();
    for mode in [Mode::SmallStep, Mode::FixedWeights] {
        for backend in [Backend::Direct, Backend::Iterative] {
            let opts = WarpOptions {
                mode,
                solver: SolverOptions {
                    backend,
                    rtol: 1e-14,
                    max_iterations: 100_000,
                    ..Default::default()
                },
                ..Default::default()
            };
            let mut mesh = mesh0.clone();
            let mut errors = Vec::new();
            let rec = warp(
                &mut mesh,
                &part,
                &targets,
                &opts,
                &mut no_improvement,
                &mut |r, raw, _| {
                    let want = &images[r.target - 1];
                    let e = raw
                        .points
                        .iter()
                        .zip(want)
                        .map(|(a, b)| (a - b).norm())
                        .fold(0.0, f64::max)
                        / size(want);
                    errors.push((r.halvings, e));
                    Ok(())
                },
            )
            .unwrap();
            eprintln!("{D}D {mode:?} {backend:?}: relative errors per step {errors:?}");
            // An affine motion inverts nothing, so each target is one full step.
            assert_eq!(rec.len(), maps.len(), "{D}D {mode:?} {backend:?}: steps");
            for (h, e) in &errors {
                assert_eq!(*h, 0);
                assert!(*e < 1e-10, "{D}D {mode:?} {backend:?}: affine error {e:e}");
            }
            assert_eq!(prescribed_positions(&mesh, &part), targets[1]);
        }
    }
}

#[test]
fn affine_motions_are_exact_on_the_unstructured_annulus() {
    let path = common::shipped_mesh("annulus2d_unperturbed.vtk.gz");
    let AnyMesh::D2(m) = read_mesh(&path, &ReadOptions::default()).unwrap() else {
        panic!("the annulus must be 2D");
    };
    check_affine(&m, 31);
}

#[test]
fn affine_motions_are_exact_on_the_unstructured_cube_with_a_cavity() {
    let path = common::shipped_mesh("cube_cavity3d_unperturbed.vtk.gz");
    let AnyMesh::D3(m) = read_mesh(&path, &ReadOptions::default()).unwrap() else {
        panic!("the cube must be 3D");
    };
    check_affine(&m, 32);
}
