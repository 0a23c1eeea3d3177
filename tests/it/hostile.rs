//! The hostile inputs of issue 18, kept as regression tests: each gives exit 2 naming the file
//! (or field) and the problem, or exit 0 when the input is valid and read right; none panics
//! (101), aborts (134) or runs away.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use ventrack::image::Volume;
use ventrack::io::{read_volume, write_nifti, VolumeReadOptions};

use crate::common::{s, ventrack};

/// Runs the binary and requires exit 2 with every one of `words` in the message.
fn refused(args: &[&str], words: &[&str]) -> String {
    let (code, _, err) = ventrack(args);
    assert_eq!(code, 2, "{args:?}: exit {code}, stderr: {err}");
    for w in words {
        assert!(err.contains(w), "{args:?}: '{w}' not in: {err}");
    }
    err
}

/// A 4 x 4 x 4 volume whose voxel n holds n (so a shift shows).
fn ramp() -> Volume {
    let mut v = Volume::filled([4, 4, 4], 0.0);
    for (n, x) in v.data.iter_mut().enumerate() {
        *x = n as f32;
    }
    v
}

/// The bytes of `ramp()` as a `.nii` (float32, vox_offset 352).
fn nifti_bytes(dir: &Path) -> Vec<u8> {
    let p = dir.join("plain.nii");
    write_nifti(&p, &ramp()).unwrap();
    std::fs::read(&p).unwrap()
}

fn set_f32(b: &mut [u8], at: usize, v: f32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

/// `bytes` with `extra` inserted before the data (at 352) and vox_offset moved past it.
fn padded(bytes: &[u8], extra: &[u8]) -> Vec<u8> {
    let mut b = bytes[..352].to_vec();
    b.extend_from_slice(extra);
    b.extend_from_slice(&bytes[352..]);
    set_f32(&mut b, 108, (352 + extra.len()) as f32);
    b
}

fn gzip(b: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(b).unwrap();
    e.finish().unwrap()
}

#[test]
fn nifti_data_are_read_at_vox_offset_with_and_without_extensions() {
    let dir = tempfile::tempdir().unwrap();
    let plain = nifti_bytes(dir.path());
    // 16 padding bytes, no extension (the extender says none): data at 368.
    let pad = padded(&plain, &[0u8; 16]);
    // One 32-byte comment extension (esize 32, ecode 6): data at 384.
    let mut ext = vec![0u8; 32];
    ext[0..4].copy_from_slice(&32i32.to_le_bytes());
    ext[4..8].copy_from_slice(&6i32.to_le_bytes());
    ext[8..20].copy_from_slice(b"hello, world");
    let mut with_ext = padded(&plain, &ext);
    with_ext[348] = 1;
    for (name, bytes) in [("pad.nii", &pad), ("ext.nii", &with_ext)] {
        for (file, content) in [
            (name.to_string(), bytes.clone()),
            (format!("{name}.gz"), gzip(bytes)),
        ] {
            let p = dir.path().join(&file);
            std::fs::write(&p, content).unwrap();
            let v = read_volume(&p, &VolumeReadOptions::default()).unwrap();
            assert_eq!(v.data, ramp().data, "{file}: voxels shifted");
            // Through the binary: a 1-wide mean copies the volume.
            let out = dir.path().join(format!("out_{file}"));
            let (code, _, err) = ventrack(&["filter", s(&p), "--mean", "1", "--out", s(&out)]);
            assert_eq!(code, 0, "{file}: {err}");
            let back = read_volume(&out, &VolumeReadOptions::default()).unwrap();
            assert_eq!(back.data, ramp().data, "{file}");
        }
    }
}

#[test]
fn nifti_headers_that_break_the_format_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let plain = nifti_bytes(dir.path());
    let out = dir.path().join("o.nii");
    let mut cases: Vec<(&str, Vec<u8>, &str)> = Vec::new();
    for (name, v) in [
        ("big", 1e9f32),
        ("nan", f32::NAN),
        ("neg", -352.0),
        ("low", 100.0),
    ] {
        let mut b = plain.clone();
        set_f32(&mut b, 108, v);
        cases.push((name, b, "vox_offset"));
    }
    let mut b = plain.clone();
    b[0..4].copy_from_slice(&1234i32.to_le_bytes());
    cases.push(("sizeof", b, "sizeof_hdr"));
    let mut b = plain.clone();
    b[0..4].copy_from_slice(&540i32.to_le_bytes());
    cases.push(("nifti2", b, "NIfTI-2"));
    // An extension that runs past vox_offset.
    let mut b = padded(&plain, &[0u8; 16]);
    b[348] = 1;
    b[352..356].copy_from_slice(&64i32.to_le_bytes());
    cases.push(("ext", b, "extension"));
    // A 1 MB file declaring 1000^3 voxels: refused at once, before allocating.
    let mut b = plain.clone();
    for a in 1..=3 {
        b[40 + 2 * a..42 + 2 * a].copy_from_slice(&1000i16.to_le_bytes());
    }
    b.resize(1 << 20, 0);
    cases.push(("huge", b, "voxels"));
    for (name, bytes, word) in cases {
        for gz in [false, true] {
            let file = format!("{name}.nii{}", if gz { ".gz" } else { "" });
            let p = dir.path().join(&file);
            std::fs::write(&p, if gz { gzip(&bytes) } else { bytes.clone() }).unwrap();
            refused(
                &["filter", s(&p), "--mean", "1", "--out", s(&out)],
                &[&file, word],
            );
        }
    }
    assert!(!out.exists());
}

