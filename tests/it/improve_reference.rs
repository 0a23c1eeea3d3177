//! Feasible Newton on the reference meshes reaches Mesquite 2.99's final objective
//! (same objective, same stopping rule) to 1e-5 relative.

use crate::common;

use std::path::PathBuf;
use ventrack::io::{read_mesh, AnyMesh, ReadOptions};
use ventrack::quality::{feasible_newton, objective, NewtonOptions, QualityStats};

/// A reference mesh shipped in `data/meshes`.
fn reference(name: &str) -> Option<PathBuf> {
    Some(common::shipped_mesh(name))
}

#[test]
fn annulus_reaches_mesquite_objective() {
    let Some(path) = reference("annulus2d_perturbed.vtk.gz") else {
        eprintln!("shared reference data not present; skipped");
        return;
    };
    let AnyMesh::D2(mut m) = read_mesh(&path, &ReadOptions::default()).unwrap() else {
        panic!("annulus must be 2D");
    };
    let before = m.clone();
    let f0 = objective(&m).unwrap();
    assert!((f0 - 2.8544507).abs() < 1e-6 * 2.8544507, "f before {f0}");
    let r = feasible_newton(&mut m, &NewtonOptions::default()).unwrap();
    let s = QualityStats::of(&m);
    eprintln!("{r:?}\n{}", s.table_row());
    eprintln!(
        "f after {:e}, worst q {:e}, iterations {}, CG {}",
        r.f_after, s.max, r.iterations, r.cg_iterations
    );
    assert!(
        (r.f_after - 1.0680754).abs() < 1e-5 * 1.0680754,
        "f after {}",
        r.f_after
    );
    assert_eq!(s.inverted, 0);
    for p in before.prescribed() {
        assert_eq!(before.points[p], m.points[p]);
    }
}

#[test]
fn cube_reaches_mesquite_objective() {
    let Some(path) = reference("cube_cavity3d_perturbed.vtk.gz") else {
        eprintln!("shared reference data not present; skipped");
        return;
    };
    let AnyMesh::D3(mut m) = read_mesh(&path, &ReadOptions::default()).unwrap() else {
        panic!("cube must be 3D");
    };
    let f0 = objective(&m).unwrap();
    assert!((f0 - 3.4041274).abs() < 1e-6 * 3.4041274, "f before {f0}");
    let t = std::time::Instant::now();
    let r = feasible_newton(&mut m, &NewtonOptions::default()).unwrap();
    eprintln!("{:?}", t.elapsed());
    let s = QualityStats::of(&m);
    eprintln!("{r:?}\n{}", s.table_row());
    eprintln!(
        "f after {:e}, worst q {:e}, iterations {}, CG {}",
        r.f_after, s.max, r.iterations, r.cg_iterations
    );
    assert!(
        (r.f_after - 1.4383291).abs() < 1e-5 * 1.4383291,
        "f after {}",
        r.f_after
    );
    assert_eq!(s.inverted, 0);
}
