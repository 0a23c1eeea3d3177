//! The command-line bugs of the outputs issue, each fixed: a scenario that is not TOML, targets
//! given as a surface, as a mesh with inverted interior cells and as a 2D table with a zero z
//! column, and `improve --help` naming every format it reads.

use std::path::{Path, PathBuf};
use std::process::Command;
use ventrack::geometry::{Mesh, Point, Surface};
use ventrack::io::{self, Fields, ReadOptions};
use ventrack::warp::Partition;

fn ventrack(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_ventrack"))
        .args(args)
        .output()
        .unwrap();
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (
        o.status.code().unwrap_or(-1),
        text(&o.stdout),
        text(&o.stderr),
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn annulus() -> (PathBuf, Mesh<2>) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/meshes/annulus2d_unperturbed.vtk.gz");
    let m = io::read_mesh_d::<2>(&p, &ReadOptions::default()).unwrap();
    (p, m)
}

/// The prescribed vertices' targets: the mesh scaled by 1.02 about the origin.
fn targets(m: &Mesh<2>) -> (Partition, Vec<Point<2>>) {
    let part = Partition::of_mesh(m);
    let t = part
        .prescribed
        .iter()
        .map(|&p| m.points[p as usize] * 1.02)
        .collect();
    (part, t)
}

/// The last mesh of a warp's series.
fn last_mesh(out: &Path) -> Mesh<2> {
    let pvd = std::fs::read_to_string(out.join("series.pvd")).unwrap();
    let last = pvd.split("file=\"").last().unwrap();
    let file = out.join(&last[..last.find('"').unwrap()]);
    io::read_mesh_d::<2>(&file, &ReadOptions::default()).unwrap()
}

fn warped_to(out: &Path, part: &Partition, t: &[Point<2>]) {
    let m = last_mesh(out);
    for (k, &p) in part.prescribed.iter().enumerate() {
        assert!((m.points[p as usize] - t[k]).norm() < 1e-9, "vertex {p}");
    }
}

#[test]
fn a_scenario_that_is_not_toml_is_bad_input() {
    let image = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/phantom2d/image_t0.png");
    let (code, _, err) = ventrack(&["run", s(&image)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("expected a scenario .toml"), "{err}");
    assert!(!err.contains("UTF-8"), "{err}");
}

#[test]
fn a_surface_holding_the_prescribed_vertices_in_order_is_a_target() {
    let dir = tempfile::tempdir().unwrap();
    let (mesh, m) = annulus();
    let (part, t) = targets(&m);
    // The mesh's boundary edges, numbered by prescribed slot (as a run's boundary file).
    let facets: Vec<u32> = (m.boundary_facets().iter())
        .map(|&v| part.slot[v as usize])
        .collect();
    let surface = Surface::<2>::new(t.clone(), facets.clone()).unwrap();
    let vtp = dir.path().join("boundary_001.vtp");
    io::write_vtp(&vtp, &surface, &Fields::default()).unwrap();
    let out = dir.path().join("out");
    let (code, _, err) = ventrack(&[
        "warp",
        "--mesh",
        s(&mesh),
        "--targets",
        s(&vtp),
        "--out",
        s(&out),
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    warped_to(&out, &part, &t);
    // One point too few is refused, naming the file.
    let short = Surface::<2>::new(t[..t.len() - 1].to_vec(), vec![0, 1, 1, 2, 2, 0]).unwrap();
    io::write_vtp(&vtp, &short, &Fields::default()).unwrap();
    let (code, _, err) = ventrack(&[
        "warp",
        "--mesh",
        s(&mesh),
        "--targets",
        s(&vtp),
        "--out",
        s(&out),
        "--force",
        "-q",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("boundary_001.vtp") && err.contains("prescribed"),
        "{err}"
    );
    // The right count in another order (its facets are then not the mesh's) is refused too.
    let n = t.len() as u32;
    let reversed = Surface::<2>::new(
        t.iter().rev().copied().collect(),
        facets.iter().map(|&i| n - 1 - i).collect(),
    )
    .unwrap();
    io::write_vtp(&vtp, &reversed, &Fields::default()).unwrap();
    let (code, _, err) = ventrack(&[
        "warp",
        "--mesh",
        s(&mesh),
        "--targets",
        s(&vtp),
        "--out",
        s(&out),
        "--force",
        "-q",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not a boundary facet"), "{err}");
}

#[test]
fn a_target_mesh_with_inverted_interior_cells_gives_its_prescribed_points() {
    let dir = tempfile::tempdir().unwrap();
    let (mesh, m) = annulus();
    let (part, t) = targets(&m);
    let mut target = m.clone();
    for (k, &p) in part.prescribed.iter().enumerate() {
        target.points[p as usize] = t[k];
    }
    // Throw one interior vertex far out: its cells invert.
    let inner = (0..m.n_points()).find(|&v| !part.is_prescribed[v]).unwrap();
    target.points[inner] = Point::<2>::new(1e3, 1e3);
    let vtu = dir.path().join("target.vtu");
    io::write_vtu(&vtu, &target, &Fields::default()).unwrap();
    let out = dir.path().join("out");
    let (code, _, err) = ventrack(&[
        "warp",
        "--mesh",
        s(&mesh),
        "--targets",
        s(&vtu),
        "--out",
        s(&out),
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    warped_to(&out, &part, &t);
}

#[test]
fn a_2d_table_with_a_zero_z_column_is_a_target() {
    let dir = tempfile::tempdir().unwrap();
    let (mesh, m) = annulus();
    let (part, t) = targets(&m);
    let mut csv = String::from("id,x,y,z\n");
    for (k, &p) in part.prescribed.iter().enumerate() {
        csv.push_str(&format!("{p},{:?},{:?},0\n", t[k].x, t[k].y));
    }
    let table = dir.path().join("t.csv");
    std::fs::write(&table, &csv).unwrap();
    let out = dir.path().join("out");
    let (code, _, err) = ventrack(&[
        "warp",
        "--mesh",
        s(&mesh),
        "--targets",
        s(&table),
        "--out",
        s(&out),
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    warped_to(&out, &part, &t);
    // A z that is not zero is still refused.
    std::fs::write(&table, csv.replacen(",0\n", ",1\n", 1)).unwrap();
    let (code, _, err) = ventrack(&[
        "warp",
        "--mesh",
        s(&mesh),
        "--targets",
        s(&table),
        "--out",
        s(&out),
        "--force",
        "-q",
    ]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn improve_help_names_vtu() {
    let (code, out, _) = ventrack(&["improve", "--help"]);
    assert_eq!(code, 0);
    assert!(out.contains(".vtu, .vtk"), "{out}");
}

#[test]
fn every_writing_command_refuses_to_overwrite_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let (mesh, _) = annulus();
    let out = dir.path().join("m.vtu");
    std::fs::write(&out, "keep me").unwrap();
    for args in [
        vec!["convert", s(&mesh), "-o", s(&out)],
        vec!["improve", s(&mesh), "-o", s(&out), "-q"],
        vec!["quality", s(&mesh), "--write", s(&out)],
    ] {
        let (code, _, err) = ventrack(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains("--force"), "{err}");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep me");
    }
    // With --force, and the older positional output form of convert still works.
    let (code, _, err) = ventrack(&["convert", s(&mesh), s(&out), "--force"]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::read(&out).unwrap().starts_with(b"<?xml"));
}

#[test]
fn completions_and_threads() {
    let (code, script, _) = ventrack(&["completions", "bash"]);
    assert_eq!(code, 0);
    assert!(script.contains("ventrack") && script.contains("warp"));
    let (mesh, _) = annulus();
    let (code, one, _) = ventrack(&["--threads", "1", "quality", s(&mesh), "--json"]);
    let (_, two, _) = ventrack(&["quality", s(&mesh), "--json", "--threads", "2"]);
    assert_eq!(code, 0);
    assert_eq!(one, two);
    let (code, _, _) = ventrack(&["--threads", "0", "quality", s(&mesh)]);
    assert_eq!(code, 2);
}