#[test]
fn a_nii_gz_with_a_name_that_is_not_utf8_is_read() {
    use std::os::unix::ffi::OsStrExt as _;
    let dir = tempfile::tempdir().unwrap();
    let name = std::ffi::OsStr::from_bytes(b"scan\xff.nii.gz");
    let p = dir.path().join(name);
    write_nifti(&p, &ramp()).unwrap();
    let v = read_volume(&p, &VolumeReadOptions::default()).unwrap();
    assert_eq!(v.data, ramp().data);
    let out = dir.path().join("o.nii");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_ventrack"))
        .arg("filter")
        .arg(&p)
        .args(["--mean", "1", "--out", s(&out)])
        .status()
        .unwrap();
    assert_eq!(status.code(), Some(0));
}

/// A little-endian, uncompressed, one-strip grey TIFF of `w x h` pixels: `bits` per sample
/// (field type `bits_type`), then `data`.
fn tiff(w: u16, h: u16, bits: u16, bits_type: u16, data: &[u8]) -> Vec<u8> {
    let entries: [(u16, u16, u32); 9] = [
        (256, 3, w.into()),
        (257, 3, h.into()),
        (258, bits_type, bits.into()),
        (259, 3, 1),
        (262, 3, 1),
        (273, 4, 0), // strip offset, set below
        (277, 3, 1),
        (278, 3, h.into()),
        (279, 4, data.len() as u32),
    ];
    let ifd_len = 2 + 12 * entries.len() + 4;
    let data_at = (8 + ifd_len) as u32;
    let mut b = b"II*\0".to_vec();
    b.extend_from_slice(&8u32.to_le_bytes());
    b.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for (tag, ty, v) in entries {
        let v = if tag == 273 { data_at } else { v };
        b.extend_from_slice(&tag.to_le_bytes());
        b.extend_from_slice(&ty.to_le_bytes());
        b.extend_from_slice(&1u32.to_le_bytes());
        if ty == 3 {
            b.extend_from_slice(&(v as u16).to_le_bytes());
            b.extend_from_slice(&[0, 0]);
        } else {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(data);
    b
}

#[test]
fn a_one_bit_tiff_is_read_pixel_by_pixel() {
    let dir = tempfile::tempdir().unwrap();
    // 8 x 8 pixels, row r has its first r pixels set.
    let rows: Vec<u8> = (0..8u32).map(|r| (0xFF00u32 >> r) as u8).collect();
    let p = dir.path().join("bits.tif");
    std::fs::write(&p, tiff(8, 8, 1, 3, &rows)).unwrap();
    let v = read_volume(&p, &VolumeReadOptions::default()).unwrap();
    assert_eq!(v.dims, [8, 8, 1]);
    for r in 0..8 {
        for c in 0..8 {
            assert_eq!(
                v.data[r * 8 + c],
                f32::from(u8::from(c < r)),
                "row {r} col {c}"
            );
        }
    }
    // The reproducer: a 1-wide mean of it writes all 64 voxels.
    let out = dir.path().join("o.nii");
    let (code, _, err) = ventrack(&["filter", s(&p), "--mean", "1", "--out", s(&out)]);
    assert_eq!(code, 0, "{err}");
    let back = read_volume(&out, &VolumeReadOptions::default()).unwrap();
    assert_eq!(back.data, v.data);
}

#[test]
fn tiff_sample_formats_are_read_or_refused_never_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.nii");
    // 4-bit grey: refused naming the depth.
    let p = dir.path().join("four.tif");
    std::fs::write(&p, tiff(4, 2, 4, 3, &[0x12, 0x34, 0x56, 0x78])).unwrap();
    refused(
        &["filter", s(&p), "--mean", "1", "--out", s(&out)],
        &["four.tif", "4-bit"],
    );
    // BitsPerSample stored with another field type: read, or refused naming the file.
    for ty in [1u16, 2, 4, 5, 8, 11, 12, 16] {
        let p = dir.path().join(format!("type{ty}.tif"));
        std::fs::write(&p, tiff(4, 4, 8, ty, &[7u8; 16])).unwrap();
        let args = ["filter", s(&p), "--mean", "1", "--out", s(&out), "--force"];
        let (code, _, err) = ventrack(&args);
        assert!(code == 0 || code == 2, "type {ty}: exit {code}: {err}");
        if code == 2 {
            assert!(err.contains(&format!("type{ty}.tif")), "{err}");
        }
    }
}

/// A 16 x 12 grey PNG.
fn small_png(dir: &Path) -> PathBuf {
    let p = dir.join("small.png");
    let mut v = Volume::filled([16, 12, 1], 0.0);
    for (n, x) in v.data.iter_mut().enumerate() {
        *x = (n % 7 * 30) as f32;
    }
    ventrack::io::write_png(&p, &v).unwrap();
    p
}

#[test]
fn filter_sizes_beyond_the_image_are_bad_input_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let p = small_png(dir.path());
    let out = dir.path().join("o.png");
    for (kind, k) in [
        ("--mean", "18446744073709551615"),
        ("--mean", "4294967296"),
        ("--mean", "1000000000"),
        ("--median", "100000"),
        ("--median", "1000"),
    ] {
        refused(
            &["filter", s(&p), kind, k, "--out", s(&out)],
            &["larger than the image", k],
        );
    }
    refused(
        &["segment", s(&p), "--filter", "4294967296", "--out", s(&out)],
        &["larger than the image"],
    );
    // The largest window that fits is fine.
    let (code, _, err) = ventrack(&["filter", s(&p), "--median", "16", "--out", s(&out)]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn the_memory_budget_refuses_a_volume_before_reading_it() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("v.nii");
    write_nifti(&p, &Volume::filled([64, 64, 64], 1.0)).unwrap();
    let out = dir.path().join("o.nii");
    refused(
        &[
            "--max-memory",
            "100K",
            "filter",
            s(&p),
            "--mean",
            "1",
            "--out",
            s(&out),
        ],
        &["v.nii", "--max-memory"],
    );
    let (code, _, err) = ventrack(&["filter", s(&p), "--mean", "1", "--out", s(&out)]);
    assert_eq!(code, 0, "{err}");
    refused(
        &[
            "--max-memory",
            "lots",
            "filter",
            s(&p),
            "--mean",
            "1",
            "--out",
            s(&out),
        ],
        &["lots"],
    );
}

/// A scenario whose scans are the shipped 2D phantom: `top` on line 3, `scan1` in the second
/// scan on line 10 (its `time = 3` on line 11 unless `scan1` sets the time), `sections` from
/// line 13 (so a section's first key is on line 14).
fn scenario(dir: &Path, top: &str, scan1: &str, sections: &str) -> PathBuf {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/phantom2d");
    let time = if scan1.starts_with("time") {
        ""
    } else {
        "time = 3"
    };
    let text = format!(
        "name = \"hostile\"\noutput = \"out\"\n{top}\n\
         [[scans]]\nfile = \"{}\"\ntime = 0\n\n\
         [[scans]]\nfile = \"{}\"\n{scan1}\n{time}\n\n{sections}\n",
        data.join("image_t0.png").display(),
        data.join("image_t1.png").display(),
    );
    let p = dir.join("s.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn scenario_values_out_of_range_name_the_field_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &str, &str, &[&str]); 17] = [
        (
            "",
            "filter = 4294967296",
            "",
            &["scans[1].filter", "line 10"],
        ),
        (
            "",
            "",
            "[boundary]\nvertices = 1000000000000",
            &["[boundary] vertices", "line 14", "spacing"],
        ),
        (
            "",
            "",
            "[warp]\nsteps = 1000000000",
            &["warp.steps", "line 14"],
        ),
        ("", "time = inf", "", &["scans[1].time", "line 10", "inf"]),
        ("", "time = 1e308", "", &["scans[1].time", "finite"]),
        ("", "time = -1e308", "", &["scans[1].time"]),
        (
            "",
            "spacing = [-1, 1]",
            "",
            &["scans[1].spacing", "line 10", "positive"],
        ),
        ("", "spacing = [0, 0]", "", &["scans[1].spacing", "line 10"]),
        (
            "",
            "spacing = [nan, 1]",
            "",
            &["scans[1].spacing", "line 10"],
        ),
        (
            "",
            "",
            "[boundary]\nbrain_vertices = 0",
            &["[boundary] brain_vertices", "line 14", "spacing"],
        ),
        (
            "",
            "",
            "[mesh]\nmin_angle = 34",
            &["mesh.min_angle", "line 14", "terminates"],
        ),
        ("", "", "[mesh]\nsize = 0.0", &["mesh.size", "line 14"]),
        ("", "keep = 0", "", &["scans[1].keep", "line 10"]),
        ("", "time = -1", "", &["scans[1].time", "must increase"]),
        (
            "",
            "",
            "[warp]\nmax_halvings = 1000",
            &["warp.max_halvings"],
        ),
        ("", "", "[improve]\ntol = nan", &["improve.tol"]),
        (
            "",
            "",
            "[boundary]\ntolerance = -1",
            &["boundary.tolerance"],
        ),
    ];
    for (top, scan1, sections, words) in cases {
        let p = scenario(dir.path(), top, scan1, sections);
        let mut w = vec!["s.toml"];
        w.extend_from_slice(words);
        refused(&["run", s(&p), "--quiet"], &w);
        assert!(
            !dir.path().join("out").exists(),
            "{words:?}: output written"
        );
    }
}

#[test]
fn scenario_sizes_bounded_by_the_image_are_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    for (sections, words) in [
        (
            "[boundary]\nspacing = 0.01",
            &["boundary.spacing", "line 14", "quarter"][..],
        ),
        (
            "[mesh]\nsize = 0.001",
            &["mesh.size", "line 14", "--max-memory"][..],
        ),
    ] {
        let p = scenario(dir.path(), "", "", sections);
        let mut w = vec!["s.toml"];
        w.extend_from_slice(words);
        refused(&["run", s(&p), "--quiet"], &w);
        assert!(!dir.path().join("out").exists());
    }
    // A filter larger than the phantom (at most 4096 passes the parse).
    let p = scenario(dir.path(), "", "filter = 4000", "");
    refused(
        &["run", s(&p), "--quiet"],
        &["scans[1].filter", "line 10", "larger than the image"],
    );
}

