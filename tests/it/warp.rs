//! FEMWARP end to end: the reference annulus of the shared data (its hole rotated by 60
//! degrees, as in the reference run), and the `ventrack warp` command line with its bad inputs.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;
use ventrack::geometry::{Mesh, Point};
use ventrack::io::{read_mesh, AnyMesh, ReadOptions};
use ventrack::quality::QualityStats;
use ventrack::warp::{
    count_inverted, no_improvement, prescribed_positions, warp, Backend, Partition, SolverOptions,
    WarpOptions,
};

/// A reference mesh shipped in `data/meshes`.
fn reference(name: &str) -> Option<PathBuf> {
    Some(common::shipped_mesh(name))
}

fn annulus() -> Option<(PathBuf, Mesh<2>)> {
    let path = reference("annulus2d_unperturbed.vtk.gz")?;
    let AnyMesh::D2(m) = read_mesh(&path, &ReadOptions::default()).unwrap() else {
        panic!("annulus must be 2D");
    };
    Some((path, m))
}

/// The hole's boundary id: the component whose vertices are nearest the origin.
fn hole_id(m: &Mesh<2>) -> u32 {
    let p = (0..m.n_points())
        .filter(|&p| m.is_prescribed(p))
        .min_by(|&a, &b| m.points[a].norm().total_cmp(&m.points[b].norm()))
        .unwrap();
    m.boundary_id[p]
}

/// Targets of the prescribed vertices: the hole rotated by `deg` about its vertices' centroid.
fn rotated_hole(m: &Mesh<2>, part: &Partition, deg: f64) -> Vec<Point<2>> {
    let hole = hole_id(m);
    let ids: Vec<usize> = (0..m.n_points())
        .filter(|&p| m.boundary_id[p] == hole)
        .collect();
    let c = ids.iter().map(|&p| m.points[p]).sum::<Point<2>>() / ids.len() as f64;
    let (s, co) = deg.to_radians().sin_cos();
    part.prescribed
        .iter()
        .map(|&p| {
            let x = m.points[p as usize];
            if m.boundary_id[p as usize] == hole {
                let d = x - c;
                c + Point::<2>::new(co * d.x - s * d.y, s * d.x + co * d.y)
            } else {
                x
            }
        })
        .collect()
}

/// The conjugate-gradient tolerance of the back-end comparison. The last steps of this warp
/// solve on cells of inverse mean ratio up to 1e8, where the error of the solution is the
/// residual times a large condition number: with the default 1e-10 the back ends differ by
/// up to 2e-8 at a step, with 1e-14 by 1e-9 at most.
const RTOL: f64 = 1e-14;

