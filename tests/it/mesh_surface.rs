//! `ventrack mesh --boundary SURFACE` with surfaces as legacy VTK (ASCII and binary, file
//! versions 4.2 and 5.1, POLYDATA and UNSTRUCTURED_GRID, gzip) against the same surface as OBJ,
//! and surfaces that cannot bound a domain (open, self-intersecting, quads): exit 2 with a
//! message naming the file, the input untouched, no output.

use std::io::Write;
use std::path::Path;

use ventrack::geometry::Mesh;

use crate::common::{read3, s, ventrack};

/// The shared latitude-longitude sphere of radius `r` around `c` as points and triangles
/// (counter-clockwise seen from outside).
fn sphere(c: [f64; 3], r: f64, nlat: usize, nlon: usize) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let s = ventrack::meshing::shapes::uv_sphere(
        ventrack::geometry::Point::<3>::new(c[0], c[1], c[2]),
        r,
        nlat,
        nlon,
    );
    let p = s.points.iter().map(|q| [q.x, q.y, q.z]).collect();
    let f = s
        .facets
        .chunks(3)
        .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
        .collect();
    (p, f)
}

fn obj_text(p: &[[f64; 3]], f: &[Vec<usize>]) -> String {
    let mut t = String::new();
    for q in p {
        t += &format!("v {:?} {:?} {:?}\n", q[0], q[1], q[2]);
    }
    for c in f {
        t += "f";
        for v in c {
            t += &format!(" {}", v + 1);
        }
        t += "\n";
    }
    t
}

/// How a legacy VTK surface file is laid out.
#[derive(Clone, Copy, Debug)]
enum Layout {
    /// DATASET POLYDATA with POLYGONS.
    PolyData,
    /// DATASET UNSTRUCTURED_GRID with CELLS and CELL_TYPES (5, triangles).
    Grid,
}