#[test]
fn a_scenario_never_writes_where_its_scans_are() {
    let dir = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/phantom2d");
    for f in ["image_t0.png", "image_t1.png"] {
        std::fs::copy(data.join(f), dir.path().join(f)).unwrap();
    }
    let text = "name = \"x\"\noutput = \"OUT\"\n[[scans]]\nfile = \"image_t0.png\"\ntime = 0\n\
                [[scans]]\nfile = \"image_t1.png\"\ntime = 1\n";
    let p = dir.path().join("s.toml");
    for (output, words) in [
        ("", &["output", "line 2"][..]),
        (".", &["holds the input"][..]),
    ] {
        std::fs::write(&p, text.replace("OUT", output)).unwrap();
        refused(&["run", s(&p), "--quiet", "--force"], words);
    }
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().flatten().collect();
    assert_eq!(names.len(), 3, "only the scenario and its scans");
}

#[test]
fn non_utf8_text_and_folders_or_devices_where_a_file_is_expected_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let csv = d.join("loops.csv");
    std::fs::write(&csv, b"loop,x,y\n0,0,0\n0,1,\xff\n0,0,1\n").unwrap();
    let out = d.join("m.vtu");
    refused(
        &["mesh", "--boundary", s(&csv), "--out", s(&out)],
        &["loops.csv", "UTF-8", "line 3"],
    );
    let toml = d.join("bad.toml");
    std::fs::write(&toml, b"name = \"\xff\"\n").unwrap();
    refused(&["run", s(&toml)], &["bad.toml", "UTF-8"]);
    // A folder named like a file, and a character device behind a file name.
    let folder = d.join("folder.vtu");
    std::fs::create_dir(&folder).unwrap();
    refused(&["quality", s(&folder)], &["folder.vtu", "folder"]);
    let dev = d.join("null.vtk");
    std::os::unix::fs::symlink("/dev/null", &dev).unwrap();
    refused(&["quality", s(&dev)], &["null.vtk", "not a regular file"]);
    let nii = d.join("dir.nii");
    std::fs::create_dir(&nii).unwrap();
    refused(
        &[
            "filter",
            s(&nii),
            "--mean",
            "1",
            "--out",
            s(&d.join("o.nii")),
        ],
        &["dir.nii"],
    );
    refused(&["run", s(d)], &["expected a scenario .toml"]);
}

