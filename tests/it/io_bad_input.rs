//! Bad input files given to the `ventrack` binary: every case must exit with code 2, print an
//! error naming the file and the problem, never panic, and leave no output (or temporary) file.

use std::path::{Path, PathBuf};
use std::process::Command;
use ventrack::geometry::{Mesh, Point};
use ventrack::io::{write_vtu, write_vtu_with, Fields, VtuOptions};

/// An ASCII VTU with the given points (x y z ...), connectivity, offsets and types.
fn ascii_vtu(points: &str, np: usize, conn: &str, offsets: &str, types: &str, nc: usize) -> String {
    format!(
        r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian">
  <UnstructuredGrid>
    <Piece NumberOfPoints="{np}" NumberOfCells="{nc}">
      <Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">{points}</DataArray></Points>
      <Cells>
        <DataArray type="Int64" Name="connectivity" format="ascii">{conn}</DataArray>
        <DataArray type="Int64" Name="offsets" format="ascii">{offsets}</DataArray>
        <DataArray type="UInt8" Name="types" format="ascii">{types}</DataArray>
      </Cells>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
"#
    )
}

const TET_POINTS: &str = "0 0 0 1 0 0 0 1 0 0 0 1 1 1 1";

fn tets() -> Mesh<3> {
    let p = vec![
        Point::<3>::new(0.0, 0.0, 0.0),
        Point::<3>::new(1.0, 0.0, 0.0),
        Point::<3>::new(0.0, 1.0, 0.0),
        Point::<3>::new(0.0, 0.0, 1.0),
        Point::<3>::new(1.0, 1.0, 1.0),
    ];
    Mesh::<3>::new(p, vec![0, 1, 2, 3, 1, 2, 3, 4], None, true).unwrap()
}

