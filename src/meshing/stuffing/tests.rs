//! Unit tests of isosurface stuffing: the lattice, the dihedral bounds of uniform, graded and
//! two-region meshes, and the refusals.

use super::lattice::Lattice;
use super::*;
use crate::meshing::implicit::ellipsoid;
use crate::Error;

/// The domain of the cavity and two-region tests: an ellipsoid, and a smaller one inside it,
/// off centre.
fn nested_ellipsoids() -> (impl LevelSet, impl LevelSet) {
    (
        ellipsoid(Point::<3>::zeros(), Point::<3>::new(1.6, 1.1, 0.9)),
        ellipsoid(
            Point::<3>::new(0.2, 0.0, 0.0),
            Point::<3>::new(0.6, 0.35, 0.3),
        ),
    )
}

mod uniform {
    use super::*;
    use crate::geometry::simplex_angles;
    use crate::meshing::implicit::{sphere, Difference};

    /// Smallest and largest dihedral angle of a mesh, degrees.
    pub(crate) fn dihedral_range(m: &Mesh<3>) -> (f64, f64) {
        (0..m.n_cells())
            .map(|c| simplex_angles(&m.cell_points(c)[..4]))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, b| {
                (a.0.min(b.0), a.1.max(b.1))
            })
    }

    fn opts(h: f64) -> StuffingOptions {
        StuffingOptions {
            size: h,
            ..Default::default()
        }
    }

    #[test]
    fn lattice_coordinates_round_trip() {
        let ls = sphere(Point::<3>::zeros(), 1.0);
        let lat = Lattice::around(&ls, &opts(0.3), 0).unwrap();
        for v in (0..lat.n_vertices as u32).step_by(7) {
            let p = lat.coords(v);
            assert!(lat.valid(p));
            assert_eq!(lat.id(p), v);
        }
        // Every edge's endpoints map back to the edge.
        for e in (0..lat.n_edges()).step_by(5) {
            let (p, q) = lat.edge_endpoints(e);
            if lat.valid(q) {
                assert_eq!(lat.edge(p, q), (e, true));
                assert_eq!(lat.edge(q, p), (e, false));
            }
        }
    }

    #[test]
    fn sphere_is_filled_with_bounded_dihedral_angles() {
        let r = 1.0;
        let m = stuff(&sphere(Point::<3>::new(0.1, -0.2, 0.05), r), &opts(0.17)).unwrap();
        let (lo, hi) = dihedral_range(&m);
        eprintln!("sphere: {} cells, dihedral {lo:.2} .. {hi:.2}", m.n_cells());
        assert!(lo >= 10.7 && hi <= 164.8, "dihedral angles {lo} .. {hi}");
        // Volume close to the ball's (the surface is inscribed in a piecewise linear way).
        let vol = m.measure(None);
        let exact = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        assert!(
            (vol - exact).abs() / exact < 0.03,
            "volume {vol} vs {exact}"
        );
        // Boundary vertices lie on the sphere, interior ones strictly inside.
        for (p, &b) in m.points.iter().zip(&m.boundary_id) {
            let d = (p - Point::<3>::new(0.1, -0.2, 0.05)).norm() - r;
            if b > 0 {
                assert!(d.abs() < 1e-6, "boundary vertex off the surface by {d}");
            } else {
                assert!(d < 0.0);
            }
        }
        assert_eq!(m.boundary_id.iter().max(), Some(&1));
        // Conforming: the boundary facets form a closed, outward surface enclosing the volume
        // (a hanging or overlapping face would show up as an open or extra boundary facet).
        let s = crate::geometry::Surface::new(m.points.clone(), m.boundary_facets()).unwrap();
        assert!(s.is_closed_and_oriented());
        assert!((s.enclosed_measure() - vol).abs() < 1e-9 * vol);
        assert_eq!(s.components().1, 1);
    }

    #[test]
    fn ellipsoid_with_cavity_has_bounded_angles_and_two_boundaries() {
        let (outer, cavity) = nested_ellipsoids();
        let d = Difference {
            outer: &outer,
            cavity: &cavity,
        };
        let m = stuff(&d, &opts(0.09)).unwrap();
        let (lo, hi) = dihedral_range(&m);
        eprintln!(
            "ellipsoid: {} cells, dihedral {lo:.2} .. {hi:.2}",
            m.n_cells()
        );
        assert!(lo >= 10.7 && hi <= 164.8, "dihedral angles {lo} .. {hi}");
        assert_eq!(m.boundary_id.iter().max(), Some(&2));
        let exact = 4.0 / 3.0 * std::f64::consts::PI * (1.6 * 1.1 * 0.9 - 0.6 * 0.35 * 0.3);
        let vol = m.measure(None);
        assert!(
            (vol - exact).abs() / exact < 0.03,
            "volume {vol} vs {exact}"
        );
    }

    #[test]
    fn bad_input_is_reported() {
        let ls = sphere(Point::<3>::zeros(), 1.0);
        let refusal = |h: f64| match stuff(&ls, &opts(h)) {
            Err(Error::Meshing(e)) if e.exit_code() == 2 => Some(e),
            _ => None,
        };
        assert!(matches!(
            refusal(0.0),
            Some(MeshingError::LatticeSize { size: 0.0 })
        ));
        assert!(matches!(
            refusal(f64::NAN),
            Some(MeshingError::LatticeSize { .. })
        ));
        assert!(matches!(
            refusal(5.0),
            Some(MeshingError::SizeLargerThanDomain { size: 5.0, .. })
        ));
        let empty = crate::meshing::implicit::FnLevelSet {
            f: |_: &Point<3>| 1.0,
            lo: Point::<3>::zeros(),
            hi: Point::<3>::repeat(1.0),
        };
        let e = stuff(&empty, &opts(0.2)).unwrap_err();
        assert!(
            matches!(e, Error::Meshing(MeshingError::EmptyDomain)),
            "{e}"
        );
        assert_eq!(e.exit_code(), 2);
    }
}