/// A legacy VTK file of polygons `f` on points `p`: ASCII or BINARY (big-endian doubles),
/// file version 4.2 (count-prefixed cell lists) or 5.1 (OFFSETS and CONNECTIVITY arrays),
/// with a point scalar, a normals array and a field array that the reader must skip.
fn vtk_bytes(p: &[[f64; 3]], f: &[Vec<usize>], binary: bool, v5: bool, layout: Layout) -> Vec<u8> {
    let mut b: Vec<u8> = Vec::new();
    let version = if v5 { "5.1" } else { "4.2" };
    let format = if binary { "BINARY" } else { "ASCII" };
    let dataset = match layout {
        Layout::PolyData => "POLYDATA",
        Layout::Grid => "UNSTRUCTURED_GRID",
    };
    write!(
        b,
        "# vtk DataFile Version {version}\nsurface\n{format}\nDATASET {dataset}\n\
         FIELD FieldData 1\nTIME 1 1 double\n"
    )
    .unwrap();
    let reals = |b: &mut Vec<u8>, v: &[f64]| {
        if binary {
            for x in v {
                b.extend(x.to_be_bytes());
            }
        } else {
            for x in v {
                write!(b, "{x:?} ").unwrap();
            }
        }
        b.push(b'\n');
    };
    let ints = |b: &mut Vec<u8>, v: &[i64], wide: bool| {
        if binary {
            for &x in v {
                if wide {
                    b.extend(x.to_be_bytes());
                } else {
                    b.extend((x as i32).to_be_bytes());
                }
            }
        } else {
            for x in v {
                write!(b, "{x} ").unwrap();
            }
        }
        b.push(b'\n');
    };
    reals(&mut b, &[0.5]);
    writeln!(b, "POINTS {} double", p.len()).unwrap();
    reals(&mut b, &p.iter().flatten().copied().collect::<Vec<f64>>());
    let kw = match layout {
        Layout::PolyData => "POLYGONS",
        Layout::Grid => "CELLS",
    };
    let nconn: usize = f.iter().map(|c| c.len()).sum();
    if v5 {
        let mut offsets = vec![0i64];
        for c in f {
            offsets.push(offsets.last().unwrap() + c.len() as i64);
        }
        writeln!(b, "{kw} {} {nconn}\nOFFSETS vtktypeint64", f.len() + 1).unwrap();
        ints(&mut b, &offsets, true);
        writeln!(b, "CONNECTIVITY vtktypeint64").unwrap();
        let conn: Vec<i64> = f.iter().flatten().map(|&v| v as i64).collect();
        ints(&mut b, &conn, true);
    } else {
        writeln!(b, "{kw} {} {}", f.len(), nconn + f.len()).unwrap();
        let list: Vec<i64> = f
            .iter()
            .flat_map(|c| std::iter::once(c.len() as i64).chain(c.iter().map(|&v| v as i64)))
            .collect();
        ints(&mut b, &list, false);
    }
    if let Layout::Grid = layout {
        writeln!(b, "CELL_TYPES {}", f.len()).unwrap();
        ints(&mut b, &vec![5; f.len()], false);
    }
    write!(
        b,
        "POINT_DATA {}\nSCALARS height float 1\nLOOKUP_TABLE default\n",
        p.len()
    )
    .unwrap();
    if binary {
        for q in p {
            b.extend((q[2] as f32).to_be_bytes());
        }
        b.push(b'\n');
    } else {
        reals(&mut b, &p.iter().map(|q| q[2]).collect::<Vec<f64>>());
    }
    writeln!(b, "NORMALS Normals double").unwrap();
    reals(&mut b, &p.iter().flatten().copied().collect::<Vec<f64>>());
    b
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

fn triangles(f: &[[usize; 3]]) -> Vec<Vec<usize>> {
    f.iter().map(|t| t.to_vec()).collect()
}

#[test]
fn a_vtk_surface_meshes_like_the_same_obj() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (p, f) = sphere([0.2, -0.1, 0.3], 1.0, 16, 32);
    let f = triangles(&f);
    let obj = d.join("sphere.obj");
    std::fs::write(&obj, obj_text(&p, &f)).unwrap();
    let mesh = |input: &Path, name: &str| -> Mesh<3> {
        let out = d.join(name);
        let (code, stdout, err) = ventrack(&[
            "mesh",
            "--boundary",
            s(input),
            "--size",
            "0.2",
            "--out",
            s(&out),
            "--force",
        ]);
        assert_eq!(code, 0, "{}: {err}", input.display());
        assert!(stdout.contains("tetrahedra"), "{stdout}");
        read3(&out)
    };
    let reference = mesh(&obj, "obj.vtu");
    assert!(reference.n_cells() > 500, "{}", reference.n_cells());
    for (binary, v5, layout) in [
        (false, false, Layout::PolyData),
        (true, false, Layout::PolyData),
        (false, true, Layout::PolyData),
        (true, true, Layout::PolyData),
        (false, false, Layout::Grid),
        (true, true, Layout::Grid),
    ] {
        let bytes = vtk_bytes(&p, &f, binary, v5, layout);
        let vtk = d.join("sphere.vtk");
        std::fs::write(&vtk, &bytes).unwrap();
        let m = mesh(&vtk, "vtk.vtu");
        let what = format!("binary {binary}, version 5 {v5}, {layout:?}");
        assert_eq!(m.points, reference.points, "{what}");
        assert_eq!(m.cells, reference.cells, "{what}");
        assert_eq!(m.boundary_id, reference.boundary_id, "{what}");
        // Gzip-compressed, as .vtk.gz.
        if binary && v5 {
            let gz = d.join("sphere.vtk.gz");
            std::fs::write(&gz, gzip(&bytes)).unwrap();
            let m = mesh(&gz, "gz.vtu");
            assert_eq!(m.cells, reference.cells, "gzip, {what}");
        }
    }
}

