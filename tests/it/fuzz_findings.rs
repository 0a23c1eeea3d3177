//! Inputs found by the libFuzzer targets (`fuzz/`), kept as regression tests: each is bad
//! input, refused with exit 2, never a panic.

use ventrack::io::{read_legacy_vtk_any, ReadOptions};

/// legacy target: a line holding only a vertical tab after the DATASET line. `trim` made it an
/// empty line that the keyword loop indexed (index out of bounds).
#[test]
fn a_legacy_vtk_line_of_a_vertical_tab_is_blank_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("vt.vtk");
    let head = b"# vtk DataFile Version 3.0\nventrack mesh\nASCII\nDATASET UNSTRUCTURED_GRID\n";
    std::fs::write(&p, [&head[..], b"\x0b"].concat()).unwrap();
    let e = read_legacy_vtk_any(&p, &ReadOptions::default()).unwrap_err();
    assert_eq!(e.exit_code(), 2, "{e}");
    assert!(e.to_string().contains("vt.vtk"), "{e}");
    // The same line between keywords is skipped like a blank one.
    let mesh = [
        &head[..],
        b"\x0b\nPOINTS 3 double\n0 0 0 1 0 0 0 1 0\n\x0b\nCELLS 1 4\n3 0 1 2\nCELL_TYPES 1\n5\n",
    ]
    .concat();
    std::fs::write(&p, mesh).unwrap();
    assert!(read_legacy_vtk_any(&p, &ReadOptions::default()).is_ok());
}
