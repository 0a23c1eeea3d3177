//! Round trips of the reference meshes through every format ventrack writes: the mesh
//! read back equals the mesh written (points bit for bit, cells, regions, boundary ids), and the
//! boundary written as a surface encloses the mesh's measure.

use crate::common;

use std::path::{Path, PathBuf};
use ventrack::geometry::{Dim, Dimension, Mesh};
use ventrack::io::{
    read_mesh, read_surface, write_legacy_vtk, write_mesh, write_surface, AnyMesh, AnySurface,
    Fields, ReadOptions, VtuOptions,
};

/// A reference mesh shipped in `data/meshes`.
fn reference(name: &str) -> Option<PathBuf> {
    Some(common::shipped_mesh(name))
}

fn same<const D: usize>(a: &AnyMesh, m: &Mesh<D>) -> bool {
    match a {
        AnyMesh::D2(x) => D == 2 && format!("{x:?}") == format!("{m:?}"),
        AnyMesh::D3(x) => D == 3 && format!("{x:?}") == format!("{m:?}"),
    }
}

fn round_trip<const D: usize>(m: &Mesh<D>, dir: &Path)
where
    Dim<D>: Dimension<D>,
{
    let o = ReadOptions::default();
    for (name, compress) in [("a.vtu", false), ("b.vtu", true), ("c.vtk", false)] {
        let f = dir.join(name);
        let fields = Fields::default().point("displacement", vec![0.25; m.n_points() * D], D);
        write_mesh(&f, m, &fields, &VtuOptions { compress }).unwrap();
        assert!(same(&read_mesh(&f, &o).unwrap(), m), "{name} differs");
    }
    // gzip-compressed legacy file.
    let gz = dir.join("d.vtk.gz");
    let plain = dir.join("d.vtk");
    write_legacy_vtk(&plain, m, &Fields::default()).unwrap();
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    std::io::Write::write_all(&mut enc, &std::fs::read(&plain).unwrap()).unwrap();
    std::fs::write(&gz, enc.finish().unwrap()).unwrap();
    assert!(same(&read_mesh(&gz, &o).unwrap(), m));
    // The boundary as a surface, through VTP and OBJ.
    let single_region = m.regions.iter().all(|&r| r == m.regions[0]);
    for name in ["s.vtp", "s.obj"] {
        let f = dir.join(name);
        let facets = m.boundary_facets();
        let s = ventrack::geometry::Surface::<D>::new(m.points.clone(), facets).unwrap();
        write_surface(&f, &s, &Fields::default()).unwrap();
        let (n, closed, measure) = match read_surface(&f).unwrap() {
            AnySurface::D2(r) => (
                r.n_facets(),
                r.is_closed_and_oriented(),
                r.enclosed_measure(),
            ),
            AnySurface::D3(r) => (
                r.n_facets(),
                r.is_closed_and_oriented(),
                r.enclosed_measure(),
            ),
        };
        assert_eq!(n, s.n_facets(), "{name}");
        if single_region {
            assert!(closed, "{name}: boundary not closed");
            let v = m.measure(None);
            assert!((measure - v).abs() <= 1e-9 * v, "{name}: {measure} vs {v}");
        }
    }
}

#[test]
fn reference_meshes_survive_every_format() {
    let dir = tempfile::tempdir().unwrap();
    for name in [
        "annulus2d_perturbed.vtk.gz",
        "cube_cavity3d_perturbed.vtk.gz",
    ] {
        let Some(p) = reference(name) else {
            eprintln!("shared reference data not present; skipped");
            return;
        };
        match read_mesh(&p, &ReadOptions::default()).unwrap() {
            AnyMesh::D2(m) => round_trip(&m, dir.path()),
            AnyMesh::D3(m) => round_trip(&m, dir.path()),
        }
    }
}
