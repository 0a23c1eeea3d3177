//! `ventrack improve` end to end: the paper's table, exit codes, bad inputs, and the input file
//! left untouched.

use std::path::Path;
use std::process::{Command, Output};
use ventrack::geometry::{Mesh, Point};
use ventrack::io::{read_mesh, write_legacy_vtk, AnyMesh, Fields, ReadOptions};

fn ventrack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ventrack"))
        .args(args)
        .output()
        .expect("run ventrack")
}

/// A 6 x 6 square grid with its interior vertices moved.
fn distorted() -> Mesh<2> {
    let n = 6u32;
    let mut p = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let mut x = Point::<2>::new(i as f64, j as f64) / n as f64;
            if i > 0 && i < n && j > 0 && j < n {
                let s = ((i * 5 + j * 3) % 7) as f64 / 6.0 - 0.5;
                x += Point::<2>::new(0.25 * s, -0.2 * s) / n as f64;
            }
            p.push(x);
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

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn improves_a_mesh_and_prints_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.vtk");
    let m = distorted();
    write_legacy_vtk(&input, &m, &Fields::default()).unwrap();
    let bytes = std::fs::read(&input).unwrap();
    for method in ["newton", "ps", "all"] {
        let out = dir.path().join(format!("out_{method}.vtk"));
        let o = ventrack(&["improve", s(&input), s(&out), "--method", method]);
        let text = String::from_utf8_lossy(&o.stdout);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{method}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            text.contains("| before |") && text.contains("| after |"),
            "{text}"
        );
        let AnyMesh::D2(r) = read_mesh(&out, &ReadOptions::default()).unwrap() else {
            panic!("2D expected");
        };
        let (qa, qb) = (
            ventrack::quality::QualityStats::of(&m),
            ventrack::quality::QualityStats::of(&r),
        );
        assert!(
            qb.max < qa.max && qb.inverted == 0,
            "{method}: {qa:?} {qb:?}"
        );
        for p in m.prescribed() {
            assert!((r.points[p] - m.points[p]).norm() < 1e-12);
        }
    }
    assert_eq!(std::fs::read(&input).unwrap(), bytes, "input changed");
    let vtu = dir.path().join("out.vtu");
    let o = ventrack(&["improve", s(&input), s(&vtu), "--quiet"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(o.stdout.is_empty() && vtu.exists());
}

#[test]
fn bad_inputs_exit_2_and_leave_the_input() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.vtk");
    write_legacy_vtk(&input, &distorted(), &Fields::default()).unwrap();
    let bytes = std::fs::read(&input).unwrap();
    // The output would overwrite the input.
    let o = ventrack(&["improve", s(&input), s(&input)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("overwrite the input"));
    assert_eq!(std::fs::read(&input).unwrap(), bytes);
    // Unknown method, bad tolerance.
    let out = dir.path().join("o.vtk");
    let o = ventrack(&["improve", s(&input), s(&out), "--method", "simplex"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown improvement method"));
    let o = ventrack(&["improve", s(&input), s(&out), "--tol", "-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
    // NaN coordinates: a clear message naming the file, no panic.
    let text = String::from_utf8(bytes.clone()).unwrap();
    let nan = dir.path().join("nan.vtk");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let first = lines.iter().position(|l| l.starts_with("POINTS")).unwrap() + 1;
    lines[first + 10] = "nan 0.5 0".into();
    std::fs::write(&nan, lines.join("\n")).unwrap();
    let o = ventrack(&["improve", s(&nan), s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("nan.vtk") && !err.contains("panicked"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn nothing_to_do_when_every_vertex_is_fixed() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("square.vtk");
    let m = Mesh::<2>::new(
        vec![
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(1.0, 0.0),
            Point::<2>::new(1.0, 1.0),
            Point::<2>::new(0.0, 1.0),
        ],
        vec![0, 1, 2, 0, 2, 3],
        None,
        false,
    )
    .unwrap();
    write_legacy_vtk(&input, &m, &Fields::default()).unwrap();
    let out = dir.path().join("out.vtk");
    let o = ventrack(&["improve", s(&input), s(&out)]);
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).contains("nothing to do"));
}