/// Runs `ventrack convert input out.<ext>` and `ventrack quality input`, checks exit code 2, the
/// message, no panic and no file left in the output folder.
fn expect_bad(dir: &Path, input: &Path, out_ext: &str, expect: &str) {
    let out_dir = dir.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let out = out_dir.join(format!("o.{out_ext}"));
    let bin = env!("CARGO_BIN_EXE_ventrack");
    let runs: Vec<Vec<String>> = vec![
        vec![
            "convert".into(),
            input.display().to_string(),
            out.display().to_string(),
        ],
        vec!["quality".into(), input.display().to_string()],
    ];
    let surface_in = input.extension().is_some_and(|e| e == "vtp" || e == "obj");
    for args in runs {
        if surface_in && args[0] == "quality" {
            continue;
        }
        let r = Command::new(bin).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        let name = input.file_name().unwrap().to_string_lossy();
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert!(
            err.contains(&*name) && err.to_lowercase().contains(&expect.to_lowercase()),
            "{args:?}: expected '{expect}' and the file name in: {err}"
        );
        let left: Vec<PathBuf> = std::fs::read_dir(&out_dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        assert!(left.is_empty(), "{args:?} left files behind: {left:?}");
    }
}

#[test]
fn bad_vtu_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let f = d.join("bad.vtu");
    let cases = [
        (
            ascii_vtu("0 0 0 1 0 0 0 nan 0 0 0 1", 4, "0 1 2 3", "4", "10", 1),
            "non-finite",
        ),
        (
            ascii_vtu("0 0 0 1 0 0 0 1 0 0 0 inf", 4, "0 1 2 3", "4", "10", 1),
            "non-finite",
        ),
        (
            ascii_vtu(TET_POINTS, 5, "0 1 2 3 1 2 3 9", "4 8", "10 10", 2),
            "refers to point 9",
        ),
        (
            ascii_vtu(TET_POINTS, 5, "0 1 2 3 1 2 3 -1", "4 8", "10 10", 2),
            "refers to point -1",
        ),
        (
            ascii_vtu(TET_POINTS, 5, "0 1 2 3 1 2 3", "4 7", "10 5", 2),
            "mixed cell types",
        ),
        (
            ascii_vtu(TET_POINTS, 5, "0 1 2 3 4 0 1 2", "8", "12", 1),
            "unsupported cell type 12",
        ),
        (
            ascii_vtu(TET_POINTS, 5, "0 1 2 3 1 2 3 3", "4 8", "10 10", 2),
            "repeats vertex",
        ),
        (ascii_vtu(TET_POINTS, 5, "", "", "", 0), "empty mesh"),
        (ascii_vtu("", 0, "", "", "", 0), "empty mesh"),
        (
            ascii_vtu(TET_POINTS, 5, "0 1 2 3", "4 8", "10 10", 2),
            "out of range",
        ),
        (
            ascii_vtu(TET_POINTS, 6, "0 1 2 3", "4", "10", 1),
            "NumberOfPoints",
        ),
        (
            ascii_vtu("0 0 0 1 0 0 0 1 0 0 0 x", 4, "0 1 2 3", "4", "10", 1),
            "not a Float64",
        ),
        (
            ascii_vtu("0 0 0 1 0 0 2 0 0 0 0 1", 4, "0 1 2 3", "4", "10", 1),
            "zero volume",
        ),
        (
            "<VTKFile type=\"UnstructuredGrid\"><Piece></Foo></VTKFile>".into(),
            "malformed XML",
        ),
        ("hello".into(), "not a VTK XML file"),
        ("".into(), "not a VTK XML file"),
        (
            ascii_vtu(TET_POINTS, 5, "0 1 2 3", "4", "10", 1)
                .replace("UnstructuredGrid", "PolyData"),
            "UnstructuredGrid",
        ),
    ];
    for (text, expect) in cases {
        std::fs::write(&f, text).unwrap();
        expect_bad(d, &f, "vtu", expect);
    }
    // A valid binary file, truncated at several places, plain and compressed.
    for compress in [false, true] {
        let good = d.join("good.vtu");
        write_vtu_with(&good, &tets(), &Fields::default(), &VtuOptions { compress }).unwrap();
        let bytes = std::fs::read(&good).unwrap();
        for frac in [0.1, 0.3, 0.5, 0.7, 0.9, 0.99] {
            let cut = (bytes.len() as f64 * frac) as usize;
            std::fs::write(&f, &bytes[..cut]).unwrap();
            let r = Command::new(env!("CARGO_BIN_EXE_ventrack"))
                .args(["quality", f.to_str().unwrap()])
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&r.stderr);
            assert_eq!(r.status.code(), Some(2), "cut {frac}: {err}");
            assert!(
                err.contains("bad.vtu") && !err.contains("panicked"),
                "{err}"
            );
        }
        // Corrupt one base64 character of the connectivity.
        let text = String::from_utf8(bytes).unwrap();
        let at = text.find("Name=\"connectivity\"").unwrap();
        let data = at + text[at..].find('>').unwrap() + 12;
        let mut corrupt = text.into_bytes();
        corrupt[data] = b'*';
        std::fs::write(&f, &corrupt).unwrap();
        expect_bad(d, &f, "vtu", "base64");
    }
}