mod graded {
    use super::uniform::dihedral_range;
    use super::*;
    use crate::geometry::{simplex_angles, Surface};
    use crate::meshing::implicit::{sphere, Difference};
    use crate::meshing::{CSF, TISSUE};
    use std::collections::BTreeSet;

    /// The boundary facets of a mesh as sets of rounded coordinates (comparable across
    /// meshes whose vertices are numbered differently).
    /// A facet by its corners' coordinates (rounded to 1e-9, sorted), comparable across meshes
    /// whose vertices are numbered differently.
    fn facet_key(m: &Mesh<3>, f: [u32; 3]) -> [[i64; 3]; 3] {
        let mut k = f.map(|v| {
            let p = m.points[v as usize];
            [p.x, p.y, p.z].map(|x| (x * 1e9).round() as i64)
        });
        k.sort_unstable();
        k
    }

    fn boundary(m: &Mesh<3>) -> BTreeSet<[[i64; 3]; 3]> {
        m.boundary_facets()
            .chunks(3)
            .map(|f| facet_key(m, [f[0], f[1], f[2]]))
            .collect()
    }

    /// The graded mesh and the all-fine mesh of the same lattice: the same boundary, the same
    /// volume, fewer cells; the graded one conforms (its boundary is one closed surface).
    fn compare(phi: &dyn LevelSet, h: f64, grade: f64) -> (Mesh<3>, Mesh<3>) {
        let o = StuffingOptions {
            size: h,
            grade,
            ..Default::default()
        };
        let levels = graded_levels(&o, &(phi.bounds().1 - phi.bounds().0));
        assert!(levels >= 2, "{levels} levels");
        let graded = stuff_levels(phi, &o, levels).unwrap();
        let fine = stuff_levels(phi, &StuffingOptions { grade: 0.0, ..o }, levels).unwrap();
        assert_eq!(boundary(&graded), boundary(&fine));
        let (vg, vf) = (graded.measure(None), fine.measure(None));
        assert!((vg - vf).abs() < 1e-9 * vf, "volume {vg} vs {vf}");
        assert!(graded.n_cells() < fine.n_cells());
        let s = Surface::new(graded.points.clone(), graded.boundary_facets()).unwrap();
        assert!(s.is_closed_and_oriented());
        assert!((s.enclosed_measure() - vg).abs() < 1e-9 * vg);
        (graded, fine)
    }