#[test]
fn annulus_hole_rotated_60_degrees_stays_valid() {
    let Some((_, m0)) = annulus() else {
        eprintln!("shared reference data not present; skipped");
        return;
    };
    let part = Partition::of_mesh(&m0);
    let t = rotated_hole(&m0, &part, 60.0);
    let mut results = Vec::new();
    for backend in [Backend::Direct, Backend::Iterative] {
        let opts = WarpOptions {
            solver: SolverOptions {
                backend,
                rtol: RTOL,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut mesh = m0.clone();
        let mut written = 0;
        let mut raws: Vec<Mesh<2>> = Vec::new();
        let rec = warp(
            &mut mesh,
            &part,
            std::slice::from_ref(&t),
            &opts,
            &mut no_improvement,
            &mut |_, raw, improved| {
                assert_eq!(count_inverted(&raw.points, &raw.cells), 0);
                assert_eq!(count_inverted(&improved.points, &improved.cells), 0);
                written += 1;
                raws.push(raw.clone());
                Ok(())
            },
        )
        .unwrap();
        let after = QualityStats::of(&mesh);
        eprintln!(
            "{backend:?}: {} steps, halvings {:?}, final IMR avg {:.4e} max {:.4e}",
            rec.len(),
            rec.iter().map(|r| r.halvings).collect::<Vec<_>>(),
            after.avg,
            after.max
        );
        assert_eq!(written, rec.len());
        // The full rotation inverts cells, so the step control had to act; the target is
        // reached exactly.
        assert!(rec.len() > 1 && rec[0].inverted_full_step > 0);
        assert_eq!(prescribed_positions(&mesh, &part), t);
        assert_eq!(after.inverted, 0);
        let halvings: Vec<u32> = rec.iter().map(|r| r.halvings).collect();
        results.push((halvings, raws));
    }
    // Direct and iterative back ends agree over the whole warp: the same schedule, and at
    // every step the same mesh to 1e-8 relative to the mesh size.
    assert_eq!(results[0].0, results[1].0);
    let (direct, iterative) = (&results[0].1, &results[1].1);
    assert_eq!(direct.len(), iterative.len());
    // Step by step from the same mesh: the iterative back end takes each
    // step of the direct run from the direct run's mesh before it, to the boundary it reached.
    // Each is one full step of the same linear system (the accepted fraction of a step is a
    // multiple of its full solve).
    let cg = WarpOptions {
        solver: SolverOptions {
            backend: Backend::Iterative,
            rtol: RTOL,
            ..Default::default()
        },
        ..Default::default()
    };
    for (k, want) in direct.iter().enumerate() {
        let mut mesh = if k == 0 {
            m0.clone()
        } else {
            direct[k - 1].clone()
        };
        let rec = warp(
            &mut mesh,
            &part,
            &[prescribed_positions(want, &part)],
            &cg,
            &mut no_improvement,
            &mut |_, _, _| Ok(()),
        )
        .unwrap();
        assert_eq!(rec.len(), 1, "step {}", k + 1);
        assert_eq!(rec[0].halvings, 0, "step {}", k + 1);
        let e = max_rel_diff(&mesh.points, &want.points);
        eprintln!(
            "step {}: from the same mesh, back ends differ by {e:.3e} relative",
            k + 1
        );
        assert!(
            e < 1e-8,
            "step {}: back ends differ by {e:e} relative",
            k + 1
        );
    }
    // The two runs apart: each small step re-assembles A on the mesh the last one produced, so
    // a difference at one step is carried (and amplified where cells degenerate) into every
    // later one; with conjugate gradients to RTOL the runs stay within 1e-8 of each other.
    for (k, (a, b)) in direct.iter().zip(iterative).enumerate() {
        let e = max_rel_diff(&b.points, &a.points);
        eprintln!("step {}: runs differ by {e:.3e} relative", k + 1);
        assert!(e < 1e-8, "step {}: runs differ by {e:e} relative", k + 1);
    }
}

/// The largest distance between corresponding points relative to the largest `|b|`.
fn max_rel_diff(a: &[Point<2>], b: &[Point<2>]) -> f64 {
    let scale = b.iter().map(|p| p.norm()).fold(0.0, f64::max);
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
        / scale
}

fn ventrack(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ventrack"))
        .args(args)
        .output()
        .unwrap()
}

/// Rows of a target table: vertex index and target.
type Rows = Vec<(usize, Point<2>)>;

fn write_csv(path: &Path, rows: &[(usize, Point<2>)]) {
    let mut s = String::from("id,x,y\n");
    for (id, p) in rows {
        s.push_str(&format!("{id},{:.17e},{:.17e}\n", p.x, p.y));
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn cli_warps_the_annulus_and_rejects_bad_targets() {
    let Some((path, m0)) = annulus() else {
        eprintln!("shared reference data not present; skipped");
        return;
    };
    let part = Partition::of_mesh(&m0);
    let t = rotated_hole(&m0, &part, 30.0);
    let rows: Vec<(usize, Point<2>)> = part
        .prescribed
        .iter()
        .zip(&t)
        .map(|(&p, &x)| (p as usize, x))
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("t.csv");
    write_csv(&good, &rows);
    let out = dir.path().join("out");
    let mesh = path.to_str().unwrap();
    let o = ventrack(&[
        "warp",
        "--mesh",
        mesh,
        "--targets",
        good.to_str().unwrap(),
        "--times",
        "5",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "series.pvd",
        "deformed.pvd",
        "quality.csv",
        "quality.md",
        "step_0000.vtu",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("quality.csv")).unwrap();
    // The column names of `ventrack run`'s step table.
    assert!(csv.starts_with("step,time_index,"), "{csv}");
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .contains("solve_iterations,deformed_inverted,deformed_min"));
    let steps = csv.lines().count() - 1;
    assert!(steps >= 1);
    assert!(out.join(format!("series_{steps:04}.vtu")).exists());
    let pvd = std::fs::read_to_string(out.join("series.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), steps + 1);
    assert!(pvd.contains("timestep=\"5e0\""), "{pvd}");
    // Bad inputs: each exits 2 and writes nothing.
    let interior = (0..m0.n_points()).find(|&p| !m0.is_prescribed(p)).unwrap();
    let cases: Vec<(&str, Rows, &str)> = vec![
        (
            "interior",
            [rows.clone(), vec![(interior, Point::<2>::new(0.0, 0.0))]].concat(),
            "not prescribed",
        ),
        ("missing", rows[1..].to_vec(), "no target"),
        (
            "nan",
            {
                let mut r = rows.clone();
                r[2].1.x = f64::NAN;
                r
            },
            "non-finite",
        ),
    ];
    for (name, r, msg) in cases {
        let f = dir.path().join(format!("{name}.csv"));
        write_csv(&f, &r);
        let bad_out = dir.path().join(format!("out_{name}"));
        let o = ventrack(&[
            "warp",
            "--mesh",
            mesh,
            "--targets",
            f.to_str().unwrap(),
            "--out",
            bad_out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(msg) && err.contains(f.to_str().unwrap()),
            "{name}: {err}"
        );
        assert!(!bad_out.exists(), "{name}: output written");
    }
    // With the per-step improvement (feasible Newton) the same warp succeeds.
    let o = ventrack(&[
        "warp",
        "--mesh",
        mesh,
        "--targets",
        good.to_str().unwrap(),
        "--improve",
        "newton",
        "--out",
        dir.path().join("out_newton").to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(dir.path().join("out_newton").join("series.pvd").exists());
    // A limit stops with exit 1, the valid steps kept.
    let t90 = rotated_hole(&m0, &part, 90.0);
    let rows90: Vec<(usize, Point<2>)> = part
        .prescribed
        .iter()
        .zip(&t90)
        .map(|(&p, &x)| (p as usize, x))
        .collect();
    let f = dir.path().join("t90.csv");
    write_csv(&f, &rows90);
    let lim = dir.path().join("out_limit");
    let o = ventrack(&[
        "warp",
        "--mesh",
        mesh,
        "--targets",
        f.to_str().unwrap(),
        "--max-steps",
        "3",
        "--out",
        lim.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("step limit"));
    let pvd = std::fs::read_to_string(lim.join("series.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 4);
}