#[test]
fn bad_vtk_vtp_obj_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let vtk = d.join("bad.vtk");
    let head = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\n";
    for (body, expect) in [
        ("POINTS 3 double\n0 0 0 1 0", "ends early"),
        (
            "POINTS 3 double\n0 0 0 1 0 0 nan 1 0\nCELLS 1 4\n3 0 1 2\nCELL_TYPES 1\n5\n",
            "non-finite",
        ),
        (
            "POINTS 3 double\n0 0 0 1 0 0 0 1 0\nCELLS 1 4\n3 0 1 7\nCELL_TYPES 1\n5\n",
            "refers to point 7",
        ),
        (
            "POINTS 3 double\n0 0 0 1 0 0 0 1 0\nCELLS 1 4\n3 0 1 1\nCELL_TYPES 1\n5\n",
            "repeats vertex",
        ),
        (
            "POINTS 3 double\n0 0 0 1 0 0 0 1 0\nCELLS 1 4\n3 0 1 2\nCELL_TYPES 1\n7\n",
            "unsupported cell type 7",
        ),
        ("POINTS 0 double\nCELLS 0 0\nCELL_TYPES 0\n", "empty mesh"),
        (
            "POINTS 3 double\n0 0 0 1 0 0 0 1 0\nCELLS 1 4\n3 0 1 2\nCELL_TYPES 1\n5\nFOO\n",
            "unsupported legacy VTK keyword",
        ),
    ] {
        std::fs::write(&vtk, format!("{head}{body}")).unwrap();
        expect_bad(d, &vtk, "vtu", expect);
    }
    let vtp = d.join("bad.vtp");
    let poly = |np: usize, pts: &str, conn: &str, off: &str, block: &str, n: &str| {
        format!(
            r#"<VTKFile type="PolyData"><PolyData><Piece NumberOfPoints="{np}" {n}>
<Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">{pts}</DataArray></Points>
<{block}><DataArray type="Int32" Name="connectivity" format="ascii">{conn}</DataArray>
<DataArray type="Int32" Name="offsets" format="ascii">{off}</DataArray></{block}>
</Piece></PolyData></VTKFile>"#
        )
    };
    for (text, expect) in [
        (
            poly(
                3,
                "0 0 0 1 0 0 0 1 0",
                "0 1 5",
                "3",
                "Polys",
                "NumberOfPolys=\"1\"",
            ),
            "refers to point 5",
        ),
        (
            poly(
                3,
                "0 0 0 1 0 0 0 nan 0",
                "0 1 2",
                "3",
                "Polys",
                "NumberOfPolys=\"1\"",
            ),
            "non-finite",
        ),
        (
            poly(
                4,
                "0 0 0 1 0 0 0 1 0 1 1 0",
                "0 1 2 3",
                "4",
                "Polys",
                "NumberOfPolys=\"1\"",
            ),
            "only triangles",
        ),
        (
            poly(
                3,
                "0 0 0 1 0 0 0 1 1",
                "0 1 2 0",
                "4",
                "Lines",
                "NumberOfLines=\"1\"",
            ),
            "z = 0",
        ),
        (
            poly(
                3,
                "0 0 0 1 0 0 0 1 0",
                "0 1 1",
                "3",
                "Polys",
                "NumberOfPolys=\"1\"",
            ),
            "repeats vertex",
        ),
        (
            poly(0, "", "", "", "Polys", "NumberOfPolys=\"0\""),
            "empty surface",
        ),
        (
            poly(
                3,
                "0 0 0 1 0 0 0 1 0",
                "0 1 2",
                "3",
                "Polys",
                "NumberOfPolys=\"1\"",
            )[..150]
                .to_string(),
            "truncated",
        ),
        (
            poly(
                3,
                "0 0 0 1 0 0 0 1 0",
                "0 1 2",
                "3",
                "Polys",
                "NumberOfVerts=\"1\"",
            ),
            "NumberOfVerts",
        ),
    ] {
        std::fs::write(&vtp, text).unwrap();
        expect_bad(d, &vtp, "obj", expect);
    }
    let obj = d.join("bad.obj");
    for (text, expect) in [
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "malformed OBJ"),
        ("v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n", "non-finite"),
        ("v 0 0 0\nv 1 0 0\nv 0 1", "malformed OBJ"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nl 1 2\n", "mixed"),
        ("", "empty surface"),
    ] {
        std::fs::write(&obj, text).unwrap();
        expect_bad(d, &obj, "vtp", expect);
    }
}

