//! A short, deterministic fuzzing run of every reader and the scenario parser (the mutation
//! harness of `tests/fuzz/harness.rs`): a fixed number of cases per target from a fixed seed,
//! so the test command gives the same result everywhere. No case may panic; the long runs are
//! `cargo run --release --example fuzz` (see the README).

#[path = "../fuzz/harness.rs"]
mod harness;

use harness::{Length, Target};

/// Cases per target in the test command (a few seconds each in release mode).
const CASES: u64 = 400;

fn short_run(t: Target) {
    // Small enough that no mutated size can make the test process use much memory.
    ventrack::budget::set_max_memory(256 << 20);
    let work = tempfile::tempdir().unwrap();
    let keep = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-panics");
    let r = harness::run(t, 18, Length::Cases(CASES), work.path(), &keep);
    assert_eq!(r.executions, CASES);
    assert!(
        r.panics.is_empty(),
        "{t:?}: panics, inputs kept in {:?}",
        r.panics
    );
}

macro_rules! targets {
    ($($name:ident => $t:expr),* $(,)?) => {
        $(#[test] fn $name() { short_run($t) })*
    };
}

targets! {
    nifti => Target::Nifti,
    nifti_gz => Target::NiftiGz,
    png => Target::Png,
    tiff => Target::Tiff,
    dicom => Target::Dicom,
    vti => Target::Vti,
    vtu => Target::Vtu,
    vtp => Target::Vtp,
    legacy_vtk => Target::Legacy,
    obj => Target::Obj,
    polyline_csv => Target::PolylineCsv,
    point_table => Target::PointTable,
    scenario => Target::Scenario,
}