    /// The dihedral range of the cells with no vertex on the boundary and of the rest.
    pub(super) fn ranges(m: &Mesh<3>) -> ((f64, f64), (f64, f64)) {
        let mut inner = (f64::INFINITY, f64::NEG_INFINITY);
        let mut outer = inner;
        for c in 0..m.n_cells() {
            let (a, b) = simplex_angles(&m.cell_points(c)[..4]);
            let r = if m.cell(c).iter().any(|&v| m.boundary_id[v as usize] > 0) {
                &mut outer
            } else {
                &mut inner
            };
            *r = (r.0.min(a), r.1.max(b));
        }
        (inner, outer)
    }

    #[test]
    fn graded_sphere_keeps_the_uniform_boundary_with_fewer_cells() {
        let phi = sphere(Point::<3>::new(0.05, -0.1, 0.02), 1.0);
        let (g, f) = compare(&phi, 0.05, 2.0);
        let (lo, hi) = dihedral_range(&g);
        let (inner, outer) = ranges(&g);
        eprintln!(
            "graded sphere: {} cells (all fine: {}), dihedral {lo:.2} .. {hi:.2}; cells off the \
             boundary {:.2} .. {:.2}, on it {:.2} .. {:.2}",
            g.n_cells(),
            f.n_cells(),
            inner.0,
            inner.1,
            outer.0,
            outer.1
        );
        assert!(outer.0 >= 10.7 && outer.1 <= 164.8);
        assert!(lo >= 10.7 && hi <= 164.8);
        assert!(inner.0 >= TRANSITION_MIN_DIHEDRAL - 1e-9 && inner.1 <= TRANSITION_MAX_DIHEDRAL);
        assert!((g.n_cells() as f64) < 0.6 * f.n_cells() as f64);
    }

    #[test]
    fn graded_ellipsoid_with_cavity_keeps_the_uniform_boundary() {
        let (outer, cavity) = nested_ellipsoids();
        let d = Difference {
            outer: &outer,
            cavity: &cavity,
        };
        let (g, f) = compare(&d, 0.04, 1.0);
        let (lo, hi) = dihedral_range(&g);
        eprintln!(
            "graded ellipsoid with a cavity: {} cells (all fine: {}), dihedral {lo:.2} .. {hi:.2}",
            g.n_cells(),
            f.n_cells()
        );
        assert!(lo >= 10.7 && hi <= 164.8);
        assert_eq!(g.boundary_id.iter().max(), Some(&2));
    }

    /// The facets between the two regions, as coordinate sets.
    fn interface(m: &Mesh<3>) -> BTreeSet<[[i64; 3]; 3]> {
        let mut seen = std::collections::HashMap::new();
        for c in 0..m.n_cells() {
            let cell = m.cell(c);
            for f in [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]] {
                seen.entry(facet_key(m, f.map(|i| cell[i])))
                    .or_insert_with(Vec::new)
                    .push(m.regions[c]);
            }
        }
        seen.into_iter()
            .filter(|(_, r)| r.len() == 2 && r[0] != r[1])
            .map(|(k, _)| k)
            .collect()
    }

    #[test]
    fn graded_two_regions_keep_the_uniform_boundary_and_interface() {
        let (outer, inner) = nested_ellipsoids();
        let o = StuffingOptions {
            size: 0.04,
            grade: 1.0,
            ..Default::default()
        };
        let levels = graded_levels(&o, &(outer.bounds().1 - outer.bounds().0));
        assert!(levels >= 2);
        let g = stuff_regions_levels(&outer, &inner, &o, levels).unwrap();
        let f = stuff_regions_levels(&outer, &inner, &StuffingOptions { grade: 0.0, ..o }, levels)
            .unwrap();
        assert_eq!(boundary(&g), boundary(&f));
        assert_eq!(interface(&g), interface(&f));
        for r in [TISSUE, CSF] {
            let (vg, vf) = (g.measure(Some(r)), f.measure(Some(r)));
            assert!((vg - vf).abs() < 1e-9 * vf, "region {r}: {vg} vs {vf}");
        }
        assert!(g.n_cells() < f.n_cells());
        let (lo, hi) = dihedral_range(&g);
        eprintln!(
            "graded two regions: {} cells (all fine: {}), dihedral {lo:.2} .. {hi:.2}",
            g.n_cells(),
            f.n_cells()
        );
        assert!(lo >= 10.7 && hi <= 164.8);
        let s = Surface::new(g.points.clone(), g.boundary_facets()).unwrap();
        assert!(s.is_closed_and_oriented());
    }

    #[test]
    fn bad_grades_are_refused() {
        let phi = sphere(Point::<3>::zeros(), 1.0);
        for grade in [-1.0, f64::NAN, f64::INFINITY] {
            let o = StuffingOptions {
                size: 0.2,
                grade,
                ..Default::default()
            };
            let e = stuff(&phi, &o).unwrap_err();
            assert!(
                matches!(e, Error::Meshing(MeshingError::Grade { .. })),
                "{e}"
            );
            assert_eq!(e.exit_code(), 2);
        }
    }
}

