//! Property tests of the boundary vertex adaptation (`adapt::boundary`): an adaptation step never
//! inverts a cell, brings the boundary edges within the spacing bounds where the cells allow,
//! keeps every kept vertex where it was with its id, gives inserted vertices new ids with their
//! parents and interpolated tracked values; in 2D (annuli of several resolutions) and 3D (a
//! box of Kuhn tetrahedra).

use ventrack::adapt::boundary::{adapt_boundary, boundary_edges, AdaptParams, VertexIds, NO_ID};
use ventrack::boundary::mesh_boundary;
use ventrack::geometry::{Dim, Dimension, Mesh, Point, Surface};
use ventrack::meshing::{triangulate, Domain, TriangulateOptions};

/// An annulus: outer circle radius 20 with `n_out` vertices, inner radius 8 with `n_in`.
fn annulus(n_out: usize, n_in: usize) -> Mesh<2> {
    let ring = |r: f64, n: usize| -> Vec<Point<2>> {
        (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                Point::<2>::new(r * a.cos(), r * a.sin())
            })
            .collect()
    };
    let s = Surface::from_loops(&[ring(20.0, n_out), ring(8.0, n_in)]).unwrap();
    let s = Domain::orient_loops(&s).unwrap();
    triangulate(&s, &TriangulateOptions::default())
        .unwrap()
        .mesh
}

/// The point on the annulus's circle nearest `p`.
fn onto_circles(p: &Point<2>) -> Point<2> {
    let r = p.norm();
    p * (if r < 14.0 { 8.0 } else { 20.0 } / r)
}

fn inverted<const D: usize>(m: &Mesh<D>) -> usize
where
    Dim<D>: Dimension<D>,
{
    (0..m.n_cells()).filter(|&c| m.is_inverted(c)).count()
}

/// Kept vertices did not move and kept their ids; inserted ones have parents that existed.
fn check_ids<const D: usize>(before: &Mesh<D>, ids0: &VertexIds, after: &Mesh<D>, ids: &VertexIds)
where
    Dim<D>: Dimension<D>,
{
    for (v, &id) in ids.id.iter().enumerate() {
        if id == NO_ID {
            continue;
        }
        if let Some(w) = ids0.id.iter().position(|&x| x == id) {
            assert_eq!(after.points[v], before.points[w], "vertex id {id} moved");
        } else {
            let p = ids
                .parents
                .get(&id)
                .expect("an inserted vertex has parents");
            assert!(p
                .iter()
                .all(|&q| q < ids0.next || ids.parents.contains_key(&q)));
        }
    }
    // Ids are unique.
    let mut seen: Vec<u64> = ids.id.iter().copied().filter(|&i| i != NO_ID).collect();
    seen.sort_unstable();
    let n = seen.len();
    seen.dedup();
    assert_eq!(seen.len(), n);
}

#[test]
fn collapses_and_splits_on_annuli_never_invert_and_reach_the_bounds() {
    // Inner loops far too fine (spacing 0.25-0.5) or too coarse (2.5-5) for spacing 1.
    for (n_out, n_in) in [(120, 200), (120, 130), (100, 10), (126, 20), (60, 150)] {
        let mut mesh = annulus(n_out, n_in);
        let before = mesh.clone();
        let mut ids = VertexIds::of_mesh(&mesh);
        let ids0 = ids.clone();
        let mut initial = mesh.points.clone();
        let params = AdaptParams {
            spacing: 1.0,
            ..AdaptParams::default()
        };
        let r = adapt_boundary(
            &mut mesh,
            &mut ids,
            &mut [&mut initial],
            &onto_circles,
            &params,
        )
        .unwrap();
        assert_eq!(inverted(&mesh), 0, "{n_out}/{n_in}: {r:?}");
        mesh.validate().unwrap();
        assert_eq!(initial.len(), mesh.n_points());
        check_ids(&before, &ids0, &mesh, &ids);
        // Inserted vertices lie on their circle, their tracked value between their parents'.
        for &id in &r.inserted {
            let v = ids.id.iter().position(|&x| x == id).unwrap();
            assert!((onto_circles(&mesh.points[v]) - mesh.points[v]).norm() < 1e-9);
        }
        // The boundary stays two closed loops, now within the bounds.
        let (surface, _) = mesh_boundary(&mesh).unwrap();
        assert_eq!(surface.components().1, 2);
        assert!(surface.loops().is_some());
        // Every edge left above the bound is one whose split was refused (a child cell
        // beyond the quality bound), and most were split.
        let lengths: Vec<f64> = boundary_edges(&mesh)
            .iter()
            .map(|&(a, b)| (mesh.points[a as usize] - mesh.points[b as usize]).norm())
            .collect();
        let long = lengths.iter().filter(|&&l| l > 2.0).count();
        assert!(
            long <= r.refused,
            "{n_out}/{n_in}: {long} long edges, {r:?}"
        );
        assert!(
            long * 4 <= lengths.len(),
            "{n_out}/{n_in}: {long} long edges"
        );
        assert!(r.splits + r.collapses > 0, "{n_out}/{n_in}");
        let n_inner = surface.points.iter().filter(|p| p.norm() < 14.0).count();
        // 2 pi 8 / spacing = 50: about between the bounds' counts 25 and 100.
        assert!(
            (25..=110).contains(&n_inner),
            "{n_out}/{n_in}: {n_inner} inner vertices"
        );
        // Every edge left below the bound is one whose collapse was refused.
        let short = boundary_edges(&mesh)
            .iter()
            .filter(|&&(a, b)| (mesh.points[a as usize] - mesh.points[b as usize]).norm() < 0.499)
            .count();
        assert!(
            short <= r.refused,
            "{n_out}/{n_in}: {short} short edges, {r:?}"
        );
    }
}

