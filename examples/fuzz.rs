//! Long fuzzing runs of the readers, outside CI: `cargo run --release --example fuzz --
//! TARGET SECONDS [SEED]` (TARGET: nifti, niftigz, png, tiff, dicom, vti, vtu, vtp, legacy,
//! obj, polylinecsv, pointtable, scenario, or all). Prints the executions, the accepted cases,
//! the panics (their inputs kept in `fuzz-panics/`), the slowest case and the peak memory.

#[path = "../tests/fuzz/harness.rs"]
mod harness;

use harness::{Length, Target};
use std::time::Duration;

/// The process's peak resident memory (VmHWM), in MiB.
fn peak_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: fuzz TARGET SECONDS [SEED]";
    let (Some(name), Some(secs)) = (args.get(1), args.get(2).and_then(|s| s.parse::<f64>().ok()))
    else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let seed = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let targets: Vec<Target> = if name == "all" {
        Target::ALL.to_vec()
    } else if let Some(t) = Target::named(name) {
        vec![t]
    } else {
        eprintln!("unknown target '{name}'; {usage}");
        std::process::exit(2);
    };
    let work = tempfile::tempdir().expect("a work folder");
    let keep = std::path::PathBuf::from("fuzz-panics");
    let mut failed = false;
    for t in targets {
        let r = harness::run(
            t,
            seed,
            Length::Time(Duration::from_secs_f64(secs)),
            work.path(),
            &keep,
        );
        println!(
            "{t:?}: {} executions, {} accepted, {} panics, slowest {:.3} s (case {}), peak {:.0} MiB",
            r.executions,
            r.accepted,
            r.panics.len(),
            r.slowest.0.as_secs_f64(),
            r.slowest.1,
            peak_mib()
        );
        failed |= !r.panics.is_empty();
    }
    std::process::exit(i32::from(failed));
}