mod stress {
    use super::graded::ranges;
    use super::uniform::dihedral_range;
    use super::*;
    use crate::meshing::implicit::{ellipsoid, Difference};
    use rand::{Rng, SeedableRng};

    /// A random centre in the unit cube and semi-axes in `[lo, 1.5)`.
    fn random_ellipsoid(rng: &mut impl Rng, lo: f64) -> (Point<3>, Point<3>) {
        let c = Point::<3>::new(rng.gen(), rng.gen(), rng.gen());
        let r = Point::<3>::new(
            rng.gen_range(lo..1.5),
            rng.gen_range(lo..1.5),
            rng.gen_range(lo..1.5),
        );
        (c, r)
    }

    /// A random ellipsoid (semi-axes from `lo`) less a concentric cavity scaled by a factor
    /// drawn from `scale`, stuffed with the options `opts` draws next.
    fn random_cavity_mesh<R: Rng>(
        rng: &mut R,
        lo: f64,
        scale: std::ops::Range<f64>,
        opts: impl FnOnce(&mut R) -> StuffingOptions,
    ) -> Mesh<3> {
        let (c, r) = random_ellipsoid(rng, lo);
        let outer = ellipsoid(c, r);
        let cavity = ellipsoid(c, r * rng.gen_range(scale));
        let d = Difference {
            outer: &outer,
            cavity: &cavity,
        };
        stuff(&d, &opts(rng)).unwrap()
    }

    #[test]
    fn random_ellipsoids_with_cavities_keep_the_dihedral_bound() {
        // Random shapes and lattice offsets exercise every stencil and snapping pattern.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut cells = 0;
        for _ in 0..20 {
            let m = random_cavity_mesh(&mut rng, 0.6, 0.2..0.5, |rng| StuffingOptions {
                size: rng.gen_range(0.07..0.2),
                ..Default::default()
            });
            let (a, b) = dihedral_range(&m);
            lo = lo.min(a);
            hi = hi.max(b);
            cells += m.n_cells();
        }
        eprintln!("random: {cells} cells, dihedral {lo:.2} .. {hi:.2}");
        assert!(lo >= 10.7 && hi <= 164.8, "dihedral angles {lo} .. {hi}");
    }

    #[test]
    fn random_graded_meshes_keep_the_uniform_bound() {
        // Random shapes, grades and lattice offsets: the cells on the boundary come from the
        // uniform stencils, the others are lattice or transition cells of fixed shapes.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut tlo, mut thi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut cells, mut points) = (0, 0);
        for _ in 0..12 {
            let m = random_cavity_mesh(&mut rng, 0.8, 0.15..0.3, |rng| StuffingOptions {
                size: rng.gen_range(0.03..0.06),
                grade: rng.gen_range(0.3..3.0),
                ..Default::default()
            });
            let (inner, on) = ranges(&m);
            (lo, hi) = (lo.min(inner.0).min(on.0), hi.max(inner.1).max(on.1));
            (tlo, thi) = (tlo.min(inner.0), thi.max(inner.1));
            cells += m.n_cells();
            points += m.points.len();
        }
        eprintln!(
            "random graded: {cells} cells ({points} vertices), dihedral {lo:.2} .. {hi:.2}; off \
             the boundary {tlo:.3} .. {thi:.3}"
        );
        assert!(lo >= 10.7 && hi <= 164.8, "dihedral angles {lo} .. {hi}");
        assert!(
            tlo >= TRANSITION_MIN_DIHEDRAL - 1e-9 && thi <= TRANSITION_MAX_DIHEDRAL,
            "transition cells {tlo} .. {thi}"
        );
    }

