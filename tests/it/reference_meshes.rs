//! The shipped reference meshes load as valid, positively oriented meshes whose
//! prescribed vertices are the ones flagged `fixed`.

use crate::common;

use std::path::PathBuf;
use ventrack::io::{read_mesh, AnyMesh, ReadOptions};

/// A reference mesh shipped in `data/meshes`.
fn reference(name: &str) -> Option<PathBuf> {
    Some(common::shipped_mesh(name))
}

#[test]
fn annulus_and_cube_load() {
    let Some(a) = reference("annulus2d_unperturbed.vtk.gz") else {
        eprintln!("shared reference data not present; skipped");
        return;
    };
    let AnyMesh::D2(m) = read_mesh(&a, &ReadOptions::default()).unwrap() else {
        panic!("annulus must be 2D");
    };
    assert_eq!((m.n_points(), m.n_cells()), (4641, 8946));
    assert_eq!(m.prescribed().len(), 336);
    assert_eq!(m.orientation().negative, 0);
    // Two boundary components: the outer circle and the elliptical hole.
    assert_eq!(m.boundary_id.iter().max(), Some(&2));
    let c = reference("cube_cavity3d_perturbed.vtk.gz").unwrap();
    let AnyMesh::D3(m) = read_mesh(&c, &ReadOptions::default()).unwrap() else {
        panic!("cube must be 3D");
    };
    assert_eq!((m.n_points(), m.n_cells()), (24690, 130996));
    assert_eq!(m.prescribed().len(), 7149);
    assert_eq!(m.orientation().negative, 0);
}
