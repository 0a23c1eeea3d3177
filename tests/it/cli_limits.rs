//! Commands that used to blow up or mislead on small inputs: `improve` pointed to a
//! `--fix-orientation` it did not accept; `mesh` on a finely sampled circle made a uniform mesh
//! of (boundary points)^2 cells; a warp toward an unreachable target wrote a file pair per tiny
//! step until a limit (it now stops once its pace shows that the step limit comes first).

use std::path::Path;

use crate::common::{s, ventrack};

/// A VTU with two triangles, the second listed clockwise (mixed orientation).
const MIXED: &str = r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian">
  <UnstructuredGrid>
    <Piece NumberOfPoints="4" NumberOfCells="2">
      <Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0 1 1 0</DataArray></Points>
      <Cells>
        <DataArray type="Int64" Name="connectivity" format="ascii">0 1 2 1 2 3</DataArray>
        <DataArray type="Int64" Name="offsets" format="ascii">3 6</DataArray>
        <DataArray type="UInt8" Name="types" format="ascii">5 5</DataArray>
      </Cells>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
"#;

#[test]
fn improve_takes_the_fix_orientation_it_tells_the_user_to_pass() {
    let dir = tempfile::tempdir().unwrap();
    let mixed = dir.path().join("mixed.vtu");
    std::fs::write(&mixed, MIXED).unwrap();
    let out = dir.path().join("out.vtu");
    let (code, _, err) = ventrack(&["improve", s(&mixed), "-o", s(&out)]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("mixed.vtu") && err.contains("--fix-orientation"),
        "{err}"
    );
    let (code, _, err) = ventrack(&["improve", s(&mixed), "-o", s(&out), "--fix-orientation"]);
    assert_eq!(code, 0, "{err}");
    let m = ventrack::io::read_mesh_d::<2>(&out, &Default::default()).unwrap();
    assert_eq!(m.n_cells(), 2);
    assert!(
        (0..m.n_cells()).all(|c| m.cell_det(c) > 0.0),
        "every cell positive"
    );
}

/// A circle of radius 1 sampled by `n` points, as a boundary CSV.
fn circle(dir: &Path, n: usize) -> std::path::PathBuf {
    let mut text = String::from("loop,x,y\n");
    for i in 0..n {
        let a = std::f64::consts::TAU * i as f64 / n as f64;
        text += &format!("0,{:?},{:?}\n", a.cos(), a.sin());
    }
    let path = dir.join(format!("circle{n}.csv"));
    std::fs::write(&path, text).unwrap();
    path
}

fn cells_of(mesh: &Path) -> usize {
    ventrack::io::read_mesh_d::<2>(mesh, &Default::default())
        .unwrap()
        .n_cells()
}

#[test]
fn mesh_by_default_grows_with_the_boundary_not_its_square() {
    let dir = tempfile::tempdir().unwrap();
    let mut counts = Vec::new();
    for n in [500, 2000] {
        let out = dir.path().join(format!("m{n}.vtu"));
        let (code, _, err) = ventrack(
            &["mesh", "-q", "--boundary", s(&circle(dir.path(), n))]
                .into_iter()
                .chain(["--out", s(&out)])
                .collect::<Vec<_>>(),
        );
        assert_eq!(code, 0, "{err}");
        counts.push(cells_of(&out));
    }
    // Edge length h = 2 pi / n at the boundary, growing inside: a bounded number of cells per
    // boundary point (a uniform mesh has about (n / 2 pi)^2 pi / (sqrt(3) / 4) ~ 0.37 n^2).
    for (n, c) in [500usize, 2000].iter().zip(&counts) {
        assert!(*c <= 30 * n, "{c} cells for {n} boundary points");
    }
    assert!(counts[1] < 6 * counts[0], "near-linear growth: {counts:?}");
}

#[test]
fn a_uniform_mesh_beyond_the_memory_budget_is_refused_before_refinement() {
    let dir = tempfile::tempdir().unwrap();
    let csv = circle(dir.path(), 100);
    let out = dir.path().join("m.vtu");
    let args = [
        "--max-memory",
        "10M",
        "mesh",
        "--boundary",
        s(&csv),
        "--size",
        "0.001",
        "--grade",
        "0",
        "--out",
        s(&out),
    ];
    let (code, _, err) = ventrack(&args);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("circle100.csv") && err.contains("--max-memory") && err.contains("triangles"),
        "names the file, the figure and the budget: {err}"
    );
    assert!(!out.exists());
}

/// A 50-vertex square mesh and a target moving one boundary vertex by `dy` across the square
/// and beyond: unreachable without inverting a cell.
fn square_and_far_target(dir: &Path, dy: f64) -> (std::path::PathBuf, std::path::PathBuf) {
    let n = 6;
    // Counter-clockwise: the bottom side, the right, the top, the left; vertex 3 is (0.5, 0).
    let side = |k: usize, f: f64| [(f, 0.0), (1.0, f), (1.0 - f, 1.0), (0.0, 1.0 - f)][k];
    let pts: Vec<(f64, f64)> = (0..4)
        .flat_map(|k| (0..n).map(move |i| side(k, i as f64 / n as f64)))
        .collect();
    let csv = dir.join("square.csv");
    let mut text = String::from("loop,x,y\n");
    for (x, y) in &pts {
        text += &format!("0,{x:?},{y:?}\n");
    }
    std::fs::write(&csv, text).unwrap();
    let mesh = dir.join("square.vtu");
    let args = ["mesh", "-q", "--boundary", s(&csv), "--size", "0.25"];
    let (code, _, err) =
        ventrack(&[&args[..], &["--grade", "0", "--force", "--out", s(&mesh)]].concat());
    assert_eq!(code, 0, "{err}");
    let m = ventrack::io::read_mesh_d::<2>(&mesh, &Default::default()).unwrap();
    assert!(m.n_points() < 60, "a small mesh: {}", m.n_points());
    let mut target = String::from("id,x,y\n");
    for (id, p) in m.points.iter().enumerate().take(pts.len()) {
        let y = if id == 3 { p.y + dy } else { p.y };
        target += &format!("{id},{:?},{y:?}\n", p.x);
    }
    let t = dir.join(format!("target{dy}.csv"));
    std::fs::write(&t, target).unwrap();
    (mesh, t)
}

#[test]
fn a_warp_toward_an_unreachable_target_stops_at_a_limit_with_bounded_files() {
    let dir = tempfile::tempdir().unwrap();
    for (dy, max_steps, limit) in [(2.5, "10", "--max-steps"), (5.0, "200", "stalled")] {
        let (mesh, target) = square_and_far_target(dir.path(), dy);
        let out = dir.path().join(format!("w{max_steps}"));
        let args = ["warp", "-q", "--mesh", s(&mesh), "--targets", s(&target)];
        let more = ["--max-steps", max_steps, "--out", s(&out)];
        let (code, _, err) = ventrack(&[&args[..], &more[..]].concat());
        assert_eq!(code, 1, "a limit reached: {err}");
        assert!(err.contains(limit), "names the limit: {err}");
        let files = std::fs::read_dir(&out).unwrap().count();
        let steps: usize = max_steps.parse().unwrap();
        // Two files per accepted step (FEMWARP's and the improved mesh), the initial mesh,
        // the two series and the step table (CSV and Markdown).
        assert!(
            files <= 2 * steps + 5,
            "{files} files for at most {steps} steps"
        );
        // Stalled: it stops as soon as its pace makes the target unreachable, within tens of
        // steps, not after the hundreds of ever smaller ones before the halving limit.
        assert!(files <= 2 * 60 + 5, "{files} files");
    }
}
