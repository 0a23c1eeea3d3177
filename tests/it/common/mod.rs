//! Helpers shared by the integration tests.

use std::path::PathBuf;

#[allow(dead_code)]
pub mod dicom;

/// A reference mesh shipped in `data/meshes` (see `data/README.md`); missing is a broken
/// checkout, not a reason to skip.
#[allow(dead_code)]
pub fn shipped_mesh(name: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join("meshes")
        .join(name);
    assert!(
        p.exists(),
        "shipped reference mesh missing: {}",
        p.display()
    );
    p
}

/// Runs the ventrack binary: exit code, standard output, standard error.
#[allow(dead_code)]
pub fn ventrack(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ventrack"))
        .args(args)
        .output()
        .expect("the binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A path as a command-line argument.
#[allow(dead_code)]
pub fn s(p: &std::path::Path) -> &str {
    p.to_str().unwrap()
}

/// A 3D mesh read back from a file.
#[allow(dead_code)]
pub fn read3(p: &std::path::Path) -> ventrack::geometry::Mesh<3> {
    match ventrack::io::read_mesh(p, &ventrack::io::ReadOptions::default()).unwrap() {
        ventrack::io::AnyMesh::D3(m) => m,
        ventrack::io::AnyMesh::D2(_) => panic!("a 2D mesh where a 3D one was expected"),
    }
}