    #[test]
    fn random_two_region_meshes_keep_the_dihedral_bound() {
        // The bound holds for every cell but the lattice tetrahedra with all four vertices
        // snapped onto the interface (kept so that no void opens between the regions).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut lo_all, mut hi_all) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut cells, mut flat) = (0, 0);
        for _ in 0..15 {
            let (c, r) = random_ellipsoid(&mut rng, 0.6);
            let outer = ellipsoid(c, r);
            let inner = ellipsoid(c, r * rng.gen_range(0.2..0.6));
            let m = super::stuff_regions(
                &outer,
                &inner,
                &StuffingOptions {
                    size: rng.gen_range(0.07..0.15),
                    ..Default::default()
                },
            )
            .unwrap();
            for k in 0..m.n_cells() {
                let x = m.cell_points(k);
                let (a, b) = crate::geometry::simplex_angles(&x[..4]);
                lo_all = lo_all.min(a);
                hi_all = hi_all.max(b);
                if x[..4].iter().all(|p| inner.eval(p).abs() < 1e-9) {
                    flat += 1;
                } else {
                    lo = lo.min(a);
                    hi = hi.max(b);
                }
            }
            cells += m.n_cells();
        }
        eprintln!(
            "random two-region: {cells} cells, dihedral {lo:.2} .. {hi:.2}; with the {flat} \
             cells on the interface {lo_all:.2} .. {hi_all:.2}"
        );
        assert!(lo >= 10.7 && hi <= 164.8, "dihedral angles {lo} .. {hi}");
        assert!(lo_all > 0.0 && (flat as f64) < 1e-3 * cells as f64);
    }
}

mod two_regions {
    use super::uniform::dihedral_range;
    use super::*;

    #[test]
    fn tissue_and_csf_share_a_conforming_interface() {
        let (outer, inner) = nested_ellipsoids();
        let m = stuff_regions(
            &outer,
            &inner,
            &StuffingOptions {
                size: 0.09,
                ..Default::default()
            },
        )
        .unwrap();
        let (lo, hi) = dihedral_range(&m);
        eprintln!(
            "two regions: {} cells, dihedral {lo:.2} .. {hi:.2}",
            m.n_cells()
        );
        assert!(lo >= 10.7 && hi <= 164.8, "dihedral angles {lo} .. {hi}");
        let pi43 = 4.0 / 3.0 * std::f64::consts::PI;
        let (v1, v2) = (m.measure(Some(TISSUE)), m.measure(Some(CSF)));
        let (e1, e2) = (
            pi43 * (1.6 * 1.1 * 0.9 - 0.6 * 0.35 * 0.3),
            pi43 * 0.6 * 0.35 * 0.3,
        );
        assert!(
            (v1 - e1).abs() / e1 < 0.03 && (v2 - e2).abs() / e2 < 0.05,
            "{v1} {v2}"
        );
        // Every facet with one cell is on the outer surface; every facet between regions on the
        // inner one: no hanging face inside (a non-conforming interface would leave facets of
        // one cell on the inner surface).
        let mut count = std::collections::HashMap::new();
        for c in 0..m.n_cells() {
            let cell = m.cell(c);
            for f in [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]] {
                let mut k = f.map(|i| cell[i]);
                k.sort_unstable();
                count.entry(k).or_insert_with(Vec::new).push(m.regions[c]);
            }
        }
        let (mut n_outer, mut n_interface) = (0, 0);
        for (k, r) in &count {
            let on = |f: &dyn LevelSet| {
                k.iter()
                    .all(|&v| f.eval(&m.points[v as usize]).abs() < 1e-6)
            };
            match r.len() {
                1 => {
                    assert!(on(&outer), "a one-cell facet off the outer surface");
                    n_outer += 1;
                }
                2 if r[0] != r[1] => {
                    assert!(on(&inner), "an interface facet off the inner surface");
                    n_interface += 1;
                }
                2 => {}
                _ => panic!("a facet in {} cells", r.len()),
            }
        }
        assert!(n_outer > 100 && n_interface > 100);
        // Two boundary components: the outer surface and the interface.
        assert_eq!(m.boundary_id.iter().max(), Some(&2));
        for (p, &b) in m.points.iter().zip(&m.boundary_id) {
            if b == 0 {
                assert!(outer.eval(p) < 0.0 && inner.eval(p).abs() > 1e-9);
            }
        }
    }
}
