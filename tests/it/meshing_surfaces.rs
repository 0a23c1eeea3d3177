//! Closed triangle surfaces through the public API: an OBJ sphere written and read back by
//! `io`, its signed distance by `meshing::surface_level_set`, and the mesh stuffed from it
//! with the proven dihedral bounds (measured by `quality`).

use ventrack::geometry::Point;
use ventrack::image::Volume;
use ventrack::io::{read_obj, write_obj, AnySurface};
use ventrack::meshing::shapes::uv_sphere;
use ventrack::meshing::{
    is_closed, stuff, surface_level_set, GridLevelSet, LevelSet, StuffingOptions,
};
use ventrack::quality::QualityStats;

/// Every voxel of `v` with its world position.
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
fn sphere_obj_gives_its_signed_distance_and_a_bounded_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sphere.obj");
    let c = Point::<3>::new(0.3, -0.1, 0.2);
    write_obj(&path, &uv_sphere(c, 1.0, 24, 48)).unwrap();
    let s = match read_obj(&path).unwrap() {
        AnySurface::D3(s) => s,
        AnySurface::D2(_) => panic!("read as 2D"),
    };
    assert!(is_closed(&s) && s.enclosed_measure() > 0.0);
    let (h, band) = (0.05, 0.2);
    let phi = surface_level_set(&s, h, band, 4).unwrap();
    // The facets lie within the sagitta 1 - cos(pi / 24) < 0.0086 of the true sphere (the
    // chords of the 48-gon add no more), so inside the band the value is the sphere's
    // signed distance to within that; beyond it the sign is right and |phi| >= band.
    let mut in_band = 0;
    for (x, v) in voxels(&phi) {
        let exact = (x - c).norm() - 1.0;
        if exact.abs() < band - 0.01 {
            in_band += 1;
            assert!((v as f64 - exact).abs() < 0.01, "at {x:?}: {v} vs {exact}");
        } else if exact.abs() > band + 0.01 {
            assert_eq!(v < 0.0, exact < 0.0, "sign at {x:?}");
            assert!(v.abs() as f64 >= band - 1e-6, "at {x:?}: {v}");
        }
    }
    assert!(in_band > 1000);
    // The existing level-set path meshes it with the proven angle bounds and the
    // polyhedron's volume.
    let g = GridLevelSet::new(&phi).unwrap();
    assert!(g.eval(&c) < -0.9 && g.eval(&(c + Point::<3>::new(1.1, 0.0, 0.0))) > 0.0);
    let opts = StuffingOptions {
        size: 0.15,
        ..Default::default()
    };
    let m = stuff(&g, &opts).unwrap();
    let q = QualityStats::of(&m);
    assert!(q.min_angle >= 10.7 && q.max_angle <= 164.8, "{q:?}");
    let rel = (m.measure(None) - s.enclosed_measure()).abs() / s.enclosed_measure();
    assert!(rel < 0.03, "volume off by {rel}");
}
