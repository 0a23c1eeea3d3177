//! `ventrack mesh` on 3D inputs end to end: the ventricles of the shipped MNI crop, the tissue with the
//! ventricles as a cavity or as a CSF region, and bad input (exit 2, a message naming the problem).

use std::path::{Path, PathBuf};

use ventrack::geometry::simplex_angles;
use ventrack::image::Volume;
use ventrack::io::write_mask;
use ventrack::meshing::{CSF, TISSUE};

use crate::common::{read3, s, ventrack};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
}

fn dihedral(m: &ventrack::geometry::Mesh<3>) -> (f64, f64) {
    (0..m.n_cells())
        .map(|c| simplex_angles(&m.cell_points(c)[..4]))
        .fold((180.0, 0.0), |a: (f64, f64), b| {
            (a.0.min(b.0), a.1.max(b.1))
        })
}

/// `ventrack mesh --boundary ARGS.. --size 2` on the uniform lattice and with `--grade 1`,
/// read back; asserts what every graded mesh keeps: the dihedral bounds, the uniform mesh's
/// boundary vertices (the lattice is uniform along the surfaces) and fewer cells.
fn graded_pair(
    dir: &Path,
    args: &[&str],
) -> (ventrack::geometry::Mesh<3>, ventrack::geometry::Mesh<3>) {
    let mesh_at = |grade: &str| {
        let out = dir.join(format!("grade{grade}.vtu"));
        let mut a = vec!["mesh", "--boundary"];
        a.extend_from_slice(args);
        a.extend(["--size", "2", "--grade", grade, "--out", s(&out)]);
        let (code, _, stderr) = ventrack(&a);
        assert_eq!(code, 0, "{stderr}");
        read3(&out)
    };
    let (u, g) = (mesh_at("0"), mesh_at("1"));
    let (lo, hi) = dihedral(&g);
    assert!(lo >= 10.7 && hi <= 164.8, "{lo} {hi}");
    assert!(
        g.n_cells() < u.n_cells(),
        "{} vs {}",
        g.n_cells(),
        u.n_cells()
    );
    assert_eq!(g.prescribed().len(), u.prescribed().len());
    (u, g)
}

/// `ventrack segment` on the shipped MNI crop (mean filter 3, threshold 90) with a brain-mask
/// closing of `closing` voxels: the ventricle and brain masks `v<closing>.nii.gz` and
/// `b<closing>.nii.gz` in `dir`.
fn segment_crop(dir: &Path, closing: &str) -> (PathBuf, PathBuf) {
    let (v, b) = (
        dir.join(format!("v{closing}.nii.gz")),
        dir.join(format!("b{closing}.nii.gz")),
    );
    let crop = data("mni_ventricles_crop.nii.gz");
    let (code, _, stderr) = ventrack(&[
        "segment",
        s(&crop),
        "--filter",
        "3",
        "--threshold",
        "90",
        "--brain-closing",
        closing,
        "--out",
        s(&v),
        "--brain-out",
        s(&b),
    ]);
    assert_eq!(code, 0, "{stderr}");
    (v, b)
}