/// Runs `ventrack mesh` on `input`, expects exit 2 with a message naming the file and holding
/// every one of `expect`, the input unchanged and no output.
fn refused(input: &Path, expect: &[&str]) -> String {
    let before = std::fs::read(input).unwrap();
    let out = input.with_file_name("refused.vtu");
    let (code, _, err) = ventrack(&["mesh", "--boundary", s(input), "--out", s(&out)]);
    assert_eq!(code, 2, "{err}");
    let name = input.file_name().unwrap().to_str().unwrap();
    assert!(err.contains(name), "{err}");
    for e in expect {
        assert!(err.contains(e), "'{e}' not in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(std::fs::read(input).unwrap(), before, "the input changed");
    assert!(!out.exists());
    err
}

#[test]
fn self_intersecting_surfaces_exit_2_naming_the_file_and_two_triangles() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Two overlapping spheres in one file: closed, but crossing each other.
    let (mut p, f1) = sphere([0.0; 3], 1.0, 10, 20);
    let (p2, f2) = sphere([0.8, 0.1, 0.0], 1.0, 10, 20);
    let n = p.len();
    let n1 = f1.len();
    p.extend(p2);
    let mut f = triangles(&f1);
    f.extend(
        f2.iter()
            .map(|t| t.iter().map(|&v| v + n).collect::<Vec<_>>()),
    );
    let obj = d.join("two_spheres.obj");
    std::fs::write(&obj, obj_text(&p, &f)).unwrap();
    let err = refused(&obj, &["intersects itself", "triangles"]);
    // The first triangle named is on the first sphere, the second on the other.
    let nums: Vec<usize> = err
        .split("triangles ")
        .nth(1)
        .unwrap()
        .split(|c: char| !c.is_ascii_digit())
        .filter(|w| !w.is_empty())
        .take(2)
        .map(|w| w.parse().unwrap())
        .collect();
    assert!(nums[0] < n1 && nums[1] >= n1, "{err}");
    for binary in [false, true] {
        let vtk = d.join(format!("two_spheres_{binary}.vtk"));
        std::fs::write(&vtk, vtk_bytes(&p, &f, binary, true, Layout::PolyData)).unwrap();
        let e = refused(&vtk, &["intersects itself"]);
        assert_eq!(e.replace(s(&vtk), ""), err.replace(s(&obj), ""));
    }
    // An octahedron with a vertex pushed out through the opposite face.
    let p = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.5, -0.5, -0.5],
        [0.0, 0.0, -1.0],
    ];
    let f = vec![
        vec![0, 2, 4],
        vec![2, 1, 4],
        vec![1, 3, 4],
        vec![3, 0, 4],
        vec![2, 0, 5],
        vec![1, 2, 5],
        vec![3, 1, 5],
        vec![0, 3, 5],
    ];
    let vtk = d.join("octahedron.vtk");
    std::fs::write(&vtk, vtk_bytes(&p, &f, false, false, Layout::PolyData)).unwrap();
    refused(&vtk, &["intersects itself", "meet at ("]);
    // As ventricles, too.
    let (q, g) = sphere([0.0; 3], 3.0, 8, 16);
    let outer = d.join("outer.obj");
    std::fs::write(&outer, obj_text(&q, &triangles(&g))).unwrap();
    let out = d.join("v.vtu");
    let (code, _, err) = ventrack(&[
        "mesh",
        "--boundary",
        s(&outer),
        "--ventricles",
        s(&vtk),
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("octahedron.vtk") && err.contains("intersects itself"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn open_and_non_triangle_vtk_surfaces_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (p, f) = sphere([0.0; 3], 1.0, 8, 12);
    let open = d.join("open.vtk");
    std::fs::write(
        &open,
        vtk_bytes(&p, &triangles(&f[2..]), true, false, Layout::PolyData),
    )
    .unwrap();
    refused(&open, &["not closed", "edge", "of triangle"]);
    // A cube of quads.
    let c: Vec<[f64; 3]> = (0..8)
        .map(|q| [(q & 1) as f64, ((q >> 1) & 1) as f64, ((q >> 2) & 1) as f64])
        .collect();
    let quads = vec![
        vec![0, 2, 3, 1],
        vec![4, 5, 7, 6],
        vec![0, 1, 5, 4],
        vec![2, 6, 7, 3],
        vec![0, 4, 6, 2],
        vec![1, 3, 7, 5],
    ];
    let cube = d.join("cube.vtk");
    std::fs::write(&cube, vtk_bytes(&c, &quads, false, true, Layout::PolyData)).unwrap();
    refused(&cube, &["4 vertices", "only triangles", "triangulate"]);
    // A legacy file that is not a surface.
    let img = d.join("image.vtk");
    std::fs::write(
        &img,
        "# vtk DataFile Version 3.0\nimage\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n",
    )
    .unwrap();
    refused(&img, &["STRUCTURED_POINTS"]);
}