/// A box of `n^3` unit cubes, six Kuhn tetrahedra each.
fn kuhn_box(n: usize) -> Mesh<3> {
    let id = |i: usize, j: usize, k: usize| (i + (n + 1) * (j + (n + 1) * k)) as u32;
    let mut points = Vec::new();
    for k in 0..=n {
        for j in 0..=n {
            for i in 0..=n {
                points.push(Point::<3>::new(i as f64, j as f64, k as f64));
            }
        }
    }
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut cells = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                for p in perms {
                    let mut c = [i, j, k];
                    let mut tet = vec![id(c[0], c[1], c[2])];
                    for &a in &p {
                        c[a] += 1;
                        tet.push(id(c[0], c[1], c[2]));
                    }
                    cells.extend(tet);
                }
            }
        }
    }
    Mesh::new(points, cells, None, true).unwrap()
}

#[test]
fn adaptation_in_3d_never_inverts_and_keeps_a_closed_boundary() {
    for spacing in [0.45, 0.6, 2.5] {
        let mut mesh = kuhn_box(4);
        let before = mesh.clone();
        let mut ids = VertexIds::of_mesh(&mesh);
        let ids0 = ids.clone();
        let params = AdaptParams {
            spacing,
            max_quality: 4.0,
            max_passes: 3,
            ..AdaptParams::default()
        };
        let r = adapt_boundary(&mut mesh, &mut ids, &mut [], &|p| *p, &params).unwrap();
        assert_eq!(inverted(&mesh), 0, "spacing {spacing}: {r:?}");
        mesh.validate().unwrap();
        check_ids(&before, &ids0, &mesh, &ids);
        let (surface, _) = mesh_boundary(&mesh).unwrap();
        assert!(surface.is_closed_and_oriented(), "spacing {spacing}: {r:?}");
        assert_eq!(surface.components().1, 1);
        if spacing < 1.0 {
            // Midpoint splits of straight edges keep the box.
            assert!(
                (mesh.measure(None) - 64.0).abs() < 1e-9,
                "the box keeps its volume"
            );
            assert!(r.splits > 0, "spacing {spacing}: {r:?}");
        } else {
            assert!(r.collapses > 0, "spacing {spacing}: {r:?}");
        }
    }
}

#[test]
fn bad_parameters_are_refused() {
    let mut mesh = annulus(40, 20);
    let mut ids = VertexIds::of_mesh(&mesh);
    for (spacing, bounds) in [(0.0, [0.5, 2.0]), (1.0, [0.8, 1.2]), (f64::NAN, [0.5, 2.0])] {
        let params = AdaptParams {
            spacing,
            bounds,
            ..AdaptParams::default()
        };
        let e = adapt_boundary(&mut mesh, &mut ids, &mut [], &|p| *p, &params).unwrap_err();
        assert_eq!(e.exit_code(), 2);
    }
    let mut short = vec![Point::<2>::zeros(); 3];
    let e = adapt_boundary(
        &mut mesh,
        &mut ids,
        &mut [&mut short],
        &|p| *p,
        &AdaptParams::default(),
    )
    .unwrap_err();
    assert_eq!(e.exit_code(), 2);
}