#[test]
fn meshes_the_mni_ventricles_and_the_tissue_around_them() {
    let dir = tempfile::tempdir().unwrap();
    let (v, b) = segment_crop(dir.path(), "0");
    // The ventricles alone.
    let out = dir.path().join("v.vtu");
    let (code, stdout, stderr) = ventrack(&[
        "mesh",
        "--boundary",
        s(&v),
        "--size",
        "1.5",
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("tetrahedra"), "{stdout}");
    let m = read3(&out);
    let (lo, hi) = dihedral(&m);
    assert!(lo >= 10.7 && hi <= 164.8, "{lo} {hi}");
    assert!(m.boundary_id.contains(&0), "no interior vertex");
    // The mask holds 2752 mm^3 (344 voxels of 8 mm^3); the mesh follows its half-voxel
    // level set, so the volumes agree to within the boundary layer.
    let vol = m.measure(None);
    assert!(vol > 0.6 * 2752.0 && vol < 1.4 * 2752.0, "{vol}");
    // The tissue with the ventricles as a cavity.
    let out2 = dir.path().join("t.vtu");
    let (code, _, stderr) = ventrack(&[
        "mesh",
        "--boundary",
        s(&b),
        "--ventricles",
        s(&v),
        "--size",
        "3",
        "--out",
        s(&out2),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let t = read3(&out2);
    let (lo, hi) = dihedral(&t);
    assert!(lo >= 10.7 && hi <= 164.8, "{lo} {hi}");
    assert!(t.measure(None) > 100_000.0);
    // Graded: coarser inside the tissue, the same angle bounds, and the same boundary as the
    // uniform lattice of the same spacing (the lattice is uniform along the surface).
    let (u, g) = graded_pair(dir.path(), &[s(&b), "--ventricles", s(&v)]);
    let (vg, vu) = (g.measure(None), u.measure(None));
    assert!((vg - vu).abs() < 0.02 * vu, "{vg} vs {vu}");
    assert_eq!(g.boundary_id.iter().max(), u.boundary_id.iter().max());
}

/// In the MNI crop the ventricles touch dark voxels that reach the crop's border, so the brain
/// mask does not enclose them: a CSF region is refused at any size, with the remedy. The
/// remedy works: a closed brain mask encloses them and both regions are meshed.
#[test]
fn csf_region_reaching_the_outside_is_refused_with_the_remedy() {
    let dir = tempfile::tempdir().unwrap();
    let segment = |closing: &str| segment_crop(dir.path(), closing);
    let out = dir.path().join("csf.vtu");
    let mesh_csf = |(v, b): &(PathBuf, PathBuf), size: &str| {
        let (code, _, err) = ventrack(&[
            "mesh",
            "--boundary",
            s(b),
            "--ventricles",
            s(v),
            "--regions",
            "csf",
            "--size",
            size,
            "--out",
            s(&out),
        ]);
        (code, err)
    };
    let open = segment("0");
    for size in ["2", "1"] {
        let (code, err) = mesh_csf(&open, size);
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains("v0.nii.gz")
                && err.contains("reach the outside")
                && err.contains("--brain-closing"),
            "{err}"
        );
        assert!(!out.exists());
    }
    let (code, err) = mesh_csf(&segment("4"), "2");
    assert_eq!(code, 0, "{err}");
    let m = read3(&out);
    assert!(m.regions.contains(&TISSUE) && m.regions.contains(&CSF));
}

#[test]
fn bad_input_exits_2_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.nii.gz");
    let mut vol = Volume::filled([8, 8, 8], 0.0);
    write_mask(&empty, &vol).unwrap();
    let out = dir.path().join("m.vtu");
    let (code, _, err) = ventrack(&["mesh", "--boundary", s(&empty), "--out", s(&out)]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("empty") && err.contains("empty.nii.gz"),
        "{err}"
    );
    // A cube of 4^3 voxels inside, meshed with a lattice larger than the domain.
    for k in 2..6 {
        for j in 2..6 {
            for i in 2..6 {
                let idx = vol.index(i, j, k);
                vol.data[idx] = 1.0;
            }
        }
    }
    let cube = dir.path().join("cube.nii.gz");
    write_mask(&cube, &vol).unwrap();
    let (code, _, err) = ventrack(&[
        "mesh",
        "--boundary",
        s(&cube),
        "--size",
        "50",
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("larger than the domain"), "{err}");
    let (code, _, err) = ventrack(&[
        "mesh",
        "--boundary",
        s(&cube),
        "--grade=-1",
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("grade"), "{err}");
    let (code, _, err) = ventrack(&[
        "mesh",
        "--boundary",
        s(&cube),
        "--out",
        s(&dir.path().join("m.txt")),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(!out.exists());
}

#[test]
fn grades_tissue_and_csf_regions_of_the_synthetic_head() {
    // The synthetic head's brain and ventricle masks as two labelled regions: graded, the same
    // boundary and interface vertices as the uniform lattice, fewer cells, the same bounds.
    let dir = tempfile::tempdir().unwrap();
    let (head, v) = (
        data("synthetic3d/head.nii.gz"),
        data("synthetic3d/ventricles_t0.nii.gz"),
    );
    let (u, g) = graded_pair(
        dir.path(),
        &[s(&head), "--ventricles", s(&v), "--regions", "csf"],
    );
    for r in [0, 1] {
        let (vg, vu) = (g.measure(Some(r)), u.measure(Some(r)));
        assert!(
            vg > 0.0 && (vg - vu).abs() < 1e-6 * vu,
            "region {r}: {vg} vs {vu}"
        );
    }
}

/// The shared latitude-longitude sphere of radius `r` as OBJ text, triangles counter-clockwise
/// seen from outside; with `open`, the triangles around the north pole are left out.
fn sphere_obj(r: f64, nlat: usize, nlon: usize, open: bool) -> String {
    let s = ventrack::meshing::shapes::uv_sphere(
        ventrack::geometry::Point::<3>::zeros(),
        r,
        nlat,
        nlon,
    );
    let mut t = String::new();
    for p in &s.points {
        t += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for f in s.facets.chunks(3) {
        // The north cap is the triangles on vertex 0.
        if !(open && f.contains(&0)) {
            t += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
        }
    }
    t
}

/// The checks every 3D mesh from `ventrack mesh` must pass: it is a valid, positively oriented
/// tetrahedral mesh whose boundary vertices (those of its boundary triangles) are prescribed
/// and whose interior has free vertices, with dihedral angles of at least 10 degrees.
fn check_tet_mesh(m: &ventrack::geometry::Mesh<3>) {
    m.validate().expect("a valid mesh");
    assert!(m.n_cells() > 100, "{} cells", m.n_cells());
    assert!(
        (0..m.n_cells()).all(|c| m.cell_det(c) > 0.0),
        "inverted cells"
    );
    let facets = m.boundary_facets();
    assert!(!facets.is_empty());
    for &v in &facets {
        assert!(
            m.boundary_id[v as usize] > 0,
            "boundary vertex {v} not prescribed"
        );
    }
    assert!(m.boundary_id.contains(&0), "no interior vertex");
    let (lo, hi) = dihedral(m);
    assert!(lo >= 10.0 && hi <= 170.0, "dihedral {lo}..{hi}");
}

#[test]
fn mesh_dispatches_a_nifti_mask_and_a_closed_obj_to_tetrahedra() {
    let dir = tempfile::tempdir().unwrap();
    // A ball of radius 9 voxels of 0.5 mm in a 32^3 mask, written by the library's writer.
    let n = 32;
    let mut vol = Volume::filled([n, n, n], 0.0);
    vol.spacing = [0.5; 3];
    let mut inside = 0usize;
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let d = |a: usize| a as f64 - 15.5;
                if d(i).powi(2) + d(j).powi(2) + d(k).powi(2) < 81.0 {
                    let idx = vol.index(i, j, k);
                    vol.data[idx] = 1.0;
                    inside += 1;
                }
            }
        }
    }
    let nii = dir.path().join("ball.nii.gz");
    write_mask(&nii, &vol).unwrap();
    let out = dir.path().join("ball.vtu");
    let (code, stdout, stderr) = ventrack(&["mesh", "--boundary", s(&nii), "--out", s(&out)]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("tetrahedra"), "{stdout}");
    let m = read3(&out);
    check_tet_mesh(&m);
    let expected = inside as f64 * 0.125;
    let v = m.measure(None);
    assert!((v - expected).abs() < 0.15 * expected, "{v} vs {expected}");
    // The same mask as VTK image data gives the same mesh.
    let vti = dir.path().join("ball.vti");
    ventrack::io::write_vti(&vti, &vol, "mask").unwrap();
    let out_vti = dir.path().join("ball_vti.vtu");
    let (code, _, stderr) = ventrack(&["mesh", "--boundary", s(&vti), "--out", s(&out_vti)]);
    assert_eq!(code, 0, "{stderr}");
    let mv = read3(&out_vti);
    assert_eq!((mv.n_cells(), mv.n_points()), (m.n_cells(), m.n_points()));

    // A closed OBJ sphere of radius 1 (the even-odd inside), with a JSON report.
    let obj = dir.path().join("sphere.obj");
    std::fs::write(&obj, sphere_obj(1.0, 24, 48, false)).unwrap();
    let (out2, rep) = (dir.path().join("sphere.vtu"), dir.path().join("r.json"));
    let (code, _, stderr) = ventrack(&[
        "mesh",
        "--boundary",
        s(&obj),
        "--size",
        "0.15",
        "--regions",
        "cavity",
        "--out",
        s(&out2),
        "--report",
        s(&rep),
        "-q",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let m = read3(&out2);
    check_tet_mesh(&m);
    let v = m.measure(None);
    let ball = 4.0 / 3.0 * std::f64::consts::PI;
    assert!((v - ball).abs() < 0.05 * ball, "{v} vs {ball}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    assert_eq!(r["dimension"], 3);
    assert_eq!(r["cells"], m.n_cells());
}

#[test]
fn mesh_rejects_bad_3d_input_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.vtu");
    // An open surface.
    let open = dir.path().join("open.obj");
    std::fs::write(&open, sphere_obj(1.0, 8, 12, true)).unwrap();
    let (code, _, err) = ventrack(&["mesh", "--boundary", s(&open), "--out", s(&out)]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("open.obj") && err.contains("not closed"),
        "{err}"
    );
    // An empty 3D mask.
    let empty = dir.path().join("none.nii");
    write_mask(&empty, &Volume::filled([6, 6, 6], 0.0)).unwrap();
    let (code, _, err) = ventrack(&["mesh", "--boundary", s(&empty), "--out", s(&out)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("none.nii") && err.contains("empty"), "{err}");
    // A flag of the other dimension.
    let closed = dir.path().join("closed.obj");
    std::fs::write(&closed, sphere_obj(1.0, 8, 12, false)).unwrap();
    let (code, _, err) = ventrack(&[
        "mesh",
        "--boundary",
        s(&closed),
        "--min-angle",
        "25",
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--min-angle") && err.contains("closed.obj"),
        "{err}"
    );
    assert!(!out.exists());
}
