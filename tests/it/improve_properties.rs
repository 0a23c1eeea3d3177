//! Properties of the mesh improvement that must hold on any input: f never increases, no cell
//! is ever inverted, prescribed vertices do not move, ideal meshes are fixed points, the
//! optimum does not depend on the starting perturbation, and everything commutes with
//! rotation and scaling.

use nalgebra::{Rotation2, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ventrack::geometry::{Dim, Dimension, Mesh, Point};
use ventrack::quality::{
    cell_qualities, feasible_newton, objective, pattern_search, untangle, Improver, Method,
    NewtonOptions, PatternSearchOptions, QualityError, Termination, UntangleOptions,
};
use ventrack::Error;

/// An `n x n` parallelogram of equilateral triangles with unit edges.
fn equilateral_lattice(n: u32) -> Mesh<2> {
    let s = 3f64.sqrt() / 2.0;
    let mut p = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            p.push(Point::<2>::new(i as f64 + 0.5 * j as f64, s * j as f64));
        }
    }
    let w = n + 1;
    let mut cells = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = j * w + i;
            cells.extend([a, a + 1, a + w, a + 1, a + w + 1, a + w]);
        }
    }
    Mesh::new(p, cells, None, false).unwrap()
}

/// The unit square cut into `n x n` squares, each split along a diagonal.
fn square_grid(n: u32) -> Mesh<2> {
    let mut p = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            p.push(Point::<2>::new(i as f64 / n as f64, j as f64 / n as f64));
        }
    }
    let w = n + 1;
    let mut cells = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = j * w + i;
            cells.extend([a, a + 1, a + w + 1, a, a + w + 1, a + w]);
        }
    }
    Mesh::new(p, cells, None, false).unwrap()
}

/// The unit cube cut into `n^3` cubes of six tetrahedra each (Kuhn subdivision).
fn cube_grid(n: u32) -> Mesh<3> {
    let w = n + 1;
    let mut p = Vec::new();
    for k in 0..=n {
        for j in 0..=n {
            for i in 0..=n {
                p.push(Point::<3>::new(i as f64, j as f64, k as f64) / n as f64);
            }
        }
    }
    let id = |i: u32, j: u32, k: u32| (k * w + j) * w + i;
    let mut cells = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let v: Vec<u32> = (0..8)
                    .map(|b| id(i + (b & 1), j + ((b >> 1) & 1), k + ((b >> 2) & 1)))
                    .collect();
                for t in [
                    [0, 1, 3, 7],
                    [0, 3, 2, 7],
                    [0, 2, 6, 7],
                    [0, 6, 4, 7],
                    [0, 4, 5, 7],
                    [0, 5, 1, 7],
                ] {
                    cells.extend(t.iter().map(|&l| v[l]));
                }
            }
        }
    }
    Mesh::new(p, cells, None, true).unwrap()
}

/// Moves every free vertex by a uniform random vector of at most `amp` per coordinate.
fn perturb<const D: usize>(m: &Mesh<D>, amp: f64, seed: u64) -> Mesh<D>
where
    Dim<D>: Dimension<D>,
{
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = m.clone();
    for p in 0..out.n_points() {
        if !out.is_prescribed(p) {
            for a in 0..D {
                out.points[p][a] += rng.gen_range(-amp..amp);
            }
        }
    }
    assert_eq!(
        out.orientation().negative,
        0,
        "perturbation inverted a cell"
    );
    out
}

fn check_run<const D: usize>(mut m: Mesh<D>)
where
    Dim<D>: Dimension<D>,
{
    let before = m.clone();
    let r = feasible_newton(&mut m, &NewtonOptions::default()).unwrap();
    assert_eq!(r.termination, Termination::Converged);
    assert!(r.f_after < r.f_before);
    for w in r.history.windows(2) {
        assert!(w[1] <= w[0], "f increased: {} -> {}", w[0], w[1]);
    }
    assert!((objective(&m).unwrap() - r.f_after).abs() < 1e-12 * r.f_after);
    assert!(cell_qualities(&m).iter().all(|q| !q.inverted));
    for p in before.prescribed() {
        assert_eq!(before.points[p], m.points[p], "prescribed vertex {p} moved");
    }
    assert!(m.points != before.points);
}

#[test]
fn newton_decreases_f_keeps_cells_valid_and_boundary_fixed() {
    check_run(perturb(&square_grid(12), 0.03, 1));
    check_run(perturb(&cube_grid(5), 0.06, 2));
}

#[test]
fn equilateral_lattice_is_a_fixed_point() {
    let mut m = equilateral_lattice(8);
    let before = m.clone();
    let r = feasible_newton(&mut m, &NewtonOptions::default()).unwrap();
    assert!((r.f_before - 1.0).abs() < 1e-12);
    assert!((r.f_after - 1.0).abs() < 1e-12);
    let moved = m
        .points
        .iter()
        .zip(&before.points)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(moved < 1e-12, "an ideal mesh moved by {moved}");
}

#[test]
fn different_perturbations_reach_the_same_f() {
    let base = square_grid(10);
    let f: Vec<f64> = (0..3)
        .map(|seed| {
            let mut m = perturb(&base, 0.035, 10 + seed);
            feasible_newton(&mut m, &NewtonOptions::default())
                .unwrap()
                .f_after
        })
        .collect();
    for v in &f[1..] {
        assert!((v - f[0]).abs() < 1e-5 * f[0], "{f:?}");
    }
}