/// A legacy VTK triangle with the given version line.
fn legacy(version: &str) -> String {
    format!(
        "# vtk DataFile Version {version}\nt\nASCII\nDATASET UNSTRUCTURED_GRID\n\
         POINTS 3 double\n0 0 0 1 0 0 0 1 0\nCELLS 1 4\n3 0 1 2\nCELL_TYPES 1\n5\n"
    )
}

#[test]
fn legacy_vtk_versions_beyond_those_read_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (v, ok) in [
        ("9.9", false),
        ("6.0", false),
        ("x", false),
        ("3.0", true),
        ("5.1", true),
    ] {
        let p = dir.path().join(format!("v{v}.vtk"));
        std::fs::write(&p, legacy(v)).unwrap();
        let (code, _, err) = ventrack(&["quality", s(&p)]);
        if ok {
            assert_eq!(code, 0, "{v}: {err}");
        } else {
            assert_eq!(code, 2, "{v}: {err}");
            assert!(
                err.contains(&format!("v{v}.vtk")) && err.contains("Version"),
                "{err}"
            );
        }
    }
}

/// A DICOM Part 10 file: preamble, meta group (explicit VR little endian) and one element
/// (7FE0,0010) OW declaring `length` bytes but holding 4.
fn dicom_declaring(length: u32) -> Vec<u8> {
    let mut b = vec![0u8; 128];
    b.extend_from_slice(b"DICM");
    let syntax = b"1.2.840.10008.1.2.1\0";
    b.extend_from_slice(&[0x02, 0x00, 0x10, 0x00, b'U', b'I']);
    b.extend_from_slice(&(syntax.len() as u16).to_le_bytes());
    b.extend_from_slice(syntax);
    b.extend_from_slice(&[0xE0, 0x7F, 0x10, 0x00, b'O', b'W', 0, 0]);
    b.extend_from_slice(&length.to_le_bytes());
    b.extend_from_slice(&[1, 2, 3, 4]);
    b
}

