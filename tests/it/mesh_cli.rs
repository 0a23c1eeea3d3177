//! End-to-end runs of `ventrack mesh`: a good boundary gives a valid VTU that keeps the input
//! points; bad boundaries give a clear error naming the file and the problem, and exit code 2.

use std::path::Path;
use std::process::Command;
use ventrack::geometry::Mesh;

fn ventrack() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ventrack"))
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

fn square_csv(label: i32, c: (f64, f64), r: f64, k: usize, ccw: bool) -> String {
    let mut pts = Vec::new();
    for (dx, dy, sx, sy) in [
        (1., 0., -1., -1.),
        (0., 1., 1., -1.),
        (-1., 0., 1., 1.),
        (0., -1., -1., 1.),
    ] {
        for i in 0..k {
            let t = 2.0 * r * i as f64 / k as f64;
            pts.push((c.0 + sx * r + dx * t, c.1 + sy * r + dy * t));
        }
    }
    if !ccw {
        pts.reverse();
    }
    pts.iter()
        .map(|(x, y)| format!("{label},{x:?},{y:?}\n"))
        .collect()
}

/// Reads the 2D mesh back with the io module.
fn read_vtu(path: &Path) -> Mesh<2> {
    match ventrack::io::read_mesh(path, &Default::default()).unwrap() {
        ventrack::io::AnyMesh::D2(m) => m,
        ventrack::io::AnyMesh::D3(_) => panic!("expected a 2D mesh"),
    }
}

#[test]
fn meshes_a_square_with_a_ventricle() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("b.csv");
    let text = format!(
        "loop,x,y\n{}{}",
        square_csv(0, (0., 0.), 2.0, 10, true),
        square_csv(1, (0.3, 0.), 0.5, 4, false)
    );
    write(&csv, &text);
    let out = dir.path().join("m.vtu");
    let rep = dir.path().join("r.json");
    let o = ventrack()
        .args(["mesh", "--boundary"])
        .arg(&csv)
        .args([
            "--size",
            "0.2",
            "--grade",
            "0.2",
            "--regions",
            "csf",
            "--out",
        ])
        .arg(&out)
        .arg("--report")
        .arg(&rep)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("vertices") && stdout.contains("inverse mean ratio"),
        "{stdout}"
    );
    let mesh = read_vtu(&out);
    let input = ventrack::io::read_polyline_csv(&csv).unwrap();
    assert_eq!(&mesh.points[..input.points.len()], &input.points[..]);
    assert!((mesh.measure(None) - 16.0).abs() < 1e-9);
    assert!((mesh.measure(Some(1)) - 1.0).abs() < 1e-9);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    assert_eq!(report["cells"].as_u64().unwrap() as usize, mesh.n_cells());
    assert_eq!(
        report["input_points"].as_u64().unwrap() as usize,
        input.points.len()
    );
    assert!(report["quality"]["avg"].as_f64().unwrap() < 1.2);
}