fn check_invariance<const D: usize>(m: Mesh<D>, map: impl Fn(&Point<D>) -> Point<D>)
where
    Dim<D>: Dimension<D>,
{
    let mut t = m.clone();
    for p in t.points.iter_mut() {
        *p = map(p);
    }
    let (qa, qb) = (cell_qualities(&m), cell_qualities(&t));
    for (a, b) in qa.iter().zip(&qb) {
        assert!((a.q - b.q).abs() < 1e-12 * a.q && a.inverted == b.inverted);
    }
    let opts = NewtonOptions {
        tol: 0.0,
        max_iterations: 60,
        ..NewtonOptions::default()
    };
    let (mut ma, mut mb) = (m, t);
    feasible_newton(&mut ma, &opts).unwrap();
    feasible_newton(&mut mb, &opts).unwrap();
    let size = ma.points.iter().map(|p| map(p).norm()).fold(0.0, f64::max);
    for (a, b) in ma.points.iter().zip(&mb.points) {
        let d = (map(a) - b).norm();
        assert!(d < 1e-7 * size, "optimized meshes differ by {d}");
    }
}

#[test]
fn rotation_and_scaling_commute_with_the_optimization() {
    let r = Rotation2::new(0.9);
    let o2 = Point::<2>::new(3.0, -1.0);
    check_invariance(perturb(&square_grid(8), 0.04, 5), move |p| r * p * 3.7 + o2);
    let r3 = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.6)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), -1.1);
    check_invariance(perturb(&cube_grid(4), 0.07, 6), move |p| r3 * p * 0.02);
}

#[test]
fn results_are_deterministic() {
    let m = perturb(&cube_grid(4), 0.07, 7);
    let (mut a, mut b) = (m.clone(), m);
    feasible_newton(&mut a, &NewtonOptions::default()).unwrap();
    feasible_newton(&mut b, &NewtonOptions::default()).unwrap();
    assert!(a.points == b.points);
}

#[test]
fn bad_inputs_are_reported() {
    // An inverted cell: Newton refuses and points to untangling.
    let mut m = square_grid(4);
    let v = 6; // interior vertex (1, 1) of the 5 x 5 points
    assert!(!m.is_prescribed(v));
    m.points[v] = Point::<2>::new(0.62, 0.55);
    assert!((0..m.n_cells()).any(|c| m.cell_det(c) <= 0.0));
    let before = m.clone();
    let e = feasible_newton(&mut m, &NewtonOptions::default()).unwrap_err();
    assert!(
        matches!(e, Error::Quality(QualityError::InvertedCells { .. }))
            && e.to_string().contains("untangle"),
        "{e}"
    );
    assert_eq!(e.exit_code(), 2);
    assert!(m == before);
    assert!(pattern_search(&mut m, &PatternSearchOptions::default()).is_err());
    // NaN coordinates.
    let mut n = square_grid(4);
    n.points[6].x = f64::NAN;
    assert!(matches!(
        feasible_newton(&mut n, &NewtonOptions::default()),
        Err(Error::Quality(QualityError::NonFinitePoint { .. }))
    ));
    assert!(untangle(&mut n, &UntangleOptions::default()).is_err());
    // Every vertex prescribed: nothing to do.
    let mut f = square_grid(1);
    let before = f.clone();
    let r = feasible_newton(&mut f, &NewtonOptions::default()).unwrap();
    assert_eq!(r.termination, Termination::NothingToDo);
    assert!(f == before);
}

#[test]
fn untangling_then_newton_repairs_a_folded_mesh() {
    let mut m = cube_grid(4);
    let before = m.clone();
    // Push an interior vertex through the opposite face of its neighbours.
    let v = (2 * 5 + 2) * 5 + 2;
    assert!(!m.is_prescribed(v));
    m.points[v] = Point::<3>::new(0.78, 0.52, 0.45);
    let bad = (0..m.n_cells()).filter(|&c| m.cell_det(c) <= 0.0).count();
    assert!(bad > 0);
    let r = Improver::new(Method::All).improve(&mut m).unwrap();
    assert_eq!(r.untangle.unwrap().inverted_before, bad);
    assert!((0..m.n_cells()).all(|c| m.cell_det(c) > 0.0));
    let n = r.newton.unwrap();
    for w in n.history.windows(2) {
        assert!(w[1] <= w[0]);
    }
    let ps = r.pattern_search.unwrap();
    assert!(ps.worst_after <= ps.worst_before);
    for p in before.prescribed() {
        assert_eq!(before.points[p], m.points[p]);
    }
}

#[test]
fn pattern_search_lowers_the_worst_cell_in_3d() {
    let mut m = perturb(&cube_grid(4), 0.08, 9);
    let before = m.clone();
    let r = pattern_search(&mut m, &PatternSearchOptions::default()).unwrap();
    assert!(r.worst_after < r.worst_before, "{r:?}");
    let worst = cell_qualities(&m).iter().map(|q| q.q).fold(0.0, f64::max);
    assert!(cell_qualities(&m).iter().all(|q| !q.inverted));
    // The worst cells have a free vertex (the all-prescribed ones keep their unperturbed shape).
    assert!((worst - r.worst_after).abs() < 1e-12 * worst);
    for p in before.prescribed() {
        assert_eq!(before.points[p], m.points[p]);
    }
}