#[test]
fn a_dicom_length_beyond_the_file_is_refused_without_allocating_it() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("long.dcm");
    std::fs::write(&p, dicom_declaring(0xEFFF_FFFE)).unwrap();
    let out = dir.path().join("o.nii");
    refused(
        &[
            "--max-memory",
            "64M",
            "filter",
            s(&p),
            "--mean",
            "1",
            "--out",
            s(&out),
        ],
        &["long.dcm", "(7FE0,0010)", "4026531838", "file ends"],
    );
}

/// A 4 x 4 mesh of the unit square with one interior vertex, and its boundary as targets
/// (moved a little), written into `dir`.
fn square_warp_inputs(dir: &Path) -> (PathBuf, PathBuf) {
    use ventrack::geometry::{Mesh, Point};
    let p = vec![
        Point::<2>::new(0.0, 0.0),
        Point::<2>::new(1.0, 0.0),
        Point::<2>::new(1.0, 1.0),
        Point::<2>::new(0.0, 1.0),
        Point::<2>::new(0.5, 0.5),
    ];
    let cells = vec![0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4];
    let m = Mesh::<2>::new(p, cells, None, false).unwrap();
    let mesh = dir.join("square.vtu");
    ventrack::io::write_vtu(&mesh, &m, &ventrack::io::Fields::default()).unwrap();
    let t = dir.join("t.csv");
    std::fs::write(&t, "id,x,y\n0,0,0\n1,1.1,0\n2,1.1,1\n3,0,1\n").unwrap();
    (mesh, t)
}