#[test]
fn bad_boundaries_exit_2_naming_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "crossing",
            format!(
                "loop,x,y\n{}{}",
                square_csv(0, (0., 0.), 1.0, 4, true),
                square_csv(1, (1.2, 0.1), 0.5, 4, false)
            ),
            "loops 0 and 1 cross",
        ),
        (
            "outside",
            format!(
                "loop,x,y\n{}{}",
                square_csv(0, (0., 0.), 1.0, 4, true),
                square_csv(1, (5., 0.), 0.5, 4, false)
            ),
            "outside every outer boundary",
        ),
        (
            "self",
            "loop,x,y\n0,0,0\n0,2,2\n0,2,0\n0,0,2\n".to_string(),
            "intersects itself",
        ),
        (
            "short",
            "loop,x,y\n0,0,0\n0,1,0\n".to_string(),
            "at least 3",
        ),
        ("empty", String::new(), "empty file"),
    ];
    for (name, text, what) in cases {
        let csv = dir.path().join(format!("{name}.csv"));
        write(&csv, &text);
        let out = dir.path().join(format!("{name}.vtu"));
        let o = ventrack()
            .args(["mesh", "--boundary"])
            .arg(&csv)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(&format!("{name}.csv")) && err.contains(what),
            "{name}: {err}"
        );
        assert!(!out.exists());
    }
    // A missing file, and an unsupported format.
    let o = ventrack()
        .args(["mesh", "--boundary", "/nonexistent/b.csv", "--out"])
        .arg(dir.path().join("x.vtu"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let obj = dir.path().join("b.obj");
    write(&obj, "v 0 0 0\n");
    let o = ventrack()
        .args(["mesh", "--boundary"])
        .arg(&obj)
        .arg("--out")
        .arg(dir.path().join("x.vtu"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("b.obj"));
}

#[test]
fn clockwise_outer_boundary_needs_fix_orientation() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("cw.csv");
    write(
        &csv,
        &format!("loop,x,y\n{}", square_csv(0, (0., 0.), 1.0, 6, false)),
    );
    let out = dir.path().join("m.vtu");
    let run = |fix: bool| {
        let mut c = ventrack();
        c.args(["mesh", "-q", "--boundary"])
            .arg(&csv)
            .arg("--out")
            .arg(&out);
        if fix {
            c.arg("--fix-orientation");
        }
        c.output().unwrap()
    };
    let o = run(false);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("loop 0 is clockwise"));
    assert!(run(true).status.success());
    let mesh = read_vtu(&out);
    assert!((mesh.measure(None) - 4.0).abs() < 1e-12);
}

#[test]
fn reads_vtp_polylines() {
    let dir = tempfile::tempdir().unwrap();
    let surface = ventrack::meshing::shapes::brain_slice(4.0);
    let vtp = dir.path().join("b.vtp");
    ventrack::io::write_surface(&vtp, &surface, &Default::default()).unwrap();
    let out = dir.path().join("m.vtu");
    let o = ventrack()
        .args(["mesh", "-q", "--boundary"])
        .arg(&vtp)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mesh = read_vtu(&out);
    assert_eq!(&mesh.points[..surface.points.len()], &surface.points[..]);
    assert!((mesh.measure(None) - surface.enclosed_measure()).abs() < 1e-9 * mesh.measure(None));
}

#[test]
fn traces_a_mask_image() {
    let dir = tempfile::tempdir().unwrap();
    let n = 64;
    let mut mask = ventrack::image::Volume::filled([n, n, 1], 0.0);
    let mut pixels = 0usize;
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f64 - 31.5, j as f64 - 31.5);
            let tissue = x * x + y * y < 28.0 * 28.0;
            let ventricle = (x / 10.0).powi(2) + (y / 5.0).powi(2) < 1.0;
            if tissue && !ventricle {
                mask.set(i, j, 0, 1.0);
                pixels += 1;
            }
        }
    }
    let png = dir.path().join("mask.png");
    ventrack::io::write_mask_png(&png, &mask).unwrap();
    let out = dir.path().join("m.vtu");
    let o = ventrack()
        .args(["mesh", "-q", "--boundary"])
        .arg(&png)
        .args(["--spacing", "0.5", "--regions", "csf", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mesh = read_vtu(&out);
    // The traced tissue cuts each boundary pixel about in half: its area is close to the
    // pixel count (0.25 mm^2 per pixel), and the ventricle is meshed as region 1.
    let tissue = mesh.measure(Some(0));
    let expected = pixels as f64 * 0.25;
    assert!(
        (tissue - expected).abs() < 0.03 * expected,
        "{tissue} vs {expected}"
    );
    let csf = mesh.measure(Some(1));
    assert!(
        csf > 0.7 * std::f64::consts::PI * 5.0 * 2.5
            && csf < 1.3 * std::f64::consts::PI * 5.0 * 2.5,
        "{csf}"
    );
    // An empty mask is bad input.
    let empty = dir.path().join("empty.png");
    ventrack::io::write_mask_png(&empty, &ventrack::image::Volume::filled([8, 8, 1], 0.0)).unwrap();
    let o = ventrack()
        .args(["mesh", "--boundary"])
        .arg(&empty)
        .arg("--out")
        .arg(dir.path().join("e.vtu"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("empty.png") && err.contains("empty mask"),
        "{err}"
    );
}