#[test]
fn conversions_round_trip_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let m = tets();
    let a = d.join("a.vtu");
    write_vtu(&a, &m, &Fields::default()).unwrap();
    let bin = env!("CARGO_BIN_EXE_ventrack");
    let run = |args: &[&Path]| {
        let r = Command::new(bin).args(args).output().unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        String::from_utf8_lossy(&r.stdout).into_owned()
    };
    let (b, c, s) = (d.join("b.vtk"), d.join("c.vtu"), d.join("s.vtp"));
    run(&[Path::new("convert"), &a, &b]);
    run(&[Path::new("convert"), &b, &c, Path::new("--compress")]);
    let back = ventrack::io::read_mesh_d::<3>(&c, &Default::default()).unwrap();
    assert_eq!(back, m);
    run(&[Path::new("convert"), &c, &s]);
    let ventrack::io::AnySurface::D3(surf) = ventrack::io::read_surface(&s).unwrap() else {
        panic!("3D surface expected")
    };
    assert_eq!(surf.n_facets(), 6);
    assert!(surf.is_closed_and_oriented());
    // The surface through legacy POLYDATA and OBJ: the same surface; a surface is no volume mesh.
    let (sv, so) = (d.join("s.vtk"), d.join("s.obj"));
    run(&[Path::new("convert"), &s, &sv]);
    run(&[Path::new("convert"), &sv, &so]);
    let ventrack::io::AnySurface::D3(again) = ventrack::io::read_surface(&so).unwrap() else {
        panic!("3D surface expected")
    };
    assert_eq!((again.points, again.facets), (surf.points, surf.facets));
    let r = Command::new(bin)
        .args([Path::new("convert"), &sv, &d.join("x.vtu")])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("s.vtk"));
    assert!(!d.join("x.vtu").exists());
    let json = run(&[Path::new("quality"), &c, Path::new("--json")]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["stats"]["cells"], 2);
    // Mixed orientation: refused (exit 2) unless --fix-orientation.
    let mixed = d.join("mixed.vtu");
    std::fs::write(
        &mixed,
        ascii_vtu(TET_POINTS, 5, "0 1 2 3 1 3 2 4", "4 8", "10 10", 2),
    )
    .unwrap();
    let r = Command::new(bin)
        .args([Path::new("quality"), &mixed])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--fix-orientation"));
    let fixed = d.join("fixed.vtu");
    run(&[
        Path::new("convert"),
        &mixed,
        &fixed,
        Path::new("--fix-orientation"),
    ]);
    let m = ventrack::io::read_mesh_d::<3>(&fixed, &Default::default()).unwrap();
    assert!((0..m.n_cells()).all(|c| m.cell_det(c) > 0.0));
    // The output never overwrites the input.
    let before = std::fs::read(&a).unwrap();
    let r = Command::new(bin)
        .args([Path::new("convert"), &a, &a])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    let r = Command::new(bin)
        .args([Path::new("quality"), &a, Path::new("--write"), &a])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert_eq!(std::fs::read(&a).unwrap(), before);
    // A series: steps with TimeValue, and a .pvd listing them (relative names) with the times.
    let (s0, s1, pvd) = (d.join("s0.vtu"), d.join("s1.vtu"), d.join("series.pvd"));
    run(&[
        Path::new("convert"),
        &a,
        &s0,
        Path::new("--time"),
        Path::new("0.5"),
    ]);
    run(&[
        Path::new("convert"),
        &a,
        &s1,
        Path::new("--time"),
        Path::new("1.25"),
    ]);
    run(&[
        Path::new("series"),
        &pvd,
        &s0,
        &s1,
        Path::new("--times"),
        Path::new("0.5,1.25"),
    ]);
    let text = std::fs::read_to_string(&pvd).unwrap();
    let steps: Vec<(f64, String)> = text
        .lines()
        .filter(|l| l.contains("<DataSet"))
        .map(|l| {
            let attr = |k: &str| {
                l.split(&format!("{k}=\""))
                    .nth(1)
                    .unwrap()
                    .split('"')
                    .next()
                    .unwrap()
                    .to_string()
            };
            (attr("timestep").parse().unwrap(), attr("file"))
        })
        .collect();
    assert_eq!(
        steps,
        vec![(0.5, "s0.vtu".to_string()), (1.25, "s1.vtu".to_string())]
    );
    let r = Command::new(bin)
        .args([
            Path::new("series"),
            &d.join("x.pvd"),
            &s0,
            Path::new("--times"),
            Path::new("1,2"),
        ])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(!d.join("x.pvd").exists());
    for sub in ["quality", "convert"] {
        let r = Command::new(bin).args([sub, "--help"]).output().unwrap();
        assert!(
            r.status.success() && String::from_utf8_lossy(&r.stdout).contains("--fix-orientation")
        );
    }
}