#[test]
fn warp_never_replaces_its_own_input_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let (mesh, t) = square_warp_inputs(dir.path());
    let d = dir.path().join("D");
    let (code, _, err) = ventrack(&[
        "warp",
        "--mesh",
        s(&mesh),
        "--targets",
        s(&t),
        "--times",
        "1",
        "--out",
        s(&d),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let input = d.join("step_0000.vtu");
    let before = std::fs::read(&input).unwrap();
    for force in [false, true] {
        let mut args = vec![
            "warp",
            "--mesh",
            s(&input),
            "--targets",
            s(&t),
            "--times",
            "1",
            "--out",
            s(&d),
            "--quiet",
        ];
        if force {
            args.push("--force");
        }
        refused(&args, &["holds the input", "step_0000.vtu"]);
        assert_eq!(std::fs::read(&input).unwrap(), before);
    }
}

#[test]
fn force_replaces_only_what_ventrack_wrote_and_clears_temporaries() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    ventrack::io::open_output_folder(&out, false, &["log.txt"]).unwrap();
    std::fs::create_dir(out.join("steps")).unwrap();
    for f in ["steps/step_0002.vtu", "steps/step_0003.vtu", "report.md"] {
        ventrack::io::write_atomic(&out.join(f), |w| w.write_all(b"old")).unwrap();
    }
    std::fs::write(out.join("log.txt"), "old log").unwrap();
    std::fs::write(out.join("notes.txt"), "the user's own").unwrap();
    std::fs::write(out.join("steps/step_0001.vtu.tmp99999"), "half").unwrap();
    let manifest = std::fs::read_to_string(out.join(ventrack::io::MANIFEST)).unwrap();
    assert!(manifest.contains("steps/step_0003.vtu") && manifest.contains("report.md"));
    assert!(ventrack::io::open_output_folder(&out, false, &[]).is_err());
    ventrack::io::open_output_folder(&out, true, &["log.txt"]).unwrap();
    let mut left: Vec<String> = walk(&out);
    left.sort();
    assert_eq!(left, [ventrack::io::MANIFEST, "notes.txt"]);
    // A folder that ventrack did not make is not emptied, even with --force.
    let other = dir.path().join("other");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("thesis.tex"), "x").unwrap();
    let e = ventrack::io::open_output_folder(&other, true, &[]).unwrap_err();
    assert!(
        e.to_string().contains("not a ventrack output folder"),
        "{e}"
    );
    assert!(other.join("thesis.tex").exists());
}

/// The files under `dir`, relative.
fn walk(dir: &Path) -> Vec<String> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            v.extend(
                walk(&p)
                    .into_iter()
                    .map(|n| format!("{}/{n}", e.file_name().to_string_lossy())),
            );
        } else {
            v.push(e.file_name().to_string_lossy().into_owned());
        }
    }
    v
}
